"""Vehicle motion from the JSBSim flight-dynamics model.

JSBSim (the ``jsbsim`` package, with the aircraft and scripts it bundles under
``jsbsim.get_default_root_dir()``) integrates the full nonlinear equations of
motion of an aircraft.  This module flies it, quietly and with its file output
disabled, and turns what it computes into a :class:`~motionbase.motion.VehicleMotion`
at the pilot's eye:

1. specific force at the centre of mass ``f_cg = F / m`` from JSBSim's total
   non-gravitational body force (aerodynamics, propulsion, gear, external) and
   the current mass;
2. body rates ω and their rates ω̇, attitude;
3. the lever arm from the CG to the eye point, from the aircraft's
   ``<location name="EYEPOINT">`` and the current (fuel-dependent) CG;
4. :func:`motionbase.vehicle.reference_point.at_reference_point` (paper 000 §3.1).

JSBSim properties read (converted to SI here, at the edge)
-----------------------------------------------------------
- ``forces/fbx-total-lbs``, ``forces/fby-total-lbs``, ``forces/fbz-total-lbs``
  and ``inertia/mass-slugs``: ``f_cg = F / m`` (lbf/slug is ft/s²; JSBSim's
  total force excludes gravity, so this is the specific force).
- ``velocities/p-rad_sec``, ``velocities/q-rad_sec``, ``velocities/r-rad_sec``:
  ω in body axes, relative to the earth (the earth's 7.3e-5 rad/s is left out,
  so a parked aircraft has ω = 0).
- ``accelerations/pdot-rad_sec2``, ``accelerations/qdot-rad_sec2``,
  ``accelerations/rdot-rad_sec2``: ω̇.
- ``attitude/phi-rad``, ``attitude/theta-rad``, ``attitude/psi-rad``: roll,
  pitch, yaw relative to local north-east-down.
- ``metrics/eyepoint-x-in``, ``-y-in``, ``-z-in`` and ``inertia/cg-x-in``,
  ``-y-in``, ``-z-in``: eye point and CG in the structural frame.

JSBSim's structural frame has x aft, y right, z up (inches), so the eye
relative to the CG in body axes is ``r = 0.0254 · [−(x_ep − x_cg), y_ep − y_cg,
−(z_ep − z_cg)]`` m.  An aircraft that defines no eye point (all zero) gets
``r = 0``: the motion at the CG.  JSBSim computes its own pilot-station
acceleration (``accelerations/a-pilot-{x,y,z}-ft_sec2``, FGAuxiliary) from the
same equation; the tests check that the two agree.

Roll and yaw are unwrapped (continuous through ±π and 0/2π, starting in
[−π, π]) so that downstream filters see no jumps; they describe the same
rotations.

Scenarios
---------
``b737-takeoff``
    Boeing 737 on the runway, brakes on at idle for 2 s (at rest), then brakes
    off and full throttle; rotation at V_R = 135 kt CAS with a pitch-attitude
    controller (3 °/s to 15°), gear up above 50 ft, climb-out.  Paper 000's
    longitudinal case.  55 s.
``b737-turns``
    Boeing 737 trimmed at 10 000 ft and 250 kt CAS: bank to +30° (right) at
    3 s, to −30° at 15 s, wings level at 28 s, then a rudder doublet ±0.3 at
    32–36 s (sideslip, yaw); altitude held through pitch, controls slewed as
    a pilot moves them.  45 s.
``b737-landing``
    Boeing 737, gear down and full flap, trimmed on a 3° glideslope at 200 ft
    and 140 kt CAS: the glideslope held through pitch, flare from 40 ft (sink
    rate brought down in proportion to height, throttle to idle over 3 s),
    main-gear touchdown at about 2 ft/s sink, nose lowered, brakes 2 s later;
    rollout.  Heave and pitch cues of a landing.  30 s.
``b737-pitch``
    Boeing 737 trimmed at 10 000 ft and 250 kt CAS: pitch attitude +5° at 2 s,
    back to trim at 10 s (pitch rates of about 3 °/s, ±0.3 g), then an elevator
    doublet ∓0.15 at 18–21 s and the free short-period and phugoid response;
    wings held level, elevator slewed as a pilot moves it.  30 s.
``b737-yaw``
    Boeing 737 trimmed at 10 000 ft and 250 kt CAS: a rudder doublet ±0.2 at
    2–6 s and the Dutch roll after it, then a rudder step 0.15 at 16–24 s (a
    steady sideslip) and its release; wings held level through the ailerons.
    30 s.
``jsbsim:<script>``
    Any JSBSim script, a path relative to the JSBSim root (``jsbsim:scripts/c1723.xml``)
    or absolute; run to its end time or ``duration_s``.

The integration step is the output interval divided by the smallest integer
that makes it at most 1/120 s (JSBSim's usual rate): 200 Hz for 100 Hz output.

Bounds
------
The output rate is between :data:`MIN_SAMPLE_RATE_HZ` (1 Hz) and
:data:`MAX_SAMPLE_RATE_HZ` (1000 Hz): JSBSim integrates at
:data:`MIN_INTEGRATION_RATE_HZ` (120 Hz) or faster anyway, and a motion
platform's servo loop runs at 1 kHz or slower, so a faster output only costs
memory (10⁹ Hz would need gigabytes before the first second).  A flight holds
at most :data:`MAX_FLIGHT_SAMPLES` (10⁶) samples in memory — 2.8 h at 100 Hz,
16.7 min at 1 kHz, about 0.5 GB at the peak; a longer one is refused before it
starts (the script's end time × the rate) or when it reaches the bound (a
script that resets itself), naming ``duration_s``.  Every bundled script but
four (3 h and longer) fits at 100 Hz.

Re-initialisation inside a script
---------------------------------
A script may trim the aircraft again (``simulation/do_simple_trim``) or reset
it to its initial conditions (``simulation/reset``) in mid-flight:
``scripts/c172_elevator_doublet.xml`` trims at t = 1 s and again at 20 s, which
sets the yaw rate from 8.5 °/s to 0 in one step, a jump no physical motion
explains (the washout answers it with a 2.5 g spike).  The flight watches
JSBSim's own signals after every integration step — ``simulation/trim-completed``
(set by every successful trim; cleared here after each) and
``simulation/sim-time-sec`` going back (a reset) — and the recording starts
with the first sample after the last one; :attr:`FlightRecord.notes` says so
("JSBSim re-initialised the aircraft 2 times (the script's trim at t = 1.00 s,
trim at t = 20.00 s); the recording starts after the last (the first 20.00 s
are dropped)").  Times stay
those of the flight from its start (monotonic through a reset), so the
recording of the doublet runs from t = 20 s to 40 s.  ``duration_s`` bounds
the time flown, the dropped part included.  The built-in scenarios trim in
their set-up, before the first sample: they are never cut.  JSBSim's signals, not a
jump in the data, decide: its sampled ω̇ spikes at gear contact (up to 5× the
step it should explain at 100 Hz, more at 20 Hz in the bundled scripts), so a
threshold on "a step no ω̇ explains" either misses a re-trim or cries wolf.
"""

