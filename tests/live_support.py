"""Helpers shared by the live tests and the dashboard benchmark (``benchmarks/dashboard.py``): a test manoeuvre."""

import numpy as np

from motionbase.motion import STANDARD_GRAVITY, VehicleMotion


def manoeuvre(seconds: float) -> VehicleMotion:
    """A surge sine (2 m/s², 0.3 Hz) and a roll-rate sine (0.1 rad/s, 0.4 Hz) at 100 Hz: the rig moves the whole run."""
    t = np.arange(0.0, seconds, 0.01)
    f = np.zeros((len(t), 3))
    f[:, 2] = -STANDARD_GRAVITY
    f[:, 0] = 2.0 * np.sin(2 * np.pi * 0.3 * t)
    w = np.zeros((len(t), 3))
    w[:, 0] = 0.1 * np.sin(2 * np.pi * 0.4 * t)
    return VehicleMotion(t, f, w, np.gradient(w, t, axis=0), np.zeros((len(t), 3)))
