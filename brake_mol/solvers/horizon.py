"""How far a stop-time query looks: until the wheel stops, unless a t_end is given.

A scene's ``t_end`` is how long :func:`~brake_mol.simulate` runs; Examples 1–2 end at
t = 3 (the paper's figures), long before the wheel stops. A stop-time query
(:func:`~brake_mol.stopping_time`, :func:`~brake_mol.stopping_time_estimate`, a sweep,
``brake-mol stop-time``) asks when ω reaches ``stop_omega``, so by default it runs until then:

1. the first horizon is the larger of the scene's t_end and 3 × the rigid-beam estimate
   J (ω0 − ω_stop) / (h μ(h ω0, θ0) p*(0)) (2.22 with the tip at rest, μ and p at their
   initial values: the paper's law only falls as the tip heats and the slip grows, so T* is
   later: 1.6 × the estimate on Example 1, 1.7 × with p* = 120, ω0 = 15; a horizon past the
   stop costs nothing, the stop ends the run);
2. if the wheel has not stopped there, the next horizon extrapolates ω's rate of fall
   since the last horizon to ω_stop (at least twice, at most :data:`MAX_GROWTH` times the
   last), and the run is repeated from t = 0 (the integrators keep no state between runs;
   the repeats cost less than the last run, the horizons growing geometrically);
3. it gives up with ``inf`` when ω fell by less than :data:`STALL` of what was left to fall
   since the last horizon (p = 0: the wear or a p*(t) that ends took the contact away; the
   fixed-step scheme stuck in a chattering stick phase above ω_stop), or when the next
   horizon would pass :data:`MAX_HORIZON` × the first.

A ``t_end`` given to the query caps it: one run to that t_end. Either way an ``inf`` answer
carries a message naming the t_end it reached and how to look further.
"""

from __future__ import annotations

import math
from typing import Any

#: the horizon grows by at most this factor per repeat
MAX_GROWTH = 16.0
#: a query gives up past this multiple of its first horizon
MAX_HORIZON = 1.0e3
#: ω stalled: it fell by less than this fraction of what was left to fall since the last horizon
STALL = 1e-3


def rigid_estimate(scene) -> float:
    """J (ω0 − ω_stop) / (h μ p): the stopping time of a rigid beam at the initial friction
    (μ at |s| = h ω0 and θ0 = 0, H(p) at p = p*(0) − δ_w ξ0), or inf."""
    from brake_mol.physics.friction import hardness, mu_law_value

    try:
        p = max(float(scene.p_star_at([0.0])[0]) - scene.delta_w * scene.xi0, 0.0)
        mu = mu_law_value(scene, scene.h * scene.omega0, 0.0)  # θ0 = 0 (2.24)
        force = scene.h * mu * hardness(p, scene.delta_star)
    except Exception:  # noqa: BLE001 - no estimate: the scene's t_end is the first horizon
        return math.inf
    if not (force > 0 and math.isfinite(force)):
        return math.inf
    return scene.J * (scene.omega0 - scene.stop_omega) / force


def first_horizon(scene) -> float:
    """The first horizon of an open query: max(t_end, 3 × :func:`rigid_estimate`)."""
    est = rigid_estimate(scene)
    return max(scene.t_end, 3.0 * est) if math.isfinite(est) else scene.t_end


def next_horizon(
    scene, t_end: float, omega_end: float, t_last: float = 0.0, omega_last: float | None = None
) -> float | None:
    """The horizon after a run to ``t_end`` that ended at ``omega_end`` above the stop, from
    ω's fall since the last horizon (``t_last``, ``omega_last``; default the start), or
    None when ω stalled (module docstring, 3)."""
    w_last = scene.omega0 if omega_last is None else omega_last
    fall = w_last - omega_end
    if not (fall > STALL * (w_last - scene.stop_omega)) or t_end <= t_last:
        return None
    to_go = (omega_end - scene.stop_omega) / (fall / (t_end - t_last))
    return min(max(2.0 * t_end, 1.25 * (t_end + to_go)), MAX_GROWTH * t_end)


def not_stopped_message(t_end: float, omega: float, given: bool, why: str = "", scene=None) -> str:
    """The sentence an ``inf`` answer carries (t and ω in SI for a physical ``scene``)."""
    from brake_mol.solution.units import value_text as vt

    head = (
        f"the wheel did not stop by t_end = {vt(scene, 'time', t_end, 'g')} (omega = "
        f"{vt(scene, 'angular_speed', omega)} there)"
    )
    if given:
        return f"{head}: the t_end given caps the query; raise it, or leave it out to run until the stop"
    return f"{head}: {why}; pass a larger t_end to look further" if why else head


def run_until_stop(scene, method: str, t_end: float | None, run, **options: Any):
    """The Solution of a stop-time query (:func:`~brake_mol.solvers.stop_time_run` calls it
    with ``run(scene, method, **options)``, one run to ``scene.t_end``).

    ``t_end`` None: the horizons of the module docstring; a number: one run to it. A run that
    does not stop gets ``message`` (:func:`not_stopped_message`); ``sol.scene.t_end`` is the
    horizon it reached.
    """
    if t_end is not None:
        sol = run(scene.replace(t_end=t_end), method, **options)
        if _open(sol):
            sol.message = not_stopped_message(t_end, _omega_end(sol), True, scene=scene)
        return sol
    first = first_horizon(scene)
    horizon, last = first, (0.0, None)
    while True:
        sol = run(scene.replace(t_end=horizon), method, **options)
        if not _open(sol):
            return sol
        omega = _omega_end(sol)
        nxt = next_horizon(scene, horizon, omega, *last)
        if nxt is None:
            since = f"t = {last[0]:g}" if last[1] is not None else "the start"
            sol.message = not_stopped_message(
                horizon,
                omega,
                False,
                f"omega stopped falling since {since} (no contact pressure left, or a "
                "fixed-step run stuck in a stick phase)",
                scene=scene,
            )
            return sol
        if nxt > MAX_HORIZON * first:
            sol.message = not_stopped_message(
                horizon,
                omega,
                False,
                f"the query looks no further than {MAX_HORIZON:g}x its first horizon",
                scene=scene,
            )
            return sol
        horizon, last = nxt, (horizon, omega)


def _open(sol) -> bool:
    """A run that ended at its t_end without stopping (not failed, not interrupted)."""
    return sol.stop_time is None and sol.status == "t_end"


def _omega_end(sol) -> float:
    return float(sol.omega[-1]) if len(sol.omega) else math.nan
