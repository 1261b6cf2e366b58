"""The answer of a design (issue 27): the best candidate verified by a tightened run, its
outputs with their error bars, each limit's margin, and the history of the search."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["DesignResult", "verify", "run_outputs"]

#: How many of the best candidates are verified, at most, before the best is reported
#: infeasible.
VERIFY = 8
#: The search's limits are moved inside by this many error bars of the start design's
#: outputs (the optimum sits on a limit; its tightened run must still meet it).
SAFETY = 2.0


def search_limits(problem, solver: str, options: dict):
    """The problem the search ranks by: each limit moved inside by SAFETY error bars of the
    start design's output (at least 1e-6 of the limit), so that the best candidate holds
    its limits when verified; and the margins used."""
    import dataclasses

    if not problem.constraints:
        return problem, {}
    try:
        _, err, _ = run_outputs(problem, problem.scene_at(problem.start()), solver, options)
    except Exception:  # noqa: BLE001 - a start that fails: the floor alone
        err = {}
    shifted, safety = [], {}
    for name, op, limit in problem.constraints:
        e = err.get(name, 0.0)
        m = max(SAFETY * e if math.isfinite(e) else 0.0, 1e-6 * max(abs(limit), 1.0))
        safety[name] = m
        shifted.append((name, op, limit - m if op == "<=" else limit + m))
    return dataclasses.replace(problem, constraints=tuple(shifted)), safety


def run_outputs(problem, scene, solver: str, options: dict):
    """The outputs of ``scene`` (a dict of the problem's names), their tolerance error bars
    (the companion run at rtol/10, or Δt/2 for the paper scheme), and the run and its
    companion's outputs."""
    from brake_mol.estimate import companion_options
    from brake_mol.solvers import simulate
    from brake_mol.uncertainty.points import _run, output_value

    sol = _run(scene, solver, options, problem.run_outputs)
    y = {o: output_value(sol, r) for o, r in zip(problem.outputs, problem.run_outputs)}
    opts, factor = companion_options(sol)
    if set(problem.run_outputs) <= {"stop_time", "stick_phases"}:
        opts["t_eval"] = [0.0, sol.scene.t_end]
    tight = simulate(sol.scene, sol.method, **opts)
    yt = {o: output_value(tight, r) for o, r in zip(problem.outputs, problem.run_outputs)}
    err = {}
    for o in problem.outputs:
        a, b = y[o], yt[o]
        err[o] = factor * abs(a - b) if math.isfinite(a) and math.isfinite(b) else math.inf
        if a == b:
            err[o] = 0.0
    return y, err, yt


@dataclass
class DesignResult:
    """The best design found.

    Attributes
    ----------
    x : ndarray
        The design vector (the schedule's free knots, then the fields).
    values : dict
        The varied fields: ``p_star`` as its :class:`~brake_mol.design.schedule.Schedule`.
    scene : Scene
        The scene of the design (run it with :func:`brake_mol.simulate`).
    outputs, errors : dict
        Each output (the objectives and the limits) and its tolerance error bar.
    constraints : list of dict
        Per limit: ``output``, ``op``, ``limit``, ``value``, ``margin`` (> 0 inside),
        ``error``, ``holds`` (in the run and in the tightened run), ``marginal`` (the margin
        is within the error bar).
    feasible : bool
        Every limit holds in the run and in its tightened companion.
    violation : float
        The summed relative excess over the limits (0 when feasible).
    history : list of dict
        Every evaluation in order: ``stage``, ``generation``, ``x``, ``outputs``,
        ``failure``, ``violation``, ``fitness``, ``wall_time`` (of its run, or of the run
        that put it in the file).
    note : str
        What the verification found.
    meta : dict
        The run's record: the settings, ``computed`` (runs made now), ``from_file`` (runs
        read back from ``out``), ``repeated`` (asks of an x this search asked before, served
        from memory: ``computed + from_file + repeated == len(history)``), ``fingerprint``,
        ``wall_time``, ``safety``.
    """

    problem: Any
    x: np.ndarray
    values: dict
    scene: Any
    outputs: dict
    errors: dict
    constraints: list
    feasible: bool
    violation: float
    history: list
    note: str = ""
    verified: bool = True
    meta: dict = field(default_factory=dict)

    @property
    def objective(self) -> str:
        return self.problem.objectives[0]

    @property
    def schedule(self):
        """The designed force schedule (None when p_star was not varied)."""
        return self.values.get("p_star") if self.problem.schedule is not None else None

    @classmethod
    def unverified(cls, problem, history, meta) -> DesignResult:
        """The best candidate so far, not verified (an interrupted design)."""
        ok = [r for r in history if not r["failure"]]
        if not ok:
            ok = history
        best = min(ok, key=lambda r: r["fitness"]) if ok else None
        x = best["x"] if best else np.full(problem.dim, np.nan)
        vals = best["outputs"] if best else {o: math.nan for o in problem.outputs}
        viol = best["violation"] if best else math.inf
        return cls(
            problem=problem, x=x, values=problem.assign(x) if best else {},
            scene=problem.scene_at(x) if best else None, outputs=dict(vals),
            errors={o: math.nan for o in problem.outputs},
            constraints=_rows(problem, vals, {}, {}), feasible=False, violation=viol,
            history=history, note="interrupted: not verified", verified=False, meta=dict(meta),
        )  # fmt: skip

    def history_table(self) -> dict[str, np.ndarray]:
        """The history as columns: evaluation, fitness, violation, feasible, each output and
        each component of x (its label)."""
        h = self.history
        cols = {
            "evaluation": np.array([r["evaluation"] for r in h]),
            "fitness": np.array([r["fitness"] for r in h]),
            "violation": np.array([r["violation"] for r in h]),
            "feasible": np.array([r["violation"] == 0 for r in h]),
        }
        for o in self.problem.outputs:
            cols[o] = np.array([r["outputs"][o] for r in h], dtype=float)
        for j, lab in enumerate(self.problem.labels):
            cols[lab] = np.array([r["x"][j] for r in h], dtype=float)
        return cols

    def summary(self) -> str:
        m = self.meta
        o = self.objective
        head = (
            f"design ({m.get('method')}, {len(self.history)} evaluations, "
            f"{m.get('wall_time', math.nan):.1f} s): "
            + ("feasible" if self.feasible else f"INFEASIBLE (violation {self.violation:.3g})")
        )
        lines = [head, f"  minimise {o} = {_pm(self.outputs[o], self.errors.get(o))}"]
        for c in self.constraints:
            flag = "" if c["holds"] else "  [violated]"
            if c["holds"] and c["marginal"]:
                flag = "  [margin within the error bar]"
            lines.append(
                f"  subject to {c['output']} {c['op']} {c['limit']:g}: "
                f"{_pm(c['value'], c['error'])} (margin {c['margin']:.4g}){flag}"
            )
        s = self.schedule
        if s is not None:
            lines.append(
                "  p_star knots at t = ["
                + ", ".join(f"{t:.4g}" for t in s.t)
                + "]: ["
                + ", ".join(f"{v:.4g}" for v in s.values)
                + "]"
            )
        for nm, v in self.values.items():
            if nm != "p_star" or s is None:
                lines.append(f"  {nm} = {v:.6g}")
        if self.note:
            lines.append(f"  {self.note}")
        return "\n".join(lines)

    def plot(self, path=None, reference=None):
        """The schedule, the run it gives (ω and the tip temperature) and the search's
        convergence. ``reference``: an optional ``(t, p)`` curve drawn beside the schedule
        (a closed-form optimum)."""
        import matplotlib.pyplot as plt

        from brake_mol.plotting import _finish
        from brake_mol.solvers import simulate, stop_time_scene

        solver = self.meta.get("solver", "ida")
        opts = {k: v for k, v in self.meta.get("options", {}).items() if k != "t_end"}
        sol = simulate(stop_time_scene(self.scene, solver), solver, fields=False, **opts)
        fig, axs = plt.subplots(2, 2, figsize=(10, 6.4))
        ax = axs[0, 0]
        t = np.asarray(sol.t)
        ax.plot(t, self.scene.p_star_at(t), color="tab:blue", label="design p*(t)")
        s = self.schedule
        if s is not None:
            keep = s.t <= t[-1] * 1.0001
            ax.plot(s.t[keep], s.values[keep], "o", color="tab:blue", ms=4, label="knots")
            ax.axhspan(*s.bounds, color="tab:blue", alpha=0.06, label="bounds")
        if reference is not None:
            ax.plot(*reference, "--", color="k", lw=1, label="closed form")
        ax.set_xlabel("t (scaled time)")
        ax.set_ylabel("p* (scaled force)")
        ax.set_title("the schedule", fontsize=9)
        ax.legend(fontsize=7)
        ax = axs[0, 1]
        ax.plot(t, sol.omega, color="tab:green")
        ax.set_xlabel("t (scaled time)")
        ax.set_ylabel("ω (scaled wheel speed)")
        ax.set_title(
            f"the run: T* = {_pm(self.outputs.get('stop_time', sol.stop_time), self.errors.get('stop_time'))}",
            fontsize=9,
        )  # noqa: E501
        ax = axs[1, 0]
        series = "tip_temperature"
        for c in self.constraints:
            run = dict(zip(self.problem.outputs, self.problem.run_outputs))[c["output"]]
            if run.startswith("max:"):
                series = run[4:]
                ax.axhline(
                    c["limit"], ls="--", color="tab:red", lw=1, label=f"limit {c['limit']:g}"
                )
                break
        ax.plot(t, getattr(sol, series), color="tab:red")
        ax.set_xlabel("t (scaled time)")
        ax.set_ylabel(series.replace("_", " "))
        ax.set_title(f"{series.replace('_', ' ')} of the run", fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
        ax = axs[1, 1]
        fit = np.array([r["fitness"] for r in self.history])
        feas = np.array([r["violation"] == 0 for r in self.history])
        best = np.minimum.accumulate(np.where(feas, fit, np.inf))
        ev = np.arange(len(fit))
        ax.plot(ev[feas], fit[feas], ".", ms=3, color="0.6", label="feasible candidates")
        ax.plot(ev, best, color="k", label="best feasible")
        ax.set_xlabel("evaluation")
        ax.set_ylabel(self.objective.replace("_", " "))
        ax.set_title("the search", fontsize=9)
        if np.any(feas):
            lo, hi = np.nanmin(fit[feas]), np.nanpercentile(fit[feas], 90)
            if hi > lo:
                ax.set_ylim(lo - 0.05 * (hi - lo), hi)
        ax.legend(fontsize=7)
        fig.suptitle(
            f"design: minimise {self.objective}"
            + ("" if self.feasible else " — no feasible design found"),
            fontsize=10,
        )
        fig.tight_layout()
        _finish(fig, path, 110)
        return fig


def _pm(v, e) -> str:
    if v is None or not math.isfinite(v):
        return str(v)
    if e is None or not math.isfinite(e):
        return f"{v:.6g}"
    return f"{v:.6g} ± {e:.2g}"


def _rows(problem, y, err, yt) -> list[dict]:
    rows = problem.margins(y)
    for r in rows:
        o = r["output"]
        r["error"] = err.get(o, math.nan)
        tight_ok = True
        if o in yt:
            v = yt[o]
            tight_ok = (v <= r["limit"]) if r["op"] == "<=" else (v >= r["limit"])
        r["holds"] = bool(r["holds"] and tight_ok)
        r["marginal"] = bool(math.isfinite(r["error"]) and abs(r["margin"]) <= r["error"])
    return rows


def _inside(problem, outputs: dict, margin: dict) -> bool:
    """Every limit holds with at least ``margin[name]`` to spare, and the objective is a
    finite number."""
    return math.isfinite(outputs[problem.objectives[0]]) and all(
        math.isfinite(r["value"]) and r["margin"] >= margin.get(r["output"], 0.0)
        for r in problem.margins(outputs)
    )


def verify(problem, history, solver, options, robust, who) -> DesignResult:
    """The best candidate verified (module docstring).

    The best feasible candidate is rerun with the tolerance tightened; where a limit breaks
    in that run, the margin the limit needs is learnt (SAFETY × the change of the output)
    and the best candidate inside the learnt margins is verified next, :data:`VERIFY` times
    at most. With no feasible candidate, the least infeasible one is reported.
    """
    from brake_mol.errors import SceneError

    ok = [r for r in history if not r["failure"]]
    if not ok:
        why = history[-1]["failure"] if history else "no evaluation"
        raise SceneError(f"{who}: every run failed (the last: {why[:300]})")
    order = sorted(ok, key=lambda r: r["fitness"])
    margin = {name: 0.0 for name, _, _ in problem.constraints}
    tried: set = set()
    notes = []

    def result(r, y, err, yt, feasible, note):
        rows = _rows(problem, y, err, yt)
        viol = 0.0 if feasible else max(problem.violation(y), problem.violation(yt or y), 1e-300)
        return DesignResult(
            problem=problem, x=np.asarray(r["x"]), values=problem.assign(r["x"]),
            scene=problem.scene_at(r["x"]), outputs=y, errors=err, constraints=rows,
            feasible=feasible, violation=viol, history=history, note=note,
        )  # fmt: skip

    if not any(_inside(problem, r["outputs"], {}) for r in order):
        r = min(ok, key=lambda r: (problem.violation(r["outputs"]), r["fitness"]))
        y, err, yt = run_outputs(problem, problem.scene_at(r["x"]), solver, options)
        return result(r, y, err, yt, False, "no candidate met every limit: this is the "
                      "least violation found")  # fmt: skip
    for _ in range(VERIFY):
        cand = next(
            (r for r in order
             if tuple(np.asarray(r["x"]).tolist()) not in tried
             and _inside(problem, r["outputs"], margin)),
            None,
        )  # fmt: skip
        if cand is None:
            break
        tried.add(tuple(np.asarray(cand["x"]).tolist()))
        y, err, yt = run_outputs(problem, problem.scene_at(cand["x"]), solver, options)
        if robust is not None:  # the quantiles; the error bars of the nominal run
            return result(
                cand, dict(cand["outputs"]), err, {}, _inside(problem, cand["outputs"], {}), ""
            )
        if _inside(problem, y, {}) and _inside(problem, yt, {}):
            return result(cand, y, err, yt, True, "; ".join(notes))
        for name, op, limit in problem.constraints:
            broke = yt[name] > limit if op == "<=" else yt[name] < limit
            if broke or not math.isfinite(yt[name]):
                change = abs(yt[name] - y[name]) if math.isfinite(yt[name]) else math.inf
                margin[name] = max(margin[name], SAFETY * change, abs(limit - y[name]) * 2)
                notes.append(
                    f"candidate {cand['evaluation']}: {name} = {y[name]:.6g} meets its limit "
                    f"but {yt[name]:.6g} in the tightened run; next inside {margin[name]:.2g}"
                )
    r = (
        order[0]
        if not tried
        else next(r for r in order if tuple(np.asarray(r["x"]).tolist()) in tried)
    )
    y, err, yt = run_outputs(problem, problem.scene_at(r["x"]), solver, options)
    return result(r, y, err, yt, False, "; ".join(notes) + f"; none of the {len(tried)} "
                  "candidates verified held every limit in its tightened run")  # fmt: skip
