"""Classical washout: vehicle motion to platform motion (paper 000 §3.2).

The structure is the classical algorithm of Conrad & Schmidt (1970) and Reid &
Nahon (1985, UTIAS Report 296, ch. 3) that paper 000 follows:

::

    f (body) ─ scale, limit ─┬─ R(β_s)·f + g ─ HP_t(s)/s² ──────────────→ x, y, z
                             └─ LP(s) ─ tilt: θ = asin(f_x/g), φ = −asin(f_y/(g cosθ))
                                             ─ tilt-rate limit ─────────→ + φ, θ
    ω (body) ─ scale, limit ─ T_s(β_s)·ω ─ HP_r(s)/s ───────────────────→ φ, θ, ψ

* **Translational channel.**  The scaled specific force is taken to the
  simulator (base) frame with the current simulator attitude and gravity
  ``g = [0, 0, +g]`` (z down) is added back, ``a = R(β_s) f + g``.  This is the
  acceleration the platform would need for the pilot to feel ``f``; a vehicle at
  rest gives ``a = 0``, so static gravity is never high-passed.  ``a`` is
  high-passed and integrated twice to the platform position.
* **Tilt coordination.**  The low-passed specific force is reproduced by tilting
  gravity.  With x forward, y right, z down a tilted, resting pilot feels
  ``f = [g sinθ, −g cosθ sinφ, −g cosθ cosφ]``, so ``θ = asin(f_x/g)`` (a forward
  acceleration gives nose-*up* pitch and presses the pilot into the seat back)
  and ``φ = −asin(f_y/(g cosθ))``.  (Paper 000's printed formula "Z" is garbled;
  this is the standard form.)  The tilt is rate-limited (default 3 °/s) so the
  rotation itself stays below the pilot's rotation threshold.
* **Rotational channel.**  Body rates go to Euler-angle rates through paper
  000's ``T_s`` (evaluated at the simulator attitude of the previous sample, to
  keep the loop explicit), are high-passed and integrated.  The simulator
  attitude is the high-passed angle plus the tilt.

Which of paper 000's filters goes where
---------------------------------------
Paper 000 lists three filters without saying where each is used.  Only one
assignment washes out:

* the 3rd-order high-pass ``s²/(s²+8.68s+9.61) · s/(s+0.2)`` is the
  translational filter (x, y, z).  Position is ``H(s)/s²`` of acceleration; for a
  sustained acceleration step ``A/s`` the final value is ``lim s·H(s)A/s³ = 0``,
  so the platform returns to neutral.  A 2nd-order high-pass there would leave
  it parked at ``A/ω_n²``.
* the 2nd-order high-pass ``s²/(s²+2.04s+1.0404)`` is the rotational filter
  (roll, pitch, yaw Euler rates): the angle is ``H(s)/s`` of the rate and returns
  to zero after a sustained rate.
* the 2nd-order low-pass ``1.0404/(s²+2.04s+1.0404)`` (unit DC gain) is the
  tilt-coordination filter on f_x (pitch) and f_y (roll).

Discretisation
--------------
Each filter is realised as a state space of ``H(s)/s^m`` (m = 2 translational,
1 rotational, 0 tilt) and discretised once per sample interval exactly for a
first-order-hold input (:mod:`motionbase.cueing.filters`), so position,
velocity and acceleration are the exact derivatives of one continuous
trajectory; nothing is differenced numerically.  One output needs the input's
own derivative: the angular acceleration of the rotational channel
(``s·H(s)`` of the rate is improper); it takes ``u̇`` as the first-order-hold
slope over the last sample, half a sample behind the true derivative.

The tilt follows its target exactly, with the target's exact derivatives
(from the low-pass states), whenever it can within the rate limit; otherwise it
moves at the limit rate with zero acceleration (the limiter's corners are not
resolved).

Streaming and batch
-------------------
:func:`step` advances one sample; :func:`run` runs a whole
:class:`~motionbase.motion.VehicleMotion`.  Both call the same compiled kernel
(the batch one loops over all samples, the streaming one over one), so their
outputs are bit-for-bit identical.

The file schema is :mod:`motionbase.cueing.washout_spec`; :func:`load_washout`
reads a preset or a file through it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple, Protocol, Union

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from motionbase import presets
from motionbase.cueing.filters import (
    ContinuousFilter,
    DiscretisationCache,
    FilterBank,
    advance_filter,
    filter_bank,
    filter_output,
    uniform_dt,
)
from motionbase.cueing.washout_spec import DEFAULT_TILT_RATE_LIMIT_DEG_S, WashoutSpec
from motionbase.errors import ConfigError, DataError
from motionbase.motion import STANDARD_GRAVITY, PlatformMotion, VehicleMotion
from motionbase.presets.schema import validate
from motionbase.rotations import ROLL_PITCH_YAW, euler_rate_matrix, euler_to_matrix, rotation_into

PRESET_FOLDER = "washout"

#: Tilt-coordination rate limit (roll and pitch) unless a description gives one, rad/s (3 °/s).
DEFAULT_TILT_RATE_LIMIT = math.radians(DEFAULT_TILT_RATE_LIMIT_DEG_S)

TRANSLATIONAL_AXES = ("x", "y", "z")
TILT_AXES = ("roll", "pitch")
ROTATIONAL_AXES = ("roll", "pitch", "yaw")


class _MotionSample(Protocol):
    specific_force: ArrayLike
    angular_velocity: ArrayLike


#: A vehicle sample: ``[f_x, f_y, f_z, p, q, r]``, or an object with ``specific_force`` and ``angular_velocity``.
VehicleSample = Union[ArrayLike, _MotionSample]

# ----------------------------------------------------------------------------- the washout model


@dataclass(frozen=True)
class ClassicalWashout:
    """Classical washout filter, per-axis (see the module docstring for the structure).

    Attributes
    ----------
    name, description, source : str
        ``source`` cites where the parameters come from.
    translational : 3 ContinuousFilter
        High-pass on the simulator-frame acceleration a = R f + g, x, y, z; at
        least two zeros at s = 0 (three to return to neutral).
    tilt : 2 ContinuousFilter
        Low-pass on the body specific force for tilt coordination: ``tilt[0]``
        (roll) filters f_y, ``tilt[1]`` (pitch) filters f_x.  Unit DC gain makes a
        sustained specific force fully reproduced by tilt.
    rotational : 3 ContinuousFilter
        High-pass on the Euler-angle rates (roll, pitch, yaw); at least one zero at s = 0.
    specific_force_gain, specific_force_limit : 3 floats
        Scale ``K ≥ 0`` and limit ``L > 0`` (m/s²) on the deviation of f from the
        1-g rest value ``f0 = [0, 0, −g]``: ``f_s = f0 + clip(K (f − f0), −L, L)``.
    angular_velocity_gain, angular_velocity_limit : 3 floats
        The same on the body rates (limit in rad/s).
    tilt_rate_limit : 2 floats
        Largest tilt-coordination rate, rad/s (roll, pitch).
    gravity : float
        m/s².
    """

    name: str
    translational: tuple[ContinuousFilter, ContinuousFilter, ContinuousFilter]
    tilt: tuple[ContinuousFilter, ContinuousFilter]
    rotational: tuple[ContinuousFilter, ContinuousFilter, ContinuousFilter]
    specific_force_gain: tuple[float, float, float] = (1.0, 1.0, 1.0)
    specific_force_limit: tuple[float, float, float] = (math.inf, math.inf, math.inf)
    angular_velocity_gain: tuple[float, float, float] = (1.0, 1.0, 1.0)
    angular_velocity_limit: tuple[float, float, float] = (math.inf, math.inf, math.inf)
    tilt_rate_limit: tuple[float, float] = (DEFAULT_TILT_RATE_LIMIT, DEFAULT_TILT_RATE_LIMIT)
    gravity: float = STANDARD_GRAVITY
    description: str = ""
    source: str = ""
    _discrete: DiscretisationCache[_Discrete] = field(
        default_factory=DiscretisationCache, init=False, repr=False, compare=False, hash=False
    )

    def __post_init__(self) -> None:
        for name, count in (("translational", 3), ("tilt", 2), ("rotational", 3)):
            value = tuple(getattr(self, name))
            if len(value) != count or not all(isinstance(v, ContinuousFilter) for v in value):
                raise ConfigError(f"{name}: must be {count} ContinuousFilter objects")
            object.__setattr__(self, name, value)
        for i, tf in enumerate(self.translational):
            tf.check(f"translational.{TRANSLATIONAL_AXES[i]}", min_zeros_at_origin=2)
        for i, tf in enumerate(self.tilt):
            tf.check(f"tilt.{TILT_AXES[i]}")
        for i, tf in enumerate(self.rotational):
            tf.check(f"rotational.{ROTATIONAL_AXES[i]}", min_zeros_at_origin=1)
        for name, count in (("specific_force_gain", 3), ("angular_velocity_gain", 3)):
            object.__setattr__(self, name, _floats(getattr(self, name), name, count, limit=False))
        for name, count in (("specific_force_limit", 3), ("angular_velocity_limit", 3), ("tilt_rate_limit", 2)):
            object.__setattr__(self, name, _floats(getattr(self, name), name, count, limit=True))
        if not (self.gravity > 0.0 and math.isfinite(self.gravity)):
            raise ConfigError(f"gravity: must be a positive number, got {self.gravity!r}")

    @classmethod
    def from_toml(cls, name_or_path: str | Path) -> ClassicalWashout:
        """Same as :func:`load_washout`."""
        return load_washout(name_or_path)

    @property
    def filters(self) -> tuple[ContinuousFilter, ...]:
        """The eight filters in kernel order: translational x, y, z; tilt roll, pitch; rotational roll, pitch, yaw."""
        return self.translational + self.tilt + self.rotational

    def discrete(self, dt: float) -> _Discrete:
        """The filters and kernel parameters for ``dt`` (computed once per ``dt`` and cached)."""
        return self._discrete.get(dt, self._discretise)

    def _discretise(self, dt: float) -> _Discrete:
        bank = filter_bank(self.filters, dt, _INTEGRATIONS)
        par = np.empty(_N_PAR)
        par[[_K_FX, _K_FY, _K_FZ]] = self.specific_force_gain
        par[[_L_FX, _L_FY, _L_FZ]] = self.specific_force_limit
        par[[_K_P, _K_Q, _K_R]] = self.angular_velocity_gain
        par[[_L_P, _L_Q, _L_R]] = self.angular_velocity_limit
        par[[_TILT_ROLL, _TILT_PITCH]] = self.tilt_rate_limit
        par[_G], par[_DT] = self.gravity, float(dt)
        par.setflags(write=False)
        return _Discrete(bank, par)


def _floats(value: Any, where: str, count: int, limit: bool) -> tuple[float, ...]:
    """``count`` numbers: gains finite and ≥ 0; limits > 0 (``inf``: no limit)."""
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: must be {count} numbers") from None
    if len(out) != count:
        raise ConfigError(f"{where}: must be {count} numbers, got {len(out)}")
    for i, v in enumerate(out):
        if math.isnan(v) or (math.isinf(v) and not limit):
            raise ConfigError(f"{where}[{i}]: must be a finite number")
        if limit and not v > 0.0:
            raise ConfigError(f"{where}[{i}]: must be positive, got {v}")
        if not limit and v < 0.0:
            raise ConfigError(f"{where}[{i}]: must not be negative (a gain of 0 switches the axis off), got {v}")
    return out


# Filter order in the bank and the kernel.
_TX, _TY, _TZ, _LP_ROLL, _LP_PITCH, _RR, _RP, _RY = range(8)
_INTEGRATIONS = (2, 2, 2, 0, 0, 1, 1, 1)

# Slots of the kernel's parameter vector ``par`` (filled by ClassicalWashout._discretise).
(
    _K_FX,
    _K_FY,
    _K_FZ,  # specific-force gains
    _L_FX,
    _L_FY,
    _L_FZ,  # specific-force limits, m/s²
    _K_P,
    _K_Q,
    _K_R,  # angular-velocity gains
    _L_P,
    _L_Q,
    _L_R,  # angular-velocity limits, rad/s
    _TILT_ROLL,
    _TILT_PITCH,  # tilt-rate limits, rad/s
    _G,  # gravity, m/s²
    _DT,  # sample interval, s
    _N_PAR,  # (the number of slots)
) = range(17)

# The tilt law divides by cos θ (φ = −asin(f_y/(g cos θ))).  θ = asin(f_x/g) lies in [−π/2, π/2], so cos θ ≥ 0,
# and it vanishes (cos(π/2) evaluates to 6e-17) only when the low-passed surge force reaches ±g: the platform
# would stand on its nose, the roll axis lines up with yaw and roll is undefined.  Flooring cos θ keeps 1/cos θ
# and its derivatives finite (≤ 1e9), so the roll target saturates at ±90° instead of becoming inf or NaN.
_MIN_COS_PITCH = 1e-9


@dataclass(frozen=True, eq=False)
class _Discrete:
    bank: FilterBank
    par: np.ndarray  # (_N_PAR,) kernel parameters, slots _K_FX … _DT

    @property
    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """``(phi, gamma_prev, gamma_now, c, du, dv, par)``: the leading arguments of :func:`washout_kernel`."""
        b = self.bank
        return b.phi, b.gamma_prev, b.gamma_now, b.c, b.du, b.dv, self.par


class WashoutState(NamedTuple):
    """Explicit washout state (plain arrays).

    x : (8, n) filter states (continuous states at the last sample), kernel filter order.
    u : (8,) filter inputs at the last sample (the first-order hold starts from them).
    tilt : (2,) tilt-coordination angles (roll, pitch), rad, after the rate limit.
    attitude : (3,) simulator attitude (roll, pitch, yaw) at the last sample, rad (for T_s).
    """

    x: np.ndarray
    u: np.ndarray
    tilt: np.ndarray
    attitude: np.ndarray

    def copy(self) -> WashoutState:
        """A deep copy (the arrays too)."""
        return WashoutState(self.x.copy(), self.u.copy(), self.tilt.copy(), self.attitude.copy())


class PlatformSample(NamedTuple):
    """One sample of platform motion (fields as in :class:`~motionbase.motion.PlatformMotion`)."""

    pose: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray


# ----------------------------------------------------------------------------- compiled kernel


@njit(cache=True)
def _clip(v, lim):
    return min(max(v, -lim), lim)


@njit(cache=True)
def _asin_derivatives(h, hd, hdd):
    """``asin(h)`` and its first two time derivatives (zero rates where |h| ≥ 1)."""
    if h >= 1.0:
        return 0.5 * math.pi, 0.0, 0.0
    if h <= -1.0:
        return -0.5 * math.pi, 0.0, 0.0
    w = 1.0 - h * h
    rw = math.sqrt(w)
    return math.asin(h), hd / rw, hdd / rw + h * hd * hd / (w * rw)


@njit(cache=True)
def _rate_limit(prev, target, target_rate, target_acc, limit, dt):
    """Tilt-rate limiter: angle, rate and acceleration.

    Within reach (``|target − prev| ≤ limit·dt``) the angle follows the target
    exactly with the target's own derivatives (rate clipped to the limit);
    otherwise it moves at the limit rate.  The rate never exceeds ``limit``.
    """
    gap = target - prev
    if abs(gap) <= limit * dt:
        if abs(target_rate) < limit:
            return target, target_rate, target_acc
        return target, math.copysign(limit, target_rate), 0.0
    rate = math.copysign(limit, gap)
    return prev + rate * dt, rate, 0.0


@njit(cache=True)
def _euler_rates(roll, pitch, p, q, r):
    """Euler-angle rates from body rates, ``T_s [p, q, r]`` (paper 000 §3.2)::

    T_s = [1  sinφ tanθ  cosφ tanθ]
          [0  cosφ       −sinφ    ]
          [0  sinφ secθ  cosφ secθ]
    """
    sf, cf = math.sin(roll), math.cos(roll)
    tt, ct = math.tan(pitch), math.cos(pitch)
    return p + sf * tt * q + cf * tt * r, cf * q - sf * r, (sf * q + cf * r) / ct


@njit(cache=True)
def _zyx(angles, R, e):
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` and the fixed-frame angular-velocity columns ``e[k]``.

    R comes from :func:`motionbase.rotations.rotation_into`, the one written-out
    rotation kernel; ``ω = Σ e[k] rate[k]`` with ``e_roll = Rz Ry x̂``,
    ``e_pitch = Rz ŷ``, ``e_yaw = ẑ`` (paper 002 eq. 3, tested against
    :func:`~motionbase.rotations.angular_velocity_matrix`).
    """
    rotation_into(0, angles, R)
    ct, st = math.cos(angles[1]), math.sin(angles[1])
    cp, sp = math.cos(angles[2]), math.sin(angles[2])
    e[0, 0], e[0, 1], e[0, 2] = cp * ct, sp * ct, -st
    e[1, 0], e[1, 1], e[1, 2] = -sp, cp, 0.0
    e[2, 0], e[2, 1], e[2, 2] = 0.0, 0.0, 1.0


