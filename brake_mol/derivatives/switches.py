"""Sensitivities through the exact inclusion's stick ⇄ slip switches (issue 39).

A phase of the exact inclusion (:mod:`brake_mol.solvers.switching`) ends at a root of its gap
g(t, y, y'; θ): g = ±s in slip, μ(0, θ_0)H(p) − |σ| in stick. The switch time τ moves with
the parameters, and the state's rates jump there; the sensitivities jump with them
(the saltation of a hybrid system, Hiskens & Pai, IEEE Trans. CAS-I 47 (2000) 204, eqs.
(10)–(14); Galán, Feehery & Barton, Appl. Numer. Math. 31 (1999) 17, for DAEs):

    dτ/dθ = −(g_y s + g_y' s' + g_θ) / ġ,        s⁺ = s⁻ + (ẏ⁻ − ẏ⁺) dτ/dθ,

ẏ⁻ and ẏ⁺ the consistent rates of the old and the new mode at the switch. Here

* the numerator, the gap's total derivative along the parameter: g_θ on the parameter's own
  stencil (:mod:`.parameters`: the perturbed systems' gaps at the same state), g_y s + g_y' s'
  a central difference of the gap along (s, s'), the step scaled to the sensitivity (which
  grows to 1e4 of the state through stick–slip);
* ġ is the gap's rate along the flow of the old mode, a central difference along the
  tangent, g(t ± δ, y ± δ ẏ, ẏ(t ± δ, y ± δ ẏ)) with the mode's consistent rates (exact in
  the limit: the stick's gap is a function of (t, y) once y' is consistent);
* the new phase's consistent s'⁺ solve the new mode's sensitivity equations for s' at s⁺:
  F_y' s' = −(F_y s⁺ + θ̂ F_θ) on the differential rows, the algebraic chains differentiated
  (the linear part of the systems' ``consistent_yp``).

A maximum of the tip temperature at a switch (heating stops when the tip sticks: a kink,
not a root of θ_tip') moves with τ: dP/dθ = s⁻_tip + θ_tip'⁻ dτ/dθ, the same from either side.
The impact that closes the slip left at a switch (:meth:`~.switching.FrictionModes.
project_stick`) adds nothing to first order: on the phase-end surface the slip is a constant
(0, or the hysteresis band after a fall-back).
"""

from __future__ import annotations

import math

import numpy as np

from brake_mol.errors import FAILURE_CODES, SceneError, SolverError

__all__ = ["Switches"]

#: relative step of the gap's rate along the flow (central: truncation ~δ², rounding ~eps/δ)
RATE_STEP = 1e-6
#: how far a difference along a sensitivity moves the state, relative to it
DIRECTION_STEP = 1e-6


