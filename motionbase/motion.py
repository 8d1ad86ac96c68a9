"""The time series that flow between the blocks of motionbase.

``VehicleMotion``
    What the aircraft does, as the pilot would feel it: specific force at a
    reference point and body angular rates, in vehicle body axes (x forward,
    y right, z down).  Produced by flight-dynamics sources, logs and live
    telemetry; consumed by motion cueing.
``PlatformMotion``
    What the moving platform must do: its pose offset from neutral and its
    velocity and acceleration, in the rig base frame.  Produced by motion
    cueing or a trajectory; consumed by inverse kinematics.

Both are immutable containers of NumPy arrays with the sample index first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from motionbase.errors import DataError

#: Standard gravity, m/s² (ISO 80000-3).
STANDARD_GRAVITY = 9.80665

# Physical plausibility of vehicle motion: what no aircraft can do, so a value beyond it is corrupt
# data (a bit flip, a wrong unit, a spoofed packet).  One copy for the live telemetry check
# (live.telemetry.plausibility) and the log check (vehicle.log_checks); their docstrings tabulate
# the reasons.  Each vector component is checked on its own.
#: m/s², per component of f: 30 g, beyond ejection-seat loads; a crash in a simulator stays below.
MAX_PLAUSIBLE_SPECIFIC_FORCE = 30 * STANDARD_GRAVITY
#: rad/s, per body rate (1146 °/s): above any aircraft's roll rate.
MAX_PLAUSIBLE_RATE = 20.0
#: rad/s², per component: 20 rad/s reached in 0.1 s.
MAX_PLAUSIBLE_ANGULAR_ACCELERATION = 200.0
#: rad: Z-Y-X Euler pitch lies in [−π/2, π/2]; 1e-3 for float32 rounding of 90°.
MAX_PLAUSIBLE_PITCH = math.pi / 2 + 1e-3
#: rad, roll and yaw after unwrapping: they grow 2π per turn flown, so this is 160 000 turns.
MAX_PLAUSIBLE_UNWRAPPED_ANGLE = 1e6
#: s, |t|: 317 years of simulator uptime.
MAX_PLAUSIBLE_TIME = 1e10


def _as_series(name: str, value, n: int | None, width: int | None) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if width is None:
        if arr.ndim != 1:
            raise DataError(f"{name} must be a 1-D series, got shape {arr.shape}")
    elif arr.ndim != 2 or arr.shape[1] != width:
        raise DataError(f"{name} must have shape (N, {width}), got {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise DataError(f"{name} has {arr.shape[0]} samples, expected {n} (same as t)")
    if not np.all(np.isfinite(arr)):
        row = int(np.argwhere(~np.isfinite(arr))[0][0])
        raise DataError(f"{name} has a non-finite value at sample {row}")
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


def _check_time(t: np.ndarray) -> None:
    if t.shape[0] < 1:
        raise DataError("t is empty: a motion needs at least one sample")
    dt = np.diff(t)
    if np.any(dt <= 0):
        row = int(np.argmax(dt <= 0)) + 1
        raise DataError(f"t must increase strictly; sample {row} (t={t[row]:g} s) does not")


@dataclass(frozen=True, eq=False)
class VehicleMotion:
    """Vehicle motion at the simulator reference point, body axes.

    Attributes
    ----------
    t : (N,) s
    specific_force : (N, 3) m/s², f = a − g at the reference point, body axes
        (a level vehicle at rest has ``[0, 0, −9.80665]``).
    angular_velocity : (N, 3) rad/s, body rates p, q, r.
    angular_acceleration : (N, 3) rad/s², ṗ, q̇, ṙ.
    attitude : (N, 3) rad, roll, pitch, yaw (intrinsic Z-Y-X) of the body in the earth frame.
    """

    t: np.ndarray
    specific_force: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray
    attitude: np.ndarray

    def __post_init__(self) -> None:
        t = _as_series("t", self.t, None, None)
        _check_time(t)
        n = t.shape[0]
        object.__setattr__(self, "t", t)
        for name in ("specific_force", "angular_velocity", "angular_acceleration", "attitude"):
            object.__setattr__(self, name, _as_series(name, getattr(self, name), n, 3))

    def __len__(self) -> int:
        return self.t.shape[0]

    @property
    def dt(self) -> float:
        """Median sample interval, s."""
        return float(np.median(np.diff(self.t))) if len(self) > 1 else 0.0

    def slice(self, index: slice | np.ndarray) -> VehicleMotion:
        """The samples ``index`` selects (a slice or a boolean mask), every field alike.

        Examples
        --------
        >>> t = np.arange(5.0)
        >>> m = VehicleMotion(t, np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 3)))
        >>> m.slice(m.t <= 2.0).t.tolist()
        [0.0, 1.0, 2.0]
        """
        return VehicleMotion(
            self.t[index],
            self.specific_force[index],
            self.angular_velocity[index],
            self.angular_acceleration[index],
            self.attitude[index],
        )


@dataclass(frozen=True, eq=False)
class PlatformMotion:
    """Motion of the platform frame {P} in the base frame {B}.

    Attributes
    ----------
    t : (N,) s
    pose : (N, 6) offset from neutral ``[x, y, z, roll, pitch, yaw]`` (m, rad;
        intrinsic Z-Y-X; z down).
    velocity : (N, 3) m/s, linear velocity of the {P} origin in {B}.
    angular_velocity : (N, 3) rad/s, ω of {P} resolved in {B}.
    acceleration : (N, 3) m/s², linear acceleration of the {P} origin in {B}.
    angular_acceleration : (N, 3) rad/s², ε resolved in {B}.

    Examples
    --------
    One sample of a platform heaving up (−z) at 0.1 m/s while yawing at
    0.2 rad/s; ``twist`` and ``twist_rate`` are the ``[v; ω]`` and ``[a; ε]``
    that inverse kinematics takes:

    >>> import numpy as np
    >>> from motionbase.motion import PlatformMotion
    >>> m = PlatformMotion(t=[0.0], pose=np.zeros((1, 6)), velocity=[[0.0, 0.0, -0.1]],
    ...                    angular_velocity=[[0.0, 0.0, 0.2]], acceleration=np.zeros((1, 3)),
    ...                    angular_acceleration=np.zeros((1, 3)))
    >>> len(m), m.twist.tolist()
    (1, [[0.0, 0.0, -0.1, 0.0, 0.0, 0.2]])
    """

    t: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray

    def __post_init__(self) -> None:
        t = _as_series("t", self.t, None, None)
        _check_time(t)
        n = t.shape[0]
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "pose", _as_series("pose", self.pose, n, 6))
        for name in ("velocity", "angular_velocity", "acceleration", "angular_acceleration"):
            object.__setattr__(self, name, _as_series(name, getattr(self, name), n, 3))

    def __len__(self) -> int:
        return self.t.shape[0]

    @property
    def twist(self) -> np.ndarray:
        """(N, 6) ``[v, ω]`` as used by the Jacobian (paper 002 eq. 16)."""
        return np.concatenate([self.velocity, self.angular_velocity], axis=1)

    @property
    def twist_rate(self) -> np.ndarray:
        """(N, 6) ``[a, ε]`` (paper 002 eq. 22)."""
        return np.concatenate([self.acceleration, self.angular_acceleration], axis=1)


def is_uniform(t: np.ndarray, rel_tol: float = 1e-6) -> bool:
    """True if every sample interval equals the median one within ``rel_tol``."""
    if t.shape[0] < 3:
        return True
    steps = np.diff(t)
    dt = float(np.median(steps))
    return bool(np.all(np.abs(steps - dt) <= rel_tol * dt + 1e-9))


def resample_uniform(motion: VehicleMotion, dt: float | None = None) -> VehicleMotion:
    """The motion on a uniform time grid (linear interpolation), or itself if already uniform.

    ``dt`` defaults to the median sample interval.  Attitude angles are
    interpolated as given, so roll and yaw must be unwrapped (the log reader and
    the sources do that).
    """
    if dt is None and is_uniform(motion.t):
        return motion
    step = motion.dt if dt is None else float(dt)
    if not step > 0:
        raise DataError(f"t: cannot resample with a sample interval of {step!r} s")
    t = motion.t[0] + step * np.arange(int(np.floor((motion.t[-1] - motion.t[0]) / step + 1e-9)) + 1)

    def interp(values):
        return np.stack([np.interp(t, motion.t, values[:, k]) for k in range(values.shape[1])], axis=1)

    return VehicleMotion(
        t,
        interp(motion.specific_force),
        interp(motion.angular_velocity),
        interp(motion.angular_acceleration),
        interp(motion.attitude),
    )


def differentiate(values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Time derivative of samples ``values`` (N, ...) on the grid ``t`` (N,).

    ``numpy.gradient``: second-order central differences inside, second-order
    one-sided at the ends (``edge_order=2``; first order for N = 2; zero for N = 1).
    """
    values = np.asarray(values, dtype=float)
    n = values.shape[0]
    if n < 2:
        return np.zeros_like(values)
    return np.gradient(values, np.asarray(t, dtype=float), axis=0, edge_order=2 if n >= 3 else 1)


def numbered_columns(prefix: str, values: np.ndarray) -> dict[str, np.ndarray]:
    """``{prefix_1: values[:, 0], prefix_2: values[:, 1], ...}``: one table column per actuator (numbered from 1).

    Examples
    --------
    >>> list(numbered_columns("length", np.zeros((4, 6))))
    ['length_1', 'length_2', 'length_3', 'length_4', 'length_5', 'length_6']
    """
    values = np.asarray(values)
    return {f"{prefix}_{j + 1}": values[:, j] for j in range(values.shape[1])}
