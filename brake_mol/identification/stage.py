"""One fit of :func:`~brake_mol.identification.fit.identify` (its stages, without the rescue):
the experiments set up and checked before any run, the fit on growing horizons, the result."""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import numpy as np

from brake_mol.errors import BrakeMolError, SceneError
from brake_mol.identification.assemble import _result
from brake_mol.identification.inputs import _experiments, fit_bounds
from brake_mol.identification.measurements import Measurements
from brake_mol.identification.result import IdentificationResult
from brake_mol.identification.runs import (
    DEFAULT_RTOL,
    STAGE_STOP_STEP,
    WHEEL_GRID,
    _Experiment,
    _fit_scene,
    _method_takes,
    _Problem,
)
from brake_mol.identification.search import _fit_stage
from brake_mol.scene.fields import show
from brake_mol.scene.scene import Scene


def _provisional(values: np.ndarray) -> float:
    """A first weight for a series without σ (its spread; re-estimated at the optimum)."""
    s = float(np.std(values))
    if s > 0:
        return s
    return max(float(np.max(np.abs(values))), 1e-300) or 1.0


def _identify(
    scene_or_experiments: Any,
    data: Measurements | None,
    fit: Any,
    *,
    method: str,
    workers: int,
    multistart: int,
    diff_step: float | None,
    seed: int,
    max_nfev: int | None,
    speculative: bool | None,
    verbose: bool,
    optimize: bool,
    stages: int,
    mesh_check: bool,
    options: dict,
    executor: Any = None,
    check_only: bool = False,
    profile: bool = False,
    jacobian: str = "differences",
) -> IdentificationResult | list:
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
                    raise SceneError(
                        f"fit: experiment {k}: {name} bounds ({lo:g}, {hi:g}): {exc}"
                    ) from None
    from brake_mol.parallel.executor import check_workers

    workers = check_workers(workers)
    if (
        isinstance(multistart, bool)
        or not isinstance(multistart, (int, np.integer))
        or multistart < 0
    ):
        raise SceneError(f"multistart = {show(multistart)}: must be an integer >= 0")
    if "t_eval" in options:
        raise SceneError("t_eval: identify compares the runs at the data's times; drop it")
    if diff_step is not None and not (isinstance(diff_step, (int, float)) and 0 < diff_step < 0.1):
        raise SceneError(f"diff_step = {show(diff_step)}: must be a number in (0, 0.1)")
    if info.adaptive:
        if "rtol" in options:
            from brake_mol.solvers.options import check_value

            options["rtol"] = check_value("rtol", options["rtol"], pairs[0][0])
        else:
            options["rtol"] = (
                DEFAULT_RTOL if diff_step is None else float(min(max(diff_step**2, 1e-13), 1e-2))
            )
        step = math.sqrt(options["rtol"]) if diff_step is None else float(diff_step)
    else:
        step = 1e-6 if diff_step is None else float(diff_step)

    exps = [
        _experiment(
            sc,
            d,
            f"experiment {k + 1} ({d.source})" if len(pairs) > 1 else d.source,
            method,
            options,
        )
        for k, (sc, d) in enumerate(pairs)
    ]
    if jacobian not in ("differences", "sensitivities"):
        raise SceneError(f"jacobian = {show(jacobian)}: must be 'differences' or 'sensitivities'")
    if jacobian == "sensitivities":
        _check_sensitive(exps, method)
    x0 = np.array([float(getattr(pairs[0][0], n)) for n in bounds])
    p = len(bounds)
    nfev = max_nfev or 30 * (p + 1)
    if sum(e.data.n_values for e in exps) <= p:
        raise SceneError(
            f"identify: {sum(e.data.n_values for e in exps)} measured values for "
            f"{p} parameters; need more values than parameters"
        )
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
    current: dict = {}  # the stage's problem while it runs: what a Ctrl-C keeps the best of
    try:
        return _stages(
            exps, fractions, bounds, method, step, pool, spec, verbose, p, x0, multistart, seed,
            nfev, optimize, records, counts, profile, options, wall0, mesh_check, current,
            jacobian,
        )  # fmt: skip
    except KeyboardInterrupt:
        raise _cut(current.get("prob"), records, x0, options, method, wall0) from None


