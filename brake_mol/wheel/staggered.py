"""The staggered coupling (SPEC §5): the wheel field integrated after the mechanics.

The field is one-way coupled (nothing reads θ_w back in the paper's model), so by default it
is integrated after the mechanics from the recorded P_f(t), u(0,t) and ω(t)
(:func:`wheel_field`): exactly in time in the eigenmodes of the wheel's operator
(:mod:`brake_mol.fem.modes`; the patch load linear between samples of its path), or by BDF2
with one factorisation.
"""

from __future__ import annotations

import math
import time

import numba as nb
import numpy as np
from scipy.integrate import cumulative_trapezoid

from brake_mol.errors import SceneError
from brake_mol.fem.modes import decay_weights, load_and_step
from brake_mol.physics.heat import wheel_heat
from brake_mol.wheel.mesh import WheelMesh
from brake_mol.wheel.operators import WheelField
from brake_mol.wheel.patch import (
    accumulate_patch_load,
    patch_modal_load,
    patch_speed,
    patch_weights,
)
from brake_mol.wheel.result import WheelResult, warn_off_face

__all__ = ["wheel_field"]


def _angle(t, omega):
    """Θ(t) = ∫ω dt by the trapezoid rule on the recorded samples."""
    return cumulative_trapezoid(omega, t, initial=0.0)


def wheel_field(
    sol,
    mesh: WheelMesh | None = None,
    dt: float | None = None,
    snapshot_times="auto",
    substeps: int | None = None,
    integrator: str = "modal",
) -> WheelResult:
    """The wheel's temperature field from a mechanics Solution (staggered, one-way coupling).

    ``integrator="modal"`` (default): exact in time. In the eigenmodes of (A, M)
    (:class:`~brake_mol.fem.modes.TensorModes`) M θ' + A θ = b(t) is a set of scalar ODEs,
    stepped exactly for a load linear between ``substeps`` samples of the recorded patch
    path per step; outputs at every step. The only time error is that sampling of the moving
    patch (second order in dt/substeps), and a step touches only the face rows of the modes.

    ``integrator="bdf2"``: BDF2 with a fixed step (implicit Euler for the first), the load
    averaged over each step from ``substeps`` samples; one factorisation per step size
    (:class:`~brake_mol.fem.cylinder.FourierBandSolver`). Kept as the cross-check.

    Parameters
    ----------
    sol : Solution
        Needs P_f(t), u(0,t), ω(t) on ``sol.t`` (every step, or a fine output grid).
    mesh : WheelMesh, optional
        Default :meth:`WheelMesh.for_path` (2.5 elements per patch radius over the band the
        recorded patch path sweeps).
    dt : float, optional
        Output step (modal) or time step (BDF2). Default: the patch moves a quarter of its
        radius per step over the material (:func:`patch_speed`), at most t_end/600.
        Measured on Example 1 (validation/wheel_field.md): BDF2 at that step is 2–4 % below
        the dt → 0 peak surface temperature, the modal integrator with its default substeps
        within 0.1 %.
    snapshot_times : sequence of float, "auto" or None
        Times at which the contact face is kept ("auto": four evenly spaced, end included).
    substeps : int, optional
        Samples of the patch path per step: modal default 4 (the load is linear between
        them, its heat the exact integral of the recorded power), BDF2 default 8 (averaged
        into the step's load).
    integrator : {"modal", "bdf2"}
    """
    wall0 = time.perf_counter()
    s = sol.scene
    if integrator not in ("modal", "bdf2"):
        raise SceneError(f"wheel integrator = {integrator!r}: must be 'modal' or 'bdf2'")
    substeps = (4 if integrator == "modal" else 8) if substeps is None else substeps
    F = WheelField(s, mesh or WheelMesh.for_path(s, sol))
    t_end = float(sol.t[-1])
    ang_rec = _angle(sol.t, sol.omega)
    if dt is None:
        dt = min(s.patch_radius / (4.0 * patch_speed(sol)), t_end / 600)
    if not (dt > 0 and math.isfinite(dt)):
        raise SceneError(f"wheel dt = {dt!r}: must be > 0")
    if not (isinstance(substeps, int) and substeps >= 1):
        raise SceneError(f"substeps = {substeps!r}: must be an integer >= 1")
    N = max(2, int(math.ceil(t_end / dt)))
    dt = t_end / N
    tg = np.linspace(0.0, t_end, N + 1)
    P = wheel_heat(s.gamma, np.asarray(sol.frictional_power, dtype=float))
    if isinstance(snapshot_times, str):
        snapshot_times = np.linspace(0.0, t_end, 5)[1:]
    snaps_t = [] if snapshot_times is None else sorted(float(x) for x in snapshot_times)
    if integrator == "modal":
        return _modal_field(sol, F, tg, P, ang_rec, substeps, snaps_t, wall0)
    return _bdf2_field(sol, F, tg, dt, P, ang_rec, substeps, snaps_t, wall0)


