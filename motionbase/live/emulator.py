"""A rig emulator for hardware-in-the-loop: the frames a board reads in, position feedback out.

:class:`RigEmulator` listens where a board would (a UDP port, or a pseudo-terminal that
``drive --sink serial:///dev/pts/N`` opens as its serial port), parses exactly the frames
the sinks send (:class:`motionbase.live.frames.FrameParser`: SimTools/FlyPT Mover
templates, SMC3's ``[A..][B..][C..]``, one byte per axis; the sinks' URL options
``format=``, ``bits=``, ``encoding=``, ``pad=``, ``byteorder=``, ``start=``, ``stop=``,
``preset=``, ``axes=``), moves simulated actuators in real time, and sends their positions
back in the wire format of :mod:`motionbase.live.feedback`.

The simulated actuators
-----------------------
Stewart rig (:class:`StewartActuators`)
    each actuator's count is mapped back to a length through the rig's range
    (:class:`~motionbase.live.frames.ActuatorRange`), and the actuator tracks it under the
    rig's real ``max_velocity`` and ``max_acceleration``: a second-order, rate- and
    acceleration-limited tracker, state ``[x, v]`` per actuator, one compiled step of ``h``::

        e = target − x,   s(|e|) = −a h + √((a h)² + 2 a |e|)
        v_want = sign(e) · min(v_max, s(|e|), |e|/h [, ω |e|])
        v' = clip(v + clip(v_want − v, −a h, a h), −v_max, v_max),   x' = x + v' h

    ``s`` is the largest speed after which braking at ``a`` still stops at the target (the
    safety stage's law), so a fixed target is reached time-optimally without overshoot, and
    every step obeys ``|v'| ≤ v_max`` and ``|v' − v| ≤ a h``.  It has no velocity feed-forward: a
    command moving at ``v`` is followed about ``v²/(2 a_max)`` behind (6 mm at 0.35 m/s and 10 m/s²).
    ``bandwidth_hz`` (ω = 2π f) adds a servo's first-order lag near the target; the stroke ends are
    hard stops (counted).  Before the first frame the actuators rest at the safety stage's park
    lengths.
Rotary rig, paper 001 (:class:`RotaryActuators`)
    the counts are the PWM signals (0-255; other bit depths are scaled onto 0-255), held
    between frames and fed to the DC-motor plant :mod:`motionbase.rotary.plant` (rigid body,
    motor chains, dead-band, yaw slack, end stops); the reported angles are those of the
    8-bit potentiometer ADC (``quantize=False``: the true angles).  Before the first frame
    the PWM is each axis's ``pwm_zero_count`` (0 V).

Faults for tests (:func:`parse_fault`; ``T`` in seconds after the first parsed frame, so
a fault waits for the sink to start talking; ``AXIS`` 1-based)
    ``stuck:AXIS@T``          the actuator freezes where it is;
    ``silent@T``              no more feedback is sent;
    ``offset:AXIS:VALUE@T``   the reported position of AXIS is off by VALUE (SI: m or rad);
    ``corrupt@T``             every feedback frame goes out with a wrong CRC.

Timing: :meth:`RigEmulator.run` steps at ``step_rate_hz`` (default 1 kHz) on the loop clock
(:data:`motionbase.live.timing.LOOP_CLOCK`), integrating the time that really passed (at most
:data:`MAX_STEP_S`), never catching up with bursts, sleeping between steps without spinning;
each step reads at most ``max_reads_per_step`` datagrams (or pty reads) per listener.  Feedback goes out at
``feedback_rate_hz`` to every ``udp://HOST:PORT`` target, and with ``serial`` on the line of
the first pty listener (all ``n`` values in each frame, also for a rig on several boards).
"""

from __future__ import annotations

import math
import os
import re
import socket
import time
import tty
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from motionbase.errors import ConfigError
from motionbase.live import feedback as fb
from motionbase.live.frames import FRAME_KEYS, ActuatorRange, FrameFormat, FrameParser, frame_from_options
from motionbase.live.safety import SafetyModel
from motionbase.live.timing import LOOP_CLOCK
from motionbase.live.urls import listen_udp, split_options

