"""Rigid bodies carried by a rig (platform, cabin, payload): mass properties and their TOML schema.

Shared by every rig kind (:mod:`motionbase.platform.rig`, :mod:`motionbase.rotary.rig`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydantic import Field

from motionbase.presets.schema import Spec, ranged


def readonly(a: object) -> np.ndarray:
    """A float copy of ``a`` that cannot be written to (descriptions are immutable)."""
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


# Ranges of a body's mass properties (with the reasons the errors show).
Mass = Annotated[
    float, ranged(0.0, 1e5, "kg", "100 t is beyond the largest simulator payloads (full-flight simulators carry ~15 t)")
]
# A 100 t body 10 m across has principal moments of about 1e7 kg m².
Moment = Annotated[float, ranged(0.0, 1e7, "kg m²", "beyond a 100 t body 10 m across; a unit slip (g cm² or g for kg)")]
Offset = Annotated[
    float, ranged(-100.0, 100.0, "m", "a centre of mass 100 m from the platform is a unit slip (mm for m)")
]


class BodySpec(Spec):
    """``[platform]`` / ``[payload]`` tables: mass, kg; principal moments about the centre of mass, kg m²;
    centre of mass in {P}, m."""

    mass: Mass
    inertia: Annotated[list[Moment], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]
    centre_of_mass: Annotated[list[Offset], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]


@dataclass(frozen=True, eq=False)
class RigidBody:
    """Mass properties of a rigid body carried by the platform."""

    mass: float
    inertia: np.ndarray  # (3, 3) about the centre of mass, {P} axes
    centre_of_mass: np.ndarray  # (3,) in {P}


def body_from_spec(spec: BodySpec) -> RigidBody:
    """The :class:`RigidBody` a validated ``[platform]``/``[payload]`` table describes."""
    return RigidBody(float(spec.mass), readonly(np.diag(spec.inertia)), readonly(spec.centre_of_mass))


def cylinder_payload(
    mass: float = 50.0, radius: float = 0.1, height: float = 0.2, base: ArrayLike = (0.0, 0.0, 0.0)
) -> RigidBody:
    """A solid upright cylinder standing on the platform at ``base`` ({P}, m): a payload.

    The defaults are paper 002's case K: "a 50 kg cylinder was rigidly fixed to the moving
    platform"; its size is not given — 0.1 m radius and 0.2 m height make it
    steel.  Its centre of mass is ``height / 2`` above ``base`` (−z is up).
    """
    it = mass * (3 * radius**2 + height**2) / 12.0
    ia = mass * radius**2 / 2.0
    com = np.asarray(base, float) + np.array([0.0, 0.0, -height / 2.0])
    return RigidBody(float(mass), np.diag([it, it, ia]), com)
