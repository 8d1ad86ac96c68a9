"""Rigid-body inverse dynamics of a Stewart platform (paper 002 §3.2, eqs. 35-38).

The platform (with or without its payload) is one rigid body of mass ``m``,
inertia ``I⁽¹⁾`` about its centre of mass in {P} axes and centre of mass
``c⁽¹⁾`` in {P}.  Its motion is the twist ``[v; ω]`` of the {P} origin and the
twist rate ``[a; ε]``, all resolved in {B} (as in :mod:`motionbase.platform.kinematics`).

Newton-Euler with gravity and a general centre of mass
-------------------------------------------------------
Paper 002 assumes the centre of mass at the {P} origin and prints Newton's law
as ``F = m a`` (eq. 36), leaving out gravity.  Here, with ``c = R c⁽¹⁾``::

    I   = R I⁽¹⁾ Rᵀ                                   (eq. 35)
    a_c = a + ε × c + ω × (ω × c)                     (centre-of-mass acceleration)
    F   = m (a_c − g)                                 (eq. 36 with gravity)
    M   = I ε + ω × I ω + c × F                       (eq. 37, moved to the {P} origin)

``g = [0, 0, +9.80665]`` m/s² in {B} (z down).  ``[F; M]`` is the wrench, about
the {P} origin, that the six legs must exert on the platform.  With ``c = 0``
and ``g = 0`` this is exactly eqs. 36-37.

Sign of the actuator forces (eq. 38)
------------------------------------
``P_j > 0`` is an *extension* force: actuator j pushes the platform away from
the base, along ``u_j`` (base joint → platform joint), at the platform joint
``s_j``.  Its wrench about the {P} origin is ``P_j [u_j; s_j × u_j]``, i.e. row
``J_j`` of the Jacobian (eq. 17) transposed, so::

    Jᵀ P = [F; M]

Paper 002's eq. 38, ``[F; M] = −Jᵀ P``, counts ``P_j`` the other way (positive
when the actuator pulls, the force the platform exerts on the actuator);
``P_paper = −P``.  The linear system is solved for ``P`` directly.

Actuator (leg) inertia
----------------------
Paper 002's controller treats the legs as massless.  :func:`dynamics_model`
with ``leg_masses=True`` adds each leg's exact Newton-Euler contribution
(B. Dasgupta and T. S. Mruthyunjaya, "A Newton-Euler formulation for the inverse
dynamics of the Stewart platform manipulator", *Mech. Mach. Theory* 33(8),
1135-1152, 1998): a cylinder body swinging about the base joint and a piston
body sliding in it, both axisymmetric, spherical joints at both ends, no spin
about the leg axis.  For leg j with ``B_j`` the platform joint::

    v_B = v + ω × s,   a_B = a + ε × s + ω × (ω × s)
    l̇ = u·v_B,   u̇ = (v_B − l̇ u)/l,   l̈ = u·a_B + u̇·v_B
    ü = (a_B − l̈ u − 2 l̇ u̇)/l,   ω_L = u × u̇,   ε_L = u × ü
    a_cyl = e_c ü,   a_pis = l̈ u + 2 l̇ u̇ + (l − e_p) ü
    N_A = m_c e_c u × (a_cyl − g) + m_p (l − e_p) u × (a_pis − g) + (I_c + I_p) ε_L
    h   = m_p ((a_pis − g)·u) u + (N_A × u)/l

``N_A`` is the moment about the base joint needed to swing the leg (its axial
part vanishes for axisymmetric legs), ``(N_A × u)/l`` the transverse force the
platform joint must supply, and the first term of ``h`` the force that
accelerates the piston along its axis.  The legs then need ``Σ [h_j; s_j × h_j]``
more from the actuators: ``Jᵀ P = [F; M] + Σ_j [h_j; s_j × h_j]``.  ``e_c`` is the
cylinder's centre of mass from the base joint and ``e_p`` the piston's from
the platform joint; ``I_c``, ``I_p`` are transverse moments about each body's own
centre of mass (:func:`leg_mass_properties`).

The same wrench is affine in the twist rate, ``W = M(q) [a; ε] + b(q, ẋ)``: the analytic
plant's forward dynamics (``motionbase.hydraulic.plants.analytic``) takes the bias ``b`` from
this kernel at ``[a; ε] = 0`` and the mass matrix from :func:`mass_matrix_kernel`, the
acceleration-linear part of the same equations written out.  With all velocities zero the
equations above reduce to ``F = m (a + ε × c)``, ``M = I ε + c × F`` and, for each leg,
``ü = (I − u uᵀ) a_B / l`` ⟂ u, ``N_A = K u × ü`` with ``K = m_c e_c² + m_p (l − e_p)² + I_c + I_p``,
so ``h = H a_B`` with ``H = m_p u uᵀ + (K / l²)(I − u uᵀ)`` and ``a_B = a − [s]× ε``::

    M = [[m 1,      −m [c]×          ],      + Σ_j [[1   ], H_j [1, −[s_j]×]]
         [m [c]×,   I − m [c]× [c]×  ]]            [[s_j]×]

(a test checks it against this kernel's columns at unit accelerations, the unit-vector method
of M. W. Walker and D. E. Orin, *J. Dyn. Sys. Meas. Control* 104, 1982).

Paper 002's mass correction (cases F-M) enlarges the platform mass by the sum of
the six piston-side masses, placed at the platform's centre of mass; the inertia
is left unchanged, as in the paper.

Speed
-----
Everything runs in numba kernels.  :func:`inverse_dynamics` and
:func:`inverse_dynamics_from_actuators` are vectorised over N samples; a 1 kHz
loop calls :func:`inverse_dynamics_kernel` or
:func:`actuator_inverse_dynamics_kernel` with ``*model.kernel_args``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from motionbase.body import RigidBody
from motionbase.errors import DataError
from motionbase.motion import STANDARD_GRAVITY
from motionbase.platform.kinematics import (
    check_jacobian,
    forward_rates_kernel,
    jacobian_rows_kernel,
    pose_legs_kernel,
    solve6,
)
from motionbase.platform.rig import StewartRig
from motionbase.rotations import ROLL_PITCH_YAW, rotation_into, sequence_code

#: Default radius of the leg bodies when their inertia is estimated from the rig
#: (solid cylinders of this radius), m.
DEFAULT_LEG_RADIUS = 0.04


# ----------------------------------------------------------------------------- mass properties


def combine_bodies(*bodies: RigidBody) -> RigidBody:
    """One rigid body equivalent to several fixed together (parallel-axis theorem).

    Each body's inertia is about its own centre of mass in {P} axes; the result's
    is about the common centre of mass.  Massless bodies are ignored.

    Examples
    --------
    Two 2 kg point masses 2 m apart on x: the inertia about their common
    centre is ``Σ m d² = 4 kg m²`` about y and z, none about x:

    >>> import numpy as np
    >>> from motionbase.body import RigidBody
    >>> from motionbase.platform.dynamics import combine_bodies
    >>> a = RigidBody(2.0, np.zeros((3, 3)), np.array([1.0, 0.0, 0.0]))
    >>> b = RigidBody(2.0, np.zeros((3, 3)), np.array([-1.0, 0.0, 0.0]))
    >>> c = combine_bodies(a, b)
    >>> c.mass, np.round(c.centre_of_mass, 6).tolist(), np.diag(c.inertia).tolist()
    (4.0, [0.0, 0.0, 0.0], [0.0, 4.0, 4.0])
    """
    heavy = [b for b in bodies if b.mass > 0.0]
    if not heavy:
        return RigidBody(0.0, np.zeros((3, 3)), np.zeros(3))
    mass = sum(b.mass for b in heavy)
    com = np.sum([b.mass * np.asarray(b.centre_of_mass, float) for b in heavy], axis=0) / mass
    inertia = np.zeros((3, 3))
    for b in heavy:
        d = np.asarray(b.centre_of_mass, float) - com
        inertia += np.asarray(b.inertia, float) + b.mass * (d @ d * np.eye(3) - np.outer(d, d))
    return RigidBody(float(mass), inertia, com)


@dataclass(frozen=True, eq=False)
class LegMassProperties:
    """Mass properties of one actuator (all six are alike).

    Attributes
    ----------
    cylinder_mass, piston_mass : kg.
    cylinder_com_offset : centre of mass of the cylinder from the base joint, along the leg, m.
    piston_com_offset : centre of mass of the piston from the platform joint, along the leg, m.
    cylinder_inertia, piston_inertia : transverse moment about the body's own centre of mass, kg m².
    cylinder_axial_inertia, piston_axial_inertia : moment about the leg axis, kg m²
        (no effect on the platform: the legs do not spin; the MuJoCo model needs it).
    """

    cylinder_mass: float
    cylinder_com_offset: float
    cylinder_inertia: float
    cylinder_axial_inertia: float
    piston_mass: float
    piston_com_offset: float
    piston_inertia: float
    piston_axial_inertia: float

    @property
    def packed(self) -> np.ndarray:
        """``[m_c, e_c, I_c, m_p, e_p, I_p]`` for the kernels."""
        return np.array(
            [
                self.cylinder_mass,
                self.cylinder_com_offset,
                self.cylinder_inertia,
                self.piston_mass,
                self.piston_com_offset,
                self.piston_inertia,
            ]
        )


def _solid_cylinder(mass: float, length: float, radius: float) -> tuple[float, float]:
    """Transverse (about the centre) and axial moments of a solid cylinder."""
    return mass * (3 * radius**2 + length**2) / 12.0, mass * radius**2 / 2.0


def leg_mass_properties(rig: StewartRig, radius: float = DEFAULT_LEG_RADIUS) -> LegMassProperties:
    """Leg mass properties from the rig, with inertias estimated.

    The rig gives masses and centre-of-mass offsets only.  Each body is taken as
    a solid cylinder of ``radius`` whose centre of mass is at its middle, so a
    body with its centre of mass ``e`` from its joint is ``2 e`` long.
    """
    ic, iac = _solid_cylinder(rig.cylinder_mass, 2 * rig.cylinder_com_offset, radius)
    ip, iap = _solid_cylinder(rig.piston_mass, 2 * rig.piston_com_offset, radius)
    return LegMassProperties(
        float(rig.cylinder_mass),
        float(rig.cylinder_com_offset),
        ic,
        iac,
        float(rig.piston_mass),
        float(rig.piston_com_offset),
        ip,
        iap,
    )


def platform_body(rig: StewartRig, *, payload: bool = True, mass_correction: bool = False) -> RigidBody:
    """The moving rigid body the dynamics sees: platform, optionally payload and mass correction.

    ``mass_correction`` is paper 002's (cases F-M): the six piston masses added
    at the centre of mass, inertia unchanged.
    """
    body = combine_bodies(rig.platform, rig.payload) if payload else rig.platform
    if mass_correction:
        body = RigidBody(
            body.mass + 6.0 * rig.piston_mass, np.asarray(body.inertia, float), np.asarray(body.centre_of_mass, float)
        )
    return body


# ----------------------------------------------------------------------------- model


@dataclass(frozen=True, eq=False)
class DynamicsModel:
    """Geometry and mass properties for the Newton-Euler kernels.

    Build with :func:`dynamics_model`.  ``legs is None`` means massless legs
    (paper 002 §3.2).
    """

    rig: StewartRig
    body: RigidBody
    legs: LegMassProperties | None
    gravity: np.ndarray
    sequence: str = ROLL_PITCH_YAW
    kernel_args: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        b = self.body
        packed_body = np.concatenate(
            [[b.mass], np.asarray(b.centre_of_mass, float), np.asarray(b.inertia, float).reshape(9)]
        )
        packed_legs = np.zeros(6) if self.legs is None else self.legs.packed
        args = (
            sequence_code(self.sequence),
            np.ascontiguousarray(self.rig.base_joints, dtype=float),
            np.ascontiguousarray(self.rig.platform_joints, dtype=float),
            np.ascontiguousarray(self.rig.neutral_position, dtype=float),
            packed_body,
            packed_legs,
            np.ascontiguousarray(self.gravity, dtype=float),
        )
        for a in args[1:]:
            a.setflags(write=False)
        object.__setattr__(self, "kernel_args", args)


def dynamics_model(
    rig: StewartRig,
    *,
    payload: bool = True,
    mass_correction: bool = False,
    leg_masses: bool = False,
    leg_radius: float = DEFAULT_LEG_RADIUS,
    gravity: float = STANDARD_GRAVITY,
    sequence: str = ROLL_PITCH_YAW,
) -> DynamicsModel:
    """A dynamics model of ``rig``.

    Parameters
    ----------
    payload : include ``rig.payload`` (rigidly fixed to the platform) in the moving body.
    mass_correction : paper 002 cases F-M, platform mass + 6 piston masses.
    leg_masses : include the exact leg inertia (cylinders and pistons); paper 002's
        controller model has ``False``.
    gravity : magnitude along +z of {B} (down), m/s²; 0 switches gravity off.
    """
    legs = leg_mass_properties(rig, leg_radius) if leg_masses else None
    body = platform_body(rig, payload=payload, mass_correction=mass_correction)
    return DynamicsModel(rig, body, legs, np.array([0.0, 0.0, float(gravity)]), sequence)


# ----------------------------------------------------------------------------- kernels


@njit(cache=True, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, inline="always")
def _world_inertia_times(R, body, x0, x1, x2):
    """``I x`` with ``I = R I⁽¹⁾ Rᵀ`` (eq. 35), as R (I⁽¹⁾ (Rᵀ x)): no matrix formed."""
    y0 = R[0, 0] * x0 + R[1, 0] * x1 + R[2, 0] * x2
    y1 = R[0, 1] * x0 + R[1, 1] * x1 + R[2, 1] * x2
    y2 = R[0, 2] * x0 + R[1, 2] * x1 + R[2, 2] * x2
    z0 = body[4] * y0 + body[5] * y1 + body[6] * y2
    z1 = body[7] * y0 + body[8] * y1 + body[9] * y2
    z2 = body[10] * y0 + body[11] * y1 + body[12] * y2
    return (
        R[0, 0] * z0 + R[0, 1] * z1 + R[0, 2] * z2,
        R[1, 0] * z0 + R[1, 1] * z1 + R[1, 2] * z2,
        R[2, 0] * z0 + R[2, 1] * z1 + R[2, 2] * z2,
    )


@njit(cache=True)
def pose_geometry(
    code: int,
    base: np.ndarray,
    plat: np.ndarray,
    neutral: np.ndarray,
    pose: np.ndarray,
    R: np.ndarray,
    arms: np.ndarray,
    units: np.ndarray,
    lengths: np.ndarray,
    legs: np.ndarray,
) -> None:
    """Scalar kernel: R (3, 3), arms s_j = R s_j⁽¹⁾ (6, 3), unit vectors u_j (6, 3), lengths l_j (6,)
    and leg vectors (6, 3) of one pose, into the arrays given (eqs. 6-8, through
    :func:`motionbase.platform.kinematics.pose_legs_kernel`; allocates nothing)."""
    rotation_into(code, pose[3:], R)
    pose_legs_kernel(
        neutral[0] + pose[0],
        neutral[1] + pose[1],
        neutral[2] + pose[2],
        R,
        base,
        plat,
        arms,
        legs,
        lengths,
        units,
        True,
    )


@njit(cache=True)
def pose_geometry_arrays(
    code: int, base: np.ndarray, plat: np.ndarray, neutral: np.ndarray, pose: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Scalar kernel: :func:`pose_geometry` as new arrays ``(R, arms, units, lengths)``."""
    R = np.empty((3, 3))
    arms = np.empty((6, 3))
    units = np.empty((6, 3))
    lengths = np.empty(6)
    pose_geometry(code, base, plat, neutral, pose, R, arms, units, lengths, np.empty((6, 3)))
    return R, arms, units, lengths


