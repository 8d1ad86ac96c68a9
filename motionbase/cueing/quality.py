"""How good is the motion cue: the simulator against the vehicle, per axis.

Axes ``fx, fy, fz`` (specific force, m/s², body / platform axes) and ``p, q, r``
(angular rate, rad/s).  For each axis, raw and through a vestibular model
(:mod:`motionbase.cueing.perception`):

* **RMS error** ``sqrt(mean((s − v)²))``;
* **correlation** (Pearson) of the two series;
* **delay**: the lag (s) maximising the cross-correlation of the mean-removed
  series, refined by a parabola through the peak; positive when the simulator
  lags the vehicle (washout high-passes usually make it lead, so negative);
* **false cues** (:func:`false_cues`): samples where the simulator cue exceeds the threshold in
  magnitude and its sign differs from the vehicle's (a vehicle value of exactly 0
  counts as different — a cue the aircraft did not have), grouped into events
  with start, duration and peak.

Specific force is compared as the deviation from the 1-g rest value
(``f + [0, 0, g]`` raw, minus :func:`~motionbase.cueing.perception.rest_output`
perceived), so "sign" means the direction of the felt acceleration in heave
too.  Every function returns plain floats, lists and dicts ready for JSON (an
undefined value, e.g. the correlation of a constant signal, is ``None``).

One number over all axes (:func:`cue_score`, issue 11 item 4): the perceived
error, axis by axis in units of the axis's indifference threshold, over what
a motionless simulator would get wrong — 0 is a perfect cue, 1 is no better
than no motion at all.

:func:`stroke_use` reports how much of each actuator's stroke a run used
(:func:`stroke_use_report` with extension, retraction and times).

The whole-series metrics are put together from small pieces — :func:`rms`,
:func:`pearson`, :func:`peak_lag`, :func:`axis_metrics`,
:func:`score_from_mean_squares`, :func:`false_cue_mask`, :func:`runs`,
:func:`false_cue_event`, :func:`false_cue_result`, and :func:`perceived_matrix`
with its state carried — that :mod:`motionbase.cueing.summary_stream` uses for a
run given in chunks, so a summary of either kind has one definition.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy import signal

from motionbase.cueing.filters import bank_kernel, uniform_dt
from motionbase.cueing.perception import (
    AXES,
    DEFAULT_MODEL,
    PerceptionState,
    VestibularModel,
    initial_state,
    rest_input,
    rest_output,
    vestibular_model,
)
from motionbase.errors import ConfigError, DataError
from motionbase.motion import STANDARD_GRAVITY, VehicleMotion

UNITS = {"fx": "m/s^2", "fy": "m/s^2", "fz": "m/s^2", "p": "rad/s", "q": "rad/s", "r": "rad/s"}
MAX_EVENTS = 100  # false-cue events listed per axis (all are counted)
# Weights w_i of the cue score's axes [fx, fy, fz, p, q, r]. Equal: dividing by the indifference threshold
# already puts every axis in the one unit a pilot feels ("thresholds"), and no published weighting of the
# six vestibular axes is established enough to prefer one axis over another (issue 11 item 4: default 1).
SCORE_WEIGHTS = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
# A vehicle whose perceived motion leaves rest by less than this (weighted threshold units, the score's
# denominator) has given the simulator nothing to cue: the score is undefined.
SCORE_REST_TOLERANCE = 1e-9
# The delay search of cue_quality (and so of every run's summary), s: washout phase shifts are tenths of a
# second; a peak beyond 2 s is no delay a pilot would call one (it is flagged delay_at_search_limit).
DEFAULT_MAX_DELAY = 2.0


def _pair(reference: ArrayLike, cue: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(reference, dtype=float)
    s = np.asarray(cue, dtype=float)
    if v.ndim != 1 or v.shape != s.shape:
        raise DataError(f"reference and cue must be 1-D series of the same length, got {v.shape} and {s.shape}")
    if v.size == 0:
        raise DataError("reference and cue are empty")
    return v, s


def is_constant(x: np.ndarray) -> bool:
    """Whether a non-empty series holds one value only (its correlation and delay are undefined).

    Decided on the values, not on ``x − mean(x)``: the mean of a constant series can be off by
    rounding, which would leave a "deviation" of 1e-17 to correlate.
    """
    return bool(x.min() == x.max())


def rms(sum_of_squares: float, n: int) -> float:
    """``sqrt(Σe²/n)``: the RMS of ``n`` errors from their sum of squares."""
    return math.sqrt(sum_of_squares / n)


def rms_error(reference: ArrayLike, cue: ArrayLike) -> float:
    """Root-mean-square of ``cue − reference`` (two 1-D series of the same length).

    Examples
    --------
    >>> rms_error([0.0, 1.0, 2.0], [0.0, 1.0, 5.0])
    1.7320508075688772
    """
    v, s = _pair(reference, cue)
    return rms(float(np.sum((s - v) ** 2)), v.size)


def pearson(cross: float, squares_v: float, squares_s: float, n: int) -> float | None:
    """Pearson correlation from centred sums: ``Σdv·ds / sqrt(Σdv² Σds²)`` over ``n`` samples.

    ``None`` when the denominator vanishes (a series without variation).

    Examples
    --------
    >>> pearson(-2.0, 2.0, 2.0, 3)
    -1.0
    """
    den = math.sqrt(squares_v * squares_s)
    if den <= 1e-300 * n:
        return None
    return float(np.clip(cross / den, -1.0, 1.0))


def correlation(reference: ArrayLike, cue: ArrayLike) -> float | None:
    """Pearson correlation of two 1-D series; ``None`` if either series is constant."""
    v, s = _pair(reference, cue)
    if is_constant(v) or is_constant(s):
        return None
    dv, ds = v - v.mean(), s - s.mean()
    return pearson(float(dv @ ds), float(dv @ dv), float(ds @ ds), v.size)


def delay(reference: ArrayLike, cue: ArrayLike, dt: float, max_delay: float | None = None) -> float | None:
    """Lag of ``cue`` behind ``reference`` (s) at the cross-correlation peak; ``None`` if a series is constant.

    Parameters
    ----------
    reference, cue : array_like (N,)
    dt : float
        Sample interval, s.
    max_delay : float, optional
        Search lags within ±max_delay (default: the whole series).

    Examples
    --------
    A pulse and the same pulse 0.25 s later:

    >>> t = np.arange(0.0, 10.0, 0.01)
    >>> round(delay(np.exp(-((t - 5.0) / 0.3) ** 2), np.exp(-((t - 5.25) / 0.3) ** 2), 0.01), 2)
    0.25
    """
    v, s = _pair(reference, cue)
    if is_constant(v) or is_constant(s):
        return None
    dv, ds = v - v.mean(), s - s.mean()
    xc = signal.correlate(ds, dv, mode="full", method="auto")
    lags = signal.correlation_lags(ds.size, dv.size, mode="full")
    if max_delay is not None:
        keep = np.abs(lags) <= max_lag(max_delay, dt)
        xc, lags = xc[keep], lags[keep]
    return peak_lag(xc, lags, dt)


def max_lag(max_delay: float, dt: float) -> int:
    """The largest lag searched, in samples: ``round(max_delay/dt)``."""
    return int(round(max_delay / dt))


def peak_lag(xc: np.ndarray, lags: np.ndarray, dt: float) -> float:
    """The lag (s) of a cross-correlation's peak, refined by a parabola through it and its neighbours.

    Parameters
    ----------
    xc : (L,) the cross-correlation ``Σ_i ds_i·dv_(i−k)`` of the mean-removed series at ``lags``.
    lags : (L,) consecutive lags ``k``, samples.
    dt : sample interval, s.

    Examples
    --------
    >>> peak_lag(np.array([1.0, 3.0, 2.0]), np.array([-1, 0, 1]), 0.1)
    0.016666666666666666
    """
    i = int(np.argmax(xc))
    shift = 0.0
    if 0 < i < xc.size - 1:
        y0, y1, y2 = xc[i - 1], xc[i], xc[i + 1]
        den = y0 - 2.0 * y1 + y2
        if den < 0.0:
            shift = float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5))
            if abs(shift) < 1e-6:  # the FFT's rounding, not a delay
                shift = 0.0
    return float((lags[i] + shift) * dt)


def false_cue_events(reference: ArrayLike, cue: ArrayLike, t: ArrayLike, threshold: float) -> dict:
    """False cues of one axis: ``|cue| > threshold`` with a sign different from the reference's.

    Parameters
    ----------
    reference, cue : array_like (N,)
        The vehicle's and the simulator's series of one axis.
    t : array_like (N,)
        Sample times, s.
    threshold : float
        Indifference threshold, ≥ 0, in the series' unit.

    Returns
    -------
    dict
        ``count`` (events), ``samples``, ``total_duration_s``, ``fraction`` (of
        the samples), ``threshold``, ``events`` (first :data:`MAX_EVENTS`:
        ``start_s``, ``end_s``, ``duration_s``, ``peak``) and ``events_truncated``.
    """
    v, s = _pair(reference, cue)
    t = np.asarray(t, dtype=float)
    if t.shape != v.shape:
        raise DataError(f"t must have the same length as the series, got {t.shape} and {v.shape}")
    if not threshold >= 0.0:
        raise ConfigError(f"threshold: must be non-negative, got {threshold!r}")
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    bad = false_cue_mask(v, s, threshold)
    starts, ends = runs(bad)
    events = [
        false_cue_event(float(t[a]), float(t[b - 1]), int(b - a), dt, peak_of(s[a:b]))
        for a, b in zip(starts[:MAX_EVENTS], ends[:MAX_EVENTS], strict=True)
    ]
    return false_cue_result(int(starts.size), int(bad.sum()), v.size, dt, threshold, events)


def false_cue_mask(reference: np.ndarray, cue: np.ndarray, threshold: float) -> np.ndarray:
    """Where ``|cue| > threshold`` with a sign other than the reference's (elementwise, any shape)."""
    return (np.abs(cue) > threshold) & (np.sign(cue) != np.sign(reference))


def runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Starts and (exclusive) ends of the runs of True in a 1-D mask.

    Examples
    --------
    >>> [a.tolist() for a in runs(np.array([True, False, True, True]))]
    [[0, 2], [1, 4]]
    """
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def peak_of(segment: np.ndarray) -> float:
    """The value of largest magnitude (the first of equal ones)."""
    return float(segment[np.argmax(np.abs(segment))])


def false_cue_event(start_s: float, last_s: float, samples: int, dt: float, peak: float) -> dict:
    """One listed false-cue event: from its first sample's time to the end of its last sample."""
    return {"start_s": start_s, "end_s": float(last_s + dt), "duration_s": float(samples * dt), "peak": peak}


def false_cue_result(count: int, samples: int, n: int, dt: float, threshold: float, events: list[dict]) -> dict:
    """The :func:`false_cue_events` dict of an axis with ``count`` events over ``samples`` of ``n`` samples."""
    return {
        "count": count,
        "samples": samples,
        "total_duration_s": float(samples * dt),
        "fraction": samples / n,
        "threshold": float(threshold),
        "events": events,
        "events_truncated": bool(count > MAX_EVENTS),
    }


def _matrix(motion: VehicleMotion) -> np.ndarray:
    return np.concatenate([motion.specific_force, motion.angular_velocity], axis=1)