from __future__ import annotations

import math
import os
import tempfile
import threading
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType

import jsbsim
import numpy as np

from motionbase.errors import ConfigError, ConvergenceError
from motionbase.motion import STANDARD_GRAVITY, VehicleMotion
from motionbase.vehicle.reference_point import at_reference_point

FT = 0.3048  #: m per foot (exact)
INCH = 0.0254  #: m per inch (exact)
MIN_INTEGRATION_RATE_HZ = 120.0
#: Hz: a slower output would not describe a flight's motion cues (the washout's bands reach 1 Hz and more).
MIN_SAMPLE_RATE_HZ = 1.0
#: Hz: JSBSim integrates at ≥ MIN_INTEGRATION_RATE_HZ anyway, and a motion platform's servo loop runs at ≤ 1 kHz.
MAX_SAMPLE_RATE_HZ = 1000.0
#: Samples a flight may hold in memory (about 0.5 GB at the peak): 2.8 h at 100 Hz, 16.7 min at 1 kHz.
MAX_FLIGHT_SAMPLES = 1_000_000
SCRIPT_PREFIX = "jsbsim:"

_FORCE = ("forces/fbx-total-lbs", "forces/fby-total-lbs", "forces/fbz-total-lbs")
_MASS = "inertia/mass-slugs"
_RATES = ("velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec")
_RATE_RATES = ("accelerations/pdot-rad_sec2", "accelerations/qdot-rad_sec2", "accelerations/rdot-rad_sec2")
_ATTITUDE = ("attitude/phi-rad", "attitude/theta-rad", "attitude/psi-rad")
_EYE = ("metrics/eyepoint-x-in", "metrics/eyepoint-y-in", "metrics/eyepoint-z-in")
_CG = ("inertia/cg-x-in", "inertia/cg-y-in", "inertia/cg-z-in")
_STATE = _FORCE + (_MASS,) + _RATES + _RATE_RATES + _ATTITUDE + _EYE + _CG
# Set to 1 by every successful trim (FGFDMExec::DoTrim); cleared here to see the next one.
_TRIM_COMPLETED = "simulation/trim-completed"

#: A pilot: called before every integration step with the executive and the sim time (s).
Pilot = Callable[[jsbsim.FGFDMExec, float], None]


@dataclass(frozen=True)
class Scenario:
    """A built-in flight: how to set JSBSim up and who flies it.

    ``start(fdm)`` loads the aircraft, sets and runs the initial conditions
    (trimmed) and returns the pilot for the run.
    """

    name: str
    description: str
    aircraft: str
    duration_s: float
    start: Callable[[jsbsim.FGFDMExec], Pilot] = field(repr=False)


