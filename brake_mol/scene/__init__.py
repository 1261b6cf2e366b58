"""The problem description: :class:`Scene` (:mod:`.scene`), its declared fields with their
units, ranges and meanings (:mod:`.fields`), TOML files (:mod:`.toml_io`) and the piecewise
linear inputs p*(t), ω_p(t) (:mod:`.piecewise`)."""

from brake_mol.scene.piecewise import DeviceTemperature
from brake_mol.scene.scene import PRESETS, FrozenSceneError, PiecewiseLinear, PrescribedSpeed, Scene

__all__ = [
    "Scene",
    "PiecewiseLinear",
    "PrescribedSpeed",
    "DeviceTemperature",
    "FrozenSceneError",
    "PRESETS",
]
