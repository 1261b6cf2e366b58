"""Is a physical scene's answer plausible? The checks an engineer makes before trusting it.

Each check that fails is a :class:`~brake_mol.errors.PlausibilityWarning` (and a line of the
Solution's ``warnings``) naming the inputs to look at:

* the tip deflection beyond :data:`DEFLECTION_LIMIT` of the beam length: outside the small
  deflections the Euler–Bernoulli beam (2.8) rests on;
* a temperature beyond the material's limit (the physical input ``temperature_limit``,
  default 1273 K = 1000 °C: above any friction material's, sintered metal included);
* a thermal pressure α∫θ dx above the applied force p*: the actuator's stiffness turns the
  beam's expansion into more force than is applied (a force-controlled actuator, the
  default ``contact_stiffness = 0``, adds none);
* a stop the friction torque cannot reach (no contact force: the rigid-beam stop is
  infinite);
* the heat reaching the clamp (its penetration √(κ t/ρc) beyond half the beam length): the
  device's temperature, held at ``device_temperature``, then bounds the beam's.

Scaled scenes (the paper's) are not judged: their numbers carry no material.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

__all__ = ["DEFLECTION_LIMIT", "problems", "judge", "judge_by_scales"]

#: the largest tip deflection, as a fraction of the beam length, of small-deflection theory
DEFLECTION_LIMIT = 0.1


def problems(sol) -> list[str]:
    """The failed checks of a physical scene's Solution (module docstring), one sentence
    each, in SI; [] for a scaled scene."""
    s = sol.scene
    phys = getattr(s, "physical", None)
    if phys is None or len(sol.t) == 0:
        return []
    sc = phys.scales()
    out = []
    u = float(np.nanmax(np.abs(sol.tip_displacement)))
    if u > DEFLECTION_LIMIT:
        out.append(
            f"tip deflection {u * sc.length * 1e3:.3g} mm is {u:.0%} of the beam length "
            f"{sc.length * 1e3:.3g} mm (small-deflection theory holds to ~"
            f"{DEFLECTION_LIMIT:.0%}): look at force, youngs_modulus, the section (height, "
            "second_moment) and length"
        )
    limit = phys.values.get("temperature_limit", 1273.15)
    T = float(np.nanmax(sol.tip_temperature)) * sc.temperature + sc.reference_temperature
    if T > limit:
        out.append(
            f"tip temperature {T:.5g} K ({T - 273.15:.4g} °C) is above the material's limit "
            f"{limit:.5g} K (temperature_limit): look at force, omega0, gamma (the heat "
            "partition), conductivity and heat_capacity"
        )
    if s.alpha_eff > 0:
        pstar = s.p_star_at(sol.t)
        thermal = sol.pressure - pstar + s.delta_w_eff * sol.wear
        k = int(np.argmax(thermal - pstar))
        if thermal[k] > pstar[k] > 0:
            out.append(
                f"the thermal pressure {thermal[k] * sc.force:.4g} N exceeds the applied force "
                f"{pstar[k] * sc.force:.4g} N at t = {sol.t[k] * sc.time:.4g} s: the actuator's "
                "contact_stiffness turns the beam's expansion into force (a force-controlled "
                "actuator, contact_stiffness = 0, adds none): look at contact_stiffness and "
                "expansion"
            )
    if not s.is_prescribed:
        from brake_mol.solvers.horizon import rigid_estimate

        if not math.isfinite(rigid_estimate(s)):
            out.append(
                "the friction torque cannot stop the wheel (no contact force at the start): "
                "look at force and lambda1"
            )
    reach = math.sqrt(s.k_beam * float(sol.t[-1]))
    if reach > 0.5:
        out.append(
            f"the heat reaches the clamp (penetration {reach * sc.length * 1e3:.3g} mm of the "
            f"{sc.length * 1e3:.3g} mm beam by t = {sol.t[-1] * sc.time:.4g} s): the clamp's "
            "device_temperature bounds the beam's; look at device_temperature and length"
        )
    return out


def judge(sol) -> None:
    """Add the failed checks to ``sol.warnings`` and warn each (PlausibilityWarning)."""
    from brake_mol.errors import PlausibilityWarning

    for text in problems(sol):
        if text not in sol.warnings:
            sol.warnings.append(text)
            warnings.warn(text, PlausibilityWarning, stacklevel=3)


def judge_by_scales(sol) -> None:
    """:func:`judge` for a run that saved only its ends (a stop-time query): the peak tip
    temperature and the deflection estimated from the scene's scales (the rigid brake's,
    :func:`brake_mol.analysis.scales.scene_scales`), and the checks of the saved rows."""
    from brake_mol.analysis.scales import scene_scales
    from brake_mol.errors import PlausibilityWarning

    s = sol.scene
    if getattr(s, "physical", None) is None:
        return
    judge(sol)
    sc = scene_scales(s)
    L = s.physical.scales().length
    extra = []
    if sc.static_tip_deflection > DEFLECTION_LIMIT * L:
        extra.append(
            f"tip deflection ~{sc.static_tip_deflection * 1e3:.3g} mm (static, estimated) is "
            f"{sc.static_tip_deflection / L:.0%} of the beam length (small-deflection theory "
            f"holds to ~{DEFLECTION_LIMIT:.0%}): look at force, youngs_modulus, the section "
            "and length"
        )
    limit = s.physical.values.get("temperature_limit", 1273.15)
    T = s.physical.temperature + sc.tip_temperature_rise
    if T > limit:
        extra.append(
            f"tip temperature ~{T:.5g} K (estimated from the rigid brake's heat) is above the "
            f"material's limit {limit:.5g} K (temperature_limit): look at force, omega0, "
            "gamma, conductivity and heat_capacity"
        )
    for text in extra:
        key = " ".join(text.split()[:2])  # "tip deflection", "tip temperature"
        if not any(w.startswith(key) for w in sol.warnings):
            sol.warnings.append(text)
            warnings.warn(text, PlausibilityWarning, stacklevel=3)
