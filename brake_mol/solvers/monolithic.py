"""IDA with the wheel's temperature field in the one state vector (issue 4, coupling (a)).

State Y = (y, Θ, θ_w): the mechanics of :mod:`.layout` (an :class:`~.ida.IDASystem`), then
the wheel block (:mod:`brake_mol.wheel.block`): the wheel angle Θ (Θ' = ω) and the wheel
temperatures in the co-rotating frame, as nodal values (:class:`MonolithicSystem`,
``wheel_basis="nodal"``) or in the eigenmodes of the wheel's operator
(:class:`ModalMonolithicSystem`, the default). Residual rows of the wheel (SPEC §5,
(2.13)–(2.16) in the material frame):

    Θ' − ω = 0,
    M θ_w' + A θ_w − h* θ_amb ∫_{Γe} v − (1 − γ) P_f(y) L(u(0), Θ) = 0,

L the patch's weights on the face nodes. The Newton matrix is block lower triangular (nothing
reads θ_w back in the paper's model):

    [ J_mm   0    0        ]
    [ −e_ω   c_j  0        ]
    [ C_m    C_Θ  c_j M + A ]

with C the derivatives of the patch source. The preconditioner of IDA's GMRES is its exact
inverse at the setup state, by block forward substitution: the mechanics' O(n) Newton inverse
(:mod:`.precond`), then Θ, then the wheel — by FFT in φ and one band LDLᵀ per Fourier mode
(:class:`~brake_mol.fem.cylinder.FourierBandSolver`) in nodal values, a division by the
diagonal c_j + Λ in the eigenmodes. Jacobian–vector products are analytic: the mechanics'
sparse Jacobian, then the wheel block's rows.

The system is a composition: it holds the mechanics' :class:`~.ida.IDASystem` and a wheel
block and routes the slices of every SUNDIALS callback to them. What couples them is the
source (1 − γ)P_f(y), u(0) and ω of the mechanics' state (:func:`wheel_source`) and, in a
linearisation, its change δP = ∂P/∂(s, θ_0, q_0, ξ) · (h δω − δv_0, δθ_0, δq_0, δξ), δu(0), δω
(:func:`source_direction`), which the block's rows read.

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

from brake_mol.errors import SceneError
from brake_mol.physics.contact import friction_state
from brake_mol.physics.friction import calls_mu_law, kernel_for
from brake_mol.physics.heat import wheel_heat
from brake_mol.solvers.ida import IDASystem
from brake_mol.solvers.layout import OMEGA, XI
from brake_mol.solvers.options import solver_rtol
from brake_mol.solvers.residual import readonly
from brake_mol.wheel.block import ModalWheelBlock, NodalWheelBlock


@nb.njit(cache=True)
@calls_mu_law
def wheel_source(y, pstar, params, lam, iu, iv, ith, iq, dP):
    """(1 − γ) P_f, u(0) and ∂((1 − γ) P_f)/∂(s, θ_0, q_0, ξ) into dP."""
    s = params[0].h * y[OMEGA] - y[iv[0]]
    F, dF, Pf, dPf, r, dr, p = friction_state(s, y[ith[0]], y[iq[0]], y[XI], pstar, params, lam)
    gamma = params[0].gamma
    for k in range(4):
        dP[k] = wheel_heat(gamma, dPf[k])
    return wheel_heat(gamma, Pf), y[iu[0]]


@nb.njit(cache=True)
def source_direction(z, h, iu0, iv0, ith0, iq0, dP):
    """(δP, δu(0), δω) of the source in the mechanics' direction z, dP = ∂P/∂(s, θ_0, q_0, ξ)
    from :func:`wheel_source` (s = hω − v_0)."""
    ds = h * z[OMEGA] - z[iv0]
    dp = dP[0] * ds + dP[1] * z[ith0] + dP[2] * z[iq0] + dP[3] * z[XI]
    return dp, z[iu0], z[OMEGA]


class MonolithicSystem:
    """The mechanics and the wheel field in one IDA system, GMRES with the exact
    block-triangular preconditioner; the wheel in nodal values
    (:class:`~brake_mol.wheel.block.NodalWheelBlock`).

    Attributes
    ----------
    mechanics : IDASystem
        The beam, ω, ξ and the energy quadratures: Y[:nm].
    wheel : WheelBlock
        Θ and the wheel temperatures: Y[nm:].
    """

    block = NodalWheelBlock

    def __init__(
        self, scene, energy: bool = True, mesh=None, snapshot_times="auto", mechanics=IDASystem
    ) -> None:
        self.scene = scene
        self.mechanics = mech = mechanics(scene, energy=energy)
        self.wheel = wheel = self.block(scene, mesh=mesh, snapshot_times=snapshot_times)
        self.nm = mech.layout.size
        self.size = self.nm + wheel.size
        self._src = kernel_for(wheel_source, scene)
        self._src_args = (mech.params, mech.lam, mech.iu, mech.iv, mech.ith, mech.iq)
        self._dir_args = (
            float(mech.params[0]["h"]),
            int(mech.iu[0]),
            int(mech.iv[0]),
            int(mech.ith[0]),
            int(mech.iq[0]),
        )
        self._dP = np.zeros(4)
        self._dP_setup = np.zeros(4)
        self._dP_jt = np.zeros(4)
        self.timers = {
            "mechanics": 0.0,
            "wheel_residual": 0.0,
            "wheel_precond": 0.0,
            "wheel_factor": wheel.setup_time,
            "wheel_jv": 0.0,
            "outputs": 0.0,
        }
        self._resfn = self._make_resfn()

    # ---------------------------------------------------------------- the driver's counters
    @property
    def attempts(self) -> int:
        return self.mechanics.attempts

    @property
    def rejected(self) -> int:
        return self.mechanics.rejected

    @property
    def last_t(self) -> float:
        return self.mechanics.last_t

    # ---------------------------------------------------------------- the coupling
    def source(self, t, y, dP):
        """(P, u(0), ω): the patch power (1 − γ)P_f, the tip displacement and the wheel
        speed of the state Y, ∂P/∂(s, θ_0, q_0, ξ) into dP."""
        P, u0 = self._src(readonly(y), self.mechanics.pstar(t), *self._src_args, dP)
        return P, u0, y[OMEGA]

    # ---------------------------------------------------------------- residual
    def _make_resfn(self):
        mech, wheel, nm = self.mechanics._resfn, self.wheel, self.nm
        src, args, pstar, dP = self._src, self._src_args, self.mechanics.pstar, self._dP
        timers = self.timers

        def resfn(t, y, yp, res):
            c0 = time.perf_counter()
            mech(t, y[:nm], yp[:nm], res[:nm])
            c1 = time.perf_counter()
            P, u0 = src(y, pstar(t), *args, dP)
            wheel.residual(y[nm:], yp[nm:], res[nm:], P, u0, y[OMEGA])
            timers["mechanics"] += c1 - c0
            timers["wheel_residual"] += time.perf_counter() - c1

        return resfn

    # ---------------------------------------------------------------- preconditioner
    def _psetup(self, t, y, yp, res, cj):
        nm = self.nm
        c0 = time.perf_counter()
        self.mechanics._psetup(t, y[:nm], yp[:nm], res[:nm], cj)
        c1 = time.perf_counter()
        P, u0, _ = self.source(t, y, self._dP_setup)
        self.wheel.precond_setup(cj, P, u0, y[nm])
        self.timers["mechanics"] += c1 - c0
        self.timers["wheel_factor"] += time.perf_counter() - c1

    def _psolve(self, t, y, yp, res, rvec, zvec, cj, delta):
        """z = J⁻¹ r by block forward substitution: the mechanics' exact Newton inverse on
        Y[:nm], then the wheel block given (δP, δu(0), δω) of that solution."""
        nm = self.nm
        c0 = time.perf_counter()
        self.mechanics._psolve(t, y[:nm], yp[:nm], res[:nm], rvec[:nm], zvec[:nm], cj, delta)
        c1 = time.perf_counter()
        dp, du, domega = source_direction(zvec, *self._dir_args, self._dP_setup)
        self.wheel.precond_solve(rvec[nm:], zvec[nm:], domega, dp, du)
        self.timers["mechanics"] += c1 - c0
        self.timers["wheel_precond"] += time.perf_counter() - c1

    def _jtsetup(self, t, y, yp, res, cj):
        """Called before every linear solve: the analytic Jacobian at the current iterate,
        and the preconditioner refreshed there too (the mechanics' O(n) factors and the
        source coupling always, the wheel's Fourier factors when c_j changed — cheap next to
        the GMRES iterations a stale preconditioner costs: measured 2.1 → 1.8 solves per
        Newton iteration, 5–20 % less time)."""
        nm = self.nm
        self.mechanics._jtsetup(t, y[:nm], yp[:nm], res[:nm], cj)
        P, u0, _ = self.source(t, y, self._dP_jt)
        self.wheel.jv_setup(P, u0, y[nm])
        self._psetup(t, y, yp, res, cj)

    def _jtsolve(self, t, y, yp, res, v, Jv, cj):
        nm = self.nm
        c0 = time.perf_counter()
        self.mechanics._jtsolve(t, y[:nm], yp[:nm], res[:nm], v[:nm], Jv[:nm], cj)
        c1 = time.perf_counter()
        dp, du, domega = source_direction(v, *self._dir_args, self._dP_jt)
        self.wheel.jv(v[nm:], Jv[nm:], cj, domega, dp, du)
        self.timers["mechanics"] += c1 - c0
        self.timers["wheel_jv"] += time.perf_counter() - c1

    # ---------------------------------------------------------------- set-up
    def make_solver(
        self,
        *,
        rtol,
        atol,
        linsolver="gmres",
        max_step=0.0,
        first_step=0.0,
        max_order=5,
        max_steps=2_000_000,
    ):
        from sksundae.ida import IDA, IDAJacTimes, IDAPrecond

        rtol = solver_rtol(rtol)
        if linsolver not in ("auto", "gmres"):
            raise SceneError(
                f"linsolver = {linsolver!r}: the monolithic wheel coupling runs "
                "with 'gmres' (no band exists)"
            )
        mech = self.mechanics
        mech._setup_krylov()
        mech.linsolver = "gmres+block-triangular-precond"
        events = mech.event_function()
        return IDA(
            self._resfn,
            rtol=rtol * self.norm_factor,
            atol=self.atol_vector(rtol, atol) * self.norm_factor,
            eventsfn=events,
            num_events=len(events.terminal),
            max_num_steps=int(max_steps),
            max_step=max_step,
            first_step=first_step,
            max_order=max_order,
            algebraic_idx=list(map(int, mech.layout.algebraic)),
            linsolver="gmres",
            krylov_dim=5,
            precond=IDAPrecond(self._psetup, self._psolve),
            jactimes=IDAJacTimes(self._jtsetup, self._jtsolve),
        )

    @property
    def norm_factor(self) -> float:
        """√(n_mech / N): keeps IDA's RMS error norm at the mechanics' own meaning."""
        return math.sqrt(self.nm / self.size)

    def scales(self) -> np.ndarray:
        return np.concatenate([self.mechanics.scales(), self.wheel.scales()])

    def atol_vector(self, rtol: float, atol: float | None) -> np.ndarray:
        return np.concatenate(
            [self.mechanics.atol_vector(rtol, atol), self.wheel.atol_vector(rtol, atol)]
        )

    def initial_state(self):
        """The mechanics' consistent (y0, y0'), Θ = 0, θ_w = θ_w0, and the wheel's rates
        from the residual at θ_w' = 0."""
        nm = self.nm
        y0, yp0 = self.mechanics.initial_state()
        yw, ypw = self.wheel.initial_state(y0[OMEGA])
        y, yp = np.concatenate([y0, yw]), np.concatenate([yp0, ypw])
        res = np.zeros(self.size)
        self._resfn(0.0, readonly(y), readonly(yp), res)  # as SUNDIALS hands them
        self.wheel.consistent_rates(res[nm:], yp[nm:])
        return y, yp

    def start(self, solver):
        y0, yp0 = self.initial_state()
        self.restart(solver, 0.0, y0, yp0)
        return y0

    def restart(self, solver, t: float, y: np.ndarray, yp: np.ndarray) -> None:
        """(Re-)initialise ``solver`` at (t, Y, Y'); at t = 0 the wheel's heat is counted from
        Y_w."""
        solver.init_step(t, y, yp)
        if t == 0.0:
            self.wheel.start(y[self.nm :])

    def consistent_yp(self, t: float, y: np.ndarray) -> np.ndarray:
        """Y' with F(t, Y, Y') = 0: the mechanics' consistent y' for its current friction
        mode, Θ' = ω, and the wheel's rates from its rows at θ_w' = 0."""
        nm = self.nm
        yp = np.zeros(self.size)
        yp[:nm] = self.mechanics.consistent_yp(t, y[:nm])
        yp[nm] = self.omega(t, y)
        res = np.zeros(self.size)
        self._resfn(t, readonly(y), readonly(yp), res)
        self.wheel.consistent_rates(res[nm:], yp[nm:])
        return yp

    # ---------------------------------------------------------------- outputs
    def omega(self, t: float, y: np.ndarray) -> float:
        """The wheel speed at (t, Y) (the mechanics')."""
        return self.mechanics.omega(t, y[: self.nm])

    def observe(self, t, y):
        c0 = time.perf_counter()
        nm = self.nm
        out = self.mechanics.observe(t, y[:nm])
        P, u0, _ = self.source(t, y, self._dP)
        self.wheel.observe(t, y[nm:], P, u0)
        self.timers["outputs"] += time.perf_counter() - c0
        return out

    def compact(self, y):
        """What the driver keeps of a state for the beam fields (not the wheel's 10⁵)."""
        return np.array(y[: self.nm])

    def fields(self, t, y):
        return self.mechanics.fields(t, y[: self.nm])

    def wheel_result(self):
        return self.wheel.result(
            norm_factor=self.norm_factor, **{k + "_time": v for k, v in self.timers.items()}
        )

    def stats(self, solver):
        out = self.mechanics.stats(solver)
        out["unknowns"] = self.size
        out["wheel_unknowns"] = self.wheel.n_wheel
        return out


