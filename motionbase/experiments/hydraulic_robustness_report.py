"""Report content of a hydraulic-robustness run, registered as run kind ``hydraulic-robustness``.

A run of :func:`motionbase.experiments.hydraulic_robustness.run_hydraulic_robustness`
holds ``summary.json`` (``cases``, ``conclusions``, ``trajectory``,
``control_rate_hz``, ``duration_s``, ``differences_from_paper``, ``figures``),
optionally ``cases.parquet`` (``case``, ``t``, ``position_error_1..6`` m,
``velocity_error_1..6`` m/s) and the PNGs named in ``figures``.  Its report
shows the rig in 3D along the study's desired trajectory (paper 002 eq. 53,
recomputed by :mod:`motionbase.experiments.robustness_study`); each case's
errors as linked plots; Table 1 against the paper, the conclusions checked
(worded by :data:`~motionbase.experiments.robustness_study.CONCLUSION_TEXT`),
the trajectory constants, the differences from the paper; the PNG figures.

This module reads the run's files only; it does not import the experiment's
runner (which calls :func:`motionbase.report.build.build_report`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from motionbase.errors import DataError
from motionbase.experiments.robustness_study import CONCLUSION_TEXT, TrajectoryParams, robustness_trajectory
from motionbase.platform.kinematics import inverse_kinematics
from motionbase.platform.rig import StewartRig
from motionbase.report.content import (
    Cell,
    Panel,
    ReportContent,
    RigArgument,
    RigMotion,
    Series,
    Table,
    register_run_kind,
)
from motionbase.report.tables import (
    ACTUATOR_COLOURS,
    actuator_panel,
    columns,
    flatten,
    kv_table,
    need,
    num,
    pose_panels,
    read_pictures,
    read_summary,
    read_table,
    resolve_rig,
    rig_table,
    verdict,
    version_text,
)

__all__ = ["hydraulic_robustness_content"]


def hydraulic_robustness_content(run_dir: Path, rig: RigArgument = None) -> ReportContent:
    """A run of :func:`motionbase.experiments.hydraulic_robustness.run_hydraulic_robustness` as report content.

    The 3D view is the rig along the study's desired trajectory (paper 002 eq. 53),
    recomputed from the summary's ``trajectory``, ``control_rate_hz`` and
    ``duration_s``; the panels are its desired actuator lengths and pose, then
    each case's actuator errors from ``cases.parquet`` (when written).

    Parameters
    ----------
    run_dir : the run directory (module docstring).
    rig : the study's rig; default the preset its summary names (``hydraulic-6dof``).

    Raises
    ------
    DataError
        A missing or malformed summary field, or a ``cases.parquet`` without a
        case's rows or not on the study's control instants.
    """
    summary = read_summary(run_dir)
    cases = need(summary, "cases", list, run_dir)
    if not cases or not all(isinstance(c, dict) and "name" in c for c in cases):
        raise DataError(f"{run_dir}/summary.json: cases: must be a non-empty list of cases with a name")
    r = resolve_rig(rig, summary, str(run_dir))
    try:
        params = TrajectoryParams(**need(summary, "trajectory", dict, run_dir))
        rate = float(summary["control_rate_hz"])
        duration = float(summary["duration_s"])
    except (KeyError, TypeError, ValueError) as err:
        raise DataError(f"{run_dir}/summary.json: trajectory, control_rate_hz, duration_s: {err}") from None
    desired = robustness_trajectory(r, params, 1.0 / rate, duration)
    t, pose = desired.t, desired.pose
    lim = r.limits
    lengths = inverse_kinematics(r, pose).lengths
    panels = [
        actuator_panel(
            "desired actuator lengths", "m", lengths, np.array([t[0], t[-1]]), lim.min_length, lim.max_length, wide=True
        ),
        *pose_panels(pose, "desired platform"),
    ]
    errors_path = run_dir / "cases.parquet"
    if errors_path.is_file():
        panels += _case_error_panels(read_table(errors_path), errors_path, t, cases)
    pictures, missing = read_pictures(run_dir, summary.get("figures", []))

    conclusions = summary.get("conclusions") if isinstance(summary.get("conclusions"), dict) else {}
    checked = [v for v in conclusions.values() if v is not None]
    headline = [
        ("plant", str(summary.get("plant", "–")), ""),
        ("cases", ", ".join(str(c["name"]) for c in cases), ""),
        ("duration", f"{duration:g} s at {rate:g} Hz", ""),
    ]
    if checked:
        held = sum(bool(v) for v in checked)
        headline.append(
            ("paper 002 conclusions", f"{held} of {len(checked)} checked hold", "ok" if held == len(checked) else "bad")
        )
    best = min(cases, key=lambda c: c.get("e_p_mm", math.inf))
    worst = max(cases, key=lambda c: c.get("e_p_mm", -math.inf))
    if len(cases) > 1:
        headline.append(
            ("e_p range", f"{best['e_p_mm']:.3g} mm ({best['name']}) … {worst['e_p_mm']:.3g} mm ({worst['name']})", "")
        )

    return ReportContent(
        kind="hydraulic-robustness",
        title=f"hydraulic robustness (paper 002 Table 1) — {summary.get('rig', r.name)}, "
        f"{summary.get('plant', '?')} plant",
        t=t,
        motion=RigMotion(r, t, pose),
        panels=tuple(panels),
        tables=tuple(_hydraulic_tables(summary, cases, conclusions)),
        config=tuple(_hydraulic_config(run_dir, summary, r, errors_path, missing)),
        headline=tuple(headline),
        source_dir=str(run_dir),
        figures=pictures,
    )


def _case_error_panels(frame: pd.DataFrame, path: Path, t: np.ndarray, cases: list[dict]) -> list[Panel]:
    """Per case, its position errors (mm) and velocity errors (mm/s), side by side."""
    if "case" not in frame.columns:
        raise DataError(f"{path}: missing column 'case'")
    pos_cols = [f"position_error_{j}" for j in range(1, 7)]
    vel_cols = [f"velocity_error_{j}" for j in range(1, 7)]
    groups = {str(k): g for k, g in frame.groupby("case", sort=False)}
    panels = []
    for case in cases:
        name = str(case["name"])
        g = groups.get(name)
        if g is None:
            raise DataError(f"{path}: no rows for case {name!r}")
        tc = columns(g, ["t"], path)[:, 0]
        if tc.shape != t.shape or not np.allclose(tc, t, atol=1e-9):
            raise DataError(
                f"{path}: case {name!r}: column 't': not the study's control instants "
                f"({len(tc)} samples, expected {len(t)})"
            )
        for cols, what, unit, key in (
            (pos_cols, "position errors", "mm", "e_p"),
            (vel_cols, "velocity errors", "mm/s", "e_v"),
        ):
            e = 1000 * columns(g, cols, path)
            value = case.get("e_p_mm" if key == "e_p" else "e_v_mm_s")
            title = f"case {name} {what}" + (f" · {key} {value:.3g}" if isinstance(value, (int, float)) else "")
            panels.append(
                Panel(
                    title,
                    unit,
                    tuple(
                        Series(f"actuator {j + 1}", e[:, j], ACTUATOR_COLOURS[j], group=f"actuator {j + 1}")
                        for j in range(6)
                    ),
                    legend=False,
                )
            )  # a six-entry legend overflows a half-width panel; the lengths panel's names the colours
    return panels


def _hydraulic_tables(summary: dict, cases: list[dict], conclusions: dict) -> list[Table]:
    rows = []
    for c in cases:
        description = str(c.get("description", ""))
        plant = description.split("; plant: ", 1)[1] if "; plant: " in description else str(c.get("plant_text", "–"))
        rows.append(
            (
                str(c["name"]),
                Cell(str(c.get("controller_text", "–")), wrap=True),
                Cell(plant, wrap=True),
                num(c.get("e_p_mm")),
                num(c.get("paper_e_p_mm"), ".2f"),
                num(c.get("e_v_mm_s")),
                num(c.get("paper_e_v_mm_s"), ".2f"),
            )
        )
    tables = [
        Table(
            "Control errors (paper 002 Table 1)",
            ("case", "controller", "plant", "e_p (mm)", "paper e_p (mm)", "e_v (mm/s)", "paper e_v (mm/s)"),
            tuple(rows),
            "e_p, e_v: paper 002 eq. 54, √(1/τ ∫ eᵀe dt) of the six actuators' position "
            "(L_D − L) and velocity errors over the run. Paper 002 prints none of its rig's constants, so "
            "magnitudes differ; the orderings are what the study reproduces (differences below).",
        )
    ]
    extra = []
    for c in cases:
        extra.append(
            (
                str(c["name"]),
                num(c.get("max_abs_e_mm")),
                num(c.get("cartesian_e_mm")),
                num(c.get("cartesian_e_deg")),
                num(None if c.get("held_fraction") is None else 100 * c["held_fraction"], ".1f"),
                num(None if c.get("saturated_fraction") is None else 100 * c["saturated_fraction"], ".1f"),
                str(c.get("limit_violations", "–")),
                num(c.get("wall_s"), ".2f"),
            )
        )
    tables.append(
        Table(
            "Further measures per case",
            (
                "case",
                "largest |L_D − L| (mm)",
                "platform position rms (mm)",
                "platform rotation rms (deg)",
                "held by friction (% of samples)",
                "valve saturated (%)",
                "limit violations",
                "wall time (s)",
            ),
            tuple(extra),
            "Platform errors: the plant's pose against the desired one (in case J the "
            "significant error, paper 002). Held: samples where stiction held an actuator (eq. 39).",
        )
    )
    if conclusions:
        rows = tuple((Cell(CONCLUSION_TEXT.get(k, k), wrap=True), verdict(v)) for k, v in conclusions.items())
        tables.append(
            Table(
                "Paper 002's conclusions",
                ("conclusion", "here"),
                rows,
                "Not checked: a case it compares was not run." if None in conclusions.values() else "",
            )
        )
    traj = summary.get("trajectory", {})
    units = {
        "x": "m",
        "y": "m",
        "z": "m",
        "z1": "m",
        "alpha": "rad",
        "beta": "rad",
        "gamma": "rad",
        "f": "Hz",
        "tau": "s",
    }
    pairs = []
    for k, v in traj.items():
        text = f"{v:g} {units.get(k, '')}".strip()
        if units.get(k) == "rad":
            text += f" ({math.degrees(v):.3g}°)"
        pairs.append((k, text))
    tables.append(
        kv_table(
            "Trajectory (paper 002 eq. 53)",
            pairs,
            "r = [x sin 2πft, y cos 2πft, z1 + z sin 2πft] in the paper's z-up base frame, "
            "φ = [α cos 2πft, π/2 + β sin 2πft, γ sin 2πft] (z-x′-z″); mapped once into {B}, {P}.",
        )
    )
    diffs = summary.get("differences_from_paper")
    if isinstance(diffs, dict):
        tables.append(
            Table(
                "Differences from paper 002",
                ("cases", "why our numbers differ"),
                tuple((str(k), Cell(str(v), wrap=True)) for k, v in diffs.items()),
            )
        )
    return tables


def _hydraulic_config(
    run_dir: Path, summary: dict, rig: StewartRig, errors_path: Path, missing: list[str]
) -> list[Table]:
    run = [
        ("kind", "hydraulic-robustness experiment"),
        ("directory", str(run_dir.resolve())),
        ("experiment", str(summary.get("experiment", "–"))),
        ("plant", str(summary.get("plant", "–"))),
        ("rig", str(summary.get("rig", rig.name))),
        ("duration", f"{summary.get('duration_s', float('nan')):g} s"),
        ("control rate", f"{summary.get('control_rate_hz', float('nan')):g} Hz"),
        ("controller friction at", str(summary.get("controller_friction_mode", "–"))),
        ("per-case errors", errors_path.name if errors_path.is_file() else "not written (no cases.parquet)"),
        ("simulation wall time", num(summary.get("simulation_wall_s"), ".3g") + " s"),
        ("python", str(summary.get("python", "–"))),
        ("report", version_text()),
    ]
    if missing:
        run.append(("figures not found", ", ".join(missing)))
    tables = [kv_table("Run", run)]
    for key, title in (("friction", "Actuator friction (plant)"), ("servovalve", "Servovalves")):
        if isinstance(summary.get(key), dict):
            tables.append(kv_table(title, _labelled(summary[key], _PARAMETER_LABELS)))
    if isinstance(summary.get("gains"), dict):
        tables.append(kv_table("Controller gains (k_p = ω², k_v = 2ω)", _labelled(summary["gains"], _GAIN_LABELS)))
    tables.append(rig_table(rig))
    return tables


#: Friction (:class:`motionbase.friction.FrictionParams`) and servovalve
#: (:class:`motionbase.hydraulic.servovalve.ServovalveParams`) fields: label, unit, factor from SI.
_PARAMETER_LABELS = {
    "coulomb_n": ("Coulomb friction force", "N", 1.0),
    "stiction_n": ("stiction (breakaway) force", "N", 1.0),
    "viscous_n_s_per_m": ("viscous friction coefficient", "N·s/m", 1.0),
    "stribeck_velocity_m_s": ("Stribeck velocity", "m/s", 1.0),
    "zero_velocity_m_s": ("zero-velocity band (stiction holds)", "m/s", 1.0),
    "k0": ("leakage-path coefficient K0 (eq. 42)", "m³/(s·√Pa)", 1.0),
    "k1": ("main-path gain K1 (eq. 42)", "m³/(s·A·√Pa)", 1.0),
    "p_s": ("supply pressure p_S", "MPa", 1e-6),
    "p_t": ("return pressure p_T", "MPa", 1e-6),
    "a1": ("piston-side area A1", "cm²", 1e4),
    "a2": ("rod-side area A2", "cm²", 1e4),
    "i_max": ("rated current i_max", "mA", 1e3),
}
#: The controller's gains per natural frequency: k_p in 1/s², k_v in 1/s.
_GAIN_LABELS = {"kp": ("k_p", "1/s²", 1.0), "kv": ("k_v", "1/s", 1.0)}


def _labelled(data: dict, labels: dict) -> list[tuple[str, str]]:
    """A summary block as rows: known fields by name with their unit, nested blocks as ``"block: field"``."""
    rows = []
    for key, value in flatten(data):
        *outer, last = key.split(".")
        label, unit, scale = labels.get(last, (last.replace("_", " "), "", 1.0))
        label = ": ".join([*outer, label])
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        rows.append((label, f"{scale * value:.4g} {unit}".strip() if number else str(value)))
    return rows


def _is_hydraulic_robustness_run(run_dir: Path, summary: dict | None) -> bool:
    """A run written before summaries carried a kind: its ``experiment`` names the study."""
    return summary is not None and str(summary.get("experiment", "")).startswith("hydraulic-robustness")


register_run_kind("hydraulic-robustness", hydraulic_robustness_content, detect=_is_hydraulic_robustness_run)
