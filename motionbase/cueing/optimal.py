"""Optimal-control (linear-quadratic) motion cueing: vehicle motion to platform motion.

The algorithm of Sivan, Ish-Shalom & Huang (1982), "An optimal control approach to the design of moving
flight simulators", IEEE Trans. SMC 12(6), as developed by Reid & Nahon (1985, UTIAS Report 296) and by
Telban & Cardullo (2005, NASA/CR-2005-213747, ch. 4, "optimal algorithm").  The vestibular models of the
pilot and of the simulator are put in the state, a quadratic cost on the *perceived* error and on the
platform's displacement, velocity and acceleration is minimised, and the algebraic Riccati equation is
solved once.  The optimal gain then gives linear filters W(s) (aircraft input → simulator motion) that
run sample by sample like the classical washout's (:mod:`motionbase.cueing.washout`).

Formulation implemented (per channel, small angles, decoupled as in the literature)
----------------------------------------------------------------------------------
Channels: longitudinal (inputs ``f_x``, ``q``; surge x and pitch θ), lateral (``f_y``, ``p``; sway y and
roll φ), yaw (``r``; canal only) and heave (``f_z + g``; otolith only).  In a channel:

* **Aircraft input** ``u = [f, ω]`` (the specific-force deviation from 1 g, scaled, and the body rate).
  It is modelled as white noise ``w`` through the first-order *input-noise filter*
  ``ẋ_n = −ω_b x_n + w``, ``u = x_n`` (ω_b: the channel's ``noise_break_frequency``).
* **Simulator states** ``x_d = [∫x, x, ẋ, ∫β, β, β̇]`` (β the tilt or yaw angle; the integral states are
  those the cost weights: ``∫x`` makes a sustained input leave the platform at neutral, since a steady
  closed loop has ``d/dt ∫x = x = 0``), driven by the **control** ``u_s = [a_s, α_s]`` (platform linear
  and angular acceleration).
* **Simulator specific force** ``f_s = a_s + σ g β`` with σ = +1 for pitch (the washout's convention: a
  resting pilot pitched nose-up by θ feels ``f_x = g sin θ``, so a forward specific force is carried by
  nose-up pitch; the literature's ``a_x − g θ`` is the same law with θ counted the other way) and σ = −1
  for roll (``f_y = −g cos θ sin φ``).  The simulator angular rate is ``β̇``.
* **Error model** ``x_e = [x_o, x_c]``: the otolith ``O(s)`` and the canal ``C(s)`` of
  :func:`motionbase.cueing.perception.vestibular_model` (realised by ``scipy.signal.tf2ss``) driven by the
  *difference* of pilot and simulator inputs (the organs are linear and identical, so the difference of
  the two sensations is the organ driven by the difference):
  ``ẋ_o = A_o x_o + B_o (f − f_s)``, ``ẋ_c = A_c x_c + B_c (ω − β̇)``,
  perceived error ``e = [C_o x_o + D_o (f − f_s), C_c x_c + D_c (ω − β̇)]``.
* Combined state ``x = [x_e, x_d, x_n]``: ``ẋ = A x + B u_s + [0, 0, I]ᵀ w``; the error is
  ``e = H x + G u_s``.
* **Cost** ``J = E ∫ (eᵀ Q e + x_dᵀ R_d x_d + u_sᵀ R_u u_s) dt`` with diagonal ``Q`` (``force_error``,
  ``rate_error``), ``R_d`` (``position_integral``, ``position``, ``velocity``, ``angle_integral``,
  ``angle``, ``angular_velocity``) and ``R_u`` (``acceleration``, ``angular_acceleration``, > 0).  In
  Telban & Cardullo's notation ``J = ∫ xᵀ R_1 x + 2 xᵀ R_12 u_s + u_sᵀ R_2 u_s`` with
  ``R_1 = Hᵀ Q H + diag(0, R_d, 0)``, ``R_12 = Hᵀ Q G``, ``R_2 = Gᵀ Q G + R_u``.
* **Riccati**: ``P`` from ``scipy.linalg.solve_continuous_are(A, B, R_1, R_2, s=R_12)``, the optimal
  control ``u_s = −K x`` with ``K = R_2⁻¹ (Bᵀ P + R_12ᵀ)`` (:func:`lq_gain`).
* **W(s)**: partition ``K = [K_e, K_d, K_n]``.  The noise-filter state *is* the aircraft input
  (``x_n = u``), so with ``z = [x_e, x_d]``, ``ż = A_zz z + A_zn u + B_z u_s`` and ``u_s = −K_z z − K_n u``:
  ``ż = (A_zz − B_z K_z) z + (A_zn − B_z K_n) u``.  This stable closed loop, with outputs ``x`` and ``β``,
  is the linear transfer ``W(s)`` from aircraft to simulator motion (``s² W`` is the acceleration
  command ``u_s``).  Each (output, input) pair becomes one :class:`~motionbase.cueing.filters.ContinuousFilter`
  (``scipy.signal.ss2tf``) and the bank is discretised by :func:`~motionbase.cueing.filters.filter_bank`,
  first-order-hold exact, so position, velocity and acceleration are derivatives of one trajectory.

What the design does (and a property to know): the high-frequency limit of the acceleration command is
the feedthrough ``−K_n`` of the gain on the input-noise state.  For weights that penalise displacement
strongly and a slow noise filter it can have the *opposite* sign of the input: a step then begins with a
counter-acceleration lasting about the otolith's short time constant (16 ms), which the otolith barely
senses and which buys a smaller excursion later.  In the 0.1-10 rad/s band the cue is in phase.  The
platform motion it causes is millimetres; the acceleration spike is real and reaches the actuators.

The exact layout of Telban & Cardullo's matrices (which integral states they weight, their numerical
weights) could not be checked against the report while this module was written; the structure above
is the one the three sources share, and the weights of the preset are motionbase's (see its comments).

The platform attitude is ``[roll, pitch, yaw] = [φ, θ, ψ]`` of the channels (the design is small-angle:
the body rates are taken as Euler rates); angular velocity and acceleration are returned in the base
frame from those Euler angles, rates and accelerations (intrinsic Z-Y-X, as the washout).

Streaming and batch
-------------------
:func:`step` and :func:`run` call the same compiled kernel (one sample, or all), so their outputs are
bit-for-bit identical.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, NamedTuple

import numpy as np
from numba import njit
from pydantic import Field
from scipy import linalg, signal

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
from motionbase.cueing.perception import VestibularModel, vestibular_model
from motionbase.cueing.washout import PlatformSample, VehicleSample, platform_outputs, sample_vector
from motionbase.cueing.washout_spec import Frequency, Gain, Gravity
from motionbase.errors import ConfigError, DataError
from motionbase.motion import STANDARD_GRAVITY, PlatformMotion, VehicleMotion
from motionbase.presets.schema import Spec, ranged, validate

__all__ = [
    "CHANNELS",
    "ChannelDesign",
    "ChannelWeights",
    "OptimalCueing",
    "OptimalState",
    "design_channel",
    "initial_state",
    "load_optimal",
    "lq_gain",
    "optimal_from_dict",
    "parameters",
    "preset_names",
    "run",
    "step",
]

PRESET_FOLDER = "optimal"
CHANNELS = ("longitudinal", "lateral", "yaw", "heave")

# ----------------------------------------------------------------------------- the Riccati solution


def lq_gain(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, S: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Infinite-horizon LQ gain: minimise ``∫ xᵀQx + 2xᵀS u + uᵀR u`` subject to ``ẋ = Ax + Bu``.

    Parameters
    ----------
    A : (n, n)
    B : (n, m)
    Q : (n, n) symmetric, positive semidefinite.
    R : (m, m) symmetric, positive definite.
    S : (n, m), optional cross weight (zero by default).

    Returns
    -------
    (K, P)
        ``u = −K x`` with ``K = R⁻¹ (Bᵀ P + Sᵀ)``; ``P`` solves
        ``Aᵀ P + P A − (P B + S) R⁻¹ (Bᵀ P + Sᵀ) + Q = 0`` (``scipy.linalg.solve_continuous_are``).

    Raises
    ------
    ConfigError
        No stabilising solution (the weights leave an unstable mode undetectable).

    Examples
    --------
    ``ẋ = x + u``, cost ``x² + u²``: ``P = 1 + √2``.

    >>> K, P = lq_gain(np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]]))
    >>> round(float(P[0, 0]), 12), round(float(K[0, 0]), 12)
    (2.414213562373, 2.414213562373)
    """
    A, B, Q, R = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (A, B, Q, R))
    S = np.zeros((A.shape[0], B.shape[1])) if S is None else np.atleast_2d(np.asarray(S, dtype=float))
    try:
        P = linalg.solve_continuous_are(A, B, Q, R, s=S)
    except (np.linalg.LinAlgError, ValueError) as err:
        raise ConfigError(f"weights: the Riccati equation has no stabilising solution ({err})") from None
    K = np.linalg.solve(R, B.T @ P + S.T)
    return K, P


