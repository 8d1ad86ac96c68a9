"""X-Plane telemetry over UDP: RREF dataref subscriptions and legacy DATA packets.

All X-Plane UDP messages are little-endian: ``int32`` integers, IEEE-754
``float32`` values, a 4-character ASCII label and one more byte (a NUL in what
we send; X-Plane's own fifth byte varies between versions and is ignored).

RREF — subscribe to datarefs
----------------------------
Request, sent to X-Plane's receive port (49000), 413 bytes, one per dataref::

    offset  size  content
         0     5  b"RREF\\0"
         5     4  int32 frequency, Hz (0 stops the subscription)
         9     4  int32 index, echoed in the answers
        13   400  dataref path, ASCII, NUL-terminated and NUL-padded

Answer, sent by X-Plane to the request's source address and port, ``5 + 8 n`` bytes::

         0     5  b"RREF" + one byte
    5 + 8k     4  int32 index (as requested)
    9 + 8k     4  float32 value (every dataref arrives as a float)

X-Plane keeps sending until unsubscribed, and forgets every subscription when it
restarts: :class:`XPlaneRrefClient` resends the requests after a silence.

Datarefs subscribed (:data:`DEFAULT_CHANNELS`), and their conversion to SI:

=======================================  ======  =============================================
dataref                                  unit    motionbase quantity
=======================================  ======  =============================================
``sim/flightmodel/forces/g_axil``        g       ``f_x = −g0 · g_axil``
``sim/flightmodel/forces/g_side``        g       ``f_y = +g0 · g_side``
``sim/flightmodel/forces/g_nrml``        g       ``f_z = −g0 · g_nrml``
``sim/flightmodel/position/P, Q, R``     deg/s   body rates p, q, r
``sim/flightmodel/position/P_dot, ...``  deg/s²  body angular accelerations
``sim/flightmodel/position/phi, theta,   deg     roll, pitch, yaw (true heading),
psi``                                            made continuous across ±180°/360°
``sim/time/paused``                      0/1     paused flag
``sim/time/total_running_time_sec``      s       sample time (keeps running while paused)
=======================================  ======  =============================================

The g-loads are forces over weight in X-Plane's aircraft axes (x right, y up,
z aft), so ``g_nrml = 1`` in level flight and ``g_axil`` is negative on a take-off
roll; hence the signs above (``g0 = 9.80665`` m/s²).  Every channel's unit, sign
and the sources establishing it are one row of
:data:`motionbase.live.telemetry.channels.CHANNELS`; the subscription and the
DATA layouts are built from that table.  RREF is the recommended X-Plane source:
its dataref signs are established, and it carries the pause flag and angular
accelerations.

The running time is a float32: above 2¹⁷ s (36 h of X-Plane uptime) its
resolution exceeds 15 ms and consecutive frames may share a time stamp.

DATA — the legacy "Data Output" packet
--------------------------------------
Enabled per group on X-Plane's Data Output screen ("network via UDP"), ``5 + 36 n`` bytes::

         0      5  b"DATA" + one byte
    5 + 36k     4  int32 group index
    9 + 36k    32  float32 values[8] (−999 marks an unused slot)

Groups used (:class:`DataLayout`; slots counted from 0)::

    group  content                                        used
        1  times: real, total, mission, timer, -, zulu,    slot 1 total time, s (optional)
           local, hobbs
        3  speeds: kias, keas, ktas, ktgs, -, mph ...      decoded, not used for motion
        4  mach, -, vvi, -, g-load normal, axial, side, -  slots 4, 5, 6 (g)
       16  angular velocities                              X-Plane ≤ 11: Q, P, R rad/s;
                                                           X-Plane 12: P, Q, R deg/s
       17  pitch, roll, true heading, magnetic heading     slots 0, 1, 2 (deg)

The g-loads are read with the RREF datarefs' signs, which for DATA are
*contested* (ArduPilot and QGroundControl use the opposite axial sign; see
:mod:`~motionbase.live.telemetry.channels`).  Group 16's order and unit changed
with X-Plane 12, and nothing in a DATA packet says which version sent it: the
version must be given (``xplane-data://HOST:PORT?version=11|12``,
:data:`XPLANE_11_DATA` / :data:`XPLANE_12_DATA`).  :class:`DataDecoder` then checks
it against the motion (:class:`LayoutCheck`: group 16 against the rate of change
of group 17) and refuses the stream, with a one-line error, when they disagree.
DATA carries no pause flag.

Every decoder rejects values no aircraft can have
(:mod:`~motionbase.live.telemetry.plausibility`) before they touch its state.
"""

