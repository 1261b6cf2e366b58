"""Residual F(t, y, y') = M y' − f(y) of the semi-discrete system (SPEC §4) and its Jacobian.

    u' − v = 0
    M_b v' + c² K_b u + d c² K_b v − F e_tip = 0,  F = μ(|s|_ε, θ_0) H(p) sgn_ε(s)   (4.1)/(2.21)
    M_t θ' + k_B K_t θ − γ P_f e_0 = 0,            P_f = μ H(p) |s|_ε             (4.4)/(2.19)
    J ω' + h F = 0                                                                (2.22)
    ξ' − k_we p |s|_ε = 0                                                         (2.23)
    q_j − q_{j+1} − w_j θ_j = 0  (∫θ = q_0)   p = (p* + α q_0 − δ_w ξ)₊            (2.6)
    E_f' − P_f = 0,  E_v' − z_0 = 0,  z_j − z_{j+1} − d c² Σ_{i∈node j} v_i (K_b v)_i = 0

with s = hω − v_0 and |s|_ε = s sgn_ε(s) wherever |s| appears, so the semi-discrete energy
balance of SPEC §8 holds exactly. The Jacobian dF/dy + c_j dF/dy' is assembled from a
constant part (A + c_j B, fixed at setup) plus the friction and viscous-power entries,
written straight into SUNDIALS' compressed-column data.
"""

from __future__ import annotations

import numba as nb
import numpy as np
import scipy.sparse as sp

from brake_mol.fem import BeamFEM, HeatFEM
from brake_mol.fem.beam import add_bending_force, tip_bending_force
from brake_mol.fem.heat import clamp_integral, clamp_row, set_device_temperature
from brake_mol.physics.contact import (
    DRIVE_FREE,
    device_points,
    device_varies,
    drive_points,
    drive_rate,
    friction_state,
    kernel_parameters,
    wheel_row,
    wheel_speed,
)
from brake_mol.physics.heat import beam_heat
from brake_mol.physics.scales import reference_scales
from brake_mol.solvers.full_rates import FullBeamRates
from brake_mol.solvers.jacobian import _kv_row, jacobian_data
from brake_mol.solvers.layout import EF, EV, OMEGA, XI, StateLayout


