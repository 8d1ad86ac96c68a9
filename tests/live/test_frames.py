"""Controller frames: SimTools/Mover templates as users paste them, bit depths to 24, and parsing
frames back (the rig emulator's side), checked against an independent SMC3 parser."""

import math
import random

import numpy as np
import pytest
from board_firmware import smc3_firmware_parser
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from motionbase.errors import ConfigError, DataError
from motionbase.live import frames
from motionbase.live.frames import FrameFormat, FrameParser

SMC3 = "[A<Axis1a>][B<Axis2a>][C<Axis3a>]"
MOVER_6DOF = "<255><255><Axis1a><Axis2a><Axis3a><Axis4a><Axis5a><Axis6a>000000<10><13>"


# ----------------------------------------------------------------------------- templates as pasted


def test_smc3_string_renders_the_firmwares_bytes():
    frame = FrameFormat(SMC3, bits=10)  # binary is the default
    data = frame.render([0, 512, 1023])
    assert data.hex(" ") == "5b 41 00 00 5d 5b 42 02 00 5d 5b 43 03 ff 5d"
    assert smc3_firmware_parser(data) == [("A", 0), ("B", 512), ("C", 1023)]


def test_mover_24_bit_string_renders_28_bytes():
    frame = FrameFormat(MOVER_6DOF, bits=24)
    data = frame.render([0, 1, 0x7FFFFF, 0x123456, 0xABCDEF, 0xFFFFFF])
    assert len(data) == 28 == frame.frame_length
    assert data == (
        b"\xff\xff" + b"\x00\x00\x00" + b"\x00\x00\x01" + b"\x7f\xff\xff" + b"\x12\x34\x56" + b"\xab\xcd\xef"
        b"\xff\xff\xff" + b"000000" + b"\n\r"
    )


def test_byte_tokens_decimal_and_hex():
    assert FrameFormat("<f9><f9><Axis1a>").render([1]) == FrameFormat("<249><249><Axis1a>").render([1])
    assert FrameFormat("<f9><0A><0x10><10><00><Axis1a>").render([65]) == b"\xf9\x0a\x10\x0a\x00A"
    assert FrameFormat("<FF><0xff><Axis1a>").render([0]) == b"\xff\xff\x00"
    # Not a token: sent as text.
    assert FrameFormat("<abc><x><Axis1a>", encoding="decimal").render([7]) == b"<abc><x>7"
    with pytest.raises(ConfigError, match="above 255"):
        FrameFormat("<256><Axis1a>")
    with pytest.raises(ConfigError, match="above 255"):
        FrameFormat("<0x1FF><Axis1a>")
    with pytest.raises(ConfigError, match="only allowed in the frame template"):
        FrameFormat("<Axis1a>", start="<Axis1a>")
    assert FrameFormat("<Axis1a>", start="<f9><f9>", stop="<10>").start_bytes == b"\xf9\xf9"
    assert FrameFormat("<Axis1a>", start="<f9><f9>", stop="<10>").stop_bytes == b"\n"


def test_escapes_still_work_and_come_before_tokens():
    text = r"A<Axis1a>\r\n\x02\\"
    assert frames.unescape(text) == "A<Axis1a>\r\n\x02\\"
    assert FrameFormat(frames.unescape(text), encoding="decimal").render([9]) == b"A9\r\n\x02\\"
    assert FrameFormat(frames.unescape(r"\x3c255><Axis1a>")).render([1]) == b"\xff\x01"


@pytest.mark.parametrize(
    "bits, encoding, counts, expected",
    [
        (8, "binary", [0xAB], b"\xab"),
        (10, "binary", [0x3FF], b"\x03\xff"),
        (16, "binary", [0x1234], b"\x12\x34"),
        (17, "binary", [0x1FFFF], b"\x01\xff\xff"),
        (24, "binary", [0xFEDCBA], b"\xfe\xdc\xba"),
        (24, "decimal", [16777215], b"16777215"),
        (24, "hex", [0xABC], b"000ABC"),
        (3, "binary", [7], b"\x07"),
        (12, "hex", [4095], b"FFF"),
    ],
)
def test_bit_depths(bits, encoding, counts, expected):
    frame = FrameFormat("<Axis1a>;", bits=bits, encoding=encoding)
    assert frame.render(counts) == expected + b";"
    assert frame.parse(expected + b";")[0].tolist() == counts


