"""Exact stick–slip: the friction inclusion (2.20)–(2.22) by event-driven mode switching.

No regularisation: the run is a sequence of phases, each an index-1 DAE solved by IDA.

* slip (sign g = ±1): the equations of :mod:`.residual` with sgn(s) ≡ g and |s| = g s; the
  phase ends at the root s = 0.
* stick (s ≡ 0): the tip moves with the wheel surface. ω = v_0/h becomes an algebraic unknown
  and the wheel's inertia J/h² joins the tip dof; no frictional power, heating or wear. The
  friction force on the beam is recovered as σ = −(J/h²) v_0'; the phase ends at the root
  |σ| = μ(0, θ_0) H(p). With a prescribed speed ω_p(t) (pin-on-disc) the tip is held at
  v_0 = h ω_p(t) and σ = (M_b v' + K_b w)_0 is the force that takes.

At each switch the inclusion decides: from slip at s = 0, stick if the force needed to stay
stuck satisfies |σ| ≤ μ(0, θ_0)H(p), else slip on in the direction of σ; from stick at
|σ| = μH, slip in the direction of σ. IDA is re-initialised with y' consistent for the new
mode. Switches piling up in a vanishing time (chattering / Zeno) raise an error instead of
hanging.
"""

from __future__ import annotations

import math
import time

import numba as nb
import numpy as np

from brake_mol.errors import FAILURE_CODES, SolverError
from brake_mol.physics.contact import KIND_FIXED_SIGN
from brake_mol.physics.friction import contact_pressure, hardness, mu_law_value, paper_friction
from brake_mol.solution.schema import COLUMNS, Col
from brake_mol.solvers.ida import IDASystem
from brake_mol.solvers.layout import OMEGA, XI

STICK = "stick"


@nb.njit(cache=True)
def stick_bound(pstar, theta_tip, q0, xi, alpha, delta_w, delta_star, lam1, lam2, lam3):
    """μ(0, θ_0) H(p) of the paper's law (4.8) with the pressure (2.6): the largest friction
    force the contact holds while stuck (:meth:`SwitchingSystem.friction_bound`, one call)."""
    p = contact_pressure(pstar, alpha, q0, delta_w, xi)
    return paper_friction(0.0, theta_tip, lam1, lam2, lam3) * hardness(p, delta_star)


