"""The pre-flight telemetry checks: right streams pass, each wrong sign, swap or unit is named.

Streams are synthetic (exact kinematics) or go through the real decoders (X-Plane DATA and RREF
packets, FlightGear net-FDM), and end to end through ``motionbase telemetry`` over loopback UDP.
"""

from __future__ import annotations

import math
import select
import socket
import subprocess
import sys
import threading

import numpy as np
import pytest

from motionbase.errors import ConfigError
from motionbase.live.sources import ReplaySource
from motionbase.live.telemetry.fgnetfdm import FGNetFDMDecoder, encode, record_from_motion
from motionbase.live.telemetry.sample import TelemetrySample
from motionbase.live.telemetry.xplane import (
    XPLANE_11_DATA,
    XPLANE_12_DATA,
    DataDecoder,
    RrefDecoder,
    encode_data,
    encode_rref,
)
from motionbase.live.telemetry_check import (
    CHECKS,
    FAILED,
    PASSED,
    PENDING,
    TelemetryChecker,
    check_at_rest,
    check_pitch_up,
    check_roll_right,
    check_takeoff_roll,
    check_yaw_right,
    parse_checks,
    watch,
)
from motionbase.motion import STANDARD_GRAVITY as G
from motionbase.motion import VehicleMotion

DEG = math.pi / 180.0
RATE = 60.0


def stream(t, f, w, att) -> list[TelemetrySample]:
    n = len(t)
    f, w, att = (np.broadcast_to(np.asarray(x, dtype=float), (n, 3)) for x in (f, w, att))
    return [
        TelemetrySample(t=float(t[k]), received_at=float(t[k]), sequence=k, specific_force=f[k].copy(),
                        angular_velocity=w[k].copy(), attitude=att[k].copy())
        for k in range(n)
    ]  # fmt: skip


def times(seconds: float) -> np.ndarray:
    return np.arange(0.0, seconds, 1.0 / RATE)


REST_F = [0.0, 0.0, -G]


# ----------------------------------------------------------------------------- at rest


def test_rest_passes_on_a_level_aircraft():
    r = check_at_rest(stream(times(1.5), REST_F, 0.0, [0.0, 0.3 * DEG, 1.0]))
    assert r.status == PASSED, r
    assert "f_z ≈ −g" in r.message


def test_rest_passes_on_a_nose_high_aircraft_whose_f_is_gravity():
    pitch = 10 * DEG  # a tail-dragger: f_x = g sin θ
    f = [G * math.sin(pitch), 0.0, -G * math.cos(pitch)]
    r = check_at_rest(stream(times(1.5), f, 0.0, [0.0, pitch, 0.0]))
    assert r.status == PASSED and "gravity at pitch +10.0°" in r.message, r


@pytest.mark.parametrize(
    "f, w, words",
    [
        ([0.0, 0.0, +G], 0.0, "f_z ≈ +g at rest (+9.81 m/s²): the vertical sign is inverted"),
        ([0.0, 0.0, -1.0], 0.0, "in g, not m/s²"),
        ([0.0, 0.0, -G / 0.3048], 0.0, "in ft/s², not m/s²"),
        ([0.0, 0.0, 0.0], 0.0, "acceleration without gravity, not specific force"),
        ([-G, 0.0, 0.0], 0.0, "f_x ≈ −g at rest: the surge (x) and vertical (z) channels look swapped"),
        ([0.0, G, 0.0], 0.0, "f_y ≈ +g at rest: the sway (y) and vertical (z) channels look swapped"),
        ([1.2, 0.0, -G], 0.0, "f_x = +1.20 m/s² at rest"),
        (REST_F, [0.0, 0.0, 5 * DEG], "r reads +5.0 °/s at rest"),
    ],
)
def test_rest_names_the_wrong_channel(f, w, words):
    r = check_at_rest(stream(times(1.5), f, w, 0.0))
    assert r.status == FAILED, r
    assert words in r.message, r.message


def test_rest_waits_while_the_aircraft_moves_or_for_enough_data():
    t = times(1.5)
    rolling = np.column_stack([0.1 * np.sin(3 * t), 0 * t, 0 * t])
    assert check_at_rest(stream(t, REST_F, 0.0, rolling)).status == PENDING
    bumpy = np.column_stack([0 * t, 0 * t, -G + 2.0 * np.sin(20 * t)])
    assert check_at_rest(stream(t, bumpy, 0.0, 0.0)).status == PENDING
    assert check_at_rest(stream(times(0.5), REST_F, 0.0, 0.0)).status == PENDING
    assert check_at_rest([]).status == PENDING


