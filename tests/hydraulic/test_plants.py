"""The two plants: energy, loop closure, agreement with each other and with inverse dynamics."""

import mujoco
import numpy as np
import pytest
from mechanics import kinetic_and_potential, sinusoid

from motionbase import rotations as rot
from motionbase.experiments.hydraulic_robustness import cylinder_payload
from motionbase.hydraulic.plants import Plant
from motionbase.hydraulic.plants import analytic as an
from motionbase.hydraulic.plants.mujoco_plant import MujocoPlant, MujocoSettings, PendulumPayload, mujoco_model
from motionbase.platform import dynamics as dyn
from motionbase.platform import kinematics as kin
from motionbase.platform.rig import with_payload

DT = 1e-3
AMPLITUDE = 0.04  # smallest amplitude of the test sinusoid, m or rad


@pytest.fixture(scope="module")
def payload_rig(hydraulic):
    return with_payload(hydraulic, cylinder_payload())


def _open_loop(plants, model, seconds):
    """Drive plants with the same inverse-dynamics forces (mid-step samples of the sinusoid);
    return the largest pose difference between the first two and from the trajectory."""
    pose0, twist0, _ = sinusoid(0.0)
    for p in plants:
        p.reset(pose0, twist0)
    between, off = 0.0, 0.0
    for k in range(int(round(seconds / DT))):
        pose, twist, rate = sinusoid((k + 0.5) * DT)
        forces = dyn.inverse_dynamics(model, pose, twist, rate)[0]
        for p in plants:
            p.step(forces, DT)
        target = sinusoid((k + 1) * DT)[0]
        off = max(off, np.abs(plants[0].pose() - target).max())
        if len(plants) > 1:
            between = max(between, np.abs(plants[0].pose() - plants[1].pose()).max())
    return between, off


def _tracking(plant, rig, model, seconds, kp=2e5, kd=4e3, record=None):
    """Inverse-dynamics feedforward plus a PD on actuator lengths (tests only: it keeps the
    open-loop-unstable platform on the trajectory long enough to look at the loops)."""
    pose0, twist0, _ = sinusoid(0.0)
    plant.reset(pose0, twist0)
    for k in range(int(round(seconds / DT))):
        pose, twist, rate = sinusoid((k + 0.5) * DT)
        ik = kin.inverse_kinematics(rig, pose)
        forces = (
            dyn.inverse_dynamics(model, pose, twist, rate)[0]
            + kp * (ik.lengths[0] - plant.lengths())
            + kd * (kin.actuator_velocities(ik, twist)[0] - plant.velocities())
        )
        plant.step(forces, DT)
        if record is not None:
            record(plant)


# ----------------------------------------------------------------------------- interface


def test_both_plants_are_plants(hydraulic):
    a = an.AnalyticPlant(an.analytic_model(hydraulic))
    m = MujocoPlant(mujoco_model(hydraulic))
    for p in (a, m):
        assert isinstance(p, Plant)
        p.reset([0.01, 0, -0.02, 0, 0.02, 0])
        np.testing.assert_allclose(
            p.lengths(), kin.actuator_lengths(hydraulic, [0.01, 0, -0.02, 0, 0.02, 0])[0], atol=1e-12
        )


@pytest.mark.parametrize("kind", ["analytic", "mujoco"])
def test_friction_is_subtracted_from_the_force(hydraulic, kind):
    """P = P^H − P^F: friction +100 N on an actuator is the same as 100 N less force."""
    make = (
        (lambda: an.AnalyticPlant(an.analytic_model(hydraulic)))
        if kind == "analytic"
        else (lambda: MujocoPlant(mujoco_model(hydraulic)))
    )
    forces = np.full(6, 600.0)
    friction = np.array([100.0, 0, 0, 0, 0, -50.0])
    a, b = make(), make()
    for _ in range(20):
        a.step(forces, DT, friction=friction)
        b.step(forces - friction, DT)
    np.testing.assert_array_equal(a.pose(), b.pose())
    assert np.abs(a.pose()).max() > 1e-4  # unbalanced forces moved it


