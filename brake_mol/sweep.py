"""Parameter sweeps of the stopping time (the paper's Figures 9 and 10), resumable.

>>> res = bm.sweep(bm.Scene.paper_example(3), "p_star", np.linspace(10, 500, 200),
...                workers=2, out="fig9.csv", rtol=1e-7)
>>> res.values, res.stop_times, res.errors

Every point's result or failure is kept. With ``out``, each finished point is appended to the
CSV file at once (flushed and fsynced), so a killed sweep loses at most the points it was
computing, and a rerun with the same file resumes where it stopped.

The file (fingerprint, format, loaders) is :mod:`brake_mol.sweep_file`; the worker processes
:mod:`brake_mol.sweep_workers`.
"""
from __future__ import annotations

import math
import os
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence, TextIO

import numpy as np

from .errors import SceneError
from .scene import Scene
from .sweep_file import (FORMAT, SweepFile, check_file, digest, file_columns, file_text,
                         header_lines, read_sweep_file, row_text, sweep_description,
                         sweep_fingerprint, write_atomic)
from .sweep_workers import init_worker, point_scene, run_point, run_shared_point, stop_workers

__all__ = ["sweep", "SweepResult", "sweep_fingerprint", "sweep_description", "read_sweep_file",
           "SweepFile", "FORMAT", "load_sweep"]

_LOG_INTERVAL = 10.0  # s between progress lines when stderr is not a terminal
_TTY_INTERVAL = 0.2   # s between redraws of the bar on a terminal
_ON_MISMATCH = ("error", "overwrite")


def grid_points(axes: Mapping[str, Any]) -> list[tuple[float, ...]]:
    """Every combination of the axes' values, in C order (the first axis slowest), as tuples
    of floats: the points of a grid sweep, its file's row order and its arrays' layout."""
    import itertools

    return [tuple(float(x) for x in pt)
            for pt in itertools.product(*(np.asarray(a, float).tolist()
                                          for a in axes.values()))]


