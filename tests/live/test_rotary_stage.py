"""The rotary rig's live stage: the attitude mapping, the safety stage on angles, the paper's PID at its sample time."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest

from motionbase.errors import ConfigError, DataError
from motionbase.live import safety as sf
from motionbase.live.rotary_stage import (
    AttitudeMapping,
    RotaryStage,
    initial_mapping_state,
    map_attitude,
    mapping_step,
    rotary_stage,
    soft_limit,
)
from motionbase.live.telemetry.sample import TelemetrySample
from motionbase.rotary import analysis as ra
from motionbase.rotary import manoeuvres as mv
from motionbase.rotary import plant as rp
from motionbase.rotary.rig import load_rotary_rig
from motionbase.rotations import angular_velocity_matrix

RIG = load_rotary_rig("rotary-3dof")
DEG = math.pi / 180.0
G = np.array([0.0, 0.0, -9.80665])


def _sample(t: float, attitude, rates=(0.0, 0.0, 0.0), k: int = 0) -> TelemetrySample:
    return TelemetrySample(
        t=float(t),
        received_at=float(t),
        sequence=k,
        specific_force=G,
        angular_velocity=np.asarray(rates, float),
        attitude=np.asarray(attitude, float),
    )


def _samples_from_angles(t: np.ndarray, angles: np.ndarray) -> list[TelemetrySample]:
    """Telemetry of a flight with these Euler angles: body rates from the angles' rates."""
    rates = np.gradient(angles, t, axis=0)
    w = np.einsum("nij,nj->ni", angular_velocity_matrix(angles, frame="body"), rates)
    return [_sample(t[k], angles[k], w[k], k) for k in range(len(t))]


def _drive(stage: RotaryStage, samples, h: float, duration: float, *, stop_at: float | None = None, timeout=0.5):
    """Tick the stage like the loop: the newest due sample each tick, telemetry ok while fresh."""
    rows, k, last_rx = [], 0, -math.inf
    for i in range(int(round(duration / h))):
        now = i * h
        s = None
        while k < len(samples) and samples[k].t <= now + 1e-12 and (stop_at is None or samples[k].t < stop_at):
            s, k = samples[k], k + 1
        if s is not None:
            last_rx = now
        ok = now - last_rx <= timeout
        safe, status = stage.tick(now, h, s, ok, False, False, False, False)
        out = stage.output(now, safe, h, None)
        rows.append((now, safe, out, stage.measured_angles, status.mode))
    t = np.array([r[0] for r in rows])
    return (
        t,
        np.array([r[1] for r in rows]),
        np.array([r[2] for r in rows]),
        np.array([r[3] for r in rows]),
        np.array([r[4] for r in rows]),
    )


# ----------------------------------------------------------------------------- mapping


def test_roll_right_rolls_the_rig_right_and_nose_up_pitches_it_up():
    m = AttitudeMapping.from_rig(RIG)
    s, cmd = mapping_step(m, initial_mapping_state(), 0.0, [10 * DEG, 5 * DEG, 0.3], [0.0, 0.0, 0.0])
    assert cmd[0] == pytest.approx(10 * DEG)  # inside the knee: one to one, as paper 001
    assert cmd[1] == pytest.approx(5 * DEG)
    assert cmd[2] == 0.0  # the heading itself never reaches the rig, only its change
    _, cmd = mapping_step(m, s, 0.02, [-30 * DEG, -30 * DEG, 0.3], [0.0, 0.0, 0.0])
    assert -30 * DEG < cmd[0] < -20 * DEG and -30 * DEG < cmd[1] < -20 * DEG  # compressed beyond the knee


def test_a_steady_turn_returns_the_yaw_to_centre():
    m = AttitudeMapping.from_rig(RIG)  # tau = 4 s
    r, dt = 10 * DEG, 0.02
    t = np.arange(0.0, 60.0, dt)
    cmd = map_attitude(m, t, np.zeros((t.size, 3)), np.tile([0.0, 0.0, r], (t.size, 1)))
    tau = m.yaw_washout_s
    k = int(np.argmax(cmd[:, 2]))
    # r t e^{-t/tau}: the peak r tau / e after tau (14.7 deg at 10 deg/s), inside the knee here.
    assert t[k] == pytest.approx(tau, abs=2 * dt)
    assert cmd[k, 2] == pytest.approx(r * tau / math.e, rel=2e-3)
    assert abs(cmd[-1, 2]) < 0.05 * DEG  # back at centre while the turn goes on
    assert np.all(cmd[:, :2] == 0.0)


