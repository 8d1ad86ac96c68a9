"""Tuning a cueing algorithm to a rig: parameter spaces, the objective, and the optimiser.

A **parameter space** (:class:`~motionbase.cueing.tuning_spaces.ParameterSpace`, one per algorithm
in :data:`~motionbase.cueing.tuning_spaces.SPACES`; re-exported here) names the
parameters searched, their bounds (physically sensible, wide enough to hold the built-in presets),
whether each is searched on a log scale, a function ``model(base, x)`` building a description from a
start (*base*) description and a vector ``x`` in natural units, its inverse ``vector(model, base)``, and
``document(base, x)``: the TOML document of ``model(base, x)`` that
:func:`motionbase.cueing.algorithm.load_cueing` reads back (:func:`toml_text` writes it).

* ``classical`` (:func:`classical_space`): the washout's filters in the parametric form of
  :mod:`~motionbase.cueing.washout_spec`: translational ``s²/(s²+2ζω_n s+ω_n²)·s/(s+ω_b)`` (ω_n, ζ,
  ω_b per axis), tilt low-pass ``ω_n²/(s²+2ζω_n s+ω_n²)`` and its rate limit (per axis), rotational
  ``s²/(s²+2ζω_n s+ω_n²)`` (per axis), and the input gains; limits and gravity stay the base's.
* ``optimal`` (:func:`optimal_space`): each channel's cost weights and input-noise break frequency, on a
  log scale over decades, with one weight per channel held (the LQ solution is unchanged when every
  weight of a channel is scaled by one factor, so that direction is flat); and the input gains.
* ``mpc`` (:func:`mpc_space`): a multiplier (log scale, 0.01 to 100) on each of the base's
  :class:`~motionbase.cueing.mpc.MPCWeights` vectors ``rate_error``, ``position``, ``velocity`` and
  ``acceleration`` relative to ``force_error`` (held: again only the weights' ratios matter, up to the
  solver's tolerance and the tilt-rate penalty), and the input gains.

The **objective** (:func:`objective`) of a candidate is the mean cue score
(:func:`motionbase.cueing.quality.cue_score`, as ``cue_quality(...)["score"]`` of a cue run) over the
training flights when no actuator limit is violated; a candidate that violates a limit scores
:data:`VIOLATION_PENALTY` plus the number of violations plus their relative excesses, above every
violation-free candidate and still graded towards feasibility.  An optional ``margin`` counts a peak
use above ``1 − margin`` of a stroke, speed or acceleration limit as a violation (:func:`limit_excess`):
a description for flights not trained on needs room to spare.  A candidate whose description cannot
be built or run (e.g. an LQ design without a stabilising solution) scores :data:`FAILED_OBJECTIVE`.

The **optimiser** (:func:`minimise`) is SciPy's differential evolution: bounded, derivative-free (the
objective is not smooth where a limit starts to bind), deterministic for a seed, and it evaluates a
whole generation at once through a map, which is where evaluations run in parallel.  The evaluation
budget becomes a population and a number of generations (:func:`population_size`); the start vector is
the first member of the initial population (the others a Latin hypercube), and since differential
evolution only ever replaces a member by a better trial, the result is never worse than the start.

Parallel evaluation: :func:`batch_evaluator` evaluates a generation through any map with the
built-in ``map``'s signature, ``map_function(evaluate_candidate, problems, vectors)``, where
:func:`evaluate_candidate` is a plain top-level function of the problem and one search vector and
``problems`` repeats what stands for the :class:`TuningProblem` where the map runs: the problem itself
in process (the built-in ``map``, the default), or a handle to a copy the workers already hold (a Dask
future of the problem scattered to every worker once, as
:func:`motionbase.experiments.tune.candidate_evaluator` does), so that the flights' arrays travel once,
not with every task.  This module starts no processes: the cluster is the caller's.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from scipy import optimize
from scipy.stats import qmc

from motionbase.cueing.perception import DEFAULT_MODEL, VestibularModel, perceive, rest_input, vestibular_model
from motionbase.cueing.pipeline import CueRun, run_cue
from motionbase.cueing.quality import cue_score, stroke_use
from motionbase.cueing.tuning_spaces import (
    SPACES,
    Parameter,
    ParameterSpace,
    classical_space,
    mpc_space,
    optimal_space,
    parameter_space,
    toml_text,
)
from motionbase.errors import ConfigError, DataError, MotionbaseError
from motionbase.motion import STANDARD_GRAVITY, VehicleMotion, resample_uniform
from motionbase.platform.rig import StewartRig

__all__ = [
    "FAILED_OBJECTIVE",
    "MIN_POPULATION",
    "SPACES",
    "VIOLATION_PENALTY",
    "BatchEvaluator",
    "Candidate",
    "MapFunction",
    "Minimum",
    "Parameter",
    "ParameterSpace",
    "ScoredFlight",
    "TuningProblem",
    "classical_space",
    "evaluate",
    "batch_evaluator",
    "evaluate_candidate",
    "limit_excess",
    "minimise",
    "mpc_space",
    "objective",
    "optimal_space",
    "parameter_space",
    "population_size",
    "prepare_flight",
    "toml_text",
]

#: Objective floor of a candidate violating an actuator limit (cue scores are ≥ 0 and ~1 for a motionless simulator).
VIOLATION_PENALTY = 1000.0
#: Objective of a candidate whose description cannot be built or run.
FAILED_OBJECTIVE = 1.0e6
#: Smallest differential-evolution population (SciPy's minimum).
MIN_POPULATION = 5
#: Population per searched parameter while the budget allows: 5 (the low end of the usual 5-10; a population
#: of 2 per parameter collapses onto a false minimum even on a quadratic).
POPULATION_PER_PARAMETER = 5
#: Fewest generations a budget is split into before the population shrinks below 5 per parameter.
MIN_GENERATIONS = 15


# ----------------------------------------------------------------------------- scoring


@dataclass(frozen=True, eq=False)
class ScoredFlight:
    """A training or validation flight, with what its score needs computed once.

    ``perceived``: the vehicle's perceived motion (N, 6); ``rest``: the perceived response at rest over
    the same samples (N, 6); ``thresholds``: the vestibular model's indifference thresholds.
    """

    name: str
    motion: VehicleMotion
    perceived: np.ndarray
    rest: np.ndarray
    thresholds: np.ndarray


@lru_cache(maxsize=1)
def _perception() -> VestibularModel:
    """The score's vestibular model, loaded (and its filters discretised) once per process."""
    return vestibular_model(DEFAULT_MODEL)


