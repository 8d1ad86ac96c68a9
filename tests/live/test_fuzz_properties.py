"""Fuzzing properties (issue 13 item 8), the small version of ``benchmarks/fuzz.py``.

- Every decoder, fed arbitrary bytes or mutated valid packets, never raises and returns only
  None, a marker or a :class:`TelemetrySample`; a sample that passes the receiver's plausibility
  gate is finite and within every bound; after any stream a clean packet decodes as in a fresh decoder.
- The safety stage, fed any commands (NaN, ±Inf, ±1e308, jumps, stale, replayed), any dt and any
  flags, never outputs a non-finite value or one outside [lower, upper], and at ``h ≥ 1e-4 s``
  never exceeds the velocity or acceleration limit beyond rounding (1e-9 relative), with ``h`` the
  step the kernel used.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from motionbase.live import safety as sf
from motionbase.live.telemetry import plausibility as pl
from motionbase.live.telemetry.fgnetfdm import FGNetFDMDecoder, encode, record_from_motion
from motionbase.live.telemetry.sample import IMPLAUSIBLE, NO_SAMPLE, TelemetrySample
from motionbase.live.telemetry.xplane import XPLANE_11_DATA, XPLANE_12_DATA, DataDecoder, RrefDecoder
from motionbase.motion import STANDARD_GRAVITY as G
from motionbase.rigs import load_rig

DEG = math.pi / 180.0
TWO_PI = 2.0 * math.pi


def flight(k: int):
    t = 0.01 * k
    f = (1.5 * math.sin(0.7 * t), math.sin(0.45 * t), -G + 0.8 * math.sin(0.9 * t))
    w = (0.24 * math.cos(0.3 * t), 0.05 * math.cos(0.2 * t), 0.05)
    att = (0.8 * math.sin(0.3 * t), 0.25 * math.sin(0.2 * t + 1), (0.05 * t) % TWO_PI)
    return t, f, w, att


def netfdm(k: int) -> bytes:
    t, f, w, att = flight(k)
    return encode(record_from_motion(f, w, att, cur_time=k))


def rref(k: int) -> bytes:
    t, f, w, att = flight(k)
    values = [-f[0] / G, f[1] / G, -f[2] / G, *(x / DEG for x in w), 0.0, 0.0, 0.0, *(x / DEG for x in att), 0.0, t]
    return b"RREF," + b"".join(struct.pack("<if", i, v) for i, v in enumerate(values, start=1))


def data(version: int):
    def make(k: int) -> bytes:
        t, f, w, att = flight(k)
        rates = (w[1], w[0], w[2]) if version == 11 else tuple(x / DEG for x in w)
        groups = {
            1: (0.0, t, t, 0.0, -999.0, 0.0, 0.0, 0.0),
            4: (0.3, -999.0, 0.0, -999.0, -f[2] / G, -f[0] / G, f[1] / G, -999.0),
            16: (*rates, -999.0, -999.0, -999.0, -999.0, -999.0),
            17: (att[1] / DEG, att[0] / DEG, att[2] / DEG, 0.0, -999.0, -999.0, -999.0, -999.0),
        }
        return b"DATA*" + b"".join(struct.pack("<i8f", g, *v) for g, v in groups.items())

    return make


#: Byte offsets of the float fields each decoder uses (net-FDM attitude, Euler rates, pilot acceleration;
#: every RREF value; DATA group 1 slot 1, group 4 slots 4-6, groups 16 and 17 slots 0-2).
_NETFDM_FIELDS = [36, 40, 44, 56, 60, 64, 100, 104, 108]
_RREF_FIELDS = [9 + 8 * j for j in range(14)]
_DATA_FIELDS = [13] + [45 + 4 * s for s in (4, 5, 6)] + [81, 85, 89, 117, 121, 125]
#: name: (a fresh decoder as drive builds it, a valid packet at step k, its used fields)
DECODERS = {
    "fgnetfdm": (FGNetFDMDecoder, netfdm, _NETFDM_FIELDS),
    "rref": (RrefDecoder, rref, _RREF_FIELDS),
    "data11": (lambda: DataDecoder(XPLANE_11_DATA), data(11), _DATA_FIELDS),
    "data12": (lambda: DataDecoder(XPLANE_12_DATA), data(12), _DATA_FIELDS),
}


def breaks_a_bound(s: TelemetrySample) -> str | None:
    f, w, att, wd = s.specific_force, s.angular_velocity, s.attitude, s.angular_acceleration
    values = [*f, *w, *att, s.t] + ([] if wd is None else list(wd))
    if not all(math.isfinite(v) for v in values):
        return "non-finite"
    if max(map(abs, f)) > 30 * G or max(map(abs, w)) > 20.0:
        return "force or rate"
    if wd is not None and max(map(abs, wd)) > 200.0:
        return "angular acceleration"
    if abs(att[1]) > math.pi / 2 + 1e-3 or max(abs(att[0]), abs(att[2])) > 1e6 or abs(s.t) > 1e10:
        return "attitude or time"
    return None


def check_output(decoder, out) -> None:
    assert out is None or out is NO_SAMPLE or out is IMPLAUSIBLE or isinstance(out, TelemetrySample), repr(out)
    if isinstance(out, TelemetrySample):
        gate = getattr(decoder, "checks_plausibility", False) or pl.plausible(out)
        if gate:
            assert breaks_a_bound(out) is None, (breaks_a_bound(out), out)


# Mutations of a valid packet: overwrite bytes, set 32-bit floats (little- or big-endian), cut or extend.
FLOATS32 = st.one_of(
    st.floats(width=32, allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, 1e30, 1e20, 1e6, 1e-40, -0.0, 90.0, 1e9]),
)
MUTATION = st.one_of(
    st.tuples(st.just("field"), st.integers(0, 100), FLOATS32),
    st.tuples(st.just("field"), st.integers(0, 100), FLOATS32),
    st.tuples(st.just("byte"), st.integers(0, 600), st.integers(0, 255)),
    st.tuples(st.just("float"), st.integers(0, 600), FLOATS32),
    st.tuples(st.just("cut"), st.integers(0, 600), st.just(0)),
    st.tuples(st.just("extend"), st.integers(1, 64), st.just(0)),
)
PACKET = st.tuples(st.integers(0, 100_000), st.lists(MUTATION, max_size=6))


def mutate(valid: bytes, mutations, fields) -> bytes:
    packet = bytearray(valid)
    big = valid[:4] in (b"\x00\x00\x00\x18", b"\x00\x00\x00\x19")
    for kind, where, value in mutations:
        if kind == "field" and len(packet) == len(valid):
            struct.pack_into(">f" if big else "<f", packet, fields[where % len(fields)], value)
        elif kind == "byte" and packet:
            packet[where % len(packet)] = value
        elif kind == "float" and len(packet) >= 4:
            offset = (where % (len(packet) - 3)) & ~3 | (1 if valid[:4] in (b"RREF", b"DATA") else 0)
            offset = min(offset, len(packet) - 4)
            struct.pack_into(">f" if big else "<f", packet, offset, value)
        elif kind == "cut":
            del packet[where % (len(packet) + 1) :]
        elif kind == "extend":
            packet += bytes(range(where))
    return bytes(packet)


@pytest.mark.parametrize("name", sorted(DECODERS))
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(raw=st.lists(st.binary(max_size=700), min_size=1, max_size=8))
def test_arbitrary_bytes_never_raise_nor_pass_out_of_bounds(name, raw):
    make_decoder, _, _ = DECODERS[name]
    decoder = make_decoder()
    for k, packet in enumerate(raw):
        check_output(decoder, decoder(packet, 0.01 * k))


@pytest.mark.parametrize("name", sorted(DECODERS))
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(stream=st.lists(PACKET, min_size=1, max_size=12))
def test_mutated_packets_never_raise_nor_pass_out_of_bounds_nor_poison_the_decoder(name, stream):
    make_decoder, valid, fields = DECODERS[name]
    decoder = make_decoder()
    for j, (k, mutations) in enumerate(stream):
        check_output(decoder, decoder(mutate(valid(k), mutations, fields), 0.01 * j))
    fresh = make_decoder()
    for k in (500_000, 500_001):
        reference = valid(k)
        a, b = decoder(reference, 9999.0), fresh(reference, 9999.0)
        assert isinstance(a, TelemetrySample) and isinstance(b, TelemetrySample), (a, b)
        np.testing.assert_allclose(a.specific_force, b.specific_force, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(a.angular_velocity, b.angular_velocity, rtol=1e-12, atol=1e-12)
        assert a.t == b.t and a.attitude[1] == b.attitude[1]
        for axis in (0, 2):  # roll and yaw are unwrapped against the history: equal modulo 2π
            d = a.attitude[axis] - b.attitude[axis]
            assert abs(d - TWO_PI * round(d / TWO_PI)) < 1e-9


# ----------------------------------------------------------------------------- the safety stage

MODELS = {name: sf.SafetyModel.from_rig(load_rig(name)) for name in ("electric-6dof", "hydraulic-6dof", "rotary-3dof")}
HOSTILE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 1e9, -1e9, 0.0, -1.0]),
)
DT = st.one_of(
    st.floats(1e-4, 0.05),
    st.sampled_from([0.0, -0.01, math.nan, math.inf, -math.inf, 1e-9, 1e-6, 0.06, 1e6, 1e300]),
    st.floats(allow_nan=True, allow_infinity=True),
)


SPECIAL_COMMANDS = np.array([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 1e9, -1e9, 0.0, -1.0])


@st.composite
def histories(draw, model: sf.SafetyModel):
    """Commands near and beyond the stroke, hostile values, stale and replayed rows, slams; any dt; flags."""
    n = draw(st.integers(1, 150))
    m = model.n_actuators
    lo, hi = model.lower, model.upper
    u = draw(hnp.arrays(np.float64, (n, m), elements=st.floats(-0.5, 1.5)))
    cmd = lo + u * (hi - lo)
    kind = draw(hnp.arrays(np.int8, n, elements=st.integers(0, 9)))
    pick = draw(hnp.arrays(np.int64, (n, m), elements=st.integers(0, len(SPECIAL_COMMANDS) - 1)))
    back = draw(hnp.arrays(np.int64, n, elements=st.integers(1, 50)))
    for k in range(n):
        if kind[k] == 1:  # hostile values in some components
            cmd[k, pick[k] % 2 == 0] = SPECIAL_COMMANDS[pick[k][pick[k] % 2 == 0]]
        elif kind[k] == 2 and k:  # stale: an old command again
            cmd[k] = cmd[max(0, k - back[k])]
        elif kind[k] == 3:  # a slam to a stroke end
            cmd[k] = hi if back[k] % 2 else lo
    dts = draw(hnp.arrays(np.float64, n, elements=DT))
    ok = ~draw(hnp.arrays(np.bool_, n, elements=st.booleans())) | (kind > 4)
    rare = [draw(hnp.arrays(np.bool_, n, elements=st.booleans())) & (kind == j) for j in (6, 7, 8, 9)]
    running = draw(st.booleans())
    return cmd, dts, ok, rare, running


@pytest.mark.parametrize("name", sorted(MODELS))
def test_safety_stage_never_leaves_its_limits_whatever_arrives(name):
    model = MODELS[name]
    n_act = model.n_actuators
    vmax, amax = model.max_velocity, model.max_acceleration

    @settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(histories(model), st.floats(0.0, 1.0))
    def check(history, where):
        cmd, dts, ok, (paused, park, estop, reset), running = history
        l0 = model.lower + where * (model.upper - model.lower)
        state0 = sf.initial_state(model, l0, vmax * (2 * where - 1), running=running)
        state, out, _modes, _flags = sf.run(model, state0, cmd, dts, ok, paused, park, estop, reset)
        assert np.all(np.isfinite(out))
        assert np.all((out >= model.lower) & (out <= model.upper))
        # the step the kernel used: a bad dt is the previous h, and h <= max_dt
        h, prev = np.empty(len(dts)), state0[5 * n_act + 3]
        for k, dt in enumerate(dts):
            prev = min(dt, model.max_dt) if (dt > 0 and dt < math.inf) else prev
            h[k] = prev
        assert h[-1] == state[5 * n_act + 3]
        prev_l = np.vstack([state0[None, :n_act], out[:-1]])
        v = (out - prev_l) / h[:, None]
        prev_v = np.vstack([state0[None, n_act : 2 * n_act], v[:-1]])
        # Beyond rounding: 1e-9 relative plus the rounding of the new length (2 ulp of it) over h, and
        # over h² for the acceleration (at h = 1e-4 s on the rotary rig that alone is 1e-8 relative).
        ulp = 2.0 * np.spacing(np.maximum(np.abs(out), np.abs(prev_l)))
        real = h >= 1e-4
        hr = h[real, None]
        assert np.all(np.abs(v[real]) <= vmax * (1 + 1e-9) + ulp[real] / hr)
        assert np.all(np.abs(v[real] - prev_v[real]) / hr <= amax * (1 + 1e-9) + ulp[real] / hr**2)

    check()
