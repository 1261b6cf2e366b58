"""Q1 finite elements on a structured cylindrical grid (rings × sectors × layers), SPEC §5.

The grid is a tensor product of 1-D grids in r, φ (uniform, periodic) and x, and every matrix
of the wheel's heat equation is a sum of Kronecker products of 1-D P1 matrices (with the
weights r or 1/r of the cylindrical volume element). Nodes are numbered (i_r, j_φ, k_x) with
x fastest. Two consequences are used here:

* products with M and A are sweeps of tridiagonal 1-D matrices along each axis (numba), far
  cheaper than a 3-D sparse product;
* the 1-D φ matrices are circulant, so a discrete Fourier transform in φ splits
  (a M + b A) z = f into one SPD band system in (r, x) per Fourier mode (half-bandwidth
  n_x + 1), factorised by LDLᵀ once per (a, b) — an exact solve in O(N log n_φ).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import scipy.sparse as sp

from brake_mol.fem.banded import ldl_factor_into, to_lower_band

__all__ = [
    "p1_matrices",
    "lumped_mix",
    "circulant_eigenvalues",
    "tridiagonal",
    "kron3_apply",
    "FourierBandSolver",
    "flush_subnormal",
]


def p1_matrices(nodes: np.ndarray, weight=None, periodic: bool = False):
    """1-D P1 mass ∫N_a N_b w and stiffness ∫N_a' N_b' w (2-point Gauss, exact for w linear).

    With ``periodic`` the nodes are angles on [0, 2π) and the last element closes the circle.
    """
    n = nodes.size
    ext = np.concatenate([nodes, [nodes[0] + 2 * np.pi]]) if periodic else nodes
    h = np.diff(ext)
    ne = h.size
    g = np.array([0.5 - 0.5 / math.sqrt(3), 0.5 + 0.5 / math.sqrt(3)])
    rows, cols, mv, kv = [], [], [], []
    for q in g:
        xq = ext[:ne] + q * h
        wq = np.ones(ne) if weight is None else weight(xq)
        N = (1 - q, q)
        dN = (-1.0 / h, 1.0 / h)
        for a in range(2):
            for b in range(2):
                rows.append(np.arange(ne) + a)
                cols.append(np.arange(ne) + b)
                mv.append(0.5 * h * wq * N[a] * N[b])
                kv.append(0.5 * h * wq * dN[a] * dN[b])
    r = np.concatenate(rows) % n
    c = np.concatenate(cols) % n
    M = sp.csr_matrix((np.concatenate(mv), (r, c)), shape=(n, n))
    K = sp.csr_matrix((np.concatenate(kv), (r, c)), shape=(n, n))
    return M, K


def lumped_mix(M, lumping: float):
    """(1 − c) M + c diag(row sums of M), c = ``lumping`` ∈ [0, 1]: consistent (0), mixed
    (½) or lumped (1) 1-D mass. Row sums keep ∫ v dx exact for every c."""
    M = sp.csr_matrix(M)
    if lumping == 0.0:
        return M
    return sp.csr_matrix((1 - lumping) * M + lumping * sp.diags(np.asarray(M.sum(axis=1)).ravel()))


def tridiagonal(A, periodic: bool = False) -> np.ndarray:
    """(3, n) storage of a tridiagonal matrix: A[i, i−1], A[i, i], A[i, i+1]; with
    ``periodic`` the indices wrap (corner entries kept, n ≥ 3), else the ends are zero."""
    A = sp.csr_matrix(A)
    n = A.shape[0]
    if periodic and n < 3:
        raise ValueError("a periodic tridiagonal matrix needs n >= 3")
    i = np.arange(n)
    lo, hi = (i - 1) % n, (i + 1) % n
    T = np.zeros((3, n))
    T[1] = A.diagonal()
    T[0] = np.asarray(A[i, lo]).ravel()
    T[2] = np.asarray(A[i, hi]).ravel()
    if not periodic:
        T[0, 0] = 0.0
        T[2, n - 1] = 0.0
    B = (
        sp.diags(T[1])
        + sp.csr_matrix((T[0], (i, lo)), shape=(n, n))
        + sp.csr_matrix((T[2], (i, hi)), shape=(n, n))
    )
    if abs(A - B).max() > 1e-14 * max(abs(A).max(), 1e-300):
        raise ValueError("matrix is not (periodic) tridiagonal")
    return T


@nb.njit(cache=True)
def kron3_apply(a, v, b, w, Mr, Ar, Kr_phi, Mp, Kp, Mx, Ax, shape, out, t1, t2, t3):
    """out = a (Mr⊗Mp⊗Mx) v + b [(Ar⊗Mp⊗Mx) + (Kr_phi⊗Kp⊗Mx) + (Mr⊗Mp⊗Ax)] w.

    All 1-D factors are (3, n) tridiagonal arrays (:func:`tridiagonal`); Mp, Kp periodic.
    t1, t2, t3 are work arrays of the full size. This is M v' + A w of the wheel's heat
    equation with a = b = 1 (residual), or (c_j M + A) v with v = w (Newton products).
    """
    nr, nph, nx = shape[0], shape[1], shape[2]
    # 1) along x: t1 = Mx w, t2 = a Mx v + b Ax w
    for ij in range(nr * nph):
        o = ij * nx
        for k in range(nx):
            mw = Mx[1, k] * w[o + k]
            mv = Mx[1, k] * v[o + k]
            aw = Ax[1, k] * w[o + k]
            if k > 0:
                mw += Mx[0, k] * w[o + k - 1]
                mv += Mx[0, k] * v[o + k - 1]
                aw += Ax[0, k] * w[o + k - 1]
            if k < nx - 1:
                mw += Mx[2, k] * w[o + k + 1]
                mv += Mx[2, k] * v[o + k + 1]
                aw += Ax[2, k] * w[o + k + 1]
            t1[o + k] = mw
            t2[o + k] = a * mv + b * aw
    # 2) along φ (periodic): t3 = Mp t2, then t2 ← Kp t1, t1 ← Mp t1
    for i in range(nr):
        base = i * nph * nx
        for j in range(nph):
            jm = j - 1 if j > 0 else nph - 1
            jp = j + 1 if j < nph - 1 else 0
            o, om, op = base + j * nx, base + jm * nx, base + jp * nx
            for k in range(nx):
                t3[o + k] = Mp[0, j] * t2[om + k] + Mp[1, j] * t2[o + k] + Mp[2, j] * t2[op + k]
        for j in range(nph):
            jm = j - 1 if j > 0 else nph - 1
            jp = j + 1 if j < nph - 1 else 0
            o, om, op = base + j * nx, base + jm * nx, base + jp * nx
            for k in range(nx):
                out[o + k] = Kp[0, j] * t1[om + k] + Kp[1, j] * t1[o + k] + Kp[2, j] * t1[op + k]
        for j in range(nph):
            jm = j - 1 if j > 0 else nph - 1
            jp = j + 1 if j < nph - 1 else 0
            o, om, op = base + j * nx, base + jm * nx, base + jp * nx
            for k in range(nx):
                t2[o + k] = Mp[0, j] * t1[om + k] + Mp[1, j] * t1[o + k] + Mp[2, j] * t1[op + k]
    # now t2 = Mp Mx w, out = Kp Mx w, t3 = Mp (a Mx v + b Ax w)
    # 3) along r: result = Mr t3 + b (Ar t2 + Kr_phi out)
    plane = nph * nx
    for i in range(nr):
        o = i * plane
        for m in range(plane):
            s = Mr[1, i] * t3[o + m] + b * (Ar[1, i] * t2[o + m] + Kr_phi[1, i] * out[o + m])
            t1[o + m] = s
        if i > 0:
            om = o - plane
            for m in range(plane):
                t1[o + m] += Mr[0, i] * t3[om + m] + b * (
                    Ar[0, i] * t2[om + m] + Kr_phi[0, i] * out[om + m]
                )
        if i < nr - 1:
            op = o + plane
            for m in range(plane):
                t1[o + m] += Mr[2, i] * t3[op + m] + b * (
                    Ar[2, i] * t2[op + m] + Kr_phi[2, i] * out[op + m]
                )
    for m in range(nr * plane):
        out[m] = t1[m]


@nb.njit(cache=True)
def _factor_modes(lam_mass, lam_m, lam_k, a, b, Bm, Ba, Bk, work, L, D, LT):
    """LDLᵀ of a lmass Bm + b (lm Ba + lk Bk) for every Fourier mode (band storage);
    LT[m, i, k] = L_m[i, i − k] is the row-wise copy the solves read."""
    for m in range(lam_m.size):
        for r in range(Bm.shape[0]):
            for i in range(Bm.shape[1]):
                work[r, i] = a * lam_mass[m] * Bm[r, i] + b * (
                    lam_m[m] * Ba[r, i] + lam_k[m] * Bk[r, i]
                )
        ldl_factor_into(work, L[m], D[m])
        for r in range(Bm.shape[0]):
            for i in range(r, Bm.shape[1]):
                LT[m, i, r] = L[m, r, i - r]


@nb.njit(cache=True)
def _solve_modes(Z, LT, D, x):
    """Solve every mode's band system for the real and imaginary parts at once, in place.

    Serial on purpose: numba's threads (OpenMP, spinning after each parallel region) ran
    2.5× faster alone but 12× slower inside the time loop on this shared 2-core machine.

    Z: (n_r, n_modes, n_x, 2) the φ-transformed right side (a float view of the complex
    array); x: (n, 2) work array. LT[m, i, k] = L_m[i, i − k] (unit lower band factor), D[m] its D.
    """
    nr, nm, nx = Z.shape[0], Z.shape[1], Z.shape[2]
    n = nr * nx
    bw = LT.shape[2] - 1
    for m in range(nm):
        for i in range(nr):
            for k in range(nx):
                x[i * nx + k, 0] = Z[i, m, k, 0]
                x[i * nx + k, 1] = Z[i, m, k, 1]
        L = LT[m]
        for i in range(n):  # forward: L y = f
            s0 = x[i, 0]
            s1 = x[i, 1]
            for k in range(1, min(bw, i) + 1):
                l = L[i, k]
                s0 -= l * x[i - k, 0]
                s1 -= l * x[i - k, 1]
            x[i, 0] = s0
            x[i, 1] = s1
        for i in range(n):
            d = 1.0 / D[m, i]
            x[i, 0] *= d
            x[i, 1] *= d
        for i in range(n - 1, -1, -1):  # backward: Lᵀ z = y (column i of Lᵀ is row i of L)
            s0 = x[i, 0]
            s1 = x[i, 1]
            for k in range(1, min(bw, i) + 1):
                l = L[i, k]
                x[i - k, 0] -= l * s0
                x[i - k, 1] -= l * s1
        for i in range(nr):
            for k in range(nx):
                Z[i, m, k, 0] = x[i * nx + k, 0]
                Z[i, m, k, 1] = x[i * nx + k, 1]


@nb.njit(cache=True)
def flush_subnormal(x, tiny=1e-200):
    """Set |x_i| < tiny to zero, in place. Heat diffusing away from the patch leaves values
    that decay into the subnormal range, where every floating-point operation is ~30× slower
    (measured: kron3_apply 0.3 → 10 ms on 23k unknowns)."""
    for i in range(x.size):
        if abs(x[i]) < tiny:
            x[i] = 0.0


def circulant_eigenvalues(n_phi: int, lumping: float = 0.0):
    """Eigenvalues of the periodic P1 φ matrices for the rfft modes m = 0 … n_φ/2: the mass
    Mp, the time-derivative mass (1 − c) Mp + c lump(Mp) and the stiffness Kp."""
    dphi = 2 * np.pi / n_phi
    c = np.cos(2 * np.pi * np.arange(n_phi // 2 + 1) / n_phi)
    lam_m = dphi / 6 * (4 + 2 * c)
    return lam_m, (1 - lumping) * lam_m + lumping * dphi, (2 - 2 * c) / dphi


class FourierBandSolver:
    """Exact solve of (a M + b A) z = f for M = Mr_c⊗Mp_c⊗Mx_c and A = Ar⊗Mp⊗Mx_c +
    Kr_φ⊗Kp⊗Mx_c + Mr⊗Mp⊗Ax, with Mp, Kp circulant on a uniform periodic φ grid.

    Parameters
    ----------
    Mr, Ar, Kr_phi, Mx, Ax : sparse 1-D matrices (tridiagonal).
    n_phi : int
        Sectors (uniform periodic grid, spacing 2π/n_φ).
    lumping : float
        The time-derivative mass is M_c = Mr_c ⊗ Mp_c ⊗ Mx_c of the 1-D factors
        Mr_c = (1 − c) Mr + c lump(Mr) (and so for φ, x), c = ``lumping``: 0 the consistent
        Galerkin mass, 1 the row-sum lumped one (diagonal), ½ the "mixed" mass, whose 1-D
        stencil (1, 10, 1)/12 is the fourth-order compact one on a uniform grid. The
        conduction terms of A take the same x-mass Mx_c (so that x separates, see
        :mod:`brake_mol.fem.modes`); their r and φ factors stay consistent.
    """

    def __init__(self, Mr, Ar, Kr_phi, Mx, Ax, n_phi: int, lumping: float = 0.0) -> None:
        self.nr, self.nx, self.nphi = Mr.shape[0], Mx.shape[0], n_phi
        bw = self.nx + 1
        kr = lambda p, q: sp.kron(p, q, format="csr")
        Mxm = lumped_mix(Mx, lumping)
        self._Bm = to_lower_band(kr(lumped_mix(Mr, lumping), Mxm), bw)
        self._Ba = to_lower_band(kr(Ar, Mxm) + kr(Mr, Ax), bw)
        self._Bk = to_lower_band(kr(Kr_phi, Mxm), bw)
        self.lam_m, self.lam_mass, self.lam_k = circulant_eigenvalues(n_phi, lumping)
        nm = self.lam_m.size
        self._L = np.zeros((nm,) + self._Bm.shape)
        self._D = np.zeros((nm, self._Bm.shape[1]))
        self._LT = np.zeros((nm, self._Bm.shape[1], self._Bm.shape[0]))
        self._work = np.zeros_like(self._Bm)
        self._x = np.zeros((self._Bm.shape[1], 2))
        self.coefficients: tuple[float, float] | None = None

    def factor(self, a: float, b: float) -> None:
        """Factorise every Fourier mode of a M + b A (skipped if (a, b) is unchanged)."""
        if self.coefficients == (a, b):
            return
        _factor_modes(
            self.lam_mass,
            self.lam_m,
            self.lam_k,
            float(a),
            float(b),
            self._Bm,
            self._Ba,
            self._Bk,
            self._work,
            self._L,
            self._D,
            self._LT,
        )
        self.coefficients = (a, b)

    def solve(self, f: np.ndarray) -> np.ndarray:
        """z with (a M + b A) z = f for the factorised (a, b)."""
        from scipy import fft

        F = np.ascontiguousarray(fft.rfft(f.reshape(self.nr, self.nphi, self.nx), axis=1))
        _solve_modes(F.view(np.float64).reshape(F.shape + (2,)), self._LT, self._D, self._x)
        z = fft.irfft(F, n=self.nphi, axis=1).reshape(-1)
        flush_subnormal(z)
        return z
