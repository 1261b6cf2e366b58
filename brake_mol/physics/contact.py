"""The contact and the wheel drive as every solver kernel sees them — one owner per equation.

* the kernels' parameter record (:func:`kernel_parameters`);
* the contact pressure (2.6) with its derivatives (:func:`pressure_state`, which calls
  :func:`~brake_mol.physics.friction.contact_pressure`);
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

from brake_mol.physics.friction import (
    REGULARIZATIONS,
    calls_mu_law,
    contact_pressure,
    hardness,
    hardness_dp,
    mu_law,
    mu_law_grad,
    sgn_eps,
    sgn_eps_ds,
)

__all__ = [
    "KERNEL_PARAMS",
    "kernel_parameters",
    "drive_points",
    "friction_state",
    "pressure_state",
    "wheel_speed",
    "drive_rate",
    "wheel_rate",
    "wheel_step",
    "wheel_row",
    "DRIVE_FREE",
    "DRIVE_PRESCRIBED",
]

#: KernelParams.kind of a slip phase of the exact inclusion: sgn ≡ KernelParams.sign (±1)
KIND_FIXED_SIGN = 3
#: KernelParams.drive: the wheel's equation of motion (2.22), or a prescribed speed ω_p(t)
DRIVE_FREE, DRIVE_PRESCRIBED = 0, 1


#: The fields of the kernels' parameter record (:func:`kernel_parameters`).
KERNEL_PARAMS = np.dtype(
    [
        ("c2", "f8"),
        ("d", "f8"),
        ("k_beam", "f8"),
        ("h", "f8"),
        ("J", "f8"),
        ("gamma", "f8"),
        ("k_wear", "f8"),
        ("alpha", "f8"),
        ("delta_w", "f8"),
        ("delta_star", "f8"),
        ("eps", "f8"),
        ("kind", "i8"),
        ("sign", "f8"),
        ("stick", "?"),
        ("drive", "i8"),
        ("theta_dev", "f8"),
        ("theta_dev_rate", "f8"),
        ("clamp_mass", "f8"),
        ("clamp_stiffness", "f8"),
        ("clamp_weight", "f8"),
    ],
    align=True,
)


def kernel_parameters(scene) -> np.ndarray:
    """The scalars every kernel reads: a one-element record array of :data:`KERNEL_PARAMS`
    (kernels read ``params[0].c2`` …; a record array crosses into numba at the cost of a
    plain array, a NamedTuple at five times that).

    Fields: c2, d, k_beam, h, J, gamma, k_wear, delta_star — the scene's c², d, k_B, h, J,
    γ, k_we, δ*; alpha, delta_w — α and δ_w as they enter (2.6) (0 when the scene switches
    the term off); eps — ε of sgn_ε (SPEC §4); kind — the form of sgn_ε (0 tanh,
    1 s/√(s²+ε²), :data:`~brake_mol.physics.friction.REGULARIZATIONS`) or :data:`KIND_FIXED_SIGN` in a
    slip phase of the exact inclusion, whose sign ±1 is ``sign``; stick — a stick phase of
    the exact inclusion (s ≡ 0); drive — :data:`DRIVE_FREE` or :data:`DRIVE_PRESCRIBED`;
    theta_dev, theta_dev_rate — θ_dev and θ_dev' at t = 0 (kept current by
    :func:`brake_mol.fem.heat.set_device_temperature` when θ_dev varies); clamp_mass,
    clamp_stiffness, clamp_weight — :attr:`brake_mol.fem.heat.HeatFEM.clamp_coefficients`.
    """
    from brake_mol.fem.heat import HeatFEM, set_device_temperature

    rec = np.zeros(1, dtype=KERNEL_PARAMS)
    for name, value in (
        ("c2", scene.c2),
        ("d", scene.d),
        ("k_beam", scene.k_beam),
        ("h", scene.h),
        ("J", scene.J),
        ("gamma", scene.gamma),
        ("k_wear", scene.k_wear),
        ("alpha", scene.alpha_eff),
        ("delta_w", scene.delta_w_eff),
        ("delta_star", scene.delta_star),
        ("eps", scene.eps),
        ("kind", REGULARIZATIONS[scene.regularization]),
        ("sign", 1.0),
        ("stick", False),
        ("drive", DRIVE_FREE if scene.omega_prescribed is None else DRIVE_PRESCRIBED),
    ):
        rec[name] = value
    rec["clamp_mass"], rec["clamp_stiffness"], rec["clamp_weight"] = HeatFEM.for_scene(
        scene
    ).clamp_coefficients
    set_device_temperature(rec, device_points(scene), 0.0)
    return rec


def device_points(scene) -> tuple[np.ndarray, np.ndarray]:
    """θ_dev as (t, θ) points (a constant: one point)."""
    return scene.theta_dev_points()


def device_varies(scene) -> bool:
    """Whether θ_dev changes in time (the kernels' record is then updated at each call)."""
    return not isinstance(scene.theta_dev, float)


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
    p = contact_pressure(pstar, params[0].alpha, q0, params[0].delta_w, xi)
    if p > 0.0:
        return p, params[0].alpha, -params[0].delta_w
    return 0.0, 0.0, 0.0


@nb.njit(cache=True)
@calls_mu_law
def friction_state(s, theta0, q0, xi, pstar, params, lam):
    """F, P_f, wear rate and their derivatives w.r.t. (s, θ_0, q_0, ξ).

    F = μ(|s|_ε, θ_0) H(p) sgn_ε(s) (2.21), P_f = μ H(p) |s|_ε (2.19), r = k_we p |s|_ε
    (2.23), |s|_ε = s sgn_ε(s). Returns (F, dF[4], Pf, dPf[4], r, dr[4], p).
    """
    kind = params[0].kind
    eps = params[0].sign if kind == KIND_FIXED_SIGN else params[0].eps
    g = sgn_eps(s, eps, kind)
    gs = sgn_eps_ds(s, eps, kind)
    a = s * g  # |s|_eps
    a_s = g + s * gs
    p, p_q, p_xi = pressure_state(pstar, q0, xi, params)
    H = hardness(p, params[0].delta_star)
    Hp = hardness_dp(p, params[0].delta_star)
    mu = mu_law(a, theta0, lam)
    mu_a, mu_th = mu_law_grad(a, theta0, lam)
    muH = mu * H
    F = muH * g
    Pf = muH * a
    kwe = params[0].k_wear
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
    if params[0].drive == DRIVE_FREE:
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
    if params[0].drive == DRIVE_FREE:
        return -params[0].h * F / params[0].J
    return params[0].h * F * omega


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
    if params[0].drive != DRIVE_FREE:
        return yp_slot - params[0].h * F * omega
    if params[0].stick:
        return params[0].h * y_slot - v0
    return params[0].J * yp_slot + params[0].h * F
