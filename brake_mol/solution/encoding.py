"""What the Solution files share: the format number, the file signatures, the JSON of the
attributes (tuples and arrays tagged so they come back as they were), the scene as TOML, and
the optional extra the NetCDF files need. Layouts: :mod:`.netcdf_io`, :mod:`.csv_io`."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import numpy as np

from brake_mol.errors import BrakeMolError, SceneError

if TYPE_CHECKING:  # pragma: no cover
    from brake_mol.scene.scene import Scene
    from brake_mol.solution.result import Solution

#: The version of the Dataset / NetCDF and CSV layouts (attribute ``brake_mol_format``, CSV
#: line ``# format:``). A reader refuses a newer one. 2: the column ``beam_heat_flux``.
FORMAT = 2
HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
CSV_MAGIC = "# brake_mol solution"

#: WheelResult arrays on its own times ``t`` (dimension ``wheel_t``).
WHEEL_RESULT_SERIES = (
    "contact_temperature",
    "max_temperature",
    "min_temperature",
    "heat",
    "heat_in",
    "heat_lost",
    "angles",
)
#: Every WheelResult field and where it goes (a test keeps this equal to the dataclass).
WHEEL_FIELDS = ("t",) + WHEEL_RESULT_SERIES + ("snapshot_t", "snapshots", "model", "stats", "mesh")


def xarray_module(what: str):
    """xarray, or one line saying how to get it (:func:`brake_mol.extras.need_extra`)."""
    from brake_mol.extras import need_extra

    return need_extra(what, "xarray")


def netcdf_engine(what: str) -> None:
    """h5netcdf and the h5py it writes through, or one line saying how to get them."""
    from brake_mol.extras import need_extra

    need_extra(what, "h5netcdf")
    need_extra(what, "h5py")


# ---------------------------------------------------------------------------- JSON attributes
def plain(v: Any, where: str) -> Any:
    """``v`` as JSON-able Python, tuples and arrays tagged so they come back as they were."""
    if isinstance(v, (bool, str)) or v is None:
        return v
    if isinstance(v, (int, float)):
        return v
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, tuple):
        return {"__tuple__": [plain(x, where) for x in v]}
    if isinstance(v, list):
        return [plain(x, where) for x in v]
    if isinstance(v, np.ndarray):
        return {"__ndarray__": v.tolist(), "dtype": v.dtype.str}
    if isinstance(v, dict):
        return {str(k): plain(x, where) for k, x in v.items()}
    from brake_mol.wheel.mesh import WheelMesh

    if isinstance(v, WheelMesh):  # an option's mesh: its rings, sectors, layers and mass
        return {
            "__wheel_mesh__": {
                "r": np.asarray(v.r).tolist(),
                "phi": np.asarray(v.phi).tolist(),
                "x": np.asarray(v.x).tolist(),
                "mass": v.mass,
            }
        }
    raise BrakeMolError(
        f"{where}: cannot store {type(v).__name__} value {v!r} (numbers, "
        "strings, booleans, tuples, lists, dicts and arrays are stored)"
    )


def tagged(obj: dict) -> Any:
    if set(obj) == {"__wheel_mesh__"}:
        from brake_mol.wheel.mesh import WheelMesh

        m = obj["__wheel_mesh__"]
        return WheelMesh(
            r=np.array(m["r"], dtype=float),
            phi=np.array(m["phi"], dtype=float),
            x=np.array(m["x"], dtype=float),
            mass=str(m["mass"]),
        )
    if set(obj) == {"__tuple__"}:
        return tuple(obj["__tuple__"])
    if set(obj) == {"__ndarray__", "dtype"}:
        return np.array(obj["__ndarray__"], dtype=np.dtype(obj["dtype"]))
    return obj


def dumps(v: Any, where: str) -> str:
    return json.dumps(plain(v, where), ensure_ascii=False)


def loads(text: str, where: str) -> Any:
    try:
        return json.loads(text, object_hook=tagged)
    except (TypeError, ValueError) as exc:
        raise BrakeMolError(f"{where}: not the JSON brake_mol writes ({exc})") from None


def version() -> str:
    from brake_mol._version import __version__

    return __version__


def scene_toml(sol: Solution) -> tuple[str | None, str | None]:
    """(TOML text, None), or (None, why not) for a scene holding Python code."""
    try:
        return sol.scene.to_toml(), None
    except SceneError as exc:
        return None, str(exc)


def scene_from(text: str | None, why: str | None, scene: Scene | None, where: str) -> Scene:
    """The stored scene (checked against ``scene`` when both are given)."""
    from brake_mol.scene.scene import Scene

    if text is None:
        if scene is None:
            raise SceneError(f"{where}: holds no scene ({why or 'not stored'}); pass it: scene=...")
        if not isinstance(scene, Scene):
            raise SceneError(f"{where}: scene = {type(scene).__name__}: must be a Scene")
        return scene
    try:
        stored = Scene.from_toml_text(text)
    except SceneError as exc:
        raise SceneError(f"{where}: its scene: {exc}") from None
    if scene is not None and scene != stored:
        raise SceneError(
            f"{where}: the scene given differs from the one stored in it; leave "
            "scene out to use the stored one"
        )
    return stored if scene is None else scene


#: the paper, for the files' ``references`` attribute (CF)
REFERENCE = (
    "Bajkowski, Fernández, Kuttler, Shillor: A thermoviscoelastic beam model for brakes, "
    "European Journal of Applied Mathematics 15 (2004)"
)


def utc_now() -> str:
    """The time now (UTC, ISO 8601) for the files' CF ``history`` attribute."""
    import datetime

    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
