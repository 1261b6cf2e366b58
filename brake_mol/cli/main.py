"""Command line: ``brake-mol run | stop-time | sweep | identify | validate`` (``brake-mol COMMAND --help``).

Every input is checked before any work and a bad one is refused in one line naming it, its
value and what is valid: the scene and its ``--set`` changes, the options of the chosen
method (an option the method does not take is refused, not ignored), the wheel options,
and every output path (writable, a file rather than a directory; nothing is created when
the run is refused). Output paths are used as given.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from brake_mol.cli.inputs import (
    adaptive,
    check_outputs,
    load_scene,
    method_options,
    needs_adaptive,
    parse_values,
    progress_option,
    query_t_end,
    wheel_options,
    wheel_plot_paths,
)
from brake_mol.cli.parser import build_parser
from brake_mol.errors import BrakeMolError
from brake_mol.scene.fields import field_names, suggest, unknown_field_message
from brake_mol.scene.scene import Scene

__all__ = ["main"]


def _validate(args) -> int:
    import importlib.util

    report = Path(__file__).resolve().parents[2] / "validation" / "report.py"
    if not report.exists():
        raise BrakeMolError(
            f"{report}: not found; 'validate' needs the source checkout (pip install -e .)"
        )
    spec = importlib.util.spec_from_file_location("brake_mol_report", report)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    if args.only is not None:
        names = [s[0] for s in mod.SECTIONS]
        given = [x.strip() for x in args.only.split(",")]
        for x in given:
            if x not in names:
                raise BrakeMolError(
                    f"--only {args.only}: no section {x!r}"
                    f"{suggest(x, names) or '; sections: ' + ', '.join(names)}"
                )
    if args.outdir is not None and Path(args.outdir).exists() and not Path(args.outdir).is_dir():
        raise BrakeMolError(f"--outdir {args.outdir}: is a file, not a folder")
    argv = (
        (["--quick"] if args.quick else [])
        + (["--outdir", args.outdir] if args.outdir else [])
        + (["--only", args.only] if args.only else [])
    )
    status = mod.main(argv)
    return 0 if all(s.startswith("ok") for s in status.values()) else 1


# ---------------------------------------------------------------------- commands
def _prepare(args) -> tuple[Scene, dict]:
    """Every input of a run, stop-time or sweep command checked (nothing run yet): the
    scene, the method options, the command's own flags and the output paths."""
    scene = load_scene(args.scene, args.set, args.preset)
    opts = method_options(args)
    if args.command == "run":
        opts.update(wheel_options(args, scene))
        if args.every is not None and args.every < 1:
            raise BrakeMolError(f"--every {args.every}: must be an integer >= 1 (1: every row)")
    elif args.command == "sweep":
        names = field_names()
        if len(args.grid) % 2:
            raise BrakeMolError(
                f"sweep {' '.join(args.grid)}: expected PARAM VALUES pairs "
                "(e.g. p_star 20:500:200 omega0 1:30:30)"
            )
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
            raise BrakeMolError(
                f"--plot: a grid of {len(args.axes)} fields has no plot; plot a grid of one or two"
            )
        if args.engine == "dask":
            from brake_mol.extras import need_extra

            need_extra("--engine dask")
        if args.out:
            from brake_mol.extras import need_extra
            from brake_mol.paths import check_writable

            if Path(args.out).suffix.lower() not in (".nc", ".nc4", ".netcdf"):
                raise BrakeMolError(
                    f"--out {args.out}: a NetCDF file (.nc); the resumable CSV file is --csv"
                )
            need_extra("--out (NetCDF)", "h5netcdf")
            check_writable("--out", args.out)
        if args.error_bars:
            needs_adaptive("--error-bars", args)
        if query_t_end(args, scene) is not None:
            opts["t_end"] = query_t_end(args, scene)
    elif args.command == "stop-time" and args.error_bar:
        needs_adaptive("--error-bar", args)
    check_outputs(args, scene)
    return scene, opts


def _one_line(exc: BaseException) -> str:
    return " ".join(line.strip() for line in str(exc).splitlines() if line.strip())