# ----------------------------------------------------------------------------- description


@dataclass(frozen=True)
class ChannelWeights:
    """Cost weights of one channel (see the module docstring); unused ones are ignored by the channel.

    ``force_error``, ``rate_error`` weight the perceived error; ``position_integral``, ``position``,
    ``velocity``, ``angle_integral``, ``angle``, ``angular_velocity`` the simulator states (SI: m, m/s,
    rad, rad/s); ``acceleration`` and ``angular_acceleration`` the control (must be > 0 where used).
    ``noise_break_frequency`` (rad/s, > 0) is the channel's input-noise filter ``1/(s + ω_b)``: the
    smaller, the longer the controller expects an input to last (more tilt, less translation).
    """

    force_error: float = 0.0
    rate_error: float = 0.0
    position_integral: float = 0.0
    position: float = 0.0
    velocity: float = 0.0
    acceleration: float = 1.0
    angle_integral: float = 0.0
    angle: float = 0.0
    angular_velocity: float = 0.0
    angular_acceleration: float = 1.0
    noise_break_frequency: float = 1.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(f"{name}: must be a finite number ≥ 0, got {v!r}")
            object.__setattr__(self, name, v)
        for name in ("acceleration", "angular_acceleration", "noise_break_frequency"):
            if not getattr(self, name) > 0.0:
                raise ConfigError(f"{name}: must be positive")