from __future__ import annotations

import math
import struct
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from motionbase.errors import ConfigError
from motionbase.live.telemetry import plausibility as pl
from motionbase.live.telemetry.channels import DEG, Channel, channels_for
from motionbase.live.telemetry.fgnetfdm import body_rates
from motionbase.live.telemetry.sample import IMPLAUSIBLE, NO_SAMPLE, TelemetrySample, unwrap_angle
from motionbase.live.telemetry.udp import LOOPBACK, ReceiverStats, UdpReceiver
from motionbase.motion import STANDARD_GRAVITY

XPLANE_PORT = 49000  #: X-Plane's UDP receive port
DATAREF_FIELD_BYTES = 400
RREF_REQUEST_SIZE = 5 + 4 + 4 + DATAREF_FIELD_BYTES  # 413
DATA_GROUP_BYTES = 36
UNUSED_SLOT = -999.0  #: X-Plane's filler for an unused DATA slot

_RREF_REQUEST = struct.Struct(f"<5sii{DATAREF_FIELD_BYTES}s")
_RREF_PAIR = struct.Struct("<if")
_DATA_GROUP = struct.Struct("<i8f")

#: Quantities a channel can feed, and how many components each has.
QUANTITIES = {
    "specific_force": 3,
    "angular_velocity": 3,
    "angular_acceleration": 3,
    "attitude": 3,
    "paused": 1,
    "time": 1,
}


# ----------------------------------------------------------------------------- RREF


@dataclass(frozen=True)
class RrefChannel:
    """One subscribed dataref: ``SI value = X-Plane value · factor`` into ``quantity[component]``."""

    dataref: str
    quantity: str
    component: int
    factor: float

    def __post_init__(self) -> None:
        if self.quantity not in QUANTITIES:
            raise ConfigError(f"RREF channel {self.dataref}: quantity must be one of {sorted(QUANTITIES)}")
        if not 0 <= self.component < QUANTITIES[self.quantity]:
            raise ConfigError(f"RREF channel {self.dataref}: component {self.component} out of range")
        raw = self.dataref.encode("ascii", "replace")
        if not raw or len(raw) >= DATAREF_FIELD_BYTES:
            raise ConfigError(f"RREF channel: dataref must be 1-{DATAREF_FIELD_BYTES - 1} ASCII characters")


G = STANDARD_GRAVITY
#: The datarefs of the module docstring, in subscription order (the ``rref`` rows of
#: :data:`motionbase.live.telemetry.channels.CHANNELS`).
DEFAULT_CHANNELS: tuple[RrefChannel, ...] = tuple(
    RrefChannel(c.name, c.quantity, c.component, c.factor) for c in channels_for("rref")
)

#: Where each quantity starts in the decoder's flat list of values.
_FLAT = {"specific_force": 0, "angular_velocity": 3, "attitude": 6, "angular_acceleration": 9, "paused": 12, "time": 13}

