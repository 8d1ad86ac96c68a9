"""Fuzzing as a benchmark (issue 13 item 8): hostile packets into every decoder, hostile commands into the safety stage.

Run: ``python benchmarks/fuzz.py [PACKETS] [--samples N] [--seed S] [--receiver-packets N] [--quick]``
(default 10⁶ packets per decoder and 10⁶ commanded samples per rig; ``--quick`` is 20 000 of each).

**Decoders.**  One long mixed stream per decoder, one decoder instance per stream, as ``drive`` uses it:
``FGNetFDMDecoder()`` on a stream mixing net-FDM versions 24 and 25, ``RrefDecoder()``, and
``DataDecoder`` with X-Plane 11's and 12's layouts (each stream's valid packets in its own layout).
Packet classes, about 1/13 each: random bytes of length 0–1500; random bytes of a valid length;
truncated valid packets; valid packets with extra bytes; a valid header followed by garbage; one or
many used fields set to NaN, ±Inf, ±3.4e38, ±1e30, 1e20, 1e6, denormals or −0; wrong versions or
labels (0, 23, 26, 2³²−1, byte-swapped, a version/size mismatch, ``rref``, ``DATA`` ↔ ``RREF``);
1–8 bit flips of a valid packet; finite but implausible values (1e4–3.4e38); huge attitude or time
stamps; per protocol: RREF unknown, negative or duplicate indices, DATA duplicate or negative groups
and −999 slots, net-FDM random counters and clock; plausible values at the bounds (pitch ±90°,
rates near 20 rad/s, f near 30 g); valid packets.  Every returned value goes through the receiver's
plausibility gate (:class:`~motionbase.live.telemetry.udp.UdpReceiver`'s rule: the decoder's own check
when it declares ``checks_plausibility``, else :func:`~motionbase.live.telemetry.plausibility.plausible`).

Per decoder it prints: packets, **exceptions** (must be 0; a return value that is not a sample or a
marker counts as one), what came back (malformed, incomplete, implausible, samples), samples that
pass the gate, and **samples that pass the gate but break a bound** (must be 0): a non-finite field,
``|f| > 30 g``, ``|ω| > 20 rad/s``, ``|ω̇| > 200 rad/s²``, pitch beyond ±(π/2 + 1e-3) (90° in float32
plus the gate's documented rounding margin), ``|roll|``, ``|yaw| > 1e6`` rad, ``|t| > 1e10`` s; and
whether the decoder's **state stays clean**: five clean reference packets after the fuzz stream decode
to the same samples as in a fresh decoder (forces, rates, pitch and time equal to 1e-12; roll and yaw
equal modulo 2π).  Then ``--receiver-packets`` packets of the same stream go over real loopback UDP
into a :class:`UdpReceiver` polled after each datagram: its counters must add up to ``received`` and
no accepted sample may break a bound.

**Safety stage.**  ``--samples`` hostile commanded samples per rig (electric-6dof, hydraulic-6dof,
rotary-3dof) through the compiled :func:`motionbase.live.safety.run`, in runs of 10⁵ at loop rates drawn
from {60, 100, 250, 500, 1000} Hz: a random walk around neutral; uniform commands beyond the stroke;
±1e9 jumps; NaN and ±Inf mixed into rows; negative lengths; ±1e308 and denormals; square-wave slams
between the stroke ends; stale commands (an old one held) and out-of-order ones (earlier commands
replayed backwards); bad dt (NaN, 0, negative, ±Inf, tiny 1e-9–1e-5 s, huge 0.06–1e6 s, irregular 0.1–10 ms); bursts of
telemetry loss, pause, park request and e-stop with reset.  Each output is checked with the step
``h`` the kernel used (a bad dt replaced by the previous h, h ≤ max_dt; the last one is checked against
the kernel's state): crashes (0), non-finite outputs (0), outside [lower, upper] (0), and at realistic
``h ≥ 1e-4 s`` speeds ``|Δl|/h`` and accelerations ``|Δv|/h`` above the limits by more than 1e-9
relative (0), and beyond the rounding floor: the new length is rounded to its float64 ulp, so
``|Δl|/h`` carries up to 2 ulp(l)/h and ``|Δv|/h`` up to 2 ulp(l)/h² whatever the kernel does (at
``h = 1e-4 s`` on the rotary rig, angles ~0.3 rad and a_max ≈ 1 rad/s², that alone is ~1e-8 relative).
About 1 % of the dt are irregular realistic ticks of 0.1–10 ms, so that range is exercised.
Excesses at ``h < 1e-4 s`` are printed for information.  ``step`` sample by sample must equal ``run``
on the first 2 000 samples.

Seeded (``--seed``); prints the wall time.  It is a benchmark: it exits 0 and prints PASS/FAIL beside
each figure.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import socket
import struct
import sys
import time
from collections import Counter
from dataclasses import dataclass, field

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from motionbase.live import safety as sf  # noqa: E402
from motionbase.live.telemetry import plausibility as pl  # noqa: E402
from motionbase.live.telemetry.fgnetfdm import (  # noqa: E402
    PACKET_SIZE,
    VERSION_24,
    VERSION_25,
    FGNetFDMDecoder,
    encode,
    record_from_motion,
)
from motionbase.live.telemetry.sample import NO_SAMPLE, TelemetrySample  # noqa: E402
from motionbase.live.telemetry.udp import UdpReceiver  # noqa: E402
from motionbase.live.telemetry.xplane import XPLANE_11_DATA, XPLANE_12_DATA, DataDecoder, RrefDecoder  # noqa: E402
from motionbase.motion import STANDARD_GRAVITY as G  # noqa: E402
from motionbase.rigs import load_rig  # noqa: E402

try:  # the receiver's marker for values no aircraft can have (issue 13)
    from motionbase.live.telemetry.sample import IMPLAUSIBLE  # noqa: E402
except ImportError:  # pragma: no cover - before the hardened decoders
    IMPLAUSIBLE = object()

DEG = math.pi / 180.0
FT = 0.3048
TWO_PI = 2.0 * math.pi

# ----------------------------------------------------------------------------- bounds


#: Bounds a delivered sample must keep (the plausibility module's documented table, checked independently).
BOUNDS = {
    "non-finite": None,
    "|f| > 30 g": 30 * G,
    "|w| > 20 rad/s": 20.0,
    "|w_dot| > 200 rad/s^2": 200.0,
    "pitch beyond +-90 deg": math.pi / 2 + 1e-3,
    "|roll|,|yaw| > 1e6 rad": 1e6,
    "|t| > 1e10 s": 1e10,
}


def violation(s: TelemetrySample) -> str | None:
    """The first bound ``s`` breaks, or None."""
    f, w, att, wd = s.specific_force, s.angular_velocity, s.attitude, s.angular_acceleration
    values = [*f, *w, *att, s.t] + ([] if wd is None else list(wd))
    if not all(math.isfinite(v) for v in values):
        return "non-finite"
    if max(abs(v) for v in f) > BOUNDS["|f| > 30 g"]:
        return "|f| > 30 g"
    if max(abs(v) for v in w) > BOUNDS["|w| > 20 rad/s"]:
        return "|w| > 20 rad/s"
    if wd is not None and max(abs(v) for v in wd) > BOUNDS["|w_dot| > 200 rad/s^2"]:
        return "|w_dot| > 200 rad/s^2"
    if abs(att[1]) > BOUNDS["pitch beyond +-90 deg"]:
        return "pitch beyond +-90 deg"
    if max(abs(att[0]), abs(att[2])) > BOUNDS["|roll|,|yaw| > 1e6 rad"]:
        return "|roll|,|yaw| > 1e6 rad"
    if abs(s.t) > BOUNDS["|t| > 1e10 s"]:
        return "|t| > 1e10 s"
    return None


def passes_gate(decoder, sample: TelemetrySample) -> bool:
    """The receiver's rule: a decoder that checks plausibility itself is trusted, else :func:`plausible`."""
    return bool(getattr(decoder, "checks_plausibility", False)) or pl.plausible(sample)


