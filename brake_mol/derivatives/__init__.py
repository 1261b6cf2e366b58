"""Derivatives of a run's answers (issue 39): forward sensitivities on IDA.

:func:`sensitivities` gives d T*, d(peak tip temperature), d(wear) with respect to any real
scene field or physical input, from the sensitivity equations integrated with the state
(:mod:`.forward`), the stop's root (:mod:`.run`), their errors and elasticities
(:class:`Sensitivities`).
"""

from brake_mol.derivatives.result import Sensitivities
from brake_mol.derivatives.sensitivities import sensitivities

__all__ = ["Sensitivities", "sensitivities"]