@dataclass(frozen=True, eq=False)
class FlightRecord:
    """Everything one JSBSim run produced.

    Attributes
    ----------
    motion : VehicleMotion
        At the pilot's eye (the simulator reference point).
    motion_cg : VehicleMotion
        The same flight at the centre of mass.
    eye_offset_m : (N, 3) ndarray
        Eye relative to the CG, body axes, m (moves a little as fuel burns).
    properties : mapping of str to (N,) ndarray
        Extra JSBSim properties asked for with ``record=``, in JSBSim's units
        (named in the property, e.g. ``position/h-agl-ft``).
    aircraft : str
        JSBSim model name.
    integration_dt : float
        JSBSim step, s.
    notes : tuple of str
        What a run summary should record about the flight: a re-initialisation
        inside the script and the part of the flight dropped before it.  Empty
        for the built-in scenarios.
    flight_start_s : float, optional
        The time of the flight's first sample, the dropped part included: ``--start`` and ``--duration``
        count from it, as the flight flown for them does.
    """

    motion: VehicleMotion
    motion_cg: VehicleMotion
    eye_offset_m: np.ndarray
    properties: Mapping[str, np.ndarray]
    aircraft: str
    integration_dt: float
    notes: tuple[str, ...] = ()
    flight_start_s: float | None = None


# The logger API arrived in jsbsim 1.3; with an older jsbsim only the debug level quiets it.
_HAS_LOGGER = hasattr(jsbsim, "FGLogger") and hasattr(jsbsim, "set_logger")


class _Collector(jsbsim.FGLogger if _HAS_LOGGER else object):
    """JSBSim log sink that prints nothing and keeps error messages for ours."""

    def __init__(self) -> None:
        super().__init__()
        self.errors: list[str] = []
        self._level = 0
        self._text = ""

    def set_level(self, level) -> None:
        self._level, self._text = int(level), ""

    def file_location(self, filename: str, line: int) -> None:
        pass

    def message(self, message: str) -> None:
        self._text += message

    def format(self, format) -> None:
        pass

    def flush(self) -> None:
        if self._level >= int(jsbsim.LogLevel.ERROR) and self._level != int(jsbsim.LogLevel.STDOUT):
            text = " ".join(self._text.split())
            if text:
                self.errors.append(text)
        self._text = ""

    def last_error(self) -> str:
        return self.errors[-1] if self.errors else "no message from JSBSim"


@contextmanager
def _quiet_jsbsim() -> Iterator[_Collector]:
    """Silence JSBSim's console log for the duration; restore the previous logger."""
    collector = _Collector()
    if not _HAS_LOGGER:
        yield collector
        return
    previous = jsbsim.get_logger()
    jsbsim.set_logger(collector)
    try:
        yield collector
    finally:
        jsbsim.set_logger(previous)


# --------------------------------------------------------------------------- pilots


def _pd(gain: float, error: float, damping: float, rate: float) -> float:
    return float(np.clip(gain * error - damping * rate, -1.0, 1.0))


def _start_b737_takeoff(fdm: jsbsim.FGFDMExec) -> Pilot:
    release_s, rotate_kt, pitch_rate, climb_pitch = 2.0, 135.0, math.radians(3.0), math.radians(15.0)
    _load(fdm, "737")
    fdm["ic/lat-geod-deg"], fdm["ic/long-gc-deg"] = 47.0, -122.0
    fdm["ic/h-agl-ft"], fdm["ic/psi-true-deg"] = 5.0, 0.0
    fdm["ic/u-fps"] = fdm["ic/v-fps"] = fdm["ic/w-fps"] = 0.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1  # all engines running, at idle
    fdm["gear/gear-cmd-norm"] = 1.0
    fdm["fcs/flap-cmd-norm"] = 0.25  # take-off flap
    fdm["fcs/left-brake-cmd-norm"] = fdm["fcs/right-brake-cmd-norm"] = 1.0
    _trim(fdm, 2)  # settle on the gear
    state = {"rotate_at": None, "integral": 0.0, "gear_up": False}
    dt = fdm.get_delta_t()

    def pilot(fdm: jsbsim.FGFDMExec, t: float) -> None:
        if t >= release_s:
            fdm["fcs/left-brake-cmd-norm"] = fdm["fcs/right-brake-cmd-norm"] = 0.0
            fdm["fcs/throttle-cmd-norm[0]"] = fdm["fcs/throttle-cmd-norm[1]"] = 1.0
        if state["rotate_at"] is None and fdm["velocities/vc-kts"] >= rotate_kt:
            state["rotate_at"] = t
        if state["rotate_at"] is not None:
            # Pitch-attitude PID; positive elevator command is nose down.
            target = min(climb_pitch, pitch_rate * (t - state["rotate_at"]))
            error = target - fdm["attitude/theta-rad"]
            state["integral"] += error * dt
            cmd = -(10.0 * error + 2.0 * state["integral"]) + 4.0 * fdm["velocities/q-rad_sec"]
            fdm["fcs/elevator-cmd-norm"] = float(np.clip(cmd, -1.0, 1.0))
        if not state["gear_up"] and fdm["position/h-agl-ft"] > 50.0:
            fdm["gear/gear-cmd-norm"] = 0.0
            state["gear_up"] = True

    return pilot


