"""CVODE on an explicit form in the modal basis of the beam and of the beam heat (SPEC §6).

CVODE needs y' = f(y). With the consistent mass matrices that would mean M⁻¹, which is
dense. Instead the beam and its temperature are written in their generalised eigenbases:
K_b Φ = M_b Φ Λ (ΦᵀM_bΦ = I) and K_t Ψ = M_t Ψ K (ΨᵀM_tΨ = I), u = Φa, v = Φb, θ = Ψc:

    a' = b,   b' = −c²Λa − d c²Λb + φ F,   c' = −k_B K c + γ P_f ψ
    J ω' = −h F,   ξ' = k_we p |s|_ε,   E_f' = P_f,   E_v' = d c² bᵀΛb

(with a prescribed speed ω_p(t) the ω slot carries the drive's work instead, W' = h F ω_p,
:mod:`brake_mol.physics.contact`)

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

from brake_mol.fem import BeamFEM, HeatFEM
from brake_mol.fem.heat import clamp_row, set_device_temperature
from brake_mol.physics.contact import (
    DRIVE_FREE,
    device_points,
    device_varies,
    drive_points,
    friction_state,
    kernel_parameters,
    wheel_rate,
    wheel_speed,
)
from brake_mol.physics.friction import friction_parameters, kernel_for
from brake_mol.physics.heat import beam_heat
from brake_mol.physics.scales import reference_scales
from brake_mol.solution.schema import N_COLUMNS, Col
from brake_mol.solvers.cvode_precond import (
    EF,
    EV,
    OMEGA,
    XI,
    modal_friction,
    precond_setup,
    precond_solve,
)
from brake_mol.solvers.observe import record_contact
from brake_mol.solvers.options import solver_rtol
from brake_mol.solvers.registry import AttemptCounter
from brake_mol.solvers.residual import atol_vector, readonly


@lru_cache(maxsize=8)
def modal_bases(n_elements: int, exchange: float | None = None):
    """(λ, Φ, κ, Ψ) of the clamped–free beam and of the beam heat (its clamp condition:
    :class:`~brake_mol.fem.heat.HeatFEM`), M-orthonormal."""
    beam, heat = BeamFEM(n_elements), HeatFEM(n_elements, exchange)
    lam, Phi = sl.eigh(beam.stiffness.toarray(), beam.mass.toarray())
    kap, Psi = sl.eigh(heat.stiffness.toarray(), heat.mass.toarray())
    return lam, Phi, kap, Psi


@nb.njit(cache=True)
def modal_rhs(
    t, y, yp, pstar, params, lam, lam_b, phi, kap, psi, what, m, nt, drive_t, drive_w, psi_clamp
):
    """y' = f(y) in the modal coordinates (the clamp's lifted θ_dev through the last free
    node's mode values ``psi_clamp``)."""
    c2 = params[0].c2
    dc2 = params[0].d * c2
    ia, ib, ic = 4, 4 + m, 4 + 2 * m
    omega = wheel_speed(t, y[OMEGA], params, drive_t, drive_w)
    F, dF, Pf, dP, r, dr, p = modal_friction(y, omega, pstar, params, lam, phi, psi, what, m, nt)
    yp[OMEGA] = wheel_rate(F, omega, params)
    yp[XI] = r
    yp[EF] = Pf
    ev = 0.0
    for k in range(m):
        b = y[ib + k]
        yp[ia + k] = b
        yp[ib + k] = -lam_b[k] * (c2 * y[ia + k] + dc2 * b) + phi[k] * F
        ev += lam_b[k] * b * b
    yp[EV] = dc2 * ev
    kB = params[0].k_beam
    g = beam_heat(params[0].gamma, Pf)
    clamp = clamp_row(params)
    for j in range(nt):
        yp[ic + j] = -kB * kap[j] * y[ic + j] + g * psi[j] - clamp * psi_clamp[j]


