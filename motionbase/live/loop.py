"""The live motion driver: telemetry in, safe actuator setpoints out, at a fixed rate.

::

    source.poll ─→ cueing step ─→ actuator_lengths ─→ safety.step ─→ sink.write
    (telemetry)    (paper 000)     (inverse kinematics)  (limits)        (UDP, serial, file)

Every tick runs the same blocks as an offline run (:mod:`motionbase.cueing.algorithm`,
:mod:`motionbase.platform.kinematics`), one sample at a time, then the safety stage
(:mod:`motionbase.live.safety`), which alone decides what reaches the rig: nothing
that arrives can command it outside its stroke, velocity or acceleration limits.
The driver soft-starts from park, fades to neutral when telemetry stops for
longer than the timeout, holds (or fades) while the simulator is paused, and
parks on exit, on Ctrl-C and on an error in the loop.

A cueing algorithm whose step is too slow for a tick (:data:`OFF_LOOP_ALGORITHMS`: the MPC solves a
QP at every update) is stepped off the loop, in its own process at its model's ``update_rate``
(:mod:`motionbase.live.cueing_worker`): each tick the loop hands it the latest vehicle input and
evaluates the newest result under the held acceleration, without ever waiting for it; a worker that
dies, hangs or returns non-finite output makes the loop fall back (counted in
``DriveStats.cueing_fallbacks``) to holding the last good command and fading to neutral through the
safety stage, exactly as when telemetry stops.  Every other algorithm steps in the tick, as before.

Sources and sinks are named by URL-like strings: :mod:`motionbase.live.sources` lists the
sources (``fgnetfdm://``, ``xplane://``, ``xplane-data://``, ``replay:``, ``jsbsim:``),
:func:`motionbase.live.sinks.open_sink` the sinks (``udp://``, ``serial://``, ``file:``).
"""

from __future__ import annotations

import math
import signal
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from motionbase import io
from motionbase.cueing import algorithm as cueing_algorithm
from motionbase.errors import ConfigError
from motionbase.live import safety as sf
from motionbase.live.cueing_worker import CueingWorker, OffLoopCueing, held_motion, pose_at, rest_output
from motionbase.live.sinks import Sink
from motionbase.live.sources import LiveSource
from motionbase.live.telemetry.sample import TelemetrySample
from motionbase.live.timing import LOOP_CLOCK, sleep_until
from motionbase.motion import STANDARD_GRAVITY
from motionbase.platform.kinematics import actuator_lengths
from motionbase.platform.rig import StewartRig

__all__ = ["OFF_LOOP_ALGORITHMS", "DriveStats", "REST_INPUT", "drive", "off_loop_rate", "plausible", "write_stats"]

#: Telemetry beyond these bounds is physically implausible for any aircraft (a
#: corrupted packet that still decodes): it is dropped and counted, never fed
#: to the washout.
MAX_PLAUSIBLE_SPECIFIC_FORCE = 30 * STANDARD_GRAVITY  # m/s²
MAX_PLAUSIBLE_RATE = 20.0  # rad/s


def plausible(sample: TelemetrySample) -> bool:
    """Finite, and within :data:`MAX_PLAUSIBLE_SPECIFIC_FORCE` and :data:`MAX_PLAUSIBLE_RATE`."""
    f, w = sample.specific_force, sample.angular_velocity
    return bool(
        np.all(np.isfinite(f))
        and np.all(np.isfinite(w))
        and np.all(np.isfinite(sample.attitude))
        and np.max(np.abs(f)) <= MAX_PLAUSIBLE_SPECIFIC_FORCE
        and np.max(np.abs(w)) <= MAX_PLAUSIBLE_RATE
    )


#: Vehicle input while no telemetry is valid: at rest in 1 g, so the washout decays to neutral.
REST_INPUT = np.array([0.0, 0.0, -STANDARD_GRAVITY, 0.0, 0.0, 0.0])


