"""The Monte-Carlo study's statistics on synthetic tables whose answers are known."""

import numpy as np
import pandas as pd
import pytest

from motionbase.errors import DataError
from motionbase.experiments import hydraulic_montecarlo_analysis as a


def _table(n=2000, seed=0, controllers=("F", "D")):
    """Paired draws of three parameters; F's e_p depends on x1 only, D's on x1 (0.8) and x2 (0.2)."""
    rng = np.random.default_rng(seed)
    x1, x2, x3 = rng.uniform(size=n), rng.normal(size=n), rng.uniform(size=n)
    u1 = (x1 - 0.5) / np.sqrt(1 / 12)  # unit variance
    rows = []
    for c in controllers:
        if c == "F":
            ep = 1.0 + 0.1 * u1
        else:
            ep = 10.0 + np.sqrt(0.8) * u1 + np.sqrt(0.2) * x2
        rows.append(
            pd.DataFrame(
                {
                    "variant": np.arange(n) + len(rows) * n,
                    "sample": np.arange(n),
                    "controller": c,
                    "x1": x1,
                    "x2": x2,
                    "x3": x3,
                    "e_p_mm": ep,
                    "e_v_mm_s": 3.0 * ep + 0.01 * x3,
                    "status": "ok",
                    "error": "",
                }
            )
        )
    return pd.concat(rows, ignore_index=True)


def test_one_parameter_alone_ranks_first_with_all_the_variance():
    t = _table()
    ranking = a.sensitivity(t, ["x1", "x2", "x3"], ["e_p_mm"], bootstrap=0)["F"]["e_p_mm"]
    assert [r["parameter"] for r in ranking][0] == "x1"
    assert ranking[0]["index"] == pytest.approx(1.0, abs=0.02)
    assert ranking[0]["spearman"] == pytest.approx(1.0)
    assert all(r["index"] < 0.01 for r in ranking[1:])
    assert [r["rank"] for r in ranking] == [1, 2, 3]


def test_two_independent_parameters_get_their_variance_shares():
    """Var shares 0.8 (uniform x1) and 0.2 (normal x2): the indices within a few hundredths; noise ≈ 0."""
    t = _table(n=4000, seed=3)
    ranking = {r["parameter"]: r for r in a.sensitivity(t, ["x1", "x2", "x3"], bootstrap=50)["D"]["e_p_mm"]}
    assert ranking["x1"]["index"] == pytest.approx(0.8, abs=0.03)
    assert ranking["x2"]["index"] == pytest.approx(0.2, abs=0.03)
    assert ranking["x3"]["index"] == pytest.approx(0.0, abs=0.01)
    assert ranking["x1"]["rank"] == 1 and ranking["x2"]["rank"] == 2
    assert ranking["x1"]["index_low"] <= ranking["x1"]["index"] <= ranking["x1"]["index_high"]
    assert ranking["x2"]["spearman"] > 0.3
    floor = ranking["x3"]["noise_floor"]
    assert 0.0 <= floor < 0.02 and all(r["noise_floor"] == floor for r in ranking.values())
    assert ranking["x1"]["above_noise"] and ranking["x2"]["above_noise"] and not ranking["x3"]["above_noise"]


def test_the_index_sees_a_dependence_rank_correlation_misses():
    """An error that hurts either side of nominal (a V): ρ ≈ 0, the index near 1."""
    rng = np.random.default_rng(5)
    x = rng.normal(1.0, 0.05, 2000)
    y = np.abs(x - 1.0)
    assert abs(a.spearman(x, y)) < 0.1
    assert a.correlation_ratio(x, y) > 0.85  # 10 bins lose ≈10 % of a V on a normal (its wide tail bins)


def test_the_bias_correction_removes_the_null_inflation():
    """An unrelated parameter: raw η² ≈ (k − 1)/(n − 1) by chance, Kelley's ε² ≈ 0."""
    rng = np.random.default_rng(7)
    raw, corrected = [], []
    for _ in range(200):
        x, y = rng.uniform(size=100), rng.normal(size=100)
        raw.append(a.correlation_ratio(x, y, corrected=False))
        corrected.append(a.correlation_ratio(x, y))
    assert np.mean(raw) == pytest.approx(9 / 99, abs=0.02)
    assert np.mean(corrected) < 0.03


def test_correlation_ratio_edge_cases():
    assert np.isnan(a.correlation_ratio(np.arange(8.0), np.arange(8.0)))  # fewer than 5 runs per bin for 2 bins
    assert np.isnan(a.correlation_ratio(np.ones(100), np.arange(100.0)))  # constant parameter: one bin
    assert np.isnan(a.correlation_ratio(np.arange(100.0), np.ones(100)))  # constant metric
    # few distinct values: one bin per value, ties never split
    x = np.repeat([0.0, 1.0, 2.0], 30)
    assert a.correlation_ratio(x, x**2, corrected=False) == pytest.approx(1.0)
    with pytest.raises(DataError, match="bins"):
        a.correlation_ratio(np.arange(10.0), np.arange(10.0), bins=1)
    with pytest.raises(DataError, match="x, y"):
        a.correlation_ratio(np.arange(10.0), np.arange(11.0))


def test_spearman_is_the_rank_correlation():
    from scipy import stats

    rng = np.random.default_rng(2)
    x, y = rng.normal(size=50), rng.normal(size=50)
    assert a.spearman(x, x**3 + 0.5 * y) == pytest.approx(stats.spearmanr(x, x**3 + 0.5 * y).statistic)
    assert a.spearman(x, -np.exp(x)) == pytest.approx(-1.0)
    assert np.isnan(a.spearman(x, np.ones(50)))


