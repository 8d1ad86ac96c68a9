"""Seeded draws: truncated distributions against SciPy's, determinism, independent streams, common random numbers."""

import hashlib
import json
import math

import numpy as np
import pytest
from scipy import stats

from motionbase.sweep.draws import UNIFORM_BITS, draw, sample_seed, uniforms, variant_key, variants
from motionbase.sweep.spec import Distribution, SweepSpec

N = 4000
SEED = 20261216


def spec(grid=None, parameters=None, samples=4, seed=7):
    doc = {"seed": seed, "base": {"kind": "hydraulic", "duration_s": 0.5}}
    if grid:
        doc["grid"] = grid
    if parameters is not None:
        doc["montecarlo"] = {"samples": samples, "parameters": parameters}
    return SweepSpec.from_dict(doc, "test")


@pytest.mark.parametrize(
    "dist, reference",
    [
        (Distribution("normal", {"mean": 50.0, "sd": 10.0}), stats.norm(50.0, 10.0)),
        (
            Distribution("normal", {"mean": 50.0, "sd": 10.0}, min=45.0, max=80.0),
            stats.truncnorm(-0.5, 3.0, loc=50.0, scale=10.0),
        ),
        (Distribution("normal", {"mean": 0.0, "sd": 1.0}, min=2.0), stats.truncnorm(2.0, np.inf)),  # a far tail
        (Distribution("uniform", {"low": -1.0, "high": 3.0}), stats.uniform(-1.0, 4.0)),
        (Distribution("uniform", {"low": -1.0, "high": 3.0}, min=0.0, max=5.0), stats.uniform(0.0, 3.0)),
        (Distribution("lognormal", {"median": 1.0, "sigma": 0.3}), stats.lognorm(0.3, scale=1.0)),
    ],
)
def test_draws_follow_the_truncated_distribution(dist, reference):
    x = draw(dist, SEED, N, "payload_mass_kg")
    assert stats.kstest(x, reference.cdf).pvalue > 1e-3
    np.testing.assert_allclose(x.mean(), reference.mean(), atol=4 * reference.std() / math.sqrt(N))
    lo, hi = reference.support()
    assert x.min() >= lo and x.max() <= hi


def test_a_bounded_lognormal_is_the_conditioned_lognormal_not_a_clipped_one():
    d = Distribution("lognormal", {"median": 1.0, "sigma": 0.5}, min=0.8, max=2.0)
    x = draw(d, SEED, N, "friction_coulomb_scale")
    assert 0.8 < x.min() and x.max() < 2.0
    # ln x is normal(0, 0.5) truncated to [ln 0.8, ln 2]
    ref = stats.truncnorm(math.log(0.8) / 0.5, math.log(2.0) / 0.5, scale=0.5)
    assert stats.kstest(np.log(x), ref.cdf).pvalue > 1e-3
    # clipping would pile mass on the bounds; truncation puts none there
    assert np.mean(np.isclose(x, 0.8)) == 0 and np.mean(np.isclose(x, 2.0)) == 0


def test_uniform_draws_lie_strictly_inside_the_unit_interval():
    u = uniforms(SEED, 2000, "x")
    assert 0 < u.min() and u.max() < 1
    k = u * 2.0**UNIFORM_BITS - 0.5
    np.testing.assert_array_equal(k, np.round(k))  # (k + 1/2) / 2**52, exactly


def test_variants_are_a_pure_function_of_the_spec():
    parameters = {"payload_mass_kg": {"distribution": "normal", "mean": 50.0, "sd": 10.0}}
    a = variants(spec({"controller": ["F", "D"]}, parameters))
    b = variants(spec({"controller": ["F", "D"]}, parameters))
    assert a == b
    c = variants(spec({"controller": ["F", "D"]}, parameters, seed=8))
    assert [v.values["payload_mass_kg"] for v in a] != [v.values["payload_mass_kg"] for v in c]
    assert {v.key for v in a}.isdisjoint(v.key for v in c)


def test_index_layout_and_common_random_numbers_across_grid_points():
    parameters = {
        "payload_mass_kg": {"distribution": "normal", "mean": 50.0, "sd": 10.0},
        "supply_pressure_scale": {"distribution": "uniform", "low": 0.9, "high": 1.1},
    }
    vs = variants(spec({"controller": ["F", "D", "E"]}, parameters, samples=5))
    assert [v.index for v in vs] == list(range(15))
    for v in vs:
        assert v.index == v.grid_point * 5 + v.sample
        assert v.values["controller"] == ("F", "D", "E")[v.grid_point]
    for j in range(5):
        same = [v for v in vs if v.sample == j]
        assert len({v.seed for v in same}) == 1
        assert len({v.values["payload_mass_kg"] for v in same}) == 1
        assert len({v.values["supply_pressure_scale"] for v in same}) == 1
        assert len({v.key for v in same}) == 3  # different runs all the same
    assert len({v.seed for v in vs}) == 5
    assert len({v.values["payload_mass_kg"] for v in vs}) == 5


def test_adding_a_parameter_leaves_the_others_draws_alone():
    one = {"payload_mass_kg": {"distribution": "normal", "mean": 50.0, "sd": 10.0}}
    two = {"supply_pressure_scale": {"distribution": "uniform", "low": 0.9, "high": 1.1}, **one}
    a, b = variants(spec(None, one, samples=6)), variants(spec(None, two, samples=6))
    assert [v.values["payload_mass_kg"] for v in a] == [v.values["payload_mass_kg"] for v in b]
    assert [v.seed for v in a] == [v.seed for v in b]
    # and the two parameters' streams differ
    pm = uniforms(7, 6, "payload_mass_kg")
    sp = uniforms(7, 6, "supply_pressure_scale")
    assert not np.allclose(pm, sp)


def test_sample_seed_is_the_documented_seed_sequence():
    expected = int(np.random.SeedSequence(7, spawn_key=(3,)).generate_state(1, np.uint64)[0]) & (2**63 - 1)
    assert sample_seed(7, 3) == expected
    assert 0 <= sample_seed(7, 3) < 2**63


def test_the_key_is_sha256_of_the_documented_canonical_json():
    s = spec({"controller": ["D"]})
    (v,) = variants(s)
    values = s.kind.values({"controller": "D"})
    doc = {"kind": "hydraulic", "settings": s.settings.model_dump(mode="json"), "values": values, "seed": v.seed}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    assert v.key == hashlib.sha256(text.encode()).hexdigest()
    # a setting, a value or the seed changes the key
    settings = s.settings.model_dump(mode="json")
    assert variant_key(s.kind, {**settings, "duration_s": 0.6}, {"controller": "D"}, v.seed) != v.key
    assert variant_key(s.kind, settings, {"controller": "F"}, v.seed) != v.key
    assert variant_key(s.kind, settings, {"controller": "D"}, v.seed + 1) != v.key
    # naming a parameter at its nominal value is the same run as not varying it
    assert variant_key(s.kind, settings, {"controller": "D", "payload_mass_kg": 50.0}, v.seed) == v.key


def test_no_montecarlo_is_one_sample_per_grid_point():
    vs = variants(spec({"controller": ["F", "D"], "supply_pressure_scale": [0.9, 1.0]}))
    assert [(v.grid_point, v.sample) for v in vs] == [(0, 0), (1, 0), (2, 0), (3, 0)]
    assert [v.values for v in vs][1] == {"controller": "F", "supply_pressure_scale": 1.0}
    assert len({v.seed for v in vs}) == 1
