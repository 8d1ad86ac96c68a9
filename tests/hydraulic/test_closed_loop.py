"""Closed-loop hydraulic simulation: plant stick-slip friction, the loop, eq. 54."""

import numpy as np
import pytest

from motionbase.errors import ConfigError, DataError, MotionbaseError
from motionbase.friction import FrictionParams
from motionbase.hydraulic import controller as mbc
from motionbase.hydraulic.closed_loop import mean_error, simulate, stick_slip_friction
from motionbase.hydraulic.plants.analytic import AnalyticPlant, analytic_model
from motionbase.hydraulic.plants.mujoco_plant import MujocoPlant, mujoco_model
from motionbase.hydraulic.servovalve import ServovalveParams, current_for_force, piston_force
from motionbase.motion import PlatformMotion
from motionbase.platform import dynamics as dyn
from motionbase.platform import kinematics as kin

DT = 1e-3


def _sinusoid_at(t):
    """A smooth six-axis sinusoid that reverses every leg, at times t."""
    from motionbase import rotations as rot

    t = np.asarray(t, dtype=float)
    amp = np.array([0.04, 0.03, 0.04, 0.04, 0.03, 0.05])
    w = 2 * np.pi * np.array([0.5, 0.7, 0.9, 0.6, 0.8, 0.4])
    pose = amp * np.sin(w * t[:, None])
    rate = amp * w * np.cos(w * t[:, None])
    acc = -amp * w**2 * np.sin(w * t[:, None])
    return PlatformMotion(
        t,
        pose,
        rate[:, :3],
        rot.angular_velocity(pose[:, 3:], rate[:, 3:]),
        acc[:, :3],
        rot.angular_acceleration(pose[:, 3:], rate[:, 3:], acc[:, 3:]),
    )


def _sinusoid_motion(seconds):
    return _sinusoid_at(np.arange(int(round(seconds / DT))) * DT)


# ----------------------------------------------------------------------------- plant friction


def test_one_decoupled_actuator_obeys_eq39_by_hand():
    """A = diag(1/m): holding force, breakaway and sliding against hand-derived numbers."""
    fp = FrictionParams()
    m = 50.0
    A = np.eye(6) / m
    b = np.full(6, -2.0)  # e.g. gravity along the legs
    H = np.array([0.0, 200.0, 500.0, 0.0, 300.0, -300.0])
    v = np.array([0.0, 4e-4, 0.0, 0.2, 0.2, -0.3])
    f, held = stick_slip_friction(fp, H, v, A, b, DT)
    # stuck: P^F = P^ext = H + m b + m v/dt (the force that stops it by the end of the step)
    hold1 = H[0] + m * b[0] + m * v[0] / DT
    hold2 = H[1] + m * b[1] + m * v[1] / DT
    assert f[0] == pytest.approx(hold1) and f[1] == pytest.approx(hold2)
    assert held[0] and held[1]
    # stuck but |P^ext| = 400 N > F_S: breaks away at F_S sgn(P^ext) (eq. 39)
    assert H[2] + m * b[2] > fp.stiction_n
    assert f[2] == pytest.approx(fp.stiction_n) and not held[2]
    # sliding: F_C sgn(l̇) + b l̇
    for j in (3, 4, 5):
        assert f[j] == pytest.approx(np.sign(v[j]) * fp.coulomb_n + fp.viscous_n_s_per_m * v[j])
        assert not held[j]


def test_a_reversal_within_the_step_is_not_jumped_over():
    """Sliding at 2 mm/s against a 60 N net pull: sliding friction would carry it through zero in one
    step, so it is treated as reaching l̇ = 0 and held (its P^ext is below F_S)."""
    fp = FrictionParams()
    m = 50.0
    A, b = np.eye(6) / m, np.zeros(6)
    v = np.array([2e-3, 0.1, 0.1, 0.1, 0.1, 0.1])
    H = np.array([-60.0, 0, 0, 0, 0, 0])
    f, held = stick_slip_friction(fp, H, v, A, b, DT)
    assert held[0]
    assert v[0] + DT * (H[0] - f[0]) / m == pytest.approx(0.0, abs=1e-15)


