"""Is steady sliding stable? The complex eigenvalue analysis (CEA) of brake-squeal practice.

Brake engineers ask a linearised model, at a frozen disc speed, whether friction feeds a
vibration (ANSYS and Abaqus brake-squeal workflows; AbuBakar & Ouyang 2006 correlate the
complex eigenvalues with transient runs). Here: the discretised beam (2.8) linearised about
steady sliding (:mod:`brake_mol.analysis.sliding`) with the friction's slope as a dashpot at
the tip (:mod:`brake_mol.analysis.pencil`). The friction law (4.8) falls with the slip speed
(λ2 > 0): a negative damping c_neg = λ2 μ H(p) at the tip. To first order in c_neg a mode
grows at

    σ_n ≈ −ζ_n ω_n + c_neg φ_n(0)² / 2 = −d ω_n² / 2 + 2 c_neg   (unit modal mass, φ_n(0)² = 4)

so the first mode turns unstable first, when c_neg > d c² β₁⁴ / 4; every mode is unstable
when the beam is undamped (d = 0) and c_neg > 0. The paper's Examples 1 and 3 (p* = 100,
ω0 = 10: c_neg = 3.6 against 0.31) slide unstably from the start, which is why their tips
stick and slip; Example 2 (p* = 10, ω0 = 100: c_neg = 0.15) starts stable and, at the initial
tip temperature, turns unstable below ω ≈ 25.8.

The eigenvalues are those of the whole discretised beam (Newton-polished, module
:mod:`~brake_mol.analysis.pencil`); they converge as Δx⁴ with the mesh (Hermite cubics,
SPEC §8), and :attr:`StabilityResult.mesh_error` is the Richardson estimate from the same
analysis on half the elements.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from brake_mol.analysis.pencil import REAL, BeamPencil
from brake_mol.analysis.sliding import SlidingPoint, sliding_point
from brake_mol.errors import SceneError

__all__ = ["StabilityResult", "stability", "operating_point", "modal_roots_at"]

#: a growth rate within this fraction of |s| of zero is neither growth nor decay (rounding)
MARGINAL = 1e-9
#: the modes analysed at first; doubled while the highest one is unstable, up to MAX_MODES
FIRST_MODES, MAX_MODES = 8, 64
#: the order of the Richardson mesh estimate (Hermite cubic eigenvalues: Δx⁴)
MESH_ORDER = 4


@dataclass(frozen=True)
class StabilityResult:
    """The complex eigenvalues of the beam linearised about steady sliding.

    Units follow the scene: 1/s, Hz, rad/s, K, N and N s/m for a physical scene, the model's
    scaled units otherwise (``units``).

    Attributes
    ----------
    eigenvalues : ndarray of complex
        s = σ + iω_d of each mode (one of each conjugate pair; an overdamped mode's two real
        roots both), ordered by |s|: for a lightly damped mode its natural frequency.
    growth_rates : ndarray
        Re s: > 0 grows (e-folds per unit time), < 0 decays.
    angular_frequencies, frequencies : ndarray
        |Im s| and |Im s| / 2π (Hz for a physical scene).
    damping_ratios : ndarray
        ζ = −Re s / |s| (negative: the mode grows).
    unstable : ndarray of bool
        Re s > :data:`MARGINAL` |s|.
    stable : bool
        Every mode decays (none unstable or marginal).
    mesh_error : ndarray
        |s(n) − s(n/2)| / (2⁴ − 1), per eigenvalue (NaN where the coarse mesh has no match).
    omega, tip_temperature, pressure : float
        The frozen state (tip temperature absolute, in K, for a physical scene).
    negative_damping : float
        c_neg = −dF/ds at the tip (> 0: friction feeds the vibration).
    sliding : SlidingPoint
        The operating point in scaled units (μ, ∂μ/∂|s|, H(p), F₀).
    n_elements, units, note
        The mesh, "SI" or "scaled", and what was left out (modes not computed).
    """

    eigenvalues: np.ndarray
    mesh_error: np.ndarray
    omega: float
    tip_temperature: float
    pressure: float
    negative_damping: float
    sliding: SlidingPoint
    n_elements: int
    units: str = "scaled"
    note: str = ""
    polished: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))

    @property
    def growth_rates(self) -> np.ndarray:
        return self.eigenvalues.real

    @property
    def angular_frequencies(self) -> np.ndarray:
        return np.abs(self.eigenvalues.imag)

    @property
    def frequencies(self) -> np.ndarray:
        return self.angular_frequencies / (2.0 * math.pi)

    @property
    def damping_ratios(self) -> np.ndarray:
        return -self.eigenvalues.real / np.abs(self.eigenvalues)

    @property
    def unstable(self) -> np.ndarray:
        return self.eigenvalues.real > MARGINAL * np.abs(self.eigenvalues)

    @property
    def marginal(self) -> np.ndarray:
        return np.abs(self.eigenvalues.real) <= MARGINAL * np.abs(self.eigenvalues)

    @property
    def stable(self) -> bool:
        return not (self.unstable.any() or self.marginal.any())

    @property
    def least_stable(self) -> int:
        """Index of the eigenvalue with the largest growth rate."""
        return int(np.argmax(self.growth_rates))

    @property
    def verdict(self) -> str:
        """ "stable", "unstable (modes 1, 2)" or "marginal (…)": one phrase."""
        if self.unstable.any():
            idx = ", ".join(str(i + 1) for i in np.flatnonzero(self.unstable)[:8])
            more = " …" if self.unstable.sum() > 8 else ""
            return f"unstable (mode{'s' if self.unstable.sum() > 1 else ''} {idx}{more})"
        if self.marginal.any():
            return "marginal (undamped modes neither grow nor decay)"
        return "stable"

    def _u(self, kind: str) -> str:
        if self.units != "SI":
            return "" if kind == "1" else " (scaled)"
        return {"rate": " 1/s", "Hz": " Hz", "speed": " rad/s", "T": " K", "F": " N",
                "c": " N s/m", "1": ""}[kind]  # fmt: skip

    def __str__(self) -> str:
        sp = self.sliding
        head = (
            f"steady sliding at omega = {self.omega:.6g}{self._u('speed')}, tip temperature "
            f"{self.tip_temperature:.6g}{self._u('T')}, pressure {self.pressure:.6g}"
            f"{self._u('F')} ({self.n_elements} elements, friction {sp.friction}): "
            f"{self.verdict}\n  mu = {sp.mu:.4g}, dmu/ds = {sp.dmu_ds:.4g} (scaled), tip "
            f"negative damping c_neg = {self.negative_damping:.4g}{self._u('c')}"
        )
        rate = "growth [1/s]" if self.units == "SI" else "growth"
        freq = "freq [Hz]" if self.units == "SI" else "freq"
        lines = [head, f"  {'mode':>4}  {rate:>13}  {freq:>12}  {'zeta':>10}  {'± mesh':>9}"]
        for i, s in enumerate(self.eigenvalues[:12]):
            flag = "  unstable" if self.unstable[i] else ""
            lines.append(
                f"  {i + 1:>4}  {s.real:>13.6g}  {self.frequencies[i]:>12.6g}  "
                f"{self.damping_ratios[i]:>10.3g}  {self.mesh_error[i]:>9.2g}{flag}"
            )
        if self.eigenvalues.size > 12:
            lines.append(f"  … {self.eigenvalues.size - 12} more, all decaying faster"
                         if not self.unstable[12:].any() else
                         f"  … {self.eigenvalues.size - 12} more ({int(self.unstable[12:].sum())} unstable)")  # fmt: skip
        if self.note:
            lines.append(f"  note: {self.note}")
        return "\n".join(lines)


def _converters(scene):
    """(to scaled, from scaled) of ``kind`` for the scene's units."""
    from brake_mol.solution.units import units_of

    u = units_of(scene)
    if not u.si:
        return u, (lambda kind, v: float(v)), (lambda kind, v: v)
    sc = u.scales
    q = {"speed": "angular_speed", "T": "temperature", "F": "force"}

    def to_scaled(kind, v):
        return float(u.to_scaled(q[kind], v))

    def from_scaled(kind, v):
        if kind == "rate":
            return np.asarray(v) / sc.time
        if kind == "c":  # force per speed
            return v * sc.force / (sc.length / sc.time)
        return u.convert(q[kind], v)

    return u, to_scaled, from_scaled


