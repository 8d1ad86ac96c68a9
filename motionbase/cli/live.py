"""``motionbase drive`` and ``motionbase stream``: driving a rig live, and streaming a flight as telemetry
(registered on :data:`app`)."""

from __future__ import annotations

import os
import signal
import sys
import uuid
from typing import Annotated, Optional

import typer

from motionbase.cli.app import (
    CueingOption,
    RigOption,
    WashoutOption,
    _cueing_context,
    _fmt_or_dash,
    _load_cueing,
    _user_errors,
    app,
    console,
)
from motionbase.cli.argv import DEFAULT_DASHBOARD
from motionbase.errors import ConfigError
from motionbase.io import check_new_file

#: The line ``drive`` prints when Ctrl-C (or SIGTERM) comes before its loop ran.
STARTUP_INTERRUPT_LINE = "interrupted before the loop started; nothing was commanded"
#: Exit code of a run stopped by the user before it started, or by a second interrupt (an e-stop).
INTERRUPTED_EXIT = 130


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


@app.command("drive")
@_user_errors
def drive_command(
    source: Annotated[
        str,
        typer.Option(
            "--source",
            help="fgnetfdm://HOST:PORT | xplane://HOST:PORT | xplane-data://HOST:PORT[?version=11|12] "
            "| replay:FILE[?speed=S] | jsbsim:SCENARIO",
        ),
    ] = "jsbsim:b737-takeoff",
    rig: RigOption = "electric-6dof",
    cueing: CueingOption = None,
    washout: WashoutOption = None,
    sink: Annotated[
        Optional[list[str]],
        typer.Option(
            "--sink",
            help="udp://HOST:PORT?format=TEMPLATE&bits=N | serial:///dev/ttyUSB0?baud=B&preset=smc3&axes=4-6 "
            "| file:PATH; give it several times for several boards (default file:drive.csv).",
        ),
    ] = None,
    force: Annotated[
        bool,
        typer.Option(
            "--force",
            help="Let a file: sink replace an existing file (once the first row is written), and --stats one.",
        ),
    ] = False,
    plant: Annotated[
        Optional[str],
        typer.Option("--plant", help="Rotary rigs: 'sim' closes the PID loop on the simulated rig (no hardware)."),
    ] = None,
    feedback: Annotated[
        Optional[str],
        typer.Option(
            "--feedback",
            help="Read the rig's position feedback (udp://HOST:PORT | serial://DEVICE?baud=B): park when it is "
            "lost, e-stop on a tracking error or a stuck actuator.",
        ),
    ] = None,
    rate: Annotated[float, typer.Option("--rate", help="Loop rate, Hz (60-1000).")] = 500.0,
    duration: Annotated[
        Optional[float],
        typer.Option(
            "--duration", help="Seconds of live motion before parking (default: until the source ends or Ctrl-C)."
        ),
    ] = None,
    stats: Annotated[
        Optional[str], typer.Option("--stats", help="Write the run's loop statistics as JSON here.")
    ] = None,
    source_filter: Annotated[
        Optional[str],
        typer.Option(
            "--accept-from",
            help="Only accept telemetry from this IPv4 address (or IP:PORT); default: the first sender.",
        ),
    ] = None,
    timeout: Annotated[
        float, typer.Option("--telemetry-timeout", help="Fade to neutral after this long without telemetry, s.")
    ] = 0.5,
    priority: Annotated[
        Optional[int],
        typer.Option("--priority", help="Run the loop under SCHED_FIFO at this priority (1-99; Linux, root)."),
    ] = None,
    dashboard: Annotated[
        Optional[str],
        typer.Option(
            "--dashboard",
            metavar="[HOST:PORT]",
            help=f"Serve a live dashboard (the rig in 3D, stroke use, telemetry, loop, Pause/Park/E-stop) on "
            f"HOST:PORT (alone: {DEFAULT_DASHBOARD}; port 0: any free port); open the URL it prints, with its token. "
            "The state stream and the commands need the token; the page itself and the rig's geometry do not "
            "(with a non-loopback HOST, anyone on that network can load those).",
        ),
    ] = None,
) -> None:
    """Drive a rig live: simulator telemetry -> cueing -> IK (or the rotary rig's PID) -> safety -> setpoints.

    Ctrl-C (or SIGTERM) parks the rig; a second one aborts the park with an e-stop (brake, hold, exit 130).
    """
    previous_term = signal.signal(signal.SIGTERM, _raise_interrupt)  # SIGTERM at start-up: as Ctrl-C
    try:
        _drive(source, rig, cueing, washout, sink or ["file:drive.csv"], force, plant, feedback, rate, duration,
               stats, source_filter, timeout, priority, dashboard)  # fmt: skip
    except KeyboardInterrupt:  # only before the loop ran (the loop turns signals into a park or an e-stop)
        sys.stderr.write(STARTUP_INTERRUPT_LINE + "\n")
        sys.stdout.flush()
        sys.stderr.flush()
        # Nothing to clean up (sinks closed, nothing sent).  os._exit, not an exception: a Ctrl-C that lands in
        # code an extension ran through PyRun_* marks the interpreter "interrupted" for good, and it would then
        # end by SIGINT (-2) whatever code it was given.
        os._exit(INTERRUPTED_EXIT)
    finally:
        signal.signal(signal.SIGTERM, previous_term)


