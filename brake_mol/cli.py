"""Command line: ``brake-mol run | stop-time SCENE [--set name=value ...]``."""
from __future__ import annotations

import argparse
import math
import sys
import textwrap
from pathlib import Path
from typing import Sequence

from .errors import BrakeMolError
from .scene import Scene
from .scene_fields import FIELDS_BY_NAME, field_names

EPILOG = """\
SCENE is example1 .. example4 (the paper's examples) or a TOML file of scene fields.

examples:
  brake-mol run example1 --plot example1.png              (IDA, rtol 1e-6)
  brake-mol run example1 --method paper --plot paper.png   (the paper's scheme, dt 1e-3)
  brake-mol stop-time example1 --set t_end=20 --rtol 1e-8
  brake-mol stop-time example1 --set t_end=20 --set n_elements=50 --error-bar
  brake-mol stop-time example3 --set p_star=50
  brake-mol run example2 --method cvode --csv ex2.csv
  brake-mol run my_brake.toml --set n_elements=50 --set omega0=20

""" + textwrap.fill("Scene fields (see README): " + " ".join(field_names()), width=88) + "\n"


def load_scene(name: str, sets: Sequence[str] = ()) -> Scene:
    """A scene from ``exampleN`` or a TOML path, with ``name=value`` overrides."""
    if name.startswith("example") and name[7:].isdigit():
        scene = Scene.paper_example(int(name[7:]))
    elif Path(name).suffix == ".toml" or Path(name).exists():
        scene = Scene.from_toml(Path(name))
    else:
        raise BrakeMolError(f"scene {name!r}: expected example1..example4 or a .toml file")
    changes = {}
    for item in sets:
        if "=" not in item:
            raise BrakeMolError(f"--set {item!r}: expected name=value")
        key, value = item.split("=", 1)
        key, value = key.strip(), _parse_value(value.strip())
        spec = FIELDS_BY_NAME.get(key)
        if spec is not None and spec.kind == "speed" and value in ("none", "None"):
            value = None  # omega_prescribed=none: a free wheel
        changes[key] = value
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
    argv = (["--quick"] if args.quick else []) + (["--outdir", args.outdir] if args.outdir else []) \
        + (["--only", args.only] if args.only else [])
    status = mod.main(argv)
    return 0 if all(s.startswith("ok") for s in status.values()) else 1


def parse_values(text: str):
    """'start:stop:num' → num evenly spaced values; 'a,b,c' → those values."""
    import numpy as np

    try:
        if ":" in text:
            a, b, n = text.split(":")
            return np.linspace(float(a), float(b), int(n))
        return np.array([float(x) for x in text.split(",") if x.strip()])
    except ValueError:
        raise BrakeMolError(f"VALUES {text!r}: expected start:stop:num or a comma list") from None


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


def _adaptive(args) -> bool:
    from .solvers.base import method_info

    return method_info(args.method).adaptive


def _method_options(args) -> dict:
    opts = {}
    if not _adaptive(args):
        if args.dt is not None:
            opts["dt"] = args.dt
        if args.slip_sign is not None:
            opts["slip_sign"] = args.slip_sign
    else:
        if args.rtol is not None:
            opts["rtol"] = args.rtol
        if args.atol is not None:
            opts["atol"] = args.atol
    return opts


def build_parser() -> argparse.ArgumentParser:
    from .solvers import DEFAULT_METHOD, METHODS

    parser = argparse.ArgumentParser(
        prog="brake-mol",
        description="Simulate a wheel braked by a thermoviscoelastic beam "
                    "(Bajkowski, Fernández, Kuttler & Shillor 2003).",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def common(p):
        p.add_argument("scene", metavar="SCENE", help="example1..example4 or a TOML file")
        p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                       help="change a scene field (repeatable; the fields are listed below)")
        p.add_argument("--method", default=DEFAULT_METHOD, choices=METHODS,
                       help=f"time integrator (default {DEFAULT_METHOD})")
        p.add_argument("--dt", type=float, help="time step of the paper scheme (default 1e-3)")
        p.add_argument("--slip-sign", choices=("kept", "paper"),
                       help="paper scheme friction direction: sgn(s) kept (default) or +1")
        p.add_argument("--rtol", type=float,
                       help="relative tolerance of ida/cvode (default: run 1e-6, stop-time "
                            "1e-8, sweep 1e-7)")
        p.add_argument("--atol", type=float,
                       help="absolute tolerance of ida/cvode (default rtol x each unknown's scale)")

    run = sub.add_parser("run", help="simulate a scene and print a summary",
                         formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG)
    common(run)
    run.add_argument("--plot", metavar="FILE.png", help="write the paper's panels (Figs 3-5) here")
    run.add_argument("--csv", metavar="FILE.csv", help="write the time series here")
    run.add_argument("--wheel-coupling", choices=("staggered", "monolithic"),
                     help="wheel_model=field: the field after the mechanics (staggered, "
                          "default) or in IDA's state (monolithic)")
    run.add_argument("--wheel-resolution", type=float, metavar="N",
                     help="wheel mesh: elements per patch radius (default 2.5)")
    run.add_argument("--wheel-integrator", choices=("modal", "bdf2"),
                     help="staggered wheel: exact in the eigenmodes (modal, default) or BDF2")
    run.add_argument("--wheel-dt", type=float,
                     help="staggered wheel: output step (modal) or time step (BDF2)")
    run.add_argument("--wheel-times", metavar="T1,T2,...",
                     help="times of the contact-face snapshots (default: four, end included)")
    sw = sub.add_parser("sweep", help="T* over a parameter (Figs 9-10); resumable with --csv",
                        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG)
    common(sw)
    sw.add_argument("param", metavar="PARAM", help="scene field to sweep, e.g. p_star or omega0")
    sw.add_argument("values", metavar="VALUES",
                    help="start:stop:num (evenly spaced, num points) or a comma list")
    sw.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    sw.add_argument("--csv", metavar="FILE.csv",
                    help="append each finished point here; a rerun skips the points it holds")
    sw.add_argument("--plot", metavar="FILE.png", help="plot T* against PARAM")
    sw.add_argument("--error-bars", action="store_true",
                    help="each point with its error bar (stop-time --error-bar per point)")
    va = sub.add_parser("validate", help="regenerate validation/REPORT.md (figures, tables)")
    va.add_argument("--quick", action="store_true", help="small configurations (minutes)")
    va.add_argument("--outdir", help="output folder (default validation/, or validation/quick/)")
    va.add_argument("--only", help="comma list of section scripts")
    st = sub.add_parser("stop-time", help="print the stopping time T* (inf: not stopped by t_end)",
                        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG)
    common(st)
    st.add_argument("--error-bar", action="store_true",
                    help="also run the companions (rtol/10, twice the elements, and the exact "
                         "inclusion for regularised friction) and print T* ± its error")
    for p in (run, st, sw):
        p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return parser