@dataclass
class SweepResult:
    """Stopping times over a parameter, or over a grid of several.

    Attributes
    ----------
    param : str
        The swept scene field; for a grid its fields as a comma list (``"p_star,omega0"``).
    values : ndarray
        Parameter values, in the order asked for; for a grid the points, shape
        ``shape + (k,)`` for k fields (``values[i, j] = (p_star_i, omega0_j)``).
    stop_times : ndarray
        T* per value (for a grid: one axis per field, in the order given): ``math.inf``
        where the wheel did not stop by t_end, NaN where the run failed.
    errors : list of str, or ndarray of str for a grid
        The failure message per value ('' where the run succeeded), as the file stores it
        (one line; ``,`` → ``;``, ``"`` → ``'``, ``#`` → ``No.``).
    wall_times : ndarray
        Seconds per point.
    meta : dict
        ``method``, ``options``, ``engine``, ``workers``, ``wall_time`` (s, this call),
        ``computed`` (points computed by this call), ``retried`` (of those, failed points of
        the file recomputed), ``from_file`` (points taken from ``out``), ``dropped_lines``
        (cut or malformed lines of ``out``), ``fingerprint`` and ``description``
        (:func:`sweep_fingerprint`, :func:`sweep_description`; None for a scene holding
        Python code), ``out`` (the file, or None), ``scene_toml`` (the scene, None if it
        holds code).
    stop_time_errors : ndarray or None
        With ``error_bars=True``: the error bar of each T*
        (:func:`~brake_mol.stopping_time_estimate`); NaN where the point failed.
    near_jump : ndarray of bool or None
        With ``error_bars=True``: the point sits at a jump of T* (its companions differ).
    stick_phases : ndarray or None
        The number of stick phases of each point's run with the exact inclusion (NaN for
        the regularised sign, a failed point or an error-bar estimate).
    axes : dict of ndarray
        The swept fields and their values, in order (one entry for a 1-D sweep).
    """

    param: str
    values: np.ndarray
    stop_times: np.ndarray
    errors: Any
    wall_times: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    stop_time_errors: np.ndarray | None = None
    near_jump: np.ndarray | None = None
    stick_phases: np.ndarray | None = None
    axes: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.axes:
            self.axes = {self.param: np.asarray(self.values, dtype=float)}

    @property
    def params(self) -> tuple[str, ...]:
        """The swept fields (one for a 1-D sweep)."""
        return tuple(self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.axes.values())

    @property
    def failed(self) -> np.ndarray:
        return np.vectorize(bool, otypes=[bool])(np.asarray(self.errors, dtype=object))

    def _points(self):
        """(key, index) per point, in C order (a float key for 1-D, a tuple for a grid)."""
        if len(self.axes) == 1:
            return [(float(v), (i,)) for i, v in enumerate(self.values.tolist())]
        return list(zip(grid_points(self.axes), np.ndindex(*self.shape)))

    def to_csv(self, path: str | Path | None = None) -> str:
        """The table as CSV text in the sweep file format (written to ``path`` when given).

        One row per distinct value (grid point), in the order of :attr:`values`. With a
        fingerprint in :attr:`meta` the header lines are written too, so the file can be
        given to :func:`sweep` as ``out`` to extend or resume this sweep.
        """
        bars = self.stop_time_errors is not None
        errors = np.asarray(self.errors, dtype=object)
        stick = self.stick_phases if self.stick_phases is not None else \
            np.full(self.stop_times.shape, np.nan)
        rows: dict = {}
        for key, idx in self._points():
            if key not in rows:
                extra = (float(self.stop_time_errors[idx]), bool(self.near_jump[idx])) \
                    if bars else ()
                rows[key] = (float(self.stop_times[idx]), str(errors[idx]),
                             float(self.wall_times[idx]), float(stick[idx])) + extra
        desc, fp = self.meta.get("description"), self.meta.get("fingerprint")
        header = header_lines(desc, fp) if desc and fp else []
        text = file_text(file_columns(self.param, bars), header, rows.items())
        if path is not None:
            from .paths import check_writable

            check_writable("to_csv:", path)
            Path(path).write_text(text)
        return text

    def to_xarray(self):
        """An :class:`xarray.Dataset`: dims the swept fields, variables ``stop_time``,
        ``error``, ``wall_time``, ``stick_phases`` (and ``stop_time_error``, ``near_jump``
        with error bars); attrs the scene's TOML, method, options, fingerprint, versions.
        Needs the optional extra ``brake-mol[dask]``."""
        from .sweep_io import sweep_to_xarray

        return sweep_to_xarray(self)

    def to_netcdf(self, path: str | Path) -> Path:
        """Write :meth:`to_xarray` to a NetCDF-4 file (h5netcdf), atomically;
        :func:`brake_mol.load_sweep` reads it back."""
        from .sweep_io import sweep_to_netcdf

        return sweep_to_netcdf(self, path)


# ---------------------------------------------------------------------------- points


class _Progress:
    """A bar rewritten in place on a terminal; a plain line per interval otherwise."""

    def __init__(self, param: str, total: int, stream: TextIO | None = None) -> None:
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty()) if callable(isatty) else False
        self.param, self.total = param, total
        self.t0 = time.perf_counter()
        self._last = -math.inf if self.tty else self.t0  # a bar at once, a log line per interval
        self._drawn = False

    def line(self, text: str) -> None:
        self.stream.write(text + "\n")
        self.stream.flush()

    def update(self, n: int, failed: int) -> None:
        now = time.perf_counter()
        final = n >= self.total
        if not final and now - self._last < (_TTY_INTERVAL if self.tty else _LOG_INTERVAL):
            return
        self._last = now
        el = now - self.t0
        eta = "" if final else f" eta {el / n * (self.total - n):.0f} s" if n else " eta ?"
        if self.tty:
            k = int(20 * n / self.total) if self.total else 20
            self.stream.write(f"\rsweep {self.param} [{'#' * k}{'.' * (20 - k)}] "
                              f"{n}/{self.total} {failed} failed {el:.1f} s{eta}\033[K")
            self._drawn = True
            if final:
                self.stream.write("\n")
                self._drawn = False
            self.stream.flush()
        else:
            self.line(f"sweep {self.param}: {n}/{self.total} computed, {failed} failed, "
                      f"{el:.1f} s" + eta.replace(" eta", ", eta"))

    def close(self) -> None:
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False


# ---------------------------------------------------------------------------- sweep


