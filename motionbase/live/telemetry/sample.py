"""One telemetry sample: what a live simulator says the aircraft is doing, in SI.

Every decoder in :mod:`motionbase.live.telemetry` turns a packet into a
:class:`TelemetrySample`.  Units are converted at the edge, in the decoder,
through intermediates named for their unit (``accel_fps2``, ``rate_deg_s``);
a sample holds SI only, in the frames of :mod:`motionbase.motion`:

- body axes x forward, y right, z down;
- ``specific_force`` f = a − g at the simulator's reference point (a level
  aircraft at rest has ``[0, 0, −9.80665]``), m/s²;
- ``angular_velocity`` body rates p, q, r, rad/s;
- ``attitude`` roll, pitch, yaw (intrinsic Z-Y-X) relative to north-east-down, rad.

A run of samples becomes a :class:`~motionbase.motion.VehicleMotion` with
:func:`samples_to_motion` (for logging a live session and replaying it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from motionbase.errors import DataError
from motionbase.motion import VehicleMotion

TWO_PI = 2.0 * np.pi


class _Marker:
    """A decoder's answer that is not a sample (a singleton per name, falsy)."""

    _instances: dict = {}

    def __new__(cls, name: str):
        if name not in cls._instances:
            obj = super().__new__(cls)
            obj._name = name
            cls._instances[name] = obj
        return cls._instances[name]

    def __repr__(self) -> str:
        return self._name

    def __bool__(self) -> bool:
        return False

    def __reduce__(self):
        return (_Marker, (self._name,))


#: Returned by a decoder for a valid packet that yields no sample yet (an X-Plane
#: RREF packet carrying only part of the subscribed datarefs, a DATA packet
#: without the groups the layout needs).  ``None`` means malformed.
NO_SAMPLE = _Marker("NO_SAMPLE")

#: Returned by a decoder for a well-formed packet whose values no aircraft can have
#: (:mod:`motionbase.live.telemetry.plausibility`); the decoder's state is left as it was.
IMPLAUSIBLE = _Marker("IMPLAUSIBLE")


def unwrap_angle(angle: float, previous: float | None) -> float:
    """``angle`` shifted by a multiple of 2π to lie within π of ``previous``.

    Simulators send heading in [0, 2π) or (−π, π]; a motion system's filters must
    see a continuous angle (as :mod:`motionbase.vehicle.jsbsim_flight` provides).
    """
    if previous is None:
        return angle
    return angle - TWO_PI * round((angle - previous) / TWO_PI)


@dataclass(frozen=True, eq=False, slots=True)
class TelemetrySample:
    """A decoded telemetry packet, SI units.

    Attributes
    ----------
    t : float
        Time of the sample, s: the simulator's own clock when the packet
        carries one, else the receive time.
    received_at : float
        Receiver's monotonic clock when the packet arrived, s.
    sequence : int
        Source sequence: a counter kept by the decoder, one per decoded packet
        (none of the supported protocols numbers its packets).
    specific_force : (3,) ndarray, m/s²
    angular_velocity : (3,) ndarray, rad/s
    attitude : (3,) ndarray, rad
    angular_acceleration : (3,) ndarray or None, rad/s² (when the source sends it)
    paused : bool or None
        The simulator is paused (None: the protocol does not say).
    """

    t: float
    received_at: float
    sequence: int
    specific_force: np.ndarray
    angular_velocity: np.ndarray
    attitude: np.ndarray
    angular_acceleration: np.ndarray | None = None
    paused: bool | None = None


def samples_to_motion(samples: Sequence[TelemetrySample]) -> VehicleMotion:
    """Stack samples into a :class:`VehicleMotion` (time from ``sample.t``).

    Angular acceleration is taken from the samples when every one carries it,
    otherwise differentiated from the body rates as for a log file
    (:func:`motionbase.vehicle.logfile.differentiate`).

    Raises
    ------
    DataError
        No samples, or times that do not increase strictly.
    """
    from motionbase.motion import differentiate

    if len(samples) == 0:
        raise DataError("no telemetry samples to turn into a motion")
    t = np.array([s.t for s in samples], dtype=float)
    w = np.stack([s.angular_velocity for s in samples])
    if all(s.angular_acceleration is not None for s in samples):
        wd = np.stack([s.angular_acceleration for s in samples])
    else:
        wd = differentiate(w, t)
    return VehicleMotion(
        t=t,
        specific_force=np.stack([s.specific_force for s in samples]),
        angular_velocity=w,
        angular_acceleration=wd,
        attitude=np.stack([s.attitude for s in samples]),
    )
