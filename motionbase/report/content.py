"""What a report shows, independent of the run it came from, and the registry of run kinds.

A report is built in two steps: a run kind's *loader* reads a run directory
into a :class:`ReportContent` (panels of time series, tables, static figures,
the rig and its poses for the 3D view), then :mod:`motionbase.report.render`
turns any content into one HTML page.

Run kinds
---------
Each module that writes a kind of run declares, next to that code, how to read
it back: it calls :func:`register_run_kind` at import time with the kind's
name (the ``"kind"`` of its ``summary.json``) and its loader, and optionally a
``detect`` predicate that recognises its runs from their files (older runs
whose summary has no ``"kind"``, or runs with no ``summary.json`` at all, such
as drive logs).  :data:`RUN_KINDS` holds them in registration order;
:mod:`motionbase.report.build` imports the producers of the built-in kinds so
that the registry is full before it looks a kind up.

This module is a foundation of the report package: it imports only the
standard library, NumPy and :mod:`motionbase.errors`, so that producers in any
layer can import it without importing the rest of the report.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Union

import numpy as np

if TYPE_CHECKING:  # for annotations only: the rig descriptions are not a dependency of the content model
    from motionbase.platform.rig import StewartRig

__all__ = [
    "RUN_KINDS",
    "Cell",
    "Panel",
    "Picture",
    "ReportContent",
    "RigArgument",
    "RigMotion",
    "RotaryMotion",
    "RunKind",
    "VehicleAttitude",
    "Series",
    "Shading",
    "Table",
    "register_run_kind",
]


# ----------------------------------------------------------------------------- content model


@dataclass(frozen=True, eq=False)
class Series:
    """One line of a time-series panel (values in the panel's unit)."""

    name: str
    y: np.ndarray
    color: str | None = None
    dash: str | None = None  # plotly dash style: "dash", "dot"; None = solid
    group: str | None = None  # series of a panel sharing a group share one legend entry (e.g. both limits)
    t: np.ndarray | None = None  # own time base (e.g. a limit line); default the run's


@dataclass(frozen=True, eq=False)
class Shading:
    """Time intervals shaded across the whole height of a panel, with one legend entry for all of them.

    ``intervals`` are ``(t0, t1)`` pairs in s, ``t0 < t1``; ``color`` is any
    CSS colour, translucent so that the lines stay visible.  A shading with no
    intervals still gets its legend entry (its ``name`` can say so, e.g. "no
    false cue").
    """

    name: str
    intervals: tuple[tuple[float, float], ...]
    color: str = "rgba(214, 39, 40, 0.18)"


@dataclass(frozen=True, eq=False)
class Panel:
    """One subplot of the linked time-series figure."""

    title: str
    unit: str
    series: tuple[Series, ...]
    wide: bool = False  # spans both columns
    legend: bool = True  # a legend of its own, under the title
    shaded: tuple[Shading, ...] = ()  # intervals shaded behind the lines (e.g. false cues)


@dataclass(frozen=True)
class Cell:
    """A table cell; ``use`` (a fraction, 1 = limit) tints it on the stroke-use scale; ``wrap``: prose, wrapped."""

    text: str
    use: float | None = None
    wrap: bool = False


@dataclass(frozen=True)
class Table:
    """A titled table; a header of empty strings makes it a key-value list."""

    title: str
    header: tuple[str, ...]
    rows: tuple[tuple, ...]  # cells: str, number or Cell
    note: str = ""
    collapsed: bool = False


@dataclass(frozen=True, eq=False)
class Picture:
    """A static figure (an experiment's PNG), embedded in the page as a data URI."""

    title: str
    data: bytes
    mime: str = "image/png"
    caption: str = ""


@dataclass(frozen=True, eq=False)
class RigMotion:
    """What the 3D view draws: a Stewart rig at poses ``pose`` (N, 6) over ``t`` (N,).

    ``t`` need not be the report's time base (a drive log's poses are solved on a subset of its samples).
    """

    rig: StewartRig
    t: np.ndarray
    pose: np.ndarray


@dataclass(frozen=True, eq=False)
class RotaryMotion:
    """What the 3D view draws for paper 001's 3-DOF rotary rig: its angles over time.

    ``angles`` (N, 3) are roll, pitch, yaw in rad over ``t`` (N,) (the rig's
    measured angles); ``reference`` (N, 3), when given, is drawn as a ghost;
    ``angle_min``/``angle_max`` (3,) are the rig's travel limits (rad);
    ``segments`` names consecutive parts of the time line (``(t0, name)``
    pairs, e.g. one per manoeuvre), shown beside the time.
    """

    t: np.ndarray
    angles: np.ndarray
    angle_min: np.ndarray
    angle_max: np.ndarray
    reference: np.ndarray | None = None
    segments: tuple[tuple[float, str], ...] = ()


@dataclass(frozen=True, eq=False)
class VehicleAttitude:
    """The vehicle's attitude, drawn beside the rig on the same time cursor: roll, pitch, yaw (rad) over ``t``."""

    t: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray


@dataclass(frozen=True, eq=False)
class ReportContent:
    """Everything a report shows, independent of the kind of run it came from."""

    kind: str
    title: str
    t: np.ndarray  # time base of the panels' series (may be empty when there are no panels)
    motion: RigMotion | RotaryMotion | None
    panels: tuple[Panel, ...]
    tables: tuple[Table, ...]
    config: tuple[Table, ...]
    headline: tuple[tuple[str, str, str], ...] = ()  # (label, value, "ok" | "bad" | "")
    source_dir: str = ""
    figures: tuple[Picture, ...] = ()
    attitude: VehicleAttitude | None = None  # the vehicle's attitude beside the rig (an attitude indicator)


# ----------------------------------------------------------------------------- run kinds


#: What a loader is given as the run's rig: a rig, a preset name or TOML path, or None (the one the run names).
RigArgument = Union["StewartRig", str, Path, None]


@dataclass(frozen=True)
class RunKind:
    """How to read one kind of run directory back as report content.

    Attributes
    ----------
    name : the kind, as written in the run's ``summary.json`` (``"kind"``).
    load : ``load(run_dir, rig) -> ReportContent``; raises
        :class:`~motionbase.errors.DataError` naming the file at fault.
    detect : optional ``detect(run_dir, summary) -> bool``: whether a run whose
        summary has no ``"kind"`` is of this kind; ``summary`` is None when the
        directory has no ``summary.json``.  May raise
        :class:`~motionbase.errors.DataError` when the files are ambiguous.
    found_by : for a kind detected without ``summary.json``, what the directory
        must hold, for the error message when nothing is found (e.g. ``"drive
        log (drive.csv, …)"``).
    """

    name: str
    load: Callable[[Path, RigArgument], ReportContent]
    detect: Callable[[Path, dict | None], bool] | None = None
    found_by: str = ""


#: Run kind name → :class:`RunKind`, in registration order (also the order of detection).
RUN_KINDS: dict[str, RunKind] = {}


def register_run_kind(
    name: str,
    load: Callable[[Path, RigArgument], ReportContent],
    *,
    detect: Callable[[Path, dict | None], bool] | None = None,
    found_by: str = "",
) -> RunKind:
    """Declare the loader of run kind ``name`` (called by the module that writes such runs, at import).

    Registering the same loader again (a module imported twice) is allowed;
    another loader for a taken name is a programming error.

    Parameters
    ----------
    name : the kind, as in ``summary.json``.
    load : ``load(run_dir, rig) -> ReportContent``.
    detect : optional predicate for runs without a ``"kind"`` (:class:`RunKind`).
    found_by : what a directory without ``summary.json`` must hold (:class:`RunKind`).

    Returns
    -------
    RunKind
        The registered kind.

    Raises
    ------
    ValueError
        ``name`` is taken by a different loader.

    Examples
    --------
    >>> def load(run_dir, rig):
    ...     return ReportContent("example", "example", np.zeros(0), None, (), (), ())
    >>> register_run_kind("example", load).name
    'example'
    >>> RUN_KINDS.pop("example").load is load
    True
    """
    kind = RunKind(name, load, detect, found_by)
    old = RUN_KINDS.get(name)
    if old is not None and _qualified(old.load) != _qualified(load):
        raise ValueError(f"run kind {name!r} is already registered by {_qualified(old.load)}")
    RUN_KINDS[name] = kind
    return kind


def _qualified(fn: Callable) -> str:
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"
