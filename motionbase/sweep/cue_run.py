"""Run kind ``"cue"``: a cue run of a cueing algorithm on a Stewart rig along a vehicle motion, off its tuning.

One run is :func:`motionbase.cueing.pipeline.run_cue` of the ``[base]`` table's ``cueing`` description
(``classical:paper-000``, ``optimal:lq-hexapod``, a tuned ``FILE.toml``, as
:func:`~motionbase.cueing.algorithm.load_cueing` takes it) on ``rig`` along ``vehicle`` (as
:func:`~motionbase.vehicle.load_vehicle_motion` takes it), scored by the cue run's own summary
(:func:`~motionbase.cueing.pipeline.cue_summary`, the numbers ``motionbase cue`` reports) and by the tuner's
objective (:func:`motionbase.cueing.tuning.objective` of :func:`~motionbase.cueing.tuning.limit_excess`).

**Parameters.** The sweep can vary every parameter the tuner searches
(:mod:`motionbase.cueing.tuning_spaces`), and each is a **factor on the base description's own value**
(nominal 1).  A run kind's parameters are fixed, but the base description is a setting, so its
values cannot be the nominals; a factor of 1 *is* the base's value whatever the base.  Names: the
tuning space's name with the algorithm as prefix and ``_scale`` appended
(``classical.translational.x.omega_b_scale``, ``optimal.heave.position_scale``); the MPC space is
already made of factors on the start's weights, so its names keep theirs (``mpc.weights.position.scale``);
the input gains, which every algorithm has, have no prefix (``input.specific_force_gain.x_scale``).
The parameters of the algorithms other than the base's must stay at 1 (a :class:`ConfigError` says
so).  A varied value is applied as the tuner applies a search vector (``space.model(base, x)``, with
``x`` the base's vector, :meth:`~motionbase.cueing.tuning_spaces.ParameterSpace.vector`, times the
factors) and must land inside the tuner's bounds; with every factor at 1 the run uses the base
description itself, so the nominal run *is* the direct cue run.

**Flights.** ``flight`` (categorical, grid only) flies one of the built-in JSBSim scenarios in
place of the ``[base]`` table's ``vehicle`` (nominal ``""``: the base's vehicle), so a grid over
flights crossed with Monte-Carlo factors asks which parameters hold up over every flight.

Flights (JSBSim takes seconds), rigs and descriptions are loaded once per worker process.
"""

from __future__ import annotations

import functools
import math
from typing import Annotated, Any

from pydantic import Field

from motionbase.cueing import algorithm
from motionbase.cueing.pipeline import CueRun, cue_summary, run_cue
from motionbase.cueing.quality import AXES
from motionbase.cueing.tuning import limit_excess, objective
from motionbase.cueing.tuning_spaces import SPACES, parameter_space
from motionbase.errors import ConfigError, DataError
from motionbase.motion import VehicleMotion
from motionbase.platform.loader import load_stewart_rig
from motionbase.platform.rig import StewartRig
from motionbase.presets.schema import PositiveFloat, Spec
from motionbase.sweep.run_kind import Parameter, RunKind, Value
from motionbase.vehicle import load_vehicle_motion
from motionbase.vehicle.jsbsim_flight import SCENARIOS

__all__ = [
    "CUE",
    "FLIGHT",
    "METRICS",
    "PARAMETERS",
    "CueSettings",
    "cue_metrics",
    "cueing_model",
    "evaluate",
    "run_variant",
]