def test_the_yaw_follows_the_rates_not_the_heading_so_a_wrap_does_not_jerk_it():
    m = AttitudeMapping.from_rig(RIG)
    s = initial_mapping_state()
    yaws = []
    for k in range(50):  # heading crosses 180 deg: +179, then -179 as a simulator sends it
        heading = math.radians(179.0 + 0.1 * k)
        heading = math.atan2(math.sin(heading), math.cos(heading))
        s, cmd = mapping_step(m, s, 0.02 * k, [0.0, 0.0, heading], [0.0, 0.0, 0.1 * DEG / 0.02])
        yaws.append(cmd[2])
    assert np.all(np.abs(np.diff(yaws)) < 0.2 * DEG)
    assert 0.0 < yaws[-1] < 5.0 * DEG


def test_soft_limit_stays_inside_travel_less_margin_for_any_input():
    m = AttitudeMapping.from_rig(RIG)
    lim = 40 * DEG  # +-45 deg travel less the 5 deg margin of the preset's [live] table
    assert np.allclose(m.limit_upper, lim) and np.allclose(m.limit_lower, -lim)
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.normal(0, 1, 3000) * 10.0 ** rng.uniform(-3, 300, 3000), [np.inf, -np.inf, 0.0]])
    y = soft_limit(np.tile(x[:, None], (1, 3)), m.limit_lower, m.limit_upper, m.knee_fraction)
    assert np.all(np.abs(y) <= lim)
    inside = np.abs(x) <= 0.5 * lim
    assert np.array_equal(y[inside, 0], x[inside])  # identity inside the knee
    # Monotonic and smooth through the knee: slope 1 on both sides, no curvature jump.
    xs = np.linspace(0.0, 1.5, 150001)
    ys = soft_limit(np.tile(xs[:, None], (1, 3)), m.limit_lower, m.limit_upper, 0.5)[:, 0]
    assert np.all(np.diff(ys) > 0.0)  # strictly (until tanh rounds to 1 in float64, far beyond)
    d1 = np.gradient(ys, xs)
    knee = np.searchsorted(xs, 0.5 * lim)
    assert d1[knee - 5] == pytest.approx(1.0, abs=1e-6) and d1[knee + 5] == pytest.approx(1.0, abs=1e-4)
    # Through the streaming step: huge, infinite and NaN attitudes and rates never leave the limit.
    s, prev = initial_mapping_state(), np.zeros(3)
    for k, (att, w) in enumerate(
        [
            ([1e20, -1e20, 0.0], [0.0, 0.0, 1e20]),
            ([np.nan, 0.0, 0.0], [0.0, 0.0, 0.0]),
            ([np.inf, -np.inf, np.inf], [np.inf, 0.0, -np.inf]),
            ([0.3, 0.2, 0.1], [0.0, np.nan, 0.0]),
            ([1e300, 1e300, 1e300], [1e300, 1e300, -1e300]),
            ([-1e300, -1e300, 0.0], [0.0, 0.0, 1e300]),
        ]
    ):
        s, cmd = mapping_step(m, s, 0.01 * k, att, w)
        assert np.all(np.isfinite(cmd)) and np.all(np.abs(cmd) <= lim), (k, cmd)
        if not (np.all(np.isfinite(att)) and np.all(np.isfinite(w))):
            assert np.array_equal(cmd, prev)  # a bad sample holds the last command
        prev = cmd


def test_streaming_equals_batch_sample_by_sample():
    m = AttitudeMapping.from_rig(RIG, knee_fraction=0.3)
    t = np.arange(3000) / 60.0
    rng = np.random.default_rng(7)
    att = np.column_stack([0.6 * np.sin(0.3 * t), 0.4 * np.sin(0.5 * t + 1.0), np.zeros_like(t)])
    w = np.column_stack(
        [0.3 * np.cos(0.7 * t), 0.2 * np.sin(0.2 * t), 0.4 * np.sin(0.1 * t) + 0.05 * rng.normal(size=t.size)]
    )
    batch = map_attitude(m, t, att, w)
    s = initial_mapping_state()
    stream = np.empty_like(batch)
    for k in range(t.size):
        s, stream[k] = mapping_step(m, s, t[k], att[k], w[k])
    assert np.max(np.abs(stream - batch)) <= 1e-12
    assert np.max(np.abs(batch[:, 2])) > 10 * DEG  # the yaw channel did something


