"""Forecasts from a fit (issue 26): ``fit.predict(scene, outputs)`` carries the fitted
parameters' uncertainty (the noise's covariance and the mesh part) into an output at a new
operating point, with the output's own numerical error.

* ``how="linear"``: y(θ̂) ± sqrt(gᵀ C g + e_num²), g by central differences at ±σ_i; checked
  at ±r σ_i along each parameter, r = sqrt(χ²₀.₉₉(k)) (2.58 for one parameter, 3.03 for
  two: the region holding 99 % of the parameters' mass, beyond the 95 % one): where the
  one-sided slopes disagree (a derivative that changes sign, a curvature the interval feels)
  or a step is far larger than the slope predicts (a jump of T* inside the region), the
  linearisation is flagged not valid.
* ``how="sample"``: :func:`brake_mol.propagate` of the joint normal N(θ̂, C) (C = covariance
  + diag(mesh_error²)); the intervals are the sample's quantiles widened by e_num, and a
  bimodal sample (a gap in it) is flagged. Where the linear check failed (a jump or a turn
  of the output inside the parameters' region), each interval is also stretched to hold the
  image of the parameters' region of the same probability (the samples with (θ − θ̂)ᵀ C⁻¹
  (θ − θ̂) ≤ χ²_p(k)): an output that is not monotone in θ can put the sampled values of
  central parameters into a tail, where equal-tailed quantiles would cut them off (a T*
  near the top of a sawtooth before a jump); the image holds y(θ_true) whenever the region
  holds θ_true. ``quantile_95`` keeps the quantiles' own 95 % interval.
* ``how="auto"`` (default): linear, and the sample where the linear check fails.

e_num is the output's tolerance error (:func:`brake_mol.tolerance_error` for T*; the same
companion run at rtol/10 for the other outputs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brake_mol.errors import SceneError

__all__ = ["forecast", "Forecast", "fit_distribution", "mahalanobis2"]

Z68, Z95 = 1.0, 1.959963984540054
#: Linear check: the one-sided slopes at ±r σ may differ by this fraction of the larger.
SLOPE_TOL = 0.5


@dataclass
class Forecast:
    """Forecast outputs at operating points, with their uncertainty.

    Attributes
    ----------
    rows : list of dict
        One per (scene, output): ``scene`` (index), ``output``, ``value`` (at the fitted
        parameters), ``how`` (linear or sample), ``parameter_std`` (the parameters' part),
        ``numerical_error``, ``68%`` and ``95%`` (intervals), ``linear_valid`` and ``why``
        (the linear check), ``bimodal`` (sampled).
    samples : dict
        (scene index, output) -> the sampled values, where sampled.
    meta : dict
        ``names``, ``theta`` and ``covariance`` (the parameters' normal), ``how``, and
        ``inputs``: scene index -> the sampled parameter points (rows, in ``names`` order).
    """

    rows: list[dict]
    samples: dict = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def row(self, output: str = "stop_time", scene: int = 0) -> dict:
        return next(r for r in self.rows if r["output"] == output and r["scene"] == scene)

    def summary(self) -> str:
        lines = [f"forecast from a fit of {', '.join(self.meta.get('names', []))}:"]
        for r in self.rows:
            lo68, hi68 = r["68%"]
            lo95, hi95 = r["95%"]
            flag = "" if r["linear_valid"] else f"  [linearisation not valid: {r['why']}]"
            lines.append(
                f"  scene {r['scene']} {r['output']}: {r['value']:.5g} ({r['how']}), 68 % "
                f"[{lo68:.5g}, {hi68:.5g}], 95 % [{lo95:.5g}, {hi95:.5g}]; parameters ±"
                f"{r['parameter_std']:.2g}, numerical ±{r['numerical_error']:.2g}{flag}"
                + ("  [bimodal sample]" if r.get("bimodal") else "")
            )
        return "\n".join(lines)

    def plot(self, path=None, output: str = "stop_time"):
        """The forecast intervals per scene (and the samples' histograms where sampled)."""
        import matplotlib.pyplot as plt

        from brake_mol.plotting import _finish

        rows = [r for r in self.rows if r["output"] == output]
        fig, ax = plt.subplots(figsize=(7, 1.2 + 0.6 * len(rows)))
        for i, r in enumerate(rows):
            ax.plot(r["95%"], [i, i], "-", color="C0", lw=2, alpha=0.5)
            ax.plot(r["68%"], [i, i], "-", color="C0", lw=5)
            ax.plot([r["value"]], [i], "ko", ms=4)
            s = self.samples.get((r["scene"], output))
            if s is not None:
                ax.plot(
                    s, i + 0.25 + 0.05 * np.random.default_rng(0).random(s.size), ",", color="C1"
                )
        ax.set_yticks(range(len(rows)), [f"scene {r['scene']} ({r['how']})" for r in rows])
        ax.set_xlabel(f"{output} [scaled]")
        ax.set_ylabel("operating point")
        ax.set_title(f"Forecast of {output}: 68 % (thick) and 95 % intervals", fontsize=9)
        _finish(fig, path, 110)
        return fig


def _evaluate(scene, names, points, outputs, method, options) -> np.ndarray:
    from brake_mol.uncertainty.points import point_task

    out = []
    for k, p in enumerate(points):
        _, vals, failure, _ = point_task((scene, names, method, options, outputs), (k, tuple(p)))
        if failure:
            raise SceneError(f"predict: the run at {dict(zip(names, p))} failed: {failure[:200]}")
        out.append(vals)
    return np.array(out, dtype=float)


def _numerical_errors(scene, names, theta, outputs, method, options, y0) -> np.ndarray:
    """The outputs' tolerance error at the fitted parameters, by the companion rule of
    :func:`brake_mol.tolerance_error` (:func:`brake_mol.estimate.tightened`): |y(rtol) −
    y(rtol/10)| for the adaptive methods, 2 |y(Δt) − y(Δt/2)| for the paper's scheme."""
    from brake_mol.estimate import tightened
    from brake_mol.solvers.options import OPTIONS

    setting = ("dt",) if method == "paper" else ("rtol", "atol")
    opts, factor = tightened({**{k: OPTIONS[k].default for k in setting}, **options})
    y1 = _evaluate(scene, names, [theta], outputs, method, opts)[0]
    return factor * np.abs(y1 - y0)


def mahalanobis2(points, theta, C) -> np.ndarray:
    """(x − θ̂)ᵀ C⁻¹ (x − θ̂) of each sampled parameter point (a row of ``points``)."""
    dx = np.asarray(points, dtype=float).reshape(len(points), -1) - theta
    return np.einsum("ij,ij->i", dx, np.linalg.solve(np.atleast_2d(C), dx.T).T)


def fit_distribution(fit, who: str) -> tuple[list[str], np.ndarray, np.ndarray]:
    """The fitted parameters' names, values θ̂ and covariance C (the noise's covariance plus
    the mesh part, diag(mesh_error²)): the normal N(θ̂, C) a forecast samples. SceneError
    when a parameter is not identifiable (its uncertainty is unbounded)."""
    names = list(fit.names)
    theta = np.array([fit.values[k] for k in names], dtype=float)
    std = np.array([fit.stderr[k] for k in names], dtype=float)
    if not np.all(np.isfinite(std)) or not all(fit.identifiable.values()):
        bad = [k for k in names if not (math.isfinite(fit.stderr[k]) and fit.identifiable[k])]
        raise SceneError(
            f"{who}: {', '.join(bad)} not identifiable from the fit's data: its uncertainty "
            "is unbounded, no forecast can carry it (fit only what the data determine)"
        )
    mesh = np.array([fit.mesh_error.get(k, 0.0) for k in names], dtype=float)
    mesh = np.where(np.isfinite(mesh), mesh, 0.0)
    return names, theta, np.asarray(fit.covariance, dtype=float) + np.diag(mesh**2)


def forecast(
    fit,
    scenes,
    outputs=("stop_time",),
    *,
    how: str = "auto",
    n: int = 256,
    seed: int = 0,
    method: str = "ida",
    engine: str = "local",
    workers: int = 1,
    **options: Any,
) -> Forecast:
    """Outputs at ``scenes`` with the fit's parameter uncertainty (module docstring)."""
    from scipy import stats

    from brake_mol.scene.scene import Scene
    from brake_mol.uncertainty.inputs import check_outputs
    from brake_mol.uncertainty.propagate import propagate

    if how not in ("auto", "linear", "sample"):
        raise SceneError(f"how = {how!r}: must be 'auto', 'linear' or 'sample'")
    scenes = [scenes] if isinstance(scenes, Scene) else list(scenes)
    if not scenes or not all(isinstance(s, Scene) for s in scenes):
        raise SceneError("predict: give a Scene or a list of Scenes (the operating points)")
    outputs = check_outputs(outputs)
    names, theta, C = fit_distribution(fit, "predict")
    sig = np.sqrt(np.diag(C))
    rows, samples, inputs = [], {}, {}
    for si, scene in enumerate(scenes):
        base = scene.replace(**dict(zip(names, theta)))
        y0 = _evaluate(base, names, [theta], outputs, method, options)[0]
        e_num = _numerical_errors(base, names, theta, outputs, method, options, y0)
        r_check = math.sqrt(stats.chi2.ppf(0.99, len(names)))
        steps = []
        for i in range(len(names)):
            for f in (-r_check, -1.0, 1.0, r_check):
                p = theta.copy()
                p[i] += f * sig[i]
                steps.append(p)
        ys = _evaluate(base, names, steps, outputs, method, options).reshape(len(names), 4, -1)
        g = (ys[:, 2] - ys[:, 1]) / (2 * sig[:, None])  # central, at ±σ: (k, outputs)
        for j, o in enumerate(outputs):
            var = float(g[:, j] @ C @ g[:, j])
            why = []
            for i, nm in enumerate(names):
                lo_s = (y0[j] - ys[i, 0, j]) / (r_check * sig[i])  # one-sided, at ±r σ
                hi_s = (ys[i, 3, j] - y0[j]) / (r_check * sig[i])
                scale = max(abs(g[i, j]), 1e-300)
                if lo_s * hi_s < 0:
                    why.append(f"the derivative in {nm} changes sign")
                elif abs(hi_s - lo_s) > SLOPE_TOL * max(abs(hi_s), abs(lo_s), 1e-300):
                    why.append(f"the slope in {nm} changes by {abs(hi_s - lo_s) / scale:.2g}x")
                if max(abs(hi_s), abs(lo_s)) > 5 * scale:
                    why.append(f"a jump within {r_check:.2g}σ of {nm}")
            sd = math.sqrt(var + e_num[j] ** 2)
            row = {
                "scene": si,
                "output": o,
                "value": float(y0[j]),
                "how": "linear",
                "parameter_std": math.sqrt(var),
                "numerical_error": float(e_num[j]),
                "68%": (y0[j] - Z68 * sd, y0[j] + Z68 * sd),
                "95%": (y0[j] - Z95 * sd, y0[j] + Z95 * sd),
                "linear_valid": not why,
                "why": "; ".join(dict.fromkeys(why)),
                "bimodal": False,
            }
            rows.append(row)
        want_sample = how == "sample" or (
            how == "auto" and not all(r["linear_valid"] for r in rows if r["scene"] == si)
        )
        if want_sample:
            key = tuple(names) if len(names) > 1 else names[0]
            dist = (
                stats.multivariate_normal(theta, C)
                if len(names) > 1
                else stats.norm(theta[0], sig[0])
            )
            prop = propagate(
                base, {key: dist}, outputs, n=n, seed=seed, method=method, engine=engine,
                workers=workers, progress=False, **options,
            )  # fmt: skip
            for j, o in enumerate(outputs):
                v = prop.outputs[o][np.isfinite(prop.outputs[o])]
                r = next(x for x in rows if x["scene"] == si and x["output"] == o)
                med = float(np.median(v))
                gaps = np.diff(np.sort(v))
                spread = np.quantile(v, 0.975) - np.quantile(v, 0.025)
                bimodal = bool(gaps.size and gaps.max() > 0.25 * spread > 0)

                def widen(lo, hi, z, med=med, e=e_num[j]):
                    return (med - math.hypot(med - lo, z * e), med + math.hypot(hi - med, z * e))

                q = np.quantile(v, [0.16, 0.84, 0.025, 0.975])
                quantile = {"68%": (q[0], q[1]), "95%": (q[2], q[3])}
                ends = dict(quantile)
                if not r["linear_valid"]:  # a jump or a turn: the region's image too
                    d2 = mahalanobis2(prop.inputs, theta, C)
                    y = np.asarray(prop.outputs[o], dtype=float)
                    for lv, level in (("68%", 0.68), ("95%", 0.95)):
                        inside = y[(d2 <= stats.chi2.ppf(level, len(names))) & np.isfinite(y)]
                        if inside.size:
                            lo, hi = ends[lv]
                            ends[lv] = (min(lo, inside.min()), max(hi, inside.max()))
                r.update(
                    how="sample",
                    value=med,
                    parameter_std=float(np.std(v, ddof=1)),
                    **{"68%": widen(*ends["68%"], Z68), "95%": widen(*ends["95%"], Z95)},
                    quantile_95=widen(*quantile["95%"], Z95),
                    bimodal=bimodal,
                )
                samples[(si, o)] = v
            inputs[si] = prop.inputs
    meta = {"names": names, "theta": theta, "covariance": C, "how": how, "inputs": inputs}
    return Forecast(rows, samples, meta)
