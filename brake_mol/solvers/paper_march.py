"""The time loop of the paper's fixed-step scheme (4.1)–(4.7), one numba call per block of
steps (the state carried between blocks in arrays: p*(t) is evaluated per block, memory is
O(saved outputs), and Ctrl-C and progress are seen between blocks), and its record of the
observation rows (:data:`brake_mol.solution.schema.COLUMNS`)."""

from __future__ import annotations

import math

import numba as nb

from brake_mol.fem.banded import ldl_solve, sym_band_matvec
from brake_mol.physics.contact import wheel_step
from brake_mol.physics.friction import contact_pressure, hardness, mu_law
from brake_mol.physics.heat import beam_heat
from brake_mol.solution.schema import Col
from brake_mol.solvers.observe import record_contact

#: Status of a run of :func:`_march`.
_OK, _STOPPED, _NONFINITE, _ENERGY = 0, 1, 2, 3
#: The blow-up watch's factor: a beam holding more than this times the energy put in has an
#: unstable mode (a stable run holds less than the input: friction dissipates the rest).
GROWTH = 4.0


@nb.njit(cache=True)
def _march(
    Lb,
    Db,
    Kb,
    Lt,
    Dt,
    Mt,
    wint,
    pstar,
    k,
    c2,
    d,
    h,
    J,
    gamma,
    kwe,
    alpha,
    delta_w,
    delta_star,
    lam,
    omega0,
    xi0,
    stop_omega,
    sign_mode,
    save_every,
    energy_floor,
    out_s,
    out_u,
    out_th,
    save_fields,
    prescribed,
    omega_p,
    theta_dev,
    clamp,
    beam,
    heat,
    state,
    n0,
    nsteps,
    isave,
):
    """Run the steps n0 + 1 … n0 + pstar.size − 1 of the scheme's ``nsteps``; returns
    (status, n_saved, step reached, stop time).

    ``pstar``, ``omega_p`` and ``theta_dev`` hold p*(t_n), ω_p(t_n) and θ_dev(t_n) for
    n = n0 … (one value: constant). The state is carried between calls in ``beam`` (rows u,
    v, M_b v, K_b u, K_b v, work), ``heat`` (rows θ, work) and ``state`` (ω, ξ, p, W_drive,
    W_visc, W_fric, E_kin, E_strain); with n0 = 0 they are initialised and the first row
    recorded. ``isave``: the rows saved so far.

    out_s[i, :] = the observation row (:data:`brake_mol.solution.schema.COLUMNS`). With
    ``prescribed``, ω_n = omega_p[n] replaces (4.2) and the drive's work
    W_drive += k h F_{n−1} ω_n is summed; there is no stop.

    Blow-up watch: the beam's energy ½vᵀM_b v + ½c²uᵀK_b u can only come from the wheel
    (½J(ω0² − ω²), or the drive's work): it trips when the beam holds more than
    :data:`GROWTH` times the energy put in so far plus ``energy_floor`` (the strain energy of
    the static deflection under the largest friction force, (λ1 max p*)²/(6c²), which a
    stuck beam may hold) — a mode growing from rounding, not a physical state.
    """
    nb_ = Db.size
    nt = Dt.size
    n1 = n0 + pstar.size - 1
    u, v, Mv, Ku, Kv, rhs = beam[0], beam[1], beam[2], beam[3], beam[4], beam[5]
    th, rt = heat[0], heat[1]
    # the clamp at θ_dev (lifted, :mod:`brake_mol.fem.heat`): clamp = (M_t(n−1, n),
    # k_B K_t(n−1, n), w_n), theta_dev[n − n0] its value at step n (one value: constant)
    cm, cs, cw = clamp[0], clamp[1], clamp[2]
    vary = theta_dev.size > 1
    dc2 = d * c2
    t_stop = -1.0
    status = _OK
    if n0 == 0:
        beam[:, :] = 0.0
        heat[:, :] = 0.0
        state[:] = 0.0
        state[0] = omega_p[0] if prescribed else omega0
        state[1] = xi0
        state[2] = contact_pressure(pstar[0], alpha, cw * theta_dev[0], delta_w, xi0)
    omega, xi, p = state[0], state[1], state[2]
    w_drive, w_visc, w_fric = state[3], state[4], state[5]
    e_kin, e_strain = state[6], state[7]
    if n0 == 0:  # initial record
        record_state(out_s, out_u, out_th, 0, 0.0, h, lam, delta_star, sign_mode, gamma,
                     save_fields, beam, heat, state, theta_dev[0])  # fmt: skip
        isave = 1
    n = n0
    for n in range(n0 + 1, n1 + 1):
        # friction from step n-1
        s_prev = h * omega - v[0]
        mu = mu_law(abs(s_prev), th[0], lam)
        muH = mu * hardness(p, delta_star)
        F = muH * _direction(s_prev, sign_mode)
        # (4.1): Mv and Ku hold M_b v_{n-1} and K_b u_{n-1}
        for i in range(nb_):
            rhs[i] = Mv[i] - k * c2 * Ku[i]
        rhs[0] += k * F
        for i in range(nb_):
            Mv[i] = rhs[i]
        ldl_solve(Lb, Db, rhs)
        for i in range(nb_):
            v[i] = rhs[i]
        sym_band_matvec(Kb, v, Kv)
        vKv = 0.0
        for i in range(nb_):
            vKv += v[i] * Kv[i]
        # (4.2)
        omega_old = omega
        omega = wheel_step(omega, k, h, F, J, prescribed, omega_p[n - n0 if prescribed else 0])
        if prescribed:
            w_drive += k * h * F * omega
        # (4.3)
        s_abs = abs(v[0] - h * omega)
        xi += k * kwe * p * s_abs
        # (4.4)
        sym_band_matvec(Mt, th, rt)
        rt[0] += k * beam_heat(gamma, muH * s_abs)
        th_n = theta_dev[n - n0] if vary else theta_dev[0]
        th_o = theta_dev[n - 1 - n0] if vary else theta_dev[0]
        rt[nt - 1] -= cm * (th_n - th_o) + k * cs * th_n  # the clamp, implicit Euler
        ldl_solve(Lt, Dt, rt)
        thint = cw * th_n
        for i in range(nt):
            th[i] = rt[i]
            thint += wint[i] * rt[i]
        # (4.6)
        p = contact_pressure(pstar[n - n0], alpha, thint, delta_w, xi)
        # (4.7) and the products the next step needs: K u_n = K u_{n-1} + k K v_n,
        # M v_n = rhs_n - k d c² K v_n (from (4.1) itself)
        vMv = 0.0
        uKu = 0.0
        for i in range(nb_):
            u[i] += k * v[i]
            Ku[i] += k * Kv[i]
        for i in range(nb_):
            Mv[i] -= k * dc2 * Kv[i]
            vMv += v[i] * Mv[i]
            uKu += u[i] * Ku[i]
        e_kin = 0.5 * vMv
        e_strain = 0.5 * c2 * uKu
        w_visc += k * dc2 * vKv
        w_fric += k * muH * s_abs
        t = n * k
        # blow-up watch
        e_beam = e_kin + e_strain
        if not (math.isfinite(e_beam) and math.isfinite(omega) and math.isfinite(th[0])):
            status = _NONFINITE
        elif e_beam > GROWTH * (
            (w_drive if prescribed else 0.5 * J * (omega0 * omega0 - omega * omega)) + energy_floor
        ):
            status = _ENERGY
        if omega <= stop_omega and status == _OK and not prescribed:
            t_stop = t - k + k * (omega_old - stop_omega) / (omega_old - omega)
            status = _STOPPED
        if status != _OK or n % save_every == 0 or n == nsteps:
            _carry(state, omega, xi, p, w_drive, w_visc, w_fric, e_kin, e_strain)
            record_state(out_s, out_u, out_th, isave, t, h, lam, delta_star, sign_mode, gamma,
                         save_fields, beam, heat, state, th_n)  # fmt: skip
            isave += 1
        if status != _OK:
            break
    _carry(state, omega, xi, p, w_drive, w_visc, w_fric, e_kin, e_strain)
    return status, isave, n, t_stop


