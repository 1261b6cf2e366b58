"""A run's options, checked once: :func:`make_spec` turns ``simulate(scene, method,
**options)`` into an immutable :class:`RunSpec` (every option of the method, its value
checked and its default filled, the friction treatment resolved, the wheel's path chosen)
that the runners receive and the Solution records in full (``sol.options``:
``bm.simulate(sol.scene, sol.method, **sol.options)`` repeats the run).

Nothing downstream checks an option again.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.solvers.options import OPTIONS, WHEEL_OPTIONS, validate
from brake_mol.solvers.registry import (
    COUPLINGS,
    check_capabilities,
    method_info,
    options_of,
    resolve_friction,
)

__all__ = ["SaveAt", "RunSpec", "make_spec"]


@dataclass(frozen=True)
class SaveAt:
    """What a run saves.

    Attributes
    ----------
    t_eval : tuple of float or None
        Output times (interpolated; None: every internal step, or every ``save_every``-th
        step of the fixed-step scheme).
    fields : bool
        Keep the beam fields u(x, t), θ(x, t).
    energy : bool
        Carry the work quadratures of the energy balance (SPEC §8).
    n_field_times : int
        Field snapshots when saving every step.
    save_every : int or None
        The fixed-step scheme saves every this many steps (None: its choice).
    """

    t_eval: tuple[float, ...] | None = None
    fields: bool = True
    energy: bool = True
    n_field_times: int = 501
    save_every: int | None = None

    @property
    def times(self) -> np.ndarray | None:
        return None if self.t_eval is None else np.array(self.t_eval, dtype=float)


@dataclass(frozen=True)
class RunSpec:
    """One run's checked options.

    Attributes
    ----------
    method : str
        A key of :data:`~brake_mol.solvers.registry.METHODS`.
    friction : str
        The friction treatment solved (``"auto"`` resolved): a key of
        :data:`~brake_mol.solvers.registry.FRICTIONS`.
    wheel : str
        The wheel temperature computed: ``"none"``, ``"lumped"`` or ``"field"``.
    coupling : str or None
        For ``wheel = "field"``: a key of :data:`~brake_mol.solvers.registry.COUPLINGS`.
    save : SaveAt
    solver : mapping
        The method's own options (``rtol``, ``atol``, … or ``dt``, ``slip_sign``, …; the
        exact inclusion's ``max_switches``, …), every one with its value.
    wheel_settings : mapping
        The wheel options of the coupling (``wheel_mesh``, ``wheel_resolution``, …).
    progress : Any
        The progress report (not part of the run's identity).
    """

    method: str
    friction: str
    wheel: str
    coupling: str | None
    save: SaveAt
    solver: Mapping[str, Any]
    wheel_settings: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    progress: Any = field(default=None, compare=False, repr=False)
    beam_model: str = "full"
    model_reason: str = ""

    def options(self) -> dict[str, Any]:
        """Every option of the run by name, as :func:`~brake_mol.simulate` takes them (the
        progress report left out): what ``sol.options`` holds."""
        out: dict[str, Any] = {}
        method_opts = options_of(self.method, self.friction)
        for name in method_opts:
            if name in self.solver:
                out[name] = self.solver[name]
            elif name in ("t_eval", "fields", "energy", "n_field_times", "save_every"):
                v = getattr(self.save, name)
                out[name] = list(v) if name == "t_eval" and v is not None else v
        out.update(self.wheel_settings)
        return out

    def wheel_options(self) -> dict[str, Any]:
        """The coupling's wheel options without their ``wheel_`` prefix (the keyword
        arguments of a coupling's system or after-run)."""
        return {
            k[len("wheel_") :]: v
            for k, v in self.wheel_settings.items()
            if k not in ("wheel", "wheel_coupling")
        }


def make_spec(method: str, scene, options: Mapping[str, Any]) -> RunSpec:
    """Check ``options`` of ``simulate(scene, method, **options)`` once and fill the
    defaults: the method, what it can solve (friction, drive, coupling), the option names it
    takes and every value (:mod:`.options`), the wheel's options against its coupling, and
    the scene's scales against double precision.

    Raises
    ------
    SceneError
        In one line naming the option (or field), its value and what is valid.
    """
    info = method_info(method)
    friction = resolve_friction(scene)
    given = validate(
        options_of(method, friction), _what(method, friction, info), scene, dict(options)
    )
    wheel_on = given.get("wheel", True)
    model = scene.wheel_model if wheel_on else "none"
    coupling = (
        given.get("wheel_coupling", OPTIONS["wheel_coupling"].default) if model == "field" else None
    )
    from brake_mol.analysis.model_choice import choose

    asked_fields = "fields" in options and bool(options["fields"])
    beam_model, model_reason = choose(scene, "fields" if asked_fields else "series")
    if beam_model != "full" and not info.adaptive or beam_model not in info.beam_models:
        if scene.beam_model == "auto":  # the method solves the full beam only
            beam_model = "full"
            model_reason = f"method {method!r} solves the full beam only ({model_reason})"
    check_capabilities(method, scene, coupling, beam_model)
    from brake_mol.physics.scales import extreme_scales

    extremes = extreme_scales(scene, uses_eps=info.adaptive and friction == "regularised")
    if extremes:
        raise SceneError(
            f"the scene has scales no integrator resolves in double precision: "
            f"{'; '.join(extremes)}"
        )
    wheel = {k: given[k] for k in WHEEL_OPTIONS if k in given}
    if wheel.get("wheel_resolution") is not None and wheel.get("wheel_mesh") is not None:
        raise SceneError("give wheel_mesh or wheel_resolution, not both")
    if coupling is not None:
        own = COUPLINGS[coupling].options
        wrong = [
            k for k in wheel if k not in own + ("wheel", "wheel_coupling") and wheel[k] is not None
        ]
        if wrong:
            able = [c for c, i in COUPLINGS.items() if wrong[0] in i.options]
            raise SceneError(
                f"{wrong[0]}: an option of the {' or '.join(able)} wheel "
                f"coupling, not of {coupling!r}"
            )
        wheel = {"wheel_coupling": coupling, **{k: given.get(k, OPTIONS[k].default) for k in own}}
    if not wheel_on:
        wheel = {"wheel": False}
    solver = {}
    save = {}
    for name in options_of(method, friction):
        value = given.get(name, OPTIONS[name].default)
        if OPTIONS[name].group in ("save", "save-fixed"):
            save[name] = value
        elif name != "progress":
            solver[name] = value
    _check_reach(scene, solver)
    t_eval = save.get("t_eval")
    at = SaveAt(
        t_eval=None if t_eval is None else tuple(float(x) for x in t_eval),
        fields=save.get("fields", True),
        energy=save.get("energy", True),
        n_field_times=save.get("n_field_times", 501),
        save_every=save.get("save_every"),
    )
    return RunSpec(
        method=method,
        friction=friction,
        wheel=model,
        coupling=coupling,
        save=at,
        solver=MappingProxyType(solver),
        wheel_settings=MappingProxyType(wheel),
        progress=given.get("progress"),
        beam_model=beam_model,
        model_reason=model_reason,
    )


def _check_reach(scene, solver: Mapping[str, Any]) -> None:
    """Refuse a largest step that cannot reach ``t_end`` within ``max_steps`` steps: such a
    run would integrate until SUNDIALS gives up (minutes of steps) unless the wheel stopped
    before max_step × max_steps, and a run that must stop that early is a shorter t_end."""
    h, n = solver.get("max_step", 0.0), solver.get("max_steps")
    if h and n and scene.t_end / h > n:
        raise SceneError(
            f"max_step = {h:g} with max_steps = {n} reaches t = {h * n:g} at most, not "
            f"t_end = {scene.t_end:g}: give max_step >= {scene.t_end / n:g}, more "
            f"max_steps (>= {math.ceil(scene.t_end / h)}) or a shorter t_end"
        )


def _what(method: str, friction: str, info) -> str:
    if friction == "switching" and info.systems:
        return "the exact inclusion (friction='switching')"
    return f"method {method!r}"