@njit(cache=True)
def required_wrench_kernel(
    body: np.ndarray,
    legs: np.ndarray,
    gravity: np.ndarray,
    R: np.ndarray,
    arms: np.ndarray,
    units: np.ndarray,
    lengths: np.ndarray,
    twist: np.ndarray,
    accel: np.ndarray,
    out: np.ndarray,
) -> None:
    """Scalar kernel: wrench ``[F; M]`` about the {P} origin, in {B}, that the legs'
    actuator forces must produce (eqs. 35-37 with gravity, centre-of-mass offset and,
    if ``legs`` has masses, the leg inertia; see the module docstring).
    """
    m = body[0]
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    # c = R c1 (eq. 35); I = R I1 Rᵀ applied as R (I1 (Rᵀ x))
    c0 = R[0, 0] * body[1] + R[0, 1] * body[2] + R[0, 2] * body[3]
    c1 = R[1, 0] * body[1] + R[1, 1] * body[2] + R[1, 2] * body[3]
    c2 = R[2, 0] * body[1] + R[2, 1] * body[2] + R[2, 2] * body[3]
    vx, vy, vz = twist[0], twist[1], twist[2]
    wx, wy, wz = twist[3], twist[4], twist[5]
    ax, ay, az = accel[0], accel[1], accel[2]
    ex, ey, ez = accel[3], accel[4], accel[5]
    # a_c = a + ε×c + ω×(ω×c); F = m (a_c − g)   (eq. 36 with gravity)
    t0, t1, t2 = _cross(ex, ey, ez, c0, c1, c2)
    p0, p1, p2 = _cross(wx, wy, wz, c0, c1, c2)
    q0, q1, q2 = _cross(wx, wy, wz, p0, p1, p2)
    Fx = m * (ax + t0 + q0 - gx)
    Fy = m * (ay + t1 + q1 - gy)
    Fz = m * (az + t2 + q2 - gz)
    # M = I ε + ω × I ω + c × F   (eq. 37, about the {P} origin)
    Iw0, Iw1, Iw2 = _world_inertia_times(R, body, wx, wy, wz)
    Ie0, Ie1, Ie2 = _world_inertia_times(R, body, ex, ey, ez)
    g0, g1, g2 = _cross(wx, wy, wz, Iw0, Iw1, Iw2)
    k0, k1, k2 = _cross(c0, c1, c2, Fx, Fy, Fz)
    out[0], out[1], out[2] = Fx, Fy, Fz
    out[3] = Ie0 + g0 + k0
    out[4] = Ie1 + g1 + k1
    out[5] = Ie2 + g2 + k2
    mc, ec, Ic, mp, ep, Ip = legs[0], legs[1], legs[2], legs[3], legs[4], legs[5]
    if mc == 0.0 and mp == 0.0 and Ic == 0.0 and Ip == 0.0:
        return
    for j in range(6):
        sx, sy, sz = arms[j, 0], arms[j, 1], arms[j, 2]
        ux, uy, uz = units[j, 0], units[j, 1], units[j, 2]
        length = lengths[j]
        # platform-joint velocity and acceleration
        b0, b1, b2 = _cross(wx, wy, wz, sx, sy, sz)
        vB0, vB1, vB2 = vx + b0, vy + b1, vz + b2
        d0, d1, d2 = _cross(ex, ey, ez, sx, sy, sz)
        f0, f1, f2 = _cross(wx, wy, wz, b0, b1, b2)
        aB0, aB1, aB2 = ax + d0 + f0, ay + d1 + f1, az + d2 + f2
        ld = ux * vB0 + uy * vB1 + uz * vB2
        ud0, ud1, ud2 = (vB0 - ld * ux) / length, (vB1 - ld * uy) / length, (vB2 - ld * uz) / length
        ldd = ux * aB0 + uy * aB1 + uz * aB2 + ud0 * vB0 + ud1 * vB1 + ud2 * vB2
        udd0 = (aB0 - ldd * ux - 2.0 * ld * ud0) / length
        udd1 = (aB1 - ldd * uy - 2.0 * ld * ud1) / length
        udd2 = (aB2 - ldd * uz - 2.0 * ld * ud2) / length
        eL0, eL1, eL2 = _cross(ux, uy, uz, udd0, udd1, udd2)
        # cylinder and piston centre-of-mass accelerations minus gravity
        ac0, ac1, ac2 = ec * udd0 - gx, ec * udd1 - gy, ec * udd2 - gz
        r = length - ep
        ap0 = ldd * ux + 2.0 * ld * ud0 + r * udd0 - gx
        ap1 = ldd * uy + 2.0 * ld * ud1 + r * udd1 - gy
        ap2 = ldd * uz + 2.0 * ld * ud2 + r * udd2 - gz
        # moment about the base joint needed to swing the leg
        n0, n1, n2 = _cross(
            ux, uy, uz, mc * ec * ac0 + mp * r * ap0, mc * ec * ac1 + mp * r * ap1, mc * ec * ac2 + mp * r * ap2
        )
        It = Ic + Ip
        n0, n1, n2 = n0 + It * eL0, n1 + It * eL1, n2 + It * eL2
        fp0, fp1, fp2 = _cross(n0, n1, n2, ux, uy, uz)
        axial = mp * (ap0 * ux + ap1 * uy + ap2 * uz)
        h0 = axial * ux + fp0 / length
        h1 = axial * uy + fp1 / length
        h2 = axial * uz + fp2 / length
        m0, m1, m2 = _cross(sx, sy, sz, h0, h1, h2)
        out[0] += h0
        out[1] += h1
        out[2] += h2
        out[3] += m0
        out[4] += m1
        out[5] += m2


