"""The gate of the optional extra ``[dask]`` (dask[distributed], xarray, h5netcdf): a leaf,
so that any wing may ask for it."""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["need_extra"]


def need_extra(what: str, module: str = "distributed") -> ModuleType:
    """Import ``module`` of the optional extra, or raise one clear line naming it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(
            f"{what} needs the optional extra: pip install 'brake-mol[dask]' "
            f"(dask[distributed], xarray, h5netcdf; {module} is not "
            "installed)"
        ) from None