def test_percentiles_equal_numpys():
    t = _table(n=300)
    p = a.percentiles(t)
    for c in ("F", "D"):
        for m in a.METRICS:
            y = t.loc[t["controller"] == c, m].to_numpy()
            assert p[c][m]["p50"] == pytest.approx(np.percentile(y, 50))
            assert p[c][m]["p90"] == pytest.approx(np.percentile(y, 90))
            assert p[c][m]["p99"] == pytest.approx(np.percentile(y, 99))
            assert p[c][m]["mean"] == pytest.approx(y.mean())
            assert p[c][m]["n"] == 300
    assert list(p) == ["F", "D"]


def test_fraction_over_tolerance():
    t = pd.DataFrame(
        {"controller": ["F"] * 4 + ["D"] * 4, "e_p_mm": [0.5, 1.0, 1.5, 3.0, 2.0, 4.0, 0.1, 9.0], "status": "ok"}
    )
    assert a.fraction_over(t, 1.0) == {"F": 0.5, "D": 0.75}  # strictly greater: 1.0 is within
    assert a.fraction_over(t, 100.0) == {"F": 0.0, "D": 0.0}
    with pytest.raises(DataError, match="tolerance"):
        a.fraction_over(t, -1.0)


def test_failed_rows_are_left_out():
    t = _table(n=200)
    bad = t.copy()
    extra = bad.iloc[:10].copy()
    extra["e_p_mm"] = [np.nan] * 5 + [1e6] * 5
    extra["status"] = ["failed"] * 5 + ["failed"] * 5
    both = pd.concat([t, extra], ignore_index=True)
    assert len(a.ok_rows(both)) == len(t)
    assert a.percentiles(both) == a.percentiles(t)
    assert a.fraction_over(both, 5.0) == a.fraction_over(t, 5.0)
    # an "ok" row with a non-finite metric does not count either
    nan_ok = t.copy()
    nan_ok.loc[0, "e_v_mm_s"] = np.inf
    assert len(a.ok_rows(nan_ok)) == len(t) - 1


def test_paired_differences_are_per_draw():
    t = _table(n=500)
    d = a.paired_differences(t, ["x1", "x2", "x3"], bootstrap=0)
    assert set(d) == {"F"}
    ep = d["F"]["e_p_mm"]
    f = t[t["controller"] == "F"].set_index("sample")["e_p_mm"]
    dd = t[t["controller"] == "D"].set_index("sample")["e_p_mm"]
    diff = (dd - f).to_numpy()
    assert ep["n"] == 500
    assert ep["p50"] == pytest.approx(np.percentile(diff, 50))
    assert ep["mean"] == pytest.approx(diff.mean())
    assert ep["better_fraction"] == pytest.approx(np.mean(diff > 0))
    assert ep["ratio_p50"] == pytest.approx(np.median(dd.to_numpy() / f.to_numpy()))
    assert ep["sensitivity"][0]["parameter"] == "x1"
    # a draw whose F run failed drops out of the pairs
    t.loc[(t["controller"] == "F") & (t["sample"] == 3), "status"] = "failed"
    assert a.paired_differences(t, metrics=["e_p_mm"])["F"]["e_p_mm"]["n"] == 499
    # no reference controller run: nothing to pair
    assert a.paired_differences(t[t["controller"] == "F"]) == {}


def test_missing_columns_are_named():
    with pytest.raises(DataError, match="'e_v_mm_s'"):
        a.ok_rows(pd.DataFrame({"e_p_mm": [1.0]}))
    with pytest.raises(DataError, match="'x9'"):
        a.sensitivity(_table(n=50), ["x9"])


def test_finite_or_none_makes_json_safe():
    out = a.finite_or_none({"a": (np.float64("nan"), np.int64(3)), "b": [{"c": float("inf")}]})
    assert out == {"a": [None, 3], "b": [{"c": None}]}


def test_grouped_index_sees_what_two_factors_do_only_together():
    """y = |x1 + x2|: each factor alone explains little (the V cancels its mean), together all of it;
    a factor y does not depend on scores ≈ 0; one of two additive factors ≈ its share."""
    rng = np.random.default_rng(4)
    x = rng.uniform(-1.0, 1.0, (2000, 3))
    y = np.abs(x[:, 0] + x[:, 1])
    assert a.grouped_index(x[:, :2], y) > 0.85
    assert a.grouped_index(x[:, :1], y) < 0.2
    assert a.grouped_index(x[:, 2:], y) < 0.03
    additive = x[:, 0] + 0.5 * x[:, 1]  # shares 0.8 and 0.2
    assert a.grouped_index(x[:, :1], additive) == pytest.approx(0.8, abs=0.05)


def test_sources_are_ranked_by_their_grouped_index():
    rng = np.random.default_rng(5)
    n = 1000
    table = pd.DataFrame(
        {
            "controller": "F",
            "status": "ok",
            "a1": rng.uniform(0.9, 1.1, n),
            "a2": rng.uniform(0.9, 1.1, n),
            "b": rng.uniform(0.0, 1.0, n),
        }
    )
    table["e_p_mm"] = 10 * np.abs(table.a1 * np.sqrt(table.a2) - 1) + 0.1 * table.b
    table["e_v_mm_s"] = table.b
    ranked = a.source_sensitivity(table, {"valve": ["a1", "a2"], "other": ["b"]})
    assert [r["source"] for r in ranked["F"]["e_p_mm"]] == ["valve", "other"]
    assert ranked["F"]["e_p_mm"][0]["index"] > 0.8
    assert [r["source"] for r in ranked["F"]["e_v_mm_s"]] == ["other", "valve"]
