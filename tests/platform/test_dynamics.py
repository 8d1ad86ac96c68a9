"""Inverse dynamics checked against statics, Lagrange's equations and an independent multibody model."""

import dataclasses

import numpy as np
import pytest
from mechanics import kinetic_and_potential, sinusoid

from motionbase import rotations as rot
from motionbase.body import RigidBody
from motionbase.errors import SingularityError
from motionbase.motion import STANDARD_GRAVITY
from motionbase.platform import dynamics as dyn
from motionbase.platform import kinematics as kin
from motionbase.platform.rig import StewartRig

G = STANDARD_GRAVITY


@pytest.fixture(scope="module")
def offset_rig(hydraulic):
    """The hydraulic rig with an off-centre centre of mass and a full inertia tensor."""
    inertia = np.array([[36.0, 2.0, -1.5], [2.0, 40.0, 3.0], [-1.5, 3.0, 54.0]])
    body = RigidBody(300.0, inertia, np.array([0.05, -0.03, -0.12]))
    return dataclasses.replace(hydraulic, platform=body)


# ----------------------------------------------------------------------------- statics


def test_static_equilibrium_at_neutral(hydraulic):
    """At rest the six extension forces hold up m g: vertical sum m g, no net horizontal force."""
    model = dyn.dynamics_model(hydraulic)
    P = dyn.inverse_dynamics(model, np.zeros(6), np.zeros(6), np.zeros(6))[0]
    u = kin.inverse_kinematics(hydraulic, np.zeros(6)).units[0]
    assert np.all(P > 0)  # the actuators push (z is down, the legs point up)
    up = -(P[:, None] * u).sum(axis=0)
    np.testing.assert_allclose(up, [0.0, 0.0, 300.0 * G], atol=1e-9 * 300 * G)
    # By symmetry every leg carries the same load: m g / (6 cos of the leg's tilt).
    np.testing.assert_allclose(P, 300.0 * G / (6 * -u[:, 2]), rtol=1e-6)


def test_static_virtual_work_general_pose(offset_rig, rng):
    """At rest, forces P hold the platform iff m g z_c(q) − Σ P_j l_j(q) is stationary:
    checked with finite differences of the lengths, at poses away from neutral."""
    model = dyn.dynamics_model(offset_rig)
    body = offset_rig.platform
    for _ in range(3):
        q = rng.uniform(-1, 1, 6) * [0.05, 0.05, 0.05, 0.1, 0.1, 0.1]
        P = dyn.inverse_dynamics(model, q, np.zeros(6), np.zeros(6))[0]

        def potential(q):
            r, R = kin.pose_to_transform(offset_rig, q)
            z_c = (r + R @ body.centre_of_mass)[2]
            return -body.mass * G * z_c - P @ kin.actuator_lengths(offset_rig, q)[0]

        h = 1e-5
        grad = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(6)]
        np.testing.assert_allclose(grad, 0.0, atol=1e-6 * body.mass * G)


def test_mass_correction_and_payload(hydraulic):
    rig = dataclasses.replace(hydraulic, payload=RigidBody(50.0, np.diag([0.3, 0.3, 0.25]), np.zeros(3)))
    zeros = np.zeros(6)
    base = dyn.inverse_dynamics(dyn.dynamics_model(rig, payload=False), zeros, zeros, zeros)[0]
    with_payload = dyn.inverse_dynamics(dyn.dynamics_model(rig), zeros, zeros, zeros)[0]
    corrected = dyn.inverse_dynamics(dyn.dynamics_model(rig, payload=False, mass_correction=True), zeros, zeros, zeros)[
        0
    ]
    np.testing.assert_allclose(with_payload / base, 350.0 / 300.0, rtol=1e-12)
    np.testing.assert_allclose(corrected / base, (300.0 + 6 * rig.piston_mass) / 300.0, rtol=1e-12)


def test_combine_bodies_parallel_axis():
    a = RigidBody(2.0, np.zeros((3, 3)), np.array([1.0, 0.0, 0.0]))
    b = RigidBody(2.0, np.eye(3), np.array([-1.0, 0.0, 0.0]))
    c = dyn.combine_bodies(a, b)
    assert c.mass == 4.0
    np.testing.assert_allclose(c.centre_of_mass, 0.0)
    np.testing.assert_allclose(c.inertia, np.eye(3) + np.diag([0.0, 4.0, 4.0]))


