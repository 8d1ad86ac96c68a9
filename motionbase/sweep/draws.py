"""A sweep's variants: the grid's product times the Monte-Carlo samples, every draw from the recorded seed.

Variant ``v = g * samples + j`` is grid point ``g`` (the grid's cartesian product in file order, the
last parameter varying fastest) with Monte-Carlo sample ``j``.

* **Common random numbers.** Sample ``j``'s drawn values and its seed are the same at every grid
  point, so a comparison across grid points (controller F against D) is paired.
* **One stream per parameter.** Parameter ``name`` of sample ``j`` is drawn from
  ``default_rng(SeedSequence(seed, spawn_key=(j, crc32(name))))``: adding or removing a parameter
  does not change the others' draws.  The stream gives one integer ``k`` uniform on ``[0, 2⁵²)``;
  ``u = (k + ½) / 2⁵²`` lies strictly inside (0, 1) and the value is the truncated distribution's
  inverse CDF at ``u`` (:meth:`~motionbase.sweep.spec.Distribution.ppf`).
* **The variant's seed** (for noise the run itself draws) is
  ``SeedSequence(seed, spawn_key=(j,)).generate_state(1, uint64)[0] & (2⁶³ − 1)``.
* **The key** of a variant, by which a rerun recognises a finished one, is the SHA-256 of the
  canonical JSON (sorted keys, no spaces, floats as their shortest round-trip text) of
  ``{"kind", "settings" (the validated [base] table), "values" (every parameter's value: the varied
  ones over the nominal ones), "seed" (the variant's)}``: everything the run's result depends on.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import zlib
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from motionbase.sweep.run_kind import RunKind, Value
from motionbase.sweep.spec import Distribution, SweepSpec

#: Bits of the integer behind each uniform draw.
UNIFORM_BITS = 52


@dataclass(frozen=True)
class Variant:
    """One run of a sweep.

    Attributes
    ----------
    index : ``v = grid_point * samples + sample``.
    grid_point, sample : where it sits in the grid and in the Monte-Carlo samples.
    seed : the variant's own seed (the same at every grid point of its sample).
    values : the varied parameters' values only (the kind's nominal values fill in the rest).
    key : SHA-256 hex digest identifying the computation (see the module docstring).
    """

    index: int
    grid_point: int
    sample: int
    seed: int
    values: Mapping[str, Value]
    key: str


def parameter_stream(seed: int, sample: int, name: str) -> np.random.Generator:
    """The random stream of parameter ``name`` in Monte-Carlo sample ``sample``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(sample, zlib.crc32(name.encode()))))


def sample_seed(seed: int, sample: int) -> int:
    """The seed of Monte-Carlo sample ``sample``'s runs: a non-negative 63-bit integer.

    Examples
    --------
    >>> sample_seed(7, 0) == sample_seed(7, 0) != sample_seed(7, 1)
    True
    """
    state = np.random.SeedSequence(seed, spawn_key=(sample,)).generate_state(1, np.uint64)[0]
    return int(state) & (2**63 - 1)


def uniforms(seed: int, samples: int, name: str) -> np.ndarray:
    """Parameter ``name``'s uniform draw in (0, 1) for each of ``samples`` Monte-Carlo samples."""
    scale = 2.0**-UNIFORM_BITS
    k = [parameter_stream(seed, j, name).integers(0, 2**UNIFORM_BITS) for j in range(samples)]
    return (np.array(k, dtype=np.float64) + 0.5) * scale


def draw(distribution: Distribution, seed: int, samples: int, name: str) -> np.ndarray:
    """Parameter ``name``'s value in each Monte-Carlo sample: the inverse CDF at its uniform draws."""
    return distribution.ppf(uniforms(seed, samples, name))


def grid_points(grid: Mapping[str, tuple[Value, ...]]) -> list[dict[str, Value]]:
    """The grid's cartesian product in file order (the last parameter varies fastest).

    Examples
    --------
    >>> grid_points({"a": (1.0, 2.0), "b": ("x", "y")})
    [{'a': 1.0, 'b': 'x'}, {'a': 1.0, 'b': 'y'}, {'a': 2.0, 'b': 'x'}, {'a': 2.0, 'b': 'y'}]
    >>> grid_points({})
    [{}]
    """
    names = list(grid)
    return [dict(zip(names, combo)) for combo in itertools.product(*(grid[n] for n in names))]


def variant_key(kind: RunKind, settings: Mapping[str, object], values: Mapping[str, Value], seed: int) -> str:
    """The SHA-256 hex digest of a run: its kind, settings, every parameter value and its seed."""
    doc = {"kind": kind.name, "settings": dict(settings), "values": kind.values(values), "seed": int(seed)}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def variants(spec: SweepSpec) -> list[Variant]:
    """Every variant of ``spec``, in index order (a pure function of the spec)."""
    n = spec.samples
    drawn = {}
    if spec.montecarlo is not None:
        drawn = {name: draw(d, spec.seed, n, name) for name, d in spec.montecarlo.parameters.items()}
    seeds = [sample_seed(spec.seed, j) for j in range(n)]
    settings = spec.settings.model_dump(mode="json")
    out = []
    for g, point in enumerate(grid_points(spec.grid)):
        for j in range(n):
            values: dict[str, Value] = {**point, **{name: float(x[j]) for name, x in drawn.items()}}
            key = variant_key(spec.kind, settings, values, seeds[j])
            out.append(Variant(g * n + j, g, j, seeds[j], values, key))
    return out


__all__ = ["UNIFORM_BITS", "Variant", "draw", "grid_points", "sample_seed", "uniforms", "variant_key", "variants"]