@njit(inline="always")
def _scaled_input(par, inputs, k):
    """Sample ``k`` scaled and limited: specific force about the 1-g rest value [0, 0, −g], rates about zero."""
    g = par[_G]
    return (
        _clip(par[_K_FX] * inputs[k, 0], par[_L_FX]),
        _clip(par[_K_FY] * inputs[k, 1], par[_L_FY]),
        -g + _clip(par[_K_FZ] * (inputs[k, 2] + g), par[_L_FZ]),
        _clip(par[_K_P] * inputs[k, 3], par[_L_P]),
        _clip(par[_K_Q] * inputs[k, 4], par[_L_Q]),
        _clip(par[_K_R] * inputs[k, 5], par[_L_R]),
    )


@njit(inline="always")
def _tilt_targets(lp, g):
    """Roll and pitch that tilt gravity into the low-passed f_y (``lp[0]``) and f_x (``lp[1]``).

    ``lp[j]`` holds the value and its first two time derivatives; so do the six
    returned numbers (roll, then pitch): ``θ = asin(f_x/g)``, ``φ = −asin(f_y/(g cosθ))``.
    """
    th, thd, thdd = _asin_derivatives(lp[1, 0] / g, lp[1, 1] / g, lp[1, 2] / g)
    # φ = −asin(h), h = f_y k / g with k = 1/cosθ.
    cth, sth = max(math.cos(th), _MIN_COS_PITCH), math.sin(th)
    kk = 1.0 / cth
    kd = sth * thd / (cth * cth)
    kdd = thd * thd / cth + sth * thdd / (cth * cth) + 2.0 * sth * sth * thd * thd / (cth * cth * cth)
    h = lp[0, 0] * kk / g
    hd = (lp[0, 1] * kk + lp[0, 0] * kd) / g
    hdd = (lp[0, 2] * kk + 2.0 * lp[0, 1] * kd + lp[0, 0] * kdd) / g
    ph, phd, phdd = _asin_derivatives(h, hd, hdd)
    return -ph, -phd, -phdd, th, thd, thdd