class FrictionModes:
    """The friction modes of the exact inclusion, ('slip', ±1) or ('stick', 0), on any
    residual system that has the full model's names for the contact: ``params`` (the
    kernels' record), ``scene``, ``pstar``, ``omega``, ``drive_rate``, ``prescribed``, the
    state indices ``iv`` (beam velocities, the tip's first), ``ith`` (beam temperatures,
    the tip's first) and ``iq`` (∫θ at ``iq[0]``), ``tip_load`` and ``consistent_yp``
    (the full beam, :class:`SwitchingSystem`; the reduced beam,
    :class:`~brake_mol.solvers.modal.ModalSwitchingSystem`)."""

    def _init_modes(self, scene) -> None:
        self.slip_band = self.force_band = 0.0
        self.widenings = 0
        self.params["kind"] = KIND_FIXED_SIGN
        self.set_mode("slip", 1.0)
        s = scene  # the scene's numbers of stick_bound, after its state arguments
        self._paper = (s.alpha_eff, s.delta_w_eff, s.delta_star, s.lambda1, s.lambda2, s.lambda3)

    def set_mode(self, mode: str, sign: float) -> None:
        self.mode, self.sign = mode, sign
        self.armed = False
        self.params["stick"] = mode == STICK
        self.params["sign"] = float(sign) if mode != STICK else 1.0

    def friction_bound(self, t: float, y: np.ndarray) -> float:
        """μ(0, θ_0) H(p): the largest friction force the contact can hold while stuck."""
        s = self.scene
        if s.friction_law is None:
            return stick_bound(self.pstar(t), y[self.ith[0]], y[self.iq[0]], y[XI], *self._paper)
        p = contact_pressure(self.pstar(t), s.alpha_eff, y[self.iq[0]], s.delta_w_eff, y[XI])
        return self.mu0(y[self.ith[0]]) * hardness(p, s.delta_star)

    def mu0(self, theta_tip: float) -> float:
        return mu_law_value(self.scene, 0.0, theta_tip)

    def stick_force(self, t: float, y: np.ndarray, yp: np.ndarray) -> float:
        """σ: the friction force on the beam needed to keep the tip stuck: −(J/h²) v_0' for
        a free wheel, (M_b v' + K_b w)_0 for a prescribed speed."""
        if self.prescribed:
            return self.tip_load(y, yp)
        s = self.scene
        return -s.J / s.h**2 * yp[self.iv[0]]

    def project_stick(self, t: float, y: np.ndarray) -> np.ndarray:
        """The state with s = 0 exactly, for entering a stick phase: an impact of the tip on
        the wheel that closes the slip s⁻ left at the switch.

        The beam's velocities jump in its static tip-load shape φ (:meth:`tip_shape`, φ_0 =
        1, mass m = φᵀMφ), the wheel against them with the momentum kept: an impulse
        ι = s⁻/b, b = h²/J + 1/m, moves ω by −ι h/J and the velocities by (ι/m) φ. The heavy
        wheel hardly moves, and the beam's velocity field stays smooth (a jump in the mass
        matrix's own impulse response, M⁻¹e_tip, oscillates from node to node, and the
        Kelvin–Voigt damping turns it into a stick force far above the bound: a chatter of
        switches). A prescribed wheel is infinitely heavy (b = 1/m): v_0 = h ω_p(t).

        The slip left is at the root finder's level after an armed phase end, but a
        hysteresis band (:meth:`set_bands`) after a fall-back; setting ω = v_0/h there moved
        the wheel by the band over h, a shift of the stop time of 3.5e-5 on a car pad
        (tests/test_switching.py).
        """
        y = np.array(y)
        s = self.scene
        phi, mass = self.tip_shape()
        wheel = 0.0 if self.prescribed else s.h**2 / s.J
        impulse = self.slip_rate(t, y) / (wheel + 1.0 / mass)
        y[self.iv] += impulse / mass * phi
        if self.prescribed:  # exactly on the surface (the jump leaves rounding)
            y[self.iv[0]] = s.h * self.omega(t, y)
        else:  # ω − ι h/J, which is v_0⁺/h: written so, s = 0 to the last digit
            y[OMEGA] = y[self.iv[0]] / s.h
        return y

    def slip_acceleration(self, t: float, y: np.ndarray) -> float:
        """s' = hω' − v_0' in the current mode, from the consistent y'."""
        yp = self.consistent_yp(t, y)
        rate = self.drive_rate(t) if self.prescribed else yp[OMEGA]
        return self.scene.h * rate - yp[self.iv[0]]

    def stopped(self, y: np.ndarray) -> bool:
        return not self.prescribed and y[OMEGA] <= self.scene.stop_omega * (1 + 1e-9)

    def slip_rate(self, t: float, y: np.ndarray) -> float:
        """s = hω − v_0."""
        return self.scene.h * self.omega(t, y) - y[self.iv[0]]

    def force(self, t, y, yp) -> tuple[float, float]:
        """(friction force on the beam, 1 if stuck else 0)."""
        if self.mode == STICK:
            return self.stick_force(t, y, yp), 1.0
        return self.sign * self.friction_bound_slip(t, y), 0.0

    def friction_bound_slip(self, t: float, y: np.ndarray) -> float:
        """μ(|s|, θ_0) H(p) in the current slip phase (|s| = g s)."""
        s = self.scene
        slip = abs(self.slip_rate(t, y))
        p = contact_pressure(self.pstar(t), s.alpha_eff, y[self.iq[0]], s.delta_w_eff, y[XI])
        return mu_law_value(s, slip, y[self.ith[0]]) * hardness(p, s.delta_star)

    def set_bands(self, rtol: float, atol: np.ndarray) -> None:
        """Hysteresis widths of the phase-end roots, from the tolerances.

        A phase that starts on its own switching surface (s = 0 after a stick → slip switch,
        |σ| = μH after slip → stick) starts with its root function at zero, and the corrector's
        noise (≈ atol) can push it back across at once: the phase would end where it began and
        the same switch repeat (the "Zeno" bursts of a naive event loop). A new phase's root
        is therefore offset by a band, ``g + band``, until ``g`` has grown past twice the band
        ("armed"); from then on the root is the exact surface ``g = 0``. A phase that falls
        back before it is armed ends at ``g = −band``, and the state is projected back onto
        the surface (s = 0) before the inclusion decides again. The bands are ten times the
        tolerance of s (h·atol_ω + atol_v0; atol_v0 for a prescribed ω) and of the friction force (rtol · λ1 max p*).
        """
        s = self.scene
        force = max(s.lambda1 * float(np.max(s.p_star_at(np.linspace(0.0, s.t_end, 17)))), 1e-300)
        omega_tol = 0.0 if self.prescribed else atol[OMEGA]  # a prescribed ω is exact
        self.slip_band = 10.0 * (s.h * omega_tol + atol[self.iv[0]])
        self.force_band = 10.0 * rtol * force
        self.armed = False

    def widen_bands(self) -> bool:
        """Ten times wider hysteresis after a burst of switches; False once 10⁴ times the
        initial width would not resolve it (a real pathology, not rounding)."""
        if self.widenings >= 4:
            return False
        self.widenings += 1
        self.slip_band *= 10.0
        self.force_band *= 10.0
        return True

    def phase_gap(self, t: float, y: np.ndarray, yp: np.ndarray) -> float:
        """The current phase's distance from its end, positive inside it: g·s in slip,
        μ(0, θ_0)H(p) − |σ| in stick."""
        if self.mode == STICK:
            return self.friction_bound(t, y) - abs(self.stick_force(t, y, yp))
        return self.sign * self.slip_rate(t, y)

    def _gap_function(self):
        """:meth:`phase_gap`, with the scene's numbers bound once where the case allows
        (a free wheel, the paper's law (4.8), this class's own methods): the root function
        runs at every step, and the method chain cost more than the residual. The same
        operations in the same order, so the same numbers."""
        s = self.scene
        own = all(
            getattr(type(self), m) is getattr(SwitchingSystem, m)
            for m in ("phase_gap", "friction_bound", "stick_force", "slip_rate", "mu0",
                      "omega", "pstar")
        )  # fmt: skip
        if not own or self.prescribed or s.friction_law is not None:
            return self.phase_gap
        system = self
        h, iv0, iq0, ith0 = s.h, int(self.iv[0]), int(self.iq[0]), int(self.ith[0])
        consts = self._paper
        inertia = -s.J / s.h**2  # σ = −(J/h²) v_0'
        const = isinstance(s.p_star, float)
        p0, pstar = (s.p_star if const else 0.0), self.pstar

        def gap(t, y, yp):
            if system.mode == STICK:
                p = p0 if const else pstar(t)
                bound = stick_bound(p, y[ith0], y[iq0], y[XI], *consts)
                return bound - abs(inertia * yp[iv0])
            return system.sign * (h * y[OMEGA] - y[iv0])

        return gap

    def event_function(self):
        """Roots: ω = stop_omega, and the end of the current phase (s = 0 in slip,
        |σ| = μ(0, θ_0)H(p) in stick), each positive inside the phase, offset by the
        hysteresis band until armed (:meth:`set_bands`)."""
        stop = self.scene.stop_omega
        system = self
        prescribed = self.prescribed
        gap = self._gap_function()

        def events(t, y, yp, out):
            out[0] = 1.0 if prescribed else y[OMEGA] - stop
            g = gap(t, y, yp)
            band = system.force_band if system.mode == STICK else system.slip_band
            if not system.armed:
                if g > 2.0 * band:
                    system.armed = True
                else:
                    g += band
            out[1] = g

        events.terminal = [True, True]
        events.direction = [-1, -1]
        return events


