"""IDA on the residual form F(t, y, y') = M y' − f(y) (SPEC §6 ``ida``).

The consistent mass matrices stay on the left; IDA's Newton matrix is dF/dy + c_j dF/dy',
given analytically (:mod:`.residual`) on the narrow band of the state ordering of
:mod:`.layout`. Linear solver: SUNDIALS band LU (default) or SuperLU_MT on the exact
sparsity pattern.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from sksundae.ida import IDA

from brake_mol.fem.banded import sym_band_matvec
from brake_mol.fem.beam import bending_energy
from brake_mol.physics.contact import DRIVE_FREE, friction_state, wheel_speed
from brake_mol.physics.friction import kernel_for
from brake_mol.solution.schema import N_COLUMNS, Col
from brake_mol.solvers.layout import EF, EV, OMEGA, XI
from brake_mol.solvers.observe import record_contact
from brake_mol.solvers.options import solver_rtol
from brake_mol.solvers.registry import AttemptCounter
from brake_mol.solvers.residual import ResidualSystem


@nb.njit(cache=True)
def _scatter_dense(data, rows, cols, JJ):
    for k in range(data.size):
        JJ[rows[k], cols[k]] = data[k]


@nb.njit(cache=True)
def observe_state(
    t, y, pstar, params, lam, Mb, Kb, iu, iv, ith, iq, energy, out, work, drive_t, drive_w
):
    """The observation row (:data:`brake_mol.solution.schema.COLUMNS`) of one state into
    out (the energy quadratures only when the state carries them)."""
    h = params[0].h
    omega = wheel_speed(t, y[OMEGA], params, drive_t, drive_w)
    s = h * omega - y[iv[0]]
    F, dF, Pf, dP, r, dr, p = friction_state(s, y[ith[0]], y[iq[0]], y[XI], pstar, params, lam)
    nbd = iv.size
    v = np.empty(nbd)
    u = np.empty(nbd)
    for i in range(nbd):
        v[i] = y[iv[i]]
        u[i] = y[iu[i]]
    sym_band_matvec(Mb, v, work)
    kin = 0.0
    for i in range(nbd):
        kin += v[i] * work[i]
    strain = bending_energy(u, nbd // 2)
    out[Col.T] = t
    out[Col.OMEGA] = omega
    out[Col.TIP_DISPLACEMENT] = y[iu[0]]
    out[Col.TIP_TEMPERATURE] = y[ith[0]]
    out[Col.WEAR] = y[XI]
    record_contact(out, params[0].gamma, p, Pf, s, F)
    out[Col.KINETIC] = 0.5 * kin
    out[Col.STRAIN] = 0.5 * params[0].c2 * strain
    if energy:
        out[Col.VISCOUS_WORK] = y[EV]
        out[Col.FRICTION_WORK] = y[EF]
    out[Col.DRIVE_WORK] = y[OMEGA] if params[0].drive != DRIVE_FREE else 0.0


class IDASystem(ResidualSystem, AttemptCounter):
    """A scene's residual system wired to scikit-sundae's IDA."""

    def __init__(self, scene, energy: bool = True) -> None:
        super().__init__(scene, energy=energy)
        self.n_res = 0
        self.n_jac = 0
        self._work = np.zeros(self.iv.size)
        self._resfn = self._make_resfn()
        self.observe_kernel = kernel_for(observe_state, scene)

    # ---------------------------------------------------------------- SUNDIALS callbacks
    def _make_resfn(self):
        """The residual callback, with the kernel's arguments bound once (a mode switch of
        the exact inclusion changes the parameter record in place).

        It also counts step attempts (a new t) and rejections (a retry at an earlier t than
        the last attempt: an error-test or convergence failure), which scikit-sundae does not
        report.
        """
        kernel = self.residual_kernel
        args = self.residual_args
        const = isinstance(self.scene.p_star, float)
        pstar = self.pstar
        count = self.count
        device_at = self.device_at if self.device_varies else None

        def resfn(t, y, yp, res):
            self.n_res += 1
            count(t)
            if device_at is not None:
                device_at(t)
            kernel(t, y, yp, res, self.scene.p_star if const else pstar(t), self.params, *args)

        return resfn

    def _jac_sparse(self, t, y, yp, res, cj, JJ):
        self.n_jac += 1
        self.jacobian(t, y, cj, JJ)

    def _jac_band(self, t, y, yp, res, cj, JJ):
        self.n_jac += 1
        self.jacobian(t, y, cj, self._data)
        _scatter_dense(self._data, self.data_rows, self.data_cols, JJ)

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
        events = self.event_function()
        opts = dict(
            rtol=rtol,
            atol=self.atol_vector(rtol, atol),
            eventsfn=events,
            num_events=len(events.terminal),
            max_num_steps=int(max_steps),
            max_step=max_step,
            first_step=first_step,
            max_order=max_order,
            algebraic_idx=list(map(int, self.layout.algebraic)),
        )
        if linsolver == "gmres":
            from sksundae.ida import IDAJacTimes, IDAPrecond

            self._setup_krylov()
            opts.update(
                linsolver="gmres",
                krylov_dim=5,
                precond=IDAPrecond(self._psetup, self._psolve),
                jactimes=IDAJacTimes(self._jtsetup, self._jtsolve),
            )
            self.linsolver = "gmres+exact-newton-precond"
        elif linsolver in ("auto", "band"):
            lb, ub = self.layout.bandwidths
            self._data = np.zeros(self.pattern.nnz)
            opts.update(linsolver="band", lband=lb, uband=ub, jacfn=self._jac_band)
            self.linsolver = "band"
        else:
            opts.update(linsolver="sparse", sparsity=self.pattern, jacfn=self._jac_sparse)
            self.linsolver = "sparse"
        import warnings

        with warnings.catch_warnings():  # "custom sparse Jacobian ignored": we give jacfn
            warnings.simplefilter("ignore", UserWarning)
            return IDA(self._resfn, **opts)

    # ---------------------------------------------------------------- Krylov path
    def _setup_krylov(self) -> None:
        from brake_mol.solvers.precond import csc_matvec, newton_setup, newton_solve

        nbd, nt = self.iv.size, self.ith.size
        self._Ab = np.zeros_like(self.Mb)
        self._Lb = np.zeros_like(self.Mb)
        self._Db = np.zeros(nbd)
        self._At = np.zeros_like(self.Mt)
        self._Lt = np.zeros_like(self.Mt)
        self._Dt = np.zeros(nt)
        self._gu = np.zeros(nbd)
        self._gth = np.zeros(nt)
        self._grads = np.zeros((3, 4))
        self._ysetup = np.zeros(self.layout.size)
        self._jdata = np.zeros(self.pattern.nnz)
        self._cj_setup = 1.0
        self._newton_setup = kernel_for(newton_setup, self.scene)
        self._newton_solve = newton_solve
        self._csc_matvec = csc_matvec
        self.n_psetup = self.n_psolve = 0

    def _psetup(self, t, y, yp, res, cj):
        self.n_psetup += 1
        self._ysetup[:] = y
        self._cj_setup = cj
        self._newton_setup(
            y,
            cj,
            self.pstar(t),
            self.params,
            self.lam,
            self.Mb,
            self.Kb,
            self.Mt,
            self.Kt,
            self.iv,
            self.ith,
            self.iq,
            self._Ab,
            self._Lb,
            self._Db,
            self._At,
            self._Lt,
            self._Dt,
            self._gu,
            self._gth,
            self._grads,
            self.omega(t, y),
        )
        self._omega_setup = self.omega(t, y)

    def _psolve(self, t, y, yp, res, rvec, zvec, cj, delta):
        self.n_psolve += 1
        self._newton_solve(
            rvec,
            zvec,
            self._ysetup,
            self._cj_setup,
            self.params,
            self.Mb,
            self.Kb,
            self.wint,
            self.iu,
            self.iv,
            self.ith,
            self.iq,
            self.iz,
            self._Lb,
            self._Db,
            self._Lt,
            self._Dt,
            self._gu,
            self._gth,
            self._grads,
            self.layout.energy,
            self._omega_setup,
        )

    def _jtsetup(self, t, y, yp, res, cj):
        self.n_jac += 1
        self.jacobian(t, y, cj, self._jdata)

    def _jtsolve(self, t, y, yp, res, v, Jv, cj):
        P = self.pattern
        self._csc_matvec(self._jdata, P.indices, P.indptr, v, Jv)

    def event_function(self):
        """Root functions for IDA: the terminal root ω = stop_omega (ω decreasing); none
        (a constant) with a prescribed speed, where stop_omega does not apply."""
        stop = self.scene.stop_omega
        prescribed = self.prescribed

        def events(t, y, yp, out):
            out[0] = 1.0 if prescribed else y[OMEGA] - stop

        events.terminal = [True]
        events.direction = [-1]
        return events

    def start(self, solver):
        y0, yp0 = self.initial_state()
        self.restart(solver, 0.0, y0, yp0)
        return y0

    def restart(self, solver, t: float, y: np.ndarray, yp: np.ndarray) -> None:
        """(Re-)initialise ``solver`` at (t, y, y') (a friction mode switch restarts there)."""
        solver.init_step(t, y, yp)

    # ---------------------------------------------------------------- outputs
    def observe(self, t, y):
        out = np.zeros(N_COLUMNS)
        self.observe_kernel(
            t,
            y,
            self.pstar(t),
            self.params,
            self.lam,
            self.Mb,
            self.Kb,
            self.iu,
            self.iv,
            self.ith,
            self.iq,
            self.layout.energy,
            out,
            self._work,
            self.drive_t,
            self.drive_w,
        )
        return out

    def compact(self, y):
        """What the driver keeps of a state for the beam fields (all of it here)."""
        return y

    def fields(self, t, y):
        """(u, θ) at the beam nodes, the clamp's θ(1) = θ_dev(t) included."""
        u = np.zeros(self.scene.n_elements + 1)
        th = np.zeros(self.scene.n_elements + 1)
        u[:-1] = y[self.iu[0::2]]
        if self.ith.size == th.size:  # the exchange condition: θ(1) is a dof
            th[:] = y[self.ith]
            return u, th
        th[:-1] = y[self.ith]
        th[-1] = float(self.scene.theta_dev_at(t))
        return u, th

    def stats(self, solver):
        out = {
            "steps": self.attempts - self.rejected,
            "rejected_steps": self.rejected,
            "function_evals": self.n_res,
            "jacobian_evals": self.n_jac,
            "linear_solves": self.n_res,
            "linear_solver": self.linsolver,
            "unknowns": self.layout.size,
            "residual_evals": self.n_res,
        }
        if self.linsolver.startswith("gmres"):
            out.update(preconditioner_setups=self.n_psetup, linear_solves=self.n_psolve)
        return out
