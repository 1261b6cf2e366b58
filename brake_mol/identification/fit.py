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

import math
import sys
import time
from typing import Any

import numpy as np

from brake_mol.errors import BrakeMolError, SceneError
from brake_mol.identification.measurements import Measurements
from brake_mol.scene.scene import Scene
from brake_mol.scene.fields import show

from brake_mol.identification.result import IdentificationResult, _result
from brake_mol.identification.runs import (ACF_TOL, CHECK_FACTOR, DEFAULT_RTOL, MESH_FACTOR, NOISE_TOL,
                            SINGULAR_TOL, STAGE_STOP_STEP, STOP_STEP, WHEEL_GRID, _Experiment,
                            _fit_scene, _method_takes, _Problem, _warm)
from brake_mol.identification.search import _fit_stage
from brake_mol.identification.inputs import _experiments, default_bounds, fit_bounds, fittable_fields, parse_fit

__all__ = ["identify", "IdentificationResult", "fit_bounds", "default_bounds", "parse_fit",
           "fittable_fields", "SINGULAR_TOL", "DEFAULT_RTOL", "CHECK_FACTOR", "NOISE_TOL",
           "STOP_STEP", "STAGE_STOP_STEP", "ACF_TOL", "WHEEL_GRID", "MESH_FACTOR"]


def _provisional(values: np.ndarray) -> float:
    """A first weight for a series without σ (its spread; re-estimated at the optimum)."""
    s = float(np.std(values))
    if s > 0:
        return s
    return max(float(np.max(np.abs(values))), 1e-300) or 1.0


def identify(scene_or_experiments: Any, data: Measurements | None = None, fit: Any = None,
             method: str = "ida", workers: int = 1, multistart: int = 0, *,
             diff_step: float | None = None, seed: int = 0, max_nfev: int | None = None,
             speculative: bool | None = None, verbose: bool = False, optimize: bool = True,
             stages: int = 1, mesh_check: bool = True, rescue: bool = True,
             engine: str = "local", scheduler: Any = None,
             **options: Any) -> IdentificationResult:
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
        With ``engine="dask"``.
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

    check_engine(engine, scheduler)
    kw = dict(method=method, workers=workers, diff_step=diff_step, seed=seed,
              max_nfev=max_nfev, speculative=speculative, verbose=verbose, optimize=optimize,
              mesh_check=mesh_check)
    wall0 = time.perf_counter()
    # inputs checked first (a bad fit fails before a pool or cluster starts): no run
    warm = _identify(scene_or_experiments, data, fit, multistart=0, stages=1,
                     options=dict(options), check_only=True, **kw)
    from brake_mol.parallel.executor import executor

    with executor(engine, workers, scheduler, shared=warm, warm=_warm) as ex:
        kw["workers"] = ex.workers
        kw["executor"] = ex
        return _tries(scene_or_experiments, data, fit, multistart, stages, options,
                      rescue, verbose, optimize, kw, wall0)


def _tries(scene_or_experiments, data, fit, multistart, stages, options, rescue, verbose,
           optimize, kw, wall0) -> IdentificationResult:
    """The first fit, and the rescue's tries when its residuals are not noise-like."""
    res = _identify(scene_or_experiments, data, fit, multistart=multistart, stages=stages,
                    options=dict(options), **kw)
    tries = [(res, stages, multistart)]
    if rescue and optimize and not res.noise_like:
        plan = ([(3, multistart, False)] if stages < 3 else []) + \
            [(1, multistart, True)]
        for st, ms, pr in plan:
            if verbose:
                print(f"identify: residuals not noise-like; again with stages={st}, "
                      f"multistart={ms}" + (", from a grid search" if pr else ""),
                      file=sys.stderr, flush=True)
            r = _identify(scene_or_experiments, data, fit, multistart=ms, stages=st,
                          options=dict(options), profile=pr, **kw)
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

    ranked = sorted(range(len(tries)), key=lambda k: (not tries[k][0].noise_like,
                                                       _comparable_cost(tries[k][0])))
    best = tries[ranked[0]][0]
    attempts = [{"stages": st, "multistart": ms, "values": dict(r.values),
                 "noise_like": r.noise_like, "cost": _comparable_cost(r),
                 "n_solves": r.n_solves, "wall_time": r.wall_time, "kept": k == ranked[0]}
                for k, (r, st, ms) in enumerate(tries)]
    changes: dict[str, Any] = {"attempts": attempts, "wall_time": wall,
                               "n_solves": sum(r.n_solves for r, _, _ in tries),
                               "n_failed": sum(r.n_failed for r, _, _ in tries)}
    if len(tries) > 1:
        k = ranked[0]
        changes["message"] = (best.message + f"; residuals of the first fit not noise-like, "
                              f"{len(tries) - 1} more fit(s) (rescue): kept stages="
                              f"{tries[k][1]}, multistart={tries[k][2]}")
    if not best.noise_like and rescued:
        worst = max(v for row in best._per(best.residual_autocorrelation)
                    for v in row.values())
        why = (f"residuals not noise-like (lag-1 autocorrelation {worst:+.2f} > {ACF_TOL:g}) "
               f"after {len(tries)} fit(s): a local minimum or a model error")
        changes["identifiable"] = {n: False for n in best.names}
        changes["why"] = {n: (why + ("; " + best.why[n] if best.why[n] else ""))
                          for n in best.names}
        warnings.warn(f"identify: {why}; the values and error bars are not to be trusted "
                      "(try other bounds or starts, or check the model and the data)",
                      IdentificationWarning, stacklevel=3)
    return dataclasses.replace(best, **changes)


