"""Position feedback: the wire format (round trip, every corruption rejected, never raising) and the
monitor's counters and faults over real sockets and a real pty, with the times given by the test."""

from __future__ import annotations

import os
import socket
import struct
import tty

import numpy as np
import pytest

from motionbase.errors import ConfigError
from motionbase.live import feedback as fb
from motionbase.live.frames import ActuatorRange

RANGE = ActuatorRange(np.full(6, 1.333), np.full(6, 1.933))  # electric-6dof: 0.6 m stroke


# ----------------------------------------------------------------------------- wire format


def test_crc_is_ccitt_false():
    assert fb.crc16(b"123456789") == 0x29B1  # the catalogued check value of CRC-16/CCITT-FALSE


def test_frame_layout_by_hand():
    frame = fb.encode(0x01020304, [1.5, -2.0])
    assert len(frame) == fb.frame_size(2) == 18
    assert frame[:2] == b"\xa5\x5a" and frame[2] == 1 and frame[3] == 2
    assert frame[4:8] == b"\x04\x03\x02\x01"
    assert struct.unpack("<2f", frame[8:16]) == (1.5, -2.0)
    assert struct.unpack("<H", frame[16:])[0] == fb.crc16(frame[2:16])


@pytest.mark.parametrize("n", [1, 3, 6, 32])
def test_round_trip(n):
    rng = np.random.default_rng(n)
    values = rng.normal(size=n) * 2.0
    for seq in (0, 1, 2**32 - 1, 2**32 + 5):
        got = fb.decode(fb.encode(seq, values))
        assert got.sequence == seq % 2**32
        np.testing.assert_array_equal(got.values, values.astype(np.float32).astype(float))


def test_encode_refuses_bad_sizes():
    for values in ([], np.zeros(33)):
        with pytest.raises(ConfigError):
            fb.encode(0, values)


def test_every_single_byte_corruption_is_rejected():
    """CRC-16 catches every burst of up to 16 bits: no changed byte anywhere yields a frame."""
    frame = fb.encode(77, [1.6, 1.7, 1.5, 1.6, 1.8, 1.4])
    for i in range(len(frame)):
        for delta in (1, 0x80, 0xFF):
            bad = bytearray(frame)
            bad[i] ^= delta
            assert fb.decode(bytes(bad)) is None
    assert fb.decode(frame[:-1]) is None and fb.decode(frame + b"\x00") is None


def test_decode_and_stream_never_raise_on_random_bytes():
    rng = np.random.default_rng(0)
    stream = fb.FeedbackStream()
    good = fb.encode(1, np.ones(6))
    fed = 0
    for _ in range(20000):
        kind = rng.integers(3)
        if kind == 0:
            data = rng.bytes(int(rng.integers(0, 200)))
        elif kind == 1:  # a frame with random bytes changed
            data = bytearray(good)
            for i in rng.integers(0, len(good), size=int(rng.integers(1, 4))):
                data[i] = int(rng.integers(256))
            data = bytes(data)
        else:  # sync bytes and a random header: the slow paths
            data = b"\xa5\x5a" + rng.bytes(int(rng.integers(0, 140)))
        assert fb.decode(data) is None or data == good
        stream.feed(data)
        fed += len(data)
    assert fb.decode(None) is None and fb.decode(object()) is None and stream.feed(None) == []
    # Everything fed is accounted for: frames, skipped bytes, and at most one pending partial frame.
    assert stream.bytes_in == fed
    assert stream.garbage_bytes <= fed


def test_stream_finds_frames_across_splits_and_garbage():
    frames = [fb.encode(k, np.arange(6) + 0.25 * k) for k in range(5)]
    junk = b"\x00\xa5\xa5\x5a\x01\xff" + b"xyz"  # a false sync inside
    data = junk + frames[0] + frames[1] + junk + frames[2] + frames[3] + frames[4] + b"\xa5"
    for cut in range(1, len(data)):
        stream = fb.FeedbackStream()
        got = stream.feed(data[:cut]) + stream.feed(data[cut:])
        assert [f.sequence for f in got] == [0, 1, 2, 3, 4]
        assert stream.garbage_bytes == 2 * len(junk)  # the trailing 0xA5 waits for the next read


