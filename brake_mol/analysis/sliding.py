"""Steady sliding at a frozen state: the operating point of a complex eigenvalue analysis.

At a frozen wheel speed ω, tip temperature θ(0) and contact pressure p, with the tip at rest,
the slip is s₀ = h ω (SPEC §1) and the tip force F(s) = μ(|s|, θ(0)) H(p) sgn(s) (2.20–2.21).
A tip velocity δv changes the slip by −δv, so the beam feels the force F(s₀) − F'(s₀) δv: a
tip dashpot of coefficient

    c_tip = dF/ds (s₀) = H(p) ∂μ/∂|s|                       (the exact sign, in slip)
    c_tip = H(p) [∂μ/∂|s| (sgn_ε + s sgn_ε') sgn_ε + μ sgn_ε']   (the regularised sign)

With the paper's law (4.8), ∂μ/∂|s| = −λ2 μ: c_tip = −λ2 μ H(p) < 0 for λ2 > 0, a negative
damping c_neg = −c_tip at the tip (the falling friction characteristic that feeds stick–slip
and squeal). The regularisation adds the positive μ H sgn_ε'(s), the viscous friction of
sgn_ε, which matters only where s ≲ ε.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from brake_mol.errors import SceneError
from brake_mol.physics.friction import (
    REGULARIZATIONS,
    hardness,
    mu_law_value,
    paper_friction_ds,
    sgn_eps,
    sgn_eps_ds,
)

__all__ = ["SlidingPoint", "sliding_point"]


@dataclass(frozen=True)
class SlidingPoint:
    """The frozen state of steady sliding, in the scene's scaled units.

    Attributes
    ----------
    omega, tip_temperature, pressure : float
        ω, θ(0) and p (2.6) frozen.
    slip : float
        s₀ = h ω (the tip at rest).
    mu, dmu_ds : float
        μ(s₀, θ(0)) and ∂μ/∂|s| there (4.8, or the scene's friction law).
    hardness : float
        H(p) (Strömberg's law; p when δ* = 0).
    friction_force : float
        F₀ = μ H(p) sgn(s₀): the tip force of steady sliding.
    tip_damping : float
        c_tip = dF/ds at s₀ (module docstring); negative: friction feeds the vibration.
    friction : str
        ``"exact"`` (the inclusion in slip: friction "switching" or "auto") or
        ``"regularised"`` (sgn_ε).
    """

    omega: float
    tip_temperature: float
    pressure: float
    slip: float
    mu: float
    dmu_ds: float
    hardness: float
    friction_force: float
    tip_damping: float
    friction: str

    @property
    def negative_damping(self) -> float:
        """c_neg = −c_tip: the negative damping friction puts at the tip."""
        return -self.tip_damping


def _dmu_ds(scene, s_abs: float, theta: float) -> float:
    if scene.friction_law is None:
        return float(paper_friction_ds(s_abs, theta, scene.lambda1, scene.lambda2, scene.lambda3))
    return float(scene.friction_law.compiled()[1](float(s_abs), float(theta)))


def initial_pressure(scene) -> float:
    """p at t = 0 (2.6): p*(0) with the beam at θ = 0 and the initial wear ξ0."""
    return max(scene.p_star_value(0.0) - scene.delta_w_eff * scene.xi0, 0.0)


def initial_speed(scene) -> float:
    """ω at t = 0: ω0, or the prescribed speed at t = 0."""
    if scene.is_prescribed:
        return float(scene.omega_prescribed_at(0.0))
    return float(scene.omega0)


def sliding_point(
    scene, omega: float | None = None, tip_temperature: float = 0.0, pressure: float | None = None
) -> SlidingPoint:
    """The steady sliding of ``scene`` at ω (default :func:`initial_speed`), θ(0) (default the
    initial 0) and p (default :func:`initial_pressure`), all scaled.

    Raises SceneError for ω ≤ 0 (no slip: the tip sticks, there is no sliding to linearise
    about), a negative pressure or a non-finite input.
    """
    w = initial_speed(scene) if omega is None else float(omega)
    p = initial_pressure(scene) if pressure is None else float(pressure)
    th = float(tip_temperature)
    for name, v in (("omega", w), ("tip_temperature", th), ("pressure", p)):
        if not math.isfinite(v):
            raise SceneError(f"stability: {name} = {v!r}: must be finite")
    if not w > 0:
        raise SceneError(
            f"stability: omega = {w:g}: must be > 0 (at omega = 0 the tip sticks to the "
            "wheel; there is no steady sliding to linearise about)"
        )
    if p < 0:
        raise SceneError(f"stability: pressure = {p:g}: must be >= 0")
    s = scene.h * w
    mu = mu_law_value(scene, s, th)
    dmu = _dmu_ds(scene, s, th)
    H = float(hardness(p, scene.delta_star))
    exact = scene.friction in ("switching", "auto")
    if exact:
        F, c_tip = mu * H, H * dmu
    else:
        kind = REGULARIZATIONS[scene.regularization]
        sg = float(sgn_eps(s, scene.eps, kind))
        dsg = float(sgn_eps_ds(s, scene.eps, kind))
        s_abs = s * sg
        mu, dmu = mu_law_value(scene, s_abs, th), _dmu_ds(scene, s_abs, th)
        F = mu * H * sg
        c_tip = H * (dmu * (sg + s * dsg) * sg + mu * dsg)
    return SlidingPoint(
        omega=w,
        tip_temperature=th,
        pressure=p,
        slip=s,
        mu=mu,
        dmu_ds=dmu,
        hardness=H,
        friction_force=F,
        tip_damping=c_tip,
        friction="exact" if exact else "regularised",
    )
