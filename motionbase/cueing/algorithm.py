"""One interface to every motion-cueing algorithm: describe, start, step, run, record.

A cueing algorithm is a *description* (a frozen dataclass, loaded from a
preset or a TOML file and validated on load) plus *explicit state* (plain
arrays), with

* ``initial_state(model, dt, trim=None) -> state``,
* ``step(model, state, vehicle_sample, dt) -> (state, PlatformSample)`` (streaming, the live loop),
* ``run(model, motion, state=None, *, trim=False, return_state=False) -> PlatformMotion`` (batch),

where streaming and batch give bit-for-bit the same output, and
``parameters(model)``: every parameter of the description, JSON-ready, so a
run's ``summary.json`` records exactly what produced it.

:class:`CueingAlgorithm` names one algorithm's functions; :data:`ALGORITHMS`
is the registry, keyed by name.  The dispatchers of this module
(:func:`initial_state`, :func:`step`, :func:`run`, :func:`parameters`,
:func:`describe`) find the algorithm of a model by its type
(:func:`algorithm_of`), so the pipeline, the demo and the live loop take any
cueing model.  :func:`load_cueing` reads the one spelling every caller
accepts::

    classical                  the classical washout, default preset (paper-000)
    classical:hexapod-typical  a preset of an algorithm
    my-cueing.toml             a file; its top-level key  algorithm = "classical"  names the
                               algorithm (a file without it is a classical washout)

Adding an algorithm
-------------------
The built-in algorithms are registered at the end of this module, one
:func:`register_algorithm` line each, under "Built-in algorithms": that is the
one place to add one (e.g. ``motionbase.cueing.optimal``).  The algorithm's
module provides the functions and does not import this module (imports stay
acyclic: this module imports it).  Code outside the package may call
:func:`register_algorithm` with its own :class:`CueingAlgorithm`.

Examples
--------
>>> model = load_cueing("classical:hexapod-typical")
>>> algorithm_of(model).name, model.name
('classical', 'hexapod-typical')
>>> sorted(describe(model))
['algorithm', 'name', 'parameters']
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from motionbase import presets
from motionbase.cueing import mpc, optimal, washout
from motionbase.cueing.washout import PlatformSample, VehicleSample
from motionbase.errors import ConfigError
from motionbase.motion import PlatformMotion, VehicleMotion
from motionbase.platform.rig import StewartRig

__all__ = [
    "ALGORITHMS",
    "DEFAULT_ALGORITHM",
    "CueingAlgorithm",
    "algorithm_names",
    "algorithm_of",
    "describe",
    "for_rig",
    "from_parameters",
    "initial_state",
    "load_cueing",
    "parameters",
    "preview_s",
    "register_algorithm",
    "run",
    "step",
]

#: The algorithm a file without an ``algorithm`` key describes.
DEFAULT_ALGORITHM = "classical"

_NAME = re.compile(r"^[a-z][a-z0-9_-]*$")


@dataclass(frozen=True)
class CueingAlgorithm:
    """One cueing algorithm: its name, its model type and the functions of the interface.

    Attributes
    ----------
    name : str
        As written in ``ALGO[:PRESET]`` and in ``algorithm = "..."`` (lowercase, no ``:``).
    model_type : type
        The description's type (a frozen dataclass with a ``name``); :func:`algorithm_of` dispatches on it.
    load : callable(name_or_path) -> model
        A preset by name or a TOML file by path.
    from_dict : callable(data, where) -> model
        A parsed TOML document (without the ``algorithm`` key), ``where`` naming it in errors.
    preset_names : callable() -> list[str]
    default_preset : str
        What ``ALGO`` alone means.
    initial_state, step, run : the interface (see the module docstring).
    parameters : callable(model) -> dict
        Every parameter of the description, JSON-ready.
    from_parameters : callable(dict) -> model, optional
        The inverse of ``parameters`` where the algorithm provides one.
    for_rig : callable(model, StewartRig) -> model, optional
        The model bound to the rig it will move, for an algorithm that uses the rig's limits
        (MPC constrains the actuators); :func:`for_rig` calls it.  ``None``: the model is rig-free.
    preview_s : callable(model, dt) -> float, optional
        For an algorithm whose batch ``run`` looks ahead in the recorded series (a previewing MPC):
        how far, s.  Its ``run`` then takes ``lookahead=`` (the samples after a chunk), so a series
        cued in chunks gives the whole run's output.  ``None``: the algorithm is causal.
    """

    name: str
    model_type: type
    load: Callable[[str | Path], Any]
    from_dict: Callable[[dict, str], Any]
    preset_names: Callable[[], list[str]]
    default_preset: str
    initial_state: Callable[..., Any]
    step: Callable[..., tuple[Any, PlatformSample]]
    run: Callable[..., Any]
    parameters: Callable[[Any], dict[str, Any]]
    from_parameters: Callable[[dict[str, Any]], Any] | None = None
    for_rig: Callable[[Any, StewartRig], Any] | None = None
    preview_s: Callable[[Any, float], float] | None = None


#: The registered algorithms by name (fill it through :func:`register_algorithm`).
ALGORITHMS: dict[str, CueingAlgorithm] = {}


def register_algorithm(algorithm: CueingAlgorithm, *, replace: bool = False) -> CueingAlgorithm:
    """Add ``algorithm`` to :data:`ALGORITHMS` and return it.

    Raises
    ------
    ValueError
        The name is not lowercase letters, digits, ``-`` and ``_``, or is taken (unless ``replace``).
    """
    if not _NAME.match(algorithm.name):
        raise ValueError(f"algorithm: name {algorithm.name!r} must be lowercase letters, digits, '-' or '_'")
    if algorithm.name in ALGORITHMS and not replace:
        raise ValueError(f"algorithm: {algorithm.name!r} is already registered")
    ALGORITHMS[algorithm.name] = algorithm
    return algorithm


def algorithm_names() -> list[str]:
    """Names of the registered algorithms, in registration order."""
    return list(ALGORITHMS)


def _unknown(name: str, where: str = "cueing") -> ConfigError:
    return ConfigError(f"{where}: unknown algorithm {name!r} (known: {', '.join(ALGORITHMS)})")


def algorithm_of(model: object) -> CueingAlgorithm:
    """The registered algorithm whose model type ``model`` is.

    Raises
    ------
    ConfigError
        ``model`` is no registered algorithm's description.
    """
    for algorithm in ALGORITHMS.values():
        if isinstance(model, algorithm.model_type):
            return algorithm
    known = ", ".join(f"{a.model_type.__name__} ({a.name})" for a in ALGORITHMS.values())
    raise ConfigError(f"cueing: a {type(model).__name__} is not a cueing model (known: {known})")


# ----------------------------------------------------------------------------- the dispatchers


def initial_state(model: Any, dt: float, trim: VehicleSample | None = None) -> Any:
    """The algorithm's initial state for sample interval ``dt`` (at rest, or trimmed on ``trim``)."""
    return algorithm_of(model).initial_state(model, dt, trim)


