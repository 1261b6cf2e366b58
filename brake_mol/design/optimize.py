"""Single-objective braking design (issue 27): ``bm.design``.

>>> s = bm.Schedule(knots=6, bounds=(0.0, 300.0), horizon=4.0)
>>> best = bm.design(bm.Scene.paper_example(3), vary={"p_star": s}, minimize="stop_time",
...                  subject_to={"max_tip_temperature": ("<=", 2.0)}, budget=300)
>>> print(best.summary()); best.plot("design.png")

The optimisers are global and derivative free, so that the jumps of T* (where the number of
stick phases changes) do not trap them: CMA-ES (``method="cmaes"``, the `cma` package) or
differential evolution (``method="de"``, :func:`scipy.optimize.differential_evolution`), on
x scaled to the unit cube (CMA-ES restarted from the best with twice the population while
budget is left: IPOP), optionally polished by a compass search (``polish=True``: the
2·dim neighbours of the best at once, the step halved until 1e-4). The limits are handled by
feasibility first (Deb's rules): every feasible candidate ranks before every infeasible one,
the infeasible by their violation, so an infeasible design is never preferred to a feasible
one; a failed run or a wheel that did not stop is infeasible.

The result is verified: the best candidate is run again with the tolerance tightened 10×
(:func:`brake_mol.estimate.companion_options`), which gives each output its error bar; a
candidate whose limits do not also hold in that run is not reported feasible (the next best
is verified instead). Every evaluation is kept in ``out`` as it arrives, and the same call
resumes from it (:mod:`brake_mol.design.evaluate`).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from brake_mol.design.problem import make_problem
from brake_mol.design.result import DesignResult, search_limits, verify
from brake_mol.errors import Interrupted, SceneError

__all__ = ["design", "OPTIMIZERS", "penalised"]

#: The global optimisers.
OPTIMIZERS = ("cmaes", "de")
#: Where the infeasible candidates rank: above every feasible objective value.
INFEASIBLE = 1e12


def penalised(objective: float, violation: float) -> float:
    """The ranking value of a candidate (feasibility first): the objective when feasible,
    else INFEASIBLE + the violation (a failed run: INFEASIBLE²)."""
    if violation == 0.0 and math.isfinite(objective):
        return float(objective)
    return INFEASIBLE * INFEASIBLE if not math.isfinite(violation) else INFEASIBLE + violation


def _int(name: str, v: Any, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
        raise SceneError(f"{name} = {v!r}: must be an integer >= {lo}")
    return int(v)


def check_run_settings(problem, solver, options, engine, workers, seed, on_mismatch, who):
    """The solver and its options, the engine and the seed, checked before any run; the
    workers as an int."""
    from brake_mol.parallel.engines import check_engine
    from brake_mol.parallel.executor import check_workers
    from brake_mol.solvers import stop_time_scene
    from brake_mol.solvers.registry import check_options

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SceneError(f"{who}: seed = {seed!r}: must be an integer >= 0")
    if on_mismatch not in ("error", "overwrite"):
        raise SceneError(f"{who}: on_mismatch = {on_mismatch!r}: must be 'error' or 'overwrite'")
    check_engine(engine, None, None)
    workers = check_workers(workers)
    check_options(solver, stop_time_scene(problem.scene, solver), options)
    return workers


@dataclass
class Search:
    """What :func:`design` and :func:`brake_mol.pareto` share: the evaluator (the engine
    and the file), the bookkeeping of the runs on the limits moved inside by their safety
    margins (:func:`~brake_mol.design.result.search_limits`), and the robust points."""

    ev: Any
    run: Any
    searched: Any
    safety: dict
    robust: Any
    settings: dict
    t0: float

    def meta(self) -> dict:
        """The run's record: the solver, the engine, the file, what was computed."""
        ev = self.ev
        return {
            **self.settings,
            "computed": ev.computed,
            "from_file": ev.from_file,
            "repeated": ev.repeated,
            "fingerprint": ev.fingerprint if self.settings["out"] else None,
            "wall_time": time.perf_counter() - self.t0,
            "safety": self.safety,
        }


