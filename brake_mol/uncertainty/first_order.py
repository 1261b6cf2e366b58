"""First-order (delta-method) propagation (issue 39): the outputs' means and spreads from
their derivatives at the inputs' means, one forward-sensitivity run instead of n samples.

For inputs θ with mean θ̄ and covariance C, and an output y(θ) with gradient g = ∂y/∂θ at
θ̄ (:func:`brake_mol.sensitivities`),

    E[y] ≈ y(θ̄),   Var[y] ≈ gᵀ C g,

exact for a linear y and normal inputs; the share of input k in the variance (independent
inputs) is g_k² C_kk / Var[y] — the first-order Sobol index of the linearised model. It is
no substitute for sampling where y bends over the inputs' spread (``curvature`` checks it
against the derivatives at θ̄ ± σ when asked) or where it jumps (a stick phase appearing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brake_mol.errors import SceneError

__all__ = ["FirstOrderPropagation", "first_order", "OUTPUT_NAMES"]

#: propagate's output names → the sensitivities' outputs
OUTPUT_NAMES = {
    "stop_time": "stop_time",
    "max:tip_temperature": "peak_tip_temperature",
    "end:wear": "wear",
}


@dataclass(frozen=True)
class FirstOrderPropagation:
    """Outputs' means and standard deviations to first order (:func:`first_order`).

    Attributes
    ----------
    names : tuple of str
        The uncertain scene fields.
    mean, std : dict
        Each output's first-order mean (its value at the inputs' means) and standard
        deviation (√(gᵀ C g)), in the scene's scaled units (as :func:`brake_mol.propagate`).
    shares : dict
        Per output, each input's share of the variance (independent inputs; a joint block's
        inputs share one entry per input of the diagonal part, the cross terms apart as
        ``"correlation"``).
    gradient : dict
        Per output, ∂y/∂θ_k at the means.
    sensitivities : Sensitivities
        The run behind it (values, derivatives and their errors).
    """

    names: tuple[str, ...]
    mean: dict[str, float]
    std: dict[str, float]
    shares: dict[str, dict[str, float]]
    gradient: dict[str, np.ndarray]
    sensitivities: Any = field(repr=False, default=None)
    meta: dict[str, Any] = field(default_factory=dict)

    def stats(self, name: str) -> dict[str, float]:
        """Mean, standard deviation and the normal 68 % and 95 % intervals of ``name``."""
        m, s = self.mean[name], self.std[name]
        return {
            "mean": m,
            "std": s,
            "68%": (m - 0.9945786 * s, m + 0.9945786 * s),
            "95%": (m - 1.959964 * s, m + 1.959964 * s),
        }

    def summary(self) -> str:
        lines = [
            f"first-order propagation: one sensitivity run ({self.meta.get('wall_time', 0.0):.2f}"
            " s), the outputs linearised at the inputs' means"
        ]
        for n, d in zip(self.names, self.meta.get("inputs", [""] * len(self.names))):
            lines.append(f"  input  {n} ~ {d}")
        for o in self.mean:
            sh = ", ".join(f"{k} {100 * v:.0f} %" for k, v in self.shares[o].items())
            lines.append(
                f"  output {o}: mean {self.mean[o]:.6g}, std {self.std[o]:.4g} (shares: {sh})"
            )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()


def first_order(scene, blocks, outputs, method: str, options: dict) -> FirstOrderPropagation:
    """The delta-method propagation of ``outputs`` over the input ``blocks``
    (:func:`brake_mol.uncertainty.inputs.check_inputs`) at the inputs' means."""
    import time

    from brake_mol.derivatives.sensitivities import sensitivities

    if method != "ida":
        raise SceneError(
            f"sampling='first-order': the sensitivities run on ida, not method {method!r}"
        )
    bad = [o for o in outputs if o not in OUTPUT_NAMES]
    if bad:
        raise SceneError(
            f"sampling='first-order': output {bad[0]!r} has no derivative here; it takes "
            f"{', '.join(OUTPUT_NAMES)} (sample the others: sampling='sobol')"
        )
    extra = sorted(set(options) - {"rtol"})
    if extra:
        raise SceneError(
            f"sampling='first-order': option {extra[0]!r} does not apply (it takes rtol)"
        )
    names, means, blocks_cov = [], [], []
    for b in blocks:
        if b.dist is not None:
            m, s = float(b.dist.mean()), float(b.dist.std())
            if not (math.isfinite(m) and math.isfinite(s)):
                raise SceneError(f"inputs: {b.names[0]} has no finite mean and spread")
            names.append(b.names[0])
            means.append([m])
            blocks_cov.append(np.array([[s * s]]))
        else:
            names += list(b.names)
            means.append(list(b.mean))
            blocks_cov.append(b.chol @ b.chol.T)
    k = len(names)
    C = np.zeros((k, k))
    i = 0
    for c in blocks_cov:
        j = i + c.shape[0]
        C[i:j, i:j] = c
        i = j
    theta = np.concatenate([np.asarray(m, float) for m in means])
    at = scene.replace(**dict(zip(names, theta.tolist())))
    t0 = time.perf_counter()
    wanted = tuple(OUTPUT_NAMES[o] for o in outputs)
    s = sensitivities(
        at, wanted, tuple(names), rtol=float(options.get("rtol", 1e-7)), scaled_fields=True
    )
    mean, std, shares, grad = {}, {}, {}, {}
    for o in outputs:
        so = OUTPUT_NAMES[o]
        # the scene's scaled units, as a sampled propagation reports (on a physical scene
        # the derivatives are per scaled field too: the inputs are scene fields)
        g = np.array([s.derivative(so, n) for n in names])
        y = s.values[so]
        if s.output_units[so] != "scaled":
            from brake_mol.derivatives.run import OUTPUTS
            from brake_mol.solution.units import units_of

            u = units_of(s.scene)
            q = OUTPUTS[so][1]
            a = float(u.convert(q, 1.0)) - float(u.convert(q, 0.0))
            y, g = float(u.to_scaled(q, y)), g / a
        var = float(g @ C @ g)
        mean[o], std[o], grad[o] = float(y), math.sqrt(max(var, 0.0)), g
        diag = g * g * np.diag(C)
        sh = {n: (float(d / var) if var > 0 else 0.0) for n, d in zip(names, diag)}
        cross = var - float(diag.sum())
        if abs(cross) > 1e-12 * max(var, 1e-300):
            sh["correlation"] = float(cross / var)
        shares[o] = sh
    meta = {
        "sampling": "first-order",
        "inputs": [b.describe() for b in blocks for _ in b.names],
        "wall_time": time.perf_counter() - t0,
        "model": s.model,
    }
    return FirstOrderPropagation(tuple(names), mean, std, shares, grad, s, meta)
