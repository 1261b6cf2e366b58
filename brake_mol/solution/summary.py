"""A Solution's summary: the few lines a person reads after a run."""

from __future__ import annotations

from typing import Any

import numpy as np


def summary_text(self, stop_time_error: float | None = None) -> str:
    """The summary of the Solution ``self``: status, method, T* (with the digits its error
    allows: ``stop_time_error`` when given, else four), the tip, wear, energy check,
    statistics and the wheel."""
    from brake_mol.solution.digits import UNCHECKED_DIGITS, format_stop_time

    s = self.scene
    T = (
        (
            f"not reached (run {self.status})"
            if self.status in ("interrupted", "failed")
            else "not stopped by t_end = %g" % s.t_end
        )
        if self.stop_time is None
        else (
            f"{format_stop_time(self.stop_time, stop_time_error)}   (the tolerance's part of "
            "its error; bm.stopping_time_estimate or stop-time --error-bar add the mesh's "
            "and the friction's)"
            if stop_time_error is not None
            else f"{format_stop_time(self.stop_time)}   ({UNCHECKED_DIGITS} digits: its error "
            "is not estimated here; bm.stopping_time_estimate or stop-time --error-bar)"
        )
    )
    if s.omega_prescribed is not None and self.status not in ("interrupted", "failed"):
        T = "none: the wheel is driven at a prescribed speed (omega_prescribed)"
    lines = [
        f"status        {self.status}: {self.message}",
        f"method        {self.method} ({self.settings()})",
        f"beam model    {getattr(self, 'model', 'full')}"
        + (f": {self.model_reason}" if getattr(self, "model_reason", "") else ""),
        f"elements      {s.n_elements}"
        + (
            f" (the quasi-static beam: its heat on {self.stats.get('heat_elements', '?')} "
            "elements graded to the tip)"
            if getattr(self, "model", "full") == "quasi-static"
            else ""
        ),
        f"stop time T*  {T}",
        f"t reached     {self.t[-1]:.6g}   omega = {self.omega[-1]:.6g}",
        f"tip u(0,t)    min {self.tip_displacement.min():.6g}  max {self.tip_displacement.max():.6g}",
        f"tip theta     max {self.tip_temperature.max():.6g}",
        f"wear xi       {self.wear[-1]:.6g}",
        f"drive         torque h*F max {np.max(np.abs(self.drive_torque)):.6g}, work "
        f"{self.energy['drive_work'][-1]:.6g}"
        if "drive_work" in self.energy
        else "",
        f"energy check  relative mismatch {self.relative_energy_mismatch():.3g}"
        + ("" if not self.warnings else "  (ABOVE the threshold: see the status line)")
        if self.energy
        else "",
        "stats         " + ", ".join(f"{k}={_fmt(v)}" for k, v in self.stats.items()),
    ]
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
            f"wheel theta   under the patch at the end {W.contact_temperature[-1]:.6g}, "
            f"peak {W.max_temperature.max():.6g} at t = {W.t[np.argmax(W.max_temperature)]:.4g}",
            f"wheel heat    stored {W.heat[-1]:.6g}, entered {W.heat_in[-1]:.6g}, "
            f"lost {W.heat_lost[-1]:.6g}",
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

    stop = "not stopped" if sol.stop_time is None else f"{si('time', sol.stop_time):.6g} s"
    out = [
        "in SI         (the scaled lines above times the scales of scene.physical)",
        f"  T*          {stop}; t reached {si('time', sol.t[-1]):.6g} s, "
        f"omega {si('angular_speed', sol.omega[-1]):.6g} rad/s",
        f"  tip         u(0,t) max {1e6 * si('length', np.max(np.abs(sol.tip_displacement))):.4g} µm, "
        f"temperature max {si('temperature', sol.tip_temperature.max()):.6g} K "
        f"(rise {si('temperature', sol.tip_temperature.max()) - T0:.4g} K)",
        f"  wear        {1e6 * si('length', sol.wear[-1]):.4g} µm; friction force max "
        f"{np.max(np.abs(u.convert('force', sol.friction_force))):.4g} N",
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
