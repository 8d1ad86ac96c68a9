"""``motionbase drive`` and ``motionbase stream``: driving a rig live, and streaming a flight as telemetry
(registered on :data:`app`)."""

from __future__ import annotations

import sys
from typing import Annotated, Optional

import typer

from motionbase.cli.app import (
    CueingOption,
    RigOption,
    WashoutOption,
    _check_writable,
    _cueing_context,
    _fmt_or_dash,
    _load_cueing,
    _user_errors,
    app,
    console,
)
from motionbase.errors import ConfigError


@app.command("drive")
@_user_errors
def drive_command(
    source: Annotated[
        str,
        typer.Option(
            "--source",
            help="fgnetfdm://HOST:PORT | xplane://HOST:PORT | xplane-data://HOST:PORT | replay:FILE[?speed=S] "
            "| jsbsim:SCENARIO",
        ),
    ] = "jsbsim:b737-takeoff",
    rig: RigOption = "electric-6dof",
    cueing: CueingOption = None,
    washout: WashoutOption = None,
    sink: Annotated[
        str,
        typer.Option(
            "--sink",
            help="udp://HOST:PORT?format=TEMPLATE&bits=N | serial:///dev/ttyUSB0?baud=B&format=... | file:PATH",
        ),
    ] = "file:drive.csv",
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
        Optional[str], typer.Option("--accept-from", help="Only accept telemetry from this IP (or IP:PORT).")
    ] = None,
    timeout: Annotated[
        float, typer.Option("--telemetry-timeout", help="Fade to neutral after this long without telemetry, s.")
    ] = 0.5,
    priority: Annotated[
        Optional[int],
        typer.Option("--priority", help="Run the loop under SCHED_FIFO at this priority (1-99; Linux, root)."),
    ] = None,
) -> None:
    """Drive a rig live: simulator telemetry -> cueing (classical washout) -> IK -> safety -> actuator setpoints."""
    from motionbase.live.loop import drive, write_stats
    from motionbase.live.safety import SafetyModel
    from motionbase.live.sinks import open_sink
    from motionbase.live.sources import open_source
    from motionbase.live.timing import set_realtime_priority
    from motionbase.platform.loader import load_stewart_rig

    r = load_stewart_rig(rig)
    w = _load_cueing(cueing, washout)
    if stats:
        _check_writable(stats, "--stats")
    filt = None
    if source_filter:
        host, _, port = source_filter.partition(":")
        filt = (host, int(port)) if port.isdigit() else host
    src = open_source(source, source_filter=filt)
    out = open_sink(sink, r)
    model = SafetyModel.from_rig(r, telemetry_timeout=timeout)
    live = sys.stderr.isatty()
    refused = set_realtime_priority(priority)
    if refused:
        sys.stderr.write(f"warning: {refused}; running with ordinary scheduling\n")

    def show(st, t):
        d = st.to_dict()
        sys.stderr.write(
            f"\r t={t:6.1f} s  ticks={d['ticks']}  jitter p99={_fmt_or_dash(d['loop_jitter_us']['p99'], '.0f')} us  "
            f"latency p99={_fmt_or_dash(d['packet_to_output_latency_ms']['p99'], '.2f')} ms  "
            f"packets={d['packets'].get('accepted', 0)} malformed={d['malformed']}   "
        )

    result = drive(
        r, w, src, out, rate_hz=rate, duration_s=duration, safety_model=model, on_tick=show if live else None
    )
    if live:
        sys.stderr.write("\n")
    data = result.to_dict()
    if stats:
        write_stats(result, stats, rig=rig, **_cueing_context(w), source=source, sink=sink)
    jit, lat = data["loop_jitter_us"], data["packet_to_output_latency_ms"]
    console.print(
        f"{data['exit_reason'] or 'stopped'}; parked: {data['parked']}; {data['ticks']} ticks at {rate:g} Hz; "
        f"jitter p99 {_fmt_or_dash(jit['p99'], '.0f')} us; latency p99 {_fmt_or_dash(lat['p99'], '.2f')} ms; "
        f"samples used {data['samples_used']}; malformed {data['malformed']}",
        highlight=False,
    )
    worker = data["cueing_worker"]
    if worker:
        rate, upd = worker["achieved_update_rate_hz"], worker["update_time_ms"]
        console.print(
            f"cueing worker: {worker['updates']} updates at {_fmt_or_dash(rate, '.1f')} Hz "
            f"(asked {worker['update_rate_hz']:g}); update time p50 {_fmt_or_dash(upd['p50'], '.1f')} ms, "
            f"p99 {_fmt_or_dash(upd['p99'], '.1f')} ms; fallbacks {worker['fallbacks']}",
            highlight=False,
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
    rate: Annotated[float, typer.Option("--rate", help="Packets per second.")] = 60.0,
    speed: Annotated[float, typer.Option("--speed", help="Playback speed (1 = real time).")] = 1.0,
    duration: Annotated[
        Optional[float], typer.Option("--duration", help="Stream only this many seconds of the flight.")
    ] = None,
) -> None:
    """Stream a flight as FlightGear native net-FDM over UDP (as fgfs --native-fdm=socket,out does)."""
    from motionbase.live.stream import stream_fgnetfdm
    from motionbase.vehicle import load_vehicle_motion

    host, _, port = to.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(f"--to: expected HOST:PORT with a port from 1 to 65535, got {to!r}")
    if not rate > 0:
        raise ConfigError(f"--rate: must be positive, got {rate:g}")
    motion = load_vehicle_motion(vehicle, max(rate, 1.0), duration)
    sent = stream_fgnetfdm(motion, (host, int(port)), speed=speed, rate_hz=rate)
    console.print(f"sent {sent} net-FDM packets to {host}:{port}", highlight=False)
