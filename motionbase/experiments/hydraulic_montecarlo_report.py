"""Figures and report content of a hydraulic Monte-Carlo study, registered as run kind ``hydraulic-montecarlo``.

A run of :func:`motionbase.experiments.hydraulic_montecarlo.run_hydraulic_montecarlo` holds
``variants.parquet`` (one row per run), ``summary.json`` (``percentiles``,
``fraction_over_tolerance``, ``sensitivity``, ``paired``, ``spreads``, the engine's counts,
``figures``) and the PNGs named in ``figures``, drawn by :func:`write_figures`:

* ``fig1_error_distributions.png`` — the empirical CDFs of e_p and e_v per controller, p50/p90/p99
  marked, the e_p tolerance drawn;
* ``fig2_sensitivity_ranking.png`` — per controller and metric, the first-order index of each drawn
  parameter as a horizontal bar with its 90 % bootstrap interval, largest first, Spearman's ρ beside;
* ``fig3_top_parameter.png`` — each metric against its top-ranked parameter, per controller, with the
  bin means the index is computed from;
* ``fig4_paired_gain.png`` — per draw, the reference controller's e_p against each other
  controller's, and what the corrections buy (the paired difference).

The report has no 3D view and no time series (a study is many runs): a headline, the tables of the
summary (percentiles, tolerance, rankings, paired gains, the spreads and their reasons, failed runs)
and the figures.  This module reads the run's files only; it does not import the runner (which
calls :func:`motionbase.report.build.build_report`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from motionbase.experiments import hydraulic_montecarlo_analysis as analysis
from motionbase.report import figures
from motionbase.report.content import Cell, ReportContent, RigArgument, Table, register_run_kind
from motionbase.report.tables import (
    kv_table,
    need,
    num,
    read_pictures,
    read_summary,
    read_table,
    verdict,
    version_text,
)

__all__ = ["VARIANTS_FILE", "hydraulic_montecarlo_content", "write_figures"]

#: The engine's table of runs.
VARIANTS_FILE = "variants.parquet"

_COLOURS = {"F": "#0072B2", "D": "#D55E00", "E": "#009E73", "G": "#CC79A7", "H": "#E69F00", "I": "#56B4E9"}
_LABELS = {"e_p_mm": ("e_p", "mm"), "e_v_mm_s": ("e_v", "mm/s")}


def _colour(controller: str, i: int) -> str:
    return _COLOURS.get(controller, f"C{i}")


def _or(value: object, default: float) -> float:
    return default if value is None else float(value)  # type: ignore[arg-type]


def _label(metric: str) -> str:
    name, unit = _LABELS.get(metric, (metric, ""))
    return f"{name} ({unit})" if unit else name


# ----------------------------------------------------------------------------- figures


def _distribution_figure(ok: pd.DataFrame, controllers: Sequence[str], summary: Mapping):
    fig = figures.new_figure((12, 4.2))
    axes = fig.subplots(1, len(analysis.METRICS))
    pct = summary.get("percentiles", {})
    tol = summary.get("tolerance_mm")
    for ax, metric in zip(np.atleast_1d(axes), analysis.METRICS):
        for i, c in enumerate(controllers):
            y = np.sort(ok.loc[ok["controller"] == c, metric].to_numpy(dtype=float))
            if not len(y):
                continue
            colour = _colour(c, i)
            ax.step(y, np.arange(1, len(y) + 1) / len(y), where="post", color=colour, lw=1.5, label=f"controller {c}")
            marks = pct.get(c, {}).get(metric, {})
            for key, style in (("p50", ":"), ("p90", "--"), ("p99", "-.")):
                v = marks.get(key)
                if isinstance(v, (int, float)):
                    ax.axvline(v, color=colour, ls=style, lw=0.9)
                    ax.annotate(
                        key,
                        (v, 0.02 + 0.12 * i),
                        color=colour,
                        fontsize=7,
                        rotation=90,
                        ha="right",
                        va="bottom",
                        xycoords=("data", "axes fraction"),
                    )
        if metric == "e_p_mm" and isinstance(tol, (int, float)) and tol > 0:
            ax.axvline(tol, color="0.3", lw=1.2, label=f"tolerance {tol:g} mm")
        values = ok[metric].to_numpy(dtype=float)
        if len(values) and np.all(values > 0):
            ax.set_xscale("log")
        ax.set_xlabel(_label(metric))
        ax.set_ylabel("fraction of draws ≤ x")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle("Control errors over the spread of the machine (ECDF; p50 dotted, p90 dashed, p99 dash-dot)")
    return fig


def _sensitivity_figure(summary: Mapping, controllers: Sequence[str]):
    sens = summary.get("sensitivity", {})
    metrics = analysis.METRICS
    n_par = max((len(sens.get(c, {}).get(m, [])) for c in controllers for m in metrics), default=1)
    fig = figures.new_figure((5.2 * len(controllers) + 1, 0.32 * n_par * len(metrics) + 2.2))
    axes = fig.subplots(len(metrics), len(controllers), squeeze=False)
    for j, c in enumerate(controllers):
        for i, m in enumerate(metrics):
            ax = axes[i, j]
            ranking = [r for r in sens.get(c, {}).get(m, []) if isinstance(r.get("index"), (int, float))]
            names = [r["parameter"] for r in ranking][::-1]
            vals = np.array([r["index"] for r in ranking][::-1], dtype=float)
            lo = np.array([r.get("index_low") if r.get("index_low") is not None else r["index"] for r in ranking][::-1])
            hi = np.array(
                [r.get("index_high") if r.get("index_high") is not None else r["index"] for r in ranking][::-1]
            )
            y = np.arange(len(names))
            if len(names):
                err = np.vstack([np.clip(vals - lo, 0, None), np.clip(hi - vals, 0, None)])
                ax.barh(y, vals, color=_colour(c, j), alpha=0.85, xerr=err, ecolor="0.25", capsize=2)
                for yy, r in zip(y, ranking[::-1]):
                    rho = r.get("spearman")
                    ax.annotate(
                        "" if rho is None else f"ρ {rho:+.2f}",
                        (1.0, yy),
                        xycoords=("axes fraction", "data"),
                        ha="right",
                        va="center",
                        fontsize=7,
                        color="0.25",
                    )
                ax.set_yticks(y, names, fontsize=8)
            else:
                ax.text(0.5, 0.5, "not estimable (too few runs)", ha="center", va="center", transform=ax.transAxes)
                ax.set_yticks([])
            floor = next((r.get("noise_floor") for r in ranking if r.get("noise_floor") is not None), None)
            if floor is not None:
                ax.axvline(floor, color="0.4", ls=":", lw=1)
            ax.set_xlim(0, 1)
            ax.set_xlabel(
                f"first-order index of {_label(m).split(' ')[0]} (share of variance)"
                + ("" if floor is None else f"; dotted: noise floor {floor:.2f}")
            )
            ax.set_title(f"controller {c}: {_label(m).split(' ')[0]}", fontsize=10)
            ax.grid(alpha=0.3, axis="x")
    fig.suptitle("Which error matters most: first-order sensitivity (η², bias-corrected; 90 % bootstrap interval)")
    return fig


def _top_parameter_figure(ok: pd.DataFrame, summary: Mapping, controllers: Sequence[str]):
    sens = summary.get("sensitivity", {})
    metrics = analysis.METRICS
    fig = figures.new_figure((5.0 * len(controllers) + 1, 3.6 * len(metrics)))
    axes = fig.subplots(len(metrics), len(controllers), squeeze=False)
    units = {k: v.get("unit", "") for k, v in summary.get("spreads", {}).items() if isinstance(v, Mapping)}
    for j, c in enumerate(controllers):
        g = ok[ok["controller"] == c]
        for i, m in enumerate(metrics):
            ax = axes[i, j]
            ranking = sens.get(c, {}).get(m, [])
            top = ranking[0] if ranking and isinstance(ranking[0].get("index"), (int, float)) else None
            if top is None or top["parameter"] not in g.columns or not len(g):
                ax.text(0.5, 0.5, "no ranking", ha="center", va="center", transform=ax.transAxes)
                continue
            p = top["parameter"]
            x, y = g[p].to_numpy(dtype=float), g[m].to_numpy(dtype=float)
            ax.scatter(x, y, s=10, alpha=0.6, color=_colour(c, j), edgecolors="none")
            k = min(analysis.DEFAULT_BINS, len(x) // analysis.MIN_PER_BIN)
            if k >= 2:
                edges = np.unique(np.quantile(x, np.linspace(0, 1, k + 1)))
                ids = np.clip(np.searchsorted(edges[1:-1], x, side="right"), 0, len(edges) - 2)
                cx = [x[ids == b].mean() for b in range(len(edges) - 1) if np.any(ids == b)]
                cy = [y[ids == b].mean() for b in range(len(edges) - 1) if np.any(ids == b)]
                ax.plot(cx, cy, color="0.15", lw=1.5, marker="o", ms=3, label="bin means")
                ax.legend(fontsize=7)
            unit = units.get(p, "")
            ax.set_xlabel(f"{p}" + (f" ({unit})" if unit else " (× nominal)"))
            ax.set_ylabel(_label(m))
            ax.set_title(f"controller {c}: index {top['index']:.2f}", fontsize=10)
            ax.grid(alpha=0.3)
    fig.suptitle("Each error against its top-ranked parameter")
    return fig


def _paired_figure(ok: pd.DataFrame, summary: Mapping, controllers: Sequence[str]):
    ref = summary.get("reference_controller", "D")
    others = [c for c in controllers if c != ref]
    refs = ok[ok["controller"] == ref].drop_duplicates("sample").set_index("sample")
    fig = figures.new_figure((12, 4.2))
    ax_s, ax_h = fig.subplots(1, 2)
    lo, hi = np.inf, 0.0
    for i, c in enumerate(others):
        g = ok[ok["controller"] == c].drop_duplicates("sample").set_index("sample")
        common = refs.index.intersection(g.index)
        yr, yc = refs.loc[common, "e_p_mm"].to_numpy(float), g.loc[common, "e_p_mm"].to_numpy(float)
        if not len(common):
            continue
        colour = _colour(c, i)
        ax_s.scatter(yc, yr, s=10, alpha=0.6, color=colour, edgecolors="none", label=f"{c} against {ref}")
        ax_h.hist(yr - yc, bins=min(40, max(5, len(common) // 5)), color=colour, alpha=0.7, label=f"{ref} − {c}")
        lo, hi = min(lo, yc.min(), yr.min()), max(hi, yc.max(), yr.max())
    if np.isfinite(lo) and lo > 0:
        ax_s.plot([lo, hi], [lo, hi], color="0.4", lw=1, ls="--", label="equal")
        ax_s.set_xscale("log")
        ax_s.set_yscale("log")
    ax_s.set_xlabel("e_p with the corrections (mm)")
    ax_s.set_ylabel(f"e_p of controller {ref} (mm)")
    ax_s.set_title("the same draw under both controllers", fontsize=10)
    ax_h.set_xlabel(f"e_p of {ref} − e_p of the controller (mm): what the corrections buy")
    ax_h.set_ylabel("draws")
    for ax in (ax_s, ax_h):
        ax.grid(alpha=0.3, which="both")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.suptitle("Paired comparison: what the corrections buy, draw by draw")
    return fig


def write_figures(out_dir: Path, table: pd.DataFrame, summary: Mapping) -> list[str]:
    """Draw the study's figures (module docstring) into ``out_dir``; return their file names.

    Parameters
    ----------
    out_dir : the run directory.
    table : the sweep's table (``variants.parquet``); failed runs are left out.
    summary : the study's statistics (:func:`motionbase.experiments.hydraulic_montecarlo.study_summary`
        with ``controllers``, ``tolerance_mm`` and ``spreads``).

    Returns
    -------
    list of str
        The PNG names written (a figure with nothing to show is skipped).
    """
    out_dir = Path(out_dir)
    ok = analysis.ok_rows(table, analysis.METRICS)
    controllers = [str(c) for c in summary.get("controllers", sorted(ok["controller"].unique()))]
    written: list[Path] = []
    if len(ok):
        written += figures.save(
            _distribution_figure(ok, controllers, summary), out_dir / "fig1_error_distributions.png"
        )
        written += figures.save(_sensitivity_figure(summary, controllers), out_dir / "fig2_sensitivity_ranking.png")
        written += figures.save(_top_parameter_figure(ok, summary, controllers), out_dir / "fig3_top_parameter.png")
        ref = summary.get("reference_controller", "D")
        if ref in controllers and len(controllers) > 1 and "sample" in ok.columns:
            written += figures.save(_paired_figure(ok, summary, controllers), out_dir / "fig4_paired_gain.png")
    return [p.name for p in written]


# ----------------------------------------------------------------------------- report content


def hydraulic_montecarlo_content(run_dir: Path, rig: RigArgument = None) -> ReportContent:
    """A run of :func:`motionbase.experiments.hydraulic_montecarlo.run_hydraulic_montecarlo` as report content.

    ``rig`` is ignored: the study is many runs of the rig its summary names, none shown in 3D.

    Parameters
    ----------
    run_dir : the run directory (module docstring).
    rig : ignored.

    Raises
    ------
    DataError
        A missing or malformed summary field (naming it), or an unreadable ``variants.parquet``.
    """
    run_dir = Path(run_dir)
    summary = read_summary(run_dir)
    controllers = [str(c) for c in need(summary, "controllers", list, run_dir)]
    percentiles = need(summary, "percentiles", dict, run_dir)
    sens = need(summary, "sensitivity", dict, run_dir)
    pictures, missing = read_pictures(run_dir, summary.get("figures", []), _CAPTIONS)
    variants_path = run_dir / VARIANTS_FILE
    failed = _failed_rows(variants_path) if variants_path.is_file() else []
    return ReportContent(
        kind="hydraulic-montecarlo",
        title=f"hydraulic Monte-Carlo — {summary.get('samples', '?')} draws × controllers "
        f"{', '.join(controllers)}, {summary.get('rig', '?')}, {summary.get('plant', '?')} plant",
        t=np.zeros(0),
        motion=None,
        panels=(),
        tables=tuple(_tables(summary, controllers, percentiles, sens, failed)),
        config=tuple(_config(run_dir, summary, variants_path, missing)),
        headline=tuple(_headline(summary, controllers, percentiles)),
        source_dir=str(run_dir),
        figures=pictures,
    )


_CAPTIONS = {
    "fig1_error_distributions.png": "Empirical CDFs of e_p and e_v (paper 002 eq. 54) per controller over the drawn "
    "machines; vertical lines: p50 (dotted), p90 (dashed), p99 (dash-dot) and the e_p tolerance.",
    "fig2_sensitivity_ranking.png": "First-order sensitivity index of each drawn parameter (the share of the metric's "
    "variance it explains alone; bias-corrected correlation ratio) with its 90 % bootstrap interval; ρ: Spearman's "
    "rank correlation (sign: the direction).",
    "fig3_top_parameter.png": "Each metric against its top-ranked parameter, with the quantile-bin means the index is "
    "computed from.",
    "fig4_paired_gain.png": "The same draw (machine and sensor noise) under the reference and the corrected "
    "controller: above the diagonal the corrections help.",
}


def _failed_rows(path: Path) -> list[tuple[str, str, str]]:
    frame = read_table(path)
    if "status" not in frame.columns:
        return []
    bad = frame[frame["status"] != "ok"]
    return [
        (str(r.get("variant", "–")), str(r.get("controller", "–")), str(r.get("error", "–"))[:200])
        for _, r in bad.head(50).iterrows()
    ]


def _headline(summary: Mapping, controllers: Sequence[str], percentiles: Mapping) -> list[tuple[str, str, str]]:
    over = summary.get("fraction_over_tolerance", {}) or {}
    tol = summary.get("tolerance_mm")
    runs = summary.get("runs", {}) or {}
    n_failed = sum(int(v.get("failed", 0)) for v in runs.values() if isinstance(v, Mapping))
    lines = [
        ("draws", f"{summary.get('samples', '–')} × {len(controllers)} controllers", ""),
        ("failed runs", str(n_failed), "bad" if n_failed else "ok"),
    ]
    for c in controllers:
        p = percentiles.get(c, {}).get("e_p_mm", {})
        frac = over.get(c)
        lines.append(
            (
                f"e_p under {c}",
                f"p50 {num(p.get('p50'))} · p90 {num(p.get('p90'))} · p99 {num(p.get('p99'))} mm"
                + ("" if frac is None else f"; {100 * frac:.0f} % over {tol:g} mm"),
                "" if frac is None else ("ok" if frac <= 0.1 else "bad"),
            )
        )
    most = summary.get("most_important", {}) or {}
    for c in controllers:
        top = (most.get(c) or {}).get("e_p_mm")
        if top:
            lines.append((f"matters most under {c}", str(top), ""))
    ref = summary.get("reference_controller")
    for c, per in (summary.get("paired", {}) or {}).items():
        d = (per or {}).get("e_p_mm", {})
        if d.get("p50") is not None:
            lines.append(
                (
                    f"{ref} − {c} (e_p)",
                    f"median {num(d['p50'])} mm; {c} better on {100 * (d.get('better_fraction') or 0):.0f} % of draws",
                    "",
                )
            )
    return lines


def _tables(
    summary: Mapping, controllers: Sequence[str], percentiles: Mapping, sens: Mapping, failed: list
) -> list[Table]:
    over = summary.get("fraction_over_tolerance", {}) or {}
    runs = summary.get("runs", {}) or {}
    rows = []
    for c in controllers:
        for m in analysis.METRICS:
            p = percentiles.get(c, {}).get(m, {})
            rows.append(
                (
                    c,
                    _label(m),
                    num(p.get("p50")),
                    num(p.get("p90")),
                    num(p.get("p99")),
                    num(p.get("mean")),
                    str(p.get("n", "–")),
                    "–" if m != "e_p_mm" or over.get(c) is None else f"{100 * over[c]:.1f}",
                )
            )
    descriptions = summary.get("controller_descriptions", {}) or {}
    tol = summary.get("tolerance_mm")
    answer = [str(line) for line in summary.get("answer", []) or []]
    held = summary.get("held_nominal") or []
    if held:
        answer.append("Held at their nominal values (corrected) in this study: " + ", ".join(map(str, held)) + ".")
    tables = [Table("Answer", ("finding",), tuple((Cell(line, wrap=True),) for line in answer))] if answer else []
    tables += [
        Table(
            "Control errors over the spread (paper 002 eq. 54)",
            ("controller", "metric", "p50", "p90", "p99", "mean", "runs", f"% over {num(tol, 'g')} mm"),
            tuple(rows),
            "; ".join(f"{c}: {descriptions[c]}" for c in controllers if c in descriptions)
            + (f". Tolerance: {summary['tolerance_reason']}" if summary.get("tolerance_reason") else ""),
        )
    ]
    for c in controllers:
        for m in analysis.METRICS:
            ranking = sens.get(c, {}).get(m, [])
            tables.append(
                Table(
                    f"Sensitivity of {_label(m).split(' ')[0]} under controller {c}",
                    ("rank", "parameter", "index", "90 % interval", "above noise", "η² (raw)", "Spearman ρ"),
                    tuple(_ranking_row(r) for r in ranking),
                    "Index: the share of the metric's variance the parameter explains alone (first-order, "
                    "Saltelli et al. 2008), the expected share by which the variance would fall were that "
                    "error known exactly; correlation ratio over quantile bins with Kelley's bias correction. "
                    f"Noise floor (95th percentile of the index under permutation): "
                    f"{num((ranking or [{}])[0].get('noise_floor'), '.3f')}.",
                    collapsed=m != "e_p_mm",
                )
            )
    by_source = summary.get("sensitivity_by_source") or {}
    srows = [
        (c, _label(m), r["source"], ", ".join(r["parameters"]), num(r.get("index"), ".3f"))
        for c in controllers
        for m in analysis.METRICS
        for r in (by_source.get(c, {}).get(m) or [])
    ]
    if srows:
        tables.append(
            Table(
                "Sensitivity by error source (its parameters together)",
                ("controller", "metric", "source", "parameters", "index"),
                tuple(srows),
                "The first-order index of a source's parameters taken together: what one correction of that "
                "source (measuring the valve, identifying friction) would remove; nearest-neighbour estimate, "
                "a lower bound.",
            )
        )
    ref = summary.get("reference_controller", "D")
    paired = summary.get("paired", {}) or {}
    prow = []
    for c, per in paired.items():
        for m in analysis.METRICS:
            d = (per or {}).get(m, {})
            top = (d.get("sensitivity") or [{}])[0]
            prow.append(
                (
                    f"{ref} − {c}",
                    _label(m),
                    num(d.get("p10")),
                    num(d.get("p50")),
                    num(d.get("p90")),
                    num(d.get("ratio_p50")),
                    "–" if d.get("better_fraction") is None else f"{100 * d['better_fraction']:.1f}",
                    "–" if top.get("index") is None else f"{top['parameter']} ({top['index']:.2f})",
                    str(d.get("n", "–")),
                )
            )
    if prow:
        tables.append(
            Table(
                "What the corrections buy, draw by draw (paired)",
                (
                    "difference",
                    "metric",
                    "p10",
                    "p50",
                    "p90",
                    f"median {ref}/c",
                    "% draws better",
                    "decided by",
                    "draws",
                ),
                tuple(prow),
                "Each draw runs on the same machine with the same sensor noise under both controllers; "
                "'decided by': the parameter with the largest first-order index on the difference.",
            )
        )
    spreads = summary.get("spreads", {}) or {}
    srows = []
    for name, s in spreads.items():
        if not isinstance(s, Mapping):
            continue
        srows.append(
            (
                name,
                str(s.get("source", "–")),
                _distribution_text(s.get("distribution", {}), s.get("unit", "")),
                num(s.get("nominal"), "g"),
                Cell(str(s.get("reason", "")), wrap=True),
            )
        )
    if srows:
        tables.append(
            Table(
                "Error sources and their spreads",
                ("parameter", "source", "distribution", "nominal", "why"),
                tuple(srows),
                "The controller models the nominal machine; each draw's plant has the drawn values. "
                "Bounded distributions are truncated (not clipped).",
            )
        )
    counts = [(c, v.get("runs"), v.get("ok"), v.get("failed")) for c, v in runs.items() if isinstance(v, Mapping)]
    if counts:
        tables.append(
            Table("Runs", ("controller", "runs", "ok", "failed"), tuple(tuple(str(x) for x in r) for r in counts))
        )
    if failed:
        tables.append(
            Table(
                "Failed runs",
                ("variant", "controller", "error"),
                tuple((v, c, Cell(e, wrap=True)) for v, c, e in failed),
                "First 50 shown; they are left out of every statistic.",
                collapsed=True,
            )
        )
    return tables


def _ranking_row(r: Mapping) -> tuple:
    lo, hi = r.get("index_low"), r.get("index_high")
    return (
        str(r.get("rank", "–")),
        str(r.get("parameter", "–")),
        num(r.get("index"), ".3f"),
        "–" if lo is None or hi is None else f"{lo:.3f} … {hi:.3f}",
        verdict(r.get("above_noise"), "yes", "no") if r.get("index") is not None else "–",
        num(r.get("eta2"), ".3f"),
        num(r.get("spearman"), "+.2f"),
    )


def _distribution_text(d: Mapping, unit: str) -> str:
    kind = d.get("distribution", "?")
    u = f" {unit}" if unit else ""
    if kind == "normal":
        text = f"normal(mean {d.get('mean'):g}, sd {d.get('sd'):g}){u}"
    elif kind == "lognormal":
        text = f"lognormal(median {d.get('median'):g}, σ {d.get('sigma'):g})"
    elif kind == "uniform":
        text = f"uniform({d.get('low'):g}, {d.get('high'):g}){u}"
    else:
        text = str(kind)
    if d.get("min") is not None or d.get("max") is not None:
        text += f" in [{num(d.get('min'), 'g')}, {num(d.get('max'), 'g')}]"
    return text


#: The study's counts and timing in its summary: key, label, unit.
_RUN_COUNTS = (
    ("variants", "variants", ""),
    ("computed", "computed now", ""),
    ("reused", "reused from an earlier run", ""),
    ("failed", "failed", ""),
    ("workers", "workers", ""),
    ("wall_s", "wall time", "s"),
    ("variants_per_s", "throughput", "variants/s"),
)


def _config(run_dir: Path, summary: Mapping, variants_path: Path, missing: list[str]) -> list[Table]:
    run = [
        ("kind", "hydraulic-montecarlo experiment"),
        ("directory", str(run_dir.resolve())),
        ("experiment", str(summary.get("experiment", "–"))),
        ("plant", str(summary.get("plant", "–"))),
        ("rig", str(summary.get("rig", "–"))),
        ("duration", f"{num(summary.get('duration_s'), 'g')} s"),
        ("control rate", f"{num(summary.get('control_rate_hz'), 'g')} Hz"),
        ("seed", str(summary.get("seed", "–"))),
        ("draws", str(summary.get("samples", "–"))),
        ("runs table", variants_path.name if variants_path.is_file() else "not found"),
    ]
    for key, label, unit in _RUN_COUNTS:
        if key in summary:
            value = summary[key]
            text = "–" if value is None else f"{value:.4g} {unit}".strip() if isinstance(value, float) else value
            run.append((label, text))
    run += [("python", str(summary.get("python", "–"))), ("report", version_text())]
    if missing:
        run.append(("figures not found", ", ".join(missing)))
    tables = [kv_table("Run", run)]
    est = summary.get("estimators")
    if isinstance(est, Mapping):
        tables.append(kv_table("Estimators", list(est.items())))
    return tables


register_run_kind("hydraulic-montecarlo", hydraulic_montecarlo_content)
