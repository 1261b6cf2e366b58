"""The beam reduced to its tip and its k lowest fixed-tip modes (Craig–Bampton), issue 38.

The Hermite beam's dofs split into the tip displacement w(0) (the boundary: friction acts
there, and the exact inclusion holds it to the wheel in stick) and the rest (interior):

    x = T [w(0); η],   T = [[1, 0], [Ψ, Φ_k]],   Ψ = −K_ii⁻¹ K_ib,

Ψ the constraint mode (the static shape of a unit tip displacement: every mode above k
enters by it, statically — the mode-acceleration idea), Φ_k the k lowest modes of the beam
with its tip held (K_ii φ = λ M_ii φ, M-orthonormal). The reduced matrices M_r = TᵀM_bT,
K_r = TᵀK_bT are (1 + k)² and dense; K_r is block diagonal, [K_bb + K_bi Ψ] ⊕ Λ_k, its
first entry the tip stiffness 3 (SPEC §8: the static tip deflection F/(3c²) is exact). The
reduced beam keeps the tip a physical dof, so the contact, the stick constraint and the
stick force are those of the full model; its highest frequency is that of mode k + 1 or
so, not the mesh's (~60 c n²), which is what a transient run pays for (the Chrono, OpenFAST
SubDyn and MATLAB ``reduce`` practice).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from brake_mol.fem.beam import BeamFEM

__all__ = ["craig_bampton", "REFERENCE_ELEMENTS"]

#: the elements of the full mesh the reduced basis is built on (its k modes to ~1e-8)
REFERENCE_ELEMENTS = 60


@lru_cache(maxsize=16)
def craig_bampton(k: int, n_ref: int = REFERENCE_ELEMENTS):
    """(M_r, K_r, T) of the beam on ``n_ref`` elements reduced to its tip and ``k``
    fixed-tip modes (module docstring); read-only arrays, T maps [w(0), η] to the FEM dofs
    (tip first, the clamp's removed)."""
    import scipy.sparse.linalg as spl

    beam = BeamFEM(int(n_ref))
    M, K = beam.mass.tocsc(), beam.stiffness.tocsc()
    N = M.shape[0]
    k = max(0, min(int(k), N - 2))
    Mii, Kii = M[1:, 1:], K[1:, 1:]
    Kib = K[1:, [0]].toarray().ravel()
    psi = -spl.splu(Kii.tocsc()).solve(Kib)
    if k:
        # a fixed start vector: ARPACK's own is drawn from a generator whose state lives in
        # the process, so the basis (and a stick–slip run on it, to ~1e-6) depended on what
        # ran before (the suite's order); each mode's largest entry made positive
        v0 = np.random.default_rng(0).standard_normal(N - 1)
        lam, Phi = spl.eigsh(Kii, k=k, M=Mii, sigma=0.0, which="LM", tol=1e-13, v0=v0)
        order = np.argsort(lam)
        Phi = Phi[:, order]
        big = np.argmax(np.abs(Phi), axis=0)
        Phi = Phi * np.where(Phi[big, np.arange(k)] < 0, -1.0, 1.0)
    else:
        Phi = np.zeros((N - 1, 0))
    T = np.zeros((N, 1 + k))
    T[0, 0] = 1.0
    T[1:, 0] = psi
    T[1:, 1:] = Phi
    Md, Kd = M.toarray(), K.toarray()
    Mr, Kr = T.T @ Md @ T, T.T @ Kd @ T
    Mr, Kr = 0.5 * (Mr + Mr.T), 0.5 * (Kr + Kr.T)
    Kr[0, 1:] = Kr[1:, 0] = 0.0  # zero by construction (Ψ is K-orthogonal to Φ): rounding
    for a in (Mr, Kr, T):
        a.flags.writeable = False
    return np.ascontiguousarray(Mr), np.ascontiguousarray(Kr), np.ascontiguousarray(T)
