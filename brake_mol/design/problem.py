"""What a design varies, what it minimises and within which limits (issue 27), checked once
before any run: :class:`Problem`.

``vary`` is ``{"p_star": Schedule(...), field: (lo, hi), ...}``: a force schedule's free knots
and real scene fields inside their valid ranges. The design vector x lists the schedule's free
knot values first, then the fields, in the order given; the optimisers see it scaled to the
unit cube (u = (x − lo) / (hi − lo)).

Outputs are those of :func:`brake_mol.propagate` (``stop_time``, ``max:SERIES``,
``end:SERIES``, ``SERIES@T``), ``stick_phases`` (the number of stick phases of the exact
inclusion), and the short names ``max_tip_temperature`` (``max:tip_temperature``),
``wear`` (``end:wear``, at the stop) and ``max_frictional_power``.

``subject_to`` is ``{output: ("<=", limit) or (">=", limit)}`` (a bare number means ``<=``).
A design is feasible when every limit holds; a run that failed or a wheel that did not stop
is infeasible. The violation of a limit is its excess over ``max(|limit|, 1)``, summed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brake_mol.design.schedule import Schedule
from brake_mol.errors import SceneError

__all__ = ["Problem", "ALIASES", "check_output", "make_problem"]

#: Short output names of a design and what they stand for.
ALIASES = {
    "max_tip_temperature": "max:tip_temperature",
    "wear": "end:wear",
    "max_frictional_power": "max:frictional_power",
}


def check_output(name: Any, what: str) -> str:
    """The run output behind ``name`` (an alias resolved), or SceneError in one line."""
    from brake_mol.uncertainty.inputs import check_outputs

    if not isinstance(name, str):
        raise SceneError(f"{what}: {name!r} is not an output name")
    run = ALIASES.get(name, name)
    try:
        check_outputs((run,))
    except SceneError as exc:
        msg = str(exc).replace("outputs: ", "")
        raise SceneError(
            f"{what}: {msg}; or one of {', '.join(ALIASES)}"
            if name not in ALIASES
            else f"{what}: {msg}"
        ) from None
    return run


@dataclass(frozen=True)
class Problem:
    """A checked design problem (module docstring).

    Attributes
    ----------
    scene : Scene
        The fixed fields.
    names : tuple of str
        The varied scene fields in x's order (``p_star`` once, for all its knots).
    schedule : Schedule or None
        The force schedule, when ``p_star`` is varied.
    lower, upper : ndarray
        The bounds of x.
    objectives : tuple of str
        The user's names of the objectives (one for :func:`design`).
    constraints : tuple of (name, op, limit)
    outputs : tuple of str
        The user's output names, objectives first: the run outputs are
        ``run_outputs`` (aliases resolved), in the same order.
    """

    scene: Any
    names: tuple[str, ...]
    schedule: Schedule | None
    lower: np.ndarray
    upper: np.ndarray
    objectives: tuple[str, ...]
    constraints: tuple[tuple[str, str, float], ...]
    outputs: tuple[str, ...]
    run_outputs: tuple[str, ...]
    labels: tuple[str, ...] = field(default=())

    @property
    def dim(self) -> int:
        return len(self.lower)

    def x_of(self, u: np.ndarray) -> np.ndarray:
        """x from the unit cube (clipped into it)."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        return self.lower + u * (self.upper - self.lower)

    def u_of(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, dtype=float) - self.lower) / (self.upper - self.lower)

    def repair(self, x: np.ndarray) -> np.ndarray:
        """x inside the bounds and, for a schedule, its rate limit and hold."""
        x = np.clip(np.asarray(x, dtype=float), self.lower, self.upper)
        if self.schedule is not None:
            k = self.schedule.free
            x[:k] = self.schedule.repair(x[:k])[:k]
        return x

    def assign(self, x: np.ndarray) -> dict:
        """The scene fields of x: ``p_star`` as the schedule's table, the rest as numbers."""
        x = np.asarray(x, dtype=float)
        out, j = {}, 0
        for nm in self.names:
            if nm == "p_star" and self.schedule is not None:
                k = self.schedule.free
                out[nm] = self.schedule.with_values(x[j : j + k])
                j += k
            else:
                out[nm] = float(x[j])
                j += 1
        return out

    def start(self) -> np.ndarray:
        """x0: the schedule's values and, for a field, the scene's value where it is inside
        its range (else the middle)."""
        x, j = [], 0
        for nm in self.names:
            if nm == "p_star" and self.schedule is not None:
                x += list(self.schedule.free_values)
                j += self.schedule.free
                continue
            v = getattr(self.scene, nm)
            lo, hi = self.lower[j], self.upper[j]
            x.append(v if isinstance(v, float) and lo <= v <= hi else 0.5 * (lo + hi))
            j += 1
        return np.array(x, dtype=float)

    def scene_at(self, x: np.ndarray):
        return self.scene.replace(**self.assign(x))

    def excesses(self, values: dict) -> list[float]:
        """Each limit's relative excess, (value − limit) / max(|limit|, 1) for ``<=`` (the
        other way for ``>=``): ≤ 0 inside; inf for an output that is not a finite number."""
        out = []
        for name, op, limit in self.constraints:
            v = values[name]
            e = (v - limit if op == "<=" else limit - v) / max(abs(limit), 1.0)
            out.append(e if math.isfinite(e) else math.inf)
        return out

    def violation(self, values: dict) -> float:
        """The summed relative excess over the limits (0 when feasible; inf when an output
        of a limit or the objective is not a number or infinite)."""
        if not all(math.isfinite(values[o]) for o in self.objectives):
            return math.inf
        return sum(max(e, 0.0) for e in self.excesses(values))

    def margins(self, values: dict) -> list[dict]:
        """Each limit with the value, the margin (> 0: inside) and whether it holds."""
        rows = []
        for name, op, limit in self.constraints:
            v = values[name]
            m = limit - v if op == "<=" else v - limit
            rows.append(
                {"output": name, "op": op, "limit": limit, "value": v, "margin": m, "holds": m >= 0}
            )
        return rows

    def describe(self) -> dict:
        """What sets the problem (for a design file's fingerprint)."""
        return {
            "names": list(self.names),
            "schedule": None if self.schedule is None else self.schedule.describe(),
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "objectives": list(self.objectives),
            "constraints": [list(c) for c in self.constraints],
        }


