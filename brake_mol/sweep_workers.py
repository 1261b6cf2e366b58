"""Worker processes of a sweep: one point's stopping time (or estimate) and the workers' tie to
the sweep that started them (they die with it: no orphans after a SIGKILL).
"""
from __future__ import annotations

import math
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from .scene import Scene
from .sweep_file import clean_error, swept


def point_scene(scene: Scene, param: str, value: float | tuple) -> Scene:
    """The scene of one point: ``param`` (one field, or a grid's comma list) set to
    ``value`` (a number, or a tuple of one per field)."""
    values = value if isinstance(value, tuple) else (value,)
    return scene.replace(**dict(zip(swept(param), (float(v) for v in values))))


def run_point(scene: Scene, param: str, value: float | tuple, method: str, options: dict,
              error_bars: bool = False):
    """(value, T*, error message, wall time, stick phases[, error bar, near_jump]) of one
    point (``value`` a tuple for a grid point)."""
    from .solvers import stop_time_run

    t0 = time.perf_counter()
    try:
        point = point_scene(scene, param, value)
        if error_bars:
            from .estimate import stopping_time_estimate

            est = stopping_time_estimate(point, method=method, **options)
            return (value, est.value, "", time.perf_counter() - t0, math.nan, est.error,
                    bool(est.near_jump))
        sol = stop_time_run(point, method=method, **options)
        T = math.inf if sol.stop_time is None else float(sol.stop_time)
        stick = float(sol.stats.get("stick_phases", math.nan))
        return value, T, "", time.perf_counter() - t0, stick
    except Exception as exc:  # noqa: BLE001 - the failure is the result of this point
        fail = (value, math.nan, clean_error(f"{type(exc).__name__}: {exc}"),
                time.perf_counter() - t0, math.nan)
        return fail + ((math.nan, False) if error_bars else ())


def run_points(scene: Scene, param: str, values: list, method: str, options: dict,
               error_bars: bool = False) -> list:
    """:func:`run_point` of several points in a row (one Dask task: fewer round trips)."""
    return [run_point(scene, param, v, method, options, error_bars) for v in values]


def warm(scene: Scene, method: str, options: dict) -> None:
    """Load the compiled kernels in a worker before the first real point."""
    from .solvers import stopping_time

    try:
        stopping_time(scene.replace(t_end=min(scene.t_end, 1e-3)), method=method, **options)
    except Exception:  # noqa: BLE001 - a real point will report it
        pass


# ---------------------------------------------------------------------------- workers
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
    """Whether the sweep process that started this worker has died."""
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
    """Make this worker process die when the sweep process ``owner`` dies.

    On Linux the kernel sends SIGKILL when the parent dies (the death signal is tied to the
    thread that forked the worker: the sweep's calling thread, alive until the pool is shut
    down). Elsewhere, or if prctl fails, a daemon thread checks every second that the owner
    lives. Either way the owner may already have died before this ran: checked here too.
    """
    ppid0 = os.getppid() if os.name == "posix" else -1
    armed = _set_pdeathsig()
    if _owner_gone(owner, ppid0):  # died before the death signal was armed: re-parented
        os._exit(1)
    if not armed:
        threading.Thread(target=_watch_owner, args=(owner, ppid0), daemon=True,
                         name="brake_mol-sweep-owner-watch").start()


#: The sweep's scene, method and options in a worker (set by :func:`init_worker`).
_SHARED: dict = {}


def run_shared_point(param: str, value: float, error_bars: bool = False):
    """:func:`run_point` on the scene the worker was started with."""
    return run_point(_SHARED["scene"], param, value, _SHARED["method"], _SHARED["options"],
                     error_bars)


def init_worker(owner: int, scene: Scene, method: str, options: dict) -> None:
    _SHARED.update(scene=scene, method=method, options=options)
    _die_with_parent(owner)
    # Ctrl-C is the sweep's to handle: it stops the workers itself (no traceback per worker)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm(scene, method, options)


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's processes now (an interrupted sweep does not wait for them)."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            proc.terminate()
        except (OSError, ValueError, AttributeError):
            pass


# ---------------------------------------------------------------------------- progress
