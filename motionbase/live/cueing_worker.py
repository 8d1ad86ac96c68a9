"""Cueing off the loop: a slow cueing algorithm stepped at its own rate in a worker process.

A model-predictive cueing step (:mod:`motionbase.cueing.mpc`) solves a quadratic programme at every
update (5–15 ms on a 2-core machine); stepped inside a 1 kHz tick, every update tick would be late.  Here the algorithm
steps in its own process, at its own rate, and the loop never waits for it::

    loop (rate_hz, this process)                          worker (its own process, update_rate)
    ─────────────────────────────────────────             ─────────────────────────────────────────
    slot k due (t_k = start + k T): send k, input  ──►    state, out = step(model, state, input, T)
    every tick: take the newest result, never wait ◄──    (k, out: pose v ω a ε, update time, counters)
    evaluate its held motion at the tick time             one QP update per step (T = 1 / update_rate)

**The timeline.**  Update slot ``k`` is the instant ``t_k = start + k T`` of the loop's clock.  At the
first tick at or after ``t_k`` the loop hands the worker the vehicle input it has then (the latest),
and the worker advances the algorithm by one step of ``T``; its output is the platform motion at
``t_k``, with the acceleration the update chose.  The worker therefore runs exactly the algorithm's
own step sequence at ``dt = T`` on the inputs the loop sampled at the slots
(``tests/live/test_cueing_worker.py`` checks it against ``step`` in a loop).

**Between results** the loop evaluates the newest result's motion at the tick time, under the held
acceleration (:func:`motion_at`; the pose alone, per tick, :func:`pose_at`):
``p + v τ + ½ a τ² + (ω × a) τ³/6`` (the last term: a held platform-axes acceleration turns with
the platform), the attitude advanced by ``ω τ + ½ ε τ²`` in platform axes — what the MPC itself
outputs between its updates, which hold the acceleration in platform axes over the update interval
(to 1 µm against the MPC stepped at 1 kHz).  This was chosen over interpolating between the last two
results, which is exact but a whole update interval (20 ms at 50 Hz) late.  **Latency added:** the
update's compute time ``δ`` (request to result, recorded as ``result_latency_ms``: a median of
7–12 ms with the ``electric-6dof`` preset on a 2-core machine): the acceleration of update ``k``
acts from its arrival instead of from ``t_k``, so at the arrival the pose steps by ``½ Δa δ²`` and
the velocity by ``Δa δ`` (``Δa`` the change of acceleration: 50 µm and 10 mm/s for 1 m/s² and
10 ms, which the safety stage's acceleration limit smooths).  The pose itself adds no latency.

**Thread or process.**  A process: OSQP's Python binding holds the GIL while it solves (a spinning
thread lost 2.1 s of 3 s to a thread calling ``solve``), and the algorithm's own Python between
solves holds it too.  Measured (``benchmarks/drive_mpc.py``), a 1 kHz loop thread sharing the
interpreter with a thread stepping the MPC at 50 Hz had 4 to 19 times the late ticks of the same
loop alone, and a p99 jitter of 2–5 ms instead of 0.4–0.8 ms.  The worker is
``python -m motionbase.live.cueing_worker`` started with :mod:`subprocess` in its own process
group, talking over a socket pair: unlike multiprocessing's ``spawn`` it never re-imports the
caller's main script, and the loop process does no OSQP work.  It runs :data:`WORKER_NICE` steps
nicer than the loop under SCHED_BATCH, so that on busy cores the loop's wake-ups preempt it and its
own wake-ups (a request) do not preempt the loop.

**Failure is contained.**  The loop never blocks on the worker: it sends only while fewer than
:data:`MAX_OUTSTANDING` requests are unanswered (so the pipe never fills) and reads only results
already there.  :meth:`OffLoopCueing.sample` returns ``None`` — the loop's signal to fall back
(hold the last good command, then fade to neutral, through the safety stage, as when telemetry
stops) — when the worker has died, when its output is not finite, or when the newest result is older
than :data:`MAX_HOLD_UPDATES` update intervals (a hung or starved worker).  Each fallback is
counted with its reason (a new count each time the reason changes).  Slots skipped while the worker
is that far behind are not stepped: the algorithm's time then lags the loop's by the skipped
intervals, and the safety stage's ramp takes up the difference when the loop resumes.  A worker
whose input is not finite, or whose step raises or returns non-finite output, answers with a
non-finite result and resets its state (counted).  The worker ignores
SIGINT (the loop parks the rig first, then stops it) and drops real-time scheduling inherited from
the loop; it exits when its pipe closes, so it cannot outlive the loop, and
:meth:`CueingWorker.close` stops it, killing it if it does not stop.
"""