# ----------------------------------------------------------------------------- take-off roll


def test_takeoff_passes_on_forward_acceleration_and_names_an_inverted_surge():
    t = times(1.5)
    ok = check_takeoff_roll(stream(t, [2.0, 0.0, -G], 0.0, 0.0))
    assert ok.status == PASSED and "f_x = +2.00 m/s²" in ok.message, ok
    bad = check_takeoff_roll(stream(t, [-2.0, 0.0, -G], 0.0, 0.0))
    assert bad.status == FAILED
    assert "f_x < 0 on the take-off roll" in bad.message and "surge sign inverted" in bad.message
    assert "use RREF" in bad.message
    swapped = check_takeoff_roll(stream(t, [0.0, 2.0, -G], 0.0, 0.0))
    assert swapped.status == FAILED and "surge (x) and sway (y) channels look swapped" in swapped.message


def test_takeoff_waits_for_a_sustained_level_roll():
    t = times(1.5)
    assert check_takeoff_roll(stream(t, REST_F, 0.0, 0.0)).status == PENDING
    gusty = np.column_stack([2.0 * np.sin(5 * t), 0 * t, -G + 0 * t])  # not sustained
    assert check_takeoff_roll(stream(t, gusty, 0.0, 0.0)).status == PENDING
    climbing = np.column_stack([0 * t, 10 * DEG * t, 0 * t])  # the nose comes up: not a ground roll
    assert check_takeoff_roll(stream(t, [2.0, 0.0, -G], 0.0, climbing)).status == PENDING


# ----------------------------------------------------------------------------- rotations


def rotation(axis: int, degrees: float = 15.0, seconds: float = 3.0):
    """t, body rates and attitude of a smooth rotation about one axis from level, nose north-east."""
    t = times(seconds)
    x = np.clip((t - 0.5) / 2.0, 0.0, 1.0)
    angle = degrees * DEG * x * x * (3 - 2 * x)
    rate = degrees * DEG * 6 * x * (1 - x) / 2.0
    att = np.zeros((len(t), 3))
    att[:, 2] = 45 * DEG
    att[:, axis] += angle
    w = np.zeros((len(t), 3))
    if axis == 0:
        w[:, 0] = rate  # p = φ̇ at θ = 0, ψ̇ = 0
    elif axis == 1:
        w[:, 1] = rate  # q = θ̇ at φ = 0
    else:
        w[:, 2] = rate  # r = ψ̇ at level attitude
    return t, w, att


CHECK_OF = {0: check_roll_right, 1: check_pitch_up, 2: check_yaw_right}


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_positive_rotation_with_its_rate_passes(axis):
    t, w, att = rotation(axis)
    r = CHECK_OF[axis](stream(t, REST_F, w, att))
    assert r.status == PASSED, r
    assert f"{'pqr'[axis]} > 0" in r.message


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_each_wrong_rate_is_named(axis):
    t, w, att = rotation(axis)
    name = "pqr"[axis]
    other = 1 if axis == 0 else 0
    swapped = w.copy()
    swapped[:, [axis, other]] = swapped[:, [other, axis]]
    cases = {
        "sign is inverted": -w,
        "57× too large: rates in deg/s read as rad/s": w / DEG,
        "57× too small": w * DEG,
        f"look swapped: {'pqr'[other]} carries": swapped,
        "X-Plane 12 DATA read as 11, use ?version=12": swapped / DEG,
        "does not follow": 0.5 * w,
    }
    for words, rates in cases.items():
        r = CHECK_OF[axis](stream(t, REST_F, rates, att))
        assert r.status == FAILED, (words, r)
        assert words in r.message and r.message.startswith(name), (words, r.message)


def test_a_rotation_the_wrong_way_or_too_small_waits():
    t, w, att = rotation(0, degrees=-15.0)
    r = check_roll_right(stream(t, REST_F, w, att))
    assert r.status == PENDING and "saw a roll left" in r.message
    t, w, att = rotation(0, degrees=3.0)
    assert check_roll_right(stream(t, REST_F, w, att)).status == PENDING
    t, w, att = rotation(1)  # a pitch is not a roll
    assert check_roll_right(stream(t, REST_F, w, att)).status == PENDING