def test_a_gap_restarts_the_yaw_washout_at_centre():
    m = AttitudeMapping.from_rig(RIG)
    s = initial_mapping_state()
    for k in range(100):
        s, cmd = mapping_step(m, s, 0.02 * k, [0.0, 0.0, 0.0], [0.0, 0.0, 0.2])
    assert cmd[2] > 5 * DEG
    s, cmd = mapping_step(m, s, 0.02 * 99 + 2.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.2])
    assert cmd[2] == 0.0
    s2, cmd2 = mapping_step(m, s, 0.02 * 99 + 2.0, [0.5, 0.0, 0.0], [0.0, 0.0, 0.2])  # time did not advance
    assert np.array_equal(cmd2, cmd) and np.array_equal(s2, s)


def test_mapping_and_batch_errors_are_one_line_config_errors():
    with pytest.raises(ConfigError, match="knee_fraction"):
        AttitudeMapping.from_rig(RIG, knee_fraction=1.0)
    with pytest.raises(ConfigError, match="margin"):
        AttitudeMapping.from_rig(RIG, margin=math.radians(46.0))
    with pytest.raises(ConfigError, match="yaw_gain"):
        AttitudeMapping.from_rig(RIG, yaw_gain=0.0)
    with pytest.raises(DataError, match="uniform"):
        map_attitude(AttitudeMapping.from_rig(RIG), [0.0, 0.1, 0.3], np.zeros((3, 3)), np.zeros((3, 3)))


# ----------------------------------------------------------------------------- construction


def test_the_stage_needs_a_measured_angle():
    with pytest.raises(ConfigError, match=r"^plant: .*plant='sim'.*feedback"):
        RotaryStage(RIG)
    with pytest.raises(ConfigError, match="^plant: choose one"):
        RotaryStage(RIG, plant="sim", feedback=True)
    with pytest.raises(ConfigError, match="^plant: must be one of sim"):
        rotary_stage(RIG, plant="hardware")
    with pytest.raises(ConfigError, match="^sample_time_s"):
        rotary_stage(RIG, plant="sim", sample_time_s=0.0)
    with pytest.raises(ConfigError, match="not a rotary rig"):
        from motionbase.rigs import load_rig

        RotaryStage(load_rig("electric-6dof"), plant="sim")


def test_protocol_attributes_and_the_preset_gains():
    st = rotary_stage("rotary-3dof", plant="sim")
    assert st.n == 3 and st.safety_model.n_actuators == 3
    assert st.record_columns == [
        "roll_cmd",
        "pitch_cmd",
        "yaw_cmd",
        "roll",
        "pitch",
        "yaw",
        "pwm_roll",
        "pwm_pitch",
        "pwm_yaw",
    ]
    pwm = np.array([0.0, 128.0, 255.0])
    assert np.array_equal(st.output_range.to_counts(pwm, 8), pwm)  # byte_per_axis(3) sends the PWM bytes
    assert np.array_equal(st.safety_model.park, np.zeros(3))  # a seat rig parks level
    assert st.sample_time_s == rp.PAPER_SAMPLE_TIME_S
    assert [c.kp for c in st.controllers] == [6.0, 7.5, 3.5]
    assert "rotary-rig" in st.summary()["gains_source"]
    st.warm_up()
    safe, status = st.tick(0.0, 0.005, None, False, False, False, False, False)
    out = st.output(0.0, safe, 0.005, None)
    assert st.record(safe, out).shape == (len(st.record_columns),)


# ----------------------------------------------------------------------------- closed loop


