"""Report content of a drive log (what ``motionbase drive`` writes), registered as run kind ``drive``.

The live loop (:func:`motionbase.live.loop.drive`) logs its actuator
setpoints through a file sink (:class:`motionbase.live.sinks.LogFileSink`,
``--sink file:drive.csv``) and its loop statistics with
:func:`motionbase.live.loop.write_stats` (``--stats stats.json``).  A
directory holding such a log is a run of kind ``drive``, with or without
``summary.json`` (:func:`find_drive_files` finds the files).  Its report shows
the rig in 3D by forward kinematics of the logged lengths; lengths, velocities
and accelerations against the limits (limits far beyond the data named in the
panel's title instead, :func:`motionbase.report.tables.actuator_panel`), the
pose, the loop's tick interval; the statistics as tables.  The log records no
vehicle motion, so the report has no attitude indicator.

A log carries its run id in a header line and, when the loop ended, an end
marker (:func:`motionbase.live.sinks.log_markers`).  A log with a header but no
end marker is an incomplete run (the process was killed): the report's headline
says "incomplete run (not parked)" (:func:`drive_log_warning`, which the
command line prints as a warning too).  Statistics whose ``run_id`` is not the
log's are refused: they belong to another run.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from motionbase.cueing import quality as cq
from motionbase.errors import DataError, MotionbaseError
from motionbase.io import SUMMARY_FILE
from motionbase.live.sinks import LOG_COMMENT, log_markers, read_actuator_log
from motionbase.platform.kinematics import forward_kinematics_series
from motionbase.platform.loader import load_stewart_rig
from motionbase.platform.rig import StewartRig
from motionbase.report.content import Panel, ReportContent, RigArgument, RigMotion, Series, Table, register_run_kind
from motionbase.report.tables import (
    LIMIT_COLOUR,
    actuator_panel,
    check_rig_matches,
    kv_table,
    num,
    pct,
    pose_panels,
    read_json_object,
    read_summary,
    resolve_rig,
    rig_table,
    short,
    verdict,
    version_text,
)

__all__ = [
    "DEFAULT_DRIVE_RIG",
    "DRIVE_HEADER",
    "DRIVE_LOG",
    "DRIVE_STATS",
    "FK_MAX_SAMPLES",
    "INCOMPLETE_RUN",
    "backward_rates",
    "drive_content",
    "drive_log_warning",
    "find_drive_files",
]


#: The first line of what ``motionbase drive --sink file:PATH`` writes (:class:`motionbase.live.sinks.LogFileSink`).
DRIVE_HEADER = "t," + ",".join(f"length_{j}" for j in range(1, 7))
#: The names of the log and of the loop statistics looked for first.
DRIVE_LOG = "drive.csv"
DRIVE_STATS = "stats.json"
#: The rig assumed when neither the caller nor the run names one.
DEFAULT_DRIVE_RIG = "electric-6dof"
#: Forward kinematics on at most this many samples of a drive log (the rest of the pose plot is interpolated).
FK_MAX_SAMPLES = 20000
#: What the report and the command line say of a log without an end marker.
INCOMPLETE_RUN = "incomplete run (not parked)"


def _header_line(path: Path) -> tuple[int, str]:
    """The CSV header of a log and its line number: the first line that is not a ``#`` comment."""
    try:
        with open(path, encoding="ascii", errors="replace") as fh:
            for number, line in enumerate(fh, start=1):
                if not line.startswith(LOG_COMMENT) or number > 8:
                    return number, line.strip()
    except OSError:
        pass
    return 1, ""


def _first_line(path: Path) -> str:
    return _header_line(path)[1]


