"""Model no more than a scene needs (issue 38): which beam model a run takes, and why.

``beam_model = "auto"`` decides from the scene's scales (:mod:`.scales`) and the stability
of steady sliding (:mod:`.stability`):

* a scaled scene's time series (``simulate`` without a physical description) keeps the full
  model: the paper's figures are reproduced on it;
* **quasi-static** when the beam's dynamics average out of every answer: sliding is stable
  at the start, the first bending period is below 1/50 of the horizon, and no vibration can
  make the tip stick — neither the ring of the step-applied force (its tip velocity
  ω₁ F/(3c²) against the slip speed h ω0) nor its growth where sliding turns unstable as
  the wheel slows (the first mode's e^{∫σ dt} along the rigid brake, σ from the complex
  eigenvalues): the ring's velocity must stay below :data:`STICK_MARGIN` of the slip speed;
* the **modal** beam (the tip and its k lowest fixed-tip modes, every unstable one kept)
  where the beam's dynamics matter but the scales are separated: a real brake that slides
  unstably, or whose tip the ring may stick;
* the **full** model where the scales are not separated (the first period above 1/50 of
  the stop) and for the paper's scaled scenes that slide unstably (Examples 1, 3 and 4:
  their numbers are today's).

The quasi-static model's error (:func:`quasi_static_error`): what it drops is the beam's
vibration and the tip's velocity in the slip, each an energy of order F δ against the
braking work F S (δ = F/(3c²) the largest static tip deflection over the stop, S the
sliding distance), so |ΔT*|/T* ≲ 2 δ/S: 1e-5 for Example 2, 2e-4 for the steel pin of
issue 37 (twice that when the ring may make the tip stick before the stop).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["choose", "heat_mesh", "modal_modes", "needs", "quasi_static_error", "MODELS"]

#: the beam models a scene may ask for
MODELS = ("full", "modal", "quasi-static", "auto")
#: the ring's tip velocity may reach at most this fraction of the slip speed at the start
STICK_MARGIN = 0.5
#: the largest model error bound (relative, on T*) the automatic choice accepts
MAX_ERROR = 5e-2
#: the first bending period must be below this fraction of the horizon
SEPARATION = 1.0 / 50.0
#: the quasi-static error bound's factor on δ/S (validation/beam_models.md measures it)
ERROR_FACTOR = 2.0


def _horizon(scene) -> tuple[float, object]:
    from brake_mol.analysis.rigid import rigid_brake

    rb = rigid_brake(scene, points=200)
    return rb.horizon, rb


def heat_mesh(scene):
    """The beam temperature's mesh of a reduced model: ``scene.heat_elements`` elements
    (0: 40), graded from a first element of a sixth of the heat's penetration √(k_B t) at
    half the horizon on 40 elements (and 40/n of that on n, so that refining the mesh
    refines every element), uniform once that is 1/n of the beam or more."""
    from brake_mol.fem.graded_heat import GradedHeatFEM, graded_nodes
    from brake_mol.solvers.horizon import rigid_estimate

    n = scene.heat_elements or 40
    T = rigid_estimate(scene) if not scene.is_prescribed else scene.t_end
    if not math.isfinite(T):
        T = scene.t_end
    first = math.sqrt(scene.k_beam * 0.5 * T) / 6.0 * (40.0 / n)  # refined with n
    nodes = graded_nodes(n, first)
    g = scene.gamma_dev
    return GradedHeatFEM(tuple(map(float, nodes)), None if g is None else float(g) / scene.k_beam)


def needs(scene) -> dict:
    """What the quasi-static beam would leave out of ``scene`` (scaled): ``periods`` (first
    bending periods over the horizon), ``growth0`` (the first mode's growth rate at the
    start), ``ring`` (the step load's ring: its tip velocity over the slip speed at the
    start), ``late`` (the fraction of the horizon after the ring, grown or decayed as
    e^{∫σ dt} along the rigid brake, first reaches the slip speed: the tip may stick there),
    ``spread`` (2 δ/S: the largest static deflection over the stop against the sliding
    distance) and ``error`` (the quasi-static model's relative error bound on T*, the wear
    and the temperatures: ``spread``, doubled when ``late`` > 0)."""
    from scipy.integrate import trapezoid

    from brake_mol.analysis.pencil import BeamPencil
    from brake_mol.analysis.scales import BETA1
    from brake_mol.analysis.sliding import initial_pressure, initial_speed, sliding_point

    c = math.sqrt(scene.c2)
    w1 = c * BETA1**2
    T, rb = _horizon(scene)
    out = {"horizon": T, "periods": T * w1 / (2 * math.pi) if math.isfinite(T) else math.nan}
    pencil = BeamPencil(min(scene.n_elements, 10), scene.c2, scene.d, 4)
    sp0 = sliding_point(scene, initial_speed(scene), 0.0, initial_pressure(scene))
    out["growth0"] = float(pencil.lowest_root(sp0.tip_damping).real)
    delta = abs(sp0.friction_force) / (3.0 * scene.c2)
    v_ring = w1 * delta  # the tip velocity of the step load's ring
    idx = np.unique(np.linspace(0, rb.t.size - 1, 40).round().astype(int))
    sig = []
    for i in idx:
        sp = sliding_point(scene, max(float(rb.omega[i]), 1e-300), 0.0, float(rb.pressure[i]))
        sig.append(pencil.lowest_root(sp.tip_damping).real)
    t, sig = rb.t[idx], np.array(sig)
    grow = np.concatenate([[0.0], np.cumsum(0.5 * (sig[1:] + sig[:-1]) * np.diff(t))])
    slip = np.maximum(scene.h * rb.omega[idx], 1e-300)
    ratio = v_ring * np.exp(grow) / slip
    out["ring"] = float(ratio[0])
    over = np.flatnonzero(ratio >= 1.0)
    if over.size == 0 or not math.isfinite(T) or T <= 0:
        out["late"], out["late_t"] = 0.0, math.inf
    else:
        k = int(over[0])
        tk = t[k] if k == 0 else float(np.interp(1.0, ratio[k - 1 : k + 1], t[k - 1 : k + 1]))
        out["late"], out["late_t"] = float((T - tk) / T), float(tk)
    slide = float(trapezoid(scene.h * rb.omega, rb.t))
    # the largest static deflection over the stop (μ rises as the slip falls: Example 2's
    # tip ends 2.7 times as deflected as it starts), which the tip's neglected velocity
    # integrates to
    forces = [
        abs(sliding_point(scene, max(float(w), 1e-300), 0.0, float(p)).friction_force)
        for w, p in zip(rb.omega[idx], rb.pressure[idx])
    ]
    delta_max = max(max(forces) / (3.0 * scene.c2), delta)
    out["spread"] = ERROR_FACTOR * delta_max / slide if slide > 0 else math.inf
    # a late stick: friction extinguishes the ring within a few periods (Coulomb damping
    # removes 4 F δ_r per cycle), an energy of order F δ again: the bound doubles (the
    # undamped steel pin: T* 2.1e-4 above the rigid value on 2 and 3 elements, against
    # 2 δ/S = 1.9e-4; with a loss factor of 2e-3, 1.6e-6)
    out["error"] = out["spread"] * (2.0 if out["late"] > 0 else 1.0)
    return out


def quasi_static_error(scene) -> float:
    """The quasi-static model's relative error bound on T* (:func:`needs`): 2 δ/S, twice
    that when the beam's ring may make the tip stick before the stop."""
    return needs(scene)["error"]