from __future__ import annotations

import dataclasses
import math
import os
import select
import signal
import socket
import subprocess
import sys
import time
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from motionbase.cueing import algorithm as cueing_algorithm
from motionbase.cueing.washout import PlatformSample
from motionbase.errors import ConfigError, MotionbaseError
from motionbase.live.loop_stats import StreamingStat
from motionbase.platform.rig import StewartRig
from motionbase.rotations import euler_to_matrix, matrix_to_euler

__all__ = [
    "MAX_HOLD_UPDATES",
    "MAX_OUTSTANDING",
    "CueingWorker",
    "HeldMotion",
    "OffLoopCueing",
    "held_motion",
    "motion_at",
    "pose_at",
    "rest_output",
]

#: A result stands for at most this many update intervals (80 ms at 50 Hz): the next update may be up
#: to three intervals late before the loop falls back.
MAX_HOLD_UPDATES = 4
#: Requests sent and not yet answered, at most.  Beyond it the worker is hung or starved (and the loop
#: has already fallen back); the cap keeps the pipe from filling, so sending never blocks.
MAX_OUTSTANDING = MAX_HOLD_UPDATES + 1
#: How long :meth:`CueingWorker.start` waits for the worker to be ready, s (a cold numba cache compiles
#: the kinematics; the MPC sets up its QP).
START_TIMEOUT_S = 300.0
#: The worker's niceness above the loop's: when the cores are busy the loop's wake-ups preempt the worker
#: (on an idle machine the worker has a core of its own and niceness changes nothing).
WORKER_NICE = 10
#: How long :meth:`CueingWorker.close` waits at each stage (stop request, SIGTERM, SIGKILL), s.
CLOSE_TIMEOUT_S = 1.0

# Messages.  A request is float64 [slot, f_x, f_y, f_z, p, q, r]; a result is float64 [slot, output (18),
# update time s, worker resets, and the algorithm's counters updates, failures, inaccurate (NaN: none)].
_READY, _STOP, _ERROR = b"ready", b"stop", b"error:"
_OUTPUT = slice(1, 19)
_UPDATE_S, _RESETS = 19, 20
_COUNTERS = ("updates", "failures", "inaccurate")
_RESULT_SIZE = 21 + len(_COUNTERS)


# ----------------------------------------------------------------------------- the held motion


class HeldMotion(NamedTuple):
    """One result's platform motion at its slot time ``t0``, ready to evaluate under the held acceleration.

    ``position``, ``velocity``, ``acceleration`` and ``jerk`` (``ω × a``) in {B}; ``attitude`` the
    rotation {P}→{B}; ``omega``, ``epsilon`` (angular velocity and acceleration) and ``specific``
    (the linear acceleration) in platform axes, where the algorithm holds them.
    """

    t0: float
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    attitude: np.ndarray
    omega: np.ndarray
    epsilon: np.ndarray
    specific: np.ndarray


def rest_output() -> np.ndarray:
    """The output (18) of a platform at neutral and at rest: what every algorithm starts from."""
    return np.zeros(18)


def held_motion(output: np.ndarray, t0: float) -> HeldMotion:
    """The held motion of one step's output ``[pose (6), v, ω, a, ε (3 each, {B})]`` at time ``t0``."""
    out = np.asarray(output, dtype=float)
    R = euler_to_matrix(out[3:6])
    v, w, a, e = out[6:9], out[9:12], out[12:15], out[15:18]
    return HeldMotion(float(t0), out[:3].copy(), v.copy(), a.copy(), np.cross(w, a), R, R.T @ w, R.T @ e, R.T @ a)


def _rotation(theta: np.ndarray) -> np.ndarray:
    """``exp([θ]×)`` (Rodrigues)."""
    angle = math.sqrt(float(theta @ theta))
    x, y, z = theta
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    if angle < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + (math.sin(angle) / angle) * K + ((1.0 - math.cos(angle)) / angle**2) * (K @ K)


