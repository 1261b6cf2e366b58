"""A :class:`~brake_mol.solution.Solution` as an xarray Dataset, a NetCDF file or a CSV file.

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

Every variable has ``units`` and ``long_name`` attributes (:data:`VARIABLES`; the model's
scaled units, beam length L = 1, time in s). Dataset attributes: ``title``,
``units_system``, ``brake_mol_format`` (:data:`FORMAT`), ``brake_mol_version``, ``method``, ``status``,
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

import io
import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import BrakeMolError, SceneError
# the time series of the CSV and of dimension t (t first; energy rows follow as energy_<key>)
from .solution import _SERIES

if TYPE_CHECKING:  # pragma: no cover
    import xarray

    from .scene import Scene
    from .solution import Solution

__all__ = ["solution_to_xarray", "solution_from_xarray", "solution_to_netcdf",
           "solution_to_csv", "load_solution", "VARIABLES", "FORMAT"]

#: The version of the Dataset / NetCDF and CSV layouts (attribute ``brake_mol_format``, CSV
#: line ``# format:``). A reader refuses a newer one.
FORMAT = 1
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
_CSV_MAGIC = "# brake_mol solution"

_TEMP = "scaled temperature"
#: ``units`` and ``long_name`` of every variable a Solution Dataset can hold (the model's
#: scaled units: beam length L = 1, time in s; forces, powers, energies and temperatures are
#: the paper's scaled quantities).
VARIABLES: dict[str, tuple[str, str]] = {
    "t": ("s", "time"),
    "omega": ("rad/s", "wheel angular speed ω (the prescribed ω_p(t) when driven)"),
    "tip_displacement": ("L", "beam tip displacement u(0, t)"),
    "tip_temperature": (_TEMP, "beam tip temperature θ(0, t)"),
    "wear": ("L", "tip wear ξ(t), ξ' = k_we p|s| (2.23)"),
    "pressure": ("scaled force", "contact pressure p = (p* + α∫θ dx − δ_w ξ)₊ (2.6)"),
    "frictional_power": ("scaled power", "frictional power P_f = μ H(p)|s|"),
    "slip": ("L/s", "slip rate s = hω − u_t(0, t)"),
    "friction_force": ("scaled force", "friction force on the beam F: μ H(p) sgn s in slip, "
                                       "the stick force σ in stick (2.21)"),
    "energy_kinetic": ("scaled energy", "beam kinetic energy ½vᵀM_b v"),
    "energy_strain": ("scaled energy", "beam strain energy ½c²uᵀK_b u"),
    "energy_viscous_work": ("scaled energy", "viscous work ∫ d c² vᵀK_b v dt"),
    "energy_friction_work": ("scaled energy", "frictional work ∫ P_f dt"),
    "energy_drive_work": ("scaled energy", "work of the prescribed drive ∫ h F ω dt"),
    "x": ("L", "beam node coordinate, tip (x = 0) to clamp (x = 1)"),
    "field_t": ("s", "times of the beam field snapshots"),
    "displacement": ("L", "beam displacement u(x, t)"),
    "temperature": (_TEMP, "beam temperature θ(x, t)"),
    "phase_start": ("s", "start of a phase of the exact stick–slip inclusion"),
    "phase_end": ("s", "end of a phase of the exact stick–slip inclusion"),
    "phase_mode": ("", "friction mode of the phase: slip+, slip- or stick"),
    "wheel_t": ("s", "times of the wheel outputs"),
    "wheel_contact_temperature": (_TEMP, "wheel temperature under the contact patch "
                                         "(patch average, lab frame)"),
    "wheel_max_temperature": (_TEMP, "peak wheel temperature (the bulk temperature for the "
                                     "lumped model)"),
    "wheel_min_temperature": (_TEMP, "lowest wheel temperature"),
    "wheel_heat": ("scaled temperature L^3", "heat stored in the wheel ∫(θ_w − θ_w0) dV"),
    "wheel_heat_in": ("scaled temperature L^3", "heat that entered the wheel by t"),
    "wheel_heat_lost": ("scaled temperature L^3", "heat lost through the Robin surfaces by t"),
    "wheel_angles": ("rad", "wheel rotation angle (lab angle = material angle − it)"),
    "wheel_snapshot_t": ("s", "times of the wheel face snapshots"),
    "wheel_snapshots": (_TEMP, "wheel temperature on the contact face (material frame)"),
    "wheel_r": ("L", "wheel mesh ring radius"),
    "wheel_phi": ("rad", "wheel mesh sector angle (material frame)"),
    "wheel_x": ("L", "wheel mesh layer position through the thickness (face at 0)"),
}

#: WheelResult arrays on its own times ``t`` (dimension ``wheel_t``).
_WHEEL_SERIES = ("contact_temperature", "max_temperature", "min_temperature", "heat",
                 "heat_in", "heat_lost", "angles")
#: Every WheelResult field and where it goes (a test keeps this equal to the dataclass).
WHEEL_FIELDS = ("t",) + _WHEEL_SERIES + ("snapshot_t", "snapshots", "model", "stats", "mesh")


# ---------------------------------------------------------------------------- optional extra
def _xarray(what: str):
    """xarray, or one line saying how to get it (:func:`brake_mol.engines.need_extra`)."""
    from .engines import need_extra

    return need_extra(what, "xarray")


def _netcdf_engine(what: str) -> None:
    """h5netcdf and the h5py it writes through, or one line saying how to get them."""
    from .engines import need_extra

    need_extra(what, "h5netcdf")
    need_extra(what, "h5py")


# ---------------------------------------------------------------------------- JSON attributes
def _plain(v: Any, where: str) -> Any:
    """``v`` as JSON-able Python, tuples and arrays tagged so they come back as they were."""
    if isinstance(v, (bool, str)) or v is None:
        return v
    if isinstance(v, (int, float)):
        return v
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, tuple):
        return {"__tuple__": [_plain(x, where) for x in v]}
    if isinstance(v, list):
        return [_plain(x, where) for x in v]
    if isinstance(v, np.ndarray):
        return {"__ndarray__": v.tolist(), "dtype": v.dtype.str}
    if isinstance(v, dict):
        return {str(k): _plain(x, where) for k, x in v.items()}
    raise BrakeMolError(f"{where}: cannot store {type(v).__name__} value {v!r} (numbers, "
                        "strings, booleans, tuples, lists, dicts and arrays are stored)")


def _tagged(obj: dict) -> Any:
    if set(obj) == {"__tuple__"}:
        return tuple(obj["__tuple__"])
    if set(obj) == {"__ndarray__", "dtype"}:
        return np.array(obj["__ndarray__"], dtype=np.dtype(obj["dtype"]))
    return obj


def _dumps(v: Any, where: str) -> str:
    return json.dumps(_plain(v, where), ensure_ascii=False)


def _loads(text: str, where: str) -> Any:
    try:
        return json.loads(text, object_hook=_tagged)
    except (TypeError, ValueError) as exc:
        raise BrakeMolError(f"{where}: not the JSON brake_mol writes ({exc})") from None


def _version() -> str:
    from . import __version__

    return __version__


def _scene_toml(sol: "Solution") -> tuple[str | None, str | None]:
    """(TOML text, None), or (None, why not) for a scene holding Python code."""
    try:
        return sol.scene.to_toml(), None
    except SceneError as exc:
        return None, str(exc)


def _scene_from(text: str | None, why: str | None, scene: "Scene | None", where: str) -> "Scene":
    """The stored scene (checked against ``scene`` when both are given)."""
    from .scene import Scene

    if text is None:
        if scene is None:
            raise SceneError(f"{where}: holds no scene ({why or 'not stored'}); pass it: "
                             "scene=...")
        if not isinstance(scene, Scene):
            raise SceneError(f"{where}: scene = {type(scene).__name__}: must be a Scene")
        return scene
    try:
        stored = Scene.from_toml_text(text)
    except SceneError as exc:
        raise SceneError(f"{where}: its scene: {exc}") from None
    if scene is not None and scene != stored:
        raise SceneError(f"{where}: the scene given differs from the one stored in it; leave "
                         "scene out to use the stored one")
    return stored if scene is None else scene


# ---------------------------------------------------------------------------- xarray
def solution_to_xarray(sol: "Solution", *, what: str = "Solution.to_xarray") -> "xarray.Dataset":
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
    xr = _xarray(what)
    data: dict[str, tuple] = {}
    coords: dict[str, tuple] = {"t": ("t", _f(sol.t)), "x": ("x", _f(sol.x))}
    for name in _SERIES[1:]:
        value = getattr(sol, name)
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
    toml, why = _scene_toml(sol)
    attrs: dict[str, Any] = {
        "title": "brake_mol Solution",
        "brake_mol_format": FORMAT,
        "brake_mol_version": _version(),
        "method": str(sol.method),
        "status": str(sol.status),
        "message": str(sol.message),
        "stop_time": float("nan") if sol.stop_time is None else float(sol.stop_time),
        "options": _dumps(sol.options, f"{what}: options"),
        "stats": _dumps(sol.stats, f"{what}: stats"),
        "warnings": _dumps(list(sol.warnings), f"{what}: warnings"),
        "units_system": "scaled units of the model: beam length L = 1, time in s",
    }
    if toml is not None:
        attrs["scene_toml"] = toml
    else:
        attrs["scene_not_stored"] = why
    if sol.wheel is not None:
        _wheel_to(sol.wheel, data, coords, attrs, what)
    ds = xr.Dataset({k: v for k, v in data.items()}, coords=coords, attrs=attrs)
    for name, var in ds.variables.items():
        units, long_name = VARIABLES.get(name, ("", name))
        var.attrs.update(units=units, long_name=long_name)
        if var.dtype.kind == "f":
            var.encoding["_FillValue"] = None
    return ds


def _f(a: Any) -> np.ndarray:
    return np.asarray(a, dtype=float)


def _wheel_to(W: Any, data: dict, coords: dict, attrs: dict, what: str) -> None:
    """The WheelResult's arrays on the wheel dimensions, its model and stats as attributes."""
    n = np.size(W.t)
    coords["wheel_t"] = ("wheel_t", _f(W.t))
    for name in _WHEEL_SERIES:
        value = getattr(W, name)
        if value is None or (name == "angles" and np.size(value) == 0):
            continue  # absent: None, or the lumped model's empty angles (the defaults)
        if np.shape(value) != (n,):
            raise BrakeMolError(f"{what}: wheel.{name} has shape {np.shape(value)}, not the "
                                f"{n} times of wheel.t")
        data[f"wheel_{name}"] = ("wheel_t", _f(value))
    coords["wheel_snapshot_t"] = ("wheel_snapshot_t", _f(W.snapshot_t))
    if W.mesh is not None:
        coords.update(wheel_r=("wheel_r", _f(W.mesh.r)), wheel_phi=("wheel_phi", _f(W.mesh.phi)),
                      wheel_x=("wheel_x", _f(W.mesh.x)))
        attrs["wheel_mesh_mass"] = str(W.mesh.mass)
    if len(W.snapshots):
        snaps = np.stack([_f(s) for s in W.snapshots])
        if snaps.ndim != 3 or snaps.shape[0] != np.size(W.snapshot_t):
            raise BrakeMolError(f"{what}: wheel.snapshots: {snaps.shape[0]} snapshots of shape "
                                f"{snaps.shape[1:]} for {np.size(W.snapshot_t)} snapshot times")
        data["wheel_snapshots"] = (("wheel_snapshot_t", "wheel_r", "wheel_phi"), snaps)
    attrs["wheel_model"] = str(W.model)
    attrs["wheel_stats"] = _dumps(W.stats, f"{what}: wheel.stats")


