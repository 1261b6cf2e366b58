"""``bm.sensitivities``: the derivatives of T*, the peak tip temperature and the wear with
respect to any real scene field or physical input, from one forward-sensitivity run (issue
39; :mod:`.forward`, :mod:`.run`), with their errors."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from brake_mol.errors import SceneError

__all__ = ["sensitivities"]


def _check_rtol(rtol) -> float:
    try:
        r = float(rtol)
    except (TypeError, ValueError):
        raise SceneError(f"rtol = {rtol!r} must be a number in (1e-14, 1e-2]") from None
    if not (1e-14 < r <= 1e-2):
        raise SceneError(f"rtol = {r!r} is outside (1e-14, 1e-2]")
    return r


def sensitivities(
    scene,
    outputs: str | Sequence[str] = ("stop_time", "peak_tip_temperature", "wear"),
    wrt: str | Sequence[str] | None = None,
    *,
    rtol: float = 1e-7,
    atol: float | None = None,
    error: bool = True,
    tighten: float = 10.0,
    scaled_fields: bool = False,
    progress=False,
):
    """Derivatives of a scene's answers by forward sensitivity analysis (issue 39).

    The state's sensitivities to every parameter are integrated with the state as one DAE
    by IDA (:mod:`brake_mol.derivatives.forward`); the stop time's derivative follows from
    the root ω = ω_stop, the peak's and the wear's from their values there
    (:mod:`brake_mol.derivatives.run`). The model is the one a stop-time query solves
    (``beam_model = "auto"``: chosen by the scene's scales) with its friction treatment: the
    exact inclusion's stick ⇄ slip switches move with the parameters, and the
    sensitivities jump there (:mod:`brake_mol.derivatives.switches`).

    Parameters
    ----------
    scene : Scene
        A free wheel (no ``omega_prescribed``).
    outputs : str or sequence of str
        ``"stop_time"``, ``"peak_tip_temperature"``, ``"wear"`` (at the stop).
    wrt : str or sequence of str, optional
        Scene fields (``"p_star"``, ``"lambda1"``, ``"J"``, ``"omega0"``, …) or, on a
        physical scene, SI inputs (``"force"``, ``"inertia"``, ``"arm"``, …). Default
        :data:`~brake_mol.derivatives.parameters.DEFAULT_WRT` (the force, the initial speed,
        the wheel's inertia, λ1).
    rtol, atol : float
        IDA's tolerances (the state's and the sensitivities' error test).
    error : bool
        Also run at rtol/``tighten`` (a full beam that sticks and slips also at
        rtol/tighten²): the values and derivatives reported are the tightest run's, their
        errors the largest difference of successive runs plus the tightest run's error-test
        floor rtol' · |y|/|θ| (the tolerance part; the mesh's and the beam model's are
        :func:`~brake_mol.error_bars`'s, on the values). False: one run, errors NaN (the
        cost of the value and its gradient alone).

    progress : bool or Progress
        Report t, ω and steps of each run on stderr (True), or into a
        :class:`~brake_mol.progress.Progress`.
    scaled_fields : bool
        On a physical scene, a name that is both an SI input and a scene field (``omega0``,
        ``lambda3``, ``gamma``, …) is the SI input; True: the scaled field (what sweeps,
        fits and propagations vary).

    Returns
    -------
    Sensitivities
        ``.derivative(output, wrt)``, ``.error(output, wrt)``, ``.elasticity(...)``,
        ``.summary()``, ``.to_frame()``, ``.to_xarray()``.

    Notes
    -----
    Cost (validation/sensitivities.md): on the quasi-static beam the value and a gradient
    in 3 parameters take about 0.6–2.6× the value alone (central differences: 7 solves).
    Through stick–slip the sensitivities swing at every switch (jump, with the exact
    inclusion) and their error test asks for more steps: Example 3 at p* = 300 on 10
    elements ~5× (regularised sign and exact inclusion alike); the
    paper's Example 1 on its 1000 elements ~8× the steps of the value (36.8 s for the
    first 1.0 of its 4.48 in one parameter, against 2.2 s): differentiate such a scene on
    a coarser mesh (``n_elements=20``–``50``), whose derivatives converge with it.

    Examples
    --------
    >>> s = bm.sensitivities(bm.Scene.paper_example(2), wrt=("p_star", "lambda1"))
    >>> s.elasticity("stop_time", "p_star")  # % of T* per +1 % of force
    """
    from brake_mol.derivatives.parameters import default_wrt, parameters
    from brake_mol.derivatives.result import Sensitivities
    from brake_mol.derivatives.run import OUTPUTS, check_outputs, forward_run, resolved_scene
    from brake_mol.scene.scene import Scene
    from brake_mol.solution.units import units_of

    if not isinstance(scene, Scene):
        raise SceneError(
            f"scene must be a brake_mol.Scene, got {type(scene).__name__} "
            "(e.g. bm.Scene.paper_example(2))"
        )
    if scene.omega_prescribed is not None:
        raise SceneError(
            "omega_prescribed: the wheel is driven at a prescribed speed and does not stop; "
            "sensitivities need a free wheel (omega_prescribed = None)"
        )
    outs = check_outputs(outputs)
    rtol = _check_rtol(rtol)
    tighten = float(tighten)
    if not (tighten > 1.0 and math.isfinite(tighten)):
        raise SceneError(f"tighten = {tighten!r} must be a finite number > 1")
    wall0 = time.perf_counter()
    sc, model, why, note = resolved_scene(scene)
    if wrt is None:
        wrt = default_wrt(sc)
    pars = parameters(sc, wrt, fields=scaled_fields)
    from brake_mol.progress import Progress

    if not (progress is None or isinstance(progress, (bool, Progress))):
        raise SceneError(
            f"progress = {progress!r}: must be True, False, None or a brake_mol.progress.Progress"
        )

    def report(k):
        if not progress:
            return None
        rep = (
            Progress(None, label=f"sensitivities, run {k + 1}: ") if progress is True else progress
        )
        if sc.physical is not None and rep.time_scale is None:
            rep.time_scale = sc.physical.scales().time
        return rep

    def run(k, r, a):
        rep = report(k)
        try:
            return forward_run(sc, pars, outs, model=model, rtol=r, atol=a, report=rep)
        finally:
            if rep is not None:
                rep.close()

    runs = [run(0, rtol, atol)]
    # companions: rtol/tighten; a full or modal beam that sticks and slips (several maxima of the tip
    # temperature) also rtol/tighten²: through stick–slip the error does not fall with the
    # tolerance steadily, and two runs can agree by chance (validation/sensitivities.md)
    sticks = model in ("full", "modal") and runs[0]["stats"]["peaks"] > 1
    n_comp = 0 if not error else (2 if sticks else 1)
    for k in range(1, n_comp + 1):
        f = tighten**k
        runs.append(run(k, rtol / f, None if atol is None else atol / f))
    best = runs[-1]
    m = len(pars)

    def matrix_of(run):
        return np.array([run["derivatives"][o] for o in outs]).reshape(len(outs), m)

    matrix = matrix_of(best)
    u = units_of(sc)
    offsets = {o: float(u.convert(OUTPUTS[o][1], 0.0)) for o in outs}
    if error:
        # the largest difference of successive runs, and the floor of the tightest run's
        # error test: s_k is held to rtol·|y| (its absolute tolerance the state's), i.e.
        # d y/d θ_k to rtol·|y|/θ̂_k
        diffs = [np.abs(matrix_of(a) - matrix_of(b)) for a, b in zip(runs, runs[1:])]
        level = np.array([abs(best["values"][o] - offsets[o]) for o in outs])
        theta = np.array([p.scale for p in pars])
        floor = (rtol / tighten**n_comp) * level[:, None] / theta[None, :]
        errors = np.maximum.reduce(diffs) + np.where(np.isfinite(floor), floor, 0.0)
        value_errors = {
            o: max(abs(a["values"][o] - b["values"][o]) for a, b in zip(runs, runs[1:]))
            for o in outs
        }
    else:
        errors = np.full_like(matrix, math.nan)
        value_errors = {o: math.nan for o in outs}
    if not best["stats"]["stopped"]:
        import warnings

        from brake_mol.errors import NoStopWarning
        from brake_mol.solution.units import value_text

        t_end = value_text(sc, "time", best["stats"]["t_end"], "g")
        why = (
            f"the wheel did not stop by t = {t_end}: T* and its derivatives are NaN, the "
            f"peak tip temperature and the wear are those up to t = {t_end} (a free wheel "
            "with no contact force never stops)"
        )
        warnings.warn(why, NoStopWarning, stacklevel=2)
        note = f"{note}; {why}" if note else why
    out_units = {o: (u.label_unit(OUTPUTS[o][1]) if u.si else "scaled") for o in outs}
    stats = dict(best["stats"])
    stats.update(
        runs=len(runs),
        steps=sum(r["stats"]["steps"] for r in runs),
        residual_evals=sum(r["stats"]["residual_evals"] for r in runs),
        wall_time=time.perf_counter() - wall0,
        run_wall_times=[r["stats"]["wall_time"] for r in runs],
    )
    return Sensitivities(
        outputs=outs,
        wrt=tuple(p.name for p in pars),
        values={o: float(best["values"][o]) for o in outs},
        value_errors=value_errors,
        matrix=matrix,
        errors=errors,
        parameter_values={p.name: p.value for p in pars},
        parameter_units={p.name: p.unit for p in pars},
        output_units=out_units,
        offsets=offsets,
        model=model,
        model_reason=why,
        note=note,
        stats=stats,
        scene=sc,
    )
