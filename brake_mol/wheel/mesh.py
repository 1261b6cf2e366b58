"""The wheel's grid: a structured cylindrical mesh of the annulus r0 ≤ r ≤ R, −h_w ≤ x ≤ 0.

Rings × sectors × layers (:class:`WheelMesh`), uniform over the band the contact patch sweeps
and graded outside it and through the thickness; the choice of time-derivative mass
(``MASS_LUMPING``) travels with the mesh. The inner hole r < r0 (r0 = R/15 by default, far from
the track at r ≈ h) is insulated — a documented approximation that avoids the axis
singularity (SPEC §5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.wheel.patch import patch_speed

__all__ = ["WheelMesh", "MASS_LUMPING"]


def _graded(length: float, first: float, ratio: float) -> np.ndarray:
    """Nodes 0 = x_0 < … < x_n = length with x_1 = first, spacings growing by ``ratio``."""
    x, d = [0.0], first
    while x[-1] < length - 1e-14:
        nxt = x[-1] + d
        if length - nxt < 0.5 * d:
            nxt = length
        x.append(nxt)
        d *= ratio
    return np.array(x)


def _zoned(a: float, b: float, lo: float, hi: float, h_fine: float, ratio: float) -> np.ndarray:
    """Nodes on [a, b]: uniform spacing ≤ h_fine on [lo, hi], growing by ``ratio`` outside."""
    lo, hi = max(a, lo), min(b, hi)
    n_fine = max(1, int(math.ceil((hi - lo) / h_fine)))
    mid = np.linspace(lo, hi, n_fine + 1)
    step = (hi - lo) / n_fine

    def grow(start, end, direction):
        pts, x, d = [], start, step
        while (end - x) * direction > 1e-14:
            d *= ratio
            x = x + direction * d
            if (end - x) * direction < 0.5 * d:
                x = end
            pts.append(x)
        return pts

    left = grow(lo, a, -1.0)[::-1] if lo > a else []
    right = grow(hi, b, 1.0) if hi < b else []
    return np.unique(np.concatenate([left, mid, right]))


MASS_LUMPING = {"consistent": 0.0, "mixed": 0.5, "lumped": 1.0}


@dataclass(frozen=True)
class WheelMesh:
    """Structured cylindrical grid: ``r`` (rings), ``phi`` (sectors), ``x`` (layers, x ≤ 0),
    and the time-derivative ``mass`` matrix: ``"lumped"`` (row sums: the field stays
    ≥ θ_amb up to the flat elements' small dips), ``"consistent"`` (Galerkin: dips of a few %
    ahead of a fast patch on coarse meshes) or ``"mixed"`` (default: the average of the two
    in each direction, 1-D stencil (1, 10, 1)/12, the fourth-order compact one). Lumped and
    consistent bracket the peak surface temperature — lumped below, consistent above; mixed
    sits inside the bracket and converges fastest (validation/wheel_field.md)."""

    r: np.ndarray
    phi: np.ndarray
    x: np.ndarray
    mass: str = "mixed"

    def __post_init__(self) -> None:
        if self.mass not in MASS_LUMPING:
            raise SceneError(f"mass = {self.mass!r}: must be one of {sorted(MASS_LUMPING)}")

    def __eq__(self, other: object) -> bool:
        return (
            type(other) is WheelMesh
            and self.mass == other.mass
            and all(np.array_equal(getattr(self, k), getattr(other, k)) for k in ("r", "phi", "x"))
        )

    def __hash__(self) -> int:
        return hash(
            (self.mass,) + tuple(np.asarray(getattr(self, k)).tobytes() for k in ("r", "phi", "x"))
        )

    @classmethod
    def for_scene(
        cls,
        scene,
        per_radius: float = 2.5,
        r0: float | None = None,
        ratio: float = 1.25,
        track: tuple[float, float] | None = None,
        speed: float | None = None,
        layer_ratio: float = 1.2,
        mass: str = "mixed",
    ) -> WheelMesh:
        """A mesh that resolves the patch and the thermal layer under it.

        In r and in arc length: ``per_radius`` elements across the patch radius r_p, uniform
        over the band the patch sweeps — ``track`` = (r_lo, r_hi), the range of the patch
        centre's radius (default (h, h): a tip near u = 0), widened by 2 r_p — and growing by
        ``ratio`` outside. Through the thickness: layers growing by ``layer_ratio`` from a
        first one of δ/(8 per_radius) at the face (at most r_p/per_radius), δ = √(2 k_w r_p/v)
        the depth the heat reaches while the patch passes a point at speed v (``speed``,
        default h ω0), so that every direction refines with ``per_radius``. The peak surface
        temperature is set in that layer, the finest direction. On Example 1 (3 s) the
        default 2.5 per radius puts the peak within 0.3 % of a 4-per-radius reference; at 2 it
        is 1 % low — the convergence is not monotone below 3 (validation/wheel_field.md).
        Outside the uniform band the patch is under-resolved: use :meth:`for_path` when the
        tip moves far from u = 0.
        """
        R, hw, rp, h = scene.R, scene.wheel_thickness, scene.patch_radius, scene.h
        if not (
            isinstance(per_radius, (int, float)) and math.isfinite(per_radius) and per_radius > 0
        ):
            raise SceneError(f"per_radius = {per_radius!r}: must be > 0")
        r0 = R / 15 if r0 is None else r0
        hf = rp / per_radius
        lo, hi = (h, h) if track is None else (float(min(track)), float(max(track)))
        lo, hi = max(r0, lo - 2 * rp), min(R, hi + 2 * rp)
        n_phi = int(math.ceil(2 * math.pi * hi / hf / 8) * 8)
        r = _zoned(r0, R, lo, hi, hf, ratio)
        v = abs(scene.h * scene.omega0) if speed is None else float(speed)
        delta = math.sqrt(2 * scene.k_wheel * rp / max(v, 1e-12))
        x = -_graded(hw, min(hf, delta / (8 * per_radius)), layer_ratio)[::-1]
        return cls(r=r, phi=np.arange(n_phi) * 2 * np.pi / n_phi, x=x, mass=mass)

    @classmethod
    def for_path(cls, scene, sol, per_radius: float = 2.5, **kw) -> WheelMesh:
        """:meth:`for_scene` for a recorded mechanics run: the band the patch path sweeps,
        r = √(u(0)² + h²), and the thermal layer of its largest speed over the material
        (:func:`patch_speed`) — the staggered default."""
        r = np.hypot(np.asarray(sol.tip_displacement), scene.h)
        kw.setdefault("speed", patch_speed(sol))
        return cls.for_scene(scene, per_radius, track=(float(r.min()), float(r.max())), **kw)

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.r.size, self.phi.size, self.x.size

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))