# ----------------------------------------------------------------------------- the monitor over UDP


class Board:
    """A board that echoes positions over real UDP (the test decides what and when)."""

    def __init__(self, monitor: fb.FeedbackMonitor) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.to = monitor.address
        self.seq = 0

    def send(self, values, seq=None, raw: bytes | None = None) -> None:
        if raw is None:
            raw = fb.encode(self.seq if seq is None else seq, values)
            self.seq += 1
        self.sock.sendto(raw, self.to)

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def monitor():
    m = fb.FeedbackMonitor("udp://127.0.0.1:0", RANGE, timeout_s=0.1, startup_s=1.0)
    yield m
    m.close()


def test_poll_keeps_the_newest_and_counts_the_rest(monitor):
    board = Board(monitor)
    stranger = Board(monitor)
    try:
        assert monitor.poll(0.0) is None
        board.send(np.full(6, 1.5))
        board.send(np.full(6, 1.6))
        stranger.send(np.full(6, 1.9))  # after the lock: filtered
        board.send(np.full(6, 1.4), seq=0)  # older: stale
        board.send(None, raw=b"garbage")
        board.send(np.full(3, 1.5))  # wrong size
        board.send([1.5, 1.5, np.nan, 1.5, 1.5, 1.5])
        got = monitor.poll(0.01)
        np.testing.assert_allclose(got, 1.6, rtol=1e-6)
        s = monitor.stats()
        counts = [s[k] for k in ("frames", "filtered", "stale", "malformed", "wrong_size", "nonfinite")]
        assert counts == [2, 1, 1, 1, 1, 1]
        assert s["datagrams"] == 7 and s["locked_to"] == f"127.0.0.1:{board.sock.getsockname()[1]}"
    finally:
        board.close()
        stranger.close()


def test_poll_is_bounded_and_a_restarted_board_is_followed():
    m = fb.FeedbackMonitor("udp://127.0.0.1:0", RANGE, max_reads_per_poll=10)
    board = Board(m)
    try:
        for k in range(7):  # queued before the loop started: dropped by the first poll
            board.send(np.full(6, 1.9))
        assert m.poll(-1.0) is None and m.stats()["discarded_at_start"] == 7
        for k in range(25):
            board.send(np.full(6, 1.4 + 0.01 * k))
        m.poll(0.0)
        assert m.stats()["datagrams"] == 10 and m.sequence == 16
        m.poll(0.001)
        m.poll(0.002)
        assert m.stats()["datagrams"] == 25 and m.sequence == 31
        for k in range(6):  # the board restarted: its sequence begins at 0 again
            board.send(np.full(6, 1.7), seq=k)
        m.poll(0.003)
        s = m.stats()
        assert s["restarts"] == 1 and s["stale"] == 3 and m.sequence == 5
        np.testing.assert_allclose(m.measured, 1.7, rtol=1e-6)
    finally:
        board.close()
        m.close()


def _run(monitor, board, t_end, command, measured, h=0.002, send_every=2, send_until=np.inf):
    """Tick at ``h``: the board sends ``measured(t)`` every ``send_every`` ticks; returns (t, fault) of the
    first fault, or (None, None)."""
    k = 0
    t = 0.0
    while t < t_end:
        if k % send_every == 0 and t < send_until:
            board.send(measured(t))
        monitor.poll(t)
        fault = monitor.check(t, command(t), h)
        if fault is not None:
            return t, fault
        k += 1
        t = k * h
    return None, None


def _ramp(t):  # a command at the rig's full 0.6 m/s, back and forth over 0.24 m (0.8 s period)
    phase = (t % 0.8) / 0.8
    return 1.5 + 0.24 * (1.0 - abs(2.0 * phase - 1.0))


