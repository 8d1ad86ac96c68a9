"""Tuning: parameter spaces, the TOML writer, the objective, the optimiser on problems with a known optimum."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from motionbase.cueing import optimal, tuning
from motionbase.cueing import washout as wo
from motionbase.cueing.algorithm import load_cueing, parameters
from motionbase.cueing.pipeline import cue_summary, run_cue
from motionbase.errors import ConfigError
from motionbase.motion import STANDARD_GRAVITY, VehicleMotion


def surge_pulse(duration: float = 6.0, rate_hz: float = 50.0, amplitude: float = 1.5) -> VehicleMotion:
    """A smooth surge pulse with a little roll rate: something on two axes to cue."""
    t = np.arange(0.0, duration, 1.0 / rate_hz)
    f = np.tile([0.0, 0.0, -STANDARD_GRAVITY], (t.size, 1))
    f[:, 0] = amplitude * np.exp(-(((t - 2.0) / 0.6) ** 2))
    w = np.zeros((t.size, 3))
    w[:, 0] = 0.1 * np.exp(-(((t - 3.0) / 0.5) ** 2))
    return VehicleMotion(t, f, w, np.gradient(w, t, axis=0), np.zeros((t.size, 3)))


def random_inside(space: tuning.ParameterSpace, rng: np.random.Generator) -> np.ndarray:
    lo, hi = np.array(space.search_bounds).T
    return space.from_search(lo + (hi - lo) * rng.random(lo.size))


def filters_close(a: wo.ClassicalWashout, b: wo.ClassicalWashout) -> bool:
    return all(
        np.allclose(fa.num, fb.num, rtol=1e-9, atol=1e-12) and np.allclose(fa.den, fb.den, rtol=1e-9)
        for fa, fb in zip(a.filters, b.filters)
    )


# ----------------------------------------------------------------------------- spaces


@pytest.mark.parametrize("preset", wo.preset_names())
def test_classical_round_trip_and_bounds_hold_every_preset(preset):
    space = tuning.parameter_space("classical")
    model = wo.load_washout(preset)
    x = space.vector(model)
    assert space.outside(x) == [], f"{preset} lies outside the classical tuning bounds"
    rebuilt = space.model(model, x)
    assert filters_close(rebuilt, model)
    np.testing.assert_allclose(space.vector(rebuilt), x, rtol=1e-9)
    np.testing.assert_allclose(rebuilt.tilt_rate_limit, model.tilt_rate_limit, rtol=1e-12)
    assert rebuilt.specific_force_gain == model.specific_force_gain
    assert rebuilt.angular_velocity_limit == model.angular_velocity_limit  # not searched: the base's


def test_paper_000_reads_as_its_printed_parameters():
    space = tuning.parameter_space("classical")
    v = dict(zip(space.names, space.vector(wo.load_washout("paper-000"))))
    assert v["translational.x.omega_n"] == pytest.approx(3.1) and v["translational.x.zeta"] == pytest.approx(1.4)
    assert v["translational.z.omega_b"] == pytest.approx(0.2) and v["tilt.pitch.omega_n"] == pytest.approx(1.02)
    assert v["tilt.roll.rate_limit_deg_s"] == pytest.approx(3.0) and v["input.specific_force_gain.y"] == 0.7


def test_classical_vector_to_model_to_vector(rng):
    space = tuning.parameter_space("classical")
    base = wo.load_washout("paper-000")
    for _ in range(20):
        x = random_inside(space, rng)
        model = space.model(base, x)
        again = space.vector(model)
        # Three real poles can be paired two ways; either pairing is the same filter.
        assert filters_close(space.model(base, again), model)
        canonical = np.array([space.names.index(n) for n in space.names if "translational" not in n])
        np.testing.assert_allclose(again[canonical], x[canonical], rtol=1e-9)


def test_classical_space_refuses_filters_it_cannot_represent():
    space = tuning.parameter_space("classical")
    base = wo.load_washout("paper-000")
    odd = replace(base, rotational=(wo.ContinuousFilter.high_pass(1.0, 1.0, 0.3),) + base.rotational[1:])
    with pytest.raises(ConfigError, match=r"cueing: rotational.roll is not a 2nd-order high-pass"):
        space.vector(odd)


@pytest.mark.parametrize("preset", optimal.preset_names())
def test_optimal_round_trip_and_bounds(preset, rng):
    space = tuning.parameter_space("optimal")
    model = optimal.load_optimal(preset)
    x = space.vector(model)
    assert space.outside(x) == []
    assert space.model(model, x) == model
    y = random_inside(space, rng)
    np.testing.assert_array_equal(space.vector(space.model(model, y)), y)


def test_mpc_space_is_relative_to_the_start(rng):
    from motionbase.cueing import mpc

    space = tuning.parameter_space("mpc")
    base = mpc.load_mpc(mpc.preset_names()[0])
    x = space.vector(base)
    np.testing.assert_allclose(x[:4], 1.0)  # the start is 1 × its own weights
    assert space.outside(x) == [] and space.model(base, x) == base
    y = random_inside(space, rng)
    model = space.model(base, y)
    np.testing.assert_allclose(space.vector(model, base), y, rtol=1e-12)
    assert model.weights.force_error == base.weights.force_error  # held: only the ratios matter
    np.testing.assert_allclose(model.weights.position, np.array(base.weights.position) * y[1])


def test_spaces_by_name():
    assert set(tuning.SPACES) == {"classical", "optimal", "mpc"}
    with pytest.raises(ConfigError, match="cueing: algorithm 'nope' has no tuning space"):
        tuning.parameter_space("nope")
    space = tuning.parameter_space("classical")
    with pytest.raises(ConfigError, match="x: must be 27 finite numbers"):
        space.model(wo.load_washout("paper-000"), [1.0, 2.0])
    x = space.vector(wo.load_washout("paper-000"))
    np.testing.assert_allclose(space.from_search(space.to_search(x)), x, rtol=1e-14)
    assert space.outside(space.upper * 2) == space.names
    np.testing.assert_array_equal(space.clip(space.upper * 2), space.upper)


# ----------------------------------------------------------------------------- TOML


@pytest.mark.parametrize("start", ["classical:paper-000", "classical:hexapod-typical", "optimal:lq-hexapod"])
def test_document_loads_back_as_the_same_model(start, tmp_path, rng):
    base = load_cueing(start)
    space = tuning.parameter_space("optimal" if start.startswith("optimal") else "classical")
    base = replace(base, name="tuned-test", description='say "hi"\nline two', source="µ-test")
    x = random_inside(space, rng)
    path = tmp_path / "tuned.toml"
    path.write_text(tuning.toml_text(space.document(base, x), ["a header", "second line"]), encoding="utf-8")
    loaded = load_cueing(str(path))
    model = space.model(base, x)
    if start == "classical:hexapod-typical":  # its rate limits go to deg/s and back: equal to round-off
        assert filters_close(loaded, model) and loaded.name == "tuned-test"
        np.testing.assert_allclose(loaded.angular_velocity_limit, model.angular_velocity_limit, rtol=1e-14)
    else:
        assert loaded == model
    assert parameters(loaded)["description"] == 'say "hi"\nline two'
    assert path.read_text(encoding="utf-8").startswith("# a header\n# second line\n")


def test_toml_text_is_toml():
    doc = {"a": 1, "b": [0.1, 1e-20, 3.0], "c": True, "d": {"e": {"f": "x y"}, "g": 2.5}, "key with space": "v"}
    assert tomllib.loads(tuning.toml_text(doc)) == doc
    with pytest.raises(ConfigError, match="b: cannot write a non-finite number"):
        tuning.toml_text({"b": math.inf})


# ----------------------------------------------------------------------------- objective and scoring


def test_objective_ranks_every_violation_below_every_clean_candidate():
    assert tuning.objective([0.2, 0.4], 0) == pytest.approx(0.3)
    clean_but_bad = tuning.objective([50.0], 0)
    assert tuning.objective([0.0], 1, 0.0) > clean_but_bad
    assert tuning.objective([0.0], 1, 0.1) > tuning.objective([0.0], 1, 0.0)  # graded towards feasibility


def test_evaluation_score_is_the_cue_run_score(electric):
    flight = tuning.prepare_flight("pulse", surge_pulse())
    model = wo.load_washout("paper-000")
    candidate = tuning.evaluate(model, electric, [flight])
    expected = cue_summary(run_cue(flight.motion, electric, model))["cue_quality"]["score"]
    assert candidate.scores[0] == pytest.approx(expected, rel=1e-12)
    assert candidate.violations == (0,) and candidate.objective == pytest.approx(expected, rel=1e-12)


def test_margin_counts_peak_use_above_the_allowed_share(electric):
    run = run_cue(surge_pulse(amplitude=4.0), electric, wo.load_washout("paper-000"))
    summary = cue_summary(run)
    peak = max(summary["peak_stroke_use_pct"]) / 100
    assert not run.violations and 0.05 < peak < 0.95
    assert tuning.limit_excess(run, 0.0)[0] == 0
    count, excess = tuning.limit_excess(run, 1.0 - peak + 0.01 if peak > 0.51 else 0.49)
    if peak > 0.51:
        assert count >= 1 and excess == pytest.approx(0.01, abs=0.01)
    with pytest.raises(ConfigError, match=r"margin: must be in \[0, 0.5\)"):
        tuning.limit_excess(run, 0.5)


def test_a_flight_at_rest_cannot_be_tuned_on():
    t = np.arange(0.0, 2.0, 0.02)
    rest = VehicleMotion(t, np.tile([0.0, 0.0, -STANDARD_GRAVITY], (t.size, 1)), *(np.zeros((t.size, 3)),) * 3)
    with pytest.raises(Exception, match="vehicle: parked never leaves rest"):
        tuning.prepare_flight("parked", rest)


def test_a_model_that_cannot_be_built_fails_as_a_candidate(electric):
    flight = tuning.prepare_flight("pulse", surge_pulse(duration=3.0))
    problem = tuning.TuningProblem("classical", wo.load_washout("paper-000"), electric, (flight,))
    x = np.full(27, np.nan)
    candidate = problem.candidate(x)
    assert candidate.objective == tuning.FAILED_OBJECTIVE and candidate.error


# ----------------------------------------------------------------------------- the optimiser


def quadratic(optimum):
    def batch(xs):
        return [float(np.sum((np.asarray(x) - optimum) ** 2)) for x in xs]

    return batch


def test_minimise_finds_the_optimum_of_a_quadratic():
    optimum = np.array([0.3, -0.2, 0.7])
    m = tuning.minimise(quadratic(optimum), [(-1, 1)] * 3, [0.9, 0.9, -0.9], 1200, seed=3)
    np.testing.assert_allclose(m.x, optimum, atol=0.02)
    assert m.value < 1e-3 and m.evaluations == len(m.history) <= 1200
    assert m.evaluations == m.population * (m.generations + 1)
    np.testing.assert_array_equal(m.history[0][0], [0.9, 0.9, -0.9])  # the start is evaluated first
    again = tuning.minimise(quadratic(optimum), [(-1, 1)] * 3, [0.9, 0.9, -0.9], 1200, seed=3)
    np.testing.assert_array_equal(again.x, m.x)  # deterministic for a seed


def test_minimise_never_returns_worse_than_the_start():
    # The start is the optimum: nothing the search samples is better, so the start is returned.
    optimum = np.array([0.25, 0.5])
    m = tuning.minimise(quadratic(optimum), [(0, 1), (0, 1)], optimum, 60, seed=0)
    np.testing.assert_array_equal(m.x, optimum)
    assert m.value == 0.0 and m.history[0][1] == 0.0


def test_minimise_budgets():
    f = quadratic(np.zeros(2))
    tiny = tuning.minimise(f, [(-1, 1)] * 2, [0.5, 0.5], 3, seed=0)
    assert tiny.evaluations == 3 and tiny.generations == 0
    assert tuning.minimise(f, [(-1, 1)] * 2, [0.5, 0.5], 27, seed=0).evaluations == 25  # whole generations of 5
    with pytest.raises(ConfigError, match="evaluations: must be ≥ 1, got 0"):
        tuning.minimise(f, [(-1, 1)] * 2, [0.5, 0.5], 0)
    with pytest.raises(ConfigError, match="x0: must lie inside the bounds"):
        tuning.minimise(f, [(-1, 1)] * 2, [2.0, 0.5], 10)
    with pytest.raises(ConfigError, match="population: must be ≥ 5"):
        tuning.minimise(f, [(-1, 1)] * 2, [0.5, 0.5], 10, population=3)
    assert tuning.population_size(5000, 27) == 135 and tuning.population_size(30, 2) == 5


def _two_parameter_space() -> tuning.ParameterSpace:
    """The surge gain and the pitch-tilt break of paper 000's washout, the rest held (a toy space)."""
    full = tuning.parameter_space("classical")
    base_x = full.vector(wo.load_washout("paper-000"))
    picked = [full.names.index("input.specific_force_gain.x"), full.names.index("tilt.pitch.omega_n")]

    def build(base, x):
        y = base_x.copy()
        y[picked] = x
        return full.model(base, y)

    return tuning.ParameterSpace(
        "classical",
        tuple(full.parameters[i] for i in picked),
        build,
        lambda model, base: full.vector(model)[picked],
        lambda base, x: full.document(base, build(base, x)),
    )


