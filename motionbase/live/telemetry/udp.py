"""A bounded, non-blocking UDP telemetry receiver for a fixed-rate loop.

:class:`UdpReceiver` owns one UDP socket (bound to 127.0.0.1 unless told
otherwise) and a decoder — any callable ``decoder(packet, received_at)``
returning a :class:`~motionbase.live.telemetry.sample.TelemetrySample`, ``None``
for a malformed packet, :data:`~motionbase.live.telemetry.sample.NO_SAMPLE` for
a valid packet that completes no sample, or
:data:`~motionbase.live.telemetry.sample.IMPLAUSIBLE` for values no aircraft can
have (:mod:`~motionbase.live.telemetry.plausibility`).  Decoders never raise on
garbage, and reject implausible values before they touch their own state; a
decoder without a ``checks_plausibility = True`` attribute has its samples
checked by the receiver.

Bounded receiving
-----------------
Each :meth:`UdpReceiver.poll` reads at most ``max_packets_per_poll`` datagrams
(default 64) and stops once ``max_poll_s`` (default 200 µs) has passed, then
returns the newest valid sample (or None).  A 1 kHz loop therefore spends at
most about 0.2 ms of its 1 ms tick receiving, whatever arrives: a datagram costs
about 1–3 µs to read and refuse as filtered or malformed, 3 µs to refuse as
implausible and 10–20 µs to decode into a sample (2-core machine), so the time
bound is the one that bites under a valid-format flood and the 64 packets
(about one tick of a 50 kpps flood) under a garbage one.  The time is checked
before each datagram, so a poll can overrun it by one datagram's cost.  What
the budget leaves in the socket stays for the next poll or is dropped by the
kernel when the buffer is full.  The receive buffer is shrunk to ``receive_buffer_bytes`` (default
32 KiB; Linux doubles it, ≈ 50 datagrams of 408 bytes) so that under a flood the
queue — and with it the age of the newest real sample — stays a few
milliseconds long instead of the default buffer's hundreds of datagrams; a
simulator sending 60–120 datagrams per second never fills it.

Each datagram is stamped with its own receive time (the clock read right after
it is taken from the socket), so two datagrams never share a stamp.

Who may talk
------------
With ``source`` (an IP, or IP and port) only that sender is decoded.  Without
it, by default (``lock_first_sender``), the first sender that sends
:data:`LOCK_CONFIRM_SAMPLES` plausible samples in a row (nothing malformed or
implausible in between) locks the receiver to its ``(ip, port)`` for the run
(:attr:`ReceiverStats.locked_to`); every other sender is ``filtered`` before
decoding.  The streak matters: about one in 400 random payloads behind a valid
net-FDM header decodes to a plausible sample, so a garbage flood that arrived
first would otherwise win the lock and shut the simulator out for the run;
three such accidents in a row from one sender are about 10⁻⁸ likely.  Samples
before the lock are counted ``unconfirmed`` and never delivered (nor offered to
the timeline).  The lock holds for the run: a simulator restarted with a new source
port is refused too (FlightGear sends from a new ephemeral port after a
restart), so give ``source`` as an IP (``--accept-from IP``, any port) to accept
it; the X-Plane RREF client, which filters on X-Plane's IP, releases the port
lock itself when it subscribes again after a silence.

Sample times
------------
Samples whose time comes from the simulator (X-Plane's running time, net-FDM's
``cur_time``) are checked against the current *timeline* (:class:`Timeline`):
a sample continues it if ``T < t ≤ T + max_time_step_s + (wall time since the
timeline's last sample)``, i.e. simulator time may not run ahead of the wall
clock by more than ``max_time_step_s`` (default 0.05 s) in one step.  Otherwise,
a sample that continues the pending *candidate* timeline (by the same rule)
extends it; a time a little behind (within ``restart_after_s``) is
``out_of_order``; anything else — a jump ahead, or back by more than
``restart_after_s`` — starts a new candidate.  A candidate replaces the current
timeline only once the current one has been silent for ``switch_after_s``
(default 0.25 s) **and** the candidate has continued itself for
``confirm_samples`` (default 3) samples.  So one spoofed
``t + 0.99 s`` datagram (or one a second) is held as a candidate and never
mutes a live sender (it could mute it for at most ``max_time_step_s`` plus one
frame if it jumped less), while a simulator that really restarts its clock is
followed within ``switch_after_s`` plus ``confirm_samples`` frames of its old
clock falling silent (counted in ``restarts``).  Samples stamped with the
receive time always continue the timeline.

Counters
--------
Every datagram read is counted exactly once in :class:`ReceiverStats`:

``filtered``
    From a sender other than ``source`` or the locked one (not decoded).
``unconfirmed``
    A plausible sample from a sender still building its streak towards the lock.
``malformed``
    The decoder returned None (wrong header, length, version, non-finite values).
``implausible``
    Values no aircraft can have (the decoder's state is unchanged).
``incomplete``
    Valid, but completes no sample (:data:`NO_SAMPLE`).
``time_jump``
    Off the current timeline: counted towards a candidate timeline, not delivered.
``out_of_order``
    Sample time not after the newest accepted one (a late or duplicated datagram).
``stale``
    On the timeline, but superseded by a newer sample in the same poll: a loop
    that fell behind uses only the newest.
``accepted``
    Returned by :meth:`poll`.

So ``received = filtered + unconfirmed + malformed + implausible + incomplete + time_jump +
out_of_order + stale + accepted``.  Besides: ``restarts`` (candidate timelines
that took over), ``budget_polls`` (polls that stopped at their budget) and
``locked_to``.
"""

