"""TOML input and output of a :class:`~brake_mol.scene.Scene`.

A scene file lists any fields (the rest take their defaults); ``example = N`` starts from
``Scene.paper_example(N)``. Scalars are written as ``name = value``; a field given by points
(``p_star``, ``omega_prescribed``) as a table of two arrays, ``[p_star]`` with ``t`` and ``p``,
``[omega_prescribed]`` with ``t`` and ``omega``. ``omega_prescribed = None`` (a free wheel)
is written by leaving the key out, since TOML has no null. The field list and kinds come from
:data:`~brake_mol.scene_fields.FIELDS`.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import SceneError
from .piecewise import PiecewiseLinear, PrescribedSpeed
from .scene_fields import FIELDS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

if TYPE_CHECKING:  # pragma: no cover
    from .scene import Scene

__all__ = ["scene_to_toml", "scene_from_toml", "scene_from_dict", "toml_value"]

#: The points class of each field kind that takes points (its ``value_name`` is the table key).
_POINTS: dict[str, type[PiecewiseLinear]] = {"force": PiecewiseLinear, "speed": PrescribedSpeed}


def scene_to_toml(scene: "Scene") -> str:
    """The scene as TOML text; :func:`scene_from_toml` reads it back to an equal Scene."""
    lines = ["# brake_mol scene (scaled units, L = 1); see README for each field"]
    tables: list[tuple[str, PiecewiseLinear]] = []
    for f in FIELDS:
        value = getattr(scene, f.name)
        if f.kind == "law":
            if value is not None:
                raise SceneError(f"{f.name}: a user friction law is Python code and cannot be "
                                 "written to TOML")
            continue
        if f.kind == "speed" and value is None:
            continue  # a free wheel: TOML has no null, a missing key reads back as None
        if f.kind in _POINTS and not isinstance(value, (int, float)):
            if not isinstance(value, PiecewiseLinear):
                raise SceneError(f"{f.name}: a Python function cannot be written to TOML; "
                                 "use a number or PiecewiseLinear points")
            tables.append((f.name, value))
            continue
        lines.append(f"{f.name} = {toml_value(value)}")
    for name, pts in tables:
        lines.append("")
        lines.append(f"[{name}]")
        lines.append("t = [" + ", ".join(toml_value(float(x)) for x in pts.t) + "]")
        lines.append(f"{pts.value_name} = [" + ", ".join(toml_value(float(x)) for x in pts.values)
                     + "]")
    return "\n".join(lines) + "\n"


def scene_from_toml(cls: "type[Scene]", source: str | Path) -> "Scene":
    """Read a scene of class ``cls`` from a TOML file (path) or TOML text.

    Missing fields take the defaults; an optional ``example = N`` key starts from
    ``cls.paper_example(N)``. ``p_star`` is a number or a table with arrays ``t`` and ``p``;
    ``omega_prescribed`` a number or a table with arrays ``t`` and ``omega`` (missing: None).
    """
    path = None
    if isinstance(source, Path) or (isinstance(source, str) and "\n" not in source
                                     and "=" not in source):
        path = Path(source)
        try:
            text = path.read_text()
        except OSError as exc:
            raise SceneError(f"{path}: cannot read scene file ({exc.strerror})") from None
    else:
        text = str(source)
    where = str(path) if path is not None else "scene TOML"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{where}: malformed TOML: {exc}") from None
    return scene_from_dict(cls, data, where=where)


def scene_from_dict(cls: "type[Scene]", data: dict, where: str = "scene") -> "Scene":
    """A scene of class ``cls`` from a mapping of field names (as read from TOML)."""
    data = dict(data)
    base = cls()
    if "example" in data:
        base = cls.paper_example(data.pop("example"))
    names = {f.name for f in FIELDS if f.in_toml}
    unknown = sorted(set(data) - names)
    if unknown:
        raise SceneError(f"{where}: unknown field(s) {', '.join(unknown)}")
    for f in FIELDS:
        if f.kind in _POINTS and isinstance(data.get(f.name), dict):
            points = _POINTS[f.kind]
            tab = data[f.name]
            if set(tab) != {"t", points.value_name}:
                raise SceneError(f"{where}: [{f.name}] table needs exactly the arrays t and "
                                 f"{points.value_name}, got {', '.join(sorted(tab)) or 'none'}")
            try:
                data[f.name] = points(tab["t"], tab[points.value_name])
            except SceneError as exc:
                raise SceneError(f"{where}: {exc}") from None
    try:
        return base.replace(**data)
    except SceneError as exc:
        raise SceneError(f"{where}: {exc}") from None


def toml_value(v: Any) -> str:
    """One scalar (bool, int, float, str) as TOML text; floats round-trip exactly."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if math.isnan(v):
            return "nan"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise SceneError(f"cannot write {v!r} to TOML")
