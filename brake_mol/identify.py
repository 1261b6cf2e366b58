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

The fit ends when the Gauss–Newton step left is below :data:`STOP_STEP` standard errors (a
callback of least_squares; near the optimum the forward runs' noise would otherwise shrink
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
           "fittable_fields", "SINGULAR_TOL", "DEFAULT_RTOL", "CHECK_FACTOR", "NOISE_TOL",
           "STOP_STEP", "ACF_TOL", "WHEEL_GRID"]

#: A relative singular value of the scaled Jacobian below this marks a direction of the
#: parameters that the data do not determine.
SINGULAR_TOL = 1e-8
#: The forward runs' relative tolerance in a fit (difference step sqrt(rtol) = 1e-4).
DEFAULT_RTOL = 1e-8
#: Fields that are not model parameters (the time span of the run).
_NOT_FITTABLE = {"t_end": "the time span of the run, set by the data"}
#: The Jacobian at the optimum is recomputed with steps this many times larger ...
CHECK_FACTOR = 10.0
#: ... and an entry whose two difference quotients differ by more than this fraction is not
#: a derivative (in most of a series: the forward runs' noise, the parameter's effect there
#: below their accuracy; in a few values: a jump crossed by the step); see _check_jacobian
NOISE_TOL = 0.3
#: The fit ends once the Gauss–Newton step left is below this many standard errors ...
STOP_STEP = 0.05
#: ... and an earlier stage of ``stages`` once it is below this many
STAGE_STOP_STEP = 0.5
#: The move of the optimum from n to 2n elements times this is the mesh part of the error
#: (second-order convergence in the element size: the move from n to infinity is 4/3 of it)
MESH_FACTOR = 4.0 / 3.0
#: Residuals whose lag-1 autocorrelation exceeds this are not noise-like
ACF_TOL = 0.5
#: least_squares' termination tolerances: the cost and gradient ones as scipy's; the step
#: one looser (1e-6 of |z|, z in [0, 1]), since near the optimum the forward runs' noise
#: (~rtol) makes trial steps fail and the trust region shrink to xtol before it ends
_LSQ = {"ftol": 1e-8, "xtol": 1e-6, "gtol": 1e-8}
#: Even output times added to the data's when the wheel temperature is measured
WHEEL_GRID = 2000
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
             names: Sequence[str], t_eval: np.ndarray | None):
    """One forward run with outputs at ``t_eval`` (None: the method's own steps), the
    series picked at the data's times ``t``: (model values {series: array on t} or None,
    error text, stopped early before t[-1], wall time)."""
    from .solvers import simulate

    t0 = time.perf_counter()
    try:
        import warnings

        sc = scene.replace(**params)
        opts = dict(options)
        if t_eval is not None:
            opts["t_eval"] = t_eval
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
            scene, method, options, t, names, _ = args
            short = scene.replace(t_end=min(scene.t_end, 1e-3))
            _forward(short, method, options, {}, np.array([short.t_end]), names, None)
        except Exception:  # noqa: BLE001 - a real run will report it
            pass


