"""Stability of steady sliding along the braking: the growth rates against the wheel speed.

As the wheel slows, the slip speed h ω falls and, with the paper's law (4.8), μ rises: the
tip's negative damping λ2 μ H(p) grows, and a scene that slides stably at ω0 can turn
unstable below a threshold speed (Example 2: ω ≈ 25.8 at the initial tip temperature). The
map evaluates :func:`~brake_mol.analysis.stability.stability` at each speed (the modes are
computed once) and finds where the least stable mode's growth rate changes sign (Brent's
method between the bracketing speeds). Given a :class:`~brake_mol.Solution`, it follows the
run's own ω(t), θ(0, t) and p(t): the predicted time at which sliding loses stability, to
hold against the transient.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize as so

from brake_mol.analysis.pencil import BeamPencil
from brake_mol.analysis.sliding import initial_pressure, initial_speed, sliding_point
from brake_mol.analysis.stability import FIRST_MODES, _converters
from brake_mol.errors import SceneError

__all__ = ["StabilityMap", "stability_map"]

#: the points of a default map (speeds from ω0 down to ω0/100), and at most from a Solution
DEFAULT_POINTS, MAX_POINTS = 80, 400


@dataclass(frozen=True)
class StabilityMap:
    """Growth rates of the least stable modes along a range of wheel speeds.

    Units follow the scene (1/s, Hz, rad/s, K, N for a physical scene).

    Attributes
    ----------
    omega : ndarray
        The wheel speeds, as given (or the run's, in time order).
    tip_temperature, pressure : ndarray
        The frozen tip temperature and pressure at each speed.
    t : ndarray or None
        The run's times (a map of a Solution), else None.
    growth_rates, frequencies : ndarray, shape (points, modes)
        Re s and |Im s| / 2π of the ``n_modes`` lowest modes (by |s|) at each speed.
    thresholds : list of dict
        Where the largest growth rate changes sign: ``omega``, ``t`` (a Solution's map:
        interpolated), ``becomes`` ("unstable" or "stable" as ω falls, or as t grows), and
        ``mode`` (the least stable mode's index past the crossing, from 1).
    units, n_elements
    """

    omega: np.ndarray
    tip_temperature: np.ndarray
    pressure: np.ndarray
    growth_rates: np.ndarray
    frequencies: np.ndarray
    thresholds: list = field(default_factory=list)
    t: np.ndarray | None = None
    units: str = "scaled"
    n_elements: int = 0

    @property
    def max_growth(self) -> np.ndarray:
        """The least stable mode's growth rate at each point."""
        return self.growth_rates.max(axis=1)

    @property
    def unstable(self) -> np.ndarray:
        """Whether sliding is unstable at each point."""
        return self.max_growth > 0

    def __str__(self) -> str:
        si = self.units == "SI"
        w_u, r_u = (" rad/s", " 1/s") if si else ("", "")
        lines = [
            f"stability of steady sliding at {self.omega.size} speeds from "
            f"{self.omega.max():.4g} to {self.omega.min():.4g}{w_u} ({self.n_elements} "
            f"elements): unstable at {int(self.unstable.sum())} of them"
        ]
        if not self.thresholds:
            lines.append(
                "  no change of stability in the range: "
                + ("unstable throughout" if self.unstable.all() else "stable throughout")
            )
        for th in self.thresholds:
            when = f" at t = {th['t']:.6g}{' s' if si else ''}" if th.get("t") is not None else ""
            lines.append(
                f"  becomes {th['becomes']} (mode {th['mode']}) at omega = {th['omega']:.6g}"
                f"{w_u}{when}" + (" as omega falls" if self.t is None else "")
            )
        i = int(np.argmax(self.max_growth))
        lines.append(
            f"  largest growth rate {self.max_growth[i]:.4g}{r_u} at omega = "
            f"{self.omega[i]:.4g}{w_u}"
        )
        return "\n".join(lines)

    def rows(self) -> list[dict]:
        """One dict per point: omega, tip temperature, pressure, (t), max growth, its mode's
        frequency."""
        out = []
        for i in range(self.omega.size):
            j = int(np.argmax(self.growth_rates[i]))
            row = {
                "omega": float(self.omega[i]),
                "tip_temperature": float(self.tip_temperature[i]),
                "pressure": float(self.pressure[i]),
                "max_growth_rate": float(self.growth_rates[i, j]),
                "frequency": float(self.frequencies[i, j]),
                "mode": j + 1,
            }
            if self.t is not None:
                row = {"t": float(self.t[i]), **row}
            out.append(row)
        return out


def _complex_modes(roots: np.ndarray, m: int) -> np.ndarray:
    """The ``m`` lowest roots by |s| (NaN-padded)."""
    out = np.full(m, np.nan + 0j)
    out[: min(m, roots.size)] = roots[:m]
    return out


def stability_map(
    source,
    omega=None,
    tip_temperature=None,
    pressure=None,
    *,
    n_elements: int | None = None,
    n_modes: int = 4,
) -> StabilityMap:
    """Growth rates of steady sliding along a range of wheel speeds.

    Parameters
    ----------
    source : Scene or Solution
        A scene (the speeds ``omega``, default :data:`DEFAULT_POINTS` from ω0 down to ω0/100,
        at a fixed or per-speed ``tip_temperature`` and ``pressure``, default the initial
        state), or a Solution: its own ω(t), θ(0, t) and p(t) (at most :data:`MAX_POINTS`
        of its times, evenly in t), where the wheel still slides (ω > 0).
    omega, tip_temperature, pressure : float or array, optional
        In the scene's units (rad/s, absolute K, N for a physical scene); arrays broadcast
        against ``omega``.
    n_elements : int, optional
        The mesh (default the scene's).
    n_modes : int
        The lowest modes kept in the map (by |s|).

    Returns
    -------
    StabilityMap
    """
    t = None
    if hasattr(source, "in_units") and hasattr(source, "scene"):  # a Solution
        scene = source.scene
        if omega is not None or tip_temperature is not None or pressure is not None:
            raise SceneError(
                "stability_map(solution): the run gives omega, tip temperature and pressure; "
                "pass a scene to choose them"
            )
        view = source.in_units()
        keep = np.flatnonzero(np.asarray(source.omega) > 0)
        if keep.size == 0:
            raise SceneError("stability_map: the run never slides (omega <= 0 throughout)")
        if keep.size > MAX_POINTS:
            keep = keep[np.unique(np.linspace(0, keep.size - 1, MAX_POINTS).round().astype(int))]
        t = np.asarray(view.t)[keep]
        w = np.asarray(view.omega)[keep]
        th = np.asarray(view.tip_temperature)[keep]
        p = np.asarray(view.pressure)[keep]
    else:
        scene = source
        u, _, from_scaled = _converters(scene)
        w0 = float(from_scaled("speed", initial_speed(scene)))
        w = (
            np.linspace(w0, w0 / 100.0, DEFAULT_POINTS)
            if omega is None
            else np.atleast_1d(np.asarray(omega, dtype=float))
        )
        th0 = from_scaled("T", 0.0) if tip_temperature is None else tip_temperature
        p0 = from_scaled("F", initial_pressure(scene)) if pressure is None else pressure
        try:
            w, th, p = np.broadcast_arrays(w, np.asarray(th0, float), np.asarray(p0, float))
        except ValueError:
            raise SceneError(
                "stability_map: tip_temperature and pressure must be numbers or arrays of "
                f"omega's length ({w.size})"
            ) from None
        w, th, p = (np.array(a, dtype=float).ravel() for a in (w, th, p))
    u, to_scaled, from_scaled = _converters(scene)
    n = scene.n_elements if n_elements is None else int(n_elements)
    pencil = BeamPencil(n, scene.c2, scene.d, max(FIRST_MODES, n_modes))

    def roots_at(wi, thi, pi):
        sp = sliding_point(scene, to_scaled("speed", wi), to_scaled("T", thi), to_scaled("F", pi))
        r, _ = pencil.roots(sp.tip_damping)
        return np.asarray(from_scaled("rate", _complex_modes(r, n_modes)))

    R = np.array([roots_at(*x) for x in zip(w, th, p)])
    G = np.where(np.isnan(R.real), -np.inf, R.real)
    g = G.max(axis=1)
    thresholds = []
    for i in np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:])):
        if g[i] == 0 or not (np.isfinite(g[i]) and np.isfinite(g[i + 1])):
            continue

        def between(a, i=i):  # the state between points i and i+1, at fraction a
            x = lambda v: v[i] + a * (v[i + 1] - v[i])  # noqa: E731
            return x(w), x(th), x(p)

        a = so.brentq(lambda a: np.nanmax(roots_at(*between(a)).real), 0.0, 1.0, xtol=1e-12)
        wc = between(a)[0]
        past = roots_at(*between(min(a + 1e-6, 1.0)))
        thresholds.append(
            {
                "omega": float(wc),
                "t": None if t is None else float(t[i] + a * (t[i + 1] - t[i])),
                "becomes": "unstable" if g[i + 1] > 0 else "stable",
                "mode": int(np.nanargmax(past.real)) + 1,
            }
        )
    return StabilityMap(
        omega=w,
        tip_temperature=th,
        pressure=p,
        growth_rates=np.where(np.isnan(R.real), np.nan, R.real),
        frequencies=np.abs(R.imag) / (2.0 * math.pi),
        thresholds=thresholds,
        t=t,
        units="SI" if u.si else "scaled",
        n_elements=n,
    )
