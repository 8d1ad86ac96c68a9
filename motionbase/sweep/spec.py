"""A sweep's description: one base run, a grid of values and Monte-Carlo distributions, and the seed.

A spec file (TOML) or a dict (an experiment building its sweep) is validated step by step: the
top-level tables by a strict pydantic schema, the ``[base]`` table by its run kind's ``settings``
schema, every varied parameter against the kind's parameters, every distribution by its own schema.
Every failure is one :class:`~motionbase.errors.ConfigError` line naming the field as the file spells
it (``spec.toml: montecarlo.parameters.payload_mass_kg.sd: must be > 0``).

A bounded distribution is the distribution *truncated* to ``[min, max]`` (conditioned on lying
inside), sampled by the inverse CDF of the truncated distribution, never clipped.

.. code-block:: toml

    seed = 7
    [base]
    kind = "hydraulic"
    duration_s = 0.5
    [grid]
    controller = ["F", "D"]
    [montecarlo]
    samples = 100
    [montecarlo.parameters.payload_mass_kg]
    distribution = "normal"
    mean = 50.0
    sd = 10.0
    min = 20.0
    max = 80.0
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import AfterValidator, Field, model_validator

from motionbase.errors import ConfigError
from motionbase.presets.schema import FiniteFloat, Spec, validate
from motionbase.sweep.kinds import run_kind
from motionbase.sweep.run_kind import RunKind, Value

#: The distributions a Monte-Carlo parameter may follow, and the fields each needs (besides min/max).
DISTRIBUTIONS = {"normal": ("mean", "sd"), "uniform": ("low", "high"), "lognormal": ("median", "sigma")}


def _positive(value: float) -> float:
    if not value > 0:
        raise ValueError("must be > 0")
    return value


Positive = Annotated[float, Field(allow_inf_nan=False), AfterValidator(_positive)]


class _DistributionSpec(Spec):
    """Fields every distribution has: its name and optional truncation bounds."""

    min: FiniteFloat | None = None
    max: FiniteFloat | None = None

    @model_validator(mode="after")
    def _bounds_ordered(self) -> _DistributionSpec:
        if self.min is not None and self.max is not None and not self.min < self.max:
            raise ValueError(f"max: must be greater than min ({self.min:g}), got {self.max:g}")
        return self


class _NormalSpec(_DistributionSpec):
    distribution: Literal["normal"]
    mean: FiniteFloat
    sd: Positive


class _UniformSpec(_DistributionSpec):
    distribution: Literal["uniform"]
    low: FiniteFloat
    high: FiniteFloat

    @model_validator(mode="after")
    def _range(self) -> _UniformSpec:
        if not self.low < self.high:
            raise ValueError(f"high: must be greater than low ({self.low:g}), got {self.high:g}")
        lo = self.low if self.min is None else max(self.low, self.min)
        hi = self.high if self.max is None else min(self.high, self.max)
        if not lo < hi:
            raise ValueError(f"min: the bounds leave no part of [{self.low:g}, {self.high:g}]")
        return self


class _LognormalSpec(_DistributionSpec):
    distribution: Literal["lognormal"]
    median: Positive
    sigma: Positive

    @model_validator(mode="after")
    def _positive_max(self) -> _LognormalSpec:
        if self.max is not None and not self.max > 0:
            raise ValueError(f"max: must be > 0 for a lognormal (its values are positive), got {self.max:g}")
        return self


_DISTRIBUTION_SPECS: dict[str, type[_DistributionSpec]] = {
    "normal": _NormalSpec,
    "uniform": _UniformSpec,
    "lognormal": _LognormalSpec,
}


class _MonteCarloSpec(Spec):
    samples: Annotated[int, Field(ge=1)]
    parameters: dict[str, dict[str, Any]] = Field(default_factory=dict)


class _SweepDocument(Spec):
    seed: Annotated[int, Field(ge=0)]
    base: dict[str, Any]
    grid: dict[str, list[Any]] = Field(default_factory=dict)
    montecarlo: _MonteCarloSpec | None = None


@dataclass(frozen=True)
class Distribution:
    """One Monte-Carlo parameter's distribution, truncated to ``[low_bound, high_bound]``.

    Attributes
    ----------
    name : ``"normal"``, ``"uniform"`` or ``"lognormal"``.
    parameters : ``{"mean", "sd"}``, ``{"low", "high"}`` or ``{"median", "sigma"}`` (sigma of ln x).
    min, max : truncation bounds (``None``: unbounded on that side).
    """

    name: str
    parameters: Mapping[str, float]
    min: float | None = None
    max: float | None = None

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The truncated distribution's inverse CDF at probabilities ``u`` in (0, 1).

        Examples
        --------
        >>> d = Distribution("normal", {"mean": 0.0, "sd": 1.0}, min=0.0)
        >>> float(d.ppf(np.array([0.5]))[0])  # the median of a half-normal
        0.6744897501960817
        """
        from scipy import stats

        u = np.asarray(u, dtype=float)
        p = self.parameters
        if self.name == "uniform":
            lo = p["low"] if self.min is None else max(p["low"], self.min)
            hi = p["high"] if self.max is None else min(p["high"], self.max)
            return stats.uniform(loc=lo, scale=hi - lo).ppf(u)
        if self.name == "normal":
            mu, sd = p["mean"], p["sd"]
            a = -np.inf if self.min is None else (self.min - mu) / sd
            b = np.inf if self.max is None else (self.max - mu) / sd
            return stats.truncnorm(a, b, loc=mu, scale=sd).ppf(u)
        # lognormal: ln x is normal(ln median, sigma), truncated to [ln min, ln max]
        mu, sd = math.log(p["median"]), p["sigma"]
        a = -np.inf if self.min is None or self.min <= 0 else (math.log(self.min) - mu) / sd
        b = np.inf if self.max is None else (math.log(self.max) - mu) / sd
        return np.exp(stats.truncnorm(a, b, loc=mu, scale=sd).ppf(u))

    def to_dict(self) -> dict[str, object]:
        """The spec-file table of this distribution."""
        out: dict[str, object] = {"distribution": self.name, **self.parameters}
        if self.min is not None:
            out["min"] = self.min
        if self.max is not None:
            out["max"] = self.max
        return out


