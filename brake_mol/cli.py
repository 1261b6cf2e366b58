"""Command line: ``brake-mol run | stop-time | sweep | validate`` (``brake-mol COMMAND --help``).

Every input is checked before any work and a bad one is refused in one line naming it, its
value and what is valid: the scene and its ``--set`` changes, the options of the chosen
method (an option the method does not take is refused, not ignored), the wheel options,
and every output path (writable, a file rather than a directory; nothing is created when
the run is refused). Output paths are used as given.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import sys
import textwrap
from pathlib import Path
from typing import Any, Sequence

from .errors import BrakeMolError
from .scene import Scene
from .scene_fields import FIELDS_BY_NAME, field_names, suggest, unknown_field_message

#: The CLI's defaults of the method options, per command: the help text states these and the
#: commands pass them to the method (each default is stated here only).
DEFAULTS: dict[str, dict[str, Any]] = {
    "run": {"rtol": 1e-6, "dt": 1e-3, "slip_sign": "kept"},
    "stop-time": {"rtol": 1e-8, "dt": 1e-3, "slip_sign": "kept"},
    "sweep": {"rtol": 1e-7, "dt": 1e-3, "slip_sign": "kept"},
}
#: The method options the CLI sets, and their flags.
METHOD_FLAGS = {"rtol": "--rtol", "atol": "--atol", "dt": "--dt", "slip_sign": "--slip-sign"}
#: The run command's wheel-field flags (``wheel_model = "field"`` only) and the simulate()
#: option each sets.
WHEEL_FLAGS = {"wheel_coupling": "wheel_coupling", "wheel_resolution": "wheel_resolution",
               "wheel_integrator": "wheel_integrator", "wheel_dt": "wheel_dt",
               "wheel_times": "wheel_snapshots"}
EXAMPLE_SCENES = ("example1", "example2", "example3", "example4")

_SCENE_TEXT = "SCENE is example1 .. example4 (the paper's examples) or a TOML file of scene fields."
_FIELDS_TEXT = textwrap.fill("Scene fields (see README): " + " ".join(field_names()), width=88)


def _examples(lines: Sequence[tuple[str, str]]) -> str:
    return "examples:\n" + "\n".join(f"  {cmd}   # {note}" if note else f"  {cmd}"
                                     for cmd, note in lines)


def _num(x: float) -> str:
    """A default as the help shows it: 1e-6, 0.001."""
    return re.sub(r"e([-+])0*(\d)", r"e\1\2", f"{x:g}").replace("e+", "e")


_RT = {c: _num(d["rtol"]) for c, d in DEFAULTS.items()}
#: Each command's examples (its --help epilog).
EXAMPLES: dict[str, list[tuple[str, str]]] = {
    "run": [
        ("brake-mol run example1 --plot example1.png", f"IDA, rtol {_RT['run']}"),
        ("brake-mol run example1 --method paper --plot paper.png",
         f"the paper's scheme, dt {_num(DEFAULTS['run']['dt'])}"),
        ("brake-mol run example2 --method cvode --rtol 1e-8 --csv ex2.csv", ""),
        ("brake-mol run my_brake.toml --set n_elements=50 --set omega0=20", "a scene file"),
        ("brake-mol run example1 --set n_elements=50 --set omega_prescribed=5", "pin-on-disc"),
        ("brake-mol run example1 --set wheel_model=field --set R=0.25 --plot ex1_wheel.png",
         "+ ex1_wheel_face.png, ex1_wheel_track.png"),
    ],
    "stop-time": [
        ("brake-mol stop-time example1 --set t_end=20",
         f"exact stick-slip with IDA, rtol {_RT['stop-time']}"),
        ("brake-mol stop-time example1 --set t_end=20 --set n_elements=50 --error-bar",
         "T* ± its error"),
        ("brake-mol stop-time example3 --set p_star=50", "Fig 9, one point"),
        ("brake-mol stop-time example1 --set t_end=20 --method paper --dt 2.5e-4",
         "the paper's scheme"),
    ],
    "sweep": [
        ("brake-mol sweep example3 p_star 20:500:200 --workers 2 --csv fig9_cli.csv "
         "--plot fig9.png", f"Fig 9, rtol {_RT['sweep']}; resumable"),
        ("brake-mol sweep example4 omega0 1,5,10,20,50 --csv fig10_cli.csv", "Fig 10"),
        ("brake-mol sweep example3 p_star 20:500:20 --set n_elements=40 --error-bars",
         "T* ± its error per point"),
    ],
    "validate": [
        ("brake-mol validate --quick", "small configurations, minutes"),
        ("brake-mol validate --quick --only fig09_10_sweeps --outdir /tmp/report", "one section"),
    ],
}


def _epilog(command: str) -> str:
    if command == "validate":
        return _examples(EXAMPLES[command]) + "\n"
    return f"{_SCENE_TEXT}\n\n{_examples(EXAMPLES[command])}\n\n{_FIELDS_TEXT}\n"


#: The main --help epilog (each command's --help has its own examples).
EPILOG = f"""\
{_SCENE_TEXT}

