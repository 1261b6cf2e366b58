"""What every method records of the contact at a saved time: the columns of
:data:`brake_mol.solution.schema.COLUMNS` that follow from the friction state (p, P_f, s,
F and the beam's share of the heat). Each method's observer computes the state its own way
(IDA and CVODE from the regularised law, the paper's scheme from the exact sign) and writes
the row through here, so a new contact output is one line."""

from __future__ import annotations

import numba as nb

from brake_mol.physics.heat import beam_heat
from brake_mol.solution.schema import Col

__all__ = ["record_contact"]


@nb.njit(cache=True)
def record_contact(out, gamma, p, power, slip, force):
    """Write the contact columns of one observation row ``out``: the pressure p (2.6), the
    frictional power P_f, the slip rate s, the friction force F on the beam and the heat flux
    into the beam γ P_f (2.19)."""
    out[Col.PRESSURE] = p
    out[Col.FRICTIONAL_POWER] = power
    out[Col.SLIP] = slip
    out[Col.FRICTION_FORCE] = force
    out[Col.BEAM_HEAT_FLUX] = beam_heat(gamma, power)