def open_search(
    problem, who, budget, solver, options, *, engine, workers, scheduler, security, seed,
    robust, out, on_mismatch, progress,
) -> Search:  # fmt: skip
    """Check the run settings and the robust spec, and set up the evaluator and the runs'
    bookkeeping (nothing runs but the start design's tolerance companion)."""
    from brake_mol.design.evaluate import Evaluator, description
    from brake_mol.design.robust import robust_points

    workers = check_run_settings(problem, solver, options, engine, workers, seed, on_mismatch, who)
    spec = robust_points(problem, robust, who)
    desc = description(problem, solver, options, spec) if out else {}
    t0 = time.perf_counter()
    ev = Evaluator(
        problem, solver, options, engine=engine, workers=workers, scheduler=scheduler,
        out=out, on_mismatch=on_mismatch, description=desc, robust=spec,
        progress=progress, who=who, security=security,
    )  # fmt: skip
    searched, safety = search_limits(problem, solver, options)
    settings = {
        "solver": solver, "options": dict(options), "engine": engine, "workers": workers,
        "out": None if out is None else str(out),
    }  # fmt: skip
    run = _Run(searched, ev, budget, progress, who)
    return Search(ev, run, searched, safety, spec, settings, t0)


class _Run:
    """The bookkeeping of one optimisation: every candidate's ranking value, the best so far,
    the budget and the progress line."""

    def __init__(self, problem, ev, budget, progress, who):
        self.problem, self.ev, self.budget, self.who = problem, ev, budget, who
        self.progress = progress
        self.history: list[dict] = []
        self.best: dict | None = None
        self.last = time.monotonic()

    @property
    def used(self) -> int:
        return len(self.history)

    def evaluate(self, us, stage: str, generation: int) -> list[float]:
        p = self.problem
        xs = [p.repair(p.x_of(u)) for u in us]
        out = []
        for x, (vals, failure, wall) in zip(xs, self.ev.batch(xs)):
            viol = math.inf if failure else p.violation(vals)
            f = vals[p.objectives[0]]
            row = {
                "evaluation": len(self.history),
                "stage": stage,
                "generation": generation,
                "x": np.asarray(x),
                "outputs": vals,
                "failure": failure,
                "violation": viol,
                "fitness": penalised(f, viol),
                "wall_time": wall,
            }
            self.history.append(row)
            if self.best is None or row["fitness"] < self.best["fitness"]:
                self.best = row
            out.append(row["fitness"])
        if self.progress and time.monotonic() - self.last > 5.0:
            b = self.best
            what = (
                f"best {p.objectives[0]} = {b['outputs'][p.objectives[0]]:.5g} (feasible)"
                if b["violation"] == 0
                else f"no feasible design yet (least violation {b['violation']:.3g})"
            )
            print(f"{self.who}: {self.used}/{self.budget} evaluations, {what}", file=sys.stderr)
            self.last = time.monotonic()
        return out


def _cmaes(run: _Run, u0, sigma0, population, seed):
    from brake_mol.extras import need_extra

    cma = need_extra("method='cmaes'", module="cma", extra="design")
    opts = {
        "bounds": [0.0, 1.0],
        "seed": int(seed) + 1,  # cma: seed 0 is "from the clock"
        "verbose": -9,
        "tolx": 1e-5,
        "tolfun": 1e-9,
        "tolflatfitness": 3,
        "verb_log": 0,  # no outcmaes/ files
        "verb_disp": 0,
    }
    g, restart, start = 0, 0, list(u0)
    while run.used + population <= run.budget:
        es = cma.CMAEvolutionStrategy(start, sigma0, dict(opts, popsize=population))
        while not es.stop() and run.used + population <= run.budget:
            us = es.ask()
            es.tell(us, run.evaluate(us, f"cmaes{restart}" if restart else "cmaes", g))
            g += 1
        # IPOP: converged with budget left, restart from the best with twice the population
        # (a premature convergence on a limit, or a local optimum between jumps of T*)
        restart += 1
        population *= 2
        opts["seed"] = int(seed) + 1 + restart
        start = list(run.problem.u_of(run.best["x"]))
    run.restarts = restart - 1
    return g


