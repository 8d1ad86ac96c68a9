"""Building blocks for run-kind loaders: reading a run's files, common panels and tables, cell formats.

Every loader (:mod:`motionbase.report.content`) uses some of these: the
run's ``summary.json`` and tables read with one-line
:class:`~motionbase.errors.DataError` messages that name the file and column,
the rig resolved and checked against the run, panels of actuator traces
against their limits and of the platform pose, key-value and CSV tables, the
run's PNG figures, and the number formats of the tables.

It imports only foundation modules (:mod:`motionbase.errors`,
:mod:`motionbase.io`, :mod:`motionbase.presets` through the rig loader) and
the Stewart-platform description and kinematics (:mod:`motionbase.platform`),
so producers in any layer can use it.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from motionbase import __version__
from motionbase.errors import ConfigError, DataError
from motionbase.io import SUMMARY_FILE
from motionbase.platform.kinematics import inverse_kinematics
from motionbase.platform.loader import load_stewart_rig
from motionbase.platform.rig import StewartRig
from motionbase.report.content import Cell, Panel, Picture, RigArgument, Series, Table

__all__ = [
    "ACTUATOR_COLOURS",
    "AXIS_COLOURS",
    "LIMIT_COLOUR",
    "OFF_SCALE_USE",
    "POSE_NAMES",
    "RIG_MATCH_TOLERANCE_M",
    "SIMULATOR_COLOUR",
    "VEHICLE_COLOUR",
    "actuator_panel",
    "check_rig_matches",
    "columns",
    "csv_table",
    "field_rows",
    "flatten",
    "kv_table",
    "limit_text",
    "md_note",
    "need",
    "num",
    "pct",
    "pose_panels",
    "read_json_object",
    "read_pictures",
    "read_summary",
    "read_table",
    "resolve_rig",
    "rig_table",
    "short",
    "table_path",
    "verdict",
    "version_text",
]

#: Okabe-Ito colours, told apart by colour-blind readers too.
ACTUATOR_COLOURS = ("#E69F00", "#56B4E9", "#009E73", "#CC79A7", "#0072B2", "#D55E00")
#: x, y, z (and roll, pitch, yaw) as red, green, blue, the usual axis colours.
AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")
VEHICLE_COLOUR = "#555555"
SIMULATOR_COLOUR = "#1f77b4"
LIMIT_COLOUR = "#d62728"

#: Platform pose coordinates, in the order of a pose vector (and of the ``platform_*`` columns).
POSE_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")

#: Largest actuator-length difference (m) between the rig's inverse kinematics and a run's lengths that
#: :func:`check_rig_matches` accepts: far above the rounding of lengths written to CSV or Parquet and the forward
#: kinematics' 1e-10 m, far below the millimetres by which the lengths of two rigs' poses differ.
RIG_MATCH_TOLERANCE_M = 1e-4

#: Largest use of a symmetric limit (peak |value| over the limit) at which :func:`actuator_panel` leaves the
#: limit lines out when asked to (``off_scale=True``): the plot's autoscale would fit the lines and flatten data
#: this far inside them to a line at 0 (a demo's 0.2 m/s² accelerations against a ±15 m/s² limit); the title
#: gives the limit instead.
OFF_SCALE_USE = 0.2


# ----------------------------------------------------------------------------- reading a run


def version_text() -> str:
    """``motionbase <version>``: the "report" row of a run's configuration table."""
    return f"motionbase {__version__}"


def read_json_object(path: Path) -> dict:
    """A JSON file that must hold an object.

    Raises
    ------
    DataError
        The file cannot be read or parsed, or does not hold an object (names the file).
    """
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DataError(f"{path}: cannot read: {err}") from None
    if not isinstance(data, dict):
        raise DataError(f"{path}: must hold a JSON object")
    return data


def read_summary(run_dir: str | Path) -> dict:
    """``run_dir/summary.json`` parsed, with one-line errors (:class:`~motionbase.errors.DataError`)."""
    path = Path(run_dir) / SUMMARY_FILE
    if not path.is_file():
        raise DataError(f"{run_dir}: no {SUMMARY_FILE}; not a motionbase run directory")
    return read_json_object(path)


def table_path(run_dir: Path, stem: str) -> Path | None:
    """``run_dir/<stem>.parquet``, else ``<stem>.csv``, else None."""
    for ext in ("parquet", "csv"):
        p = run_dir / f"{stem}.{ext}"
        if p.is_file():
            return p
    return None


def read_table(path: Path) -> pd.DataFrame:
    """A run's table (Parquet or CSV); :class:`~motionbase.errors.DataError` if unreadable."""
    try:
        return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except Exception as err:  # pyarrow and pandas raise many kinds; all mean "unreadable"
        raise DataError(f"{path}: cannot read: {err}") from None


