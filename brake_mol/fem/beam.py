"""Hermite cubic Euler–Bernoulli beam on a uniform mesh of [0, 1] (SPEC §4, paper §4 V^h).

Nodes x_j = j/n, j = 0 (free tip, in contact with the wheel) … n (clamped at the device).
Each node carries (w, w_x); the clamped node's two dofs are removed (2.12), leaving 2n dofs
ordered node by node from the tip, so the matrices have half-bandwidth 3 and the tip
displacement is dof 0. The moment-free tip (2.18) is natural.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numba as nb
import numpy as np
import scipy.optimize as so
import scipy.sparse as sp

from brake_mol.fem.banded import to_lower_band

HALF_BANDWIDTH = 3


def _element_mass(dx: float) -> np.ndarray:
    return (
        dx
        / 420.0
        * np.array(
            [
                [156.0, 22 * dx, 54.0, -13 * dx],
                [22 * dx, 4 * dx * dx, 13 * dx, -3 * dx * dx],
                [54.0, 13 * dx, 156.0, -22 * dx],
                [-13 * dx, -3 * dx * dx, -22 * dx, 4 * dx * dx],
            ]
        )
    )


def _element_stiffness(dx: float) -> np.ndarray:
    return (
        1.0
        / dx**3
        * np.array(
            [
                [12.0, 6 * dx, -12.0, 6 * dx],
                [6 * dx, 4 * dx * dx, -6 * dx, 2 * dx * dx],
                [-12.0, -6 * dx, 12.0, -6 * dx],
                [6 * dx, 2 * dx * dx, -6 * dx, 4 * dx * dx],
            ]
        )
    )


def _assemble(n: int, ke: np.ndarray) -> sp.csr_matrix:
    ndof = 2 * (n + 1)
    e = np.arange(n)
    dofs = np.stack([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3], axis=1)  # (n, 4)
    rows = np.repeat(dofs, 4, axis=1).ravel()
    cols = np.tile(dofs, (1, 4)).ravel()
    vals = np.tile(ke.ravel(), n)
    A = sp.coo_matrix((vals, (rows, cols)), shape=(ndof, ndof)).tocsr()
    return A[: 2 * n, : 2 * n]  # remove the clamped node's (w, w_x)


@nb.njit(cache=True, inline="always")
def chord_deviations(w, e, n):
    """(a₁, a₂): element e's end slopes minus its chord slope δ = (w_{e+1} − w_e)/Δx.

    The Hermite element's bending stiffness times its dofs is (6(a₁ + a₂)/Δx²,
    (4a₁ + 2a₂)/Δx, −6(a₁ + a₂)/Δx², (2a₁ + 4a₂)/Δx) and its energy (2/Δx)(a₁² + a₁a₂ + a₂²):
    the numbers of ``K_b`` (3.28) without its cancellation. ``K_b @ w`` sums terms of size
    12|w|/Δx³ into forces of size Δx|∂⁴w|; on 1000 elements its rounding error is 1e-4 of
    Example 1's elastic forces (eleven digits lost), noise with low-mode content that the
    Newton iteration turns into noise in the tip's rotation rates above IDA's tolerance at
    rtol 1e-8 (steps collapsed to 1e-7, 9.5k Jacobians). From differences the rounding
    errors are those of δ and of the a's, 1/Δx² smaller. ``n`` elements, ``w`` of length
    2n, tip first (the clamped node's dofs are zero and not stored).
    """
    w1 = w[2 * e]
    s1 = w[2 * e + 1]
    w2 = w[2 * e + 2] if e + 1 < n else 0.0
    s2 = w[2 * e + 3] if e + 1 < n else 0.0
    chord = (w2 - w1) * n
    return s1 - chord, s2 - chord


@nb.njit(cache=True)
def add_bending_force(w, n, out):
    """out += K_b w, element by element from :func:`chord_deviations`."""
    for e in range(n):
        a1, a2 = chord_deviations(w, e, n)
        shear = 6.0 * n * n * (a1 + a2)
        out[2 * e] += shear
        out[2 * e + 1] += n * (4.0 * a1 + 2.0 * a2)
        if e + 1 < n:
            out[2 * e + 2] -= shear
            out[2 * e + 3] += n * (2.0 * a1 + 4.0 * a2)


@nb.njit(cache=True)
def tip_bending_force(w, n):
    """(K_b w)_0, the tip dof's elastic force, from :func:`chord_deviations`."""
    a1, a2 = chord_deviations(w, 0, n)
    return 6.0 * n * n * (a1 + a2)


@nb.njit(cache=True)
def bending_energy(w, n):
    """wᵀK_b w, element by element from :func:`chord_deviations`."""
    acc = 0.0
    for e in range(n):
        a1, a2 = chord_deviations(w, e, n)
        acc += a1 * a1 + a1 * a2 + a2 * a2
    return 4.0 * n * acc


@dataclass(frozen=True)
class BeamFEM:
    """Consistent mass M_b = ∫ w φ and bending stiffness K_b = ∫ w_xx φ_xx (paper 3.28).

    Parameters
    ----------
    n_elements : int
        Number of uniform elements.
    """

    n_elements: int

    @property
    def dx(self) -> float:
        return 1.0 / self.n_elements

    @property
    def ndof(self) -> int:
        return 2 * self.n_elements

    @property
    def x(self) -> np.ndarray:
        """Coordinates of the free nodes (tip first, clamp excluded)."""
        return np.arange(self.n_elements) * self.dx

    @cached_property
    def mass(self) -> sp.csr_matrix:
        return _assemble(self.n_elements, _element_mass(self.dx))

    @cached_property
    def stiffness(self) -> sp.csr_matrix:
        return _assemble(self.n_elements, _element_stiffness(self.dx))

    @cached_property
    def mass_band(self) -> np.ndarray:
        return to_lower_band(self.mass, HALF_BANDWIDTH)

    @cached_property
    def stiffness_band(self) -> np.ndarray:
        return to_lower_band(self.stiffness, HALF_BANDWIDTH)

    @property
    def tip_load(self) -> np.ndarray:
        """Load vector of a unit force at x = 0: e_tip = φ(0), i.e. dof 0."""
        e = np.zeros(self.ndof)
        e[0] = 1.0
        return e

    def displacement(self, dofs: np.ndarray) -> np.ndarray:
        """Nodal displacements w(x_j) including the clamped node (0) from dof vectors (..., 2n)."""
        w = dofs[..., 0::2]
        return np.concatenate([w, np.zeros(w.shape[:-1] + (1,))], axis=-1)

    def natural_frequencies(self, c2: float, k: int = 3) -> np.ndarray:
        """The k lowest angular frequencies √(c² λ) of K_b φ = λ M_b φ."""
        import scipy.linalg as sl

        lam = sl.eigh(
            self.stiffness.toarray(),
            self.mass.toarray(),
            eigvals_only=True,
            subset_by_index=[0, k - 1],
        )
        return np.sqrt(c2 * lam)


def cantilever_beta(k: int = 3) -> np.ndarray:
    """Roots β_n of cos β cosh β = −1 (clamped–free beam), to machine precision."""
    f = lambda b: np.cos(b) * np.cosh(b) + 1.0
    out = []
    for j in range(1, k + 1):
        guess = (j - 0.5) * np.pi
        out.append(so.brentq(f, guess - 1.0, guess + 1.0, xtol=1e-15))
    return np.array(out)


@lru_cache(maxsize=32)
def highest_eigenvalue(n_elements: int) -> float:
    """Largest generalised eigenvalue of K_b v = λ M_b v (≈ 3585.34 n⁴ for Hermite cubics):
    the beam's highest resolved angular frequency is c √λ_max."""
    import scipy.sparse.linalg as spl

    beam = BeamFEM(n_elements)
    if beam.ndof <= 8:
        import scipy.linalg as sl

        return float(sl.eigh(beam.stiffness.toarray(), beam.mass.toarray(), eigvals_only=True)[-1])
    return float(
        spl.eigsh(
            beam.stiffness.tocsc(),
            k=1,
            M=beam.mass.tocsc(),
            which="LA",
            return_eigenvectors=False,
            tol=1e-10,
            v0=np.random.default_rng(0).standard_normal(beam.ndof),  # reproducible: not
        )[0]  # ARPACK's process-wide random start
    )


@lru_cache(maxsize=32)
def beam_modes(n_elements: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The k lowest eigenpairs (λ, Φ) of K_b φ = λ M_b φ, M-orthonormal (ΦᵀM_bΦ = I), each
    mode's tip value φ(0) = Φ[0] > 0 (read-only arrays; k is capped at the 2n dofs).

    Shift-invert Lanczos about 0 (ARPACK): the low eigenvalues to about 1e-11 relative on
    1000 elements, where a dense ``eigh`` of the whole pencil loses them to the rounding of
    λ_max ~ 3585 n⁴ (the first frequency 4e-4 off). With the clamped–free beam's Δx⁴
    convergence (SPEC §8) that is the mesh's own eigenvalue, not the solver's (dense ``eigh``
    loses 1e-8 of λ₁ already on 80 elements). Only tiny pencils (2n ≤ 12, or k ≥ 2n − 1) are
    solved whole.
    """
    import scipy.linalg as sl
    import scipy.sparse.linalg as spl

    beam = BeamFEM(n_elements)
    N = beam.ndof
    k = max(1, min(int(k), N))
    if N <= 12 or k >= N - 1:
        lam, Phi = sl.eigh(beam.stiffness.toarray(), beam.mass.toarray())
        lam, Phi = lam[:k], Phi[:, :k]
    else:
        lam, Phi = spl.eigsh(
            beam.stiffness.tocsc(), k=k, M=beam.mass.tocsc(), sigma=0.0, which="LM", tol=1e-13,
            v0=np.random.default_rng(0).standard_normal(N),  # not ARPACK's process-wide start
        )  # fmt: skip
        order = np.argsort(lam)
        lam, Phi = lam[order], Phi[:, order]
    Phi = Phi * np.where(Phi[0] < 0, -1.0, 1.0)
    lam, Phi = np.ascontiguousarray(lam), np.ascontiguousarray(Phi)
    lam.flags.writeable = Phi.flags.writeable = False
    return lam, Phi
