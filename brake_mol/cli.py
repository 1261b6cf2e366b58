"""Command line: ``brake-mol run | stop-time | sweep | identify | validate`` (``brake-mol COMMAND --help``).

Every input is checked before any work and a bad one is refused in one line naming it, its
value and what is valid: the scene and its ``--set`` changes, the options of the chosen
method (an option the method does not take is refused, not ignored), the wheel options,
and every output path (writable, a file rather than a directory; nothing is created when
the run is refused). Output paths are used as given.
"""
from __future__ import annotations

import argparse
import re
import sys
import textwrap
from pathlib import Path
from typing import Sequence

from .errors import BrakeMolError
from .scene import Scene
from .cli_inputs import (DEFAULTS, adaptive, check_outputs, check_writable, load_scene,
                         method_options, needs_adaptive, parse_set, parse_values,
                         wheel_options, wheel_plot_paths)
from .scene_fields import field_names, suggest, unknown_field_message

__all__ = ["main", "build_parser", "DEFAULTS", "EPILOG", "EXAMPLES", "load_scene", "parse_set",
           "parse_values", "check_writable"]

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
        ("brake-mol sweep example3 p_star 20:500:20 omega0 1:30:6 --set n_elements=10 "
         "--workers 2 --csv map_grid.csv --out map_grid.nc --plot map_grid.png",
         "a grid: T*(p*, omega0), NetCDF for xarray"),
        ("brake-mol sweep example3 p_star 20:500:40 omega0 1:30:10 --set n_elements=10 "
         "--engine dask --workers 2 --out map_local_cluster.nc",
         "on a Dask LocalCluster (pip install 'brake-mol[dask]'); a cluster: --scheduler "
         "tcp://HOST:8786 or a scheduler file"),
    ],
    "identify": [
        ("brake-mol identify example1 example1-omega --set t_end=2 --set n_elements=10 "
         "--set lambda1=0.35 --fit lambda1,lambda3 --plot fit.png",
         "built-in noisy data of a braking run; bounds: each field's range within "
         "[value/10, 10 value]"),
        ("brake-mol identify example1 example1-pin --set t_end=1 --set omega_prescribed=5 "
         "--set n_elements=10 --set lambda1=0.3 --set k_wear=3e-4 --fit lambda1,k_wear "
         "--bounds k_wear=1e-6:1e-2 --workers 2",
         "a pin-on-disc test, from a wrong start (the data's are 0.4 and 1e-4): friction "
         "force and wear"),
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

    def engine_options(p, what: str):
        p.add_argument("--workers", type=int, default=1,
                       help=f"processes for {what} (default 1); with --engine dask and no "
                            "--scheduler, the LocalCluster's workers")
        p.add_argument("--engine", choices=("local", "dask"), default="local",
                       help=f"where {what} run: this machine's processes (local, default) "
                            "or a Dask cluster (dask; pip install 'brake-mol[dask]')")
        p.add_argument("--scheduler", metavar="ADDRESS|FILE",
                       help="--engine dask: the scheduler's address (tcp://host:8786) or its "
                            "scheduler file (default: a LocalCluster of --workers processes)")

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
    sw = command("sweep", "T* over a parameter or a grid (Figs 9-10); resumable with --csv")
    common(sw, "sweep")
    sw.add_argument("grid", nargs="+", metavar="PARAM VALUES",
                    help="a scene field to sweep (e.g. p_star or omega0) and its values: "
                         "start:stop:num (evenly spaced, num points) or a comma list; "
                         "several pairs make a grid (every combination)")
    engine_options(sw, "the points")
    sw.add_argument("--csv", metavar="FILE.csv",
                    help="append each finished point here; a rerun skips the points it holds")
    sw.add_argument("--out", metavar="FILE.nc",
                    help="write the result as NetCDF (xarray; bm.load_sweep reads it back; "
                         "needs the [dask] extra)")
    sw.add_argument("--plot", metavar="FILE.png",
                    help="plot T* against PARAM (a grid of two: the map of T*)")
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
    idf = command("identify", "fit scene fields to measured series (a CSV file)")
    idf.add_argument("scene", metavar="SCENE", help="example1..example4 or a TOML file")
    idf.add_argument("data", metavar="DATA.csv",
                     help="a t column, series columns (omega, wheel_contact_temperature, "
                          "tip_temperature, tip_displacement, wear, friction_force, "
                          "frictional_power) and optional sigma_<series> columns; '#' lines "
                          "are comments; or built-in synthetic data: example1-omega "
                          "(example1, t_end=2), example1-pin (example1, t_end=1, "
                          "omega_prescribed=5)")
    idf.add_argument("--series", metavar="NAME,NAME,...",
                     help="the columns of DATA.csv to fit (with their sigma_ columns); "
                          "default every column, which must then all be measured series "
                          "(a 'brake-mol run --csv' file holds more: name the ones to fit)")
    idf.add_argument("--fit", required=True, metavar="NAME,NAME,...",
                     help="the scene fields to fit, e.g. lambda1,lambda3")
    idf.add_argument("--bounds", action="append", default=[], metavar="NAME=LO:HI",
                     help="bounds of a fitted field (repeatable; default: the field's range "
                          "clipped to [value/10, 10 value])")
    idf.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     help="change a scene field (repeatable)")
    idf.add_argument("--method", default=DEFAULT_METHOD, choices=METHODS,
                     help=f"time integrator of the forward runs (default {DEFAULT_METHOD}; "
                          "friction auto: the exact stick-slip inclusion)")
    idf.add_argument("--rtol", type=float, help=f"relative tolerance of --method {adaptive} "
                     "(default 1e-8; difference step sqrt(rtol))")
    idf.add_argument("--atol", type=float, help=f"absolute tolerance of --method {adaptive}")
    idf.add_argument("--dt", type=float, help=f"time step of --method {fixed}")
    engine_options(idf, "the forward runs")
    idf.add_argument("--multistart", type=int, default=0, metavar="K",
                     help="K extra starts from Latin-hypercube points within the bounds")
    idf.add_argument("--stages", type=int, default=1, metavar="S",
                     help="fit on growing horizons first (1/2^(S-1), ..., 1/2 of the data's "
                          "span): long stick-slip runs from a rough first guess (default 1)")
    idf.add_argument("--no-rescue", action="store_true",
                     help="keep the first fit even if its residuals are not noise-like (by "
                          "default it is fitted again with --stages 3, then on the whole record from a "
                          "grid search of each parameter)")
    idf.add_argument("--plot", metavar="FILE.png", help="data, fit and residuals per series")
    for p in (run, st, sw, idf):
        p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return parser