@dataclass
class _Experiment:
    scene: Scene
    data: Measurements
    names: list[str]
    options: dict
    t_eval: np.ndarray | None  # the runs' output times (data times, + a fine grid for θ_w)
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
                 diff_step: float, workers: int, speculative: bool, verbose: bool,
                 pool: ProcessPoolExecutor | None = None) -> None:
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
        self.pool = pool
        self.cache: dict[bytes, list] = {}      # z → per experiment (models or None, error)
        self.jcache: dict[bytes, np.ndarray] = {}  # z → d(model)/dz, concatenated
        self.n_solves = self.n_failed = self.n_stopped = 0
        self.consecutive = 0
        self.errors: list[str] = []
        self.run_time = 0.0
        self.big = 1e3
        self.stopped = False
        self.stop_step = STOP_STEP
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
                 self.exps[k].names, self.exps[k].t_eval) for k, p in items]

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
    def _weighted(self, z: np.ndarray) -> tuple[np.ndarray, str]:
        """(model − data)/σ at z, and the error of a failed run ('' if none): a failed
        experiment's residuals are all :attr:`big`."""
        out, failed = [], ""
        for e, (m, err) in zip(self.exps, self._models(np.asarray(z, float))):
            if m is None:
                failed = err
                out.append(np.full(e.data.n_values, self.big))
            else:
                out.append((np.concatenate([m[n] for n in e.names]) - e.d) / e.w())
        return np.concatenate(out), failed

    def residual(self, z: np.ndarray) -> np.ndarray:
        """least_squares' residual function (counts consecutive failures, reports)."""
        r, failed = self._weighted(z)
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

    def converged(self, z) -> None:
        """least_squares' callback: stop once the Gauss–Newton step left (within the
        bounds) would move the parameters by less than :data:`STOP_STEP` standard errors,
        i.e. its predicted cost reduction is below ½·STOP_STEP²·s² (s² = 1 with σ given,
        else the residual variance). Without it the fit goes on until the trust region,
        shrunk by trial steps that fail at the forward runs' noise level, reaches xtol."""
        z = np.asarray(z, float)
        key = z.tobytes() + repr(1.0).encode()
        if key not in self.jcache or z.tobytes() not in self.cache:
            return
        r, failed = self._weighted(z)
        if failed:
            return
        J = self.jacobian(z)
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        step = np.clip(z + step, 0.0, 1.0) - z
        pred = 0.5 * float(r @ r) - 0.5 * float(np.sum((r + J @ step) ** 2))
        given = all(n in e.given for e in self.exps for n in e.names)
        s2 = 1.0 if given else float(r @ r) / max(self.n - len(self.names), 1)
        if pred < 0.5 * self.stop_step ** 2 * s2:
            self.stopped = True
            raise StopIteration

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
        mesh = any(math.isfinite(v) for v in self.mesh_error.values())
        rows = [("name", "value", "± stderr", "± mesh" if mesh else "",
                 "95 % interval" + (" (noise + mesh)" if mesh else ""), "identifiable")]
        for n in self.names:
            v, s, m = self.values[n], self.stderr[n], self.mesh_error[n]
            lo, hi = self.interval_total[n]
            ok = "yes" if self.identifiable[n] else f"NO ({self.why[n]})"
            if self.at_bound[n]:
                ok += " [at a bound]"
            rows.append((n, f"{v:.6g}", f"± {s:.3g}", f"± {m:.2g}" if mesh else "",
                         f"[{lo:.6g}, {hi:.6g}]" if math.isfinite(s) else "—", ok))
        widths = [max(len(r[i]) for r in rows) for i in range(5)]
        lines = head + [""] + ["  ".join(c.ljust(w) for c, w in zip(r[:5], widths) if w) +
                               "  " + r[5] for r in rows]
        sig = []
        for k, (d, s, est) in enumerate(zip(datas, self._per(self.sigma),
                                            self._per(self.sigma_estimated))):
            for n in d.names:
                v = s[n]
                val = f"{v:.4g}" if np.ndim(v) == 0 else f"{np.min(v):.3g}..{np.max(v):.3g}"
                sig.append(f"{n}{f' (exp {k + 1})' if len(datas) > 1 else ''} "
                           f"{val}{' (estimated)' if est[n] else ''}")
        lines += ["", "sigma: " + "; ".join(sig)]
        acf = [f"{n}{f' (exp {k + 1})' if len(datas) > 1 else ''} {v:+.2f}"
               for k, row in enumerate(self._per(self.residual_autocorrelation))
               for n, v in row.items()]
        lines.append("residuals, lag-1 autocorrelation: " + "; ".join(acf) +
                     ("" if self.noise_like else
                      f"  — NOT noise-like (> {ACF_TOL:g}): a local minimum (try multistart) "
                      "or model error; the error bars assume independent noise"))
        if len(self.names) > 1:
            C = self.correlation
            pairs = [f"{self.names[i]}/{self.names[j]} " +
                     (f"{C[i, j]:+.3f}" if math.isfinite(C[i, j]) else "—")
                     for i in range(len(self.names)) for j in range(i + 1, len(self.names))]
            lines.append("correlation: " + ", ".join(pairs))
        lines.append("singular values (relative): " +
                     " ".join(f"{s:.3g}" for s in self.singular_values))
        if any(self.nonsmooth.values()):
            lines.append("Jacobian entries left out of the error bars (the quotients at steps "
                         f"h and {CHECK_FACTOR:g}h disagree: a jump of the series crossed by the "
                         "step, or a zero of the derivative): " +
                         ", ".join(f"{n} {k}" for n, k in self.nonsmooth.items() if k))
        if self.n_stopped_early:
            lines.append(f"note: in {self.n_stopped_early} run(s) the wheel stopped before the "
                         "last measured time; ω was taken 0 after the stop")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()

    def plot_fit(self, path: str | Path) -> None:
        """Per measured series: data and fit (top), residuals with ±2σ (bottom)."""
        from .paths import check_figure

        check_figure("plot_fit", path)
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
             stages: int = 1, mesh_check: bool = True, **options: Any) -> IdentificationResult:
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
    pool = None
    counts = {"n_solves": 0, "n_failed": 0, "n_stopped": 0, "errors": []}
    records: list = []
    try:
        if workers > 1:
            pool = ProcessPoolExecutor(
                max_workers=workers, initializer=_init_worker,
                initargs=(os.getpid(), [(e.scene, method, e.options, e.data.t, e.names, None)
                                        for e in exps]))
        z = None
        for j, frac in enumerate(fractions):
            stage = exps if frac == 1.0 else [_truncated(e, frac, p) for e in exps]
            prob = _Problem(stage, bounds, method, step, workers, spec, verbose, pool)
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
                              records, stage_label=j + 1 if len(fractions) > 1 else None)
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
    except KeyboardInterrupt:
        if pool is not None:
            from .sweep_workers import stop_workers

            stop_workers(pool)
        raise
    finally:
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    return out


