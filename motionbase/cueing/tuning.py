"""Tuning a cueing algorithm to a rig: parameter spaces, the objective, and the optimiser.

A **parameter space** (:class:`ParameterSpace`, one per algorithm in :data:`SPACES`) names the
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

Parallel evaluation: :func:`evaluation_map` runs :func:`evaluate_candidate` (a plain top-level
function of one search vector) in a process pool whose workers receive the :class:`TuningProblem` (the
flights' arrays, loaded once by the caller) through their initializer; with one worker it runs in
process.  Any map-like callable (e.g. a Dask client's) can take the pool's place.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import re
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np
from scipy import optimize
from scipy.stats import qmc

from motionbase.cueing.filters import ContinuousFilter
from motionbase.cueing.perception import DEFAULT_MODEL, VestibularModel, perceive, rest_input, vestibular_model
from motionbase.cueing.pipeline import CueRun, run_cue
from motionbase.cueing.quality import cue_score, stroke_use
from motionbase.cueing.washout import ClassicalWashout
from motionbase.errors import ConfigError, DataError, MotionbaseError
from motionbase.motion import STANDARD_GRAVITY, VehicleMotion, resample_uniform
from motionbase.platform.rig import StewartRig

__all__ = [
    "FAILED_OBJECTIVE",
    "MIN_POPULATION",
    "SPACES",
    "VIOLATION_PENALTY",
    "Candidate",
    "Minimum",
    "Parameter",
    "ParameterSpace",
    "ScoredFlight",
    "TuningProblem",
    "classical_space",
    "evaluate",
    "evaluate_candidate",
    "evaluation_map",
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


# ----------------------------------------------------------------------------- parameter spaces


@dataclass(frozen=True)
class Parameter:
    """One searched parameter: a dotted name (as in the TOML file), bounds in natural units, scale, unit."""

    name: str
    lower: float
    upper: float
    log: bool = False
    unit: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lower) and math.isfinite(self.upper) and self.lower < self.upper):
            raise ValueError(f"{self.name}: bounds must be finite with lower < upper")
        if self.log and not self.lower > 0.0:
            raise ValueError(f"{self.name}: a log-scaled parameter needs a positive lower bound")


@dataclass(frozen=True)
class ParameterSpace:
    """The parameters of one algorithm that tuning searches (see the module docstring).

    Attributes
    ----------
    algorithm : str
        The registered algorithm's name.
    parameters : tuple of Parameter
    build : callable(base, x) -> model
        The description with the parameters ``x`` (natural units, parameter order), everything else the base's.
    extract : callable(model, base) -> x
        The inverse of ``build``; raises :class:`~motionbase.errors.ConfigError` for a model the space
        cannot represent.
    document : callable(base, x) -> dict
        The TOML document of ``build(base, x)`` (with its ``algorithm`` key).
    """

    algorithm: str
    parameters: tuple[Parameter, ...]
    build: Callable[[Any, np.ndarray], Any]
    extract: Callable[[Any, Any], np.ndarray]
    document: Callable[[Any, np.ndarray], dict]

    @property
    def names(self) -> list[str]:
        """The parameters' names, in vector order."""
        return [p.name for p in self.parameters]

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds, natural units."""
        return np.array([p.lower for p in self.parameters])

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds, natural units."""
        return np.array([p.upper for p in self.parameters])

    @property
    def log_mask(self) -> np.ndarray:
        """Which parameters are searched on a log scale."""
        return np.array([p.log for p in self.parameters])

    def model(self, base: Any, x: Sequence[float]) -> Any:
        """The description with parameters ``x`` (natural units)."""
        return self.build(base, self._checked(x))

    def vector(self, model: Any, base: Any = None) -> np.ndarray:
        """The parameters of ``model`` (natural units); ``base`` is the start, where the space is relative to it."""
        return np.asarray(self.extract(model, model if base is None else base), dtype=float)

    def to_search(self, x: Sequence[float]) -> np.ndarray:
        """Natural units to the optimiser's coordinates (log10 where :attr:`log_mask`)."""
        x = self._checked(x)
        return np.where(self.log_mask, np.log10(np.where(self.log_mask, x, 1.0)), x)

    def from_search(self, u: Sequence[float]) -> np.ndarray:
        """The optimiser's coordinates to natural units."""
        u = np.asarray(u, dtype=float)
        return np.where(self.log_mask, 10.0**u, u)

    @property
    def search_bounds(self) -> list[tuple[float, float]]:
        """Bounds in the optimiser's coordinates."""
        return list(zip(self.to_search(self.lower), self.to_search(self.upper)))

    def outside(self, x: Sequence[float]) -> list[str]:
        """Names of the parameters of ``x`` outside their bounds."""
        x = self._checked(x)
        return [p.name for p, v in zip(self.parameters, x) if not p.lower <= v <= p.upper]

    def clip(self, x: Sequence[float]) -> np.ndarray:
        """``x`` moved into the bounds."""
        return np.clip(self._checked(x), self.lower, self.upper)

    def _checked(self, x: Sequence[float]) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.shape != (len(self.parameters),) or not np.all(np.isfinite(x)):
            raise ConfigError(f"x: must be {len(self.parameters)} finite numbers ({self.algorithm} space)")
        return x