@njit(cache=True)
def mass_matrix_kernel(
    body: np.ndarray,
    legs: np.ndarray,
    R: np.ndarray,
    arms: np.ndarray,
    units: np.ndarray,
    lengths: np.ndarray,
    M: np.ndarray,
) -> None:
    """Scalar kernel: the mass matrix ``M(q)`` (6, 6) of :func:`required_wrench_kernel`,
    ``W = M [a; ε] + b`` (module docstring), about the {P} origin in {B}, into ``M``."""
    m = body[0]
    c0 = R[0, 0] * body[1] + R[0, 1] * body[2] + R[0, 2] * body[3]
    c1 = R[1, 0] * body[1] + R[1, 1] * body[2] + R[1, 2] * body[3]
    c2 = R[2, 0] * body[1] + R[2, 1] * body[2] + R[2, 2] * body[3]
    cc = c0 * c0 + c1 * c1 + c2 * c2
    c = (c0, c1, c2)
    for i in range(6):
        for k in range(6):
            M[i, k] = 0.0
    for i in range(3):
        M[i, i] = m
        for k in range(3):
            # I = R I1 Rᵀ;  I − m [c]×[c]× = I + m (|c|² 1 − c cᵀ)
            Iik = 0.0
            for a in range(3):
                Iik += R[i, a] * (R[k, 0] * body[4 + 3 * a] + R[k, 1] * body[5 + 3 * a] + R[k, 2] * body[6 + 3 * a])
            M[3 + i, 3 + k] = Iik - m * c[i] * c[k] + (m * cc if i == k else 0.0)
    # m [c]× below the diagonal block, its transpose −m [c]× above
    M[4, 0], M[5, 0] = m * c2, -m * c1
    M[3, 1], M[5, 1] = -m * c2, m * c0
    M[3, 2], M[4, 2] = m * c1, -m * c0
    for i in range(3):
        for k in range(3):
            M[k, 3 + i] = M[3 + i, k]  # M is symmetric
    mc, ec, Ic, mp, ep, Ip = legs[0], legs[1], legs[2], legs[3], legs[4], legs[5]
    if mc == 0.0 and mp == 0.0 and Ic == 0.0 and Ip == 0.0:
        return
    for j in range(6):
        length = lengths[j]
        r = length - ep
        k = (mc * ec * ec + mp * r * r + Ic + Ip) / (length * length)
        w = mp - k
        u = (units[j, 0], units[j, 1], units[j, 2])
        sv = (arms[j, 0], arms[j, 1], arms[j, 2])
        g = _cross(sv[0], sv[1], sv[2], u[0], u[1], u[2])
        ss = sv[0] * sv[0] + sv[1] * sv[1] + sv[2] * sv[2]
        # H = k 1 + w u uᵀ;  [s]× H = k [s]× + w g uᵀ;  −[s]× H [s]× = k (|s|² 1 − s sᵀ) + w g gᵀ  (g = s × u)
        for a in range(3):
            for b in range(3):
                diag = 1.0 if a == b else 0.0
                M[a, b] += k * diag + w * u[a] * u[b]
                M[3 + a, 3 + b] += k * (ss * diag - sv[a] * sv[b]) + w * g[a] * g[b]
        for a in range(3):
            for b in range(3):
                M[3 + a, b] += w * g[a] * u[b]
        M[3, 1] -= k * sv[2]
        M[3, 2] += k * sv[1]
        M[4, 0] += k * sv[2]
        M[4, 2] -= k * sv[0]
        M[5, 0] -= k * sv[1]
        M[5, 1] += k * sv[0]
    for a in range(3):
        for b in range(3):
            M[b, 3 + a] = M[3 + a, b]  # M is symmetric


