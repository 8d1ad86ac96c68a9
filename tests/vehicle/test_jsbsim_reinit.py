"""JSBSim flights: a re-initialisation inside a script is cut off and noted; rate and length bounds."""

from pathlib import Path

import numpy as np
import pytest

from motionbase.cli.app import flag_words
from motionbase.errors import ConfigError
from motionbase.vehicle import jsbsim_flight
from motionbase.vehicle.jsbsim_flight import (
    MAX_SAMPLE_RATE_HZ,
    list_scenarios,
    load_scenario,
    run_scenario,
)

DOUBLET = "jsbsim:scripts/c172_elevator_doublet.xml"  # trims at t = 1 s and again at t = 20 s, ends at 40 s


def physical_steps_ok(motion) -> np.ndarray:
    """Per sample: is the step in ω within what the recorded ω̇ integrates to (a factor 2 for the curvature)?"""
    dw = np.abs(np.diff(motion.angular_velocity, axis=0))
    wd = np.maximum(np.abs(motion.angular_acceleration[1:]), np.abs(motion.angular_acceleration[:-1]))
    return np.all(dw <= 2.0 * wd * np.diff(motion.t)[:, None] + 1e-4, axis=1)


@pytest.fixture(scope="module")
def doublet():
    return run_scenario(DOUBLET)


def test_the_doublet_recording_starts_after_the_last_retrim_and_says_so(doublet):
    (note,) = doublet.notes
    assert note.startswith("JSBSim re-initialised the aircraft 2 times (the script's trim at t = 1.00 s, trim at")
    assert "t = 20.00 s" in note and "the recording starts after the last (the first 20.00 s are dropped)" in note
    m = doublet.motion
    assert m.t[0] == pytest.approx(20.0, abs=0.011) and m.t[-1] == pytest.approx(40.0, abs=0.011)
    assert physical_steps_ok(m).all()  # no step in the rates that the accelerations do not explain
    assert doublet.motion_cg.t[0] == m.t[0] and len(doublet.eye_offset_m) == len(m)


def test_the_cut_removes_a_real_jump(doublet):
    # The same script flown to just before the re-trim: its last yaw rate is the 8.5 °/s the trim zeroes.
    before = run_scenario(DOUBLET, duration_s=19.99)
    (note,) = before.notes
    assert "at t = 1.00 s (the script's trim); the recording starts after it (the first 1.00 s" in note
    assert before.motion.t[0] == pytest.approx(1.0, abs=0.011)
    r_before, r_after = before.motion.angular_velocity[-1, 2], doublet.motion.angular_velocity[0, 2]
    assert np.degrees(abs(r_before)) > 8.0 and abs(r_after) < 1e-3
    # Across the re-trim that step is about 10x more than any ω̇ explains; the test above would catch it.
    joined = np.abs(r_before - r_after)
    bound = 2.0 * max(abs(before.motion.angular_acceleration[-1, 2]), abs(doublet.motion.angular_acceleration[0, 2]))
    assert joined > 10 * (bound * 0.01 + 1e-4)


def test_a_reset_to_the_initial_conditions_is_noted_too():
    rec = run_scenario("jsbsim:scripts/c172_cruise_8K.xml", 50.0, duration_s=60.0)  # resets at 25 s, twice
    (note,) = rec.notes
    assert "reset at t = 25.0" in note and "reset at t = 50.0" in note and note.count("trim at") == 3
    assert rec.motion.t[0] > 50.0 and physical_steps_ok(rec.motion).all()


@pytest.mark.parametrize("name", list_scenarios())
def test_the_built_in_scenarios_trim_before_recording_and_have_no_notes(name):
    rec = run_scenario(name, duration_s=5.0)
    assert rec.notes == ()
    assert rec.motion.t[0] == 0.0 and len(rec.motion) == 501


def test_a_retrim_at_the_very_end_leaves_nothing_and_says_so():
    with pytest.raises(ConfigError, match=r"re-initialised the aircraft .* nothing is left to record"):
        run_scenario(DOUBLET, duration_s=1.0)