# Which inputs and motions each channel has: (force axis or None, rate axis or None, σ for the tilt).
_LAYOUT = {
    "longitudinal": (0, 1, 1.0),  # f_x, q → x, pitch; f_s = a + g θ
    "lateral": (1, 0, -1.0),  # f_y, p → y, roll; f_s = a − g φ
    "yaw": (None, 2, 0.0),  # r → yaw
    "heave": (2, None, 0.0),  # f_z + g → z
}


@dataclass(frozen=True, eq=False)
class ChannelDesign:
    """One channel's LQ problem and solution.

    ``A``, ``B``, ``R1``, ``R12``, ``R2``: the combined system and cost; ``H``, ``G``, ``Q``: the perceived
    error ``e = H x + G u_s`` (rows force, rate as the channel has them) and its weight; ``K``, ``P``: the gain and the
    Riccati solution; ``states``: state names; ``a_cl``, ``b_cl``: the closed loop of W(s) (inputs the
    channel's aircraft inputs); ``c_out``: rows giving the outputs (translation, angle) of the loop;
    ``inputs``, ``outputs``: their names.
    """

    A: np.ndarray
    B: np.ndarray
    R1: np.ndarray
    R12: np.ndarray
    R2: np.ndarray
    H: np.ndarray
    G: np.ndarray
    Q: np.ndarray
    K: np.ndarray
    P: np.ndarray
    states: tuple[str, ...]
    a_cl: np.ndarray
    b_cl: np.ndarray
    c_out: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    def transfer(self, output: int, inp: int) -> ContinuousFilter:
        """W(s) from input ``inp`` to output ``output`` (position or angle) as a ContinuousFilter."""
        A, b, c = self.a_cl, self.b_cl[:, inp], self.c_out[output]
        num, den = signal.ss2tf(A, b[:, None], c[None, :], np.zeros((1, 1)))
        num = num[0].copy()
        num[0] = 0.0  # D = 0: W is strictly proper
        # The leading coefficients of num are the Markov parameters c Aᵏ b (k < relative degree they vanish);
        # ss2tf leaves round-off there (1e-13), which would turn a strictly proper W into a proper one.
        # Zero those whose Markov parameter vanishes to round-off.
        scale, cak = np.linalg.norm(A, 2), c.copy()
        for k in range(len(num) - 1):
            if abs(cak @ b) > 1e-12 * np.linalg.norm(c) * np.linalg.norm(b) * scale**k:
                break
            num[1 + k] = 0.0
            cak = cak @ A
        return ContinuousFilter(tuple(num), tuple(den))

    def state_space(self) -> signal.StateSpace:
        """The continuous W(s), all inputs to all outputs, as a scipy state space."""
        return signal.StateSpace(self.a_cl, self.b_cl, self.c_out, np.zeros((self.c_out.shape[0], self.b_cl.shape[1])))


def _organ(tf: ContinuousFilter) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    A, B, C, D = signal.tf2ss(np.array(tf.num), np.array(tf.den))
    return A, B[:, 0], C[0], float(D[0, 0])


