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

This module is the top of the report package: it imports the producers above
so that the registry is full before a kind is looked up.  Only orchestrators
(the command line, the demo, the experiment runners) call :func:`build_report`.
"""

from __future__ import annotations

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
from motionbase.io import REPORT_FILE, SUMMARY_FILE, write_text
from motionbase.report.content import RUN_KINDS, ReportContent, RigArgument
from motionbase.report.plotly_figures import MAX_POINTS
from motionbase.report.render import FRAME_RATE_HZ, MAX_FRAMES, render_html
from motionbase.report.tables import read_summary

__all__ = ["FRAME_RATE_HZ", "MAX_FRAMES", "MAX_POINTS", "build_report", "report_content", "run_kind"]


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

    Raises
    ------
    DataError
        Not a run directory, a missing or non-finite column, or a rig that does
        not reproduce the run's actuator lengths (or, for a drive log, whose
        forward kinematics cannot place them).
    ConfigError
        The rig cannot be loaded, or the report cannot be written (names ``out_path``).
    """
    if max_frames < 2 or max_points < 2:
        raise ConfigError("max_frames and max_points: must be at least 2")
    if not frame_rate_hz > 0:
        raise ConfigError(f"frame_rate_hz: must be > 0, not {frame_rate_hz}")
    content = report_content(run_dir, rig)
    out = Path(out_path) if out_path is not None else Path(run_dir) / REPORT_FILE
    return write_text(
        out,
        render_html(content, max_frames=max_frames, max_points=max_points, frame_rate_hz=frame_rate_hz),
        parameter="out_path",
    )