class ModalMonolithicSystem(MonolithicSystem):
    """The monolithic coupling with the wheel in its eigenmodes: state (y, Θ, η), θ_w = V η
    (:class:`~brake_mol.wheel.block.ModalWheelBlock`: the wheel block of the Newton matrix
    is the diagonal c_j + Λ, so the preconditioner needs neither factorisation nor 3-D
    transform)."""

    block = ModalWheelBlock


def monolithic_system(
    scene,
    energy: bool = True,
    mechanics=IDASystem,
    mesh=None,
    resolution=None,
    basis: str = "modal",
    snapshots="auto",
):
    """The monolithic coupling's system (the registry's ``system``): the mechanics (IDA's
    residual system, or the exact inclusion's mode-switching one) and the wheel field in one
    IDA state, in the wheel's eigenmodes (``basis="modal"``) or as nodal values; the mesh
    given, or of ``resolution`` elements per patch radius over the outer face (the path is
    unknown before the run)."""
    if resolution is not None:
        from brake_mol.wheel import WheelMesh

        mesh = WheelMesh.for_scene(scene, resolution, track=(scene.h, scene.R))
    cls = ModalMonolithicSystem if basis == "modal" else MonolithicSystem
    return cls(scene, energy=energy, mesh=mesh, snapshot_times=snapshots, mechanics=mechanics)