def columns(frame: pd.DataFrame, names: list[str], where: Path) -> np.ndarray:
    """Columns as an (N, k) float array, naming the first missing or non-finite one."""
    for name in names:
        if name not in frame.columns:
            raise DataError(f"{where}: missing column {name!r}")
    a = frame[names].to_numpy(dtype=float)
    bad = ~np.isfinite(a)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise DataError(f"{where}: column {names[col]!r}: non-finite value at row {row}")
    return a


def need(summary: dict, key: str, kind: type, where: Path) -> Any:
    """``summary[key]``, which must be a ``kind``; DataError naming ``where/summary.json`` otherwise."""
    value = summary.get(key)
    if not isinstance(value, kind):
        raise DataError(f"{where}/{SUMMARY_FILE}: {key}: missing or not a {kind.__name__}")
    return value


def resolve_rig(rig: RigArgument, summary: dict, where: str) -> StewartRig:
    """The rig given, else the one the summary names (``"rig"``), loaded.

    Raises
    ------
    DataError
        No rig given and the summary names none.
    ConfigError
        The rig cannot be loaded.
    """
    if isinstance(rig, StewartRig):
        return rig
    name = rig if rig is not None else summary.get("rig")
    if not name:
        raise DataError(f"{where}/{SUMMARY_FILE}: rig: missing; pass the rig explicitly")
    try:
        return load_stewart_rig(name)
    except ConfigError as err:
        raise ConfigError(
            f"{where}: rig {name!r} of the run cannot be loaded ({err}); pass the rig explicitly"
        ) from None


def check_rig_matches(
    rig: StewartRig, t: np.ndarray, pose: np.ndarray, lengths: np.ndarray, tol: float = RIG_MATCH_TOLERANCE_M
) -> None:
    """Raise DataError unless the rig's inverse kinematics of the poses gives the run's lengths.

    Guards the 3D view against drawing a run on a rig it was not made with.
    """
    ik = inverse_kinematics(rig, pose).lengths
    err = np.abs(ik - lengths)
    worst = np.unravel_index(np.argmax(err), err.shape)
    if err[worst] > tol:
        raise DataError(
            f"rig {rig.name!r} does not match the run: actuator {worst[1] + 1} length differs by "
            f"{err[worst]:.4g} m at t = {t[worst[0]]:g} s; pass the rig the run was made with"
        )


def _figure_title(name: str) -> str:
    """``fig05_roll_open_loop_chirp.png`` → ``Fig. 5 · roll open loop chirp``."""
    stem = Path(name).stem
    head, _, rest = stem.partition("_")
    number = head[3:] if head.startswith("fig") else ""
    words = (rest if number.isdigit() or head == "fig" else stem).replace("_", " ")
    return f"Fig. {int(number)} · {words}" if number.isdigit() else words


def read_pictures(
    run_dir: Path, names: Iterable, captions: dict | None = None
) -> tuple[tuple[Picture, ...], list[str]]:
    """The run's PNG figures named in its summary, in order; and the names not found."""
    pictures, missing = [], []
    for name in names:
        path = run_dir / str(name)
        if not str(name).endswith(".png"):
            continue
        if not path.is_file():
            missing.append(str(name))
            continue
        try:
            data = path.read_bytes()
        except OSError as err:
            raise DataError(f"{path}: cannot read: {err.strerror}") from None
        pictures.append(Picture(_figure_title(name), data, caption=(captions or {}).get(str(name), str(name))))
    return tuple(pictures), missing


