"""Paper 002's error sources drawn together: a Monte-Carlo study of the model-based controller (issue 12).

Paper 002's Table 1 changes one thing at a time (cases A–M).  This study draws every error source
of the machine at once from a documented spread (:data:`SPREADS`): payload mass and inertia,
Coulomb, viscous and stiction friction, servovalve flow gain and supply pressure, the joint
positions of the geometry and the noise on the measured lengths.  Each draw (a *sample*) is run
under case F's controller (friction compensated, platform mass corrected) and under the
uncorrected one (case D's: friction neglected, no mass correction), on the same machine and the
same sensor noise (paired), through the sweep engine (:func:`motionbase.sweep.engine.run_sweep`,
run kind ``"hydraulic"`` of :mod:`motionbase.sweep.hydraulic_run`: the controller models the
nominal machine, the plant is the drawn one).

:func:`run_hydraulic_montecarlo` writes ``variants.parquet`` (one row per run, the engine's),
``summary.json`` (``"kind": "hydraulic-montecarlo"``: e_p and e_v percentiles p50/p90/p99 per
controller, the fraction of runs over a tolerance, the sensitivity ranking of the drawn parameters
per controller, the paired gains of the corrections, the spreads and their reasons, and the
engine's counts), the figures of :mod:`motionbase.experiments.hydraulic_montecarlo_report` and
``report.html``.  The statistics and their estimators are in
:mod:`motionbase.experiments.hydraulic_montecarlo_analysis`.

What it answers: the sensitivity ranking under F says which error, corrected next (known
exactly), would cut the spread of the control error most (a first-order index is that expected
share of the variance, Saltelli et al. 2008 §1.2.15); the ranking under D says what the
uncorrected controller suffers from; the paired difference D − F says what F's two corrections buy
over the whole spread, not at the nominal machine alone.
"""

from __future__ import annotations

import json
import math
import platform as _platform
import shutil
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from motionbase.errors import ConfigError
from motionbase.experiments import hydraulic_montecarlo_analysis as analysis
from motionbase.hydraulic.plants import PlantKind
from motionbase.io import SUMMARY_FILE, run_directory, write_text
from motionbase.sweep.hydraulic_run import CONTROLLERS as CONTROLLER_CHOICES

__all__ = [
    "CONTROLLERS",
    "DEFAULT_DURATION_S",
    "DEFAULT_VARIANTS",
    "ENGINE_COUNTS",
    "KIND",
    "PLANTS",
    "REFERENCE_CONTROLLER",
    "SPREADS",
    "TOLERANCE_MM",
    "TOLERANCE_REASON",
    "Spread",
    "answer",
    "run_hydraulic_montecarlo",
    "spreads_holding",
    "study_spec",
    "study_summary",
]

#: The run kind of the study's directory (``summary.json``'s ``"kind"``).
KIND = "hydraulic-montecarlo"
PLANTS = tuple(k.value for k in PlantKind)
#: Controllers run on every draw: case F's (both corrections) and the uncorrected one (case D's).
CONTROLLERS = ("F", "D")
#: The controller the paired differences are taken against.
REFERENCE_CONTROLLER = "D"
DEFAULT_VARIANTS = 200
DEFAULT_DURATION_S = 10.0

#: Default tolerance on e_p, mm.
TOLERANCE_MM = 1.0
TOLERANCE_REASON = (
    "e_p > 1 mm: an actuator error of 1 mm rms moves the platform by about as much and tilts it by "
    "≈0.05° (legs ≈1.2 m apart), below what a pilot perceives as a false cue; it is ≈2.5× case F's "
    "error on the nominal machine (≈0.4 mm) and ≈1/20 of the uncorrected controller's (≈19 mm), so it "
    "separates a controller that holds its accuracy over the spread from one that does not."
)