def _start_b737_turns(fdm: jsbsim.FGFDMExec) -> Pilot:
    _start_b737_cruise(fdm)  # full trim in straight and level flight
    pitch0, elevator0, h0 = fdm["attitude/theta-rad"], fdm["fcs/elevator-cmd-norm"], fdm["position/h-sl-ft"]
    bank_schedule = ((3.0, 0.0), (15.0, 30.0), (28.0, -30.0), (math.inf, 0.0))  # (until s, bank deg)
    rudder_schedule = ((32.0, 0.0), (34.0, 0.3), (36.0, -0.3), (math.inf, 0.0))  # (until s, command)
    dt = fdm.get_delta_t()
    # A pilot moves the controls in fractions of a second, not in one step:
    # slew limits keep ω̇ (and the lever-arm force at the eye) realistic.
    aileron_slew, rudder_slew = 1.0 * dt, 0.6 * dt
    cmd = {"aileron": 0.0, "rudder": 0.0}

    def slew(key: str, target: float, step: float) -> float:
        cmd[key] = _slew(cmd[key], target, step)
        return cmd[key]

    def pilot(fdm: jsbsim.FGFDMExec, t: float) -> None:
        bank = math.radians(_schedule(bank_schedule, t))
        phi = fdm["attitude/phi-rad"]
        fdm["fcs/aileron-cmd-norm"] = slew(
            "aileron", _pd(2.0, bank - phi, 1.0, fdm["velocities/p-rad_sec"]), aileron_slew
        )
        # Hold altitude through pitch; the pitch rate a level turn needs is not an error.
        pitch = pitch0 + 5e-4 * (h0 - fdm["position/h-sl-ft"]) - 5e-3 * fdm["velocities/h-dot-fps"]
        q_turn = STANDARD_GRAVITY / (fdm["velocities/vt-fps"] * FT) * math.sin(phi) * math.tan(phi)
        elevator = elevator0 - 4.0 * (pitch - fdm["attitude/theta-rad"]) + 4.0 * (fdm["velocities/q-rad_sec"] - q_turn)
        fdm["fcs/elevator-cmd-norm"] = float(np.clip(elevator, -1.0, 1.0))
        fdm["fcs/rudder-cmd-norm"] = slew("rudder", _schedule(rudder_schedule, t), rudder_slew)

    return pilot


def _schedule(table: tuple[tuple[float, float], ...], t: float) -> float:
    """The value of a ``((until s, value), ...)`` table at time ``t`` (the last row's ``until`` is ∞)."""
    return next(value for until, value in table if t < until)


def _slew(current: float, target: float, step: float) -> float:
    """``current`` moved towards ``target`` by at most ``step`` (a pilot moves a control in fractions of a second)."""
    return current + float(np.clip(target - current, -step, step))


def _start_b737_cruise(fdm: jsbsim.FGFDMExec) -> None:
    """The 737 trimmed straight and level at 10 000 ft and 250 kt CAS, gear up."""
    _load(fdm, "737")
    fdm["ic/lat-geod-deg"], fdm["ic/long-gc-deg"] = 47.0, -122.0
    fdm["ic/h-sl-ft"], fdm["ic/vc-kts"], fdm["ic/psi-true-deg"], fdm["ic/gamma-deg"] = 10000.0, 250.0, 0.0, 0.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["gear/gear-cmd-norm"] = fdm["gear/gear-pos-norm"] = 0.0
    _trim(fdm, 1)


