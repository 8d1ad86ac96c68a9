"""The sweep engine: every variant one independent task on a Dask cluster, results streamed to disk.

:func:`run_sweep` draws the variants (:mod:`motionbase.sweep.draws`), reuses the ones an earlier run
in the same directory finished, submits the rest to a cluster from
:func:`motionbase.sweep.cluster.open_client` (a local one started and closed here, or a running
scheduler), and records each variant as its task finishes (:mod:`motionbase.sweep.store`).  A task
calls the kind's ``evaluate`` function itself, pickled by reference (module and name), so a worker
needs nothing but ``motionbase`` installed.  A variant that raises, or returns a metric that is not
finite, is a failed row with its error; the sweep goes on.  A worker lost mid-task has its tasks
rerun elsewhere by the scheduler (its ``allowed-failures``); a variant whose worker keeps dying
ends as a failed row (``KilledWorker``).

:func:`map_tasks` is the generic part for other callers (the tuner): a function over items on a
client, the results in item order.
"""

from __future__ import annotations

import asyncio
import math
import queue
import time
import uuid
from collections.abc import Callable, Iterable, Mapping, Sequence
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import pandas as pd

from motionbase.io import prepare_out_dir
from motionbase.presets.schema import Spec
from motionbase.sweep.cluster import default_workers, open_client
from motionbase.sweep.draws import Variant, variants
from motionbase.sweep.run_kind import Value
from motionbase.sweep.spec import SweepSpec
from motionbase.sweep.store import (
    SWEEP_KIND,
    TableWriter,
    check_out_dir,
    finished_rows,
    percentiles,
    table,
    variant_row,
    write_summary,
)

#: How often the engine wakes, with no task finishing, to rewrite the table and redraw the progress.
POLL_S = 0.25
#: Longest error text kept per failed variant.
MAX_ERROR_CHARS = 500


@dataclass(frozen=True)
class SweepProgress:
    """Where a running sweep stands (what a progress callback receives).

    Attributes
    ----------
    total : variants of the sweep.
    reused : variants taken from an earlier run.
    ok, failed : variants finished so far (``ok`` counts the reused ones).
    running : tasks running on the cluster now (pending tasks, at most one per worker thread).
    elapsed_s : seconds since the first task was submitted.
    """

    total: int
    reused: int
    ok: int
    failed: int
    running: int
    elapsed_s: float

    @property
    def done(self) -> int:
        """Variants finished, reused ones included."""
        return self.ok + self.failed

    @property
    def computed(self) -> int:
        """Variants computed by this run so far."""
        return self.done - self.reused

    @property
    def rate_per_s(self) -> float:
        """Variants computed per second so far."""
        return self.computed / self.elapsed_s if self.elapsed_s > 0 else 0.0


class SweepOutcome(NamedTuple):
    """A finished sweep: its table (as ``variants.parquet``) and its summary (as ``summary.json``).

    A named pair, so ``table, summary = run_sweep(...)`` works.
    """

    table: pd.DataFrame
    summary: dict[str, Any]


def error_line(err: BaseException) -> str:
    """``"ExceptionType: first line of the message"`` (at most :data:`MAX_ERROR_CHARS`).

    Examples
    --------
    >>> error_line(ValueError("bad value\\nmore detail"))
    'ValueError: bad value'
    >>> error_line(KeyError())
    'KeyError'
    """
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    text = f"{type(err).__name__}: {lines[0]}" if lines else type(err).__name__
    return text[:MAX_ERROR_CHARS]


def _worker_address() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):  # not inside a Dask worker (called in-process)
        return ""


def checked_metrics(out: object, metrics: Sequence[str]) -> dict[str, float]:
    """The ``metrics`` of one run's output as finite floats.

    Raises
    ------
    ValueError
        The output is not a mapping, lacks a metric, or a metric is not a finite number
        (``"diverged: e_p_mm is nan"``).
    """
    if not isinstance(out, Mapping):
        raise ValueError(f"evaluate returned {type(out).__name__}, not a mapping of metrics")
    values = {}
    for name in metrics:
        if name not in out:
            raise ValueError(f"missing metric {name}")
        try:
            x = float(out[name])
        except (TypeError, ValueError):
            raise ValueError(f"metric {name} is not a number: {out[name]!r}") from None
        if not math.isfinite(x):
            raise ValueError(f"diverged: {name} is {x}")
        values[name] = x
    return values