def _check_pair(vehicle: VehicleMotion, simulator: VehicleMotion) -> None:
    if vehicle.t.shape != simulator.t.shape or not np.allclose(vehicle.t, simulator.t, rtol=0.0, atol=1e-9):
        raise DataError("simulator: t must equal the vehicle's t (same samples)")


def _model(perception: VestibularModel | str | None) -> VestibularModel | None:
    return vestibular_model(perception) if isinstance(perception, str) else perception


def perceived_matrix(
    model: VestibularModel, motion: VehicleMotion, state: PerceptionState | None = None, dt: float | None = None
) -> np.ndarray:
    """(N, 6) perceived ``[fx, fy, fz, p, q, r]`` of a motion (:func:`~motionbase.cueing.perception.perceive`).

    Parameters
    ----------
    state : PerceptionState, optional
        Start from it and leave the final state in it (updated in place), so that consecutive
        chunks of a series give the whole series' output (``perceive`` keeps its state to itself).
        Default at rest in 1 g (:func:`~motionbase.cueing.perception.initial_state`).
    dt : float, optional
        The sample interval (with ``state``; a chunk may have one sample); default from ``motion.t``.
    """
    dt = uniform_dt(motion.t) if dt is None else dt
    b = model.bank(dt)
    s = initial_state(model, dt) if state is None else state
    inputs = np.ascontiguousarray(_matrix(motion))
    out = np.empty_like(inputs)
    bank_kernel(b.phi, b.gamma_prev, b.gamma_now, b.c, b.du, s.x, s.u, inputs, out)
    return out


