"""Vehicle motion read from and written to log files (CSV and Parquet).

Column schema
-------------
One row per sample, one column per quantity, a header row naming the columns
(any order; other columns are ignored).  Body axes x forward, y right, z down.

=========================  ========  ==========================================
column                     unit      meaning
=========================  ========  ==========================================
``t``                      s         time, strictly increasing
``f_x``, ``f_y``, ``f_z``  m/s²      specific force ``f = a − g`` at the reference
                                     point (at rest, level: ``0, 0, −9.80665``)
``p``, ``q``, ``r``        rad/s     body angular rates
``p_dot``, ``q_dot``,      rad/s²    body angular accelerations — optional, all
``r_dot``                            three or none
``roll``, ``pitch``,       rad       attitude, intrinsic Z-Y-X (yaw, then pitch,
``yaw``                              then roll)
=========================  ========  ==========================================

Degrees are accepted at this edge with the unit in the name and converted on
reading: ``roll_deg``, ``pitch_deg``, ``yaw_deg``; ``p_deg_s``, ``q_deg_s``,
``r_deg_s``; ``p_dot_deg_s2``, ``q_dot_deg_s2``, ``r_dot_deg_s2``.  A quantity
given in both units is an error.  Files are always written in SI with the
names above, angular accelerations included.

Without ``p_dot, q_dot, r_dot`` the angular acceleration is the numerical
derivative of ``p, q, r``: ``numpy.gradient`` with ``edge_order=2`` —
second-order central differences on the (possibly uneven) time grid inside,
second-order one-sided differences at the two ends (first-order for a
two-sample file; zero for a single sample).

Formats by file extension: ``.csv`` (comma separated, ``.`` decimal point) and
``.parquet`` / ``.pq`` (pandas + pyarrow).

A bad file raises :class:`~motionbase.errors.DataError` naming the column and
the row: rows are counted from 0 over the data (CSV messages add the line
number in the file, the header being line 1).

Reading in chunks
-----------------
:func:`read_motion` reads a whole file.  A log of any length is read in chunks
instead (:func:`open_log`, :func:`read_log_time`, :func:`iter_motion_rows`,
:func:`iter_uniform_motion`): the ``t`` column first, alone (8 bytes a row),
which gives the row range of a time window and the median sample interval of
the uniform grid; then only the rows of the window, block by block (Parquet:
only the needed columns of the row groups that hold them; CSV: the lines after
the skipped ones).  Row numbers in messages stay those of the whole file.  The
result is the same, bit for bit, as :func:`read_motion` followed by
:func:`~motionbase.motion.resample_uniform`: a derived angular acceleration
uses the same second-order differences (blocks overlap by a sample on each
side), and every uniform sample is interpolated between the same two rows.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from motionbase.errors import DataError
from motionbase.io import write_atomic
from motionbase.motion import VehicleMotion, differentiate
from motionbase.vehicle.log_checks import LogChecks, check_chunk

CSV_SUFFIXES = (".csv",)
PARQUET_SUFFIXES = (".parquet", ".pq")

TIME = "t"
SPECIFIC_FORCE = ("f_x", "f_y", "f_z")
ANGULAR_VELOCITY = ("p", "q", "r")
ANGULAR_ACCELERATION = ("p_dot", "q_dot", "r_dot")
ATTITUDE = ("roll", "pitch", "yaw")
#: Columns written, in order.
COLUMNS = (TIME,) + SPECIFIC_FORCE + ANGULAR_VELOCITY + ANGULAR_ACCELERATION + ATTITUDE

# pandas < 3 parses CSV floats to the nearest double only when asked (3.x always does, and deprecates the option).
_CSV_READ_OPTIONS = {"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3 else {}

# SI column -> (degree-unit column, factor to SI).
_DEGREE_ALIASES = {
    **{name: (f"{name}_deg", np.pi / 180.0) for name in ATTITUDE},
    **{name: (f"{name}_deg_s", np.pi / 180.0) for name in ANGULAR_VELOCITY},
    **{name: (f"{name}_deg_s2", np.pi / 180.0) for name in ANGULAR_ACCELERATION},
}


def read_motion(path: str | Path) -> VehicleMotion:
    """Read a :class:`VehicleMotion` from a CSV or Parquet log (schema in the module docstring).

    Raises
    ------
    DataError
        Missing file, unknown extension, empty file, missing column, a cell that
        is not a number, NaN or infinite, or time that does not increase.
    """
    path = Path(path)
    kind = _checked_kind(path)
    try:
        if kind == "csv":
            frame = pd.read_csv(path, skipinitialspace=True, **_CSV_READ_OPTIONS)
        else:
            frame = pd.read_parquet(path, engine="pyarrow")
    except pd.errors.EmptyDataError:
        raise DataError(f"{path} is empty") from None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError, ValueError) as exc:
        raise DataError(f"cannot read {path}: {_one_line(exc)}") from None
    return motion_from_frame(frame, source=str(path), line_offset=2 if kind == "csv" else None)


def write_motion(motion: VehicleMotion, path: str | Path) -> Path:
    """Write ``motion`` as CSV or Parquet (by extension), SI columns of :data:`COLUMNS`.

    CSV numbers are written in the shortest form that reads back to the same
    double, so a round trip is exact.
    """
    path = Path(path)
    kind = _kind(path)
    frame = motion_to_frame(motion)
    if kind == "csv":
        return write_atomic(path, lambda tmp: frame.to_csv(tmp, index=False))
    return write_atomic(path, lambda tmp: frame.to_parquet(tmp, index=False, engine="pyarrow"))


def motion_to_frame(motion: VehicleMotion) -> pd.DataFrame:
    """A DataFrame with the columns of :data:`COLUMNS` (SI units)."""
    return pd.DataFrame(motion_columns(motion), columns=list(COLUMNS))


def motion_columns(motion: VehicleMotion) -> dict[str, np.ndarray]:
    """The motion as the SI columns of the log schema, :data:`COLUMNS` (what the log checks take)."""
    data = {TIME: motion.t}
    for names, arr in (
        (SPECIFIC_FORCE, motion.specific_force),
        (ANGULAR_VELOCITY, motion.angular_velocity),
        (ANGULAR_ACCELERATION, motion.angular_acceleration),
        (ATTITUDE, motion.attitude),
    ):
        for i, name in enumerate(names):
            data[name] = arr[:, i]
    return data


def motion_from_frame(frame: pd.DataFrame, source: str = "data", line_offset: int | None = None) -> VehicleMotion:
    """Build a :class:`VehicleMotion` from a DataFrame with the log schema.

    Parameters
    ----------
    frame : DataFrame
        Columns as in the module docstring; others are ignored.
    source : str
        Named in error messages (the file path).
    line_offset : int, optional
        If given, messages add ``line = row + line_offset`` (2 for a CSV with a header).
    """
    if len(frame.columns) == 0 or len(frame) == 0:
        raise DataError(f"{source} has no data rows")
    frame = frame.rename(columns=lambda c: str(c).strip())
    where = resolve_columns(list(frame.columns), source)
    columns = {name: _numeric(frame[col], col, source, line_offset) * factor for name, (col, factor) in where.items()}
    _check_increasing(columns[TIME], source, line_offset)
    return _motion(columns, differentiate)


# ----------------------------------------------------------------------------- the schema of one file


def resolve_columns(header: list[str], source: str) -> dict[str, tuple[str, float]]:
    """Where each quantity of the schema is in a file: ``{SI name: (column in the file, factor to SI)}``.

    ``header`` is the file's column names (stripped), in file order.  Angular accelerations are
    in the result only when the file gives them.

    Raises
    ------
    DataError
        A quantity given in both units, a missing column, a column named twice,
        or one or two of ``p_dot, q_dot, r_dot`` without the others.
    """
    seen = set(header)

    def once(name: str) -> str:
        if header.count(name) > 1:  # two columns whose names differ only in spaces
            raise DataError(f"{source}: column '{name}' appears more than once")
        return name

    def find(name: str, required: bool) -> tuple[str, float] | None:
        alias, factor = _DEGREE_ALIASES.get(name, (None, 1.0))
        has_si, has_alias = name in seen, alias is not None and alias in seen
        if has_si and has_alias:
            raise DataError(f"{source}: both column '{name}' and '{alias}' given; keep one")
        if has_alias:
            return once(alias), factor
        if has_si:
            return once(name), 1.0
        if required:
            also = f" (or '{alias}')" if alias else ""
            raise DataError(f"{source}: missing column '{name}'{also}")
        return None

    where = {name: find(name, True) for name in (TIME, *SPECIFIC_FORCE, *ANGULAR_VELOCITY, *ATTITUDE)}
    optional = {name: find(name, False) for name in ANGULAR_ACCELERATION}
    present = [name for name, found in optional.items() if found is not None]
    if present and len(present) < 3:
        absent = next(name for name, found in optional.items() if found is None)
        raise DataError(f"{source}: missing column '{absent}' ({', '.join(present)} given: all three or none)")
    return where | {name: found for name, found in optional.items() if found is not None}


def _motion(columns: dict[str, np.ndarray], derivative) -> VehicleMotion:
    """A VehicleMotion of SI columns; ``derivative(w, t)`` gives ṗ, q̇, ṙ when the columns do not."""
    t = columns[TIME]
    w = np.stack([columns[n] for n in ANGULAR_VELOCITY], axis=1)
    if ANGULAR_ACCELERATION[0] in columns:
        wd = np.stack([columns[n] for n in ANGULAR_ACCELERATION], axis=1)
    else:
        wd = derivative(w, t)
    return VehicleMotion(
        t=t,
        specific_force=np.stack([columns[n] for n in SPECIFIC_FORCE], axis=1),
        angular_velocity=w,
        angular_acceleration=wd,
        attitude=np.stack([columns[n] for n in ATTITUDE], axis=1),
    )


# ----------------------------------------------------------------------------- reading in chunks


@dataclass(frozen=True)
class LogFile:
    """A log opened for reading in chunks: its format and where the schema's columns are.

    Attributes
    ----------
    path : Path
    kind : ``"csv"`` or ``"parquet"``
    columns : dict
        ``{SI name: (column in the file, factor to SI)}`` (:func:`resolve_columns`).
    header : tuple of str
        The file's column names, stripped, in file order.
    raw_header : tuple of str
        The same as written in the file.
    """

    path: Path
    kind: str
    columns: dict[str, tuple[str, float]]
    header: tuple[str, ...]
    raw_header: tuple[str, ...]

    @property
    def source(self) -> str:
        """The file as messages name it."""
        return str(self.path)

    @property
    def line_offset(self) -> int | None:
        """``line = row + line_offset`` in a CSV (the header is line 1); None for Parquet."""
        return 2 if self.kind == "csv" else None

    @property
    def has_angular_acceleration(self) -> bool:
        """Whether the file gives ``p_dot, q_dot, r_dot`` (else they are differentiated)."""
        return ANGULAR_ACCELERATION[0] in self.columns


def open_log(path: str | Path) -> LogFile:
    """Open a CSV or Parquet log: check the file and its header, without reading the data.

    Raises
    ------
    DataError
        As :func:`read_motion` for the file and its header (missing, a directory,
        unknown extension, empty, unreadable, columns missing or given twice).
    """
    path = Path(path)
    kind = _checked_kind(path)
    try:
        if kind == "csv":
            raw = [str(c) for c in pd.read_csv(path, nrows=0, skipinitialspace=True).columns]
        else:
            raw = list(_parquet_file(path).schema_arrow.names)
    except pd.errors.EmptyDataError:
        raise DataError(f"{path} is empty") from None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError, ValueError) as exc:
        raise DataError(f"cannot read {path}: {_one_line(exc)}") from None
    stripped = [name.strip() for name in raw]
    if not stripped:
        raise DataError(f"{path} has no data rows")
    columns = resolve_columns(stripped, str(path))
    return LogFile(path, kind, columns, tuple(stripped), tuple(raw))


def read_log_time(log: LogFile) -> np.ndarray:
    """The whole ``t`` column (s), checked: numbers, finite, strictly increasing.

    About 8 bytes a row: what a time window and the uniform grid are found from
    before the other columns are read.

    Raises
    ------
    DataError
        No data rows, a cell that is not a finite number, or time that does not increase.
    """
    name, factor = log.columns[TIME]
    position = log.header.index(name)
    try:
        if log.kind == "csv":
            series = pd.read_csv(log.path, usecols=[position], skipinitialspace=True, **_CSV_READ_OPTIONS).iloc[:, 0]
            t = _numeric(series, name, log.source, log.line_offset)
            del series
        else:
            t = _parquet_time(log, name, log.raw_header[position])
    except (pd.errors.ParserError, UnicodeDecodeError, OSError, ValueError) as exc:
        raise DataError(f"cannot read {log.path}: {_one_line(exc)}") from None
    if t.shape[0] == 0:
        raise DataError(f"{log.source} has no data rows")
    if factor != 1.0:
        t = t * factor
    _check_increasing(t, log.source, log.line_offset)
    return t


def _parquet_time(log: LogFile, name: str, raw: str) -> np.ndarray:
    """A Parquet time column, checked and copied row group by row group into one array (no second copy)."""
    pf = _parquet_file(log.path)
    t = np.empty(pf.metadata.num_rows)
    row = 0
    for batch in pf.iter_batches(batch_size=1 << 20, columns=[raw]):
        k = batch.num_rows
        t[row : row + k] = _numeric(batch.column(0).to_pandas(), name, log.source, log.line_offset, row)
        row += k
    _release_arrow_memory()
    return t[:row]


def _release_arrow_memory() -> None:
    """Give the memory pyarrow's pool keeps after a large read back to the system (60 MB for 10⁷ rows)."""
    import pyarrow as pa

    pa.default_memory_pool().release_unused()


