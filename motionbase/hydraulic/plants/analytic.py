"""Analytic rigid-body plant: forward dynamics of the Stewart platform in platform coordinates.

Model
-----
Generalised coordinates are the platform pose ``q = [x, y, z, roll, pitch,
yaw]`` (offset from neutral); generalised velocities the twist ``ẋ = [v; ω]``
of the {P} origin in {B}.  The Newton-Euler wrench of
:func:`motionbase.platform.dynamics.required_wrench_kernel` — platform (and payload)
plus, unless actuator masses are neglected, each leg's cylinder swinging about
its base joint and piston sliding in it — is affine in the twist rate::

    W(q, ẋ, ẍ) = M(q) ẍ + b(q, ẋ)

so the equations of motion ``M(q) ẍ = Jᵀ P − b(q, ẋ)`` (``Jᵀ P`` is the wrench
of the extension forces, eq. 38) are assembled from that one kernel: ``b`` is
``W`` at ``ẍ = 0``, ``M`` is its acceleration-linear part written out
(:func:`motionbase.platform.dynamics.mass_matrix_kernel`; a test checks it against the
unit-vector method of M. W. Walker and D. E. Orin, "Efficient dynamic computer simulation
of robotic mechanisms", *J. Dyn. Sys. Meas. Control* 104, 1982: column k of ``M`` is ``W``
at ``ẋ = 0``, ``ẍ = e_k`` with gravity off).  Orientation is integrated through the Euler rates
``φ̇ = E(φ)⁻¹ ω`` (paper 002 eq. 3), singular only at pitch ±90°.

Approximations (the same ones the MuJoCo plant makes, so that the two agree):
legs are axisymmetric rigid bodies on frictionless spherical joints with no
spin about their axes; joints are ideal (no compliance, no backlash); the oil
column is rigid (the actuator force is an input); leg inertias are estimated by
:func:`motionbase.platform.dynamics.leg_mass_properties`.  Only a rigidly fixed payload
is supported here (the pendulum payload of cases L and M exists in the MuJoCo
plant only).

Integrator
----------
Classical fixed-step RK4, forces held constant over the step (zero-order hold,
as from a digital controller); a step longer than ``model.max_step`` is split
into equal substeps.  State is the plain array ``[pose (6), twist (6)]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from motionbase.errors import ConfigError, SingularityError
from motionbase.motion import STANDARD_GRAVITY
from motionbase.platform.dynamics import (
    DEFAULT_LEG_RADIUS,
    DynamicsModel,
    dynamics_model,
    mass_matrix_kernel,
    pose_geometry,
    pose_geometry_arrays,
    required_wrench_kernel,
)
from motionbase.platform.kinematics import actuator_velocity_kernel, jacobian_rows_kernel, solve6
from motionbase.platform.rig import StewartRig
from motionbase.rotations import ANGLE_INDEX_CODE, AXES_CODE, elementary_into, mm3

#: Default longest integration step, s.
DEFAULT_MAX_STEP = 1e-3

#: Mass-matrix pivot ratio below which the state is declared singular.
_SINGULAR = 1e-12


@dataclass(frozen=True, eq=False)
class AnalyticModel:
    """Immutable description of the analytic plant.

    Attributes
    ----------
    dynamics : the Newton-Euler model (``legs is None`` when actuator masses are neglected).
    max_step : longest RK4 step, s; longer ``dt`` are split into substeps.
    """

    dynamics: DynamicsModel
    max_step: float = DEFAULT_MAX_STEP

    @property
    def rig(self) -> StewartRig:
        return self.dynamics.rig


def analytic_model(
    rig: StewartRig,
    *,
    actuator_masses: bool = True,
    payload: bool = True,
    leg_radius: float = DEFAULT_LEG_RADIUS,
    gravity: float = STANDARD_GRAVITY,
    max_step: float = DEFAULT_MAX_STEP,
) -> AnalyticModel:
    """The analytic plant of ``rig``.

    Parameters
    ----------
    actuator_masses : include the cylinders' and pistons' inertia (paper 002 Table 1:
        ``False`` in cases A and C).
    payload : carry ``rig.payload`` rigidly (case K when the rig has a 50 kg payload).
    leg_radius : radius of the solid cylinders the leg inertias are estimated from, m.
    gravity : m/s² along +z of {B}.
    max_step : longest RK4 step, s.
    """
    if not max_step > 0:
        raise ConfigError(f"max_step must be positive, got {max_step!r}")
    dyn = dynamics_model(rig, payload=payload, leg_masses=actuator_masses, leg_radius=leg_radius, gravity=gravity)
    return AnalyticModel(dyn, float(max_step))


class PlantOutput(NamedTuple):
    """What the plant's sensors measure after a step."""

    lengths: np.ndarray  # (6,) m
    velocities: np.ndarray  # (6,) m/s


