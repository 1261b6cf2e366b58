"""The lumped wheel (SPEC §5 ``wheel_model = "lumped"``): one bulk temperature."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from scipy.integrate import cumulative_trapezoid

from brake_mol.physics.heat import wheel_heat
from brake_mol.wheel.result import WheelResult

__all__ = ["lumped_wheel"]


@nb.njit(cache=True)
def _lumped_recurrence(t, P, V, lam, amb, T0):
    """Exact steps of V T' = P(t) − V lam (T − amb), P linear between the samples."""
    T = np.empty(t.size)
    T[0] = T0
    for n in range(t.size - 1):
        dt = t[n + 1] - t[n]
        a = P[n] / V
        b = (P[n + 1] - P[n]) / (V * dt) if dt > 0 else 0.0
        if lam * dt > 1e-8:
            e = math.exp(-lam * dt)
            T[n + 1] = amb + (T[n] - amb) * e + (a - b / lam) * (1 - e) / lam + b * dt / lam
        else:
            T[n + 1] = T[n] + dt * (a + 0.5 * b * dt) - lam * dt * (T[n] - amb)
    return T


def lumped_wheel(sol) -> WheelResult:
    """One bulk temperature: V dT/dt = (1 − γ)P_f − h* A_e (T − θ_amb), integrated exactly for
    P_f piecewise linear between the recorded times (V, A_e of the wheel's geometry)."""
    s = sol.scene
    V = math.pi * s.R**2 * s.wheel_thickness
    A = 2 * math.pi * s.R**2 + 2 * math.pi * s.R * s.wheel_thickness
    lam = s.h_exchange * A / V
    t, P = sol.t, wheel_heat(s.gamma, np.asarray(sol.frictional_power, dtype=float))
    T = _lumped_recurrence(
        np.asarray(t, float), np.asarray(P, float), V, lam, s.theta_amb, s.theta_w0
    )
    heat_in = cumulative_trapezoid(P, t, initial=0.0)
    heat = V * (T - s.theta_w0)
    return WheelResult(
        t=t,
        contact_temperature=T,
        max_temperature=T.copy(),
        heat=heat,
        heat_in=heat_in,
        heat_lost=heat_in - heat,
        model="lumped",
        min_temperature=T.copy(),
    )