def design_channel(channel: str, weights: ChannelWeights, vestibular: VestibularModel, gravity: float) -> ChannelDesign:
    """Set up and solve one channel's LQ problem (module docstring) and close the loop into W(s).

    Parameters
    ----------
    channel : one of :data:`CHANNELS`.
    weights : ChannelWeights
        The cost weights and the input-noise break frequency.
    vestibular : VestibularModel
        Its x-axis organs serve the longitudinal channel, y lateral, z yaw and heave.
    gravity : float
        m/s².

    Returns
    -------
    ChannelDesign
    """
    if channel not in _LAYOUT:
        raise ConfigError(f"channel: must be one of {', '.join(CHANNELS)}, got {channel!r}")
    force_axis, rate_axis, sigma = _LAYOUT[channel]
    has_f, has_w = force_axis is not None, rate_axis is not None
    blocks: list[tuple[str, int]] = []  # (name, size) in state order
    if force_axis is not None:
        Ao, Bo, Co, Do = _organ(vestibular.otolith[force_axis])
        blocks.append(("otolith", Ao.shape[0]))
    if rate_axis is not None:
        Ac, Bc, Cc, Dc = _organ(vestibular.canal[rate_axis])
        blocks.append(("canal", Ac.shape[0]))
    # An integral state is in the problem only where it is weighted (unweighted, it would be an
    # undetectable mode at s = 0 and the Riccati equation would have no stabilising solution).
    int_x, int_b = weights.position_integral > 0.0, weights.angle_integral > 0.0
    if has_f:
        blocks += [("position_integral", 1)] * int_x + [("position", 1), ("velocity", 1)]
    if has_w:
        blocks += [("angle_integral", 1)] * int_b + [("angle", 1), ("angular_velocity", 1)]
    if has_f:
        blocks.append(("noise_force", 1))
    if has_w:
        blocks.append(("noise_rate", 1))
    names: list[str] = []
    index: dict[str, slice] = {}
    for name, size in blocks:
        index[name] = slice(len(names), len(names) + size)
        names += [name] if size == 1 else [f"{name}{k}" for k in range(size)]
    n, m = len(names), int(has_f) + int(has_w)
    ca, cw = 0, int(has_f)  # control columns: a_s, α_s
    A, B = np.zeros((n, n)), np.zeros((n, m))
    H, G = np.zeros((m, n)), np.zeros((m, m))  # perceived error e = H x + G u_s (rows: force, rate)
    q_e = []
    rd = np.zeros(n)
    if has_f:
        o, nf = index["otolith"], index["noise_force"].start
        pp, vp = index["position"].start, index["velocity"].start
        A[o, o], A[o, nf], B[o, ca] = Ao, Bo, -Bo
        H[0, o], H[0, nf], G[0, ca] = Co, Do, -Do
        A[pp, vp], B[vp, ca] = 1.0, 1.0
        A[nf, nf] = -weights.noise_break_frequency
        rd[[pp, vp]] = weights.position, weights.velocity
        if int_x:
            A[index["position_integral"].start, pp] = 1.0
            rd[index["position_integral"].start] = weights.position_integral
        q_e.append(weights.force_error)
    if has_w:
        c, nw, r = index["canal"], index["noise_rate"].start, cw
        pa, va = index["angle"].start, index["angular_velocity"].start
        A[c, c], A[c, nw], A[c, va] = Ac, Bc, -Bc
        H[r, c], H[r, nw], H[r, va] = Cc, Dc, -Dc
        A[pa, va], B[va, cw] = 1.0, 1.0
        A[nw, nw] = -weights.noise_break_frequency
        rd[[pa, va]] = weights.angle, weights.angular_velocity
        if int_b:
            A[index["angle_integral"].start, pa] = 1.0
            rd[index["angle_integral"].start] = weights.angle_integral
        q_e.append(weights.rate_error)
        if has_f:  # tilt coordination: f_s = a_s + σ g β enters the otolith error
            o = index["otolith"]
            A[o, pa] += -sigma * gravity * Bo
            H[0, pa] += -sigma * gravity * Do
    Q = np.diag(q_e)
    ru = ([weights.acceleration] if has_f else []) + ([weights.angular_acceleration] if has_w else [])
    R1 = H.T @ Q @ H + np.diag(rd)
    R12 = H.T @ Q @ G
    R2 = G.T @ Q @ G + np.diag(ru)
    K, P = lq_gain(A, B, R1, R2, R12)
    # W(s): the noise states are the aircraft inputs.
    noise = [index[k].start for k in ("noise_force", "noise_rate") if k in index]
    z = [i for i in range(n) if i not in noise]
    a_cl = A[np.ix_(z, z)] - B[z] @ K[:, z]
    b_cl = A[np.ix_(z, noise)] - B[z] @ K[:, noise]
    outs = ([index["position"].start] if has_f else []) + ([index["angle"].start] if has_w else [])
    c_out = np.zeros((len(outs), len(z)))
    for row, i in enumerate(outs):
        c_out[row, z.index(i)] = 1.0
    if np.any(np.linalg.eigvals(a_cl).real >= 0.0):
        raise ConfigError(f"{channel}: the optimal closed loop is not stable; raise the displacement weights")
    return ChannelDesign(
        A=A,
        B=B,
        R1=R1,
        R12=R12,
        R2=R2,
        H=H,
        G=G,
        Q=Q,
        K=K,
        P=P,
        states=tuple(names),
        a_cl=a_cl,
        b_cl=b_cl,
        c_out=c_out,
        inputs=tuple(k for k, f in (("force", has_f), ("rate", has_w)) if f),
        outputs=tuple(k for k, f in (("translation", has_f), ("angle", has_w)) if f),
    )


