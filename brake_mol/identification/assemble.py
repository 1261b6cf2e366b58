"""An :class:`~brake_mol.identification.result.IdentificationResult` from a fit's optimum: the
error bars from the Jacobian (noise and mesh), identifiability, the residuals' check."""

from __future__ import annotations

import math
import time

import numpy as np

from brake_mol.errors import code_of
from brake_mol.identification.result import IdentificationResult
from brake_mol.identification.runs import ACF_TOL, CHECK_FACTOR, MESH_FACTOR, SINGULAR_TOL, _Problem
from brake_mol.identification.search import _check_jacobian


def _mesh_shift(prob: _Problem, z: np.ndarray, U, S, V, keep, typ) -> np.ndarray:
    """The discretisation part of the error: the model on twice the elements at the
    optimum; the first-order move of the optimum it implies, δ = −J⁺ (m_2n − m_n)/σ (the
    same pseudo-inverse as the covariance), times :data:`MESH_FACTOR` (the move to the
    converged mesh for second-order convergence in the element size). NaN where the runs
    on the finer mesh fail or the mesh cannot be doubled."""
    p = len(prob.names)
    params = prob.params(z)
    items = []
    for k, e in enumerate(prob.exps):
        if "n_elements" in params or 2 * e.scene.n_elements > 1_000_000:
            return np.full(p, np.nan)
        items.append((k, dict(params, n_elements=2 * e.scene.n_elements)))
    fine = prob.run_many(items)
    if any(r[0] is None for r in fine):
        return np.full(p, np.nan)
    coarse = prob.models_at(z)
    dm = np.concatenate(
        [
            (fine[k][0][n] - coarse[k][n]) / e.sigma[n]
            for k, e in enumerate(prob.exps)
            for n in e.names
        ]
    )
    if not np.any(keep):
        return np.full(p, np.nan)
    shift_rel = -(V[:, keep] / S[keep]) @ (U[:, keep].T @ dm)
    return MESH_FACTOR * np.abs(shift_rel * typ)


