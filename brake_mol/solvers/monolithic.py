"""IDA with the wheel's temperature field in the one state vector (issue 4, coupling (a)).

State Y = (y, Θ, θ_w): the mechanics of :mod:`.layout`, the wheel angle Θ (Θ' = ω) and the
nodal wheel temperatures of :class:`~brake_mol.wheel.WheelField` in the co-rotating frame.
Residual rows of the wheel (SPEC §5, (2.13)–(2.16) in the material frame):

    M θ_w' + A θ_w − h* θ_amb ∫_{Γe} v − (1 − γ) P_f(y) L(u(0), Θ) = 0,

L the patch's weights on the face nodes. The Newton matrix is block lower triangular (nothing
reads θ_w back in the paper's model):

    [ J_mm   0    0        ]
    [ −e_ω   c_j  0        ]
    [ C_m    C_Θ  c_j M + A ]

with C the derivatives of the patch source. The preconditioner of IDA's GMRES is its exact
inverse at the setup state, by block forward substitution: the mechanics' O(n) Newton inverse
(:mod:`.precond`), then Θ, then the wheel by FFT in φ and one band LDLᵀ per Fourier mode
(:class:`~brake_mol.fem.cylinder.FourierBandSolver`). Jacobian–vector products are analytic.

:class:`ModalMonolithicSystem` (the default, ``wheel_basis="modal"``) holds the wheel in its
eigenmodes instead (θ_w = V η, :mod:`brake_mol.fem.modes`): the wheel block of the Newton
matrix is then the diagonal c_j + Λ, and neither factorisation nor 3-D transform is needed.

IDA's error test is a weighted RMS over all unknowns, and the wheel adds 10⁴–10⁵ of them to a
few hundred: left as it is, that norm would dilute every error (the mechanics' included) by
√(N/n_mech). The tolerances are therefore rescaled by √(n_mech/N), so the error test means
what it means for the mechanics alone.
"""
from __future__ import annotations

import math
import time

import numba as nb
import numpy as np

from ..errors import SceneError
from ..fem.modes import face_load_into
from ..physics import calls_mu_law, kernel_for
from .ida import IDASystem
from .layout import OMEGA, XI
from .residual import P_GAMMA, P_H, P_STICK, friction_state


@nb.njit(cache=True)
@calls_mu_law
def wheel_source(y, pstar, params, lam, iu, iv, ith, iq, dP):
    """(1 − γ) P_f, u(0) and ∂((1 − γ) P_f)/∂(s, θ_0, q_0, ξ) into dP."""
    s = params[P_H] * y[OMEGA] - y[iv[0]]
    F, dF, Pf, dPf, r, dr, p = friction_state(s, y[ith[0]], y[iq[0]], y[XI], pstar, params, lam)
    g = 1.0 - params[P_GAMMA]
    for k in range(4):
        dP[k] = g * dPf[k]
    return g * Pf, y[iu[0]]


@nb.njit(cache=True)
def scatter_add(out, nodes, w, scale):
    """out[nodes] += scale · w (repeated nodes add up)."""
    for k in range(nodes.size):
        out[nodes[k]] += scale * w[k]


@nb.njit(cache=True)
def source_derivative(z, nm, h, iu0, iv0, ith0, iq0, P, dP, nodes, w, wu, wpsi, out, sign):
    """out[nodes] += sign · (C_m z + C_Θ z_Θ) / (−1): the patch source's linearisation.

    d[(P) L(u0, Θ)] = L (dP · δ(s, θ0, q0, ξ)) + P (∂L/∂u0 δu0 + ∂L/∂Θ δΘ).
    """
    ds = h * z[OMEGA] - z[iv0]
    dp = dP[0] * ds + dP[1] * z[ith0] + dP[2] * z[iq0] + dP[3] * z[XI]
    du = z[iu0]
    da = z[nm]
    for k in range(nodes.size):
        out[nodes[k]] += sign * (w[k] * dp + P * (wu[k] * du + wpsi[k] * da))