# The bank: one filter per (channel output, channel input).  _OUT: pose slot 0..5 it adds to;
# _IN: input slot of [f_x, f_y, f_z + g, p, q, r].
_FILTERS = (
    ("longitudinal", 0, 0, 0, 0),  # (channel, output row, input column, pose slot, input slot): x ← f_x
    ("longitudinal", 0, 1, 0, 4),  # x ← q
    ("longitudinal", 1, 0, 4, 0),  # pitch ← f_x
    ("longitudinal", 1, 1, 4, 4),  # pitch ← q
    ("lateral", 0, 0, 1, 1),  # y ← f_y
    ("lateral", 0, 1, 1, 3),  # y ← p
    ("lateral", 1, 0, 3, 1),  # roll ← f_y
    ("lateral", 1, 1, 3, 3),  # roll ← p
    ("yaw", 0, 0, 5, 5),  # yaw ← r
    ("heave", 0, 0, 2, 2),  # z ← f_z + g
)
_OUT = np.array([f[3] for f in _FILTERS], dtype=np.int64)
_IN = np.array([f[4] for f in _FILTERS], dtype=np.int64)
_OUT.setflags(write=False)
_IN.setflags(write=False)


@dataclass(frozen=True, eq=False)
class _Discrete:
    bank: FilterBank
    par: np.ndarray  # (_N_PAR,)


_K_FX, _K_FY, _K_FZ, _K_P, _K_Q, _K_R, _G, _DT, _N_PAR = range(9)


@dataclass(frozen=True)
class OptimalCueing:
    """Linear-quadratic optimal motion cueing (see the module docstring).

    Attributes
    ----------
    name, description, source : str
    longitudinal, lateral, yaw, heave : ChannelWeights
        Cost weights and input-noise break frequency of each channel.
    vestibular : str
        Vestibular-model preset name or file (:func:`~motionbase.cueing.perception.vestibular_model`).
    specific_force_gain : 3 floats
        Scale on the deviation of f from ``[0, 0, −g]`` (as the washout's).
    angular_velocity_gain : 3 floats
        Scale on the body rates.
    gravity : float
        m/s².
    """

    name: str
    longitudinal: ChannelWeights = ChannelWeights()
    lateral: ChannelWeights = ChannelWeights()
    yaw: ChannelWeights = ChannelWeights()
    heave: ChannelWeights = ChannelWeights()
    vestibular: str = "telban-cardullo-2005"
    specific_force_gain: tuple[float, float, float] = (1.0, 1.0, 1.0)
    angular_velocity_gain: tuple[float, float, float] = (1.0, 1.0, 1.0)
    gravity: float = STANDARD_GRAVITY
    description: str = ""
    source: str = ""
    _designs: dict = field(default_factory=dict, init=False, repr=False, compare=False, hash=False)
    _discrete: DiscretisationCache[_Discrete] = field(
        default_factory=DiscretisationCache, init=False, repr=False, compare=False, hash=False
    )

    def __post_init__(self) -> None:
        for ch in CHANNELS:
            if not isinstance(getattr(self, ch), ChannelWeights):
                raise ConfigError(f"{ch}: must be ChannelWeights")
        for name in ("specific_force_gain", "angular_velocity_gain"):
            v = tuple(float(c) for c in getattr(self, name))
            if len(v) != 3 or not all(math.isfinite(c) and c >= 0.0 for c in v):
                raise ConfigError(f"{name}: must be 3 finite numbers ≥ 0")
            object.__setattr__(self, name, v)
        g = float(self.gravity)
        if not (g > 0.0 and math.isfinite(g)):
            raise ConfigError(f"gravity: must be a positive number, got {g!r}")
        object.__setattr__(self, "gravity", g)

    def design(self, channel: str) -> ChannelDesign:
        """The solved LQ problem of one channel (computed once)."""
        if channel not in self._designs:
            self._designs[channel] = design_channel(
                channel, getattr(self, channel), vestibular_model(self.vestibular), self.gravity
            )
        return self._designs[channel]

    @property
    def filters(self) -> tuple[ContinuousFilter, ...]:
        """The ten W(s) filters in kernel order (x ← f_x, x ← q, pitch ← f_x, pitch ← q, y ← f_y, …)."""
        return tuple(self.design(ch).transfer(o, i) for ch, o, i, _, _ in _FILTERS)

    def discrete(self, dt: float) -> _Discrete:
        """The filters and kernel parameters for ``dt`` (computed once per ``dt`` and cached)."""
        return self._discrete.get(dt, self._discretise)

    def _discretise(self, dt: float) -> _Discrete:
        bank = filter_bank(self.filters, dt)
        par = np.empty(_N_PAR)
        par[[_K_FX, _K_FY, _K_FZ]] = self.specific_force_gain
        par[[_K_P, _K_Q, _K_R]] = self.angular_velocity_gain
        par[_G], par[_DT] = self.gravity, float(dt)
        par.setflags(write=False)
        return _Discrete(bank, par)


