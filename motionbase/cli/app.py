"""The ``motionbase`` command line: the Typer app, the shared option types and helpers, and the core commands.

The CLI only parses arguments, calls the library and prints; every user error
is a :class:`~motionbase.errors.MotionbaseError` and ends as one line on stderr
with exit code 2.
"""

from __future__ import annotations

import json
import os
import re
import sys
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from enum import StrEnum
from functools import wraps
from pathlib import Path
from typing import Annotated, Optional

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from motionbase.cli.argv import with_dashboard_default
from motionbase.errors import ConfigError, MotionbaseError, UnreachableError
from motionbase.hydraulic.plants import PlantKind
from motionbase.io import check_run_out, check_writable_file, prepare_out_dir

app = typer.Typer(
    name="motionbase",
    help="Motion systems of flight simulators: vehicle motion to actuator commands, offline or live.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
rig_app = typer.Typer(help="Rig descriptions: built-in presets and TOML files.", no_args_is_help=True)
app.add_typer(rig_app, name="rig")
experiment_app = typer.Typer(help="Reproductions of the papers' studies.", no_args_is_help=True)
app.add_typer(experiment_app, name="experiment")

console = Console()


#: The library names its parameters in errors (``rate_hz: must be ...``); the CLI speaks flags.
#: Each entry maps a library parameter to the option a user typed.
FLAG_FOR_PARAMETER = {
    "rate_hz": "--rate",
    "sample_rate_hz": "--rate",
    "duration_s": "--duration",
    "source": "--source",
    "source_filter": "--accept-from",
    "sink": "--sink",
    "speed": "--speed",
    "out_dir": "--out",
    "out_path": "--out",
    "force": "--force",
    "vehicle": "--vehicle",
    "fmt": "--format",
    "plant": "--plant",
    "telemetry_timeout": "--telemetry-timeout",
    "rig": "--rig",
    "cueing": "--cueing",
    "vehicles": "--vehicle",
    "validate": "--validate",
    "evaluations": "--evaluations",
    "seed": "--seed",
    "workers": "--workers",
    "scheduler": "--scheduler",
    "variants": "--variants",
    "hold": "--hold",
    "tolerance_mm": "--tolerance-mm",
    "controllers": "--controllers",
    "tuned_name": "--name",
    "margin": "--margin",
    "listen": "--listen",
    "feedback_to": "--feedback-to",
    "feedback": "--feedback",
    "fault": "--fault",
    "feedback_rate_hz": "--rate",
    "step_rate_hz": "--step-rate",
    "bandwidth_hz": "--bandwidth",
    "checks": "--checks",
    "to": "--to",
    "na": "--na",
    "nb": "--nb",
    "nk": "--nk",
    "allow_implausible": "--allow-implausible",
    "max_gap_s": "--max-gap",
    "start_s": "--start",
}

_LEADING_PARAMETER = re.compile(r"^([a-z_]+)(:| must)")
#: A parameter behind an object's name (``safety: telemetry_timeout must ...``): the parameter is the flag.
_NESTED_PARAMETER = re.compile(r"^[a-z_]+: ([a-z_]+)(:| must)")
_QUOTED_PARAMETER = re.compile(r"`([a-z_]+)`")


def flag_words(message: str) -> str:
    """A library message in the CLI's words: a parameter name becomes its flag.

    The library names a parameter either at the start of its message
    (``rate_hz: ...``) or in backticks inside it (``pass `rig```).

    >>> flag_words("rate_hz: must be between 60 and 1000 Hz, got 5")
    '--rate: must be between 60 and 1000 Hz, got 5'
    >>> flag_words("safety: telemetry_timeout must be a positive number of seconds, got 0.0")
    '--telemetry-timeout: must be a positive number of seconds, got 0.0'
    >>> flag_words("run.csv: outside rig 'x'; pass the rig the run drove as `rig`")
    "run.csv: outside rig 'x'; pass the rig the run drove as --rig"
    """
    m = _LEADING_PARAMETER.match(message)
    nested = _NESTED_PARAMETER.match(message)
    if (not m or m.group(1) not in FLAG_FOR_PARAMETER) and nested and nested.group(1) in FLAG_FOR_PARAMETER:
        message, m = message[nested.start(1) :], _LEADING_PARAMETER.match(message[nested.start(1) :])
    if m and m.group(1) in FLAG_FOR_PARAMETER:
        message = FLAG_FOR_PARAMETER[m.group(1)] + ":" + message[m.end(1) + (1 if m.group(2) == ":" else 0) :]
    return _QUOTED_PARAMETER.sub(lambda q: FLAG_FOR_PARAMETER.get(q.group(1), q.group(1)), message)


class TableFormat(StrEnum):
    """Formats of ``motionbase cue``'s table."""

    PARQUET = "parquet"
    CSV = "csv"


def _user_errors(func):
    """Turn a MotionbaseError into one line on stderr (in flag words) and exit code 2."""

    @wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except UnreachableError as err:
            _error_line(flag_words(str(err)))
            raise typer.Exit(code=1) from None
        except MotionbaseError as err:
            _error_line(flag_words(str(err)))
            raise typer.Exit(code=2) from None
        except OSError as err:  # files, directories, sockets: the user's to fix
            where = f": {err.filename}" if getattr(err, "filename", None) else ""
            _error_line(f"{err.strerror or err}{where}")
            raise typer.Exit(code=2) from None
        except KeyboardInterrupt:  # as Abort, not bare: click would first print a blank line for it
            raise typer.Abort() from None

    return wrapper


def _error_line(message: str) -> None:
    """One unwrapped line on stderr (rich would wrap it at the terminal width)."""
    sys.stderr.write("error: " + " ".join(message.split()) + "\n")


def _check_writable(path: str, option: str) -> None:
    """Fail before a long run, not after it, if its result file cannot be written."""
    check_writable_file(path, parameter=option)


def _check_out_dir(path: str, option: str = "--out") -> None:
    """An output directory must be creatable (or exist as a directory) before a long run starts."""
    prepare_out_dir(path, parameter=option)


NoReportOption = Annotated[bool, typer.Option("--no-report", help="Do not write report.html.")]
#: ``--force`` of every command that writes a run directory (:func:`motionbase.io.run_directory`).
ForceOption = Annotated[bool, typer.Option("--force", help="Replace an existing run in --out.")]


def _check_run_out(path: str, force: bool, option: str = "--out") -> None:
    """Before a long run: ``--out`` can take a run; an existing one only with ``--force``. Creates nothing."""
    check_run_out(path, force=force, parameter=option)


def _and_report(no_report: bool) -> str:
    return "" if no_report else " and report.html"


def _print_json(data) -> None:
    sys.stdout.write(json.dumps(data, indent=2) + "\n")


def _numbers(text: str, count: int, option: str, what: str) -> np.ndarray:
    parts = [p.strip() for p in text.split(",")]
    try:
        values = np.array([float(p) for p in parts])
    except ValueError:
        values = None
    if values is None or values.size != count or not np.all(np.isfinite(values)):
        raise ConfigError(f"{option}: expected {count} comma-separated finite numbers ({what}), got {text!r}")
    return values


# ----------------------------------------------------------------------------- rig


@rig_app.command("list")
@_user_errors
def rig_list() -> None:
    """List the built-in rig presets."""
    from motionbase.rigs import load_rig, preset_names

    for name in preset_names():
        console.print(f"{name:16s} {load_rig(name).description}", markup=False, highlight=False)


@rig_app.command("show")
@_user_errors
def rig_show(
    rig: Annotated[str, typer.Argument(help="Preset name (see `motionbase rig list`) or path to a rig TOML file.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")] = False,
) -> None:
    """Show a rig: joints, neutral lengths and limits."""
    from motionbase.platform.rig import StewartRig
    from motionbase.rigs import load_rig

    r = load_rig(rig)
    if isinstance(r, StewartRig):
        _show_stewart(r, as_json)
    else:
        _show_rotary(r, as_json)


def _show_stewart(r, as_json: bool) -> None:
    from motionbase.platform.workspace import reachable_range

    lim = r.limits
    reach = reachable_range(r)
    if as_json:
        _print_json(
            {
                "name": r.name,
                "kind": r.kind,
                "description": r.description,
                "source": r.source,
                "base_joints": r.base_joints.tolist(),
                "platform_joints": r.platform_joints.tolist(),
                "neutral_position": r.neutral_position.tolist(),
                "neutral_lengths": r.neutral_lengths.tolist(),
                "min_length": lim.min_length.tolist(),
                "max_length": lim.max_length.tolist(),
                "max_velocity": lim.max_velocity.tolist(),
                "max_acceleration": lim.max_acceleration.tolist(),
                "reference_point": r.reference_point.tolist(),
                "platform_mass": r.platform.mass,
                "payload_mass": r.payload.mass,
                "reachable_range": reach,
            }
        )
        return
    console.print(f"[bold]{r.name}[/bold] — {r.description}")
    console.print(f"source: {r.source}", markup=False, highlight=False)
    console.print(f"neutral position (base frame, z down): {np.round(r.neutral_position, 4).tolist()} m")
    table = Table("leg", "base joint in {B} (m)", "platform joint in {P} (m)", "neutral length (m)")
    for j in range(6):
        table.add_row(str(j + 1), _vec(r.base_joints[j]), _vec(r.platform_joints[j]), f"{r.neutral_lengths[j]:.4f}")
    console.print(table)
    console.print(
        f"length {_vec(lim.min_length, '.4g')} to {_vec(lim.max_length, '.4g')} m, "
        f"max velocity {_vec(lim.max_velocity, '.3g')} m/s, max acceleration {_vec(lim.max_acceleration, '.3g')} m/s²; "
        f"platform {r.platform.mass:g} kg, payload {r.payload.mass:g} kg",
        highlight=False,
    )
    reach_table = Table("DOF", "min", "max", "unit")
    for name, e in reach.items():
        scale, unit = (1.0, "m") if name in ("x", "y", "z") else (180 / np.pi, "deg")
        reach_table.add_row(name, f"{e['min'] * scale:.4g}", f"{e['max'] * scale:.4g}", unit)
    console.print("reachable range along each DOF from neutral:")
    console.print(reach_table)


def _show_rotary(r, as_json: bool) -> None:
    axes = {
        name: {
            "min_angle_deg": float(np.degrees(a.min_angle)),
            "max_angle_deg": float(np.degrees(a.max_angle)),
            "max_rate_deg_s": float(np.degrees(a.max_rate)),
            "max_acceleration_deg_s2": float(np.degrees(a.max_acceleration)),
        }
        for name, a in zip(("roll", "pitch", "yaw"), r.axes)
    }
    if as_json:
        _print_json(
            {
                "name": r.name,
                "kind": r.kind,
                "description": r.description,
                "source": r.source,
                "axes": axes,
                "platform_mass": r.platform.mass,
                "centroid_height": r.centroid_height,
            }
        )
        return
    console.print(f"[bold]{r.name}[/bold] — {r.description}")
    console.print(f"source: {r.source}", markup=False, highlight=False)
    table = Table("axis", "min (deg)", "max (deg)", "rate max (deg/s)", "accel max (deg/s²)")
    for name, a in axes.items():
        table.add_row(name, *(f"{v:g}" for v in a.values()))
    console.print(table)


def _vec(v, fmt: str = "+.3f") -> str:
    if np.allclose(v, v[0]) and len(v) == 6:
        return format(float(v[0]), fmt.lstrip("+"))
    return " ".join(format(float(x), fmt) for x in v)


# ----------------------------------------------------------------------------- kinematics

RigOption = Annotated[str, typer.Option("--rig", help="Rig preset name or TOML file.")]
WashoutOption = Annotated[
    Optional[str],
    typer.Option(
        "--washout",
        help="Classical-washout preset (paper-000, hexapod-typical, tuned-electric-6dof, tuned-hydraulic-6dof) "
        "or TOML file: --cueing classical:P.",
    ),
]
CueingOption = Annotated[
    Optional[str],
    typer.Option(
        "--cueing",
        help='Cueing algorithm ALGO[:PRESET], or FILE.toml (its algorithm = "ALGO" key; none: classical). '
        "ALGO: classical (presets paper-000, hexapod-typical, tuned-electric-6dof, tuned-hydraulic-6dof); "
        "optimal (preset lq-hexapod; linear-quadratic, Sivan et al. 1982); "
        "or mpc (presets electric-6dof, hydraulic-6dof; model-predictive on OSQP, constrained by the rig it "
        "moves). Default classical:paper-000.",
    ),
]
DEFAULT_CUEING = "classical:paper-000"


def _load_cueing(cueing: str | None, washout: str | None):
    """The model of ``--cueing``, or of ``--washout P`` (short for ``--cueing classical:P``); not both."""
    from motionbase.cueing.algorithm import load_cueing

    if cueing is not None and washout is not None:
        raise ConfigError("--cueing: give --cueing or --washout, not both (--washout P is --cueing classical:P)")
    if washout is None:
        return load_cueing(cueing or DEFAULT_CUEING)
    try:
        return load_cueing(f"classical:{washout}")
    except ConfigError as err:
        if str(err).startswith("cueing:"):  # the user typed --washout, not --cueing
            raise ConfigError("--washout:" + str(err).removeprefix("cueing:")) from None
        raise


def _cueing_context(model) -> dict:
    """What a drive's statistics record about the cueing (and, for a classical washout, its name as before)."""
    from motionbase.cueing.algorithm import describe

    block = describe(model)
    return ({"washout": model.name} if block["algorithm"] == "classical" else {}) | {"cueing": block}


def _cueing_name(summary: dict) -> str:
    cueing = summary.get("cueing") or {}
    return f"{cueing.get('algorithm', 'classical')} {cueing.get('name', summary.get('washout', '?'))}"


@app.command("ik")
@_user_errors
def ik_command(
    rig: RigOption = "electric-6dof",
    pose: Annotated[
        str,
        typer.Option("--pose", help="x,y,z,roll,pitch,yaw offset from neutral: m and deg, intrinsic Z-Y-X, z down."),
    ] = "0,0,0,0,0,0",
    as_json: Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")] = False,
) -> None:
    """Inverse kinematics: actuator lengths for a platform pose."""
    from motionbase.platform.kinematics import actuator_lengths, elongations
    from motionbase.platform.loader import load_stewart_rig
    from motionbase.platform.workspace import assembly_admissible, check_limits

    r = load_stewart_rig(rig)
    values = _numbers(pose, 6, "--pose", "x,y,z in m; roll,pitch,yaw in deg")
    q = np.concatenate([values[:3], np.radians(values[3:])])
    lengths = actuator_lengths(r, q)[0]
    violations = check_limits(r, lengths)
    assembly_ok = bool(assembly_admissible(r, q)[0])
    result = {
        "lengths": lengths.tolist(),
        "elongations": elongations(r, lengths).tolist(),
        "within_limits": not violations and assembly_ok,
        "violations": [v.to_dict() for v in violations],
        "assembly_admissible": assembly_ok,
    }
    if as_json:
        _print_json(result)
    else:
        table = Table("actuator", "length (m)", "elongation (m)", "min (m)", "max (m)")
        for j in range(6):
            table.add_row(
                str(j + 1),
                f"{lengths[j]:.6f}",
                f"{result['elongations'][j]:+.6f}",
                f"{r.limits.min_length[j]:.4f}",
                f"{r.limits.max_length[j]:.4f}",
            )
        console.print(table)
        for v in violations:
            console.print(f"[red]limit:[/red] {v.describe()}")
        console.print("within limits" if result["within_limits"] else "[red]outside the rig's limits[/red]")
    if not assembly_ok:
        _error_line("pose is unreachable: the platform would be below the base joints or tilted past 80 deg")
        raise typer.Exit(code=1)
    if violations:
        v = violations[0]
        _error_line(
            f"pose is unreachable: actuator {v.actuator} length {v.value:.4f} m is beyond its "
            f"{v.limit} {v.bound:g} m by {v.excess:.4f} m"
        )
        raise typer.Exit(code=1)


@app.command("fk")
@_user_errors
def fk_command(
    rig: RigOption = "electric-6dof",
    lengths: Annotated[str, typer.Option("--lengths", help="l1,...,l6 actuator lengths, m.")] = ...,
    as_json: Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")] = False,
) -> None:
    """Forward kinematics: the platform pose for six actuator lengths (Newton-Raphson)."""
    from motionbase.platform.kinematics import forward_kinematics
    from motionbase.platform.loader import load_stewart_rig

    r = load_stewart_rig(rig)
    values = _numbers(lengths, 6, "--lengths", "six actuator lengths in m")
    sol = forward_kinematics(r, values)
    q = sol.pose
    if as_json:
        _print_json(
            {
                "pose": {"x": q[0], "y": q[1], "z": q[2], "roll": q[3], "pitch": q[4], "yaw": q[5]},
                "iterations": sol.iterations,
                "residual_m": sol.residual,
            }
        )
        return
    deg = np.degrees(q[3:])
    console.print(
        f"pose (offset from neutral, z down): x={q[0]:+.6f} m  y={q[1]:+.6f} m  z={q[2]:+.6f} m  "
        f"roll={deg[0]:+.5f} deg  pitch={deg[1]:+.5f} deg  yaw={deg[2]:+.5f} deg",
        highlight=False,
    )
    console.print(f"{sol.iterations} Newton-Raphson iterations, length residual {sol.residual:.2e} m", highlight=False)


# ----------------------------------------------------------------------------- motion cueing


# ``motionbase cue`` is in motionbase.cli.cue (a log of any length, streamed).


def _score_line(quality: dict) -> str:
    """The one-number cue score of a summary's ``cue_quality`` (issue 11 item 4), one line."""
    return f"cue score {_fmt_or_dash(quality.get('score'), '.2f')} (0 perfect, 1 = motionless simulator)"


def _fmt_or_dash(value, fmt: str) -> str:
    """A number, or '-' where a metric is undefined (e.g. correlation of a constant signal)."""
    return "-" if value is None else format(value, fmt)


class _Progress:
    """One rich progress line on stderr: the current stage, and a bar once a fraction is known.

    Silent off a terminal (no bar and no stray newline in logs and pipes) or when
    ``enabled`` is false.  ``stage(name)`` names the stage (the bar restarts
    undetermined); ``fraction(f)`` fills the bar; ``update(name, f)`` does both,
    as an experiment's ``progress(stage, fraction)`` callback.
    """

    def __init__(self, title: str, enabled: bool = True):
        self.title = title
        self.enabled = enabled and sys.stderr.isatty()
        self.progress = None

    def __enter__(self) -> _Progress:
        if self.enabled:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self.progress = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                TimeElapsedColumn(),
                console=Console(stderr=True),
                transient=True,
            )
            self.progress.__enter__()
            self.task = self.progress.add_task(self.title, total=None)
        return self

    def stage(self, name: str) -> None:
        if self.progress is not None:
            self.progress.update(self.task, description=f"{self.title}: {name}", total=None, completed=0)

    def fraction(self, fraction: float) -> None:
        if self.progress is not None:
            self.progress.update(self.task, total=1.0, completed=min(max(float(fraction), 0.0), 1.0))

    def update(self, name: str, fraction: float) -> None:
        if self.progress is not None:
            self.progress.update(
                self.task, description=f"{self.title}: {name}", total=1.0, completed=min(max(float(fraction), 0.0), 1.0)
            )

    def __exit__(self, *exc: object) -> bool:
        if self.progress is not None:
            self.progress.__exit__(*exc)
        return False