@dataclass(frozen=True)
class Spread:
    """The documented spread of one error source: its distribution and why.

    Attributes
    ----------
    source : the error source, in paper 002's terms (payload, friction, valve, geometry, sensor).
    distribution : the sweep spec's table (:mod:`motionbase.sweep.spec`): ``{"distribution":
        "normal", "mean", "sd", "min", "max"}``, ``{"distribution": "uniform", "low", "high"}`` or
        ``{"distribution": "lognormal", "median", "sigma", "min", "max"}``; bounded ones are truncated.
    unit : the parameter's unit (``""``: a factor on the nominal value).
    nominal : the value the controller assumes.
    reason : one line: why this spread.
    """

    source: str
    distribution: Mapping[str, float | str]
    unit: str
    nominal: float
    reason: str

    def to_dict(self) -> dict[str, object]:
        """JSON-ready: the fields, the distribution as a plain dict."""
        return {
            "source": self.source,
            "distribution": dict(self.distribution),
            "unit": self.unit,
            "nominal": self.nominal,
            "reason": self.reason,
        }


def _normal(mean: float, sd: float, lo: float, hi: float) -> dict[str, float | str]:
    return {"distribution": "normal", "mean": mean, "sd": sd, "min": lo, "max": hi}


def _lognormal(median: float, sigma: float, lo: float, hi: float) -> dict[str, float | str]:
    return {"distribution": "lognormal", "median": median, "sigma": sigma, "min": lo, "max": hi}


def _uniform(low: float, high: float) -> dict[str, float | str]:
    return {"distribution": "uniform", "low": low, "high": high}


#: The spread of each error source: realistic values for an industrial electrohydraulic simulator
#: platform (the hydraulic-6dof rig: 300 kg platform, 50 kg nominal payload, 0.5 m stroke, 21 MPa).
SPREADS: dict[str, Spread] = {
    "payload_mass_kg": Spread(
        "payload",
        _normal(50.0, 10.0, 20.0, 80.0),
        "kg",
        50.0,
        "The controller is tuned to an average payload (paper 002 §6); occupants, instructor seats and "
        "fitted equipment move it by ±10 kg (1 sd) around the 50 kg nominal; truncated to 20–80 kg.",
    ),
    "payload_inertia_scale": Spread(
        "payload",
        _lognormal(1.0, 0.2, 0.5, 2.0),
        "",
        1.0,
        "Where the payload's mass sits (seats, occupants) is known from CAD to about ±20 %; "
        "positive and multiplicative, hence lognormal; truncated to ×0.5–×2.",
    ),
    "friction_coulomb_scale": Spread(
        "friction",
        _lognormal(1.0, 0.3, 0.3, 3.0),
        "",
        1.0,
        "Seal friction changes with oil temperature, pressure, seal wear and break-in by tens of % "
        "(paper 002: friction parameters are hard to measure and time-varying); σ = 0.3 puts cases H "
        "and I's ×0.5 and ×1.5 near the 1st and 91st percentiles.",
    ),
    "friction_viscous_scale": Spread(
        "friction",
        _lognormal(1.0, 0.3, 0.3, 3.0),
        "",
        1.0,
        "Viscous friction follows the oil's viscosity, which changes by a few % per kelvin; a power "
        "unit that holds its oil within ±5 K of its set point keeps it within ≈±30 % (1 sd).",
    ),
    "friction_stiction_scale": Spread(
        "friction",
        _lognormal(1.0, 0.4, 0.2, 4.0),
        "",
        1.0,
        "The breakaway excess F_S − F_C is the least repeatable friction level: it grows with the "
        "time a seal has dwelt at rest and with its lubrication, so its spread is wider (σ = 0.4).",
    ),
    "valve_flow_gain_scale": Spread(
        "valve",
        _normal(1.0, 0.02, 0.94, 1.06),
        "",
        1.0,
        "The controller inverts each valve's force map, so a commissioned machine has each valve's flow "
        "gain measured (a flow-curve test) rather than the catalogue's ±10 %; spool-edge wear and oil "
        "temperature leave ≈±4 % (2 sd): sd 2 %, truncated at ±3 sd.",
    ),
    "supply_pressure_scale": Spread(
        "valve",
        _normal(1.0, 0.03, 0.9, 1.1),
        "",
        1.0,
        "A pressure-compensated pump with accumulators holds p_S within a few % of its 21 MPa set "
        "point, sagging under peak flow; sd 3 %, truncated to ±10 %.",
    ),
    "joint_error_mm": Spread(
        "geometry",
        _uniform(0.0, 2.0),
        "mm",
        0.0,
        "Rms error of the 36 joint-centre coordinates: ≈0 for a kinematically calibrated machine, up to "
        "≈2 mm from machining and welding tolerances of an uncalibrated frame; the rms itself is not "
        "known, hence uniform (case J's 1 % scaling is ≈10 mm, far outside).",
    ),
    "length_noise_um": Spread(
        "sensor",
        _uniform(0.0, 20.0),
        "µm",
        0.0,
        "Sd of the noise on the measured lengths: magnetostrictive transducers resolve 1–2 µm, a 16-bit "
        "analogue chain over the 0.5 m stroke quantises at 7.6 µm, and interference adds more; "
        "uniform up to 20 µm.",
    ),
}


