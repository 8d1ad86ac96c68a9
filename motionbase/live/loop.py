"""The live motion driver: telemetry in, safe setpoints out, at a fixed rate, for any kind of rig.

::

    source.poll ─→ stage.tick ─────────────────────────→ stage.output ─→ sinks.write
    (telemetry,    (the rig's own chain: cueing, IK or      (lengths, or      (UDP, serial, file)
     bounded)       the angle mapping, then the safety       a PID's signals)
                    stage on the time that really passed)    ↑ feedback.poll / feedback.check

Every kind of rig is driven through a :class:`RigStage`: the Stewart platform by
:class:`motionbase.live.stewart_stage.StewartStage` (cueing → IK → safety), paper 001's rotary rig by
:mod:`motionbase.live.rotary_stage`.  The stage's safety stage (:mod:`motionbase.live.safety`) alone decides
what reaches the rig: nothing that arrives can command it outside its stroke, velocity or acceleration
limits.  The driver soft-starts from park, fades to neutral when telemetry stops for longer than the
timeout, holds (or fades) while the simulator is paused, and parks on exit, on Ctrl-C and on an error.

**Timing.** Tick ``k`` is due at ``start + k·dt`` (one grid, no drift). After a tick the next deadline is
the first grid point at least half a period after the tick's start and not before its end: the grid
points in between are skipped (counted in ``missed_ticks``), never fired back to back to catch up, so the
setpoints never reach the board faster than once every half period. A tick that starts more than half a
period after its deadline is counted in ``late_ticks``. The stage's safety step is given ``h``, the time
that really passed since the previous output (the safety model clamps it to its ``max_dt``), not the
nominal period: velocity and acceleration are limited in wall-clock time, whatever the scheduling does.
The wait before a deadline sleeps, then spins through the last millisecond
(:data:`motionbase.live.timing.SPIN_S`; 0.2 ms under ``--priority``, where Linux throttles a real-time
thread that never sleeps). Python's cyclic garbage collector is frozen for the loop
(``gc.freeze``): everything built before the first tick (the models, compiled kernels, imported modules:
about 260 000 objects for a Stewart rig) is never scanned again, so a collection during the loop looks
only at the few objects the loop itself made; a full collection of the whole process takes about 200 ms,
two hundred stalled ticks.

**Telemetry.**  A sample counts only if it is plausible (:mod:`motionbase.live.telemetry.plausibility`);
telemetry is *good* while the last good sample is younger than the safety model's ``telemetry_timeout``
at the end of the poll, so a flood of garbage (or a poll that took long) makes the rig fade.  Receiving is
bounded per poll by the receiver (:class:`~motionbase.live.telemetry.udp.UdpReceiver`).

**Stopping.**  The first SIGINT/SIGTERM parks (exit reason ``interrupted``); a second one aborts the
park: the safety stage's e-stop brakes every actuator at its full deceleration and holds, the loop says so
through ``on_event`` and ends once the rig is at rest, at most the longest ``v_max/a_max`` plus two
``max_dt`` and :data:`ESTOP_EXTRA_TICKS` ticks later (exit reason :data:`ESTOP_REASON`).  Position
feedback (:class:`~motionbase.live.feedback.FeedbackMonitor`) parks the rig on "feedback lost" and e-stops
it on any other fault, each counted.

**Statistics** (:class:`DriveStats`) are bounded: streaming quantiles in a fixed histogram
(:mod:`motionbase.live.loop_stats`), so ``to_dict()`` and the live display cost the same at hour 10 as at
second 10.
"""

from __future__ import annotations

import gc
import math
import signal
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from motionbase import io
from motionbase.errors import ConfigError
from motionbase.live import safety as sf
from motionbase.live.loop_stats import StreamingStat
from motionbase.live.sinks import ActuatorRange, Sink, SinkGroup
from motionbase.live.sources import LiveSource
from motionbase.live.telemetry import plausibility
from motionbase.live.telemetry.plausibility import plausible
from motionbase.live.telemetry.sample import TelemetrySample
from motionbase.live.timing import LOOP_CLOCK, loop_spin_s, reduce_timer_slack, sleep_until

__all__ = [
    "ESTOP_REASON",
    "InterruptedBeforeStart",
    "DriveStats",
    "RigStage",
    "drive",
    "write_stats",
]

