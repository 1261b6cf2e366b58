"""The modal beam (``beam_model = "modal"``, issue 38): the beam reduced to its tip and its
k lowest fixed-tip modes (Craig–Bampton, :mod:`brake_mol.fem.craig_bampton`), its heat on
its own mesh graded to the tip.

The residual is the full model's (:mod:`.residual`) on the reduced beam:

    u' − v = 0,   M_r v' + c² K_r (u + d v) − F e_0 = 0         (2.8), (2.21)
    J ω' + h F = 0,   ξ' − k_we p |s|_ε = 0                          (2.22), (2.23)
    M_t θ' + k_B K_t θ − γ P_f e_0 = 0,   q_j − q_{j+1} − w_j θ_j = 0   (2.9), (2.6)
    E_f' − P_f = 0,   E_v' − d c² vᵀK_r v = 0

with u, v = [w(0), η] (the tip a physical dof: s = h ω − v_0), and the exact inclusion's
modes (:class:`~brake_mol.solvers.switching.FrictionModes`): in stick the wheel's inertia
J/h² joins the tip dof. The reduced beam's highest frequency is its mode k + 1's, not the
mesh's, so a transient run pays for the modes that matter; unlike the quasi-static beam it
carries the tip's vibration, its negative damping and its stick–slip. Its error against the
full beam is measured, not bounded: the stop-time estimate's ``model`` companion is the same
run with twice the modes.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from sksundae.ida import IDA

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
from brake_mol.physics.friction import friction_parameters, kernel_for
from brake_mol.physics.heat import beam_heat
from brake_mol.physics.scales import reference_scales
from brake_mol.solution.schema import N_COLUMNS, Col
from brake_mol.solvers.mode_rates import ModeRates
from brake_mol.solvers.observe import record_contact
from brake_mol.solvers.options import solver_rtol
from brake_mol.solvers.registry import AttemptCounter
from brake_mol.solvers.residual import atol_vector, readonly
from brake_mol.solvers.switching import FrictionModes

__all__ = ["ModalSystem", "ModalSwitchingSystem", "modal_system"]

OMEGA, XI, EF, EV = 0, 1, 2, 3


@nb.njit(cache=True)
def modal_residual(
    t, y, yp, res, pstar, params, lam, Mr, Kr, Mt, Kt, wint, iu, iv, ith, iq, energy, drive_t,
    drive_w,
):  # fmt: skip
    """F(t, y, y') of the modal beam (module docstring); Mr, Kr dense, Mt, Kt lower bands."""
    m, nt = iu.size, ith.size
    c2 = params[0].c2
    dc2 = params[0].d * c2
    h = params[0].h
    v0 = y[iv[0]]
    omega = wheel_speed(t, y[OMEGA], params, drive_t, drive_w)
    s = h * omega - v0
    stick = params[0].stick
    prescribed = params[0].drive != DRIVE_FREE
    if stick:
        F, Pf, r = 0.0, 0.0, 0.0
    else:
        F, dF, Pf, dP, r, dr, p = friction_state(s, y[ith[0]], y[iq[0]], y[XI], pstar, params, lam)
    res[XI] = yp[XI] - r
    for i in range(m):
        res[iu[i]] = yp[iu[i]] - y[iv[i]]
    for i in range(m):
        acc = 0.0
        for j in range(m):
            acc += Mr[i, j] * yp[iv[j]] + Kr[i, j] * (c2 * y[iu[j]] + dc2 * y[iv[j]])
        res[iv[i]] = acc
    if stick and prescribed:
        F = res[iv[0]]  # the stick force σ
        res[iv[0]] = s
    elif stick:
        res[iv[0]] += params[0].J / (h * h) * yp[iv[0]]
    else:
        res[iv[0]] -= F
    res[OMEGA] = wheel_row(y[OMEGA], yp[OMEGA], v0, F, omega, params)
    kB = params[0].k_beam
    for j in range(nt):
        res[ith[j]] = Mt[0, j] * yp[ith[j]] + kB * Kt[0, j] * y[ith[j]]
    for j in range(nt - 1):
        res[ith[j + 1]] += Mt[1, j] * yp[ith[j]] + kB * Kt[1, j] * y[ith[j]]
        res[ith[j]] += Mt[1, j] * yp[ith[j + 1]] + kB * Kt[1, j] * y[ith[j + 1]]
    res[ith[0]] -= beam_heat(params[0].gamma, Pf)
    res[ith[nt - 1]] += clamp_row(params)
    for j in range(nt):
        nxt = y[iq[j + 1]] if j + 1 < nt else clamp_integral(params)
        res[iq[j]] = y[iq[j]] - nxt - wint[j] * y[ith[j]]
    if energy:
        res[EF] = yp[EF] - Pf
        acc = 0.0
        for i in range(m):
            for j in range(m):
                acc += y[iv[i]] * Kr[i, j] * y[iv[j]]
        res[EV] = yp[EV] - dc2 * acc


@nb.njit(cache=True)
def modal_observe(t, y, pstar, params, lam, Mr, Kr, iu, iv, ith, iq, energy, out, drive_t, drive_w):
    """The observation row of one state of the modal beam."""
    h = params[0].h
    omega = wheel_speed(t, y[OMEGA], params, drive_t, drive_w)
    s = h * omega - y[iv[0]]
    F, dF, Pf, dP, r, dr, p = friction_state(s, y[ith[0]], y[iq[0]], y[XI], pstar, params, lam)
    kin = strain = 0.0
    for i in range(iu.size):
        for j in range(iu.size):
            kin += y[iv[i]] * Mr[i, j] * y[iv[j]]
            strain += y[iu[i]] * Kr[i, j] * y[iu[j]]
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


class ModalSystem(ModeRates, AttemptCounter):
    """The modal beam with the regularised sign, wired to scikit-sundae's IDA (band Newton
    matrix by difference quotients: the beam's block and the tip's couplings)."""

    def __init__(self, scene, energy: bool = True, modes: int | None = None, heat=None) -> None:
        from brake_mol.analysis.model_choice import heat_mesh, modal_modes
        from brake_mol.fem.craig_bampton import craig_bampton

        self.scene, self.energy = scene, energy
        self.k = modal_modes(scene) if modes is None else int(modes)
        self.Mr, self.Kr, self.T = craig_bampton(self.k)
        self.heat = heat_mesh(scene) if heat is None else heat
        self.params = kernel_parameters(scene)
        cm, ck, cw = self.heat.clamp_coefficients
        self.params["clamp_mass"], self.params["clamp_stiffness"], self.params["clamp_weight"] = (
            cm,
            ck,
            cw,
        )
        self.device, self.device_varies = device_points(scene), device_varies(scene)
        self.drive_t, self.drive_w = drive_points(scene)
        self.prescribed = bool(self.params[0]["drive"] != DRIVE_FREE)
        self.lam = friction_parameters(scene)
        head = 4 if energy else 2
        m, nt = self.Mr.shape[0], self.heat.ndof
        self.iu = np.arange(head, head + m, dtype=np.int64)
        self.iv = np.arange(head + m, head + 2 * m, dtype=np.int64)
        self.ith = head + 2 * m + 2 * np.arange(nt, dtype=np.int64)
        self.iq = self.ith + 1
        self.size = head + 2 * m + 2 * nt
        self.Mt, self.Kt = self.heat.mass_band, self.heat.stiffness_band
        self.wint = self.heat.integral_weights
        self.residual_kernel = kernel_for(modal_residual, scene)
        self.observe_kernel = kernel_for(modal_observe, scene)
        self.args = (self.lam, self.Mr, self.Kr, self.Mt, self.Kt, self.wint, self.iu, self.iv,
                     self.ith, self.iq, energy, self.drive_t, self.drive_w)  # fmt: skip
        self.n_res = self.n_jac = 0
        self.bandwidth = 2 * m + 6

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

    def drive_rate(self, t: float) -> float:
        return drive_rate(t, self.drive_t, self.drive_w) if self.prescribed else 0.0

    def tip_load(self, y: np.ndarray, yp: np.ndarray) -> float:
        """(M_r v' + c²K_r(u + d v))_0: the force on the tip dof the beam's own terms ask for."""
        s = self.scene
        w = s.c2 * y[self.iu] + s.d * s.c2 * y[self.iv]
        return float(self.Mr[0] @ yp[self.iv] + self.Kr[0] @ w)

    def scales(self) -> np.ndarray:
        r = reference_scales(self.scene)
        sc = np.empty(self.size)
        sc[OMEGA] = np.inf if self.prescribed else r["omega"]
        sc[XI] = r["xi"]
        sc[self.iu] = r["u"]
        sc[self.iv] = r["v"]
        sc[self.ith] = r["theta"]
        sc[self.iq] = r["theta"]
        if self.energy:
            sc[[EF, EV]] = np.inf
        return sc

    def atol_vector(self, rtol: float, atol: float | None) -> np.ndarray:
        return atol_vector(self.scales(), rtol, atol)

    def event_function(self):
        stop, prescribed = self.scene.stop_omega, self.prescribed

        def events(t, y, yp, out):
            out[0] = 1.0 if prescribed else y[OMEGA] - stop

        events.terminal, events.direction = [True], [-1]
        return events

    # ---------------------------------------------------------------- SUNDIALS
    def make_solver(
        self, *, rtol, atol, linsolver="auto", max_step=0.0, first_step=0.0, max_order=5,
        max_steps=2_000_000,
    ):  # fmt: skip
        rtol = solver_rtol(rtol)
        events = self.event_function()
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

        self.linsolver = "band (difference quotients)"
        b = self.bandwidth
        return IDA(
            resfn,
            rtol=rtol,
            atol=self.atol_vector(rtol, atol),
            eventsfn=events,
            num_events=len(events.terminal),
            max_num_steps=int(max_steps),
            max_step=max_step,
            first_step=first_step,
            max_order=max_order,
            algebraic_idx=list(map(int, self.iq)),
            linsolver="band",
            lband=b,
            uband=b,
        )

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        s = self.scene
        y = np.zeros(self.size)
        y[OMEGA] = 0.0 if self.prescribed else s.omega0
        y[XI] = s.xi0
        self.device_at(0.0)
        y[self.iq] = self.params[0]["clamp_weight"] * self.params[0]["theta_dev"]
        return y, self.consistent_yp(0.0, y)

    def tip_shape(self) -> tuple[np.ndarray, float]:
        """(φ, φᵀM_rφ): the reduced tip dof alone, e_0, whose shape is the constraint mode Ψ
        (the static shape under a tip load), and its mass: the shape the beam's velocities
        jump in when the tip is set onto the wheel
        (:meth:`~brake_mol.solvers.switching.FrictionModes.project_stick`)."""
        return np.eye(1, self.Mr.shape[0])[0], float(self.Mr[0, 0])

    @property
    def _n(self) -> int:
        return self.size

    def _beam_solve(self, rhs: np.ndarray, stuck: bool) -> np.ndarray:
        """M_r⁻¹ rhs (dense: 1 + k unknowns); J/h² on the tip dof if ``stuck``."""
        Mr = np.array(self.Mr)
        if stuck:
            Mr[0, 0] += self.scene.J / self.scene.h**2
        return np.linalg.solve(Mr, rhs)

    def _beam_force(self, w: np.ndarray) -> np.ndarray:
        return self.Kr @ w

    def _heat_solve(self, rhs: np.ndarray) -> np.ndarray:
        if not hasattr(self, "_heat_lu"):
            import scipy.sparse.linalg as spl

            self._heat_lu = spl.splu(self.heat.mass.tocsc())
        return self._heat_lu.solve(rhs)

    def _energy_rates(self, y, yp, res) -> None:
        if self.energy:
            s = self.scene
            yp[EF] = -res[EF]
            v = y[self.iv]
            yp[EV] = s.d * s.c2 * float(v @ self.Kr @ v)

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
            t, readonly(y), self.pstar(t), self.params, self.lam, self.Mr, self.Kr, self.iu,
            self.iv, self.ith, self.iq, self.energy, out, self.drive_t, self.drive_w,
        )  # fmt: skip
        return out

    def compact(self, y):
        return np.array(y)

    def fields(self, t, y):
        """(u, θ) at the scene's beam nodes: the reduced dofs through T on the reference
        mesh, interpolated (its nodal values, the clamp's 0), and the graded mesh's θ."""
        n = self.scene.n_elements
        x = np.arange(n + 1) / n
        dofs = self.T @ y[self.iu]
        w = np.append(dofs[0::2], 0.0)  # the reference mesh's nodal displacements
        xr = np.linspace(0.0, 1.0, w.size)
        th_nodes = self.heat.temperature(y[self.ith], float(self.scene.theta_dev_at(t)))
        return np.interp(x, xr, w), np.interp(x, np.asarray(self.heat.nodes), th_nodes)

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
            "beam_modes": self.k,
            "heat_elements": self.heat.n_elements,
        }


class ModalSwitchingSystem(FrictionModes, ModalSystem):
    """The modal beam with the exact inclusion's friction modes."""

    def __init__(self, scene, energy: bool = True, modes: int | None = None, heat=None) -> None:
        ModalSystem.__init__(self, scene, energy=energy, modes=modes, heat=heat)
        self._init_modes(scene)


def modal_system(scene, energy: bool = True, friction: str = "regularised"):
    """The modal system of a friction treatment: the exact inclusion's modes with
    ``"switching"``, the regularised sign otherwise (the registry's factory)."""
    cls = ModalSwitchingSystem if friction == "switching" else ModalSystem
    return cls(scene, energy=energy)