class CueSettings(Spec):
    """The ``[base]`` table of a cue sweep (besides ``kind``).

    Attributes
    ----------
    rig : a Stewart rig preset or TOML file.
    cueing : the base description, ``ALGO[:PRESET]`` or ``FILE.toml``.
    vehicle : ``jsbsim:SCENARIO``, ``jsbsim:scripts/X.xml`` or a CSV/Parquet log.
    sample_rate_hz : sample rate of a JSBSim flight, Hz.
    duration_s : use only the first this many seconds of the flight (``None``: all of it).
    margin : the fraction of each actuator limit the objective requires free (as ``motionbase tune --margin``).
    """

    rig: str = "electric-6dof"
    cueing: str = "classical:paper-000"
    vehicle: str = "jsbsim:b737-takeoff"
    sample_rate_hz: PositiveFloat = 100.0
    duration_s: PositiveFloat | None = None
    margin: Annotated[float, Field(ge=0.0, lt=0.5, allow_inf_nan=False)] = 0.0


# ----------------------------------------------------------------------------- parameters


def _parameters() -> tuple[dict[str, Parameter], dict[str, tuple[str | None, str]]]:
    """The kind's parameters and, for each, ``(algorithm or None for every algorithm, tuning-space name)``."""
    params: dict[str, Parameter] = {}
    target: dict[str, tuple[str | None, str]] = {}
    for algo, make in SPACES.items():
        for p in make().parameters:
            shared = p.name.startswith("input.")
            name = p.name if shared else f"{algo}.{p.name}"
            name = name if name.endswith(".scale") else f"{name}_scale"
            if name in params:
                continue
            unit = f" {p.unit}" if p.unit else ""
            what = "" if shared else f"{algo} "
            params[name] = Parameter(
                name,
                1.0,
                "",
                f"factor on the base {what}description's {p.name}{unit} (tuning bounds {p.lower:g} to {p.upper:g})",
            )
            target[name] = (None if shared else algo, p.name)
    return params, target


#: The categorical parameter that picks a built-in flight (module docstring).
FLIGHT = "flight"

#: The variable parameters by name: the factors (nominal 1, see the module docstring) and ``flight``.
PARAMETERS, _TARGET = _parameters()
PARAMETERS[FLIGHT] = Parameter(
    FLIGHT,
    "",
    "",
    "a built-in JSBSim flight flown in place of the base's vehicle (grid only; nominal: the base's vehicle)",
    tuple(sorted(SCENARIOS)),
)

#: What one run returns: the cue score and the tuner's objective, the actuator limits, per-axis rms errors
#: (raw in SI units, m/s² and rad/s; perceived through the vestibular model) and perceived false cues.
METRICS = (
    "score",
    "objective",
    "violations",
    "limit_exceedances",
    "limit_excess",
    "peak_stroke_use_pct",
    "peak_velocity_use_pct",
    "peak_acceleration_use_pct",
    *(f"rms_error_{a}" for a in AXES),
    *(f"perceived_rms_error_{a}" for a in AXES),
    "false_cue_events",
    "false_cue_s",
)


def _factors(values: dict[str, Value]) -> dict[str, float]:
    """Every parameter's factor (nominal 1 where ``values`` leaves it out), checked."""
    out = {name: 1.0 for name in PARAMETERS if name != FLIGHT}
    for name, value in values.items():
        if name == FLIGHT:
            continue
        if name not in PARAMETERS:
            raise ConfigError(
                f"{name}: not a parameter of cue runs (they are factors such as {next(iter(PARAMETERS))})"
            )
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{name}: must be a positive finite factor, got {value!r}")
        out[name] = float(value)
    return out


# ----------------------------------------------------------------------------- loading (once per process)


@functools.lru_cache(maxsize=8)
def _vehicle(vehicle: str, sample_rate_hz: float, duration_s: float | None) -> VehicleMotion:
    return load_vehicle_motion(vehicle, sample_rate_hz, duration_s)


@functools.lru_cache(maxsize=8)
def _rig(rig: str) -> StewartRig:
    try:
        return load_stewart_rig(rig)
    except ConfigError as err:
        raise ConfigError(str(err) if str(err).startswith("rig:") else f"rig: {err}") from None


@functools.lru_cache(maxsize=16)
def _cueing(spec: str) -> Any:
    return algorithm.load_cueing(spec)


