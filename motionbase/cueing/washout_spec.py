"""The washout TOML schema: pydantic models of a ``presets/washout/*.toml`` description.

A file names the washout and gives its input scaling and one table per filter::

    algorithm = "classical"              # optional: the cueing algorithm (this schema is "classical")
    name = "paper-000"
    [input]                              # optional: gains and limits (one number or one per axis x, y, z)
    specific_force_gain = [0.7, 0.7, 0.7]
    [translational.x]                    # x, y, z: high-pass with ≥ 2 zeros at s = 0
    num = [[1.0, 0.0, 0.0], [1.0, 0.0]]  # coefficients, or a list of factor polynomials
    den = [[1.0, 8.68, 9.61], [1.0, 0.2]]
    [tilt.pitch]                         # roll, pitch: low-pass, plus the tilt-rate limit
    omega_n = 1.02
    zeta = 1.0
    rate_limit_deg_s = 3.0
    [rotational.yaw]                     # roll, pitch, yaw: high-pass with ≥ 1 zero at s = 0
    omega_b = 0.5

A filter table is one of these shapes (chosen by the keys it has):
``num``/``den``; ``omega_n``, ``zeta`` and for a high-pass an optional
``omega_b`` (``s²/(s²+2ζω_n s+ω_n²) · s/(s+ω_b)``); ``omega_b`` alone
(``s/(s+ω_b)``); or ``enabled = false``, which switches the axis off (any
other fields it keeps are still type-checked, then ignored).

:class:`WashoutSpec` is validated strictly (a string or ``true`` is not a
number, unknown fields are errors) through :func:`motionbase.presets.schema.validate`,
whose one-line errors name the field; every filter is checked to be proper and
stable and to have the zeros at ``s = 0`` its channel's integrations need.
:meth:`WashoutSpec.model_arguments` turns a valid description into the
arguments of :class:`~motionbase.cueing.washout.ClassicalWashout`, in SI units.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, Union

from pydantic import AfterValidator, BeforeValidator, Discriminator, Field, Tag, field_validator

from motionbase.cueing.filters import ContinuousFilter
from motionbase.presets.schema import FiniteFloat, Spec, per_item, ranged

__all__ = ["DEFAULT_TILT_RATE_LIMIT_DEG_S", "WashoutSpec"]

#: Tilt-coordination rate limit when a file gives none: the usual 3 °/s keeps the
#: tilt itself below the pilot's rotation threshold (about 3 °/s in roll and pitch).
DEFAULT_TILT_RATE_LIMIT_DEG_S = 3.0


# ----------------------------------------------------------------------------- numbers and their ranges

# Scale factors on the vehicle's motion: 0 switches an axis's cue off, 1 passes it unscaled; a washout scales
# down, and amplifying a vehicle's motion more than 2x is beyond any published classical-washout setting.
Gain = Annotated[
    float, ranged(0.0, 2.0, "", "cueing scales the vehicle's motion down; no published setting amplifies it 2x")
]
# Limit on the scaled specific-force deviation from 1 g, m/s²: 10 g (98 m/s²) is beyond any vehicle a
# simulator reproduces, so a larger value is a unit slip.
SpecificForceLimit = Annotated[
    float, ranged(0.0, 100.0, "m/s²", "10 g is beyond any vehicle a simulator reproduces", lo_open=True)
]
# Limit on the scaled body rates, °/s: above twice the fastest aerobatic roll rate (about 420 °/s) it
# never engages.
AngularVelocityLimit = Annotated[
    float, ranged(0.0, 1000.0, "deg/s", "above twice the fastest aerobatic roll rate it never engages", lo_open=True)
]
# Tilt-coordination rate limit, °/s: meant to stay below the pilot's rotation threshold (~3 °/s); above
# 30 °/s the tilt itself is felt as a rotation and tilt coordination defeats its purpose.
TiltRateLimit = Annotated[
    float, ranged(0.0, 30.0, "deg/s", "above 30 °/s the tilt itself is felt as a rotation", lo_open=True)
]
# Natural and break frequencies, rad/s: washout and tilt filters break at 0.1-10 rad/s; 100 rad/s (16 Hz)
# is beyond any motion platform's bandwidth.
Frequency = Annotated[
    float, ranged(0.0, 100.0, "rad/s", "100 rad/s (16 Hz) is beyond any motion platform's bandwidth", lo_open=True)
]
# Damping ratio: 0.3-2 in practice; beyond 10 a second-order filter is two first-order ones far apart.
Damping = Annotated[
    float, ranged(0.0, 10.0, "", "beyond 10 a second-order filter is two first-order ones far apart", lo_open=True)
]
# Gravity, m/s²: any planetary surface (Jupiter's is 24.8); 100 or more is a unit slip (cm/s²).
Gravity = Annotated[
    float, ranged(0.0, 100.0, "m/s²", "Jupiter's is 24.8; 100 or more is a unit slip (cm/s²)", lo_open=True)
]


def _one_coefficient(value: object) -> object:
    """A bare number is a constant polynomial."""
    return [value] if isinstance(value, (int, float)) and not isinstance(value, bool) else value


def _one_form(value: list) -> list:
    if any(isinstance(v, list) for v in value) and not all(isinstance(v, list) for v in value):
        raise ValueError("give either coefficients or a list of factor lists, not a mix")
    return value


# Three numbers (x, y, z), or one for all axes.
_THREE = "must be 3 numbers (x, y, z) or one for all axes"
Gains = Annotated[list[Gain], per_item(Gain, 3, "x, y, z", _THREE)]
SpecificForceLimits = Annotated[list[SpecificForceLimit], per_item(SpecificForceLimit, 3, "x, y, z", _THREE)]
AngularVelocityLimits = Annotated[list[AngularVelocityLimit], per_item(AngularVelocityLimit, 3, "x, y, z", _THREE)]
# Polynomial coefficients, highest power first, or a list of factor polynomials multiplied together.  No
# range: each filter is checked for properness, stability and its zeros at s = 0 instead.
Polynomial = Annotated[
    list[Union[FiniteFloat, Annotated[list[FiniteFloat], Field(min_length=1)]]],
    Field(min_length=1),
    BeforeValidator(_one_coefficient),
    AfterValidator(_one_form),
]


# ----------------------------------------------------------------------------- filter shapes


class _FilterSpec(Spec):
    """A filter table.  ``enabled = false`` selects :class:`DisabledSpec`, so in the other shapes it is true."""

    enabled: bool = True

    def transfer_function(self) -> ContinuousFilter:
        """The filter the table describes."""
        raise NotImplementedError


class CoefficientsSpec(_FilterSpec):
    """``num(s)/den(s)``."""

    num: Polynomial
    den: Polynomial

    @field_validator("den")
    @classmethod
    def _nonzero(cls, den: list) -> list:
        factors = den if isinstance(den[0], list) else [den]
        if not all(any(f) for f in factors):
            raise ValueError("the denominator is zero")
        return den

    def transfer_function(self) -> ContinuousFilter:
        return ContinuousFilter.from_factors(self.num, self.den)


class SecondOrderHighPassSpec(_FilterSpec):
    """``s²/(s²+2ζω_n s+ω_n²)``, times ``s/(s+ω_b)`` with ``omega_b``."""

    omega_n: Frequency
    zeta: Damping
    omega_b: Frequency | None = None

    def transfer_function(self) -> ContinuousFilter:
        return ContinuousFilter.high_pass(self.omega_n, self.zeta, self.omega_b)


class FirstOrderHighPassSpec(_FilterSpec):
    """``s/(s+ω_b)``."""

    omega_b: Frequency

    def transfer_function(self) -> ContinuousFilter:
        return ContinuousFilter.high_pass(omega_b=self.omega_b)


class DisabledSpec(_FilterSpec):
    """``enabled = false``: the axis is off; parameters left in the table are checked, then ignored."""

    enabled: Literal[False]
    num: Polynomial | None = None
    den: Polynomial | None = None
    omega_n: Frequency | None = None
    zeta: Damping | None = None
    omega_b: Frequency | None = None

    def transfer_function(self) -> ContinuousFilter:
        return ContinuousFilter.zero()


class _TiltRate(Spec):
    rate_limit_deg_s: TiltRateLimit = DEFAULT_TILT_RATE_LIMIT_DEG_S


class TiltCoefficientsSpec(CoefficientsSpec, _TiltRate):
    """A tilt low-pass as ``num(s)/den(s)``, and the tilt-rate limit."""


class TiltLowPassSpec(_FilterSpec, _TiltRate):
    """``ω_n²/(s²+2ζω_n s+ω_n²)`` (unit DC gain), and the tilt-rate limit."""

    omega_n: Frequency
    zeta: Damping

    def transfer_function(self) -> ContinuousFilter:
        return ContinuousFilter.low_pass(self.omega_n, self.zeta)


class TiltDisabledSpec(DisabledSpec, _TiltRate):
    """A tilt axis switched off (its angle still moves no faster than the rate limit)."""


# The discriminators pick a filter shape from the keys a table has.  Their tags end in "Spec", which
# presets.schema.one_line drops from error paths, so errors name the field as written in the file.


def _common_shape(data: object) -> str | None:
    if not isinstance(data, dict):
        return "CoefficientsSpec"  # which then says "must be a table"
    if data.get("enabled", True) is False:
        return "DisabledSpec"
    if "num" in data or "den" in data:
        return "CoefficientsSpec"
    return None


def _high_pass_shape(data: object) -> str:
    shape = _common_shape(data)
    if shape is None:
        first_order = isinstance(data, dict) and "omega_b" in data and "omega_n" not in data and "zeta" not in data
        shape = "FirstOrderHighPassSpec" if first_order else "SecondOrderHighPassSpec"
    return shape


def _low_pass_shape(data: object) -> str:
    return _common_shape(data) or "LowPassSpec"


HighPass = Annotated[
    Union[
        Annotated[CoefficientsSpec, Tag("CoefficientsSpec")],
        Annotated[SecondOrderHighPassSpec, Tag("SecondOrderHighPassSpec")],
        Annotated[FirstOrderHighPassSpec, Tag("FirstOrderHighPassSpec")],
        Annotated[DisabledSpec, Tag("DisabledSpec")],
    ],
    Discriminator(_high_pass_shape),
]
LowPass = Annotated[
    Union[
        Annotated[TiltCoefficientsSpec, Tag("CoefficientsSpec")],
        Annotated[TiltLowPassSpec, Tag("LowPassSpec")],
        Annotated[TiltDisabledSpec, Tag("DisabledSpec")],
    ],
    Discriminator(_low_pass_shape),
]


# ----------------------------------------------------------------------------- channels


def _usable(axis: _FilterSpec, zeros_at_origin: int) -> _FilterSpec:
    """The axis's filter is proper, stable and has the zeros at s = 0 its channel's integrations need."""
    problem = axis.transfer_function().defect(zeros_at_origin)
    if problem is not None:
        raise ValueError(problem)
    return axis


class TranslationalSpec(Spec):
    """High-pass on the simulator-frame acceleration, integrated twice to position."""

    x: HighPass
    y: HighPass
    z: HighPass

    @field_validator("x", "y", "z")
    @classmethod
    def _washes_out(cls, axis: _FilterSpec) -> _FilterSpec:
        return _usable(axis, 2)  # integrated twice; a third zero returns the platform to neutral


class TiltSpec(Spec):
    """Low-pass of f_y (roll) and f_x (pitch) for tilt coordination."""

    roll: LowPass
    pitch: LowPass

    @field_validator("roll", "pitch")
    @classmethod
    def _stable(cls, axis: _FilterSpec) -> _FilterSpec:
        return _usable(axis, 0)


class RotationalSpec(Spec):
    """High-pass on the Euler-angle rates, integrated once to the angle."""

    roll: HighPass
    pitch: HighPass
    yaw: HighPass

    @field_validator("roll", "pitch", "yaw")
    @classmethod
    def _washes_out(cls, axis: _FilterSpec) -> _FilterSpec:
        return _usable(axis, 1)


class InputSpec(Spec):
    """Scale and limit on the vehicle's motion (about the 1-g rest value for the specific force)."""

    specific_force_gain: Gains = [1.0, 1.0, 1.0]
    specific_force_limit: SpecificForceLimits | None = None  # m/s²; none: unlimited
    angular_velocity_gain: Gains = [1.0, 1.0, 1.0]
    angular_velocity_limit_deg_s: AngularVelocityLimits | None = None  # none: unlimited