def motion_at(held: HeldMotion, t: float) -> PlatformSample:
    """The platform motion at time ``t`` under the held acceleration (see the module docstring).

    Examples
    --------
    >>> out = rest_output()
    >>> out[6], out[12] = 0.1, 2.0  # moving forward at 0.1 m/s, accelerating at 2 m/s²
    >>> sample = motion_at(held_motion(out, 1.0), 1.02)
    >>> round(float(sample.pose[0]), 6), round(float(sample.velocity[0]), 6)
    (0.0024, 0.14)
    """
    tau = t - held.t0
    R = held.attitude @ _rotation(held.omega * tau + 0.5 * tau * tau * held.epsilon)
    position = held.position + tau * (held.velocity + tau * (0.5 * held.acceleration + tau / 6.0 * held.jerk))
    velocity = held.velocity + tau * (held.acceleration + 0.5 * tau * held.jerk)
    pose = np.concatenate([position, matrix_to_euler(R)])
    return PlatformSample(pose, velocity, R @ (held.omega + tau * held.epsilon), R @ held.specific, R @ held.epsilon)


def pose_at(held: HeldMotion, t: float) -> np.ndarray:
    """``motion_at(held, t).pose`` alone, in scalar arithmetic: the loop's per-tick share, a few µs.

    Examples
    --------
    >>> out = rest_output()
    >>> out[9:12], out[12:15] = [0.1, 0.2, 0.3], [1.0, 0.0, -1.0]
    >>> held = held_motion(out, 0.0)
    >>> bool(np.allclose(pose_at(held, 0.03), motion_at(held, 0.03).pose, rtol=0.0, atol=1e-15))
    True
    """
    tau = t - held.t0
    h = 0.5 * tau * tau
    x, y, z = (w * tau + e * h for w, e in zip(held.omega.tolist(), held.epsilon.tolist()))
    angle2 = x * x + y * y + z * z
    if angle2 < 1e-24:
        s, c = 1.0, 0.5
    else:
        angle = math.sqrt(angle2)
        s, c = math.sin(angle) / angle, (1.0 - math.cos(angle)) / angle2
    # exp([θ]×) = I + s K + c K², by columns 0 and 1 and the last row (all the Euler angles need).
    q00, q10, q20 = 1.0 - c * (y * y + z * z), s * z + c * x * y, -s * y + c * x * z
    q01, q11, q21 = -s * z + c * x * y, 1.0 - c * (x * x + z * z), s * x + c * y * z
    q02, q12, q22 = s * y + c * x * z, -s * x + c * y * z, 1.0 - c * (x * x + y * y)
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = held.attitude.tolist()
    r00, r10 = a00 * q00 + a01 * q10 + a02 * q20, a10 * q00 + a11 * q10 + a12 * q20
    r20, r21 = a20 * q00 + a21 * q10 + a22 * q20, a20 * q01 + a21 * q11 + a22 * q21
    r22 = a20 * q02 + a21 * q12 + a22 * q22
    position = [
        p + tau * (v + tau * (0.5 * a + tau / 6.0 * j))
        for p, v, a, j in zip(
            held.position.tolist(), held.velocity.tolist(), held.acceleration.tolist(), held.jerk.tolist()
        )
    ]
    pitch = math.asin(min(1.0, max(-1.0, -r20)))
    return np.array([*position, math.atan2(r21, r22), pitch, math.atan2(r10, r00)])


# ----------------------------------------------------------------------------- the worker process


def _output(sample: PlatformSample) -> np.ndarray:
    return np.concatenate([np.asarray(x, dtype=float).ravel() for x in sample])


def _counters(state: Any) -> list[float]:
    """The algorithm's own counters (the MPC's QP updates, failures, inaccurate solves), NaN if it has none."""
    return [float(getattr(state, name, math.nan)) for name in _COUNTERS]