__all__ = [
    "FAULT_KINDS",
    "MAX_STEP_S",
    "EmulatedRig",
    "Fault",
    "RigEmulator",
    "RotaryActuators",
    "StewartActuators",
    "parse_fault",
    "parse_listen",
]

#: Longest step integrated at once, s (a stalled emulator does not jump its actuators).
MAX_STEP_S = 0.05
FAULT_KINDS = ("stuck", "silent", "offset", "corrupt")
_FAULT = re.compile(r"^(stuck|silent|offset|corrupt)((?::[^:@]+)*)@([^@]+)$")


# ----------------------------------------------------------------------------- faults


@dataclass(frozen=True)
class Fault:
    """An injected fault: ``kind`` from ``at`` s after the first frame, on ``axis`` (0-based) if any."""

    kind: str
    at: float
    axis: int | None = None
    value: float = 0.0


def parse_fault(text: str, n_actuators: int | None = None) -> Fault:
    """``stuck:AXIS@T``, ``silent@T``, ``offset:AXIS:VALUE@T`` or ``corrupt@T`` (module docstring).

    Raises
    ------
    ConfigError
        Anything else, naming ``fault``.
    """
    usage = "expected stuck:AXIS@T, silent@T, offset:AXIS:VALUE@T or corrupt@T"
    m = _FAULT.match(text.strip()) if isinstance(text, str) else None
    if m is None:
        raise ConfigError(f"fault: {usage}, got {text!r}")
    kind, args, at = m.group(1), [a for a in m.group(2).split(":") if a], m.group(3)
    want = {"stuck": 1, "silent": 0, "offset": 2, "corrupt": 0}[kind]
    if len(args) != want:
        raise ConfigError(f"fault: {kind} takes {want} argument(s) before @T; {usage}, got {text!r}")
    try:
        t = float(at)
        axis = int(args[0]) if want else None
        value = float(args[1]) if want == 2 else 0.0
    except ValueError:
        raise ConfigError(f"fault: {usage} (numbers), got {text!r}") from None
    if not (math.isfinite(t) and t >= 0 and math.isfinite(value)):
        raise ConfigError(f"fault: T must be a non-negative number of seconds and VALUE finite, got {text!r}")
    if axis is not None and (axis < 1 or (n_actuators is not None and axis > n_actuators)):
        raise ConfigError(f"fault: AXIS must be 1 to {n_actuators or 'n'}, got {axis} in {text!r}")
    return Fault(kind, t, None if axis is None else axis - 1, value)


# ----------------------------------------------------------------------------- Stewart actuators


@njit(cache=True)
def _track_kernel(state, target, params, frozen, h):
    """One step of the rate/acceleration-limited trackers; returns end-stop hits.

    ``state`` (2, n): positions, velocities (updated in place); ``params`` (5, n): lower,
    upper, v_max, a_max, ω (0: none).
    """
    hits = 0
    n = state.shape[1]
    for j in range(n):
        x, v = state[0, j], state[1, j]
        if frozen[j]:
            state[1, j] = 0.0
            continue
        lo, hi, vmax, amax, omega = params[0, j], params[1, j], params[2, j], params[3, j], params[4, j]
        e = target[j] - x
        d = abs(e)
        ah = amax * h
        want = min(vmax, -ah + math.sqrt(ah * ah + 2.0 * amax * d), d / h)
        if omega > 0.0:
            want = min(want, omega * d)
        if e < 0.0:
            want = -want
        dv = want - v
        if dv > ah:
            dv = ah
        elif dv < -ah:
            dv = -ah
        v2 = v + dv
        if v2 > vmax:
            v2 = vmax
        elif v2 < -vmax:
            v2 = -vmax
        x2 = x + v2 * h
        if x2 < lo:
            x2, v2 = lo, 0.0
            hits += 1
        elif x2 > hi:
            x2, v2 = hi, 0.0
            hits += 1
        state[0, j], state[1, j] = x2, v2
    return hits


