"""``motionbase drive`` end to end, as a user runs it: real processes, real signals, real loopback sockets."""

import hashlib
import json
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from motionbase.cli.live import STARTUP_INTERRUPT_LINE
from motionbase.live.loop import ESTOP_REASON
from motionbase.live.safety import SafetyModel
from motionbase.live.sinks import read_actuator_log
from motionbase.live.stream import stream_fgnetfdm
from motionbase.motion import STANDARD_GRAVITY, VehicleMotion
from motionbase.platform.loader import load_stewart_rig
from motionbase.vehicle.logfile import read_motion, write_motion

# Real processes and real-time loops: `pytest -m 'not slow'` skips them.
pytestmark = pytest.mark.slow

SOAK = Path(__file__).resolve().parents[2] / "benchmarks" / "soak.py"


def _cli(*args, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "motionbase.cli", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw
    )


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_rows(proc, path: Path, size: int = 4096, timeout: float = 300.0) -> float:
    """Until the drive's log has ``size`` bytes (its loop runs), however long start-up took; the time then."""
    deadline = time.monotonic() + timeout
    while not (path.exists() and path.stat().st_size > size):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "drive did not start"
        time.sleep(0.02)
    return time.perf_counter()


def motion_log(tmp_path, seconds=30.0, surge=True) -> Path:
    """A manoeuvre (a surge pulse and a roll-rate sine), or level flight at rest, as a CSV log."""
    t = np.arange(0.0, seconds, 0.01)
    f = np.zeros((len(t), 3))
    f[:, 2] = -STANDARD_GRAVITY
    w = np.zeros((len(t), 3))
    if surge:
        f[:, 0] = 2.0 * np.sin(2 * np.pi * 0.3 * t)
        w[:, 0] = 0.1 * np.sin(2 * np.pi * 0.4 * t)
    motion = VehicleMotion(t, f, w, np.gradient(w, t, axis=0), np.zeros((len(t), 3)))
    return write_motion(motion, tmp_path / ("manoeuvre.csv" if surge else "rest.csv"))


def assert_within(model: SafetyModel, t, values, margin=1e-9):
    """Stroke, and velocity and acceleration in the log's own time (steps of at most ``max_dt``)."""
    max_dt = model.max_dt
    assert np.all(np.isfinite(values))
    assert np.all(values >= model.lower - margin) and np.all(values <= model.upper + margin)
    # The stage integrates at most max_dt per step (a stall longer than that is treated as a stall).
    h = np.minimum(np.diff(t), max_dt)
    assert np.all(h > 0)
    v = np.diff(values, axis=0) / h[:, None]
    a = np.diff(v, axis=0) / h[1:, None]
    assert np.all(np.abs(v) <= model.max_velocity * (1 + 1e-6) + 1e-9)
    assert np.all(np.abs(a) <= model.max_acceleration * (1 + 1e-6) + 1e-6)


def test_two_sinks_a_file_and_a_board(tmp_path):
    """--sink twice: every tick goes to the log and, as a frame, to a UDP board (a real socket here)."""
    board = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    board.bind(("127.0.0.1", 0))
    board.settimeout(0.2)
    port = board.getsockname()[1]
    out, stats_path = tmp_path / "drive.csv", tmp_path / "stats.json"
    template = "A<Axis1a>B<Axis2a>C<Axis3a>D<Axis4a>E<Axis5a>F<Axis6a><13><10>"
    proc = _cli(
        "drive", "--source", f"replay:{motion_log(tmp_path)}?speed=2", "--sink", f"file:{out}",
        "--sink", f"udp://127.0.0.1:{port}?format={template}&bits=10", "--rate", "250", "--duration", "3",
        "--stats", str(stats_path),
    )  # fmt: skip
    frames = []
    while proc.poll() is None:
        try:
            frames.append(board.recv(2048))
        except TimeoutError:
            pass
    board.close()
    stdout, stderr = proc.communicate()
    assert proc.returncode == 0, stderr
    t, lengths = read_actuator_log(out)
    stats = json.loads(stats_path.read_text())
    assert stats["parked"] and len(t) == stats["ticks"]
    assert [s["frames_written"] for s in stats["sinks"]["sinks"]] == [len(t), len(t)]
    assert len(frames) >= 0.95 * len(t)  # loopback UDP: all, or almost all, arrive
    assert all(f.startswith(b"A") and f.endswith(b"\r\n") for f in frames)
    assert "period max" in stdout and "jitter p99" in stdout and "max" in stdout.split("jitter p99")[1]