def drive_log_warning(log: str | Path, stats: dict | None = None) -> str | None:
    """Why a drive log is not a complete, parked run (None when it is, or cannot tell).

    A log with a header line but no end marker: :data:`INCOMPLETE_RUN` (the
    process was killed or the machine failed before the loop ended).  An end
    marker, or statistics, saying ``parked=false``: the loop ended without
    parking (an e-stop or a fault).  A log from before headers existed, without
    statistics: None.

    Raises
    ------
    DataError
        The statistics' ``run_id`` is not the log's (they belong to another run).
    """
    markers = log_markers(log)
    header, end = markers["header"], markers["end"]
    stats = stats or {}
    log_id, stats_id = (header or {}).get("run_id"), stats.get("run_id")
    if log_id and isinstance(stats_id, str) and stats_id != log_id:
        raise DataError(
            f"{log}: run_id {log_id} is not that of the statistics beside it ({stats_id}); they are from another run"
        )
    if header is not None and end is None:
        return INCOMPLETE_RUN
    if (end is not None and not end["parked"]) or stats.get("parked") is False:
        return "run ended without parking (e-stop or fault)"
    return None


def _is_drive_stats(path: Path) -> bool:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(data, dict) and (data.get("kind") == "drive" or {"rate_hz", "ticks", "modes"} <= set(data))


def find_drive_files(run_dir: str | Path) -> tuple[Path | None, Path | None]:
    """The drive log and loop statistics of a directory (either may be None).

    The log is ``drive.csv``, else the one ``*.csv`` whose first line is
    :data:`DRIVE_HEADER`; the statistics are ``stats.json``, else the one
    ``*.json`` (not ``summary.json``) that ``motionbase drive --stats`` wrote
    (``"kind": "drive"``, or older files with ``rate_hz``, ``ticks``, ``modes``).

    Raises
    ------
    DataError
        Several candidate logs, or several candidate statistics files.
    """
    run_dir = Path(run_dir)
    log: Path | None = run_dir / DRIVE_LOG
    if not (run_dir / DRIVE_LOG).is_file():
        found = sorted(p for p in run_dir.glob("*.csv") if p.is_file() and _first_line(p) == DRIVE_HEADER)
        if len(found) > 1:
            raise DataError(
                f"{run_dir}: several drive logs ({', '.join(p.name for p in found)}); "
                f"keep one per directory or name it {DRIVE_LOG}"
            )
        log = found[0] if found else None
    stats: Path | None = run_dir / DRIVE_STATS
    if not (run_dir / DRIVE_STATS).is_file():
        found = sorted(
            p for p in run_dir.glob("*.json") if p.is_file() and p.name != SUMMARY_FILE and _is_drive_stats(p)
        )
        if len(found) > 1:
            raise DataError(
                f"{run_dir}: several drive statistics files ({', '.join(p.name for p in found)}); "
                f"keep one per directory or name it {DRIVE_STATS}"
            )
        stats = found[0] if found else None
    return log, stats


def _drive_rig(rig: RigArgument, summary: dict, stats: dict, where: Path) -> tuple[StewartRig, str]:
    """The rig of a drive run, and where its name came from."""
    if isinstance(rig, StewartRig):
        return rig, "given"
    for name, origin in (
        (rig, "given"),
        (summary.get("rig"), "from summary.json"),
        (stats.get("rig"), "from the statistics"),
    ):
        if name:
            return resolve_rig(name, {}, str(where)), origin
    return load_stewart_rig(DEFAULT_DRIVE_RIG), "assumed (the run does not record it; pass `rig`)"


def backward_rates(values: np.ndarray, dt: float) -> np.ndarray:
    """``(v_k − v_{k−1}) / dt`` along axis 0, 0 at the first sample: the differences the safety stage bounds."""
    out = np.zeros_like(values)
    out[1:] = np.diff(values, axis=0) / dt
    return out