@njit(cache=True)
def jacobian_transpose_solve(arms: np.ndarray, units: np.ndarray, wrench: np.ndarray, out: np.ndarray) -> float:
    """Scalar kernel: solve ``Jᵀ P = wrench`` for the extension forces P (eq. 38, sign per
    the module docstring; J from :func:`motionbase.platform.kinematics.jacobian_rows_kernel`).
    Returns the pivot ratio (0 when singular); ``wrench`` is kept."""
    A = np.empty((6, 6))
    jacobian_rows_kernel(arms, units, A.T)  # fills A = Jᵀ
    return solve6(A, wrench.copy(), out)


@njit(cache=True)
def inverse_dynamics_kernel(
    code: int,
    base: np.ndarray,
    plat: np.ndarray,
    neutral: np.ndarray,
    body: np.ndarray,
    legs: np.ndarray,
    gravity: np.ndarray,
    pose: np.ndarray,
    twist: np.ndarray,
    accel: np.ndarray,
    out: np.ndarray,
) -> float:
    """Scalar kernel: extension forces ``out`` (6,) for one pose, twist and twist rate
    (paper 002 eqs. 35-38).  Returns the Jacobian pivot ratio (≈0 when singular)."""
    R, arms, units, lengths = pose_geometry_arrays(code, base, plat, neutral, pose)
    w = np.empty(6)
    required_wrench_kernel(body, legs, gravity, R, arms, units, lengths, twist, accel, w)
    return jacobian_transpose_solve(arms, units, w, out)