@njit(inline="always")
def _base_rates(e, rate, acc, wpart, omega, eps, k):
    """Angular velocity and acceleration in the base frame from the Euler rates and accelerations.

    ω = Σ e_k β̇_k; ε = Σ e_k β̈_k + Σ ω_<k × e_k β̇_k, ω_<k from the factors before k in R = Rz Ry Rx.
    """
    wpart[:] = 0.0
    for a in range(3):
        omega[k, a] = e[0, a] * rate[0] + e[1, a] * rate[1] + e[2, a] * rate[2]
        eps[k, a] = e[0, a] * acc[0] + e[1, a] * acc[1] + e[2, a] * acc[2]
    for m in (2, 1, 0):
        em0, em1, em2 = e[m, 0] * rate[m], e[m, 1] * rate[m], e[m, 2] * rate[m]
        eps[k, 0] += wpart[1] * em2 - wpart[2] * em1
        eps[k, 1] += wpart[2] * em0 - wpart[0] * em2
        eps[k, 2] += wpart[0] * em1 - wpart[1] * em0
        wpart[0] += em0
        wpart[1] += em1
        wpart[2] += em2


@njit(cache=True)
def _washout_kernel(phi, gamma_prev, gamma_now, c, du, dv, par, x, u, tilt, att, inputs, pose, vel, omega, accel, eps):
    """Classical washout over ``inputs`` (N, 6) ``[f_x, f_y, f_z, p, q, r]``.

    Writes pose (N, 6), velocity, angular velocity, acceleration and angular
    acceleration (N, 3 each, base frame).  ``par`` holds the gains, limits,
    gravity and dt in the slots ``_K_FX`` … ``_DT``.

    State ``x, u, tilt, att`` is updated in place.  One sample of this loop is
    the whole algorithm; :func:`step` calls it with N = 1.
    """
    g = par[_G]
    dt = par[_DT]
    tmp = np.empty(x.shape[1])
    angles = np.empty(3)
    R = np.empty((3, 3))
    e = np.empty((3, 3))  # e[k] = ∂ω/∂(rate k), fixed frame
    ang = np.empty(3)
    rate = np.empty(3)
    acc = np.empty(3)
    lp = np.empty((2, 3))
    wpart = np.empty(3)
    # The filter updates are written out per channel: a helper taking the bank's arrays (inlined or not) made
    # numba's kernel about three times slower.
    for k in range(inputs.shape[0]):
        fx, fy, fz, p, q, r = _scaled_input(par, inputs, k)

        # Rotational channel: Euler rates by paper 000's T_s at the previous simulator attitude.
        rin = _euler_rates(att[0], att[1], p, q, r)
        for j in range(3):
            i = _RR + j
            ui = rin[j]
            udot = (ui - u[i]) / dt
            advance_filter(phi, gamma_prev, gamma_now, x, u, i, ui, tmp)
            u[i] = ui
            ang[j] = filter_output(c, du, dv, x, i, 0, ui, udot)
            rate[j] = filter_output(c, du, dv, x, i, 1, ui, udot)
            acc[j] = filter_output(c, du, dv, x, i, 2, ui, udot)

        # Tilt coordination: low-passed f_y, f_x with derivatives, then the asin laws and the rate limit.
        for j in range(2):
            ui = fy if j == 0 else fx
            i = _LP_ROLL + j
            udot = (ui - u[i]) / dt
            advance_filter(phi, gamma_prev, gamma_now, x, u, i, ui, tmp)
            u[i] = ui
            for d in range(3):
                lp[j, d] = filter_output(c, du, dv, x, i, d, ui, udot)
        roll, roll_d, roll_dd, pitch, pitch_d, pitch_dd = _tilt_targets(lp, g)
        roll_t, roll_td, roll_tdd = _rate_limit(tilt[0], roll, roll_d, roll_dd, par[_TILT_ROLL], dt)
        pitch_t, pitch_td, pitch_tdd = _rate_limit(tilt[1], pitch, pitch_d, pitch_dd, par[_TILT_PITCH], dt)
        tilt[0] = roll_t
        tilt[1] = pitch_t

        # Simulator attitude and its Euler rates and accelerations.
        angles[0] = ang[0] + roll_t
        angles[1] = ang[1] + pitch_t
        angles[2] = ang[2]
        rate[0] += roll_td
        rate[1] += pitch_td
        acc[0] += roll_tdd
        acc[1] += pitch_tdd
        _zyx(angles, R, e)

        # Translational channel: a = R f + g in the base frame, high-passed and integrated twice.
        for j in range(3):
            ui = R[j, 0] * fx + R[j, 1] * fy + R[j, 2] * fz + (g if j == 2 else 0.0)
            i = _TX + j
            udot = (ui - u[i]) / dt
            advance_filter(phi, gamma_prev, gamma_now, x, u, i, ui, tmp)
            u[i] = ui
            pose[k, j] = filter_output(c, du, dv, x, i, 0, ui, udot)
            vel[k, j] = filter_output(c, du, dv, x, i, 1, ui, udot)
            accel[k, j] = filter_output(c, du, dv, x, i, 2, ui, udot)

        for a in range(3):
            pose[k, 3 + a] = angles[a]
        _base_rates(e, rate, acc, wpart, omega, eps, k)
        att[0] = angles[0]
        att[1] = angles[1]
        att[2] = angles[2]


