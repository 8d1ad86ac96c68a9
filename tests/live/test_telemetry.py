"""Telemetry decoders and the UDP receiver.

Packets are built here byte by byte from the layouts documented in the
modules (``struct`` at explicit offsets), not with the modules' own encoders,
so a layout error in a decoder cannot cancel out.  FGNetFDM is also checked
against JSBSim itself: JSBSim's ``<output type="FLIGHTGEAR">`` sends real
packets over loopback and the decoded values must match JSBSim's properties.
"""

import math
import select
import socket
import struct
import time

import jsbsim
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from motionbase.live.telemetry import fgnetfdm, xplane
from motionbase.live.telemetry.plausibility import plausible, reason
from motionbase.live.telemetry.sample import (
    IMPLAUSIBLE,
    NO_SAMPLE,
    TelemetrySample,
    samples_to_motion,
    unwrap_angle,
)
from motionbase.live.telemetry.udp import LOCK_CONFIRM_SAMPLES, UdpReceiver
from motionbase.motion import STANDARD_GRAVITY as G

DEG = math.pi / 180.0
LOCAL = "127.0.0.1"


def f32(x):
    return float(np.float32(x))


def wait_readable(sock, timeout=2.0):
    ready, _, _ = select.select([sock], [], [], timeout)
    assert ready, "no datagram arrived on the loopback socket"


def poll_until(receiver, now=0.0, tries=200):
    """Poll until a sample arrives (loopback delivery is not instantaneous)."""
    for _ in range(tries):
        sample = receiver.poll(now)
        if sample is not None:
            return sample
        time.sleep(0.005)
    return None


@pytest.fixture
def sender():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((LOCAL, 0))
    yield sock
    sock.close()


# ----------------------------------------------------------------------------- X-Plane RREF


def test_rref_request_layout():
    packet = xplane.rref_request("sim/flightmodel/forces/g_nrml", index=7, rate_hz=50)
    assert len(packet) == 413
    assert packet[0:5] == b"RREF\x00"
    assert struct.unpack_from("<i", packet, 5)[0] == 50
    assert struct.unpack_from("<i", packet, 9)[0] == 7
    name = b"sim/flightmodel/forces/g_nrml"
    assert packet[13 : 13 + len(name)] == name and set(packet[13 + len(name) :]) == {0}
    requests = xplane.RrefSubscription(rate_hz=30).requests()
    assert len(requests) == len(xplane.DEFAULT_CHANNELS)
    assert [struct.unpack_from("<i", r, 9)[0] for r in requests] == list(range(1, len(requests) + 1))
    assert all(struct.unpack_from("<i", r, 5)[0] == 30 for r in requests)
    assert all(struct.unpack_from("<i", r, 5)[0] == 0 for r in xplane.RrefSubscription().requests(rate_hz=0))


def rref_answer(pairs, fifth=b","):
    out = bytearray(b"RREF" + fifth)
    for index, value in pairs:
        out += struct.pack("<i", index) + struct.pack("<f", value)
    return bytes(out)


XPLANE_FRAME = {  # dataref: value in X-Plane's units
    "sim/flightmodel/forces/g_axil": -0.25,
    "sim/flightmodel/forces/g_side": 0.05,
    "sim/flightmodel/forces/g_nrml": 1.5,
    "sim/flightmodel/position/P": 12.0,
    "sim/flightmodel/position/Q": -3.0,
    "sim/flightmodel/position/R": 1.5,
    "sim/flightmodel/position/P_dot": 30.0,
    "sim/flightmodel/position/Q_dot": -6.0,
    "sim/flightmodel/position/R_dot": 0.5,
    "sim/flightmodel/position/phi": 25.0,
    "sim/flightmodel/position/theta": 4.0,
    "sim/flightmodel/position/psi": 350.0,
    "sim/time/paused": 0.0,
    "sim/time/total_running_time_sec": 1234.5,
}


