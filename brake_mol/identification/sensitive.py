"""The forward runs of a fit with ``jacobian="sensitivities"`` (:class:`.runs._Problem`):
one forward-sensitivity run per experiment gives the residuals and the exact Jacobian
(:func:`brake_mol.derivatives.series.series_sensitivities`)."""

from __future__ import annotations

import time

import numpy as np

__all__ = ["sensitive_models"]


def sensitive_models(prob, z: np.ndarray, factors: tuple[float, ...]) -> None:
    """One forward-sensitivity run per experiment at z: the models into ``prob``'s cache, the
    Jacobian d(model)/dz into its Jacobian cache under every step factor of ``factors`` (it is exact)."""
    from brake_mol.derivatives.series import series_sensitivities
    from brake_mol.errors import tagged_failure

    p = prob.params(z)
    models, blocks = [], []
    for e in prob.exps:
        t0 = time.perf_counter()
        try:
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                vals, J, stopped = series_sensitivities(
                    e.scene.replace(**p), e.names, prob.names, e.data.t,
                    rtol=float(e.options.get("rtol", 1e-8)),
                )  # fmt: skip
            models.append(({n: vals[n] for n in e.names}, ""))
            blocks.append(np.concatenate([J[n] for n in e.names]) * prob.width[None, :])
            prob.n_stopped += bool(stopped)
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # noqa: BLE001 - a failed run is a result of the fit
            models.append((None, " ".join(tagged_failure(exc).split())))
            prob.n_failed += 1
            if len(prob.errors) < 20:
                prob.errors.append(models[-1][1])
        prob.n_solves += 1
        prob.run_time += time.perf_counter() - t0
    key = z.tobytes()
    prob.cache[key] = models
    if len(blocks) == len(prob.exps):
        J = np.vstack(blocks)
        for factor in factors:
            prob.jcache[key + repr(float(factor)).encode()] = J