# ----------------------------------------------------------------------------- through the real decoders


def xplane_data_packets(version: int, t, w, att, load_g) -> list[bytes]:
    """What X-Plane sends as DATA: group 16 is (Q, P, R) rad/s up to 11 and (P, Q, R) deg/s from 12."""
    packets = []
    for k in range(len(t)):
        p, q, r = w[k]
        rates = (q, p, r) if version == 11 else (p / DEG, q / DEG, r / DEG)
        normal, axial, side = load_g[k]
        packets.append(
            encode_data(
                {
                    1: (0.0, t[k], t[k], 0.0, 0.0, 0.0, 0.0, 0.0),
                    4: (0.2, 0.0, 0.0, 0.0, normal, axial, side, 0.0),
                    16: (*rates, 0.0, 0.0, 0.0, 0.0, 0.0),
                    17: (att[k, 1] / DEG, att[k, 0] / DEG, att[k, 2] / DEG, 0.0, 0.0, 0.0, 0.0, 0.0),
                }
            )
        )
    return packets


def decoded(decoder, packets, t) -> list[TelemetrySample]:
    out = [decoder(p, float(tk)) for p, tk in zip(packets, t)]
    assert all(isinstance(s, TelemetrySample) for s in out)
    return out


def test_xplane_12_data_read_with_the_11_layout_is_named():
    t, w, att = rotation(0)
    load = np.tile([1.0, 0.0, 0.0], (len(t), 1))
    packets = xplane_data_packets(12, t, w, att, load)
    right = check_roll_right(decoded(DataDecoder(XPLANE_12_DATA), packets, t))
    assert right.status == PASSED, right
    # R's decoder detects the mismatch itself and refuses the stream; without that check the data reaches us.
    wrong = check_roll_right(decoded(DataDecoder(XPLANE_11_DATA, check_layout=False), packets, t))
    assert wrong.status == FAILED
    assert "p and q look swapped" in wrong.message and "X-Plane 12 DATA read as 11, use ?version=12" in wrong.message
    packets_11 = xplane_data_packets(11, t, w, att, load)
    assert check_roll_right(decoded(DataDecoder(XPLANE_11_DATA), packets_11, t)).status == PASSED
    wrong_11 = check_roll_right(decoded(DataDecoder(XPLANE_12_DATA, check_layout=False), packets_11, t))
    assert wrong_11.status == FAILED and "X-Plane 11 DATA read as 12" in wrong_11.message


def test_a_positive_data_axial_load_on_the_take_off_roll_is_named():
    """DATA group 4's axial sign is contested (protocol review 2.3): if it reads + on the roll, the check says so."""
    t = times(1.5)
    att = np.zeros((len(t), 3))
    for axial, status in ((-0.2, PASSED), (+0.2, FAILED)):
        load = np.tile([1.0, axial, 0.0], (len(t), 1))
        packets = xplane_data_packets(11, t, np.zeros((len(t), 3)), att, load)
        r = check_takeoff_roll(decoded(DataDecoder(XPLANE_11_DATA), packets, t))
        assert r.status == status, r
        if status == FAILED:
            assert "surge sign inverted" in r.message


def test_rref_signs_pass_rest_and_take_off():
    """RREF's established signs: g_nrml = +1 at rest, g_axil < 0 on a take-off roll."""
    dec = RrefDecoder()
    t = times(3.0)
    samples = []
    for k, tk in enumerate(t):
        axial = 0.0 if tk < 1.5 else -0.25
        values = [axial, 0.0, 1.0, 0, 0, 0, 0, 0, 0, 0.0, 0.5, 90.0, 0.0, tk]
        s = dec(encode_rref([(i + 1, v) for i, v in enumerate(values)]), float(tk))
        assert isinstance(s, TelemetrySample)
        samples.append(s)
    assert check_at_rest(samples[: int(1.4 * RATE)]).status == PASSED
    r = check_takeoff_roll(samples[-int(1.2 * RATE) :])
    assert r.status == PASSED and r.message.startswith("f_x = +2.45"), r