def _bdf2_field(sol, F, tg, dt, P, ang_rec, substeps, snaps_t, wall0) -> WheelResult:
    """:func:`wheel_field` with BDF2 on the fixed step ``dt`` of the grid ``tg`` (implicit
    Euler for the first step), the load averaged over each step from ``substeps`` samples of
    the patch path."""
    s = sol.scene
    N, t_end = tg.size - 1, float(sol.t[-1])
    # the patch path at sub-samples centred on each new time level: the average of the load
    # over [t_{n+1} − dt/2, t_{n+1} + dt/2] is b(t_{n+1}) + O(dt²), so BDF2 stays second
    # order while the patch's discrete positions are smeared into a continuous track (an
    # average over [t_n, t_{n+1}] would lag by dt/2: first order)
    # (the first, implicit-Euler step averages over [0, 3dt/2]: BDF2's heat content
    # 3/2 H_n − 1/2 H_{n−1} then equals the heat that entered by t_n + dt/2, exactly)
    frac = (np.arange(substeps) + 0.5) / substeps
    ts = tg[1:, None] + (frac - 0.5)[None, :] * dt
    ts[0] = frac * 1.5 * dt
    ts = np.minimum(ts.ravel(), t_end)
    u_s = np.interp(ts, sol.t, sol.tip_displacement)
    a_s = np.interp(ts, sol.t, ang_rec)
    p_s = np.interp(ts, sol.t, P) / substeps
    theta = np.full(F.mesh.size, s.theta_w0)
    S = F.fourier_solver()
    t_factor = time.perf_counter()
    S.factor(1.0, dt)  # first step: implicit Euler
    t_factor = time.perf_counter() - t_factor
    out_ct, out_max, out_min, out_heat, out_in, out_lost = [], [], [], [], [0.0], [0.0]
    snapshot_t, snapshots, snap_i = [], [], 0
    amb_total = float(F.ambient_load.sum())
    prev = None
    q_in = q_lost = off_max = 0.0
    t_load = t_solve = t_refactor = 0.0
    rhs = np.empty(F.mesh.size)
    u_g = np.interp(tg, sol.t, sol.tip_displacement)
    a_g = np.interp(tg, sol.t, ang_rec)

    def record(n, th):
        nonlocal snap_i, off_max
        nodes, w, _, _, off = F.patch(u_g[n], a_g[n])
        off_max = max(off_max, off)
        out_ct.append(float(w @ th[nodes]))
        out_max.append(float(th.max()))
        out_min.append(float(th.min()))
        out_heat.append(float(F.volume_weights @ th - s.theta_w0 * F.volume_weights.sum()))
        while snap_i < len(snaps_t) and snaps_t[snap_i] <= tg[n] + 0.5 * dt:
            snapshot_t.append(tg[n])
            snapshots.append(F.face(th).copy())
            snap_i += 1

    record(0, theta)
    b = np.empty(F.mesh.size)
    hist = np.empty(F.mesh.size)
    for n in range(N):
        c0 = time.perf_counter()
        b[:] = F.ambient_load
        accumulate_patch_load(
            b,
            u_s,
            a_s,
            p_s,
            n * substeps,
            (n + 1) * substeps,
            *F.patch_quadrature,
            *F.patch_buffers,
        )
        if prev is None:
            hist[:] = theta
        else:
            np.multiply(theta, 2.0, out=hist)
            hist -= 0.5 * prev
        F.apply(1.0, hist, 0.0, hist, out=rhs)
        rhs += dt * b
        c1 = time.perf_counter()
        if n == 1:
            c = time.perf_counter()
            S.factor(1.5, dt)  # then BDF2
            t_refactor = time.perf_counter() - c
            t_factor += t_refactor
        new = S.solve(rhs)
        t_solve += time.perf_counter() - c1
        t_load += c1 - c0
        # heat accounting of the scheme: heat_in[n] − heat_lost[n] = 3/2 H_n − 1/2 H_{n−1}
        # − H_0 (the first step counts 3/2: Euler's H_1 − H_0 enters BDF2's Ĥ_1 so)
        w_n = 1.5 * dt if n == 0 else dt
        q_in += w_n * float(b.sum() - amb_total)
        q_lost += w_n * float(F.robin_weights @ new - amb_total)  # net h*(θ − θ_amb)
        prev, theta = theta, new
        out_in.append(q_in)
        out_lost.append(q_lost)
        record(n + 1, theta)
    warn_off_face(s, off_max)
    stats = {
        "coupling": "staggered",
        "integrator": "bdf2",
        "h": s.h,
        "mesh": F.mesh.shape,
        "unknowns": F.mesh.size,
        "steps": N,
        "dt": dt,
        "substeps": substeps,
        "factor_time": t_factor,
        "load_time": t_load,
        "solve_time": t_solve - t_refactor,
        "wall_time": time.perf_counter() - wall0,
        "patch_off_face": off_max,
    }
    return WheelResult(
        t=tg,
        contact_temperature=np.array(out_ct),
        max_temperature=np.array(out_max),
        heat=np.array(out_heat),
        heat_in=np.array(out_in),
        heat_lost=np.array(out_lost),
        snapshot_t=np.array(snapshot_t),
        snapshots=snapshots,
        angles=a_g,
        model="field",
        stats=stats,
        mesh=F.mesh,
        min_temperature=np.array(out_min),
    )