def iter_log_rows(
    log: LogFile, names: tuple[str, ...], start: int, stop: int, rows: int
) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
    """Rows ``start .. stop`` of the quantities ``names`` (SI), in consecutive blocks of at most ``rows``.

    Yields ``(first row, {name: values})``; every value is checked to be a
    finite number, and messages name the row (and line) in the whole file.
    Parquet reads only the needed columns of the row groups that hold the rows;
    a CSV is parsed from its first needed line.
    """
    if stop <= start:
        return
    wanted = {name: log.columns[name] for name in names}
    row = start
    for frame in _frames(log, sorted({col for col, _ in wanted.values()}), start, stop, rows):
        frame = frame.rename(columns=lambda c: str(c).strip())
        n = min(len(frame), stop - row)
        if n <= 0:
            break
        if n < len(frame):
            frame = frame.iloc[:n]
        yield (
            row,
            {
                name: _numeric(frame[col], col, log.source, log.line_offset, row) * factor
                for name, (col, factor) in wanted.items()
            },
        )
        row += n
        if row >= stop:
            break
    if row < stop:  # the file shrank since its time column was read
        raise DataError(f"{log.source}: ended at row {row}, expected {stop} rows")


def _frames(log: LogFile, columns: list[str], start: int, stop: int, rows: int) -> Iterator[pd.DataFrame]:
    """DataFrames of consecutive rows from row ``start`` on (at most ``rows`` each), until ``stop`` or the end."""
    try:
        if log.kind == "parquet":
            yield from _parquet_frames(log, columns, start, rows)
            return
        # Every column is parsed, not only `columns` (usecols): with usecols pandas no longer notices a
        # line with more fields than the header, and such a line is a broken file, not data.
        options = dict(skipinitialspace=True, chunksize=rows, nrows=stop - start, **_CSV_READ_OPTIONS)
        if start > 0:  # lines 1 .. start after the header (line 0) are skipped; messages keep the file's lines
            options["skiprows"] = lambda line: 0 < line <= start
        with pd.read_csv(log.path, **options) as reader:
            yield from reader
    except pd.errors.EmptyDataError:
        return
    except (pd.errors.ParserError, UnicodeDecodeError, OSError, ValueError) as exc:
        raise DataError(f"cannot read {log.path}: {_one_line(exc)}") from None


