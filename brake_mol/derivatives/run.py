"""One forward-sensitivity run and the derivatives of its answers (issue 39).

The outputs and their derivatives at the stop (Hindmarsh & Serban, IDAS guide §2.5; the
event's implicit function theorem):

* stop time T*, the root of g = ω − ω_stop:  dT*/dθ = −(s_ω(T*) − dω_stop/dθ) / ω'(T*);
* peak tip temperature P = max_t θ(0, t): at an interior maximum (a root of θ_tip' = 0)
  dP/dθ = s_tip(t_P) (the envelope theorem: θ_tip' = 0 there); a maximum at the stop
  (still rising) moves with it: dP/dθ = s_tip(T*) + θ_tip'(T*) dT*/dθ;
* wear at the stop ξ(T*): dξ/dθ = s_ξ(T*) + ξ'(T*) dT*/dθ.

On a physical scene each output is SI = a(θ) · scaled + b(θ), and a parameter moves the
scales too: d SI/dθ = a dv/dθ + v da/dθ + db/dθ (a, b differenced on the parameter's
stencil).
"""

from __future__ import annotations

import math
import time

import numpy as np

from brake_mol.errors import SceneError, SolverError

__all__ = ["OUTPUTS", "forward_run"]

#: output name: (what, quantity of :mod:`brake_mol.solution.units`)
OUTPUTS = {
    "stop_time": ("stopping time T*", "time"),
    "peak_tip_temperature": ("peak tip temperature", "temperature"),
    "wear": ("wear at the stop", "length"),
}


def check_outputs(outputs) -> tuple[str, ...]:
    names = (outputs,) if isinstance(outputs, str) else tuple(outputs)
    if not names:
        raise SceneError(f"outputs: none given; choose from {', '.join(OUTPUTS)}")
    for n in names:
        if n not in OUTPUTS:
            raise SceneError(f"outputs: unknown output {n!r}; choose from {', '.join(OUTPUTS)}")
    if len(set(names)) != len(names):
        raise SceneError(f"outputs: {names!r} names an output twice")
    return names


def resolved_scene(scene):
    """(scene, model, why, friction note): the scene a sensitivity run solves — the beam model
    a stop-time query would choose, with its friction treatment (the exact inclusion's
    switches are carried: :mod:`.switches`)."""
    from brake_mol.solvers import stop_time_scene

    sc, why = stop_time_scene(scene, "ida", reason=True)
    return sc, sc.beam_model, why, ""


def _switching(scene, model: str) -> bool:
    """Whether the run carries the exact inclusion's friction modes (the quasi-static beam's
    tip never sticks: it has none)."""
    return model in ("full", "modal") and scene.friction == "switching"


def _systems(scene, params, model, heat=None):
    from brake_mol.solvers.ida import IDASystem
    from brake_mol.solvers.quasi_static import QuasiStaticSystem
    from brake_mol.solvers.switching import SwitchingSystem

    switching = _switching(scene, model)

    if model == "quasi-static":
        base = QuasiStaticSystem(scene, energy=False, heat=heat)

        def make(sc):
            return QuasiStaticSystem(sc, energy=False, heat=base.heat)
    elif model == "modal":
        from brake_mol.solvers.modal import ModalSwitchingSystem, ModalSystem

        cls = ModalSwitchingSystem if switching else ModalSystem
        base = cls(scene, energy=False, heat=heat)

        def make(sc):  # the same modes and heat mesh (the derivatives of one model)
            return cls(sc, energy=False, modes=base.k, heat=base.heat)
    else:
        cls = SwitchingSystem if switching else IDASystem
        base = cls(scene, energy=False)

        def make(sc):
            return cls(sc, energy=False)

    perturbed = [[None if s is None else make(s) for s in p.scenes] for p in params]
    return base, perturbed


def _affine(scene, quantity: str) -> tuple[float, float]:
    from brake_mol.solution.units import units_of

    u = units_of(scene)
    b = float(u.convert(quantity, 0.0))
    return float(u.convert(quantity, 1.0)) - b, b


