"""Functions of time given by points: linear in between, constant outside.

:class:`PiecewiseLinear` is the applied force p*(t) of ``Scene.p_star``;
:class:`PrescribedSpeed` the same kind of points for the wheel speed ω(t) of
``Scene.omega_prescribed`` (the paper's pin-on-disc drive, §1). Both check their points on
creation and name their scene field in every error.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from brake_mol.errors import SceneError

__all__ = ["PiecewiseLinear", "PrescribedSpeed"]

_REAL = (int, float, np.integer, np.floating)


def _short(value: Any) -> str:
    if isinstance(value, np.generic):
        value = value.item()
    text = " ".join(repr(value).splitlines())
    return text if len(text) <= 60 else text[:56] + " ..."


def _numbers(field: str, label: str, values: Any) -> np.ndarray:
    """``values`` as a fresh float array, or :class:`SceneError` naming the first entry that
    is not a real number (a string, a bool, None, a list, …)."""
    if isinstance(values, np.ndarray):
        if values.dtype.kind in "iuf":
            return np.array(values, dtype=float)  # the shape check names a 2-D array
        if values.ndim != 1:
            raise SceneError(
                f"{field}: {label} = {_short(values)}: points must be a 1-D list of numbers"
            )
        values = values.tolist()
    elif isinstance(values, (str, bytes, dict)) or not hasattr(values, "__iter__"):
        raise SceneError(
            f"{field}: {label} = {_short(values)}: points must be numbers, given as a list"
        )
    out = []
    for i, x in enumerate(values):
        if isinstance(x, (bool, np.bool_)) or not isinstance(x, _REAL):
            raise SceneError(f"{field}: {label}[{i}] = {_short(x)}: points must be numbers")
        try:
            out.append(float(x))
        except OverflowError:
            out.append(float("inf"))  # refused as not finite
    return np.array(out, dtype=float)


class PiecewiseLinear:
    """Applied force p*(t) given by points (t_i, p_i), linear in between, constant outside.

    Parameters
    ----------
    t, p : sequence of float
        Strictly increasing times and the force at each (p ≥ 0, finite).

    Notes
    -----
    Subclasses set the class attributes ``field`` (the scene field named in errors),
    ``value_name`` (the name of the value array, also the key of the TOML table) and
    ``quantity`` (what the values are, for messages).
    """

    field: ClassVar[str] = "p_star"
    value_name: ClassVar[str] = "p"
    quantity: ClassVar[str] = "applied force"
    nonnegative: ClassVar[bool] = True

    def __init__(self, t: Any, p: Any) -> None:
        name, vn = self.field, self.value_name
        t = _numbers(name, "t", t)
        p = _numbers(name, vn, p)
        if t.ndim != 1 or t.size < 1 or t.shape != p.shape:
            raise SceneError(
                f"{name}: points need equal-length 1-D t and {vn}, got {t.shape} and {p.shape}"
            )
        for label, x in (("t", t), (vn, p)):
            if not np.all(np.isfinite(x)):
                i = int(np.flatnonzero(~np.isfinite(x))[0])
                raise SceneError(
                    f"{name}: {label}[{i}] = {float(x[i])!r}: points must be finite numbers"
                )
        if np.any(np.diff(t) <= 0):
            raise SceneError(f"{name}: point times t = {t.tolist()} must be strictly increasing")
        if self.nonnegative and np.any(p < 0):
            i = int(np.argmin(p))
            raise SceneError(
                f"{name}: {self.quantity} {vn} = {float(p[i])!r} at t = "
                f"{float(t[i])!r} is out of range: valid range >= 0"
            )
        t.setflags(write=False)
        p.setflags(write=False)
        self.t = t
        self.values = p

    @property
    def p(self) -> np.ndarray:
        """The values at the points (read-only)."""
        return self.values

    def __call__(self, t: Any) -> Any:
        return np.interp(t, self.t, self.values)

    def __eq__(self, other: object) -> bool:
        return (
            type(other) is type(self)
            and np.array_equal(self.t, other.t)
            and np.array_equal(self.values, other.values)
        )

    def __hash__(self) -> int:
        return hash((type(self).__name__, self.t.tobytes(), self.values.tobytes()))

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(t={self.t.tolist()}, {self.value_name}={self.values.tolist()})"
        )


class PrescribedSpeed(PiecewiseLinear):
    """Prescribed wheel speed ω(t) given by points (t_i, ω_i), linear in between, constant outside.

    Parameters
    ----------
    t, omega : sequence of float
        Strictly increasing times and the wheel speed at each (ω ≥ 0, finite).
    """

    field: ClassVar[str] = "omega_prescribed"
    value_name: ClassVar[str] = "omega"
    quantity: ClassVar[str] = "wheel speed"

    def __init__(self, t: Any, omega: Any) -> None:
        super().__init__(t, omega)

    @property
    def omega(self) -> np.ndarray:
        """The wheel speeds at the points (read-only)."""
        return self.values


class DeviceTemperature(PiecewiseLinear):
    """The device temperature θ_dev(t) at the clamp x = L given by points (t_i, θ_i), linear
    in between and constant outside (scaled temperature: any sign, θ = 0 is the ambient).

    Parameters
    ----------
    t, theta : sequence of float
        Strictly increasing times and the device temperature at each (finite).
    """

    field: ClassVar[str] = "theta_dev"
    value_name: ClassVar[str] = "theta"
    quantity: ClassVar[str] = "device temperature"
    nonnegative: ClassVar[bool] = False

    def __init__(self, t: Any, theta: Any) -> None:
        super().__init__(t, theta)

    @property
    def theta(self) -> np.ndarray:
        """The device temperatures at the points (read-only)."""
        return self.values