def _experiment(sc: Scene, d: Measurements, where: str, method: str,
                options: dict) -> _Experiment:
    """One experiment's forward-run setup, checked before any run: the scene (friction
    resolved), the options (no fields, no energy quadratures, no wheel unless its
    temperature is measured), the output times, the first weights."""
    from .solvers.base import check_options, method_info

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


def _fit_stage(prob: _Problem, z0: np.ndarray, multistart: int, seed: int, nfev: int,
               optimize: bool, records: list, stage_label: int | None = None):
    """The fit on one problem: from z0 and ``multistart`` Latin-hypercube points (the best
    kept), then the weights of the series without σ re-estimated at the optimum and the
    fit re-run until they settle (with several series). Appends a record per start."""
    p = len(prob.names)
    starts = [z0]
    if multistart:
        from scipy.stats import qmc

        starts += list(qmc.LatinHypercube(d=p, seed=seed).random(multistart))
    best = None
    if not optimize:  # the information at the first guess: no fit
        best = _AtStart(z0, 0.5 * float(np.sum(prob._weighted(z0)[0] ** 2)))
    for j, z in enumerate(starts if optimize else []):
        try:
            res = _solve(prob, np.asarray(z, float), nfev)
        except BrakeMolError as exc:
            if j == 0:
                raise
            records.append({"start": prob.params(z), "end": None, "cost": math.inf,
                            "nfev": 0, "status": -1, "error": str(exc), "stage": stage_label})
            continue
        records.append({"start": prob.params(z), "end": prob.params(res.x),
                        "cost": float(res.cost), "nfev": int(res.nfev),
                        "status": int(res.status), "stage": stage_label})
        if best is None or res.cost < best.cost:
            best = res
    # σ not given: estimated from the residuals; with several series the weights are
    # re-estimated and the fit re-run from the optimum until they settle
    exps = prob.exps
    estimated = [n for e in exps for n in e.names if n not in e.given]
    for _ in range(4 if estimated else 0):
        change = _estimate_sigma(prob, best.x)
        if len(estimated) + sum(len(e.given) for e in exps) <= 1 or change < 0.05 \
                or not optimize:
            break
        best = _solve(prob, best.x, nfev)
    return best


