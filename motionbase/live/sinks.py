r"""Actuator sinks: where the safe actuator commands go.

A sink takes the setpoints that left the safety stage (:mod:`motionbase.live.safety`)
and hands them to a motion controller; the bytes of a frame are
:mod:`motionbase.live.frames`' business (templates, byte tokens, bit depths,
encodings), the transports are this module's:

:class:`UdpSink`
    One datagram per frame (127.0.0.1 by default).
:class:`SerialSink`
    A serial line through pyserial (any ``serial.serial_for_url`` URL:
    ``/dev/ttyUSB0``, ``COM3``, ``socket://host:port``, ``loop://`` for tests),
    with a ``startup_delay`` for boards that reset when the port opens.
:class:`LogFileSink`
    A CSV file of ``t,<column>,…`` lines (s, SI) for later analysis.
:class:`SinkGroup`
    Several sinks as one: each frame sink renders only its template's
    actuators (two SMC3 boards on one 6-DOF rig), a file sink logs everything.

:func:`open_sinks` builds them from their names:

``udp://HOST:PORT?format=TEMPLATE&bits=N&encoding=E&pad=P&byteorder=B&start=S&stop=S&preset=NAME&axes=4-6``
    frames over UDP.  Without ``format`` or ``preset``: one byte per actuator.
``serial://DEVICE?baud=B&startup_delay=S&preset=NAME&...``
    the same over a serial port (``serial:///dev/ttyUSB0``, ``serial://COM3``,
    ``serial://loop://``).
``file:PATH`` or ``file:PATH?force=1``
    a log, one line per tick (``PATH`` is taken as typed, up to a ``?``).

The query is read by :func:`motionbase.live.urls.split_options`: nothing is
percent-decoded, ``+`` and ``#`` are ordinary characters, so a SimTools string
pastes as it is; ``format=@path`` reads it from a file instead.

Board presets
-------------
``preset=NAME`` loads ``motionbase/presets/boards/NAME.toml`` (template, bits,
encoding, start, stop, baud, startup_delay); options given in the URL
override it.  ``preset=smc3`` is one SMC3 board (3 motors); ``axes=4-6``
puts a preset's actuators 1-3 on the rig's actuators 4-6, so a 6-DOF rig on
two SMC3 boards is ``--sink serial:///dev/ttyUSB0?preset=smc3 --sink
serial:///dev/ttyUSB1?preset=smc3&axes=4-6``.

Serial start-up
---------------
Opening the port of an Arduino UNO (SMC3's board) pulses DTR, which resets
it; its bootloader then listens for ~1-2 s and the sketch's ``setup()`` runs
after that, so a start string sent at once is lost.  ``startup_delay=S``
waits S seconds after opening (before the loop's first deadline), discards
what the board printed while it booted, then sends the start string.

Log files
---------
``file:PATH`` never truncates an existing file: an existing ``PATH`` is refused
(:class:`motionbase.errors.ConfigError`) unless ``force`` (``?force=1``, or
``open_sinks(..., force=True)``).  With ``force`` the log is written to a new
hidden file next to ``PATH`` that replaces ``PATH`` when the first row is written,
so a run that fails to start leaves the old file byte for byte as it was.  A path
that exists but is not a regular file (``/dev/null``, a FIFO another program
reads) is written to as it is, never replaced.
Rows are buffered and written ``flush_every`` (16) at a time, each batch in one
``write()`` of whole lines: a SIGKILL loses at most the last 15 rows and never
leaves a partial line.

A log starts with a comment line naming the run, then the CSV header::

    # motionbase drive log; run_id=5f0c…; started_utc=2026-12-16T15:20:24+00:00
    t,length_1,length_2,length_3,length_4,length_5,length_6

and, when the loop ends (:meth:`Sink.end_run`), ends with an end marker::

    # end; parked=true; ticks=6733; run_id=5f0c…

A log without the end marker is an incomplete run (killed, or the machine
failed): ``motionbase report`` says so.  :func:`read_actuator_log` skips the
``#`` lines (as ``pandas.read_csv(path, comment="#")`` does) and still reads
logs written before they existed.

Counting
--------
Every sink counts ``frames_written`` and ``frames_dropped`` (a frame that could
not go out: a full socket buffer, a serial write timeout); :meth:`Sink.stats`
reports them per sink, with ``all_dropped`` when not one frame got out.  A UDP
port 0 is refused when the sink is named.
"""

