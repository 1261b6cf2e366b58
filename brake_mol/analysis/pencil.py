"""The discretised Kelvin–Voigt beam with a dashpot at its tip, and the roots of its pencil.

Linearised about steady sliding (:mod:`brake_mol.analysis.sliding`), the beam (2.8) with the
tip dashpot c_tip of the friction's slope is, on the Hermite mesh (SPEC §4),

    M_b ẍ + (d c² K_b + c_tip e eᵀ) ẋ + c² K_b x = 0,     e = e_tip (dof 0).

Its eigenvalues s solve det(D(s) + s c_tip e eᵀ) = 0 with D(s) = s² M_b + (1 + s d) c² K_b,
that is (the matrix determinant lemma)

    f(s) = 1 + s c_tip G(s) = 0,     G(s) = eᵀ D(s)⁻¹ e   (the tip receptance).

In the M-orthonormal modes K_b φ_n = λ_n M_b φ_n, G(s) = Σ_n φ_n(0)² / (s² + (1 + s d) c² λ_n):
without the dashpot the roots are the Kelvin–Voigt cantilever's, s² + d c² λ_n s + c² λ_n = 0
(ω_n = c √λ_n, ζ_n = d ω_n / 2). With it, the k lowest modes' 2k × 2k state matrix gives the
roots approximately (the higher modes dropped: 2e-4 off on Example 1's first root with 8
modes), and Newton's method on f polishes each: f'(s) = c_tip (G + s G').

G is summed over the K ≥ k lowest modes, and the modes above them enter by their static
(residual) flexibility, exact because the Hermite tip compliance eᵀK_b⁻¹e is the beam's 1/3:

    G(s) ≈ Σ_{n≤K} φ_n² / q_n(s) + (1/3 − Σ_{n≤K} φ_n²/λ_n) / ((1 + s d) c²),

off by a fraction |s|²/(c² λ_{K+1}) of the modes above K (below 1e-12 of G for the low
modes). A banded solve of D(s) gives G too (:meth:`BeamPencil.receptance_banded`), but its
rounding grows as the mesh's λ_max/λ₁ ~ 300 n⁴ (|f| stalls near 1e-6 on 1000 elements).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sl

from brake_mol.fem.beam import BeamFEM, beam_modes

__all__ = ["BeamPencil"]

#: a root whose imaginary part is below this fraction of its modulus is real (overdamped)
REAL = 1e-12
#: the modes the receptance sums exactly (at least; all of a mesh with fewer)
SUM_MODES = 64
#: eᵀK_b⁻¹e: the clamped–free beam's tip compliance L³/(3EI) in scaled units, which the
#: Hermite cubics reproduce exactly (SPEC §8)
TIP_COMPLIANCE = 1.0 / 3.0


class BeamPencil:
    """The pencil D(s) of a beam on ``n_elements`` with ``c2`` and ``d``, and its ``k`` lowest
    modes (:func:`~brake_mol.fem.beam.beam_modes`)."""

    def __init__(self, n_elements: int, c2: float, d: float, k: int) -> None:
        self.n, self.c2, self.d = int(n_elements), float(c2), float(d)
        self.k = min(int(k), 2 * self.n)
        lam, Phi = beam_modes(self.n, max(self.k, SUM_MODES))
        self.lam_all, self.phi2_all = np.array(lam), np.array(Phi[0]) ** 2
        self.lam, self.phi = self.lam_all[: self.k], np.array(Phi[0, : self.k])
        # the static flexibility of the modes above the sum (0 when every mode is in it)
        self.rest = max(TIP_COMPLIANCE - float(np.sum(self.phi2_all / self.lam_all)), 0.0)
        if self.lam_all.size == 2 * self.n:
            self.rest = 0.0

    # ------------------------------------------------------------------ the roots
    def modal_roots(self, c_tip: float) -> np.ndarray:
        """The 2k roots of the k-mode truncation (the modal state matrix's eigenvalues)."""
        k, c2, d = self.k, self.c2, self.d
        w2 = c2 * self.lam
        if c_tip == 0.0:  # the Kelvin–Voigt cantilever: each mode's quadratic
            disc = np.sqrt((d * w2) ** 2 - 4.0 * w2 + 0j)
            return np.concatenate([(-d * w2 + disc) / 2.0, (-d * w2 - disc) / 2.0])
        A = np.zeros((2 * k, 2 * k))
        A[:k, k:] = np.eye(k)
        A[k:, :k] = -np.diag(w2)
        A[k:, k:] = -np.diag(d * w2) - c_tip * np.outer(self.phi, self.phi)
        return np.linalg.eigvals(A)

    def receptance(self, s: complex) -> tuple[complex, complex]:
        """(G(s), G'(s)): the modal sum with the static rest (module docstring)."""
        c2, d = self.c2, self.d
        q = s * s + (1.0 + s * d) * c2 * self.lam_all
        dq = 2.0 * s + d * c2 * self.lam_all
        den = (1.0 + s * d) * c2
        if den == 0:  # s = −1/d: the Kelvin–Voigt beam's rest is singular there
            return complex(np.inf), complex(np.inf)
        a = 1.0 / den
        G = np.sum(self.phi2_all / q) + self.rest * a
        dG = -np.sum(self.phi2_all * dq / (q * q)) - self.rest * a * a * d * c2
        return complex(G), complex(dG)

    def receptance_banded(self, s: complex) -> complex:
        """G(s) = eᵀD(s)⁻¹e by one banded complex solve of the whole mesh's D(s)."""
        beam = BeamFEM(self.n)
        lower = (s * s) * beam.mass_band + ((1.0 + s * self.d) * self.c2) * beam.stiffness_band
        N, b = lower.shape[1], lower.shape[0] - 1
        ab = np.zeros((2 * b + 1, N), dtype=complex)
        for j in range(b + 1):
            ab[b + j, : N - j] = lower[j, : N - j]
            ab[b - j, j:] = lower[j, : N - j]
        e = np.zeros(N, dtype=complex)
        e[0] = 1.0
        return complex(sl.solve_banded((b, b), ab, e, check_finite=False)[0])

    def polish(self, s0: complex, c_tip: float, radius: float) -> tuple[complex, bool]:
        """Newton's method on f(s) = 1 + s c_tip G(s) from ``s0``; (root, True), or (s0, False)
        when it does not converge within ``radius`` of ``s0`` (another root's basin)."""
        if c_tip == 0.0:
            return s0, True  # the modal roots are exact: f ≡ 1 has no root, D(s) is singular
        s = complex(s0)
        real = abs(s.imag) <= REAL * abs(s)
        if real:
            s = complex(s.real, 0.0)
        best, last = (np.inf, s), np.inf
        for _ in range(40):
            G, dG = self.receptance(s)
            f, df = 1.0 + s * c_tip * G, c_tip * (G + s * dG)
            if not (np.isfinite(f) and np.isfinite(df)) or df == 0:
                break
            if abs(f) < best[0]:
                best = (abs(f), s)
            step = f / df
            if abs(step) <= 1e-13 * max(abs(s), 1.0):
                break
            if abs(step) >= last and abs(step) <= 1e-8 * max(abs(s), 1.0):
                break  # the rounding floor of f: the steps no longer shrink
            last = abs(step)
            s -= step
            if real:
                s = complex(s.real, 0.0)
            if abs(s - s0) > radius:
                return s0, False
        if best[0] <= 1e-8:
            return best[1], True
        return s0, False

    def lowest_root(self, c_tip: float) -> complex:
        """The polished root of smallest |s| in the upper half plane (the first mode's)."""
        raw = self.modal_roots(c_tip)
        up = raw[raw.imag >= -REAL * np.abs(raw)]
        s0 = up[np.argmin(np.abs(up))]
        others = np.abs(raw - s0)
        others = others[others > 0]
        return self.polish(s0, c_tip, 0.25 * float(others.min() if others.size else abs(s0)))[0]

    def roots(self, c_tip: float) -> tuple[np.ndarray, np.ndarray]:
        """The upper-half-plane roots (one of each conjugate pair, every real one), polished,
        ordered by |s| (a lightly damped mode's |s| is its natural frequency c √λ_n: the
        pair's product is c² λ_n); and whether each was polished."""
        raw = self.modal_roots(c_tip)
        keep = raw[raw.imag >= -REAL * np.abs(raw)]
        keep = np.where(np.abs(keep.imag) <= REAL * np.abs(keep), keep.real + 0j, keep)
        out, ok = np.empty(keep.size, complex), np.empty(keep.size, bool)
        for i, s0 in enumerate(keep):
            others = np.abs(np.delete(raw, np.flatnonzero(raw == s0)[:1]) - s0)
            gap = float(others.min()) if others.size else abs(s0)
            out[i], ok[i] = self.polish(s0, c_tip, 0.25 * max(gap, 1e-300))
        order = np.lexsort((-out.real, np.abs(out)))
        return out[order], ok[order]
