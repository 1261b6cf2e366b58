"""The gate of the optional extras (``[dask]``: dask[distributed], xarray, h5netcdf;
``[uncertainty]``: SALib; ``[design]``: cma, pymoo): a leaf, so that any wing may ask for
them."""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["need_extra"]


def need_extra(what: str, module: str = "distributed", extra: str = "dask") -> ModuleType:
    """Import ``module`` of the optional extra ``extra``, or raise one clear line naming it."""
    what_in = {
        "dask": "dask[distributed], xarray, h5netcdf",
        "uncertainty": "SALib, for the Sobol indices",
        "design": "cma and pymoo, for bm.design and bm.pareto",
    }.get(extra, extra)
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(
            f"{what} needs the optional extra: pip install 'brake-mol[{extra}]' "
            f"({what_in}; {module} is not installed)"
        ) from None