#: Twist (eq. 33) and twist rate (eq. 34) from actuator rates, one pose: the kinematics kernel.
platform_rates_kernel = forward_rates_kernel


@njit(cache=True)
def actuator_inverse_dynamics_kernel(
    code: int,
    base: np.ndarray,
    plat: np.ndarray,
    neutral: np.ndarray,
    body: np.ndarray,
    legs: np.ndarray,
    gravity: np.ndarray,
    pose: np.ndarray,
    lengths_rate: np.ndarray,
    lengths_accel: np.ndarray,
    twist: np.ndarray,
    accel: np.ndarray,
    out: np.ndarray,
) -> float:
    """Scalar kernel: extension forces for a pose and actuator velocities and
    accelerations (eqs. 33-34, then 35-38), the form paper 002's controller uses.
    ``twist`` and ``accel`` (6,) receive the platform rates.  Returns the pivot ratio."""
    R, arms, units, lengths = pose_geometry_arrays(code, base, plat, neutral, pose)
    w = np.empty(6)
    r1 = forward_rates_kernel(arms, units, lengths, lengths_rate, lengths_accel, twist, accel)
    required_wrench_kernel(body, legs, gravity, R, arms, units, lengths, twist, accel, w)
    r2 = jacobian_transpose_solve(arms, units, w, out)
    return min(r1, r2)


