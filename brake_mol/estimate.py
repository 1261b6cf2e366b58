"""The stopping time with an error bar: one query and its companion runs.

>>> est = bm.stopping_time_estimate(bm.Scene.paper_example(1).replace(n_elements=50,
...                                 t_end=20), rtol=1e-8)
>>> print(est)                 # T* = 4.4808 ± 0.0004 (tolerance 2e-06, mesh 3e-04, friction 0)
>>> est.value, est.error, est.components, est.near_jump, est.runs

T* is decided near the stop, where the tip sticks to the wheel and slips again, so its error
has three sources, each measured by a companion of the query (the same scene and options but
one setting):

* ``tolerance``: |T − T(rtol/10)|, the integration error at the query's rtol;
* ``mesh``: 2·|T − T(2n elements)|, the Richardson estimate of the space error for a first
  order: T* converges at second order on coarse meshes (Example 1, exact inclusion:
  differences 2.8e-4, 7e-5 from 50 to 100 to 200 elements) but more slowly beyond (2.7e-5,
  2.4e-5 from 200 to 400 to 800), so the bar assumes the lower order;
* ``friction``: for the regularised model, |T − T(exact inclusion)|, the error of sgn_ε
  against the model itself (no ε); 0 for the exact inclusion, which has none;
* ``model``: a reduced beam's error against the full model: the quasi-static beam's bound
  (:func:`brake_mol.analysis.model_choice.quasi_static_error`), the modal beam's
  |T − T(twice the modes)|; 0 for the full model. A reduced beam's mesh companion refines
  its heat mesh too.

``error`` is their sum. ``near_jump`` is set where the answer cannot be trusted to the bar:
the switching runs among query and companions end in a different phase sequence (number of
stick phases, or the mode in which the wheel stops: T*(p*) jumps where a phase appears or
disappears), one run stops and another does not, or a companion is more than 1 % of T* away
(a jump-sized difference: resolved errors are ~1e-4 of T* at worst). The cost is about 4–6 queries (the finer mesh costs 2–3).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

from brake_mol.errors import SceneError
from brake_mol.scene.scene import Scene
from brake_mol.solution.digits import format_with_error

__all__ = ["StopTimeEstimate", "stopping_time_estimate", "tolerance_error", "friction_error"]

#: A companion farther than this fraction of T* is on another branch of T*(parameter): the
#: resolved errors are 1e-4 of T* at worst on the paper's scenes, its jumps 2–40 %.
JUMP_FRACTION = 0.01


@dataclass(frozen=True)
class StopTimeEstimate:
    """T* with its error bar (:func:`stopping_time_estimate`).

    Attributes
    ----------
    value : float
        T* of the query itself (``math.inf`` if the wheel did not stop: each run looks until
        the stop unless a ``t_end`` is given, :mod:`brake_mol.solvers.horizon`).
    error : float
        The error bar: the sum of ``components`` (``math.inf`` when the runs disagree on
        whether the wheel stops at all).
    components : dict
        ``tolerance``, ``mesh``, ``friction`` (see the module docstring).
    near_jump : bool
        The switching runs differ in their phase sequence, or a companion is more than
        ``JUMP_FRACTION`` of T* away: T* sits at (or near) a jump of T*(parameter).
    runs : list of dict
        Each run: ``label`` (query, tolerance, mesh, friction), ``n_elements``, ``rtol``,
        ``friction``, ``stop_time``, ``stick_phases`` and ``final_mode`` (switching runs),
        ``wall_time``, ``horizon`` (the t_end the run reached) and ``message`` (why it did
        not stop, or "").
    wall_time : float
        Seconds for all runs.
    model, model_reason : str
        The beam model of every run (``scene.beam_model`` resolved for a stop-time query:
        :func:`brake_mol.analysis.model_choice.choose`) and why; a reduced model's error
        bound is the ``model`` component.
    time_scale : float or None
        Seconds per scaled time unit of a physical scene (its ``str`` is then in s); None
        for a scaled scene.
    gradient : Sensitivities or None
        With ``gradient=`` names: dT*/dθ of each, with its error and elasticity
        (:func:`brake_mol.sensitivities`, in the scene's units).
    """

    value: float
    error: float
    components: dict[str, float]
    near_jump: bool
    runs: list[dict[str, Any]] = field(default_factory=list)
    wall_time: float = 0.0
    model: str = "full"
    model_reason: str = ""
    time_scale: float | None = None
    gradient: Any = None

    def in_si(self, scene: Scene) -> tuple[float, float]:
        """(T*, error bar) in s for the physical ``scene`` it was computed for."""
        if getattr(scene, "physical", None) is None:
            raise SceneError("in_si: the scene is scaled (no physical description)")
        ts = scene.physical.scales().time
        return self.value * ts, self.error * ts

    @property
    def cost_ratio(self) -> float:
        """Wall time of all runs over that of the query alone."""
        q = self.runs[0]["wall_time"] if self.runs else 0.0
        return self.wall_time / q if q > 0 else math.nan

    def __str__(self) -> str:
        if math.isinf(self.value) and self.error == 0.0:
            why = self.runs[0].get("message") if self.runs else ""
            return f"T* = inf in every run ({why or 'the wheel did not stop'})"
        ts = self.time_scale or 1.0
        u = " s" if self.time_scale else ""
        parts = ", ".join(
            f"{k} {v * ts:.0e}{u}" if v else f"{k} 0" for k, v in self.components.items()
        )
        flag = "  [near a jump of T*: companions disagree]" if self.near_jump else ""
        beam = f"  [{self.model} beam]" if self.model != "full" else ""
        return (
            f"T* = {format_with_error(self.value * ts, self.error * ts)}{u} ({parts}){flag}{beam}"
        )


def companion_options(sol, tighten: float = 10.0) -> tuple[dict, float]:
    """The options of ``sol``'s tolerance companion and the factor of its difference
    (:func:`tolerance_error`): :func:`tightened` of ``sol.options``."""
    return tightened(sol.options, tighten)


def tightened(options: dict, tighten: float = 10.0) -> tuple[dict, float]:
    """A run's options (its method's accuracy setting included: ``rtol``, or ``dt`` for the
    paper's scheme) made into its tolerance companion's, and the factor of their difference:
    ``rtol`` and ``atol`` divided by ``tighten`` (factor 1) for the adaptive methods, ``dt``
    halved (Richardson, factor 2) for the paper's scheme; ``max_steps`` raised with them (×4
    at rtol/10, ×2 at dt/2: the companion takes more steps than the run it checks); no
    fields, no energy, no wheel, no output times."""
    opts = dict(options)
    for k in ("t_eval", "n_field_times", "save_every"):
        opts.pop(k, None)
    opts.update({k: False for k in ("fields", "energy") if k in opts})
    if "rtol" in opts:  # an adaptive method
        opts["rtol"] = opts["rtol"] / tighten
        if isinstance(opts.get("atol"), (int, float)):
            opts["atol"] = opts["atol"] / tighten
        factor = 1.0
    else:  # the paper's scheme: first order in dt
        opts["dt"] = opts["dt"] / 2.0
        factor = 2.0
    if "max_steps" in opts:  # the companion takes more steps than the run it checks: twice
        # the fixed steps at dt/2; ~10^(1/q) more adaptive steps at rtol/10 (order q ≥ 2)
        opts["max_steps"] = int(opts["max_steps"] * (2 if "dt" in opts else 4))
    for k in [k for k in opts if k.startswith("wheel")]:
        opts.pop(k)
    return opts, factor


def tolerance_error(sol, tighten: float = 10.0) -> float:
    """The tolerance part of the error of ``sol.stop_time``: one companion run of the same
    scene and method with the accuracy setting tightened.

    Adaptive methods: ``|T* − T*(rtol / tighten)|`` (``atol`` tightened alike). The paper's
    fixed-step scheme, first order in Δt: ``|T* − T*(Δt / 2)| · 2/(2 − 1)``, the Richardson
    estimate. The companion keeps no fields, no energy and no wheel (none feeds back on T*).
    The mesh and friction parts are not included (:func:`stopping_time_estimate` adds them).

    Returns
    -------
    float
        The error estimate; ``math.inf`` if one run stops and the other does not.

    Raises
    ------
    SceneError
        If ``sol`` has no stop time.
    """
    if sol.stop_time is None:
        raise SceneError("tolerance_error: the solution has no stop time (sol.stop_time is None)")
    if not (isinstance(tighten, (int, float)) and tighten > 1):
        raise SceneError(f"tighten = {tighten!r}: must be > 1")
    from brake_mol.solvers import simulate

    opts, factor = companion_options(sol, tighten)
    other = simulate(sol.scene.replace(wheel_model="none"), sol.method, **opts)
    if other.stop_time is None:
        return math.inf
    return factor * abs(float(sol.stop_time) - float(other.stop_time))


def friction_error(sol) -> float:
    """The friction part of the error of ``sol.stop_time`` when its friction is the
    regularised sign: |T* − T*(the exact inclusion)| (ida, the same options; 0 for the
    exact inclusion, which has no ε, and for a quasi-static beam, which never sticks)."""
    if sol.stop_time is None:
        raise SceneError("friction_error: the solution has no stop time (sol.stop_time is None)")
    if sol.friction_modes is not None or sol.method == "paper" or sol.model != "full":
        return 0.0
    from brake_mol.solvers import simulate

    keep = ("rtol", "atol", "max_steps", "max_step", "first_step", "max_order")
    opts = {k: v for k, v in sol.options.items() if k in keep}  # the same tolerances
    opts.update(fields=False, energy=False)
    exact = simulate(sol.scene.replace(wheel_model="none", friction="switching"), "ida", **opts)
    if exact.stop_time is None:
        return math.inf
    return abs(float(sol.stop_time) - float(exact.stop_time))


def _run(label: str, scene: Scene, method: str, rtol: float, options: dict) -> dict[str, Any]:
    from brake_mol.solvers import stop_time_run

    t0 = time.perf_counter()
    sol = stop_time_run(scene, method, **dict(options, rtol=rtol))
    modes = sol.friction_modes
    return {
        "label": label,
        "n_elements": scene.n_elements,
        # a reduced beam's heat mesh (what its mesh companion refines): None for the full beam
        "heat_elements": sol.stats.get("heat_elements") if sol.model != "full" else None,
        "rtol": rtol,
        "friction": scene.friction,
        "stop_time": math.inf if sol.stop_time is None else float(sol.stop_time),
        "stick_phases": (sum(1 for m in modes if m[2] == "stick") if modes else None),
        "final_mode": modes[-1][2] if modes else None,
        "wall_time": time.perf_counter() - t0,
        "horizon": float(sol.scene.t_end),
        "message": sol.message if sol.stop_time is None else "",
    }


def _run_task(shared: tuple, k: int) -> dict[str, Any]:
    """The executor's task (:mod:`brake_mol.parallel.executor`): the k-th companion run."""
    runs, options = shared
    return _run(*runs[k], options)


