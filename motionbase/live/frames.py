r"""Controller frames: the bytes a motion board expects, rendered and parsed back.

Controllers count, they do not measure: each actuator's value is mapped
linearly onto the controller's count range through the rig's limits
(:class:`ActuatorRange`): ``min → 0``, ``max → 2^bits − 1``, rounded to the
nearest count.  A :class:`FrameFormat` turns the counts into a frame and
(:meth:`FrameFormat.parse`, :class:`FrameParser`) frames back into counts, for
the rig emulator.

Templates as users paste them
-----------------------------
A template is the output string of SimTools or FlyPT Mover:

``<AxisNa>``
    the value of actuator N (1-based; SimTools' axis set "a" is one complete
    value, however many bytes or digits it takes);
``<NNN>``
    one raw byte, decimal 0-255: ``<255>``, ``<13>``, ``<10>`` (SimTools, Mover);
``<hh>``, ``<0xhh>``
    one raw byte in hex.  motion4sim's serial-command page writes
    ``<f9><f9> (hex) or <249><249> (decimal)``, so the rule that keeps both
    unambiguous is: **all digits → decimal**; exactly two hex digits with at
    least one letter ``a-f`` (``<f9>``, ``<0A>``), or a ``0x`` prefix
    (``<0x10>``), → hex.  ``<10>`` is byte 10, never 16; write ``<0x10>`` for 16.
    Any other ``<...>`` text is sent as it is (``<abc>`` is five characters);
    ``<256>`` and ``<Axis1b>`` are errors.
everything else
    sent as its latin-1 byte.

Start and stop strings (sent once when the sink opens and closes) take the
same byte tokens, but no ``<AxisNa>``.  Text typed into a URL, a board preset
or a template file may also use the escapes ``\n``, ``\r``, ``\t``, ``\\`` and
``\xNN`` (:func:`unescape`); they are resolved before the tokens, so
``\x3c255>`` is the token ``<255>``.

Bit depths and encodings
------------------------
``bits`` is 1 to 24 (8, 10, 12, 16 and 24 in practice).  Each value is encoded as

``binary`` (the default)
    raw bytes: ``ceil(bits/8)`` of them, most significant first
    (``byteorder="little"`` for the other way) — 1 byte up to 8 bits, 2 up to
    16 (SMC3's 10-bit "hi, lo"), 3 up to 24 (motion4sim's 24-bit axes).
    Binary is the default because the boards SimTools and Mover drive (SMC3,
    motion4sim, AMC-style Arduinos) read bytes; an ASCII board must ask for
    ``decimal`` or ``hex``.
``decimal``
    ASCII digits, no sign; ``pad`` zero-pads to at least that width;
``hex``
    ASCII upper-case hex, zero-padded to ``ceil(bits/4)`` digits.

Parsing back
------------
:meth:`FrameFormat.parse` finds every complete frame in a buffer and
:class:`FrameParser` does the same on a stream, across reads.  Both are the
exact inverse of :meth:`FrameFormat.render`: only what ``render`` can produce
is accepted (a binary value above ``2^bits − 1``, lower-case hex, a decimal
with a leading zero beyond ``pad`` are not frames).  Bytes that do not start
a frame are skipped one at a time, so garbage, a start string or a stream that
begins mid-frame cost at most one frame.

A template of fixed length (binary, hex, or decimal with ``pad`` ≥ the widest
value) is *self-synchronising* (:attr:`FrameFormat.self_synchronising`) when
no shift of its literal bytes inside a run of back-to-back frames fits the
bytes actually there: SMC3's ``[A hi lo][B hi lo][C hi lo]`` is (at every
shift some ``[``, ``]`` or letter lands on a different literal, or on a 10-bit
high byte, which is at most 3).  Then a match is always a
true frame, whatever byte the stream starts at.  Otherwise
:attr:`FrameFormat.sync_margin` says how many value bytes would have to copy
the literals exactly for a frame to fit off its true start: 10 for
motion4sim's ``<255><255>…000000<10><13>``, 0 for ``byte_per_axis`` (no literal
at all).  Such a template is parsed at the first offset that fits and stays
in step as long as frames arrive back to back; a stream that starts mid-frame
(or a burst of garbage) can lock it onto a wrong offset only if the values
happen to copy the literals, and at the first frame that does not fit it
searches again from the next byte.  No parser can do better: with constant
values equal to the literals the stream looks the same at both offsets.

Decimal values of variable width end at the first non-digit, so a
variable-width decimal value must be followed by a literal that is not a digit (``A<Axis1a>B…\n``; after
the last value, the next frame's first byte counts); a template that breaks
this renders, but :meth:`FrameFormat.parse` refuses it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from motionbase.errors import ConfigError, DataError
from motionbase.presets import load_toml, preset_names

if TYPE_CHECKING:  # annotations only: rigs are read by duck typing
    from motionbase.platform.rig import StewartRig
    from motionbase.rotary.rig import RotaryRig

__all__ = [
    "ENCODINGS",
    "MAX_BITS",
    "ActuatorRange",
    "BoardPreset",
    "board_preset_names",
    "FrameFormat",
    "FrameParser",
    "FrameRenderer",
    "byte_per_axis",
    "expand_bytes",
    "frame_from_options",
    "load_board_preset",
    "parse_axes",
    "read_template_file",
    "render_frame",
    "unescape",
]

ENCODINGS = ("binary", "decimal", "hex")
MAX_BITS = 24
_TOKEN = re.compile(r"<(Axis[^<>]*|\d+|0[xX][0-9A-Fa-f]+|[0-9A-Fa-f]{2})>")
_PLACEHOLDER = re.compile(r"Axis(\d+)a")
_ESCAPE = re.compile(r"\\(x[0-9A-Fa-f]{2}|[nrt\\])")
_HEX_DIGITS = frozenset(b"0123456789ABCDEF")
_DEC_DIGITS = frozenset(b"0123456789")
_NEED_MORE = object()
_FLOAT64 = np.dtype(np.float64)


def unescape(text: str) -> str:
    r"""Resolve ``\n``, ``\r``, ``\t``, ``\\`` and ``\xNN`` in text typed into a URL or a file."""

    def one(match: re.Match) -> str:
        code = match.group(1)
        return {"n": "\n", "r": "\r", "t": "\t", "\\": "\\"}.get(code) or chr(int(code[1:], 16))

    return _ESCAPE.sub(one, text)


def _latin1(text: str, field_name: str) -> bytes:
    try:
        return text.encode("latin-1")
    except UnicodeEncodeError:
        raise ConfigError(f"{field_name}: only characters 0-255 can be sent to a controller") from None


def _byte_token(body: str, field_name: str) -> int | None:
    """The byte of a ``<...>`` token body, or None when the body is an axis tag."""
    if body.startswith("Axis"):
        return None
    if body.isdigit():
        value = int(body)
    elif body[:2] in ("0x", "0X"):
        value = int(body[2:], 16)
    else:  # exactly two hex digits, the regex saw to it; a letter among them, or it were all digits
        value = int(body, 16)
    if value > 255:
        raise ConfigError(f"{field_name}: byte token <{body}> is above 255")
    return value


def _tokenize(text: str, field_name: str, axes_allowed: bool) -> list[bytes | int]:
    """Literal byte strings and 0-based axis indices, in order (adjacent literals joined)."""
    out: list[bytes | int] = []

    def literal(chunk: bytes) -> None:
        if not chunk:
            return
        if out and isinstance(out[-1], bytes):
            out[-1] += chunk
        else:
            out.append(chunk)

    pos = 0
    for match in _TOKEN.finditer(text):
        literal(_latin1(text[pos : match.start()], field_name))
        body = match.group(1)
        byte = _byte_token(body, field_name)
        if byte is not None:
            literal(bytes([byte]))
        else:
            tag = _PLACEHOLDER.fullmatch(body)
            if tag is None or int(tag.group(1)) < 1:
                raise ConfigError(f"{field_name}: unknown placeholder {match.group(0)!r} (use <Axis1a>, <Axis2a>, ...)")
            if not axes_allowed:
                raise ConfigError(f"{field_name}: {match.group(0)} is only allowed in the frame template")
            out.append(int(tag.group(1)) - 1)
        pos = match.end()
    literal(_latin1(text[pos:], field_name))
    return out


def expand_bytes(text: str, field_name: str = "frame start") -> bytes:
    """The bytes of a start or stop string: byte tokens (``<255>``, ``<f9>``) resolved, no axes."""
    return b"".join(_tokenize(text, field_name, axes_allowed=False))


def _check_bits(bits: int) -> int:
    if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)) or not 1 <= bits <= MAX_BITS:
        raise ConfigError(f"bits must be an integer 1-{MAX_BITS} (8, 10, 12, 16 or 24 usually), got {bits!r}")
    return int(bits)


# ----------------------------------------------------------------------------- counts


@dataclass(frozen=True, eq=False)
class ActuatorRange:
    """Per-actuator value range mapped onto the controller's counts (SI units)."""

    minimum: np.ndarray
    maximum: np.ndarray

    def __post_init__(self) -> None:
        lo = np.array(self.minimum, dtype=float).reshape(-1)
        hi = np.array(self.maximum, dtype=float).reshape(-1)
        if lo.shape != hi.shape or lo.size == 0:
            raise ConfigError("actuator range: minimum and maximum need the same, non-zero length")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
            raise ConfigError("actuator range: minimum must be finite and below a finite maximum")
        lo.setflags(write=False)
        hi.setflags(write=False)
        object.__setattr__(self, "minimum", lo)
        object.__setattr__(self, "maximum", hi)

    @classmethod
    def from_rig(cls, rig: StewartRig | RotaryRig) -> ActuatorRange:
        """Lengths ``[min_length, max_length]`` of a Stewart rig, angles of a rotary rig (rad)."""
        if getattr(rig, "kind", None) == "stewart":
            return cls(rig.limits.min_length, rig.limits.max_length)
        if getattr(rig, "kind", None) == "rotary":
            return cls([a.min_angle for a in rig.axes], [a.max_angle for a in rig.axes])
        raise ConfigError(f"actuator range: cannot read limits from {rig!r}")

    @property
    def n_actuators(self) -> int:
        return int(self.minimum.shape[0])

    def to_counts(self, values: ArrayLike, bits: int) -> np.ndarray:
        """Counts ``round((x − min)/(max − min) · (2^bits − 1))``, clipped to ``[0, 2^bits − 1]``.

        ``values`` has shape ``(..., n)``.  One frame at a time, :class:`FrameRenderer`
        computes the same counts in plain Python (a sink's per-tick path).

        Raises
        ------
        DataError
            Wrong number of values, or a non-finite one (the safety stage never sends one).
        """
        x = np.asarray(values, dtype=float)
        if x.shape[-1:] != self.minimum.shape:
            raise DataError(f"sink: expected {self.n_actuators} actuator values, got shape {x.shape}")
        if not math.isfinite(x.sum()) and not np.isfinite(x).all():  # the sum: one cheap test per tick
            bad = np.argwhere(~np.isfinite(x))[0]
            raise DataError(f"sink: actuator {int(bad[-1]) + 1} value is {x[tuple(bad)]}; refusing to send it")
        top = (1 << _check_bits(bits)) - 1
        scaled = (x - self.minimum) / (self.maximum - self.minimum) * top
        np.rint(scaled, out=scaled)
        return scaled.clip(0, top, out=scaled).astype(np.int64)

    def from_counts(self, counts: ArrayLike, bits: int) -> np.ndarray:
        """Values at the given counts (the inverse of :meth:`to_counts` up to rounding)."""
        top = (1 << _check_bits(bits)) - 1
        return self.minimum + np.asarray(counts, dtype=float) / top * (self.maximum - self.minimum)