from __future__ import annotations

import math
import socket
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

from motionbase.errors import ConfigError
from motionbase.live.telemetry.plausibility import plausible
from motionbase.live.telemetry.sample import IMPLAUSIBLE, NO_SAMPLE, TelemetrySample
from motionbase.live.urls import resolve_ipv4

__all__ = [
    "DEFAULT_MAX_PACKETS_PER_POLL",
    "DEFAULT_MAX_POLL_S",
    "DEFAULT_RECEIVE_BUFFER_BYTES",
    "OUTCOMES",
    "ReceiverStats",
    "Timeline",
    "UdpReceiver",
    "parse_accept_from",
]

#: Decoder protocol: ``(packet, received_at) -> TelemetrySample | None | NO_SAMPLE | IMPLAUSIBLE``.
Decoder = Callable[[bytes, float], object]

LOOPBACK = "127.0.0.1"
MAX_DATAGRAM = 65535
DEFAULT_MAX_PACKETS_PER_POLL = 64
DEFAULT_MAX_POLL_S = 200e-6
DEFAULT_RECEIVE_BUFFER_BYTES = 32768

#: Plausible samples in a row (from one sender, nothing bad in between) that take the sender lock.
LOCK_CONFIRM_SAMPLES = 3
#: Senders tracked while no one holds the lock (a bounded table: a many-port flood cannot grow it).
MAX_LOCK_CANDIDATES = 16

#: The outcome counters; every datagram read lands in exactly one.
OUTCOMES = (
    "filtered",
    "unconfirmed",
    "malformed",
    "implausible",
    "incomplete",
    "time_jump",
    "out_of_order",
    "stale",
    "accepted",
)


@dataclass
class ReceiverStats:
    """Datagram counters of a :class:`UdpReceiver` (see the module docstring)."""

    received: int = 0
    filtered: int = 0
    unconfirmed: int = 0
    malformed: int = 0
    implausible: int = 0
    incomplete: int = 0
    time_jump: int = 0
    out_of_order: int = 0
    stale: int = 0
    accepted: int = 0
    restarts: int = 0
    budget_polls: int = 0
    locked_to: str | None = None

    def outcomes_total(self) -> int:
        """Sum of the outcome counters (equals ``received``)."""
        return sum(getattr(self, k) for k in OUTCOMES)

    def to_dict(self) -> dict:
        return asdict(self)


# ----------------------------------------------------------------------------- sender filter


