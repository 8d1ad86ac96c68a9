"""Live MPC benchmark: a solving thread against a 1 kHz loop thread, then the classical washout and the MPC
driven at 1 kHz in one run.

Run: ``python benchmarks/drive_mpc.py [--rate 1000] [--seconds 10] [--source jsbsim:b737-takeoff]``

1. **Thread or process** (the decision behind :mod:`motionbase.live.cueing_worker`): a loop thread
   ticking at ``--rate`` records its periods, alone and while another thread of the same interpreter
   steps the MPC at its update rate (one QP per step).  If the solving thread delays the loop's ticks,
   the MPC must run in its own process.
2. **The loop with each algorithm**: ``drive`` at ``--rate`` on the same source and a file sink, first
   with the classical washout (stepped in the tick), then with ``--cueing mpc`` (stepped by the worker
   process at its update rate, the loop evaluating the held motion).  For each: late ticks and the
   p50/p99/max period jitter; for the MPC the worker's achieved update rate, its update time and the
   request-to-result latency (the latency the worker adds), and the fallbacks.

The load average is printed before and after: the figures mean something on an idle machine only.
It is a benchmark: it exits 0 whatever the figures.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import threading
import time

import numpy as np

from motionbase.cueing import algorithm as cueing_algorithm
from motionbase.live.loop import drive
from motionbase.live.sinks import open_sink
from motionbase.live.sources import open_source
from motionbase.live.stewart_stage import REST_INPUT, StewartStage
from motionbase.live.timing import sleep_until
from motionbase.platform.loader import load_stewart_rig
from motionbase.vehicle import load_vehicle_motion


def tick_thread(rate: float, seconds: float) -> tuple[list[float], int]:
    """The loop's timing skeleton (:mod:`motionbase.live.loop`: deadlines on the grid, the next one at least half a
    period after the tick, late = more than half a period after its deadline): periods and late ticks."""
    dt = 1.0 / rate
    periods, late = [], 0
    clock = time.perf_counter
    deadline = start = clock()
    k = 0
    prev = None
    while True:
        now = clock()
        if prev is not None:
            periods.append(now - prev)
        prev = now
        if now - deadline > 0.5 * dt:
            late += 1
        if now - start >= seconds:
            return periods, late
        k = max(k + 1, math.ceil((clock() + 0.5 * dt - start) / dt))
        deadline = start + k * dt
        sleep_until(deadline, clock)


def jitter_line(periods: list[float], rate: float) -> str:
    j = np.abs(np.asarray(periods) - 1.0 / rate) * 1e6
    return f"jitter p50 {np.median(j):7.1f} µs  p99 {np.percentile(j, 99):8.1f} µs  max {j.max():8.1f} µs"


def thread_figures(args) -> None:
    rig = load_stewart_rig(args.rig)
    model = cueing_algorithm.for_rig(cueing_algorithm.load_cueing(args.mpc), rig)
    dt = 1.0 / model.update_rate
    motion = load_vehicle_motion(args.source, model.update_rate)
    inputs = np.concatenate([motion.specific_force, motion.angular_velocity], axis=1)
    state = cueing_algorithm.initial_state(model, dt)
    cueing_algorithm.step(model, state, REST_INPUT, dt)  # set up and warm up before timing
    stop = threading.Event()
    update_times: list[float] = []

    def solve() -> None:
        s, k = state, 0
        next_update = time.perf_counter()
        while not stop.is_set():
            t = time.perf_counter()
            s, _ = cueing_algorithm.step(model, s, inputs[k % len(inputs)], dt)
            update_times.append(time.perf_counter() - t)
            k += 1
            next_update += dt
            time.sleep(max(0.0, next_update - time.perf_counter()))

    print(f"1. thread or process: a {args.rate:g} Hz loop thread for {args.seconds:g} s")
    periods, late = tick_thread(args.rate, args.seconds)
    print(f"  alone                        late ticks {late:5d}  {jitter_line(periods, args.rate)}")
    solver = threading.Thread(target=solve)
    solver.start()
    try:
        periods, late = tick_thread(args.rate, args.seconds)
    finally:
        stop.set()
        solver.join()
    u = np.asarray(update_times) * 1e3
    print(f"  + MPC thread at {model.update_rate:g} Hz     late ticks {late:5d}  {jitter_line(periods, args.rate)}")
    print(f"    (MPC update time in the thread: p50 {np.median(u):.1f} ms, p99 {np.percentile(u, 99):.1f} ms)")


def drive_figures(args) -> None:
    rig = load_stewart_rig(args.rig)
    print(f"2. drive at {args.rate:g} Hz for {args.seconds:g} s on {args.source}, file sink")
    for spec in (args.classical, args.mpc):
        with tempfile.TemporaryDirectory() as tmp:
            source = open_source(args.source)
            sink = open_sink(f"file:{os.path.join(tmp, 'out.csv')}", rig)
            stage = StewartStage(rig, cueing_algorithm.load_cueing(spec), rate_hz=args.rate)
            stats = drive(stage, source, sink, rate_hz=args.rate, duration_s=args.seconds)
        d = stats.to_dict()
        j = d["loop_jitter_us"]
        print(
            f"  {spec:<22} {d['cueing_path']:>6}: {d['ticks']} ticks, late ticks {d['late_ticks']:5d}  "
            f"jitter p50 {j['p50']:7.1f} µs  p99 {j['p99']:8.1f} µs  max {j['max']:8.1f} µs"
        )
        w = d["cueing_worker"]
        if w:
            up, lat = w["update_time_ms"], w["result_latency_ms"]
            print(
                f"    worker: {w['updates']} updates, {w['achieved_update_rate_hz']:.1f} Hz achieved "
                f"(asked {w['update_rate_hz']:g}); update time p50 {up['p50']:.1f} ms, p99 {up['p99']:.1f} ms; "
                f"request→result p50 {lat['p50']:.1f} ms, p99 {lat['p99']:.1f} ms; fallbacks {w['fallbacks']} "
                f"{w['fallback_reasons'] or ''}; QP failures {w['algorithm_counters'].get('failures')}"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rig", default="electric-6dof")
    ap.add_argument("--classical", default="classical:paper-000")
    ap.add_argument("--mpc", default="mpc")
    ap.add_argument("--source", default="jsbsim:b737-takeoff")
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--skip-threads", action="store_true", help="only the drives")
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    if not args.skip_threads:
        thread_figures(args)
    drive_figures(args)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
