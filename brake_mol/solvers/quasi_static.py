"""The quasi-static beam (``beam_model = "quasi-static"``, issue 38): the beam's inertia
dropped, its deflection following the tip force through the static compliance.

When sliding is stable and the beam's first period is far below the stop, its vibration
averages out of T*, the temperatures and the wear; a transient run still resolves every
period (a steel pin: ~800 of the first mode, millions of the mesh's highest). Dropping
the beam's mass from (2.8) leaves the Kelvin–Voigt spring c²K_b(u + d u_t) = F e_tip, whose
tip deflection the Hermite cubics give exactly for a tip load, u(0) + d u_t(0) = F/(3c²)
(SPEC §8), with the static shape w(x) = (2 − 3x + x³)/2 · u(0). Without the mass the tip's
velocity cannot carry the falling friction's negative damping (a massless spring against
a negative dashpot grows at 3c²/|∂F/∂s|, not at the beam's rate): the friction is taken at
the wheel's surface speed, s = h ω, the tip at rest. The rest is the model's:

    J ω' = −h F,  F = μ(|s|_ε, θ(0)) H(p) sgn_ε(s)                       (2.22), (2.21)
    ξ' = k_we p |s|_ε,  p = (p* + α ∫θ dx − δ_w ξ)₊                      (2.23), (2.6)
    M_t θ' + k_B K_t θ = γ P_f e_0,  P_f = μ H(p) |s|_ε                   (2.9), (2.19)

with the beam's temperature on its own mesh graded towards the tip
(:class:`~brake_mol.fem.graded_heat.GradedHeatFEM`), so that the first elements resolve
the heat's penetration √(k_B t) (4 mm of a 100 mm steel pin in 1 s). The wheel never
sticks here (s = h ω > 0 until the stop), so friction "auto", "switching" and
"regularised" differ only by sgn_ε. The energy balance of SPEC §8 holds up to the spring's
strain energy ½·3c²u(0)², which the tip's neglected velocity would have carried: the
model's error, of the order of the static deflection over the sliding distance
(:func:`brake_mol.analysis.model_choice.quasi_static_error`).
"""

from __future__ import annotations

import numba as nb
import numpy as np
from sksundae.ida import IDA

from brake_mol.fem.heat import clamp_integral, clamp_row, set_device_temperature
from brake_mol.physics.contact import (
    DRIVE_FREE,
    KIND_FIXED_SIGN,
    device_points,
    device_varies,
    drive_points,
    friction_state,
    kernel_parameters,
    wheel_row,
    wheel_speed,
)
from brake_mol.physics.friction import friction_parameters, kernel_for
from brake_mol.physics.heat import beam_heat
from brake_mol.physics.scales import reference_scales
from brake_mol.solution.schema import N_COLUMNS, Col
from brake_mol.solvers.observe import record_contact
from brake_mol.solvers.options import solver_rtol
from brake_mol.solvers.registry import AttemptCounter
from brake_mol.solvers.residual import atol_vector, readonly

__all__ = ["QuasiStaticSystem", "static_shape"]

OMEGA, XI, EF, EV = 0, 1, 2, 3


def static_shape(x: np.ndarray) -> np.ndarray:
    """The cantilever's deflection under a tip load, per unit tip deflection:
    (2 − 3x + x³)/2 (clamped at x = 1)."""
    x = np.asarray(x, dtype=float)
    return (2.0 - 3.0 * x + x**3) / 2.0


@nb.njit(cache=True)
def _tip_integral(y, ith, wint, params):
    q0 = clamp_integral(params)
    for j in range(ith.size):
        q0 += wint[j] * y[ith[j]]
    return q0


