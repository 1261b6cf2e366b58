"""The full beam's solves for its rates (:class:`~.mode_rates.ModeRates`: y' consistent in
each friction mode, a sensitivity's after a switch): its mass systems factorised once, and
the beam's static tip-load shape that entering stick jumps in (a mixin of
:class:`~brake_mol.solvers.residual.ResidualSystem`: its masses, stiffnesses, layout and
residual)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from brake_mol.solvers.layout import EF, EV
from brake_mol.solvers.mode_rates import ModeRates

__all__ = ["FullBeamRates"]


class FullBeamRates(ModeRates):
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

    @property
    def _n(self) -> int:
        return self.layout.size

    def _beam_solve(self, rhs: np.ndarray, stuck: bool) -> np.ndarray:
        self._factor_masses()
        return self._mass_lu[stuck].solve(rhs)

    def _beam_force(self, w: np.ndarray) -> np.ndarray:
        return self.beam.stiffness @ w

    def _heat_solve(self, rhs: np.ndarray) -> np.ndarray:
        self._factor_masses()
        return self._heat_lu.solve(rhs)

    def _energy_rates(self, y, yp, res) -> None:
        """The energy quadratures' rates: E_f' from its row, z' from d c² (v'ᵀK v + vᵀK v')
        (the z chain differentiated), E_v' = z_0."""
        if not self.layout.energy:
            return
        s = self.scene
        yp[EF] = -res[EF]
        v, vp = y[self.iv], yp[self.iv]
        K = self.beam.stiffness
        power = s.d * s.c2 * (vp * (K @ v) + v * (K @ vp))
        node = power[0::2] + power[1::2]
        yp[self.iz] = np.cumsum(node[::-1])[::-1]
        yp[EV] = y[self.iz[0]]
