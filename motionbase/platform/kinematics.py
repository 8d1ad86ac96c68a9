"""Stewart-platform kinematics (paper 002 §2, paper 000 §2.3).

Inverse kinematics maps platform motion to actuator motion and is vectorised
over N poses; forward kinematics solves the length equations by Newton-Raphson
(paper 002 eqs. 24-32) in a compiled kernel, then recovers platform velocity and
acceleration from the linear systems of eqs. 33-34.

The scalar kernels here are the one implementation of the Jacobian rows (eq. 17,
:func:`jacobian_rows_kernel`), actuator velocities and eq. 22's velocity-product
term (:func:`actuator_velocity_kernel`) and eqs. 33-34
(:func:`forward_velocity_kernel`, :func:`forward_acceleration_kernel`,
:func:`forward_rates_kernel`); the batch functions below, the inverse dynamics
(:mod:`motionbase.platform.dynamics`) and the analytic plant call them.

A *pose* is the offset of the platform frame {P} from neutral,
``[x, y, z, roll, pitch, yaw]`` (m, rad), with orientation in the Euler sequence
named by ``sequence`` (default intrinsic Z-Y-X, "roll-pitch-yaw").
:func:`pose_to_transform` is the one function that turns a pose into the
position ``r`` of the {P} origin in {B} and the rotation ``R`` ({P} → {B}).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from motionbase.errors import ConvergenceError, DataError, SingularityError, UnreachableError
from motionbase.motion import PlatformMotion
from motionbase.platform.rig import StewartRig
from motionbase.rotations import (
    ROLL_PITCH_YAW,
    euler_to_matrix,
    rotation_and_partials,
    rotation_into,
    sequence_code,
    skew,
)


def pose_to_transform(
    rig: StewartRig, pose: np.ndarray, sequence: str = ROLL_PITCH_YAW
) -> tuple[np.ndarray, np.ndarray]:
    """Position ``r`` (…, 3) of the {P} origin in {B} and rotation ``R`` (…, 3, 3) of a pose."""
    pose = np.asarray(pose, dtype=float)
    return rig.neutral_position + pose[..., :3], euler_to_matrix(pose[..., 3:], sequence)


@dataclass(frozen=True, eq=False)
class InverseKinematics:
    """Inverse kinematics of N poses (paper 002 eqs. 6-8).

    Attributes
    ----------
    position : (N, 3) r, {P} origin in {B}.
    rotation : (N, 3, 3) R, {P} → {B}.
    arms : (N, 6, 3) s_j = R s_j⁽¹⁾, platform joints relative to the {P} origin, in {B}.
    legs : (N, 6, 3) l_j = r + R s_j⁽¹⁾ − d_j (eq. 6).
    lengths : (N, 6) l_j = |l_j| (eq. 7).
    units : (N, 6, 3) u_j = l_j / l_j (eq. 8).
    """

    position: np.ndarray
    rotation: np.ndarray
    arms: np.ndarray
    legs: np.ndarray
    lengths: np.ndarray
    units: np.ndarray


@njit(cache=True)
def pose_legs_kernel(
    px: float,
    py: float,
    pz: float,
    R: np.ndarray,
    base: np.ndarray,
    plat: np.ndarray,
    arms: np.ndarray,
    legs: np.ndarray,
    lengths: np.ndarray,
    units: np.ndarray,
    full: bool,
) -> None:
    """Eqs. 6-8 of one pose (platform origin ``(px, py, pz)`` and ``R`` in {B}), allocating nothing.

    Fills lengths (6,) and, with ``full``, arms s_j = R s_j⁽¹⁾, legs and units (6, 3) (otherwise
    those may be dummies of any 2-D shape).
    """
    for j in range(6):
        a0 = R[0, 0] * plat[j, 0] + R[0, 1] * plat[j, 1] + R[0, 2] * plat[j, 2]
        a1 = R[1, 0] * plat[j, 0] + R[1, 1] * plat[j, 1] + R[1, 2] * plat[j, 2]
        a2 = R[2, 0] * plat[j, 0] + R[2, 1] * plat[j, 1] + R[2, 2] * plat[j, 2]
        v0 = px + a0 - base[j, 0]
        v1 = py + a1 - base[j, 1]
        v2 = pz + a2 - base[j, 2]
        length = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        lengths[j] = length
        if full:
            arms[j, 0], arms[j, 1], arms[j, 2] = a0, a1, a2
            legs[j, 0], legs[j, 1], legs[j, 2] = v0, v1, v2
            units[j, 0], units[j, 1], units[j, 2] = v0 / length, v1 / length, v2 / length


@njit(cache=True)
def ik_kernel(
    position: np.ndarray,
    rotation: np.ndarray,
    base: np.ndarray,
    plat: np.ndarray,
    arms: np.ndarray,
    legs: np.ndarray,
    lengths: np.ndarray,
    units: np.ndarray,
    full: bool,
) -> None:
    """Eqs. 6-8 for every pose and leg (:func:`pose_legs_kernel` per pose).

    With ``full`` false only the lengths are stored (arms, legs, units may then
    be dummies of any shape): the cheap path for lengths-only callers.
    """
    dummy = np.empty((1, 1))
    for n in range(position.shape[0]):
        if full:
            pose_legs_kernel(
                position[n, 0], position[n, 1], position[n, 2], rotation[n], base, plat,
                arms[n], legs[n], lengths[n], units[n], True,
            )  # fmt: skip
        else:
            pose_legs_kernel(
                position[n, 0], position[n, 1], position[n, 2], rotation[n], base, plat,
                dummy, dummy, lengths[n], dummy, False,
            )  # fmt: skip


def inverse_kinematics_transform(rig: StewartRig, position: np.ndarray, rotation: np.ndarray) -> InverseKinematics:
    """Inverse kinematics from positions (N, 3) and rotation matrices (N, 3, 3), eqs. 6-8."""
    position = np.ascontiguousarray(np.atleast_2d(np.asarray(position, dtype=float)))
    rotation = np.ascontiguousarray(np.asarray(rotation, dtype=float).reshape(-1, 3, 3))
    n = position.shape[0]
    arms, legs, units = np.empty((n, 6, 3)), np.empty((n, 6, 3)), np.empty((n, 6, 3))
    lengths = np.empty((n, 6))
    ik_kernel(position, rotation, rig.base_joints, rig.platform_joints, arms, legs, lengths, units, True)
    return InverseKinematics(position, rotation, arms, legs, lengths, units)


def inverse_kinematics(rig: StewartRig, pose: np.ndarray, sequence: str = ROLL_PITCH_YAW) -> InverseKinematics:
    """Inverse kinematics of one pose (6,) or N poses (N, 6); results always have a leading N."""
    position, rotation = pose_to_transform(rig, np.atleast_2d(pose), sequence)
    return inverse_kinematics_transform(rig, position, rotation)


_DUMMY = np.empty((1, 6, 3))


def actuator_lengths(rig: StewartRig, pose: np.ndarray, sequence: str = ROLL_PITCH_YAW) -> np.ndarray:
    """Actuator lengths (N, 6) of N poses, m (the lengths-only path of eqs. 6-7).

    Examples
    --------
    At the neutral pose every actuator of the electric rig is at its neutral,
    mid-stroke length:

    >>> import numpy as np
    >>> from motionbase.platform.loader import load_stewart_rig
    >>> from motionbase.platform.kinematics import actuator_lengths
    >>> rig = load_stewart_rig("electric-6dof")
    >>> np.round(actuator_lengths(rig, np.zeros(6)), 4).tolist()
    [[1.6332, 1.6332, 1.6332, 1.6332, 1.6332, 1.6332]]
    >>> bool(np.allclose(actuator_lengths(rig, np.zeros(6))[0], rig.neutral_lengths))
    True
    """
    position, rotation = pose_to_transform(rig, np.atleast_2d(pose), sequence)
    position = np.ascontiguousarray(position)
    lengths = np.empty((position.shape[0], 6))
    ik_kernel(position, rotation, rig.base_joints, rig.platform_joints, _DUMMY, _DUMMY, lengths, _DUMMY, False)
    return lengths


def elongations(rig: StewartRig, lengths: np.ndarray) -> np.ndarray:
    """Elongation from neutral ``S_k − S`` (paper 000 §2.3), m.

    Examples
    --------
    Heave up by 10 cm (z is down, so −0.1 m) extends all six actuators alike:

    >>> import numpy as np
    >>> from motionbase.platform.loader import load_stewart_rig
    >>> from motionbase.platform.kinematics import actuator_lengths, elongations
    >>> rig = load_stewart_rig("electric-6dof")
    >>> np.round(elongations(rig, actuator_lengths(rig, [0.0, 0.0, -0.1, 0.0, 0.0, 0.0])), 4).tolist()
    [[0.0865, 0.0865, 0.0865, 0.0865, 0.0865, 0.0865]]
    """
    return np.asarray(lengths) - rig.neutral_lengths


@njit(cache=True, inline="always")
def jacobian_rows_kernel(arms: np.ndarray, units: np.ndarray, J: np.ndarray) -> None:
    """Scalar kernel: the Jacobian of one pose, rows ``J_j = [u_jᵀ, (s_j × u_j)ᵀ]`` (paper 002 eq. 17).

    Parameters
    ----------
    arms : (6, 3) s_j in {B}.
    units : (6, 3) u_j.
    J : (6, 6) receives the rows; ``L̇ = J [v; ω]`` (eq. 16), and ``Jᵀ P`` is the
        wrench of the extension forces P (eq. 38).
    """
    for j in range(6):
        sx, sy, sz = arms[j, 0], arms[j, 1], arms[j, 2]
        ux, uy, uz = units[j, 0], units[j, 1], units[j, 2]
        J[j, 0], J[j, 1], J[j, 2] = ux, uy, uz
        J[j, 3], J[j, 4], J[j, 5] = sy * uz - sz * uy, sz * ux - sx * uz, sx * uy - sy * ux


@njit(cache=True, inline="always")
def actuator_velocity_kernel(
    arms: np.ndarray,
    units: np.ndarray,
    lengths: np.ndarray,
    twist: np.ndarray,
    ldot: np.ndarray,
    products: np.ndarray,
    with_products: bool,
) -> None:
    """Scalar kernel: actuator velocities and the velocity-product term of eq. 22, one pose.

    Per leg j (paper 002): the leg's velocity vector ``l̇_j = v + ω × s_j``
    (eq. 10), its rate of extension ``l̇_j = u_j · l̇_j`` (eqs. 16, 19), the rate of
    its unit vector ``u̇_j = (l̇_j − l̇_j u_j) / l_j`` (eq. 21) and the part of
    eq. 22 that does not depend on ``[a; ε]``::

        c_j = u̇_j · l̇_j + u_j · (ω × (ω × s_j))

    so that ``L̈ = J [a; ε] + c`` (eq. 22).

    Parameters
    ----------
    arms, units : (6, 3) s_j and u_j in {B}.
    lengths : (6,) l_j.
    twist : (6,) ``[v; ω]`` in {B}.
    ldot : (6,) receives l̇_j.
    products : (6,) receives c_j if ``with_products`` (untouched otherwise).
    """
    vx, vy, vz = twist[0], twist[1], twist[2]
    wx, wy, wz = twist[3], twist[4], twist[5]
    for j in range(6):
        sx, sy, sz = arms[j, 0], arms[j, 1], arms[j, 2]
        ux, uy, uz = units[j, 0], units[j, 1], units[j, 2]
        cx, cy, cz = wy * sz - wz * sy, wz * sx - wx * sz, wx * sy - wy * sx  # ω × s
        lx, ly, lz = vx + cx, vy + cy, vz + cz  # eq. 10
        ld = ux * lx + uy * ly + uz * lz
        ldot[j] = ld
        if with_products:
            inv = 1.0 / lengths[j]
            dux, duy, duz = (lx - ld * ux) * inv, (ly - ld * uy) * inv, (lz - ld * uz) * inv  # eq. 21
            ccx, ccy, ccz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx  # ω × (ω × s)
            products[j] = dux * lx + duy * ly + duz * lz + ux * ccx + uy * ccy + uz * ccz


@njit(cache=True)
def _jacobian_batch(arms, units, out):
    for n in range(arms.shape[0]):
        jacobian_rows_kernel(arms[n], units[n], out[n])


def jacobian(ik: InverseKinematics) -> np.ndarray:
    """Manipulator Jacobian (N, 6, 6), rows ``J_j = [u_jᵀ, −u_jᵀ s̃_j] = [u_j, s_j × u_j]`` (eq. 17).

    ``L̇ = J [v; ω]`` (eq. 16) with v and ω resolved in {B}; each pose through
    :func:`jacobian_rows_kernel`.

    Examples
    --------
    The Jacobian maps a platform twist to actuator rates: heaving up at
    0.1 m/s from neutral extends each leg at 0.1 m/s times the cosine of its
    tilt, the same as :func:`actuator_velocities`:

    >>> import numpy as np
    >>> from motionbase.platform.loader import load_stewart_rig
    >>> from motionbase.platform.kinematics import actuator_velocities, inverse_kinematics, jacobian
    >>> ik = inverse_kinematics(load_stewart_rig("electric-6dof"), np.zeros(6))
    >>> J = jacobian(ik)
    >>> J.shape
    (1, 6, 6)
    >>> twist = np.array([0.0, 0.0, -0.1, 0.0, 0.0, 0.0])  # [v; ω] in {B}
    >>> np.round(J[0] @ twist, 4).tolist()
    [0.0857, 0.0857, 0.0857, 0.0857, 0.0857, 0.0857]
    >>> bool(np.allclose(J[0] @ twist, actuator_velocities(ik, twist)[0]))
    True
    """
    out = np.empty(ik.units.shape[:-2] + (6, 6))
    _jacobian_batch(ik.arms, ik.units, out)
    return out


@njit(cache=True)
def actuator_rates_kernel(
    arms: np.ndarray,
    units: np.ndarray,
    lengths: np.ndarray,
    twist: np.ndarray,
    twist_rate: np.ndarray,
    ldot_out: np.ndarray,
    lddot_out: np.ndarray,
    with_accel: bool,
) -> None:
    """Actuator velocities (eqs. 10, 16) and, if asked, accelerations (eqs. 19-22), N poses.

    Per pose n: :func:`actuator_velocity_kernel` gives ``l̇`` and the
    velocity-product term c, and ``L̈ = J [a; ε] + c`` (eq. 22) with J from
    :func:`jacobian_rows_kernel`.  Pass a zero ``twist_rate`` to get only the
    velocity-product terms.
    """
    J = np.empty((6, 6))
    products = np.empty(6)
    for n in range(arms.shape[0]):
        actuator_velocity_kernel(arms[n], units[n], lengths[n], twist[n], ldot_out[n], products, with_accel)
        if with_accel:
            jacobian_rows_kernel(arms[n], units[n], J)
            for j in range(6):
                acc = products[j]
                for k in range(6):
                    acc += J[j, k] * twist_rate[n, k]
                lddot_out[n, j] = acc


def _rates(ik: InverseKinematics, twist, twist_rate, with_accel: bool):
    n = ik.lengths.shape[0]
    twist = np.ascontiguousarray(np.broadcast_to(np.atleast_2d(np.asarray(twist, dtype=float)), (n, 6)))
    rate = (
        np.zeros((n, 6))
        if twist_rate is None
        else np.ascontiguousarray(np.broadcast_to(np.atleast_2d(np.asarray(twist_rate, dtype=float)), (n, 6)))
    )
    ldot, lddot = np.empty((n, 6)), np.empty((n, 6))
    actuator_rates_kernel(ik.arms, ik.units, ik.lengths, twist, rate, ldot, lddot, with_accel)
    return ldot, lddot


def actuator_velocities(ik: InverseKinematics, twist: np.ndarray) -> np.ndarray:
    """Actuator velocities ``L̇ = J [v; ω]`` (eqs. 16, 18), (N, 6)."""
    return _rates(ik, twist, None, False)[0]


def actuator_accelerations(ik: InverseKinematics, twist: np.ndarray, twist_rate: np.ndarray) -> np.ndarray:
    """Actuator accelerations (eq. 22): ``L̈ = J [a; ε] + u̇ᵀ l̇ + uᵀ ω̃ ω̃ s``, (N, 6)."""
    return _rates(ik, twist, twist_rate, True)[1]


@dataclass(frozen=True, eq=False)
class ActuatorMotion:
    """Lengths, velocities and accelerations of the six actuators, (N, 6) each, SI."""

    t: np.ndarray
    lengths: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray


def actuator_motion(rig: StewartRig, motion: PlatformMotion) -> ActuatorMotion:
    """Inverse kinematics of a whole platform trajectory: eqs. 6-8, 16 and 22."""
    ik = inverse_kinematics(rig, motion.pose)
    velocities, accelerations = _rates(ik, motion.twist, motion.twist_rate, True)
    return ActuatorMotion(t=motion.t, lengths=ik.lengths, velocities=velocities, accelerations=accelerations)


def jacobian_condition(rig: StewartRig, pose: np.ndarray, sequence: str = ROLL_PITCH_YAW) -> np.ndarray:
    """2-norm condition number of the Jacobian at N poses, (N,).

    Rotational columns are scaled by the mean platform-joint radius so that the
    number does not depend on the choice of length unit.
    """
    J = jacobian(inverse_kinematics(rig, pose, sequence)).copy()
    radius = float(np.mean(np.linalg.norm(rig.platform_joints, axis=1)))
    J[..., 3:] /= radius
    return np.linalg.cond(J)


# ----------------------------------------------------------------------------- forward kinematics

FK_OK, _FK_MAXITER, _FK_SINGULAR, _FK_NONFINITE, _FK_BAD_LENGTH, _FK_LIMIT, _FK_MIRROR = range(7)

#: Below this ratio of smallest to largest LU pivot of Φ_q the configuration is
#: treated as singular: the Newton step (and so the pose) is not trustworthy.
SINGULAR_PIVOT_RATIO = 1e-9

#: Admissible orientation: a pose tilted further than this is the wrong assembly mode.
MAX_TILT = np.radians(80.0)


@njit(cache=True)
def solve6(A: np.ndarray, b: np.ndarray, x: np.ndarray) -> float:
    """Solve A x = b (6×6) by Gaussian elimination with partial pivoting.

    Returns the ratio of the smallest to the largest pivot magnitude, a cheap
    singularity indicator (0 when a pivot vanishes).  A and b are overwritten.
    """
    n = 6
    pmax, pmin = 0.0, np.inf
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(A[r, c]) > abs(A[p, c]):
                p = r
        if p != c:
            for k in range(n):
                A[c, k], A[p, k] = A[p, k], A[c, k]
            b[c], b[p] = b[p], b[c]
        piv = abs(A[c, c])
        pmax = max(pmax, piv)
        pmin = min(pmin, piv)
        if piv == 0.0:
            return 0.0
        for r in range(c + 1, n):
            f = A[r, c] / A[c, c]
            for k in range(c, n):
                A[r, k] -= f * A[c, k]
            b[r] -= f * b[c]
    for r in range(n - 1, -1, -1):
        s = b[r]
        for k in range(r + 1, n):
            s -= A[r, k] * x[k]
        x[r] = s / A[r, r]
    return pmin / pmax


@njit(cache=True)
def _length_residuals(code, base, plat, neutral, q, target, R, dR, legs, phi, with_partials, scratch):
    """Φ_j(q) = l_jᵀ l_j − l_j,target² (eq. 27); also fills R, dR and the leg vectors."""
    rotation_and_partials(code, q[3:], R, dR, with_partials, scratch)
    worst = 0.0
    for j in range(6):
        sq = 0.0
        for i in range(3):
            v = neutral[i] + q[i] + R[i, 0] * plat[j, 0] + R[i, 1] * plat[j, 1] + R[i, 2] * plat[j, 2] - base[j, i]
            legs[j, i] = v
            sq += v * v
        phi[j] = sq - target[j] * target[j]
        worst = max(worst, abs(np.sqrt(sq) - target[j]))
    return worst


@njit(cache=True)
def fk_newton(
    code: int,
    base: np.ndarray,
    plat: np.ndarray,
    neutral: np.ndarray,
    target: np.ndarray,
    q0: np.ndarray,
    tol: float,
    max_iter: int,
) -> tuple[np.ndarray, int, int, float, float]:
    """Newton-Raphson forward kinematics, paper 002 eqs. 27-32.

    Returns ``(q, iterations, status, residual, pivot_ratio)`` where q is the
    pose offset from neutral and residual the largest length error, m.
    """
    q = q0.copy()
    R = np.empty((3, 3))
    dR = np.empty((3, 3, 3))
    legs = np.empty((6, 3))
    phi = np.empty(6)
    A = np.empty((6, 6))
    step = np.empty(6)
    scratch = np.empty((6, 3, 3))
    rhs = np.empty(6)
    base_q = np.empty(6)
    ratio = 1.0
    worst = _length_residuals(code, base, plat, neutral, q, target, R, dR, legs, phi, True, scratch)
    for it in range(max_iter + 1):
        if not np.isfinite(worst):
            return q, it, _FK_NONFINITE, worst, ratio
        # Φ_q: eq. 31 for r, eq. 32 for the angles (dR holds eq. 29).
        for j in range(6):
            for i in range(3):
                A[j, i] = 2.0 * legs[j, i]
            for k in range(3):
                acc = 0.0
                for i in range(3):
                    acc += legs[j, i] * (dR[k, i, 0] * plat[j, 0] + dR[k, i, 1] * plat[j, 1] + dR[k, i, 2] * plat[j, 2])
                A[j, 3 + k] = 2.0 * acc
        if worst <= tol:
            # Converged; report how well-conditioned the solution is.
            rhs[:] = phi
            ratio = solve6(A, rhs, step)
            status = FK_OK if ratio > SINGULAR_PIVOT_RATIO else _FK_SINGULAR
            return q, it, status, worst, ratio
        if it == max_iter:
            break
        rhs[:] = phi
        ratio = solve6(A, rhs, step)
        if ratio <= 1e-12:
            return q, it, _FK_SINGULAR, worst, ratio
        # Eq. 28, with step halving if the residual grows (far from the solution).
        base_q[:] = q
        lam = 1.0
        for _ in range(8):
            for k in range(6):
                q[k] = base_q[k] - lam * step[k]
            new_worst = _length_residuals(code, base, plat, neutral, q, target, R, dR, legs, phi, True, scratch)
            if new_worst < worst or not np.isfinite(worst) or lam < 0.02:
                break
            lam *= 0.5
        worst = new_worst
    return q, max_iter, _FK_MAXITER, worst, ratio


@njit(cache=True)
def fk_solve(
    code: int,
    base: np.ndarray,
    plat: np.ndarray,
    neutral: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    target: np.ndarray,
    q0: np.ndarray,
    tol: float,
    max_iter: int,
    check_limits: bool,
) -> tuple[np.ndarray, int, int, float, float, int]:
    """Validated forward kinematics: input checks, :func:`fk_newton`, assembly check.

    Returns ``(q, iterations, status, residual, pivot_ratio, actuator)``;
    ``actuator`` is the offending index for the length checks.
    """
    for j in range(6):
        if not np.isfinite(target[j]) or target[j] <= 0.0:
            return q0, 0, _FK_BAD_LENGTH, 0.0, 1.0, j
        if check_limits and (target[j] < lo[j] - 1e-12 or target[j] > hi[j] + 1e-12):
            return q0, 0, _FK_LIMIT, 0.0, 1.0, j
    q, iters, status, residual, ratio = fk_newton(code, base, plat, neutral, target, q0, tol, max_iter)
    if status != FK_OK:
        return q, iters, status, residual, ratio, -1
    # Reject the mirrored assembly: platform joints must stay above the base
    # plane (z < 0, z is down) and the platform must not be tilted past MAX_TILT.
    R = np.empty((3, 3))
    rotation_into(code, q[3:], R)
    if R[2, 2] < np.cos(MAX_TILT):
        return q, iters, _FK_MIRROR, residual, ratio, -1
    for j in range(6):
        z = neutral[2] + q[2] + R[2, 0] * plat[j, 0] + R[2, 1] * plat[j, 1] + R[2, 2] * plat[j, 2]
        if z >= 0.0:
            return q, iters, _FK_MIRROR, residual, ratio, j
    return q, iters, FK_OK, residual, ratio, -1


@dataclass(frozen=True)
class ForwardKinematics:
    """Result of one forward-kinematics solve."""

    pose: np.ndarray  # (6,) offset from neutral, m and rad
    iterations: int
    residual: float  # largest |l_j(pose) − l_j| after the solve, m


def forward_kinematics(
    rig: StewartRig,
    lengths: np.ndarray,
    guess: np.ndarray | None = None,
    *,
    tol: float = 1e-10,
    max_iter: int = 50,
    sequence: str = ROLL_PITCH_YAW,
    check_limits: bool = True,
) -> ForwardKinematics:
    """Platform pose for six actuator lengths (paper 002 §2.3, eqs. 24-32).

    Parameters
    ----------
    lengths : (6,) m.
    guess : (6,) pose to start from — the last solution when tracking (warm
        start); default the workspace centre (neutral).
    tol : largest admissible length error of the solution, m.
    check_limits : refuse lengths outside the actuators' [min, max] range.

    Raises
    ------
    UnreachableError
        Lengths outside the actuator limits, or the only solution found is not an
        admissible assembly (platform below the base, or tilted past 80°).
    ConvergenceError
        Newton-Raphson did not reach ``tol`` in ``max_iter`` iterations.
    SingularityError
        The solution is at a singular configuration, where the pose is not
        determined by the lengths.

    Examples
    --------
    Forward kinematics of the lengths inverse kinematics gives returns the pose:

    >>> import numpy as np
    >>> from motionbase.platform.loader import load_stewart_rig
    >>> from motionbase.platform.kinematics import actuator_lengths, forward_kinematics
    >>> rig = load_stewart_rig("electric-6dof")
    >>> pose = [0.05, -0.02, -0.1, 0.03, 0.02, -0.04]  # m and rad
    >>> sol = forward_kinematics(rig, actuator_lengths(rig, pose)[0])
    >>> np.round(sol.pose, 9).tolist()
    [0.05, -0.02, -0.1, 0.03, 0.02, -0.04]
    >>> sol.residual < 1e-10
    True
    """
    target = np.asarray(lengths, dtype=float).reshape(6)
    q0 = _ZERO_POSE if guess is None else np.asarray(guess, dtype=float).reshape(6)
    lim = rig.limits
    q, iters, status, residual, ratio, j = fk_solve(
        sequence_code(sequence),
        rig.base_joints,
        rig.platform_joints,
        rig.neutral_position,
        lim.min_length,
        lim.max_length,
        target,
        q0,
        tol,
        max_iter,
        check_limits,
    )
    if status != FK_OK:
        raise _fk_error(status, target, lim, j, max_iter, residual, ratio)
    return ForwardKinematics(pose=q, iterations=int(iters), residual=float(residual))


_ZERO_POSE = np.zeros(6)


def _fk_error(status, target, lim, j, max_iter, residual, ratio) -> Exception:
    if status == _FK_BAD_LENGTH:
        return UnreachableError(f"actuator {j + 1} length must be finite and positive, got {float(target[j])!r}")
    if status == _FK_LIMIT:
        return UnreachableError(
            f"actuator {j + 1} length {target[j]:.6g} m is outside its limits "
            f"[{lim.min_length[j]:g}, {lim.max_length[j]:g}] m"
        )
    if status == _FK_SINGULAR:
        return SingularityError(
            f"forward kinematics reached a singular configuration (pivot ratio {ratio:.2g}); "
            f"the pose is not determined by lengths {_fmt(target)}"
        )
    if status == _FK_MIRROR:
        return UnreachableError(
            f"lengths {_fmt(target)} have no admissible pose near the start (the solution found is "
            f"the mirrored assembly, below the base or tilted past {np.degrees(MAX_TILT):.0f} deg)"
        )
    return ConvergenceError(
        f"forward kinematics did not converge in {max_iter} iterations (length error {residual:.3g} m); "
        f"lengths {_fmt(target)} may be unreachable"
    )


def _fmt(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"


def forward_kinematics_series(
    rig: StewartRig, lengths: np.ndarray, guess: np.ndarray | None = None, **kwargs: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics of N length sets (N, 6), each warm-started from the last.

    Returns poses (N, 6) and iteration counts (N,).
    """
    lengths = np.atleast_2d(lengths)
    poses = np.empty((lengths.shape[0], 6))
    iters = np.empty(lengths.shape[0], dtype=int)
    q = guess
    for i, row in enumerate(lengths):
        sol = forward_kinematics(rig, row, q, **kwargs)
        poses[i], iters[i], q = sol.pose, sol.iterations, sol.pose
    return poses, iters


