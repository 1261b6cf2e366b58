"""A sweep file that belongs to another sweep: what differs between the stored description and
the new one, said in a few lines (:func:`check_file`), so a resume never mixes two sweeps."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from brake_mol.errors import SceneError
from brake_mol.sweeps.file import _MAGIC, SweepFile, file_columns


# ---------------------------------------------------------------------------- the check
def _short(v: Any, raw: bool = False) -> str:
    text = v if raw and isinstance(v, str) else json.dumps(v)
    return text if len(text) <= 40 else text[:37] + "..."


def _dict_diff(label: str, old: Any, new: dict, limit: int = 4, raw: bool = False) -> str | None:
    if not isinstance(old, dict):
        return f"{label} unreadable in the file"
    keys = [k for k in dict.fromkeys([*new, *old]) if old.get(k, None) != new.get(k, None)]
    if not keys:
        return None
    parts = [
        f"{k} = {_short(old[k], raw) if k in old else 'unset'} "
        f"(now {_short(new[k], raw) if k in new else 'unset'})"
        for k in keys[:limit]
    ]
    if len(keys) > limit:
        parts.append(f"and {len(keys) - limit} more")
    return f"{label} " + ", ".join(parts)


def _differences(old: dict, new: dict) -> list[str]:
    diffs = []
    if old.get("format") != new["format"]:
        diffs.append(
            f"file format {old.get('format', '?')} (this brake_mol writes {new['format']})"
        )
    if old.get("brake_mol") != new["brake_mol"]:
        diffs.append(
            f"written by brake_mol {old.get('brake_mol', '?')} (this is {new['brake_mol']})"
        )
    if old.get("method") != new["method"]:
        diffs.append(f"method {old.get('method', '?')!r} (now {new['method']!r})")
    if old.get("error_bars") != new["error_bars"]:
        diffs.append(f"error_bars {old.get('error_bars', '?')} (now {new['error_bars']})")
    for key in ("options", "scene"):
        d = _dict_diff(key, old.get(key), new[key], raw=key == "options")
        if d:
            diffs.append(d)
    return diffs


_HOW = "pass on_mismatch='overwrite' to start it afresh, or use another file"


def _only_new_fields_at_default(old: dict, new: dict) -> bool:
    """True when the file's sweep is this one but for scene fields added to brake_mol after
    the file was written, each at its default here. A new field's default keeps the results
    it had before (docs/architecture.md: how to add a scene field; θ_dev = 0 reproduced the
    old results bit for bit), so such a file's points are this sweep's."""
    from brake_mol.scene.scene import Scene
    from brake_mol.sweeps.file import _scene_record

    old_scene, new_scene = old.get("scene"), new.get("scene")
    if not isinstance(old_scene, dict) or not isinstance(new_scene, dict):
        return False
    added = [k for k in new_scene if k not in old_scene]
    if not added:
        return False
    defaults = _scene_record(Scene(), new.get("param", ""))
    if any(k not in defaults or new_scene[k] != defaults[k] for k in added):
        return False
    reduced = dict(new, scene={k: v for k, v in new_scene.items() if k not in added})
    return not _differences(old, reduced)


def check_file(path: Path, f: SweepFile, description: dict, fingerprint: str) -> None:
    """Refuse a file that is not this sweep's, in one line naming what differs."""
    if not f.is_sweep:
        raise SceneError(
            f"{path}: is not a sweep file (its first line is not "
            f"'{','.join(file_columns(description['param'], False))}[,...]'); "
            f"{_HOW}"
        )
    if f.param != description["param"]:
        raise SceneError(
            f"{path}: holds a sweep of {f.param!r}, not {description['param']!r}; {_HOW}"
        )
    if _MAGIC[2:] not in f.header:
        raise SceneError(
            f"{path}: has no fingerprint header (written by brake_mol before "
            "sweeps were fingerprinted), so its points cannot be checked against "
            "this sweep; pass on_mismatch='overwrite' to recompute it here, or "
            "move it away"
        )
    if f.fingerprint == fingerprint:
        return
    if _only_new_fields_at_default(f.description(), description):
        return
    diffs = _differences(f.description(), description)
    if f.error_bars != description["error_bars"] and not any("error_bars" in d for d in diffs):
        diffs.append(f"error_bars {f.error_bars} (now {description['error_bars']})")
    if not diffs:
        diffs = [
            f"fingerprint {str(f.fingerprint)[:12]}... (this sweep's {fingerprint[:12]}...; "
            "the header was edited?)"
        ]
    raise SceneError(f"{path}: holds a different sweep of {f.param!r}: {'; '.join(diffs)}; {_HOW}")