# ----------------------------------------------------------------------------- kernels


@njit(cache=True)
def euler_rates_kernel(code: int, angles: np.ndarray, omega: np.ndarray, out: np.ndarray) -> None:
    """Scalar kernel: Euler rates ``φ̇ = E(φ)⁻¹ ω`` (3,) into ``out``, E the fixed-frame matrix of
    paper 002 eq. 3, any sequence (``code`` from :func:`motionbase.rotations.sequence_code`)."""
    euler_rates_work(code, angles, omega, out, np.empty((4, 3, 3)))


@njit(cache=True)
def euler_rates_work(code: int, angles: np.ndarray, omega: np.ndarray, out: np.ndarray, work: np.ndarray) -> None:
    """:func:`euler_rates_kernel` with its (4, 3, 3) work space given (allocates nothing)."""
    axes = AXES_CODE[code]
    idx = ANGLE_INDEX_CODE[code]
    F0, F1, F01, E = work[0], work[1], work[2], work[3]
    elementary_into(axes[0], angles[idx[0]], F0)
    elementary_into(axes[1], angles[idx[1]], F1)
    mm3(F0, F1, F01)
    E[:, :] = 0.0
    E[axes[0], idx[0]] = 1.0
    for i in range(3):
        E[i, idx[1]] = F0[i, axes[1]]
        E[i, idx[2]] = F01[i, axes[2]]
    # Cramer's rule
    c00 = E[1, 1] * E[2, 2] - E[1, 2] * E[2, 1]
    c01 = E[1, 2] * E[2, 0] - E[1, 0] * E[2, 2]
    c02 = E[1, 0] * E[2, 1] - E[1, 1] * E[2, 0]
    det = E[0, 0] * c00 + E[0, 1] * c01 + E[0, 2] * c02
    inv = F0  # F0 is no longer needed: reuse it for the adjugate
    inv[0, 0] = c00
    inv[1, 0] = c01
    inv[2, 0] = c02
    inv[0, 1] = E[0, 2] * E[2, 1] - E[0, 1] * E[2, 2]
    inv[1, 1] = E[0, 0] * E[2, 2] - E[0, 2] * E[2, 0]
    inv[2, 1] = E[0, 1] * E[2, 0] - E[0, 0] * E[2, 1]
    inv[0, 2] = E[0, 1] * E[1, 2] - E[0, 2] * E[1, 1]
    inv[1, 2] = E[0, 2] * E[1, 0] - E[0, 0] * E[1, 2]
    inv[2, 2] = E[0, 0] * E[1, 1] - E[0, 1] * E[1, 0]
    for i in range(3):
        out[i] = (inv[i, 0] * omega[0] + inv[i, 1] * omega[1] + inv[i, 2] * omega[2]) / det


