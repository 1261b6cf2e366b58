"""Units of the outputs: scaled (the model's variables) or SI (a physical scene).

Every output series has a quantity (:data:`QUANTITY_UNITS`; the schema's columns say
which). A scaled scene's outputs are pure numbers: units ``"1"`` (UDUNITS' dimensionless)
and a long name that says which scaled variable it is (lengths in units of the beam length
L; the time, forces and temperatures of the model's equations, SPEC §1), never ``s`` or
``rad/s``. A physical scene (``scene.physical``, :mod:`brake_mol.scene.physical`) maps them
to SI by its scales: :meth:`UnitSystem.convert`, and :meth:`Solution.in_units
<brake_mol.Solution.in_units>` gives the whole run in SI.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["QUANTITY_UNITS", "UnitSystem", "UnitView", "units_of", "value_text", "SCALED"]

#: quantity -> (SI unit in UDUNITS form, unit for plot labels, scaled meaning)
QUANTITY_UNITS: dict[str, tuple[str, str, str]] = {
    "time": ("s", "s", "scaled time t"),
    "angular_speed": ("rad s-1", "rad/s", "scaled angular speed"),
    "length": ("m", "m", "length in units of the beam length L"),
    "speed": ("m s-1", "m/s", "scaled speed (L per time unit)"),
    "force": ("N", "N", "scaled force (divided by ρ|A_b|, (2.8))"),
    "power": ("W", "W", "scaled power"),
    "energy": ("J", "J", "scaled energy"),
    "wheel_heat": ("J", "J", "scaled wheel heat (scaled temperature × L³)"),
    "temperature": ("K", "K", "scaled beam temperature above θ = 0"),
    "wheel_temperature": ("K", "K", "scaled wheel temperature above θ_w = 0"),
    "angle": ("rad", "rad", "angle"),
    "count": ("1", "", "count"),
    "none": ("", "", ""),
}


@dataclass(frozen=True)
class UnitSystem:
    """How a scene's outputs are labelled and converted.

    Attributes
    ----------
    name : {"scaled", "SI"}
    scales : Scales or None
        The physical scene's :class:`~brake_mol.scene.physical.Scales` (SI), None (scaled).
    celsius : bool
        SI temperatures in °C instead of K (plot labels and :meth:`convert`).
    """

    name: str = "scaled"
    scales: Any = None
    celsius: bool = False

    @property
    def si(self) -> bool:
        return self.name == "SI"

    def unit(self, quantity: str) -> str:
        """The ``units`` attribute (UDUNITS form) of a variable of ``quantity``."""
        si, _, _ = QUANTITY_UNITS[quantity]
        if self.si:
            if self.celsius and quantity in ("temperature", "wheel_temperature"):
                return "degC"
            return si
        return si if quantity in ("angle", "none") else "1"

    def label_unit(self, quantity: str) -> str:
        """The unit as a plot label shows it ("scaled" for a scaled scene)."""
        _, label, _ = QUANTITY_UNITS[quantity]
        if not self.si:
            return "rad" if quantity == "angle" else ("" if quantity == "none" else "scaled")
        if self.celsius and quantity in ("temperature", "wheel_temperature"):
            return "°C"
        return label

    def label(self, quantity: str, text: str) -> str:
        """An axis label: the quantity's text and its unit in brackets."""
        u = self.label_unit(quantity)
        return f"{text} [{u}]" if u else text

    def long_name(self, quantity: str, text: str) -> str:
        """A variable's ``long_name``: scaled ones say which scaled variable they are."""
        if self.si or quantity in ("angle", "none", "count"):
            return text
        return f"{text} ({QUANTITY_UNITS[quantity][2]})"

    def _affine(self, quantity: str) -> tuple[float, float] | None:
        """(scale, offset) of SI = scale × scaled + offset, or None when nothing changes."""
        if not self.si or quantity in ("none", "count", "angle"):
            return None
        scale, offset = self.scales.factor(quantity)
        if self.celsius and quantity in ("temperature", "wheel_temperature"):
            offset -= 273.15
        return scale, offset

    def convert(self, quantity: str, values: Any) -> Any:
        """Scaled values of ``quantity`` in this system (as float arrays)."""
        v, a = np.asarray(values, dtype=float), self._affine(quantity)
        return v if a is None else v * a[0] + a[1]

    def text(self, quantity: str, value: float, fmt: str = ".6g") -> str:
        """One value as a person reads it: ``0.952286 s`` in SI (a temperature in K or °C),
        the bare number for a scaled scene."""
        v = float(self.convert(quantity, value))
        unit = self.label_unit(quantity)
        if not self.si or not unit:
            return format(v, fmt)
        return f"{format(v, fmt)} {unit}"

    def to_scaled(self, quantity: str, values: Any) -> Any:
        """The inverse of :meth:`convert` (a physical scene's SI file read back)."""
        v, a = np.asarray(values, dtype=float), self._affine(quantity)
        return v if a is None else (v - a[1]) / a[0]


#: The scaled system (any scene without a physical description).
SCALED = UnitSystem()


def units_of(scene: Any, system: str | None = None) -> UnitSystem:
    """The unit system of ``scene``'s outputs: ``"SI"`` (or ``"degC"``: SI with °C) for a
    physical scene, ``"scaled"`` otherwise; ``system`` chooses ("scaled" always works)."""
    from brake_mol.errors import SceneError

    phys = getattr(scene, "physical", None)
    if system is None:
        system = "scaled" if phys is None else "SI"
    key = str(system).lower()
    if key == "scaled":
        return SCALED
    if key not in ("si", "degc"):
        raise SceneError(f"units = {system!r}: must be 'scaled', 'SI' or 'degC'")
    if phys is None:
        raise SceneError(
            f"units = {system!r}: the scene is scaled (no physical description); build it "
            "with Scene.from_physical to have SI outputs"
        )
    return UnitSystem("SI", phys.scales(), celsius=key == "degc")


class UnitView:
    """A Solution's series and stop time in a unit system (:meth:`Solution.in_units
    <brake_mol.Solution.in_units>`): ``view.t``, ``view.omega``, …, ``view.stop_time``,
    ``view.energy``, ``view.units`` (name -> unit) and ``view.system``."""

    def __init__(self, sol: Any, system: str | None = None) -> None:
        from brake_mol.solution.schema import VARIABLES

        u = units_of(sol.scene, system)
        self.system = u
        self.series = {
            n: None if v is None else u.convert(VARIABLES[n][0], v) for n, v in sol.series.items()
        }
        self.energy = {k: u.convert("energy", v) for k, v in sol.energy.items()}
        self.stop_time = None if sol.stop_time is None else float(u.convert("time", sol.stop_time))
        self.units = {n: u.unit(VARIABLES[n][0]) for n in self.series}

    def __getattr__(self, name: str) -> Any:
        series = self.__dict__.get("series", {})
        if name in series:
            return series[name]
        raise AttributeError(name)


def value_text(scene: Any, quantity: str, value: float, fmt: str = ".6g") -> str:
    """:meth:`UnitSystem.text` in ``scene``'s units (SI for a physical scene)."""
    return units_of(scene).text(quantity, value, fmt)
