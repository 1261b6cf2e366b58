"""Every answer of a run with its error bar: T*, the peak tip temperature, the wear (issue 38).

:func:`error_bars` reruns a Solution's scene with each accuracy setting refined in turn —
the companions of :func:`~brake_mol.stopping_time_estimate`, for every output at once:

* ``tolerance``: rtol/10 (and atol alike);
* ``mesh``: twice the elements of every field's mesh (the reduced beams' heat mesh too),
  counted twice (the Richardson estimate of a first order, as for T*);
* ``friction``: for the regularised sign, the exact inclusion;
* ``model``: the quasi-static beam's bound (2 δ/S of each output), the modal beam's run with
  twice the modes; 0 for the full model.

Each output's error is the sum of its parts. The bars are in the scene's units (SI for a
physical scene).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brake_mol.errors import SceneError

__all__ = ["ErrorBars", "error_bars", "OUTPUTS"]

#: the outputs :func:`error_bars` gives (name: (what, quantity of solution/units.py))
OUTPUTS = {
    "stop_time": ("stopping time T*", "time"),
    "peak_tip_temperature": ("peak tip temperature", "temperature"),
    "wear": ("wear at the end", "length"),
}


def _outputs(sol) -> dict[str, float]:
    return {
        "stop_time": math.nan if sol.stop_time is None else float(sol.stop_time),
        "peak_tip_temperature": float(np.max(sol.tip_temperature)),
        "wear": float(sol.wear[-1]),
    }


@dataclass(frozen=True)
class ErrorBars:
    """A run's outputs with their error bars (:func:`error_bars`), scaled internally.

    Attributes
    ----------
    values, errors : dict
        Each output of :data:`OUTPUTS` and its error bar (the scene's scaled units).
    components : dict
        Per output, the parts ``tolerance``, ``mesh``, ``friction``, ``model``.
    model : str
        The run's beam model.
    scene : Scene
    wall_time : float
    """

    values: dict[str, float]
    errors: dict[str, float]
    components: dict[str, dict[str, float]]
    model: str
    scene: Any = field(repr=False, default=None)
    wall_time: float = 0.0

    def in_units(self) -> dict[str, tuple[float, float, str]]:
        """(value, error, unit) of each output in the scene's units (SI for a physical
        scene; a temperature's value absolute, its error a difference)."""
        from brake_mol.solution.units import units_of

        u = units_of(self.scene)
        out = {}
        for k, (_, q) in OUTPUTS.items():
            v = float(u.convert(q, self.values[k]))
            scale = u.scales.factor(q)[0] if u.si else 1.0
            out[k] = (v, self.errors[k] * scale, u.label_unit(q) if u.si else "")
        return out

    def __str__(self) -> str:
        from brake_mol.solution.digits import format_with_error

        lines = [f"outputs with their error bars ({self.model} beam):"]
        for k, (v, e, unit) in self.in_units().items():
            parts = ", ".join(f"{c} {x:.1g}" for c, x in self.components[k].items() if x)
            text = format_with_error(v, e) if math.isfinite(v) else "none"
            lines.append(
                f"  {OUTPUTS[k][0]:<24} {text}{' ' + unit if unit else ''}"
                + (f"   ({parts}; scaled)" if parts else "")
            )
        return "\n".join(lines)


def error_bars(sol, *, refine: int = 2, tighten: float = 10.0) -> ErrorBars:
    """T*, the peak tip temperature and the wear of ``sol`` with their error bars (module
    docstring): up to four companion runs of the same scene, method and options.

    Parameters
    ----------
    sol : Solution
        A run of an adaptive method (ida, cvode).
    refine, tighten : int, float
        The mesh companion's factor on every mesh, the tolerance companion's on rtol.

    Returns
    -------
    ErrorBars
    """
    from brake_mol.estimate import _refined, tightened
    from brake_mol.solvers import simulate

    if "rtol" not in sol.options:
        raise SceneError(
            f"error_bars: method {sol.method!r} has no tolerance (an adaptive method: ida, cvode)"
        )
    t0 = time.perf_counter()
    scene = sol.scene.replace(wheel_model="none")
    if scene.beam_model == "auto":
        scene = scene.replace(beam_model=sol.model)
    base = _outputs(sol)
    opts, _ = tightened(sol.options, 1.0 + 1e-12)
    opts["rtol"], opts["atol"] = sol.options["rtol"], sol.options.get("atol")
    runs = {
        "tolerance": (scene, tightened(sol.options, tighten)[0], sol.method),
        "mesh": (_refined(scene, refine), opts, sol.method),
    }
    if sol.friction_modes is None and sol.model == "full":
        runs["friction"] = (scene.replace(friction="switching"), opts, "ida")
    if sol.model == "modal":
        from brake_mol.analysis.model_choice import modal_modes

        runs["model"] = (scene.replace(beam_modes=2 * modal_modes(scene)), opts, sol.method)
    out = {k: _outputs(simulate(s, m, **o)) for k, (s, o, m) in runs.items()}
    factor = {"mesh": refine / (refine - 1.0)}
    comp: dict[str, dict[str, float]] = {}
    bound = 0.0
    if sol.model == "quasi-static":
        from brake_mol.analysis.model_choice import quasi_static_error

        bound = quasi_static_error(scene)
    for k, v in base.items():
        parts = {c: factor.get(c, 1.0) * _gap(v, out[c][k]) for c in runs}
        parts.setdefault("friction", 0.0)
        if "model" not in parts:
            parts["model"] = bound * abs(v) if math.isfinite(v) else 0.0
        comp[k] = parts
    errors = {k: sum(p.values()) for k, p in comp.items()}
    return ErrorBars(base, errors, comp, sol.model, sol.scene, time.perf_counter() - t0)


def _gap(a: float, b: float) -> float:
    if math.isnan(a) and math.isnan(b):
        return 0.0
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.inf
    return abs(a - b)
