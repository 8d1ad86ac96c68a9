"""Report content of a rotary-rig run (paper 001), registered as run kind ``rotary-rig``.

A run of :func:`motionbase.experiments.rotary_rig.run_rotary_rig` holds
``summary.json``, ``table1.csv``, ``table2.csv``, ``manoeuvres.csv`` (notes
from their ``.md`` twins), ``manoeuvres.parquet`` (the manoeuvres' time
series) and the PNGs in ``files``.  Its report animates the 3-DOF rig through
the manoeuvres (:class:`~motionbase.report.content.RotaryMotion`, the
reference drawn as a ghost) beside interactive plots of reference and measured
angles per axis and the controller's PWM; then validation fits, Table 1 and
Table 2 analogues, manoeuvre tracking, tuning, bandwidths; the PNG figures.
Runs written before ``manoeuvres.parquet`` existed load without the animation
and the plots.

This module reads the run's files only; it does not import the experiment's
runner (which calls :func:`motionbase.report.build.build_report`).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from motionbase.errors import ConfigError, DataError
from motionbase.report.content import (
    Cell,
    Panel,
    ReportContent,
    RigArgument,
    RotaryMotion,
    Series,
    Table,
    register_run_kind,
)
from motionbase.report.tables import (
    columns,
    csv_table,
    flatten,
    kv_table,
    md_note,
    need,
    num,
    read_pictures,
    read_summary,
    read_table,
    short,
    verdict,
    version_text,
)

__all__ = ["human_header", "rotary_rig_content"]

AXES = ("roll", "pitch", "yaw")
#: The run's time series (written by :mod:`motionbase.experiments.rotary_rig_outputs`).
SERIES_FILE = "manoeuvres.parquet"
REFERENCE_COLOUR = "#7f7f7f"
MEASURED_COLOUR = "#1f77b4"
LIMIT_COLOUR = "#d62728"
PWM_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c")
#: Unit suffixes of the run's CSV column names and how a header says them.
_UNIT_SUFFIXES = {"_s": "s", "_pct": "%", "_deg": "°", "_deg_s": "°/s", "_hz": "Hz"}


def rotary_rig_content(run_dir: Path, rig: RigArgument = None) -> ReportContent:
    """A run of :func:`motionbase.experiments.rotary_rig.run_rotary_rig` as report content.

    The animation and the plots from ``manoeuvres.parquet`` (none for older
    runs without it); tables from ``summary.json`` and the run's
    ``table1.csv``, ``table2.csv`` and ``manoeuvres.csv`` (with the notes of
    their ``.md`` twins); its PNG figures.  ``rig`` is ignored: the travel
    limits are the run's (``summary.json``), and the rotary rig is not a
    Stewart platform.

    Raises
    ------
    DataError
        A file of the run is missing, unreadable or inconsistent (named).
    """
    summary = read_summary(run_dir)
    axes = AXES
    fit = need(summary, "fit_pct", dict, run_dir)
    tuning = summary.get("tuning") if isinstance(summary.get("tuning"), dict) else {}
    headline = [(f"{a} fit", f"{fit[a]:.1f} %", "") for a in axes if isinstance(fit.get(a), (int, float))]
    if tuning:
        met = [a for a in axes if tuning.get(a, {}).get("meets_spec")]
        headline.append(
            (
                "tuning spec on the rig",
                "met on every axis" if len(met) == len(axes) else f"met on {', '.join(met) or 'no axis'}",
                "ok" if len(met) == len(axes) else "bad",
            )
        )
    if summary.get("quick"):
        headline.append(("mode", "quick (short signals, coarse grid)", ""))
    tables = _rotary_tables(run_dir, summary, axes)
    pictures, missing = read_pictures(run_dir, [f for f in summary.get("files", []) if str(f).endswith(".png")])
    run = [
        ("kind", "rotary-rig experiment (paper 001)"),
        ("directory", str(run_dir.resolve())),
        ("rig", str(summary.get("rig", "–"))),
        ("quick", str(summary.get("quick", "–"))),
        ("sample time", f"{summary.get('sample_time_s', float('nan')):g} s"),
        ("paper's ARX orders", short(summary.get("paper_orders", "–"))),
        ("report", version_text()),
    ]
    if missing:
        run.append(("figures not found", ", ".join(missing)))
    config = [kv_table("Run", run)]
    if isinstance(summary.get("tuning_spec"), dict):
        config.append(kv_table("Tuning spec", flatten(summary["tuning_spec"])))
    if isinstance(summary.get("config"), dict):
        config.append(kv_table("Configuration", flatten(summary["config"]), collapsed=True))
    motion, panels = _motion_and_panels(run_dir, summary)
    return ReportContent(
        kind="rotary-rig",
        title=f"rotary rig (paper 001) — {summary.get('rig', '?')}" + (" (quick)" if summary.get("quick") else ""),
        t=np.zeros(0) if motion is None else motion.t,
        motion=motion,
        panels=panels,
        tables=tuple(tables),
        config=tuple(config),
        headline=tuple(headline),
        source_dir=str(run_dir),
        figures=pictures,
    )


def human_header(name: str) -> str:
    """A CSV column name as a table header: ``"rise_s (rig)"`` → ``"rise (s, rig)"``, ``"lag_s"`` → ``"lag (s)"``.

    A name without a unit suffix (``_s``, ``_pct``, ``_deg``, ``_deg_s``, ``_hz``) is kept as it is.

    Examples
    --------
    >>> [human_header(h) for h in ("rise_s (rig)", "overshoot_pct", "final_error_deg (model)", "kp", "axis")]
    ['rise (s, rig)', 'overshoot (%)', 'final error (°, model)', 'kp', 'axis']
    """
    m = re.fullmatch(r"([a-z_]+?)(_deg_s|_deg|_pct|_hz|_s)(?: \((.+)\))?", name)
    if m is None:
        return name
    base, suffix, qualifier = m.groups()
    unit = _UNIT_SUFFIXES[suffix] + (f", {qualifier}" if qualifier else "")
    return f"{base.replace('_', ' ')} ({unit})"


def _limits(run_dir: Path, summary: dict) -> tuple[np.ndarray, np.ndarray]:
    """The run's travel (rad): ``summary["angle_limits_deg"]``, else the limits of the rig the summary names."""
    limits = summary.get("angle_limits_deg")
    if isinstance(limits, dict):
        try:
            lo = [math.radians(float(limits[a]["min"])) for a in AXES]
            hi = [math.radians(float(limits[a]["max"])) for a in AXES]
        except (KeyError, TypeError, ValueError):
            raise DataError(
                f"{run_dir}/summary.json: angle_limits_deg: needs min and max for {', '.join(AXES)}"
            ) from None
        return np.array(lo), np.array(hi)
    from motionbase.rigs import load_rig  # a run from before the summary carried its limits

    try:
        rig = load_rig(str(summary.get("rig")))
    except ConfigError as err:
        raise DataError(f"{run_dir}/summary.json: no angle_limits_deg, and its rig cannot be loaded: {err}") from None
    axes_ = getattr(rig, "axes", None)
    if axes_ is None:
        raise DataError(f"{run_dir}/summary.json: rig {summary.get('rig')!r} is not a rotary rig")
    return np.array([a.min_angle for a in axes_]), np.array([a.max_angle for a in axes_])


