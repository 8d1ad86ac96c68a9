"""Paper 002 §6: how dynamics-model simplifications affect model-based control (Table 1, cases A–M).

The experiment is data plus one function:

* :class:`TrajectoryParams` — the constants of the test trajectory (eq. 53);
* :data:`CASES` — the 13 simulations of Table 1, each a controller model and a
  plant (:class:`RobustnessCase`), with the paper's e_p, e_v;
* :func:`run_hydraulic_robustness` — runs them on the analytic or the MuJoCo
  plant and writes ``table.csv``, ``table.md``, ``summary.json``, the per-case
  errors ``cases.parquet``, figures like paper 002's Figs. 4, 6, 7 and 9, and
  ``report.html`` (:mod:`motionbase.report.build`).

The trajectory (eq. 53), its one change of frames and its constants, and paper 002's conclusions
the study checks (:data:`CONCLUSION_TEXT`, :func:`check_conclusions`), are defined in
:mod:`motionbase.experiments.robustness_study` (shared with the report) and re-exported here.

Cases (Table 1) and how each is modelled
----------------------------------------
Controller (its inverse dynamics, :mod:`motionbase.hydraulic.controller`): massless
legs always (paper 002 §3.2); friction neglected, or
:class:`~motionbase.friction.FrictionParams` scaled by 0.5 (H, underestimated),
1 (exact) or 1.5 (I, overestimated); the platform mass as is or corrected by
the six piston masses (F–M); gains ``k_p = 64π², k_v = 16π`` or, in M,
``256π², 32π``.  It never knows about payloads or the geometric error.

Plant: friction as in :class:`~motionbase.friction.FrictionParams` with
stiction (eq. 39, :mod:`motionbase.hydraulic.closed_loop`) or none; actuator masses
(the rig's cylinder and piston bodies) or massless legs; in J every joint
coordinate and the neutral height 1 % larger (``with_geometry_scaled(1.01)``);
in K a 50 kg steel cylinder fixed on the platform
(:func:`cylinder_payload`); in L, M a 30 kg inverted
pendulum, 0.2 m, on a spherical joint with a torsional spring and damper
(:class:`motionbase.hydraulic.plants.mujoco_plant.PendulumPayload`).

The analytic plant carries rigid payloads only: there, L and M carry the
pendulum *frozen* — the same 30 kg body fixed upright at its 0.2 m centre of
mass — and their description says so.  The flexible mounting needs
``plant="mujoco"``.

Where the numbers differ from Table 1, the reasons are in
:data:`DIFFERENCES_FROM_PAPER` (also written to ``summary.json``); the
conclusions checked by :func:`check_conclusions` hold on both plants.
"""

from __future__ import annotations

import csv
import json
import math
import platform as _platform
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from motionbase.body import RigidBody, cylinder_payload
from motionbase.errors import ConfigError
from motionbase.experiments.robustness_study import (
    CONCLUSION_TEXT,
    TrajectoryParams,
    check_conclusions,
    paper_to_base,
    paper_trajectory,
    robustness_trajectory,
)
from motionbase.friction import FrictionParams
from motionbase.hydraulic import plants
from motionbase.hydraulic.closed_loop import DEFAULT_CONTROL_RATE_HZ, HydraulicRun, cartesian_errors, simulate
from motionbase.hydraulic.controller import (
    ENLARGED_NATURAL_FREQUENCY,
    PAPER_NATURAL_FREQUENCY,
    ControllerModel,
    controller_model,
)
from motionbase.hydraulic.plants import Plant, PlantKind
from motionbase.hydraulic.plants.mujoco_plant import PendulumPayload
from motionbase.hydraulic.servovalve import ServovalveParams, force_map
from motionbase.io import SUMMARY_FILE, run_directory, write_atomic, write_text
from motionbase.platform.kinematics import ActuatorMotion, actuator_motion
from motionbase.platform.loader import load_stewart_rig
from motionbase.platform.rig import StewartRig, with_payload
from motionbase.report import figures

RIG_PRESET = "hydraulic-6dof"
PLANTS = tuple(k.value for k in PlantKind)

# ----------------------------------------------------------------------------- cases (Table 1)