# ----------------------------------------------------------------------------- frame format


@dataclass(frozen=True)
class FrameFormat:
    """A controller's frame: template, bit depth, value encoding, start and stop strings.

    Parameters
    ----------
    template
        SimTools/Mover output string (module docstring): ``<AxisNa>``, byte tokens, literal text.
    bits
        Bit depth of every value, 1-24.
    encoding
        ``"binary"`` (default), ``"decimal"`` or ``"hex"``.
    pad
        Zero-padded width of decimal values (0: no padding).
    byteorder
        ``"big"`` (most significant byte first, default) or ``"little"``, binary only.
    start, stop
        Sent once when the sink opens and closes (byte tokens allowed).
    """

    template: str
    bits: int = 8
    encoding: str = "binary"
    pad: int = 0
    byteorder: str = "big"
    start: str = ""
    stop: str = ""
    _segments: tuple = field(init=False, repr=False, compare=False)
    _pattern: bytes = field(init=False, repr=False, compare=False)
    _slots: tuple = field(init=False, repr=False, compare=False)
    _wide: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _check_bits(self.bits)
        if self.encoding not in ENCODINGS:
            raise ConfigError(f"frame encoding must be one of {', '.join(ENCODINGS)}, got {self.encoding!r}")
        if self.byteorder not in ("big", "little"):
            raise ConfigError(f"frame byteorder must be 'big' or 'little', got {self.byteorder!r}")
        if isinstance(self.pad, bool) or not isinstance(self.pad, int) or not 0 <= self.pad <= 10:
            raise ConfigError(f"frame pad must be an integer 0-10, got {self.pad!r}")
        segments = _tokenize(self.template, "frame template", axes_allowed=True)
        if not any(isinstance(s, int) for s in segments):
            raise ConfigError("frame template has no <AxisNa> placeholder")
        expand_bytes(self.start, "frame start")
        expand_bytes(self.stop, "frame stop")
        object.__setattr__(self, "_segments", tuple(segments))
        # Rendering is one ``pattern % values``: literals with '%' doubled, one directive per value.
        width = math.ceil(self.bits / (8 if self.encoding == "binary" else 4))
        if self.encoding == "binary":
            directive = b"%c" if width == 1 else b"%s"  # a byte, or the count's to_bytes
        elif self.encoding == "decimal":
            directive = b"%0" + str(self.pad).encode() + b"d" if self.pad else b"%d"  # as str(c).zfill(pad)
        else:
            directive = b"%0" + str(width).encode() + b"X"  # as format(c, "X").zfill(width)
        pattern = b"".join(s.replace(b"%", b"%%") if isinstance(s, bytes) else directive for s in segments)
        object.__setattr__(self, "_pattern", pattern)
        object.__setattr__(self, "_slots", tuple(s for s in segments if isinstance(s, int)))
        object.__setattr__(self, "_wide", width if self.encoding == "binary" and width > 1 else 0)

    # -- shape

    @property
    def axes(self) -> tuple[int, ...]:
        """Sorted 1-based numbers of the actuators the template uses."""
        return tuple(sorted({s + 1 for s in self._segments if isinstance(s, int)}))

    @property
    def axes_used(self) -> int:
        """Highest actuator number in the template."""
        return self.axes[-1]

    @property
    def top(self) -> int:
        """Largest count, ``2^bits − 1``."""
        return (1 << self.bits) - 1

    @property
    def value_width(self) -> int | None:
        """Bytes one value takes, or None for decimal values of variable width."""
        if self.encoding == "binary":
            return math.ceil(self.bits / 8)
        if self.encoding == "hex":
            return math.ceil(self.bits / 4)
        digits = len(str(self.top))
        return self.pad if self.pad >= digits else None

    @property
    def frame_length(self) -> int | None:
        """Bytes of one frame, or None when decimal values make it vary."""
        width = self.value_width
        if width is None:
            return None
        return sum(len(s) if isinstance(s, bytes) else width for s in self._segments)

    def remap(self, axes: Sequence[int]) -> FrameFormat:
        """The same frame with the template's actuators (in ascending order) renumbered to ``axes``.

        A 3-axis board preset on actuators 4-6 of a 6-DOF rig: ``frame.remap([4, 5, 6])``.
        """
        own = self.axes
        if len(axes) != len(own):
            raise ConfigError(
                f"axes: the template uses {len(own)} actuators ({_axis_list(own)}), "
                f"got {len(axes)} ({_axis_list(axes)})"
            )
        mapping = dict(zip(own, (int(a) for a in axes)))

        def one(match: re.Match) -> str:
            tag = _PLACEHOLDER.fullmatch(match.group(1))
            return f"<Axis{mapping[int(tag.group(1))]}a>" if tag else match.group(0)

        return replace(self, template=_TOKEN.sub(one, self.template))

    # -- rendering

    def render(self, counts: Iterable[int]) -> bytes:
        """The frame for integer ``counts`` (one per actuator of the rig, index 0 = actuator 1).

        Raises
        ------
        DataError
            Fewer counts than the template's highest actuator, or a count outside ``[0, 2^bits − 1]``.
        """
        counts = counts.tolist() if isinstance(counts, np.ndarray) else [int(c) for c in counts]
        if len(counts) < self.axes_used:
            raise DataError(f"frame needs {self.axes_used} actuator values, got {len(counts)}")
        if min(counts) < 0 or max(counts) > self.top:
            raise DataError(f"frame counts must be 0-{self.top} at {self.bits} bits, got {counts}")
        return self._fill([counts[k] for k in self._slots])

    def _fill(self, values: list[int]) -> bytes:
        """The frame for the counts of its value slots, in template order (checked by the caller)."""
        width = self._wide
        if width:
            order = self.byteorder
            values = [c.to_bytes(width, order) for c in values]
        return self._pattern % tuple(values)

    @property
    def start_bytes(self) -> bytes:
        return expand_bytes(self.start, "frame start")

    @property
    def stop_bytes(self) -> bytes:
        return expand_bytes(self.stop, "frame stop")

    # -- parsing

    def _check_parsable(self) -> None:
        if self.value_width is not None:
            return
        segs = self._segments
        for k, seg in enumerate(segs):
            if isinstance(seg, int):
                nxt = segs[(k + 1) % len(segs)]  # after the last value: the next frame's start
                if isinstance(nxt, int) or nxt[0] in _DEC_DIGITS:
                    raise ConfigError(
                        f"frame template: decimal <Axis{seg + 1}a> is followed by "
                        f"{'another value' if isinstance(nxt, int) else 'a digit'}, so frames cannot be parsed "
                        f"back; put a non-digit between them or set pad={len(str(self.top))}"
                    )

    def _match(self, buf: bytes | bytearray, pos: int, final: bool):
        """``(end, counts)`` of a frame starting at ``pos``; None if none starts there; _NEED_MORE."""
        n = len(buf)
        values: dict[int, int] = {}
        width = self.value_width
        top = self.top
        segs = self._segments
        for k, seg in enumerate(segs):
            if isinstance(seg, bytes):
                end = pos + len(seg)
                if end > n:
                    return _NEED_MORE if seg.startswith(bytes(buf[pos:n])) else None
                if buf[pos:end] != seg:
                    return None
                pos = end
                continue
            if width is None:  # decimal of variable width: the digit run
                end = pos
                limit = min(n, pos + len(str(top)) + 1)
                while end < limit and buf[end] in _DEC_DIGITS:
                    end += 1
                if end == n and not (final and k == len(segs) - 1):
                    if end - pos <= len(str(top)):
                        return _NEED_MORE
                text = bytes(buf[pos:end])
                if not text:
                    return None
                value = int(text)
                if str(value).zfill(self.pad).encode() != text:
                    return None
            else:
                end = pos + width
                if self.encoding == "binary":
                    if end > n:
                        return _NEED_MORE
                    value = int.from_bytes(buf[pos:end], self.byteorder)
                else:
                    chunk = bytes(buf[pos : min(end, n)])
                    digits = _HEX_DIGITS if self.encoding == "hex" else _DEC_DIGITS
                    if any(b not in digits for b in chunk):
                        return None
                    if end > n:
                        return _NEED_MORE
                    value = int(chunk, 16 if self.encoding == "hex" else 10)
            if value > top:
                return None
            if values.setdefault(seg, value) != value:
                return None  # one actuator twice in the template, with two values
            pos = end
        return pos, np.array([values[a - 1] for a in self.axes], dtype=np.int64)

    def parse(self, data: bytes) -> list[np.ndarray]:
        """Counts of every complete frame in ``data``, one array per frame, ordered as :attr:`axes`.

        Bytes that do not start a frame are skipped; a frame cut off at the end is dropped.

        Raises
        ------
        ConfigError
            A template that cannot be parsed back (a variable-width decimal value followed by a digit).
        """
        parser = FrameParser(self)
        return parser.feed(data) + parser.flush()

    @property
    def self_synchronising(self) -> bool:
        """True when a frame can only be found at true frame starts (module docstring)."""
        return self.sync_margin is None and self.frame_length is not None

    @property
    def sync_margin(self) -> int | None:
        """How many value bytes must equal the template's literals for a frame to fit off its true start.

        The least, over the shifts a run of back-to-back frames allows; None when
        no shift fits (:attr:`self_synchronising`) or the length varies.  0 means
        a shift always fits (no literals); motion4sim's 28-byte frame gives 10.
        """
        length = self.frame_length
        if length is None:
            return None
        allowed = self._allowed_bytes()
        literal = [int(a.sum()) == 1 for a in allowed]
        best = None
        for shift in range(1, length):
            if all((allowed[j] & allowed[(j + shift) % length]).any() for j in range(length)):
                chance = sum(literal[j] and not literal[(j + shift) % length] for j in range(length))
                best = chance if best is None else min(best, chance)
        return best

    def _allowed_bytes(self) -> list[np.ndarray]:
        """For each byte of a fixed-length frame, the values it can take (256 booleans)."""
        out = []
        width = self.value_width
        for seg in self._segments:
            if isinstance(seg, bytes):
                for b in seg:
                    mask = np.zeros(256, dtype=bool)
                    mask[b] = True
                    out.append(mask)
                continue
            for i in range(width):
                mask = np.zeros(256, dtype=bool)
                if self.encoding == "binary":
                    most = i == 0 if self.byteorder == "big" else i == width - 1
                    mask[: (self.top >> (8 * (width - 1))) + 1 if most else 256] = True
                else:
                    mask[list(_HEX_DIGITS if self.encoding == "hex" else _DEC_DIGITS)] = True
                out.append(mask)
        return out


