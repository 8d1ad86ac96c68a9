"""The telemetry receiver under hostile traffic, on real UDP sockets over loopback.

A flood never makes a poll read more than its packet budget; a second sender
moves nothing once the first is locked in; one poisoned packet changes no later
sample; a spoofed sample time never mutes the real stream; and every X-Plane
channel's sign and unit are checked one channel at a time against values
written down here from the upstream sources (not from the module's table).
"""

import dataclasses
import math
import socket
import struct
import threading
import time

import numpy as np
import pytest

from motionbase.errors import ConfigError
from motionbase.live.sources import open_source
from motionbase.live.telemetry import fgnetfdm, plausibility, xplane
from motionbase.live.telemetry.channels import CHANNELS
from motionbase.live.telemetry.sample import IMPLAUSIBLE, NO_SAMPLE, TelemetrySample
from motionbase.live.telemetry.udp import LOCK_CONFIRM_SAMPLES, OUTCOMES, Timeline, UdpReceiver, parse_accept_from
from motionbase.motion import STANDARD_GRAVITY as G

LOCAL = "127.0.0.1"
DEG = math.pi / 180.0


@pytest.fixture
def sockets():
    made = []

    def make():
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind((LOCAL, 0))
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()


def fdm(f=(0.0, 0.0, -G), w=(0.0, 0.0, 0.0), att=(0.0, 0.0, 0.0), cur_time=0, **fields):
    record = fgnetfdm.record_from_motion(f, w, att, cur_time=cur_time)
    return fgnetfdm.encode(dataclasses.replace(record, **fields))


def drain(receiver, now=None, until=None, timeout=2.0):
    """Poll until ``until(receiver)`` holds (or the socket has been quiet); the samples returned."""
    out, deadline, quiet = [], time.monotonic() + timeout, 0
    while time.monotonic() < deadline:
        before = receiver.stats.received
        s = receiver.poll(now)
        if s is not None:
            out.append(s)
        if until is not None and until(receiver):
            break
        quiet = quiet + 1 if receiver.stats.received == before else 0
        if until is None and quiet > 20:
            break
        time.sleep(0.001)
    return out


def lock_to(receiver, sender, packet=None):
    """Send the streak of plausible samples that takes the sender lock; the sample delivered."""
    unconfirmed = receiver.stats.unconfirmed
    for _ in range(LOCK_CONFIRM_SAMPLES):
        sender.sendto(packet or fdm(), receiver.address)
    got = drain(receiver, until=lambda r: r.stats.accepted >= 1)
    assert receiver.locked_to == f"{LOCAL}:{sender.getsockname()[1]}"
    assert receiver.stats.unconfirmed == unconfirmed + LOCK_CONFIRM_SAMPLES - 1
    return got


def check_invariant(stats):
    assert stats.received == sum(getattr(stats, k) for k in OUTCOMES) == stats.outcomes_total()


# ----------------------------------------------------------------------------- flood


@pytest.mark.parametrize("lock", [True, False])
def test_flood_polls_stay_within_the_packet_budget_and_counters_add_up(sockets, lock):
    real, flooder = sockets(), sockets()
    rng = np.random.default_rng(7)
    budget = 64
    with UdpReceiver(
        fgnetfdm.FGNetFDMDecoder(), lock_first_sender=lock, max_packets_per_poll=budget, receive_buffer_bytes=1 << 20
    ) as rx:
        if lock:
            first = lock_to(rx, real)
        else:
            real.sendto(fdm(), rx.address)
            first = drain(rx, until=lambda r: r.stats.accepted == 1)
        assert len(first) == 1 and rx.locked_to == (f"{LOCAL}:{real.getsockname()[1]}" if lock else None)
        kinds = [
            lambda: rng.bytes(int(rng.integers(0, 700))),  # garbage
            lambda: struct.pack(">I", 24) + rng.bytes(404),  # a v24 header and a random payload
            lambda: fdm(f=(float(rng.uniform(-5, 5)), 0.0, -G)),  # valid, plausible
            lambda: fdm(f=(1e4, 0.0, -G)),  # valid format, implausible force
            lambda: fdm(phi=1e20),  # the poisoning roll
            lambda: fdm()[:300],  # truncated
        ]
        pool = [[kind() for _ in range(50)] for kind in kinds]
        kinds = [lambda k=k: pool[k][int(rng.integers(0, 50))] for k in range(len(pool))]
        n_flood = 20_000
        done = threading.Event()

        def flood():
            for k in range(n_flood):
                (real if k % 50 == 0 else flooder).sendto(kinds[k % len(kinds)](), rx.address)
                if k % 500 == 0:
                    time.sleep(0.0005)  # let the kernel buffer breathe, so most datagrams arrive
            done.set()

        thread = threading.Thread(target=flood)
        thread.start()
        polls, worst = 0, 0
        while not done.is_set() or polls < 5:
            before = rx.stats.received
            rx.poll()
            worst = max(worst, rx.stats.received - before)
            polls += 1
            check_invariant(rx.stats)
        thread.join()
        while True:  # drain what is left, still within the budget per poll
            before = rx.stats.received
            rx.poll()
            worst = max(worst, rx.stats.received - before)
            if rx.stats.received == before:
                break
        st = rx.stats
        check_invariant(st)
        assert worst <= budget
        assert st.received > n_flood // 4  # most of the flood was read (not all: the kernel may drop some)
        if lock:
            # Everything from the flooder is refused before decoding; only the real sender's datagrams are decoded.
            assert st.filtered >= st.received - n_flood // 50 - LOCK_CONFIRM_SAMPLES
            assert st.filtered > 0
        else:
            assert st.filtered == 0
            assert st.malformed > 0 and st.implausible > 0 and st.accepted > 1


