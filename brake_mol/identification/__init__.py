"""Parameter identification: fitting scene fields to measured series (:mod:`.fit`), the
measurements (:mod:`.measurements`), the runs behind a fit (:mod:`.runs`) and its result
(:mod:`.result`)."""

from brake_mol.identification.fit import IdentificationResult, identify
from brake_mol.identification.measurements import Measurements

__all__ = ["identify", "IdentificationResult", "Measurements"]
