"""What a fit is asked: the fittable fields, the bounds of each (given or by default), the
``--fit`` text of the CLI, and the experiments (scene, measurements) with their checks."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.identification.measurements import Measurements
from brake_mol.scene.fields import FIELDS_BY_NAME, show, suggest, unknown_field_message
from brake_mol.scene.scene import Scene

#: Fields that are not model parameters (the time span of the run).
_NOT_FITTABLE = {"t_end": "the time span of the run, set by the data"}


# ---------------------------------------------------------------------- the fitted fields
def fittable_fields(scene: Scene | None = None) -> list[str]:
    """The Scene fields that can be fitted: every real field (but t_end), and p_star /
    omega_prescribed when ``scene`` holds a plain number there."""
    out = []
    for f in FIELDS_BY_NAME.values():
        if f.name in _NOT_FITTABLE:
            continue
        if f.kind == "real" or (
            f.kind in ("force", "speed")
            and scene is not None
            and _is_number(getattr(scene, f.name))
        ):
            out.append(f.name)
    return out


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def _check_name(scene: Scene, name: Any) -> None:
    if not isinstance(name, str) or name not in FIELDS_BY_NAME:
        raise SceneError("fit: " + unknown_field_message(name, fittable_fields(scene)))
    if name in _NOT_FITTABLE:
        raise SceneError(f"fit: {name} cannot be fitted ({_NOT_FITTABLE[name]})")
    f = FIELDS_BY_NAME[name]
    if f.kind in ("force", "speed"):
        if not _is_number(getattr(scene, name)):
            raise SceneError(
                f"fit: {name} = {show(getattr(scene, name))} is not a number in "
                "the scene; only a constant can be fitted"
            )
    elif f.kind != "real":
        raise SceneError(
            f"fit: {name} is a {f.kind} field, not a real number; fittable: "
            f"{', '.join(fittable_fields(scene))}"
        )


def default_bounds(scene: Scene, name: str) -> tuple[float, float]:
    """The field's valid range clipped to [value/10, 10·value] (ordered for a negative
    value); an open end of the range, or the field it must stay below (h < R), is
    approached to a relative 1e-6. A value of 0 has no default: give the bounds."""
    _check_name(scene, name)
    f = FIELDS_BY_NAME[name]
    v = float(getattr(scene, name))
    if v == 0.0:
        raise SceneError(
            f"fit: {name} = 0 in the scene, so [value/10, 10·value] is empty; "
            f"give its bounds, e.g. {name}=(0, 1) (--bounds {name}=0:1)"
        )
    lo, hi = sorted((v / 10.0, v * 10.0))
    flo, fhi = (f.lo, f.hi) if f.kind == "real" else (0.0, math.inf)
    if f.below:
        fhi = min(fhi, float(getattr(scene, f.below)))
        hi_open = True
    else:
        hi_open = not f.hi_inclusive
    lo = max(
        lo, flo if f.lo_inclusive or not math.isfinite(flo) else flo + 1e-6 * max(abs(flo), abs(v))
    )
    hi = min(
        hi,
        fhi
        if not hi_open or not math.isfinite(fhi)
        else fhi * (1 - 1e-6)
        if fhi > 0
        else fhi - 1e-6 * abs(v),
    )
    return lo, hi


def physical_fit(scene: Scene, fit: Mapping) -> dict:
    """A physical scene's ``fit``: a physical input of :data:`~brake_mol.scene.physical.BACK`
    (``wear_coefficient``, ``lambda2`` in s/m, ``lambda3`` in 1/K, …) with its bounds in SI,
    as the scaled field and bounds the fit runs on (``in_si()`` reports it back in SI)."""
    from brake_mol.scene.physical import BACK, si_factor

    by_input = {name: field for field, (name, _) in BACK.items()}
    out = {}
    for name, b in fit.items():
        field = by_input.get(name)
        if field is None:
            out[name] = b
            continue
        factor = si_factor(scene.physical, field)[1]
        try:
            out[field] = None if b is None else tuple(float(x) / factor for x in b)
        except (TypeError, ValueError):
            out[field] = b  # refused below, by the field's own check
    return out


def fit_bounds(scene: Scene, fit: Any) -> dict[str, tuple[float, float]]:
    """``fit`` checked: ``{name: (lo, hi) or None}``, a list of names or one name (None /
    a name alone: :func:`default_bounds`). Each name must be a fittable field, lo < hi
    finite, and both ends valid values of the field in ``scene`` (a Scene made with each)."""
    if fit is None:
        raise SceneError("fit: give the fields to fit, e.g. fit={'lambda1': (0.05, 1.0)}")
    if isinstance(fit, str):
        fit = [fit]
    if not isinstance(fit, Mapping):
        try:
            fit = {name: None for name in fit}
        except TypeError:
            raise SceneError(
                f"fit = {show(fit)}: must be a dict {{name: (lo, hi)}} or a list of names"
            ) from None
    if not fit:
        raise SceneError("fit: no fields given; e.g. fit={'lambda1': (0.05, 1.0)}")
    if getattr(scene, "physical", None) is not None:
        fit = physical_fit(scene, fit)
    out: dict[str, tuple[float, float]] = {}
    for name, b in fit.items():
        _check_name(scene, name)
        if b is None:
            out[name] = default_bounds(scene, name)
            continue
        try:
            lo, hi = (float(x) for x in b)
        except (TypeError, ValueError):
            raise SceneError(
                f"fit: {name} bounds = {show(b)}: must be (lo, hi), two numbers"
            ) from None
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise SceneError(f"fit: {name} bounds ({lo:g}, {hi:g}): must be finite")
        if not lo < hi:
            raise SceneError(f"fit: {name} bounds ({lo:g}, {hi:g}): need lo < hi")
        for end in (lo, hi):
            try:
                scene.replace(**{name: end})
            except SceneError as exc:
                raise SceneError(f"fit: {name} bounds ({lo:g}, {hi:g}): {exc}") from None
        out[name] = (lo, hi)
    return out


# ---------------------------------------------------------------------- identify
def _experiments(scene_or_experiments: Any, data: Any) -> list[tuple[Scene, Measurements]]:
    if isinstance(scene_or_experiments, Scene):
        if data is None:
            raise SceneError("identify(scene, data, fit=...): data (Measurements) missing")
        pairs = [(scene_or_experiments, data)]
    else:
        if data is not None:
            raise SceneError(
                "identify: give identify(scene, data, ...) or identify([(scene, "
                "data), ...], ...), not a list and data"
            )
        try:
            pairs = [tuple(p) for p in scene_or_experiments]
        except TypeError:
            raise SceneError(
                f"identify: expected a Scene or a list of (scene, data) pairs, "
                f"got {type(scene_or_experiments).__name__}"
            ) from None
        if not pairs:
            raise SceneError("identify: an empty list of experiments")
    for k, p in enumerate(pairs):
        if len(p) != 2:
            raise SceneError(f"identify: experiment {k + 1} must be a (scene, data) pair")
        if not isinstance(p[0], Scene):
            raise SceneError(
                f"identify: experiment {k + 1}: the scene must be a "
                f"brake_mol.Scene, got {type(p[0]).__name__}"
            )
        if not isinstance(p[1], Measurements):
            raise SceneError(
                f"identify: experiment {k + 1}: data must be brake_mol."
                f"Measurements, got {type(p[1]).__name__}"
            )
    # SI measurements of a physical scene: in its scaled variables (Measurements.to_scaled)
    return [(sc, d.to_scaled(sc)) for sc, d in pairs]


# ---------------------------------------------------------------------- command line
def parse_fit(scene: Scene, names: str, bounds: Sequence[str] = ()) -> dict:
    """The ``fit`` of ``brake-mol identify``: ``--fit lambda1,lambda3`` and ``--bounds
    lambda1=0.1:1`` (repeatable; a field without one gets :func:`default_bounds`), checked
    as :func:`fit_bounds` checks them."""
    given = [n.strip() for n in names.split(",") if n.strip()]
    if not given:
        raise SceneError(f"--fit {names!r}: no field names; e.g. --fit lambda1,lambda3")
    seen: set[str] = set()
    for n in given:
        if n in seen:
            raise SceneError(f"--fit {names}: {n} given twice")
        seen.add(n)
    fit: dict[str, Any] = {n: None for n in given}
    for item in bounds:
        if "=" not in item or ":" not in item.split("=", 1)[1]:
            raise SceneError(
                f"--bounds {item!r}: expected NAME=LO:HI, e.g. --bounds lambda1=0.05:1"
            )
        name, rng = (x.strip() for x in item.split("=", 1))
        if name not in fit:
            raise SceneError(
                f"--bounds {item}: {name} is not in --fit {names}{suggest(name, given)}"
            )
        try:
            lo, hi = (float(x) for x in rng.split(":"))
        except ValueError:
            raise SceneError(f"--bounds {item!r}: expected NAME=LO:HI with two numbers") from None
        fit[name] = (lo, hi)
    return fit_bounds(scene, fit)
