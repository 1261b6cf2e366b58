"""Measured series in SI: a CSV column's unit ("omega [rpm]") converted with pint, and SI
measurements in a physical scene's scaled variables (:mod:`brake_mol.scene.physical`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from brake_mol.errors import SceneError

__all__ = ["column_to_si", "columns_to_si", "split_units", "measurements_to_scaled"]


def measurements_to_scaled(self: Any, scene: Any) -> tuple:
    """(t, sigma, series) of SI measurements in the scaled variables of the physical
    ``scene`` (its scales: :mod:`brake_mol.scene.physical`)."""
    if getattr(scene, "physical", None) is None:
        raise SceneError(
            f"{self.source}: SI measurements need a physical scene (Scene.from_physical) "
            "to be fitted; a scaled scene fits scaled data"
        )
    from brake_mol.solution.schema import VARIABLES
    from brake_mol.solution.units import units_of

    u = units_of(scene, "SI")
    series = {n: u.to_scaled(VARIABLES[n][0], v) for n, v in self.series.items()}
    sigma = {n: v / u.scales.factor(VARIABLES[n][0])[0] for n, v in self.sigma.items()}
    return u.to_scaled("time", self.t), sigma or None, series


def column_to_si(column: str, values: np.ndarray, unit: str | None, where: str) -> np.ndarray:
    """A column given in ``unit`` (a pint unit: rpm, degC, mm, ...) in SI; a sigma column
    converts as a difference (°C and K differences are equal)."""
    if unit is None:
        return values
    from brake_mol.solution.schema import VARIABLES
    from brake_mol.solution.units import QUANTITY_UNITS

    base = column[6:] if column.startswith("sigma_") else column
    q = "time" if base == "t" else VARIABLES[base][0]
    si = {"temperature": "K", "wheel_temperature": "K"}.get(q, QUANTITY_UNITS[q][1])
    try:
        import pint
    except ImportError:
        raise SceneError(
            f"{where}: column {column} [{unit}] needs pint (pip install 'brake-mol[units]')"
        ) from None
    from brake_mol.scene.physical_inputs import _registry

    ureg = _registry()
    try:
        if column.startswith("sigma_"):  # a difference: a factor only (1 °C = 1 K)
            du = f"delta_{unit}" if unit in ("degC", "degF") else unit
            return values * float(ureg.Quantity(1.0, du).to(si).magnitude)
        return np.asarray(ureg.Quantity(values, unit).to(si).magnitude, dtype=float)
    except (pint.errors.DimensionalityError, pint.errors.UndefinedUnitError) as exc:
        raise SceneError(
            f"{where}: column {column} [{unit}]: not a unit of {q.replace('_', ' ')} "
            f"({si}): {str(exc).splitlines()[0]}"
        ) from None


def split_units(cols: list[str]) -> tuple[list[str], dict[str, str]]:
    """A CSV header's names without their ``[unit]`` suffixes, and the units by name."""
    names, units = [], {}
    for c in cols:
        if "[" in c and c.endswith("]"):
            name, unit = c[:-1].split("[", 1)
            names.append(name.strip())
            units[names[-1]] = unit.strip()
        else:
            names.append(c)
    return names, units


def columns_to_si(byname: dict, units: dict[str, str], where: str) -> dict:
    """The columns with a unit converted to SI (:func:`column_to_si`); the others as read."""
    return {c: column_to_si(c, v, units.get(c), where) for c, v in byname.items()}
