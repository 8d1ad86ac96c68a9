"""``motionbase cue``: vehicle motion through a cueing algorithm onto a rig, a log of any length in chunks.

The source is read chunk by chunk (:func:`motionbase.vehicle.open_vehicle`) and
cued chunk by chunk (:func:`motionbase.cueing.pipeline.run_cue_streaming`), so
memory does not grow with the log; ``--start`` and ``--duration`` read only
the part they keep.  The run is written into a temporary sibling of ``--out``
and replaces it whole at the end (:func:`motionbase.io.run_directory`): a
failed or interrupted run leaves nothing, and an existing run is replaced only
with ``--force``.
"""

from __future__ import annotations

import ctypes
import sys
import time
from typing import Annotated, Optional

import typer
from rich.table import Table

from motionbase.cli.app import (
    CueingOption,
    ForceOption,
    NoReportOption,
    RigOption,
    TableFormat,
    WashoutOption,
    _and_report,
    _check_run_out,
    _cueing_name,
    _fmt_or_dash,
    _load_cueing,
    _print_json,
    _Progress,
    _score_line,
    _user_errors,
    app,
    console,
)


@app.command("cue")
@_user_errors
def cue_command(
    vehicle: Annotated[
        str,
        typer.Option(
            "--vehicle",
            help="jsbsim:SCENARIO (b737-takeoff, b737-turns, b737-landing, b737-pitch, b737-yaw), "
            "jsbsim:scripts/X.xml, or a CSV/Parquet log (any length: read in chunks).",
        ),
    ] = "jsbsim:b737-takeoff",
    rig: RigOption = "electric-6dof",
    cueing: CueingOption = None,
    washout: WashoutOption = None,
    out: Annotated[str, typer.Option("--out", help="Output directory (a run; replaced whole).")] = "motionbase-cue",
    fmt: Annotated[TableFormat, typer.Option("--format", help="Table format.")] = TableFormat.PARQUET,
    rate: Annotated[float, typer.Option("--rate", help="Sample rate for JSBSim sources, Hz (1 to 1000).")] = 100.0,
    start: Annotated[
        Optional[float], typer.Option("--start", help="Skip the first S seconds of the flight or log.")
    ] = None,
    duration: Annotated[
        Optional[float], typer.Option("--duration", help="Shorten the flight or log to this many seconds.")
    ] = None,
    allow_implausible: Annotated[
        bool,
        typer.Option("--allow-implausible", help="Accept log values beyond the plausibility bounds (e.g. > 30 g)."),
    ] = False,
    max_gap: Annotated[
        Optional[float],
        typer.Option("--max-gap", help="Longest step in a log's time accepted, s (default 0.5; inf: any)."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
    no_report: NoReportOption = False,
    force: ForceOption = False,
) -> None:
    """Motion cueing: vehicle motion -> cueing (classical washout) -> platform -> actuator strokes, with cue quality."""
    from motionbase.cueing.pipeline import run_cue_streaming
    from motionbase.io import run_directory
    from motionbase.platform.loader import load_stewart_rig
    from motionbase.vehicle import open_vehicle
    from motionbase.vehicle.log_checks import DEFAULT_MAX_GAP_S, LogChecks

    fmt = fmt.value
    _check_run_out(out, force)  # a bad or occupied --out fails before any work
    _steady_heap()
    checks = LogChecks(allow_implausible, DEFAULT_MAX_GAP_S if max_gap is None else max_gap)
    started = time.perf_counter()
    with _Progress("cue", enabled=not as_json) as bar:
        bar.stage("loading rig and cueing")
        r = load_stewart_rig(rig)
        w = _load_cueing(cueing, washout)
        bar.stage(f"vehicle motion from {vehicle}")
        source = open_vehicle(vehicle, sample_rate_hz=rate, start_s=start, duration_s=duration, checks=checks)
        for warning in source.warnings:
            sys.stderr.write(f"warning: {' '.join(warning.split())}\n")
        with run_directory(out, force=force, parameter="--out") as tmp:
            bar.stage("cueing and inverse kinematics")
            summary = run_cue_streaming(source, r, w, tmp, fmt, source=vehicle, progress=bar.fraction)
            if not no_report:
                bar.stage("report")
                from motionbase.report.build import build_report

                build_report(tmp, rig=r)
            bar.stage(f"writing {out}")
    elapsed = time.perf_counter() - started
    if as_json:
        _print_json({k: v for k, v in summary.items() if k != "columns"})
        return
    _print_cue_summary(summary, elapsed, out, fmt, no_report)


def _print_cue_summary(summary: dict, elapsed: float, out: str, fmt: str, no_report: bool = False) -> None:
    duration = summary["duration_s"]
    console.print(
        f"[bold]{summary['rig']}[/bold] / {_cueing_name(summary)}: {duration:g} s of motion in {elapsed:.2f} s "
        f"({duration / max(elapsed, 1e-9):.0f}x real time)",
        highlight=False,
    )
    for note in summary.get("notes") or ():
        console.print(f"note: {note}", highlight=False)
    stroke = summary["peak_stroke_use_pct"]
    console.print("peak stroke use per actuator: " + "  ".join(f"{v:.0f}%" for v in stroke), highlight=False)
    if summary["violations"]:
        console.print(f"[red]{len(summary['violations'])} limit violation(s); see summary.json[/red]")
    else:
        console.print("all actuators within stroke, velocity and acceleration limits")
    table = Table("cue", "rms error", "correlation", "delay (s)", "perceived rms", "perceived corr.")
    for axis, q in summary["cue_quality"].items():
        if axis == "score":  # the one-number score, not an axis: printed below the table
            continue
        raw, perceived = q["raw"], q["perceived"]
        delay = _fmt_or_dash(raw["delay_s"], ".2f")
        if raw.get("delay_at_search_limit") and raw["delay_s"] is not None:
            delay = ("≥ " if raw["delay_s"] > 0 else "≤ ") + delay  # the true delay is at least the search limit
        table.add_row(
            axis,
            _fmt_or_dash(raw["rms_error"], ".3g"),
            _fmt_or_dash(raw["correlation"], ".2f"),
            delay,
            _fmt_or_dash(perceived["rms_error"], ".3g"),
            _fmt_or_dash(perceived["correlation"], ".2f"),
        )
    console.print(table)
    console.print(_score_line(summary["cue_quality"]), highlight=False)
    console.print(f"wrote {out}/cue.{fmt}, summary.json and figures{_and_report(no_report)}", highlight=False)


def _steady_heap() -> None:
    """Fix glibc's threshold above which an allocation gets its own mapping (256 kB).

    By default glibc raises the threshold each time such a block is freed, so a
    chunk's large arrays, freed and allocated again chunk after chunk, end up
    in the heap, which fragments: peak memory grew by about 200 MB over a
    10⁶-row log with no Python object growing.  A fixed threshold returns them
    to the system at once.  Elsewhere than glibc nothing is done.
    """
    try:
        ctypes.CDLL("libc.so.6").mallopt(-3, 256 * 1024)  # M_MMAP_THRESHOLD
    except (OSError, AttributeError):
        pass