def operating_point(scene, omega=None, tip_temperature=None, pressure=None) -> SlidingPoint:
    """The scaled :class:`SlidingPoint` of inputs in the scene's units (defaults: the
    initial state)."""
    _, to_scaled, _ = _converters(scene)
    w = None if omega is None else to_scaled("speed", omega)
    th = 0.0 if tip_temperature is None else to_scaled("T", tip_temperature)
    p = None if pressure is None else to_scaled("F", pressure)
    return sliding_point(scene, w, th, p)


def modal_roots_at(pencil: BeamPencil, sp: SlidingPoint) -> tuple[np.ndarray, np.ndarray]:
    """The polished roots (scaled) of ``pencil`` at the operating point ``sp``."""
    return pencil.roots(sp.tip_damping)


def _pencil(scene, n: int, k: int) -> BeamPencil:
    return BeamPencil(n, scene.c2, scene.d, k)


def stability(
    scene,
    omega: float | None = None,
    tip_temperature: float | None = None,
    pressure: float | None = None,
    *,
    n_elements: int | None = None,
    n_modes: int | None = None,
    mesh_check: bool = True,
) -> StabilityResult:
    """The complex eigenvalues of ``scene``'s beam linearised about steady sliding.

    Parameters
    ----------
    scene : Scene
        The brake (its friction law, friction treatment, c², d and mesh).
    omega : float, optional
        The frozen wheel speed (rad/s for a physical scene); default ω0 (or the prescribed
        speed at t = 0).
    tip_temperature : float, optional
        The frozen tip temperature θ(0) (absolute K for a physical scene); default the
        initial one.
    pressure : float, optional
        The frozen contact pressure p (2.6) (N for a physical scene); default p*(0) minus the
        initial wear's share.
    n_elements : int, optional
        The mesh (default the scene's).
    n_modes : int, optional
        How many of the lowest modes to report (default :data:`FIRST_MODES`, doubled while
        the highest is unstable, up to :data:`MAX_MODES`).
    mesh_check : bool
        Also analyse half the elements for :attr:`StabilityResult.mesh_error`.

    Returns
    -------
    StabilityResult
    """
    n = scene.n_elements if n_elements is None else int(n_elements)
    if n < 1:
        raise SceneError(f"stability: n_elements = {n}: must be >= 1")
    if n_modes is not None and not (isinstance(n_modes, int) and n_modes >= 1):
        raise SceneError(f"stability: n_modes = {n_modes!r}: must be an integer >= 1")
    u, _, from_scaled = _converters(scene)
    sp = operating_point(scene, omega, tip_temperature, pressure)
    k = FIRST_MODES if n_modes is None else n_modes
    note = ""
    while True:
        roots, ok = modal_roots_at(_pencil(scene, n, k), sp)
        top = roots[np.argmax(np.abs(roots))]
        grows = top.real > MARGINAL * abs(top)
        if n_modes is not None or not grows or k >= min(2 * n, MAX_MODES):
            break
        k = min(2 * k, 2 * n, MAX_MODES)
    if grows and k < 2 * n:
        note = (
            f"the highest of the {k} modes computed is unstable too: modes above it were not "
            + ("computed (an undamped beam: every mode is driven by the negative damping)"
               if scene.d == 0 else "computed")
        )  # fmt: skip
    if not ok.all():
        note = (note + "; " if note else "") + (
            f"{int((~ok).sum())} root(s) kept from the {k}-mode truncation (Newton did not "
            "converge to the whole mesh's root)"
        )
    err = np.full(roots.size, np.nan)
    if mesh_check and n >= 2:
        coarse, _ = modal_roots_at(_pencil(scene, n // 2, k), sp)
        for i, s in enumerate(roots):
            j = int(np.argmin(np.abs(coarse - s))) if coarse.size else -1
            if j >= 0 and (abs(s.imag) <= REAL * abs(s)) == (
                abs(coarse[j].imag) <= REAL * abs(coarse[j])
            ):
                err[i] = abs(s - coarse[j]) / (2.0**MESH_ORDER - 1.0)
    rate = lambda v: from_scaled("rate", v)  # noqa: E731 - one conversion, three uses
    return StabilityResult(
        eigenvalues=np.asarray(rate(roots), dtype=complex),
        mesh_error=np.asarray(rate(err), dtype=float),
        omega=float(from_scaled("speed", sp.omega)),
        tip_temperature=float(from_scaled("T", sp.tip_temperature)),
        pressure=float(from_scaled("F", sp.pressure)),
        negative_damping=float(from_scaled("c", sp.negative_damping)),
        sliding=sp,
        n_elements=n,
        units="SI" if u.si else "scaled",
        note=note,
        polished=ok,
    )
