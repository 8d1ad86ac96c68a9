"""Tuning a cueing algorithm to a rig, end to end: flights in, ``tuned.toml``, ``summary.json`` and a report out.

::

    training flights ─┐                        ┌─ tuned.toml    (loadable: --cueing DIR/tuned.toml)
    rig, start model ─┼─ differential evolution ┼─ summary.json  (scores before/after, parameters, optimiser)
    validation flights┘  (cueing.tuning)        ├─ history.csv   (every evaluation)
                                                └─ convergence.png, report.html

:func:`run_tune` loads the rig and every flight once, scores the start description on the training
and validation flights (the cue score of a cue run's summary, :func:`motionbase.cueing.pipeline.cue_summary`),
searches the algorithm's parameter space (:mod:`motionbase.cueing.tuning`) for the lowest mean training
score without an actuator-limit violation, scores the result the same way, and writes the run.
The report's content is :mod:`motionbase.experiments.tune_report` (run kind ``tune``).

Where the candidates run (:func:`candidate_evaluator`): each differential-evolution generation is one
``client.map`` over its search vectors on a Dask cluster (:func:`motionbase.sweep.cluster.open_client`:
a local cluster of ``workers`` processes, or a running scheduler at ``scheduler``), the
:class:`~motionbase.cueing.tuning.TuningProblem` (the flights' arrays) scattered to every worker once.
With one local worker and no scheduler the candidates run in this process, without a cluster: starting
one costs seconds and buys nothing for one worker.  The result is the same wherever they run (a
generation's candidates are independent and gathered in order); ``summary.json`` records where
(``"cluster"``).
"""

from __future__ import annotations

import csv
import io
import math
import shlex
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from motionbase.cueing import algorithm
from motionbase.cueing.pipeline import cue_summary, run_cue
from motionbase.cueing.tuning import (
    BatchEvaluator,
    Candidate,
    Minimum,
    ParameterSpace,
    ScoredFlight,
    TuningProblem,
    batch_evaluator,
    minimise,
    parameter_space,
    prepare_flight,
    toml_text,
)
from motionbase.errors import ConfigError
from motionbase.io import SUMMARY_FILE, run_directory, write_json, write_text
from motionbase.platform.loader import load_stewart_rig
from motionbase.platform.rig import StewartRig
from motionbase.sweep.cluster import check_cluster_arguments, default_workers, open_client
from motionbase.vehicle import load_vehicle_motion

__all__ = [
    "DEFAULT_TRAINING",
    "TUNED_FILE",
    "candidate_evaluator",
    "check_tune_arguments",
    "convergence_figure",
    "run_tune",
    "tune_command",
]

#: Training flights when none are given.
DEFAULT_TRAINING = ("jsbsim:b737-takeoff", "jsbsim:b737-turns")
#: The tuned description in a run directory.
TUNED_FILE = "tuned.toml"
HISTORY_FILE = "history.csv"
CONVERGENCE_FIGURE = "convergence.png"
OPTIMISER = "scipy.optimize.differential_evolution (best1bin, mutation 0.5-1 dithered, recombination 0.7, no polish)"
OBJECTIVE = (
    "mean cue score over the training flights (cue_quality score: 0 perfect, 1 = motionless simulator); "
    "a candidate violating any actuator limit scores 1000 + violations + relative excess, below every "
    "violation-free candidate"
)

Progress = Callable[[str, float], None]


# ----------------------------------------------------------------------------- arguments


def check_tune_arguments(
    vehicles: Sequence[str],
    validate: Sequence[str],
    evaluations: int,
    seed: int,
    workers: int | None,
    margin: float = 0.0,
    scheduler: str | None = None,
) -> int:
    """Check the arguments of :func:`run_tune` that need no file; return the local worker count.

    The count is ``workers``, by default the CPUs this process may use
    (:func:`~motionbase.sweep.cluster.default_workers`); 0 with a ``scheduler`` (its workers are its own).

    Raises
    ------
    ConfigError
        Naming the parameter: no training flight, a flight both trained and validated on, ``evaluations`` < 1,
        a negative ``seed``, ``workers`` < 1, ``margin`` outside [0, 0.5), a ``scheduler`` that is no
        address, or ``workers`` given with a ``scheduler``.
    """
    if not (isinstance(margin, (int, float)) and 0.0 <= margin < 0.5):
        raise ConfigError(f"margin: must be in [0, 0.5), got {margin!r}")
    if not vehicles:
        raise ConfigError("vehicles: give at least one training flight")
    both = sorted(set(vehicles) & set(validate))
    if both:
        raise ConfigError(f"validate: {both[0]} is a training flight too; validate on flights not trained on")
    if not _is_int(evaluations) or evaluations < 1:
        raise ConfigError(f"evaluations: must be ≥ 1, got {evaluations!r}")
    if not _is_int(seed) or seed < 0:
        raise ConfigError(f"seed: must be an integer ≥ 0, got {seed!r}")
    if scheduler is not None:
        check_cluster_arguments(scheduler, workers)
        return 0
    count = default_workers() if workers is None else workers
    if not _is_int(count) or count < 1:
        raise ConfigError(f"workers: must be ≥ 1, got {workers!r}")
    return int(count)


