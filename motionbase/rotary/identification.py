"""ARX system identification (paper 001 §II.D–E, eqs 12–15).

Model form
----------
MATLAB's ARX convention (System Identification Toolbox ``arx``)::

    A(q) y(t) = B(q) u(t − nk) + e(t)
    A(q) = 1 + a1 q⁻¹ + … + a_na q⁻ⁿᵃ
    B(q) = b0 + b1 q⁻¹ + … + b_{nb−1} q⁻⁽ⁿᵇ⁻¹⁾

so ``y(t) = −a1 y(t−1) − … + b0 u(t−nk) + … + b_{nb−1} u(t−nk−nb+1)``.
Paper 001's eqs 13–15 are na = 3, nb = 2, nk = 0 (its eq. 12 is misprinted;
see the papers' README).  Coefficients are estimated by linear least squares
on the equation error, from the first time ``t`` at which every regressor
exists (``t ≥ max(na, nk + nb − 1)``).

Fit
---
:func:`fit_percent` is MATLAB ``compare``'s normalised-RMSE fit,
``100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖)``, where ŷ is the model's *simulated* output
(driven by the input alone, not the one-step-ahead prediction).  As
``compare`` does by default, the initial conditions of the simulation are
estimated (least squares on the free response, :func:`simulate_arx` with
``initial="estimate"``).

Direction
---------
Paper 001 identifies the platform "in both the positive and negative
directions" because the motor dead-band makes it asymmetric.
:func:`fit_arx_directional` fits one model to the equations driven by a
non-negative input ``u(t − nk) ≥ 0`` and one to those driven by a negative
input; :func:`simulate_directional` switches between them sample by sample on
that same sign.  Because the switching depends on the input only, the
switched model is linear in its initial conditions, which are estimated as for
one model.

Dead-band
---------
The dead-band that makes the platform asymmetric is a static input
nonlinearity; :class:`DeadbandArx` is the ARX model driven through it
(a Hammerstein model): ``A(q) y = B(q) dz(u)(t − nk)`` with
``dz(u) = u − δ+`` above ``δ+``, ``u + δ−`` below ``−δ−`` and zero between.
With the dead-band known (e.g. from jog tests, paper 001 §II.E) the ARX part
is still linear least squares on the compensated input.

Orders
------
Paper 001 fixes the orders from physics (three poles, one zero, eq. 11).  Where
the physics has more modes than that — the yaw axis's sprung mass adds a
lightly damped pair to the integrator and the drive lag — :func:`select_arx_orders`
chooses them from data as MATLAB's ``arxstruc``/``selstruc`` do: every
candidate ``(na, nb, nk)`` is fitted to the estimation record and scored by its
``compare`` fit on a separate validation record.  Preferred orders (e.g. the
paper's, from physics) are kept while their fit is within ``tolerance_pct`` of
the best; otherwise the smallest model (fewest coefficients ``na + nb``) within
``tolerance_pct`` of the best wins.

Files
-----
:func:`read_io_csv` reads a user's record with columns ``time`` (s),
``input`` and ``output`` (any units, e.g. 8-bit counts), uniformly sampled;
:func:`identify_file` fits it (and optionally validates on a second file) for
``motionbase identify``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from motionbase.errors import ConfigError, DataError

#: Relative deviation of one sample interval from the median that counts as a gap.
GAP_TOLERANCE = 0.01


# ----------------------------------------------------------------------------- model


@dataclass(frozen=True, eq=False)
class ArxModel:
    """An ARX model ``A(q) y = B(q) u(t − nk)``.

    Attributes
    ----------
    a : (na + 1,) ``[1, a1, …, a_na]``.
    b : (nb,) ``[b0, …, b_{nb−1}]``.
    nk : input delay, samples.
    sample_time : s.
    """

    a: np.ndarray
    b: np.ndarray
    nk: int
    sample_time: float

    def __post_init__(self) -> None:
        a = np.array(self.a, dtype=float).ravel()
        b = np.array(self.b, dtype=float).ravel()
        if a.size < 1 or a[0] != 1.0:
            raise ConfigError("ARX a must start with 1 ([1, a1, ..., a_na])")
        if b.size < 1:
            raise ConfigError("ARX b must have at least one coefficient")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise ConfigError("ARX coefficients must be finite")
        if int(self.nk) != self.nk or self.nk < 0:
            raise ConfigError(f"ARX nk must be a non-negative integer, got {self.nk!r}")
        if not (math.isfinite(self.sample_time) and self.sample_time > 0):
            raise ConfigError(f"ARX sample_time must be positive, got {self.sample_time!r}")
        a.setflags(write=False)
        b.setflags(write=False)
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "nk", int(self.nk))
        object.__setattr__(self, "sample_time", float(self.sample_time))

    @property
    def na(self) -> int:
        return self.a.size - 1

    @property
    def nb(self) -> int:
        return self.b.size

    @property
    def n_input_lags(self) -> int:
        """Past inputs the model remembers: ``nk + nb − 1``."""
        return self.nk + self.nb - 1

    def to_dict(self) -> dict:
        return {"a": self.a.tolist(), "b": self.b.tolist(), "nk": self.nk, "sample_time_s": self.sample_time}


def _check_orders(na, nb, nk) -> tuple[int, int, int]:
    for name, value, low in (("na", na, 0), ("nb", nb, 1), ("nk", nk, 0)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ConfigError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(na), int(nb), int(nk)


def first_equation(na: int, nb: int, nk: int) -> int:
    """Index of the first sample whose regressors all lie in the data."""
    return max(na, nk + nb - 1)


def to_transfer_function(model: ArxModel) -> control.TransferFunction:
    """``G(z) = z⁻ⁿᵏ B(z⁻¹) / A(z⁻¹)`` as a discrete python-control TransferFunction (dt = sample time)."""
    m = max(model.na, model.nk + model.nb - 1)
    num = np.zeros(m + 1)
    num[model.nk : model.nk + model.nb] = model.b
    den = np.zeros(m + 1)
    den[: model.na + 1] = model.a
    return control.tf(num, den, model.sample_time)


# ----------------------------------------------------------------------------- simulation


def arx_initial_state(model: ArxModel) -> np.ndarray:
    """Zero state ``[y(t−1) … y(t−na), u(t−1) … u(t−nk−nb+1)]``."""
    return np.zeros(model.na + model.n_input_lags)


@njit(cache=True)
def _arx_kernel(a_rows, b_rows, select, nk, u, y_past, u_past):
    """Simulate ``y(t) = −Σ a_i y(t−i) + Σ b_j u(t−nk−j)`` with coefficients ``a_rows[select[t]]``.

    ``y_past`` and ``u_past`` hold the most recent values first; the updated
    histories are returned with the outputs.
    """
    n = u.shape[0]
    na = a_rows.shape[1]
    nb = b_rows.shape[1]
    ny = y_past.shape[0]
    nu = u_past.shape[0]
    yh = y_past.copy()
    uh = np.empty(nu + 1)
    uh[1:] = u_past
    y = np.empty(n)
    for t in range(n):
        k = select[t]
        uh[0] = u[t]
        acc = 0.0
        for i in range(na):
            acc -= a_rows[k, i] * yh[i]
        for j in range(nb):
            acc += b_rows[k, j] * uh[nk + j]
        y[t] = acc
        for i in range(ny - 1, 0, -1):
            yh[i] = yh[i - 1]
        if ny > 0:
            yh[0] = acc
        for i in range(nu, 0, -1):
            uh[i] = uh[i - 1]
    return y, yh, uh[1:].copy()


def _split(model: ArxModel, state) -> tuple[np.ndarray, np.ndarray]:
    s = np.asarray(state, dtype=float)
    if s.shape != (model.na + model.n_input_lags,):
        raise ConfigError(f"ARX state must have {model.na + model.n_input_lags} entries, got shape {s.shape}")
    return s[: model.na], s[model.na :]


def arx_step(model: ArxModel, state: ArrayLike, u: float) -> tuple[np.ndarray, float]:
    """One sample: input ``u(t)`` → output ``y(t)``; the state is the model's past outputs and inputs."""
    y_past, u_past = _split(model, state)
    y, yh, uh = _arx_kernel(
        model.a[None, 1:], model.b[None, :], np.zeros(1, np.int64), model.nk, np.array([float(u)]), y_past, u_past
    )
    return np.concatenate([yh, uh]), float(y[0])


