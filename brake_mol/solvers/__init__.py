"""Time integration methods: the paper's fixed-step scheme and the adaptive SUNDIALS ones."""

from __future__ import annotations

import math
from typing import Any

from brake_mol.errors import BrakeMolError, Interrupted, SceneError, SolverError
from brake_mol.scene.scene import Scene
from brake_mol.solution.result import Solution
from brake_mol.solvers.registry import COUPLINGS, METHODS, load, method_info, runner

__all__ = ["METHODS", "simulate", "stopping_time", "stop_time_run", "stop_time_scene"]

DEFAULT_METHOD = "ida"


def simulate(
    scene: Scene, method: str = DEFAULT_METHOD, *, throw: bool = True, **options: Any
) -> Solution:
    """Solve the brake problem ``scene`` with ``method``.

        Parameters
        ----------
        scene : Scene
            Problem description.
        method : str
            A key of :data:`~brake_mol.solvers.registry.METHODS`: ``ida`` (default) / ``cvode``:
            SUNDIALS, variable step and order, regularised friction (``scene.friction =
            "switching"``: the exact stick–slip inclusion, with ``ida``), the stop found by root
            finding; ``paper``: the paper's fixed-step scheme.
        throw : bool
            True (default): a solver failure raises :class:`~brake_mol.errors.SolverError` (t,
            ω, step, the result code, and the partial record as ``exc.partial``). False: the
            partial record is returned, a Solution of ``status = "failed"``, ``success`` False,
            ``code`` the result code and ``message`` where and why. Bad input always raises
            :class:`~brake_mol.errors.SceneError`.
        **options
            Checked once against the method's options (:mod:`.options`, :mod:`.spec`) and
            recorded in full as ``sol.options``:

    {OPTIONS_DOC}

        Returns
        -------
        Solution

        Raises
        ------
        Interrupted
            Ctrl-C during the run (a KeyboardInterrupt, so a script or loop stops): the run up
            to there, status ``"interrupted"``, is ``exc.solution``.
    """
    if not isinstance(scene, Scene):
        raise SceneError(f"scene must be a brake_mol.Scene, got {type(scene).__name__}")
    if not isinstance(throw, bool):
        raise SceneError(f"throw = {throw!r}: must be True or False")
    from brake_mol.solvers.spec import make_spec

    spec = make_spec(method, scene, options)
    after = spec.wheel == "lumped" or (spec.wheel == "field" and COUPLINGS[spec.coupling].after)
    if after and spec.save.times is not None and len(spec.save.times) < WHEEL_MIN_TIMES:
        raise SceneError(  # the wheel is integrated along the saved series: it must be fine
            f"t_eval: {len(spec.save.times)} output time(s), and wheel_model = "
            f"{scene.wheel_model!r} is integrated along the mechanics' saved series (it needs "
            f">= {WHEEL_MIN_TIMES}): call simulate without t_eval (or with a fine one), or "
            "pass wheel=False"
        )
    try:
        sol = _mechanics(scene, spec)
    except SolverError as exc:
        if throw or exc.partial is None:
            raise
        return exc.partial
    if sol.status == "interrupted":  # Ctrl-C: propagate, with the run up to there
        raise Interrupted(
            f"simulate: {sol.message}; exc.solution holds the run up to there"
            + ("" if spec.wheel == "none" else " (without the wheel temperature)"),
            partial=sol,
        )
    if scene.physical is not None:
        from brake_mol.solution.plausibility import judge

        judge(sol)
    if spec.wheel == "lumped":
        from brake_mol.wheel import lumped_wheel

        sol = sol.with_wheel(lumped_wheel(sol))
    elif spec.wheel == "field" and COUPLINGS[spec.coupling].after:
        sol = sol.with_wheel(load(COUPLINGS[spec.coupling].after)(sol, spec))
    return sol


#: The fewest saved times a wheel integrated after the mechanics (lumped, or the staggered
#: field) is computed along; a coarser t_eval is refused (it gave θ_w = 0 at t_eval = [0.5]).
WHEEL_MIN_TIMES = 50


def _options_doc() -> str:
    from brake_mol.solvers.options import OPTIONS, options_doc
    from brake_mol.solvers.registry import FRICTIONS, options_of

    lines = []
    for m, info in METHODS.items():
        own = options_of(m, "regularised")
        lines.append(f"        {m}: " + ", ".join(own))
        for f, fi in FRICTIONS.items():
            if info.systems and f in dict(info.systems) and fi.groups:
                extra = [n for n in options_of(m, f) if n not in own]
                lines.append(f"        {m} with friction={f!r} also: " + ", ".join(extra))
    lines.append(
        "        every method, with a wheel model: "
        + ", ".join(n for n, o in OPTIONS.items() if o.group == "wheel")
    )
    lines.append("")
    lines.append(options_doc(tuple(OPTIONS), indent=" " * 8))
    return "\n".join(lines)


simulate.__doc__ = simulate.__doc__.replace("{OPTIONS_DOC}", _options_doc())


def _mechanics(scene: Scene, spec) -> Solution:
    """The registered runner of the spec's method on ``scene``; a user friction law's bad μ
    becomes one line naming the law, the value and where."""
    from brake_mol.physics.friction import FrictionLawError

    try:
        return runner(spec.method)(scene, spec)
    except FrictionLawError as exc:
        from brake_mol.physics.friction import bad_mu_text

        raise SceneError(bad_mu_text(scene.friction_law.name, *exc.args)) from None
    except BrakeMolError:
        raise
    except Exception as exc:  # noqa: BLE001 - from the user's friction law, named in one line
        if scene.friction_law is None or not _raised_in_user_code(exc, scene.friction_law):
            raise
        first = (str(exc).splitlines() or [""])[0]
        raise SceneError(
            f"friction_law {scene.friction_law.name!r} raised "
            f"{type(exc).__name__} during the run: {first}"
        ) from None