class CVODESystem(AttemptCounter):
    """A scene in modal coordinates, wired to scikit-sundae's CVODE (BDF, GMRES)."""

    def __init__(self, scene, energy: bool = True) -> None:
        self.scene = scene
        self.energy = energy
        n = scene.n_elements
        heat = HeatFEM.for_scene(scene)
        self.lam_b, self.Phi, self.kap, self.Psi = modal_bases(n, heat.exchange)
        self.m, self.nt = self.lam_b.size, self.kap.size
        self.phi = np.ascontiguousarray(self.Phi[0, :])
        self.psi = np.ascontiguousarray(self.Psi[0, :])
        self.psi_clamp = np.ascontiguousarray(self.Psi[-1, :])
        self.what = np.ascontiguousarray(self.Psi.T @ heat.integral_weights)
        self.params = kernel_parameters(scene)
        self.drive_t, self.drive_w = drive_points(scene)
        self.device, self.device_varies = device_points(scene), device_varies(scene)
        self.prescribed = bool(self.params[0]["drive"] != DRIVE_FREE)
        self.lam = friction_parameters(scene)
        self.size = 4 + 2 * self.m + self.nt
        self.rhs_kernel = kernel_for(modal_rhs, scene)
        self._rhs_args = (self.params, self.lam, self.lam_b, self.phi, self.kap, self.psi,
                          self.what, self.m, self.nt, self.drive_t, self.drive_w,
                          self.psi_clamp)  # fmt: skip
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
    def device_at(self, t: float) -> None:
        """θ_dev and θ_dev' at ``t`` into the kernels' record (only when θ_dev varies)."""
        if self.device_varies:
            set_device_temperature(self.params, self.device, t)

    def _evaluate(self, t, y, yp) -> None:
        """y' = f(t, y) into ``yp`` (the one call of the kernel)."""
        self.device_at(t)
        self.rhs_kernel(t, y, yp, self.pstar(t), *self._rhs_args)

    def _rhs(self, t, y, yp):
        self.n_rhs += 1
        self.count(t)
        self._evaluate(t, y, yp)

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """y' = f(t, y) of the modal explicit form (for explicit integrators outside
        SUNDIALS, e.g. scipy's ``solve_ivp``)."""
        yp = np.empty_like(y)
        self._evaluate(t, readonly(y), yp)  # as SUNDIALS hands it: one compiled kernel
        return yp

    def omega(self, t: float, y: np.ndarray) -> float:
        """ω at (t, y): the state's for a free wheel, ω_p(t) for a prescribed one."""
        return float(wheel_speed(t, y[OMEGA], self.params, self.drive_t, self.drive_w))

    def _psetup(self, t, y, yp, jok, jnew, gamma):
        self.n_psetup += 1
        self._y_setup = np.array(y)
        self.Vt = self.setup_kernel(
            y,
            self.omega(t, y),
            gamma,
            self.pstar(t),
            self.params,
            self.lam,
            self.lam_b,
            self.phi,
            self.kap,
            self.psi,
            self.what,
            self.m,
            self.nt,
            self.AU,
            self.S,
        )
        self.Sinv = np.linalg.inv(self.S)
        self._gamma = gamma
        jnew[0] = 1

    def _psolve(self, t, y, yp, rvec, zvec, gamma, delta, lr):
        self.n_psolve += 1
        if gamma != self._gamma:  # γ changed since setup: refresh the small factors
            self._psetup(t, y, yp, 1, [0], gamma)
        precond_solve(
            rvec,
            zvec,
            gamma,
            self.params,
            self.lam_b,
            self.kap,
            self.m,
            self.nt,
            self.AU,
            self.Sinv,
            self.Vt,
            self._y_setup,
        )

    def make_solver(
        self,
        *,
        rtol,
        atol,
        linsolver="auto",
        max_step=0.0,
        first_step=0.0,
        max_order=5,
        max_steps=2_000_000,
    ):
        rtol = solver_rtol(rtol)
        stop = self.scene.stop_omega
        prescribed = self.prescribed

        def events(t, y, out):  # no stop with a prescribed speed
            out[0] = 1.0 if prescribed else y[OMEGA] - stop

        events.terminal = [True]
        events.direction = [-1]
        self._gamma = 0.0
        return CVODE(
            self._rhs,
            method="BDF",
            rtol=rtol,
            atol=self.atol_vector(rtol, atol),
            linsolver="gmres",
            krylov_dim=5,
            precond=CVODEPrecond(self._psetup, self._psolve, side="left"),
            eventsfn=events,
            num_events=1,
            max_num_steps=int(max_steps),
            max_step=max_step,
            first_step=first_step,
            max_order=max_order,
        )

    def atol_vector(self, rtol, atol):
        """Tolerances as for IDA (modal amplitudes are M-norm weighted, same scales)."""
        r = reference_scales(self.scene)
        sc = np.empty(self.size)
        sc[OMEGA], sc[XI] = (np.inf if self.prescribed else r["omega"]), r["xi"]
        sc[[EF, EV]] = np.inf
        sc[4 : 4 + self.m] = r["u"]
        sc[4 + self.m : 4 + 2 * self.m] = r["v"]
        sc[4 + 2 * self.m :] = r["theta"]
        return atol_vector(sc, rtol, atol)

    def start(self, solver):
        y0 = self.initial_state()
        solver.init_step(0.0, y0)
        return y0

    def initial_state(self):
        y = np.zeros(self.size)
        y[OMEGA] = 0.0 if self.prescribed else self.scene.omega0
        y[XI] = self.scene.xi0
        return y

    # ---------------------------------------------------------------- outputs
    def observe(self, t, y):
        m = self.m
        a, b, c = y[4 : 4 + m], y[4 + m : 4 + 2 * m], y[4 + 2 * m :]
        s = self.scene
        self.device_at(t)
        v0, th0 = self.phi @ b, self.psi @ c
        q0 = self.what @ c + float(self.params[0]["clamp_weight"] * self.params[0]["theta_dev"])
        omega = self.omega(t, y)
        slip = s.h * omega - v0
        F, dF, Pf, dP, r, dr, p = self.friction(
            slip, th0, q0, y[XI], self.pstar(t), self.params, self.lam
        )
        out = np.zeros(N_COLUMNS)
        out[Col.T], out[Col.OMEGA], out[Col.TIP_DISPLACEMENT] = t, omega, self.phi @ a
        out[Col.TIP_TEMPERATURE], out[Col.WEAR] = th0, y[XI]
        record_contact(out, s.gamma, p, Pf, slip, F)
        out[Col.KINETIC], out[Col.STRAIN] = 0.5 * b @ b, 0.5 * s.c2 * (self.lam_b * a) @ a
        out[Col.VISCOUS_WORK], out[Col.FRICTION_WORK] = y[EV], y[EF]
        out[Col.DRIVE_WORK] = y[OMEGA] if self.prescribed else 0.0
        return out

    @staticmethod
    def setup_note(scene) -> str | None:
        """A line for the progress report before a long setup: the dense generalised
        eigenproblems of the modal form cost O(n³) (~13 s at 1000 elements)."""
        n = scene.n_elements
        if n < 300:
            return None
        return (
            f"cvode: computing the beam's {2 * n} modes and the rod's {n + 1} (dense "
            f"eigenproblems, O(n^3)) before the first step"
        )

    def fields(self, t, y):
        """(u, θ) at the beam nodes, the clamp's θ(1) = θ_dev(t) included."""
        m = self.m
        u = np.zeros(self.scene.n_elements + 1)
        th = np.zeros(self.scene.n_elements + 1)
        u[:-1] = self.Phi[0::2, :] @ y[4 : 4 + m]
        if self.Psi.shape[0] == th.size:  # the exchange condition: θ(1) is a dof
            th[:] = self.Psi @ y[4 + 2 * m :]
            return u, th
        th[:-1] = self.Psi @ y[4 + 2 * m :]
        th[-1] = float(self.scene.theta_dev_at(t))
        return u, th

    def stats(self, solver):
        return {
            "steps": self.attempts - self.rejected,
            "rejected_steps": self.rejected,
            "function_evals": self.n_rhs,
            "jacobian_evals": self.n_psetup,
            "rhs_evals": self.n_rhs,
            "preconditioner_setups": self.n_psetup,
            "linear_solves": self.n_psolve,
            "linear_solver": "gmres+exact-modal-precond",
            "unknowns": self.size,
        }