#: The washout kernel under its public name, for compiled callers outside this module (the live loop's fused
#: tick, :mod:`motionbase.live.classical_tick`): ``washout_kernel(*model.discrete(dt).kernel_args, x, u, tilt,
#: attitude, inputs, pose, velocity, angular_velocity, acceleration, angular_acceleration)``.
washout_kernel = _washout_kernel


# ----------------------------------------------------------------------------- public API


def sample_vector(sample: VehicleSample) -> np.ndarray:
    """``[f_x, f_y, f_z, p, q, r]`` of an array or of an object with ``specific_force`` and ``angular_velocity``.

    The one reading of a :data:`VehicleSample`, shared by every cueing algorithm's ``step`` and trim.
    """
    if hasattr(sample, "specific_force") and hasattr(sample, "angular_velocity"):
        return np.concatenate([np.asarray(sample.specific_force, float), np.asarray(sample.angular_velocity, float)])
    return np.asarray(sample, dtype=float)


def initial_state(model: ClassicalWashout, dt: float, trim: VehicleSample | None = None) -> WashoutState:
    """Initial washout state.

    Parameters
    ----------
    model : ClassicalWashout
    dt : float
        Sample interval, s (the filters are discretised for it).
    trim : array_like (6,) or object with ``specific_force`` and ``angular_velocity``, optional
        ``None``: the vehicle has been at rest in 1 g forever (all filters at zero).
        Otherwise every filter starts in the steady state of this constant input
        ``[f_x, f_y, f_z, p, q, r]``, e.g. a trimmed climb: the tilt already holds
        the sustained specific force and nothing jumps at the first sample.

    Returns
    -------
    WashoutState

    Raises
    ------
    DataError
        ``trim`` is not 6 finite numbers.
    """
    d = model.discrete(dt)
    n = d.bank.order
    state = WashoutState(np.zeros((8, n)), np.zeros(8), np.zeros(2), np.zeros(3))
    if trim is None:
        return state
    v = sample_vector(trim)
    if v.shape != (6,) or not np.all(np.isfinite(v)):
        raise DataError("trim: must be 6 finite numbers [f_x, f_y, f_z, p, q, r]")
    return _trim_state(model, d, v)


