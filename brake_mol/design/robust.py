"""Robust design (issue 27, with issue 26): the parameter points each candidate runs at.

``robust = {"fit": fit, "quantile": 0.9, "n": 16, "seed": 0}`` draws ``n`` points of the
fitted parameters from N(θ̂, C) (:func:`brake_mol.uncertainty.forecast.fit_distribution`:
the noise's covariance and the mesh part); ``{"inputs": {field: distribution}, ...}`` from
the given distributions (:func:`brake_mol.propagate`'s). The same points serve every
candidate (common random numbers: two designs differ by the design, not by the draw), and an
output of a candidate is its quantile over them (:mod:`brake_mol.design.evaluate`).
"""

from __future__ import annotations

import math

import numpy as np

from brake_mol.errors import SceneError

__all__ = ["robust_points"]

_KEYS = {"fit", "inputs", "quantile", "n", "seed", "sampling"}


def robust_points(problem, robust: dict | None, who: str):
    """``(names, points, q, sides)`` for the evaluation, or None; SceneError in one line."""
    if robust is None:
        return None
    from scipy import stats

    from brake_mol.uncertainty.inputs import check_inputs, sample_points

    if not isinstance(robust, dict) or set(robust) - _KEYS:
        extra = sorted(set(robust) - _KEYS) if isinstance(robust, dict) else robust
        raise SceneError(f"{who}: robust: unknown {extra!r}; keys are {sorted(_KEYS)}")
    if ("fit" in robust) == ("inputs" in robust):
        raise SceneError(f"{who}: robust: give one of 'fit' (a bm.identify result) or 'inputs'")
    q = robust.get("quantile", 0.9)
    if isinstance(q, bool) or not isinstance(q, (int, float)) or not 0.5 <= q < 1:
        raise SceneError(f"{who}: robust: quantile = {q!r}: must be in [0.5, 1)")
    n = robust.get("n", 16)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 4:
        raise SceneError(f"{who}: robust: n = {n!r}: must be an integer >= 4")
    seed = robust.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SceneError(f"{who}: robust: seed = {seed!r}: must be an integer >= 0")
    if "fit" in robust:
        from brake_mol.uncertainty.forecast import fit_distribution

        names, theta, C = fit_distribution(robust["fit"], f"{who}: robust")
        key = tuple(names) if len(names) > 1 else names[0]
        dist = (
            stats.multivariate_normal(theta, C)
            if len(names) > 1
            else stats.norm(theta[0], math.sqrt(C[0, 0]))
        )
        inputs = {key: dist}
    else:
        inputs = robust["inputs"]
    blocks = check_inputs(problem.scene, inputs)
    names = tuple(nm for b in blocks for nm in b.names)
    clash = set(names) & set(problem.names)
    if clash:
        raise SceneError(
            f"{who}: robust: {', '.join(sorted(clash))} is both designed (vary) and uncertain"
        )
    pts = sample_points(blocks, int(n), robust.get("sampling", "sobol"), int(seed))
    sides = []
    ops = {c[0]: c[1] for c in problem.constraints}
    for o in problem.outputs:
        sides.append("low" if ops.get(o) == ">=" else "high")
    return names, pts, float(q), tuple(sides)
