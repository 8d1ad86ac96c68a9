"""The loop's snapshot for the dashboard, in shared memory: a seqlock the loop writes and never waits on.

One :class:`multiprocessing.shared_memory.SharedMemory` block holds three regions (:class:`Layout`):

1. **The snapshot** (float64 slots, written by the loop at the display rate, :data:`PUBLISH_INTERVAL_S`):
   the named scalar slots below (``SEQ`` … ``REASON_LEN``), then the ``n`` safe setpoints (actuator lengths m,
   or rotary angles rad).  Guarded by a *sequence counter* in ``SEQ``: the writer makes it odd, writes the
   slots, makes it even again; a reader copies the region and keeps the copy only if the counter was even and
   unchanged around the copy, else it retries.  The writer never waits, whatever the reader does: a reader
   that is slow or dead costs the loop nothing.  The exit reason (UTF-8, :data:`REASON_BYTES` at most) sits
   after the float slots, inside the same seqlock, and is written once, with the last snapshot.
2. **The server's words** (own cache line, written by the dashboard process only): ``command`` — the last
   command as one float64 ``seq · 8 + code`` (:data:`COMMANDS`), so the loop reads one number per tick and a
   single aligned 8-byte store makes it atomic; ``clients``, the number of connected pages; and ``estop``, the
   E-stop *latch*: the server sets it to 1 and never clears it, the loop reads it every tick (a second read),
   so an E-stop is never overwritten by a later command word (last one wins there) nor queued behind one.
3. The exit reason bytes (region 1's tail, see above).

A torn snapshot could only ever mislead the *display*: the loop reads nothing from the snapshot, and the
only things it reads from the server are the command word and the E-stop latch.  The ordering the seqlock
needs (the counter's store before the slots', the slots' before the counter's) is the x86-64 memory model's;
on a weakly ordered CPU a reader could in principle keep a torn copy, which would be redrawn 1/30 s later.

Slots (index in the float64 array): ``SEQ`` counter; ``T`` loop time since its first tick, s; ``MODE`` index
into :data:`motionbase.live.safety.MODE_NAMES`; ``FLAGS`` the safety flag bits of the tick; ``PAUSED`` the
dashboard's pause is on (the safety stage HOLDs); ``ENDED`` the loop has ended; ``PARKED``, ``ESTOPPED`` as in
:class:`~motionbase.live.loop.DriveStats`; ``ACK`` sequence number of the last command the loop acted on;
``TICKS``, ``LATE``, ``MISSED`` tick counters; ``PERIOD_MAX`` longest tick period so far, s; ``JITTER_P50``,
``JITTER_P99``, ``JITTER_MAX`` of ``|period − 1/rate|``, s (quantiles refreshed :data:`QUANTILE_INTERVAL_S`);
``SAMPLES_USED``, ``IMPLAUSIBLE`` the loop's sample counters; ``PACKET_AGE`` age of the last good sample, s
(inf before the first); ``RECEIVED`` … ``OUT_OF_ORDER`` the source's counters (:data:`SOURCE_SLOTS`, 0 when
a source has no such counter); ``REASON_LEN`` bytes of exit reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from multiprocessing.shared_memory import SharedMemory
from typing import Any

import numpy as np

from motionbase.live.safety import FLAG_NAMES, MODE_NAMES

__all__ = [
    "COMMANDS",
    "PUBLISH_INTERVAL_S",
    "Layout",
    "SnapshotReader",
    "SnapshotWriter",
    "decode_command",
    "encode_command",
    "snapshot_dict",
]

# The snapshot's scalar slots (see the module docstring).
SEQ, T, MODE, FLAGS, PAUSED, ENDED, PARKED, ESTOPPED, ACK = range(9)
TICKS, LATE, MISSED, PERIOD_MAX, JITTER_P50, JITTER_P99, JITTER_MAX = range(9, 16)
SAMPLES_USED, IMPLAUSIBLE, PACKET_AGE = range(16, 19)
RECEIVED, ACCEPTED, MALFORMED, FILTERED, UNCONFIRMED, STALE, OUT_OF_ORDER = range(19, 26)
REASON_LEN = 26
N_SCALARS = 27
#: The source counters copied into the snapshot (``source.stats`` key → slot).
SOURCE_SLOTS = {
    "received": RECEIVED,
    "accepted": ACCEPTED,
    "malformed": MALFORMED,
    "filtered": FILTERED,
    "unconfirmed": UNCONFIRMED,
    "stale": STALE,
    "out_of_order": OUT_OF_ORDER,
}
#: Bytes kept for the exit reason.
REASON_BYTES = 256
#: How often the loop publishes, s of loop time: the dashboard streams at 30 Hz.
PUBLISH_INTERVAL_S = 1.0 / 30.0
#: How often the jitter quantiles are recomputed, s (a quantile costs tens of µs: twice a second is free).
QUANTILE_INTERVAL_S = 0.5
#: Command codes (the low 3 bits of the command word; 0 = no command yet).
COMMANDS = {"pause": 1, "resume": 2, "park": 3, "estop": 4}
_COMMAND_NAMES = {code: name for name, code in COMMANDS.items()}
_CACHE_LINE_FLOATS = 8


@dataclass(frozen=True)
class Layout:
    """Where everything sits in the shared block for ``n`` setpoints (indices in float64 slots, sizes in bytes)."""

    n: int

    @property
    def setpoints(self) -> slice:
        """The ``n`` safe setpoints."""
        return slice(N_SCALARS, N_SCALARS + self.n)

    @property
    def snapshot_floats(self) -> int:
        """Float slots of the seqlocked snapshot (scalars and setpoints)."""
        return N_SCALARS + self.n

    @property
    def command(self) -> int:
        """The server's command word, on its own cache line (no false sharing with the snapshot)."""
        return -(-self.snapshot_floats // _CACHE_LINE_FLOATS) * _CACHE_LINE_FLOATS

    @property
    def clients(self) -> int:
        """Pages connected, written by the server."""
        return self.command + 1

    @property
    def estop(self) -> int:
        """The E-stop latch (0, or 1 once the page sent E-stop), written by the server, never cleared."""
        return self.command + 2

    @property
    def floats(self) -> int:
        return self.command + _CACHE_LINE_FLOATS

    @property
    def reason_offset(self) -> int:
        """Byte offset of the exit reason."""
        return 8 * self.floats

    @property
    def size(self) -> int:
        return self.reason_offset + REASON_BYTES


def encode_command(seq: int, name: str) -> float:
    """The command word for command number ``seq`` (1, 2, …) named ``name`` (a key of :data:`COMMANDS`).

    Examples
    --------
    >>> decode_command(encode_command(3, "estop"))
    (3, 'estop')
    """
    return float(int(seq) * 8 + COMMANDS[name])


def decode_command(word: float) -> tuple[int, str | None]:
    """``(seq, name)`` of a command word (``name`` None for 0 or an unknown code)."""
    k = int(word) if math.isfinite(word) and word >= 0 else 0
    return k // 8, _COMMAND_NAMES.get(k % 8)


def _buffer(shm: SharedMemory) -> memoryview:
    buf = shm.buf
    if buf is None:
        raise ValueError("snapshot: the shared block is closed")
    return buf


class SnapshotWriter:
    """The loop's side: :meth:`poll` each tick (two reads), :meth:`publish` at the display rate (a few µs).

    This is what :func:`motionbase.live.loop.drive` takes as ``monitor``.
    """

    interval_s = PUBLISH_INTERVAL_S

    def __init__(self, shm: SharedMemory, layout: Layout) -> None:
        self.layout = layout
        buf = _buffer(shm)
        self._words = buf.cast("d")
        self._setpoints = np.ndarray((layout.n,), dtype=np.float64, buffer=buf, offset=8 * N_SCALARS)
        self._reason = buf[layout.reason_offset : layout.reason_offset + REASON_BYTES]
        self._command, self._estop = layout.command, layout.estop
        # The word when the block was created (zero: the server cannot have written yet); any command sent after
        # this, even before the loop's first tick, is returned by the first poll (only the newest, though: the
        # E-stop latch is what makes an E-stop sent before a Pause still count).
        self._last_word = self._words[self._command]
        self._estop_seen = False
        self._ack = decode_command(self._last_word)[0]
        self._seq = int(self._words[SEQ]) & ~1
        self._quantiles_due = -math.inf
        self._p50 = self._p99 = math.nan
        self.failures = 0  # publishes that raised (and were dropped)

    def poll(self) -> str | None:
        """The command the page sent since the last call (``"pause"``, ``"resume"``, ``"park"``, ``"estop"``),
        or None; each command is returned once and acknowledged in the next snapshot.  The E-stop latch comes
        first: once set, ``"estop"`` is returned (once) whatever the command word says."""
        try:
            if self._words[self._estop] and not self._estop_seen:
                self._estop_seen = True
                return "estop"
            word = self._words[self._command]
        except ValueError:  # the block was released: no dashboard, no command
            return None
        if word == self._last_word:
            return None
        self._last_word = word
        self._ack, name = decode_command(word)
        return name

    def publish(
        self,
        t: float,
        now: float,
        stats: Any,
        status: Any,
        safe: np.ndarray,
        source: Any,
        last_rx: float,
        paused: bool,
        ended: bool = False,
    ) -> None:
        """Write one snapshot: ``t`` loop time (s), ``now`` its clock, ``stats`` the
        :class:`~motionbase.live.loop.DriveStats`, ``status`` the tick's safety status, ``safe`` the setpoints,
        ``source`` the telemetry source (its ``stats``), ``last_rx`` when the last good sample arrived (loop
        clock), ``paused`` the dashboard's pause, ``ended`` the loop's last snapshot (with the exit reason).

        Never raises: a display must not stop the loop (a failure is counted in :attr:`failures`)."""
        try:
            self._write(t, now, stats, status, safe, source, last_rx, paused, ended)
        except Exception:  # noqa: BLE001 - whatever it was, the loop goes on (the page shows stale figures)
            self.failures += 1

    def _write(self, t, now, stats, status, safe, source, last_rx, paused, ended) -> None:  # fmt: skip
        w = self._words
        if now >= self._quantiles_due or ended:
            self._quantiles_due = now + QUANTILE_INTERVAL_S
            if stats.jitter.count:
                self._p50, self._p99 = (float(v) for v in stats.jitter.quantiles([0.5, 0.99]))
        counters = source.stats  # a property building a dict on UDP sources: only at the display rate
        seq = self._seq + 1
        w[SEQ] = seq  # odd: writing
        w[T] = t
        w[MODE] = status.mode
        w[FLAGS] = status.flags
        w[PAUSED] = 1.0 if paused else 0.0
        w[PARKED] = 1.0 if stats.parked else 0.0
        w[ESTOPPED] = 1.0 if stats.estopped else 0.0
        w[ACK] = self._ack
        w[TICKS] = stats.ticks
        w[LATE] = stats.late_ticks
        w[MISSED] = stats.missed_ticks
        w[PERIOD_MAX] = stats.periods.maximum if stats.periods.count else math.nan
        w[JITTER_P50] = self._p50
        w[JITTER_P99] = self._p99
        w[JITTER_MAX] = stats.jitter.maximum if stats.jitter.count else math.nan
        w[SAMPLES_USED] = stats.samples_used
        w[IMPLAUSIBLE] = stats.implausible
        w[PACKET_AGE] = now - last_rx
        for name, slot in SOURCE_SLOTS.items():
            w[slot] = counters.get(name, 0)
        self._setpoints[:] = safe
        if ended:
            text = stats.exit_reason.encode("utf-8")[:REASON_BYTES]
            self._reason[: len(text)] = text
            w[REASON_LEN] = len(text)
            w[ENDED] = 1.0
        w[SEQ] = seq + 1  # even: done
        self._seq = seq + 1

    def release(self) -> None:
        """Drop the views on the shared block (the block cannot be closed while they exist)."""
        self._words.release()
        self._reason.release()
        self._setpoints = np.empty(0)


class SnapshotReader:
    """The dashboard's side: consistent copies of the snapshot, the command word and the client count."""

    def __init__(self, shm: SharedMemory, layout: Layout) -> None:
        self.layout = layout
        buf = _buffer(shm)
        self._words = buf.cast("d")
        self._floats = np.ndarray((layout.snapshot_floats,), dtype=np.float64, buffer=buf)
        self._reason = buf[layout.reason_offset : layout.reason_offset + REASON_BYTES]
        self.retries = 0  # copies thrown away because the writer was at work (for tests and the curious)

    def read(self, attempts: int = 10000) -> tuple[np.ndarray, str] | None:
        """A consistent copy of the snapshot's floats and the exit reason, or None if none was had in
        ``attempts`` tries (the writer is never waited for; a torn copy is never returned)."""
        w = self._words
        for _ in range(attempts):
            before = w[SEQ]
            if int(before) & 1:
                self.retries += 1
                continue
            data = self._floats.copy()
            length = int(data[REASON_LEN]) if data[REASON_LEN] > 0 else 0
            reason = bytes(self._reason[: min(length, REASON_BYTES)])
            if w[SEQ] == before and data[SEQ] == before:
                return data, reason.decode("utf-8", "replace")
            self.retries += 1
        return None

    @property
    def command_word(self) -> float:
        return self._words[self.layout.command]

    def send_command(self, name: str) -> int:
        """Write the next command (one 8-byte store); its sequence number (the loop acknowledges it)."""
        seq = decode_command(self.command_word)[0] + 1
        self._words[self.layout.command] = encode_command(seq, name)
        return seq

    def latch_estop(self) -> None:
        """Set the E-stop latch (one 8-byte store; never cleared): the loop e-stops at its next tick."""
        self._words[self.layout.estop] = 1.0

    def set_clients(self, count: int) -> None:
        self._words[self.layout.clients] = count

    @property
    def clients(self) -> int:
        return int(self._words[self.layout.clients])

    def release(self) -> None:
        self._words.release()
        self._reason.release()
        self._floats = np.empty(0)


def _finite(x: float, scale: float = 1.0) -> float | None:
    return float(x) * scale if math.isfinite(x) else None


def _no_snapshot(n: int) -> dict:
    """The state before the loop's first snapshot: every figure None (the page says "starting")."""
    return {
        "seq": 0, "t": None, "mode": None, "flags": [], "paused": False, "ended": False, "exit_reason": "",
        "parked": False, "estopped": False, "ack": 0, "values": [None] * n,
        "telemetry": {"samples_used": None, "implausible": None, "packet_age_ms": None,
                      **{name: None for name in SOURCE_SLOTS}},
        "loop": {name: None for name in ("ticks", "late", "missed", "period_max_ms", "jitter_p50_us",
                                         "jitter_p99_us", "jitter_max_us")},
    }  # fmt: skip


def snapshot_dict(data: np.ndarray, reason: str) -> dict:
    """The snapshot as plain JSON (``None`` for what is not known yet): ``t`` s, ``mode``, ``flags``, ``paused``,
    ``ended``, ``exit_reason``, ``parked``, ``estopped``, ``ack``, ``values`` (the setpoints), ``telemetry``
    (``samples_used``, ``implausible``, ``packet_age_ms`` and the source counters), ``loop`` (``ticks``,
    ``late``, ``missed``, ``period_max_ms``, ``jitter_p50_us``, ``jitter_p99_us``, ``jitter_max_us``).

    A block with ``SEQ`` 0 holds no snapshot yet: ``mode`` and the figures are None (not the zeros)."""
    flags = int(data[FLAGS])
    mode = int(data[MODE])
    if data[SEQ] == 0:  # no snapshot yet (the block is all zeros): nothing is known, not "zero"
        return _no_snapshot(len(data) - N_SCALARS)
    telemetry: dict[str, Any] = {
        "samples_used": int(data[SAMPLES_USED]),
        "implausible": int(data[IMPLAUSIBLE]),
        "packet_age_ms": _finite(data[PACKET_AGE], 1e3),
    }
    telemetry.update({name: int(data[slot]) for name, slot in SOURCE_SLOTS.items()})
    return {
        "seq": int(data[SEQ]),
        "t": float(data[T]),
        "mode": MODE_NAMES[mode] if 0 <= mode < len(MODE_NAMES) else "unknown",
        "flags": [name for bit, name in FLAG_NAMES.items() if flags & bit],
        "paused": bool(data[PAUSED]),
        "ended": bool(data[ENDED]),
        "exit_reason": reason if data[ENDED] else "",
        "parked": bool(data[PARKED]),
        "estopped": bool(data[ESTOPPED]),
        "ack": int(data[ACK]),
        "values": [float(v) for v in data[N_SCALARS:]],
        "telemetry": telemetry,
        "loop": {
            "ticks": int(data[TICKS]),
            "late": int(data[LATE]),
            "missed": int(data[MISSED]),
            "period_max_ms": _finite(data[PERIOD_MAX], 1e3),
            "jitter_p50_us": _finite(data[JITTER_P50], 1e6),
            "jitter_p99_us": _finite(data[JITTER_P99], 1e6),
            "jitter_max_us": _finite(data[JITTER_MAX], 1e6),
        },
    }