def _trim_state(model: ClassicalWashout, d: _Discrete, v: np.ndarray) -> WashoutState:
    """Steady state of every channel for a constant input (the T_s and R loop solved by fixed point)."""
    bank, g = d.bank, model.gravity
    K, L = np.array(model.specific_force_gain), np.array(model.specific_force_limit)
    Kw, Lw = np.array(model.angular_velocity_gain), np.array(model.angular_velocity_limit)
    f0 = np.array([0.0, 0.0, -g])
    f = f0 + np.clip(K * (v[:3] - f0), -L, L)
    w = np.clip(Kw * v[3:], -Lw, Lw)
    dc = np.array([tf(0.0).real if not tf.is_zero else 0.0 for tf in model.filters])
    fl_y, fl_x = dc[_LP_ROLL] * f[1], dc[_LP_PITCH] * f[0]
    th = math.asin(np.clip(fl_x / g, -1.0, 1.0))
    ph = -math.asin(np.clip(fl_y / (g * math.cos(th)), -1.0, 1.0))
    att = np.array([ph, th, 0.0])
    for _ in range(20):
        rin = euler_rate_matrix(att) @ w
        # Steady angle of H/s: P(0)·u (zero for a washout with two zeros at s = 0).
        p0 = np.array([_dc_of_integrated(model.rotational[j], rin[j]) for j in range(3)])
        new = np.array([ph, th, 0.0]) + p0
        if np.allclose(new, att, atol=1e-14):
            break
        att = new
    a = euler_to_matrix(att) @ f + np.array([0.0, 0.0, g])
    u = np.empty(8)
    u[:3], u[_LP_ROLL], u[_LP_PITCH], u[_RR:] = a, f[1], f[0], rin
    return WashoutState(bank.steady_state(u), u, np.array([ph, th]), att)


