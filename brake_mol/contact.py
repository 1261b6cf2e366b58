"""The contact and the wheel drive as every solver kernel sees them — one owner per equation.

* the kernels' parameter vector (:func:`kernel_parameters`, indices ``P_*``);
* the contact pressure (2.6) with its derivatives (:func:`pressure_state`, which calls
  :func:`~brake_mol.physics.contact_pressure`);
* the friction force F = μ H(p) sgn_ε(s), the frictional power P_f = μ H(p) |s|_ε (§2,
  (2.19)) and the wear rate k_we p |s|_ε (2.23), with their derivatives
  (:func:`friction_state`);
* the wheel drive (2.22): a free wheel, J ω' = −h F; in a stick phase ω = v_0/h (the wheel's
  inertia joins the tip); or a prescribed speed ω = ω_p(t) (the paper's pin-on-disc
  tribometer, §1), where the drive supplies the torque h F and the power h F ω_p
  (:func:`wheel_speed`, :func:`wheel_rate`, :func:`wheel_row`).

With a prescribed speed ω is not an unknown; the state's ω slot then carries the drive's
work W = ∫ h F ω_p dt, a quadrature with no error control that joins the energy balance.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from .physics import REGULARIZATIONS, calls_mu_law, contact_pressure, hardness, hardness_dp
from .physics import mu_law, mu_law_grad, sgn_eps, sgn_eps_ds

__all__ = ["kernel_parameters", "drive_points", "friction_state", "pressure_state",
           "wheel_speed", "drive_rate", "wheel_rate", "wheel_step", "wheel_row", "DRIVE_FREE", "DRIVE_PRESCRIBED"]

# the kernels' parameter vector (see kernel_parameters)
(P_C2, P_D, P_KB, P_H, P_J, P_GAMMA, P_KWE, P_ALPHA, P_DW, P_DSTAR, P_EPS, P_KIND,
 P_STICK, P_DRIVE) = range(14)
#: P_KIND of a slip phase of the exact inclusion: sgn ≡ P_EPS (±1)
KIND_FIXED_SIGN = 3
#: P_DRIVE: the wheel's equation of motion (2.22), or a prescribed speed ω_p(t)
DRIVE_FREE, DRIVE_PRESCRIBED = 0, 1


def kernel_parameters(scene) -> np.ndarray:
    """The float vector the kernels read their scalars from.

    P_EPS/P_KIND: ε and the form of sgn_ε; in a slip phase of the switching method P_KIND is
    3 and P_EPS holds the fixed sign ±1. P_STICK = 1 in a stick phase (s ≡ 0). P_DRIVE:
    :data:`DRIVE_FREE` or :data:`DRIVE_PRESCRIBED`.
    """
    return np.array([
        scene.c2, scene.d, scene.k_beam, scene.h, scene.J, scene.gamma, scene.k_wear,
        scene.alpha_eff, scene.delta_w_eff, scene.delta_star, scene.eps,
        REGULARIZATIONS[scene.regularization], 0.0,
        DRIVE_FREE if getattr(scene, "omega_prescribed", None) is None
        else DRIVE_PRESCRIBED], dtype=float)


def drive_points(scene) -> tuple[np.ndarray, np.ndarray]:
    """(t, ω) points of the prescribed speed, linear in between and constant outside, for
    :func:`wheel_speed`; a free wheel gives ([0], [ω0]) (not read)."""
    pts = scene.drive_points() if hasattr(scene, "drive_points") else None
    if pts is None:
        return np.zeros(1), np.array([scene.omega0])
    t, w = pts
    return np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(w, dtype=float)


@nb.njit(cache=True)
def pressure_state(pstar, q0, xi, params):
    """Contact pressure (2.6) p = (p* + α ∫θ − δ_w ξ)₊ and (∂p/∂∫θ, ∂p/∂ξ) (0 where p = 0)."""
    p = contact_pressure(pstar, params[P_ALPHA], q0, params[P_DW], xi)
    if p > 0.0:
        return p, params[P_ALPHA], -params[P_DW]
    return 0.0, 0.0, 0.0


@nb.njit(cache=True)
@calls_mu_law
def friction_state(s, theta0, q0, xi, pstar, params, lam):
    """F, P_f, wear rate and their derivatives w.r.t. (s, θ_0, q_0, ξ).

    F = μ(|s|_ε, θ_0) H(p) sgn_ε(s) (2.21), P_f = μ H(p) |s|_ε (2.19), r = k_we p |s|_ε
    (2.23), |s|_ε = s sgn_ε(s). Returns (F, dF[4], Pf, dPf[4], r, dr[4], p).
    """
    eps = params[P_EPS]
    kind = int(params[P_KIND])
    g = sgn_eps(s, eps, kind)
    gs = sgn_eps_ds(s, eps, kind)
    a = s * g  # |s|_eps
    a_s = g + s * gs
    p, p_q, p_xi = pressure_state(pstar, q0, xi, params)
    H = hardness(p, params[P_DSTAR])
    Hp = hardness_dp(p, params[P_DSTAR])
    mu = mu_law(a, theta0, lam)
    mu_a, mu_th = mu_law_grad(a, theta0, lam)
    muH = mu * H
    F = muH * g
    Pf = muH * a
    kwe = params[P_KWE]
    r = kwe * p * a
    dF = np.empty(4)
    dP = np.empty(4)
    dr = np.empty(4)
    # d/ds
    dF[0] = mu_a * a_s * H * g + muH * gs
    dP[0] = mu_a * a_s * H * a + muH * a_s
    dr[0] = kwe * p * a_s
    # d/dtheta0
    dF[1] = mu_th * H * g
    dP[1] = mu_th * H * a
    dr[1] = 0.0
    # d/dq0 and d/dxi through p
    dF[2] = mu * Hp * p_q * g
    dP[2] = mu * Hp * p_q * a
    dr[2] = kwe * p_q * a
    dF[3] = mu * Hp * p_xi * g
    dP[3] = mu * Hp * p_xi * a
    dr[3] = kwe * p_xi * a
    return F, dF, Pf, dP, r, dr, p


@nb.njit(cache=True)
def wheel_speed(t, y_omega, params, drive_t, drive_w):
    """ω at time t: the state's ω for a free wheel, ω_p(t) for a prescribed one."""
    if params[P_DRIVE] == DRIVE_FREE:
        return y_omega
    return np.interp(t, drive_t, drive_w)