def _motion_and_panels(run_dir: Path, summary: dict) -> tuple[RotaryMotion | None, tuple[Panel, ...]]:
    """The animation and the interactive plots from ``manoeuvres.parquet``; (None, ()) for a run without it."""
    path = run_dir / SERIES_FILE
    if not path.is_file():
        return None, ()
    frame = read_table(path)
    t = columns(frame, ["t"], path)[:, 0]
    if len(t) == 0:
        return None, ()
    if np.any(np.diff(t) <= 0):
        raise DataError(f"{path}: column 't' must increase")
    if "manoeuvre" not in frame.columns:
        raise DataError(f"{path}: missing column 'manoeuvre'")
    reference = columns(frame, [f"ref_{a}" for a in AXES], path)
    angles = columns(frame, list(AXES), path)
    pwm = columns(frame, [f"pwm_{j + 1}" for j in range(3)], path)
    names = frame["manoeuvre"].astype(str).to_numpy()
    starts = np.flatnonzero(np.r_[True, names[1:] != names[:-1]])
    lo, hi = _limits(run_dir, summary)
    motion = RotaryMotion(
        t=t,
        angles=angles,
        angle_min=lo,
        angle_max=hi,
        reference=reference,
        segments=tuple((float(t[k]), str(names[k])) for k in starts),
    )
    ends = np.array([t[0], t[-1]])
    panels = [
        Panel(
            a,
            "deg",
            (
                Series("reference", np.degrees(reference[:, j]), REFERENCE_COLOUR, "dash"),
                Series("measured", np.degrees(angles[:, j]), MEASURED_COLOUR),
                Series("limit", np.degrees([lo[j]] * 2), LIMIT_COLOUR, "dot", group="limit", t=ends),
                Series("limit", np.degrees([hi[j]] * 2), LIMIT_COLOUR, "dot", group="limit", t=ends),
            ),
        )
        for j, a in enumerate(AXES)
    ]
    panels.append(
        Panel(
            "PWM (128 = 0 V)",
            "counts",
            tuple(Series(a, pwm[:, j], PWM_COLOURS[j]) for j, a in enumerate(AXES)),
        )
    )
    return motion, tuple(panels)