# ----------------------------------------------------------------------------- the protocols


def flight(t: float) -> tuple[tuple, tuple, tuple]:
    """A smooth manoeuvring flight at time t: specific force m/s², body rates rad/s, attitude rad (yaw in [0, 2π))."""
    roll = 0.8 * math.sin(0.3 * t)
    pitch = 0.25 * math.sin(0.2 * t + 1.0)
    yaw = (0.05 * t + 0.3 * math.sin(0.1 * t)) % TWO_PI
    p = 0.24 * math.cos(0.3 * t)
    q = 0.05 * math.cos(0.2 * t + 1.0)
    r = 0.05 + 0.03 * math.cos(0.1 * t)
    f = (1.5 * math.sin(0.7 * t), 1.0 * math.sin(0.45 * t), -G + 0.8 * math.sin(0.9 * t))
    return f, (p, q, r), (roll, pitch, yaw)


SPECIALS_F32 = (
    math.nan,
    math.inf,
    -math.inf,
    3.4e38,
    -3.4e38,
    1e30,
    -1e30,
    1e20,
    1e6,
    1e-40,
    -1e-45,
    -0.0,
)


class Protocol:
    """Valid packets of one protocol at step k, and where their used fields are."""

    name: str
    header_len: int

    def valid(self, k: int) -> bytes:
        raise NotImplementedError

    def lengths(self) -> tuple[int, ...]:
        raise NotImplementedError

    def float_fields(self, packet: bytes) -> list[tuple[int, str]]:
        """(offset, struct format) of every used numeric field of ``packet`` (a valid one)."""
        raise NotImplementedError

    def attitude_time_fields(self, packet: bytes) -> list[tuple[int, str]]:
        raise NotImplementedError

    def wrong_version(self, packet: bytearray, rng) -> bytes:
        raise NotImplementedError

    def special(self, k: int, rng) -> bytes:
        """The protocol's own hostile class."""
        raise NotImplementedError

    def edge(self, k: int, rng) -> bytes:
        """Plausible values at the bounds."""
        raise NotImplementedError

    def decoder(self):
        raise NotImplementedError

    def reference(self) -> list[bytes]:
        """Clean packets for the state check (times far after the fuzz stream's)."""
        raise NotImplementedError


# net-FDM v24 offsets (the wire format of motionbase.live.telemetry.fgnetfdm's docstring); v25 inserts 144 bytes at 304.
_NF_PHI, _NF_RATES, _NF_ACCEL, _NF_TANKS, _NF_TIME = 36, 56, 100, 304, 356
_NF_V25_EXTRA = PACKET_SIZE[VERSION_25] - PACKET_SIZE[VERSION_24]
_F3 = struct.Struct(">3f")