def _solve(prob: _Problem, z0: np.ndarray, nfev: int):
    """One least_squares run from z0 (trf, bounds [0, 1]); a stop by :meth:`_Problem.converged`
    counts as success."""
    from scipy.optimize import least_squares

    prob.stopped = False
    res = least_squares(prob.residual, z0, jac=prob.jacobian, bounds=(0.0, 1.0), method="trf",
                        x_scale=1.0, max_nfev=nfev, callback=prob.converged, **_LSQ)
    if prob.stopped:
        res.success = True
        res.message = (f"the Gauss-Newton step left is below {prob.stop_step:g} "
                       "standard errors")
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
        for n in e.names:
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
    dm = np.concatenate([(fine[k][0][n] - coarse[k][n]) / e.sigma[n]
                         for k, e in enumerate(prob.exps) for n in e.names])
    if not np.any(keep):
        return np.full(p, np.nan)
    shift_rel = -(V[:, keep] / S[keep]) @ (U[:, keep].T @ dm)
    return MESH_FACTOR * np.abs(shift_rel * typ)


def _result(prob: _Problem, best, records: list, x0: np.ndarray, options: dict, method: str,
            wall0: float, mesh_check: bool = True) -> IdentificationResult:
    from scipy import stats

    z = np.asarray(best.x, float)
    x = prob.x(z)
    names, p, N = prob.names, len(prob.names), prob.n
    r, _ = prob._weighted(z)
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
    total = np.sqrt(se ** 2 + np.where(np.isfinite(mesh), mesh, 0.0) ** 2)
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
                      f"difference quotients at steps h and {CHECK_FACTOR:g}h agree on "
                      f"{100 * agree[i]:.0f} % of the values; tighten rtol to resolve it")
        elif not math.isfinite(se[i]):
            why[n] = "the data do not determine it (near-singular information)"
        elif se[i] > abs(x[i]):
            why[n] = "error bar larger than |value|"
        elif total[i] > abs(x[i]):
            why[n] = "error bar (noise and mesh) larger than |value|"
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
    acf = []
    for e, res_e in zip(prob.exps, resid):
        row = {}
        for n in e.names:
            u = res_e[n] / e.sigma[n]
            u = u - u.mean()
            den = float(u @ u)
            row[n] = float(u[1:] @ u[:-1]) / den if den > 0 else 0.0
        acf.append(row)
    noise_like = all(v <= ACF_TOL for row in acf for v in row.values())
    one = len(prob.exps) == 1
    pick = (lambda v: v[0]) if one else (lambda v: v)
    msg = str(best.message)
    if prob.n_failed:
        msg += f"; {prob.n_failed} forward run(s) failed (first: {prob.errors[0][:120]})"
    opts = dict(options)
    return IdentificationResult(
        names=names, values=values, stderr=stderr,
        interval={n: (values[n] - q * stderr[n], values[n] + q * stderr[n]) for n in names},
        mesh_error={n: float(m) for n, m in zip(names, mesh)},
        total_error={n: float(t) for n, t in zip(names, total)},
        interval_total={n: (values[n] - q * float(t), values[n] + q * float(t))
                        for n, t in zip(names, total)},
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
        options=opts, dof=dof, jacobian=Jx, residual_autocorrelation=pick(acf),
        noise_like=noise_like,
        jacobian_check={n: float(a) for n, a in zip(names, agree)},
        nonsmooth={n: int(d) for n, d in zip(names, dropped)})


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
