"""The runner of the SUNDIALS methods (SPEC §6 ``ida`` and ``cvode``): a scene and a checked
:class:`~brake_mol.solvers.spec.RunSpec` in, a :class:`~brake_mol.solution.result.Solution` out.

What runs is read from the registry (:mod:`.registry`) alone: the method's system for the
friction treatment (IDA's residual system, the exact inclusion's mode-switching one, CVODE's
modal system), wrapped by a wheel coupling that puts θ_w in the state (``monolithic``), and
the friction treatment's event handler for the one driver (:func:`.driver.integrate`). A
failure raises :class:`~brake_mol.errors.SolverError` with t, ω, the SUNDIALS flag and a
hint, carrying the partial record as a Solution of status "failed" (``simulate(...,
throw=False)`` returns it).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from brake_mol.errors import SolverError
from brake_mol.jit_clock import compile_clock, compiling_note, take_compile_time
from brake_mol.scene.scene import Scene
from brake_mol.solution.result import Solution
from brake_mol.solution.schema import Col
from brake_mol.solvers.budget import step_watch, too_many_steps
from brake_mol.solvers.driver import TerminalStop, integrate
from brake_mol.solvers.registry import COUPLINGS, FRICTIONS, load, method_info
from brake_mol.solvers.spec import RunSpec

__all__ = ["run_sundials", "make_system"]


def make_system(scene: Scene, spec: RunSpec):
    """The system a spec integrates: the method's system for its friction treatment, inside
    the wheel coupling's system when the coupling puts the wheel in the state."""
    info = method_info(spec.method)
    if spec.beam_model != "full":
        factory = load(dict(info.reduced)[spec.beam_model])
        return factory(scene, energy=spec.save.energy, friction=spec.friction)
    mechanics = load(info.system(spec.friction))
    coupling = COUPLINGS.get(spec.coupling) if spec.coupling else None
    energy = spec.save.energy
    if coupling is not None and coupling.system:
        return load(coupling.system)(
            scene, energy=energy, mechanics=mechanics, **spec.wheel_options()
        )
    note = getattr(mechanics, "setup_note", None)
    if note is not None and note(scene):
        from brake_mol.progress import note as say

        say(spec.progress, note(scene))
    return mechanics(scene, energy=energy)


def run_sundials(scene: Scene, spec: RunSpec) -> Solution:
    """Integrate ``scene`` as ``spec`` says with IDA or CVODE (:func:`.driver.integrate`).

    A KeyboardInterrupt (Ctrl-C) ends the run where it is: the Solution holds what was
    computed, with ``status = "interrupted"``.
    """
    o = spec.solver
    wall0 = time.perf_counter()
    with compile_clock(compiling_note(spec.progress)) as clock:
        system = make_system(scene, spec)
        solver = system.make_solver(
            rtol=o["rtol"],
            atol=o["atol"],
            linsolver=o["linsolver"],
            max_step=o["max_step"],
            first_step=o["first_step"],
            max_order=o["max_order"],
            max_steps=o["max_steps"],
        )
        if getattr(system, "never_sticks", False):  # a reduced beam that cannot stick
            handler = TerminalStop()
        else:
            handler = load(FRICTIONS[spec.friction].handler)(system, spec)
        setup = time.perf_counter() - wall0
        compiled_in_setup = clock.seconds
        from brake_mol.progress import make_progress

        report = make_progress(spec.progress, scene.t_end, scene=scene)
        save = spec.save
        watch = step_watch(scene, spec.method, o)
        try:
            rec = integrate(
                system,
                solver,
                scene.t_end,
                handler=handler,
                t_eval=save.times,
                fields=save.fields,
                n_field_times=save.n_field_times,
                max_steps=o["max_steps"],
                report=report,
                watch=watch,
            )
        finally:
            if report is not None:
                report.close()
    integrate_time = time.perf_counter() - wall0 - setup
    O, extra_fields, extra_stats = handler.finish(rec.obs, rec.extra)
    stats: dict[str, Any] = system.stats(solver)
    stats.update(extra_stats)
    stats["sundials_function_evals"] = rec.nfev
    stats["sundials_jacobian_evals"] = rec.njev
    stats.update(
        setup_time=setup, solver_time=integrate_time, wall_time=time.perf_counter() - wall0
    )
    take_compile_time(stats, clock.seconds, in_setup=compiled_in_setup)
    fields = None
    if save.fields and rec.kept:
        UF, TF = zip(*(system.fields(t, y) for t, y in rec.kept))
        fields = (np.array([t for t, _ in rec.kept]), np.array(UF), np.array(TF))
    failure = None
    if rec.failure is not None:
        code, why, t_fail, whole = rec.failure
        omega = rec.failure_omega if rec.failure_omega is not None else float(O[-1, Col.OMEGA])
        hint = handler.hint(scene)
        if code == -1 and not whole:
            why, hint = too_many_steps(scene, o, t_fail, stats.get("steps"), hint)
        from brake_mol.solution.units import value_text as vt

        message = (
            why
            if whole
            else (
                f"{spec.method} failed at t = {vt(scene, 'time', t_fail, '.9g')}{handler.where()} "
                f"(omega = {vt(scene, 'angular_speed', omega)}, after "
                f"{stats.get('steps', '?')} steps): flag {code}: {why} Hint: {hint}"
            )
        )
        failure = (code, message, t_fail)
    wheel = system.wheel_result() if hasattr(system, "wheel_result") else None
    sol = Solution.from_observations(
        scene,
        spec.method,
        O,
        energy=save.energy,
        fields=fields,
        stop_time=rec.stop_time,
        stats=stats,
        interrupted=rec.status == "interrupted",
        failure=None if failure is None else failure[:2],
        options=spec.options(),
        wheel=wheel,
        model=spec.beam_model,
        model_reason=spec.model_reason,
        **extra_fields,
    )
    if failure is not None:
        raise SolverError(
            failure[1], t=failure[2], omega=float(O[-1, Col.OMEGA]), code=failure[0], partial=sol
        )
    return sol
