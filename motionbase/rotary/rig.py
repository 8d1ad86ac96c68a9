"""The 3-DOF roll/pitch/yaw rig description of paper 001: axes, cabin, DC-motor chains.

The TOML schema is the pydantic models below (``*Spec``), motor tables
included, so ``motionbase rig show my-rig.toml`` checks every field a plant
will use (a negative armature resistance is a one-line
:class:`~motionbase.errors.ConfigError` on load, not when the plant is built).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from motionbase import presets
from motionbase.body import BodySpec, RigidBody, body_from_spec
from motionbase.errors import ConfigError
from motionbase.presets.schema import FiniteFloat, NonNegativeFloat, PositiveFloat, Spec, validate

__all__ = [
    "LiveMappingSpec",
    "MotorSpec",
    "MotorsSpec",
    "PidAxisSpec",
    "PidTableSpec",
    "RotaryAxis",
    "RotaryRig",
    "RotarySpec",
    "YawMotorSpec",
    "load_rotary_rig",
    "rotary_rig_from_dict",
]

AXES = ("roll", "pitch", "yaw")

# ----------------------------------------------------------------------------- file schema


class MotorSpec(Spec):
    """One ``[motors.<axis>]`` table of a rotary rig (SI units unless named)."""

    R_a: float = Field(gt=0, allow_inf_nan=False)
    L_a: float = Field(gt=0, allow_inf_nan=False)
    k_t: float = Field(gt=0, allow_inf_nan=False)
    k_b: float = Field(gt=0, allow_inf_nan=False)
    J_m: float = Field(ge=0, allow_inf_nan=False)
    c_m: float = Field(ge=0, allow_inf_nan=False)
    k_g: float = Field(gt=0, allow_inf_nan=False)
    d: float = Field(gt=0, allow_inf_nan=False)
    V_max: float = Field(gt=0, allow_inf_nan=False)
    deadband_pos: float = Field(0.0, ge=0, allow_inf_nan=False)
    deadband_neg: float = Field(0.0, ge=0, allow_inf_nan=False)
    adc_zero_count: float | None = Field(None, allow_inf_nan=False)
    adc_deg_per_count: float | None = Field(None, gt=0, allow_inf_nan=False)
    pwm_zero_count: float = Field(128.0, ge=0, le=255, allow_inf_nan=False)
    pwm_full_scale_counts: float = Field(127.0, gt=0, le=255, allow_inf_nan=False)

    @model_validator(mode="after")
    def _deadband_below_supply(self) -> MotorSpec:
        for name in ("deadband_pos", "deadband_neg"):
            if getattr(self, name) >= self.V_max:
                raise PydanticCustomError("deadband", f"{name}: must be below V_max ({self.V_max:g} V)")
        return self


class YawMotorSpec(MotorSpec):
    slack_deg: float = Field(0.0, ge=0, allow_inf_nan=False)
    k_s: float | None = Field(None, gt=0, allow_inf_nan=False)
    c_s: float = Field(0.0, ge=0, allow_inf_nan=False)
    J_d: float = Field(0.0, ge=0, allow_inf_nan=False)
    bearing_coulomb: float = Field(0.0, ge=0, allow_inf_nan=False)
    bearing_viscous: float = Field(0.0, ge=0, allow_inf_nan=False)


class MotorsSpec(Spec):
    """The ``[motors.roll]``, ``[motors.pitch]``, ``[motors.yaw]`` tables."""

    roll: MotorSpec | None = None
    pitch: MotorSpec | None = None
    yaw: YawMotorSpec | None = None


class PidAxisSpec(Spec):
    """One axis of the ``[pid]`` table: paper 001's gains (``K_i`` per second, ``K_d`` in seconds)."""

    kp: NonNegativeFloat
    ki: NonNegativeFloat = 0.0
    kd: NonNegativeFloat = 0.0
    tau_f: NonNegativeFloat = 0.0


class PidTableSpec(Spec):
    """The ``[pid]`` table: the rig's PID (:mod:`motionbase.rotary.pid`) as the live stage runs it.

    ``source`` says where the gains come from (their provenance); ``sample_time_s`` is the sample time
    they were tuned at.
    """

    source: str = ""
    sample_time_s: PositiveFloat = 0.07
    ema_alpha: float = Field(0.5, gt=0, le=1, allow_inf_nan=False)
    integral_limit: NonNegativeFloat = 20.0
    roll: PidAxisSpec
    pitch: PidAxisSpec
    yaw: PidAxisSpec


class LiveMappingSpec(Spec):
    """The ``[live]`` table: aircraft attitude → rig angles (:class:`motionbase.live.rotary_stage.AttitudeMapping`).

    Every field is optional; the mapping's defaults fill the rest (and check the values).
    """

    roll_gain: FiniteFloat | None = None
    pitch_gain: FiniteFloat | None = None
    yaw_gain: FiniteFloat | None = None
    margin_deg: NonNegativeFloat | None = None
    knee_fraction: FiniteFloat | None = None
    yaw_washout_s: PositiveFloat | None = None
    max_gap_s: PositiveFloat | None = None