# ----------------------------------------------------------------------------- bounds


@pytest.mark.parametrize("rate, shown", [(1e9, "1e+09"), (1000.5, "1000.5"), (0.5, "0.5"), (0.0, "0"), (-5, "-5")])
def test_the_sample_rate_is_bounded_before_anything_is_allocated(monkeypatch, rate, shown):
    def no_jsbsim(*args, **kwargs):
        raise AssertionError("JSBSim was started")

    monkeypatch.setattr(jsbsim_flight.jsbsim, "FGFDMExec", no_jsbsim)
    with pytest.raises(ConfigError) as info:
        load_scenario("b737-turns", sample_rate_hz=rate)
    assert str(info.value) == f"sample_rate_hz: must be between 1 and 1000 Hz, got {shown}"
    assert flag_words(str(info.value)).startswith("--rate: must be between 1 and 1000 Hz")


@pytest.mark.parametrize("rate", [float("nan"), "fast", None])
def test_a_rate_that_is_no_number_is_refused(rate):
    with pytest.raises(ConfigError, match=r"^sample_rate_hz: must be between 1 and 1000 Hz, got"):
        load_scenario("b737-turns", sample_rate_hz=rate)


def test_the_fastest_rate_flies():
    m = load_scenario("b737-turns", sample_rate_hz=MAX_SAMPLE_RATE_HZ, duration_s=0.05)
    assert len(m) == 51


def test_a_flight_longer_than_memory_allows_is_refused_before_flying(monkeypatch):
    def no_jsbsim(*args, **kwargs):
        raise AssertionError("JSBSim was started")

    monkeypatch.setattr(jsbsim_flight.jsbsim, "FGFDMExec", no_jsbsim)
    with pytest.raises(ConfigError) as info:
        load_scenario("jsbsim:scripts/weather-balloon.xml", sample_rate_hz=100.0)  # end="600000"
    message = str(info.value)
    assert message.startswith("duration_s: a flight of 600000 s at 100 Hz is 60,000,001 samples, more than")
    assert "give a shorter --duration or a lower --rate" in flag_words(message)


def test_a_script_that_outruns_its_end_time_stops_at_the_bound(monkeypatch):
    # c172_cruise_8K ends at 40 s but resets itself at 25 s twice: it flies 60 s.
    monkeypatch.setattr(jsbsim_flight, "MAX_FLIGHT_SAMPLES", 2500)
    with pytest.raises(ConfigError, match=r"^duration_s: the flight reached 2,500 samples \(50 s at 50 Hz\)"):
        load_scenario("jsbsim:scripts/c172_cruise_8K.xml", sample_rate_hz=50.0)


@pytest.mark.slow
def test_a_linearising_script_writes_nothing_into_the_working_directory(tmp_path, monkeypatch):
    """JSBSim's ``simulation/do_linearization`` writes ``<model>_lin.sce`` to the process's cwd: the flight
    runs in its scratch directory, so the user's directory stays as it was (and the cwd comes back)."""
    monkeypatch.chdir(tmp_path)
    load_scenario("jsbsim:scripts/737_cruise_steady_turn_linearize.xml", duration_s=20.0)
    assert list(tmp_path.iterdir()) == []
    assert Path.cwd() == tmp_path


def test_start_and_duration_count_from_the_flight_start_past_a_dropped_reinit():
    """--start and --duration are both the flight's clock: the flight is flown for start + duration from
    its start, and the window is cut on the same clock (clipped by the re-initialisation, not shifted)."""
    from motionbase.vehicle import load_vehicle_motion, open_vehicle

    motion = load_vehicle_motion(DOUBLET, 100.0, 10.0, start_s=25.0)
    assert motion.t[0] == pytest.approx(25.0) and motion.t[-1] == pytest.approx(35.0)
    source = open_vehicle(DOUBLET, start_s=25.0, duration_s=10.0)
    assert source.n_samples == len(motion)
