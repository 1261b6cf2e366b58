"""P1 beam temperature on a uniform mesh of [0, 1] (SPEC §4, paper §4 E^h), and the one owner
of the beam's heat boundary.

Nodes x_j = j/n; the clamp x = 1 is held at the device temperature, θ(1, t) = θ_dev(t) (§2,
(2.12)), which removes node n, leaving n dofs with the tip first. The tip flux k_B θ_x(0) =
−γ P_f (2.19) enters the weak form (3.16) as +γ P_f φ(0). A θ_dev ≠ 0 is lifted: the
removed node's column moves to the right-hand side of the last free node's row,
−(M_t(n−1, n) θ_dev' + k_B K_t(n−1, n) θ_dev) (:func:`clamp_row`), and ∫θ dx gains its
weight, w_n θ_dev (:func:`clamp_integral`). Every method takes these two terms from here
(the kernels read θ_dev, θ_dev' and the three clamp coefficients from the parameter record,
:func:`brake_mol.physics.contact.kernel_parameters`; :func:`set_device_temperature` keeps
them at the current time when θ_dev varies). θ_dev = 0 adds exact zeros.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba as nb
import numpy as np
import scipy.sparse as sp

from brake_mol.fem.banded import to_lower_band


@nb.njit(cache=True)
def clamp_row(params) -> float:
    """The clamp's term in the residual of the last free node's heat row (θ(1) = θ_dev(t)
    lifted): M_t(n−1, n) θ_dev' + k_B K_t(n−1, n) θ_dev."""
    p = params[0]
    return p.clamp_mass * p.theta_dev_rate + p.k_beam * p.clamp_stiffness * p.theta_dev


@nb.njit(cache=True)
def clamp_integral(params) -> float:
    """The clamp node's share of ∫θ dx: w_n θ_dev (the trapezoid weight Δx/2)."""
    return params[0].clamp_weight * params[0].theta_dev


def set_device_temperature(params, points: tuple, t: float) -> None:
    """θ_dev and θ_dev' at time ``t`` into the parameter record, from the points (t_i, θ_i)
    of a varying device temperature (linear in between: the slope of the segment t is in,
    the right one at a point; 0 outside)."""
    tp, vp = points
    params[0]["theta_dev"] = np.interp(t, tp, vp)
    k = int(np.searchsorted(tp, t, side="right"))
    params[0]["theta_dev_rate"] = (
        0.0 if k <= 0 or k >= tp.size else (vp[k] - vp[k - 1]) / (tp[k] - tp[k - 1])
    )


@dataclass(frozen=True)
class HeatFEM:
    """Mass M_t = ∫ θ φ, stiffness K_t = ∫ θ_x φ_x and integral weights of P1 elements.

    ``exchange`` None: the clamp node is held at θ_dev (removed: n dofs). A number β =
    γ_dev/k_B ≥ 0: the exchange condition k_B θ_x(1) = γ_dev (θ_dev − θ(1)) keeps the clamp
    node as a dof (n + 1 dofs), adds β θ(1) φ(1) to the stiffness and moves β θ_dev to the
    right-hand side (:attr:`clamp_coefficients`).
    """

    n_elements: int
    exchange: float | None = None

    @classmethod
    def for_scene(cls, scene) -> HeatFEM:
        """The beam heat discretisation of ``scene`` (its clamp condition, ``gamma_dev``)."""
        g = scene.gamma_dev
        return cls(scene.n_elements, None if g is None else float(g) / scene.k_beam)

    @property
    def dx(self) -> float:
        return 1.0 / self.n_elements

    @property
    def ndof(self) -> int:
        return self.n_elements + (self.exchange is not None)

    @property
    def x(self) -> np.ndarray:
        return np.arange(self.ndof) * self.dx

    @cached_property
    def mass(self) -> sp.csr_matrix:
        n, h = self.ndof, self.dx
        main = np.full(n, 2 * h / 3)
        main[0] = h / 3
        if self.exchange is not None:
            main[-1] = h / 3
        off = np.full(n - 1, h / 6)
        return sp.diags([off, main, off], [-1, 0, 1], format="csr")

    @cached_property
    def stiffness(self) -> sp.csr_matrix:
        n, h = self.ndof, self.dx
        main = np.full(n, 2 / h)
        main[0] = 1 / h
        if self.exchange is not None:
            main[-1] = 1 / h + self.exchange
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
        """w with wᵀθ = ∫₀¹ θ dx exactly for P1 θ (trapezoid weights; the held clamp node's
        share is :func:`clamp_integral`)."""
        w = np.full(self.ndof, self.dx)
        w[0] = self.dx / 2
        if self.exchange is not None:
            w[-1] = self.dx / 2
        return w

    @cached_property
    def right_endpoint_weights(self) -> np.ndarray:
        """The paper's sum (4.6): Σ_{i=1}^{M} l_i θ(x_i) — it leaves out the tip node."""
        w = np.full(self.ndof, self.dx)
        w[0] = 0.0
        return w

    @property
    def clamp_coefficients(self) -> tuple[float, float, float]:
        """(c_m, c_k, c_w) of the clamp terms: the residual of the last dof's heat row gains
        c_m θ_dev' + k_B c_k θ_dev (:func:`clamp_row`) and ∫θ gains c_w θ_dev
        (:func:`clamp_integral`). Held clamp: the removed node's couplings M_t(n−1, n) =
        Δx/6, K_t(n−1, n) = −1/Δx and its weight Δx/2. Exchange: (0, −β, 0), the source
        γ_dev θ_dev of the clamp node's row."""
        h = self.dx
        if self.exchange is not None:
            return 0.0, -self.exchange, 0.0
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
