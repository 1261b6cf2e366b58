"""The one owner of the split of the frictional heat (2.15), (2.19): the fraction γ of
P_f = μ H(p)|s| enters the beam at its tip, the rest (1 − γ) the wheel over the contact
patch. Every method, wheel model and output takes its share from here."""

from __future__ import annotations

import numba as nb

__all__ = ["beam_heat", "wheel_heat"]


@nb.njit(cache=True)
def beam_heat(gamma: float, power: float) -> float:
    """γ P_f: the heat flux into the beam at the tip (2.19), k_B θ_x(0, t) = −γ P_f (also
    for a derivative of P_f: the split is linear)."""
    return gamma * power


@nb.njit(cache=True)
def wheel_heat(gamma: float, power):
    """(1 − γ) P_f: the heat flux into the wheel over the contact patch (2.15); ``power`` a
    number or an array of P_f."""
    return (1.0 - gamma) * power
