"""Physical plausibility of telemetry: what no aircraft can do, so a packet claiming it is corrupt.

A packet that decodes (right header, length, version, finite numbers) can still
carry garbage: a bit flip in an exponent, a random payload behind a valid header,
or a deliberate spoof.  These bounds reject it **before** it reaches any state — a
decoder's angle unwrapping, X-Plane RREF's merged channel values, the receiver's
timeline, the washout filters.

Bounds (each component of a vector is checked on its own):

=====================================  =========================  ==================================
quantity                               bound                      why
=====================================  =========================  ==================================
specific force f                       ≤ 30 g (294 m/s²)          beyond ejection-seat loads; a
                                                                  crash in a simulator stays below
body rates p, q, r                     ≤ 20 rad/s (1146 °/s)      above any aircraft's roll rate
angular acceleration ṗ, q̇, ṙ          ≤ 200 rad/s²               20 rad/s reached in 0.1 s
(when the sample carries it)
pitch θ                                ≤ π/2 + 1e-3 rad           Z-Y-X Euler pitch is in [−π/2, π/2]
                                                                  (1e-3 for float32 rounding of 90°)
roll φ, yaw ψ as sent (before          ≤ 4π                       every simulator sends them within
unwrapping)                                                       one or two turns (±π, [0, 2π),
                                                                  [0°, 360°))
roll φ, yaw ψ of a delivered sample    ≤ 1e6 rad                  unwrapped angles grow one 2π per
(after unwrapping)                                                turn flown: 160,000 turns
sample time t                          ≤ 1e10 s                   317 years of simulator uptime
=====================================  =========================  ==================================

The numbers (all but the raw-angle bound) are shared with the log check
(:mod:`motionbase.vehicle.log_checks`) and live in :mod:`motionbase.motion`.
Every value must also be finite.  :func:`raw_ok` checks the values of one
packet as decoded (before unwrapping), cheaply and without NumPy, for the
decoders; :func:`plausible` and :func:`reason` check a delivered
:class:`~motionbase.live.telemetry.sample.TelemetrySample`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from motionbase.live.telemetry.sample import TelemetrySample
from motionbase.motion import (
    MAX_PLAUSIBLE_ANGULAR_ACCELERATION,
    MAX_PLAUSIBLE_PITCH,
    MAX_PLAUSIBLE_RATE,
    MAX_PLAUSIBLE_SPECIFIC_FORCE,
    MAX_PLAUSIBLE_TIME,
    MAX_PLAUSIBLE_UNWRAPPED_ANGLE,
)

__all__ = [
    "MAX_PLAUSIBLE_ANGULAR_ACCELERATION",
    "MAX_PLAUSIBLE_PITCH",
    "MAX_PLAUSIBLE_RATE",
    "MAX_PLAUSIBLE_RAW_ANGLE",
    "MAX_PLAUSIBLE_SPECIFIC_FORCE",
    "MAX_PLAUSIBLE_TIME",
    "MAX_PLAUSIBLE_UNWRAPPED_ANGLE",
    "plausible",
    "raw_ok",
    "reason",
]

# The bounds shared with the log check (vehicle.log_checks) live in motionbase.motion; this one is
# only for packets, which carry roll and yaw before unwrapping.
MAX_PLAUSIBLE_RAW_ANGLE = 4 * math.pi  #: rad, roll and yaw as a packet sends them

_BOUND = {
    "specific_force": MAX_PLAUSIBLE_SPECIFIC_FORCE,
    "angular_velocity": MAX_PLAUSIBLE_RATE,
    "angular_acceleration": MAX_PLAUSIBLE_ANGULAR_ACCELERATION,
}


def _within(values: Sequence[float], bound: float) -> bool:
    # `abs(v) <= bound` is False for NaN, so this also checks finiteness.
    for v in values:
        if not abs(v) <= bound:
            return False
    return True


def raw_ok(
    specific_force: Sequence[float],
    angular_velocity: Sequence[float],
    attitude: Sequence[float],
    angular_acceleration: Sequence[float] | None = None,
    t: float = 0.0,
) -> bool:
    """Whether one packet's values (SI, attitude *before* unwrapping) are plausible.

    Plain Python on three-element sequences, for a decoder to call before it
    touches any state.
    """
    roll, pitch, yaw = attitude
    return (
        _within(specific_force, MAX_PLAUSIBLE_SPECIFIC_FORCE)
        and _within(angular_velocity, MAX_PLAUSIBLE_RATE)
        and abs(pitch) <= MAX_PLAUSIBLE_PITCH
        and abs(roll) <= MAX_PLAUSIBLE_RAW_ANGLE
        and abs(yaw) <= MAX_PLAUSIBLE_RAW_ANGLE
        and (angular_acceleration is None or _within(angular_acceleration, MAX_PLAUSIBLE_ANGULAR_ACCELERATION))
        and abs(t) <= MAX_PLAUSIBLE_TIME
    )


def reason(sample: TelemetrySample) -> str | None:
    """Why ``sample`` is implausible (one line naming the quantity), or None if it is plausible."""
    for name in ("specific_force", "angular_velocity", "angular_acceleration"):
        values = getattr(sample, name)
        if values is None:
            continue
        if len(values) != 3:
            return f"{name} has {len(values)} components, not 3"
        if not _within(values, _BOUND[name]):
            return f"{name} {[float(v) for v in values]} is not finite or beyond ±{_BOUND[name]:g}"
    att = sample.attitude
    if len(att) != 3:
        return f"attitude has {len(att)} components, not 3"
    if not abs(att[1]) <= MAX_PLAUSIBLE_PITCH:
        return f"pitch {float(att[1])!r} rad is not finite or beyond ±π/2"
    if not (abs(att[0]) <= MAX_PLAUSIBLE_UNWRAPPED_ANGLE and abs(att[2]) <= MAX_PLAUSIBLE_UNWRAPPED_ANGLE):
        bound = MAX_PLAUSIBLE_UNWRAPPED_ANGLE
        return f"roll/yaw {float(att[0])!r}, {float(att[2])!r} rad are not finite or beyond ±{bound:g}"
    if not abs(sample.t) <= MAX_PLAUSIBLE_TIME:
        return f"sample time {sample.t!r} s is not finite or beyond ±{MAX_PLAUSIBLE_TIME:g}"
    return None


def plausible(sample: TelemetrySample) -> bool:
    """True if :func:`reason` finds nothing wrong with ``sample``."""
    return reason(sample) is None
