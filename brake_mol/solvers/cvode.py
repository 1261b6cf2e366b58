"""CVODE on an explicit form in the modal basis of the beam and of the beam heat (SPEC §6).

CVODE needs y' = f(y). With the consistent mass matrices that would mean M⁻¹, which is
dense. Instead the beam and its temperature are written in their generalised eigenbases:
K_b Φ = M_b Φ Λ (ΦᵀM_bΦ = I) and K_t Ψ = M_t Ψ K (ΨᵀM_tΨ = I), u = Φa, v = Φb, θ = Ψc:

    a' = b,   b' = −c²Λa − d c²Λb + φ F,   c' = −k_B K c + γ P_f ψ
    J ω' = −h F,   ξ' = k_we p |s|_ε,   E_f' = P_f,   E_v' = d c² bᵀΛb

with φ = Φᵀe_tip, ψ = Ψᵀe_0, v_0 = φ·b, θ_0 = ψ·c, ∫θ = (Ψᵀw)·c. The modes decouple except
through the friction force, so the Jacobian is block diagonal (2×2 per beam mode, 1×1 per
heat mode) plus a rank-3 term (F, P_f, wear rate against (s, θ_0, ∫θ, ξ)). The Newton systems
are solved by GMRES with that matrix inverted exactly (block solve + Woodbury) as
preconditioner, so GMRES converges in one or two iterations at O(n) cost.
"""
from __future__ import annotations

from functools import lru_cache

import numba as nb
import numpy as np
import scipy.linalg as sl
from sksundae.cvode import CVODE, CVODEPrecond

from ..fem import BeamFEM, HeatFEM
from ..physics import calls_mu_law, friction_parameters, kernel_for, reference_scales
from .adaptive import AttemptCounter
from .residual import (P_C2, P_D, P_GAMMA, P_H, P_J, P_KB, atol_vector, friction_state,
                       kernel_parameters)

OMEGA, XI, EF, EV = 0, 1, 2, 3


@lru_cache(maxsize=8)
def modal_bases(n_elements: int):
    """(λ, Φ, κ, Ψ) of the clamped–free beam and of the beam heat, M-orthonormal."""
    beam, heat = BeamFEM(n_elements), HeatFEM(n_elements)
    lam, Phi = sl.eigh(beam.stiffness.toarray(), beam.mass.toarray())
    kap, Psi = sl.eigh(heat.stiffness.toarray(), heat.mass.toarray())
    return lam, Phi, kap, Psi


@nb.njit(cache=True)
@calls_mu_law
def _modal_friction(y, pstar, params, lam, phi, psi, what, m, nt):
    """friction_state at the tip values v_0 = φ·b, θ_0 = ψ·c, ∫θ = ŵ·c of a modal state."""
    ib, ic = 4 + m, 4 + 2 * m
    v0 = 0.0
    for k in range(m):
        v0 += phi[k] * y[ib + k]
    th0 = 0.0
    q0 = 0.0
    for j in range(nt):
        th0 += psi[j] * y[ic + j]
        q0 += what[j] * y[ic + j]
    return friction_state(params[P_H] * y[OMEGA] - v0, th0, q0, y[XI], pstar, params, lam)


@nb.njit(cache=True)
def modal_rhs(t, y, yp, pstar, params, lam, lam_b, phi, kap, psi, what, m, nt):
    """y' = f(y) in the modal coordinates."""
    c2 = params[P_C2]
    dc2 = params[P_D] * c2
    h = params[P_H]
    ia, ib, ic = 4, 4 + m, 4 + 2 * m
    F, dF, Pf, dP, r, dr, p = _modal_friction(y, pstar, params, lam, phi, psi, what, m, nt)
    yp[OMEGA] = -h * F / params[P_J]
    yp[XI] = r
    yp[EF] = Pf
    ev = 0.0
    for k in range(m):
        b = y[ib + k]
        yp[ia + k] = b
        yp[ib + k] = -lam_b[k] * (c2 * y[ia + k] + dc2 * b) + phi[k] * F
        ev += lam_b[k] * b * b
    yp[EV] = dc2 * ev
    kB = params[P_KB]
    g = params[P_GAMMA] * Pf
    for j in range(nt):
        yp[ic + j] = -kB * kap[j] * y[ic + j] + g * psi[j]


