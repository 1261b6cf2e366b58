"""A sweep's result as an xarray Dataset and a NetCDF file, and loaded back.

>>> res = bm.sweep(scene, {"p_star": np.linspace(20, 500, 100), "omega0": [5, 10, 20]})
>>> ds = res.to_xarray()          # dims p_star, omega0; stop_time, stick_phases, ...
>>> res.to_netcdf("map.nc"); bm.load_sweep("map.nc")

Dataset layout (``brake_mol_format`` 1): one dimension per swept field, in the sweep's order,
with its values as the coordinate; variables ``stop_time`` (inf: not stopped by t_end, NaN:
failed), ``error`` (the failure message, '' on success), ``wall_time``, ``stick_phases``
(the exact inclusion's stick phases; NaN for the regularised sign), and with error bars
``stop_time_error`` and ``near_jump``; attrs ``scene_toml`` (the scene, '' if it holds
Python code), ``method``, ``options`` (JSON of the option reprs), ``engine``,
``fingerprint``, ``description`` (JSON: :func:`~brake_mol.sweep_file.sweep_description`, so
a loaded result written with ``to_csv`` resumes as its sweep), and the versions of
brake_mol, numpy, scipy, scikit-sundae, xarray and dask.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .engines import need_extra
from .errors import SceneError

__all__ = ["sweep_to_xarray", "sweep_to_netcdf", "load_sweep", "FORMAT", "versions"]

#: The layout of the Dataset (its ``brake_mol_format`` attr).
FORMAT = 1
_UNITS = {"stop_time": "scaled time (as t)", "wall_time": "s", "stop_time_error":
          "scaled time (as t)", "stick_phases": "1", "near_jump": "1", "error": ""}
_LONG = {"stop_time": "stopping time T* (inf: not stopped by t_end; NaN: the run failed)",
         "error": "failure message ('' on success)", "wall_time": "wall time of the point",
         "stick_phases": "stick phases of the exact inclusion's run (NaN: regularised sign)",
         "stop_time_error": "error bar of T* (stopping_time_estimate)",
         "near_jump": "the point sits at a jump of T* (its companion runs differ)"}


def versions() -> dict[str, str]:
    """The versions of the packages that made the numbers."""
    import importlib.metadata as md

    out = {}
    for name in ("brake-mol", "numpy", "scipy", "scikit-sundae", "numba", "xarray", "dask",
                 "distributed", "h5netcdf"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            pass
    return out


def sweep_to_xarray(res) -> Any:
    """:meth:`SweepResult.to_xarray <brake_mol.SweepResult.to_xarray>`."""
    xr = need_extra("SweepResult.to_xarray", "xarray")
    dims = list(res.axes)
    coords = {n: (n, np.asarray(v, dtype=float), {"long_name": f"scene field {n}"})
              for n, v in res.axes.items()}
    shape = res.shape
    data = {"stop_time": np.asarray(res.stop_times, float).reshape(shape),
            "error": np.asarray(res.errors, dtype=object).astype(str).reshape(shape),
            "wall_time": np.asarray(res.wall_times, float).reshape(shape),
            "stick_phases": (np.asarray(res.stick_phases, float).reshape(shape)
                             if res.stick_phases is not None else np.full(shape, np.nan))}
    if res.stop_time_errors is not None:
        data["stop_time_error"] = np.asarray(res.stop_time_errors, float).reshape(shape)
        data["near_jump"] = np.asarray(res.near_jump, bool).reshape(shape)
    ds = xr.Dataset({k: (dims, v, {"units": _UNITS[k], "long_name": _LONG[k]})
                     for k, v in data.items()}, coords=coords)
    m = res.meta
    ds.attrs = {"title": "brake_mol stopping-time sweep", "brake_mol_format": FORMAT,
                "param": res.param, "method": str(m.get("method", "")),
                "options": json.dumps({k: repr(v) for k, v in (m.get("options") or {}).items()},
                                      sort_keys=True),
                "engine": str(m.get("engine", "local")),
                "error_bars": int(res.stop_time_errors is not None),
                "scene_toml": m.get("scene_toml") or "",
                "fingerprint": m.get("fingerprint") or "",
                "description": json.dumps(m.get("description")) if m.get("description") else "",
                "versions": json.dumps(versions(), sort_keys=True)}
    return ds


def sweep_to_netcdf(res, path: str | Path) -> Path:
    """Write ``res.to_xarray()`` to ``path`` (NetCDF-4 through h5netcdf), atomically: a
    temporary file beside it, then ``os.replace``."""
    from .paths import check_writable

    need_extra("SweepResult.to_netcdf", "h5netcdf")
    path = Path(path)
    check_writable("to_netcdf:", path)
    ds = sweep_to_xarray(res)
    from .paths import replace_atomically

    replace_atomically(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"))
    return path


def _from_dataset(ds) -> Any:
    from .sweep import SweepResult, grid_points

    if ds.attrs.get("title") != "brake_mol stopping-time sweep" or "stop_time" not in ds:
        raise SceneError("load_sweep: the dataset is not a brake_mol sweep (no stop_time, no "
                         "title attr)")
    dims = list(ds["stop_time"].dims)
    axes = {n: np.asarray(ds[n].values, dtype=float) for n in dims}
    grid = len(dims) > 1 or "," in str(ds.attrs.get("param", ""))
    st = np.asarray(ds["stop_time"].values, float)
    if grid:
        values = np.array(grid_points(axes), dtype=float).reshape(st.shape + (len(dims),))
        errors: Any = np.asarray(ds["error"].values, dtype=object).astype(str).astype(object)
    else:
        values = axes[dims[0]]
        errors = [str(e) for e in ds["error"].values.tolist()]
    bars = "stop_time_error" in ds
    desc = ds.attrs.get("description") or ""
    options = json.loads(ds.attrs.get("options") or "{}")
    meta = {"method": ds.attrs.get("method", ""), "options": options,
            "engine": ds.attrs.get("engine", ""), "fingerprint": ds.attrs.get("fingerprint")
            or None, "description": json.loads(desc) if desc else None,
            "scene_toml": ds.attrs.get("scene_toml") or None,
            "versions": json.loads(ds.attrs.get("versions") or "{}"), "loaded": True}
    return SweepResult(param=",".join(dims), values=values, stop_times=st, errors=errors,
                       wall_times=np.asarray(ds["wall_time"].values, float),
                       stick_phases=np.asarray(ds["stick_phases"].values, float),
                       stop_time_errors=np.asarray(ds["stop_time_error"].values, float)
                       if bars else None,
                       near_jump=np.asarray(ds["near_jump"].values, bool) if bars else None,
                       axes=axes, meta=meta)


def _from_csv(path: Path) -> Any:
    """A sweep CSV file (:mod:`brake_mol.sweep_file`) as a SweepResult, its rows in file
    order; a grid's file must hold every point of its grid."""
    from .sweep import grid_points, result_from_rows
    from .sweep_file import read_sweep_file, swept

    f = read_sweep_file(path)
    if not f.is_sweep:
        raise SceneError(f"{path}: is not a sweep file (first line {','.join(f.columns)!r})")
    names = swept(f.param)
    keys = list(f.rows)
    desc = f.description() if f.header else None
    meta = {"method": f.header.get("method", ""), "fingerprint": f.fingerprint,
            "description": desc if f.fingerprint else None, "out": str(path), "loaded": True,
            "options": (desc or {}).get("options", {})}
    if len(names) == 1:
        return result_from_rows(names[0], {names[0]: np.array(keys, float)}, f.rows,
                                f.error_bars, False, meta)
    axes = {n: np.array(list(dict.fromkeys(k[j] for k in keys)), float)
            for j, n in enumerate(names)}
    missing = [p for p in grid_points(axes) if p not in f.rows]
    if missing:
        raise SceneError(f"{path}: a grid of {'x'.join(str(len(a)) for a in axes.values())} "
                         f"points with {len(missing)} missing (first {missing[0]}); resume it "
                         "with sweep(..., out=path)")
    return result_from_rows(f.param, axes, f.rows, f.error_bars, True, meta)


def load_sweep(path: str | Path) -> Any:
    """:func:`brake_mol.load_sweep`: a NetCDF file (by its signature) or a sweep CSV."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"load_sweep: {path}: no such file")
    with open(path, "rb") as fh:
        magic = fh.read(8)
    if magic.startswith(b"\x89HDF") or magic.startswith(b"CDF"):
        xr = need_extra("load_sweep of a NetCDF file", "xarray")
        need_extra("load_sweep of a NetCDF file", "h5netcdf")
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            return _from_dataset(ds.load())
    return _from_csv(path)
