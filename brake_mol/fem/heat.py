"""P1 beam temperature on a uniform mesh of [0, 1] (SPEC §4, paper §4 E^h).

Nodes x_j = j/n; θ(1) = θ_dev = 0 (2.12) removes node n, leaving n dofs with the tip first.
The tip flux k_B θ_x(0) = −γ P_f (2.19) enters the weak form (3.16) as +γ P_f φ(0).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .banded import to_lower_band


@dataclass(frozen=True)
class HeatFEM:
    """Mass M_t = ∫ θ φ, stiffness K_t = ∫ θ_x φ_x and integral weights of P1 elements."""

    n_elements: int

    @property
    def dx(self) -> float:
        return 1.0 / self.n_elements

    @property
    def ndof(self) -> int:
        return self.n_elements

    @property
    def x(self) -> np.ndarray:
        return np.arange(self.n_elements) * self.dx

    @cached_property
    def mass(self) -> sp.csr_matrix:
        n, h = self.n_elements, self.dx
        main = np.full(n, 2 * h / 3)
        main[0] = h / 3
        off = np.full(n - 1, h / 6)
        return sp.diags([off, main, off], [-1, 0, 1], format="csr")

    @cached_property
    def stiffness(self) -> sp.csr_matrix:
        n, h = self.n_elements, self.dx
        main = np.full(n, 2 / h)
        main[0] = 1 / h
        off = np.full(n - 1, -1 / h)
        return sp.diags([off, main, off], [-1, 0, 1], format="csr")

    @cached_property
    def mass_band(self) -> np.ndarray:
        return to_lower_band(self.mass, 1)

    @cached_property
    def stiffness_band(self) -> np.ndarray:
        return to_lower_band(self.stiffness, 1)

    @cached_property
    def integral_weights(self) -> np.ndarray:
        """w with wᵀθ = ∫₀¹ θ dx exactly for P1 θ (trapezoid weights; θ(1) = 0)."""
        w = np.full(self.n_elements, self.dx)
        w[0] = self.dx / 2
        return w

    @cached_property
    def right_endpoint_weights(self) -> np.ndarray:
        """The paper's sum (4.6): Σ_{i=1}^{M} l_i θ(x_i) — it leaves out the tip node."""
        w = np.full(self.n_elements, self.dx)
        w[0] = 0.0
        return w

    @property
    def tip_load(self) -> np.ndarray:
        e = np.zeros(self.ndof)
        e[0] = 1.0
        return e

    def temperature(self, dofs: np.ndarray) -> np.ndarray:
        """Nodal temperatures including θ(1) = 0."""
        return np.concatenate([dofs, np.zeros(dofs.shape[:-1] + (1,))], axis=-1)