def _parquet_frames(log: LogFile, columns: list[str], start: int, rows: int) -> Iterator[pd.DataFrame]:
    pf = _parquet_file(log.path)
    sizes = [pf.metadata.row_group(i).num_rows for i in range(pf.metadata.num_row_groups)]
    ends = np.cumsum(sizes)
    first = int(np.searchsorted(ends, start, side="right"))  # the row group holding row `start`
    row = int(ends[first - 1]) if first > 0 else 0
    raw = [log.raw_header[log.header.index(c)] for c in columns]
    for batch in pf.iter_batches(batch_size=rows, row_groups=range(first, len(sizes)), columns=raw):
        skip = max(start - row, 0)
        row += batch.num_rows
        if skip >= batch.num_rows:
            continue
        if skip:
            batch = batch.slice(skip)
        yield pd.DataFrame({name: batch.column(k).to_pandas() for k, name in enumerate(batch.schema.names)})


@dataclass(frozen=True)
class LogTiming:
    """What reading rows in blocks needs to know of a log's whole time column.

    Attributes
    ----------
    rows : int
        Rows in the file.
    equal_step : float or None
        The step when every step of the file is exactly the first one (numpy.gradient then uses its
        equal-step formulas), else None.
    first_t : float or None
        The file's first time (a gap's message gives ``--start`` counted from it).
    """

    rows: int
    equal_step: float | None
    first_t: float | None = None

    @classmethod
    def of(cls, t: np.ndarray) -> LogTiming:
        """The timing of a time column (:func:`read_log_time`)."""
        n = t.shape[0]
        return cls(n, float(t[1] - t[0]) if n >= 2 and _all_steps_equal(t) else None, float(t[0]) if n else None)


