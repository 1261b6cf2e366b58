"""What a derivative is taken with respect to (issue 39): a scene's real fields, or, on a
physical scene, its SI inputs, each with the scale its sensitivity is normalised by and the
perturbed scenes its parameter derivative ∂F/∂θ is differenced from.

A sensitivity is carried normalised, s_k = θ̂_k ∂y/∂θ_k with θ̂_k = |θ_k| (1 where θ_k = 0),
so that it has the units of the state and the state's absolute tolerances serve it too.
∂F/∂θ_k (the residual's explicit dependence) is a central difference of the residuals of the
scenes at θ_k ± Δ, Δ = :data:`RELATIVE_STEP` · θ̂_k: its error, ~Δ² ∂³F/∂θ³ + eps |F|/Δ,
is ~1e-10 of the residual's terms, far below any tolerance a run is asked for. A parameter
at a bound of its valid range (γ = 1, α = 0 where it must stay ≥ 0) takes the one-sided
second-order stencil instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from brake_mol.errors import SceneError

__all__ = ["Parameter", "parameters", "default_wrt", "RELATIVE_STEP", "DEFAULT_WRT"]

#: Δθ/θ̂ of the parameter differences (module docstring).
RELATIVE_STEP = 1e-5
#: What a derivative is taken with respect to when nothing is asked: the applied force, the
#: initial speed, the wheel's inertia (a physical brake's wheel mass when its inertia is
#: derived from it) and the friction law's level.
DEFAULT_WRT = {
    "scaled": ("p_star", "omega0", "J", "lambda1"),
    "physical": ("force", "omega0", "inertia", "lambda1"),
}


def default_wrt(scene) -> tuple[str, ...]:
    """:data:`DEFAULT_WRT` for ``scene`` (``wheel_mass`` in place of a derived inertia)."""
    if getattr(scene, "physical", None) is None:
        return DEFAULT_WRT["scaled"]
    given = scene.physical.values.get("inertia", 0.0)
    return tuple(
        "wheel_mass" if (n == "inertia" and not given) else n for n in DEFAULT_WRT["physical"]
    )


#: The scene fields' kinds that can be a number to differentiate by (a force or a device
#: temperature given as one number, the clamp's exchange coefficient).
NUMERIC = ("real", "force", "temperature", "exchange")
#: Physical inputs whose 0 (or the sentinel) means "derived from the others" (their value is
#: not an input to move): what each then comes from.
DERIVED_WHEN_UNSET = {
    "area": "width × height",
    "second_moment": "width · height³ / 12",
    "inertia": "½ wheel_mass · wheel_radius²",
    "wheel_thickness": "0.1 wheel_radius",
    "device_temperature": "temperature",
    "ambient_temperature": "temperature",
    "stop_omega": "1e-4 omega0",
    "eps": "1e-3 arm · omega0",
    "patch_radius": "√(area/π)",
    "contact_stiffness": "the beam's axial stiffness E · area / length",
    "gamma": "the effusivity split of beam and wheel",
}
#: Stencils (offsets in Δ, weights) of a first derivative, second order.
CENTRAL = ((1.0, -1.0), (0.5, -0.5))
BACKWARD = ((0.0, -1.0, -2.0), (1.5, -2.0, 0.5))
FORWARD = ((0.0, 1.0, 2.0), (-1.5, 2.0, -0.5))


@dataclass(frozen=True)
class Parameter:
    """One parameter θ_k: its name, value, normalising scale θ̂_k, kind (``"field"`` of the
    scene or ``"physical"`` input in SI), its unit, and the perturbed scenes of its stencil.

    Attributes
    ----------
    offsets, weights : tuple of float
        The stencil: ∂F/∂θ · θ̂ ≈ Σ w_j F(θ + o_j Δ) / h, Δ = h θ̂ (an offset 0 is the scene
        itself).
    scenes : tuple of Scene
        The scene at each offset (None at offset 0).
    """

    name: str
    value: float
    scale: float
    kind: str
    unit: str
    offsets: tuple[float, ...]
    weights: tuple[float, ...]
    scenes: tuple

    @property
    def step(self) -> float:
        """Δθ of the stencil, in the parameter's own units."""
        return RELATIVE_STEP * self.scale