def _stencil_derivative(par, f, at_zero: float) -> float:
    """d f(scene)/dθ on the parameter's stencil (f of each perturbed scene)."""
    acc = 0.0
    for w, sc in zip(par.weights, par.scenes):
        acc += w * (at_zero if sc is None else f(sc))
    return acc / par.step


def forward_run(
    scene,
    params,
    outputs,
    *,
    model: str,
    rtol: float,
    atol=None,
    heat=None,
    t_eval=None,
    report=None,
) -> dict:
    """Integrate the state and its sensitivities to the stop (``scene`` as
    :func:`resolved_scene` gives it, ``model`` its beam model); the outputs (scaled and in the
    scene's units) and their derivatives d output / d θ_k in the scene's units.

    The perturbed systems share the base's meshes (the quasi-static beam's graded heat mesh,
    which the scales choose, would move with the parameters): these are the derivatives of
    the discretised model; ``heat`` fixes that mesh (a finite difference of two runs that
    compares with them). ``t_eval``: also the states at these times (before the stop; the
    run ends at the last), for :mod:`.series`. ``report``: a
    :class:`~brake_mol.progress.Progress`, updated ~200 times over a stop near the rigid estimate.

    Returns
    -------
    dict
        ``values`` {output: value}, ``derivatives`` {output: array (m,)}, ``stats``.
    """
    from brake_mol.derivatives.forward import ForwardSystem
    from brake_mol.solvers.horizon import first_horizon
    from brake_mol.solvers.layout import OMEGA, XI

    wall0 = time.perf_counter()
    base, perturbed = _systems(scene, params, model, heat)
    fwd = ForwardSystem(base, params, perturbed)
    n, m = fwd.n, fwd.m
    tip = int(base.ith[0])
    prescribed = bool(getattr(base, "prescribed", False))
    if prescribed:
        raise SceneError(
            "sensitivities: the wheel is driven at a prescribed speed (omega_prescribed): it "
            "does not stop; the outputs need a free wheel"
        )
    if t_eval is not None:
        t_eval = np.asarray(t_eval, dtype=float)
        t_end = float(t_eval[-1])
    else:
        t_end = 4.0 * first_horizon(scene)
    switches = None
    if _switching(scene, model):
        from brake_mol.derivatives.switches import Switches

        switches = Switches(fwd, rtol, atol)
        switches.start()
    solver = fwd.make_solver(
        rtol=rtol,
        atol=atol,
        stop_omega=scene.stop_omega,
        tip=tip,
        prescribed=prescribed,
        gap=None if switches is None else switches.gap,
    )
    Y0, YP0 = fwd.initial_state()
    solver.init_step(0.0, Y0, YP0)
    peaks = []  # (t, Y, YP) at each interior maximum of θ_tip
    states = []  # (t, Y, YP) at each output time before the stop
    stop = None
    last = (0.0, Y0, YP0)
    targets = [t_end] if t_eval is None else list(t_eval)
    if report is not None and report.t_end is None:
        report.t_end = t_end
    # ~200 reports over a stop near the rigid estimate (the first horizon is 3 of it)
    chunk = min(t_end, first_horizon(scene)) / 600.0 if report is not None else math.inf
    k = 0
    while k < len(targets):  # SUNDIALS' own loop, returning at each output time and root
        target = targets[k]
        if target <= last[0]:  # an output at t = 0 (or repeated)
            states.append((target, *last[1:]))
            k += 1
            continue
        goal = min(target, last[0] + chunk)  # an intermediate time for the report
        res = solver.step(goal, method="normal", tstop=t_end)
        if not res.success:
            t_f = max(float(res.t), fwd.last_t)
            raise SolverError(
                f"sensitivities: ida failed at t = {t_f:.9g} (omega = "
                f"{float(last[1][OMEGA]):.6g} at t = {last[0]:.6g}, after "
                f"{fwd.attempts - fwd.rejected} steps): flag {res.status}: {res.message} "
                "Hint: loosen rtol, or take fewer parameters at a time",
                t=t_f,
                omega=float(last[1][OMEGA]),
                code=int(res.status),
            )
        t, Y, YP = float(res.t), np.array(res.y), np.array(res.yp)
        last = (t, Y, YP)
        if report is not None:
            report.update(t, float(base.omega(t, Y[:n])), fwd.attempts)
        if res.status == 2:
            if Y[OMEGA] <= scene.stop_omega * (1.0 + 1e-9) + 1e-12:
                stop = (t, Y, YP)
                break
            fired = np.asarray(res.i_events)[-1] if res.i_events is not None else ()
            if switches is not None and len(fired) > 2 and fired[2] != 0:
                Y, YP = switches.switch(t, Y, YP)
                solver.init_step(t, Y, YP)
                last = (t, Y, YP)
                continue
            peaks.append((t, Y, YP))
            continue
        if t < target:  # an intermediate time
            continue
        if t_eval is not None:
            states.append((t, Y, YP))
        k += 1
    t_fin, Y, YP = stop if stop is not None else last
    # ------------------------------------------------------------------ outputs (scaled)
    S = Y[n:].reshape(m, n)
    scale = np.array([p.scale for p in params])
    stopped = stop is not None
    vals, ders = {}, {}
    if stopped:
        d_stop = np.array(
            [_stencil_derivative(p, lambda sc: sc.stop_omega, scene.stop_omega) for p in params]
        )
        dT = -(S[:, OMEGA] / scale - d_stop) / YP[OMEGA]
    else:
        dT = np.zeros(m)
    vals["stop_time"] = t_fin if stopped else math.nan
    ders["stop_time"] = dT if stopped else np.full(m, math.nan)
    # the peak: the largest of the interior maxima and the end state
    best = (Y[tip], S[:, tip] / scale + YP[tip] * dT)
    for _, Yp, _ in peaks:
        if Yp[tip] > best[0]:
            best = (Yp[tip], Yp[n:].reshape(m, n)[:, tip] / scale)
    for _, value, d_tip in [] if switches is None else switches.kinks:  # a kink at a switch
        if value > best[0]:
            best = (value, d_tip / scale)
    vals["peak_tip_temperature"], ders["peak_tip_temperature"] = float(best[0]), best[1]
    vals["wear"] = float(Y[XI])
    ders["wear"] = S[:, XI] / scale + YP[XI] * dT
    # ------------------------------------------------------------------ scene's units
    out_vals, out_ders = {}, {}
    for name in outputs:
        q = OUTPUTS[name][1]
        a, b = _affine(scene, q)
        v, dv = vals[name], ders[name]
        da = np.array(
            [_stencil_derivative(p, lambda sc, q=q: _affine(sc, q)[0], a) for p in params]
        )
        db = np.array(
            [_stencil_derivative(p, lambda sc, q=q: _affine(sc, q)[1], b) for p in params]
        )
        out_vals[name] = a * v + b
        out_ders[name] = a * dv + v * da + db
    stats = dict(
        steps=fwd.attempts - fwd.rejected,
        rejected_steps=fwd.rejected,
        residual_evals=fwd.n_res,
        jacobian_evals=fwd.n_jac,
        unknowns=fwd.size,
        state_unknowns=n,
        peaks=len(peaks),
        switches=0 if switches is None else switches.switches,
        stick_phases=0
        if switches is None
        else sum(1 for p in switches.close(t_fin) if p[2] == "stick"),
        stopped=stopped,
        t_end=t_fin,
        wall_time=time.perf_counter() - wall0,
        model=model,
    )
    return {
        "values": out_vals,
        "derivatives": out_ders,
        "scaled": vals,
        "derivatives_scaled": ders,
        "stats": stats,
        "systems": (base, perturbed),
        "states": states,
        "stop_state": stop,
    }