def _start_b737_landing(fdm: jsbsim.FGFDMExec) -> Pilot:
    glideslope, flare_ft, brakes_after_s = math.radians(-3.0), 40.0, 2.0
    _load(fdm, "737")
    fdm["ic/lat-geod-deg"], fdm["ic/long-gc-deg"], fdm["ic/terrain-elevation-ft"] = 47.0, -122.0, 0.0
    fdm["ic/h-agl-ft"], fdm["ic/vc-kts"], fdm["ic/psi-true-deg"] = 200.0, 140.0, 0.0
    fdm["ic/gamma-deg"] = math.degrees(glideslope)
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["gear/gear-cmd-norm"] = fdm["gear/gear-pos-norm"] = 1.0
    fdm["fcs/flap-cmd-norm"] = fdm["fcs/flap-pos-norm"] = 1.0  # landing flap, already out
    _trim(fdm, 1)  # full trim on the glideslope
    pitch0, elevator0 = fdm["attitude/theta-rad"], fdm["fcs/elevator-cmd-norm"]
    throttle0 = fdm["fcs/throttle-cmd-norm[0]"]
    dt = fdm.get_delta_t()
    state = {"flare_at": None, "touchdown_at": None, "integral": 0.0}

    def pilot(fdm: jsbsim.FGFDMExec, t: float) -> None:
        h, h_dot = fdm["position/h-agl-ft"], fdm["velocities/h-dot-fps"]
        if state["touchdown_at"] is None and (fdm["gear/unit[1]/WOW"] or fdm["gear/unit[2]/WOW"]):
            state["touchdown_at"] = t
        if state["flare_at"] is None and h < flare_ft:
            state["flare_at"] = t
        if state["touchdown_at"] is not None:  # rollout: idle, nose lowered (positive elevator is nose down), brakes
            fdm["fcs/throttle-cmd-norm[0]"] = fdm["fcs/throttle-cmd-norm[1]"] = 0.0
            nose_down = 2.0 * fdm["attitude/theta-rad"] + 1.0 * fdm["velocities/q-rad_sec"]
            fdm["fcs/elevator-cmd-norm"] = float(np.clip(nose_down, -1.0, 1.0))
            if t >= state["touchdown_at"] + brakes_after_s:
                fdm["fcs/left-brake-cmd-norm"] = fdm["fcs/right-brake-cmd-norm"] = 0.5
            return
        if state["flare_at"] is None:  # on the glideslope: its sink rate, through pitch (ft/s to rad)
            pitch = pitch0 + 0.003 * (fdm["velocities/vt-fps"] * math.sin(glideslope) - h_dot)
        else:  # flare: a sink rate in proportion to height, throttle to idle over 3 s
            pitch = pitch0 + 0.02 * (-max(2.0, 12.0 * h / flare_ft) - h_dot)
            idle = max(0.0, throttle0 * (1.0 - (t - state["flare_at"]) / 3.0))
            fdm["fcs/throttle-cmd-norm[0]"] = fdm["fcs/throttle-cmd-norm[1]"] = idle
        error = pitch - fdm["attitude/theta-rad"]
        state["integral"] += error * dt
        cmd = elevator0 - (4.0 * error + 1.0 * state["integral"]) + 2.0 * fdm["velocities/q-rad_sec"]
        fdm["fcs/elevator-cmd-norm"] = float(np.clip(cmd, -1.0, 1.0))

    return pilot


def _start_b737_pitch(fdm: jsbsim.FGFDMExec) -> Pilot:
    _start_b737_cruise(fdm)
    pitch0, elevator0 = fdm["attitude/theta-rad"], fdm["fcs/elevator-cmd-norm"]
    attitude_schedule = ((2.0, 0.0), (10.0, 5.0), (18.0, 0.0), (math.inf, math.nan))  # (until s, deg); nan: free
    doublet_schedule = ((19.5, -0.15), (21.0, 0.15), (math.inf, 0.0))  # elevator about the held value
    dt = fdm.get_delta_t()
    state = {"elevator": elevator0, "held": elevator0, "integral": 0.0}

    def pilot(fdm: jsbsim.FGFDMExec, t: float) -> None:
        target = _schedule(attitude_schedule, t)
        if math.isfinite(target):
            error = pitch0 + math.radians(target) - fdm["attitude/theta-rad"]
            state["integral"] += error * dt
            goal = elevator0 - (3.0 * error + 0.5 * state["integral"]) + 1.5 * fdm["velocities/q-rad_sec"]
            state["held"] = state["elevator"]
        else:
            goal = state["held"] + _schedule(doublet_schedule, t)
        state["elevator"] = _slew(state["elevator"], goal, 0.5 * dt)
        fdm["fcs/elevator-cmd-norm"] = float(np.clip(state["elevator"], -1.0, 1.0))
        fdm["fcs/aileron-cmd-norm"] = _pd(2.0, -fdm["attitude/phi-rad"], 1.0, fdm["velocities/p-rad_sec"])

    return pilot


def _start_b737_yaw(fdm: jsbsim.FGFDMExec) -> Pilot:
    _start_b737_cruise(fdm)
    pitch0, elevator0, h0 = fdm["attitude/theta-rad"], fdm["fcs/elevator-cmd-norm"], fdm["position/h-sl-ft"]
    rudder_schedule = ((2.0, 0.0), (4.0, 0.2), (6.0, -0.2), (16.0, 0.0), (24.0, 0.15), (math.inf, 0.0))
    dt = fdm.get_delta_t()
    cmd = {"rudder": 0.0, "aileron": 0.0}

    def pilot(fdm: jsbsim.FGFDMExec, t: float) -> None:
        cmd["rudder"] = _slew(cmd["rudder"], _schedule(rudder_schedule, t), 0.6 * dt)
        fdm["fcs/rudder-cmd-norm"] = cmd["rudder"]
        wings_level = _pd(2.0, -fdm["attitude/phi-rad"], 1.0, fdm["velocities/p-rad_sec"])
        cmd["aileron"] = _slew(cmd["aileron"], wings_level, 1.0 * dt)
        fdm["fcs/aileron-cmd-norm"] = cmd["aileron"]
        pitch = pitch0 + 5e-4 * (h0 - fdm["position/h-sl-ft"]) - 5e-3 * fdm["velocities/h-dot-fps"]
        elevator = elevator0 - 4.0 * (pitch - fdm["attitude/theta-rad"]) + 4.0 * fdm["velocities/q-rad_sec"]
        fdm["fcs/elevator-cmd-norm"] = float(np.clip(elevator, -1.0, 1.0))

    return pilot


