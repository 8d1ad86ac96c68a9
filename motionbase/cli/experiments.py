"""``motionbase experiment ...``: the papers' studies and motionbase's own (registered on :data:`experiment_app`)."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.table import Table

from motionbase.cli.app import (
    FLAG_FOR_PARAMETER,
    ForceOption,
    NoReportOption,
    RigOption,
    _and_report,
    _check_run_out,
    _fmt_or_dash,
    _Progress,
    _user_errors,
    console,
    experiment_app,
)
from motionbase.errors import ConfigError
from motionbase.hydraulic.plants import PlantKind


@experiment_app.command("hydraulic-robustness")
@_user_errors
def hydraulic_robustness_command(
    out: Annotated[str, typer.Option("--out", help="Output directory.")] = "hydraulic-robustness",
    plant: Annotated[
        PlantKind, typer.Option("--plant", help="analytic (fast) or mujoco (multibody).")
    ] = PlantKind.ANALYTIC,
    duration: Annotated[
        Optional[float], typer.Option("--duration", help="Seconds of each run (default: the trajectory's 6 s).")
    ] = None,
    cases: Annotated[
        Optional[str], typer.Option("--cases", help="Comma-separated subset of A-M (default all).")
    ] = None,
    no_report: NoReportOption = False,
    force: ForceOption = False,
) -> None:
    """Paper 002's 13-case robustness study of the model-based controller (Table 1, A-M)."""
    from motionbase.experiments.hydraulic_robustness import run_hydraulic_robustness

    plant = plant.value
    _check_run_out(out, force)
    started = time.perf_counter()
    selected = None if cases is None else [c.strip() for c in cases.split(",") if c.strip()]
    with _Progress(f"hydraulic robustness ({plant})") as bar:
        progress = bar.update
        rows = run_hydraulic_robustness(
            out, plant=plant, duration_s=duration, cases=selected, progress=progress, report=not no_report, force=force
        )
    table = Table("case", "e_p (mm)", "e_v (mm/s)", "paper e_p (mm)", "paper e_v (mm/s)")
    for row in rows:
        table.add_row(
            row["case"],
            f"{row['e_p_mm']:.3g}",
            f"{row['e_v_mm_s']:.3g}",
            f"{row['paper_e_p_mm']:g}",
            f"{row['paper_e_v_mm_s']:g}",
        )
    console.print(table)
    console.print(f"case descriptions: {out}/table.md", highlight=False)
    summary_path = Path(out) / "summary.json"
    if summary_path.exists():
        conclusions = json.loads(summary_path.read_text()).get("conclusions", {})
        held = [k for k, v in conclusions.items() if v is True]
        failed = [k for k, v in conclusions.items() if v is False]
        console.print(
            f"paper 002's conclusions holding: {len(held)}/{len(held) + len(failed)}"
            + (f"; not holding: {', '.join(failed)}" if failed else ""),
            highlight=False,
        )
    console.print(
        f"wrote {out}/table.csv, table.md, summary.json, figures{_and_report(no_report)} in "
        f"{time.perf_counter() - started:.1f} s",
        highlight=False,
    )


