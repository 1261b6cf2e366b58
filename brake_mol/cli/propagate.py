"""``brake-mol propagate``: the distribution of outputs when scene fields are uncertain."""

from __future__ import annotations

from brake_mol.errors import BrakeMolError
from brake_mol.scene.scene import Scene


def add_arguments(pr, engine_options) -> None:
    """The propagate command's own flags (after the scene's, from the parser)."""
    pr.add_argument(
        "--input",
        action="append",
        default=[],
        required=True,
        metavar="FIELD=DIST:ARGS",
        help="an uncertain scene field and its scipy.stats distribution with its arguments "
        "(norm:MEAN,SD; uniform:LOW,WIDTH; truncnorm:A,B,MEAN,SD; lognorm:S,0,SCALE); "
        "repeatable",
    )
    pr.add_argument(
        "--outputs",
        default="stop_time",
        help="comma list: stop_time, max:SERIES, end:SERIES, SERIES@T (default stop_time)",
    )
    pr.add_argument("--n", type=int, default=256, help="points (default 256)")
    pr.add_argument(
        "--sampling",
        choices=("sobol", "lhs", "mc", "first-order"),
        default="sobol",
        help="how the points are drawn; first-order: none, the delta method from one "
        "forward-sensitivity run (stop_time, max:tip_temperature, end:wear)",
    )
    pr.add_argument("--seed", type=int, default=0, help="the points' seed (default 0)")
    engine_options(pr, "the points")
    pr.add_argument(
        "--csv", metavar="FILE.csv", help="store each point here as it finishes; a rerun resumes"
    )
    pr.add_argument(
        "--overwrite", action="store_true", help="--csv holds another propagation: start afresh"
    )
    pr.add_argument("--plot", metavar="FILE.png", help="the first output's histogram")


def parse_input(text: str):
    """``FIELD=DIST:A,B,…`` as (field, frozen scipy.stats distribution), or one clear line."""
    from scipy import stats

    field, eq, spec = text.partition("=")
    name, colon, args = spec.partition(":")
    if not (eq and colon and field.strip() and name.strip()):
        raise BrakeMolError(f"--input {text}: expected FIELD=DIST:ARGS (e.g. p_star=norm:200,10)")
    dist = getattr(stats, name.strip(), None)
    if dist is None or not hasattr(dist, "freeze"):
        raise BrakeMolError(
            f"--input {text}: {name!r} is no scipy.stats distribution (norm, uniform, "
            "truncnorm, lognorm, …)"
        )
    try:
        values = [float(a) for a in args.split(",") if a.strip()]
        return field.strip(), dist(*values)
    except (TypeError, ValueError) as exc:
        raise BrakeMolError(f"--input {text}: {exc}") from None


def propagate_command(args, scene: Scene, opts: dict) -> int:
    from brake_mol.uncertainty.propagate import propagate

    inputs = dict(parse_input(t) for t in args.input)
    outputs = tuple(o.strip() for o in args.outputs.split(",") if o.strip())
    if args.sampling == "first-order":
        if args.csv or args.plot:
            raise BrakeMolError(
                "--sampling first-order draws no points: no --csv file or --plot histogram"
            )
        res = propagate(scene, inputs, outputs, sampling="first-order", method=args.method,
                        **({"rtol": opts["rtol"]} if "rtol" in opts else {}))  # fmt: skip
        print(res.summary())
        return 0
    res = propagate(
        scene, inputs, outputs, n=args.n, sampling=args.sampling, seed=args.seed,
        method=args.method, engine=args.engine, workers=args.workers,
        scheduler=args.scheduler, out=args.csv,
        on_mismatch="overwrite" if args.overwrite else "error", progress=not args.quiet,
        **opts,
    )  # fmt: skip
    print(res.summary())
    return written(args, res)


def written(args, res) -> int:
    """After a resumable command (propagate, design, pareto): say where its ``--csv`` file
    is, draw ``--plot``; 0 (the exit code)."""
    if args.csv:
        print(f"wrote {args.csv}")
    if args.plot:
        res.plot(args.plot)
        print(f"wrote {args.plot}")
    return 0
