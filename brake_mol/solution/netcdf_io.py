"""A :class:`~brake_mol.solution.result.Solution` as an xarray Dataset or a NetCDF file (and,
in :mod:`.csv_io`, a CSV file).

* :func:`solution_to_xarray` / :func:`solution_from_xarray`: every array of a Solution on
  named dimensions, everything else in the attributes (layout below). Needs the optional
  extra ``pip install 'brake-mol[dask]'`` (xarray); imported only when called.
* :func:`solution_to_netcdf` / :func:`load_solution`: that Dataset in a NetCDF-4 (HDF5) file
  written with h5netcdf, atomically (a temporary file, then ``os.replace``). It reads back
  to a Solution equal in every array bit for bit, with an equal scene, status, stop time,
  statistics, options, warnings and summary.
* :func:`solution_to_csv` (:meth:`Solution.to_csv`): the time series as CSV, column names
  first, then ``#`` metadata lines (units, method, status, stop time, the scene as TOML);
  :func:`load_solution` reads it back without the beam fields and the wheel outputs. No
  optional package needed.

Dataset layout (format 1)
-------------------------
Dimensions and their coordinates:

``t``
    The saved times; on it ``omega``, ``tip_displacement``, ``tip_temperature``, ``wear``,
    ``pressure``, ``frictional_power``, ``slip``, ``friction_force`` and the energy rows
    ``energy_kinetic``, ``energy_strain``, ``energy_viscous_work``, ``energy_friction_work``
    (and ``energy_drive_work`` for a prescribed speed) when the run computed them.
``x``, ``field_t``
    Beam nodes (tip x = 0 to clamp x = 1) and the times of the field snapshots; on
    (``field_t``, ``x``) the beam fields ``displacement`` u(x, t) and ``temperature`` θ(x, t)
    when they were saved.
``phase``
    The phases of the exact stick–slip inclusion (``friction="switching"``):
    ``phase_start``, ``phase_end``, ``phase_mode`` (``"slip+"``, ``"slip-"``, ``"stick"``);
    absent for the regularised sign and the paper's scheme (``friction_modes`` None). The
    stick force is ``friction_force`` in the stick phases.
``wheel_t``, ``wheel_snapshot_t``, ``wheel_r``, ``wheel_phi``, ``wheel_x``
    The wheel outputs (:class:`~brake_mol.wheel.result.WheelResult`, ``scene.wheel_model``
    "lumped" or "field") on their own times: ``wheel_contact_temperature``,
    ``wheel_max_temperature``, ``wheel_min_temperature``, ``wheel_heat``, ``wheel_heat_in``,
    ``wheel_heat_lost`` and ``wheel_angles`` on ``wheel_t``; the face snapshots
    ``wheel_snapshots`` on (``wheel_snapshot_t``, ``wheel_r``, ``wheel_phi``, material
    frame); the mesh's rings, sectors and layers as the coordinates ``wheel_r``,
    ``wheel_phi``, ``wheel_x``. Absent without a wheel model. (The Solution's properties
    ``wheel_contact_temperature`` etc. interpolate these onto ``t``; the file keeps the
    wheel's own times.)

Every variable has ``long_name`` and (but a string) ``units`` in UDUNITS form
(:mod:`brake_mol.solution.units`): "1" for a scaled scene, whose long names say which
scaled variable; SI (s, rad s-1, m, K, N, W, J) for a physical scene, whose file holds SI
values (read back to the scaled Solution). CF-1.8 (``Conventions``, ``history``, ``source``,
``references``; no ``_FillValue`` on any float). Dataset attributes: ``title``,
``units_system`` ("scaled" or "SI"), ``brake_mol_format`` (:data:`FORMAT`),
``brake_mol_version``, ``method``, ``status``,
``message``, ``stop_time`` (NaN: the wheel did not stop), ``scene_toml`` (the scene as
:meth:`Scene.to_toml` writes it), ``options``, ``stats`` and ``warnings`` (JSON), and with a
wheel ``wheel_model``, ``wheel_stats`` (JSON) and ``wheel_mesh_mass``. JSON keeps ints,
floats (bit for bit), strings and booleans; a tuple is written as ``{"__tuple__": [...]}``
and an array as ``{"__ndarray__": [...], "dtype": ...}`` so that they come back as they were.

A scene holding Python code (a function ``p_star`` or a ``friction_law``) has no TOML form:
:func:`solution_to_netcdf` refuses it (the file could not be read back);
:func:`solution_to_xarray` keeps the arrays and says in the attribute ``scene_not_stored``
why the scene is missing; :func:`solution_from_xarray` then needs the scene as an argument.
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING, Any

import numpy as np

from brake_mol.errors import BrakeMolError, SceneError
from brake_mol.solution.encoding import (
    FORMAT,
    REFERENCE,
    WHEEL_RESULT_SERIES,
    dumps,
    loads,
    netcdf_engine,
    scene_from,
    scene_toml,
    utc_now,
    version,
    xarray_module,
)
from brake_mol.solution.schema import SERIES, VARIABLES, column

if TYPE_CHECKING:  # pragma: no cover
    import xarray

    from brake_mol.scene.scene import Scene
    from brake_mol.solution.result import Solution

__all__ = ["solution_to_xarray", "dataset_parts", "solution_to_netcdf"]


def solution_to_xarray(sol: Solution, *, what: str = "Solution.to_xarray") -> xarray.Dataset:
    """The Solution as an :class:`xarray.Dataset` (layout: the module docstring).

    Parameters
    ----------
    sol : Solution
    what : str
        The name used in error messages.

    Returns
    -------
    xarray.Dataset
        Float variables carry the encoding ``_FillValue = None``, so a NetCDF file written
        from it keeps NaN as data and every value bit for bit.

    Raises
    ------
    ImportError
        Without xarray (the optional extra ``pip install 'brake-mol[dask]'``).

    Notes
    -----
    A scene holding Python code (a function ``p_star``, a ``friction_law``) has no TOML
    form: the Dataset then holds no ``scene_toml`` but ``scene_not_stored`` (why), and
    :func:`solution_from_xarray` needs the scene as an argument.
    """
    xr = xarray_module(what)
    data: dict[str, tuple] = {}
    coords: dict[str, tuple] = {"t": ("t", _f(sol.t)), "x": ("x", _f(sol.x))}
    for name in SERIES[1:]:
        value = sol.series.get(name)
        if value is not None:
            data[name] = ("t", _f(value))
    for key, value in sol.energy.items():
        data[f"energy_{key}"] = ("t", _f(value))
    if sol.field_t is not None:
        coords["field_t"] = ("field_t", _f(sol.field_t))
    for name in ("displacement", "temperature"):
        value = getattr(sol, name)
        if value is not None:
            data[name] = (("field_t", "x"), _f(value))
    if sol.friction_modes is not None:
        modes = list(sol.friction_modes)
        data["phase_start"] = ("phase", np.array([float(m[0]) for m in modes], dtype=float))
        data["phase_end"] = ("phase", np.array([float(m[1]) for m in modes], dtype=float))
        data["phase_mode"] = ("phase", np.array([str(m[2]) for m in modes], dtype=object))
    from brake_mol.solution.units import units_of

    system = units_of(sol.scene)  # SI for a physical scene (read back to scaled on load)
    toml, why = scene_toml(sol)
    attrs: dict[str, Any] = {
        "title": "brake_mol Solution",
        "brake_mol_format": FORMAT,
        "brake_mol_version": version(),
        "method": str(sol.method),
        "status": str(sol.status),
        "message": str(sol.message),
        "model": str(sol.model),
        "model_reason": str(sol.model_reason),
        "stop_time": float("nan")
        if sol.stop_time is None
        else float(system.convert("time", sol.stop_time)),
        "options": dumps(sol.options, f"{what}: options"),
        "stats": dumps(sol.stats, f"{what}: stats"),
        "warnings": dumps(list(sol.warnings), f"{what}: warnings"),
        "units_system": system.name,
        "Conventions": "CF-1.8",
        "history": f"{utc_now()} brake_mol {version()}: simulate(scene, {sol.method!r}) ({sol.status})",
        "source": f"brake_mol {version()}, method {sol.method}",
        "references": REFERENCE,
    }
    if toml is not None:
        attrs["scene_toml"] = toml
    else:
        attrs["scene_not_stored"] = why
    if sol.wheel is not None:
        _wheel_to(sol.wheel, data, coords, attrs, what)
    if system.si:  # SI values (before the Dataset: its index coordinates are read-only)
        data = {k: _converted(system, k, v) for k, v in data.items()}
        coords = {k: _converted(system, k, v) for k, v in coords.items()}
    ds = xr.Dataset({k: v for k, v in data.items()}, coords=coords, attrs=attrs)
    for name, var in ds.variables.items():
        quantity, long_name = VARIABLES.get(name, ("none", name))
        unit = system.unit(quantity)
        var.attrs.update(long_name=system.long_name(quantity, long_name))
        if unit:
            var.attrs["units"] = unit
        if var.dtype.kind == "f":
            var.encoding["_FillValue"] = None
    return ds


def _converted(system: Any, name: str, entry: Any) -> Any:
    """A ``data``/``coords`` entry (an array or (dims, array, ...)) with its floats in SI."""
    q = VARIABLES.get(name, ("none", ""))[0]
    if isinstance(entry, tuple):
        arr = np.asarray(entry[1])
        if arr.dtype.kind != "f":
            return entry
        return (entry[0], system.convert(q, arr), *entry[2:])
    arr = np.asarray(entry)
    return system.convert(q, arr) if arr.dtype.kind == "f" else entry


def _to_scaled(ds: Any, sc: Any) -> Any:
    """A physical scene's SI Dataset back in the model's scaled variables."""
    from brake_mol.solution.units import units_of

    system = units_of(sc, "SI")
    ds = ds.copy()
    for name in list(ds.variables):
        var = ds.variables[name]
        if var.dtype.kind != "f":
            continue
        new = system.to_scaled(VARIABLES.get(name, ("none", ""))[0], var.values)
        if name in ds.dims:
            ds = ds.assign_coords({name: (name, new, dict(var.attrs))})
        else:
            ds[name].values = new
    st = float(ds.attrs["stop_time"])
    ds.attrs["stop_time"] = st if st != st else float(system.to_scaled("time", st))
    return ds


def _f(a: Any) -> np.ndarray:
    return np.asarray(a, dtype=float)


def _wheel_to(W: Any, data: dict, coords: dict, attrs: dict, what: str) -> None:
    """The WheelResult's arrays on the wheel dimensions, its model and stats as attributes."""
    n = np.size(W.t)
    coords["wheel_t"] = ("wheel_t", _f(W.t))
    for name in WHEEL_RESULT_SERIES:
        value = getattr(W, name)
        if value is None or (name == "angles" and np.size(value) == 0):
            continue  # absent: None, or the lumped model's empty angles (the defaults)
        if np.shape(value) != (n,):
            raise BrakeMolError(
                f"{what}: wheel.{name} has shape {np.shape(value)}, not the {n} times of wheel.t"
            )
        data[f"wheel_{name}"] = ("wheel_t", _f(value))
    coords["wheel_snapshot_t"] = ("wheel_snapshot_t", _f(W.snapshot_t))
    if W.mesh is not None:
        coords.update(
            wheel_r=("wheel_r", _f(W.mesh.r)),
            wheel_phi=("wheel_phi", _f(W.mesh.phi)),
            wheel_x=("wheel_x", _f(W.mesh.x)),
        )
        attrs["wheel_mesh_mass"] = str(W.mesh.mass)
    if len(W.snapshots):
        snaps = np.stack([_f(s) for s in W.snapshots])
        if snaps.ndim != 3 or snaps.shape[0] != np.size(W.snapshot_t):
            raise BrakeMolError(
                f"{what}: wheel.snapshots: {snaps.shape[0]} snapshots of shape "
                f"{snaps.shape[1:]} for {np.size(W.snapshot_t)} snapshot times"
            )
        data["wheel_snapshots"] = (("wheel_snapshot_t", "wheel_r", "wheel_phi"), snaps)
    attrs["wheel_model"] = str(W.model)
    attrs["wheel_stats"] = dumps(W.stats, f"{what}: wheel.stats")