class NetFdm(Protocol):
    name = "FGNetFDM v24/v25"
    header_len = 8
    POOL = 10_000

    def __init__(self) -> None:
        probe = encode(record_from_motion([1.0, 2.0, 3.0], [0.0, 0.0, 0.0], [0.1, 0.2, 0.3], cur_time=77))
        assert _F3.unpack_from(probe, _NF_PHI) == struct.unpack(">3f", struct.pack(">3f", 0.1, 0.2, 0.3))
        assert struct.unpack_from(">I", probe, _NF_TIME)[0] == 77
        self._tank_block = bytes(_NF_V25_EXTRA)
        # Valid packets come from a pool (100 s of flight): encoding one costs more than decoding it.
        self._pool = [self._v24(*flight(0.01 * k), 10 * k) for k in range(self.POOL)]
        self._pool25 = [self.to_v25(p) for p in self._pool]

    def _v24(self, f, w, att, cur_time: int) -> bytes:
        return encode(record_from_motion(f, w, att, cur_time=cur_time % 2**32))

    def to_v25(self, v24: bytes) -> bytes:
        return VERSION_25.to_bytes(4, "big") + v24[4:_NF_TANKS] + self._tank_block + v24[_NF_TANKS:]

    def valid(self, k: int) -> bytes:
        return (self._pool25 if k % 3 == 0 else self._pool)[k % self.POOL]

    def lengths(self):
        return (PACKET_SIZE[VERSION_24], PACKET_SIZE[VERSION_25])

    def _shift(self, packet: bytes) -> int:
        return _NF_V25_EXTRA if len(packet) == PACKET_SIZE[VERSION_25] else 0

    def float_fields(self, packet):
        s = self._shift(packet)
        return [(o, ">f") for base in (_NF_PHI, _NF_RATES, _NF_ACCEL) for o in (base, base + 4, base + 8)] + [
            (_NF_TIME + s, ">I")
        ]

    def attitude_time_fields(self, packet):
        return [(_NF_PHI, ">f"), (_NF_PHI + 4, ">f"), (_NF_PHI + 8, ">f"), (_NF_TIME + self._shift(packet), ">I")]

    def wrong_version(self, packet, rng):
        choice = rng.randrange(7)
        size = len(packet)
        versions = (0, 23, 26, 2**32 - 1, int.from_bytes(VERSION_24.to_bytes(4, "little"), "big"))
        if choice < len(versions):
            packet[0:4] = versions[choice].to_bytes(4, "big")
        elif choice == 5:  # version 25 in a v24-sized packet, or the other way round
            packet[0:4] = (VERSION_25 if size == PACKET_SIZE[VERSION_24] else VERSION_24).to_bytes(4, "big")
        else:
            packet[0:4] = int.from_bytes(VERSION_25.to_bytes(4, "little"), "big").to_bytes(4, "big")
        return bytes(packet)

    def special(self, k, rng):
        packet = bytearray(self.valid(k))
        s = self._shift(packet)
        # counters and the clock (the decoder ignores the counters; cur_time is the clock with a resolution)
        for off in (120, 284 + (s and 0), 304 + s):
            struct.pack_into(">I", packet, off, rng.randrange(2**32))
        struct.pack_into(">I", packet, _NF_TIME + s, rng.randrange(2**32))
        return bytes(packet)

    def edge(self, k, rng):
        f, w, att = flight(0.01 * k)
        kind = rng.randrange(4)
        if kind == 0:
            att = (att[0], math.copysign(math.pi / 2 - 1e-7, rng.gauss(0.0, 1.0)), att[2])
            w = (0.0, 0.0, 0.0)
        elif kind == 1:
            w = tuple(rng.uniform(-19.9, 19.9) for _ in range(3))
            att = (att[0], 0.0, att[2])
        elif kind == 2:
            f = tuple(rng.uniform(-29.9 * G, 29.9 * G) for _ in range(3))
        else:
            att = (math.copysign(math.pi, rng.gauss(0.0, 1.0)), att[1], TWO_PI - 1e-6)
        packet = bytearray(self._v24(f, w, att, k * 10))
        if kind == 0:  # pitch exactly ±90° as float32, Euler rates as sent
            struct.pack_into(">f", packet, _NF_PHI + 4, math.copysign(math.pi / 2, att[1]))
        return bytes(packet)

    def decoder(self):
        return FGNetFDMDecoder()  # as drive builds it (sample time = receive time)

    def reference(self):
        return [self._v24(*flight(0.01 * (10_000_000 + j)), j) for j in range(5)]


class Rref(Protocol):
    name = "RREF"
    header_len = 5
    N = 14  # the default subscription: indices 1..14

    def __init__(self) -> None:
        self._packer = struct.Struct("<5s" + "if" * self.N)

    def values(self, k: int) -> list[float]:
        t = 0.01 * k
        f, w, att = flight(t)
        return [
            -f[0] / G,  # g_axil
            f[1] / G,  # g_side
            -f[2] / G,  # g_nrml
            w[0] / DEG,
            w[1] / DEG,
            w[2] / DEG,
            -0.2 * math.sin(0.3 * t) / DEG,
            0.0,
            0.0,
            att[0] / DEG,
            att[1] / DEG,
            att[2] / DEG,
            0.0,
            100.0 + t,
        ]

    def pack(self, pairs) -> bytes:
        if len(pairs) == self.N:
            flat = [x for pair in pairs for x in pair]
            return self._packer.pack(b"RREF,", *flat)
        return b"RREF," + b"".join(struct.pack("<if", i, v) for i, v in pairs)

    def valid(self, k):
        pairs = list(enumerate(self.values(k), start=1))
        if k % 5 == 0:  # X-Plane may spread a frame over datagrams: the first half only
            pairs = pairs[:7]
        return self.pack(pairs)

    def lengths(self):
        return tuple(5 + 8 * n for n in (1, 2, 7, 14, 20, 183))

    def float_fields(self, packet):
        n = (len(packet) - 5) // 8
        return [(5 + 8 * j + 4, "<f") for j in range(n)]

    def attitude_time_fields(self, packet):
        n = (len(packet) - 5) // 8
        return [
            (5 + 8 * j + 4, "<f")
            for j in range(n)
            if struct.unpack_from("<i", packet, 5 + 8 * j)[0] in (10, 11, 12, 14)
        ]

    def wrong_version(self, packet, rng):
        labels = (b"rref,", b"RRE\0,", b"DATA@", b"RREF", b"\0\0\0\0\0")
        label = labels[rng.randrange(len(labels))]
        return label + bytes(packet[5:])

    def special(self, k, rng):
        pairs = list(enumerate(self.values(k), start=1))
        kind = rng.randrange(4)
        if kind == 0:  # unknown indices only, or mixed in
            pairs = [(rng.randrange(15, 10_000), float(rng.gauss(0.0, 1.0))) for _ in range(rng.randrange(1, 10))] + (
                pairs if rng.random() < 0.5 else []
            )
        elif kind == 1:  # negative indices
            pairs = [(-rng.randrange(1, 2**31 - 1), float(rng.gauss(0.0, 1.0) * 1e3)) for _ in range(3)] + pairs
        elif kind == 2:  # duplicate indices with different values
            j = rng.randrange(1, self.N + 1)
            pairs = pairs + [(j, float(rng.gauss(0.0, 1.0) * 10 ** rng.uniform(0, 6)))]
        else:  # shuffled order, one channel garbage
            order = rng.sample(range(len(pairs)), len(pairs))
            pairs = [pairs[i] for i in order]
            j = rng.randrange(len(pairs))
            pairs[j] = (pairs[j][0], float(rng.gauss(0.0, 1.0) * 10 ** rng.uniform(0, 8)))
        return self.pack(pairs)

    def edge(self, k, rng):
        v = self.values(k)
        kind = rng.randrange(4)
        if kind == 0:
            v[10] = math.copysign(90.0, rng.gauss(0.0, 1.0))
        elif kind == 1:
            v[3:6] = [rng.uniform(-19.9, 19.9) / DEG for _ in range(3)]
        elif kind == 2:
            v[0:3] = [rng.uniform(-29.9, 29.9) for _ in range(3)]
        else:
            v[6:9] = [rng.uniform(-199.0, 199.0) / DEG for _ in range(3)]
            v[9], v[11] = math.copysign(180.0, rng.gauss(0.0, 1.0)), 359.999
        return self.pack(list(enumerate(v, start=1)))

    def decoder(self):
        return RrefDecoder()

    def reference(self):
        return [self.pack(list(enumerate(self.values(20_000_000 + j), start=1))) for j in range(5)]


