"""Actuator sinks: count mapping, frame templates, and real transports (loopback UDP,
pyserial's ``loop://``, a file)."""

import math
import os
import select
import socket
import threading

import numpy as np
import pytest
from board_firmware import smc3_firmware_parser

from motionbase.errors import ConfigError, DataError
from motionbase.live import sinks
from motionbase.rigs import load_rig


@pytest.fixture(scope="module")
def electric_range():
    return sinks.ActuatorRange.from_rig(load_rig("electric-6dof"))


def test_templates_render():
    frame = sinks.FrameFormat("A<Axis1a>B<Axis2a>C<Axis3a>\n", encoding="decimal")
    assert frame.render([0, 127, 255]) == b"A0B127C255\n"
    assert sinks.FrameFormat("<Axis2a>,<Axis1a>;", pad=4, encoding="decimal").render([7, 42]) == b"0042,0007;"
    assert sinks.FrameFormat("<Axis1a><Axis2a>").render([1, 255]) == b"\x01\xff"  # binary by default
    assert sinks.FrameFormat("X<Axis1a>Y<Axis2a>", bits=12, encoding="hex").render([4095, 10]) == b"XFFFY00A"
    assert (
        sinks.FrameFormat("<Axis1a><Axis2a>", bits=16, encoding="binary").render([0x1234, 0xFFFF])
        == b"\x12\x34\xff\xff"
    )
    assert sinks.FrameFormat("<Axis1a>", bits=10, encoding="binary", byteorder="little").render([0x3FF]) == b"\xff\x03"
    assert sinks.FrameFormat("\xff<Axis1a>", bits=8, encoding="binary").render([0x41]) == b"\xffA"
    assert sinks.byte_per_axis(3).render([1, 2, 255]) == b"\x01\x02\xff"


def test_config_file_escapes():
    text = r"A<Axis1a>\r\n\x02\\"
    assert sinks.unescape(text) == "A<Axis1a>\r\n\x02\\"
    frame = sinks.FrameFormat(sinks.unescape(text), encoding="decimal")
    assert frame.render([9]) == b"A9\r\n\x02\\"


@pytest.mark.parametrize("bits", [8, 10, 12, 16])
def test_bit_depth_maps_min_neutral_max(electric_range, bits):
    rig = load_rig("electric-6dof")
    top = 2**bits - 1
    lo, hi = rig.limits.min_length, rig.limits.max_length
    assert np.all(electric_range.to_counts(lo, bits) == 0)
    assert np.all(electric_range.to_counts(hi, bits) == top)
    neutral = electric_range.to_counts(rig.neutral_lengths, bits)
    exact = (rig.neutral_lengths - lo) / (hi - lo) * top
    assert np.all(np.abs(neutral - exact) <= 0.5)  # nearest count
    assert np.all(np.abs(neutral - top / 2) <= 0.5 + top * 0.0004)  # neutral sits at mid-stroke (±0.2 mm)
    # Outside the stroke is clipped, never wrapped.
    assert np.all(electric_range.to_counts(lo - 1.0, bits) == 0)
    assert np.all(electric_range.to_counts(hi + 1.0, bits) == top)
    # Monotone, and back to within half a count.
    x = np.linspace(lo[0], hi[0], 997)
    counts = electric_range.to_counts(np.repeat(x[:, None], 6, axis=1), bits)
    assert np.all(np.diff(counts, axis=0) >= 0)
    back = electric_range.from_counts(counts, bits)[:, 0]
    assert np.max(np.abs(back - x)) <= 0.5 * (hi[0] - lo[0]) / top * (1 + 1e-9)


def test_rotary_rig_one_byte_per_axis():
    rig = load_rig("rotary-3dof")
    rng_ = sinks.ActuatorRange.from_rig(rig)
    frame = sinks.byte_per_axis(3)
    mins = [a.min_angle for a in rig.axes]
    maxs = [a.max_angle for a in rig.axes]
    assert sinks.render_frame(frame, rng_, mins) == b"\x00\x00\x00"
    assert sinks.render_frame(frame, rng_, maxs) == b"\xff\xff\xff"