def _raised_in_user_code(exc: BaseException, law) -> bool:
    """Whether ``exc`` came out of a friction law's functions (numba keeps no traceback of
    the user's frames: an exception type the solvers never raise is taken as the law's)."""
    import traceback

    files = {
        getattr(getattr(fn, "__code__", None), "co_filename", None)
        for fn in (law.mu, law.dmu_ds, law.dmu_dtheta)
        if fn is not None
    }
    frames = {f.filename for f in traceback.extract_tb(exc.__traceback__)}
    return bool(files & frames) or not isinstance(
        exc, (ArithmeticError, IndexError, AttributeError, KeyError)
    )


def stop_time_scene(scene: Scene, method: str, reason: bool = False):
    """The scene a stop-time query solves: ``friction="auto"`` becomes the exact inclusion
    with IDA (as fast as the regularised sign on Figs 9–10, no ε: validation/
    stop_time_trust.md), the regularised sign with the other methods; ``beam_model="auto"``
    the model the scene's scales call for (:func:`brake_mol.analysis.model_choice.choose`;
    the full beam with a method that solves no other). With ``reason``: (scene, why that
    beam model)."""
    if scene.friction == "auto":
        scene = scene.replace(friction="switching" if method == "ida" else "regularised")
    why = f"beam_model = {scene.beam_model!r} as asked"
    if scene.beam_model == "auto":
        from brake_mol.analysis.model_choice import choose

        model, why = choose(scene, "stop-time")
        if model not in method_info(method).beam_models:
            model, why = "full", f"method {method!r} solves the full beam only ({why})"
        scene = scene.replace(beam_model=model)
    return (scene, why) if reason else scene


def stop_time_run(
    scene: Scene, method: str = DEFAULT_METHOD, *, t_end: float | None = None, **options: Any
) -> Solution:
    """The run behind a stop-time query: :func:`stop_time_scene`, no beam fields, no wheel
    (θ_w does not feed back on T*), and outputs at the end only (SUNDIALS runs its own loop;
    the root ends it) without the energy quadratures. ``options`` override these defaults.

    It runs until the wheel stops (:mod:`.horizon`: the scene's t_end is only the first
    horizon), or to ``t_end`` if one is given. A run that does not stop has
    ``sol.stop_time = None``, ``sol.scene.t_end`` the horizon reached and ``sol.message``
    saying so.
    """
    if not isinstance(scene, Scene):
        raise SceneError(
            f"scene must be a brake_mol.Scene, got {type(scene).__name__} "
            "(e.g. bm.Scene.paper_example(1))"
        )
    if "t_eval" in options:
        raise SceneError(
            "t_eval: a stop-time query runs to the stop or t_end and takes no "
            "output times (use simulate for a time series)"
        )
    if scene.omega_prescribed is not None:
        raise SceneError(
            "omega_prescribed: the wheel is driven at a prescribed speed and "
            "does not stop; a stop-time query needs a free wheel "
            "(omega_prescribed = None)"
        )
    from brake_mol.solvers.horizon import run_until_stop

    scene, why = stop_time_scene(scene, method, reason=True)
    options.setdefault("fields", False)
    if scene.wheel_model != "none":
        options["wheel"] = False
    adaptive = method_info(method).adaptive
    if not adaptive:
        options.setdefault("save_every", 1_000_000_000)
    else:
        options.setdefault("energy", False)

    def run(sc: Scene, m: str, **opts: Any) -> Solution:
        if adaptive:
            opts.setdefault("t_eval", [0.0, sc.t_end])
        return simulate(sc, m, **opts)

    import warnings

    from brake_mol.errors import PlausibilityWarning

    with warnings.catch_warnings():  # each run's (two rows) is judged again below, once
        warnings.simplefilter("ignore", PlausibilityWarning)
        sol = run_until_stop(scene, method, t_end, run, **options)
    sol.model_reason = why
    if scene.physical is not None:
        from brake_mol.solution.plausibility import judge_by_scales

        sol.warnings = [w for w in sol.warnings if "energy balance" in w]
        judge_by_scales(sol)
    return sol


def stopping_time(
    scene: Scene, method: str = DEFAULT_METHOD, *, t_end: float | None = None, **options: Any
) -> float:
    """The stopping time T*: the first time ω reaches ``scene.stop_omega``.

    Runs :func:`stop_time_run`: until the wheel stops (the scene's t_end is only the first
    horizon, :mod:`.horizon`), or to ``t_end`` if given. With ``scene.friction = "auto"``
    (the default) and ``method="ida"`` it solves the exact stick–slip inclusion
    (:func:`stop_time_scene`).

    Returns
    -------
    float
        T*, or ``math.inf`` when the wheel did not stop; then a :class:`NoStopWarning`
        names the t_end reached and how to look further.
    """
    sol = stop_time_run(scene, method, t_end=t_end, **options)
    if sol.stop_time is None:
        import warnings

        from brake_mol.errors import NoStopWarning

        warnings.warn(sol.message or "the wheel did not stop", NoStopWarning, stacklevel=2)
        return math.inf
    return float(sol.stop_time)