def frame_pairs(values=XPLANE_FRAME):
    index = {c.dataref: k + 1 for k, c in enumerate(xplane.DEFAULT_CHANNELS)}
    return [(index[name], value) for name, value in values.items()]


def test_rref_answer_decodes_to_si():
    decoder = xplane.RrefDecoder()
    s = decoder(rref_answer(frame_pairs()), received_at=5.0)
    assert isinstance(s, TelemetrySample)
    # g-loads: aircraft axes x right, y up, z aft; decelerating 0.25 g → f_x = +0.25 g0.
    np.testing.assert_allclose(s.specific_force, [0.25 * G, f32(0.05) * G, -1.5 * G], rtol=1e-7)
    np.testing.assert_allclose(s.angular_velocity, np.array([12.0, -3.0, 1.5]) * DEG, rtol=1e-7)
    np.testing.assert_allclose(s.angular_acceleration, np.array([30.0, -6.0, 0.5]) * DEG, rtol=1e-7)
    np.testing.assert_allclose(s.attitude, np.array([25.0, 4.0, 350.0]) * DEG, rtol=1e-7)
    assert s.paused is False and s.t == 1234.5 and s.received_at == 5.0 and s.sequence == 1
    # Heading through north stays continuous: 350° then 10° is 370°.
    s2 = decoder(
        rref_answer(frame_pairs({**XPLANE_FRAME, "sim/flightmodel/position/psi": 10.0, "sim/time/paused": 1.0})), 5.1
    )
    assert s2.attitude[2] == pytest.approx(370.0 * DEG, rel=1e-7)
    assert s2.paused is True and s2.sequence == 2


def test_rref_values_spread_over_two_datagrams_merge():
    decoder = xplane.RrefDecoder()
    pairs = frame_pairs()
    assert decoder(rref_answer(pairs[:5], fifth=b"\0"), 0.0) is NO_SAMPLE
    s = decoder(rref_answer(pairs[5:], fifth=b"\0"), 0.0)
    assert isinstance(s, TelemetrySample)
    assert s.specific_force[2] == pytest.approx(-1.5 * G)
    assert decoder(rref_answer([(999, 1.0)]), 0.0) is None  # none of our indices
    assert decoder(rref_answer([(1, math.nan)]), 0.0) is None


def test_resubscribe_rule():
    assert xplane.resubscribe_due(0.0, None, None, 2.0)  # never asked
    assert not xplane.resubscribe_due(1.0, None, 0.0, 2.0)
    assert xplane.resubscribe_due(2.0, None, 0.0, 2.0)  # asked, never answered
    assert not xplane.resubscribe_due(5.0, 4.0, 0.0, 2.0)  # answers flowing
    assert xplane.resubscribe_due(6.5, 4.0, 0.0, 2.0)  # silent since 4.0


def test_xplane_client_subscribes_resubscribes_after_silence_and_unsubscribes():
    fake = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # plays X-Plane
    fake.bind((LOCAL, 0))
    fake.setblocking(False)

    def drain(expected):
        """The (request, sender) pairs X-Plane would have received, waiting up to ~2 s for ``expected``."""
        out = []
        for _ in range(400):
            while True:
                try:
                    out.append(fake.recvfrom(2048))
                except BlockingIOError:
                    break
            if len(out) >= expected:
                return out
            time.sleep(0.005)
        return out

    n = len(xplane.DEFAULT_CHANNELS)
    with xplane.XPlaneRrefClient(xplane_address=fake.getsockname(), resubscribe_after_s=2.0) as client:
        assert client.poll(now=0.0) is None
        first = drain(n)
        assert len(first) == n and client.subscriptions_sent == 1
        names = {d[13:].rstrip(b"\0").decode() for d, _ in first}
        assert names == {c.dataref for c in xplane.DEFAULT_CHANNELS}
        client_addr = first[0][1]
        for k in range(LOCK_CONFIRM_SAMPLES):  # the sender lock takes a streak of plausible samples
            frame = {**XPLANE_FRAME, "sim/time/total_running_time_sec": 1234.5 + 0.01 * k}
            fake.sendto(rref_answer(frame_pairs(frame)), client_addr)
        sample = poll_until(client.receiver, now=0.5)
        assert sample is not None and sample.specific_force[2] == pytest.approx(-1.5 * G)
        # Answers keep it subscribed; silence makes it ask again.
        assert client.poll(now=2.0) is None and drain(0) == []
        assert client.poll(now=2.6) is None
        again = drain(n)
        assert len(again) == n and client.subscriptions_sent == 2
        # After re-subscribing, old values do not count: a partial frame completes nothing.
        fake.sendto(rref_answer(frame_pairs()[:3]), client_addr)
        for _ in range(200):
            client.poll(now=2.7)
            if client.stats.incomplete:
                break
            time.sleep(0.005)
        assert client.stats.incomplete == 1
    goodbye = drain(n)
    assert len(goodbye) == n and all(struct.unpack_from("<i", d, 5)[0] == 0 for d, _ in goodbye)
    fake.close()


