"""``brake-mol design`` and ``brake-mol pareto``: the best force schedule within limits, and
the front between the objectives, from a design file (:mod:`brake_mol.design.toml_io`)."""

from __future__ import annotations

from brake_mol.errors import BrakeMolError


def add_arguments(p, engine_options, kind: str) -> None:
    """The flags of ``design`` (``kind="design"``) or ``pareto``."""
    from brake_mol.design.files import BUILTIN

    p.add_argument(
        "file",
        metavar="DESIGN",
        help="a design file (TOML: [scene], [vary], [objective], [subject_to], [optimizer], "
        f"[solver]) or a built-in one: {', '.join(BUILTIN)}",
    )
    p.add_argument(
        "--show", action="store_true", help="print the design file and stop (a start for yours)"
    )
    p.add_argument("--seed", type=int, help="the optimiser's seed (default: the file's, or 0)")
    if kind == "design":
        p.add_argument("--budget", type=int, help="the most runs (default: the file's, or 400)")
        p.add_argument(
            "--method", choices=("cmaes", "de"), help="the optimiser (default: the file's, cmaes)"
        )
        p.add_argument(
            "--polish",
            nargs="?",
            const="compass",
            choices=("compass", "gradient", "none"),
            help="what follows the global search: a compass search from the best (compass, "
            "the default), SLSQP on the forward sensitivities' gradients (gradient: smooth "
            "outputs stop_time, max_tip_temperature, wear, and the count stick_phases), or "
            "nothing (none)",
        )
    else:
        p.add_argument("--population", type=int, help="NSGA-II's population (default: the file's)")
        p.add_argument("--generations", type=int, help="its generations (default: the file's)")
        p.add_argument("--out", metavar="FILE.nc", help="the front as NetCDF (xarray)")
    engine_options(p, "the runs")
    p.add_argument(
        "--csv",
        metavar="FILE.csv",
        help="keep every evaluation here as it arrives; a rerun resumes",
    )
    p.add_argument(
        "--overwrite", action="store_true", help="--csv holds another design: start afresh"
    )
    p.add_argument(
        "--plot",
        metavar="FILE.png",
        help="the schedule, its run and the search" if kind == "design" else "the front",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def design_command(args, security) -> int:
    from brake_mol.design.files import BUILTIN
    from brake_mol.design.toml_io import load_design_file

    kind = args.command
    if args.show:
        if args.file not in BUILTIN:
            from pathlib import Path

            print(Path(args.file).read_text(encoding="utf-8"), end="")
        else:
            print(BUILTIN[args.file][1], end="")
        return 0
    kw = load_design_file(args.file, kind)
    options = kw.pop("options")
    for flag in ("seed", "budget", "method", "population", "generations"):
        v = getattr(args, flag, None)
        if v is not None:
            kw[flag] = v
    polish = getattr(args, "polish", None)
    if polish is not None:
        kw["polish"] = False if polish == "none" else polish
    if args.workers < 1:
        raise BrakeMolError(f"--workers {args.workers}: must be an integer >= 1")
    if args.scheduler and args.engine != "dask":
        raise BrakeMolError("--scheduler: needs --engine dask")
    common = dict(
        engine=args.engine, workers=args.workers, scheduler=args.scheduler, out=args.csv,
        on_mismatch="overwrite" if args.overwrite else "error", progress=not args.quiet,
        security=security,
    )  # fmt: skip
    if kind == "design":
        from brake_mol.design.optimize import design

        res = design(**kw, **common, **options)
        print(res.summary())
    else:
        from brake_mol.design.pareto import pareto

        if args.out:
            from brake_mol.extras import need_extra
            from brake_mol.paths import check_writable

            need_extra("--out (NetCDF)", "h5netcdf")
            check_writable("--out", args.out)
        res = pareto(**kw, **common, **options)
        print(res.summary())
        if args.out:
            res.to_netcdf(args.out)
            print(f"wrote {args.out}")
    from brake_mol.cli.propagate import written

    return written(args, res)
