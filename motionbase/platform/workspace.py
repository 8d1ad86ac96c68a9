"""Workspace tools: actuator limit checks, Jacobian conditioning, reachable range.

Every actuator limit of a Stewart rig (stroke, velocity, acceleration) is checked
here and only here; the offline pipeline, the experiments and the live driver's
reports all call :func:`check_limits`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike

from motionbase.platform.kinematics import MAX_TILT, actuator_lengths, jacobian_condition, pose_to_transform
from motionbase.platform.rig import StewartRig

DOF_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")

#: Fraction of the velocity and acceleration limits a smooth sequencing move (the live safety stage's soft start,
#: ramp, fade and park) may use: the other half is left for the servo to follow the target.
TRANSITION_LIMIT_FRACTION = 0.5


def smooth_move_time(
    distance: ArrayLike,
    max_velocity: ArrayLike,
    max_acceleration: ArrayLike,
    fraction: float = TRANSITION_LIMIT_FRACTION,
) -> float:
    """Shortest smoothstep move over ``distance`` within ``fraction`` of the limits, s (the longest actuator's).

    The smoothstep ``S(x) = 3x² − 2x³`` over a time ``T`` peaks at ``1.5 D/T`` in
    speed and ``6 D/T²`` in acceleration; the live safety stage blends every
    mode change (soft start, park) this way, and a rig description is refused
    when the move would take too long (:mod:`motionbase.platform.loader`).
    Any unit works (m or rad) if all three arguments use it.

    Examples
    --------
    >>> smooth_move_time(0.6, 0.6, 10.0)  # 0.6 m at half of 0.6 m/s: speed-limited
    3.0
    """
    d, v, a = (np.asarray(x, dtype=float) for x in (distance, max_velocity, max_acceleration))
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        t = np.maximum(1.5 * d / (fraction * v), np.sqrt(6.0 * d / (fraction * a)))
    return float(np.max(t))


def rest_to_rest_time(distance: ArrayLike, max_velocity: ArrayLike, max_acceleration: ArrayLike) -> np.ndarray:
    """Time-optimal rest-to-rest move under speed and acceleration limits, s (per element)."""
    d, v, a = (np.asarray(x, dtype=float) for x in (distance, max_velocity, max_acceleration))
    cruise = d >= v**2 / a
    return np.where(cruise, d / v + v / a, 2.0 * np.sqrt(d / a))


@dataclass(frozen=True)
class Violation:
    """One interval during which one actuator exceeded one limit.

    ``excess`` is the worst amount beyond the limit (m, m/s or m/s²) and
    ``t_worst`` when it happened; times are in s (sample indices when no time
    base is given).
    """

    actuator: int  # 1-based
    limit: str  # "min_length", "max_length", "max_velocity", "max_acceleration"
    t_start: float
    t_end: float
    t_worst: float
    value: float
    bound: float
    excess: float

    def to_dict(self) -> dict:
        return asdict(self)

    def describe(self) -> str:
        unit = {"min_length": "m", "max_length": "m", "max_velocity": "m/s", "max_acceleration": "m/s²"}[self.limit]
        return (
            f"actuator {self.actuator} beyond {self.limit} by {self.excess:.4g} {unit} "
            f"(t = {self.t_start:g}–{self.t_end:g} s, worst {self.value:.4g} {unit} at {self.t_worst:g} s)"
        )


def _intervals(mask: np.ndarray) -> list[tuple[int, int]]:
    """Start and end (inclusive) indices of the runs of True in a 1-D mask."""
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def _violations_of(values, bound, limit, t, above, tol) -> list[Violation]:
    out = []
    excess = (values - bound) if above else (bound - values)
    for j in range(values.shape[1]):
        for a, b in _intervals(excess[:, j] > tol):
            k = a + int(np.argmax(excess[a : b + 1, j]))
            out.append(
                Violation(
                    actuator=j + 1,
                    limit=limit,
                    t_start=float(t[a]),
                    t_end=float(t[b]),
                    t_worst=float(t[k]),
                    value=float(values[k, j]),
                    bound=float(bound[j]),
                    excess=float(excess[k, j]),
                )
            )
    return out


def check_limits(
    rig: StewartRig,
    lengths: np.ndarray,
    velocities: np.ndarray | None = None,
    accelerations: np.ndarray | None = None,
    t: np.ndarray | None = None,
    tol: float = 1e-9,
) -> list[Violation]:
    """Every violation of the rig's actuator limits along a trajectory.

    Parameters
    ----------
    lengths, velocities, accelerations : (N, 6) or (6,), SI.  Velocity and
        acceleration limits apply to magnitudes.
    t : (N,) time stamps; sample indices when omitted.
    tol : slack below which an excess is not reported (round-off).

    Returns
    -------
    list of Violation, ordered by limit kind, actuator and time.

    Examples
    --------
    Heaving the electric rig 0.5 m up (−z) for one sample takes every actuator
    past its 1.933 m maximum length; neutral is inside:

    >>> import numpy as np
    >>> from motionbase.platform.loader import load_stewart_rig
    >>> from motionbase.platform.kinematics import actuator_lengths
    >>> from motionbase.platform.workspace import check_limits, within_limits
    >>> rig = load_stewart_rig("electric-6dof")
    >>> lengths = actuator_lengths(rig, [[0, 0, 0, 0, 0, 0], [0, 0, -0.5, 0, 0, 0], [0, 0, 0, 0, 0, 0]])
    >>> within_limits(rig, lengths).tolist()
    [True, False, True]
    >>> violations = check_limits(rig, lengths, t=[0.0, 0.1, 0.2])
    >>> [(v.actuator, v.limit) for v in violations][:2], len(violations)
    ([(1, 'max_length'), (2, 'max_length')], 6)
    >>> violations[0].describe()
    'actuator 1 beyond max_length by 0.1448 m (t = 0.1–0.1 s, worst 2.078 m at 0.1 s)'
    """
    lengths = np.atleast_2d(lengths)
    t = np.arange(lengths.shape[0], dtype=float) if t is None else np.asarray(t, dtype=float)
    lim = rig.limits
    out = _violations_of(lengths, lim.min_length, "min_length", t, False, tol)
    out += _violations_of(lengths, lim.max_length, "max_length", t, True, tol)
    if velocities is not None:
        out += _violations_of(np.abs(np.atleast_2d(velocities)), lim.max_velocity, "max_velocity", t, True, tol)
    if accelerations is not None:
        out += _violations_of(
            np.abs(np.atleast_2d(accelerations)), lim.max_acceleration, "max_acceleration", t, True, tol
        )
    return out


def within_limits(rig: StewartRig, lengths: np.ndarray) -> np.ndarray:
    """(N,) True where all six lengths are inside [min_length, max_length]."""
    lengths = np.atleast_2d(lengths)
    lim = rig.limits
    return np.all((lengths >= lim.min_length) & (lengths <= lim.max_length), axis=1)


def assembly_admissible(rig: StewartRig, pose: np.ndarray) -> np.ndarray:
    """(N,) True where the platform is on its side of the base and not tilted past ``MAX_TILT``.

    Actuator lengths alone cannot tell a platform from its mirror image below
    the base; this is the same rule forward kinematics applies to its solutions.
    """
    position, rotation = pose_to_transform(rig, np.atleast_2d(pose))
    joints_z = position[:, 2:3] + np.einsum("nk,jk->nj", rotation[:, 2, :], rig.platform_joints)
    return np.all(joints_z < 0.0, axis=1) & (rotation[:, 2, 2] > np.cos(MAX_TILT))


def condition_number(rig: StewartRig, pose: np.ndarray) -> np.ndarray:
    """Jacobian condition number at N poses (see :func:`kinematics.jacobian_condition`)."""
    return jacobian_condition(rig, pose)


def reachable_range(rig: StewartRig, max_offset: tuple[float, float] = (2.0, np.pi / 2), tol: float = 1e-7) -> dict:
    """Range along each single DOF from neutral, with the other five held at zero.

    The range ends where the first actuator reaches a length limit, the
    platform would leave its side of the base or tilt past ``MAX_TILT``, or the
    Jacobian becomes ill-conditioned.  Found by marching outward from neutral
    (1 mm or 0.1° steps, so a disconnected admissible region further out is
    never reported) and then bisecting the last step.

    Parameters
    ----------
    max_offset : search bound (m for translations, rad for rotations).

    Returns
    -------
    dict ``{dof: {"min": ..., "max": ..., "limiting_actuator_min": k, ...}}``,
    m for x/y/z and rad for roll/pitch/yaw.
    """
    out: dict[str, dict] = {}
    for i, name in enumerate(DOF_NAMES):
        bound, step = (max_offset[0], 1e-3) if i < 3 else (max_offset[1], np.radians(0.1))
        entry: dict[str, float | int | None] = {}
        for sign, key in ((-1.0, "min"), (1.0, "max")):
            grid = np.arange(step, bound + step, step)
            ok = _admissible_along(rig, i, sign * grid)
            first_bad = int(np.argmin(ok)) if not ok.all() else None
            if first_bad is None:
                lo = hi = bound
            else:
                lo, hi = (grid[first_bad - 1] if first_bad > 0 else 0.0), grid[first_bad]
                while hi - lo > tol:
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if _admissible_along(rig, i, np.array([sign * mid]))[0] else (lo, mid)
            entry[key] = sign * lo
            entry[f"limiting_actuator_{key}"] = _limiting_actuator(rig, i, sign * hi)
        out[name] = entry
    return out


def _admissible_along(rig: StewartRig, i: int, values: np.ndarray) -> np.ndarray:
    poses = np.zeros((values.shape[0], 6))
    poses[:, i] = values
    return (
        within_limits(rig, actuator_lengths(rig, poses))
        & assembly_admissible(rig, poses)
        & (condition_number(rig, poses) < 1e4)
    )


def _pose_along(i: int, value: float) -> np.ndarray:
    pose = np.zeros(6)
    pose[i] = value
    return pose


def _limiting_actuator(rig: StewartRig, i: int, value: float) -> int | None:
    """1-based actuator furthest beyond its limits at this offset (None if none is)."""
    lengths = actuator_lengths(rig, _pose_along(i, value))[0]
    lim = rig.limits
    excess = np.maximum(lengths - lim.max_length, lim.min_length - lengths)
    j = int(np.argmax(excess))
    return j + 1 if excess[j] > 0 else None