def _identify(scene_or_experiments: Any, data: Measurements | None, fit: Any, *, method: str,
              workers: int, multistart: int, diff_step: float | None, seed: int,
              max_nfev: int | None, speculative: bool | None, verbose: bool, optimize: bool,
              stages: int, mesh_check: bool, options: dict, executor: Any = None,
              check_only: bool = False, profile: bool = False) -> IdentificationResult | list:
    """One fit (:func:`identify` without the rescue). ``executor``: where the forward runs
    go (:mod:`brake_mol.parallel.executor`; None: this process). ``check_only``: the inputs
    checked, nothing run; returns the experiments' forward-run setups (what a worker warms
    up with)."""
    wall0 = time.perf_counter()
    from brake_mol.solvers.registry import method_info

    info = method_info(method)
    pairs = _experiments(scene_or_experiments, data)
    bounds = fit_bounds(pairs[0][0], fit)
    for k, (sc, _) in enumerate(pairs[1:], start=2):
        for name, (lo, hi) in bounds.items():
            for end in (lo, hi):
                try:
                    sc.replace(**{name: end})
                except SceneError as exc:
                    raise SceneError(f"fit: experiment {k}: {name} bounds ({lo:g}, {hi:g}): "
                                     f"{exc}") from None
    from brake_mol.parallel.executor import check_workers

    workers = check_workers(workers)
    if isinstance(multistart, bool) or not isinstance(multistart, (int, np.integer)) \
            or multistart < 0:
        raise SceneError(f"multistart = {show(multistart)}: must be an integer >= 0")
    if "t_eval" in options:
        raise SceneError("t_eval: identify compares the runs at the data's times; drop it")
    if diff_step is not None and not (isinstance(diff_step, (int, float)) and
                                      0 < diff_step < 0.1):
        raise SceneError(f"diff_step = {show(diff_step)}: must be a number in (0, 0.1)")
    if info.adaptive:
        if "rtol" in options:
            from brake_mol.solvers.options import check_value

            options["rtol"] = check_value("rtol", options["rtol"], pairs[0][0])
        else:
            options["rtol"] = DEFAULT_RTOL if diff_step is None else \
                float(min(max(diff_step ** 2, 1e-13), 1e-2))
        step = math.sqrt(options["rtol"]) if diff_step is None else float(diff_step)
    else:
        step = 1e-6 if diff_step is None else float(diff_step)

    exps = [_experiment(sc, d, f"experiment {k + 1} ({d.source})" if len(pairs) > 1 else
                        d.source, method, options)
            for k, (sc, d) in enumerate(pairs)]
    x0 = np.array([float(getattr(pairs[0][0], n)) for n in bounds])
    p = len(bounds)
    nfev = max_nfev or 30 * (p + 1)
    if sum(e.data.n_values for e in exps) <= p:
        raise SceneError(f"identify: {sum(e.data.n_values for e in exps)} measured values for "
                         f"{p} parameters; need more values than parameters")
    if isinstance(stages, bool) or not isinstance(stages, (int, np.integer)) or stages < 1:
        raise SceneError(f"stages = {show(stages)}: must be an integer >= 1")
    fractions = [2.0 ** -(stages - 1 - j) for j in range(stages)] if optimize else [1.0]
    spec = True if speculative is None else bool(speculative)
    if check_only:
        return [(e.scene, method, e.options, e.data.t, e.names, None) for e in exps]
    from brake_mol.parallel.executor import SerialExecutor

    pool = executor if executor is not None else SerialExecutor()
    counts = {"n_solves": 0, "n_failed": 0, "n_stopped": 0, "errors": []}
    records: list = []
    z = None
    for j, frac in enumerate(fractions):
        stage = exps if frac == 1.0 else [_truncated(e, frac, p) for e in exps]
        prob = _Problem(stage, bounds, method, step, pool.workers, spec, verbose, pool)
        if frac != 1.0:  # an earlier stage only has to reach the basin
            prob.stop_step = STAGE_STOP_STEP
        if z is None:
            z = prob.z(x0)
            first = prob._models(z)
            if any(m is None for m, _ in first):
                err = next(e for m, e in first if m is None)
                raise BrakeMolError(f"identify: the first guess ({prob._show(z)}) does "
                                    f"not run: {err}")
        if verbose and len(fractions) > 1:
            print(f"identify: stage {j + 1} of {len(fractions)}, the data up to t = "
                  f"{max(e.data.t[-1] for e in stage):.4g}", file=sys.stderr, flush=True)
        best = _fit_stage(prob, z, multistart if j == 0 else 0, seed, nfev, optimize,
                          records, stage_label=j + 1 if len(fractions) > 1 else None,
                          profile=profile and j == 0)
        z = np.asarray(best.x, float)
        if frac != 1.0:
            for key in ("n_solves", "n_failed", "n_stopped"):
                counts[key] += getattr(prob, key)
            counts["errors"] += prob.errors
    prob.n_solves += counts["n_solves"]
    prob.n_failed += counts["n_failed"]
    prob.n_stopped += counts["n_stopped"]
    prob.errors = counts["errors"] + prob.errors
    out = _result(prob, best, records, prob.x(prob.z(x0)), options, method, wall0,
                  mesh_check)
    return out