def spreads_holding(hold: Sequence[str]) -> dict[str, Spread]:
    """:data:`SPREADS` without the error sources in ``hold`` (held at their nominal values: corrected).

    ``hold`` names sources (``payload``, ``friction``, ``valve``, ``geometry``, ``sensor``) or single
    parameters (``valve_flow_gain_scale``).

    Raises
    ------
    ConfigError
        A name is neither, or nothing would be left to draw.
    """
    sources = {spread.source for spread in SPREADS.values()}
    for name in hold:
        if name not in sources and name not in SPREADS:
            raise ConfigError(
                f"hold: {name!r} is not an error source ({', '.join(sorted(sources))}) nor a drawn parameter"
            )
    kept = {k: v for k, v in SPREADS.items() if k not in hold and v.source not in hold}
    if not kept:
        raise ConfigError("hold: every error source is held; nothing would be drawn")
    return kept


#: The engine's counts ``summary.json`` keeps (those it writes; the rest of its summary goes under ``"sweep"``).
ENGINE_COUNTS = (
    "status",
    "variants",
    "ok",
    "failed",
    "missing",
    "reused",
    "computed",
    "wall_s",
    "variants_per_s",
    "scheduler",
    "workers",
)


def study_spec(
    *,
    variants: int = DEFAULT_VARIANTS,
    duration_s: float = DEFAULT_DURATION_S,
    seed: int = 0,
    plant: str = "analytic",
    controllers: Sequence[str] = CONTROLLERS,
    spreads: Mapping[str, Spread] | None = None,
) -> dict:
    """The study as a sweep spec document (:meth:`motionbase.sweep.spec.SweepSpec.from_dict`).

    Parameters
    ----------
    variants : Monte-Carlo draws; each runs under every controller.
    duration_s : length of each run, s.
    seed : the seed every draw derives from.
    plant : ``"analytic"`` or ``"mujoco"``.
    controllers : Table 1 controllers to run every draw under (grid ``controller``).
    spreads : the error sources' spreads (default :data:`SPREADS`).

    Returns
    -------
    dict
        ``{"seed", "base", "grid", "montecarlo"}``.
    """
    spreads = SPREADS if spreads is None else spreads
    return {
        "seed": int(seed),
        "base": {"kind": "hydraulic", "plant": plant, "duration_s": float(duration_s)},
        "grid": {"controller": list(controllers)},
        "montecarlo": {
            "samples": int(variants),
            "parameters": {name: dict(s.distribution) for name, s in spreads.items()},
        },
    }


