"""Finite elements on the beam: Hermite cubic displacement, P1 temperature (SPEC §4)."""
from .beam import BeamFEM, cantilever_beta
from .heat import HeatFEM

__all__ = ["BeamFEM", "HeatFEM", "cantilever_beta"]
