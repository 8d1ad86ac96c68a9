"""One self-contained HTML report per run: the rig in 3D over time, linked plots, tables.

:func:`build_report` reads a run directory and writes ``report.html`` beside
its data: a single file that opens offline (the renderer, plotly.js and all data
embedded, nothing fetched), with

* a 3D animation of the rig on a canvas (:mod:`motionbase.report.scene`,
  ``static/scene3d.js``): a Stewart platform and its six actuators, each leg
  coloured by the share of its stroke in use (green → red as a limit nears),
  or the rotary rig's gimbal, with play/pause, step, loop, speed, a time
  slider, camera presets and motion magnification, and the vehicle's attitude
  beside it when the run has one;
* time-series plots linked to it: a cursor follows the animation and a click
  on any plot moves the animation to that time;
* the run's result tables, its static figures (an experiment's PNGs, inline)
  and its configuration.

Run kinds
---------
A run's kind comes from its ``summary.json`` (``"kind"``, :func:`run_kind`), or
from its files when it has none.  Each kind has one loader, registered in
:data:`motionbase.report.content.RUN_KINDS` by the module that writes such
runs, that turns the run directory into a
:class:`~motionbase.report.content.ReportContent`; rendering
(:mod:`motionbase.report.render`) is shared.  A run without a rig to draw sets
``motion=None`` and gets the plots and tables without the 3D view.  The
built-in kinds, and where their loaders live:

``cue``
    :mod:`motionbase.cueing.report_content`, for the runs of
    :func:`motionbase.cueing.pipeline.write_cue_run` and of the demo
    (:func:`motionbase.experiments.demo.run_demo`, a cue run with the closed
    loop's tracking added).
``hydraulic-robustness``
    :mod:`motionbase.experiments.hydraulic_robustness_report`, for
    :func:`motionbase.experiments.hydraulic_robustness.run_hydraulic_robustness`.
``hydraulic-montecarlo``
    :mod:`motionbase.experiments.hydraulic_montecarlo_report`, for
    :func:`motionbase.experiments.hydraulic_montecarlo.run_hydraulic_montecarlo`.
``rotary-rig``
    :mod:`motionbase.experiments.rotary_rig_report`, for
    :func:`motionbase.experiments.rotary_rig.run_rotary_rig`.
``tune``
    :mod:`motionbase.experiments.tune_report`, for
    :func:`motionbase.experiments.tune.run_tune`.
``drive``
    :mod:`motionbase.live.drive_report`, for what ``motionbase drive`` logs
    (a drive log and its loop statistics; no ``summary.json`` needed).

A directory of none of these raises a one-line :class:`DataError`.

Checking a run before its report
--------------------------------
:func:`check_run_dir` is what ``motionbase report`` runs first: a run with a
manifest (``run.json``, :func:`motionbase.io.run_directory`) must match it
file for file (:func:`motionbase.io.verify_run_dir`), so a directory mixing
files of two runs is refused; the temporary directory of a run that was killed
(``.NAME.partial-…``) is refused as incomplete; a run without a manifest
(written before motionbase wrote them, or by hand) is accepted with a
warning; a drive log without its end marker is accepted with the warning
"incomplete run (not parked)", which its report's headline shows too.  The
orchestrators build a run's report inside its temporary directory, before it
is put in place; the report names the run's final directory.

This module is the top of the report package: it imports the producers above
so that the registry is full before a kind is looked up.  Only orchestrators
(the command line, the demo, the experiment runners) call :func:`build_report`.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

# The producers of the built-in run kinds, imported for their registration (see the module docstring).
import motionbase.cueing.report_content  # noqa: F401
import motionbase.experiments.cueing_comparison_report  # noqa: F401
import motionbase.experiments.hydraulic_montecarlo_report  # noqa: F401
import motionbase.experiments.hydraulic_robustness_report  # noqa: F401
import motionbase.experiments.rotary_rig_report  # noqa: F401
import motionbase.experiments.tune_report  # noqa: F401
import motionbase.live.drive_report  # noqa: F401
from motionbase.errors import ConfigError, DataError
from motionbase.io import (
    REPORT_FILE,
    RUN_MANIFEST,
    SUMMARY_FILE,
    check_new_file,
    final_run_dir,
    is_partial_run_dir,
    verify_run_dir,
    write_text,
)
from motionbase.live.drive_report import drive_log_warning, find_drive_files
from motionbase.report.content import RUN_KINDS, ReportContent, RigArgument, Table
from motionbase.report.plotly_figures import MAX_POINTS
from motionbase.report.render import FRAME_RATE_HZ, MAX_FRAMES, render_html
from motionbase.report.tables import read_json_object, read_summary

__all__ = [
    "FRAME_RATE_HZ",
    "MAX_FRAMES",
    "MAX_POINTS",
    "build_report",
    "check_report_out",
    "check_run_dir",
    "report_content",
    "run_kind",
]


def run_kind(run_dir: str | Path) -> str:
    """The kind of a run directory: ``summary["kind"]`` when written, else recognised by its files.

    Runs written before their summaries carried a kind, and runs without a
    ``summary.json`` (a drive log), are recognised by the ``detect`` predicates
    of :data:`~motionbase.report.content.RUN_KINDS`, in registration order.

    Raises
    ------
    DataError
        No kind recognised, or files that are ambiguous (e.g. several drive logs).
    """
    run_dir = Path(run_dir)
    if not (run_dir / SUMMARY_FILE).is_file():
        if run_dir.is_dir():
            for kind in RUN_KINDS.values():
                if kind.detect is not None and kind.detect(run_dir, None):
                    return kind.name
        others = "".join(f" and no {k.found_by}" for k in RUN_KINDS.values() if k.found_by)
        raise DataError(
            f"{run_dir}: no {SUMMARY_FILE} (a cue or experiment run){others}; not a motionbase run directory"
        )
    summary = read_summary(run_dir)
    name = summary.get("kind")
    if isinstance(name, str):
        return name
    for kind in RUN_KINDS.values():
        if kind.detect is not None and kind.detect(run_dir, summary):
            return kind.name
    raise DataError(
        f"{run_dir}/{SUMMARY_FILE}: kind: missing, and the files match no known run kind ({', '.join(RUN_KINDS)})"
    )


def check_run_dir(run_dir: str | Path) -> list[str]:
    """Check a run directory before its report is built; return warnings (one line each, no prefix).

    Raises
    ------
    DataError
        ``run_dir`` is the temporary directory of an incomplete run, or its
        files do not match its ``run.json`` (names the file), or it is not a
        run directory, or a drive log's statistics are from another run.
    """
    p = Path(run_dir)
    if is_partial_run_dir(p):
        raise DataError(
            f"{p}: incomplete run (the temporary directory of a run that was killed or is still running); "
            "re-run it, or delete the directory"
        )
    if (p / RUN_MANIFEST).is_file():
        verify_run_dir(p)
        return []
    kind = run_kind(p)
    if kind == "drive":
        log, stats_path = find_drive_files(p)
        if log is None:
            return []
        warning = drive_log_warning(log, read_json_object(stats_path) if stats_path is not None else {})
        return [f"{p}: {warning}"] if warning else []
    return [f"{p} has no {RUN_MANIFEST} (written before motionbase wrote run manifests, or by hand); "
            "its files are not checked"]  # fmt: skip


def check_report_out(out_path: str | Path, *, force: bool = False, parameter: str = "out_path") -> Path:
    """Check, before any work, that a report may be written to ``out_path``.

    Raises
    ------
    ConfigError
        ``out_path`` is a directory, exists and not ``force``, or its directory
        does not exist or is not writable (names ``parameter``).
    """
    return check_new_file(out_path, force=force, parameter=parameter)


def _as_final(content: ReportContent, tmp: Path) -> ReportContent:
    """The content of a run built in its temporary directory, naming the directory it becomes instead."""
    final = final_run_dir(tmp)
    pairs = [(str(tmp.resolve()), str(final.resolve())), (str(tmp), str(final))]

    def fix(cell: object) -> object:
        if isinstance(cell, str):
            for old, new in pairs:
                cell = cell.replace(old, new)
        return cell

    def fix_tables(tables: tuple[Table, ...]) -> tuple[Table, ...]:
        return tuple(replace(t, rows=tuple(tuple(fix(c) for c in row) for row in t.rows)) for t in tables)

    return replace(
        content,
        source_dir=fix(content.source_dir),
        config=fix_tables(content.config),
        tables=fix_tables(content.tables),
    )


def report_content(run_dir: str | Path, rig: RigArgument = None) -> ReportContent:
    """Read a run directory into a :class:`~motionbase.report.content.ReportContent`, by its kind.

    Raises
    ------
    DataError
        Not a run directory, or a kind with no registered loader, or the loader's errors.
    """
    name = run_kind(run_dir)
    kind = RUN_KINDS.get(name)
    if kind is None:
        raise DataError(
            f"{run_dir}/{SUMMARY_FILE}: kind: no report for run kind {name!r} (known: {', '.join(RUN_KINDS)})"
        )
    return kind.load(Path(run_dir), rig)


def build_report(
    run_dir: str | Path,
    out_path: str | Path | None = None,
    *,
    rig: RigArgument = None,
    max_frames: int = MAX_FRAMES,
    max_points: int = MAX_POINTS,
    frame_rate_hz: float = FRAME_RATE_HZ,
    force: bool = False,
) -> Path:
    """Write the run's self-contained HTML report; return its path.

    Parameters
    ----------
    run_dir : a run directory of any registered kind (module docstring).
    out_path : where to write; default ``run_dir/report.html``.
    rig : the rig the run used; default the preset named by the run (pass it for
        a run made with a rig from a TOML file, or a drive log of a rig other
        than ``electric-6dof`` whose statistics do not name it).
    max_frames : at most this many frames of the rig's animation (evenly spaced times, first and last
        included; each frame the nearest sample); a long run gets fewer than ``frame_rate_hz`` per second.
    max_points : at most this many points per time-series trace (every k-th sample).
    frame_rate_hz : frames of the animation per second of run (default 50: smooth playback at 1×).
    force : replace an existing ``out_path`` (the default ``run_dir/report.html``, a view derived from
        the run, is always replaced).

    Raises
    ------
    DataError
        Not a run directory, a missing or non-finite column, or a rig that does
        not reproduce the run's actuator lengths (or, for a drive log, whose
        forward kinematics cannot place them).
    ConfigError
        The rig cannot be loaded, or the report cannot be written: ``out_path`` is a directory,
        exists and not ``force``, or is in a missing or read-only directory (names ``out_path``).
    """
    if max_frames < 2 or max_points < 2:
        raise ConfigError("max_frames and max_points: must be at least 2")
    if not frame_rate_hz > 0:
        raise ConfigError(f"frame_rate_hz: must be > 0, not {frame_rate_hz}")
    if out_path is not None:
        check_report_out(out_path, force=force)
    content = report_content(run_dir, rig)
    if final_run_dir(run_dir) != Path(run_dir):  # built in its temporary directory: name the run's own
        content = _as_final(content, Path(run_dir))
    out = Path(out_path) if out_path is not None else Path(run_dir) / REPORT_FILE
    return write_text(
        out,
        render_html(content, max_frames=max_frames, max_points=max_points, frame_rate_hz=frame_rate_hz),
        parameter="out_path",
    )
