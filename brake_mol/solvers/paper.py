"""The paper's fixed-step scheme (4.1)–(4.7), as a method of its own (SPEC §6 ``paper``).

Per step n, with μ, H(p), p and the slip direction taken from step n − 1:

    (M_b + k d c² K_b) v_n = M_b v_{n−1} − k c² K_b u_{n−1} + k F_{n−1} e_tip      (4.1)
    J (ω_n − ω_{n−1}) / k   = −h F_{n−1}   (or ω_n = ω_p(t_n), prescribed)          (4.2)
    (ξ_n − ξ_{n−1}) / k     = k_we p_{n−1} |v_n(0) − h ω_n|                       (4.3)
    (M_t + k k_B K_t) θ_n   = M_t θ_{n−1} + k γ μ_{n−1} H(p_{n−1}) |v_n(0) − hω_n| e_0   (4.4)
    p_n = (p*_n + α ∫θ_n − δ_w ξ_n)₊                                               (4.6)
    u_n = u_{n−1} + k v_n                                                         (4.7)

with F_{n−1} = μ_{n−1} H(p_{n−1}) σ_{n−1}, μ_{n−1} = μ(|s_{n−1}|, θ_{n−1}(0)),
s_{n−1} = h ω_{n−1} − v_{n−1}(0), and σ_{n−1} = sgn(s_{n−1}) (``slip_sign="kept"``) or
σ ≡ 1 (``slip_sign="paper"``, the paper's permanent-slip assumption). The slip magnitude in
(4.3)–(4.4) uses the new v_n, ω_n, as the paper prints it. The two constant matrices are
factorised once (band LDLᵀ); a step costs one banded solve, one banded product and O(n)
vector work. The whole time loop runs in numba.
"""
from __future__ import annotations

import math
import time
from functools import lru_cache

import numba as nb
import numpy as np

from brake_mol.physics.contact import device_varies
from brake_mol.physics.contact import wheel_step
from brake_mol.errors import FAILURE_CODES, InstabilityError, SceneError
from brake_mol.fem import BeamFEM, HeatFEM
from brake_mol.fem.banded import ldl_factor, ldl_solve, sym_band_matvec
from brake_mol.physics.friction import contact_pressure, friction_parameters, hardness, kernel_for, mu_law
from brake_mol.scene.scene import Scene
from brake_mol.physics.heat import beam_heat
from brake_mol.solution.result import Solution
from brake_mol.solution.schema import N_COLUMNS, Col
from brake_mol.solvers.observe import record_contact

SLIP_SIGNS = {"kept": 0, "paper": 1}

# Status codes returned by the kernel.
_OK, _STOPPED, _NONFINITE, _ENERGY = 0, 1, 2, 3
#: The blow-up watch's factor: a beam holding more than this times the energy put in has an
#: unstable mode (a stable run holds less than the input: friction dissipates the rest).
GROWTH = 4.0


@lru_cache(maxsize=32)
def _beam_lambda_max(n_elements: int) -> float:
    """Largest generalised eigenvalue of K_b v = λ M_b v (≈ 3585.34 n⁴ for Hermite cubics)."""
    import scipy.sparse.linalg as spl

    beam = BeamFEM(n_elements)
    return float(spl.eigsh(beam.stiffness.tocsc(), k=1, M=beam.mass.tocsc(), which="LA",
                           return_eigenvectors=False, tol=1e-10)[0])


def stability_limit(scene: Scene) -> float:
    """The largest Δt at which the scheme is stable on ``scene``'s mesh (friction-free modal
    analysis, validated in validation/stability_map.md).

    Per beam mode λ of K_b v = λ M_b v the update (4.1)/(4.7) has the amplification matrix
    with trace (2 + a − b)/(1 + a) and determinant 1/(1 + a), a = Δt d c²λ, b = Δt² c²λ; it
    is stable while b < 4 + 2a, i.e. Δt < Δt* = d + √(d² + 4/(c²λ_max)): 2d on fine meshes,
    2/(c√λ_max) without viscosity.
    """
    lam = _beam_lambda_max(scene.n_elements)
    return scene.d + math.sqrt(scene.d ** 2 + 4.0 / (scene.c2 * lam))