#: Tracking-error bound: a loop that lags a ramp of rate v by T errs by v T.  T = t_r / 2.2 (a first-order
#: loop with the tuned steps' longest rise time, pitch's 0.70 s: 0.32 s) + T_s (the ADC read at the end of a
#: sample, the PWM held over it) + T_s (the EMA with alpha = 0.5 lags (1 - alpha)/alpha samples) = 0.46 s,
#: rounded up to 0.5 s.  Plus 2 ADC counts (0.71 deg): the tuning's final-error spec, the platform creeping
#: inside the motor dead-band until the integral catches it; plus, on yaw, half the drive's 2 deg free play.
LAG_S = 0.5
LSB = 90.0 / 255.0 * DEG


def _bound(safe: np.ndarray, h: float) -> np.ndarray:
    rate = np.diff(safe, axis=0) / h
    return LAG_S * np.sqrt(np.mean(rate**2, axis=0)) + 2 * LSB + np.array([0.0, 0.0, 1.0 * DEG])


def _check_limits(stage: RotaryStage, safe: np.ndarray, pwm: np.ndarray, h: float) -> None:
    model = stage.safety_model
    assert np.all(safe >= model.lower) and np.all(safe <= model.upper)
    rate = np.diff(safe, axis=0) / h
    assert np.all(np.abs(rate) <= model.max_velocity * (1 + 1e-9) + 1e-12)
    acc = np.diff(rate, axis=0) / h
    assert np.all(np.abs(acc) <= model.max_acceleration * (1 + 1e-6) + 1e-9)
    assert np.all((pwm >= 0) & (pwm <= 255) & (pwm == np.round(pwm)))


@pytest.mark.parametrize("name", ["hover", "sideways", "turns"])
def test_closed_loop_on_the_simulated_rig_tracks_the_safe_setpoints(name):
    ref = mv.manoeuvre_reference(name, 1 / 60, source="synthetic")
    samples = _samples_from_angles(ref.t, ref.angles)
    stage = rotary_stage(RIG, plant="sim")
    h = 0.005  # a 200 Hz loop; telemetry at 60 Hz
    t, safe, pwm, meas, modes = _drive(stage, samples, h, ref.t[-1])
    _check_limits(stage, safe, pwm, h)
    assert np.all(modes[int(1.0 / h) :] == sf.RUNNING)
    err = meas - safe
    rms = np.sqrt(np.mean(err**2, axis=0))
    bound = _bound(safe, h)
    assert np.all(rms <= bound), (np.degrees(rms), np.degrees(bound))
    moved = np.ptp(safe, axis=0)
    assert np.max(moved) > 3 * DEG  # the manoeuvre moved the rig


def test_a_jsbsim_ah1s_hovering_turn_flies_on_the_simulated_rig():
    pytest.importorskip("jsbsim")
    from motionbase.vehicle.jsbsim_flight import run_scenario

    m = mv.MANOEUVRES["turns"]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "ah1s_turns.xml"
        path.write_text(mv.jsbsim_script(m), encoding="utf-8")
        motion = run_scenario(f"jsbsim:{path}", sample_rate_hz=60.0, duration_s=mv.HOVER_START_S + m.duration_s).motion
    k0 = int(np.searchsorted(motion.t, mv.HOVER_START_S - 2.0))
    samples = [
        _sample(motion.t[k] - motion.t[k0], motion.attitude[k], motion.angular_velocity[k], k)
        for k in range(k0, len(motion.t))
    ]
    stage = rotary_stage(RIG, plant="sim")
    h = 0.005
    t, safe, pwm, meas, _ = _drive(stage, samples, h, samples[-1].t)
    _check_limits(stage, safe, pwm, h)
    rms = np.sqrt(np.mean((meas - safe) ** 2, axis=0))
    assert np.all(rms <= _bound(safe, h)), np.degrees(rms)
    assert np.ptp(safe[:, 2]) > 5 * DEG  # the turns reached the rig's yaw (washed out)
    assert np.all(np.abs(safe[:, 2]) <= 40 * DEG)