def _perceived(model: VestibularModel, motion: VehicleMotion) -> np.ndarray:
    p = perceive(model, motion)
    return np.concatenate([p.specific_force, p.angular_velocity], axis=1)


def prepare_flight(name: str, motion: VehicleMotion) -> ScoredFlight:
    """A flight ready for scoring: resampled uniformly, its perceived motion and rest response computed.

    The score is :func:`motionbase.cueing.quality.cue_quality`'s: the default vestibular model, standard gravity.

    Raises
    ------
    DataError
        The flight never leaves rest (nothing to cue: its score is undefined).
    """
    model = _perception()
    motion = resample_uniform(motion)
    n = motion.t.size
    rest_in = np.tile(rest_input(STANDARD_GRAVITY), (n, 1))
    zeros = np.zeros((n, 3))
    rest = _perceived(model, VehicleMotion(motion.t, rest_in[:, :3], rest_in[:, 3:], zeros, zeros))
    perceived = _perceived(model, motion)
    try:
        cue_score(perceived, rest, rest, model.thresholds)
    except DataError:
        raise DataError(f"vehicle: {name} never leaves rest, so it has no cue score to tune on") from None
    return ScoredFlight(name, motion, perceived, rest, np.asarray(model.thresholds, dtype=float))


@dataclass(frozen=True)
class Candidate:
    """One evaluation: the objective, each flight's score and limit violations, or the error that stopped it.

    ``exceedances`` and ``excess``: what :func:`limit_excess` found over all flights (the penalty's terms).
    """

    objective: float
    scores: tuple[float, ...]
    violations: tuple[int, ...]
    excess: float = 0.0
    error: str = ""
    exceedances: int = 0