def main(argv: Sequence[str] | None = None) -> int:
    import warnings

    from brake_mol.errors import EnergyBalanceWarning

    # the summary's status line says it already; no Python warning text on stderr
    warnings.simplefilter("ignore", EnergyBalanceWarning)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "validate":
            return _validate(args)
        if args.command == "identify":
            return _identify(args)
        if args.command == "scene":
            from brake_mol.cli.analysis import scene_command

            return scene_command(args)
        if args.command == "sensitivities":
            from brake_mol.cli.sensitivities import sensitivities_command

            return sensitivities_command(args)
        if args.command in ("scales", "stability"):
            from brake_mol.cli import analysis

            return getattr(analysis, f"{args.command}_command")(args)
        if args.command in ("design", "pareto"):
            from brake_mol.cli.design import design_command

            return design_command(args, _security(args))
        scene, opts = _prepare(args)
        if getattr(args, "write_scene", None):
            from brake_mol.paths import check_writable

            check_writable("--write-scene", args.write_scene)
            Path(args.write_scene).write_text(scene.to_toml(), encoding="utf-8")
            print(f"wrote {args.write_scene}: edit it, then brake-mol run {args.write_scene}")
            return 0
        if args.command == "run":
            return _run(args, scene, opts)
        if args.command == "sweep":
            return _sweep(args, scene, opts)
        if args.command == "propagate":
            from brake_mol.cli.propagate import propagate_command

            return propagate_command(args, scene, opts)
        from brake_mol.cli.stop_time import stop_time_command

        return stop_time_command(args, scene, opts)
    except (BrakeMolError, ValueError, OSError) as exc:
        print(f"brake-mol: error: {_cli_words(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # bm.Interrupted says what was kept
        print(
            f"brake-mol: interrupted{': ' + _cli_words(exc) if str(exc) else ''}", file=sys.stderr
        )
        return 130


def _security(args):
    """The TLS certificates of ``--tls DIR`` (with ``--engine dask``), or None."""
    if getattr(args, "tls", None) is None:
        return None
    if args.engine != "dask":
        raise BrakeMolError("--tls: the certificates of a Dask cluster; needs --engine dask")
    from brake_mol.parallel.security import cluster_security

    return cluster_security(args.tls)


def _cli_words(exc: BaseException) -> str:
    """A message in the command line's words: its flags for the Python keywords an error
    or an Interrupted names (on_mismatch, allow_unstable, out=, exc.*)."""
    text = _one_line(exc)
    for py, cli in (
        ("pass on_mismatch='overwrite'", "pass --overwrite"),
        ("allow_unstable=True", "--allow-unstable"),
        ("security=cluster_security(DIR) or --tls DIR", "--tls DIR"),
        (
            "pass security=brake_mol.parallel.security.cluster_security(DIR) (CLI: --tls DIR)",
            "pass --tls DIR",
        ),
        ("; exc.solution holds the run up to there", ""),
        ("; exc.result holds them", ""),
        ("; exc.fit holds it", ""),
        ("the same sweep with out=", "the same command with --csv "),
        (
            " (give out=FILE to keep the points of a long sweep across runs)",
            " (give --csv FILE to keep the points of a long sweep across runs)",
        ),
    ):
        text = text.replace(py, cli)
    return text


def _run(args, scene: Scene, opts: dict) -> int:
    """``run``: simulate, print the summary, write the CSV and the figures."""
    from brake_mol.solvers import simulate

    if adaptive(args) and not args.quiet:
        opts["progress"] = progress_option(args)
    from brake_mol.errors import Interrupted

    try:
        sol = simulate(scene, method=args.method, **opts)
    except Interrupted as exc:
        sol = exc.solution
    err = None
    if sol.status == "stopped" and sol.stop_time is not None:
        from brake_mol.estimate import friction_error, tolerance_error

        try:  # T*'s digits: the tolerance's and the friction's parts of its error
            err = tolerance_error(sol) + friction_error(sol)
        except Interrupted:
            err = None
    print(sol.summary(stop_time_error=err))
    if sol.status == "interrupted":
        print(f"interrupted: {sol.message}; the outputs below hold the run up to there")
    if args.csv:
        sol.to_csv(args.csv, every=args.every)
        from brake_mol.solution.thinning import default_every

        k = args.every or default_every(len(sol.t))
        print(f"wrote {args.csv}" + (f" (every {k}th of {len(sol.t)} saved rows)" if k > 1 else ""))
    if args.plot:
        from brake_mol.plotting import plot_solution

        plot_solution(sol, args.plot)
        print(f"wrote {args.plot}")
        if sol.wheel is not None and sol.wheel.model == "field":
            from brake_mol.plotting import plot_wheel_face, plot_wheel_track

            face, track = wheel_plot_paths(args.plot)
            plot_wheel_face(sol, face)
            plot_wheel_track(sol, track)
            print(f"wrote {face}\nwrote {track}")
    return 130 if sol.status == "interrupted" else 0


def _sweep(args, scene: Scene, opts: dict) -> int:
    """``sweep``: T* at each value, printed, appended to the CSV, plotted."""
    import numpy as np

    from brake_mol.solution.digits import UNCHECKED_DIGITS, format_stop_time, format_with_error
    from brake_mol.sweeps.run import sweep

    grid = len(args.axes) > 1
    target = args.axes if grid else args.param
    values = None if grid else args.axes[args.param]
    res = sweep(
        scene,
        target,
        values,
        method=args.method,
        workers=args.workers,
        engine=args.engine,
        scheduler=args.scheduler,
        out=args.csv,
        on_mismatch="overwrite" if args.overwrite else "error",
        security=_security(args),
        error_bars=args.error_bars,
        progress=not args.quiet,
        **opts,
    )
    names = list(res.axes)
    shown = res.in_units()  # SI for a physical scene (T* in s, p* in N, ...)
    si = scene.physical is not None
    flat = (
        np.stack(np.meshgrid(*shown["axes"].values(), indexing="ij"), -1).reshape(-1, len(names))
        if grid
        else np.asarray(shown["axes"][names[0]]).reshape(-1, 1)
    )
    T_all = np.asarray(shown["stop_times"]).ravel()
    E_all = np.asarray(res.failures, dtype=object).ravel()
    bars = (
        None
        if shown.get("stop_time_errors") is None
        else np.asarray(shown["stop_time_errors"]).ravel()
    )
    unit = {n: shown["units"].get(n, "") for n in names}
    t_unit = " s" if si else ""
    near = None if res.near_jump is None else np.asarray(res.near_jump).ravel()
    shown_rows = len(T_all) if len(T_all) <= _PRINT_ROWS else 0
    for i in range(shown_rows):
        T, e = T_all[i], E_all[i]
        value = (
            format_with_error(float(T), float(bars[i])) + ("  (near a jump)" if near[i] else "")
            if args.error_bars and not e
            else format_stop_time(float(T))
        )
        where = "  ".join(
            f"{n} = {v:.6g}{' ' + unit[n] if si and unit[n] not in ('', '1') else ''}"
            for n, v in zip(names, flat[i])
        )
        print(f"{where}  T* = {value}{t_unit if not e else ''}" + (f"  FAILED {e}" if e else ""))
    if not shown_rows:
        ok = T_all[np.isfinite(T_all)]
        print(
            f"T* from {format_stop_time(ok.min())}{t_unit} to {format_stop_time(ok.max())}{t_unit} "
            f"(median {format_stop_time(float(np.median(ok)))}{t_unit}) over "
            f"the {len(T_all)} points"
            if ok.size
            else "no point stopped by t_end"
        )
    if not args.error_bars:
        print(
            f"T* to {UNCHECKED_DIGITS} digits: its error is not estimated (--error-bars: each "
            "point's, from companion runs)"
        )
    shape = "x".join(str(len(a)) for a in res.axes.values())
    print(
        f"{len(T_all)} points{f' ({shape})' if grid else ''}, {int(res.failed.sum())} "
        f"failed, {res.meta['computed']} computed in {res.meta['wall_time']:.2f} s"
        + (f" on Dask ({res.meta['scheduler']})" if args.engine == "dask" else "")
    )
    if args.csv:
        print(f"{'wrote' if res.meta['computed'] else 'unchanged:'} {args.csv}")
    if args.out:
        res.to_netcdf(args.out)
        print(f"wrote {args.out}")
    if args.plot:
        from brake_mol.plotting import plot_sweep, plot_sweep_map

        (plot_sweep_map if grid else plot_sweep)(res, args.plot)
        print(f"wrote {args.plot}")
    return 0


#: A sweep prints one line per point up to this many points, else a summary.
_PRINT_ROWS = 400


def _identify(args) -> int:
    """``identify``: every input checked (scene, data file, fields and bounds, method
    options, plot path), then the fit; its summary printed, the fit plotted."""
    from brake_mol.identification.fit import identify
    from brake_mol.identification.inputs import parse_fit
    from brake_mol.identification.measurements import Measurements
    from brake_mol.solvers.registry import method_info

    scene = load_scene(args.scene, args.set, args.preset)
    from brake_mol.identification.measurements import EXAMPLES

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
        raise BrakeMolError(
            f"--workers {args.workers} / --multistart {args.multistart} / "
            f"--stages {args.stages}: need workers >= 1, multistart >= 0, "
            "stages >= 1"
        )
    if args.scheduler and args.engine != "dask":
        raise BrakeMolError("--scheduler: needs --engine dask")
    if args.plot:
        check_outputs(args, scene)
    from brake_mol.errors import Interrupted

    cut = None
    try:
        res = identify(
            scene,
            data,
            fit=fit,
            method=args.method,
            workers=args.workers,
            multistart=args.multistart,
            stages=args.stages,
            verbose=not args.quiet,
            rescue=not args.no_rescue,
            engine=args.engine,
            scheduler=args.scheduler,
            security=_security(args),
            **opts,
        )
    except Interrupted as exc:
        if exc.fit is None:
            raise
        cut, res = exc, exc.fit
    print(res.summary())
    if cut is not None:
        print(f"interrupted: {_cli_words(cut)}; the summary and plot hold that point")
    if args.plot:
        res.plot_fit(args.plot)
        print(f"wrote {args.plot}")
    return 130 if cut is not None else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