def _named(space_parameters: Sequence[Parameter], x: np.ndarray) -> dict[str, float]:
    return {p.name: float(v) for p, v in zip(space_parameters, x)}


_XYZ = ("x", "y", "z")
_PQR = ("roll", "pitch", "yaw")


def _gain_parameters(upper: float = 1.0) -> list[Parameter]:
    """Input gains: 0.1 (a tenth of the vehicle's motion) to ``upper``; scaling down is what a washout does."""
    return [Parameter(f"input.specific_force_gain.{a}", 0.1, upper) for a in _XYZ] + [
        Parameter(f"input.angular_velocity_gain.{a}", 0.1, upper) for a in _PQR
    ]


def _gains(v: dict[str, float]) -> dict[str, tuple[float, float, float]]:
    return {
        "specific_force_gain": tuple(v[f"input.specific_force_gain.{a}"] for a in _XYZ),
        "angular_velocity_gain": tuple(v[f"input.angular_velocity_gain.{a}"] for a in _PQR),
    }


def _gain_vector(model: Any) -> list[float]:
    return list(model.specific_force_gain) + list(model.angular_velocity_gain)


# --- classical

# Bounds (natural units).  Frequencies in rad/s on a log scale.  Translational ω_n 0.5-10 (paper 000: 3.1,
# hexapod-typical 2.5-4): below 0.5 the platform drifts metres, above 10 it passes almost no onset; ζ 0.5-2
# (paper 000: 1.4); ω_b 0.02-2 (paper 000: 0.2).  Tilt ω_n 0.3-5 (1.02-2), ζ 0.5-2, rate limit 1-6 °/s (the
# pilot's roll/pitch threshold is ~3 °/s; the score charges a tilt felt as rotation, so the search may trade).
# Rotational ω_n 0.05-5 (0.5-1.02), ζ 0.5-2.
_CLASSICAL_BOUNDS = {
    "translational.omega_n": (0.5, 10.0, True, "rad/s"),
    "translational.zeta": (0.5, 2.0, False, ""),
    "translational.omega_b": (0.02, 2.0, True, "rad/s"),
    "tilt.omega_n": (0.3, 5.0, True, "rad/s"),
    "tilt.zeta": (0.5, 2.0, False, ""),
    "tilt.rate_limit_deg_s": (1.0, 6.0, False, "deg/s"),
    "rotational.omega_n": (0.05, 5.0, True, "rad/s"),
    "rotational.zeta": (0.5, 2.0, False, ""),
}
_CLASSICAL_FIELDS = {
    "translational": ("omega_n", "zeta", "omega_b"),
    "tilt": ("omega_n", "zeta", "rate_limit_deg_s"),
    "rotational": ("omega_n", "zeta"),
}
_CLASSICAL_AXES = {"translational": _XYZ, "tilt": ("roll", "pitch"), "rotational": _PQR}


def _classical_parameters() -> tuple[Parameter, ...]:
    out = []
    for channel, fields in _CLASSICAL_FIELDS.items():
        for axis in _CLASSICAL_AXES[channel]:
            for f in fields:
                lo, hi, log, unit = _CLASSICAL_BOUNDS[f"{channel}.{f}"]
                out.append(Parameter(f"{channel}.{axis}.{f}", lo, hi, log, unit))
    return tuple(out + _gain_parameters())


