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

Uncertainty: at the optimum, cov = (JᵀJ)⁻¹ with J the Jacobian of the weighted residuals in
the physical parameters. A series with σ given is weighted by it; a series without σ gets
σ estimated from its residuals at the optimum (s² = RSS/(n − p n/N)), and when several
series are fitted the weights are re-estimated and the fit re-run from the optimum until
they settle. A parameter is reported not identifiable when the information matrix is
near-singular in it (a relative singular value of J·diag(|x|) below
:data:`SINGULAR_TOL`; its error bar is then inf) or when its error bar exceeds |value|.
"""
from __future__ import annotations

import math
import os
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .errors import BrakeMolError, SceneError
from .measurements import SERIES, Measurements
from .scene import Scene
from .scene_fields import FIELDS_BY_NAME, show, suggest, unknown_field_message

__all__ = ["identify", "IdentificationResult", "fit_bounds", "default_bounds", "parse_fit",
           "fittable_fields", "SINGULAR_TOL", "DEFAULT_RTOL", "CHECK_FACTOR", "NOISE_TOL"]

#: A relative singular value of the scaled Jacobian below this marks a direction of the
#: parameters that the data do not determine.
SINGULAR_TOL = 1e-8
#: The forward runs' relative tolerance in a fit (difference step sqrt(rtol) = 1e-4).
DEFAULT_RTOL = 1e-8
#: Fields that are not model parameters (the time span of the run).
_NOT_FITTABLE = {"t_end": "the time span of the run, set by the data"}
#: The Jacobian at the optimum is recomputed with steps this many times larger ...
CHECK_FACTOR = 10.0
#: ... and a column whose two difference quotients differ by more than this fraction is
#: noise (the parameter's effect on the data is below the forward runs' accuracy)
NOISE_TOL = 0.3
#: least_squares' termination tolerances: the cost and gradient ones as scipy's; the step
#: one looser (1e-6 of |z|, z in [0, 1]), since near the optimum the forward runs' noise
#: (~rtol) makes trial steps fail and the trust region shrink to xtol before it ends
_LSQ = {"ftol": 1e-8, "xtol": 1e-6, "gtol": 1e-8}
#: Consecutive failed forward evaluations that end the fit.
_MAX_CONSECUTIVE_FAILURES = 5


# ---------------------------------------------------------------------- the fitted fields
def fittable_fields(scene: Scene | None = None) -> list[str]:
    """The Scene fields that can be fitted: every real field (but t_end), and p_star /
    omega_prescribed when ``scene`` holds a plain number there."""
    out = []
    for f in FIELDS_BY_NAME.values():
        if f.name in _NOT_FITTABLE:
            continue
        if f.kind == "real" or (f.kind in ("force", "speed") and scene is not None and
                                _is_number(getattr(scene, f.name))):
            out.append(f.name)
    return out


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def _check_name(scene: Scene, name: Any) -> None:
    if not isinstance(name, str) or name not in FIELDS_BY_NAME:
        raise SceneError("fit: " + unknown_field_message(name, fittable_fields(scene)))
    if name in _NOT_FITTABLE:
        raise SceneError(f"fit: {name} cannot be fitted ({_NOT_FITTABLE[name]})")
    f = FIELDS_BY_NAME[name]
    if f.kind in ("force", "speed"):
        if not _is_number(getattr(scene, name)):
            raise SceneError(f"fit: {name} = {show(getattr(scene, name))} is not a number in "
                             "the scene; only a constant can be fitted")
    elif f.kind != "real":
        raise SceneError(f"fit: {name} is a {f.kind} field, not a real number; fittable: "
                         f"{', '.join(fittable_fields(scene))}")


def default_bounds(scene: Scene, name: str) -> tuple[float, float]:
    """The field's valid range clipped to [value/10, 10·value] (ordered for a negative
    value); an open end of the range, or the field it must stay below (h < R), is
    approached to a relative 1e-6. A value of 0 has no default: give the bounds."""
    _check_name(scene, name)
    f = FIELDS_BY_NAME[name]
    v = float(getattr(scene, name))
    if v == 0.0:
        raise SceneError(f"fit: {name} = 0 in the scene, so [value/10, 10·value] is empty; "
                         f"give its bounds, e.g. {name}=(0, 1) (--bounds {name}=0:1)")
    lo, hi = sorted((v / 10.0, v * 10.0))
    flo, fhi = (f.lo, f.hi) if f.kind == "real" else (0.0, math.inf)
    if f.below:
        fhi = min(fhi, float(getattr(scene, f.below)))
        hi_open = True
    else:
        hi_open = not f.hi_inclusive
    lo = max(lo, flo if f.lo_inclusive or not math.isfinite(flo) else
             flo + 1e-6 * max(abs(flo), abs(v)))
    hi = min(hi, fhi if not hi_open or not math.isfinite(fhi) else fhi * (1 - 1e-6)
             if fhi > 0 else fhi - 1e-6 * abs(v))
    return lo, hi


def fit_bounds(scene: Scene, fit: Any) -> dict[str, tuple[float, float]]:
    """``fit`` checked: ``{name: (lo, hi) or None}``, a list of names or one name (None /
    a name alone: :func:`default_bounds`). Each name must be a fittable field, lo < hi
    finite, and both ends valid values of the field in ``scene`` (a Scene made with each)."""
    if fit is None:
        raise SceneError("fit: give the fields to fit, e.g. fit={'lambda1': (0.05, 1.0)}")
    if isinstance(fit, str):
        fit = [fit]
    if not isinstance(fit, Mapping):
        try:
            fit = {name: None for name in fit}
        except TypeError:
            raise SceneError(f"fit = {show(fit)}: must be a dict {{name: (lo, hi)}} or a "
                             "list of names") from None
    if not fit:
        raise SceneError("fit: no fields given; e.g. fit={'lambda1': (0.05, 1.0)}")
    out: dict[str, tuple[float, float]] = {}
    for name, b in fit.items():
        _check_name(scene, name)
        if b is None:
            out[name] = default_bounds(scene, name)
            continue
        try:
            lo, hi = (float(x) for x in b)
        except (TypeError, ValueError):
            raise SceneError(f"fit: {name} bounds = {show(b)}: must be (lo, hi), two "
                             "numbers") from None
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise SceneError(f"fit: {name} bounds ({lo:g}, {hi:g}): must be finite")
        if not lo < hi:
            raise SceneError(f"fit: {name} bounds ({lo:g}, {hi:g}): need lo < hi")
        for end in (lo, hi):
            try:
                scene.replace(**{name: end})
            except SceneError as exc:
                raise SceneError(f"fit: {name} bounds ({lo:g}, {hi:g}): {exc}") from None
        out[name] = (lo, hi)
    return out


# ---------------------------------------------------------------------- forward runs
def _method_takes(method: str, scene: Scene) -> tuple[str, ...]:
    from .solvers.base import SWITCHING_OPTIONS, method_info, resolve_friction

    info = method_info(method)
    if method == "ida" and resolve_friction(scene) == "switching":
        return SWITCHING_OPTIONS
    return info.options


def _fit_scene(scene: Scene, method: str) -> Scene:
    """``friction="auto"``: the exact inclusion with ida (ω(t) of a stick–slip run is then
    as smooth in the parameters as the switch times), the regularised sign otherwise."""
    if scene.friction != "auto":
        return scene
    return scene.replace(friction="switching" if method == "ida" else "regularised")


def _forward(scene: Scene, method: str, options: dict, params: dict, t: np.ndarray,
             names: Sequence[str], own_steps: bool):
    """One forward run: (model values {series: array on t} or None, error text, stopped
    early before t[-1], wall time)."""
    from .solvers import simulate

    t0 = time.perf_counter()
    try:
        import warnings

        sc = scene.replace(**params)
        opts = dict(options)
        if not own_steps:
            opts["t_eval"] = t
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # energy-balance notes: the residuals judge the fit
            sol = simulate(sc, method, **opts)
        if sol.status == "interrupted":
            raise KeyboardInterrupt
        out = {}
        st = np.asarray(sol.t, dtype=float)
        past = t > st[-1] * (1 + 1e-12) + 1e-300
        for name in names:
            v = np.asarray(getattr(sol, name), dtype=float)
            m = np.interp(t, st, v)
            if np.any(past):  # the wheel stopped: it stays at rest, the rest held
                m[past] = 0.0 if name == "omega" and sol.stop_time is not None else v[-1]
            out[name] = m
        bad = [n for n, m in out.items() if not np.all(np.isfinite(m))]
        if bad:
            return None, f"non-finite {bad[0]}", False, time.perf_counter() - t0
        return out, "", bool(np.any(past)), time.perf_counter() - t0
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # noqa: BLE001 - a failed run is a result of the fit
        text = " ".join(str(exc).split())
        return None, f"{type(exc).__name__}: {text}", False, time.perf_counter() - t0


def _init_worker(owner: int, warm: list) -> None:
    from .sweep_workers import _die_with_parent

    _die_with_parent(owner)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for args in warm:  # load the compiled kernels once per worker
        try:
            scene, method, options, t, names, own = args
            short = scene.replace(t_end=min(scene.t_end, 1e-3))
            _forward(short, method, {k: v for k, v in options.items()}, {},
                     np.array([short.t_end]), names, True)
        except Exception:  # noqa: BLE001 - a real run will report it
            pass


@dataclass
class _Experiment:
    scene: Scene
    data: Measurements
    names: list[str]
    options: dict
    own_steps: bool
    where: str
    sigma: dict = field(default_factory=dict)  # σ per point per series (given or current)
    given: set = field(default_factory=set)

    @property
    def d(self) -> np.ndarray:
        return np.concatenate([self.data[n] for n in self.names])

    def w(self) -> np.ndarray:
        return np.concatenate([self.sigma[n] for n in self.names])


class _Problem:
    """Parameters, experiments, the forward-run cache, the pool and the counters."""

    def __init__(self, experiments: list[_Experiment], bounds: dict, method: str,
                 diff_step: float, workers: int, speculative: bool, verbose: bool) -> None:
        self.exps = experiments
        self.names = list(bounds)
        self.lo = np.array([bounds[n][0] for n in self.names])
        self.hi = np.array([bounds[n][1] for n in self.names])
        self.width = self.hi - self.lo
        self.method = method
        self.diff_step = diff_step
        self.workers = workers
        self.speculative = speculative and workers > 1
        self.verbose = verbose
        self.pool: ProcessPoolExecutor | None = None
        self.cache: dict[bytes, list] = {}      # z → per experiment (models or None, error)
        self.jcache: dict[bytes, np.ndarray] = {}  # z → d(model)/dz, concatenated
        self.n_solves = self.n_failed = self.n_stopped = 0
        self.consecutive = 0
        self.errors: list[str] = []
        self.run_time = 0.0
        self.big = 1e3
        self.n = sum(e.data.n_values for e in experiments)

    # --------------------------------------------------------------- parameters
    def x(self, z: np.ndarray) -> np.ndarray:
        return self.lo + np.clip(z, 0.0, 1.0) * self.width

    def params(self, z: np.ndarray) -> dict:
        return {n: float(v) for n, v in zip(self.names, self.x(z))}

    def z(self, x: np.ndarray) -> np.ndarray:
        return np.clip((np.asarray(x, float) - self.lo) / self.width, 0.0, 1.0)

    # --------------------------------------------------------------- runs
    def _tasks(self, items: list[tuple[int, dict]]) -> list:
        return [(self.exps[k].scene, self.method, self.exps[k].options, p, self.exps[k].data.t,
                 self.exps[k].names, self.exps[k].own_steps) for k, p in items]

    def run_many(self, items: list[tuple[int, dict]]) -> list:
        """Forward runs of (experiment, params), in the pool when there is one."""
        tasks = self._tasks(items)
        if self.pool is not None and len(tasks) > 1:
            futures = [self.pool.submit(_forward, *a) for a in tasks]
            results = [f.result() for f in futures]
        else:
            results = [_forward(*a) for a in tasks]
        for r in results:
            self.n_solves += 1
            self.run_time += r[3]
            if r[0] is None:
                self.n_failed += 1
                if len(self.errors) < 20:
                    self.errors.append(r[1])
            elif r[2]:
                self.n_stopped += 1
        return results

    def _models(self, z: np.ndarray) -> list:
        key = z.tobytes()
        if key not in self.cache:
            p = self.params(z)
            items = [(k, p) for k in range(len(self.exps))]
            extra = self._steps(z) if self.speculative else []
            res = self.run_many(items + [(k, q) for k, q, _, _ in extra])
            self.cache[key] = [(r[0], r[1]) for r in res[:len(items)]]
            if extra and all(r[0] is not None for r in res[:len(items)]):
                self.jcache[key + repr(1.0).encode()] = self._assemble(
                    z, res[:len(items)], extra, res[len(items):])
        return self.cache[key]

    def _steps(self, z: np.ndarray, factor: float = 1.0) -> list:
        """(experiment, params, parameter index, dz) of each forward-difference run at z
        (relative step diff_step·factor of max(|x|, width/100))."""
        out = []
        x = self.x(z)
        for i in range(len(self.names)):
            typ = max(abs(x[i]), 1e-2 * self.width[i])
            dz = self.diff_step * factor * typ / self.width[i]
            if z[i] + dz > 1.0:
                dz = -dz
            zz = z.copy()
            zz[i] = np.clip(z[i] + dz, 0.0, 1.0)
            dz = zz[i] - z[i]
            p = self.params(zz)
            out += [(k, p, i, dz) for k in range(len(self.exps))]
        return out

    def _assemble(self, z, base, steps, results) -> np.ndarray:
        """d(model)/dz from the base runs and the difference runs; a failed difference
        run is retried once on the other side, then its column is left 0."""
        sizes = [e.data.n_values for e in self.exps]
        offs = np.concatenate([[0], np.cumsum(sizes)])
        J = np.zeros((offs[-1], len(self.names)))
        for (k, p, i, dz), r in zip(steps, results):
            m0 = np.concatenate([base[k][0][n] for n in self.exps[k].names])
            if r[0] is None:
                zz = z.copy()
                zz[i] = np.clip(z[i] - dz, 0.0, 1.0)
                dz = zz[i] - z[i]
                r = self.run_many([(k, self.params(zz))])[0]
                if r[0] is None or dz == 0:
                    continue
            m1 = np.concatenate([r[0][n] for n in self.exps[k].names])
            J[offs[k]:offs[k + 1], i] = (m1 - m0) / dz
        return J

    def model_jacobian(self, z: np.ndarray, factor: float = 1.0) -> np.ndarray:
        key = z.tobytes() + repr(factor).encode()
        if key not in self.jcache:
            base = self._models(z)
            if any(m is None for m, _ in base):
                raise BrakeMolError(f"the Jacobian's base run failed: "
                                    f"{next(e for m, e in base if m is None)}")
            steps = self._steps(z, factor)
            self.jcache[key] = self._assemble(z, [(m, e) for m, e in base], steps,
                                              self.run_many([(k, p) for k, p, _, _ in steps]))
        return self.jcache[key]

    # --------------------------------------------------------------- least squares
    def residual(self, z: np.ndarray) -> np.ndarray:
        out = []
        failed = ""
        models = self._models(np.asarray(z, float))
        for e, (m, err) in zip(self.exps, models):
            if m is None:
                failed = err
                out.append(np.full(e.data.n_values, self.big))
            else:
                out.append((np.concatenate([m[n] for n in e.names]) - e.d) / e.w())
        r = np.concatenate(out)
        if failed:
            self.consecutive += 1
            if self.consecutive >= _MAX_CONSECUTIVE_FAILURES:
                raise BrakeMolError(f"identify: {self.consecutive} forward runs failed in a "
                                    f"row (at {self._show(z)}); last: {failed}")
        else:
            self.consecutive = 0
            self.big = max(self.big, 10.0 * float(np.max(np.abs(r))))
        if self.verbose:
            print(f"identify: {self.n_solves} solves, cost {0.5 * float(r @ r):.6g} at "
                  f"{self._show(z)}" + (f" (FAILED: {failed[:80]})" if failed else ""),
                  file=sys.stderr, flush=True)
        return r

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, float)
        W = np.concatenate([e.w() for e in self.exps])
        return self.model_jacobian(z) / W[:, None]

    def _show(self, z) -> str:
        return ", ".join(f"{n}={v:.6g}" for n, v in self.params(np.asarray(z, float)).items())

    def models_at(self, z) -> list[dict]:
        return [m for m, _ in self._models(np.asarray(z, float))]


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
    correlation : ndarray
        Correlation matrix of the estimates (NaN where a stderr is inf).
    covariance : ndarray
    identifiable : dict of bool
        False where the data cannot determine the field: near-singular information
        (relative singular value < :data:`SINGULAR_TOL`) or an error bar larger than |value|.
    why : dict of str
        The reason for each False in ``identifiable`` ("" where True).
    at_bound : dict of bool
        The value sits on a bound (the interval is then not a Gaussian one).
    singular_values : ndarray
        Singular values of J·diag(|x|) relative to the largest (the information's spectrum).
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
        Per field, the relative difference of the difference quotients at steps h and
        :data:`CHECK_FACTOR`·h (above :data:`NOISE_TOL`: the column is noise).
    method, options : str, dict
        The forward runs' method and options (with the friction model used).
    """

    names: list
    values: dict
    stderr: dict
    interval: dict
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

    @property
    def experiments(self) -> int:
        return len(self.scene) if isinstance(self.scene, list) else 1

    def _per(self, x) -> list:
        return x if isinstance(x, list) else [x]

    def summary(self) -> str:
        """A table: name, value, ± stderr, 95 % interval, identifiable; then σ, the
        correlations and the cost of the fit."""
        datas = self._per(self.data)
        series = sorted({n for d in datas for n in d.names}, key=list(SERIES).index)
        friction = self._per(self.scene)[0].friction
        head = [f"identify: {len(self.names)} parameter(s) from {len(datas)} experiment(s), "
                f"{sum(d.n_values for d in datas)} values ({', '.join(series)}); method "
                f"{self.method}, friction {friction}" +
                (f", rtol {self.options['rtol']:g}" if "rtol" in self.options else ""),
                f"{'converged' if self.success else 'NOT converged'}: {self.message}",
                f"cost {self.cost:.6g}, {self.n_solves} forward solves ({self.n_failed} "
                f"failed) in {self.wall_time:.2f} s"]
        rows = [("name", "value", "± stderr", "95 % interval", "identifiable")]
        for n in self.names:
            v, s = self.values[n], self.stderr[n]
            lo, hi = self.interval[n]
            ok = "yes" if self.identifiable[n] else f"NO ({self.why[n]})"
            if self.at_bound[n]:
                ok += " [at a bound]"
            rows.append((n, f"{v:.6g}", f"± {s:.3g}", f"[{lo:.6g}, {hi:.6g}]"
                         if math.isfinite(s) else "—", ok))
        widths = [max(len(r[i]) for r in rows) for i in range(4)]
        lines = head + [""] + ["  ".join(c.ljust(w) for c, w in zip(r[:4], widths)) + "  " +
                               r[4] for r in rows]
        sig = []
        for k, (d, s, est) in enumerate(zip(datas, self._per(self.sigma),
                                            self._per(self.sigma_estimated))):
            for n in d.names:
                v = s[n]
                val = f"{v:.4g}" if np.ndim(v) == 0 else f"{np.min(v):.3g}..{np.max(v):.3g}"
                sig.append(f"{n}{f' (exp {k + 1})' if len(datas) > 1 else ''} "
                           f"{val}{' (estimated)' if est[n] else ''}")
        lines += ["", "sigma: " + "; ".join(sig)]
        if len(self.names) > 1:
            C = self.correlation
            pairs = [f"{self.names[i]}/{self.names[j]} " +
                     (f"{C[i, j]:+.3f}" if math.isfinite(C[i, j]) else "—")
                     for i in range(len(self.names)) for j in range(i + 1, len(self.names))]
            lines.append("correlation: " + ", ".join(pairs))
        lines.append("singular values (relative): " +
                     " ".join(f"{s:.3g}" for s in self.singular_values))
        if self.n_stopped_early:
            lines.append(f"note: in {self.n_stopped_early} run(s) the wheel stopped before the "
                         "last measured time; ω was taken 0 after the stop")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    def plot_fit(self, path: str | Path) -> None:
        """Per measured series: data and fit (top), residuals with ±2σ (bottom)."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        panels = []
        for k, (d, fit, res, sig) in enumerate(zip(
                self._per(self.data), self._per(self.fitted), self._per(self.residuals),
                self._per(self.sigma))):
            for n in d.names:
                panels.append((k, d, n, fit[n], res[n], sig[n]))
        fig, axes = plt.subplots(2, len(panels), figsize=(4.2 * len(panels), 6),
                                 squeeze=False, sharex="col",
                                 gridspec_kw={"height_ratios": [2, 1]})
        many = self.experiments > 1
        for j, (k, d, n, m, r, s) in enumerate(panels):
            top, bot = axes[0, j], axes[1, j]
            top.plot(d.t, d[n], ".", ms=3, color="0.4", label="data")
            top.plot(d.t, m, "-", color="C0", lw=1.2, label="fit")
            top.set_title(f"{n}{f' (exp {k + 1})' if many else ''}", fontsize=9)
            top.legend(fontsize=8)
            bot.plot(d.t, r, ".", ms=3, color="C3")
            sv = np.broadcast_to(s, d.t.shape)
            bot.fill_between(d.t, -2 * sv, 2 * sv, color="C3", alpha=0.15, lw=0,
                             label="±2σ")
            bot.axhline(0, color="k", lw=0.6)
            bot.set_xlabel("t")
            bot.set_ylabel("data − fit", fontsize=8)
            bot.legend(fontsize=8)
        text = ", ".join(f"{n} = {self.values[n]:.4g} ± {self.stderr[n]:.2g}"
                         for n in self.names)
        fig.suptitle(text, fontsize=9)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)


# ---------------------------------------------------------------------- identify
def _experiments(scene_or_experiments: Any, data: Any) -> list[tuple[Scene, Measurements]]:
    if isinstance(scene_or_experiments, Scene):
        if data is None:
            raise SceneError("identify(scene, data, fit=...): data (Measurements) missing")
        pairs = [(scene_or_experiments, data)]
    else:
        if data is not None:
            raise SceneError("identify: give identify(scene, data, ...) or identify([(scene, "
                             "data), ...], ...), not a list and data")
        try:
            pairs = [tuple(p) for p in scene_or_experiments]
        except TypeError:
            raise SceneError(f"identify: expected a Scene or a list of (scene, data) pairs, "
                             f"got {type(scene_or_experiments).__name__}") from None
        if not pairs:
            raise SceneError("identify: an empty list of experiments")
    for k, p in enumerate(pairs):
        if len(p) != 2:
            raise SceneError(f"identify: experiment {k + 1} must be a (scene, data) pair")
        if not isinstance(p[0], Scene):
            raise SceneError(f"identify: experiment {k + 1}: the scene must be a "
                             f"brake_mol.Scene, got {type(p[0]).__name__}")
        if not isinstance(p[1], Measurements):
            raise SceneError(f"identify: experiment {k + 1}: data must be brake_mol."
                             f"Measurements, got {type(p[1]).__name__}")
    return pairs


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
        Processes for the forward runs of each Jacobian (and of the experiments).
    multistart : int
        Extra starts from Latin-hypercube points within the bounds (``seed``); the best
        optimum is kept.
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
    from scipy.optimize import least_squares

    wall0 = time.perf_counter()
    from .solvers.base import method_info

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
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise SceneError(f"workers = {show(workers)}: must be an integer >= 1")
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
            from .solvers.options import check_value

            options["rtol"] = check_value("rtol", options["rtol"], pairs[0][0])
        else:
            options["rtol"] = DEFAULT_RTOL if diff_step is None else \
                float(min(max(diff_step ** 2, 1e-13), 1e-2))
        step = math.sqrt(options["rtol"]) if diff_step is None else float(diff_step)
    else:
        step = 1e-6 if diff_step is None else float(diff_step)

    exps: list[_Experiment] = []
    for k, (sc, d) in enumerate(pairs):
        where = f"experiment {k + 1} ({d.source})" if len(pairs) > 1 else d.source
        d.check_scene(sc, where)
        sc = _fit_scene(sc, method)
        takes = _method_takes(method, sc)
        opts = {"fields": False}
        if "energy" in takes:
            opts["energy"] = False
        wheel = "wheel_contact_temperature" in d.names
        if sc.wheel_model != "none" and not wheel:
            opts["wheel"] = False  # no wheel temperature measured: not computed
        own = wheel or "t_eval" not in takes
        if not info.adaptive and "save_every" in takes:
            opts.setdefault("save_every", 1)
        opts.update(options)
        from .solvers.base import check_options

        check_options(method, sc, dict(opts, **({} if own else {"t_eval": d.t})))
        e = _Experiment(sc, d, d.names, opts, own, where)
        for n in d.names:
            if n in d.sigma:
                e.sigma[n] = d.sigma[n]
                e.given.add(n)
            else:
                e.sigma[n] = np.full(len(d), _provisional(d[n]))
        exps.append(e)

    x0 = np.array([float(getattr(pairs[0][0], n)) for n in bounds])
    nfev = max_nfev or 30 * (len(bounds) + 1)
    prob = _Problem(exps, bounds, method, step, workers,
                    True if speculative is None else bool(speculative), verbose)
    p, N = len(bounds), prob.n
    if N <= p:
        raise SceneError(f"identify: {N} measured values for {p} parameters; need more "
                         "values than parameters")
    starts = [prob.z(x0)]
    if multistart:
        from scipy.stats import qmc

        starts += list(qmc.LatinHypercube(d=p, seed=seed).random(multistart))
    try:
        if workers > 1:
            prob.pool = ProcessPoolExecutor(
                max_workers=workers, initializer=_init_worker,
                initargs=(os.getpid(), prob._tasks([(k, {}) for k in range(len(exps))])))
        first = prob.models_at(starts[0])
        if any(m is None for m in first):
            err = next(e for m, e in prob._models(starts[0]) if m is None)
            raise BrakeMolError(f"identify: the first guess ({prob._show(starts[0])}) does not "
                                f"run: {err}")
        records = []
        best = None
        if not optimize:  # the information at the first guess: no fit
            best = _AtStart(starts[0], 0.5 * float(np.sum(prob.residual(starts[0]) ** 2)))
            starts = []
        for j, z0 in enumerate(starts):
            try:
                res = least_squares(prob.residual, z0, jac=prob.jacobian, bounds=(0.0, 1.0),
                                    method="trf", x_scale=1.0, max_nfev=nfev, **_LSQ)
            except BrakeMolError as exc:
                if j == 0:
                    raise
                records.append({"start": prob.params(z0), "end": None, "cost": math.inf,
                                "nfev": 0, "status": -1, "error": str(exc)})
                continue
            records.append({"start": prob.params(z0), "end": prob.params(res.x),
                            "cost": float(res.cost), "nfev": int(res.nfev),
                            "status": int(res.status)})
            if best is None or res.cost < best.cost:
                best = res
        # σ not given: estimated from the residuals; with several series the weights are
        # re-estimated and the fit re-run from the optimum until they settle
        estimated = [n for e in exps for n in e.names if n not in e.given]
        for _ in range(4 if estimated else 0):
            change = _estimate_sigma(prob, best.x)
            if len(estimated) + sum(len(e.given) for e in exps) <= 1 or change < 0.05 \
                    or not optimize:
                break
            best = least_squares(prob.residual, best.x, jac=prob.jacobian, bounds=(0.0, 1.0),
                                 method="trf", x_scale=1.0, max_nfev=nfev, **_LSQ)
        out = _result(prob, best, records, prob.x(starts[0]), options, method, wall0)
    except KeyboardInterrupt:
        if prob.pool is not None:
            from .sweep_workers import stop_workers

            stop_workers(prob.pool)
        raise
    finally:
        if prob.pool is not None:
            prob.pool.shutdown(wait=True, cancel_futures=True)
    return out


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


def _result(prob: _Problem, best, records: list, x0: np.ndarray, options: dict, method: str,
            wall0: float) -> IdentificationResult:
    from scipy import stats

    z = np.asarray(best.x, float)
    x = prob.x(z)
    names, p, N = prob.names, len(prob.names), prob.n
    r = prob.residual(z)
    Jz = prob.jacobian(z)
    # the difference quotients checked against a 10x larger step: where they disagree the
    # column is the forward runs' noise divided by the step, not the parameter's effect
    W = np.concatenate([e.w() for e in prob.exps])
    Jz10 = prob.model_jacobian(z, CHECK_FACTOR) / W[:, None]
    n1, n10 = np.linalg.norm(Jz, axis=0), np.linalg.norm(Jz10, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        disagree = np.linalg.norm(Jz - Jz10, axis=0) / np.maximum(n1, n10)
    disagree = np.where(np.maximum(n1, n10) > 0, disagree, 0.0)
    noisy = disagree > NOISE_TOL
    Jz = np.where(noisy[None, :], 0.0, Jz)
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
            why[n] = (f"its effect on the data is below the forward runs' accuracy: the "
                      f"difference quotients at steps h and {CHECK_FACTOR:g}h differ by "
                      f"{100 * disagree[i]:.0f} %")
        elif not math.isfinite(se[i]):
            why[n] = "the data do not determine it (near-singular information)"
        elif se[i] > abs(x[i]):
            why[n] = "error bar larger than |value|"
        else:
            why[n] = ""
    at_bound = {n: bool(z[i] <= 1e-6 or z[i] >= 1 - 1e-6) for i, n in enumerate(names)}
    fitted, resid, sig, est, scenes = [], [], [], [], []
    models = prob.models_at(z)
    for e, m in zip(prob.exps, models):
        fitted.append({n: m[n] for n in e.names})
        resid.append({n: e.data[n] - m[n] for n in e.names})
        sig.append({n: (float(e.sigma[n][0]) if np.all(e.sigma[n] == e.sigma[n][0])
                        else e.sigma[n].copy()) for n in e.names})
        est.append({n: n not in e.given for n in e.names})
        scenes.append(e.scene.replace(**values))
    one = len(prob.exps) == 1
    pick = (lambda v: v[0]) if one else (lambda v: v)
    msg = str(best.message)
    if prob.n_failed:
        msg += f"; {prob.n_failed} forward run(s) failed (first: {prob.errors[0][:120]})"
    opts = dict(options)
    return IdentificationResult(
        names=names, values=values, stderr=stderr,
        interval={n: (values[n] - q * stderr[n], values[n] + q * stderr[n]) for n in names},
        correlation=corr, covariance=cov,
        identifiable={n: not why[n] for n in names}, why=why, at_bound=at_bound,
        singular_values=rel, bounds={n: (float(a), float(b)) for n, a, b in
                                     zip(names, prob.lo, prob.hi)},
        scene=pick(scenes), cost=0.5 * float(r @ r), residuals=pick(resid),
        fitted=pick(fitted), sigma=pick(sig), sigma_estimated=pick(est),
        data=pick([e.data for e in prob.exps]), n_solves=prob.n_solves,
        n_failed=prob.n_failed, n_stopped_early=prob.n_stopped,
        wall_time=time.perf_counter() - wall0, success=bool(best.success), message=msg,
        starts=records, first_guess={n: float(v) for n, v in zip(names, x0)}, method=method,
        options=opts, dof=dof, jacobian=Jx,
        jacobian_check={n: float(d) for n, d in zip(names, disagree)})


# ---------------------------------------------------------------------- command line
def parse_fit(scene: Scene, names: str, bounds: Sequence[str] = ()) -> dict:
    """The ``fit`` of ``brake-mol identify``: ``--fit lambda1,lambda3`` and ``--bounds
    lambda1=0.1:1`` (repeatable; a field without one gets :func:`default_bounds`), checked
    as :func:`fit_bounds` checks them."""
    given = [n.strip() for n in names.split(",") if n.strip()]
    if not given:
        raise SceneError(f"--fit {names!r}: no field names; e.g. --fit lambda1,lambda3")
    seen: set[str] = set()
    for n in given:
        if n in seen:
            raise SceneError(f"--fit {names}: {n} given twice")
        seen.add(n)
    fit: dict[str, Any] = {n: None for n in given}
    for item in bounds:
        if "=" not in item or ":" not in item.split("=", 1)[1]:
            raise SceneError(f"--bounds {item!r}: expected NAME=LO:HI, e.g. --bounds "
                             "lambda1=0.05:1")
        name, rng = (x.strip() for x in item.split("=", 1))
        if name not in fit:
            raise SceneError(f"--bounds {item}: {name} is not in --fit {names}"
                             f"{suggest(name, given)}")
        try:
            lo, hi = (float(x) for x in rng.split(":"))
        except ValueError:
            raise SceneError(f"--bounds {item!r}: expected NAME=LO:HI with two numbers") \
                from None
        fit[name] = (lo, hi)
    return fit_bounds(scene, fit)
