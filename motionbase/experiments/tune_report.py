"""Report content of a tuning run, registered as run kind ``tune``.

A run of :func:`motionbase.experiments.tune.run_tune` holds ``summary.json`` (``training`` and
``validation``: per flight the score, violations and peak limit use before and after; ``parameters``:
each searched parameter's bounds, start and tuned value; ``optimiser``, ``objective``, ``command``),
``history.csv``, ``tuned.toml`` and the convergence figure named in ``figures``.  Its report has no 3D
view (a tuning run is many cue runs): the convergence plot, the before/after score table per flight,
the parameter table start against tuned, and the run's configuration.

This module reads the run's files only; it does not import the runner (which calls
:func:`motionbase.report.build.build_report`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from motionbase.errors import DataError
from motionbase.report.content import Cell, ReportContent, RigArgument, Table, register_run_kind
from motionbase.report.tables import kv_table, need, num, read_pictures, read_summary, short, version_text

__all__ = ["tune_content"]


def tune_content(run_dir: Path, rig: RigArgument = None) -> ReportContent:
    """A run of :func:`motionbase.experiments.tune.run_tune` as report content (no 3D view).

    ``rig`` is ignored: the run names its rig, and no single motion of it is shown.

    Raises
    ------
    DataError
        A missing or malformed summary field (naming it).
    """
    run_dir = Path(run_dir)
    summary = read_summary(run_dir)
    training = need(summary, "training", list, run_dir)
    validation = summary.get("validation") if isinstance(summary.get("validation"), list) else []
    parameters = need(summary, "parameters", list, run_dir)
    for row in training + validation:
        if not (isinstance(row, dict) and isinstance(row.get("before"), dict) and isinstance(row.get("after"), dict)):
            raise DataError(f"{run_dir}/summary.json: training, validation: each flight needs 'before' and 'after'")
    pictures, missing = read_pictures(run_dir, summary.get("figures", []))
    return ReportContent(
        kind="tune",
        title=f"tuning — {summary.get('algorithm', '?')} cueing on {summary.get('rig', '?')}",
        t=np.zeros(0),
        motion=None,
        panels=(),
        tables=(_score_table(training, validation), _parameter_table(parameters)),
        config=tuple(_config(run_dir, summary, missing)),
        headline=tuple(_headline(summary, training, validation)),
        source_dir=str(run_dir),
        figures=pictures,
    )


def _mean(rows: list[dict], when: str) -> float | None:
    scores = [r[when].get("score") for r in rows]
    return float(np.mean(scores)) if scores and all(isinstance(s, (int, float)) for s in scores) else None


def _headline(summary: dict, training: list[dict], validation: list[dict]) -> list[tuple[str, str, str]]:
    out = []
    for title, rows in (("training score", training), ("validation score", validation)):
        before, after = _mean(rows, "before"), _mean(rows, "after")
        if before is not None and after is not None:
            out.append((title, f"{before:.3f} → {after:.3f}", "ok" if after < before else "bad"))
    violations = sum(int(r["after"].get("violations", 0)) for r in training + validation)
    out.append(("tuned: limit violations", str(violations), "ok" if violations == 0 else "bad"))
    opt = summary.get("optimiser") if isinstance(summary.get("optimiser"), dict) else {}
    if opt:
        out.append(("evaluations", f"{opt.get('evaluations', '–')} of {opt.get('evaluations_budget', '–')}", ""))
    return out


def _score_table(training: list[dict], validation: list[dict]) -> Table:
    rows = []
    for role, flights in (("training", training), ("validation", validation)):
        for r in flights:
            b, a = r["before"], r["after"]
            change = a.get("score") - b.get("score") if _both_numbers(a.get("score"), b.get("score")) else None
            rows.append(
                (
                    role,
                    str(r.get("flight", "?")),
                    num(b.get("score"), ".4f"),
                    Cell(num(a.get("score"), ".4f"), None),
                    Cell(num(change, "+.4f"), 0.0 if change is not None and change < 0 else None),
                    f"{b.get('violations', '–')} → {a.get('violations', '–')}",
                    *(_use(b, a, f"peak_{what}_use_pct") for what in ("stroke", "velocity", "acceleration")),
                )
            )
    return Table(
        "Cue score per flight, start → tuned",
        (
            "role",
            "flight",
            "score, start",
            "score, tuned",
            "change",
            "limit violations",
            "peak stroke use (%)",
            "peak velocity use (%)",
            "peak acceleration use (%)",
        ),
        tuple(rows),
        "The cue score of each flight's cue run (0 perfect, 1 = a motionless simulator). Training flights were "
        "tuned on; validation flights were not.",
    )


def _use(before: dict, after: dict, key: str) -> str:
    return f"{num(before.get(key), '.0f')} → {num(after.get(key), '.0f')}"


def _both_numbers(*values: object) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _parameter_table(parameters: list[dict]) -> Table:
    rows = []
    for p in parameters:
        if not isinstance(p, dict):
            continue
        lower, upper, tuned = p.get("lower"), p.get("upper"), p.get("tuned")
        at_bound = _both_numbers(lower, upper, tuned) and (
            abs(tuned - lower) <= 1e-3 * (upper - lower) or abs(tuned - upper) <= 1e-3 * (upper - lower)
        )
        rows.append(
            (
                str(p.get("name", "?")),
                str(p.get("unit", "")) or "–",
                f"{num(lower, '.4g')} … {num(upper, '.4g')}" + (" (log)" if p.get("log") else ""),
                num(p.get("start"), ".4g"),
                Cell(num(tuned, ".4g") + (" (at a bound)" if at_bound else ""), 1.0 if at_bound else None),
            )
        )
    return Table(
        "Parameters, start → tuned",
        ("parameter", "unit", "search bounds", "start", "tuned"),
        tuple(rows),
        "Every searched parameter; the others are the start's. A tuned value at a bound is marked.",
    )


def _config(run_dir: Path, summary: dict, missing: list[str]) -> list[Table]:
    opt = summary.get("optimiser") if isinstance(summary.get("optimiser"), dict) else {}
    objective = summary.get("objective") if isinstance(summary.get("objective"), dict) else {}
    start = summary.get("start") if isinstance(summary.get("start"), dict) else {}
    tuned = summary.get("tuned") if isinstance(summary.get("tuned"), dict) else {}
    run = [
        ("kind", "tuning run"),
        ("directory", str(run_dir.resolve())),
        ("command", Cell(str(summary.get("command", "–")), wrap=True)),
        ("algorithm", str(summary.get("algorithm", "–"))),
        ("start", f"{start.get('cueing', '–')} ({start.get('name', '–')})"),
        ("tuned description", f"{tuned.get('file', '–')} ({tuned.get('name', '–')})"),
        ("rig", str(summary.get("rig", "–"))),
        ("optimiser", Cell(str(opt.get("method", "–")), wrap=True)),
        ("population × generations", f"{opt.get('population', '–')} × ({opt.get('generations', '–')} + 1)"),
        ("evaluations", f"{opt.get('evaluations', '–')} (budget {opt.get('evaluations_budget', '–')})"),
        (
            "violating / failed evaluations",
            f"{opt.get('violating_evaluations', '–')} / {opt.get('failed_evaluations', '–')}",
        ),
        ("seed", str(opt.get("seed", "–"))),
        ("workers", str(summary.get("workers", "–"))),
        ("evaluated", _where(summary.get("cluster"))),
        ("objective", Cell(str(objective.get("definition", "–")), wrap=True)),
        ("objective, start → tuned", f"{num(objective.get('start'), '.4f')} → {num(objective.get('tuned'), '.4f')}"),
        ("flight duration", "full" if summary.get("duration_s") is None else f"first {summary['duration_s']:g} s"),
        ("wall time", f"{num((summary.get('run_time_s') or {}).get('total'), '.1f')} s"),
        ("start parameters outside the bounds (clipped)", short(summary.get("start_outside_bounds") or "none")),
        ("report", version_text()),
    ]
    if missing:
        run.append(("figures not found", ", ".join(missing)))
    return [kv_table("Run", run)]


def _is_tune_run(run_dir: Path, summary: dict | None) -> bool:
    """A tuning run's summary has its parameter table and per-flight comparisons."""
    return summary is not None and {"parameters", "training", "optimiser"} <= set(summary)


register_run_kind("tune", tune_content, detect=_is_tune_run)


def _where(cluster: object) -> str:
    """Where the evaluations ran: in process, a local Dask cluster, or a scheduler's."""
    if not isinstance(cluster, dict):
        return "–"
    where = cluster.get("where", "–")
    if where == "scheduler":
        return f"on the Dask cluster at {cluster.get('scheduler', '?')}"
    if where == "local":
        return f"on a local Dask cluster of {cluster.get('workers', '?')} workers"
    return str(where)
