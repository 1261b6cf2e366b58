"""A Solution's summary: the few lines a person reads after a run."""

from __future__ import annotations

from typing import Any

import numpy as np


def summary_text(self, stop_time_error: float | None = None) -> str:
    """The summary of the Solution ``self``: status, method, T* (with the digits its error
    allows: ``stop_time_error`` when given, else four), the tip, wear, energy check,
    statistics and the wheel — in SI for a physical scene (its scaled values on a line of
    their own)."""
    from brake_mol.solution.digits import UNCHECKED_DIGITS, format_stop_time
    from brake_mol.solution.units import units_of

    s = self.scene
    u = units_of(s)
    si = u.si
    ts = float(u.convert("time", 1.0)) if si else 1.0
    unit = " s" if si else ""
    if self.stop_time is None:
        T = (
            f"not reached (run {self.status})"
            if self.status in ("interrupted", "failed")
            else f"not stopped by t_end = {u.text('time', s.t_end, 'g')}"
        )
    elif stop_time_error is not None:
        T = (
            f"{format_stop_time(self.stop_time * ts, stop_time_error * ts)}{unit}   (the "
            "tolerance's and the friction smoothing's parts of its error; "
            "bm.stopping_time_estimate or stop-time --error-bar add the mesh's and the beam "
            "model's)"
        )
    else:
        T = (
            f"{format_stop_time(self.stop_time * ts)}{unit}   ({UNCHECKED_DIGITS} digits: its "
            "error is not estimated here; bm.stopping_time_estimate or stop-time --error-bar)"
        )
    if s.omega_prescribed is not None and self.status not in ("interrupted", "failed"):
        T = "none: the wheel is driven at a prescribed speed (omega_prescribed)"
    model = getattr(self, "model", "full")
    wear = self.wear[-1] - s.xi0
    wear_text = (
        "0 (wear off: k_wear = 0)" if s.k_wear == 0 else u.text("length", max(wear, 0.0) + s.xi0)
    )
    lines = [
        f"status        {self.status}: {self.message}",
        f"method        {self.method} ({self.settings()})",
        f"beam model    {model}"
        + (f": {self.model_reason}" if getattr(self, "model_reason", "") else ""),
        f"elements      {s.n_elements}"
        + (
            f" (the quasi-static beam: its heat on {self.stats.get('heat_elements', '?')} "
            "elements graded to the tip)"
            if model == "quasi-static"
            else ""
        ),
        f"stop time T*  {T}",
        f"t reached     {u.text('time', self.t[-1])}   omega = "
        f"{u.text('angular_speed', self.omega[-1])}",
        f"tip u(0,t)    min {u.text('length', self.tip_displacement.min())}  max "
        f"{u.text('length', self.tip_displacement.max())}",
        f"tip theta     max {u.text('temperature', self.tip_temperature.max())}",
        f"wear xi       {wear_text}",
        f"drive         torque h*F max {np.max(np.abs(self.drive_torque)):.6g}, work "
        f"{self.energy['drive_work'][-1]:.6g}"
        if "drive_work" in self.energy
        else "",
        f"energy check  relative mismatch {self.relative_energy_mismatch():.3g}"
        + (
            "  (ABOVE the threshold: see the status line)"
            if any("energy balance" in w for w in self.warnings)
            else ""
        )
        if self.energy
        else "",
        "stats         " + ", ".join(f"{k}={_fmt(v)}" for k, v in self.stats.items()),
    ]
    lines += [f"plausibility  {w}" for w in self.warnings if "energy balance" not in w]
    W = self.wheel
    if W is not None:
        lines += [
            f"wheel         {W.model}"
            + (
                f" ({W.stats['coupling']} coupling, mesh "
                f"{W.stats['mesh']}, {W.stats['unknowns']} unknowns)"
                if W.model == "field"
                else ""
            ),
            f"wheel theta   under the patch at the end "
            f"{u.text('wheel_temperature', W.contact_temperature[-1])}, peak "
            f"{u.text('wheel_temperature', W.max_temperature.max())} at t = "
            f"{u.text('time', W.t[np.argmax(W.max_temperature)], '.4g')}",
            f"wheel heat    stored {W.heat[-1]:.6g}, entered {W.heat_in[-1]:.6g}, "
            f"lost {W.heat_lost[-1]:.6g}" + (" (scaled)" if si else ""),
        ]
    if s.physical is not None:
        lines += _si_lines(self)
    return "\n".join(l for l in lines if l)


def _si_lines(sol) -> list[str]:
    """The physical scene's run in SI (brake_mol.solution.units), below the scaled lines."""
    from brake_mol.solution.units import units_of

    u = units_of(sol.scene)
    T0 = sol.scene.physical.temperature

    def si(q, v):
        return float(u.convert(q, v))

    wear = max(si("length", sol.wear[-1]), 0.0)  # rounding never shortens a beam backwards
    stop = "not stopped" if sol.stop_time is None else f"{sol.stop_time:.6g}"
    out = [
        f"scaled        T* {stop}, t reached {sol.t[-1]:.6g}, omega {sol.omega[-1]:.6g} (the "
        f"model's variables; t_s = {u.scales.time:.4g} s)",
        "in SI         the brake's numbers",
        f"  tip         u(0,t) max {1e6 * si('length', np.max(np.abs(sol.tip_displacement))):.4g} µm, "
        f"temperature max {si('temperature', sol.tip_temperature.max()):.6g} K "
        f"(rise {si('temperature', sol.tip_temperature.max()) - T0:.4g} K)",
        f"  wear        {'0 (wear off)' if sol.scene.k_wear == 0 else f'{1e6 * wear:.4g} µm'}; "
        f"friction force max {np.max(np.abs(u.convert('force', sol.friction_force))):.4g} N",
    ]
    if sol.energy:
        out.append(
            f"  heat        frictional work {si('energy', sol.energy['friction_work'][-1]):.5g} J"
        )
    if sol.wheel is not None:
        W = sol.wheel
        out.append(
            f"  wheel       peak {si('wheel_temperature', W.max_temperature.max()):.6g} K "
            f"(rise {si('wheel_temperature', W.max_temperature.max()) - T0:.4g} K)"
        )
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)
