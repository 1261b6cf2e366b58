"""Braking design (issue 27): the force schedule that stops the wheel fastest within
temperature, wear and stick–slip limits (:func:`design`), and the Pareto front between them
(:func:`pareto`). :class:`Schedule` is the designed p*(t)."""

from brake_mol.design.optimize import design
from brake_mol.design.pareto import ParetoResult, pareto
from brake_mol.design.result import DesignResult
from brake_mol.design.schedule import Schedule

__all__ = ["Schedule", "design", "DesignResult", "pareto", "ParetoResult"]
