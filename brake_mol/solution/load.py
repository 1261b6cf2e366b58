"""Reading a Solution back: :func:`load_solution` (a NetCDF or CSV file, told apart by their
first bytes) and :func:`solution_from_xarray`."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from brake_mol.errors import BrakeMolError
from brake_mol.solution.csv_io import csv_parts
from brake_mol.solution.encoding import HDF5_MAGIC, netcdf_engine, xarray_module
from brake_mol.solution.netcdf_io import dataset_parts
from brake_mol.solution.result import Solution

if TYPE_CHECKING:  # pragma: no cover
    import xarray

    from brake_mol.scene.scene import Scene

__all__ = ["load_solution", "solution_from_xarray"]


def load_solution(path: str | os.PathLike, scene: Scene | None = None) -> Solution:
    """Read a Solution from a file of :meth:`Solution.to_netcdf` or :meth:`Solution.to_csv`
    (told apart by their first bytes, whatever the suffix).

    Parameters
    ----------
    path : str or Path
    scene : Scene, optional
        Needed only for a CSV file of a scene with Python code (written without its scene).

    Returns
    -------
    Solution
        From NetCDF: equal to the one written in every array, scene, status, stop time,
        statistics, options, warnings and summary. From CSV: the time series (bit for bit),
        energy rows, scene, method, options, status, message, stop time, statistics, warnings
        and friction phases; the beam fields (``displacement``, ``temperature``,
        ``field_t``) are None and the wheel outputs (``wheel``) are lost.

    Raises
    ------
    BrakeMolError
        No such file, or not a brake_mol Solution file.
    ImportError
        A NetCDF file without xarray/h5netcdf (the optional extra).
    """
    where = os.fspath(path)
    p = Path(where)
    if p.is_dir():
        raise BrakeMolError(f"load_solution: {where}: is a directory, not a solution file")
    try:
        with open(p, "rb") as fh:
            head = fh.read(8)
    except FileNotFoundError:
        raise BrakeMolError(f"load_solution: {where}: no such file") from None
    except OSError as exc:
        raise BrakeMolError(
            f"load_solution: {where}: cannot read ({exc.strerror or exc})"
        ) from None
    if head == HDF5_MAGIC:
        xr = xarray_module("load_solution (NetCDF)")
        netcdf_engine("load_solution (NetCDF)")
        try:
            with xr.open_dataset(
                p,
                engine="h5netcdf",
                decode_times=False,
                decode_timedelta=False,
                mask_and_scale=False,
            ) as ds:
                ds = ds.load()
        except (OSError, ValueError) as exc:
            raise BrakeMolError(
                f"load_solution: {where}: not a readable NetCDF file ({' '.join(str(exc).split())})"
            ) from None
        return solution_from_xarray(ds, scene, where=f"load_solution: {where}")
    return Solution(**csv_parts(p, where, scene))


def solution_from_xarray(
    ds: xarray.Dataset, scene: Scene | None = None, *, where: str = "solution_from_xarray(ds)"
) -> Solution:
    """The Solution a Dataset of :func:`~brake_mol.solution.netcdf_io.solution_to_xarray`
    holds (its layout and errors: :func:`~brake_mol.solution.netcdf_io.dataset_parts`).

    Parameters
    ----------
    ds : xarray.Dataset
    scene : Scene, optional
        Needed only when the Dataset holds no scene (a scene with Python code); when both are
        there they must be equal.
    where : str
        Names the source in error messages.
    """
    return Solution(**dataset_parts(ds, scene, where=where))