@dataclass(frozen=True)
class RobustnessCase:
    """One simulation of paper 002 Table 1.

    Attributes
    ----------
    name : "A" … "M".
    controller_text, plant_text : Table 1's two description columns.
    paper_e_p_mm, paper_e_v_mm_s : Table 1's results.
    controller_friction : scale of the plant's friction the controller assumes
        (1 exact, 0.5 under-, 1.5 overestimated); ``None``: neglected.
    mass_correction : controller's platform mass + six piston masses.
    natural_frequency : ω of eq. 51, rad/s (k_p = ω², k_v = 2ω).
    plant_friction : the plant has actuator friction.
    actuator_masses : the plant's legs have mass.
    geometry_scale : plant geometry relative to the controller's (case J: 1.01).
    payload : ``None``, ``"rigid"`` (50 kg cylinder) or ``"pendulum"`` (30 kg, 0.2 m).
    """

    name: str
    controller_text: str
    plant_text: str
    paper_e_p_mm: float
    paper_e_v_mm_s: float
    controller_friction: float | None = 1.0
    mass_correction: bool = False
    natural_frequency: float = PAPER_NATURAL_FREQUENCY
    plant_friction: bool = True
    actuator_masses: bool = True
    geometry_scale: float = 1.0
    payload: str | None = None

    def description(self, plant: str = "analytic") -> str:
        text = f"controller: {self.controller_text}; plant: {self.plant_text}"
        if self.payload == "pendulum" and plant == "analytic":
            text += " (analytic plant: pendulum frozen rigid, 30 kg at 0.2 m)"
        return text


_FN, _FI, _MI, _MN = "friction neglected", "friction included", "actuator masses included", "actuator masses neglected"
_MC = "platform mass corrected"

CASES: tuple[RobustnessCase, ...] = (
    RobustnessCase(
        "A", _FN, f"{_FN}, {_MN}", 0.18, 0.68, controller_friction=None, plant_friction=False, actuator_masses=False
    ),
    RobustnessCase("B", _FN, f"{_FN}, {_MI}", 3.50, 4.03, controller_friction=None, plant_friction=False),
    RobustnessCase("C", _FN, f"{_FI}, {_MN}", 7.77, 33.11, controller_friction=None, actuator_masses=False),
    RobustnessCase("D", _FN, f"{_FI}, {_MI}", 8.52, 31.92, controller_friction=None),
    RobustnessCase("E", _FI, f"{_FI}, {_MI}", 3.50, 4.19),
    RobustnessCase("F", f"{_FI}, {_MC}", f"{_FI}, {_MI}", 0.65, 2.15, mass_correction=True),
    RobustnessCase("G", f"{_FN}, {_MC}", f"{_FI}, {_MI}", 7.70, 31.73, controller_friction=None, mass_correction=True),
    RobustnessCase(
        "H",
        f"friction underestimated (x0.5), {_MC}",
        f"{_FI}, {_MI}",
        4.04,
        19.14,
        controller_friction=0.5,
        mass_correction=True,
    ),
    RobustnessCase(
        "I",
        f"friction overestimated (x1.5), {_MC}",
        f"{_FI}, {_MI}",
        3.89,
        14.68,
        controller_friction=1.5,
        mass_correction=True,
    ),
    RobustnessCase(
        "J",
        f"{_FI}, {_MC}",
        f"{_FI}, {_MI}, geometrical parameters changed by 1%",
        1.33,
        6.20,
        mass_correction=True,
        geometry_scale=1.01,
    ),
    RobustnessCase(
        "K",
        f"{_FI}, {_MC}",
        f"{_FI}, {_MI}, 50 kg payload attached rigidly",
        10.80,
        14.56,
        mass_correction=True,
        payload="rigid",
    ),
    RobustnessCase(
        "L",
        f"{_FI}, {_MC}",
        f"{_FI}, {_MI}, 30 kg payload flexibly attached",
        6.30,
        11.02,
        mass_correction=True,
        payload="pendulum",
    ),
    RobustnessCase(
        "M",
        f"{_FI}, {_MC}, kp and kv enlarged (256pi^2, 32pi)",
        f"{_FI}, {_MI}, 30 kg payload flexibly attached",
        1.62,
        2.94,
        mass_correction=True,
        payload="pendulum",
        natural_frequency=ENLARGED_NATURAL_FREQUENCY,
    ),
)

