"""θ̂_k ∂F/∂θ_k of every parameter in one compiled call (:mod:`.forward`): the perturbed
systems' residuals on their stencils, summed in numba rather than called one by one from
Python (2m residuals per residual of the augmented DAE).

It serves the paper's friction law when the perturbed systems differ from the base only in
their parameter records, λ and p* (the matrices, meshes and index arrays the same); any
other case (a user's law, a p* or device temperature that varies in time, a parameter that
changes a matrix) takes the Python path of :class:`~.forward.ForwardSystem`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from brake_mol.solvers.quasi_static import qs_residual
from brake_mol.solvers.residual import residual as full_residual

__all__ = ["Stencil"]


@nb.njit(cache=True)
def qs_stencil(t, y, yp, out, work, ks, whs, js, pstars, P, Lam, Mt, Kt, wint, iu, ith,
               energy, drive_t, drive_w):  # fmt: skip
    """out[k] = Σ w F_j(t, y, y') over the stencil entries (k, w, j) (quasi-static beam)."""
    out[:, :] = 0.0
    for i in range(ks.size):
        j = js[i]
        qs_residual(t, y, yp, work, pstars[j], P[j : j + 1], Lam[j], Mt, Kt, wint, iu, ith,
                    energy, drive_t, drive_w)  # fmt: skip
        k, w = ks[i], whs[i]
        for q in range(work.size):
            out[k, q] += w * work[q]


@nb.njit(cache=True)
def full_stencil(t, y, yp, out, work, ks, whs, js, pstars, P, Lam, Mb, Kb, Mt, Kt, wint, iu,
                 iv, ith, iq, iz, head, energy, drive_t, drive_w):  # fmt: skip
    """As :func:`qs_stencil` for the full beam's residual."""
    out[:, :] = 0.0
    for i in range(ks.size):
        j = js[i]
        full_residual(t, y, yp, work, pstars[j], P[j : j + 1], Lam[j], Mb, Kb, Mt, Kt, wint,
                      iu, iv, ith, iq, iz, head, energy, drive_t, drive_w)  # fmt: skip
        k, w = ks[i], whs[i]
        for q in range(work.size):
            out[k, q] += w * work[q]


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and bool(np.array_equal(a, b))
    return a == b


class Stencil:
    """The compiled stencil of a :class:`~.forward.ForwardSystem`, or None from
    :meth:`build` when its case needs the Python path (module docstring)."""

    def __init__(self, kernel, entries, P, Lam, pstars, rest, n) -> None:
        self.kernel = kernel
        self.table = None
        self.ks = np.array([e[0] for e in entries], dtype=np.int64)
        self.whs = np.array([e[1] for e in entries], dtype=float)
        self.js = np.array([e[2] for e in entries], dtype=np.int64)
        self.P, self.Lam, self.pstars, self.rest = P, Lam, pstars, rest
        self.work = np.zeros(n)

    @classmethod
    def build(cls, base, stencil, n):
        """``stencil`` [(k, w/h, bound or None)] of :class:`~.forward.ForwardSystem`."""
        from brake_mol.solvers.ida import IDASystem
        from brake_mol.solvers.quasi_static import QuasiStaticSystem
        from brake_mol.solvers.switching import SwitchingSystem

        systems = [base] + [b[4] for _, _, b in stencil if b is not None]
        if type(base) is QuasiStaticSystem:
            kernel, args_of = qs_stencil, (lambda s: s.args)
        elif type(base) in (IDASystem, SwitchingSystem):  # the records carry the mode
            kernel, args_of = full_stencil, (lambda s: s.residual_args)
        else:
            return None
        from brake_mol.scene.piecewise import PiecewiseLinear

        tables = all(isinstance(s.scene.p_star, PiecewiseLinear) for s in systems)
        for s in systems:
            if type(s) is not type(base) or s.scene.friction_law is not None:
                return None
            if not (isinstance(s.scene.p_star, float) or tables) or s.device_varies:
                return None
            a, b = args_of(s)[1:], args_of(base)[1:]  # after λ
            if len(a) != len(b) or not all(_same(x, z) for x, z in zip(a, b)):
                return None
            if s.params.dtype != base.params.dtype or s.params.size != 1:
                return None
        P = np.concatenate([s.params for s in systems])
        Lam = np.array([np.asarray(args_of(s)[0], dtype=float) for s in systems])
        if tables:  # p*(t) tables on one grid (a schedule's knots): interpolated per call
            grid = np.asarray(systems[0].scene.p_star.t, dtype=float)
            if not all(np.array_equal(np.asarray(s.scene.p_star.t, float), grid) for s in systems):
                return None
            pstars = np.zeros(len(systems))
            table = (grid, np.array([np.asarray(s.scene.p_star.values, float) for s in systems]))
        else:
            pstars, table = np.array([float(s.scene.p_star) for s in systems]), None
        entries, j = [], 0
        for k, wh, bound in stencil:
            if bound is None:
                entries.append((k, wh, 0))
            else:
                j += 1
                entries.append((k, wh, j))
        out = cls(kernel, entries, P, Lam, pstars, tuple(args_of(base)[1:]), n)
        out.table = table
        return out

    def _pstars_at(self, t: float) -> None:
        """Every system's p*(t) as ``np.interp`` gives it (Scene.p_star_value), one segment
        for all: the tables differ in their values only (one np.interp per system cost a
        third of a 6-knot design's sensitivity run)."""
        grid, V = self.table
        if t <= grid[0]:
            self.pstars[:] = V[:, 0]
        elif t >= grid[-1]:
            self.pstars[:] = V[:, -1]
        else:
            k = int(np.searchsorted(grid, t, side="right")) - 1
            slope = (V[:, k + 1] - V[:, k]) / (grid[k + 1] - grid[k])
            self.pstars[:] = slope * (t - grid[k]) + V[:, k]

    def __call__(self, t, y, yp, out) -> None:
        if self.table is not None:
            self._pstars_at(t)
        self.kernel(t, y, yp, out, self.work, self.ks, self.whs, self.js, self.pstars, self.P,
                    self.Lam, *self.rest)  # fmt: skip


@nb.njit(cache=True)
def csc_products(A, B, indices, indptr, S, SP, out):
    """out[k] = A S[k] + B SP[k] for every row k (A, B on one compressed-column pattern)."""
    m = S.shape[0]
    out[:, :] = 0.0
    for j in range(indptr.size - 1):
        for k in range(m):
            s, sp = S[k, j], SP[k, j]
            for p in range(indptr[j], indptr[j + 1]):
                out[k, indices[p]] += A[p] * s + B[p] * sp