# ---------------------------------------------------------------------- commands
def _prepare(args) -> tuple[Scene, dict]:
    """Every input of a run, stop-time or sweep command checked (nothing run yet): the
    scene, the method options, the command's own flags and the output paths."""
    scene = load_scene(args.scene, args.set)
    opts = method_options(args)
    if args.command == "run":
        opts.update(wheel_options(args, scene))
    elif args.command == "sweep":
        names = field_names()
        if len(args.grid) % 2:
            raise BrakeMolError(f"sweep {' '.join(args.grid)}: expected PARAM VALUES pairs "
                                "(e.g. p_star 20:500:200 omega0 1:30:30)")
        args.axes = {}
        for param, text in zip(args.grid[::2], args.grid[1::2]):
            if param not in names:
                raise BrakeMolError("sweep PARAM: " + unknown_field_message(param, names))
            if param in args.axes:
                raise BrakeMolError(f"sweep: {param} given twice")
            args.axes[param] = parse_values(text, f"{param} VALUES")
        args.param = ",".join(args.axes)
        if args.workers < 1:
            raise BrakeMolError(f"--workers {args.workers}: must be an integer >= 1")
        if args.scheduler and args.engine != "dask":
            raise BrakeMolError("--scheduler: needs --engine dask")
        if len(args.axes) > 2 and args.plot:
            raise BrakeMolError(f"--plot: a grid of {len(args.axes)} fields has no plot; "
                                "plot a grid of one or two")
        if args.engine == "dask":
            from .engines import need_extra

            need_extra("--engine dask")
        if args.out:
            from .engines import need_extra
            from .paths import check_writable

            if Path(args.out).suffix.lower() not in (".nc", ".nc4", ".netcdf"):
                raise BrakeMolError(f"--out {args.out}: a NetCDF file (.nc); the resumable "
                                    "CSV file is --csv")
            need_extra("--out (NetCDF)", "h5netcdf")
            check_writable("--out", args.out)
        if args.error_bars:
            needs_adaptive("--error-bars", args)
    elif args.command == "stop-time" and args.error_bar:
        needs_adaptive("--error-bar", args)
    check_outputs(args, scene)
    return scene, opts


def _one_line(exc: BaseException) -> str:
    return " ".join(line.strip() for line in str(exc).splitlines() if line.strip())


def main(argv: Sequence[str] | None = None) -> int:
    import warnings

    from .errors import EnergyBalanceWarning

    # the summary's status line says it already; no Python warning text on stderr
    warnings.simplefilter("ignore", EnergyBalanceWarning)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "validate":
            return _validate(args)
        if args.command == "identify":
            return _identify(args)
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

    if adaptive(args) and not args.quiet:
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

            face, track = wheel_plot_paths(args.plot)
            plot_wheel_face(sol, face)
            plot_wheel_track(sol, track)
            print(f"wrote {face}\nwrote {track}")
    return 130 if sol.status == "interrupted" else 0


