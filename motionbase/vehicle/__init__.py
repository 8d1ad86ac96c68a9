"""Where vehicle motion comes from: each module produces a :class:`motionbase.motion.VehicleMotion`.

``jsbsim_flight``
    Flights of the JSBSim flight-dynamics model (built-in scenarios and any JSBSim script).
``logfile``
    CSV and Parquet logs (read and write, whole or in chunks).
``log_checks``
    What a log must satisfy beyond its format: plausible values, no gaps, likely units.

:func:`load_vehicle_motion` gives a source's motion in memory;
:func:`open_vehicle` gives it as a :class:`VehicleInput` that serves the uniform
samples the cueing needs in chunks, so that a log of any length is cued in
bounded memory (``motionbase cue``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motionbase.errors import ConfigError, DataError
from motionbase.motion import VehicleMotion, resample_uniform
from motionbase.vehicle.log_checks import LogChecks, check_chunk

__all__ = ["JSBSIM_PREFIX", "VehicleInput", "load_vehicle_motion", "open_vehicle", "time_window"]

JSBSIM_PREFIX = "jsbsim:"

#: Rows the units check looks at: the first of the run (enough for its medians, cheap to read twice).
UNITS_CHECK_ROWS = 100_000


@dataclass(frozen=True, eq=False)
class VehicleInput:
    """A source's vehicle motion on its uniform time grid, served in chunks.

    Attributes
    ----------
    source : str
        As the user named it (``jsbsim:b737-takeoff``, a file path).
    dt : float
        The grid's median sample interval, s (:attr:`VehicleMotion.dt` of the whole series).
    n_samples : int
        Uniform samples (after ``start_s`` and ``duration_s``).
    warnings : list of str
        One line each (units that look wrong), without a ``warning:`` prefix.
    notes : list of str
        What a summary records about the source (e.g. a JSBSim re-initialisation it skipped).
    """

    source: str
    dt: float
    n_samples: int
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    _chunks: Callable[[int, int], Iterator[VehicleMotion]] | None = field(default=None, repr=False)

    def chunks(self, rows: int, *, read_rows: int | None = None) -> Iterator[VehicleMotion]:
        """Consecutive uniform chunks of ``rows`` samples (the last one shorter).

        Concatenated they are ``resample_uniform(load_vehicle_motion(...))`` of the
        same arguments, bit for bit.  ``read_rows`` is how many file rows a log
        reads at a time (default ``rows``).  A log is checked as it is read
        (:func:`motionbase.vehicle.log_checks.check_chunk`), so a bad row further
        on raises :class:`~motionbase.errors.DataError` when its chunk comes.
        """
        rows = _positive_rows("rows", rows)
        read_rows = rows if read_rows is None else _positive_rows("read_rows", read_rows)
        return self._chunks(rows, read_rows)


def time_window(
    t: np.ndarray, start_s: float | None = None, duration_s: float | None = None, *, origin: float | None = None
) -> tuple[int, int]:
    """The rows ``[first, stop)`` of times ``t`` within ``start_s`` and ``duration_s`` of the first.

    A row is kept when ``t0 + start_s <= t <= t0 + start_s + duration_s``, ``t0`` being ``origin``
    (default ``t[0]``: a JSBSim flight whose start was dropped counts from the flight's first sample).

    Raises
    ------
    ConfigError
        No sample is left after ``start_s``.
    """
    t0 = float(t[0]) if origin is None else float(origin)
    begin = t0 + (start_s or 0.0)
    first = int(np.searchsorted(t, begin, side="left")) if start_s else 0
    stop = t.shape[0] if duration_s is None else int(np.searchsorted(t, begin + duration_s, side="right"))
    if first >= t.shape[0]:
        raise ConfigError(
            f"start_s: must be less than the length of the motion ({float(t[-1]) - t0:g} s), got {start_s:g}"
        )
    return first, max(stop, first + 1)


def load_vehicle_motion(
    vehicle: str,
    sample_rate_hz: float = 100.0,
    duration_s: float | None = None,
    *,
    start_s: float | None = None,
    checks: LogChecks | None = LogChecks(),
) -> VehicleMotion:
    """Vehicle motion from a source named on the command line, in memory.

    ``jsbsim:NAME`` flies a built-in JSBSim scenario (``jsbsim:b737-takeoff``),
    ``jsbsim:PATH`` any JSBSim script (relative to the JSBSim root or absolute);
    anything else is a CSV or Parquet log (:mod:`.logfile`).  ``start_s``
    skips the first seconds and ``duration_s`` shortens a flight or a log
    (:func:`time_window`).  A log's rows in the window pass ``checks``
    (:mod:`.log_checks`; None checks nothing beyond the format).
    :func:`open_vehicle` gives the same motion in chunks.

    Raises
    ------
    ConfigError
        ``start_s`` or ``duration_s`` out of range, or ``vehicle`` names no scenario, script or file.
    DataError
        A bad log (:func:`.logfile.read_motion`, :func:`.log_checks.check_chunk`).
    """
    _check_window(start_s, duration_s)
    if vehicle.startswith(JSBSIM_PREFIX):
        record = _fly(vehicle, sample_rate_hz, start_s, duration_s)
        motion = record.motion  # flown for start + duration: the flight's length is the duration
        return motion.slice(slice(*time_window(motion.t, start_s, origin=record.flight_start_s)))
    from motionbase.vehicle.logfile import ANGULAR_ACCELERATION, motion_columns, open_log, read_motion

    _check_log_path(vehicle)
    motion = read_motion(vehicle)
    t0 = float(motion.t[0])  # --start counts from the log's first row
    first, stop = time_window(motion.t, start_s, duration_s)
    motion = motion.slice(slice(first, stop))
    if checks is not None:
        log = open_log(vehicle)
        given = {k: v for k, v in motion_columns(motion).items() if k in log.columns or k not in ANGULAR_ACCELERATION}
        check_chunk(
            given,
            source=log.source,
            row_offset=first,
            line_offset=log.line_offset,
            checks=checks,
            previous_t=None,
            first_t=t0,
        )
    return motion


def open_vehicle(
    spec: str,
    *,
    sample_rate_hz: float = 100.0,
    start_s: float | None = None,
    duration_s: float | None = None,
    checks: LogChecks = LogChecks(),
) -> VehicleInput:
    """A source's motion on its uniform grid, to be read in chunks (:class:`VehicleInput`).

    The arguments are those of :func:`load_vehicle_motion`.  A log's ``t``
    column is read at once (8 bytes a row): it gives the rows of the window
    and the grid; the other columns are read chunk by chunk, and only for the
    rows of the window.  A JSBSim flight is flown in memory (its rate is
    bounded) and served in chunks.

    Raises
    ------
    ConfigError, DataError
        As :func:`load_vehicle_motion`, for the file, its header, its time column
        and the first rows (units); a bad value further on is raised by
        :meth:`VehicleInput.chunks` when it is read.  Fewer than two samples
        (the cueing needs one sample interval): ConfigError naming ``duration_s``
        or ``start_s`` when a window left them, else DataError naming the source.
    """
    _check_window(start_s, duration_s)
    if spec.startswith(JSBSIM_PREFIX):
        record = _fly(spec, sample_rate_hz, start_s, duration_s)
        motion = record.motion
        motion = resample_uniform(motion.slice(slice(*time_window(motion.t, start_s, origin=record.flight_start_s))))
        _check_samples(len(motion), spec, start_s, duration_s)
        return VehicleInput(
            spec,
            motion.dt,
            len(motion),
            notes=list(getattr(record, "notes", ()) or ()),
            _chunks=lambda rows, _read: (motion.slice(slice(i, i + rows)) for i in range(0, len(motion), rows)),
        )
    return _open_log_input(spec, start_s, duration_s, checks)


def _open_log_input(spec: str, start_s: float | None, duration_s: float | None, checks: LogChecks) -> VehicleInput:
    from motionbase.vehicle import logfile
    from motionbase.vehicle.log_checks import units_warnings

    _check_log_path(spec)
    log = logfile.open_log(spec)
    t = logfile.read_log_time(log)  # 8 bytes a row, dropped once the window, grid and timing are known
    first, stop = time_window(t, start_s, duration_s)
    grid, timing = logfile.uniform_grid(t[first:stop]), logfile.LogTiming.of(t)
    del t
    _check_samples(grid.n, spec, start_s, duration_s)
    head_stop = min(stop, first + UNITS_CHECK_ROWS)
    head = logfile.concat_motion(
        [block for _, block in logfile.iter_motion_rows(log, timing, first, head_stop, UNITS_CHECK_ROWS, checks)]
    )
    warnings = units_warnings(logfile.motion_columns(head), source=log.source)
    del head

    def chunks(rows: int, read_rows: int) -> Iterator[VehicleMotion]:
        blocks = logfile.iter_motion_rows(log, timing, first, stop, read_rows, checks)
        return logfile.iter_uniform_motion(blocks, grid, rows)

    return VehicleInput(spec, grid.dt, grid.n, warnings=list(warnings), _chunks=chunks)


def _fly(spec: str, sample_rate_hz: float, start_s: float | None, duration_s: float | None):
    """The JSBSim record of ``spec`` flown long enough for the window."""
    from motionbase.vehicle.jsbsim_flight import list_scenarios, run_scenario

    name = spec[len(JSBSIM_PREFIX) :]
    length = None if duration_s is None else (start_s or 0.0) + duration_s
    return run_scenario(name if name in list_scenarios() else spec, sample_rate_hz, length)


def _check_window(start_s: float | None, duration_s: float | None) -> None:
    if duration_s is not None and not duration_s > 0:
        raise ConfigError(f"duration_s: must be positive, got {duration_s:g}")
    if start_s is not None and not (start_s >= 0 and np.isfinite(start_s)):
        raise ConfigError(f"start_s: must be zero or a positive number of seconds, got {start_s:g}")


def _check_samples(n: int, spec: str, start_s: float | None, duration_s: float | None) -> None:
    """A cue needs two samples (one sample interval); say what left fewer."""
    if n >= 2:
        return
    if duration_s is not None or start_s is not None:
        parameter = "duration_s" if duration_s is not None else "start_s"
        raise ConfigError(f"{parameter}: {spec} has {n} sample in the window; the cueing needs at least two")
    raise DataError(f"{spec}: a single sample; the cueing needs at least two (one sample interval)")


def _check_log_path(vehicle: str) -> None:
    path = Path(vehicle)
    if path.is_dir():
        raise ConfigError(f"vehicle: {vehicle} is a directory, not a log file")
    if not path.exists():
        raise ConfigError(f"vehicle: no such file {vehicle!r} (or use jsbsim:SCENARIO, jsbsim:scripts/X.xml)")


def _positive_rows(name: str, rows: int) -> int:
    if isinstance(rows, bool) or not isinstance(rows, (int, np.integer)) or rows < 1:
        raise ConfigError(f"{name}: must be a positive whole number of rows, got {rows!r}")
    return int(rows)
