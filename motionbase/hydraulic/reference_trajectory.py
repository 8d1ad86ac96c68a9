"""Paper 002's test trajectory (eq. 53): the desired platform motion of its robustness study.

It sits in ``hydraulic/`` because every hydraulic closed-loop study runs along it: the Table 1
experiment (:mod:`motionbase.experiments.hydraulic_robustness`) and the sweeps' hydraulic runs
(:mod:`motionbase.sweep.hydraulic_run`).

Trajectory (eq. 53) and the one change of frames
------------------------------------------------
Paper 002 writes the desired motion in its own frames: the base frame π0 with
z *up* (``r_z = z1 + z sin 2πft``, z1 the height of the platform) and the
platform frame π1 of its multibody model, which is y-up: at rest
``φ2 = π/2``, i.e. ``R = Rx(π/2)`` maps π1's y axis (the platform normal) onto
π0's z axis.  Its orientation is z-x′-z″ (eq. 1): φ1 turns about the vertical
(yaw), φ2 − π/2 tilts about the node line (roll at rest), φ3 turns about π1's
z axis, which lies in the platform plane (pitch at rest), so the sequence is
far from its singularity at φ2 = 0.

:func:`paper_to_base` maps that motion into motionbase's frames once, here at
the edge: ``T = Rx(π) = diag(1, −1, −1)`` turns π0 (x forward, z up) into {B}
(x forward, y right, z down), and ``C = Rx(π/2)`` takes {P} coordinates into
π1's, so that

    r_B = T r,   R_B = T R(φ) C,   v_B = T v,   ω_B = T ω,   a_B = T a,   ε_B = T ε

(T is a proper rotation, so it maps angular vectors like linear ones).  At
rest ``R_B = T Rx(π/2) Rx(π/2) = Rx(π) Rx(π) = I``: the platform is level, and the pose is
the offset ``r_B − [0, 0, −h]`` with roll-pitch-yaw angles of ``R_B``.

Constants (paper 002 does not print them; chosen for hydraulic-6dof)
--------------------------------------------------------------------
``x = y = z = 0.05 m``, ``α = β = γ = 0.05 rad``, ``f = 0.5 Hz``, ``τ = 6 s``
(three periods), ``z1 = 1.1 m`` (the rig's neutral height, so the motion is
centred at neutral).  Along it the legs stay in 1.196–1.401 m of their
1.05–1.55 m stroke, reach 0.32 m/s of 0.5 m/s and 1.04 m/s² of 15 m/s²; the
hydraulic forces needed (inverse dynamics with leg masses plus friction) lie
≥ 13 kN inside the valves' force range of eq. 50; and every leg reverses its
velocity twice per period (six times in τ), the stick–slip events that
separate the friction cases.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from motionbase.errors import ConfigError
from motionbase.motion import PlatformMotion
from motionbase.platform.rig import StewartRig
from motionbase.rotations import (
    Z_X_Z,
    angular_acceleration,
    angular_velocity,
    elementary,
    euler_to_matrix,
    matrix_to_euler,
)

#: π0 (paper 002 base, z up) → {B} (z down): a half turn about x.
BASE_FROM_PAPER = np.diag([1.0, -1.0, -1.0])
#: {P} → π1 (paper 002's y-up platform frame): a quarter turn about x.
PAPER_PLATFORM_FROM_P = elementary("x", math.pi / 2)


@dataclass(frozen=True)
class TrajectoryParams:
    """Constants of paper 002 eq. 53 (module docstring for the choice), SI units."""

    x: float = 0.05
    y: float = 0.05
    z: float = 0.05
    z1: float = 1.1
    alpha: float = 0.05
    beta: float = 0.05
    gamma: float = 0.05
    f: float = 0.5
    tau: float = 6.0


def paper_trajectory(params: TrajectoryParams, t: np.ndarray) -> dict:
    """Paper 002 eq. 53 in the paper's frames: r, v, a (N, 3) in π0 and φ, φ̇, φ̈ (N, 3), z-x′-z″."""
    t = np.asarray(t, dtype=float)
    w = 2.0 * math.pi * params.f
    s, c = np.sin(w * t), np.cos(w * t)
    p = params
    r = np.stack([p.x * s, p.y * c, p.z1 + p.z * s], axis=1)
    v = w * np.stack([p.x * c, -p.y * s, p.z * c], axis=1)
    a = -w * w * np.stack([p.x * s, p.y * c, p.z * s], axis=1)
    phi = np.stack([p.alpha * c, math.pi / 2 + p.beta * s, p.gamma * s], axis=1)
    phid = w * np.stack([-p.alpha * s, p.beta * c, p.gamma * c], axis=1)
    phidd = -w * w * np.stack([p.alpha * c, p.beta * s, p.gamma * s], axis=1)
    return {"r": r, "v": v, "a": a, "phi": phi, "phi_rate": phid, "phi_accel": phidd}


def paper_to_base(rig: StewartRig, t: np.ndarray, paper: dict) -> PlatformMotion:
    """The one change of frames, paper 002 (π0, π1) → motionbase ({B}, {P}); module docstring."""
    T = BASE_FROM_PAPER
    omega = angular_velocity(paper["phi"], paper["phi_rate"], Z_X_Z)  # eq. 3, in π0
    eps = angular_acceleration(paper["phi"], paper["phi_rate"], paper["phi_accel"], Z_X_Z)  # eq. 5
    R = T @ euler_to_matrix(paper["phi"], Z_X_Z) @ PAPER_PLATFORM_FROM_P
    pose = np.concatenate([paper["r"] @ T.T - rig.neutral_position, matrix_to_euler(R)], axis=1)
    return PlatformMotion(
        t=t,
        pose=pose,
        velocity=paper["v"] @ T.T,
        angular_velocity=omega @ T.T,
        acceleration=paper["a"] @ T.T,
        angular_acceleration=eps @ T.T,
    )


def robustness_trajectory(
    rig: StewartRig, params: TrajectoryParams = TrajectoryParams(), dt: float = 1e-3, duration_s: float | None = None
) -> PlatformMotion:
    """Eq. 53 sampled every ``dt`` over ``[0, τ)`` (or ``duration_s``), in {B}."""
    tau = params.tau if duration_s is None else float(duration_s)
    if not (tau > 0 and dt > 0):
        raise ConfigError(f"duration and dt must be > 0, got {tau!r} and {dt!r}")
    t = np.arange(int(round(tau / dt))) * dt
    return paper_to_base(rig, t, paper_trajectory(params, t))


__all__ = [
    "BASE_FROM_PAPER",
    "PAPER_PLATFORM_FROM_P",
    "TrajectoryParams",
    "paper_to_base",
    "paper_trajectory",
    "robustness_trajectory",
]
