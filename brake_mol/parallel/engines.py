"""The engines batches of runs execute on (:mod:`.executor`), and the Dask side of them.

* ``engine="local"`` (default): this process, or a pool of this machine's processes
  (:class:`~.executor.ProcessExecutor`; they die with the process that started them).
* ``engine="dask"``: a Dask cluster (:class:`~.executor.DaskExecutor`). ``scheduler`` is an
  address (``tcp://host:8786``), a scheduler file (``dask scheduler --scheduler-file
  f.json``), a ``distributed.Client``, or None: a LocalCluster of ``workers``
  single-threaded processes started for the call and closed after it (:class:`dask_client`).
  What the tasks share (a sweep's scene) is sent to every worker once (``scatter``,
  broadcast), so a task carries only its values. Every worker loads the compiled kernels
  before the first task (a warm-up task pinned to it: :func:`warm_workers`). A worker lost
  mid-batch loses nothing: the scheduler reruns its tasks on the others (a sweep stores a
  point that reports twice once). Tasks go in chunks of up to :data:`MAX_CHUNK`
  (:func:`chunk_size`); a task that killed ``distributed.scheduler.allowed-failures``
  workers is reported lost (KilledWorker).

Needs the optional extra: ``pip install 'brake-mol[dask]'`` (dask[distributed], xarray,
h5netcdf). Without it ``engine="dask"`` fails at once with that line.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from brake_mol.errors import SceneError
from brake_mol.extras import need_extra

__all__ = ["ENGINES", "check_engine", "need_extra", "dask_client", "warm_workers", "chunk_size"]

#: The engines a sweep runs on.
ENGINES = ("local", "dask")
#: Seconds to wait for a scheduler given by address or file.
CONNECT_TIMEOUT = 20.0


def check_engine(engine: Any, scheduler: Any, security: Any = None) -> None:
    """Refuse an unknown engine, a scheduler given to the local engine, or a scheduler
    anyone could use (:mod:`.security`), in one line, before any work."""
    if engine not in ENGINES:
        from brake_mol.scene.fields import suggest

        raise SceneError(
            f"engine = {engine!r}: must be one of {', '.join(ENGINES)}"
            f"{suggest(str(engine), ENGINES)}"
        )
    if engine == "local" and scheduler is not None:
        raise SceneError(
            "scheduler: given with engine='local'; pass engine='dask' to run on that cluster"
        )
    if engine == "dask":
        need_extra("engine='dask'")
        if isinstance(scheduler, (str, os.PathLike)):  # refused before any work or output
            from brake_mol.parallel.security import check_address

            text = os.fspath(scheduler)
            if "://" in text:
                check_address(text, security)
            elif Path(text).is_file():
                check_address(_file_address(text), security, f"scheduler file {text}")
        if scheduler is not None and not isinstance(scheduler, (str, os.PathLike)):
            import distributed

            if not isinstance(scheduler, distributed.Client):
                raise SceneError(
                    f"scheduler = {type(scheduler).__name__}: must be an "
                    "address (tcp://host:8786), a scheduler file, a "
                    "distributed.Client or None"
                )


class dask_client:
    """``with dask_client(scheduler, workers) as client``: a Client of the cluster given, or
    of a LocalCluster started (and closed at the end) for None."""

    def __init__(self, scheduler: Any, workers: int = 1, security: Any = None) -> None:
        self.scheduler, self.workers, self.security = scheduler, workers, security
        self.client = self.cluster = None
        self.owned = False

    def __enter__(self):
        from brake_mol.parallel.main_guard import check_main_guard
        from brake_mol.parallel.security import check_address

        distributed = need_extra("engine='dask'")
        s, sec = self.scheduler, self.security
        if isinstance(s, distributed.Client):
            check_address(str(s.scheduler.address), True, "scheduler (the Client's)")
            self.client = s
            return s
        self.owned = True
        if s is None:
            check_main_guard("engine='dask' without a scheduler (a LocalCluster)")
            self.cluster = distributed.LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
                host="127.0.0.1",  # this machine only
                **({"security": sec, "protocol": "tls://"} if sec is not None else {}),
            )
            self.client = distributed.Client(self.cluster, **({"security": sec} if sec else {}))
            return self.client
        text = os.fspath(s)
        kw = {"timeout": CONNECT_TIMEOUT, **({"security": sec} if sec is not None else {})}
        try:  # the address was checked by check_engine (loopback, or TLS with certificates)
            if "://" in text:
                self.client = distributed.Client(text, **kw)
            elif Path(text).is_file():
                self.client = distributed.Client(scheduler_file=text, **kw)
            else:
                raise SceneError(
                    f"scheduler = {text!r}: neither an address (tcp://host:8786) "
                    "nor an existing scheduler file"
                )
        except (OSError, TimeoutError) as exc:
            raise SceneError(
                f"scheduler = {text!r}: cannot connect within "
                f"{CONNECT_TIMEOUT:g} s ({type(exc).__name__}: {exc})"
            ) from None
        return self.client

    def __exit__(self, *exc) -> None:
        if self.owned:
            if self.client is not None:
                self.client.close()
            if self.cluster is not None:
                self.cluster.close()

    def where(self) -> str:
        """A LocalCluster started here, or the scheduler's address."""
        return "a LocalCluster" if self.cluster is not None else str(self.client.scheduler.address)


def _file_address(path: str) -> str:
    """The scheduler address a scheduler file (``dask scheduler --scheduler-file``) holds."""
    import json

    try:
        return str(json.loads(Path(path).read_text())["address"])
    except (OSError, ValueError, KeyError, TypeError):
        raise SceneError(
            f"scheduler = {path!r}: not a scheduler file (JSON with an address)"
        ) from None


#: Seconds the workers' warm-up (:func:`warm_workers`) is waited on at most.
WARM_TIMEOUT = 300.0

#: Points per Dask task at most (:func:`chunk_size`).
MAX_CHUNK = 8


def chunk_size(n_points: int, n_workers: int) -> int:
    """Points per task: about 16 tasks per worker, at most :data:`MAX_CHUNK` points each, so
    that the round trip through the scheduler (~8 ms) is shared by several points while the
    last tasks still balance across the workers."""
    return int(max(1, min(MAX_CHUNK, n_points // (16 * n_workers))))


def warm_workers(client, warm: Callable, *args) -> None:
    """``warm(*args)`` once on every worker of the cluster (a task pinned to each, failures
    skipped: a real task will report them), so that the compiled kernels are loaded before
    the first real task."""
    import distributed

    addrs = list(client.scheduler_info().get("workers", {}))
    # each pinned to its worker, but allowed elsewhere: a worker killed during the warm-up
    # comes back under another address, and a task pinned to the old one waited forever
    # (the soak hung there); and not waited on for more than WARM_TIMEOUT: it is optional
    futs = [
        client.submit(warm, *args, workers=[a], allow_other_workers=True, pure=False) for a in addrs
    ]
    done, pending = distributed.wait(futs, timeout=WARM_TIMEOUT, return_when="ALL_COMPLETED")
    if pending:
        client.cancel(list(pending))
