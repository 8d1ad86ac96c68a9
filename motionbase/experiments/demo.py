"""The main job, end to end: a JSBSim take-off felt on the hydraulic platform.

::

    JSBSim B737 take-off ─ classical washout ─ inverse kinematics ─→ L_D, L̇_D, L̈_D
        ─ model-based controller (paper 002) ─ servovalves ─ MuJoCo multibody plant (friction, stiction)
        ─→ measured lengths ─ tracking errors, cue quality ─→ report.html

Every block is the library's own (:mod:`sources`, :mod:`cueing`,
:mod:`model_based_control`, :mod:`hydraulic_sim`, :mod:`plants.mujoco_plant`,
:mod:`report`); this module only wires them with built-in defaults.  The
controller is paper 002's case F (friction compensated, platform mass
corrected) at 1 kHz, so the tracking errors are those of the best controller of
the robustness study on a real flight.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from motionbase.cueing.algorithm import load_cueing
from motionbase.cueing.pipeline import CUE_COLUMNS, cue_frame, cue_summary, run_cue, write_cue_figures
from motionbase.errors import ConfigError
from motionbase.friction import FrictionParams
from motionbase.hydraulic.closed_loop import simulate
from motionbase.hydraulic.controller import controller_model
from motionbase.hydraulic.plants import make_plant
from motionbase.hydraulic.servovalve import ServovalveParams
from motionbase.io import SUMMARY_FILE, run_directory, write_atomic, write_json
from motionbase.motion import numbered_columns
from motionbase.platform.loader import load_stewart_rig
from motionbase.vehicle import load_vehicle_motion

DEFAULTS = {
    "vehicle": "jsbsim:b737-takeoff",
    "rig": "hydraulic-6dof",
    "cueing": "classical:paper-000",
    "plant": "mujoco",
    "control_rate_hz": 1000.0,
}


def run_demo(
    out_dir: str | Path = "motionbase-demo",
    *,
    vehicle: str = DEFAULTS["vehicle"],
    rig: str = DEFAULTS["rig"],
    cueing: Any = None,
    washout: str | None = None,
    plant: str = DEFAULTS["plant"],
    control_rate_hz: float = DEFAULTS["control_rate_hz"],
    duration_s: float | None = None,
    stage: Callable[[str], None] | None = None,
    progress: Callable[[float], None] | None = None,
    report: bool = True,
    force: bool = False,
) -> dict:
    """Fly, wash out, control, simulate and report; returns the run's summary.

    Parameters
    ----------
    cueing : a cueing spec (``classical[:PRESET]``, ``FILE.toml``; :func:`~motionbase.cueing.algorithm.load_cueing`)
        or a cueing model; default ``classical:paper-000``.
    washout : a classical-washout preset or file, short for ``cueing="classical:" + washout`` (not with ``cueing``).
    stage : optional callable(name) at the start of each stage.
    progress : optional callable(fraction) during the closed-loop simulation.
    force : replace an existing run in ``out_dir`` (:func:`motionbase.io.run_directory`; else it is refused).

    Writes ``out_dir/cue.parquet`` (the cue columns plus ``measured_length_j``,
    ``error_j`` = L_D − L in m and ``current_j`` in A), ``summary.json``, the
    figures and ``report.html``.
    """
    stage = stage or (lambda name: None)
    with run_directory(out_dir, force=force) as out:
        started = time.perf_counter()
        timings = {}

        def timed(name, fn):
            stage(name)
            t0 = time.perf_counter()
            value = fn()
            timings[name] = round(time.perf_counter() - t0, 3)
            return value

        r = load_stewart_rig(rig)
        if washout is not None and cueing is not None:
            raise ConfigError("washout: give either washout or cueing, not both")
        if cueing is None:
            cueing = DEFAULTS["cueing"] if washout is None else f"classical:{washout}"
        w = load_cueing(cueing) if isinstance(cueing, (str, Path)) else cueing
        motion = timed("flight model (JSBSim)", lambda: load_vehicle_motion(vehicle, control_rate_hz, duration_s))
        cue = timed("washout and inverse kinematics", lambda: run_cue(motion, r, w))
        controller = controller_model(r, mass_correction=True, friction=FrictionParams(), servovalve=ServovalveParams())
        sim = make_plant(r, plant)
        run = timed(
            f"model-based control on the {plant} plant",
            lambda: simulate(controller, sim, cue.actuators, plant_friction=FrictionParams(), progress=progress),
        )

        def write():
            out.mkdir(parents=True, exist_ok=True)
            frame = cue_frame(cue)
            frame = frame.assign(
                **numbered_columns("measured_length", run.lengths),
                **numbered_columns("error", run.position_error),
                **numbered_columns("current", run.currents),
            )
            write_atomic(out / "cue.parquet", lambda tmp: frame.to_parquet(tmp, index=False))
            summary = cue_summary(cue, vehicle)
            summary["demo"] = True
            summary["columns"] = {
                **CUE_COLUMNS,
                **{f"measured_length_{j}": "m, actuator length measured on the plant" for j in range(1, 7)},
                **{f"error_{j}": "m, L_D − L (desired − measured)" for j in range(1, 7)},
                **{f"current_{j}": "A, servovalve current" for j in range(1, 7)},
            }
            summary["tracking"] = {
                "plant": plant,
                "controller": "paper 002 invariant error dynamics, case F "
                "(friction compensated, platform mass corrected)",
                "control_rate_hz": control_rate_hz,
                "e_p_mm": run.e_p_mm,
                "e_v_mm_s": run.e_v_mm_s,
                "max_abs_error_mm": float(1e3 * np.max(np.abs(run.position_error))),
                "peak_current_pct": float(100 * np.max(np.abs(run.currents)) / run.current_limit),
                "measured_limit_violations": int(run.limit_violations),
            }
            summary["run_time_s"] = {**timings, "total": round(time.perf_counter() - started, 3)}
            write_json(out / SUMMARY_FILE, summary)
            write_cue_figures(cue, out)
            return summary

        summary = timed("writing results", write)
        from motionbase.report.build import build_report

        if report:
            timed("report", lambda: build_report(out, rig=r))
        summary["run_time_s"] = {**timings, "total": round(time.perf_counter() - started, 3)}
        write_json(out / SUMMARY_FILE, summary)
        return summary
