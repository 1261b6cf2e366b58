"""The searches of a fit over its problem (:class:`.runs._Problem`): a least-squares stage
with multistart from screened Latin-hypercube points, the coordinate grid search of the rescue,
the solve itself (stopped by the problem's convergence test), and the checks after it (σ from
the residuals, the Jacobian against a coarser step)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brake_mol.errors import BrakeMolError
from brake_mol.identification.runs import _LSQ, NOISE_TOL, _Converged, _Problem


def _fit_stage(
    prob: _Problem,
    z0: np.ndarray,
    multistart: int,
    seed: int,
    nfev: int,
    optimize: bool,
    records: list,
    stage_label: int | None = None,
    profile: bool = False,
):
    """The fit on one problem: from z0 and ``multistart`` Latin-hypercube points (the best
    kept), then the weights of the series without σ re-estimated at the optimum and the
    fit re-run until they settle (with several series). Appends a record per start."""
    if profile and optimize:
        z0 = _profiled(prob, np.asarray(z0, float))
    starts = [z0]
    if multistart and optimize:
        starts += _screened_starts(prob, multistart, seed)
    best = None
    if not optimize:  # the information at the first guess: no fit
        best = _AtStart(z0, 0.5 * float(np.sum(prob._weighted(z0)[0] ** 2)))
    for j, z in enumerate(starts if optimize else []):
        try:
            res = _solve(prob, np.asarray(z, float), nfev)
        except BrakeMolError as exc:
            if j == 0:
                raise
            records.append(
                {
                    "start": prob.params(z),
                    "end": None,
                    "cost": math.inf,
                    "nfev": 0,
                    "status": -1,
                    "error": str(exc),
                    "stage": stage_label,
                }
            )
            continue
        records.append(
            {
                "start": prob.params(z),
                "end": prob.params(res.x),
                "cost": float(res.cost),
                "nfev": int(res.nfev),
                "status": int(res.status),
                "stage": stage_label,
            }
        )
        if best is None or res.cost < best.cost:
            best = res
    # σ not given: estimated from the residuals; with several series the weights are
    # re-estimated and the fit re-run from the optimum until they settle
    exps = prob.exps
    estimated = [n for e in exps for n in e.names if n not in e.given]
    for _ in range(4 if estimated else 0):
        change = _estimate_sigma(prob, best.x)
        if len(estimated) + sum(len(e.given) for e in exps) <= 1 or change < 0.05 or not optimize:
            break
        best = _solve(prob, best.x, nfev)
    return best


#: Latin-hypercube points screened per extra start (:func:`_screened_starts`).
SCREEN_PER_START = 8


def _screened_starts(prob: _Problem, k: int, seed: int) -> list[np.ndarray]:
    """The ``k`` best of ``SCREEN_PER_START·k`` Latin-hypercube points by their weighted
    cost on this stage's data (one forward run each, in the pool when there is one).

    A fit's basin is decided by the whole record, so the starts are chosen by it: the cost
    of a stick–slip record is piecewise smooth in the contact parameters (a stick phase that
    ends sooner or later moves whole stretches of the friction force), and a local fit from
    an unscreened point lands in whichever piece it starts in. Failed runs rank last."""
    from scipy.stats import qmc

    cand = qmc.LatinHypercube(d=len(prob.names), seed=seed).random(SCREEN_PER_START * k)
    prob.prefetch(cand)
    costs = [prob.cost(z) for z in cand]
    order = np.argsort(costs, kind="stable")
    return [cand[i] for i in order[:k]]


#: Points of each parameter's grid in :func:`_profiled`.
PROFILE_POINTS = 48


def _profiled(prob: _Problem, z0: np.ndarray, sweeps: int = 2) -> np.ndarray:
    """A start found by coordinate grid search on this stage's data: each parameter in turn
    over :data:`PROFILE_POINTS` values across its bounds (geometric where the bounds span
    more than a decade of positive values), the others held, the best point kept; at most
    ``sweeps`` passes. One batch of forward runs per parameter, in the pool when there is
    one.

    The basin of a stick–slip record can be narrow: in the pin-on-disc test a 5 % error in
    λ1 moves the end of a stick phase and multiplies the cost by 200, so scattered starts
    in two or more dimensions rarely land in it, while a grid along one axis does."""
    z = np.asarray(z0, float).copy()
    best = prob.cost(z)
    u = np.linspace(0.0, 1.0, PROFILE_POINTS)
    for _ in range(sweeps):
        moved = False
        for i in range(len(prob.names)):
            lo, hi = prob.lo[i], prob.hi[i]
            axis = (lo * (hi / lo) ** u - lo) / (hi - lo) if lo > 0 and hi > 10 * lo else u
            cands = []
            for a in axis:
                zz = z.copy()
                zz[i] = min(max(a, 0.0), 1.0)
                cands.append(zz)
            prob.prefetch(cands)
            costs = [prob.cost(c) for c in cands]
            k = int(np.argmin(costs))
            if costs[k] < best:
                z, best, moved = cands[k], costs[k], True
        if not moved:
            break
    return z


def _solve(prob: _Problem, z0: np.ndarray, nfev: int):
    """One least_squares run from z0 (trf, bounds [0, 1]); a stop by :meth:`_Problem.converged`
    counts as success."""
    from scipy.optimize import OptimizeResult, least_squares

    prob.jac_calls = 0
    n0 = prob.residual_calls
    try:
        res = least_squares(
            prob.residual,
            z0,
            jac=prob.jacobian_or_stop,
            bounds=(0.0, 1.0),
            method="trf",
            x_scale=1.0,
            max_nfev=nfev,
            **_LSQ,
        )
    except _Converged as stop:
        z = np.asarray(stop.z, float)
        r, _ = prob._weighted(z)
        res = OptimizeResult(
            x=z,
            cost=0.5 * float(r @ r),
            fun=r,
            jac=prob.jacobian(z),
            nfev=prob.residual_calls - n0,
            njev=prob.jac_calls,
            status=1,
            success=True,
            message=f"the Gauss-Newton step left is below {prob.stop_step:g} standard errors",
        )
    return res


@dataclass
class _AtStart:
    """What least_squares would return, for ``optimize=False``."""

    x: np.ndarray
    cost: float
    success: bool = True
    message: str = "not optimised (optimize=False): the information at the first guess"


def _estimate_sigma(prob: _Problem, z: np.ndarray) -> float:
    """σ of each series without a given one, from its residuals at ``z``; the largest
    relative change of a weight."""
    models = prob.models_at(z)
    p, N = len(prob.names), prob.n
    change = 0.0
    for e, m in zip(prob.exps, models):
        for n in e.names:
            if n in e.given or m is None:
                continue
            r = m[n] - e.data[n]
            k = r.size
            dof = max(k * (1.0 - p / N), 1.0)
            s = math.sqrt(float(r @ r) / dof)
            s = max(s, 1e-14 * (float(np.max(np.abs(e.data[n]))) or 1.0))
            old = float(e.sigma[n][0])
            change = max(change, abs(s - old) / old)
            e.sigma[n] = np.full(k, s)
    return change


def _check_jacobian(prob: _Problem, J1: np.ndarray, J10: np.ndarray):
    """The Jacobian the covariance uses: J1 (step h) with what is not a derivative removed.

    Per series of each experiment and per parameter, the quotients at steps h and 10h are
    compared value by value (relative difference above :data:`NOISE_TOL`: disagree). A
    series where fewer than half agree is noise there — the parameter's effect on it is
    below the forward runs' accuracy, and J1 is their noise (~rtol/h, which (JᵀJ)⁻¹ would
    read as information): its entries are dropped. Where most agree, the disagreeing
    entries are jumps crossed by the step (the friction force at a stick onset), huge and
    meaningless: dropped too. Returns (J, agree fraction per parameter, dropped entries
    per parameter counted in the kept series)."""
    J = J1.copy()
    big = np.maximum(np.abs(J1), np.abs(J10))
    with np.errstate(invalid="ignore", divide="ignore"):
        bad = (np.abs(J1 - J10) > NOISE_TOL * big) & (big > 0)
    p = J.shape[1]
    agree_n, total_n, dropped = np.zeros(p), np.zeros(p), np.zeros(p, dtype=int)
    start = 0
    for e in prob.exps:
        for _n in e.names:
            rows = slice(start, start + len(e.data))
            start += len(e.data)
            for i in range(p):
                live = big[rows, i] > 0
                k = int(np.sum(live))
                if not k:
                    continue
                nbad = int(np.sum(bad[rows, i]))
                agree_n[i] += k - nbad
                total_n[i] += k
                if nbad > 0.5 * k:
                    J[rows, i] = 0.0
                else:
                    J[rows, i] = np.where(bad[rows, i], 0.0, J[rows, i])
                    dropped[i] += nbad
    agree = np.where(total_n > 0, agree_n / np.maximum(total_n, 1), 1.0)
    return J, agree, dropped