from __future__ import annotations

import os
import socket
import tempfile
import time
import uuid
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING
from urllib.parse import urlparse

import numpy as np
from numpy.typing import ArrayLike

from motionbase.errors import ConfigError, DataError
from motionbase.live.frames import (
    FRAME_KEYS,
    ActuatorRange,
    BoardPreset,
    FrameFormat,
    FrameRenderer,
    byte_per_axis,
    frame_from_options,
    load_board_preset,
    render_frame,
    unescape,
)
from motionbase.live.urls import host_port, option_float, split_options

if TYPE_CHECKING:  # annotations only
    from motionbase.platform.rig import StewartRig
    from motionbase.rotary.rig import RotaryRig

__all__ = [
    "ActuatorRange",
    "FrameFormat",
    "FrameRenderer",
    "LogFileSink",
    "SerialSink",
    "Sink",
    "SinkGroup",
    "UdpSink",
    "LOG_COMMENT",
    "byte_per_axis",
    "log_markers",
    "open_sink",
    "open_sinks",
    "read_actuator_log",
    "render_frame",
    "unescape",
]

_UDP_KEYS = FRAME_KEYS
_SERIAL_KEYS = (*FRAME_KEYS, "baud", "startup_delay", "write_timeout")
_FILE_KEYS = ("force",)
#: Lines of a log starting with this are comments (the run's header line and its end marker).
LOG_COMMENT = "#"
_LOG_TITLE = "# motionbase drive log"
_LOG_END = "# end"
_FLOAT64 = np.dtype(np.float64)


class Sink:
    """Base: ``open()``, ``write(t, values)`` per sample, ``close()``; a context manager.

    ``write_record(t, values, row)`` is what the loop calls when it has a file
    row besides the frame values (a rotary rig logs angles and signals); frame
    sinks send ``values``, a file sink writes ``row``.
    """

    frames_written: int = 0
    frames_dropped: int = 0
    kind: str = "sink"
    name: str = ""

    def open(self) -> None:
        pass

    def write(self, t: float, values: ArrayLike) -> None:
        raise NotImplementedError

    def write_record(self, t: float, values: ArrayLike, row: ArrayLike) -> None:
        self.write(t, values)

    def close(self) -> None:
        pass

    def end_run(self, *, parked: bool, ticks: int) -> None:
        """The loop ended (called before :meth:`close`); a file sink writes its end marker on close."""

    def stats(self) -> dict:
        """``{"sink", "kind", "frames_written", "frames_dropped", "all_dropped"}``."""
        return {
            "sink": self.name,
            "kind": self.kind,
            "frames_written": int(self.frames_written),
            "frames_dropped": int(self.frames_dropped),
            "all_dropped": self.frames_written == 0 and self.frames_dropped > 0,
        }

    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _check_axes(frame: FrameFormat, actuator_range: ActuatorRange) -> None:
    if frame.axes_used > actuator_range.n_actuators:
        raise ConfigError(
            f"sink: frame template uses <Axis{frame.axes_used}a> but the rig has {actuator_range.n_actuators} actuators"
        )


class _FrameSink(Sink):
    """A sink that renders frames: the frame, the range, the counters."""

    def __init__(self, frame: FrameFormat, actuator_range: ActuatorRange) -> None:
        _check_axes(frame, actuator_range)
        self.frame, self.range = frame, actuator_range
        self._render = FrameRenderer(frame, actuator_range)  # the per-tick work, prepared once
        self.frames_written = self.frames_dropped = 0

    def _send(self, data: bytes) -> bool:
        raise NotImplementedError

    def _is_open(self) -> bool:
        raise NotImplementedError

    def write(self, t: float, values: ArrayLike) -> None:
        if not self._is_open():
            self.open()
        if self._send(self._render(values)):
            self.frames_written += 1
        else:
            self.frames_dropped += 1

    def stats(self) -> dict:
        return {**super().stats(), "axes": list(self.frame.axes)}