def evaluate_variant(
    evaluate: Callable[[Spec, dict[str, Value], int], Mapping[str, float]],
    settings: Spec,
    values: Mapping[str, Value],
    seed: int,
    metrics: Sequence[str],
) -> dict[str, Any]:
    """Run one variant (the task a worker runs) and return its result; never raises for the run's failure.

    Parameters
    ----------
    evaluate : the run kind's ``evaluate`` function.
    settings : the ``[base]`` settings.
    values : every parameter's value (the varied ones over the nominal ones).
    seed : the variant's own seed.
    metrics : the metrics to return, in order.

    Returns
    -------
    dict
        ``metrics`` (name → finite float; empty for a failure), ``status`` (``"ok"``/``"failed"``),
        ``error`` (one line; ``""`` if ok), ``worker`` (the Dask worker's address; ``""`` outside a
        worker) and ``wall_s``.
    """
    worker = _worker_address()
    started = time.perf_counter()
    try:
        result, error = checked_metrics(evaluate(settings, dict(values), int(seed)), metrics), ""
    except Exception as err:  # any failure of the run is a failed variant, not a failed sweep
        result, error = {}, error_line(err)
    return {
        "metrics": result,
        "status": "failed" if error else "ok",
        "error": error,
        "worker": worker,
        "wall_s": time.perf_counter() - started,
    }


def map_tasks(
    client: Any, fn: Callable[..., Any], items: Iterable[Any], *, common: Sequence[Any] = (), retries: int = 1
) -> list[Any]:
    """``fn(*common, item)`` for every item, each a task on ``client``'s cluster; the results in item order.

    ``common`` arguments are scattered to every worker once (not sent with each task).  ``fn`` must
    be picklable (a module-level function, or a ``functools.partial`` of one).  Signature-compatible
    with a ``map``: ``functools.partial(map_tasks, client)`` can be SciPy's ``workers=``.

    Raises
    ------
    Exception
        The first task's exception, re-raised (after ``retries`` reruns of that task).
    """
    items = list(items)
    if not items:
        return []
    shared = [client.scatter(c, broadcast=True, hash=False) for c in common]
    n = len(items)
    futures = client.map(fn, *([s] * n for s in shared), items, pure=False, retries=retries)
    try:
        return list(client.gather(futures))
    finally:
        client.cancel(futures)


def _cluster_label(scheduler: str | None, workers: int | None) -> str:
    if scheduler is not None:
        return scheduler
    n = default_workers() if workers is None else workers
    return f"local {n} worker{'s' if n != 1 else ''}"


def _summary(
    spec: SweepSpec,
    df: pd.DataFrame,
    *,
    kind: str,
    status: str,
    reused: int,
    cluster: str,
    workers: Sequence[str],
) -> dict[str, Any]:
    ok = int((df["status"] == "ok").sum())
    failed = int((df["status"] == "failed").sum())
    computed = ok + failed - reused
    return {
        "kind": kind,
        "status": status,
        "run_kind": spec.kind.name,
        "description": spec.describe(),
        "spec": spec.to_dict(),
        "variants": spec.n_variants,
        "ok": ok,
        "failed": failed,
        "reused": reused,
        "computed": computed,
        "missing": spec.n_variants - ok - failed,
        "scheduler": cluster,
        "workers": sorted(workers),
        "metrics": list(spec.kind.metrics),
        "varied": list(spec.varied),
        "percentiles": percentiles(df, spec),
    }