@njit(cache=True)
def forward_velocity_kernel(arms: np.ndarray, units: np.ndarray, lengths_rate: np.ndarray, twist: np.ndarray) -> float:
    """Scalar kernel: twist ``[v; ω]`` (6,) of one pose from ``J [v; ω] = L̇`` (paper 002 eq. 33).

    J from :func:`jacobian_rows_kernel`, solved by :func:`solve6`.  Returns the
    pivot ratio (≈0 when J is singular; ``twist`` is then not meaningful).
    """
    J = np.empty((6, 6))
    b = lengths_rate.copy()
    jacobian_rows_kernel(arms, units, J)
    return solve6(J, b, twist)


@njit(cache=True)
def forward_acceleration_kernel(
    arms: np.ndarray,
    units: np.ndarray,
    lengths: np.ndarray,
    twist: np.ndarray,
    lengths_accel: np.ndarray,
    accel: np.ndarray,
) -> float:
    """Scalar kernel: twist rate ``[a; ε]`` (6,) of one pose from ``J [a; ε] = L̈ − c`` (paper 002 eq. 34).

    ``c`` is eq. 22's velocity-product term at ``twist``
    (:func:`actuator_velocity_kernel`).  The printed eq. 34 has a sign slip on
    its last term; moving eq. 22's velocity terms to the right-hand side gives
    minus signs on both.  Returns the pivot ratio (≈0 when J is singular).
    """
    J = np.empty((6, 6))
    b = np.empty(6)
    ldot = np.empty(6)
    actuator_velocity_kernel(arms, units, lengths, twist, ldot, b, True)
    for j in range(6):
        b[j] = lengths_accel[j] - b[j]
    jacobian_rows_kernel(arms, units, J)
    return solve6(J, b, accel)