def stopping_time_estimate(
    scene: Scene,
    method: str = "ida",
    *,
    rtol: float = 1e-8,
    refine: int = 2,
    tighten: float = 10.0,
    workers: int = 1,
    t_end: float | None = None,
    gradient: Any = None,
    **options: Any,
) -> StopTimeEstimate:
    """T* of ``scene`` with an error bar from companion runs.

    Parameters
    ----------
    scene : Scene
        The query; ``scene.friction`` chooses the model (``"switching"``, or ``"auto"`` with
        ida: the exact inclusion; ``"regularised"``: sgn_ε, whose error against the exact
        one is then a component of the bar).
    method : {"ida", "cvode"}
        An adaptive method (the exact inclusion runs with ``ida``).
    rtol : float
        The query's relative tolerance; the tolerance companion uses ``rtol / tighten``.
    refine : int
        The mesh companion has ``refine × n_elements`` elements.
    workers : int
        Processes for the query and its companions (3 or 4 runs; default 1: one after the
        other in this process). With 2, the longest (the mesh companion) runs beside the
        others (:mod:`brake_mol.parallel.executor`).
    t_end : float, optional
        Caps every run at this time; by default each runs until the wheel stops
        (:mod:`brake_mol.solvers.horizon`).
    gradient : str or sequence of str, optional
        Also T*'s derivatives with respect to these scene fields (or a physical scene's SI
        inputs): ``est.gradient``, a :class:`~brake_mol.Sensitivities` (one more
        forward-sensitivity run and its companion).
    **options
        Passed to every run (e.g. ``atol``, ``max_steps``).

    Returns
    -------
    StopTimeEstimate
    """
    est = _estimate(scene, method, rtol, refine, tighten, workers, t_end, options)
    if gradient is None:
        return est
    import dataclasses

    from brake_mol.derivatives.sensitivities import sensitivities

    s = sensitivities(scene, "stop_time", gradient, rtol=max(rtol, 1e-12))
    return dataclasses.replace(est, gradient=s)


