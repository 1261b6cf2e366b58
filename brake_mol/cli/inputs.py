"""The command line's inputs, checked before any work: the scene and its ``--set`` changes,
the values of ``sweep``, the method options (an option the method does not take is refused,
not ignored), the wheel options and every output path (writable, a file, not created when
the run is refused; used as given).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from brake_mol.errors import BrakeMolError
from brake_mol.paths import check_writable
from brake_mol.scene.fields import FIELDS_BY_NAME, field_names, suggest, unknown_field_message
from brake_mol.scene.scene import Scene

#: The CLI's defaults of the method options, per command: the help text states these and the
#: commands pass them to the method (each default is stated here only).
DEFAULTS: dict[str, dict[str, Any]] = {
    "run": {"rtol": 1e-6, "dt": 1e-3, "slip_sign": "kept"},
    "stop-time": {"rtol": 1e-8, "dt": 1e-3, "slip_sign": "kept"},
    "sweep": {"rtol": 1e-7, "dt": 1e-3, "slip_sign": "kept"},
    "propagate": {"rtol": 1e-7, "dt": 1e-3, "slip_sign": "kept"},
}


def _flags():
    from brake_mol.solvers.options import OPTIONS

    method = {n: o.flag for n, o in OPTIONS.items() if o.flag and o.group != "wheel"}
    wheel = {
        o.flag[2:].replace("-", "_"): n for n, o in OPTIONS.items() if o.flag and o.group == "wheel"
    }
    return method, wheel


#: The method options the CLI sets, and their flags (from the option declarations,
#: :data:`brake_mol.solvers.options.OPTIONS`).
#: The run command's wheel-field flags (``wheel_model = "field"`` only), by their argparse
#: name, and the simulate() option each sets.
METHOD_FLAGS, WHEEL_FLAGS = _flags()
EXAMPLE_SCENES = ("example1", "example2", "example3", "example4")


# ---------------------------------------------------------------------- the scene
def example_value(key: str) -> str:
    spec = FIELDS_BY_NAME.get(key)
    if spec is None:
        return "50"
    if spec.kind == "choice":
        return spec.choices[-1]
    if spec.kind == "bool":
        return "false"
    if isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool):
        return f"{spec.default:g}"
    return "5"


def parse_set(item: str, physical: bool = False) -> tuple[str, Any]:
    """One ``--set NAME=VALUE``: the field name and its value (an int, float, bool, ``none``
    for a free wheel, or a string), or :class:`BrakeMolError` in one line. With
    ``physical`` (a scene with a ``[physical]`` table) NAME may be a physical input too, and
    VALUE a quantity with units ("1000 rpm")."""
    from brake_mol.scene.physical import QUANTITIES

    names = field_names()
    if physical:
        names = list(dict.fromkeys(list(QUANTITIES) + names))
    if "=" not in item:
        key = item.strip()
        example = key if key in names else "n_elements"
        hint = "" if key in names else suggest(key, names)
        raise BrakeMolError(
            f"--set {item!r}: expected NAME=VALUE, e.g. --set "
            f"{example}={example_value(example)}{hint}"
        )
    key, text = (x.strip() for x in item.split("=", 1))
    if not key:
        raise BrakeMolError(
            f"--set {item!r}: no field name before '='; expected NAME=VALUE, "
            "e.g. --set n_elements=50"
        )
    if key not in names:
        if key in FIELDS_BY_NAME:
            raise BrakeMolError(
                f"--set {item}: {key} is Python only (a FrictionLaw), not "
                "settable from the command line"
            )
        raise BrakeMolError(f"--set {item}: " + unknown_field_message(key, names))
    if not text:
        raise BrakeMolError(
            f"--set {item!r}: no value after '='; e.g. --set {key}={example_value(key)}"
        )
    value = parse_value(text)
    spec = FIELDS_BY_NAME.get(key)
    if spec is not None and spec.kind in ("speed", "exchange") and value in ("none", "None"):
        value = None  # omega_prescribed=none: a free wheel
    return key, value


def scene_arguments(p, set_help: str = "change a scene field (repeatable)") -> None:
    """SCENE and ``--set NAME=VALUE`` (repeatable): the arguments of every command that reads
    one scene and changes its fields."""
    p.add_argument("scene", metavar="SCENE", help="example1..example4 or a TOML file")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help=set_help)


def load_scene(name: str, sets: Sequence[str] = (), preset: str | None = None) -> Scene:
    """A scene from ``exampleN`` or a TOML path, then ``preset`` (:meth:`Scene.preset`),
    then the ``name=value`` overrides."""
    if re.fullmatch(r"example\d+", name):
        if name not in EXAMPLE_SCENES:
            raise BrakeMolError(
                f"scene {name!r}: no such paper example; the paper has examples "
                "1, 2, 3 and 4 (example1 .. example4)"
            )
        scene = Scene.paper_example(int(name[7:]))
    elif Path(name).suffix == ".toml" or Path(name).exists():
        scene = Scene.from_toml(Path(name))
    else:
        raise BrakeMolError(
            f"scene {name!r}: expected example1 .. example4 or a TOML file"
            f"{suggest(name, EXAMPLE_SCENES)}"
        )
    if preset is not None:
        scene = scene.preset(preset)
    if scene.physical is not None:
        return _set_physical(scene, sets)
    changes = dict(parse_set(item) for item in sets)
    return scene.replace(**changes) if changes else scene


def _set_physical(scene: Scene, sets: Sequence[str]) -> Scene:
    """``--set`` on a scene with a ``[physical]`` table: a physical input (SI, or with
    units: ``--set "omega0=1000 rpm"``) changes the brake, a model field (n_elements,
    friction, …) the scene; a scaled field the brake derives is refused, naming the input
    to set instead."""
    from brake_mol.scene.physical import BACK, DERIVED, QUANTITIES

    inputs, fields = {}, {}
    for item in sets:
        key, value = parse_set(item, physical=True)
        if key in QUANTITIES:
            inputs[key] = value
        elif key in DERIVED:
            instead = BACK[key][0] if key in BACK else None
            raise BrakeMolError(
                f"--set {item}: {key} is derived from the scene's [physical] table"
                + (
                    f"; set the physical input instead: --set {instead}=VALUE"
                    f" ({QUANTITIES[instead][0] or 'a number'})"
                    if instead
                    else "; set the physical inputs it comes from (brake-mol scene new "
                    "--physical lists them)"
                )
            )
        else:
            fields[key] = value
    import dataclasses

    brake = scene.physical.replace(str(fields.get("wheel_model", scene.wheel_model)), **inputs)
    return dataclasses.replace(scene, **{**fields, **brake.scene_fields(), "physical": brake})


def query_t_end(args, scene=None) -> float | None:
    """The t_end that caps a stop-time query of this command line, scaled: ``--t-end``, else
    a ``--set t_end=...``, else None (the query runs until the wheel stops; the scene's t_end
    is only its first horizon, :mod:`brake_mol.solvers.horizon`). For a physical ``scene``
    both are in seconds."""
    ts = 1.0 if getattr(scene, "physical", None) is None else scene.physical.scales().time
    if getattr(args, "t_end", None) is not None:
        if not (args.t_end > 0 and math.isfinite(args.t_end)):
            raise BrakeMolError(f"--t-end {args.t_end:g}: must be a finite time > 0")
        return float(args.t_end) / ts
    if ts != 1.0:  # a physical scene: t_end is the brake's input, already in the scene
        given = [v for k, v in (parse_set(i, physical=True) for i in args.set) if k == "t_end"]
        return scene.t_end if given else None
    given = [v for k, v in (parse_set(item) for item in args.set) if k == "t_end"]
    return float(given[-1]) if given else None


def parse_values(text: str, what: str = "VALUES"):
    """'start:stop:num' → num evenly spaced values; 'a,b,c' → those values (finite numbers,
    at least one); else :class:`BrakeMolError` naming ``what``."""
    import numpy as np

    expected = "expected start:stop:num (num an integer >= 1) or a comma list of numbers"
    try:
        if ":" in text:
            a, b, n = text.split(":")
            if int(n) < 1:
                raise BrakeMolError(f"{what} {text!r}: num = {int(n)}; {expected}")
            values = np.linspace(float(a), float(b), int(n))
        else:
            values = np.array([float(x) for x in text.split(",") if x.strip()])
    except ValueError:
        raise BrakeMolError(f"{what} {text!r}: {expected}") from None
    if values.size == 0:
        raise BrakeMolError(f"{what} {text!r}: no values; {expected}")
    if not np.all(np.isfinite(values)):
        bad = float(values[~np.isfinite(values)][0])
        raise BrakeMolError(f"{what} {text!r}: {bad!r} is not a finite number")
    return values


def parse_value(text: str):
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        if low.lstrip("+-").isdigit():
            return int(low)
        return float(text)
    except ValueError:
        return text.strip('"').strip("'")


# ---------------------------------------------------------------------- options
def adaptive(args) -> bool:
    from brake_mol.solvers.registry import method_info

    return method_info(args.method).adaptive


def show_option(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def method_options(args) -> dict:
    """The method options of ``args.command`` for ``args.method``: the CLI's defaults
    (:data:`DEFAULTS`) of the options the method takes, and the given flags. A flag the
    method does not take (``--rtol`` with the fixed-step scheme, ``--dt`` with an adaptive
    one) is refused in one line."""
    from brake_mol.solvers.registry import METHODS, method_info

    info = method_info(args.method)
    given = {k: getattr(args, k) for k in METHOD_FLAGS if getattr(args, k, None) is not None}
    for key, value in given.items():
        if key not in info.options:
            kind = (
                "adaptive: its steps follow the tolerances"
                if info.adaptive
                else "a fixed-step scheme: no error control"
            )
            takes = [flag for k, flag in METHOD_FLAGS.items() if k in info.options]
            able = [m for m, i in METHODS.items() if key in i.options]
            raise BrakeMolError(
                f"{METHOD_FLAGS[key]}{'' if value is True else ' ' + show_option(value)}: "
                "not taken by "
                f"--method {args.method} ({kind}; it takes "
                f"{', '.join(takes) or 'none of these'}); "
                f"{METHOD_FLAGS[key]} is for --method {' or '.join(able)}"
            )
    opts = {k: v for k, v in DEFAULTS[args.command].items() if k in info.options}
    opts.update(given)
    return opts


def needs_adaptive(flag: str, args) -> None:
    from brake_mol.solvers.registry import METHODS

    if not adaptive(args):
        able = " or ".join(m for m, i in METHODS.items() if i.adaptive)
        raise BrakeMolError(
            f"{flag}: needs an adaptive method ({able}), not --method "
            f"{args.method} (it has no tolerance)"
        )


def wheel_options(args, scene) -> dict:
    """simulate() options of the wheel field from the run command's flags (refused unless
    ``wheel_model = "field"``)."""
    given = {f: getattr(args, f) for f in WHEEL_FLAGS if getattr(args, f, None) is not None}
    if given and scene.wheel_model != "field":
        flag, value = next(iter(given.items()))
        raise BrakeMolError(
            f"--{flag.replace('_', '-')} {show_option(value)}: an option of "
            f"the wheel temperature field, and the scene has wheel_model = "
            f"{scene.wheel_model!r}; add --set wheel_model=field or drop it"
        )
    out: dict = {}
    for flag, value in given.items():
        if flag in ("wheel_resolution", "wheel_dt") and not (math.isfinite(value) and value > 0):
            raise BrakeMolError(
                f"--{flag.replace('_', '-')} {value!r}: must be a finite number > 0"
            )
        if flag == "wheel_times":
            value = parse_values(value, "--wheel-times")
        out[WHEEL_FLAGS[flag]] = value
    return out


# ---------------------------------------------------------------------- output paths
def wheel_plot_paths(plot: str) -> list[str]:
    """The wheel-field figures written beside ``--plot`` (face and track)."""
    stem = str(Path(plot).with_suffix(""))
    return [stem + "_face.png", stem + "_track.png"]


def check_plot_name(flag: str, path: str) -> None:
    from matplotlib.backend_bases import FigureCanvasBase

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    suffix = Path(path).suffix.lower().lstrip(".")
    if Path(path).is_dir():
        raise BrakeMolError(
            f"{flag} {path}: is a directory; give a file name, e.g. {flag} "
            f"{os.path.join(path, 'run.png')}"
        )
    if not suffix:
        raise BrakeMolError(
            f"{flag} {path}: no file type; give a file name that ends in one "
            f"(.png, .pdf, .svg, ...), e.g. {flag} {path}.png"
        )
    if suffix not in formats:
        raise BrakeMolError(
            f"{flag} {path}: cannot write .{suffix} figures; use one of "
            f"{', '.join('.' + f for f in formats)}{suggest(suffix, formats)}"
        )


def check_outputs(args, scene) -> None:
    """Every output path of the command, checked before the run (see check_writable)."""
    outputs: list[tuple[str, str]] = []
    if getattr(args, "csv", None) is not None:
        outputs.append(("--csv", args.csv))
    if getattr(args, "plot", None) is not None:
        check_plot_name("--plot", args.plot)
        outputs.append(("--plot", args.plot))
        if args.command == "run" and scene.wheel_model == "field":
            outputs += [("--plot", extra) for extra in wheel_plot_paths(args.plot)]
    seen: dict[str, tuple[str, str]] = {}
    for flag, path in outputs:
        check_writable(flag, path)
        key = os.path.realpath(path)
        if key in seen:
            raise BrakeMolError(
                f"{seen[key][0]} {seen[key][1]} and {flag} {path}: the same "
                "file; give each output its own name"
            )
        seen[key] = (flag, path)


# ---------------------------------------------------------------------- parser


def progress_option(args):
    """Progress lines on stderr: every ``--progress-every`` seconds when given."""
    if getattr(args, "progress_every", None) is None:
        return True
    from brake_mol.progress import Progress

    return Progress(None, interval=args.progress_every)