def _constraint(name: str, spec: Any) -> tuple[str, str, float]:
    if isinstance(spec, (int, float, np.integer, np.floating)) and not isinstance(spec, bool):
        op, limit = "<=", spec
    elif isinstance(spec, (tuple, list)) and len(spec) == 2 and spec[0] in ("<=", ">="):
        op, limit = spec
    else:
        raise SceneError(f"subject_to: {name} = {spec!r}: must be ('<=', limit) or ('>=', limit)")
    if isinstance(limit, bool) or not isinstance(limit, (int, float, np.integer, np.floating)):
        raise SceneError(f"subject_to: {name}: limit {limit!r} must be a number")
    if not math.isfinite(float(limit)):
        raise SceneError(f"subject_to: {name}: limit {float(limit)!r} must be finite")
    return name, op, float(limit)


def make_problem(scene, vary: dict, objectives, subject_to: dict | None, who: str) -> Problem:
    """A :class:`Problem`, every part checked, or SceneError in one line."""
    from brake_mol.scene.scene import Scene
    from brake_mol.uncertainty.inputs import _bounds, _field

    if not isinstance(scene, Scene):
        raise SceneError(f"{who}: scene must be a brake_mol.Scene, got {type(scene).__name__}")
    if not isinstance(vary, dict) or not vary:
        raise SceneError(
            f"{who}: vary must be a non-empty dict, e.g. "
            "{'p_star': bm.Schedule(knots=6, bounds=(0, 300), horizon=5)}"
        )
    names, lower, upper, schedule, labels = [], [], [], None, []
    for nm, spec in vary.items():
        if nm == "p_star" and isinstance(spec, Schedule):
            schedule = spec
            names.append(nm)
            lower += [spec.bounds[0]] * spec.free
            upper += [spec.bounds[1]] * spec.free
            labels += [f"p_star[{i}]" for i in range(spec.free)]
            continue
        if isinstance(spec, Schedule):
            raise SceneError(f"{who}: vary: a Schedule is a force: vary p_star with it, not {nm}")
        if not isinstance(nm, str):
            raise SceneError(f"{who}: vary: {nm!r} is not a scene field name")
        try:
            f = _field(nm)
        except SceneError as exc:
            raise SceneError(f"{who}: vary: " + str(exc).removeprefix("inputs: ")) from None
        if not (isinstance(spec, (tuple, list)) and len(spec) == 2):
            raise SceneError(
                f"{who}: vary: {nm} = {spec!r}: must be (lo, hi)"
                + (" or a bm.Schedule" if nm == "p_star" else "")
            )
        try:
            lo, hi = (float(v) for v in spec)
        except (TypeError, ValueError):
            raise SceneError(f"{who}: vary: {nm} = {spec!r}: bounds must be numbers") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise SceneError(f"{who}: vary: {nm} = ({lo:g}, {hi:g}): must be finite, lo < hi")
        flo, fhi = _bounds(f)
        if lo < flo or hi > fhi:
            raise SceneError(
                f"{who}: vary: {nm} = ({lo:g}, {hi:g}) is outside the field's valid range "
                f"({f.range_text() if nm != 'p_star' else '>= 0'})"
            )
        for v in (lo, hi):
            try:
                scene.replace(**{nm: v})
            except SceneError as exc:
                raise SceneError(f"{who}: vary: {nm} = {v:g}: {exc}") from None
        names.append(nm)
        lower.append(lo)
        upper.append(hi)
        labels.append(nm)
    if isinstance(objectives, str):
        objectives = (objectives,)
    objectives = tuple(objectives)
    if not objectives:
        raise SceneError(f"{who}: at least one output to minimise")
    runs = {o: check_output(o, f"{who}: objective") for o in objectives}
    subject_to = {} if subject_to is None else subject_to
    if not isinstance(subject_to, dict):
        raise SceneError(f"{who}: subject_to must be a dict {{output: ('<=', limit)}}")
    constraints = []
    for nm, spec in subject_to.items():
        runs.setdefault(nm, check_output(nm, f"{who}: subject_to"))
        constraints.append(_constraint(nm, spec))
    outputs = tuple(runs)
    run_outputs = tuple(runs[o] for o in outputs)
    if len(set(run_outputs)) != len(run_outputs):
        raise SceneError(f"{who}: an output is named twice (under two names): {outputs}")
    friction = None
    if "stick_phases" in run_outputs:
        from brake_mol.solvers import stop_time_scene

        friction = stop_time_scene(scene, "ida").friction
        if friction != "switching":
            raise SceneError(
                f"{who}: stick_phases counts the stick phases of the exact inclusion: the "
                f"scene's friction = {scene.friction!r} gives none (use 'auto' or 'switching')"
            )
    return Problem(
        scene=scene,
        names=tuple(names),
        schedule=schedule,
        lower=np.array(lower, dtype=float),
        upper=np.array(upper, dtype=float),
        objectives=objectives,
        constraints=tuple(constraints),
        outputs=outputs,
        run_outputs=run_outputs,
        labels=tuple(labels),
    )