def test_an_existing_log_is_refused_and_replaced_only_with_force(tmp_path):
    out = tmp_path / "drive.csv"
    out.write_text("t,length_1\n0.0,1.5\n")
    before = hashlib.sha256(out.read_bytes()).hexdigest()
    source = f"replay:{motion_log(tmp_path, 4.0)}"
    proc = _cli("drive", "--source", source, "--sink", f"file:{out}", "--duration", "1")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2 and len(err.strip().splitlines()) == 1 and "exists" in err
    assert hashlib.sha256(out.read_bytes()).hexdigest() == before
    proc = _cli("drive", "--source", source, "--sink", f"file:{out}", "--duration", "1", "--force")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    t, lengths = read_actuator_log(out)
    assert lengths.shape[1] == 6 and len(t) > 100


def test_a_second_sigint_aborts_the_park_with_an_estop(tmp_path):
    out, stats_path = tmp_path / "drive.csv", tmp_path / "stats.json"
    proc = _cli("drive", "--source", f"replay:{motion_log(tmp_path)}", "--sink", f"file:{out}",
                "--rate", "500", "--stats", str(stats_path))  # fmt: skip
    wait_for_rows(proc, out)
    time.sleep(2.5)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "park aborted" in stderr and "e-stop" in stderr and "Traceback" not in stderr
    stats = json.loads(stats_path.read_text())
    assert stats["exit_reason"] == ESTOP_REASON and stats["estopped"] and not stats["parked"]
    assert stats["modes"].get("parking", 0) > 0 and stats["modes"].get("estop", 0) >= 2
    model = SafetyModel.from_rig(load_stewart_rig("electric-6dof"))
    t, lengths = read_actuator_log(out)
    assert_within(model, t, lengths)
    np.testing.assert_array_equal(lengths[-1], lengths[-2])  # braked to a hold
    assert not np.allclose(lengths[-1], model.park, atol=1e-6)  # the park did not finish


@pytest.mark.parametrize("after_s", [0.3, 1.5])
def test_ctrl_c_during_start_up_is_one_line_and_commands_nothing(tmp_path, after_s):
    """At 0.3 s the CLI is still importing; at 1.5 s JSBSim flies the take-off (or numba compiles)."""
    out = tmp_path / "drive.csv"
    proc = _cli("drive", "--source", "jsbsim:b737-takeoff", "--sink", f"file:{out}")
    time.sleep(after_s)
    assert not out.exists()  # still starting
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130
    # While importing: the CLI's "error: aborted" (issue 15); once drive runs: its own line, nothing commanded.
    assert stderr in ("error: aborted\n", STARTUP_INTERRUPT_LINE + "\n"), stderr
    assert not out.exists()


def test_the_rotary_rig_flies_a_jsbsim_flight_on_the_simulated_plant(tmp_path):
    from motionbase.live.rotary_stage import rotary_safety_model
    from motionbase.rotary.rig import load_rotary_rig

    out, stats_path = tmp_path / "rotary.csv", tmp_path / "stats.json"
    proc = _cli("drive", "--rig", "rotary-3dof", "--plant", "sim", "--source", "jsbsim:b737-turns",
                "--sink", f"file:{out}", "--rate", "200", "--duration", "5", "--stats", str(stats_path))  # fmt: skip
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    stats = json.loads(stats_path.read_text())
    assert stats["parked"] and stats["rig_kind"] == "rotary" and stats["stage"]["plant"] == "sim"
    assert stats["samples_used"] > 100
    lines = out.read_text().splitlines()
    assert lines[0].startswith(f"# motionbase drive log; run_id={stats['run_id']}; ")
    assert lines[-1] == f"# end; parked=true; ticks={stats['ticks']}; run_id={stats['run_id']}"
    header = lines[1].split(",")
    assert header[:4] == ["t", "roll_cmd", "pitch_cmd", "yaw_cmd"] and len(header) == 10
    t, rows = read_actuator_log(out)
    model = rotary_safety_model(load_rotary_rig("rotary-3dof"))
    assert_within(model, t, rows[:, :3])
    pwm = rows[:, 6:9]
    assert np.all((pwm >= 0) & (pwm <= 255)) and np.all(pwm == np.round(pwm))
    assert np.ptp(rows[:, 3:6][np.isfinite(rows[:, 3])], axis=0).max() > 0.0  # the simulated rig moved