def dataset_parts(
    ds: xarray.Dataset, scene: Scene | None = None, *, where: str = "solution_from_xarray(ds)"
) -> dict[str, Any]:
    """The Solution a Dataset of :func:`solution_to_xarray` holds, as the keyword arguments of
    its constructor (:func:`brake_mol.solution.load.solution_from_xarray` makes it).

    Parameters
    ----------
    ds : xarray.Dataset
    scene : Scene, optional
        Needed only when the Dataset holds no scene (a scene with Python code); when both are
        there they must be equal.
    where : str
        Names the source in error messages (a file path when loaded from a file).

    Returns
    -------
    dict
        For the dataclass constructor, like a solver's; its ``__post_init__`` finds the
        status, message and energy warnings stored and leaves them as they were.

    Raises
    ------
    BrakeMolError
        Not a brake_mol Solution Dataset, or one of a newer format.
    SceneError
        The stored scene does not read, or none is stored and none was given.
    """
    attrs = ds.attrs
    fmt = attrs.get("brake_mol_format")
    if fmt is None or "t" not in ds.variables:
        raise BrakeMolError(
            f"{where}: not a brake_mol Solution (no brake_mol_format attribute "
            "or no t); write one with Solution.to_netcdf / to_xarray"
        )
    if int(fmt) > FORMAT:
        raise BrakeMolError(
            f"{where}: written by brake_mol {attrs.get('brake_mol_version', '?')}"
            f" in format {int(fmt)}; this brake_mol ({version()}) reads format "
            f"{FORMAT} and older: upgrade brake_mol"
        )
    sc = scene_from(attrs.get("scene_toml"), attrs.get("scene_not_stored"), scene, where)
    if attrs.get("units_system") == "SI":
        ds = _to_scaled(ds, sc)
        attrs = ds.attrs

    def arr(name: str) -> np.ndarray | None:
        return np.array(ds[name].values, dtype=float) if name in ds.variables else None

    series = {name: arr(name) for name in SERIES}
    missing = [
        n for n in SERIES if series[n] is None and column(n).since == 1 and n != "friction_force"
    ]
    if missing:
        raise BrakeMolError(f"{where}: lacks the series {', '.join(missing)}")
    energy = {
        str(name)[len("energy_") :]: arr(str(name))
        for name in ds.data_vars
        if str(name).startswith("energy_")
    }
    modes = None
    if "phase_mode" in ds.variables:
        modes = [
            (float(a), float(b), str(m))
            for a, b, m in zip(
                ds["phase_start"].values, ds["phase_end"].values, ds["phase_mode"].values
            )
        ]
    stop = float(attrs["stop_time"])
    return dict(
        scene=sc,
        method=str(attrs["method"]),
        series=series,
        x=arr("x"),
        displacement=arr("displacement"),
        temperature=arr("temperature"),
        field_t=arr("field_t"),
        energy=energy,
        stop_time=None if math.isnan(stop) else stop,
        stats=loads(attrs["stats"], f"{where}: stats"),
        options=loads(attrs["options"], f"{where}: options"),
        status=str(attrs["status"]),
        message=str(attrs["message"]),
        model=str(attrs.get("model", "full")),  # files before issue 38: the full beam
        model_reason=str(attrs.get("model_reason", "")),
        wheel=_wheel_from(ds, where) if "wheel_model" in attrs else None,
        friction_modes=modes,
        warnings=list(loads(attrs["warnings"], f"{where}: warnings")),
    )


