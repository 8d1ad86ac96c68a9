"""Live telemetry sources: what the loop polls each tick, behind one typed protocol.

``fgnetfdm://HOST:PORT``  listen on HOST:PORT (0.0.0.0 for another machine) for FlightGear native net-FDM
                          (what ``fgfs --native-fdm=socket,out,...`` and JSBSim's FLIGHTGEAR output send);
``xplane://HOST:PORT[?bind=ADDR&listen=PORT]``  subscribe to X-Plane at HOST:PORT by RREF and listen for its
                          answers (on loopback for a local X-Plane, on all interfaces for a remote one);
``xplane-data://HOST:PORT?version=11|12``  listen for X-Plane's legacy DATA packets, laid out as X-Plane 11's or
                          12's (required: a DATA packet does not say which; checked against the motion);
``replay:FILE[?speed=S]`` replay a CSV/Parquet vehicle-motion log in real time (scaled by S);
``jsbsim:SCENARIO``       fly a JSBSim scenario in-process (flown ahead, then replayed in real time).

:class:`LiveSource` is to the live loop what :class:`motionbase.hydraulic.plants.Plant`
is to the closed-loop simulation: the one interface every source satisfies.

Network sources (:class:`UdpSource`) read within a budget per poll, lock to the first plausible sender unless
``source_filter`` names one (:func:`~motionbase.live.telemetry.udp.parse_accept_from`), and count every datagram
(:mod:`motionbase.live.telemetry.udp`).  RREF (``xplane://``) is the recommended X-Plane source.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Protocol, runtime_checkable
from urllib.parse import parse_qs, urlparse

import numpy as np

from motionbase.errors import ConfigError
from motionbase.live.telemetry.fgnetfdm import FGNetFDMDecoder
from motionbase.live.telemetry.sample import TelemetrySample
from motionbase.live.telemetry.udp import UdpReceiver, parse_accept_from
from motionbase.live.telemetry.xplane import DataDecoder, XPlaneRrefClient, data_layout
from motionbase.live.timing import LOOP_CLOCK
from motionbase.live.urls import host_port, query_float
from motionbase.motion import VehicleMotion
from motionbase.vehicle import load_vehicle_motion
from motionbase.vehicle.log_checks import LogChecks

__all__ = ["LiveSource", "ReplaySource", "UdpSource", "open_source"]


@runtime_checkable
class LiveSource(Protocol):
    """What the live loop needs from a telemetry source."""

    name: str

    def poll(self, now: float) -> TelemetrySample | None:
        """The newest sample that arrived since the last poll, or None; never blocks."""
        ...

    @property
    def finished(self) -> bool:
        """True once a finite source (a replay) has delivered its last sample."""
        ...

    @property
    def stats(self) -> dict:
        """Counters: received, accepted, and why the rest were refused."""
        ...

    def close(self) -> None:
        """Release sockets and files."""
        ...


class ReplaySource:
    """Replays a :class:`VehicleMotion` against the wall clock, like a live simulator.

    ``poll(now)`` returns the newest sample whose time has come (scaled by
    ``speed``) if it is newer than the last one returned, else None.
    """

    def __init__(self, motion: VehicleMotion, speed: float = 1.0, name: str = "replay") -> None:
        if not speed > 0 or not math.isfinite(speed):
            raise ConfigError(f"source: replay speed must be a positive number, got {speed!r}")
        self.motion, self.speed, self.name = motion, float(speed), name
        self.t0: float | None = None
        self.index = -1
        self.stats = {"received": 0, "accepted": 0}

    def poll(self, now: float) -> TelemetrySample | None:
        if self.t0 is None:
            self.t0 = now
        m = self.motion
        elapsed = m.t[0] + (now - self.t0) * self.speed
        k = int(np.searchsorted(m.t, elapsed, side="right")) - 1
        if k <= self.index or k < 0:
            return None
        skipped = k - self.index - 1
        self.index = k
        self.stats["received"] += 1 + skipped
        self.stats["accepted"] += 1
        return TelemetrySample(
            t=float(m.t[k]),
            received_at=now,
            sequence=k,
            specific_force=m.specific_force[k],
            angular_velocity=m.angular_velocity[k],
            attitude=m.attitude[k],
            angular_acceleration=m.angular_acceleration[k],
            paused=False,
        )

    @property
    def finished(self) -> bool:
        return self.index >= len(self.motion) - 1

    def close(self) -> None:
        pass


class UdpSource:
    """A :class:`~motionbase.live.telemetry.udp.UdpReceiver` (or X-Plane RREF client) as a driver source."""

    def __init__(self, receiver: UdpReceiver, name: str, client: XPlaneRrefClient | None = None):
        self.receiver, self.name, self.client = receiver, name, client
        self.finished = False

    def poll(self, now: float) -> TelemetrySample | None:
        return (self.client or self.receiver).poll(now)

    @property
    def stats(self) -> dict:
        """The receiver's counters (:class:`~motionbase.live.telemetry.udp.ReceiverStats`), plus the
        decoder's diagnostics when it has any (``layout_mismatches``, ``error``)."""
        out = self.receiver.stats.to_dict()
        diagnostics = getattr(self.receiver.decoder, "diagnostics", None)
        if diagnostics is not None:
            out.update(diagnostics())
        return out

    def close(self) -> None:
        (self.client or self.receiver).close()


