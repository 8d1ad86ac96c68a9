"""Report content of a cue run (:func:`motionbase.cueing.pipeline.write_cue_run`), registered as run kind ``cue``.

A cue run directory holds ``summary.json`` (:func:`~motionbase.cueing.pipeline.cue_summary`)
and ``cue.parquet`` or ``cue.csv`` (columns :data:`~motionbase.cueing.pipeline.CUE_COLUMNS`).
Its report shows the platform poses in 3D; vehicle against simulator cues,
raw and as the pilot perceives them (:func:`perceived_panels`: both through
the vestibular model, with the false-cue intervals of
:func:`motionbase.cueing.quality.false_cues` shaded), actuator lengths,
velocities and accelerations against the limits, the pose; actuator use, limit
violations, cue quality and false cues.

The perceived cues are computed when the report is built, from the vehicle
and simulator columns of the cue table, so every cue run has them, whenever it
was written.

The demo (:func:`motionbase.experiments.demo.run_demo`) writes a cue run too,
with the closed loop's results added: the columns ``error_1..6`` (m, shown as
the tracking-error panel) and the summary's ``tracking`` (its own table).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from motionbase import presets
from motionbase.cueing import quality as cq
from motionbase.cueing.perception import AXES, DEFAULT_MODEL, VestibularModel, perceive, rest_output, vestibular_model
from motionbase.errors import ConfigError, DataError, MotionbaseError
from motionbase.motion import VehicleMotion
from motionbase.platform.rig import StewartRig
from motionbase.report.content import (
    Cell,
    Panel,
    ReportContent,
    RigArgument,
    RigMotion,
    Series,
    Shading,
    Table,
    register_run_kind,
)
from motionbase.report.tables import (
    ACTUATOR_COLOURS,
    POSE_NAMES,
    SIMULATOR_COLOUR,
    VEHICLE_COLOUR,
    actuator_panel,
    check_rig_matches,
    columns,
    flatten,
    num,
    pct,
    pose_panels,
    read_summary,
    read_table,
    resolve_rig,
    rig_table,
    short,
    table_path,
    version_text,
)

__all__ = [
    "AXIS_UNITS",
    "FALSE_CUE_COLOUR",
    "LIMIT_UNITS",
    "TRACKING_LABELS",
    "cue_content",
    "delay_text",
    "false_cue_shading",
    "motion_panels",
    "perceived_panels",
    "perception_name",
]

#: Translucent red of the false-cue shading.
FALSE_CUE_COLOUR = "rgba(214, 39, 40, 0.18)"
#: Column suffixes of the cue axes, in the order of :data:`motionbase.cueing.perception.AXES`.
_CUE_NAMES = ("f_x", "f_y", "f_z", "p", "q", "r")


def motion_panels(
    frame: pd.DataFrame,
    path: Path,
    rig: StewartRig,
    pose: np.ndarray,
    lengths: np.ndarray,
    perceived: tuple[Panel, ...] = (),
) -> tuple[Panel, ...]:
    """The time-series panels of whatever a run's table holds, in the columns of
    :data:`motionbase.cueing.pipeline.CUE_COLUMNS` (plus ``error_1..6``, m, when present).

    Vehicle against simulator specific force (m/s²) and rate (deg/s) per axis,
    then the ``perceived`` panels (:func:`perceived_panels`); actuator lengths,
    velocities and accelerations against the rig's limits; platform pose;
    tracking errors.  Shared by the run kinds whose tables use these names.
    """
    lim = rig.limits
    t = frame["t"].to_numpy(dtype=float)

    def present(names: list[str]) -> bool:
        return all(n in frame.columns for n in names)

    panels: list[Panel] = []
    # Forces left, rates right, one axis per row.
    for force, rate in zip(("f_x", "f_y", "f_z"), "pqr", strict=True):
        for name, label, unit, scale in (
            (force, f"specific force {force}", "m/s²", 1.0),
            (rate, f"angular rate {rate}", "deg/s", np.degrees(1.0)),
        ):
            cols = [f"vehicle_{name}", f"sim_{name}"]
            if present(cols):
                v, s = (columns(frame, [c], path)[:, 0] * scale for c in cols)
                panels.append(
                    Panel(
                        label,
                        unit,
                        (
                            Series("vehicle", v, VEHICLE_COLOUR, group="vehicle"),
                            Series("simulator", s, SIMULATOR_COLOUR, group="simulator"),
                        ),
                    )
                )
    panels += perceived
    t_ends = np.array([t[0], t[-1]])
    panels.append(actuator_panel("actuator lengths", "m", lengths, t_ends, lim.min_length, lim.max_length, wide=True))
    for column, title, unit, limit in (
        ("velocity", "actuator velocities", "m/s", lim.max_velocity),
        ("acceleration", "actuator accelerations", "m/s²", lim.max_acceleration),
    ):
        cols = [f"{column}_{j}" for j in range(1, 7)]
        if present(cols):
            panels.append(actuator_panel(title, unit, columns(frame, cols, path), t_ends, -limit, limit, legend=False))
    panels += pose_panels(pose)
    errors = [f"error_{j}" for j in range(1, 7)]
    if present(errors):
        e = columns(frame, errors, path)
        panels.append(
            Panel(
                "tracking errors",
                "mm",
                tuple(
                    Series(f"actuator {j + 1}", 1000 * e[:, j], ACTUATOR_COLOURS[j], group=f"actuator {j + 1}")
                    for j in range(6)
                ),
                wide=True,
            )
        )
    return tuple(panels)


def perception_name(summary: dict) -> str:
    """The vestibular model a run's perceived cues go through: the one its summary names, else the default.

    A summary may name it as ``"perception"`` (a preset name or TOML path, or a
    table with a ``"name"``); the pipeline's summaries name none and compute their
    perceived metrics with :data:`motionbase.cueing.perception.DEFAULT_MODEL`.

    Examples
    --------
    >>> perception_name({}), perception_name({"perception": "young-meiry-1968"})
    ('telban-cardullo-2005', 'young-meiry-1968')
    """
    named = summary.get("perception")
    if isinstance(named, dict):
        named = named.get("name")
    return named if isinstance(named, str) and named else DEFAULT_MODEL


def _cue_motion(frame: pd.DataFrame, prefix: str, path: Path) -> VehicleMotion:
    """The ``vehicle_*`` or ``sim_*`` cue columns as a motion (specific force, rates; the rest zero)."""
    cue = columns(frame, [f"{prefix}_{n}" for n in _CUE_NAMES], path)
    zeros = np.zeros((len(frame), 3))
    return VehicleMotion(columns(frame, ["t"], path)[:, 0], cue[:, :3], cue[:, 3:], zeros, zeros)


def false_cue_shading(events: dict) -> Shading:
    """One axis's false cues as a shading: the intervals of :func:`~motionbase.cueing.quality.false_cue_events`.

    Its legend entry is short, to fit beside the panel's others: "false cue",
    "no false cue" when there are none, "false cue (first n)" when the result
    lists only the first :data:`~motionbase.cueing.quality.MAX_EVENTS` (the
    false-cue table counts them all).
    """
    intervals = tuple((float(e["start_s"]), float(e["end_s"])) for e in events["events"])
    if not intervals:
        name = "no false cue"
    elif events.get("events_truncated"):
        name = f"false cue (first {len(intervals)})"
    else:
        name = "false cue"
    return Shading(name, intervals, FALSE_CUE_COLOUR)


def perceived_panels(
    frame: pd.DataFrame, path: Path, perception: VestibularModel | str | Path = DEFAULT_MODEL
) -> tuple[Panel, ...]:
    """What the pilot perceives: the aircraft's and the simulator's cue through one vestibular model.

    One panel per axis, specific force left and angular rate right as in
    :func:`motion_panels`: the vehicle's motion (``vehicle_*`` columns) and the
    simulator's cue at the pilot's head (``sim_*``), each through
    :func:`motionbase.cueing.perception.perceive`, as the deviation from the
    1-g rest response (specific force, m/s²; rates have none, deg/s), and the
    false cues of :func:`motionbase.cueing.quality.false_cues` (perceived)
    shaded (:func:`false_cue_shading`): the series, the thresholds and the one
    definition of the summary's false-cue table.

    Parameters
    ----------
    frame : the run's cue table.
    path : its file, for messages.
    perception : the vestibular model, or its preset name or TOML path (:func:`perception_name`).

    Returns
    -------
    tuple of Panel
        Six panels; none when the table lacks a vehicle or simulator cue column
        or has fewer than two samples.

    Raises
    ------
    DataError
        A non-finite cue column, or times that are not uniformly sampled (the
        model's filters need one sample interval).
    ConfigError
        ``perception`` names no model that loads.
    """
    names = [f"{side}_{n}" for side in ("vehicle", "sim") for n in _CUE_NAMES]
    if len(frame) < 2 or not all(n in frame.columns for n in names):
        return ()
    model = vestibular_model(perception) if isinstance(perception, (str, Path)) else perception
    vehicle, sim = _cue_motion(frame, "vehicle", path), _cue_motion(frame, "sim", path)
    try:
        rest = rest_output(model)
        seen = [np.column_stack(perceive(model, m)[1:]) - rest for m in (vehicle, sim)]
        false = cq.false_cues(vehicle, sim, model)
    except DataError as err:
        raise DataError(f"{path}: perceived cues: {err}") from None
    panels = []
    for j in (0, 3, 1, 4, 2, 5):  # forces left, rates right, one axis per row
        axis, name = AXES[j], _CUE_NAMES[j]
        unit, scale = AXIS_UNITS[axis]
        title = f"perceived specific force {name} − rest" if j < 3 else f"perceived angular rate {name}"
        series = (
            Series("vehicle", scale * seen[0][:, j], VEHICLE_COLOUR, group="vehicle"),
            Series("simulator", scale * seen[1][:, j], SIMULATOR_COLOUR, group="simulator"),
        )
        panels.append(Panel(title, unit, series, shaded=(false_cue_shading(false[axis]["perceived"]),)))
    return tuple(panels)


def cue_content(run_dir: Path, rig: RigArgument = None) -> ReportContent:
    """A cue run (:mod:`motionbase.cueing.pipeline`, or the demo) as report content.

    Parameters
    ----------
    run_dir : the run directory (module docstring).
    rig : the rig the run used; default the preset its summary names.

    Raises
    ------
    DataError
        A missing or unreadable file, a missing or non-finite column, or a rig
        whose inverse kinematics of the poses does not give the run's lengths.
    ConfigError
        The rig cannot be loaded.
    """
    summary = read_summary(run_dir)
    path = table_path(run_dir, "cue")
    if path is None:
        raise DataError(f"{run_dir}: no cue.parquet or cue.csv")
    frame = read_table(path)
    if len(frame) == 0:
        raise DataError(f"{path}: no rows")
    t = columns(frame, ["t"], path)[:, 0]
    if len(t) > 1 and not np.all(np.diff(t) > 0):
        raise DataError(f"{path}: column 't': must increase, fails at row {int(np.argmin(np.diff(t) > 0)) + 1}")
    pose = columns(frame, [f"platform_{a}" for a in POSE_NAMES], path)
    lengths = columns(frame, [f"length_{j}" for j in range(1, 7)], path)
    r = resolve_rig(rig, summary, str(run_dir))
    check_rig_matches(r, t, pose, lengths)
    perception = perception_name(summary)
    not_perceived = None
    try:
        perceived = perceived_panels(frame, path, perception)
    except MotionbaseError as err:  # a table the pipeline did not write: show the rest of the run
        perceived = ()
        not_perceived = Table("Perceived cues", ("", ""), (), f"Not shown: {err}")
    panels = motion_panels(frame, path, r, pose, lengths, perceived)
    tables = _cue_tables(summary, perception)
    if not_perceived is not None:
        tables.append(not_perceived)

    title = f"cue run — {summary.get('rig', r.name)} / {_cueing_name(summary, '?')}"
    return ReportContent(
        kind="cue",
        title=title,
        t=t,
        motion=RigMotion(r, t, pose),
        panels=panels,
        tables=tuple(tables),
        config=tuple(_config_tables(run_dir, path, summary, r)),
        headline=_cue_headline(summary, t),
        source_dir=str(run_dir),
    )


#: Display unit and factor from SI of the cue-quality axes.
AXIS_UNITS = {**{a: ("m/s²", 1.0) for a in ("fx", "fy", "fz")}, **{a: ("deg/s", float(np.degrees(1.0))) for a in "pqr"}}
LIMIT_UNITS = {"min_length": "m", "max_length": "m", "max_velocity": "m/s", "max_acceleration": "m/s²"}
#: Row labels of the demo's closed-loop ``tracking`` summary.
TRACKING_LABELS = {
    "plant": "plant",
    "controller": "controller",
    "control_rate_hz": "control rate (Hz)",
    "e_p_mm": "e_p, paper 002 eq. 54 (mm)",
    "e_v_mm_s": "e_v, paper 002 eq. 54 (mm/s)",
    "max_abs_error_mm": "largest |L_D − L| (mm)",
    "peak_current_pct": "peak servovalve current (% of i_max)",
    "measured_limit_violations": "limit violations of the measured motion",
}
#: Summary fields shown by a table of their own (the others are listed as they are).
_SHOWN = {
    "kind",
    "rig",
    "washout",
    "cueing",
    "source",
    "duration_s",
    "samples",
    "peak_stroke_use_pct",
    "peak_velocity_use_pct",
    "peak_acceleration_use_pct",
    "peak_elongation_m",
    "within_limits",
    "violations",
    "cue_quality",
    "false_cues",
    "columns",
    "tracking",
}


def _cue_headline(summary: dict, t: np.ndarray) -> tuple:
    out = [("duration", f"{t[-1] - t[0]:g} s", "")]
    if len(t) > 1:
        out.append(("samples", f"{len(t)} at {1 / np.median(np.diff(t)):.4g} Hz", ""))
    violations = summary.get("violations", [])
    out.append(
        (
            "actuator limits",
            "all within" if not violations else f"{len(violations)} violation(s)",
            "ok" if not violations else "bad",
        )
    )
    stroke = summary.get("peak_stroke_use_pct")
    if stroke:
        j = int(np.argmax(stroke))
        out.append(("peak stroke use", f"{stroke[j]:.0f} % (actuator {j + 1})", "ok" if stroke[j] < 100 else "bad"))
    quality = summary.get("cue_quality")
    score = quality.get("score") if isinstance(quality, dict) else None
    if isinstance(score, (int, float)):  # issue 11 item 4; absent from older runs
        out.append(("cue score", f"{score:.2f} (0 perfect, 1 = motionless simulator)", "ok" if score < 1 else "bad"))
    return tuple(out)


def _cue_tables(summary: dict, perception: str = DEFAULT_MODEL) -> list[Table]:
    tables = [t for t in (_use_table(summary),) if t is not None]
    tables.append(_violations_table(summary.get("violations", [])))
    if isinstance(summary.get("cue_quality"), dict):
        tables.append(_quality_table(summary["cue_quality"]))
    if isinstance(summary.get("false_cues"), dict):
        tables.append(_false_cue_table(summary["false_cues"], perception))
    tracking = summary.get("tracking")
    if isinstance(tracking, dict):
        rows = tuple(
            (TRACKING_LABELS.get(k, k), short(v) if not isinstance(v, float) else f"{v:.4g}")
            for k, v in tracking.items()
        )
        tables.append(
            Table(
                "Tracking (closed loop on the plant)",
                ("quantity", "value"),
                rows,
                "Errors of the measured actuator lengths against the washout's desired ones.",
            )
        )
    other = [(k, short(v)) for k, v in summary.items() if k not in _SHOWN]
    if other:
        tables.append(Table("Other summary fields", ("field", "value"), tuple(other)))
    return tables


def _use_table(summary: dict) -> Table | None:
    per_actuator = [
        ("peak_stroke_use_pct", "peak stroke use (%)"),
        ("peak_velocity_use_pct", "peak velocity use (%)"),
        ("peak_acceleration_use_pct", "peak acceleration use (%)"),
    ]
    present = [(k, h) for k, h in per_actuator if isinstance(summary.get(k), list) and len(summary[k]) == 6]
    if not present:
        return None
    header = ("actuator", *(h for _, h in present))
    elong = summary.get("peak_elongation_m")
    if isinstance(elong, list) and len(elong) == 6:
        header += ("peak elongation (mm)",)
    rows = []
    for j in range(6):
        row = [str(j + 1), *(pct(summary[k][j]) for k, _ in present)]
        if len(header) > len(present) + 1:
            row.append(f"{1000 * elong[j]:.1f}")
        rows.append(tuple(row))
    return Table(
        "Actuator use", header, tuple(rows), "Use of the travel (or limit) available; 100 % = a limit reached."
    )


def _violations_table(violations: list) -> Table:
    rows = []
    for v in violations:
        unit = LIMIT_UNITS.get(v.get("limit"), "")
        rows.append(
            (
                str(v.get("actuator")),
                str(v.get("limit")),
                num(v.get("t_start"), ".3f"),
                num(v.get("t_end"), ".3f"),
                num(v.get("t_worst"), ".3f"),
                f"{num(v.get('value'), '.4g')} {unit}",
                f"{num(v.get('bound'), '.4g')} {unit}",
                Cell(f"{num(v.get('excess'), '.4g')} {unit}", 1.5),
            )
        )
    return Table(
        "Limit violations",
        ("actuator", "limit", "t start (s)", "t end (s)", "t worst (s)", "worst value", "bound", "excess"),
        tuple(rows),
        "" if rows else "None: every actuator stayed within its stroke, velocity and acceleration limits.",
    )


def delay_text(delay_s: float | None, at_search_limit: bool = False) -> str:
    """A cue delay (s) for a table: 2 decimals; at the search limit, a bound (``≥ 2.00``, ``≤ -2.00``).

    :func:`motionbase.cueing.quality.cue_quality` flags a delay whose
    cross-correlation peak lay on the edge of the ±``max_delay`` search window:
    the true delay is at least that long, in that direction (> 0: the
    simulator lags; < 0: it leads).

    Examples
    --------
    >>> delay_text(0.123), delay_text(2.0, True), delay_text(-2.0, True), delay_text(None)
    ('0.12', '≥ 2.00', '≤ -2.00', '–')
    """
    text = num(delay_s, ".2f")
    if at_search_limit and delay_s is not None:
        text = ("≥ " if delay_s > 0 else "≤ ") + text
    return text


def _quality_table(quality: dict) -> Table:
    rows = []
    for axis, q in quality.items():
        if not isinstance(q, dict):  # "score": one number over all axes, in the headline
            continue
        unit, scale = AXIS_UNITS.get(axis, ("", 1.0))
        row = [axis, unit]
        for side in ("raw", "perceived"):
            s = q.get(side, {})
            rms = s.get("rms_error")
            row += [
                num(None if rms is None else rms * scale),
                num(s.get("correlation"), ".2f"),
                delay_text(s.get("delay_s"), bool(s.get("delay_at_search_limit"))),
            ]
        rows.append(tuple(row))
    return Table(
        "Cue quality",
        (
            "cue",
            "unit",
            "rms error",
            "correlation",
            "delay (s)",
            "perceived rms error",
            "perceived correlation",
            "perceived delay (s)",
        ),
        tuple(rows),
        "Simulator cue at the pilot's head against the vehicle's; 'perceived' through the "
        "vestibular model. Delay > 0: the simulator lags; ≥ or ≤ marks a delay at the limit of the search "
        "(at least that long).",
    )


def _false_cue_table(false: dict, perception: str = DEFAULT_MODEL) -> Table:
    rows = []
    for axis, q in false.items():
        unit, scale = AXIS_UNITS.get(axis, ("", 1.0))
        row = [axis]
        for side in ("raw", "perceived"):
            s = q.get(side, {})
            thr = s.get("threshold")
            row += [
                f"{num(None if thr is None else thr * scale)} {unit}",
                str(s.get("count", "–")),
                num(s.get("total_duration_s"), ".2f"),
                num(None if s.get("fraction") is None else 100 * s["fraction"], ".1f"),
            ]
        rows.append(tuple(row))
    return Table(
        "False cues",
        (
            "cue",
            "threshold",
            "count",
            "duration (s)",
            "of run (%)",
            "perceived threshold",
            "perceived count",
            "perceived duration (s)",
            "perceived of run (%)",
        ),
        tuple(rows),
        "Intervals where the simulator cue exceeds the threshold with a sign other than the "
        "vehicle's (or where the vehicle has no cue); specific force as the deviation from 1 g at rest. "
        f"'Perceived': both through the vestibular model {perception}; these intervals are shaded red on "
        "the perceived-cue plots.",
    )


def _config_tables(run_dir: Path, table: Path, summary: dict, rig: StewartRig) -> list[Table]:
    run = [
        ("kind", "cue run"),
        ("directory", str(run_dir.resolve())),
        ("data", table.name),
        ("rig", str(summary.get("rig", rig.name))),
        ("cueing", _cueing_name(summary, "–")),
        ("vehicle source", str(summary.get("source", "not recorded in summary.json"))),
        ("report", version_text()),
    ]
    tables = [Table("Run", ("", ""), tuple(run)), rig_table(rig)]
    washout = summary.get("washout")
    cueing = summary.get("cueing")
    if isinstance(cueing, dict) and isinstance(cueing.get("parameters"), dict):
        title = f"Cueing ({cueing.get('algorithm', '?')})"
        rows = tuple((k, short(v)) for k, v in flatten(cueing["parameters"]))
        tables.append(Table(title, ("", ""), rows, "As recorded in summary.json (SI units)."))
    elif washout:
        try:
            data, where = presets.load_toml("washout", washout, "washout")
        except ConfigError as err:
            tables.append(Table("Washout", ("", ""), (("name", str(washout)),), f"Parameters not shown: {err}"))
        else:
            tables.append(Table("Washout", ("", ""), tuple((k, short(v)) for k, v in flatten(data)), f"From {where}."))
    described = summary.get("columns")
    if isinstance(described, dict):
        tables.append(
            Table(
                f"Columns of {table.name}", ("", ""), tuple((k, str(v)) for k, v in described.items()), collapsed=True
            )
        )
    return tables


def _cueing_name(summary: dict, missing: str) -> str:
    """``algorithm / name`` from the summary's cueing block, or the washout name older summaries record."""
    cueing = summary.get("cueing")
    if isinstance(cueing, dict) and cueing.get("name"):
        return f"{cueing.get('algorithm', '?')} {cueing['name']}"
    return str(summary.get("washout", missing))


def _is_cue_run(run_dir: Path, summary: dict | None) -> bool:
    """A cue run written before summaries carried a kind: cue quality in the summary, beside a cue table."""
    return summary is not None and "cue_quality" in summary and table_path(run_dir, "cue") is not None


register_run_kind("cue", cue_content, detect=_is_cue_run)