def _sweep(args, scene: Scene, opts: dict) -> int:
    """``sweep``: T* at each value, printed, appended to the CSV, plotted."""
    from .estimate import format_with_error
    from .sweep import sweep

    import numpy as np

    grid = len(args.axes) > 1
    target = args.axes if grid else args.param
    values = None if grid else args.axes[args.param]
    res = sweep(scene, target, values, method=args.method, workers=args.workers,
                engine=args.engine, scheduler=args.scheduler, out=args.csv,
                error_bars=args.error_bars, progress=not args.quiet, **opts)
    names = list(res.axes)
    flat = res.values.reshape(-1, len(names))
    T_all = np.asarray(res.stop_times).ravel()
    E_all = np.asarray(res.errors, dtype=object).ravel()
    bars = None if res.stop_time_errors is None else np.asarray(res.stop_time_errors).ravel()
    near = None if res.near_jump is None else np.asarray(res.near_jump).ravel()
    shown_rows = len(T_all) if len(T_all) <= _PRINT_ROWS else 0
    for i in range(shown_rows):
        T, e = T_all[i], E_all[i]
        shown = (format_with_error(float(T), float(bars[i])) +
                 ("  (near a jump)" if near[i] else "")
                 if args.error_bars and not e else f"{float(T):.6g}")
        where = "  ".join(f"{n} = {v:.6g}" for n, v in zip(names, flat[i]))
        print(f"{where}  T* = {shown}" + (f"  FAILED {e}" if e else ""))
    if not shown_rows:
        ok = T_all[np.isfinite(T_all)]
        print(f"T* from {ok.min():.6g} to {ok.max():.6g} (median {np.median(ok):.6g}) over "
              f"the {len(T_all)} points" if ok.size else "no point stopped by t_end")
    shape = "x".join(str(len(a)) for a in res.axes.values())
    print(f"{len(T_all)} points{f' ({shape})' if grid else ''}, {int(res.failed.sum())} "
          f"failed, {res.meta['computed']} computed in {res.meta['wall_time']:.2f} s"
          + (f" on Dask ({res.meta['scheduler']})" if args.engine == "dask" else ""))
    if args.csv:
        print(f"{'wrote' if res.meta['computed'] else 'unchanged:'} {args.csv}")
    if args.out:
        res.to_netcdf(args.out)
        print(f"wrote {args.out}")
    if args.plot:
        from .plotting import plot_sweep, plot_sweep_map

        (plot_sweep_map if grid else plot_sweep)(res, args.plot)
        print(f"wrote {args.plot}")
    return 0


#: A sweep prints one line per point up to this many points, else a summary.
_PRINT_ROWS = 400


def _identify(args) -> int:
    """``identify``: every input checked (scene, data file, fields and bounds, method
    options, plot path), then the fit; its summary printed, the fit plotted."""
    from .identify import identify, parse_fit
    from .measurements import Measurements
    from .solvers.base import method_info

    scene = load_scene(args.scene, args.set)
    from .measurements import EXAMPLES

    if args.data in EXAMPLES and not Path(args.data).exists():
        data = Measurements.example(args.data)
        if args.series:
            data = data.select(args.series)
    else:
        data = Measurements.from_csv(args.data, series=args.series)
    data.check_scene(scene)
    fit = parse_fit(scene, args.fit, args.bounds)
    info = method_info(args.method)
    opts = {k: getattr(args, k) for k in ("rtol", "atol", "dt") if getattr(args, k) is not None}
    for key, value in opts.items():
        if key not in info.options:
            raise BrakeMolError(f"--{key} {value:g}: not taken by --method {args.method}")
    if args.workers < 1 or args.multistart < 0 or args.stages < 1:
        raise BrakeMolError(f"--workers {args.workers} / --multistart {args.multistart} / "
                            f"--stages {args.stages}: need workers >= 1, multistart >= 0, "
                            "stages >= 1")
    if args.scheduler and args.engine != "dask":
        raise BrakeMolError("--scheduler: needs --engine dask")
    if args.plot:
        check_outputs(args, scene)
    res = identify(scene, data, fit=fit, method=args.method, workers=args.workers,
                   multistart=args.multistart, stages=args.stages, verbose=not args.quiet,
                   rescue=not args.no_rescue, engine=args.engine, scheduler=args.scheduler,
                   **opts)
    print(res.summary())
    if args.plot:
        res.plot_fit(args.plot)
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
                        **({"progress": True} if adaptive(args) and not args.quiet else {}))
    if adaptive(args) and scene.friction != "switching":
        opts["eps"] = scene.eps  # the exact inclusion has no ε
    detail = ", ".join(f"{k}={v:g}" for k, v in opts.items() if isinstance(v, float))
    friction = scene.friction if adaptive(args) else "exact sign (the paper's scheme)"
    where = (f"  [method {args.method}{', ' + detail if detail else ''}, {scene.n_elements} "
             f"elements, friction {friction}]")
    if sol.status == "interrupted":
        print(f"T* not reached: {sol.message}{where}")
        return 130
    if sol.stop_time is None:
        print(f"T* = inf (not stopped by t_end = {scene.t_end:g}){where}")
    else:
        note = ("the fixed-step scheme's error is O(dt) and it chatters in stick phases"
                if not adaptive(args) else
                "integration error ~ rtol; --error-bar adds the mesh and friction parts")
        print(f"T* = {sol.stop_time:.6g}{where}\n   ({note})")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