@njit(cache=True)
def forward_rates_kernel(
    arms: np.ndarray,
    units: np.ndarray,
    lengths: np.ndarray,
    lengths_rate: np.ndarray,
    lengths_accel: np.ndarray,
    twist: np.ndarray,
    accel: np.ndarray,
) -> float:
    """Scalar kernel: twist (eq. 33) into ``twist`` and twist rate (eq. 34) into ``accel`` of one pose.

    :func:`forward_velocity_kernel` then :func:`forward_acceleration_kernel`;
    returns the smaller pivot ratio.
    """
    r1 = forward_velocity_kernel(arms, units, lengths_rate, twist)
    r2 = forward_acceleration_kernel(arms, units, lengths, twist, lengths_accel, accel)
    return min(r1, r2)


@njit(cache=True)
def _forward_velocity_batch(arms, units, lengths_rate, twist, ratio) -> float:
    worst = np.inf
    for n in range(arms.shape[0]):
        ratio[n] = forward_velocity_kernel(arms[n], units[n], lengths_rate[n], twist[n])
        worst = min(worst, ratio[n])
    return worst


@njit(cache=True)
def _forward_acceleration_batch(arms, units, lengths, twist, lengths_accel, accel, ratio) -> float:
    worst = np.inf
    for n in range(arms.shape[0]):
        ratio[n] = forward_acceleration_kernel(arms[n], units[n], lengths[n], twist[n], lengths_accel[n], accel[n])
        worst = min(worst, ratio[n])
    return worst