def deviation_series(
    vehicle: VehicleMotion,
    simulator: VehicleMotion,
    model: VestibularModel | None,
    gravity: float,
    states: tuple[PerceptionState, PerceptionState] | None = None,
    dt: float | None = None,
) -> dict:
    """Deviation-from-rest (N, 6) series of both, raw and (with a model) perceived.

    ``states`` (vehicle's, simulator's) and ``dt``: carried through :func:`perceived_matrix`, for a chunk.
    """
    rest = rest_input(gravity)
    out = {"raw": (_matrix(vehicle) - rest, _matrix(simulator) - rest)}
    if model is not None:
        prest = rest_output(model, gravity)
        sv, ss = (None, None) if states is None else states
        out["perceived"] = (
            perceived_matrix(model, vehicle, sv, dt) - prest,
            perceived_matrix(model, simulator, ss, dt) - prest,
        )
    return out


def axis_metrics(
    rms_value: float, correlation_value: float | None, delay_value: float | None, dt: float, max_delay: float | None
) -> dict:
    """One axis's entry of :func:`cue_quality` from its RMS error, correlation and delay."""
    # A peak on the edge of the search window means "at least this much": step-like cues have no sharp peak.
    at_limit = delay_value is not None and max_delay is not None and abs(delay_value) >= max_delay - dt
    return {
        "rms_error": rms_value,
        "correlation": correlation_value,
        "delay_s": delay_value,
        "delay_at_search_limit": at_limit,
    }


def _metrics(v: np.ndarray, s: np.ndarray, dt: float, max_delay: float | None) -> dict:
    return axis_metrics(rms_error(v, s), correlation(v, s), delay(v, s, dt, max_delay), dt, max_delay)


