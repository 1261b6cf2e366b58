"""Propagation of input distributions through the model (issue 26): ``bm.propagate``.

>>> from scipy import stats
>>> res = bm.propagate(bm.Scene.paper_example(3), {"p_star": stats.norm(200, 10),
...                    "lambda1": stats.uniform(0.35, 0.1)}, outputs=("stop_time",), n=256)
>>> print(res.summary())          # median, 68 % and 95 % intervals, the sampling error

The points are drawn reproducibly (``seed``) by scrambled Sobol, Latin hypercube or Monte
Carlo sampling, run on the execution layer of the sweeps (this process, local processes or a
Dask cluster: :mod:`brake_mol.parallel.executor`), and, with ``out=FILE``, stored as they
arrive in a CSV file that carries the fingerprint of everything that sets the numbers: a cut
run resumes from it (its points are not recomputed), a file of another propagation is refused
in one line.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from brake_mol.errors import Interrupted, SceneError
from brake_mol.scene.scene import Scene
from brake_mol.uncertainty.inputs import SAMPLINGS, check_inputs, check_outputs, sample_points
from brake_mol.uncertainty.result import Propagation

__all__ = ["propagate", "run_points", "FORMAT"]

#: The layout of a propagation file (part of its fingerprint).
FORMAT = 1
_MAGIC = "# brake_mol propagation"


def _description(scene, blocks, names, outputs, n, sampling, seed, method, options) -> dict:
    import tomllib

    from brake_mol._version import __version__
    from brake_mol.sweeps.file import _plain

    if scene.friction_law is not None or not isinstance(scene.p_star, float):
        if "p_star" not in names or scene.friction_law is not None:
            raise SceneError(
                "propagate: out= needs a scene without Python code (friction_law, a p_star "
                "function): its points could not be checked when resumed"
            )
    base = scene.replace(**{nm: getattr(scene, nm) for nm in names if nm != "p_star"})
    record = tomllib.loads(base.to_toml()) if isinstance(base.p_star, float) else {}
    for nm in names:
        record.pop(nm, None)
    return {
        "format": FORMAT,
        "brake_mol": __version__,
        "inputs": {",".join(b.names): b.describe() for b in blocks},
        "outputs": list(outputs),
        "n": int(n),
        "sampling": sampling,
        "seed": int(seed),
        "method": method,
        "options": {k: repr(_plain(v)) for k, v in sorted(options.items())},
        "scene": record,
    }


def _read(path: Path, columns: list[str], fingerprint: str) -> dict[int, tuple]:
    """The rows of a propagation file (index -> (inputs, outputs, failure, wall)), checked
    against this propagation's fingerprint; cut or malformed lines are dropped."""
    lines = path.read_text(encoding="utf-8", errors="replace").split("\n")
    if not lines or lines[0] != ",".join(columns) or _MAGIC not in lines[1:2]:
        raise SceneError(
            f"{path}: not a file of this propagation (its column line or header differs); "
            "give another out= or on_mismatch='overwrite'"
        )
    head = {}
    rows: dict[int, tuple] = {}
    cut = lines[-1] != ""
    body = lines[1:] if cut else lines[1:-1]
    for i, line in enumerate(body):
        if line.startswith("#"):
            key, _, value = line[1:].strip().partition(":")
            head.setdefault(key.strip(), value.strip())
            continue
        if cut and i == len(body) - 1:
            break  # a line cut by a kill: recomputed
        cells = line.split(",")
        if len(cells) != len(columns):
            continue
        try:
            k = int(cells[0])
            nums = [float(c) for c in cells[1:-2]]
            wall = float(cells[-1])
        except ValueError:
            continue
        rows[k] = (nums, cells[-2], wall)
    if head.get("fingerprint") != fingerprint:
        raise SceneError(
            f"{path}: holds a different propagation (fingerprint "
            f"{head.get('fingerprint', 'none')[:12]}…, now {fingerprint[:12]}…: the scene, "
            "inputs, outputs, n, sampling, seed, method or options differ); give another out= "
            "or on_mismatch='overwrite'"
        )
    return rows


def setup_runs(scene, method, outputs, options, seed, on_mismatch, workers):
    """The checks every batch of sample points shares (:func:`propagate`,
    :func:`brake_mol.sensitivity`), before any run: the seed, ``on_mismatch``, the workers
    and the method's options; a ``t_end`` given with a series output becomes the scene's
    horizon. Returns (scene, options, workers)."""
    from brake_mol.parallel.executor import check_workers
    from brake_mol.solvers import stop_time_scene
    from brake_mol.solvers.registry import check_options

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SceneError(f"seed = {seed!r}: must be an integer >= 0")
    if on_mismatch not in ("error", "overwrite"):
        raise SceneError(f"on_mismatch = {on_mismatch!r}: must be 'error' or 'overwrite'")
    workers = check_workers(workers)
    options = dict(options)
    if not set(outputs) <= {"stop_time", "stick_phases"} and options.get("t_end") is not None:
        scene = scene.replace(t_end=options.pop("t_end"))  # the runs' horizon
    query = stop_time_scene(scene, method)
    check_options(method, query, {k: v for k, v in options.items() if k != "t_end"})
    return scene, options, workers


