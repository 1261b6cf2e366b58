"""The runs of a design (issue 27): each candidate x a scene run for its outputs on an
execution engine, and a file that keeps every evaluation as it arrives.

A design is resumed by replaying it: the optimisers are deterministic for a seed, so the same
call asks for the same candidates in the same order, and each one found in the file (the same
x, bit for bit) is read instead of run. The file carries the fingerprint of everything that
sets the numbers (the scene, the problem, the solver and its options; not the optimiser's
settings, so a larger budget continues a design); a file of another design is refused in
one line.

Robust design (``robust=``): each candidate runs at the same ``n`` parameter points (common
random numbers, drawn once from the fit's covariance or the given distributions), and each
output is its quantile over them — ``q`` for the objectives and the ``<=`` limits, ``1 − q``
for the ``>=`` limits (the side that matters).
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

from brake_mol.errors import SceneError

__all__ = ["Evaluator", "design_task", "FORMAT"]

#: The layout of a design file (part of its fingerprint).
FORMAT = 1
_MAGIC = "# brake_mol design"


def design_task(shared: tuple, item: tuple) -> tuple:
    """``(index, outputs, failure, wall time)`` of one candidate. ``shared`` is (problem,
    solver, options, robust); ``item`` (index, x)."""
    from brake_mol.uncertainty.points import point_task

    problem, solver, options, robust = shared
    k, x = item
    t0 = time.perf_counter()
    try:
        scene = problem.scene_at(np.asarray(x, dtype=float))
    except SceneError as exc:
        return k, (math.nan,) * len(problem.outputs), f"[scene] {exc}", 0.0
    if robust is None:
        _, outs, failure, _ = point_task((scene, (), solver, options, problem.run_outputs), (k, ()))
        return k, outs, failure, time.perf_counter() - t0
    names, points, q, side = robust
    vals = []
    for p in points:
        _, outs, failure, _ = point_task(
            (scene, names, solver, options, problem.run_outputs), (k, tuple(p))
        )
        if failure:
            return k, (math.nan,) * len(problem.outputs), failure, time.perf_counter() - t0
        vals.append(outs)
    v = np.array(vals, dtype=float)
    outs = tuple(
        float(np.quantile(v[:, j], q if side[j] == "high" else 1.0 - q)) for j in range(v.shape[1])
    )
    return k, outs, "", time.perf_counter() - t0


def _warm(shared: tuple) -> Any:
    from brake_mol.uncertainty.points import warm_task

    problem, solver, options, robust = shared
    warm_task((problem.scene, (), solver, options, problem.run_outputs))


class Evaluator:
    """Runs batches of candidates on one engine (opened once for the whole design) and keeps
    them in ``out``.

    Use as a context manager; :meth:`batch` returns the outputs of each x (a dict of the
    problem's output names) with its failure text, from the file where it was already run.
    """

    def __init__(
        self, problem, solver, options, *, engine, workers, scheduler, out, on_mismatch,
        description: dict, robust=None, progress: bool = True, who: str = "design",
        security=None,
    ) -> None:  # fmt: skip
        self.problem, self.solver, self.options = problem, solver, dict(options)
        self.engine, self.workers, self.scheduler = engine, workers, scheduler
        self.robust, self.progress, self.who = robust, progress, who
        self.security = security
        self.path = Path(out) if out is not None else None
        self.columns = [
            "evaluation", *problem.labels, *problem.outputs, "failure", "wall_time",
        ]  # fmt: skip
        text = json.dumps(description, sort_keys=True, separators=(",", ":"), default=repr)
        self.fingerprint = hashlib.sha256(text.encode()).hexdigest()
        self.cache: dict[tuple, tuple] = {}
        self.rows: list[tuple] = []  # (x, outputs, failure, wall, from_file) in order asked
        # every ask is one of: computed now, read from the file (its first ask), or repeated
        # (an x this run asked before: a search can ask for one twice)
        self.computed = self.from_file = self.repeated = 0
        self._asked: set[tuple] = set()
        if self.path is not None:
            from brake_mol.paths import check_writable

            check_writable(f"{who}: out", self.path)
            if self.path.exists() and self.path.stat().st_size:
                try:
                    self.cache = self._read()
                except SceneError:
                    if on_mismatch == "error":
                        raise
                    self.cache = {}
        self._ex = None
        self._fh = None
        self._lock = None

    # -- the file -----------------------------------------------------------------------
    def _read(self) -> dict[tuple, tuple]:
        lines = self.path.read_text(encoding="utf-8", errors="replace").split("\n")
        if not lines or lines[0] != ",".join(self.columns) or _MAGIC not in lines[1:2]:
            raise SceneError(
                f"{self.path}: not a file of this {self.who} (its column line or header "
                "differs); give another out= or on_mismatch='overwrite'"
            )
        head = {}
        for ln in lines[1:4]:
            if ln.startswith("# ") and ": " in ln:
                k, _, v = ln[2:].partition(": ")
                head[k] = v
        if head.get("fingerprint") != self.fingerprint:
            raise SceneError(
                f"{self.path}: a file of another {self.who} (another scene, problem or solver "
                "setting: its fingerprint differs); give another out= or "
                "on_mismatch='overwrite'"
            )
        nx, no = self.problem.dim, len(self.problem.outputs)
        cache = {}
        for ln in lines[4:]:
            parts = ln.split(",")
            if len(parts) != 1 + nx + no + 2:
                continue  # a line cut by a crash
            try:
                x = tuple(float(v) for v in parts[1 : 1 + nx])
                outs = tuple(float(v) for v in parts[1 + nx : 1 + nx + no])
                wall = float(parts[-1])
            except ValueError:
                continue
            failure = parts[-2]
            if not failure:  # failed candidates are run again
                cache[x] = (outs, failure, wall)
        return cache

    def _line(self, i: int, x, outs, failure: str, wall: float) -> str:
        vals = [repr(float(v)) for v in x] + [repr(float(v)) for v in outs]
        return ",".join([str(i), *vals, failure.replace(",", ";").replace("\n", " "), repr(wall)])

    def __enter__(self) -> Evaluator:
        from brake_mol.parallel.executor import executor
        from brake_mol.paths import write_text_atomic
        from brake_mol.sweeps.lock import owning

        if self.path is not None:
            self._lock = owning(self.path)
            self._lock.__enter__()
            head = [
                ",".join(self.columns), _MAGIC, f"# format: {FORMAT}",
                f"# fingerprint: {self.fingerprint}",
            ]  # fmt: skip
            body = [
                self._line(i, x, o, f, w) for i, (x, (o, f, w)) in enumerate(self.cache.items())
            ]
            write_text_atomic(self.path, "\n".join(head + body) + "\n")
            self._fh = open(self.path, "a", encoding="utf-8")
        self._next = len(self.cache)
        shared = (self.problem, self.solver, self.options, self.robust)
        self._ex = executor(
            self.engine, self.workers, self.scheduler, shared=shared, warm=_warm,
            tasks=self.workers, security=self.security,
        )  # fmt: skip
        self._ex.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        try:
            if self._ex is not None:
                self._ex.__exit__(*exc)
        finally:
            if self._fh is not None:
                self._fh.close()
            if self._lock is not None:
                self._lock.__exit__(*exc)

    # -- the runs -----------------------------------------------------------------------
    def batch(self, xs) -> list[tuple[dict, str]]:
        """The outputs ``{name: value}``, failure text and wall time of each x (rows of
        ``xs``)."""
        from brake_mol.parallel.executor import Lost

        xs = [tuple(float(v) for v in x) for x in np.atleast_2d(np.asarray(xs, dtype=float))]
        fresh: dict[tuple, tuple] = {}
        first: dict[tuple, int] = {}  # each x not in the file, run once
        for i, x in enumerate(xs):
            if x not in self.cache:
                first.setdefault(x, i)
        items = [(i, xs[i]) for i in first.values()]
        if items:
            for j, r in self._ex.run(design_task, items):
                i = items[j][0]
                if isinstance(r, Lost):
                    r = (i, (math.nan,) * len(self.problem.outputs), f"[-1] Lost: {r.why}", 0.0)
                _, outs, failure, wall = r
                fresh[xs[i]] = (tuple(outs), failure, wall)
                if self._fh is not None:
                    self._fh.write(self._line(self._next, xs[i], outs, failure, wall) + "\n")
                    self._fh.flush()
                    os.fsync(self._fh.fileno())
                self._next += 1
        result = []
        counted: set[tuple] = set()  # an x asked twice in one batch is computed once
        for x in xs:
            read = False
            if x in fresh and x not in counted:
                outs, failure, wall = fresh[x]
                self.computed += 1
                counted.add(x)
                if not failure:
                    self.cache[x] = (outs, failure, wall)
            else:  # the file's row on its first ask, else a repeat
                outs, failure, wall = fresh[x] if x in fresh else self.cache[x]
                read = x not in fresh and x not in self._asked
                self.from_file += read
                self.repeated += not read
            self._asked.add(x)
            self.rows.append((x, outs, failure, wall, read))
            result.append((dict(zip(self.problem.outputs, map(float, outs))), failure, wall))
        return result


def description(problem, solver: str, options: dict, robust) -> dict:
    """Everything that sets the numbers of an evaluation (its file's fingerprint): the
    scene, the problem, the solver and its options, the robust points. Not the optimiser's
    settings: the file is a cache of runs, so a rerun with a larger budget (or another
    optimiser, or a polish) reuses every run it asks for again."""
    import tomllib

    from brake_mol._version import __version__
    from brake_mol.sweeps.file import _plain

    scene = problem.scene
    if scene.friction_law is not None:
        raise SceneError("out= needs a scene without Python code (friction_law)")
    fixed = scene
    if "p_star" in problem.names or not isinstance(scene.p_star, (float, int)):
        if "p_star" not in problem.names:
            raise SceneError("out= needs a p_star that is a number or a table, not a function")
        fixed = scene.replace(p_star=0.0)
    record = tomllib.loads(fixed.to_toml())
    for nm in problem.names:
        record.pop(nm, None)
    return {
        "format": FORMAT,
        "brake_mol": __version__,
        "problem": problem.describe(),
        "solver": solver,
        "options": {k: repr(_plain(v)) for k, v in sorted(options.items())},
        "robust": None
        if robust is None
        else repr(robust[0]) + repr(np.asarray(robust[1]).tolist()) + repr(robust[2:]),
        "scene": record,
    }