def _simulate_rows(a_rows, b_rows, select, nk, u, y_past, u_past) -> np.ndarray:
    return _arx_kernel(
        np.ascontiguousarray(a_rows, float),
        np.ascontiguousarray(b_rows, float),
        np.ascontiguousarray(select, np.int64),
        nk,
        np.ascontiguousarray(u, float),
        np.ascontiguousarray(y_past, float),
        np.ascontiguousarray(u_past, float),
    )[0]


def _simulate_with_initial(a_rows, b_rows, select, nk, n_lags, u, y, initial) -> np.ndarray:
    """Simulated output; initial conditions zero, or estimated by least squares against ``y``."""
    na = a_rows.shape[1]
    zero_y, zero_u = np.zeros(na), np.zeros(n_lags)
    forced = _simulate_rows(a_rows, b_rows, select, nk, u, zero_y, zero_u)
    if initial == "zero":
        return forced
    if initial != "estimate":
        raise ConfigError(f"initial must be 'estimate' or 'zero', got {initial!r}")
    if y is None:
        raise ConfigError("initial='estimate' needs the measured output y")
    # The free response is linear in the unknown past outputs and inputs: one basis response per unknown.
    n0 = na + n_lags
    if n0 == 0:
        return forced
    zeros_u = np.zeros_like(u, dtype=float)
    basis = np.empty((u.size, n0))
    for k in range(n0):
        e = np.zeros(n0)
        e[k] = 1.0
        basis[:, k] = _simulate_rows(a_rows, b_rows, select, nk, zeros_u, e[:na], e[na:])
    x0, *_ = np.linalg.lstsq(basis, np.asarray(y, float) - forced, rcond=None)
    return forced + basis @ x0


