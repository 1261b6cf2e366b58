"""``brake-mol sensitivities``: the derivatives of T*, the peak tip temperature and the wear
with respect to scene fields or physical inputs (:func:`brake_mol.sensitivities`)."""

from __future__ import annotations

from brake_mol.cli.inputs import load_scene, scene_arguments
from brake_mol.errors import BrakeMolError

__all__ = ["add_arguments", "sensitivities_command"]


def add_arguments(p) -> None:
    scene_arguments(p)
    p.add_argument(
        "--wrt",
        metavar="NAME,NAME,...",
        help="the parameters: scene fields (p_star, lambda1, J, omega0, ...) or, for a "
        "physical scene, SI inputs (force, wheel_mass, arm, conductivity, ...); default: "
        "the force, the initial speed, the wheel's inertia and lambda1",
    )
    p.add_argument(
        "--outputs",
        default="stop_time,peak_tip_temperature,wear",
        metavar="NAME,NAME,...",
        help="stop_time, peak_tip_temperature, wear (default: all three)",
    )
    p.add_argument(
        "--rtol", type=float, default=1e-7, help="IDA's relative tolerance (default 1e-7)"
    )
    p.add_argument(
        "--no-error",
        action="store_true",
        help="one run: no error estimate (by default companion runs at rtol/10, and "
        "rtol/100 through stick-slip, give each derivative's tolerance error)",
    )
    p.add_argument(
        "--csv", metavar="FILE.csv", help="write the table (one row per output and parameter)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def _names(text: str, flag: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise BrakeMolError(f"{flag} {text!r}: give at least one name (a comma list)")
    return names


def sensitivities_command(args) -> int:
    import brake_mol as bm

    scene = load_scene(args.scene, args.set)
    if args.csv:
        from brake_mol.paths import check_writable

        check_writable("--csv", args.csv)
    wrt = None if args.wrt is None else _names(args.wrt, "--wrt")
    outputs = _names(args.outputs, "--outputs")
    s = bm.sensitivities(
        scene, outputs, wrt, rtol=args.rtol, error=not args.no_error, progress=not args.quiet
    )
    print(s.summary())
    if args.csv:
        import csv

        rows = s.rows()
        with open(args.csv, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        print(f"wrote {args.csv}: {len(rows)} rows (output, wrt, derivative, error, elasticity)")
    return 0