@njit(cache=True)
def roll_pitch_yaw_rates_kernel(R: np.ndarray, omega: np.ndarray, out: np.ndarray) -> None:
    """Scalar kernel: :func:`euler_rates_kernel` for ``"roll-pitch-yaw"`` from the rotation matrix
    ``R = Rz(ψ) Ry(θ) Rx(φ)`` itself (no trigonometry): with ``c = cos θ = √(R00² + R10²)``,

        φ̇ = (R00 ωx + R10 ωy) / c²,   θ̇ = (R00 ωy − R10 ωx) / c,   ψ̇ = ωz − R20 φ̇

    (``R00 = cψ cθ``, ``R10 = sψ cθ``, ``R20 = −sθ`` in paper 002 eq. 3's inverse).
    """
    c2 = R[0, 0] * R[0, 0] + R[1, 0] * R[1, 0]
    roll_rate = (R[0, 0] * omega[0] + R[1, 0] * omega[1]) / c2
    out[0] = roll_rate
    out[1] = (R[0, 0] * omega[1] - R[1, 0] * omega[0]) / math.sqrt(c2)
    out[2] = omega[2] - R[2, 0] * roll_rate


@njit(cache=True)
def _mass_and_bias(body, legs, gravity, R, arms, units, lengths, twist, M, bias) -> None:
    """Mass matrix ``M`` (6, 6) and bias wrench ``b`` (6,) of the Newton-Euler model:
    ``b`` is the wrench kernel at zero twist rate, ``M`` its acceleration-linear part
    (:func:`motionbase.platform.dynamics.mass_matrix_kernel`)."""
    required_wrench_kernel(body, legs, gravity, R, arms, units, lengths, twist, np.zeros(6), bias)
    mass_matrix_kernel(body, legs, R, arms, units, lengths, M)


#: Length of the work space of :func:`forward_dynamics_work`: R, arms, units, lengths, leg
#: vectors, M, J, bias, rhs, acceleration and the Euler-rate work space.
FORWARD_DYNAMICS_WORK = 9 + 18 + 18 + 6 + 18 + 36 + 36 + 6 + 6 + 6 + 36


@njit(cache=True)
def forward_dynamics_kernel(
    code: int,
    base: np.ndarray,
    plat: np.ndarray,
    neutral: np.ndarray,
    body: np.ndarray,
    legs: np.ndarray,
    gravity: np.ndarray,
    state: np.ndarray,
    net_forces: np.ndarray,
    deriv: np.ndarray,
) -> float:
    """Scalar kernel: ``deriv = d/dt [pose, twist]`` under net extension forces ``P`` (6,).

    Returns the pivot ratio of the mass-matrix solve (≈0 when singular).
    """
    work = np.empty(FORWARD_DYNAMICS_WORK)
    return forward_dynamics_work(code, base, plat, neutral, body, legs, gravity, state, net_forces, deriv, work)


@njit(cache=True)
def forward_dynamics_work(
    code: int,
    base: np.ndarray,
    plat: np.ndarray,
    neutral: np.ndarray,
    body: np.ndarray,
    legs: np.ndarray,
    gravity: np.ndarray,
    state: np.ndarray,
    net_forces: np.ndarray,
    deriv: np.ndarray,
    work: np.ndarray,
) -> float:
    """:func:`forward_dynamics_kernel` in a given work space (:data:`FORWARD_DYNAMICS_WORK`
    floats), allocating nothing: what the RK4 step calls four times per step."""
    R = work[0:9].reshape((3, 3))
    arms = work[9:27].reshape((6, 3))
    units = work[27:45].reshape((6, 3))
    lengths = work[45:51]
    leg_vectors = work[51:69].reshape((6, 3))
    M = work[69:105].reshape((6, 6))
    J = work[105:141].reshape((6, 6))
    bias = work[141:147]
    rhs = work[147:153]
    acc = work[153:159]
    euler = work[159:195].reshape((4, 3, 3))
    pose = state[:6]
    twist = state[6:]
    pose_geometry(code, base, plat, neutral, pose, R, arms, units, lengths, leg_vectors)
    _mass_and_bias(body, legs, gravity, R, arms, units, lengths, twist, M, bias)
    # rhs = Jᵀ P − b (eq. 38, extension forces positive)
    jacobian_rows_kernel(arms, units, J)
    for i in range(6):
        f = -bias[i]
        for j in range(6):
            f += J[j, i] * net_forces[j]
        rhs[i] = f
    ratio = solve6(M, rhs, acc)
    deriv[0], deriv[1], deriv[2] = twist[0], twist[1], twist[2]
    if code == 0:
        roll_pitch_yaw_rates_kernel(R, twist[3:], deriv[3:6])
    else:
        euler_rates_work(code, pose[3:], twist[3:], deriv[3:6], euler)
    for i in range(6):
        deriv[6 + i] = acc[i]
    return ratio