def md_note(path: Path) -> str:
    """The paragraph under the table of one of a run's Markdown tables (its notes), or ''."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return ""
    last = max((i for i, line in enumerate(lines) if line.startswith("|")), default=None)
    return "" if last is None else " ".join(line.strip() for line in lines[last + 1 :] if line.strip())


# ----------------------------------------------------------------------------- cells


def num(v: float | None, fmt: str = ".3g") -> str:
    """A number in ``fmt``; a dash for None."""
    return "–" if v is None else format(v, fmt)


def pct(v: float) -> Cell:
    """A percentage of a limit, tinted on the stroke-use scale (100 = the limit)."""
    return Cell(f"{v:.1f}", v / 100.0)


def short(v: object, limit: int = 200) -> str:
    """A value as text (JSON unless a string), cut to ``limit`` characters."""
    text = v if isinstance(v, str) else json.dumps(v)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _value_text(v: object) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, float):
        return format(v, ".6g")
    return short(v)


#: Unit of a summary field, by the suffix of its key (longest first): ``run_time_s`` is in s.
_UNIT_SUFFIXES = (
    ("_mm_s", "mm/s"),
    ("_m_s", "m/s"),
    ("_deg_s", "deg/s"),
    ("_pct", "%"),
    ("_hz", "Hz"),
    ("_ms", "ms"),
    ("_us", "µs"),
    ("_mm", "mm"),
    ("_deg", "deg"),
    ("_rad", "rad"),
    ("_s", "s"),
    ("_m", "m"),
)


def _label_and_unit(key: str) -> tuple[str, str]:
    """``"run_time_s"`` → ``("run time", "s")``; a key without a known unit suffix keeps its words."""
    for suffix, unit in _UNIT_SUFFIXES:
        if key.endswith(suffix) and len(key) > len(suffix):
            return key[: -len(suffix)].replace("_", " "), unit
    return key.replace("_", " "), ""


def _field_text(v: object, unit: str) -> str:
    """One summary value with its unit: numbers to 4 significant digits, lists comma-separated, yes/no."""
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return f"{v:.4g} {unit}".strip() if isinstance(v, float) else f"{v} {unit}".strip()
    if isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        return (", ".join(f"{x:.4g}" for x in v) + f" {unit}").strip()
    return short(v)


def field_rows(key: str, value: object, label: str | None = None, unit: str = "") -> list[tuple[str, str]]:
    """A summary field as key-value rows a reader can take in: human label, value with its unit.

    The unit comes from the key's suffix (``_s``, ``_hz``, ``_pct``, …) or,
    for the entries of a nested table, from the table's key; a nested table
    gives one row per entry, labelled ``"table: entry"``, never raw JSON.

    Examples
    --------
    >>> field_rows("run_time_s", {"flight model": 1.2345, "total": 5.0})
    [('run time: flight model', '1.234 s'), ('run time: total', '5 s')]
    >>> field_rows("demo", True), field_rows("rate_hz", 250)
    ([('demo', 'yes')], [('rate', '250 Hz')])
    """
    own_label, own_unit = _label_and_unit(key)
    if label is not None:
        own_label = f"{label}: {own_label}"
    own_unit = own_unit or unit
    if isinstance(value, dict) and value:
        rows: list[tuple[str, str]] = []
        for k, v in value.items():
            rows += field_rows(str(k), v, own_label, own_unit)
        return rows
    return [(own_label, _field_text(value, own_unit))]


def verdict(ok: bool | None, yes: str = "holds", no: str = "fails") -> Cell:
    """A check as a tinted cell: green ``yes``, red ``no``; None: not checked."""
    if ok is None:
        return Cell("not checked")
    return Cell(yes, 0.0) if ok else Cell(no, 1.5)


def flatten(data: dict, prefix: str = "") -> list[tuple[str, object]]:
    """Nested tables as ``(dotted.key, value)`` pairs."""
    out = []
    for k, v in data.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out += flatten(v, key + ".")
        else:
            out.append((key, v))
    return out


# ----------------------------------------------------------------------------- tables


def kv_table(title: str, pairs: Iterable[tuple[object, object]], note: str = "", collapsed: bool = False) -> Table:
    """A key-value table (no header); floats to 6 significant digits."""
    return Table(
        title,
        ("", ""),
        tuple((str(k), v if isinstance(v, Cell) else _value_text(v)) for k, v in pairs),
        note,
        collapsed,
    )


def _csv_cell(text: str) -> str | Cell:
    """A CSV field for a table: numbers to 3 decimals (as the run's .md tables), blanks as a dash."""
    if text == "":
        return "–"
    try:
        value = float(text)
    except ValueError:
        return Cell(text, wrap=True)
    return format(value, ".3f") if math.isfinite(value) else "–"


def csv_table(path: Path, title: str, note: str = "") -> Table:
    """One of a run's CSV tables as a report table (header row, then rows)."""
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise DataError(f"{path}: cannot read: {err}") from None
    if not rows:
        raise DataError(f"{path}: empty; expected a header row")
    return Table(title, tuple(rows[0]), tuple(tuple(_csv_cell(c) for c in r) for r in rows[1:]), note)


def rig_table(rig: StewartRig) -> Table:
    """A Stewart rig's geometry and limits as a key-value table."""
    lim = rig.limits

    def per(a, unit, scale=1.0, fmt=".4g"):
        a = np.asarray(a) * scale
        same = np.allclose(a, a[0], rtol=1e-9, atol=0.0)
        return f"{a[0]:{fmt}} {unit}" if same else ", ".join(f"{v:{fmt}}" for v in a) + f" {unit}"

    rows = [
        ("name", rig.name),
        ("description", rig.description or "–"),
        ("source", rig.source or "–"),
        ("neutral height", f"{rig.neutral_height:.4g} m"),
        ("base joint radius", per(np.linalg.norm(rig.base_joints, axis=1), "m")),
        ("platform joint radius", per(np.linalg.norm(rig.platform_joints, axis=1), "m")),
        ("neutral length", per(rig.neutral_lengths, "m")),
        ("length range", f"{per(lim.min_length, 'm')} … {per(lim.max_length, 'm')}"),
        ("max velocity", per(lim.max_velocity, "m/s")),
        ("max acceleration", per(lim.max_acceleration, "m/s²")),
        ("reference point (pilot's head) in {P}", "[" + ", ".join(f"{v:.3g}" for v in rig.reference_point) + "] m"),
        ("moving mass", f"{rig.platform.mass + rig.payload.mass:.4g} kg"),
    ]
    return Table("Rig", ("", ""), tuple(rows))


# ----------------------------------------------------------------------------- panels


def limit_text(lower: float | np.ndarray, upper: float | np.ndarray, unit: str = "") -> str:
    """Limits as a short text: ``±15 m/s²``, ``±12–15 m/s²`` (per actuator), else ``0.9 … 1.5 m``.

    Examples
    --------
    >>> limit_text(-15.0, 15.0, "m/s²"), limit_text([-1, -2], [1, 2], "m/s"), limit_text(0.9, 1.5, "m")
    ('±15 m/s²', '±1–2 m/s', '0.9 … 1.5 m')
    """
    lower, upper = np.atleast_1d(np.asarray(lower, dtype=float)), np.atleast_1d(np.asarray(upper, dtype=float))
    if np.allclose(-lower, upper, rtol=1e-12, atol=0.0):
        lo, hi = float(np.min(upper)), float(np.max(upper))
        text = f"±{lo:.3g}" if lo == hi else f"±{lo:.3g}–{hi:.3g}"
    else:
        text = f"{float(np.max(lower)):.3g} … {float(np.min(upper)):.3g}"
    return f"{text} {unit}".rstrip()


def actuator_panel(
    title: str,
    unit: str,
    values: np.ndarray,
    t_ends: np.ndarray,
    lower: float | np.ndarray,
    upper: float | np.ndarray,
    wide: bool = False,
    legend: bool = True,
    off_scale: bool = False,
) -> Panel:
    """Six actuator traces with their lower and upper limits (one pair when all actuators share them).

    With ``off_scale``, limits on both sides of 0 whose peak use (peak |value| over the nearer limit, per
    actuator) stays below :data:`OFF_SCALE_USE` are not drawn but named in the title, in the panel's unit
    (``"actuator accelerations · limit ±15, off scale"``), so that the plot's scale fits the data.
    """
    series = [
        Series(f"actuator {j + 1}", values[:, j], ACTUATOR_COLOURS[j], group=f"actuator {j + 1}") for j in range(6)
    ]
    lower, upper = np.broadcast_to(lower, (6,)), np.broadcast_to(upper, (6,))
    if off_scale and _peak_use(values, lower, upper) < OFF_SCALE_USE:
        # The limit in the panel's unit, which the page prints after the title: half-width titles must stay short.
        limit = limit_text(lower, upper, "")
        return Panel(f"{title} · limit {limit}, off scale", unit, tuple(series), wide, legend)
    if np.ptp(lower) == 0 and np.ptp(upper) == 0:
        for bound in (lower[0], upper[0]):
            series.append(Series("limit", np.array([bound, bound]), LIMIT_COLOUR, "dash", "limit", t_ends))
    else:
        for j in range(6):
            for bound in (lower[j], upper[j]):
                series.append(
                    Series(f"limit {j + 1}", np.array([bound, bound]), ACTUATOR_COLOURS[j], "dash", "limit", t_ends)
                )
    return Panel(title, unit, tuple(series), wide, legend)


def _peak_use(values: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Largest peak |value| over the nearer of limits on both sides of 0 (inf when a limit is not beyond 0)."""
    bound = np.minimum(-lower, upper)
    if values.size == 0:
        return 0.0
    if np.any(bound <= 0):
        return math.inf
    return float(np.max(np.max(np.abs(values), axis=0) / bound))


def pose_panels(pose: np.ndarray, what: str = "platform") -> list[Panel]:
    """Translation (mm, z down) and attitude (deg) of platform poses (N, 6), one panel each."""
    return [
        Panel(
            f"{what} translation (z down)",
            "mm",
            tuple(Series(a, 1000 * pose[:, i], AXIS_COLOURS[i]) for i, a in enumerate("xyz")),
        ),
        Panel(
            f"{what} attitude",
            "deg",
            tuple(
                Series(a, np.degrees(pose[:, 3 + i]), AXIS_COLOURS[i]) for i, a in enumerate(("roll", "pitch", "yaw"))
            ),
        ),
    ]
