"""The live stage of paper 001's 3-DOF roll/pitch/yaw rig: attitude → safe angles → the rig's PID → 8-bit PWM.

Each tick of the live loop (:mod:`motionbase.live.loop`, the ``RigStage`` protocol)::

    telemetry ─→ AttitudeMapping ─→ safety.step ─→ 8-bit reference ─→ PID (every T_s) ─→ PWM bytes ─→ sink
    (attitude,    (gain, soft limit,   (angles: travel,   (ADC counts)      (paper 001 §III,   (held between
     body rates)   yaw washout)         rate, accel)                          per axis)          PID samples)
                                                          ↑ measured angle: the simulated rig (plant="sim")
                                                            or the rig's feedback (feedback=True)

Mapping (:class:`AttitudeMapping`)
----------------------------------
Paper 001 sends the helicopter's attitude to the rig: its driver "performs all scaling" (§III.A) and the
rig's roll, pitch and yaw follow the aircraft's, as :mod:`motionbase.rotary.manoeuvres` models it (one to
one, heading relative to the start, clipped to the travel).  Live, the same idea with three differences:

**Roll and pitch** are the aircraft's roll and pitch times a gain (default 1: one to one, as paper 001),
then a *soft limit* instead of the clip: with ``L`` the travel less ``margin`` on that side and the knee
``k = knee_fraction·L``::

    y = x                                   |x| ≤ k
    y = sign(x) (k + (L − k) tanh((|x| − k)/(L − k)))   beyond

It is the identity inside the knee (the paper's hover, hover→forward and hover→sideways manoeuvres stay
within ±20° and are mapped exactly as paper 001 maps them), continuous with its first two derivatives at
the knee (``tanh`` has slope 1 and no curvature at 0), strictly monotonic, and approaches ``L`` only as
``|x| → ∞``: a 45° bank gives 37.0° and a 60° bank 39.3° on the ±45° rig with the defaults, and no
input, however large, commands the end stops; the clip of the manoeuvres module would hold the rig on a
hard limit with a kink in the command, which the rate-limited rig (paper 001 Table 2) turns into a jolt.
Positive is the aircraft's convention (roll right wing down, pitch nose up), and the rig's angles are the
same axes (paper 001 eq. 2): a right roll rolls the rig right.

**Yaw** is a *washed-out heading change*.  The rig has ±45° of yaw (paper 001 raised it from ±25°); a
helicopter turns through 360°.  One to one (the manoeuvres module) is right for the paper's ±35°
hovering turns and wrong for any real flight.  The heading change is the integral of the Euler heading
rate ``ψ̇ = (q sin φ + r cos φ)/cos θ`` (the last row of paper 000's ``T_s``,
:func:`motionbase.rotations.euler_rate_matrix`), from the body rates of the telemetry — so the heading's
wrap at ±180° and a heading that jumps across a gap never reach the filter — through the washout::

    ψ_rig = yaw_gain · s² / (s + 1/τ)² · ψ        (τ = yaw_washout_s, default 4 s)

implemented as ``s/(s + 1/τ)²`` on ``ψ̇`` (:func:`motionbase.cueing.filters.filter_bank` with one
integration, discretised exactly for the piecewise-linear rate between samples).  Why second order: a
first-order high-pass ``s/(s + 1/τ)`` of the heading leaves ``r τ`` in a steady turn (40° at 10°/s with
τ = 4 s, held against the stop for the whole turn) and centres only once the turn ends; two zeros at the
origin make a steady turn (a heading ramp) return to centre: at rate ``r`` the rig yaws ``r t e^{−t/τ}``,
at most ``r τ / e`` (14.7° at 10°/s) after τ, then back.  The price is the undershoot every ramp-rejecting
filter has: a held heading step ``A`` gives ``A (1 − t/τ) e^{−t/τ}``, back through zero at τ, −0.14 A at
2τ, then centre.  The yaw command then goes through the same soft limit.  The heading rate uses
``max(cos θ, 0.1)`` (a pitch beyond ±84°, far outside a helicopter's envelope, would divide by zero).

**Timing.**  The mapping steps once per *new* telemetry sample, on the sample's own clock
(``TelemetrySample.t``), not per tick: it is a function of the telemetry series alone, so
:func:`map_attitude` (the batch version over a uniformly sampled series) equals :func:`mapping_step`
sample by sample.  The filter is discretised for the sample interval rounded to 0.1 ms
(:data:`FILTER_DT_RESOLUTION`; 16 intervals cached, :class:`~motionbase.cueing.filters.DiscretisationCache`):
a 60 Hz stream is filtered with 16.7 ms (0.2 % time error, a transient one: the output is a high-pass).  A
sample whose time does not advance is ignored; one after a gap longer than ``max_gap_s`` restarts the yaw
washout at centre (the safety stage has faded the rig to neutral by then and ramps back in).  A sample
with a non-finite attitude or rate is ignored (the last command is held; counted).

Safety
------
The mapped angles go through :mod:`motionbase.live.safety` like a Stewart rig's lengths
(:func:`rotary_safety_model`: :meth:`~motionbase.live.safety.SafetyModel.from_rig` of the rotary rig,
angles inside the travel less ``margin``, the rig's rate and acceleration limits, soft start, fade on
telemetry loss, hold on pause, park, e-stop), with ``h`` the time that really passed.  The rotary rig
parks *level* (park = neutral = 0): a seat rig has no lower stop to rest on.

PID and outputs
---------------
The safe angles become the paper's 8-bit references (the ADC counts of those angles,
:func:`motionbase.rotary.plant.angles_to_counts`) and each axis's PID (:func:`motionbase.rotary.pid.step`:
integral clamp ±20 counts, filtered derivative, EMA on the measurement) runs at the rig's sample time
``T_s`` (``sample_time_s``, default the ``[pid]`` table's, paper 001's 0.07 s,
:data:`~motionbase.rotary.plant.PAPER_SAMPLE_TIME_S`), while the loop ticks faster.  The PID runs at the
tick nearest each sample instant (a schedule that advances by ``T_s`` each time, so the average rate is
exact; after a stall it restarts from the stalled tick rather than catching up), with the time that really
passed since its previous update as its ``dt`` (at most ``2 T_s``).  Its PWM bytes are held between updates
(zero-order hold, as the microcontroller's PWM register holds them): :meth:`RotaryStage.output` returns
the held bytes every tick, so the sink sends them at the loop rate (paper 001's board takes one byte per
axis, :func:`motionbase.live.sinks.byte_per_axis`).  :attr:`RotaryStage.output_range` maps 0..255 one to
one onto 8-bit counts.

Stopping
--------
The board holds the last byte it received, and this PID runs here, not on the board: when the loop stops
sending, a drive byte would keep the motors pushing.  So the stage leaves the motors *unpowered* (the
zero-voltage byte on every axis, the PID reset) whenever the loop may stop: once the setpoints are parked
the stage keeps reporting ``parking`` (and the PID keeps driving) until the rig reads within
:data:`PARK_SETTLED_COUNTS` of the park angles (or ``park_settle_s`` has passed, counted), then sends the
zero bytes and reports ``parked``; after an e-stop, the PID brings the rig to the braked setpoint and,
as soon as that setpoint is at rest, the zero bytes (the H-bridge then brakes the motors).  Level is where
the platform's weight has no moment (paper 001 eq. 7), so an unpowered rig parked level stays there.

The measured angle comes from one of two places, chosen at construction:

``plant="sim"``
    :mod:`motionbase.rotary.plant` built from the rig, advanced by each tick's real ``h`` with the held PWM
    (:func:`~motionbase.rotary.plant.advance_kernel`, RK4 steps of at most 1 ms) and read through its
    8-bit ADC.  Ticked exactly at ``T_s``, the stage is :func:`motionbase.rotary.analysis.simulate_closed_loop`
    sample by sample (the same functions in the same order).
``feedback=True``
    the loop passes the rig's measured angles (rad, e.g. from
    :class:`motionbase.live.feedback.FeedbackMonitor`) to :meth:`RotaryStage.output`; they are read as the
    ADC would (rounded to counts); ``None`` keeps the last reading.  While there is none, or the last is
    older than ``feedback_timeout_s``, the PWM is the zero-voltage byte and the PID is reset (counted as
    ``no_measurement``; the loop's feedback monitor parks or stops on a lost feedback).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from motionbase.cueing.filters import (
    ContinuousFilter,
    DiscretisationCache,
    FilterBank,
    advance_filter,
    bank_kernel,
    filter_bank,
    filter_output,
    uniform_dt,
)
from motionbase.errors import ConfigError, DataError
from motionbase.live import safety as sf
from motionbase.live.sinks import ActuatorRange
from motionbase.live.telemetry.sample import TelemetrySample
from motionbase.rotary import pid as pid_mod
from motionbase.rotary import plant as rp
from motionbase.rotary.pid import PidModel
from motionbase.rotary.rig import AXES, RotaryRig, load_rotary_rig

__all__ = [
    "FILTER_DT_RESOLUTION",
    "PLANTS",
    "AttitudeMapping",
    "RotaryStage",
    "controllers_from_rig",
    "initial_mapping_state",
    "map_attitude",
    "mapping_step",
    "rotary_safety_model",
    "rotary_stage",
    "soft_limit",
]

#: The measured-angle sources :class:`RotaryStage` can simulate in-process.
PLANTS = ("sim",)
#: Resolution the yaw washout's sample interval is rounded to before it is discretised, s.
FILTER_DT_RESOLUTION = 1e-4
#: Smallest ``cos θ`` the heading rate divides by (|θ| beyond 84.3° counts as 84.3°).
MIN_COS_PITCH = 0.1
#: A parked rig has settled when every axis reads within this many ADC counts of the park angles.
PARK_SETTLED_COUNTS = 1.0
#: Longest PID ``dt``, in sample times (a stalled loop integrates at most this much).
MAX_PID_DT_SAMPLES = 2.0

# Mapping state layout: started, t of the last sample, last heading rate, filter state (2), command (3).
_STARTED, _T_PREV, _U_PREV, _X0 = 0, 1, 2, 3
_N_FILTER = 2
_CMD = _X0 + _N_FILTER
_N_MAPPING_STATE = _CMD + 3


# ----------------------------------------------------------------------------- mapping


def soft_limit(x: ArrayLike, lower: ArrayLike, upper: ArrayLike, knee_fraction: float) -> np.ndarray:
    """Identity inside the knee, a ``tanh`` approach to ``upper``/``lower`` beyond (see the module docstring).

    Parameters
    ----------
    x : (..., 3) values.
    lower, upper : (3,) limits, ``lower < 0 < upper``; the result stays within them for every finite or
        infinite input (NaN stays NaN: :func:`mapping_step` never passes one).
    knee_fraction : in [0, 1): the identity holds up to ``knee_fraction`` of each limit.

    Examples
    --------
    >>> import numpy as np
    >>> lim = np.radians(40.0)
    >>> y = soft_limit(np.radians([10.0, 30.0, 1e9]), -lim * np.ones(3), lim * np.ones(3), 0.5)
    >>> np.round(np.degrees(y), 3).tolist()
    [10.0, 29.242, 40.0]
    """
    x = np.asarray(x, dtype=float)
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    limit = np.where(x >= 0.0, hi, -lo)
    knee = knee_fraction * limit
    span = limit - knee
    a = np.abs(x)
    with np.errstate(invalid="ignore", over="ignore"):
        beyond = knee + span * np.tanh((a - knee) / span)
    y = np.sign(x) * np.where(a <= knee, a, beyond)
    return np.where(np.isnan(x), x, np.clip(y, lo, hi))


@dataclass(frozen=True, eq=False)
class AttitudeMapping:
    """Aircraft attitude and rates → rig roll, pitch, yaw commands (immutable; angles in rad).

    Parameters
    ----------
    lower, upper : (3,) the rig's travel (roll, pitch, yaw), rad (:meth:`from_rig`).
    roll_gain, pitch_gain : rig angle per aircraft angle (default 1, paper 001's one to one).
    yaw_gain : rig yaw per heading change, before the washout.
    margin : the soft limit stays this far inside the travel, rad (default 5°).
    knee_fraction : in [0, 1): one to one up to this fraction of the limit (default 0.5).
    yaw_washout_s : time constant τ of the yaw washout ``s²/(s + 1/τ)²``, s (default 4).
    max_gap_s : a sample later than this after the previous one restarts the yaw washout, s (default 1).

    Raises
    ------
    ConfigError
        Non-finite values, a margin that leaves no travel, a knee outside [0, 1), a zero gain.
    """

    lower: np.ndarray
    upper: np.ndarray
    roll_gain: float = 1.0
    pitch_gain: float = 1.0
    yaw_gain: float = 1.0
    margin: float = math.radians(5.0)
    knee_fraction: float = 0.5
    yaw_washout_s: float = 4.0
    max_gap_s: float = 1.0
    limit_lower: np.ndarray = field(init=False, repr=False)
    limit_upper: np.ndarray = field(init=False, repr=False)
    _banks: DiscretisationCache[FilterBank] = field(
        default_factory=DiscretisationCache, init=False, repr=False, compare=False, hash=False
    )

    def __post_init__(self) -> None:
        lo = np.array(self.lower, dtype=float).reshape(-1)
        hi = np.array(self.upper, dtype=float).reshape(-1)
        if lo.shape != (3,) or hi.shape != (3,) or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ConfigError("mapping: lower and upper must be 3 finite angles (rad) each")
        for name in ("roll_gain", "pitch_gain", "yaw_gain", "margin", "knee_fraction", "yaw_washout_s", "max_gap_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"mapping.{name}: must be a finite number, got {v!r}")
            object.__setattr__(self, name, float(v))
        for name in ("roll_gain", "pitch_gain", "yaw_gain"):
            if getattr(self, name) == 0.0:
                raise ConfigError(f"mapping.{name}: must not be zero (that axis would never move)")
        if self.margin < 0:
            raise ConfigError(f"mapping.margin: must be >= 0, got {self.margin!r}")
        if not 0.0 <= self.knee_fraction < 1.0:
            raise ConfigError(f"mapping.knee_fraction: must be in [0, 1), got {self.knee_fraction!r}")
        for name in ("yaw_washout_s", "max_gap_s"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"mapping.{name}: must be a positive number of seconds, got {getattr(self, name)!r}")
        lim_lo, lim_hi = lo + self.margin, hi - self.margin
        bad = np.flatnonzero(~((lim_lo < 0.0) & (lim_hi > 0.0)))
        if bad.size:
            axis = AXES[int(bad[0])]
            raise ConfigError(
                f"mapping.margin: {math.degrees(self.margin):g} deg leaves no travel around level for {axis}"
            )
        for name, arr in (("lower", lo), ("upper", hi), ("limit_lower", lim_lo), ("limit_upper", lim_hi)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def from_rig(cls, rig: RotaryRig, **overrides: Any) -> AttitudeMapping:
        """The mapping for a rotary rig: its travel, its ``[live]`` table, then ``overrides``.

        ``[live]`` gives ``margin_deg`` in degrees; ``overrides`` use the constructor's names (``margin`` in rad).
        """
        if getattr(rig, "kind", None) != "rotary":
            raise ConfigError(f"rig: {getattr(rig, 'name', rig)!r} is not a rotary rig")
        values: dict[str, Any] = {}
        table = getattr(rig, "live", None)
        if table is not None:
            for key, value in table.model_dump().items():
                if value is None:
                    continue
                if key == "margin_deg":
                    values["margin"] = math.radians(value)
                else:
                    values[key] = value
        values.update(overrides)
        return cls(
            lower=np.array([a.min_angle for a in rig.axes]), upper=np.array([a.max_angle for a in rig.axes]), **values
        )

    @property
    def gains(self) -> np.ndarray:
        """(3,) roll, pitch, yaw gains."""
        return np.array([self.roll_gain, self.pitch_gain, self.yaw_gain])

    def washout_filter(self) -> ContinuousFilter:
        """The yaw washout ``s² / (s + 1/τ)²`` (on the heading; run on the heading rate with one integration)."""
        w = 1.0 / self.yaw_washout_s
        return ContinuousFilter.from_factors([[1.0, 0.0, 0.0]], [[1.0, w], [1.0, w]])

    def bank(self, dt: float) -> FilterBank:
        """The yaw washout discretised for a sample interval ``dt`` (s, already rounded), cached."""
        return self._banks.get(dt, lambda d: filter_bank([self.washout_filter()], d, integrations=[1]))

    def limit(self, x: ArrayLike) -> np.ndarray:
        """:func:`soft_limit` of this mapping."""
        return soft_limit(x, self.limit_lower, self.limit_upper, self.knee_fraction)


def _filter_dt(dt: float) -> float:
    """A sample interval rounded to :data:`FILTER_DT_RESOLUTION` (at least one step of it)."""
    return max(FILTER_DT_RESOLUTION, round(dt / FILTER_DT_RESOLUTION) * FILTER_DT_RESOLUTION)


def heading_rate(attitude: ArrayLike, angular_velocity: ArrayLike) -> np.ndarray:
    """Euler heading rate ``ψ̇ = (q sin φ + r cos φ) / max(cos θ, 0.1)`` (rad/s) of attitudes and body rates (..., 3)."""
    att = np.asarray(attitude, dtype=float)
    w = np.asarray(angular_velocity, dtype=float)
    phi, theta = att[..., 0], att[..., 1]
    return (w[..., 1] * np.sin(phi) + w[..., 2] * np.cos(phi)) / np.maximum(np.cos(theta), MIN_COS_PITCH)


def initial_mapping_state() -> np.ndarray:
    """A mapping that has seen no sample (its command is level)."""
    return np.zeros(_N_MAPPING_STATE)


def mapping_step(
    mapping: AttitudeMapping, state: np.ndarray, t: float, attitude: ArrayLike, angular_velocity: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """One telemetry sample through the mapping (pure: ``state`` is not modified).

    Parameters
    ----------
    state : from :func:`initial_mapping_state` or the previous step.
    t : the sample's time, s (its own clock).
    attitude : (3,) roll, pitch, yaw, rad.
    angular_velocity : (3,) body rates p, q, r, rad/s.

    Returns
    -------
    state, command : the new state and the rig's roll, pitch, yaw command (3,), rad, always finite and
        within the soft limit.  A non-finite sample, or one whose time does not advance, returns the state
        and command unchanged.
    """
    s = np.array(state, dtype=float)
    if s.shape != (_N_MAPPING_STATE,):
        raise DataError(f"mapping: state must have {_N_MAPPING_STATE} entries, got shape {s.shape}")
    att = np.asarray(attitude, dtype=float)
    w = np.asarray(angular_velocity, dtype=float)
    if not (math.isfinite(t) and np.all(np.isfinite(att)) and np.all(np.isfinite(w))):
        return s, s[_CMD:].copy()
    u = float(heading_rate(att, w))
    started = s[_STARTED] > 0.5
    dt = t - s[_T_PREV] if started else 0.0
    if started and not dt > 0.0:
        return s, s[_CMD:].copy()
    x = np.ascontiguousarray(s[_X0 : _X0 + _N_FILTER].reshape(1, _N_FILTER))
    if not started or dt > mapping.max_gap_s:
        x[:] = 0.0  # (re)start the washout at centre
        yaw = 0.0
    else:
        b = mapping.bank(_filter_dt(dt))
        u_prev = np.array([s[_U_PREV]])
        advance_filter(b.phi, b.gamma_prev, b.gamma_now, x, u_prev, 0, u, np.empty(_N_FILTER))
        yaw = filter_output(b.c, b.du, b.dv, x, 0, 0, u, 0.0)
    raw = np.array([att[0], att[1], yaw]) * mapping.gains
    cmd = mapping.limit(raw)
    s[_STARTED], s[_T_PREV], s[_U_PREV] = 1.0, t, u
    s[_X0 : _X0 + _N_FILTER] = x[0]
    s[_CMD:] = cmd
    return s, cmd


def map_attitude(
    mapping: AttitudeMapping, t: ArrayLike, attitude: ArrayLike, angular_velocity: ArrayLike
) -> np.ndarray:
    """The mapping over a whole, uniformly sampled, finite series (the batch version of :func:`mapping_step`).

    Parameters
    ----------
    t : (N,) s, uniform.  attitude, angular_velocity : (N, 3) rad, rad/s.

    Returns
    -------
    (N, 3) rig commands, rad; equal to :func:`mapping_step` from :func:`initial_mapping_state` sample by sample.

    Raises
    ------
    DataError
        Shapes that do not match, a non-uniform ``t``, or a non-finite value.
    """
    t = np.asarray(t, dtype=float).ravel()
    att = np.asarray(attitude, dtype=float)
    w = np.asarray(angular_velocity, dtype=float)
    if att.shape != (t.size, 3) or w.shape != (t.size, 3):
        raise DataError(f"mapping: attitude and angular_velocity must have shape ({t.size}, 3)")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(att)) and np.all(np.isfinite(w))):
        raise DataError("mapping: the batch mapping needs finite samples (mapping_step holds over bad ones)")
    dt = uniform_dt(t)
    if dt > mapping.max_gap_s:
        raise DataError(f"mapping: samples {dt:g} s apart are gaps (max_gap_s = {mapping.max_gap_s:g} s)")
    u = heading_rate(att, w)
    yaw = np.zeros(t.size)
    if t.size > 1:
        b = mapping.bank(_filter_dt(dt))
        x, u0, out = np.zeros((1, b.order)), u[:1].copy(), np.empty((t.size - 1, 1))
        bank_kernel(b.phi, b.gamma_prev, b.gamma_now, b.c, b.du, x, u0, np.ascontiguousarray(u[1:, None]), out)
        yaw[1:] = out[:, 0]
    raw = np.column_stack([att[:, 0], att[:, 1], yaw]) * mapping.gains
    return mapping.limit(raw)


# ----------------------------------------------------------------------------- safety, gains


def rotary_safety_model(rig: RotaryRig, margin: float = 0.005, **kwargs: Any) -> sf.SafetyModel:
    """:meth:`SafetyModel.from_rig <motionbase.live.safety.SafetyModel.from_rig>` of a rotary rig, parked level.

    ``margin`` in rad; ``park`` defaults to level (0, 0, 0); other keywords as for the safety model.
    """
    kwargs.setdefault("park", np.zeros(3))
    return sf.SafetyModel.from_rig(rig, margin=margin, **kwargs)


def controllers_from_rig(rig: RotaryRig) -> tuple[PidModel, PidModel, PidModel]:
    """The roll, pitch, yaw PIDs of a rig's ``[pid]`` table.

    Raises
    ------
    ConfigError
        The rig has no ``[pid]`` table.
    """
    table = getattr(rig, "pid", None)
    if table is None:
        raise ConfigError(
            f"controllers: rig {rig.name!r} has no [pid] table; add the gains `motionbase experiment rotary-rig` "
            "tunes for it (see the rotary-3dof preset) or pass controllers"
        )
    return tuple(
        PidModel(
            kp=g.kp,
            ki=g.ki,
            kd=g.kd,
            tau_f=g.tau_f,
            ema_alpha=table.ema_alpha,
            integral_limit=table.integral_limit,
            output_offset=m.pwm_zero_count,
        )
        for g, m in zip((table.roll, table.pitch, table.yaw), _motor_specs(rig), strict=True)
    )


def _motor_specs(rig: RotaryRig) -> list:
    specs = [getattr(rig.motors, a) for a in AXES]
    if any(s is None for s in specs):
        missing = AXES[[s is None for s in specs].index(True)]
        raise ConfigError(f"rig: {rig.name}: motors.{missing}: missing (the rotary stage needs per-axis motor tables)")
    return specs


# ----------------------------------------------------------------------------- the stage


class RotaryStage:
    """The ``RigStage`` of a 3-DOF rotary rig (paper 001): see the module docstring.

    Parameters
    ----------
    rig : the rotary rig.
    plant : ``"sim"`` to close the loop on the simulated rig, or None (then ``feedback`` must be set).
    feedback : the loop passes the rig's measured angles to :meth:`output`.
    sample_time_s : the PID's sample time, s (default the rig's ``[pid].sample_time_s``, else 0.07 s).
    mapping : the attitude mapping (default :meth:`AttitudeMapping.from_rig`).
    safety_model : the safety stage's limits (default :func:`rotary_safety_model`); 3 angles.
    controllers : roll, pitch, yaw PIDs (default :func:`controllers_from_rig`).
    feedback_timeout_s : with ``feedback``, a measurement older than this is not used: the PID is reset and
        the PWM is the zero-voltage byte until a new one arrives (s).
    park_settle_s : once the setpoints are parked, how long the PID may take to bring the rig there (within
        :data:`PARK_SETTLED_COUNTS`) before the motors are switched off anyway (s; counted).

    Raises
    ------
    ConfigError
        Not a rotary rig; neither or both of ``plant`` and ``feedback``; an unknown ``plant``; a bad
        ``sample_time_s``; a safety model not of 3 angles; no gains.
    """

    n = 3

    def __init__(
        self,
        rig: RotaryRig,
        *,
        plant: str | None = None,
        feedback: bool = False,
        sample_time_s: float | None = None,
        mapping: AttitudeMapping | None = None,
        safety_model: sf.SafetyModel | None = None,
        controllers: Sequence[PidModel] | None = None,
        feedback_timeout_s: float = 0.5,
        park_settle_s: float = 5.0,
    ) -> None:
        if getattr(rig, "kind", None) != "rotary":
            raise ConfigError(f"rig: {getattr(rig, 'name', rig)!r} is not a rotary rig; the rotary stage needs one")
        if plant is not None and plant not in PLANTS:
            raise ConfigError(f"plant: must be one of {', '.join(PLANTS)} (or None with feedback), got {plant!r}")
        if plant is None and not feedback:
            raise ConfigError(
                "plant: the rotary rig's PID needs a measured angle: simulate the rig (plant='sim') "
                "or read the rig's feedback (feedback)"
            )
        if plant is not None and feedback:
            raise ConfigError("plant: choose one measured angle, the simulated rig (plant) or the rig's feedback")
        table = getattr(rig, "pid", None)
        if sample_time_s is None:
            sample_time_s = table.sample_time_s if table is not None else rp.PAPER_SAMPLE_TIME_S
        if isinstance(sample_time_s, bool) or not (
            isinstance(sample_time_s, (int, float)) and math.isfinite(sample_time_s) and 0 < sample_time_s <= 1.0
        ):
            raise ConfigError(f"sample_time_s: must be a number of seconds in (0, 1], got {sample_time_s!r}")
        for name, value in (("feedback_timeout_s", feedback_timeout_s), ("park_settle_s", park_settle_s)):
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"{name}: must be a positive number of seconds, got {value!r}")
        self.park_settle_s = float(park_settle_s)
        self.rig = rig
        self.feedback_timeout_s = float(feedback_timeout_s)
        self.plant_kind = plant
        self.feedback = bool(feedback)
        self.sample_time_s = float(sample_time_s)
        self.mapping = mapping if mapping is not None else AttitudeMapping.from_rig(rig)
        self.safety_model = safety_model if safety_model is not None else rotary_safety_model(rig)
        if self.safety_model.n_actuators != 3:
            raise ConfigError(
                f"safety_model: the rotary stage needs 3 angles, the model has {self.safety_model.n_actuators}"
            )
        self.controllers = tuple(controllers) if controllers is not None else controllers_from_rig(rig)
        if len(self.controllers) != 3:
            raise ConfigError(f"controllers: need three (roll, pitch, yaw), got {len(self.controllers)}")
        if controllers is not None:
            self.gains_source = "given"
        else:
            self.gains_source = table.source or f"the [pid] table of rig {rig.name!r}"
        self.plant = rp.plant_from_rig(rig)  # its ADC and PWM scaling are the 8-bit I/O in either mode
        self.output_range = ActuatorRange(np.zeros(3), np.full(3, 255.0))
        self.record_columns = [
            *(f"{a}_cmd" for a in AXES),
            *AXES,
            *(f"pwm_{a}" for a in AXES),
        ]
        self._zero_pwm = np.array([m.pwm_zero_count for m in self.plant.motors])
        self.reset_state()

    # -- state

    def reset_state(self) -> None:
        """Back to the start: mapping empty, safety parked, PIDs fresh, the simulated rig at rest at park."""
        self._mstate = initial_mapping_state()
        self._cmd = self.safety_model.neutral.copy()
        self._have_cmd = False
        self._sstate = sf.initial_state(self.safety_model)
        self._pid = [pid_mod.initial_state() for _ in range(3)]
        self._pwm = self._zero_pwm.copy()
        self._voltage = rp.deadband(self.plant, rp.pwm_to_voltage(self.plant, self._pwm))
        park = np.clip(self.safety_model.park, self.plant.angle_min, self.plant.angle_max)
        self._x = rp.initial_state(self.plant, park) if self.plant_kind == "sim" else None
        self._meas_counts = rp.angles_to_counts(self.plant, park) if self.plant_kind == "sim" else None
        self._meas_at = -math.inf
        self._phase = self.sample_time_s  # the first output runs the PID
        self._since_update = 0.0
        self._outputs = 0
        self._counters = {
            "samples": 0,
            "nonfinite_samples": 0,
            "ignored_samples": 0,
            "mapping_restarts": 0,
            "pid_updates": 0,
            "no_measurement": 0,
            "park_settle_timeouts": 0,
        }
        self._saturated = np.zeros(3, dtype=np.int64)
        self._park_counts = rp.angles_to_counts(self.plant, park)
        self._released = False
        self._park_wait = 0.0
        self._previous_safe: np.ndarray | None = None

    @property
    def measured_angles(self) -> np.ndarray | None:
        """The angles the PID reads now (the ADC counts as rad), or None before any measurement."""
        return None if self._meas_counts is None else rp.counts_to_angles(self.plant, self._meas_counts)

    @property
    def plant_angles(self) -> np.ndarray | None:
        """The simulated rig's true angles (rad), or None without ``plant="sim"``."""
        return None if self._x is None else self._x[list(rp.ANGLES)].copy()

    @property
    def pwm(self) -> np.ndarray:
        """The PWM bytes held now."""
        return self._pwm.copy()

    @property
    def pid_updates(self) -> int:
        return self._counters["pid_updates"]

    # -- the protocol

    def warm_up(self) -> None:
        """Compile the safety, plant and filter kernels before the first deadline (results discarded)."""
        sf.step(self.safety_model, sf.initial_state(self.safety_model), self.safety_model.neutral, 0.002)
        if self._x is not None:
            n_sub, h = rp.substeps(self.plant, 0.002)
            rp.advance_kernel(self._x, self._voltage, self.plant.params, n_sub, h)
        s = initial_mapping_state()
        for t in (0.0, 0.01):
            s, _ = mapping_step(self.mapping, s, t, np.zeros(3), np.zeros(3))
        pid_mod.step(self.controllers[0], pid_mod.initial_state(), 128.0, 128.0, self.sample_time_s)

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
        """A new sample through the mapping (None: hold the last command), then the safety stage.

        Returns the safe roll, pitch, yaw setpoints (rad) and the safety status.
        """
        if sample is not None:
            self._map(sample)
        self._sstate, safe, status = sf.step(
            self.safety_model,
            self._sstate,
            self._cmd,
            h,
            telemetry_ok=bool(telemetry_ok) and self._have_cmd,
            paused=paused,
            request_park=request_park,
            estop=estop,
            reset=reset,
        )
        status = self._release(safe, status, h, request_park)
        return safe, status

    def _release(self, safe: np.ndarray, status: sf.SafetyStatus, h: float, request_park: bool) -> sf.SafetyStatus:
        """Whether the motors may be left unpowered now (see "Stopping" in the module docstring)."""
        mode = status.mode
        if mode == sf.PARKED and request_park:
            if not self._released:
                settled = self._meas_counts is not None and bool(
                    np.all(np.abs(self._meas_counts - self._park_counts) <= PARK_SETTLED_COUNTS)
                )
                if settled or self._park_wait >= self.park_settle_s:
                    self._released = True
                    if not settled:
                        self._counters["park_settle_timeouts"] += 1
                else:  # the setpoint is parked, the rig is not there yet: keep the PID (and the loop) going
                    self._park_wait += h if math.isfinite(h) and h > 0 else 0.0
                    status = sf.SafetyStatus(sf.PARKING, status.flags)
        elif mode == sf.ESTOP:
            self._released = self._previous_safe is not None and bool(np.array_equal(safe, self._previous_safe))
        else:
            self._released, self._park_wait = False, 0.0
        self._previous_safe = np.array(safe, dtype=float)
        return status

    def _map(self, sample: TelemetrySample) -> None:
        c = self._counters
        att, w = sample.attitude, sample.angular_velocity
        if not (math.isfinite(sample.t) and np.all(np.isfinite(att)) and np.all(np.isfinite(w))):
            c["nonfinite_samples"] += 1
            return
        before = self._mstate
        if before[_STARTED] > 0.5 and not sample.t > before[_T_PREV]:
            c["ignored_samples"] += 1
            return
        if before[_STARTED] > 0.5 and sample.t - before[_T_PREV] > self.mapping.max_gap_s:
            c["mapping_restarts"] += 1
        self._mstate, self._cmd = mapping_step(self.mapping, before, sample.t, att, w)
        self._have_cmd = True
        c["samples"] += 1

    def output(self, now: float, safe: np.ndarray, h: float, measured: np.ndarray | None) -> np.ndarray:
        """The PWM bytes (3,) for this tick: the simulated rig advanced by ``h``, the PID run if its sample is due.

        ``measured`` (3,) rad is read only with ``feedback``.
        """
        h = float(h) if (h is not None and math.isfinite(h) and h > 0.0) else 0.0
        first = self._outputs == 0
        self._outputs += 1
        if self._x is not None:
            if h > 0.0 and not first:  # before the first output no PWM has acted
                n_sub, hs = rp.substeps(self.plant, h)
                self._x = rp.advance_kernel(self._x, self._voltage, self.plant.params, n_sub, hs)
            self._meas_counts = rp.angles_to_counts(self.plant, self._x[list(rp.ANGLES)])
        else:
            if measured is not None:
                m = np.asarray(measured, dtype=float).reshape(-1)
                if m.shape == (3,) and np.all(np.isfinite(m)):
                    self._meas_counts = rp.angles_to_counts(self.plant, m)
                    self._meas_at = now
            if self._meas_counts is not None and not now - self._meas_at <= self.feedback_timeout_s:
                self._meas_counts = None  # stale: the PID cannot close the loop on it
        if not first:
            self._phase += h
            self._since_update += h
        if self._released:  # parked and settled, or e-stopped at rest: the motors unpowered
            if not np.array_equal(self._pwm, self._zero_pwm):
                self._pwm = self._zero_pwm.copy()
                self._voltage = rp.deadband(self.plant, rp.pwm_to_voltage(self.plant, self._pwm))
            self._pid = [pid_mod.initial_state() for _ in range(3)]
        elif self._phase + 0.5 * h >= self.sample_time_s:
            self._update_pid(safe, first)
            self._phase -= self.sample_time_s
            if self._phase >= self.sample_time_s or self._phase < -0.5 * self.sample_time_s:
                self._phase = 0.0  # after a stall: restart the schedule here, no burst of updates
        return self._pwm.copy()

    def _update_pid(self, safe: np.ndarray, first: bool) -> None:
        dt = self.sample_time_s if first else min(self._since_update, MAX_PID_DT_SAMPLES * self.sample_time_s)
        self._since_update = 0.0
        self._counters["pid_updates"] += 1
        y = self._meas_counts
        if y is None:
            self._counters["no_measurement"] += 1
            self._pid = [pid_mod.initial_state() for _ in range(3)]
            u = self._zero_pwm.copy()
        else:
            r = rp.angles_to_counts(self.plant, np.asarray(safe, dtype=float).reshape(3))
            u = self._zero_pwm.copy()
            for j in range(3):
                self._pid[j], u[j] = pid_mod.step(self.controllers[j], self._pid[j], r[j], y[j], dt)
        self._pwm = u
        self._voltage = rp.deadband(self.plant, rp.pwm_to_voltage(self.plant, u))
        self._saturated += rp.voltage_saturated(self.plant, u)

    def record(self, safe: np.ndarray, out: np.ndarray) -> np.ndarray:
        """A file-sink row: safe setpoints (rad), measured angles (rad; NaN before any), PWM bytes."""
        meas = self.measured_angles
        return np.concatenate(
            [np.asarray(safe, float).reshape(3), np.full(3, np.nan) if meas is None else meas, np.asarray(out, float)]
        )

    def summary(self) -> dict:
        """Stage counters for ``--stats``."""
        return {
            "rig_kind": "rotary",
            "plant": self.plant_kind or "feedback",
            "pid_sample_time_s": self.sample_time_s,
            "gains": {a: c.to_dict() for a, c in zip(AXES, self.controllers, strict=True)},
            "gains_source": self.gains_source,
            **self._counters,
            "pwm_saturated_updates": {a: int(n) for a, n in zip(AXES, self._saturated, strict=True)},
        }

    def close(self) -> None:
        """Nothing to release (the sink sends the last PWM bytes; the loop parks the rig before closing)."""


