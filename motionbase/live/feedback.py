"""Position feedback from the rig: one wire format, and the monitor that watches it.

A board (or the rig emulator, :mod:`motionbase.live.emulator`) that can measure its
actuators sends their positions back; ``drive --feedback ...`` reads them with a
:class:`FeedbackMonitor`, which compares them with the safe setpoints it sent and
names a fault when the rig does not do what it is told.

Wire format (version 1)
-----------------------
The same frame is one UDP datagram, or a run of bytes on a serial line (where the
sync bytes and the CRC find the frames again after noise or a split read)::

    offset  size  field
    0       2     sync: 0xA5 0x5A
    2       1     version: 1
    3       1     n: number of values, 1-32
    4       4     sequence number, uint32 little-endian, +1 per frame (wraps at 2^32)
    8       4 n   values, IEEE-754 float32 little-endian, SI: actuator lengths (m) of a
                  Stewart rig, axis angles (rad) of a rotary rig, in actuator order
    8 + 4n  2     CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final
                  xor) of bytes 2 .. 8+4n-1 (version to last value), little-endian

A 6-actuator frame is 34 bytes: at 1 kHz that is 34 kB/s, within a 500 kbaud line.
An Arduino writes it with ``Serial.write`` of a packed struct (AVR and ARM ``float``
is float32 little-endian); avr-libc's ``_crc_xmodem_update`` (poly 0x1021, MSB first)
started at 0xFFFF computes the CRC (not ``_crc_ccitt_update``: that is the reflected one).
Decoding never raises: bytes that do not make a frame are counted (``garbage_bytes``,
``crc_errors``) and skipped.

The monitor's rules
-------------------
``FeedbackMonitor.check(now, safe, h)`` returns None or one fault; the loop **parks on
"feedback lost"** (the rig may be fine, only its voice is gone: come down gently) and
**e-stops on every other fault** (the rig is not where it was told to be: stop it now).

``"feedback lost"``
    no valid frame for ``timeout_s`` since the last one, or none at all within
    ``startup_s`` of the first poll (None: wait for the first frame indefinitely).
``"actuator N stuck"`` (N 1-based)
    over the last ``stuck_s`` the commanded value of actuator N travelled more than
    ``stuck_command`` (max − min over the window) while its measured value travelled less
    than ``stuck_motion`` (both histories keep one row per 5 ms; the window must be covered).
    Checked before the tracking error.
``"tracking error"``
    a measurement lies farther than ``max_error`` from every command of the window
    ``[t_m − lag_s, now]``, ``t_m`` the measurement's arrival time: the error of actuator
    j is its distance to the interval ``[min, max]`` of the commands of that window, so
    a rig that follows the setpoints with any delay up to ``lag_s`` (velocity and
    acceleration limits, the servo's lag, the feedback's latency) raises nothing,
    whatever its speed; it must hold on ``confirm_frames`` new frames in a row.

Thresholds are SI (m or rad), a scalar or one per actuator; the defaults are fractions
of each actuator's range (:data:`DEFAULT_FRACTIONS`), and :meth:`FeedbackMonitor.for_rig`
picks the delays for the rig's kind (a Stewart rig follows its safe setpoints within a
few ms; paper 001's rotary rig lags its angle setpoints by its PID loop's rise time,
0.4-0.8 s, Table 1).

Sources
-------
``udp://HOST:PORT``
    listen (bind) on that address, 127.0.0.1 by default; the first sender of a valid
    frame is locked for the run (others are counted ``filtered``).
``serial://DEVICE?baud=B``
    open a serial port (a pyserial URL) and read frames from it; on Linux this may be
    the very port the serial sink writes to (``/dev/ttyUSB0``, a pty such as
    ``/dev/pts/5``): the sink only writes, the monitor only reads.
``serial``
    read from the pyserial port passed as ``port=``: an open port, or a serial sink
    (:class:`~motionbase.live.sinks.SerialSink`, its ``port`` read once the sink is open),
    so that feedback shares the sink's line.

The histories are fixed ring buffers (bounded memory at any run length), and the rules are one
compiled pass over them per :meth:`FeedbackMonitor.check`.

Receiving is bounded: one :meth:`FeedbackMonitor.poll` reads at most
``max_reads_per_poll`` datagrams (or serial reads of up to 4096 bytes) and keeps the
newest valid frame (by sequence number).  The first poll first drops what queued up
since the monitor was opened (``discarded_at_start``): positions from before the loop
started are not measurements of now.
"""