@nb.njit(cache=True)
def _carry(state, omega, xi, p, w_drive, w_visc, w_fric, e_kin, e_strain):
    """The scalars of the scheme into ``state`` (the layout of :func:`_march`)."""
    state[0], state[1], state[2] = omega, xi, p
    state[3], state[4], state[5] = w_drive, w_visc, w_fric
    state[6], state[7] = e_kin, e_strain


@nb.njit(cache=True)
def _direction(s, sign_mode):
    """The friction direction: sgn(s) (``slip_sign="kept"``) or +1 (``"paper"``)."""
    if sign_mode == 0:
        return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    return 1.0


@nb.njit(cache=True)
def _record(
    out_s,
    out_u,
    out_th,
    i,
    t,
    omega,
    u,
    th,
    xi,
    p,
    pf,
    s,
    e_kin,
    e_strain,
    w_visc,
    w_fric,
    save_fields,
    F,
    w_drive,
    gamma,
    th_clamp,
):
    row = out_s[i]
    row[Col.T] = t
    row[Col.OMEGA] = omega
    row[Col.TIP_DISPLACEMENT] = u[0]
    row[Col.TIP_TEMPERATURE] = th[0]
    row[Col.WEAR] = xi
    record_contact(row, gamma, p, pf, s, F)
    row[Col.KINETIC] = e_kin
    row[Col.STRAIN] = e_strain
    row[Col.VISCOUS_WORK] = w_visc
    row[Col.FRICTION_WORK] = w_fric
    row[Col.DRIVE_WORK] = w_drive
    if save_fields:
        for j in range(out_u.shape[1] - 1):
            out_u[i, j] = u[2 * j]
        if th.size == out_th.shape[1]:  # the exchange condition: θ(1) is a dof
            for j in range(th.size):
                out_th[i, j] = th[j]
        else:
            for j in range(out_th.shape[1] - 1):
                out_th[i, j] = th[j]
            out_th[i, out_th.shape[1] - 1] = th_clamp


@nb.njit(cache=True)
def record_state(
    out_s, out_u, out_th, i, t, h, lam, delta_star, sign_mode, gamma, save_fields, beam, heat,
    state, th_clamp,
):  # fmt: skip
    """Record the carried state (:func:`_march`'s ``beam``, ``heat``, ``state``) at time t as
    row i: where a run cut between two blocks was (Ctrl-C)."""
    u, v, th = beam[0], beam[1], heat[0]
    omega, xi, p = state[0], state[1], state[2]
    s_n = h * omega - v[0]
    mu_n = mu_law(abs(s_n), th[0], lam)
    _record(
        out_s,
        out_u,
        out_th,
        i,
        t,
        omega,
        u,
        th,
        xi,
        p,
        mu_n * hardness(p, delta_star) * abs(s_n),
        s_n,
        state[6],
        state[7],
        state[4],
        state[5],
        save_fields,
        mu_n * hardness(p, delta_star) * _direction(s_n, sign_mode),
        state[3],
        gamma,
        th_clamp,
    )
