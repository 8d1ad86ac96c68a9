"""The built-in JSBSim scenarios of the cueing comparison: each flies what its description says."""

import numpy as np
import pytest

from motionbase.vehicle.jsbsim_flight import SCENARIOS, list_scenarios, run_scenario

# JSBSim flights: `pytest -m 'not slow'` skips them.
pytestmark = pytest.mark.slow

AGL, SINK, WOW_LEFT, WOW_RIGHT = "position/h-agl-ft", "velocities/h-dot-fps", "gear/unit[1]/WOW", "gear/unit[2]/WOW"
PITCH_DEG, BANK_DEG, BETA_DEG, ALT = "attitude/theta-deg", "attitude/phi-deg", "aero/beta-deg", "position/h-sl-ft"
NEW = ("b737-landing", "b737-pitch", "b737-yaw")


@pytest.fixture(scope="module")
def landing():
    return run_scenario("b737-landing", 100.0, record=(AGL, SINK, WOW_LEFT, WOW_RIGHT, PITCH_DEG, "velocities/vc-kts"))


@pytest.fixture(scope="module")
def pitch():
    return run_scenario("b737-pitch", 100.0, record=(ALT, BANK_DEG))


@pytest.fixture(scope="module")
def yaw():
    return run_scenario("b737-yaw", 100.0, record=(BETA_DEG, BANK_DEG, ALT))


def deg(a):
    return np.degrees(a)


def test_new_scenarios_are_listed_with_a_description():
    for name in NEW:
        assert name in list_scenarios()
        assert SCENARIOS[name].description and SCENARIOS[name].aircraft == "737"
        assert SCENARIOS[name].duration_s == 30.0


@pytest.mark.parametrize("name", NEW)
def test_deterministic_and_starts_trimmed_without_spikes(name):
    """Same flight twice, bit for bit; trimmed at the start (no rate); no reset or jump later (ω̇ bounded)."""
    a = run_scenario(name, 100.0, duration_s=30.0).motion
    b = run_scenario(name, 100.0, duration_s=30.0).motion
    assert len(a) == 3001
    for field in ("specific_force", "angular_velocity", "angular_acceleration", "attitude"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert np.abs(deg(a.angular_velocity[0])).max() < 0.01
    assert np.abs(deg(a.angular_acceleration)).max() < 30.0  # deg/s²: pilot inputs are slewed, no trim mid-run
    assert np.abs(np.diff(deg(a.angular_velocity), axis=0)).max() < 0.5  # deg/s per 10 ms sample


def test_landing_flares_and_touches_down_with_a_sink_rate(landing):
    m, p = landing.motion, landing.properties
    wow = (p[WOW_LEFT] > 0) | (p[WOW_RIGHT] > 0)
    assert not wow[0] and wow[-1]
    td = int(np.argmax(wow))
    assert 12.0 < m.t[td] - m.t[0] < 25.0
    assert wow[td:].all()  # no bounce: stays on the ground to the end
    # on the 3° glideslope at 140 kt first: 140 kt · sin 3° ≈ 12.4 ft/s down
    early = m.t - m.t[0] < 5.0
    np.testing.assert_allclose(p[SINK][early], -12.4, atol=0.5)
    sink_at_touchdown = -p[SINK][td - 1]
    assert 0.5 < sink_at_touchdown < 6.0  # ft/s: flared, but a real touchdown
    assert -p[SINK][early].mean() > 4 * sink_at_touchdown
    flare = int(np.argmax(p[AGL] < 40.0))
    assert p[PITCH_DEG][flare:td].max() > p[PITCH_DEG][flare] + 1.0  # nose up in the flare
    assert -m.specific_force[flare : td + 100, 2].min() > 1.1 * 9.80665  # the flare and touchdown in heave
    assert p["velocities/vc-kts"][-1] < p["velocities/vc-kts"][td] - 20.0  # braking on the rollout


def test_pitch_manoeuvre_pitches_and_only_pitches(pitch):
    m, p = pitch.motion, pitch.properties
    q = deg(m.angular_velocity[:, 1])
    assert q.max() > 2.0 and q.min() < -2.0  # deg/s, both ways
    assert np.abs(deg(m.angular_velocity[:, [0, 2]])).max() < 0.5
    assert np.abs(p[BANK_DEG]).max() < 1.0
    fz = -m.specific_force[:, 2] / 9.80665
    assert fz.max() > 1.2 and fz.min() < 0.8  # load factor of the steps and the doublet
    assert np.abs(p[ALT] - p[ALT][0]).max() < 1000.0


def test_yaw_manoeuvre_yaws_with_sideslip_and_wings_held_level(yaw):
    m, p = yaw.motion, yaw.properties
    r = deg(m.angular_velocity[:, 2])
    assert r.max() > 3.0 and r.min() < -3.0  # deg/s: the doublet and the Dutch roll
    assert np.abs(p[BETA_DEG]).max() > 2.0
    steady = (m.t - m.t[0] > 21.0) & (m.t - m.t[0] < 24.0)  # rudder step held: a steady sideslip
    assert p[BETA_DEG][steady].min() > 1.0
    assert np.abs(m.specific_force[steady, 1]).min() > 0.3  # side force felt, m/s²
    assert np.abs(p[BANK_DEG]).max() < 15.0
    assert np.abs(p[ALT] - p[ALT][0]).max() < 200.0
