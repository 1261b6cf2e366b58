"""Forward sensitivities on IDA (issue 39): the sensitivity equations appended to the DAE.

For F(t, y, y'; θ) = 0 the sensitivity s_k = θ̂_k ∂y/∂θ_k of each parameter solves

    F_y s_k + F_y' s_k' + θ̂_k F_θk = 0,   s_k(0) = θ̂_k ∂y₀/∂θ_k,   s_k'(0) = θ̂_k ∂y₀'/∂θ_k

(Hindmarsh & Serban, *User Documentation for IDAS*, §2.5, "forward sensitivity analysis").
:class:`ForwardSystem` integrates [y, s_1, …, s_m] as one DAE with IDA, its Newton matrix the
block diagonal diag(J, …, J), J = F_y + c_j F_y' (IDAS's *simultaneous corrector*: the
blocks' coupling through ∂(F_y s)/∂y is left to Newton's iteration). The state's Jacobian
is the base system's analytic one (dense for the quasi-static beam, compressed-column for
the full beam), so F_y s_k is exact; F_y' is constant for both (mass matrices and the
wheel's inertia) and taken once. θ̂_k F_θk is a difference of the residuals of perturbed
systems (:mod:`.parameters`), the state's error test covers the sensitivities too (their
absolute tolerances the state's: s_k has the state's units).

Why not the official bindings ``sundials4py`` (IDAS itself): they do not install here (no
distribution for this platform on the package index, checked 2026-12-25), and an IDAS
sensitivity residual called per parameter from Python costs what this one costs.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp
from sksundae.ida import IDA

from brake_mol.solvers.options import solver_rtol
from brake_mol.solvers.precond import csc_matvec

__all__ = ["ForwardSystem"]


class _Dense:
    """The quasi-static beam's dense analytic Jacobian."""

    kind = "dense"

    def __init__(self, system) -> None:
        self.system = system
        n = system.size
        self.n = n
        self._J = np.zeros((n, n))
        self._const = isinstance(system.scene.p_star, float)

    def _fill(self, t, y, yp, cj, JJ) -> None:
        s = self.system
        s.device_at(t)
        ps = s.scene.p_star if self._const else s.pstar(t)
        s.jacobian_kernel(t, y, yp, cj, JJ, ps, s.params, *s.args)

    def state_jacobian(self, t, y, yp):
        """F_y at (t, y, y'), in a buffer reused by the next call."""
        self._fill(t, y, yp, 0.0, self._J)
        return self._J

    def newton(self, t, y, yp, cj):
        J = np.zeros((self.n, self.n))
        self._fill(t, y, yp, cj, J)
        return J

    def products(self, A, S, out) -> None:
        """out[k] = A S[k] for each row of S."""
        np.matmul(S, A.T, out=out)

    def to_dense(self, A):
        return A


class _Sparse:
    """The full beam's analytic Jacobian on its compressed-column pattern."""

    kind = "sparse"

    def __init__(self, system) -> None:
        self.system = system
        self.n = system.layout.size
        P = system.pattern
        self.indices, self.indptr = P.indices.astype(np.int64), P.indptr.astype(np.int64)
        self._data = np.zeros(P.nnz)
        self._tmp = np.zeros(self.n)

    def state_jacobian(self, t, y, yp):
        self.system.device_at(t)
        self.system.jacobian(t, y, 0.0, self._data)
        return self._data

    def newton(self, t, y, yp, cj):
        data = np.zeros(self._data.size)
        self.system.device_at(t)
        self.system.jacobian(t, y, cj, data)
        return data

    def products(self, A, S, out) -> None:
        for k in range(S.shape[0]):
            csc_matvec(A, self.indices, self.indptr, S[k], out[k])

    def to_dense(self, A):
        P = self.system.pattern
        return sp.csc_matrix((A, P.indices, P.indptr), shape=P.shape).toarray()


def linearisation(system):
    """The Jacobian access of a base system: dense (quasi-static), sparse (full)."""
    if hasattr(system, "jacobian_kernel") and hasattr(system, "args"):
        return _Dense(system)
    if hasattr(system, "pattern") and hasattr(system, "jacobian"):
        return _Sparse(system)
    raise NotImplementedError(type(system).__name__)