CASE_NAMES = tuple(c.name for c in CASES)

#: Why our e_p, e_v differ from Table 1's (full 6 s runs; both plants give the same to ~1 %).
#: Paper 002 prints no geometry, leg masses, friction, valve or trajectory constants, so
#: magnitudes differ; the orderings are what the study reproduces.
DIFFERENCES_FROM_PAPER = {
    "A": "≈0.004 mm against 0.18 mm: our loop's only error is the 1 kHz zero-order hold (controller and "
    "plant models are identical); the paper does not say what its residual comes from.",
    "B, E": "≈4.9 mm against 3.5 mm: set by hydraulic-6dof's chosen leg masses (18 kg cylinders, 7 kg "
    "pistons) against the same gains; same order of magnitude.",
    "C, D, G": "≈17-19 mm and 65-72 mm/s against 7.7-8.5 mm and 32-33 mm/s: set by the chosen friction "
    "(F_C 250 N, F_S 350 N, b 1500 N s/m); relative to B they are 3.5-3.9x in e_p (paper "
    "2.2-2.4x) and 13-14x in e_v (paper 8x).",
    "H, I": "the paper has H slightly worse than I, ours I slightly worse: compensating at the measured "
    "velocity turns a ±50 % error in F_C and b into equal and opposite force errors, and I's "
    "over-push at every breakaway (1.5 F_S) is about as harmful as H's under-push (0.5 F_S, the leg "
    "stays stuck longer). Both lie between F and G, as in the paper.",
    "J": "≈0.55 mm against 1.33 mm: scaling every joint coordinate and the neutral height by 1.01 barely "
    "turns the legs, so the Jacobian and the length-space error change little; the platform's "
    "Cartesian error, which paper 002 calls the significant one for J, is ≈15.6 mm (F: ≈0.2 mm), "
    "reported as cartesian_e_mm.",
    "K": "≈5.0 mm against 10.8 mm: the 50 kg payload's weight is the main unmodelled force, comparable to the "
    "legs' weight in E, so K comes out near E.",
    "L, M": "the pendulum's 2 Hz spring (plants.mujoco_plant.PendulumPayload defaults) lets it follow the "
    "0.5 Hz motion almost rigidly (tilt ≈0.03 rad), so L and M on MuJoCo are within 1 % of the "
    "frozen pendulum of the analytic plant and their errors are periodic, unlike Fig. 9; even a "
    "0.7 Hz pendulum swinging 0.44 rad adds only ≈3 % to L's e_p: its weight dominates. M/L ≈ 0.25 "
    "(k_p four times larger) matches the paper's 0.26.",
}


def rigid_pendulum(pendulum: PendulumPayload) -> RigidBody:
    """The pendulum of cases L, M frozen upright: its bob fixed at the centre of mass (analytic plant)."""
    ib = pendulum.mass * pendulum.radius_of_gyration**2
    com = np.asarray(pendulum.pivot, float) + np.array([0.0, 0.0, -pendulum.length])
    return RigidBody(float(pendulum.mass), np.diag([ib, ib, ib]), com)


def make_plant(case: RobustnessCase, rig: StewartRig, plant: str) -> Plant:
    """The plant of ``case`` (its own rig: geometry error and payload applied)."""
    prig = rig if case.geometry_scale == 1.0 else rig.with_geometry_scaled(case.geometry_scale)
    pendulum = None
    if case.payload == "rigid":
        prig = with_payload(prig, cylinder_payload())
    elif case.payload == "pendulum":
        pendulum = PendulumPayload()
        if plant == "analytic":
            prig = with_payload(prig, rigid_pendulum(pendulum))
            pendulum = None
    return plants.make_plant(prig, plant, actuator_masses=case.actuator_masses, pendulum=pendulum)


def make_controller(
    case: RobustnessCase, rig: StewartRig, friction: FrictionParams, servovalve: ServovalveParams
) -> ControllerModel:
    """The controller of ``case``: nominal rig, its friction estimate, mass correction and gains."""
    est = None if case.controller_friction is None else friction.scaled(case.controller_friction)
    return controller_model(
        rig,
        mass_correction=case.mass_correction,
        friction=est,
        servovalve=servovalve,
        natural_frequency=case.natural_frequency,
    )