@dataclass(frozen=True)
class MonteCarlo:
    """The ``[montecarlo]`` table: how many samples, and each drawn parameter's distribution."""

    samples: int
    parameters: Mapping[str, Distribution] = field(default_factory=dict)


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: the base run, its variations and the seed every draw derives from.

    Attributes
    ----------
    seed : the recorded seed (``≥ 0``).
    kind : the base run's :class:`~motionbase.sweep.run_kind.RunKind`.
    settings : the ``[base]`` table's fixed settings, validated by ``kind.settings``.
    grid : parameter → the values the grid takes, in file order (the variants are the product).
    montecarlo : the Monte-Carlo table, or ``None`` (one sample per grid point).
    where : where the spec came from, for messages.
    """

    seed: int
    kind: RunKind
    settings: Spec
    grid: Mapping[str, tuple[Value, ...]] = field(default_factory=dict)
    montecarlo: MonteCarlo | None = None
    where: str = "spec"

    @property
    def samples(self) -> int:
        """Monte-Carlo samples per grid point (1 without a ``[montecarlo]`` table)."""
        return 1 if self.montecarlo is None else self.montecarlo.samples

    @property
    def grid_points(self) -> int:
        """Points of the grid (the product of its lists' lengths; 1 without a grid)."""
        return math.prod(len(v) for v in self.grid.values())

    @property
    def n_variants(self) -> int:
        """Variants: grid points × Monte-Carlo samples."""
        return self.grid_points * self.samples

    @property
    def varied(self) -> tuple[str, ...]:
        """Names of the varied parameters: the grid's, then the Monte-Carlo ones, in file order."""
        drawn = () if self.montecarlo is None else tuple(self.montecarlo.parameters)
        return (*self.grid, *drawn)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = "spec") -> SweepSpec:
        """Validate a spec document (a parsed TOML file, or a dict an experiment builds).

        Raises
        ------
        ConfigError
            ``where: field.path: what is wrong``.
        """
        doc = validate(_SweepDocument, dict(data), where)
        kind = _base_kind(doc.base, where)
        base = {k: v for k, v in doc.base.items() if k != "kind"}
        settings = validate(kind.settings, base, where, prefix="base.")
        grid = {name: _grid_values(kind, name, values, where) for name, values in doc.grid.items()}
        montecarlo = None
        if doc.montecarlo is not None:
            parameters = {
                name: _distribution(kind, name, table, grid, where) for name, table in doc.montecarlo.parameters.items()
            }
            montecarlo = MonteCarlo(doc.montecarlo.samples, parameters)
        return cls(doc.seed, kind, settings, grid, montecarlo, where)

    def to_dict(self) -> dict[str, Any]:
        """The spec as a document :meth:`from_dict` reads back (JSON-ready; written to ``summary.json``)."""
        out: dict[str, Any] = {
            "seed": self.seed,
            "base": {"kind": self.kind.name, **self.settings.model_dump(mode="json")},
        }
        if self.grid:
            out["grid"] = {name: list(values) for name, values in self.grid.items()}
        if self.montecarlo is not None:
            out["montecarlo"] = {
                "samples": self.montecarlo.samples,
                "parameters": {name: d.to_dict() for name, d in self.montecarlo.parameters.items()},
            }
        return out

    def describe(self) -> str:
        """One line: the kind, the variations and the variant count.

        Examples
        --------
        ``hydraulic runs: grid controller (2 points) × 100 Monte-Carlo samples of payload_mass_kg = 200
        variants, seed 7``
        """
        parts = []
        if self.grid:
            parts.append(f"grid {', '.join(self.grid)} ({self.grid_points} points)")
        if self.montecarlo is not None:
            drawn = ", ".join(self.montecarlo.parameters) or "the run's own noise only"
            parts.append(f"{self.samples} Monte-Carlo samples of {drawn}")
        what = " × ".join(parts) or "the base run alone"
        return f"{self.kind.name} runs: {what} = {self.n_variants} variants, seed {self.seed}"


