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
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import Field

from motionbase.body import BodySpec, RigidBody, readonly
from motionbase.errors import ConfigError
from motionbase.presets.schema import NonNegativeFloat, PositiveFloat, Spec, Vector3

Joints = Annotated[list[Vector3], Field(min_length=6, max_length=6)]
PerActuator = Union[PositiveFloat, Annotated[list[PositiveFloat], Field(min_length=6, max_length=6)]]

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

    platform_radius: PositiveFloat
    base_radius: PositiveFloat
    platform_joint_angle_deg: Annotated[float, Field(gt=0, lt=120)]
    base_joint_angle_deg: Annotated[float, Field(gt=0, lt=120)]
    neutral_height: PositiveFloat


class ExplicitGeometrySpec(Spec):
    """Paper 002 §2: joint coordinates d_j in {B} and s_j⁽¹⁾ in {P}, m."""

    base_joints: Joints
    platform_joints: Joints
    neutral_height: PositiveFloat


class ActuatorSpec(Spec):
    min_length: PerActuator
    max_length: PerActuator
    max_velocity: PerActuator
    max_acceleration: PerActuator
    max_force: PerActuator | None = None
    #: Mass of the cylinder (base side) and the piston/rod (platform side), kg.
    cylinder_mass: NonNegativeFloat = 0.0
    piston_mass: NonNegativeFloat = 0.0
    #: Distance of the cylinder's centre of mass from the base joint, and of the
    #: piston's from the platform joint, along the actuator, m.
    cylinder_com_offset: NonNegativeFloat = 0.0
    piston_com_offset: NonNegativeFloat = 0.0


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
    reference_point: Vector3 = [0.0, 0.0, 0.0]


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