def test_refuses_to_send_non_finite_values(electric_range):
    with pytest.raises(DataError, match="actuator 3"):
        electric_range.to_counts([1.5, 1.5, math.nan, 1.5, 1.5, 1.5], 8)
    with pytest.raises(DataError, match="6 actuator"):
        electric_range.to_counts([1.5] * 5, 8)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"template": "A<Axis1b>"}, "placeholder"),
        ({"template": "A<Axis0a>"}, "placeholder"),
        ({"template": "no axes"}, "no <AxisNa>"),
        ({"template": "<Axis1a>", "bits": 25}, "bits"),
        ({"template": "<Axis1a>", "encoding": "octal"}, "encoding"),
        ({"template": "<Axis1a>\u20ac"}, "0-255"),
    ],
)
def test_bad_frames_are_config_errors(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        sinks.FrameFormat(**kwargs)


def test_template_needs_no_more_axes_than_the_rig(electric_range):
    with pytest.raises(ConfigError, match="Axis7a"):
        sinks.UdpSink(sinks.FrameFormat("<Axis7a>"), electric_range, port=9)


def test_serial_sink_over_loop(electric_range):
    rig = load_rig("electric-6dof")
    frame = sinks.FrameFormat(
        "A<Axis1a>B<Axis2a>C<Axis3a>D<Axis4a>E<Axis5a>F<Axis6a>\n", encoding="decimal", start="S\n", stop="Q\n"
    )
    sink = sinks.SerialSink(frame, electric_range, "loop://", baudrate=115200)
    with sink:
        sink.write(0.0, rig.limits.min_length)
        sink.write(0.01, rig.neutral_lengths)
        sink.write(0.02, rig.limits.max_length)
        echoed = sink.port.read(1000)
    mid = electric_range.to_counts(rig.neutral_lengths, 8)[0]
    assert echoed == (
        b"S\nA0B0C0D0E0F0\n" + b"".join(b"%c%d" % (c, mid) for c in b"ABCDEF") + b"\n" + b"A255B255C255D255E255F255\n"
    )
    assert sink.frames_written == 3 and sink.frames_dropped == 0 and sink.port is None


def test_serial_sink_bad_port_is_a_config_error(electric_range):
    with pytest.raises(ConfigError, match="cannot open"):
        sinks.SerialSink(sinks.byte_per_axis(6), electric_range, "/dev/does-not-exist-motionbase").open()


def test_udp_sink_over_loopback(electric_range):
    rig = load_rig("electric-6dof")
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    try:
        frame = sinks.FrameFormat(
            "<Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a>", bits=16, encoding="binary", start="START", stop="STOP"
        )
        with sinks.UdpSink(frame, electric_range, port=listener.getsockname()[1]) as sink:
            sink.write(0.0, rig.neutral_lengths)
            sink.write(0.01, rig.limits.max_length)
        got = []
        while select.select([listener], [], [], 1.0)[0]:
            got.append(listener.recv(2048))
            if len(got) == 4:
                break
        assert got[0] == b"START" and got[3] == b"STOP"
        counts = np.frombuffer(got[1], dtype=">u2")
        np.testing.assert_array_equal(counts, electric_range.to_counts(rig.neutral_lengths, 16))
        assert got[2] == b"\xff\xff" * 6
        assert sink.frames_written == 2
    finally:
        listener.close()


def test_log_file_sink_lines_parse_back(tmp_path):
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.uniform(0.001, 0.02, 50))
    lengths = rng.uniform(1.3, 1.9, (50, 6))
    path = tmp_path / "drive.csv"
    with sinks.LogFileSink(path, 6) as sink:
        for ti, li in zip(t, lengths):
            sink.write(ti, li)
    lines = path.read_text().splitlines()
    assert lines[0].startswith(f"# motionbase drive log; run_id={sink.run_id}; started_utc=")
    assert lines[1] == "t,length_1,length_2,length_3,length_4,length_5,length_6"
    assert len(lines) == 52
    t_back, l_back = sinks.read_actuator_log(path)
    np.testing.assert_array_equal(t_back, t)
    np.testing.assert_array_equal(l_back, lengths)
    # Any CSV reader sees the same numbers.
    table = np.loadtxt(path, delimiter=",", skiprows=2)
    np.testing.assert_array_equal(table[:, 0], t)
    np.testing.assert_array_equal(table[:, 1:], lengths)