def drive_rate(t: float, drive_t: np.ndarray, drive_w: np.ndarray) -> float:
    """ω_p'(t) of the drive points: the slope of the segment holding t (right derivative at
    a point; 0 outside the points)."""
    k = int(np.searchsorted(drive_t, t, side="right"))
    if k <= 0 or k >= drive_t.size:
        return 0.0
    return float((drive_w[k] - drive_w[k - 1]) / (drive_t[k] - drive_t[k - 1]))


@nb.njit(cache=True)
def wheel_rate(F, omega, params):
    """Rate of the wheel slot in slip: ω' = −h F / J (2.22), or, prescribed, the drive's
    power W' = h F ω_p."""
    if params[P_DRIVE] == DRIVE_FREE:
        return -params[P_H] * F / params[P_J]
    return params[P_H] * F * omega


@nb.njit(cache=True)
def wheel_step(omega, k, h, F, J, prescribed, omega_next):
    """One step of the paper's explicit (4.2): ω_n = ω_{n−1} − k h F_{n−1} / J, or the
    prescribed ω_p(t_n) = ``omega_next``."""
    if prescribed:
        return omega_next
    return omega - k * h * F / J


@nb.njit(cache=True)
def wheel_row(y_slot, yp_slot, v0, F, omega, params):
    """Residual of the wheel slot: J ω' + h F (2.22); in a stick phase of a free wheel
    h ω − v_0 (ω algebraic); prescribed, W' − h F ω_p (F the stick force when stuck)."""
    if params[P_DRIVE] != DRIVE_FREE:
        return yp_slot - params[P_H] * F * omega
    if params[P_STICK] != 0.0:
        return params[P_H] * y_slot - v0
    return params[P_J] * yp_slot + params[P_H] * F