def _axes(param: Any, values: Any) -> dict[str, np.ndarray]:
    """The swept fields and their values, checked: ``param`` a field and ``values`` its
    values, or ``param`` a dict {field: values} (a grid)."""
    grid = isinstance(param, Mapping)
    given = dict(param) if grid else {param: values}
    if not given:
        raise SceneError("sweep: an empty grid; give {field: values, ...}")
    axes: dict[str, np.ndarray] = {}
    for name, vals in given.items():
        where = f"sweep: {name}" if grid else "sweep: values"
        if name not in {f for f in Scene.__dataclass_fields__} or name == "friction_law":
            from .scene_fields import suggest

            raise SceneError(f"sweep: unknown scene field {name!r}"
                             f"{suggest(str(name), list(Scene.__dataclass_fields__))}")
        if isinstance(vals, (str, bytes)):
            raise SceneError(f"{where} = {vals!r}: must be a sequence of numbers, not text")
        try:
            arr = np.asarray(vals, dtype=float)
        except (TypeError, ValueError):
            raise SceneError(f"{where} = {vals!r}: must be a sequence of numbers") from None
        if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
            raise SceneError(f"{where}: must be a non-empty 1-D sequence of finite numbers")
        if grid and len(set(arr.tolist())) != arr.size:
            raise SceneError(f"{where}: a grid axis holds each value once (repeated: "
                             f"{sorted({v for v in arr.tolist() if arr.tolist().count(v) > 1})})")
        axes[str(name)] = arr
    return axes