@nb.njit(cache=True)
def precond_setup(y, gamma, pstar, params, lam, lam_b, phi, kap, psi, what, m, nt, AU, S):
    """Build A⁻¹U (3 columns) and the 3×3 capacitance S = I − γ Vᵀ A⁻¹ U, with A = I − γD.

    Returns the 3×N matrix Vᵀ as well (rows: dF, dr, dP_f as functionals of δy).
    """
    c2 = params[P_C2]
    dc2 = params[P_D] * c2
    h = params[P_H]
    N = y.size
    ib, ic = 4 + m, 4 + 2 * m
    F, dF, Pf, dP, r, dr, p = _modal_friction(y, pstar, params, lam, phi, psi, what, m, nt)
    # Vt rows: gradient of (F, r, Pf) w.r.t. y via s = hω − φ·b, θ0 = ψ·c, q0 = ŵ·c, ξ
    Vt = np.zeros((3, N))
    grads = (dF, dr, dP)
    for row in range(3):
        g = grads[row]
        Vt[row, OMEGA] = h * g[0]
        Vt[row, XI] = g[3]
        for k in range(m):
            Vt[row, ib + k] = -g[0] * phi[k]
        for j in range(nt):
            Vt[row, ic + j] = g[1] * psi[j] + g[2] * what[j]
    # U columns: where F, r, Pf enter f
    U = np.zeros((N, 3))
    U[OMEGA, 0] = -h / params[P_J]
    for k in range(m):
        U[ib + k, 0] = phi[k]
    U[XI, 1] = 1.0
    U[EF, 2] = 1.0
    for j in range(nt):
        U[ic + j, 2] = params[P_GAMMA] * psi[j]
    for col in range(3):
        block_solve(U[:, col], AU[:, col], gamma, c2, dc2, params[P_KB], lam_b, kap, m, nt)
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(N):
                acc += Vt[i, k] * AU[k, j]
            S[i, j] = (1.0 if i == j else 0.0) - gamma * acc
    return Vt


@nb.njit(cache=True)
def block_solve(r, z, gamma, c2, dc2, kB, lam_b, kap, m, nt):
    """z = (I − γD)⁻¹ r for the block-diagonal part D (2×2 per beam mode)."""
    z[OMEGA] = r[OMEGA]
    z[XI] = r[XI]
    z[EF] = r[EF]
    z[EV] = r[EV]
    ia, ib, ic = 4, 4 + m, 4 + 2 * m
    for k in range(m):
        # [[1, −γ], [γ c² λ, 1 + γ d c² λ]] [za, zb] = [ra, rb]
        a11, a12 = 1.0, -gamma
        a21, a22 = gamma * c2 * lam_b[k], 1.0 + gamma * dc2 * lam_b[k]
        det = a11 * a22 - a12 * a21
        ra, rb = r[ia + k], r[ib + k]
        z[ia + k] = (a22 * ra - a12 * rb) / det
        z[ib + k] = (a11 * rb - a21 * ra) / det
    for j in range(nt):
        z[ic + j] = r[ic + j] / (1.0 + gamma * kB * kap[j])


@nb.njit(cache=True)
def precond_solve(r, z, gamma, params, lam_b, kap, m, nt, AU, Sinv, Vt, y):
    """z = (I − γJ)⁻¹ r exactly for J = D + U Vᵀ (Woodbury), plus the E_v row."""
    c2 = params[P_C2]
    dc2 = params[P_D] * c2
    block_solve(r, z, gamma, c2, dc2, params[P_KB], lam_b, kap, m, nt)
    w = np.zeros(3)
    for i in range(3):
        acc = 0.0
        for k in range(z.size):
            acc += Vt[i, k] * z[k]
        w[i] = acc
    for i in range(3):
        coef = 0.0
        for j in range(3):
            coef += Sinv[i, j] * w[j]
        coef *= gamma
        for k in range(z.size):
            z[k] += AU[k, i] * coef
    # E_v row: z_Ev − γ 2 d c² Σ λ b δb = r_Ev
    ib = 4 + m
    acc = 0.0
    for k in range(m):
        acc += lam_b[k] * y[ib + k] * z[ib + k]
    z[EV] = r[EV] + gamma * 2.0 * dc2 * acc