@njit(cache=True)
def step_kernel(
    code: int,
    base: np.ndarray,
    plat: np.ndarray,
    neutral: np.ndarray,
    body: np.ndarray,
    legs: np.ndarray,
    gravity: np.ndarray,
    state: np.ndarray,
    net_forces: np.ndarray,
    dt: float,
    substeps: int,
    out: np.ndarray,
) -> float:
    """Scalar kernel: ``substeps`` RK4 steps of ``dt / substeps`` from ``state`` into ``out`` (12,).

    Returns the smallest mass-matrix pivot ratio met (≈0 when singular).
    """
    h = dt / substeps
    y = state.copy()
    k = np.empty((4, 12))
    k1, k2, k3, k4 = k[0], k[1], k[2], k[3]
    tmp = np.empty(12)
    work = np.empty(FORWARD_DYNAMICS_WORK)
    worst = 1.0
    for _ in range(substeps):
        worst = min(
            worst, forward_dynamics_work(code, base, plat, neutral, body, legs, gravity, y, net_forces, k1, work)
        )
        for i in range(12):
            tmp[i] = y[i] + 0.5 * h * k1[i]
        worst = min(
            worst, forward_dynamics_work(code, base, plat, neutral, body, legs, gravity, tmp, net_forces, k2, work)
        )
        for i in range(12):
            tmp[i] = y[i] + 0.5 * h * k2[i]
        worst = min(
            worst, forward_dynamics_work(code, base, plat, neutral, body, legs, gravity, tmp, net_forces, k3, work)
        )
        for i in range(12):
            tmp[i] = y[i] + h * k3[i]
        worst = min(
            worst, forward_dynamics_work(code, base, plat, neutral, body, legs, gravity, tmp, net_forces, k4, work)
        )
        for i in range(12):
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    for i in range(12):
        out[i] = y[i]
    return worst


@njit(cache=True)
def measure_kernel(
    code: int,
    base: np.ndarray,
    plat: np.ndarray,
    neutral: np.ndarray,
    state: np.ndarray,
    lengths: np.ndarray,
    velocities: np.ndarray,
) -> None:
    """Scalar kernel: actuator lengths (eq. 7) and velocities ``L̇ = J ẋ`` (eq. 16) of a state."""
    _, arms, units, L = pose_geometry_arrays(code, base, plat, neutral, state[:6])
    lengths[:] = L
    actuator_velocity_kernel(arms, units, L, state[6:], velocities, np.empty(6), False)


@njit(cache=True)
def response_kernel(
    code: int,
    base: np.ndarray,
    plat: np.ndarray,
    neutral: np.ndarray,
    body: np.ndarray,
    legs: np.ndarray,
    gravity: np.ndarray,
    state: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
) -> float:
    """Scalar kernel: ``L̈ = A P + b`` at a state, for net extension forces P.

    ``A = J M⁻¹ Jᵀ`` and ``b = c − J M⁻¹ b_w``, with ``b_w`` the bias wrench and
    ``c_j = u̇_jᵀ l̇_j + u_jᵀ ω̃ω̃ s_j`` the velocity-product part of eq. 22.
    Returns the smallest pivot ratio of the solves.
    """
    M = np.empty((6, 6))
    Mw = np.empty((6, 6))
    bias = np.empty(6)
    J = np.empty((6, 6))
    rhs = np.empty(6)
    x = np.empty(6)
    ldot = np.empty(6)
    products = np.empty(6)
    twist = state[6:]
    R, arms, units, lengths = pose_geometry_arrays(code, base, plat, neutral, state[:6])
    _mass_and_bias(body, legs, gravity, R, arms, units, lengths, twist, M, bias)
    jacobian_rows_kernel(arms, units, J)
    actuator_velocity_kernel(arms, units, lengths, twist, ldot, products, True)
    worst = 1.0
    # columns of M⁻¹ Jᵀ, then A = J (M⁻¹ Jᵀ)
    MiJt = np.empty((6, 6))
    for k in range(7):
        Mw[:, :] = M
        if k < 6:
            for i in range(6):
                rhs[i] = J[k, i]
        else:
            for i in range(6):
                rhs[i] = -bias[i]
        worst = min(worst, solve6(Mw, rhs, x))
        if k < 6:
            for i in range(6):
                MiJt[i, k] = x[i]
    for j in range(6):
        for k in range(6):
            acc = 0.0
            for i in range(6):
                acc += J[j, i] * MiJt[i, k]
            A[j, k] = acc
        acc = products[j]
        for i in range(6):
            acc += J[j, i] * x[i]
        b[j] = acc
    return worst


