"""The ``brake-mol`` argument parser: the commands, their options and their examples
(each command's ``--help`` epilog), with argparse's errors in one line."""

from __future__ import annotations

import argparse
import math
import re
import textwrap
from collections.abc import Sequence

from brake_mol.cli.examples import EXAMPLES, _num
from brake_mol.cli.inputs import DEFAULTS, scene_arguments
from brake_mol.scene.fields import field_names, suggest
from brake_mol.scene.scene import PRESETS

_SCENE_TEXT = "SCENE is example1 .. example4 (the paper's examples) or a TOML file of scene fields."


_FIELDS_TEXT = textwrap.fill(
    "Scene fields (see docs/reference/scene-fields): " + " ".join(field_names()), width=88
)


def _examples(lines: Sequence[tuple[str, str]]) -> str:
    return "examples:\n" + "\n".join(
        f"  {cmd}   # {note}" if note else f"  {cmd}" for cmd, note in lines
    )


def _epilog(command: str) -> str:
    if command == "validate":
        return _examples(EXAMPLES[command]) + "\n"
    if command in ("design", "pareto"):
        return (
            "DESIGN is a design file (brake-mol design NAME --show prints one) or a built-in "
            f"design.\n\n{_examples(EXAMPLES[command])}\n"
        )
    return f"{_SCENE_TEXT}\n\n{_examples(EXAMPLES[command])}\n\n{_FIELDS_TEXT}\n"


#: The main --help epilog (each command's --help has its own examples).
EPILOG = f"""\
{_SCENE_TEXT}

{_examples([(EXAMPLES[c][0][0], EXAMPLES[c][0][1]) for c in EXAMPLES])}
  brake-mol COMMAND --help   # each command's options and examples

{_FIELDS_TEXT}
"""


class _Parser(argparse.ArgumentParser):
    """argparse with its errors in one line (``brake-mol: error: …``, exit status 2), an
    invalid choice with its close match."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:
            message += suggest(m.group(1), re.findall(r"'([^']*)'", m.group(2)))
        message = " ".join(message.split())
        self.exit(2, f"brake-mol: error: {message} (see {self.prog} --help)\n")


def option_flags(
    p,
    command: str,
    defaults: dict,
    adaptive: str,
    fixed: str,
    groups: tuple[str, ...] = ("adaptive", "fixed"),
) -> None:
    """The flags of the options declared with one (:data:`brake_mol.solvers.options.OPTIONS`)
    for ``command``: their meaning, the methods that take them and the command's default."""
    from brake_mol.solvers.options import GROUPS, OPTIONS

    for name, o in OPTIONS.items():
        if not o.flag or o.group not in groups or command not in o.commands:
            continue
        who = {"adaptive": f" (--method {adaptive})", "fixed": f" (--method {fixed})"}.get(
            o.group, ""
        )
        if name in GROUPS["adaptive"] and name in GROUPS["fixed"]:
            who = ""  # every method takes it
        default = defaults.get(name, o.default if o.group != "wheel" else None)
        shown = (
            ""
            if default is None
            else f" (default {_num(default) if isinstance(default, float) else default})"
        )
        kw: dict = {
            "dest": o.flag[2:].replace("-", "_"),
            "help": (o.meaning + who + shown).replace("%", "%%"),
        }
        if o.flag_type is bool:  # a switch: given, True; absent, the method's default
            kw.update(action="store_const", const=True, default=None)
            kw["help"] = (o.meaning + who).replace("%", "%%")
        elif o.choices:
            kw["choices"] = o.choices
        elif o.flag_type is not None:
            kw["type"] = o.flag_type
        else:
            kw["metavar"] = "T1,T2,..."
        p.add_argument(o.flag, **kw)