@experiment_app.command("hydraulic-montecarlo")
@_user_errors
def hydraulic_montecarlo_command(
    out: Annotated[str, typer.Option("--out", help="Output directory (a rerun there reuses finished runs).")] = (
        "hydraulic-montecarlo"
    ),
    variants: Annotated[
        int, typer.Option("--variants", help="Monte-Carlo draws of the machine; each runs under every controller.")
    ] = 200,
    duration: Annotated[float, typer.Option("--duration", help="Seconds of each run along eq. 53.")] = 10.0,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the draws, joint errors and sensor noise.")] = 0,
    plant: Annotated[
        PlantKind, typer.Option("--plant", help="analytic (fast) or mujoco (multibody).")
    ] = PlantKind.ANALYTIC,
    controllers: Annotated[
        str,
        typer.Option(
            "--controllers", help="Comma-separated Table 1 controllers to run every draw under (D: the reference)."
        ),
    ] = "F,D",
    scheduler: Annotated[
        Optional[str],
        typer.Option("--scheduler", help="A running Dask scheduler, tcp://HOST:PORT (default: a local cluster)."),
    ] = None,
    workers: Annotated[
        Optional[int], typer.Option("--workers", help="Worker processes of the local cluster (default: the CPUs).")
    ] = None,
    tolerance_mm: Annotated[
        float, typer.Option("--tolerance-mm", help="The e_p tolerance, mm: the fraction of runs over it is reported.")
    ] = 1.0,
    hold: Annotated[
        str,
        typer.Option(
            "--hold",
            help="Comma-separated error sources (payload, friction, valve, geometry, sensor) or parameters to hold "
            "at nominal: the machine with them corrected.",
        ),
    ] = "",
    no_report: NoReportOption = False,
    force: ForceOption = False,
) -> None:
    """Paper 002's error sources drawn together (issue 12): e_p, e_v percentiles per controller, the share over a
    tolerance, which error matters most."""
    from motionbase.experiments.hydraulic_montecarlo import run_hydraulic_montecarlo, spreads_holding

    plant = plant.value
    spreads = spreads_holding(_names(hold) or [])
    _check_run_out(out, force)
    started = time.perf_counter()
    with _Progress(f"hydraulic Monte-Carlo ({plant})") as bar:
        summary = run_hydraulic_montecarlo(
            out,
            variants=variants,
            duration_s=duration,
            seed=seed,
            plant=plant,
            controllers=_names(controllers) or [],
            scheduler=scheduler,
            workers=workers,
            tolerance_mm=tolerance_mm,
            spreads=spreads,
            progress=bar.update,
            report=not no_report,
            force=force,
        )
    tol = summary["tolerance_mm"]
    table = Table(
        "controller", "runs ok", "e_p p50/p90/p99 (mm)", "e_v p50/p90/p99 (mm/s)", f"> {tol:g} mm", "matters most"
    )
    for c in summary["controllers"]:
        p = summary["percentiles"].get(c, {})
        ep, ev = p.get("e_p_mm", {}), p.get("e_v_mm_s", {})
        over = summary["fraction_over_tolerance"].get(c)
        table.add_row(
            c,
            str(summary["runs"].get(c, {}).get("ok", 0)),
            "/".join(_fmt_or_dash(ep.get(k), ".3g") for k in ("p50", "p90", "p99")),
            "/".join(_fmt_or_dash(ev.get(k), ".3g") for k in ("p50", "p90", "p99")),
            "–" if over is None else f"{100 * over:.0f} %",
            str((summary["most_important"].get(c) or {}).get("e_p_mm") or "–"),
        )
    console.print(table)
    ref = summary["reference_controller"]
    for c, per in summary["paired"].items():
        d = per.get("e_p_mm", {})
        if d.get("p50") is not None:
            console.print(
                f"{ref} − {c}: e_p median {d['p50']:.3g} mm (p10 {_fmt_or_dash(d.get('p10'), '.3g')}, p90 "
                f"{_fmt_or_dash(d.get('p90'), '.3g')}); {c} better on {100 * d['better_fraction']:.0f} % of draws",
                highlight=False,
            )
    failed = summary.get("failed", 0)
    console.print(
        f"wrote {out}/variants.parquet, summary.json, figures{_and_report(no_report)} in "
        f"{time.perf_counter() - started:.1f} s ({summary.get('computed', '?')} runs computed, "
        f"{summary.get('reused', 0)} reused, {failed} failed)",
        highlight=False,
    )


@experiment_app.command("rotary-rig")
@_user_errors
def rotary_rig_command(
    out: Annotated[str, typer.Option("--out", help="Output directory.")] = "rotary-rig",
    quick: Annotated[bool, typer.Option("--quick", help="Shorter signals (a few seconds in all).")] = False,
    no_report: NoReportOption = False,
    force: ForceOption = False,
) -> None:
    """Paper 001's workflow on the simulated 3-DOF rig: identify, validate, tune, step/chirp, rate limits,
    manoeuvres."""
    from motionbase.experiments.rotary_rig import run_rotary_rig

    _check_run_out(out, force)
    started = time.perf_counter()
    with _Progress("rotary rig") as bar:
        progress = bar.update
        summary = run_rotary_rig(Path(out), quick=quick, progress=progress, report=not no_report, force=force)
    table = Table("axis", "fit (%)", "rise (s)", "settling (s)", "overshoot (%)", "rate + (deg/s)", "rate - (deg/s)")
    for axis in ("roll", "pitch", "yaw"):
        step, rates = summary["step"][axis], summary["rate_limits_deg_s"][axis]
        table.add_row(
            axis,
            _fmt_or_dash(summary["fit_pct"][axis], ".1f"),
            _fmt_or_dash(step["rise_s"], ".2f"),
            _fmt_or_dash(step["settling_s"], ".2f"),
            _fmt_or_dash(step["overshoot_pct"], ".2f"),
            _fmt_or_dash(rates["positive"], ".2f"),
            _fmt_or_dash(rates["negative"], ".2f"),
        )
    console.print(table)
    console.print(
        f"wrote {out}/summary.json, models, tables 1-2, manoeuvres, figures{_and_report(no_report)} in "
        f"{time.perf_counter() - started:.1f} s",
        highlight=False,
    )


