"""Where the per-drive work runs: in this process, a local spawn pool, or a dask cluster.

The engine hands an executor a function and the drive jobs; the executor yields each job with
its outcome (the function's result, or the exception that ended it) as jobs finish. Nothing in
the processors knows which executor runs them; `make_executor` is the one place that chooses.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from typing import Any, Final, Protocol

DASK_RETRIES: Final = 2  # a task that raises is re-run this many times
DASK_ALLOWED_FAILURES: Final = 3  # a task whose worker dies is re-run on another this often
LOCALHOST: Final = "127.0.0.1"


class Executor(Protocol):
    def map_unordered(self, fn: Callable[[Any], Any],
                      jobs: list[Any]) -> Iterator[tuple[Any, Any | BaseException]]: ...


class SerialExecutor:
    def map_unordered(self, fn, jobs):
        for job in jobs:
            try:
                yield job, fn(job)
            except Exception as exc:  # one job's crash is recorded; the others go on
                yield job, exc


class LocalPoolExecutor:
    """A spawn-based process pool (fork hangs once PyAV/OpenCV threads exist)."""

    def __init__(self, workers: int):
        self.workers = workers

    def map_unordered(self, fn, jobs):
        with ProcessPoolExecutor(self.workers, mp_context=get_context("spawn")) as pool:
            futures = {pool.submit(fn, job): job for job in jobs}
            for future in as_completed(futures):
                try:
                    yield futures[future], future.result()
                except Exception as exc:
                    yield futures[future], exc


class DaskExecutor:
    """The same jobs on a dask cluster: the scheduler at `scheduler`, else a LocalCluster of
    one single-threaded worker process per core (bound to localhost, no dashboard).

    A job that raises is retried DASK_RETRIES times; one whose worker dies is rescheduled on
    another worker up to DASK_ALLOWED_FAILURES times, then reported failed (KilledWorker).
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None):
        self.scheduler = scheduler
        self.workers = workers or os.cpu_count() or 1

    def client(self):
        import dask
        from distributed import Client, LocalCluster

        dask.config.set({"distributed.scheduler.allowed-failures": DASK_ALLOWED_FAILURES})
        if self.scheduler:
            return Client(self.scheduler), None
        cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                               host=LOCALHOST, dashboard_address=None)
        return Client(cluster), cluster

    def map_unordered(self, fn, jobs):
        from distributed import as_completed as dask_completed

        client, cluster = self.client()
        try:
            futures = {client.submit(fn, job, retries=DASK_RETRIES, pure=False): job
                       for job in jobs}
            for future in dask_completed(futures):
                try:
                    yield futures[future], future.result()
                except Exception as exc:
                    yield futures[future], exc
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


def check_executor(kind: str) -> None:
    """ValueError, before any work starts, for an executor that is unknown or not installed."""
    if kind not in ("local", "dask"):
        raise ValueError(f"--executor {kind!r}: local | dask")
    if kind == "dask" and importlib.util.find_spec("distributed") is None:
        raise ValueError("--executor dask needs the dask extra: pip install 'drivelake[dask]'")


def make_executor(kind: str, workers: int, n_jobs: int, scheduler: str | None = None) -> Executor:
    """`local` (default: a spawn pool when several workers and jobs, else in-process) or `dask`."""
    check_executor(kind)
    if kind == "dask":
        return DaskExecutor(scheduler, workers if workers > 1 else None)
    return SerialExecutor() if workers <= 1 or n_jobs <= 1 else LocalPoolExecutor(workers)