def test_stiction_holds_the_platform_below_the_breakaway_force(hydraulic):
    """The platform at rest under leg forces off its static balance by up to 0.8 F_S: with eq. 39's
    stiction it stays put for 0.5 s; without friction (or above F_S) it drifts away."""
    fp = FrictionParams()
    static = dyn.inverse_dynamics(
        dyn.dynamics_model(hydraulic, leg_masses=True), np.zeros(6), np.zeros(6), np.zeros(6)
    )[0]
    offsets = fp.stiction_n * np.array([0.8, -0.6, 0.5, -0.8, 0.3, 0.7])

    def run(scale, friction):
        plant = AnalyticPlant(analytic_model(hydraulic))
        forces = static + scale * offsets
        for _ in range(500):
            if friction:
                A, b = plant.actuator_response()
                f, held = stick_slip_friction(fp, forces, plant.velocities(), A, b, DT)
            else:
                f = None
            plant.step(forces, DT, friction=f)
        return np.abs(plant.pose()).max()

    assert run(1.0, True) < 1e-9
    assert run(1.0, False) > 1e-3
    assert run(2.0, True) > 1e-3  # |P^ext| beyond F_S on some legs: it breaks away


# ----------------------------------------------------------------------------- the loop


def test_feedforward_currents_reproduce_the_trajectory_open_loop(hydraulic):
    """Inverse-dynamics forces → currents → servovalve forces at the plant's velocity, applied to the
    friction-free massless-leg plant, reproduce the trajectory (the plant is open-loop unstable, so 1 s)."""
    motion = _sinusoid_motion(1.0)
    mid = _sinusoid_at(motion.t + DT / 2)  # forces at mid-step for the zero-order hold
    forces = dyn.inverse_dynamics(dyn.dynamics_model(hydraulic), mid.pose, mid.twist, mid.twist_rate)
    valve = ServovalveParams()
    plant = AnalyticPlant(analytic_model(hydraulic, actuator_masses=False), motion.pose[0], motion.twist[0])
    worst = 0.0
    for k in range(len(motion) - 1):
        v = plant.velocities()
        currents = current_for_force(valve, forces[k], v)
        assert np.all(np.abs(currents) < valve.i_max)
        plant.step(piston_force(valve, currents, v), DT)
        worst = max(worst, np.abs(plant.pose() - motion.pose[k + 1]).max())
    assert worst < 2e-5


@pytest.mark.parametrize("kind", ["analytic", "mujoco"])
def test_case_A_closed_loop_error_is_near_zero(hydraulic, kind):
    """Controller model = plant model (massless legs, no friction): e_p and e_v ≈ 0."""
    desired = kin.actuator_motion(hydraulic, _sinusoid_motion(1.5 if kind == "mujoco" else 3.0))
    plant = (
        AnalyticPlant(analytic_model(hydraulic, actuator_masses=False))
        if kind == "analytic"
        else MujocoPlant(mujoco_model(hydraulic, actuator_masses=False))
    )
    run = simulate(mbc.controller_model(hydraulic), plant, desired)
    assert run.e_p_mm < 0.02 and run.e_v_mm_s < 0.1
    # the valves delivered what the controller asked for (no saturation, same velocity)
    np.testing.assert_allclose(run.hydraulic_force, run.commanded_force, rtol=1e-9, atol=1e-6)
    assert run.saturated_fraction == 0.0 and run.limit_violations == 0
    assert run.fk_iterations.max() <= 3  # warm-started forward kinematics