def _classical_build(base: ClassicalWashout, x: np.ndarray) -> ClassicalWashout:
    v = _named(_classical_parameters(), x)

    def p(channel: str, axis: str, f: str) -> float:
        return v[f"{channel}.{axis}.{f}"]

    return replace(
        base,
        translational=tuple(
            ContinuousFilter.high_pass(
                p("translational", a, "omega_n"), p("translational", a, "zeta"), p("translational", a, "omega_b")
            )
            for a in _XYZ
        ),
        tilt=tuple(ContinuousFilter.low_pass(p("tilt", a, "omega_n"), p("tilt", a, "zeta")) for a in ("roll", "pitch")),
        rotational=tuple(
            ContinuousFilter.high_pass(p("rotational", a, "omega_n"), p("rotational", a, "zeta")) for a in _PQR
        ),
        tilt_rate_limit=tuple(math.radians(p("tilt", a, "rate_limit_deg_s")) for a in ("roll", "pitch")),
        **_gains(v),
    )


def _monic(tf: ContinuousFilter, where: str, num: Sequence[float], form: str) -> np.ndarray:
    """``tf.den`` made monic, after checking the numerator is ``num`` (scaled alike)."""
    den = np.asarray(tf.den, dtype=float)
    n = np.asarray(tf.num, dtype=float) / den[0]
    if n.shape != (len(num),) or not np.allclose(n, num, rtol=1e-9, atol=1e-12 * max(1.0, float(np.max(np.abs(num))))):
        raise ConfigError(f"cueing: {where} is not {form}; the classical tuning space cannot start from it")
    return den / den[0]


def _second_order(den: np.ndarray) -> tuple[float, float]:
    omega = math.sqrt(den[2])
    return omega, den[1] / (2.0 * omega)


def _classical_extract(model: ClassicalWashout, base: Any = None) -> np.ndarray:
    out: list[float] = []
    for a, tf in zip(_XYZ, model.translational):
        where = f"translational.{a}"
        den = _monic(tf, where, [1.0, 0.0, 0.0, 0.0], "a 3rd-order high-pass s²/(s²+2ζω_n s+ω_n²)·s/(s+ω_b)")
        if den.size != 4:
            raise ConfigError(
                f"cueing: {where} is not a 3rd-order high-pass; the classical tuning space cannot start from it"
            )
        roots = np.roots(den)
        real = [r for r in roots if abs(r.imag) <= 1e-9 * max(1.0, abs(r))]
        # ω_b: the slowest real pole (the break of the washout's return to neutral); the other two form ω_n, ζ.
        slow = min(real, key=abs)
        rest = list(roots)
        rest.pop(int(np.argmin([abs(r - slow) for r in roots])))
        omega_b = -float(slow.real)
        product, total = float((rest[0] * rest[1]).real), float((rest[0] + rest[1]).real)
        omega = math.sqrt(product)
        out += [omega, -total / (2.0 * omega), omega_b]
    for a, tf in zip(("roll", "pitch"), model.tilt):
        den = np.asarray(tf.den, dtype=float)
        if den.size != 3:
            raise ConfigError(
                f"cueing: tilt.{a} is not a 2nd-order low-pass; the classical tuning space cannot start from it"
            )
        den = _monic(tf, f"tilt.{a}", [den[2] / den[0]], "a unit-gain 2nd-order low-pass ω_n²/(s²+2ζω_n s+ω_n²)")
        out += [*_second_order(den), math.degrees(model.tilt_rate_limit[("roll", "pitch").index(a)])]
    for a, tf in zip(_PQR, model.rotational):
        den = _monic(tf, f"rotational.{a}", [1.0, 0.0, 0.0], "a 2nd-order high-pass s²/(s²+2ζω_n s+ω_n²)")
        out += list(_second_order(den))
    return np.array(out + _gain_vector(model))