class RotaryAxisSpec(Spec):
    min_angle_deg: FiniteFloat
    max_angle_deg: FiniteFloat
    max_rate_deg_s: PositiveFloat
    max_acceleration_deg_s2: PositiveFloat


class RotarySpec(Spec):
    kind: Literal["rotary"]
    name: str
    description: str = ""
    source: str = ""
    roll: RotaryAxisSpec
    pitch: RotaryAxisSpec
    yaw: RotaryAxisSpec
    platform: BodySpec
    #: Distance from the pivot to the platform centroid along −z (paper 001's z̄), m.
    centroid_height: NonNegativeFloat = 0.0
    #: Per-axis DC-motor chains (paper 001 Fig. 3); the plant needs all three.
    motors: MotorsSpec = MotorsSpec()
    #: The PID gains the live stage runs (tuned by ``motionbase experiment rotary-rig``), with their provenance.
    pid: PidTableSpec | None = None
    #: The live attitude mapping's rig-specific values.
    live: LiveMappingSpec | None = None


# ----------------------------------------------------------------------------- runtime model


@dataclass(frozen=True, eq=False)
class RotaryAxis:
    min_angle: float  # rad
    max_angle: float  # rad
    max_rate: float  # rad/s
    max_acceleration: float  # rad/s²


@dataclass(frozen=True, eq=False)
class RotaryRig:
    """An immutable 3-DOF roll/pitch/yaw rig description (paper 001)."""

    name: str
    description: str
    source: str
    roll: RotaryAxis
    pitch: RotaryAxis
    yaw: RotaryAxis
    platform: RigidBody
    centroid_height: float
    motors: MotorsSpec
    pid: PidTableSpec | None = None
    live: LiveMappingSpec | None = None

    kind = "rotary"

    @property
    def axes(self) -> tuple[RotaryAxis, RotaryAxis, RotaryAxis]:
        return (self.roll, self.pitch, self.yaw)


# ----------------------------------------------------------------------------- loading


def rotary_rig_from_spec(spec: RotarySpec, where: str) -> RotaryRig:
    axes = {}
    for name in ("roll", "pitch", "yaw"):
        s: RotaryAxisSpec = getattr(spec, name)
        if s.min_angle_deg >= s.max_angle_deg:
            raise ConfigError(f"{where}: {name}.min_angle_deg must be below {name}.max_angle_deg")
        axes[name] = RotaryAxis(
            np.radians(s.min_angle_deg),
            np.radians(s.max_angle_deg),
            np.radians(s.max_rate_deg_s),
            np.radians(s.max_acceleration_deg_s2),
        )
    return RotaryRig(
        name=spec.name,
        description=spec.description,
        source=spec.source,
        platform=body_from_spec(spec.platform),
        centroid_height=spec.centroid_height,
        motors=spec.motors,
        pid=spec.pid,
        live=spec.live,
        **axes,
    )


def _check_motor_tables(data: dict, where: str) -> None:
    """Name the two mistakes pydantic would report obscurely: an unknown axis, a yaw-only field elsewhere."""
    motors = data.get("motors")
    if not isinstance(motors, dict):
        return
    for axis in motors:
        if axis not in AXES:
            raise ConfigError(f"{where}: motors.{axis}: unknown axis (expected roll, pitch, yaw)")
    yaw_only = set(YawMotorSpec.model_fields) - set(MotorSpec.model_fields)
    for axis in ("roll", "pitch"):
        table = motors.get(axis)
        for key in sorted(set(table) & yaw_only if isinstance(table, dict) else ()):
            raise ConfigError(f"{where}: motors.{axis}.{key}: unknown field (slack and spring exist for yaw only)")


def rotary_rig_from_dict(data: dict, where: str = "rig") -> RotaryRig:
    """Validate a parsed TOML document of ``kind = "rotary"`` and build the rig.

    Raises
    ------
    ConfigError
        One line naming the field (``where: motors.roll.R_a: ...``).
    """
    _check_motor_tables(data, where)
    return rotary_rig_from_spec(validate(RotarySpec, data, where), where)


def load_rotary_rig(name_or_path: str | Path) -> RotaryRig:
    """Load a 3-DOF rotary rig: a built-in preset by name, or a TOML file by path.

    Examples
    --------
    >>> rig = load_rotary_rig("rotary-3dof")
    >>> rig.kind, rig.motors.yaw is not None
    ('rotary', True)
    """
    data, where = presets.load_toml("rigs", name_or_path, "rig")
    kind = data.get("kind")
    if kind != "rotary":
        raise ConfigError(f"{where}: kind: this needs a 3-DOF rotary rig (kind = 'rotary'), got {kind!r}")
    return rotary_rig_from_dict(data, where)