def test_both_plants_agree_through_stick_slip(hydraulic):
    """Friction in the plant, none in the controller (case D of paper 002): the stick-slip resolution
    runs on each plant's own response map; the two independent plants give the same errors."""
    desired = kin.actuator_motion(hydraulic, _sinusoid_motion(1.5))
    fp = FrictionParams()
    runs = []
    for plant in (AnalyticPlant(analytic_model(hydraulic)), MujocoPlant(mujoco_model(hydraulic))):
        runs.append(simulate(mbc.controller_model(hydraulic), plant, desired, plant_friction=fp))
    a, m = runs
    assert a.held.mean() > 0.02  # actuators really stuck at the reversals
    assert m.e_p_mm == pytest.approx(a.e_p_mm, rel=1e-4)
    assert m.e_v_mm_s == pytest.approx(a.e_v_mm_s, rel=1e-4)
    # friction compensation in the controller removes most of that error
    comp = simulate(
        mbc.controller_model(hydraulic, friction=fp),
        AnalyticPlant(analytic_model(hydraulic)),
        desired,
        plant_friction=fp,
    )
    assert comp.e_v_mm_s < 0.3 * a.e_v_mm_s and comp.e_p_mm < 0.3 * a.e_p_mm


def test_mean_error_is_eq54():
    """e = a sin(2π t) on one actuator over whole periods: √(1/τ ∫ e² dt) = a/√2; two actuators add."""
    t = np.arange(2000) * 1e-3
    e = np.zeros((2000, 6))
    e[:, 2] = 0.003 * np.sin(2 * np.pi * t)
    assert mean_error(e) == pytest.approx(0.003 / np.sqrt(2), rel=1e-12)
    e[:, 4] = 0.004 * np.cos(2 * np.pi * t)
    assert mean_error(e) == pytest.approx(0.005 / np.sqrt(2), rel=1e-12)


def test_desired_trajectory_must_be_uniform(hydraulic):
    t = np.array([0.0, 1e-3, 3e-3])
    L = np.tile(hydraulic.neutral_lengths, (3, 1))
    bad = kin.ActuatorMotion(t, L, np.zeros((3, 6)), np.zeros((3, 6)))
    with pytest.raises(DataError, match="uniformly"):
        simulate(mbc.controller_model(hydraulic), AnalyticPlant(analytic_model(hydraulic)), bad)


# ----------------------------------------------------------------------------- the compiled loop


def _both_engines(rig, desired, controller, plant_model, **kwargs):
    return [
        simulate(controller, AnalyticPlant(plant_model), desired, engine=engine, **kwargs)
        for engine in ("python", "compiled")
    ]


