"""``brake-mol propagate``: the distribution of outputs when scene fields are uncertain."""

from __future__ import annotations

from brake_mol.errors import BrakeMolError
from brake_mol.scene.scene import Scene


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
    res = propagate(
        scene, inputs, outputs, n=args.n, sampling=args.sampling, seed=args.seed,
        method=args.method, engine=args.engine, workers=args.workers,
        scheduler=args.scheduler, out=args.csv,
        on_mismatch="overwrite" if args.overwrite else "error", progress=not args.quiet,
        **opts,
    )  # fmt: skip
    print(res.summary())
    if args.csv:
        print(f"wrote {args.csv}")
    if args.plot:
        res.plot(args.plot)
        print(f"wrote {args.plot}")
    return 0