# The cueing comparison's parameters in flag words (see cli.app.FLAG_FOR_PARAMETER).
FLAG_FOR_PARAMETER.update({"scenarios": "--scenarios", "algorithms": "--algorithms", "specs": "--spec"})


def _names(text: str | None) -> list[str] | None:
    """A comma-separated option as a list of names (None: the option was not given)."""
    return None if text is None else [n.strip() for n in text.split(",") if n.strip()]


def _specs(items: list[str] | None) -> dict[str, str]:
    """``--spec NAME=SPEC`` options as a mapping."""
    out = {}
    for item in items or []:
        name, sep, spec = item.partition("=")
        if not sep or not name.strip() or not spec.strip():
            raise ConfigError(
                f"specs: expected ALGORITHM=SPEC (e.g. classical-tuned=classical:hexapod-typical), got {item!r}"
            )
        out[name.strip()] = spec.strip()
    return out


@experiment_app.command("cueing-comparison")
@_user_errors
def cueing_comparison_command(
    rig: RigOption = "electric-6dof",
    out: Annotated[str, typer.Option("--out", help="Output directory.")] = "cueing-comparison",
    duration: Annotated[
        Optional[float], typer.Option("--duration", help="Cap on each scenario's length, s (default: its own).")
    ] = None,
    scenarios: Annotated[
        Optional[str],
        typer.Option("--scenarios", help="Comma-separated subset of the scenarios (default: the five of the study)."),
    ] = None,
    algorithms: Annotated[
        Optional[str], typer.Option("--algorithms", help="Comma-separated subset of the algorithms (default all).")
    ] = None,
    spec: Annotated[
        Optional[list[str]],
        typer.Option(
            "--spec",
            help="ALGORITHM=SPEC: load this cueing model for an algorithm instead (a stand-in); repeatable.",
        ),
    ] = None,
    no_report: NoReportOption = False,
    force: ForceOption = False,
) -> None:
    """Every cueing algorithm on the built-in flights (issue 11 item 6; after Nahon & Reid 1990): score,
    violations, stroke, cost per step."""
    from motionbase.experiments.cueing_comparison import DONE_WHEN, run_cueing_comparison

    _check_run_out(out, force)
    started = time.perf_counter()
    with _Progress(f"cueing comparison ({rig})") as bar:
        summary = run_cueing_comparison(
            out,
            rig=rig,
            scenarios=_names(scenarios),
            algorithms=_names(algorithms),
            duration_s=duration,
            specs=_specs(spec),
            progress=bar.update,
            report=not no_report,
            force=force,
        )
    table = Table("scenario", "algorithm", "score", "viol.", "stroke %", "µs/step")
    winners = summary["winners"]
    for row in summary["rows"]:
        best = winners.get(row["scenario"]) == row["algorithm"]
        table.add_row(
            row["scenario"],
            row["algorithm"] + (" *" if best else ""),
            _fmt_or_dash(row["score"], ".3f"),
            str(row["violations"]),
            f"{row['peak_stroke_use_pct']:.0f}",
            f"{row['us_per_step']:.3g}",
        )
    console.print(table)
    console.print(
        f"rig {summary['rig']}; * the winner: lowest score within the limits; viol.: limit violations; "
        f"per-axis perceived correlations in {out}/table.csv",
        highlight=False,
    )
    for key in DONE_WHEN:
        value = summary[key]
        console.print(f"{key}: {'not run' if value is None else str(value).lower()}", highlight=False)
    console.print(
        f"wrote {out}/table.csv, summary.json, perceived.parquet, figures{_and_report(no_report)} in "
        f"{time.perf_counter() - started:.1f} s",
        highlight=False,
    )
    if not no_report:
        console.print(f"report: {Path(out) / 'report.html'}", highlight=False)