def iter_motion_rows(
    log: LogFile, timing: LogTiming, start: int, stop: int, rows: int, checks: LogChecks = LogChecks()
) -> Iterator[tuple[int, VehicleMotion]]:
    """Rows ``start .. stop`` of a log as VehicleMotion blocks (the file's own time grid), checked.

    ``timing`` is that of the whole time column (:meth:`LogTiming.of`).  Each block is the
    same, bit for bit, as the same rows of :func:`read_motion`: without
    ``p_dot, q_dot, r_dot`` the derivative of a row uses its neighbours, read
    one row beyond each block (and beyond the range), and the file's first and
    last three rows for the one-sided differences at its ends.  Every block
    passes :func:`motionbase.vehicle.log_checks.check_chunk` (rows numbered in the
    whole file; across blocks for gaps).
    """
    n = timing.rows
    names = tuple(log.columns)
    derived = not log.has_angular_acceleration
    if derived and n >= 3:
        read_start, read_stop = max(0, min(start - 1, n - 3)), min(n, max(stop + 1, 3))
    elif derived:  # one or two rows: the derivative is of the whole file
        read_start, read_stop = 0, n
    else:
        read_start, read_stop = start, stop
    blocks = iter_log_rows(log, names, read_start, read_stop, rows)
    if derived:
        blocks = _with_derivative(blocks, timing)
    previous_t = None
    for row, cols in blocks:
        lo, hi = max(start - row, 0), min(stop - row, len(cols[TIME]))
        if hi <= lo:
            continue
        cols = {name: values[lo:hi] for name, values in cols.items()}
        check_chunk(
            {name: cols[name] for name in cols if name in log.columns},
            source=log.source,
            row_offset=row + lo,
            line_offset=log.line_offset,
            checks=checks,
            previous_t=previous_t,
            first_t=timing.first_t,
        )
        previous_t = float(cols[TIME][-1])
        yield row + lo, _motion(cols, None)


