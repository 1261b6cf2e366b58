"""The result of a run: :class:`Solution` (:mod:`.result`), its output columns' one owner
(:mod:`.schema`), and its files: CSV (:mod:`.csv_io`), xarray / NetCDF (:mod:`.netcdf_io`),
read back by :func:`load_solution` (:mod:`.load`)."""

from brake_mol.solution.load import load_solution
from brake_mol.solution.result import ENERGY_TOLERANCE, OBSERVATIONS, STATS_KEYS, STATUSES, Solution

__all__ = [
    "Solution",
    "load_solution",
    "OBSERVATIONS",
    "STATS_KEYS",
    "STATUSES",
    "ENERGY_TOLERANCE",
]
