"""Cueing off the loop: the worker steps the algorithm exactly, the loop's held motion is the MPC's own,
a failed worker falls back safely, and nothing outlives the loop."""

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from motionbase.cueing import mpc
from motionbase.cueing.algorithm import for_rig, load_cueing
from motionbase.errors import ConfigError
from motionbase.live import cueing_worker as cw
from motionbase.live.loop import drive
from motionbase.live.safety import SafetyModel
from motionbase.live.sinks import open_sink, read_actuator_log
from motionbase.live.sources import ReplaySource
from motionbase.live.stewart_stage import REST_INPUT, StewartStage, off_loop_rate
from motionbase.motion import STANDARD_GRAVITY, VehicleMotion
from motionbase.rotations import euler_to_matrix, matrix_to_euler
from motionbase.vehicle.logfile import write_motion

G = STANDARD_GRAVITY


def manoeuvre(seconds: float = 6.0, rate: float = 100.0) -> VehicleMotion:
    """A surge pulse, a sway doublet, a roll-rate and a yaw-rate sine: every channel of the cue moves."""
    t = np.arange(0.0, seconds, 1.0 / rate)
    f = np.zeros((len(t), 3))
    f[:, 0] = 2.0 * np.exp(-(((t - 1.5) / 0.4) ** 2))
    f[:, 1] = 1.0 * np.sin(2 * np.pi * 0.5 * t) * (t > 1.0)
    f[:, 2] = -G + 0.5 * np.sin(2 * np.pi * 0.3 * t)
    w = np.zeros((len(t), 3))
    w[:, 0] = 0.15 * np.sin(2 * np.pi * 0.4 * t)
    w[:, 2] = 0.1 * np.sin(2 * np.pi * 0.2 * t)
    return VehicleMotion(t, f, w, np.gradient(w, t, axis=0), np.zeros((len(t), 3)))


def inputs_at(motion: VehicleMotion, times: np.ndarray) -> np.ndarray:
    k = np.clip(np.searchsorted(motion.t, times, side="right") - 1, 0, len(motion) - 1)
    return np.concatenate([motion.specific_force[k], motion.angular_velocity[k]], axis=1)


def assert_within_limits(rig, lengths, t, margin=1e-9, max_dt=SafetyModel.max_dt):
    """Stroke, velocity and acceleration in the time that really passed between the commands (at most max_dt)."""
    lim = rig.limits
    assert np.all(np.isfinite(lengths))
    assert np.all(lengths >= lim.min_length - margin) and np.all(lengths <= lim.max_length + margin)
    h = np.minimum(np.diff(t), max_dt)
    v = np.diff(lengths, axis=0) / h[:, None]
    a = np.diff(v, axis=0) / h[1:, None]
    assert np.all(np.abs(v) <= lim.max_velocity * (1 + 1e-6) + 1e-9)
    assert np.all(np.abs(a) <= lim.max_acceleration * (1 + 1e-6) + 1e-6)


def gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


# ----------------------------------------------------------------------------- the held motion


def test_held_motion_is_constant_acceleration_without_rotation():
    out = cw.rest_output()
    out[:3], out[6:9], out[12:15] = [0.01, -0.02, 0.03], [0.1, 0.2, -0.1], [1.0, -2.0, 0.5]
    held = cw.held_motion(out, 2.0)
    for tau in (0.0, 0.007, 0.02, 0.05):
        s = cw.motion_at(held, 2.0 + tau)
        np.testing.assert_allclose(s.pose[:3], out[:3] + out[6:9] * tau + 0.5 * out[12:15] * tau**2, atol=1e-15)
        np.testing.assert_allclose(s.velocity, out[6:9] + out[12:15] * tau, atol=1e-15)
        np.testing.assert_allclose(s.acceleration, out[12:15], atol=1e-15)
        np.testing.assert_array_equal(s.pose[3:], 0.0)