class FrameParser:
    """Frames from a byte stream that arrives in pieces: ``feed(chunk) -> [counts, ...]``.

    Keeps the bytes of a frame that is not complete yet; skips bytes that do
    not start a frame (garbage, start strings, a mid-frame start).  Counts are
    ordered as ``frame.axes``.  ``skipped`` counts the bytes thrown away.
    """

    def __init__(self, frame: FrameFormat) -> None:
        frame._check_parsable()
        self.frame = frame
        self.skipped = 0
        self.frames = 0
        self._buf = bytearray()
        first = frame._segments[0]
        self._lead = first[:1] if isinstance(first, bytes) else None

    def feed(self, data: bytes) -> list[np.ndarray]:
        """Counts of every frame completed by ``data``."""
        self._buf += data
        return self._scan(final=False)

    def flush(self) -> list[np.ndarray]:
        """At the end of the stream: a last frame whose final decimal value ended with the data."""
        out = self._scan(final=True)
        self.skipped += len(self._buf)
        self._buf.clear()
        return out

    def _scan(self, final: bool) -> list[np.ndarray]:
        buf, pos, out = self._buf, 0, []
        n = len(buf)
        while pos < n:
            if self._lead is not None:
                nxt = buf.find(self._lead, pos)
                if nxt < 0:
                    self.skipped += n - pos
                    pos = n
                    break
                self.skipped += nxt - pos
                pos = nxt
            got = self.frame._match(buf, pos, final)
            if got is _NEED_MORE:
                break
            if got is None:
                pos += 1
                self.skipped += 1
                continue
            pos, counts = got
            out.append(counts)
        self.frames += len(out)
        del buf[:pos]
        return out


