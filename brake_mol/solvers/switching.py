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
from typing import Any

import numpy as np

from ..contact import KIND_FIXED_SIGN
from ..errors import SolverError
from ..physics import contact_pressure, hardness, mu_law_value
from ..solution import OBSERVATIONS, Solution

OBS = {name: i for i, name in enumerate(OBSERVATIONS)}
from .ida import IDASystem
from .layout import OMEGA, XI

STICK = "stick"


class SwitchingSystem(IDASystem):
    """The residual system with a friction mode: ('slip', ±1) or ('stick', 0)."""

    def __init__(self, scene, energy: bool = True) -> None:
        super().__init__(scene, energy=energy)
        self.slip_band = self.force_band = 0.0
        self.widenings = 0
        self.params["kind"] = KIND_FIXED_SIGN
        self.set_mode("slip", 1.0)

    def set_mode(self, mode: str, sign: float) -> None:
        self.mode, self.sign = mode, sign
        self.armed = False
        self.params["stick"] = mode == STICK
        self.params["sign"] = float(sign) if mode != STICK else 1.0

    def friction_bound(self, t: float, y: np.ndarray) -> float:
        """μ(0, θ_0) H(p): the largest friction force the contact can hold while stuck."""
        s = self.scene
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
        """The state with s = 0 exactly, for entering a stick phase: ω = v_0/h for a free
        wheel, v_0 = h ω_p(t) for a prescribed one."""
        y = np.array(y)
        if self.prescribed:
            y[self.iv[0]] = self.scene.h * self.omega(t, y)
        else:
            y[OMEGA] = y[self.iv[0]] / self.scene.h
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
        force = max(s.lambda1 * float(np.max(s.p_star_at(np.linspace(0.0, s.t_end, 17)))),
                    1e-300)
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

    def event_function(self):
        """Roots: ω = stop_omega, and the end of the current phase (s = 0 in slip,
        |σ| = μ(0, θ_0)H(p) in stick), each positive inside the phase, offset by the
        hysteresis band until armed (:meth:`set_bands`)."""
        stop = self.scene.stop_omega
        system = self
        prescribed = self.prescribed

        def events(t, y, yp, out):
            out[0] = 1.0 if prescribed else y[OMEGA] - stop
            g = system.phase_gap(t, y, yp)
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


def run_phases(system, solver, t_end: float, y: np.ndarray, *, t_eval=None,
               fields: bool = True, n_field_times: int = 501, max_switches: int = 1_000_000,
               zeno_window: float = 1e-9, zeno_count: int = 50, report=None) -> dict:
    """Integrate a mode-switching system phase by phase with one IDA solver.

    ``system`` provides ``set_mode(mode, sign)``, ``mode``, ``sign``, ``consistent_yp(t, y)``,
    ``stick_force(t, y, yp)``, ``friction_bound(t, y)`` (the static bound), ``force(t, y, yp)``,
    ``project_stick(t, y)``, ``slip_rate(t, y)``, ``stopped(y)``, ``observe(t, y)``, ``fields(y)``
    and ``last_t``; ``solver`` is an IDA whose second root function ends the current phase.
    The first phase is slip in the direction of the initial slip rate (or decided by the
    inclusion when that is zero). ``report`` (a :class:`~brake_mol.progress.Progress`) is
    updated after every step or output; a KeyboardInterrupt ends the run where it is
    (``interrupted`` in the result).
    """
    t = 0.0
    s0 = system.slip_rate(0.0, y)
    if s0 != 0.0:
        system.set_mode("slip", 1.0 if s0 > 0 else -1.0)
    else:
        mode, sign, y = _next_mode(system, 0.0, y, None)
        system.set_mode(mode, sign)
    yp = system.consistent_yp(0.0, y)
    solver.init_step(0.0, y, yp)
    outputs = None if t_eval is None else [float(x) for x in np.asarray(t_eval) if x > 0]
    grid = np.linspace(0.0, t_end, n_field_times)
    obs, sigma = [system.observe(0.0, y)], [system.force(0.0, y, yp)]
    kept = [(0.0, np.array(y))] if fields else []
    modes: list[tuple[float, float, str]] = []
    phase_start, nxt = 0.0, 1
    switches, zeno, t_last_switch, restart_time = 0, 0, -math.inf, 0.0
    stop_time = None
    k_out = 0
    interrupted = False
    try:
        while True:
            if outputs is not None:
                if k_out >= len(outputs):
                    break
                res = solver.step(outputs[k_out], method="normal")
            else:
                res = solver.step(t_end, method="onestep", tstop=t_end)
            if not res.success:
                why = ("more than max_steps steps; raise max_steps or loosen rtol"
                       if res.status == -1 else
                       f"flag {res.status}: {res.message} Hint: loosen rtol")
                raise SolverError(
                    f"switching IDA failed at t = {system.last_t:.9g} in {_label(system)} "
                    f"(omega = {obs[-1][1]:.6g}): {why}", t=system.last_t,
                    omega=float(obs[-1][1]))
            t = float(res.t)
            y, yp = res.y, res.yp
            event = res.status == 2
            if event or outputs is None or t >= outputs[k_out]:
                obs.append(system.observe(t, y))
                sigma.append(system.force(t, y, yp))
                if report is not None:
                    report.update(t, float(obs[-1][1]), getattr(system, "attempts", len(obs)))
                if fields and (event or t >= t_end or outputs is not None or
                               (nxt < grid.size and t >= grid[nxt])):
                    kept.append((t, np.array(y)))
                    while nxt < grid.size and t >= grid[nxt]:
                        nxt += 1
            if outputs is not None and not event and t >= outputs[k_out]:
                k_out += 1
            if event and system.stopped(y):
                stop_time = t
                break
            if event:
                t0 = time.perf_counter()
                modes.append((phase_start, t, _label(system)))
                phase_start = t
                mode, sign, y = _next_mode(system, t, y, yp)
                system.set_mode(mode, sign)
                yp = system.consistent_yp(t, y)
                solver.init_step(t, y, yp)
                switches += 1
                zeno = zeno + 1 if t - t_last_switch < zeno_window * (1.0 + t) else 0
                t_last_switch = t
                restart_time += time.perf_counter() - t0
                if zeno >= zeno_count and getattr(system, "widen_bands", lambda: False)():
                    zeno = 0
                if zeno >= zeno_count:
                    raise SolverError(
                        f"switching: {zeno} stick/slip switches within {zeno_window:g} s each by "
                        f"t = {t:.9g} in {_label(system)} (omega = {obs[-1][1]:.6g}), and they went on "
                        "after the hysteresis bands of the phase ends were widened 10^4 times: a "
                        "real accumulation of switches (Zeno), not rounding; the regularised "
                        "method (friction='regularised') passes it", t=t, omega=float(obs[-1][1]))
                if switches > max_switches:
                    raise SolverError(f"switching: more than max_switches = {max_switches} "
                                      f"by t = {t:.6g}", t=t, omega=float(obs[-1][1]))
                continue
            if t >= t_end:
                break
    except KeyboardInterrupt:
        interrupted, stop_time, t = True, None, float(obs[-1][0])
    modes.append((phase_start, t, _label(system)))
    return {"obs": np.array(obs), "sigma": np.array(sigma), "kept": kept, "modes": modes,
            "stop_time": stop_time, "switches": switches, "restart_time": restart_time,
            "interrupted": interrupted}


