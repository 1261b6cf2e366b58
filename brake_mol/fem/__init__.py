"""Finite elements on the beam: Hermite cubic displacement, P1 temperature (SPEC §4)."""

from brake_mol.fem.beam import BeamFEM, cantilever_beta
from brake_mol.fem.heat import HeatFEM

__all__ = ["BeamFEM", "HeatFEM", "cantilever_beta"]