#: Largest plausible |SI value| per (quantity, component); see :mod:`~motionbase.live.telemetry.plausibility`.
_BOUND = {
    ("specific_force", 0): pl.MAX_PLAUSIBLE_SPECIFIC_FORCE,
    ("specific_force", 1): pl.MAX_PLAUSIBLE_SPECIFIC_FORCE,
    ("specific_force", 2): pl.MAX_PLAUSIBLE_SPECIFIC_FORCE,
    ("angular_velocity", 0): pl.MAX_PLAUSIBLE_RATE,
    ("angular_velocity", 1): pl.MAX_PLAUSIBLE_RATE,
    ("angular_velocity", 2): pl.MAX_PLAUSIBLE_RATE,
    ("angular_acceleration", 0): pl.MAX_PLAUSIBLE_ANGULAR_ACCELERATION,
    ("angular_acceleration", 1): pl.MAX_PLAUSIBLE_ANGULAR_ACCELERATION,
    ("angular_acceleration", 2): pl.MAX_PLAUSIBLE_ANGULAR_ACCELERATION,
    ("attitude", 0): pl.MAX_PLAUSIBLE_RAW_ANGLE,
    ("attitude", 1): pl.MAX_PLAUSIBLE_PITCH,
    ("attitude", 2): pl.MAX_PLAUSIBLE_RAW_ANGLE,
    ("paused", 0): math.inf,
    ("time", 0): pl.MAX_PLAUSIBLE_TIME,
}


@dataclass(frozen=True)
class RrefSubscription:
    """The datarefs to ask for, their rate and their indices (``first_index`` upwards)."""

    channels: tuple[RrefChannel, ...] = DEFAULT_CHANNELS
    rate_hz: int = 60
    first_index: int = 1

    def __post_init__(self) -> None:
        if not isinstance(self.rate_hz, int) or not 1 <= self.rate_hz <= 1000:
            raise ConfigError(f"RREF rate_hz must be an integer 1-1000, got {self.rate_hz!r}")
        if not isinstance(self.first_index, int) or self.first_index < 0:
            raise ConfigError(f"RREF first_index must be a non-negative integer, got {self.first_index!r}")
        slots = [(c.quantity, c.component) for c in self.channels]
        if len(set(slots)) != len(slots):
            raise ConfigError("RREF subscription: two channels feed the same quantity component")
        for quantity in ("specific_force", "angular_velocity", "attitude"):
            if sum(q == quantity for q, _ in slots) != 3:
                raise ConfigError(f"RREF subscription: needs all three components of {quantity}")
        accel = sum(q == "angular_acceleration" for q, _ in slots)
        if accel not in (0, 3):
            raise ConfigError("RREF subscription: angular_acceleration needs all three components or none")

    def index(self, k: int) -> int:
        return self.first_index + k

    def requests(self, rate_hz: int | None = None) -> list[bytes]:
        """One request per channel (``rate_hz=0`` unsubscribes)."""
        rate = self.rate_hz if rate_hz is None else rate_hz
        return [rref_request(c.dataref, self.index(k), rate) for k, c in enumerate(self.channels)]


def rref_request(dataref: str, index: int, rate_hz: int) -> bytes:
    """The 413-byte RREF request for one dataref (layout in the module docstring)."""
    raw = dataref.encode("ascii")
    if len(raw) >= DATAREF_FIELD_BYTES:
        raise ConfigError(f"dataref {dataref[:40]}...: longer than {DATAREF_FIELD_BYTES - 1} characters")
    return _RREF_REQUEST.pack(b"RREF\0", int(rate_hz), int(index), raw)


def decode_rref(packet: bytes) -> list[tuple[int, float]] | None:
    """``[(index, value), ...]`` of an RREF answer; None if it is not one (never raises)."""
    n, rest = divmod(len(packet) - 5, _RREF_PAIR.size)
    if n < 1 or rest or packet[:4] != b"RREF":
        return None
    return list(_RREF_PAIR.iter_unpack(memoryview(packet)[5:]))


