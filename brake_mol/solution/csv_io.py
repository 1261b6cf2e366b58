"""A :class:`~brake_mol.solution.result.Solution`'s time series as a CSV file (layout:
:func:`solution_to_csv`); :func:`csv_parts` reads one back."""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from brake_mol.errors import BrakeMolError
from brake_mol.solution.encoding import (
    CSV_MAGIC,
    FORMAT,
    dumps,
    loads,
    scene_from,
    scene_toml,
    version,
)
from brake_mol.solution.schema import SERIES, VARIABLES, column

if TYPE_CHECKING:  # pragma: no cover
    from brake_mol.scene.scene import Scene
    from brake_mol.solution.result import Solution

__all__ = ["solution_to_csv", "csv_parts"]


def solution_to_csv(sol: Solution, path: str | os.PathLike | None = None) -> str:
    """The time series as CSV text, written to ``path`` when given (atomically).

    Layout (format 1)::

        t,omega,tip_displacement,…,friction_force,energy_kinetic,…
        # brake_mol solution
        # format: 1
        # brake_mol: 0.1.0
        # units_system: scaled                 (SI: a physical scene's file, in SI units)
        # units: t=1, omega=1, tip_displacement=1, …   (UDUNITS: "1" scaled, s, rad s-1, m, …)
        # method: ida
        # options: {"rtol": 1e-06, …}          (JSON)
        # status: t_end
        # stop_time: none                       (or the float, repr: bit for bit)
        # message: reached t_end = 0.2 without stopping
        # model: full   (the beam model; model_reason: why)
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
        brake_mol.solution.load.load_solution(path)      # a Solution, without fields and wheel

    A scene with Python code (a function ``p_star``, a ``friction_law``) is not written:
    the ``# scene:`` line then says why, and :func:`load_solution` needs ``scene=``.
    """
    from brake_mol.solution.units import units_of

    system = units_of(sol.scene)  # SI for a physical scene (read back to scaled on load)
    series = [c for c in SERIES if sol.series.get(c) is not None]
    cols = series + [f"energy_{k}" for k in sol.energy]
    raw = [sol.series[c] for c in series] + list(sol.energy.values())
    data = [system.convert(VARIABLES[c][0], v) for c, v in zip(cols, raw)]
    units = ", ".join(f"{c}={system.unit(VARIABLES[c][0])}" for c in cols)
    stop = None if sol.stop_time is None else float(system.convert("time", sol.stop_time))
    toml, why = scene_toml(sol)
    meta = [
        CSV_MAGIC[2:],
        f"format: {FORMAT}",
        f"brake_mol: {version()}",
        f"units_system: {system.name}",
        f"units: {units}",
        f"method: {sol.method}",
        f"options: {dumps(sol.options, 'to_csv: options')}",
        f"status: {sol.status}",
        f"stop_time: {'none' if stop is None else repr(stop)}",
        f"message: {_one_line(sol.message)}",
        f"model: {sol.model}",
        f"model_reason: {_one_line(sol.model_reason)}",
        f"warnings: {dumps([_one_line(w) for w in sol.warnings], 'to_csv: warnings')}",
        f"stats: {dumps(sol.stats, 'to_csv: stats')}",
    ]
    if sol.friction_modes is not None:
        meta.append(
            "friction_modes: "
            + dumps(
                [[float(a), float(b), str(m)] for a, b, m in sol.friction_modes],
                "to_csv: friction_modes",
            )
        )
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
        from brake_mol.paths import check_writable, write_text_atomic

        check_writable("to_csv:", path)
        write_text_atomic(path, text)
    return text


def _one_line(text: str) -> str:
    return " ".join(str(text).splitlines())


def csv_parts(p: Path, where: str, scene: Scene | None) -> dict[str, Any]:
    """The Solution a file of :func:`solution_to_csv` holds, as the keyword arguments of its
    constructor (:func:`brake_mol.solution.load.load_solution` makes it)."""
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        raise BrakeMolError(
            f"load_solution: {where}: neither a NetCDF file nor UTF-8 text (a brake_mol CSV)"
        ) from None
    if len(lines) < 2 or lines[1] != CSV_MAGIC:
        raise BrakeMolError(
            f"load_solution: {where}: not a brake_mol solution file (a NetCDF "
            "file of Solution.to_netcdf, or a CSV of Solution.to_csv whose "
            f"second line is {CSV_MAGIC!r})"
        )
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
            raise BrakeMolError(
                f"load_solution: {where}: line {no} has {len(cells)} values, the header {len(cols)}"
            )
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise BrakeMolError(f"load_solution: {where}: line {no}: not numbers") from None
    fmt = int(meta.get("format", "0") or 0)
    if fmt > FORMAT:
        raise BrakeMolError(
            f"load_solution: {where}: written by brake_mol "
            f"{meta.get('brake_mol', '?')} in format {fmt}; this brake_mol "
            f"({version()}) reads format {FORMAT} and older: upgrade brake_mol"
        )
    if not rows:
        raise BrakeMolError(f"load_solution: {where}: no rows")
    missing = [
        c for c in SERIES if c not in cols and column(c).since == 1 and c != "friction_force"
    ]
    if missing:
        raise BrakeMolError(f"load_solution: {where}: lacks the columns {', '.join(missing)}")
    A = np.array(rows, dtype=float)
    col = {c: np.ascontiguousarray(A[:, j]) for j, c in enumerate(cols)}
    src = f"load_solution: {where}"
    why = meta.get("scene", "").removeprefix("not written:").strip() or None
    sc = scene_from("\n".join(toml) + "\n" if toml is not None else None, why, scene, src)
    stop = meta.get("stop_time", "none")
    modes = meta.get("friction_modes")
    if meta.get("units_system", "scaled") == "SI":  # a physical scene's file: back to scaled
        from brake_mol.solution.units import units_of

        system = units_of(sc, "SI")
        col = {c: system.to_scaled(VARIABLES[c][0], v) for c, v in col.items()}
        stop = stop if stop == "none" else repr(float(system.to_scaled("time", float(stop))))
    return dict(
        scene=sc,
        method=meta.get("method", ""),
        series={c: col.get(c) for c in SERIES},
        x=np.arange(sc.n_elements + 1) / sc.n_elements,
        energy={c[len("energy_") :]: v for c, v in col.items() if c.startswith("energy_")},
        stop_time=None if stop == "none" else float(stop),
        stats=loads(meta.get("stats", "{}"), f"{src}: stats"),
        options=loads(meta.get("options", "{}"), f"{src}: options"),
        status=meta.get("status", ""),
        message=meta.get("message", ""),
        model=meta.get("model", "full"),  # files before issue 38: the full beam
        model_reason=meta.get("model_reason", ""),
        friction_modes=None
        if modes is None
        else [(float(a), float(b), str(m)) for a, b, m in loads(modes, f"{src}: friction_modes")],
        warnings=list(loads(meta.get("warnings", "[]"), f"{src}: warnings")),
    )
