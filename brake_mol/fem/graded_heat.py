"""P1 beam temperature on a mesh graded towards the tip: the heat's own mesh (issue 38).

The heat of a stop penetrates √(k_B t) from the tip (√(κt/ρc) in SI: 4 mm of a 100 mm steel
pin in 1 s); the displacement needs no such resolution. The nodes 0 = x_0 < … < x_n = 1
grow geometrically from a first element Δx_1 at the tip, x_{j+1} − x_j = Δx_1 r^j
(:func:`graded_nodes`). The matrices are those of :class:`~brake_mol.fem.heat.HeatFEM`
element by element (M_e = Δx_e/6 [[2, 1], [1, 2]], K_e = 1/Δx_e [[1, −1], [−1, 1]]), the
clamp node held at θ_dev (removed, its couplings lifted) or kept with the exchange
condition; the interface is HeatFEM's, so a system takes either.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from brake_mol.fem.banded import to_lower_band

__all__ = ["GradedHeatFEM", "graded_nodes"]


def graded_nodes(n_elements: int, first: float) -> np.ndarray:
    """n + 1 nodes on [0, 1], the first element ``first`` long and the rest growing by a
    constant ratio r ≥ 1 (Σ first rʲ = 1); uniform when ``first`` ≥ 1/n."""
    n = int(n_elements)
    if n < 1:
        raise ValueError("graded_nodes: n_elements must be >= 1")
    if first * n >= 1.0 or n == 1:
        return np.linspace(0.0, 1.0, n + 1)
    import scipy.optimize as so

    f = lambda r: first * (r**n - 1.0) / (r - 1.0) - 1.0  # noqa: E731
    hi = 2.0
    while f(hi) < 0:
        hi *= 2.0
    r = so.brentq(f, 1.0 + 1e-12, hi, xtol=1e-15)
    x = np.concatenate([[0.0], np.cumsum(first * r ** np.arange(n))])
    x[-1] = 1.0
    return x


@dataclass(frozen=True)
class GradedHeatFEM:
    """M_t, K_t, the integral weights and the clamp terms of P1 elements on ``nodes``.

    ``nodes``: the n + 1 node coordinates from the tip (0) to the clamp (1); ``exchange`` as
    in :class:`~brake_mol.fem.heat.HeatFEM`.
    """

    nodes: tuple[float, ...]
    exchange: float | None = None

    @cached_property
    def sizes(self) -> np.ndarray:
        return np.diff(np.asarray(self.nodes, dtype=float))

    @property
    def n_elements(self) -> int:
        return len(self.nodes) - 1

    @property
    def ndof(self) -> int:
        return self.n_elements + (self.exchange is not None)

    @property
    def x(self) -> np.ndarray:
        return np.asarray(self.nodes, dtype=float)[: self.ndof]

    def _assemble(self, diag_e: np.ndarray, off_e: np.ndarray) -> sp.csr_matrix:
        n = self.n_elements
        main = np.zeros(n + 1)
        main[:-1] += diag_e
        main[1:] += diag_e
        A = sp.diags([off_e, main, off_e], [-1, 0, 1], format="csr")
        m = self.ndof
        return A[:m, :m].tocsr()

    @cached_property
    def mass(self) -> sp.csr_matrix:
        h = self.sizes
        return self._assemble(h / 3.0, h / 6.0)

    @cached_property
    def stiffness(self) -> sp.csr_matrix:
        h = self.sizes
        K = self._assemble(1.0 / h, -1.0 / h).tolil()
        if self.exchange is not None:
            K[-1, -1] += self.exchange
        return K.tocsr()

    @cached_property
    def mass_band(self) -> np.ndarray:
        return to_lower_band(self.mass, 1)

    @cached_property
    def stiffness_band(self) -> np.ndarray:
        return to_lower_band(self.stiffness, 1)

    @cached_property
    def integral_weights(self) -> np.ndarray:
        """Trapezoid weights: wᵀθ = ∫₀¹ θ dx exactly for P1 θ (the held clamp's share is
        :func:`~brake_mol.fem.heat.clamp_integral`)."""
        h = self.sizes
        w = np.zeros(self.n_elements + 1)
        w[:-1] += h / 2.0
        w[1:] += h / 2.0
        return w[: self.ndof]

    @property
    def clamp_coefficients(self) -> tuple[float, float, float]:
        """(c_m, c_k, c_w): the held clamp's couplings M_t(n−1, n) = Δx_n/6,
        K_t(n−1, n) = −1/Δx_n and its weight Δx_n/2; (0, −β, 0) with the exchange."""
        if self.exchange is not None:
            return 0.0, -self.exchange, 0.0
        h = float(self.sizes[-1])
        return h / 6.0, -1.0 / h, h / 2.0

    @property
    def tip_load(self) -> np.ndarray:
        e = np.zeros(self.ndof)
        e[0] = 1.0
        return e

    def temperature(self, dofs: np.ndarray, theta_dev: float = 0.0) -> np.ndarray:
        """Nodal temperatures including θ(1) (θ_dev when the clamp is held)."""
        if self.exchange is not None:
            return np.asarray(dofs)
        return np.concatenate([dofs, np.full(dofs.shape[:-1] + (1,), theta_dev)], axis=-1)