def objective(scores: Sequence[float], violations: int, relative_excess: float = 0.0) -> float:
    """Mean score, or, with any actuator-limit violation, :data:`VIOLATION_PENALTY` + count + relative excess.

    Examples
    --------
    >>> objective([0.4, 0.6], 0)
    0.5
    >>> objective([0.1, 0.1], 2, 0.25) > objective([5.0, 5.0], 0)
    True
    """
    if violations:
        return VIOLATION_PENALTY + float(violations) + float(relative_excess)
    return float(np.mean(scores))


def limit_excess(run: CueRun, margin: float = 0.0) -> tuple[int, float]:
    """How far a cue run goes beyond ``1 − margin`` of its rig's actuator limits.

    Returns ``(count, excess)``: the number of (actuator, limit) pairs whose peak use (stroke from
    neutral, speed, acceleration, as fractions of the limit) exceeds ``1 − margin``, plus the run's limit
    violations; and the sum of those fractions' excesses plus each violation's excess over its bound.
    With ``margin = 0`` a positive count means the run reaches or violates a limit.

    Raises
    ------
    ConfigError
        ``margin`` is not in [0, 0.5).
    """
    if not 0.0 <= margin < 0.5:
        raise ConfigError(f"margin: must be in [0, 0.5), got {margin!r}")
    a, lim = run.actuators, run.rig.limits
    use = np.concatenate(
        [
            np.asarray(stroke_use(a.lengths, lim.min_length, lim.max_length, run.rig.neutral_lengths)) / 100.0,
            np.max(np.abs(a.velocities), axis=0) / lim.max_velocity,
            np.max(np.abs(a.accelerations), axis=0) / lim.max_acceleration,
        ]
    )
    over = use[use > 1.0 - margin] - (1.0 - margin)
    violations = run.violations
    excess = float(over.sum()) + sum(v.excess / abs(v.bound) for v in violations if v.bound)
    return int(over.size) + len(violations), excess


def evaluate(model: Any, rig: StewartRig, flights: Sequence[ScoredFlight], margin: float = 0.0) -> Candidate:
    """Run ``model`` over every flight on ``rig``: the :class:`Candidate` (never raises a MotionbaseError).

    ``margin``: the fraction of each actuator limit a candidate must leave free (:func:`limit_excess`).
    """
    model_perception = _perception()
    scores, violations, count, excess = [], [], 0, 0.0
    try:
        for flight in flights:
            run = run_cue(flight.motion, rig, model)
            simulated = _perceived(model_perception, run.cue)
            scores.append(cue_score(flight.perceived, simulated, flight.rest, flight.thresholds))
            violations.append(len(run.violations))
            n, e = limit_excess(run, margin)
            count, excess = count + n, excess + e
    except (MotionbaseError, np.linalg.LinAlgError, ValueError, FloatingPointError) as err:
        return Candidate(FAILED_OBJECTIVE, (), (), 0.0, str(err).splitlines()[0] if str(err) else type(err).__name__)
    return Candidate(objective(scores, count, excess), tuple(scores), tuple(violations), excess, exceedances=count)