def _physical_value(scene, name: str) -> float:
    from brake_mol.scene.physical_inputs import AXIAL

    v = scene.physical.values.get(name)
    unset = (
        v is None
        or (isinstance(v, float) and math.isnan(v))
        or (name == "contact_stiffness" and v == AXIAL)
        or (name in DERIVED_WHEN_UNSET and name != "contact_stiffness" and v == 0)
    )
    if unset and name in DERIVED_WHEN_UNSET:
        raise SceneError(
            f"wrt: the physical input {name!r} is not given: it is derived "
            f"({DERIVED_WHEN_UNSET[name]}); give it a value in the scene, or differentiate "
            "the inputs it comes from"
        )
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise SceneError(
            f"wrt: the physical input {name!r} is {v!r}, not a number: only a real input "
            "can be differentiated (a force table: differentiate a scaled field instead)"
        ) from None
    return v


def _perturbed(scene, kind: str, name: str, value: float):
    if kind == "physical":
        return scene.with_physical(**{name: value})
    return scene.replace(**{name: value})


def parameters(scene, wrt, fields: bool = False) -> list[Parameter]:
    """The :class:`Parameter` of each name in ``wrt`` (a name or a sequence of names).

    On a physical scene a name of :data:`brake_mol.scene.physical.QUANTITIES` is the SI
    input (unless ``fields``: the scaled field of that name, as a fit varies it); any other
    name is a real field of the scene (:data:`brake_mol.scene.fields.FIELDS`).

    Raises
    ------
    SceneError
        An unknown name (with the valid ones), a repeated one, a field that is not a real
        number here (a p_star function, an integer mesh size), or one whose neighbourhood is
        outside its valid range on both sides.
    """
    from brake_mol.scene.fields import FIELDS_BY_NAME, unknown_field_message
    from brake_mol.scene.physical import QUANTITIES

    names = (wrt,) if isinstance(wrt, str) else tuple(wrt)
    if not names:
        raise SceneError("wrt: no parameter given (name at least one scene field)")
    seen = set()
    out = []
    physical = getattr(scene, "physical", None) is not None
    for name in names:
        if not isinstance(name, str):
            raise SceneError(f"wrt: {name!r} is not a field name (a string)")
        if name in seen:
            raise SceneError(f"wrt: {name!r} is given twice")
        seen.add(name)
        if physical and name in QUANTITIES and not (fields and name in FIELDS_BY_NAME):
            kind, unit = "physical", QUANTITIES[name][0] or "1"
            value = _physical_value(scene, name)
        else:
            f = FIELDS_BY_NAME.get(name)
            if f is None:
                valid = [n for n, g in FIELDS_BY_NAME.items() if g.kind in NUMERIC]
                if physical:
                    valid = sorted(QUANTITIES) + valid
                raise SceneError("wrt: " + unknown_field_message(name, valid))
            value = getattr(scene, name)
            if (
                f.kind not in NUMERIC
                or isinstance(value, bool)
                or not isinstance(value, (int, float))
            ):
                raise SceneError(
                    f"wrt: {name} = {value!r} is not a real number here (kind {f.kind!r}): only "
                    "a real field can be differentiated"
                )
            kind, unit = "field", "scaled"
            value = float(value)
        if not math.isfinite(value):
            raise SceneError(f"wrt: {name} = {value!r} is not finite")
        scale = abs(value) if value != 0.0 else 1.0
        out.append(_stencil(scene, kind, name, value, scale, unit))
    return out


def _stencil(scene, kind, name, value, scale, unit) -> Parameter:
    delta = RELATIVE_STEP * scale
    problems = []
    for offsets, weights in (CENTRAL, BACKWARD, FORWARD):
        try:
            scenes = tuple(
                None if o == 0.0 else _perturbed(scene, kind, name, value + o * delta)
                for o in offsets
            )
        except SceneError as exc:
            problems.append(str(exc))
            continue
        return Parameter(name, value, scale, kind, unit, offsets, weights, scenes)
    raise SceneError(
        f"wrt: {name} = {value!r} cannot be moved by ±{delta:.3g} either way: " + problems[0]
    )