class OptimalState(NamedTuple):
    """Explicit state: filter states ``x`` (10, n) and last filter inputs ``u`` (10,)."""

    x: np.ndarray
    u: np.ndarray

    def copy(self) -> OptimalState:
        """A deep copy (the arrays too)."""
        return OptimalState(self.x.copy(), self.u.copy())


# ----------------------------------------------------------------------------- compiled kernel


@njit(cache=True)
def _optimal_kernel(phi, gamma_prev, gamma_now, c, du, dv, par, outs, ins, x, u, inputs, pose, vel, omega, accel, eps):
    """Optimal cueing over ``inputs`` (N, 6) ``[f_x, f_y, f_z, p, q, r]``; state ``x, u`` updated in place."""
    g, dt = par[_G], par[_DT]
    tmp = np.empty(x.shape[1])
    v = np.empty(6)
    d = np.empty((3, 6))  # value, rate, acceleration of [x, y, z, roll, pitch, yaw]
    for k in range(inputs.shape[0]):
        v[0] = par[_K_FX] * inputs[k, 0]
        v[1] = par[_K_FY] * inputs[k, 1]
        v[2] = par[_K_FZ] * (inputs[k, 2] + g)
        v[3] = par[_K_P] * inputs[k, 3]
        v[4] = par[_K_Q] * inputs[k, 4]
        v[5] = par[_K_R] * inputs[k, 5]
        d[:, :] = 0.0
        for i in range(outs.shape[0]):
            ui = v[ins[i]]
            udot = (ui - u[i]) / dt
            advance_filter(phi, gamma_prev, gamma_now, x, u, i, ui, tmp)
            u[i] = ui
            for j in range(3):
                d[j, outs[i]] += filter_output(c, du, dv, x, i, j, ui, udot)
        for a in range(3):
            pose[k, a] = d[0, a]
            vel[k, a] = d[1, a]
            accel[k, a] = d[2, a]
            pose[k, 3 + a] = d[0, 3 + a]
        # Base-frame ω, ε of R = Rz(ψ) Ry(θ) Rx(φ): ω = ψ̇ e_z + θ̇ e_θ + φ̇ e_φ.
        th, ps = d[0, 4], d[0, 5]
        phd, thd, psd = d[1, 3], d[1, 4], d[1, 5]
        phdd, thdd, psdd = d[2, 3], d[2, 4], d[2, 5]
        st, ct, sp, cp = math.sin(th), math.cos(th), math.sin(ps), math.cos(ps)
        et0, et1 = -sp, cp  # e_θ = Rz ŷ
        ef0, ef1, ef2 = cp * ct, sp * ct, -st  # e_φ = Rz Ry x̂
        omega[k, 0] = thd * et0 + phd * ef0
        omega[k, 1] = thd * et1 + phd * ef1
        omega[k, 2] = psd + phd * ef2
        det0, det1 = -psd * cp, -psd * sp  # ė_θ
        def0 = -psd * sp * ct - thd * cp * st  # ė_φ
        def1 = psd * cp * ct - thd * sp * st
        def2 = -thd * ct
        eps[k, 0] = thdd * et0 + thd * det0 + phdd * ef0 + phd * def0
        eps[k, 1] = thdd * et1 + thd * det1 + phdd * ef1 + phd * def1
        eps[k, 2] = psdd + phdd * ef2 + phd * def2


# ----------------------------------------------------------------------------- public API


def _inputs(model: OptimalCueing, v: np.ndarray) -> np.ndarray:
    """Filter inputs (10,) for one sample ``[f_x, f_y, f_z, p, q, r]``, as the kernel forms them."""
    K = np.array(model.specific_force_gain + model.angular_velocity_gain)
    s = K * (v - np.array([0.0, 0.0, -model.gravity, 0.0, 0.0, 0.0]))
    return s[_IN]


def initial_state(model: OptimalCueing, dt: float, trim: VehicleSample | None = None) -> OptimalState:
    """Initial state of the optimal filters.

    Parameters
    ----------
    model : OptimalCueing
    dt : float
        Sample interval, s.
    trim : array_like (6,) or object with ``specific_force`` and ``angular_velocity``, optional
        ``None``: at rest in 1 g forever (all states zero).  Otherwise every filter starts in the steady
        state of this constant input (e.g. a sustained climb: the tilt already holds it).

    Returns
    -------
    OptimalState

    Raises
    ------
    DataError
        ``trim`` is not 6 finite numbers.
    """
    bank = model.discrete(dt).bank
    m = len(_FILTERS)
    if trim is None:
        return OptimalState(np.zeros((m, bank.order)), np.zeros(m))
    v = sample_vector(trim)
    if v.shape != (6,) or not np.all(np.isfinite(v)):
        raise DataError("trim: must be 6 finite numbers [f_x, f_y, f_z, p, q, r]")
    u = _inputs(model, v)
    return OptimalState(bank.steady_state(u), u)