def _with_derivative(
    blocks: Iterator[tuple[int, dict[str, np.ndarray]]], timing: LogTiming
) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
    """Add ``p_dot, q_dot, r_dot`` (:func:`motion.differentiate` of the whole file) to consecutive blocks.

    A row's derivative is final once its two neighbours are in the buffer (or
    it is the file's first or last row, with three rows to its side): those
    rows are yielded, the last two kept as the next buffer's left edge.
    """
    n = timing.rows
    buffer: dict[str, np.ndarray] | None = None
    first = 0
    for row, cols in blocks:
        if buffer is None:
            buffer, first = cols, row
        else:
            buffer = {name: np.concatenate([buffer[name], cols[name]]) for name in cols}
        end = first + len(buffer[TIME])
        if end < n and len(buffer[TIME]) < 3:
            continue
        w = np.stack([buffer[name] for name in ANGULAR_VELOCITY], axis=1)
        if n < 3:
            wd = differentiate(w, buffer[TIME])
        else:
            wd = _gradient(w, buffer[TIME], timing.equal_step)
        lo = 0 if first == 0 else 1
        hi = len(buffer[TIME]) if end == n else len(buffer[TIME]) - 1
        out = {name: values[lo:hi] for name, values in buffer.items()}
        for k, name in enumerate(ANGULAR_ACCELERATION):
            out[name] = wd[lo:hi, k]
        yield first + lo, out
        keep = max(hi - 1, 0)
        buffer, first = {name: values[keep:] for name, values in buffer.items()}, first + keep


