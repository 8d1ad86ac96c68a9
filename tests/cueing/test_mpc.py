"""Model-predictive cueing (motionbase.cueing.mpc): physics, limits, streaming, failure, loading."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from motionbase.cueing import mpc, mpc_qp, perception
from motionbase.cueing.washout import simulator_cue
from motionbase.errors import ConfigError
from motionbase.motion import STANDARD_GRAVITY, PlatformMotion, VehicleMotion
from motionbase.platform.kinematics import actuator_motion
from motionbase.platform.workspace import check_limits
from motionbase.vehicle.reference_point import at_reference_point

# Each test solves hundreds of QPs: `pytest -m 'not slow'` skips them.
pytestmark = pytest.mark.slow

DT = 0.01


def _motion(t: np.ndarray, f: np.ndarray, w: np.ndarray) -> VehicleMotion:
    still = np.zeros((t.size, 3))
    return VehicleMotion(t, f, w, still, still)


def _rest(t: np.ndarray, g: float = STANDARD_GRAVITY) -> np.ndarray:
    return np.tile([0.0, 0.0, -g], (t.size, 1))


@pytest.fixture(scope="module")
def model() -> mpc.MPCCueing:
    return mpc.load_mpc("electric-6dof")


def _limits_ok(rig, platform: PlatformMotion) -> list:
    act = actuator_motion(rig, platform)
    return check_limits(rig, act.lengths, act.velocities, act.accelerations, platform.t)


def _unlimited_rig(tmp_path: Path) -> Path:
    """electric-6dof with limits no motion of the test reaches (stroke, velocity, acceleration)."""
    text = (resources.files("motionbase.presets") / "rigs" / "electric-6dof.toml").read_text(encoding="utf-8")
    data = tomllib.loads(text)
    lines = []
    for line in text.splitlines():
        key = line.split("=")[0].strip()
        limits = {"min_length": 0.01, "max_length": 100.0, "max_velocity": 1e3, "max_acceleration": 1e4}
        lines.append(f"{key} = {limits[key]}" if key in limits else line)
    assert data["actuators"]["max_length"] == 1.933  # the preset this edits
    path = tmp_path / "unlimited.toml"
    path.write_text("\n".join(lines).replace('name = "electric-6dof"', 'name = "unlimited"'), encoding="utf-8")
    return path


def test_with_unlimited_workspace_and_no_gravity_the_cue_is_reproduced(model: mpc.MPCCueing, tmp_path: Path) -> None:
    """Nothing to trade off: the pilot's cue at the head equals the aircraft's, raw and perceived.

    Washout weights zero, a tiny control weight, the QP every sample.  Checked through the pipeline's
    own cue at the pilot's head (``simulator_cue`` + ``at_reference_point``: the full nonlinear
    kinematics, lever arm included) and through the vestibular model of ``perception`` (an
    independent realisation of the organs).  What remains (≈ 1–2 %): the controller's organ models
    drop the lags faster than half its update rate (the 16 ms otolith, 5 ms canal), and the rate
    ramps within a sample while the recorded rate is a sample.
    """
    free = replace(
        model,
        rig=str(_unlimited_rig(tmp_path)),
        gravity=0.0,
        weights=mpc.MPCWeights(position=(0.0,) * 6, velocity=(0.0,) * 6, acceleration=(1e-6,) * 6),
        length_margin=0.0,
        velocity_margin=0.0,
        acceleration_margin=0.0,
        tilt_rate_limit=10.0,
        update_rate=1.0 / DT,
        horizon=3.0,  # the issue's floor; finer blocks than the presets' 6 s
    )
    t = np.arange(0.0, 6.0, DT)

    def wave(amplitude: float, w: float) -> np.ndarray:  # starts at 0, zero-mean velocity: bounded motion
        return amplitude * (np.cos(w * t) - np.cos(2.0 * w * t))

    def rate(amplitude: float, w: float) -> np.ndarray:
        return amplitude * (np.sin(w * t) - 0.5 * np.sin(2.0 * w * t))

    f = np.column_stack([wave(1.0, 1.3), wave(0.7, 0.9), wave(0.8, 2.1)])
    w = np.column_stack([rate(0.2, 1.1), rate(0.15, 0.7), rate(0.1, 1.7)])
    platform, state = mpc.run(free, _motion(t, f, w), return_state=True)
    assert state.failures == 0
    want = mpc._cue(free, np.hstack([f, w]))  # the aircraft cue the MPC is asked for (input gains applied)
    at_head = at_reference_point(simulator_cue(platform, gravity=0.0), free.stewart_rig.reference_point)
    got = np.hstack([at_head.specific_force, at_head.angular_velocity])
    late = t >= 1.0

    def relative_rms(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.sqrt(np.mean((a[late] - b[late]) ** 2, axis=0) / np.mean(b[late] ** 2, axis=0))

    assert np.all(relative_rms(got, want) < 0.02), relative_rms(got, want)
    vestibular = perception.vestibular_model(free.vestibular)
    still = np.zeros_like(f)

    def sensed(x: np.ndarray) -> np.ndarray:
        p = perception.perceive(
            vestibular,
            VehicleMotion(t, x[:, :3], x[:, 3:], still, still),
            perception.initial_state(vestibular, DT, np.zeros(6)),
        )
        return np.hstack([p.specific_force, p.angular_velocity])

    assert np.all(relative_rms(sensed(got), sensed(want)) < 0.03), relative_rms(sensed(got), sensed(want))
    # The test can fail: the same run with the cost at the block ends only, or with the command in
    # the base frame, misses by 10-60 % on some axis (measured while building the model).


def test_sustained_surge_is_carried_by_tilt_below_the_rate_threshold(model: mpc.MPCCueing) -> None:
    t = np.arange(0.0, 10.0, DT)
    f = _rest(t)
    f[t >= 1.0, 0] = 2.0  # m/s² to carry, times the input gain
    platform, state = mpc.run(model, _motion(t, f, np.zeros((t.size, 3))), return_state=True)
    assert state.failures == 0
    rate = np.abs(platform.angular_velocity[:, 1])
    assert rate.max() <= model.tilt_rate_limit + 1e-4
    target = math.asin(2.0 * model.specific_force_gain[0] / STANDARD_GRAVITY)
    assert platform.pose[-1, 4] == pytest.approx(target, rel=0.1)  # nose-up tilt holds the force
    assert abs(platform.pose[-1, 0]) < 0.05  # the translation washes out


def test_aggressive_inputs_stay_within_the_actuator_limits(model: mpc.MPCCueing) -> None:
    t = np.arange(0.0, 8.0, DT)
    f = _rest(t)
    f[(t >= 0.5) & (t < 4.0), 0] += STANDARD_GRAVITY
    f[(t >= 1.5) & (t < 3.0), 1] -= STANDARD_GRAVITY
    f[(t >= 2.5) & (t < 5.0), 2] -= STANDARD_GRAVITY
    w = np.zeros((t.size, 3))
    w[(t >= 1.0) & (t < 2.0), 0] = math.radians(100.0)
    w[(t >= 3.0) & (t < 4.0), 1] = -math.radians(100.0)
    w[(t >= 5.0) & (t < 6.5), 2] = math.radians(100.0)
    platform = mpc.run(model, _motion(t, f, w))
    assert _limits_ok(model.stewart_rig, platform) == []


@pytest.mark.parametrize("reproducible", [True, False])
def test_streaming_equals_batch_in_causal_mode(model: mpc.MPCCueing, reproducible: bool) -> None:
    causal = replace(model, mode="causal", reproducible=reproducible)
    t = np.arange(0.0, 2.0, DT)
    f = _rest(t)
    f[t >= 0.5, 0] = 3.0
    w = np.zeros((t.size, 3))
    w[(t >= 1.0) & (t < 1.5), 0] = 0.3
    batch, final = mpc.run(causal, _motion(t, f, w), return_state=True)
    state = mpc.initial_state(causal, DT)
    streamed = []
    for k in range(t.size):
        state, out = mpc.step(causal, state, np.concatenate([f[k], w[k]]), DT)
        streamed.append(out)
    fields = ("pose", "velocity", "angular_velocity", "acceleration", "angular_acceleration")
    for name in fields:
        got, want = np.array([getattr(o, name) for o in streamed]), getattr(batch, name)
        if reproducible:
            assert np.array_equal(got, want), name
        else:  # OSQP's in-place update leaves history-dependent round-off (see mpc_qp.MPCProblem.solve)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-7, err_msg=name)
    assert np.array_equal(state.counters, final.counters)


def test_solver_failure_is_counted_and_the_fallback_stays_within_limits(model: mpc.MPCCueing) -> None:
    t = np.arange(0.0, 2.0, DT)
    f = _rest(t)
    f[:, 0] += 4.0
    f[:, 2] -= 3.0
    w = np.tile([0.2, -0.3, 0.4], (t.size, 1))
    first, state = mpc.run(model, _motion(t, f, w), return_state=True)
    assert state.failures == 0
    assert np.abs(first.velocity).max() > 0.05  # the fallback starts from a moving platform
    broken = replace(model, max_iter=1)  # one ADMM iteration never reaches "solved"
    t2 = t[-1] + DT + np.arange(0.0, 6.0, DT)
    second, after = mpc.run(
        broken, _motion(t2, f[:1].repeat(t2.size, 0), w[:1].repeat(t2.size, 0)), state, return_state=True
    )
    assert after.updates - state.updates == math.ceil(t2.size / 2)
    assert after.failures - state.failures == after.updates - state.updates
    both = PlatformMotion(
        t=np.concatenate([t, t2]),
        pose=np.concatenate([first.pose, second.pose]),
        velocity=np.concatenate([first.velocity, second.velocity]),
        angular_velocity=np.concatenate([first.angular_velocity, second.angular_velocity]),
        acceleration=np.concatenate([first.acceleration, second.acceleration]),
        angular_acceleration=np.concatenate([first.angular_acceleration, second.angular_acceleration]),
    )
    assert _limits_ok(model.stewart_rig, both) == []
    assert np.abs(second.velocity[-1]).max() < 0.5 * np.abs(second.velocity[0]).max()  # decelerating home
    assert np.abs(second.pose[-1]).max() < np.abs(second.pose[0]).max()


def test_preset_loads_and_a_bad_field_is_one_line(tmp_path: Path) -> None:
    assert "electric-6dof" in mpc.preset_names()
    model = mpc.load_mpc("electric-6dof")
    assert (model.rig, model.mode, model.horizon, model.blocks) == ("electric-6dof", "preview", 6.0, 25)
    assert model.tilt_rate_limit == pytest.approx(math.radians(3.0))
    assert mpc.parameters(model)["weights"]["force_error"] == [1.0, 1.0, 0.369]
    data = tomllib.loads((resources.files("motionbase.presets") / "mpc" / "electric-6dof.toml").read_text())
    bad = {**data, "constraints": {**data["constraints"], "tilt_rate_limit_deg_s": "3"}}
    with pytest.raises(ConfigError) as err:
        mpc.mpc_from_dict(bad, "here")
    assert str(err.value) == "here: constraints.tilt_rate_limit_deg_s: must be a number"
    with pytest.raises(ConfigError, match=r"^here: horizn: unknown field \(did you mean 'horizon'\?\)$"):
        mpc.mpc_from_dict({**data, "horizn": 3.0}, "here")
    with pytest.raises(ConfigError, match=r"^here: rig: "):
        mpc.mpc_from_dict({**data, "rig": "no-such-rig"}, "here")
    path = tmp_path / "m.toml"
    path.write_text('name = "x"\n[weights]\nforce_error = [1, 1]\n', encoding="utf-8")
    with pytest.raises(ConfigError) as err:
        mpc.load_mpc(path)
    assert "weights.force_error" in str(err.value) and "\n" not in str(err.value)


def test_integrated_cost_equals_quadrature(model: mpc.MPCCueing) -> None:
    """Van Loan's block integral, halved and doubled, against a fine trapezoidal quadrature of e^{Āᵀt} Q e^{Āt}."""
    from scipy.linalg import expm

    A, B, E, H, G, F = mpc_qp.prediction_model(model)
    HGF = np.hstack([H, G, F])
    Qc = HGF.T @ np.diag(model.weights.force_error + model.weights.rate_error) @ HGF
    Bu = np.hstack([B, E])
    n, m = A.shape[0], Bu.shape[1]
    for h in (0.02, 0.3):  # 0.3 s: e^{200 h} = 1e26 without the halving
        W = mpc_qp.integrated_cost(A, Bu, Qc, h)
        Abar = np.zeros((n + m, n + m))
        Abar[:n, :n], Abar[:n, n:] = A, Bu
        t = np.linspace(0.0, h, 6001)
        step = expm(Abar * (t[1] - t[0]))
        phi, quad = np.eye(n + m), np.zeros_like(W)
        for k in range(t.size):
            weight = (0.5 if k in (0, t.size - 1) else 1.0) * (t[1] - t[0])
            quad += weight * phi.T @ Qc @ phi
            phi = step @ phi
        assert np.abs(W - quad).max() <= 1e-5 * np.abs(quad).max(), h
        assert np.linalg.eigvalsh(W).min() >= -1e-9 * np.abs(W).max()  # a cost: positive semidefinite


