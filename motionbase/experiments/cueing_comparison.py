"""Objective comparison of the cueing algorithms: Nahon & Reid (1990)'s study, made with models (issue 11, item 6).

Nahon & Reid (1990), "Simulator motion-drive algorithms: a designer's perspective", J. Guidance 13(2),
compared the classical, adaptive and optimal washouts with pilots.  This study compares motionbase's
cueing algorithms with the vestibular model in their place: every algorithm of :data:`ALGORITHMS` flies
every scenario of :data:`SCENARIOS` on one rig, through the one pipeline of
:mod:`motionbase.cueing.pipeline`, and is judged by the one cue score
(:func:`motionbase.cueing.quality.cue_score`: the pilot-perceived error in indifference thresholds, 0
perfect, 1 no better than a motionless simulator), the limit violations, the stroke it needs and what
one sample costs.

The experiment is data plus one function:

* :data:`SCENARIOS` — the built-in JSBSim flights (:mod:`motionbase.vehicle.jsbsim_flight`): take-off,
  turns, approach and landing, pitch and yaw manoeuvres;
* :data:`ALGORITHMS` — the compared algorithms (:class:`ComparedAlgorithm`): each a
  :func:`~motionbase.cueing.algorithm.load_cueing` spelling, with ``{rig}`` standing for the rig's name
  (the tuned washout and the MPC have one preset per rig), and, for the MPC, the reference mode
  (``dataclasses.replace(model, mode=...)``);
* :func:`run_cueing_comparison` — runs them and writes ``table.csv`` (:data:`TABLE_COLUMNS`),
  ``summary.json`` (``"kind": "cueing-comparison"``), ``perceived.parquet`` (:data:`PERCEIVED_COLUMNS`),
  the figures and ``report.html`` (:mod:`motionbase.experiments.cueing_comparison_report`).

What the issue asks the study to show (the *done-when* of issue 11, item 6) is in
:func:`done_when`: on every scenario the MPC with preview scores better than the classical washout of
paper 000 with no violation, and the tuned classical washout better than paper 000; ``summary.json``
records each as a boolean (``None`` when an algorithm it compares was not run).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import platform as _platform
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from motionbase.cueing import algorithm
from motionbase.cueing.perception import AXES, DEFAULT_MODEL, perceive, rest_output, vestibular_model
from motionbase.cueing.pipeline import CueRun, cue_run_from_platform, cue_summary
from motionbase.errors import ConfigError
from motionbase.io import SUMMARY_FILE, run_directory, write_atomic, write_json
from motionbase.motion import VehicleMotion, resample_uniform
from motionbase.platform.loader import load_stewart_rig
from motionbase.platform.rig import StewartRig
from motionbase.report import figures
from motionbase.vehicle.jsbsim_flight import SCENARIOS as BUILT_IN_SCENARIOS
from motionbase.vehicle.jsbsim_flight import list_scenarios, load_scenario

__all__ = [
    "ALGORITHMS",
    "ALGORITHM_NAMES",
    "DEFAULT_RIG",
    "DONE_WHEN",
    "KIND",
    "PERCEIVED_COLUMNS",
    "RIGS",
    "SCENARIOS",
    "TABLE_COLUMNS",
    "ComparedAlgorithm",
    "TimedRun",
    "comparison_row",
    "done_when",
    "load_model",
    "perceived_frame",
    "run_cueing_comparison",
    "select",
    "timed_cue_run",
    "winners",
    "write_figures",
    "write_table",
]

KIND = "cueing-comparison"
RIGS = ("electric-6dof", "hydraulic-6dof")
DEFAULT_RIG = "electric-6dof"
SAMPLE_RATE_HZ = 100.0  # the rate of every cue run; JSBSim integrates at 200 Hz under it
WARM_UP_SAMPLES = 10  # untimed samples before a timed cueing run (:func:`timed_cue_run`)

#: The study's flights, in the order of the table (built-in scenarios of :mod:`motionbase.vehicle.jsbsim_flight`).
SCENARIOS = ("b737-takeoff", "b737-turns", "b737-landing", "b737-pitch", "b737-yaw")


@dataclass(frozen=True)
class ComparedAlgorithm:
    """One column of the comparison: a cueing model by its :func:`~motionbase.cueing.algorithm.load_cueing` spelling.

    Attributes
    ----------
    name : str
        The algorithm's name in the table (``--algorithms``).
    spec : str
        ``ALGO[:PRESET]``; ``{rig}`` is replaced by the rig's name (a preset per rig).
    mode : str, optional
        The model's reference mode (field ``mode``, e.g. the MPC's ``"preview"`` or ``"causal"``), set with
        :func:`dataclasses.replace`; ``None`` leaves the model as loaded.
    description : str
    """

    name: str
    spec: str
    mode: str | None = None
    description: str = ""

    def spec_for(self, rig: str) -> str:
        """The spelling for the rig named ``rig``."""
        return self.spec.replace("{rig}", rig)


PAPER000, TUNED, OPTIMAL, MPC_PREVIEW, MPC_CAUSAL = (
    "classical-paper-000",
    "classical-tuned",
    "optimal",
    "mpc-preview",
    "mpc-causal",
)

ALGORITHMS: tuple[ComparedAlgorithm, ...] = (
    ComparedAlgorithm(PAPER000, "classical:paper-000", None, "classical washout, paper 000's parameters"),
    ComparedAlgorithm(TUNED, "classical:tuned-{rig}", None, "classical washout tuned for the rig"),
    ComparedAlgorithm(OPTIMAL, "optimal:lq-hexapod", None, "linear-quadratic optimal cueing (Telban & Cardullo)"),
    ComparedAlgorithm(MPC_PREVIEW, "mpc:{rig}", "preview", "model-predictive cueing, the flight's future known"),
    ComparedAlgorithm(MPC_CAUSAL, "mpc:{rig}", "causal", "model-predictive cueing, the present cue held (live)"),
)
ALGORITHM_NAMES = tuple(a.name for a in ALGORITHMS)

TABLE_COLUMNS = (
    "scenario",
    "algorithm",
    "score",
    "violations",
    "peak_stroke_use_pct",
    "us_per_step",
    *(f"perceived_corr_{axis}" for axis in AXES),
)

#: Columns of ``perceived.parquet``: per scenario the aircraft's (``algorithm = "aircraft"``) and each
#: algorithm's simulator cue as the pilot perceives it (:func:`motionbase.cueing.perception.perceive`),
#: deviation from the response at rest in 1 g; m/s² and rad/s, ``t`` in s from the flight's start.
PERCEIVED_COLUMNS = ("scenario", "algorithm", "t", *AXES)
AIRCRAFT = "aircraft"


# ----------------------------------------------------------------------------- choosing and loading


def select(names: Iterable[str] | None, known: Iterable[str], parameter: str) -> tuple[str, ...]:
    """``names`` checked against ``known`` (default: all of ``known``), in the given order, without repeats.

    Raises
    ------
    ConfigError
        A name not in ``known`` (``scenarios: unknown 'x' (known: ...)``), or an empty selection.

    Examples
    --------
    >>> select(["b", "a", "b"], ("a", "b", "c"), "letters")
    ('b', 'a')
    >>> select(["z"], ("a", "b"), "letters")
    Traceback (most recent call last):
    ...
    motionbase.errors.ConfigError: letters: unknown 'z' (known: a, b)
    """
    known = tuple(known)
    if names is None:
        return known
    chosen = tuple(dict.fromkeys(str(n).strip() for n in names))
    for name in chosen:
        if name not in known:
            raise ConfigError(f"{parameter}: unknown {name!r} (known: {', '.join(known)})")
    if not chosen:
        raise ConfigError(f"{parameter}: none chosen (known: {', '.join(known)})")
    return chosen


def load_model(entry: ComparedAlgorithm, rig_name: str, spec: str | None = None) -> Any:
    """The cueing model of ``entry`` for the rig named ``rig_name``: its spelling, or ``spec`` instead, and its mode.

    Raises
    ------
    ConfigError
        The model cannot be loaded (e.g. its algorithm is not registered), or ``entry.mode`` is set for a
        model without a ``mode`` field.
    """
    model = algorithm.load_cueing(spec if spec is not None else entry.spec_for(rig_name))
    if entry.mode is None:
        return model
    if not (dataclasses.is_dataclass(model) and "mode" in {f.name for f in dataclasses.fields(model)}):
        raise ConfigError(f"algorithms: {entry.name!r}: a {type(model).__name__} has no reference mode")
    return dataclasses.replace(model, mode=entry.mode)


# ----------------------------------------------------------------------------- one run


@dataclass(frozen=True, eq=False)
class TimedRun:
    """A cue run and what its cueing cost.

    Attributes
    ----------
    run : CueRun
    cueing_wall_s : float
        Wall time of the cueing algorithm's batch run alone, s.
    fallbacks : int or None
        Updates the algorithm replaced by a safe fallback (the MPC's ``failures``); ``None`` where it has none.
    """

    run: CueRun
    cueing_wall_s: float
    fallbacks: int | None

    @property
    def us_per_step(self) -> float:
        """Cueing wall time per sample, µs."""
        return 1e6 * self.cueing_wall_s / len(self.run.vehicle)


def timed_cue_run(vehicle: VehicleMotion, rig: StewartRig, model: Any) -> TimedRun:
    """:func:`motionbase.cueing.pipeline.run_cue` (trimmed), with the cueing algorithm's run timed apart.

    The same steps as ``run_cue`` (its second half is ``cue_run_from_platform``; a test checks the two
    agree), so that the time measured is the
    algorithm's alone, not that of the inverse kinematics and the limit check.  The algorithm first
    runs over the first :data:`WARM_UP_SAMPLES` samples, untimed, so that loading compiled kernels
    and building a solver (once per model and sample interval) are not counted as steps.

    Raises
    ------
    DataError
        The cueing produced a non-finite pose.
    """
    vehicle = resample_uniform(vehicle)
    model = algorithm.for_rig(model, rig)  # as run_cue: an algorithm that uses the rig's limits gets this rig's
    algorithm.run(model, vehicle.slice(slice(0, WARM_UP_SAMPLES)), trim=True)
    start = time.perf_counter()
    platform, state = algorithm.run(model, vehicle, trim=True, return_state=True)
    wall = time.perf_counter() - start
    fallbacks = getattr(state, "failures", None)
    return TimedRun(
        cue_run_from_platform(vehicle, rig, model, platform), wall, None if fallbacks is None else int(fallbacks)
    )


def comparison_row(scenario: str, name: str, timed: TimedRun) -> dict[str, Any]:
    """One row of the table (:data:`TABLE_COLUMNS`) and its extras (:func:`~motionbase.cueing.pipeline.cue_summary`).

    Extras: ``within_limits``, ``peak_velocity_use_pct``, ``peak_acceleration_use_pct`` (the largest
    actuator's), ``fallbacks``, ``samples``, ``duration_s``, ``cueing_wall_s``, ``cueing`` (the model's name).
    """
    summary = cue_summary(timed.run, source=f"jsbsim:{scenario}")
    quality = summary["cue_quality"]
    return {
        "scenario": scenario,
        "algorithm": name,
        "score": quality["score"],
        "violations": len(summary["violations"]),
        "peak_stroke_use_pct": max(summary["peak_stroke_use_pct"]),
        "us_per_step": timed.us_per_step,
        **{f"perceived_corr_{axis}": quality[axis]["perceived"]["correlation"] for axis in AXES},
        "within_limits": summary["within_limits"],
        "peak_velocity_use_pct": max(summary["peak_velocity_use_pct"]),
        "peak_acceleration_use_pct": max(summary["peak_acceleration_use_pct"]),
        "fallbacks": timed.fallbacks,
        "samples": summary["samples"],
        "duration_s": summary["duration_s"],
        "cueing_wall_s": timed.cueing_wall_s,
        "cueing": summary["cueing"]["name"],
    }


# ----------------------------------------------------------------------------- verdicts


def _score(row: dict) -> float:
    return math.inf if row["score"] is None else float(row["score"])


def winners(rows: list[dict]) -> dict[str, str | None]:
    """Per scenario, the algorithm with the lowest score among those within the rig's limits (``None``: none was).

    Examples
    --------
    >>> rows = [dict(scenario="s", algorithm="a", score=0.5, violations=0),
    ...         dict(scenario="s", algorithm="b", score=0.2, violations=3),
    ...         dict(scenario="s", algorithm="c", score=0.4, violations=0)]
    >>> winners(rows)
    {'s': 'c'}
    """
    out: dict[str, str | None] = {}
    for row in rows:
        out.setdefault(row["scenario"], None)
    for scenario in out:
        valid = [r for r in rows if r["scenario"] == scenario and r["violations"] == 0 and r["score"] is not None]
        out[scenario] = min(valid, key=_score)["algorithm"] if valid else None
    return out


def _beats_everywhere(rows: list[dict], challenger: str, reference: str, *, clean: bool) -> bool | None:
    """Whether ``challenger`` scores below ``reference`` on every scenario (and, if ``clean``, has no violation).

    ``None`` when either was not run on some scenario of the rows.
    """
    by = {(r["scenario"], r["algorithm"]): r for r in rows}
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    if not scenarios or any((s, a) not in by for s in scenarios for a in (challenger, reference)):
        return None
    return all(
        _score(by[s, challenger]) < _score(by[s, reference]) and (not clean or by[s, challenger]["violations"] == 0)
        for s in scenarios
    )


#: The keys of :func:`done_when`, as written to ``summary.json``.
DONE_WHEN = ("mpc_preview_beats_paper000_everywhere", "tuned_beats_paper000_everywhere", "zero_violations_everywhere")


def done_when(rows: list[dict]) -> dict[str, bool | None]:
    """The booleans of issue 11's done-when, from the table's rows.

    ``mpc_preview_beats_paper000_everywhere``: on every scenario MPC (preview) scores lower than the
    classical washout of paper 000, with zero violations; ``tuned_beats_paper000_everywhere``: the tuned
    classical washout scores lower than paper 000 on every scenario; ``zero_violations_everywhere``: no
    run of the table violates a limit.  ``None``: an algorithm compared was not run.

    Examples
    --------
    >>> rows = [dict(scenario="s", algorithm=PAPER000, score=0.8, violations=0),
    ...         dict(scenario="s", algorithm=MPC_PREVIEW, score=0.6, violations=0)]
    >>> done_when(rows)
    {'mpc_preview_beats_paper000_everywhere': True, 'tuned_beats_paper000_everywhere': None, \
'zero_violations_everywhere': True}
    """
    return {
        "mpc_preview_beats_paper000_everywhere": _beats_everywhere(rows, MPC_PREVIEW, PAPER000, clean=True),
        "tuned_beats_paper000_everywhere": _beats_everywhere(rows, TUNED, PAPER000, clean=False),
        "zero_violations_everywhere": all(r["violations"] == 0 for r in rows) if rows else None,
    }


# ----------------------------------------------------------------------------- perceived cues and figures


def _perceived(model: Any, motion: VehicleMotion, rest: np.ndarray) -> np.ndarray:
    p = perceive(model, motion)
    return np.concatenate([p.specific_force, p.angular_velocity], axis=1) - rest


def perceived_frame(runs: Mapping[str, Mapping[str, CueRun]], perception: str = DEFAULT_MODEL) -> pd.DataFrame:
    """The perceived cues of every run, stacked (:data:`PERCEIVED_COLUMNS`): per scenario the aircraft, then the runs.

    ``runs`` maps scenario → algorithm → run.  The vestibular model is the cue score's
    (:data:`motionbase.cueing.perception.DEFAULT_MODEL`).
    """
    model = vestibular_model(perception)
    rest = rest_output(model)
    frames = []
    for scenario, by_algorithm in runs.items():
        first = next(iter(by_algorithm.values()))
        t = first.vehicle.t - first.vehicle.t[0]
        series = {AIRCRAFT: _perceived(model, first.vehicle, rest)}
        series.update({name: _perceived(model, run.cue, rest) for name, run in by_algorithm.items()})
        for name, values in series.items():
            frame = pd.DataFrame({"scenario": scenario, "algorithm": name, "t": t})
            for j, axis in enumerate(AXES):
                frame[axis] = values[:, j]
            frames.append(frame)
    if not frames:
        return pd.DataFrame(columns=list(PERCEIVED_COLUMNS))
    return pd.concat(frames, ignore_index=True)


_AXIS_TITLES = {
    "fx": "perceived f_x (m/s²)",
    "fy": "perceived f_y (m/s²)",
    "fz": "perceived f_z (m/s²)",
    "p": "perceived p (deg/s)",
    "q": "perceived q (deg/s)",
    "r": "perceived r (deg/s)",
}


def _cue_figure(frame: pd.DataFrame, scenario: str, rows: list[dict], rig_name: str):
    fig = figures.new_figure((14, 7))
    axes = fig.subplots(2, 3, sharex=True)
    scores = {r["algorithm"]: r for r in rows if r["scenario"] == scenario}
    for name, group in frame.groupby("algorithm", sort=False):
        aircraft = name == AIRCRAFT
        row = scores.get(str(name))
        label = "aircraft" if aircraft else f"{name} ({row['score']:.3f})" if row and row["score"] is not None else name
        style = dict(color="0.2", lw=2.0, zorder=3) if aircraft else dict(lw=1.0)
        for ax, axis in zip(axes.flat, AXES):
            scale = 1.0 if axis.startswith("f") else 180.0 / math.pi
            ax.plot(group["t"], scale * group[axis], label=label, **style)
    for ax, axis in zip(axes.flat, AXES):
        ax.set_title(_AXIS_TITLES[axis], fontsize=10)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(f"{scenario} on {rig_name}: perceived aircraft vs simulator (deviation from rest; score in legend)")
    return fig


def _score_figure(rows: list[dict], rig_name: str):
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    names = list(dict.fromkeys(r["algorithm"] for r in rows))
    by = {(r["scenario"], r["algorithm"]): r for r in rows}
    fig = figures.new_figure((max(8.0, 1.8 * len(scenarios) + 3), 4.5))
    ax = fig.subplots()
    width = 0.8 / max(1, len(names))
    x = np.arange(len(scenarios))
    for k, name in enumerate(names):
        offset = (k - (len(names) - 1) / 2) * width
        present = [(s, name) in by and by[s, name]["score"] is not None for s in scenarios]
        heights = [_score(by[s, name]) if ok else 0.0 for s, ok in zip(scenarios, present)]
        bars = ax.bar(x + offset, heights, width, label=name)
        for bar, s in zip(bars, scenarios):
            if (s, name) in by and by[s, name]["violations"]:
                bar.set_hatch("xx")
                ax.annotate(
                    f"{by[s, name]['violations']}✗",
                    (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                    ha="center",
                    va="bottom",
                    fontsize=7,
                    color="tab:red",
                )
    ax.axhline(1.0, color="0.4", ls="--", lw=1, label="motionless simulator")
    ax.set_xticks(x, scenarios)
    ax.set_ylabel("cue score (0 perfect, lower is better)")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8, ncol=3)
    ax.set_title(f"cue score by scenario on {rig_name} (hatched, ✗: limit violations)")
    return fig


def write_figures(out_dir: Path, frame: pd.DataFrame, rows: list[dict], rig_name: str) -> list[str]:
    """``score_by_scenario.png`` and, per scenario, ``cues_<scenario>.png``; returns the file names."""
    written = []
    if rows:
        written += figures.save(_score_figure(rows, rig_name), out_dir / "score_by_scenario.png")
    for scenario, group in frame.groupby("scenario", sort=False):
        written += figures.save(_cue_figure(group, str(scenario), rows, rig_name), out_dir / f"cues_{scenario}.png")
    return [p.name for p in written]


def _csv_value(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    return value


def write_table(path: Path, rows: list[dict]) -> Path:
    """``table.csv``: the columns :data:`TABLE_COLUMNS`, one row per scenario × algorithm (blank: undefined)."""

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=TABLE_COLUMNS, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow({k: _csv_value(r[k]) for k in TABLE_COLUMNS})

    return write_atomic(path, write)


# ----------------------------------------------------------------------------- the experiment


def _positive(name: str, value: float | None, unit: str) -> float | None:
    """``value`` as a positive finite float (``None`` stays ``None``)."""
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f"{name}: must be a positive number of {unit}, got {value!r}")
    return v


def _run_all(
    scenarios: tuple[str, ...],
    models: dict[str, Any],
    rig: StewartRig,
    sample_rate_hz: float,
    duration_s: float | None,
    progress: Callable[[str, float], None],
) -> tuple[list[dict], dict[str, dict[str, CueRun]]]:
    """Fly each scenario once and cue it with every model: the table's rows and the runs by scenario and name."""
    rows: list[dict] = []
    runs: dict[str, dict[str, CueRun]] = {}
    total, done = len(scenarios) * (len(models) + 1), 0
    for scenario in scenarios:
        progress(f"{scenario}: flying", done / total)
        vehicle = load_scenario(scenario, sample_rate_hz, duration_s)
        done += 1
        runs[scenario] = {}
        for name, model in models.items():
            progress(f"{scenario}: {name}", done / total)
            timed = timed_cue_run(vehicle, rig, model)
            runs[scenario][name] = timed.run
            rows.append(comparison_row(scenario, name, timed))
            done += 1
    return rows, runs


def _algorithm_record(entry: ComparedAlgorithm, model: Any, rig_name: str, spec: str | None) -> dict[str, Any]:
    """What ``summary.json`` records of one compared algorithm (a stand-in ``spec`` named as such)."""
    return {
        "name": entry.name,
        "spec": spec if spec is not None else entry.spec_for(rig_name),
        "stand_in_for": entry.spec_for(rig_name) if spec is not None else None,
        "mode": entry.mode,
        "description": entry.description,
        "cueing": algorithm.describe(model),
    }


def _run_length(rows: list[dict], scenario: str) -> float | None:
    return next((r["duration_s"] for r in rows if r["scenario"] == scenario), None)


def _no_progress(stage: str, fraction: float) -> None:
    pass


def run_cueing_comparison(
    out_dir: str | Path,
    *,
    rig: str = DEFAULT_RIG,
    scenarios: Iterable[str] | None = None,
    algorithms: Iterable[str] | None = None,
    duration_s: float | None = None,
    specs: Mapping[str, str] | None = None,
    sample_rate_hz: float = SAMPLE_RATE_HZ,
    progress: Callable[[str, float], None] | None = None,
    report: bool = True,
    force: bool = False,
) -> dict[str, Any]:
    """Run every algorithm on every scenario on one rig; write the table, the figures, the summary and the report.

    Parameters
    ----------
    out_dir : folder to write ``table.csv``, ``summary.json``, ``perceived.parquet``, the figures and
        ``report.html`` to.
    rig : the rig (a preset name or a TOML file); ``{rig}`` in the algorithms' spellings is its name.
    scenarios : names of the scenarios (default :data:`SCENARIOS`; any of
        :func:`motionbase.vehicle.jsbsim_flight.list_scenarios`).
    algorithms : names of the algorithms (default all of :data:`ALGORITHM_NAMES`), in the table's order.
    duration_s : cap on each scenario's length, s (default each scenario's own).
    specs : algorithm name → a ``load_cueing`` spelling to use instead of the entry's (e.g. a stand-in
        while a preset is being written); recorded in the summary.
    sample_rate_hz : rate of the flights and the cueing, Hz.
    progress : optional callable(stage, fraction of the whole study).
    report : also write ``report.html`` (:func:`motionbase.report.build.build_report`).
    force : replace an existing run in ``out_dir`` (:func:`motionbase.io.run_directory`; else it is refused).

    Returns
    -------
    dict
        The summary written to ``summary.json``: ``rig``, ``scenarios``, ``algorithms`` (each with its
        spelling, mode and :func:`~motionbase.cueing.algorithm.describe`), ``rows`` (the table with extras,
        :func:`comparison_row`), ``winners`` (:func:`winners`) and the booleans of :func:`done_when`.

    Raises
    ------
    ConfigError
        An unknown scenario or algorithm (``scenarios: unknown 'x' (known: ...)``), a ``specs`` key that is
        no chosen algorithm, a cueing model that cannot be loaded, a bad duration or rate, an unusable
        ``out_dir``.
    """
    chosen_scenarios = select(scenarios, SCENARIOS if scenarios is None else list_scenarios(), "scenarios")
    chosen = select(algorithms, ALGORITHM_NAMES, "algorithms")
    specs = dict(specs or {})
    for name in specs:
        if name not in chosen:
            raise ConfigError(f"specs: {name!r} is not a chosen algorithm (chosen: {', '.join(chosen)})")
    duration = _positive("duration_s", duration_s, "seconds")
    rate = _positive("sample_rate_hz", sample_rate_hz, "Hz")
    with run_directory(out_dir, force=force) as out:
        rig_model = load_stewart_rig(rig)
        entries = [next(a for a in ALGORITHMS if a.name == name) for name in chosen]
        # Loaded before flying (a bad spelling fails at once) and bound to the rig once (a solver is built once).
        models = {
            e.name: algorithm.for_rig(load_model(e, rig_model.name, specs.get(e.name)), rig_model) for e in entries
        }
        progress = progress or _no_progress
        started = time.perf_counter()
        rows, runs = _run_all(chosen_scenarios, models, rig_model, rate, duration, progress)
        wall = time.perf_counter() - started
        progress("figures", 1.0)
        write_table(out / "table.csv", rows)
        frame = perceived_frame(runs)
        write_atomic(out / "perceived.parquet", lambda tmp: frame.to_parquet(tmp, index=False))
        summary = {
            "kind": KIND,
            "experiment": "cueing-comparison (issue 11 item 6; after Nahon & Reid 1990)",
            "rig": rig_model.name,
            "sample_rate_hz": rate,
            "duration_cap_s": duration,
            "perception": DEFAULT_MODEL,
            "scenarios": [
                {"name": s, "description": BUILT_IN_SCENARIOS[s].description, "duration_s": _run_length(rows, s)}
                for s in chosen_scenarios
            ],
            "algorithms": [_algorithm_record(e, models[e.name], rig_model.name, specs.get(e.name)) for e in entries],
            "columns": list(TABLE_COLUMNS),
            "rows": rows,
            "winners": winners(rows),
            **done_when(rows),
            "simulation_wall_s": wall,
            "figures": write_figures(out, frame, rows, rig_model.name),
            "python": _platform.python_version(),
        }
        write_json(out / SUMMARY_FILE, summary)
        if report:
            from motionbase.report.build import build_report

            build_report(out)
        return summary