def run_case(
    case: RobustnessCase,
    rig: StewartRig,
    desired: ActuatorMotion,
    *,
    plant: str = "analytic",
    friction: FrictionParams = FrictionParams(),
    servovalve: ServovalveParams = ServovalveParams(),
    progress: Callable[[float], None] | None = None,
) -> HydraulicRun:
    """One simulation of Table 1 along the desired actuator motion."""
    return simulate(
        make_controller(case, rig, friction, servovalve),
        make_plant(case, rig, plant),
        desired,
        plant_friction=friction if case.plant_friction else None,
        servovalve=servovalve,
        progress=progress,
    )


# ----------------------------------------------------------------------------- figures


def _error_figure(runs: dict[str, HydraulicRun], names, kind: str, title: str):
    names = [n for n in names if n in runs]
    fig = figures.new_figure((10, 2.6 * len(names) + 0.6))
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        run = runs[name]
        err = run.position_error if kind == "position" else run.velocity_error
        for j in range(6):
            ax.plot(run.t, 1e3 * err[:, j], lw=0.9, label=f"actuator {j + 1}")
        value = run.e_p_mm if kind == "position" else run.e_v_mm_s
        unit = "mm" if kind == "position" else "mm/s"
        ax.set_title(f"simulation {name}: e_{'p' if kind == 'position' else 'v'} = {value:.3g} {unit}", fontsize=10)
        ax.set_ylabel(f"{kind} error ({unit})")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    axes[0, 0].legend(loc="upper right", ncol=6, fontsize=7)
    fig.suptitle(title)
    return fig


def _table_figure(rows: list[dict]):
    fig = figures.new_figure((12, 4))
    axes = fig.subplots(1, 2)
    x = np.arange(len(rows))
    for ax, key, paper_key, unit in (
        (axes[0], "e_p_mm", "paper_e_p_mm", "mm"),
        (axes[1], "e_v_mm_s", "paper_e_v_mm_s", "mm/s"),
    ):
        ax.bar(x - 0.2, [r[key] for r in rows], 0.4, label="motionbase")
        ax.bar(x + 0.2, [r[paper_key] for r in rows], 0.4, label="paper 002 Table 1")
        ax.set_xticks(x, [r["case"] for r in rows])
        ax.set_yscale("log")
        ax.set_ylabel(f"{key.split('_')[0]}_{key.split('_')[1]} ({unit})")
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8)
    fig.suptitle("Mean control errors (eq. 54) per simulation")
    return fig


def write_figures(
    out_dir: Path, runs: dict[str, HydraulicRun], rows: list[dict], servovalve: ServovalveParams, plant: str
) -> list[str]:
    """Figures like paper 002's Figs. 4, 6, 7, 9, and the table as bars; returns file names."""
    written = []
    currents = np.linspace(-servovalve.i_max, servovalve.i_max, 201)
    velocities = np.linspace(-1.0, 1.0, 41)
    fig = figures.plot_force_map(currents, velocities, force_map(servovalve, currents, velocities))
    written += figures.save(fig, out_dir / "fig4_force_map.png")
    specs = (
        ("fig6_position_errors_E_F", ("E", "F"), "position", "Simulations E and F: position errors vs time"),
        (
            "fig7_velocity_errors_F_G_H_I",
            ("F", "G", "H", "I"),
            "velocity",
            "Simulations F, G, H and I: velocity errors vs time",
        ),
        (
            "fig9_position_errors_L_M",
            ("L", "M"),
            "position",
            "Simulations L and M: position errors vs time"
            + (" (pendulum frozen rigid)" if plant == "analytic" else ""),
        ),
    )
    for stem, names, kind, title in specs:
        if any(n in runs for n in names):
            written += figures.save(_error_figure(runs, names, kind, title), out_dir / f"{stem}.png")
    if rows:
        written += figures.save(_table_figure(rows), out_dir / "table.png")
    return [p.name for p in written]


# ----------------------------------------------------------------------------- the experiment