@njit(cache=True)
def _batch_inverse_dynamics(code, base, plat, neutral, body, legs, gravity, pose, twist, accel, out, ratio):
    for n in range(pose.shape[0]):
        ratio[n] = inverse_dynamics_kernel(
            code, base, plat, neutral, body, legs, gravity, pose[n], twist[n], accel[n], out[n]
        )


@njit(cache=True)
def _batch_actuator_inverse_dynamics(
    code, base, plat, neutral, body, legs, gravity, pose, lrate, laccel, twist, accel, out, ratio
):
    for n in range(pose.shape[0]):
        ratio[n] = actuator_inverse_dynamics_kernel(
            code, base, plat, neutral, body, legs, gravity, pose[n], lrate[n], laccel[n], twist[n], accel[n], out[n]
        )


@njit(cache=True)
def _batch_wrench(code, base, plat, neutral, body, legs, gravity, pose, twist, accel, out):
    for n in range(pose.shape[0]):
        R, arms, units, lengths = pose_geometry_arrays(code, base, plat, neutral, pose[n])
        required_wrench_kernel(body, legs, gravity, R, arms, units, lengths, twist[n], accel[n], out[n])


# ----------------------------------------------------------------------------- vectorised API


def _rows(name: str, x, n: int | None = None) -> np.ndarray:
    a = np.ascontiguousarray(np.atleast_2d(np.asarray(x, dtype=float)))
    if a.ndim != 2 or a.shape[1] != 6:
        raise DataError(f"{name} must have shape (6,) or (N, 6), got {np.shape(x)}")
    if n is not None and a.shape[0] != n:
        a = np.ascontiguousarray(np.broadcast_to(a, (n, 6)))
    return a