def test_log_rows_are_shortest_repr_whatever_the_input(tmp_path):
    """Rows as ``repr(float(v))`` joined by ',' (the reference), for float64, float32, int, list and (6, 1) input."""
    gen = np.random.default_rng(7)
    inputs = [
        gen.uniform(-2.0, 2.0, 6),
        np.array([-0.0, 1e-300, 1e300, 5e-324, math.nan, -math.inf]),
        gen.uniform(0, 1, 6).astype(np.float32),
        np.arange(6),
        [0.1, 0.2, 0.30000000000000004, 1, 2, 3],
        gen.uniform(-1, 1, (6, 1)),
        gen.uniform(-1, 1, 12)[::2],  # not contiguous
    ]
    times = [np.float64(0.1), 0.2, 3, np.float32(0.4), 1e-7, 12345.678, 2.0**60]
    path = tmp_path / "rows.csv"
    with sinks.LogFileSink(path, 6, flush_every=3) as sink:
        for t, values in zip(times, inputs):
            sink.write(t, values)
    expected = [
        ",".join(repr(float(v)) for v in (t, *np.asarray(values, dtype=float).reshape(-1))) + "\n"
        for t, values in zip(times, inputs)
    ]
    assert path.read_text().splitlines(keepends=True)[2:] == expected
    with sinks.LogFileSink(tmp_path / "short.csv", 6) as sink:
        with pytest.raises(DataError, match=r"expected 6 values .*got \(5,\)"):
            sink.write(0.0, np.zeros(5))


def test_group_counts_a_tick_dropped_by_any_sink(tmp_path):
    class Flaky(sinks.Sink):
        def __init__(self, drop_every):
            self.drop_every, self.n, self.frames_written, self.frames_dropped = drop_every, 0, 0, 0

        def write(self, t, values):
            self.n += 1
            if self.n % self.drop_every:
                self.frames_written += 1
            else:
                self.frames_dropped += 1

    group = sinks.SinkGroup([Flaky(2), Flaky(3), sinks.LogFileSink(tmp_path / "g.csv", 2)])
    with group:
        for k in range(12):
            if k % 2:
                group.write(k * 0.01, np.zeros(2))
            else:
                group.write_record(k * 0.01, np.zeros(2), np.ones(2))
    assert group.frames_dropped == 8 and group.frames_written == 4  # ticks 2,3,4,6,8,9,10,12 of 1-12