def load_sweep_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec file (TOML).

    Raises
    ------
    ConfigError
        No such file, invalid TOML, or an invalid spec (one line naming the field).
    """
    import tomllib

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"spec: no such file {str(p)!r}")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"{p}: cannot read: {err}") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{p}: invalid TOML: {err}") from None
    return SweepSpec.from_dict(data, where=str(p))


def _base_kind(base: Mapping[str, Any], where: str) -> RunKind:
    name = base.get("kind")
    if name is None:
        raise ConfigError(f"{where}: base.kind: missing required field")
    if not isinstance(name, str):
        raise ConfigError(f"{where}: base.kind: must be a string")
    try:
        return run_kind(name)
    except ConfigError as err:
        raise ConfigError(f"{where}: base.{err}") from None


def _parameter(kind: RunKind, name: str, where: str, path: str):
    p = kind.parameters.get(name)
    if p is None:
        raise ConfigError(
            f"{where}: {path}: not a parameter of {kind.name} runs (they have {', '.join(kind.parameters)})"
        )
    return p


def _grid_values(kind: RunKind, name: str, values: list[Any], where: str) -> tuple[Value, ...]:
    path = f"grid.{name}"
    p = _parameter(kind, name, where, path)
    if not values:
        raise ConfigError(f"{where}: {path}: must list at least one value")
    out: list[Value] = []
    for i, v in enumerate(values):
        if p.categorical:
            if not isinstance(v, str) or v not in (p.choices or ()):
                raise ConfigError(f"{where}: {path}.{i}: must be one of {', '.join(p.choices or ())}, got {v!r}")
            out.append(v)
        else:
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ConfigError(f"{where}: {path}.{i}: must be a finite number, got {v!r}")
            out.append(float(v))
    if len(set(out)) != len(out):
        raise ConfigError(f"{where}: {path}: a value is listed twice")
    return tuple(out)


def _distribution(kind: RunKind, name: str, table: Mapping[str, Any], grid: Mapping, where: str) -> Distribution:
    path = f"montecarlo.parameters.{name}"
    p = _parameter(kind, name, where, path)
    if p.categorical:
        raise ConfigError(f"{where}: {path}: {name} is categorical; vary it in [grid], not by a distribution")
    if name in grid:
        raise ConfigError(f"{where}: {path}: {name} is in [grid] too; vary it one way")
    dist = table.get("distribution")
    if dist not in _DISTRIBUTION_SPECS:
        expected = ", ".join(sorted(_DISTRIBUTION_SPECS))
        got = "nothing" if dist is None else repr(dist)
        raise ConfigError(f"{where}: {path}.distribution: must be one of {expected}, got {got}")
    checked = validate(_DISTRIBUTION_SPECS[dist], dict(table), where, prefix=f"{path}.")
    return Distribution(
        dist, {k: float(getattr(checked, k)) for k in DISTRIBUTIONS[dist]}, min=checked.min, max=checked.max
    )


__all__ = ["DISTRIBUTIONS", "Distribution", "MonteCarlo", "SweepSpec", "load_sweep_spec"]
