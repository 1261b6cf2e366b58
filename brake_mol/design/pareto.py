"""Multi-objective braking design (issue 27): ``bm.pareto``, the front between stopping
fast, staying cool and wearing little.

>>> front = bm.pareto(scene, vary={"p_star": bm.Schedule(knots=4, bounds=(0, 300),
...                   horizon=4.0)}, objectives=("stop_time", "max_tip_temperature"),
...                   population=40, generations=30, engine="dask", workers=2)
>>> front.to_netcdf("front.nc"); front.plot("front.png")

NSGA-II (`pymoo`, the ``[design]`` extra) on x scaled to the unit cube, with the limits of
``subject_to`` as its inequality constraints (feasibility first, then the constraint
violation, as in Deb's rules). Each generation's candidates run at once on the engine, and
every evaluation is kept in ``out`` (the same call resumes from it:
:mod:`brake_mol.design.evaluate`).

The front reported is the non-dominated set of every feasible candidate evaluated (not only
the last population). Each of its points is then run again on its own, with the tolerance
tightened as well (:func:`brake_mol.design.result.run_outputs`): the rerun must reproduce
the objectives within their error bars (``reproduced``), a point whose limits break in the
tightened run is dropped, and the rest is filtered for dominance again, so no dominated
point remains.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from brake_mol.design.optimize import _int, open_search
from brake_mol.design.problem import make_problem
from brake_mol.errors import Interrupted, SceneError

__all__ = ["pareto", "ParetoResult", "nondominated"]

#: The objective values of a failed run (NSGA-II needs numbers).
_FAILED = 1e12


def nondominated(F: np.ndarray) -> np.ndarray:
    """The indices of the rows of ``F`` (minimised) that no other row dominates (of equal
    rows, the first)."""
    F = np.asarray(F, dtype=float)
    keep = []
    for i in range(len(F)):
        dominated = np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)
        same_before = np.all(F[:i] == F[i], axis=1)
        if not dominated.any() and not same_before.any():
            keep.append(i)
    return np.array(keep, dtype=int)


@dataclass
class ParetoResult:
    """The Pareto front of a design.

    Attributes
    ----------
    x : ndarray (points, dim)
        The design vectors of the front, sorted by the first objective.
    outputs, errors : dict of ndarray
        Each output (the objectives, then the limits) per point, and its tolerance error bar.
    reproduced : ndarray of bool
        The point's objectives reproduced by a run of its own, within their error bars.
    history : list of dict
        Every evaluation (as :attr:`DesignResult.history`).
    """

    problem: Any
    x: np.ndarray
    outputs: dict
    errors: dict
    reproduced: np.ndarray
    history: list
    dropped: int = 0
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.x)

    @property
    def objectives(self) -> tuple[str, ...]:
        return self.problem.objectives

    def scene(self, i: int):
        """The scene of the front's point ``i``."""
        return self.problem.scene_at(self.x[i])

    def to_xarray(self):
        """The front as an :class:`xarray.Dataset` (dimension ``point``): each component of x,
        each output and its ``_error``, ``reproduced``; the problem in its attributes."""
        from brake_mol.extras import need_extra

        xr = need_extra("ParetoResult.to_xarray", module="xarray")
        data = {}
        for j, lab in enumerate(self.problem.labels):
            data[lab.replace("[", "_").replace("]", "")] = ("point", self.x[:, j])
        for o in self.problem.outputs:
            safe = o.replace(":", "_").replace("@", "_at_")
            data[safe] = ("point", self.outputs[o], {"long_name": o})
            data[safe + "_error"] = (
                "point", self.errors[o], {"long_name": f"tolerance error bar of {o}"},
            )  # fmt: skip
        data["reproduced"] = ("point", self.reproduced.astype("i1"))
        p = self.problem
        attrs = {
            "title": "brake_mol Pareto front",
            "objectives": ", ".join(p.objectives),
            "constraints": "; ".join(f"{n} {op} {lim:g}" for n, op, lim in p.constraints),
            "design_vector": ", ".join(p.labels),
            "lower": ", ".join(f"{v:g}" for v in p.lower),
            "upper": ", ".join(f"{v:g}" for v in p.upper),
            "evaluations": len(self.history),
            "dropped_in_verification": self.dropped,
            **{k: str(v) for k, v in self.meta.items() if k in ("method", "population",
               "generations", "seed", "solver", "engine", "workers", "wall_time")},
        }  # fmt: skip
        if p.schedule is not None:
            attrs["schedule_times"] = ", ".join(f"{t:g}" for t in p.schedule.t)
        return xr.Dataset(data, coords={"point": np.arange(len(self))}, attrs=attrs)

    def to_netcdf(self, path) -> Path:
        """The front as NetCDF (h5netcdf)."""
        path = Path(path)
        self.to_xarray().to_netcdf(path, engine="h5netcdf")
        return path

    def summary(self) -> str:
        p = self.problem
        m = self.meta
        lines = [
            f"Pareto front of {', '.join(p.objectives)}: {len(self)} points from "
            f"{len(self.history)} evaluations ({m.get('wall_time', math.nan):.1f} s); "
            f"{int(self.reproduced.sum())} of {len(self)} reproduced within their error bars"
            + (f"; {self.dropped} dropped (a limit broke when verified)" if self.dropped else "")
        ]
        for i in range(len(self)):
            vals = ", ".join(
                f"{o} = {self.outputs[o][i]:.5g} ± {self.errors[o][i]:.2g}" for o in p.objectives
            )
            lines.append(f"  {i}: {vals}")
        return "\n".join(lines)

    def plot(self, path=None):
        """The front in the plane of the first two objectives (the third as colour), over
        every feasible candidate evaluated."""
        import matplotlib.pyplot as plt

        from brake_mol.plotting import _finish

        p = self.problem
        o0, o1 = p.objectives[0], p.objectives[1]
        fig, ax = plt.subplots(figsize=(7, 4.6))
        feas = [r for r in self.history if r["violation"] == 0]
        if feas:
            ax.plot(
                [r["outputs"][o0] for r in feas], [r["outputs"][o1] for r in feas], ".",
                color="0.75", ms=3, label="feasible candidates", zorder=1,
            )  # fmt: skip
        c = self.outputs[p.objectives[2]] if len(p.objectives) > 2 else None
        ax.errorbar(
            self.outputs[o0], self.outputs[o1], xerr=self.errors[o0], yerr=self.errors[o1],
            fmt="none", ecolor="k", lw=0.8, zorder=2,
        )  # fmt: skip
        sc = ax.scatter(
            self.outputs[o0], self.outputs[o1], c=c if c is not None else "tab:blue",
            cmap="viridis", s=28, zorder=3, label="front",
        )  # fmt: skip
        if c is not None:
            cb = fig.colorbar(sc, ax=ax)
            cb.set_label(p.objectives[2].replace("_", " "))
        ax.set_xlabel(o0.replace("_", " "))
        ax.set_ylabel(o1.replace("_", " "))
        ax.set_title(
            f"Pareto front: {len(self)} points, {len(self.history)} evaluations "
            f"(NSGA-II, population {self.meta.get('population')})",
            fontsize=9,
        )
        ax.legend(fontsize=7)
        fig.tight_layout()
        _finish(fig, path, 110)
        return fig