def _detach_from_loop() -> None:
    """In the worker: leave SIGINT to the loop (it parks first, then stops us); yield the CPU to the loop.

    Niceness, and SCHED_BATCH instead of any class inherited from the loop (SCHED_FIFO): a request
    wakes the worker on the loop's core, and without it the woken worker preempts the loop there.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        os.nice(WORKER_NICE)
    except OSError:
        pass
    if hasattr(os, "SCHED_BATCH"):  # Linux: woken by a request, the worker does not preempt the loop
        try:
            os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        except OSError:
            pass


def _step_once(algorithm: Any, model: Any, state: Any, vehicle_input: np.ndarray, dt: float) -> tuple[Any, np.ndarray]:
    """One step; non-finite input, or a step that raises or returns non-finite output: NaN output, ``None`` state."""
    if not np.all(np.isfinite(vehicle_input)):
        return None, np.full(18, np.nan)
    try:
        new, sample = algorithm.step(model, state, vehicle_input, dt)
        output = _output(sample)
    except Exception:  # noqa: BLE001 - a failed step is a non-finite result: the loop falls back
        return None, np.full(18, np.nan)
    return (new if np.all(np.isfinite(output)) else None), output


def _serve(conn: Connection) -> None:
    """The worker's main: set up, warm up, then one step per request until told to stop or orphaned."""
    _detach_from_loop()
    try:
        model, rig, dt, rest_input = conn.recv()
        algorithm = cueing_algorithm.algorithm_of(model)
        model = cueing_algorithm.for_rig(model, rig)
        state = algorithm.initial_state(model, dt)
        algorithm.step(model, state, rest_input, dt)  # warm-up (compiled kernels, the solver); discarded
    except Exception as err:  # noqa: BLE001 - reported to the loop, which raises it
        conn.send_bytes(_ERROR + f"{type(err).__name__}: {err}".encode())
        return
    conn.send_bytes(_READY)
    resets = 0
    while True:
        try:
            message = conn.recv_bytes()
        except (EOFError, OSError):  # the loop is gone: never outlive it
            return
        if message == _STOP:
            return
        request = np.frombuffer(message, dtype=np.float64).copy()
        begin = time.perf_counter()
        new, output = _step_once(algorithm, model, state, request[1:7], dt)
        seconds = time.perf_counter() - begin
        if new is None:
            resets += 1  # never let a poisoned state persist
            new = algorithm.initial_state(model, dt)
        state = new
        result = np.concatenate([[request[0]], output, [seconds, resets], _counters(state)])
        try:
            conn.send_bytes(result.tobytes())
        except OSError:
            return


def _portable(model: Any) -> Any:
    """``model`` without its caches (an MPC's holds its OSQP solver, which does not pickle): a fresh copy.

    The worker binds the copy to the rig again (:func:`~motionbase.cueing.algorithm.for_rig`).
    """
    return dataclasses.replace(model) if dataclasses.is_dataclass(model) and not isinstance(model, type) else model


