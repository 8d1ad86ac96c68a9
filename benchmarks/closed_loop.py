"""Compiled closed loop and sweeps (issue 12): µs per loop step, variants per second on a Dask cluster.

Run from the repository root::

    .venv/bin/python benchmarks/closed_loop.py                  # ~2 min: loop steps, then 200 variants x 10 s
    .venv/bin/python benchmarks/closed_loop.py --quick          # ~30 s
    .venv/bin/python benchmarks/closed_loop.py --variants 1000  # the issue's goal: 1,000 variants x 10 s

Prints:

* the machine (CPU, load average, versions);
* µs per **loop step** of paper 002's closed loop on the analytic plant (controller, servovalve,
  friction with stiction, RK4 plant: one tick at 1 kHz), for the compiled kernel
  (:func:`motionbase.hydraulic.closed_loop.closed_loop_kernel`) and the Python loop it is tested against,
  on case F (friction compensated, stiction rare) and case D (uncorrected: the stick-slip branch runs
  at ~15 % of the ticks), best of three runs of 10 s; the speed-up; the floor of 15 µs;
* a Monte-Carlo sweep of the hydraulic run kind (``motionbase.sweep``) on a local Dask cluster:
  variants per second, loop steps per second, and the time 1,000 variants x 10 s would take at that
  rate against the issue's goal of 60 s on 2 cores; with ``--python`` the same sweep through the
  Python loop, for the speed-up on the cluster.

The script exits 0 either way: it is a benchmark, not a test.
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from control_step import machine  # noqa: E402  (benchmarks/ is on sys.path when run as a script)

from motionbase.sweep import hydraulic_run  # noqa: E402
from motionbase.sweep.cluster import default_workers  # noqa: E402
from motionbase.sweep.engine import run_sweep  # noqa: E402
from motionbase.sweep.spec import SweepSpec  # noqa: E402

STEP_FLOOR_US = 15.0
GOAL_VARIANTS, GOAL_SECONDS, GOAL_WALL_S = 1000, 10.0, 60.0


def loop_step_us(controller: str, engine: str, seconds: float, repeats: int) -> float:
    """Best-of-``repeats`` µs per loop step of one hydraulic run (nominal machine, ``controller``'s case)."""
    settings = hydraulic_run.HydraulicSettings(duration_s=seconds, engine=engine)
    values = hydraulic_run.HYDRAULIC.values({"controller": controller})
    hydraulic_run.run_variant(settings, values, 0)  # compile / load the kernels, build the trajectory
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        hydraulic_run.run_variant(settings, values, 0)
        best = min(best, time.perf_counter() - t0)
    return best / round(seconds * settings.control_rate_hz) * 1e6


def montecarlo_spec(variants: int, seconds: float, engine: str) -> SweepSpec:
    """The built-in study's error sources on the case-F controller, ``variants`` draws."""
    return SweepSpec.from_dict(
        {
            "seed": 12,
            "base": {"kind": "hydraulic", "duration_s": seconds, "engine": engine},
            "grid": {"controller": ["F"]},
            "montecarlo": {
                "samples": variants,
                "parameters": {
                    "payload_mass_kg": {"distribution": "normal", "mean": 50.0, "sd": 10.0, "min": 20.0, "max": 80.0},
                    "friction_coulomb_scale": {"distribution": "lognormal", "median": 1.0, "sigma": 0.3},
                    "friction_viscous_scale": {"distribution": "lognormal", "median": 1.0, "sigma": 0.3},
                    "friction_stiction_scale": {"distribution": "lognormal", "median": 1.0, "sigma": 0.3},
                    "valve_flow_gain_scale": {
                        "distribution": "normal",
                        "mean": 1.0,
                        "sd": 0.03,
                        "min": 0.9,
                        "max": 1.1,
                    },
                    "joint_error_mm": {"distribution": "uniform", "low": 0.0, "high": 1.0},
                    "length_noise_um": {"distribution": "uniform", "low": 0.0, "high": 10.0},
                },
            },
        },
        "benchmark",
    )


def sweep_rate(variants: int, seconds: float, workers: int, engine: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        summary = run_sweep(montecarlo_spec(variants, seconds, engine), tmp, workers=workers).summary
        summary["total_s"] = time.perf_counter() - t0
    return summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2-s runs and 40 variants")
    ap.add_argument("--variants", type=int, default=None, help="variants of the sweep (default 200, quick 40)")
    ap.add_argument("--workers", type=int, default=default_workers(), help="local cluster size")
    ap.add_argument("--python", action="store_true", help="also sweep through the Python loop")
    args = ap.parse_args()
    seconds = 2.0 if args.quick else GOAL_SECONDS
    variants = args.variants or (40 if args.quick else 200)
    print("motionbase compiled closed loop and sweep benchmark (issue 12, paper 002)")
    for line in machine(None):
        print(line)

    print(
        f"\none loop step (1 kHz tick: controller + servovalve + friction + RK4 plant), {seconds:g}-s runs, best of 3"
    )
    print("  case                        compiled      Python loop   speed-up")
    for case, label in (("F", "F (corrected)"), ("D", "D (uncorrected, stick-slip)")):
        fast = loop_step_us(case, "auto", seconds, 3)
        slow = loop_step_us(case, "python", min(seconds, 2.0), 3)
        verdict = "PASS" if fast <= STEP_FLOOR_US else "FAIL"
        print(
            f"  {label:27s} {fast:7.2f} µs   {slow:8.2f} µs   {slow / fast:6.1f} x   "
            f"floor <= {STEP_FLOOR_US:g} µs: {verdict}"
        )

    engines = ["auto"] + (["python"] if args.python else [])
    for engine in engines:
        s = sweep_rate(variants, seconds, args.workers, engine)
        steps = s["computed"] * round(seconds * 1000)
        name = "compiled" if engine == "auto" else "Python loop"
        print(
            f"\nMonte-Carlo sweep, {name}: {s['computed']} variants x {seconds:g} s on a local cluster of "
            f"{args.workers} workers"
        )
        print(
            f"  wall {s['total_s']:6.1f} s (cluster start {s['cluster_start_s']:.1f} s, compute {s['compute_s']:.1f} s)"
            f"  ->  {s['variants_per_s']:.2f} variants/s, {steps / s['compute_s'] / 1e3:,.0f} k loop steps/s,"
            f" failed {s['failed']}"
        )
        projected = GOAL_VARIANTS * GOAL_SECONDS / seconds / s["variants_per_s"] + s["cluster_start_s"]
        verdict = "PASS" if projected <= GOAL_WALL_S else "FAIL"
        print(
            f"  1,000 variants x 10 s at this rate: {projected:6.1f} s   "
            f"goal <= {GOAL_WALL_S:g} s on 2 cores: {verdict}"
        )


if __name__ == "__main__":
    main()