@contextmanager
def candidate_evaluator(
    problem: TuningProblem, workers: int = 1, scheduler: str | None = None, *, timeout_s: float = 10.0
) -> Iterator[tuple[BatchEvaluator, dict]]:
    """Where the candidates of ``problem`` are evaluated: ``(batch evaluator, record of where)``.

    With ``scheduler``: that Dask scheduler's workers; else with ``workers`` > 1 a local Dask cluster of
    that many processes (:func:`~motionbase.sweep.cluster.open_client`); else this process, no cluster.
    On a cluster the problem is scattered to every worker once and each batch is one ``client.map``
    over the vectors, gathered in order.  The record: ``{"where": "in-process" | "local" | "scheduler",
    "scheduler": address or None, "workers": count}``.

    Raises
    ------
    ConfigError
        A bad ``workers`` or ``scheduler``, no scheduler answering, or one with no worker within ``timeout_s``.
    """
    if scheduler is None and workers == 1:
        yield batch_evaluator(problem), {"where": "in-process", "scheduler": None, "workers": 1}
        return
    with open_client(scheduler, None if scheduler is not None else workers, timeout_s=timeout_s) as client:
        try:
            client.wait_for_workers(1, timeout=timeout_s)
        except TimeoutError:
            raise ConfigError(f"scheduler: {scheduler} has no worker (waited {timeout_s:g} s)") from None
        [remote] = client.scatter([problem], broadcast=True, hash=False)

        def dask_map(function: Callable, *iterables: Sequence) -> list:
            return client.gather(client.map(function, *iterables, pure=False))

        where = {
            "where": "local" if scheduler is None else "scheduler",
            "scheduler": client.scheduler.address,
            "workers": len(client.nthreads()),
        }
        yield batch_evaluator(remote, dask_map), where


def _is_int(value: object) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def tune_command(
    cueing: str,
    rig: str,
    vehicles: Sequence[str],
    validate: Sequence[str],
    evaluations: int,
    seed: int,
    out_dir: str | Path,
    duration_s: float | None = None,
    tuned_name: str | None = None,
    margin: float = 0.0,
) -> str:
    """The ``motionbase tune`` command line that makes this run (workers left out: they do not change the result)."""
    words = ["motionbase", "tune", "--cueing", cueing, "--rig", rig]
    for v in vehicles:
        words += ["--vehicle", v]
    for v in validate:
        words += ["--validate", v]
    words += ["--evaluations", str(evaluations), "--seed", str(seed)]
    if duration_s is not None:
        words += ["--duration", f"{duration_s:g}"]
    if margin:
        words += ["--margin", f"{margin:g}"]
    if tuned_name is not None:
        words += ["--name", tuned_name]
    words += ["--out", str(out_dir)]
    return shlex.join(words)


# ----------------------------------------------------------------------------- flights and scores


def _load_flights(
    names: Sequence[str], parameter: str, rate_hz: float, duration_s: float | None, progress: Progress, done: list[int]
) -> list[ScoredFlight]:
    flights = []
    for name in names:
        progress(f"flight {name}", done[0] / max(done[1], 1))
        try:
            motion = load_vehicle_motion(name, rate_hz, duration_s)
        except ConfigError as err:
            text = str(err)
            if text.startswith(("vehicle:", "duration_s:", "sample_rate_hz:")):
                raise
            raise ConfigError(f"{parameter}: {name}: {text}") from None
        flights.append(prepare_flight(name, motion))
        done[0] += 1
    return flights


def _flight_result(model: Any, rig: StewartRig, flight: ScoredFlight) -> dict:
    """The cue run's summary figures of one flight: score, violations, peak use of each limit."""
    summary = cue_summary(run_cue(flight.motion, rig, model), flight.name)
    return {
        "flight": flight.name,
        "score": summary["cue_quality"]["score"],
        "violations": len(summary["violations"]),
        "peak_stroke_use_pct": max(summary["peak_stroke_use_pct"]),
        "peak_velocity_use_pct": max(summary["peak_velocity_use_pct"]),
        "peak_acceleration_use_pct": max(summary["peak_acceleration_use_pct"]),
        "duration_s": summary["duration_s"],
    }