@nb.njit(cache=True)
def qs_residual(t, y, yp, res, pstar, params, lam, Mt, Kt, wint, iu, ith, energy, drive_t, drive_w):
    """F(t, y, y') of the quasi-static beam (module docstring); Mt, Kt in lower band form."""
    omega = wheel_speed(t, y[OMEGA], params, drive_t, drive_w)
    s = params[0].h * omega
    q0 = _tip_integral(y, ith, wint, params)
    F, dF, Pf, dP, r, dr, p = friction_state(s, y[ith[0]], q0, y[XI], pstar, params, lam)
    res[XI] = yp[XI] - r
    res[OMEGA] = wheel_row(y[OMEGA], yp[OMEGA], 0.0, F, omega, params)
    c2, d = params[0].c2, params[0].d
    res[iu] = 3.0 * c2 * (y[iu] + d * yp[iu]) - F
    kB = params[0].k_beam
    nt = ith.size
    for j in range(nt):
        res[ith[j]] = Mt[0, j] * yp[ith[j]] + kB * Kt[0, j] * y[ith[j]]
    for j in range(nt - 1):
        res[ith[j + 1]] += Mt[1, j] * yp[ith[j]] + kB * Kt[1, j] * y[ith[j]]
        res[ith[j]] += Mt[1, j] * yp[ith[j + 1]] + kB * Kt[1, j] * y[ith[j + 1]]
    res[ith[0]] -= beam_heat(params[0].gamma, Pf)
    res[ith[nt - 1]] += clamp_row(params)
    if energy:
        res[EF] = yp[EF] - Pf
        res[EV] = yp[EV] - 3.0 * c2 * d * yp[iu] * yp[iu]


@nb.njit(cache=True)
def qs_jacobian(
    t, y, yp, cj, JJ, pstar, params, lam, Mt, Kt, wint, iu, ith, energy, drive_t, drive_w
):
    """JJ = ∂F/∂y + c_j ∂F/∂y' of :func:`qs_residual` (dense; the heat's band plus the
    friction's rows, whose ∫θ = wᵀθ couples every θ_j)."""
    JJ[:, :] = 0.0
    free = params[0].drive == DRIVE_FREE
    h = params[0].h
    omega = wheel_speed(t, y[OMEGA], params, drive_t, drive_w)
    s = h * omega
    q0 = _tip_integral(y, ith, wint, params)
    F, dF, Pf, dP, r, dr, p = friction_state(s, y[ith[0]], q0, y[XI], pstar, params, lam)
    nt = ith.size
    gamma = params[0].gamma

    def add_state(row, d, scale):  # row += scale · d/d(ω, θ0, q0, ξ) of a friction quantity
        if free:
            JJ[row, OMEGA] += scale * d[0] * h
        JJ[row, ith[0]] += scale * d[1]
        for j in range(nt):
            JJ[row, ith[j]] += scale * d[2] * wint[j]
        JJ[row, XI] += scale * d[3]

    # wear: ξ' − r
    JJ[XI, XI] += cj
    add_state(XI, dr, -1.0)
    # wheel: J ω' + h F (free), or W' − h F ω_p (prescribed)
    if free:
        JJ[OMEGA, OMEGA] += params[0].J * cj
        add_state(OMEGA, dF, h)
    else:
        JJ[OMEGA, OMEGA] += cj
        add_state(OMEGA, dF, -h * omega)
    # the spring: 3c²(u + d u') − F
    c2, d = params[0].c2, params[0].d
    JJ[iu, iu] += 3.0 * c2 * (1.0 + d * cj)
    add_state(iu, dF, -1.0)
    # heat: M θ' + k_B K θ − γ P_f e_0
    kB = params[0].k_beam
    for j in range(nt):
        JJ[ith[j], ith[j]] += cj * Mt[0, j] + kB * Kt[0, j]
    for j in range(nt - 1):
        a = cj * Mt[1, j] + kB * Kt[1, j]
        JJ[ith[j + 1], ith[j]] += a
        JJ[ith[j], ith[j + 1]] += a
    add_state(ith[0], dP, -gamma)
    if energy:
        JJ[EF, EF] += cj
        add_state(EF, dP, -1.0)
        JJ[EV, EV] += cj
        JJ[EV, iu] += -6.0 * c2 * d * yp[iu] * cj


@nb.njit(cache=True)
def qs_observe(t, y, pstar, params, lam, wint, iu, ith, energy, out, drive_t, drive_w):
    """The observation row of one quasi-static state (the tip at rest: no kinetic energy)."""
    omega = wheel_speed(t, y[OMEGA], params, drive_t, drive_w)
    s = params[0].h * omega
    q0 = _tip_integral(y, ith, wint, params)
    F, dF, Pf, dP, r, dr, p = friction_state(s, y[ith[0]], q0, y[XI], pstar, params, lam)
    out[Col.T] = t
    out[Col.OMEGA] = omega
    out[Col.TIP_DISPLACEMENT] = y[iu]
    out[Col.TIP_TEMPERATURE] = y[ith[0]]
    out[Col.WEAR] = y[XI]
    record_contact(out, params[0].gamma, p, Pf, s, F)
    out[Col.KINETIC] = 0.0
    out[Col.STRAIN] = 1.5 * params[0].c2 * y[iu] * y[iu]
    if energy:
        out[Col.VISCOUS_WORK] = y[EV]
        out[Col.FRICTION_WORK] = y[EF]
    out[Col.DRIVE_WORK] = y[OMEGA] if params[0].drive != DRIVE_FREE else 0.0