SCENARIOS: Mapping[str, Scenario] = MappingProxyType(
    {
        s.name: s
        for s in (
            Scenario(
                "b737-takeoff",
                "Boeing 737 take-off roll, rotation at 135 kt and climb-out (paper 000)",
                "737",
                55.0,
                _start_b737_takeoff,
            ),
            Scenario(
                "b737-turns",
                "Boeing 737 at 10 000 ft: banked turns ±30° and a rudder doublet",
                "737",
                45.0,
                _start_b737_turns,
            ),
            Scenario(
                "b737-landing",
                "Boeing 737 on a 3° glideslope from 200 ft: flare, touchdown and rollout",
                "737",
                30.0,
                _start_b737_landing,
            ),
            Scenario(
                "b737-pitch",
                "Boeing 737 at 10 000 ft: pitch-attitude steps of 5° and an elevator doublet",
                "737",
                30.0,
                _start_b737_pitch,
            ),
            Scenario(
                "b737-yaw",
                "Boeing 737 at 10 000 ft: a rudder doublet, the Dutch roll, a steady-sideslip rudder step",
                "737",
                30.0,
                _start_b737_yaw,
            ),
        )
    }
)


# --------------------------------------------------------------------------- running


def list_scenarios() -> list[str]:
    """Names of the built-in scenarios (any ``jsbsim:<script>`` works too)."""
    return sorted(SCENARIOS)


def load_scenario(name: str, sample_rate_hz: float = 100.0, duration_s: float | None = None) -> VehicleMotion:
    """Fly a scenario in JSBSim and return the motion at the pilot's eye.

    Parameters
    ----------
    name : str
        A name from :func:`list_scenarios`, or ``"jsbsim:<script path>"``.
    sample_rate_hz : float
        Output rate, Hz, from :data:`MIN_SAMPLE_RATE_HZ` to :data:`MAX_SAMPLE_RATE_HZ`.
    duration_s : float, optional
        Length of the flight, s; default the scenario's own (a script's end time).
        A script's re-initialisation (module docstring) drops the part before it.

    Raises
    ------
    ConfigError
        Unknown scenario, missing or unreadable script, bad rate or duration,
        more than :data:`MAX_FLIGHT_SAMPLES` samples, or a re-initialisation that
        leaves nothing to record.
    """
    return run_scenario(name, sample_rate_hz, duration_s).motion


def run_scenario(
    name: str, sample_rate_hz: float = 100.0, duration_s: float | None = None, record: tuple[str, ...] = ()
) -> FlightRecord:
    """Fly a scenario and return the motion at the eye and at the CG, and the recorded properties.

    Parameters are those of :func:`load_scenario`, plus ``record``: extra JSBSim
    property names to sample along (returned as-is, in JSBSim's units).  The
    record's ``notes`` name a re-initialisation inside a script and where the
    recording starts (module docstring).
    """
    sample_rate_hz = _sample_rate(sample_rate_hz)  # before anything is allocated
    duration_s = None if duration_s is None else _positive("duration_s", duration_s)
    record = (record,) if isinstance(record, str) else tuple(record)
    if not isinstance(name, str):
        raise ConfigError(f"scenario name must be a string, got {name!r}")
    substeps = max(1, math.ceil(MIN_INTEGRATION_RATE_HZ / sample_rate_hz - 1e-9))
    dt = 1.0 / (sample_rate_hz * substeps)
    root = Path(jsbsim.get_default_root_dir())
    scenario, script = _resolve(name, root)
    if duration_s is not None:
        # A duration shortens a flight; it never flies a scenario past its own end.
        end_s = duration_s if scenario is None else min(duration_s, scenario.duration_s)
    else:
        end_s = scenario.duration_s if scenario is not None else math.inf  # a script stops itself
    _check_samples(_script_end(script) if math.isinf(end_s) else end_s, sample_rate_hz)

    with _quiet_jsbsim() as log, tempfile.TemporaryDirectory(prefix="motionbase-jsbsim-") as scratch:
        fdm = jsbsim.FGFDMExec(str(root))  # before the try: its finally drops it
        fdm.set_debug_level(0)
        # Scripts and aircraft may declare <output> files: keep them out of the JSBSim tree.
        fdm.set_output_path(scratch)
        fdm.disable_output()
        fdm.set_dt(dt)
        try:
            if scenario is not None:
                pilot = scenario.start(fdm)
            else:
                if not fdm.load_script(str(script), dt):
                    raise ConfigError(f"JSBSim could not load script {script}: {log.last_error()}")
                fdm.disable_output()
                if not fdm.run_ic():
                    raise ConfigError(f"JSBSim could not initialise script {script}: {log.last_error()}")
                pilot = None
            manager = fdm.get_property_manager()
            for prop in record:
                if not manager.hasNode(prop):
                    raise ConfigError(f"record: JSBSim has no property {prop!r}")
            with _working_directory(scratch):  # a script's linearisation writes <model>_lin.sce to the cwd
                state, extra, t, reinits = _fly(fdm, pilot, substeps, end_s, sample_rate_hz, record)
            aircraft = fdm.get_model_name()
        except jsbsim.TrimFailureError as exc:
            raise ConvergenceError(f"JSBSim trim failed: {' '.join(str(exc).split())}") from None
        except jsbsim.BaseError as exc:
            raise ConfigError(f"JSBSim failed: {' '.join(str(exc).split())}") from None
        finally:
            fdm = None  # close any output file before the scratch directory goes
    flight_start_s = float(t[0]) if len(t) else None
    state, extra, t, notes = _after_reinit(state, extra, t, reinits)
    return replace(_record(state, extra, t, record, aircraft, dt, notes), flight_start_s=flight_start_s)