def _check_singular(ratio: np.ndarray) -> None:
    check_jacobian(ratio, "the actuator forces are not determined")


def required_wrench(model: DynamicsModel, pose: ArrayLike, twist: ArrayLike, twist_rate: ArrayLike) -> np.ndarray:
    """Wrench ``[F; M]`` (N, 6) about the {P} origin, in {B}, that the actuators must
    exert on the platform (eqs. 35-37 with gravity; leg inertia if the model has it)."""
    pose = _rows("pose", pose)
    n = pose.shape[0]
    twist, accel = _rows("twist", twist, n), _rows("twist_rate", twist_rate, n)
    out = np.empty((n, 6))
    _batch_wrench(*model.kernel_args, pose, twist, accel, out)
    return out


def inverse_dynamics(model: DynamicsModel, pose: ArrayLike, twist: ArrayLike, twist_rate: ArrayLike) -> np.ndarray:
    """Actuator extension forces (N, 6) for N samples of platform motion (paper 002 eqs. 35-38).

    Parameters
    ----------
    pose : (6,) or (N, 6) offset from neutral, m and rad.
    twist : (6,) or (N, 6) ``[v; ω]`` in {B}.
    twist_rate : (6,) or (N, 6) ``[a; ε]`` in {B}.

    Returns
    -------
    (N, 6) N, positive pushing the platform away from the base (``= −P`` of eq. 38).

    Raises
    ------
    SingularityError
        At a sample where the Jacobian is singular.

    Examples
    --------
    Statics at neutral: the hydraulic rig's 300 kg platform at rest is held up
    by six equal pushing forces whose vertical components add up to ``m g``:

    >>> import numpy as np
    >>> from motionbase.platform.loader import load_stewart_rig
    >>> from motionbase.platform.dynamics import dynamics_model, inverse_dynamics
    >>> from motionbase.platform.kinematics import inverse_kinematics
    >>> rig = load_stewart_rig("hydraulic-6dof")
    >>> P = inverse_dynamics(dynamics_model(rig), np.zeros(6), np.zeros(6), np.zeros(6))
    >>> np.round(P, 1).tolist()
    [[578.7, 578.7, 578.7, 578.7, 578.7, 578.7]]
    >>> u = inverse_kinematics(rig, np.zeros(6)).units[0]  # leg directions, base → platform
    >>> round(float(-(P[0] @ u[:, 2])), 3), round(300.0 * 9.80665, 3)  # upward sum (z is down), m g
    (2941.995, 2941.995)
    """
    pose = _rows("pose", pose)
    n = pose.shape[0]
    twist, accel = _rows("twist", twist, n), _rows("twist_rate", twist_rate, n)
    out = np.empty((n, 6))
    ratio = np.empty(n)
    _batch_inverse_dynamics(*model.kernel_args, pose, twist, accel, out, ratio)
    _check_singular(ratio)
    return out


