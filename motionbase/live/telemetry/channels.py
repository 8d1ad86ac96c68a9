"""X-Plane's telemetry channels: one table of where each quantity is, its unit and its sign.

Every X-Plane value motionbase reads — an RREF dataref or a DATA group slot —
is one row of :data:`CHANNELS`: ``SI value = X-Plane value · factor`` into
``quantity[component]`` of a :class:`~motionbase.live.telemetry.sample.TelemetrySample`
(body axes x forward, y right, z down; specific force f = a − g, so a level
aircraft at rest has ``f = (0, 0, −g0)``; rates p, q, r positive for roll right,
pitch up, yaw right).  :mod:`motionbase.live.telemetry.xplane` builds its RREF
subscription and its DATA layouts from this table and nothing else, and the
tests encode one packet per row.

Axes and signs (the sources, as quoted in the project's protocol review for
issue 13, §2.3):

- X-Plane's aircraft axes (DataRefs.txt, ``fside_aero`` "ACF X" sideways,
  ``fnrml_aero`` "ACF Y" upward, ``faxil_aero`` "ACF Z" backward): the g-loads are
  non-gravitational force over weight along them, so ``g_nrml = +1`` in level
  flight and ``g_axil < 0`` on a take-off roll (full throttle: ``f_x > 0``).
- px4xplane ``src/MAVLinkManager.cpp`` (v3.4.3, truth-capture replay):
  "x = -g_axil, y = +g_side, z = -g_nrml" into FRD.
- MatrixPilot ``Tools/HILSIM_XPlane/HILSIM.cpp`` (commit f5f42ac6): the same
  f_fwd = −g·g_axil, f_right = +g·g_side, f_down = −g·g_nrml; and Austin Meyer
  (2015-01-25): "P is roll, Q is pitch, and R is yaw, all in degrees per second
  about the aircraft axis".
- INAV-X-Plane-HITL ``src/simData.cpp`` agrees on x and z but implies the
  opposite y sign: ``g_side``'s sign is the best-validated one, not unanimous
  (check once live: right wing low on a sloped apron gives ``f_y < 0``).
- DATA slot maps: ArduPilot ``libraries/SITL/SIM_XPlane.cpp`` (group 4 g-loads in
  slots 4-6; group 16 X-Plane 11 ``gyro.x = data[2]; gyro.y = data[1]`` i.e. Q, P, R
  in rad/s, X-Plane 12 ``is_xplane12()`` P, Q, R in degrees; group 17 pitch, roll,
  heading in degrees) and QGroundControl ``src/comm/QGCXPlaneLink.cc`` (same
  slots for X-Plane 10).
- DATA group 4 *signs* are **contested**: ArduPilot and QGroundControl use
  ``+axial`` for f_x, the opposite of the dataref path; neither validated it with
  an estimator (ArduPilot runs X-Plane with its EKF off).  DATA's "g-load" rows
  display the same simulator variables as the datarefs, so motionbase uses the
  dataref signs and marks them ``contested``: check the surge sign on the runway
  before flying on ``xplane-data://``, or use RREF (``xplane://``, the default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from motionbase.motion import STANDARD_GRAVITY

__all__ = ["CHANNELS", "DEG", "Channel", "channels_for"]

G = STANDARD_GRAVITY
DEG = math.pi / 180.0

_PX4 = "px4xplane MAVLinkManager.cpp:563-569"
_MP = "MatrixPilot HILSIM.cpp (f5f42ac6)"
_AUSTIN = "Austin Meyer via MatrixPilot HILSIM.cpp"
_AP = "ArduPilot SIM_XPlane.cpp"
_QGC = "QGroundControl QGCXPlaneLink.cc"
_DREFS = "X-Plane DataRefs.txt"


@dataclass(frozen=True)
class Channel:
    """One X-Plane value: ``SI = value · factor`` into ``quantity[component]``.

    ``protocol`` is ``"rref"``, ``"data11"`` or ``"data12"``; ``name`` the dataref
    (RREF) or ``"group G slot S"`` (DATA, slots from 0); ``status`` is
    ``"established"`` when the sources agree, ``"contested"`` when they do not.
    """

    protocol: str
    name: str
    quantity: str
    component: int
    unit: str
    factor: float
    meaning: str
    sources: str
    status: str = "established"
    group: int | None = None
    slot: int | None = None


def _data(version, group, slot, quantity, component, unit, factor, meaning, sources, status="established"):
    return Channel(
        f"data{version}", f"group {group} slot {slot}", quantity, component, unit, factor, meaning, sources, status,
        group, slot,
    )  # fmt: skip


_RREF_ROWS = (
    ("sim/flightmodel/forces/g_axil", "specific_force", 0, "g", -G,
     "along ACF Z (aft): negative on a take-off roll; f_x = −g0·g_axil", f"{_PX4}; {_MP}; INAV simData.cpp"),
    ("sim/flightmodel/forces/g_side", "specific_force", 1, "g", G,
     "along ACF X (right); f_y = +g0·g_side (INAV implies −)", f"{_PX4}; {_MP}"),
    ("sim/flightmodel/forces/g_nrml", "specific_force", 2, "g", -G,
     "along ACF Y (up): +1 in level flight; f_z = −g0·g_nrml", f"{_PX4}; {_MP}; INAV simData.cpp"),
    ("sim/flightmodel/position/P", "angular_velocity", 0, "deg/s", DEG, "roll rate, right wing down +", _AUSTIN),
    ("sim/flightmodel/position/Q", "angular_velocity", 1, "deg/s", DEG, "pitch rate, nose up +", _AUSTIN),
    ("sim/flightmodel/position/R", "angular_velocity", 2, "deg/s", DEG, "yaw rate, nose right +", _AUSTIN),
    ("sim/flightmodel/position/P_dot", "angular_acceleration", 0, "deg/s²", DEG, "roll acceleration", _DREFS),
    ("sim/flightmodel/position/Q_dot", "angular_acceleration", 1, "deg/s²", DEG, "pitch acceleration", _DREFS),
    ("sim/flightmodel/position/R_dot", "angular_acceleration", 2, "deg/s²", DEG, "yaw acceleration", _DREFS),
    ("sim/flightmodel/position/phi", "attitude", 0, "deg", DEG, "roll, right wing down +", _DREFS),
    ("sim/flightmodel/position/theta", "attitude", 1, "deg", DEG, "pitch, nose up +", _DREFS),
    ("sim/flightmodel/position/psi", "attitude", 2, "deg", DEG, "true heading, 0-360", _DREFS),
    ("sim/time/paused", "paused", 0, "0/1", 1.0, "1 while paused", _DREFS),
    ("sim/time/total_running_time_sec", "time", 0, "s", 1.0, "keeps running while paused", _DREFS),
)  # fmt: skip

_DATA_COMMON = tuple(
    row
    for version in (11, 12)
    for row in (
        _data(version, 4, 5, "specific_force", 0, "g", -G, "g-load axial; sign as g_axil", f"{_AP}; {_QGC} (+axial)",
              "contested"),
        _data(version, 4, 6, "specific_force", 1, "g", G, "g-load side; sign as g_side", f"{_AP}; {_QGC}",
              "contested"),
        _data(version, 4, 4, "specific_force", 2, "g", -G, "g-load normal, +1 level", f"{_AP}; {_QGC}"),
        _data(version, 17, 1, "attitude", 0, "deg", DEG, "roll", f"{_AP}; {_QGC}"),
        _data(version, 17, 0, "attitude", 1, "deg", DEG, "pitch", f"{_AP}; {_QGC}"),
        _data(version, 17, 2, "attitude", 2, "deg", DEG, "true heading", f"{_AP}; {_QGC}"),
        _data(version, 1, 1, "time", 0, "s", 1.0, "total time (ArduPilot uses slot 2, mission time)", _AP),
    )
)  # fmt: skip

_DATA_RATES = (
    _data(11, 16, 1, "angular_velocity", 0, "rad/s", 1.0, "P, roll rate", f"{_AP} (X-Plane 11 branch); {_QGC}"),
    _data(11, 16, 0, "angular_velocity", 1, "rad/s", 1.0, "Q, pitch rate", f"{_AP} (X-Plane 11 branch); {_QGC}"),
    _data(11, 16, 2, "angular_velocity", 2, "rad/s", 1.0, "R, yaw rate", f"{_AP} (X-Plane 11 branch); {_QGC}"),
    _data(12, 16, 0, "angular_velocity", 0, "deg/s", DEG, "P, roll rate", f"{_AP} is_xplane12()"),
    _data(12, 16, 1, "angular_velocity", 1, "deg/s", DEG, "Q, pitch rate", f"{_AP} is_xplane12()"),
    _data(12, 16, 2, "angular_velocity", 2, "deg/s", DEG, "R, yaw rate", f"{_AP} is_xplane12()"),
)

#: Every channel motionbase reads from X-Plane.
CHANNELS: tuple[Channel, ...] = tuple(Channel("rref", *row) for row in _RREF_ROWS) + _DATA_COMMON + _DATA_RATES


def channels_for(protocol: str) -> tuple[Channel, ...]:
    """The rows of one protocol (``"rref"``, ``"data11"``, ``"data12"``), in table order."""
    return tuple(c for c in CHANNELS if c.protocol == protocol)
