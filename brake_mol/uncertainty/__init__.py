"""Uncertainty (issue 26): input distributions carried into predictions, and global
sensitivity. :func:`propagate` samples the inputs and runs the points;
:func:`sensitivity` gives Sobol indices (SALib)."""

from brake_mol.uncertainty.propagate import propagate
from brake_mol.uncertainty.result import Propagation
from brake_mol.uncertainty.sensitivity import Sensitivity, sensitivity

__all__ = ["propagate", "Propagation", "sensitivity", "Sensitivity"]