def test_a_jsbsim_takeoff_through_the_net_fdm_decoder_passes_rest_takeoff_and_pitch():
    from motionbase.vehicle import load_vehicle_motion

    m = load_vehicle_motion("jsbsim:b737-takeoff", 50.0, 36.0)
    decoder = FGNetFDMDecoder(time_resolution_s=0.001)
    checker = TelemetryChecker(("rest", "takeoff", "pitch"))
    for k in range(len(m)):
        record = record_from_motion(
            m.specific_force[k], m.angular_velocity[k], m.attitude[k], cur_time=round(m.t[k] * 1000)
        )
        checker.add(decoder(encode(record), float(m.t[k])))
    assert checker.all_passed, checker.report_lines()


# ----------------------------------------------------------------------------- the checker


def test_checker_keeps_the_first_verdict_and_reports_one_line_per_check():
    checker = TelemetryChecker(("rest", "takeoff", "roll"))
    t = times(4.0)
    f = np.tile(REST_F, (len(t), 1))
    f[t >= 2.0, 0] = 2.0
    for s in stream(t, f, 0.0, 0.0):
        checker.add(s)
    assert checker.results["rest"].status == PASSED
    assert checker.results["takeoff"].status == PASSED
    assert checker.results["roll"].status == PENDING
    assert not checker.done and not checker.all_passed
    later = stream(t + 10.0, [0.0, 0.0, +G], 0.0, 0.0)  # a later contradiction does not undo a pass
    for s in later:
        checker.add(s)
    assert checker.results["rest"].status == PASSED
    lines = checker.report_lines()
    assert [line.split()[0] for line in lines] == ["PASS", "PASS", "----"]
    assert lines[2].startswith("----  roll right: not observed")


def test_checker_drops_old_samples_and_restarts_on_a_clock_jump_back():
    checker = TelemetryChecker(("rest",))
    for s in stream(times(0.8), REST_F, 0.0, 0.0):
        checker.add(s)
    for s in stream(times(0.8), [0.0, 0.0, G], 0.0, 0.0)[:3]:  # duplicates and a small step back: ignored
        checker.add(s)
    assert checker.results["rest"].status == PENDING
    for s in stream(times(30.0), REST_F, 0.0, 0.0):
        checker.add(s)
    assert checker.results["rest"].status == PASSED
    assert len(checker._buffer) <= int((CHECKS["rest"].window_s + 0.6) * RATE) + 1


def test_non_finite_samples_are_ignored():
    samples = stream(times(1.5), REST_F, 0.0, 0.0)
    broken = stream(times(1.5) + 0.001, [math.nan, 0.0, -G], 0.0, 0.0)
    mixed = sorted(samples + broken, key=lambda s: s.t)
    assert check_at_rest(mixed).status == PASSED
    checker = TelemetryChecker(("rest",))
    checker.add(stream([math.nan], REST_F, 0.0, 0.0)[0])
    assert checker.samples == 0


def test_parse_checks():
    assert parse_checks("rest, takeoff,roll,rest") == ("rest", "takeoff", "roll")
    assert parse_checks(["yaw"]) == ("yaw",)
    with pytest.raises(
        ConfigError, match=r"^checks: unknown check 'bank'; choose from rest, takeoff, pitch, roll, yaw"
    ):
        parse_checks("rest,bank")
    with pytest.raises(ConfigError, match=r"^checks: "):
        parse_checks("")


def test_watch_polls_a_replayed_takeoff_until_the_checks_are_done():
    from motionbase.vehicle import load_vehicle_motion

    motion = load_vehicle_motion("jsbsim:b737-takeoff", 50.0, 36.0)
    checker = TelemetryChecker(("rest", "takeoff", "pitch"))
    updates = []
    state = watch(ReplaySource(motion, speed=40.0), checker, stop_when_done=True, on_update=updates.append,
                  update_interval_s=0.05)  # fmt: skip
    assert checker.all_passed, checker.report_lines()
    assert state.samples > 100 and updates and updates[-1] is state
    assert state.latest is not None and state.source_stats["accepted"] == state.samples
    with pytest.raises(ConfigError, match=r"^duration_s: "):
        watch(ReplaySource(motion), checker, duration_s=0.0)