class MonolithicSystem(IDASystem):
    """The mechanics and the wheel field in one IDA system, GMRES with the exact
    block-triangular preconditioner."""

    def __init__(self, scene, energy: bool = True, mesh=None,
                 snapshot_times="auto") -> None:
        from ..wheel import WheelField

        if scene.friction == "switching":
            raise SceneError("wheel_coupling = 'monolithic' runs with friction = 'regularised' "
                             f"only, not {scene.friction!r} (use the staggered coupling)")
        super().__init__(scene, energy=energy)
        if mesh is None:  # the patch's path is not known before the run: the whole outer face
            from ..wheel import WheelMesh

            mesh = WheelMesh.for_scene(scene, track=(scene.h, scene.R))
        self.field = W = WheelField(scene, mesh)
        self.nm = nm = self.layout.size
        self.nw = W.mesh.size
        self.size = nm + 1 + self.nw
        self._src = kernel_for(wheel_source, scene)
        self._dP = np.zeros(4)
        self._dP_setup = np.zeros(4)
        self._dP_jt = np.zeros(4)
        self._fourier = None          # the nodal wheel's solver, built at the first set-up
        self._rhs = np.zeros(self.nw)
        self._wres = np.zeros(self.nw)
        self.timers = {"mechanics": 0.0, "wheel_residual": 0.0, "wheel_precond": 0.0,
                       "wheel_factor": 0.0, "wheel_jv": 0.0, "outputs": 0.0}
        self.n_factor = 0
        t_end = scene.t_end
        if isinstance(snapshot_times, str):
            snapshot_times = np.linspace(0.0, t_end, 5)[1:]
        self._snap_times = [] if snapshot_times is None else sorted(map(float, snapshot_times))
        self._rows: list = []
        self._snapshots: list = []
        self._snapshot_t: list = []
        self._off = 0.0
        self._base_resfn = self._resfn
        self._resfn = self._make_monolithic_resfn()

    # ---------------------------------------------------------------- residual
    def _make_monolithic_resfn(self):
        mech = self._base_resfn
        nm, src, wheel = self.nm, self._src, self._wheel_residual
        args = (self.params, self.lam, self.iu, self.iv, self.ith, self.iq)
        timers = self.timers

        def resfn(t, y, yp, res):
            c0 = time.perf_counter()
            mech(t, y[:nm], yp[:nm], res[:nm])
            c1 = time.perf_counter()
            res[nm] = yp[nm] - y[OMEGA]
            P, u0 = src(y, self.pstar(t), *args, self._dP)
            wheel(y, yp, res[nm + 1:], P, u0)
            timers["mechanics"] += c1 - c0
            timers["wheel_residual"] += time.perf_counter() - c1

        return resfn

    def _wheel_residual(self, y, yp, rw, P, u0):
        """The wheel's rows: M θ_w' + A θ_w − b_amb − P L(u0, Θ), into rw."""
        W, nm = self.field, self.nm
        nodes, w, _, _, _ = W.patch(u0, y[nm])
        W.apply(1.0, yp[nm + 1:], 1.0, y[nm + 1:], out=rw)
        rw -= W.ambient_load
        scatter_add(rw, nodes, w, -P)

    # ---------------------------------------------------------------- preconditioner
    def _coupling_at(self, t, y, dP_out):
        P, u0 = self._src(y, self.pstar(t), self.params, self.lam, self.iu, self.iv, self.ith,
                          self.iq, dP_out)
        nodes, w, wu, wpsi, _ = self.field.patch(u0, y[self.nm])
        return P, (nodes.copy(), w.copy(), wu.copy(), wpsi.copy())

    def _psetup(self, t, y, yp, res, cj):
        nm = self.nm
        c0 = time.perf_counter()
        super()._psetup(t, y[:nm], yp[:nm], res[:nm], cj)
        c1 = time.perf_counter()
        self._P_setup, self._patch_setup = self._coupling_at(t, y, self._dP_setup)
        if self._fourier is None:
            self._fourier = self.field.fourier_solver()
        if self._fourier.coefficients != (cj, 1.0):
            self._fourier.factor(cj, 1.0)
            self.n_factor += 1
        self.timers["mechanics"] += c1 - c0
        self.timers["wheel_factor"] += time.perf_counter() - c1

    def _psolve(self, t, y, yp, res, rvec, zvec, cj, delta):
        nm = self.nm
        c0 = time.perf_counter()
        super()._psolve(t, y[:nm], yp[:nm], res[:nm], rvec[:nm], zvec[:nm], cj, delta)
        c1 = time.perf_counter()
        cjs = self._cj_setup
        zvec[nm] = (rvec[nm] + zvec[OMEGA]) / cjs
        rhs = self._rhs
        rhs[:] = rvec[nm + 1:]
        nodes, w, wu, wpsi = self._patch_setup
        source_derivative(zvec, nm, self.params[P_H], self.iu[0], self.iv[0], self.ith[0],
                          self.iq[0], self._P_setup, self._dP_setup, nodes, w, wu, wpsi, rhs, 1.0)
        zvec[nm + 1:] = self._fourier.solve(rhs)
        self.timers["mechanics"] += c1 - c0
        self.timers["wheel_precond"] += time.perf_counter() - c1

    def _jtsetup(self, t, y, yp, res, cj):
        """Called before every linear solve: the analytic Jacobian at the current iterate,
        and the preconditioner refreshed there too (the mechanics' O(n) factors and the
        source coupling always, the wheel's Fourier factors when c_j changed — cheap next to
        the GMRES iterations a stale preconditioner costs: measured 2.1 → 1.8 solves per
        Newton iteration, 5–20 % less time)."""
        super()._jtsetup(t, y[:self.nm], yp[:self.nm], res[:self.nm], cj)
        self._P_jt, self._patch_jt = self._coupling_at(t, y, self._dP_jt)
        self._psetup(t, y, yp, res, cj)

    def _jtsolve(self, t, y, yp, res, v, Jv, cj):
        nm = self.nm
        c0 = time.perf_counter()
        super()._jtsolve(t, y[:nm], yp[:nm], res[:nm], v[:nm], Jv[:nm], cj)
        Jv[nm] = cj * v[nm] - v[OMEGA]
        c1 = time.perf_counter()
        out = Jv[nm + 1:]
        self.field.apply(cj, v[nm + 1:], 1.0, v[nm + 1:], out=out)
        nodes, w, wu, wpsi = self._patch_jt
        source_derivative(v, nm, self.params[P_H], self.iu[0], self.iv[0], self.ith[0],
                          self.iq[0], self._P_jt, self._dP_jt, nodes, w, wu, wpsi, out, -1.0)
        self.timers["mechanics"] += c1 - c0
        self.timers["wheel_jv"] += time.perf_counter() - c1

    # ---------------------------------------------------------------- set-up
    def make_solver(self, *, rtol, atol, linsolver="gmres", max_step=0.0, first_step=0.0,
                    max_order=5, max_steps=2_000_000):
        from sksundae.ida import IDA, IDAJacTimes, IDAPrecond

        if linsolver not in ("auto", "gmres"):
            raise SceneError(f"linsolver = {linsolver!r}: the monolithic wheel coupling runs "
                             "with 'gmres' (no band exists)")
        self._setup_krylov()
        self.linsolver = "gmres+block-triangular-precond"
        events = self.event_function()
        return IDA(self._resfn, rtol=rtol * self.norm_factor,
                   atol=self.atol_vector(rtol, atol) * self.norm_factor,
                   eventsfn=events, num_events=len(events.terminal),
                   max_num_steps=int(max_steps), max_step=max_step, first_step=first_step,
                   max_order=max_order, algebraic_idx=list(map(int, self.layout.algebraic)),
                   linsolver="gmres", krylov_dim=5,
                   precond=IDAPrecond(self._psetup, self._psolve),
                   jactimes=IDAJacTimes(self._jtsetup, self._jtsolve))

    @property
    def norm_factor(self) -> float:
        """√(n_mech / N): keeps IDA's RMS error norm at the mechanics' own meaning."""
        return math.sqrt(self.nm / self.size)

    def wheel_scale(self) -> float:
        """Typical wheel temperature rise: (1 − γ) P_ref / (π r_p k_w), P_ref = λ1 p* h ω0."""
        s = self.scene
        p_ref = float(np.max(s.p_star_at(np.linspace(0.0, s.t_end, 65))))
        power = (1 - s.gamma) * s.lambda1 * p_ref * s.h * s.omega0
        return max(power / (math.pi * s.patch_radius * s.k_wheel), 1e-6)

    def scales(self) -> np.ndarray:
        sc = np.empty(self.size)
        sc[:self.nm] = super().scales()
        sc[self.nm] = 1.0  # radian
        sc[self.nm + 1:] = self.wheel_scale()
        return sc

    def initial_state(self):
        nm, s, W = self.nm, self.scene, self.field
        y0, yp0 = super().initial_state()
        y = np.zeros(self.size)
        yp = np.zeros(self.size)
        y[:nm], yp[:nm] = y0, yp0
        y[nm + 1:] = s.theta_w0
        yp[nm] = y[OMEGA]
        res = np.zeros(self.size)
        self._resfn(0.0, y, yp, res)   # with θ_w' = 0: res = A θ − loads
        S = W.fourier_solver()
        S.factor(1.0, 0.0)
        yp[nm + 1:] = S.solve(-res[nm + 1:])
        return y, yp

    def start(self, solver):
        y0, yp0 = self.initial_state()
        solver.init_step(0.0, y0, yp0)
        return y0

    # ---------------------------------------------------------------- outputs
    def observe(self, t, y):
        c0 = time.perf_counter()
        nm, W, s = self.nm, self.field, self.scene
        out = super().observe(t, y[:nm])
        th = y[nm + 1:]
        P, u0 = self._src(y, self.pstar(t), self.params, self.lam, self.iu, self.iv, self.ith,
                          self.iq, self._dP)
        nodes, w, _, _, off = W.patch(u0, y[nm])
        self._off = max(self._off, off)
        if not self._rows or t > self._rows[-1][0]:
            self._rows.append((t, float(w @ th[nodes]), float(th.max()),
                               float(W.volume_weights @ th) - s.theta_w0 * W.volume_weights.sum(),
                               P, float(W.robin_weights @ th) - float(W.ambient_load.sum()),
                               float(y[nm]), float(th.min())))
            while self._snap_times and self._snap_times[0] <= t + 1e-12:
                self._snap_times.pop(0)
                self._snapshot_t.append(t)
                self._snapshots.append(W.face(th).copy())
        self.timers["outputs"] += time.perf_counter() - c0
        return out

    def compact(self, y):
        """What the driver keeps of a state for the beam fields (not the wheel's 10⁵)."""
        return np.array(y[:self.nm])

    def fields(self, y):
        return super().fields(y[:self.nm])

    def wheel_result(self):
        from ..wheel import WheelResult, _warn_off_face

        R = np.array(self._rows)
        t, P, loss = R[:, 0], R[:, 4], R[:, 5]
        trap = lambda f: np.concatenate([[0.0], np.cumsum(0.5 * np.diff(t) * (f[1:] + f[:-1]))])
        _warn_off_face(self.scene, self._off)
        stats = {"coupling": "monolithic", "h": self.scene.h, "mesh": self.field.mesh.shape, "unknowns": self.nw,
                 "factorisations": self.n_factor, "patch_off_face": self._off,
                 "norm_factor": self.norm_factor, **{k + "_time": v for k, v in self.timers.items()}}
        return WheelResult(t=t, contact_temperature=R[:, 1], max_temperature=R[:, 2],
                           heat=R[:, 3], heat_in=trap(P), heat_lost=trap(loss),
                           snapshot_t=np.array(self._snapshot_t), snapshots=self._snapshots,
                           angles=R[:, 6], model="field", stats=stats, mesh=self.field.mesh,
                           min_temperature=R[:, 7])

    def stats(self, solver):
        out = super().stats(solver)
        out["unknowns"] = self.size
        out["wheel_unknowns"] = self.nw
        return out