def parse_accept_from(text: str) -> str | tuple[str, int]:
    """``"IP"`` or ``"IP:PORT"`` (IPv4; a host name is resolved) → ``ip`` or ``(ip, port)``.

    For ``--accept-from`` / ``source_filter``.

    Raises
    ------
    ConfigError
        Not an IPv4 address or resolvable host, or a port that is not an integer 1-65535
        (``1.2.3.4:abc``, ``1.2.3.4:-5``, ``1.2.3.4:99999``, ``::1``).
    """
    raw = str(text).strip()
    if not raw:
        raise ConfigError("source_filter: empty; expected IP or IP:PORT (IPv4)")
    if raw.count(":") > 1 or raw.startswith("["):
        raise ConfigError(f"source_filter: {raw!r} looks like IPv6; telemetry is IPv4 only (IP or IP:PORT)")
    host, sep, port_text = raw.partition(":")
    port = None
    if sep:
        if not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
            raise ConfigError(f"source_filter: port in {raw!r} must be an integer 1-65535")
        port = int(port_text)
    if not host:
        raise ConfigError(f"source_filter: {raw!r} has no address; expected IP or IP:PORT (IPv4)")
    ip = resolve_ipv4(host, "source_filter")
    return ip if port is None else (ip, port)


# ----------------------------------------------------------------------------- timeline


class Timeline:
    """Which sample times continue the stream (the rule of the module docstring).

    :meth:`offer` returns ``"accept"``, ``"switch"`` (accepted: a candidate
    timeline took over), ``"out_of_order"`` or ``"time_jump"``.
    """

    def __init__(
        self,
        max_time_step_s: float = 0.05,
        restart_after_s: float = 1.0,
        switch_after_s: float = 0.25,
        confirm_samples: int = 3,
    ) -> None:
        for name, value in (
            ("max_time_step_s", max_time_step_s),
            ("restart_after_s", restart_after_s),
            ("switch_after_s", switch_after_s),
        ):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive number of seconds, got {value!r}")
        if not (isinstance(confirm_samples, int) and confirm_samples >= 1):
            raise ConfigError(f"confirm_samples must be a positive integer, got {confirm_samples!r}")
        self.max_time_step_s = float(max_time_step_s)
        self.restart_after_s = float(restart_after_s)
        self.switch_after_s = float(switch_after_s)
        self.confirm_samples = confirm_samples
        self.t: float | None = None  # newest time on the current timeline
        self.at = -math.inf  # its receive time
        self._cand_t: float | None = None
        self._cand_at = -math.inf
        self._cand_n = 0

    def _continues(self, last_t: float, last_at: float, t: float, at: float) -> bool:
        return last_t < t <= last_t + self.max_time_step_s + max(0.0, at - last_at)

    def offer(self, t: float, at: float) -> str:
        """Classify a sample of time ``t`` received at ``at`` (both s) and update the timeline."""
        if self.t is None or self._continues(self.t, self.at, t, at):
            self.t, self.at = t, at
            return "accept"
        if self._cand_t is not None and self._continues(self._cand_t, self._cand_at, t, at):
            self._cand_n += 1
        elif self.t - self.restart_after_s <= t <= self.t:
            return "out_of_order"
        else:
            self._cand_n = 1
        self._cand_t, self._cand_at = t, at
        if self._cand_n >= self.confirm_samples and at - self.at >= self.switch_after_s:
            self.t, self.at = t, at
            self._cand_t, self._cand_n = None, 0
            return "switch"
        return "time_jump"


# ----------------------------------------------------------------------------- receiver