class StewartActuators:
    """The actuators of a Stewart rig as rate- and acceleration-limited trackers (module docstring).

    Parameters
    ----------
    rig : a Stewart rig (``rig.limits``).
    initial : (n,) start lengths, m (default: the safety stage's park lengths).
    bandwidth_hz : optional servo bandwidth near the target, Hz.
    """

    def __init__(self, rig: Any, initial: Any = None, bandwidth_hz: float | None = None) -> None:
        lim = rig.limits
        self.n = n = len(lim.min_length)
        omega = 0.0 if bandwidth_hz is None else 2.0 * math.pi * float(bandwidth_hz)
        if not (math.isfinite(omega) and omega >= 0):
            raise ConfigError(f"bandwidth_hz: must be a positive number, got {bandwidth_hz!r}")
        self.params = np.ascontiguousarray(
            np.stack([lim.min_length, lim.max_length, lim.max_velocity, lim.max_acceleration, np.full(n, omega)])
        )
        x0 = SafetyModel.from_rig(rig).park if initial is None else np.asarray(initial, float).reshape(n)
        self.state = np.zeros((2, n))
        self.state[0] = x0
        self.target = self.state[0].copy()
        self.frozen = np.zeros(n, dtype=np.bool_)
        self.endstop_hits = 0
        self.command_range = ActuatorRange(lim.min_length, lim.max_length)
        _track_kernel(self.state.copy(), self.target, self.params, self.frozen, 1e-3)  # compile before a deadline

    def command(self, axes: np.ndarray, counts: np.ndarray, bits: int) -> None:
        """New targets for actuators ``axes`` (0-based) from their counts."""
        lo, hi = self.command_range.minimum[axes], self.command_range.maximum[axes]
        self.target[axes] = lo + counts / ((1 << bits) - 1) * (hi - lo)

    def advance(self, h: float) -> None:
        self.endstop_hits += _track_kernel(self.state, self.target, self.params, self.frozen, h)

    @property
    def positions(self) -> np.ndarray:
        return self.state[0].copy()

    @property
    def velocities(self) -> np.ndarray:
        return self.state[1].copy()

    def freeze(self, axis: int) -> None:
        self.frozen[axis] = True


# ----------------------------------------------------------------------------- rotary actuators


class RotaryActuators:
    """Paper 001's rig: PWM signals (0-255) held into the DC-motor plant, ADC angles out.

    Parameters
    ----------
    rig : a rotary rig with its ``[motors.*]`` tables.
    initial : (3,) start angles, rad (default level).
    quantize : report the 8-bit ADC's angles (True) or the true ones.
    """

    def __init__(self, rig: Any, initial: Any = None, quantize: bool = True) -> None:
        from motionbase.rotary import plant as rp

        self._rp = rp
        self.plant = rp.plant_from_rig(rig)
        self.n = 3
        self.state = rp.initial_state(self.plant, (0.0, 0.0, 0.0) if initial is None else initial)
        self.pwm = np.array([m.pwm_zero_count for m in self.plant.motors], dtype=float)
        self.frozen = np.zeros(3, dtype=bool)
        self._frozen_at = np.zeros(3)
        self.quantize = bool(quantize)
        self.endstop_hits = 0
        self.command_range = ActuatorRange(np.zeros(3), np.full(3, 255.0))
        rp.step(self.plant, self.state, self.pwm, 1e-3)  # compile before a deadline

    def command(self, axes: np.ndarray, counts: np.ndarray, bits: int) -> None:
        """New PWM signals for axes ``axes`` (0-based); counts of other bit depths are scaled onto 0-255."""
        self.pwm[axes] = counts if bits == 8 else counts / ((1 << bits) - 1) * 255.0

    def advance(self, h: float) -> None:
        self.state, _ = self._rp.step(self.plant, self.state, self.pwm, h)
        for j in np.flatnonzero(self.frozen):
            self.state[2 * j], self.state[2 * j + 1] = self._frozen_at[j], 0.0

    @property
    def positions(self) -> np.ndarray:
        angles = self.state[list(self._rp.ANGLES)]
        if self.quantize:
            return self._rp.counts_to_angles(self.plant, self._rp.angles_to_counts(self.plant, angles))
        return angles.copy()

    @property
    def velocities(self) -> np.ndarray:
        return self.state[list(self._rp.RATES)].copy()

    def freeze(self, axis: int) -> None:
        self.frozen[axis] = True
        self._frozen_at[axis] = self.state[2 * axis]