def _finite_or_none(values: Sequence[float], where: str, scale: float = 1.0) -> list[float] | None:
    if all(math.isinf(v) for v in values):
        return None
    if not all(math.isfinite(v) for v in values):
        raise ConfigError(f"cueing: {where}: a file cannot limit some axes and not others; give all three")
    return [float(v) * scale for v in values]


def _classical_document(base: ClassicalWashout, x: np.ndarray) -> dict:
    v = _named(_classical_parameters(), x)
    gains = _gains(v)
    inputs: dict[str, Any] = {
        "specific_force_gain": list(gains["specific_force_gain"]),
        "angular_velocity_gain": list(gains["angular_velocity_gain"]),
    }
    sf_limit = _finite_or_none(base.specific_force_limit, "specific_force_limit")
    av_limit = _finite_or_none(base.angular_velocity_limit, "angular_velocity_limit", 180.0 / math.pi)
    if sf_limit is not None:
        inputs["specific_force_limit"] = sf_limit
    if av_limit is not None:
        inputs["angular_velocity_limit_deg_s"] = av_limit
    doc: dict[str, Any] = {
        "algorithm": "classical",
        "name": base.name,
        "description": base.description,
        "source": base.source,
        "gravity": float(base.gravity),
        "input": inputs,
    }
    for channel, fields in _CLASSICAL_FIELDS.items():
        doc[channel] = {a: {f: v[f"{channel}.{a}.{f}"] for f in fields} for a in _CLASSICAL_AXES[channel]}
    return doc


def classical_space() -> ParameterSpace:
    """The classical washout's filter parameters, tilt-rate limits and input gains (module docstring)."""
    return ParameterSpace(
        "classical", _classical_parameters(), _classical_build, _classical_extract, _classical_document
    )


# --- optimal

# Weights tuned per channel (the first is held: it fixes the cost's scale) and their log bounds.  The error
# weights span the inverse squared thresholds of the preset (1-14) by two decades each way; the platform
# weights (m⁻², (m/s)⁻², (m/s²)⁻², …) span four decades around the preset's; the input-noise break
# 0.02-5 rad/s (the preset: 0.1-3).
_OPTIMAL_WEIGHTS = {
    "longitudinal": (
        "force_error",
        ("rate_error", "position_integral", "position", "velocity", "acceleration", "angular_acceleration"),
    ),
    "lateral": (
        "force_error",
        ("rate_error", "position_integral", "position", "velocity", "acceleration", "angular_acceleration"),
    ),
    "yaw": ("rate_error", ("angle_integral", "angle", "angular_acceleration")),
    "heave": ("force_error", ("position_integral", "position", "velocity", "acceleration")),
}
_OPTIMAL_BOUNDS = {
    "rate_error": (0.1, 1000.0),
    "position_integral": (1e-3, 10.0),
    "position": (1e-2, 100.0),
    "velocity": (1e-3, 10.0),
    "acceleration": (1e-4, 1.0),
    "angular_acceleration": (1e-4, 1.0),
    "angle_integral": (1e-3, 10.0),
    "angle": (1e-2, 100.0),
    "noise_break_frequency": (0.02, 5.0),
}


def _optimal_parameters() -> tuple[Parameter, ...]:
    out = []
    for channel, (_, tuned) in _OPTIMAL_WEIGHTS.items():
        for f in (*tuned, "noise_break_frequency"):
            lo, hi = _OPTIMAL_BOUNDS[f]
            out.append(Parameter(f"{channel}.{f}", lo, hi, True, "rad/s" if f == "noise_break_frequency" else ""))
    return tuple(out + _gain_parameters())


def _optimal_build(base: Any, x: np.ndarray) -> Any:
    v = _named(_optimal_parameters(), x)
    channels = {}
    for channel, (_, tuned) in _OPTIMAL_WEIGHTS.items():
        fields = {f: v[f"{channel}.{f}"] for f in (*tuned, "noise_break_frequency")}
        channels[channel] = replace(getattr(base, channel), **fields)
    return replace(base, **channels, **_gains(v))


def _optimal_extract(model: Any, base: Any = None) -> np.ndarray:
    out = [
        getattr(getattr(model, channel), f)
        for channel, (_, tuned) in _OPTIMAL_WEIGHTS.items()
        for f in (*tuned, "noise_break_frequency")
    ]
    return np.array(out + _gain_vector(model), dtype=float)