def solution_from_xarray(ds: "xarray.Dataset", scene: "Scene | None" = None, *,
                         where: str = "solution_from_xarray(ds)") -> "Solution":
    """The Solution a Dataset of :func:`solution_to_xarray` holds.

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
    Solution
        Built through the dataclass constructor, like a solver's; its ``__post_init__`` finds
        the status, message and energy warnings stored and leaves them as they were.

    Raises
    ------
    BrakeMolError
        Not a brake_mol Solution Dataset, or one of a newer format.
    SceneError
        The stored scene does not read, or none is stored and none was given.
    """
    from .solution import Solution

    attrs = ds.attrs
    fmt = attrs.get("brake_mol_format")
    if fmt is None or "t" not in ds.variables:
        raise BrakeMolError(f"{where}: not a brake_mol Solution (no brake_mol_format attribute "
                            "or no t); write one with Solution.to_netcdf / to_xarray")
    if int(fmt) > FORMAT:
        raise BrakeMolError(f"{where}: written by brake_mol {attrs.get('brake_mol_version', '?')}"
                            f" in format {int(fmt)}; this brake_mol ({_version()}) reads format "
                            f"{FORMAT} and older: upgrade brake_mol")
    sc = _scene_from(attrs.get("scene_toml"), attrs.get("scene_not_stored"), scene, where)

    def arr(name: str) -> np.ndarray | None:
        return np.array(ds[name].values, dtype=float) if name in ds.variables else None

    series = {name: arr(name) for name in _SERIES}
    missing = [n for n in _SERIES[:-1] if series[n] is None]
    if missing:
        raise BrakeMolError(f"{where}: lacks the series {', '.join(missing)}")
    energy = {str(name)[len("energy_"):]: arr(str(name)) for name in ds.data_vars
              if str(name).startswith("energy_")}
    modes = None
    if "phase_mode" in ds.variables:
        modes = [(float(a), float(b), str(m)) for a, b, m in
                 zip(ds["phase_start"].values, ds["phase_end"].values, ds["phase_mode"].values)]
    stop = float(attrs["stop_time"])
    return Solution(
        scene=sc, method=str(attrs["method"]), **series, x=arr("x"),
        displacement=arr("displacement"), temperature=arr("temperature"),
        field_t=arr("field_t"), energy=energy, stop_time=None if math.isnan(stop) else stop,
        stats=_loads(attrs["stats"], f"{where}: stats"),
        options=_loads(attrs["options"], f"{where}: options"),
        status=str(attrs["status"]), message=str(attrs["message"]),
        wheel=_wheel_from(ds, where) if "wheel_model" in attrs else None,
        friction_modes=modes, warnings=list(_loads(attrs["warnings"], f"{where}: warnings")))