@nb.njit(cache=True)
def _march(Lb, Db, Kb, Lt, Dt, Mt, wint, pstar, k, c2, d, h, J, gamma, kwe, alpha,
           delta_w, delta_star, lam, omega0, xi0, stop_omega, sign_mode,
           save_every, energy_floor, out_s, out_u, out_th, save_fields, prescribed, omega_p,
           theta_dev, clamp):
    """Run the scheme; returns (status, n_saved, step reached, stop time).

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
    nsteps = pstar.size - 1
    u = np.zeros(nb_)
    v = np.zeros(nb_)
    Mv = np.zeros(nb_)
    Ku = np.zeros(nb_)
    Kv = np.zeros(nb_)
    rhs = np.zeros(nb_)
    th = np.zeros(nt)
    rt = np.zeros(nt)
    omega = omega_p[0] if prescribed else omega0
    xi = xi0
    # the clamp at θ_dev (lifted, :mod:`brake_mol.fem.heat`): clamp = (M_t(n−1, n),
    # k_B K_t(n−1, n), w_n), theta_dev[n] its value at step n (one value: constant)
    cm, cs, cw = clamp[0], clamp[1], clamp[2]
    vary = theta_dev.size > 1
    thint = cw * theta_dev[0]
    p = contact_pressure(pstar[0], alpha, thint, delta_w, xi)
    w_drive = 0.0
    w_visc = 0.0
    w_fric = 0.0
    e_kin = 0.0
    e_strain = 0.0
    dc2 = d * c2
    t_stop = -1.0
    status = _OK
    # initial record
    s0 = h * omega - v[0]
    mu0 = mu_law(abs(s0), th[0], lam)
    _record(out_s, out_u, out_th, 0, 0.0, omega, u, th, xi, p, mu0 * hardness(p, delta_star) * abs(s0),
            s0, e_kin, e_strain, w_visc, w_fric, save_fields,
            mu0 * hardness(p, delta_star) * _direction(s0, sign_mode), w_drive, gamma,
            theta_dev[0])
    isave = 1
    n = 0
    for n in range(1, nsteps + 1):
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
        omega = wheel_step(omega, k, h, F, J, prescribed, omega_p[n if prescribed else 0])
        if prescribed:
            w_drive += k * h * F * omega
        # (4.3)
        s_abs = abs(v[0] - h * omega)
        xi += k * kwe * p * s_abs
        # (4.4)
        sym_band_matvec(Mt, th, rt)
        rt[0] += k * beam_heat(gamma, muH * s_abs)
        th_n = theta_dev[n] if vary else theta_dev[0]
        th_o = theta_dev[n - 1] if vary else theta_dev[0]
        rt[nt - 1] -= cm * (th_n - th_o) + k * cs * th_n  # the clamp, implicit Euler
        ldl_solve(Lt, Dt, rt)
        thint = cw * th_n
        for i in range(nt):
            th[i] = rt[i]
            thint += wint[i] * rt[i]
        # (4.6)
        p = contact_pressure(pstar[n], alpha, thint, delta_w, xi)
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
        elif e_beam > GROWTH * ((w_drive if prescribed else 0.5 * J * (omega0 * omega0
                                                                        - omega * omega))
                                + energy_floor):
            status = _ENERGY
        if omega <= stop_omega and status == _OK and not prescribed:
            t_stop = t - k + k * (omega_old - stop_omega) / (omega_old - omega)
            status = _STOPPED
        if status != _OK or n % save_every == 0 or n == nsteps:
            s_n = h * omega - v[0]
            mu_n = mu_law(abs(s_n), th[0], lam)
            _record(out_s, out_u, out_th, isave, t, omega, u, th, xi, p,
                    mu_n * hardness(p, delta_star) * abs(s_n), s_n, e_kin, e_strain, w_visc,
                    w_fric, save_fields, mu_n * hardness(p, delta_star) *
                    _direction(s_n, sign_mode), w_drive, gamma, th_n)
            isave += 1
        if status != _OK:
            break
    return status, isave, n, t_stop


@nb.njit(cache=True)
def _direction(s, sign_mode):
    """The friction direction: sgn(s) (``slip_sign="kept"``) or +1 (``"paper"``)."""
    if sign_mode == 0:
        return 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    return 1.0


def _clamp(scene, heat) -> np.ndarray:
    """(M_t(n−1, n), k_B K_t(n−1, n), w_n) of the clamp (:mod:`brake_mol.fem.heat`)."""
    cm, cs, cw = heat.clamp_coefficients
    return np.array([cm, scene.k_beam * cs, cw])


@nb.njit(cache=True)
def _record(out_s, out_u, out_th, i, t, omega, u, th, xi, p, pf, s, e_kin, e_strain, w_visc,
            w_fric, save_fields, F, w_drive, gamma, th_clamp):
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
        for j in range(out_th.shape[1] - 1):
            out_th[i, j] = th[j]
        out_th[i, out_th.shape[1] - 1] = th_clamp


def simulate_paper(scene: Scene, spec) -> Solution:
    """Integrate ``scene`` with the paper's fixed-step scheme (4.1)–(4.7).

    Parameters
    ----------
    scene : Scene
        The problem. ``eps`` and ``regularization`` are not used: the scheme takes the exact
        sgn and |s| (SPEC §6).
    spec : RunSpec
        The checked options (:func:`brake_mol.solvers.spec.make_spec`):
    dt : float
        Time step k; adjusted to t_end/N with N = ⌈t_end/dt⌉ so the grid ends at t_end.
    slip_sign : {"kept", "paper"}
        Friction direction: sgn(s_{n−1}) (default), or +1 always (the paper's permanent slip).
    integral : {"exact", "right"}
        ∫θ in (4.6): exact P1 integral (default) or the paper's right-endpoint sum.
    save_every : int, optional
        Save every this many steps (default: about 1000 saved times in all).
    fields : bool
        Keep the beam fields u(x,t), θ(x,t) at the saved times.
    progress : ignored
        The whole time loop is one numba call (no progress to show).
    allow_unstable : bool
        Run at a Δt at or above :func:`stability_limit` (to watch the blow-up, as the
        stability map does); refused otherwise.

    Returns
    -------
    Solution

    Raises
    ------
    InstabilityError
        When the beam energy or any state grows beyond a physical bound (the scheme is
        stable only for dt < 2d on fine meshes, SPEC §6).
    """
    o = spec.solver
    dt, slip_sign, integral, allow_unstable = (o["dt"], o["slip_sign"], o["integral"],
                                               o["allow_unstable"])
    save_every, fields = spec.save.save_every, spec.save.fields
    wall0 = time.perf_counter()
    if scene.t_end / dt > 1e9:
        raise SceneError(f"t_end = {scene.t_end:g} with dt = {dt!r}: {scene.t_end / dt:.3g} "
                         "steps, more than the 1e9 the fixed-step scheme allows (it would run "
                         "for days); lower t_end or raise dt")
    nsteps = int(math.ceil(scene.t_end / dt - 1e-9))
    k = scene.t_end / nsteps
    limit = stability_limit(scene)
    if k >= limit and not allow_unstable:
        raise SceneError(
            f"dt = {dt!r} is at or above the paper scheme's stability limit dt* = {limit:.6g} "
            f"on this mesh ({scene.n_elements} elements, d = {scene.d:g}, c2 = {scene.c2:g}: "
            f"dt* = d + sqrt(d^2 + 4/(c2 lambda_max)), 2d on fine meshes); use dt < "
            f"{limit:.4g}, or allow_unstable=True to watch it blow up")
    if save_every is None:
        save_every = max(1, nsteps // 1000)
    beam = BeamFEM(scene.n_elements)
    heat = HeatFEM(scene.n_elements)
    Lb, Db = ldl_factor(beam.mass_band + k * scene.d * scene.c2 * beam.stiffness_band)
    Lt, Dt = ldl_factor(heat.mass_band + k * scene.k_beam * heat.stiffness_band)
    wint = heat.integral_weights if integral == "exact" else heat.right_endpoint_weights
    pstar = scene.p_star_at(np.arange(nsteps + 1) * k)
    lam = friction_parameters(scene)
    march = kernel_for(_march, scene)
    nsave = nsteps // save_every + 3
    nx = scene.n_elements + 1
    out_s = np.zeros((nsave, N_COLUMNS))
    out_u = np.zeros((nsave if fields else 1, nx))
    out_th = np.zeros((nsave if fields else 1, nx))
    prescribed = scene.omega_prescribed is not None
    omega_p = scene.omega_prescribed_at(np.arange(nsteps + 1) * k) if prescribed else \
        np.zeros(1)
    # the strain energy of the static deflection under the largest friction force λ1 max p*
    # (what a stuck beam holds); an unstable mode passes it within a few growth periods
    f_ref = scene.lambda1 * float(np.max(pstar))
    energy_floor = f_ref * f_ref / (6.0 * scene.c2)
    t_setup = time.perf_counter() - wall0
    status, nsaved, nreached, t_stop = march(
        Lb, Db, beam.stiffness_band, Lt, Dt, heat.mass_band, wint, pstar, k,
        scene.c2, scene.d, scene.h, scene.J, scene.gamma, scene.k_wear, scene.alpha_eff,
        scene.delta_w_eff, scene.delta_star, lam, scene.omega0, scene.xi0,
        scene.stop_omega, SLIP_SIGNS[slip_sign], int(save_every), energy_floor, out_s, out_u,
        out_th, fields, prescribed, np.asarray(omega_p, dtype=float),
        scene.theta_dev_at(np.arange(nsteps + 1) * k) if device_varies(scene) else
        np.array([float(scene.theta_dev)]), _clamp(scene, heat))
    wall = time.perf_counter() - wall0
    S = out_s[:nsaved]
    failure = None
    if status in (_NONFINITE, _ENERGY):
        t_fail, om = S[-1, Col.T], S[-1, Col.OMEGA]
        e_beam = S[-1, Col.KINETIC] + S[-1, Col.STRAIN]
        what = ("a state became non-finite" if status == _NONFINITE else
                f"beam energy grew to {e_beam:.3g}, more than {GROWTH:g}x the energy put in")
        failure = (FAILURE_CODES["unstable"], (
            f"paper scheme unstable at t = {t_fail:.6g} (step {nreached}, dt = {k:.3g}, "
            f"omega = {om:.6g}): {what}, tip u = {S[-1, Col.TIP_DISPLACEMENT]:.3g}. The scheme "
            f"needs dt < dt* = {limit:.4g} on this mesh (dt < 2d on fine meshes)" +
            ("" if k >= limit else "; it went unstable below dt*, through the friction terms: "
             "reduce dt")))
    sol = Solution.from_observations(
        scene, "paper", S, energy=True, failure=failure,
        fields=(S[:, Col.T].copy(), out_u[:nsaved].copy(), out_th[:nsaved].copy()) if fields
        else None,
        stop_time=float(t_stop) if status == _STOPPED else None,
        stats={"steps": int(nreached), "rejected_steps": 0, "function_evals": int(nreached),
               "jacobian_evals": 0, "linear_solves": 2 * int(nreached), "dt": k,
               "factorizations": 2, "setup_time": t_setup, "wall_time": wall,
               "solver_time": wall - t_setup},
        options=spec.options())
    if failure is not None:
        raise InstabilityError(failure[1], t=float(S[-1, Col.T]), omega=float(S[-1, Col.OMEGA]),
                               step=k, code=failure[0], partial=sol)
    return sol