#: What a progress callback is called with: ``progress(done, total, state)``, ``done`` counting reused
#: variants, ``state`` the whole :class:`SweepProgress`.
ProgressCallback = Callable[[int, int, SweepProgress], None]


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: ProgressCallback | None = None,
    kind: str = SWEEP_KIND,
    flush_interval_s: float = 1.0,
    retries: int = 1,
) -> SweepOutcome:
    """Evaluate every variant of ``spec`` on a Dask cluster; write ``out_dir/variants.parquet`` and ``summary.json``.

    Parameters
    ----------
    spec : the sweep.
    out_dir : its directory; an earlier run's finished variants there are reused.
    scheduler : a running scheduler's address (``tcp://HOST:PORT``); ``None`` starts a local cluster
        (closed before this returns).
    workers : worker processes of the local cluster (default: the CPUs); not with ``scheduler``.
    progress : called as ``progress(done, total, state)`` (:data:`ProgressCallback`) as variants
        finish and a few times a second.
    kind : ``summary.json``'s ``"kind"``: ``"sweep"``, or the kind of the run an experiment builds on
        the sweep (it writes its own ``summary.json`` after; a rerun accepts that kind).
    flush_interval_s : least time between two rewrites of ``variants.parquet``.
    retries : reruns of a task whose worker raised outside the run itself (the run's own errors
        are failed variants, never retried; a lost worker's tasks are rerun by the scheduler).

    Returns
    -------
    SweepOutcome
        ``(table, summary)``: the table as written, and the summary as written (``"kind"``,
        ``"status"``, ``"spec"``, ``"variants"``, ``"ok"``, ``"failed"``, ``"reused"``, ``"computed"``,
        ``"wall_s"`` (all of it), ``"cluster_start_s"``, ``"compute_s"`` (from the cluster's start),
        ``"variants_per_s"`` (computed variants per second of ``compute_s``), ``"scheduler"`` (its
        address, or ``"local N workers"``), ``"workers"`` (the addresses that ran tasks),
        ``"percentiles"`` per grid point).

    Raises
    ------
    ConfigError
        ``out_dir`` holds another kind of run or cannot be written, bad ``scheduler``/``workers``,
        or the scheduler does not answer.
    DataError
        An earlier ``variants.parquet`` there cannot be read.
    """
    out = prepare_out_dir(out_dir)
    check_out_dir(out, kind)
    everything = variants(spec)
    old = finished_rows(out, spec, everything)
    todo = [v for v in everything if v.key not in old]
    writer = TableWriter(out, spec, [old[v.key] for v in everything if v.key in old], flush_interval_s)
    label = _cluster_label(scheduler, workers)
    started = time.perf_counter()
    ran_on: set[str] = set()
    clock = {"compute_from": started}

    def summary(status: str) -> dict[str, Any]:
        df = writer.flush()
        now = time.perf_counter()
        s = _summary(spec, df, kind=kind, status=status, reused=len(old), cluster=label, workers=sorted(ran_on))
        s.update(wall_s=now - started, cluster_start_s=clock["compute_from"] - started)
        compute_s = now - clock["compute_from"]
        s.update(compute_s=compute_s, variants_per_s=s["computed"] / compute_s if s["computed"] else None)
        write_summary(out, s)
        return s

    with ExitStack() as stack:
        client = stack.enter_context(open_client(scheduler, workers)) if todo else None
        clock["compute_from"] = time.perf_counter()
        summary("running")
        try:
            if client is not None:
                _compute(client, spec, todo, writer, ran_on, progress, len(old), retries)
        except BaseException:  # Ctrl-C, a lost scheduler: keep what finished, say so
            summary("interrupted")
            raise
        final = summary("complete")
    if progress is not None and client is None:
        n = spec.n_variants
        progress(n, n, SweepProgress(n, len(old), len(old), 0, 0, 0.0))
    return SweepOutcome(table(writer.rows, spec), final)


def _compute(
    client: Any,
    spec: SweepSpec,
    todo: list[Variant],
    writer: TableWriter,
    ran_on: set[str],
    progress: ProgressCallback | None,
    reused: int,
    retries: int,
) -> None:
    """Submit ``todo`` and record each variant as its task finishes."""
    kind, metrics = spec.kind, tuple(spec.kind.metrics)
    n = len(todo)
    token = uuid.uuid4().hex[:8]
    finished: queue.SimpleQueue = queue.SimpleQueue()
    futures = client.map(
        evaluate_variant,
        [kind.evaluate] * n,
        [spec.settings] * n,
        [kind.values(v.values) for v in todo],
        [v.seed for v in todo],
        [metrics] * n,
        key=[f"sweep-{token}-variant-{v.index}" for v in todo],
        retries=retries,
        pure=False,
    )
    by_key = {f.key: (f, v) for f, v in zip(futures, todo)}
    for f in futures:
        f.add_done_callback(finished.put)
    del futures
    started = time.perf_counter()
    ok, failed = reused, 0
    threads, threads_at = 0, -math.inf
    try:
        while by_key:
            try:
                batch = [finished.get(timeout=POLL_S)]
                while not finished.empty():
                    batch.append(finished.get_nowait())
            except queue.Empty:
                batch = []
            for f in batch:
                entry = by_key.pop(f.key, None)
                if entry is None:
                    continue
                result = _result(f)
                ran_on.update([result["worker"]] if result["worker"] else [])
                writer.add(variant_row(entry[1], result, metrics))
                ok, failed = (ok + 1, failed) if result["status"] == "ok" else (ok, failed + 1)
            writer.poll()
            if progress is not None:
                if time.monotonic() - threads_at > 1.0:
                    threads, threads_at = _threads(client), time.monotonic()
                elapsed = time.perf_counter() - started
                state = SweepProgress(spec.n_variants, reused, ok, failed, min(len(by_key), threads), elapsed)
                progress(state.done, state.total, state)
    finally:
        if by_key:
            client.cancel([f for f, _ in by_key.values()])


def _result(future: Any) -> dict[str, Any]:
    """A finished task's result, or a failed result naming what went wrong with the task itself."""
    try:
        return future.result()
    except (Exception, asyncio.CancelledError) as err:  # KilledWorker, a cancelled task, an unpicklable result
        return {"metrics": {}, "status": "failed", "error": error_line(err), "worker": "", "wall_s": math.nan}


def _threads(client: Any) -> int:
    try:
        return int(sum(client.nthreads().values()))
    except Exception:  # the scheduler is busy or going away: the count is only for the progress line
        return 0


__all__ = [
    "ProgressCallback",
    "SweepOutcome",
    "SweepProgress",
    "checked_metrics",
    "error_line",
    "evaluate_variant",
    "map_tasks",
    "run_sweep",
]
