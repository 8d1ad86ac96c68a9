"""The 3-DOF roll/pitch/yaw rig description of paper 001: axes, cabin, DC-motor chains.

The TOML schema is the pydantic models below (``*Spec``), motor tables
included, so ``motionbase rig show my-rig.toml`` checks every field a plant
will use (a negative armature resistance is a one-line
:class:`~motionbase.errors.ConfigError` on load, not when the plant is built).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import model_validator
from pydantic_core import PydanticCustomError

from motionbase import presets
from motionbase.body import BodySpec, RigidBody, body_from_spec
from motionbase.errors import ConfigError
from motionbase.platform.loader import move_time_refusal
from motionbase.presets.schema import Spec, ranged, validate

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


# Physical ranges of the motor-chain fields (each with the reason its error shows).  The chains are small DC
# gearmotors (paper 001: a full-scale seat rig); the bounds are wide enough for anything up to industrial servo
# drives and refuse unit slips (mH for H, counts for volts, ...).
Resistance = Annotated[float, ranged(0.0, 1e3, "ohm", "a drive motor's armature is milliohms to ohms", lo_open=True)]
Inductance = Annotated[
    float, ranged(0.0, 10.0, "H", "armature inductances are µH to mH; 10 H is a unit slip", lo_open=True)
]
MotorConstant = Annotated[
    float, ranged(0.0, 100.0, "SI (N m/A, V s/rad)", "motor constants are 0.001-10 in SI units", lo_open=True)
]
RotorInertia = Annotated[float, ranged(0.0, 100.0, "kg m²", "a rotor with gearbox input is far below 1 kg m²")]
MotorDamping = Annotated[
    float, ranged(0.0, 1e3, "N m s/rad", "viscous friction of a motor is a small fraction of its back-emf damping")
]
GearRatio = Annotated[
    float, ranged(0.0, 10.0, "m/rad", "metres of cable per motor radian: 10 is a 20 m drum", lo_open=True)
]
ForceArm = Annotated[float, ranged(0.0, 100.0, "m", "the force arm is the size of the rig", lo_open=True)]
Voltage = Annotated[
    float, ranged(0.0, 1e3, "V", "drive supplies are 12-600 V; 1 kV is a unit slip (mV for V)", lo_open=True)
]
Deadband = Annotated[float, ranged(0.0, 1e3, "V", "a dead-band is part of the supply voltage (checked against V_max)")]
AdcCount = Annotated[float, ranged(0.0, 65535.0, "counts", "the potentiometer ADC has at most 16 bits")]
AdcScale = Annotated[float, ranged(0.0, 360.0, "deg/count", "one ADC count is at most a full turn", lo_open=True)]
PwmCount = Annotated[float, ranged(0.0, 255.0, "counts", "the PWM command is one byte")]
PwmScale = Annotated[float, ranged(0.0, 255.0, "counts", "the PWM command is one byte", lo_open=True)]


class MotorSpec(Spec):
    """One ``[motors.<axis>]`` table of a rotary rig (SI units unless named)."""

    R_a: Resistance
    L_a: Inductance
    k_t: MotorConstant
    k_b: MotorConstant
    J_m: RotorInertia
    c_m: MotorDamping
    k_g: GearRatio
    d: ForceArm
    V_max: Voltage
    deadband_pos: Deadband = 0.0
    deadband_neg: Deadband = 0.0
    adc_zero_count: AdcCount | None = None
    adc_deg_per_count: AdcScale | None = None
    pwm_zero_count: PwmCount = 128.0
    pwm_full_scale_counts: PwmScale = 127.0

    @model_validator(mode="after")
    def _deadband_below_supply(self) -> MotorSpec:
        for name in ("deadband_pos", "deadband_neg"):
            if getattr(self, name) >= self.V_max:
                raise PydanticCustomError("deadband", f"{name}: must be below V_max ({self.V_max:g} V)")
        return self


class YawMotorSpec(MotorSpec):
    """``[motors.yaw]``: the motor chain, plus the free play and spring of paper 001's "sprung mass"."""

    slack_deg: Annotated[float, ranged(0.0, 90.0, "deg", "free play of a drive is degrees; 90° is no drive at all")] = (
        0.0
    )
    k_s: (
        Annotated[
            float,
            ranged(0.0, 1e8, "N m/rad", "stiffer than 1e8 N m/rad is a rigid shaft, so leave k_s out", lo_open=True),
        ]
        | None
    ) = None
    c_s: Annotated[float, ranged(0.0, 1e6, "N m s/rad", "a spring's damping is a fraction of its critical damping")] = (
        0.0
    )
    J_d: Annotated[float, ranged(0.0, 1e4, "kg m²", "a drive ring is lighter than the platform it turns")] = 0.0
    bearing_coulomb: Annotated[
        float, ranged(0.0, 1e5, "N m", "a bearing's friction torque is below the motor's stall torque")
    ] = 0.0
    bearing_viscous: Annotated[float, ranged(0.0, 1e5, "N m s/rad", "a bearing's viscous friction is small")] = 0.0


