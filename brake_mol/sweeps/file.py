"""The sweep file: its fingerprint, its header and rows, read line by line and written
atomically.

The file keeps faith with its sweep
-----------------------------------
* The file carries a fingerprint (:func:`sweep_fingerprint`) of everything that determines
  the numbers: the scene without the swept field, the parameter, the method, the options,
  ``error_bars`` and the brake_mol version. A rerun reuses the file's points only when the
  fingerprints agree; otherwise it refuses in one line naming the file and what differs
  (``on_mismatch="overwrite"`` starts the file afresh instead). A file without the header
  (written by brake_mol before sweeps were fingerprinted, or not a sweep file) is refused the
  same way.
* Failed points are recomputed on a rerun (``retry_failed=False`` keeps them).
* A line cut by a kill (or otherwise malformed) is dropped with a warning and its point
  recomputed; the file is read line by line, so a bad line never swallows later ones.
* The file holds one row per value: when the sweep ends (finished, failed or interrupted)
  the file is rewritten atomically (temporary file + ``os.replace``) with this sweep's values
  in their order, followed by any other values the file held, in their previous order. A
  rerun that computes nothing on a clean file leaves it untouched.
* Worker processes die with the sweep: a SIGKILLed sweep leaves no orphans.

File format (format 2)
----------------------
::

    p_star,stop_time,failure,wall_time,stick_phases
    # brake_mol sweep
    # format: 2
    # fingerprint: 6f1c…                     (sha256 hex, see sweep_fingerprint)
    # brake_mol: 0.1.0
    # param: p_star
    # method: ida
    # error_bars: false
    # options: {"rtol": "1e-06"}             (JSON: option -> repr of its value)
    # scene: {"c2": 100.0, "d": 0.001, …}   (JSON: the scene's TOML fields, swept one left out)
    100.0,4.471698872386586,,1.35,3.0
    200.0,nan,SolverError: max_steps = 20 reached …,0.02,nan

A grid (``sweep(scene, {"p_star": …, "omega0": …})``) has one column per swept field before
``stop_time`` and ``# param: p_star,omega0``; one row per grid point. ``stick_phases`` is
the number of stick phases of the exact inclusion's run (``nan`` for the regularised
sign, a failed point or an error-bar estimate).

The column names come first and the metadata after them as ``#`` lines, because
``numpy.genfromtxt(names=True)`` takes its names from the first line even when it is a
comment. With ``error_bars=True`` two more columns follow: ``stop_time_error`` and
``near_jump`` (0/1). ``stop_time`` is ``inf`` where the wheel did not stop by ``t_end`` and
``nan`` where the point failed; ``failure`` is empty on success, else the failure message on
one line, unquoted, with ``,`` → ``;``, ``"`` → ``'``, ``#`` → ``No.`` (so that comment-aware
CSV readers read it). Files written before the column was named ``failure`` call it
``error``; they are read (and resumed) as they are. Floats are written with ``repr`` (they read back bit for bit). Readers::

    numpy.genfromtxt(path, names=True, delimiter=",", comments="#", dtype=None, encoding=None)
    pandas.read_csv(path, comment="#")
    csv.reader(line for line in open(path) if not line.startswith("#"))
    from brake_mol.sweeps.file import read_sweep_file     # header, rows, dropped lines
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import sys
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.scene.fields import FIELDS
from brake_mol.scene.piecewise import PiecewiseLinear
from brake_mol.scene.scene import Scene

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["sweep_fingerprint", "sweep_description", "read_sweep_file", "SweepFile", "FORMAT"]

_FIELDS = ("value", "stop_time", "failure", "wall_time", "stick_phases")
#: the failure column's name before brake_mol 0.x (issue 25): read as ``failure``
_OLD_NAMES = {"error": "failure"}
_BARS = ("stop_time_error", "near_jump")
#: The version of the sweep file layout (the ``# format:`` line; part of the fingerprint).
#: 2: the ``stick_phases`` column and grids of several parameters (format 1 files are
#: refused as another sweep's).
FORMAT = 2
_MAGIC = "# brake_mol sweep"


# ---------------------------------------------------------------------------- fingerprint
def _plain(v: Any) -> Any:
    """Option values as plain Python (numpy scalars and arrays would repr differently)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (list, tuple)):
        return type(v)(_plain(x) for x in v)
    return v