#: Loop rates accepted, Hz.  Below 60 Hz the setpoint steps of a 0.6 m/s actuator exceed 10 mm and
#: are felt as a judder; above 1 kHz the 1 ms budget of a tick is spent in scheduling jitter, not work.
MIN_RATE_HZ, MAX_RATE_HZ = 60.0, 1000.0
#: How often ``on_tick`` (the live display) is called, s: twice a second reads smoothly and costs
#: nothing at any loop rate.
DISPLAY_INTERVAL_S = 0.5
#: Ticks the safety stage must report "parked" before the loop ends: the second confirms that the
#: parked setpoint has been written to the sink at least once after the stage reached it.
PARKED_TICKS_TO_STOP = 2
#: The next deadline is the first grid point at least this fraction of a period after a tick's start.
MIN_GAP_PERIODS = 0.5
#: A tick starting more than this fraction of a period after its deadline is late.
LATE_PERIODS = 0.5
#: Ticks with unchanged setpoints that mean "at rest" after an e-stop, and extra ticks of the e-stop bound.
AT_REST_TICKS, ESTOP_EXTRA_TICKS = 2, 5
#: ``exit_reason`` when a second interrupt aborted the park.
ESTOP_REASON = "interrupted twice: park aborted, e-stop (braked to a hold)"
#: ``exit_reason`` of a park and of an e-stop commanded from the dashboard (``monitor``).
MONITOR_PARK_REASON, MONITOR_ESTOP_REASON = "dashboard: park", "dashboard: e-stop"


@runtime_checkable
class RigStage(Protocol):
    """What the loop drives each tick: one kind of rig's chain from vehicle input to setpoints.

    ``n`` setpoints (6 lengths, or 3 angles) with the limits ``safety_model``; ``output_range`` is what
    frame sinks map to counts (lengths, angles, or 0..255 signals); ``record_columns`` the file sink's
    columns after ``t``.  Implemented by :class:`~motionbase.live.stewart_stage.StewartStage` and the
    rotary stage (:mod:`motionbase.live.rotary_stage`).
    """

    n: int
    safety_model: sf.SafetyModel
    output_range: ActuatorRange
    record_columns: list[str]

    def warm_up(self) -> None:
        """Compile everything (start any worker) before the first deadline."""
        ...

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
        """Desired setpoints from the vehicle input, then the safety stage over ``h`` (s, the time since the
        previous output); the SAFE setpoints.  ``sample is None`` with ``telemetry_ok`` holds the last one."""
        ...

    def output(self, now: float, safe: np.ndarray, h: float, measured: np.ndarray | None) -> np.ndarray:
        """What frame sinks get (Stewart: the safe lengths; rotary: the PID's 8-bit signals)."""
        ...

    def record(self, safe: np.ndarray, out: np.ndarray) -> np.ndarray:
        """A file-sink row (``len(record_columns)`` values)."""
        ...

    def summary(self) -> dict:
        """Stage counters for ``--stats``."""
        ...

    def close(self) -> None: ...


def _counter(name: str) -> property:
    return property(lambda self: self.stage.get(name), doc=f"The stage's ``{name}`` (Stewart stages).")


@dataclass
class DriveStats:
    """Statistics of one run of the loop, in memory that does not grow with the run (:meth:`to_dict`)."""

    rate_hz: float
    ticks: int = 0
    late_ticks: int = 0
    missed_ticks: int = 0
    periods: StreamingStat = field(default_factory=StreamingStat)  # s, tick start to tick start
    jitter: StreamingStat = field(default_factory=StreamingStat)  # s, |period − 1/rate|
    lateness: StreamingStat = field(default_factory=StreamingStat)  # s, tick start − its deadline
    work: StreamingStat = field(default_factory=StreamingStat)  # s, tick start → outputs written
    latencies: StreamingStat = field(default_factory=StreamingStat)  # s, packet received → output written
    samples_used: int = 0
    implausible: int = 0
    implausible_reasons: dict = field(default_factory=dict)
    modes: dict = field(default_factory=dict)
    flags: dict = field(default_factory=dict)
    source: dict = field(default_factory=dict)
    stage: dict = field(default_factory=dict)
    feedback: dict = field(default_factory=dict)
    feedback_faults: dict = field(default_factory=dict)
    exit_reason: str = ""
    parked: bool = False
    estopped: bool = False
    clock_start: float = math.nan  # the loop's clock at tick 0 (a file sink's t is relative to it), s

    cueing_path = _counter("cueing_path")
    cueing_fallbacks = _counter("cueing_fallbacks")
    cueing_worker = _counter("cueing_worker")
    washout_resets = _counter("washout_resets")

    def to_dict(self) -> dict:
        """JSON-ready; its cost does not depend on how long the loop ran."""
        jit = self.jitter.summary(1e6)
        lat = self.latencies.summary(1e3)
        return {
            "rate_hz": self.rate_hz,
            "clock_start_s": self.clock_start,
            "ticks": self.ticks,
            "late_ticks": self.late_ticks,
            "missed_ticks": self.missed_ticks,
            "loop_period_ms": self.periods.summary(1e3),
            "loop_jitter_us": jit,
            "deadline_lateness_us": self.lateness.summary(1e6),
            "tick_work_us": self.work.summary(1e6),
            "packet_to_output_latency_ms": lat,
            "samples_used": self.samples_used,
            "implausible": self.implausible,
            "implausible_reasons": dict(self.implausible_reasons),
            "washout_resets": self.stage.get("washout_resets", 0),
            "packets": self.source,
            "dropped": self.source.get("stale", 0),
            "late": self.source.get("out_of_order", 0),
            "malformed": self.source.get("malformed", 0),
            "modes": self.modes,
            "safety_flags": self.flags,
            "exit_reason": self.exit_reason,
            "parked": self.parked,
            "estopped": self.estopped,
            "feedback": self.feedback or None,
            "feedback_faults": dict(self.feedback_faults),
            "stage": self.stage,
            "cueing_path": self.stage.get("cueing_path"),
            "cueing_fallbacks": self.stage.get("cueing_fallbacks", 0),
            "cueing_worker": self.stage.get("cueing_worker"),
        }