def choose(scene, question: str = "series") -> tuple[str, str]:
    """(model, reason) of a run of ``scene``: ``question`` "series" (simulate), "fields"
    (the beam fields asked for) or "stop-time" (a stop-time query)."""
    model = scene.beam_model
    if model != "auto":
        return model, f"beam_model = {model!r} as asked"
    if question == "fields":
        return "full", "the beam fields u(x, t) were asked for: the full model"
    if question == "series" and getattr(scene, "physical", None) is None:
        return "full", "a scaled scene's time series: the full model (the paper's figures)"
    return _by_scales(scene)


def modal_modes(scene) -> int:
    """k of a scene: ``scene.beam_modes``, or (0) twice the modes unstable at the start and
    at least 4 (every unstable mode kept)."""
    if scene.beam_modes:
        return int(scene.beam_modes)
    from brake_mol.analysis.stability import stability

    r = stability(scene, n_elements=min(scene.n_elements, 40), mesh_check=False)
    return max(4, 2 * int(np.sum(r.unstable & (np.abs(r.eigenvalues.imag) > 0))))


def start_growth(scene) -> float:
    """The first mode's growth rate of steady sliding at the start (10 elements at most)."""
    from brake_mol.analysis.pencil import BeamPencil
    from brake_mol.analysis.sliding import initial_pressure, initial_speed, sliding_point

    pencil = BeamPencil(min(scene.n_elements, 10), scene.c2, scene.d, 4)
    sp0 = sliding_point(scene, initial_speed(scene), 0.0, initial_pressure(scene))
    return float(pencil.lowest_root(sp0.tip_damping).real)


def _modal(scene, why: str) -> tuple[str, str]:
    """The modal beam with the modes the scene needs (every unstable one kept)."""
    return "modal", f"{why}: the modal beam, its {modal_modes(scene)} lowest fixed-tip modes"


def _by_scales(scene) -> tuple[str, str]:
    physical = getattr(scene, "physical", None) is not None
    g0 = start_growth(scene)
    if g0 > 0:  # decided before the rigid brake is integrated (a sweep asks at every point)
        why = (
            f"steady sliding is unstable at the start (mode 1 grows at {g0:.3g} per unit "
            "time: friction falls with the slip speed): the tip sticks and slips"
        )
        # the paper's scaled scenes keep the full model (their numbers); a real brake keeps
        # the modes that matter, every unstable one
        return _modal(scene, why) if physical else ("full", why + ", the full model")
    n = needs(scene)
    T, periods = n["horizon"], n["periods"]
    if not (math.isfinite(T) and T > 0):
        return "full", "no rigid-beam stop to measure the beam's period against: the full model"
    if 1.0 / periods > SEPARATION:
        return "full", (
            f"the beam's first period is {1 / periods:.2g} of the stop (scales not separated: "
            f"{periods:.3g} periods): the full model"
        )
    if n["ring"] > STICK_MARGIN:
        return _modal(
            scene,
            f"the ring of the applied force flings the tip at {n['ring']:.2g} of the slip "
            "speed at the start (it may stick)",
        )
    if n["error"] > MAX_ERROR:
        return _modal(
            scene,
            f"the static deflection is {n['spread'] / 2:.2g} of the sliding distance (the "
            "beam's motion is not negligible against the slip)",
        )
    late = (
        f"; its ring reaches the slip speed {n['late']:.2g} of the stop before the end, where "
        "friction extinguishes it"
        if n["late"] > 0
        else ""
    )
    return "quasi-static", (
        f"stable sliding, the first period {1 / periods:.2g} of the stop ({periods:.3g} "
        f"periods), the ring's tip velocity {n['ring']:.2g} of the slip speed at the start"
        f"{late}: the beam's dynamics average out (model error ≤ {n['error']:.1g} of T*)"
    )