def _positive_seconds(text: str) -> float:
    """``--progress-every``: a finite number of seconds > 0."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a number of seconds > 0")
    return value


def build_parser() -> argparse.ArgumentParser:
    from brake_mol._version import __version__
    from brake_mol.solvers import DEFAULT_METHOD, METHODS

    adaptive = "/".join(m for m, i in METHODS.items() if i.adaptive)
    fixed = "/".join(m for m, i in METHODS.items() if not i.adaptive)
    parser = _Parser(
        prog="brake-mol",
        description="Simulate a wheel braked by a thermoviscoelastic beam "
        "(Bajkowski, Fernández, Kuttler & Shillor 2003).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"brake-mol {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help: str):
        return sub.add_parser(
            name,
            help=help,
            epilog=_epilog(name),
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )

    def common(p, name: str):
        d = DEFAULTS[name]
        scene_arguments(p, "change a scene field (repeatable; the fields are listed below)")
        p.add_argument(
            "--preset",
            choices=tuple(PRESETS),
            help="apply a preset of model choices before --set (Scene.preset: "
            + "; ".join(
                f"{k}: {', '.join(f'{a}={b}' for a, b in v.items())}" for k, v in PRESETS.items()
            )
            + ")",
        )
        p.add_argument(
            "--method",
            default=DEFAULT_METHOD,
            choices=METHODS,
            help=f"time integrator (default {DEFAULT_METHOD})",
        )
        p.add_argument(
            "--write-scene",
            metavar="FILE.toml",
            help="write the scene (after --preset and --set) as a TOML file to edit, and stop",
        )
        option_flags(p, name, d, adaptive, fixed)

    def engine_options(p, what: str):
        p.add_argument(
            "--workers",
            type=int,
            default=1,
            help=f"processes for {what} (default 1); with --engine dask and no "
            "--scheduler, the LocalCluster's workers",
        )
        p.add_argument(
            "--engine",
            choices=("local", "dask"),
            default="local",
            help=f"where {what} run: this machine's processes (local, default) "
            "or a Dask cluster (dask; pip install 'brake-mol[dask]')",
        )
        p.add_argument(
            "--tls",
            metavar="DIR",
            help="--engine dask: the cluster's TLS certificates (ca.pem, node.pem, node.key; "
            "python -m brake_mol.parallel.security DIR makes them); a plain tcp:// "
            "scheduler must be on this machine (127.0.0.1, or an SSH tunnel to it)",
        )
        p.add_argument(
            "--scheduler",
            metavar="ADDRESS|FILE",
            help="--engine dask: the scheduler's address (tcp://127.0.0.1:8786, or "
            "tls://host:8786 with --tls) or its scheduler file (dask scheduler --host "
            "127.0.0.1 --scheduler-file sched.json); default: a LocalCluster of --workers "
            "processes on 127.0.0.1",
        )

    run = command("run", "simulate a scene and print a summary")
    common(run, "run")
    run.add_argument("--plot", metavar="FILE.png", help="write the paper's panels (Figs 3-5) here")
    run.add_argument(
        "--csv",
        metavar="FILE.csv",
        help="write the time series here (every k-th saved row: at most ~5000 rows by default)",
    )
    run.add_argument(
        "--every",
        type=int,
        metavar="K",
        help="--csv keeps every K-th saved row (1: all; default: at most ~5000 rows)",
    )
    option_flags(run, "run", {}, adaptive, fixed, groups=("wheel",))
    sw = command("sweep", "T* over a parameter or a grid (Figs 9-10); resumable with --csv")
    common(sw, "sweep")
    sw.add_argument(
        "grid",
        nargs="+",
        metavar="PARAM VALUES",
        help="a scene field to sweep (e.g. p_star or omega0) and its values: "
        "start:stop:num (evenly spaced, num points) or a comma list; "
        "several pairs make a grid (every combination)",
    )
    engine_options(sw, "the points")
    sw.add_argument(
        "--csv",
        metavar="FILE.csv",
        help="append each finished point here; a rerun skips the points it holds",
    )
    sw.add_argument(
        "--overwrite",
        action="store_true",
        help="--csv holds another sweep (other scene, method or options): start it afresh "
        "instead of refusing",
    )
    sw.add_argument(
        "--out",
        metavar="FILE.nc",
        help="write the result as NetCDF (xarray; bm.load_sweep reads it back; "
        "needs the [dask] extra)",
    )
    sw.add_argument(
        "--plot", metavar="FILE.png", help="plot T* against PARAM (a grid of two: the map of T*)"
    )
    sw.add_argument(
        "--t-end",
        type=float,
        metavar="T",
        help="each point looks no further than T (default: until its wheel stops; "
        "--set t_end=T caps it too)",
    )
    sw.add_argument(
        "--error-bars",
        action="store_true",
        help="each point with its error bar (stop-time --error-bar per point)",
    )
    from brake_mol.cli.propagate import add_arguments as propagate_arguments

    pr = command("propagate", "the distribution of T* (or other outputs) when inputs vary")
    common(pr, "propagate")
    propagate_arguments(pr, engine_options)
    from brake_mol.cli.design import add_arguments as design_arguments

    de = command("design", "the fastest braking schedule within temperature, wear, chatter limits")
    design_arguments(de, engine_options, "design")
    pa = command("pareto", "the Pareto front between stopping time, temperature and wear")
    design_arguments(pa, engine_options, "pareto")
    from brake_mol.cli.analysis import add_arguments as analysis_arguments

    sc = command("scales", "the scene's time and length scales, and what a run of it needs")
    stab = command("stability", "is steady sliding stable? complex eigenvalues of the beam")
    analysis_arguments(sc, stab)
    from brake_mol.cli.sensitivities import add_arguments as sensitivities_arguments

    se = command(
        "sensitivities", "d T*, d(peak tip temperature), d(wear) per parameter, with errors"
    )
    sensitivities_arguments(se)
    sn = command("scene", "write a commented scene TOML to start from (--physical: SI inputs)")
    sn.add_argument("action", choices=("new",), help="new: a template")
    sn.add_argument(
        "--physical",
        action="store_true",
        help="a brake in SI units: every physical input with its unit and default",
    )
    sn.add_argument("--out", metavar="FILE.toml", help="write it here (default: stdout)")
    va = command("validate", "regenerate validation/REPORT.md (figures, tables)")
    va.add_argument("--quick", action="store_true", help="small configurations (minutes)")
    va.add_argument("--outdir", help="output folder (default validation/, or validation/quick/)")
    va.add_argument("--only", help="comma list of section scripts")
    st = command("stop-time", "print the stopping time T*: runs until the wheel stops")
    common(st, "stop-time")
    st.add_argument(
        "--t-end",
        type=float,
        metavar="T",
        help="look no further than T (default: until the wheel stops; the scene's t_end is "
        "only the first horizon; --set t_end=T caps it too)",
    )
    st.add_argument(
        "--error-bar",
        action="store_true",
        help="also run the companions (rtol/10, twice the elements, and the exact "
        "inclusion for regularised friction) and print T* ± its error",
    )
    idf = command("identify", "fit scene fields to measured series (a CSV file)")
    idf.add_argument("scene", metavar="SCENE", help="example1..example4 or a TOML file")
    idf.add_argument(
        "data",
        metavar="DATA.csv",
        help="a t column, series columns (omega, wheel_contact_temperature, "
        "tip_temperature, tip_displacement, wear, friction_force, "
        "frictional_power) and optional sigma_SERIES columns; '#' lines "
        "are comments; or built-in synthetic data: example1-omega "
        "(example1, t_end=2), example1-pin (example1, t_end=1, "
        "omega_prescribed=5)",
    )
    idf.add_argument(
        "--series",
        metavar="NAME,NAME,...",
        help="the columns of DATA.csv to fit (with their sigma_SERIES columns); "
        "default every column, which must then all be measured series "
        "(a 'brake-mol run --csv' file holds more: name the ones to fit)",
    )
    idf.add_argument(
        "--fit",
        required=True,
        metavar="NAME,NAME,...",
        help="the scene fields to fit, e.g. lambda1,lambda3",
    )
    idf.add_argument(
        "--bounds",
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help="bounds of a fitted field (repeatable; default: the field's range "
        "clipped to [value/10, 10 value])",
    )
    idf.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="change a scene field (repeatable)",
    )
    idf.add_argument(
        "--preset", choices=tuple(PRESETS), help="apply a preset of model choices before --set"
    )
    idf.add_argument(
        "--method",
        default=DEFAULT_METHOD,
        choices=METHODS,
        help=f"time integrator of the forward runs (default {DEFAULT_METHOD}; "
        "friction auto: the exact stick-slip inclusion)",
    )
    option_flags(idf, "identify", {"rtol": 1e-8}, adaptive, fixed)
    engine_options(idf, "the forward runs")
    idf.add_argument(
        "--multistart",
        type=int,
        default=0,
        metavar="K",
        help="K extra starts from Latin-hypercube points within the bounds",
    )
    idf.add_argument(
        "--stages",
        type=int,
        default=1,
        metavar="S",
        help="fit on growing horizons first (1/2^(S-1), ..., 1/2 of the data's "
        "span): long stick-slip runs from a rough first guess (default 1)",
    )
    idf.add_argument(
        "--no-rescue",
        action="store_true",
        help="keep the first fit even if its residuals are not noise-like (by "
        "default it is fitted again with --stages 3, then on the whole record from a "
        "grid search of each parameter)",
    )
    idf.add_argument("--plot", metavar="FILE.png", help="data, fit and residuals per series")
    for p in (run, st, sw, idf, pr):
        p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    for p in (run, st):
        p.add_argument(
            "--progress-every",
            type=_positive_seconds,
            metavar="SECONDS",
            help="wall time between progress lines on stderr (default 0.2 s on a terminal, "
            "10 s into a file or a pipe)",
        )
    return parser