def check_jacobian(ratio: np.ndarray, consequence: str) -> None:
    """Raise :class:`SingularityError` naming the first sample whose Jacobian pivot ratio
    (from the kernels above) is at or below :data:`SINGULAR_PIVOT_RATIO`."""
    bad = np.flatnonzero(~(np.asarray(ratio) > SINGULAR_PIVOT_RATIO))
    if bad.size:
        raise SingularityError(
            f"sample {int(bad[0])}: the Jacobian is singular (pivot ratio {float(ratio[bad[0]]):.2g}); {consequence}"
        )


def _per_pose(ik: InverseKinematics, *series):
    """Geometry of ``ik`` and (6,) or (N, 6) series, broadcast to one N and contiguous, for the batch kernels.

    Written for speed when nothing needs broadcasting: a single sample is the common call.
    """
    rows = []
    for x in series:
        a = np.asarray(x, dtype=float)
        if a.ndim == 1:
            a = a[None]
        if a.ndim != 2 or a.shape[1] != 6:
            raise DataError(f"expected shape (6,) or (N, 6), got {np.shape(x)}")
        rows.append(a)
    geometry = [ik.arms, ik.units, ik.lengths]
    counts = {len(a) for a in rows} | {len(ik.lengths)}
    if len(counts) > 1:
        counts.discard(1)
        if len(counts) > 1:
            raise DataError(f"{len(ik.lengths)} poses but series of {[len(a) for a in rows]} rows")
        n = counts.pop()
        geometry = [np.broadcast_to(a, (n,) + a.shape[1:]) for a in geometry]
        rows = [np.broadcast_to(a, (n, 6)) for a in rows]
    return [np.ascontiguousarray(a) for a in geometry + rows]