def study_summary(
    table: pd.DataFrame,
    *,
    parameters: Sequence[str] = tuple(SPREADS),
    tolerance_mm: float = TOLERANCE_MM,
    reference: str = REFERENCE_CONTROLLER,
    bins: int = analysis.DEFAULT_BINS,
    bootstrap: int = analysis.DEFAULT_BOOTSTRAP,
    seed: int = 0,
) -> dict:
    """The study's statistics from its table (the contents of ``variants.parquet``).

    Parameters
    ----------
    table : one row per run (``controller``, ``sample``, the drawn parameters, the metrics, ``status``).
    parameters : the drawn parameters to rank.
    tolerance_mm : the e_p tolerance, mm.
    reference : the controller the paired differences are taken against.
    bins, bootstrap, seed : the sensitivity estimator's (:func:`analysis.rank_parameters`).

    Returns
    -------
    dict
        ``runs`` (per controller: runs, ok, failed), ``percentiles``, ``fraction_over_tolerance``,
        ``sensitivity``, ``sensitivity_by_source`` (the error sources' grouped indices,
        :func:`analysis.source_sensitivity`), ``most_important`` (per controller and metric, the top-ranked parameter),
        ``paired`` (what each controller buys over ``reference``); non-finite numbers as ``None``.
    """
    metrics = analysis.METRICS
    ok = analysis.ok_rows(table, metrics)
    runs = {}
    for name, g in table.groupby("controller", sort=False):
        n_ok = int(ok.index.isin(g.index).sum())
        runs[str(name)] = {"runs": int(len(g)), "ok": n_ok, "failed": int(len(g) - n_ok)}
    sens = analysis.sensitivity(table, parameters, metrics, bins=bins, bootstrap=bootstrap, seed=seed)
    most = {
        c: {
            m: (ranking[0]["parameter"] if ranking and math.isfinite(ranking[0]["index"]) else None)
            for m, ranking in per.items()
        }
        for c, per in sens.items()
    }
    out = {
        "runs": runs,
        "percentiles": analysis.percentiles(table, metrics),
        "tolerance_mm": float(tolerance_mm),
        "fraction_over_tolerance": analysis.fraction_over(table, tolerance_mm, metric="e_p_mm"),
        "sensitivity": sens,
        "sensitivity_by_source": analysis.source_sensitivity(table, _sources(parameters), metrics),
        "most_important": most,
        "reference_controller": reference,
        "paired": analysis.paired_differences(
            table, parameters, metrics, reference=reference, bins=bins, bootstrap=bootstrap, seed=seed
        ),
    }
    clean = analysis.finite_or_none(out)
    clean["answer"] = answer(clean)  # type: ignore[index]
    return clean  # type: ignore[return-value]


def _sources(parameters: Sequence[str]) -> dict[str, list[str]]:
    """The drawn parameters grouped by their error source (:attr:`Spread.source`), in :data:`SPREADS` order."""
    out: dict[str, list[str]] = {}
    for name in parameters:
        out.setdefault(SPREADS[name].source if name in SPREADS else name, []).append(name)
    return out


def _share(value: float | None) -> str:
    return "–" if value is None else f"{100 * value:.0f} %"


def answer(stats: Mapping) -> list[str]:
    """The study's answer in words, from :func:`study_summary`'s statistics: which error matters most
    under each controller (its first-order index on e_p), and what the corrections buy draw by draw.

    Parameters
    ----------
    stats : ``sensitivity``, ``paired``, ``reference_controller`` as :func:`study_summary` returns them.

    Returns
    -------
    list of str
        One sentence per controller, then one per paired comparison.
    """
    lines = []
    for c, per in (stats.get("sensitivity") or {}).items():
        ranking = [r for r in (per.get("e_p_mm") or []) if r.get("index") is not None]
        if not ranking:
            lines.append(f"Under {c}: too few runs to rank the errors.")
            continue
        top, rest = ranking[0], ranking[1:3]
        noise = top.get("noise_floor")
        text = f"Under {c}, {top['parameter']} alone explains {_share(top['index'])} of e_p's variance"
        if rest:
            text += " (next: " + ", ".join(f"{r['parameter']} {_share(r['index'])}" for r in rest) + ")"
        if top.get("above_noise") is False:
            text += f", not above the noise floor of {_share(noise)}: no error stands out"
        else:
            text += ": knowing it exactly would cut the spread of e_p most"
        lines.append(text + ".")
    for c, per in (stats.get("sensitivity_by_source") or {}).items():
        ranking = [r for r in (per.get("e_p_mm") or []) if r.get("index") is not None]
        if len(ranking) > 1:
            top, rest = ranking[0], ranking[1:3]
            lines.append(
                f"Under {c}, by error source (its parameters together): {top['source']} explains "
                f"{_share(top['index'])} of e_p's variance (next: "
                + ", ".join(f"{r['source']} {_share(r['index'])}" for r in rest)
                + f"): correcting the {top['source']} pays most."
            )
    ref = stats.get("reference_controller", REFERENCE_CONTROLLER)
    for c, per in (stats.get("paired") or {}).items():
        d = per.get("e_p_mm") or {}
        if d.get("p50") is None:
            continue
        text = (
            f"{ref} − {c}: the corrections change e_p by a median {d['p50']:.3g} mm per draw "
            f"(p10 {d['p10']:.3g}, p90 {d['p90']:.3g} mm); {c} is better on {_share(d['better_fraction'])} of draws"
        )
        top = next((r for r in d.get("sensitivity") or [] if r.get("index") is not None), None)
        if top is not None and top.get("above_noise"):
            rho = top.get("spearman")
            trend = ""
            if rho is not None and abs(rho) >= 0.3:
                trend = f"; the larger {top['parameter']}, the {'more' if rho > 0 else 'less'} they buy"
            text += f"; how much is decided by {top['parameter']} (index {top['index']:.2f}{trend})"
        lines.append(text + ".")
    return lines


