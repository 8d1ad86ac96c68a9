"""The safety stage: the last block before the actuators, and the only one trusted.

Whatever reaches it — NaN, ±Inf, a jump of 1e9 m, a stale or out-of-order
command — :func:`step` turns it into actuator lengths that

- stay inside the stroke less a margin, ``lower ≤ l ≤ upper``;
- move no faster than ``max_velocity``: ``|l_k − l_{k−1}| / dt_k ≤ v_max``;
- accelerate no harder than ``max_acceleration``:
  ``|v_k − v_{k−1}| / dt_k ≤ a_max`` with ``v_k = (l_k − l_{k−1}) / dt_k``;

for every actuator, at every sample, whatever the mode.  It also sequences the
rig: a soft start from park to neutral, park on request, a fade to neutral when
telemetry stops and a soft ramp back when it resumes, hold or fade while the
simulator is paused, and a latching emergency stop.

Limits that never contradict each other
---------------------------------------
Obeying the acceleration limit must never force a stroke violation: an actuator
moving at speed ``v`` towards an end stop ``D`` away needs ``v²/(2 a_max)`` to
stop.  Each step therefore keeps the new velocity ``v'`` in the intersection of

    accel window   [v − a h, v + a h]
    speed window   [−v_max, v_max]
    brake windows  v' ≤ s(upper − l),  v' ≥ −s(l − lower),
                   s(D) = −a h + √((a h)² + 2 a D)

where ``s(D)`` is the largest speed from which, after this step of ``h``
(``l' = l + v' h``), braking at ``a`` still stops before the end stop:
``v' h + v'²/(2a) ≤ D``.  The intersection is never empty: if the previous
state satisfied the braking condition, ``v − a h`` (or 0) satisfies it again
(``l + v²/2a − a h²/2 ≤ upper``).  The continuous stopping distance ``v²/(2a)``
bounds the discrete one for *any* later step lengths (braking at ``a``, the
positions are a right Riemann sum of a decreasing speed), so a varying ``dt``
cannot break it.

Inside that set the stage steers towards a target with the same law
(``v' = v_t + sign(d) max(s(|d|), min(|d|/h, a h))``, ``d`` the error to the
target moved back by its own velocity ``v_t``): a time-optimal approach that
lands exactly on a fixed target once one step suffices and does not overshoot
a target it can still stop for.  The law is only a wish; the windows above are
the guarantee, whatever the target does.

Modes and the target
--------------------
The target is always continuous: every transition starts a smoothstep blend
``target = anchor + S(τ/T) (goal − anchor)``, ``S(x) = 3x² − 2x³``, from the
target at the moment of the transition (the anchor) to the mode's goal.

===========  ==========================  =====================  ========================
mode         goal                        blend time             leaves when
===========  ==========================  =====================  ========================
PARKED       park                        ``park_time``          park request released
STARTING     neutral                     ``start_time``         blend done → RUNNING
RUNNING      the command (last good)     ``ramp_time``          telemetry lost → FADING;
                                                                paused → HOLDING/FADING
HOLDING      the target when paused      —                      unpaused and good → RUNNING
FADING       neutral                     ``fade_time``          good and unpaused → RUNNING
PARKING      park                        ``park_time``          at park, at rest → PARKED
ESTOP        stop: brake at a_max, hold  —                      ``reset`` (estop released)
                                                                → STARTING from there
===========  ==========================  =====================  ========================

``estop`` overrides everything and latches; ``request_park`` overrides all but
the e-stop.  A command is *good* when ``telemetry_ok`` is set and all its
values are finite; a good command is clamped to the stroke and remembered,
anything else is ignored and the last good one is used.  Telemetry is *lost*
once no good command came for longer than ``telemetry_timeout``.

Timing guarantee: after telemetry is lost, the fade begins with the first step
past ``telemetry_timeout`` and the target reaches neutral ``fade_time`` later;
the actuators are at neutral (to 1e-9 m) no later than
:attr:`SafetyModel.settle_time` after that — the time to stop from full speed
plus a rest-to-rest move over the whole range.  Every blend stays within half
the velocity and acceleration limits (checked when the model is built), so in
practice the actuators follow it exactly and arrive with the target.  The same
holds for a soft start (``start_time``) and parking (``park_time``).

State and status
----------------
The state is one float64 array (:func:`initial_state`): lengths, velocities, last
good command, blend anchor, previous target (each ``n``), then mode, blend
time, time since the last good command, last ``dt``.  A non-finite or
non-positive ``dt`` is replaced by the previous one, and ``dt`` above
``max_dt`` by ``max_dt`` (both flagged).  The kernel is compiled with numba;
:func:`run` applies it over a series and equals :func:`step` sample by sample.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from motionbase.errors import ConfigError, DataError

# The move times are shared with the rig loader, which refuses a rig whose soft start or park would take too long.
from motionbase.platform.workspace import rest_to_rest_time, smooth_move_time

if TYPE_CHECKING:  # annotations only: the safety stage does not import the rig descriptions
    from motionbase.platform.rig import StewartRig
    from motionbase.rotary.rig import RotaryRig

# Modes.
PARKED, STARTING, RUNNING, HOLDING, FADING, PARKING, ESTOP = range(7)
MODE_NAMES = ("parked", "starting", "running", "holding", "fading", "parking", "estop")

# Status flags (bit mask).
STROKE_CLAMPED = 1  #: the command lay outside the stroke and was clamped
NONFINITE_INPUT = 2  #: the command had a NaN or infinite value and was ignored
VELOCITY_LIMITED = 4  #: an actuator was held to max_velocity
ACCEL_LIMITED = 8  #: an actuator was held to max_acceleration
ENDSTOP_BRAKING = 16  #: an actuator was braking for an end stop
TELEMETRY_LOST = 32  #: no good command for longer than telemetry_timeout
BAD_DT = 64  #: dt was non-finite, non-positive or above max_dt
FLAG_NAMES = {
    STROKE_CLAMPED: "stroke_clamped",
    NONFINITE_INPUT: "nonfinite_input",
    VELOCITY_LIMITED: "velocity_limited",
    ACCEL_LIMITED: "accel_limited",
    ENDSTOP_BRAKING: "endstop_braking",
    TELEMETRY_LOST: "telemetry_lost",
    BAD_DT: "bad_dt",
}

#: A parked rig is within this of the park lengths (m) and slower than this (m/s).
PARK_TOLERANCE = 1e-9
PAUSE_ACTIONS = ("hold", "fade")

# Table rows and parameter slots of the compiled kernel.
_LO, _HI, _NEUTRAL, _PARK, _VMAX, _AMAX = range(6)
_P_START, _P_RAMP, _P_FADE, _P_PARK, _P_TIMEOUT, _P_PAUSE_FADE, _P_MAX_DT = range(7)
_N_SCALARS = 4  # mode, tau, since_ok, last_dt


class SafetyStatus(NamedTuple):
    """What a step did: the mode it ended in and the flags it raised."""

    mode: int
    flags: int

    @property
    def mode_name(self) -> str:
        return MODE_NAMES[self.mode]

    @property
    def parked(self) -> bool:
        return self.mode == PARKED

    @property
    def estopped(self) -> bool:
        return self.mode == ESTOP

    @property
    def flag_names(self) -> tuple[str, ...]:
        return tuple(name for bit, name in FLAG_NAMES.items() if self.flags & bit)


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


@dataclass(frozen=True, eq=False)
class SafetyModel:
    """Limits and sequencing of the safety stage (immutable; SI units).

    Parameters
    ----------
    lower, upper : (n,) m
        Allowed actuator range (the stroke less the margin).
    neutral : (n,) m
        Where the rig rests between motions and fades to.
    park : (n,) m
        Where it starts from and parks at (default ``lower``).
    max_velocity, max_acceleration : (n,) m/s, m/s²
    start_time, ramp_time, fade_time, park_time : float, s
        Blend times of the soft start (park → neutral), the ramp into live
        motion, the fade to neutral, and parking.  Each must allow a smoothstep
        over its largest distance within half the velocity and acceleration
        limits; ``None`` picks that shortest time, rounded up to 0.1 s (at least 0.5 s).
    telemetry_timeout : float, s
        Time without a good command before fading to neutral.
    pause_action : ``"hold"`` or ``"fade"``
        What to do while the simulator is paused.
    max_dt : float, s
        Longest step honoured; a longer ``dt`` (a stalled loop) counts as ``max_dt``.

    Raises
    ------
    ConfigError
        Wrong shapes, non-finite values, neutral or park outside the range,
        non-positive limits, or a blend time too short for the limits.
    """

    lower: np.ndarray
    upper: np.ndarray
    neutral: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    park: np.ndarray | None = None
    start_time: float | None = None
    ramp_time: float | None = None
    fade_time: float | None = None
    park_time: float | None = None
    telemetry_timeout: float = 0.5
    pause_action: str = "hold"
    # Longest tick the stage integrates as one step, s: a loop stalled longer than this is treated as
    # stalled (the braking window assumes at most this much travel between two ticks at 20 Hz or faster).
    max_dt: float = 0.05
    table: np.ndarray = field(init=False, repr=False)
    params: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        lower = self._vector("lower", self.lower, None)
        n = lower.shape[0]
        upper = self._vector("upper", self.upper, n)
        neutral = self._vector("neutral", self.neutral, n)
        vmax = self._vector("max_velocity", self.max_velocity, n)
        amax = self._vector("max_acceleration", self.max_acceleration, n)
        park = lower.copy() if self.park is None else self._vector("park", self.park, n)
        for j in range(n):
            if not lower[j] < upper[j]:
                raise ConfigError(
                    f"safety: lower ({lower[j]:g} m) must be below upper ({upper[j]:g} m) for actuator {j + 1}"
                )
        for name, arr in (("neutral", neutral), ("park", park)):
            bad = np.flatnonzero((arr < lower) | (arr > upper))
            if bad.size:
                j = int(bad[0])
                raise ConfigError(
                    f"safety: {name} ({arr[j]:g} m) of actuator {j + 1} is outside [{lower[j]:g}, {upper[j]:g}] m"
                )
        for name, arr in (("max_velocity", vmax), ("max_acceleration", amax)):
            if np.any(arr <= 0):
                raise ConfigError(f"safety: {name} must be positive for every actuator")
        for name in ("telemetry_timeout", "max_dt"):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value > 0):
                raise ConfigError(f"safety: {name} must be a positive number of seconds, got {value!r}")
        if self.pause_action not in PAUSE_ACTIONS:
            raise ConfigError(f"safety: pause_action must be 'hold' or 'fade', got {self.pause_action!r}")
        reach = np.maximum(neutral - lower, upper - neutral)  # neutral to the farthest point
        distances = {
            "start_time": np.abs(neutral - park),
            "ramp_time": reach,
            "fade_time": reach,
            "park_time": np.maximum(park - lower, upper - park),
        }
        for name, distance in distances.items():
            shortest = smooth_move_time(distance, vmax, amax)
            value = getattr(self, name)
            if value is None:
                value = max(0.5, math.ceil(shortest * 10.0 - 1e-9) / 10.0)
            elif not (_is_number(value) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"safety: {name} must be a non-negative number of seconds, got {value!r}")
            elif value < shortest - 1e-12:
                raise ConfigError(
                    f"safety: {name} = {value:g} s is too short for these limits: a smooth move over "
                    f"{float(np.max(distance)):.4g} m within half of max_velocity and max_acceleration "
                    f"takes at least {shortest:.3g} s"
                )
            object.__setattr__(self, name, float(value))
        for name, arr in (
            ("lower", lower),
            ("upper", upper),
            ("neutral", neutral),
            ("park", park),
            ("max_velocity", vmax),
            ("max_acceleration", amax),
        ):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "telemetry_timeout", float(self.telemetry_timeout))
        object.__setattr__(self, "max_dt", float(self.max_dt))
        table = np.ascontiguousarray(np.stack([lower, upper, neutral, park, vmax, amax]))
        params = np.array(
            [
                self.start_time,
                self.ramp_time,
                self.fade_time,
                self.park_time,
                self.telemetry_timeout,
                1.0 if self.pause_action == "fade" else 0.0,
                self.max_dt,
            ]
        )
        table.setflags(write=False)
        params.setflags(write=False)
        object.__setattr__(self, "table", table)
        object.__setattr__(self, "params", params)

    @staticmethod
    def _vector(name: str, value, n: int | None) -> np.ndarray:
        arr = np.array(value, dtype=float)
        if arr.ndim == 0 and n is not None:
            arr = np.full(n, float(arr))
        if arr.ndim != 1 or arr.shape[0] < 1 or (n is not None and arr.shape[0] != n):
            want = "(n,)" if n is None else f"({n},)"
            raise ConfigError(f"safety: {name} must have shape {want}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ConfigError(f"safety: {name} has a non-finite value")
        return arr

    @property
    def n_actuators(self) -> int:
        return int(self.lower.shape[0])

    @property
    def settle_time(self) -> float:
        """Bound on the time from the target coming to rest to the actuators reaching it, s.

        Stopping from full speed (``v_max/a_max``), a time-optimal rest-to-rest
        move over the whole range, and two steps of ``max_dt`` for sampling.
        """
        vmax, amax = self.max_velocity, self.max_acceleration
        t = vmax / amax + rest_to_rest_time(self.upper - self.lower, vmax, amax) + 2.0 * self.max_dt
        return float(np.max(t))

    @classmethod
    def from_rig(
        cls, rig: StewartRig | RotaryRig, margin: float = 0.005, park: np.ndarray | None = None, **kwargs: Any
    ) -> SafetyModel:
        """The safety model of a rig description.

        Stewart rigs: actuator lengths, ``[min_length + margin, max_length −
        margin]`` (the default 5 mm keeps a clamped setpoint off the end stops,
        where a servo's overshoot would hit them), neutral at the rig's neutral lengths, limits from
        ``rig.limits``.  Rotary rigs (paper 001): axis angles, the same with
        ``min_angle``/``max_angle`` (margin in rad), neutral at zero.  Other
        parameters as for the constructor.
        """
        if not (_is_number(margin) and math.isfinite(margin) and margin >= 0):
            raise ConfigError(f"safety: margin must be a non-negative number, got {margin!r}")
        if getattr(rig, "kind", None) == "stewart":
            lim = rig.limits
            lo, hi = lim.min_length + margin, lim.max_length - margin
            neutral, vmax, amax = rig.neutral_lengths, lim.max_velocity, lim.max_acceleration
        elif getattr(rig, "kind", None) == "rotary":
            axes = rig.axes
            lo = np.array([a.min_angle for a in axes]) + margin
            hi = np.array([a.max_angle for a in axes]) - margin
            neutral = np.zeros(3)
            vmax = np.array([a.max_rate for a in axes])
            amax = np.array([a.max_acceleration for a in axes])
        else:
            raise ConfigError(f"safety: cannot build limits for {rig!r}; expected a Stewart or rotary rig")
        if np.any(lo >= hi):
            raise ConfigError(f"safety: margin {margin:g} leaves no stroke for at least one actuator")
        return cls(lower=lo, upper=hi, neutral=neutral, max_velocity=vmax, max_acceleration=amax, park=park, **kwargs)


# ----------------------------------------------------------------------------- kernel


@njit(cache=True)
def _smoothstep(x: float) -> float:
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


@njit(cache=True)
def _stop_speed(distance: float, a: float, h: float) -> float:
    """Largest speed towards a point ``distance`` ahead from which braking at ``a``
    after this step of ``h`` stops before it: ``v h + v²/(2a) ≤ distance``."""
    if distance <= 0.0:
        return 0.0
    ah = a * h
    return -ah + math.sqrt(ah * ah + 2.0 * a * distance)


@njit(cache=True)
def _approach_speed(distance: float, a: float, h: float) -> float:
    """Speed towards a target: the stopping law, or land on it when one step can stop there."""
    return max(_stop_speed(distance, a, h), min(distance / h, a * h))


@njit(cache=True)
def _step_kernel(
    table, params, state, cmd, dt, telemetry_ok, paused, request_park, estop, reset, new_state, out
) -> int:
    """One step into ``new_state`` and ``out``; returns ``mode | flags << 8``."""
    n = table.shape[1]
    L, V, GOOD, ANCHOR, TARGET, S = 0, n, 2 * n, 3 * n, 4 * n, 5 * n
    for i in range(state.shape[0]):
        new_state[i] = state[i]
    mode = int(state[S])
    tau = state[S + 1]
    since_ok = state[S + 2]
    h = dt
    flags = 0
    # 1. The step length.
    if not (h > 0.0 and h < math.inf):
        flags |= BAD_DT
        h = state[S + 3]
    if h > params[_P_MAX_DT]:
        flags |= BAD_DT
        h = params[_P_MAX_DT]
    # 2. The command.
    finite = True
    for j in range(n):
        if not math.isfinite(cmd[j]):
            finite = False
    if not finite:
        flags |= NONFINITE_INPUT
    good = telemetry_ok and finite
    if good:
        for j in range(n):
            c = cmd[j]
            if c < table[_LO, j]:
                c = table[_LO, j]
                flags |= STROKE_CLAMPED
            elif c > table[_HI, j]:
                c = table[_HI, j]
                flags |= STROKE_CLAMPED
            new_state[GOOD + j] = c
        since_ok = 0.0
    else:
        since_ok += h
    lost = since_ok > params[_P_TIMEOUT]
    if lost:
        flags |= TELEMETRY_LOST
    pause_fade = params[_P_PAUSE_FADE] > 0.5
    # 3. Mode transitions.
    new_mode = mode
    from_output = False
    if estop:
        new_mode = ESTOP
    elif mode == ESTOP:
        if reset:
            new_mode = STARTING
            from_output = True
    elif request_park:
        if mode != PARKING and mode != PARKED:
            new_mode = PARKING
    elif mode == PARKED or mode == PARKING:
        new_mode = STARTING
    elif mode == STARTING:
        if tau >= params[_P_START]:
            new_mode = RUNNING
    if new_mode == RUNNING or (new_mode == mode and (mode == RUNNING or mode == HOLDING or mode == FADING)):
        if new_mode == RUNNING:
            if lost or (paused and pause_fade):
                new_mode = FADING
            elif paused:
                new_mode = HOLDING
        elif new_mode == HOLDING:
            if lost:
                new_mode = FADING
            elif good and not paused:
                new_mode = RUNNING
        elif new_mode == FADING:
            if good and not paused:
                new_mode = RUNNING
    if new_mode != mode:
        tau = 0.0
        for j in range(n):
            new_state[ANCHOR + j] = state[L + j] if from_output else state[TARGET + j]
        mode = new_mode
    tau += h
    # 4. The target of this step.
    if mode == STARTING:
        duration, goal_row = params[_P_START], _NEUTRAL
    elif mode == RUNNING:
        duration, goal_row = params[_P_RAMP], -1
    elif mode == FADING:
        duration, goal_row = params[_P_FADE], _NEUTRAL
    elif mode == PARKING or mode == PARKED:
        duration, goal_row = params[_P_PARK], _PARK
    else:  # HOLDING (and ESTOP, which has no target)
        duration, goal_row = 0.0, -2
    s = _smoothstep(tau / duration) if duration > 0.0 else 1.0
    # 5. The limiter, actuator by actuator.
    at_park = True
    for j in range(n):
        lo, hi, vmax, amax = table[_LO, j], table[_HI, j], table[_VMAX, j], table[_AMAX, j]
        l0, v0 = state[L + j], state[V + j]
        if mode == ESTOP:
            v_want = 0.0
            target = 0.0
        else:
            anchor = new_state[ANCHOR + j]
            if goal_row == -1:
                goal = new_state[GOOD + j]
            elif goal_row == -2:
                goal = anchor
            else:
                goal = table[goal_row, j]
            target = anchor + s * (goal - anchor)
            v_target = (target - state[TARGET + j]) / h
            v_target = min(max(v_target, -vmax), vmax)
            d = target - v_target * h - l0
            v_want = v_target + (_approach_speed(d, amax, h) if d >= 0.0 else -_approach_speed(-d, amax, h))
        acc_lo, acc_hi = v0 - amax * h, v0 + amax * h
        brake_hi, brake_lo = _stop_speed(hi - l0, amax, h), -_stop_speed(l0 - lo, amax, h)
        v_lo = max(acc_lo, max(-vmax, brake_lo))
        v_hi = min(acc_hi, min(vmax, brake_hi))
        v1 = min(max(v_want, v_lo), v_hi)  # v_lo > v_hi only by rounding: the upper bound wins
        if v1 != v_want:
            bound = v_hi if v_want > v1 else v_lo
            if bound == acc_hi or bound == acc_lo:
                flags |= ACCEL_LIMITED
            if bound == vmax or bound == -vmax:
                flags |= VELOCITY_LIMITED
            if bound == brake_hi or bound == brake_lo:
                flags |= ENDSTOP_BRAKING
        l1 = min(max(l0 + v1 * h, lo), hi)
        v1 = (l1 - l0) / h
        new_state[L + j] = l1
        new_state[V + j] = v1
        new_state[TARGET + j] = l1 if mode == ESTOP else target
        out[j] = l1
        if abs(l1 - table[_PARK, j]) > PARK_TOLERANCE or abs(v1) > PARK_TOLERANCE:
            at_park = False
    if mode == PARKING and tau >= params[_P_PARK] and at_park:
        mode = PARKED
    new_state[S] = mode
    new_state[S + 1] = tau
    new_state[S + 2] = since_ok
    new_state[S + 3] = h
    return mode | (flags << 8)


#: The step kernel under its public name, for compiled callers outside this module (the live loop's fused tick,
#: :mod:`motionbase.live.classical_tick`): ``step_kernel(model.table, model.params, state, cmd, dt, telemetry_ok,
#: paused, request_park, estop, reset, new_state, out) -> mode | flags << 8``; allocates nothing.
step_kernel = _step_kernel


@njit(cache=True)
def _step(table, params, state, cmd, dt, telemetry_ok, paused, request_park, estop, reset):
    new_state = np.empty_like(state)
    out = np.empty(table.shape[1])
    code = _step_kernel(table, params, state, cmd, dt, telemetry_ok, paused, request_park, estop, reset, new_state, out)
    return new_state, out, code


@njit(cache=True)
def _run(table, params, state, cmds, dts, telemetry_ok, paused, request_park, estop, reset):
    count, n = cmds.shape
    out = np.empty((count, n))
    codes = np.empty(count, dtype=np.int64)
    current = state.copy()
    scratch = np.empty_like(state)
    row = np.empty(n)
    for k in range(count):
        codes[k] = _step_kernel(
            table,
            params,
            current,
            cmds[k],
            dts[k],
            telemetry_ok[k],
            paused[k],
            request_park[k],
            estop[k],
            reset[k],
            scratch,
            row,
        )
        current, scratch = scratch, current
        out[k] = row
    return current, out, codes


# ----------------------------------------------------------------------------- public API


def initial_state(
    model: SafetyModel, lengths: ArrayLike | None = None, velocities: ArrayLike | None = None, running: bool = False
) -> np.ndarray:
    """A state at ``lengths`` (default the park lengths).

    By default the rig is parked at rest: the first :func:`step` without
    ``request_park`` begins the soft start to neutral.  With ``running=True``
    the stage takes over a rig already in live motion at ``velocities`` (m/s,
    default 0), following the command from the first step.  Lengths are
    clipped into ``[lower, upper]`` and velocities to what can still stop
    before the end stops (``|v| ≤ v_max``, ``v²/(2 a_max)`` ≤ the distance ahead).
    """
    n = model.n_actuators
    l0 = model.park.copy() if lengths is None else np.array(lengths, dtype=float).reshape(-1)
    v0 = np.zeros(n) if velocities is None else np.array(velocities, dtype=float).reshape(-1)
    if l0.shape != (n,) or v0.shape != (n,) or not (np.all(np.isfinite(l0)) and np.all(np.isfinite(v0))):
        raise DataError(f"safety: initial lengths and velocities must be {n} finite values each")
    l0 = np.clip(l0, model.lower, model.upper)
    amax = model.max_acceleration
    v_up = np.minimum(model.max_velocity, np.sqrt(2.0 * amax * (model.upper - l0)))
    v_down = np.minimum(model.max_velocity, np.sqrt(2.0 * amax * (l0 - model.lower)))
    v0 = np.clip(v0, -v_down, v_up)
    state = np.zeros(5 * n + _N_SCALARS)
    state[0:n] = l0
    state[n : 2 * n] = v0
    state[2 * n : 3 * n] = l0 if running else model.neutral
    state[3 * n : 4 * n] = l0
    state[4 * n : 5 * n] = l0
    state[5 * n] = RUNNING if running else PARKED
    state[5 * n + 1] = model.ramp_time if running else 0.0  # a running blend is complete
    state[5 * n + 3] = model.max_dt
    return state


def state_lengths(model: SafetyModel, state: np.ndarray) -> np.ndarray:
    """Actuator lengths held in ``state``, m."""
    return state[: model.n_actuators].copy()


def state_velocities(model: SafetyModel, state: np.ndarray) -> np.ndarray:
    """Actuator velocities held in ``state`` (last ``Δl/dt``), m/s."""
    n = model.n_actuators
    return state[n : 2 * n].copy()


def step(
    model: SafetyModel,
    state: np.ndarray,
    commanded_lengths: ArrayLike,
    dt: float,
    telemetry_ok: bool = True,
    paused: bool = False,
    request_park: bool = False,
    estop: bool = False,
    reset: bool = False,
) -> tuple[np.ndarray, np.ndarray, SafetyStatus]:
    """One sample through the safety stage (pure: ``state`` is not modified).

    Parameters
    ----------
    model : SafetyModel
    state : ndarray
        From :func:`initial_state` or the previous step.
    commanded_lengths : (n,) m
        The requested actuator lengths; any values, NaN and Inf included.
    dt : float
        Time since the previous step, s.
    telemetry_ok : bool
        The command comes from fresh telemetry.
    paused : bool
        The simulator is paused.
    request_park : bool
        Drive to park (and stay there while set).
    estop : bool
        Emergency stop: brake at full deceleration and hold; latches.
    reset : bool
        Clear a latched e-stop (ignored while ``estop`` is set).

    Returns
    -------
    state : ndarray
        The new state.
    safe_lengths : (n,) ndarray, m
        Lengths to send to the actuators.
    status : SafetyStatus
    """
    cmd = np.array(commanded_lengths, dtype=np.float64)  # a private, writable copy: one compiled signature
    if cmd.shape != (model.n_actuators,):
        raise DataError(f"safety: commanded_lengths must have shape ({model.n_actuators},), got {cmd.shape}")
    if not state.flags.writeable:
        state = state.copy()
    new_state, out, code = _step(
        model.table,
        model.params,
        state,
        cmd,
        float(dt),
        bool(telemetry_ok),
        bool(paused),
        bool(request_park),
        bool(estop),
        bool(reset),
    )
    return new_state, out, SafetyStatus(code & 0xFF, code >> 8)


def _series(value, shape, dtype) -> np.ndarray:
    """A fresh, writable, contiguous array of ``shape`` (so the kernel compiles once)."""
    out = np.empty(shape, dtype=dtype)
    out[...] = value
    return out


def run(
    model: SafetyModel,
    state: np.ndarray,
    commanded_lengths: ArrayLike,
    dt: ArrayLike,
    telemetry_ok: ArrayLike = True,
    paused: ArrayLike = False,
    request_park: ArrayLike = False,
    estop: ArrayLike = False,
    reset: ArrayLike = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`step` over a whole series (flags and ``dt`` scalar or one per sample).

    Returns
    -------
    state : ndarray
        After the last sample.
    safe_lengths : (N, n) ndarray, m
    modes, flags : (N,) int arrays
    """
    shape = np.shape(commanded_lengths)
    if len(shape) != 2 or shape[1] != model.n_actuators:
        raise DataError(f"safety: commanded_lengths must have shape (N, {model.n_actuators}), got {shape}")
    count = shape[0]
    try:
        args = [_series(commanded_lengths, shape, np.float64), _series(dt, count, np.float64)]
        args += [_series(flag, count, np.bool_) for flag in (telemetry_ok, paused, request_park, estop, reset)]
    except ValueError as err:
        raise DataError(f"safety: dt and the flags must be scalars or one per sample: {err}") from None
    new_state, out, codes = _run(model.table, model.params, _series(state, np.shape(state), np.float64), *args)
    return new_state, out, codes & 0xFF, codes >> 8
