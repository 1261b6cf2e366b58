"""What a scene needs, answered before it runs: its time and length scales.

A brake engineer asks first how fast the beam is against the braking, how deep the heat goes
and whether steady sliding is stable (:mod:`brake_mol.analysis.stability`). In the scaled
units (L = 1; a physical scene's are SI, :mod:`brake_mol.scene.physical`):

- the first bending mode ω₁ = c β₁², β₁ = 1.8751 (SPEC §8), period 2π/ω₁, damping ratio
  ζ₁ = d ω₁/2 (Kelvin–Voigt); the mesh's highest mode ω_max = c √λ_max(K_b, M_b)
  (≈ 59.9 c n²) and its ζ_max = d ω_max / 2;
- the rigid-beam stop (:mod:`brake_mol.analysis.rigid`): T_r, and the periods per stop T_r/2π ω₁;
- the heat: penetration depth √(k_B T) at the stop (√(κ t/ρc) in SI) against the length 1
  and the element 1/n, the heat time 1/k_B (L² ρc/κ), and the tip temperature rise of the
  rod clamped at θ = 0 under the rigid brake's frictional flux γ P_f
  (:func:`~brake_mol.analysis.rigid.finite_rod_tip_temperature`);
- the static tip deflection μ H(p)/(3c²) (SPEC §8) and the wear over the stop.

**What a transient run pays.** A mode m whose amplitude must fall by e^{−E} (E = ln(1/rtol),
the tolerance resolves it until then) is resolved for min(T, E/(ζ_m ω_m)) at ~15 steps per
period: 15/2π · min(ω_m T, 2E/(d ω_m)) steps (ζ_m ω_m = d ω_m²/2). The largest over the
underdamped modes (ζ_m < 1, ω_m ≤ ω_max) is :attr:`SceneScales.ringing_steps`. Undamped
(d = 0), every mode up to ω_max rings for the whole stop: the steel pin of issue 37 (835 Hz,
20 elements, T ≈ 0.95 s) predicts 8e7 steps where IDA measured 4.7e4 steps per scaled time,
6.6e7 for the stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from brake_mol.analysis.rigid import finite_rod_tip_temperature, rigid_brake
from brake_mol.fem.beam import highest_eigenvalue

__all__ = ["SceneScales", "scene_scales", "ringing_steps", "ringing_cause"]

#: β₁ of the clamped–free beam (cos β cosh β = −1)
BETA1 = 1.8751040687119611
#: steps per resolved period, and the e-folds a mode must decay before it stops costing
STEPS_PER_PERIOD, DECAY_EFOLDS = 15.0, math.log(1e6)


def ringing_steps(scene, horizon: float, efolds: float = DECAY_EFOLDS) -> float:
    """Steps a transient run spends resolving the beam's ringing modes over ``horizon``
    (scaled; module docstring): 15/2π · max over ω ≤ ω_max, ζ < 1 of min(ω T, 2E/(d ω))."""
    c = math.sqrt(scene.c2)
    w_max = c * math.sqrt(highest_eigenvalue(scene.n_elements))
    d = scene.d
    w_under = w_max if d == 0 else min(w_max, 2.0 / d)  # ζ = d ω/2 < 1
    if d == 0:
        best = w_under * horizon
    else:
        w_star = math.sqrt(2.0 * efolds / (d * horizon))  # where the two bounds meet
        w = min(max(w_star, c * BETA1**2), w_under)
        best = min(w * horizon, 2.0 * efolds / (d * w))
    return STEPS_PER_PERIOD / (2.0 * math.pi) * best


def ringing_cause(scene, horizon: float, rtol: float = 1e-6) -> str | None:
    """A sentence naming the beam's ringing that a transient run must resolve over
    ``horizon``, when it costs more than 1e5 steps; else None."""
    E = math.log(1.0 / max(rtol, 1e-16))
    steps = ringing_steps(scene, horizon, E)
    if steps < 1e5:
        return None
    c = math.sqrt(scene.c2)
    w1, w_max = c * BETA1**2, c * math.sqrt(highest_eigenvalue(scene.n_elements))
    per = lambda w: w * horizon / (2.0 * math.pi)  # noqa: E731 - periods over the horizon
    f = _frequency_text(scene)
    if scene.d == 0:
        what = (
            f"the beam is undamped (d = 0): its first mode ({f(w1)}) rings for "
            f"~{per(w1):.3g} periods and the mesh's highest ({f(w_max)}, {scene.n_elements} "
            f"elements) for ~{per(w_max):.3g}, and a transient run resolves each"
        )
    else:
        z1 = scene.d * w1 / 2.0
        what = (
            f"the beam is barely damped (first-mode damping ratio {z1:.2g}): its modes ring "
            f"for thousands of periods ({f(w1)} first mode, ~{per(w1):.3g} periods over the "
            "stop), and a transient run resolves each"
        )
    return f"{what} (~{steps:.2g} steps predicted)"


def _frequency_text(scene):
    phys = getattr(scene, "physical", None)
    if phys is None:
        return lambda w: f"omega = {w:.4g} scaled"
    ts = phys.scales().time
    return lambda w: f"{w / (2.0 * math.pi * ts):.4g} Hz"


@dataclass(frozen=True)
class SceneScales:
    """A scene's time and length scales (module docstring), in SI for a physical scene
    (s, Hz, m, K) and scaled otherwise (``units``).

    Attributes
    ----------
    first_period, first_frequency, first_angular_frequency
        2π/ω₁, ω₁/2π (Hz), ω₁ = c β₁² (rad per unit time).
    highest_frequency
        The mesh's highest mode ω_max/2π.
    damping_ratio_first, damping_ratio_highest
        ζ₁ = d ω₁/2 and ζ_max = d ω_max/2 (≥ 1: overdamped).
    rigid_stop_time, horizon
        The rigid-beam stopping time (inf: a driven wheel) and the time a stop-time query
        covers (the rigid stop, or t_end).
    periods_per_stop
        horizon / first_period.
    penetration_depth, beam_length, element_size, heat_time
        √(κ t/ρc) at the horizon, L, L/n, L²ρc/κ.
    static_tip_deflection
        μ H(p)/(3c²) · L at the initial state.
    tip_temperature_rise
        The peak tip temperature rise of the rod clamped at θ = 0 under the rigid brake's
        flux (a rise: K for a physical scene).
    wear
        ξ over the horizon (the rigid brake; 0 with k_wear = 0).
    sliding_speed, friction_force, frictional_power
        h ω0 (L/time), μ H(p) and P_f at t = 0.
    ringing_steps
        The steps a transient run spends on the beam's ringing over the horizon (module
        docstring).
    stability
        The verdict of steady sliding at the initial state (:func:`~brake_mol.stability`,
        at most 40 elements).
    notes
        Each scale a method or a mesh cannot resolve affordably, with its consequence and
        the remedy (one sentence each).
    """

    first_period: float
    first_frequency: float
    first_angular_frequency: float
    highest_frequency: float
    damping_ratio_first: float
    damping_ratio_highest: float
    rigid_stop_time: float
    horizon: float
    periods_per_stop: float
    penetration_depth: float
    beam_length: float
    element_size: float
    heat_time: float
    static_tip_deflection: float
    tip_temperature_rise: float
    wear: float
    sliding_speed: float
    friction_force: float
    frictional_power: float
    ringing_steps: float
    stability: str
    n_elements: int
    units: str = "scaled"
    notes: list[str] = field(default_factory=list)

    _UNITS = {
        "first_period": "s", "first_frequency": "Hz", "first_angular_frequency": "rad/s",
        "highest_frequency": "Hz", "rigid_stop_time": "s", "horizon": "s",
        "penetration_depth": "m", "beam_length": "m", "element_size": "m", "heat_time": "s",
        "static_tip_deflection": "m", "tip_temperature_rise": "K", "wear": "m",
        "sliding_speed": "m/s", "friction_force": "N", "frictional_power": "W",
    }  # fmt: skip
    _TEXT = {
        "first_period": "first bending period 2π/ω₁ (ω₁ = c β₁²)",
        "first_frequency": "first bending frequency",
        "highest_frequency": "highest mode of the mesh c√λ_max/2π",
        "damping_ratio_first": "damping ratio, first mode (d ω₁/2)",
        "damping_ratio_highest": "damping ratio, highest mode (d ω_max/2)",
        "rigid_stop_time": "rigid-beam stopping time",
        "periods_per_stop": "first periods per stop",
        "penetration_depth": "heat penetration √(κt/ρc) at the stop",
        "beam_length": "beam length",
        "element_size": "element size",
        "heat_time": "heat time L²ρc/κ",
        "static_tip_deflection": "static tip deflection μH(p)/(3c²)",
        "tip_temperature_rise": "tip temperature rise (rigid brake, 1-D rod)",
        "wear": "wear over the stop",
        "sliding_speed": "sliding speed h ω0",
        "friction_force": "friction force μ H(p)",
        "frictional_power": "frictional power P_f",
        "ringing_steps": "steps a transient run spends on ringing",
    }

    def unit(self, name: str) -> str:
        """The unit of an attribute ("" for a pure number, "scaled" for a scaled scene's)."""
        u = self._UNITS.get(name, "")
        return u if (self.units == "SI" or not u) else "scaled"

    def to_dict(self) -> dict:
        """Every scale by name (numbers), with ``stability``, ``notes`` and ``units``."""
        out = {k: getattr(self, k) for k in self._TEXT}
        out.update(stability=self.stability, notes=list(self.notes), units=self.units)
        return out

    def __str__(self) -> str:
        lines = [f"scales of the scene ({self.units}; {self.n_elements} elements):"]
        for k, text in self._TEXT.items():
            u = self.unit(k)
            lines.append(f"  {text:<46} {getattr(self, k):>12.4g} {'' if u == 'scaled' else u}")
        lines.append(f"  {'steady sliding at the start':<46} {self.stability}")
        for n in self.notes:
            lines.append(f"  ! {n}")
        return "\n".join(lines)


def scene_scales(scene) -> SceneScales:
    """The time and length scales of ``scene`` (module docstring), in its units.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    SceneScales
    """
    from brake_mol.analysis.sliding import initial_pressure, initial_speed, sliding_point
    from brake_mol.analysis.stability import stability

    s = scene
    c = math.sqrt(s.c2)
    w1 = c * BETA1**2
    w_max = c * math.sqrt(highest_eigenvalue(s.n_elements))
    rb = rigid_brake(s)
    T = rb.horizon
    sp = sliding_point(s, initial_speed(s), 0.0, initial_pressure(s))
    theta = finite_rod_tip_temperature(rb.t, s.gamma * rb.power, s.k_beam)
    verdict = stability(s, n_elements=min(s.n_elements, 40), mesh_check=False)
    g = verdict.growth_rates[verdict.least_stable]
    verdict_text = verdict.verdict + (f", growth rate {g:.3g}" if verdict.unstable.any() else "")
    scaled = {
        "first_period": 2 * math.pi / w1,
        "first_frequency": w1 / (2 * math.pi),
        "first_angular_frequency": w1,
        "highest_frequency": w_max / (2 * math.pi),
        "damping_ratio_first": s.d * w1 / 2,
        "damping_ratio_highest": s.d * w_max / 2,
        "rigid_stop_time": rb.stop_time,
        "horizon": T,
        "periods_per_stop": T * w1 / (2 * math.pi),
        "penetration_depth": math.sqrt(s.k_beam * T),
        "beam_length": 1.0,
        "element_size": 1.0 / s.n_elements,
        "heat_time": 1.0 / s.k_beam,
        "static_tip_deflection": abs(sp.friction_force) / (3.0 * s.c2),
        "tip_temperature_rise": float(theta.max()),
        "wear": float(rb.wear[-1] - s.xi0),
        "sliding_speed": sp.slip,
        "friction_force": abs(sp.friction_force),
        "frictional_power": abs(sp.friction_force) * sp.slip,
        "ringing_steps": ringing_steps(s, T),
    }
    phys = getattr(s, "physical", None)
    si = {} if phys is None else _si_factors(phys.scales())
    values = {k: v * si.get(k, 1.0) for k, v in scaled.items()}
    out = SceneScales(
        **values,
        stability=verdict_text,
        n_elements=s.n_elements,
        units="SI" if phys is not None else "scaled",
    )
    object.__setattr__(out, "notes", _notes(s, out, scaled, verdict))
    return out


def _si_factors(sc) -> dict:
    L, t, F, Th = sc.length, sc.time, sc.force, sc.temperature
    return {
        "first_period": t, "first_frequency": 1 / t, "first_angular_frequency": 1 / t,
        "highest_frequency": 1 / t, "rigid_stop_time": t, "horizon": t,
        "penetration_depth": L, "beam_length": L, "element_size": L, "heat_time": t,
        "static_tip_deflection": L, "tip_temperature_rise": Th, "wear": L,
        "sliding_speed": L / t, "friction_force": F, "frictional_power": F * L / t,
    }  # fmt: skip


def _notes(s, out: SceneScales, scaled: dict, verdict) -> list[str]:
    """Each scale that a method or a mesh cannot resolve affordably (one sentence each)."""
    si = out.units == "SI"
    unit = lambda k: f" {out.unit(k)}" if si else ""  # noqa: E731
    v = lambda k: f"{getattr(out, k):.3g}{unit(k)}"  # noqa: E731
    notes = []
    cause = ringing_cause(s, scaled["horizon"])
    if cause is not None:
        notes.append(
            f"{cause}: the quasi-static beam (beam_model 'quasi-static', or 'auto' where "
            "sliding is stable) averages it out; or give the beam damping (viscosity= or "
            "loss_factor= in Scene.from_physical; scaled: d), or a coarser mesh (the highest "
            "mode grows as n_elements²)"
        )
    if verdict.unstable.any():
        notes.append(
            "steady sliding is unstable at the start (friction falls with the slip speed, "
            f"lambda2 = {s.lambda2:g}: a negative damping at the tip): expect the tip to "
            "stick and slip; the exact inclusion (friction='switching') resolves it"
        )
    delta, dx = scaled["penetration_depth"], scaled["element_size"]
    if delta < 2.0 * dx:
        notes.append(
            f"the heat of the stop penetrates {v('penetration_depth')}, within "
            f"{delta / dx:.2g} element{'s' if delta / dx >= 2 else ''} (element size "
            f"{v('element_size')}): the full model's tip temperature is under-resolved (20 "
            "uniform elements put a steel pin's 9 % low); the reduced beam models put the "
            "heat on its own mesh graded to the tip, or refine the mesh "
            f"(n_elements >= {math.ceil(3.0 / delta)} puts 3 elements in it)"
        )
    if delta > 0.5:
        notes.append(
            f"the heat reaches the clamp (penetration {v('penetration_depth')} against the "
            f"length {v('beam_length')}): the tip temperature is set by the conduction to the "
            "clamp, held at the device temperature (theta_dev)"
        )
    if scaled["static_tip_deflection"] > 0.1:
        notes.append(
            f"the static tip deflection {v('static_tip_deflection')} is "
            f"{scaled['static_tip_deflection']:.0%} of the beam length: beyond the small "
            "deflections the beam model (2.8) rests on"
        )
    if not s.is_prescribed and math.isfinite(out.rigid_stop_time) and s.t_end < scaled["horizon"]:
        notes.append(
            f"t_end = {s.t_end * (s.physical.scales().time if si else 1):.4g}"
            f"{' s' if si else ''} ends before the rigid-beam stop "
            f"{v('rigid_stop_time')}: simulate stops there; a stop-time query runs to the stop"
        )
    if not s.is_prescribed and not math.isfinite(out.rigid_stop_time):
        notes.append("the friction torque cannot stop the wheel (no contact pressure)")
    return notes
