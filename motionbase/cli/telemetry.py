"""``motionbase telemetry SOURCE``: a live source's decoded motion on screen, checked before the first flight
(registered on :data:`app`)."""

from __future__ import annotations

import sys
from typing import Annotated, Optional

import typer
from rich.console import Group
from rich.live import Live
from rich.table import Table

from motionbase.cli.app import _user_errors, app, console
from motionbase.errors import ConfigError

# The library names the check list `checks` (motionbase.live.telemetry_check); the option is --checks.


def _motion_table(state) -> Table:
    from motionbase.live.telemetry_check import DEG, G

    table = Table(title=f"{state.source}  ({state.elapsed_s:.0f} s)", title_justify="left")
    table.add_column("channel")
    table.add_column("value", justify="right")
    table.add_column("", justify="right")
    s = state.latest
    if s is None:
        table.add_row("waiting for telemetry", "", "")
    else:
        for name, v in zip(("f_x", "f_y", "f_z"), s.specific_force):
            table.add_row(name, f"{v:+8.3f} m/s²", f"{v / G:+6.3f} g")
        for name, v in zip(("p", "q", "r"), s.angular_velocity):
            table.add_row(name, f"{v / DEG:+8.2f} °/s", "")
        for name, v in zip(("roll", "pitch", "yaw"), s.attitude):
            table.add_row(name, f"{v / DEG:+8.2f} °", "")
        table.add_row("sample time", f"{s.t:.3f} s", "" if s.paused is None else ("paused" if s.paused else ""))
    table.add_row("sample rate", f"{state.sample_rate_hz:.1f} Hz", f"{state.samples} samples")
    table.add_row("sender", state.sender or "–", "")
    if state.source_stats.get("error"):
        table.add_row("[bold red]source[/]", str(state.source_stats["error"]), "")
    stats = {k: v for k, v in state.source_stats.items() if isinstance(v, int) and not isinstance(v, bool)}
    if stats:
        table.add_row("packets", " ".join(f"{k}={v}" for k, v in stats.items() if v or k == "received"), "")
    return table


def _checks_table(checker) -> Table:
    from motionbase.live.telemetry_check import FAILED, PASSED

    table = Table(title="checks (perform them in the simulator)", title_justify="left")
    table.add_column("check")
    table.add_column("status")
    table.add_column("")
    style = {PASSED: "[green]PASS[/]", FAILED: "[bold red]FAIL[/]"}
    for c in checker.checks:
        r = checker.results[c.name]
        table.add_row(c.title, style.get(r.status, "…"), r.message)
    return table


@app.command("telemetry")
@_user_errors
def telemetry_command(
    source: Annotated[
        str,
        typer.Argument(
            help="fgnetfdm://HOST:PORT | xplane://HOST:PORT | xplane-data://HOST:PORT[?version=11|12] "
            "| replay:FILE[?speed=S] | jsbsim:SCENARIO (as drive --source)",
        ),
    ],
    source_filter: Annotated[
        Optional[str], typer.Option("--accept-from", help="Only accept telemetry from this IP (or IP:PORT).")
    ] = None,
    duration: Annotated[
        Optional[float],
        typer.Option(
            "--duration",
            help="Watch at most this many seconds (default: until Ctrl-C). Without a terminal the command also ends "
            "once every check has a verdict.",
        ),
    ] = None,
    checks: Annotated[
        str,
        typer.Option("--checks", help="Checks to run, in order: rest, takeoff, pitch, roll, yaw (comma-separated)."),
    ] = "rest,takeoff,roll",
) -> None:
    """Show a live source's decoded motion and check it the way you would before the first flight.

    Fly the checks in the simulator: rest (f_z = -g), takeoff (f_x > 0), pitch (q > 0 up), roll (p > 0 right),
    yaw (r > 0 right). A channel with the wrong sign, unit or order is named with its likely cause.
    One line per check at the end; exit code 0 if every check passed, 1 otherwise.
    """
    from motionbase.live.sources import open_source
    from motionbase.live.telemetry.udp import parse_accept_from
    from motionbase.live.telemetry_check import TelemetryChecker, parse_checks, watch

    names = parse_checks(checks)
    if duration is not None and not duration > 0:
        raise ConfigError(f"duration_s: must be a positive number of seconds, got {duration:g}")
    filt = parse_accept_from(source_filter) if source_filter else None
    checker = TelemetryChecker(names)
    src = open_source(source, source_filter=filt)
    interactive = console.is_terminal
    sys.stderr.write(f"watching {source}" + (f" for {duration:g} s" if duration else "") + " (Ctrl-C to stop)\n")
    sys.stderr.flush()
    interrupted, state = False, None
    try:
        if interactive:
            with Live(console=console, refresh_per_second=4, transient=False) as live:

                def show(now_state):
                    live.update(Group(_motion_table(now_state), _checks_table(checker)))

                state = watch(src, checker, duration_s=duration, on_update=show)
        else:
            state = watch(src, checker, duration_s=duration, stop_when_done=True)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        src.close()
    for line in checker.report_lines():
        console.print(line, highlight=False, markup=False, soft_wrap=True)
    error = (state.source_stats.get("error") if state else None) or getattr(src, "stats", {}).get("error")
    if error:
        sys.stderr.write(f"source: {error}\n")
    if interrupted:
        sys.stderr.write("stopped by Ctrl-C\n")
    raise typer.Exit(code=0 if checker.all_passed else 1)