@app.command("identify")
@_user_errors
def identify_command(
    input: Annotated[str, typer.Option("--input", help="CSV with columns time, input, output.")] = ...,
    na: Annotated[int, typer.Option("--na", help="Number of poles (A order).")] = 3,
    nb: Annotated[int, typer.Option("--nb", help="Number of zeros + 1 (B order).")] = 2,
    nk: Annotated[int, typer.Option("--nk", help="Input delay in samples.")] = 0,
    validate: Annotated[
        Optional[str], typer.Option("--validate", help="Separate validation CSV (same columns).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print machine-readable JSON.")] = False,
) -> None:
    """ARX identification, MATLAB convention A(q)y(t) = B(q)u(t-nk) + e(t), with compare-style fit %."""
    from motionbase.rotary.identification import identify_file

    result = identify_file(input, na, nb, nk, validate)
    if as_json:
        _print_json(result)
        return
    console.print(f"a = {result['a']}", highlight=False)
    console.print(f"b = {result['b']}", highlight=False)
    console.print(
        f"sample time {result['sample_time_s']:g} s; fit {result['fit_pct']:.2f} % on the "
        f"{result['fit_data']} data (estimation data: {result['estimation_fit_pct']:.2f} %)",
        highlight=False,
    )


# ----------------------------------------------------------------------------- demo and report


