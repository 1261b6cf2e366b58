"""The rigid-beam brake: the wheel's deceleration with the tip at rest, and the tip's heating
as a semi-infinite rod's. Closed forms and quadratures a scene's scales are read from.

With the beam rigid (the tip at rest, s = h ω), the temperature frozen at the initial θ(0) = 0
and no thermal pressure, (2.22), (2.23) and (2.6) are the ODEs

    J ω' = −h μ(h ω, 0) H(p),   ξ' = k_we p h ω,   p = (p*(t) − δ_w ξ)₊

(a driven wheel: ω = ω_p(t) given). With constant μ and p, T* = J (ω0 − ω_stop) / (h μ H(p)),
the rigid-beam value the transient model approaches when the beam is stiff. The beam's heat
(2.9) with the flux γ P_f into its tip (2.19), while the heat has not reached the clamp,
is the semi-infinite rod's (scaled: ρc = 1):

    θ(0, t) = (π k_B)^{-1/2} ∫₀ᵗ γ P_f(τ) (t − τ)^{-1/2} dτ,     P_f = μ H(p) h ω,

which for a constant flux q is 2 q √(t / (π k_B)) (Carslaw & Jaeger §2.9). Once the heat
reaches the clamp (held at θ = 0), the rod of length 1 is the one to use: in its modes
cos((2m+1)πx/2) (flux end x = 0, clamp x = 1), with k_m = k_B (2m+1)² π²/4,

    θ(0, t) = Σ_m 2 η_m(t),   η_m' = −k_m η_m + γ P_f(t),

each integrated exactly for a flux linear between the given times; the modes above the M
summed enter by their static share Σ_{m≥M} 2/k_m = 2/(k_B π² M) (to O(1/M²)). Its steady
state is γ P_f / k_B (the linear profile), its short-time limit the semi-infinite rod's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brake_mol.physics.friction import hardness, mu_law_value

__all__ = [
    "RigidBrake",
    "rigid_brake",
    "semi_infinite_tip_temperature",
    "finite_rod_tip_temperature",
]


@dataclass(frozen=True)
class RigidBrake:
    """The rigid-beam run (scaled): times, ω, ξ, p and P_f on a grid, and the stop.

    Attributes
    ----------
    t, omega, wear, pressure, power : ndarray
    stop_time : float
        When ω reaches stop_omega (inf: a driven wheel, or no friction to stop it).
    horizon : float
        The stop, or t_end when the wheel does not stop (a driven wheel: t_end).
    """

    t: np.ndarray
    omega: np.ndarray
    wear: np.ndarray
    pressure: np.ndarray
    power: np.ndarray
    stop_time: float
    horizon: float


def rigid_brake(scene, points: int = 400) -> RigidBrake:
    """The rigid-beam brake of ``scene`` (module docstring) on ``points`` times."""
    from scipy.integrate import solve_ivp

    s = scene
    H = lambda p: float(hardness(p, s.delta_star))  # noqa: E731
    dw = s.delta_w_eff

    def pressure(t, xi):
        return max(s.p_star_value(float(t)) - dw * xi, 0.0)

    if s.is_prescribed:
        T = s.t_end
        t = np.linspace(0.0, T, points)
        w = s.omega_prescribed_at(t)

        def rate(tt, y):
            ww = float(s.omega_prescribed_at(tt))
            return [s.k_wear * pressure(tt, y[0]) * s.h * ww]

        sol = solve_ivp(rate, (0.0, T), [s.xi0], t_eval=t, rtol=1e-10, atol=1e-14)
        xi = sol.y[0] if sol.success else np.full(t.shape, s.xi0)
        stop = math.inf
    elif _closed_form(s):
        t, w, xi, stop, T = _paper_law_brake(s, points)
    else:
        p0 = pressure(0.0, s.xi0)
        mu0 = mu_law_value(s, s.h * s.omega0, 0.0)
        f0 = s.h * mu0 * H(p0)
        est = s.J * (s.omega0 - s.stop_omega) / f0 if f0 > 0 else math.inf
        t_max = 1e3 * est if math.isfinite(est) else s.t_end

        def rate(tt, y):
            w_, xi_ = max(y[0], 0.0), y[1]
            p = pressure(tt, xi_)
            mu = mu_law_value(s, s.h * w_, 0.0)
            return [-s.h * mu * H(p) / s.J, s.k_wear * p * s.h * w_]

        def stopped(tt, y):
            return y[0] - s.stop_omega

        stopped.terminal, stopped.direction = True, -1
        sol = solve_ivp(
            rate,
            (0.0, t_max),
            [s.omega0, s.xi0],
            events=stopped,
            dense_output=True,
            rtol=1e-10,
            atol=[1e-12 * s.omega0, 1e-14],
        )
        stop = float(sol.t_events[0][0]) if sol.t_events[0].size else math.inf
        T = stop if math.isfinite(stop) else min(float(sol.t[-1]), t_max)
        t = np.linspace(0.0, T, points)
        y = sol.sol(t)
        w, xi = np.maximum(y[0], 0.0), y[1]
    p = np.array([pressure(ti, x) for ti, x in zip(t, xi)])
    mu = np.array([mu_law_value(s, s.h * wi, 0.0) for wi in w])
    power = mu * np.array([H(pi) for pi in p]) * s.h * w
    return RigidBrake(
        t=t, omega=w, wear=xi, pressure=p, power=power, stop_time=stop, horizon=float(T)
    )


def _closed_form(s) -> bool:
    """The rigid brake has a closed form: the paper's law (4.8), a constant p*, and a
    pressure the wear does not change (δ_w = 0 or k_we = 0)."""
    return (
        s.friction_law is None
        and isinstance(s.p_star, float)
        and (s.delta_w_eff == 0.0 or s.k_wear == 0.0)
    )


def _paper_law_brake(s, points: int):
    """(t, ω, ξ, stop, horizon) in closed form: with μ = μ̄ e^{−λ2 h ω} (4.8 at θ = 0) and a
    constant force F̄ = h μ̄ H(p)/J, e^{λ2 h ω(t)} = e^{λ2 h ω0} − λ2 h F̄ t (ω linear when
    λ2 = 0); ξ = ξ0 + k_we p h ∫ω dt."""
    p = max(s.p_star - s.delta_w_eff * s.xi0, 0.0)
    mubar = mu_law_value(s, 0.0, 0.0)
    a = s.h * mubar * float(hardness(p, s.delta_star)) / s.J  # ω' at λ2 = 0
    b = s.lambda2 * s.h
    if a <= 0:
        t = np.linspace(0.0, s.t_end, points)
        return t, np.full(points, s.omega0), np.full(points, s.xi0), math.inf, s.t_end
    if b == 0:
        stop = (s.omega0 - s.stop_omega) / a
        omega = lambda t: s.omega0 - a * t  # noqa: E731
    else:
        stop = (math.exp(b * s.omega0) - math.exp(b * s.stop_omega)) / (b * a)
        omega = lambda t: np.log(np.maximum(math.exp(b * s.omega0) - b * a * t, 1e-300)) / b  # noqa: E731
    t = np.linspace(0.0, stop, points)
    w = np.maximum(omega(t), 0.0)
    from scipy.integrate import cumulative_trapezoid

    xi = s.xi0 + s.k_wear * p * s.h * cumulative_trapezoid(w, t, initial=0.0)
    return t, w, xi, float(stop), float(stop)


def semi_infinite_tip_temperature(t: np.ndarray, q: np.ndarray, k_beam: float) -> np.ndarray:
    """θ(0, tᵢ) of a semi-infinite rod (scaled, ρc = 1, diffusivity ``k_beam``) whose end
    takes the flux q(t), linear between the given times (module docstring; the Duhamel
    integral done exactly on each piece)."""
    t, q = np.asarray(t, float), np.asarray(q, float)
    out = np.zeros(t.size)
    for i in range(1, t.size):
        ti = t[i]
        a, b = ti - t[:i], ti - t[1 : i + 1]  # u = ti − τ at the piece's two ends (a > b)
        slope = (q[1 : i + 1] - q[:i]) / (t[1 : i + 1] - t[:i])
        # q(τ) = q_j + slope (τ − τ_j), τ = ti − u: ∫ q u^{-1/2} dτ over the piece, exactly
        base = q[:i] + slope * (ti - t[:i])  # q at τ = ti extended, so q = base − slope u
        I0 = 2.0 * (np.sqrt(a) - np.sqrt(b))
        I1 = (2.0 / 3.0) * (a**1.5 - b**1.5)
        out[i] = np.sum(base * I0 - slope * I1)
    return out / math.sqrt(math.pi * k_beam)


def finite_rod_tip_temperature(
    t: np.ndarray, q: np.ndarray, k_beam: float, modes: int = 4000
) -> np.ndarray:
    """θ(0, tᵢ) of the rod of length 1 clamped at θ = 0 at x = 1 (scaled, ρc = 1,
    diffusivity ``k_beam``) whose end x = 0 takes the flux q(t), linear between the given
    times (module docstring: ``modes`` cosine modes, exact in time, and the static share of
    the rest)."""
    from brake_mol.fem.modes import decay_weights

    t, q = np.asarray(t, float), np.asarray(q, float)
    m = np.arange(modes)
    km = k_beam * (2 * m + 1) ** 2 * np.pi**2 / 4.0
    tail = 2.0 / (k_beam * np.pi**2 * modes)
    eta = np.zeros(modes)
    out = np.zeros(t.size)
    out[0] = tail * q[0]
    for i in range(1, t.size):
        E, w0, w1 = decay_weights(km, t[i] - t[i - 1])
        eta = E * eta + w0 * q[i - 1] + w1 * q[i]
        out[i] = 2.0 * eta.sum() + tail * q[i]
    return out
