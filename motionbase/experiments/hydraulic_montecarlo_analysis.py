"""Statistics of a hydraulic Monte-Carlo study: percentiles, tolerance, sensitivity ranking, paired gains.

Pure functions on the table of a sweep (the contents of ``variants.parquet``: one row per run, with
a ``controller`` column, the Monte-Carlo draw ``sample``, the drawn parameters, the metrics and a
``status``); :mod:`motionbase.experiments.hydraulic_montecarlo` calls them and writes what they
return to ``summary.json``.  Failed runs (``status`` other than ``"ok"``) and runs with a
non-finite metric are left out of every statistic and counted apart.

Estimators
----------
Percentiles
    ``numpy.percentile`` with its default (linear interpolation between order statistics,
    Hyndman & Fan's type 7) of each metric over a controller's runs.

Fraction over a tolerance
    The share of a controller's runs whose metric is strictly greater than the tolerance.

First-order sensitivity index (:func:`correlation_ratio`)
    Saltelli et al., *Global Sensitivity Analysis: The Primer* (Wiley, 2008), §1.2.7 and §4.2:
    the first-order index of a factor X_i on an output Y is
    ``S_i = Var(E[Y | X_i]) / Var(Y)``, the share of Y's variance explained by X_i alone, which is
    also the expected share by which the variance would fall if X_i were known exactly (the
    "factor prioritisation" setting, Primer §1.2.15): the factor with the largest S_i is the one
    whose correction pays most.  Estimated here from the given (random) sample, without a
    dedicated Sobol' design, by the *correlation ratio* (Pearson's η²; Primer §4.2 calls this the
    "scatterplot smoothing" route): sort the runs by X_i into k equal-count quantile bins and
    take the between-bin share of the sum of squares,

        η² = Σ_b n_b (ȳ_b − ȳ)² / Σ_r (y_r − ȳ)².

    Under independence η² is biased upwards by about (k − 1)/(n − 1); Kelley's ε²
    (Kelley 1935, *PNAS* 21, 554) removes that bias,

        ε² = 1 − [SS_within / (n − k)] / [SS_total / (n − 1)],

    and is reported, clipped to [0, 1].  A parameter without effect still scatters around 0; the
    *noise floor* beside each ranking is the 95th percentile of the index over random permutations
    of the metric against the parameters (a permutation test, Good 2005, *Permutation,
    Parametric and Bootstrap Tests of Hypotheses*): an index below it is not told apart from no
    effect.  Bins keep ties together (a parameter with few distinct values gets one bin per
    value).  Binning a continuous X_i loses the within-bin variation of E[Y | X_i]: for a linear
    dependence and k = 10 bins the index comes out about 1 % low for a uniform X_i (1/k²) and
    about 5 % low for a normal one (its wide tail bins).  A percentile bootstrap (Efron &
    Tibshirani 1993, ch. 13; resampling runs with replacement) gives a 90 % interval beside each
    index, shifted by the bootstrap's estimate of its own bias (§10.2: duplicated runs in a
    resample inflate η²) and clipped to [0, 1].  The indices of one output need not add up to 1:
    they are first-order only (interactions, and the noise a run draws, stay unexplained).  Unlike
    ρ, the index sees a dependence that is not monotonic (an error that hurts on either side of
    its nominal value, as a valve gain too high or too low).

First-order index of a group of factors (:func:`grouped_index`)
    The same ``S_G = Var(E[Y | X_G]) / Var(Y)`` for a group of factors together — one error source,
    as the valve's flow gain and supply pressure, which one correction (measuring the valve) removes
    together; their single indices miss what they do only jointly (a valve's flow capacity goes as
    ``K1 √p_S``, so its error is a combination of the two).  Estimated from the given sample by
    nearest neighbours (after the given-data estimators of Broto, Bachoc & Depecker 2020, *SIAM/ASA
    J. Uncertainty Quantification* 8, 693): each factor rank-transformed to (0, 1), each run's
    ``E[Y | X_G]`` estimated by the mean of its k nearest other runs in that space, and

        S_G = 1 − mean_i (y_i − ȳ_N(i))² / (1 + 1/k) / Var(Y)

    (the ``1 + 1/k`` removes the neighbour mean's own noise).  The variation of ``E[Y | X_G]``
    within a neighbourhood makes it a *lower* estimate, more so for larger groups; clipped to [0, 1].

Spearman's ρ (:func:`spearman`)
    The rank correlation of X_i with Y, given beside the index for the *direction* (does more of
    the error make things worse) and as a check: a monotonic effect has ρ² close to the index.

Paired differences (:func:`paired_differences`)
    The same draw ``sample`` is run under every controller, so ``Y_ref(j) − Y_c(j)`` is what
    controller c's corrections buy on draw j, free of the between-draw spread; its percentiles,
    the share of draws where c is better and its sensitivity ranking (which error decides how
    much the corrections pay) are reported.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from motionbase.errors import DataError

__all__ = [
    "DEFAULT_BINS",
    "DEFAULT_BOOTSTRAP",
    "METRICS",
    "PERCENTILES",
    "correlation_ratio",
    "finite_or_none",
    "fraction_over",
    "grouped_index",
    "source_sensitivity",
    "ok_rows",
    "paired_differences",
    "percentiles",
    "rank_parameters",
    "sensitivity",
    "spearman",
]

#: Neighbours of :func:`grouped_index`.
DEFAULT_NEIGHBOURS = 10

#: The metrics the study reports (paper 002 eq. 54): mean actuator position and velocity errors.
METRICS = ("e_p_mm", "e_v_mm_s")
#: Percentiles reported per controller.
PERCENTILES = (50, 90, 99)
#: Quantile bins of the correlation ratio.
DEFAULT_BINS = 10
#: Bootstrap resamples behind each index's 90 % interval.
DEFAULT_BOOTSTRAP = 200
#: Fewest runs per bin: with fewer runs the bins get fewer, below two bins the index is not estimated.
MIN_PER_BIN = 5


def _need_columns(table: pd.DataFrame, names: Iterable[str]) -> None:
    for name in names:
        if name not in table.columns:
            raise DataError(f"table: missing column {name!r}")


def ok_rows(table: pd.DataFrame, metrics: Sequence[str] = METRICS) -> pd.DataFrame:
    """The runs that count: ``status == "ok"`` (when there is a status) and every metric finite.

    Parameters
    ----------
    table : the sweep's table (``variants.parquet``).
    metrics : metric columns that must be finite.

    Returns
    -------
    pandas.DataFrame
        The rows kept, index unchanged.

    Raises
    ------
    DataError
        A metric column is missing.

    Examples
    --------
    >>> t = pd.DataFrame({"e_p_mm": [1.0, np.nan, 2.0], "status": ["ok", "ok", "failed"]})
    >>> len(ok_rows(t, ["e_p_mm"]))
    1
    """
    _need_columns(table, metrics)
    keep = np.ones(len(table), dtype=bool)
    if "status" in table.columns:
        keep &= (table["status"] == "ok").to_numpy()
    for m in metrics:
        keep &= np.isfinite(pd.to_numeric(table[m], errors="coerce").to_numpy(dtype=float))
    return table.loc[keep]


def _groups(table: pd.DataFrame, by: str | None) -> dict[str, pd.DataFrame]:
    if by is None:
        return {"all": table}
    _need_columns(table, [by])
    return {str(k): g for k, g in table.groupby(by, sort=False)}


def percentiles(
    table: pd.DataFrame,
    metrics: Sequence[str] = METRICS,
    *,
    by: str | None = "controller",
    q: Sequence[float] = PERCENTILES,
) -> dict[str, dict[str, dict[str, float | int]]]:
    """Percentiles of each metric per controller, over the runs that count (:func:`ok_rows`).

    Parameters
    ----------
    table : the sweep's table.
    metrics : metric columns.
    by : the column that groups the runs (``None``: one group ``"all"``).
    q : percentiles, 0–100.

    Returns
    -------
    dict
        ``{group: {metric: {"p50": …, "p90": …, "p99": …, "mean": …, "n": runs}}}``
        (``numpy.percentile``, linear interpolation); groups in order of appearance.
    """
    out: dict[str, dict[str, dict[str, float | int]]] = {}
    for name, g in _groups(ok_rows(table, metrics), by).items():
        out[name] = {}
        for m in metrics:
            y = g[m].to_numpy(dtype=float)
            row: dict[str, float | int] = {f"p{_q_label(p)}": float(np.percentile(y, p)) for p in q}
            row["mean"] = float(np.mean(y))
            row["n"] = int(len(y))
            out[name][m] = row
    return out


def _q_label(p: float) -> str:
    return f"{p:g}".replace(".", "_")


def fraction_over(
    table: pd.DataFrame, tolerance: float, *, metric: str = "e_p_mm", by: str | None = "controller"
) -> dict[str, float]:
    """Per controller, the share of its runs whose ``metric`` exceeds ``tolerance`` (same unit).

    Parameters
    ----------
    table : the sweep's table.
    tolerance : the bound, in the metric's unit (e.g. mm for ``e_p_mm``).
    metric : the metric column.
    by : the column that groups the runs (``None``: one group ``"all"``).

    Returns
    -------
    dict
        ``{group: fraction in [0, 1]}`` over the runs that count (:func:`ok_rows`).

    Raises
    ------
    DataError
        ``tolerance`` is not a finite number ≥ 0.
    """
    if not (isinstance(tolerance, (int, float)) and np.isfinite(tolerance) and tolerance >= 0):
        raise DataError(f"tolerance: must be a finite number ≥ 0, got {tolerance!r}")
    return {
        name: float(np.mean(g[metric].to_numpy(dtype=float) > tolerance))
        for name, g in _groups(ok_rows(table, [metric]), by).items()
    }


# ----------------------------------------------------------------------------- sensitivity


def _bin_ids(x: np.ndarray, bins: int) -> np.ndarray:
    """Equal-count quantile bins of ``x`` (ties kept in one bin); ids 0..k−1 of the non-empty bins."""
    edges = np.quantile(x, np.linspace(0.0, 1.0, bins + 1)[1:-1])
    ids = np.searchsorted(np.unique(edges), x, side="right")
    _, dense = np.unique(ids, return_inverse=True)
    return dense


def _eps2(x: np.ndarray, y: np.ndarray, bins: int) -> tuple[float, float]:
    """(η², Kelley's ε²) of y on quantile bins of x; nan when not estimable."""
    n = len(y)
    k_max = min(bins, n // MIN_PER_BIN)
    if k_max < 2:
        return float("nan"), float("nan")
    ids = _bin_ids(x, k_max)
    k = int(ids.max()) + 1
    dev = y - y.mean()
    ss_t = float(dev @ dev)
    if k < 2 or ss_t <= 0.0 or n <= k:
        return float("nan"), float("nan")
    counts = np.bincount(ids, minlength=k)
    sums = np.bincount(ids, weights=y, minlength=k)
    means = sums / counts
    ss_b = float(np.sum(counts * (means - y.mean()) ** 2))
    ss_w = max(ss_t - ss_b, 0.0)
    eta2 = ss_b / ss_t
    eps2 = 1.0 - (ss_w / (n - k)) / (ss_t / (n - 1))
    return eta2, eps2


def correlation_ratio(
    x: Sequence[float], y: Sequence[float], *, bins: int = DEFAULT_BINS, corrected: bool = True
) -> float:
    """First-order sensitivity index of ``y`` to ``x``: the correlation ratio over quantile bins.

    Parameters
    ----------
    x : the parameter's values, one per run.
    y : the metric, one per run.
    bins : at most this many equal-count bins of ``x`` (fewer when there are fewer than
        5 runs per bin; ties are kept together, so a parameter with few distinct values gets one
        bin per value).
    corrected : Kelley's small-sample correction ε², clipped to [0, 1] (module docstring);
        ``False``: the raw η².

    Returns
    -------
    float
        The index in [0, 1]; ``nan`` when it cannot be estimated (fewer than 10 runs, ``x`` or
        ``y`` constant).

    Raises
    ------
    DataError
        ``x`` and ``y`` differ in length, or ``bins`` < 2.

    Examples
    --------
    >>> x = np.linspace(0.0, 1.0, 1000)
    >>> round(correlation_ratio(x, 3.0 * x, corrected=False), 2)
    0.99
    """
    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if xa.shape != ya.shape or xa.ndim != 1:
        raise DataError(f"x, y: must be 1-D and of one length, got {xa.shape} and {ya.shape}")
    if isinstance(bins, bool) or not isinstance(bins, (int, np.integer)) or bins < 2:
        raise DataError(f"bins: must be a whole number ≥ 2, got {bins!r}")
    eta2, eps2 = _eps2(xa, ya, int(bins))
    value = eps2 if corrected else eta2
    return float(min(max(value, 0.0), 1.0)) if np.isfinite(value) else float("nan")


def spearman(x: Sequence[float], y: Sequence[float]) -> float:
    """Spearman's rank correlation ρ of ``x`` and ``y`` (average ranks for ties); ``nan`` if either is constant.

    Examples
    --------
    >>> spearman([1, 2, 3, 4], [10, 20, 25, 100])
    1.0
    """
    rx = pd.Series(np.asarray(x, dtype=float)).rank().to_numpy()
    ry = pd.Series(np.asarray(y, dtype=float)).rank().to_numpy()
    if len(rx) < 3 or np.ptp(rx) == 0 or np.ptp(ry) == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


def rank_parameters(
    frame: pd.DataFrame,
    parameters: Sequence[str],
    y: np.ndarray,
    *,
    bins: int = DEFAULT_BINS,
    bootstrap: int = DEFAULT_BOOTSTRAP,
    seed: int = 0,
) -> list[dict]:
    """The parameters ranked by their first-order index on ``y`` (the runs of ``frame``, row for row).

    Parameters
    ----------
    frame : the runs (one group), with a column per parameter.
    parameters : the drawn parameters to rank.
    y : the metric, one value per row of ``frame``.
    bins : quantile bins (:func:`correlation_ratio`).
    bootstrap : resamples for the 90 % interval (0: none).
    seed : seed of the resampling.

    Returns
    -------
    list of dict
        ``{"parameter", "index", "index_low", "index_high", "eta2", "spearman", "noise_floor",
        "above_noise", "rank"}``, largest index first; not-estimable indices (``nan``) last.
        ``noise_floor`` (the same in every row) is the 95th percentile of the index over
        ``max(bootstrap, 100)`` permutations of ``y`` (module docstring).
    """
    y = np.asarray(y, dtype=float)
    rng = np.random.default_rng(seed)
    n = len(y)
    draws = [rng.integers(0, n, n) for _ in range(bootstrap)] if n else []
    floor = float("nan")
    if n and parameters:
        null = [
            correlation_ratio(
                frame[parameters[i % len(parameters)]].to_numpy(dtype=float), rng.permutation(y), bins=bins
            )
            for i in range(max(bootstrap, 100))
        ]
        null = [v for v in null if np.isfinite(v)]
        floor = float(np.percentile(null, 95)) if null else float("nan")
    rows = []
    for name in parameters:
        x = frame[name].to_numpy(dtype=float)
        eta2, _ = _eps2(x, y, bins)
        index = correlation_ratio(x, y, bins=bins)
        low = high = float("nan")
        if draws and np.isfinite(index):
            boot = np.array([correlation_ratio(x[i], y[i], bins=bins) for i in draws])
            boot = boot[np.isfinite(boot)]
            if len(boot):
                bias = float(np.mean(boot)) - index
                low, high = (float(min(max(v - bias, 0.0), 1.0)) for v in np.percentile(boot, [5, 95]))
        rows.append(
            {
                "parameter": name,
                "index": index,
                "index_low": low,
                "index_high": high,
                "eta2": float(eta2),
                "spearman": spearman(x, y),
                "noise_floor": floor,
                "above_noise": bool(np.isfinite(index) and np.isfinite(floor) and index > floor),
            }
        )
    rows.sort(key=lambda r: (not np.isfinite(r["index"]), -r["index"] if np.isfinite(r["index"]) else 0.0))
    for i, r in enumerate(rows):
        r["rank"] = i + 1
    return rows


def sensitivity(
    table: pd.DataFrame,
    parameters: Sequence[str],
    metrics: Sequence[str] = METRICS,
    *,
    by: str | None = "controller",
    bins: int = DEFAULT_BINS,
    bootstrap: int = DEFAULT_BOOTSTRAP,
    seed: int = 0,
) -> dict[str, dict[str, list[dict]]]:
    """The sensitivity ranking of the drawn parameters, per controller and metric.

    Parameters
    ----------
    table : the sweep's table.
    parameters : the drawn parameters (columns of ``table``).
    metrics : the metrics to explain.
    by : the column that groups the runs (``None``: one group ``"all"``).
    bins, bootstrap, seed : :func:`rank_parameters`.

    Returns
    -------
    dict
        ``{group: {metric: ranking}}``, each ranking as :func:`rank_parameters` returns.

    Raises
    ------
    DataError
        A parameter or metric column is missing.
    """
    _need_columns(table, [*parameters, *metrics])
    return {
        name: {
            m: rank_parameters(g, parameters, g[m].to_numpy(dtype=float), bins=bins, bootstrap=bootstrap, seed=seed)
            for m in metrics
        }
        for name, g in _groups(ok_rows(table, metrics), by).items()
    }


def grouped_index(x: np.ndarray, y: np.ndarray, neighbours: int = DEFAULT_NEIGHBOURS) -> float:
    """First-order index of the factors ``x`` (n, d) together on ``y`` (n,), by nearest neighbours
    in rank space (module docstring); NaN with fewer than ``4 (neighbours + 1)`` runs or a constant ``y``."""
    from scipy.spatial import cKDTree
    from scipy.stats import rankdata

    x = np.asarray(x, dtype=float).reshape(len(y), -1)
    y = np.asarray(y, dtype=float)
    n, k = y.shape[0], int(neighbours)
    total = float(np.var(y))
    if n < 4 * (k + 1) or not total > 0:
        return float("nan")
    u = np.column_stack([(rankdata(col) - 0.5) / n for col in x.T])
    _, idx = cKDTree(u).query(u, k=k + 1)
    local = y[idx[:, 1:]].mean(axis=1)  # the k nearest other runs (the first is the run itself)
    unexplained = float(np.mean((y - local) ** 2)) / (1.0 + 1.0 / k)
    return float(min(1.0, max(0.0, 1.0 - unexplained / total)))


def source_sensitivity(
    table: pd.DataFrame,
    sources: Mapping[str, Sequence[str]],
    metrics: Sequence[str] = METRICS,
    *,
    by: str | None = "controller",
    neighbours: int = DEFAULT_NEIGHBOURS,
) -> dict[str, dict[str, list[dict]]]:
    """The error sources ranked by their grouped first-order index, per controller and metric.

    Parameters
    ----------
    table : the sweep's table.
    sources : source name → its drawn parameters (columns of ``table``).
    metrics, by : as :func:`sensitivity`.
    neighbours : :func:`grouped_index`'s k.

    Returns
    -------
    dict
        ``{group: {metric: [{"source", "parameters", "index"}, ...]}}``, largest index first.

    Raises
    ------
    DataError
        A parameter or metric column is missing.
    """
    _need_columns(table, [*(p for ps in sources.values() for p in ps), *metrics])
    out: dict[str, dict[str, list[dict]]] = {}
    for name, g in _groups(ok_rows(table, metrics), by).items():
        out[name] = {}
        for m in metrics:
            y = g[m].to_numpy(dtype=float)
            rows = [
                {
                    "source": source,
                    "parameters": list(params),
                    "index": grouped_index(g[list(params)].to_numpy(dtype=float), y, neighbours),
                }
                for source, params in sources.items()
            ]
            out[name][m] = sorted(rows, key=lambda r: -r["index"] if np.isfinite(r["index"]) else np.inf)
    return out


def paired_differences(
    table: pd.DataFrame,
    parameters: Sequence[str] = (),
    metrics: Sequence[str] = METRICS,
    *,
    reference: str = "D",
    by: str = "controller",
    on: str = "sample",
    bins: int = DEFAULT_BINS,
    bootstrap: int = DEFAULT_BOOTSTRAP,
    seed: int = 0,
) -> dict[str, dict[str, dict]]:
    """What each controller buys over ``reference`` on the same draws: ``Y_reference(j) − Y_c(j)``.

    Parameters
    ----------
    table : the sweep's table; a draw counts when both its runs count (:func:`ok_rows`).
    parameters : the drawn parameters, to rank by their index on the difference (none: no ranking).
    metrics : the metrics.
    reference : the controller compared against (``"D"``: uncorrected).
    by : the controller column.
    on : the column naming the draw (the same value under every controller).
    bins, bootstrap, seed : :func:`rank_parameters`.

    Returns
    -------
    dict
        ``{controller: {metric: {"n", "mean", "p10", "p50", "p90", "better_fraction",
        "ratio_p50", "sensitivity"}}}`` for every controller but the reference: ``better_fraction``
        the share of draws where the controller's error is smaller, ``ratio_p50`` the median of
        ``Y_reference / Y_c``; empty when the reference did not run.

    Raises
    ------
    DataError
        A column is missing.
    """
    _need_columns(table, [by, on, *parameters, *metrics])
    kept = ok_rows(table, metrics)
    groups = _groups(kept, by)
    if reference not in groups:
        return {}
    ref = groups[reference].drop_duplicates(on).set_index(on)
    out: dict[str, dict[str, dict]] = {}
    for name, g in groups.items():
        if name == reference:
            continue
        other = g.drop_duplicates(on).set_index(on)
        common = ref.index.intersection(other.index).sort_values()
        frame = ref.loc[common]
        out[name] = {}
        for m in metrics:
            yr = frame[m].to_numpy(dtype=float)
            yc = other.loc[common, m].to_numpy(dtype=float)
            d = yr - yc
            n = len(d)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = yr / yc
            ratio = ratio[np.isfinite(ratio)]
            stats: dict = {
                "n": int(n),
                "mean": float(np.mean(d)) if n else float("nan"),
                **{f"p{p}": float(np.percentile(d, p)) if n else float("nan") for p in (10, 50, 90)},
                "better_fraction": float(np.mean(d > 0)) if n else float("nan"),
                "ratio_p50": float(np.median(ratio)) if len(ratio) else float("nan"),
            }
            if parameters:
                stats["sensitivity"] = rank_parameters(frame, parameters, d, bins=bins, bootstrap=bootstrap, seed=seed)
            out[name][m] = stats
    return out


def finite_or_none(data: object) -> object:
    """``data`` with every non-finite float replaced by ``None`` (for JSON), recursively.

    Examples
    --------
    >>> finite_or_none({"a": [1.0, float("nan")], "b": np.float64(2.0)})
    {'a': [1.0, None], 'b': 2.0}
    """
    if isinstance(data, Mapping):
        return {k: finite_or_none(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [finite_or_none(v) for v in data]
    if isinstance(data, (float, np.floating)):
        return float(data) if np.isfinite(data) else None
    if isinstance(data, np.integer):
        return int(data)
    return data