def _dc_of_integrated(tf: ContinuousFilter, u: float) -> float:
    if tf.is_zero:
        return 0.0
    num = np.array(tf.num[: len(tf.num) - 1])
    return float(np.polyval(num, 0.0) / np.polyval(tf.den, 0.0) * u) if num.size else 0.0


def step(
    model: ClassicalWashout, state: WashoutState, vehicle_sample: VehicleSample, dt: float
) -> tuple[WashoutState, PlatformSample]:
    """Advance the washout by one sample.

    Parameters
    ----------
    model : ClassicalWashout
    state : WashoutState
        From :func:`initial_state` or the previous :func:`step`; not modified.
    vehicle_sample : array_like (6,) or object with ``specific_force`` and ``angular_velocity``
        ``[f_x, f_y, f_z, p, q, r]`` at this sample: specific force at the simulator
        reference point (m/s², body axes, z down) and body rates (rad/s).
    dt : float
        Time since the previous sample, s.

    Returns
    -------
    (WashoutState, PlatformSample)

    Raises
    ------
    DataError
        ``vehicle_sample`` is not 6 numbers.
    """
    d = model.discrete(dt)
    b = d.bank
    inp = sample_vector(vehicle_sample)
    if inp.shape != (6,):
        raise DataError(f"vehicle_sample: must be 6 numbers [f_x, f_y, f_z, p, q, r], got shape {inp.shape}")
    inp = inp.reshape(1, 6)
    new = WashoutState(state.x.copy(), state.u.copy(), state.tilt.copy(), state.attitude.copy())
    o = platform_outputs(1)
    _washout_kernel(
        b.phi, b.gamma_prev, b.gamma_now, b.c, b.du, b.dv, d.par, new.x, new.u, new.tilt, new.attitude, inp, *o
    )
    return new, PlatformSample(o[0][0], o[1][0], o[2][0], o[3][0], o[4][0])


