"""The live driver over real loopback sockets: JSBSim net-FDM in, safe setpoints out."""

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from motionbase.cueing import washout as wo
from motionbase.errors import ConfigError
from motionbase.live.loop import drive
from motionbase.live.safety import SafetyModel
from motionbase.live.sinks import open_sink, read_actuator_log
from motionbase.live.sources import ReplaySource, open_source
from motionbase.live.stewart_stage import StewartStage
from motionbase.live.stream import stream_fgnetfdm
from motionbase.vehicle import load_vehicle_motion

# JSBSim flights, MuJoCo runs, real-time loops or whole experiments: `pytest -m 'not slow'` skips them.
pytestmark = pytest.mark.slow


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def assert_within_limits(rig, lengths, t, margin=1e-9, max_dt=SafetyModel.max_dt):
    """Stroke, velocity and acceleration of the commands, in the time that really passed between them (at most
    ``max_dt``, as the safety stage counts it)."""
    lim = rig.limits
    assert np.all(np.isfinite(lengths))
    assert np.all(lengths >= lim.min_length - margin) and np.all(lengths <= lim.max_length + margin)
    # The stage integrates at most max_dt per step (a stall longer than that is treated as a stall).
    h = np.minimum(np.diff(t), max_dt)
    assert np.all(h > 0)
    v = np.diff(lengths, axis=0) / h[:, None]
    a = np.diff(v, axis=0) / h[1:, None]
    assert np.all(np.abs(v) <= lim.max_velocity * (1 + 1e-6) + 1e-9)
    assert np.all(np.abs(a) <= lim.max_acceleration * (1 + 1e-6) + 1e-6)


def wait_for_loop(proc, out, timeout=300.0):
    """Until ``drive`` has opened its file sink (its loop starts next), however long start-up takes (numba)."""
    deadline = time.monotonic() + timeout
    while not out.exists():
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline
        time.sleep(0.05)


def wait_for_file(path, timeout=300.0):
    """Until an in-process drive's loop has run: its file sink holds a first row (not only its header lines).

    The sink is opened before the loop's set-up, which on a loaded machine can take a second; the first row
    is the loop itself.
    """
    deadline = time.monotonic() + timeout
    while not (path.exists() and any(line[:1].isdigit() for line in path.read_text().splitlines())):
        assert time.monotonic() < deadline
        time.sleep(0.01)


def stewart(rig, rate_hz, **safety):
    return StewartStage(
        rig, wo.load_washout("paper-000"), rate_hz=rate_hz, safety_model=SafetyModel.from_rig(rig, **safety)
    )


def _cli(*args, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "motionbase.cli", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw
    )


def test_jsbsim_netfdm_stream_drives_the_rig_end_to_end(electric, tmp_path):
    """JSBSim → net-FDM over UDP → `motionbase drive` → file sink; every command inside the limits."""
    port = free_port()
    out, stats_path = tmp_path / "drive.csv", tmp_path / "stats.json"
    proc = _cli(
        "drive",
        "--source",
        f"fgnetfdm://127.0.0.1:{port}",
        "--rig",
        "electric-6dof",
        "--washout",
        "paper-000",
        "--sink",
        f"file:{out}",
        "--rate",
        "250",
        "--duration",
        "6",
        "--stats",
        str(stats_path),
    )
    wait_for_loop(proc, out)  # the driver has bound its socket and its loop runs
    streamer = _cli(
        "stream",
        "--vehicle",
        "jsbsim:b737-takeoff",
        "--to",
        f"127.0.0.1:{port}",
        "--rate",
        "60",
        "--speed",
        "4",
        "--duration",
        "40",
    )
    assert streamer.wait(timeout=60) == 0, streamer.stderr.read()
    assert proc.wait(timeout=60) == 0, proc.stderr.read()
    t, lengths = read_actuator_log(out)
    assert len(t) > 500
    assert_within_limits(electric, lengths, t)
    stats = json.loads(stats_path.read_text())
    assert stats["samples_used"] > 100 and stats["malformed"] == 0
    assert stats["parked"] and stats["exit_reason"] == "duration reached"
    # The take-off moved the platform (the rig was driven, not just parked).
    assert np.ptp(lengths, axis=0).max() > 0.05