class WashoutSpec(Spec):
    """A classical-washout description (see the module docstring)."""

    algorithm: Literal["classical"] = "classical"  # the key motionbase.cueing.algorithm.load_cueing reads
    name: str
    description: str = ""
    source: str = ""
    gravity: Gravity | None = None  # none: standard gravity
    input: InputSpec = InputSpec()
    translational: TranslationalSpec
    tilt: TiltSpec
    rotational: RotationalSpec

    def model_arguments(self) -> dict[str, Any]:
        """Keyword arguments of :class:`~motionbase.cueing.washout.ClassicalWashout`, in SI units."""
        tr, ti, ro, inp = self.translational, self.tilt, self.rotational, self.input
        kw: dict[str, Any] = dict(
            name=self.name,
            description=self.description,
            source=self.source,
            translational=(tr.x.transfer_function(), tr.y.transfer_function(), tr.z.transfer_function()),
            tilt=(ti.roll.transfer_function(), ti.pitch.transfer_function()),
            rotational=(ro.roll.transfer_function(), ro.pitch.transfer_function(), ro.yaw.transfer_function()),
            tilt_rate_limit=tuple(math.radians(float(a.rate_limit_deg_s)) for a in (ti.roll, ti.pitch)),
            specific_force_gain=tuple(float(c) for c in inp.specific_force_gain),
            angular_velocity_gain=tuple(float(c) for c in inp.angular_velocity_gain),
        )
        if self.gravity is not None:
            kw["gravity"] = float(self.gravity)
        if inp.specific_force_limit is not None:
            kw["specific_force_limit"] = tuple(float(c) for c in inp.specific_force_limit)
        if inp.angular_velocity_limit_deg_s is not None:
            kw["angular_velocity_limit"] = tuple(float(c) * (math.pi / 180.0) for c in inp.angular_velocity_limit_deg_s)
        return kw