def pareto(
    scene,
    vary: dict,
    objectives=("stop_time", "max_tip_temperature"),
    subject_to: dict | None = None,
    *,
    population: int = 40,
    generations: int = 30,
    solver: str = "ida",
    engine: str = "local",
    workers: int = 1,
    scheduler: Any = None,
    security: Any = None,
    seed: int = 0,
    robust: dict | None = None,
    out: str | Path | None = None,
    on_mismatch: str = "error",
    progress: bool = True,
    **options: Any,
) -> ParetoResult:
    """The Pareto front of ``objectives`` (all minimised) within ``subject_to``.

    Parameters
    ----------
    scene, vary, subject_to, solver, engine, workers, scheduler, security, seed, robust,
    out, on_mismatch, progress, **options
        As for :func:`brake_mol.design`.
    objectives : sequence of str
        Two or three outputs (``stop_time``, ``max_tip_temperature``, ``wear``, …).
    population, generations : int
        NSGA-II's population and its number of generations: population × generations
        evaluations, and two runs per front point to verify it.

    Returns
    -------
    ParetoResult
        ``.outputs``, ``.errors``, ``.x``, ``.to_xarray()``, ``.to_netcdf()``, ``.plot()``.
    """
    from brake_mol.extras import need_extra

    who = "pareto"
    objectives = (objectives,) if isinstance(objectives, str) else tuple(objectives)
    if not 2 <= len(objectives) <= 3:
        raise SceneError(
            f"pareto: objectives = {objectives!r}: two or three outputs (one: bm.design)"
        )
    problem = make_problem(scene, vary, objectives, subject_to, who)
    population = _int("pareto: population", population, 4)
    generations = _int("pareto: generations", generations, 1)
    need_extra("bm.pareto", module="pymoo", extra="design")
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.evaluator import Evaluator as PymooEvaluator
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.problems.static import StaticProblem

    nc = len(problem.constraints)
    box = PymooProblem(n_var=problem.dim, n_obj=len(objectives), n_ieq_constr=nc, xl=0.0, xu=1.0)
    optimizer = {"method": "nsga2", "population": population, "generations": generations,
                 "seed": int(seed)}  # fmt: skip
    search = open_search(
        problem, who, population * generations + 1, solver, options, engine=engine,
        workers=workers, scheduler=scheduler, security=security, seed=seed, robust=robust,
        out=out, on_mismatch=on_mismatch, progress=progress,
    )  # fmt: skip
    ev, run, searched = search.ev, search.run, search.searched
    algorithm = NSGA2(pop_size=population)
    algorithm.setup(box, termination=("n_gen", generations), seed=int(seed) + 1, verbose=False)
    cut = False
    with ev:
        try:
            g = 0
            while algorithm.has_next():
                pop = algorithm.ask()
                us = pop.get("X")
                run.evaluate(us, "nsga2", g)
                rows = run.history[-len(us) :]
                F = np.array(
                    [[_num(r["outputs"][o], r["failure"]) for o in objectives] for r in rows]
                )
                if nc:
                    G = np.array([_constraint_values(searched, r) for r in rows])
                    static = StaticProblem(box, F=F, G=G)
                else:
                    static = StaticProblem(box, F=F)
                PymooEvaluator().eval(static, pop)
                algorithm.tell(infills=pop)
                g += 1
            front = _verified_front(problem, run.history, solver, options, search.robust)
        except KeyboardInterrupt:
            cut = True
    meta = {**optimizer, **search.meta()}
    if cut:
        raise Interrupted(
            f"pareto interrupted (Ctrl-C) after {run.used} evaluations"
            + (f"; {out} keeps them: the same call resumes" if out is not None else ""),
            partial=None,
        )
    x, outs, errs, reproduced, dropped = front
    return ParetoResult(problem, x, outs, errs, reproduced, run.history, dropped, meta)


