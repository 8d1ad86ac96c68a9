"""Live-driver benchmark: loop jitter and packet-to-output latency at 1 kHz, decoder throughput.

Run: ``python benchmarks/drive.py [--rate 1000] [--seconds 10] [--priority 50]``

A JSBSim take-off is streamed as FlightGear net-FDM packets from a separate
process over loopback UDP into the fixed-rate loop (the Stewart stage: washout →
IK → safety, one compiled call per tick for the classical washout → a file sink).
Prints p50/p99/max loop jitter (|period − 1/rate|), the maximum period, the
tick's work time and packet-to-output latency (packet received → setpoint
written), then how many packets per second each decoder turns into samples.
Floors of issue 13 (item 7), at 1 kHz on an idle machine with ordinary scheduling:
p99 jitter <= 200 µs and p99 latency <= 0.5 ms; decoders >= 10 000 packets/s.
``--priority`` asks for SCHED_FIFO (Linux, root) as ``motionbase drive --priority`` does.
It is a benchmark: it exits 0 whatever the figures.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time
import timeit

from motionbase.cueing.algorithm import load_cueing
from motionbase.live.loop import drive
from motionbase.live.sinks import open_sink
from motionbase.live.sources import open_source
from motionbase.live.stewart_stage import StewartStage
from motionbase.live.telemetry import fgnetfdm, xplane
from motionbase.live.timing import set_realtime_priority
from motionbase.platform.loader import load_stewart_rig


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def loop_figures(args) -> None:
    rig = load_stewart_rig(args.rig)
    refused = set_realtime_priority(args.priority)
    port = free_port()
    source = open_source(f"fgnetfdm://127.0.0.1:{port}")
    streamer = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "motionbase.cli",
            "stream",
            "--vehicle",
            "jsbsim:b737-takeoff",
            "--to",
            f"127.0.0.1:{port}",
            "--rate",
            str(args.packet_rate),
            "--duration",
            str(args.seconds + 5),
        ],
        stdout=subprocess.DEVNULL,
    )
    stage = StewartStage(rig, load_cueing(args.cueing), rate_hz=args.rate)
    stage.warm_up()  # compile before the streamer's clock matters (drive warms up again: cached, fast)
    with tempfile.TemporaryDirectory() as tmp:
        sink = open_sink(f"file:{os.path.join(tmp, 'out.csv')}", rig)
        time.sleep(1.5)  # the streamer's start-up (imports, JSBSim flight)
        stats = drive(stage, source, sink, rate_hz=args.rate, duration_s=args.seconds)
    streamer.kill()
    d = stats.to_dict()
    j, lat = d["loop_jitter_us"], d["packet_to_output_latency_ms"]
    sched = f"SCHED_FIFO {args.priority}" if args.priority and not refused else "ordinary scheduling"
    if refused:
        print(f"(priority refused: {refused})")
    print(
        f"loop at {args.rate:g} Hz for {args.seconds:g} s ({sched}), {d['ticks']} ticks, {d['late_ticks']} late, "
        f"{d['missed_ticks']} missed, net-FDM at {args.packet_rate:g} packets/s, {d['samples_used']} samples used, "
        f"cueing path {d['cueing_path']}"
    )
    w, per = d["tick_work_us"], d["loop_period_ms"]
    print(
        f"  loop jitter   p50 {j['p50']:8.1f} µs   p99 {j['p99']:8.1f} µs   max {j['max']:8.1f} µs   "
        f"(floor p99 <= 200 µs: {'PASS' if j['p99'] <= 200 else 'FAIL'}); max period {per['max']:.3f} ms"
    )
    print(
        f"  packet→output p50 {lat['p50']:8.3f} ms   p99 {lat['p99']:8.3f} ms   max {lat['max']:8.3f} ms   "
        f"(floor p99 <= 0.5 ms: {'PASS' if lat['p99'] <= 0.5 else 'FAIL'})"
    )
    print(
        f"  tick work     p50 {w['p50']:8.1f} µs   p99 {w['p99']:8.1f} µs   max {w['max']:8.1f} µs (poll, tick, sinks)"
    )


def decoder_figures() -> None:
    from motionbase.live.telemetry.sample import NO_SAMPLE  # noqa: F401

    packet = fgnetfdm.encode(fgnetfdm.record_from_motion([1.0, 0.2, -9.7], [0.01, 0.02, 0.03], [0.1, 0.05, 1.0], 1000))
    dec = fgnetfdm.FGNetFDMDecoder()
    sub = xplane.RrefSubscription()
    rref = xplane.RrefDecoder(sub)
    pairs = [(sub.first_index + i, 0.1 * i) for i in range(len(sub.channels))]
    rref_packet = xplane.encode_rref(pairs)
    data = xplane.DataDecoder()
    data_packet = xplane.encode_data(
        {4: (0, 0, 0, 1.0, 0.1, 0.0, 0, 0), 16: (0.01, 0.02, 0.03, 0, 0, 0, 0, 0), 17: (5.0, 2.0, 90.0, 0, 0, 0, 0, 0)}
    )
    n = 20000
    print("decoders, packets/s turned into samples (floor >= 10 000):")
    for name, fn in (
        ("FlightGear net-FDM v24", lambda: dec(packet, 0.0)),
        ("X-Plane RREF (all channels)", lambda: rref(rref_packet, 0.0)),
        ("X-Plane DATA (groups 4, 16, 17)", lambda: data(data_packet, 0.0)),
    ):
        fn()
        best = min(timeit.repeat(fn, number=n, repeat=3)) / n
        print(
            f"  {name:<34} {1 / best:10.0f} packets/s  ({best * 1e6:5.1f} µs each)  "
            f"{'PASS' if 1 / best >= 1e4 else 'FAIL'}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rig", default="electric-6dof")
    ap.add_argument("--cueing", default="classical:paper-000", help="ALGO[:PRESET] or FILE.toml")
    ap.add_argument("--washout", default=None, help="short for --cueing classical:P")
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--packet-rate", type=float, default=100.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--priority", type=int, default=None)
    args = ap.parse_args()
    if args.washout:
        args.cueing = f"classical:{args.washout}"
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    decoder_figures()
    loop_figures(args)


if __name__ == "__main__":
    main()
