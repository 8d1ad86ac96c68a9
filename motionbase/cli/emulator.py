"""``motionbase rig-emulator``: a rig emulator for hardware-in-the-loop runs of ``drive`` (registered on ``app``)."""

from __future__ import annotations

import signal
import sys
from typing import Annotated, Optional

import typer

from motionbase.cli.app import RigOption, _user_errors, app
from motionbase.errors import ConfigError


@app.command("rig-emulator")
@_user_errors
def rig_emulator_command(
    rig: RigOption = "electric-6dof",
    listen: Annotated[
        Optional[list[str]],
        typer.Option(
            "--listen",
            help="Where frames arrive (repeat for a rig on several boards): udp://127.0.0.1:PORT[?OPTIONS] or "
            "pty://[?OPTIONS]; OPTIONS as the sink's: format=TEMPLATE, bits=, encoding=, preset=smc3, axes=4-6. "
            "Port 0 picks a free one.",
        ),
    ] = None,
    pty: Annotated[
        bool, typer.Option("--pty", help="Listen on a new pseudo-terminal (one byte per axis; see --listen pty://).")
    ] = False,
    feedback_to: Annotated[
        Optional[list[str]],
        typer.Option(
            "--feedback-to",
            help="Send position feedback to udp://HOST:PORT, or 'serial' (back on the first pty's line; the "
            "default with a pty). Repeatable.",
        ),
    ] = None,
    rate: Annotated[float, typer.Option("--rate", help="Feedback frames per second (above 0, up to 10000).")] = 200.0,
    step_rate: Annotated[
        float, typer.Option("--step-rate", help="Simulation steps per second (above 0, up to 10000).")
    ] = 1000.0,
    duration: Annotated[
        Optional[float], typer.Option("--duration", help="Stop after this many seconds (default: Ctrl-C).")
    ] = None,
    fault: Annotated[
        Optional[list[str]],
        typer.Option(
            "--fault",
            help="Inject a fault, T s after the first frame (repeatable): stuck:AXIS@T, silent@T, "
            "offset:AXIS:VALUE@T (VALUE in m or rad), corrupt@T.",
        ),
    ] = None,
    bandwidth: Annotated[
        Optional[float], typer.Option("--bandwidth", help="Stewart actuators: servo bandwidth near the target, Hz.")
    ] = None,
) -> None:
    """Emulate a rig: parse the frames drive's sinks send, move the actuators within their real limits
    (or paper 001's DC-motor plant), send their positions back (motionbase.live.feedback's format)."""
    from motionbase.live.emulator import RigEmulator
    from motionbase.rigs import load_rig

    specs = list(listen or []) + (["pty://"] if pty else [])
    if not specs:
        raise ConfigError("--listen: give --listen udp://127.0.0.1:PORT or --pty")
    targets = list(feedback_to or [])
    if not targets and any(s.startswith("pty") for s in specs):
        targets = ["serial"]
    if duration is not None and not duration > 0:
        raise ConfigError(f"--duration: must be positive, got {duration:g}")
    emulator = RigEmulator(
        load_rig(rig),
        specs,
        targets,
        feedback_rate_hz=rate,
        step_rate_hz=step_rate,
        faults=fault or (),
        bandwidth_hz=bandwidth,
    )
    previous = signal.signal(signal.SIGTERM, lambda *_: emulator.stop())
    try:
        where = " ".join(emulator.addresses)
        sent = " ".join(targets) if targets else "nowhere"
        print(f"ready: {where} (feedback to {sent})", flush=True)
        result = emulator.run(duration)
    finally:
        signal.signal(signal.SIGTERM, previous)
        emulator.close()
    faults = ", ".join(result["faults_active"]) or "none"
    print(
        f"frames parsed {result['frames_parsed']}; garbage bytes {result['garbage_bytes']}; "
        f"feedback sent {result['feedback_sent']} (dropped {result['feedback_dropped']}); "
        f"steps {result['steps']}; end-stop hits {result['endstop_hits']}; faults {faults}",
        flush=True,
    )
    sys.stdout.flush()
