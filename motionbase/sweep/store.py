"""A sweep's results on disk: ``variants.parquet`` rewritten as variants finish, ``summary.json`` last.

The table is held in memory and the whole file rewritten atomically (:func:`motionbase.io.write_atomic`)
at most every ``flush_interval_s`` and at the end, so that a process killed at any moment leaves the
last complete table, never a torn one.  One row per variant:

========================  ==========================================================================
column                    meaning
========================  ==========================================================================
``variant``               index ``v = grid_point * samples + sample``
``grid_point``            the grid point (0 without a grid)
``sample``                the Monte-Carlo sample (0 without a ``[montecarlo]`` table)
``seed``                  the variant's own seed
``key``                   SHA-256 of what the result depends on (:mod:`motionbase.sweep.draws`)
one per varied parameter  its value (a number, or the choice of a categorical parameter)
one per metric            its value (NaN for a failed variant)
``status``                ``"ok"`` or ``"failed"``
``error``                 one line, ``"ExceptionType: message"`` (``""`` if ok)
``worker``                the Dask worker's address that ran it
``wall_s``                the run's wall time on the worker
========================  ==========================================================================

A rerun with the same ``out_dir`` reuses the rows with status ``ok`` whose key is one of this
spec's variants and whose metrics are all there; failed ones are computed again (a failure may have
been a lost machine).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from motionbase.errors import ConfigError, DataError
from motionbase.io import SUMMARY_FILE, write_atomic, write_json
from motionbase.sweep.draws import Variant
from motionbase.sweep.spec import SweepSpec

#: The table of a sweep's variants.
VARIANTS_FILE = "variants.parquet"
#: ``summary.json``'s ``"kind"`` for a sweep.
SWEEP_KIND = "sweep"
#: Columns before the parameters, and after the metrics.
LEADING_COLUMNS = ("variant", "grid_point", "sample", "seed", "key")
TRAILING_COLUMNS = ("status", "error", "worker", "wall_s")
#: The percentiles of every metric summary.json reports per grid point.
PERCENTILES = (50, 90, 99)


def columns(spec: SweepSpec) -> list[str]:
    """The columns of ``spec``'s table, in order.

    Raises
    ------
    ConfigError
        A parameter or metric of the kind has the name of a fixed column.
    """
    cols = [*LEADING_COLUMNS, *spec.varied, *spec.kind.metrics, *TRAILING_COLUMNS]
    seen = set()
    for c in cols:
        if c in seen:
            raise ConfigError(f"kind: {spec.kind.name} runs name a parameter or metric {c!r}, a column of the table")
        seen.add(c)
    return cols


def variant_row(variant: Variant, result: Mapping[str, Any], metrics: Iterable[str]) -> dict[str, Any]:
    """A table row: the variant's identity and values, and one run's ``result``.

    ``result`` holds ``metrics`` (name → float), ``status``, ``error``, ``worker`` and ``wall_s``
    (what :func:`motionbase.sweep.engine.evaluate_variant` returns); a missing metric is NaN.
    """
    values = result.get("metrics", {})
    row: dict[str, Any] = {
        "variant": variant.index,
        "grid_point": variant.grid_point,
        "sample": variant.sample,
        "seed": variant.seed,
        "key": variant.key,
        **variant.values,
    }
    for name in metrics:
        row[name] = float(values.get(name, math.nan))
    row.update(
        status=result["status"], error=result.get("error", ""), worker=result.get("worker", ""), wall_s=result["wall_s"]
    )
    return row


def table(rows: Iterable[Mapping[str, Any]], spec: SweepSpec) -> pd.DataFrame:
    """The rows as the table's DataFrame: fixed column order and dtypes, sorted by variant."""
    cols = columns(spec)
    df = pd.DataFrame(list(rows), columns=cols)
    df = df.sort_values("variant", kind="stable").reset_index(drop=True)
    for c in ("variant", "grid_point", "sample", "seed"):
        df[c] = df[c].astype(np.int64)
    for c in (*spec.kind.metrics, "wall_s"):
        df[c] = df[c].astype(np.float64)
    for name in spec.varied:
        p = spec.kind.parameters[name]
        df[name] = df[name].astype(object if p.categorical else np.float64)
    for c in ("key", "status", "error", "worker"):
        df[c] = df[c].astype(object)
    return df


def write_table(df: pd.DataFrame, out_dir: str | Path) -> Path:
    """Write ``df`` as ``out_dir/variants.parquet``, atomically."""
    return write_atomic(Path(out_dir) / VARIANTS_FILE, lambda tmp: df.to_parquet(tmp, index=False), parameter="out_dir")


def check_out_dir(out_dir: str | Path, kind: str = SWEEP_KIND) -> None:
    """Refuse an output directory that holds another kind of run.

    Raises
    ------
    ConfigError
        Its ``summary.json`` names a kind other than ``kind``.
    DataError
        Its ``summary.json`` is not JSON.
    """
    path = Path(out_dir) / SUMMARY_FILE
    if not path.is_file():
        return
    try:
        found = json.loads(path.read_text(encoding="utf-8")).get("kind")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError) as err:
        raise DataError(f"{path}: not a run's summary ({type(err).__name__}); give another out_dir") from None
    if found != kind:
        what = "a sweep" if kind == SWEEP_KIND else f"a {kind!r} run"
        raise ConfigError(f"out_dir: {out_dir} holds a {found!r} run, not {what}; give another directory")