def _modal_field(sol, F, tg, P, ang_rec, substeps, snaps_t, wall0) -> WheelResult:
    """:func:`wheel_field` with the modal integrator: exact steps of η' + Λη = Vᵀ b(t) for b
    linear between the samples t_n + k dt/substeps of the patch path."""
    s = sol.scene
    c0 = time.perf_counter()
    T = F.modes()
    t_modes = time.perf_counter() - c0
    nm, nl, nr = T.lam.shape
    nphi, nx = F.mesh.phi.size, F.mesh.x.size
    N, dt = tg.size - 1, float(tg[1] - tg[0])
    h = dt / substeps
    ts = np.linspace(0.0, tg[-1], N * substeps + 1)
    u_s = np.interp(ts, sol.t, sol.tip_displacement)
    a_s = np.interp(ts, sol.t, ang_rec)
    p_s = np.interp(ts, sol.t, P)
    # the sub-steps' mean power, exact for the recorded (piecewise-linear) P: the heat input
    # is ∫P dt of the mechanics whatever the sampling
    cum = cumulative_trapezoid(P, sol.t, initial=0.0)
    cum_s = np.interp(ts, sol.t, cum)
    cum_s[-1] = cum[-1]
    p_bar = np.diff(cum_s) / h
    E, a0, a1 = (np.ascontiguousarray(x.reshape(-1)) for x in decay_weights(T.lam, h))
    # heat content and Robin loss: φ-uniform weights, so only the m = 0 coefficients count
    # (Parseval for the rfft: Σ_j a_j b_j = â_0 b̂_0 / n_φ when a is uniform in φ)
    cH = T.project(F.volume_weights)[0].real.reshape(-1) / nphi
    cR = T.project(F.robin_weights)[0].real.reshape(-1) / nphi
    amb_total = float(F.ambient_load.sum())
    pairs = lambda z: np.ascontiguousarray(np.stack([z.real, z.imag], -1).reshape(-1, 2))
    g_amb = pairs(T.project(F.ambient_load))
    c_amb = (a0 + a1)[:, None] * g_amb
    eta = pairs(T.coefficients(np.full(F.mesh.size, s.theta_w0), F.M))
    g = np.zeros((2,) + eta.shape)  # the load at the two ends of a sub-step
    nlr = nl * nr
    H0 = float(cH @ eta[:nlr, 0])
    quad = F.patch_quadrature + F.patch_buffers
    march = (
        E,
        a0,
        a1,
        c_amb,
        T.face_weights,
        T.twiddle,
        nm,
        cR,
        T.lam[0].reshape(-1),
        g_amb[:nlr, 0].copy(),
        h,
        amb_total,
        u_s,
        a_s,
        p_s,
        p_bar,
    )

    out_ct, out_max, out_min, out_heat, out_in, out_lost = [], [], [], [], [0.0], [0.0]
    snapshot_t, snapshots = [], []
    off_max = q_in = q_lost = 0.0
    snap_i = 0
    t_load = t_face = 0.0

    def record(n):
        nonlocal snap_i, off_max
        face = T.face(eta.view(np.complex128).reshape(nm, nl, nr)).reshape(-1)
        nodes, w, _, _, off = F.patch(u_s[n * substeps], a_s[n * substeps])
        off_max = max(off_max, off)
        out_ct.append(float(w @ face[nodes // nx]))
        out_max.append(float(face.max()))
        out_min.append(float(face.min()))
        out_heat.append(float(cH @ eta[:nlr, 0]) - H0)
        while snap_i < len(snaps_t) and snaps_t[snap_i] <= tg[n] + 0.5 * dt:
            snapshot_t.append(tg[n])
            snapshots.append(face.reshape(nr, nphi).copy())
            snap_i += 1

    record(0)
    patch_modal_load(0, g[0], *quad, T.face_weights, T.twiddle, u_s, a_s, p_s)
    parity = np.zeros(1, dtype=np.int64)
    for n in range(N):
        c1 = time.perf_counter()
        q_lost += _modal_march(n * substeps, (n + 1) * substeps, eta, g, parity, *march, *quad)
        q_in = float(cum_s[(n + 1) * substeps])
        c2 = time.perf_counter()
        out_in.append(q_in)
        out_lost.append(q_lost)
        record(n + 1)
        t_load += c2 - c1
        t_face += time.perf_counter() - c2
    warn_off_face(s, off_max)
    stats = {
        "coupling": "staggered",
        "integrator": "modal",
        "h": s.h,
        "mesh": F.mesh.shape,
        "unknowns": F.mesh.size,
        "modes": int(T.lam.size),
        "steps": N,
        "dt": dt,
        "substeps": substeps,
        "factor_time": t_modes,
        "load_time": t_load,
        "solve_time": t_face,
        "wall_time": time.perf_counter() - wall0,
        "patch_off_face": off_max,
    }
    return WheelResult(
        t=tg,
        contact_temperature=np.array(out_ct),
        max_temperature=np.array(out_max),
        heat=np.array(out_heat),
        heat_in=np.array(out_in),
        heat_lost=np.array(out_lost),
        snapshot_t=np.array(snapshot_t),
        snapshots=snapshots,
        angles=a_s[::substeps].copy(),
        model="field",
        stats=stats,
        mesh=F.mesh,
        min_temperature=np.array(out_min),
    )


@nb.njit(cache=True)
def _modal_march(
    k0,
    k1,
    eta,
    g,
    parity,
    E,
    a0,
    a1,
    c_amb,
    W,
    tw,
    nm,
    cR,
    lam0,
    g_amb0,
    dt,
    amb_total,
    u_s,
    a_s,
    p_s,
    p_bar,
    h,
    qdy,
    qdz,
    qw,
    rn,
    nphi,
    nx,
    nodes,
    w,
    wu,
    wpsi,
):
    """Exact sub-steps k0 → k1 of the modal heat equation under the moving patch.

    The load is P(t) L(u(0,t), Θ(t)) linear between the samples, plus a constant share that
    makes each sub-step's heat input the exact integral p_bar[k] dt of the recorded power.
    g[parity[0]] holds the modal load at sample k0 on entry, and g[parity[0]] that at k1 on
    return. Returns ∫ h*(θ − θ_amb) dS dt over the sub-steps (exact: ∫η dt = (∫g dt − Δη)/λ
    per mode, m = 0 modes only)."""
    nlr = cR.size
    old = np.empty(nlr)
    l0 = np.empty(nlr)
    lost = 0.0
    with_c = amb_total != 0.0
    cur = parity[0]
    for k in range(k0, k1):
        nxt = 1 - cur
        patch_weights(u_s[k + 1], a_s[k + 1], h, qdy, qdz, qw, rn, nphi, nx, nodes, w, wu, wpsi)
        for i in range(nlr):
            old[i] = eta[i, 0]
        d = p_bar[k] - 0.5 * (p_s[k] + p_s[k + 1])
        load_and_step(
            nodes,
            w,
            nphi,
            nx,
            W,
            tw,
            eta,
            E,
            a0,
            a1,
            g[cur],
            g[nxt],
            p_s[k + 1],
            d,
            c_amb,
            with_c,
            l0,
        )
        for i in range(nlr):
            ig = dt * (0.5 * (g[cur, i, 0] + g[nxt, i, 0]) + d * l0[i] + g_amb0[i])
            lost += cR[i] * (ig - (eta[i, 0] - old[i])) / lam0[i]
        lost -= dt * amb_total
        cur = nxt
    parity[0] = cur
    return lost
