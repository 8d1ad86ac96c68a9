"""Report content of a cue run (:func:`motionbase.cueing.pipeline.write_cue_run`), registered as run kind ``cue``.

A cue run directory holds ``summary.json`` (:func:`~motionbase.cueing.pipeline.cue_summary`)
and ``cue.parquet`` or ``cue.csv`` (columns :data:`~motionbase.cueing.pipeline.CUE_COLUMNS`).
Its report shows the platform poses in 3D beside the vehicle's attitude
(``ReportContent.attitude``, :func:`vehicle_attitude`); vehicle against
simulator cues, raw and as the pilot perceives them (:func:`perceived_panels`:
both through the vestibular model, with the false-cue intervals of
:func:`motionbase.cueing.quality.false_cues` shaded), the vehicle's attitude and
heading (:func:`attitude_panels`), actuator lengths, velocities and
accelerations against the limits, the pose; actuator use, limit violations, cue
quality and false cues; a classical washout in engineering form (natural
frequency, damping, break frequencies: :func:`washout_table`).

The perceived cues are computed when the report is built, from the vehicle
and simulator columns of the cue table, so every cue run has them, whenever it
was written.

A long table is read bounded (:func:`read_cue_table`): only the columns the
report draws, and above :data:`REPORT_ROWS` rows every k-th row only, batch by
batch, so the report of a 10⁷-row run takes the memory of a 2·10⁵-row one.  The
tables (use, violations, quality, false cues) come from ``summary.json``, which
holds the whole run's; the plots and the perceived cues (filtered at the
decimated interval) show the rows read, and the headline says so.

The demo (:func:`motionbase.experiments.demo.run_demo`) writes a cue run too,
with the closed loop's results added: the columns ``error_1..6`` (m, the
tracking-error panel), ``measured_length_1..6`` (m, against the desired
lengths) and ``current_1..6`` (A, the servovalve currents, drawn in mA), and
the summary's ``tracking`` and ``run_time_s`` (tables of their own).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from motionbase.cueing import quality as cq
from motionbase.cueing.perception import AXES, DEFAULT_MODEL, VestibularModel, perceive, rest_output, vestibular_model
from motionbase.cueing.pipeline import CUE_COLUMNS
from motionbase.cueing.washout import load_washout
from motionbase.cueing.washout import parameters as washout_parameters
from motionbase.cueing.washout_table import is_washout, washout_table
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
    VehicleAttitude,
    register_run_kind,
)
from motionbase.report.tables import (
    ACTUATOR_COLOURS,
    AXIS_COLOURS,
    POSE_NAMES,
    SIMULATOR_COLOUR,
    VEHICLE_COLOUR,
    actuator_panel,
    check_rig_matches,
    columns,
    field_rows,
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
    "REPORT_ROWS",
    "CueTable",
    "FALSE_CUE_COLOUR",
    "LIMIT_UNITS",
    "TRACKING_LABELS",
    "attitude_panels",
    "cue_content",
    "delay_text",
    "false_cue_shading",
    "motion_panels",
    "perceived_panels",
    "perception_name",
    "read_cue_table",
    "vehicle_attitude",
]

#: Translucent red of the false-cue shading.
FALSE_CUE_COLOUR = "rgba(214, 39, 40, 0.18)"
#: Column suffixes of the cue axes, in the order of :data:`motionbase.cueing.perception.AXES`.
_CUE_NAMES = ("f_x", "f_y", "f_z", "p", "q", "r")
#: Rows at most (about) that a report reads of a cue table; a longer one is read every k-th row.  The
#: plots show no more than a few thousand points per trace after all, and 2·10⁵ rows of the ~50 columns
#: are ~80 MB: the report of any run stays far below 1 GB.
REPORT_ROWS = 200_000
#: Rows per batch of a long table's bounded read (~5 MB of the columns read).
_BATCH_ROWS = 16_384
#: The columns a report reads: the pipeline's and the demo's closed loop (``motion_panels``).
_REPORT_COLUMNS = frozenset(
    [*CUE_COLUMNS, *(f"{stem}_{j}" for stem in ("error", "measured_length", "current") for j in range(1, 7))]
)


@dataclass(frozen=True)
class CueTable:
    """A cue table as the report reads it: ``frame`` (every ``step``-th of the file's ``rows`` rows)."""

    frame: pd.DataFrame
    rows: int
    step: int


def read_cue_table(path: Path, max_rows: int | None = None) -> CueTable:
    """A run's cue table, bounded: the whole file up to ``max_rows`` rows, else every k-th row of the report's columns.

    Up to ``max_rows`` the frame is :func:`~motionbase.report.tables.read_table`'s, all
    columns.  Above, ``k = ceil(rows/max_rows)`` and the rows ``0, k, 2k, …`` of the
    columns the report reads are kept, the file read batch by batch (Parquet row groups,
    CSV chunks); ``t`` is checked over every row (finite, increasing), the other columns
    over the rows kept.  ``max_rows`` defaults to :data:`REPORT_ROWS`.

    Raises
    ------
    DataError
        The file cannot be read, or ``t`` is non-finite or does not increase (naming the row).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = Path(folder) / "cue.parquet"
    ...     pd.DataFrame({"t": np.arange(10.0), "length_1": np.ones(10), "note": 1}).to_parquet(path)
    ...     table = read_cue_table(path, max_rows=4)
    >>> table.rows, table.step, table.frame["t"].tolist(), list(table.frame.columns)
    (10, 3, [0.0, 3.0, 6.0, 9.0], ['t', 'length_1'])
    """
    try:
        rows = pq.ParquetFile(path).metadata.num_rows if path.suffix == ".parquet" else _csv_rows(path)
    except Exception as err:  # pyarrow raises many kinds; all mean "unreadable"
        raise DataError(f"{path}: cannot read: {err}") from None
    step = max(1, math.ceil(rows / (REPORT_ROWS if max_rows is None else max_rows)))
    if step == 1:
        frame = read_table(path)
        return CueTable(frame, len(frame), 1)  # len: a CSV's line count may include blank lines
    try:
        batches = _parquet_batches(path) if path.suffix == ".parquet" else _csv_batches(path)
        parts, offset, last_t = [], 0, -math.inf
        for t, rows_of in batches:
            last_t = _check_t(t, offset, last_t, path)
            parts.append(rows_of(np.arange((-offset) % step, t.size, step)))  # a copy of the rows kept only
            offset += t.size
    except DataError:
        raise
    except Exception as err:  # pyarrow and pandas raise many kinds; all mean "unreadable"
        raise DataError(f"{path}: cannot read: {err}") from None
    return CueTable(pd.concat(parts, ignore_index=True), rows, step)


def _csv_rows(path: Path) -> int:
    """Data rows of a CSV file: its lines less the header, counted in blocks."""
    lines, last = 0, b"\n"
    with path.open("rb") as f:
        while block := f.read(1 << 20):
            lines += block.count(b"\n")
            last = block[-1:]
    return max(lines + (last != b"\n") - 1, 0)  # a last line without its newline counts too


_Batch = tuple[np.ndarray | None, Callable[[np.ndarray], pd.DataFrame]]  # its t (None: no column), rows by index


def _parquet_batches(path: Path) -> Iterator[_Batch]:
    # No pre-buffering: with it pyarrow reads ahead every row group's columns, i.e. the whole file.
    file = pq.ParquetFile(path, pre_buffer=False)
    names = [n for n in file.schema_arrow.names if n in _REPORT_COLUMNS]
    for batch in file.iter_batches(batch_size=_BATCH_ROWS, columns=names):
        t = batch.column("t").to_numpy(zero_copy_only=False).astype(float) if "t" in names else None
        yield t, lambda keep, b=batch: b.take(pa.array(keep)).to_pandas()


def _csv_batches(path: Path) -> Iterator[_Batch]:
    for chunk in pd.read_csv(path, chunksize=_BATCH_ROWS, usecols=lambda name: name in _REPORT_COLUMNS):
        t = chunk["t"].to_numpy(dtype=float) if "t" in chunk.columns else None
        yield t, lambda keep, c=chunk: c.iloc[keep].reset_index(drop=True)


def _check_t(t: np.ndarray | None, offset: int, last_t: float, path: Path) -> float:
    """Check one batch's ``t`` (finite, increasing from the last batch's ``last_t``); its last value."""
    if t is None:
        raise DataError(f"{path}: missing column 't'")
    if t.size == 0:
        return last_t
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise DataError(f"{path}: column 't': non-finite value at row {offset + int(bad[0])}")
    steps = np.diff(np.concatenate([[last_t], t]))
    if not np.all(steps > 0):
        raise DataError(f"{path}: column 't': must increase, fails at row {offset + int(np.argmin(steps > 0))}")
    return float(t[-1])


def motion_panels(
    frame: pd.DataFrame,
    path: Path,
    rig: StewartRig,
    pose: np.ndarray,
    lengths: np.ndarray,
    perceived: tuple[Panel, ...] = (),
    current_limit_a: float | None = None,
) -> tuple[Panel, ...]:
    """The time-series panels of whatever a run's table holds, in the columns of
    :data:`motionbase.cueing.pipeline.CUE_COLUMNS` (plus the demo's closed-loop columns, when present).

    Vehicle against simulator specific force (m/s²) and rate (deg/s) per axis;
    the vehicle's attitude (:func:`attitude_panels`); the ``perceived`` panels
    (:func:`perceived_panels`); actuator lengths, velocities and accelerations
    against the rig's limits (velocity and acceleration limits far beyond the
    data named in the title instead, :func:`~motionbase.report.tables.actuator_panel`);
    platform pose; then, from the demo's closed loop, tracking errors
    (``error_1..6``, m), measured against desired lengths (``measured_length_1..6``,
    m) and servovalve currents (``current_1..6``, A; drawn in mA, against
    ``±current_limit_a`` when given).  Shared by the run kinds whose tables use these names.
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
    attitude = vehicle_attitude(frame, path)
    if attitude is not None:
        panels += attitude_panels(attitude)
    panels += perceived
    t_ends = np.array([t[0], t[-1]])
    panels.append(actuator_panel("actuator lengths", "m", lengths, t_ends, lim.min_length, lim.max_length, wide=True))
    for column, title, unit, limit in (
        ("velocity", "actuator velocities", "m/s", lim.max_velocity),
        ("acceleration", "actuator accelerations", "m/s²", lim.max_acceleration),
    ):
        cols = [f"{column}_{j}" for j in range(1, 7)]
        if present(cols):
            values = columns(frame, cols, path)
            panels.append(actuator_panel(title, unit, values, t_ends, -limit, limit, legend=False, off_scale=True))
    panels += pose_panels(pose)
    panels += _closed_loop_panels(frame, path, lengths, t_ends, current_limit_a)
    return tuple(panels)


def _closed_loop_panels(
    frame: pd.DataFrame, path: Path, desired: np.ndarray, t_ends: np.ndarray, current_limit_a: float | None
) -> list[Panel]:
    """The demo's closed loop on the plant: tracking errors, measured against desired lengths, valve currents."""

    def numbered(stem: str) -> np.ndarray | None:
        names = [f"{stem}_{j}" for j in range(1, 7)]
        return columns(frame, names, path) if all(n in frame.columns for n in names) else None

    def six(values: np.ndarray, what: str = "", dash: str | None = None) -> tuple[Series, ...]:
        return tuple(
            Series(f"actuator {j + 1}{what}", values[:, j], ACTUATOR_COLOURS[j], dash, group=f"actuator {j + 1}")
            for j in range(6)
        )

    panels = []
    errors = numbered("error")
    if errors is not None:
        panels.append(Panel("tracking errors (L_D − L)", "mm", six(1000 * errors), wide=True))
    measured = numbered("measured_length")
    if measured is not None:
        # Same colour per actuator, desired dotted under the measured line: they coincide to within the
        # tracking error (the panel above), so this shows the plant followed, not by how much.  No legend:
        # the lengths panel's names the colours, and twelve entries would cover the title.
        panels.append(
            Panel(
                "measured (solid) and desired (dotted) actuator lengths",
                "m",
                six(measured, " measured") + six(desired, " desired", "dot"),
                wide=True,
                legend=False,
            )
        )
    current = numbered("current")
    if current is not None:
        title = "servovalve currents"
        if current_limit_a is not None and current_limit_a > 0:
            i_max = 1000 * current_limit_a
            panels.append(actuator_panel(title, "mA", 1000 * current, t_ends, -i_max, i_max, wide=True, off_scale=True))
        else:
            panels.append(Panel(title, "mA", six(1000 * current), wide=True))
    return panels


def vehicle_attitude(frame: pd.DataFrame, path: Path) -> VehicleAttitude | None:
    """The vehicle's attitude from the ``vehicle_roll``, ``vehicle_pitch``, ``vehicle_yaw`` columns (rad), or None.

    Raises
    ------
    DataError
        A non-finite attitude value.
    """
    names = [f"vehicle_{a}" for a in ("roll", "pitch", "yaw")]
    if not all(n in frame.columns for n in names):
        return None
    a = columns(frame, names, path)
    return VehicleAttitude(columns(frame, ["t"], path)[:, 0], a[:, 0], a[:, 1], a[:, 2])


def attitude_panels(attitude: VehicleAttitude) -> list[Panel]:
    """The vehicle's bank and pitch (deg), and its heading (deg, unwrapped), side by side.

    Two panels, not one: a turn's heading sweeps hundreds of degrees and would
    flatten a 25° bank on a shared axis.  The heading is unwrapped so that a turn
    through north is one line, not a jump of 360°.
    """
    roll, pitch = np.degrees(attitude.roll), np.degrees(attitude.pitch)
    heading = np.degrees(np.unwrap(attitude.yaw))
    return [
        Panel(
            "vehicle attitude",
            "deg",
            (Series("roll (bank)", roll, AXIS_COLOURS[0]), Series("pitch", pitch, AXIS_COLOURS[1])),
        ),
        Panel("vehicle heading (yaw, unwrapped)", "deg", (Series("yaw", heading, AXIS_COLOURS[2]),)),
    ]


def _current_limit(frame: pd.DataFrame, summary: dict) -> float | None:
    """The servovalves' rated current i_max (A) of a demo run, from its peak current and that peak's share of i_max.

    The demo's summary records the peak as ``tracking.peak_current_pct`` (% of
    i_max) and its table the currents (``current_1..6``, A), not i_max itself.
    """
    tracking = summary.get("tracking")
    share = tracking.get("peak_current_pct") if isinstance(tracking, dict) else None
    names = [f"current_{j}" for j in range(1, 7)]
    if not isinstance(share, (int, float)) or share <= 0 or not all(n in frame.columns for n in names):
        return None
    peak = float(np.nanmax(np.abs(frame[names].to_numpy(dtype=float))))
    return peak / (share / 100.0) if peak > 0 else None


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
    table = read_cue_table(path)
    frame = table.frame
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
    panels = motion_panels(frame, path, r, pose, lengths, perceived, _current_limit(frame, summary))
    tables = _cue_tables(summary, perception)
    if not_perceived is not None:
        tables.append(not_perceived)

    title = f"cue run — {summary.get('rig', r.name)} / {_cueing_name(summary, '?')}"
    return ReportContent(
        kind="cue",
        title=title,
        t=t,
        motion=RigMotion(r, t, pose),
        attitude=vehicle_attitude(frame, path),
        panels=panels,
        tables=tuple(tables),
        config=tuple(_config_tables(run_dir, path, summary, r)),
        headline=_cue_headline(summary, t, table.rows, table.step),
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


def _cue_headline(summary: dict, t: np.ndarray, rows: int | None = None, step: int = 1) -> tuple:
    """The headline; ``t`` the rows read, every ``step``-th of the table's ``rows`` (:func:`read_cue_table`)."""
    out = [("duration", f"{t[-1] - t[0]:g} s", "")]
    if len(t) > 1:
        count = len(t) if rows is None else rows
        shown = "" if step == 1 else f" (plotted: every {step}th, {len(t)})"
        out.append(("samples", f"{count} at {step / np.median(np.diff(t)):.4g} Hz{shown}", ""))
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
        rows: list[tuple[str, str]] = []
        for key, value in tracking.items():  # a known row's label names its unit; others get theirs from the key
            rows += [(TRACKING_LABELS[key], _value(value))] if key in TRACKING_LABELS else field_rows(key, value)
        # A key-value list: its cells are prose and numbers of different lengths, a two-column grid spreads them.
        tables.append(
            Table(
                "Tracking (closed loop on the plant)",
                ("", ""),
                tuple(rows),
                "Errors of the measured actuator lengths against the washout's desired ones.",
            )
        )
    run_time = summary.get("run_time_s")
    if isinstance(run_time, dict):
        stages = tuple((str(k), f"{v:.3g} s" if isinstance(v, (int, float)) else short(v)) for k, v in run_time.items())
        tables.append(Table("Run time", ("", ""), stages, "Wall time of each stage of the run that wrote it."))
    other = [r for k, v in summary.items() if k not in _SHOWN and k != "run_time_s" for r in field_rows(k, v)]
    if other:
        tables.append(Table("Other summary fields", ("", ""), tuple(other)))
    return tables


def _value(v: object) -> str:
    """A tracking value whose label names its unit: floats to 4 significant digits."""
    return f"{v:.4g}" if isinstance(v, float) else short(v)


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
        if isinstance(elong, list) and len(header) > len(present) + 1:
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
    """A cue delay (s) for a table: 2 decimals, a true minus; at the search limit a bound (``≥ 2.00``, ``≤ −2.00``).

    :func:`motionbase.cueing.quality.cue_quality` flags a delay whose
    cross-correlation peak lay on the edge of the ±``max_delay`` search window:
    the true delay is at least that long, in that direction (> 0: the
    simulator lags; < 0: it leads), so a lead at the limit is at most −2 s.

    Examples
    --------
    >>> delay_text(0.123), delay_text(2.0, True), delay_text(-2.0, True), delay_text(-0.5), delay_text(None)
    ('0.12', '≥ 2.00', '≤ −2.00', '−0.50', '–')
    """
    if delay_s is None:
        return "–"
    text = f"{delay_s:.2f}".replace("-", "−")
    if at_search_limit:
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
                num(s.get("correlation"), ".2f").replace("-", "−"),  # the same minus sign as the delays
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
        params = cueing["parameters"]
        if cueing.get("algorithm") == "classical" and is_washout(params):
            tables += washout_table(params, "As recorded in summary.json.")
        else:
            title = f"Cueing ({cueing.get('algorithm', '?')})"
            rows = tuple((k, short(v)) for k, v in flatten(params))
            tables.append(Table(title, ("", ""), rows, "As recorded in summary.json (SI units)."))
    elif washout:
        try:
            model = load_washout(washout)
        except ConfigError as err:
            tables.append(Table("Washout", ("", ""), (("name", str(washout)),), f"Parameters not shown: {err}"))
        else:
            tables += washout_table(washout_parameters(model), f"The preset or file {washout!r}, loaded now.")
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