TABLE_COLUMNS = ("case", "description", "e_p_mm", "e_v_mm_s", "paper_e_p_mm", "paper_e_v_mm_s")

#: Columns of ``cases.parquet``: one row per case and control instant; errors ``L_D − L`` (m) and ``L̇_D − L̇`` (m/s).
CASE_ERROR_COLUMNS = (
    "case",
    "t",
    *(f"position_error_{j}" for j in range(1, 7)),
    *(f"velocity_error_{j}" for j in range(1, 7)),
)


def write_case_errors(path: Path, runs: dict[str, HydraulicRun]) -> None:
    """The runs' actuator errors over time, stacked case after case (:data:`CASE_ERROR_COLUMNS`), as Parquet."""
    import pandas as pd

    frames = []
    for name, run in runs.items():
        frame = pd.DataFrame({"case": name, "t": run.t})
        for j in range(6):
            frame[f"position_error_{j + 1}"] = run.position_error[:, j]
        for j in range(6):
            frame[f"velocity_error_{j + 1}"] = run.velocity_error[:, j]
        frames.append(frame)
    table = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=list(CASE_ERROR_COLUMNS))
    write_atomic(path, lambda tmp: table.to_parquet(tmp, index=False))


def _write_tables(out_dir: Path, rows: list[dict]) -> None:
    def write_csv(tmp: Path) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=TABLE_COLUMNS, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow({**r, **{k: f"{r[k]:.4g}" for k in TABLE_COLUMNS[2:]}})

    write_atomic(out_dir / "table.csv", write_csv)
    lines = [
        "| case | description | e_p [mm] | e_v [mm/s] | paper e_p [mm] | paper e_v [mm/s] |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['description']} | {r['e_p_mm']:.3g} | {r['e_v_mm_s']:.3g} | "
            f"{r['paper_e_p_mm']:.2f} | {r['paper_e_v_mm_s']:.2f} |"
        )
    write_text(out_dir / "table.md", "\n".join(lines) + "\n")