def test_step_equals_simulate(hydraulic):
    """Sample by sample equals the whole series."""
    model = an.analytic_model(hydraulic)
    rng = np.random.default_rng(1)
    forces = 580.0 + rng.normal(0, 30, (50, 6))
    state = an.initial_state([0.01, 0, 0, 0, 0.01, 0], np.full(6, 0.01))
    series = an.simulate(model, state, forces, DT)
    plant = an.AnalyticPlant(model, [0.01, 0, 0, 0, 0.01, 0], np.full(6, 0.01))
    for k in range(50):
        state, out = an.step(model, state, forces[k], DT)
        plant.step(forces[k], DT)
        np.testing.assert_array_equal(state, series[k])
    np.testing.assert_array_equal(plant.state, series[-1])
    np.testing.assert_allclose(out.lengths, kin.actuator_lengths(hydraulic, state[:6])[0], rtol=1e-15)
    # a long step is split into max_step substeps
    s2, _ = an.step(model, series[0], forces[1], 2 * DT)
    s1, _ = an.step(model, an.step(model, series[0], forces[1], DT)[0], forces[1], DT)
    np.testing.assert_allclose(s2, s1, rtol=0, atol=1e-15)


# ----------------------------------------------------------------------------- analytic plant


@pytest.mark.parametrize("actuator_masses", [False, True])
def test_inverse_dynamics_forces_reproduce_trajectory_on_analytic_plant(hydraulic, actuator_masses):
    model = dyn.dynamics_model(hydraulic, leg_masses=actuator_masses)
    plant = an.AnalyticPlant(an.analytic_model(hydraulic, actuator_masses=actuator_masses))
    _, off = _open_loop([plant], model, 1.5)
    assert off < 1e-4  # ZOH error of midpoint forces, grown by the open-loop instability


def _actuator_potential(forces, lengths):
    """Constant extension forces are conservative: V = −Σ P_j l_j."""
    return -forces @ lengths


def test_analytic_plant_conserves_energy(hydraulic):
    """Constant forces, no friction: T + V_gravity − Σ P l is constant (T, V independent of the plant)."""
    model = an.analytic_model(hydraulic)
    forces = dyn.inverse_dynamics(
        dyn.dynamics_model(hydraulic, leg_masses=True), np.zeros(6), np.zeros(6), np.zeros(6)
    )[0]
    twist0 = np.array([0.05, -0.04, 0.03, 0.1, -0.08, 0.12])
    plant = an.AnalyticPlant(model, np.zeros(6), twist0)

    def energy():
        q = plant.pose()
        qdot = np.concatenate(
            [plant.twist()[:3], np.linalg.solve(rot.angular_velocity_matrix(q[3:]), plant.twist()[3:])]
        )
        T, V = kinetic_and_potential(hydraulic, model.dynamics.body, model.dynamics.legs, q, qdot)
        return T, V + _actuator_potential(forces, plant.lengths())

    T0, V0 = energy()
    drift = 0.0
    for _ in range(10):
        for _ in range(200):
            plant.step(forces, DT)
        T, V = energy()
        drift = max(drift, abs(T + V - T0 - V0))
    assert np.abs(plant.pose()).max() > 0.05  # it moved a lot
    assert drift < 1e-7 * T0


# ----------------------------------------------------------------------------- MuJoCo plant


