"""The summary of a cue run, accumulated chunk by chunk: a log of any length in bounded memory (issue 15 item 3).

:class:`CueSummaryAccumulator` takes the consecutive chunks of one run (each a
:class:`~motionbase.cueing.pipeline.CueRun`) and gives the summary
:func:`~motionbase.cueing.pipeline.cue_summary` gives for the whole run — the same keys, integers,
booleans and lists, floats equal to rounding — and a decimated run for the figures
(:meth:`CueSummaryAccumulator.figure_run`).  What it keeps does not grow with the run, except the
list of limit violations, which the summary lists in full:

* stroke, velocity, acceleration use and elongation: per-actuator maxima;
* limit violations: :func:`~motionbase.platform.workspace.check_limits` of each chunk (the chunk's
  ``violations``), an episode that runs over a chunk boundary joined into one;
* RMS error and correlation: count, means and centred sums merged chunk by chunk (Chan, Golub &
  LeVeque 1983), stable however large the mean (a 9.8 m/s² offset over 10⁷ samples);
* delay: the lagged products ``Σ s_i·v_(i−k)`` for ``|k| ≤ K`` (``K`` the search window in samples),
  each chunk by FFT against the last ``K`` samples of the one before, of the series less a fixed
  shift (the first chunk's mean, against cancellation), plus the sums and the first and last ``K``
  samples that remove the whole run's means at the end: the cross-correlation of
  :func:`~motionbase.cueing.quality.delay`, exactly, and its peak by the same
  :func:`~motionbase.cueing.quality.peak_lag`;
* perceived series: the vestibular filters' state carried from chunk to chunk
  (:func:`~motionbase.cueing.quality.perceived_matrix`), for the vehicle, the simulator and the
  rest response of the cue score (whose per-axis mean squares are summed);
* false cues: counts, and the first :data:`~motionbase.cueing.quality.MAX_EVENTS` events of each
  axis, an event open at a chunk's end continued by the next.

Each result is formed by the function :mod:`motionbase.cueing.quality` forms the whole-series one
with (:func:`~motionbase.cueing.quality.pearson`, :func:`~motionbase.cueing.quality.rms`,
:func:`~motionbase.cueing.quality.score_from_mean_squares`, ...), so the two cannot drift apart.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.fft as sfft

from motionbase.cueing import algorithm
from motionbase.cueing import quality as cq
from motionbase.cueing.filters import uniform_dt
from motionbase.cueing.perception import AXES, DEFAULT_MODEL, initial_state, rest_output, vestibular_model
from motionbase.errors import ConfigError, DataError
from motionbase.motion import STANDARD_GRAVITY
from motionbase.platform.kinematics import elongations
from motionbase.platform.rig import StewartRig
from motionbase.platform.workspace import Violation

if TYPE_CHECKING:  # the pipeline imports this module to summarise its chunks
    from motionbase.cueing.pipeline import CueRun

#: Samples at most (about) in :meth:`CueSummaryAccumulator.figure_run`: a figure shows no more.
FIGURE_SAMPLES = 20_000
#: The order of :func:`~motionbase.platform.workspace.check_limits`'s result: by limit, actuator, time.
_LIMIT_ORDER = ("min_length", "max_length", "max_velocity", "max_acceleration")
_KINDS = ("raw", "perceived")  # column blocks of the 12-wide series: raw axes 0-5, perceived 6-11


def decimation_step(expected: int, at_most: int) -> int:
    """Keep every k-th of ``expected`` samples so that at most about ``at_most`` remain: ``ceil(expected/at_most)``.

    Examples
    --------
    >>> decimation_step(10_000_000, 20_000), decimation_step(500, 20_000), decimation_step(0, 20_000)
    (500, 1, 1)
    """
    return max(1, math.ceil(max(int(expected), 0) / at_most))


class _PairMoments:
    """Per column of two (n, w) series ``v``, ``s``: count, means, centred sums, ``Σ(s − v)²``, extremes."""

    def __init__(self, width: int) -> None:
        self.n = 0
        z = np.zeros(width)
        self.mean_v, self.mean_s, self.m2_v, self.m2_s, self.c_vs, self.sq_err = (z.copy() for _ in range(6))
        self.lo_v, self.lo_s = np.full(width, np.inf), np.full(width, np.inf)
        self.hi_v, self.hi_s = np.full(width, -np.inf), np.full(width, -np.inf)

    def add(self, v: np.ndarray, s: np.ndarray) -> None:
        m = v.shape[0]
        mv, ms = v.mean(axis=0), s.mean(axis=0)
        dv, ds = v - mv, s - ms
        m2v, m2s, cvs = np.sum(dv * dv, axis=0), np.sum(ds * ds, axis=0), np.sum(dv * ds, axis=0)
        n = self.n + m
        # Chan et al.'s pairwise merge: the centred sums of the union from those of the parts.
        delta_v, delta_s = mv - self.mean_v, ms - self.mean_s
        f = self.n * m / n
        self.m2_v += m2v + delta_v * delta_v * f
        self.m2_s += m2s + delta_s * delta_s * f
        self.c_vs += cvs + delta_v * delta_s * f
        self.mean_v += delta_v * (m / n)
        self.mean_s += delta_s * (m / n)
        self.n = n
        self.sq_err += np.sum((s - v) ** 2, axis=0)
        self.lo_v, self.hi_v = np.minimum(self.lo_v, v.min(axis=0)), np.maximum(self.hi_v, v.max(axis=0))
        self.lo_s, self.hi_s = np.minimum(self.lo_s, s.min(axis=0)), np.maximum(self.hi_s, s.max(axis=0))

    def constant(self, j: int) -> bool:
        """Whether ``v`` or ``s`` of column ``j`` held one value only (as :func:`.quality.is_constant` decides)."""
        return bool(self.lo_v[j] == self.hi_v[j] or self.lo_s[j] == self.hi_s[j])

    def rms_error(self, j: int) -> float:
        return cq.rms(float(self.sq_err[j]), self.n)

    def correlation(self, j: int) -> float | None:
        if self.constant(j):
            return None
        return cq.pearson(float(self.c_vs[j]), float(self.m2_v[j]), float(self.m2_s[j]), self.n)


def _lagged(a: np.ndarray, b: np.ndarray, k_max: int) -> np.ndarray:
    """``Σ_l a[l]·b[l−k]`` for ``k = −k_max..k_max`` (rows), per column of two (n, w) series, by FFT."""
    n, width = a.shape
    out = np.zeros((2 * k_max + 1, width))
    if n == 0:
        return out
    size = sfft.next_fast_len(n + k_max, real=True)  # ≥ n + k_max: no lag within ±k_max wraps around
    c = sfft.irfft(sfft.rfft(a, size, axis=0) * np.conj(sfft.rfft(b, size, axis=0)), size, axis=0)
    k = min(k_max, n - 1)  # lags beyond n − 1 have no pair
    out[k_max : k_max + k + 1] = c[: k + 1]
    if k:
        out[k_max - k : k_max] = c[size - k :]
    return out


class _LaggedProducts:
    """The cross-correlation of two series at lags ``±k_max``, accumulated chunk by chunk (module docstring).

    A pair ``(s_l, v_m)`` is counted with the chunk that holds the later of its two samples: the
    products of the chunk with the last ``k_max`` samples before it in front, less those of the
    samples before it alone.
    """

    def __init__(self, width: int, k_max: int) -> None:
        self.k_max = k_max
        self.shift_v: np.ndarray | None = None
        self.shift_s: np.ndarray | None = None
        self.products = np.zeros((2 * k_max + 1, width))
        self.sum_v, self.sum_s = np.zeros(width), np.zeros(width)
        self.n = 0
        empty = np.zeros((0, width))
        self.head_v, self.head_s, self.tail_v, self.tail_s = empty, empty, empty, empty

    def add(self, v: np.ndarray, s: np.ndarray) -> None:
        if self.shift_v is None:
            # The correlation of mean-removed series does not depend on a shift; this one keeps the sums small.
            self.shift_v, self.shift_s = v.mean(axis=0), s.mean(axis=0)
        v, s = v - self.shift_v, s - self.shift_s
        ext_v, ext_s = np.concatenate([self.tail_v, v]), np.concatenate([self.tail_s, s])
        self.products += _lagged(ext_s, ext_v, self.k_max) - _lagged(self.tail_s, self.tail_v, self.k_max)
        self.sum_v += v.sum(axis=0)
        self.sum_s += s.sum(axis=0)
        self.n += v.shape[0]
        k = self.k_max
        if self.head_v.shape[0] < k:
            self.head_v, self.head_s = np.concatenate([self.head_v, v])[:k], np.concatenate([self.head_s, s])[:k]
        keep = max(ext_v.shape[0] - k, 0)  # the last k samples (all of a shorter run)
        self.tail_v, self.tail_s = ext_v[keep:], ext_s[keep:]

    def xcorr(self) -> tuple[np.ndarray, np.ndarray]:
        """(L, w) cross-correlation of the mean-removed series and the (L,) lags, ``|lag| ≤ min(k_max, n − 1)``."""
        n, k = self.n, min(self.k_max, self.n - 1)
        mv, ms = self.sum_v / n, self.sum_s / n
        first_v, first_s = _partial_sums(self.head_v, k), _partial_sums(self.head_s, k)  # Σ of the first j
        last_v, last_s = _partial_sums(self.tail_v[::-1], k), _partial_sums(self.tail_s[::-1], k)  # of the last j
        lags = np.arange(-k, k + 1)
        j = np.abs(lags)
        ahead = lags >= 0
        # Pairs (s_l, v_(l−lag)): l runs over [lag, n) for lag ≥ 0, over [0, n − |lag|) below; v likewise.
        sum_s = self.sum_s - np.where(ahead[:, None], first_s[j], last_s[j])
        sum_v = self.sum_v - np.where(ahead[:, None], last_v[j], first_v[j])
        pairs = (n - j)[:, None]
        products = self.products[self.k_max - k : self.k_max + k + 1]
        return products - mv * sum_s - ms * sum_v + pairs * ms * mv, lags


def _partial_sums(x: np.ndarray, k: int) -> np.ndarray:
    """(k + 1, w): row j the sum of the first j rows of ``x`` (at least k rows)."""
    return np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x[:k], axis=0)])


@dataclasses.dataclass
class _OpenEvent:
    ordinal: int  # 0-based, in the order the events began
    start_s: float
    last_s: float
    samples: int
    peak: float


class _FalseCueStream:
    """False-cue events per column (:func:`~motionbase.cueing.quality.false_cue_events`), chunk by chunk."""

    def __init__(self, thresholds: np.ndarray) -> None:
        width = thresholds.size
        self.thresholds = thresholds
        self.count = [0] * width
        self.samples = np.zeros(width, dtype=np.int64)
        self.events: list[list[tuple[float, float, int, float]]] = [[] for _ in range(width)]
        self.open: list[_OpenEvent | None] = [None] * width

    def add(self, v: np.ndarray, s: np.ndarray, t: np.ndarray) -> None:
        bad = cq.false_cue_mask(v, s, self.thresholds)
        self.samples += bad.sum(axis=0)
        m = bad.shape[0]
        for j in range(bad.shape[1]):
            starts, ends = cq.runs(bad[:, j])
            opened = self.open[j]
            if self.count[j] >= cq.MAX_EVENTS and (opened is None or opened.ordinal >= cq.MAX_EVENTS):
                self._count_only(j, starts, ends, m)
                continue
            for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
                peak, o = cq.peak_of(s[a:b, j]), self.open[j]
                if a == 0 and o is not None:  # the event open at the last chunk's end goes on
                    o.last_s, o.samples = float(t[b - 1]), o.samples + b - a
                    if abs(peak) > abs(o.peak):  # the first of equal magnitudes stays, as argmax keeps it
                        o.peak = peak
                else:
                    self._close(j)
                    self.open[j] = _OpenEvent(self.count[j], float(t[a]), float(t[b - 1]), b - a, peak)
                    self.count[j] += 1
            if not (ends.size and ends[-1] == m):
                self._close(j)

    def _count_only(self, j: int, starts: np.ndarray, ends: np.ndarray, m: int) -> None:
        """Past the listed events only the count matters: no peaks, no times."""
        continued = self.open[j] is not None and starts.size and starts[0] == 0
        self.count[j] += int(starts.size) - int(bool(continued))
        self.open[j] = _OpenEvent(cq.MAX_EVENTS, 0.0, 0.0, 0, 0.0) if ends.size and ends[-1] == m else None

    def _close(self, j: int) -> None:
        o = self.open[j]
        if o is not None and o.ordinal < cq.MAX_EVENTS:
            self.events[j].append((o.start_s, o.last_s, o.samples, o.peak))
        self.open[j] = None

    def result(self, j: int, n: int, dt: float) -> dict:
        events = list(self.events[j])
        o = self.open[j]
        if o is not None and o.ordinal < cq.MAX_EVENTS:  # an event still open at the run's end ends there
            events.append((o.start_s, o.last_s, o.samples, o.peak))
        listed = [cq.false_cue_event(a, b, k, dt, p) for a, b, k, p in events]
        return cq.false_cue_result(self.count[j], int(self.samples[j]), n, dt, float(self.thresholds[j]), listed)


class _Violations:
    """Limit violations of consecutive chunks, an episode over a chunk boundary joined into one."""

    def __init__(self) -> None:
        self.by_key: dict[tuple[str, int], list[Violation]] = {}
        self.open: set[tuple[str, int]] = set()  # keys whose last episode ran to the last chunk's end

    def add(self, violations: list[Violation], t: np.ndarray) -> None:
        still_open = set()
        for v in violations:
            key = (v.limit, v.actuator)
            episodes = self.by_key.setdefault(key, [])
            if key in self.open and v.t_start == t[0]:
                episodes[-1] = _joined(episodes[-1], v)
            else:
                episodes.append(v)
            if v.t_end == t[-1]:
                still_open.add(key)
            self.open.discard(key)  # only the first episode of a chunk can continue the last one
        self.open = still_open

    def all(self) -> list[Violation]:
        keys = sorted(self.by_key, key=lambda k: (_LIMIT_ORDER.index(k[0]), k[1]))
        return [v for key in keys for v in self.by_key[key]]


def _joined(first: Violation, second: Violation) -> Violation:
    """One episode from its two halves; the worst is the first of equal excesses, as ``check_limits`` picks it."""
    worst = second if second.excess > first.excess else first
    return dataclasses.replace(worst, t_start=first.t_start, t_end=second.t_end)


def _take(record: Any, index: slice) -> Any:
    """A copy of a dataclass of (N, ...) arrays with the samples ``index`` selects."""
    fields = {f.name: getattr(record, f.name) for f in dataclasses.fields(record)}
    return type(record)(**{k: np.array(v[index]) if isinstance(v, np.ndarray) else v for k, v in fields.items()})


def _joined_records(parts: list[Any]) -> Any:
    """One dataclass of arrays from consecutive parts."""
    fields = [f.name for f in dataclasses.fields(parts[0])]
    return type(parts[0])(**{k: np.concatenate([getattr(p, k) for p in parts]) for k in fields})


class CueSummaryAccumulator:
    """The summary of a cue run from its consecutive chunks (module docstring).

    Parameters
    ----------
    rig : the rig of the run.
    cueing : the cueing model the run used (as :func:`~motionbase.cueing.pipeline.run_cue` binds it to ``rig``).
    source : where the vehicle motion came from (the summary's ``"source"``).
    dt : the run's sample interval, s.
    expected_samples : about how many samples the run has; sets the decimation of :meth:`figure_run`.

    Raises
    ------
    ConfigError
        ``dt`` not a positive number.

    Examples
    --------
    >>> from motionbase.cueing.algorithm import load_cueing
    >>> from motionbase.cueing.pipeline import cue_run_from_platform, cue_summary, run_cue
    >>> from motionbase.platform.loader import load_stewart_rig
    >>> from motionbase.motion import VehicleMotion
    >>> t = np.arange(0.0, 8.0, 0.01)
    >>> f = np.tile([0.0, 0.0, -9.80665], (t.size, 1))
    >>> f[:, 0] = 2.0 * np.sin(t)
    >>> z = np.zeros((t.size, 3))
    >>> rig, cueing = load_stewart_rig("electric-6dof"), load_cueing("classical")
    >>> run = run_cue(VehicleMotion(t, f, z, z, z), rig, cueing)
    >>> acc = CueSummaryAccumulator(rig, run.cueing, source=None, dt=0.01, expected_samples=t.size)
    >>> for a in range(0, t.size, 300):
    ...     part = slice(a, a + 300)
    ...     platform = _take(run.platform, part)
    ...     acc.add(cue_run_from_platform(run.vehicle.slice(part), rig, run.cueing, platform))
    >>> mine, whole = acc.summary()["cue_quality"]["fx"], cue_summary(run)["cue_quality"]["fx"]
    >>> all(math.isclose(mine[k]["delay_s"], whole[k]["delay_s"], rel_tol=1e-9) for k in ("raw", "perceived"))
    True
    """

    def __init__(self, rig: StewartRig, cueing: Any, *, source: str | None, dt: float, expected_samples: int) -> None:
        self.rig, self.cueing, self.source = rig, cueing, source
        if not (isinstance(dt, (int, float)) and not isinstance(dt, bool) and math.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt: must be a positive number of seconds, got {dt!r}")
        self.dt = float(dt)
        self.model = vestibular_model(DEFAULT_MODEL)  # cue_summary's cue_quality and false_cues default
        self.gravity = STANDARD_GRAVITY
        # The filters' interval as perceive() rounds it from a run's times (a chunk may have one sample).
        self.filter_dt = uniform_dt(np.array([0.0, self.dt]))
        self.states = tuple(initial_state(self.model, self.filter_dt) for _ in range(3))  # vehicle, simulator, rest
        # Lags beyond the run's length have no pair: a log sampled far faster than its delay window (time in
        # µs) must not allocate round(2 s / dt) lags.
        self.k_max = min(cq.max_lag(cq.DEFAULT_MAX_DELAY, self.dt), max(int(expected_samples) - 1, 1))
        self.moments = _PairMoments(12)
        self.lagged = _LaggedProducts(12, self.k_max)
        self.false = _FalseCueStream(np.tile(self.model.thresholds, 2))
        self.violations = _Violations()
        self.score_err, self.score_rest = np.zeros(6), np.zeros(6)
        self.score_finite = True
        self.n = 0
        self.t_first = self.t_last = math.nan
        self.stroke = np.zeros(6)
        self.velocity = np.zeros(6)
        self.acceleration = np.zeros(6)
        self.elongation = np.zeros(6)
        self.step = decimation_step(expected_samples, FIGURE_SAMPLES)
        self.figure_parts: list[tuple[Any, ...]] = []
        self.run_type: type | None = None

    def add(self, chunk: CueRun) -> None:
        """Take the next chunk of the run (its samples follow the last chunk's)."""
        t = chunk.vehicle.t
        if t.size == 0:
            return
        if self.n and not t[0] > self.t_last:
            raise ValueError(f"chunk starts at t = {t[0]:g} s, not after the last chunk's end {self.t_last:g} s")
        self._add_actuators(chunk)
        self.violations.add(chunk.violations, t)
        self._add_cue(chunk)
        self._add_figure(chunk)
        if not self.n:
            self.t_first = float(t[0])
        self.t_last = float(t[-1])
        self.n += t.size

    def _add_actuators(self, chunk: CueRun) -> None:
        lim, a = self.rig.limits, chunk.actuators
        use = cq.stroke_use(a.lengths, lim.min_length, lim.max_length, self.rig.neutral_lengths)
        self.stroke = np.maximum(self.stroke, use)
        self.velocity = np.maximum(self.velocity, np.max(np.abs(a.velocities), axis=0))
        self.acceleration = np.maximum(self.acceleration, np.max(np.abs(a.accelerations), axis=0))
        self.elongation = np.maximum(self.elongation, np.max(np.abs(elongations(self.rig, a.lengths)), axis=0))

    def _add_cue(self, chunk: CueRun) -> None:
        sv, ss, sr = self.states
        series = cq.deviation_series(chunk.vehicle, chunk.cue, self.model, self.gravity, (sv, ss), self.filter_dt)
        (rv, rs), (pv, ps) = series["raw"], series["perceived"]
        v, s = np.concatenate([rv, pv], axis=1), np.concatenate([rs, ps], axis=1)
        self.moments.add(v, s)
        self.lagged.add(v, s)
        self.false.add(v, s, chunk.vehicle.t)
        rest = cq.perceived_matrix(self.model, cq.at_rest(chunk.vehicle.t, self.gravity), sr, self.filter_dt)
        rest = rest - rest_output(self.model, self.gravity)
        self.score_finite = self.score_finite and bool(np.all(np.isfinite(pv)) and np.all(np.isfinite(ps)))
        self.score_err += np.sum((ps - pv) ** 2, axis=0)
        self.score_rest += np.sum((rest - pv) ** 2, axis=0)

    def _add_figure(self, chunk: CueRun) -> None:
        keep = slice((-self.n) % self.step, None, self.step)  # every step-th sample of the whole run
        if chunk.vehicle.t[keep].size:
            platform, actuators = _take(chunk.platform, keep), _take(chunk.actuators, keep)
            self.figure_parts.append((chunk.vehicle.slice(keep), platform, actuators, chunk.cue.slice(keep)))
        self.run_type = type(chunk)  # CueRun, whose module (the pipeline) imports this one

    # ------------------------------------------------------------------------- results

    def _quality(self) -> dict:
        xc, lags = self.lagged.xcorr()
        out: dict = {}
        for j, axis in enumerate(AXES):
            out[axis] = {}
            for block, kind in enumerate(_KINDS):
                c = 6 * block + j
                d = None if self.moments.constant(c) else cq.peak_lag(xc[:, c], lags, self.dt)
                out[axis][kind] = cq.axis_metrics(
                    self.moments.rms_error(c), self.moments.correlation(c), d, self.dt, cq.DEFAULT_MAX_DELAY
                )
        out["score"] = self._score()
        return out

    def _score(self) -> float | None:
        if not self.score_finite:
            return None  # cue_score refuses a non-finite series; the run's score is undefined
        try:
            return cq.score_from_mean_squares(self.score_err / self.n, self.score_rest / self.n, self.model.thresholds)
        except DataError:
            return None  # the vehicle never left rest, as cue_quality says

    def _false_cues(self) -> dict:
        dt = self.dt if self.n > 1 else 0.0  # false_cue_events: the median interval, 0 of a single sample
        return {
            axis: {kind: self.false.result(6 * block + j, self.n, dt) for block, kind in enumerate(_KINDS)}
            for j, axis in enumerate(AXES)
        }

    def summary(self) -> dict:
        """The run's summary, as :func:`~motionbase.cueing.pipeline.cue_summary` gives it for the whole run.

        Raises
        ------
        ValueError
            No sample was added.
        """
        if not self.n:
            raise ValueError("no samples: add the run's chunks first")
        lim = self.rig.limits
        cueing = algorithm.describe(self.cueing)
        classical = {"washout": self.cueing.name} if cueing["algorithm"] == "classical" else {}
        violations = self.violations.all()
        return {
            "kind": "cue",
            "source": self.source,
            "rig": self.rig.name,
            **classical,
            "cueing": cueing,
            "duration_s": float(self.t_last - self.t_first),
            "samples": self.n,
            "peak_stroke_use_pct": self.stroke.tolist(),
            "peak_velocity_use_pct": (100 * self.velocity / lim.max_velocity).tolist(),
            "peak_acceleration_use_pct": (100 * self.acceleration / lim.max_acceleration).tolist(),
            "peak_elongation_m": self.elongation.tolist(),
            "within_limits": not violations,
            "violations": [v.to_dict() for v in violations],
            "cue_quality": self._quality(),
            "false_cues": self._false_cues(),
        }

    def figure_run(self) -> CueRun:
        """The run decimated to every k-th sample (about :data:`FIGURE_SAMPLES` at most), for the figures.

        ``violations`` are the whole run's.  Below the limit every sample is kept.
        """
        if not self.figure_parts:
            raise ValueError("no samples: add the run's chunks first")
        vehicle, platform, actuators, cue = (_joined_records(list(p)) for p in zip(*self.figure_parts, strict=True))
        return self.run_type(vehicle, platform, actuators, cue, self.violations.all(), self.rig, self.cueing)