def _cut(prob, records, x0, options, method, wall0):
    """The Interrupted of a fit cut by Ctrl-C: the best point its forward runs reached (from
    their cache, no more runs), without error bars."""
    from types import SimpleNamespace

    from brake_mol.errors import Interrupted

    best, cost = None, math.inf
    for key in list(prob.cache) if prob is not None else []:
        if any(m is None for m, _ in prob.cache[key]):
            continue
        z = np.frombuffer(key, dtype=float).copy()
        c = prob.cost(z)
        if c < cost:
            best, cost = z, c
    if best is None:
        return Interrupted(
            "identify interrupted (Ctrl-C) before its first forward run ended: nothing to keep"
        )
    msg = (
        f"identify interrupted (Ctrl-C) after {prob.n_solves} forward runs: the best point so "
        f"far ({prob._show(best)}, cost {cost:.6g}) without error bars; exc.fit holds it"
    )
    res = _result(
        prob,
        SimpleNamespace(x=best, message=msg, success=False),
        records,
        prob.x(prob.z(x0)),
        options,
        method,
        wall0,
        interrupted=msg,
    )
    return Interrupted(msg, partial=res)


def _stages(
    exps, fractions, bounds, method, step, pool, spec, verbose, p, x0, multistart, seed,
    nfev, optimize, records, counts, profile, options, wall0, mesh_check, current,
    jacobian="differences",
):  # fmt: skip
    """The fit on growing horizons (the stages), then its result."""
    z = None
    for j, frac in enumerate(fractions):
        stage = exps if frac == 1.0 else [_truncated(e, frac, p) for e in exps]
        prob = _Problem(stage, bounds, method, step, pool.workers, spec, verbose, pool,
                        jacobian=jacobian)  # fmt: skip
        current["prob"] = prob
        if frac != 1.0:  # an earlier stage only has to reach the basin
            prob.stop_step = STAGE_STOP_STEP
        if z is None:
            z = prob.z(x0)
            first = prob._models(z)
            if any(m is None for m, _ in first):
                err = next(e for m, e in first if m is None)
                raise BrakeMolError(
                    f"identify: the first guess ({prob._show(z)}) does not run: {err}"
                )
        if verbose and len(fractions) > 1:
            print(
                f"identify: stage {j + 1} of {len(fractions)}, the data up to t = "
                f"{max(e.data.t[-1] for e in stage):.4g}",
                file=sys.stderr,
                flush=True,
            )
        best = _fit_stage(
            prob,
            z,
            multistart if j == 0 else 0,
            seed,
            nfev,
            optimize,
            records,
            stage_label=j + 1 if len(fractions) > 1 else None,
            profile=profile and j == 0,
        )
        z = np.asarray(best.x, float)
        if frac != 1.0:
            for key in ("n_solves", "n_failed", "n_stopped"):
                counts[key] += getattr(prob, key)
            counts["errors"] += prob.errors
    prob.n_solves += counts["n_solves"]
    prob.n_failed += counts["n_failed"]
    prob.n_stopped += counts["n_stopped"]
    prob.errors = counts["errors"] + prob.errors
    out = _result(prob, best, records, prob.x(prob.z(x0)), options, method, wall0, mesh_check)
    return out


def _check_sensitive(exps, method: str) -> None:
    """``jacobian="sensitivities"``: every experiment's model has them (one line if not)."""
    from brake_mol.derivatives.series import _model_of
    from brake_mol.solution.schema import COLUMNS

    if method != "ida":
        raise SceneError(
            f"jacobian='sensitivities': the forward sensitivities run on ida, not {method!r}"
        )
    columns = {c.name for c in COLUMNS}
    for e in exps:
        bad = [n for n in e.names if n not in columns]
        if bad:
            raise SceneError(
                f"jacobian='sensitivities': {e.where}: {bad[0]} is not differentiated "
                "(the wheel temperature is not in the mechanics' state); use "
                "jacobian='differences'"
            )
        _model_of(e.scene, e.names)


def _experiment(sc: Scene, d: Measurements, where: str, method: str, options: dict) -> _Experiment:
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
    keep[: min(len(d), p + 2)] = True
    t = d.t[keep]
    sub = Measurements(
        t,
        sigma={n: d.sigma[n][keep] for n in d.sigma} or None,
        source=d.source,
        **{n: d[n][keep] for n in d.names},
    )
    sc = e.scene.replace(t_end=float(t[-1]))
    wheel = "wheel_contact_temperature" in d.names
    t_eval = None if e.t_eval is None else _output_times(sc, t, wheel)
    out = _Experiment(sc, sub, e.names, e.options, t_eval, e.where)
    out.given = set(e.given)
    out.sigma = {
        n: (d.sigma[n][keep] if n in e.given else np.full(t.size, e.sigma[n][0])) for n in e.names
    }
    return out