def platform_outputs(n: int) -> tuple[np.ndarray, ...]:
    """Kernel output arrays: pose (n, 6), velocity, angular velocity, acceleration, angular acceleration.

    The fields of :class:`PlatformSample` / :class:`~motionbase.motion.PlatformMotion`, for every cueing kernel.
    """
    return np.empty((n, 6)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))


def run(
    model: ClassicalWashout,
    motion: VehicleMotion,
    state: WashoutState | None = None,
    *,
    trim: bool = False,
    return_state: bool = False,
) -> PlatformMotion | tuple[PlatformMotion, WashoutState]:
    """Wash out a whole vehicle-motion series.

    Identical, sample for sample, to calling :func:`step` in a loop from the same state.

    Parameters
    ----------
    model : ClassicalWashout
    motion : VehicleMotion
        Uniformly sampled.
    state : WashoutState, optional
        Start state; default :func:`initial_state` (at rest, or trimmed on the first sample if ``trim``).
    trim : bool
        Start every filter in the steady state of the first sample (ignored if ``state`` is given).
    return_state : bool
        Also return the final state.

    Returns
    -------
    PlatformMotion, or (PlatformMotion, WashoutState) with ``return_state``.

    Raises
    ------
    DataError
        ``motion.t`` is not uniformly sampled.

    Examples
    --------
    A sustained 2 m/s² surge from t = 1 s through paper 000's washout: the
    platform first moves forward, then the tilt (rate limited to 3 °/s) takes over.

    >>> t = np.arange(0.0, 6.0, 0.01)
    >>> f = np.tile([0.0, 0.0, -STANDARD_GRAVITY], (t.size, 1))
    >>> f[t >= 1.0, 0] = 2.0
    >>> still = np.zeros((t.size, 3))
    >>> platform = run(load_washout("paper-000"), VehicleMotion(t, f, still, still, still))
    >>> round(float(platform.pose[:, 0].max()), 4)  # surge onset, m
    0.0794
    >>> round(math.degrees(platform.pose[-1, 4]), 2)  # nose-up pitch at 6 s, deg
    7.9
    """
    dt = uniform_dt(motion.t)
    d = model.discrete(dt)
    b = d.bank
    if state is None:
        first = np.concatenate([motion.specific_force[0], motion.angular_velocity[0]])
        state = initial_state(model, dt, first if trim else None)
    s = state.copy()
    inputs = np.ascontiguousarray(np.concatenate([motion.specific_force, motion.angular_velocity], axis=1))
    o = platform_outputs(inputs.shape[0])
    _washout_kernel(b.phi, b.gamma_prev, b.gamma_now, b.c, b.du, b.dv, d.par, s.x, s.u, s.tilt, s.attitude, inputs, *o)
    platform = PlatformMotion(
        t=motion.t, pose=o[0], velocity=o[1], angular_velocity=o[2], acceleration=o[3], angular_acceleration=o[4]
    )
    return (platform, s) if return_state else platform


def simulator_cue(platform: PlatformMotion, gravity: float = STANDARD_GRAVITY) -> VehicleMotion:
    """What the pilot feels at the {P} origin (the point the washout moves).

    Specific force in platform axes ``f_sim = Rᵀ (a − g_B)`` with ``g_B = [0, 0, +g]``
    (z down), angular velocity and acceleration in platform axes ``Rᵀ ω``, ``Rᵀ ε``
    (``d/dt(Rᵀω) = Rᵀε`` since ``Ṙᵀω = −Rᵀ(ω×ω) = 0``), attitude the platform's.
    Returned as a :class:`~motionbase.motion.VehicleMotion` so it compares
    directly with the vehicle's; for the cue at the pilot's head pass it to
    :func:`motionbase.vehicle.reference_point.at_reference_point` with the rig's
    reference point (platform axes are its body axes).

    Parameters
    ----------
    platform : PlatformMotion
        From :func:`run`.
    gravity : float
        m/s².

    Returns
    -------
    VehicleMotion
    """
    R = euler_to_matrix(platform.pose[:, 3:6], ROLL_PITCH_YAW)
    Rt = np.swapaxes(R, 1, 2)
    g_b = np.array([0.0, 0.0, gravity])
    return VehicleMotion(
        t=platform.t,
        specific_force=np.einsum("nij,nj->ni", Rt, platform.acceleration - g_b),
        angular_velocity=np.einsum("nij,nj->ni", Rt, platform.angular_velocity),
        angular_acceleration=np.einsum("nij,nj->ni", Rt, platform.angular_acceleration),
        attitude=platform.pose[:, 3:6],
    )