@njit(cache=True)
def _simulate_kernel(code, base, plat, neutral, body, legs, gravity, state, net_forces, dt, substeps, states):
    worst = 1.0
    y = state.copy()
    for n in range(net_forces.shape[0]):
        worst = min(
            worst,
            step_kernel(code, base, plat, neutral, body, legs, gravity, y, net_forces[n], dt, substeps, states[n]),
        )
        y[:] = states[n]
    return worst


# ----------------------------------------------------------------------------- Python API


def initial_state(pose: ArrayLike | None = None, twist: ArrayLike | None = None) -> np.ndarray:
    """Plant state ``[pose, twist]`` (12,); defaults neutral and at rest."""
    state = np.zeros(12)
    if pose is not None:
        state[:6] = np.asarray(pose, dtype=float).reshape(6)
    if twist is not None:
        state[6:] = np.asarray(twist, dtype=float).reshape(6)
    return state


def _net(forces, friction) -> np.ndarray:
    P = np.asarray(forces, dtype=float)
    if friction is not None:
        P = P - np.asarray(friction, dtype=float)
    return np.ascontiguousarray(P)


def substep_count(model: AnalyticModel, dt: float) -> int:
    """RK4 steps per ``dt``: the fewest no longer than ``model.max_step``."""
    if not dt > 0:
        raise ConfigError(f"dt must be positive, got {dt!r}")
    return max(1, math.ceil(dt / model.max_step - 1e-9))


def _check(ratio: float) -> None:
    if not ratio > _SINGULAR:
        raise SingularityError(f"analytic plant: the mass matrix became singular (pivot ratio {ratio:.2g})")


def measure(model: AnalyticModel, state: np.ndarray) -> PlantOutput:
    """Actuator lengths and velocities of a state."""
    lengths, velocities = np.empty(6), np.empty(6)
    d = model.dynamics.kernel_args
    measure_kernel(d[0], d[1], d[2], d[3], np.ascontiguousarray(state, dtype=float), lengths, velocities)
    return PlantOutput(lengths, velocities)


def forward_dynamics(
    model: AnalyticModel, state: np.ndarray, forces: ArrayLike, friction: ArrayLike | None = None
) -> np.ndarray:
    """Twist rate ``[a; ε]`` (6,) of a state under extension ``forces`` less ``friction``."""
    deriv = np.empty(12)
    ratio = forward_dynamics_kernel(
        *model.dynamics.kernel_args, np.ascontiguousarray(state, dtype=float), _net(forces, friction), deriv
    )
    _check(ratio)
    return deriv[6:]


