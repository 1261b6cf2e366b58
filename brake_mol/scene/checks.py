"""The checks of the scene fields' values that are not a number in a range: the applied force,
the prescribed speed, the device temperature and a user friction law; and the one-line
wording every refusal shares (:func:`show`, :func:`suggest`)."""

from __future__ import annotations

import difflib
import inspect
import math
import re
from typing import Any

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.physics.friction import FrictionLaw
from brake_mol.scene.piecewise import DeviceTemperature, PiecewiseLinear, PrescribedSpeed

_NUMBER = (int, float, np.floating, np.integer)


def show(value: Any, limit: int = 60) -> str:
    """``repr(value)`` on one line, cut to about ``limit`` characters (for error messages);
    a numpy scalar shows as the Python number (``2.5``, not ``np.float64(2.5)``)."""
    if isinstance(value, np.generic):
        value = value.item()
    text = re.sub(r"\s*\n\s*", " ", repr(value))
    return text if len(text) <= limit else text[: limit - 4] + " ..."


def suggest(name: Any, choices: Any) -> str:
    """`` — did you mean 'x'?`` for the closest of ``choices`` to ``name``, or ``""``."""
    if not isinstance(name, str):
        return ""
    choices = [c for c in choices if isinstance(c, str)]
    same = [c for c in choices if c.lower() == name.lower()]  # 'TANH', 'C2'
    near = same or difflib.get_close_matches(name, choices, n=1)
    return f" — did you mean {near[0]!r}?" if near else ""


def unknown_field_message(key: Any, names: Any, what: str = "unknown scene field") -> str:
    """One line for a name that is no field: the close match, or else the valid names."""
    hint = suggest(key, names)
    return f"{what} {show(key)}" + (hint or f"; fields are: {', '.join(names)}")


def _float(value: Any) -> float:
    """``float(value)``; a huge integer (beyond the float range) becomes ±inf."""
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def _arity_ok(fn: Any, n: int) -> bool:
    """Whether ``fn`` can be called with ``n`` positional arguments (True when its signature
    cannot be read, as for some builtins)."""
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return True
    try:
        sig.bind(*range(n))
    except TypeError:
        return False
    return True


def _check_force(name: str, ps: Any) -> Any:
    what = "must be a number >= 0, PiecewiseLinear points or a function of t"
    if isinstance(ps, (bool, np.bool_)):
        raise SceneError(f"{name} = {show(ps)}: {what}")
    if isinstance(ps, _NUMBER):
        v = _float(ps)
        if not math.isfinite(v) or v < 0:
            raise SceneError(f"{name} = {show(ps)} is out of range: valid range finite and >= 0")
        return v
    if isinstance(ps, PiecewiseLinear):
        return ps if type(ps) is PiecewiseLinear else PiecewiseLinear(ps.t, ps.values)
    if callable(ps):
        if not _arity_ok(ps, 1):
            raise SceneError(
                f"{name} = {show(ps)}: a function of t must take one argument, p_star(t)"
            )
        return ps
    raise SceneError(f"{name} = {show(ps)}: {what}")


def _check_speed(name: str, w: Any) -> Any:
    what = (
        "must be None (a free wheel), a number or PrescribedSpeed points (t, omega); "
        "valid range finite and >= 0"
    )
    if w is None:
        return None
    if isinstance(w, (bool, np.bool_)):
        raise SceneError(f"{name} = {show(w)}: {what}")
    if isinstance(w, _NUMBER):
        v = _float(w)
        if not math.isfinite(v) or v < 0:
            raise SceneError(
                f"{name} = {show(w)} is out of range: valid range None, or finite and >= 0"
            )
        return v
    if isinstance(w, PiecewiseLinear):
        return w if type(w) is PrescribedSpeed else PrescribedSpeed(w.t, w.values)
    raise SceneError(f"{name} = {show(w)}: {what}")


def _check_exchange(name: str, g: Any) -> Any:
    what = "must be None (the clamp held at theta_dev) or a finite number >= 0"
    if g is None:
        return None
    if isinstance(g, (bool, np.bool_)) or not isinstance(g, _NUMBER):
        raise SceneError(f"{name} = {show(g)}: {what}")
    v = _float(g)
    if not math.isfinite(v) or v < 0:
        raise SceneError(
            f"{name} = {show(g)} is out of range: valid range None, or finite and >= 0"
        )
    return v


def _check_temperature(name: str, th: Any) -> Any:
    what = "must be a finite number or DeviceTemperature points (t, theta)"
    if isinstance(th, (bool, np.bool_)) or th is None:
        raise SceneError(f"{name} = {show(th)}: {what}")
    if isinstance(th, _NUMBER):
        v = _float(th)
        if not math.isfinite(v):
            raise SceneError(f"{name} = {show(th)} is out of range: valid range finite")
        return v
    if isinstance(th, PiecewiseLinear):
        return th if type(th) is DeviceTemperature else DeviceTemperature(th.t, th.values)
    raise SceneError(f"{name} = {show(th)}: {what}")


def _check_law(name: str, law: Any) -> Any:
    if law is None or isinstance(law, FrictionLaw):
        return law
    if callable(law):
        if not _arity_ok(law, 2):
            raise SceneError(
                f"{name} = {show(law)}: a friction law must take two arguments, "
                "mu(s_abs, theta_tip)"
            )
        return FrictionLaw(law)
    raise SceneError(
        f"{name} = {show(law)}: must be None (the paper's law 4.8) or a FrictionLaw / "
        "callable mu(s_abs, theta_tip)"
    )
