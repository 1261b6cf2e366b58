"""The staggered coupling's run (the registry's ``after``): the wheel field integrated after the
mechanics, from its recorded P_f, u(0) and ω."""

from __future__ import annotations

from brake_mol.errors import SceneError
from brake_mol.wheel.mesh import WheelMesh
from brake_mol.wheel.staggered import wheel_field


def wheel_field_after(sol, spec):
    """The staggered coupling's run (the registry's ``after``): the wheel field from the
    mechanics' recorded P_f, u(0) and ω, on the spec's mesh (or one of ``wheel_resolution``
    elements per patch radius over the band the recorded path sweeps), with its
    integrator, step and snapshot times."""
    w = spec.wheel_options()
    mesh = w.get("mesh")
    if w.get("resolution") is not None:
        mesh = WheelMesh.for_path(sol.scene, sol, w["resolution"])
    if sol.t.size < 50:
        raise SceneError(
            "wheel_model needs the mechanics on a fine time grid: call "
            "simulate without t_eval (or with a fine one)"
        )
    integrator = w.get("integrator") or "modal"
    from brake_mol.progress import note

    note(
        spec.progress,
        f"wheel field: the wheel's temperature along the mechanics' "
        f"{sol.t.size} saved times ({integrator}, after the mechanics; a minute or more on "
        "a fine wheel mesh)",
    )
    return wheel_field(
        sol,
        mesh=mesh,
        dt=w.get("dt"),
        snapshot_times=w.get("snapshots", "auto"),
        integrator=integrator,
    )