def byte_per_axis(n_axes: int) -> FrameFormat:
    """Paper 001's controller input: one unsigned byte (0–255) per axis, nothing else."""
    if isinstance(n_axes, bool) or not isinstance(n_axes, int) or n_axes < 1:
        raise ConfigError(f"byte_per_axis needs a positive number of axes, got {n_axes!r}")
    return FrameFormat("".join(f"<Axis{k}a>" for k in range(1, n_axes + 1)), bits=8, encoding="binary")


class FrameRenderer:
    """Actuator values (m or rad) → one frame's bytes, for a sink's every tick.

    Everything but the arithmetic is done once, here: the frame's byte pattern
    and, for each value in the template, its actuator's minimum and span as
    Python floats.  A call maps values to counts exactly as
    :meth:`ActuatorRange.to_counts` does (same float operations, round half to
    even, clipped) and renders them as :meth:`FrameFormat.render` does, in
    plain Python: for a handful of actuators that is several times cheaper than
    NumPy's per-call overhead.

    Parameters
    ----------
    frame
        The frame to render.
    actuator_range
        The rig's range; ``values`` carry one entry per actuator of it.

    Raises
    ------
    ConfigError
        The template uses an actuator the range does not have.
    """

    __slots__ = ("frame", "actuator_range", "_n", "_plan", "_top", "_itop")

    def __init__(self, frame: FrameFormat, actuator_range: ActuatorRange) -> None:
        n = actuator_range.n_actuators
        if frame.axes_used > n:
            raise ConfigError(f"sink: frame template uses <Axis{frame.axes_used}a> but the rig has {n} actuators")
        self.frame, self.actuator_range, self._n = frame, actuator_range, n
        lo = actuator_range.minimum.tolist()
        span = (actuator_range.maximum - actuator_range.minimum).tolist()  # the float64s to_counts divides by
        self._plan = tuple((k, lo[k], span[k]) for k in frame._slots)
        self._itop = frame.top
        self._top = float(frame.top)

    def __call__(self, values: ArrayLike) -> bytes:
        """The frame for one set of actuator values, shape ``(n_actuators,)``.

        Raises
        ------
        DataError
            Wrong number of values, or a non-finite one (the safety stage never sends one).
        """
        if values.__class__ is np.ndarray and values.dtype is _FLOAT64 and values.ndim == 1:
            xs = values.tolist()
        else:
            xs = self._as_floats(values)
        if len(xs) != self._n or not math.isfinite(sum(xs)):  # the sum: one cheap test for every value
            self._check(xs)
        top, itop = self._top, self._itop
        # round(v) if inside, else the nearest end: clip-then-round equals to_counts' round-then-clip
        counts = [
            round(v) if 0.0 < (v := (xs[k] - lo) / span * top) < top else (0 if v <= 0.0 else itop)
            for k, lo, span in self._plan
        ]
        return self.frame._fill(counts)

    def _as_floats(self, values: ArrayLike) -> list[float]:
        x = np.asarray(values, dtype=float)
        if x.ndim != 1:
            raise DataError(f"sink: expected {self._n} actuator values, got shape {x.shape}")
        return x.tolist()

    def _check(self, xs: list[float]) -> None:
        """Raise for a wrong length or the first non-finite value (a sum can also overflow: then pass)."""
        if len(xs) != self._n:
            raise DataError(f"sink: expected {self._n} actuator values, got shape ({len(xs)},)")
        for k, v in enumerate(xs):
            if not math.isfinite(v):
                raise DataError(f"sink: actuator {k + 1} value is {v}; refusing to send it")