def test_a_lagging_rig_at_full_speed_raises_nothing(monitor):
    """80 ms behind a 0.6 m/s ramp is 48 mm off (max_error 30 mm), but inside the lag window.

    The price of the window: an offset is only certain to be seen above ``max_error + v lag_s``."""
    board = Board(monitor)
    try:
        t, fault = _run(
            monitor, board, 3.0, lambda t: np.full(6, _ramp(t)), lambda t: np.full(6, _ramp(max(t - 0.08, 0.0)))
        )
        assert fault is None
        assert 0.0 <= max(monitor.stats()["max_tracking_error"]) < 0.03
    finally:
        board.close()


def test_tracking_error_detected(monitor):
    board = Board(monitor)
    try:

        def measured(t):
            m = np.full(6, _ramp(t - 0.02))
            if t >= 1.0:
                m[4] += 0.1  # actuator 5 is 100 mm off from t = 1 s
            return m

        t, fault = _run(monitor, board, 3.0, lambda t: np.full(6, _ramp(t)), measured)
        assert fault == fb.TRACKING_ERROR and fb.fault_action(fault) == "estop"
        assert 1.0 <= t <= 1.0 + 0.02  # confirmed on the second new frame (4 ms), the first ones may still match
        assert monitor.stats()["faults"] == {"tracking error": 1}
    finally:
        board.close()


def test_stuck_detected(monitor):
    """Actuator 3 stops moving at 1 s while its command swings ±12 mm (never max_error away)."""
    board = Board(monitor)
    try:

        def command(t):
            return 1.633 + 0.012 * np.sin(2 * np.pi * 2.0 * t) * np.ones(6)

        def measured(t):
            m = command(t - 0.01)
            if t >= 1.0:
                m[2] = command(1.0 - 0.01)[2]
            return m

        t, fault = _run(monitor, board, 4.0, command, measured)
        assert fault == "actuator 3 stuck" and fb.fault_action(fault) == "estop"
        assert 1.0 < t <= 1.0 + monitor.stuck_s + 0.01
    finally:
        board.close()


def test_feedback_lost_detected(monitor):
    board = Board(monitor)
    try:
        t, fault = _run(monitor, board, 3.0, lambda t: np.full(6, 1.6), lambda t: np.full(6, 1.6), send_until=1.0)
        assert fault == fb.FEEDBACK_LOST and fb.fault_action(fault) == "park"
        last = 0.996  # the last frame, sent every 4 ms
        assert last + monitor.timeout_s - 1e-9 <= t <= last + monitor.timeout_s + 0.004
    finally:
        board.close()


def test_no_feedback_at_all_is_lost_after_startup(monitor):
    fault = None
    t = 0.0
    while fault is None and t < 3:
        monitor.poll(t)
        fault = monitor.check(t, np.full(6, 1.6), 0.01)
        t += 0.01
    assert fault == fb.FEEDBACK_LOST and 1.0 < t <= 1.03
    quiet = fb.FeedbackMonitor("udp://127.0.0.1:0", RANGE, startup_s=None)
    try:
        for t in np.arange(0.0, 5.0, 0.01):
            assert quiet.poll(t) is None and quiet.check(t, np.full(6, 1.6), 0.01) is None
    finally:
        quiet.close()


def test_rotary_defaults_tolerate_a_pid_loop():
    from motionbase.rotary.rig import load_rotary_rig

    m = fb.FeedbackMonitor.for_rig("udp://127.0.0.1:0", load_rotary_rig("rotary-3dof"))
    try:
        assert m.n == 3 and m.lag_s == 1.5 and m.stuck_s == 2.0
        np.testing.assert_allclose(m.max_error, 0.1 * np.radians(90.0))
    finally:
        m.close()


# ----------------------------------------------------------------------------- the monitor on a serial line


def test_serial_feedback_from_a_real_pty():
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    m = fb.FeedbackMonitor(f"serial://{path}?baud=500000", RANGE)
    try:
        os.write(master, fb.encode(99, np.full(6, 1.9)))  # before the first poll: dropped
        assert m.poll(-1.0) is None
        data = b"noise" + b"".join(fb.encode(k, np.full(6, 1.4 + 0.1 * k)) for k in range(3)) + b"\xa5\x5a\x01"
        os.write(master, data[:20])
        first = m.poll(0.0)
        os.write(master, data[20:])
        got = m.poll(0.01)
        assert first is None
        np.testing.assert_allclose(got, 1.6, rtol=1e-6)
        s = m.stats()
        assert s["frames"] == 3 and s["garbage_bytes"] == 5 and s["serial_bytes"] == len(data)
    finally:
        m.close()
        os.close(master)
        os.close(slave)