# ----------------------------------------------------------------------------- the command, over loopback UDP


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _takeoff(negate_fx: bool) -> VehicleMotion:
    """b737-takeoff from 1.5 s (1.5 s still at rest, then the roll), f_x negated if asked."""
    from motionbase.vehicle import load_vehicle_motion

    m = load_vehicle_motion("jsbsim:b737-takeoff", 50.0, 10.0)
    k = int(np.searchsorted(m.t, 1.5))
    f = m.specific_force[k:].copy()
    if negate_fx:
        f[:, 0] *= -1.0
    return VehicleMotion(m.t[k:], f, m.angular_velocity[k:], m.angular_acceleration[k:], m.attitude[k:])


def _telemetry_command_against_a_stream(motion: VehicleMotion, *extra: str):
    from motionbase.live.stream import stream_fgnetfdm

    port = _free_port()
    cmd = [sys.executable, "-m", "motionbase.cli", "telemetry", f"fgnetfdm://127.0.0.1:{port}", "--duration", "8"]
    proc = subprocess.Popen([*cmd, *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([proc.stderr], [], [], 120)
        assert ready, "the command never started listening"
        first = proc.stderr.readline()
        assert first.startswith(f"watching fgnetfdm://127.0.0.1:{port}"), first
        sender = threading.Thread(target=stream_fgnetfdm, args=(motion, ("127.0.0.1", port)), daemon=True)
        sender.start()
        out, err = proc.communicate(timeout=120)
        sender.join(timeout=30)
    finally:
        proc.kill()
    return proc.returncode, out, err


@pytest.mark.slow
def test_telemetry_command_passes_a_jsbsim_takeoff_over_udp():
    code, out, err = _telemetry_command_against_a_stream(_takeoff(False))
    lines = out.strip().splitlines()
    assert lines[0].startswith("PASS  at rest: f = ("), out + err
    assert lines[1].startswith("PASS  take-off roll: f_x = +"), out + err
    assert lines[2].startswith("----  roll right: not observed"), out + err
    assert code == 1  # the roll was never flown
    assert "Traceback" not in err


@pytest.mark.slow
def test_telemetry_command_names_the_surge_channel_when_f_x_is_negated():
    code, out, err = _telemetry_command_against_a_stream(_takeoff(True), "--checks", "rest,takeoff")
    lines = out.strip().splitlines()
    assert len(lines) == 2, out + err
    assert lines[0].startswith("PASS  at rest"), out
    assert lines[1].startswith("FAIL  take-off roll: f_x < 0 on the take-off roll"), out
    assert "surge sign inverted" in lines[1]
    assert code == 1


@pytest.mark.slow
def test_telemetry_command_refuses_bad_options_in_one_line():
    for args, words in (
        (["--checks", "rest,bank"], "error: --checks: unknown check 'bank'"),
        (["--accept-from", "1.2.3.4:abc"], "error: --accept-from: port in '1.2.3.4:abc'"),
        (["--duration", "0"], "error: --duration: must be a positive number"),
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "motionbase.cli", "telemetry", f"fgnetfdm://127.0.0.1:{_free_port()}", *args],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.strip().splitlines() == [proc.stderr.strip()], proc.stderr
        assert proc.stderr.startswith(words), proc.stderr


@pytest.mark.slow
def test_telemetry_command_shows_the_live_table_on_a_terminal():
    """On a real pseudo-terminal the command draws the rich live table, then prints the report."""
    import os

    master, slave = os.openpty()
    env = dict(os.environ, COLUMNS="120", LINES="50", TERM="xterm")
    cmd = [sys.executable, "-m", "motionbase.cli", "telemetry", "jsbsim:b737-takeoff", "--duration", "2.5"]
    proc = subprocess.Popen([*cmd, "--checks", "rest"], stdin=slave, stdout=slave, stderr=subprocess.PIPE, env=env)
    os.close(slave)
    shown = b""
    try:
        while True:
            ready, _, _ = select.select([master], [], [], 60)
            if not ready:
                break
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the command closed the terminal
                break
            if not chunk:
                break
            shown += chunk
        proc.wait(timeout=60)
    finally:
        proc.kill()
        os.close(master)
    text = shown.decode(errors="replace")
    for words in ("f_z", "m/s²", "°/s", "sample rate", "packets", "received=", "checks (perform them"):
        assert words in text, words
    assert "PASS  at rest: f = (" in text
    assert proc.returncode == 0