def _udp_drive(rig, port, duration, rate=250.0, **safety):
    source = open_source(f"fgnetfdm://127.0.0.1:{port}")
    sink_path = safety.pop("sink_path")
    stats = drive(stewart(rig, rate, **safety), source, open_sink(f"file:{sink_path}", rig), rate_hz=rate,
                  duration_s=duration)  # fmt: skip
    return stats, read_actuator_log(sink_path)


def test_telemetry_loss_fades_to_neutral(electric, tmp_path):
    port = free_port()
    motion = load_vehicle_motion("jsbsim:b737-takeoff", 60.0, 30.0)
    # Stream the busiest part of the take-off (rotation) for 2.5 s, then go silent.
    start = int(np.searchsorted(motion.t, 28.0))
    from motionbase.motion import VehicleMotion

    part = VehicleMotion(
        motion.t[start : start + 150] - motion.t[start],
        motion.specific_force[start : start + 150],
        motion.angular_velocity[start : start + 150],
        motion.angular_acceleration[start : start + 150],
        motion.attitude[start : start + 150],
    )
    ended = []

    def send():
        wait_for_file(tmp_path / "o.csv")
        time.sleep(1.0)
        stream_fgnetfdm(part, ("127.0.0.1", port))
        ended.append(time.perf_counter())

    sender = threading.Thread(target=send)
    sender.start()
    timeout = 0.3
    model = SafetyModel.from_rig(electric, telemetry_timeout=timeout)
    stats, (t, lengths) = _udp_drive(electric, port, 9.0, telemetry_timeout=timeout, sink_path=tmp_path / "o.csv")
    sender.join()
    assert_within_limits(electric, lengths, t)
    assert stats.samples_used > 50
    # Telemetry stopped about 1 s + 2.5 s after the start; neutral must be reached within the guaranteed time.
    silent_from = ended[0] - stats.clock_start
    assert 3.0 < silent_from < 4.5
    deadline = silent_from + timeout + model.fade_time + model.settle_time + 0.3
    assert deadline < 9.0
    parking_starts = 9.0
    window = (t > deadline) & (t < parking_starts - 0.05)
    assert window.sum() > 10
    np.testing.assert_allclose(lengths[window], np.tile(model.neutral, (window.sum(), 1)), atol=1e-6)
    assert stats.flags.get("telemetry_lost", 0) > 0 or "fading" in stats.modes


def test_malformed_packets_are_counted_and_dropped(electric, tmp_path):
    port = free_port()
    rng = np.random.default_rng(3)

    def garbage():
        wait_for_file(tmp_path / "o.csv")
        time.sleep(0.2)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            for k in range(200):
                size = int(rng.integers(0, 600))
                packet = rng.integers(0, 256, size, dtype=np.uint8).tobytes()
                if k % 3 == 0:  # right length and version, NaN/huge payload
                    packet = struct.pack(">I", 24) + rng.normal(scale=1e30, size=101).astype(">f4").tobytes()
                s.sendto(packet, ("127.0.0.1", port))
                time.sleep(0.002)

    sender = threading.Thread(target=garbage)
    sender.start()
    stats, (t, lengths) = _udp_drive(electric, port, 2.0, sink_path=tmp_path / "o.csv")
    sender.join()
    # Garbage is malformed; right-sized packets with absurd values decode but are implausible.
    refused = stats.source["malformed"] + stats.source.get("implausible", 0) + stats.implausible
    assert refused >= 190 and stats.samples_used == 0
    assert stats.washout_resets == 0
    assert_within_limits(electric, lengths, t)


def test_replay_source_paces_a_log(electric, tmp_path):
    from motionbase.vehicle.logfile import write_motion

    motion = load_vehicle_motion("jsbsim:b737-turns", 100.0, 6.0)
    log = write_motion(motion, tmp_path / "turns.csv")
    source = open_source(f"replay:{log}?speed=3")
    assert isinstance(source, ReplaySource)
    t0 = time.perf_counter()
    stats = drive(stewart(electric, 200), source, open_sink(f"file:{tmp_path / 'o.csv'}", electric), rate_hz=200)
    elapsed = time.perf_counter() - t0
    assert stats.exit_reason == "source ended" and stats.parked
    assert elapsed > 6.0 / 3  # at least the replay itself (then parking)
    t, lengths = read_actuator_log(tmp_path / "o.csv")
    assert_within_limits(electric, lengths, t)