@nb.njit(cache=True)
def residual(
    t,
    y,
    yp,
    res,
    pstar,
    params,
    lam,
    Mb,
    Kb,
    Mt,
    Kt,
    wint,
    iu,
    iv,
    ith,
    iq,
    iz,
    head,
    energy,
    drive_t,
    drive_w,
):
    """Fill ``res`` with F(t, y, y'); Mb, Kb, Mt, Kt in lower band storage (FEM dof order).

    The wheel slot's row is :func:`~brake_mol.physics.contact.wheel_row`; with a prescribed speed
    (drive points ``drive_t``, ``drive_w``) in a stick phase, the tip row becomes the
    constraint h ω_p(t) − v_0 = 0 and the tip force it needs, σ = (M_b v' + K_b w)_0, is
    the friction force that drives the wheel slot's work.
    """
    nbd = iu.size
    nt = ith.size
    c2 = params[0].c2
    dc2 = params[0].d * c2
    h = params[0].h
    v0 = y[iv[0]]
    omega = wheel_speed(t, y[OMEGA], params, drive_t, drive_w)
    s = h * omega - v0
    stick = params[0].stick
    prescribed = params[0].drive != DRIVE_FREE
    if stick:  # s ≡ 0: free wheel: ω = v_0/h is algebraic, its inertia J/h² joins the tip dof
        F, Pf, r = 0.0, 0.0, 0.0
    else:
        F, dF, Pf, dP, r, dr, p = friction_state(s, y[ith[0]], y[iq[0]], y[XI], pstar, params, lam)
    res[XI] = yp[XI] - r
    # u' - v
    for i in range(nbd):
        res[iu[i]] = yp[iu[i]] - y[iv[i]]
    # beam: M v' + K (c² u + d c² v), on gathered contiguous vectors (the interleaved state
    # would make every band access an indirect load); K w element by element from
    # differences (:func:`~brake_mol.fem.beam.add_bending_force`: the band product loses
    # eleven digits on 1000 elements)
    bw = Mb.shape[0] - 1
    a = np.empty(nbd)
    w = np.empty(nbd)
    for i in range(nbd):
        a[i] = yp[iv[i]]
        w[i] = c2 * y[iu[i]] + dc2 * y[iv[i]]
    out = np.empty(nbd)
    for i in range(nbd):
        out[i] = Mb[0, i] * a[i]
    for k in range(1, bw + 1):
        for i in range(nbd - k):
            out[i + k] += Mb[k, i] * a[i]
            out[i] += Mb[k, i] * a[i + k]
    add_bending_force(w, nbd // 2, out)
    for i in range(nbd):
        res[iv[i]] = out[i]
    if stick and prescribed:
        F = out[0]  # the stick force σ
        res[iv[0]] = s
    elif stick:
        res[iv[0]] += params[0].J / (h * h) * yp[iv[0]]
    else:
        res[iv[0]] -= F
    res[OMEGA] = wheel_row(y[OMEGA], yp[OMEGA], v0, F, omega, params)
    # heat: M_t theta' + kB K_t theta
    kB = params[0].k_beam
    for j in range(nt):
        res[ith[j]] = Mt[0, j] * yp[ith[j]] + kB * Kt[0, j] * y[ith[j]]
    for j in range(nt - 1):
        res[ith[j + 1]] += Mt[1, j] * yp[ith[j]] + kB * Kt[1, j] * y[ith[j]]
        res[ith[j]] += Mt[1, j] * yp[ith[j + 1]] + kB * Kt[1, j] * y[ith[j + 1]]
    res[ith[0]] -= beam_heat(params[0].gamma, Pf)
    res[ith[nt - 1]] += clamp_row(params)  # the clamp at θ_dev(t)
    # integral chain (the clamp node's share at its end)
    for j in range(nt):
        nxt = y[iq[j + 1]] if j + 1 < nt else clamp_integral(params)
        res[iq[j]] = y[iq[j]] - nxt - wint[j] * y[ith[j]]
    if energy:
        res[EF] = yp[EF] - Pf
        res[EV] = yp[EV] - y[iz[0]]
        # viscous power chain: z_j - z_{j+1} - d c2 sum_{i in node j} v_i (K v)_i
        nz = iz.size
        for j in range(nz):
            acc = 0.0
            for c in range(2):
                i = 2 * j + c
                acc += y[iv[i]] * _kv_row(Kb, y, iv, i)
            nxt = y[iz[j + 1]] if j + 1 < nz else 0.0
            res[iz[j]] = y[iz[j]] - nxt - dc2 * acc


class ResidualSystem(FullBeamRates):
    """Everything IDA needs for a scene: sizes, pattern, constant Jacobian parts, kernels."""

    def __init__(self, scene, energy: bool = True) -> None:
        from brake_mol.physics.friction import friction_parameters, kernel_for

        self.scene = scene
        self.layout = L = StateLayout(scene.n_elements, energy, scene.gamma_dev is not None)
        self.beam = BeamFEM(scene.n_elements)
        self.heat = HeatFEM.for_scene(scene)
        self.lam = friction_parameters(scene)
        self.params = kernel_parameters(scene)
        self.drive_t, self.drive_w = drive_points(scene)
        self.device, self.device_varies = device_points(scene), device_varies(scene)
        self.prescribed = bool(self.params[0]["drive"] != DRIVE_FREE)
        self.residual_kernel = kernel_for(residual, scene)
        self.jacobian_kernel = kernel_for(jacobian_data, scene)
        self.Mb, self.Kb = self.beam.mass_band, self.beam.stiffness_band
        self.Mt, self.Kt = self.heat.mass_band, self.heat.stiffness_band
        self.wint = self.heat.integral_weights
        self.iu = L.beam_u.astype(np.int64)
        self.iv = L.beam_v.astype(np.int64)
        self.ith = L.theta.astype(np.int64)
        self.iq = L.q.astype(np.int64)
        self.iz = L.z.astype(np.int64)
        #: The residual kernel's arguments after (t, y, y', res, p*, params), bound once.
        self.residual_args = (self.lam, self.Mb, self.Kb, self.Mt, self.Kt, self.wint, self.iu,
                              self.iv, self.ith, self.iq, self.iz, L.head, L.energy,
                              self.drive_t, self.drive_w)  # fmt: skip
        self._build_pattern()

    # ------------------------------------------------------------------ pattern
    def _build_pattern(self) -> None:
        L, s = self.layout, self.scene
        N = L.size
        Mb, Kb = self.beam.mass.tocoo(), self.beam.stiffness.tocoo()
        Mt, Kt = self.heat.mass.tocoo(), self.heat.stiffness.tocoo()
        iu, iv, ith, iq, iz = self.iu, self.iv, self.ith, self.iq, self.iz
        rows_a, cols_a, vals_a = [], [], []
        rows_b, cols_b, vals_b = [], [], []

        def add(store, r, c, v):
            store[0].append(np.atleast_1d(r))
            store[1].append(np.atleast_1d(c))
            store[2].append(np.broadcast_to(np.asarray(v, float), np.atleast_1d(r).shape))

        A = (rows_a, cols_a, vals_a)
        B = (rows_b, cols_b, vals_b)
        add(B, OMEGA, OMEGA, s.J)
        add(B, XI, XI, 1.0)
        add(B, iu, iu, 1.0)
        add(A, iu, iv, -1.0)
        add(B, iv[Mb.row], iv[Mb.col], Mb.data)
        add(A, iv[Kb.row], iu[Kb.col], s.c2 * Kb.data)
        add(A, iv[Kb.row], iv[Kb.col], s.d * s.c2 * Kb.data)
        add(B, ith[Mt.row], ith[Mt.col], Mt.data)
        add(A, ith[Kt.row], ith[Kt.col], s.k_beam * Kt.data)
        add(A, iq, iq, 1.0)
        add(A, iq[:-1], iq[1:], -1.0)
        add(A, iq, ith, -self.wint)
        if L.energy:
            add(B, EF, EF, 1.0)
            add(B, EV, EV, 1.0)
            add(A, EV, iz[0], -1.0)
            add(A, iz, iz, 1.0)
            add(A, iz[:-1], iz[1:], -1.0)
        frows = [OMEGA, XI, iv[0], ith[0], EF if L.energy else OMEGA]
        fcols = [OMEGA, XI, iv[0], ith[0], iq[0]]
        fr, fc = np.meshgrid(frows, fcols, indexing="ij")
        zr, zc = [], []
        n = s.n_elements
        for j in range(n if L.energy else 0):
            for m in range(max(0, 2 * j - 2), min(2 * n, 2 * j + 4)):
                zr.append(iz[j])
                zc.append(iv[m])
        r_all = np.concatenate(rows_a + rows_b + [fr.ravel(), np.array(zr, dtype=np.int64)])
        c_all = np.concatenate(cols_a + cols_b + [fc.ravel(), np.array(zc, dtype=np.int64)])
        P = sp.csc_matrix((np.ones(r_all.size), (r_all, c_all)), shape=(N, N))
        P.sum_duplicates()
        P.sort_indices()
        self.pattern = P
        posmat = sp.csc_matrix(
            (np.arange(1, P.nnz + 1, dtype=float), P.indices, P.indptr), shape=(N, N)
        )

        def positions(r, c):
            return (np.asarray(posmat[np.asarray(r), np.asarray(c)]).ravel() - 1).astype(np.int64)

        def aligned(store):
            r = np.concatenate(store[0]).astype(np.int64)
            c = np.concatenate(store[1]).astype(np.int64)
            v = np.concatenate(store[2])
            out = np.zeros(P.nnz)
            np.add.at(out, positions(r, c), v)
            return out

        self.A_data = aligned(A)
        self.B_data = aligned(B)
        self.pos_f = positions(fr.ravel(), fc.ravel()).reshape(5, 5)
        if not L.energy:
            self.pos_f[4, :] = -1
        pos_z = -np.ones((max(n, 1), 6), dtype=np.int64)
        if L.energy:
            k = 0
            pz = positions(np.array(zr), np.array(zc))
            for j in range(n):
                lo, hi = max(0, 2 * j - 2), min(2 * n, 2 * j + 4)
                pos_z[j, : hi - lo] = pz[k : k + hi - lo]
                k += hi - lo
        self.pos_z = pos_z
        # row/col of each data position (for dense/band layouts)
        self.data_rows = P.indices.astype(np.int64)
        self.data_cols = np.repeat(np.arange(N), np.diff(P.indptr)).astype(np.int64)
        self.pos_tip = np.flatnonzero(self.data_rows == iv[0]).astype(np.int64)

    # ------------------------------------------------------------------ evaluation
    def pstar(self, t: float) -> float:
        return self.scene.p_star_value(t)

    def device_at(self, t: float) -> None:
        """θ_dev and θ_dev' at ``t`` into the kernels' record (only when θ_dev varies)."""
        if self.device_varies:
            set_device_temperature(self.params, self.device, t)

    def residual(self, t, y, yp, res) -> None:
        self.device_at(t)
        self.residual_kernel(
            t, readonly(y), readonly(yp), res, self.pstar(t), self.params, *self.residual_args
        )

    def jacobian(self, t, y, cj, data) -> None:
        self.jacobian_kernel(
            t,
            y,
            cj,
            data,
            self.A_data,
            self.B_data,
            self.pos_f,
            self.pos_z,
            self.pstar(t),
            self.params,
            self.lam,
            self.Kb,
            self.iv,
            self.ith,
            self.iq,
            self.iz,
            self.layout.energy,
            self.drive_t,
            self.drive_w,
            self.pos_tip,
        )

    # ------------------------------------------------------------------ the wheel
    def omega(self, t: float, y: np.ndarray) -> float:
        """ω at (t, y): the state's for a free wheel, ω_p(t) for a prescribed one."""
        return float(wheel_speed(t, y[OMEGA], self.params, self.drive_t, self.drive_w))

    def drive_rate(self, t: float) -> float:
        """ω_p'(t) of a prescribed speed (right derivative at the points), 0 if free."""
        return drive_rate(t, self.drive_t, self.drive_w) if self.prescribed else 0.0

    def tip_load(self, y: np.ndarray, yp: np.ndarray) -> float:
        """(M_b v' + c²K_b u + d c²K_b v)_0: the force on the tip dof the beam's own terms
        ask for — the stick force σ when the tip is held on a prescribed wheel."""
        s = self.scene
        bw = self.Mb.shape[0] - 1  # the tip element's dofs are the first bw + 1
        iv, iu = self.iv[: bw + 1], self.iu[: bw + 1]
        w = s.c2 * y[iu] + s.d * s.c2 * y[iv]
        return float(self.Mb[:, 0] @ yp[iv] + tip_bending_force(w, s.n_elements))

    def jacobian_matrix(self, t, y, cj) -> sp.csc_matrix:
        """The Jacobian as a scipy matrix (for tests and diagnostics)."""
        data = np.zeros(self.pattern.nnz)
        self.jacobian(t, readonly(y), cj, data)  # as SUNDIALS hands it: one compiled kernel
        return sp.csc_matrix(
            (data, self.pattern.indices, self.pattern.indptr), shape=self.pattern.shape
        )

    # ------------------------------------------------------------------ tolerances
    def scales(self) -> np.ndarray:
        """Typical magnitude of each unknown (:func:`~brake_mol.physics.friction.reference_scales`);
        the energy quadratures get no error control (nothing feeds back on them): inf."""
        L, r = self.layout, reference_scales(self.scene)
        sc = np.empty(L.size)
        sc[OMEGA] = np.inf if self.prescribed else r["omega"]  # prescribed: the drive's work
        sc[XI] = r["xi"]
        sc[self.iu[0::2]] = r["u"]
        sc[self.iu[1::2]] = 1.5 * r["u"]
        # The same velocity scales on every mesh. (Until the elastic force was summed from
        # differences, fine meshes needed velocity scales growing like n/100 — the rounding
        # noise of K_b u, not physics, failed the error test — and they cost T* 3e-4 of
        # accuracy on 1000 elements at rtol 1e-8: see fem.beam.chord_deviations.)
        sc[self.iv[0::2]] = r["v"]
        sc[self.iv[1::2]] = 1.5 * r["v"]
        sc[self.ith] = r["theta"]
        sc[self.iq] = r["theta"]
        if L.energy:
            sc[[EF, EV]] = np.inf
            sc[self.iz] = np.inf
        return sc

    def atol_vector(self, rtol: float, atol: float | None) -> np.ndarray:
        return atol_vector(self.scales(), rtol, atol)

    # ------------------------------------------------------------------ initial state
    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Consistent (y0, y0') at t = 0 for the paper's initial data u0 = v0 = θ0 = 0 (the
        clamp node at θ_dev(0): its share of ∫θ in the integral chain)."""
        L, s = self.layout, self.scene
        y = np.zeros(L.size)
        y[OMEGA] = 0.0 if self.prescribed else s.omega0  # prescribed: the drive's work W(0)
        y[XI] = s.xi0
        self.device_at(0.0)
        y[self.iq] = self.params[0]["clamp_weight"] * self.params[0]["theta_dev"]  # ∫ with θ = 0
        return y, self.consistent_yp(0.0, y)


def readonly(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a``: the arrays scikit-sundae hands the callbacks are read-only,
    and a kernel called with both kinds compiles twice (numba types them apart)."""
    v = a.view()
    v.flags.writeable = False
    return v


def atol_vector(scales: np.ndarray, rtol: float, atol: float | None) -> np.ndarray:
    """Absolute tolerances: rtol × scales, or the user's scalar, except where the scale is
    inf (energy quadratures: no error control)."""
    out = rtol * scales if atol is None else np.full(scales.size, float(atol))
    out[~np.isfinite(scales)] = 1e30
    return out
