"""Streaming our own flights: a vehicle motion sent as FlightGear net-FDM, for rigs and tests without FlightGear."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable

from motionbase.errors import ConfigError
from motionbase.live.telemetry.fgnetfdm import encode, record_from_motion
from motionbase.live.timing import SENDER_SPIN_S, sleep_until
from motionbase.live.urls import resolve_ipv4
from motionbase.motion import VehicleMotion

__all__ = ["MAX_SPEED", "MAX_STREAM_RATE_HZ", "MIN_SPEED", "check_stream_options", "resolve_destination",
           "stream_fgnetfdm"]  # fmt: skip

#: Upper bound of the packet rate, per second: FlightGear itself sends net-FDM at 60-120 Hz, and a JSBSim
#: flight is flown at this rate too (above it memory, not realism, grows).
MAX_STREAM_RATE_HZ = 1000.0
#: Bounds of the playback speed (times real time): beyond 100 a flight is a burst of packets, not telemetry
#: (``inf`` would send every packet at once).
MIN_SPEED, MAX_SPEED = 0.01, 100.0


def check_stream_options(rate_hz: float | None, speed: float) -> None:
    """Refuse a packet rate outside 1 to :data:`MAX_STREAM_RATE_HZ` and a speed outside ``MIN_SPEED``-``MAX_SPEED``.

    Raises
    ------
    ConfigError
        Naming ``rate_hz`` or ``speed``.

    Examples
    --------
    >>> check_stream_options(60.0, 1.0)
    >>> check_stream_options(1e9, 1.0)
    Traceback (most recent call last):
    ...
    motionbase.errors.ConfigError: rate_hz: must be between 1 and 1000 packets per second, got 1e+09
    """
    if rate_hz is not None and not 1.0 <= rate_hz <= MAX_STREAM_RATE_HZ:  # NaN fails too
        raise ConfigError(f"rate_hz: must be between 1 and {MAX_STREAM_RATE_HZ:g} packets per second, got {rate_hz:g}")
    if not MIN_SPEED <= speed <= MAX_SPEED:
        raise ConfigError(f"speed: must be between {MIN_SPEED:g} and {MAX_SPEED:g} times real time, got {speed:g}")


def resolve_destination(to: str, parameter: str = "to") -> tuple[str, int]:
    """``"HOST:PORT"`` → ``(IPv4 address, port)``, the host resolved now (not at the first packet).

    Raises
    ------
    ConfigError
        Naming ``parameter`` and the host: no port, a port outside 1-65535, or a host that does not resolve.
    """
    host, _, port = to.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(f"{parameter}: expected HOST:PORT with a port from 1 to 65535, got {to!r}")
    return resolve_ipv4(host, parameter), int(port)


def stream_fgnetfdm(
    motion: VehicleMotion,
    address: tuple[str, int],
    *,
    speed: float = 1.0,
    rate_hz: float | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> int:
    """Send a vehicle motion as FlightGear net-FDM packets over UDP, paced in real time.

    What ``fgfs --native-fdm=socket,out,...`` sends, for rigs and tests without
    FlightGear.  ``rate_hz`` thins the samples (default: every sample).
    Returns the number of packets sent.
    """
    check_stream_options(rate_hz, speed)
    step = 1
    if rate_hz is not None:
        step = max(1, int(round(1.0 / (rate_hz * motion.dt))))
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        start = clock()
        for k in range(0, len(motion), step):
            deadline = start + (motion.t[k] - motion.t[0]) / speed
            sleep_until(deadline, clock, SENDER_SPIN_S)
            record = record_from_motion(
                motion.specific_force[k],
                motion.angular_velocity[k],
                motion.attitude[k],
                cur_time=int(round(motion.t[k] * 1000)),
            )
            sock.sendto(encode(record), address)
            sent += 1
    return sent