def render_frame(frame: FrameFormat, actuator_range: ActuatorRange, values: ArrayLike) -> bytes:
    """Actuator values (m or rad) → the frame's bytes (a sink keeps a :class:`FrameRenderer` instead)."""
    return FrameRenderer(frame, actuator_range)(values)


def _axis_list(axes: Iterable[int]) -> str:
    return ", ".join(str(a) for a in axes)


def parse_axes(text: str, option: str = "sink") -> list[int]:
    """``"4-6"`` or ``"4,5,6"`` → ``[4, 5, 6]`` (1-based actuator numbers, no repeats)."""
    out: list[int] = []
    try:
        for part in text.split(","):
            lo, dash, hi = part.strip().partition("-")
            first, last = int(lo), int(hi) if dash else int(lo)
            if first < 1 or last < first:
                raise ValueError
            out.extend(range(first, last + 1))
    except ValueError:
        raise ConfigError(f"{option}: axes must look like 4-6 or 4,5,6 (1-based), got {text!r}") from None
    if len(set(out)) != len(out):
        raise ConfigError(f"{option}: axes {text!r} names an actuator twice")
    return out


def read_template_file(path: str | Path, option: str = "sink") -> str:
    r"""A template kept in a file (``format=@path``): its bytes as latin-1 text.

    One trailing line end (``\n`` or ``\r\n``) is dropped, the editor's; a frame
    that ends in a line feed writes it as ``<10>`` or ``\n``.  Escapes and tokens
    inside the file are resolved like those in a URL.
    """
    try:
        text = Path(path).read_bytes().decode("latin-1")
    except OSError as err:
        raise ConfigError(f"{option}: cannot read the template file {path}: {err}") from None
    if text.endswith("\r\n"):
        text = text[:-2]
    elif text.endswith("\n"):
        text = text[:-1]
    return text


