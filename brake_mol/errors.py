"""Exceptions raised by brake_mol.

Every error names what went wrong in one line, so the CLI can print it without a traceback.
"""
from __future__ import annotations


class BrakeMolError(Exception):
    """Base class of every error this package raises on purpose."""


class SceneError(BrakeMolError, ValueError):
    """A scene field has a bad value, or a scene file cannot be read.

    The message names the field (or file), the value and the valid range.
    """


class SolverError(BrakeMolError, RuntimeError):
    """A time integration failed.

    Attributes
    ----------
    t : float
        Time reached when the failure happened.
    omega : float
        Angular speed of the wheel at that time.
    step : float
        Step size in use (fixed step, or the integrator's last step).
    """

    def __init__(self, message: str, *, t: float = float("nan"), omega: float = float("nan"),
                 step: float = float("nan")) -> None:
        super().__init__(message)
        self.t = t
        self.omega = omega
        self.step = step


class InstabilityError(SolverError):
    """A fixed-step run blew up: a quantity grew beyond any physical bound."""


class NoWheelError(BrakeMolError, AttributeError):
    """A wheel output was asked of a run without a wheel temperature (``wheel_model =
    "none"``); an AttributeError too, so ``hasattr`` stays False."""


class EnergyBalanceWarning(UserWarning):
    """A run's energy balance (SPEC §8) is off by more than
    :data:`brake_mol.solution.ENERGY_TOLERANCE`: its numbers are not to be trusted as they
    are (the Solution's ``warnings`` and ``message`` say so too)."""


class IdentificationWarning(UserWarning):
    """A fit whose residuals are not noise-like even after the rescue tries of
    :func:`brake_mol.identify` (a local minimum or a model error)."""
