"""What a sweep varies and measures: the contract between the sweep engine and a base run.

A :class:`RunKind` is one kind of base run (``"hydraulic"``, ``"cue"``, ``"rotary"``): the pydantic
schema of its ``[base]`` table (its fixed settings), the parameters a sweep may vary (each with its
nominal value, used when a sweep does not vary it), the metrics one run returns, and ``evaluate``,
a pure function of ``(settings, parameters, seed)``.  The engine calls ``evaluate`` once per variant,
in whatever process a Dask worker runs in, so it must be a module-level function of picklable
arguments, deterministic for a given seed, and must raise (any exception) on failure; the engine
records the error text and goes on.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from motionbase.errors import ConfigError
from motionbase.presets.schema import Spec

#: One parameter value: a number or, for a categorical parameter, one of its choices.
Value = float | str


@dataclass(frozen=True)
class Parameter:
    """One parameter a sweep may vary.

    Attributes
    ----------
    name : the name used in spec files and as the ``variants.parquet`` column.
    nominal : the value a run uses when the sweep does not vary it.
    unit : SI unit (``""`` for a dimensionless factor or a categorical choice).
    description : one line, for README tables and error messages.
    choices : the allowed values of a categorical parameter; ``None`` for a number.
    """

    name: str
    nominal: Value
    unit: str
    description: str
    choices: tuple[str, ...] | None = None

    @property
    def categorical(self) -> bool:
        return self.choices is not None


@dataclass(frozen=True)
class RunKind:
    """One kind of base run.

    Attributes
    ----------
    name : the ``kind`` a spec's ``[base]`` table names.
    description : one line.
    settings : pydantic schema (a :class:`~motionbase.presets.schema.Spec`) of the ``[base]`` table's
        other fields: the run's fixed settings.
    parameters : the variable parameters by name.
    metrics : names of the numbers ``evaluate`` returns, in a fixed order (the parquet columns).
    evaluate : ``evaluate(settings, values, seed) -> {metric: float}``; ``values`` holds every
        parameter of :attr:`parameters` (nominal unless varied); ``seed`` is the variant's own seed
        (for noise a run draws); raises on failure.
    """

    name: str
    description: str
    settings: type[Spec]
    parameters: Mapping[str, Parameter]
    metrics: tuple[str, ...]
    evaluate: Callable[[Spec, dict[str, Value], int], dict[str, float]]

    def values(self, varied: Mapping[str, Value]) -> dict[str, Value]:
        """Every parameter's value: the nominal ones with ``varied`` laid over them.

        Raises
        ------
        ConfigError
            ``varied`` names a parameter this kind does not have, or a choice it does not offer.
        """
        out: dict[str, Value] = {name: p.nominal for name, p in self.parameters.items()}
        for name, value in varied.items():
            p = self.parameters.get(name)
            if p is None:
                raise ConfigError(
                    f"{name}: not a parameter of {self.name} runs (they have {', '.join(self.parameters)})"
                )
            if p.choices is not None and value not in p.choices:
                raise ConfigError(f"{name}: must be one of {', '.join(p.choices)}, got {value!r}")
            out[name] = value
        return out


__all__ = ["Parameter", "RunKind", "Value"]