class CueingWorker:
    """A cueing model stepped at ``update_rate`` in its own process (see the module docstring).

    Parameters
    ----------
    model : a cueing model of any registered algorithm (bound to ``rig``).
    rig : StewartRig
    update_rate : float
        Steps per second; each step advances the model by ``1 / update_rate``.
    rest_input : (6,) array
        The vehicle input of the warm-up step.

    Notes
    -----
    The worker is ``python -m motionbase.live.cueing_worker FD`` in its own process group, talking
    over a socket pair (a :class:`multiprocessing.connection.Connection`): unlike multiprocessing's
    ``spawn`` it does not re-import the caller's main script, and Ctrl-C at the terminal does not
    reach it.  :meth:`start` blocks until the worker is ready; :meth:`request` and :meth:`results`
    never block.
    """

    def __init__(self, model: Any, rig: StewartRig, update_rate: float, rest_input: np.ndarray) -> None:
        if not (math.isfinite(update_rate) and update_rate > 0.0):
            raise ConfigError(f"update_rate: must be a positive number, got {update_rate!r}")
        self.model, self.rig, self.update_rate = model, rig, float(update_rate)
        self.rest_input = np.asarray(rest_input, dtype=float)
        self.process: subprocess.Popen | None = None
        self.conn: Connection | None = None
        self.closed_by: str = ""
        self._eof = False

    @property
    def pid(self) -> int | None:
        """The worker's process id (None before :meth:`start`)."""
        return None if self.process is None else self.process.pid

    def start(self, timeout_s: float = START_TIMEOUT_S) -> CueingWorker:
        """Start the worker and wait until it has set up and warmed up the model; return ``self``.

        Raises
        ------
        ConfigError
            The model could not be set up in the worker (its message).
        MotionbaseError
            The worker exited or was not ready within ``timeout_s``.
        """
        ours, theirs = socket.socketpair()
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parents[2])  # the directory holding the motionbase package
        env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
        try:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "motionbase.live.cueing_worker", str(theirs.fileno())],
                pass_fds=[theirs.fileno()],
                stdin=subprocess.DEVNULL,
                env=env,
                process_group=0,
            )
        finally:
            theirs.close()
        self.conn = Connection(ours.detach())
        self._poller = select.poll()  # one poll object: Connection.poll builds a selector per call (~15 µs)
        self._poller.register(self.conn.fileno(), select.POLLIN)
        try:
            self.conn.send((_portable(self.model), self.rig, 1.0 / self.update_rate, self.rest_input))
            self._wait_ready(timeout_s)
        except BaseException:
            self.close()
            raise
        return self

    def _wait_ready(self, timeout_s: float) -> None:
        assert self.conn is not None and self.process is not None
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.conn.poll(0.05):
                try:
                    message = self.conn.recv_bytes()
                except (EOFError, OSError):
                    break
                if message == _READY:
                    return
                text = message.removeprefix(_ERROR).decode(errors="replace")
                raise ConfigError(f"cueing: the worker could not set up the model: {text}")
            if self.process.poll() is not None:
                break
        if self.process.poll() is None:
            raise MotionbaseError(f"cueing: the worker was not ready within {timeout_s:g} s")
        raise MotionbaseError(f"cueing: the worker exited while starting (exit code {self.process.returncode})")

    @property
    def alive(self) -> bool:
        """The worker is running and its pipe is open."""
        return self.process is not None and not self._eof and self.process.poll() is None

    def request(self, slot: int, vehicle_input: np.ndarray) -> bool:
        """Ask for the step of update slot ``slot`` with this vehicle input; False if the worker is gone.

        Never blocks as long as fewer than :data:`MAX_OUTSTANDING` requests are unanswered (the caller's rule).
        """
        if not self.alive or self.conn is None:
            return False
        try:
            self.conn.send_bytes(np.concatenate([[float(slot)], vehicle_input]).tobytes())
        except OSError:
            self._eof = True
            return False
        return True

    def results(self) -> list[np.ndarray]:
        """Every result that has arrived since the last call (oldest first); never waits."""
        out: list[np.ndarray] = []
        try:
            while not self._eof and self.conn is not None and self._poller.poll(0):
                message = self.conn.recv_bytes()
                if len(message) == 8 * _RESULT_SIZE:  # a writable copy: numba compiles anew for read-only arrays
                    out.append(np.frombuffer(message, dtype=np.float64).copy())
        except (EOFError, OSError):
            self._eof = True
        return out

    def close(self) -> None:
        """Stop the worker: ask, then SIGTERM, then SIGKILL; reap it.  Idempotent."""
        proc, conn = self.process, self.conn
        if proc is not None:
            if proc.poll() is None and not self._eof and conn is not None:
                try:
                    conn.send_bytes(_STOP)
                except OSError:
                    pass
            for stage, stop in (("stopped", None), ("terminated", proc.terminate), ("killed", proc.kill)):
                if stop is not None and proc.poll() is None:
                    stop()
                try:
                    proc.wait(CLOSE_TIMEOUT_S if stage != "killed" else None)
                except subprocess.TimeoutExpired:
                    continue
                self.closed_by = self.closed_by or stage
                break
        if conn is not None:
            conn.close()
        self._eof = True

    def __enter__(self) -> CueingWorker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ----------------------------------------------------------------------------- the loop's side


def _percentiles(values: StreamingStat, scale: float) -> dict[str, float | None]:
    summary = values.summary(scale)
    return {"p50": summary["p50"], "p99": summary["p99"], "max": summary["max"]}