from __future__ import annotations

import binascii
import math
import socket
import struct
from typing import Any, NamedTuple
from urllib.parse import parse_qs, urlparse

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from motionbase.errors import ConfigError
from motionbase.live.frames import ActuatorRange
from motionbase.live.urls import listen_udp, query_float

__all__ = [
    "DEFAULT_FRACTIONS",
    "ESTOP_FAULTS",
    "FEEDBACK_LOST",
    "MAX_VALUES",
    "SYNC",
    "TRACKING_ERROR",
    "VERSION",
    "FeedbackFrame",
    "FeedbackMonitor",
    "FeedbackStream",
    "crc16",
    "decode",
    "encode",
    "fault_action",
    "frame_size",
]

SYNC = b"\xa5\x5a"
VERSION = 1
MAX_VALUES = 32
_HEADER = struct.Struct("<2sBBI")
_HEADER_SIZE = _HEADER.size  # 8
_CRC_SIZE = 2

#: The faults :meth:`FeedbackMonitor.check` returns ("actuator N stuck" for each N).
FEEDBACK_LOST = "feedback lost"
TRACKING_ERROR = "tracking error"
#: Fault kinds the loop answers with an e-stop (the others, "feedback lost", with a park).
ESTOP_FAULTS = ("tracking error", "stuck")

#: Default thresholds as fractions of each actuator's range: ``max_error``, ``stuck_command``, ``stuck_motion``.
DEFAULT_FRACTIONS = {"max_error": 0.05, "stuck_command": 0.03, "stuck_motion": 0.005}

#: Most datagrams dropped at the first poll (a socket buffer's worth is a few hundred).
_MAX_BACKLOG = 100_000
#: The fastest loop and feedback rates the history buffers cover their windows at, Hz.
_HISTORY_RATE_HZ = 2000.0


def fault_action(fault: str | None) -> str | None:
    """What the loop does on a fault: ``"park"`` for "feedback lost", ``"estop"`` for any other, None for None."""
    if fault is None:
        return None
    return "park" if fault == FEEDBACK_LOST else "estop"