# ----------------------------------------------------------------------------- board presets


@dataclass(frozen=True)
class BoardPreset:
    """A controller board's frame and serial settings, from ``presets/boards/NAME.toml``."""

    name: str
    frame: FrameFormat
    baud: int | None = None
    startup_delay: float = 0.0
    description: str = ""
    source: str = ""


_PRESET_KEYS = {
    "description",
    "source",
    "template",
    "bits",
    "encoding",
    "pad",
    "byteorder",
    "start",
    "stop",
    "baud",
    "startup_delay",
}


def board_preset_names() -> list[str]:
    """Names of the built-in board presets (``presets/boards/*.toml``)."""
    return preset_names("boards")


def load_board_preset(name_or_path: str | Path) -> BoardPreset:
    """A built-in board preset by name (``smc3``, ``motion4sim``) or a TOML file by path.

    Strings in the file take the template syntax (byte tokens and escapes).

    Raises
    ------
    ConfigError
        Unknown preset, a key the loader does not know, a bad value (one line naming ``preset``).
    """
    doc, where = load_toml("boards", name_or_path, "board")
    unknown = sorted(set(doc) - _PRESET_KEYS)
    if unknown:
        raise ConfigError(f"preset: {where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(_PRESET_KEYS))})")
    if "template" not in doc:
        raise ConfigError(f"preset: {where}: needs a template")
    try:
        frame = FrameFormat(
            unescape(str(doc["template"])),
            bits=doc.get("bits", 8),
            encoding=doc.get("encoding", "binary"),
            pad=doc.get("pad", 0),
            byteorder=doc.get("byteorder", "big"),
            start=unescape(str(doc.get("start", ""))),
            stop=unescape(str(doc.get("stop", ""))),
        )
    except ConfigError as err:
        raise ConfigError(f"preset: {where}: {err}") from None
    baud = doc.get("baud")
    delay = doc.get("startup_delay", 0.0)
    if baud is not None and (isinstance(baud, bool) or not isinstance(baud, int) or baud <= 0):
        raise ConfigError(f"preset: {where}: baud must be a positive integer, got {baud!r}")
    if isinstance(delay, bool) or not isinstance(delay, (int, float)) or not 0 <= delay <= 30:
        raise ConfigError(f"preset: {where}: startup_delay must be 0-30 s, got {delay!r}")
    return BoardPreset(
        name=Path(str(name_or_path)).stem,
        frame=frame,
        baud=baud,
        startup_delay=float(delay),
        description=str(doc.get("description", "")),
        source=str(doc.get("source", "")),
    )