def test_mujoco_plant_conserves_energy(hydraulic):
    """MuJoCo's own energy plus the actuators' potential, constant forces, 2 s (RK4, 0.5 ms)."""
    mj = mujoco_model(hydraulic)
    forces = dyn.inverse_dynamics(
        dyn.dynamics_model(hydraulic, leg_masses=True), np.zeros(6), np.zeros(6), np.zeros(6)
    )[0]
    twist0 = np.array([0.05, -0.04, 0.03, 0.1, -0.08, 0.12])
    plant = MujocoPlant(mj, np.zeros(6), twist0)
    # MuJoCo's kinetic energy matches the independent formula (same bodies, same inertias)
    legs = dyn.leg_mass_properties(hydraulic)
    T_indep, _ = kinetic_and_potential(hydraulic, hydraulic.platform, legs, np.zeros(6), twist0)  # E(0) = I
    V0, T0 = plant.energy()
    assert T0 == pytest.approx(T_indep, rel=1e-12)
    E0 = T0 + V0 + _actuator_potential(forces, plant.lengths())
    drift = 0.0
    for _ in range(10):
        for _ in range(200):
            plant.step(forces, DT)
        V, T = plant.energy()
        drift = max(drift, abs(T + V + _actuator_potential(forces, plant.lengths()) - E0))
    assert np.abs(plant.pose()).max() > 0.05
    assert drift < 1e-4 * T0


@pytest.mark.parametrize("config", ["legs", "massless", "pendulum"])
def test_loop_closure_error_below_10_micrometres(hydraulic, config):
    """Piston tip to platform joint, along a tracked 3 s six-axis sinusoid."""
    if config == "legs":
        mj, model = mujoco_model(hydraulic), dyn.dynamics_model(hydraulic, leg_masses=True)
    elif config == "massless":
        mj, model = mujoco_model(hydraulic, actuator_masses=False), dyn.dynamics_model(hydraulic)
    else:
        mj = mujoco_model(hydraulic, pendulum=PendulumPayload())
        model = dyn.dynamics_model(hydraulic, leg_masses=True, mass_correction=False)
    plant = MujocoPlant(mj)
    worst = [0.0]

    def record(p):
        worst[0] = max(worst[0], p.loop_closure_error().max())

    _tracking(plant, hydraulic, model, 3.0, record=record)
    assert worst[0] < 1e-5


@pytest.mark.parametrize("config", ["legs", "massless", "payload"])
def test_analytic_and_mujoco_plants_agree_under_the_same_forces(hydraulic, payload_rig, config):
    """Identical force series, open loop, 1.5 s: the poses agree to < 0.25 % of the motion."""
    rig = payload_rig if config == "payload" else hydraulic
    masses = config != "massless"
    model = dyn.dynamics_model(rig, leg_masses=masses)
    plants = [
        MujocoPlant(mujoco_model(rig, actuator_masses=masses)),
        an.AnalyticPlant(an.analytic_model(rig, actuator_masses=masses)),
    ]
    between, off = _open_loop(plants, model, 1.5)
    assert between < 1e-4
    assert off < 1e-3  # and both followed the trajectory


def test_actuator_response_predicts_accelerations(hydraulic):
    """L̈ = A P + b: the analytic map against a finite difference of the plant's actuator velocities,
    and against MuJoCo's map (an independent model; its soft constraints make the
    slides ~0.1 % more compliant)."""
    pose, twist = np.array([0.02, -0.01, -0.03, 0.03, -0.02, 0.05]), np.array([0.1, -0.05, 0.08, 0.2, -0.1, 0.15])
    forces = np.array([500.0, 700.0, 600.0, 800.0, 400.0, 650.0])
    a = an.AnalyticPlant(an.analytic_model(hydraulic), pose, twist)
    A, b = a.actuator_response()
    v0 = a.velocities()
    h = 1e-5
    a.step(forces, h)  # one RK4 step
    np.testing.assert_allclose((a.velocities() - v0) / h, A @ forces + b, rtol=1e-4, atol=1e-4)
    m = MujocoPlant(mujoco_model(hydraulic), pose, twist)
    A2, b2 = m.actuator_response()
    np.testing.assert_allclose(A2, A, atol=2e-3 * np.abs(A).max())
    np.testing.assert_allclose(b2, b, atol=1e-3 * np.abs(b).max())


