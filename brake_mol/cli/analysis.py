"""``brake-mol scales`` and ``brake-mol stability``: what a scene needs, before it runs."""

from __future__ import annotations

from brake_mol.cli.inputs import load_scene, parse_values, scene_arguments
from brake_mol.errors import BrakeMolError

__all__ = ["add_arguments", "scales_command", "stability_command"]


def add_arguments(sc, st) -> None:
    """The flags of the ``scales`` (``sc``) and ``stability`` (``st``) parsers."""
    for p in (sc, st):
        scene_arguments(p)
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


#: the template's example brake (a steel pin on a steel disc, handbook values): every
#: required input of a physical scene with a value, so the file runs as written
TEMPLATE_BRAKE = {
    "youngs_modulus": 2.1e11, "density": 7850.0, "length": 0.1, "width": 0.01,
    "height": 0.01, "conductivity": 50.0, "heat_capacity": 460.0, "loss_factor": 1e-3,
    "inertia": 0.02, "wheel_radius": 0.15, "wheel_thickness": 0.02, "wheel_density": 7850.0,
    "wheel_conductivity": 50.0, "wheel_heat_capacity": 460.0, "arm": 0.03, "force": 200.0,
    "omega0": 100.0, "lambda1": 0.35,
}  # fmt: skip


def scene_template(physical: bool) -> str:
    """A commented scene TOML: every physical input (SI, with its unit, default and
    meaning; the required ones set to a steel pin's values) and the model fields, or every
    scaled field of the paper's Example 1."""
    from brake_mol.scene.fields import FIELDS
    from brake_mol.scene.physical import DERIVED, QUANTITIES

    if not physical:
        lines = ["# brake_mol scene (scaled, the paper's variables): every field with its "
                 "default; delete what you keep", "example = 1", ""]  # fmt: skip
        for f in FIELDS:
            if f.in_toml and f.name not in ("physical",):
                lines.append(f"# {f.name} = {_toml(f.default)}   # {f.meaning}")
        return "\n".join(lines) + "\n"
    lines = [
        "# brake_mol scene: a brake in SI units. Every physical input is listed with its unit",
        "# and default; the required ones are set to a steel pin on a steel disc (handbook",
        "# values) so this file runs as written: brake-mol stop-time THIS.toml --error-bar.",
        "# Strings with units work with pint ('1000 rpm', '20 degC', '5 mm').",
        "",
    ]
    for f in FIELDS:  # the model choices (the scaled fields come from [physical])
        if f.in_toml and f.name not in DERIVED and f.name != "physical":
            lines.append(f"# {f.name} = {_toml(f.default)}   # {f.meaning}")
    lines += ["", "[physical]  # SI units"]
    for k, (unit, meaning, default) in QUANTITIES.items():
        u = f"[{unit}]" if unit else "[1]"
        if k in TEMPLATE_BRAKE:
            req = " (required)" if default is None else ""
            lines.append(f"{k} = {_toml(TEMPLATE_BRAKE[k])}   # {u} {meaning}{req}")
        else:
            shown = "not given" if default is None or default != default else _toml(default)
            lines.append(f"# {k} = {shown}   # {u} {meaning}")
    return "\n".join(lines) + "\n"


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if v is None:
        return "(none)"
    return repr(float(v)) if isinstance(v, float) else str(v)


def scene_command(args) -> int:
    """``scene new``: write a commented scene TOML (``--physical``: SI inputs)."""
    from pathlib import Path

    text = scene_template(args.physical)
    if args.out is None:
        print(text, end="")
        return 0
    from brake_mol.paths import check_writable

    check_writable("--out", args.out)
    Path(args.out).write_text(text, encoding="utf-8")
    print(f"wrote {args.out}: edit it, then brake-mol stop-time {args.out} --error-bar")
    return 0
