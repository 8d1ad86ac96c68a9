"""The compiled classical tick: the same result as the unfused chain, tick for tick, whatever the loop does.

The reference is the chain the live loop ran before the fusion, block by block through the public
functions: ``algorithm.step`` → ``kinematics.actuator_lengths`` → ``safety.step``, with the washout
reset on a non-finite pose as the loop does it.
"""

import math
import tracemalloc

import numpy as np
import pytest

from motionbase.cueing import algorithm, optimal
from motionbase.cueing import washout as w
from motionbase.errors import ConfigError, DataError
from motionbase.live import safety as sf
from motionbase.live.classical_tick import CUEING_RESET, MAX_CATCH_UP, ClassicalTick, washout_periods
from motionbase.motion import STANDARD_GRAVITY as G
from motionbase.motion import VehicleMotion
from motionbase.platform import kinematics
from motionbase.vehicle import load_vehicle_motion

ATOL = 1e-12
REST = np.array([0.0, 0.0, -G, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def paper():
    return w.load_washout("paper-000")


@pytest.fixture(scope="module")
def safety_model(electric):
    return sf.SafetyModel.from_rig(electric)


@pytest.fixture(scope="module")
def takeoff():
    m = load_vehicle_motion("jsbsim:b737-takeoff")
    return np.concatenate([m.specific_force, m.angular_velocity], axis=1)


def synthetic(n, dt, seed=3):
    """Manoeuvring-like multi-sine input with noise, [f, ω] per row."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    f = np.stack([1.5 * np.sin(0.3 * t) + 0.5 * np.sin(2.1 * t), np.sin(0.45 * t + 1), -G + 0.8 * np.sin(0.7 * t)], 1)
    om = np.stack([0.1 * np.sin(0.5 * t), 0.05 * np.sin(0.8 * t + 2), 0.04 * np.sin(0.2 * t)], 1)
    return np.concatenate([f + 0.05 * rng.normal(size=(n, 3)), om], axis=1)


def scenario(n, dt, seed):
    """Per tick: real elapsed h and the loop's flags, with every event a live run meets.

    Soft start, telemetry lost (the rest input, as the loop feeds it), a pause, a park request and its
    release, an e-stop and its reset; h jitters by 20 % with missed ticks (2, 3, 7 periods), a stall
    longer than the safety stage's max_dt, and a NaN, a zero and a negative h.
    """
    rng = np.random.default_rng(seed)
    h = dt * np.clip(1.0 + 0.2 * rng.normal(size=n), 0.3, 1.7)
    late = rng.random(n) < 0.03
    h[late] = dt * rng.choice([2.0, 3.0, 7.0], size=int(late.sum()))
    h[[n // 7, n // 5, n // 3, n // 2]] = [math.nan, 0.0, -dt, 0.2]
    k = np.arange(n) / n
    ok = ~((k > 0.20) & (k < 0.30))
    paused = (k > 0.40) & (k < 0.45)
    park = (k > 0.55) & (k < 0.62)
    estop = (k > 0.75) & (k < 0.78)
    reset = (k > 0.82) & (k < 0.83)
    return h, ok, paused, park, estop, reset


def unfused(rig, model, smodel, dt, catch_up, inputs, h, ok, paused, park, estop, reset):
    """The chain block by block: (safe, commanded, pose, mode, flags) per tick."""
    ws = algorithm.initial_state(model, dt)
    ss = sf.initial_state(smodel)
    out = []
    for k, v in enumerate(inputs):
        wdt = washout_periods(h[k], dt, catch_up) * dt
        ws, platform = algorithm.step(model, ws, v, wdt)
        resets = 0
        if not np.all(np.isfinite(platform.pose)):
            ws, resets = algorithm.initial_state(model, dt), CUEING_RESET
        cmd = kinematics.actuator_lengths(rig, platform.pose)[0]
        ss, safe, status = sf.step(
            smodel, ss, cmd, h[k], bool(ok[k]), bool(paused[k]), bool(park[k]), bool(estop[k]), bool(reset[k])
        )
        out.append((safe, cmd, platform.pose, status.mode, status.flags | resets))
    return out


def fused(tick, inputs, h, ok, paused, park, estop, reset):
    out = []
    for k, v in enumerate(inputs):
        safe, mode, flags = tick.step(
            np.ascontiguousarray(v), h[k], bool(ok[k]), bool(paused[k]), bool(park[k]), bool(estop[k]), bool(reset[k])
        )
        out.append((safe.copy(), tick.commanded.copy(), tick.pose.copy(), mode, flags))
    return out


def assert_same(a, b):
    assert len(a) == len(b)
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        for name, i in (("safe", 0), ("commanded", 1), ("pose", 2)):
            np.testing.assert_allclose(x[i], y[i], rtol=0, atol=ATOL, err_msg=f"{name} at tick {k}")
        assert (x[3], x[4]) == (y[3], y[4]), f"mode, flags at tick {k}"


# ----------------------------------------------------------------------------- fused = unfused


@pytest.mark.parametrize("catch_up", [1, 4])
def test_fused_equals_unfused_over_a_jsbsim_takeoff(electric, paper, safety_model, takeoff, catch_up):
    dt = 0.01  # the flight's own sample interval: one telemetry sample per tick
    events = scenario(takeoff.shape[0], dt, seed=1)
    inputs = np.where(events[1][:, None], takeoff, REST)  # telemetry lost: the loop feeds the rest input
    ref = unfused(electric, paper, safety_model, dt, catch_up, inputs, *events)
    tick = ClassicalTick(electric, paper, safety_model, dt, catch_up=catch_up)
    tick.warm_up()
    got = fused(tick, inputs, *events)
    assert_same(got, ref)
    modes = {r[3] for r in ref}
    assert modes == set(range(7)), "the scenario visits every safety mode"  # parked … estop
    assert any(r[4] & sf.TELEMETRY_LOST for r in ref) and any(r[4] & sf.BAD_DT for r in ref)
    lengths = np.array([r[0] for r in got])
    assert np.all(lengths >= safety_model.lower) and np.all(lengths <= safety_model.upper)


def test_fused_equals_unfused_on_a_synthetic_flight_with_hostile_input(electric, paper, safety_model):
    """NaN, Inf and huge inputs: the washout is reset in the kernel exactly where the loop resets it."""
    dt = 0.002
    inputs = synthetic(6000, dt)
    inputs[1000, 0] = math.nan
    inputs[2500, 4] = math.inf
    inputs[4000, :3] = 1e9
    events = scenario(inputs.shape[0], dt, seed=2)
    inputs = np.where(events[1][:, None], inputs, REST)
    ref = unfused(electric, paper, safety_model, dt, 4, inputs, *events)
    tick = ClassicalTick(electric, paper, safety_model, dt)
    got = fused(tick, inputs, *events)
    assert_same(got, ref)
    resets = [k for k, r in enumerate(got) if r[4] & CUEING_RESET]
    assert resets[:2] == [1000, 2500] and tick.cueing_resets == len(resets)
    assert all(got[k][4] & sf.NONFINITE_INPUT for k in resets)


def test_constant_period_equals_the_offline_batch_run(electric, paper, safety_model, takeoff):
    """At h = dt the fused tick's poses are the offline washout's, and its lengths the offline IK's."""
    dt = 0.01
    motion = load_vehicle_motion("jsbsim:b737-takeoff")
    offline = w.run(paper, motion)
    tick = ClassicalTick(electric, paper, safety_model, dt)
    poses, commanded = np.empty_like(offline.pose), np.empty_like(offline.pose)
    for k, v in enumerate(takeoff):
        tick.step(np.ascontiguousarray(v), dt)
        poses[k], commanded[k] = tick.pose, tick.commanded
    np.testing.assert_array_equal(poses, offline.pose)
    np.testing.assert_allclose(commanded, kinematics.actuator_lengths(electric, offline.pose), rtol=0, atol=ATOL)


def test_offline_batch_run_equals_its_streaming_step(paper, takeoff):
    motion = load_vehicle_motion("jsbsim:b737-takeoff")
    batch = w.run(paper, motion)
    state = w.initial_state(paper, 0.01)
    for k, v in enumerate(takeoff):
        state, sample = w.step(paper, state, v, 0.01)
        for name in ("pose", "velocity", "angular_velocity", "acceleration", "angular_acceleration"):
            np.testing.assert_array_equal(getattr(sample, name), getattr(batch, name)[k], err_msg=f"{name} at {k}")


def test_missed_ticks_advance_the_washout_by_the_time_that_passed(electric, paper, safety_model):
    """Every tick two periods late: the cue is the offline run sampled at 2 dt (catch-up), not a slowed one."""
    dt = 0.005
    inputs = synthetic(800, 2 * dt)
    t = np.arange(inputs.shape[0]) * 2 * dt
    offline = w.run(paper, VehicleMotion(t, inputs[:, :3], inputs[:, 3:], np.zeros((t.size, 3)), np.zeros((t.size, 3))))
    tick = ClassicalTick(electric, paper, safety_model, dt)
    slow = ClassicalTick(electric, paper, safety_model, dt, catch_up=1)
    for k, v in enumerate(inputs):
        tick.step(np.ascontiguousarray(v), 2 * dt)
        slow.step(np.ascontiguousarray(v), 2 * dt)
        np.testing.assert_array_equal(tick.pose, offline.pose[k])
        assert tick.washout_dt == 2 * dt and slow.washout_dt == dt
    assert np.abs(slow.pose - tick.pose).max() > 1e-3  # without catch-up the cue runs at half speed


def test_washout_periods_rule():
    dt = 0.001
    assert [washout_periods(h, dt, 4) for h in (0.0005, 0.00149, 0.0015, 0.0029, 0.0034, 0.0036, 1e9)] == [
        1,
        1,
        2,
        3,
        3,
        4,
        4,
    ]
    assert [washout_periods(h, dt, 4) for h in (0.0, -1.0, math.nan, math.inf)] == [1, 1, 1, 1]
    assert washout_periods(0.0031, dt, 1) == 1


# ----------------------------------------------------------------------------- state


def test_reset_cueing_restores_the_initial_washout_state_only(electric, paper, safety_model):
    dt = 0.002
    tick = ClassicalTick(electric, paper, safety_model, dt)
    for v in synthetic(3000, dt):
        tick.step(v, dt)
    assert np.abs(tick.washout_state.x).max() > 1e-3
    safety_before = tick.safety_state
    tick.reset_cueing()
    initial = w.initial_state(paper, dt)
    for got, want in zip(tick.washout_state, initial, strict=True):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(tick.safety_state, safety_before)
    # and it continues as a fresh unfused chain from there
    ws = w.initial_state(paper, dt)
    ss = tick.safety_state
    for v in synthetic(50, dt, seed=9):
        ws, platform = w.step(paper, ws, v, dt)
        ss, safe, status = sf.step(safety_model, ss, kinematics.actuator_lengths(electric, platform.pose)[0], dt)
        got, mode, flags = tick.step(v, dt)
        np.testing.assert_allclose(got, safe, rtol=0, atol=ATOL)
        assert (mode, flags) == (status.mode, status.flags)


def test_warm_up_changes_nothing_and_ticks_allocate_nothing(electric, paper, safety_model):
    tick = ClassicalTick(electric, paper, safety_model, 0.001)
    before = (tick.safety_state, tick.washout_state, tick.pose.copy())
    tick.warm_up()
    np.testing.assert_array_equal(tick.safety_state, before[0])
    np.testing.assert_array_equal(tick.washout_state.x, before[1].x)
    np.testing.assert_array_equal(tick.pose, before[2])
    v = REST.copy()
    safe, *_ = tick.step(v, 0.001)
    tracemalloc.start()
    try:
        start, _ = tracemalloc.get_traced_memory()
        for _ in range(5000):
            again, *_ = tick.step(v, 0.001)
        now, _ = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert again is safe  # the same preallocated view, every tick
    assert now - start < 1024


def test_rejects_what_it_cannot_run(electric, paper, safety_model):
    with pytest.raises(ConfigError, match="^washout_model: "):
        ClassicalTick(electric, optimal.load_optimal("lq-hexapod"), safety_model, 0.002)
    with pytest.raises(ConfigError, match="^dt: "):
        ClassicalTick(electric, paper, safety_model, 0.0)
    for bad in (0, MAX_CATCH_UP + 1, 2.0, True):
        with pytest.raises(ConfigError, match="^catch_up: "):
            ClassicalTick(electric, paper, safety_model, 0.002, catch_up=bad)
    three = sf.SafetyModel(lower=[0.0] * 3, upper=[1.0] * 3, neutral=[0.5] * 3, max_velocity=1.0, max_acceleration=5.0)
    with pytest.raises(ConfigError, match="^safety_model: "):
        ClassicalTick(electric, paper, three, 0.002)
    tick = ClassicalTick(electric, paper, safety_model, 0.002)
    with pytest.raises(DataError, match="^vehicle_input: "):
        tick.step(np.zeros(3), 0.002)