def _call(model: OptimalCueing, dt: float, s: OptimalState, inputs: np.ndarray) -> tuple[np.ndarray, ...]:
    d = model.discrete(dt)
    b = d.bank
    o = platform_outputs(inputs.shape[0])
    _optimal_kernel(b.phi, b.gamma_prev, b.gamma_now, b.c, b.du, b.dv, d.par, _OUT, _IN, s.x, s.u, inputs, *o)
    return o


def step(
    model: OptimalCueing, state: OptimalState, vehicle_sample: VehicleSample, dt: float
) -> tuple[OptimalState, PlatformSample]:
    """Advance by one sample.

    Parameters
    ----------
    model : OptimalCueing
    state : OptimalState
        From :func:`initial_state` or the previous :func:`step`; not modified.
    vehicle_sample : array_like (6,) or object with ``specific_force`` and ``angular_velocity``
        ``[f_x, f_y, f_z, p, q, r]``: specific force at the reference point (m/s², body axes, z down) and
        body rates (rad/s).
    dt : float
        Time since the previous sample, s.

    Returns
    -------
    (OptimalState, PlatformSample)

    Raises
    ------
    DataError
        ``vehicle_sample`` is not 6 numbers.
    """
    inp = sample_vector(vehicle_sample)
    if inp.shape != (6,):
        raise DataError(f"vehicle_sample: must be 6 numbers [f_x, f_y, f_z, p, q, r], got shape {inp.shape}")
    new = state.copy()
    o = _call(model, dt, new, inp.reshape(1, 6))
    return new, PlatformSample(o[0][0], o[1][0], o[2][0], o[3][0], o[4][0])


def run(
    model: OptimalCueing,
    motion: VehicleMotion,
    state: OptimalState | None = None,
    *,
    trim: bool = False,
    return_state: bool = False,
) -> PlatformMotion | tuple[PlatformMotion, OptimalState]:
    """Optimal motion cueing of a whole vehicle-motion series (identical to :func:`step` in a loop).

    Parameters
    ----------
    model : OptimalCueing
    motion : VehicleMotion
        Uniformly sampled.
    state : OptimalState, optional
        Start state; default :func:`initial_state` (at rest, or trimmed on the first sample if ``trim``).
    trim : bool
        Start in the steady state of the first sample (ignored if ``state`` is given).
    return_state : bool
        Also return the final state.

    Returns
    -------
    PlatformMotion, or (PlatformMotion, OptimalState) with ``return_state``.

    Raises
    ------
    DataError
        ``motion.t`` is not uniformly sampled.

    Examples
    --------
    A sustained 2 m/s² surge from t = 1 s: the platform moves forward and returns to neutral, and the
    nose-up tilt carries the force (the preset scales it by 0.5; its steady tilt is 93 % of the
    5.85° that would carry 1 m/s² in full).

    >>> t = np.arange(0.0, 40.0, 0.01)
    >>> f = np.tile([0.0, 0.0, -STANDARD_GRAVITY], (t.size, 1))
    >>> f[t >= 1.0, 0] = 2.0
    >>> still = np.zeros((t.size, 3))
    >>> platform = run(load_optimal("lq-hexapod"), VehicleMotion(t, f, still, still, still))
    >>> bool(platform.pose[:, 0].max() > 0.0), bool(abs(platform.pose[-1, 0]) < 0.01)
    (True, True)
    >>> round(math.degrees(platform.pose[-1, 4]), 1)
    5.4
    """
    dt = uniform_dt(motion.t)
    if state is None:
        first = np.concatenate([motion.specific_force[0], motion.angular_velocity[0]])
        state = initial_state(model, dt, first if trim else None)
    s = state.copy()
    inputs = np.ascontiguousarray(np.concatenate([motion.specific_force, motion.angular_velocity], axis=1))
    o = _call(model, dt, s, inputs)
    platform = PlatformMotion(
        t=motion.t, pose=o[0], velocity=o[1], angular_velocity=o[2], acceleration=o[3], angular_acceleration=o[4]
    )
    return (platform, s) if return_state else platform


def parameters(model: OptimalCueing) -> dict[str, Any]:
    """JSON-ready description of the model: weights, gains, and each channel's optimal gain K."""
    out: dict[str, Any] = {
        "kind": "optimal",
        "name": model.name,
        "description": model.description,
        "source": model.source,
        "vestibular": model.vestibular,
        "specific_force_gain": list(model.specific_force_gain),
        "angular_velocity_gain": list(model.angular_velocity_gain),
        "gravity": model.gravity,
    }
    for ch in CHANNELS:
        w = getattr(model, ch)
        d = model.design(ch)
        out[ch] = {
            "weights": {k: getattr(w, k) for k in w.__dataclass_fields__},
            "states": list(d.states),
            "gain": d.K.tolist(),
            "closed_loop_poles": sorted(
                ([float(p.real), float(p.imag)] for p in np.linalg.eigvals(d.a_cl)), key=lambda p: p[0]
            ),
        }
    return out