def run_hydraulic_robustness(
    out_dir: str | Path,
    *,
    plant: str = "analytic",
    duration_s: float | None = None,
    cases: Iterable[str] | None = None,
    progress: Callable[[str, float], None] | None = None,
    trajectory: TrajectoryParams = TrajectoryParams(),
    control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
    report: bool = True,
    force: bool = False,
) -> list[dict]:
    """Run paper 002's robustness study (Table 1) and write its table, figures and summary.

    Parameters
    ----------
    out_dir : folder to write ``table.csv``, ``table.md``, ``summary.json`` (``"kind": "hydraulic-robustness"``),
        ``cases.parquet`` (:func:`write_case_errors`), the figures and ``report.html`` to.
    plant : ``"analytic"`` (fast; L and M carry the pendulum frozen rigid) or ``"mujoco"``.
    duration_s : length of each run, s; default the trajectory's τ (6 s).
    cases : names of the cases to run (default all, A–M).
    progress : optional callable(stage: str, fraction: float), fraction of the whole study.
    trajectory : eq. 53 constants.
    control_rate_hz : control rate, Hz (the MuJoCo plant needs a whole number of 0.5 ms steps).
    report : also write ``report.html`` (:func:`motionbase.report.build.build_report`: the tables, the figures, the
        per-case errors as linked plots and the rig along the trajectory in 3D).
    force : replace an existing run in ``out_dir`` (:func:`motionbase.io.run_directory`; else it is refused).

    Returns
    -------
    list of dict
        One row per case, with the columns of ``table.csv`` and the run's extras
        (``wall_s``, ``max_abs_e_mm``, ``held_fraction``, ``saturated_fraction``,
        ``limit_violations``).
    """
    if plant not in PLANTS:
        raise ConfigError(f"plant must be one of {', '.join(PLANTS)}, got {plant!r}")
    names = CASE_NAMES if cases is None else tuple(str(c).upper() for c in cases)
    unknown = [n for n in names if n not in CASE_NAMES]
    if unknown:
        raise ConfigError(f"unknown case {unknown[0]!r}; cases are {', '.join(CASE_NAMES)}")
    if not (math.isfinite(control_rate_hz) and control_rate_hz > 0):
        raise ConfigError(f"control_rate_hz must be > 0, got {control_rate_hz!r}")
    with run_directory(out_dir, force=force) as out_dir:
        rig = load_stewart_rig(RIG_PRESET)
        friction, servovalve = FrictionParams(), ServovalveParams()
        dt = 1.0 / control_rate_hz
        motion = robustness_trajectory(rig, trajectory, dt, duration_s)
        desired = actuator_motion(rig, motion)
        selected = [c for c in CASES if c.name in names]
        runs: dict[str, HydraulicRun] = {}
        rows: list[dict] = []
        start = time.perf_counter()
        for i, case in enumerate(selected):

            def progress_case(frac, i=i, case=case):
                if progress is not None:
                    progress(f"case {case.name}", (i + frac) / len(selected))

            t0 = time.perf_counter()
            run = run_case(
                case, rig, desired, plant=plant, friction=friction, servovalve=servovalve, progress=progress_case
            )
            runs[case.name] = run
            rows.append(
                {
                    "case": case.name,
                    "description": case.description(plant),
                    "e_p_mm": run.e_p_mm,
                    "e_v_mm_s": run.e_v_mm_s,
                    "paper_e_p_mm": case.paper_e_p_mm,
                    "paper_e_v_mm_s": case.paper_e_v_mm_s,
                    "max_abs_e_mm": float(np.abs(run.position_error).max() * 1e3),
                    **cartesian_errors(motion, run),
                    "held_fraction": float(run.held.mean()),
                    "saturated_fraction": run.saturated_fraction,
                    "limit_violations": run.limit_violations,
                    "wall_s": time.perf_counter() - t0,
                }
            )
        sim_wall = time.perf_counter() - start
        _write_tables(out_dir, rows)
        if progress is not None:
            progress("figures", 1.0)
        fig_files = write_figures(out_dir, runs, rows, servovalve, plant)
        conclusions = check_conclusions({r["case"]: (r["e_p_mm"], r["e_v_mm_s"]) for r in rows})
        write_case_errors(out_dir / "cases.parquet", runs)
        summary = {
            "kind": "hydraulic-robustness",
            "experiment": "hydraulic-robustness (paper 002 Table 1)",
            "plant": plant,
            "rig": RIG_PRESET,
            "duration_s": float(desired.t[-1] + dt),
            "control_rate_hz": control_rate_hz,
            "trajectory": asdict(trajectory),
            "friction": {k: v for k, v in asdict(friction).items() if k != "packed"},
            "servovalve": {k: v for k, v in asdict(servovalve).items() if k != "packed"},
            "gains": {
                "paper": {"kp": PAPER_NATURAL_FREQUENCY**2, "kv": 2 * PAPER_NATURAL_FREQUENCY},
                "enlarged": {"kp": ENLARGED_NATURAL_FREQUENCY**2, "kv": 2 * ENLARGED_NATURAL_FREQUENCY},
            },
            "controller_friction_mode": "measured",
            "differences_from_paper": DIFFERENCES_FROM_PAPER,
            "cases": [{**asdict(c), **r} for c, r in zip(selected, rows)],
            "conclusions": conclusions,
            "conclusions_hold": all(v for v in conclusions.values() if v is not None),
            "simulation_wall_s": sim_wall,
            "figures": fig_files,
            "python": _platform.python_version(),
        }
        write_text(out_dir / SUMMARY_FILE, json.dumps(summary, indent=2))
        if report:
            from motionbase.report.build import build_report

            build_report(out_dir)
        return rows


__all__ = [
    "CASES",
    "CASE_ERROR_COLUMNS",
    "CASE_NAMES",
    "CONCLUSION_TEXT",
    "cylinder_payload",
    "DIFFERENCES_FROM_PAPER",
    "PLANTS",
    "RobustnessCase",
    "TrajectoryParams",
    "cartesian_errors",
    "check_conclusions",
    "make_controller",
    "make_plant",
    "paper_to_base",
    "paper_trajectory",
    "rigid_pendulum",
    "run_case",
    "run_hydraulic_robustness",
    "robustness_trajectory",
    "write_case_errors",
    "write_figures",
]
