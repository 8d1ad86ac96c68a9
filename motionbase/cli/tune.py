"""``motionbase tune``: search a cueing algorithm's parameters for a rig (registered on :data:`app`)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.table import Column, Table

from motionbase.cli.app import (
    ForceOption,
    NoReportOption,
    RigOption,
    _and_report,
    _check_run_out,
    _fmt_or_dash,
    _Progress,
    _user_errors,
    app,
    console,
)

# The library names the scheduler's address `scheduler` (motionbase.sweep.cluster); the option is --scheduler.


@app.command("tune")
@_user_errors
def tune_command(
    cueing: Annotated[
        str,
        typer.Option(
            "--cueing",
            help="The algorithm to tune and where to start: ALGO (its default preset), ALGO:PRESET or FILE.toml. "
            "ALGO: classical, optimal or mpc (an MPC run takes seconds: keep its --evaluations small).",
        ),
    ] = "classical",
    rig: RigOption = "electric-6dof",
    vehicle: Annotated[
        Optional[list[str]],
        typer.Option(
            "--vehicle",
            help="A training flight (repeat the option): jsbsim:SCENARIO, jsbsim:scripts/X.xml or a log. "
            "Default jsbsim:b737-takeoff and jsbsim:b737-turns.",
        ),
    ] = None,
    validate: Annotated[
        Optional[list[str]],
        typer.Option("--validate", help="A validation flight, scored before and after but not tuned on (repeat)."),
    ] = None,
    evaluations: Annotated[
        int, typer.Option("--evaluations", help="Evaluation budget (whole generations of it are spent).")
    ] = 2000,
    seed: Annotated[int, typer.Option("--seed", help="Optimiser seed (the result is the same for any --workers).")] = 0,
    workers: Annotated[
        Optional[int],
        typer.Option(
            "--workers",
            help="Worker processes of the local Dask cluster that evaluates the candidates (default: the CPUs; "
            "1: in this process, no cluster).",
        ),
    ] = None,
    scheduler: Annotated[
        Optional[str],
        typer.Option(
            "--scheduler",
            help="Evaluate on a running Dask cluster: its scheduler's address, tcp://HOST:PORT (not with --workers).",
        ),
    ] = None,
    duration: Annotated[
        Optional[float], typer.Option("--duration", help="Use only the first this many seconds of each flight.")
    ] = None,
    rate: Annotated[float, typer.Option("--rate", help="Sample rate for JSBSim flights, Hz (1 to 1000).")] = 100.0,
    margin: Annotated[
        float,
        typer.Option(
            "--margin",
            help="Fraction of each actuator limit (stroke, speed, acceleration) a candidate must leave free "
            "(0: the limits themselves).",
        ),
    ] = 0.0,
    name: Annotated[
        Optional[str], typer.Option("--name", help="Name of the tuned description (default tuned-RIG).")
    ] = None,
    out: Annotated[str, typer.Option("--out", help="Output directory.")] = "motionbase-tune",
    no_report: NoReportOption = False,
    force: ForceOption = False,
) -> None:
    """Tune a cueing algorithm to a rig: lowest mean cue score on the training flights, no actuator-limit
    violation (scipy differential evolution, each generation evaluated in parallel on a Dask cluster). Writes
    tuned.toml, summary.json, history.csv, convergence.png and a report."""
    from motionbase.cueing.algorithm import load_cueing
    from motionbase.experiments.tune import DEFAULT_TRAINING, TUNED_FILE, check_tune_arguments, run_tune

    vehicles = list(vehicle) if vehicle else list(DEFAULT_TRAINING)
    check_tune_arguments(vehicles, validate or [], evaluations, seed, workers, margin, scheduler)
    load_cueing(cueing)  # a bad --cueing fails before the directory is made
    _check_run_out(out, force)
    started = time.perf_counter()
    with _Progress("tune") as bar:
        summary = run_tune(
            out,
            cueing=cueing,
            rig=rig,
            vehicles=vehicles,
            validate=validate or [],
            evaluations=evaluations,
            seed=seed,
            workers=workers,
            scheduler=scheduler,
            duration_s=duration,
            sample_rate_hz=rate,
            tuned_name=name,
            margin=margin,
            progress=bar.update,
            report=not no_report,
            force=force,
        )
    _print_tune_summary(summary, Path(out) / TUNED_FILE, time.perf_counter() - started, no_report)


def _where(summary: dict) -> str:
    """Where the candidates ran, in words."""
    cluster = summary.get("cluster") or {}
    n = summary["workers"]
    if cluster.get("where") == "scheduler":
        return f"{n} worker(s) of the Dask scheduler at {cluster['scheduler']}"
    if cluster.get("where") == "local":
        return f"a local Dask cluster of {n} worker(s)"
    return "1 worker (in process)"


def _print_tune_summary(summary: dict, tuned: Path, elapsed: float, no_report: bool) -> None:
    opt = summary["optimiser"]
    console.print(
        f"[bold]{summary['algorithm']}[/bold] cueing on [bold]{summary['rig']}[/bold], "
        f"from {summary['start']['cueing']}: "
        f"{opt['evaluations']} evaluations (budget {opt['evaluations_budget']}; population {opt['population']}, "
        f"{opt['generations']} generations) on {_where(summary)}, seed {opt['seed']}",
        highlight=False,
    )
    table = Table(Column("flight", overflow="fold"), "role", "score before", "score after", "violations before → after")
    for role in ("training", "validation"):
        for row in summary[role]:
            b, a = row["before"], row["after"]
            table.add_row(
                row["flight"],
                role,
                _fmt_or_dash(b["score"], ".4f"),
                _fmt_or_dash(a["score"], ".4f"),
                f"{b['violations']} → {a['violations']}",
            )
        mean = summary[f"{role}_mean_score"]
        if mean["before"] is not None:
            table.add_row(
                f"[bold]mean ({role})[/bold]", "", f"{mean['before']:.4f}", f"{mean['after']:.4f}", "", end_section=True
            )
    console.print(table)
    if summary["start_outside_bounds"]:
        console.print(
            "warning: the start's " + ", ".join(summary["start_outside_bounds"]) + " lay outside the search bounds "
            "and were clipped; the tuned result is compared with the real start above",
            highlight=False,
        )
    console.print(f"tuned description: {tuned}  (use it as --cueing {tuned})", highlight=False)
    console.print(
        f"wrote {tuned.parent}/tuned.toml, summary.json, history.csv, convergence.png{_and_report(no_report)} "
        f"in {elapsed:.1f} s",
        highlight=False,
    )
