"""The machinery of :func:`brake_mol.identification.fit`: forward runs (in a process pool), the
problem in scaled parameters with its caches, the finite-difference Jacobian and its check,
the least-squares runs, the stopping rule, the σ estimates, and the numerical constants.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from brake_mol.errors import BrakeMolError
from brake_mol.identification.measurements import Measurements
from brake_mol.scene.scene import Scene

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
    from brake_mol.solvers.registry import options_of, resolve_friction

    return options_of(method, resolve_friction(scene))


def _fit_scene(scene: Scene, method: str) -> Scene:
    """``friction="auto"``: the exact inclusion with ida (ω(t) of a stick–slip run is then
    as smooth in the parameters as the switch times), the regularised sign otherwise."""
    if scene.friction != "auto":
        return scene
    return scene.replace(friction="switching" if method == "ida" else "regularised")


def _forward(
    scene: Scene,
    method: str,
    options: dict,
    params: dict,
    t: np.ndarray,
    names: Sequence[str],
    t_eval: np.ndarray | None,
):
    """One forward run with outputs at ``t_eval`` (None: the method's own steps), the
    series picked at the data's times ``t``: (model values {series: array on t} or None,
    error text, stopped early before t[-1], wall time)."""
    from brake_mol.solvers import simulate

    t0 = time.perf_counter()
    try:
        import warnings

        sc = scene.replace(**params)
        opts = dict(options)
        if t_eval is not None:
            opts["t_eval"] = t_eval
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # energy-balance notes: the residuals judge the fit
            sol = simulate(sc, method, **opts)  # Ctrl-C: bm.Interrupted, re-raised below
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
        from brake_mol.errors import tagged_failure

        return None, " ".join(tagged_failure(exc).split()), False, time.perf_counter() - t0


def _forward_task(shared, args: tuple):
    """The executor's task (:mod:`brake_mol.parallel.executor`): one :func:`_forward`."""
    return _forward(*args)


def _warm(warm: list) -> None:
    """A worker's warm-up: the compiled kernels loaded (a short run per experiment)."""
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

    def __init__(
        self,
        experiments: list[_Experiment],
        bounds: dict,
        method: str,
        diff_step: float,
        workers: int,
        speculative: bool,
        verbose: bool,
        pool: ProcessPoolExecutor | None = None,
        jacobian: str = "differences",
    ) -> None:
        self.exps = experiments
        #: the Jacobian from the forward sensitivities (one augmented run per experiment
        #: gives the residuals and the Jacobian), not from difference runs
        self.sensitive = jacobian == "sensitivities"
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
        self.cache: dict[bytes, list] = {}  # z → per experiment (models or None, error)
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
        return [
            (
                self.exps[k].scene,
                self.method,
                self.exps[k].options,
                p,
                self.exps[k].data.t,
                self.exps[k].names,
                self.exps[k].t_eval,
            )
            for k, p in items
        ]

    def run_many(self, items: list[tuple[int, dict]]) -> list:
        """Forward runs of (experiment, params), in the pool when there is one."""
        from brake_mol.parallel.executor import Lost

        tasks = self._tasks(items)
        if self.pool is not None and len(tasks) > 1:
            results = [
                (None, f"lost: {r.why}", False, math.nan) if isinstance(r, Lost) else r
                for r in self.pool.map(_forward_task, tasks)
            ]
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
        parallel in the pool; with the sensitivities each point runs when asked)."""
        if self.sensitive:
            return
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
            self.cache[z.tobytes()] = [(r[0], r[1]) for r in res[j * m : (j + 1) * m]]

    def cost(self, z: np.ndarray) -> float:
        """½ Σ (weighted residual)² at z in the current weights; inf if a run failed."""
        r, failed = self._weighted(z)
        return math.inf if failed else 0.5 * float(r @ r)

    def _sensitive_models(self, z: np.ndarray) -> None:
        """One forward-sensitivity run per experiment at z (:mod:`.sensitive`)."""
        from brake_mol.identification.sensitive import sensitive_models

        sensitive_models(self, z, (1.0, CHECK_FACTOR))

    def _models(self, z: np.ndarray) -> list:
        key = z.tobytes()
        if key not in self.cache and self.sensitive:
            self._sensitive_models(z)
        if key not in self.cache:
            p = self.params(z)
            items = [(k, p) for k in range(len(self.exps))]
            extra = self._steps(z) if self.speculative else []
            res = self.run_many(items + [(k, q) for k, q, _, _ in extra])
            self.cache[key] = [(r[0], r[1]) for r in res[: len(items)]]
            if extra and all(r[0] is not None for r in res[: len(items)]):
                self.jcache[key + repr(1.0).encode()] = self._assemble(
                    z, res[: len(items)], extra, res[len(items) :]
                )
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
        for (k, _p, i, dz), r in zip(steps, results):
            m0 = np.concatenate([base[k][0][n] for n in self.exps[k].names])
            if r[0] is None:
                zz = z.copy()
                zz[i] = np.clip(z[i] - dz, 0.0, 1.0)
                dz = zz[i] - z[i]
                r = self.run_many([(k, self.params(zz))])[0]
                if r[0] is None or dz == 0:
                    continue
            m1 = np.concatenate([r[0][n] for n in self.exps[k].names])
            J[offs[k] : offs[k + 1], i] = (m1 - m0) / dz
        return J

    def model_jacobian(self, z: np.ndarray, factor: float = 1.0) -> np.ndarray:
        if self.sensitive:
            z = np.asarray(z, float)
            base = self._models(z)
            J = self.jcache.get(z.tobytes() + repr(1.0).encode())
            if J is None:
                raise BrakeMolError(
                    f"the Jacobian's run failed: {next(e for m, e in base if m is None)}"
                )
            return J
        key = z.tobytes() + repr(factor).encode()
        if key not in self.jcache:
            base = self._models(z)
            if any(m is None for m, _ in base):
                raise BrakeMolError(
                    f"the Jacobian's base run failed: {next(e for m, e in base if m is None)}"
                )
            steps = self._steps(z, factor)
            self.jcache[key] = self._assemble(
                z, [(m, e) for m, e in base], steps, self.run_many([(k, p) for k, p, _, _ in steps])
            )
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
                raise BrakeMolError(
                    f"identify: {self.consecutive} forward runs failed in a "
                    f"row (at {self._show(z)}); last: {failed}"
                )
        else:
            self.consecutive = 0
            self.big = max(self.big, 10.0 * float(np.max(np.abs(r))))
        if self.verbose:
            print(
                f"identify: {self.n_solves} solves, cost {0.5 * float(r @ r):.6g} at "
                f"{self._show(z)}" + (f" (FAILED: {failed[:80]})" if failed else ""),
                file=sys.stderr,
                flush=True,
            )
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
        if pred < 0.5 * self.stop_step**2 * s2:
            raise _Converged(z)

    def _show(self, z) -> str:
        return ", ".join(f"{n}={v:.6g}" for n, v in self.params(np.asarray(z, float)).items())

    def models_at(self, z) -> list[dict]:
        return [m for m, _ in self._models(np.asarray(z, float))]


class _Converged(Exception):
    """Raised by :meth:`_Problem.converged` to end a least_squares run at ``z``."""

    def __init__(self, z):
        super().__init__("converged")
        self.z = np.array(z, float)