# ----------------------------------------------------------------------------- TOML schema and loading

# Cost weights (SI units of the weighted quantity): 0 drops the term; beyond 1e8 a weight is a unit slip.
Weight = Annotated[float, ranged(0.0, 1e8, "", "0 drops the term; above 1e8 a weight swamps every other (a unit slip)")]
ControlWeight = Annotated[
    float, ranged(0.0, 1e8, "", "the control needs a positive cost; above 1e8 it is a unit slip", lo_open=True)
]
# Gains, frequencies and gravity: the classical washout's ranges (washout_spec), one definition.
Gains = Annotated[list[Gain], Field(min_length=3, max_length=3)]


class _Weights(Spec):
    noise_break_frequency: Frequency

    def weights(self) -> ChannelWeights:
        return ChannelWeights(**{k: float(v) for k, v in self.model_dump().items()})


class TiltChannelSpec(_Weights):
    """Longitudinal or lateral: translation with tilt coordination."""

    force_error: Weight
    rate_error: Weight
    position_integral: Weight = 0.0
    position: Weight = 0.0
    velocity: Weight = 0.0
    acceleration: ControlWeight
    angle: Weight = 0.0
    angular_velocity: Weight = 0.0
    angular_acceleration: ControlWeight


class YawChannelSpec(_Weights):
    """Yaw: rotation, canal only."""

    rate_error: Weight
    angle_integral: Weight = 0.0
    angle: Weight = 0.0
    angular_velocity: Weight = 0.0
    angular_acceleration: ControlWeight


class HeaveChannelSpec(_Weights):
    """Heave: translation, otolith only."""

    force_error: Weight
    position_integral: Weight = 0.0
    position: Weight = 0.0
    velocity: Weight = 0.0
    acceleration: ControlWeight


class InputSpec(Spec):
    """Scale on the vehicle's motion (specific force about 1 g)."""

    specific_force_gain: Gains = [1.0, 1.0, 1.0]
    angular_velocity_gain: Gains = [1.0, 1.0, 1.0]


class OptimalSpec(Spec):
    """An optimal-cueing description (``presets/optimal/*.toml``)."""

    kind: str = "optimal"
    name: str
    description: str = ""
    source: str = ""
    vestibular: str = "telban-cardullo-2005"
    gravity: Gravity = STANDARD_GRAVITY
    input: InputSpec = InputSpec()
    longitudinal: TiltChannelSpec
    lateral: TiltChannelSpec
    yaw: YawChannelSpec
    heave: HeaveChannelSpec

    def model_arguments(self) -> dict[str, Any]:
        """Keyword arguments of :class:`OptimalCueing`."""
        return dict(
            name=self.name,
            description=self.description,
            source=self.source,
            vestibular=self.vestibular,
            gravity=float(self.gravity),
            specific_force_gain=tuple(float(c) for c in self.input.specific_force_gain),
            angular_velocity_gain=tuple(float(c) for c in self.input.angular_velocity_gain),
            **{ch: getattr(self, ch).weights() for ch in CHANNELS},
        )


def optimal_from_dict(data: dict, where: str = "optimal cueing") -> OptimalCueing:
    """Validate a parsed TOML document against :class:`OptimalSpec` and build the model.

    Raises
    ------
    ConfigError
        ``where: field.path: what is wrong`` (one line).
    """
    spec = validate(OptimalSpec, data, where)
    if spec.kind != "optimal":
        raise ConfigError(f"{where}: kind: must be 'optimal', got {spec.kind!r}")
    try:
        vestibular_model(spec.vestibular)
    except ConfigError as err:
        raise ConfigError(f"{where}: vestibular: {err}") from None
    model = OptimalCueing(**spec.model_arguments())
    for ch in CHANNELS:
        try:
            model.design(ch)
        except ConfigError as err:
            raise ConfigError(f"{where}: {ch}: {err}") from None
    return model


def preset_names() -> list[str]:
    """Names of the built-in optimal-cueing presets."""
    return presets.preset_names(PRESET_FOLDER)


def load_optimal(name_or_path: str | Path) -> OptimalCueing:
    """Load a built-in optimal-cueing preset by name (``lq-hexapod``) or a TOML file by path.

    Raises
    ------
    ConfigError
        Unknown preset, unreadable file, invalid TOML or an invalid description (naming the field).

    Examples
    --------
    >>> model = load_optimal("lq-hexapod")
    >>> model.design("longitudinal").states[:2]
    ('otolith0', 'otolith1')
    """
    data, where = presets.load_toml(PRESET_FOLDER, name_or_path, "optimal cueing")
    return optimal_from_dict(data, where)