def simulate_arx(model: ArxModel, u: ArrayLike, y: ArrayLike | None = None, initial: str = "zero") -> np.ndarray:
    """Simulated output of ``model`` for the input series ``u``.

    Parameters
    ----------
    initial : ``"zero"`` (at rest) or ``"estimate"``: the past outputs and
        inputs that best explain the measured ``y`` (MATLAB ``compare``'s default).
    """
    u = np.asarray(u, dtype=float).ravel()
    return _simulate_with_initial(
        model.a[None, 1:], model.b[None, :], np.zeros(u.size, np.int64), model.nk, model.n_input_lags, u, y, initial
    )


# ----------------------------------------------------------------------------- fit


def fit_percent(y: ArrayLike, y_hat: ArrayLike) -> float:
    """MATLAB ``compare`` fit, percent: ``100 (1 − ‖y − ŷ‖ / ‖y − mean(y)‖)`` (100 is perfect; can be negative)."""
    y = np.asarray(y, dtype=float).ravel()
    y_hat = np.asarray(y_hat, dtype=float).ravel()
    if y.shape != y_hat.shape:
        raise DataError(f"fit: y has {y.size} samples, the simulated output {y_hat.size}")
    spread = np.linalg.norm(y - y.mean())
    if spread == 0.0:
        raise DataError("fit: the measured output is constant, so no fit percentage exists")
    return float(100.0 * (1.0 - np.linalg.norm(y - y_hat) / spread))