def test_24_bit_counts_from_lengths():
    rng = frames.ActuatorRange([1.0, 1.0], [2.0, 2.0])
    counts = rng.to_counts([1.0, 1.5], 24)
    assert counts.tolist() == [0, round(0.5 * (2**24 - 1))]
    assert rng.to_counts([2.0, 2.5], 24).tolist() == [2**24 - 1] * 2
    back = rng.from_counts(counts, 24)
    assert abs(back[1] - 1.5) <= 0.5 / (2**24 - 1)
    little = FrameFormat("<Axis1a>", bits=24, byteorder="little").render([0x010203])
    assert little == b"\x03\x02\x01"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"template": "A<Axis1b>"}, "placeholder"),
        ({"template": "A<Axis0a>"}, "placeholder"),
        ({"template": "no axes"}, "no <AxisNa>"),
        ({"template": "<Axis1a>", "bits": 25}, "bits"),
        ({"template": "<Axis1a>", "bits": 0}, "bits"),
        ({"template": "<Axis1a>", "encoding": "octal"}, "encoding"),
        ({"template": "<Axis1a>\u20ac"}, "0-255"),
    ],
)
def test_bad_frames_are_config_errors(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        FrameFormat(**kwargs)


def test_render_needs_every_axis_of_the_template():
    with pytest.raises(DataError, match="3 actuator values"):
        FrameFormat(SMC3, bits=10).render([1, 2])


def test_axes_and_remap_for_a_second_board():
    frame = FrameFormat(SMC3, bits=10)
    assert frame.axes == (1, 2, 3)
    second = frame.remap(frames.parse_axes("4-6"))
    assert second.template == "[A<Axis4a>][B<Axis5a>][C<Axis6a>]"
    assert second.axes == (4, 5, 6)
    assert second.render([0, 0, 0, 1, 2, 3]) == frame.render([1, 2, 3])
    assert frames.parse_axes("2,4-5") == [2, 4, 5]
    for bad in ("0-2", "3-1", "x", "1,1"):
        with pytest.raises(ConfigError, match="sink: axes"):
            frames.parse_axes(bad)
    with pytest.raises(ConfigError, match="uses 3 actuators"):
        frame.remap([4, 5])


def test_template_file(tmp_path):
    path = tmp_path / "smc3.txt"
    path.write_bytes(SMC3.encode() + b"\n")  # the editor's line end is not part of the frame
    frame = frames.frame_from_options({"format": f"@{path}", "bits": "10"}, 6)
    assert frame.template == SMC3
    path.write_bytes(b"A<Axis1a>\\n\r\n")  # an escaped line end stays
    frame = frames.frame_from_options({"format": f"@{path}", "encoding": "decimal"}, 6)
    assert frame.render([5]) == b"A5\n"
    path.write_bytes(b"\xff<Axis1a>")  # raw bytes as latin-1
    assert frames.frame_from_options({"format": f"@{path}"}, 6).render([1]) == b"\xff\x01"
    with pytest.raises(ConfigError, match="^sink: cannot read the template file"):
        frames.frame_from_options({"format": f"@{tmp_path / 'missing.txt'}"}, 6)


def test_board_presets_cite_and_render():
    smc3 = frames.load_board_preset("smc3")
    assert (smc3.baud, smc3.frame.bits, smc3.frame.encoding) == (500000, 10, "binary")
    assert smc3.startup_delay > 0 and "SMC3.ino" in smc3.source
    assert smc3.frame.template == SMC3
    m4s = frames.load_board_preset("motion4sim")
    assert m4s.frame.template == MOVER_6DOF and m4s.frame.bits == 24 and m4s.baud == 250000
    assert "motion4sim" in m4s.source
    with pytest.raises(ConfigError, match="no board preset"):
        frames.load_board_preset("no-such-board")


def test_board_preset_from_a_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('template = "<Axis1a>,<Axis2a>\\\\n"\nencoding = "decimal"\nbaud = 9600\n')
    preset = frames.load_board_preset(str(path))
    assert preset.frame.render([1, 2]) == b"1,2\n" and preset.baud == 9600
    path.write_text('template = "<Axis1a>"\nspeed = 3\n')
    with pytest.raises(ConfigError, match="unknown key 'speed'"):
        frames.load_board_preset(str(path))


def test_options_override_a_preset():
    frame = frames.frame_from_options({"preset": "smc3", "axes": "4-6", "start": "[ena]"}, 6)
    assert frame.axes == (4, 5, 6) and frame.bits == 10 and frame.start_bytes == b"[ena]"
    with pytest.raises(ConfigError, match="^sink: .*no board preset"):
        frames.frame_from_options({"preset": "nope"}, 6)
    assert frames.frame_from_options({}, 3) == frames.byte_per_axis(3)


# ----------------------------------------------------------------------------- parsing


def test_smc3_frames_parse_back_and_match_the_firmware():
    frame = FrameFormat(SMC3, bits=10)
    rng = np.random.default_rng(4)
    counts = rng.integers(0, 1024, (200, 3))
    stream = b"".join(frame.render(c) for c in counts)
    got = frame.parse(stream)
    np.testing.assert_array_equal(np.array(got), counts)
    fw = smc3_firmware_parser(stream)
    assert [v for _, v in fw] == counts.reshape(-1).tolist()
    assert [c for c, _ in fw] == ["A", "B", "C"] * 200


def test_smc3_with_values_that_look_like_its_start_and_end_bytes():
    frame = FrameFormat(SMC3, bits=10)
    assert frame.self_synchronising
    # low bytes '[' (0x5b) and ']' (0x5d): the frame's own delimiters inside values
    nasty = [[0x5B, 0x5D, 0x15B], [0x35D, 0x5B, 0x5D]]
    stream = b"".join(frame.render(c) for c in nasty * 20)
    for start in range(len(frame.render(nasty[0]))):  # every mid-frame start
        got = frame.parse(stream[start:])
        expected = (nasty * 20)[1 if start else 0 :]
        np.testing.assert_array_equal(np.array(got), np.array(expected))


def test_mover_string_resynchronises_after_a_mid_frame_start():
    frame = FrameFormat(MOVER_6DOF, bits=24)
    assert frame.sync_margin == 10  # ten value bytes would have to copy the literals
    rng = np.random.default_rng(9)
    counts = rng.integers(0, 2**24, (50, 6))
    stream = b"".join(frame.render(c) for c in counts)
    for start in (1, 2, 5, 19, 27):
        np.testing.assert_array_equal(np.array(frame.parse(stream[start:])), counts[1:])


def test_streaming_parser_garbage_and_split_reads():
    frame = FrameFormat("A<Axis1a>B<Axis2a>C<Axis3a>\n", encoding="decimal")
    counts = [[0, 1, 255], [10, 200, 7], [255, 255, 255]] * 10
    stream = b"\x00\xffjunk\nA1B" + b"".join(frame.render(c) for c in counts) + b"A12B"
    rnd = random.Random(3)
    parser, got, pos = FrameParser(frame), [], 0
    while pos < len(stream):
        step = rnd.randint(1, 7)
        got += parser.feed(stream[pos : pos + step])
        pos += step
    np.testing.assert_array_equal(np.array(got), np.array(counts))
    assert parser.frames == 30 and parser.skipped >= 10
    assert parser.flush() == []  # "A12B" never completed


def test_parse_is_strict_about_what_render_cannot_produce():
    hexf = FrameFormat("X<Axis1a>;", bits=12, encoding="hex")
    assert hexf.parse(b"X0ff;") == []  # lower case
    assert hexf.parse(b"X0FF;")[0].tolist() == [255]
    dec = FrameFormat("X<Axis1a>;", encoding="decimal")
    assert dec.parse(b"X007;X256;X7;") == [np.array([7])]
    padded = FrameFormat("X<Axis1a>;", encoding="decimal", pad=2)
    assert [c.tolist() for c in padded.parse(b"X7;X07;X007;X100;")] == [[7], [100]]
    tenbit = FrameFormat("<Axis1a>", bits=10)
    assert tenbit.parse(b"\x04\x00") == []  # 1024 > 1023


def test_unparsable_decimal_templates_are_refused_for_parsing_only():
    frame = FrameFormat("<Axis1a><Axis2a>", encoding="decimal")
    assert frame.render([1, 23]) == b"123"
    with pytest.raises(ConfigError, match="cannot be parsed back"):
        frame.parse(b"123")
    with pytest.raises(ConfigError, match="cannot be parsed back"):
        FrameFormat("<Axis1a>0", encoding="decimal").parse(b"10")
    fixed = FrameFormat("<Axis1a><Axis2a>", encoding="decimal", pad=3)  # fixed width: fine
    assert fixed.parse(fixed.render([1, 23]))[0].tolist() == [1, 23]


def test_a_repeated_axis_must_repeat_its_value():
    frame = FrameFormat("S<Axis1a><Axis1a>E", bits=8)
    assert frame.parse(b"S\x05\x05E")[0].tolist() == [5]
    assert frame.parse(b"S\x05\x06E") == []


def test_trailing_decimal_value_ends_with_the_data():
    frame = FrameFormat("#<Axis1a>", encoding="decimal")
    parser = FrameParser(frame)
    assert [c.tolist() for c in parser.feed(b"#1#22#3")] == [[1], [22]]
    assert [c.tolist() for c in parser.flush()] == [[3]]


# ----------------------------------------------------------------------------- round trip property

_LITERALS = st.sampled_from([b"[", b"]", b"A", b"B", b"\xff", b"\n\r", b",", b"#", b"+", b"%", b"0"])


@st.composite
def frame_and_counts(draw):
    bits = draw(st.integers(1, 24))
    encoding = draw(st.sampled_from(frames.ENCODINGS))
    pad = draw(st.integers(0, 9)) if encoding == "decimal" else 0
    byteorder = draw(st.sampled_from(["big", "little"]))
    n_axes = draw(st.integers(1, 6))
    parts = []
    if draw(st.booleans()):
        parts.append(draw(_LITERALS))
    for axis in draw(st.permutations(range(1, n_axes + 1))):
        parts.append(f"<Axis{axis}a>".encode())
        if draw(st.booleans()):
            parts.append(draw(_LITERALS))
    template = b"".join(parts).decode("latin-1")
    frame = FrameFormat(template, bits=bits, encoding=encoding, pad=pad, byteorder=byteorder)
    try:
        frame._check_parsable()
    except ConfigError:
        frame = FrameFormat(template, bits=bits, encoding=encoding, pad=len(str(2**bits - 1)), byteorder=byteorder)
    counts = draw(st.lists(st.lists(st.integers(0, 2**bits - 1), min_size=n_axes, max_size=n_axes), min_size=1))
    return frame, counts


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(frame_and_counts(), st.randoms(use_true_random=False))
def test_render_parse_round_trip(case, rnd):
    frame, counts = case
    stream = b"".join(frame.render(c) for c in counts)
    expected = [[c[a - 1] for a in frame.axes] for c in counts]
    assert [x.tolist() for x in frame.parse(stream)] == expected
    # The same, fed in random pieces.
    parser, got, pos = FrameParser(frame), [], 0
    while pos < len(stream):
        step = rnd.randint(1, 9)
        got += parser.feed(stream[pos : pos + step])
        pos += step
    got += parser.flush()
    assert [x.tolist() for x in got] == expected
    # A self-synchronising frame is found from any starting byte.
    if frame.self_synchronising and len(counts) > 1 and frame.frame_length > 1:
        length = frame.frame_length
        cut = rnd.randint(1, length - 1)
        assert [x.tolist() for x in frame.parse(stream[cut:])] == expected[1:]


@settings(max_examples=100, deadline=None)
@given(st.lists(st.lists(st.integers(0, 1023), min_size=6, max_size=6), min_size=1, max_size=20))
def test_two_smc3_boards_round_trip_through_the_firmware(rows):
    first = FrameFormat(SMC3, bits=10)
    second = first.remap([4, 5, 6])
    for board, cols in ((first, slice(0, 3)), (second, slice(3, 6))):
        stream = b"".join(board.render(r) for r in rows)
        values = [v for _, v in smc3_firmware_parser(stream)]
        assert values == [v for r in rows for v in r[cols]]
        assert [x.tolist() for x in board.parse(stream)] == [r[cols] for r in rows]


def test_value_widths():
    assert FrameFormat("<Axis1a>", bits=10).value_width == 2
    assert FrameFormat("<Axis1a>", bits=24).value_width == 3
    assert FrameFormat("<Axis1a>", bits=24, encoding="hex").value_width == 6
    assert FrameFormat("<Axis1a>", bits=8, encoding="decimal").value_width is None
    assert FrameFormat("<Axis1a>", bits=8, encoding="decimal", pad=3).value_width == 3
    assert math.ceil(13 / 8) == FrameFormat("<Axis1a>", bits=13).value_width


@pytest.mark.parametrize("name", frames.board_preset_names())
def test_every_board_preset_round_trips(name):
    preset = frames.load_board_preset(name)
    assert preset.description and preset.source and preset.baud
    frame = preset.frame
    counts = np.random.default_rng(5).integers(0, frame.top + 1, (20, frame.axes_used))
    stream = frame.start_bytes + b"".join(frame.render(c) for c in counts)
    np.testing.assert_array_equal(np.array(frame.parse(stream)), counts[:, [a - 1 for a in frame.axes]])


# ----------------------------------------------------------------------------- the fast path is the reference


def reference_render(frame: FrameFormat, counts) -> bytes:
    """The frame as the module docstring defines it, one segment at a time (the pre-issue-13 renderer)."""
    width = math.ceil(frame.bits / (8 if frame.encoding == "binary" else 4))
    out = b""
    for seg in frame._segments:
        if isinstance(seg, bytes):
            out += seg
            continue
        count = int(counts[seg])
        if frame.encoding == "binary":
            out += count.to_bytes(width, frame.byteorder)
        elif frame.encoding == "decimal":
            out += str(count).zfill(frame.pad).encode("ascii")
        else:
            out += format(count, "X").zfill(width).encode("ascii")
    return out


def every_format():
    """Every bit depth 1-24 in every encoding (both byte orders, decimal with and without pad)."""
    template = "%<Axis3a>x<Axis1a><Axis2a>%%d<255><Axis3a>;"  # '%' literals, adjacent and repeated values
    for bits in range(1, frames.MAX_BITS + 1):
        for byteorder in ("big", "little"):
            yield FrameFormat(template, bits=bits, byteorder=byteorder)
        yield FrameFormat(template, bits=bits, encoding="hex")
        for pad in (0, 3, len(str(2**bits - 1))):
            yield FrameFormat(template, bits=bits, encoding="decimal", pad=pad)


def test_render_equals_the_reference_for_every_bit_depth_and_encoding():
    gen = random.Random(13)
    for frame in every_format():
        top = frame.top
        for counts in [[0, 0, 0], [top, top, top], [0, top, 1 % (top + 1)]] + [
            [gen.randint(0, top) for _ in range(3)] for _ in range(40)
        ]:
            assert frame.render(counts) == reference_render(frame, counts), (frame, counts)
            assert frame.render(np.array(counts)) == reference_render(frame, counts)


def test_renderer_equals_to_counts_then_the_reference():
    """FrameRenderer maps values as ActuatorRange.to_counts does (NumPy), byte for byte."""
    rng = frames.ActuatorRange([0.31, -1.0, 1.0e-3], [0.97, 2.5, 4.0e-3])
    gen = np.random.default_rng(13)
    lo, span = rng.minimum, rng.maximum - rng.minimum
    for frame in every_format():
        render = frames.FrameRenderer(frame, rng)
        top = frame.top
        k = gen.integers(0, top + 1, size=(8, 3))
        values = np.concatenate(
            [
                gen.uniform(lo - 0.2 * span, rng.maximum + 0.2 * span, size=(40, 3)),  # inside and clipped
                lo + (k + 0.5) / top * span,  # near the half counts, where rounding decides
                lo + k / top * span,
                [lo, rng.maximum, lo - 1e9, rng.maximum + 1e9],
            ]
        )
        expected = [reference_render(frame, c) for c in rng.to_counts(values, frame.bits)]
        assert [render(v) for v in values] == expected, frame
        assert frames.render_frame(frame, rng, values[0].tolist()) == expected[0]  # a list
        assert render(values[1].astype(np.float32)) == reference_render(
            frame, rng.to_counts(values[1].astype(np.float32), frame.bits)
        )


def test_renderer_refuses_what_the_safety_stage_never_sends():
    rng = frames.ActuatorRange([0.0] * 6, [1.0] * 6)
    render = frames.FrameRenderer(frames.byte_per_axis(3), rng)  # a board on actuators 1-3 only
    for bad, message in [(math.nan, "actuator 5 value is nan"), (-math.inf, "actuator 5 value is -inf")]:
        with pytest.raises(DataError, match=message):  # also an actuator the board does not drive
            render(np.array([0.5, 0.5, 0.5, 0.5, bad, 0.5]))
    with pytest.raises(DataError, match=r"expected 6 actuator values, got shape \(5,\)"):
        render(np.full(5, 0.5))
    with pytest.raises(DataError, match=r"got shape \(1, 6\)"):
        render(np.full((1, 6), 0.5))
    with pytest.raises(ConfigError, match="Axis4a"):
        frames.FrameRenderer(frames.byte_per_axis(4), frames.ActuatorRange([0.0] * 3, [1.0] * 3))
    # Finite values whose sum overflows are not refused.
    wide = frames.ActuatorRange([0.0] * 6, [1e308] * 6)
    big = np.array([9e307, 8e307, 7e307, 6e307, 5e307, 4e307])
    assert not math.isfinite(big.tolist()[0] + sum(big.tolist()[1:]))
    with np.errstate(over="ignore"):  # to_counts' own sum overflows too
        expected = bytes(wide.to_counts(big, 8).tolist())
    assert frames.FrameRenderer(frames.byte_per_axis(6), wide)(big) == expected