def forward_velocity(ik: InverseKinematics, lengths_rate: np.ndarray) -> np.ndarray:
    """Platform twist ``[v; ω]`` from actuator velocities: solve ``J [v; ω] = L̇`` (eq. 33), (N, 6).

    Parameters
    ----------
    ik : inverse kinematics of N poses.
    lengths_rate : (6,) or (N, 6) actuator velocities, m/s.

    Raises
    ------
    SingularityError
        At a pose where the Jacobian is singular.

    Examples
    --------
    Eq. 33 inverts eq. 16: the twist is recovered from the actuator velocities
    it causes:

    >>> import numpy as np
    >>> from motionbase.platform.loader import load_stewart_rig
    >>> from motionbase.platform.kinematics import actuator_velocities, forward_velocity, inverse_kinematics
    >>> ik = inverse_kinematics(load_stewart_rig("electric-6dof"), [0.0, 0.0, -0.1, 0.0, 0.05, 0.0])
    >>> twist = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.2])
    >>> bool(np.allclose(forward_velocity(ik, actuator_velocities(ik, twist)), twist, atol=1e-12))
    True
    """
    arms, units, _, lrate = _per_pose(ik, lengths_rate)
    twist, ratio = np.empty_like(lrate), np.empty(lrate.shape[0])
    if not _forward_velocity_batch(arms, units, lrate, twist, ratio) > SINGULAR_PIVOT_RATIO:
        check_jacobian(ratio, "the platform twist is not determined by the actuator velocities")
    return twist