def _check(
    variants: int, duration_s: float, seed: int, plant: str, controllers: Sequence[str], tolerance_mm: float
) -> tuple[str, ...]:
    if isinstance(variants, bool) or not isinstance(variants, int) or variants < 1:
        raise ConfigError(f"variants: must be a whole number ≥ 1, got {variants!r}")
    if (
        isinstance(duration_s, bool)
        or not isinstance(duration_s, (int, float))
        or not (math.isfinite(duration_s) and duration_s > 0)
    ):
        raise ConfigError(f"duration_s: must be > 0 s, got {duration_s!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed: must be a whole number ≥ 0, got {seed!r}")
    if plant not in PLANTS:
        raise ConfigError(f"plant: must be one of {', '.join(PLANTS)}, got {plant!r}")
    if (
        isinstance(tolerance_mm, bool)
        or not isinstance(tolerance_mm, (int, float))
        or not (math.isfinite(tolerance_mm) and tolerance_mm >= 0)
    ):
        raise ConfigError(f"tolerance_mm: must be a finite number ≥ 0 (mm), got {tolerance_mm!r}")
    names = tuple(str(c).strip().upper() for c in controllers)
    if not names:
        raise ConfigError("controllers: must name at least one controller")
    unknown = [n for n in names if n not in CONTROLLER_CHOICES]
    if unknown:
        raise ConfigError(f"controllers: unknown controller {unknown[0]!r}; they are {', '.join(CONTROLLER_CHOICES)}")
    if len(set(names)) != len(names):
        raise ConfigError(f"controllers: a controller is named twice in {', '.join(names)}")
    return names


def _engine_progress(progress: Callable[[str, float], None] | None) -> Callable[..., None] | None:
    """The engine's progress callback as the experiment's ``progress(stage, fraction)``."""
    if progress is None:
        return None

    def report(done: int, total: int, *_: object) -> None:
        fraction = done / total if total else 1.0
        progress(f"runs {done}/{total}", min(max(fraction, 0.0), 1.0) * 0.95)

    return report