class ForwardSystem:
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
        y0, yp0 = system.initial_state()
        # F_y' (constant: the mass matrices, J, the Kelvin–Voigt lag): J(c_j = 1) − J(0)
        A0 = np.array(self.lin.newton(0.0, y0, yp0, 0.0))
        self.B = np.array(self.lin.newton(0.0, y0, yp0, 1.0)) - A0
        self._res = np.zeros(n)
        self._tmp = np.zeros((m, n))

    # ------------------------------------------------------------------ residual
    def parameter_residuals(self, t, y, yp, out) -> None:
        """out[k] = θ̂_k ∂F/∂θ_k at (t, y, y') (the stencil of :mod:`.parameters`)."""
        from brake_mol.derivatives.parameters import RELATIVE_STEP

        r = self._res
        base = None
        for k, (par, systems) in enumerate(zip(self.parameters, self.perturbed)):
            acc = out[k]
            acc[:] = 0.0
            for o, w, sysk in zip(par.offsets, par.weights, systems):
                if sysk is None:
                    if base is None:
                        base = np.zeros(self.n)
                        self.system.residual(t, y, yp, base)
                    acc += w * base
                else:
                    sysk.residual(t, y, yp, r)
                    acc += w * r
            acc /= RELATIVE_STEP

    def residual(self, t, Y, YP, R) -> None:
        n, m = self.n, self.m
        y, yp = Y[:n], YP[:n]
        self.system.residual(t, y, yp, R[:n])
        A = self.lin.state_jacobian(t, y, yp)
        S = Y[n:].reshape(m, n)
        SP = YP[n:].reshape(m, n)
        out = R[n:].reshape(m, n)
        self.lin.products(A, S, out)
        self.lin.products(self.B, SP, self._tmp)
        out += self._tmp
        self.parameter_residuals(t, y, yp, self._tmp)
        out += self._tmp

    # ------------------------------------------------------------------ initial state
    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """[y₀, s₀] and [y₀', s₀']: each s_k(0) the stencil's difference of the perturbed
        systems' consistent initial states (s_k'(0) consistent to the stencil's order)."""
        from brake_mol.derivatives.parameters import RELATIVE_STEP

        n = self.n
        y0, yp0 = self.system.initial_state()
        Y, YP = np.zeros(self.size), np.zeros(self.size)
        Y[:n], YP[:n] = y0, yp0
        for k, (par, systems) in enumerate(zip(self.parameters, self.perturbed)):
            sl = slice(n * (k + 1), n * (k + 2))
            for o, w, sysk in zip(par.offsets, par.weights, systems):
                yk, ypk = (y0, yp0) if sysk is None else sysk.initial_state()
                Y[sl] += w * yk / RELATIVE_STEP
                YP[sl] += w * ypk / RELATIVE_STEP
        return Y, YP

    # ------------------------------------------------------------------ SUNDIALS
    def make_solver(self, *, rtol, atol, stop_omega, tip, prescribed, max_steps=2_000_000):
        """IDA on the augmented DAE, the roots ω = stop_omega (terminal, falling) and
        θ_tip' = 0 (a peak of the tip temperature: falling, not terminal)."""
        rtol = solver_rtol(rtol)
        n, m = self.n, self.m
        system = self
        base_atol = self.system.atol_vector(rtol, atol)
        atol_v = np.tile(base_atol, m + 1)
        from brake_mol.solvers.layout import OMEGA

        def resfn(t, Y, YP, R):
            system.n_res += 1
            system.residual(t, Y, YP, R)

        def events(t, Y, YP, out):
            out[0] = 1.0 if prescribed else Y[OMEGA] - stop_omega
            out[1] = YP[tip]

        events.terminal, events.direction = [True, False], [-1, -1]
        algebraic = []
        alg0 = self._algebraic()
        for k in range(m + 1):
            algebraic += [int(i + k * n) for i in alg0]
        opts = dict(
            rtol=rtol,
            atol=atol_v,
            eventsfn=events,
            num_events=2,
            max_num_steps=int(max_steps),
            algebraic_idx=algebraic,
        )
        if self.lin.kind == "dense":

            def jacfn(t, Y, YP, R, cj, JJ):
                system.n_jac += 1
                J = system.lin.newton(t, Y[:n], YP[:n], cj)
                for k in range(m + 1):
                    JJ[k * n : (k + 1) * n, k * n : (k + 1) * n] = J

            opts.update(linsolver="dense", jacfn=jacfn)
        else:
            pattern = sp.block_diag([self.system.pattern] * (m + 1), format="csc")
            pattern.sort_indices()
            nnz = self.system.pattern.nnz

            def jacfn(t, Y, YP, R, cj, JJ):
                system.n_jac += 1
                data = system.lin.newton(t, Y[:n], YP[:n], cj)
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
        return [s.iu] if s.scene.d == 0 else []
