"""One scene field's declaration (:class:`SceneField`): its kind, default, valid range, paper
symbol and equation, meaning — what the checks, TOML, the docstring, the README and the CLI
read (the table of every field: :mod:`.fields`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.scene.checks import (
    _NUMBER,
    _check_exchange,
    _check_force,
    _check_law,
    _check_speed,
    _check_temperature,
    _float,
    show,
    suggest,
)

#: The kinds of field and the Python type each holds (as shown in the docstring).
KINDS: dict[str, str] = {
    "real": "float",
    "int": "int",
    "choice": "str",
    "bool": "bool",
    "force": "float, PiecewiseLinear or callable",
    "speed": "None, float or PrescribedSpeed",
    "exchange": "None or float",
    "temperature": "float or DeviceTemperature",
    "law": "FrictionLaw or None",
    "physical": "PhysicalBrake or None",
}


@dataclass(frozen=True)
class SceneField:
    """One Scene field and everything said about it.

    Parameters
    ----------
    name : str
        The field name (SPEC §7).
    kind : str
        One of :data:`KINDS`: ``"real"`` (a finite float in [lo, hi]), ``"int"`` (an integer
        in [lo, hi]), ``"choice"`` (one of ``choices``), ``"bool"``, ``"force"`` (p*: a
        number ≥ 0, :class:`PiecewiseLinear` points or a function of t), ``"speed"`` (ω
        prescribed: None, a number ≥ 0 or :class:`PrescribedSpeed` points), ``"law"`` (a
        friction law: None or a :class:`FrictionLaw`; Python only, not in TOML).
    default : Any
        The default value (the Scene dataclass must have the same).
    meaning : str
        One sentence: what the field is.
    symbol : str
        The paper's symbol, or ``"—"`` when the paper has none.
    equation : str
        Where the paper (or SPEC) uses it, e.g. ``"(2.6)"``; ``""`` if nowhere.
    lo, hi : float
        Bounds of a real or integer field.
    lo_inclusive, hi_inclusive : bool
        Whether a bound itself is valid.
    choices : tuple of str
        The valid values of a choice field.
    below : str
        Name of a field this one must stay strictly below (``h < R``); the relation is not
        checked when the other field is unused (``omega0`` with a prescribed speed).
    assumed : bool
        The default is our assumption (the paper gives nothing; SPEC §2.6).
    shown_default : str
        How the README shows the default, when not the value itself.
    valid : str
        The valid values of a ``force``, ``speed`` or ``law`` field, in words.
    """

    name: str
    kind: str
    default: Any
    meaning: str
    symbol: str = "—"
    equation: str = ""
    lo: float = -math.inf
    lo_inclusive: bool = False
    hi: float = math.inf
    hi_inclusive: bool = False
    choices: tuple[str, ...] = ()
    below: str = ""
    assumed: bool = False
    shown_default: str = ""
    valid: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"scene field {self.name}: unknown kind {self.kind!r}")

    # ------------------------------------------------------------------ text
    @property
    def in_toml(self) -> bool:
        """Whether the field can be written to and read from TOML (not a Python friction law)."""
        return self.kind not in ("law", "physical")  # physical: its own [physical] table

    def range_text(self) -> str:
        """The valid range as the error messages state it (e.g. ``>= 0``, ``[0, 1]``)."""
        lo, hi = self.lo, self.hi
        if self.kind == "int":
            return f"[{int(lo)}, {int(hi)}]"
        if hi == math.inf and lo == -math.inf:
            return "any finite number"
        if hi == math.inf:
            return f"{'>=' if self.lo_inclusive else '>'} {lo:g}"
        left, right = "[" if self.lo_inclusive else "(", "]" if self.hi_inclusive else ")"
        return f"{left}{lo:g}, {hi:g}{right}"

    def valid_text(self) -> str:
        """The valid values in words, with the relation to another field (README, docstring)."""
        if self.kind == "real":
            if self.below:
                return f"{'[' if self.lo_inclusive else '('}{self.lo:g}, {self.below})"
            return self.range_text()
        if self.kind == "int":
            return f"integer in {self.range_text()}"
        if self.kind == "choice":
            return ", ".join(f"`{c}`" for c in self.choices)
        if self.kind == "bool":
            return "true, false"
        return self.valid

    def default_text(self, star: bool = True) -> str:
        """The default as the README shows it (``*``: our assumption; ``star=False`` says so
        in words)."""
        if self.shown_default:
            text = self.shown_default
        elif isinstance(self.default, bool):
            text = "true" if self.default else "false"
        elif isinstance(self.default, str):
            text = f"`{self.default}`"
        elif isinstance(self.default, (int, float)):
            text = f"{self.default:g}"
        else:
            text = repr(self.default)
        if not self.assumed:
            return text
        return text + (" *" if star else " (our assumption, SPEC §2.6)")

    # ------------------------------------------------------------------ validation
    def check(self, value: Any) -> Any:
        """The value, normalised (a float for a real field, …), or :class:`SceneError`.

        The message names the field, the value and the valid range. Relations to other fields
        (:attr:`below`) are checked by the Scene.
        """
        name = self.name
        if self.kind == "real":
            if isinstance(value, bool) or not isinstance(value, _NUMBER):
                raise SceneError(
                    f"{name} = {show(value)}: must be a number, valid range {self.range_text()}"
                )
            v = _float(value)
            lo, hi = self.lo, self.hi
            ok = (
                math.isfinite(v)
                and (v > lo or (self.lo_inclusive and v == lo))
                and (v < hi or (self.hi_inclusive and v == hi))
            )
            if not ok:
                raise SceneError(
                    f"{name} = {show(value)} is out of range: valid range {self.range_text()}"
                )
            return v
        if self.kind == "int":
            must = f"must be an integer in {self.range_text()}"
            if isinstance(value, (bool, np.bool_)):
                raise SceneError(f"{name} = {show(value)}: {must}, not a bool")
            if isinstance(value, str):
                raise SceneError(f"{name} = {show(value)}: {must}, not a string")
            if isinstance(value, (int, np.integer)):
                n = int(value)
            elif (
                isinstance(value, (float, np.floating))
                and math.isfinite(value)
                and float(value).is_integer()
            ):
                n = int(value)  # 50.0 (TOML, --set) is 50
            else:
                raise SceneError(f"{name} = {show(value)}: {must}")
            if not self.lo <= n <= self.hi:
                raise SceneError(f"{name} = {show(value)} is out of range: {must}")
            return n
        if self.kind == "choice":
            if not isinstance(value, str) or value not in self.choices:
                raise SceneError(
                    f"{name} = {show(value)}: must be one of "
                    f"{', '.join(map(repr, self.choices))}"
                    f"{suggest(value, self.choices)}"
                )
            return value
        if self.kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise SceneError(f"{name} = {show(value)}: must be true or false")
            return bool(value)
        if self.kind == "force":
            return _check_force(name, value)
        if self.kind == "speed":
            return _check_speed(name, value)
        if self.kind == "exchange":
            return _check_exchange(name, value)
        if self.kind == "temperature":
            return _check_temperature(name, value)
        if self.kind == "physical":
            from brake_mol.scene.physical import PhysicalBrake

            if value is None or isinstance(value, PhysicalBrake):
                return value
            raise SceneError(
                f"{name} = {show(value)}: must be None or a PhysicalBrake "
                "(Scene.from_physical builds one)"
            )
        return _check_law(name, value)