class CVODESystem(AttemptCounter):
    """A scene in modal coordinates, wired to scikit-sundae's CVODE (BDF, GMRES)."""

    def __init__(self, scene, energy: bool = True) -> None:
        self.scene = scene
        self.energy = energy
        n = scene.n_elements
        self.lam_b, self.Phi, self.kap, self.Psi = modal_bases(n)
        self.m, self.nt = self.lam_b.size, self.kap.size
        self.phi = np.ascontiguousarray(self.Phi[0, :])
        self.psi = np.ascontiguousarray(self.Psi[0, :])
        self.what = np.ascontiguousarray(self.Psi.T @ HeatFEM(n).integral_weights)
        self.params = kernel_parameters(scene)
        self.lam = friction_parameters(scene)
        self.size = 4 + 2 * self.m + self.nt
        self.rhs_kernel = kernel_for(modal_rhs, scene)
        self.setup_kernel = kernel_for(precond_setup, scene)
        self.friction = kernel_for(friction_state, scene)
        self.AU = np.zeros((self.size, 3))
        self.S = np.zeros((3, 3))
        self.Sinv = np.eye(3)
        self.Vt = np.zeros((3, self.size))
        self.n_rhs = self.n_psetup = self.n_psolve = 0

    def pstar(self, t: float) -> float:
        return self.scene.p_star_value(t)

    # ---------------------------------------------------------------- callbacks
    def _rhs(self, t, y, yp):
        self.n_rhs += 1
        self.count(t)
        self.rhs_kernel(t, y, yp, self.pstar(t), self.params, self.lam, self.lam_b, self.phi,
                        self.kap, self.psi, self.what, self.m, self.nt)

    def _psetup(self, t, y, yp, jok, jnew, gamma):
        self.n_psetup += 1
        self._y_setup = np.array(y)
        self.Vt = self.setup_kernel(y, gamma, self.pstar(t), self.params, self.lam, self.lam_b,
                                    self.phi, self.kap, self.psi, self.what, self.m, self.nt,
                                    self.AU, self.S)
        self.Sinv = np.linalg.inv(self.S)
        self._gamma = gamma
        jnew[0] = 1

    def _psolve(self, t, y, yp, rvec, zvec, gamma, delta, lr):
        self.n_psolve += 1
        if gamma != self._gamma:  # γ changed since setup: refresh the small factors
            self._psetup(t, y, yp, 1, [0], gamma)
        precond_solve(rvec, zvec, gamma, self.params, self.lam_b, self.kap, self.m, self.nt,
                      self.AU, self.Sinv, self.Vt, self._y_setup)

    def make_solver(self, *, rtol, atol, linsolver="auto", max_step=0.0, first_step=0.0,
                    max_order=5, max_steps=2_000_000):
        stop = self.scene.stop_omega

        def events(t, y, out):
            out[0] = y[OMEGA] - stop

        events.terminal = [True]
        events.direction = [-1]
        self._gamma = 0.0
        return CVODE(self._rhs, method="BDF", rtol=rtol, atol=self.atol_vector(rtol, atol),
                     linsolver="gmres", krylov_dim=5,
                     precond=CVODEPrecond(self._psetup, self._psolve, side="left"),
                     eventsfn=events, num_events=1, max_num_steps=int(max_steps),
                     max_step=max_step, first_step=first_step, max_order=max_order)

    def atol_vector(self, rtol, atol):
        """Tolerances as for IDA (modal amplitudes are M-norm weighted, same scales)."""
        r = reference_scales(self.scene)
        sc = np.empty(self.size)
        sc[OMEGA], sc[XI] = r["omega"], r["xi"]
        sc[[EF, EV]] = np.inf
        sc[4:4 + self.m] = r["u"]
        sc[4 + self.m:4 + 2 * self.m] = r["v"]
        sc[4 + 2 * self.m:] = r["theta"]
        return atol_vector(sc, rtol, atol)

    def start(self, solver):
        y0 = self.initial_state()
        solver.init_step(0.0, y0)
        return y0

    def initial_state(self):
        y = np.zeros(self.size)
        y[OMEGA] = self.scene.omega0
        y[XI] = self.scene.xi0
        return y

    # ---------------------------------------------------------------- outputs
    def observe(self, t, y):
        m, nt = self.m, self.nt
        a, b, c = y[4:4 + m], y[4 + m:4 + 2 * m], y[4 + 2 * m:]
        s = self.scene
        v0, th0, q0 = self.phi @ b, self.psi @ c, self.what @ c
        slip = s.h * y[OMEGA] - v0
        F, dF, Pf, dP, r, dr, p = self.friction(slip, th0, q0, y[XI], self.pstar(t),
                                                self.params, self.lam)
        return np.array([t, y[OMEGA], self.phi @ a, th0, y[XI], p, Pf, slip, 0.5 * b @ b,
                         0.5 * s.c2 * (self.lam_b * a) @ a, y[EV], y[EF]])

    def fields(self, y):
        m = self.m
        u = np.zeros(self.scene.n_elements + 1)
        th = np.zeros(self.scene.n_elements + 1)
        u[:-1] = self.Phi[0::2, :] @ y[4:4 + m]
        th[:-1] = self.Psi @ y[4 + 2 * m:]
        return u, th

    def stats(self, solver):
        return {"steps": self.attempts - self.rejected, "rejected_steps": self.rejected,
                "rhs_evals": self.n_rhs, "preconditioner_setups": self.n_psetup,
                "linear_solves": self.n_psolve, "linear_solver": "gmres+exact-modal-precond",
                "unknowns": self.size}
