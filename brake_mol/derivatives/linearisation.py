"""How a base system's Jacobian is reached for its sensitivities (:mod:`.forward`): the
Newton matrix J = F_y + c_j F_y' on a pattern, and F_y s + F_y' s' for every parameter.

* :class:`_Dense`: the quasi-static beam's dense analytic Jacobian (its arrow pattern for the
  sparse solver);
* :class:`_Sparse`: the full beam's analytic Jacobian on its compressed-column pattern;
* :class:`_Differences`: a beam without one (the modal beam): differences on its band.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from brake_mol.derivatives.stencil import csc_products
from brake_mol.solvers.residual import readonly

__all__ = ["linearisation"]


class _Dense:
    """The quasi-static beam's dense analytic Jacobian."""

    kind = "dense"

    def __init__(self, system) -> None:
        self.system = system
        n = system.size
        self.n = n
        self._J = np.zeros((n, n))
        self._const = isinstance(system.scene.p_star, float)

    def _fill(self, t, y, yp, cj, JJ) -> None:
        s = self.system
        s.device_at(t)
        ps = s.scene.p_star if self._const else s.pstar(t)
        s.jacobian_kernel(t, y, yp, cj, JJ, ps, s.params, *s.args)

    def state_jacobian(self, t, y, yp):
        """F_y at (t, y, y'), in a buffer reused by the next call."""
        self._fill(t, y, yp, 0.0, self._J)
        return self._J

    def newton(self, t, y, yp, cj):
        J = np.zeros((self.n, self.n))
        self._fill(t, y, yp, cj, J)
        return J

    def sensitivity_products(self, A, B, S, SP, out, tmp) -> None:
        """out[k] = A S[k] + B SP[k]."""
        np.matmul(S, A.T, out=out)
        np.matmul(SP, B.T, out=tmp)
        out += tmp

    def sensitivity_residual(self, t, y, yp, S, SP, B, out, tmp) -> None:
        """out[k] = F_y S[k] + F_y' SP[k] at (t, y, y')."""
        self.sensitivity_products(self.state_jacobian(t, y, yp), B, S, SP, out, tmp)

    def structure(self, y0, yp0) -> None:
        """The Newton matrix's pattern (for the sparse solver on the augmented system): the
        nonzeros at the initial state and at a perturbed one, the rows of the friction
        terms across every unknown they may touch, and the diagonal."""
        s = self.system
        rng = np.random.default_rng(0)
        mask = np.eye(self.n, dtype=bool)
        for y, yp in ((y0, yp0), (y0 + 1e-3 * rng.standard_normal(y0.size), yp0)):
            mask |= self.newton(0.0, readonly(y), readonly(yp), 1.0) != 0.0
        rows = [0, 1, s.iu, int(s.ith[0])]
        cols = np.concatenate([[0, 1, s.iu], s.ith])
        mask[np.ix_(rows, cols)] = True
        self.pattern = sp.csc_matrix(mask.astype(float))
        self.pattern.sort_indices()
        P = self.pattern
        self._rows = P.indices.astype(np.int64)
        self._cols = np.repeat(np.arange(self.n), np.diff(P.indptr)).astype(np.int64)

    def newton_data(self, t, y, yp, cj):
        """The Newton matrix's entries on :meth:`structure`'s pattern (compressed columns)."""
        J = self.newton(t, y, yp, cj)
        return J[self._rows, self._cols]


class _Sparse:
    """The full beam's analytic Jacobian on its compressed-column pattern."""

    kind = "sparse"

    def __init__(self, system) -> None:
        self.system = system
        self.n = system.layout.size
        P = system.pattern
        self.indices, self.indptr = P.indices.astype(np.int64), P.indptr.astype(np.int64)
        self._data = np.zeros(P.nnz)

    def state_jacobian(self, t, y, yp):
        self.system.device_at(t)
        self.system.jacobian(t, y, 0.0, self._data)
        return self._data

    def newton(self, t, y, yp, cj):
        data = np.zeros(self._data.size)
        self.system.device_at(t)
        self.system.jacobian(t, y, cj, data)
        return data

    @property
    def pattern(self):
        return self.system.pattern

    def structure(self, y0, yp0) -> None:
        pass

    def newton_data(self, t, y, yp, cj):
        return self.newton(t, y, yp, cj)

    def sensitivity_residual(self, t, y, yp, S, SP, B, out, tmp) -> None:
        csc_products(self.state_jacobian(t, y, yp), B, self.indices, self.indptr, S, SP, out)

    def to_matrix(self, data):
        """The compressed-column matrix of entries ``data`` on the pattern."""
        P = self.system.pattern
        return sp.csc_matrix((data, P.indices, P.indptr), shape=P.shape)


