"""Parameter sweeps of the stopping time (the paper's Figures 9 and 10), resumable.

>>> res = bm.sweep(bm.Scene.paper_example(3), "p_star", np.linspace(10, 500, 200),
...                workers=2, out="fig9.csv")
>>> res.values, res.stop_times, res.errors

Every point's result or failure is kept. With ``out``, each finished point is appended to the
CSV file at once, and a rerun with the same file skips the points it already holds, so a
killed sweep resumes where it stopped and nothing finished is recomputed or lost.
"""
from __future__ import annotations

import csv
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .errors import SceneError
from .scene import Scene

__all__ = ["sweep", "SweepResult"]

_FIELDS = ("value", "stop_time", "error", "wall_time")
_BARS = ("stop_time_error", "near_jump")


@dataclass
class SweepResult:
    """Stopping times over a parameter.

    Attributes
    ----------
    param : str
        The swept scene field.
    values : ndarray
        Parameter values, in the order asked for.
    stop_times : ndarray
        T* per value: ``math.inf`` where the wheel did not stop by t_end, NaN where the run
        failed.
    errors : list of str
        The failure message per value ('' where the run succeeded).
    wall_times : ndarray
        Seconds per point.
    stop_time_errors : ndarray or None
        With ``error_bars=True``: the error bar of each T*
        (:func:`~brake_mol.stopping_time_estimate`); NaN where the point failed.
    near_jump : ndarray of bool or None
        With ``error_bars=True``: the point sits at a jump of T* (its companions differ).
    """

    param: str
    values: np.ndarray
    stop_times: np.ndarray
    errors: list[str]
    wall_times: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    stop_time_errors: np.ndarray | None = None
    near_jump: np.ndarray | None = None

    @property
    def failed(self) -> np.ndarray:
        return np.array([bool(e) for e in self.errors])

    def to_csv(self, path: str | Path | None = None) -> str:
        """The table as CSV text (written to ``path`` when given)."""
        bars = self.stop_time_errors is not None
        lines = [",".join((self.param,) + _FIELDS[1:] + (_BARS if bars else ()))]
        for i, (v, T, e, w) in enumerate(zip(self.values, self.stop_times, self.errors,
                                             self.wall_times)):
            extra = (float(self.stop_time_errors[i]), bool(self.near_jump[i])) if bars else ()
            lines.append(_row(v, T, e, w, *extra))
        text = "\n".join(lines) + "\n"
        if path is not None:
            Path(path).write_text(text)
        return text


def _row(v, T, e, w, *bars) -> str:
    err = (e or "").replace("\n", " ").replace('"', "'")
    extra = "".join(f",{float(b)!r}" if not isinstance(b, bool) else f",{int(b)}"
                    for b in bars)
    return f"{float(v)!r},{float(T)!r},\"{err}\",{float(w)!r}{extra}"


def _point(scene: Scene, param: str, value: float, method: str, options: dict,
           error_bars: bool = False):
    """(value, T*, error message, wall time[, error bar, near_jump]) of one point."""
    from .solvers import stopping_time

    t0 = time.perf_counter()
    try:
        if error_bars:
            from .estimate import stopping_time_estimate

            est = stopping_time_estimate(scene.replace(**{param: value}), method=method,
                                         **options)
            return (value, est.value, "", time.perf_counter() - t0, est.error,
                    bool(est.near_jump))
        T = stopping_time(scene.replace(**{param: value}), method=method, **options)
        return value, T, "", time.perf_counter() - t0
    except Exception as exc:  # noqa: BLE001 - the failure is the result of this point
        fail = (value, math.nan, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0)
        return fail + ((math.nan, False) if error_bars else ())


def _warm(scene: Scene, method: str, options: dict) -> None:
    """Load the compiled kernels in a worker before the first real point."""
    from .solvers import stopping_time

    try:
        stopping_time(scene.replace(t_end=min(scene.t_end, 1e-3)), method=method, **options)
    except Exception:  # noqa: BLE001 - a real point will report it
        pass


def _read_done(path: Path, param: str, error_bars: bool = False) -> dict[float, tuple]:
    done: dict[float, tuple] = {}
    if not path.exists() or path.stat().st_size == 0:
        return done
    width = len(_FIELDS) + (len(_BARS) if error_bars else 0)
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if not header or header[0] != param:
            raise SceneError(f"{path}: holds a sweep of {header[0] if header else '?'!r}, "
                             f"not {param!r}; use another file")
        if len(header) != width:
            raise SceneError(f"{path}: holds a sweep {'without' if error_bars else 'with'} "
                             "error bars; use another file")
        for row in reader:
            if len(row) != width:
                continue  # a line cut off by a kill: that point is recomputed
            try:
                extra = ((float(row[4]), row[5] == "1") if error_bars else ())
                done[float(row[0])] = (float(row[1]), row[2], float(row[3])) + extra
            except ValueError:
                continue
    return done