# ----------------------------------------------------------------------------- the emulated rig


class EmulatedRig:
    """A rig's actuators with faults applied: commands in, reported positions out (no I/O, no clock).

    ``t`` in :meth:`advance` and :meth:`reported` is the emulator's time, s; faults count from the
    first command (:meth:`command` with ``t``).
    """

    def __init__(
        self,
        rig: Any,
        faults: Iterable[Fault] = (),
        *,
        initial: Any = None,
        bandwidth_hz: float | None = None,
        quantize: bool = True,
    ) -> None:
        kind = getattr(rig, "kind", None)
        if kind == "stewart":
            self.actuators: StewartActuators | RotaryActuators = StewartActuators(rig, initial, bandwidth_hz)
        elif kind == "rotary":
            self.actuators = RotaryActuators(rig, initial, quantize)
        else:
            raise ConfigError(f"rig: the emulator needs a Stewart or rotary rig, got {rig!r}")
        self.kind, self.rig, self.n = kind, rig, self.actuators.n
        self.faults = tuple(faults)
        for f in self.faults:
            if f.axis is not None and f.axis >= self.n:
                raise ConfigError(f"fault: AXIS {f.axis + 1} is above the rig's {self.n} actuators")
        self.first_command_at: float | None = None
        self._applied: set[int] = set()
        self.offset = np.zeros(self.n)
        self.silent = self.corrupt = False

    @property
    def command_range(self) -> ActuatorRange:
        """What the counts of the frames stand for: lengths (Stewart) or PWM signals 0-255 (rotary)."""
        return self.actuators.command_range

    def command(self, t: float, axes: np.ndarray, counts: np.ndarray, bits: int) -> None:
        if self.first_command_at is None:
            self.first_command_at = t
        self.actuators.command(axes, counts, bits)

    def _apply_faults(self, t: float) -> None:
        if self.first_command_at is None:
            return
        since = t - self.first_command_at
        for k, f in enumerate(self.faults):
            if k in self._applied or since < f.at:
                continue
            self._applied.add(k)
            if f.kind == "stuck":
                self.actuators.freeze(f.axis)
            elif f.kind == "offset":
                self.offset[f.axis] += f.value
            elif f.kind == "silent":
                self.silent = True
            elif f.kind == "corrupt":
                self.corrupt = True

    def advance(self, t: float, h: float) -> None:
        self._apply_faults(t)
        self.actuators.advance(h)

    def reported(self) -> np.ndarray:
        """The positions the feedback reports (offset faults included), SI."""
        return self.actuators.positions + self.offset

    @property
    def faults_active(self) -> list[str]:
        return [self._fault_text(self.faults[k]) for k in sorted(self._applied)]

    @staticmethod
    def _fault_text(f: Fault) -> str:
        axis = "" if f.axis is None else f":{f.axis + 1}"
        value = f":{f.value:g}" if f.kind == "offset" else ""
        return f"{f.kind}{axis}{value}@{f.at:g}"


# ----------------------------------------------------------------------------- listeners


#: Options of a pty listener beyond the frame's: the serial sink's, accepted so that its query pastes (unused).
_PTY_EXTRA_KEYS = ("baud", "startup_delay", "write_timeout")