def test_one_poll_reads_at_most_its_budget(sockets):
    sender = sockets()
    # A generous time budget: the packet budget is under test (under load 200 µs may end a poll first).
    with UdpReceiver(
        fgnetfdm.FGNetFDMDecoder(), max_packets_per_poll=10, max_poll_s=1.0, receive_buffer_bytes=1 << 20
    ) as rx:
        for _ in range(100):
            sender.sendto(b"garbage", rx.address)
        time.sleep(0.05)
        rx.poll()
        assert rx.stats.received == 10 and rx.stats.malformed == 10 and rx.stats.budget_polls == 1
        assert rx.stats.received + rx.stats.filtered <= 100


def test_shrunk_receive_buffer_bounds_the_queue(sockets):
    sender = sockets()
    with UdpReceiver(fgnetfdm.FGNetFDMDecoder(), max_packets_per_poll=1000, max_poll_s=1.0) as rx:
        assert rx.receive_buffer_bytes <= 2 * 32768
        packet = fdm()
        for _ in range(2000):
            sender.sendto(packet, rx.address)
        time.sleep(0.05)
        rx.poll()
        # The kernel kept a bounded queue, not 2000 datagrams of 408 bytes.
        assert 1 <= rx.stats.received < 400


def test_net_fdm_duplicates_in_one_poll_are_stale_not_out_of_order(sockets):
    """Receive-time samples: each datagram has its own stamp, so a poll's older ones are stale."""
    sender = sockets()
    with UdpReceiver(fgnetfdm.FGNetFDMDecoder(), max_poll_s=1.0) as rx:
        lock_to(rx, sender)
        for _ in range(3):
            sender.sendto(fdm(), rx.address)
        time.sleep(0.05)
        s = rx.poll()
        assert s is not None and rx.stats.stale == 2 and rx.stats.out_of_order == 0 and rx.stats.accepted == 2


# ----------------------------------------------------------------------------- who may talk


def test_first_plausible_sender_locks_and_a_second_sender_moves_nothing(sockets):
    real, intruder, garbler = sockets(), sockets(), sockets()
    with UdpReceiver(fgnetfdm.FGNetFDMDecoder(), max_poll_s=1.0) as rx:
        # Garbage or implausible packets first do not lock anything.
        garbler.sendto(b"\x00" * 408, rx.address)
        garbler.sendto(fdm(f=(1e5, 0, 0)), rx.address)
        drain(rx, until=lambda r: r.stats.received == 2)
        assert rx.locked_to is None and rx.stats.malformed == 1 and rx.stats.implausible == 1
        lock_to(rx, real, fdm(f=(0.0, 0.0, -G)))
        got = []
        for k in range(24):  # the review's intruder: 480 datagrams of plausible net-FDM with a 2.5 g surge
            for _ in range(20):
                intruder.sendto(fdm(f=(2.5 * G, 0.0, -G)), rx.address)
            got += drain(rx, until=lambda r, want=20 * (k + 1): r.stats.filtered >= want)
        assert got == [] and rx.stats.filtered == 480
        real.sendto(fdm(f=(0.1, 0.0, -G)), rx.address)
        got = drain(rx, until=lambda r: r.stats.accepted == 2)
        assert len(got) == 1 and got[0].specific_force[0] == pytest.approx(0.1, rel=1e-6)
        check_invariant(rx.stats)