def _optimal_document(base: Any, x: np.ndarray) -> dict:
    from motionbase.cueing import optimal

    model = _optimal_build(base, x)
    specs = {
        "longitudinal": optimal.TiltChannelSpec,
        "lateral": optimal.TiltChannelSpec,
        "yaw": optimal.YawChannelSpec,
        "heave": optimal.HeaveChannelSpec,
    }
    doc: dict[str, Any] = {
        "algorithm": "optimal",
        "name": model.name,
        "description": model.description,
        "source": model.source,
        "vestibular": model.vestibular,
        "gravity": float(model.gravity),
        "input": {
            "specific_force_gain": list(model.specific_force_gain),
            "angular_velocity_gain": list(model.angular_velocity_gain),
        },
    }
    for channel, spec in specs.items():
        w = getattr(model, channel)
        doc[channel] = {f: float(getattr(w, f)) for f in spec.model_fields}
    return doc


def optimal_space() -> ParameterSpace:
    """The LQ optimal cueing's weights (log scale, one per channel held) and input gains (module docstring)."""
    return ParameterSpace("optimal", _optimal_parameters(), _optimal_build, _optimal_extract, _optimal_document)


# --- mpc

_MPC_SCALED = ("rate_error", "position", "velocity", "acceleration")  # relative to force_error, which is held


def _mpc_parameters() -> tuple[Parameter, ...]:
    scaled = [Parameter(f"weights.{f}.scale", 0.01, 100.0, True, "× start") for f in _MPC_SCALED]
    return tuple(scaled + _gain_parameters())


def _mpc_build(base: Any, x: np.ndarray) -> Any:
    v = _named(_mpc_parameters(), x)
    w = base.weights
    scaled = {f: tuple(v[f"weights.{f}.scale"] * c for c in getattr(w, f)) for f in _MPC_SCALED}
    return replace(base, weights=replace(w, **scaled), **_gains(v))


def _mpc_extract(model: Any, base: Any) -> np.ndarray:
    out = []
    for f in _MPC_SCALED:
        mine, start = np.asarray(getattr(model.weights, f)), np.asarray(getattr(base.weights, f))
        used = start > 0.0
        if not used.any() or np.any(mine[~used] != 0.0):
            raise ConfigError(
                f"cueing: weights.{f} is not a multiple of the start's; the mpc space cannot represent it"
            )
        ratios = mine[used] / start[used]
        if not np.allclose(ratios, ratios[0], rtol=1e-9):
            raise ConfigError(
                f"cueing: weights.{f} is not a multiple of the start's; the mpc space cannot represent it"
            )
        out.append(float(ratios[0]))
    return np.array(out + _gain_vector(model))


def _mpc_document(base: Any, x: np.ndarray) -> dict:
    from motionbase.cueing import mpc

    model = _mpc_build(base, x)
    p = mpc.parameters(model)
    return {
        "algorithm": "mpc",
        "name": p["name"],
        "description": p["description"],
        "source": p["source"],
        "rig": p["rig"],
        "vestibular": p["vestibular"],
        "mode": p["mode"],
        "horizon": p["horizon"],
        "blocks": p["blocks"],
        "update_rate": p["update_rate"],
        "gravity": p["gravity"],
        "input": {"specific_force_gain": p["specific_force_gain"], "angular_velocity_gain": p["angular_velocity_gain"]},
        "weights": p["weights"],
        "constraints": {
            "tilt_rate_limit_deg_s": math.degrees(p["tilt_rate_limit"]),
            "tilt_rate_penalty": p["tilt_rate_penalty"],
            "length_margin": p["length_margin"],
            "velocity_margin": p["velocity_margin"],
            "acceleration_margin": p["acceleration_margin"],
            "fallback_frequency": p["fallback_frequency"],
        },
        "solver": p["solver"],
    }


def mpc_space() -> ParameterSpace:
    """Multipliers on the MPC's weight vectors (log scale, relative to the start) and input gains."""
    return ParameterSpace("mpc", _mpc_parameters(), _mpc_build, _mpc_extract, _mpc_document)