def test_ctrl_c_parks_the_rig(electric, tmp_path):
    out = tmp_path / "o.csv"
    proc = _cli(
        "drive",
        "--source",
        "jsbsim:b737-takeoff",
        "--sink",
        f"file:{out}",
        "--rate",
        "200",
        "--stats",
        str(tmp_path / "s.json"),
    )
    # Interrupt once the loop is running (setpoints reach the log), however long start-up took
    # (JSBSim flies the whole take-off first; a cold numba cache compiles the kernels).
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and proc.poll() is None:
        if out.exists() and out.stat().st_size > 4096:
            break
        time.sleep(0.1)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=30) == 0, proc.stderr.read()
    stats = json.loads((tmp_path / "s.json").read_text())
    assert stats["exit_reason"] == "interrupted" and stats["parked"]
    t, lengths = read_actuator_log(out)
    model = SafetyModel.from_rig(electric)
    np.testing.assert_allclose(lengths[-1], model.park, atol=1e-9)
    assert_within_limits(electric, lengths, t)


class FakeXPlane:
    """A real UDP peer that answers RREF subscriptions like X-Plane does."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.subscribed = {}
        self.stop = False

    def run(self, duration):
        from motionbase.live.telemetry.xplane import encode_rref

        start = time.time()
        end = start + duration
        client = None
        while time.time() < end and not self.stop:
            try:
                data, addr = self.sock.recvfrom(2048)
                if data[:4] == b"RREF" and len(data) == 413:
                    freq, index = struct.unpack("<ii", data[5:13])
                    name = data[13:].split(b"\0")[0].decode()
                    self.subscribed[index] = (name, freq)
                    client = addr
            except TimeoutError:
                pass
            if client and self.subscribed:
                # Level flight, 0.1 g forward acceleration.
                values = {"g_axil": -0.1, "g_side": 0.0, "g_nrml": 1.0, "total_running_time_sec": time.time() - start}
                pairs = [(i, values.get(name.rsplit("/", 1)[-1], 0.0)) for i, (name, _) in self.subscribed.items()]
                self.sock.sendto(encode_rref(pairs), client)
                time.sleep(1 / 60)


def test_xplane_rref_source_subscribes_and_drives(electric, tmp_path):
    xp = FakeXPlane()
    thread = threading.Thread(target=xp.run, args=(6.0,))
    thread.start()
    try:
        source = open_source(f"xplane://127.0.0.1:{xp.port}")
        stats = drive(
            stewart(electric, 200),
            source,
            open_sink(f"file:{tmp_path / 'o.csv'}", electric),
            rate_hz=200,
            duration_s=3.0,
        )
    finally:
        xp.stop = True
        thread.join()
    assert any("g_axil" in name for name, _ in xp.subscribed.values())
    assert stats.samples_used > 20
    t, lengths = read_actuator_log(tmp_path / "o.csv")
    assert_within_limits(electric, lengths, t)


@pytest.mark.parametrize(
    "spec,message",
    [
        ("nonsense://x", "unknown source"),
        ("replay:/no/such.csv", "no such log file"),
        ("replay:x.csv?speed=fast", "speed must be a number"),
        ("fgnetfdm://127.0.0.1:notaport", "bad port"),
    ],
)
def test_bad_sources(spec, message, tmp_path):
    if spec.startswith("replay:x.csv"):
        (tmp_path / "x.csv").write_text("t\n")
        spec = spec.replace("x.csv", str(tmp_path / "x.csv"))
    with pytest.raises(ConfigError, match=message):
        open_source(spec)


def test_bad_sinks_and_rates(electric):
    with pytest.raises(ConfigError, match="unknown sink"):
        open_sink("carrier-pigeon://x", electric)
    with pytest.raises(ConfigError, match="^rate_hz: must be between 60 and 1000 Hz"):
        drive(stewart(electric, 500), None, None, rate_hz=5000)


def test_drive_cli_errors_are_one_line(tmp_path):
    proc = _cli("drive", "--source", "nonsense://x", "--sink", f"file:{tmp_path / 'o.csv'}")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert err.strip().startswith("error: --source: unknown source") and len(err.strip().splitlines()) == 1


class _FailingReplay(ReplaySource):
    """A replay whose network goes away mid-run (the source raising is the scenario under test)."""

    def __init__(self, motion, fail_after_s):
        super().__init__(motion)
        self.fail_after_s = fail_after_s

    def poll(self, now):
        if self.t0 is not None and now - self.t0 > self.fail_after_s:
            raise OSError(101, "Network is unreachable")
        return super().poll(now)


def test_an_error_in_the_loop_parks_the_rig_then_reraises(electric, tmp_path):
    motion = load_vehicle_motion("jsbsim:b737-takeoff", 100.0)
    source = _FailingReplay(motion, 4.0)
    model = SafetyModel.from_rig(electric)
    with pytest.raises(OSError, match="Network is unreachable"):
        drive(
            StewartStage(electric, wo.load_washout("paper-000"), rate_hz=200, safety_model=model),
            source,
            open_sink(f"file:{tmp_path / 'o.csv'}", electric),
            rate_hz=200,
        )
    t, lengths = read_actuator_log(tmp_path / "o.csv")
    np.testing.assert_allclose(lengths[-1], model.park, atol=1e-9)
    assert_within_limits(electric, lengths, t)


def test_stats_path_is_checked_before_the_run(tmp_path):
    proc = _cli(
        "drive",
        "--source",
        "jsbsim:b737-takeoff",
        "--sink",
        f"file:{tmp_path / 'o.csv'}",
        "--stats",
        "/no/such/dir/s.json",
        "--duration",
        "1",
    )
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and err.strip() == "error: --stats: no such directory '/no/such/dir'"
    assert not (tmp_path / "o.csv").exists()


# ----------------------------------------------------------------------------- the stage, timing and stopping


def _sample(k, t, f, w):
    from motionbase.live.telemetry.sample import TelemetrySample

    return TelemetrySample(t=t, received_at=t, sequence=k, specific_force=f, angular_velocity=w,
                           attitude=np.zeros(3), angular_acceleration=None, paused=False)  # fmt: skip


@pytest.mark.parametrize("catch_h", [False, True])
def test_the_compiled_tick_and_the_python_chain_give_the_same_setpoints(electric, catch_h):
    """StewartStage with ClassicalTick (one compiled call) against cueing step → IK → safety in Python."""
    pytest.importorskip("motionbase.live.classical_tick")
    rate = 500.0
    dt = 1.0 / rate
    stages = [
        StewartStage(electric, wo.load_washout("paper-000"), rate_hz=rate, compiled=flag) for flag in (True, False)
    ]
    assert [s.path for s in stages] == ["compiled", "loop"]
    for s in stages:
        s.warm_up()
    motion = load_vehicle_motion("jsbsim:b737-takeoff", 100.0, 40.0)
    rng = np.random.default_rng(4)
    n = 4000
    out = np.zeros((2, n, 6))
    now = 0.0
    for k in range(n):
        # Ordinary jitter (within half a period: the compiled washout steps by dt, as the Python chain does).
        h = dt * (1.0 + (rng.uniform(-0.4, 0.4) if catch_h else 0.0))
        now += h
        j = min(int(now * 100) + 2000, len(motion.t) - 1)  # from 20 s on: the take-off roll and rotation
        fresh = k % 5 == 0
        sample = _sample(k, now, motion.specific_force[j], motion.angular_velocity[j]) if fresh else None
        ok = not 1500 <= k < 2200  # a telemetry gap: fade, then ramp back
        for i, s in enumerate(stages):
            safe, status = s.tick(now, h, sample, ok, False, k >= 3500, False, False)
            out[i, k] = safe
        assert status.mode_name in ("starting", "running", "fading", "parking", "parked")
    np.testing.assert_allclose(out[0], out[1], rtol=0, atol=1e-12)
    assert np.ptp(out[0], axis=0).max() > 0.02  # the platform moved


class _SlowStage(StewartStage):
    """A real Stewart stage whose tick stalls now and then (a busy machine), recording the h it is given."""

    def __init__(self, *args, stall_every, stall_s, **kw):
        super().__init__(*args, **kw)
        self.stall_every, self.stall_s, self.hs, self.calls = stall_every, stall_s, [], 0

    def tick(self, now, h, *args):
        self.calls += 1
        self.hs.append(h)
        if self.calls % self.stall_every == 0:
            time.sleep(self.stall_s)
        return super().tick(now, h, *args)


def test_late_ticks_skip_the_missed_ones_never_fire_back_to_back_and_the_safety_stage_gets_the_real_h(
    electric, tmp_path
):
    rate = 500.0
    dt = 1.0 / rate
    stage = _SlowStage(electric, wo.load_washout("paper-000"), rate_hz=rate, stall_every=40, stall_s=0.0045)
    motion = load_vehicle_motion("jsbsim:b737-turns", 100.0, 10.0)
    stats = drive(stage, ReplaySource(motion, speed=2.0), open_sink(f"file:{tmp_path / 'o.csv'}", electric),
                  rate_hz=rate, duration_s=3.0)  # fmt: skip
    t, lengths = read_actuator_log(tmp_path / "o.csv")
    periods = np.diff(t)
    assert stats.missed_ticks >= 2 * (stage.calls // 40) - 5  # each 4.5 ms stall skips at least two 2 ms ticks
    assert stats.late_ticks <= stats.ticks
    assert periods.min() >= 0.5 * dt  # never back to back: at least half a period between two outputs
    assert periods.max() >= 0.0045 + 0.5 * dt
    # h is the time that really passed between the ticks (the file's t is the tick time), not 1/rate.
    np.testing.assert_allclose(stage.hs[1:], periods, rtol=0, atol=1e-9)
    assert_within_limits(electric, lengths, t)
    # The statistics hold every period in fixed memory; the maximum is exact.
    d = stats.to_dict()
    assert d["loop_period_ms"]["count"] == stats.ticks - 1 == len(periods)
    assert d["loop_period_ms"]["max"] == pytest.approx(periods.max() * 1e3, rel=1e-9)
    assert d["missed_ticks"] == stats.missed_ticks and d["tick_work_us"]["max"] >= 4500


def test_a_second_interrupt_aborts_the_park_with_an_estop(electric, tmp_path):
    """Real SIGINTs to this process: the first parks, the second brakes every actuator to a hold."""
    from motionbase.live.loop import ESTOP_REASON, _estop_bound

    rate = 500.0
    sent, events = [], []

    def on_tick(stats, t):
        if t >= 2.0 and len(sent) < 2 and (not sent or "parking" in stats.modes):
            sent.append(t)
            os.kill(os.getpid(), signal.SIGINT)

    motion = load_vehicle_motion("jsbsim:b737-takeoff", 100.0, 60.0)
    stage = stewart(electric, rate)
    start = time.perf_counter()
    stats = drive(stage, ReplaySource(motion, speed=3.0), open_sink(f"file:{tmp_path / 'o.csv'}", electric),
                  rate_hz=rate, on_tick=on_tick, on_event=events.append)  # fmt: skip
    assert time.perf_counter() - start < 30
    assert len(sent) == 2 and stats.exit_reason == ESTOP_REASON and stats.estopped and not stats.parked
    assert events and "e-stop" in events[0]
    assert stats.modes.get("estop", 0) >= 2 and stats.modes.get("parking", 0) > 0
    t, lengths = read_actuator_log(tmp_path / "o.csv")
    assert_within_limits(electric, lengths, t)
    np.testing.assert_array_equal(lengths[-1], lengths[-2])  # at rest, held
    estop_ticks = stats.modes["estop"]
    assert estop_ticks * (1.0 / rate) <= _estop_bound(stage.safety_model, 1.0 / rate) + 0.01
    assert not np.allclose(lengths[-1], stage.safety_model.park, atol=1e-6)  # the park was aborted