def sweep(scene: Scene, param: str | Mapping[str, Sequence[float]],
          values: Sequence[float] | None = None, method: str = "ida", *,
          engine: str = "local", scheduler: Any = None, workers: int = 1,
          out: str | Path | None = None, progress: bool = True, error_bars: bool = False,
          on_mismatch: str = "error", retry_failed: bool = True,
          **options: Any) -> SweepResult:
    """T* for ``scene`` with ``param`` set to each of ``values``, or over a grid.

    Parameters
    ----------
    scene : Scene
    param : str or dict
        A numeric scene field (``p_star``, ``omega0``, …) swept over ``values``; or a grid
        ``{"p_star": [...], "omega0": [...]}``: every combination is computed and
        ``stop_times`` has one axis per field, in the order given (``values`` then omitted).
    values : sequence of float
    method : str
        Passed to :func:`stopping_time` with ``options`` (e.g. ``rtol``).
    engine : {"local", "dask"}
        Where the points run: this machine's processes (``workers``; default), or a Dask
        cluster (:mod:`brake_mol.engines`; needs ``pip install 'brake-mol[dask]'``). The
        numbers are the same whatever the engine.
    scheduler : str, path, distributed.Client or None
        With ``engine="dask"``: a scheduler address (``tcp://host:8786``), a scheduler file,
        or a Client; None starts a LocalCluster of ``workers`` processes for this call.
    workers : int
        Processes (1: in this process) of the local engine, or of the LocalCluster that
        ``engine="dask"`` starts. Local workers die with this process, even if it is
        SIGKILLed.
    out : path, optional
        CSV file (format: see :mod:`brake_mol.sweep_file`) appended to as points finish; the
        points it already holds for this sweep (same :func:`sweep_fingerprint`) are not
        recomputed. At the end it is rewritten atomically, one row per value, in the order
        of ``values`` (other values it held follow). Not possible for a scene holding Python
        code (a function ``p_star``, a ``friction_law``): :class:`SceneError`. A point
        whose Dask worker was lost is rerun and stored once.
    progress : bool
        Progress on stderr: a bar on a terminal, a line every 10 s otherwise.
    error_bars : bool
        Each point is a :func:`~brake_mol.stopping_time_estimate` (4–6 runs): the result
        carries ``stop_time_errors`` and ``near_jump``.
    on_mismatch : {"error", "overwrite"}
        When ``out`` holds another sweep (another scene, parameter, method, options,
        error_bars or brake_mol version), a file without fingerprint (an older brake_mol's)
        or not a sweep file at all: ``"error"`` (default) raises :class:`SceneError` naming
        the file and what differs and leaves the file alone; ``"overwrite"`` replaces it by
        this sweep's file (its old points are lost). A file of this sweep is resumed either
        way.
    retry_failed : bool
        Recompute the points the file holds as failed (default); False keeps them.

    Warns
    -----
    RuntimeWarning
        When ``out`` has cut or malformed lines (a kill while writing): they are dropped and
        their points recomputed.
    """
    if isinstance(param, Mapping) and values is not None:
        if isinstance(values, str) and method == "ida":
            method, values = values, None  # sweep(scene, {grid}, "cvode")
        else:
            raise SceneError("sweep: a grid {field: values} carries its values; give no "
                             "values argument")
    axes = _axes(param, values)
    grid = len(axes) > 1 or isinstance(param, Mapping)
    pname = ",".join(axes)
    if isinstance(workers, bool) or not (isinstance(workers, int) and workers >= 1):
        raise SceneError(f"sweep: workers = {workers!r}: must be an integer >= 1")
    from .engines import check_engine

    check_engine(engine, scheduler)
    if on_mismatch not in _ON_MISMATCH:
        raise SceneError(f"sweep: on_mismatch = {on_mismatch!r}: must be 'error' or "
                         "'overwrite'")
    if scene.omega_prescribed is not None or "omega_prescribed" in axes:
        raise SceneError("sweep: omega_prescribed: a driven wheel does not stop, so it has no "
                         "stopping time to sweep (omega_prescribed = None)")
    from .physics import extreme_scales
    from .solvers import stop_time_scene
    from .solvers.base import check_capabilities, check_options

    query = stop_time_scene(scene, method)  # a bad method or option fails here, not per point
    info = check_capabilities(method, query)
    own = ("refine", "tighten") if error_bars else ()
    check_options(method, query, {k: v for k, v in options.items() if k not in own})
    uses_eps = info.adaptive and query.friction == "regularised"
    if grid:
        distinct = grid_points(axes)
    else:
        distinct = [float(v) for v in dict.fromkeys(axes[pname].tolist())]
    names = list(axes)
    for pt in distinct:  # every point's scene, checked before any run
        try:
            point = point_scene(scene, pname, pt)
        except SceneError as exc:
            raise SceneError(f"sweep: {_show_point(names, pt)}: {exc}") from None
        extremes = extreme_scales(point, uses_eps=uses_eps)
        if extremes:
            raise SceneError(f"sweep: {_show_point(names, pt)}: the scene has scales no "
                             f"integrator resolves: {'; '.join(extremes)}")
    path = Path(out) if out is not None else None
    if path is not None:
        from .paths import check_writable

        check_writable("sweep: out", path)
    try:
        description = sweep_description(scene, pname, method, options, error_bars)
    except SceneError:
        if path is not None:
            raise
        description = None
    fingerprint = digest(description) if description is not None else None
    columns = file_columns(pname, error_bars)
    header = header_lines(description, fingerprint) if description is not None else []

    done: dict = {}  # point -> row, the file's content in its order
    dropped: list[tuple[int, str]] = []
    dirty = False  # the file's text is not what its rows would write
    if path is not None:
        f = read_sweep_file(path) if path.exists() else None
        if f is not None and f.columns:
            try:
                check_file(path, f, description, fingerprint)
            except SceneError:
                if on_mismatch == "error":
                    raise
                f = None  # overwrite: a fresh file
            else:
                done, dropped = dict(f.rows), f.dropped
                dirty = not f.clean
                if dropped:
                    shown = "; ".join(f"line {n}: {why}" for n, why in dropped[:3])
                    more = f"; and {len(dropped) - 3} more" if len(dropped) > 3 else ""
                    warnings.warn(f"{path}: dropped {len(dropped)} cut or malformed line(s) "
                                  f"({shown}{more}); their points are recomputed",
                                  RuntimeWarning, stacklevel=2)
        if f is None or not f.columns or dirty:  # a fresh or cleaned file before appending
            write_atomic(path, file_text(columns, header, done.items()))
    todo = [v for v in distinct if v not in done or (retry_failed and done[v][1])]
    n_retried = sum(1 for v in todo if v in done)
    n_from_file = len(distinct) - len(todo)

    t_start = time.perf_counter()
    n_total, n_done, n_failed = len(todo), 0, 0
    bar = _Progress(pname, n_total) if progress else None
    where = ""
    if bar is not None:
        plan = f"{n_total} to compute" + (f" ({n_retried} failed ones again)" if n_retried
                                            else "")
        if path is not None:
            plan = f"{n_from_file} from {path}, {plan}"
        if engine == "local" and workers > 1 and n_total > 1:
            plan += f" on {min(workers, n_total)} workers"
        shape = "x".join(str(len(a)) for a in axes.values())
        bar.line(f"sweep {pname}: {len(distinct)} points{f' ({shape})' if grid else ''}, "
                 f"{plan}")
    fh = open(path, "a", newline="", encoding="utf-8") if path is not None and todo else None

    def record(res):
        nonlocal n_done, n_failed
        v = tuple(float(x) for x in res[0]) if grid else float(res[0])
        row = tuple(res[1:])
        if v not in pending:
            return  # stored already (a lost Dask worker's point reported twice)
        pending.discard(v)
        done.pop(v, None)  # a retried point's row supersedes the old one
        done[v] = row
        n_done += 1
        n_failed += bool(row[1])
        if fh is not None:
            fh.write(row_text(v, row) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        if bar is not None:
            bar.update(n_done, n_failed)

    pending = set(todo)
    ok = False
    try:
        if not todo:
            pass
        elif engine == "dask":
            from .engines import run_dask

            where = run_dask(scheduler, workers, scene, pname, todo, method, options,
                             error_bars, record, bar)
        elif workers == 1 or len(todo) <= 1:
            for v in todo:
                record(run_point(scene, pname, v, method, options, error_bars))
        else:
            # the scene reaches the workers through the initializer (inherited by fork, so a
            # lambda p_star or friction law needs no pickling) and the tasks carry values only
            import multiprocessing

            ctx = multiprocessing.get_context("fork") \
                if "fork" in multiprocessing.get_all_start_methods() else None
            pool = ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx,
                                       initializer=init_worker,
                                       initargs=(os.getpid(), scene, method, options))
            futures = []
            try:
                futures = [pool.submit(run_shared_point, pname, v, error_bars) for v in todo]
                for fut in as_completed(futures):
                    record(fut.result())
            except BaseException:
                for fut in futures:
                    fut.cancel()
                stop_workers(pool)
                raise
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
        ok = True
    finally:
        if fh is not None:
            fh.close()
        if bar is not None:
            bar.close()
        if path is not None and (n_done or dirty):
            # one row per value, this sweep's values in their order, then the file's others
            wanted = set(distinct)
            order = [v for v in distinct if v in done] + [v for v in done if v not in wanted]
            try:
                write_atomic(path, file_text(columns, header, ((v, done[v]) for v in order)))
            except OSError:
                if ok:
                    raise  # else the appended file stands; the first error is the one to see
    from . import __version__

    try:
        toml = scene.to_toml()
    except SceneError:
        toml = None
    return result_from_rows(
        pname, axes, done, error_bars, grid,
        meta={"method": method, "options": dict(options), "engine": engine,
              "scheduler": where or None, "workers": workers,
              "wall_time": time.perf_counter() - t_start, "computed": n_total,
              "retried": n_retried, "from_file": n_from_file, "dropped_lines": len(dropped),
              "fingerprint": fingerprint, "description": description,
              "out": str(path) if path is not None else None, "scene_toml": toml,
              "brake_mol": __version__, "error_bars": bool(error_bars)})