def sweep(scene: Scene, param: str, values: Sequence[float], method: str = "ida", *,
          workers: int = 1, out: str | Path | None = None, progress: bool = True,
          error_bars: bool = False, **options: Any) -> SweepResult:
    """T* for ``scene`` with ``param`` set to each of ``values``.

    Parameters
    ----------
    scene : Scene
    param : str
        A numeric scene field (``p_star``, ``omega0``, …).
    values : sequence of float
    method : str
        Passed to :func:`stopping_time` with ``options`` (e.g. ``rtol``).
    workers : int
        Processes (1: in this process).
    out : path, optional
        CSV file appended to as points finish; points already in it are not recomputed.
    progress : bool
        A one-line progress report on stderr.
    error_bars : bool
        Each point is a :func:`~brake_mol.stopping_time_estimate` (4–6 runs): the result
        carries ``stop_time_errors`` and ``near_jump``.
    """
    if param not in {f for f in Scene.__dataclass_fields__} or param == "friction_law":
        raise SceneError(f"sweep: unknown scene field {param!r}")
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)):
        raise SceneError("sweep: values must be a non-empty 1-D sequence of finite numbers")
    if not (isinstance(workers, int) and workers >= 1):
        raise SceneError(f"sweep: workers = {workers!r}: must be an integer >= 1")
    scene.replace(**{param: float(values[0])})  # validate the field and a value up front
    if scene.omega_prescribed is not None:
        raise SceneError("sweep: omega_prescribed is set: a driven wheel does not stop, so it "
                         "has no stopping time to sweep (omega_prescribed = None)")
    from .solvers import stop_time_scene
    from .solvers.base import check_capabilities, check_options

    query = stop_time_scene(scene, method)  # a bad method or option fails here, not per point
    check_capabilities(method, query)
    if not error_bars:
        check_options(method, query, options)
    path = Path(out) if out is not None else None
    done = _read_done(path, param, error_bars) if path is not None else {}
    todo = [float(v) for v in dict.fromkeys(values.tolist()) if float(v) not in done]
    fh = None
    if path is not None:
        new = not path.exists() or path.stat().st_size == 0
        if not new:  # a kill may have cut the last line: start on a fresh one
            with open(path, "rb") as chk:
                chk.seek(-1, os.SEEK_END)
                cut = chk.read(1) != b"\n"
        fh = open(path, "a", newline="")
        if not new and cut:
            fh.write("\n")
        if new:
            fh.write(",".join((param,) + _FIELDS[1:] + (_BARS if error_bars else ()))
                     + "\n")
            fh.flush()
    t_start = time.perf_counter()
    n_total, n_done, n_failed = len(todo), 0, 0
    tty = sys.stderr.isatty()  # a rewritten line on a terminal, a line per 10 s in a log
    last_line = [0.0]

    def record(res):
        nonlocal n_done, n_failed
        v, T, e, w = res[:4]
        done[v] = tuple(res[1:])
        n_done += 1
        n_failed += bool(e)
        if fh is not None:
            fh.write(_row(*res) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        if progress:
            el = time.perf_counter() - t_start
            text = f"sweep {param}: {n_done}/{n_total} ({n_failed} failed) {el:.1f} s"
            if tty:
                sys.stderr.write("\r" + text)
            elif el - last_line[0] >= 10.0 or n_done == n_total:
                last_line[0] = el
                sys.stderr.write(text + "\n")
            sys.stderr.flush()

    try:
        if workers == 1 or len(todo) <= 1:
            for v in todo:
                record(_point(scene, param, v, method, options, error_bars))
        else:
            with ProcessPoolExecutor(max_workers=workers, initializer=_warm,
                                     initargs=(scene, method, options)) as pool:
                futures = [pool.submit(_point, scene, param, v, method, options, error_bars)
                           for v in todo]
                for fut in as_completed(futures):
                    record(fut.result())
    finally:
        if fh is not None:
            fh.close()
        if progress and n_total and tty:
            sys.stderr.write("\n")
    T = np.array([done[float(v)][0] for v in values])
    errors = [done[float(v)][1] for v in values]
    walls = np.array([done[float(v)][2] for v in values])
    bars = np.array([done[float(v)][3] for v in values]) if error_bars else None
    near = np.array([done[float(v)][4] for v in values]) if error_bars else None
    return SweepResult(param=param, values=values, stop_times=T, errors=errors, wall_times=walls,
                       stop_time_errors=bars, near_jump=near,
                       meta={"method": method, "options": dict(options), "workers": workers,
                             "wall_time": time.perf_counter() - t_start,
                             "computed": n_total})