@app.command("demo")
@_user_errors
def demo_command(
    out: Annotated[str, typer.Option("--out", help="Output directory.")] = "motionbase-demo",
    plant: Annotated[PlantKind, typer.Option("--plant", help="mujoco (multibody) or analytic.")] = PlantKind.MUJOCO,
    cueing: CueingOption = None,
    washout: WashoutOption = None,
    duration: Annotated[
        Optional[float], typer.Option("--duration", help="Shorten the flight to this many seconds.")
    ] = None,
    no_report: NoReportOption = False,
    force: ForceOption = False,
) -> None:
    """The main job: a JSBSim take-off through the washout onto the hydraulic platform under model-based control,
    with a report."""
    from motionbase.experiments.demo import DEFAULTS, run_demo

    model = _load_cueing(cueing, washout)  # a bad --cueing fails before the directory is made
    _check_run_out(out, force)
    with _Progress("demo") as bar:
        summary = run_demo(
            out,
            cueing=model,
            plant=plant.value,
            duration_s=duration,
            stage=bar.stage,
            progress=bar.fraction,
            report=not no_report,
            force=force,
        )
    tr = summary["tracking"]
    console.print(
        f"[bold]{DEFAULTS['vehicle']}[/bold] on [bold]{summary['rig']}[/bold] ({_cueing_name(summary)} cueing, "
        f"{tr['plant']} plant, model-based control at {tr['control_rate_hz']:g} Hz)",
        highlight=False,
    )
    console.print(
        "peak stroke use per actuator: "
        + "  ".join(f"{v:.0f}%" for v in summary["peak_stroke_use_pct"])
        + ("  (within all limits)" if summary["within_limits"] else f"  ({len(summary['violations'])} violations)"),
        highlight=False,
    )
    q = summary["cue_quality"]
    console.print(
        "cue correlation (raw / perceived): "
        + "  ".join(
            f"{axis} {_fmt_or_dash(q[axis]['raw']['correlation'], '.2f')}/"
            f"{_fmt_or_dash(q[axis]['perceived']['correlation'], '.2f')}"
            for axis in q
            if axis != "score"  # the one-number score, not an axis: its own line
        ),
        highlight=False,
    )
    console.print(_score_line(q), highlight=False)
    console.print(
        f"tracking: e_p {tr['e_p_mm']:.3f} mm, e_v {tr['e_v_mm_s']:.3f} mm/s, max |e| {tr['max_abs_error_mm']:.3f} mm, "
        f"peak current {tr['peak_current_pct']:.0f}% of i_max",
        highlight=False,
    )
    where = "no report (--no-report)" if no_report else f"report: {Path(out) / 'report.html'}"
    console.print(f"run time {summary['run_time_s']['total']:.1f} s; {where}", highlight=False)