def step(model: Any, state: Any, vehicle_sample: VehicleSample, dt: float) -> tuple[Any, PlatformSample]:
    """Advance one sample: ``(new state, PlatformSample)``; ``state`` is not modified."""
    return algorithm_of(model).step(model, state, vehicle_sample, dt)


def run(
    model: Any,
    motion: VehicleMotion,
    state: Any = None,
    *,
    trim: bool = False,
    return_state: bool = False,
    lookahead: VehicleMotion | None = None,
) -> PlatformMotion | tuple[PlatformMotion, Any]:
    """A whole vehicle-motion series; sample for sample the same as :func:`step` in a loop.

    ``lookahead`` (the samples after ``motion``) is for an algorithm that previews the series
    (:func:`preview_s` > 0); a causal one ignores it.
    """
    if lookahead is not None and preview_s(model, motion.dt) > 0.0:
        return algorithm_of(model).run(model, motion, state, trim=trim, return_state=return_state, lookahead=lookahead)
    return algorithm_of(model).run(model, motion, state, trim=trim, return_state=return_state)


def preview_s(model: Any, dt: float) -> float:
    """How far past a sample the algorithm's batch run looks into the series, s (0 for a causal one)."""
    look = algorithm_of(model).preview_s
    return 0.0 if look is None else float(look(model, dt))


def parameters(model: Any) -> dict[str, Any]:
    """Every parameter of the description, JSON-ready."""
    return algorithm_of(model).parameters(model)


def from_parameters(algorithm: str, data: dict[str, Any]) -> Any:
    """The model ``parameters`` describes for the named algorithm (e.g. from a run's ``summary.json``).

    Raises
    ------
    ConfigError
        Unknown algorithm, one that cannot be rebuilt from its parameters, or malformed parameters.
    """
    if algorithm not in ALGORITHMS:
        raise _unknown(algorithm, "algorithm")
    build = ALGORITHMS[algorithm].from_parameters
    if build is None:
        raise ConfigError(f"algorithm: {algorithm!r} cannot be rebuilt from its parameters")
    return build(data)