def test_the_pid_updates_at_its_sample_time_and_holds_its_bytes_in_between():
    ref = mv.manoeuvre_reference("sideways", 1 / 60, source="synthetic")
    samples = _samples_from_angles(ref.t, ref.angles)
    for h in (0.005, 0.003):
        stage = rotary_stage(RIG, plant="sim")
        ticks, updates_at, pwm_prev = int(round(8.0 / h)), [], None
        k = 0
        for i in range(ticks):
            now = i * h
            s = None
            while k < len(samples) and samples[k].t <= now:
                s, k = samples[k], k + 1
            before = stage.pid_updates
            safe, _ = stage.tick(now, h, s, True, False, False, False, False)
            out = stage.output(now, safe, h, None)
            if stage.pid_updates > before:
                updates_at.append(now)
            elif pwm_prev is not None:
                assert np.array_equal(out, pwm_prev)  # zero-order hold between PID samples
            pwm_prev = out
        ideal = np.arange(len(updates_at)) * stage.sample_time_s
        assert np.all(np.abs(np.array(updates_at) - ideal) <= h / 2 + 1e-9)  # the tick nearest each sample instant
        gaps = np.diff(updates_at)
        assert np.mean(gaps) == pytest.approx(stage.sample_time_s, rel=0.01)
        assert len(updates_at) == pytest.approx(8.0 / stage.sample_time_s, abs=1.5)


def test_lost_telemetry_fades_the_rig_to_neutral():
    stage = rotary_stage(RIG, plant="sim")
    model = stage.safety_model
    t_s = np.arange(0.0, 20.0, 1 / 60)
    samples = [_sample(t, [20 * DEG, -10 * DEG, 0.0], k=k) for k, t in enumerate(t_s)]
    stop = 14.0  # long enough for the ramp into live motion to complete
    duration = stop + model.telemetry_timeout + model.fade_time + model.settle_time + 4.0
    h = 0.005
    t, safe, pwm, meas, modes = _drive(stage, samples, h, duration, stop_at=stop, timeout=model.telemetry_timeout)
    _check_limits(stage, safe, pwm, h)
    before = t < stop
    assert np.abs(meas[before][-1] - [20 * DEG, -10 * DEG, 0.0]).max() <= 2 * LSB
    assert sf.FADING in modes[t > stop + model.telemetry_timeout + h]
    faded = t >= stop + model.telemetry_timeout + model.fade_time + model.settle_time
    assert np.all(np.abs(safe[faded]) <= 1e-9)
    assert np.abs(meas[-1]).max() <= 2 * LSB  # the rig itself followed, to the ADC's resolution


def test_parking_waits_for_the_rig_then_leaves_the_motors_unpowered():
    stage = rotary_stage(RIG, plant="sim")
    h = 0.005
    samples = [_sample(k / 60, [15 * DEG, 8 * DEG, 0.0], k=k) for k in range(int(14 * 60))]
    _drive(stage, samples, h, 14.0)
    assert np.abs(stage.measured_angles - [15 * DEG, 8 * DEG, 0.0]).max() <= 2 * LSB
    now, modes, setpoint_parked_at = 14.0, [], None
    for i in range(int(30.0 / h)):
        now += h
        safe, status = stage.tick(now, h, None, False, False, True, False, False)
        out = stage.output(now, safe, h, None)
        if setpoint_parked_at is None and np.all(safe == 0.0) and status.mode == sf.PARKING:
            setpoint_parked_at = now
        modes.append(status.mode)
        if status.parked:
            break
    assert status.parked, "never reported parked"
    assert now > setpoint_parked_at  # reported parked only after the setpoint was (the rig lags it)
    counts = rp.angles_to_counts(stage.plant, stage.measured_angles)
    assert np.abs(counts - rp.angles_to_counts(stage.plant, np.zeros(3))).max() <= 1.0  # level within a count
    assert np.array_equal(out, [128.0, 128.0, 128.0])  # the last bytes the board will hold: zero volts
    assert stage.summary()["park_settle_timeouts"] == 0


def test_estop_brakes_and_holds_the_setpoint():
    stage = rotary_stage(RIG, plant="sim")
    h, now = 0.005, 0.0
    for i in range(int(3.0 / h)):
        now = i * h
        safe, _ = stage.tick(
            now, h, _sample(now, [10 * DEG * min(1.0, now), 0.0, 0.0], k=i), True, False, False, False, False
        )
        stage.output(now, safe, h, None)
    held = []
    for i in range(int(1.0 / h)):
        now += h
        safe, status = stage.tick(now, h, _sample(now, [30 * DEG, 0.0, 0.0], k=i), True, False, False, True, False)
        stage.output(now, safe, h, None)
        held.append(safe)
    assert status.estopped
    assert np.ptp(np.array(held)[-50:], axis=0).max() == 0.0  # stopped and holding
    assert np.array_equal(stage.pwm, [128.0, 128.0, 128.0])  # the setpoint at rest: motors unpowered (braking)