def parse_listen(spec: str) -> tuple[str, str, int, dict[str, str]]:
    """``udp://HOST:PORT?OPTIONS`` or ``pty://?OPTIONS`` (also ``pty:``, ``pty``) → (kind, host, port, options).

    The options are the sinks' frame options (:data:`motionbase.live.frames.FRAME_KEYS`), read as the
    sinks read them (:func:`motionbase.live.urls.split_options`: a pasted template keeps its ``+``,
    ``%`` and ``#``); a pty also accepts the serial sink's ``baud``, ``startup_delay`` and
    ``write_timeout`` (and ignores them).  Port 0 picks a free port.

    Raises
    ------
    ConfigError
        Another scheme, a bad port, an unknown option (naming ``listen``).
    """
    if not isinstance(spec, str):
        raise ConfigError(f"listen: expected udp://HOST:PORT or pty://, got {spec!r}")
    if spec.startswith("pty"):
        head, options = split_options(spec, (*FRAME_KEYS, *_PTY_EXTRA_KEYS), "listen")
        if head not in ("pty", "pty:", "pty://"):
            raise ConfigError(f"listen: a pty listener is pty:// or pty://?OPTIONS, got {spec!r}")
        for key in _PTY_EXTRA_KEYS:
            options.pop(key, None)
        return "pty", "", 0, options
    if not spec.startswith("udp://"):
        raise ConfigError(f"listen: expected udp://HOST:PORT[?options] or pty://[?options], got {spec!r}")
    head, options = split_options(spec, FRAME_KEYS, "listen")
    hostport = head[len("udp://") :]
    host, colon, port = hostport.rpartition(":")
    if not colon:
        host, port = hostport, ""
    host = host or "127.0.0.1"
    if not port.isdigit() or not 0 <= int(port) < 65536:
        raise ConfigError(f"listen: bad port in {spec!r} (0-65535; 0 picks a free one)")
    return "udp", host, int(port), options


