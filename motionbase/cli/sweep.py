"""``motionbase sweep``: a base run under many parameter variations, on a Dask cluster (registered on :data:`app`)."""

from __future__ import annotations

import logging
import sys
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console

from motionbase.cli.app import _check_out_dir, _user_errors, app, console

# The library names the scheduler's address `scheduler` (motionbase.sweep.cluster); the option is --scheduler.


class _SweepBar:
    """The sweep's progress line on stderr: done/total as a bar, then ok / failed / running and variants/s.

    As :class:`motionbase.cli.app._Progress`: silent off a terminal, transient; called as the
    engine's ``progress(done, total, state)``.
    """

    def __init__(self, title: str):
        self.title = title
        self.enabled = sys.stderr.isatty()
        self.progress = None

    def __enter__(self) -> _SweepBar:
        if self.enabled:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self.progress = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[detail]}"),
                TimeElapsedColumn(),
                console=Console(stderr=True),
                transient=True,
            )
            self.progress.__enter__()
            self.task = self.progress.add_task(self.title, total=None, detail="starting the cluster")
        return self

    def __call__(self, done: int, total: int, state: object) -> None:
        if self.progress is None:
            return
        failed = getattr(state, "failed", 0)
        running = getattr(state, "running", 0)
        rate = getattr(state, "rate_per_s", 0.0)
        reused = getattr(state, "reused", 0)
        detail = f"ok {done - failed}  failed {failed}  running {running}  {rate:.1f} variants/s"
        if reused:
            detail += f"  ({reused} reused)"
        self.progress.update(self.task, total=total, completed=done, detail=detail)

    def __exit__(self, *exc: object) -> bool:
        if self.progress is not None:
            self.progress.__exit__(*exc)
        return False


@app.command("sweep")
@_user_errors
def sweep_command(
    spec: Annotated[str, typer.Argument(help="The sweep's spec file (TOML): its base run, grid and distributions.")],
    out: Annotated[
        str, typer.Option("--out", help="Output directory (a rerun there reuses the finished variants).")
    ] = "motionbase-sweep",
    scheduler: Annotated[
        Optional[str],
        typer.Option("--scheduler", help="A running Dask scheduler, tcp://HOST:PORT (default: a local cluster)."),
    ] = None,
    workers: Annotated[
        Optional[int],
        typer.Option("--workers", help="Worker processes of the local cluster (default: the CPU count)."),
    ] = None,
) -> None:
    """Run a sweep: every variant of a base run (a grid, Monte-Carlo draws from the spec's seed) as an
    independent task on Dask. Writes variants.parquet (as variants finish) and summary.json; a rerun
    with the same --out computes only the variants not yet finished."""
    from motionbase.sweep.cluster import check_cluster_arguments
    from motionbase.sweep.engine import run_sweep
    from motionbase.sweep.spec import load_sweep_spec
    from motionbase.sweep.store import VARIANTS_FILE

    check_cluster_arguments(scheduler, workers)
    sweep = load_sweep_spec(spec)
    _check_out_dir(out)
    console.print(sweep.describe(), highlight=False, soft_wrap=True)
    started = time.perf_counter()
    with _SweepBar("sweep") as bar, _quiet_cluster():
        _, summary = run_sweep(sweep, out, scheduler=scheduler, workers=workers, progress=bar)
    _print_sweep_summary(summary, Path(out), VARIANTS_FILE, time.perf_counter() - started)


@contextmanager
def _quiet_cluster() -> Iterator[None]:
    """Keep Dask's housekeeping chatter (a busy default HTTP port, a slow worker shutdown) off the terminal.

    The log level stays raised for the rest of the process: a local cluster's last workers may be
    stopped by a finaliser after the command has returned.
    """
    logging.getLogger("distributed").setLevel(logging.ERROR)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Port .* is already in use", category=UserWarning)
        yield


def _print_sweep_summary(summary: dict, out: Path, variants_file: str, elapsed: float) -> None:
    rate = summary.get("variants_per_s")
    rate_text = f", {rate:.1f} variants/s" if rate else ""
    console.print(
        f"{summary['variants']} variants: {summary['ok']} ok, {summary['failed']} failed; "
        f"{summary['reused']} reused, {summary['computed']} computed on {summary['scheduler']} "
        f"({len(summary['workers'])} worker(s) ran tasks){rate_text}; {elapsed:.1f} s",
        highlight=False,
        soft_wrap=True,
    )
    if summary["failed"]:
        console.print(
            f"failed variants: the rows of status 'failed' in {out / variants_file}, with their error",
            highlight=False,
            soft_wrap=True,
        )
    console.print(f"wrote {out / variants_file} and {out / 'summary.json'}", highlight=False, soft_wrap=True)