def test_serial_feedback_on_a_port_the_caller_owns():
    import serial

    port = serial.serial_for_url("loop://", timeout=0)
    m = fb.FeedbackMonitor("serial", RANGE, port=port)
    try:
        m.poll(-1.0)
        port.write(fb.encode(9, np.full(6, 1.55)))
        np.testing.assert_allclose(m.poll(0.0), 1.55, rtol=1e-6)
    finally:
        m.close()
        assert port.is_open  # not the monitor's to close
        port.close()


@pytest.mark.parametrize(
    "spec, kwargs",
    [
        ("tcp://127.0.0.1:5", {}),
        ("serial", {}),
        ("serial://", {}),
        ("udp://127.0.0.1:0", {"timeout_s": 0}),
        ("udp://127.0.0.1:0", {"max_error": -1.0}),
        ("udp://127.0.0.1:0", {"max_error": [0.1, 0.1]}),
        ("udp://127.0.0.1:0", {"confirm_frames": 0}),
    ],
)
def test_bad_configuration_is_one_config_error(spec, kwargs):
    with pytest.raises(ConfigError):
        fb.FeedbackMonitor(spec, RANGE, **kwargs)


def test_every_datagram_is_accounted_for_under_a_hostile_stream(monitor):
    """Random bytes, mutated frames, NaN, wrong sizes, replays: poll never raises and every datagram lands
    in exactly one counter."""
    board = Board(monitor)
    rng = np.random.default_rng(5)
    try:
        monitor.poll(0.0)
        sent = 0
        for k in range(3000):
            kind = rng.integers(5)
            if kind == 0:
                raw = rng.bytes(int(rng.integers(0, 300)))
            elif kind == 1:
                raw = bytearray(fb.encode(k, rng.normal(size=6)))
                raw[int(rng.integers(len(raw)))] ^= int(rng.integers(1, 256))
                raw = bytes(raw)
            elif kind == 2:
                raw = fb.encode(int(rng.integers(2**32)), rng.choice([np.nan, np.inf, 1.6], size=6))
            elif kind == 3:
                raw = fb.encode(k, rng.normal(size=int(rng.integers(1, 33))))
            else:
                raw = fb.encode(k, 1.5 + 0.1 * rng.normal(size=6))
            board.send(None, raw=raw)
            sent += 1
            if k % 20 == 0:
                monitor.poll(k * 0.001)
                assert monitor.check(k * 0.001, np.full(6, 1.5), 0.001) in (None, fb.TRACKING_ERROR)
        for _ in range(100):
            monitor.poll(3.0)
        s = monitor.stats()
        outcomes = ("frames", "malformed", "wrong_size", "nonfinite", "stale", "filtered")
        assert s["datagrams"] == sent == sum(s[k] for k in outcomes)
        assert s["frames"] > 100 and s["malformed"] > 1000
    finally:
        board.close()


def test_serial_feedback_shares_a_serial_sinks_port():
    """``serial`` with the sink itself: the monitor reads the sink's port once the sink has opened it."""
    from motionbase.live.sinks import open_sinks

    master, slave = os.openpty()
    tty.setraw(slave)
    sink = open_sinks([f"serial://{os.ttyname(slave)}?baud=500000"], RANGE)
    m = fb.FeedbackMonitor("serial", RANGE, port=sink)
    try:
        assert m.poll(0.0) is None  # the sink is not open yet: nothing to read, no error
        sink.open()
        sink.write(0.0, np.full(6, 1.6))
        assert len(os.read(master, 100)) == 6  # the sink's frame went out on the line
        os.write(master, fb.encode(3, np.full(6, 1.62)))
        np.testing.assert_allclose(m.poll(0.01), 1.62, rtol=1e-6)
    finally:
        m.close()
        sink.close()
        os.close(master)
        os.close(slave)