class OffLoopCueing:
    """The loop's side of a :class:`CueingWorker`: the update slots, the held motion, the fallback.

    Parameters
    ----------
    worker : CueingWorker (started), or any object with ``update_rate``, ``alive``, ``request`` and
        ``results`` (tests).
    start : float
        The loop's clock at its first tick: slot ``k`` is at ``start + k / update_rate``.
    """

    def __init__(self, worker: Any, start: float) -> None:
        self.worker, self.start = worker, float(start)
        self.interval = 1.0 / worker.update_rate
        self.max_hold = MAX_HOLD_UPDATES * self.interval
        self.held = held_motion(rest_output(), self.start)  # the model's initial state: neutral, at rest
        self.held_slot = -1
        self.next_slot = 0
        self.pending: dict[int, float] = {}  # slot → when it was requested
        self.update_times = StreamingStat()  # fixed memory, however long the run (s)
        self.result_latencies = StreamingStat()
        self.requests = self.skipped = self.updates = self.invalid = 0
        self.fallbacks = self.fallback_ticks = 0
        self.fallback_reasons: dict[str, int] = {}
        self.reason = ""
        self.last_result: np.ndarray | None = None
        self.last_tick = self.start

    def sample(self, now: float, vehicle_input: np.ndarray) -> np.ndarray | None:
        """The platform pose to command at ``now`` (:func:`pose_at`), or None: fall back (module docstring)."""
        self.last_tick = now
        while now >= self.start + self.next_slot * self.interval:
            self._request(self.next_slot, vehicle_input, now)
            self.next_slot += 1
        for result in self.worker.results():
            self._accept(result, now)
        reason = self._fallback_reason(now)
        if reason:
            if reason != self.reason:
                self.fallbacks += 1
                self.fallback_reasons[reason] = self.fallback_reasons.get(reason, 0) + 1
            self.reason = reason
            self.fallback_ticks += 1
            return None
        self.reason = ""
        return pose_at(self.held, now)

    def _request(self, slot: int, vehicle_input: np.ndarray, now: float) -> None:
        if len(self.pending) >= MAX_OUTSTANDING:
            self.skipped += 1
        elif self.worker.request(slot, vehicle_input):
            self.pending[slot] = now
            self.requests += 1

    def _accept(self, result: np.ndarray, now: float) -> None:
        slot = int(result[0])
        sent = self.pending.pop(slot, None)
        for old in [s for s in self.pending if s < slot]:  # answered out of order or lost: not waited for
            del self.pending[old]
        if sent is not None:
            self.result_latencies.add(now - sent)
        self.update_times.add(float(result[_UPDATE_S]))
        self.last_result = result
        output = result[_OUTPUT]
        if not np.all(np.isfinite(output)):
            self.invalid += 1
            self.held_slot = slot  # nothing valid for this slot: fall back until a valid one arrives
            self.held = None
            return
        self.updates += 1
        if slot > self.held_slot or self.held is None:
            self.held_slot = slot
            self.held = held_motion(output, self.start + slot * self.interval)

    def _fallback_reason(self, now: float) -> str:
        if not self.worker.alive:
            return "worker stopped"
        if self.held is None:
            return "non-finite output"
        if now - self.held.t0 > self.max_hold:
            return "worker late"
        return ""

    def summary(self) -> dict[str, Any]:
        """What the drive statistics record about the worker (JSON-ready)."""
        elapsed = self.last_tick - self.start
        counters = {} if self.last_result is None else dict(zip(_COUNTERS, self.last_result[21:].tolist()))
        return {
            "update_rate_hz": self.worker.update_rate,
            "achieved_update_rate_hz": self.updates / elapsed if elapsed > 0 else None,
            "updates": self.updates,
            "requests": self.requests,
            "skipped_requests": self.skipped,
            "invalid_results": self.invalid,
            "update_time_ms": _percentiles(self.update_times, 1e3),
            "result_latency_ms": _percentiles(self.result_latencies, 1e3),
            "fallbacks": self.fallbacks,
            "fallback_ticks": self.fallback_ticks,
            "fallback_reasons": dict(self.fallback_reasons),
            "worker_resets": 0 if self.last_result is None else int(self.last_result[_RESETS]),
            "algorithm_counters": {k: (None if math.isnan(v) else int(v)) for k, v in counters.items()},
            "pid": getattr(self.worker, "pid", None),
            "closed_by": getattr(self.worker, "closed_by", ""),
        }


if __name__ == "__main__":  # the worker process: python -m motionbase.live.cueing_worker FD
    _serve(Connection(int(sys.argv[1])))
    sys.stderr.flush()
    os._exit(0)  # nothing to clean up: skip the interpreter's slow teardown (numba, OSQP, SciPy)