class UdpSink(_FrameSink):
    """Frames as UDP datagrams to ``host:port`` (default 127.0.0.1).

    Raises
    ------
    ConfigError
        Port 0 or outside 1-65535, or a host that does not resolve.
    """

    kind = "udp"

    def __init__(self, frame: FrameFormat, actuator_range: ActuatorRange, port: int, host: str = "127.0.0.1") -> None:
        super().__init__(frame, actuator_range)
        port = int(port)
        if not 1 <= port <= 65535:
            raise ConfigError(f"sink: UDP port must be 1-65535, got {port} (frames to port {port} go nowhere)")
        self.address = (host, port)
        self.name = f"udp://{host}:{port}"
        self._sock: socket.socket | None = None
        try:  # resolve once here, not in every sendto
            self._target = (socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)[0][4][0], port)
        except OSError as err:
            raise ConfigError(f"sink: UDP host {host!r} does not resolve: {err}") from None

    def _is_open(self) -> bool:
        return self._sock is not None

    def open(self) -> None:
        if self._sock is not None:
            return
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)
        if self.frame.start:
            self._send(self.frame.start_bytes)

    def _send(self, data: bytes) -> bool:
        try:
            self._sock.sendto(data, self._target)
            return True
        except (BlockingIOError, InterruptedError, ConnectionRefusedError, ConnectionResetError):
            return False
        except OSError as err:
            raise ConfigError(f"sink: UDP {self.address[0]}:{self.address[1]}: {err}") from None

    def close(self) -> None:
        if self._sock is not None:
            if self.frame.stop:
                self._send(self.frame.stop_bytes)
            self._sock.close()
            self._sock = None


class SerialSink(_FrameSink):
    """Frames written to a serial port (pyserial URL: a device, ``socket://``, ``loop://``).

    ``write_timeout`` bounds how long a frame may block the loop; a frame that
    does not go out in time is dropped and counted (``frames_dropped``).
    ``startup_delay`` (s) is waited after opening, before the start string, for
    boards that reset when the port opens (module docstring); input the board
    sent meanwhile is discarded.

    Raises
    ------
    ConfigError
        The port cannot be opened.
    """

    kind = "serial"

    def __init__(
        self,
        frame: FrameFormat,
        actuator_range: ActuatorRange,
        url: str,
        baudrate: int = 115200,
        write_timeout: float = 0.02,
        startup_delay: float = 0.0,
    ) -> None:
        super().__init__(frame, actuator_range)
        if not 0 <= float(startup_delay) <= 30:
            raise ConfigError(f"sink: startup_delay must be 0-30 s, got {startup_delay!r}")
        if int(baudrate) <= 0:
            raise ConfigError(f"sink: baud must be positive, got {baudrate!r}")
        if not 0 < float(write_timeout) <= 1:
            raise ConfigError(f"sink: write_timeout must be in (0, 1] s, got {write_timeout!r}")
        self.url, self.baudrate, self.write_timeout = url, int(baudrate), float(write_timeout)
        self.startup_delay = float(startup_delay)
        self.name = f"serial://{url}"
        self.port = None
        self._timeout_error: type[Exception] | tuple = ()  # catches nothing until open() sets it

    def _is_open(self) -> bool:
        return self.port is not None

    def open(self) -> None:
        if self.port is not None:
            return
        import serial

        try:
            self.port = serial.serial_for_url(
                self.url, baudrate=self.baudrate, timeout=0, write_timeout=self.write_timeout
            )
        except (serial.SerialException, ValueError, OSError) as err:
            raise ConfigError(f"sink: serial: cannot open {self.url!r}: {err}") from None
        self._timeout_error = serial.SerialTimeoutException
        if self.startup_delay > 0:
            time.sleep(self.startup_delay)
            self.port.reset_input_buffer()
        if self.frame.start:
            self._send(self.frame.start_bytes)

    def _send(self, data: bytes) -> bool:
        try:
            return self.port.write(data) == len(data)
        except self._timeout_error:  # serial.SerialTimeoutException, looked up once in open()
            return False

    def close(self, drain_s: float = 0.25) -> None:
        """Send the stop string, give the output up to ``drain_s`` to go out, discard the rest, close.

        Never blocks longer: a stalled board (nobody reading, flow control held) cannot hang the exit.
        """
        if self.port is None:
            return
        try:
            if self.frame.stop:
                self._send(self.frame.stop_bytes)
            self._drain(drain_s)
        finally:
            self.port.close()
            self.port = None

    def _drain(self, limit_s: float) -> None:
        import serial

        deadline = time.monotonic() + limit_s
        try:
            while self.port.out_waiting and time.monotonic() < deadline:
                time.sleep(0.005)
            if self.port.out_waiting:
                self.port.reset_output_buffer()  # else close() waits for it (up to the driver's closing_wait)
        except (AttributeError, NotImplementedError, OSError, serial.SerialException):
            pass


