"""One execution layer for every batch of runs: sweeps, fits and the companion runs of a
stop-time estimate.

:func:`executor` gives a context manager whose :meth:`Executor.run` maps a task function over
items and yields ``(index, result)`` as the results arrive:

* ``SerialExecutor`` (one worker): in this process, in order.
* ``ProcessExecutor`` (``engine="local"``, ``workers > 1``): worker processes of this machine,
  forked where the platform can (so a scene holding a lambda reaches them without pickling),
  tied to this process (they die with it, even after a SIGKILL: :mod:`.lifecycle`), with
  Ctrl-C stopping them at once.
* ``DaskExecutor`` (``engine="dask"``): a Dask cluster (a LocalCluster of ``workers``
  processes, or the scheduler given), tasks grouped into chunks to share the scheduler's round
  trip, a task that killed its workers reported as failed.

A task is ``fn(shared, item) -> result``: ``shared`` is sent once per worker (the sweep's
scene, a fit's experiments), ``item`` per task. ``warm(shared)`` runs once in every worker
before its first task (numba's compiled kernels loaded, so the first real task is not slowed
by it). A task that could not finish (its worker was lost) yields a :class:`Lost` with the
reason, never an exception: the caller stores it as that item's failure, and keeps what it
computed.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from brake_mol.errors import SceneError
from brake_mol.parallel.engines import ENGINES  # noqa: F401 (re-exported)

__all__ = [
    "Lost",
    "Executor",
    "SerialExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "executor",
    "check_workers",
    "ENGINES",
]


@dataclass(frozen=True)
class Lost:
    """A task that did not return (its worker died, the cluster lost it): why."""

    why: str


def check_workers(workers: Any, what: str = "workers") -> int:
    """``workers`` as an int >= 1, or a SceneError naming it (the one check of every caller)."""
    import numpy as np

    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        from brake_mol.scene.fields import show

        raise SceneError(f"{what} = {show(workers)}: must be an integer >= 1")
    return int(workers)


class Executor:
    """Where a batch of tasks runs (:func:`executor`)."""

    workers = 1
    where = "this process"

    def run(self, fn: Callable[[Any, Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """``fn(shared, item)`` for every item: ``(index, result)`` as they arrive."""
        raise NotImplementedError

    def map(self, fn: Callable[[Any, Any], Any], items: Sequence[Any]) -> list:
        """The results of :meth:`run` in the items' order."""
        out: list = [None] * len(items)
        for i, r in self.run(fn, items):
            out[i] = r
        return out

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is not None:  # Ctrl-C or an error in the caller: stop at once
            self.stop()
        self.close()

    def stop(self) -> None:
        """Stop what still runs (the workers' tasks), now."""

    def close(self) -> None:
        """Release the workers."""


class SerialExecutor(Executor):
    """Every task in this process, in order (``warm`` is not needed: the first task loads
    the kernels)."""

    def __init__(self, shared: Any = None) -> None:
        self.shared = shared

    def run(self, fn, items):
        for i, item in enumerate(items):
            yield i, fn(self.shared, item)


def _call(fn, item):
    from brake_mol.parallel.lifecycle import shared

    return fn(shared(), item)


class ProcessExecutor(Executor):
    """Worker processes of this machine (a ``concurrent.futures`` pool; fork where it
    exists)."""

    def __init__(self, workers: int, shared: Any = None, warm: Callable | None = None) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        from brake_mol.parallel.lifecycle import init_worker

        self.workers = workers
        self.where = f"{workers} local processes"
        ctx = (
            multiprocessing.get_context("fork")
            if "fork" in multiprocessing.get_all_start_methods()
            else None
        )
        self.pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=ctx,
            initializer=init_worker,
            initargs=(os.getpid(), shared, warm),
        )

    def run(self, fn, items):
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        futures = {}
        try:
            futures = {self.pool.submit(_call, fn, item): i for i, item in enumerate(items)}
            for fut in as_completed(futures):
                try:
                    result = fut.result()
                except BrokenProcessPool as exc:
                    result = Lost(f"BrokenProcessPool: {exc}")
                yield futures[fut], result
        except BaseException:
            for fut in futures:
                fut.cancel()
            self.stop()
            raise

    def stop(self) -> None:
        """Terminate the workers now (an interrupted batch does not wait for them)."""
        from brake_mol.parallel.lifecycle import stop_workers

        stop_workers(self.pool)

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