def rotary_stage(
    rig: RotaryRig | str,
    plant: str | None = None,
    *,
    feedback: bool = False,
    sample_time_s: float | None = None,
    mapping: AttitudeMapping | None = None,
    safety_model: sf.SafetyModel | None = None,
    controllers: Sequence[PidModel] | None = None,
    **safety_kwargs: Any,
) -> RotaryStage:
    """A :class:`RotaryStage` for a rig (a :class:`~motionbase.rotary.rig.RotaryRig`, a preset name or a TOML path).

    ``safety_kwargs`` (``margin``, ``telemetry_timeout``, ``pause_action``, …) build the safety model with
    :func:`rotary_safety_model` when ``safety_model`` is not given.
    """
    if isinstance(rig, str):
        rig = load_rotary_rig(rig)
    if safety_model is None:
        safety_model = rotary_safety_model(rig, **safety_kwargs) if getattr(rig, "kind", None) == "rotary" else None
    elif safety_kwargs:
        raise ConfigError(f"safety_model: given together with {', '.join(sorted(safety_kwargs))}; give one")
    return RotaryStage(
        rig,
        plant=plant,
        feedback=feedback,
        sample_time_s=sample_time_s,
        mapping=mapping,
        safety_model=safety_model,
        controllers=controllers,
    )