def actuator_response(model: AnalyticModel, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(A, b)`` with actuator accelerations ``L̈ = A P + b`` at ``state`` for net forces P.

    A stuck actuator's friction (paper 002 eq. 39) is the force that keeps its
    ``l̈`` at zero; this affine map is what a caller needs to find it.
    """
    A, b = np.empty((6, 6)), np.empty(6)
    _check(response_kernel(*model.dynamics.kernel_args, np.ascontiguousarray(state, dtype=float), A, b))
    return A, b


def step(
    model: AnalyticModel, state: np.ndarray, forces: ArrayLike, dt: float, friction: ArrayLike | None = None
) -> tuple[np.ndarray, PlantOutput]:
    """Advance the plant ``dt`` seconds under constant forces (RK4, see module docstring).

    Parameters
    ----------
    state : (12,) ``[pose, twist]``.
    forces : (6,) actuator extension forces ``P^H``, N.
    friction : (6,) friction forces ``P^F`` (positive along +l̇), N; subtracted.

    Returns
    -------
    state : (12,) the new state.
    output : :class:`PlantOutput`, lengths and velocities at the new state.
    """
    out = np.empty(12)
    ratio = step_kernel(
        *model.dynamics.kernel_args,
        np.ascontiguousarray(state, dtype=float),
        _net(forces, friction),
        float(dt),
        substep_count(model, dt),
        out,
    )
    _check(ratio)
    return out, measure(model, out)


def simulate(
    model: AnalyticModel, state: np.ndarray, forces: ArrayLike, dt: float, friction: ArrayLike | None = None
) -> np.ndarray:
    """Open-loop run under a force series (N, 6), one :func:`step` per row.

    Returns the states (N, 12) after each step (equal to stepping sample by sample).
    """
    P = np.atleast_2d(_net(forces, friction))
    states = np.empty((P.shape[0], 12))
    ratio = _simulate_kernel(
        *model.dynamics.kernel_args,
        np.ascontiguousarray(state, dtype=float),
        np.ascontiguousarray(P),
        float(dt),
        substep_count(model, dt),
        states,
    )
    _check(ratio)
    return states


class AnalyticPlant:
    """Stateful wrapper of the analytic plant implementing :class:`motionbase.hydraulic.plants.Plant`."""

    def __init__(self, model: AnalyticModel, pose: np.ndarray | None = None, twist: np.ndarray | None = None) -> None:
        self.model = model
        self.rig = model.rig
        self._args = model.dynamics.kernel_args
        self.reset(pose, twist)

    @property
    def time(self) -> float:
        return self._time

    @property
    def state(self) -> np.ndarray:
        """Copy of the state ``[pose, twist]``."""
        return self._state.copy()

    def reset(self, pose: np.ndarray | None = None, twist: np.ndarray | None = None) -> None:
        self._state = initial_state(pose, twist)
        self._next = np.empty(12)
        self._lengths, self._velocities = np.empty(6), np.empty(6)
        self._time = 0.0
        self._measure()

    def _measure(self) -> None:
        a = self._args
        measure_kernel(a[0], a[1], a[2], a[3], self._state, self._lengths, self._velocities)

    def step(self, forces: np.ndarray, dt: float, friction: np.ndarray | None = None) -> None:
        ratio = step_kernel(
            *self._args, self._state, _net(forces, friction), float(dt), substep_count(self.model, dt), self._next
        )
        _check(ratio)
        self._state, self._next = self._next, self._state
        self._time += dt
        self._measure()

    def load_state(self, state: np.ndarray, time: float) -> None:
        """Continue from ``state`` ``[pose, twist]`` (12,) at ``time`` s (a compiled loop hands its state back)."""
        self._state = np.array(state, dtype=float).reshape(12)
        self._time = float(time)
        self._measure()

    def actuator_response(self) -> tuple[np.ndarray, np.ndarray]:
        return actuator_response(self.model, self._state)

    def lengths(self) -> np.ndarray:
        return self._lengths.copy()

    def velocities(self) -> np.ndarray:
        return self._velocities.copy()

    def pose(self) -> np.ndarray:
        return self._state[:6].copy()

    def twist(self) -> np.ndarray:
        return self._state[6:].copy()


__all__ = [
    "AnalyticModel",
    "AnalyticPlant",
    "PlantOutput",
    "actuator_response",
    "analytic_model",
    "euler_rates_kernel",
    "forward_dynamics",
    "FORWARD_DYNAMICS_WORK",
    "forward_dynamics_kernel",
    "forward_dynamics_work",
    "euler_rates_work",
    "initial_state",
    "measure",
    "measure_kernel",
    "response_kernel",
    "roll_pitch_yaw_rates_kernel",
    "simulate",
    "step",
    "step_kernel",
    "substep_count",
]