def _wheel_options(args, scene) -> dict:
    """simulate() options of the wheel field from the run command's flags."""
    out: dict = {}
    given = [f for f in ("wheel_coupling", "wheel_resolution", "wheel_integrator", "wheel_dt",
                         "wheel_times") if getattr(args, f) is not None]
    if given and scene.wheel_model != "field":
        raise ValueError(f"--{given[0].replace('_', '-')} needs --set wheel_model=field "
                         f"(wheel_model is {scene.wheel_model!r})")
    if args.wheel_coupling:
        out["wheel_coupling"] = args.wheel_coupling
    if args.wheel_resolution is not None:
        if not (math.isfinite(args.wheel_resolution) and args.wheel_resolution > 0):
            raise ValueError(f"--wheel-resolution = {args.wheel_resolution!r}: must be > 0")
        out["wheel_resolution"] = args.wheel_resolution
    if args.wheel_integrator:
        out["wheel_integrator"] = args.wheel_integrator
    if args.wheel_dt is not None:
        out["wheel_dt"] = args.wheel_dt
    if args.wheel_times:
        out["wheel_snapshots"] = parse_values(args.wheel_times)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        from .solvers import simulate

        if args.command == "validate":
            return _validate(args)
        scene = load_scene(args.scene, args.set)
        opts = _method_options(args)
        if args.command == "run":
            opts.update(_wheel_options(args, scene))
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
                    from .plotting import plot_wheel_face

                    from .plotting import plot_wheel_track

                    face = str(Path(args.plot).with_suffix("")) + "_face.png"
                    track = str(Path(args.plot).with_suffix("")) + "_track.png"
                    plot_wheel_face(sol, face)
                    plot_wheel_track(sol, track)
                    print(f"wrote {face}\nwrote {track}")
            if sol.status == "interrupted":
                return 130
        elif args.command == "sweep":
            from .sweep import sweep

            values = parse_values(args.values)
            if _adaptive(args):
                opts.setdefault("rtol", 1e-7)
            res = sweep(scene, args.param, values, method=args.method, workers=args.workers,
                        out=args.csv, error_bars=args.error_bars, progress=not args.quiet,
                        **opts)
            from .estimate import format_with_error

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
        elif args.command == "stop-time":
            return _stop_time(args, scene, opts)
        return 0
    except (BrakeMolError, ValueError, OSError) as exc:
        print(f"brake-mol: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("brake-mol: interrupted", file=sys.stderr)
        return 130


def _stop_time(args, scene: Scene, opts: dict) -> int:
    """``stop-time``: T* with the settings used, or with its error bar."""
    from .solvers import stop_time_run, stop_time_scene

    scene = stop_time_scene(scene, args.method)
    if args.error_bar:
        from .estimate import stopping_time_estimate

        if not _adaptive(args):
            raise BrakeMolError(f"--error-bar: needs an adaptive method (ida or cvode), not "
                                f"{args.method!r} (it has no tolerance)")
        opts.setdefault("rtol", 1e-8)
        est = stopping_time_estimate(scene, method=args.method, **opts)
        print(est)
        for r in est.runs:
            print(f"  {r['label']:<10} n_elements={r['n_elements']:<5} rtol={r['rtol']:<7g} "
                  f"friction={r['friction']:<11} T* = {r['stop_time']:.10g}  "
                  f"({r['wall_time']:.2f} s)")
        print(f"  cost {est.wall_time:.2f} s, {est.cost_ratio:.1f}x the query")
        return 0
    if _adaptive(args):
        opts.setdefault("rtol", 1e-8)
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
