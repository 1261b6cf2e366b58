"""Parameter identification: Scene fields fitted to measured series, with their uncertainty.

>>> data = bm.Measurements.from_csv("run42.csv")
>>> fit = bm.identify(scene, data, fit={"lambda1": (0.05, 1.0), "lambda3": (0.05, 5.0)})
>>> fit.values, fit.stderr, fit.correlation, fit.identifiable
>>> print(fit.summary()); fit.plot_fit("fit.png")
>>> fit = bm.identify([(pin_scene, pin_data), (brake_scene, brake_data)],
...                   fit={"k_wear": (1e-6, 1e-2), "lambda1": (0.05, 1.0)})

The problem is weighted least squares,

    min_x  ½ Σ_experiments Σ_series Σ_i ((m_i(x) − d_i) / σ_i)²,

solved with :func:`scipy.optimize.least_squares` (``trf``, bounds) in the scaled parameters
z = (x − lo)/(hi − lo) ∈ [0, 1]. Each residual evaluation is one forward run per experiment,
``simulate(scene.replace(**x), method, t_eval=data.t, fields=False, energy=False,
**options)``; the Jacobian is a forward difference with the relative step
``diff_step = sqrt(rtol)`` (the forward runs are accurate to ~rtol, so this balances
truncation and noise; validation/identification.md measures it), its p runs in parallel in
``workers`` processes. A stick–slip run's ω(t) is not smooth in the parameters under the
regularised sign (a stiff sgn_ε); with ``friction="auto"`` the fit runs the exact inclusion
(``friction="switching"``, method ``ida``), whose phase switches are roots located to the
tolerance. ``multistart=k`` adds k starts from Latin-hypercube points within the bounds and
keeps the best.

The fit ends when the Gauss–Newton step left is below :data:`STOP_STEP` standard errors (tested
at each accepted point, in the Jacobian's call; near the optimum the forward runs' noise would otherwise shrink
the trust region to xtol in many more runs). ``stages=k`` fits the first 1/2^(k−1), …, 1/2
of the data's time span first: on a long stick–slip run a first guess a few percent off puts
the late cycles out of phase, and the objective has local minima a short horizon lacks.

Uncertainty: at the optimum, cov = (JᵀJ)⁻¹ with J the Jacobian of the weighted residuals in
the physical parameters. A series with σ given is weighted by it; a series without σ gets
σ estimated from its residuals at the optimum (s² = RSS/(n − p n/N)), and when several
series are fitted the weights are re-estimated and the fit re-run from the optimum until
they settle. J is checked against a second one at :data:`CHECK_FACTOR` times the step:
where the quotients disagree they are not derivatives (:func:`_check_jacobian`) and are left
out. A parameter is reported not identifiable when its column is noise in every series, when
the information matrix is near-singular in it (a relative singular value of J·diag(|x|)
below :data:`SINGULAR_TOL`; its error bar is then inf) or when its error bar exceeds
|value|. The residuals' lag-1 autocorrelation says whether they look like the noise the
error bars assume (``noise_like``): a local minimum or model error shows there.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from typing import Any

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.identification.inputs import default_bounds, fit_bounds, fittable_fields, parse_fit
from brake_mol.identification.measurements import Measurements
from brake_mol.identification.result import IdentificationResult
from brake_mol.identification.runs import (
    ACF_TOL,
    CHECK_FACTOR,
    DEFAULT_RTOL,
    MESH_FACTOR,
    NOISE_TOL,
    SINGULAR_TOL,
    STAGE_STOP_STEP,
    STOP_STEP,
    WHEEL_GRID,
    _warm,
)
from brake_mol.identification.stage import _identify, _provisional
from brake_mol.scene.fields import show

__all__ = [
    "identify",
    "IdentificationResult",
    "fit_bounds",
    "default_bounds",
    "parse_fit",
    "fittable_fields",
    "SINGULAR_TOL",
    "DEFAULT_RTOL",
    "CHECK_FACTOR",
    "NOISE_TOL",
    "STOP_STEP",
    "STAGE_STOP_STEP",
    "ACF_TOL",
    "WHEEL_GRID",
    "MESH_FACTOR",
]


def identify(
    scene_or_experiments: Any,
    data: Measurements | None = None,
    fit: Any = None,
    method: str = "ida",
    workers: int = 1,
    multistart: int = 0,
    *,
    diff_step: float | None = None,
    seed: int = 0,
    max_nfev: int | None = None,
    speculative: bool | None = None,
    verbose: bool = False,
    optimize: bool = True,
    stages: int = 1,
    mesh_check: bool = True,
    rescue: bool = True,
    jacobian: str = "differences",
    engine: str = "local",
    scheduler: Any = None,
    security: Any = None,
    **options: Any,
) -> IdentificationResult:
    """Fit Scene fields to measurements by weighted least squares.

    Parameters
    ----------
    scene_or_experiments : Scene or list of (Scene, Measurements)
        One experiment (with ``data``) or several sharing the fitted parameters (a pin-on-disc
        test and a braking run, say). The first guess is the (first) scene's values, clipped
        into the bounds.
    data : Measurements
        The measurements of a single experiment.
    fit : dict {name: (lo, hi) or None}, or a list of names
        The fields to fit and their bounds (None: :func:`default_bounds`, the field's range
        clipped to [value/10, 10·value]). Any real Scene field (p_star and omega_prescribed
        when they hold a number) but t_end.
    method : str
        The forward runs' method (default ``ida``; with the scene's ``friction="auto"`` it
        runs the exact stick–slip inclusion).
    workers : int
        Processes for the forward runs of each Jacobian (and of the experiments); with
        ``engine="dask"`` and no ``scheduler``, the LocalCluster's workers.
    engine : {"local", "dask"}
        Where the forward runs go (:mod:`brake_mol.parallel.engines`): this machine's processes, or
        a Dask cluster (``scheduler``: an address, a scheduler file, a Client, or None for a
        LocalCluster of ``workers``); the same numbers either way.
    scheduler : str, path, distributed.Client or None
        With ``engine="dask"`` (a plain-TCP scheduler on another machine is refused:
        :mod:`brake_mol.parallel.security`).
    security : distributed.security.Security, optional
        With ``engine="dask"``: the cluster's TLS certificates
        (:func:`brake_mol.parallel.security.cluster_security`).
    multistart : int
        Extra starts: the best ``multistart`` of ``8·multistart`` Latin-hypercube points
        within the bounds (``seed``), ranked by their cost on the first stage's data (one
        forward run each); the best optimum is kept.
    diff_step : float, optional
        Relative forward-difference step; default ``sqrt(rtol)`` (1e-4 at the default
        rtol 1e-8; 1e-6 for the fixed-step scheme). Given alone, rtol defaults to its
        square.
    max_nfev : int, optional
        Residual evaluations allowed per start (least_squares; default 30·(p + 1)).
    speculative : bool, optional
        With workers > 1, run each trial point's difference runs together with the point
        itself (the Jacobian is ready if the step is accepted; wasted if not). Default True
        when workers > 1.
    verbose : bool
        A line per residual evaluation on stderr.
    stages : int
        Fit on growing time horizons first: the first 1/2^(stages−1), …, 1/2 of the data's
        time span, each fit starting from the last (default 1: the whole data at once). A
        stick–slip run's ω(t) and temperatures oscillate; on a long run a first guess a few
        percent off puts the late cycles out of phase and the objective has local minima
        that a short horizon does not have.
    mesh_check : bool
        Also run the model on twice the elements at the optimum (one run per experiment)
        and report the discretisation part of the error (``mesh_error``, ``total_error``,
        ``interval_total``): the move of the optimum it implies, ×4/3. Default True.
    rescue : bool
        When the optimum's residuals are not noise-like (lag-1 autocorrelation above
        :data:`ACF_TOL`: a local minimum or a model error), fit again with ``stages=3``,
        then on the whole record at once from a coordinate grid search of the first guess
        (:data:`~brake_mol.identification.search.PROFILE_POINTS` values of each parameter, ranked
        by their cost on the whole record; a short horizon can leave a
        parameter undetermined: the tip sticks through the first quarter of a pin-on-disc
        test, and then its friction force does not depend on λ1), and keep the best
        (noise-like residuals first, then the smaller cost in the first weights;
        ``attempts`` lists every try).
        Default True. If no try gives noise-like residuals every parameter is reported not
        identifiable (``why`` says so) and an :class:`~brake_mol.errors.IdentificationWarning`
        is issued: such values and error bars are not to be trusted.
    jacobian : {"differences", "sensitivities"}
        How the fit differentiates the model: forward differences (p + 1 runs per
        Jacobian, default), or the forward sensitivities integrated with the state
        (:mod:`brake_mol.derivatives.series`: one run of the augmented DAE gives the
        residuals and the Jacobian; method ``ida``, the quasi-static beam or the full beam
        with ``friction="regularised"``, series of the observation row — not the wheel
        temperature).
    optimize : bool
        False: no fit; the result holds the Jacobian, error bars and identifiability at the
        first guess (an experiment-design question: would these data, with these σ,
        determine these parameters?).
    **options
        Passed to :func:`brake_mol.simulate` (``rtol`` default 1e-8, ``atol``, ``dt`` for
        the paper scheme, …). ``t_eval`` is set from the data.

    Returns
    -------
    IdentificationResult
    """
    if not isinstance(rescue, bool):
        raise SceneError(f"rescue = {show(rescue)}: must be True or False")
    from brake_mol.parallel.engines import check_engine

    check_engine(engine, scheduler, security)
    kw = dict(
        method=method,
        workers=workers,
        diff_step=diff_step,
        seed=seed,
        max_nfev=max_nfev,
        speculative=speculative,
        verbose=verbose,
        optimize=optimize,
        mesh_check=mesh_check,
        jacobian=jacobian,
    )
    wall0 = time.perf_counter()
    # inputs checked first (a bad fit fails before a pool or cluster starts): no run
    warm = _identify(
        scene_or_experiments,
        data,
        fit,
        multistart=0,
        stages=1,
        options=dict(options),
        check_only=True,
        **kw,
    )
    from brake_mol.parallel.executor import executor

    with executor(engine, workers, scheduler, shared=warm, warm=_warm, security=security) as ex:
        kw["workers"] = ex.workers
        kw["executor"] = ex
        return _tries(
            scene_or_experiments,
            data,
            fit,
            multistart,
            stages,
            options,
            rescue,
            verbose,
            optimize,
            kw,
            wall0,
        )


def _tries(
    scene_or_experiments,
    data,
    fit,
    multistart,
    stages,
    options,
    rescue,
    verbose,
    optimize,
    kw,
    wall0,
) -> IdentificationResult:
    """The first fit, and the rescue's tries when its residuals are not noise-like."""
    res = _identify(
        scene_or_experiments,
        data,
        fit,
        multistart=multistart,
        stages=stages,
        options=dict(options),
        **kw,
    )
    tries = [(res, stages, multistart)]
    if rescue and optimize and not res.noise_like:
        plan = ([(3, multistart, False)] if stages < 3 else []) + [(1, multistart, True)]
        for st, ms, pr in plan:
            if verbose:
                print(
                    f"identify: residuals not noise-like; again with stages={st}, "
                    f"multistart={ms}" + (", from a grid search" if pr else ""),
                    file=sys.stderr,
                    flush=True,
                )
            try:
                r = _identify(
                    scene_or_experiments,
                    data,
                    fit,
                    multistart=ms,
                    stages=st,
                    options=dict(options),
                    profile=pr,
                    **kw,
                )
            except KeyboardInterrupt:  # the best completed try, with its error bars
                from brake_mol.errors import Interrupted

                done = _settle(tries, time.perf_counter() - wall0, True)
                msg = (
                    f"identify interrupted (Ctrl-C) during the rescue's try with stages={st}: "
                    "the best completed fit (with its error bars, residuals not noise-like); "
                    "exc.fit holds it"
                )
                raise Interrupted(
                    msg, partial=dataclasses.replace(done, message=f"{msg}; {done.message}")
                ) from None
            tries.append((r, st, ms))
            if r.noise_like:
                break
    return _settle(tries, time.perf_counter() - wall0, rescue and optimize)