def test_ticked_at_the_sample_time_the_stage_is_simulate_closed_loop():
    ts = rp.PAPER_SAMPLE_TIME_S
    ref = mv.manoeuvre_reference("sideways", ts, source="synthetic")
    samples = _samples_from_angles(ref.t, ref.angles)
    stage = rotary_stage(RIG, plant="sim")
    safes, outs, meas = [], [], []
    for k, s in enumerate(samples):
        now = k * ts
        safe, _ = stage.tick(now, ts, s, True, False, False, False, False)
        out = stage.output(now, safe, ts, None)
        safes.append(safe)
        outs.append(out)
        meas.append(stage.measured_angles)
    assert stage.pid_updates == len(samples)
    run = ra.simulate_closed_loop(stage.plant, stage.controllers, np.array(safes), ts)
    assert np.max(np.abs(run.pwm - np.array(outs))) <= 1e-12
    # The stage's reading at call k + 1 is the record's measurement of sample k.
    got = rp.angles_to_counts(stage.plant, np.array(meas[1:]))
    assert np.max(np.abs(run.measured[:-1] - got)) <= 1e-12
    assert np.ptp(run.pwm[:, 0]) > 50  # the reference drove the roll motor hard


# ----------------------------------------------------------------------------- feedback


def test_feedback_mode_closes_the_loop_on_the_measured_angles():
    stage = rotary_stage(RIG, feedback=True)
    h = rp.PAPER_SAMPLE_TIME_S
    safe, _ = stage.tick(0.0, h, None, False, False, False, False, False)
    out = stage.output(0.0, safe, h, None)
    assert np.array_equal(out, [128.0, 128.0, 128.0]) and stage.summary()["no_measurement"] == 1
    # A rig on its travel, pushed 10 deg off its level setpoint: the PID pushes back.
    out = stage.output(h, safe, h, np.array([10 * DEG, -10 * DEG, 0.0]))
    assert out[0] < 128.0 and out[1] > 128.0 and out[2] == 128.0
    out = stage.output(2 * h, safe, h, None)  # no new reading: the last one still counts
    assert out[0] < 128.0
    out = stage.output(2 * h + 1.0, safe, h, None)  # stale beyond feedback_timeout_s: zero volts
    assert np.array_equal(out, [128.0, 128.0, 128.0]) and stage.summary()["no_measurement"] == 2
    out = stage.output(3 * h + 1.0, safe, h, np.array([np.nan, 0.0, 0.0]))  # a broken reading is no reading
    assert np.array_equal(out, [128.0, 128.0, 128.0])


# ----------------------------------------------------------------------------- provenance


@pytest.mark.slow
def test_the_preset_gains_are_what_the_rotary_experiment_tunes():
    from motionbase.experiments import rotary_rig as rr

    cfg = rr.RotaryRigConfig()
    plant = rp.plant_from_rig(RIG)
    ident = rr._identify(plant, cfg, cfg.sample_time_s)
    tune = rr._tune(plant, ident, cfg, cfg.sample_time_s)
    stage = rotary_stage(RIG, plant="sim")
    for axis, ctl in zip(rp.AXES, stage.controllers, strict=True):
        tuned = tune[axis]["pid"]
        assert tune[axis]["meets_spec"]
        assert (ctl.kp, ctl.ki, ctl.kd, ctl.tau_f, ctl.ema_alpha) == (
            tuned.kp,
            tuned.ki,
            tuned.kd,
            tuned.tau_f,
            tuned.ema_alpha,
        ), axis
    assert RIG.pid.sample_time_s == cfg.sample_time_s


# ----------------------------------------------------------------------------- end to end