class LogFileSink(Sink):
    """CSV of ``t,<columns>`` (s, SI), one line per sample, shortest round-trip floats.

    Parameters
    ----------
    path
        The log; an existing file is refused unless ``force`` (module docstring).
    n_actuators
        Columns ``{column_prefix}_1 … _n`` when ``columns`` is not given.
    columns
        Column names after ``t`` (a rig stage's ``record_columns``).
    force
        Replace an existing ``path`` once the first row is written.
    flush_every
        Rows per write (whole lines; a SIGKILL loses at most ``flush_every − 1``).
    run_id
        The run id of the header line (default a new ``uuid4().hex``); also ``self.run_id``.

    Raises
    ------
    ConfigError
        ``path`` exists and not ``force``, its folder does not exist, or it cannot be written.
    """

    kind = "file"

    def __init__(
        self,
        path: str | Path,
        n_actuators: int | None = None,
        column_prefix: str = "length",
        *,
        columns: Sequence[str] | None = None,
        force: bool = False,
        flush_every: int = 16,
        run_id: str | None = None,
    ) -> None:
        if columns is None:
            if isinstance(n_actuators, bool) or not isinstance(n_actuators, int) or n_actuators < 1:
                raise ConfigError(f"log sink needs a positive number of actuators, got {n_actuators!r}")
            columns = [f"{column_prefix}_{k}" for k in range(1, n_actuators + 1)]
        columns = [str(c) for c in columns]
        if not columns or any(not c or "," in c or "\n" in c for c in columns) or "t" in columns:
            raise ConfigError(f"sink: log columns must be non-empty names without ',' (and not 't'), got {columns}")
        if isinstance(flush_every, bool) or not isinstance(flush_every, int) or flush_every < 1:
            raise ConfigError(f"sink: flush_every must be a positive integer, got {flush_every!r}")
        self.path, self.columns, self.force, self.flush_every = Path(path), columns, bool(force), flush_every
        self.n_actuators = len(columns)
        self.name = f"file:{self.path}"
        self.frames_written = self.frames_dropped = 0
        self._check_path()
        self._fd: int | None = None
        self._pending: list[str] = []
        self._temp: Path | None = None
        self._row = "%r," * len(columns) + "%r\n"  # %r of a Python float: its shortest round-trip repr
        self.run_id = run_id or uuid.uuid4().hex
        if not self.run_id.isalnum():
            raise ConfigError(f"sink: run_id must be letters and digits, got {self.run_id!r}")
        self._end: str | None = None

    def _check_path(self) -> None:
        if self.path.is_dir():
            raise ConfigError(f"sink: file:{self.path} is a folder")
        if self.path.exists() and not self.path.is_file():
            return  # a device or a pipe (/dev/null, a FIFO read by another program): written to, never replaced
        if self.path.exists() and not self.force:
            raise ConfigError(
                f"sink: file:{self.path} exists; refusing to overwrite it (use file:{self.path}?force=1 to replace it)"
            )
        parent = self.path.parent
        if not parent.is_dir():
            raise ConfigError(f"sink: file:{self.path}: folder {parent} does not exist")

    @property
    def header(self) -> str:
        return ",".join(["t", *self.columns])

    def open(self) -> None:
        if self._fd is not None:
            return
        self._check_path()
        try:
            if self.path.exists() and not self.path.is_file():  # a device or a pipe: write to it
                self._fd = os.open(self.path, os.O_WRONLY)
            elif self.path.exists():  # force: a new file, moved over the old one at the first row
                fd, temp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".partial", dir=self.path.parent)
                self._fd, self._temp = fd, Path(temp)
            else:
                self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            raise ConfigError(f"sink: file:{self.path} appeared while opening; refusing to overwrite it") from None
        except OSError as err:
            raise ConfigError(f"sink: cannot write {self.path}: {err}") from None
        started = datetime.now(UTC).isoformat(timespec="seconds")
        self._write_all(f"{_LOG_TITLE}; run_id={self.run_id}; started_utc={started}\n{self.header}\n")

    def _write_all(self, text: str) -> None:
        data = memoryview(text.encode("ascii"))
        while data:
            data = data[os.write(self._fd, data) :]

    def _flush(self) -> None:
        if self._pending:
            if self._temp is not None:
                os.replace(self._temp, self.path)
                self._temp = None
            self._write_all("".join(self._pending))
            self._pending.clear()

    def write(self, t: float, values: ArrayLike) -> None:
        if self._fd is None:
            self.open()
        if values.__class__ is np.ndarray and values.dtype is _FLOAT64 and values.ndim == 1:
            xs = values.tolist()  # Python floats: repr, not NumPy's
        else:
            xs = np.asarray(values, dtype=float).reshape(-1).tolist()
        if len(xs) != self.n_actuators:
            raise DataError(f"log sink: expected {self.n_actuators} values ({self.header}), got ({len(xs)},)")
        self._pending.append(self._row % (float(t), *xs))
        self.frames_written += 1
        if len(self._pending) >= self.flush_every or self._temp is not None:
            self._flush()

    def write_record(self, t: float, values: ArrayLike, row: ArrayLike) -> None:
        self.write(t, row)

    def end_run(self, *, parked: bool, ticks: int) -> None:
        """Write the end marker when the log closes (``# end; parked=…; ticks=…; run_id=…``)."""
        self._end = f"{_LOG_END}; parked={'true' if parked else 'false'}; ticks={int(ticks)}; run_id={self.run_id}\n"

    def close(self) -> None:
        if self._fd is None:
            return
        try:
            self._flush()
            if self._end is not None and self._temp is None:
                self._write_all(self._end)
                self._end = None
        finally:
            os.close(self._fd)
            self._fd = None
            if self._temp is not None:  # no row written: the old file stays as it was
                self._temp.unlink(missing_ok=True)
                self._temp = None