class Switches:
    """The friction modes of a :class:`~.forward.ForwardSystem` whose systems carry the exact
    inclusion (:class:`~brake_mol.solvers.switching.FrictionModes`): the phase-end root, and
    at each switch the new mode, the sensitivities' jump and their consistent rates.

    Attributes
    ----------
    phases : list of (start, end, mode)
        As a switching run's ``friction_modes``.
    kinks : list of (t, θ_tip, dθ_tip/dθ̂)
        The tip temperature at each switch and its derivative (the peak's candidates).
    """

    def __init__(self, fwd, rtol: float, atol, max_switches: int = 100_000) -> None:
        from brake_mol.solvers.options import solver_rtol

        self.fwd = fwd
        base = fwd.system
        r = solver_rtol(rtol)
        base.set_bands(r, base.atol_vector(r, atol))
        self.gap_events = base.event_function()
        self._g = np.zeros(2)
        self.max_switches = max_switches
        self.phases: list[tuple[float, float, str]] = []
        self.kinks: list[tuple[float, float, np.ndarray]] = []
        self.switches = 0
        self._t0 = 0.0

    # ------------------------------------------------------------------ the first phase
    def start(self) -> None:
        """Slip in the direction of the initial slip rate (before the initial state)."""
        base = self.fwd.system
        y0, _ = base.initial_state()
        s0 = base.slip_rate(0.0, y0)
        if s0 == 0.0:
            raise SceneError(
                "sensitivities: the tip starts on the wheel's speed (slip rate 0 at t = 0): "
                "the exact inclusion's first phase is undecided there; give the wheel a "
                "speed, or friction='regularised'"
            )
        self.fwd.set_mode("slip", 1.0 if s0 > 0 else -1.0)

    def gap(self, t, y, yp) -> float:
        """The phase end's root function (with its hysteresis band until armed)."""
        self.gap_events(t, y, yp, self._g)
        return float(self._g[1])

    # ------------------------------------------------------------------ one switch
    def switch(self, t: float, Y: np.ndarray, YP: np.ndarray):
        """The state, its sensitivities and their rates after the switch at the root t:
        (Y⁺, YP⁺) for the solver's restart."""
        from brake_mol.solvers.switching import _label, _next_mode

        fwd, base = self.fwd, self.fwd.system
        n, m = fwd.n, fwd.m
        y = np.array(Y[:n])
        S = np.array(Y[n:]).reshape(m, n)
        SP = np.array(YP[n:]).reshape(m, n)
        yp_old = base.consistent_yp(t, y)
        rate = self._gap_rate(t, y, yp_old)
        if not (math.isfinite(rate) and rate != 0.0):
            raise SolverError(
                f"sensitivities: the phase end at t = {t:.9g} ({_label(base)}) is tangent "
                f"to the flow (rate of its gap {rate:.3g}): the switch time has no derivative "
                "there (a grazing contact); friction='regularised' differentiates it",
                t=t,
                omega=float(base.omega(t, y)),
                code=FAILURE_CODES["zeno"],
            )
        dtau = -self._gap_derivatives(t, y, np.array(YP[:n]), S, SP) / rate
        tip = int(base.ith[0])
        self.kinks.append((t, float(y[tip]), S[:, tip] + yp_old[tip] * dtau))
        self.phases.append((self._t0, t, _label(base)))
        self._t0 = t
        mode, sign, y_new = _next_mode(base, t, y, YP[:n], None)
        fwd.set_mode(mode, sign, t, y_new)
        yp_new = base.consistent_yp(t, y_new)
        S_new = self._settle_algebraic(t, y_new, yp_new, S + np.outer(dtau, yp_old - yp_new))
        SP_new = self._consistent_rates(t, y_new, yp_new, S_new)
        self.switches += 1
        if self.switches > self.max_switches:
            raise SolverError(
                f"sensitivities: more than {self.max_switches} stick/slip switches by t = {t:.6g}",
                t=t,
                omega=float(base.omega(t, y_new)),
                code=FAILURE_CODES["max_switches"],
            )
        Yn, YPn = np.empty_like(Y), np.empty_like(YP)
        Yn[:n], YPn[:n] = y_new, yp_new
        Yn[n:], YPn[n:] = S_new.ravel(), SP_new.ravel()
        return Yn, YPn

    def close(self, t: float) -> list[tuple[float, float, str]]:
        from brake_mol.solvers.switching import _label

        self.phases.append((self._t0, t, _label(self.fwd.system)))
        return self.phases

    # ------------------------------------------------------------------ the pieces
    def _gap_rate(self, t, y, yp) -> float:
        """ġ along the old mode's flow: a central difference along the tangent ẏ."""
        base = self.fwd.system
        d = RATE_STEP * max(1.0, abs(t))
        g = []
        for sgn in (1.0, -1.0):
            ts, ys = t + sgn * d, y + sgn * d * yp
            g.append(base.phase_gap(ts, ys, base.consistent_yp(ts, ys)))
        return (g[0] - g[1]) / (2.0 * d)

    @staticmethod
    def _direction_step(y, S) -> float:
        """A step δ along a sensitivity s that moves the state by ~1e-6 of itself (the
        sensitivities grow to 1e4 of the state through stick–slip: the parameter's own
        step, 1e-5, would move it nonlinearly far)."""
        size = float(np.max(np.abs(S) / np.maximum(np.abs(y), 1.0)))
        return DIRECTION_STEP / max(size, 1e-300)

    def _gap_derivatives(self, t, y, yp, S, SP) -> np.ndarray:
        """θ̂_k (g_y s + g_y' s' + g_θ) for every parameter: g_θ on the parameter's stencil
        (the perturbed systems' gaps at the same state), g_y s + g_y' s' a central
        difference of the base's gap along (s, s')."""
        from brake_mol.derivatives.parameters import RELATIVE_STEP

        fwd, base = self.fwd, self.fwd.system
        out = np.zeros(fwd.m)
        g0 = base.phase_gap(t, y, yp)
        for k, (par, systems) in enumerate(zip(fwd.parameters, fwd.perturbed)):
            acc = 0.0
            for w, sysk in zip(par.weights, systems):
                acc += w * (g0 if sysk is None else sysk.phase_gap(t, y, yp))
            d = self._direction_step(y, S[k])
            along = base.phase_gap(t, y + d * S[k], yp + d * SP[k])
            along -= base.phase_gap(t, y - d * S[k], yp - d * SP[k])
            out[k] = acc / RELATIVE_STEP + along / (2.0 * d)
        return out

    def _consistent_rates(self, t, y, yp, S) -> np.ndarray:
        """s'⁺ consistent for the new mode: each sensitivity's residual at s' = 0, g = F_y s
        + θ̂ F_θ (the augmented residual's own pieces, so exactly what IDA integrates), then
        the new mode's linear rates (:meth:`~brake_mol.solvers.residual.ResidualSystem.
        sensitivity_rates`)."""
        g = self._residual_at_rest(t, y, yp, S)
        return np.array([self.fwd.system.sensitivity_rates(gk) for gk in g])

    def _residual_at_rest(self, t, y, yp, S) -> np.ndarray:
        """g_k = F_y s_k + θ̂_k F_θk: each sensitivity's residual at s' = 0."""
        from brake_mol.solvers.residual import readonly

        fwd = self.fwd
        g, tmp, par = np.zeros_like(S), np.zeros_like(S), np.zeros_like(S)
        y, yp = readonly(np.array(y)), readonly(np.array(yp))
        fwd.lin.sensitivity_residual(t, y, yp, S, np.zeros_like(S), fwd.B, g, tmp)
        fwd.parameter_residuals(t, y, yp, par)
        return g + par

    def _settle_algebraic(self, t, y, yp, S) -> np.ndarray:
        """The sensitivities of the new mode's algebraic unknowns (ω = v_0/h in stick, the ∫θ
        chain) solved from their rows, F_y s + θ̂ F_θ = 0 there: the jump leaves them right
        to the switch time's rounding, and IDA would take that as the first step's error."""
        import scipy.sparse as sp
        import scipy.sparse.linalg as spl

        from brake_mol.solvers.layout import OMEGA
        from brake_mol.solvers.residual import readonly
        from brake_mol.solvers.switching import STICK

        fwd, base = self.fwd, self.fwd.system
        if not hasattr(fwd.lin, "to_matrix"):
            return S
        # by structure, not by F_y' = 0: a graded heat mesh's tip rows are 1e-7 of the
        # wheel's inertia, and the modal beam's F_y' is a difference
        alg = list(fwd._algebraic()) + ([OMEGA] if base.mode == STICK else [])
        alg = np.array(sorted(set(alg)), dtype=np.int64)
        if alg.size == 0:
            return S
        J = fwd.lin.to_matrix(fwd.lin.newton(t, readonly(np.array(y)), readonly(yp), 0.0))
        lu = spl.splu(sp.csc_matrix(J[alg][:, alg]))
        g = self._residual_at_rest(t, y, yp, S)
        S = np.array(S)
        for k in range(S.shape[0]):
            S[k, alg] -= lu.solve(g[k, alg])
        return S