# ----------------------------------------------------------------------------- TOML loading


def washout_from_dict(data: dict, where: str = "washout") -> ClassicalWashout:
    """Validate a parsed TOML document against :class:`~motionbase.cueing.washout_spec.WashoutSpec` and build it.

    Raises
    ------
    ConfigError
        ``where: field.path: what is wrong``.
    """
    return ClassicalWashout(**validate(WashoutSpec, data, where).model_arguments())


def preset_names() -> list[str]:
    """Names of the built-in washout presets."""
    return presets.preset_names(PRESET_FOLDER)


def load_washout(name_or_path: str | Path) -> ClassicalWashout:
    """Load a built-in washout preset by name (``paper-000``, …) or a TOML file by path.

    Raises
    ------
    ConfigError
        Unknown preset, unreadable file, invalid TOML or an invalid description (naming the field).

    Examples
    --------
    >>> model = load_washout("paper-000")
    >>> model.specific_force_gain, model.tilt[1].den
    ((0.7, 0.7, 0.7), (1.0, 2.04, 1.0404))
    >>> round(math.degrees(model.tilt_rate_limit[1]), 6)
    3.0
    """
    data, where = presets.load_toml(PRESET_FOLDER, name_or_path, "washout")
    return washout_from_dict(data, where)


# ----------------------------------------------------------------------------- parameters (JSON)


def _limits(values: tuple[float, ...]) -> list[float | None]:
    return [None if math.isinf(v) else v for v in values]


def _filter_table(tf: ContinuousFilter) -> dict[str, list[float]]:
    return {"num": list(tf.num), "den": list(tf.den)}


def parameters(model: ClassicalWashout) -> dict[str, Any]:
    """Every parameter of the description, JSON-ready, in SI units (rad, rad/s, m/s²).

    The keys are the fields of :class:`ClassicalWashout`; each filter is its
    ``num``/``den`` coefficients (highest power first); an unlimited limit is
    ``None``.  :func:`washout_from_parameters` builds an equal model from it.

    Examples
    --------
    >>> p = parameters(load_washout("paper-000"))
    >>> p["tilt"]["pitch"], p["specific_force_limit"]
    ({'num': [1.0404], 'den': [1.0, 2.04, 1.0404]}, [None, None, None])
    >>> washout_from_parameters(p) == load_washout("paper-000")
    True
    """
    return {
        "name": model.name,
        "description": model.description,
        "source": model.source,
        "translational": {a: _filter_table(tf) for a, tf in zip(TRANSLATIONAL_AXES, model.translational)},
        "tilt": {a: _filter_table(tf) for a, tf in zip(TILT_AXES, model.tilt)},
        "rotational": {a: _filter_table(tf) for a, tf in zip(ROTATIONAL_AXES, model.rotational)},
        "specific_force_gain": list(model.specific_force_gain),
        "specific_force_limit": _limits(model.specific_force_limit),
        "angular_velocity_gain": list(model.angular_velocity_gain),
        "angular_velocity_limit": _limits(model.angular_velocity_limit),
        "tilt_rate_limit": _limits(model.tilt_rate_limit),
        "gravity": model.gravity,
    }


def washout_from_parameters(data: dict[str, Any]) -> ClassicalWashout:
    """The model :func:`parameters` describes (e.g. read back from a run's ``summary.json``).

    Raises
    ------
    ConfigError
        A field is missing or malformed (naming it).
    """
    if not isinstance(data, dict):
        raise ConfigError("parameters: must be a table")
    kw = dict(data)
    try:
        for channel, axes in (
            ("translational", TRANSLATIONAL_AXES),
            ("tilt", TILT_AXES),
            ("rotational", ROTATIONAL_AXES),
        ):
            kw[channel] = tuple(
                ContinuousFilter(tuple(kw[channel][a]["num"]), tuple(kw[channel][a]["den"])) for a in axes
            )
    except (KeyError, TypeError) as err:
        raise ConfigError(f"parameters: {channel}: missing or malformed filter ({err})") from None
    for name in ("specific_force_limit", "angular_velocity_limit", "tilt_rate_limit"):
        if isinstance(kw.get(name), (list, tuple)):
            kw[name] = tuple(math.inf if v is None else v for v in kw[name])
    try:
        return ClassicalWashout(**kw)
    except TypeError as err:
        raise ConfigError(f"parameters: {err}") from None