@dataclass(frozen=True, eq=False)
class TuningProblem:
    """What every evaluation needs: the space, the start description, the rig and the training flights.

    ``margin``: see :func:`evaluate`; ``start``: the base's search vector, if it lies in the bounds, so that
    the first evaluation is the start description itself, not its round trip through the space.
    """

    algorithm: str
    base: Any
    rig: StewartRig
    flights: tuple[ScoredFlight, ...]
    margin: float = 0.0
    start: tuple[float, ...] | None = None  # the base's search vector: evaluated as the base itself, exactly

    @property
    def space(self) -> ParameterSpace:
        """The algorithm's parameter space."""
        return parameter_space(self.algorithm)

    def candidate(self, u: Sequence[float]) -> Candidate:
        """Evaluate the search vector ``u`` (the optimiser's coordinates)."""
        space = self.space
        if self.start is not None and np.array_equal(np.asarray(u, dtype=float), self.start):
            return evaluate(self.base, self.rig, self.flights, self.margin)
        try:
            model = space.model(self.base, space.from_search(u))
        except (MotionbaseError, ValueError, np.linalg.LinAlgError) as err:
            return Candidate(
                FAILED_OBJECTIVE, (), (), 0.0, str(err).splitlines()[0] if str(err) else type(err).__name__
            )
        return evaluate(model, self.rig, self.flights, self.margin)


def evaluate_candidate(problem: TuningProblem, u: Sequence[float]) -> Candidate:
    """:meth:`TuningProblem.candidate` as a top-level function, which a map can send to another process."""
    return problem.candidate(u)


#: A map over search vectors: ``evaluate(list of vectors) -> list of Candidate``, in the vectors' order.
BatchEvaluator = Callable[[list[np.ndarray]], list[Candidate]]
#: A map with the built-in ``map``'s signature: ``map_function(function, *iterables)`` -> the results in order.
MapFunction = Callable[..., Iterable[Any]]


def batch_evaluator(problem: Any, map_function: MapFunction = map) -> BatchEvaluator:
    """A batch evaluator: ``map_function(evaluate_candidate, [problem] * n, vectors)``, as a list.

    Parameters
    ----------
    problem : the :class:`TuningProblem`, or what stands for it where ``map_function`` runs its calls
        (e.g. a Dask future of the problem scattered to the workers).
    map_function : any map with the built-in ``map``'s signature that returns the results in order;
        default the built-in ``map`` (in process); ``concurrent.futures`` executors' ``map`` fits too.
        The result of a tuning run does not depend on it.
    """

    def batch(us: list[np.ndarray]) -> list[Candidate]:
        return list(map_function(evaluate_candidate, [problem] * len(us), list(us)))

    return batch


# ----------------------------------------------------------------------------- the optimiser