def swept(param: str) -> list[str]:
    """The swept fields of ``param``: one name, or the comma list of a grid's."""
    return str(param).split(",")


def _code_field(scene: Scene, param: str) -> str | None:
    """The name of a field holding Python code (not writable to TOML), if any."""
    if scene.friction_law is not None:
        return "friction_law"
    if "p_star" not in swept(param) and not isinstance(scene.p_star, (float, PiecewiseLinear)):
        return "p_star"
    return None


def _scene_record(scene: Scene, param: str) -> dict:
    """The scene's fields as its TOML text holds them, without the swept one."""
    code = _code_field(scene, param)
    if code is not None:
        what = "a user friction law" if code == "friction_law" else "a Python function"
        raise SceneError(
            f"sweep file: the scene's {code} is {what}, which cannot be fingerprinted, so a "
            "file of its points could not be checked when resumed; give p_star as a number or "
            "PiecewiseLinear points (friction_law = None), or sweep without out= and save "
            "with res.to_csv()"
        )
    for name in swept(param):
        value = getattr(scene, name)
        if not isinstance(value, (bool, int, float, str)) and value is not None:
            # the swept field is set per point: what the scene holds there does not matter
            default = {f.name: f.default for f in FIELDS}[name]
            scene = scene.replace(**{name: default})
    data = tomllib.loads(scene.to_toml())
    for name in swept(param):
        data.pop(name, None)
    return data


def sweep_description(
    scene: Scene,
    param: str,
    method: str = "ida",
    options: dict | None = None,
    error_bars: bool = False,
) -> dict:
    """Everything that determines the numbers of a sweep, as a JSON-able dict.

    Keys: ``format`` (:data:`FORMAT`), ``brake_mol`` (the package version), ``param`` (the
    swept field, or a grid's fields as a comma list in axis order), ``method``, ``error_bars``, ``options`` (name -> ``repr`` of the value, numpy scalars and
    arrays made plain first) and ``scene`` (the fields of ``scene.to_toml()`` as a dict,
    the swept field ``param`` left out, since every point sets it). Not included: the values,
    ``workers``, ``progress`` (they do not change a point's result).

    Raises
    ------
    SceneError
        If the scene holds Python code: a function ``p_star`` (other than the swept field)
        or a ``friction_law``. Code cannot be written to TOML, and neither its ``repr``
        (which holds a memory address, new in every process) nor its name (which stays the
        same when the body changes) would tell whether a file's points belong to it, so
        such a sweep cannot have a checked file.
    """
    from brake_mol._version import __version__

    return {
        "format": FORMAT,
        "brake_mol": __version__,
        "param": str(param),
        "method": str(method),
        "error_bars": bool(error_bars),
        "options": {k: repr(_plain(v)) for k, v in sorted((options or {}).items())},
        "scene": _scene_record(scene, param),
    }