# ----------------------------------------------------------------------------- frames from URL options

#: Query keys that describe the frame (the transport's own keys are the sinks' business).
FRAME_KEYS = ("format", "bits", "encoding", "pad", "byteorder", "start", "stop", "preset", "axes")


def _int_option(options: dict[str, str], key: str, option: str) -> int:
    try:
        return int(options[key])
    except ValueError:
        raise ConfigError(f"{option}: {key} must be an integer, got {options[key]!r}") from None


def frame_from_options(
    options: dict[str, str], n_actuators: int, option: str = "sink", preset: BoardPreset | None = None
) -> FrameFormat:
    """The frame of a sink (or the emulator's listener) from its URL options.

    ``format`` (a template, or ``@path`` to read one from a file), ``bits``,
    ``encoding``, ``pad``, ``byteorder``, ``start``, ``stop``: as
    :class:`FrameFormat`, text with escapes and byte tokens.  ``preset=NAME``
    starts from a board preset (the options given override it; pass ``preset``
    when already loaded).  ``axes=4-6`` renumbers the template's actuators (a
    3-axis board on actuators 4-6).  Without ``format`` or ``preset``: one byte
    per actuator (:func:`byte_per_axis`).

    Raises
    ------
    ConfigError
        A bad option, naming ``option``.
    """
    try:
        if preset is None and "preset" in options:
            preset = load_board_preset(options["preset"])
        if preset is not None:
            frame = preset.frame
        elif "format" in options:
            frame = FrameFormat("<Axis1a>")
        else:
            frame = byte_per_axis(n_actuators)
        changes: dict = {}
        if "format" in options:
            text = options["format"]
            changes["template"] = unescape(read_template_file(text[1:], option) if text.startswith("@") else text)
        for key in ("bits", "pad"):
            if key in options:
                changes[key] = _int_option(options, key, option)
        for key in ("encoding", "byteorder"):
            if key in options:
                changes[key] = options[key]
        for key in ("start", "stop"):
            if key in options:
                changes[key] = unescape(options[key])
        if changes:
            frame = replace(frame, **changes)
        if "axes" in options:
            frame = frame.remap(parse_axes(options["axes"], option))
    except ConfigError as err:
        message = str(err)
        raise ConfigError(message if message.startswith(option + ":") else f"{option}: {message}") from None
    return frame
