"""Parameter spaces of the cueing algorithms for tuning, and the TOML document of a tuned description.

A :class:`ParameterSpace` (one per algorithm in :data:`SPACES`) names the parameters searched, their
bounds, whether each is searched on a log scale, ``model(base, x)``, its inverse ``vector(model, base)``
and ``document(base, x)``, the TOML document :func:`motionbase.cueing.algorithm.load_cueing` reads back
(:func:`toml_text` writes it).  What each algorithm's space holds is described in
:mod:`motionbase.cueing.tuning`, which searches them.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from motionbase.cueing.filters import ContinuousFilter
from motionbase.cueing.washout import ClassicalWashout
from motionbase.errors import ConfigError

__all__ = [
    "SPACES",
    "Parameter",
    "ParameterSpace",
    "classical_space",
    "mpc_space",
    "optimal_space",
    "parameter_space",
    "toml_text",
]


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