class RrefDecoder:
    """RREF answers → :class:`TelemetrySample`, merging values by index.

    X-Plane may spread one frame's values over several datagrams; the decoder
    keeps the latest value of every channel and returns a sample from each
    datagram once every channel has been heard at least once (before that:
    :data:`NO_SAMPLE`).  A datagram with a non-finite value, or none of our
    indices, is malformed (None).  A datagram with any value beyond its
    plausibility bound (:mod:`~motionbase.live.telemetry.plausibility`) is
    :data:`IMPLAUSIBLE` and none of its values is kept, so a garbage value never
    persists into later samples.  Without a ``time`` channel the sample time is
    the receive time.
    """

    checks_plausibility = True

    def __init__(self, subscription: RrefSubscription = RrefSubscription()) -> None:
        self.subscription = subscription
        channels = subscription.channels
        self._slot = {subscription.index(k): k for k in range(len(channels))}
        self._bound = [_BOUND[(c.quantity, c.component)] for c in channels]
        self._factor = [c.factor for c in channels]
        self._dest = [_FLAT[c.quantity] + c.component for c in channels]
        self._has_accel = any(c.quantity == "angular_acceleration" for c in channels)
        self._has_paused = any(c.quantity == "paused" for c in channels)
        self._values = [math.nan] * len(channels)
        self._heard = [False] * len(channels)
        self._missing = len(channels)
        self.sequence = 0
        self._roll: float | None = None
        self._yaw: float | None = None

    def reset(self) -> None:
        """Forget every value (after a re-subscription to a restarted X-Plane)."""
        self._values = [math.nan] * len(self._values)
        self._heard = [False] * len(self._heard)
        self._missing = len(self._heard)

    def __call__(self, packet: bytes, received_at: float):
        pairs = decode_rref(packet)
        if pairs is None:
            return None
        slot, bound, factor = self._slot, self._bound, self._factor
        updates = [(slot[i], v) for i, v in pairs if i in slot]
        if not updates:
            return None
        for _k, v in updates:
            if not math.isfinite(v):
                return None
        for k, v in updates:
            if not abs(v * factor[k]) <= bound[k]:
                return IMPLAUSIBLE
        values, heard = self._values, self._heard
        for k, v in updates:
            values[k] = v
            if not heard[k]:
                heard[k] = True
                self._missing -= 1
        if self._missing:
            return NO_SAMPLE
        self.sequence += 1
        return self._sample(received_at)

    def _sample(self, received_at: float) -> TelemetrySample:
        # One flat list: 0-2 specific force, 3-5 rates, 6-8 attitude, 9-11 angular acceleration, 12 paused, 13 time.
        flat = [0.0] * 14
        flat[13] = float(received_at)
        for dest, factor, value in zip(self._dest, self._factor, self._values):
            flat[dest] = value * factor
        roll = self._roll = unwrap_angle(flat[6], self._roll)
        yaw = self._yaw = unwrap_angle(flat[8], self._yaw)
        return TelemetrySample(
            t=flat[13],
            received_at=float(received_at),
            sequence=self.sequence,
            specific_force=np.array(flat[0:3]),
            angular_velocity=np.array(flat[3:6]),
            attitude=np.array((roll, flat[7], yaw)),
            angular_acceleration=np.array(flat[9:12]) if self._has_accel else None,
            paused=(flat[12] >= 0.5) if self._has_paused else None,
        )


def resubscribe_due(now: float, last_packet_at: float | None, last_request_at: float | None, silence_s: float) -> bool:
    """Whether to (re)send the RREF requests: never sent, or nothing heard for ``silence_s``
    since both the last answer and the last request."""
    if last_request_at is None:
        return True
    latest = last_request_at if last_packet_at is None else max(last_packet_at, last_request_at)
    return now - latest >= silence_s


