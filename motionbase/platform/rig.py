"""The 6-DOF Stewart platform description: immutable, validated on load.

A Stewart platform's geometry is given either by paper 000's parameters
(platform radius R, base radius R0, the angles β and β0 between the two joints
of a pair, neutral height) or by explicit joint coordinates (paper 002's d_j in
the base frame and s_j⁽¹⁾ in the platform frame).

Frames (see ARCHITECTURE.md for the drawing): base frame {B} and platform frame
{P} are both x forward, y right, z down; {B}'s origin is the centre of the base
joints, {P}'s the centre of the platform joints; at neutral {P} is parallel to
{B} at ``neutral_position = [0, 0, -h]``.

The TOML schema is the pydantic models below (``*Spec``).  This module holds
the description only; :mod:`motionbase.platform.loader` builds a rig from a
file and makes the checks that need kinematics (the legs must form a platform).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from motionbase.body import BodySpec, RigidBody, readonly
from motionbase.errors import ConfigError
from motionbase.presets.schema import Spec, per_item, ranged

# Physical ranges of the fields (each with the reason, shown in the error a value outside gets).  They refuse unit
# slips and absurd values before any kinematics runs; the loader's checks then judge the mechanism as a whole.
Coordinate = Annotated[
    float, ranged(-100.0, 100.0, "m", "a joint more than 100 m from the rig's centre is a unit slip (mm for m)")
]
Radius = Annotated[
    float,
    ranged(0.0, 100.0, "m", "the largest motion systems are tens of metres across; more is a unit slip", lo_open=True),
]
# The two joints of a pair are at most 120° apart, or they would pass the neighbouring pair.
PairAngle = Annotated[
    float,
    ranged(0.0, 120.0, "deg", "the two joints of a pair overlap the next pair at 120°", lo_open=True, hi_open=True),
]
NeutralHeight = Annotated[
    float, ranged(0.0, 100.0, "m", "no motion platform stands 100 m above its base", lo_open=True)
]
# Actuator lengths: a bench-top micro-hexapod's legs are a few cm, the largest motion systems' tens of metres.
Length = Annotated[float, ranged(0.01, 100.0, "m", "from a micro-hexapod's 1 cm legs to 100 m; outside is a unit slip")]
# Slower than 1 mm/s a soft start or a park takes minutes; faster than 1 km/s (three times the speed of sound) is a
# unit slip (mm/s written for m/s).
Velocity = Annotated[
    float, ranged(1e-3, 1e3, "m/s", "no motion-platform actuator moves slower than 1 mm/s or faster than 1 km/s")
]
# 0.01 m/s² cannot start a cue; 1e4 m/s² (1000 g) is beyond any actuator and a unit slip.
Acceleration = Annotated[
    float, ranged(1e-2, 1e4, "m/s²", "no actuator accelerates at less than 0.01 m/s² or more than 1000 g")
]
Force = Annotated[
    float, ranged(0.0, 1e7, "N", "the largest hydraulic actuators push a few MN; 10 MN is a unit slip", lo_open=True)
]
ActuatorMass = Annotated[float, ranged(0.0, 1e4, "kg", "an actuator heavier than 10 t is a unit slip (g for kg)")]
ComOffset = Annotated[float, ranged(0.0, 100.0, "m", "a centre of mass is on the actuator, under 100 m from its joint")]

Joints = Annotated[
    list[Annotated[list[Coordinate], Field(min_length=3, max_length=3)]], Field(min_length=6, max_length=6)
]
Point = Annotated[
    list[Annotated[float, ranged(-100.0, 100.0, "m", "a point 100 m from the platform is a unit slip (mm for m)")]],
    Field(min_length=3, max_length=3),
]


# Actuator limits: one number for all six actuators or one per actuator.
Lengths = Annotated[list[Length], per_item(Length, 6, "one per actuator"), Field(min_length=6, max_length=6)]
Velocities = Annotated[list[Velocity], per_item(Velocity, 6, "one per actuator"), Field(min_length=6, max_length=6)]
Accelerations = Annotated[
    list[Acceleration], per_item(Acceleration, 6, "one per actuator"), Field(min_length=6, max_length=6)
]
Forces = Annotated[list[Force], per_item(Force, 6, "one per actuator"), Field(min_length=6, max_length=6)]


__all__ = [
    "ActuatorLimits",
    "RigidBody",
    "StewartRig",
    "StewartSpec",
    "paper000_joints",
    "with_joints_moved",
    "with_payload",
]


# ----------------------------------------------------------------------------- file schema


class ParametricGeometrySpec(Spec):
    """Paper 000 §2.1: joints on two circles, in three pairs each."""

    platform_radius: Radius
    base_radius: Radius
    platform_joint_angle_deg: PairAngle
    base_joint_angle_deg: PairAngle
    neutral_height: NeutralHeight


class ExplicitGeometrySpec(Spec):
    """Paper 002 §2: joint coordinates d_j in {B} and s_j⁽¹⁾ in {P}, m."""

    base_joints: Joints
    platform_joints: Joints
    neutral_height: NeutralHeight


class ActuatorSpec(Spec):
    """``[actuators]``: limits one number for all six or one per actuator (m, m/s, m/s², N)."""

    min_length: Lengths
    max_length: Lengths
    max_velocity: Velocities
    max_acceleration: Accelerations
    max_force: Forces | None = None
    #: Mass of the cylinder (base side) and the piston/rod (platform side), kg.
    cylinder_mass: ActuatorMass = 0.0
    piston_mass: ActuatorMass = 0.0
    #: Distance of the cylinder's centre of mass from the base joint, and of the
    #: piston's from the platform joint, along the actuator, m.
    cylinder_com_offset: ComOffset = 0.0
    piston_com_offset: ComOffset = 0.0


class StewartSpec(Spec):
    kind: Literal["stewart"]
    name: str
    description: str = ""
    source: str = ""
    geometry: ParametricGeometrySpec | ExplicitGeometrySpec
    actuators: ActuatorSpec
    platform: BodySpec
    payload: BodySpec = BodySpec(mass=0.0)
    #: The simulator reference point (pilot's head) in {P}, m.
    reference_point: Point = [0.0, 0.0, 0.0]


# ----------------------------------------------------------------------------- runtime model


@dataclass(frozen=True, eq=False)
class ActuatorLimits:
    """Per-actuator limits, each an array of shape (6,), SI units."""

    min_length: np.ndarray
    max_length: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    max_force: np.ndarray | None = None

    @property
    def stroke(self) -> np.ndarray:
        return self.max_length - self.min_length


@dataclass(frozen=True, eq=False)
class StewartRig:
    """An immutable 6-DOF Stewart platform description.

    Attributes
    ----------
    base_joints : (6, 3) d_j, base joint centres in {B}, m.
    platform_joints : (6, 3) s_j⁽¹⁾, platform joint centres in {P}, m.
    neutral_position : (3,) {P} origin in {B} at neutral, m (``[0, 0, -h]``).
    limits : ActuatorLimits
    neutral_lengths : (6,) actuator lengths at neutral, m.
    """

    name: str
    description: str
    source: str
    base_joints: np.ndarray
    platform_joints: np.ndarray
    neutral_position: np.ndarray
    limits: ActuatorLimits
    platform: RigidBody
    payload: RigidBody
    reference_point: np.ndarray
    cylinder_mass: float = 0.0
    piston_mass: float = 0.0
    cylinder_com_offset: float = 0.0
    piston_com_offset: float = 0.0
    neutral_lengths: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        legs = self.neutral_position + self.platform_joints - self.base_joints
        object.__setattr__(self, "neutral_lengths", readonly(np.linalg.norm(legs, axis=1)))

    kind = "stewart"

    @property
    def neutral_height(self) -> float:
        return float(-self.neutral_position[2])

    def with_geometry_scaled(self, factor: float) -> StewartRig:
        """The same rig with every joint coordinate and the neutral height scaled
        (paper 002 case J: geometric parameters off by a percent)."""
        return StewartRig(
            name=f"{self.name}-scaled-{factor:g}",
            description=self.description,
            source=self.source,
            base_joints=readonly(self.base_joints * factor),
            platform_joints=readonly(self.platform_joints * factor),
            neutral_position=readonly(self.neutral_position * factor),
            limits=self.limits,
            platform=self.platform,
            payload=self.payload,
            reference_point=self.reference_point,
            cylinder_mass=self.cylinder_mass,
            piston_mass=self.piston_mass,
            cylinder_com_offset=self.cylinder_com_offset,
            piston_com_offset=self.piston_com_offset,
        )


def with_joints_moved(rig: StewartRig, base_offsets: np.ndarray, platform_offsets: np.ndarray) -> StewartRig:
    """The same rig with each joint centre moved: base joints by ``base_offsets`` (6, 3) in {B},
    platform joints by ``platform_offsets`` (6, 3) in {P}, m (a machine built off its drawing).

    Raises
    ------
    ConfigError
        An offset array is not (6, 3) of finite numbers.
    """
    moved = {}
    for name, joints, offsets in (
        ("base_offsets", rig.base_joints, base_offsets),
        ("platform_offsets", rig.platform_joints, platform_offsets),
    ):
        d = np.asarray(offsets, dtype=float)
        if d.shape != (6, 3) or not np.all(np.isfinite(d)):
            raise ConfigError(f"{name}: must be (6, 3) finite offsets in m, got shape {d.shape}")
        moved[name] = readonly(joints + d)
    return dataclasses.replace(rig, base_joints=moved["base_offsets"], platform_joints=moved["platform_offsets"])


def with_payload(rig: StewartRig, payload: RigidBody) -> StewartRig:
    """The same rig carrying ``payload`` rigidly (``rig.payload`` replaced)."""
    return dataclasses.replace(rig, payload=payload)


# ----------------------------------------------------------------------------- geometry


def paper000_joints(
    platform_radius: float, base_radius: float, platform_joint_angle: float, base_joint_angle: float
) -> tuple[np.ndarray, np.ndarray]:
    """Joint coordinates from paper 000 §2.1's radii and pair angles.

    Base joints sit in three pairs centred at azimuths 0°, 120°, 240° (azimuth
    measured in {B} from +x towards +y), the two joints of a pair ``β0`` apart;
    platform joints in three pairs centred at 60°, 180°, 300°, ``β`` apart.
    Leg k joins base joint k to the nearest platform joint of the neighbouring
    pair, so the legs zig-zag round the rig without crossing.  The layout is
    symmetric about the x-z plane.

    Returns
    -------
    base_joints, platform_joints : (6, 3) arrays, m (z = 0 in their own frames).
    """
    hb, hp = base_joint_angle / 2.0, platform_joint_angle / 2.0
    deg = np.pi / 180.0
    base_az = np.array([-hb, hb, 120 * deg - hb, 120 * deg + hb, 240 * deg - hb, 240 * deg + hb])
    plat_az = np.array([-60 * deg + hp, 60 * deg - hp, 60 * deg + hp, 180 * deg - hp, 180 * deg + hp, 300 * deg - hp])

    def circle(radius, az):
        return np.stack([radius * np.cos(az), radius * np.sin(az), np.zeros(6)], axis=1)

    return circle(base_radius, base_az), circle(platform_radius, plat_az)