def _estimate(scene, method, rtol, refine, tighten, workers, t_end, options) -> StopTimeEstimate:
    """:func:`stopping_time_estimate` without the gradient."""
    if not isinstance(scene, Scene):
        raise SceneError(f"scene must be a brake_mol.Scene, got {type(scene).__name__}")
    if method not in ("ida", "cvode"):
        raise SceneError(
            f"stopping_time_estimate: method = {method!r}: must be 'ida' or "
            "'cvode' (the paper's fixed-step scheme has no tolerance)"
        )
    if not (isinstance(rtol, (int, float)) and 1e-12 <= rtol <= 1e-4):
        raise SceneError(
            f"rtol = {rtol!r}: valid range [1e-12, 1e-4] (the tolerance companion runs at rtol/10)"
        )
    if not (isinstance(refine, int) and refine >= 2):
        raise SceneError(f"refine = {refine!r}: must be an integer >= 2")
    if not (isinstance(tighten, (int, float)) and tighten > 1 and rtol / tighten >= 1e-13):
        raise SceneError(f"tighten = {tighten!r}: must be > 1 with rtol/tighten >= 1e-13")
    from brake_mol.solvers import stop_time_scene

    scene, why = stop_time_scene(scene, method, reason=True)
    model = scene.beam_model
    from brake_mol.parallel.executor import Lost, check_workers, executor

    workers = check_workers(workers)
    t0 = time.perf_counter()
    plan = [
        ("query", scene, method, rtol),
        ("tolerance", scene, method, rtol / tighten),
        ("mesh", _refined(scene, refine), method, rtol),
    ]
    if scene.friction != "switching":
        plan.append(("friction", scene.replace(friction="switching"), "ida", rtol))
    if model == "modal":  # its truncation measured: twice the modes
        from brake_mol.analysis.model_choice import modal_modes

        plan.append(("model", scene.replace(beam_modes=2 * modal_modes(scene)), method, rtol))
    order = sorted(range(len(plan)), key=lambda k: plan[k][0] != "mesh")  # longest first
    options = dict(options, t_end=t_end)
    import warnings

    from brake_mol.errors import PlausibilityWarning

    with warnings.catch_warnings(record=True) as told:  # each run's: said once below
        warnings.simplefilter("always", PlausibilityWarning)
        with executor("local", workers, shared=(plan, options), tasks=len(plan)) as ex:
            done = dict(zip(order, ex.map(_run_task, order)))
    for text in dict.fromkeys(str(w.message) for w in told if w.category is PlausibilityWarning):
        warnings.warn(text, PlausibilityWarning, stacklevel=2)
    for w in told:
        if w.category is not PlausibilityWarning:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    for k, r in done.items():
        if isinstance(r, Lost):
            from brake_mol.errors import SolverError

            raise SolverError(f"stopping_time_estimate: the {plan[k][0]} run was lost: {r.why}")
    runs = [done[k] for k in range(len(plan))]
    query, tol, fine = runs[:3]
    by = {plan[k][0]: runs[k] for k in range(len(plan))}
    exact, richer = by.get("friction"), by.get("model")
    T = query["stop_time"]
    order = 1.0  # the lower of T*'s observed orders in Δx (module docstring)
    richardson = refine**order / (refine**order - 1.0)
    stops = {math.isfinite(r["stop_time"]) for r in runs}
    said = {
        "model": model,
        "model_reason": why,
        "time_scale": None if scene.physical is None else scene.physical.scales().time,
    }
    if stops == {False}:
        comp = {"tolerance": 0.0, "mesh": 0.0, "friction": 0.0, "model": 0.0}
        return StopTimeEstimate(T, 0.0, comp, False, runs, time.perf_counter() - t0, **said)
    if len(stops) > 1:
        comp = {
            "tolerance": math.inf
            if not math.isfinite(tol["stop_time"]) or not math.isfinite(T)
            else abs(T - tol["stop_time"]),
            "mesh": math.inf,
            "friction": math.inf,
            "model": math.inf,
        }
        return StopTimeEstimate(T, math.inf, comp, True, runs, time.perf_counter() - t0, **said)
    comp = {
        "tolerance": abs(T - tol["stop_time"]),
        "mesh": richardson * abs(T - fine["stop_time"]),
        "friction": abs(T - exact["stop_time"]) if exact is not None else 0.0,
        "model": abs(T - richer["stop_time"])
        if richer is not None
        else model_error(scene) * abs(T),
    }
    error = sum(comp.values())
    sequences = {(r["stick_phases"], r["final_mode"]) for r in runs if r["friction"] == "switching"}
    companions = (comp["tolerance"], comp["mesh"], comp["friction"])  # not the model's bound
    near = len(sequences) > 1 or max(companions) > JUMP_FRACTION * T
    return StopTimeEstimate(T, error, comp, near, runs, time.perf_counter() - t0, **said)


def _refined(scene: Scene, refine: int) -> Scene:
    """The mesh companion's scene: ``refine`` × the elements of every field's mesh (a
    reduced beam's heat mesh, :func:`brake_mol.analysis.model_choice.heat_mesh`)."""
    out = scene.replace(n_elements=refine * scene.n_elements)
    if scene.beam_model != "full":
        out = out.replace(heat_elements=refine * (scene.heat_elements or 40))
    return out


def model_error(scene: Scene) -> float:
    """The relative error bound on T* of the scene's (resolved) beam model: 0 for the full
    model, :func:`brake_mol.analysis.model_choice.quasi_static_error` for the quasi-static
    one."""
    if scene.beam_model == "quasi-static":
        from brake_mol.analysis.model_choice import quasi_static_error

        return quasi_static_error(scene)
    return 0.0