def result_from_rows(param: str, axes: dict, rows: Mapping, error_bars: bool, grid: bool,
                     meta: dict) -> SweepResult:
    """A SweepResult from the file rows of its points (point -> (T*, error, wall time,
    stick phases[, error bar, near_jump])): the 1-D values in the order of ``axes``, a
    grid's points in C order (:func:`grid_points`)."""
    if grid:
        shape = tuple(len(a) for a in axes.values())
        keys = grid_points(axes)
        pts = np.array(keys, dtype=float).reshape(shape + (len(axes),))
    else:
        shape = (len(axes[param]),)
        keys = [float(v) for v in axes[param]]
        pts = np.asarray(axes[param], dtype=float)

    def col(j, dtype=float):
        return np.array([rows[k][j] for k in keys], dtype=dtype).reshape(shape)

    errors: Any = col(1, object) if grid else [rows[k][1] for k in keys]
    return SweepResult(param=param, values=pts, stop_times=col(0), errors=errors,
                       wall_times=col(2), stick_phases=col(3),
                       stop_time_errors=col(4) if error_bars else None,
                       near_jump=col(5, bool) if error_bars else None, axes=dict(axes),
                       meta=meta)


def _show_point(names: list[str], pt: float | tuple) -> str:
    vals = pt if isinstance(pt, tuple) else (pt,)
    return ", ".join(f"{n} = {v!r}" for n, v in zip(names, vals))


def load_sweep(path: str | Path) -> SweepResult:
    """A :class:`SweepResult` from a NetCDF file of :meth:`SweepResult.to_netcdf` or a sweep
    CSV file (:mod:`brake_mol.sweep_file`). NetCDF needs the optional extra
    ``brake-mol[dask]``."""
    from .sweep_io import load_sweep as _load

    return _load(path)
