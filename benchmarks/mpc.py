"""MPC-cueing benchmark: QP update time (median, p99) and offline speed against real time.

Run: ``python benchmarks/mpc.py [--rig electric-6dof] [--seconds 30] [--horizons 3,6]``

The B737 take-off (JSBSim, 100 Hz) is fed sample by sample through
:func:`motionbase.cueing.mpc.step` (causal reference, the live path); every call
that solved a QP (one in ``round(100 / update_rate)``) is timed.  Figures per
horizon: median, p99 and max update time, failed / inaccurate updates.  The
issue's floor is ≤ 5 ms at a 3-s horizon; the published MPC cueing solvers
(TU Delft, Max Planck, DLR) update in about 10-12 ms.  Then one preview run of
the whole flight with :func:`motionbase.cueing.mpc.run` (the offline path) gives
the real-time factor (flight seconds per wall second).
It is a benchmark: it exits 0 whatever the figures, and it measures this
machine as it is (other load included): run it on an idle machine.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from motionbase.cueing import mpc
from motionbase.platform.loader import load_stewart_rig
from motionbase.vehicle import load_vehicle_motion

PUBLISHED_UPDATE_MS = 12.0  # about, for the published MPC cueing solvers (issue 11)


def update_times(model: mpc.MPCCueing, inputs: np.ndarray, dt: float) -> tuple[np.ndarray, mpc.MPCState]:
    """Wall time of every :func:`mpc.step` call that solved a QP, s; and the final state."""
    state = mpc.initial_state(model, dt, inputs[0])
    times = []
    for sample in inputs:
        before = state.updates
        start = time.perf_counter()
        state, _ = mpc.step(model, state, sample, dt)
        elapsed = time.perf_counter() - start
        if state.updates > before:
            times.append(elapsed)
    return np.array(times), state


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rig", default="electric-6dof")
    parser.add_argument("--seconds", type=float, default=30.0, help="flight seconds of the update-time runs")
    parser.add_argument("--horizons", default="3,6", help="comma-separated horizons, s")
    args = parser.parse_args()
    rig = load_stewart_rig(args.rig)
    base = mpc.for_rig(mpc.load_mpc(args.rig if args.rig in mpc.preset_names() else "electric-6dof"), rig)
    flight = load_vehicle_motion("jsbsim:b737-takeoff", 100.0, None)
    dt = float(flight.t[1] - flight.t[0])
    inputs = np.concatenate([flight.specific_force, flight.angular_velocity], axis=1)
    short = inputs[: int(round(args.seconds / dt))]
    print(
        f"MPC update time, {args.rig}, B737 take-off {args.seconds:g} s at 100 Hz, causal, "
        f"{base.blocks} blocks, {base.update_rate:g} Hz updates"
    )
    for horizon in (float(h) for h in args.horizons.split(",")):
        model = replace(base, horizon=horizon, mode="causal")
        update_times(model, short[:20], dt)  # build and warm the solver
        times, state = update_times(model, short, dt)
        ms = 1e3 * times
        print(
            f"  horizon {horizon:4.1f} s: median {np.median(ms):5.2f} ms  p99 {np.percentile(ms, 99):5.2f} ms  "
            f"max {ms.max():6.2f} ms  ({state.updates} updates, {state.failures} failed, "
            f"{state.inaccurate} inaccurate)   published solvers: ~{PUBLISHED_UPDATE_MS:g} ms"
        )
    preview = replace(base, mode="preview")
    mpc.run(preview, flight.slice(slice(0, 20)))  # warm
    start = time.perf_counter()
    _, state = mpc.run(preview, flight, trim=True, return_state=True)
    wall = time.perf_counter() - start
    length = float(flight.t[-1] - flight.t[0])
    print(
        f"offline preview run, horizon {preview.horizon:g} s: {length:.0f} s of flight in {wall:.1f} s wall "
        f"= {length / wall:.1f}x real time ({state.updates} updates, {state.failures} failed)"
    )


if __name__ == "__main__":
    main()