class Data(Protocol):
    header_len = 5
    GROUPS = (1, 3, 4, 16, 17)

    def __init__(self, version: int) -> None:
        self.version = version
        self.name = f"DATA X-Plane {version}"
        self._packer = struct.Struct("<5s" + "i8f" * len(self.GROUPS))

    def groups(self, k: int) -> dict[int, list[float]]:
        t = 0.01 * k
        f, w, att = flight(t)
        rates = [w[1], w[0], w[2]] if self.version == 11 else [x / DEG for x in w]
        return {
            1: [0.0, 100.0 + t, 100.0 + t, 0.0, -999.0, 0.0, 0.0, 0.0],
            3: [150.0, 150.0, 160.0, 160.0, -999.0, 170.0, 180.0, 190.0],
            4: [0.3, -999.0, 0.0, -999.0, -f[2] / G, -f[0] / G, f[1] / G, -999.0],
            16: [*rates, -999.0, -999.0, -999.0, -999.0, -999.0],
            17: [att[1] / DEG, att[0] / DEG, att[2] / DEG, att[2] / DEG, -999.0, -999.0, -999.0, -999.0],
        }

    def pack(self, groups) -> bytes:
        items = list(groups.items()) if isinstance(groups, dict) else list(groups)
        if len(items) == len(self.GROUPS):
            return self._packer.pack(b"DATA*", *[x for g, v in items for x in (g, *v)])
        return b"DATA*" + b"".join(struct.pack("<i8f", g, *v) for g, v in items)

    def valid(self, k):
        return self.pack(self.groups(k))

    def lengths(self):
        return tuple(5 + 36 * n for n in (1, 3, 5, 8, 20))

    def _slots(self, packet, used):
        out = []
        for i in range((len(packet) - 5) // 36):
            g = struct.unpack_from("<i", packet, 5 + 36 * i)[0]
            for slot in used.get(g, ()):
                out.append((5 + 36 * i + 4 + 4 * slot, "<f"))
        return out

    def float_fields(self, packet):
        return self._slots(packet, {1: (1,), 4: (4, 5, 6), 16: (0, 1, 2), 17: (0, 1, 2)})

    def attitude_time_fields(self, packet):
        return self._slots(packet, {1: (1,), 17: (0, 1, 2)})

    def wrong_version(self, packet, rng):
        labels = (b"data*", b"DAT\0*", b"RREF,", b"DATA", b"\0\0\0\0\0")
        return labels[rng.randrange(len(labels))] + bytes(packet[5:])

    def special(self, k, rng):
        items = list(self.groups(k).items())
        kind = rng.randrange(4)
        if kind == 0:  # a duplicate group
            j = rng.randrange(len(items))
            items.append((items[j][0], [float(x) for x in (rng.gauss(0.0, 100.0) for _ in range(8))]))
        elif kind == 1:  # a negative or huge group index
            items.append((-rng.randrange(1, 2**31 - 1) if rng.random() < 0.5 else rng.randrange(2**31 - 1), [0.0] * 8))
        elif kind == 2:  # −999 where the layout needs data
            g = (4, 16, 17)[rng.randrange(3)]
            for j, (gi, v) in enumerate(items):
                if gi == g:
                    v = list(v)
                    v[rng.randrange(3)] = -999.0
                    items[j] = (gi, v)
        else:  # a required group missing
            drop = (4, 16, 17)[rng.randrange(3)]
            items = [(g, v) for g, v in items if g != drop]
        return self.pack(items)

    def edge(self, k, rng):
        groups = self.groups(k)
        kind = rng.randrange(3)
        if kind == 0:
            groups[17][0] = math.copysign(90.0, rng.gauss(0.0, 1.0))
        elif kind == 1:
            groups[4][4:7] = [rng.uniform(-29.9, 29.9) for _ in range(3)]
        else:
            groups[17][1], groups[17][2] = math.copysign(180.0, rng.gauss(0.0, 1.0)), 359.999
        return self.pack(groups)

    def decoder(self):
        return DataDecoder(XPLANE_11_DATA if self.version == 11 else XPLANE_12_DATA)

    def reference(self):
        return [self.valid(30_000_000 + j) for j in range(5)]


# ----------------------------------------------------------------------------- the mutated stream

CLASSES = (
    "random bytes",
    "random, valid length",
    "truncated",
    "extra bytes",
    "header + garbage",
    "special values",
    "wrong version/label",
    "bit flips",
    "implausible finite",
    "huge attitude/time",
    "protocol-specific",
    "at the bounds",
    "valid",
)


def _set_fields(packet: bytearray, fields, rng, values) -> None:
    count = rng.randrange(1, len(fields) + 1) if rng.random() < 0.5 else 1
    for j in rng.sample(range(len(fields)), min(count, len(fields))):
        off, fmt = fields[int(j)]
        value = values()
        if fmt.endswith("I"):
            value = int(min(abs(value), 2**32 - 1)) if math.isfinite(value) else 2**32 - 1
        else:
            value = min(max(float(value), -3.4028234e38), 3.4028234e38) if math.isfinite(value) else value
        struct.pack_into(fmt, packet, off, value)


def mutated(proto: Protocol, k: int, cls: int, rng) -> bytes:
    """Packet ``k`` of the stream, of class ``cls`` (an index into :data:`CLASSES`)."""
    if cls == 0:
        return rng.randbytes(rng.randrange(0, 1501))
    if cls == 1:
        lengths = proto.lengths()
        return rng.randbytes(lengths[rng.randrange(len(lengths))])
    if cls == 10:
        return proto.special(k, rng)
    if cls == 11:
        return proto.edge(k, rng)
    valid = proto.valid(k)
    if cls == 12:
        return valid
    if cls == 2:
        return valid[: rng.randrange(0, len(valid))]
    if cls == 3:
        return valid + rng.randbytes(rng.randrange(1, 65))
    if cls == 4:
        return valid[: proto.header_len] + rng.randbytes(len(valid) - proto.header_len)
    packet = bytearray(valid)
    if cls == 5:
        _set_fields(packet, proto.float_fields(valid), rng, lambda: rng.choice(SPECIALS_F32))
    elif cls == 6:
        return proto.wrong_version(packet, rng)
    elif cls == 7:
        for _ in range(rng.randrange(1, 9)):
            bit = rng.randrange(len(packet) * 8)
            packet[bit >> 3] ^= 1 << (bit & 7)
    elif cls == 8:
        _set_fields(packet, proto.float_fields(valid), rng, lambda: rng.choice((-1, 1)) * 10 ** rng.uniform(4, 38.5))
    elif cls == 9:
        fields = proto.attitude_time_fields(valid)
        if fields:

            def huge():
                if rng.random() < 0.3:  # a plausible-looking time or angle jump
                    return rng.choice((0.99, -5.0, 1e9, 4.0 * math.pi + 0.1, 720.0))
                return rng.choice((-1, 1)) * 10 ** rng.uniform(3, 30)

            _set_fields(packet, fields, rng, huge)
    return bytes(packet)


@dataclass
class DecoderFigures:
    name: str
    packets: int = 0
    exceptions: int = 0
    first_exception: str = ""
    outcomes: Counter = field(default_factory=Counter)
    gate_passed: int = 0
    gate_violations: Counter = field(default_factory=Counter)
    returned_violations: Counter = field(default_factory=Counter)
    state_clean: bool | None = None
    state_detail: str = ""
    seconds: float = 0.0
    receiver: dict = field(default_factory=dict)


def _same_sample(a, b) -> str | None:
    """None if two samples are the same motion (roll and yaw modulo 2π), else what differs."""
    if not (isinstance(a, TelemetrySample) and isinstance(b, TelemetrySample)):
        return f"{a!r} vs {b!r}"
    for name in ("specific_force", "angular_velocity"):
        if not np.allclose(getattr(a, name), getattr(b, name), rtol=1e-12, atol=1e-12):
            return f"{name} {getattr(a, name)} vs {getattr(b, name)}"
    wa, wb = a.angular_acceleration, b.angular_acceleration
    if (wa is None) != (wb is None) or (wa is not None and not np.allclose(wa, wb, rtol=1e-12, atol=1e-12)):
        return f"angular_acceleration {wa} vs {wb}"
    if not math.isclose(a.attitude[1], b.attitude[1], rel_tol=1e-12, abs_tol=1e-12):
        return f"pitch {a.attitude[1]} vs {b.attitude[1]}"
    for j in (0, 2):
        d = a.attitude[j] - b.attitude[j]
        if not abs(d - TWO_PI * round(d / TWO_PI)) < 1e-9:
            return f"attitude[{j}] {a.attitude[j]} vs {b.attitude[j]}"
    if not math.isclose(a.t, b.t, rel_tol=1e-12, abs_tol=1e-12) or a.paused != b.paused:
        return f"t/paused {a.t}/{a.paused} vs {b.t}/{b.paused}"
    return None


def fuzz_decoder(proto: Protocol, packets: int, seed: int, receiver_packets: int) -> DecoderFigures:
    rng = random.Random(seed)
    fig = DecoderFigures(proto.name)
    decoder = proto.decoder()
    classes = [rng.randrange(len(CLASSES)) for _ in range(packets)]
    start = time.perf_counter()
    at = 0.0
    for k in range(packets):
        packet = mutated(proto, k, int(classes[k]), rng)
        at += 0.01
        fig.packets += 1
        try:
            out = decoder(packet, at)
        except Exception as err:  # noqa: BLE001 - the figure is how many
            fig.exceptions += 1
            fig.first_exception = fig.first_exception or f"{type(err).__name__}: {err} (class {CLASSES[classes[k]]})"
            continue
        if out is None:
            fig.outcomes["malformed"] += 1
        elif out is NO_SAMPLE:
            fig.outcomes["incomplete"] += 1
        elif out is IMPLAUSIBLE:
            fig.outcomes["implausible"] += 1
        elif isinstance(out, TelemetrySample):
            fig.outcomes["samples"] += 1
            bad = violation(out)
            if bad:
                fig.returned_violations[bad] += 1
            if passes_gate(decoder, out):
                fig.gate_passed += 1
                if bad:
                    fig.gate_violations[bad] += 1
        else:
            fig.exceptions += 1
            fig.first_exception = fig.first_exception or f"returned {out!r}"
    fig.seconds = time.perf_counter() - start
    # The decoder's state after the stream: clean reference packets decode as in a fresh decoder.
    fresh = proto.decoder()
    detail = None
    for j, packet in enumerate(proto.reference()):
        when = at + 1.0 + 0.01 * j
        try:
            a, b = decoder(packet, when), fresh(packet, when)
        except Exception as err:  # noqa: BLE001
            detail = f"raised {err!r}"
            break
        detail = _same_sample(a, b)
        if detail:
            break
    fig.state_clean = detail is None
    fig.state_detail = detail or ""
    if receiver_packets:
        fig.receiver = through_receiver(proto, receiver_packets, seed + 1000)
    return fig


def through_receiver(proto: Protocol, packets: int, seed: int) -> dict:
    """The same kind of stream over real loopback UDP into a UdpReceiver, polled after every datagram."""
    rng = random.Random(seed)
    classes = [rng.randrange(len(CLASSES)) for _ in range(packets)]
    receiver = UdpReceiver(proto.decoder(), port=0, host="127.0.0.1")
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    address = receiver.address
    accepted = violations = sent = 0
    try:
        for k in range(packets):
            packet = mutated(proto, k, int(classes[k]), rng)
            try:
                sender.sendto(packet, address)
            except OSError:  # an oversized or empty datagram the kernel refuses is not a receiver test
                continue
            sent += 1
            for _ in range(3):  # loopback delivers at once; a few polls absorb scheduling
                sample = receiver.poll(0.01 * k)  # the receive clock keeps pace with the packets' sample times
                if sample is not None:
                    accepted += 1
                    if violation(sample):
                        violations += 1
                if receiver.stats.received >= sent:
                    break
        for _ in range(100):
            sample = receiver.poll(0.01 * packets)
            if sample is not None:
                accepted += 1
                violations += bool(violation(sample))
            if receiver.stats.received >= sent:
                break
        stats = receiver.stats
        total = stats.outcomes_total() if hasattr(stats, "outcomes_total") else None
        return {
            "sent": sent,
            "received": stats.received,
            "outcomes_total": total,
            "accepted": accepted,
            "violations": violations,
            "locked_to": getattr(stats, "locked_to", None),
        }
    finally:
        sender.close()
        receiver.close()


# ----------------------------------------------------------------------------- the safety stage

RATES_HZ = (60.0, 100.0, 250.0, 500.0, 1000.0)
REALISTIC_H = 1e-4
REL_TOL = 1e-9


def _bursts(rng, n: int, p_start: float, mean_len: float) -> np.ndarray:
    """A boolean series of random bursts (starts with probability p_start, lengths geometric with mean_len)."""
    out = np.zeros(n, dtype=bool)
    starts = np.flatnonzero(rng.random(n) < p_start)
    lengths = rng.geometric(1.0 / mean_len, size=starts.size)
    for s, ln in zip(starts, lengths):
        out[s : s + ln] = True
    return out


def hostile_run(model: sf.SafetyModel, n: int, rate: float, rng):
    """Commands, dt and flags for one run (see the module docstring)."""
    lo, hi, neutral = model.lower, model.upper, model.neutral
    span = hi - lo
    m = model.n_actuators
    # A random walk around neutral (an Ornstein-Uhlenbeck process, half the stroke wide).
    walk = np.empty((n, m))
    x = np.zeros(m)
    noise = rng.normal(size=(n, m)) * span * 0.02
    for k in range(n):  # cheap at 1e5 x 6
        x = 0.995 * x + noise[k]
        walk[k] = x
    cmd = neutral + walk
    kind = rng.random(n)
    rows = lambda mask: np.flatnonzero(mask)  # noqa: E731
    r = rows(kind < 0.05)
    cmd[r] = rng.uniform(lo - 0.5 * span, hi + 0.5 * span, size=(r.size, m))
    r = rows((kind >= 0.05) & (kind < 0.07))
    cmd[r] = neutral + rng.choice((-1e9, 1e9), size=(r.size, m))
    r = rows((kind >= 0.07) & (kind < 0.09))
    bad = rng.random((r.size, m)) < 0.5
    sub = cmd[r]
    sub[bad] = rng.choice((np.nan, np.inf, -np.inf), size=int(bad.sum()))
    cmd[r] = sub
    r = rows((kind >= 0.09) & (kind < 0.10))
    cmd[r] = -rng.uniform(0, 10, size=(r.size, m))
    r = rows((kind >= 0.10) & (kind < 0.11))
    cmd[r] = rng.choice((1e308, -1e308, 5e-324, -5e-324, 2.2e-308), size=(r.size, m))
    # Square-wave slams between the stroke ends, stale commands held, earlier commands replayed backwards.
    for _ in range(max(1, n // 20_000)):
        s, ln, half = int(rng.integers(n)), int(rng.integers(100, 3000)), int(rng.integers(1, 200))
        idx = np.arange(s, min(n, s + ln))
        cmd[idx] = np.where(((idx - s) // half % 2 == 0)[:, None], hi + 0.01, lo - 0.01)
        s, ln = int(rng.integers(1000, n)), int(rng.integers(50, 2000))
        held = cmd[s - int(rng.integers(1, 1000))].copy()
        cmd[s : s + ln] = held
        s, ln = int(rng.integers(3000, n)), int(rng.integers(50, 2000))
        ln = min(ln, n - s)
        cmd[s : s + ln] = cmd[s - ln : s][::-1].copy()
    # dt: nominal ±2 %, then the bad ones.
    dt = (1.0 / rate) * rng.uniform(0.98, 1.02, n)
    u = rng.random(n)
    dt[u < 0.01] = np.nan
    dt[(u >= 0.01) & (u < 0.015)] = 0.0
    sel = (u >= 0.015) & (u < 0.02)
    dt[sel] = -rng.uniform(1e-6, 1.0, int(sel.sum()))
    sel = (u >= 0.02) & (u < 0.022)
    dt[sel] = rng.choice((np.inf, -np.inf), int(sel.sum()))
    sel = (u >= 0.022) & (u < 0.027)
    dt[sel] = 10 ** rng.uniform(-9, -5, int(sel.sum()))
    sel = (u >= 0.027) & (u < 0.034)
    dt[sel] = 10 ** rng.uniform(math.log10(0.06), 6, int(sel.sum()))
    sel = (u >= 0.034) & (u < 0.044)  # irregular but realistic ticks, 0.1-10 ms
    dt[sel] = 10 ** rng.uniform(-4, -2, int(sel.sum()))
    telemetry_ok = ~_bursts(rng, n, 2e-4, 0.8 * rate)
    paused = _bursts(rng, n, 1e-4, 0.5 * rate)
    park = _bursts(rng, n, 5e-5, 8.0 * rate)
    estop = _bursts(rng, n, 5e-5, 0.3 * rate)
    reset = np.zeros(n, dtype=bool)
    ends = np.flatnonzero(estop[:-1] & ~estop[1:]) + 1
    for e in ends:
        reset[e : e + int(rng.integers(1, int(0.5 * rate) + 2))] = True
    return cmd, dt, telemetry_ok, paused, park, estop, reset


def used_h(model: sf.SafetyModel, state0: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """The step the kernel integrates: a bad dt (non-finite, ≤ 0) is the previous h; h ≤ max_dt."""
    n = model.n_actuators
    good = (dt > 0) & (dt < np.inf)
    clipped = np.minimum(np.where(good, dt, 0.0), model.max_dt)
    idx = np.where(good, np.arange(dt.size), -1)
    idx = np.maximum.accumulate(idx)
    initial = float(state0[5 * n + 3])
    return np.where(idx >= 0, clipped[np.maximum(idx, 0)], initial)


@dataclass
class SafetyFigures:
    rig: str
    samples: int = 0
    crashes: int = 0
    first_crash: str = ""
    nonfinite: int = 0
    outside: int = 0
    v_viol: int = 0
    a_viol: int = 0
    v_max_rel: float = 0.0
    a_max_rel: float = 0.0
    v_beyond: int = 0
    a_beyond: int = 0
    a_viol_h_small: int = 0
    v_tiny_h: float = 0.0
    a_tiny_h: float = 0.0
    h_mismatch: int = 0
    step_vs_run: float = 0.0
    modes: Counter = field(default_factory=Counter)
    seconds: float = 0.0


def fuzz_safety(rig_name: str, samples: int, seed: int, run_length: int = 100_000) -> SafetyFigures:
    rng = np.random.default_rng(seed)
    model = sf.SafetyModel.from_rig(load_rig(rig_name))
    fig = SafetyFigures(rig_name)
    n_act = model.n_actuators
    vmax, amax = model.max_velocity, model.max_acceleration
    start = time.perf_counter()
    runs = max(1, math.ceil(samples / run_length))
    for run_index in range(runs):
        n = min(run_length, samples - run_index * run_length) if samples >= run_length else samples
        rate = float(rng.choice(RATES_HZ))
        if run_index % 3 == 2:  # take over a rig already moving
            l0 = rng.uniform(model.lower, model.upper)
            state0 = sf.initial_state(model, l0, rng.normal(size=n_act) * vmax, running=True)
        else:
            state0 = sf.initial_state(model)
        args = hostile_run(model, n, rate, rng)
        try:
            state, out, modes, _flags = sf.run(model, state0, *args)
        except Exception as err:  # noqa: BLE001 - the figure is how many
            fig.crashes += 1
            fig.first_crash = fig.first_crash or f"{type(err).__name__}: {err}"
            continue
        fig.samples += n
        for mode, count in zip(sf.MODE_NAMES, np.bincount(modes, minlength=len(sf.MODE_NAMES))):
            fig.modes[mode] += int(count)
        fig.nonfinite += int(np.sum(~np.isfinite(out)))
        fig.outside += int(np.sum((out < model.lower) | (out > model.upper)))
        h = used_h(model, state0, args[1])
        if h[-1] != state[5 * n_act + 3]:
            fig.h_mismatch += 1
        prev_l = np.vstack([state0[None, :n_act], out[:-1]])
        v = (out - prev_l) / h[:, None]
        prev_v = np.vstack([state0[None, n_act : 2 * n_act], v[:-1]])
        a = np.abs(v - prev_v) / h[:, None]
        v_rel = (np.abs(v) - vmax) / vmax
        a_rel = (a - amax) / amax
        real = h >= REALISTIC_H
        fig.v_viol += int(np.sum(v_rel[real] > REL_TOL))
        fig.a_viol += int(np.sum(a_rel[real] > REL_TOL))
        # The rounding floor: the new length is rounded (up to 2 ulp of it), so Δl/h carries 2 ulp / h and
        # Δv/h carries 2 ulp / h² (at h = 1e-4 s and |l| ~ 0.3 that alone is 1e-8 rad/s², 1e-8 of a_max = 1 rad/s²).
        ulp = 2.0 * np.spacing(np.maximum(np.abs(out), np.abs(prev_l)))
        v_floor = vmax * (1 + REL_TOL) + ulp / h[:, None]
        a_floor = amax * (1 + REL_TOL) + ulp / h[:, None] ** 2
        fig.v_beyond += int(np.sum((np.abs(v) > v_floor)[real]))
        fig.a_beyond += int(np.sum((a > a_floor)[real]))
        fig.a_viol_h_small += int(np.sum((a_rel > REL_TOL)[real & (h < 1e-3)]))
        if real.any():
            fig.v_max_rel = max(fig.v_max_rel, float(v_rel[real].max()))
            fig.a_max_rel = max(fig.a_max_rel, float(a_rel[real].max()))
        if (~real).any():
            fig.v_tiny_h = max(fig.v_tiny_h, float(v_rel[~real].max()))
            fig.a_tiny_h = max(fig.a_tiny_h, float(a_rel[~real].max()))
        if run_index == 0:  # step() sample by sample equals run()
            st, worst = state0.copy(), 0.0
            for k in range(min(2000, n)):
                st, safe, _ = sf.step(model, st, args[0][k], args[1][k], *(bool(x[k]) for x in args[2:]))
                worst = max(worst, float(np.max(np.abs(safe - out[k]))))
            fig.step_vs_run = worst
    fig.seconds = time.perf_counter() - start
    return fig


# ----------------------------------------------------------------------------- report


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def print_decoder(fig: DecoderFigures) -> None:
    o = fig.outcomes
    gv = sum(fig.gate_violations.values())
    print(
        f"\n{fig.name}: {fig.packets:,} packets in {fig.seconds:.1f} s ({fig.packets / max(fig.seconds, 1e-9):,.0f}/s)"
    )
    print(f"  exceptions                         {fig.exceptions:>10,}  {verdict(fig.exceptions == 0)}")
    if fig.first_exception:
        print(f"    first: {fig.first_exception}")
    print(
        f"  returned: malformed {o['malformed']:,}, incomplete {o['incomplete']:,}, implausible {o['implausible']:,}, "
        f"samples {o['samples']:,}"
    )
    print(f"  samples passing the gate           {fig.gate_passed:>10,}")
    print(f"  ... that break a bound             {gv:>10,}  {verdict(gv == 0)}")
    for name, count in sorted(fig.gate_violations.items()):
        print(f"    {name}: {count:,}")
    rv = sum(fig.returned_violations.values())
    if rv:
        print(
            f"  (returned samples breaking a bound, gate or not: {rv:,}: "
            + ", ".join(f"{k} {v:,}" for k, v in sorted(fig.returned_violations.items()))
            + ")"
        )
    state = "clean" if fig.state_clean else f"POISONED ({fig.state_detail})"
    print(f"  decoder state after the stream     {state:>10}  {verdict(bool(fig.state_clean))}")
    r = fig.receiver
    if r:
        sums = r["outcomes_total"] in (None, r["received"])
        print(
            f"  receiver over loopback UDP: sent {r['sent']:,}, received {r['received']:,}, counters add up: "
            f"{sums} {verdict(sums)}; accepted {r['accepted']:,}, breaking a bound {r['violations']}  "
            f"{verdict(r['violations'] == 0)}; locked to {r['locked_to']}"
        )


def print_safety(fig: SafetyFigures, model: sf.SafetyModel) -> None:
    print(f"\n{fig.rig}: {fig.samples:,} samples x {model.n_actuators} in {fig.seconds:.1f} s")
    print(f"  crashes                            {fig.crashes:>10,}  {verdict(fig.crashes == 0)}")
    if fig.first_crash:
        print(f"    first: {fig.first_crash}")
    print(f"  non-finite outputs                 {fig.nonfinite:>10,}  {verdict(fig.nonfinite == 0)}")
    print(f"  outside [lower, upper]             {fig.outside:>10,}  {verdict(fig.outside == 0)}")
    print(
        f"  |dl|/h > v_max (1e-9 rel, h>=1e-4)  {fig.v_viol:>10,}  {verdict(fig.v_viol == 0)}   "
        f"max excess {fig.v_max_rel:+.2e} rel"
    )
    print(
        f"  |dv|/h > a_max (1e-9 rel, h>=1e-4)  {fig.a_viol:>10,}  {verdict(fig.a_viol == 0)}   "
        f"max excess {fig.a_max_rel:+.2e} rel"
    )
    if fig.a_viol:
        print(f"    of which at 1e-4 <= h < 1e-3 s: {fig.a_viol_h_small:,} (1-ulp rounding of l over h²)")
    print(
        f"  beyond the rounding floor (+2 ulp(l)/h, /h²)  v {fig.v_beyond:,}, a {fig.a_beyond:,}  "
        f"{verdict(fig.v_beyond == 0 and fig.a_beyond == 0)}"
    )
    print(f"  (at h < 1e-4 s: max excess v {fig.v_tiny_h:+.2e}, a {fig.a_tiny_h:+.2e} rel: 1-ulp rounding / h)")
    print(
        f"  h the kernel used = h recomputed   {'yes' if fig.h_mismatch == 0 else 'NO'}  {verdict(fig.h_mismatch == 0)}"
    )
    print(f"  step() = run() (2000 samples)      max |diff| {fig.step_vs_run:.1e}  {verdict(fig.step_vs_run == 0.0)}")
    print("  modes: " + ", ".join(f"{m} {fig.modes.get(m, 0):,}" for m in sf.MODE_NAMES))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("packets", nargs="?", type=int, default=1_000_000, help="Mutated packets per decoder.")
    ap.add_argument("--samples", type=int, default=1_000_000, help="Hostile commanded samples per rig.")
    ap.add_argument("--receiver-packets", type=int, default=20_000, help="Packets per decoder over loopback UDP.")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="20 000 packets and samples, 2 000 over UDP.")
    args = ap.parse_args()
    if args.quick:
        args.packets, args.samples, args.receiver_packets = 20_000, 20_000, 2_000
    wall = time.perf_counter()
    print(f"fuzz: {args.packets:,} packets per decoder, {args.samples:,} commanded samples per rig, seed {args.seed}")
    print(f"packet classes (~1/{len(CLASSES)} each): {', '.join(CLASSES)}")
    protocols = (NetFdm(), Rref(), Data(11), Data(12))
    total_exc = total_viol = 0
    clean = True
    for i, proto in enumerate(protocols):
        fig = fuzz_decoder(proto, args.packets, args.seed * 100 + i, args.receiver_packets)
        print_decoder(fig)
        total_exc += fig.exceptions
        total_viol += sum(fig.gate_violations.values()) + (fig.receiver.get("violations", 0) if fig.receiver else 0)
        clean = clean and bool(fig.state_clean)
        sys.stdout.flush()
    print(f"\ndecoders: {len(protocols) * args.packets:,} packets, exceptions {total_exc} {verdict(total_exc == 0)}, "
          f"gate-passing samples breaking a bound {total_viol} {verdict(total_viol == 0)}, "
          f"states clean {verdict(clean)}")  # fmt: skip
    ok = strict = True
    for i, rig in enumerate(("electric-6dof", "hydraulic-6dof", "rotary-3dof")):
        model = sf.SafetyModel.from_rig(load_rig(rig))
        fig = fuzz_safety(rig, args.samples, args.seed * 100 + 50 + i)
        print_safety(fig, model)
        hard = fig.crashes == 0 and fig.nonfinite == 0 and fig.outside == 0 and fig.h_mismatch == 0
        ok = ok and hard and fig.v_beyond == 0 and fig.a_beyond == 0
        strict = strict and hard and fig.v_viol == 0 and fig.a_viol == 0
        sys.stdout.flush()
    print(
        f"\nsafety stage: crashes, non-finite, stroke and v/a beyond rounding {verdict(ok)}; "
        f"v/a within 1e-9 relative at every h >= 1e-4 s {verdict(strict)}"
    )
    print(f"wall time {time.perf_counter() - wall:.1f} s")


if __name__ == "__main__":
    main()