# ----------------------------------------------------------------------------- X-Plane DATA


def data_group(index, values):
    values = list(values) + [-999.0] * (8 - len(values))
    return struct.pack("<i", index) + struct.pack("<8f", *values)


def test_data_packet_xplane11_layout_decodes_to_si():
    packet = (
        b"DATA@"
        + data_group(3, [120.0, 118.0, 130.0, 128.0])
        + data_group(4, [0.3, -999, 500.0, -999, 1.2, 0.1, -0.02])
        + data_group(16, [0.05, -0.2, 0.01])  # Q, P, R rad/s
        + data_group(17, [5.0, -30.0, 181.0, 178.0])
    )  # pitch, roll, heading
    assert len(packet) == 5 + 4 * 36
    groups = xplane.decode_data(packet)
    assert set(groups) == {3, 4, 16, 17} and groups[3][2] == 130.0
    s = xplane.DataDecoder(xplane.XPLANE_11_DATA)(packet, 7.0)
    np.testing.assert_allclose(s.specific_force, [-f32(0.1) * G, f32(-0.02) * G, -f32(1.2) * G], rtol=1e-7)
    np.testing.assert_allclose(s.angular_velocity, [f32(-0.2), f32(0.05), f32(0.01)], rtol=1e-7)
    np.testing.assert_allclose(s.attitude, np.array([-30.0, 5.0, 181.0]) * DEG, rtol=1e-7)
    assert s.t == 7.0 and s.paused is None  # no time group: receive time


def test_data_packet_xplane12_layout_and_time_group():
    packet = (
        b"DATA\0"
        + data_group(1, [10.0, 99.25, 50.0])
        + data_group(4, [0.3, -999, 500.0, -999, 1.0, 0.0, 0.0])
        + data_group(16, [10.0, -4.0, 2.0])  # P, Q, R deg/s
        + data_group(17, [0.0, 0.0, 90.0])
    )
    s = xplane.DataDecoder(xplane.XPLANE_12_DATA)(packet, 7.0)
    np.testing.assert_allclose(s.angular_velocity, np.array([10.0, -4.0, 2.0]) * DEG, rtol=1e-7)
    np.testing.assert_allclose(s.specific_force, [0.0, 0.0, -G], rtol=1e-7)
    assert s.t == 99.25


def test_data_packet_problems():
    decoder = xplane.DataDecoder()
    only_speeds = b"DATA\0" + data_group(3, [1, 2, 3, 4])
    assert decoder(only_speeds, 0.0) is NO_SAMPLE
    unused = (
        b"DATA\0" + data_group(4, [0, 0, 0, 0, -999.0, 0, 0]) + data_group(16, [0, 0, 0]) + data_group(17, [0, 0, 0])
    )
    assert decoder(unused, 0.0) is None
    twice = b"DATA\0" + data_group(3, [1]) + data_group(3, [2])
    assert xplane.decode_data(twice) is None


# ----------------------------------------------------------------------------- FGNetFDM