@contextmanager
def _working_directory(path: str) -> Iterator[None]:
    """Run in ``path`` and come back, in the main thread only (the cwd is the whole process's)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(before)


def _sample_rate(value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        v = math.nan
    if not MIN_SAMPLE_RATE_HZ <= v <= MAX_SAMPLE_RATE_HZ:  # NaN fails too
        shown = f"{v:g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else repr(value)
        raise ConfigError(
            f"sample_rate_hz: must be between {MIN_SAMPLE_RATE_HZ:g} and {MAX_SAMPLE_RATE_HZ:g} Hz, got {shown}"
        )
    return v


def _script_end(script: Path | None) -> float:
    """The ``end`` time of a script's ``<run>``, s, or ∞ if it cannot be read (JSBSim reports the reason)."""
    try:
        run = ET.parse(script).getroot().find("run")  # type: ignore[arg-type]
        return float(run.get("end"))  # type: ignore[union-attr, arg-type]
    except (ET.ParseError, OSError, AttributeError, TypeError, ValueError):
        return math.inf


def _check_samples(end_s: float, rate: float) -> None:
    """Refuse, before flying, a flight longer than MAX_FLIGHT_SAMPLES samples."""
    if math.isfinite(end_s) and end_s * rate + 1 > MAX_FLIGHT_SAMPLES:
        raise ConfigError(
            f"duration_s: a flight of {end_s:g} s at {rate:g} Hz is {math.floor(end_s * rate) + 1:,} samples, "
            f"more than the {MAX_FLIGHT_SAMPLES:,} a JSBSim flight may hold in memory; give a shorter "
            "`duration_s` or a lower `sample_rate_hz`"
        )


def _positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise ConfigError(f"{name} must be a positive number, got {value!r}")
    return v


def _resolve(name: str, root: Path) -> tuple[Scenario | None, Path | None]:
    """The built-in scenario or the script file a name stands for."""
    if name.startswith(SCRIPT_PREFIX):
        return None, _resolve_script(name[len(SCRIPT_PREFIX) :], root)
    if name in SCENARIOS:
        return SCENARIOS[name], None
    raise ConfigError(
        f"unknown scenario {name!r}; expected one of {', '.join(list_scenarios())} or 'jsbsim:<script.xml>'"
    )


def _resolve_script(path: str, root: Path) -> Path:
    p = Path(path)
    full = p if p.is_absolute() else root / p
    if not full.is_file():
        raise ConfigError(f"JSBSim script not found: {path} (relative paths are taken from {root})")
    return full


def _load(fdm: jsbsim.FGFDMExec, model: str) -> None:
    if not fdm.load_model(model):
        raise ConfigError(f"JSBSim could not load aircraft {model!r}")


def _trim(fdm: jsbsim.FGFDMExec, mode: int) -> None:
    fdm.do_trim(mode)  # raises jsbsim.TrimFailureError


class _Rows:
    """Samples appended one row at a time into float blocks (a Python list of floats costs 4× more)."""

    _BLOCK = 65536

    def __init__(self, width: int) -> None:
        self._blocks: list[np.ndarray] = []
        self._width, self._n = width, 0

    def __len__(self) -> int:
        return self._n

    def append(self, row: list[float]) -> None:
        if self._n % self._BLOCK == 0:
            self._blocks.append(np.empty((self._BLOCK, self._width)))
        self._blocks[-1][self._n % self._BLOCK] = row
        self._n += 1

    def array(self) -> np.ndarray:
        return np.concatenate(self._blocks)[: self._n] if self._blocks else np.empty((0, self._width))