def frame_size(n: int) -> int:
    """Bytes of a frame with ``n`` values."""
    return _HEADER_SIZE + 4 * n + _CRC_SIZE


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (``crc16(b"123456789") == 0x29B1``)."""
    return binascii.crc_hqx(data, 0xFFFF)


class FeedbackFrame(NamedTuple):
    """A decoded frame: its sequence number and values (float64 copies of the float32 on the wire)."""

    sequence: int
    values: np.ndarray


def encode(sequence: int, values: ArrayLike) -> bytes:
    """The frame for ``values`` (SI) with ``sequence`` (taken modulo 2^32).

    Raises
    ------
    ConfigError
        Not 1 to 32 values.
    """
    v = np.asarray(values, dtype="<f4").reshape(-1)
    if not 1 <= v.size <= MAX_VALUES:
        raise ConfigError(f"feedback frame: 1 to {MAX_VALUES} values, got {v.size}")
    body = _HEADER.pack(SYNC, VERSION, v.size, int(sequence) & 0xFFFFFFFF)[2:] + v.tobytes()
    return SYNC + body + struct.pack("<H", crc16(body))


def _frame_at(buf: bytes | bytearray | memoryview, i: int) -> tuple[int, FeedbackFrame | None]:
    """Try a frame at ``buf[i:]`` (sync already matched): (bytes it takes, frame) — 0 if incomplete,
    -1 if no frame starts here (bad version, size or CRC)."""
    if len(buf) - i < _HEADER_SIZE:
        return 0, None
    version, n = buf[i + 2], buf[i + 3]
    if version != VERSION or not 1 <= n <= MAX_VALUES:
        return -1, None
    size = frame_size(n)
    if len(buf) - i < size:
        return 0, None
    end = i + size - _CRC_SIZE
    body = bytes(buf[i + 2 : end])
    if crc16(body) != buf[end] | (buf[end + 1] << 8):
        return -2, None
    (sequence,) = struct.unpack_from("<I", body, 2)
    values = np.frombuffer(body, dtype="<f4", count=n, offset=6).astype(float)
    return size, FeedbackFrame(sequence, values)


def decode(data: bytes | bytearray | memoryview) -> FeedbackFrame | None:
    """The frame that ``data`` is exactly (a UDP datagram), or None; never raises."""
    try:
        buf = bytes(data)
    except (TypeError, ValueError):
        return None
    if buf[:2] != SYNC:
        return None
    taken, frame = _frame_at(buf, 0)
    return frame if taken == len(buf) else None


class FeedbackStream:
    """Frames out of a byte stream (a serial line): split reads joined, noise skipped; never raises.

    Attributes
    ----------
    frames : valid frames found.
    garbage_bytes : bytes skipped while looking for a frame (a false sync's first byte included).
    crc_errors : candidate frames whose CRC did not match.
    """

    _MAX_PENDING = frame_size(MAX_VALUES)

    def __init__(self) -> None:
        self._buf = bytearray()
        self.frames = self.garbage_bytes = self.crc_errors = self.bytes_in = 0

    def feed(self, data: bytes | bytearray | memoryview) -> list[FeedbackFrame]:
        """The frames completed by ``data``, in order."""
        try:
            self._buf += data
        except (TypeError, ValueError):
            return []
        self.bytes_in += len(data)
        buf, out, i = self._buf, [], 0
        while True:
            j = buf.find(SYNC, i)
            if j < 0:
                # Keep a trailing first sync byte: it may be completed by the next read.
                keep = 1 if buf[-1:] == SYNC[:1] else 0
                self.garbage_bytes += len(buf) - i - keep
                i = len(buf) - keep
                break
            self.garbage_bytes += j - i
            taken, frame = _frame_at(buf, j)
            if taken == 0:
                i = j
                break
            if taken < 0:
                self.crc_errors += taken == -2
                self.garbage_bytes += 1
                i = j + 1
                continue
            out.append(frame)
            self.frames += 1
            i = j + taken
        del buf[:i]
        if len(buf) > self._MAX_PENDING:  # cannot happen (a pending frame is shorter); bound it anyway
            self.garbage_bytes += len(buf) - self._MAX_PENDING
            del buf[: len(buf) - self._MAX_PENDING]
        return out


# ----------------------------------------------------------------------------- history windows


@njit(cache=True)
def _window_range(times, values, head, count, t_from, lo, hi):
    """Min and max per column of the ring buffer's rows with ``time >= t_from`` (newest first).

    ``head`` is the index of the next write, ``count`` the rows held.  Returns the number of
    rows in the window and the time of the oldest row held (whether the window is covered).
    """
    cap = times.shape[0]
    n = values.shape[1]
    for j in range(n):
        lo[j] = np.inf
        hi[j] = -np.inf
    rows = 0
    k = head
    for _ in range(count):
        k = k - 1 if k > 0 else cap - 1
        if times[k] < t_from:
            break
        for j in range(n):
            v = values[k, j]
            if v < lo[j]:
                lo[j] = v
            if v > hi[j]:
                hi[j] = v
        rows += 1
    oldest = times[(head - count) % cap] if count > 0 else np.inf
    return rows, oldest


@njit(cache=True)
def _assess_kernel(
    cmd_t, cmd_v, cmd_head, cmd_count,
    slow_t, slow_v, slow_head, slow_count,
    meas_t, meas_v, meas_head, meas_count,
    now, measured_at, measured, lag_s, stuck_s, max_error, stuck_command, stuck_motion,
    worst, lo, hi, lo2, hi2,
):  # fmt: skip
    """The stuck and tracking rules (module docstring) in one pass over the three histories.

    Returns ``(stuck, over)``: the first stuck actuator (-1: none) and whether a measurement is
    farther than ``max_error`` from its window of commands (-1: no command in the window).
    ``worst`` (the largest tracking error seen) is updated in place.
    """
    n = measured.shape[0]
    stuck = -1
    t_from = now - stuck_s
    rows_m, oldest_m = _window_range(meas_t, meas_v, meas_head, meas_count, t_from, lo, hi)
    rows_c, oldest_c = _window_range(slow_t, slow_v, slow_head, slow_count, t_from, lo2, hi2)
    if rows_m >= 2 and rows_c >= 2 and oldest_m <= t_from and oldest_c <= t_from:
        for j in range(n):
            if hi2[j] - lo2[j] > stuck_command[j] and hi[j] - lo[j] < stuck_motion[j]:
                stuck = j
                break
    rows, _ = _window_range(cmd_t, cmd_v, cmd_head, cmd_count, measured_at - lag_s, lo, hi)
    if rows == 0:
        return stuck, -1
    over = 0
    for j in range(n):
        e = max(0.0, lo[j] - measured[j], measured[j] - hi[j])
        if e > worst[j]:
            worst[j] = e
        if e > max_error[j]:
            over = 1
    return stuck, over


#: The stuck rule's histories keep one row per this many seconds (at most): a command limited to 0.6 m/s
#: moves 3 mm between two rows, so the travel over ``stuck_s`` is read within that.
_STUCK_ROW_S = 0.005


class _History:
    """A fixed-size ring buffer of (time, values) rows (bounded memory whatever the run length).

    ``every``: keep a row only if at least this long after the previous one (0: every row).
    """

    def __init__(self, window_s: float, n: int, every: float = 0.0) -> None:
        rate = _HISTORY_RATE_HZ if every <= 0 else 1.0 / every
        cap = int(math.ceil(window_s * rate)) + 16
        self.times = np.full(cap, -np.inf)
        self.values = np.zeros((cap, n))
        self.head = self.count = 0
        self.every = every
        self.last = -np.inf

    def push(self, t: float, values: np.ndarray) -> None:
        if t - self.last < self.every:
            return
        self.last = t
        self.times[self.head] = t
        self.values[self.head] = values
        self.head = (self.head + 1) % self.times.shape[0]
        self.count = min(self.count + 1, self.times.shape[0])


# ----------------------------------------------------------------------------- the monitor


def _per_actuator(name: str, value, default: np.ndarray) -> np.ndarray:
    if value is None:
        return default
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(default.shape, float(arr[0]))
    if arr.shape != default.shape or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ConfigError(f"{name}: must be a positive number or one per actuator ({default.size}), got {value!r}")
    return arr


def _positive(name: str, value, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{name}: must be a positive number of seconds, got {value!r}")
    return float(value)


class FeedbackMonitor:
    """Reads the rig's position feedback and names a fault (see the module docstring for the rules).

    Parameters
    ----------
    spec : ``udp://HOST:PORT``, ``serial://DEVICE?baud=B`` or ``serial`` (with ``port``).
    setpoint_range : the range of the values the feedback reports and the loop commands — the safe
        setpoints (:meth:`ActuatorRange.from_rig`: lengths of a Stewart rig, angles of a rotary rig),
        not PWM signals.  Sets ``n`` and the default thresholds.
    timeout_s : longest gap between valid frames, s (0.25: 50 frames at 200 Hz; an ordinary desktop's
        scheduling hiccups stay below it, a dead board or cable does not).
    max_error, stuck_command, stuck_motion : thresholds, SI (m or rad), scalar or per actuator;
        default :data:`DEFAULT_FRACTIONS` of each actuator's range.
    lag_s : how far the rig may lag its setpoints, s.
    stuck_s : the window of the stuck rule, s.
    startup_s : the first frame must arrive this long after the first poll, s (None: no limit).
    confirm_frames : new frames in a row a tracking error must hold on.
    port : with ``spec="serial"``: an open pyserial port, or a serial sink whose port to read.
    max_reads_per_poll : receive budget of one :meth:`poll`.
    """

    def __init__(
        self,
        spec: str,
        setpoint_range: ActuatorRange,
        *,
        timeout_s: float = 0.25,
        max_error: ArrayLike | None = None,
        lag_s: float = 0.1,
        stuck_s: float = 0.5,
        stuck_command: ArrayLike | None = None,
        stuck_motion: ArrayLike | None = None,
        startup_s: float | None = 2.0,
        confirm_frames: int = 2,
        port: Any = None,
        max_reads_per_poll: int = 64,
    ) -> None:
        if not (hasattr(setpoint_range, "minimum") and hasattr(setpoint_range, "maximum")):
            raise ConfigError(f"feedback: setpoint_range must be an ActuatorRange, got {setpoint_range!r}")
        self.range = setpoint_range = ActuatorRange(setpoint_range.minimum, setpoint_range.maximum)
        self.n = n = setpoint_range.n_actuators
        width = setpoint_range.maximum - setpoint_range.minimum
        self.timeout_s = _positive("feedback_timeout", timeout_s)
        self.lag_s = _positive("feedback_lag", lag_s)
        self.stuck_s = _positive("stuck_time", stuck_s)
        self.startup_s = _positive("feedback_startup", startup_s, allow_none=True)
        self.max_error = _per_actuator("max_error", max_error, DEFAULT_FRACTIONS["max_error"] * width)
        self.stuck_command = _per_actuator("stuck_command", stuck_command, DEFAULT_FRACTIONS["stuck_command"] * width)
        self.stuck_motion = _per_actuator("stuck_motion", stuck_motion, DEFAULT_FRACTIONS["stuck_motion"] * width)
        if not isinstance(confirm_frames, int) or confirm_frames < 1:
            raise ConfigError(f"confirm_frames: must be a positive integer, got {confirm_frames!r}")
        if not isinstance(max_reads_per_poll, int) or max_reads_per_poll < 1:
            raise ConfigError(f"max_reads_per_poll: must be a positive integer, got {max_reads_per_poll!r}")
        self.confirm_frames, self.max_reads = confirm_frames, max_reads_per_poll
        self.spec = spec
        self._sock: socket.socket | None = None
        self._port = None
        self._own_port = False
        self._stream = FeedbackStream()
        self._open(spec, port)
        self._commands = _History(self.lag_s + 0.05, n)  # every command: the tracking window
        self._slow_commands = _History(self.stuck_s + 0.05, n, _STUCK_ROW_S)  # the stuck rule's
        self._measured = _History(self.stuck_s + 0.05, n, _STUCK_ROW_S)
        self._scratch = tuple(np.empty(n) for _ in range(4))
        self.measured: np.ndarray | None = None
        self.measured_at: float | None = None
        self.sequence: int | None = None
        self._stale_run: list[int] = []
        self._first_poll: float | None = None
        self._new_frames = 0  # new frames since the last check
        self._error_run = 0
        self._active: str | None = None
        self.counters = dict.fromkeys(
            (
                "datagrams",
                "frames",
                "malformed",
                "wrong_size",
                "nonfinite",
                "stale",
                "filtered",
                "sequence_gaps",
                "restarts",
                "discarded_at_start",
            ),
            0,
        )
        self.locked_to: tuple[str, int] | None = None
        self.faults: dict[str, int] = {}
        self.first_fault: str | None = None
        self.first_fault_at: float | None = None
        self.max_tracking_error = np.zeros(n)

    @classmethod
    def for_rig(cls, spec: str, rig: Any, **kwargs: Any) -> FeedbackMonitor:
        """A monitor with the delays of the rig's kind: Stewart ``lag_s`` 0.1 s, ``stuck_s`` 0.5 s;
        rotary (a PID loop behind the angle setpoints) ``lag_s`` 1.5 s, ``stuck_s`` 2 s,
        ``max_error`` 10 % of the travel.  Keyword arguments override."""
        if getattr(rig, "kind", None) == "rotary":
            width = np.array([a.max_angle - a.min_angle for a in rig.axes])
            defaults = {"lag_s": 1.5, "stuck_s": 2.0, "max_error": 0.10 * width}
        else:
            defaults = {"lag_s": 0.1, "stuck_s": 0.5}
        defaults.update(kwargs)
        return cls(spec, ActuatorRange.from_rig(rig), **defaults)

    # ------------------------------------------------------------------ transport

    def _open(self, spec: str, port: Any) -> None:
        if not isinstance(spec, str) or not spec:
            raise ConfigError(f"feedback: expected udp://HOST:PORT, serial://DEVICE or serial, got {spec!r}")
        if spec == "serial":
            if port is None or not (hasattr(port, "read") or hasattr(port, "port")):
                raise ConfigError("feedback: 'serial' reads the serial sink's port; use it with a serial:// sink")
            self._port = port
            return
        url = urlparse(spec)
        if url.scheme == "udp":
            host = url.hostname or "127.0.0.1"
            try:
                udp_port = 7100 if url.port is None else url.port  # 0: a free port (see `address`)
            except ValueError:
                raise ConfigError(f"feedback: bad port in {spec!r}") from None
            self._sock = listen_udp(host, udp_port, "feedback")
            return
        if url.scheme == "serial":
            import serial

            query = parse_qs(url.query)
            baud = int(query_float(query, "baud", 115200, "feedback"))
            device = (url.netloc + url.path) if url.netloc else url.path
            if not device:
                raise ConfigError(f"feedback: serial:// needs a device, e.g. serial:///dev/ttyUSB0, got {spec!r}")
            try:
                self._port = serial.serial_for_url(device, baudrate=baud, timeout=0)
            except (serial.SerialException, ValueError) as err:
                raise ConfigError(f"feedback: cannot open {device!r}: {err}") from None
            self._own_port = True
            return
        raise ConfigError(f"feedback: unknown feedback {spec!r}; expected udp://HOST:PORT, serial://DEVICE or serial")

    @property
    def address(self) -> tuple[str, int] | None:
        """The bound UDP address (useful with port 0), or None."""
        return self._sock.getsockname() if self._sock is not None else None

    def _serial_port(self) -> Any:
        """The pyserial port to read: given, opened here, or a serial sink's (``port=sink``), once it is open."""
        if self._port is None or hasattr(self._port, "read"):
            return self._port
        return getattr(self._port, "port", None)

    def _receive(self) -> list[FeedbackFrame]:
        frames: list[FeedbackFrame] = []
        if self._sock is not None:
            for _ in range(self.max_reads):
                try:
                    data, sender = self._sock.recvfrom(2048)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:  # ICMP errors surfacing on a UDP socket: nothing to read
                    break
                self.counters["datagrams"] += 1
                if self.locked_to is not None and sender != self.locked_to:
                    self.counters["filtered"] += 1
                    continue
                frame = decode(data)
                if frame is None:
                    self.counters["malformed"] += 1
                    continue
                if self.locked_to is None and frame.values.shape == (self.n,):
                    self.locked_to = sender
                frames.append(frame)
        elif (port := self._serial_port()) is not None:
            for _ in range(self.max_reads):
                try:
                    data = port.read(4096)
                except Exception:  # a port that vanished (USB unplugged): no data, the timeout will tell
                    break
                if not data:
                    break
                frames.extend(self._stream.feed(data))
        return frames

    def _discard_backlog(self) -> None:
        """Drop what queued up between opening and the first poll (the loop's start-up): old positions."""
        if self._sock is not None:
            for _ in range(_MAX_BACKLOG):
                try:
                    self._sock.recv(2048)
                except OSError:  # BlockingIOError: empty
                    break
                self.counters["discarded_at_start"] += 1
        elif (port := self._serial_port()) is not None and hasattr(port, "reset_input_buffer"):
            try:
                port.reset_input_buffer()
            except Exception:  # a port that vanished: the timeout will tell
                pass

    # ------------------------------------------------------------------ the interface

    def _is_newer(self, sequence: int) -> bool:
        if self.sequence is None:
            return True
        delta = (sequence - self.sequence) & 0xFFFFFFFF
        return 0 < delta < 0x80000000

    def poll(self, now: float) -> np.ndarray | None:
        """Read what arrived (bounded) and return the newest measured values (SI), or None before the first."""
        if self._first_poll is None:
            self._first_poll = now
            self._discard_backlog()
        for frame in self._receive():
            if frame.values.shape != (self.n,):
                self.counters["wrong_size"] += 1
                continue
            if not np.isfinite(frame.values).all():
                self.counters["nonfinite"] += 1
                continue
            if not self._is_newer(frame.sequence):
                # A sender that restarted counts from 0 again: after a few frames in a row that are newer
                # than each other but older than ours, follow it.
                run = self._stale_run
                if run and ((frame.sequence - run[-1]) & 0xFFFFFFFF) not in range(1, 0x80000000):
                    run.clear()
                run.append(frame.sequence)
                if len(run) < 4:
                    self.counters["stale"] += 1
                    continue
                self.counters["restarts"] += 1
                self.sequence = None
            self._stale_run.clear()
            if self.sequence is not None:
                self.counters["sequence_gaps"] += ((frame.sequence - self.sequence) & 0xFFFFFFFF) - 1
            self.sequence = frame.sequence
            self.counters["frames"] += 1
            self.measured = frame.values
            self.measured_at = now
            self._measured.push(now, frame.values)
            self._new_frames += 1
        return self.measured

    def _fault(self, now: float) -> str | None:
        if self.measured_at is None:
            if self.startup_s is not None and self._first_poll is not None and now - self._first_poll > self.startup_s:
                return FEEDBACK_LOST
            return None
        if now - self.measured_at > self.timeout_s:
            return FEEDBACK_LOST
        c, w, m = self._commands, self._slow_commands, self._measured
        stuck, over = _assess_kernel(
            c.times, c.values, c.head, c.count,
            w.times, w.values, w.head, w.count,
            m.times, m.values, m.head, m.count,
            now, self.measured_at, self.measured, self.lag_s, self.stuck_s,
            self.max_error, self.stuck_command, self.stuck_motion,
            self.max_tracking_error, *self._scratch,
        )  # fmt: skip
        if stuck >= 0:
            return f"actuator {stuck + 1} stuck"
        if over < 0:
            return None
        if self._new_frames:
            self._error_run = self._error_run + 1 if over else 0
            self._new_frames = 0
        if self._error_run >= self.confirm_frames:
            return TRACKING_ERROR
        return None

    def warm_up(self) -> None:
        """Compile the fault rules before the loop's first deadline (a first compile is a stall of
        about half a second).  Runs them on empty histories of its own: no state changes."""
        c, w, m = (_History(0.1, self.n) for _ in range(3))
        _assess_kernel(
            c.times, c.values, c.head, c.count,
            w.times, w.values, w.head, w.count,
            m.times, m.values, m.head, m.count,
            0.0, 0.0, np.zeros(self.n), self.lag_s, self.stuck_s,
            self.max_error, self.stuck_command, self.stuck_motion,
            np.zeros(self.n), *(np.empty(self.n) for _ in range(4)),
        )  # fmt: skip

    def check(self, now: float, safe: ArrayLike, h: float) -> str | None:
        """Record the safe setpoints just sent and return the fault, or None (call after :meth:`poll`).

        ``h`` (the time since the previous output, s) is accepted for the loop's uniform call; the
        windows use ``now``.  A fault is returned on every call while its condition holds; it is
        counted (``stats()["faults"]``) once per onset.
        """
        cmd = np.asarray(safe, dtype=float).reshape(-1)
        if cmd.shape == (self.n,) and np.isfinite(cmd).all():
            self._commands.push(now, cmd)
            self._slow_commands.push(now, cmd)
        fault = self._fault(now)
        if fault is not None and fault != self._active:
            self.faults[fault] = self.faults.get(fault, 0) + 1
            if self.first_fault is None:
                self.first_fault, self.first_fault_at = fault, now
        self._active = fault
        return fault

    def stats(self) -> dict:
        """Counters (every received datagram or byte is accounted for), faults, the largest tracking error."""
        return {
            "spec": self.spec,
            **self.counters,
            "garbage_bytes": self._stream.garbage_bytes,
            "crc_errors": self._stream.crc_errors,
            "serial_bytes": self._stream.bytes_in,
            "locked_to": None if self.locked_to is None else f"{self.locked_to[0]}:{self.locked_to[1]}",
            "last_sequence": self.sequence,
            "faults": dict(self.faults),
            "first_fault": self.first_fault,
            "first_fault_at": self.first_fault_at,
            "max_tracking_error": [float(x) for x in self.max_tracking_error],
            "thresholds": {
                "timeout_s": self.timeout_s,
                "lag_s": self.lag_s,
                "stuck_s": self.stuck_s,
                "max_error": [float(x) for x in self.max_error],
                "stuck_command": [float(x) for x in self.stuck_command],
                "stuck_motion": [float(x) for x in self.stuck_motion],
            },
        }

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None
        if self._port is not None and self._own_port:
            self._port.close()
        self._port = None

    def __enter__(self) -> FeedbackMonitor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