def _wheel_from(ds: xarray.Dataset, where: str) -> Any:
    from brake_mol.wheel.mesh import WheelMesh
    from brake_mol.wheel.result import WheelResult

    def arr(name: str) -> np.ndarray:
        return np.array(ds[name].values, dtype=float)

    kw: dict[str, Any] = {
        name: arr(f"wheel_{name}")
        for name in WHEEL_RESULT_SERIES
        if f"wheel_{name}" in ds.variables
    }
    kw["snapshot_t"] = arr("wheel_snapshot_t")
    kw["snapshots"] = list(arr("wheel_snapshots")) if "wheel_snapshots" in ds.variables else []
    if "wheel_mesh_mass" in ds.attrs:
        kw["mesh"] = WheelMesh(
            r=arr("wheel_r"),
            phi=arr("wheel_phi"),
            x=arr("wheel_x"),
            mass=str(ds.attrs["wheel_mesh_mass"]),
        )
    return WheelResult(
        t=arr("wheel_t"),
        model=str(ds.attrs["wheel_model"]),
        stats=loads(ds.attrs["wheel_stats"], f"{where}: wheel_stats"),
        **kw,
    )


def solution_to_netcdf(sol: Solution, path: str | os.PathLike) -> None:
    """Write the Solution to a NetCDF-4 file (h5netcdf) that :func:`load_solution` reads back
    to an equal Solution (every array bit for bit).

    The path is checked first (:func:`brake_mol.paths.check_writable`, nothing created when
    refused); the file is written next to it under a temporary name and moved into place
    with ``os.replace``, so a kill leaves the old file or the new one, never half of one.
    The beam fields and the wheel snapshots are stored with gzip (level 1, shuffle) —
    lossless.

    Raises
    ------
    SceneError
        The scene holds Python code (a function ``p_star`` or a ``friction_law``): it has no
        TOML form, so the file could not be read back; the message names the field.
    ImportError
        Without xarray, h5netcdf or h5py (the optional extra ``pip install 'brake-mol[dask]'``).
    """
    what = "Solution.to_netcdf"
    xarray_module(what)
    netcdf_engine(what)
    from brake_mol.paths import check_writable

    toml, why = scene_toml(sol)
    if toml is None:
        raise SceneError(
            f"{what}: the scene cannot be stored: {why} (the file must hold the "
            "scene to be read back; to_csv and to_xarray keep the series "
            "without it)"
        )
    check_writable(f"{what}:", path)
    ds = solution_to_xarray(sol, what=what)
    encoding = {}
    for name, var in ds.variables.items():
        enc: dict[str, Any] = {}
        if var.dtype.kind == "f":
            enc["_FillValue"] = None
        if var.ndim >= 2 and var.size > 0:
            enc.update(compression="gzip", compression_opts=1, shuffle=True)
        encoding[name] = enc
    from brake_mol.paths import replace_atomically

    replace_atomically(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf", encoding=encoding))
