"""Checking a live telemetry source before the first flight: the checks a user performs, and what they say.

A simulator connected with the wrong version, layout or sign moves the rig the wrong way, or
violently.  ``motionbase telemetry SOURCE`` shows the decoded motion and runs the checks below
while the user performs them in the simulator.  Each check is a pure function over a window of
:class:`~motionbase.live.telemetry.sample.TelemetrySample` returning a :class:`CheckResult`:

==========  =========================  ==========================================================
name        the user                   passes when
==========  =========================  ==========================================================
``rest``    holds the aircraft still   the attitude and f hold still for 1 s and f_z ≈ −g:
            on the ground              ``|f_z + g| < 0.5`` and ``|f_x|, |f_y| < 0.5`` m/s² (or f
                                       equals gravity at the attitude shown, e.g. a nose-high
                                       tail-dragger); the rates read below 2 °/s
``takeoff`` rolls for take-off at      ``f_x > 1`` m/s² for 1 s while the wings and the nose stay
            full throttle              level (within 3°) and ``|f|`` stays near 1 g
``pitch``   pitches up                 the pitch rises by 5° or more and ``∫q dt`` matches the
                                       body rate the attitude implies (within 25 %)
``roll``    rolls right                the same for the roll angle and ``p``
``yaw``     yaws (or taxis) right      the same for the heading and ``r`` (10°)
==========  =========================  ==========================================================

The rate checks compare each decoded body rate with the body rate the attitude itself implies,
``ω = E(φ, θ) · d(φ, θ, ψ)/dt`` (:func:`motionbase.rotations.angular_velocity_matrix`), integrated
over the window.  When the data contradict a check in a recognisable way the result *fails* and
names the channel and the likely cause: f_z ≈ +g at rest (vertical sign inverted), |f| ≈ 1 or 32
(g or ft/s², not m/s²), f_x < 0 on the take-off roll (surge sign inverted; X-Plane DATA group 4's
axial sign is contested, RREF's is established), a rate of the wrong sign, 57× too large (deg/s
read as rad/s) or too small, or carried by another channel (p and q swapped and 57× too large:
X-Plane 12 DATA read with X-Plane 11's layout).  Anything else leaves the check *pending*, with
what is still missing.

:class:`TelemetryChecker` feeds a stream of samples to the checks (each on its own window) and
keeps the first verdict of each; :func:`watch` polls a :class:`~motionbase.live.sources.LiveSource`
into a checker for the command line.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from motionbase.errors import ConfigError
from motionbase.live.sources import LiveSource
from motionbase.live.telemetry.sample import TelemetrySample
from motionbase.motion import STANDARD_GRAVITY
from motionbase.rotations import angular_velocity_matrix

__all__ = [
    "CHECKS",
    "DEFAULT_CHECKS",
    "FAILED",
    "PASSED",
    "PENDING",
    "Check",
    "CheckResult",
    "TelemetryChecker",
    "WatchState",
    "check_at_rest",
    "check_pitch_up",
    "check_roll_right",
    "check_takeoff_roll",
    "check_yaw_right",
    "parse_checks",
    "watch",
]

PENDING, PASSED, FAILED = "pending", "passed", "failed"
G = STANDARD_GRAVITY
DEG = math.pi / 180.0
FT = 0.3048

#: At rest: how still the attitude (rad, peak to peak) and f (m/s², standard deviation) must hold, and for how long (s).
REST_ATTITUDE_PTP = 1.0 * DEG
REST_FORCE_STD = 0.3
REST_SPAN_S = 1.0
#: At rest: the tolerance on each component of f (m/s²) and the largest rate that reads as zero (rad/s).
REST_FORCE_TOLERANCE = 0.5
REST_RATE_TOLERANCE = 2.0 * DEG
#: Take-off roll: the surge specific force to sustain (m/s²), for how long (s), with wings and nose level (rad).
TAKEOFF_FORCE = 1.0
TAKEOFF_SPAN_S = 1.0
TAKEOFF_LEVEL = 3.0 * DEG
#: Rotations: the smallest angle change that counts (rad) per axis, and how well ∫rate dt must match it.
ROTATION_MIN_ANGLE = (5.0 * DEG, 5.0 * DEG, 10.0 * DEG)
ROTATION_GAIN_TOLERANCE = (0.75, 1.33)
#: A rate this many times too large or too small: degrees read as radians, or converted twice.
DEG_GAIN_RANGE = (40.0, 80.0)


class CheckResult(NamedTuple):
    """A check's verdict on a window: ``status`` (:data:`PENDING`, :data:`PASSED` or :data:`FAILED`) and one line."""

    status: str
    message: str


