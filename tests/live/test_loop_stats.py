"""Streaming quantiles of the live loop against numpy's percentiles, and their bounded memory."""

import math
import tracemalloc

import numpy as np
import pytest

from motionbase.live.loop_stats import HIGHEST, LOWEST, N_BINS, RELATIVE_BIN_WIDTH, StreamingStat

# Half a bin either way of the true value, relative to it (the estimate is a bin centre).
TOL = RELATIVE_BIN_WIDTH / 2 * 1.0001


def test_bins_are_under_one_percent_wide():
    assert RELATIVE_BIN_WIDTH < 0.01
    assert LOWEST == pytest.approx(1e-7) and HIGHEST == pytest.approx(100.0)


@pytest.mark.parametrize(
    "draw",
    [
        lambda rng, n: 1e-3 + rng.normal(0, 5e-5, n),  # loop periods at 1 kHz
        lambda rng, n: rng.lognormal(math.log(2e-4), 1.5, n),  # latencies, heavy-tailed
        lambda rng, n: np.concatenate([rng.exponential(1e-5, n - 3), [11.6, 3.9, 0.5]]),  # a freeze in the tail
        lambda rng, n: rng.uniform(1e-6, 1e1, n),
    ],
)
def test_quantiles_match_numpy_within_half_a_bin(draw):
    rng = np.random.default_rng(1)
    x = np.abs(draw(rng, 20_001))
    one, many = StreamingStat(), StreamingStat()
    for v in x[:5000]:
        one.add(float(v))
    one.add_many(x[5000:])
    many.add_many(x)
    np.testing.assert_array_equal(one.counts, many.counts)
    qs = [0.0, 0.01, 0.1, 0.5, 0.9, 0.99, 0.999, 1.0]
    for stat in (one, many):
        expected = np.percentile(x, np.array(qs) * 100)
        got = stat.quantiles(qs)
        rel = np.abs(got - expected) / np.maximum(expected, LOWEST)
        assert np.all(rel <= TOL), (rel, TOL)
        assert stat.count == x.size and stat.maximum == x.max() and stat.minimum == x.min()
        assert stat.mean == pytest.approx(x.mean(), rel=1e-9) and stat.std == pytest.approx(x.std(), rel=1e-6)


def test_values_outside_the_range_and_non_finite_ones():
    s = StreamingStat()
    for v in (0.0, -1.0, 1e-9, 500.0, math.nan, math.inf):
        s.add(v)
    assert s.count == 4 and s.minimum == 0.0 and s.maximum == 500.0
    assert s.counts[0] == 3 and s.counts[-1] == 1
    assert s.quantile(1.0) == 500.0 and s.quantile(0.0) == 0.0
    assert abs(s.quantile(0.5) - 0.0) <= LOWEST  # below LOWEST: absolute error at most LOWEST


def test_empty_summary_is_none():
    s = StreamingStat().summary(1e6)
    assert s["count"] == 0 and s["p99"] is None and s["max"] is None


def test_ten_million_values_in_fixed_memory():
    """10⁷ periods: the same counters, no growth with the number of values (memory, not time)."""
    s = StreamingStat()
    rng = np.random.default_rng(2)
    s.add_many(1e-3 + rng.normal(0, 2e-5, 1000))
    shape, nbytes = s.counts.shape, s.counts.nbytes
    tracemalloc.start()
    before, _ = tracemalloc.get_traced_memory()
    for _ in range(100):
        s.add_many(1e-3 + rng.normal(0, 2e-5, 100_000))
        s.add(0.0117)
    after, _ = tracemalloc.get_traced_memory()
    summary = s.summary(1e6)
    tracemalloc.stop()
    assert s.count == 1000 + 100 * 100_001
    assert s.counts.shape == shape == (N_BINS,) and s.counts.nbytes == nbytes < 20_000
    assert after - before < 64_000  # nothing kept per value (10⁷ floats would be 80 MB)
    assert summary["max"] == pytest.approx(11700.0) and summary["p50"] == pytest.approx(1000.0, rel=0.01)


def test_drive_stats_to_dict_is_the_same_size_at_any_run_length():
    """The live display's cost: to_dict() of 10 ticks and of 10⁷ ticks is the same dictionary, in shape and size."""
    import json

    from motionbase.live.loop import DriveStats

    def stats(n):
        s = DriveStats(rate_hz=1000.0, ticks=n)
        rng = np.random.default_rng(3)
        for _ in range(max(1, n // 1_000_000)):
            p = 1e-3 + rng.normal(0, 2e-5, min(n, 1_000_000))
            s.periods.add_many(p)
            s.jitter.add_many(np.abs(p - 1e-3))
            s.work.add_many(np.full(p.size, 2e-5))
        return s

    short, long = stats(10), stats(10_000_000)
    a, b = short.to_dict(), long.to_dict()
    assert a.keys() == b.keys() and a["loop_jitter_us"].keys() == b["loop_jitter_us"].keys()
    assert b["loop_period_ms"]["count"] == 10_000_000
    assert abs(len(json.dumps(a)) - len(json.dumps(b))) < 100  # only the digits of the counts differ
    assert long.periods.counts.shape == short.periods.counts.shape