def digest(description: dict) -> str:
    text = json.dumps(description, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def sweep_fingerprint(
    scene: Scene,
    param: str,
    method: str = "ida",
    options: dict | None = None,
    error_bars: bool = False,
) -> str:
    """The sha256 hex digest of :func:`sweep_description` (canonical JSON, sorted keys).

    Two sweeps have the same fingerprint exactly when a point of one has the same result as
    the same point of the other: same scene apart from the swept field, same ``param``,
    ``method``, ``options``, ``error_bars`` and brake_mol version. It is stable across
    processes and sessions (no ids, no hash randomisation).

    Raises
    ------
    SceneError
        For a scene holding Python code (see :func:`sweep_description`).
    """
    return digest(sweep_description(scene, param, method, options, error_bars))


def header_lines(description: dict, fingerprint: str) -> list[str]:
    d = description
    return [
        _MAGIC,
        f"# format: {d['format']}",
        f"# fingerprint: {fingerprint}",
        f"# brake_mol: {d['brake_mol']}",
        f"# param: {d['param']}",
        f"# method: {d['method']}",
        f"# error_bars: {'true' if d['error_bars'] else 'false'}",
        f"# options: {json.dumps(d['options'])}",
        f"# scene: {json.dumps(d['scene'])}",
    ]


def file_columns(param: str, error_bars: bool) -> list[str]:
    return [*swept(param), *_FIELDS[1:], *(_BARS if error_bars else ())]


# ---------------------------------------------------------------------------- rows
def clean_error(e: Any) -> str:
    """A failure message as the file stores it: one line, no , " # (idempotent)."""
    text = " ".join(str(e or "").split())
    text = text.encode("utf-8", "backslashreplace").decode("utf-8")  # lone surrogates
    return text.replace(",", ";").replace('"', "'").replace("#", "No.")


def row_text(v: float | tuple, row: tuple) -> str:
    """A data line: the point (a value, or a grid point's values), then T*, the failure
    message, the wall time, the number of stick phases[, the error bar, near_jump]."""
    T, e, w, k = row[:4]
    point = ",".join(repr(float(x)) for x in v) if isinstance(v, tuple) else repr(float(v))
    text = f"{point},{float(T)!r},{clean_error(e)},{float(w)!r},{float(k)!r}"
    if len(row) > 4:
        text += f",{float(row[4])!r},{int(bool(row[5]))}"
    return text


def file_text(columns: list[str], header: list[str], rows: Iterable[tuple[float, tuple]]) -> str:
    lines = [",".join(columns), *header, *(row_text(v, r) for v, r in rows)]
    return "\n".join(lines) + "\n"


def write_atomic(path: Path, text: str) -> None:
    """Replace ``path`` by ``text`` in one step: a kill leaves the old file or the new one
    (:func:`brake_mol.paths.write_text_atomic`)."""
    from brake_mol.paths import write_text_atomic

    write_text_atomic(path, text)


@dataclass
class SweepFile:
    """A sweep CSV file as :func:`read_sweep_file` reads it.

    Attributes
    ----------
    path : Path
    columns : list of str
        The first line's column names (``[]`` for an empty file).
    header : dict of str
        The ``# key: value`` lines after the column line (``{}`` for a file written before
        sweeps were fingerprinted, or not a sweep file); ``"brake_mol sweep"`` maps to ``""``.
    rows : dict
        value (a tuple of values for a grid) -> ``(stop_time, error, wall_time,
        stick_phases[, stop_time_error, near_jump])``, in file order; where a value has
        several rows the last one wins.
    dropped : list of (int, str)
        Line numbers (1-based) and reasons of the lines that were cut or malformed.
    superseded : int
        Rows replaced by a later row of the same value.
    """

    path: Path
    columns: list[str]
    header: dict[str, str]
    rows: dict[float, tuple]
    dropped: list[tuple[int, str]] = field(default_factory=list)
    superseded: int = 0

    @property
    def n_params(self) -> int:
        """The swept fields' columns (before ``stop_time``; 0 if none)."""
        return self.columns.index("stop_time") if "stop_time" in self.columns else 0

    @property
    def is_sweep(self) -> bool:
        """The column line is a sweep's (``PARAM[,PARAM…],stop_time,failure,wall_time,
        stick_phases[,…]``), or a format-1 sweep's (no ``stick_phases``: :attr:`legacy`)."""
        k = self.n_params
        return k >= 1 and (
            self.columns[k:] in (list(_FIELDS[1:]), list(_FIELDS[1:] + _BARS)) or self.legacy
        )

    @property
    def legacy(self) -> bool:
        """A format-1 file (``PARAM,stop_time,failure,wall_time[,…]``): its rows are not read,
        and it is refused as another sweep's."""
        return self.n_params == 1 and self.columns[1:] in (
            list(_FIELDS[1:4]),
            list(_FIELDS[1:4] + _BARS),
        )

    @property
    def param(self) -> str | None:
        return (
            ",".join(self.columns[: self.n_params])
            if self.n_params
            else (self.columns[0] if self.columns else None)
        )

    @property
    def error_bars(self) -> bool:
        return self.columns[-len(_BARS) :] == list(_BARS)

    @property
    def fingerprint(self) -> str | None:
        return self.header.get("fingerprint")

    @property
    def clean(self) -> bool:
        """Nothing dropped or superseded: rewriting the file would not change its rows."""
        return not self.dropped and not self.superseded

    def description(self) -> dict:
        """The header as a :func:`sweep_description` dict (missing parts left out)."""
        h, out = self.header, {}
        for key in ("brake_mol", "param", "method"):
            if key in h:
                out[key] = h[key]
        if "format" in h:
            out["format"] = int(h["format"]) if h["format"].isdigit() else h["format"]
        if "error_bars" in h:
            out["error_bars"] = h["error_bars"] == "true"
        for key in ("options", "scene"):
            if key in h:
                try:
                    out[key] = json.loads(h[key])
                except ValueError:
                    out[key] = h[key]
        return out


def _parse_row(line: str, width: int, bars: bool, k: int = 1) -> tuple[float | tuple, tuple] | str:
    """(value, row) of a data line (the value a tuple of k for a grid), or the reason it is
    not one."""
    try:
        fields = next(csv.reader([line], strict=True))
    except (csv.Error, StopIteration):
        return "not a CSV row (an unclosed quote?)"
    if len(fields) != width:
        return f"{len(fields)} fields, not {width}"
    try:
        vs = tuple(float(x) for x in fields[:k])
        T, w, n = float(fields[k]), float(fields[k + 2]), float(fields[k + 3])
        extra = ()
        if bars:
            if fields[k + 5] not in ("0", "1"):
                return f"near_jump {fields[k + 5]!r} is not 0 or 1"
            extra = (float(fields[k + 4]), fields[k + 5] == "1")
    except ValueError as exc:
        return f"not a number ({exc})"
    for x, text in zip(vs, fields):
        if not math.isfinite(x):
            return f"value {text!r} is not finite"
    return (vs[0] if k == 1 else vs), (T, fields[k + 1], w, n) + extra


def read_sweep_file(path: str | Path) -> SweepFile:
    """Read a sweep CSV file line by line.

    A line that does not parse to the right number of fields with a finite value (or, as
    the last line, lacks its end of line: a write cut by a kill) is dropped and listed in
    ``dropped``; later lines are read as usual. Rows are parsed only when the column line is a
    sweep's. No check against a sweep is made here (see :func:`sweep`).

    Raises
    ------
    OSError
        If the file cannot be read.
    """
    path = Path(path)
    text = path.read_bytes().decode("utf-8", errors="replace")
    lines = text.split("\n")
    last_cut = lines[-1] != ""  # a file always ends with an end of line: else the last is cut
    if not last_cut:
        lines.pop()
    out = SweepFile(path=path, columns=[], header={}, rows={})
    if not lines:
        return out
    out.columns = [_OLD_NAMES.get(c, c) for c in lines[0].rstrip("\r").split(",")]
    width, bars, k = len(out.columns), out.error_bars, out.n_params
    in_header = True
    for n, raw in enumerate(lines[1:], start=2):
        line = raw.rstrip("\r")
        if line.startswith("#"):
            if in_header:
                key, _, value = line[1:].strip().partition(":")
                out.header.setdefault(key.strip(), value.strip())
            continue
        in_header = False
        if not out.is_sweep or out.legacy:
            continue
        if n == len(lines) and last_cut:
            out.dropped.append((n, "cut (no end of line)"))
            continue
        if not line.strip():
            continue
        parsed = _parse_row(line, width, bars, k)
        if isinstance(parsed, str):
            out.dropped.append((n, parsed))
            continue
        v, row = parsed
        if v in out.rows:
            out.superseded += 1
            del out.rows[v]  # the newest row of a value comes last, in its place
        out.rows[v] = row
    return out


# ---------------------------------------------------------------------------- result