def _comparable_cost(res: IdentificationResult) -> float:
    """½ Σ (residual/σ)² with the data's σ where given, else each series' spread (the
    first weights): the same weights for every try, unlike ``cost``, whose estimated σ
    follow the residuals."""
    total = 0.0
    for d, r in zip(res._per(res.data), res._per(res.residuals)):
        for n in d.names:
            s = d.sigma[n] if n in d.sigma else _provisional(d[n])
            total += float(np.sum((np.asarray(r[n]) / s) ** 2))
    return 0.5 * total


def _settle(tries: list, wall: float, rescued: bool) -> IdentificationResult:
    """The best of the tries (noise-like residuals first, then the comparable cost), with
    the tries' solves and time, and every parameter marked not identifiable when even the
    best is not noise-like."""
    import dataclasses
    import warnings

    from brake_mol.errors import IdentificationWarning

    ranked = sorted(
        range(len(tries)), key=lambda k: (not tries[k][0].noise_like, _comparable_cost(tries[k][0]))
    )
    best = tries[ranked[0]][0]
    attempts = [
        {
            "stages": st,
            "multistart": ms,
            "values": dict(r.values),
            "stderr": dict(r.stderr),
            "residual_autocorrelation": r.residual_autocorrelation,
            "noise_like": r.noise_like,
            "cost": _comparable_cost(r),
            "n_solves": r.n_solves,
            "wall_time": r.wall_time,
            "kept": k == ranked[0],
        }
        for k, (r, st, ms) in enumerate(tries)
    ]
    changes: dict[str, Any] = {
        "attempts": attempts,
        "wall_time": wall,
        "n_solves": sum(r.n_solves for r, _, _ in tries),
        "n_failed": sum(r.n_failed for r, _, _ in tries),
    }
    if len(tries) > 1:
        k = ranked[0]
        changes["message"] = (
            best.message + f"; residuals of the first fit not noise-like, "
            f"{len(tries) - 1} more fit(s) (rescue): kept stages="
            f"{tries[k][1]}, multistart={tries[k][2]}"
        )
    if not best.noise_like and rescued:
        worst = max(v for row in best._per(best.residual_autocorrelation) for v in row.values())
        why = (
            f"residuals not noise-like (lag-1 autocorrelation {worst:+.2f} > {ACF_TOL:g}) "
            f"after {len(tries)} fit(s): a local minimum or a model error"
        )
        changes["identifiable"] = {n: False for n in best.names}
        changes["why"] = {
            n: (why + ("; " + best.why[n] if best.why[n] else "")) for n in best.names
        }
        warnings.warn(
            f"identify: {why}; the values and error bars are not to be trusted "
            "(try other bounds or starts, or check the model and the data)",
            IdentificationWarning,
            stacklevel=3,
        )
    return dataclasses.replace(best, **changes)
