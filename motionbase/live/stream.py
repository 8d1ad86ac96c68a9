"""Streaming our own flights: a vehicle motion sent as FlightGear net-FDM, for rigs and tests without FlightGear."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable

from motionbase.errors import ConfigError
from motionbase.live.telemetry.fgnetfdm import encode, record_from_motion
from motionbase.live.timing import SENDER_SPIN_S, sleep_until
from motionbase.motion import VehicleMotion

__all__ = ["stream_fgnetfdm"]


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
    if not speed > 0:
        raise ConfigError(f"speed: must be positive, got {speed!r}")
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
