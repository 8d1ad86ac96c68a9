"""Building a Stewart rig from its TOML description, with the checks that need kinematics.

:func:`load_stewart_rig` is the entry point: a built-in preset by name or a
TOML file by path, validated field by field by :class:`~motionbase.platform.rig.StewartSpec`,
then checked as a mechanism: the limits are ordered, no two joints coincide, the
six legs constrain all six DOF at neutral (the Jacobian is not singular) and
neutral is inside every actuator's stroke.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from motionbase import presets
from motionbase.body import body_from_spec, readonly
from motionbase.errors import ConfigError
from motionbase.platform.kinematics import inverse_kinematics, jacobian_condition
from motionbase.platform.rig import (
    ActuatorLimits,
    ExplicitGeometrySpec,
    ParametricGeometrySpec,
    StewartRig,
    StewartSpec,
    paper000_joints,
)
from motionbase.platform.workspace import smooth_move_time
from motionbase.presets.schema import validate

#: Largest Jacobian condition number at neutral for which six legs are taken to
#: form a platform.  Real hexapods sit between about 2 and 50; 1e6 only rejects
#: layouts that are singular up to rounding (coplanar or parallel legs).
MAX_NEUTRAL_CONDITION = 1e6

#: Longest soft start or park a rig description may need, s.  ``motionbase drive`` runs the soft start (park to
#: neutral) before the first cue and the park (anywhere in the stroke back to park) before it exits, each a smooth
#: move within half the actuator limits (:func:`~motionbase.platform.workspace.smooth_move_time`).  Real rigs need
#: a few seconds; a minute is already a rig nobody drives, and more means limits written in the wrong unit
#: (1e-12 m/s would take 10¹¹ s, so ``drive --duration 1`` would never end).
MAX_PARK_TIME_S = 60.0

__all__ = [
    "MAX_NEUTRAL_CONDITION",
    "MAX_PARK_TIME_S",
    "check_stewart_rig",
    "load_stewart_rig",
    "move_time_refusal",
    "stewart_rig_from_dict",
]


def _per_actuator(value) -> np.ndarray:
    return readonly(np.broadcast_to(np.asarray(value, dtype=float), (6,)))


def move_time_refusal(
    distances: dict[str, np.ndarray],
    max_velocity: np.ndarray,
    max_acceleration: np.ndarray,
    fields: tuple[str, str],
    units: tuple[str, str, str] = ("m", "m/s", "m/s²"),
) -> str | None:
    """Why the live stage's soft start or park would take longer than :data:`MAX_PARK_TIME_S`, or None.

    Parameters
    ----------
    distances : {move name: (n,) distance}
        The moves to time (``"park"``, ``"soft start"``), per actuator or axis.
    max_velocity, max_acceleration : (n,)
        The limits, in the units of ``units[1]`` and ``units[2]``.
    fields : (velocity field, acceleration field)
        The fields the message names: the one whose limit makes the move slow.
    units : (distance, velocity, acceleration unit)

    Returns
    -------
    ``"actuators.max_velocity: the park move over 0.6 m would take 9e+05 s at 1e-06 m/s (at most 60 s allowed)"``
    """
    v, a = np.asarray(max_velocity, dtype=float), np.asarray(max_acceleration, dtype=float)
    for move, distance in distances.items():
        d = np.asarray(distance, dtype=float)
        t = smooth_move_time(d, v, a)
        if t <= MAX_PARK_TIME_S:
            continue
        j = int(np.argmax([smooth_move_time(d[k], v[k], a[k]) for k in range(d.size)]))
        # The limit that makes it slow: the same move time with the other limit taken away.
        speed_limited = smooth_move_time(d[j], v[j], np.inf) >= smooth_move_time(d[j], np.inf, a[j])
        field, value, unit = (fields[0], v[j], units[1]) if speed_limited else (fields[1], a[j], units[2])
        shown = math.ceil(round(t * 10.0, 6)) / 10.0  # rounded up: never "would take 60 s (at most 60 s allowed)"
        return (
            f"{field}: the {move} move over {d[j]:.4g} {units[0]} would take {shown:.4g} s at {value:g} {unit} "
            f"(at most {MAX_PARK_TIME_S:g} s allowed)"
        )
    return None


def check_stewart_rig(rig: StewartRig, where: str) -> None:
    """Physical checks that pydantic's per-field checks cannot make.

    The limits are ordered; no two joints coincide; the legs form a platform at
    neutral; neutral is inside every stroke; the live stage's soft start (park
    to neutral) and park (the whole stroke back to park) finish within
    :data:`MAX_PARK_TIME_S`.
    """
    with np.errstate(all="ignore"):  # a warning must not print before the error line; the checks catch inf/nan
        _check_stewart_rig(rig, where)


def _check_stewart_rig(rig: StewartRig, where: str) -> None:
    lim = rig.limits
    for j in range(6):
        if lim.min_length[j] >= lim.max_length[j]:
            raise ConfigError(
                f"{where}: actuators.min_length ({lim.min_length[j]:g} m) must be below "
                f"actuators.max_length ({lim.max_length[j]:g} m) for actuator {j + 1}"
            )
    for name, pts in (("base_joints", rig.base_joints), ("platform_joints", rig.platform_joints)):
        d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2) + np.eye(6)
        if d.min() < 1e-6:
            a, b = (int(k) for k in np.unravel_index(np.argmin(d), d.shape))
            raise ConfigError(f"{where}: geometry.{name}: joints {a + 1} and {b + 1} coincide")
    # A platform exists only if the six legs constrain all six DOF at neutral.
    ik = inverse_kinematics(rig, np.zeros(6))
    if np.any(ik.lengths < 1e-6):
        raise ConfigError(f"{where}: geometry: a leg has zero length at neutral")
    cond = float(jacobian_condition(rig, np.zeros(6))[0])
    if not np.isfinite(cond) or cond > MAX_NEUTRAL_CONDITION:
        raise ConfigError(
            f"{where}: geometry: joints cannot form a platform (Jacobian at neutral is singular, "
            f"condition number {cond:.3g})"
        )
    for j, length in enumerate(rig.neutral_lengths):
        if not lim.min_length[j] <= length <= lim.max_length[j]:
            raise ConfigError(
                f"{where}: geometry.neutral_height: actuator {j + 1} is {length:.4f} m long at neutral, "
                f"outside [{lim.min_length[j]:g}, {lim.max_length[j]:g}] m"
            )
    # Park sits at min_length (the safety stage's default, less its few-mm margin, which only shortens the moves).
    moves = {"park": lim.max_length - lim.min_length, "soft start": rig.neutral_lengths - lim.min_length}
    problem = move_time_refusal(
        moves, lim.max_velocity, lim.max_acceleration, ("actuators.max_velocity", "actuators.max_acceleration")
    )
    if problem:
        raise ConfigError(f"{where}: {problem}")


def stewart_rig_from_spec(spec: StewartSpec, where: str) -> StewartRig:
    """The rig a validated description gives, checked as a mechanism (:func:`check_stewart_rig`)."""
    g = spec.geometry
    if isinstance(g, ParametricGeometrySpec):
        base, plat = paper000_joints(
            g.platform_radius, g.base_radius, np.radians(g.platform_joint_angle_deg), np.radians(g.base_joint_angle_deg)
        )
    else:
        base, plat = np.array(g.base_joints, float), np.array(g.platform_joints, float)
    a = spec.actuators
    limits = ActuatorLimits(
        min_length=_per_actuator(a.min_length),
        max_length=_per_actuator(a.max_length),
        max_velocity=_per_actuator(a.max_velocity),
        max_acceleration=_per_actuator(a.max_acceleration),
        max_force=None if a.max_force is None else _per_actuator(a.max_force),
    )
    with np.errstate(all="ignore"):  # the checks refuse a non-finite result; no numpy warning prints before it
        rig = _build(spec, base, plat, limits)
    check_stewart_rig(rig, where)
    return rig


def _build(spec: StewartSpec, base: np.ndarray, plat: np.ndarray, limits: ActuatorLimits) -> StewartRig:
    g, a = spec.geometry, spec.actuators
    return StewartRig(
        name=spec.name,
        description=spec.description,
        source=spec.source,
        base_joints=readonly(base),
        platform_joints=readonly(plat),
        neutral_position=readonly([0.0, 0.0, -g.neutral_height]),
        limits=limits,
        platform=body_from_spec(spec.platform),
        payload=body_from_spec(spec.payload),
        reference_point=readonly(spec.reference_point),
        cylinder_mass=a.cylinder_mass,
        piston_mass=a.piston_mass,
        cylinder_com_offset=a.cylinder_com_offset,
        piston_com_offset=a.piston_com_offset,
    )


def stewart_rig_from_dict(data: dict, where: str = "rig") -> StewartRig:
    """Validate a parsed TOML document of ``kind = "stewart"`` and build the rig.

    Raises
    ------
    ConfigError
        One line naming the field (``where: actuators.max_velocity: ...``).
    """
    # Explicit geometry is chosen by its keys so that errors name the right fields.
    geo = data.get("geometry") if isinstance(data, dict) else None
    if isinstance(geo, dict):
        explicit = "base_joints" in geo or "platform_joints" in geo
        validate(ExplicitGeometrySpec if explicit else ParametricGeometrySpec, geo, where, prefix="geometry.")
    return stewart_rig_from_spec(validate(StewartSpec, data, where), where)


def load_stewart_rig(name_or_path: str | Path) -> StewartRig:
    """Load a 6-DOF Stewart platform: a built-in preset by name, or a TOML file by path.

    Raises
    ------
    ConfigError
        Unknown preset, unreadable file, invalid TOML, an invalid description,
        or a rig of another kind.

    Examples
    --------
    >>> rig = load_stewart_rig("electric-6dof")
    >>> rig.kind, round(rig.neutral_height, 3)
    ('stewart', 1.4)
    """
    data, where = presets.load_toml("rigs", name_or_path, "rig")
    kind = data.get("kind")
    if kind != "stewart":
        raise ConfigError(f"{where}: kind: this needs a 6-DOF Stewart platform (kind = 'stewart'), got {kind!r}")
    return stewart_rig_from_dict(data, where)