class UdpReceiver:
    """Receive telemetry datagrams without blocking, within a budget per poll.

    Parameters
    ----------
    decoder : callable
        ``decoder(packet, received_at)``, see the module docstring.
    port : int
        Local UDP port; 0 picks a free one (read :attr:`address`).
    host : str
        Local address to bind; loopback by default, so nothing off the machine
        reaches the rig unless asked for.
    source : str or (str, int), optional
        Accept datagrams only from this IP address (any port) or address and port
        (see :func:`parse_accept_from`).
    lock_first_sender : bool, optional
        Lock to the ``(ip, port)`` of the first sender whose datagram decodes to a
        plausible sample.  Default: True unless ``source`` is given; with ``source``
        an IP and True, the port is locked once known.
    max_packets_per_poll : int
        Datagrams read per :meth:`poll` at most (64).
    max_poll_s : float
        Time a :meth:`poll` may spend reading, s (200 µs); checked before each datagram.
    receive_buffer_bytes : int or None
        ``SO_RCVBUF`` to ask for (32 KiB; None keeps the system default).
    max_time_step_s, restart_after_s, switch_after_s, confirm_samples
        The timeline rule (:class:`Timeline`).
    clock : callable
        Monotonic clock for ``received_at``, s (``time.monotonic``).

    Raises
    ------
    ConfigError
        The port is in use, the address cannot be bound or resolved, or a budget is not positive.
    """

    def __init__(
        self,
        decoder: Decoder,
        port: int = 0,
        host: str = LOOPBACK,
        source: str | tuple[str, int] | None = None,
        lock_first_sender: bool | None = None,
        max_packets_per_poll: int = DEFAULT_MAX_PACKETS_PER_POLL,
        max_poll_s: float = DEFAULT_MAX_POLL_S,
        receive_buffer_bytes: int | None = DEFAULT_RECEIVE_BUFFER_BYTES,
        max_time_step_s: float = 0.05,
        restart_after_s: float = 1.0,
        switch_after_s: float = 0.25,
        confirm_samples: int = 3,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not (isinstance(max_packets_per_poll, int) and max_packets_per_poll >= 1):
            raise ConfigError(f"max_packets_per_poll must be a positive integer, got {max_packets_per_poll!r}")
        if not (isinstance(max_poll_s, int | float) and math.isfinite(max_poll_s) and max_poll_s > 0):
            raise ConfigError(f"max_poll_s must be a positive number of seconds, got {max_poll_s!r}")
        self.decoder = decoder
        self.timeline = Timeline(max_time_step_s, restart_after_s, switch_after_s, confirm_samples)
        self.restart_after_s = self.timeline.restart_after_s
        self.max_packets_per_poll = max_packets_per_poll
        self.max_poll_s = float(max_poll_s)
        self.clock = clock
        self.stats = ReceiverStats()
        self._trust_decoder = bool(getattr(decoder, "checks_plausibility", False))
        self._source_ip, self._source_port = self._parse_source(source)
        self._lock = (source is None) if lock_first_sender is None else bool(lock_first_sender)
        if self._source_port is not None:
            self._lock = False
        self._locked: tuple[str, int] | None = None
        #: Plausible samples in a row per sender, while nobody holds the lock.
        self._streaks: dict[tuple[str, int], int] = {}
        if self._source_port is not None:
            self._locked = (self._source_ip, self._source_port)
            self.stats.locked_to = f"{self._source_ip}:{self._source_port}"
        #: Receive time of the last datagram that decoded (sample or incomplete), s.
        self.last_packet_at: float | None = None
        #: Receive time of the last accepted sample, s.
        self.last_sample_at: float | None = None
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.setblocking(False)
            if receive_buffer_bytes is not None:
                self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, int(receive_buffer_bytes))
            self._sock.bind((resolve_ipv4(host, "source"), int(port)))
        except ConfigError:
            self._sock.close()
            raise
        except OSError as err:
            self._sock.close()
            raise ConfigError(f"source: cannot listen for telemetry on {host}:{port}: {err.strerror or err}") from None

    @staticmethod
    def _parse_source(source) -> tuple[str | None, int | None]:
        if source is None:
            return None, None
        if isinstance(source, str):
            parsed = parse_accept_from(source)
            return (parsed, None) if isinstance(parsed, str) else parsed
        try:
            host, port = source
            port = int(port)
        except (TypeError, ValueError):
            raise ConfigError(f"source_filter: must be 'IP', 'IP:PORT' or (IP, port), got {source!r}") from None
        if not 1 <= port <= 65535:
            raise ConfigError(f"source_filter: port must be 1-65535, got {port}")
        return resolve_ipv4(str(host), "source_filter"), port

    @property
    def address(self) -> tuple[str, int]:
        """The bound ``(host, port)``."""
        return self._sock.getsockname()

    @property
    def receive_buffer_bytes(self) -> int:
        """The socket's receive buffer as the kernel reports it, bytes."""
        return self._sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)

    @property
    def locked_to(self) -> str | None:
        """``"ip:port"`` of the sender this receiver is locked to, or None."""
        return self.stats.locked_to

    def unlock(self) -> None:
        """Release a sender lock taken by ``lock_first_sender`` (a ``source`` given with its port stays).

        For a client that knows its sender restarted (X-Plane answering a new
        subscription from a new port); the ``source`` IP filter still applies.
        """
        if self._lock:
            self._locked = None
            self.stats.locked_to = None

    def poll(self, now: float | None = None) -> TelemetrySample | None:
        """Read at most the budget; the newest valid sample, or None if there is none.

        ``now`` (s, the receiver's clock; default ``clock()``) is the time of the
        poll: datagrams are stamped ``now`` plus the clock time elapsed since the
        poll began.
        """
        clock, stats, timeline, decoder = self.clock, self.stats, self.timeline, self.decoder
        recvfrom = self._sock.recvfrom
        start = clock()
        offset = 0.0 if now is None else float(now) - start
        deadline = start + self.max_poll_s
        locked, source_ip = self._locked, self._source_ip
        newest, newest_at = None, None
        for n in range(self.max_packets_per_poll):
            if n and clock() >= deadline:
                stats.budget_polls += 1
                break
            try:
                packet, addr = recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionResetError:  # Windows reports an ICMP port-unreachable here
                continue
            at = clock() + offset
            stats.received += 1
            if locked is not None:
                if addr != locked:
                    stats.filtered += 1
                    continue
            elif source_ip is not None and addr[0] != source_ip:
                stats.filtered += 1
                continue
            sample = decoder(packet, at)
            if sample is None or sample is IMPLAUSIBLE:
                if sample is None:
                    stats.malformed += 1
                else:
                    stats.implausible += 1
                if locked is None:
                    self._streaks.pop(addr, None)  # a bad datagram breaks the sender's streak
                continue
            self.last_packet_at = at
            if sample is NO_SAMPLE:
                stats.incomplete += 1
                continue
            if not self._trust_decoder and not plausible(sample):
                stats.implausible += 1
                if locked is None:
                    self._streaks.pop(addr, None)
                continue
            if locked is None and self._lock:
                if not self._confirm(addr):
                    stats.unconfirmed += 1
                    continue
                locked = self._locked
            verdict = timeline.offer(sample.t, at)
            if verdict == "out_of_order":
                stats.out_of_order += 1
                continue
            if verdict == "time_jump":
                stats.time_jump += 1
                continue
            if verdict == "switch":
                stats.restarts += 1
            if newest is not None:
                stats.stale += 1
            newest, newest_at = sample, at
        else:
            stats.budget_polls += 1  # read the whole packet budget
        if newest is not None:
            stats.accepted += 1
            self.last_sample_at = newest_at
        return newest

    def _confirm(self, addr: tuple[str, int]) -> bool:
        """One more plausible sample from ``addr``; True once its streak takes the lock."""
        streaks = self._streaks
        if addr not in streaks and len(streaks) >= MAX_LOCK_CANDIDATES:
            streaks.clear()  # many senders at once: start over rather than grow
        streaks[addr] = streak = streaks.get(addr, 0) + 1
        if streak < LOCK_CONFIRM_SAMPLES:
            return False
        self._locked = (addr[0], addr[1])
        self.stats.locked_to = f"{addr[0]}:{addr[1]}"
        streaks.clear()
        return True

    def sample_age(self, now: float | None = None) -> float:
        """Time since the last accepted sample arrived, s (inf before the first)."""
        if self.last_sample_at is None:
            return math.inf
        return (self.clock() if now is None else float(now)) - self.last_sample_at

    def send(self, data: bytes, address: tuple[str, int]) -> None:
        """Send a datagram from this socket (an X-Plane RREF request is answered to its sender)."""
        try:
            self._sock.sendto(data, address)
        except (BlockingIOError, InterruptedError, ConnectionResetError):
            pass  # UDP: a request lost now is resent after the next silence

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> UdpReceiver:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