@app.command("report")
@_user_errors
def report_command(
    run_dir: Annotated[
        str,
        typer.Argument(
            help="A run directory: from cue, demo, experiment ..., or a drive log (drive.csv + stats.json)."
        ),
    ],
    out: Annotated[
        Optional[str], typer.Option("--out", help="Where to write the HTML (default RUN_DIR/report.html).")
    ] = None,
    rig: Annotated[
        Optional[str], typer.Option("--rig", help="The run's rig, if it was a TOML file or is not recorded.")
    ] = None,
    video: Annotated[
        Optional[str],
        typer.Option("--video", help="Write the rig animation as a video instead: out.mp4 (H.264) or out.gif."),
    ] = None,
    speed: Annotated[float, typer.Option("--speed", help="Video: times real time (0.05 to 100).")] = 1.0,
    fps: Annotated[float, typer.Option("--fps", help="Video: frames per second (1 to 120; a GIF up to 50).")] = 25.0,
    size: Annotated[str, typer.Option("--size", help="Video: WIDTHxHEIGHT in pixels, even numbers.")] = "1280x720",
    camera: Annotated[str, typer.Option("--camera", help="Video: iso, front, side, top or pilot.")] = "iso",
    magnify: Annotated[float, typer.Option("--magnify", help="Video: magnify the motion about neutral.")] = 1.0,
    force: Annotated[
        bool, typer.Option("--force", help="Replace an existing --out (the HTML) or --video file.")
    ] = False,
) -> None:
    """Build the self-contained HTML report of a run (3D animation, linked plots, tables; opens offline),
    or with --video render its rig animation as an MP4 or GIF (--out then also writes the HTML)."""
    from motionbase.report.build import build_report, check_report_out, check_run_dir

    for warning in check_run_dir(run_dir):  # a run that does not match its run.json, or a killed one, stops here
        sys.stderr.write(f"warning: {warning}\n")
    if out is not None:
        check_report_out(out, force=force)  # before the work: an existing --out needs --force
    if video is None:
        path = build_report(run_dir, out, rig=rig, force=force)
        console.print(f"wrote {path}", highlight=False)
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from motionbase.report.video import parse_size, write_video

    flags = {"video": "--video", "size": "--size", "fps": "--fps", "speed": "--speed", "camera": "--camera"}
    flags |= {"magnify": "--magnify", "force": "--force"}
    first_frame: list[float] = []  # when the first frame was done: the rate counts drawing only, not loading
    bar = Progress(
        TextColumn("video"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("frames, {task.fields[rate]:.1f} frames/s"),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
        disable=not sys.stderr.isatty(),
    )
    task = bar.add_task("video", total=None, rate=0.0)

    def progress(done: int, total: int) -> None:
        now = time.perf_counter()
        first_frame[:] = first_frame or [now]
        bar.update(task, total=total, completed=done, rate=(done - 1) / max(now - first_frame[0], 1e-9))

    try:
        with bar:
            result = write_video(
                run_dir, video, rig=rig, speed=speed, fps=fps, size=parse_size(size), camera=camera,
                magnify=magnify, force=force, progress=progress,
            )  # fmt: skip
    except MotionbaseError as err:  # the library names its parameters; here they are these flags
        message = str(err)
        for name, flag in flags.items():
            message = re.sub(rf"^{name}:", flag + ":", message).replace(f"`{name}`", flag)
        raise type(err)(message) from None
    if out is not None:
        build_report(run_dir, out, rig=rig, force=force)
        console.print(f"wrote {out}", highlight=False)
    console.print(
        f"wrote {result.path}: {result.frames} frames, {result.width}x{result.height} at {result.fps:g} frames/s "
        f"({result.duration_s:.1f} s), {result.size_bytes / 1e6:.1f} MB; rendered at {result.render_fps:.1f} frames/s",
        highlight=False,
        soft_wrap=True,
    )


def _is_usage_error(err: BaseException) -> bool:
    """A wrong argument or option: click's UsageError (typer vendors click privately; recognised by its shape)."""
    return getattr(err, "exit_code", None) == 2 and callable(getattr(err, "format_message", None))


#: Exit code of a run interrupted by the user (Ctrl-C): 128 + SIGINT, as a shell reports it.
ABORTED_EXIT = 130
#: At most this many floating-point warnings are held back while a command runs (a loop could repeat one).
_MAX_HELD_WARNINGS = 100


def main(argv: list[str] | None = None) -> None:
    """Run the CLI on ``argv`` (the words after ``motionbase``; default ``sys.argv[1:]``) and exit.

    Exit codes: 0 done; 1 the answer is "no" (an unreachable pose, a live run that ended in a fault);
    2 a user error, one ``error:`` line naming the option, field or column; 130 interrupted (Ctrl-C anywhere,
    ``error: aborted``; ``drive`` parks first).  numpy's floating-point warnings are held back while the
    command runs and shown only if it succeeds (or fails with a bug): a user error is its one line alone.
    """
    entry = argv is None
    held: list[tuple] = []
    try:
        with _holding_float_warnings(held):
            code = _run(sys.argv[1:] if entry else list(argv))
    except KeyboardInterrupt:  # outside click (it turns one inside into Abort)
        code = ABORTED_EXIT
    except BaseException:
        _show_held(held)  # a bug: its traceback, and what numpy said on the way
        raise
    if code == ABORTED_EXIT:
        _error_line("aborted")
        if entry:
            sys.stdout.flush()
            sys.stderr.flush()
            # os._exit, as drive's start-up interrupt: an interrupt that landed in code an extension ran through
            # PyRun_* marks the interpreter "interrupted", and it would end by SIGINT (-2) whatever code it got.
            os._exit(ABORTED_EXIT)
    elif code == 0:
        _show_held(held)
    sys.exit(code or 0)


def _run(words: list[str]) -> int:
    """The exit code of one command line (usage errors as one ``error:`` line, 2)."""
    try:
        return app(args=with_dashboard_default(words), prog_name="motionbase", standalone_mode=False) or 0
    except typer.Abort:
        return ABORTED_EXIT
    except Exception as err:
        if type(err).__name__ == "NoArgsIsHelpError":
            return 0  # typer's rich help has already been printed while the error was made
        if _is_usage_error(err):
            ctx = getattr(err, "ctx", None)
            hint = f" (see '{ctx.command_path} --help')" if ctx else ""
            _error_line(err.format_message() + hint)  # type: ignore[attr-defined]
            return 2
        raise


@contextmanager
def _holding_float_warnings(held: list[tuple]) -> Iterator[None]:
    """Hold back RuntimeWarnings (numpy's overflow/invalid value) instead of printing them; others print."""
    show = warnings.showwarning

    def hold(message, category, filename, lineno, file=None, line=None):
        if not issubclass(category, RuntimeWarning):
            show(message, category, filename, lineno, file, line)
        elif len(held) < _MAX_HELD_WARNINGS:
            held.append((message, category, filename, lineno, file, line))

    with warnings.catch_warnings():  # restores showwarning on the way out
        warnings.showwarning = hold
        yield


def _show_held(held: list[tuple]) -> None:
    for w in held:
        warnings.showwarning(*w)
