"""y' consistent with F(t, y, y') = 0 in each friction mode, and a sensitivity's rates after
a stick–slip switch, for the beams with a tip velocity dof (the full beam,
:mod:`.full_rates`; the modal one, :mod:`.modal`): one derivation, the beam's own solves.

The residual at y' = 0 is −f(y) on the differential rows; the beam's velocities solve
M v' = −res_v (in a stick phase of a free wheel the tip dof carries the wheel's inertia J/h²
too; with a prescribed wheel the tip is held at h ω_p and the stick force σ is what that
takes), the beam temperature M_t θ' = −res_θ, the ∫θ chain is differentiated, and ω' is the
wheel row's (v_0'/h when stuck).
"""

from __future__ import annotations

import numpy as np

from brake_mol.solvers.layout import OMEGA, XI

__all__ = ["ModeRates"]


class ModeRates:
    """The friction modes' consistent rates over a beam's own solves: a class using it gives
    ``_n`` (the state's size), ``_beam_solve(rhs, stuck)`` (M⁻¹ rhs, the wheel's inertia on
    the tip dof if ``stuck``), ``_beam_force(w)`` (K w), ``_heat_solve(rhs)`` and
    ``_energy_rates(y, yp, res)`` (the energy quadratures' rows, if any)."""

    def _stick(self) -> bool:
        return bool(self.params[0]["stick"])

    def consistent_yp(self, t: float, y: np.ndarray) -> np.ndarray:
        """y' with F(t, y, y') = 0 for the current friction mode (regularised, slip or
        stick; module docstring)."""
        s = self.scene
        stick = self._stick()
        yp, res = np.zeros(self._n), np.zeros(self._n)
        self.residual(t, y, yp, res)  # with y' = 0: res = −f(y) on the differential rows
        yp[self.iu] = y[self.iv]
        if stick and self.prescribed:  # v_0' = h ω_p': M v' = −K w + σ e_tip
            w = s.c2 * y[self.iu] + s.d * s.c2 * y[self.iv]
            free = self._beam_solve(-self._beam_force(w), False)
            unit = self._beam_solve(np.eye(1, self.iv.size)[0], False)
            sigma = (s.h * self.drive_rate(t) - free[0]) / unit[0]
            yp[self.iv] = free + sigma * unit
        else:
            yp[self.iv] = self._beam_solve(-res[self.iv], stick and not self.prescribed)
        yp[self.ith] = self._heat_solve(-res[self.ith])
        if self.prescribed:  # the drive's power h F ω_p (the residual's, at y' = 0, in slip)
            yp[OMEGA] = s.h * sigma * self.omega(t, y) if stick else -res[OMEGA]
        else:
            yp[OMEGA] = yp[self.iv[0]] / s.h if stick else -res[OMEGA] / s.J
        yp[XI] = -res[XI]
        yp[self.iq] = (
            np.cumsum((self.wint * yp[self.ith])[::-1])[::-1]
            + self.params[0]["clamp_weight"] * self.params[0]["theta_dev_rate"]
        )
        self._energy_rates(y, yp, res)
        return yp

    def sensitivity_rates(self, g: np.ndarray) -> np.ndarray:
        """s' with F_y s + F_y' s' + θ̂ F_θ = 0 in the current friction mode of a free wheel,
        given g = F_y s + θ̂ F_θ (a sensitivity's residual at s' = 0): the linear part of
        :meth:`consistent_yp` (a sensitivity's rates after a stick–slip switch,
        :mod:`brake_mol.derivatives.switches`)."""
        s = self.scene
        stick = self._stick()
        sp = np.zeros(self._n)
        sp[self.iu] = -g[self.iu]
        sp[self.iv] = self._beam_solve(-g[self.iv], stick)
        sp[self.ith] = self._heat_solve(-g[self.ith])
        sp[OMEGA] = sp[self.iv[0]] / s.h if stick else -g[OMEGA] / s.J
        sp[XI] = -g[XI]
        sp[self.iq] = np.cumsum((self.wint * sp[self.ith])[::-1])[::-1]
        return sp