class SwitchingSystem(FrictionModes, IDASystem):
    """The full model's residual system with a friction mode: ('slip', ±1) or ('stick', 0)."""

    def __init__(self, scene, energy: bool = True) -> None:
        IDASystem.__init__(self, scene, energy=energy)
        self._init_modes(scene)


class StickSlip:
    """The event handler of the exact inclusion for the one driver
    (:func:`brake_mol.solvers.driver.integrate`): the second root ends a friction phase, the
    inclusion decides the next mode (:func:`_next_mode`), the solver is re-initialised with a
    y' consistent for it and the run goes on; the first root (ω = stop_omega) ends it.

    ``modes`` is the system that knows the friction modes (``set_mode``, ``mode``, ``sign``,
    ``stick_force``, ``friction_bound``, ``force``, ``project_stick``, ``slip_rate``,
    ``stopped``: a :class:`SwitchingSystem`, or the mechanics of a monolithic wheel
    coupling); ``system`` is what the solver integrates (``consistent_yp``, ``restart``;
    the same object without a wheel in the state). The first phase is slip in the direction
    of the initial slip rate (or decided by the inclusion when that is zero). Switches piling
    up in a vanishing time raise :class:`SolverError` after the hysteresis bands were widened
    (:meth:`SwitchingSystem.widen_bands`).
    """

    def __init__(
        self,
        modes,
        *,
        max_switches: int = 1_000_000,
        zeno_window: float = 1e-9,
        zeno_count: int = 50,
    ) -> None:
        self.modes = modes
        self.max_switches, self.zeno_window, self.zeno_count = max_switches, zeno_window, zeno_count
        self.phases: list[tuple[float, float, str]] = []
        self.phase_start = 0.0
        self.switches = self.zeno = 0
        self.t_last_switch, self.restart_time = -math.inf, 0.0
        self.t = 0.0
        self._closed = False

    @classmethod
    def for_run(cls, system, spec) -> StickSlip:
        """The handler of a run: the modes are the system's (or its mechanics', with the
        wheel in the state), the hysteresis bands from the run's tolerances."""
        modes = getattr(system, "mechanics", system)
        o = spec.solver
        modes.set_bands(o["rtol"], modes.atol_vector(o["rtol"], o["atol"]))
        return cls(
            modes,
            max_switches=o["max_switches"],
            zeno_window=o["zeno_window"],
            zeno_count=o["zeno_count"],
        )

    def start(self, system, solver):
        m = self.modes
        self.system, self.solver = system, solver
        y, _ = system.initial_state()
        s0 = m.slip_rate(0.0, y)
        if s0 != 0.0:
            m.set_mode("slip", 1.0 if s0 > 0 else -1.0)
        else:
            mode, sign, y = _next_mode(m, 0.0, y, None, system)
            m.set_mode(mode, sign)
        yp = system.consistent_yp(0.0, y)
        system.restart(solver, 0.0, y, yp)
        return y, yp

    def row(self, t, y, yp):
        self.t = t
        return self.modes.force(t, y, yp)

    def event(self, t, y, yp) -> bool:
        m = self.modes
        if m.stopped(y):
            return False
        t0 = time.perf_counter()
        self.phases.append((self.phase_start, t, _label(m)))
        self.phase_start = t
        mode, sign, y = _next_mode(m, t, y, yp, self.system)
        m.set_mode(mode, sign)
        yp = self.system.consistent_yp(t, y)
        self.system.restart(self.solver, t, y, yp)
        self.switches += 1
        self.zeno = self.zeno + 1 if t - self.t_last_switch < self.zeno_window * (1.0 + t) else 0
        self.t_last_switch = t
        self.restart_time += time.perf_counter() - t0
        if self.zeno >= self.zeno_count and getattr(m, "widen_bands", lambda: False)():
            self.zeno = 0
        omega = m.omega(t, y) if hasattr(m, "omega") else math.nan
        if self.zeno >= self.zeno_count:
            raise SolverError(
                f"switching: {self.zeno} stick/slip switches within {self.zeno_window:g} s each "
                f"by t = {t:.9g} in {_label(m)} (omega = {omega:.6g}), and they went on after "
                "the hysteresis bands of the phase ends were widened 10^4 times: a real "
                "accumulation of switches (Zeno), not rounding; the regularised method "
                "(friction='regularised') passes it",
                t=t,
                omega=omega,
                code=FAILURE_CODES["zeno"],
            )
        if self.switches > self.max_switches:
            raise SolverError(
                f"switching: more than max_switches = {self.max_switches} by t = {t:.6g}",
                t=t,
                omega=omega,
                code=FAILURE_CODES["max_switches"],
            )
        return True

    def close(self) -> list[tuple[float, float, str]]:
        """End the last phase where the run ended; the phases (start, end, mode)."""
        if not self._closed:
            self.phases.append((self.phase_start, self.t, _label(self.modes)))
            self._closed = True
        return self.phases

    def where(self) -> str:
        return f" in {_label(self.modes)}"

    def hint(self, scene) -> str:
        return "loosen rtol."

    def finish(self, O, extra):
        """No frictional heating in stick (the :attr:`~.schema.Column.stick_zero` columns are
        0 there), the friction force μH sgn s in slip and the stick force σ in stick; the
        phases and their counters."""
        self.close()
        sig = np.array(extra, dtype=float).reshape(-1, 2)
        O = np.array(O)
        for i, c in enumerate(COLUMNS):
            if c.stick_zero:
                O[:, i] = np.where(sig[:, 1] > 0, 0.0, O[:, i])
        O[:, Col.FRICTION_FORCE] = sig[:, 0]
        stats = {
            "switches": self.switches,
            "restart_time": self.restart_time,
            "band_widenings": getattr(self.modes, "widenings", 0),
            "stick_phases": sum(1 for m in self.phases if m[2] == STICK),
        }
        return O, {"friction_modes": list(self.phases)}, stats