def _all_steps_equal(t: np.ndarray, block: int = 1 << 20) -> bool:
    """Whether every step of ``t`` is exactly its first (numpy.gradient's test), ``block`` steps at a time."""
    first = t[1] - t[0]
    return all(np.all(np.diff(t[a : a + block + 1]) == first) for a in range(0, t.shape[0] - 1, block))


def _gradient(f: np.ndarray, t: np.ndarray, step: float | None) -> np.ndarray:
    """``numpy.gradient(f, t, axis=0, edge_order=2)`` of a block, in numpy's own operations.

    ``step`` given: numpy's formulas for equal steps (which numpy takes when
    *every* step of the whole file is the same); None: those for uneven steps.
    Written out because numpy chooses by the steps of the array it is given,
    and a block of evenly spaced rows inside an uneven file must still use the
    uneven formulas to equal the whole-file derivative bit for bit.
    """
    out = np.empty_like(f)
    if step is not None:
        out[1:-1] = (f[2:] - f[:-2]) / (2.0 * step)
        out[0] = (-1.5 / step) * f[0] + (2.0 / step) * f[1] + (-0.5 / step) * f[2]
        out[-1] = (0.5 / step) * f[-3] + (-2.0 / step) * f[-2] + (1.5 / step) * f[-1]
        return out
    dx = np.diff(t)
    dx1, dx2 = dx[:-1], dx[1:]
    a = (-(dx2) / (dx1 * (dx1 + dx2)))[:, None]
    b = ((dx2 - dx1) / (dx1 * dx2))[:, None]
    c = (dx1 / (dx2 * (dx1 + dx2)))[:, None]
    out[1:-1] = a * f[:-2] + b * f[1:-1] + c * f[2:]
    d1, d2 = dx[0], dx[1]
    out[0] = -(2.0 * d1 + d2) / (d1 * (d1 + d2)) * f[0] + (d1 + d2) / (d1 * d2) * f[1] + -d1 / (d2 * (d1 + d2)) * f[2]
    d1, d2 = dx[-2], dx[-1]
    out[-1] = (
        (d2) / (d1 * (d1 + d2)) * f[-3] + -(d2 + d1) / (d1 * d2) * f[-2] + (2.0 * d2 + d1) / (d2 * (d1 + d2)) * f[-1]
    )
    return out


# ----------------------------------------------------------------------------- the uniform grid, in chunks


@dataclass(frozen=True)
class UniformGrid:
    """The uniform time grid :func:`~motionbase.motion.resample_uniform` puts a series on.

    Attributes
    ----------
    t0, step : s
        Sample ``k`` is at ``t0 + step * k``.
    n : int
        Samples.
    dt : s
        The grid's median sample interval, as :attr:`VehicleMotion.dt` gives it (0 for one sample).
    resampled : bool
        False when the series is uniform already (its own samples are the grid).
    """

    t0: float
    step: float
    n: int
    dt: float
    resampled: bool


