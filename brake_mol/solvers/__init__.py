"""Time integration methods: the paper's fixed-step scheme and the adaptive SUNDIALS ones."""
from __future__ import annotations

import math
from typing import Any

from ..errors import BrakeMolError, SceneError
from ..scene import Scene
from ..solution import Solution
from .base import METHODS, check_capabilities, check_options, method_info, runner
from .base import resolve_friction as stop_friction

__all__ = ["METHODS", "simulate", "stopping_time", "stop_time_run", "stop_time_scene"]

DEFAULT_METHOD = "ida"


def simulate(scene: Scene, method: str = DEFAULT_METHOD, **options: Any) -> Solution:
    """Solve the brake problem ``scene`` with ``method``.

    Parameters
    ----------
    scene : Scene
        Problem description.
    method : {"ida", "cvode", "paper"}
        ``ida`` (default) / ``cvode``: SUNDIALS, variable step and order, regularised friction,
        the stop found by root finding (options ``rtol``, ``atol``, ``t_eval``, ``fields``,
        ``energy``, ``linsolver``, … see :func:`.adaptive.simulate_adaptive`).
        ``paper``: the paper's fixed-step scheme (options ``dt``, ``slip_sign``, ``integral``,
        ``save_every``, ``fields``; see :func:`.paper.simulate_paper`).
    **options
        Also, for ``scene.wheel_model = "field"``: ``wheel_coupling`` (``"staggered"``,
        default: the mechanics first, then the field from the recorded P_f, u(0), ω;
        ``"monolithic"``: θ_w in IDA's state, :mod:`.monolithic`, in the wheel's eigenmodes
        with ``wheel_basis="modal"`` (default) or as nodal values, ``"nodal"``), ``wheel_mesh``
        (:class:`~brake_mol.wheel.WheelMesh`) or ``wheel_resolution`` (elements per patch
        radius over the band the patch sweeps; default 2.5), ``wheel_integrator`` (staggered:
        ``"modal"``, default, exact in time in the eigenmodes of the wheel's operator, or
        ``"bdf2"``), ``wheel_dt`` (staggered output/time step), ``wheel_snapshots`` (times
        of the face snapshots, ``"auto"``: four). ``wheel=False`` skips the wheel.

    Returns
    -------
    Solution
    """
    if not isinstance(scene, Scene):
        raise SceneError(f"scene must be a brake_mol.Scene, got {type(scene).__name__}")
    method_info(method)
    options = check_options(method, scene, options)
    wheel = options.pop("wheel", True)
    coupling = options.pop("wheel_coupling", "staggered")
    mesh = options.pop("wheel_mesh", None)
    resolution = options.pop("wheel_resolution", None)
    if resolution is not None and mesh is not None:
        raise SceneError("give wheel_mesh or wheel_resolution, not both")
    wheel_dt = options.pop("wheel_dt", None)
    integrator = options.pop("wheel_integrator", None)
    basis = options.pop("wheel_basis", "modal")
    snapshots = options.pop("wheel_snapshots", "auto")
    field = wheel and scene.wheel_model == "field"
    info = check_capabilities(method, scene, coupling if field else None)
    from ..physics import extreme_scales

    extremes = extreme_scales(scene, uses_eps=info.adaptive and
                              stop_friction(scene) == "regularised")
    if extremes:
        raise SceneError(f"the scene has scales no integrator resolves in double precision: "
                         f"{'; '.join(extremes)}")
    if field and coupling == "monolithic":
        if wheel_dt is not None or integrator is not None:
            raise SceneError("wheel_dt and wheel_integrator are the staggered coupling's; "
                             "the monolithic one is IDA's (adaptive, rtol)")
        from .adaptive import simulate_adaptive
        from .monolithic import MonolithicSystem, ModalMonolithicSystem

        if resolution is not None:  # the path is unknown before the run: the outer face
            from ..wheel import WheelMesh

            mesh = WheelMesh.for_scene(scene, resolution, track=(scene.h, scene.R))

        def factory(sc, energy):
            cls = ModalMonolithicSystem if basis == "modal" else MonolithicSystem
            return cls(sc, energy=energy, mesh=mesh, snapshot_times=snapshots)

        options.setdefault("linsolver", "gmres")
        return simulate_adaptive(scene, method="ida", system_factory=factory, **options)
    sol = _mechanics(scene, method, options)
    if wheel and scene.wheel_model != "none":
        from ..wheel import WheelMesh, lumped_wheel, wheel_field

        if resolution is not None:
            mesh = WheelMesh.for_path(scene, sol, resolution)
        if sol.t.size < 50:
            raise SceneError("wheel_model needs the mechanics on a fine time grid: call "
                             "simulate without t_eval (or with a fine one)")
        if scene.wheel_model == "field":
            from ..progress import note

            note(options.get("progress"), f"wheel field: the wheel's temperature along the "
                 f"mechanics' {sol.t.size} saved times ({integrator or 'modal'}, after the "
                 "mechanics; a minute or more on a fine wheel mesh)")
        sol = sol.with_wheel(
            lumped_wheel(sol) if scene.wheel_model == "lumped" else
            wheel_field(sol, mesh=mesh, dt=wheel_dt, snapshot_times=snapshots,
                        integrator="modal" if integrator is None else integrator))
    return sol