class _Window(NamedTuple):
    t: np.ndarray
    f: np.ndarray
    w: np.ndarray
    att: np.ndarray


def _window(samples: Sequence[TelemetrySample]) -> _Window:
    """Arrays of the samples (duplicate, backward or non-finite ones dropped), roll and yaw made continuous."""
    t, f, w, att, last = [], [], [], [], -math.inf
    for s in samples:
        if not (s.t > last and math.isfinite(s.t)):
            continue
        if not (np.all(np.isfinite(s.specific_force)) and np.all(np.isfinite(s.angular_velocity))):
            continue
        if not np.all(np.isfinite(s.attitude)):
            continue
        last = s.t
        t.append(s.t)
        f.append(s.specific_force)
        w.append(s.angular_velocity)
        att.append(s.attitude)
    if not t:
        empty = np.zeros((0, 3))
        return _Window(np.zeros(0), empty, empty, empty)
    att_a = np.array(att, dtype=float)
    att_a[:, 0] = np.unwrap(att_a[:, 0])
    att_a[:, 2] = np.unwrap(att_a[:, 2])
    return _Window(np.array(t, dtype=float), np.array(f, dtype=float), np.array(w, dtype=float), att_a)


def _span(win: _Window) -> float:
    return float(win.t[-1] - win.t[0]) if len(win.t) > 1 else 0.0


def _vec(v: np.ndarray, fmt: str = "+.2f") -> str:
    return "(" + ", ".join(format(float(x), fmt) for x in v) + ")"


# ----------------------------------------------------------------------------- at rest


