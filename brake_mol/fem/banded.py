"""Symmetric banded matrices: storage, LDLᵀ factorisation, solves and products (numba).

Storage is LAPACK's lower form: ``ab[k, i] = A[i + k, i]`` for k = 0..b, with b the
half-bandwidth. The kernels do O(n b) work and allocate nothing when called in a loop.
"""

from __future__ import annotations

import numba as nb
import numpy as np
import scipy.sparse as sp


def to_lower_band(A, b: int) -> np.ndarray:
    """Lower band storage of a symmetric (sparse or dense) matrix with half-bandwidth b."""
    A = sp.csr_matrix(A)
    n = A.shape[0]
    ab = np.zeros((b + 1, n))
    for k in range(b + 1):
        ab[k, : n - k] = A.diagonal(-k)
    return ab


@nb.njit(cache=True)
def ldl_factor(ab):
    """LDLᵀ of an SPD band matrix; returns (L in band storage, unit diagonal implied; D)."""
    L = np.zeros_like(ab)
    D = np.zeros(ab.shape[1])
    ldl_factor_into(ab, L, D)
    return L, D


@nb.njit(cache=True)
def ldl_factor_into(ab, L, D):
    """LDLᵀ of an SPD band matrix into preallocated L (band storage) and D."""
    b = ab.shape[0] - 1
    n = ab.shape[1]
    for j in range(n):
        dj = ab[0, j]
        for k in range(max(0, j - b), j):
            l = L[j - k, k]
            dj -= l * l * D[k]
        if not dj > 0.0:
            raise ValueError("band matrix is not positive definite")
        D[j] = dj
        for i in range(j + 1, min(n, j + b + 1)):
            s = ab[i - j, j]
            for k in range(max(0, i - b), j):
                s -= L[i - k, k] * L[j - k, k] * D[k]
            L[i - j, j] = s / dj


@nb.njit(cache=True)
def ldl_solve(L, D, x):
    """Solve (L D Lᵀ) y = x in place."""
    b = L.shape[0] - 1
    n = x.size
    for i in range(n):
        s = x[i]
        for k in range(1, min(b, i) + 1):
            s -= L[k, i - k] * x[i - k]
        x[i] = s
    for i in range(n):
        x[i] /= D[i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(1, min(b, n - 1 - i) + 1):
            s -= L[k, i] * x[i + k]
        x[i] = s


@nb.njit(cache=True)
def sym_band_matvec(ab, x, out):
    """out = A x for A symmetric in lower band storage."""
    b = ab.shape[0] - 1
    n = x.size
    for i in range(n):
        out[i] = ab[0, i] * x[i]
    for k in range(1, b + 1):
        for i in range(n - k):
            a = ab[k, i]
            out[i + k] += a * x[i]
            out[i] += a * x[i + k]