class XPlaneRrefClient:
    """Subscribe to X-Plane's datarefs and receive them, re-subscribing after silence.

    Parameters
    ----------
    xplane_address : (str, int)
        Where X-Plane listens (default ``("127.0.0.1", 49000)``).
    subscription : RrefSubscription
    port : int
        Local port (0: any); X-Plane answers to it.
    host : str
        Local address to bind (loopback default).
    resubscribe_after_s : float
        Silence after which the requests are sent again (X-Plane restarted,
        loaded a new aircraft, or lost the first requests).
    clock : callable
        Monotonic clock, s.

    Only datagrams from X-Plane's address are accepted (the receiver's source
    filter), and from the port of the first plausible answer on (the sender lock).
    """

    def __init__(
        self,
        xplane_address: tuple[str, int] = (LOOPBACK, XPLANE_PORT),
        subscription: RrefSubscription = RrefSubscription(),
        port: int = 0,
        host: str = LOOPBACK,
        resubscribe_after_s: float = 2.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not (math.isfinite(resubscribe_after_s) and resubscribe_after_s > 0):
            raise ConfigError(f"resubscribe_after_s must be positive, got {resubscribe_after_s!r}")
        self.xplane_address = (str(xplane_address[0]), int(xplane_address[1]))
        self.subscription = subscription
        self.resubscribe_after_s = float(resubscribe_after_s)
        self.decoder = RrefDecoder(subscription)
        # Only X-Plane's address, and the port it answers from once known.
        self.receiver = UdpReceiver(
            self.decoder, port=port, host=host, source=self.xplane_address[0], lock_first_sender=True, clock=clock
        )
        self.last_request_at: float | None = None
        self.subscriptions_sent = 0

    @property
    def stats(self) -> ReceiverStats:
        return self.receiver.stats

    def subscribe(self, now: float | None = None) -> None:
        """Send every request now."""
        now = self.receiver.clock() if now is None else float(now)
        if self.last_request_at is not None:
            self.decoder.reset()  # values from before the silence are not this frame's
            self.receiver.unlock()  # a restarted X-Plane may answer from another port (its IP is still required)
        for request in self.subscription.requests():
            self.receiver.send(request, self.xplane_address)
        self.last_request_at = now
        self.subscriptions_sent += 1

    def poll(self, now: float | None = None) -> TelemetrySample | None:
        """(Re)subscribe if due, then :meth:`UdpReceiver.poll`."""
        now = self.receiver.clock() if now is None else float(now)
        sample = self.receiver.poll(now)
        if resubscribe_due(now, self.receiver.last_packet_at, self.last_request_at, self.resubscribe_after_s):
            self.subscribe(now)
        return sample

    def close(self) -> None:
        """Unsubscribe (rate 0) and close the socket."""
        if self.last_request_at is not None:
            for request in self.subscription.requests(rate_hz=0):
                self.receiver.send(request, self.xplane_address)
        self.receiver.close()

    def __enter__(self) -> XPlaneRrefClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ----------------------------------------------------------------------------- DATA


@dataclass(frozen=True)
class DataLayout:
    """Where a DATA packet keeps the motion quantities: the DATA rows of
    :data:`~motionbase.live.telemetry.channels.CHANNELS` for one X-Plane version.

    ``channels`` feed specific force, body rates and attitude (all required) and
    optionally ``time`` (a group that may be absent: then the receive time is used).
    """

    name: str
    version: int
    channels: tuple[Channel, ...]

    @property
    def required_groups(self) -> tuple[int, ...]:
        return tuple(sorted({c.group for c in self.channels if c.quantity != "time"}))

    @property
    def time_channel(self) -> Channel | None:
        return next((c for c in self.channels if c.quantity == "time"), None)


#: X-Plane 10 and 11: group 16 is Q, P, R in rad/s.
XPLANE_11_DATA = DataLayout("X-Plane 11", 11, channels_for("data11"))
#: X-Plane 12: group 16 is P, Q, R in deg/s.
XPLANE_12_DATA = DataLayout("X-Plane 12", 12, channels_for("data12"))
#: The layouts by X-Plane version (``xplane-data://HOST:PORT?version=11|12``).
DATA_LAYOUTS = {11: XPLANE_11_DATA, 12: XPLANE_12_DATA}


def data_layout(version: int | str) -> DataLayout:
    """The layout for ``version`` (11 or 12; 10 reads as 11).

    Raises
    ------
    ConfigError
        Anything else (naming ``source``).
    """
    try:
        v = int(str(version).strip())
    except ValueError:
        v = None
    if v == 10:
        v = 11
    if v not in DATA_LAYOUTS:
        raise ConfigError(f"source: xplane-data version must be 11 or 12 (X-Plane's major version), got {version!r}")
    return DATA_LAYOUTS[v]


def decode_data(packet: bytes) -> dict[int, tuple[float, ...]] | None:
    """``{group: 8 values}`` of a DATA packet; None if it is not one or repeats a group (never raises)."""
    n, rest = divmod(len(packet) - 5, DATA_GROUP_BYTES)
    if n < 1 or rest or packet[:4] != b"DATA":
        return None
    groups: dict[int, tuple[float, ...]] = {}
    for index, *values in _DATA_GROUP.iter_unpack(memoryview(packet)[5:]):
        if index < 0 or index in groups:
            return None
        groups[index] = tuple(values)
    return groups


def _wrap(a: float) -> float:
    return a - 2.0 * math.pi * round(a / (2.0 * math.pi))


class LayoutCheck:
    """Tells X-Plane 11's DATA group 16 from X-Plane 12's by the motion itself.

    A DATA packet does not say which X-Plane sent it: both versions send group 16
    (angular velocities) with the same index, only its slot order and unit differ
    (X-Plane 11: Q, P, R rad/s; 12: P, Q, R deg/s; ArduPilot asks X-Plane for
    ``sim/version/xplane_internal_version`` by RREF, QGroundControl asks the
    user).  So the version must be given, and this check compares it with the
    data: the body rates implied by the change of group 17's attitude between
    consecutive packets are matched against group 16 read both ways.  Once
    ``min_samples`` packets with rotation above ``min_rate`` rad/s (and below the
    plausible 20 rad/s) have been seen,
    a layout whose squared error is ``ratio`` times smaller than the other's is
    the one detected.  At rest nothing can be told, and nothing is claimed.
    """

    def __init__(self, min_samples: int = 20, min_rate: float = 0.05, ratio: float = 0.1) -> None:
        self.min_samples, self.min_rate, self.ratio = min_samples, min_rate, ratio
        self.errors = {11: 0.0, 12: 0.0}
        self.samples = 0
        self.detected: int | None = None
        self._prev: tuple[float, float, float, float] | None = None

    def update(self, t: float, attitude: tuple[float, float, float], slots: tuple[float, float, float]) -> int | None:
        """Feed one plausible packet (time s, raw attitude rad, group 16 slots 0-2); the detected version or None."""
        prev, self._prev = self._prev, (t, *attitude)
        if self.detected is not None or prev is None:
            return self.detected
        dt = t - prev[0]
        if not 0.004 <= dt <= 0.25:
            return None
        phi, theta = prev[1] + 0.5 * _wrap(attitude[0] - prev[1]), 0.5 * (attitude[1] + prev[2])
        rates = body_rates(
            phi,
            theta,
            _wrap(attitude[0] - prev[1]) / dt,
            (attitude[1] - prev[2]) / dt,
            _wrap(attitude[2] - prev[3]) / dt,
        )
        peak = max(map(abs, rates))
        if not self.min_rate <= peak <= pl.MAX_PLAUSIBLE_RATE:  # at rest, or attitude jumps no aircraft makes
            return None
        read = {11: (slots[1], slots[0], slots[2]), 12: (slots[0] * DEG, slots[1] * DEG, slots[2] * DEG)}
        for version, w in read.items():
            self.errors[version] += sum((a - b) ** 2 for a, b in zip(w, rates))
        self.samples += 1
        if self.samples >= self.min_samples:
            e11, e12 = self.errors[11], self.errors[12]
            if e11 < self.ratio * e12:
                self.detected = 11
            elif e12 < self.ratio * e11:
                self.detected = 12
        return self.detected


class DataDecoder:
    """DATA packets → :class:`TelemetrySample` (layout per X-Plane version).

    A packet without the layout's g-load, rate and attitude groups gives
    :data:`NO_SAMPLE`; a non-finite or unused (−999) value where the layout
    expects data makes it malformed; values beyond the plausibility bounds give
    :data:`IMPLAUSIBLE` (before the unwrapping state changes).

    The version cannot be read from a packet (see :class:`LayoutCheck`), so it is
    given.  With ``check_layout`` the decoder compares it with the motion; once
    the data shows the other version's group 16, every later packet is refused
    (None, counted in :attr:`layout_mismatches`) and :attr:`error` says so in one
    line: wrong rates 57 times too large are worse than no telemetry.
    """

    checks_plausibility = True

    def __init__(self, layout: DataLayout = XPLANE_11_DATA, check_layout: bool = True) -> None:
        self.layout = layout
        self.sequence = 0
        self._roll: float | None = None
        self._yaw: float | None = None
        self._required = layout.required_groups
        self._time = layout.time_channel
        slot_of = {(c.quantity, c.component): c for c in layout.channels}
        self._plan = [[slot_of[(q, k)] for k in range(3)] for q in ("specific_force", "angular_velocity", "attitude")]
        rate_group = self._plan[1][0].group
        self._rate_group = rate_group
        self.check = LayoutCheck() if check_layout else None
        #: Packets refused because the data showed the other X-Plane version's layout.
        self.layout_mismatches = 0
        #: One-line description of a detected layout mismatch, else None.
        self.error: str | None = None

    def __call__(self, packet: bytes, received_at: float):
        groups = decode_data(packet)
        if groups is None:
            return None
        if self.error is not None:
            self.layout_mismatches += 1
            return None
        for g in self._required:
            if g not in groups:
                return NO_SAMPLE
        vectors = []
        for row in self._plan:
            raw = [groups[c.group][c.slot] for c in row]
            for v in raw:
                if not math.isfinite(v) or v == UNUSED_SLOT:
                    return None
            vectors.append([v * c.factor for v, c in zip(raw, row)])
        f, w, att = vectors
        t = float(received_at)
        tc = self._time
        if tc is not None and tc.group in groups:
            t = groups[tc.group][tc.slot]
            if not math.isfinite(t) or t == UNUSED_SLOT:
                return None
        if not pl.raw_ok(f, w, att, None, t):
            return IMPLAUSIBLE
        if self.check is not None:
            detected = self.check.update(t, tuple(att), groups[self._rate_group][:3])
            if detected is not None and detected != self.layout.version:
                self.error = (
                    f"source: xplane-data version={self.layout.version} but the motion matches X-Plane {detected}'s "
                    f"DATA layout (group 16); use ?version={detected}"
                )
                self.layout_mismatches += 1
                return None
        self.sequence += 1
        self._roll = att[0] = unwrap_angle(att[0], self._roll)
        self._yaw = att[2] = unwrap_angle(att[2], self._yaw)
        return TelemetrySample(
            t=float(t),
            received_at=float(received_at),
            sequence=self.sequence,
            specific_force=np.array(f),
            angular_velocity=np.array(w),
            attitude=np.array(att),
        )

    def diagnostics(self) -> dict:
        """Counters for the source's stats: ``layout_mismatches`` and ``error``."""
        return {"layout_mismatches": self.layout_mismatches, "error": self.error}


def encode_data(groups: Mapping[int, tuple[float, ...]]) -> bytes:
    """A DATA packet of ``{group: 8 values}`` (what X-Plane sends; for tests and replays)."""
    body = b"".join(_DATA_GROUP.pack(int(g), *map(float, v)) for g, v in groups.items())
    return b"DATA\0" + body


def encode_rref(pairs: Iterable[tuple[int, float]]) -> bytes:
    """An RREF answer of ``[(index, value), ...]`` (what X-Plane sends; for tests and replays)."""
    return b"RREF," + b"".join(_RREF_PAIR.pack(int(i), float(v)) for i, v in pairs)