def _fly(fdm, pilot: Pilot | None, substeps: int, end_s: float, rate: float, record: tuple[str, ...]):
    """Step JSBSim, sampling every ``substeps`` steps; return raw arrays and the re-initialisations.

    A re-initialisation is ``(row, kind)``: ``row`` is the first sample taken after it.
    """
    props = _STATE + record
    t0 = fdm.get_sim_time()
    n_max = math.floor(end_s * rate + 1e-9) + 1 if math.isfinite(end_s) else None
    rows = _Rows(len(props))
    rows.append([fdm[p] for p in props])
    fdm[_TRIM_COMPLETED] = 0  # the set-up's own trims come before the first sample
    sim_time = fdm.get_sim_time()
    reinits: list[tuple[int, str]] = []
    running = True
    while running and (n_max is None or len(rows) < n_max):
        if len(rows) >= MAX_FLIGHT_SAMPLES:  # a script that resets itself can outrun its end time
            raise ConfigError(
                f"duration_s: the flight reached {MAX_FLIGHT_SAMPLES:,} samples ({MAX_FLIGHT_SAMPLES / rate:g} s "
                f"at {rate:g} Hz), the most a JSBSim flight may hold in memory; give a shorter `duration_s` "
                "or a lower `sample_rate_hz`"
            )
        for _ in range(substeps):
            if pilot is not None:
                pilot(fdm, fdm.get_sim_time())
            # A script returns False once past its end time.
            if not fdm.run():
                running = False
                break
            kind, sim_time = _reinitialised(fdm, sim_time)
            if kind is not None:
                reinits.append((len(rows), kind))
        if running:
            rows.append([fdm[p] for p in props])
    data = rows.array()
    t = t0 + np.arange(data.shape[0]) / rate
    return data[:, : len(_STATE)], data[:, len(_STATE) :], t, reinits


def _reinitialised(fdm, previous_sim_time: float) -> tuple[str | None, float]:
    """What re-initialised the aircraft in the last step (``"reset"``, ``"trim"``, None) and the sim time."""
    sim_time = fdm.get_sim_time()
    if sim_time < previous_sim_time:  # simulation/reset puts the clock back to the initial conditions
        fdm[_TRIM_COMPLETED] = 0
        return "reset", sim_time
    if fdm[_TRIM_COMPLETED]:
        fdm[_TRIM_COMPLETED] = 0
        return "trim", sim_time
    return None, sim_time


def _after_reinit(state: np.ndarray, extra: np.ndarray, t: np.ndarray, reinits: list[tuple[int, str]]):
    """The samples after the last re-initialisation, and the note that says so."""
    if not reinits:
        return state, extra, t, ()
    start = reinits[-1][0]
    events = [(kind, float(t[min(row, len(t) - 1)])) for row, kind in reinits]
    if len(events) == 1:
        what = f"at t = {events[0][1]:.2f} s (the script's {events[0][0]})"
    else:
        listed = ", ".join(f"{kind} at t = {at:.2f} s" for kind, at in events)
        what = f"{len(events)} times (the script's {listed})"
    if len(t) - start < 2:
        raise ConfigError(
            f"JSBSim re-initialised the aircraft {what}, at the end of the flight: nothing is left to record; "
            "give a longer `duration_s`"
        )
    last = "the last" if len(events) > 1 else "it"
    note = (
        f"JSBSim re-initialised the aircraft {what}; the recording starts after {last} "
        f"(the first {t[start] - t[0]:.2f} s are dropped)"
    )
    return state[start:], extra[start:], t[start:], (note,)


def _record(
    state: np.ndarray,
    extra: np.ndarray,
    t: np.ndarray,
    record: tuple[str, ...],
    aircraft: str,
    dt: float,
    notes: tuple[str, ...] = (),
) -> FlightRecord:
    col = {name: state[:, i] for i, name in enumerate(_STATE)}

    def vec(names: tuple[str, ...]) -> np.ndarray:
        return np.stack([col[n] for n in names], axis=1)

    # lbf / slug = ft/s²: the total non-gravitational force over mass is the specific force.
    f_cg = vec(_FORCE) / col[_MASS][:, None] * FT
    attitude = vec(_ATTITUDE)
    for i in (0, 2):  # roll and yaw: continuous, starting in (−π, π]
        a = np.unwrap(attitude[:, i])
        attitude[:, i] = a - 2.0 * np.pi * np.round(a[0] / (2.0 * np.pi))
    motion_cg = VehicleMotion(
        t=t, specific_force=f_cg, angular_velocity=vec(_RATES), angular_acceleration=vec(_RATE_RATES), attitude=attitude
    )
    eye_offset = eye_offset_body(vec(_EYE), vec(_CG))
    eye_offset.setflags(write=False)
    properties = {}
    for i, name in enumerate(record):
        arr = np.ascontiguousarray(extra[:, i])
        arr.setflags(write=False)
        properties[name] = arr
    return FlightRecord(
        motion=at_reference_point(motion_cg, eye_offset),
        motion_cg=motion_cg,
        eye_offset_m=eye_offset,
        properties=MappingProxyType(properties),
        aircraft=aircraft,
        integration_dt=dt,
        notes=notes,
    )


def eye_offset_body(eyepoint_in: np.ndarray, cg_in: np.ndarray) -> np.ndarray:
    """Eye relative to the CG in body axes (m) from JSBSim structural coordinates (in).

    The structural frame is x aft, y right, z up; body axes are x forward, y
    right, z down.  An all-zero eye point (none defined) gives a zero offset.
    """
    eye = np.atleast_2d(np.asarray(eyepoint_in, dtype=float))
    cg = np.atleast_2d(np.asarray(cg_in, dtype=float))
    d = eye - cg
    r = np.stack([-d[:, 0], d[:, 1], -d[:, 2]], axis=1) * INCH
    r[~np.any(eye != 0.0, axis=1)] = 0.0
    return r
