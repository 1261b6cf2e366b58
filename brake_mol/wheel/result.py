"""The wheel's outputs: :class:`WheelResult` and the patch-off-the-face warning."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from brake_mol.wheel.mesh import WheelMesh

__all__ = ["WheelResult", "WheelGeometryWarning", "warn_off_face"]


@dataclass
class WheelResult:
    """Wheel outputs on ``t``: contact (patch-averaged), peak and lowest temperature, heat
    stored ∫(θ_w − θ_w0) dV, heat that entered and heat lost through the Robin surfaces, and
    face snapshots (material frame, lab angle = material − ``angles``) at ``snapshot_t``.

    Peak and lowest temperature are taken over the contact face by the modal integrator and
    the modal monolithic basis (which reconstruct only the face), over every node by BDF2
    and the nodal basis; the peak is on the face either way (heat enters only there).
    The modal integrator's heat balance is exact: heat_in − heat_lost = heat to rounding.
    Staggered BDF2 counts its heat the way the scheme conserves it: heat_in[n] − heat_lost[n]
    = 3/2 H_n − 1/2 H_{n−1} − H_0, the input through t_n + dt/2.
    """

    t: np.ndarray
    contact_temperature: np.ndarray
    max_temperature: np.ndarray
    heat: np.ndarray
    heat_in: np.ndarray
    heat_lost: np.ndarray
    snapshot_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    snapshots: list = field(default_factory=list)
    min_temperature: np.ndarray | None = None
    angles: np.ndarray = field(default_factory=lambda: np.zeros(0))
    model: str = "field"
    stats: dict = field(default_factory=dict)
    mesh: WheelMesh | None = None

    def track(self, i: int, radius: float | None = None):
        """Snapshot ``i`` along the circle r = radius (default: the track, r = h) of the
        contact face: (lab angle in [0, 2π), θ_w)."""
        m = self.mesh
        r = m.r
        rad = float(np.clip(radius if radius is not None else self.stats["h"], r[0], r[-1]))
        k = int(np.clip(np.searchsorted(r, rad) - 1, 0, r.size - 2))
        w = (rad - r[k]) / (r[k + 1] - r[k])
        ring = (1 - w) * self.snapshots[i][k] + w * self.snapshots[i][k + 1]
        angle = float(np.interp(self.snapshot_t[i], self.t, self.angles))
        lab = np.mod(m.phi - angle, 2 * np.pi)
        order = np.argsort(lab)
        return lab[order], ring[order]


def warn_off_face(scene, off: float, stacklevel: int = 3) -> None:
    """Warn when the patch left the contact face (tip displacement beyond the half-chord):
    ``off`` is the largest fraction of the patch beyond the rim (``WheelField.patch``)."""
    if off > 1e-9:
        l = math.sqrt(max(scene.R**2 - scene.h**2, 0.0))
        warnings.warn(
            f"the contact patch left the wheel face (up to {100 * off:.0f}% of it "
            f"beyond the rim R = {scene.R:g}; half-chord l = sqrt(R^2 - h^2) = "
            f"{l:.3g}): its heat was put on the rim nodes. Raise R for this scene.",
            WheelGeometryWarning,
            stacklevel=stacklevel,
        )


class WheelGeometryWarning(UserWarning):
    """The contact patch reached beyond the wheel's rim."""
