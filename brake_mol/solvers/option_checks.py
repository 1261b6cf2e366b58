"""The value checks of the options (:mod:`.options`): each takes ``(value, scene)`` and
returns the value normalised or raises :class:`~brake_mol.errors.SceneError` naming the option,
the value and what is valid."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from brake_mol.errors import SceneError


def _fail(name: str, value: Any, valid: str) -> None:
    raise SceneError(f"{name} = {value!r}: {valid}")


def _real(name, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False, none=False, text=None):
    def check(value, scene):
        if value is None and none:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            _fail(name, value, text or _range(lo, hi, lo_open, hi_open, none))
        v = float(value)
        ok = (
            math.isfinite(v)
            and (v > lo if lo_open else v >= lo)
            and (v < hi if hi_open else v <= hi)
        )
        if not ok:
            _fail(name, value, text or _range(lo, hi, lo_open, hi_open, none))
        return v

    return check


def _range(lo, hi, lo_open, hi_open, none) -> str:
    if hi == math.inf:
        r = f"must be a finite number {'>' if lo_open else '>='} {lo:g}"
    else:
        r = f"valid range {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    return r + (" (or None)" if none else "")


def _integer(name, lo, hi=None):
    def check(value, scene):
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, np.integer))
            or value < lo
            or (hi is not None and value > hi)
        ):
            _fail(
                name,
                value,
                f"must be an integer {'in [%d, %d]' % (lo, hi) if hi else '>= %d' % lo}",
            )
        return int(value)

    return check


def _choice(name, choices):
    def check(value, scene):
        if not isinstance(value, str) or value not in choices:
            _fail(name, value, f"must be one of {', '.join(map(repr, choices))}")
        return value

    return check


def _flag(name):
    def check(value, scene):
        if not isinstance(value, (bool, np.bool_)):
            _fail(name, value, "must be True or False")
        return bool(value)

    return check


def _t_eval(value, scene):
    if value is None:
        return None
    try:
        t = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        _fail("t_eval", value, "must be a sequence of times")
    if t.ndim != 1 or t.size < 1:
        raise SceneError(f"t_eval: must be a non-empty 1-D sequence of times, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise SceneError(f"t_eval: every time must be finite, got {t[~np.isfinite(t)][0]!r}")
    if np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise SceneError(
            f"t_eval: times must be strictly increasing, got {t[k]!r} then {t[k + 1]!r}"
        )
    if t[0] < 0 or t[-1] > scene.t_end:
        raise SceneError(
            f"t_eval: times must lie in [0, t_end = {scene.t_end:g}], got [{t[0]:g}, {t[-1]:g}]"
        )
    if t[-1] <= 0:
        raise SceneError("t_eval: must hold a time > 0 (0 alone is the initial state)")
    first = float(t[t > 0][0])
    if first < 1e-12 * scene.t_end:
        raise SceneError(
            f"t_eval: the first time > 0, {first!r}, is below 1e-12 t_end = "
            f"{1e-12 * scene.t_end:g} (no step resolves it)"
        )
    return t


def _atol(value, scene):
    v = _real(
        "atol",
        1e-20,
        1.0,
        hi_open=True,
        none=True,
        text="must be a number in [1e-20, 1) (or None: rtol x each unknown's typical "
        "size); above 1 it controls nothing, the unknowns are O(0.01-10); below "
        "1e-20 SUNDIALS' error weights overflow",
    )(value, scene)
    return v


def _max_step(value, scene):
    v = _real("max_step", 0.0)(value, scene)
    if 0.0 < v < 1e-12 * scene.t_end:
        _fail(
            "max_step",
            value,
            f"must be 0 (unbounded) or at least 1e-12 t_end = "
            f"{1e-12 * scene.t_end:g} (smaller would need more than 1e12 steps)",
        )
    return v


def _dt(value, scene):
    return _real(
        "dt", 0.0, scene.t_end, lo_open=True, text=f"valid range (0, t_end = {scene.t_end:g}]"
    )(value, scene)


def _progress(value, scene):
    if value is None or isinstance(value, bool) or hasattr(value, "update"):
        return value
    _fail("progress", value, "must be True, False, None or a brake_mol.progress.Progress")


def _callable(name):
    def check(value, scene):
        if value is not None and not callable(value):
            _fail(name, value, "must be callable")
        return value

    return check


def _snapshots(value, scene):
    if value is None or (isinstance(value, str) and value == "auto"):
        return value
    try:
        t = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        _fail("wheel_snapshots", value, "must be 'auto', None or a sequence of times")
    if not (np.all(np.isfinite(t)) and np.all((t >= 0) & (t <= scene.t_end))):
        raise SceneError(f"wheel_snapshots: times must lie in [0, t_end = {scene.t_end:g}]")
    return value


def _wheel_mesh(value, scene):
    if value is None:
        return None
    from brake_mol.wheel import WheelMesh

    if not isinstance(value, WheelMesh):
        _fail("wheel_mesh", value, "must be a brake_mol.wheel.WheelMesh")
    return value