class QuasiStaticSystem(AttemptCounter):
    """The quasi-static beam wired to scikit-sundae's IDA (a dense Newton matrix, given
    analytically: a few dozen unknowns)."""

    #: the friction treatment it solves by itself: the wheel never sticks (s = h ω)
    never_sticks = True

    def __init__(self, scene, energy: bool = True, heat=None, friction: str = "") -> None:
        from brake_mol.analysis.model_choice import heat_mesh

        self.scene, self.energy = scene, energy
        self.heat = heat_mesh(scene) if heat is None else heat
        self.params = kernel_parameters(scene)
        cm, ck, cw = self.heat.clamp_coefficients
        self.params["clamp_mass"], self.params["clamp_stiffness"], self.params["clamp_weight"] = (
            cm,
            ck,
            cw,
        )
        if scene.friction != "regularised":  # s = h ω > 0 until the stop: the exact sign
            self.params["kind"], self.params["sign"] = KIND_FIXED_SIGN, 1.0
        self.device, self.device_varies = device_points(scene), device_varies(scene)
        self.drive_t, self.drive_w = drive_points(scene)
        self.prescribed = bool(self.params[0]["drive"] != DRIVE_FREE)
        self.lam = friction_parameters(scene)
        head = 4 if energy else 2
        self.iu = head
        nt = self.heat.ndof
        self.ith = np.arange(head + 1, head + 1 + nt, dtype=np.int64)
        self.size = head + 1 + nt
        self.Mt, self.Kt = self.heat.mass_band, self.heat.stiffness_band
        self.wint = self.heat.integral_weights
        self.residual_kernel = kernel_for(qs_residual, scene)
        self.jacobian_kernel = kernel_for(qs_jacobian, scene)
        self.observe_kernel = kernel_for(qs_observe, scene)
        self.args = (self.lam, self.Mt, self.Kt, self.wint, self.iu, self.ith, energy,
                     self.drive_t, self.drive_w)  # fmt: skip
        self.n_res = self.n_jac = 0

    # ---------------------------------------------------------------- evaluation
    def pstar(self, t: float) -> float:
        return self.scene.p_star_value(t)

    def device_at(self, t: float) -> None:
        if self.device_varies:
            set_device_temperature(self.params, self.device, t)

    def residual(self, t, y, yp, res) -> None:
        self.device_at(t)
        self.residual_kernel(
            t, readonly(y), readonly(yp), res, self.pstar(t), self.params, *self.args
        )

    def omega(self, t: float, y: np.ndarray) -> float:
        return float(wheel_speed(t, y[OMEGA], self.params, self.drive_t, self.drive_w))

    def scales(self) -> np.ndarray:
        r = reference_scales(self.scene)
        sc = np.empty(self.size)
        sc[OMEGA] = np.inf if self.prescribed else r["omega"]
        sc[XI] = r["xi"]
        sc[self.iu] = r["u"]
        sc[self.ith] = r["theta"]
        if self.energy:
            sc[[EF, EV]] = np.inf
        return sc

    def atol_vector(self, rtol: float, atol: float | None) -> np.ndarray:
        return atol_vector(self.scales(), rtol, atol)

    # ---------------------------------------------------------------- SUNDIALS
    def make_solver(
        self, *, rtol, atol, linsolver="auto", max_step=0.0, first_step=0.0, max_order=5,
        max_steps=2_000_000,
    ):  # fmt: skip
        rtol = solver_rtol(rtol)
        stop, prescribed = self.scene.stop_omega, self.prescribed

        def events(t, y, yp, out):
            out[0] = 1.0 if prescribed else y[OMEGA] - stop

        events.terminal, events.direction = [True], [-1]
        kernel, args, params, pstar, count = (
            self.residual_kernel, self.args, self.params, self.pstar, self.count
        )  # fmt: skip
        const = isinstance(self.scene.p_star, float)
        device_at = self.device_at if self.device_varies else None
        system = self

        def resfn(t, y, yp, res):
            system.n_res += 1
            count(t)
            if device_at is not None:
                device_at(t)
            kernel(t, y, yp, res, system.scene.p_star if const else pstar(t), params, *args)

        jac = self.jacobian_kernel

        def jacfn(t, y, yp, res, cj, JJ):
            system.n_jac += 1
            if device_at is not None:
                device_at(t)
            jac(t, y, yp, cj, JJ, system.scene.p_star if const else pstar(t), params, *args)

        algebraic = [self.iu] if self.scene.d == 0 else []
        self.linsolver = "dense"
        return IDA(
            resfn,
            jacfn=jacfn,
            rtol=rtol,
            atol=self.atol_vector(rtol, atol),
            eventsfn=events,
            num_events=1,
            max_num_steps=int(max_steps),
            max_step=max_step,
            first_step=first_step,
            max_order=max_order,
            algebraic_idx=algebraic,
            linsolver="dense",
        )

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Consistent (y0, y0'): θ = 0 and the deflection relaxing from 0 (u(0) = 0 with a
        Kelvin–Voigt lag d > 0; the static F/(3c²) at once when d = 0)."""
        s = self.scene
        y = np.zeros(self.size)
        y[OMEGA] = 0.0 if self.prescribed else s.omega0
        y[XI] = s.xi0
        self.device_at(0.0)
        if s.d == 0:
            res = np.zeros(self.size)
            self.residual(0.0, y, np.zeros(self.size), res)
            y[self.iu] = -res[self.iu] / (3.0 * s.c2)  # res = 3c² u − F at u = 0
        return y, self.consistent_yp(0.0, y)

    def consistent_yp(self, t: float, y: np.ndarray) -> np.ndarray:
        """y' with F(t, y, y') = 0 (the heat's mass solved once; the lag's u' = (F/3c² − u)/d)."""
        import scipy.sparse.linalg as spl

        s = self.scene
        if not hasattr(self, "_heat_lu"):
            self._heat_lu = spl.splu(self.heat.mass.tocsc())
        yp, res = np.zeros(self.size), np.zeros(self.size)
        self.residual(t, y, yp, res)
        yp[self.ith] = self._heat_lu.solve(-res[self.ith])
        yp[OMEGA] = -res[OMEGA] if self.prescribed else -res[OMEGA] / s.J
        yp[XI] = -res[XI]
        if s.d > 0:
            yp[self.iu] = -res[self.iu] / (3.0 * s.c2 * s.d)
        if self.energy:
            yp[EF] = -res[EF]
            yp[EV] = 3.0 * s.c2 * s.d * yp[self.iu] ** 2
        return yp

    def start(self, solver):
        y0, yp0 = self.initial_state()
        solver.init_step(0.0, y0, yp0)
        return y0

    def restart(self, solver, t, y, yp) -> None:
        solver.init_step(t, y, yp)

    # ---------------------------------------------------------------- outputs
    def observe(self, t, y):
        out = np.zeros(N_COLUMNS)
        self.device_at(t)
        self.observe_kernel(
            t, readonly(y), self.pstar(t), self.params, self.lam, self.wint, self.iu,
            self.ith, self.energy, out, self.drive_t, self.drive_w,
        )  # fmt: skip
        return out

    def compact(self, y):
        return np.array(y)

    def fields(self, t, y):
        """(u, θ) at the scene's beam nodes: the static shape times the tip deflection, and
        the graded mesh's temperature interpolated (linear: P1 exactly)."""
        n = self.scene.n_elements
        x = np.arange(n + 1) / n
        u = static_shape(x) * y[self.iu]
        th_nodes = self.heat.temperature(y[self.ith], float(self.scene.theta_dev_at(t)))
        return u, np.interp(x, np.asarray(self.heat.nodes), th_nodes)

    def stats(self, solver):
        return {
            "steps": self.attempts - self.rejected,
            "rejected_steps": self.rejected,
            "function_evals": self.n_res,
            "jacobian_evals": self.n_jac,
            "linear_solves": self.n_res,
            "linear_solver": self.linsolver,
            "unknowns": self.size,
            "residual_evals": self.n_res,
            "heat_elements": self.heat.n_elements,
        }