def _call_chunk(fn, shared, items):
    return [fn(shared, item) for item in items]


class DaskExecutor(Executor):
    """A Dask cluster: the client of ``scheduler`` (an address, a scheduler file or a
    ``distributed.Client``), or a LocalCluster of ``workers`` processes started here and
    closed at the end."""

    def __init__(
        self,
        workers: int,
        scheduler: Any = None,
        shared: Any = None,
        warm: Callable | None = None,
        security: Any = None,
    ) -> None:
        from brake_mol.parallel.engines import dask_client, warm_workers

        self._ctx = dask_client(scheduler, workers, security)
        self.client = self._ctx.__enter__()
        try:
            self.where = self._ctx.where()
            self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))
            if warm is not None:
                warm_workers(self.client, warm, shared)
            self.shared = (
                self.client.scatter([shared], broadcast=True, hash=False)[0]
                if shared is not None
                else None
            )
        except BaseException:
            self._ctx.__exit__(None, None, None)
            raise

    def run(self, fn, items):
        from brake_mol.extras import need_extra
        from brake_mol.parallel.engines import chunk_size

        distributed = need_extra("engine='dask'")
        size = chunk_size(len(items), self.workers)
        chunks = [list(range(i, min(i + size, len(items)))) for i in range(0, len(items), size)]
        futures = {
            self.client.submit(_call_chunk, fn, self.shared, [items[j] for j in c], pure=False): c
            for c in chunks
        }
        self._futures = list(futures)
        try:
            for fut in distributed.as_completed(list(futures)):
                try:
                    results = fut.result()
                except distributed.client.FutureCancelledError:
                    continue
                except Exception as exc:  # noqa: BLE001 - KilledWorker and the like
                    why = " ".join(f"{type(exc).__name__}: {exc}".split())
                    results = [Lost(why)] * len(futures[fut])
                yield from zip(futures[fut], results)
        except BaseException:
            self.client.cancel(list(futures))
            raise

    def stop(self) -> None:
        futures = getattr(self, "_futures", [])
        if futures:
            self.client.cancel(futures)

    def close(self) -> None:
        self._ctx.__exit__(None, None, None)


def executor(
    engine: str = "local",
    workers: int = 1,
    scheduler: Any = None,
    *,
    shared: Any = None,
    warm: Callable | None = None,
    tasks: int | None = None,
    security: Any = None,
) -> Executor:
    """Where a batch of ``tasks`` runs: in this process (one worker, or one task), local
    processes (``engine="local"``) or a Dask cluster (``engine="dask"``).

    Parameters
    ----------
    engine : {"local", "dask"}
    workers : int
        Local processes, or the LocalCluster's workers without a ``scheduler``.
    scheduler
        ``engine="dask"``: an address, a scheduler file or a ``distributed.Client``.
    shared, warm
        What every task receives first, and what each worker runs once before them.
    tasks : int, optional
        How many tasks will run (fewer local processes are started than workers asked for
        when there are fewer tasks).
    security : distributed.security.Security, optional
        ``engine="dask"``: the TLS certificates of the cluster
        (:func:`brake_mol.parallel.security.cluster_security`); a plain-TCP scheduler on
        another machine is refused (:mod:`brake_mol.parallel.security`).
    """
    from brake_mol.parallel.engines import check_engine

    check_engine(engine, scheduler, security)
    workers = check_workers(workers)
    if security is not None and engine != "dask":
        raise SceneError("security: a Dask cluster's certificates; pass engine='dask' too")
    if engine == "dask":
        return DaskExecutor(workers, scheduler, shared, warm, security)
    n = workers if tasks is None else min(workers, max(int(tasks), 1))
    if n <= 1:
        return SerialExecutor(shared)
    return ProcessExecutor(n, shared, warm)