@nb.njit(cache=True)
def source_weights(z, nm, h, iu0, iv0, ith0, iq0, P, dP, w, wu, wpsi, out):
    """out = w dp + P (wu du + wpsi dΘ): the patch source's linearisation in direction z, as
    weights on the patch's face nodes (d[(P) L(u0, Θ)], see :func:`source_derivative`)."""
    ds = h * z[OMEGA] - z[iv0]
    dp = dP[0] * ds + dP[1] * z[ith0] + dP[2] * z[iq0] + dP[3] * z[XI]
    du = z[iu0]
    da = z[nm]
    for k in range(w.size):
        out[k] = w[k] * dp + P * (wu[k] * du + wpsi[k] * da)


class ModalMonolithicSystem(MonolithicSystem):
    """The monolithic coupling with the wheel in its eigenmodes: state (y, Θ, η), θ_w = V η
    (:class:`~brake_mol.fem.modes.TensorModes`, real and imaginary parts of the φ-Fourier
    coefficients as unknowns).

    The wheel's rows become η' + Λ η − Vᵀ[(1 − γ) P_f L(u(0), Θ) + b_amb] = 0: Λ diagonal,
    and the patch load projected from its few face nodes. The Newton matrix keeps the block
    lower-triangular form with the wheel block c_j + Λ diagonal, so the preconditioner is
    exact with no factorisation and no 3-D transform: the mechanics' O(n) inverse, then Θ,
    then one projection of the source's linearisation and a division. The error test sees
    η through its largest effect on the contact face: atol_p = atol_θ / max_face |θ_p|,
    |θ_p| the face temperature of a unit η_p.
    """

    def __init__(self, scene, energy: bool = True, mesh=None, snapshot_times="auto") -> None:
        super().__init__(scene, energy=energy, mesh=mesh, snapshot_times=snapshot_times)
        W = self.field
        c0 = time.perf_counter()
        self.modes = T = W.modes()
        self.timers["wheel_factor"] += time.perf_counter() - c0
        self.nm_phi, self.nl, self.nr = T.lam.shape
        self.K = K = T.lam.size
        self.nw = 2 * K
        self.size = self.nm + 1 + self.nw
        self._lam2 = np.repeat(T.lam.reshape(-1), 2)
        pairs = lambda z: np.ascontiguousarray(np.stack([z.real, z.imag], -1).reshape(-1))
        self._g_amb = pairs(T.project(W.ambient_load))
        nphi = W.mesh.phi.size
        self._cH = T.project(W.volume_weights)[0].real.reshape(-1) / nphi
        self._cR = T.project(W.robin_weights)[0].real.reshape(-1) / nphi
        self._amb_total = float(W.ambient_load.sum())
        self._G = np.zeros(self.nw)
        self._wc = np.zeros(W._pw.size)
        # face influence of each modal unknown (rfft synthesis: 1/n for m = 0, n/2, else 2/n)
        m = np.arange(self.nm_phi)
        cm = np.where((m == 0) | (2 * m == nphi), 1.0, 2.0) / nphi
        infl = cm[:, None] * np.abs(T.face_weights).max(axis=1)         # (m, l·q)
        infl2 = np.repeat(infl.reshape(-1), 2)
        im = np.zeros((self.nm_phi, self.nl * self.nr, 2), bool)
        im[:, :, 1] = True
        dead = im.reshape(-1) & np.repeat(cm.reshape(-1) == 1.0 / nphi, self.nl * self.nr * 2)
        infl2[dead] = 0.0                 # imaginary parts of m = 0, n/2: identically zero
        self._influence = infl2

    def _load(self, P, u0, angle):
        """Vᵀ of the patch load P L(u0, Θ) into self._G."""
        nodes, w, _, _, _ = self.field.patch(u0, angle)
        self._project(nodes, P * w)

    def _wheel_residual(self, y, yp, rw, P, u0):
        """The wheel's rows in the modes: η' + Λη − Vᵀ(P L(u0, Θ) + b_amb), into rw."""
        self._load(P, u0, y[self.nm])
        np.multiply(self._lam2, y[self.nm + 1:], out=rw)
        rw += yp[self.nm + 1:]
        rw -= self._G
        rw -= self._g_amb

    # ---------------------------------------------------------------- linear algebra
    def _psetup(self, t, y, yp, res, cj):
        nm = self.nm
        c0 = time.perf_counter()
        IDASystem._psetup(self, t, y[:nm], yp[:nm], res[:nm], cj)
        c1 = time.perf_counter()
        self._P_setup, self._patch_setup = self._coupling_at(t, y, self._dP_setup)
        if getattr(self, "_diag_cj", None) != cj:   # (c_j + Λ)⁻¹, only when c_j changed
            self._diag = 1.0 / (cj + self._lam2)
            self._diag_cj = cj
        self.timers["mechanics"] += c1 - c0
        self.timers["wheel_factor"] += time.perf_counter() - c1

    def _psolve(self, t, y, yp, res, rvec, zvec, cj, delta):
        nm = self.nm
        c0 = time.perf_counter()
        IDASystem._psolve(self, t, y[:nm], yp[:nm], res[:nm], rvec[:nm], zvec[:nm], cj, delta)
        c1 = time.perf_counter()
        zvec[nm] = (rvec[nm] + zvec[OMEGA]) / self._cj_setup
        nodes, w, wu, wpsi = self._patch_setup
        source_weights(zvec, nm, self.params[P_H], self.iu[0], self.iv[0], self.ith[0],
                       self.iq[0], self._P_setup, self._dP_setup, w, wu, wpsi, self._wc)
        self._project(nodes, self._wc)
        zw = zvec[nm + 1:]
        np.add(rvec[nm + 1:], self._G, out=zw)
        zw *= self._diag
        self.timers["mechanics"] += c1 - c0
        self.timers["wheel_precond"] += time.perf_counter() - c1

    def _project(self, nodes, weights):
        """self._G = Vᵀ of the load with ``weights`` on the face ``nodes``."""
        W, T = self.field, self.modes
        face_load_into(nodes, weights, W.mesh.phi.size, W.mesh.x.size, T.face_weights,
                       T._twiddle, self._G.reshape(self.nm_phi, -1, 2))

    def _jtsolve(self, t, y, yp, res, v, Jv, cj):
        nm = self.nm
        c0 = time.perf_counter()
        IDASystem._jtsolve(self, t, y[:nm], yp[:nm], res[:nm], v[:nm], Jv[:nm], cj)
        Jv[nm] = cj * v[nm] - v[OMEGA]
        c1 = time.perf_counter()
        nodes, w, wu, wpsi = self._patch_jt
        source_weights(v, nm, self.params[P_H], self.iu[0], self.iv[0], self.ith[0],
                       self.iq[0], self._P_jt, self._dP_jt, w, wu, wpsi, self._wc)
        self._project(nodes, self._wc)
        out = Jv[nm + 1:]
        np.add(self._lam2, cj, out=out)
        out *= v[nm + 1:]
        out -= self._G
        self.timers["mechanics"] += c1 - c0
        self.timers["wheel_jv"] += time.perf_counter() - c1

    # ---------------------------------------------------------------- set-up
    def atol_vector(self, rtol: float, atol: float | None) -> np.ndarray:
        out = np.empty(self.size)
        out[:self.nm + 1] = IDASystem.atol_vector(self, rtol, atol)[:self.nm + 1]
        a_theta = rtol * self.wheel_scale() if atol is None else float(atol)
        with np.errstate(divide="ignore"):
            out[self.nm + 1:] = np.where(self._influence > 0, a_theta / self._influence, 1e30)
        return out

    def scales(self) -> np.ndarray:
        sc = np.empty(self.size)
        sc[:self.nm] = IDASystem.scales(self)
        sc[self.nm] = 1.0
        sc[self.nm + 1:] = self.wheel_scale()
        return sc

    def initial_state(self):
        nm, s, T = self.nm, self.scene, self.modes
        y0, yp0 = IDASystem.initial_state(self)
        y = np.zeros(self.size)
        yp = np.zeros(self.size)
        y[:nm], yp[:nm] = y0, yp0
        eta = T.coefficients(np.full(self.field.mesh.size, s.theta_w0), self.field.M)
        y[nm + 1:] = np.stack([eta.real, eta.imag], -1).reshape(-1)
        yp[nm] = y[OMEGA]
        res = np.zeros(self.size)
        self._resfn(0.0, y, yp, res)   # with η' = 0: res = Λη − loads
        yp[nm + 1:] = -res[nm + 1:]
        return y, yp

    # ---------------------------------------------------------------- outputs
    def observe(self, t, y):
        c0 = time.perf_counter()
        nm, W, T = self.nm, self.field, self.modes
        out = IDASystem.observe(self, t, y[:nm])
        eta = y[nm + 1:]
        P, u0 = self._src(y, self.pstar(t), self.params, self.lam, self.iu, self.iv, self.ith,
                          self.iq, self._dP)
        if not self._rows or t > self._rows[-1][0]:
            nodes, w, _, _, off = W.patch(u0, y[nm])
            self._off = max(self._off, off)
            face = T.face(np.ascontiguousarray(eta).view(np.complex128)
                          .reshape(self.nm_phi, self.nl, self.nr)).reshape(-1)
            m0 = eta[:2 * self.nl * self.nr:2]
            self._rows.append((t, float(w @ face[nodes // W.mesh.x.size]), float(face.max()),
                               float(self._cH @ m0) - float(self._cH @ self._eta0_m0),
                               P, float(self._cR @ m0) - self._amb_total, float(y[nm]),
                               float(face.min())))
            while self._snap_times and self._snap_times[0] <= t + 1e-12:
                self._snap_times.pop(0)
                self._snapshot_t.append(t)
                self._snapshots.append(face.reshape(self.nr, W.mesh.phi.size).copy())
        self.timers["outputs"] += time.perf_counter() - c0
        return out

    def start(self, solver):
        y0 = super().start(solver)
        self._eta0_m0 = y0[self.nm + 1:self.nm + 1 + 2 * self.nl * self.nr:2].copy()
        return y0

    def wheel_result(self):
        W = super().wheel_result()
        W.stats.update(basis="modal", modes=self.K, unknowns=self.field.mesh.size)
        return W

    def stats(self, solver):
        out = super().stats(solver)
        out["wheel_unknowns"] = self.nw
        return out
