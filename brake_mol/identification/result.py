"""The result of :func:`brake_mol.identification.fit`: :class:`IdentificationResult` (values, error
bars, identifiability, the fit, summary and plot) and how it is made at the optimum
(covariance, the Jacobian check, the mesh part of the error)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from brake_mol.identification.measurements import SERIES
from brake_mol.identification.runs import ACF_TOL, CHECK_FACTOR

__all__ = ["IdentificationResult"]


# ---------------------------------------------------------------------- the result
@dataclass
class IdentificationResult:
    """The fitted parameters, their uncertainty and the fit itself.

    Attributes
    ----------
    names : list of str
        The fitted fields, in the order of ``correlation``.
    values, stderr : dict
        Fitted value and standard error per field (inf where the data do not determine it).
    interval : dict
        95 % confidence interval per field (value ± t₀.₉₇₅ stderr, Student t with N − p
        degrees of freedom).
    mesh_error : dict
        The discretisation part of the error per field (``mesh_check``; NaN when not
        computed): the move of the optimum the model on twice the elements implies, ×4/3.
        The error bars of ``stderr`` are the noise's only: where the mesh part is
        comparable, the values carry a bias of that size.
    total_error, interval_total : dict
        sqrt(stderr² + mesh_error²) and the 95 % interval with it.
    correlation : ndarray
        Correlation matrix of the estimates (NaN where a stderr is inf).
    covariance : ndarray
    identifiable : dict of bool
        False where the data cannot determine the field: near-singular information
        (relative singular value < :data:`SINGULAR_TOL`) or an error bar larger than ``|value|``.
    why : dict of str
        The reason for each False in ``identifiable`` ("" where True).
    at_bound : dict of bool
        The value sits on a bound (the interval is then not a Gaussian one).
    singular_values : ndarray
        Singular values of ``J·diag(|x|)`` relative to the largest (the information's spectrum).
    bounds : dict
    scene : Scene or list of Scene
        The fitted scene (per experiment, a list when several were fitted).
    cost : float
        ½ Σ r², r the weighted residuals (with σ given or estimated).
    residuals, fitted : dict or list of dict
        data − model and the model, per series on the data's times (per experiment).
    sigma : dict or list of dict
        σ per series: the given one, or the estimate from the residuals (a number, or an
        array where given per point).
    sigma_estimated : dict or list of dict of bool
    data : Measurements or list of Measurements
    failures : list of (code, text)
        The failed forward runs (the first 20): their result codes
        (:data:`brake_mol.errors.FAILURE_CODES`, or a SUNDIALS flag) and messages.
    n_solves, n_failed : int
        Forward runs made (all starts and the Jacobians) and how many failed.
    n_stopped_early : int
        Runs in which the wheel stopped before the last measured time (ω taken 0 after).
    wall_time : float
    success : bool
    message : str
    starts : list of dict
        One record per start (first guess, then the multi-start points): start, end, cost.
    first_guess : dict
    jacobian : ndarray
        J of the weighted residuals in the physical parameters at the optimum (a column
        found to be noise is 0).
    jacobian_check : dict
        Per field, the fraction of the measured values on which the difference quotients
        at steps h and :data:`CHECK_FACTOR`·h agree (to :data:`NOISE_TOL`); see
        :func:`_check_jacobian`.
    nonsmooth : dict
        Per field, the Jacobian entries left out of the covariance as non-smooth (the
        quotients disagree in a series where most agree: a jump of the series, such as the
        friction force at a stick onset, crossed by the step).
    residual_autocorrelation : dict or list of dict
        Lag-1 autocorrelation of each series' weighted residuals (about 0 for white noise).
    noise_like : bool
        Every series' lag-1 autocorrelation is at most :data:`ACF_TOL`. False: the residuals
        hold a pattern the model did not fit — a local minimum (try ``multistart``) or model
        error — and the error bars, which assume independent noise, are too small.
    attempts : list of dict
        Each fit :func:`~brake_mol.identification.fit` ran: ``stages``, ``multistart``, ``values``,
        ``stderr``, ``residual_autocorrelation``, ``noise_like``, ``cost`` (in the first weights, comparable across tries),
        ``n_solves``, ``wall_time``, ``kept``. More than one when the first fit's residuals
        were not noise-like (``rescue``).
    method, options : str, dict
        The forward runs' method and options (with the friction model used).
    """

    names: list
    values: dict
    stderr: dict
    interval: dict
    mesh_error: dict
    total_error: dict
    interval_total: dict
    correlation: np.ndarray
    covariance: np.ndarray
    identifiable: dict
    why: dict
    at_bound: dict
    singular_values: np.ndarray
    bounds: dict
    scene: Any
    cost: float
    residuals: Any
    fitted: Any
    sigma: Any
    sigma_estimated: Any
    data: Any
    n_solves: int
    n_failed: int
    n_stopped_early: int
    wall_time: float
    success: bool
    message: str
    starts: list
    first_guess: dict
    method: str
    options: dict
    dof: int
    jacobian: np.ndarray = field(repr=False, default=None)
    jacobian_check: dict = field(default_factory=dict)
    nonsmooth: dict = field(default_factory=dict)
    residual_autocorrelation: Any = None
    noise_like: bool = True
    attempts: list = field(default_factory=list)
    failures: list = field(default_factory=list)

    @property
    def experiments(self) -> int:
        return len(self.scene) if isinstance(self.scene, list) else 1

    def _per(self, x) -> list:
        return x if isinstance(x, list) else [x]

    def in_si(self) -> dict[str, tuple[str, float, float, str]]:
        """For a physical scene: each fitted field that has a physical input
        (:data:`brake_mol.scene.physical.BACK`) as (input name, value, stderr, unit) in SI;
        {} for a scaled scene."""
        from brake_mol.scene.physical import BACK, QUANTITIES, si_factor

        sc = self._per(self.scene)[0]
        if getattr(sc, "physical", None) is None:
            return {}
        out = {}
        for n in self.names:
            if n in BACK:
                name, f = si_factor(sc.physical, n)
                out[n] = (name, self.values[n] * f, self.stderr[n] * f, QUANTITIES[name][0] or "1")
        return out

    def summary(self) -> str:
        """A table: name, value, ± stderr, 95 % interval, identifiable; then σ, the
        correlations and the cost of the fit."""
        datas = self._per(self.data)
        series = sorted({n for d in datas for n in d.names}, key=list(SERIES).index)
        friction = self._per(self.scene)[0].friction
        head = [
            f"identify: {len(self.names)} parameter(s) from {len(datas)} experiment(s), "
            f"{sum(d.n_values for d in datas)} values ({', '.join(series)}); method "
            f"{self.method}, friction {friction}"
            + (f", rtol {self.options['rtol']:g}" if "rtol" in self.options else ""),
            f"{'converged' if self.success else 'NOT converged'}: {self.message}",
            f"cost {self.cost:.6g}, {self.n_solves} forward solves ({self.n_failed} "
            f"failed) in {self.wall_time:.2f} s",
        ]
        if not self.noise_like:
            worst = max(v for row in self._per(self.residual_autocorrelation) for v in row.values())
            head.append(
                f"WARNING: the residuals are not noise-like (lag-1 autocorrelation "
                f"{worst:+.2f} > {ACF_TOL:g}): a local minimum or model error; the "
                "values and error bars below are not to be trusted as they are"
                + (
                    f" (after {len(self.attempts)} fits: stages and a grid search did "
                    "not help; check the model, the bounds and the data)"
                    if len(self.attempts) > 1
                    else " — try multistart (--multistart 3) or stages (--stages 3)"
                )
            )
        if len(self.attempts) > 1:
            head.append(
                "rescue: the first fit's residuals were not noise-like; fits tried: "
                + "; ".join(
                    f"stages {a['stages']}, multistart {a['multistart']}: "
                    f"cost {a['cost']:.4g}, "
                    f"{'noise-like' if a['noise_like'] else 'NOT noise-like'}"
                    f"{' (kept)' if a['kept'] else ''}"
                    for a in self.attempts
                )
            )
        mesh = any(math.isfinite(v) for v in self.mesh_error.values())
        rows = [
            (
                "name",
                "value",
                "± stderr",
                "± mesh" if mesh else "",
                "95 % interval" + (" (noise + mesh)" if mesh else ""),
                "identifiable",
            )
        ]
        for n in self.names:
            v, s, m = self.values[n], self.stderr[n], self.mesh_error[n]
            lo, hi = self.interval_total[n]
            ok = "yes" if self.identifiable[n] else f"NO ({self.why[n]})"
            if self.at_bound[n]:
                ok += " [at a bound]"
            rows.append(
                (
                    n,
                    f"{v:.6g}",
                    f"± {s:.3g}",
                    f"± {m:.2g}" if mesh else "",
                    f"[{lo:.6g}, {hi:.6g}]" if math.isfinite(s) else "—",
                    ok,
                )
            )
        for n, (name, v, se, unit) in self.in_si().items():
            rows.append((f"  {name}", f"{v:.6g}", f"± {se:.3g}", "", f"(SI: {unit})", f"= {n}"))
        widths = [max(len(r[i]) for r in rows) for i in range(5)]
        lines = (
            head
            + [""]
            + [
                "  ".join(c.ljust(w) for c, w in zip(r[:5], widths) if w) + "  " + r[5]
                for r in rows
            ]
        )
        sig = []
        for k, (d, s, est) in enumerate(
            zip(datas, self._per(self.sigma), self._per(self.sigma_estimated))
        ):
            for n in d.names:
                v = s[n]
                val = f"{v:.4g}" if np.ndim(v) == 0 else f"{np.min(v):.3g}..{np.max(v):.3g}"
                sig.append(
                    f"{n}{f' (exp {k + 1})' if len(datas) > 1 else ''} "
                    f"{val}{' (estimated)' if est[n] else ''}"
                )
        lines += ["", "sigma: " + "; ".join(sig)]
        acf = [
            f"{n}{f' (exp {k + 1})' if len(datas) > 1 else ''} {v:+.2f}"
            for k, row in enumerate(self._per(self.residual_autocorrelation))
            for n, v in row.items()
        ]
        lines.append(
            "residuals, lag-1 autocorrelation: "
            + "; ".join(acf)
            + ("" if self.noise_like else f"  — NOT noise-like (> {ACF_TOL:g})")
        )
        if len(self.names) > 1:
            C = self.correlation
            pairs = [
                f"{self.names[i]}/{self.names[j]} "
                + (f"{C[i, j]:+.3f}" if math.isfinite(C[i, j]) else "—")
                for i in range(len(self.names))
                for j in range(i + 1, len(self.names))
            ]
            lines.append("correlation: " + ", ".join(pairs))
        lines.append(
            "singular values (relative): " + " ".join(f"{s:.3g}" for s in self.singular_values)
        )
        if any(self.nonsmooth.values()):
            n_values = sum(d.n_values for d in datas)
            lines.append(
                "Jacobian entries left out of the error bars (the quotients at steps "
                f"h and {CHECK_FACTOR:g}h disagree: a jump of the series crossed by the "
                "step, or a zero of the derivative): "
                + ", ".join(
                    f"{n}: {k} of {n_values} values" for n, k in self.nonsmooth.items() if k
                )
            )
        if self.n_stopped_early:
            lines.append(
                f"note: in {self.n_stopped_early} run(s) the wheel stopped before the "
                "last measured time; ω was taken 0 after the stop"
            )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    def predict(self, scenes, outputs=("stop_time",), *, how: str = "auto", n: int = 256,
                seed: int = 0, method: str = "ida", engine: str = "local", workers: int = 1,
                **options):  # fmt: skip
        """Forecast ``outputs`` at ``scenes`` (a Scene or a list: the operating points, the
        fitted fields set to their fitted values) with this fit's parameter uncertainty
        (covariance + mesh part) and the outputs' numerical error: linear, or sampled where
        the linearisation is not valid (:mod:`brake_mol.uncertainty.forecast`).

        Returns
        -------
        brake_mol.uncertainty.forecast.Forecast
        """
        from brake_mol.uncertainty.forecast import forecast

        return forecast(self, scenes, outputs, how=how, n=n, seed=seed, method=method,
                        engine=engine, workers=workers, **options)  # fmt: skip

    def plot_fit(self, path: str | Path) -> None:
        """Per measured series: data and fit (top), residuals with ±2σ (bottom)."""
        from brake_mol.paths import check_figure

        check_figure("plot_fit", path)
        import matplotlib.pyplot as plt

        panels = []
        for k, (d, fit, res, sig) in enumerate(
            zip(
                self._per(self.data),
                self._per(self.fitted),
                self._per(self.residuals),
                self._per(self.sigma),
            )
        ):
            for n in d.names:
                panels.append((k, d, n, fit[n], res[n], sig[n]))
        fig, axes = plt.subplots(
            2,
            len(panels),
            figsize=(4.2 * len(panels), 6),
            squeeze=False,
            sharex="col",
            gridspec_kw={"height_ratios": [2, 1]},
        )
        many = self.experiments > 1
        from brake_mol.solution.schema import VARIABLES
        from brake_mol.solution.units import units_of

        scenes = self._per(self.scene)
        for j, (k, d, n, m, r, s) in enumerate(panels):
            top, bot = axes[0, j], axes[1, j]
            u, q = units_of(scenes[k]), VARIABLES[n][0]  # in SI for a physical scene
            tt = u.convert("time", d.t)
            scale = u.scales.factor(q)[0] if u.si else 1.0
            top.plot(tt, u.convert(q, d[n]), ".", ms=3, color="0.4", label="data")
            top.plot(tt, u.convert(q, m), "-", color="C0", lw=1.2, label="fit")
            top.set_title(f"{n}{f' (exp {k + 1})' if many else ''}", fontsize=9)
            top.set_ylabel(u.label(q, n), fontsize=8)
            top.legend(fontsize=8)
            bot.plot(tt, np.asarray(r) * scale, ".", ms=3, color="C3")
            sv = np.broadcast_to(np.asarray(s) * scale, d.t.shape)
            # where given: matplotlib 3.6.0 with numpy 1.24 makes a 0-d default mask and fails
            bot.fill_between(
                tt,
                -2 * sv,
                2 * sv,
                where=np.ones(d.t.shape, bool),
                color="C3",
                alpha=0.15,
                lw=0,
                label="±2σ",
            )
            bot.axhline(0, color="k", lw=0.6)
            bot.set_xlabel(u.label("time", "t"))
            bot.set_ylabel(u.label(q, "data − fit"), fontsize=8)
            bot.legend(fontsize=8)
        text = ", ".join(f"{n} = {self.values[n]:.4g} ± {self.stderr[n]:.2g}" for n in self.names)
        fig.suptitle(text, fontsize=9)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