V24_FIELDS = [  # (offset, format, name) per net_fdm.hxx v24, for building packets by hand
    (0, ">I", "version"),
    (36, ">f", "phi"),
    (40, ">f", "theta"),
    (44, ">f", "psi"),
    (56, ">f", "phidot"),
    (60, ">f", "thetadot"),
    (64, ">f", "psidot"),
    (100, ">f", "A_X_pilot"),
    (104, ">f", "A_Y_pilot"),
    (108, ">f", "A_Z_pilot"),
    (356, ">I", "cur_time"),
    (364, ">f", "visibility"),
    (404, ">f", "spoilers"),
]


def handmade_v24(values, size=408):
    packet = bytearray(size)
    for offset, fmt, name in V24_FIELDS:
        struct.pack_into(fmt, packet, offset, values.get(name, 0))
    return bytes(packet)


def test_fgnetfdm_sizes_and_handmade_packet():
    assert fgnetfdm.PACKET_SIZE == {24: 408, 25: 552}
    values = {
        "version": 24,
        "phi": 0.3,
        "theta": -0.1,
        "psi": 2.0,
        "phidot": 0.05,
        "thetadot": 0.02,
        "psidot": -0.01,
        "A_X_pilot": 3.0,
        "A_Y_pilot": -1.0,
        "A_Z_pilot": -30.0,
        "cur_time": 4321,
        "visibility": 25000.0,
        "spoilers": 0.5,
    }
    record = fgnetfdm.decode(handmade_v24(values))
    for name, value in values.items():
        assert getattr(record, name) == pytest.approx(value, rel=1e-7), name
    s = fgnetfdm.FGNetFDMDecoder(time_resolution_s=0.001)(handmade_v24(values), 9.0)
    np.testing.assert_allclose(s.specific_force, np.array([3.0, -1.0, -30.0]) * 0.3048, rtol=1e-7)
    np.testing.assert_allclose(s.attitude, [f32(0.3), f32(-0.1), f32(2.0)])
    assert s.t == pytest.approx(4.321) and s.received_at == 9.0
    # Body rates from Euler rates: p = φ̇ − ψ̇ sinθ, q = θ̇ cosφ + ψ̇ sinφ cosθ, r = −θ̇ sinφ + ψ̇ cosφ cosθ.
    phi, theta = f32(0.3), f32(-0.1)
    pd, td, sd = f32(0.05), f32(0.02), f32(-0.01)
    expected = [
        pd - sd * math.sin(theta),
        td * math.cos(phi) + sd * math.sin(phi) * math.cos(theta),
        -td * math.sin(phi) + sd * math.cos(phi) * math.cos(theta),
    ]
    np.testing.assert_allclose(s.angular_velocity, expected, rtol=1e-12)


def test_fgnetfdm_version_25_has_the_tank_block():
    packet = bytearray(552)
    struct.pack_into(">I", packet, 0, 25)
    struct.pack_into(">3f", packet, 100, 1.0, 2.0, -32.0)
    struct.pack_into(">4d", packet, 320, 0.1, 0.2, 0.3, 0.4)  # capacity_m3
    struct.pack_into(">I", packet, 448 + 52, 77)  # cur_time: 144 bytes later than in v24
    record = fgnetfdm.decode(bytes(packet))
    assert record.version == 25 and record.A_Z_pilot == -32.0 and record.cur_time == 77
    assert record.tank_block["capacity_m3"] == (0.1, 0.2, 0.3, 0.4)
    assert fgnetfdm.decode(bytes(packet[:408])) is None  # v25 header, v24 length