def _wheel_from(ds: "xarray.Dataset", where: str) -> Any:
    from .wheel.mesh import WheelMesh
    from .wheel.result import WheelResult

    def arr(name: str) -> np.ndarray:
        return np.array(ds[name].values, dtype=float)

    kw: dict[str, Any] = {name: arr(f"wheel_{name}") for name in _WHEEL_SERIES
                          if f"wheel_{name}" in ds.variables}
    kw["snapshot_t"] = arr("wheel_snapshot_t")
    kw["snapshots"] = (list(arr("wheel_snapshots")) if "wheel_snapshots" in ds.variables
                       else [])
    if "wheel_mesh_mass" in ds.attrs:
        kw["mesh"] = WheelMesh(r=arr("wheel_r"), phi=arr("wheel_phi"), x=arr("wheel_x"),
                               mass=str(ds.attrs["wheel_mesh_mass"]))
    return WheelResult(t=arr("wheel_t"), model=str(ds.attrs["wheel_model"]),
                       stats=_loads(ds.attrs["wheel_stats"], f"{where}: wheel_stats"), **kw)


# ---------------------------------------------------------------------------- NetCDF
def solution_to_netcdf(sol: "Solution", path: str | os.PathLike) -> None:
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
    _xarray(what)
    _netcdf_engine(what)
    from .paths import check_writable

    toml, why = _scene_toml(sol)
    if toml is None:
        raise SceneError(f"{what}: the scene cannot be stored: {why} (the file must hold the "
                         "scene to be read back; to_csv and to_xarray keep the series "
                         "without it)")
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
    from .paths import replace_atomically

    replace_atomically(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf",
                                                      encoding=encoding))