def check_points(scene, names, pts: np.ndarray, who: str) -> None:
    """Every point's scene is valid (each field's smallest and largest drawn value checked),
    or SceneError naming the point."""
    for j, nm in enumerate(names):
        for k in (int(np.argmin(pts[:, j])), int(np.argmax(pts[:, j]))):
            try:
                scene.replace(**dict(zip(names, map(float, pts[k]))))
            except SceneError as exc:
                raise SceneError(f"{who}: point {k} ({nm} = {pts[k, j]:.6g}): {exc}") from None


def propagate(
    scene,
    inputs: dict,
    outputs=("stop_time",),
    *,
    n: int = 256,
    sampling: str = "sobol",
    seed: int = 0,
    method: str = "ida",
    engine: str = "local",
    workers: int = 1,
    scheduler: Any = None,
    out: str | Path | None = None,
    on_mismatch: str = "error",
    progress: bool = True,
    **options: Any,
) -> Propagation:
    """The distribution of ``outputs`` of ``scene`` when ``inputs`` vary.

    Parameters
    ----------
    scene : Scene
        The fixed fields (each point replaces the varied ones).
    inputs : dict
        ``{field: frozen scipy.stats distribution}``, or ``{(f1, f2): multivariate_normal}``
        for correlated normals (:mod:`brake_mol.uncertainty.inputs`).
    outputs : str or sequence of str
        ``stop_time``, ``max:SERIES``, ``end:SERIES``, ``SERIES@T``. With ``stop_time``
        alone each point runs as :func:`brake_mol.stopping_time` (to the stop); with a series
        output each point is a :func:`brake_mol.simulate` run to the scene's t_end (T* is then
        inf for a wheel not stopped by it). The friction follows stop-time queries ("auto":
        the exact inclusion with ida).
    n : int
        Points (a power of 2 for Sobol).
    sampling : {"sobol", "lhs", "mc", "first-order"}
        How the points are drawn; "first-order": none — the delta method, the outputs'
        means and standard deviations from their derivatives at the inputs' means (one
        forward-sensitivity run; outputs ``stop_time``, ``max:tip_temperature``,
        ``end:wear``; returns a :class:`~brake_mol.uncertainty.first_order.FirstOrderPropagation`).
    seed : int
        The same seed draws the same points (on every engine).
    method, **options
        The runs' method and options (``rtol``, ``t_end``, …).
    engine, workers, scheduler
        Where the points run (as for :func:`brake_mol.sweep`).
    out : path, optional
        A CSV file the points are stored in as they arrive; rerunning the same propagation
        resumes from it.
    on_mismatch : {"error", "overwrite"}
        What to do with an ``out`` file of another propagation.

    Returns
    -------
    Propagation (FirstOrderPropagation for ``sampling="first-order"``)

    Raises
    ------
    SceneError
        Bad input, in one line (a field that cannot vary, a distribution with mass outside
        its field's range, an unknown output, …).
    Interrupted
        Ctrl-C: ``exc.partial`` holds the points computed (and ``out`` keeps them).
    """
    if not isinstance(scene, Scene):
        raise SceneError(f"scene must be a brake_mol.Scene, got {type(scene).__name__}")
    blocks = check_inputs(scene, inputs)
    outputs = check_outputs(outputs)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise SceneError(f"n = {n!r}: must be an integer >= 2")
    if sampling not in SAMPLINGS:
        raise SceneError(f"sampling = {sampling!r}: must be one of {', '.join(SAMPLINGS)}")
    if sampling == "first-order":
        from brake_mol.uncertainty.first_order import first_order

        return first_order(scene, blocks, outputs, method, dict(options))
    scene, options, workers = setup_runs(
        scene, method, outputs, options, seed, on_mismatch, workers
    )
    names = tuple(nm for b in blocks for nm in b.names)
    pts = sample_points(blocks, int(n), sampling, int(seed))
    check_points(scene, names, pts, "propagate")
    desc = None
    if out is not None:
        desc = _description(scene, blocks, names, outputs, n, sampling, seed, method, options)
    meta = {
        "sampling": sampling,
        "seed": int(seed),
        "inputs": [b.describe() for b in blocks for _ in b.names],
    }
    return run_points(
        scene, names, pts, outputs, method, options, engine=engine, workers=workers,
        scheduler=scheduler, out=out, on_mismatch=on_mismatch, progress=progress,
        description=desc, meta=meta,
    )  # fmt: skip


