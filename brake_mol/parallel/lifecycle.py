"""The life of a local worker process (:class:`~.executor.ProcessExecutor`): it holds the
batch's shared data, ignores Ctrl-C (the batch stops its workers itself, with no traceback per
worker), and dies with the process that started it — even after a SIGKILL of that process, so
no orphan keeps computing."""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

__all__ = ["init_worker", "shared", "stop_workers"]

#: What the batch shares with this worker (:func:`init_worker`).
_SHARED: dict = {}


def shared() -> Any:
    """The batch's shared data in this worker."""
    return _SHARED.get("value")


def init_worker(owner: int, value: Any, warm: Callable | None = None) -> None:
    """A worker's start: keep ``value``, die with ``owner``, leave Ctrl-C to the batch, and
    run ``warm(value)`` (a failure there is left to the first real task to report)."""
    _SHARED["value"] = value
    _die_with_parent(owner)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if warm is not None:
        try:
            warm(value)
        except Exception:  # noqa: BLE001 - a real task will report it
            pass


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's processes now (an interrupted batch does not wait for them)."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            proc.terminate()
        except (OSError, ValueError, AttributeError):
            pass


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, dead but not yet reaped, counts as dead)."""
    if sys.platform.startswith("linux"):
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except FileNotFoundError:
            return False
        except OSError:
            pass
        else:
            return stat.rsplit(")", 1)[-1].split()[:1] not in (["Z"], ["X"])
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _owner_gone(owner: int, ppid0: int) -> bool:
    """Whether the process that started this worker has died."""
    if os.name == "posix":
        ppid = os.getppid()
        if ppid != ppid0:
            return True  # re-parented: whoever started this worker is gone
        if ppid != owner and not _alive(owner):
            return True  # started through a server (forkserver): the sweep itself is gone
    parent = multiprocessing.parent_process()  # its sentinel: portable, also on Windows
    return parent is not None and not parent.is_alive()


def _watch_owner(owner: int, ppid0: int, period: float = 1.0) -> None:
    while True:
        time.sleep(period)
        if _owner_gone(owner, ppid0):
            os._exit(1)


def _set_pdeathsig() -> bool:
    """Linux: have the kernel SIGKILL this process when its parent dies (PR_SET_PDEATHSIG)."""
    if not sys.platform.startswith("linux") or os.environ.get("BRAKE_MOL_SWEEP_PDEATHSIG") == "0":
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(1, int(signal.SIGKILL), 0, 0, 0) == 0  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        return False


def _die_with_parent(owner: int) -> None:
    """Make this worker process die when the process ``owner`` that started it dies.

    On Linux the kernel sends SIGKILL when the parent dies (the death signal is tied to the
    thread that forked the worker: the calling thread of the batch, alive until the pool is shut
    down). Elsewhere, or if prctl fails, a daemon thread checks every second that the owner
    lives. Either way the owner may already have died before this ran: checked here too.
    """
    ppid0 = os.getppid() if os.name == "posix" else -1
    armed = _set_pdeathsig()
    if _owner_gone(owner, ppid0):  # died before the death signal was armed: re-parented
        os._exit(1)
    if not armed:
        threading.Thread(
            target=_watch_owner, args=(owner, ppid0), daemon=True, name="brake_mol-owner-watch"
        ).start()
