"""What a scene needs, answered before it runs: its scales (:mod:`.scales`), the rigid-beam
brake they are read from (:mod:`.rigid`), and the stability of steady sliding — the complex
eigenvalue analysis of brake-squeal practice (:mod:`.sliding`, :mod:`.pencil`,
:mod:`.stability`, :mod:`.stability_map`)."""

from brake_mol.analysis.scales import SceneScales, scene_scales
from brake_mol.analysis.stability import StabilityResult, stability
from brake_mol.analysis.stability_map import StabilityMap, stability_map

__all__ = [
    "SceneScales",
    "scene_scales",
    "StabilityResult",
    "stability",
    "StabilityMap",
    "stability_map",
]
