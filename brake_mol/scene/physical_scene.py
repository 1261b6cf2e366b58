"""A physical scene's construction and changes: :meth:`Scene.from_physical
<brake_mol.Scene.from_physical>` and what ``Scene.replace`` does with a derived field
(:mod:`brake_mol.scene.physical` holds the brake and its scales)."""

from __future__ import annotations

from typing import Any

from brake_mol.errors import SceneError
from brake_mol.scene.physical import BACK, DERIVED, QUANTITIES, PhysicalBrake, si_factor

__all__ = ["scene_from_physical", "physical_changes"]


def scene_from_physical(cls: type, inputs: dict[str, Any]) -> Any:
    """:meth:`Scene.from_physical <brake_mol.Scene.from_physical>`: the brake's inputs split
    from the other scene fields, the scaled fields derived."""
    from brake_mol.scene.fields import FIELDS, suggest

    names = set(QUANTITIES) | {"force_t", "force_values"}
    rest = {k: v for k, v in inputs.items() if k not in names}
    brake = PhysicalBrake.from_inputs(
        str(rest.get("wheel_model", "none")), **{k: v for k, v in inputs.items() if k in names}
    )
    fields = [f.name for f in FIELDS if f.name != "physical"]
    for k in rest:
        if k not in fields:
            raise SceneError(
                f"from_physical: {k!r} is neither a physical quantity nor a scene field"
                f"{suggest(k, sorted(names) + fields)}; the quantities: {', '.join(QUANTITIES)}"
            )
    clash = sorted(set(rest) & set(DERIVED))
    if clash:
        raise SceneError(
            f"{clash[0]}: set by the physical quantities (Scene.from_physical derives it); "
            "give the physical input instead"
        )
    return cls(**{**brake.scene_fields(), **rest, "physical": brake})


def physical_changes(scene: Any, changes: dict[str, Any]) -> dict[str, Any]:
    """``changes`` of a physical scene's ``replace``: the derived fields of
    :data:`~brake_mol.scene.physical.BACK` turned into physical inputs, the others refused."""
    from brake_mol.scene.fields import show

    brake = changes.get("physical", scene.physical)
    derived = [k for k in changes if k in DERIVED]
    wheel_model = str(changes.get("wheel_model", scene.wheel_model))
    if "wheel_model" in changes and "physical" not in changes:  # the wheel's inputs needed?
        brake = brake.replace(wheel_model)
        changes = {**changes, "physical": brake}
    if not derived:
        return changes
    bad = [k for k in derived if k not in BACK]
    if bad:
        raise SceneError(
            f"{bad[0]}: derived from the physical description of this scene; change it "
            "with scene.with_physical(...) or drop the description with physical=None"
        )
    inputs = {}
    for k in derived:
        v = changes[k]
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            raise SceneError(
                f"{k} = {show(v)}: a physical scene takes a number here (or use with_physical)"
            )
        name, factor = si_factor(brake, k)
        inputs[name] = float(v) * factor
    brake = brake.replace(wheel_model, **inputs)
    rest = {k: v for k, v in changes.items() if k not in derived}
    # the scaled values exactly as given (the round trip through SI would round them:
    # t_end = 60 became 59.99999999999999), the physical inputs within one rounding of them
    return {**rest, **{k: float(changes[k]) for k in derived}, "physical": brake}
