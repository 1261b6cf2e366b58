"""Forward sensitivities on IDA (issue 39): the sensitivity equations appended to the DAE.

For F(t, y, y'; θ) = 0 the sensitivity s_k = θ̂_k ∂y/∂θ_k of each parameter solves

    F_y s_k + F_y' s_k' + θ̂_k F_θk = 0,   s_k(0) = θ̂_k ∂y₀/∂θ_k,   s_k'(0) = θ̂_k ∂y₀'/∂θ_k

(Hindmarsh & Serban, *User Documentation for IDAS*, §2.5, "forward sensitivity analysis").
:class:`ForwardSystem` integrates [y, s_1, …, s_m] as one DAE with IDA, its Newton matrix the
block diagonal diag(J, …, J), J = F_y + c_j F_y' (IDAS's *simultaneous corrector*: the
blocks' coupling through ∂(F_y s)/∂y is left to Newton's iteration). The state's Jacobian
is the base system's analytic one (dense for the quasi-static beam, compressed-column for
the full beam), so F_y s_k is exact (the modal beam, which has none, takes differences:
:mod:`.linearisation`); F_y' is constant (mass matrices and the wheel's inertia) and taken
once. θ̂_k F_θk is a difference of the residuals of perturbed
systems (:mod:`.parameters`), the state's error test covers the sensitivities too (their
absolute tolerances the state's: s_k has the state's units).

Why not the official bindings ``sundials4py`` (IDAS itself, with its staggered corrector):
they do not install here (no distribution for this platform on the package index, checked
2026-12-25), so they could not be measured against this.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp
from sksundae.ida import IDA

from brake_mol.derivatives.linearisation import linearisation
from brake_mol.solvers.options import solver_rtol
from brake_mol.solvers.precond import csc_matvec
from brake_mol.solvers.registry import AttemptCounter
from brake_mol.solvers.residual import readonly

__all__ = ["ForwardSystem"]

#: base unknowns above which the full beam's augmented system takes GMRES with the block
#: preconditioner instead of SuperLU_MT on the block-diagonal pattern (Example 1, regularised,
#: one parameter: about equal at 400 elements, 18 s and 17 s; the preconditioner's memory
#: stays linear in the parameters, the sparse LU's fill does not)
KRYLOV_ABOVE = 2000


class ForwardSystem(AttemptCounter):
    """A base system and its parameters' sensitivities as one DAE for IDA (module docstring).

    Parameters
    ----------
    system
        The base system (:class:`~brake_mol.solvers.quasi_static.QuasiStaticSystem` or
        :class:`~brake_mol.solvers.ida.IDASystem`, built without the energy quadratures).
    parameters : list of Parameter
        :func:`.parameters.parameters`.
    perturbed : list of list
        Per parameter, the systems of its stencil's scenes (None at offset 0).
    """

    def __init__(self, system, parameters, perturbed) -> None:
        self.system, self.parameters, self.perturbed = system, parameters, perturbed
        self.lin = linearisation(system)
        self.n = n = self.lin.n
        self.m = m = len(parameters)
        self.size = n * (m + 1)
        self.n_res = self.n_jac = 0
        for row in perturbed:  # the same mass matrices: one factorisation for all
            for sysk in row:
                if sysk is not None and hasattr(system, "heat") and sysk.heat is system.heat:
                    system.consistent_yp(0.0, system.initial_state()[0])
                    sysk._heat_lu = system._heat_lu
        self._y0 = system.initial_state()
        y0, yp0 = map(readonly, self._y0)
        # F_y' (constant: the mass matrices, J, the Kelvin–Voigt lag): J(c_j = 1) − J(0)
        A0 = np.array(self.lin.newton(0.0, y0, yp0, 0.0))
        self.B = np.array(self.lin.newton(0.0, y0, yp0, 1.0)) - A0
        self._res = np.zeros(n)
        self._base_res = np.zeros(n)
        self._tmp = np.zeros((m, n))
        self._setup_residuals()

    def set_mode(self, mode: str, sign: float, t: float = 0.0, y=None) -> None:
        """Put the base and every perturbed system in the exact inclusion's friction mode
        (:mod:`.switches`): their records, the constant F_y' (a stuck tip carries the
        wheel's inertia, ω becomes algebraic) and the compiled stencil follow it."""
        systems = [self.system] + [s for row in self.perturbed for s in row if s is not None]
        for sysk in systems:
            sysk.set_mode(mode, sign)
        y = self._y0[0] if y is None else y
        y, yp = readonly(np.array(y)), readonly(np.zeros(self.n))
        A0 = np.array(self.lin.newton(t, y, yp, 0.0))
        self.B = np.array(self.lin.newton(t, y, yp, 1.0)) - A0
        self._setup_residuals()

    # ------------------------------------------------------------------ residual
    @staticmethod
    def _bind(system):
        """(kernel, params, args, constant p* or None, system) of a system's residual: called
        straight, without its Python wrapper (a few µs per call, 2m calls per residual)."""
        args = system.args if hasattr(system, "args") else system.residual_args
        ps = system.scene.p_star
        return (system.residual_kernel, system.params, args,
                float(ps) if isinstance(ps, float) else None, system)  # fmt: skip

    def _setup_residuals(self) -> None:
        from brake_mol.derivatives.parameters import RELATIVE_STEP

        self._base_bound = self._bind(self.system)
        stencil = []  # (k, weight / h, bound or None for the base)
        for k, (par, systems) in enumerate(zip(self.parameters, self.perturbed)):
            for w, sysk in zip(par.weights, systems):
                stencil.append((k, w / RELATIVE_STEP, None if sysk is None else self._bind(sysk)))
        self._stencil = stencil
        from brake_mol.derivatives.stencil import Stencil

        self._compiled = Stencil.build(self.system, stencil, self.n)
        self._varies = any(b is not None and b[4].device_varies for _, _, b in stencil) or bool(
            self.system.device_varies
        )

    def _call(self, bound, t, y, yp, out) -> None:
        kernel, params, args, ps, system = bound
        if self._varies:
            system.device_at(t)
        kernel(t, y, yp, out, system.pstar(t) if ps is None else ps, params, *args)

    def parameter_residuals(self, t, y, yp, out) -> None:
        """out[k] = θ̂_k ∂F/∂θ_k at (t, y, y') (the stencil of :mod:`.parameters`); y, y'
        read-only (as SUNDIALS hands them: the kernels are compiled for those)."""
        if self._compiled is not None:
            self._compiled(t, y, yp, out)
            return
        r, base = self._res, self._base_res
        out[:, :] = 0.0
        have_base = False
        for k, wh, bound in self._stencil:
            if bound is None:
                if not have_base:
                    self._call(self._base_bound, t, y, yp, base)
                    have_base = True
                out[k] += wh * base
            else:
                self._call(bound, t, y, yp, r)
                out[k] += wh * r

    def residual(self, t, Y, YP, R) -> None:
        n, m = self.n, self.m
        y, yp = Y[:n], YP[:n]
        self._call(self._base_bound, t, y, yp, R[:n])
        S = Y[n:].reshape(m, n)
        SP = YP[n:].reshape(m, n)
        out = R[n:].reshape(m, n)
        self.lin.sensitivity_residual(t, y, yp, S, SP, self.B, out, self._tmp)
        self.parameter_residuals(t, y, yp, self._tmp)
        out += self._tmp

    # ------------------------------------------------------------------ initial state
    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """[y₀, s₀] and [y₀', s₀']: each s_k(0) the stencil's difference of the perturbed
        systems' consistent initial states (s_k'(0) consistent to the stencil's order)."""
        from brake_mol.derivatives.parameters import RELATIVE_STEP

        n = self.n
        y0, yp0 = self._y0
        Y, YP = np.zeros(self.size), np.zeros(self.size)
        Y[:n], YP[:n] = y0, yp0
        for k, (par, systems) in enumerate(zip(self.parameters, self.perturbed)):
            sl = slice(n * (k + 1), n * (k + 2))
            for w, sysk in zip(par.weights, systems):
                yk, ypk = (y0, yp0) if sysk is None else sysk.initial_state()
                Y[sl] += w * yk / RELATIVE_STEP
                YP[sl] += w * ypk / RELATIVE_STEP
        return Y, YP

    # ------------------------------------------------------------------ SUNDIALS
    def make_solver(
        self, *, rtol, atol, stop_omega, tip, prescribed, max_steps=2_000_000, gap=None
    ):
        """IDA on the augmented DAE, the roots ω = stop_omega (terminal, falling) and
        θ_tip' = 0 (a peak of the tip temperature: falling, not terminal); with ``gap``
        (g(t, y, y'), :meth:`.switches.Switches.gap`) also the end of the exact
        inclusion's friction phase (terminal, falling)."""
        rtol = solver_rtol(rtol)
        n, m = self.n, self.m
        system = self
        base_atol = self.system.atol_vector(rtol, atol)
        atol_v = np.tile(base_atol, m + 1)
        from brake_mol.solvers.layout import OMEGA

        count = self.count

        def resfn(t, Y, YP, R):
            system.n_res += 1
            count(t)
            system.residual(t, Y, YP, R)

        # no heating at all (p* ≡ 0): θ_tip' ≡ 0 would be a root everywhere
        ps = self.system.scene.p_star
        heats = not (isinstance(ps, float) and ps == 0.0)

        def events(t, Y, YP, out):
            out[0] = 1.0 if prescribed else Y[OMEGA] - stop_omega
            out[1] = YP[tip] if heats else 1.0
            if gap is not None:
                out[2] = gap(t, Y[:n], YP[:n])

        events.terminal, events.direction = [True, False], [-1, -1]
        if gap is not None:
            events.terminal.append(True)
            events.direction.append(-1)
        algebraic = []
        alg0 = self._algebraic()
        for k in range(m + 1):
            algebraic += [int(i + k * n) for i in alg0]
        opts = dict(
            rtol=rtol,
            atol=atol_v,
            eventsfn=events,
            num_events=2 if gap is None else 3,
            max_num_steps=int(max_steps),
            algebraic_idx=algebraic,
        )
        krylov = hasattr(self.system, "_setup_krylov") and n > KRYLOV_ABOVE
        if self.lin.kind == "sparse" and krylov:
            # the full beam: GMRES on the augmented system, preconditioned by the base's exact
            # Newton solve on each block (the Newton matrix is block-diagonal: one iteration)
            base = self.system
            base._setup_krylov()
            P = base.pattern
            idx, ptr = P.indices.astype(np.int64), P.indptr.astype(np.int64)
            jdata = np.zeros(P.nnz)

            def psetup(t, Y, YP, R, cj):
                base._psetup(t, Y[:n], YP[:n], R[:n], cj)

            def psolve(t, Y, YP, R, rvec, zvec, cj, delta):
                for k in range(m + 1):
                    sl = slice(k * n, (k + 1) * n)
                    base._psolve(t, Y[:n], YP[:n], R[:n], rvec[sl], zvec[sl], cj, delta)

            def jtsetup(t, Y, YP, R, cj):
                system.n_jac += 1
                base.device_at(t)
                base.jacobian(t, Y[:n], cj, jdata)

            def jtsolve(t, Y, YP, R, v, Jv, cj):
                for k in range(m + 1):
                    sl = slice(k * n, (k + 1) * n)
                    csc_matvec(jdata, idx, ptr, v[sl], Jv[sl])

            from sksundae.ida import IDAJacTimes, IDAPrecond

            opts.update(
                linsolver="gmres",
                krylov_dim=5,
                precond=IDAPrecond(psetup, psolve),
                jactimes=IDAJacTimes(jtsetup, jtsolve),
            )
            self.linsolver = "gmres, block preconditioner"
            return IDA(resfn, **opts)
        # SuperLU_MT on the block-diagonal pattern (the quasi-static beam's dense Newton
        # matrix is an arrow: a band and the friction rows; measured faster than SUNDIALS'
        # dense LU on the augmented system, and the full beam's would be too large for it)
        self.linsolver = "sparse (SuperLU_MT)"
        self.lin.structure(*self._y0)
        pattern = sp.block_diag([self.lin.pattern] * (m + 1), format="csc")
        pattern.sort_indices()
        nnz = self.lin.pattern.nnz

        def jacfn(t, Y, YP, R, cj, JJ):
            system.n_jac += 1
            data = system.lin.newton_data(t, Y[:n], YP[:n], cj)
            for k in range(m + 1):
                JJ[k * nnz : (k + 1) * nnz] = data

        opts.update(linsolver="sparse", sparsity=pattern, jacfn=jacfn)
        with warnings.catch_warnings():  # "custom sparse Jacobian ignored": we give jacfn
            warnings.simplefilter("ignore", UserWarning)
            return IDA(resfn, **opts)

    def _algebraic(self) -> list[int]:
        s = self.system
        if hasattr(s, "layout"):
            return list(map(int, s.layout.algebraic))
        if hasattr(s, "bandwidth"):  # the modal beam: the ∫θ chain
            return list(map(int, s.iq))
        return [s.iu] if s.scene.d == 0 else []
