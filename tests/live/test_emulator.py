"""The rig emulator: its actuators obey the rig's limits, it parses what the real sinks send over real
UDP and a real pty, the rotary rig moves as paper 001's plant does, and its faults are the monitor's faults.

Most tests run a hardware-in-the-loop tick by hand, with the time given by the test: the real sink
writes, the emulator steps, the monitor polls and checks — real sockets and ptys, no wall clock in
any assertion.  One test steps the emulator in real time in a thread, and one runs the command.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from motionbase.errors import ConfigError
from motionbase.live import feedback as fb
from motionbase.live import safety as sf
from motionbase.live.emulator import (
    EmulatedRig,
    Fault,
    RigEmulator,
    StewartActuators,
    parse_fault,
    parse_listen,
)
from motionbase.live.frames import ActuatorRange
from motionbase.live.sinks import open_sinks
from motionbase.platform.loader import load_stewart_rig
from motionbase.rotary import plant as rp
from motionbase.rotary.rig import load_rotary_rig

SMC3 = "[A<Axis1a>][B<Axis2a>][C<Axis3a>]"  # the SMC3 README's SimTools string


@pytest.fixture(scope="module")
def stewart():
    return load_stewart_rig("electric-6dof")


@pytest.fixture(scope="module")
def rotary():
    return load_rotary_rig("rotary-3dof")


# ----------------------------------------------------------------------------- options


def test_parse_fault():
    assert parse_fault("stuck:3@2.5") == Fault("stuck", 2.5, 2)
    assert parse_fault("silent@0") == Fault("silent", 0.0)
    assert parse_fault("offset:2:-0.05@1") == Fault("offset", 1.0, 1, -0.05)
    assert parse_fault("corrupt@4") == Fault("corrupt", 4.0)
    for bad in ("stuck@2", "stuck:0@1", "stuck:7@1", "offset:1@2", "silent:1@2", "jam:1@2", "stuck:1@-1", "x"):
        with pytest.raises(ConfigError, match="^fault:"):
            parse_fault(bad, 6)


def test_parse_listen_keeps_a_pasted_template():
    kind, host, port, options = parse_listen("udp://127.0.0.1:0?format=#<Axis1a>+%20<Axis2a>&bits=10")
    assert (kind, host, port) == ("udp", "127.0.0.1", 0)
    assert options == {"format": "#<Axis1a>+%20<Axis2a>", "bits": "10"}
    assert parse_listen("pty://?preset=smc3&axes=4-6&baud=500000")[::3] == ("pty", {"preset": "smc3", "axes": "4-6"})
    for bad in ("tcp://127.0.0.1:5", "udp://127.0.0.1:x", "udp://127.0.0.1:5?colour=red", "ptyx://"):
        with pytest.raises(ConfigError, match="^listen:"):
            parse_listen(bad)


# ----------------------------------------------------------------------------- the actuators alone


def test_stewart_actuators_obey_the_rigs_limits_and_land_without_overshoot(stewart):
    lim = stewart.limits
    act = StewartActuators(stewart)
    rng = np.random.default_rng(1)
    top = 1023
    v_prev = act.velocities
    for target_counts in rng.integers(0, top + 1, size=(6, 6)):
        act.command(np.arange(6), target_counts, 10)
        target = act.target.copy()
        start = act.positions
        for _ in range(1500):
            h = float(rng.uniform(0.0005, 0.003))
            act.advance(h)
            v = act.velocities
            assert np.all(np.abs(v) <= lim.max_velocity * (1 + 1e-12))
            assert np.all(np.abs(v - v_prev) <= lim.max_acceleration * h * (1 + 1e-9))
            x = act.positions
            lo, hi = np.minimum(start, target), np.maximum(start, target)
            assert np.all((x >= lo - 1e-12) & (x <= hi + 1e-12))  # never past the target (it started at rest)
            v_prev = v
        # Rest to rest over d takes d/v + v/a (or 2 sqrt(d/a)): 1500 steps of >= 0.5 ms is enough for 0.6 m.
        np.testing.assert_allclose(act.positions, target, atol=1e-12)
        np.testing.assert_array_equal(act.velocities, 0.0)
    assert act.endstop_hits == 0


def test_a_servo_bandwidth_makes_the_last_approach_first_order(stewart):
    """Near the target ``v = ω e``: the error shrinks by exactly ``1 − ω h`` per step."""
    act = StewartActuators(stewart, initial=np.full(6, 1.5), bandwidth_hz=2.0)
    act.command(np.arange(6), np.full(6, 1023), 10)  # to max_length
    h, omega = 0.001, 2 * np.pi * 2.0
    while np.any(act.target - act.positions > 0.03):  # the far part, limited by v_max and a_max
        act.advance(h)
    for _ in range(50):  # settle onto v = ω e (needs ω v = 7.5 m/s², within a_max)
        act.advance(h)
    e0 = act.target - act.positions
    for _ in range(100):
        act.advance(h)
    np.testing.assert_allclose(act.target - act.positions, e0 * (1 - omega * h) ** 100, rtol=1e-9)
    assert np.all(e0 > 0.005)


def test_rotary_emulator_moves_like_the_plant(rotary):
    """The same PWM bytes, held the same way, give the same states as rotary.plant.simulate."""
    rig = EmulatedRig(rotary, quantize=False)
    rng = np.random.default_rng(2)
    h, hold = 0.001, 70  # the PID's 0.07 s sample, steps of 1 ms
    pwm = np.repeat(rng.integers(60, 200, size=(30, 3)), hold, axis=0)
    got = []
    for k in range(pwm.shape[0]):
        if k % hold == 0:
            rig.command(k * h, np.arange(3), pwm[k], 8)
        rig.advance(k * h, h)
        got.append(rig.reported())
    plant = rp.plant_from_rig(rotary)
    _, _, states = rp.simulate(plant, rp.initial_state(plant), pwm, h)
    np.testing.assert_allclose(np.array(got), states[:, list(rp.ANGLES)], rtol=0, atol=1e-12)
    assert np.ptp(states[:, 0]) > np.radians(2)  # it really moved


# ----------------------------------------------------------------------------- hardware in the loop, by hand


def _safety_run(model, command, t_end, h):
    """Safe setpoints of the real safety stage for ``command(t)`` (telemetry good throughout)."""
    state = sf.initial_state(model)
    out = []
    for k in range(int(round(t_end / h))):
        state, safe, _ = sf.step(model, state, command(k * h), h)
        out.append(safe)
    return np.array(out)


def _hil(sink, emulator, monitor, safe, h, t0=0.0):
    """Tick by tick: the sink writes, the emulator steps, the monitor polls and checks.  Returns the
    (t, fault) of the first fault (or None, None), and the measured values of each tick."""
    measured = []
    for k, s in enumerate(safe):
        t = t0 + k * h
        sink.write(t, s)
        emulator.step(t)
        m = monitor.poll(t)
        measured.append(np.full(len(s), np.nan) if m is None else m)
        fault = monitor.check(t, s, h)
        if fault is not None:
            return (t, fault), np.array(measured)
    return (None, None), np.array(measured)


def _stewart_command(stewart):
    neutral = stewart.neutral_lengths

    def command(t):
        return neutral + 0.08 * np.sin(2 * np.pi * 0.7 * t + np.arange(6))

    return command


@pytest.fixture
def udp_hil(stewart):
    """A real UdpSink (SMC3 frames on two boards), the emulator listening on both, the monitor on UDP."""
    monitor = fb.FeedbackMonitor.for_rig("udp://127.0.0.1:0", stewart, timeout_s=0.1)
    made = []

    def build(faults=()):
        em = RigEmulator(
            stewart,
            [f"udp://127.0.0.1:0?format={SMC3}&bits=10", "udp://127.0.0.1:0?preset=smc3&axes=4-6"],
            [f"udp://127.0.0.1:{monitor.address[1]}"],
            feedback_rate_hz=250.0,
            faults=faults,
        )
        a, b = (addr.removeprefix("udp://") for addr in em.addresses)
        sink = open_sinks(
            [f"udp://{a}?format={SMC3}&bits=10", f"udp://{b}?preset=smc3&axes=4-6"], ActuatorRange.from_rig(stewart)
        )
        sink.open()
        made.append((em, sink))
        return em, sink, monitor

    yield build
    for em, sink in made:
        sink.close()
        em.close()
    monitor.close()


def test_healthy_run_over_udp_follows_and_raises_nothing(stewart, udp_hil):
    em, sink, monitor = udp_hil()
    h = 0.002
    model = sf.SafetyModel.from_rig(stewart)
    safe = _safety_run(model, _stewart_command(stewart), 8.0, h)
    (t, fault), measured = _hil(sink, em, monitor, safe, h)
    assert fault is None
    s = em.stats()
    assert s["frames_parsed"] == 2 * len(safe) and s["garbage_bytes"] == 0
    assert [x["axes"] for x in s["listeners"]] == [[1, 2, 3], [4, 5, 6]]
    got = monitor.stats()
    assert got["frames"] + got["discarded_at_start"] == s["feedback_sent"] >= 0.99 * 8.0 * 250
    assert got["discarded_at_start"] == 1  # the frame sent before the first poll
    # The emulated rig follows: a stop-at-the-target tracker lags a command moving at v by v²/(2 a_max),
    # plus the feedback's age (a tick) and the 10-bit quantisation (0.6 mm).
    v = 0.08 * 2 * np.pi * 0.7
    bound = v**2 / (2 * stewart.limits.max_acceleration[0]) + 2 * v * h + 0.0006
    late = slice(len(safe) // 2, None)
    assert 0.001 < np.nanmax(np.abs(measured[late] - safe[late])) < bound
    assert max(monitor.stats()["max_tracking_error"]) < bound


@pytest.mark.parametrize(
    "fault, expected, bound",
    [
        ("stuck:3@4", "actuator 3 stuck", 0.5 + 0.01),  # stuck_s
        ("silent@4", fb.FEEDBACK_LOST, 0.1 + 0.01),  # timeout_s
        ("corrupt@4", fb.FEEDBACK_LOST, 0.1 + 0.01),
        ("offset:5:0.1@4", fb.TRACKING_ERROR, 0.02),  # confirm_frames at 250 Hz
    ],
)
def test_each_emulated_fault_is_the_monitors_fault(stewart, udp_hil, fault, expected, bound):
    """A swing of ±12 mm at 2 Hz: 24 mm of travel in any 0.5 s (> stuck_command, 18 mm), and a stuck
    actuator is never max_error (30 mm) from its command, so it is the stuck rule that fires."""
    em, sink, monitor = udp_hil([fault])
    h = 0.002
    neutral = stewart.neutral_lengths
    model = sf.SafetyModel.from_rig(stewart)
    assert model.start_time + model.ramp_time < 3.5  # live motion well before the fault

    def command(t):
        return neutral + 0.012 * np.sin(2 * np.pi * 2.0 * t) * np.ones(6)

    safe = _safety_run(model, command, 8.0, h)
    (t, got), _ = _hil(sink, em, monitor, safe, h)
    assert got == expected
    assert 4.0 < t <= 4.0 + bound
    if fault.startswith("corrupt"):
        assert monitor.stats()["malformed"] > 0


def test_two_smc3_boards_on_real_ptys_with_feedback_on_the_line(stewart):
    """Two serial sinks (SMC3, the pasted SimTools string and the preset) write to two ptys; the feedback
    comes back on the first pty's line and the monitor reads it there, from its own file descriptor."""
    em = RigEmulator(stewart, [f"pty://?format={SMC3}&bits=10", "pty://?preset=smc3&axes=4-6"], ["serial"])
    p1, p2 = em.addresses
    assert p1.startswith("/dev/") and p2.startswith("/dev/")
    sink = open_sinks(
        [
            f"serial://{p1}?format={SMC3}&bits=10&baud=500000",
            f"serial://{p2}?preset=smc3&axes=4-6&startup_delay=0",
        ],
        ActuatorRange.from_rig(stewart),
    )
    monitor = fb.FeedbackMonitor.for_rig(f"serial://{p1}?baud=500000", stewart)
    try:
        sink.open()
        h = 0.002
        safe = _safety_run(sf.SafetyModel.from_rig(stewart), _stewart_command(stewart), 5.0, h)
        (t, fault), measured = _hil(sink, em, monitor, safe, h)
        assert fault is None
        s = em.stats()
        assert s["frames_parsed"] == 2 * len(safe) and s["garbage_bytes"] == 0
        assert monitor.stats()["frames"] >= 0.99 * s["feedback_sent"] and monitor.stats()["crc_errors"] == 0
        late = slice(len(safe) // 2, None)
        v = 0.08 * 2 * np.pi * 0.7  # the lag bound of test_healthy_run_over_udp_follows_and_raises_nothing
        assert np.nanmax(np.abs(measured[late] - safe[late])) < v**2 / 20.0 + 2 * v * h + 0.0006
    finally:
        sink.close()
        monitor.close()
        em.close()


def test_rotary_emulator_over_udp_moves_like_the_plant(rotary):
    """PWM bytes from a real UDP sink (one byte per axis) drive the emulated plant as simulate() does."""
    em = RigEmulator(rotary, "udp://127.0.0.1:0", quantize=False)
    sink = open_sinks([em.addresses[0]], ActuatorRange(np.zeros(3), np.full(3, 255.0)))
    try:
        sink.open()
        rng = np.random.default_rng(3)
        h = 0.001
        pwm = np.repeat(rng.integers(40, 220, size=(20, 3)), 70, axis=0).astype(float)
        got = []
        for k, u in enumerate(pwm):
            sink.write(k * h, u)
            em.step(k * h)
            got.append(em.rig.reported())
        plant = rp.plant_from_rig(rotary)
        _, _, states = rp.simulate(plant, rp.initial_state(plant), pwm, h)
        np.testing.assert_allclose(np.array(got), states[:, list(rp.ANGLES)], rtol=0, atol=1e-12)
        assert em.stats()["frames_parsed"] == len(pwm)
    finally:
        sink.close()
        em.close()


# ----------------------------------------------------------------------------- in real time


def test_real_time_emulator_obeys_the_limits_whatever_it_is_sent(stewart):
    """Commands that jump (a square wave over 0.4 m) from a real sink; the emulator, stepping at 1 kHz in
    its own thread, moves within v_max and a_max, and its feedback arrives."""
    monitor = fb.FeedbackMonitor.for_rig("udp://127.0.0.1:0", stewart)
    em = RigEmulator(
        stewart,
        "udp://127.0.0.1:0?format=<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><10><13>&bits=16",
        [f"udp://127.0.0.1:{monitor.address[1]}"],
        trace=True,
    )
    sink = open_sinks(
        [em.addresses[0] + "?format=<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><10><13>&bits=16"],
        ActuatorRange.from_rig(stewart),
    )
    thread = threading.Thread(target=em.run, args=(2.5,))
    try:
        sink.open()
        thread.start()
        t0 = time.perf_counter()
        while (t := time.perf_counter() - t0) < 2.0:
            sink.write(t, np.full(6, 1.45 if int(t / 0.5) % 2 == 0 else 1.85))
            monitor.poll(t)
            time.sleep(0.002)
        thread.join()
        lim = stewart.limits
        times = np.array([row[0] for row in em.trace])
        v = np.array([row[2] for row in em.trace])
        assert len(times) > 100 and np.ptp(np.array([row[1] for row in em.trace])) > 0.3
        assert np.all(np.abs(v) <= lim.max_velocity * (1 + 1e-12))
        h = np.minimum(np.diff(times), 0.05)[:, None]  # each step integrates at most MAX_STEP_S
        assert np.all(np.abs(np.diff(v, axis=0)) <= lim.max_acceleration * h * (1 + 1e-9))
        assert monitor.stats()["frames"] > 50 and monitor.measured is not None
    finally:
        thread.join()
        sink.close()
        em.close()
        monitor.close()


@pytest.mark.slow
def test_the_command_prints_ready_then_its_counters_on_ctrl_c(stewart):
    monitor = fb.FeedbackMonitor.for_rig("udp://127.0.0.1:0", stewart)
    cmd = [
        sys.executable,
        "-c",
        "from motionbase.cli import main; main()",
        "rig-emulator",
        "--rig",
        "electric-6dof",
        "--listen",
        "udp://127.0.0.1:0?preset=smc3",
        "--listen",
        "udp://127.0.0.1:0?preset=smc3&axes=4-6",
        "--feedback-to",
        f"udp://127.0.0.1:{monitor.address[1]}",
        "--rate",
        "100",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready = proc.stdout.readline()
        assert ready.startswith("ready: udp://127.0.0.1:"), ready + proc.stderr.read()
        a, b = ready.split()[1:3]
        sink = open_sinks([f"{a}?preset=smc3", f"{b}?preset=smc3&axes=4-6"], ActuatorRange.from_rig(stewart))
        sink.open()
        raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        raw.sendto(b"garbage!", (a.removeprefix("udp://").split(":")[0], int(a.rsplit(":", 1)[1])))
        for k in range(50):
            sink.write(k * 0.01, stewart.neutral_lengths)
            time.sleep(0.01)
        deadline = time.monotonic() + 5
        while monitor.stats()["frames"] < 20 and time.monotonic() < deadline:
            monitor.poll(time.monotonic())
            time.sleep(0.01)
        sink.close()
        raw.close()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
        monitor.close()
    assert proc.returncode == 0, err
    assert "frames parsed 100; garbage bytes 8;" in out, out
    assert monitor.stats()["frames"] >= 20
    assert "Traceback" not in err


@pytest.mark.slow
def test_the_command_refuses_a_bad_fault_in_one_line():
    cmd = [sys.executable, "-c", "from motionbase.cli import main; main()", "rig-emulator", "--pty", "--fault", "x@1"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env={**os.environ, "COLUMNS": "200"})
    assert done.returncode == 2
    assert done.stderr.strip().startswith("error: --fault:"), done.stderr


# ----------------------------------------------------------------------------- drive against the emulator

MB = [sys.executable, "-c", "from motionbase.cli import main; main()"]


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    """A 30 s vehicle-motion log that moves every actuator: surge, sway and heave, a roll and a pitch swing."""
    t = np.arange(0.0, 30.0, 0.01)
    w = 2 * np.pi
    cols = {
        "t": t,
        "f_x": 4.0 * np.sin(w * 0.5 * t),
        "f_y": 2.0 * np.sin(w * 0.4 * t),
        "f_z": -9.80665 + 2.0 * np.sin(w * 0.6 * t),
        "p": 0.3 * w * 0.25 * np.cos(w * 0.25 * t),
        "q": 0.15 * w * 0.2 * np.cos(w * 0.2 * t),
        "r": 0.0 * t,
        "roll": 0.3 * np.sin(w * 0.25 * t),
        "pitch": 0.15 * np.sin(w * 0.2 * t),
        "yaw": 0.0 * t,
    }
    path = tmp_path_factory.mktemp("flight") / "flight.csv"
    rows = np.column_stack(list(cols.values()))
    np.savetxt(path, rows, delimiter=",", header=",".join(cols), comments="", fmt="%.17g")
    return path


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Emulator:
    """``motionbase rig-emulator`` in its own process: its ready line's addresses, its counters at the end."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen(
            [*MB, "rig-emulator", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        line = self.proc.stdout.readline()
        if not line.startswith("ready: "):
            self.proc.kill()
            raise AssertionError(line + self.proc.stderr.read())
        self.addresses = line.split("(feedback")[0].split()[1:]

    def finish(self) -> str:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        out, err = self.proc.communicate(timeout=60)
        assert self.proc.returncode == 0 and "Traceback" not in err, err
        return out

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


def _drive(tmp_path, *args: str) -> tuple[dict, subprocess.CompletedProcess]:
    stats = tmp_path / "stats.json"
    done = subprocess.run(
        [*MB, "drive", "--source", f"replay:{args[0]}", *args[1:], "--stats", str(stats)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert stats.exists(), done.stdout + done.stderr
    import json

    return json.loads(stats.read_text()), done


def _healthy(data: dict, done: subprocess.CompletedProcess) -> None:
    assert done.returncode == 0, done.stdout + done.stderr
    assert data["exit_reason"] == "duration reached" and data["parked"] and not data["estopped"]
    assert data["feedback_faults"] == {} and data["feedback"]["faults"] == {}
    assert data["feedback"]["frames"] > 100
    assert data["feedback"]["crc_errors"] == 0 and data["feedback"]["malformed"] == 0


@pytest.mark.slow
def test_drive_two_smc3_boards_over_udp_against_the_emulator(stewart, flight, tmp_path):
    """The SimTools string pasted on one board, the SMC3 preset on actuators 4-6 of the other; the emulator
    parses both, moves the rig within its limits and reports it back; drive sees no fault."""
    port = _free_udp_port()
    em = _Emulator(
        "--listen",
        f"udp://127.0.0.1:0?format={SMC3}&bits=10",
        "--listen",
        "udp://127.0.0.1:0?preset=smc3&axes=4-6",
        "--feedback-to",
        f"udp://127.0.0.1:{port}",
    )
    try:
        a, b = em.addresses
        log = tmp_path / "drive.csv"
        data, done = _drive(
            tmp_path,
            flight,
            *("--sink", f"{a}?format={SMC3}&bits=10", "--sink", f"{b}?preset=smc3&axes=4-6"),
            *("--sink", f"file:{log}", "--feedback", f"udp://127.0.0.1:{port}", "--duration", "6"),
        )
        counters = em.finish()
    finally:
        em.kill()
    _healthy(data, done)
    frames = data["sinks"]["sinks"][0]["frames_written"] + data["sinks"]["sinks"][1]["frames_written"]
    assert f"frames parsed {frames}; garbage bytes 0;" in counters
    lengths = np.loadtxt(log, delimiter=",", skiprows=2)[:, 1:7]  # the header line, the CSV header
    assert np.all(np.ptp(lengths, axis=0) > 0.02)  # every actuator moved (park, neutral, the flight)
    assert max(data["feedback"]["max_tracking_error"]) < 0.03


@pytest.mark.slow
def test_drive_over_ptys_with_the_feedback_on_the_serial_line(flight, tmp_path):
    em = _Emulator("--listen", f"pty://?format={SMC3}&bits=10", "--listen", "pty://?preset=smc3&axes=4-6")
    try:
        p1, p2 = em.addresses
        data, done = _drive(
            tmp_path,
            flight,
            *("--sink", f"serial://{p1}?format={SMC3}&bits=10&baud=500000"),
            *("--sink", f"serial://{p2}?preset=smc3&axes=4-6&startup_delay=0"),
            *("--feedback", f"serial://{p1}?baud=500000", "--duration", "6"),
        )
        counters = em.finish()
    finally:
        em.kill()
    _healthy(data, done)
    assert data["feedback"]["serial_bytes"] > 0 and data["feedback"]["garbage_bytes"] == 0
    assert "garbage bytes 0;" in counters


@pytest.mark.slow
def test_drive_the_rotary_rig_closing_its_pid_on_the_emulated_plant(flight, tmp_path):
    """drive --rig rotary-3dof sends PWM bytes; the emulator runs paper 001's plant and reports the ADC angles,
    which drive's PID closes its loop on (--feedback in place of --plant sim)."""
    port = _free_udp_port()
    em = _Emulator("--rig", "rotary-3dof", "--listen", "udp://127.0.0.1:0", "--feedback-to", f"udp://127.0.0.1:{port}")
    try:
        log = tmp_path / "rotary.csv"
        data, done = _drive(
            tmp_path,
            flight,
            *("--rig", "rotary-3dof", "--sink", em.addresses[0], "--sink", f"file:{log}"),
            *("--feedback", f"udp://127.0.0.1:{port}", "--duration", "8"),
        )
        em.finish()
    finally:
        em.kill()
    _healthy(data, done)
    with open(log) as f:
        header = next(line for line in f if not line.startswith("#")).strip().split(",")
    rows = np.loadtxt(log, delimiter=",", skiprows=2)  # the "# motionbase drive log" line, the header
    roll_cmd, roll = rows[:, header.index("roll_cmd")], rows[:, header.index("roll")]  # rad: safe, measured
    assert np.nanmax(np.abs(roll)) > np.radians(3)  # the emulated rig rolled with the aircraft
    assert np.nanmax(np.abs(roll - roll_cmd)) < np.radians(9)


@pytest.mark.slow
def test_drive_estops_when_the_emulator_jams_an_actuator(flight, tmp_path):
    port = _free_udp_port()
    em = _Emulator(
        "--listen",
        f"udp://127.0.0.1:0?format={SMC3}&bits=10",
        "--listen",
        "udp://127.0.0.1:0?preset=smc3&axes=4-6",
        "--feedback-to",
        f"udp://127.0.0.1:{port}",
        "--fault",
        "stuck:2@3",
    )
    try:
        a, b = em.addresses
        data, done = _drive(
            tmp_path,
            flight,
            *("--sink", f"{a}?format={SMC3}&bits=10", "--sink", f"{b}?preset=smc3&axes=4-6"),
            *("--feedback", f"udp://127.0.0.1:{port}", "--duration", "10"),
        )
        counters = em.finish()
    finally:
        em.kill()
    assert "faults stuck:2@3" in counters
    assert done.returncode != 0
    # Jammed in the middle of a move, the actuator is caught by whichever rule is faster: the stuck rule
    # needs stuck_s without motion, the tracking error only the error (the soft start moves 0.3 m).
    ((fault, count),) = data["feedback_faults"].items()
    assert fault in ("actuator 2 stuck", "tracking error") and count == 1
    assert data["estopped"] and data["exit_reason"] == f"feedback: {fault}: e-stop"
    assert fault in done.stdout + done.stderr
    assert data["feedback"]["first_fault_at"] - data["clock_start_s"] > 3.0