def _stage(r, rig: str, cueing, washout, plant, feedback, rate, timeout):
    """The RigStage of the rig's kind (Stewart: the cueing chain; rotary: the attitude mapping and PID)."""
    from motionbase.live.safety import SafetyModel

    if r.kind == "rotary":
        from motionbase.live.rotary_stage import rotary_stage

        if cueing is not None or washout is not None:
            raise ConfigError(
                "--cueing: a rotary rig maps the attitude itself; --cueing and --washout are for Stewart rigs"
            )
        if plant is None and feedback is None:
            raise ConfigError(f"--plant: the {rig} rig's PID needs a measured angle: --plant sim or --feedback URL")
        return rotary_stage(r, plant, feedback=feedback is not None and plant is None, telemetry_timeout=timeout), None
    from motionbase.live.stewart_stage import StewartStage

    if plant is not None:
        raise ConfigError(f"--plant: only a rotary rig simulates its plant in the loop; {rig} is a Stewart rig")
    w = _load_cueing(cueing, washout)
    model = SafetyModel.from_rig(r, telemetry_timeout=timeout)
    return StewartStage(r, w, rate_hz=rate, safety_model=model), w


def _start_dashboard(address: str, stage, r, rig: str, rate: float):
    """Bind and start the dashboard (before anything is opened or commanded); print its URL with the token."""
    from motionbase.live.dashboard.process import parse_address, start_dashboard

    try:
        host, port = parse_address(address)
        board = start_dashboard(stage, r, host, port, rate_hz=rate, rig_name=rig)
    except ConfigError as err:
        raise ConfigError("--" + str(err)) from None
    print(f"dashboard: {board.url}", flush=True)
    return board


def _drive(source, rig, cueing, washout, sinks, force, plant, feedback, rate, duration, stats, source_filter,
           timeout, priority, dashboard=None) -> None:  # fmt: skip
    from motionbase.live.loop import MAX_RATE_HZ, MIN_RATE_HZ
    from motionbase.live.telemetry.udp import parse_accept_from
    from motionbase.rigs import load_rig

    if not MIN_RATE_HZ <= rate <= MAX_RATE_HZ:  # before the stage divides by it (NaN fails too)
        raise ConfigError(f"--rate: must be between {MIN_RATE_HZ:g} and {MAX_RATE_HZ:g} Hz, got {rate:g}")
    r = load_rig(rig)
    if stats:
        check_new_file(stats, force=force, parameter="--stats")  # another run's statistics are not replaced silently
    filt = parse_accept_from(source_filter) if source_filter else None
    stage, w = _stage(r, rig, cueing, washout, plant, feedback, rate, timeout)
    # The dashboard listens before anything is opened or warmed up: a port in use is one line, nothing commanded.
    board = None if dashboard is None else _start_dashboard(dashboard, stage, r, rig, rate)
    try:
        _drive_run(source, rig, r, stage, w, sinks, force, feedback, rate, duration, stats, filt, priority, board)
    finally:
        if board is not None:
            board.close()  # after the loop: the page has had the final state


