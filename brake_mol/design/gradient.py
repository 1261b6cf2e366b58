"""The gradient polish of :func:`brake_mol.design` (``polish="gradient"``, issue 39): SLSQP
(:func:`scipy.optimize.minimize`, bounds and the limits as inequalities) from the global
search's best point, every objective and limit with its gradient from one forward-
sensitivity run (:func:`brake_mol.sensitivities`' machinery, through the exact inclusion's
switches).

Differentiable are ``stop_time``, ``max_tip_temperature`` (the peak) and ``wear`` (at the
stop); ``stick_phases`` is a count, taken at each point with a zero gradient (SLSQP keeps it
where the global search left it, and a step that breaks it is refused by the line search).
The derivative with respect to a design variable is that of the scene its x moves to
(:meth:`~brake_mol.design.problem.Problem.assign`: a schedule's knot moves the p*(t) table),
on the parameter stencil of :mod:`brake_mol.derivatives.parameters`. Each sensitivity run
counts as one evaluation of the budget; the polished point enters the history as an
ordinary run, and is verified with the rest.
"""

from __future__ import annotations

import math

import numpy as np

from brake_mol.errors import SceneError, SolverError

__all__ = ["GRADIENT_OUTPUTS", "gradient_polish", "check_gradient_outputs"]

#: design output (resolved) → the sensitivities' output
GRADIENT_OUTPUTS = {
    "stop_time": "stop_time",
    "max:tip_temperature": "peak_tip_temperature",
    "end:wear": "wear",
}
#: counted, not differentiated
COUNTS = ("stick_phases",)


def check_gradient_outputs(problem, who: str) -> None:
    """Every objective and limit has a derivative (or is a count), else SceneError."""
    bad = [
        o
        for o, r in zip(problem.outputs, problem.run_outputs)
        if r not in GRADIENT_OUTPUTS and r not in COUNTS
    ]
    if bad:
        raise SceneError(
            f"{who}: polish='gradient': {', '.join(bad)} has no forward sensitivity (those "
            f"of stop_time, max_tip_temperature and wear do; stick_phases is counted); use "
            "polish='compass'"
        )


def _parameters(problem, x: np.ndarray):
    """One :class:`~brake_mol.derivatives.parameters.Parameter` per design variable: the
    scenes at x ± Δ e_i (one-sided at a bound), Δ = 1e-5 of the variable's range."""
    from brake_mol.derivatives.parameters import (
        BACKWARD,
        CENTRAL,
        FORWARD,
        RELATIVE_STEP,
        Parameter,
    )

    pars = []
    width = problem.upper - problem.lower
    for i in range(problem.dim):
        delta = RELATIVE_STEP * width[i]
        if x[i] - delta < problem.lower[i]:
            offsets, weights = FORWARD
        elif x[i] + delta > problem.upper[i]:
            offsets, weights = BACKWARD
        else:
            offsets, weights = CENTRAL
        scenes = []
        for o in offsets:
            if o == 0.0:
                scenes.append(None)
                continue
            xi = np.array(x, dtype=float)
            xi[i] += o * delta
            scenes.append(problem.scene_at(xi))
        label = problem.labels[i] if problem.labels else f"x{i}"
        pars.append(
            Parameter(
                label,
                float(x[i]),
                float(width[i]),
                "design",
                "scaled",
                offsets,
                weights,
                tuple(scenes),
            )  # fmt: skip
        )
    return pars