def uniform_grid(t: np.ndarray, block: int = 1 << 20) -> UniformGrid:
    """The grid of ``resample_uniform`` for a series with times ``t``, found with one (N,) buffer.

    The same median step, uniformity test (:func:`~motionbase.motion.is_uniform`)
    and sample count as ``resample_uniform``; the steps are compared ``block``
    at a time so that a 10⁷-sample series needs no more than the buffer.
    """
    n = t.shape[0]
    if n < 2:
        return UniformGrid(float(t[0]), 0.0, n, 0.0, False)
    steps = np.diff(t)
    med = float(np.median(steps, overwrite_input=True))  # reorders `steps`: the test below needs no order
    uniform = n < 3 or all(
        np.all(np.abs(steps[i : i + block] - med) <= 1e-6 * med + 1e-9) for i in range(0, steps.size, block)
    )
    if uniform:
        return UniformGrid(float(t[0]), med, n, med, False)
    if not med > 0:
        raise DataError(f"t: cannot resample with a sample interval of {med!r} s")
    count = int(np.floor((t[-1] - t[0]) / med + 1e-9)) + 1
    del steps
    t0 = t[0]
    if count < 2:
        return UniformGrid(float(t0), med, count, 0.0, True)
    grid_steps = np.empty(count - 1)
    for i in range(0, count - 1, block):
        k = np.arange(i, min(i + block + 1, count))
        grid_steps[i : i + k.size - 1] = np.diff(t0 + med * k)
    dt = float(np.median(grid_steps, overwrite_input=True))
    return UniformGrid(float(t0), med, count, dt, True)


def iter_uniform_motion(
    blocks: Iterator[tuple[int, VehicleMotion]], grid: UniformGrid, rows: int
) -> Iterator[VehicleMotion]:
    """The uniform samples of ``grid`` in consecutive chunks of ``rows``, from blocks of the file's rows.

    ``blocks`` are consecutive (first row, block) covering the rows of the
    series (e.g. a time window of the file); the result concatenated is
    ``resample_uniform`` of them concatenated, bit for bit: each sample is
    ``numpy.interp`` between the same two rows.
    """
    if not grid.resampled:
        yield from _rechunk((block for _, block in blocks), rows)
        return
    blocks = iter(blocks)
    buffer: VehicleMotion | None = None
    more = True
    for g0 in range(0, grid.n, rows):
        tg = grid.t0 + grid.step * np.arange(g0, min(grid.n, g0 + rows))
        while more and (buffer is None or buffer.t[-1] <= tg[-1]):  # until a row after the last sample
            nxt = next(blocks, None)
            more = nxt is not None
            if more:
                buffer = nxt[1] if buffer is None else _concat(buffer, nxt[1])
        lo = max(int(np.searchsorted(buffer.t, tg[0], side="right")) - 1, 0)  # the row at or before the first
        hi = min(int(np.searchsorted(buffer.t, tg[-1], side="right")), len(buffer) - 1)  # the row after the last
        buffer = buffer.slice(slice(lo, None))  # rows before lo are behind every later sample too
        part = buffer.slice(slice(0, hi - lo + 1))

        def interp(values: np.ndarray, part: VehicleMotion = part) -> np.ndarray:
            return np.stack([np.interp(tg, part.t, values[:, k]) for k in range(values.shape[1])], axis=1)

        yield VehicleMotion(
            tg,
            interp(part.specific_force),
            interp(part.angular_velocity),
            interp(part.angular_acceleration),
            interp(part.attitude),
        )


def _rechunk(blocks: Iterator[VehicleMotion], rows: int) -> Iterator[VehicleMotion]:
    """The same samples in chunks of exactly ``rows`` (the last one shorter)."""
    pending: VehicleMotion | None = None
    for block in blocks:
        pending = block if pending is None else _concat(pending, block)
        while len(pending) >= rows:
            yield pending.slice(slice(0, rows))
            pending = pending.slice(slice(rows, None)) if len(pending) > rows else None
            if pending is None:
                break
    if pending is not None and len(pending):
        yield pending