def _drive_run(source, rig, r, stage, w, sinks, force, feedback, rate, duration, stats, filt, priority,
               board) -> None:  # fmt: skip
    from motionbase.live.loop import ESTOP_REASON, MONITOR_ESTOP_REASON, drive, write_stats
    from motionbase.live.sinks import open_sinks
    from motionbase.live.sources import open_source
    from motionbase.live.timing import set_realtime_priority

    run_id = uuid.uuid4().hex  # in the log's header line and end marker, and in the statistics
    try:
        out = open_sinks(sinks, stage.output_range, stage.record_columns, force=force, run_id=run_id)
    except ConfigError as err:  # the CLI's word for ?force=1
        text = str(err)
        if "exists; refusing to overwrite it" in text:
            text = text.split(" (use ")[0] + " (pass --force to replace it)"
        raise ConfigError(text) from None
    monitor = None
    src = open_source(source, source_filter=filt)
    try:
        if feedback is not None:
            from motionbase.live.feedback import FeedbackMonitor

            monitor = FeedbackMonitor.for_rig(feedback, r)
    except BaseException:
        src.close()
        raise
    live = sys.stderr.isatty()
    refused = set_realtime_priority(priority)
    if refused:
        sys.stderr.write(f"warning: {refused}; running with ordinary scheduling\n")

    def show(st, t):
        d = st.to_dict()
        sys.stderr.write(
            f"\r t={t:6.1f} s  ticks={d['ticks']}  period max={_fmt_or_dash(d['loop_period_ms']['max'], '.1f')} ms  "
            f"jitter p99={_fmt_or_dash(d['loop_jitter_us']['p99'], '.0f')} us  "
            f"latency p99={_fmt_or_dash(d['packet_to_output_latency_ms']['p99'], '.2f')} ms  "
            f"packets={d['packets'].get('accepted', 0)} malformed={d['malformed']}   "
        )

    def event(message: str) -> None:
        sys.stderr.write(("\n" if live else "") + message + "\n")

    result = drive(
        stage,
        src,
        out,
        rate_hz=rate,
        duration_s=duration,
        feedback=monitor,
        on_tick=show if live else None,
        on_event=event,
        monitor=None if board is None else board.monitor,
    )
    if live:
        sys.stderr.write("\n")
    data = result.to_dict()
    context = {"run_id": run_id, "rig": rig, "rig_kind": r.kind, "source": source}
    context["sink"] = sinks[0] if len(sinks) == 1 else sinks
    if w is not None:
        context.update(_cueing_context(w))
    if stats:
        write_stats(result, stats, **context, sinks=out.stats())
    print(summary_line(data, rate), flush=True)  # one line, never wrapped
    worker = data["cueing_worker"]
    if worker and "updates" in worker:
        wrate, upd = worker["achieved_update_rate_hz"], worker["update_time_ms"]
        console.print(
            f"cueing worker: {worker['updates']} updates at {_fmt_or_dash(wrate, '.1f')} Hz "
            f"(asked {worker['update_rate_hz']:g}); update time p50 {_fmt_or_dash(upd['p50'], '.1f')} ms, "
            f"p99 {_fmt_or_dash(upd['p99'], '.1f')} ms; fallbacks {worker['fallbacks']}",
            highlight=False,
        )
    if data["feedback_faults"]:
        faults = ", ".join(f"{k} {v}" for k, v in data["feedback_faults"].items())
        console.print(f"feedback faults: {faults}", highlight=False)
    if result.exit_reason == ESTOP_REASON:
        raise typer.Exit(code=INTERRUPTED_EXIT)
    if result.exit_reason.startswith("feedback:") or result.exit_reason == MONITOR_ESTOP_REASON:
        raise typer.Exit(code=1)  # a fault, or an e-stop from the dashboard: the rig did not park


def summary_line(data: dict, rate: float) -> str:
    """The one-line result of a drive: why it stopped, parked, ticks, max period, jitter, latency, packets."""
    jit, lat, per = data["loop_jitter_us"], data["packet_to_output_latency_ms"], data["loop_period_ms"]
    return (
        f"{data['exit_reason'] or 'stopped'}; parked: {data['parked']}; {data['ticks']} ticks at {rate:g} Hz "
        f"({data['late_ticks']} late, {data['missed_ticks']} missed); period max {_fmt_or_dash(per['max'], '.2f')} ms; "
        f"jitter p99 {_fmt_or_dash(jit['p99'], '.0f')} us, max {_fmt_or_dash(jit['max'], '.0f')} us; "
        f"latency p99 {_fmt_or_dash(lat['p99'], '.2f')} ms; samples used {data['samples_used']}; "
        f"malformed {data['malformed']}"
    )


@app.command("stream")
@_user_errors
def stream_command(
    vehicle: Annotated[
        str, typer.Option("--vehicle", help="jsbsim:SCENARIO, jsbsim:scripts/X.xml or a CSV/Parquet log.")
    ] = "jsbsim:b737-takeoff",
    to: Annotated[
        str, typer.Option("--to", help="Where to send FlightGear net-FDM packets: HOST:PORT.")
    ] = "127.0.0.1:5500",
    rate: Annotated[
        float, typer.Option("--rate", help="Packets per second, 1 to 1000 (a JSBSim flight is flown at it).")
    ] = 60.0,
    speed: Annotated[
        float, typer.Option("--speed", help="Playback speed, times real time: 0.01 to 100 (1 = real time).")
    ] = 1.0,
    duration: Annotated[
        Optional[float], typer.Option("--duration", help="Stream only this many seconds of the flight.")
    ] = None,
) -> None:
    """Stream a flight as FlightGear native net-FDM over UDP (as fgfs --native-fdm=socket,out does)."""
    from motionbase.live.stream import check_stream_options, resolve_destination, stream_fgnetfdm
    from motionbase.vehicle import load_vehicle_motion

    # Options first, then the host (its lookup can take a while), then the flight (it can take longer).
    check_stream_options(rate, speed)
    address = resolve_destination(to)
    motion = load_vehicle_motion(vehicle, rate, duration)
    sent = stream_fgnetfdm(motion, address, speed=speed, rate_hz=rate)
    console.print(f"sent {sent} net-FDM packets to {to}", highlight=False)