def test_pendulum_swings_at_its_natural_frequency(hydraulic):
    """Cases L, M: an inverted pendulum held up by its spring, platform held by a stiff PD.

    Tipped 0.05 rad it oscillates at f √(1 − ζ²) and decays back upright; hung the wrong
    way up it would swing at ≈2.5 Hz instead of 1.96 Hz.
    """
    pend = PendulumPayload()
    mj = mujoco_model(hydraulic, pendulum=pend)
    plant = MujocoPlant(mj)
    jnt = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_JOINT, "pendulum")
    adr = plant.model.jnt_qposadr[jnt]
    plant.data.qpos[adr : adr + 4] = [np.cos(0.025), np.sin(0.025), 0.0, 0.0]  # 0.05 rad about x
    mujoco.mj_forward(plant.model, plant.data)
    hold = (
        dyn.inverse_dynamics(dyn.dynamics_model(hydraulic, leg_masses=True), np.zeros(6), np.zeros(6), np.zeros(6))[0]
        + pend.mass * 9.80665 / 6 / 0.85
    )
    L0 = hydraulic.neutral_lengths
    tilt, t = [], []
    for k in range(2000):
        plant.step(hold + 5e6 * (L0 - plant.lengths()) - 2e4 * plant.velocities(), DT)
        q = plant.data.qpos[adr : adr + 4]
        tilt.append(2 * np.arctan2(q[1], q[0]))
        t.append(plant.time)
    tilt, t = np.array(tilt), np.array(t)
    up = np.flatnonzero((tilt[:-1] < 0) & (tilt[1:] >= 0))
    period = np.mean(np.diff(t[up][:3]))
    assert 1 / period == pytest.approx(pend.frequency * np.sqrt(1 - pend.damping_ratio**2), rel=0.03)
    assert abs(tilt[-1]) < 0.05 * 0.05  # back upright


def test_mujoco_settings_are_applied(hydraulic):
    st = MujocoSettings(timestep=1e-3, integrator="implicitfast")
    mj = mujoco_model(hydraulic, settings=st)
    assert mj.model.opt.timestep == 1e-3
    assert mj.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    np.testing.assert_allclose(mj.model.eq_solref[:, 0], 2e-3)
    plant = MujocoPlant(mj)
    with pytest.raises(Exception, match="whole number"):
        plant.step(np.zeros(6), 1.5e-3)


@pytest.mark.parametrize("sequence", rot.SEQUENCES)
def test_euler_rates_invert_the_angular_velocity_matrix(sequence, rng):
    """The analytic plant integrates orientation through φ̇ = E⁻¹ ω (paper 002 eq. 3)."""
    code = rot.SEQUENCES.index(sequence)
    for _ in range(5):
        angles = rng.uniform(-0.5, 0.5, 3) + (np.array([0.0, np.pi / 2, 0.0]) if sequence == rot.Z_X_Z else 0.0)
        rates = rng.normal(size=3)
        out = np.empty(3)
        an.euler_rates_kernel(code, angles, rot.angular_velocity(angles, rates, sequence), out)
        np.testing.assert_allclose(out, rates, atol=1e-12)


def test_roll_pitch_yaw_rates_from_the_rotation_equal_the_general_euler_rates(rng):
    """The trigonometry-free fast path of the analytic plant against E(φ)⁻¹ω for any sequence."""
    from motionbase.hydraulic.plants.analytic import euler_rates_kernel, roll_pitch_yaw_rates_kernel
    from motionbase.rotations import euler_to_matrix

    for _ in range(200):
        angles, omega = rng.uniform(-1.3, 1.3, 3), rng.normal(size=3)
        general, fast = np.empty(3), np.empty(3)
        euler_rates_kernel(0, angles, omega, general)
        roll_pitch_yaw_rates_kernel(np.ascontiguousarray(euler_to_matrix(angles)), omega, fast)
        np.testing.assert_allclose(fast, general, rtol=1e-12, atol=1e-12)