def run_points(
    scene,
    names: tuple[str, ...],
    pts: np.ndarray,
    outputs: tuple[str, ...],
    method: str,
    options: dict,
    *,
    engine: str = "local",
    workers: int = 1,
    scheduler: Any = None,
    out: str | Path | None = None,
    on_mismatch: str = "error",
    progress: bool = True,
    description: dict | None = None,
    meta: dict | None = None,
) -> Propagation:
    """Run the given points (rows of ``pts``, the values of ``names``) and collect their
    outputs, with the file, the resume and Ctrl-C of :func:`propagate` (which draws them;
    :func:`brake_mol.sensitivity` gives Saltelli's design)."""
    from brake_mol.parallel.executor import Lost, executor

    n = len(pts)
    columns = ["sample", *names, *outputs, "failure", "wall_time"]
    path = Path(out) if out is not None else None
    done: dict[int, tuple] = {}
    fingerprint = None
    if path is not None:
        from brake_mol.paths import check_writable

        check_writable("propagate: out", path)
        text = json.dumps(description, sort_keys=True, separators=(",", ":"))
        fingerprint = hashlib.sha256(text.encode()).hexdigest()
        if path.exists() and path.stat().st_size:
            try:
                done = _read(path, columns, fingerprint)
            except SceneError:
                if on_mismatch == "error":
                    raise
                done = {}
        # a point of the file counts only where its inputs are the ones drawn now
        done = {
            k: r
            for k, r in done.items()
            if 0 <= k < n and np.array_equal(np.array(r[0][: len(names)]), pts[k])
        }
    header = [_MAGIC, f"# format: {FORMAT}", f"# fingerprint: {fingerprint}"] if fingerprint else []

    def line(k, outs, failure, wall):
        vals = [repr(float(x)) for x in pts[k]] + [repr(float(x)) for x in outs]
        return ",".join([str(k), *vals, failure, repr(float(wall))])

    def rewrite():
        from brake_mol.paths import write_text_atomic

        body = [",".join(columns), *header]
        for k in sorted(done):
            nums, failure, wall = done[k]
            body.append(line(k, nums[len(names) :], failure, wall))
        write_text_atomic(path, "\n".join(body) + "\n")

    from brake_mol.sweeps.lock import owning

    todo = [k for k in range(n) if k not in done or done[k][1]]
    n_from_file = n - len(todo)
    t0 = time.perf_counter()
    cut = False
    with owning(path):
        if path is not None:
            rewrite()
        fh = open(path, "a", encoding="utf-8") if path is not None and todo else None
        shared = (scene, names, method, options, outputs)
        last = time.monotonic()
        try:
            if todo:
                from brake_mol.uncertainty.points import point_task, warm_task

                with executor(
                    engine, workers, scheduler, shared=shared, warm=warm_task, tasks=len(todo)
                ) as ex:
                    items = [(k, tuple(pts[k])) for k in todo]
                    for count, (i, r) in enumerate(ex.run(point_task, items), start=1):
                        k = todo[i]
                        if isinstance(r, Lost):
                            r = (k, (math.nan,) * len(outputs), f"[-1] Lost: {r.why}", 0.0)
                        _, outs, failure, wall = r
                        done[k] = ([*pts[k], *outs], failure, wall)
                        if fh is not None:
                            fh.write(line(k, outs, failure, wall) + "\n")
                            fh.flush()
                            os.fsync(fh.fileno())
                        if progress and time.monotonic() - last > 5.0:
                            import sys

                            print(f"propagate: {count}/{len(todo)} points", file=sys.stderr)
                            last = time.monotonic()
        except KeyboardInterrupt:
            cut = True
        finally:
            if fh is not None:
                fh.close()
            if path is not None:
                rewrite()
    keep = sorted(done)
    outs = {
        o: np.array([done[k][0][len(names) + j] for k in keep], dtype=float)
        for j, o in enumerate(outputs)
    }
    res = Propagation(
        names=names,
        inputs=pts[keep],
        outputs=outs,
        failures=[done[k][1] for k in keep],
        wall_times=np.array([done[k][2] for k in keep], dtype=float),
        meta={
            **(meta or {}),
            "method": method,
            "options": options,
            "n": int(n),
            "fingerprint": fingerprint,
            "out": None if path is None else str(path),
            "computed": len(keep) - n_from_file,
            "from_file": n_from_file,
            "wall_time": time.perf_counter() - t0,
            "engine": engine,
            "workers": workers,
            "complete": len(keep) == n,
        },
    )
    if cut:
        raise Interrupted(
            f"propagate interrupted (Ctrl-C) after {len(keep)} of {n} points"
            + (f"; {path} keeps them: the same call resumes" if path is not None else "")
            + "; exc.partial holds them",
            partial=res,
        )
    return res