def population_size(evaluations: int, dimensions: int) -> int:
    """Differential-evolution population for a budget: ``max(5, min(5·dimensions, evaluations // 15))``.

    Five members per parameter while the budget allows at least 15 generations, fewer for smaller
    budgets (then the search is coarse, and says so by its evaluation count), never below SciPy's 5 (a
    budget under 5 evaluates that many members of the initial population and stops).

    Examples
    --------
    >>> population_size(5000, 27), population_size(200, 27), population_size(20, 2)
    (135, 13, 5)
    """
    if evaluations < 1:
        raise ConfigError(f"evaluations: must be ≥ 1, got {evaluations}")
    return max(MIN_POPULATION, min(POPULATION_PER_PARAMETER * dimensions, evaluations // MIN_GENERATIONS))


@dataclass(frozen=True)
class Minimum:
    """What :func:`minimise` found.

    ``x``: the best search vector; ``value``: its objective; ``history``: every evaluation in order as
    ``(search vector, value)``; ``population``, ``generations``: the differential evolution's (0: the
    initial population only); ``message``: SciPy's reason for stopping.
    """

    x: np.ndarray
    value: float
    history: tuple[tuple[np.ndarray, float], ...]
    population: int
    generations: int
    message: str

    @property
    def evaluations(self) -> int:
        """Evaluations made."""
        return len(self.history)


def _initial_population(lower: np.ndarray, upper: np.ndarray, x0: np.ndarray, size: int, seed: int) -> np.ndarray:
    """``x0`` and ``size − 1`` Latin-hypercube points in the bounds."""
    sampler = qmc.LatinHypercube(d=lower.size, rng=np.random.default_rng(seed))
    points = (
        qmc.scale(sampler.random(max(size - 1, 1)), lower, upper)[: size - 1] if size > 1 else np.zeros((0, lower.size))
    )
    return np.vstack([x0[None, :], points])


def minimise(
    evaluate_batch: Callable[[list[np.ndarray]], list[float]],
    bounds: Sequence[tuple[float, float]],
    x0: Sequence[float],
    evaluations: int,
    *,
    seed: int = 0,
    population: int | None = None,
) -> Minimum:
    """Minimise a bounded objective by differential evolution within an evaluation budget.

    Parameters
    ----------
    evaluate_batch : callable(list of vectors) -> list of float
        The objective of a whole generation (where evaluations may run in parallel).
    bounds : (lower, upper) per coordinate.
    x0 : the start, inside the bounds: the first member of the initial population, so the result is never worse.
    evaluations : the budget, ≥ 1; ``population × (generations + 1)`` of it are spent.
    seed : the random seed (the run is deterministic for a seed).
    population : members; default :func:`population_size`.

    Returns
    -------
    Minimum

    Raises
    ------
    ConfigError
        ``evaluations`` < 1, ``population`` < 5, ``x0`` outside the bounds or of the wrong length.

    Examples
    --------
    >>> f = lambda xs: [float((x[0] - 0.3) ** 2 + (x[1] + 0.2) ** 2) for x in xs]
    >>> m = minimise(f, [(-1, 1), (-1, 1)], [0.9, 0.9], 400, seed=1)
    >>> bool(abs(m.x[0] - 0.3) < 0.01 and abs(m.x[1] + 0.2) < 0.01), m.evaluations
    (True, 400)
    """
    lower, upper = (np.array([b[i] for b in bounds], dtype=float) for i in (0, 1))
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != lower.shape or not np.all((lower <= x0) & (x0 <= upper)):
        raise ConfigError("x0: must lie inside the bounds, one value per coordinate")
    if not (isinstance(evaluations, (int, np.integer)) and evaluations >= 1):
        raise ConfigError(f"evaluations: must be ≥ 1, got {evaluations!r}")
    size = population_size(int(evaluations), lower.size) if population is None else int(population)
    if size < MIN_POPULATION:
        raise ConfigError(f"population: must be ≥ {MIN_POPULATION}, got {size}")
    history: list[tuple[np.ndarray, float]] = []

    snap = 1e-12 * (upper - lower)  # SciPy scales the population to [0, 1] and back: x0 returns off by round-off

    def batch(xs: Sequence[np.ndarray]) -> list[float]:
        xs = [x0.copy() if np.all(np.abs(x - x0) <= snap) else np.array(x, dtype=float) for x in xs]
        values = [float(v) for v in evaluate_batch(xs)]
        history.extend(zip(xs, values))
        return values

    if evaluations < size:  # too small a budget for one generation: the start and a few samples
        batch(list(_initial_population(lower, upper, x0, int(evaluations), seed)))
        best = min(range(len(history)), key=lambda i: history[i][1])
        return Minimum(
            history[best][0], history[best][1], tuple(history), int(evaluations), 0, "budget below one population"
        )
    generations = int(evaluations) // size - 1

    def not_called(x: np.ndarray) -> float:  # differential_evolution evaluates only through `workers`
        raise RuntimeError("minimise: the objective is evaluated in batches through evaluate_batch")

    result = optimize.differential_evolution(
        not_called,
        list(zip(lower, upper)),
        maxiter=generations,
        init=_initial_population(lower, upper, x0, size, seed),
        rng=np.random.default_rng(seed),
        tol=0.0,
        atol=0.0,
        polish=False,  # a gradient polish is no use on a non-smooth objective, and would spend off-budget
        updating="deferred",  # one generation per batch: parallel, and the same result for any worker count
        workers=lambda func, xs: batch(list(xs)),
    )
    best = min(range(len(history)), key=lambda i: history[i][1])
    return Minimum(history[best][0], history[best][1], tuple(history), size, generations, str(result.message))