class MotorsSpec(Spec):
    """The ``[motors.roll]``, ``[motors.pitch]``, ``[motors.yaw]`` tables."""

    roll: MotorSpec | None = None
    pitch: MotorSpec | None = None
    yaw: YawMotorSpec | None = None


# PID gains act on ADC counts and give PWM counts (one byte): a gain of 1000 saturates on a thousandth of a count.
PidGain = Annotated[
    float, ranged(0.0, 1e3, "", "above 1000 the 8-bit output saturates on a thousandth of an ADC count")
]


class PidAxisSpec(Spec):
    """One axis of the ``[pid]`` table: paper 001's gains (``K_i`` per second, ``K_d`` in seconds)."""

    kp: PidGain
    ki: PidGain = 0.0
    kd: PidGain = 0.0
    tau_f: Annotated[float, ranged(0.0, 10.0, "s", "a derivative filter slower than 10 s removes the derivative")] = 0.0


class PidTableSpec(Spec):
    """The ``[pid]`` table: the rig's PID (:mod:`motionbase.rotary.pid`) as the live stage runs it.

    ``source`` says where the gains come from (their provenance); ``sample_time_s`` is the sample time
    they were tuned at.
    """

    source: str = ""
    sample_time_s: Annotated[float, ranged(1e-4, 10.0, "s", "a control loop runs at 0.1 Hz to 10 kHz")] = 0.07
    ema_alpha: Annotated[
        float, ranged(0.0, 1.0, "", "an EMA coefficient is a fraction; 1 is no filter", lo_open=True)
    ] = 0.5
    integral_limit: Annotated[float, ranged(0.0, 1e6, "counts", "the clamp on the integral of an 8-bit error")] = 20.0
    roll: PidAxisSpec
    pitch: PidAxisSpec
    yaw: PidAxisSpec


class LiveMappingSpec(Spec):
    """The ``[live]`` table: aircraft attitude → rig angles (:class:`motionbase.live.rotary_stage.AttitudeMapping`).

    Every field is optional; the mapping's defaults fill the rest (and check the values).
    """

    # Rig angle per aircraft angle; negative mirrors an axis.  Beyond 10 the rig exaggerates the aircraft tenfold.
    roll_gain: (
        Annotated[float, ranged(-10.0, 10.0, "", "a rig that turns ten times the aircraft's angle is a slip")] | None
    ) = None
    pitch_gain: (
        Annotated[float, ranged(-10.0, 10.0, "", "a rig that turns ten times the aircraft's angle is a slip")] | None
    ) = None
    yaw_gain: (
        Annotated[float, ranged(-10.0, 10.0, "", "a rig that turns ten times the aircraft's angle is a slip")] | None
    ) = None
    margin_deg: Annotated[float, ranged(0.0, 90.0, "deg", "a margin is a part of the travel")] | None = None
    knee_fraction: (
        Annotated[float, ranged(0.0, 1.0, "", "the knee is a fraction of the limit", hi_open=True)] | None
    ) = None
    yaw_washout_s: (
        Annotated[float, ranged(0.0, 3600.0, "s", "a yaw washout slower than an hour never returns", lo_open=True)]
        | None
    ) = None
    max_gap_s: (
        Annotated[float, ranged(0.0, 60.0, "s", "telemetry silent for a minute is lost, not late", lo_open=True)] | None
    ) = None


# An axis with end stops travels less than a full turn each way.
Angle = Annotated[float, ranged(-360.0, 360.0, "deg", "an axis with end stops turns less than a full turn each way")]


class RotaryAxisSpec(Spec):
    """``[roll]``, ``[pitch]``, ``[yaw]``: travel and limits of one axis."""

    min_angle_deg: Angle
    max_angle_deg: Angle
    max_rate_deg_s: Annotated[
        float, ranged(0.1, 3600.0, "deg/s", "slower than 0.1 °/s cannot cue; 3600 °/s is ten turns a second")
    ]
    max_acceleration_deg_s2: Annotated[
        float, ranged(0.1, 1e5, "deg/s²", "below 0.1 °/s² nothing starts; 1e5 °/s² is beyond any motor-driven seat")
    ]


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
    centroid_height: Annotated[
        float, ranged(0.0, 10.0, "m", "the pivot is inside the rig, well within 10 m of the centroid")
    ] = 0.0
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
        if not s.min_angle_deg <= 0.0 <= s.max_angle_deg:  # the live stage rests and fades to 0
            raise ConfigError(
                f"{where}: {name}.min_angle_deg: the travel [{s.min_angle_deg:g}, {s.max_angle_deg:g}] deg "
                "must include the neutral angle 0"
            )
        # The live stage parks at min_angle: its soft start and park must finish within MAX_PARK_TIME_S.
        problem = move_time_refusal(
            {"park": np.array([s.max_angle_deg - s.min_angle_deg]), "soft start": np.array([-s.min_angle_deg])},
            np.array([s.max_rate_deg_s]),
            np.array([s.max_acceleration_deg_s2]),
            (f"{name}.max_rate_deg_s", f"{name}.max_acceleration_deg_s2"),
            ("deg", "deg/s", "deg/s²"),
        )
        if problem:
            raise ConfigError(f"{where}: {problem}")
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