def check_at_rest(samples: Sequence[TelemetrySample]) -> CheckResult:
    """At rest on the ground (or in unaccelerated flight): f is gravity, ``f_z ≈ −g``.

    Pending until the attitude and f hold still for :data:`REST_SPAN_S`; then passes, or fails
    naming the channel (vertical sign inverted, a unit, swapped axes, an offset, rates not zero).
    """
    win = _window(samples)
    if len(win.t) < 5 or _span(win) < REST_SPAN_S:
        return CheckResult(PENDING, "hold the aircraft still on the ground")
    att_ptp = float(np.max(np.ptp(win.att, axis=0)))
    f_std = float(np.max(np.std(win.f, axis=0)))
    if att_ptp > REST_ATTITUDE_PTP or f_std > REST_FORCE_STD:
        return CheckResult(
            PENDING,
            f"not at rest yet (attitude moves {att_ptp / DEG:.1f}°, f varies {f_std:.2f} m/s²): "
            "hold the aircraft still",
        )
    m = win.f.mean(axis=0)
    roll, pitch = win.att[:, 0].mean(), win.att[:, 1].mean()
    gravity = G * np.array([math.sin(pitch), -math.sin(roll) * math.cos(pitch), -math.cos(roll) * math.cos(pitch)])
    tol = REST_FORCE_TOLERANCE
    level_ok = abs(m[2] + G) < tol and abs(m[0]) < tol and abs(m[1]) < tol
    tilted_ok = bool(np.all(np.abs(m - gravity) < tol))
    if level_ok or tilted_ok:
        rates = win.w.mean(axis=0)
        k = int(np.argmax(np.abs(rates)))
        if abs(rates[k]) > REST_RATE_TOLERANCE:
            name = "pqr"[k]
            return CheckResult(
                FAILED,
                f"{name} reads {rates[k] / DEG:+.1f} °/s at rest while the attitude holds still: "
                f"the rate channel {name} has an offset or the wrong unit",
            )
        how = "f_z ≈ −g" if level_ok else f"f is gravity at pitch {pitch / DEG:+.1f}°, roll {roll / DEG:+.1f}°"
        return CheckResult(PASSED, f"f = {_vec(m)} m/s² ({m[2] / G:+.2f} g): {how}")
    magnitude = float(np.linalg.norm(m))
    if abs(m[2] - G) < tol and abs(m[0]) < tol and abs(m[1]) < tol:
        return CheckResult(
            FAILED,
            f"f_z ≈ +g at rest ({m[2]:+.2f} m/s²): the vertical sign is inverted "
            "(specific force reads −g at rest, z down)",
        )
    if abs(magnitude - 1.0) < 0.1:
        return CheckResult(
            FAILED, f"|f| = {magnitude:.2f} at rest: the specific force is in g, not m/s² (a missing × {G:.5g})"
        )
    if abs(magnitude - G / FT) < 1.5:
        return CheckResult(
            FAILED, f"|f| = {magnitude:.1f} at rest: the specific force is in ft/s², not m/s² (a missing × {FT})"
        )
    if magnitude < tol:
        return CheckResult(
            FAILED,
            f"f ≈ 0 at rest ({_vec(m)} m/s²): the source sends acceleration without gravity, not specific force",
        )
    if abs(magnitude - G) < 2 * tol:
        k = int(np.argmax(np.abs(m)))
        if k != 2:
            name = ("f_x", "f_y")[k]
            what = ("surge (x)", "sway (y)")[k]
            return CheckResult(
                FAILED,
                f"{name} ≈ {'+' if m[k] > 0 else '−'}g at rest: the {what} and vertical (z) channels look swapped",
            )
        k = 0 if abs(m[0] - gravity[0]) >= abs(m[1] - gravity[1]) else 1
        name = ("f_x", "f_y")[k]
        what = ("surge", "sway")[k]
        return CheckResult(
            FAILED,
            f"{name} = {m[k]:+.2f} m/s² at rest with the attitude at pitch {pitch / DEG:+.1f}°, roll "
            f"{roll / DEG:+.1f}°: the {what} channel has an offset or a wrong sign (or the attitude is wrong)",
        )
    return CheckResult(
        FAILED,
        f"f = {_vec(m)} m/s² at rest, expected about (0, 0, −9.81): check the specific-force channels and their unit",
    )


# ----------------------------------------------------------------------------- take-off roll


def check_takeoff_roll(samples: Sequence[TelemetrySample]) -> CheckResult:
    """On a take-off roll the aircraft accelerates forwards: ``f_x > 1`` m/s², sustained.

    The window counts as a take-off roll when, for :data:`TAKEOFF_SPAN_S`, the wings and nose
    stay within :data:`TAKEOFF_LEVEL` of their start, ``|f|`` stays near 1 g, and one horizontal
    component exceeds :data:`TAKEOFF_FORCE` throughout.
    """
    win = _window(samples)
    waiting = CheckResult(
        PENDING, f"roll for take-off at full throttle (waiting for f_x > {TAKEOFF_FORCE:g} m/s² for 1 s)"
    )
    if len(win.t) < 5 or _span(win) < TAKEOFF_SPAN_S:
        return waiting
    level = float(np.max(np.ptp(win.att[:, :2], axis=0)))
    vertical = np.abs(win.f[:, 2])
    if level > TAKEOFF_LEVEL or not np.all(np.abs(vertical - G) < 3.0):
        return waiting
    fx, fy = win.f[:, 0], win.f[:, 1]
    mean_x = float(fx.mean())
    if np.all(fx > TAKEOFF_FORCE):
        return CheckResult(PASSED, f"f_x = {mean_x:+.2f} m/s² ({mean_x / G:+.2f} g) sustained over {_span(win):.1f} s")
    if np.all(fx < -TAKEOFF_FORCE):
        return CheckResult(
            FAILED,
            f"f_x < 0 on the take-off roll ({mean_x:+.2f} m/s²): surge sign inverted "
            "(X-Plane DATA group 4's axial sign is contested, use RREF)",
        )
    if np.all(np.abs(fy) > TAKEOFF_FORCE) and np.all(np.abs(fx) < 0.5 * TAKEOFF_FORCE):
        return CheckResult(
            FAILED,
            f"f_y = {float(fy.mean()):+.2f} m/s² carries the take-off acceleration while f_x ≈ 0: "
            "the surge (x) and sway (y) channels look swapped",
        )
    return waiting


