"""A design file (issue 27): the scene, what varies, the objective(s), the limits and the
optimiser, in TOML, for ``brake-mol design`` and ``brake-mol pareto``.

.. code-block:: toml

    [scene]                     # a scene table, as a scene file: example = N and fields
    example = 3
    n_elements = 10

    [vary.p_star]               # the force schedule (bm.Schedule)
    knots = 6
    bounds = [0.0, 300.0]
    horizon = 4.0
    rate_limit = 500.0          # optional; also hold, times, values

    [vary.lambda1]              # a real scene field: its range (optional)
    bounds = [0.3, 0.5]

    [objective]
    minimize = "stop_time"                                # brake-mol design
    objectives = ["stop_time", "max_tip_temperature"]     # brake-mol pareto

    [subject_to]
    max_tip_temperature = ["<=", 6.0]
    stick_phases = ["<=", 8]

    [optimizer]                 # design: method, budget, population, sigma0, polish, seed
    method = "cmaes"            # pareto: population, generations, seed
    budget = 400

    [solver]                    # the runs: method and its options
    method = "ida"
    rtol = 1e-6

``scene = "example3"`` or ``scene = "my_brake.toml"`` (relative to the design file) may
stand for the ``[scene]`` table. Every key is checked: an unknown one, a malformed file or a
bad value is refused in one line naming the file and the key.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from brake_mol.errors import SceneError

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["load_design_file"]

_TOP = {"scene", "vary", "objective", "subject_to", "optimizer", "solver"}
_DESIGN = {"method", "budget", "population", "sigma0", "polish", "seed"}
_PARETO = {"population", "generations", "seed"}
#: Keywords of design/pareto that a [solver] table must not hold.
_NOT_SOLVER = {
    "engine", "workers", "scheduler", "security", "seed", "robust", "out", "on_mismatch",
    "progress", "budget", "population", "generations", "sigma0", "polish", "solver", "scene",
    "vary", "minimize", "objectives", "subject_to",
}  # fmt: skip


def _scene(spec: Any, base: Path, where: str):
    from brake_mol.scene.scene import Scene
    from brake_mol.scene.toml_io import scene_from_dict

    if isinstance(spec, dict):
        return scene_from_dict(Scene, spec, f"{where} [scene]")
    if isinstance(spec, str):
        if re.fullmatch(r"example[1-4]", spec):
            return Scene.paper_example(int(spec[7:]))
        path = Path(spec) if Path(spec).is_absolute() else base / spec
        if not path.exists():
            raise SceneError(f"{where}: scene = {spec!r}: no such file ({path})")
        return Scene.from_toml(path)
    raise SceneError(f"{where}: scene: a [scene] table, 'exampleN' or a scene file's path")


def load_design_file(path: str | Path, kind: str = "design") -> dict:
    """The keyword arguments of :func:`brake_mol.design` (``kind="design"``) or
    :func:`brake_mol.pareto` (``kind="pareto"``) from a design file (module docstring)."""
    from brake_mol.design.files import BUILTIN
    from brake_mol.design.schedule import Schedule

    name = str(path)
    path = Path(path)
    where = str(path)
    try:
        if name in BUILTIN:
            where = f"built-in design {name}"
            path = Path.cwd() / f"{name}.toml"  # a scene file it names: from here
            text = BUILTIN[name][1]
        elif not path.exists() and path.suffix != ".toml":
            from brake_mol.scene.checks import suggest

            raise SceneError(
                f"design file {name!r}: no such file, nor a built-in design "
                f"({', '.join(BUILTIN)}){suggest(name, list(BUILTIN))}"
            )
        else:
            text = path.read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except FileNotFoundError:
        raise SceneError(f"{where}: no such design file") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{where}: not valid TOML: {exc}") from None
    extra = set(data) - _TOP
    if extra:
        raise SceneError(
            f"{where}: unknown key(s) {sorted(extra)}; a design file has {sorted(_TOP)}"
        )
    if "scene" not in data or "vary" not in data:
        raise SceneError(f"{where}: a design file needs scene and [vary]")
    scene = _scene(data["scene"], path.parent, where)
    vary: dict[str, Any] = {}
    if not isinstance(data["vary"], dict) or not data["vary"]:
        raise SceneError(f"{where}: [vary] must hold at least one table ([vary.p_star], ...)")
    for name, spec in data["vary"].items():
        if not isinstance(spec, dict):
            raise SceneError(f"{where}: [vary.{name}] must be a table")
        if name == "p_star" and "knots" in spec:
            vary[name] = Schedule.from_dict(spec, f"{where} [vary.p_star]")
        else:
            if set(spec) != {"bounds"}:
                raise SceneError(
                    f"{where}: [vary.{name}]: a field takes bounds = [lo, hi] only"
                    + (" (a schedule: knots, bounds, horizon)" if name == "p_star" else "")
                )
            vary[name] = (
                tuple(spec["bounds"]) if isinstance(spec["bounds"], list) else spec["bounds"]
            )
    obj = data.get("objective", {})
    if not isinstance(obj, dict) or set(obj) - {"minimize", "objectives"}:
        raise SceneError(f'{where}: [objective] takes minimize = "..." or objectives = [...]')
    out: dict[str, Any] = {"scene": scene, "vary": vary}
    if kind == "design":
        if "objectives" in obj and "minimize" not in obj:
            raise SceneError(
                f"{where}: [objective] has objectives (for brake-mol pareto); brake-mol design "
                'needs minimize = "..."'
            )
        out["minimize"] = obj.get("minimize", "stop_time")
        allowed = _DESIGN
    else:
        objs = obj.get("objectives")
        if objs is None:
            raise SceneError(f'{where}: [objective] objectives = ["stop_time", ...] for pareto')
        out["objectives"] = tuple(objs) if isinstance(objs, list) else objs
        allowed = _PARETO
    st = data.get("subject_to", {})
    if not isinstance(st, dict):
        raise SceneError(f'{where}: [subject_to] must be a table: output = ["<=", limit]')
    out["subject_to"] = {k: (tuple(v) if isinstance(v, list) else v) for k, v in st.items()}
    opt = data.get("optimizer", {})
    if not isinstance(opt, dict) or set(opt) - allowed:
        bad = sorted(set(opt) - allowed) if isinstance(opt, dict) else opt
        raise SceneError(f"{where}: [optimizer]: unknown {bad!r}; {kind} takes {sorted(allowed)}")
    out.update(opt)
    solver = dict(data.get("solver", {}))
    clash = sorted(set(solver) & _NOT_SOLVER)
    if clash:
        raise SceneError(
            f"{where}: [solver]: {clash} are not solver options (the method and its options: "
            "rtol, atol, dt, ...); give them as command-line flags or in [optimizer]"
        )
    if "method" in solver:
        out["solver"] = solver.pop("method")
    out["options"] = solver
    return out
