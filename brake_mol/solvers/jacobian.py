"""The Jacobian dF/dy + c_j dF/dy' of the residual of :mod:`.residual`: its sparsity pattern
and constant part A + c_j B (:func:`jacobian_pattern`, fixed at setup), and the friction and
viscous-power entries written straight into SUNDIALS' compressed-column data
(:func:`jacobian_data`)."""

from __future__ import annotations

import numba as nb

from brake_mol.physics.contact import DRIVE_FREE, friction_state, wheel_speed
from brake_mol.physics.heat import beam_heat
from brake_mol.solvers.layout import OMEGA, XI


@nb.njit(cache=True)
def jacobian_data(
    t,
    y,
    cj,
    data,
    A,
    B,
    pos_f,
    pos_z,
    pstar,
    params,
    lam,
    Kb,
    iv,
    ith,
    iq,
    iz,
    energy,
    drive_t,
    drive_w,
    pos_tip,
):
    """Fill ``data`` (values on the fixed sparsity pattern) with dF/dy + c_j dF/dy'.

    pos_f[r, c]: position of (friction row r, friction column c) with rows
    (ω, ξ, v_0, θ_0, E_f) and columns (ω, ξ, v_0, θ_0, q_0); pos_z[j, m]: position of
    (z_j, v dof m of nodes j−1..j+1), −1 where absent; pos_tip: the positions of the tip
    velocity's row. With a prescribed speed the wheel slot is the drive's work W
    (W' − h F ω_p): nothing depends on it, so its row keeps c_j and the friction terms,
    and in stick the stick force's terms are left out (they would only speed up W's own
    Newton convergence; W has no error control).
    """
    for k in range(data.size):
        data[k] = A[k] + cj * B[k]
    h = params[0].h
    prescribed = params[0].drive != DRIVE_FREE
    if params[0].stick:
        if prescribed:
            for k in pos_tip:  # v_0 row: h ω_p(t) − v_0
                data[k] = 0.0
            data[pos_f[2, 2]] = -1.0
            data[pos_f[0, 0]] = cj  # W row
        else:
            data[pos_f[0, 0]] = h  # ω row: hω − v_0
            data[pos_f[0, 2]] = -1.0
            data[pos_f[2, 2]] += cj * params[0].J / (h * h)
        _viscous_power_jacobian(y, data, pos_z, params, Kb, iv, iz, energy)
        return
    omega = wheel_speed(t, y[OMEGA], params, drive_t, drive_w)
    s = h * omega - y[iv[0]]
    F, dF, Pf, dP, r, dr, p = friction_state(s, y[ith[0]], y[iq[0]], y[XI], pstar, params, lam)
    if prescribed:
        data[pos_f[0, 0]] = cj
    # derivative of (s, θ0, q0, ξ) w.r.t. columns (ω, ξ, v0, θ0, q0)
    # column order: 0 ω, 1 ξ, 2 v0, 3 θ0, 4 q0
    for c in range(5):
        if c == 0:
            if prescribed:  # ω_p(t) is not an unknown
                continue
            gF, gP, gr = h * dF[0], h * dP[0], h * dr[0]
        elif c == 1:
            gF, gP, gr = dF[3], dP[3], dr[3]
        elif c == 2:
            gF, gP, gr = -dF[0], -dP[0], -dr[0]
        elif c == 3:
            gF, gP, gr = dF[1], dP[1], dr[1]
        else:
            gF, gP, gr = dF[2], dP[2], dr[2]
        if prescribed:
            data[pos_f[0, c]] -= h * omega * gF  # W row: −h F ω_p
        else:
            data[pos_f[0, c]] += h * gF  # ω row: +h F
        data[pos_f[1, c]] -= gr  # ξ row: −r
        data[pos_f[2, c]] -= gF  # v_0 row: −F
        data[pos_f[3, c]] -= beam_heat(params[0].gamma, gP)  # θ_0 row: −γ P_f
        if energy:
            data[pos_f[4, c]] -= gP  # E_f row: −P_f
    _viscous_power_jacobian(y, data, pos_z, params, Kb, iv, iz, energy)


@nb.njit(cache=True)
def _viscous_power_jacobian(y, data, pos_z, params, Kb, iv, iz, energy):
    """Entries of the z chain rows (viscous power d c² vᵀK_b v) in ``data``."""
    if energy:
        dc2 = params[0].d * params[0].c2
        nbd = iv.size
        nt = iz.size
        # d/dv_m of  -dc2 sum_{i in node j} v_i (K v)_i  =  -dc2 [ (K v)_m [m in node j] + sum_i v_i K_im ]
        for j in range(nt):
            lo = max(0, 2 * j - 2)
            hi = min(nbd, 2 * j + 4)
            for m in range(lo, hi):
                val = 0.0
                for c in range(2):
                    i = 2 * j + c
                    kim = _band_entry(Kb, i, m)
                    val += y[iv[i]] * kim
                    if i == m:
                        val += _kv_row(Kb, y, iv, i)
                data[pos_z[j, m - lo]] -= dc2 * val


@nb.njit(cache=True)
def _kv_row(Kb, y, iv, i):
    """(K_b v)_i with v = y[iv] and K_b in lower band storage."""
    bw = Kb.shape[0] - 1
    nbd = iv.size
    kv = Kb[0, i] * y[iv[i]]
    for k in range(1, bw + 1):
        if i + k < nbd:
            kv += Kb[k, i] * y[iv[i + k]]
        if i - k >= 0:
            kv += Kb[k, i - k] * y[iv[i - k]]
    return kv


@nb.njit(cache=True)
def _band_entry(ab, i, m):
    k = i - m
    if k < 0:
        k = -k
        i, m = m, i
    if k >= ab.shape[0]:
        return 0.0
    return ab[k, m]
