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
``fingerprint``, ``description`` (JSON: :func:`~brake_mol.sweeps.file.sweep_description`, so
a loaded result written with ``to_csv`` resumes as its sweep), and the versions of
brake_mol, numpy, scipy, scikit-sundae, xarray and dask.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from brake_mol.extras import need_extra

__all__ = ["sweep_to_xarray", "sweep_to_netcdf", "FORMAT", "versions"]

#: The layout of the Dataset (its ``brake_mol_format`` attr).
FORMAT = 1
#: each variable's quantity (:mod:`brake_mol.solution.units`); wall_time is always in s
_QUANTITY = {
    "stop_time": "time",
    "wall_time": "wall",
    "stop_time_error": "time",
    "stick_phases": "count",
    "near_jump": "count",
    "failure": "none",
    "code": "count",
}
#: swept scene fields a physical scene's file gives in SI (the others are scaled numbers)
FIELD_QUANTITY = {"p_star": "force", "omega0": "angular_speed", "stop_omega": "angular_speed"}
_LONG = {
    "stop_time": "stopping time T* (inf: not stopped by t_end; NaN: the run failed)",
    "failure": "failure message ('' on success)",
    "wall_time": "wall time of the point",
    "stick_phases": "stick phases of the exact inclusion's run (NaN: regularised sign)",
    "stop_time_error": "error bar of T* (stopping_time_estimate)",
    "near_jump": "the point sits at a jump of T* (its companion runs differ)",
    "code": "result code: 1 stopped, 0 not stopped by t_end, negative a failure",
}


def versions() -> dict[str, str]:
    """The versions of the packages that made the numbers."""
    import importlib.metadata as md

    out = {}
    for name in (
        "brake-mol",
        "numpy",
        "scipy",
        "scikit-sundae",
        "numba",
        "xarray",
        "dask",
        "distributed",
        "h5netcdf",
    ):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            pass
    return out


def sweep_units(res) -> Any:
    """The unit system of a sweep's scene (SI when its stored scene is physical)."""
    from brake_mol.solution.units import SCALED, units_of

    toml = res.meta.get("scene_toml") or ""
    if "[physical]" not in toml:
        return SCALED
    from brake_mol.scene.scene import Scene

    return units_of(Scene.from_toml_text(toml))


def sweep_in_units(res) -> dict[str, Any]:
    """:meth:`SweepResult.in_units <brake_mol.SweepResult.in_units>`."""
    u = sweep_units(res)
    out = {
        "axes": {n: u.convert(FIELD_QUANTITY.get(n, "none"), v) for n, v in res.axes.items()},
        "stop_times": u.convert("time", res.stop_times),
        "units": {"stop_time": u.unit("time")}
        | {n: u.unit(FIELD_QUANTITY.get(n, "count")) for n in res.axes},
    }
    if res.stop_time_errors is not None:
        out["stop_time_errors"] = np.asarray(res.stop_time_errors) * (
            u.scales.factor("time")[0] if u.si else 1.0
        )
    return out


def sweep_to_xarray(res) -> Any:
    """:meth:`SweepResult.to_xarray <brake_mol.SweepResult.to_xarray>`: CF-1.8, units in
    UDUNITS form ("1" for a scaled scene, SI for a physical one)."""
    xr = need_extra("SweepResult.to_xarray", "xarray")
    system = sweep_units(res)  # a physical scene: SI values and units
    dims = list(res.axes)

    coords = {
        n: (
            n,
            system.convert(FIELD_QUANTITY.get(n, "none"), np.asarray(v, dtype=float)),
            {
                "long_name": system.long_name(FIELD_QUANTITY.get(n, "count"), f"scene field {n}"),
                "units": system.unit(FIELD_QUANTITY.get(n, "count")),
            },
        )
        for n, v in res.axes.items()
    }
    shape = res.shape
    data = {
        "stop_time": np.asarray(res.stop_times, float).reshape(shape),
        "failure": np.asarray(res.failures, dtype=object).astype(str).reshape(shape),
        "wall_time": np.asarray(res.wall_times, float).reshape(shape),
        "stick_phases": (
            np.asarray(res.stick_phases, float).reshape(shape)
            if res.stick_phases is not None
            else np.full(shape, np.nan)
        ),
        "code": np.asarray(res.codes, dtype=np.int32).reshape(shape),  # CF-1.8: no int64
    }
    if res.stop_time_errors is not None:
        data["stop_time_error"] = np.asarray(res.stop_time_errors, float).reshape(shape)
        data["near_jump"] = np.asarray(res.near_jump, bool).reshape(shape)

    def attrs_of(k: str) -> dict:
        q = _QUANTITY[k]
        if q == "wall":
            return {"units": "s", "long_name": _LONG[k]}
        out = {"long_name": system.long_name(q, _LONG[k])}
        if q != "none":
            out["units"] = system.unit(q)
        return out

    for k in ("stop_time", "stop_time_error"):
        if k in data:
            data[k] = system.convert("time", data[k])
    ds = xr.Dataset({k: (dims, v, attrs_of(k)) for k, v in data.items()}, coords=coords)
    for name in ds.variables:
        if ds[name].dtype.kind == "f":
            ds[name].encoding["_FillValue"] = None  # CF: none on coordinates; NaN is data here
    m = res.meta
    from brake_mol._version import __version__
    from brake_mol.solution.encoding import REFERENCE, utc_now

    ds.attrs = {
        "title": "brake_mol stopping-time sweep",
        "Conventions": "CF-1.8",
        "history": f"{utc_now()} brake_mol {__version__}: sweep over {res.param}",
        "source": f"brake_mol {__version__}, method {m.get('method', '')}",
        "references": REFERENCE,
        "units_system": system.name,
        "brake_mol_format": FORMAT,
        "param": res.param,
        "method": str(m.get("method", "")),
        "options": json.dumps(
            {k: repr(v) for k, v in (m.get("options") or {}).items()}, sort_keys=True
        ),
        "engine": str(m.get("engine", "local")),
        "error_bars": int(res.stop_time_errors is not None),
        "scene_toml": m.get("scene_toml") or "",
        "fingerprint": m.get("fingerprint") or "",
        "description": json.dumps(m.get("description")) if m.get("description") else "",
        "versions": json.dumps(versions(), sort_keys=True),
    }
    return ds


def sweep_to_netcdf(res, path: str | Path) -> Path:
    """Write ``res.to_xarray()`` to ``path`` (NetCDF-4 through h5netcdf), atomically: a
    temporary file beside it, then ``os.replace``."""
    from brake_mol.paths import check_writable

    need_extra("SweepResult.to_netcdf", "h5netcdf")
    path = Path(path)
    check_writable("to_netcdf:", path)
    ds = sweep_to_xarray(res)
    from brake_mol.paths import replace_atomically

    replace_atomically(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"))
    return path