def _assert_same_run(reference, compiled):
    for name in ("lengths", "velocities", "poses", "friction", "hydraulic_force", "commanded_force"):
        np.testing.assert_allclose(getattr(compiled, name), getattr(reference, name), rtol=0, atol=1e-9, err_msg=name)
    np.testing.assert_allclose(compiled.currents, reference.currents, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(compiled.held, reference.held)
    np.testing.assert_array_equal(compiled.fk_iterations, reference.fk_iterations)


def test_compiled_loop_follows_the_python_loop_through_stick_slip(hydraulic):
    """Case D (plant friction, none in the controller): every tick's stick-slip resolution, valve and
    RK4 step in the compiled kernel give the reference loop's trajectory to 1e-9 m."""
    desired = kin.actuator_motion(hydraulic, _sinusoid_motion(1.5))
    fp = FrictionParams()
    reference, compiled = _both_engines(
        hydraulic, desired, mbc.controller_model(hydraulic), analytic_model(hydraulic), plant_friction=fp
    )
    assert reference.held.mean() > 0.02  # the stick branch really ran
    _assert_same_run(reference, compiled)


def test_compiled_loop_follows_the_python_loop_with_noise_and_a_different_valve(hydraulic):
    """Corrected controller, plant with its own valve and a payload, noisy length sensor."""
    from motionbase.body import cylinder_payload
    from motionbase.platform.rig import with_payload

    desired = kin.actuator_motion(hydraulic, _sinusoid_motion(1.0))
    fp = FrictionParams()
    valve = ServovalveParams(k1=ServovalveParams().k1 * 0.95)
    noise = 1e-5 * np.random.default_rng(3).standard_normal((desired.t.shape[0], 6))
    controller = mbc.controller_model(hydraulic, friction=fp, mass_correction=True)
    plant_model = analytic_model(with_payload(hydraulic, cylinder_payload(40.0)))
    reference, compiled = _both_engines(
        hydraulic, desired, controller, plant_model, plant_friction=fp, servovalve=valve, length_noise=noise
    )
    _assert_same_run(reference, compiled)
    quiet = simulate(controller, AnalyticPlant(plant_model), desired, plant_friction=fp, servovalve=valve)
    assert not np.array_equal(quiet.currents, compiled.currents)  # the noise reached the controller


def test_compiled_loop_reports_progress_and_leaves_the_plant_at_the_end(hydraulic):
    desired = kin.actuator_motion(hydraulic, _sinusoid_motion(0.5))
    plant = AnalyticPlant(analytic_model(hydraulic))
    seen = []
    run = simulate(mbc.controller_model(hydraulic), plant, desired, progress=seen.append, engine="compiled")
    assert seen[-1] == 1.0 and len(seen) >= 50 and seen == sorted(seen)
    assert plant.time == pytest.approx(0.5)
    np.testing.assert_allclose(plant.pose(), run.poses[-1], atol=2e-3)  # one period on from the last logged pose


def test_engine_choice_is_checked(hydraulic):
    desired = kin.actuator_motion(hydraulic, _sinusoid_motion(0.01))
    controller = mbc.controller_model(hydraulic)
    with pytest.raises(ConfigError, match="engine: must be one of"):
        simulate(controller, AnalyticPlant(analytic_model(hydraulic)), desired, engine="fortran")
    with pytest.raises(ConfigError, match="engine: the compiled loop needs the analytic plant"):
        simulate(controller, MujocoPlant(mujoco_model(hydraulic)), desired, engine="compiled")
    with pytest.raises(DataError, match="length_noise"):
        simulate(controller, AnalyticPlant(analytic_model(hydraulic)), desired, length_noise=np.zeros((3, 6)))


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_a_controller_failure_is_the_same_error_in_both_engines(hydraulic, engine):
    """Lengths no platform can have (a leg far past its stroke) stop forward kinematics: both engines say so."""
    desired = kin.actuator_motion(hydraulic, _sinusoid_motion(0.05))
    noise = np.zeros((desired.t.shape[0], 6))
    noise[20:, 0] = 5.0  # a 5 m error on leg 1's sensor from tick 20
    with pytest.raises(MotionbaseError, match="t = 0.0200 s"):
        simulate(
            mbc.controller_model(hydraulic),
            AnalyticPlant(analytic_model(hydraulic)),
            desired,
            length_noise=noise,
            engine=engine,
        )


def test_the_warm_start_moves_the_last_pose_along_the_measured_twist(hydraulic):
    """q + Δt [v; E⁻¹ω] is O(Δt²) from the next pose of a smooth motion, so one Newton step is enough."""
    from motionbase.hydraulic.closed_loop import warm_start_kernel

    motion = _sinusoid_motion(0.2)
    k = 100
    guess = motion.pose[k].copy()
    twist = np.concatenate([motion.velocity[k], motion.angular_velocity[k]])
    warm_start_kernel(0, guess, twist, DT, np.empty((4, 3, 3)))
    moved_on = np.abs(guess - motion.pose[k + 1]).max()
    assert moved_on < 0.05 * np.abs(motion.pose[k] - motion.pose[k + 1]).max()
    desired = kin.actuator_motion(hydraulic, _sinusoid_motion(0.5))
    run = simulate(mbc.controller_model(hydraulic), AnalyticPlant(analytic_model(hydraulic)), desired)
    assert run.fk_iterations[1:].max() == 1