# ----------------------------------------------------------------------------- the loop

#: Loop rates accepted, Hz.  Below 60 Hz the setpoint steps of a 0.6 m/s actuator exceed 10 mm and
#: are felt as a judder; above 1 kHz the 1 ms budget of a tick is spent in scheduling jitter, not work.
MIN_RATE_HZ, MAX_RATE_HZ = 60.0, 1000.0
#: How often ``on_tick`` (the live display) is called, s: twice a second reads smoothly and costs
#: nothing at any loop rate.
DISPLAY_INTERVAL_S = 0.5
#: Ticks the safety stage must report "parked" before the loop ends: the second confirms that the
#: parked setpoint has been written to the sink at least once after the stage reached it.
PARKED_TICKS_TO_STOP = 2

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


@dataclass
class DriveStats:
    """Per-run statistics of the fixed-rate loop (written as JSON by :meth:`to_dict`)."""

    rate_hz: float
    ticks: int = 0
    late_ticks: int = 0
    periods: list = field(default_factory=list)
    latencies: list = field(default_factory=list)
    samples_used: int = 0
    implausible: int = 0
    washout_resets: int = 0
    modes: dict = field(default_factory=dict)
    flags: dict = field(default_factory=dict)
    source: dict = field(default_factory=dict)
    exit_reason: str = ""
    parked: bool = False
    cueing_path: str = "loop"
    cueing_fallbacks: int = 0
    cueing_worker: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        period = 1.0 / self.rate_hz
        jitter = np.abs(np.asarray(self.periods) - period) if self.periods else np.zeros(1)
        lat = np.asarray(self.latencies) if self.latencies else np.full(1, np.nan)

        def pct(a, q, scale):
            v = float(np.percentile(a, q)) * scale
            return v if math.isfinite(v) else None

        return {
            "rate_hz": self.rate_hz,
            "ticks": self.ticks,
            "late_ticks": self.late_ticks,
            "loop_jitter_us": {"p50": pct(jitter, 50, 1e6), "p99": pct(jitter, 99, 1e6), "max": pct(jitter, 100, 1e6)},
            "packet_to_output_latency_ms": {
                "p50": pct(lat, 50, 1e3),
                "p99": pct(lat, 99, 1e3),
                "max": pct(lat, 100, 1e3),
            },
            "samples_used": self.samples_used,
            "implausible": self.implausible,
            "washout_resets": self.washout_resets,
            "packets": self.source,
            "dropped": self.source.get("stale", 0),
            "late": self.source.get("out_of_order", 0),
            "malformed": self.source.get("malformed", 0),
            "modes": self.modes,
            "safety_flags": self.flags,
            "exit_reason": self.exit_reason,
            "parked": self.parked,
            "cueing_path": self.cueing_path,
            "cueing_fallbacks": self.cueing_fallbacks,
            "cueing_worker": self.cueing_worker or None,
        }


class _Interrupt:
    """Turn SIGINT/SIGTERM into a flag the loop checks, so it can park the rig first."""

    def __init__(self):
        self.requested = False
        self.previous = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self.previous[sig] = signal.signal(sig, self._handler)
            except ValueError:  # not the main thread
                pass
        return self

    def _handler(self, signum, frame):
        self.requested = True

    def __exit__(self, *exc):
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
        return False