#: Parameter space of each algorithm, by algorithm name.
SPACES: dict[str, Callable[[], ParameterSpace]] = {
    "classical": classical_space,
    "optimal": optimal_space,
    "mpc": mpc_space,
}


def parameter_space(name: str) -> ParameterSpace:
    """The parameter space of algorithm ``name``.

    Raises
    ------
    ConfigError
        No space for that algorithm.

    Examples
    --------
    >>> space = parameter_space("classical")
    >>> len(space.names), space.names[0]
    (27, 'translational.x.omega_n')
    """
    if name not in SPACES:
        raise ConfigError(f"cueing: algorithm {name!r} has no tuning space (tunable: {', '.join(SPACES)})")
    return SPACES[name]()


# ----------------------------------------------------------------------------- TOML


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else json.dumps(key)


def _value(v: Any, where: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            raise ConfigError(f"{where}: cannot write a non-finite number to TOML, got {v!r}")
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string (ASCII, escaped) is a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(c, where) for c in v) + "]"
    raise ConfigError(f"{where}: cannot write a {type(v).__name__} to TOML")


def toml_text(document: dict, header: Sequence[str] = ()) -> str:
    """A TOML text of a document of scalars, lists and nested tables, with ``header`` as ``#`` comment lines.

    Floats are written by ``repr`` and so read back to the same value.

    Examples
    --------
    >>> print(toml_text({"name": "a", "input": {"gain": [0.5, 1.0]}, "tilt": {"roll": {"zeta": 1.0}}}, ["made here"]))
    # made here
    name = "a"
    <BLANKLINE>
    [input]
    gain = [0.5, 1.0]
    <BLANKLINE>
    [tilt.roll]
    zeta = 1.0
    <BLANKLINE>
    """
    lines = [f"# {line}".rstrip() for line in header]
    _table(document, (), lines)
    return "\n".join(lines) + "\n"


def _table(table: dict, path: tuple[str, ...], lines: list[str]) -> None:
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
    tables = {k: v for k, v in table.items() if isinstance(v, dict)}
    if path and (scalars or not tables):
        lines += ["", "[" + ".".join(_key(k) for k in path) + "]"]
    for k, v in scalars.items():
        lines.append(f"{_key(k)} = {_value(v, '.'.join((*path, k)))}")
    for k, v in tables.items():
        _table(v, (*path, k), lines)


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


_WORKER_PROBLEM: list[TuningProblem] = []  # the problem of this worker process (set by its initializer)


def _init_worker(problem: TuningProblem) -> None:
    _WORKER_PROBLEM[:] = [problem]


def evaluate_candidate(u: Sequence[float]) -> Candidate:
    """Evaluate a search vector in a worker process (the problem comes from the pool's initializer)."""
    if not _WORKER_PROBLEM:
        raise RuntimeError("evaluate_candidate: this process has no tuning problem (start it through evaluation_map)")
    return _WORKER_PROBLEM[0].candidate(u)


#: A map over search vectors: ``evaluate(list of vectors) -> list of Candidate``.
BatchEvaluator = Callable[[list[np.ndarray]], list[Candidate]]


@contextmanager
def evaluation_map(problem: TuningProblem, workers: int = 1) -> Iterator[BatchEvaluator]:
    """A batch evaluator of ``problem``: in process with one worker, else a process pool of ``workers``.

    The workers get the problem (the flights' arrays) once, through the pool's initializer, and are
    started with ``spawn`` (safe beside the threads of a progress display or a numerical library).

    Raises
    ------
    ConfigError
        ``workers`` is not a positive integer.
    """
    if not (isinstance(workers, (int, np.integer)) and not isinstance(workers, bool) and workers >= 1):
        raise ConfigError(f"workers: must be an integer ≥ 1, got {workers!r}")
    if workers == 1:
        yield lambda us: [problem.candidate(u) for u in us]
        return
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(int(workers), mp_context=context, initializer=_init_worker, initargs=(problem,)) as pool:

        def batch(us: list[np.ndarray]) -> list[Candidate]:
            chunk = max(1, len(us) // (4 * int(workers)))
            return list(pool.map(evaluate_candidate, us, chunksize=chunk))

        yield batch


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