# ----------------------------------------------------------------------------- Lagrange


@pytest.mark.parametrize("leg_masses", [False, True])
def test_inverse_dynamics_satisfies_lagrange_equations(offset_rig, rng, leg_masses):
    """Generalised actuator forces (∂l/∂q)ᵀ P equal d/dt ∂T/∂q̇ − ∂T/∂q + ∂V/∂q, all six of them.

    T and V come from body velocities written out independently of the kernel; the
    derivatives are finite differences.  Gyroscopic and Coriolis terms, which do no
    work and escape a power balance, are checked too.
    """
    model = dyn.dynamics_model(offset_rig, leg_masses=leg_masses)
    body, legs = model.body, model.legs
    q0 = rng.uniform(-1, 1, 6) * [0.05, 0.05, 0.05, 0.1, 0.1, 0.1]
    q1 = rng.uniform(-1, 1, 6) * [0.3, 0.3, 0.3, 0.6, 0.6, 0.6]
    q2 = rng.uniform(-1, 1, 6) * [2.0, 2.0, 2.0, 3.0, 3.0, 3.0]

    def path(t):
        return q0 + q1 * t + 0.5 * q2 * t**2, q1 + q2 * t

    def momentum(q, qd):
        h = 1e-2  # T is quadratic in q̇: the central difference is exact
        return np.array(
            [
                (
                    kinetic_and_potential(offset_rig, body, legs, q, qd + h * e)[0]
                    - kinetic_and_potential(offset_rig, body, legs, q, qd - h * e)[0]
                )
                / (2 * h)
                for e in np.eye(6)
            ]
        )

    def d5(f, h):  # five-point central difference at 0
        return (f(-2 * h) - 8 * f(-h) + 8 * f(h) - f(2 * h)) / (12 * h)

    dpdt = d5(lambda t: momentum(*path(t)), 1e-3)
    lagrangian_grad = np.array(
        [
            d5(lambda x, e=e: np.subtract(*kinetic_and_potential(offset_rig, body, legs, q0 + x * e, q1)), 1e-4)
            for e in np.eye(6)
        ]
    )
    Q_lagrange = dpdt - lagrangian_grad
    dl_dq = np.array([d5(lambda x, e=e: kin.actuator_lengths(offset_rig, q0 + x * e)[0], 1e-4) for e in np.eye(6)])
    twist = np.concatenate([q1[:3], rot.angular_velocity(q0[3:], q1[3:])])
    twist_rate = np.concatenate([q2[:3], rot.angular_acceleration(q0[3:], q1[3:], q2[3:])])
    P = dyn.inverse_dynamics(model, q0, twist, twist_rate)[0]
    np.testing.assert_allclose(dl_dq @ P, Q_lagrange, atol=1e-6 * np.abs(Q_lagrange).max())


def test_gravity_and_offset_matter(offset_rig):
    """The checks above would see a missing gravity or centre-of-mass term: both change the forces."""
    zeros = np.zeros(6)
    with_g = dyn.inverse_dynamics(dyn.dynamics_model(offset_rig), zeros, zeros, zeros)[0]
    without_g = dyn.inverse_dynamics(dyn.dynamics_model(offset_rig, gravity=0.0), zeros, zeros, zeros)[0]
    np.testing.assert_allclose(without_g, 0.0, atol=1e-12)
    assert np.ptp(with_g) > 50.0  # the offset centre of mass loads the legs unevenly


# ----------------------------------------------------------------------------- actuator space


