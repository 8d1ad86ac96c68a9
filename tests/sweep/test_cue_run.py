"""Run kind "cue": the nominal variant is the direct cue run; the tuned parameters move it the right way."""

from __future__ import annotations

import numpy as np
import pytest

from motionbase.cueing import tuning
from motionbase.cueing.algorithm import load_cueing
from motionbase.cueing.perception import AXES
from motionbase.cueing.pipeline import cue_summary, run_cue
from motionbase.errors import ConfigError
from motionbase.motion import STANDARD_GRAVITY, VehicleMotion
from motionbase.sweep import cue_run
from motionbase.sweep.cue_run import CUE, CueSettings, evaluate
from motionbase.vehicle.logfile import read_motion, write_motion


def pulse(duration: float = 8.0, rate_hz: float = 50.0, surge: float = 2.0, heave: float = 0.0) -> VehicleMotion:
    """Smooth surge and heave pulses with a little roll rate (after tests/cueing/test_tuning.py's)."""
    t = np.arange(0.0, duration, 1.0 / rate_hz)
    f = np.tile([0.0, 0.0, -STANDARD_GRAVITY], (t.size, 1))
    f[:, 0] = surge * np.exp(-(((t - 2.0) / 0.6) ** 2))
    f[:, 2] += heave * np.exp(-(((t - 2.0) / 0.6) ** 2))
    w = np.zeros((t.size, 3))
    w[:, 0] = (0.1 if surge else 0.0) * np.exp(-(((t - 3.0) / 0.5) ** 2))
    return VehicleMotion(t, f, w, np.gradient(w, t, axis=0), np.zeros((t.size, 3)))