def for_rig(model: Any, rig: StewartRig) -> Any:
    """``model`` bound to ``rig`` (a copy with that rig's limits) if its algorithm uses one, else ``model``.

    Every caller that runs a model on a rig (the pipeline, the live loop) calls this first, so an MPC
    preset made for one rig constrains the actuators of the rig it actually moves.
    """
    bind = algorithm_of(model).for_rig
    return model if bind is None else bind(model, rig)


def describe(model: Any) -> dict[str, Any]:
    """What a run records about its cueing: ``{"algorithm", "name", "parameters"}``."""
    return {"algorithm": algorithm_of(model).name, "name": model.name, "parameters": parameters(model)}


# ----------------------------------------------------------------------------- loading


def _is_file_spec(spec: str) -> bool:
    return spec.lower().endswith(".toml") or Path(spec).is_file()


def load_cueing(spec: str | Path) -> Any:
    """A cueing model from ``ALGO``, ``ALGO:PRESET`` or ``FILE.toml`` (see the module docstring).

    ``ALGO`` alone is its default preset (``classical``: ``paper-000``); after
    ``ALGO:`` a path to a TOML file of that algorithm is accepted as well.

    Raises
    ------
    ConfigError
        Unknown algorithm or preset (``cueing: ...``), unreadable file, invalid
        TOML, an ``algorithm`` key naming no algorithm, or an invalid description.

    Examples
    --------
    >>> load_cueing("classical").name
    'paper-000'
    >>> load_cueing("washout")
    Traceback (most recent call last):
    ...
    motionbase.errors.ConfigError: cueing: unknown algorithm 'washout' (known: classical, optimal, mpc)
    """
    text = str(spec).strip()
    name, sep, preset = text.partition(":")
    if name in ALGORITHMS:
        algorithm = ALGORITHMS[name]
        preset = preset.strip() if sep else algorithm.default_preset
        if not preset:
            raise ConfigError(f"cueing: {text!r} names no preset (presets: {', '.join(algorithm.preset_names())})")
        if preset not in algorithm.preset_names() and not _is_file_spec(preset):
            raise ConfigError(
                f"cueing: unknown {name} preset {preset!r} (presets: {', '.join(algorithm.preset_names())})"
            )
        return algorithm.load(preset)
    if _is_file_spec(text):
        return _load_file(text)
    raise _unknown(name)


def _load_file(path: str) -> Any:
    if not Path(path).is_file():
        raise ConfigError(f"cueing: no such file {path!r}")
    # "./" keeps a file named like a preset from being taken for the preset; Path drops it again in `where`.
    data, where = presets.load_toml(washout.PRESET_FOLDER, path if Path(path).is_absolute() else f"./{path}", "cueing")
    name = data.pop("algorithm", DEFAULT_ALGORITHM)
    if not isinstance(name, str):
        raise ConfigError(f"{where}: algorithm: must be a string, got {name!r}")
    if name not in ALGORITHMS:
        raise _unknown(name, f"{where}: algorithm")
    return ALGORITHMS[name].from_dict(data, where)


# ----------------------------------------------------------------------------- built-in algorithms
# One register_algorithm line per built-in algorithm, in the order they are offered.  The one place to add one.

register_algorithm(
    CueingAlgorithm(
        name="classical",
        model_type=washout.ClassicalWashout,
        load=washout.load_washout,
        from_dict=washout.washout_from_dict,
        preset_names=washout.preset_names,
        default_preset="paper-000",
        initial_state=washout.initial_state,
        step=washout.step,
        run=washout.run,
        parameters=washout.parameters,
        from_parameters=washout.washout_from_parameters,
    )
)

register_algorithm(
    CueingAlgorithm(
        name="optimal",
        model_type=optimal.OptimalCueing,
        load=optimal.load_optimal,
        from_dict=optimal.optimal_from_dict,
        preset_names=optimal.preset_names,
        default_preset="lq-hexapod",
        initial_state=optimal.initial_state,
        step=optimal.step,
        run=optimal.run,
        parameters=optimal.parameters,
    )
)

register_algorithm(
    CueingAlgorithm(
        name="mpc",
        model_type=mpc.MPCCueing,
        load=mpc.load_mpc,
        from_dict=mpc.mpc_from_dict,
        preset_names=mpc.preset_names,
        default_preset="electric-6dof",
        initial_state=mpc.initial_state,
        step=mpc.step,
        run=mpc.run,
        parameters=mpc.parameters,
        for_rig=mpc.for_rig,
        preview_s=mpc.preview_s,
    )
)
