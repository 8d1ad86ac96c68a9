"""Report content of a cueing-comparison run, registered as run kind ``cueing-comparison``.

A run of :func:`motionbase.experiments.cueing_comparison.run_cueing_comparison` holds
``summary.json`` (``rig``, ``scenarios``, ``algorithms``, ``rows``, ``winners``, the done-when booleans,
``figures``), ``table.csv``, ``perceived.parquet`` (``scenario``, ``algorithm``, ``t``, ``fx fy fz`` m/s²,
``p q r`` rad/s: the perceived cues, deviation from rest) and the PNGs named in ``figures``.  Its report
shows, per scenario and axis, the aircraft's perceived motion against each algorithm's perceived
simulator cue as linked plots; the table (score, violations, stroke, cost, perceived correlations), the
scores as a scenario × algorithm matrix with the winner, the done-when checks, the algorithms and their
parameters; the PNG figures (perceived cues per scenario, score by scenario).  There is no 3D view: a
comparison has one motion per algorithm and scenario, not one.

This module reads the run's files only; it does not import the experiment's runner.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from motionbase.cueing.washout_table import is_washout, washout_table
from motionbase.errors import DataError
from motionbase.platform.rig import StewartRig
from motionbase.report.content import Cell, Panel, ReportContent, RigArgument, Series, Table, register_run_kind
from motionbase.report.tables import (
    VEHICLE_COLOUR,
    columns,
    flatten,
    kv_table,
    need,
    num,
    pct,
    read_pictures,
    read_summary,
    read_table,
    resolve_rig,
    rig_table,
    verdict,
    version_text,
)

__all__ = ["ALGORITHM_COLOURS", "DONE_WHEN_TEXT", "cueing_comparison_content"]

KIND = "cueing-comparison"
AXES = ("fx", "fy", "fz", "p", "q", "r")
AIRCRAFT = "aircraft"
#: Colours of the algorithms' series, in the order of the run (Okabe–Ito, as the actuator colours).
ALGORITHM_COLOURS = ("#D55E00", "#009E73", "#CC79A7", "#0072B2", "#E69F00", "#56B4E9")
#: The done-when booleans of ``summary.json`` in words (issue 11, item 6).
DONE_WHEN_TEXT = {
    "mpc_preview_beats_paper000_everywhere": "MPC (preview) scores better than classical paper-000, "
    "with zero violations, on every scenario",
    "tuned_beats_paper000_everywhere": "the tuned classical washout scores better than paper-000 on every scenario",
    "zero_violations_everywhere": "no run of the table violates an actuator limit",
}
#: At most this many points per perceived-cue trace (every k-th sample): 30 panels of 6 traces stay a few MB.
MAX_PANEL_POINTS = 1500
_AXIS_UNITS = {"fx": "m/s²", "fy": "m/s²", "fz": "m/s²", "p": "deg/s", "q": "deg/s", "r": "deg/s"}


def cueing_comparison_content(run_dir: Path, rig: RigArgument = None) -> ReportContent:
    """A run of :func:`motionbase.experiments.cueing_comparison.run_cueing_comparison` as report content.

    Parameters
    ----------
    run_dir : the run directory (module docstring).
    rig : the run's rig; default the preset its summary names (shown in the configuration).

    Raises
    ------
    DataError
        A missing or malformed summary field, or a ``perceived.parquet`` without the aircraft's or an
        algorithm's rows for a scenario.
    """
    summary = read_summary(run_dir)
    rows = need(summary, "rows", list, run_dir)
    if not rows or not all(isinstance(r, dict) and {"scenario", "algorithm", "score"} <= set(r) for r in rows):
        raise DataError(f"{run_dir}/summary.json: rows: must be a non-empty list of scenario, algorithm, score rows")
    r = resolve_rig(rig, summary, str(run_dir))
    scenarios = list(dict.fromkeys(str(row["scenario"]) for row in rows))
    names = list(dict.fromkeys(str(row["algorithm"]) for row in rows))
    colours = {name: ALGORITHM_COLOURS[k % len(ALGORITHM_COLOURS)] for k, name in enumerate(names)}
    t, panels = np.zeros(0), ()
    perceived_path = run_dir / "perceived.parquet"
    if perceived_path.is_file():
        t, panels = _perceived_panels(read_table(perceived_path), perceived_path, scenarios, names, colours)
    pictures, missing = read_pictures(run_dir, summary.get("figures", []))
    checks = {k: summary.get(k) for k in DONE_WHEN_TEXT}
    headline = [
        ("rig", str(summary.get("rig", r.name)), ""),
        ("scenarios × algorithms", f"{len(scenarios)} × {len(names)}", ""),
    ]
    for key, label in (
        ("mpc_preview_beats_paper000_everywhere", "MPC preview beats paper-000"),
        ("tuned_beats_paper000_everywhere", "tuned beats paper-000"),
        ("zero_violations_everywhere", "zero violations"),
    ):
        value = checks[key]
        headline.append((label, "not run" if value is None else "yes" if value else "no", _verdict_class(value)))
    return ReportContent(
        kind=KIND,
        title=f"cueing comparison — {summary.get('rig', r.name)}",
        t=t,
        motion=None,
        panels=panels,
        tables=tuple(_comparison_tables(summary, rows, scenarios, names, checks)),
        config=tuple(_comparison_config(run_dir, summary, r, missing)),
        headline=tuple(headline),
        source_dir=str(run_dir),
        figures=pictures,
    )


def _verdict_class(value: bool | None) -> str:
    return "" if value is None else "ok" if value else "bad"


def _perceived_panels(
    frame: pd.DataFrame, path: Path, scenarios: list[str], names: list[str], colours: dict[str, str]
) -> tuple[np.ndarray, tuple[Panel, ...]]:
    """Per scenario and axis, the aircraft's and every algorithm's perceived cue on one time base.

    The time base is the longest scenario's, shorter ones padded with NaN (a gap); every k-th sample is
    kept so that a trace has at most :data:`MAX_PANEL_POINTS` points.
    """
    for name in ("scenario", "algorithm"):
        if name not in frame.columns:
            raise DataError(f"{path}: missing column {name!r}")
    groups = {(str(s), str(a)): g for (s, a), g in frame.groupby(["scenario", "algorithm"], sort=False)}
    series_of: dict[tuple[str, str], np.ndarray] = {}
    longest = np.zeros(0)
    for scenario in scenarios:
        for name in [AIRCRAFT, *names]:
            g = groups.get((scenario, name))
            if g is None:
                raise DataError(f"{path}: no rows for scenario {scenario!r}, algorithm {name!r}")
            values = columns(g, ["t", *AXES], path)
            series_of[scenario, name] = values
            if len(values) > len(longest):
                longest = values[:, 0]
    stride = max(1, math.ceil(len(longest) / MAX_PANEL_POINTS))
    panels = []
    for scenario in scenarios:
        for j, axis in enumerate(AXES):
            scale = 1.0 if axis.startswith("f") else 180.0 / math.pi
            series = []
            for name in [AIRCRAFT, *names]:
                values = series_of[scenario, name]
                y = np.full(len(longest), np.nan)
                y[: len(values)] = scale * values[:, 1 + j]
                colour = VEHICLE_COLOUR if name == AIRCRAFT else colours[name]
                series.append(Series(name, y[::stride], colour, "dot" if name == AIRCRAFT else None, group=name))
            panels.append(Panel(f"{scenario} · perceived {axis}", _AXIS_UNITS[axis], tuple(series), legend=j == 0))
    return longest[::stride], tuple(panels)


def _score_cell(row: dict | None, best: bool) -> Cell | str:
    if row is None:
        return "–"
    text = num(row.get("score"), ".3f")
    if row.get("violations"):
        text += f" ({row['violations']} violations)"
    if best:
        text += " ★"
    return Cell(text, 0.0 if best else (1.5 if row.get("violations") else None))


def _comparison_tables(
    summary: dict, rows: list[dict], scenarios: list[str], names: list[str], checks: dict
) -> list[Table]:
    by = {(str(r["scenario"]), str(r["algorithm"])): r for r in rows}
    winners = summary.get("winners") if isinstance(summary.get("winners"), dict) else {}
    matrix = tuple(
        (s, *(_score_cell(by.get((s, n)), winners.get(s) == n) for n in names), str(winners.get(s) or "–"))
        for s in scenarios
    )
    tables = [
        Table(
            "Cue score by scenario and algorithm",
            ("scenario", *names, "winner"),
            matrix,
            "Score: the pilot-perceived error over the six axes in units of each axis's indifference threshold, "
            "over that of a motionless simulator (0 perfect, 1 no better than no motion; lower is better). "
            "★ the winner: the lowest score among the runs within the rig's limits.",
        ),
        Table(
            "Comparison table (table.csv)",
            (
                "scenario",
                "algorithm",
                "score",
                "violations",
                "peak stroke use (%)",
                "µs/step",
                *(f"corr {a}" for a in AXES),
            ),
            tuple(
                (
                    str(r["scenario"]),
                    str(r["algorithm"]),
                    num(r.get("score"), ".3f"),
                    str(r.get("violations", "–")),
                    pct(float(r["peak_stroke_use_pct"])) if r.get("peak_stroke_use_pct") is not None else "–",
                    num(r.get("us_per_step"), ".3g"),
                    *(num(r.get(f"perceived_corr_{a}"), ".2f") for a in AXES),
                )
                for r in rows
            ),
            "corr: the Pearson correlation of the perceived aircraft and simulator cue per axis (– where a "
            "series is constant). µs/step: wall time of the cueing algorithm's run over the samples (this "
            "machine, not a benchmark).",
        ),
        Table(
            "Done when (issue 11, item 6)",
            ("check", "here"),
            tuple(
                (Cell(text, wrap=True), verdict(checks.get(key), "holds", "does not hold"))
                for key, text in DONE_WHEN_TEXT.items()
            ),
            "Not checked: an algorithm it compares was not run.",
        ),
    ]
    algorithms = summary.get("algorithms") if isinstance(summary.get("algorithms"), list) else []
    tables.append(
        Table(
            "Algorithms",
            ("algorithm", "spelling", "mode", "model", "description"),
            tuple(
                (
                    str(a.get("name", "–")),
                    str(a.get("spec", "–")) + (f" (stand-in for {a['stand_in_for']})" if a.get("stand_in_for") else ""),
                    str(a.get("mode") or "–"),
                    str((a.get("cueing") or {}).get("name", "–")),
                    Cell(str(a.get("description", "")), wrap=True),
                )
                for a in algorithms
                if isinstance(a, dict)
            ),
        )
    )
    return tables


def _comparison_config(run_dir: Path, summary: dict, rig: StewartRig, missing: list[str]) -> list[Table]:
    scenarios = summary.get("scenarios") if isinstance(summary.get("scenarios"), list) else []
    cap = summary.get("duration_cap_s")
    run = [
        ("kind", "cueing-comparison experiment"),
        ("directory", str(run_dir.resolve())),
        ("experiment", str(summary.get("experiment", "–"))),
        ("rig", str(summary.get("rig", rig.name))),
        ("sample rate", f"{summary.get('sample_rate_hz', float('nan')):g} Hz"),
        ("duration cap", "none (each scenario's own)" if cap is None else f"{cap:g} s"),
        ("perception model", str(summary.get("perception", "–"))),
        ("simulation wall time", num(summary.get("simulation_wall_s"), ".3g") + " s"),
        ("python", str(summary.get("python", "–"))),
        ("report", version_text()),
    ]
    if missing:
        run.append(("figures not found", ", ".join(missing)))
    tables = [kv_table("Run", run)]
    tables.append(
        Table(
            "Scenarios",
            ("scenario", "description", "flown (s)"),
            tuple(
                (
                    str(s.get("name", "–")),
                    Cell(str(s.get("description", "")), wrap=True),
                    num(s.get("duration_s"), ".4g"),
                )
                for s in scenarios
                if isinstance(s, dict)
            ),
        )
    )
    for a in summary.get("algorithms") or []:
        if isinstance(a, dict) and isinstance((a.get("cueing") or {}).get("parameters"), dict):
            params = a["cueing"]["parameters"]
            if a["cueing"].get("algorithm") == "classical" and is_washout(params):
                # A washout's filters as ω_n, ζ and break frequencies, like the cue report; the rest collapsed.
                filters, scaling, coefficients = washout_table(params, f"Algorithm {a.get('name', '?')}.")
                tables += [filters, replace(scaling, collapsed=True), coefficients]
            else:
                tables.append(kv_table(f"Parameters: {a.get('name', '?')}", flatten(params), collapsed=True))
    tables.append(rig_table(rig))
    return tables


register_run_kind(KIND, cueing_comparison_content)