def _result(
    prob: _Problem,
    best,
    records: list,
    x0: np.ndarray,
    options: dict,
    method: str,
    wall0: float,
    mesh_check: bool = True,
    interrupted: str | None = None,
) -> IdentificationResult:
    """The fit's result at ``best.x``. ``interrupted``: the message of a fit cut by Ctrl-C;
    the result is then the best point so far without error bars (no more forward runs:
    stderr, intervals and correlations NaN, nothing reported identifiable)."""
    from scipy import stats

    z = np.asarray(best.x, float)
    x = prob.x(z)
    names, p, N = prob.names, len(prob.names), prob.n
    r, _ = prob._weighted(z)
    if interrupted is not None:
        return _interrupted_result(prob, z, x, r, records, x0, options, method, wall0, interrupted)
    Jz = prob.jacobian(z)
    # the difference quotients checked against a 10x larger step (see _check_jacobian)
    W = np.concatenate([e.w() for e in prob.exps])
    Jz10 = prob.model_jacobian(z, CHECK_FACTOR) / W[:, None]
    Jz, agree, dropped = _check_jacobian(prob, Jz, Jz10)
    noisy = ~np.any(Jz != 0.0, axis=0) & np.any(prob.model_jacobian(z) != 0.0, axis=0)
    Jx = Jz / prob.width[None, :]
    typ = np.maximum(np.abs(x), 1e-300)
    U, S, Vt = np.linalg.svd(Jx * typ[None, :], full_matrices=False)
    smax = float(S[0]) if S.size and S[0] > 0 else 0.0
    rel = S / smax if smax > 0 else np.zeros_like(S)
    null = rel < SINGULAR_TOL
    keep = ~null
    # cov of the relative parameters x/typ through the kept directions (pseudo-inverse)
    V = Vt.T
    cov_rel = (V[:, keep] / S[keep] ** 2) @ V[:, keep].T if np.any(keep) else np.zeros((p, p))
    cov = cov_rel * np.outer(typ, typ)
    weight_null = (V[:, null] ** 2).sum(axis=1) if np.any(null) else np.zeros(p)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    se[(weight_null > 1e-2) | noisy] = math.inf
    dof = max(N - p, 1)
    q = float(stats.t.ppf(0.975, dof))
    mesh = _mesh_shift(prob, z, U, S, V, keep, typ) if mesh_check else np.full(p, np.nan)
    total = np.sqrt(se**2 + np.where(np.isfinite(mesh), mesh, 0.0) ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    corr[~np.isfinite(corr)] = np.nan
    inf = ~np.isfinite(se)
    corr[inf, :] = np.nan
    corr[:, inf] = np.nan
    np.fill_diagonal(corr, [1.0 if math.isfinite(s) else np.nan for s in se])
    values = {n: float(v) for n, v in zip(names, x)}
    stderr = {n: float(s) for n, s in zip(names, se)}
    why = {}
    for i, n in enumerate(names):
        if noisy[i]:
            why[n] = (
                f"its effect on the data is below the forward runs' accuracy: the "
                f"difference quotients at steps h and {CHECK_FACTOR:g}h agree on "
                f"{100 * agree[i]:.0f} % of the values; tighten rtol to resolve it"
            )
        elif not math.isfinite(se[i]):
            why[n] = "the data do not determine it (near-singular information)"
        elif se[i] > abs(x[i]):
            why[n] = "error bar larger than |value|"
        elif total[i] > abs(x[i]):
            why[n] = "error bar (noise and mesh) larger than |value|"
        else:
            why[n] = ""
    msg = str(best.message)
    if prob.n_failed:
        msg += f"; {prob.n_failed} forward run(s) failed (first: {prob.errors[0][:120]})"
    return IdentificationResult(
        **_at_point(prob, z, values, r, records, x0, options, method, wall0),
        stderr=stderr,
        interval={n: (values[n] - q * stderr[n], values[n] + q * stderr[n]) for n in names},
        mesh_error={n: float(m) for n, m in zip(names, mesh)},
        total_error={n: float(t) for n, t in zip(names, total)},
        interval_total={
            n: (values[n] - q * float(t), values[n] + q * float(t)) for n, t in zip(names, total)
        },
        correlation=corr,
        covariance=cov,
        identifiable={n: not why[n] for n in names},
        why=why,
        singular_values=rel,
        success=bool(best.success),
        message=msg,
        dof=dof,
        jacobian=Jx,
        jacobian_check={n: float(a) for n, a in zip(names, agree)},
        nonsmooth={n: int(d) for n, d in zip(names, dropped)},
    )


def _at_point(prob: _Problem, z, values, r, records, x0, options, method, wall0) -> dict:
    """The fields of a fit's result that the point and the problem decide, whatever the
    error analysis: per experiment at z (cached runs) the fitted series, residuals, σ,
    whether σ was estimated, the scene, the residuals' lag-1 autocorrelations and whether
    all are noise-like; the bounds, the counters, the first guess."""
    names = prob.names
    fitted, resid, sig, est, scenes = [], [], [], [], []
    models = prob.models_at(z)
    for e, m in zip(prob.exps, models):
        fitted.append({n: m[n] for n in e.names})
        resid.append({n: e.data[n] - m[n] for n in e.names})
        sig.append(
            {
                n: (
                    float(e.sigma[n][0])
                    if np.all(e.sigma[n] == e.sigma[n][0])
                    else e.sigma[n].copy()
                )
                for n in e.names
            }
        )
        est.append({n: n not in e.given for n in e.names})
        scenes.append(e.scene.replace(**values))
    acf = []
    for e, res_e in zip(prob.exps, resid):
        row = {}
        for n in e.names:
            u = res_e[n] / e.sigma[n]
            u = u - u.mean()
            den = float(u @ u)
            row[n] = float(u[1:] @ u[:-1]) / den if den > 0 else 0.0
        acf.append(row)
    pick = (lambda v: v[0]) if len(prob.exps) == 1 else (lambda v: v)
    return dict(
        names=names,
        values=values,
        at_bound={n: bool(z[i] <= 1e-6 or z[i] >= 1 - 1e-6) for i, n in enumerate(names)},
        bounds={n: (float(a), float(b)) for n, a, b in zip(names, prob.lo, prob.hi)},
        scene=pick(scenes),
        cost=0.5 * float(r @ r),
        residuals=pick(resid),
        fitted=pick(fitted),
        sigma=pick(sig),
        sigma_estimated=pick(est),
        data=pick([e.data for e in prob.exps]),
        n_solves=prob.n_solves,
        n_failed=prob.n_failed,
        n_stopped_early=prob.n_stopped,
        failures=[(code_of(e), e) for e in prob.errors],
        wall_time=time.perf_counter() - wall0,
        starts=records,
        first_guess={n: float(v) for n, v in zip(names, x0)},
        method=method,
        options=dict(options),
        residual_autocorrelation=pick(acf),
        noise_like=all(v <= ACF_TOL for row in acf for v in row.values()),
    )


def _interrupted_result(prob, z, x, r, records, x0, options, method, wall0, message):
    """The best point of a fit cut by Ctrl-C, without error bars (see :func:`_result`)."""
    names, p = prob.names, len(prob.names)
    values = {n: float(v) for n, v in zip(names, x)}
    nan = {n: math.nan for n in names}
    nan2 = {n: (math.nan, math.nan) for n in names}
    return IdentificationResult(
        **_at_point(prob, z, values, r, records, x0, options, method, wall0),
        stderr=dict(nan),
        interval=dict(nan2),
        mesh_error=dict(nan),
        total_error=dict(nan),
        interval_total=dict(nan2),
        correlation=np.full((p, p), np.nan),
        covariance=np.full((p, p), np.nan),
        identifiable={n: False for n in names},
        why={n: "not computed: the fit was interrupted (Ctrl-C)" for n in names},
        singular_values=np.full(p, np.nan),
        success=False,
        message=message,
        dof=max(prob.n - p, 1),
    )