def read_actuator_log(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """``(t (N,), values (N, n))`` from a :class:`LogFileSink` file (any columns after ``t``).

    ``#`` lines (the header line, the end marker) are skipped; errors give the
    file's own line numbers.

    Raises
    ------
    DataError
        Missing file, bad header, or a line that is not ``1 + n`` numbers.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="ascii").splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise DataError(f"cannot read actuator log {path}: {err}") from None
    numbered = [(k, line) for k, line in enumerate(lines, start=1) if not line.startswith(LOG_COMMENT)]
    if not numbered or not numbered[0][1].startswith("t,"):
        where = numbered[0][0] if numbered else 1
        raise DataError(f"{path}: line {where} must be the header 't,length_1,...'")
    width = len(numbered[0][1].split(","))
    rows = []
    for number, line in numbered[1:]:
        cells = line.split(",")
        try:
            if len(cells) != width:
                raise ValueError(f"{len(cells)} columns, expected {width}")
            rows.append([float(c) for c in cells])
        except ValueError as err:
            raise DataError(f"{path}: line {number}: {err}") from None
    data = np.array(rows, dtype=float).reshape(-1, width)
    return data[:, 0].copy(), data[:, 1:].copy()


def _marker_fields(line: str) -> dict[str, str]:
    fields = {}
    for part in line.split(";")[1:]:
        key, sep, value = part.strip().partition("=")
        if sep:
            fields[key] = value
    return fields


def log_markers(path: str | Path) -> dict:
    """What a log's comment lines say: ``{"header": {...} | None, "end": {...} | None}``.

    ``header`` has ``run_id`` and ``started_utc``; ``end`` has ``parked`` (bool),
    ``ticks`` (int) and ``run_id``.

    ``header`` is None for a log written before logs had one; ``end`` is None
    when the run did not end (killed) or the log predates end markers.  Reads
    the first and the last line only.

    Raises
    ------
    DataError
        The file cannot be read.
    """
    path = Path(path)
    try:
        with open(path, "rb") as f:
            first = f.readline().decode("ascii", "replace").strip()
            size = f.seek(0, os.SEEK_END)
            f.seek(max(0, size - 4096))
            tail = f.read().decode("ascii", "replace").splitlines()
    except OSError as err:
        raise DataError(f"cannot read actuator log {path}: {err}") from None
    header = _marker_fields(first) if first.startswith(_LOG_TITLE) else None
    last = tail[-1].strip() if tail else ""
    end = None
    if last.startswith(_LOG_END + ";"):
        fields = _marker_fields(last)
        ticks = fields.get("ticks", "")
        end = {
            "parked": fields.get("parked") == "true",
            "ticks": int(ticks) if ticks.isdigit() else None,
            "run_id": fields.get("run_id"),
        }
    return {"header": header, "end": end}


class SinkGroup(Sink):
    """Several sinks as one: opened in order (closed again if one fails), written to each, closed in reverse.

    ``frames_written`` counts the ticks every sink took, ``frames_dropped`` the
    ticks at least one of them dropped; :meth:`stats` has each sink's own counts.
    """

    kind = "group"

    def __init__(self, sinks: Sequence[Sink]) -> None:
        if not sinks:
            raise ConfigError("sink: needs at least one sink")
        self.sinks = list(sinks)
        self.name = " ".join(s.name for s in self.sinks)
        self.frames_written = self.frames_dropped = 0

    def open(self) -> None:
        opened = []
        try:
            for s in self.sinks:
                s.open()
                opened.append(s)
        except BaseException:
            for s in reversed(opened):
                s.close()
            raise

    def write(self, t: float, values: ArrayLike) -> None:
        dropped = False
        for s in self.sinks:
            before = s.frames_dropped
            s.write(t, values)
            dropped = dropped or s.frames_dropped != before
        if dropped:
            self.frames_dropped += 1
        else:
            self.frames_written += 1

    def write_record(self, t: float, values: ArrayLike, row: ArrayLike) -> None:
        dropped = False
        for s in self.sinks:
            before = s.frames_dropped
            s.write_record(t, values, row)
            dropped = dropped or s.frames_dropped != before
        if dropped:
            self.frames_dropped += 1
        else:
            self.frames_written += 1

    def end_run(self, *, parked: bool, ticks: int) -> None:
        for s in self.sinks:
            s.end_run(parked=parked, ticks=ticks)

    def close(self) -> None:
        first: BaseException | None = None
        for s in reversed(self.sinks):
            try:
                s.close()
            except Exception as err:  # noqa: BLE001 - close the others, then report
                first = first or err
        if first is not None:
            raise first

    def stats(self) -> dict:
        return {**super().stats(), "sinks": [s.stats() for s in self.sinks]}


# ----------------------------------------------------------------------------- sinks by name


def _flag(options: dict[str, str], key: str) -> bool:
    value = options.get(key, "0").lower()
    if value in ("1", "true", "yes"):
        return True
    if value in ("0", "false", "no", ""):
        return False
    raise ConfigError(f"sink: {key} must be 1 or 0, got {options[key]!r}")


def _one_sink(
    spec: str, actuators: ActuatorRange, columns: Sequence[str] | None, force: bool, run_id: str | None = None
) -> Sink:
    if not isinstance(spec, str) or not spec:
        raise ConfigError(f"sink: expected a sink name such as udp://127.0.0.1:4123, got {spec!r}")
    n = actuators.n_actuators
    if spec.startswith("file:"):
        path, options = split_options(spec[len("file:") :], _FILE_KEYS, "sink")
        if path.startswith("//"):
            path = path[2:]
        if not path:
            raise ConfigError("sink: file: needs a path, e.g. file:out.csv")
        return LogFileSink(
            path,
            n,
            columns=list(columns) if columns is not None else None,
            force=force or _flag(options, "force"),
            run_id=run_id,
        )
    scheme = spec.split("://", 1)[0] if "://" in spec else ""
    if scheme == "udp":
        base, options = split_options(spec, _UDP_KEYS, "sink")
        host, port = host_port(urlparse(base), "sink", 7000)
        return UdpSink(frame_from_options(options, n, "sink"), actuators, port, host)
    if scheme == "serial":
        base, options = split_options(spec, _SERIAL_KEYS, "sink")
        device = base[len("serial://") :]
        if not device:
            raise ConfigError(f"sink: {spec!r} names no serial device (serial:///dev/ttyUSB0, serial://COM3)")
        preset: BoardPreset | None = _preset_of(options)
        baud = int(option_float(options, "baud", preset.baud if preset and preset.baud else 115200, "sink"))
        delay = option_float(options, "startup_delay", preset.startup_delay if preset else 0.0, "sink")
        timeout = option_float(options, "write_timeout", 0.02, "sink")
        frame = frame_from_options(options, n, "sink", preset=preset)
        return SerialSink(frame, actuators, device, baud, write_timeout=timeout, startup_delay=delay)
    raise ConfigError(
        f"sink: unknown sink {spec!r}; expected udp://HOST:PORT?format=..., serial://DEVICE?baud=... or file:PATH"
    )


def _preset_of(options: dict[str, str]) -> BoardPreset | None:
    """The board preset a sink's options name (``preset=NAME``), or None."""
    if "preset" not in options:
        return None
    try:
        return load_board_preset(options["preset"])
    except ConfigError as err:
        raise ConfigError(f"sink: {err}") from None


def open_sinks(
    specs: str | Sequence[str],
    output_range: ActuatorRange,
    record_columns: Sequence[str] | None = None,
    *,
    force: bool = False,
    run_id: str | None = None,
) -> Sink:
    """The sinks named by ``specs`` (module docstring), as one :class:`Sink`.

    Parameters
    ----------
    specs
        One sink name or several (a rig on several boards, plus a log).
    output_range
        What frame sinks map to counts (a rig stage's ``output_range``).
    record_columns
        A file sink's columns after ``t`` (a rig stage's ``record_columns``);
        default ``length_1 … length_n``.
    force
        Let ``file:`` sinks replace existing files (as ``?force=1`` on each).
    run_id
        The run id ``file:`` sinks write in their header line (default: a new one each).

    Returns
    -------
    Sink
        The sink itself when there is one, else a :class:`SinkGroup`.

    Raises
    ------
    ConfigError
        A bad name, the same destination twice, a template using an actuator the
        rig does not have, or frame sinks that together leave actuators without
        commands (one line naming ``sink`` and the actuators).
    """
    if isinstance(specs, str):
        specs = [specs]
    specs = list(specs)
    if not specs:
        raise ConfigError("sink: needs at least one sink (udp://..., serial://... or file:PATH)")
    built = [_one_sink(spec, output_range, record_columns, force, run_id) for spec in specs]
    names = [s.name for s in built if s.name != "serial://loop://"]  # loop:// is a new loopback each time
    for name in names:
        if names.count(name) > 1:
            raise ConfigError(f"sink: {name} is given twice")
    framed = [s for s in built if isinstance(s, _FrameSink)]
    if framed:
        covered = set().union(*(s.frame.axes for s in framed))
        missing = [k for k in range(1, output_range.n_actuators + 1) if k not in covered]
        if missing:
            raise ConfigError(
                f"sink: no frame sink sends actuator{'s' if len(missing) > 1 else ''} "
                f"{', '.join(map(str, missing))} of {output_range.n_actuators} "
                f"(the templates use {', '.join(map(str, sorted(covered)))}); add a sink or <AxisNa> for them"
            )
    return built[0] if len(built) == 1 else SinkGroup(built)


def open_sink(spec: str, rig: StewartRig | RotaryRig) -> Sink:
    """One sink for ``rig`` from its name: ``open_sinks([spec], ActuatorRange.from_rig(rig))``."""
    return open_sinks([spec], ActuatorRange.from_rig(rig))
