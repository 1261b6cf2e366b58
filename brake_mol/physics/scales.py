"""The scene's scales: the typical size of each unknown (the absolute tolerances of the
adaptive methods) and the scales no integrator resolves in double precision, refused before a
run."""

from __future__ import annotations

import math


def reference_scales(scene) -> dict:
    """Typical magnitudes of the unknowns, for absolute tolerances atol = rtol · scale.

    u: the static tip deflection λ1 p*/(3c²); v: max(hω0, that deflection times the first
    cantilever frequency 3.516 c); θ: the steady tip temperature γ λ1 p* hω0 / k_B; ω: ω0;
    ξ: the wear over the rigid-beam stopping time Jω0/(hλ1p*).
    """
    import numpy as np

    s = scene
    p_ref = max(float(np.max(s.p_star_at(np.linspace(0.0, s.t_end, 65)))), 1e-12)
    delta = max(s.lambda1 * p_ref / (3.0 * s.c2), 1e-12)
    t_ref = s.J * s.omega0 / (s.h * s.lambda1 * p_ref)
    return {
        "u": delta,
        "v": max(s.h * s.omega0, delta * 3.516 * math.sqrt(s.c2)),
        "theta": max(s.gamma * s.lambda1 * p_ref * s.h * s.omega0 / s.k_beam, 1e-6),
        "omega": s.omega0,
        "xi": max(s.xi0, s.k_wear * p_ref * s.h * s.omega0 * min(t_ref, s.t_end), 1e-12),
    }


def extreme_scales(scene, uses_eps: bool = True) -> list[str]:
    """The scene's characteristic numbers that lie beyond what double precision and the
    integrators resolve (each a sentence naming the input fields), for failure messages.

    In the scaled units (beam length 1): the beam's first period 2π/(3.516 c) and its
    Kelvin–Voigt damping rate d c² β₁⁴ against t_end, the rigid-beam stopping time
    J ω0/(h λ1 p*), the static tip deflection λ1 p*/(3c²), the tip temperature scale
    γ λ1 p* h ω0 / k_B, the heat time 1/k_B, ε against the slip speed h ω0, and the wheel's
    inertia at the tip J/h² against the beam's mass 1 (ε only when ``uses_eps``: the paper's
    scheme and the exact inclusion have none). Each must lie within about 1e±10 of its
    reference.
    """
    import numpy as np

    s = scene
    T = s.t_end
    p = max(float(np.max(s.p_star_at(np.linspace(0.0, T, 17)))), 0.0)
    free = s.omega_prescribed is None  # a driven wheel has no inertia or stop in play
    w = s.omega0 if free else float(np.max(s.drive_points()[1]))
    speed = "omega0" if free else "omega_prescribed"
    if free and p > 0:  # a free wheel stops within ~ a few rigid-beam stopping times
        with np.errstate(all="ignore"):
            T = min(T, float(1e3 * np.float64(s.J) * s.omega0 / (s.h * s.lambda1 * p)))
    out = []
    with np.errstate(all="ignore"):
        t_beam = 2 * math.pi / (3.516 * math.sqrt(s.c2))
        if T / t_beam > 1e10:
            out.append(
                f"c2 = {s.c2:g}: the beam's first period {t_beam:.3g} is {T / t_beam:.1e}"
                " times shorter than t_end (valid: within 1e10)"
            )
        rate = s.d * s.c2 * 1.8751**4
        if rate * T > 1e12:
            out.append(
                f"d = {s.d:g} with c2 = {s.c2:g}: the viscous damping rate d c^2 beta1^4"
                f" = {rate:.3g} is {rate * T:.1e} per t_end (valid: below 1e12)"
            )
        if free and p > 0 and s.h > 0:
            t_stop = float(np.float64(s.J) * s.omega0 / (np.float64(s.h) * s.lambda1 * p))
            if t_stop < 1e-12 * t_beam:
                out.append(
                    f"J = {s.J:g}, p_star = {p:g}, h = {s.h:g}: the rigid-beam stopping "
                    f"time J omega0/(h lambda1 p*) = {t_stop:.3g} is "
                    f"{t_stop / t_beam:.1e} of the beam's first period (valid: above "
                    "1e-12)"
                )
        u = s.lambda1 * p / (3 * s.c2)
        if u > 1e6:
            out.append(
                f"p_star = {p:g} with c2 = {s.c2:g}: the static tip deflection "
                f"lambda1 p*/(3 c^2) = {u:.3g} (the beam has length 1; valid: below 1e6)"
            )
        theta = float(np.float64(s.gamma) * s.lambda1 * p * s.h * w / s.k_beam)
        if theta > 1e12:
            out.append(
                f"p_star = {p:g}, {speed} = {w:g}, k_beam = {s.k_beam:g}: the tip temperature scale "
                f"gamma lambda1 p* h omega0 / k_B = {theta:.3g} (valid: below 1e12)"
            )
        if s.k_beam * T > 1e12:
            out.append(
                f"k_beam = {s.k_beam:g}: the heat time 1/k_B is {s.k_beam * T:.1e} times "
                "shorter than t_end (valid: within 1e12)"
            )
        if uses_eps and w > 0 and s.eps < 1e-10 * s.h * w:
            out.append(
                f"eps = {s.eps:g}: the regularisation is "
                f"{float(np.float64(s.eps) / (s.h * w)):.1e} "
                "of the slip speed h omega0 (valid: above 1e-10; friction='switching' has no "
                "eps)"
            )
        if uses_eps and w > 0 and s.eps > s.h * w:
            out.append(
                f"eps = {s.eps:g}: larger than the slip speed h {speed} = {s.h * w:g}, so "
                "sgn_eps(s) ~ s/eps switches the friction nearly off (valid: eps well "
                "below h omega)"
            )
        if s.t_end < 1e-10 * t_beam:
            out.append(f"t_end = {s.t_end:g}: below 1e-10 of the beam's first period {t_beam:.3g}")
        if theta > 0 and s.alpha * theta > 1e12 * max(p, 1e-300):
            out.append(
                f"alpha = {s.alpha:g}: the thermal expansion alpha theta = "
                f"{s.alpha * theta:.3g} dwarfs p* = {p:g} (valid: within 1e12 of p*)"
            )
        inertia = float(np.float64(s.J) / np.float64(s.h) ** 2)  # inf if h² underflows
        if free and not 1e-12 < inertia < 1e14:
            out.append(
                f"J = {s.J:g}, h = {s.h:g}: the wheel's inertia at the tip J/h^2 = "
                f"{inertia:.3g} against the beam's mass 1 (valid: 1e-12 to 1e14)"
            )
    return out