def run_hydraulic_montecarlo(
    out_dir: str | Path,
    *,
    variants: int = DEFAULT_VARIANTS,
    duration_s: float = DEFAULT_DURATION_S,
    seed: int = 0,
    plant: str = "analytic",
    controllers: Sequence[str] = CONTROLLERS,
    spreads: Mapping[str, Spread] | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    tolerance_mm: float = TOLERANCE_MM,
    progress: Callable[[str, float], None] | None = None,
    report: bool = True,
    force: bool = False,
) -> dict:
    """Run the Monte-Carlo study and write its table, summary, figures and report.

    Parameters
    ----------
    out_dir : folder for ``variants.parquet``, ``summary.json`` (``"kind": "hydraulic-montecarlo"``),
        the figures and ``report.html``; when it holds a previous run (replaced with ``force``), the
        variants it computed with the same key are reused by the engine.
    variants : Monte-Carlo draws of the machine; each runs under every controller (so
        ``variants × len(controllers)`` runs).
    duration_s : length of each run along paper 002's eq. 53 trajectory, s.
    seed : the seed the draws, joint errors and sensor noise derive from.
    plant : ``"analytic"`` (fast) or ``"mujoco"``.
    controllers : Table 1 controllers each draw runs under (default F and the uncorrected D).
    spreads : the error sources drawn and their spreads (default :data:`SPREADS`); leave one out to
        study the machine with that error corrected (held at its nominal value).
    scheduler : address of a Dask scheduler (``tcp://HOST:PORT``); default a local cluster.
    workers : worker processes of the local cluster (default: the CPUs this process may use).
    tolerance_mm : the tolerance on e_p, mm (:data:`TOLERANCE_MM`, :data:`TOLERANCE_REASON`).
    progress : optional callable(stage: str, fraction: float) of the whole study.
    report : also write ``report.html`` (:func:`motionbase.report.build.build_report`).
    force : replace an existing run in ``out_dir`` (:func:`motionbase.io.run_directory`; else it is refused).

    Returns
    -------
    dict
        The summary written to ``summary.json``.

    Raises
    ------
    ConfigError
        A parameter out of range (naming it), or the engine's errors (scheduler, spec).
    """
    names = _check(variants, duration_s, seed, plant, controllers, tolerance_mm)
    spreads = dict(SPREADS if spreads is None else spreads)
    bad = [k for k, v in spreads.items() if not isinstance(v, Spread)]
    if bad:
        raise ConfigError(f"spreads: {bad[0]}: must be a Spread, got {type(spreads[bad[0]]).__name__}")
    with run_directory(out_dir, force=force) as out:
        from motionbase.experiments.hydraulic_montecarlo_report import write_figures
        from motionbase.sweep.engine import run_sweep
        from motionbase.sweep.spec import SweepSpec
        from motionbase.sweep.store import VARIANTS_FILE

        # The run is written whole into a new directory; the variants the run it
        # replaces computed are copied in, so that the engine reuses them (same key).
        previous = Path(out_dir) / VARIANTS_FILE
        if previous.is_file():
            shutil.copyfile(previous, out / VARIANTS_FILE)

        spec = SweepSpec.from_dict(
            study_spec(
                variants=variants, duration_s=duration_s, seed=seed, plant=plant, controllers=names, spreads=spreads
            ),
            KIND,
        )
        started = time.perf_counter()
        table, engine = run_sweep(
            spec, out, scheduler=scheduler, workers=workers, progress=_engine_progress(progress), kind=KIND
        )
        sweep_wall = time.perf_counter() - started
        if progress is not None:
            progress("statistics", 0.95)
        stats = study_summary(table, parameters=tuple(spreads), tolerance_mm=tolerance_mm, seed=seed)
        engine = dict(engine) if isinstance(engine, Mapping) else {}
        settings = spec.settings
        summary = {
            "kind": KIND,
            "experiment": "hydraulic-montecarlo (paper 002's error sources drawn together; issue 12)",
            "plant": plant,
            "rig": getattr(settings, "rig", "hydraulic-6dof"),
            "duration_s": float(duration_s),
            "control_rate_hz": getattr(settings, "control_rate_hz", None),
            "seed": int(seed),
            "samples": int(variants),
            "controllers": list(names),
            "controller_descriptions": _controller_descriptions(names),
            "parameters": list(spreads),
            "spreads": {name: s.to_dict() for name, s in spreads.items()},
            "held_nominal": [name for name in SPREADS if name not in spreads],
            "tolerance_reason": TOLERANCE_REASON,
            **{k: engine[k] for k in ENGINE_COUNTS if k in engine},
            **stats,
            "estimators": {
                "percentiles": "numpy.percentile, linear interpolation (type 7)",
                "sensitivity": f"first-order index: correlation ratio over {analysis.DEFAULT_BINS} quantile bins, "
                "Kelley's ε² bias correction, clipped to [0, 1]; 90 % percentile-bootstrap interval "
                f"({analysis.DEFAULT_BOOTSTRAP} resamples); Spearman's ρ for the direction "
                "(Saltelli et al., Global Sensitivity Analysis: The Primer, 2008)",
                "paired": f"per draw, {REFERENCE_CONTROLLER}'s error minus the controller's (same machine, same noise)",
            },
            "spec": spec.to_dict(),
            "sweep": {k: v for k, v in engine.items() if k not in ENGINE_COUNTS},
            "sweep_wall_s": sweep_wall,
            "python": _platform.python_version(),
        }
        if "wall_s" not in summary:
            summary["wall_s"] = sweep_wall
        if progress is not None:
            progress("figures", 0.97)
        summary["figures"] = write_figures(out, table, summary)
        write_text(out / SUMMARY_FILE, json.dumps(analysis.finite_or_none(summary), indent=2, default=str))
        if report:
            if progress is not None:
                progress("report", 0.99)
            from motionbase.report.build import build_report

            build_report(out)
        return summary


def _controller_descriptions(names: Sequence[str]) -> dict[str, str]:
    return {n: CONTROLLER_CHOICES[n].description for n in names if n in CONTROLLER_CHOICES}