def _num(v: float, failure: str) -> float:
    return _FAILED if failure or not math.isfinite(v) else float(v)


def _constraint_values(problem, row) -> list[float]:
    """NSGA-II's inequality constraints (≤ 0 inside): the relative excess of each limit, a
    large number for a failed run (it needs numbers)."""
    if row["failure"]:
        return [_FAILED] * len(problem.constraints)
    return [min(e, _FAILED) for e in problem.excesses(row["outputs"])]


def _verified_front(problem, history, solver, options, robust):
    from brake_mol.design.result import run_outputs

    objs = problem.objectives
    feas = [r for r in history if r["violation"] == 0 and not r["failure"]]
    if not feas:
        raise SceneError(
            "pareto: no feasible candidate: every one broke a limit or failed (loosen "
            "subject_to, or widen the bounds)"
        )
    F = np.array([[r["outputs"][o] for o in objs] for r in feas])
    cand = [feas[i] for i in nondominated(F)]
    kept, dropped = [], 0
    for r in cand:
        y, err, yt = run_outputs(problem, problem.scene_at(r["x"]), solver, options)
        if robust is not None:
            y, yt = dict(r["outputs"]), {}
        if problem.violation(y) > 0 or (yt and problem.violation(yt) > 0):
            dropped += 1
            continue
        same = all(
            abs(y[o] - r["outputs"][o]) <= max(err[o], 1e-12 * max(abs(y[o]), 1.0)) for o in objs
        )
        kept.append((r, y, err, same))
    if not kept:
        raise SceneError("pareto: every front point broke a limit when verified")
    F = np.array([[k[1][o] for o in objs] for k in kept])
    kept = [kept[i] for i in nondominated(F)]
    kept.sort(key=lambda k: k[1][objs[0]])
    x = np.array([k[0]["x"] for k in kept])
    outs = {o: np.array([k[1][o] for k in kept]) for o in problem.outputs}
    errs = {o: np.array([k[2][o] for k in kept]) for o in problem.outputs}
    reproduced = np.array([k[3] for k in kept], dtype=bool)
    return x, outs, errs, reproduced, dropped