class _Listener:
    """One place frames arrive: a UDP socket or a pty master, with its frame and parser."""

    def __init__(self, spec: str, n: int) -> None:
        self.spec = spec
        self.kind, host, port, options = parse_listen(spec)
        self.frame: FrameFormat = frame_from_options(options, n, "listen")
        axes = self.frame.axes
        if axes[-1] > n:
            raise ConfigError(f"listen: the frame uses actuator {axes[-1]} but the rig has {n}")
        self.axes = np.array(axes, dtype=np.int64) - 1
        self.parser = FrameParser(self.frame)
        self.frames = self.bytes = self.datagrams = self.garbage = 0
        self.sock: socket.socket | None = None
        self.master = self.slave = None
        self.path = ""
        if self.kind == "udp":
            self.sock = sock = listen_udp(host, port, "listen")
            h, p = sock.getsockname()
            self.address = f"udp://{h}:{p}"
        else:
            self.master, self.slave = os.openpty()
            tty.setraw(self.slave)  # no echo, no line editing, no CR/LF translation: bytes as they are
            os.set_blocking(self.master, False)
            self.path = os.ttyname(self.slave)
            self.address = self.path

    def receive(self, budget: int) -> list[np.ndarray]:
        out: list[np.ndarray] = []
        if self.sock is not None:
            for _ in range(budget):
                try:
                    data = self.sock.recv(65536)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    break
                self.datagrams += 1
                self.bytes += len(data)
                # A datagram is a frame, or frames, on its own: no bytes carry over to the next one.
                parser = FrameParser(self.frame)
                got = parser.feed(data) + parser.flush()
                self.garbage += parser.skipped
                out.extend(got)
        else:
            for _ in range(budget):
                try:
                    data = os.read(self.master, 4096)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:  # EIO: no slave open right now
                    break
                if not data:
                    break
                self.bytes += len(data)
                before = self.parser.skipped
                out.extend(self.parser.feed(data))
                self.garbage += self.parser.skipped - before
        self.frames += len(out)
        return out

    def write(self, data: bytes) -> bool:
        if self.master is None:
            return False
        try:
            return os.write(self.master, data) == len(data)
        except (BlockingIOError, InterruptedError):
            return False
        except OSError:
            return False

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None
        for fd in (self.master, self.slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.master = self.slave = None


def _feedback_target(spec: str) -> tuple[str, int] | str:
    if spec == "serial":
        return "serial"
    if not isinstance(spec, str) or not spec.startswith("udp://"):
        raise ConfigError(f"feedback_to: expected udp://HOST:PORT or serial, got {spec!r}")
    host, colon, port = spec[len("udp://") :].partition("?")[0].rpartition(":")
    if not colon or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(f"feedback_to: expected udp://HOST:PORT with a port 1-65535, got {spec!r}")
    return host or "127.0.0.1", int(port)


# ----------------------------------------------------------------------------- the emulator


class RigEmulator:
    """Listens like a board, moves emulated actuators in real time, sends position feedback.

    Parameters
    ----------
    rig : a Stewart or rotary rig description.
    listen : one spec or several (:func:`parse_listen`): ``udp://127.0.0.1:PORT?format=...``
        or ``pty://?preset=smc3&axes=4-6`` — two boards of one rig are two listeners.
    feedback_to : ``udp://HOST:PORT`` targets, and ``serial`` for the line of the first pty listener.
    feedback_rate_hz : feedback frames per second.
    step_rate_hz : simulation steps per second.
    faults : :class:`Fault` objects or their text (:func:`parse_fault`).
    max_reads_per_step : receive budget per listener and step.
    trace : keep ``(t, positions, velocities)`` of every step in :attr:`trace` (tests, short runs).
    bandwidth_hz, quantize, initial : passed to the actuators (:class:`EmulatedRig`).
    clock : the clock (default the loop's).
    """

    def __init__(
        self,
        rig: Any,
        listen: str | Sequence[str],
        feedback_to: Sequence[str] = (),
        *,
        feedback_rate_hz: float = 200.0,
        step_rate_hz: float = 1000.0,
        faults: Iterable[Fault | str] = (),
        max_reads_per_step: int = 16,
        trace: bool = False,
        bandwidth_hz: float | None = None,
        quantize: bool = True,
        initial: Any = None,
        clock: Callable[[], float] = LOOP_CLOCK,
    ) -> None:
        for name, value in (("feedback_rate_hz", feedback_rate_hz), ("step_rate_hz", step_rate_hz)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and 0 < value <= 10000):
                raise ConfigError(f"{name}: must be a rate in Hz, 0 to 10000, got {value!r}")
        if not isinstance(max_reads_per_step, int) or max_reads_per_step < 1:
            raise ConfigError(f"max_reads_per_step: must be a positive integer, got {max_reads_per_step!r}")
        n_guess = 3 if getattr(rig, "kind", None) == "rotary" else None
        parsed = [f if isinstance(f, Fault) else parse_fault(f, n_guess) for f in faults]
        self.rig = EmulatedRig(rig, parsed, initial=initial, bandwidth_hz=bandwidth_hz, quantize=quantize)
        self.n = self.rig.n
        self.feedback_period = 1.0 / float(feedback_rate_hz)
        self.step_period = 1.0 / float(step_rate_hz)
        self.max_reads = max_reads_per_step
        self.clock = clock
        specs = [listen] if isinstance(listen, str) else list(listen)
        if not specs:
            raise ConfigError("listen: give at least one udp:// or pty:// listener")
        targets = [_feedback_target(s) for s in feedback_to]
        self._to_serial = "serial" in targets
        self._udp_targets = [t for t in targets if t != "serial"]
        self.listeners: list[_Listener] = []
        try:
            for spec in specs:
                self.listeners.append(_Listener(spec, self.n))
            ptys = [lst for lst in self.listeners if lst.kind == "pty"]
            if self._to_serial and not ptys:
                raise ConfigError("feedback_to: 'serial' needs a pty:// listener")
            self._serial = ptys[0] if self._to_serial else None
        except BaseException:
            self.close()
            raise
        self._out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM) if self._udp_targets else None
        if self._out is not None:
            self._out.setblocking(False)
        self.sequence = 0
        self.feedback_sent = self.feedback_dropped = 0
        self.steps = 0
        self.max_step_s = 0.0
        self._last: float | None = None
        self._next_feedback: float | None = None
        self.trace: list[tuple[float, np.ndarray, np.ndarray]] | None = [] if trace else None
        self._stop = False

    # ------------------------------------------------------------------ addresses

    @property
    def addresses(self) -> list[str]:
        """Where each listener can be reached: ``udp://HOST:PORT`` or a pty path such as ``/dev/pts/5``."""
        return [lst.address for lst in self.listeners]

    # ------------------------------------------------------------------ one step

    def _send_feedback(self, now: float) -> None:
        if self.rig.silent:
            return
        frame = fb.encode(self.sequence, self.rig.reported())
        if self.rig.corrupt:
            frame = frame[:-1] + bytes([frame[-1] ^ 0xFF])
        self.sequence = (self.sequence + 1) & 0xFFFFFFFF
        ok = True
        for target in self._udp_targets:
            try:
                self._out.sendto(frame, target)
            except (BlockingIOError, InterruptedError, ConnectionRefusedError, ConnectionResetError):
                ok = False
            except OSError:
                ok = False
        if self._serial is not None:
            ok = self._serial.write(frame) and ok
        if ok:
            self.feedback_sent += 1
        else:
            self.feedback_dropped += 1

    def step(self, now: float | None = None) -> None:
        """Receive (bounded), advance the actuators by the time since the last step, send feedback if due."""
        now = self.clock() if now is None else now
        h = self.step_period if self._last is None else now - self._last
        self.max_step_s = max(self.max_step_s, h)
        h = min(max(h, 1e-6), MAX_STEP_S)
        self._last = now
        for lst in self.listeners:
            frames = lst.receive(self.max_reads)
            if frames:  # the newest frame of this listener is the command
                self.rig.command(now, lst.axes, frames[-1], lst.frame.bits)
        self.rig.advance(now, h)
        self.steps += 1
        if self.trace is not None:
            self.trace.append((now, self.rig.actuators.positions, self.rig.actuators.velocities))
        if self._next_feedback is None:
            self._next_feedback = now
        if now >= self._next_feedback:
            self._send_feedback(now)
            self._next_feedback += self.feedback_period
            if self._next_feedback < now:  # behind: no burst to catch up
                self._next_feedback = now + self.feedback_period

    def stop(self) -> None:
        """Make :meth:`run` return after its current step (safe from a signal handler or another thread)."""
        self._stop = True

    def run(self, duration_s: float | None = None) -> dict:
        """Step in real time until ``duration_s`` has passed, :meth:`stop` or Ctrl-C; returns :meth:`stats`."""
        start = self.clock()
        deadline = math.inf if duration_s is None else start + float(duration_s)
        next_step = start
        try:
            while not self._stop:
                now = self.clock()
                if now >= deadline:
                    break
                self.step(now)
                next_step += self.step_period
                if next_step < now:
                    next_step = now + self.step_period
                # A plain sleep, no spin (unlike the loop's sleep_until): the emulator's steps integrate the
                # time that really passed, and a spinning emulator would take the CPU the loop under test needs.
                pause = min(next_step, deadline) - self.clock()
                if pause > 0:
                    time.sleep(pause)
        except KeyboardInterrupt:
            pass
        return self.stats()

    # ------------------------------------------------------------------ counters

    def stats(self) -> dict:
        """Frames parsed, garbage bytes, feedback sent (and the rest), per listener and in total."""
        listeners = [
            {
                "address": lst.address,
                "axes": [int(a) + 1 for a in lst.axes],
                "frames": lst.frames,
                "bytes": lst.bytes,
                "datagrams": lst.datagrams,
                "garbage_bytes": lst.garbage,
            }
            for lst in self.listeners
        ]
        return {
            "frames_parsed": sum(x["frames"] for x in listeners),
            "garbage_bytes": sum(x["garbage_bytes"] for x in listeners),
            "feedback_sent": self.feedback_sent,
            "feedback_dropped": self.feedback_dropped,
            "steps": self.steps,
            "max_step_s": self.max_step_s,
            "endstop_hits": self.rig.actuators.endstop_hits,
            "faults_active": self.rig.faults_active,
            "positions": [float(x) for x in self.rig.actuators.positions],
            "listeners": listeners,
        }

    def close(self) -> None:
        for lst in getattr(self, "listeners", []):
            lst.close()
        out = getattr(self, "_out", None)
        if out is not None:
            out.close()
            self._out = None

    def __enter__(self) -> RigEmulator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