def concat_motion(parts: list[VehicleMotion]) -> VehicleMotion:
    """Consecutive motions as one."""
    return VehicleMotion(
        np.concatenate([p.t for p in parts]),
        np.concatenate([p.specific_force for p in parts]),
        np.concatenate([p.angular_velocity for p in parts]),
        np.concatenate([p.angular_acceleration for p in parts]),
        np.concatenate([p.attitude for p in parts]),
    )


def _concat(a: VehicleMotion, b: VehicleMotion) -> VehicleMotion:
    return concat_motion([a, b])


# ----------------------------------------------------------------------------- helpers


def _kind(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix in CSV_SUFFIXES:
        return "csv"
    if suffix in PARQUET_SUFFIXES:
        return "parquet"
    raise DataError(f"unknown log format {suffix or '(no extension)'!r} for {path}; expected .csv, .parquet or .pq")


def _checked_kind(path: Path) -> str:
    """The format of a log file that exists, is a file and is not empty."""
    if path.is_dir():
        raise DataError(f"{path} is a directory, not a log file")
    kind = _kind(path)
    if not path.is_file():
        raise DataError(f"log file not found: {path}")
    if path.stat().st_size == 0:
        raise DataError(f"{path} is empty")
    return kind


def _parquet_file(path: Path):
    import pyarrow.parquet as pq

    # pre_buffer (pyarrow's default) keeps every column chunk it has read cached until the file is closed:
    # the memory of reading a 10⁷-row log batch by batch grew by the whole file.
    return pq.ParquetFile(path, pre_buffer=False)


def _where(name: str, row: int, source: str, line_offset: int | None) -> str:
    line = f" (line {row + line_offset})" if line_offset is not None else ""
    return f"{source}: column '{name}', row {row}{line}"


def _numeric(series: pd.Series, name: str, source: str, line_offset: int | None, row_offset: int = 0) -> np.ndarray:
    """Float values of a column; DataError at the first cell that is not a finite number.

    ``row_offset`` is the row of the series' first cell in the whole file (messages name that row).
    """
    if isinstance(series, pd.DataFrame):  # duplicated header
        raise DataError(f"{source}: column '{name}' appears more than once")
    if pd.api.types.is_bool_dtype(series.dtype) or not (
        pd.api.types.is_numeric_dtype(series.dtype)
        or series.dtype == object
        or pd.api.types.is_string_dtype(series.dtype)
    ):
        raise DataError(f"{source}: column '{name}' has type {series.dtype}, expected numbers")
    if not pd.api.types.is_numeric_dtype(series.dtype):
        coerced = pd.to_numeric(series, errors="coerce")
        bad = coerced.isna() & series.notna() & (series.astype(str).str.strip() != "")
        if bad.any():
            row = int(np.argmax(bad.to_numpy()))
            raise DataError(
                f"{_where(name, row_offset + row, source, line_offset)}: {series.iloc[row]!r} is not a number"
            )
        series = coerced
    values = series.to_numpy(dtype=float, na_value=np.nan)
    finite = np.isfinite(values)
    if not finite.all():
        row = int(np.argmin(finite))
        what = "missing value (empty or NaN)" if np.isnan(values[row]) else f"non-finite value {values[row]}"
        raise DataError(f"{_where(name, row_offset + row, source, line_offset)}: {what}")
    return values


def _check_increasing(t: np.ndarray, source: str, line_offset: int | None, block: int = 1 << 20) -> None:
    """DataError at the first row whose time is not after the one before (``block`` rows at a time)."""
    for a in range(0, max(t.shape[0] - 1, 0), block):
        steps = np.diff(t[a : a + block + 1])
        if np.any(steps <= 0):
            row = a + int(np.argmax(steps <= 0)) + 1
            raise DataError(
                f"{_where(TIME, row, source, line_offset)}: time {t[row]:g} s does not increase "
                f"(previous row {t[row - 1]:g} s)"
            )


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__