class _Interrupt:
    """Count SIGINT/SIGTERM in a flag the loop checks: the first parks the rig, the second e-stops it."""

    def __init__(self):
        self.count = 0
        self.previous = {}

    def __enter__(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self.previous[sig] = signal.signal(sig, self._handler)
            except ValueError:  # not the main thread
                pass
        return self

    def _handler(self, signum, frame):
        self.count += 1

    @property
    def requested(self) -> bool:
        return self.count > 0

    def __exit__(self, *exc):
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
        return False


class InterruptedBeforeStart(KeyboardInterrupt):
    """Ctrl-C while the stage warmed up or the sinks opened: the loop never ran, nothing was commanded."""


def _estop_bound(model: sf.SafetyModel, dt: float) -> float:
    """Longest time from an e-stop to rest, s: braking from full speed, two ``max_dt``, a few ticks."""
    return float(np.max(model.max_velocity / model.max_acceleration)) + 2.0 * model.max_dt + ESTOP_EXTRA_TICKS * dt


def drive(
    stage: RigStage,
    source: LiveSource,
    sinks: Sink | Sequence[Sink] | None = None,
    *,
    rate_hz: float = 500.0,
    duration_s: float | None = None,
    feedback: Any = None,
    stop_when_source_ends: bool = True,
    on_tick: Callable[[DriveStats, float], None] | None = None,
    on_event: Callable[[str], None] | None = None,
    clock: Callable[[], float] = LOOP_CLOCK,
    monitor: Any = None,
) -> DriveStats:
    """Run the fixed-rate loop until ``duration_s``, the end of a replay, Ctrl-C or a fault; then park.

    Parameters
    ----------
    stage : RigStage
        The rig's chain (:class:`~motionbase.live.stewart_stage.StewartStage`, the rotary stage).
    source : LiveSource
    sinks : a Sink (one, or a group from :func:`motionbase.live.sinks.open_sinks`), or a list of them.
    rate_hz : loop rate, :data:`MIN_RATE_HZ` to :data:`MAX_RATE_HZ`.
    duration_s : wall time of live motion before parking (None: until the source ends or Ctrl-C).
    feedback : a :class:`~motionbase.live.feedback.FeedbackMonitor` (or None): its measurements go to
        ``stage.output``; "feedback lost" parks, any other fault e-stops (counted in ``feedback_faults``).
    on_tick : optional callable(stats, tick_time) called about twice a second (live display).
    on_event : optional callable(message) told what the loop decided (a second interrupt, a fault).
    clock : the loop's clock (s).
    monitor : optional live dashboard (:class:`~motionbase.live.dashboard.snapshot.SnapshotWriter`): each tick
        ``monitor.poll()`` (two reads of shared memory) may return a command -- ``"pause"``/``"resume"`` (the
        stage is ticked as paused: the safety stage HOLDs, and still fades when telemetry stops), ``"park"``
        (exit reason :data:`MONITOR_PARK_REASON`) or ``"estop"`` (as a second interrupt; exit reason
        :data:`MONITOR_ESTOP_REASON`); every ``monitor.interval_s`` of loop time, and once at the end,
        ``monitor.publish(...)`` writes a snapshot without waiting on anything.

    Returns
    -------
    DriveStats
        With the stage's summary in ``stage`` (a Stewart stage: ``cueing_path``, ``cueing_worker``, ...).

    Raises
    ------
    ConfigError
        ``rate_hz`` or ``duration_s`` out of range.
    Exception
        An error in the loop (the source, the stage) is raised after the rig has parked.
    """
    if not MIN_RATE_HZ <= rate_hz <= MAX_RATE_HZ:
        raise ConfigError(f"rate_hz: must be between {MIN_RATE_HZ:g} and {MAX_RATE_HZ:g} Hz, got {rate_hz:g}")
    if duration_s is not None and not duration_s > 0:
        raise ConfigError(f"duration_s: must be positive, got {duration_s:g}")
    sink: Sink = SinkGroup(sinks) if isinstance(sinks, (list, tuple)) else sinks
    timeout = stage.safety_model.telemetry_timeout
    stats = DriveStats(rate_hz=rate_hz)
    failure: BaseException | None = None
    reduce_timer_slack()
    try:
        try:
            stage.warm_up()
            if feedback is not None:
                feedback.warm_up()
            stats.stage = stage.summary()
            sink.open()
            gc.collect()
            gc.freeze()  # see "Timing" in the module docstring
        except KeyboardInterrupt:
            sink.close()
            raise InterruptedBeforeStart() from None
        try:
            with _Interrupt() as interrupt:
                failure = _run(stage, source, sink, feedback, stats, interrupt, rate_hz, duration_s, timeout,
                               stop_when_source_ends, on_tick, on_event, clock, monitor)  # fmt: skip
        finally:
            try:
                stats.source = dict(source.stats)
                source.close()
            finally:
                try:
                    if feedback is not None:
                        stats.feedback = feedback.stats()
                        feedback.close()
                finally:
                    end_run = getattr(sink, "end_run", None)  # a file sink's end marker: the run ended here
                    if end_run is not None:
                        end_run(parked=stats.parked, ticks=stats.ticks)
                    sink.close()
    finally:
        gc.unfreeze()
        stage.close()  # after parking: the rig is at rest before a cueing worker stops
        stats.stage = stage.summary()
    if failure is not None:
        raise failure
    return stats


def _run(stage, source, sink, feedback, stats, interrupt, rate_hz, duration_s, timeout, stop_when_source_ends,
         on_tick, on_event, clock, monitor=None) -> BaseException | None:  # fmt: skip
    """The loop itself (see the module docstring); returns the error that made it park, if any."""
    dt = 1.0 / rate_hz
    gap, late_after = MIN_GAP_PERIODS * dt, LATE_PERIODS * dt
    spin = loop_spin_s()  # a real-time loop must sleep through most of each period
    model = stage.safety_model
    last: TelemetrySample | None = None
    last_rx = -math.inf
    park_requested = estop = False
    estop_until = math.inf
    parked_ticks = at_rest_ticks = 0
    failure: BaseException | None = None
    previous_safe: np.ndarray | None = None
    active_fault: str | None = None
    tell = on_event or (lambda message: None)
    start = stats.clock_start = clock()
    k, deadline = 0, start
    prev = None
    next_report = start + DISPLAY_INTERVAL_S
    held, next_publish = False, start  # the dashboard's pause; its next snapshot
    while True:
        now = clock()
        lateness = now - deadline
        stats.lateness.add(lateness)
        if lateness > late_after:
            stats.late_ticks += 1
        if prev is None:
            h = dt
        else:
            h = now - prev
            stats.periods.add(h)
            stats.jitter.add(abs(h - dt))
        prev = now
        sample, telemetry_ok, paused = None, False, False
        if failure is None:
            try:
                sample = source.poll(now)
                if sample is not None and not plausible(sample):
                    stats.implausible += 1
                    why = (plausibility.reason(sample) or "implausible").split(" ", 1)[0]
                    stats.implausible_reasons[why] = stats.implausible_reasons.get(why, 0) + 1
                    sample = None
                if sample is not None:
                    last, last_rx = sample, sample.received_at
                    stats.samples_used += 1
                # Judged after the poll: a poll that took long, or one that found only garbage, ages the telemetry.
                telemetry_ok = last is not None and (clock() - last_rx) <= timeout
                paused = bool(last.paused) if telemetry_ok and last.paused is not None else False
            except Exception as err:  # noqa: BLE001 - anything upstream: park first, re-raise after
                failure, sample = err, None
                stats.exit_reason, park_requested = f"error: {err}", True
        if interrupt.count >= 2 and not estop:
            estop, estop_until = True, now + _estop_bound(model, dt)
            stats.exit_reason, stats.estopped = ESTOP_REASON, True
            tell("second interrupt: park aborted; e-stop: braking every actuator at its limit to a hold")
        command = None if monitor is None else monitor.poll()
        if command == "estop" and not estop:
            estop, estop_until = True, now + _estop_bound(model, dt)
            stats.exit_reason, stats.estopped = MONITOR_ESTOP_REASON, True
            tell("dashboard: e-stop: braking every actuator at its limit to a hold")
        elif command == "park" and not (park_requested or estop):
            stats.exit_reason, park_requested = MONITOR_PARK_REASON, True
            tell("dashboard: parking")
        elif command in ("pause", "resume"):
            held = command == "pause"  # a pause, not a stop: the safety stage still fades on lost telemetry
        if not park_requested and not estop:
            reason = _stop_reason(interrupt, duration_s, now - start, source, stop_when_source_ends)
            if reason:
                stats.exit_reason, park_requested = reason, True
        try:
            safe, status = stage.tick(now, h, sample, telemetry_ok, paused or held, park_requested, estop, False)
        except Exception as err:  # noqa: BLE001 - a failing stage: park through its safety stage, re-raise after
            if failure is None:
                failure = err
                stats.exit_reason = f"error: {err}"
            park_requested = True
            safe, status = stage.tick(now, h, None, False, False, True, estop, False)
        measured = None if feedback is None else feedback.poll(now)
        out = stage.output(now, safe, h, measured)
        _write(sink, now - start, out, stage, safe)
        if sample is not None:
            stats.latencies.add(clock() - sample.received_at)
        if feedback is not None:
            fault = feedback.check(now, safe, h)
            if fault is not None and fault != active_fault:  # counted once per onset
                stats.feedback_faults[fault] = stats.feedback_faults.get(fault, 0) + 1
            active_fault = fault
            if fault is not None:
                if fault == "feedback lost" and not (park_requested or estop):
                    park_requested, stats.exit_reason = True, f"feedback: {fault}"
                    tell(f"feedback: {fault}: parking")
                elif fault != "feedback lost" and not estop:
                    estop, estop_until, stats.estopped = True, now + _estop_bound(model, dt), True
                    stats.exit_reason = f"feedback: {fault}: e-stop"
                    tell(f"feedback: {fault}: e-stop: braking every actuator at its limit to a hold")
        stats.ticks += 1
        mode = status.mode_name
        stats.modes[mode] = stats.modes.get(mode, 0) + 1
        for flag in status.flag_names:
            stats.flags[flag] = stats.flags.get(flag, 0) + 1
        if monitor is not None and now >= next_publish:
            next_publish = now + monitor.interval_s
            monitor.publish(now - start, now, stats, status, safe, source, last_rx, held)
        if estop:
            still = previous_safe is not None and np.array_equal(safe, previous_safe)
            at_rest_ticks = at_rest_ticks + 1 if still else 0
            if at_rest_ticks >= AT_REST_TICKS or now >= estop_until:
                break
        elif park_requested and status.parked:
            parked_ticks += 1
            if parked_ticks >= PARKED_TICKS_TO_STOP:
                stats.parked = True
                break
        previous_safe = safe.copy()
        if on_tick is not None and now >= next_report and failure is None:
            next_report = now + DISPLAY_INTERVAL_S
            stats.source = dict(source.stats)
            stats.stage = stage.summary()
            on_tick(stats, now - start)
        end = clock()
        stats.work.add(end - now)
        # The next deadline: the first grid point at least half a period after this tick began and not
        # before it ended -- so ticks never fire back to back to catch up, and a tick that merely woke a
        # little late keeps the grid (skipped grid points are counted as missed ticks).
        k_next = max(k + 1, math.ceil((max(now + gap, end) - start) / dt))
        stats.missed_ticks += k_next - k - 1
        k = k_next
        deadline = start + k * dt
        sleep_until(deadline, clock, spin)
    if monitor is not None:  # the last snapshot: the final setpoints and the exit reason
        monitor.publish(now - start, now, stats, status, safe, source, last_rx, held, ended=True)
    return failure


def _write(sink: Sink, t: float, out: np.ndarray, stage: RigStage, safe: np.ndarray) -> None:
    """One tick to the sinks: frame sinks get ``out``; a sink taking records (file) gets ``stage.record``."""
    write_record = getattr(sink, "write_record", None)
    if write_record is None:
        sink.write(t, out)
    else:
        write_record(t, out, stage.record(safe, out))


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