def _human_table(table: Table) -> Table:
    return Table(table.title, tuple(human_header(h) for h in table.header), table.rows, table.note, table.collapsed)


def _rotary_tables(run_dir: Path, summary: dict, axes: tuple[str, ...]) -> list[Table]:
    tables = []
    by_model = summary.get("fit_pct_by_model", {})
    orders, dead = summary.get("orders", {}), summary.get("deadband_counts", {})
    rows = []
    for a in axes:
        m, o, d = by_model.get(a, {}), orders.get(a, {}), dead.get(a, {})
        rows.append(
            (
                a,
                f"{o.get('na', '–')}, {o.get('nb', '–')}, {o.get('nk', '–')}",
                f"{num(d.get('positive'), '.1f')} / {num(d.get('negative'), '.1f')}",
                *(num(m.get(k), ".1f") for k in ("arx", "directional", "deadband_arx")),
                Cell(num(summary["fit_pct"].get(a), ".1f"), None),
            )
        )
    po = summary.get("paper_orders", {})
    tables.append(
        Table(
            "Identification: validation fit (%)",
            (
                "axis",
                "selected orders (na, nb, nk)",
                "dead-band + / − (counts)",
                f"linear ARX{(po.get('na'), po.get('nb'), po.get('nk'))}",
                "directional",
                "ARX + dead-band",
                "selected: ARX + dead-band",
            ),
            tuple(rows),
            "MATLAB compare fit of the simulated output on the multisine validation record; the selected "
            "model (orders by validation fit) is the one the gains are tuned on.",
        )
    )
    for stem, title in (
        ("table1", "Table 1 analogue: gains and step response"),
        ("table2", "Table 2 analogue: rate limits from voltage saturation (deg/s)"),
        ("manoeuvres", "Flight manoeuvres: tracking"),
    ):
        path = run_dir / f"{stem}.csv"
        if path.is_file():
            tables.append(_human_table(csv_table(path, title, md_note(run_dir / f"{stem}.md"))))
    tuning, gains = summary.get("tuning", {}), summary.get("gains", {})
    if tuning:
        rows = []
        for a in axes:
            tu, g = tuning.get(a, {}), gains.get(a, {})
            rows.append(
                (
                    a,
                    *(num(g.get(k), ".3g") for k in ("kp", "ki", "kd", "tau_f")),
                    verdict(tu.get("meets_spec"), "met", "not met"),
                    Cell(str(tu.get("reason", "–")), wrap=True),
                    str(tu.get("candidates", "–")),
                    str(tu.get("tried_on_rig", "–")),
                )
            )
        tables.append(
            Table(
                "Tuning (judged on the rig)",
                ("axis", "kp", "ki", "kd", "tau_f", "spec", "why these gains", "candidates", "tried on rig"),
                tuple(rows),
            )
        )
    bw = summary.get("bandwidth_hz", {})
    flight = summary.get("flight_reference", {})
    if bw or flight:
        rows = []
        for a in axes:
            b, f = bw.get(a, {}), flight.get(a, {})
            rows.append(
                (
                    a,
                    num(b.get("model"), ".3f"),
                    num(b.get("rig_chirp"), ".3f"),
                    num(f.get("rms_error_deg"), ".3f"),
                    num(f.get("max_error_deg"), ".3f"),
                    num(f.get("lag_s"), ".3f"),
                    num(f.get("rate_limited_s"), ".3f"),
                )
            )
        tables.append(
            Table(
                "Bandwidth and flight-like reference",
                (
                    "axis",
                    "−3 dB bandwidth, model (Hz)",
                    "−3 dB bandwidth, rig chirp (Hz)",
                    "rms error (deg)",
                    "max error (deg)",
                    "lag (s)",
                    "rate-limited (s)",
                ),
                tuple(rows),
                "Flight-like reference: a Schroeder multisine tracked in closed loop; "
                "a dash: no −3 dB crossing in the chirp's band.",
            )
        )
    return tables


def _is_rotary_rig_run(run_dir: Path, summary: dict | None) -> bool:
    """A run written before summaries carried a kind: its summary has the rotary study's results."""
    return summary is not None and {"fit_pct", "rate_limits_deg_s", "step"} <= set(summary)


register_run_kind("rotary-rig", rotary_rig_content, detect=_is_rotary_rig_run)