@pytest.mark.slow
def test_drive_flies_a_jsbsim_source_on_the_simulated_rotary_rig(tmp_path):
    """``drive`` with the stage: a JSBSim flight in real time, PWM bytes over UDP, the record in a file."""
    import socket

    from motionbase.live.loop import RigStage, drive
    from motionbase.live.sinks import open_sinks, read_actuator_log
    from motionbase.live.sources import open_source

    # A narrow travel (+-10 deg) so that the soft start and the park take about 2.6 s, not 11 s.
    stage = rotary_stage(RIG, plant="sim", margin=math.radians(35.0), telemetry_timeout=0.3)
    stage.mapping = AttitudeMapping.from_rig(RIG, margin=math.radians(36.0))
    assert isinstance(stage, RigStage)
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    rx.setblocking(False)
    log = tmp_path / "rotary.csv"
    sinks = open_sinks(
        [f"udp://127.0.0.1:{rx.getsockname()[1]}", f"file:{log}"], stage.output_range, stage.record_columns
    )
    source = open_source("jsbsim:b737-turns", sample_rate_hz=60.0)
    try:
        stats = drive(stage, source, sinks, rate_hz=200.0, duration_s=5.0)
        frames = []
        while True:
            try:
                frames.append(rx.recv(64))
            except BlockingIOError:
                break
    finally:
        rx.close()
    assert stats.parked and stats.exit_reason == "duration reached"
    summary = stats.to_dict()["stage"]
    assert summary["plant"] == "sim" and summary["samples"] > 200 and summary["nonfinite_samples"] == 0
    t, rows = read_actuator_log(log)
    # One PID update per sample time of wall-clock time (ticks the loop skipped on a busy machine included).
    assert summary["pid_updates"] == pytest.approx((t[-1] - t[0]) / stage.sample_time_s, abs=2)
    assert rows.shape == (stats.ticks, 9)
    safe, meas, pwm = rows[:, :3], rows[:, 3:6], rows[:, 6:]
    assert np.all(safe >= stage.safety_model.lower) and np.all(safe <= stage.safety_model.upper)
    assert np.all(np.diff(safe, axis=0) / np.diff(t)[:, None] <= stage.safety_model.max_velocity * 1.001 + 1e-9)
    assert np.ptp(safe[:, 0]) > 1 * DEG  # the flight moved the rig
    # Parked: the rig itself level (within a count), then the motors unpowered before the loop stopped.
    counts = rp.angles_to_counts(stage.plant, meas[-1])
    assert np.abs(counts - rp.angles_to_counts(stage.plant, np.zeros(3))).max() <= 1.0
    assert np.array_equal(pwm[-1], [128.0, 128.0, 128.0]) and summary["park_settle_timeouts"] == 0
    # The UDP sink sent exactly the PWM bytes, one byte per axis (paper 001's board).
    assert len(frames) >= 0.95 * stats.ticks and all(len(f) == 3 for f in frames)
    sent = np.array([list(f) for f in frames], dtype=float)
    assert np.array_equal(sent, pwm[-len(sent) :]) or np.array_equal(sent, pwm[: len(sent)])


def test_the_rigs_live_table_sets_the_mapping_and_is_checked_on_load():
    from motionbase import presets
    from motionbase.rotary.rig import rotary_rig_from_dict

    data, _ = presets.load_toml("rigs", "rotary-3dof", "rig")
    data = {**data, "live": {"margin_deg": 10.0, "yaw_washout_s": 2.0}}
    m = AttitudeMapping.from_rig(rotary_rig_from_dict(data))
    assert np.allclose(m.limit_upper, 35 * DEG) and m.yaw_washout_s == 2.0 and m.knee_fraction == 0.5
    with pytest.raises(ConfigError, match=r"live\.yaw_washout_s"):
        rotary_rig_from_dict({**data, "live": {"yaw_washout_s": -1.0}})
    with pytest.raises(ConfigError, match=r"live\.knee"):
        rotary_rig_from_dict({**data, "live": {"knee": 0.5}})
    with pytest.raises(ConfigError, match=r"pid\.roll\.kp"):
        rotary_rig_from_dict({**data, "pid": {**data["pid"], "roll": {"kp": -1.0}}})
    no_pid = rotary_rig_from_dict({k: v for k, v in data.items() if k != "pid"})
    with pytest.raises(ConfigError, match="^controllers: .*no \\[pid\\] table"):
        rotary_stage(no_pid, plant="sim")
