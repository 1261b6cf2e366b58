"""The machinery of :func:`brake_mol.identify`: forward runs (in a process pool), the
problem in scaled parameters with its caches, the finite-difference Jacobian and its check,
the least-squares runs, the stopping rule, the σ estimates, and the numerical constants.
"""
from __future__ import annotations

import math
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .errors import BrakeMolError
from .measurements import Measurements
from .scene import Scene


#: A relative singular value of the scaled Jacobian below this marks a direction of the
#: parameters that the data do not determine.
SINGULAR_TOL = 1e-8
#: The forward runs' relative tolerance in a fit (difference step sqrt(rtol) = 1e-4).
DEFAULT_RTOL = 1e-8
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
    """A local pool's worker: dies with the fit, leaves Ctrl-C to it, kernels loaded."""
    from .sweep_workers import _die_with_parent

    _die_with_parent(owner)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _warm(warm)


def _warm(warm: list) -> None:
    """Load the compiled kernels (a short run per experiment)."""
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
        self.stop_step = STOP_STEP
        self.residual_calls = self.jac_calls = 0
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

    def prefetch(self, zs) -> None:
        """The forward runs of every point of ``zs`` not in the cache, in one batch (in
        parallel in the pool)."""
        todo, seen = [], set()
        for z in zs:
            z = np.asarray(z, float)
            key = z.tobytes()
            if key not in self.cache and key not in seen:
                seen.add(key)
                todo.append(z)
        if not todo:
            return
        items = [(k, self.params(z)) for z in todo for k in range(len(self.exps))]
        res = self.run_many(items)
        m = len(self.exps)
        for j, z in enumerate(todo):
            self.cache[z.tobytes()] = [(r[0], r[1]) for r in res[j * m:(j + 1) * m]]

    def cost(self, z: np.ndarray) -> float:
        """½ Σ (weighted residual)² at z in the current weights; inf if a run failed."""
        r, failed = self._weighted(z)
        return math.inf if failed else 0.5 * float(r @ r)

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
        self.residual_calls += 1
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

    def jacobian_or_stop(self, z: np.ndarray) -> np.ndarray:
        """least_squares' Jacobian: :meth:`jacobian`, and at every accepted point after the
        first (trf evaluates the Jacobian once per accepted step) the convergence test
        :meth:`converged`. In the Jacobian rather than a ``callback``: the same stop on
        every scipy (least_squares has no ``callback`` before scipy 1.16)."""
        J = self.jacobian(z)
        self.jac_calls += 1
        if self.jac_calls > 1:
            self.converged(z)
        return J

    def converged(self, z) -> None:
        """The stop of a fit: once the Gauss–Newton step left (within the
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
            raise _Converged(z)

    def _show(self, z) -> str:
        return ", ".join(f"{n}={v:.6g}" for n, v in self.params(np.asarray(z, float)).items())

    def models_at(self, z) -> list[dict]:
        return [m for m, _ in self._models(np.asarray(z, float))]


def _fit_stage(prob: _Problem, z0: np.ndarray, multistart: int, seed: int, nfev: int,
               optimize: bool, records: list, stage_label: int | None = None,
               profile: bool = False):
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
    from scipy.optimize import least_squares

    from scipy.optimize import OptimizeResult

    prob.jac_calls = 0
    n0 = prob.residual_calls
    try:
        res = least_squares(prob.residual, z0, jac=prob.jacobian_or_stop, bounds=(0.0, 1.0),
                            method="trf", x_scale=1.0, max_nfev=nfev, **_LSQ)
    except _Converged as stop:
        z = np.asarray(stop.z, float)
        r, _ = prob._weighted(z)
        res = OptimizeResult(x=z, cost=0.5 * float(r @ r), fun=r, jac=prob.jacobian(z),
                             nfev=prob.residual_calls - n0, njev=prob.jac_calls, status=1,
                             success=True,
                             message=f"the Gauss-Newton step left is below "
                                     f"{prob.stop_step:g} standard errors")
    return res


class _Converged(Exception):
    """Raised by :meth:`_Problem.converged` to end a least_squares run at ``z``."""

    def __init__(self, z):
        super().__init__("converged")
        self.z = np.array(z, float)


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