def test_actuator_space_form_matches_kinematics(hydraulic, rng):
    """Eqs. 33-34 inside the kernel give the same twist, twist rate and forces as kinematics.py."""
    model = dyn.dynamics_model(hydraulic, leg_masses=True)
    poses = rng.uniform(-1, 1, (5, 6)) * [0.05, 0.05, 0.05, 0.1, 0.1, 0.1]
    twist = rng.normal(size=(5, 6)) * 0.3
    rate = rng.normal(size=(5, 6)) * 2.0
    ik = kin.inverse_kinematics(hydraulic, poses)
    ldot = kin.actuator_velocities(ik, twist)
    lddot = kin.actuator_accelerations(ik, twist, rate)
    P, tw, acc = dyn.inverse_dynamics_from_actuators(model, poses, ldot, lddot)
    np.testing.assert_allclose(tw, twist, atol=1e-12)
    np.testing.assert_allclose(acc, rate, atol=1e-10)
    np.testing.assert_allclose(P, dyn.inverse_dynamics(model, poses, twist, rate), rtol=1e-10)
    # the scalar kernel used in a control loop gives the same numbers
    out, t1, a1 = np.empty(6), np.empty(6), np.empty(6)
    ratio = dyn.actuator_inverse_dynamics_kernel(*model.kernel_args, poses[0], ldot[0], lddot[0], t1, a1, out)
    assert ratio > 1e-6
    np.testing.assert_allclose(out, P[0], rtol=1e-12)


def test_singular_jacobian_raises(hydraulic):
    """Vertical parallel legs cannot resist a horizontal force."""
    pts = hydraulic.platform_joints
    rig = StewartRig(
        "parallel",
        "",
        "",
        pts,
        pts,
        np.array([0.0, 0.0, -1.0]),
        hydraulic.limits,
        hydraulic.platform,
        hydraulic.payload,
        np.zeros(3),
    )
    with pytest.raises(SingularityError, match="singular"):
        dyn.inverse_dynamics(dyn.dynamics_model(rig), np.zeros(6), np.zeros(6), [1.0, 0, 0, 0, 0, 0])


# ----------------------------------------------------------------------------- against MuJoCo


def test_massless_inverse_dynamics_drives_mujoco_along_the_trajectory(hydraulic):
    """Paper 002's inverse dynamics (massless legs) applied open loop to the MuJoCo
    multibody model with massless legs reproduces a 6-axis sinusoid for 1 s.

    The rig under constant leg forces is unstable (compressed struts have negative
    geometric stiffness, e-folding in ~0.3 s), so any force error grows; 1 s keeps
    the test sensitive (a missing gyroscopic term moves yaw by ~0.1 rad) and the
    drift from the zero-order hold small.
    """
    from motionbase.hydraulic.plants.mujoco_plant import MujocoPlant, mujoco_model

    model = dyn.dynamics_model(hydraulic)
    plant = MujocoPlant(mujoco_model(hydraulic, actuator_masses=False))
    pose0, twist0, _ = sinusoid(0.0)
    plant.reset(pose0, twist0)
    dt = 1e-3
    worst = 0.0
    for k in range(1000):
        pose, twist, rate = sinusoid((k + 0.5) * dt)  # mid-step forces for the zero-order hold
        plant.step(dyn.inverse_dynamics(model, pose, twist, rate)[0], dt)
        worst = max(worst, np.abs(plant.pose() - sinusoid((k + 1) * dt)[0]).max())
    assert worst < 5e-4  # m and rad, against amplitudes of 0.04-0.1


@pytest.mark.parametrize("leg_masses", [False, True])
def test_mass_matrix_is_the_wrench_kernels_acceleration_part(offset_rig, rng, leg_masses):
    """mass_matrix_kernel against the unit-vector method (Walker & Orin 1982): column k is the
    wrench at zero twist and gravity with twist rate e_k; and it is symmetric positive definite."""
    model = dyn.dynamics_model(offset_rig, leg_masses=leg_masses)
    code, base, plat, neutral, body, legs, _ = model.kernel_args
    for _ in range(5):
        pose = rng.normal(0.0, 0.03, 6)
        R, arms, units, lengths = dyn.pose_geometry_arrays(code, base, plat, neutral, pose)
        by_columns, column = np.empty((6, 6)), np.empty(6)
        for k in range(6):
            e = np.zeros(6)
            e[k] = 1.0
            dyn.required_wrench_kernel(body, legs, np.zeros(3), R, arms, units, lengths, np.zeros(6), e, column)
            by_columns[:, k] = column
        M = np.empty((6, 6))
        dyn.mass_matrix_kernel(body, legs, R, arms, units, lengths, M)
        np.testing.assert_allclose(M, by_columns, rtol=0, atol=1e-12 * np.abs(by_columns).max())
        np.testing.assert_allclose(M, M.T, atol=1e-12 * np.abs(M).max())
        assert np.linalg.eigvalsh(M).min() > 0