def _experiment(sc: Scene, d: Measurements, where: str, method: str,
                options: dict) -> _Experiment:
    """One experiment's forward-run setup, checked before any run: the scene (friction
    resolved), the options (no fields, no energy quadratures, no wheel unless its
    temperature is measured), the output times, the first weights."""
    from brake_mol.solvers.registry import check_options, method_info

    d.check_scene(sc, where)
    sc = _fit_scene(sc, method)
    takes = _method_takes(method, sc)
    opts = {"fields": False}
    if "energy" in takes:
        opts["energy"] = False
    wheel = "wheel_contact_temperature" in d.names
    if sc.wheel_model != "none" and not wheel:
        opts["wheel"] = False  # no wheel temperature measured: not computed
    if not method_info(method).adaptive and "save_every" in takes:
        opts.setdefault("save_every", 1)
    opts.update(options)
    t_eval = _output_times(sc, d.t, wheel) if "t_eval" in takes else None
    check_options(method, sc, dict(opts, **({} if t_eval is None else {"t_eval": t_eval})))
    e = _Experiment(sc, d, d.names, opts, t_eval, where)
    for n in d.names:
        if n in d.sigma:
            e.sigma[n] = d.sigma[n]
            e.given.add(n)
        else:
            e.sigma[n] = np.full(len(d), _provisional(d[n]))
    return e


def _output_times(scene: Scene, t: np.ndarray, wheel: bool) -> np.ndarray:
    """The data's times; with the wheel temperature measured also :data:`WHEEL_GRID` even
    times (the lumped wheel integrates P_f piecewise linearly between the outputs)."""
    if not wheel:
        return t
    grid = np.linspace(0.0, scene.t_end, WHEEL_GRID + 1)[1:]
    return np.union1d(t, grid)


def _truncated(e: _Experiment, frac: float, p: int) -> _Experiment:
    """The experiment on the first ``frac`` of its data's time span (at least p + 2 times),
    its scene ending at the last kept time (the first stages of ``stages``)."""
    d = e.data
    keep = d.t <= d.t[0] + frac * (d.t[-1] - d.t[0]) * (1 + 1e-12)
    keep[:min(len(d), p + 2)] = True
    t = d.t[keep]
    sub = Measurements(t, sigma={n: d.sigma[n][keep] for n in d.sigma} or None,
                       source=d.source, **{n: d[n][keep] for n in d.names})
    sc = e.scene.replace(t_end=float(t[-1]))
    wheel = "wheel_contact_temperature" in d.names
    t_eval = None if e.t_eval is None else _output_times(sc, t, wheel)
    out = _Experiment(sc, sub, e.names, e.options, t_eval, e.where)
    out.given = set(e.given)
    out.sigma = {n: (d.sigma[n][keep] if n in e.given else np.full(t.size, e.sigma[n][0]))
                 for n in e.names}
    return out