@pytest.mark.slow
def test_tuning_recovers_the_washout_that_made_a_target_motion():
    """A toy with a known optimum: the platform motion of one (gain, tilt break) setting is the target."""
    space = _two_parameter_space()
    base = wo.load_washout("paper-000")
    motion = surge_pulse(duration=5.0, rate_hz=25.0)
    truth = np.array([0.55, 1.6])
    target = wo.run(space.model(base, truth), motion).pose

    def batch(us):
        return [
            float(np.sqrt(np.mean((wo.run(space.model(base, space.from_search(u)), motion).pose - target) ** 2)))
            for u in us
        ]

    start = space.to_search(space.vector(base))
    m = tuning.minimise(batch, space.search_bounds, start, 240, seed=2, population=12)
    np.testing.assert_allclose(space.from_search(m.x), truth, rtol=0.02)
    assert m.value < 0.02 * batch([start])[0]


@pytest.mark.slow
def test_a_short_real_tuning_run_lowers_the_training_score(electric):
    from motionbase.vehicle import load_vehicle_motion

    flights = (tuning.prepare_flight("jsbsim:b737-takeoff", load_vehicle_motion("jsbsim:b737-takeoff", 50.0, 14.0)),)
    start = wo.load_washout("paper-000")
    problem = tuning.TuningProblem("classical", start, electric, flights)
    space = problem.space
    evaluate_batch = tuning.batch_evaluator(problem)
    m = tuning.minimise(
        lambda us: [c.objective for c in evaluate_batch(us)],
        space.search_bounds,
        space.to_search(space.vector(start)),
        30,
        seed=0,
    )
    tuned = space.model(start, space.from_search(m.x))
    before = cue_summary(run_cue(flights[0].motion, electric, start))
    after = cue_summary(run_cue(flights[0].motion, electric, tuned))
    assert after["cue_quality"]["score"] < before["cue_quality"]["score"] - 0.01
    assert after["violations"] == [] and m.value == pytest.approx(after["cue_quality"]["score"], rel=1e-9)


@pytest.mark.slow
def test_a_batch_is_evaluated_through_any_map_in_order(electric):
    """The evaluator is the problem's own candidates whatever the map: the built-in one or a process pool's."""
    from concurrent.futures import ProcessPoolExecutor

    flights = (tuning.prepare_flight("pulse", surge_pulse(duration=3.0)),)
    problem = tuning.TuningProblem("classical", wo.load_washout("paper-000"), electric, flights)
    space = problem.space
    rng = np.random.default_rng(7)
    us = [space.to_search(random_inside(space, rng)) for _ in range(4)]
    serial = tuning.batch_evaluator(problem)(us)
    assert serial == [problem.candidate(u) for u in us]
    seen = []

    def recording_map(function, problems, vectors):
        seen.append(len(vectors))
        return [function(p, u) for p, u in zip(problems, vectors)]

    assert tuning.batch_evaluator(problem, recording_map)(us) == serial and seen == [4]
    with ProcessPoolExecutor(2) as pool:
        assert tuning.batch_evaluator(problem, pool.map)(us) == serial