def load_solution(path: str | os.PathLike, scene: "Scene | None" = None) -> "Solution":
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
        raise BrakeMolError(f"load_solution: {where}: cannot read ({exc.strerror or exc})") \
            from None
    if head == _HDF5_MAGIC:
        xr = _xarray("load_solution (NetCDF)")
        _netcdf_engine("load_solution (NetCDF)")
        try:
            with xr.open_dataset(p, engine="h5netcdf", decode_times=False,
                                 decode_timedelta=False, mask_and_scale=False) as ds:
                ds = ds.load()
        except (OSError, ValueError) as exc:
            raise BrakeMolError(f"load_solution: {where}: not a readable NetCDF file "
                                f"({' '.join(str(exc).split())})") from None
        return solution_from_xarray(ds, scene, where=f"load_solution: {where}")
    return _solution_from_csv(p, where, scene)


# ---------------------------------------------------------------------------- CSV
def solution_to_csv(sol: "Solution", path: str | os.PathLike | None = None) -> str:
    """The time series as CSV text, written to ``path`` when given (atomically).

    Layout (format 1)::

        t,omega,tip_displacement,…,friction_force,energy_kinetic,…
        # brake_mol solution
        # format: 1
        # brake_mol: 0.1.0
        # units: t=s, omega=rad/s, tip_displacement=L, …
        # method: ida
        # options: {"rtol": 1e-06, …}          (JSON)
        # status: t_end
        # stop_time: none                       (or the float, repr: bit for bit)
        # message: reached t_end = 0.2 without stopping
        # warnings: []                          (JSON)
        # stats: {"steps": 669, …}              (JSON)
        # friction_modes: [[0.0, 0.0031, "slip+"], …]   (JSON; exact inclusion only)
        # scene:                                (the scene's TOML, each line behind "# ")
        # c2 = 100.0
        # …
        0,10,0,…                                (rows: %.17g, bit for bit)

    The column names come first and the metadata after them as ``#`` lines, because
    ``numpy.genfromtxt(names=True)`` takes its names from the first line even when it is a
    comment. Readers::

        numpy.genfromtxt(path, names=True, delimiter=",", comments="#")
        pandas.read_csv(path, comment="#")
        csv.reader(line for line in open(path) if not line.startswith("#"))
        brake_mol.solution_io.load_solution(path)      # a Solution, without fields and wheel

    A scene with Python code (a function ``p_star``, a ``friction_law``) is not written:
    the ``# scene:`` line then says why, and :func:`load_solution` needs ``scene=``.
    """
    series = [c for c in _SERIES if getattr(sol, c) is not None]
    cols = series + [f"energy_{k}" for k in sol.energy]
    data = [getattr(sol, c) for c in series] + list(sol.energy.values())
    units = ", ".join(f"{c}={VARIABLES.get(c, ('', ''))[0]}" for c in cols)
    toml, why = _scene_toml(sol)
    meta = [_CSV_MAGIC[2:], f"format: {FORMAT}", f"brake_mol: {_version()}", f"units: {units}",
            f"method: {sol.method}", f"options: {_dumps(sol.options, 'to_csv: options')}",
            f"status: {sol.status}",
            f"stop_time: {'none' if sol.stop_time is None else repr(float(sol.stop_time))}",
            f"message: {_one_line(sol.message)}",
            f"warnings: {_dumps([_one_line(w) for w in sol.warnings], 'to_csv: warnings')}",
            f"stats: {_dumps(sol.stats, 'to_csv: stats')}"]
    if sol.friction_modes is not None:
        meta.append("friction_modes: " + _dumps([[float(a), float(b), str(m)] for a, b, m in
                                                 sol.friction_modes], "to_csv: friction_modes"))
    if toml is None:
        meta.append(f"scene: not written: {_one_line(why)}")
    else:
        meta.append("scene:")
        meta += toml.rstrip("\n").split("\n")
    buf = io.StringIO()
    buf.write(",".join(cols) + "\n")
    buf.write("".join(("# " + m).rstrip() + "\n" for m in meta))
    np.savetxt(buf, np.column_stack(data), delimiter=",", fmt="%.17g")
    text = buf.getvalue()
    if path is not None:
        from .paths import check_writable, write_text_atomic

        check_writable("to_csv:", path)
        write_text_atomic(path, text)
    return text