def _integrate(out: np.ndarray, tau: float, n: int = 20000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The MPC's continuous motion under a held command: a and ε fixed in platform axes (fine RK-free steps)."""
    R = euler_to_matrix(out[3:6])
    w_p, e_p, a_p = R.T @ out[9:12], R.T @ out[15:18], R.T @ out[12:15]
    x, v = out[:3].copy(), out[6:9].copy()
    h = tau / n
    for k in range(n):
        w_mid = w_p + e_p * (k + 0.5) * h
        R_mid = R @ cw._rotation(0.5 * h * w_mid)
        a_mid = R_mid @ a_p
        x += v * h + 0.5 * a_mid * h * h
        v += a_mid * h
        R = R @ cw._rotation(h * w_mid)
    return x, v, R


def test_held_motion_turns_the_held_acceleration_with_the_platform():
    out = np.array([0.01, 0.0, -0.02, 0.05, -0.08, 0.3, 0.1, -0.05, 0.02, 0.2, -0.3, 0.4, 1.5, -1.0, 2.0, 1.0, 2.0, -3])
    held = cw.held_motion(out, 0.0)
    for tau in (0.01, 0.02, 0.08):
        x, v, R = _integrate(out, tau)
        s = cw.motion_at(held, tau)
        scale = tau**4  # the expansion is exact to third order in τ
        np.testing.assert_allclose(s.pose[:3], x, atol=20 * scale)
        np.testing.assert_allclose(s.velocity, v, atol=60 * tau**3)
        np.testing.assert_allclose(s.pose[3:], matrix_to_euler(R), atol=20 * tau**3)


def test_the_loops_scalar_pose_is_the_held_motions_pose(rng):
    for _ in range(50):
        out = rng.normal(scale=[0.1] * 3 + [0.3] * 3 + [0.2] * 3 + [0.5] * 3 + [2.0] * 3 + [3.0] * 3)
        held = cw.held_motion(out, 1.0)
        for tau in (0.0, 0.001, 0.013, 0.02, 0.08):
            np.testing.assert_allclose(cw.pose_at(held, 1.0 + tau), cw.motion_at(held, 1.0 + tau).pose, atol=1e-14)


# ----------------------------------------------------------------------------- the loop's side, with a fake worker


class FakeWorker:
    """Records requests; returns the results a test queues; can die."""

    update_rate = 50.0

    def __init__(self):
        self.alive = True
        self.sent: list[tuple[int, np.ndarray]] = []
        self.queue: list[np.ndarray] = []

    def request(self, slot, vehicle_input):
        if not self.alive:
            return False
        self.sent.append((slot, np.array(vehicle_input)))
        return True

    def results(self):
        out, self.queue = self.queue, []
        return out

    def answer(self, slot, output, update_s=0.003):
        self.queue.append(np.concatenate([[slot], output, [update_s, 0.0], [slot + 1.0, 0.0, 0.0]]))


def moving_output(x: float) -> np.ndarray:
    out = cw.rest_output()
    out[0], out[6], out[12] = x, 0.1, 1.0
    return out


def test_the_loop_requests_at_the_slots_with_the_latest_input_and_evaluates_the_newest_result():
    fake = FakeWorker()
    off = cw.OffLoopCueing(fake, 10.0)
    u = np.arange(6.0)
    pose = off.sample(10.0, u)
    np.testing.assert_array_equal(pose, 0.0)  # before any result: the initial state, neutral at rest
    assert [k for k, _ in fake.sent] == [0]
    off.sample(10.019, u + 1)
    assert [k for k, _ in fake.sent] == [0]
    fake.answer(0, moving_output(0.0))
    pose = off.sample(10.0201, u + 2)
    assert [k for k, _ in fake.sent] == [0, 1] and np.array_equal(fake.sent[1][1], u + 2)
    tau = 0.0201  # the result of slot 0 is anchored at the slot's time, 10.0
    np.testing.assert_allclose(pose[0], 0.1 * tau + 0.5 * tau**2, atol=1e-13)
    fake.answer(1, moving_output(0.5))
    pose = off.sample(10.03, u)
    np.testing.assert_allclose(pose[0], 0.5 + 0.1 * 0.01 + 0.5 * 0.01**2, atol=1e-12)
    summary = off.summary()
    assert summary["updates"] == 2 and summary["fallbacks"] == 0 and summary["requests"] == 2
    assert summary["algorithm_counters"] == {"updates": 2, "failures": 0, "inaccurate": 0}


def test_a_late_worker_makes_the_loop_fall_back_and_recover():
    fake = FakeWorker()
    off = cw.OffLoopCueing(fake, 0.0)
    fake.answer(0, moving_output(0.0))
    assert off.sample(0.0, REST_INPUT) is not None
    t = 0.0
    while t < cw.MAX_HOLD_UPDATES * 0.02 - 0.001:
        t += 0.001
        assert off.sample(t, REST_INPUT) is not None, t
    assert off.sample(cw.MAX_HOLD_UPDATES * 0.02 + 0.001, REST_INPUT) is None
    assert off.sample(0.1, REST_INPUT) is None
    assert off.sample(0.121, REST_INPUT) is None
    assert off.fallbacks == 1 and off.fallback_reasons == {"worker late": 1} and off.fallback_ticks == 3
    # Never more than MAX_OUTSTANDING unanswered requests (the pipe never fills): the rest are skipped.
    assert len(off.pending) == cw.MAX_OUTSTANDING and off.skipped == 1
    fake.answer(5, moving_output(0.2))  # slot 5, at 0.1 s: the worker has caught up
    pose = off.sample(0.1215, REST_INPUT)
    assert pose is not None and abs(pose[0] - (0.2 + 0.1 * 0.0215 + 0.5 * 0.0215**2)) < 1e-12
    assert not off.pending  # the older requests are not waited for
    assert off.fallbacks == 1


def test_non_finite_output_and_a_dead_worker_fall_back():
    fake = FakeWorker()
    off = cw.OffLoopCueing(fake, 0.0)
    fake.answer(0, np.full(18, np.nan))
    assert off.sample(0.001, REST_INPUT) is None
    assert off.invalid == 1 and off.fallback_reasons == {"non-finite output": 1}
    fake.answer(1, moving_output(0.0))
    assert off.sample(0.0205, REST_INPUT) is not None
    fake.alive = False
    assert off.sample(0.021, REST_INPUT) is None
    assert off.fallbacks == 2 and off.fallback_reasons == {"non-finite output": 1, "worker stopped": 1}


def test_which_algorithms_run_off_the_loop():
    assert off_loop_rate(load_cueing("classical")) is None
    assert off_loop_rate(load_cueing("optimal")) is None
    assert off_loop_rate(load_cueing("mpc")) == 50.0


def test_the_loop_rate_must_cover_the_update_rate(electric):
    fast = replace(load_cueing("mpc"), update_rate=100.0)
    with pytest.raises(ConfigError, match="^rate_hz: must be at least the cueing's update_rate"):
        StewartStage(electric, fast, rate_hz=60)


# ----------------------------------------------------------------------------- the worker process


def _wait_result(worker, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        results = worker.results()
        if results:
            assert len(results) == 1
            return results[0]
        time.sleep(0.001)
    raise AssertionError("no result")


@pytest.mark.slow
def test_the_worker_steps_exactly_as_the_algorithm_does(electric):
    """Same inputs → the same outputs, bit for bit, as ``mpc.step`` in a loop at dt = 1/update_rate."""
    model = for_rig(replace(load_cueing("mpc"), reproducible=True), electric)
    dt = 1.0 / model.update_rate
    inputs = inputs_at(manoeuvre(), np.arange(60) * dt)
    state = mpc.initial_state(model, dt)
    expected = []
    for u in inputs:
        state, sample = mpc.step(model, state, u, dt)
        expected.append(np.concatenate(sample))
    with cw.CueingWorker(model, electric, model.update_rate, REST_INPUT).start() as worker:
        for k, u in enumerate(inputs):
            assert worker.request(k, u)
            result = _wait_result(worker)
            assert result[0] == k
            np.testing.assert_array_equal(result[1:19], expected[k])
        assert result[21] == state.updates == 60 and result[22] == state.failures
        # Non-finite input poisons the step: the result is non-finite and the worker resets its state.
        assert worker.request(60, np.full(6, np.nan))
        bad = _wait_result(worker)
        assert not np.all(np.isfinite(bad[1:19])) and bad[20] == 1
        assert worker.request(61, inputs[0])
        again = _wait_result(worker)
        _, first = mpc.step(model, mpc.initial_state(model, dt), inputs[0], dt)
        np.testing.assert_array_equal(again[1:19], np.concatenate(first))
        pid = worker.pid
    assert worker.closed_by == "stopped" and gone(pid)


@pytest.mark.slow
def test_the_held_motion_between_results_is_the_mpcs_own_1khz_output(electric):
    """The MPC at 1 kHz, with the inputs held between updates, against its 50 Hz steps and the held motion."""
    model = for_rig(replace(load_cueing("mpc"), mode="causal"), electric)
    T, dt, every = 0.02, 0.001, 20
    n_updates = 60
    inputs = inputs_at(manoeuvre(), np.arange(n_updates) * T + 1.0)
    fine = mpc.initial_state(model, dt)
    coarse = mpc.initial_state(model, T)
    worst = {"position": 0.0, "angle": 0.0, "velocity": 0.0, "boundary": 0.0}
    held = None
    for k in range(n_updates):
        coarse, result = mpc.step(model, coarse, inputs[k], T)
        out = np.concatenate(result)
        if held is not None:  # continuity: the previous held motion ends where this update starts
            end = cw.motion_at(held, k * T)
            worst["boundary"] = max(worst["boundary"], float(np.abs(end.pose - out[:6]).max()))
        held = cw.held_motion(out, k * T)
        for j in range(every):
            fine, sample = mpc.step(model, fine, inputs[k], dt)
            s = cw.motion_at(held, k * T + j * dt)
            pose = cw.pose_at(held, k * T + j * dt)  # what the loop commands
            worst["position"] = max(worst["position"], float(np.abs(pose[:3] - sample.pose[:3]).max()))
            worst["angle"] = max(worst["angle"], float(np.abs(pose[3:] - sample.pose[3:]).max()))
            worst["velocity"] = max(worst["velocity"], float(np.abs(s.velocity - sample.velocity).max()))
    print(worst)
    assert fine.updates == coarse.updates == n_updates and coarse.failures == 0
    assert worst["boundary"] < 1e-7  # no jump at a result boundary
    assert worst["position"] < 1e-5 and worst["angle"] < 1e-5 and worst["velocity"] < 1e-4


# ----------------------------------------------------------------------------- failures through the loop


def _drive_mpc(rig, tmp_path, duration, on_tick=None, source=None, **safety):
    model = SafetyModel.from_rig(rig, **safety)
    out = tmp_path / "o.csv"
    stage = StewartStage(rig, load_cueing("mpc"), rate_hz=500, safety_model=model)
    assert stage.path == "worker"
    stats = drive(
        stage,
        source or ReplaySource(manoeuvre(duration + 5.0)),
        open_sink(f"file:{out}", rig),
        rate_hz=500,
        duration_s=duration,
        on_tick=on_tick,
    )
    t, lengths = read_actuator_log(out)
    return stats, model, t, lengths


def _at(after_s, action):
    """An on_tick callback doing ``action(pid)`` once, the first time the loop is past ``after_s``."""
    done = []

    def on_tick(stats, t):
        if t >= after_s and not done:
            done.append(t)
            action(stats.cueing_worker["pid"])

    return on_tick, done


@pytest.mark.slow
def test_a_killed_worker_falls_back_fades_to_neutral_and_parks(electric, tmp_path):
    timeout = 0.3
    model = SafetyModel.from_rig(electric, telemetry_timeout=timeout)
    kill_at = 2.5
    duration = kill_at + 0.5 + timeout + model.fade_time + model.settle_time + 1.0
    on_tick, done = _at(kill_at, lambda pid: os.kill(pid, signal.SIGKILL))
    stats, model, t, lengths = _drive_mpc(electric, tmp_path, duration, on_tick, telemetry_timeout=timeout)
    assert done
    w = stats.cueing_worker
    assert stats.cueing_path == "worker" and stats.cueing_fallbacks >= 1
    assert w["fallback_reasons"].get("worker stopped") == 1 and stats.parked
    assert_within_limits(electric, lengths, t)
    assert gone(w["pid"])
    # Faded to neutral within the safety stage's guarantee, and stayed there until parking.
    settled = (t > done[0] + 0.5 + timeout + model.fade_time + model.settle_time) & (t < duration - 0.05)
    assert settled.sum() > 50
    np.testing.assert_allclose(lengths[settled], np.tile(model.neutral, (settled.sum(), 1)), atol=1e-6)


@pytest.mark.slow
def test_a_hung_worker_falls_back_and_is_killed_at_the_end(electric, tmp_path):
    on_tick, done = _at(2.5, lambda pid: os.kill(pid, signal.SIGSTOP))
    stats, model, t, lengths = _drive_mpc(electric, tmp_path, 5.0, on_tick)
    w = stats.cueing_worker
    # "worker late" from the stop on (and, on a machine too busy to give the worker a core, before it too).
    assert done and set(w["fallback_reasons"]) == {"worker late"} and stats.cueing_fallbacks >= 1
    assert w["skipped_requests"] > 0 and w["closed_by"] == "killed"
    assert stats.parked and gone(w["pid"])
    assert_within_limits(electric, lengths, t)
    np.testing.assert_allclose(lengths[-1], model.park, atol=1e-9)


class _FailingReplay(ReplaySource):
    def __init__(self, motion, fail_after_s):
        super().__init__(motion)
        self.fail_after_s = fail_after_s

    def poll(self, now):
        if self.t0 is not None and now - self.t0 > self.fail_after_s:
            raise OSError(101, "Network is unreachable")
        return super().poll(now)


@pytest.mark.slow
def test_an_error_in_the_loop_parks_and_stops_the_worker(electric, tmp_path):
    pids = []
    with pytest.raises(OSError, match="Network is unreachable"):
        _drive_mpc(
            electric,
            tmp_path,
            30.0,
            on_tick=lambda stats, t: pids.append(stats.cueing_worker["pid"]),
            source=_FailingReplay(manoeuvre(10.0), 2.5),
        )
    _, lengths = read_actuator_log(tmp_path / "o.csv")
    np.testing.assert_allclose(lengths[-1], SafetyModel.from_rig(electric).park, atol=1e-9)
    assert pids and gone(pids[0])


# ----------------------------------------------------------------------------- the CLI


def _cli(*args):
    return subprocess.Popen(
        [sys.executable, "-m", "motionbase.cli", "drive", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.fixture(scope="module")
def replay_log(tmp_path_factory) -> Path:
    return write_motion(manoeuvre(10.0), tmp_path_factory.mktemp("log") / "manoeuvre.csv")


@pytest.mark.slow
def test_drive_cueing_mpc_through_the_cli(electric, tmp_path, replay_log):
    out, stats_path = tmp_path / "drive.csv", tmp_path / "stats.json"
    duration = 5.0
    proc = _cli(
        "--cueing", "mpc", "--source", f"replay:{replay_log}", "--sink", f"file:{out}",
        "--rate", "1000", "--duration", str(duration), "--stats", str(stats_path),
    )  # fmt: skip
    stdout, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 0, stderr
    stats = json.loads(stats_path.read_text())
    w = stats["cueing_worker"]
    print(
        f"worker: {w['updates']} updates, {w['achieved_update_rate_hz']:.1f} Hz achieved, update time p50 "
        f"{w['update_time_ms']['p50']:.1f} ms p99 {w['update_time_ms']['p99']:.1f} ms; late ticks "
        f"{stats['late_ticks']}; fallbacks {w['fallback_reasons']}; QP failures {w['algorithm_counters']['failures']}"
    )
    assert stats["cueing_path"] == "worker" and stats["cueing"]["algorithm"] == "mpc"
    assert w["updates"] > 0 and w["invalid_results"] == 0 and w["worker_resets"] == 0
    assert stats["cueing_fallbacks"] == w["fallbacks"]
    # The worker never died nor returned non-finite output.  It may fall behind only on a machine too busy to
    # give it a core ("worker late": counted, and the loop holds and fades) — not a speed test.
    assert set(w["fallback_reasons"]) <= {"worker late"}
    assert stats["parked"] and stats["exit_reason"] == "duration reached"
    assert "cueing worker" in stdout
    t, lengths = read_actuator_log(out)
    assert_within_limits(electric, lengths, t)
    assert np.ptp(lengths, axis=0).max() > 0.01  # the MPC moved the rig
    assert gone(w["pid"])


@pytest.mark.slow
def test_ctrl_c_parks_and_stops_the_worker(electric, tmp_path, replay_log):
    out, stats_path = tmp_path / "drive.csv", tmp_path / "stats.json"
    proc = _cli(
        "--cueing", "mpc", "--source", f"replay:{replay_log}", "--sink", f"file:{out}",
        "--rate", "500", "--stats", str(stats_path),
    )  # fmt: skip
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and proc.poll() is None:
        if out.exists() and out.stat().st_size > 4096:
            break
        time.sleep(0.1)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 0, proc.stderr.read()
    stats = json.loads(stats_path.read_text())
    assert stats["exit_reason"] == "interrupted" and stats["parked"]
    assert stats["cueing_worker"]["closed_by"] in ("stopped", "terminated")
    assert gone(stats["cueing_worker"]["pid"])
    t, lengths = read_actuator_log(out)
    np.testing.assert_allclose(lengths[-1], SafetyModel.from_rig(electric).park, atol=1e-9)
    assert_within_limits(electric, lengths, t)


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_the_worker_does_not_outlive_a_killed_driver(tmp_path, replay_log):
    proc = _cli("--cueing", "mpc", "--source", f"replay:{replay_log}", "--sink", f"file:{tmp_path / 'o.csv'}")
    deadline = time.monotonic() + 120.0
    workers: list[int] = []
    while time.monotonic() < deadline and not workers:
        workers = [p for p in _children(proc.pid) if b"cueing_worker" in Path(f"/proc/{p}/cmdline").read_bytes()]
        time.sleep(0.1)
    assert workers
    time.sleep(1.0)
    proc.kill()  # no chance to clean up: the worker must notice its pipe closing
    proc.wait(timeout=30)
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and not all(_reaped_or_zombie(p) for p in workers):
        time.sleep(0.1)
    assert all(_reaped_or_zombie(p) for p in workers)


def _reaped_or_zombie(pid: int) -> bool:
    """Gone, or exited and waiting for its (killed) parent's parent to reap it."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return True
    return state in ("Z", "X")
