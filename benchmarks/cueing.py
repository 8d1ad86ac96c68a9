"""Motion-cueing benchmark: classical washout + inverse kinematics, streaming and batch.

Run: ``python benchmarks/cueing.py [--rig electric-6dof] [--cueing classical:paper-000] [--samples N]``
(``--washout P`` is ``--cueing classical:P``).  The algorithm runs through the one cueing interface
(:mod:`motionbase.cueing.algorithm`), resolved once as the live loop does.

Prints
- streaming: µs per sample of one washout step followed by inverse kinematics
  of the resulting pose (the live loop's per-sample work), median and p99;
- batch: samples per second of the washout over a whole series plus inverse
  kinematics (lengths only, and lengths + velocities + accelerations);
beside the floors of issue 3 (<= 20 µs per sample, >= 500 000 samples/s);
- tick (classical washout only): µs per live-loop tick, median and p99, warm, of the unfused
  chain (``algorithm.step`` → ``kinematics.actuator_lengths`` → ``safety.step``) and of the fused
  compiled tick (:class:`motionbase.live.classical_tick.ClassicalTick`, one call), beside the floor
  of issue 13 (fused <= 5 µs per tick), at ``--tick-rate`` Hz.
It is a benchmark: it exits 0 whatever the figures.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from motionbase.cueing import algorithm as cueing_algorithm  # noqa: E402
from motionbase.cueing.algorithm import algorithm_of, load_cueing  # noqa: E402
from motionbase.cueing.washout import ClassicalWashout  # noqa: E402
from motionbase.live import safety as sf  # noqa: E402
from motionbase.live.classical_tick import ClassicalTick  # noqa: E402
from motionbase.motion import STANDARD_GRAVITY, VehicleMotion  # noqa: E402
from motionbase.platform import kinematics as kin  # noqa: E402
from motionbase.platform.loader import load_stewart_rig  # noqa: E402


def synthetic_flight(n: int, dt: float = 0.01, seed: int = 1) -> VehicleMotion:
    """Manoeuvring-like motion: multi-sine specific force and rates plus noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    f = np.stack(
        [
            1.5 * np.sin(0.3 * t) + 0.5 * np.sin(2.1 * t),
            1.0 * np.sin(0.45 * t + 1),
            -STANDARD_GRAVITY + 0.8 * np.sin(0.7 * t),
        ],
        axis=1,
    ) + 0.05 * rng.normal(size=(n, 3))
    w = np.stack([0.1 * np.sin(0.5 * t), 0.05 * np.sin(0.8 * t + 2), 0.04 * np.sin(0.2 * t)], axis=1)
    return VehicleMotion(t, f, w, np.gradient(w, dt, axis=0), np.zeros((n, 3)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rig", default="electric-6dof")
    ap.add_argument("--cueing", default=None, help="ALGO[:PRESET] or FILE.toml (default classical:paper-000)")
    ap.add_argument("--washout", default=None, help="short for --cueing classical:P")
    ap.add_argument("--samples", type=int, default=1_000_000, help="batch series length")
    ap.add_argument("--stream", type=int, default=20_000, help="streaming samples timed")
    ap.add_argument("--ticks", type=int, default=50_000, help="live-loop ticks timed (fused and unfused)")
    ap.add_argument("--tick-rate", type=float, default=1000.0, help="live-loop rate for the tick timings, Hz")
    args = ap.parse_args()

    rig = load_stewart_rig(args.rig)
    if args.cueing and args.washout:
        ap.error("give --cueing or --washout, not both")
    model = load_cueing(args.cueing or f"classical:{args.washout or 'paper-000'}")
    wo = algorithm_of(model)
    dt = 0.01
    motion = synthetic_flight(args.samples, dt)
    inputs = np.concatenate([motion.specific_force, motion.angular_velocity], axis=1)

    # Warm-up: compile or load every kernel outside the timings.
    state = wo.initial_state(model, dt)
    state, sample = wo.step(model, state, inputs[0], dt)
    kin.actuator_lengths(rig, sample.pose)
    small = synthetic_flight(100, dt)
    kin.actuator_motion(rig, wo.run(model, small))

    print(f"motionbase cueing benchmark — rig {rig.name}, cueing {wo.name} {model.name}, dt {dt} s")
    state = wo.initial_state(model, dt)
    times = np.empty(args.stream)
    for k in range(args.stream):
        t0 = time.perf_counter()
        state, sample = wo.step(model, state, inputs[k], dt)
        kin.actuator_lengths(rig, sample.pose)
        times[k] = time.perf_counter() - t0
    med, p99 = np.median(times) * 1e6, np.percentile(times, 99) * 1e6
    print(
        f"streaming washout step + IK lengths: median {med:6.2f} µs/sample, p99 {p99:6.2f} µs   "
        f"(floor <= 20 µs: {'PASS' if med <= 20 else 'FAIL'})"
    )

    rates = {}
    for name, work in (
        ("washout only", lambda: wo.run(model, motion)),
        ("washout + IK lengths", lambda: kin.actuator_lengths(rig, wo.run(model, motion).pose)),
        ("washout + IK lengths, velocities, accelerations", lambda: kin.actuator_motion(rig, wo.run(model, motion))),
    ):
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            work()
            best = min(best, time.perf_counter() - t0)
        rates[name] = args.samples / best
        print(f"batch {name:<48} {rates[name] / 1e6:6.2f} M samples/s")
    r = rates["washout + IK lengths"]
    print(f"floor >= 500 000 samples/s (washout + IK lengths): {'PASS' if r >= 5e5 else 'FAIL'}")

    if isinstance(model, ClassicalWashout):
        time_ticks(rig, model, inputs[: args.ticks], 1.0 / args.tick_rate)
    else:
        print(f"tick: the fused compiled tick runs the classical washout only (not {wo.name})")


def _percentiles(times: np.ndarray) -> tuple[float, float]:
    return float(np.median(times) * 1e6), float(np.percentile(times, 99) * 1e6)


def time_ticks(rig, model: ClassicalWashout, inputs: np.ndarray, dt: float) -> None:
    """One live-loop tick (washout step, IK lengths, safety step), unfused and fused, warm."""
    safety_model = sf.SafetyModel.from_rig(rig)
    n = inputs.shape[0]
    warm = min(n, 2000)

    def unfused() -> np.ndarray:
        ws, ss = cueing_algorithm.initial_state(model, dt), sf.initial_state(safety_model)
        times = np.empty(n)
        for k in range(warm + n):
            v = inputs[k % n]
            t0 = time.perf_counter()
            ws, platform = cueing_algorithm.step(model, ws, v, dt)
            ss, safe, status = sf.step(safety_model, ss, kin.actuator_lengths(rig, platform.pose)[0], dt)
            t1 = time.perf_counter()
            if k >= warm:
                times[k - warm] = t1 - t0
        return times

    def fused() -> np.ndarray:
        tick = ClassicalTick(rig, model, safety_model, dt)
        tick.warm_up()
        rows = [np.ascontiguousarray(v) for v in inputs]
        step = tick.step
        times = np.empty(n)
        for k in range(warm + n):
            v = rows[k % n]
            t0 = time.perf_counter()
            step(v, dt, True, False, False, False, False)
            t1 = time.perf_counter()
            if k >= warm:
                times[k - warm] = t1 - t0
        return times

    print(f"tick at {1.0 / dt:g} Hz, classical washout {model.name} (warm, {n} ticks):")
    med_u, p99_u = _percentiles(unfused())
    print(f"  unfused chain (washout step -> IK lengths -> safety step): median {med_u:6.2f} µs, p99 {p99_u:6.2f} µs")
    med_f, p99_f = _percentiles(fused())
    print(
        f"  fused compiled tick (ClassicalTick.step, one call):        median {med_f:6.2f} µs, p99 {p99_f:6.2f} µs"
        f"   (floor <= 5 µs: {'PASS' if med_f <= 5.0 else 'FAIL'}; {med_u / med_f:.1f}x the unfused)"
    )


if __name__ == "__main__":
    main()