def _one_line(text: str) -> str:
    return " ".join(str(text).splitlines())


def _solution_from_csv(p: Path, where: str, scene: "Scene | None") -> "Solution":
    from .solution import Solution

    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        raise BrakeMolError(f"load_solution: {where}: neither a NetCDF file nor UTF-8 text "
                            "(a brake_mol CSV)") from None
    if len(lines) < 2 or lines[1] != _CSV_MAGIC:
        raise BrakeMolError(f"load_solution: {where}: not a brake_mol solution file (a NetCDF "
                            "file of Solution.to_netcdf, or a CSV of Solution.to_csv whose "
                            f"second line is {_CSV_MAGIC!r})")
    cols = [c.strip() for c in lines[0].split(",")]
    meta: dict[str, str] = {}
    toml: list[str] | None = None
    rows = []
    for no, line in enumerate(lines[2:], start=3):
        if line.startswith("#"):
            body = line[2:] if line.startswith("# ") else line[1:]
            if toml is not None:
                toml.append(body)
                continue
            key, _, value = body.partition(":")
            if key == "scene" and not value.strip():
                toml = []
            else:
                meta[key] = value.strip()
            continue
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != len(cols):
            raise BrakeMolError(f"load_solution: {where}: line {no} has {len(cells)} values, "
                                f"the header {len(cols)}")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise BrakeMolError(f"load_solution: {where}: line {no}: not numbers") from None
    fmt = int(meta.get("format", "0") or 0)
    if fmt > FORMAT:
        raise BrakeMolError(f"load_solution: {where}: written by brake_mol "
                            f"{meta.get('brake_mol', '?')} in format {fmt}; this brake_mol "
                            f"({_version()}) reads format {FORMAT} and older: upgrade brake_mol")
    if not rows:
        raise BrakeMolError(f"load_solution: {where}: no rows")
    missing = [c for c in _SERIES[:-1] if c not in cols]
    if missing:
        raise BrakeMolError(f"load_solution: {where}: lacks the columns {', '.join(missing)}")
    A = np.array(rows, dtype=float)
    col = {c: np.ascontiguousarray(A[:, j]) for j, c in enumerate(cols)}
    src = f"load_solution: {where}"
    why = meta.get("scene", "").removeprefix("not written:").strip() or None
    sc = _scene_from("\n".join(toml) + "\n" if toml is not None else None, why, scene, src)
    stop = meta.get("stop_time", "none")
    modes = meta.get("friction_modes")
    return Solution(
        scene=sc, method=meta.get("method", ""),
        **{c: col.get(c) for c in _SERIES},
        x=np.arange(sc.n_elements + 1) / sc.n_elements,
        energy={c[len("energy_"):]: v for c, v in col.items() if c.startswith("energy_")},
        stop_time=None if stop == "none" else float(stop),
        stats=_loads(meta.get("stats", "{}"), f"{src}: stats"),
        options=_loads(meta.get("options", "{}"), f"{src}: options"),
        status=meta.get("status", ""), message=meta.get("message", ""),
        friction_modes=None if modes is None else
        [(float(a), float(b), str(m)) for a, b, m in _loads(modes, f"{src}: friction_modes")],
        warnings=list(_loads(meta.get("warnings", "[]"), f"{src}: warnings")))