def _label(system) -> str:
    return STICK if system.mode == STICK else ("slip+" if system.sign > 0 else "slip-")


def _next_mode(system, t, y, yp, whole=None):
    """Decide the mode after an event from the inclusion (2.20)–(2.22).

    From stick (|σ| reached μ(0, θ_0)H(p)): slip in the direction of σ. From slip (s reached
    0, or fell back to −band before the phase was armed): project onto s = 0, then compute
    the force σ needed to stay stuck and the bound B = μ(0, θ_0)H(p). |σ| ≤ B: stick.
    Otherwise slip in the direction g = sgn σ, whose slip acceleration is then
    g s' = b (|σ| − B) > 0 with b = h²/J + (M⁻¹)_tip > 0, so the phase leaves the surface;
    the sign of s' is checked, and a slip that would not leave it (rounding at |σ| ≈ B)
    is taken as stick, the Filippov limit of s = 0.
    """
    if system.mode == STICK and yp is not None:
        sig = system.stick_force(t, y, yp)
        return "slip", (1.0 if sig > 0 else -1.0), np.array(y)
    y = system.project_stick(t, y)
    old = (system.mode, system.sign)
    system.set_mode(STICK, 0.0)
    sig = system.stick_force(t, y, (whole or system).consistent_yp(t, y))
    bound = system.friction_bound(t, y)
    if abs(sig) <= bound:
        return STICK, 0.0, y
    g = 1.0 if sig > 0 else -1.0
    system.set_mode("slip", g)
    leaves = g * system.slip_acceleration(t, y) > 0.0
    system.set_mode(*old)
    return ("slip", g, y) if leaves else (STICK, 0.0, y)
