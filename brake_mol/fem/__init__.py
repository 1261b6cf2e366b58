"""Finite elements on the beam: Hermite cubic displacement, P1 temperature (SPEC §4)."""

from brake_mol.fem.beam import BeamFEM, beam_modes, cantilever_beta, highest_eigenvalue
from brake_mol.fem.heat import HeatFEM

__all__ = ["BeamFEM", "HeatFEM", "beam_modes", "cantilever_beta", "highest_eigenvalue"]
