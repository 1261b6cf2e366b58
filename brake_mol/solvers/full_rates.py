"""The full beam's rates: y' consistent with F(t, y, y') = 0 in each friction mode, the
sensitivities' rates after a stick–slip switch, and the beam's static tip-load shape that
entering stick jumps in (a mixin of :class:`~brake_mol.solvers.residual.ResidualSystem`:
its masses, stiffnesses, layout and residual)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from brake_mol.solvers.layout import EF, EV, OMEGA, XI

__all__ = ["FullBeamRates"]


class FullBeamRates:
    """y', the sensitivities' y' and the tip shape of the full beam (module docstring)."""

    def _factor_masses(self) -> None:
        """The mass systems, factorised once: the beam's free and with the wheel's inertia
        J/h² on the tip dof (stick), the beam temperature's; and M_b⁻¹ e_tip."""
        import scipy.sparse.linalg as spl

        if hasattr(self, "_mass_lu"):
            return
        s = self.scene
        tip = sp.csc_matrix(([s.J / s.h**2], ([0], [0])), shape=self.beam.mass.shape)
        self._mass_lu = {
            False: spl.splu(self.beam.mass.tocsc()),
            True: spl.splu((self.beam.mass + tip).tocsc()),
        }
        self._heat_lu = spl.splu(self.heat.mass.tocsc())
        # the free beam's response to a unit tip load (the stick force of a driven wheel)
        self._unit_tip = self._mass_lu[False].solve(np.eye(1, self.iv.size)[0])

    def tip_shape(self) -> tuple[np.ndarray, float]:
        """(φ, φᵀM_bφ): the beam's static shape under a tip load, K_b⁻¹e_tip, scaled to a
        unit tip dof, and its mass: the shape the beam's velocities jump in when the tip is
        set onto the wheel (:meth:`~brake_mol.solvers.switching.FrictionModes.project_stick`)."""
        if not hasattr(self, "_tip_shape"):
            import scipy.sparse.linalg as spl

            phi = spl.splu(self.beam.stiffness.tocsc()).solve(np.eye(1, self.iv.size)[0])
            phi = phi / phi[0]
            self._tip_shape = (phi, float(phi @ (self.beam.mass @ phi)))
        return self._tip_shape

    def consistent_yp(self, t: float, y: np.ndarray) -> np.ndarray:
        """y' with F(t, y, y') = 0 for the current friction mode (regularised, slip or stick).

        The mass systems are factorised once per mode (in stick the tip dof carries the wheel's
        inertia J/h² as well).
        """
        L, s = self.layout, self.scene
        stick = bool(self.params[0]["stick"])
        self._factor_masses()
        yp = np.zeros(L.size)
        res = np.zeros(L.size)
        self.residual(t, y, yp, res)  # with y' = 0: res = −f(y) on the differential rows
        yp[self.iu] = y[self.iv]
        if stick and self.prescribed:  # v_0' = h ω_p': M_b v' = −K_b w + σ e_tip
            w = s.c2 * y[self.iu] + s.d * s.c2 * y[self.iv]
            free = self._mass_lu[False].solve(-(self.beam.stiffness @ w))
            unit = self._unit_tip
            sigma = (s.h * self.drive_rate(t) - free[0]) / unit[0]
            yp[self.iv] = free + sigma * unit
        else:
            yp[self.iv] = self._mass_lu[stick and not self.prescribed].solve(-res[self.iv])
        yp[self.ith] = self._heat_lu.solve(-res[self.ith])
        if self.prescribed:  # the drive's power h F ω_p (the residual's, at y' = 0, in slip)
            yp[OMEGA] = s.h * sigma * self.omega(t, y) if stick else -res[OMEGA]
        else:
            yp[OMEGA] = yp[self.iv[0]] / s.h if stick else -res[OMEGA] / s.J
        yp[XI] = -res[XI]
        # algebraic chains, differentiated: q' from w θ', z' from d c² (v'ᵀK v + vᵀK v')
        yp[self.iq] = (
            np.cumsum((self.wint * yp[self.ith])[::-1])[::-1]
            + self.params[0]["clamp_weight"] * self.params[0]["theta_dev_rate"]
        )
        if L.energy:
            yp[EF] = -res[EF]
            v, vp = y[self.iv], yp[self.iv]
            K = self.beam.stiffness
            power = s.d * s.c2 * (vp * (K @ v) + v * (K @ vp))
            node = power[0::2] + power[1::2]
            yp[self.iz] = np.cumsum(node[::-1])[::-1]
            yp[EV] = y[self.iz[0]]
        return yp

    def sensitivity_rates(self, g: np.ndarray) -> np.ndarray:
        """s' with F_y s + F_y' s' + θ̂ F_θ = 0 in the current friction mode of a free wheel,
        given g = F_y s + θ̂ F_θ (a sensitivity's residual at s' = 0): the linear part of
        :meth:`consistent_yp` (a sensitivity's rates after a stick–slip switch,
        :mod:`brake_mol.derivatives.switches`)."""
        s = self.scene
        stick = bool(self.params[0]["stick"])
        self._factor_masses()
        sp = np.zeros(self.layout.size)
        sp[self.iu] = -g[self.iu]
        sp[self.iv] = self._mass_lu[stick].solve(-g[self.iv])
        sp[self.ith] = self._heat_lu.solve(-g[self.ith])
        sp[OMEGA] = sp[self.iv[0]] / s.h if stick else -g[OMEGA] / s.J
        sp[XI] = -g[XI]
        sp[self.iq] = np.cumsum((self.wint * sp[self.ith])[::-1])[::-1]
        return sp