def test_a_garbage_flood_that_comes_first_cannot_take_the_lock(sockets):
    """About 1 in 400 random payloads behind a v24 header decode to a plausible sample; one of them
    arriving before the simulator must not lock the receiver to the flooder (the simulator would be shut
    out for the run).  The lock needs a streak of plausible samples with nothing bad in between."""
    real, flooder = sockets(), sockets()
    rng = np.random.default_rng(3)
    decoder = fgnetfdm.FGNetFDMDecoder()
    payloads = [struct.pack(">I", 24) + rng.bytes(404) for _ in range(40_000)]
    lucky = [p for p in payloads if isinstance(decoder(p, 0.0), TelemetrySample)]
    assert len(lucky) > 10  # the flood really carries plausible samples
    with UdpReceiver(fgnetfdm.FGNetFDMDecoder(), max_packets_per_poll=1000, max_poll_s=1.0,
                     receive_buffer_bytes=1 << 20) as rx:  # fmt: skip
        for start in range(0, len(payloads), 500):
            for p in payloads[start : start + 500]:
                flooder.sendto(p, rx.address)
            drain(rx)
        assert rx.locked_to is None and rx.stats.accepted == 0 and rx.stats.unconfirmed > 0
        lock_to(rx, real)  # the simulator, arriving after the flood, takes the lock
        check_invariant(rx.stats)


def test_source_filter_by_ip_locks_the_port_only_when_asked(sockets):
    a, b = sockets(), sockets()
    with (
        UdpReceiver(fgnetfdm.FGNetFDMDecoder(), source=LOCAL, max_poll_s=1.0) as any_port,
        UdpReceiver(fgnetfdm.FGNetFDMDecoder(), source=LOCAL, lock_first_sender=True, max_poll_s=1.0) as locking,
    ):
        a.sendto(fdm(), any_port.address)
        drain(any_port, until=lambda r: r.stats.accepted == 1)
        lock_to(locking, a)
        for rx in (any_port, locking):
            b.sendto(fdm(), rx.address)
            drain(rx, until=lambda r, want=rx.stats.received + 1: r.stats.received == want)
        assert any_port.stats.filtered == 0 and any_port.stats.stale + any_port.stats.accepted == 2
        assert locking.stats.filtered == 1 and locking.locked_to == f"{LOCAL}:{a.getsockname()[1]}"


@pytest.mark.parametrize(
    "text, expected",
    [("127.0.0.1", "127.0.0.1"), ("127.0.0.1:5500", ("127.0.0.1", 5500)), ("localhost", "127.0.0.1")],
)
def test_parse_accept_from(text, expected):
    assert parse_accept_from(text) == expected


@pytest.mark.parametrize(
    "text", ["1.2.3.4:abc", "1.2.3.4:-5", ":-5", "1.2.3.4:99999", "1.2.3.4:0", "::1", "", "no-such-host.invalid"]
)
def test_parse_accept_from_refuses_with_one_line_naming_the_parameter(text):
    with pytest.raises(ConfigError, match=r"^source_filter: ") as err:
        parse_accept_from(text)
    assert "\n" not in str(err.value)


def test_open_source_takes_the_text_or_the_parsed_filter():
    for filt in ("127.0.0.2", ("127.0.0.2", 5000), "127.0.0.2:5000"):
        src = open_source("fgnetfdm://127.0.0.1:0", source_filter=filt)
        try:
            assert src.stats["received"] == 0 and "locked_to" in src.stats
        finally:
            src.close()
    with pytest.raises(ConfigError, match=r"^source_filter: "):
        open_source("fgnetfdm://127.0.0.1:0", source_filter="1.2.3.4:abc")


# ----------------------------------------------------------------------------- poisoning