def open_source(
    spec: str,
    *,
    sample_rate_hz: float = 100.0,
    source_filter: str | tuple[str, int] | None = None,
) -> LiveSource:
    """A driver source from its name (see the module docstring).

    ``source_filter`` accepts datagrams from that sender only: an IP, ``(ip, port)``,
    or the text ``"IP"`` / ``"IP:PORT"`` (:func:`~motionbase.live.telemetry.udp.parse_accept_from`).
    Without it a network source locks to the first sender whose datagram decodes
    to a plausible sample.  It applies to network sources, and is refused for a
    replay or a JSBSim flight rather than silently ignored; for ``xplane://`` it
    must be X-Plane's own address.

    Raises
    ------
    ConfigError
        Unknown scheme, bad port or query, missing log file, a bad or misplaced
        ``source_filter``, or ``xplane-data://`` without ``version=11|12``.
    """
    if source_filter is not None and spec.startswith(("jsbsim:", "replay:")):
        raise ConfigError(
            f"source_filter: accepting datagrams from {source_filter} applies only to network sources "
            f"(fgnetfdm://, xplane://, xplane-data://), not to {spec.split(':')[0]}:"
        )
    if isinstance(source_filter, str):
        source_filter = parse_accept_from(source_filter)
    if spec.startswith("jsbsim:"):
        return ReplaySource(load_vehicle_motion(spec, sample_rate_hz), 1.0, spec)
    if spec.startswith("replay:"):
        path, _, query = spec[len("replay:") :].partition("?")
        speed = query_float(parse_qs(query), "speed", 1.0, "source")
        if not Path(path).exists():
            raise ConfigError(f"source: no such log file {path!r}")
        # The log's values must be plausible, as for cue (the loop would drop every implausible sample in
        # silence); a gap in time stays: the loop fades through it, as it does for a simulator that stalls.
        return ReplaySource(load_vehicle_motion(path, checks=LogChecks(max_gap_s=math.inf)), speed, spec)
    url = urlparse(spec)
    if url.scheme == "fgnetfdm":
        host, port = host_port(url, "source", 5500)
        return UdpSource(
            UdpReceiver(FGNetFDMDecoder(), port=port, host=host, source=source_filter, clock=LOOP_CLOCK), spec
        )
    if url.scheme == "xplane-data":
        host, port = host_port(url, "source", 49001)
        versions = parse_qs(url.query).get("version")
        if not versions:
            raise ConfigError(
                f"source: {spec!r} needs ?version=11 or ?version=12 (X-Plane's major version): a DATA packet "
                f"does not say which layout it uses"
            )
        decoder = DataDecoder(data_layout(versions[-1]))
        return UdpSource(UdpReceiver(decoder, port=port, host=host, source=source_filter, clock=LOOP_CLOCK), spec)
    if url.scheme == "xplane":
        host, port = host_port(url, "source", 49000)
        query = parse_qs(url.query)
        local = int(query_float(query, "listen", 0, "source"))
        # Listen where X-Plane can answer: loopback for a local X-Plane, all interfaces for a remote one
        # (only datagrams from X-Plane's address are accepted either way).
        bind = query.get("bind", ["127.0.0.1" if host.startswith("127.") or host == "localhost" else "0.0.0.0"])[-1]
        if source_filter is not None:
            ip = source_filter if isinstance(source_filter, str) else source_filter[0]
            if ip != parse_accept_from(host):
                raise ConfigError(
                    f"source_filter: X-Plane RREF answers come from X-Plane's address {host}, not {ip}; "
                    f"leave source_filter out or make it {host}"
                )
        client = XPlaneRrefClient((host, port), port=local, host=bind, clock=LOOP_CLOCK)
        return UdpSource(client.receiver, spec, client)
    raise ConfigError(
        f"source: unknown source {spec!r}; expected fgnetfdm://HOST:PORT, xplane://HOST:PORT, "
        f"xplane-data://HOST:PORT?version=11|12, replay:FILE or jsbsim:SCENARIO"
    )
