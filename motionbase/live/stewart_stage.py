"""The Stewart platform's stage of the live loop: cueing, inverse kinematics and the safety stage.

::

    vehicle input ─→ cueing step ─→ actuator_lengths ─→ safety.step ─→ safe lengths
    (telemetry)      (paper 000)    (inverse kinematics)  (limits)       (to every sink)

:class:`StewartStage` is the :class:`~motionbase.live.loop.RigStage` of a 6-DOF Stewart rig.  Every tick
runs the same blocks as an offline run (:mod:`motionbase.cueing.algorithm`,
:mod:`motionbase.platform.kinematics`), one sample at a time, then the safety stage
(:mod:`motionbase.live.safety`) on the time that really passed since the previous output ``h``.

**Three paths for the cueing.**

``compiled``
    The classical washout: cueing step, IK and safety in one compiled call per tick
    (:class:`~motionbase.live.classical_tick.ClassicalTick`); the same setpoints as the Python chain
    on ticks that come on time (``tests/live/test_loop.py`` checks it).  A tick that comes late
    advances its washout by the whole periods that really passed (up to 4), where the Python chain
    steps once.
``loop``
    Any other algorithm that is fast enough: ``algorithm.step`` → ``actuator_lengths`` →
    ``safety.step`` in Python, in the tick.
``worker``
    An algorithm of :data:`OFF_LOOP_ALGORITHMS` (the MPC solves a QP each update): stepped by a
    :class:`~motionbase.live.cueing_worker.CueingWorker` process at its ``update_rate``, the tick
    evaluating the newest result under the held acceleration; a dead, hung or non-finite worker makes
    the stage hold and fade to neutral through the safety stage, as when telemetry stops.

The cueing filters are discretised at the nominal period ``1 / rate_hz``; the safety stage integrates
over the real ``h``.  When telemetry is not good the cueing gets
:data:`REST_INPUT` (at rest in 1 g), so the washout decays to neutral while the safety stage fades.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from motionbase.cueing import algorithm as cueing_algorithm
from motionbase.errors import ConfigError
from motionbase.live import safety as sf
from motionbase.live.classical_tick import ClassicalTick
from motionbase.live.cueing_worker import CueingWorker, OffLoopCueing, held_motion, pose_at, rest_output
from motionbase.live.sinks import ActuatorRange
from motionbase.live.telemetry.sample import TelemetrySample
from motionbase.motion import STANDARD_GRAVITY
from motionbase.platform.kinematics import actuator_lengths
from motionbase.platform.rig import StewartRig

__all__ = ["OFF_LOOP_ALGORITHMS", "REST_INPUT", "StewartStage", "off_loop_rate"]

_SAFETY_FLAG_BITS = sum(sf.FLAG_NAMES)  # the compiled tick adds its own CUEING_RESET bit above these

#: Vehicle input while no telemetry is valid: at rest in 1 g, so the washout decays to neutral.
REST_INPUT = np.array([0.0, 0.0, -STANDARD_GRAVITY, 0.0, 0.0, 0.0])

#: Cueing algorithms stepped off the loop, in a worker process at their model's ``update_rate`` (Hz):
#: their step is slower than a tick (the MPC solves a QP at every update, 3–15 ms).  The rule is
#: explicit here, by the registered name; every other algorithm steps in the tick.
OFF_LOOP_ALGORITHMS = frozenset({"mpc"})


def off_loop_rate(cueing: Any) -> float | None:
    """The update rate (Hz) a cueing model is stepped at off the loop, or None if it steps in the tick.

    Examples
    --------
    >>> from motionbase.cueing.algorithm import load_cueing
    >>> off_loop_rate(load_cueing("classical")), off_loop_rate(load_cueing("mpc"))
    (None, 50.0)
    """
    if cueing_algorithm.algorithm_of(cueing).name not in OFF_LOOP_ALGORITHMS:
        return None
    return float(cueing.update_rate)


class StewartStage:
    """The live loop's stage of a Stewart rig (the :class:`~motionbase.live.loop.RigStage` protocol).

    Parameters
    ----------
    rig : StewartRig
    cueing : a cueing model of any registered algorithm (:func:`motionbase.cueing.algorithm.load_cueing`);
        bound to ``rig`` here.
    rate_hz : float
        The loop rate: the cueing steps at ``1 / rate_hz`` (in the tick), or the worker at its own rate.
    safety_model : SafetyModel, optional
        Default :meth:`SafetyModel.from_rig`.
    compiled : bool, optional
        The classical washout's compiled tick: None uses it when available, False never, True requires it.

    Raises
    ------
    ConfigError
        ``rate_hz`` below an off-loop model's ``update_rate``, or ``compiled=True`` where there is no
        compiled tick for this algorithm.
    """

    kind = "stewart"

    def __init__(
        self,
        rig: StewartRig,
        cueing: Any,
        *,
        rate_hz: float,
        safety_model: sf.SafetyModel | None = None,
        compiled: bool | None = None,
    ) -> None:
        self.rig = rig
        self.dt = 1.0 / float(rate_hz)
        self.safety_model = safety_model or sf.SafetyModel.from_rig(rig)
        self.n = self.safety_model.n_actuators
        self.output_range = ActuatorRange.from_rig(rig)
        self.record_columns = [f"length_{j + 1}" for j in range(self.n)]
        self.cueing = cueing_algorithm.for_rig(cueing, rig)  # an algorithm that uses the rig's limits gets its
        self.algorithm = cueing_algorithm.algorithm_of(self.cueing)  # resolved once, not per tick
        self.update_rate = off_loop_rate(self.cueing)
        if self.update_rate is not None and self.update_rate > rate_hz:
            raise ConfigError(
                f"rate_hz: must be at least the cueing's update_rate ({self.update_rate:g} Hz) for the "
                f"{self.algorithm.name} algorithm, got {rate_hz:g}"
            )
        self._compiled_tick = None
        has_tick = self.algorithm.name == "classical" and compiled is not False
        if compiled and not has_tick:
            raise ConfigError(f"cueing: no compiled tick for the {self.algorithm.name} algorithm")
        if has_tick and self.update_rate is None:
            self._compiled_tick = ClassicalTick(rig, self.cueing, self.safety_model, self.dt)
        self.path = "worker" if self.update_rate is not None else ("compiled" if self._compiled_tick else "loop")
        self.worker = None if self.update_rate is None else CueingWorker(self.cueing, rig, self.update_rate, REST_INPUT)
        self.off: OffLoopCueing | None = None
        self.wstate: Any = None
        self.sstate = sf.initial_state(self.safety_model)
        self.held_input = REST_INPUT.copy()  # the last good telemetry's vehicle input
        self.commanded = self.safety_model.neutral.copy()
        self.washout_resets = 0
        self._worker_summary: dict = {}

    # ------------------------------------------------------------------ the protocol

    def warm_up(self) -> None:
        """Compile every kernel (or start and warm up the worker) before the first deadline; reset the state."""
        dt = self.dt
        if self.worker is not None:
            self.worker.start()  # blocks until the worker has set up and warmed up the model
            warm_pose = pose_at(held_motion(rest_output(), 0.0), dt)  # the loop's share of the work
        else:
            self.wstate = self.algorithm.initial_state(self.cueing, dt)
            _, warm = self.algorithm.step(self.cueing, self.wstate, REST_INPUT, dt)
            warm_pose = warm.pose
        sf.step(self.safety_model, self.sstate, actuator_lengths(self.rig, warm_pose)[0], dt)
        if self._compiled_tick is not None:
            self._compiled_tick.warm_up()

    def tick(
        self,
        now: float,
        h: float,
        sample: TelemetrySample | None,
        telemetry_ok: bool,
        paused: bool,
        request_park: bool,
        estop: bool,
        reset: bool,
    ) -> tuple[np.ndarray, sf.SafetyStatus]:
        """Cueing → IK → safety for one tick; the safe actuator lengths and the safety status."""
        if sample is not None:
            self.held_input[:3] = sample.specific_force
            self.held_input[3:] = sample.angular_velocity
        vehicle_input = self.held_input if telemetry_ok else REST_INPUT
        if self._compiled_tick is not None:
            safe, mode, flags = self._compiled_tick.step(
                vehicle_input, h, telemetry_ok, paused, request_park, estop, reset
            )
            return safe, sf.SafetyStatus(mode, flags & _SAFETY_FLAG_BITS)
        cueing_ok = True
        if self.worker is None:
            self.wstate, platform = self.algorithm.step(self.cueing, self.wstate, vehicle_input, self.dt)
            if not np.all(np.isfinite(platform.pose)):
                # Should not happen with plausible input; never let a poisoned filter state persist.
                self.washout_resets += 1
                self.wstate = self.algorithm.initial_state(self.cueing, self.dt)
            self.commanded = actuator_lengths(self.rig, platform.pose)[0]
        else:
            if self.off is None:
                self.off = OffLoopCueing(self.worker, now)  # update slot 0 at the first tick
            pose = self.off.sample(now, vehicle_input)  # None: the worker failed, fall back
            cueing_ok = pose is not None
            if cueing_ok:
                self.commanded = actuator_lengths(self.rig, pose)[0]
        self.sstate, safe, status = sf.step(
            self.safety_model,
            self.sstate,
            self.commanded,
            h,
            telemetry_ok=telemetry_ok and cueing_ok,  # a failed worker: hold, then fade, as without telemetry
            paused=paused,
            request_park=request_park,
            estop=estop,
            reset=reset,
        )
        return safe, status

    def output(self, now: float, safe: np.ndarray, h: float, measured: np.ndarray | None) -> np.ndarray:
        """What the frame sinks get: the safe lengths themselves."""
        return safe

    def record(self, safe: np.ndarray, out: np.ndarray) -> np.ndarray:
        """A file-sink row after ``t``: the safe lengths (``length_1 … length_6``)."""
        return safe

    def summary(self) -> dict[str, Any]:
        """``cueing_path`` (``compiled``, ``loop`` or ``worker``), ``washout_resets``, the worker's summary."""
        worker = self._worker_summary
        if self.off is not None and not worker:
            worker = self.off.summary()
        elif self.worker is not None and not worker:
            worker = {"pid": self.worker.pid, "update_rate_hz": self.update_rate}
        return {
            "cueing_path": self.path,
            "washout_resets": self.washout_resets
            + (0 if self._compiled_tick is None else self._compiled_tick.cueing_resets),
            "cueing_fallbacks": 0 if self.off is None else self.off.fallbacks,
            "cueing_worker": worker or None,
        }

    def close(self) -> None:
        """Stop the worker (after parking: the rig is at rest before the cueing stops).  Idempotent."""
        if self.worker is not None:
            self.worker.close()
            if self.off is not None:
                self._worker_summary = self.off.summary()