def inverse_dynamics_from_actuators(
    model: DynamicsModel, pose: ArrayLike, lengths_rate: ArrayLike, lengths_accel: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Actuator forces from a pose and actuator velocities and accelerations.

    Solves eq. 33 for the twist and eq. 34 for the twist rate, then eqs. 35-38:
    what paper 002's controller does once forward kinematics has given the pose.

    Returns
    -------
    forces : (N, 6) N; twist : (N, 6); twist_rate : (N, 6).
    """
    pose = _rows("pose", pose)
    n = pose.shape[0]
    lrate, laccel = _rows("lengths_rate", lengths_rate, n), _rows("lengths_accel", lengths_accel, n)
    out, twist, accel, ratio = np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6)), np.empty(n)
    _batch_actuator_inverse_dynamics(*model.kernel_args, pose, lrate, laccel, twist, accel, out, ratio)
    _check_singular(ratio)
    return out, twist, accel


__all__ = [
    "DEFAULT_LEG_RADIUS",
    "DynamicsModel",
    "LegMassProperties",
    "actuator_inverse_dynamics_kernel",
    "combine_bodies",
    "dynamics_model",
    "inverse_dynamics",
    "inverse_dynamics_from_actuators",
    "inverse_dynamics_kernel",
    "jacobian_transpose_solve",
    "leg_mass_properties",
    "mass_matrix_kernel",
    "platform_body",
    "platform_rates_kernel",
    "pose_geometry",
    "pose_geometry_arrays",
    "required_wrench",
    "required_wrench_kernel",
]