def _regression(u: np.ndarray, y: np.ndarray, na: int, nb: int, nk: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Regressor matrix Φ, target y(t) and the input u(t − nk) of each equation."""
    t0 = first_equation(na, nb, nk)
    t = np.arange(t0, y.size)
    cols = [-y[t - i] for i in range(1, na + 1)] + [u[t - nk - j] for j in range(nb)]
    return np.stack(cols, axis=1), y[t], u[t - nk]


def _check_series(u, y, na, nb, nk) -> tuple[np.ndarray, np.ndarray]:
    u = np.asarray(u, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if u.size != y.size:
        raise DataError(f"input has {u.size} samples, output {y.size}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise DataError("input and output must be finite")
    need = first_equation(na, nb, nk) + na + nb
    if y.size < need:
        raise DataError(f"{y.size} samples are too few for na={na}, nb={nb}, nk={nk} (need at least {need})")
    return u, y


def _solve(phi: np.ndarray, target: np.ndarray, what: str) -> np.ndarray:
    if phi.shape[0] < phi.shape[1]:
        raise DataError(f"{what}{phi.shape[0]} equations are too few for {phi.shape[1]} coefficients")
    theta, _, rank, _ = np.linalg.lstsq(phi, target, rcond=None)
    if rank < phi.shape[1]:
        raise DataError(
            f"{what}the input does not excite the system enough to estimate {phi.shape[1]} "
            f"coefficients (regressors rank {rank})"
        )
    return theta


def fit_arx(
    u: ArrayLike, y: ArrayLike, na: int, nb: int, nk: int, sample_time: float, rows: np.ndarray | None = None
) -> ArxModel:
    """Least-squares ARX estimate (MATLAB ``arx`` with orders ``[na nb nk]``).

    Parameters
    ----------
    u, y : (N,) input and output, uniformly sampled.
    rows : optional boolean mask over the equations (``t ≥ first_equation``) to use.

    Examples
    --------
    A known second-order system, simulated from a random input, is recovered
    exactly from noise-free data, and its simulated output fits 100 %:

    >>> import numpy as np
    >>> from motionbase.rotary.identification import ArxModel, fit_arx, fit_percent, simulate_arx
    >>> truth = ArxModel(a=[1.0, -1.5, 0.7], b=[0.5, 0.25], nk=0, sample_time=0.07)
    >>> u = np.random.default_rng(0).normal(size=400)
    >>> y = simulate_arx(truth, u)
    >>> m = fit_arx(u, y, na=2, nb=2, nk=0, sample_time=0.07)
    >>> np.round(m.a, 6).tolist(), np.round(m.b, 6).tolist()
    ([1.0, -1.5, 0.7], [0.5, 0.25])
    >>> round(fit_percent(y, simulate_arx(m, u)), 6)
    100.0
    """
    na, nb, nk = _check_orders(na, nb, nk)
    u, y = _check_series(u, y, na, nb, nk)
    phi, target, _ = _regression(u, y, na, nb, nk)
    if rows is not None:
        phi, target = phi[rows], target[rows]
    theta = _solve(phi, target, "" if rows is None else "selected rows: ")
    return ArxModel(a=np.r_[1.0, theta[:na]], b=theta[na:], nk=nk, sample_time=sample_time)


@dataclass(frozen=True, eq=False)
class DirectionalArx:
    """Two ARX models: for equations driven by ``u(t − nk) ≥ 0`` and by ``u(t − nk) < 0``."""

    positive: ArxModel
    negative: ArxModel

    @property
    def sample_time(self) -> float:
        return self.positive.sample_time


def fit_arx_directional(u: ArrayLike, y: ArrayLike, na: int, nb: int, nk: int, sample_time: float) -> DirectionalArx:
    """Separate least-squares fits for the positive and negative directions (paper 001 §II.E)."""
    na, nb, nk = _check_orders(na, nb, nk)
    u, y = _check_series(u, y, na, nb, nk)
    _, _, drive = _regression(u, y, na, nb, nk)
    pos = drive >= 0.0
    models = []
    for name, rows in (("positive", pos), ("negative", ~pos)):
        try:
            models.append(fit_arx(u, y, na, nb, nk, sample_time, rows=rows))
        except DataError as err:
            raise DataError(f"{name} direction: {str(err).removeprefix('selected rows: ')}") from None
    return DirectionalArx(positive=models[0], negative=models[1])


def simulate_directional(
    model: DirectionalArx, u: ArrayLike, y: ArrayLike | None = None, initial: str = "zero"
) -> np.ndarray:
    """Simulated output of the direction-switched model (switch on the sign of ``u(t − nk)``)."""
    p, n = model.positive, model.negative
    if (p.na, p.nb, p.nk) != (n.na, n.nb, n.nk):
        raise ConfigError("directional ARX models must have the same orders")
    u = np.asarray(u, dtype=float).ravel()
    drive = np.r_[np.zeros(p.nk), u][: u.size]  # u(t − nk); before the record, treated as zero (positive)
    select = (drive < 0.0).astype(np.int64)
    a_rows = np.stack([p.a[1:], n.a[1:]])
    b_rows = np.stack([p.b, n.b])
    return _simulate_with_initial(a_rows, b_rows, select, p.nk, p.n_input_lags, u, y, initial)


def deadzone(u: ArrayLike, deadband_pos: float, deadband_neg: float) -> np.ndarray:
    """``u − δ+`` above ``δ+``, ``u + δ−`` below ``−δ−``, zero between (δ± ≥ 0).

    Examples
    --------
    An asymmetric dead-band of 5 (positive) and 7 (negative) counts:

    >>> from motionbase.rotary.identification import deadzone
    >>> deadzone([-10.0, -3.0, 0.0, 4.0, 10.0], 5.0, 7.0).tolist()
    [-3.0, 0.0, 0.0, 0.0, 5.0]
    """
    if not (deadband_pos >= 0 and deadband_neg >= 0):
        raise ConfigError(f"dead-band widths must be >= 0, got {deadband_pos!r}, {deadband_neg!r}")
    u = np.asarray(u, dtype=float)
    return np.where(u > deadband_pos, u - deadband_pos, np.where(u < -deadband_neg, u + deadband_neg, 0.0))


@dataclass(frozen=True, eq=False)
class DeadbandArx:
    """An ARX model driven through an asymmetric input dead-band (see the module docstring)."""

    model: ArxModel
    deadband_pos: float
    deadband_neg: float

    @property
    def sample_time(self) -> float:
        return self.model.sample_time


def fit_arx_deadband(
    u: ArrayLike, y: ArrayLike, na: int, nb: int, nk: int, sample_time: float, deadband_pos: float, deadband_neg: float
) -> DeadbandArx:
    """ARX least squares on the dead-band-compensated input ``dz(u)`` (dead-band given)."""
    v = deadzone(u, deadband_pos, deadband_neg)
    return DeadbandArx(fit_arx(v, y, na, nb, nk, sample_time), float(deadband_pos), float(deadband_neg))


def compare(model: ArxModel | DirectionalArx | DeadbandArx, u: ArrayLike, y: ArrayLike) -> tuple[float, np.ndarray]:
    """MATLAB ``compare``: fit percent of the simulated output (estimated initial conditions), and ŷ."""
    u = np.asarray(u, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if isinstance(model, DeadbandArx):
        y_hat = simulate_arx(model.model, deadzone(u, model.deadband_pos, model.deadband_neg), y, initial="estimate")
    elif isinstance(model, DirectionalArx):
        y_hat = simulate_directional(model, u, y, initial="estimate")
    else:
        y_hat = simulate_arx(model, u, y, initial="estimate")
    return fit_percent(y, y_hat), y_hat


# ----------------------------------------------------------------------------- order selection


@dataclass(frozen=True, eq=False)
class OrderSelection:
    """Result of :func:`select_arx_orders`.

    Attributes
    ----------
    model : the chosen model (an :class:`ArxModel`, or a :class:`DeadbandArx` if a dead-band was given).
    na, nb, nk : its orders.
    fit_pct : its validation fit, percent.
    table : every candidate tried, ``{"na", "nb", "nk", "fit_pct"}`` (``fit_pct`` None where the
        candidate could not be estimated from the data).
    """

    model: ArxModel | DeadbandArx
    na: int
    nb: int
    nk: int
    fit_pct: float
    table: list


def select_arx_orders(
    u: ArrayLike,
    y: ArrayLike,
    u_val: ArrayLike,
    y_val: ArrayLike,
    sample_time: float,
    na_values: Sequence[int],
    nb_values: Sequence[int],
    nk_values: Sequence[int] = (0,),
    deadband: tuple[float, float] | None = None,
    tolerance_pct: float = 0.5,
    preferred: tuple[int, int, int] | None = None,
) -> OrderSelection:
    """Choose ARX orders by validation fit (MATLAB ``arxstruc`` + ``selstruc``, see the module docstring).

    Parameters
    ----------
    u, y : estimation record.
    u_val, y_val : validation record (a different experiment, e.g. a multisine after a chirp).
    na_values, nb_values, nk_values : candidate orders; every combination is tried.
    deadband : ``(δ+, δ−)`` to fit each candidate through the input dead-band (:func:`fit_arx_deadband`).
    tolerance_pct : fits within this many percentage points of the best count as equal; among them
        the ``preferred`` orders if they are one, else the fewest coefficients, then the fewest poles, win.
    preferred : ``(na, nb, nk)`` to keep unless the data clearly favour others (tried in addition to the grid).

    Raises
    ------
    ConfigError
        No candidate orders, or a bad order or tolerance.
    DataError
        No candidate can be estimated from the data.
    """
    if not (math.isfinite(tolerance_pct) and tolerance_pct >= 0):
        raise ConfigError(f"tolerance_pct must be >= 0, got {tolerance_pct!r}")
    grid = [_check_orders(na, nb, nk) for na in na_values for nb in nb_values for nk in nk_values]
    if preferred is not None:
        preferred = _check_orders(*preferred)
        if preferred not in grid:
            grid.append(preferred)
    if not grid:
        raise ConfigError("select_arx_orders needs at least one candidate (na, nb, nk)")
    table, fitted = [], []
    for na, nb, nk in grid:
        try:
            if deadband is None:
                model = fit_arx(u, y, na, nb, nk, sample_time)
            else:
                model = fit_arx_deadband(u, y, na, nb, nk, sample_time, *deadband)
            fit, _ = compare(model, u_val, y_val)
        except DataError:
            table.append({"na": na, "nb": nb, "nk": nk, "fit_pct": None})
            continue
        if not math.isfinite(fit):
            table.append({"na": na, "nb": nb, "nk": nk, "fit_pct": None})
            continue
        table.append({"na": na, "nb": nb, "nk": nk, "fit_pct": fit})
        fitted.append((fit, na, nb, nk, model))
    if not fitted:
        raise DataError("select_arx_orders: no candidate orders can be estimated from the data")
    best = max(f[0] for f in fitted)
    equal = [f for f in fitted if f[0] >= best - tolerance_pct]
    fit, na, nb, nk, model = min(equal, key=lambda f: (f[1:4] != preferred, f[1] + f[2], f[1], f[3], -f[0]))
    return OrderSelection(model=model, na=na, nb=nb, nk=nk, fit_pct=fit, table=table)


# ----------------------------------------------------------------------------- files


@dataclass(frozen=True, eq=False)
class IoRecord:
    """A uniformly sampled input/output record."""

    time: np.ndarray
    input: np.ndarray
    output: np.ndarray
    sample_time: float


IO_COLUMNS = ("time", "input", "output")


def read_io_csv(path: str | Path) -> IoRecord:
    """Read a CSV with columns ``time`` (s), ``input``, ``output`` (other columns ignored).

    Rows are counted from 0 over the data; messages add the file's line number
    (the header is line 1).

    Raises
    ------
    DataError
        Missing or unreadable file, missing column, a cell that is not a finite
        number, fewer than two rows, time that does not increase, or a gap (an
        interval more than 1 % away from the median interval).
    """
    import pandas as pd

    path = Path(path)
    if path.is_dir():
        raise DataError(f"{path}: is a directory, not a CSV file")
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as err:
        raise DataError(f"{path}: cannot read CSV: {' '.join(str(err).split())}") from None
    frame.columns = [str(c).strip() for c in frame.columns]
    for col in IO_COLUMNS:
        if col not in frame.columns:
            raise DataError(f"{path}: missing column {col!r} (need columns {', '.join(IO_COLUMNS)})")
    data = {}
    for col in IO_COLUMNS:
        text = frame[col].astype(str).str.strip()
        values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(values)
        if bad.any():
            row = int(np.argmax(bad))
            raise DataError(
                f"{path}: column {col!r}, row {row} (line {row + 2}): {text.iloc[row]!r} is not a finite number"
            )
        data[col] = values
    t = data["time"]
    if t.size < 2:
        raise DataError(f"{path}: {t.size} data rows; need at least 2 to know the sample time")
    dt = np.diff(t)
    if np.any(dt <= 0):
        row = int(np.argmax(dt <= 0)) + 1
        raise DataError(f"{path}: column 'time', row {row} (line {row + 2}): time {t[row]:g} s does not increase")
    ts = float(np.median(dt))
    off = np.abs(dt - ts) > GAP_TOLERANCE * ts
    if off.any():
        row = int(np.argmax(off)) + 1
        raise DataError(
            f"{path}: column 'time', row {row} (line {row + 2}): gap in time, interval {dt[row - 1]:g} s "
            f"where the sample time is {ts:g} s"
        )
    return IoRecord(time=t, input=data["input"], output=data["output"], sample_time=ts)


def identify_file(input_csv: str | Path, na: int, nb: int, nk: int, validate_csv: str | Path | None = None) -> dict:
    """Fit an ARX model to a CSV record (``motionbase identify``), JSON-ready.

    Parameters
    ----------
    input_csv : path of the estimation record (columns ``time``, ``input``, ``output``).
    na, nb, nk : ARX orders (MATLAB ``[na nb nk]``).
    validate_csv : optional path of a validation record with the same sample time.

    Returns
    -------
    dict
        ``a`` ([1, a1 … a_na]), ``b`` ([b0 … b_{nb−1}]), ``nk``, ``sample_time_s``,
        ``fit_pct`` (MATLAB ``compare`` fit on the validation record if given,
        else on the estimation record), ``fit_data`` (``"validation"`` or
        ``"estimation"``), ``estimation_fit_pct``, ``samples``.

    Raises
    ------
    ConfigError
        Bad orders.
    DataError
        A bad file (see :func:`read_io_csv`), too few samples for the orders,
        an input that does not excite the model, different sample times.
    """
    na, nb, nk = _check_orders(na, nb, nk)
    est = read_io_csv(input_csv)
    try:
        _check_series(est.input, est.output, na, nb, nk)
        model = fit_arx(est.input, est.output, na, nb, nk, est.sample_time)
    except DataError as err:
        raise DataError(f"{input_csv}: {err}") from None
    est_fit, _ = compare(model, est.input, est.output)
    result = {
        "a": model.a.tolist(),
        "b": model.b.tolist(),
        "nk": nk,
        "sample_time_s": est.sample_time,
        "fit_pct": est_fit,
        "fit_data": "estimation",
        "estimation_fit_pct": est_fit,
        "samples": int(est.time.size),
    }
    if validate_csv is not None:
        val = read_io_csv(validate_csv)
        if not math.isclose(val.sample_time, est.sample_time, rel_tol=GAP_TOLERANCE):
            raise DataError(
                f"{validate_csv}: sample time {val.sample_time:g} s differs from the estimation "
                f"record's {est.sample_time:g} s"
            )
        try:
            val_fit, _ = compare(model, val.input, val.output)
        except DataError as err:
            raise DataError(f"{validate_csv}: {err}") from None
        result.update(fit_pct=val_fit, fit_data="validation", validation_samples=int(val.time.size))
    return result
