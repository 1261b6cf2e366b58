"""Sensitivities of measured series (issue 39): d(ω, θ_tip, ξ, u_tip, the friction force, …)
/dθ at given times, from one forward-sensitivity run — the Jacobian a fit needs
(:func:`brake_mol.identify` with ``jacobian="sensitivities"``).

A column c of the observation row (:mod:`brake_mol.solution.schema`) is a function
obs_c(t, y; θ) of the state, so along the run

    d obs_c/dθ_k = ∂obs_c/∂y · s_k/θ̂_k + ∂obs_c/∂θ_k,

the first a central difference of obs_c along s_k (obs is cheap: no solve), the second the
parameter's stencil on the perturbed systems' observations. After the stop the series are
held as a stop-time run holds them (ω = 0, the rest at their value at T*), whose
derivatives then carry the stop's: d v(T*)/dθ = (d v/dθ)(T*) + v'(T*) dT*/dθ.
"""

from __future__ import annotations

import numpy as np

from brake_mol.errors import SceneError

__all__ = ["series_sensitivities"]

#: how far a difference along s_k moves the state, relative to its size.
ALONG = 1e-6


#: the series a friction mode changes the formula of (0 while stuck, the stick force)
MODE_DEPENDENT = ("frictional_power", "beam_heat_flux", "friction_force")


def _model_of(scene, names):
    """The beam model a plain simulation of ``scene`` solves (what a fit's residuals
    compare); with the exact inclusion, the series whose formula the friction mode changes
    are refused (their sensitivities would be observed in the last phase's mode)."""
    from brake_mol.solvers.spec import make_spec

    spec = make_spec("ida", scene, {"fields": False, "energy": False})
    switching = spec.beam_model in ("full", "modal") and spec.friction == "switching"
    bad = [nm for nm in names if nm in MODE_DEPENDENT] if switching else []
    if bad:
        raise SceneError(
            f"jacobian='sensitivities': {', '.join(bad)} with the exact inclusion (friction "
            f"= {spec.friction!r}): their formula changes with the friction mode, and their "
            "derivatives are not carried through the switches; fit the tip temperature, ω, "
            "the displacement or the wear, or use jacobian = 'differences'"
        )
    return spec.beam_model


def _along(y, s) -> float:
    """The step of a difference along a sensitivity s: the state moved by ~1e-6 of its size
    (s grows to 1e4 of the state through stick–slip)."""
    size = max(float(np.max(np.abs(y))), 1.0)
    return ALONG * size / max(float(np.max(np.abs(s))), 1e-300)


def series_sensitivities(scene, names, wrt, t, *, rtol: float, heat=None):
    """The series ``names`` at the times ``t`` (scaled) and their derivatives with respect
    to the scene fields ``wrt`` (scaled fields, also on a physical scene: what a fit varies).
    ``heat`` fixes the quasi-static beam's heat mesh (a difference check).

    Returns
    -------
    values : dict
        {name: array (len(t),)}.
    jacobian : dict
        {name: array (len(t), len(wrt))}, per unit of each field.
    stopped : bool
        The wheel stopped before t[-1] (the rest of the series held).
    """
    from brake_mol.derivatives.parameters import RELATIVE_STEP, parameters
    from brake_mol.derivatives.run import forward_run
    from brake_mol.solution.schema import Col

    model = _model_of(scene, names)
    pars = parameters(scene, wrt, fields=True)
    t = np.asarray(t, dtype=float)
    run = forward_run(scene, pars, (), model=model, rtol=rtol, t_eval=t, heat=heat)
    base, perturbed = run["systems"]
    states = run["states"]  # (t, Y, YP) at each t ≤ the stop
    n, m = run["stats"]["state_unknowns"], len(pars)
    cols = [getattr(Col, nm.upper()) for nm in names]
    scale = np.array([p.scale for p in pars])

    def obs(system, tt, y):
        return system.observe(tt, np.ascontiguousarray(y))[cols]

    def derivative_at(tt, Y):
        y = Y[:n]
        S = Y[n:].reshape(m, n)
        D = np.empty((len(cols), m))
        for k, (par, systems) in enumerate(zip(pars, perturbed)):
            d = _along(y, S[k])
            along = (obs(base, tt, y + d * S[k]) - obs(base, tt, y - d * S[k])) / (2 * d)
            explicit = np.zeros(len(cols))
            for w, sysk in zip(par.weights, systems):
                explicit += w * obs(base if sysk is None else sysk, tt, y)
            D[:, k] = (along + explicit / RELATIVE_STEP) / scale[k]
        return D

    values = {nm: np.empty(t.size) for nm in names}
    jac = {nm: np.empty((t.size, m)) for nm in names}
    for i, (tt, Y, _) in enumerate(states):
        v = obs(base, tt, Y[:n])
        D = derivative_at(tt, Y)
        for j, nm in enumerate(names):
            values[nm][i] = v[j]
            jac[nm][i] = D[j]
    held = len(states)
    stopped = held < t.size
    if stopped:
        T, Y, YP = run["stop_state"]
        dT = run["derivatives_scaled"]["stop_time"]
        v = obs(base, T, Y[:n])
        D = derivative_at(T, Y)
        dt = 1e-7 * max(T, 1e-300)
        rate = (obs(base, T + dt, Y[:n] + dt * YP[:n]) - obs(base, T - dt, Y[:n] - dt * YP[:n])) / (
            2 * dt
        )
        for j, nm in enumerate(names):
            if nm == "omega":  # stopped: at rest
                values[nm][held:] = 0.0
                jac[nm][held:] = 0.0
            else:
                values[nm][held:] = v[j]
                jac[nm][held:] = D[j] + rate[j] * dT
    return values, jac, stopped