def cueing_model(settings: CueSettings, values: dict[str, Value]) -> Any:
    """The base description with the factors of ``values`` applied (the base itself when all are 1).

    Raises
    ------
    ConfigError
        An unknown parameter or a bad factor; a parameter of another algorithm than the base's off 1;
        a base the algorithm's tuning space cannot represent; a value outside the tuning bounds.
    """
    factors = _factors(values)
    base = _cueing(settings.cueing)
    varied = {name: f for name, f in factors.items() if f != 1.0}
    if not varied:
        return base
    algo = algorithm.algorithm_of(base).name
    for name in varied:
        owner = _TARGET[name][0]
        if owner is not None and owner != algo:
            raise ConfigError(f"{name}: a parameter of {owner} cueing, but cueing {settings.cueing!r} is {algo}")
    space = parameter_space(algo)
    x = space.vector(base)
    for name, f in varied.items():
        i = space.names.index(_TARGET[name][1])
        p = space.parameters[i]
        value = x[i] * f
        if not p.lower <= value <= p.upper:
            raise ConfigError(
                f"{name}: {f:g} x the base's {x[i]:.6g} = {value:.6g}{' ' + p.unit if p.unit else ''} "
                f"is outside the tuning bounds [{p.lower:g}, {p.upper:g}]"
            )
        x[i] = value
    return space.model(base, x)


def run_variant(settings: CueSettings, values: dict[str, Value]) -> CueRun:
    """The cue run of one variant."""
    model = cueing_model(settings, values)
    flight = str(values.get(FLIGHT) or "")
    vehicle = f"jsbsim:{flight}" if flight else settings.vehicle
    motion = _vehicle(vehicle, settings.sample_rate_hz, settings.duration_s)
    return run_cue(motion, _rig(settings.rig), model)


def cue_metrics(run: CueRun, margin: float = 0.0) -> dict[str, float]:
    """:data:`METRICS` of a cue run: its :func:`~motionbase.cueing.pipeline.cue_summary` and the tuner's objective.

    Raises
    ------
    DataError
        The vehicle never leaves rest (the cue score is undefined).
    """
    summary = cue_summary(run)
    quality = summary["cue_quality"]
    score = quality["score"]
    if score is None:
        raise DataError("vehicle: the flight never leaves rest, so it has no cue score")
    count, excess = limit_excess(run, margin)
    perceived_false = [summary["false_cues"][a]["perceived"] for a in AXES]
    return {
        "score": float(score),
        "objective": objective([score], count, excess),
        "violations": float(len(summary["violations"])),
        "limit_exceedances": float(count),
        "limit_excess": float(excess),
        "peak_stroke_use_pct": float(max(summary["peak_stroke_use_pct"])),
        "peak_velocity_use_pct": float(max(summary["peak_velocity_use_pct"])),
        "peak_acceleration_use_pct": float(max(summary["peak_acceleration_use_pct"])),
        **{f"rms_error_{a}": float(quality[a]["raw"]["rms_error"]) for a in AXES},
        **{f"perceived_rms_error_{a}": float(quality[a]["perceived"]["rms_error"]) for a in AXES},
        "false_cue_events": float(sum(f["count"] for f in perceived_false)),
        "false_cue_s": float(sum(f["total_duration_s"] for f in perceived_false)),
    }


def evaluate(settings: CueSettings, values: dict[str, Value], seed: int) -> dict[str, float]:
    """The metrics of one variant (:data:`METRICS`); ``seed`` is unused (a cue run draws nothing)."""
    return cue_metrics(run_variant(settings, values), settings.margin)


CUE = RunKind(
    name="cue",
    description="a cueing description on a Stewart rig along a vehicle motion, its tuned parameters scaled",
    settings=CueSettings,
    parameters=PARAMETERS,
    metrics=METRICS,
    evaluate=evaluate,
)
