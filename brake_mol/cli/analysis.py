"""``brake-mol scales`` and ``brake-mol stability``: what a scene needs, before it runs."""

from __future__ import annotations

from brake_mol.cli.inputs import load_scene, parse_values
from brake_mol.errors import BrakeMolError

__all__ = ["add_arguments", "scales_command", "stability_command"]


def add_arguments(sc, st) -> None:
    """The flags of the ``scales`` (``sc``) and ``stability`` (``st``) parsers."""
    for p in (sc, st):
        p.add_argument("scene", metavar="SCENE", help="example1..example4 or a TOML file")
        p.add_argument(
            "--set",
            action="append",
            default=[],
            metavar="NAME=VALUE",
            help="change a scene field (repeatable)",
        )
    st.add_argument(
        "--omega",
        metavar="VALUES",
        help="the frozen wheel speed(s) (rad/s for a physical scene): one value, a comma "
        "list or start:stop:num; several give the map (default: omega0)",
    )
    st.add_argument(
        "--tip-temperature",
        type=float,
        metavar="T",
        help="the frozen tip temperature (K for a physical scene; default the initial one)",
    )
    st.add_argument(
        "--pressure",
        type=float,
        metavar="P",
        help="the frozen contact pressure (N for a physical scene; default p*(0))",
    )
    st.add_argument(
        "--n-elements",
        type=int,
        metavar="N",
        help="the mesh of the analysis (default the scene's n_elements)",
    )
    st.add_argument(
        "--plot",
        metavar="FILE.png",
        help="write the growth rates against the wheel speed here (the --omega values, or "
        "80 speeds from omega0 to omega0/100)",
    )


def scales_command(args) -> int:
    """``scales``: the scene's time and length scales, and what a run of it needs."""
    from brake_mol.analysis.scales import scene_scales

    scene = load_scene(args.scene, args.set)
    print(scene_scales(scene))
    return 0


def stability_command(args) -> int:
    """``stability``: the complex eigenvalues at one speed, or the map over several."""
    from brake_mol.analysis.stability import stability
    from brake_mol.analysis.stability_map import stability_map

    scene = load_scene(args.scene, args.set)
    if args.n_elements is not None and args.n_elements < 1:
        raise BrakeMolError(f"--n-elements {args.n_elements}: must be an integer >= 1")
    if args.plot:
        from brake_mol.paths import check_figure

        check_figure("--plot", args.plot)
    omega = None if args.omega is None else parse_values(args.omega, "--omega")
    kw = dict(tip_temperature=args.tip_temperature, pressure=args.pressure)
    if omega is None or omega.size == 1:
        w = None if omega is None else float(omega[0])
        print(stability(scene, w, n_elements=args.n_elements, **kw))
    if omega is not None and omega.size > 1 or args.plot:
        smap = stability_map(scene, omega, n_elements=args.n_elements, **kw)
        if omega is not None and omega.size > 1:
            print(smap)
        if args.plot:
            from brake_mol.plotting import plot_stability_map

            plot_stability_map(smap, args.plot)
            print(f"wrote {args.plot}")
    return 0