class _Point:
    """The outputs and their gradients in u (the unit cube) at one design, from one
    forward-sensitivity run (cached: SLSQP asks for the values and the gradients apart)."""

    def __init__(self, problem, rtol: float, budget: int) -> None:
        self.problem, self.rtol, self.budget = problem, rtol, budget
        self.runs = 0
        self._at = None
        self.wall = 0.0
        self.best: tuple[float, np.ndarray] | None = None  # (objective, u) of the best feasible

    def at(self, u: np.ndarray) -> tuple[dict, dict]:
        import time

        from brake_mol.derivatives.run import forward_run, resolved_scene

        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        if self._at is not None and np.array_equal(self._at[0], u):
            return self._at[1], self._at[2]
        if self.runs >= self.budget:
            raise _Spent
        p = self.problem
        x = p.x_of(u)
        t0 = time.perf_counter()
        scene, model, _, _ = resolved_scene(p.scene_at(x))
        pars = _parameters(p, x)
        outs = tuple(dict.fromkeys(GRADIENT_OUTPUTS.values()))
        try:
            r = forward_run(scene, pars, outs, model=model, rtol=self.rtol)
        except (SolverError, SceneError):
            r = None
        self.runs += 1
        self.wall += time.perf_counter() - t0
        width = p.upper - p.lower
        vals, grads = {}, {}
        for name, run in zip(p.outputs, p.run_outputs):
            if r is None or not r["stats"]["stopped"]:
                vals[name], grads[name] = math.nan, np.zeros(p.dim)
            elif run in COUNTS:
                vals[name], grads[name] = float(r["stats"]["stick_phases"]), np.zeros(p.dim)
            else:
                key = GRADIENT_OUTPUTS[run]
                vals[name] = float(r["values"][key])
                grads[name] = np.asarray(r["derivatives"][key], dtype=float) * width
        self._at = (u, vals, grads)
        f = vals[p.objectives[0]]
        if (
            math.isfinite(f)
            and p.violation(vals) == 0.0
            and (self.best is None or f < self.best[0])
        ):
            self.best = (f, u)
        return vals, grads


class _Spent(Exception):
    """The polish's budget of sensitivity runs is used up."""


def gradient_polish(run, budget: int, rtol: float) -> dict:
    """SLSQP from ``run.best`` (a :class:`~brake_mol.design.optimize._Run`) with at most
    ``budget`` sensitivity runs; the polished point is evaluated as an ordinary run (into
    the history). Returns what it did: runs, iterations, the exit message, the wall time."""
    from scipy.optimize import minimize

    p = run.problem
    point = _Point(p, rtol, budget)
    u0 = np.clip(p.u_of(run.best["x"]), 0.0, 1.0)
    obj = p.objectives[0]
    v0, _ = point.at(u0)
    f_scale = max(abs(v0[obj]), 1e-300) if math.isfinite(v0[obj]) else 1.0

    def fun(u):
        v, _ = point.at(u)
        return v[obj] / f_scale if math.isfinite(v[obj]) else 1e6

    def jac(u):
        return point.at(u)[1][obj] / f_scale

    cons = []
    for name, op, limit in p.constraints:
        sgn, scale = (1.0 if op == "<=" else -1.0), max(abs(limit), 1.0)

        def c(u, name=name, sgn=sgn, limit=limit, scale=scale):
            v = point.at(u)[0][name]
            return sgn * (limit - v) / scale if math.isfinite(v) else -1e6

        def cj(u, name=name, sgn=sgn, scale=scale):
            return -sgn * point.at(u)[1][name] / scale

        cons.append({"type": "ineq", "fun": c, "jac": cj})
    try:
        res = minimize(
            fun, u0, jac=jac, method="SLSQP", bounds=[(0.0, 1.0)] * p.dim, constraints=cons,
            options={"maxiter": budget, "ftol": 1e-10},
        )  # fmt: skip
        message, nit = str(res.message), int(getattr(res, "nit", 0))
    except _Spent:
        message, nit = f"budget of {budget} sensitivity runs used", -1
    # the best feasible point any sensitivity run saw (T* jumps where the stick phases'
    # number changes: SLSQP's last iterate need not be its best)
    if point.best is not None and not np.array_equal(point.best[1], u0):
        run.evaluate([point.best[1]], "gradient", 0)
    return {
        "sensitivity_runs": point.runs,
        "iterations": nit,
        "message": message,
        "wall_time": point.wall,
    }