def drive_content(run_dir: Path, rig: RigArgument = None) -> ReportContent:
    """A directory holding a ``motionbase drive`` log as report content (files: :func:`find_drive_files`).

    The 3D view and the pose plots are the forward kinematics
    (:func:`motionbase.platform.kinematics.forward_kinematics_series`) of the logged
    lengths on the run's rig: the one given, else named by ``summary.json`` or
    the statistics (``rig``), else :data:`DEFAULT_DRIVE_RIG`.  Velocities and
    accelerations are backward differences at the loop's nominal period
    (``1/rate_hz`` of the statistics, else the median tick interval), as the
    safety stage (:mod:`motionbase.live.safety`) bounds them.

    Parameters
    ----------
    run_dir : the directory of the log.
    rig : the rig the loop drove; default as above.

    Raises
    ------
    DataError
        No log, a malformed log (header, too few samples, non-finite or
        non-increasing values), or lengths the rig cannot take (outside its
        stroke, or not placeable by its forward kinematics).
    ConfigError
        The rig cannot be loaded.
    """
    log, stats_path = find_drive_files(run_dir)
    if log is None:
        raise DataError(f"{run_dir}: no drive log ({DRIVE_LOG}, or a *.csv headed {DRIVE_HEADER})")
    stats = read_json_object(stats_path) if stats_path is not None else {}
    summary = read_summary(run_dir) if (run_dir / SUMMARY_FILE).is_file() else {}
    warning = drive_log_warning(log, stats)
    t, lengths = _read_log(log)
    r, rig_origin = _drive_rig(rig, summary, stats, run_dir)
    stride = max(1, math.ceil(len(t) / FK_MAX_SAMPLES))
    idx, pose_fk, pose = _poses(r, log, t, lengths, stride)

    rate = stats.get("rate_hz")
    dt = 1.0 / float(rate) if isinstance(rate, (int, float)) and rate > 0 else float(np.median(np.diff(t)))
    velocity = backward_rates(lengths, dt)
    acceleration = backward_rates(velocity, dt)
    run = [
        ("kind", "drive log"),
        ("directory", str(run_dir.resolve())),
        ("log", log.name),
        ("statistics", stats_path.name if stats_path else "none (motionbase drive --stats stats.json writes them)"),
        ("rig", f"{r.name} ({rig_origin})"),
        ("samples", f"{len(t)}"),
        (
            "3D view and pose",
            "forward kinematics of the logged lengths"
            + ("" if stride == 1 else f", every {stride}th sample (the pose plot interpolates)"),
        ),
        ("report", version_text()),
    ]
    return ReportContent(
        kind="drive",
        title=f"drive log — {r.name}",
        t=t,
        motion=RigMotion(r, t[idx], pose_fk),
        attitude=None,  # the log holds actuator lengths only (DRIVE_HEADER): no vehicle attitude to show
        panels=_drive_panels(r, t, lengths, velocity, acceleration, pose, dt),
        tables=(_use_table(r, lengths, velocity, acceleration, dt), *_drive_stats_tables(stats, stats_path)),
        config=(kv_table("Run", run), rig_table(r)),
        headline=((("run", warning, "bad"),) if warning else ()) + _drive_headline(r, t, lengths, stats, rate),
        source_dir=str(run_dir),
    )


def _read_log(log: Path) -> tuple[np.ndarray, np.ndarray]:
    """The log's times (N,) and lengths (N, 6), checked: header, two samples at least, finite, increasing t."""
    number, header = _header_line(log)
    if header != DRIVE_HEADER:
        raise DataError(f"{log}: line {number} must be {DRIVE_HEADER!r} (a six-actuator log as LogFileSink writes it)")
    t, lengths = read_actuator_log(log)
    if len(t) < 2:
        raise DataError(f"{log}: needs at least two samples, has {len(t)}")
    bad = ~np.isfinite(np.column_stack([t, lengths]))
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise DataError(f"{log}: line {row + number + 1}: column {DRIVE_HEADER.split(',')[col]!r}: non-finite value")
    if not np.all(np.diff(t) > 0):
        fails = int(np.argmin(np.diff(t) > 0)) + number + 2
        raise DataError(f"{log}: column 't': must increase, fails at line {fails}")
    return t, lengths