{_examples([(EXAMPLES[c][0][0], EXAMPLES[c][0][1]) for c in EXAMPLES])}
  brake-mol COMMAND --help   # each command's options and examples

{_FIELDS_TEXT}
"""


# ---------------------------------------------------------------------- the scene
def _example_value(key: str) -> str:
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


def parse_set(item: str) -> tuple[str, Any]:
    """One ``--set NAME=VALUE``: the field name and its value (an int, float, bool, ``none``
    for a free wheel, or a string), or :class:`BrakeMolError` in one line."""
    names = field_names()
    if "=" not in item:
        key = item.strip()
        example = key if key in names else "n_elements"
        hint = "" if key in names else suggest(key, names)
        raise BrakeMolError(f"--set {item!r}: expected NAME=VALUE, e.g. --set "
                            f"{example}={_example_value(example)}{hint}")
    key, text = (x.strip() for x in item.split("=", 1))
    if not key:
        raise BrakeMolError(f"--set {item!r}: no field name before '='; expected NAME=VALUE, "
                            "e.g. --set n_elements=50")
    if key not in names:
        if key in FIELDS_BY_NAME:
            raise BrakeMolError(f"--set {item}: {key} is Python only (a FrictionLaw), not "
                                "settable from the command line")
        raise BrakeMolError(f"--set {item}: " + unknown_field_message(key, names))
    if not text:
        raise BrakeMolError(f"--set {item!r}: no value after '='; e.g. --set "
                            f"{key}={_example_value(key)}")
    value = _parse_value(text)
    if FIELDS_BY_NAME[key].kind == "speed" and value in ("none", "None"):
        value = None  # omega_prescribed=none: a free wheel
    return key, value


def load_scene(name: str, sets: Sequence[str] = ()) -> Scene:
    """A scene from ``exampleN`` or a TOML path, with ``name=value`` overrides."""
    if re.fullmatch(r"example\d+", name):
        if name not in EXAMPLE_SCENES:
            raise BrakeMolError(f"scene {name!r}: no such paper example; the paper has examples "
                                "1, 2, 3 and 4 (example1 .. example4)")
        scene = Scene.paper_example(int(name[7:]))
    elif Path(name).suffix == ".toml" or Path(name).exists():
        scene = Scene.from_toml(Path(name))
    else:
        raise BrakeMolError(f"scene {name!r}: expected example1 .. example4 or a TOML file"
                            f"{suggest(name, EXAMPLE_SCENES)}")
    changes = dict(parse_set(item) for item in sets)
    return scene.replace(**changes) if changes else scene


def _validate(args) -> int:
    import importlib.util

    report = Path(__file__).resolve().parents[1] / "validation" / "report.py"
    if not report.exists():
        raise BrakeMolError(f"{report}: not found; 'validate' needs the source checkout "
                            "(pip install -e .)")
    spec = importlib.util.spec_from_file_location("brake_mol_report", report)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    if args.only is not None:
        names = [s[0] for s in mod.SECTIONS]
        given = [x.strip() for x in args.only.split(",")]
        for x in given:
            if x not in names:
                raise BrakeMolError(f"--only {args.only}: no section {x!r}"
                                    f"{suggest(x, names) or '; sections: ' + ', '.join(names)}")
    if args.outdir is not None and Path(args.outdir).exists() and not Path(args.outdir).is_dir():
        raise BrakeMolError(f"--outdir {args.outdir}: is a file, not a folder")
    argv = (["--quick"] if args.quick else []) + (["--outdir", args.outdir] if args.outdir else []) \
        + (["--only", args.only] if args.only else [])
    status = mod.main(argv)
    return 0 if all(s.startswith("ok") for s in status.values()) else 1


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


def _parse_value(text: str):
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
def _adaptive(args) -> bool:
    from .solvers.base import method_info

    return method_info(args.method).adaptive


def _show_option(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _method_options(args) -> dict:
    """The method options of ``args.command`` for ``args.method``: the CLI's defaults
    (:data:`DEFAULTS`) of the options the method takes, and the given flags. A flag the
    method does not take (``--rtol`` with the fixed-step scheme, ``--dt`` with an adaptive
    one) is refused in one line."""
    from .solvers.base import METHODS, method_info

    info = method_info(args.method)
    given = {k: getattr(args, k) for k in METHOD_FLAGS if getattr(args, k, None) is not None}
    for key, value in given.items():
        if key not in info.options:
            kind = ("adaptive: its steps follow the tolerances" if info.adaptive else
                    "a fixed-step scheme: no error control")
            takes = [flag for k, flag in METHOD_FLAGS.items() if k in info.options]
            able = [m for m, i in METHODS.items() if key in i.options]
            raise BrakeMolError(f"{METHOD_FLAGS[key]} {_show_option(value)}: not taken by "
                                f"--method {args.method} ({kind}; it takes "
                                f"{', '.join(takes) or 'none of these'}); "
                                f"{METHOD_FLAGS[key]} is for --method {' or '.join(able)}")
    opts = {k: v for k, v in DEFAULTS[args.command].items() if k in info.options}
    opts.update(given)
    return opts


def _needs_adaptive(flag: str, args) -> None:
    from .solvers.base import METHODS

    if not _adaptive(args):
        able = " or ".join(m for m, i in METHODS.items() if i.adaptive)
        raise BrakeMolError(f"{flag}: needs an adaptive method ({able}), not --method "
                            f"{args.method} (it has no tolerance)")


def _wheel_options(args, scene) -> dict:
    """simulate() options of the wheel field from the run command's flags (refused unless
    ``wheel_model = "field"``)."""
    given = {f: getattr(args, f) for f in WHEEL_FLAGS if getattr(args, f, None) is not None}
    if given and scene.wheel_model != "field":
        flag, value = next(iter(given.items()))
        raise BrakeMolError(f"--{flag.replace('_', '-')} {_show_option(value)}: an option of "
                            f"the wheel temperature field, and the scene has wheel_model = "
                            f"{scene.wheel_model!r}; add --set wheel_model=field or drop it")
    out: dict = {}
    for flag, value in given.items():
        if flag in ("wheel_resolution", "wheel_dt") and not (math.isfinite(value) and value > 0):
            raise BrakeMolError(f"--{flag.replace('_', '-')} {value!r}: must be a finite "
                                "number > 0")
        if flag == "wheel_times":
            value = parse_values(value, "--wheel-times")
        out[WHEEL_FLAGS[flag]] = value
    return out


# ---------------------------------------------------------------------- output paths
def _wheel_plot_paths(plot: str) -> list[str]:
    """The wheel-field figures written beside ``--plot`` (face and track)."""
    stem = str(Path(plot).with_suffix(""))
    return [stem + "_face.png", stem + "_track.png"]


def _check_plot_name(flag: str, path: str) -> None:
    from matplotlib.backend_bases import FigureCanvasBase

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    suffix = Path(path).suffix.lower().lstrip(".")
    if Path(path).is_dir():
        raise BrakeMolError(f"{flag} {path}: is a directory; give a file name, e.g. {flag} "
                            f"{os.path.join(path, 'run.png')}")
    if not suffix:
        raise BrakeMolError(f"{flag} {path}: no file type; give a file name that ends in one "
                            f"(.png, .pdf, .svg, ...), e.g. {flag} {path}.png")
    if suffix not in formats:
        raise BrakeMolError(f"{flag} {path}: cannot write .{suffix} figures; use one of "
                            f"{', '.join('.' + f for f in formats)}{suggest(suffix, formats)}")


def check_writable(flag: str, path: str) -> None:
    """Refuse an output path that cannot be written, before any work and creating nothing:
    an empty name, a directory, a missing or non-directory parent, no permission. An
    existing file is opened for appending (its contents stay as they are); a new one is
    created and removed."""
    if not path:
        raise BrakeMolError(f"{flag} {path!r}: an empty file name")
    p = Path(path)
    if p.is_dir():
        raise BrakeMolError(f"{flag} {path}: is a directory; give a file name")
    parent = p.parent
    if not p.exists():
        if not parent.exists():
            raise BrakeMolError(f"{flag} {path}: the directory {parent} does not exist")
        if not parent.is_dir():
            raise BrakeMolError(f"{flag} {path}: {parent} is not a directory")
    try:
        if p.exists():
            with open(p, "ab"):
                pass
        else:
            fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            os.close(fd)
            os.unlink(p)
    except OSError as exc:
        raise BrakeMolError(f"{flag} {path}: cannot write this file ({exc.strerror or exc})") \
            from None


def _check_outputs(args, scene) -> None:
    """Every output path of the command, checked before the run (see check_writable)."""
    outputs: list[tuple[str, str]] = []
    if getattr(args, "csv", None) is not None:
        outputs.append(("--csv", args.csv))
    if getattr(args, "plot", None) is not None:
        _check_plot_name("--plot", args.plot)
        outputs.append(("--plot", args.plot))
        if args.command == "run" and scene.wheel_model == "field":
            outputs += [("--plot", extra) for extra in _wheel_plot_paths(args.plot)]
    seen: dict[str, tuple[str, str]] = {}
    for flag, path in outputs:
        check_writable(flag, path)
        key = os.path.realpath(path)
        if key in seen:
            raise BrakeMolError(f"{seen[key][0]} {seen[key][1]} and {flag} {path}: the same "
                                "file; give each output its own name")
        seen[key] = (flag, path)


# ---------------------------------------------------------------------- parser
class _Parser(argparse.ArgumentParser):
    """argparse with its errors in one line (``brake-mol: error: …``, exit status 2), an
    invalid choice with its close match."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:
            message += suggest(m.group(1), re.findall(r"'([^']*)'", m.group(2)))
        message = " ".join(message.split())
        self.exit(2, f"brake-mol: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    from . import __version__
    from .solvers import DEFAULT_METHOD, METHODS

    adaptive = "/".join(m for m, i in METHODS.items() if i.adaptive)
    fixed = "/".join(m for m, i in METHODS.items() if not i.adaptive)
    parser = _Parser(
        prog="brake-mol",
        description="Simulate a wheel braked by a thermoviscoelastic beam "
                    "(Bajkowski, Fernández, Kuttler & Shillor 2003).",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"brake-mol {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help: str):
        return sub.add_parser(name, help=help, epilog=_epilog(name),
                              formatter_class=argparse.RawDescriptionHelpFormatter)

    def common(p, name: str):
        d = DEFAULTS[name]
        p.add_argument("scene", metavar="SCENE", help="example1..example4 or a TOML file")
        p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                       help="change a scene field (repeatable; the fields are listed below)")
        p.add_argument("--method", default=DEFAULT_METHOD, choices=METHODS,
                       help=f"time integrator (default {DEFAULT_METHOD})")
        p.add_argument("--dt", type=float,
                       help=f"time step of --method {fixed} (default {_num(d['dt'])})")
        p.add_argument("--slip-sign", choices=("kept", "paper"),
                       help=f"--method {fixed}: friction direction sgn(s) kept or +1, the "
                            f"paper's (default {d['slip_sign']})")
        p.add_argument("--rtol", type=float,
                       help=f"relative tolerance of --method {adaptive} (default {_num(d['rtol'])})")
        p.add_argument("--atol", type=float,
                       help=f"absolute tolerance of --method {adaptive} (default rtol x each "
                            "unknown's typical size)")

    run = command("run", "simulate a scene and print a summary")
    common(run, "run")
    run.add_argument("--plot", metavar="FILE.png", help="write the paper's panels (Figs 3-5) here")
    run.add_argument("--csv", metavar="FILE.csv", help="write the time series here")
    run.add_argument("--wheel-coupling", choices=("staggered", "monolithic"),
                     help="wheel_model=field: the field after the mechanics (staggered, "
                          "default) or in IDA's state (monolithic)")
    run.add_argument("--wheel-resolution", type=float, metavar="N",
                     help="wheel_model=field: elements per patch radius (default 2.5)")
    run.add_argument("--wheel-integrator", choices=("modal", "bdf2"),
                     help="wheel_model=field, staggered: exact in the eigenmodes (modal, "
                          "default) or BDF2")
    run.add_argument("--wheel-dt", type=float,
                     help="wheel_model=field, staggered: output step (modal) or time step "
                          "(BDF2)")
    run.add_argument("--wheel-times", metavar="T1,T2,...",
                     help="wheel_model=field: times of the contact-face snapshots (default: "
                          "four, end included)")
    sw = command("sweep", "T* over a parameter (Figs 9-10); resumable with --csv")
    common(sw, "sweep")
    sw.add_argument("param", metavar="PARAM", help="scene field to sweep, e.g. p_star or omega0")
    sw.add_argument("values", metavar="VALUES",
                    help="start:stop:num (evenly spaced, num points) or a comma list")
    sw.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    sw.add_argument("--csv", metavar="FILE.csv",
                    help="append each finished point here; a rerun skips the points it holds")
    sw.add_argument("--plot", metavar="FILE.png", help="plot T* against PARAM")
    sw.add_argument("--error-bars", action="store_true",
                    help="each point with its error bar (stop-time --error-bar per point)")
    va = command("validate", "regenerate validation/REPORT.md (figures, tables)")
    va.add_argument("--quick", action="store_true", help="small configurations (minutes)")
    va.add_argument("--outdir", help="output folder (default validation/, or validation/quick/)")
    va.add_argument("--only", help="comma list of section scripts")
    st = command("stop-time", "print the stopping time T* (inf: not stopped by t_end)")
    common(st, "stop-time")
    st.add_argument("--error-bar", action="store_true",
                    help="also run the companions (rtol/10, twice the elements, and the exact "
                         "inclusion for regularised friction) and print T* ± its error")
    for p in (run, st, sw):
        p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return parser


# ---------------------------------------------------------------------- commands
def _prepare(args) -> tuple[Scene, dict]:
    """Every input of a run, stop-time or sweep command checked (nothing run yet): the
    scene, the method options, the command's own flags and the output paths."""
    scene = load_scene(args.scene, args.set)
    opts = _method_options(args)
    if args.command == "run":
        opts.update(_wheel_options(args, scene))
    elif args.command == "sweep":
        names = field_names()
        if args.param not in names:
            raise BrakeMolError("sweep PARAM: " + unknown_field_message(args.param, names))
        args.values = parse_values(args.values)
        if args.workers < 1:
            raise BrakeMolError(f"--workers {args.workers}: must be an integer >= 1")
        if args.error_bars:
            _needs_adaptive("--error-bars", args)
    elif args.command == "stop-time" and args.error_bar:
        _needs_adaptive("--error-bar", args)
    _check_outputs(args, scene)
    return scene, opts


def _one_line(exc: BaseException) -> str:
    return " ".join(line.strip() for line in str(exc).splitlines() if line.strip())


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "validate":
            return _validate(args)
        scene, opts = _prepare(args)
        if args.command == "run":
            return _run(args, scene, opts)
        if args.command == "sweep":
            return _sweep(args, scene, opts)
        return _stop_time(args, scene, opts)
    except (BrakeMolError, ValueError, OSError) as exc:
        print(f"brake-mol: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("brake-mol: interrupted", file=sys.stderr)
        return 130


def _run(args, scene: Scene, opts: dict) -> int:
    """``run``: simulate, print the summary, write the CSV and the figures."""
    from .solvers import simulate

    if _adaptive(args) and not args.quiet:
        opts["progress"] = True
    sol = simulate(scene, method=args.method, **opts)
    print(sol.summary())
    if sol.status == "interrupted":
        print(f"interrupted: {sol.message}; the outputs below hold the run up to there")
    if args.csv:
        sol.to_csv(args.csv)
        print(f"wrote {args.csv}")
    if args.plot:
        from .plotting import plot_solution

        plot_solution(sol, args.plot)
        print(f"wrote {args.plot}")
        if sol.wheel is not None and sol.wheel.model == "field":
            from .plotting import plot_wheel_face, plot_wheel_track

            face, track = _wheel_plot_paths(args.plot)
            plot_wheel_face(sol, face)
            plot_wheel_track(sol, track)
            print(f"wrote {face}\nwrote {track}")
    return 130 if sol.status == "interrupted" else 0


def _sweep(args, scene: Scene, opts: dict) -> int:
    """``sweep``: T* at each value, printed, appended to the CSV, plotted."""
    from .estimate import format_with_error
    from .sweep import sweep

    values = args.values
    res = sweep(scene, args.param, values, method=args.method, workers=args.workers,
                out=args.csv, error_bars=args.error_bars, progress=not args.quiet, **opts)
    for i, (v, T, e) in enumerate(zip(res.values, res.stop_times, res.errors)):
        shown = (format_with_error(float(T), float(res.stop_time_errors[i])) +
                 ("  (near a jump)" if res.near_jump[i] else "")
                 if args.error_bars and not e else f"{float(T):.6g}")
        print(f"{args.param} = {v:.6g}  T* = {shown}" + (f"  FAILED {e}" if e else ""))
    print(f"{len(values)} points, {int(res.failed.sum())} failed, "
          f"{res.meta['computed']} computed in {res.meta['wall_time']:.2f} s")
    if args.csv:
        print(f"wrote {args.csv}")
    if args.plot:
        from .plotting import plot_sweep

        plot_sweep(res, args.plot)
        print(f"wrote {args.plot}")
    return 0


def _stop_time(args, scene: Scene, opts: dict) -> int:
    """``stop-time``: T* with the settings used, or with its error bar."""
    from .solvers import stop_time_run, stop_time_scene

    scene = stop_time_scene(scene, args.method)
    if args.error_bar:
        from .estimate import stopping_time_estimate

        est = stopping_time_estimate(scene, method=args.method, **opts)
        print(est)
        for r in est.runs:
            print(f"  {r['label']:<10} n_elements={r['n_elements']:<5} rtol={r['rtol']:<7g} "
                  f"friction={r['friction']:<11} T* = {r['stop_time']:.10g}  "
                  f"({r['wall_time']:.2f} s)")
        print(f"  cost {est.wall_time:.2f} s, {est.cost_ratio:.1f}x the query")
        return 0
    sol = stop_time_run(scene, args.method, **opts,
                        **({"progress": True} if _adaptive(args) and not args.quiet else {}))
    if _adaptive(args) and scene.friction != "switching":
        opts["eps"] = scene.eps  # the exact inclusion has no ε
    detail = ", ".join(f"{k}={v:g}" for k, v in opts.items() if isinstance(v, float))
    where = (f"  [method {args.method}{', ' + detail if detail else ''}, {scene.n_elements} "
             f"elements, friction {scene.friction}]")
    if sol.status == "interrupted":
        print(f"T* not reached: {sol.message}{where}")
        return 130
    if sol.stop_time is None:
        print(f"T* = inf (not stopped by t_end = {scene.t_end:g}){where}")
    else:
        note = ("the fixed-step scheme's error is O(dt) and it chatters in stick phases"
                if not _adaptive(args) else
                "integration error ~ rtol; --error-bar adds the mesh and friction parts")
        print(f"T* = {sol.stop_time:.6g}{where}\n   ({note})")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