def finished_rows(out_dir: str | Path, spec: SweepSpec, wanted: Iterable[Variant]) -> dict[str, dict[str, Any]]:
    """The rows of an earlier run in ``out_dir`` that this sweep can reuse, by key.

    A row is reused if its status is ``ok``, its key is one of ``wanted``'s and every metric of the
    kind is there and finite; it is re-labelled with the variant it now is (index, values).

    Raises
    ------
    DataError
        ``variants.parquet`` cannot be read or has no ``key``/``status`` column.
    """
    path = Path(out_dir) / VARIANTS_FILE
    if not path.is_file():
        return {}
    try:
        old = pd.read_parquet(path)
    except Exception as err:  # pyarrow raises its own types for a file that is not Parquet
        raise DataError(f"{path}: cannot read ({type(err).__name__}); remove it to start afresh") from None
    for c in ("key", "status"):
        if c not in old.columns:
            raise DataError(f"{path}: not a sweep's table (no column {c!r}); remove it to start afresh")
    metrics = list(spec.kind.metrics)
    if any(m not in old.columns for m in metrics):
        return {}
    by_key = {v.key: v for v in wanted}
    ok = old[(old["status"] == "ok") & old["key"].isin(by_key.keys())]
    ok = ok[np.isfinite(ok[metrics].to_numpy(dtype=float)).all(axis=1)] if len(ok) else ok
    out = {}
    for rec in ok.to_dict("records"):
        result = {
            "metrics": {m: rec[m] for m in metrics},
            "status": "ok",
            "error": "",
            "worker": str(rec.get("worker", "")),
            "wall_s": float(rec.get("wall_s", math.nan)),
        }
        out[rec["key"]] = variant_row(by_key[rec["key"]], result, metrics)
    return out


class TableWriter:
    """The table of a running sweep: rows added as variants finish, the file rewritten now and then.

    Parameters
    ----------
    out_dir : the sweep's directory.
    spec : the sweep.
    rows : rows already known (reused from an earlier run).
    flush_interval_s : least time between two rewrites of the file (:meth:`add` and :meth:`poll`).
    """

    def __init__(
        self,
        out_dir: str | Path,
        spec: SweepSpec,
        rows: Iterable[Mapping[str, Any]] = (),
        flush_interval_s: float = 1.0,
    ):
        self.out_dir = Path(out_dir)
        self.spec = spec
        self.rows: list[Mapping[str, Any]] = list(rows)
        self.flush_interval_s = flush_interval_s
        self._written = len(self.rows)
        self._last = -math.inf

    def add(self, row: Mapping[str, Any]) -> None:
        """Record one finished variant; rewrite the file if the last rewrite is old enough."""
        self.rows.append(row)
        self.poll()

    def poll(self) -> None:
        """Rewrite the file if rows were added since the last rewrite and it is old enough."""
        if len(self.rows) != self._written and time.monotonic() - self._last >= self.flush_interval_s:
            self.flush()

    def flush(self) -> pd.DataFrame:
        """Rewrite the file now; return the table."""
        df = table(self.rows, self.spec)
        write_table(df, self.out_dir)
        self._written = len(self.rows)
        self._last = time.monotonic()
        return df


def percentiles(df: pd.DataFrame, spec: SweepSpec) -> list[dict[str, Any]]:
    """Per grid point: its values, its ok/failed counts and each metric's p50/p90/p99 over its ok variants."""
    from motionbase.sweep.draws import grid_points

    out = []
    for g, point in enumerate(grid_points(spec.grid)):
        rows = df[df["grid_point"] == g]
        ok = rows[rows["status"] == "ok"]
        stats: dict[str, Any] = {}
        for m in spec.kind.metrics:
            x = ok[m].to_numpy(dtype=float)
            stats[m] = {f"p{q}": (float(np.percentile(x, q)) if x.size else None) for q in PERCENTILES}
        out.append(
            {
                "grid_point": g,
                "values": dict(point),
                "ok": int(len(ok)),
                "failed": int(len(rows) - len(ok)),
                "metrics": stats,
            }
        )
    return out


def write_summary(out_dir: str | Path, summary: Mapping[str, Any]) -> Path:
    """Write ``summary.json`` (atomically)."""
    return write_json(Path(out_dir) / SUMMARY_FILE, dict(summary), parameter="out_dir")


__all__ = [
    "LEADING_COLUMNS",
    "PERCENTILES",
    "SWEEP_KIND",
    "TRAILING_COLUMNS",
    "VARIANTS_FILE",
    "TableWriter",
    "check_out_dir",
    "columns",
    "finished_rows",
    "percentiles",
    "table",
    "variant_row",
    "write_summary",
    "write_table",
]
