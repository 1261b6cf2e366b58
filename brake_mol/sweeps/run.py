"""Parameter sweeps of the stopping time (the paper's Figures 9 and 10), resumable.

>>> res = bm.sweep(bm.Scene.paper_example(3), "p_star", np.linspace(10, 500, 200),
...                workers=2, out="fig9.csv", rtol=1e-7)
>>> res.values, res.stop_times, res.failures

Every point's result or failure is kept. With ``out``, each finished point is appended to the
CSV file at once (flushed and fsynced), so a killed sweep loses at most the points it was
computing, and a rerun with the same file resumes where it stopped.

The file (fingerprint, format, loaders) is :mod:`brake_mol.sweeps.file`; the worker processes
:mod:`brake_mol.sweeps.workers`.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from brake_mol.errors import FAILURE_CODES, Interrupted, SceneError
from brake_mol.scene.scene import Scene
from brake_mol.sweeps.file import (
    FORMAT,
    SweepFile,
    digest,
    file_columns,
    file_text,
    header_lines,
    read_sweep_file,
    row_text,
    sweep_description,
    sweep_fingerprint,
    write_atomic,
)
from brake_mol.sweeps.mismatch import check_file
from brake_mol.sweeps.progress_bar import SweepProgress as _Progress
from brake_mol.sweeps.result import SweepResult, grid_points, load_sweep, result_from_rows
from brake_mol.sweeps.workers import failed_row, point_scene, point_task, warm_task

__all__ = [
    "sweep",
    "SweepResult",
    "sweep_fingerprint",
    "sweep_description",
    "read_sweep_file",
    "SweepFile",
    "FORMAT",
    "load_sweep",
]  # the last five re-exported for old imports

_ON_MISMATCH = ("error", "overwrite")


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
            from brake_mol.scene.fields import suggest

            raise SceneError(
                f"sweep: unknown scene field {name!r}"
                f"{suggest(str(name), list(Scene.__dataclass_fields__))}"
            )
        if isinstance(vals, (str, bytes)):
            raise SceneError(f"{where} = {vals!r}: must be a sequence of numbers, not text")
        try:
            arr = np.asarray(vals, dtype=float)
        except (TypeError, ValueError):
            raise SceneError(f"{where} = {vals!r}: must be a sequence of numbers") from None
        if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
            raise SceneError(f"{where}: must be a non-empty 1-D sequence of finite numbers")
        if grid and len(set(arr.tolist())) != arr.size:
            raise SceneError(
                f"{where}: a grid axis holds each value once (repeated: "
                f"{sorted({v for v in arr.tolist() if arr.tolist().count(v) > 1})})"
            )
        axes[str(name)] = arr
    return axes


def sweep(
    scene: Scene,
    param: str | Mapping[str, Sequence[float]],
    values: Sequence[float] | None = None,
    method: str = "ida",
    *,
    engine: str = "local",
    scheduler: Any = None,
    security: Any = None,
    workers: int = 1,
    out: str | Path | None = None,
    progress: bool = True,
    error_bars: bool = False,
    on_mismatch: str = "error",
    retry_failed: bool = True,
    **options: Any,
) -> SweepResult:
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
        Passed to :func:`stopping_time` with ``options`` (e.g. ``rtol``; ``t_end`` caps each
        point's query, which otherwise runs until the wheel stops:
        :mod:`brake_mol.solvers.horizon`).
    engine : {"local", "dask"}
        Where the points run: this machine's processes (``workers``; default), or a Dask
        cluster (:mod:`brake_mol.parallel.engines`; needs ``pip install 'brake-mol[dask]'``). The
        numbers are the same whatever the engine.
    scheduler : str, path, distributed.Client or None
        With ``engine="dask"``: a scheduler address (``tcp://host:8786``), a scheduler file,
        or a Client; None starts a LocalCluster of ``workers`` processes for this call
        (on 127.0.0.1). A plain-TCP scheduler on another machine is refused: a Dask
        scheduler runs any client's code (:mod:`brake_mol.parallel.security`).
    security : distributed.security.Security, optional
        With ``engine="dask"``: the cluster's TLS certificates
        (:func:`brake_mol.parallel.security.cluster_security`) for a ``tls://`` scheduler.
    workers : int
        Processes (1: in this process) of the local engine, or of the LocalCluster that
        ``engine="dask"`` starts. Local workers die with this process, even if it is
        SIGKILLed.
    out : path, optional
        CSV file (format: see :mod:`brake_mol.sweeps.file`) appended to as points finish; the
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
            raise SceneError(
                "sweep: a grid {field: values} carries its values; give no values argument"
            )
    axes = _axes(param, values)
    grid = len(axes) > 1 or isinstance(param, Mapping)
    pname = ",".join(axes)
    from brake_mol.parallel.executor import check_workers

    workers = check_workers(workers, "sweep: workers")
    from brake_mol.parallel.engines import check_engine

    check_engine(engine, scheduler, security)
    if on_mismatch not in _ON_MISMATCH:
        raise SceneError(f"sweep: on_mismatch = {on_mismatch!r}: must be 'error' or 'overwrite'")
    if scene.omega_prescribed is not None or "omega_prescribed" in axes:
        raise SceneError(
            "sweep: omega_prescribed: a driven wheel does not stop, so it has no "
            "stopping time to sweep (omega_prescribed = None)"
        )
    from brake_mol.physics.scales import extreme_scales
    from brake_mol.solvers import stop_time_scene
    from brake_mol.solvers.registry import check_capabilities, check_options

    query = stop_time_scene(scene, method)  # a bad method or option fails here, not per point
    info = check_capabilities(method, query)
    own = ("t_end",) + (("refine", "tighten") if error_bars else ())
    check_options(method, query, {k: v for k, v in options.items() if k not in own})
    if options.get("t_end") is not None:
        scene.replace(t_end=options["t_end"])  # checked once: each point's query stops there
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
            raise SceneError(
                f"sweep: {_show_point(names, pt)}: the scene has scales no "
                f"integrator resolves: {'; '.join(extremes)}"
            )
    path = Path(out) if out is not None else None
    if path is not None:
        from brake_mol.paths import check_writable

        check_writable("sweep: out", path)
    from brake_mol.sweeps.lock import owning

    with owning(path):  # one sweep per out file (a second one is refused in one line)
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
                        warnings.warn(
                            f"{path}: dropped {len(dropped)} cut or malformed line(s) "
                            f"({shown}{more}); their points are recomputed",
                            RuntimeWarning,
                            stacklevel=2,
                        )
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
            plan = f"{n_total} to compute" + (
                f" ({n_retried} failed ones again)" if n_retried else ""
            )
            if path is not None:
                plan = f"{n_from_file} from {path}, {plan}"
            if engine == "local" and workers > 1 and n_total > 1:
                plan += f" on {min(workers, n_total)} workers"
            shape = "x".join(str(len(a)) for a in axes.values())
            bar.line(
                f"sweep {pname}: {len(distinct)} points{f' ({shape})' if grid else ''}, {plan}"
            )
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
        cut = False  # Ctrl-C: the points computed are kept (file and result), then Interrupted
        try:
            if todo:
                from brake_mol.parallel.executor import Lost, executor

                shared = (scene, pname, method, options, error_bars)
                with executor(
                    engine,
                    workers,
                    scheduler,
                    shared=shared,
                    warm=warm_task,
                    tasks=len(todo),
                    security=security,
                ) as ex:
                    if engine == "dask":
                        where = ex.where
                        if bar is not None:
                            bar.line(
                                f"sweep {pname}: on Dask ({where}, {ex.workers} worker"
                                f"{'s' if ex.workers != 1 else ''}; the first points wait "
                                "for the workers to load the kernels)"
                            )
                    for i, res in ex.run(point_task, todo):
                        record(
                            failed_row(todo[i], res.why, error_bars)
                            if isinstance(res, Lost)
                            else res
                        )
            ok = True
        except KeyboardInterrupt:
            cut = True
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
    from brake_mol._version import __version__

    try:
        toml = scene.to_toml()
    except SceneError:
        toml = None
    rows = done
    if cut:  # the points not computed: failed with the code "interrupted" (not in the file)
        why = f"[{FAILURE_CODES['interrupted']}] Interrupted: not computed (Ctrl-C)"
        # (every point not in done: a Ctrl-C inside record() can leave one in neither)
        rows = {
            **done,
            **{v: failed_row(v, why, error_bars)[1:] for v in distinct if v not in done},
        }
    res = result_from_rows(
        pname,
        axes,
        rows,
        error_bars,
        grid,
        meta={
            "method": method,
            "options": dict(options),
            "engine": engine,
            "scheduler": where or None,
            "workers": workers,
            "wall_time": time.perf_counter() - t_start,
            "computed": n_total,
            "retried": n_retried,
            "from_file": n_from_file,
            "dropped_lines": len(dropped),
            "fingerprint": fingerprint,
            "description": description,
            "out": str(path) if path is not None else None,
            "scene_toml": toml,
            "brake_mol": __version__,
            "error_bars": bool(error_bars),
            "interrupted": cut,
        },
    )
    if cut:
        kept = (
            f"; they are in {path}: the same sweep with out={str(path)!r} resumes from them"
            if path is not None
            else " (give out=FILE to keep the points of a long sweep across runs)"
        )
        raise Interrupted(
            f"sweep {pname} interrupted (Ctrl-C): {n_done} of {n_total} points computed"
            f"{kept}; exc.result holds them",
            partial=res,
        ) from None
    return res


def _show_point(names: list[str], pt: float | tuple) -> str:
    vals = pt if isinstance(pt, tuple) else (pt,)
    return ", ".join(f"{n} = {v!r}" for n, v in zip(names, vals))