# ----------------------------------------------------------------------------- rotations

_AXIS = (
    # rate name, angle name, the motion asked for, the opposite
    ("p", "roll", "roll right", "roll left"),
    ("q", "pitch", "pitch up", "pitch down"),
    ("r", "heading", "yaw right", "yaw left"),
)


def _implied_body_rates(win: _Window) -> np.ndarray:
    """Body rates the attitude implies, ``E(φ, θ) · d(φ, θ, ψ)/dt``, rad/s."""
    euler_rates = np.gradient(win.att, win.t, axis=0)
    return (angular_velocity_matrix(win.att, frame="body") @ euler_rates[..., None])[..., 0]


def _in(value: float, bounds: tuple[float, float]) -> bool:
    return bounds[0] <= value <= bounds[1]


def _check_rotation(samples: Sequence[TelemetrySample], axis: int) -> CheckResult:
    """A rotation about ``axis`` (0 roll, 1 pitch, 2 yaw) in the positive sense, its rate matching its angle."""
    rate, angle, asked, opposite = _AXIS[axis]
    win = _window(samples)
    minimum = ROTATION_MIN_ANGLE[axis]
    waiting = CheckResult(PENDING, f"{asked} (by {minimum / DEG:.0f}° or more)")
    if len(win.t) < 5 or _span(win) <= 0.0:
        return waiting
    expected = np.trapezoid(_implied_body_rates(win), win.t, axis=0)  # rad, per body axis
    decoded = np.trapezoid(win.w, win.t, axis=0)
    turn = float(expected[axis])
    others = np.delete(np.abs(expected), axis)
    if abs(turn) < minimum or abs(turn) < 1.5 * float(np.max(others)):
        return waiting
    if turn < 0:
        return CheckResult(PENDING, f"saw a {opposite} ({turn / DEG:+.0f}°); {asked} to complete the check")
    gains = decoded / turn
    own = float(gains[axis])
    seen = f"∫{rate} dt = {decoded[axis] / DEG:+.1f}° while the {angle} changed {turn / DEG:+.1f}°"
    if _in(own, ROTATION_GAIN_TOLERANCE):
        return CheckResult(PASSED, f"{rate} > 0 and the {angle} increases ({seen})")
    if _in(-own, ROTATION_GAIN_TOLERANCE):
        return CheckResult(FAILED, f"{rate} < 0 while the {angle} increases: the {rate} sign is inverted ({seen})")
    if _in(abs(own), DEG_GAIN_RANGE):
        sign = "" if own > 0 else ", and its sign is inverted"
        return CheckResult(FAILED, f"{rate} is {abs(own):.0f}× too large{sign}: rates in deg/s read as rad/s ({seen})")
    if _in(1.0 / max(abs(own), 1e-12), DEG_GAIN_RANGE):
        return CheckResult(
            FAILED, f"{rate} is {1.0 / abs(own):.0f}× too small: rates in rad/s converted from deg/s again ({seen})"
        )
    if abs(own) < 0.3:
        k = max((j for j in range(3) if j != axis), key=lambda j: abs(gains[j]))
        other, g = "pqr"[k], float(gains[k])
        if _in(abs(g), ROTATION_GAIN_TOLERANCE):
            return CheckResult(FAILED, f"{rate} and {other} look swapped: {other} carries the {angle} rate ({seen})")
        if _in(abs(g), DEG_GAIN_RANGE):
            return CheckResult(
                FAILED,
                f"{rate} and {other} look swapped and {other} is {abs(g):.0f}× too large: "
                f"X-Plane 12 DATA read as 11, use ?version=12 ({seen})",
            )
        if _in(1.0 / max(abs(g), 1e-12), DEG_GAIN_RANGE):
            return CheckResult(
                FAILED,
                f"{rate} and {other} look swapped and {other} is {1.0 / abs(g):.0f}× too small: "
                f"X-Plane 11 DATA read as 12, use ?version=11 ({seen})",
            )
    return CheckResult(FAILED, f"{rate} does not follow the {angle} ({seen})")


