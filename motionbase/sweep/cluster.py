"""Where a sweep's tasks run: a Dask cluster, local by default or any scheduler by address.

:func:`open_client` is the one place a Dask client is made: every command that evaluates
independent runs (``motionbase sweep``, ``experiment hydraulic-montecarlo``, ``tune``) goes through it.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager

from motionbase.errors import ConfigError

#: Environment of local worker processes: one thread each for NumPy's BLAS and numba, since the
#: parallelism is across workers (two workers with two BLAS threads each would fight for 2 cores).
WORKER_ENV = {name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")}


def default_workers() -> int:
    """Worker processes of a local cluster sized to the machine: the CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def check_scheduler_address(address: str) -> str:
    """``address`` if it looks like a Dask scheduler address (``tcp://HOST:PORT`` and friends).

    Raises
    ------
    ConfigError
        It has no protocol or no port.
    """
    text = str(address).strip()
    protocol, sep, rest = text.partition("://")
    host, colon, port = rest.rpartition(":")
    if not sep or protocol not in ("tcp", "tls", "inproc", "ws", "wss", "ucx") or not colon or not port.isdigit():
        raise ConfigError(f"scheduler: must be an address like tcp://HOST:PORT, got {address!r}")
    return text


def check_cluster_arguments(scheduler: str | None, workers: int | None) -> None:
    """Check :func:`open_client`'s arguments before a long run starts.

    Raises
    ------
    ConfigError
        ``workers`` is not a whole number ≥ 1 or is given with ``scheduler``, or ``scheduler`` is no address.
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ConfigError(f"workers: must be a whole number ≥ 1, got {workers!r}")
    if scheduler is not None:
        if workers is not None:
            raise ConfigError("workers: sizes the local cluster; a remote scheduler's workers are its own")
        check_scheduler_address(scheduler)


@contextmanager
def open_client(scheduler: str | None = None, workers: int | None = None, *, timeout_s: float = 10.0) -> Iterator:
    """A ``distributed.Client``: to ``scheduler`` if given, else to a local cluster started (and closed) here.

    Parameters
    ----------
    scheduler : address of a running scheduler (``tcp://HOST:PORT``); ``None`` starts a local cluster.
    workers : worker processes of the local cluster (default :func:`default_workers`), one thread
        each, on 127.0.0.1 with no dashboard; not allowed with ``scheduler``.
    timeout_s : how long to wait for the scheduler to answer.

    Raises
    ------
    ConfigError
        ``workers`` is not a positive whole number, is given with ``scheduler``, or the scheduler
        does not answer within ``timeout_s``.
    """
    from distributed import Client, LocalCluster

    check_cluster_arguments(scheduler, workers)
    if scheduler is not None:
        address = check_scheduler_address(scheduler)
        try:
            client = Client(address, timeout=timeout_s)
        except (OSError, TimeoutError) as err:
            raise ConfigError(f"scheduler: no Dask scheduler answers at {address} ({type(err).__name__})") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = default_workers() if workers is None else workers
    with (
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=logging.ERROR,  # not "worker process still alive, killing" at every close
            env=dict(WORKER_ENV),
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


__all__ = ["WORKER_ENV", "check_cluster_arguments", "check_scheduler_address", "default_workers", "open_client"]
