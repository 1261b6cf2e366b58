"""Variable-step, variable-order integration with SUNDIALS (SPEC §6 ``ida`` and ``cvode``).

Both methods share this driver: one internal step at a time (``onestep`` with ``tstop =
t_end``), or interpolated outputs at ``t_eval`` that never force a step to end there; the stop
is a terminal root ω = stop_omega found by SUNDIALS' root finder. A failure raises
:class:`SolverError` with t, ω, the last step size, the SUNDIALS flag and a hint.
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..errors import SceneError, SolverError
from ..scene import Scene
from ..solution import Solution

def simulate_adaptive(scene: Scene, method: str = "ida", *, rtol: float = 1e-6,
                      atol: float | None = None, t_eval=None, fields: bool = True,
                      energy: bool = True, linsolver: str = "auto", max_steps: int = 2_000_000,
                      max_step: float = 0.0, first_step: float = 0.0,
                      max_order: int = 5, n_field_times: int = 501,
                      system_factory=None, progress=None) -> Solution:
    """Integrate ``scene`` with IDA (residual form) or CVODE (modal explicit form).

    Parameters
    ----------
    scene : Scene
    method : {"ida", "cvode"}
    rtol : float
        Relative tolerance, in [1e-13, 1e-4] (:mod:`.options`: looser under-resolves stick–slip).
    atol : float, optional
        Absolute tolerance for every unknown. Default: rtol times each unknown's typical
        magnitude (:meth:`ResidualSystem.scales`), so rtol alone sets the accuracy.
    t_eval : array_like, optional
        Output times (interpolated; they do not restrict the steps). Default: every internal
        step.
    fields : bool
        Keep the beam fields u(x,t), θ(x,t): at every output time with ``t_eval``; when
        saving every step, at the first step past each of ``n_field_times`` evenly spaced
        times (``sol.field_t``), so a fine mesh does not keep a field per step.
    n_field_times : int
        See ``fields``.
    energy : bool
        Carry the frictional and viscous work as quadratures for the energy balance.
    linsolver : {"auto", "band", "sparse"}
        IDA's direct linear solver (``auto``: band).
    max_steps : int
        Total internal steps allowed before giving up with an error.
    max_step, first_step : float
        Passed to SUNDIALS (0: unbounded / automatic).
    max_order : int
        Maximum BDF order (1–5).
    system_factory : callable, optional
        ``factory(scene, energy) -> system`` replacing the method's own system (used by the
        monolithic wheel coupling, :mod:`.monolithic`); a system with ``wheel_result()``
        attaches its wheel outputs to the Solution.
    progress : bool or Progress, optional
        Report t, ω and steps on stderr while running (:mod:`brake_mol.progress`).

    A KeyboardInterrupt (Ctrl-C) ends the run where it is: the Solution holds what was
    computed, with ``status = "interrupted"``.
    """
    from .base import check_capabilities, load, method_info

    if scene.friction == "switching":
        raise SceneError("friction = 'switching': the exact stick-slip inclusion runs in "
                         "brake_mol.simulate(scene, 'ida') (solvers.switching), not here")
    check_capabilities(method, scene)
    from .options import check_all

    v = check_all(scene, rtol=rtol, atol=atol, t_eval=t_eval, fields=fields, energy=energy,
                  linsolver=linsolver, max_steps=max_steps, max_step=max_step,
                  first_step=first_step, max_order=max_order, n_field_times=n_field_times,
                  system_factory=system_factory, progress=progress)
    rtol, atol, t_eval = v["rtol"], v["atol"], v["t_eval"]
    wall0 = time.perf_counter()
    System = load(method_info(method).system)
    what = getattr(System, "setup_note", None)
    if what is not None and system_factory is None and what(scene):
        from ..progress import note

        note(progress, what(scene))
    system = (System if system_factory is None else system_factory)(scene, energy=energy)
    stepper = system.make_solver(rtol=rtol, atol=atol, linsolver=linsolver, max_step=max_step,
                                 first_step=first_step, max_order=max_order,
                                 max_steps=max_steps)
    setup = time.perf_counter() - wall0
    from ..progress import make_progress

    report = make_progress(progress, scene.t_end)
    interrupted = False
    if t_eval is None:
        O, kept, res, interrupted = _every_step(
            system, stepper, scene, max_steps, np.linspace(0.0, scene.t_end, n_field_times),
            report)
        status, message = res.status, res.message
    else:
        tspan = t_eval if t_eval[0] == 0.0 else np.concatenate([[0.0], t_eval])
        if tspan.size < 2:
            raise SceneError("t_eval: must hold a time > 0 (0 alone is the initial state)")
        if tspan.size == 2:  # as scikit-sundae's solve: CVODE's first step depends on it
            tspan = np.array([0.0, 0.5 * tspan[1], tspan[1]])
        T, Y, res, interrupted = _at_outputs(system, stepper, tspan, report)
        status, message = res.status, res.message
        T, Y = np.asarray(T), np.asarray(Y)
        keep = np.isin(T, t_eval) | (np.arange(T.size) == T.size - 1)
        if t_eval[0] != 0.0:
            keep[0] = False
        T, Y = T[keep], Y[keep]
        O = np.array([system.observe(t, y) for t, y in zip(T, Y)])
        compact = getattr(system, "compact", lambda y: y)
        kept = [(t, compact(y)) for t, y in zip(T, Y)]
    if report is not None:
        report.close()
    if status < 0 and not interrupted:
        t_fail = max(float(O[-1, 0]), system.last_t)
        omega = float(O[-1, 1])
        st = system.stats(stepper)
        if status == -1:
            message = (f"more than max_steps = {max_steps} steps; raise max_steps or loosen "
                       "the tolerances.")
        raise SolverError(
            f"{method} failed at t = {t_fail:.9g} (omega = {omega:.6g}, after "
            f"{st.get('steps', '?')} steps): flag {status}: {message} Hint: loosen rtol, or "
            f"raise eps (now {scene.eps:g}) if the friction switches too sharply.",
            t=t_fail, omega=omega, step=float("nan"))
    stop_time = float(O[-1, 0]) if status == 2 and not interrupted else None
    integrate = time.perf_counter() - wall0 - setup
    field_t = None
    if fields:
        UF, TF = zip(*(system.fields(y) for _, y in kept))
        field_t = np.array([t for t, _ in kept])
    stats: dict[str, Any] = system.stats(stepper)
    stats["sundials_function_evals"] = int(res.nfev)
    stats["sundials_jacobian_evals"] = int(res.njev)
    stats.update(setup_time=setup, solver_time=integrate, wall_time=time.perf_counter() - wall0)
    return Solution.from_observations(
        scene, method, O, energy=energy,
        fields=(field_t, np.array(UF), np.array(TF)) if fields else None,
        stop_time=stop_time, stats=stats, interrupted=interrupted,
        options={"rtol": float(rtol), "atol": "rtol*scale" if atol is None else float(atol),
                 "eps": scene.eps, "regularization": scene.regularization},
        wheel=system.wheel_result() if hasattr(system, "wheel_result") else None)


class _Interrupted:
    """The result of a run cut by Ctrl-C: no SUNDIALS flag, nothing more computed."""

    status, message, success, nfev, njev = 0, "interrupted", False, 0, 0

    def __init__(self, last=None) -> None:
        if last is not None:
            self.nfev, self.njev = int(last.nfev), int(last.njev)


def _at_outputs(system, stepper, tspan: np.ndarray, report):
    """Interpolated outputs at ``tspan`` (one ``normal`` SUNDIALS call per output: the
    outputs never end a step), until the terminal root or a failure.

    Returns (times, states, last result, interrupted).
    """
    y = system.start(stepper)
    T, Y = [0.0], [np.array(y)]
    res = None
    try:
        for t_out in tspan[1:]:
            res = stepper.step(float(t_out), method="normal", tstop=float(tspan[-1]))
            if not res.success:
                break
            T.append(float(res.t))
            Y.append(np.array(res.y))
            if report is not None:
                report.update(float(res.t), system.omega(float(res.t), res.y), system.attempts)
            if res.status == 2:
                break
    except KeyboardInterrupt:
        return T, Y, _Interrupted(res), True
    return T, Y, res, False


def _every_step(system, stepper, scene, max_steps: int, field_grid: np.ndarray, report=None):
    """Step by step (``onestep``, tstop = t_end): observe the state after every step.

    Returns (observations, kept states, last result, interrupted). Only the states at the
    first step past each time of ``field_grid`` (and the last one) are kept whole, so memory
    stays bounded on fine meshes.
    """
    compact = getattr(system, "compact", lambda y: y)
    y = system.start(stepper)
    obs = [system.observe(0.0, y)]
    kept = [(0.0, compact(y))]
    nxt = 1
    res = None
    try:
        while True:
            res = stepper.step(scene.t_end, method="onestep", tstop=scene.t_end)
            if not res.success:
                break
            t = float(res.t)
            obs.append(system.observe(t, res.y))
            if report is not None:
                report.update(t, float(obs[-1][1]), len(obs) - 1)
            last = res.status == 2 or t >= scene.t_end
            if last or (nxt < field_grid.size and t >= field_grid[nxt]):
                kept.append((t, compact(res.y)))
                while nxt < field_grid.size and t >= field_grid[nxt]:
                    nxt += 1
            if last:
                break
            if len(obs) > max_steps:
                raise SolverError(f"more than max_steps = {max_steps} steps by t = {t:.6g} "
                                  f"(omega = {obs[-1][1]:.6g}); raise max_steps or loosen the "
                                  "tolerances", t=t, omega=float(obs[-1][1]))
    except KeyboardInterrupt:
        if kept[-1][0] != obs[-1][0] and res is not None:
            kept.append((float(obs[-1][0]), compact(res.y)))
        return np.array(obs), kept, _Interrupted(res), True
    return np.array(obs), kept, res, False
