"""CVODE's preconditioner: the exact inverse of its Newton matrix I − γJ in the modal basis.

With the beam and its temperature in their generalised eigenbases (:mod:`.cvode`) the
Jacobian of the modal right-hand side is J = D + U Vᵀ: D block diagonal (2×2 per beam mode,
1×1 per heat mode, zero on ω, ξ, E_f), and a rank-3 part — the friction force F, the wear
rate r and the frictional power P_f (rows of Vᵀ: their gradients through s = hω − φ·b,
θ_0 = ψ·c, ∫θ = ŵ·c and ξ) entering f along the columns of U (ω: −h/J, or the drive's work
h ω_p; the beam modes: φ; ξ: 1; E_f: 1; the heat modes: γψ). (I − γD) is inverted block by
block and the rank-3 part by the Woodbury identity, (I − γJ)⁻¹ = A⁻¹ + γA⁻¹U S⁻¹VᵀA⁻¹ with
A = I − γD and S = I − γVᵀA⁻¹U (3×3), so GMRES converges in one or two iterations at O(n)
cost. The E_v row (E_v' = d c² bᵀΛb) is solved last by substitution.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from brake_mol.fem.heat import clamp_integral
from brake_mol.physics.contact import DRIVE_FREE, friction_state
from brake_mol.physics.friction import calls_mu_law

#: Head of the modal state (ω or the drive's work, ξ, E_f, E_v), then a, b, c (:mod:`.cvode`).
OMEGA, XI, EF, EV = 0, 1, 2, 3


@nb.njit(cache=True)
@calls_mu_law
def modal_friction(y, omega, pstar, params, lam, phi, psi, what, m, nt):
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
    q0 += clamp_integral(params)
    return friction_state(params[0].h * omega - v0, th0, q0, y[XI], pstar, params, lam)


@nb.njit(cache=True)
def precond_setup(y, omega, gamma, pstar, params, lam, lam_b, phi, kap, psi, what, m, nt, AU, S):
    """Build A⁻¹U (3 columns) and the 3×3 capacitance S = I − γ Vᵀ A⁻¹ U, with A = I − γD.

    Returns the 3×N matrix Vᵀ as well (rows: dF, dr, dP_f as functionals of δy).
    """
    c2 = params[0].c2
    dc2 = params[0].d * c2
    h = params[0].h
    N = y.size
    ib, ic = 4 + m, 4 + 2 * m
    F, dF, Pf, dP, r, dr, p = modal_friction(y, omega, pstar, params, lam, phi, psi, what, m, nt)
    free = params[0].drive == DRIVE_FREE
    # Vt rows: gradient of (F, r, Pf) w.r.t. y via s = hω − φ·b, θ0 = ψ·c, q0 = ŵ·c, ξ
    Vt = np.zeros((3, N))
    grads = (dF, dr, dP)
    for row in range(3):
        g = grads[row]
        Vt[row, OMEGA] = h * g[0] if free else 0.0  # a prescribed ω_p is not an unknown
        Vt[row, XI] = g[3]
        for k in range(m):
            Vt[row, ib + k] = -g[0] * phi[k]
        for j in range(nt):
            Vt[row, ic + j] = g[1] * psi[j] + g[2] * what[j]
    # U columns: where F, r, Pf enter f
    U = np.zeros((N, 3))
    U[OMEGA, 0] = -h / params[0].J if free else h * omega  # ω' = −hF/J, or W' = hFω_p
    for k in range(m):
        U[ib + k, 0] = phi[k]
    U[XI, 1] = 1.0
    U[EF, 2] = 1.0
    for j in range(nt):
        U[ic + j, 2] = params[0].gamma * psi[j]
    for col in range(3):
        block_solve(U[:, col], AU[:, col], gamma, c2, dc2, params[0].k_beam, lam_b, kap, m, nt)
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
    c2 = params[0].c2
    dc2 = params[0].d * c2
    block_solve(r, z, gamma, c2, dc2, params[0].k_beam, lam_b, kap, m, nt)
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