def _mechanics(scene: Scene, method: str, options: dict) -> Solution:
    """The registered runner of ``method`` (:mod:`.base`) on ``scene``; a user friction
    law's bad μ becomes one line naming the law, the value and where."""
    from ..physics import FrictionLawError

    try:
        return runner(method, scene)(scene, **options)
    except FrictionLawError as exc:
        from ..physics import MU_MAX

        mu, s_abs, theta = exc.args
        raise SceneError(f"friction_law {scene.friction_law.name!r} returned mu = {mu!r} at "
                         f"|s| = {s_abs:.6g}, theta_tip = {theta:.6g}: a friction coefficient "
                         f"must be finite, >= 0 and <= {MU_MAX:g}") from None
    except BrakeMolError:
        raise
    except Exception as exc:  # noqa: BLE001 - from the user's friction law, named in one line
        if scene.friction_law is None or not _raised_in_user_code(exc, scene.friction_law):
            raise
        first = (str(exc).splitlines() or [""])[0]
        raise SceneError(f"friction_law {scene.friction_law.name!r} raised "
                         f"{type(exc).__name__} during the run: {first}") from None


def _raised_in_user_code(exc: BaseException, law) -> bool:
    """Whether ``exc`` came out of a friction law's functions (numba keeps no traceback of
    the user's frames: an exception type the solvers never raise is taken as the law's)."""
    import traceback

    files = {getattr(getattr(fn, "__code__", None), "co_filename", None)
             for fn in (law.mu, law.dmu_ds, law.dmu_dtheta) if fn is not None}
    frames = {f.filename for f in traceback.extract_tb(exc.__traceback__)}
    return bool(files & frames) or not isinstance(exc, (ArithmeticError, IndexError,
                                                         AttributeError, KeyError))


def stop_time_scene(scene: Scene, method: str) -> Scene:
    """The scene a stop-time query solves: ``friction="auto"`` becomes the exact inclusion
    with IDA (as fast as the regularised sign on Figs 9–10, no ε: validation/
    stop_time_trust.md), the regularised sign with the other methods."""
    if scene.friction != "auto":
        return scene
    return scene.replace(friction="switching" if method == "ida" else "regularised")


def stop_time_run(scene: Scene, method: str = DEFAULT_METHOD, **options: Any) -> Solution:
    """The run behind a stop-time query: :func:`stop_time_scene`, no beam fields, no wheel
    (θ_w does not feed back on T*), and outputs at t_end only (SUNDIALS runs its own loop;
    the root ends it) without the energy quadratures. ``options`` override these defaults.
    """
    if not isinstance(scene, Scene):
        raise SceneError(f"scene must be a brake_mol.Scene, got {type(scene).__name__} "
                         "(e.g. bm.Scene.paper_example(1))")
    if "t_eval" in options:
        raise SceneError("t_eval: a stop-time query runs to the stop or t_end and takes no "
                         "output times (use simulate for a time series)")
    if scene.omega_prescribed is not None:
        raise SceneError("omega_prescribed: the wheel is driven at a prescribed speed and "
                         "does not stop; a stop-time query needs a free wheel "
                         "(omega_prescribed = None)")
    scene = stop_time_scene(scene, method)
    options.setdefault("fields", False)
    options["wheel"] = False
    if not method_info(method).adaptive:
        options.setdefault("save_every", 1_000_000_000)
    else:
        options.setdefault("t_eval", [0.0, scene.t_end])
        options.setdefault("energy", False)
    return simulate(scene, method, **options)


def stopping_time(scene: Scene, method: str = DEFAULT_METHOD, **options: Any) -> float:
    """The stopping time T*: first time ω reaches ``scene.stop_omega``; math.inf if not by t_end.

    Runs :func:`stop_time_run`. With ``scene.friction = "auto"`` (the default) and
    ``method="ida"`` it solves the exact stick–slip inclusion (:func:`stop_time_scene`).
    """
    sol = stop_time_run(scene, method, **options)
    return math.inf if sol.stop_time is None else float(sol.stop_time)