def simulate_switching(scene, *, rtol: float = 1e-6, atol: float | None = None, t_eval=None,
                       fields: bool = True, energy: bool = True, max_steps: int = 2_000_000,
                       max_switches: int = 1_000_000, zeno_window: float = 1e-9,
                       zeno_count: int = 50, max_step: float = 0.0, max_order: int = 5,
                       n_field_times: int = 501, progress=None) -> Solution:
    """Integrate ``scene`` with the exact stick–slip inclusion (``friction="switching"``).

    Parameters are those of :func:`.adaptive.simulate_adaptive`, plus ``max_switches`` and a
    Zeno guard: ``zeno_count`` switches each within ``zeno_window`` (relative to 1 + t) of
    the previous one raise :class:`SolverError`.

    Returns
    -------
    Solution
        With ``friction_modes`` (list of (start, end, mode), mode ``"slip+"``, ``"slip-"`` or
        ``"stick"``), ``stick_force`` (the friction force on the beam, σ(t), on ``t``) and
        ``stats["switches"]``, ``stats["restart_time"]``.
    """
    from .options import check_all

    v = check_all(scene, rtol=rtol, atol=atol, t_eval=t_eval, fields=fields, energy=energy,
                  max_steps=max_steps, max_switches=max_switches, zeno_window=zeno_window,
                  zeno_count=zeno_count, max_step=max_step, max_order=max_order,
                  n_field_times=n_field_times, progress=progress)
    rtol, atol, t_eval = v["rtol"], v["atol"], v["t_eval"]
    wall0 = time.perf_counter()
    system = SwitchingSystem(scene, energy=energy)
    solver = system.make_solver(rtol=rtol, atol=atol, linsolver="band", max_step=max_step,
                                max_order=max_order, max_steps=max_steps)
    system.set_bands(rtol, system.atol_vector(rtol, atol))
    setup = time.perf_counter() - wall0
    y, _ = system.initial_state()
    from ..progress import make_progress

    report = make_progress(progress, scene.t_end)
    try:
        r = run_phases(system, solver, scene.t_end, y, t_eval=t_eval, fields=fields,
                       n_field_times=n_field_times, max_switches=max_switches,
                       zeno_window=zeno_window, zeno_count=zeno_count, report=report)
    finally:
        if report is not None:
            report.close()
    integrate = time.perf_counter() - wall0 - setup
    O, sig, kept = r["obs"], r["sigma"], r["kept"]
    stats: dict[str, Any] = system.stats(solver)
    stats.update(switches=r["switches"], restart_time=r["restart_time"], setup_time=setup,
                 band_widenings=system.widenings,
                 solver_time=integrate, wall_time=time.perf_counter() - wall0,
                 stick_phases=sum(1 for m in r["modes"] if m[2] == STICK))
    O = np.array(O)
    O[:, OBS["frictional_power"]] = np.where(sig[:, 1] > 0, 0.0, O[:, OBS["frictional_power"]])
    O[:, OBS["friction_force"]] = sig[:, 0]  # μH sgn s in slip, the stick force σ in stick
    return Solution.from_observations(
        scene, "ida", O, energy=energy,
        fields=(np.array([tt for tt, _ in kept]),
                np.array([system.fields(v)[0] for _, v in kept]),
                np.array([system.fields(v)[1] for _, v in kept])) if fields else None,
        stop_time=r["stop_time"], stats=stats, interrupted=r["interrupted"],
        options={"rtol": float(rtol), "friction": "switching"}, friction_modes=r["modes"])


def _label(system) -> str:
    return STICK if system.mode == STICK else ("slip+" if system.sign > 0 else "slip-")


def _next_mode(system, t, y, yp):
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
    sig = system.stick_force(t, y, system.consistent_yp(t, y))
    bound = system.friction_bound(t, y)
    if abs(sig) <= bound:
        return STICK, 0.0, y
    g = 1.0 if sig > 0 else -1.0
    system.set_mode("slip", g)
    leaves = g * system.slip_acceleration(t, y) > 0.0
    system.set_mode(*old)
    return ("slip", g, y) if leaves else (STICK, 0.0, y)