def test_terminal_cost_is_the_bellman_fixed_point(model: mpc.MPCCueing) -> None:
    """V(z) = zᵀPz + 2zᵀΠr solves V(z) + c = min_a [stage(z, a, r) + V(Az + Ba + Er)] for every z (c constant).

    The minimum over ``a`` is taken here by solving its normal equations directly, not with the module's gain.
    """
    pr = model.problem(DT)
    assert pr.terminal is not None
    P, Pi = pr.terminal
    A, B, E, H, G, F = mpc_qp.prediction_model(model, fastest=0.5 / (pr.every * DT))
    w = model.weights
    HGF = np.hstack([H, G, F])
    Qc = HGF.T @ np.diag(w.force_error + w.rate_error) @ HGF
    nz = A.shape[0]
    Qc[pr.ip : pr.ip + 6, pr.ip : pr.ip + 6] += np.diag(w.position)
    Qc[pr.iv : pr.iv + 6, pr.iv : pr.iv + 6] += np.diag(w.velocity)
    Qc[nz : nz + 6, nz : nz + 6] += np.diag(w.acceleration)
    W = mpc_qp.integrated_cost(A, np.hstack([B, E]), Qc, float(pr.h[-1]))
    Ad, Bd, Ed = mpc_qp.discretise(A, B, E, float(pr.h[-1]))
    rng = np.random.default_rng(3)
    r = rng.normal(size=6) * [1.0, 1.0, 1.0, 0.1, 0.1, 0.1]

    def V(z: np.ndarray) -> float:
        return float(z @ P @ z + 2.0 * z @ Pi @ r)

    def bellman(z: np.ndarray) -> float:
        # stage + V(next) = aᵀ M a + 2 aᵀ b + const(z): minimise by M a = −b.
        Waa, Wza, War = W[nz : nz + 6, nz : nz + 6], W[:nz, nz : nz + 6], W[nz : nz + 6, nz + 6 :]
        M = Waa + Bd.T @ P @ Bd
        b = Wza.T @ z + War @ r + Bd.T @ P @ (Ad @ z + Ed @ r) + Bd.T @ Pi @ r
        a = np.linalg.solve(M, -b)
        x = np.concatenate([z, a, r])
        return float(x @ W @ x) + V(Ad @ z + Bd @ a + Ed @ r) - V(z)

    values = [bellman(rng.normal(size=nz)) for _ in range(4)]
    scale = max(abs(V(rng.normal(size=nz))) for _ in range(4))
    assert np.ptp(values) <= 1e-8 * scale, values
