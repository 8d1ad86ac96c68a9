"""Bounded statistics of the live loop: streaming quantiles in fixed memory.

A live run may last hours at 1 kHz.  Keeping every tick period (as the loop once did) grows
by 2 MB a minute, and taking percentiles over them every half second costs more the longer the
run.  :class:`StreamingStat` keeps instead

- the exact count, minimum, maximum, mean (and sum of squares for the standard deviation), and
- a fixed log-spaced histogram: :data:`BINS_PER_DECADE` bins per decade from :data:`LOWEST` (0.1 µs)
  to :data:`HIGHEST` (100 s), so each bin is ``10^(1/BINS_PER_DECADE) − 1`` ≈ 0.99 % wide relative to its
  lower edge (:data:`RELATIVE_BIN_WIDTH`), plus one bin below (zero included) and one above.

Memory is ``N_BINS`` int64 counters whatever the number of values, and a quantile costs one
cumulative sum over them (about 2 100 bins, tens of µs), the same at hour 10 as at second 10.

**Accuracy.**  A quantile is estimated as numpy's default (linear) percentile is defined: the two
order statistics around the rank ``q (n − 1)``, interpolated.  Each order statistic is replaced by the
geometric centre of its bin, clamped to the exact ``[min, max]``, so the estimate is within half a
bin (≈ 0.5 %) of numpy's value relative to it, for values between :data:`LOWEST` and :data:`HIGHEST`.
Below :data:`LOWEST` the error is at most :data:`LOWEST` absolute (0.1 µs); the maximum and minimum are
exact.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["BINS_PER_DECADE", "HIGHEST", "LOWEST", "N_BINS", "RELATIVE_BIN_WIDTH", "StreamingStat"]

#: Lowest and highest value the histogram resolves, s: 0.1 µs to 100 s.
LOWEST, HIGHEST = 1e-7, 1e2
#: Log-spaced bins per decade: 232 makes every bin less than 1 % wide (relative to its lower edge).
BINS_PER_DECADE = 232
_DECADES = round(math.log10(HIGHEST / LOWEST))
#: Histogram bins: one below LOWEST, the log-spaced ones, one at HIGHEST and above.
N_BINS = BINS_PER_DECADE * _DECADES + 2
#: Width of a bin relative to its lower edge.
RELATIVE_BIN_WIDTH = 10.0 ** (1.0 / BINS_PER_DECADE) - 1.0
_SCALE = BINS_PER_DECADE / math.log(10.0)
_LOG_LOWEST = math.log(LOWEST)


def _centres() -> np.ndarray:
    """Geometric centre of each bin (the underflow bin: LOWEST/2; overflow: HIGHEST)."""
    k = np.arange(N_BINS - 2)
    centres = LOWEST * 10.0 ** ((k + 0.5) / BINS_PER_DECADE)
    return np.concatenate([[0.5 * LOWEST], centres, [HIGHEST]])


_CENTRES = _centres()


class StreamingStat:
    """Count, min, max, mean and quantiles of a stream of non-negative values, in fixed memory.

    Examples
    --------
    >>> s = StreamingStat()
    >>> for x in (0.001, 0.002, 0.003, 0.010):
    ...     s.add(x)
    >>> s.count, s.maximum, round(s.mean, 6)
    (4, 0.01, 0.004)
    >>> abs(s.quantile(0.5) - 0.0025) / 0.0025 < 0.01
    True
    """

    __slots__ = ("count", "counts", "maximum", "minimum", "total", "total_sq")

    def __init__(self) -> None:
        self.counts = np.zeros(N_BINS, dtype=np.int64)
        self.count = 0
        self.total = 0.0
        self.total_sq = 0.0
        self.minimum = math.inf
        self.maximum = -math.inf

    def add(self, x: float) -> None:
        """One value (s or any unit; negative values count as 0, non-finite ones are ignored)."""
        if not x < math.inf:  # NaN and +inf
            return
        if x < 0.0:
            x = 0.0
        self.count += 1
        self.total += x
        self.total_sq += x * x
        if x < self.minimum:
            self.minimum = x
        if x > self.maximum:
            self.maximum = x
        if x < LOWEST:
            self.counts[0] += 1
        elif x >= HIGHEST:
            self.counts[N_BINS - 1] += 1
        else:
            k = int((math.log(x) - _LOG_LOWEST) * _SCALE) + 1
            self.counts[min(k, N_BINS - 2)] += 1

    def add_many(self, values: ArrayLike) -> None:
        """Many values at once (vectorised; the same result as :meth:`add` on each)."""
        x = np.asarray(values, dtype=float).ravel()
        x = x[x < math.inf]
        if x.size == 0:
            return
        x = np.maximum(x, 0.0)
        self.count += int(x.size)
        self.total += float(x.sum())
        self.total_sq += float(np.dot(x, x))
        self.minimum = min(self.minimum, float(x.min()))
        self.maximum = max(self.maximum, float(x.max()))
        k = np.empty(x.size, dtype=np.int64)
        low, high = x < LOWEST, x >= HIGHEST
        mid = ~(low | high)
        k[low], k[high] = 0, N_BINS - 1
        k[mid] = np.minimum(((np.log(x[mid]) - _LOG_LOWEST) * _SCALE).astype(np.int64) + 1, N_BINS - 2)
        self.counts += np.bincount(k, minlength=N_BINS)

    @property
    def mean(self) -> float:
        return self.total / self.count if self.count else math.nan

    @property
    def std(self) -> float:
        if not self.count:
            return math.nan
        m = self.mean
        return math.sqrt(max(0.0, self.total_sq / self.count - m * m))

    def quantiles(self, qs: ArrayLike) -> np.ndarray:
        """Estimates of numpy's ``percentile(values, 100 q)`` for each ``q`` in [0, 1] (NaN if empty)."""
        q = np.clip(np.asarray(qs, dtype=float), 0.0, 1.0)
        if not self.count:
            return np.full(q.shape, np.nan)
        cum = np.cumsum(self.counts)
        rank = q * (self.count - 1)
        lo, hi = np.floor(rank), np.ceil(rank)
        # The order statistic of rank r (0-based) lies in the first bin whose cumulative count exceeds r.
        v_lo = np.clip(_CENTRES[np.searchsorted(cum, lo, side="right")], self.minimum, self.maximum)
        v_hi = np.clip(_CENTRES[np.searchsorted(cum, hi, side="right")], self.minimum, self.maximum)
        out = v_lo + (rank - lo) * (v_hi - v_lo)
        out = np.where(q >= 1.0, self.maximum, np.where(q <= 0.0, self.minimum, out))
        return out

    def quantile(self, q: float) -> float:
        """One quantile (see :meth:`quantiles`)."""
        return float(self.quantiles([q])[0])

    def summary(self, scale: float = 1.0) -> dict[str, float | int | None]:
        """``count``, ``mean``, ``p50``, ``p99``, ``p999``, ``min`` and ``max`` times ``scale`` (None if empty)."""
        if not self.count:
            return {"count": 0, "mean": None, "p50": None, "p99": None, "p999": None, "min": None, "max": None}
        p50, p99, p999 = (float(v) * scale for v in self.quantiles([0.5, 0.99, 0.999]))
        return {
            "count": self.count,
            "mean": self.mean * scale,
            "p50": p50,
            "p99": p99,
            "p999": p999,
            "min": self.minimum * scale,
            "max": self.maximum * scale,
        }
