"""The exact Newton solve of IDA's system, in O(n), for the Krylov linear solver.

IDA's Newton matrix J = dF/dy + c_j dF/dy' (:mod:`.residual`) has the structure

* u rows   c_j δu − δv = r_u                     → δv = c_j δu − r_u
* v rows   c_j M_b δv + c²K_b δu + d c²K_b δv − δF e_tip = r_v
           → (c_j² M_b + (c_j d c² + c²) K_b) δu = r_v + (c_j M_b + d c² K_b) r_u + δF e_tip
* θ rows   (c_j M_t + k_B K_t) δθ − γ δP_f e_0 = r_θ
* q chain  δq_j − δq_{j+1} − w_j δθ_j = r_q     → δq_0 = Σ r_q + wᵀδθ
* ω, ξ     c_j J δω + h δF = r_ω,  c_j δξ − δr = r_ξ

where δF, δP_f and δr are linear in Z = (δs, δθ_0, δq_0, δξ), δs = h δω − δv_0. With the two
constant-structure SPD band matrices factorised (half-bandwidths 3 and 1) and their responses
to a unit tip load, Z solves a 4×4 system and everything else follows by back-substitution —
the exact inverse of J at the setup state, at the cost of two band solves. In a stick phase
the ω row is h δω − δv_0 = r_ω, the tip dof carries c_j J/h², and there is no friction term.

With a prescribed speed ω_p(t) the wheel slot is the drive's work W (row c_j δW − h ω_p δF
= r_W, solved last) and δs = −δv_0, so the ω elimination drops out of the 4×4 system; in a
stick phase the tip row is the constraint −δv_0 = r_v0, imposed on the beam solve through
the unit-load response: δu = x_u + λ g_u with λ fixing δu_0 = (δv_0 + r_u0)/c_j.
The energy rows (E_f, the z chain, E_v) are solved after, by substitution.
Used as the preconditioner of IDA's GMRES (converging in one iteration at the setup state),
with the Jacobian–vector product from the analytic Jacobian.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from brake_mol.fem.banded import ldl_factor_into, ldl_solve, sym_band_matvec
from brake_mol.physics.contact import DRIVE_FREE, friction_state
from brake_mol.physics.friction import calls_mu_law
from brake_mol.solvers.layout import EF, EV, OMEGA, XI


@nb.njit(cache=True)
@calls_mu_law
def newton_setup(
    y,
    cj,
    pstar,
    params,
    lam,
    Mb,
    Kb,
    Mt,
    Kt,
    iv,
    ith,
    iq,
    Ab,
    Lb,
    Db,
    At,
    Lt,
    Dt,
    gu,
    gth,
    grads,
    omega,
):
    """Factorise the two band blocks at c_j and store the friction gradients.

    grads[0:3, 0:4]: ∂(F, P_f, r)/∂(s, θ_0, q_0, ξ).
    """
    c2 = params[0].c2
    dc2 = params[0].d * c2
    h = params[0].h
    nbd = gu.size
    for k in range(Ab.shape[0]):
        for i in range(nbd):
            Ab[k, i] = cj * cj * Mb[k, i] + (cj * dc2 + c2) * Kb[k, i]
    stick = params[0].stick
    if stick and params[0].drive == DRIVE_FREE:
        Ab[0, 0] += cj * cj * params[0].J / (h * h)
    ldl_factor_into(Ab, Lb, Db)
    nt = gth.size
    for k in range(At.shape[0]):
        for i in range(nt):
            At[k, i] = cj * Mt[k, i] + params[0].k_beam * Kt[k, i]
    ldl_factor_into(At, Lt, Dt)
    for i in range(nbd):
        gu[i] = 0.0
    gu[0] = 1.0
    ldl_solve(Lb, Db, gu)
    for i in range(nt):
        gth[i] = 0.0
    gth[0] = 1.0
    ldl_solve(Lt, Dt, gth)
    if stick:
        for a in range(3):
            for b in range(4):
                grads[a, b] = 0.0
    else:
        s = h * omega - y[iv[0]]
        F, dF, Pf, dP, r, dr, p = friction_state(s, y[ith[0]], y[iq[0]], y[XI], pstar, params, lam)
        for b in range(4):
            grads[0, b] = dF[b]
            grads[1, b] = dP[b]
            grads[2, b] = dr[b]


@nb.njit(cache=True)
def newton_solve(
    r,
    z,
    y,
    cj,
    params,
    Mb,
    Kb,
    wint,
    iu,
    iv,
    ith,
    iq,
    iz,
    Lb,
    Db,
    Lt,
    Dt,
    gu,
    gth,
    grads,
    energy,
    omega,
):
    """z = J⁻¹ r for the Newton matrix at the setup state ``y`` (see the module docstring)."""
    c2 = params[0].c2
    dc2 = params[0].d * c2
    h = params[0].h
    Jw = params[0].J
    gamma = params[0].gamma
    stick = params[0].stick
    prescribed = params[0].drive != DRIVE_FREE
    nbd = iu.size
    nt = ith.size
    ru = np.empty(nbd)
    for i in range(nbd):
        ru[i] = r[iu[i]]
    mr = np.empty(nbd)
    kr = np.empty(nbd)
    sym_band_matvec(Mb, ru, mr)
    sym_band_matvec(Kb, ru, kr)
    xu = np.empty(nbd)
    for i in range(nbd):
        xu[i] = r[iv[i]] + cj * mr[i] + dc2 * kr[i]
    if stick and not prescribed:
        xu[0] += cj * Jw / (h * h) * ru[0]
    ldl_solve(Lb, Db, xu)
    xt = np.empty(nt)
    for j in range(nt):
        xt[j] = r[ith[j]]
    ldl_solve(Lt, Dt, xt)
    Q0 = 0.0
    G = 0.0
    for j in range(nt):
        Q0 += r[iq[j]] + wint[j] * xt[j]
        G += wint[j] * gth[j]
    dF = 0.0
    dP = 0.0
    dr = 0.0
    if stick and prescribed:  # δu_0 = (δv_0 + r_u0)/c_j with δv_0 = −r_v0: a tip load λ
        dF = ((ru[0] - r[iv[0]]) / cj - xu[0]) / gu[0]
    if not stick:
        if prescribed:
            a_s = cj * gu[0]
            Z0 = np.empty(4)
            Z0[0] = -cj * xu[0] + ru[0]
        else:
            a_s = h * h / (cj * Jw) + cj * gu[0]
            Z0 = np.empty(4)
            Z0[0] = h * r[OMEGA] / (cj * Jw) - cj * xu[0] + ru[0]
        Z0[1] = xt[0]
        Z0[2] = Q0
        Z0[3] = r[XI] / cj
        C = np.zeros((4, 4))
        for b in range(4):
            C[0, b] = -a_s * grads[0, b]
            C[1, b] = gamma * gth[0] * grads[1, b]
            C[2, b] = gamma * G * grads[1, b]
            C[3, b] = grads[2, b] / cj
        for a in range(4):
            C[a, a] -= 1.0
            for b in range(4):
                C[a, b] = -C[a, b]
        Zs = np.linalg.solve(C, Z0)
        for b in range(4):
            dF += grads[0, b] * Zs[b]
            dP += grads[1, b] * Zs[b]
            dr += grads[2, b] * Zs[b]
    # beam
    for i in range(nbd):
        du = xu[i] + dF * gu[i]
        z[iu[i]] = du
        z[iv[i]] = cj * du - ru[i]
    if prescribed:
        z[OMEGA] = r[OMEGA] / cj if stick else (r[OMEGA] + h * omega * dF) / cj
    elif stick:
        z[OMEGA] = (r[OMEGA] + z[iv[0]]) / h
    else:
        z[OMEGA] = (r[OMEGA] - h * dF) / (cj * Jw)
    z[XI] = (r[XI] + dr) / cj
    for j in range(nt):
        z[ith[j]] = xt[j] + gamma * dP * gth[j]
    acc = 0.0
    for j in range(nt - 1, -1, -1):
        acc += r[iq[j]] + wint[j] * z[ith[j]]
        z[iq[j]] = acc
    if energy:
        z[EF] = (r[EF] + dP) / cj
        v = np.empty(nbd)
        dv = np.empty(nbd)
        for i in range(nbd):
            v[i] = y[iv[i]]
            dv[i] = z[iv[i]]
        kv = np.empty(nbd)
        kdv = np.empty(nbd)
        sym_band_matvec(Kb, v, kv)
        sym_band_matvec(Kb, dv, kdv)
        acc = 0.0
        for j in range(iz.size - 1, -1, -1):  # the beam's nodes (θ may have one more)
            node = 0.0
            for c in range(2):
                i = 2 * j + c
                node += dv[i] * kv[i] + v[i] * kdv[i]
            acc += r[iz[j]] + dc2 * node
            z[iz[j]] = acc
        z[EV] = (r[EV] + z[iz[0]]) / cj


@nb.njit(cache=True)
def csc_matvec(data, indices, indptr, x, out):
    """out = A x for A in compressed-column storage."""
    for i in range(out.size):
        out[i] = 0.0
    for j in range(indptr.size - 1):
        xj = x[j]
        for k in range(indptr[j], indptr[j + 1]):
            out[indices[k]] += data[k] * xj