def _compare(start: Any, tuned: Any, rig: StewartRig, flights: Sequence[ScoredFlight]) -> list[dict]:
    rows = []
    for flight in flights:
        before, after = _flight_result(start, rig, flight), _flight_result(tuned, rig, flight)
        rows.append(
            {
                "flight": flight.name,
                "duration_s": before["duration_s"],
                "before": {k: v for k, v in before.items() if k not in ("flight", "duration_s")},
                "after": {k: v for k, v in after.items() if k not in ("flight", "duration_s")},
            }
        )
    return rows


def _mean(rows: Sequence[dict], when: str) -> float | None:
    scores = [r[when]["score"] for r in rows]
    return float(np.mean(scores)) if scores else None


# ----------------------------------------------------------------------------- files


def _history_csv(space: ParameterSpace, history: Sequence[tuple[np.ndarray, Candidate]]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(
        ["evaluation", "objective", "best_objective", "mean_score", "violations", "exceedances", "error", *space.names]
    )
    best = math.inf
    for i, (u, c) in enumerate(history, start=1):
        best = min(best, c.objective)
        mean = float(np.mean(c.scores)) if c.scores else ""
        writer.writerow(
            [
                i,
                repr(c.objective),
                repr(best),
                repr(mean) if mean != "" else "",
                sum(c.violations),
                c.exceedances,
                c.error,
            ]
            + [repr(float(v)) for v in space.from_search(u)]
        )
    return buf.getvalue()


def convergence_figure(objectives: Sequence[float], start: float, title: str = "") -> Any:
    """Best objective so far against the evaluation number, each evaluation as a dot, the start dashed.

    Evaluations that violated a limit or failed (objective ≥ 1000) are counted in the legend, not drawn.
    """
    from motionbase.report.figures import new_figure

    y = np.asarray(objectives, dtype=float)
    n = np.arange(1, y.size + 1)
    best = np.minimum.accumulate(y) if y.size else y
    feasible = y < 1000.0
    fig = new_figure((7.0, 3.6))
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(n[feasible], y[feasible], ".", color="0.7", ms=2.5, label="evaluation")
    ax.plot(n, best, color="tab:blue", lw=1.5, label="best so far")
    if start < 1000.0:
        ax.axhline(start, color="0.3", ls="--", lw=1.0, label=f"start {start:.3f}")
    top = max([v for v in (start, *(y[feasible][:1])) if v < 1000.0] or [1.0])
    ax.set_ylim(0.0, 1.1 * max(top, float(best[-1]) if best.size and best[-1] < 1000 else top))
    ax.set_xlabel("evaluation")
    ax.set_ylabel("mean training score")
    infeasible = int((~feasible).sum())
    ax.set_title(title + (f"  ({infeasible} evaluations violated a limit or failed)" if infeasible else ""), fontsize=9)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def _header(
    name: str,
    algorithm_name: str,
    start_spec: str,
    rig: StewartRig,
    command: str,
    seed: int,
    minimum: Minimum,
    evaluations: int,
    training: Sequence[dict],
    validation: Sequence[dict],
    duration_s: float | None,
    margin: float = 0.0,
) -> list[str]:
    lines = [
        f"{name}: {algorithm_name} cueing tuned for rig {rig.name} by `motionbase tune`.",
        f"command: {command}",
        f"start: {start_spec}; rig: {rig.name}; seed: {seed}; "
        + ("full flights" if duration_s is None else f"first {duration_s:g} s of each flight"),
        f"optimiser: {OPTIMISER}, population {minimum.population}, {minimum.generations} generations: "
        f"{minimum.evaluations} evaluations (budget {evaluations})",
        "objective: mean cue score over the training flights (0 perfect, 1 = motionless simulator); "
        "an actuator-limit violation ranks below every violation-free candidate"
        + (f" (and so does a peak use above {100 * (1 - margin):g} % of a limit)" if margin else ""),
    ]
    for title, rows in (("training", training), ("validation", validation)):
        if not rows:
            continue
        lines.append(f"{title} flights: score before -> after (limit violations before -> after):")
        for r in rows:
            b, a = r["before"], r["after"]
            lines.append(
                f"  {r['flight']}: {b['score']:.4f} -> {a['score']:.4f} ({b['violations']} -> {a['violations']})"
            )
        lines.append(f"  mean: {_mean(rows, 'before'):.4f} -> {_mean(rows, 'after'):.4f}")
    return lines


# ----------------------------------------------------------------------------- the run


def run_tune(
    out_dir: str | Path = "motionbase-tune",
    *,
    cueing: str = "classical",
    rig: str = "electric-6dof",
    vehicles: Sequence[str] = DEFAULT_TRAINING,
    validate: Sequence[str] = (),
    evaluations: int = 2000,
    seed: int = 0,
    workers: int | None = None,
    scheduler: str | None = None,
    duration_s: float | None = None,
    sample_rate_hz: float = 100.0,
    tuned_name: str | None = None,
    population: int | None = None,
    margin: float = 0.0,
    progress: Progress | None = None,
    report: bool = True,
    force: bool = False,
) -> dict:
    """Tune a cueing description to a rig on training flights; write the run; return its summary.

    Parameters
    ----------
    out_dir : the run directory (``tuned.toml``, ``summary.json``, ``history.csv``, ``convergence.png``, report).
    cueing : the start, ``ALGO[:PRESET]`` or ``FILE.toml`` (:func:`~motionbase.cueing.algorithm.load_cueing`);
        ``ALGO`` alone starts from its default preset.
    rig : a Stewart rig preset or TOML file.
    vehicles : training flights (``jsbsim:SCENARIO``, ``jsbsim:scripts/X.xml`` or logs).
    validate : flights scored before and after, not trained on.
    evaluations : the evaluation budget (≥ 1); whole generations of it are spent.
    seed : the optimiser's seed; the run is deterministic for a seed, whatever the worker count.
    workers : worker processes of the local Dask cluster that evaluates the candidates; default the CPUs
        this process may use; 1 evaluates them in this process (:func:`candidate_evaluator`).
    scheduler : the address of a running Dask scheduler (``tcp://HOST:PORT``) whose workers evaluate
        the candidates instead; not with ``workers``.
    duration_s : shorten every flight to this many seconds.
    sample_rate_hz : sample rate of JSBSim flights.
    tuned_name : the tuned description's name; default ``tuned-<rig>``.
    population : the differential evolution's population; default from the budget
        (:func:`~motionbase.cueing.tuning.population_size`).
    margin : the fraction of each actuator limit (stroke, speed, acceleration) a candidate must leave
        free to count as violation-free (0: the limits themselves; :func:`~motionbase.cueing.tuning.limit_excess`).
    progress : optional ``progress(stage, fraction)``.
    report : write ``report.html``.
    force : replace an existing run in ``out_dir`` (:func:`motionbase.io.run_directory`; else it is refused).

    Returns
    -------
    dict
        The summary written to ``summary.json``.

    Raises
    ------
    ConfigError
        A bad argument (naming its parameter), an unknown rig, algorithm, preset or flight.
    DataError
        A flight that never leaves rest.
    """
    started = time.perf_counter()
    report_progress: Progress = progress or (lambda stage, fraction: None)
    vehicles, validate = list(vehicles), list(validate)
    count = check_tune_arguments(vehicles, validate, evaluations, seed, workers, margin, scheduler)
    start = algorithm.load_cueing(cueing)
    algorithm_name = algorithm.algorithm_of(start).name
    space = parameter_space(algorithm_name)
    try:
        r = load_stewart_rig(rig)
    except ConfigError as err:
        raise ConfigError(str(err) if str(err).startswith("rig:") else f"rig: {err}") from None
    _check_rig_of_model(start, r)
    name = tuned_name if tuned_name is not None else f"tuned-{r.name}"
    if not name.strip():
        raise ConfigError("tuned_name: must not be empty")
    x0 = space.vector(start)  # a start the space cannot represent fails here, before the directory is made
    clipped = space.outside(x0)
    x0 = space.clip(x0)
    with run_directory(out_dir, force=force) as out:
        done = [0, len(vehicles) + len(validate)]
        training = _load_flights(vehicles, "vehicles", sample_rate_hz, duration_s, report_progress, done)
        validation = _load_flights(validate, "validate", sample_rate_hz, duration_s, report_progress, done)
        timings = {"flights": round(time.perf_counter() - started, 3)}

        report_progress("optimising", 0.0)
        u0 = space.to_search(x0)
        problem = TuningProblem(algorithm_name, start, r, tuple(training), margin, None if clipped else tuple(u0))
        history: list[tuple[np.ndarray, Candidate]] = []
        t0 = time.perf_counter()
        with candidate_evaluator(problem, count, scheduler) as (evaluate_batch, cluster):
            timings["cluster_start"] = round(time.perf_counter() - t0, 3)  # 0 in process; seconds for a local cluster

            def batch(us: list[np.ndarray]) -> list[float]:
                candidates = evaluate_batch(us)
                history.extend(zip(us, candidates))
                best = min(c.objective for _, c in history)
                report_progress(
                    f"optimising: {len(history)}/{evaluations} evaluations, best {best:.4f}", len(history) / evaluations
                )
                return [c.objective for c in candidates]

            minimum = minimise(batch, space.search_bounds, u0, evaluations, seed=seed, population=population)
        timings["optimisation"] = round(time.perf_counter() - t0, 3)

        report_progress("scoring the start and the tuned description", 1.0)
        x_best = space.from_search(minimum.x)
        command = tune_command(
            cueing, rig, vehicles, validate, evaluations, seed, out_dir, duration_s, tuned_name, margin
        )
        named = replace(
            start,
            name=name,
            description=f"{algorithm_name} cueing tuned for {r.name} by motionbase tune on {', '.join(vehicles)} "
            f"(start {start.name}, seed {seed}, {minimum.evaluations} evaluations)",
            source=f"motionbase tune: {command}",
        )
        tuned = space.model(named, x_best)
        train_rows, valid_rows = _compare(start, tuned, r, training), _compare(start, tuned, r, validation)

        report_progress("writing", 1.0)
        header = _header(
            name,
            algorithm_name,
            f"{cueing} ({start.name})",
            r,
            command,
            seed,
            minimum,
            evaluations,
            train_rows,
            valid_rows,
            duration_s,
            margin,
        )
        tuned_path = write_text(out / TUNED_FILE, toml_text(space.document(named, x_best), header))
        algorithm.load_cueing(str(tuned_path))  # the file must read back (a failure here is a bug, not the user's)
        write_text(out / HISTORY_FILE, _history_csv(space, history))
        from motionbase.report.figures import save

        start_objective = history[0][1].objective
        save(
            convergence_figure([c.objective for _, c in history], start_objective, f"{algorithm_name} on {r.name}"),
            out / CONVERGENCE_FIGURE,
        )
        summary = {
            "kind": "tune",
            "algorithm": algorithm_name,
            "start": {"cueing": cueing, "name": start.name, "parameters": algorithm.parameters(start)},
            "tuned": {"name": name, "file": TUNED_FILE, "parameters": algorithm.parameters(tuned)},
            "rig": r.name,
            "command": command,
            "training": train_rows,
            "validation": valid_rows,
            "training_mean_score": {"before": _mean(train_rows, "before"), "after": _mean(train_rows, "after")},
            "validation_mean_score": {"before": _mean(valid_rows, "before"), "after": _mean(valid_rows, "after")},
            "parameters": [
                {
                    "name": p.name,
                    "unit": p.unit,
                    "lower": p.lower,
                    "upper": p.upper,
                    "log": p.log,
                    "start": float(s),
                    "tuned": float(t),
                }
                for p, s, t in zip(space.parameters, x0, x_best)
            ],
            "start_outside_bounds": clipped,
            "margin": margin,
            "objective": {"definition": OBJECTIVE, "start": start_objective, "tuned": minimum.value},
            "optimiser": {
                "method": OPTIMISER,
                "population": minimum.population,
                "generations": minimum.generations,
                "evaluations_budget": evaluations,
                "evaluations": minimum.evaluations,
                "failed_evaluations": sum(1 for _, c in history if c.error),
                "violating_evaluations": sum(1 for _, c in history if c.exceedances and not c.error),
                "seed": seed,
                "message": minimum.message,
            },
            "workers": cluster["workers"],
            "cluster": cluster,
            "duration_s": duration_s,
            "sample_rate_hz": sample_rate_hz,
            "figures": [CONVERGENCE_FIGURE],
            "files": [TUNED_FILE, SUMMARY_FILE, HISTORY_FILE, CONVERGENCE_FIGURE],
        }
        timings["total"] = round(time.perf_counter() - started, 3)
        summary["run_time_s"] = timings
        write_json(out / SUMMARY_FILE, summary)
        if report:
            report_progress("report", 1.0)
            from motionbase.report.build import build_report

            build_report(out, rig=r)
            summary["files"].append("report.html")
            summary["run_time_s"]["total"] = round(time.perf_counter() - started, 3)
            write_json(out / SUMMARY_FILE, summary)
        return summary


def _check_rig_of_model(model: Any, rig: StewartRig) -> None:
    """A description that names the rig it constrains (MPC) must name the rig it is tuned on."""
    own = getattr(model, "rig", None)
    if isinstance(own, str) and load_stewart_rig(own).name != rig.name:
        raise ConfigError(
            f"cueing: {model.name!r} constrains rig {own!r}, not {rig.name!r}; "
            f"start from a description made for {rig.name}"
        )