def forward_acceleration(ik: InverseKinematics, twist: np.ndarray, lengths_accel: np.ndarray) -> np.ndarray:
    """Platform ``[a; ε]`` from actuator accelerations (eq. 34), (N, 6).

    Solves ``J [a; ε] = L̈ − u̇ᵀ l̇ − uᵀ ω̃ ω̃ s`` (:func:`forward_acceleration_kernel`).
    (The printed eq. 34 has a sign slip on the last term; moving eq. 22's
    velocity terms to the right-hand side gives minus signs on both.)

    Parameters
    ----------
    ik : inverse kinematics of N poses.
    twist : (6,) or (N, 6) ``[v; ω]`` in {B}, e.g. from :func:`forward_velocity`.
    lengths_accel : (6,) or (N, 6) actuator accelerations, m/s².

    Raises
    ------
    SingularityError
        At a pose where the Jacobian is singular.
    """
    arms, units, lengths, tw, laccel = _per_pose(ik, twist, lengths_accel)
    accel, ratio = np.empty_like(tw), np.empty(tw.shape[0])
    if not _forward_acceleration_batch(arms, units, lengths, tw, laccel, accel, ratio) > SINGULAR_PIVOT_RATIO:
        check_jacobian(ratio, "the platform acceleration is not determined by the actuator accelerations")
    return accel


__all__ = [
    "ActuatorMotion",
    "ForwardKinematics",
    "InverseKinematics",
    "actuator_accelerations",
    "actuator_lengths",
    "actuator_motion",
    "actuator_rates_kernel",
    "actuator_velocities",
    "actuator_velocity_kernel",
    "check_jacobian",
    "elongations",
    "forward_acceleration",
    "forward_acceleration_kernel",
    "forward_kinematics",
    "forward_kinematics_series",
    "forward_rates_kernel",
    "forward_velocity",
    "forward_velocity_kernel",
    "inverse_kinematics",
    "inverse_kinematics_transform",
    "jacobian",
    "jacobian_condition",
    "jacobian_rows_kernel",
    "pose_to_transform",
    "skew",
]