def drive(
    rig: StewartRig,
    cueing: Any,
    source: LiveSource,
    sink: Sink,
    *,
    rate_hz: float = 500.0,
    duration_s: float | None = None,
    safety_model: sf.SafetyModel | None = None,
    stop_when_source_ends: bool = True,
    on_tick: Callable[[DriveStats, float], None] | None = None,
    clock: Callable[[], float] = LOOP_CLOCK,
) -> DriveStats:
    """Run the fixed-rate loop until ``duration_s``, the end of a replay, or Ctrl-C; then park.

    Parameters
    ----------
    cueing : a cueing model of any registered algorithm (:func:`motionbase.cueing.algorithm.load_cueing`).
        One of :data:`OFF_LOOP_ALGORITHMS` is stepped by a worker process at its ``update_rate``
        (started, set up and warmed up before the first tick, stopped after parking); any other in the tick.
    rate_hz : loop rate, :data:`MIN_RATE_HZ` to :data:`MAX_RATE_HZ`.
    duration_s : wall time of live motion before parking (None: until the source ends or Ctrl-C).
    on_tick : optional callable(stats, tick_time) called about twice a second (live display).

    Returns
    -------
    DriveStats
        With ``cueing_path`` (``"loop"`` or ``"worker"``), and for the worker its summary
        (:meth:`motionbase.live.cueing_worker.OffLoopCueing.summary`) and ``cueing_fallbacks``.

    Raises
    ------
    ConfigError
        ``rate_hz`` or ``duration_s`` out of range, ``rate_hz`` below an off-loop model's ``update_rate``,
        or a model the worker could not set up.
    """
    if not MIN_RATE_HZ <= rate_hz <= MAX_RATE_HZ:
        raise ConfigError(f"rate_hz: must be between {MIN_RATE_HZ:g} and {MAX_RATE_HZ:g} Hz, got {rate_hz:g}")
    if duration_s is not None and not duration_s > 0:
        raise ConfigError(f"duration_s: must be positive, got {duration_s:g}")
    dt = 1.0 / rate_hz
    model = safety_model or sf.SafetyModel.from_rig(rig)
    timeout = model.telemetry_timeout
    cueing = cueing_algorithm.for_rig(cueing, rig)  # an algorithm that uses the rig's limits gets this rig's
    cue = cueing_algorithm.algorithm_of(cueing)  # resolved once, not per tick
    update_rate = off_loop_rate(cueing)
    if update_rate is not None and update_rate > rate_hz:
        raise ConfigError(
            f"rate_hz: must be at least the cueing's update_rate ({update_rate:g} Hz) for the {cue.name} "
            f"algorithm, got {rate_hz:g}"
        )
    stats = DriveStats(rate_hz=rate_hz)
    worker = None if update_rate is None else CueingWorker(cueing, rig, update_rate, REST_INPUT)
    off: OffLoopCueing | None = None
    try:
        if worker is None:
            wstate = cue.initial_state(cueing, dt)
            # Warm up every compiled kernel before the first deadline (the results are discarded).
            _, warm = cue.step(cueing, wstate, REST_INPUT, dt)
            warm_pose = warm.pose
        else:
            worker.start()  # blocks until the worker has set up and warmed up the model
            stats.cueing_path, stats.cueing_worker = "worker", {"pid": worker.pid, "update_rate_hz": update_rate}
            wstate = None
            warm_pose = pose_at(held_motion(rest_output(), 0.0), dt)  # the loop's share of the work, warmed up
        sstate = sf.initial_state(model)
        sf.step(model, sstate, actuator_lengths(rig, warm_pose)[0], dt)
        last: TelemetrySample | None = None
        last_rx = -math.inf
        vehicle_input = REST_INPUT.copy()
        park_requested = False
        parked_ticks = 0
        start = clock()
        next_tick = start
        prev = None
        next_report = start + DISPLAY_INTERVAL_S
        failure: BaseException | None = None
        commanded = model.neutral.copy()
        off = None if worker is None else OffLoopCueing(worker, start)
        sink.open()
        try:
            with _Interrupt() as interrupt:
                while True:
                    now = clock()
                    if prev is not None:
                        stats.periods.append(now - prev)
                    prev = now
                    fresh, telemetry_ok, paused, cueing_ok = False, False, False, True
                    if failure is None:
                        try:
                            sample = source.poll(now)
                            if sample is not None and not plausible(sample):
                                stats.implausible += 1
                                sample = None
                            fresh = sample is not None
                            if fresh:
                                last, last_rx = sample, sample.received_at
                                stats.samples_used += 1
                            telemetry_ok = last is not None and (now - last_rx) <= timeout
                            if telemetry_ok:
                                vehicle_input[:3] = last.specific_force
                                vehicle_input[3:] = last.angular_velocity
                            else:
                                vehicle_input[:] = REST_INPUT
                            paused = bool(last.paused) if telemetry_ok and last.paused is not None else False
                            if off is None:
                                wstate, platform = cue.step(cueing, wstate, vehicle_input, dt)
                                if not np.all(np.isfinite(platform.pose)):
                                    # Should not happen with plausible input; never let a poisoned filter state persist.
                                    stats.washout_resets += 1
                                    wstate = cue.initial_state(cueing, dt)
                                commanded = actuator_lengths(rig, platform.pose)[0]
                            else:
                                pose = off.sample(now, vehicle_input)  # None: the worker failed, fall back
                                cueing_ok = pose is not None
                                if cueing_ok:
                                    commanded = actuator_lengths(rig, pose)[0]
                        except Exception as err:  # noqa: BLE001 - anything upstream: park first, re-raise after
                            failure = err
                            stats.exit_reason, park_requested = f"error: {err}", True
                            telemetry_ok = False
                    if not park_requested:
                        reason = _stop_reason(interrupt, duration_s, now - start, source, stop_when_source_ends)
                        if reason:
                            stats.exit_reason, park_requested = reason, True
                    sstate, safe, status = sf.step(
                        model,
                        sstate,
                        commanded,
                        dt,
                        telemetry_ok=telemetry_ok
                        and cueing_ok,  # a failed worker: hold, then fade, as without telemetry
                        paused=paused,
                        request_park=park_requested,
                    )
                    sink.write(now - start, safe)
                    if fresh:
                        stats.latencies.append(clock() - sample.received_at)
                    stats.ticks += 1
                    mode = status.mode_name
                    stats.modes[mode] = stats.modes.get(mode, 0) + 1
                    for flag in status.flag_names:
                        stats.flags[flag] = stats.flags.get(flag, 0) + 1
                    if park_requested and status.parked:
                        parked_ticks += 1
                        if parked_ticks >= PARKED_TICKS_TO_STOP:
                            stats.parked = True
                            break
                    if on_tick is not None and now >= next_report and failure is None:
                        next_report = now + DISPLAY_INTERVAL_S
                        stats.source = dict(source.stats)
                        if off is not None:
                            stats.cueing_fallbacks = off.fallbacks
                        on_tick(stats, now - start)
                    next_tick += dt
                    if clock() > next_tick + dt:
                        stats.late_ticks += 1
                        next_tick = clock()  # fell behind: do not try to catch up in a burst
                    sleep_until(next_tick, clock)
        finally:
            try:
                stats.source = dict(source.stats)
                source.close()
            finally:
                sink.close()
    finally:
        if worker is not None:
            worker.close()  # after parking: the rig is at rest before the cueing stops
            if off is not None:
                stats.cueing_worker = off.summary()
                stats.cueing_fallbacks = off.fallbacks
    if failure is not None:
        raise failure
    return stats


def _stop_reason(interrupt, duration_s, elapsed, source, stop_when_source_ends) -> str:
    if interrupt.requested:
        return "interrupted"
    if duration_s is not None and elapsed >= duration_s:
        return "duration reached"
    if stop_when_source_ends and getattr(source, "finished", False):
        return "source ended"
    return ""


def write_stats(stats: DriveStats, path: str | Path, **context: object) -> dict:
    """Write the loop statistics as JSON (``"kind": "drive"``, the run's ``context`` such as
    ``rig``/``cueing``/``source``/``sink``, then :meth:`DriveStats.to_dict`); return them."""
    data = {"kind": "drive", **context, **stats.to_dict()}
    io.write_json(path, data)
    return data