@pytest.fixture(scope="module")
def flight(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("cue-run") / "pulse.csv"
    write_motion(pulse(), path)
    return str(path)


@pytest.fixture(scope="module")
def heave(tmp_path_factory) -> str:
    """A heave pulse alone: no tilt or rotation, so the heave washout alone sets the stroke used."""
    path = tmp_path_factory.mktemp("cue-run") / "heave.csv"
    write_motion(pulse(surge=0.0, heave=2.0), path)
    return str(path)


@pytest.fixture(scope="module")
def settings(flight) -> CueSettings:
    return CueSettings(vehicle=flight, cueing="classical:paper-000", rig="electric-6dof")


def test_the_kind_is_registered_and_covers_every_tuning_space():
    from motionbase.sweep.kinds import run_kind

    assert run_kind("cue") is CUE
    names = set(CUE.parameters)
    for algo in tuning.SPACES:
        for p in tuning.parameter_space(algo).parameters:
            own = p.name if p.name.startswith("input.") else f"{algo}.{p.name}"
            assert (own if own.endswith(".scale") else own + "_scale") in names
    assert all(p.nominal == 1.0 for name, p in CUE.parameters.items() if name != "flight")
    assert len(names) == 27 + 29 + 10 - 2 * 6 + 1  # the six input gains are shared; and the flight


def test_nominal_is_the_direct_cue_run(settings, flight, electric):
    run = run_cue(read_motion(flight), electric, load_cueing("classical:paper-000"))
    summary = cue_summary(run)
    got = evaluate(settings, {}, 0)
    assert tuple(got) == CUE.metrics
    assert got["score"] == summary["cue_quality"]["score"]
    count, excess = tuning.limit_excess(run)
    assert got["objective"] == tuning.objective([summary["cue_quality"]["score"]], count, excess)
    assert got["peak_stroke_use_pct"] == max(summary["peak_stroke_use_pct"])
    assert got["violations"] == len(summary["violations"]) == 0
    for a in AXES:
        assert got[f"rms_error_{a}"] == summary["cue_quality"][a]["raw"]["rms_error"]
        assert got[f"perceived_rms_error_{a}"] == summary["cue_quality"][a]["perceived"]["rms_error"]
    # The tuner's own evaluation of the same description on the same flight agrees.
    candidate = tuning.evaluate(load_cueing("classical:paper-000"), electric, [tuning.prepare_flight("p", run.vehicle)])
    assert got["objective"] == pytest.approx(candidate.objective, rel=1e-12)
    assert evaluate(settings, {"classical.translational.x.omega_n_scale": 1.0}, 3) == got  # 1 is the base itself


def test_a_higher_washout_break_uses_less_stroke(heave):
    settings = CueSettings(vehicle=heave)
    nominal = evaluate(settings, {}, 0)
    faster = evaluate(settings, {"classical.translational.z.omega_n_scale": 2.0}, 0)
    assert faster["peak_stroke_use_pct"] < 0.7 * nominal["peak_stroke_use_pct"]
    gain = evaluate(settings, {"input.specific_force_gain.z_scale": 0.5}, 0)
    assert gain["peak_stroke_use_pct"] == pytest.approx(0.5 * nominal["peak_stroke_use_pct"], rel=0.05)


def test_the_factor_is_applied_as_the_tuner_applies_a_vector(settings):
    space = tuning.parameter_space("classical")
    base = load_cueing("classical:paper-000")
    x = space.vector(base)
    x[space.names.index("tilt.pitch.omega_n")] *= 1.5
    model = cue_run.cueing_model(settings, {"classical.tilt.pitch.omega_n_scale": 1.5})
    assert model == space.model(base, x)


def test_bad_parameters_are_one_line_errors(settings):
    with pytest.raises(ConfigError, match=r"^classical.tilt.pitch.omega_m_scale: not a parameter of cue runs") as err:
        evaluate(settings, {"classical.tilt.pitch.omega_m_scale": 1.1}, 0)
    assert "\n" not in str(err.value)
    for bad in (0.0, -1.0, float("inf"), True, "2"):
        with pytest.raises(ConfigError, match=r"^classical.tilt.pitch.omega_n_scale: must be a positive finite factor"):
            evaluate(settings, {"classical.tilt.pitch.omega_n_scale": bad}, 0)
    with pytest.raises(ConfigError, match=r"^optimal.heave.position_scale: a parameter of optimal cueing, but cueing"):
        evaluate(settings, {"optimal.heave.position_scale": 2.0}, 0)
    with pytest.raises(ConfigError, match=r"^classical.translational.x.omega_n_scale: 10 x the base's 3.1 = 31 rad/s "):
        evaluate(settings, {"classical.translational.x.omega_n_scale": 10.0}, 0)


def test_other_algorithms_vary_their_own_parameters(flight):
    optimal = CueSettings(vehicle=flight, cueing="optimal:lq-hexapod")
    nominal = evaluate(optimal, {}, 0)
    varied = evaluate(optimal, {"optimal.longitudinal.position_scale": 10.0}, 0)
    assert varied["score"] != nominal["score"]
    assert evaluate(optimal, {"classical.tilt.roll.zeta_scale": 1.0}, 0) == nominal  # other algorithms' at 1: fine


@pytest.mark.slow
def test_flight_flies_a_built_in_scenario_in_place_of_the_base_vehicle():
    """A grid over flights: flight = b737-pitch is the run whose base vehicle is jsbsim:b737-pitch."""
    base = CueSettings(vehicle="jsbsim:b737-takeoff", duration_s=8.0)
    via_parameter = evaluate(base, CUE.values({"flight": "b737-pitch"}), 0)
    direct = evaluate(CueSettings(vehicle="jsbsim:b737-pitch", duration_s=8.0), CUE.values({}), 0)
    assert via_parameter == direct
    assert via_parameter != evaluate(base, CUE.values({}), 0)


def test_flight_must_be_a_built_in_scenario():
    with pytest.raises(ConfigError, match="flight: must be one of"):
        CUE.values({"flight": "a380-ditching"})
    assert CUE.parameters["flight"].categorical
