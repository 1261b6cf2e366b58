"""The one state vector of the method of lines and where each unknown sits in it.

Order (SPEC §4), chosen so that the Jacobian is a narrow band (lband 11, uband 9) for any
mesh size:

    head:  ω, ξ, [E_f, E_v]                      (E_*: energy quadratures, optional)
    node j = 0 (tip) … n−1, a block of W unknowns:
           u_j, u_x,j, v_j, v_x,j, θ_j, q_j, [z_j]

The pressure (2.6) needs ∫θ dx, which couples every θ dof to the tip force and to ω and would
make dense rows and columns. Instead the algebraic chain q_j = q_{j+1} + w_j θ_j (q_n = 0),
with w the exact P1 integral weights, carries the integral to the tip: ∫θ dx = q_0, one
neighbour away from the friction rows. The viscous power d c² vᵀK_b v (for the energy
balance) is carried the same way by z_j; E_f' = P_f and E_v' = z_0 integrate the frictional
and viscous work.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

OMEGA, XI, EF, EV = 0, 1, 2, 3
U, US, V, VS, TH, Q, Z = 0, 1, 2, 3, 4, 5, 6


@dataclass(frozen=True)
class StateLayout:
    """Index bookkeeping of the state y = (ω, ξ, [E_f, E_v], blocks of nodes)."""

    n_elements: int
    energy: bool = True
    clamp_dof: bool = False  # the exchange condition: θ(1) and its q at the tail

    @property
    def head(self) -> int:
        return 4 if self.energy else 2

    @property
    def width(self) -> int:
        return 7 if self.energy else 6

    @property
    def size(self) -> int:
        return self.head + self.width * self.n_elements + (2 if self.clamp_dof else 0)

    @property
    def tail(self) -> int:
        """Index of the clamp node's θ (its q follows) with the exchange condition."""
        return self.head + self.width * self.n_elements

    def node(self, j, comp: int):
        """Global index of component ``comp`` of node(s) j."""
        return self.head + self.width * np.asarray(j) + comp

    @cached_property
    def beam_u(self) -> np.ndarray:
        """Global index of each beam displacement dof (FEM order: w_0, w_x,0, w_1, …)."""
        j = np.arange(self.n_elements)
        return np.stack([self.node(j, U), self.node(j, US)], axis=1).ravel()

    @cached_property
    def beam_v(self) -> np.ndarray:
        j = np.arange(self.n_elements)
        return np.stack([self.node(j, V), self.node(j, VS)], axis=1).ravel()

    @cached_property
    def theta(self) -> np.ndarray:
        th = self.node(np.arange(self.n_elements), TH)
        return np.append(th, self.tail) if self.clamp_dof else th

    @cached_property
    def q(self) -> np.ndarray:
        q = self.node(np.arange(self.n_elements), Q)
        return np.append(q, self.tail + 1) if self.clamp_dof else q

    @cached_property
    def z(self) -> np.ndarray:
        if not self.energy:
            return np.zeros(0, dtype=np.int64)
        return self.node(np.arange(self.n_elements), Z)

    @cached_property
    def algebraic(self) -> np.ndarray:
        """Indices of the algebraic unknowns (q, z)."""
        return np.sort(np.concatenate([self.q, self.z])).astype(np.int64)

    @property
    def bandwidths(self) -> tuple[int, int]:
        """(lower, upper) half-bandwidths of the Jacobian."""
        return (11, 9) if self.energy else (9, 7)