def test_bad_log_file_is_a_data_error(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,length_1\n0.0,1.5\n0.01,oops\n")
    with pytest.raises(DataError, match="line 3"):
        sinks.read_actuator_log(path)
    path.write_text("0.0,1.5\n")
    with pytest.raises(DataError, match="header"):
        sinks.read_actuator_log(path)


# ----------------------------------------------------------------------------- issue 13: boards as users have them

SMC3 = "[A<Axis1a>][B<Axis2a>][C<Axis3a>]"


def _listener():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    return sock, sock.getsockname()[1]


def _datagrams(sock, count, timeout=2.0):
    got = []
    while len(got) < count and select.select([sock], [], [], timeout)[0]:
        got.append(sock.recv(4096))
    return got


def _strokes(rig, n=5, seed=1):
    rng = np.random.default_rng(seed)
    lo, hi = rig.limits.min_length, rig.limits.max_length
    return lo + rng.uniform(0, 1, (n, 6)) * (hi - lo)


def test_two_smc3_boards_on_one_6dof_rig_over_udp(electric_range, tmp_path):
    rig = load_rig("electric-6dof")
    (a, port_a), (b, port_b) = _listener(), _listener()
    log = tmp_path / "drive.csv"
    try:
        sink = sinks.open_sinks(
            [f"udp://127.0.0.1:{port_a}?preset=smc3", f"udp://127.0.0.1:{port_b}?preset=smc3&axes=4-6", f"file:{log}"],
            electric_range,
        )
        assert isinstance(sink, sinks.SinkGroup)
        values = _strokes(rig)
        with sink:
            for k, x in enumerate(values):
                sink.write(0.01 * k, x)
        counts = electric_range.to_counts(values, 10)
        for sock, cols in ((a, slice(0, 3)), (b, slice(3, 6))):
            frames_got = _datagrams(sock, len(values))
            assert len(frames_got) == len(values)
            parsed = [smc3_firmware_parser(d) for d in frames_got]
            assert [[c for c, _ in p] for p in parsed] == [["A", "B", "C"]] * len(values)
            np.testing.assert_array_equal(np.array([[v for _, v in p] for p in parsed]), counts[:, cols])
        stats = sink.stats()
        assert stats["frames_written"] == len(values) and stats["frames_dropped"] == 0
        assert [s["frames_written"] for s in stats["sinks"]] == [len(values)] * 3
        assert [s.get("axes") for s in stats["sinks"]] == [[1, 2, 3], [4, 5, 6], None]
        t, logged = sinks.read_actuator_log(log)
        np.testing.assert_array_equal(logged, values)
    finally:
        a.close()
        b.close()


def test_sinks_that_leave_actuators_out_are_refused(electric_range, tmp_path):
    with pytest.raises(ConfigError, match=r"^sink: no frame sink sends actuators 4, 5, 6 of 6"):
        sinks.open_sinks(["udp://127.0.0.1:9000?preset=smc3"], electric_range)
    with pytest.raises(ConfigError, match=r"^sink: .*<Axis7a> but the rig has 6"):
        sinks.open_sinks(["udp://127.0.0.1:9000?preset=smc3&axes=5-7"], electric_range)
    with pytest.raises(ConfigError, match=r"^sink: no frame sink sends actuator 6 of 6"):
        sinks.open_sinks(
            ["udp://127.0.0.1:9000?format=<Axis1a><Axis2a><Axis3a><Axis4a><Axis5a>", f"file:{tmp_path / 'x.csv'}"],
            electric_range,
        )
    # a log alone is fine
    assert isinstance(sinks.open_sinks([f"file:{tmp_path / 'y.csv'}"], electric_range), sinks.LogFileSink)
    with pytest.raises(ConfigError, match="given twice"):
        sinks.open_sinks(["udp://127.0.0.1:9000", "udp://127.0.0.1:9000"], electric_range)


def test_template_in_the_url_keeps_plus_percent_and_hash(electric_range):
    sock, port = _listener()
    try:
        template = "#<Axis1a>+%41&<Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><13><10>"
        sink = sinks.open_sinks([f"udp://127.0.0.1:{port}?format={template}&bits=8"], electric_range)
        with sink:
            sink.write(0.0, electric_range.maximum)
        (data,) = _datagrams(sock, 1)
        assert data == b"#\xff+%41&" + b"\xff" * 5 + b"\r\n"
    finally:
        sock.close()
    with pytest.raises(ConfigError, match="unknown option 'bogus'"):
        sinks.open_sinks([f"udp://127.0.0.1:{port}?bits=8&bogus=1"], electric_range)


def test_template_from_a_file_in_the_url(electric_range, tmp_path):
    path = tmp_path / "mover.txt"
    path.write_text("<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a>000000<10><13>\n")
    sink = sinks.open_sinks([f"udp://127.0.0.1:9000?format=@{path}&bits=24"], electric_range)
    assert sink.frame.frame_length == 28
    data = sinks.render_frame(sink.frame, electric_range, electric_range.minimum)
    assert data == b"\xff\xff" + b"\x00" * 18 + b"000000\n\r"


def test_udp_port_0_is_refused(electric_range):
    with pytest.raises(ConfigError, match="^sink: UDP port must be 1-65535, got 0"):
        sinks.UdpSink(sinks.byte_per_axis(6), electric_range, port=0)
    with pytest.raises(ConfigError, match="^sink: UDP port must be 1-65535, got 0"):
        sinks.open_sinks(["udp://127.0.0.1:0"], electric_range)


def test_a_sink_that_drops_everything_says_so(electric_range):
    sink = sinks.Sink()
    sink.frames_dropped = 3
    assert sink.stats()["all_dropped"] is True


def test_serial_preset_over_loop_with_startup_delay(electric_range):
    rig = load_rig("electric-6dof")
    sink = sinks.open_sinks(
        [
            "serial://loop://?preset=smc3&startup_delay=0.05&start=[ena]&baud=250000",
            "serial://loop://?preset=smc3&axes=4-6&startup_delay=0",
        ],
        electric_range,
    )
    first, second = sink.sinks
    assert (first.baudrate, first.startup_delay, second.baudrate, second.startup_delay) == (250000, 0.05, 500000, 0.0)
    values = _strokes(rig, 3)
    sink.open()
    try:
        for k, x in enumerate(values):
            sink.write(0.01 * k, x)
        echoed = first.port.read(1000)
    finally:
        sink.close()
    assert echoed.startswith(b"[ena]")
    parsed = smc3_firmware_parser(echoed)
    assert parsed[0] == ("e", ord("n") * 256 + ord("a"))  # the firmware's [ena] command
    counts = electric_range.to_counts(values, 10)
    assert [v for _, v in parsed[1:]] == counts[:, :3].reshape(-1).tolist()


def test_serial_over_a_real_pty_waits_for_the_board_to_boot(electric_range):
    import os
    import time
    import tty

    rig = load_rig("electric-6dof")
    master, slave = os.openpty()
    try:
        name = os.ttyname(slave)
        tty.setraw(slave)  # a serial line: no echo, no line editing
        os.write(master, b"bootloader noise")  # what the board prints while it boots: discarded
        frame = sinks.FrameFormat("<255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a><10>", start="<f9><f9>")
        sink = sinks.SerialSink(frame, electric_range, name, baudrate=115200, startup_delay=0.2)
        before = time.monotonic()
        sink.open()
        waited = time.monotonic() - before
        try:
            assert sink.port.in_waiting == 0
            sink.write(0.0, rig.limits.max_length)
            sink.write(0.01, rig.limits.min_length)
        finally:
            sink.close()
        got = b""
        while select.select([master], [], [], 1.0)[0]:
            got += os.read(master, 4096)
            if len(got) >= 2 + 16:
                break
        assert got == b"\xf9\xf9" + b"\xff" + b"\xff" * 6 + b"\n" + b"\xff" + b"\x00" * 6 + b"\n"
        assert waited >= 0.2  # the start string went out after the delay, never before
        assert sink.frames_written == 2
    finally:
        os.close(master)
        os.close(slave)


def test_file_sink_refuses_an_existing_file_and_leaves_it_alone(tmp_path, electric_range):
    path = tmp_path / "old.csv"
    old = b"t,length_1\n0.0,1.5\nprecious bytes, no newline at the end"
    path.write_bytes(old)
    with pytest.raises(
        ConfigError, match=r"^sink: file:.*old.csv exists; refusing to overwrite it \(use file:.*\?force=1"
    ):
        sinks.open_sinks([f"file:{path}"], electric_range)
    assert path.read_bytes() == old
    # force: the old file survives a run that never writes a row ...
    sink = sinks.open_sinks([f"file:{path}?force=1"], electric_range)
    sink.open()
    sink.close()
    assert path.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.csv"]
    # ... and is replaced once the loop writes.
    with sinks.open_sinks([f"file:{path}"], electric_range, force=True) as sink:
        sink.write(0.0, electric_range.minimum)
    t, values = sinks.read_actuator_log(path)
    np.testing.assert_array_equal(values, [electric_range.minimum])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.csv"]


def test_file_sink_record_columns(tmp_path):
    angles = sinks.ActuatorRange([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0])
    columns = ["angle_1", "angle_2", "angle_3", "signal_1", "signal_2", "signal_3"]
    path = tmp_path / "rotary.csv"
    sock, port = _listener()
    try:
        sink = sinks.open_sinks([f"udp://127.0.0.1:{port}", f"file:{path}"], angles, record_columns=columns)
        with sink:
            sink.write_record(0.0, [0.0, 1.0, -1.0], [0.0, 0.5, -0.5, 128, 255, 0])
        assert _datagrams(sock, 1) == [b"\x80\xff\x00"]
    finally:
        sock.close()
    assert path.read_text().splitlines()[1] == "t," + ",".join(columns)
    t, rows = sinks.read_actuator_log(path)
    np.testing.assert_array_equal(rows, [[0.0, 0.5, -0.5, 128, 255, 0]])


def test_old_log_files_still_read(tmp_path):
    path = tmp_path / "old.csv"
    path.write_text("t,length_1,length_2\n0.0,1.5,1.6\n0.01,1.51,1.61\n")
    t, values = sinks.read_actuator_log(path)
    np.testing.assert_array_equal(t, [0.0, 0.01])
    np.testing.assert_array_equal(values, [[1.5, 1.6], [1.51, 1.61]])


def test_sigkill_leaves_only_complete_lines(tmp_path):
    import signal
    import subprocess
    import sys

    path = tmp_path / "killed.csv"
    script = (
        "import sys, time\n"
        "from motionbase.live.sinks import LogFileSink\n"
        f"sink = LogFileSink({str(path)!r}, 6, flush_every=16)\n"
        "sink.open()\n"
        "for k in range(10**7):\n"
        "    sink.write(k * 0.001, [1.123456789012345 + k] * 6)\n"
        "    if k == 100:\n"
        "        print('ready', flush=True)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE)
    try:
        assert proc.stdout.readline() == b"ready\n"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    data = path.read_bytes()
    assert data.endswith(b"\n")
    t, values = sinks.read_actuator_log(path)  # every line complete
    assert len(t) >= 96
    np.testing.assert_array_equal(t, np.arange(len(t)) * 0.001)


def test_bad_sink_names_are_one_line_config_errors(electric_range):
    for spec, message in [
        ("udp://no-such-host.invalid:9000", "does not resolve"),
        ("udp://127.0.0.1:9000?preset=no-such-board", "no board preset"),
        ("serial://loop://?baud=fast", "baud must be a number"),
        ("serial://loop://?startup_delay=99", "startup_delay must be 0-30"),
        ("serial://", "names no serial device"),
        ("file:", "needs a path"),
        ("file:x.csv?format=<Axis1a>", "unknown option 'format'"),
        ("udp://127.0.0.1:9000?bits=10&bits=12", "given twice"),
        ("udp://127.0.0.1:9000?encoding=octal", "encoding"),
    ]:
        with pytest.raises(ConfigError, match=message) as err:
            sinks.open_sinks([spec], electric_range)
        assert str(err.value).startswith("sink: ") and "\n" not in str(err.value), spec


def test_query_split_keeps_templates_byte_for_byte():
    from motionbase.live.urls import split_options

    keys = ("format", "bits", "baud")
    assert split_options("udp://h:1?format=#<Axis1a>&x=1+%2B&bits=10", keys, "sink") == (
        "udp://h:1",
        {"format": "#<Axis1a>&x=1+%2B", "bits": "10"},
    )
    assert split_options("udp://h:1?", keys, "sink") == ("udp://h:1", {})
    assert split_options("serial://loop://?baud=9600&format=a=b", keys, "sink") == (
        "serial://loop://",
        {"baud": "9600", "format": "a=b"},
    )
    with pytest.raises(ConfigError, match="^sink: unknown option 'speed'"):
        split_options("udp://h:1?speed=3", keys, "sink")
    with pytest.raises(ConfigError, match="^sink: unknown option 'speed'"):
        split_options("udp://h:1?bits=3&speed=4", keys, "sink")


def test_a_stalled_serial_board_drops_frames_counts_them_and_closes():
    import os
    import threading
    import tty

    master, slave = os.openpty()
    try:
        tty.setraw(slave)  # nobody reads the master: the board is stalled
        frame = sinks.FrameFormat("X" * 2000 + "<Axis1a>", stop="<255>STOP")
        sink = sinks.SerialSink(frame, sinks.ActuatorRange([0.0], [1.0]), os.ttyname(slave), write_timeout=0.005)
        sink.open()
        for _ in range(60):
            sink.write(0.0, [0.5])
        stats = sink.stats()
        assert stats["frames_dropped"] > 0 and stats["frames_written"] + stats["frames_dropped"] == 60
        closer = threading.Thread(target=sink.close, daemon=True)
        closer.start()
        closer.join(20.0)  # a hang detector, not a speed requirement
        assert not closer.is_alive() and sink.port is None
    finally:
        os.close(master)
        os.close(slave)


def test_a_device_or_fifo_is_written_to_never_replaced(tmp_path):
    """/dev/null and a FIFO exist but are not files: the log goes into them, and they stay what they were."""
    import stat

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    for path in ("/dev/null", fifo):
        sink = sinks.LogFileSink(path, 2)
        sink.open()
        sink.write(0.0, [1.0, 2.0])
        sink.close()
    reader.join(5)
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode) and stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert len(got) == 1 and got[0].startswith(b"# motionbase drive log; run_id=")
    assert got[0].split(b"\n", 1)[1] == b"t,length_1,length_2\n0.0,1.0,2.0\n"