def check_roll_right(samples: Sequence[TelemetrySample]) -> CheckResult:
    """A right roll: the roll angle increases and ``p > 0``, ``∫p dt`` matching the roll (see module docstring)."""
    return _check_rotation(samples, 0)


def check_pitch_up(samples: Sequence[TelemetrySample]) -> CheckResult:
    """Pitching up: the pitch increases and ``q > 0``, ``∫q dt`` matching it."""
    return _check_rotation(samples, 1)


def check_yaw_right(samples: Sequence[TelemetrySample]) -> CheckResult:
    """Yawing (or taxiing) right: the heading increases and ``r > 0``, ``∫r dt`` matching it."""
    return _check_rotation(samples, 2)


# ----------------------------------------------------------------------------- the sequence


@dataclass(frozen=True)
class Check:
    """One check: its name (for ``--checks``), its title, and its function over a window of ``window_s`` s."""

    name: str
    title: str
    window_s: float
    function: Callable[[Sequence[TelemetrySample]], CheckResult]


#: Every check by name, in the order a flight performs them.
CHECKS: dict[str, Check] = {
    c.name: c
    for c in (
        Check("rest", "at rest", REST_SPAN_S + 0.25, check_at_rest),
        Check("takeoff", "take-off roll", TAKEOFF_SPAN_S + 0.25, check_takeoff_roll),
        Check("pitch", "pitch up", 3.0, check_pitch_up),
        Check("roll", "roll right", 3.0, check_roll_right),
        Check("yaw", "yaw right", 4.0, check_yaw_right),
    )
}
DEFAULT_CHECKS = ("rest", "takeoff", "roll")


def parse_checks(text: str | Sequence[str]) -> tuple[str, ...]:
    """Check names from ``"rest,takeoff,roll"`` (or a sequence), in the order given, each once.

    Raises
    ------
    ConfigError
        An unknown or missing name (the message names ``checks``).
    """
    parts = text.split(",") if isinstance(text, str) else list(text)
    names = []
    for part in (p.strip() for p in parts):
        if part not in CHECKS:
            raise ConfigError(f"checks: unknown check {part!r}; choose from {', '.join(CHECKS)}")
        if part not in names:
            names.append(part)
    if not names:
        raise ConfigError(f"checks: name at least one of {', '.join(CHECKS)}")
    return tuple(names)


