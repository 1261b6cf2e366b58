"""TOML input and output of a :class:`~brake_mol.scene.scene.Scene`.

A scene file lists any fields (the rest take their defaults); ``example = N`` starts from
``Scene.paper_example(N)``. :func:`scene_from_toml` reads a file (its argument is always a
path), :func:`scene_from_toml_text` parses text. Scalars are written as ``name = value``; a field given by points
(``p_star``, ``omega_prescribed``) as a table of two arrays, ``[p_star]`` with ``t`` and ``p``,
``[omega_prescribed]`` with ``t`` and ``omega``. ``omega_prescribed = None`` (a free wheel)
is written by leaving the key out, since TOML has no null. The field list and kinds come from
:data:`~brake_mol.scene.fields.FIELDS`.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from brake_mol.errors import SceneError
from brake_mol.scene.fields import FIELDS, show, unknown_field_message
from brake_mol.scene.piecewise import DeviceTemperature, PiecewiseLinear, PrescribedSpeed

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

if TYPE_CHECKING:  # pragma: no cover
    from brake_mol.scene.scene import Scene

__all__ = [
    "scene_to_toml",
    "scene_from_toml",
    "scene_from_toml_text",
    "scene_from_dict",
    "toml_value",
]

#: The points class of each field kind that takes points (its ``value_name`` is the table key).
_POINTS: dict[str, type[PiecewiseLinear]] = {
    "force": PiecewiseLinear,
    "speed": PrescribedSpeed,
    "temperature": DeviceTemperature,
}


def scene_to_toml(scene: Scene) -> str:
    """The scene as TOML text; :func:`scene_from_toml_text` reads it back to an equal
    Scene (and :func:`scene_from_toml` from a file)."""
    from brake_mol.scene.physical import DERIVED

    phys = scene.physical
    lines = [
        "# brake_mol scene (scaled units, L = 1); every field, its range and meaning: "
        "docs/reference/scene-fields.md, or brake-mol scene new"
        if phys is None
        else "# brake_mol scene: a brake in SI units ([physical]); the scaled fields it "
        "derives are left out"
    ]
    tables: list[tuple[str, PiecewiseLinear]] = []
    for f in FIELDS:
        value = getattr(scene, f.name)
        if f.kind == "physical" or (phys is not None and f.name in DERIVED):
            continue
        if f.kind == "law":
            if value is not None:
                raise SceneError(
                    f"{f.name}: a user friction law is Python code and cannot be written to TOML"
                )
            continue
        if f.kind in ("speed", "exchange") and value is None:
            continue  # a free wheel: TOML has no null, a missing key reads back as None
        if f.kind in _POINTS and not isinstance(value, (int, float)):
            if not isinstance(value, PiecewiseLinear):
                raise SceneError(
                    f"{f.name}: a Python function cannot be written to TOML; "
                    "use a number or PiecewiseLinear points"
                )
            tables.append((f.name, value))
            continue
        lines.append(f"{f.name} = {toml_value(value)}")
    for name, pts in tables:
        lines.append("")
        lines.append(f"[{name}]")
        lines.append("t = [" + ", ".join(toml_value(float(x)) for x in pts.t) + "]")
        lines.append(
            f"{pts.value_name} = [" + ", ".join(toml_value(float(x)) for x in pts.values) + "]"
        )
    if phys is not None:
        table = phys.to_toml_table()
        force = table.pop("force") if isinstance(table.get("force"), dict) else None
        lines += ["", "[physical]  # SI units"]
        lines += [
            f"{k} = {toml_value(v if isinstance(v, str) else float(v))}" for k, v in table.items()
        ]
        if force is not None:
            lines += ["", "[physical.force]"]
            lines += [
                f"{k} = [{', '.join(toml_value(float(x)) for x in v)}]" for k, v in force.items()
            ]
    return "\n".join(lines) + "\n"


def _is_text(source: str) -> bool:
    """The rule of :func:`scene_from_toml` for a string that names no file: TOML text if it
    holds a newline or an ``=``."""
    return "\n" in source or "=" in source


def scene_from_toml(cls: type[Scene], path: str | Path) -> Scene:
    """Read a scene of class ``cls`` from the TOML file at ``path`` (str or Path).

    Missing fields take the defaults; an optional ``example = N`` key starts from
    ``cls.paper_example(N)``, an optional ``preset = "NAME"`` then applies
    :meth:`Scene.preset` (the file's own fields win over both). ``p_star`` is a number or a table with arrays ``t`` and ``p``;
    ``omega_prescribed`` a number or a table with arrays ``t`` and ``omega`` (missing: None).

    TOML text goes to :func:`scene_from_toml_text`. For code written before it existed, a
    string that names no existing file and holds a newline or an ``=`` is read as TOML text
    (an existing file always wins, whatever its name); a failure then says both readings.
    Anything else that names no file, ``""``, ``None`` and non-paths are refused in one line
    that points to :func:`scene_from_toml_text`.
    """
    text_api = "TOML text goes to Scene.from_toml_text(text)"
    if isinstance(path, str):
        if not path.strip():
            raise SceneError(
                f"Scene.from_toml({path!r}): an empty path; expected the path "
                f"of a TOML scene file ({text_api})"
            )
        if "\n" in path or (_is_text(path) and not Path(path).exists()):
            try:
                return _from_text(cls, path, "scene TOML")
            except SceneError as exc:
                if "\n" in path:
                    raise
                raise SceneError(
                    f"Scene.from_toml({show(path, 40)}): no such file, and as "
                    f"TOML text: {str(exc).removeprefix('scene TOML: ')}; "
                    f"give an existing path, or the text to "
                    f"Scene.from_toml_text(text)"
                ) from None
    elif not isinstance(path, os.PathLike):
        raise SceneError(
            f"Scene.from_toml({show(path, 40)}): expected the path of a TOML "
            f"scene file (str or Path), got {type(path).__name__}; {text_api}"
        )
    where = os.fspath(path)
    if not isinstance(where, str):
        raise SceneError(
            f"Scene.from_toml({show(path, 40)}): expected the path as str or "
            f"Path, got {type(where).__name__}"
        )
    file = Path(where)
    if file.is_dir():
        raise SceneError(f"{where}: cannot read scene file (it is a directory)")
    if not file.exists() and isinstance(path, str) and path.lstrip().startswith("["):
        raise SceneError(
            f"Scene.from_toml({path!r}): no such file, and it reads like a TOML "
            f"table header; {text_api}"
        )
    try:
        data = file.read_bytes()
    except OSError as exc:
        raise SceneError(f"{where}: cannot read scene file ({exc.strerror or exc})") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SceneError(
            f"{where}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
            f"{exc.start}); a scene file is TOML text"
        ) from None
    return _from_text(cls, text, where)


def scene_from_toml_text(cls: type[Scene], text: str) -> Scene:
    """A scene of class ``cls`` from TOML text (as :func:`scene_from_toml` reads a file)."""
    if not isinstance(text, str):
        hint = (
            " (bytes: decode them first, text.decode('utf-8'))"
            if isinstance(text, (bytes, bytearray))
            else "; for a file use Scene.from_toml(path)"
            if isinstance(text, os.PathLike)
            else ""
        )
        raise SceneError(
            f"Scene.from_toml_text({show(text, 40)}): expected TOML text (str), "
            f"got {type(text).__name__}{hint}"
        )
    return _from_text(cls, text, "scene TOML")


def _from_text(cls: type[Scene], text: str, where: str) -> Scene:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{where}: malformed TOML: {' '.join(str(exc).split())}") from None
    return scene_from_dict(cls, data, where=where)


def scene_from_dict(cls: type[Scene], data: dict, where: str = "scene") -> Scene:
    """A scene of class ``cls`` from a mapping of field names (as read from TOML)."""
    if not isinstance(data, Mapping):
        raise SceneError(f"{where}: expected a mapping of scene fields, got {type(data).__name__}")
    data = dict(data)
    base = cls()
    if "example" in data:
        n = data.pop("example")
        if isinstance(n, bool) or not isinstance(n, int) or n not in (1, 2, 3, 4):
            raise SceneError(f"{where}: example = {show(n)}: the paper has examples 1, 2, 3 and 4")
        base = cls.paper_example(n)
    if "physical" in data:  # a brake in SI: the scaled fields it sets come from it
        phys = data.pop("physical")
        if not isinstance(phys, Mapping):
            raise SceneError(f"{where}: physical must be a [physical] table of SI quantities")
        if "example" in data or "preset" in data:
            raise SceneError(f"{where}: a [physical] scene takes no example or preset key")
        try:
            return cls.from_physical(**dict(phys), **data)
        except SceneError as exc:
            raise SceneError(f"{where}: {exc}") from None
    if "preset" in data:  # after the example, before the file's own fields
        try:
            base = base.preset(data.pop("preset"))
        except SceneError as exc:
            raise SceneError(f"{where}: {exc}") from None
    names = [f.name for f in FIELDS if f.in_toml]
    for key in data:
        if key in names:
            continue
        if key in {f.name for f in FIELDS}:
            raise SceneError(
                f"{where}: {key} is Python only (a FrictionLaw), not a TOML "
                f"field; set it in Python: scene.replace({key}=...)"
            )
        raise SceneError(
            f"{where}: "
            + unknown_field_message(key, names + ["example", "preset"], "unknown field")
        )
    for f in FIELDS:
        if f.kind not in _POINTS or f.name not in data:
            continue
        points, value = _POINTS[f.kind], data[f.name]
        table = f"a [{f.name}] table with arrays t and {points.value_name}"
        if isinstance(value, dict):
            if set(value) != {"t", points.value_name}:
                raise SceneError(
                    f"{where}: [{f.name}] table needs exactly the arrays t and "
                    f"{points.value_name}, got "
                    f"{', '.join(sorted(value)) or 'none'}"
                )
            try:
                data[f.name] = points(value["t"], value[points.value_name])
            except SceneError as exc:
                raise SceneError(f"{where}: {exc}") from None
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            free = " (leave it out for a free wheel: TOML has no null)" if f.kind == "speed" else ""
            raise SceneError(
                f"{where}: {f.name} = {show(value)}: must be a number >= 0 or {table}{free}"
            )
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