def test_fgnetfdm_round_trip():
    rng = np.random.default_rng(5)
    record = fgnetfdm.FGNetFDM(
        longitude=-2.1,
        latitude=0.82,
        altitude=1523.25,
        agl=12.5,
        phi=f32(0.1),
        theta=f32(-0.2),
        psi=f32(3.0),
        vcas=f32(120.5),
        A_X_pilot=f32(1.5),
        A_Y_pilot=f32(-0.5),
        A_Z_pilot=f32(-32.0),
        num_engines=2,
        eng_state=(2, 2, 0, 0),
        rpm=tuple(f32(x) for x in rng.uniform(0, 3000, 4)),
        num_tanks=3,
        fuel_quantity=(f32(10.5), f32(20.25), 0.0, 0.0),
        num_wheels=3,
        wow=(1, 1, 0),
        cur_time=123456,
        warp=-3600,
        visibility=f32(25000.0),
        elevator=f32(-0.125),
        spoilers=f32(0.75),
    )
    packet = fgnetfdm.encode(record)
    assert len(packet) == 408 and packet[:4] == b"\x00\x00\x00\x18"
    assert fgnetfdm.decode(packet) == record


def test_motion_through_fgnetfdm_round_trip():
    """Our streamer's path: SI motion → record → packet → decoder → the same SI motion."""
    f = np.array([1.2, -0.4, -9.5])
    w = np.array([0.3, -0.1, 0.05])
    att = np.array([0.4, 0.2, -1.0])
    packet = fgnetfdm.encode(fgnetfdm.record_from_motion(f, w, att, cur_time=2500))
    s = fgnetfdm.FGNetFDMDecoder(time_resolution_s=0.002)(packet, 0.0)
    np.testing.assert_allclose(s.specific_force, f, rtol=1e-6)
    np.testing.assert_allclose(s.angular_velocity, w, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(s.attitude, att, rtol=1e-6)
    assert s.t == pytest.approx(5.0)


def test_jsbsim_flightgear_output_decodes_to_jsbsim_properties(tmp_path):
    """JSBSim writes FGNetFDM itself; decoded packets must equal its own state."""
    decoder = fgnetfdm.FGNetFDMDecoder(time_resolution_s=0.001)
    with UdpReceiver(decoder, source=LOCAL) as receiver:
        port = receiver.address[1]
        directive = tmp_path / "fg_out.xml"
        directive.write_text(
            f'<?xml version="1.0"?>\n<output name="{LOCAL}" type="FLIGHTGEAR" port="{port}" '
            f'protocol="UDP" rate="120">\n  <time type="simulation" resolution="0.001"/>\n</output>\n'
        )
        fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
        fdm.set_debug_level(0)
        assert fdm.load_model("c172x")
        assert fdm.set_output_directive(str(directive))
        fdm["ic/h-sl-ft"], fdm["ic/vc-kts"] = 3000.0, 100.0
        fdm["ic/phi-deg"], fdm["ic/theta-deg"], fdm["ic/psi-true-deg"] = 30.0, 8.0, 200.0
        fdm["ic/p-rad_sec"], fdm["ic/q-rad_sec"], fdm["ic/r-rad_sec"] = 0.3, -0.1, 0.08
        fdm.run_ic()
        for _ in range(12):
            fdm.run()
        wait_readable(receiver._sock)
        time.sleep(0.05)
        sample = poll_until(receiver)
        assert sample is not None
        while (newer := receiver.poll(0.0)) is not None:  # a poll reads within its budget; drain the rest
            sample = newer
        expect_f = np.array([fdm[f"accelerations/a-pilot-{a}-ft_sec2"] for a in "xyz"]) * 0.3048
        expect_w = np.array([fdm[f"velocities/{a}-rad_sec"] for a in "pqr"])
        expect_att = np.array([fdm["attitude/phi-rad"], fdm["attitude/theta-rad"], fdm["attitude/psi-rad"]])
        assert sample.t == pytest.approx(fdm.get_sim_time(), abs=1e-3)
        np.testing.assert_allclose(sample.specific_force, expect_f, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(sample.angular_velocity, expect_w, rtol=1e-5, atol=1e-7)
        np.testing.assert_allclose(np.unwrap([expect_att, sample.attitude], axis=0)[1], expect_att, rtol=1e-6)
        assert receiver.stats.malformed == 0 and receiver.stats.implausible == 0 and receiver.stats.accepted >= 1


# ----------------------------------------------------------------------------- garbage never crashes

DECODERS = {
    "rref": xplane.RrefDecoder(),
    "data11": xplane.DataDecoder(xplane.XPLANE_11_DATA),
    "data12": xplane.DataDecoder(xplane.XPLANE_12_DATA),
    "fgnetfdm": fgnetfdm.FGNetFDMDecoder(),
    "fgnetfdm-timed": fgnetfdm.FGNetFDMDecoder(time_resolution_s=0.001),
}

VALID = {
    "rref": rref_answer(frame_pairs()),
    "data11": b"DATA\0" + data_group(4, [0, 0, 0, 0, 1, 0, 0]) + data_group(16, [0, 0, 0]) + data_group(17, [0, 0, 0]),
    "fgnetfdm": handmade_v24({"version": 24, "A_Z_pilot": -32.17}),
}


def check_decoder_result(result):
    assert result is None or result is NO_SAMPLE or result is IMPLAUSIBLE or isinstance(result, TelemetrySample)
    if isinstance(result, TelemetrySample):
        for v in (result.specific_force, result.angular_velocity, result.attitude):
            assert v.shape == (3,) and np.all(np.isfinite(v))
        assert plausible(result), reason(result)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=700))