def _perceived_series(name: str, value: ArrayLike) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.ndim != 2 or a.shape[1] != 6 or a.shape[0] == 0:
        raise DataError(f"{name}: must have shape (N, 6) [fx, fy, fz, p, q, r], got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DataError(f"{name}: non-finite value at sample {int(np.argwhere(~np.isfinite(a))[0][0])}")
    return a


def _six_per_axis(name: str, value: ArrayLike, positive: bool) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    ok = a.shape == (6,) and bool(np.all(np.isfinite(a))) and bool(np.all(a > 0.0 if positive else a >= 0.0))
    if not ok:
        kind = "positive" if positive else "non-negative"
        raise ConfigError(f"{name}: must be 6 finite {kind} numbers [fx, fy, fz, p, q, r], got {value!r}")
    return a


def _threshold_rms(mean_square: np.ndarray, thresholds: np.ndarray, weights: np.ndarray) -> float:
    """``Σ_i w_i·RMS(error_i)/θ_i`` from the (6,) mean squares of an error series."""
    return float(np.sum(weights * np.sqrt(mean_square) / thresholds))


def score_from_mean_squares(
    error_mean_square: ArrayLike,
    rest_mean_square: ArrayLike,
    thresholds: ArrayLike,
    weights: ArrayLike = SCORE_WEIGHTS,
) -> float:
    """:func:`cue_score` from the per-axis mean squares ``mean((ŝ − â)²)`` and ``mean((â_rest − â)²)``.

    Raises
    ------
    DataError
        The vehicle never leaves rest (see :func:`cue_score`).
    ConfigError
        Thresholds or weights as in :func:`cue_score`.
    """
    thr = _six_per_axis("thresholds", thresholds, positive=True)
    w = _six_per_axis("weights", weights, positive=False)
    if not np.any(w > 0.0):
        raise ConfigError("weights: at least one must be positive")
    # The motionless simulator's error, by the very expression of the numerator: ŝ = â_rest gives den / den.
    den = _threshold_rms(np.asarray(rest_mean_square, dtype=float), thr, w)
    if not den > SCORE_REST_TOLERANCE * float(w.sum()):
        raise DataError(
            "vehicle_perceived: the vehicle's perceived motion never leaves the rest response, "
            "so there is nothing to cue and the score is undefined (its denominator is 0)"
        )
    return _threshold_rms(np.asarray(error_mean_square, dtype=float), thr, w) / den


def cue_score(
    vehicle_perceived: ArrayLike,
    simulator_perceived: ArrayLike,
    rest_perceived: ArrayLike,
    thresholds: ArrayLike,
    weights: ArrayLike = SCORE_WEIGHTS,
) -> float:
    """One cue-quality number in units a pilot feels: 0 perfect, 1 = a motionless simulator.

    The definition of issue 11 (item 4)::

        score = Σ_i w_i·RMS(ŝ_i − â_i)/θ_i  ÷  Σ_i w_i·RMS(â_i − â_i,rest)/θ_i

    over the axes ``i`` = fx, fy, fz, p, q, r, with ``â`` the aircraft's
    perceived motion, ``ŝ`` the simulator's (the same vestibular model applied to
    the cue), ``â_rest`` the perceived response at rest in 1 g and ``θ_i`` the
    axis's indifference threshold.  The denominator is the numerator of a
    simulator that does not move (``ŝ = â_rest``), computed by the same
    expression, so such a simulator scores exactly 1.  A false cue on an axis
    the aircraft left quiet adds to the numerator only: it costs.

    Parameters
    ----------
    vehicle_perceived, simulator_perceived : array_like (N, 6)
        ``â`` and ``ŝ``: perceived ``[fx, fy, fz]`` m/s², ``[p, q, r]`` rad/s
        (:func:`motionbase.cueing.perception.perceive`), same samples.
    rest_perceived : array_like (6,) or (N, 6)
        ``â_rest``, e.g. :func:`motionbase.cueing.perception.rest_output`, or the
        model's response to :func:`~motionbase.cueing.perception.rest_input` over
        the same samples.
    thresholds : 6 positive floats
        ``θ`` in the series' units (:attr:`VestibularModel.thresholds`).
    weights : 6 non-negative floats, not all 0
        ``w``; default :data:`SCORE_WEIGHTS` (all 1).

    Returns
    -------
    float
        The score, ≥ 0; above 1 the cue is worse than no motion.

    Raises
    ------
    DataError
        A series of the wrong shape or not finite, or a vehicle that never
        leaves rest (its perceived deviation from rest is below
        :data:`SCORE_REST_TOLERANCE` thresholds): the denominator is 0 and the
        score undefined.
    ConfigError
        Thresholds not 6 positive numbers, weights not 6 non-negative ones, or all weights 0.

    Examples
    --------
    A surge of 2 thresholds for half the samples; the simulator stands still,
    follows exactly, gives half the surge, then adds a sway cue the aircraft
    never had:

    >>> rest = np.array([0.0, 0.0, -3.92, 0.0, 0.0, 0.0])
    >>> thr = np.array([0.17, 0.17, 0.28, 0.05, 0.06, 0.045])
    >>> vehicle = np.tile(rest, (4, 1))
    >>> vehicle[1:3, 0] = 0.34
    >>> cue_score(vehicle, np.tile(rest, (4, 1)), rest, thr)
    1.0
    >>> cue_score(vehicle, vehicle, rest, thr)
    0.0
    >>> half = vehicle.copy()
    >>> half[1:3, 0] = 0.17
    >>> round(cue_score(vehicle, half, rest, thr), 6)
    0.5
    >>> half[1:3, 1] = 0.17
    >>> round(cue_score(vehicle, half, rest, thr), 6)
    1.0
    """
    a = _perceived_series("vehicle_perceived", vehicle_perceived)
    s = _perceived_series("simulator_perceived", simulator_perceived)
    if s.shape != a.shape:
        raise DataError(f"simulator_perceived: must have the vehicle's shape {a.shape}, got {s.shape}")
    r = np.asarray(rest_perceived, dtype=float)
    if r.shape not in ((6,), a.shape) or not np.all(np.isfinite(r)):
        raise DataError(f"rest_perceived: must be 6 finite numbers or a series of shape {a.shape}, got {r.shape}")
    rest_ms = np.mean((np.broadcast_to(r, a.shape) - a) ** 2, axis=0)
    return score_from_mean_squares(np.mean((s - a) ** 2, axis=0), rest_ms, thresholds, weights)


def at_rest(t: np.ndarray, gravity: float = STANDARD_GRAVITY) -> VehicleMotion:
    """A motion at rest in 1 g over the samples ``t`` (the score's rest response is the model's answer to it)."""
    n = t.size
    rest = np.tile(rest_input(gravity), (n, 1))
    zeros = np.zeros((n, 3))
    return VehicleMotion(t, rest[:, :3], rest[:, 3:], zeros, zeros)


def _score(model: VestibularModel, vehicle: VehicleMotion, simulator: VehicleMotion, gravity: float) -> float | None:
    """:func:`cue_score` of a run, ``None`` if the vehicle never leaves rest.

    The rest response is the model run over the vehicle's samples at rest in 1 g, through the same
    kernel as the cue: a simulator that does not move then scores exactly 1 (the constant
    :func:`rest_output` differs from that run by rounding).
    """
    try:
        return cue_score(
            perceived_matrix(model, vehicle),
            perceived_matrix(model, simulator),
            perceived_matrix(model, at_rest(vehicle.t, gravity)),
            model.thresholds,
        )
    except DataError:
        return None  # the vehicle never left rest: undefined, like the correlation of a constant


def cue_quality(
    vehicle: VehicleMotion,
    simulator: VehicleMotion,
    perception: VestibularModel | str | None = DEFAULT_MODEL,
    max_delay: float | None = DEFAULT_MAX_DELAY,
    gravity: float = STANDARD_GRAVITY,
) -> dict:
    """Per-axis RMS error, correlation and delay of a simulator cue against the vehicle's motion.

    Parameters
    ----------
    vehicle : VehicleMotion
        What the aircraft had at the reference point.
    simulator : VehicleMotion
        What the pilot got (:func:`motionbase.cueing.washout.simulator_cue`), same ``t``.
    perception : VestibularModel or preset name, optional
        Vestibular model for the "perceived" metrics; ``None`` skips them.
    max_delay : float, optional
        Largest lag searched for the delay, s.

    Returns
    -------
    dict
        ``{axis: {"raw": {...}, "perceived": {...}}}`` for axes ``fx fy fz p q r``,
        each with ``rms_error``, ``correlation``, ``delay_s`` and
        ``delay_at_search_limit`` (the peak lay on the ±max_delay edge).
        ``correlation`` and ``delay_s`` are ``None`` where a series is constant.
        With a perception model, also ``"score"``: the one-number
        :func:`cue_score` (0 perfect, 1 = a motionless simulator), ``None`` if
        the vehicle never leaves rest.  It is the one key that is not an axis.
    """
    _check_pair(vehicle, simulator)
    model = _model(perception)
    series = deviation_series(vehicle, simulator, model, gravity)
    dt = vehicle.dt
    out: dict = {
        axis: {kind: _metrics(v[:, j], s[:, j], dt, max_delay) for kind, (v, s) in series.items()}
        for j, axis in enumerate(AXES)
    }
    if model is not None:
        out["score"] = _score(model, vehicle, simulator, gravity)
    return out


def false_cues(
    vehicle: VehicleMotion,
    simulator: VehicleMotion,
    perception: VestibularModel | str | None = DEFAULT_MODEL,
    thresholds: ArrayLike | None = None,
    gravity: float = STANDARD_GRAVITY,
) -> dict:
    """Per-axis false cues of a simulator cue, raw and perceived (see :func:`false_cue_events`).

    Parameters
    ----------
    vehicle, simulator : VehicleMotion
        As for :func:`cue_quality`.
    perception : VestibularModel or preset name, optional
        Vestibular model for the "perceived" false cues; ``None`` skips them.
    thresholds : 6 floats, optional
        ``[fx, fy, fz]`` m/s², ``[p, q, r]`` rad/s; default the perception model's
        indifference thresholds (Telban & Cardullo 2005 if ``perception`` is None).
    gravity : float
        m/s², for the 1-g rest value.

    Returns
    -------
    dict
        ``{axis: {"raw": {...}, "perceived": {...}}}``.
    """
    _check_pair(vehicle, simulator)
    model = _model(perception)
    if thresholds is None:
        thr = (model if model is not None else vestibular_model()).thresholds
    else:
        thr = np.asarray(thresholds, dtype=float)
        if thr.shape != (6,) or not np.all(thr >= 0.0):
            raise ConfigError("thresholds: must be 6 non-negative numbers [fx, fy, fz, p, q, r]")
    series = deviation_series(vehicle, simulator, model, gravity)
    return {
        axis: {kind: false_cue_events(v[:, j], s[:, j], vehicle.t, float(thr[j])) for kind, (v, s) in series.items()}
        for j, axis in enumerate(AXES)
    }


def stroke_use_report(
    lengths: ArrayLike,
    min_lengths: ArrayLike,
    max_lengths: ArrayLike,
    neutral_lengths: ArrayLike,
    t: ArrayLike | None = None,
) -> dict:
    """Share of each actuator's available stroke a run used, in detail.

    Extension is measured against ``max − neutral`` and retraction against
    ``neutral − min``; the use is the larger, in percent (100 = a limit reached,
    above 100 = a limit exceeded).

    Parameters
    ----------
    lengths : (N, 6) m
    min_lengths, max_lengths, neutral_lengths : (6,) m, with ``min < neutral < max``.
    t : (N,) s, optional — adds the time of each actuator's peak use.

    Returns
    -------
    dict
        ``peak_stroke_use_pct``, ``peak_extension_pct``, ``peak_retraction_pct``,
        ``min_length``, ``max_length`` (lists of 6), ``limit_reached`` (6 bools),
        ``max_pct`` and, with ``t``, ``time_of_peak_s``.
    """
    L = np.asarray(lengths, dtype=float)
    if L.ndim != 2 or L.shape[1] != 6 or L.shape[0] == 0:
        raise DataError(f"lengths: must have shape (N, 6), got {L.shape}")
    if not np.all(np.isfinite(L)):
        raise DataError(f"lengths: non-finite value at sample {int(np.argwhere(~np.isfinite(L))[0][0])}")
    lim = {}
    named = (("min_lengths", min_lengths), ("max_lengths", max_lengths), ("neutral_lengths", neutral_lengths))
    for name, value in named:
        a = np.asarray(value, dtype=float)
        a = np.broadcast_to(a, (6,)) if a.ndim == 0 else a
        if a.shape != (6,) or not np.all(np.isfinite(a)):
            raise ConfigError(f"{name}: must be 6 finite lengths (m)")
        lim[name] = a
    lo, hi, mid = lim["min_lengths"], lim["max_lengths"], lim["neutral_lengths"]
    for i in range(6):
        if not lo[i] < mid[i] < hi[i]:
            raise ConfigError(f"neutral_lengths[{i}]: must lie strictly between min_lengths[{i}] and max_lengths[{i}]")
    ext = (L - mid) / (hi - mid) * 100.0
    ret = (mid - L) / (mid - lo) * 100.0
    use = np.maximum(np.maximum(ext, ret), 0.0)
    peak = use.max(axis=0)
    out = {
        "peak_stroke_use_pct": peak.tolist(),
        "peak_extension_pct": np.maximum(ext.max(axis=0), 0.0).tolist(),
        "peak_retraction_pct": np.maximum(ret.max(axis=0), 0.0).tolist(),
        "min_length": L.min(axis=0).tolist(),
        "max_length": L.max(axis=0).tolist(),
        "limit_reached": (peak >= 100.0).tolist(),
        "max_pct": float(peak.max()),
    }
    if t is not None:
        t = np.asarray(t, dtype=float)
        if t.shape != (L.shape[0],):
            raise DataError(f"t: must have {L.shape[0]} samples, got {t.shape}")
        out["time_of_peak_s"] = t[use.argmax(axis=0)].tolist()
    return out


def stroke_use(
    lengths: ArrayLike, min_lengths: ArrayLike, max_lengths: ArrayLike, neutral_lengths: ArrayLike
) -> list[float]:
    """Peak percent of available stroke used per actuator (6 floats; 100 = a limit reached).

    See :func:`stroke_use_report` for the definition and the details.
    """
    return stroke_use_report(lengths, min_lengths, max_lengths, neutral_lengths)["peak_stroke_use_pct"]