class _Differences:
    """A beam without an analytic Jacobian (the modal beam): F_y s + F_y' s' as a central
    difference of the residual along (s, s') (two residuals per parameter, ~1e-10 of the
    terms), the Newton matrix by difference quotients on its band (2b + 1 residuals, the
    columns grouped as SUNDIALS' band DQ groups them)."""

    kind = "sparse"

    def __init__(self, system) -> None:
        self.system = system
        self.n = n = system.size
        b = int(system.bandwidth)
        rows, cols = [], []
        for j in range(n):
            lo, hi = max(0, j - b), min(n, j + b + 1)
            rows.append(np.arange(lo, hi))
            cols.append(np.full(hi - lo, j))
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        self.pattern = sp.csc_matrix((np.ones(rows.size), (rows, cols)), shape=(n, n))
        self.pattern.sort_indices()
        P = self.pattern
        self._rows = P.indices.astype(np.int64)
        self._cols = np.repeat(np.arange(n), np.diff(P.indptr)).astype(np.int64)
        self._b = b
        self._scale = system.scales()
        self._scale[~np.isfinite(self._scale)] = 1.0
        self._r0, self._r1, self._r2 = np.zeros(n), np.zeros(n), np.zeros(n)

    def structure(self, y0, yp0) -> None:
        pass

    def newton(self, t, y, yp, cj):
        n, b = self.n, self._b
        y, yp = np.array(y), np.array(yp)
        self.system.residual(t, y, yp, self._r0)
        data = np.zeros(self._rows.size)
        out = {}
        for g in range(min(2 * b + 1, n)):
            cols = np.arange(g, n, 2 * b + 1)
            d = 1.5e-8 * np.maximum(np.abs(y[cols]), self._scale[cols])
            y2, yp2 = y.copy(), yp.copy()
            y2[cols] += d
            yp2[cols] += cj * d
            self.system.residual(t, y2, yp2, self._r1)
            diff = self._r1 - self._r0
            for j, dj in zip(cols, d):
                lo, hi = max(0, j - b), min(n, j + b + 1)
                out[j] = (lo, diff[lo:hi] / dj)
        P = self.pattern
        for j in range(n):
            lo, col = out[j]
            a, z = P.indptr[j], P.indptr[j + 1]
            data[a:z] = col[self._rows[a:z] - lo]
        return data

    def newton_data(self, t, y, yp, cj):
        return self.newton(t, y, yp, cj)

    def to_matrix(self, data):
        """The compressed-column matrix of entries ``data`` on the band pattern."""
        P = self.pattern
        return sp.csc_matrix((data, P.indices, P.indptr), shape=P.shape)

    def sensitivity_residual(self, t, y, yp, S, SP, B, out, tmp) -> None:
        """out[k] = F_y S[k] + F_y' SP[k]: a central difference along (S[k], SP[k]), the
        step moving the state by ~6e-6 of its size (eps^(1/3): truncation and rounding
        balanced, ~1e-11 of the terms), whatever the sensitivity's size (through stick–slip
        it grows to 1e4 of the state, and a fixed step left noise above a tight Newton
        tolerance)."""
        size = max(float(np.max(np.abs(y))), 1.0)
        for k in range(S.shape[0]):
            eps = 6e-6 * size / max(float(np.max(np.abs(S[k]))), 1e-300)
            self.system.residual(t, y + eps * S[k], yp + eps * SP[k], self._r1)
            self.system.residual(t, y - eps * S[k], yp - eps * SP[k], self._r2)
            out[k] = (self._r1 - self._r2) / (2.0 * eps)


def linearisation(system):
    """The Jacobian access of a base system: dense (quasi-static), sparse (full)."""
    if hasattr(system, "jacobian_kernel") and hasattr(system, "args"):
        return _Dense(system)
    if hasattr(system, "pattern") and hasattr(system, "jacobian"):
        return _Sparse(system)
    if hasattr(system, "bandwidth"):
        return _Differences(system)
    raise NotImplementedError(type(system).__name__)