def test_random_bytes_never_crash_a_decoder(packet):
    for decoder in DECODERS.values():
        check_decoder_result(decoder(packet, 0.0))
    xplane.decode_rref(packet)
    xplane.decode_data(packet)
    fgnetfdm.decode(packet)


@settings(max_examples=200, deadline=None)
@given(
    kind=st.sampled_from(sorted(VALID)),
    cut=st.integers(0, 600),
    extra=st.binary(max_size=50),
    flips=st.lists(st.tuples(st.integers(0, 10_000), st.integers(1, 255)), max_size=6),
)
def test_mangled_valid_packets_never_crash_a_decoder(kind, cut, extra, flips):
    packet = bytearray(VALID[kind][:cut] + extra)
    for pos, mask in flips:
        if packet:
            packet[pos % len(packet)] ^= mask
    for decoder in DECODERS.values():
        check_decoder_result(decoder(bytes(packet), 0.0))


@pytest.mark.parametrize("kind", sorted(VALID))
def test_truncated_and_oversized_packets_are_malformed(kind):
    decoder = {"rref": xplane.RrefDecoder(), "data11": xplane.DataDecoder(), "fgnetfdm": fgnetfdm.FGNetFDMDecoder()}[
        kind
    ]
    good = VALID[kind]
    assert isinstance(decoder(good, 0.0), TelemetrySample)
    for bad in (good[:-1], good[: len(good) // 2], good[:4], b"", good + b"\0", good + b"abc"):
        assert decoder(bad, 0.0) is None, (kind, len(bad))


# ----------------------------------------------------------------------------- the receiver on a real socket


def fdm_packet(cur_time, a_z=-32.17):
    return handmade_v24({"version": 24, "A_Z_pilot": a_z, "cur_time": cur_time})


def test_receiver_counts_every_kind_of_datagram(sender):
    decoder = fgnetfdm.FGNetFDMDecoder(time_resolution_s=0.001)
    # A generous time budget for exact counts below; no sender lock (its streak is tested in test_receiver_hostile).
    with UdpReceiver(decoder, max_poll_s=1.0, lock_first_sender=False) as receiver:
        assert receiver.address[0] == LOCAL
        addr = receiver.address
        for packet in (b"garbage", fdm_packet(1000)[:100], b""):
            sender.sendto(packet, addr)
        sender.sendto(fdm_packet(1000), addr)
        wait_readable(receiver._sock)
        time.sleep(0.05)
        s = receiver.poll(now=1.0)
        assert s is not None and s.t == pytest.approx(1.0)
        assert receiver.stats.malformed == 3 and receiver.stats.accepted == 1
        # Three in one poll: the older two are stale; then a late one and a duplicate are out of order.
        for ticks in (1010, 1020, 1030):
            sender.sendto(fdm_packet(ticks), addr)
        time.sleep(0.05)
        s = receiver.poll(now=2.0)
        assert s.t == pytest.approx(1.030) and receiver.stats.stale == 2
        for ticks in (1025, 1030):
            sender.sendto(fdm_packet(ticks), addr)
        time.sleep(0.05)
        assert receiver.poll(now=3.0) is None and receiver.stats.out_of_order == 2
        # A clock that jumps far back is held as a candidate timeline; it takes over once the old clock has been
        # silent for switch_after_s and the new one has continued for confirm_samples samples: a restart.
        sender.sendto(fdm_packet(5), addr)
        time.sleep(0.05)
        assert receiver.poll(now=3.1) is None and receiver.stats.time_jump == 1
        for k, now in enumerate((3.12, 3.14, 4.0)):
            sender.sendto(fdm_packet(25 + 20 * k), addr)
            time.sleep(0.05)
            s = receiver.poll(now=now)
            assert (s is None) == (k == 0), k  # the new clock's third sample switches (the old one is silent)
        assert s.t == pytest.approx(0.065) and receiver.stats.restarts == 1
        st_ = receiver.stats
        assert st_.received == st_.outcomes_total() == 13
        assert receiver.sample_age(now=4.5) == pytest.approx(0.5, abs=0.01)


def test_source_filter(sender):
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other.bind((LOCAL, 0))
    try:
        decoder = fgnetfdm.FGNetFDMDecoder()
        with (
            UdpReceiver(decoder, source=sender.getsockname(), max_poll_s=1.0) as by_port,
            UdpReceiver(fgnetfdm.FGNetFDMDecoder(), source="127.0.0.2", max_poll_s=1.0) as by_ip,
        ):
            for receiver in (by_port, by_ip):
                sender.sendto(fdm_packet(1), receiver.address)
                other.sendto(fdm_packet(2), receiver.address)
            time.sleep(0.05)
            assert by_port.poll(0.0) is not None
            assert by_port.stats.filtered == 1 and by_port.stats.accepted == 1
            assert by_ip.poll(0.0) is None and by_ip.stats.filtered == 2
    finally:
        other.close()


def test_garbage_over_the_wire_is_counted_malformed(sender):
    rng = np.random.default_rng(11)
    with UdpReceiver(
        xplane.RrefDecoder(), max_packets_per_poll=64, max_poll_s=1.0, lock_first_sender=False
    ) as receiver:
        for _ in range(50):
            sender.sendto(rng.bytes(int(rng.integers(0, 600))), receiver.address)
        sender.sendto(rref_answer(frame_pairs()), receiver.address)
        deadline = time.monotonic() + 2.0
        while receiver.stats.received < 51 and time.monotonic() < deadline:
            receiver.poll(0.0)
            time.sleep(0.005)
        assert receiver.stats.received == 51
        assert receiver.stats.malformed == 50 and receiver.stats.accepted == 1


# ----------------------------------------------------------------------------- samples


def test_unwrap_and_samples_to_motion():
    assert unwrap_angle(0.1, 2 * math.pi - 0.1) == pytest.approx(2 * math.pi + 0.1)
    assert unwrap_angle(3.0, None) == 3.0
    t = np.arange(5) * 0.1
    samples = [
        TelemetrySample(
            t=ti,
            received_at=ti,
            sequence=k,
            specific_force=np.array([0.0, 0.0, -G]),
            angular_velocity=np.array([0.0, 0.2 * ti, 0.0]),
            attitude=np.zeros(3),
        )
        for k, ti in enumerate(t)
    ]
    motion = samples_to_motion(samples)
    np.testing.assert_allclose(motion.angular_acceleration[:, 1], 0.2)  # d(0.2 t)/dt
    np.testing.assert_array_equal(motion.t, t)


def test_record_from_motion_refuses_gimbal_lock():
    from motionbase.errors import DataError

    with pytest.raises(DataError, match="pitch"):
        fgnetfdm.record_from_motion([0, 0, -G], [0, 0, 0], [0.0, math.pi / 2, 0.0])