def test_a_flood_and_a_spoofer_from_other_processes_neither_stop_the_ticks_nor_move_the_rig(tmp_path):
    """Level flight from the simulator (locked as the first sender); 3 s of garbage, implausible packets and a
    ±2.5 g spoofer from another process: the loop keeps ticking, the rig stays at neutral."""
    port = free_port()
    out, stats_path = tmp_path / "drive.csv", tmp_path / "stats.json"
    duration = 9.0
    proc = _cli("drive", "--source", f"fgnetfdm://127.0.0.1:{port}", "--rate", "1000", "--duration", str(duration),
                "--sink", f"file:{out}", "--stats", str(stats_path))  # fmt: skip
    wait_for_rows(proc, out, size=0)
    # The simulator: level flight at rest, from this process, so that it is the first sender (and locked).
    rest = read_motion(motion_log(tmp_path, 30.0, surge=False))
    streamer = threading.Thread(target=stream_fgnetfdm, args=(rest, ("127.0.0.1", port)), kwargs={"rate_hz": 60})
    streamer.daemon = True
    streamer.start()
    time.sleep(2.0)
    flood_start = time.perf_counter()
    flooder = subprocess.Popen(
        [sys.executable, str(SOAK), "--flood", "mixed", "--port", str(port), "--seconds", "3", "--pps", "20000"],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    sent = int(flooder.communicate(timeout=60)[0].strip())
    flood_end = time.perf_counter()
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    stats = json.loads(stats_path.read_text())
    packets = stats["packets"]
    assert sent > 1000 and packets["filtered"] > 50  # the spoofer's datagrams (and some flood) refused
    assert packets["locked_to"] is not None and stats["samples_used"] > 100
    t, lengths = read_actuator_log(out)
    a, b = flood_start - stats["clock_start_s"], flood_end - stats["clock_start_s"]
    during = (t >= a) & (t <= b)
    # Not starved: ticks kept coming through the flood (no stall of the 11 s kind), in wall-clock terms loosely.
    assert during.sum() > 0.5 * (b - a) * 1000
    assert np.diff(t[during]).max() < 0.5
    # The spoofer moved nothing: after the soft start the rig stays at neutral until parking.
    model = SafetyModel.from_rig(load_stewart_rig("electric-6dof"))
    settled = (t > model.start_time + model.settle_time) & (t < duration - 0.01)
    assert settled.sum() > 1000
    np.testing.assert_allclose(lengths[settled], np.tile(model.neutral, (settled.sum(), 1)), atol=1e-6)
    assert_within(model, t, lengths)


@pytest.mark.parametrize(
    "fault,reason,estop",
    [("silent@2.5", "feedback: feedback lost", False), ("offset:1:0.1@2.5", "feedback: tracking error: e-stop", True)],
)
def test_drive_against_the_rig_emulator_parks_or_estops_on_a_feedback_fault(tmp_path, fault, reason, estop):
    """drive → UDP frames → motionbase rig-emulator → position feedback → drive --feedback; the emulator
    injects a fault: silence parks the rig, a 100 mm offset (a tracking error) e-stops it; both counted."""
    board, back = free_port(), free_port()
    emulator = _cli("rig-emulator", "--listen", f"udp://127.0.0.1:{board}", "--feedback-to",
                    f"udp://127.0.0.1:{back}", "--fault", fault, "--duration", "120")  # fmt: skip
    assert emulator.stdout.readline().startswith("ready:"), emulator.communicate()
    out, stats_path = tmp_path / "drive.csv", tmp_path / "stats.json"
    proc = _cli("drive", "--source", f"replay:{motion_log(tmp_path)}", "--sink", f"udp://127.0.0.1:{board}",
                "--sink", f"file:{out}", "--feedback", f"udp://127.0.0.1:{back}", "--rate", "500",
                "--duration", "20", "--stats", str(stats_path))  # fmt: skip
    try:
        stdout, stderr = proc.communicate(timeout=180)
    finally:
        emulator.kill()
        emulator.communicate()
    assert proc.returncode == 1, stderr
    stats = json.loads(stats_path.read_text())
    assert stats["exit_reason"] == reason and stats["estopped"] == estop and stats["parked"] != estop
    kind = reason.split(": ")[1]
    assert stats["feedback_faults"].get(kind, 0) >= 1 and stats["feedback"]["frames"] > 100
    assert kind in stderr and "feedback faults" in stdout
    t, lengths = read_actuator_log(out)
    assert t[-1] < 15.0  # stopped by the fault, not by --duration
    assert_within(SafetyModel.from_rig(load_stewart_rig("electric-6dof")), t, lengths)
