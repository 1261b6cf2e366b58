"""Parameter sweeps: T* over one field or a grid (:mod:`.run`), the resumable sweep file
(:mod:`.file`), the worker that runs one point (:mod:`.workers`) and xarray / NetCDF
(:mod:`.io`)."""

from brake_mol.sweeps.result import SweepResult, load_sweep
from brake_mol.sweeps.run import sweep

__all__ = ["sweep", "SweepResult", "load_sweep"]