class TelemetryChecker:
    """Runs the checks over a stream of samples; the first verdict of each check is final.

    Parameters
    ----------
    checks : sequence of str
        Names from :data:`CHECKS`.
    evaluate_every_s : float
        Sample time between two evaluations of the undecided checks, s.

    Each check sees the samples of its last ``window_s`` seconds (by ``sample.t``).  A sample
    time that does not increase is ignored; one that jumps back by more than a second (a
    restarted simulator) starts the windows afresh.
    """

    def __init__(self, checks: Sequence[str] = DEFAULT_CHECKS, evaluate_every_s: float = 0.1) -> None:
        self.checks = tuple(CHECKS[name] for name in parse_checks(checks))
        self.evaluate_every_s = float(evaluate_every_s)
        self.results: dict[str, CheckResult] = {c.name: c.function([]) for c in self.checks}
        self._buffer: deque[TelemetrySample] = deque()
        self._keep_s = max(c.window_s for c in self.checks)
        self._next_eval = -math.inf
        self.samples = 0

    def add(self, sample: TelemetrySample) -> None:
        """Take one sample; evaluate the undecided checks when due."""
        buf = self._buffer
        if not math.isfinite(sample.t):
            return
        if buf and not sample.t > buf[-1].t:
            if sample.t < buf[-1].t - 1.0:
                buf.clear()
                self._next_eval = -math.inf
            else:
                return
        buf.append(sample)
        self.samples += 1
        while buf[-1].t - buf[0].t > self._keep_s + 0.5:
            buf.popleft()
        if sample.t >= self._next_eval:
            self._next_eval = sample.t + self.evaluate_every_s
            self.evaluate()

    def evaluate(self) -> None:
        """Run every undecided check on its window of the buffered samples."""
        if not self._buffer:
            return
        newest = self._buffer[-1].t
        for check in self.checks:
            if self.results[check.name].status != PENDING:
                continue
            window = [s for s in self._buffer if s.t >= newest - check.window_s]
            self.results[check.name] = check.function(window)

    @property
    def done(self) -> bool:
        """Every check has a verdict."""
        return all(r.status != PENDING for r in self.results.values())

    @property
    def all_passed(self) -> bool:
        return all(r.status == PASSED for r in self.results.values())

    def report_lines(self) -> list[str]:
        """One line per check: ``PASS``/``FAIL``/``----`` (not observed), its title and the message."""
        word = {PASSED: "PASS", FAILED: "FAIL", PENDING: "----"}
        lines = []
        for c in self.checks:
            r = self.results[c.name]
            text = r.message if r.status != PENDING else f"not observed ({r.message})"
            lines.append(f"{word[r.status]}  {c.title}: {text}")
        return lines


# ----------------------------------------------------------------------------- watching a source


@dataclass
class WatchState:
    """What :func:`watch` has seen so far (passed to its ``on_update``)."""

    source: str
    started_at: float
    now: float = 0.0
    latest: TelemetrySample | None = None
    samples: int = 0
    source_stats: dict = field(default_factory=dict)
    _arrivals: deque = field(default_factory=deque, repr=False)

    @property
    def elapsed_s(self) -> float:
        return self.now - self.started_at

    @property
    def sample_rate_hz(self) -> float:
        """Samples per second over the last 2 s."""
        a = self._arrivals
        if len(a) < 2 or a[-1] <= a[0]:
            return 0.0
        return (len(a) - 1) / (a[-1] - a[0])

    @property
    def sender(self) -> str | None:
        """The address the receiver locked to or filters on, when it says."""
        locked = self.source_stats.get("locked_to")
        return None if locked in (None, "") else str(locked)


def watch(
    source: LiveSource,
    checker: TelemetryChecker,
    *,
    duration_s: float | None = None,
    stop_when_done: bool = False,
    on_update: Callable[[WatchState], None] | None = None,
    update_interval_s: float = 0.25,
    poll_interval_s: float = 0.002,
    clock: Callable[[], float] = time.monotonic,
) -> WatchState:
    """Poll ``source`` into ``checker`` until ``duration_s`` passes, the checks are done (if asked) or it ends.

    ``on_update`` is called every ``update_interval_s`` (the live display) and once at the end.
    A KeyboardInterrupt propagates; the state so far is in the checker.

    Raises
    ------
    ConfigError
        ``duration_s`` not positive.
    """
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise ConfigError(f"duration_s: must be a positive number of seconds, got {duration_s!r}")
    state = WatchState(source=getattr(source, "name", "source"), started_at=clock())
    next_update = state.started_at
    while True:
        now = state.now = clock()
        sample = source.poll(now)
        if sample is not None:
            state.latest = sample
            state.samples += 1
            state._arrivals.append(now)
            while state._arrivals and now - state._arrivals[0] > 2.0:
                state._arrivals.popleft()
            checker.add(sample)
        finished = (
            (duration_s is not None and now - state.started_at >= duration_s)
            or (stop_when_done and checker.done)
            or bool(getattr(source, "finished", False))
        )
        if on_update is not None and (now >= next_update or finished):
            state.source_stats = dict(source.stats)
            on_update(state)
            next_update = now + update_interval_s
        if finished:
            break
        time.sleep(poll_interval_s)
    state.source_stats = dict(source.stats)
    return state