def flight(n=600, rate=60.0):
    """A clean flight whose roll and heading wrap through ±π: (t, f, w, attitude) per sample."""
    t = np.arange(n) / rate
    att = np.stack([0.9 * t - 0.5, 0.3 * np.sin(t), 3.0 + 0.2 * t], axis=1)
    att_wrapped = (att + np.pi) % (2 * np.pi) - np.pi
    w = np.stack([0.9 + 0.1 * np.cos(t), 0.3 * np.cos(t), 0.2 + 0.05 * np.sin(2 * t)], axis=1)
    f = np.stack([np.sin(t), 0.2 * np.cos(3 * t), -G + 0.5 * np.sin(t)], axis=1)
    return [fdm(f[k], w[k], att_wrapped[k]) for k in range(n)]


def test_one_huge_roll_does_not_poison_the_net_fdm_decoder():
    """The review's poisoning: one φ = 1e20 packet (everything else plausible), then a clean flight."""
    packets = flight()
    clean, poisoned = fgnetfdm.FGNetFDMDecoder(), fgnetfdm.FGNetFDMDecoder()
    assert poisoned(fdm(phi=1e20), 0.0) is IMPLAUSIBLE
    assert poisoned(fdm(phi=3.4e38), 0.0) is IMPLAUSIBLE
    for k, packet in enumerate(packets):
        a, b = clean(packet, k / 60), poisoned(packet, k / 60)
        np.testing.assert_allclose(b.angular_velocity, a.angular_velocity, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(b.attitude, a.attitude)
    assert a.attitude[0] > 2 * math.pi  # the roll really was unwrapped across ±π


def test_poisoned_packet_over_the_wire_changes_no_later_sample(sockets):
    sender = sockets()
    packets = flight(120)
    results = {}
    for name, first in (("clean", []), ("poisoned", [fdm(phi=1e20)])):
        with UdpReceiver(fgnetfdm.FGNetFDMDecoder(), max_poll_s=1.0) as rx:
            got = []
            for packet in first + packets:
                sender.sendto(packet, rx.address)
                before = rx.stats.received
                drain(rx, until=lambda r, b=before: r.stats.received > b)
                got.append(rx.decoder.sequence)
            results[name] = rx
    assert results["poisoned"].stats.implausible == 1 and results["poisoned"].decoder.sequence == 120
    assert results["clean"].decoder._roll == results["poisoned"].decoder._roll


def test_rref_garbage_channel_never_persists():
    decoder = xplane.RrefDecoder()
    index = {c.dataref: k + 1 for k, c in enumerate(xplane.DEFAULT_CHANNELS)}
    base = {c.dataref: 0.0 for c in xplane.DEFAULT_CHANNELS}
    base["sim/flightmodel/forces/g_nrml"] = 1.0
    base["sim/time/total_running_time_sec"] = 10.0
    s = decoder(xplane.encode_rref([(index[k], v) for k, v in base.items()]), 0.0)
    assert isinstance(s, TelemetrySample)
    # One packet: a good g_nrml and a garbage pitch: rejected as a whole.
    bad = xplane.encode_rref(
        [(index["sim/flightmodel/forces/g_nrml"], 1.2), (index["sim/flightmodel/position/theta"], 1e6)]
    )
    assert decoder(bad, 0.1) is IMPLAUSIBLE
    later = decoder(xplane.encode_rref([(index["sim/time/total_running_time_sec"], 10.1)]), 0.2)
    assert later.attitude[1] == 0.0 and later.specific_force[2] == pytest.approx(-G)
    # A huge (finite) heading cannot reach the unwrap state either.
    assert decoder(xplane.encode_rref([(index["sim/flightmodel/position/psi"], 1e20)]), 0.3) is IMPLAUSIBLE
    s = decoder(xplane.encode_rref([(index["sim/flightmodel/position/psi"], 10.0)]), 0.4)
    assert s.attitude[2] == pytest.approx(10 * DEG)


def test_data_decoder_rejects_implausible_attitude_and_time():
    decoder = xplane.DataDecoder(xplane.XPLANE_11_DATA)

    def packet(pitch=0.0, roll=0.0, t=5.0):
        return xplane.encode_data(
            {
                1: (0, t, 0, 0, 0, 0, 0, 0),
                4: (0, 0, 0, 0, 1.0, 0, 0, 0),
                16: (0,) * 8,
                17: (pitch, roll, 0, 0, 0, 0, 0, 0),
            }
        )

    assert decoder(packet(pitch=95.0), 0.0) is IMPLAUSIBLE
    assert decoder(packet(roll=1e20), 0.0) is IMPLAUSIBLE
    assert decoder(packet(t=1e30), 0.0) is IMPLAUSIBLE
    s = decoder(packet(roll=170.0), 0.0)
    assert s.attitude[0] == pytest.approx(170 * DEG, rel=1e-6)


def test_plausibility_reasons():
    ok = TelemetrySample(0.0, 0.0, 0, np.array([0, 0, -G]), np.zeros(3), np.array([0.1, 0.2, 50.0]), np.zeros(3))
    assert plausibility.plausible(ok) and plausibility.reason(ok) is None  # an unwrapped heading may exceed 2π
    bad = {
        "specific_force": dataclasses.replace(ok, specific_force=np.array([0, 0, -31 * G])),
        "angular_velocity": dataclasses.replace(ok, angular_velocity=np.array([21.0, 0, 0])),
        "angular_acceleration": dataclasses.replace(ok, angular_acceleration=np.array([0, 201.0, 0])),
        "pitch": dataclasses.replace(ok, attitude=np.array([0, 1.6, 0])),
        "roll/yaw": dataclasses.replace(ok, attitude=np.array([1e7, 0, 0])),
        "time": dataclasses.replace(ok, t=math.inf),
    }
    for word, sample in bad.items():
        assert not plausibility.plausible(sample)
        assert word in plausibility.reason(sample)
    nan = dataclasses.replace(ok, angular_velocity=np.array([math.nan, 0, 0]))
    assert not plausibility.plausible(nan)


# ----------------------------------------------------------------------------- sample-time spoofing


def rref_frame(t, g_nrml=1.0):
    values = {c.dataref: 0.0 for c in xplane.DEFAULT_CHANNELS}
    values["sim/flightmodel/forces/g_nrml"] = g_nrml
    values["sim/time/total_running_time_sec"] = t
    return xplane.encode_rref([(k + 1, values[c.dataref]) for k, c in enumerate(xplane.DEFAULT_CHANNELS)])


def stream_with_spoofs(rx, real, spoofer, seconds=2.0, rate=60.0, spoof_every_s=1.0):
    """Real frames at ``rate`` and a t + 0.99 s spoof once a second; the accepted samples."""
    accepted, t0, n = [], 100.0, int(seconds * rate)
    next_spoof = 1
    for k in range(n):
        t_sim = t0 + k / rate
        real.sendto(rref_frame(t_sim), rx.address)
        accepted += drain(rx, until=lambda r, want=rx.stats.received + 1: r.stats.received >= want)
        if k / rate >= next_spoof * spoof_every_s:
            spoofer.sendto(rref_frame(t_sim + 0.99, g_nrml=2.5), rx.address)
            accepted += drain(rx, until=lambda r, want=rx.stats.received + 1: r.stats.received >= want)
            next_spoof += 1
        time.sleep(1.0 / rate)
    return accepted


def test_spoofer_on_another_port_is_filtered(sockets):
    real, spoofer = sockets(), sockets()
    with UdpReceiver(xplane.RrefDecoder(), max_poll_s=1.0) as rx:
        accepted = stream_with_spoofs(rx, real, spoofer)
        assert rx.stats.filtered == 1 and rx.stats.time_jump == 0 and rx.stats.out_of_order == 0
        gaps = np.diff([s.t for s in accepted])
        assert gaps.max() < 0.1 and all(s.specific_force[2] == pytest.approx(-G) for s in accepted)


def test_one_spoof_a_second_from_the_same_sender_never_mutes_the_real_stream(sockets):
    real = sockets()
    with UdpReceiver(xplane.RrefDecoder(), lock_first_sender=False, max_poll_s=1.0) as rx:
        accepted = stream_with_spoofs(rx, real, real, seconds=2.5)
        st = rx.stats
        assert st.time_jump == 2 and st.out_of_order == 0 and st.restarts == 0
        gaps = np.diff([s.t for s in accepted])
        assert gaps.max() < 0.1  # before issue 13: a 0.98 s hole after each spoof
        assert all(s.specific_force[2] == pytest.approx(-G) for s in accepted)  # no spoofed sample delivered
        check_invariant(st)


def test_a_genuine_restart_is_followed_within_a_bounded_time(sockets):
    sender = sockets()
    rate = 60.0
    with UdpReceiver(xplane.RrefDecoder(), max_poll_s=1.0) as rx:
        for k in range(30):
            sender.sendto(rref_frame(500.0 + k / rate), rx.address)
            drain(rx, until=lambda r, want=rx.stats.received + 1: r.stats.received >= want)
            time.sleep(1 / rate)
        frames = 0
        while rx.stats.restarts == 0 and frames < 120:  # the simulator restarted: its clock starts again at 0
            sender.sendto(rref_frame(frames / rate), rx.address)
            drain(rx, until=lambda r, want=rx.stats.received + 1: r.stats.received >= want)
            frames += 1
            time.sleep(1 / rate)
        # Switched once the old clock had been silent for switch_after_s (0.25 s, 15 frames at 60 Hz; a slower
        # machine only makes wall time pass faster per frame) and the new one had continued for 3 samples.
        assert rx.stats.restarts == 1
        assert 3 <= frames <= math.ceil(rx.timeline.switch_after_s * rate) + 1
        assert rx.stats.time_jump == frames - 1


def test_timeline_rule_directly():
    tl = Timeline(max_time_step_s=0.05, restart_after_s=1.0, switch_after_s=0.25, confirm_samples=3)
    assert tl.offer(10.0, 0.0) == "accept"
    assert tl.offer(10.99, 0.001) == "time_jump"  # the spoof
    assert tl.offer(10.0167, 0.0167) == "accept"  # the real stream continues
    assert tl.offer(10.0, 0.02) == "out_of_order"
    assert tl.offer(12.0, 2.0) == "accept"  # 2 s of lost packets: sim time kept pace with the wall clock
    assert tl.offer(15.0, 2.01) == "time_jump"
    assert tl.offer(15.01, 2.02) == "time_jump"
    assert tl.offer(15.02, 2.03) == "time_jump"  # confirmed, but the current timeline is not silent yet
    assert tl.offer(15.3, 2.3) == "switch"


# ----------------------------------------------------------------------------- X-Plane channels: sign and unit

# Written from the sources (px4xplane, MatrixPilot/Austin Meyer, ArduPilot, QGroundControl), not from channels.py:
# (raw value sent, what the sample must say in SI body FRD).
RREF_EXPECTED = {
    "sim/flightmodel/forces/g_axil": (-0.3, ("specific_force", 0, 0.3 * G)),  # take-off roll: f_x > 0
    "sim/flightmodel/forces/g_side": (0.1, ("specific_force", 1, 0.1 * G)),
    "sim/flightmodel/forces/g_nrml": (1.0, ("specific_force", 2, -G)),  # level flight: f_z = -g
    "sim/flightmodel/position/P": (10.0, ("angular_velocity", 0, 10 * DEG)),  # roll right +, deg/s
    "sim/flightmodel/position/Q": (-4.0, ("angular_velocity", 1, -4 * DEG)),
    "sim/flightmodel/position/R": (2.0, ("angular_velocity", 2, 2 * DEG)),
    "sim/flightmodel/position/P_dot": (30.0, ("angular_acceleration", 0, 30 * DEG)),  # deg/s²
    "sim/flightmodel/position/Q_dot": (-6.0, ("angular_acceleration", 1, -6 * DEG)),
    "sim/flightmodel/position/R_dot": (0.5, ("angular_acceleration", 2, 0.5 * DEG)),
    "sim/flightmodel/position/phi": (30.0, ("attitude", 0, 30 * DEG)),
    "sim/flightmodel/position/theta": (5.0, ("attitude", 1, 5 * DEG)),
    "sim/flightmodel/position/psi": (350.0, ("attitude", 2, 350 * DEG)),
    "sim/time/paused": (1.0, ("paused", 0, True)),
    "sim/time/total_running_time_sec": (123.5, ("time", 0, 123.5)),
}
DATA_EXPECTED = {  # (version, group, slot): (raw, expected)
    **{
        (v, g, s): e
        for v in (11, 12)
        for (g, s), e in {
            (4, 4): (1.0, ("specific_force", 2, -G)),
            (4, 5): (-0.3, ("specific_force", 0, 0.3 * G)),  # dataref sign (contested for DATA)
            (4, 6): (0.1, ("specific_force", 1, 0.1 * G)),
            (17, 0): (5.0, ("attitude", 1, 5 * DEG)),  # pitch
            (17, 1): (-30.0, ("attitude", 0, -30 * DEG)),  # roll
            (17, 2): (181.0, ("attitude", 2, 181 * DEG)),  # true heading
            (1, 1): (99.25, ("time", 0, 99.25)),
        }.items()
    },
    (11, 16, 0): (0.1, ("angular_velocity", 1, 0.1)),  # X-Plane 11: Q, P, R in rad/s
    (11, 16, 1): (-0.2, ("angular_velocity", 0, -0.2)),
    (11, 16, 2): (0.05, ("angular_velocity", 2, 0.05)),
    (12, 16, 0): (10.0, ("angular_velocity", 0, 10 * DEG)),  # X-Plane 12: P, Q, R in deg/s
    (12, 16, 1): (-4.0, ("angular_velocity", 1, -4 * DEG)),
    (12, 16, 2): (2.0, ("angular_velocity", 2, 2 * DEG)),
}


def sample_value(sample, quantity, component):
    if quantity == "paused":
        return sample.paused
    if quantity == "time":
        return sample.t
    return getattr(sample, quantity)[component]


def neutral(quantity):
    return {"paused": False, "time": None}.get(quantity, 0.0)


def check_only(sample, quantity, component, expected):
    assert sample_value(sample, quantity, component) == pytest.approx(expected, rel=1e-6)
    for q in ("specific_force", "angular_velocity", "attitude", "angular_acceleration"):
        values = getattr(sample, q)
        if values is None:
            continue
        for k in range(3):
            if (q, k) != (quantity, component):
                assert values[k] == 0.0, (q, k)


@pytest.mark.parametrize("channel", [c for c in CHANNELS if c.protocol == "rref"], ids=lambda c: c.name)
def test_rref_channel_sign_and_unit(channel):
    raw, (quantity, component, expected) = RREF_EXPECTED[channel.name]
    values = {c.dataref: 0.0 for c in xplane.DEFAULT_CHANNELS}
    values[channel.name] = raw
    sample = xplane.RrefDecoder()(
        xplane.encode_rref([(k + 1, values[c.dataref]) for k, c in enumerate(xplane.DEFAULT_CHANNELS)]), 7.0
    )
    assert isinstance(sample, TelemetrySample)
    check_only(sample, quantity, component, expected)
    if quantity != "time":
        assert sample.t == 0.0


@pytest.mark.parametrize(
    "channel", [c for c in CHANNELS if c.protocol != "rref"], ids=lambda c: f"{c.protocol}-{c.name}"
)
def test_data_channel_sign_and_unit(channel):
    version = int(channel.protocol[4:])
    raw, (quantity, component, expected) = DATA_EXPECTED[(version, channel.group, channel.slot)]
    groups = {g: [0.0] * 8 for g in (1, 4, 16, 17)}
    groups[channel.group][channel.slot] = raw
    layout = xplane.data_layout(version)
    sample = xplane.DataDecoder(layout)(xplane.encode_data({g: tuple(v) for g, v in groups.items()}), 7.0)
    assert isinstance(sample, TelemetrySample)
    check_only(sample, quantity, component, expected)


def test_every_channel_has_a_hand_written_expectation():
    rref = {c.name for c in CHANNELS if c.protocol == "rref"}
    data = {(int(c.protocol[4:]), c.group, c.slot) for c in CHANNELS if c.protocol != "rref"}
    assert rref == set(RREF_EXPECTED) and data == set(DATA_EXPECTED)
    assert {c.name for c in CHANNELS if c.status == "contested"} == {"group 4 slot 5", "group 4 slot 6"}


# ----------------------------------------------------------------------------- X-Plane DATA versions


def rotating_data(version, n=60, rate=30.0):
    """DATA packets of an aircraft rolling and pitching, laid out as X-Plane ``version`` sends them."""
    out = []
    for k in range(n):
        t = k / rate
        roll, pitch, yaw = 20 * math.sin(t), 10 * math.sin(0.7 * t), 90.0
        p = 20 * math.cos(t) * DEG  # roll rate (pitch small: p ≈ φ̇)
        q = 7 * math.cos(0.7 * t) * DEG * math.cos(roll * DEG)
        r = -7 * math.cos(0.7 * t) * DEG * math.sin(roll * DEG)
        rates = (q, p, r, 0, 0, 0, 0, 0) if version == 11 else (p / DEG, q / DEG, r / DEG, 0, 0, 0, 0, 0)
        out.append(
            xplane.encode_data(
                {
                    1: (0, 50.0 + t, 0, 0, 0, 0, 0, 0),
                    4: (0, 0, 0, 0, 1.0, 0, 0, 0),
                    16: rates,
                    17: (pitch, roll, yaw, 0, 0, 0, 0, 0),
                }
            )
        )
    return out


def test_data_version_is_checked_against_the_motion():
    right = xplane.DataDecoder(xplane.XPLANE_12_DATA)
    assert all(isinstance(right(p, 0.0), TelemetrySample) for p in rotating_data(12))
    assert right.check.detected == 12 and right.error is None
    wrong = xplane.DataDecoder(xplane.XPLANE_11_DATA)
    results = [wrong(p, 0.0) for p in rotating_data(12)]
    assert results[0] is not None and results[-1] is None and wrong.layout_mismatches > 0
    assert wrong.error.startswith("source: xplane-data version=11 but the motion matches X-Plane 12")
    assert "\n" not in wrong.error
    eleven = xplane.DataDecoder(xplane.XPLANE_11_DATA)
    assert all(isinstance(eleven(p, 0.0), TelemetrySample) for p in rotating_data(11))
    assert eleven.check.detected == 11


def test_data_at_rest_claims_no_version():
    decoder = xplane.DataDecoder(xplane.XPLANE_11_DATA)
    rest = xplane.encode_data({4: (0, 0, 0, 0, 1.0, 0, 0, 0), 16: (0,) * 8, 17: (0,) * 8})
    for k in range(100):
        assert isinstance(decoder(rest, k / 30), TelemetrySample)
    assert decoder.check.detected is None


def test_xplane_data_url_needs_a_version_and_reports_a_mismatch(sockets):
    with pytest.raises(ConfigError, match=r"^source: .*version=11"):
        open_source("xplane-data://127.0.0.1:0")
    with pytest.raises(ConfigError, match=r"^source: xplane-data version must be 11 or 12"):
        open_source("xplane-data://127.0.0.1:0?version=13")
    src = open_source("xplane-data://127.0.0.1:0?version=11")
    try:
        sender = sockets()
        for packet in rotating_data(12):
            sender.sendto(packet, src.receiver.address)
        drain(src.receiver, until=lambda r: r.stats.received == 60)
        stats = src.stats
        assert stats["layout_mismatches"] > 0 and stats["error"].startswith("source: xplane-data version=11")
        assert stats["received"] == sum(stats[k] for k in OUTCOMES)
    finally:
        src.close()
    src = open_source("xplane-data://127.0.0.1:0?version=12")
    assert src.receiver.decoder.layout is xplane.XPLANE_12_DATA
    src.close()


def test_no_sample_marker_still_means_incomplete():
    assert xplane.DataDecoder()(xplane.encode_data({3: (1,) * 8}), 0.0) is NO_SAMPLE


def test_rref_client_locks_xplanes_port_and_releases_it_on_resubscription(sockets):
    xp, xp_restarted, intruder = sockets(), sockets(), sockets()
    with xplane.XPlaneRrefClient(xplane_address=xp.getsockname(), resubscribe_after_s=2.0) as client:
        rx = client.receiver
        client.poll(now=0.0)
        xp.settimeout(2.0)
        _, client_addr = xp.recvfrom(2048)
        for k in range(LOCK_CONFIRM_SAMPLES):  # the streak that takes the lock
            xp.sendto(rref_frame(10.0 - 0.01 * (LOCK_CONFIRM_SAMPLES - 1 - k)), client_addr)
        drain(rx, now=0.1, until=lambda r: r.stats.accepted == 1)
        assert rx.locked_to == f"{LOCAL}:{xp.getsockname()[1]}"
        intruder.sendto(rref_frame(10.01, g_nrml=2.5), client_addr)  # same IP (loopback), another port
        drain(rx, now=0.2, until=lambda r: r.stats.filtered == 1)
        assert rx.stats.filtered == 1
        # X-Plane restarts: silence, a new subscription, answers from a new port with a new clock.
        client.poll(now=3.0)
        assert client.subscriptions_sent == 2 and rx.locked_to is None
        for k in range(LOCK_CONFIRM_SAMPLES + 3):  # the lock's streak, then the new clock's confirmation
            xp_restarted.sendto(rref_frame(0.5 + k / 60), client_addr)
            drain(rx, now=3.1 + k / 60, until=lambda r, want=rx.stats.received + 1: r.stats.received >= want)
        assert rx.locked_to == f"{LOCAL}:{xp_restarted.getsockname()[1]}" and rx.stats.restarts == 1
