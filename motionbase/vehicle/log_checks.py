"""Checks of a vehicle-motion log beyond its format: plausible values, no gaps in time, likely units.

The log reader (:mod:`motionbase.vehicle.logfile`) checks the format (columns,
numbers, finite values, time increasing); this module checks that the numbers
can be a flight, chunk by chunk so a log of any length is checked as it is read.

Plausibility
------------
Each column is bounded by what no aircraft can do, so a value beyond it is a
corrupt file or a wrong unit rather than a flight.  The bounds are those of the
live telemetry check (:mod:`motionbase.live.telemetry.plausibility`); both
import them from :mod:`motionbase.motion`.  Each component is checked on its own.

=============================  ======================  ==========================================
column                         bound                   why
=============================  ======================  ==========================================
``f_x``, ``f_y``, ``f_z``      ≤ 30 g (294 m/s²)       beyond ejection-seat loads, and beyond what
                                                       any airframe survives; a simulated crash
                                                       stays below
``p``, ``q``, ``r``            ≤ 20 rad/s (1146 °/s)   above any aircraft's roll rate (aerobatic
                                                       aircraft reach about 7 rad/s)
``p_dot``, ``q_dot``,          ≤ 200 rad/s²            20 rad/s reached in 0.1 s; checked when the
``r_dot``                                              log gives them (derived ones follow ``p, q, r``)
``pitch``                      ≤ π/2 + 1e-3 rad        an intrinsic Z-Y-X Euler pitch lies in
                                                       [−π/2, π/2] (1e-3 for float32 rounding of 90°);
                                                       beyond it the column is usually in degrees
``roll``, ``yaw``              ≤ 1e6 rad               unwrapped angles grow 2π per turn flown:
                                                       160,000 turns
``t``                          ≤ 1e10 s                317 years of simulator uptime
=============================  ======================  ==========================================

A value beyond its bound is a :class:`~motionbase.errors.DataError` naming the
column, row and line; ``LogChecks(allow_implausible=True)`` (the CLI's
``--allow-implausible``) accepts it, for a log that is meant to be extreme.

Gaps
----
A step in ``t`` longer than ``LogChecks.max_gap_s`` (default
:data:`DEFAULT_MAX_GAP_S` = 0.5 s, the telemetry timeout over which the live
loop fades to neutral) is an error rather than something to interpolate across:
the cue would invent a smooth flight through the hole.  The message gives the
time after the gap, to start the run there (``--start``, counted from the first
row when the reader passes ``first_t``), or a larger ``--max-gap`` accepts it.  Chunks are checked across their boundary
(``previous_t``).

Units
-----
:func:`units_warnings` looks at the first rows of a log for the unit mistakes a
number alone cannot reveal, and returns one line for each:

- specific force in g (``f_z`` rests near −1 and ``|f|`` near 1) or in ft/s²
  (``f_z`` near −32.2), or with z up (``f_z`` near +9.81), from the medians;
- degrees in radian columns: roll or yaw jumping by 360 between rows (a
  wrap in degrees), or the attitude changing about 57 times more (or less)
  than the body rates say it turns (over windows of 1 s, the median of
  ``|Δ(roll, pitch, yaw)|`` against the median of ``|∫(p, q, r) dt|``: equal
  within a factor 1/cos(pitch) for any flight, 1.00 ± 0.05 for the built-in
  ones; it warns for a ratio between 57/3 and 57·3 when one of them passes
  0.005 rad, and not when either is zero, which is an inconsistent synthetic
  log rather than a unit);
- time not in seconds: a median sample interval above 1 s (milliseconds or
  microseconds) or below 1e-4 s (above 10 kHz).

The thresholds leave every built-in JSBSim flight and the test fixtures silent.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from motionbase.errors import ConfigError, DataError
from motionbase.motion import (
    MAX_PLAUSIBLE_ANGULAR_ACCELERATION,
    MAX_PLAUSIBLE_PITCH,
    MAX_PLAUSIBLE_RATE,
    MAX_PLAUSIBLE_SPECIFIC_FORCE,
    MAX_PLAUSIBLE_TIME,
    MAX_PLAUSIBLE_UNWRAPPED_ANGLE,
    STANDARD_GRAVITY,
)

__all__ = ["DEFAULT_MAX_GAP_S", "LogChecks", "check_chunk", "units_warnings"]

#: s: the live loop's telemetry timeout, after which it fades to neutral; a longer hole is no flight.
DEFAULT_MAX_GAP_S = 0.5

_DEGREE = 180.0 / math.pi
# A unit mistake by 180/π shows as a ratio of 57 (× 1/cos(pitch) at most for a real flight): warn
# between 57/3 and 57·3, not for any large ratio (a synthetic log may rotate with a constant attitude).
_DEGREE_SPREAD = 3.0
_WINDOW_S = 1.0  # s, over which the attitude change and the integrated body rates are compared
# Below this median angle per window (rad, or ° when the column is in degrees) a log barely turns: no verdict.
_MIN_TURNING = 0.005
_FT = 0.3048  # m per ft
_G_BOUND = MAX_PLAUSIBLE_SPECIFIC_FORCE / STANDARD_GRAVITY

_ALLOW = "pass `allow_implausible` to accept it"


@dataclass(frozen=True)
class LogChecks:
    """What a log must satisfy beyond its format.

    Attributes
    ----------
    allow_implausible : bool
        Accept values beyond the plausibility bounds (CLI ``--allow-implausible``).
    max_gap_s : float
        Longest step in ``t`` accepted, s (CLI ``--max-gap``); ``math.inf`` accepts any.
    """

    allow_implausible: bool = False
    max_gap_s: float = DEFAULT_MAX_GAP_S

    def __post_init__(self) -> None:
        if not isinstance(self.allow_implausible, bool):
            raise ConfigError(f"allow_implausible: must be true or false, got {self.allow_implausible!r}")
        if isinstance(self.max_gap_s, bool) or not isinstance(self.max_gap_s, (int, float)) or not self.max_gap_s > 0:
            raise ConfigError(f"max_gap_s: must be a positive number of seconds, got {self.max_gap_s!r}")


# column -> (bound, unit, what the bound is, hint for a likely unit mistake)
_BOUNDS: dict[str, tuple[float, str, str, str]] = {
    **{
        c: (MAX_PLAUSIBLE_SPECIFIC_FORCE, "m/s²", f"{MAX_PLAUSIBLE_SPECIFIC_FORCE:.0f} m/s² ({_G_BOUND:g} g)", "")
        for c in ("f_x", "f_y", "f_z")
    },
    **{
        c: (MAX_PLAUSIBLE_RATE, "rad/s", f"{MAX_PLAUSIBLE_RATE:g} rad/s ({MAX_PLAUSIBLE_RATE * _DEGREE:.0f} °/s)", "")
        for c in ("p", "q", "r")
    },
    **{
        c: (MAX_PLAUSIBLE_ANGULAR_ACCELERATION, "rad/s²", f"{MAX_PLAUSIBLE_ANGULAR_ACCELERATION:g} rad/s²", "")
        for c in ("p_dot", "q_dot", "r_dot")
    },
    "pitch": (
        MAX_PLAUSIBLE_PITCH,
        "rad",
        "π/2 rad (a Z-Y-X Euler pitch)",
        "; a column in degrees is named 'pitch_deg'",
    ),
    **{
        c: (MAX_PLAUSIBLE_UNWRAPPED_ANGLE, "rad", f"{MAX_PLAUSIBLE_UNWRAPPED_ANGLE:g} rad (160,000 turns)", "")
        for c in ("roll", "yaw")
    },
    "t": (MAX_PLAUSIBLE_TIME, "s", f"{MAX_PLAUSIBLE_TIME:g} s (317 years)", ""),
}


def _where(column: str, row: int, source: str, line_offset: int | None) -> str:
    line = f" (line {row + line_offset})" if line_offset is not None else ""
    return f"{source}: column '{column}', row {row}{line}"


def check_chunk(
    columns: Mapping[str, np.ndarray],
    *,
    source: str,
    row_offset: int,
    line_offset: int | None,
    checks: LogChecks,
    previous_t: float | None,
    first_t: float | None = None,
) -> None:
    """Check one chunk of a log: plausible values and no gap in ``t`` above ``checks.max_gap_s``.

    Parameters
    ----------
    columns : mapping of str to (N,) arrays
        SI values after the degree aliases are converted: ``t``, ``f_x f_y f_z``,
        ``p q r``, ``roll pitch yaw`` and optionally ``p_dot q_dot r_dot``.
        Other keys are ignored; a missing key is not checked.
    source : str
        Named first in messages (the file path).
    row_offset : int
        Row of the chunk's first sample in the whole log (rows count from 0).
    line_offset : int, optional
        Messages add ``line = row + line_offset`` when given (2 for a CSV with a header).
    checks : LogChecks
        The bounds to apply.
    previous_t : float, optional
        Last ``t`` of the previous chunk, to find a gap at the boundary.
    first_t : float, optional
        ``t`` of the log's first row: a gap's message then gives the ``start_s``
        (time from the first row) that begins after it.

    Raises
    ------
    DataError
        The first value beyond its plausibility bound (unless ``checks.allow_implausible``),
        or the first gap in ``t``, naming the column, row and line.
    """
    if not checks.allow_implausible:
        for column, (bound, unit, what, hint) in _BOUNDS.items():
            values = columns.get(column)
            if values is None:
                continue
            values = np.asarray(values, dtype=float)
            bad = ~(np.abs(values) <= bound)  # NaN is implausible too
            if bad.any():
                i = int(np.argmax(bad))
                raise DataError(
                    f"{_where(column, row_offset + i, source, line_offset)}: {values[i]:g} {unit} is beyond "
                    f"the plausible ±{what} of a flight log{hint}; {_ALLOW}"
                )
    t = columns.get("t")
    if t is not None and math.isfinite(checks.max_gap_s):
        with np.errstate(all="ignore"):  # huge accepted values overflow a difference: no numpy warning
            gap = _first_gap(np.asarray(t, dtype=float), checks.max_gap_s, previous_t)
        if gap is not None:
            raise DataError(_gap_message(*gap, source, row_offset, line_offset, checks.max_gap_s, first_t))


def _first_gap(t: np.ndarray, max_gap_s: float, previous_t: float | None) -> tuple[int, float, float, float] | None:
    """(row in the chunk, time before, time after, median step) of the first step above ``max_gap_s``."""
    if t.size == 0:
        return None
    full = t if previous_t is None else np.concatenate([[previous_t], t])
    steps = np.diff(full)
    over = steps > max_gap_s
    if not over.any():
        return None
    i = int(np.argmax(over))  # steps[i] ends at full[i + 1]
    median = float(np.median(steps)) if steps.size >= 3 else 0.0
    return i + (1 if previous_t is None else 0), float(full[i]), float(full[i + 1]), median


def _gap_message(
    row: int,
    before: float,
    after: float,
    median: float,
    source: str,
    row_offset: int,
    line_offset: int | None,
    max_gap_s: float,
    first_t: float | None,
) -> str:
    where = _where("t", row_offset + row, source, line_offset)
    limit = f"more than `max_gap_s` {max_gap_s:g} s"
    if median > max_gap_s:  # every step is a "gap": the unit is wrong, not the data
        return (
            f"{where}: the median sample interval is {median:g} s ({limit}): "
            "is t in milliseconds or microseconds? Give it in seconds, or a larger `max_gap_s`"
        )
    # 10 digits: a start rounded into the gap would begin before it.
    start = f"`start_s` {after - first_t:.10g}" if first_t is not None else f"`start_s` (t = {after:.10g} s)"
    return (
        f"{where}: a gap of {after - before:g} s in time, from {before:g} s to {after:g} s ({limit}); "
        f"it would be interpolated across; use {start} to begin after it, or a larger `max_gap_s`"
    )


def units_warnings(columns: Mapping[str, np.ndarray], *, source: str) -> list[str]:
    """Lines (without a ``warning:`` prefix) for unit mistakes the data suggest.

    Parameters
    ----------
    columns : mapping of str to (N,) arrays
        As for :func:`check_chunk`; meant for the first chunk of a log (up to about 10⁵ rows).
        Missing keys skip the checks that need them.
    source : str
        Named first in each line.

    Returns
    -------
    list of str
        Empty for a log in SI units (every built-in JSBSim flight).
    """
    n = min((np.asarray(v).shape[0] for v in columns.values()), default=0)
    if n < 3:
        return []
    col = {k: np.asarray(v, dtype=float)[:n] for k, v in columns.items()}
    out: list[str] = []
    # Called before or after the plausibility check: absurd values must not print numpy overflow warnings.
    with np.errstate(all="ignore"):
        out += _force_units(col, source)
        time = _time_units(col, source)
        if not time:  # the attitude is compared with the body rates over time: meaningless in a wrong unit
            out += _angle_units(col, source)
    return out + time


def _force_units(col: Mapping[str, np.ndarray], source: str) -> list[str]:
    if not all(k in col for k in ("f_x", "f_y", "f_z")):
        return []
    norm = float(np.median(np.sqrt(col["f_x"] ** 2 + col["f_y"] ** 2 + col["f_z"] ** 2)))
    rest = float(np.median(col["f_z"]))
    # In SI a flight's median |f| is about 1 g (9.81 m/s²) with f_z near −9.81.
    if 0.5 < norm < 2.0 and rest < -0.5:
        return [
            f"{source}: f_z rests at {rest:.2f}: the log looks like it is in g, not m/s² "
            f"(multiply by {STANDARD_GRAVITY})"
        ]
    if 0.5 * STANDARD_GRAVITY < norm < 2.0 * STANDARD_GRAVITY and rest > 0.5 * STANDARD_GRAVITY:
        return [
            f"{source}: f_z rests at +{rest:.2f}: body z points down, so a vehicle at rest has f_z = "
            f"-{STANDARD_GRAVITY} m/s²; the log looks like it has z up or the sign of f reversed"
        ]
    g_ft = STANDARD_GRAVITY / _FT
    if 0.8 * g_ft < norm < 1.25 * g_ft and rest < -0.8 * g_ft:
        return [f"{source}: f_z rests at {rest:.2f}: the log looks like it is in ft/s², not m/s² (multiply by {_FT})"]
    return []


def _angle_units(col: Mapping[str, np.ndarray], source: str) -> list[str]:
    out = []
    for name in ("roll", "yaw"):
        if name in col:
            steps = np.abs(np.diff(col[name]))
            wraps = (steps > 300.0) & (steps < 420.0)
            if wraps.any():
                row = int(np.argmax(wraps)) + 1
                out.append(
                    f"{source}: column '{name}' jumps by {steps[row - 1]:.0f} at row {row}: it looks like "
                    f"degrees wrapping at 360 (a column in degrees is named '{name}_deg')"
                )
    if out or not all(k in col for k in ("t", "p", "q", "r", "roll", "pitch", "yaw")):
        return out
    turned, rotated = _turning(col)
    if min(turned, rotated) <= 0 or max(turned, rotated) < _MIN_TURNING:
        return out  # one of them still: an inconsistent (synthetic) log, not a unit
    if _DEGREE / _DEGREE_SPREAD < turned / rotated < _DEGREE * _DEGREE_SPREAD:
        out.append(
            f"{source}: roll, pitch, yaw change {turned / rotated:.0f} times more than p, q, r turn: "
            "the attitude looks like it is in degrees (columns in degrees are named 'roll_deg', ...)"
        )
    elif _DEGREE / _DEGREE_SPREAD < rotated / turned < _DEGREE * _DEGREE_SPREAD:
        out.append(
            f"{source}: p, q, r turn {rotated / turned:.0f} times more than roll, pitch, yaw change: "
            "the body rates look like they are in °/s (columns in °/s are named 'p_deg_s', ...)"
        )
    return out


def _turning(col: Mapping[str, np.ndarray]) -> tuple[float, float]:
    """Median change of the attitude and median integral of the body rates over windows of about 1 s.

    Windows rather than samples: noise in a differentiated attitude grows with the sample rate,
    while over a second both are the angle turned (equal within 1/cos(pitch)).
    """
    t = col["t"]
    dt = np.diff(t)
    median = float(np.median(dt))
    if not (math.isfinite(median) and median > 0):
        return 0.0, 0.0
    k = int(min(max(1, round(_WINDOW_S / median)), t.shape[0] - 1))
    attitude = np.stack([np.unwrap(col["roll"]), col["pitch"], np.unwrap(col["yaw"])], axis=1)
    rates = np.stack([col["p"], col["q"], col["r"]], axis=1)
    angle = np.concatenate([np.zeros((1, 3)), np.cumsum(0.5 * (rates[1:] + rates[:-1]) * dt[:, None], axis=0)])
    turned = float(np.median(np.linalg.norm(attitude[k:] - attitude[:-k], axis=1)))
    rotated = float(np.median(np.linalg.norm(angle[k:] - angle[:-k], axis=1)))
    return turned, rotated


def _time_units(col: Mapping[str, np.ndarray], source: str) -> list[str]:
    if "t" not in col:
        return []
    steps = np.diff(col["t"])
    dt = float(np.median(steps))
    if dt > 1.0:
        return [
            f"{source}: t: the median sample interval is {dt:g} s: the log looks like its time is in "
            "milliseconds or microseconds, not seconds (divide by 1000 or 1e6)"
        ]
    if 0 < dt < 1e-4:
        return [
            f"{source}: t: the median sample interval is {dt:g} s ({1 / dt:.3g} Hz): the log looks like its "
            "time is not in seconds"
        ]
    return []