def _de(run: _Run, u0, population, seed):
    from scipy.optimize import differential_evolution

    dim = run.problem.dim
    gen = [0]

    def mapper(_func, iterable):
        us = list(iterable)
        f = run.evaluate(us, "de", gen[0])
        gen[0] += 1
        return f

    per = max(population, 5)
    maxiter = max((run.budget - per) // per, 1)
    init = np.vstack([u0, np.random.default_rng(seed).random((per - 1, dim))])
    differential_evolution(
        lambda u: 0.0, [(0.0, 1.0)] * dim, maxiter=maxiter, init=init, seed=int(seed),
        workers=mapper, updating="deferred", polish=False, tol=1e-9, atol=0.0,
    )  # fmt: skip
    return gen[0]


def _compass(run: _Run, budget: int):
    """Compass search from the best: its 2·dim neighbours at ±h along each axis at once."""
    dim = run.problem.dim
    h, g = 0.05, 0
    while h >= 1e-4 and run.used + 2 * dim <= budget:
        u = run.problem.u_of(run.best["x"])
        f0 = run.best["fitness"]
        trial = []
        for i in range(dim):
            for s in (-h, h):
                v = u.copy()
                v[i] = min(max(v[i] + s, 0.0), 1.0)
                trial.append(v)
        if min(run.evaluate(trial, "polish", g)) >= f0:
            h /= 2.0
        g += 1


def design(
    scene,
    vary: dict,
    minimize: str = "stop_time",
    subject_to: dict | None = None,
    *,
    method: str = "cmaes",
    budget: int = 400,
    population: int | None = None,
    sigma0: float = 0.15,
    polish: bool = True,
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
) -> DesignResult:
    """The design that minimises ``minimize`` within the limits ``subject_to``.

    Parameters
    ----------
    scene : Scene
        The fixed fields.
    vary : dict
        ``{"p_star": Schedule(...), field: (lo, hi), ...}`` (:mod:`brake_mol.design.problem`).
    minimize : str
        An output: ``stop_time``, ``max_tip_temperature``, ``wear``, ``stick_phases``,
        ``max:SERIES``, ``end:SERIES``, ``SERIES@T``.
    subject_to : dict, optional
        ``{output: ("<=", limit) or (">=", limit)}``.
    method : {"cmaes", "de"}
        CMA-ES (the ``[design]`` extra's `cma`) or scipy's differential evolution (also
        what a design of one variable runs: CMA-ES needs two or more).
    budget : int
        The most evaluations (runs), the polish's included.
    population : int, optional
        Candidates per generation (default 4 + 3 ln dim, at least 8, rounded up to even;
        not tied to ``workers``, so that every engine gives the same design).
    sigma0 : float
        CMA-ES's initial step on the unit cube.
    polish : bool or {"compass", "gradient"}
        What follows the global search, on a quarter of the budget at most. ``True`` /
        ``"compass"``: a compass search from the best (on the rigid-beam optimum it takes 500
        runs from 0.9–2.2 % to 0.7–1.1 % of the closed form). ``"gradient"``: SLSQP from the
        best with every output's gradient from one forward-sensitivity run each (through
        the exact inclusion's switches; objectives and limits among stop_time,
        max_tip_temperature, wear and the count stick_phases: :mod:`.gradient`); what it
        did is ``result.meta["gradient_polish"]``.
    solver, **options
        The runs' method (``ida``, ``cvode``, ``paper``) and its options (``rtol``, …).
    engine, workers, scheduler, security
        Where the runs go (as for :func:`brake_mol.sweep`): each generation's candidates
        run at once.
    seed : int
        The optimiser's seed: the same call gives the same design.
    robust : dict, optional
        ``{"fit": IdentificationResult or "inputs": {field: distribution}, "quantile": 0.9,
        "n": 16, "seed": 0}``: each output evaluated at its quantile over the parameters'
        uncertainty (:mod:`brake_mol.design.evaluate`).
    out : path, optional
        A CSV file every evaluation is kept in; the same call resumes from it.
    on_mismatch : {"error", "overwrite"}
        What to do with an ``out`` file of another design.

    Returns
    -------
    DesignResult
        ``.scene`` (the best design's scene), ``.outputs`` and ``.errors``, ``.constraints``
        (value, limit, margin, whether it holds), ``.feasible``, ``.history``; ``.plot()``.

    Raises
    ------
    SceneError
        Bad input, in one line (an unknown output, a bound outside a field's range, K < 2).
    Interrupted
        Ctrl-C: ``exc.partial`` is the result so far (``out`` keeps every evaluation).
    """
    who = "design"
    if not isinstance(minimize, str):
        raise SceneError(f"design: minimize = {minimize!r}: one output name (see bm.pareto)")
    problem = make_problem(scene, vary, (minimize,), subject_to, who)
    if method not in OPTIMIZERS:
        raise SceneError(f"design: method = {method!r}: must be one of {', '.join(OPTIMIZERS)}")
    budget = _int("design: budget", budget, 10)
    if not (isinstance(sigma0, (int, float)) and 0 < sigma0 <= 1):
        raise SceneError(f"design: sigma0 = {sigma0!r}: must be in (0, 1] (the unit cube)")
    if population is None:
        population = max(8, 4 + int(3 * math.log(max(problem.dim, 1))))
        population += population % 2
    population = _int("design: population", population, 4)
    if population > budget:
        raise SceneError(f"design: population = {population} is more than budget = {budget}")
    if problem.dim == 1:
        method = "de"  # CMA-ES needs two or more variables (cma < 4 refuses one)
    if polish not in (True, False, "compass", "gradient"):
        raise SceneError(
            f"design: polish = {polish!r}: must be True / 'compass', 'gradient' or False"
        )
    if polish == "gradient":
        from brake_mol.design.gradient import check_gradient_outputs

        check_gradient_outputs(problem, who)
    polish = "compass" if polish is True else polish
    optimizer = {"method": method, "budget": budget, "population": population,
                 "sigma0": float(sigma0), "polish": polish or False, "seed": int(seed)}  # fmt: skip
    u0 = np.clip(problem.u_of(problem.start()), 0.0, 1.0)
    search = open_search(
        problem, who, budget - (budget // 4 if polish else 0), solver, options,
        engine=engine, workers=workers, scheduler=scheduler, security=security, seed=seed,
        robust=robust, out=out, on_mismatch=on_mismatch, progress=progress,
    )  # fmt: skip
    ev, run, robust_spec = search.ev, search.run, search.robust
    cut = False
    result = None
    polished = None
    with ev:
        try:
            run.evaluate([u0], "start", -1)
            if method == "cmaes" and problem.dim > 1:
                gens = _cmaes(run, u0, float(sigma0), population, seed)
            else:
                gens = _de(run, u0, population, seed)
            if polish == "gradient":
                from brake_mol.design.gradient import gradient_polish

                run.budget = budget
                polished = gradient_polish(
                    run, max(budget - run.used - 1, 1), float(options.get("rtol", 1e-7))
                )
            elif polish:
                run.budget = budget
                _compass(run, budget)
            result = verify(problem, run.history, solver, options, robust_spec, who)
        except KeyboardInterrupt:
            cut = True
            gens = None
    meta = {
        **optimizer,
        **search.meta(),
        "generations": gens,
        "gradient_polish": polished,
        "robust": None if robust is None else {k: v for k, v in robust.items() if k != "fit"},
    }
    if cut:
        partial = DesignResult.unverified(problem, run.history, meta)
        raise Interrupted(
            f"design interrupted (Ctrl-C) after {run.used} evaluations"
            + (f"; {out} keeps them: the same call resumes" if out is not None else "")
            + "; exc.partial holds the best so far (not verified)",
            partial=partial,
        )
    result.meta.update(meta)
    return result