def _poses(
    r: StewartRig, log: Path, t: np.ndarray, lengths: np.ndarray, stride: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward kinematics of the logged lengths: the samples solved, their poses, and poses at every sample.

    Every ``stride``-th sample and the last are solved (warm-started along the
    log); the poses in between are interpolated.
    """
    lim = r.limits
    outside = (lengths < lim.min_length - 1e-9) | (lengths > lim.max_length + 1e-9)
    if outside.any():
        row, j = np.argwhere(outside)[0]
        raise DataError(
            f"{log}: line {row + _header_line(log)[0] + 1}: length_{j + 1} = {lengths[row, j]:.4g} m is outside "
            f"rig {r.name!r}'s "
            f"{lim.min_length[j]:.4g}…{lim.max_length[j]:.4g} m; pass the rig the run drove as `rig`"
        )
    idx = np.unique(np.r_[np.arange(0, len(t), stride), len(t) - 1])
    try:
        pose_fk, _ = forward_kinematics_series(r, lengths[idx])
    except MotionbaseError as err:
        raise DataError(
            f"{log}: the lengths are not poses of rig {r.name!r} ({err}); pass the rig the run drove as `rig`"
        ) from None
    check_rig_matches(r, t[idx], pose_fk, lengths[idx])
    pose = pose_fk if stride == 1 else np.column_stack([np.interp(t, t[idx], pose_fk[:, i]) for i in range(6)])
    return idx, pose_fk, pose


def _drive_panels(
    r: StewartRig,
    t: np.ndarray,
    lengths: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    pose: np.ndarray,
    dt: float,
) -> tuple[Panel, ...]:
    lim = r.limits
    t_ends = np.array([t[0], t[-1]])
    interval = np.r_[t[1] - t[0], np.diff(t)] * 1000
    return (
        actuator_panel("actuator lengths", "m", lengths, t_ends, lim.min_length, lim.max_length, wide=True),
        actuator_panel(
            "actuator velocities",
            "m/s",
            velocity,
            t_ends,
            -lim.max_velocity,
            lim.max_velocity,
            legend=False,
            off_scale=True,
        ),
        actuator_panel(
            "actuator accelerations",
            "m/s²",
            acceleration,
            t_ends,
            -lim.max_acceleration,
            lim.max_acceleration,
            legend=False,
            off_scale=True,
        ),
        *pose_panels(pose),
        Panel(
            "loop tick interval",
            "ms",
            (
                Series("tick interval", interval, "#444444"),
                Series("nominal", np.array([1000 * dt] * 2), LIMIT_COLOUR, "dash", t=t_ends),
            ),
        ),
    )


def _drive_headline(r: StewartRig, t: np.ndarray, lengths: np.ndarray, stats: dict, rate: float | None) -> tuple:
    lim = r.limits
    stroke = cq.stroke_use(lengths, lim.min_length, lim.max_length, r.neutral_lengths)
    headline = [
        ("duration", f"{t[-1] - t[0]:.3g} s", ""),
        ("ticks", f"{len(t)}" + (f" at {float(rate):g} Hz" if rate else ""), ""),
    ]
    if stats:
        headline.append(
            (
                "end",
                str(stats.get("exit_reason") or "–") + ("; parked" if stats.get("parked") else "; NOT parked"),
                "ok" if stats.get("parked") else "bad",
            )
        )
        jitter = stats.get("loop_jitter_us", {})
        if isinstance(jitter, dict) and jitter.get("p99") is not None:
            headline.append(("loop jitter p99", f"{jitter['p99']:.0f} µs", ""))
        latency = stats.get("packet_to_output_latency_ms", {})
        if isinstance(latency, dict) and latency.get("p99") is not None:
            headline.append(("latency p99", f"{latency['p99']:.2f} ms", ""))
    j = int(np.argmax(stroke))
    headline.append(("peak stroke use", f"{stroke[j]:.0f} % (actuator {j + 1})", "ok" if stroke[j] < 100 else "bad"))
    return tuple(headline)


def _use_table(r: StewartRig, lengths: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray, dt: float) -> Table:
    lim = r.limits
    stroke = cq.stroke_use(lengths, lim.min_length, lim.max_length, r.neutral_lengths)
    vel_use = 100 * np.max(np.abs(velocity), axis=0) / np.broadcast_to(lim.max_velocity, (6,))
    acc_use = 100 * np.max(np.abs(acceleration), axis=0) / np.broadcast_to(lim.max_acceleration, (6,))
    use_rows = tuple(
        (
            str(k + 1),
            pct(stroke[k]),
            pct(vel_use[k]),
            pct(acc_use[k]),
            f"{lengths[:, k].min():.4f}",
            f"{lengths[:, k].max():.4f}",
        )
        for k in range(6)
    )
    return Table(
        "Actuator use",
        (
            "actuator",
            "peak stroke use (%)",
            "peak velocity use (%)",
            "peak acceleration use (%)",
            "shortest (m)",
            "longest (m)",
        ),
        use_rows,
        f"From the log; velocities and accelerations are backward differences at the nominal "
        f"{1000 * dt:.3g} ms period, as the safety stage bounds them. 100 % = a limit reached. A drive "
        "starts and ends parked, by default at the bottom of the stroke less the safety margin, which "
        "counts as retraction.",
    )


def _drive_stats_tables(stats: dict, path: Path | None) -> list[Table]:
    """The loop statistics (:meth:`motionbase.live.loop.DriveStats.to_dict`) as tables."""
    if not stats:
        return [
            Table(
                "Loop statistics",
                ("", ""),
                (),
                "None: this run has no statistics file (motionbase drive --stats stats.json writes one).",
            )
        ]

    def pct3(d: object, unit: str, fmt: str) -> tuple[str, ...]:
        d = d if isinstance(d, dict) else {}
        return tuple(f"{num(d.get(q), fmt)} {unit}" for q in ("p50", "p99", "max"))

    ticks = stats.get("ticks") or 0
    rows = (
        ("loop jitter (|period − nominal|)", *pct3(stats.get("loop_jitter_us"), "µs", ".0f")),
        ("packet-to-output latency", *pct3(stats.get("packet_to_output_latency_ms"), "ms", ".3f")),
    )
    tables = [
        Table(
            "Loop timing",
            ("", "median", "99th percentile", "largest"),
            rows,
            f"{short(stats.get('ticks', '–'))} ticks at {short(stats.get('rate_hz', '–'))} Hz, "
            f"{short(stats.get('late_ticks', '–'))} late (more than a period behind).",
        ),
        kv_table(
            "Telemetry",
            [
                ("samples used", stats.get("samples_used", "–")),
                ("implausible (dropped)", stats.get("implausible", "–")),
                ("stale (dropped)", stats.get("dropped", "–")),
                ("out of order", stats.get("late", "–")),
                ("malformed", stats.get("malformed", "–")),
                ("washout resets", stats.get("washout_resets", "–")),
                *((f"source: {k}", v) for k, v in (stats.get("packets") or {}).items()),
            ],
        ),
    ]
    for key, title, first in (("modes", "Safety modes", "mode"), ("safety_flags", "Safety flags", "flag")):
        counts = stats.get(key)
        if isinstance(counts, dict):
            shares = tuple(
                (str(k), str(v), num(100 * v / ticks if ticks and isinstance(v, (int, float)) else None, ".1f"))
                for k, v in counts.items()
            )
            tables.append(Table(title, (first, "ticks", "of run (%)"), shares, "" if shares else "None raised."))
    tables.append(
        kv_table(
            "End of run",
            [
                ("exit reason", stats.get("exit_reason") or "–"),
                ("parked", verdict(stats.get("parked"), "yes", "no") if "parked" in stats else "–"),
                ("statistics file", path.name if path else "–"),
            ],
        )
    )
    return tables


def _is_drive_run(run_dir: Path, summary: dict | None) -> bool:
    """A directory without ``summary.json`` that holds a drive log."""
    return summary is None and find_drive_files(run_dir)[0] is not None


register_run_kind(
    "drive", drive_content, detect=_is_drive_run, found_by=f"drive log ({DRIVE_LOG}, or a *.csv headed {DRIVE_HEADER})"
)
