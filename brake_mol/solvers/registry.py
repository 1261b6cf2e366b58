"""The contract every time-integration method keeps, and the registry: methods, friction
treatments and wheel couplings, each one row.

A method is a function ``run(scene, spec) -> Solution`` (:func:`.sundials.run_sundials`,
:func:`.paper.simulate_paper`) taking a checked :class:`~.spec.RunSpec`, declared here by a
:class:`MethodInfo`: what it can solve (friction treatments, wheel drives, wheel couplings)
and the option groups it takes. The SUNDIALS methods integrate a *system*
(:class:`System`), one per friction treatment, with the one driver
(:func:`.driver.integrate`) and the treatment's event handler (:data:`FRICTIONS`); a wheel
coupling (:data:`COUPLINGS`) either wraps the system (θ_w in the state) or runs after the
mechanics. :func:`~brake_mol.simulate`, :func:`~brake_mol.stopping_time`, the CLI and the
option checks read only these tables: a new method, friction treatment or coupling is one
row here and its module.

Every method returns its :class:`~brake_mol.solution.result.Solution` through
:meth:`~brake_mol.solution.result.Solution.from_observations` (the columns of
:data:`~brake_mol.solution.schema.COLUMNS`, the statistics keys of
:data:`~brake_mol.solution.result.STATS_KEYS`, a status).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from brake_mol.errors import SceneError

__all__ = [
    "AttemptCounter",
    "MethodInfo",
    "FrictionInfo",
    "CouplingInfo",
    "METHODS",
    "FRICTIONS",
    "COUPLINGS",
    "System",
    "load",
    "method_info",
    "options_of",
    "resolve_friction",
    "check_capabilities",
    "check_options",
    "runner",
]


class System(Protocol):
    """What an adaptive method's system provides to the driver (:func:`.driver.integrate`)
    and the runner (:mod:`.sundials`): IDA :class:`.ida.IDASystem`, the exact inclusion's
    :class:`.switching.SwitchingSystem` (which adds the friction modes the
    :class:`.switching.StickSlip` handler reads, and ``consistent_yp``/``restart``), CVODE
    :class:`.cvode.CVODESystem`, the monolithic wheel coupling's
    :class:`.monolithic.MonolithicSystem` around either IDA system.

    The state vector's slot 0 is ω for a free wheel and the drive's work for a prescribed
    speed (:mod:`brake_mol.physics.contact`); read ω through :meth:`omega`.
    """

    scene: Any

    def make_solver(
        self,
        *,
        rtol: float,
        atol: float | None,
        linsolver: str,
        max_step: float,
        first_step: float,
        max_order: int,
        max_steps: int,
    ) -> Any:
        """A scikit-sundae solver whose first root function is the terminal stop."""

    def start(self, solver: Any) -> np.ndarray:
        """Initialise ``solver`` at t = 0 with a consistent state; return y(0)."""

    def omega(self, t: float, y: np.ndarray) -> float:
        """The wheel speed at (t, y)."""

    def observe(self, t: float, y: np.ndarray) -> np.ndarray:
        """One row of :data:`~brake_mol.solution.schema.COLUMNS`."""

    def fields(self, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, θ) at the beam nodes."""

    def stats(self, solver: Any) -> dict:
        """Counters, with the keys of :data:`~brake_mol.solution.result.STATS_KEYS` that a system
        can know (steps, rejected_steps, function_evals, jacobian_evals, linear_solves)."""


class AttemptCounter:
    """Counts IDA/CVODE step attempts from the times of the f/F calls: a new t is a new
    attempt, a t earlier than the last attempt's is a retry after an error-test or
    convergence failure (scikit-sundae does not report these counters)."""

    attempts = rejected = 0
    last_t = 0.0

    def count(self, t: float) -> None:
        if t != self.last_t:
            if t < self.last_t:
                self.rejected += 1
            self.attempts += 1
            self.last_t = t


@dataclass(frozen=True)
class MethodInfo:
    """A registered method: its runner, what it solves and which options it takes.

    Attributes
    ----------
    name, summary : str
    run : str
        ``"module:function"`` of the runner, ``run(scene, spec) -> Solution`` (imported on
        first use).
    systems : dict
        For a SUNDIALS method: ``"module:Class"`` of the :class:`System` it integrates, by
        friction treatment (a treatment absent here is refused). The fixed-step scheme
        has none: ``frictions`` says what it solves.
    frictions : tuple of str
        Scene ``friction`` values it solves (after ``"auto"`` is resolved).
    drives : tuple of str
        ``"free"`` (J ω' = −hF, (2.22)) and/or ``"prescribed"`` (``scene.omega_prescribed``).
    couplings : tuple of str
        Wheel-temperature couplings (:data:`COUPLINGS`) for ``wheel_model = "field"``.
    groups : tuple of str
        The option groups (:data:`brake_mol.solvers.options.OPTIONS`) it takes; a friction
        treatment adds its own (:data:`FRICTIONS`).
    adaptive : bool
        Error-controlled (``rtol``/``atol``, outputs at ``t_eval``, progress while it runs);
        False for a fixed-step method (``dt``, ``save_every``).
    """

    name: str
    summary: str
    run: str
    frictions: tuple[str, ...]
    drives: tuple[str, ...]
    couplings: tuple[str, ...]
    groups: tuple[str, ...]
    systems: tuple[tuple[str, str], ...] = ()
    adaptive: bool = True
    reduced: tuple[tuple[str, str], ...] = ()

    @property
    def beam_models(self) -> tuple[str, ...]:
        """The beam models it solves: the full FEM beam, and its ``reduced`` systems'."""
        return ("full",) + tuple(m for m, _ in self.reduced)

    @property
    def options(self) -> tuple[str, ...]:
        """The options it takes with the regularised sign (the exact inclusion adds its
        own: :func:`options_of`)."""
        return options_of(self.name, "regularised")

    def system(self, friction: str) -> str:
        return dict(self.systems)[friction]


@dataclass(frozen=True)
class FrictionInfo:
    """A treatment of the Coulomb inclusion (2.20)–(2.22) in the SUNDIALS methods: the event
    handler of the one driver (:func:`brake_mol.solvers.driver.integrate`) and the option
    groups it adds."""

    name: str
    summary: str
    handler: str
    groups: tuple[str, ...] = ()


@dataclass(frozen=True)
class CouplingInfo:
    """A way of computing the wheel's temperature field (``wheel_model = "field"``).

    ``system``: ``"module:function"`` making the SUNDIALS system with θ_w in the state
    (``factory(scene, energy=, mechanics=, **wheel options)``); ``after``: the function run
    on the mechanics' Solution instead (``after(sol, spec) -> WheelResult``). ``drives``: the
    wheel drives it takes.
    """

    name: str
    summary: str
    system: str = ""
    after: str = ""
    drives: tuple[str, ...] = ("free", "prescribed")
    options: tuple[str, ...] = ()


_SUNDIALS = "brake_mol.solvers.sundials:run_sundials"

#: The methods, by name (the ``method`` argument of :func:`~brake_mol.simulate`).
METHODS: dict[str, MethodInfo] = {
    "ida": MethodInfo(
        "ida",
        "SUNDIALS IDA on the residual form (variable-step BDF), regularised friction "
        "or the exact stick-slip inclusion",
        _SUNDIALS,
        frictions=("regularised", "switching"),
        drives=("free", "prescribed"),
        couplings=("staggered", "monolithic"),
        groups=("adaptive", "save", "run"),
        systems=(
            ("regularised", "brake_mol.solvers.ida:IDASystem"),
            ("switching", "brake_mol.solvers.switching:SwitchingSystem"),
        ),
        reduced=(
            ("modal", "brake_mol.solvers.modal:modal_system"),
            ("quasi-static", "brake_mol.solvers.quasi_static:QuasiStaticSystem"),
        ),
    ),
    "cvode": MethodInfo(
        "cvode",
        "SUNDIALS CVODE (BDF) on the modal explicit form, regularised friction",
        _SUNDIALS,
        frictions=("regularised",),
        drives=("free", "prescribed"),
        couplings=("staggered",),
        groups=("adaptive", "save", "run"),
        systems=(("regularised", "brake_mol.solvers.cvode:CVODESystem"),),
    ),
    "paper": MethodInfo(
        "paper",
        "the paper's fixed-step scheme (4.1)-(4.7), exact sign of the slip",
        "brake_mol.solvers.paper:simulate_paper",
        frictions=("regularised",),
        drives=("free", "prescribed"),
        couplings=("staggered",),
        groups=("fixed", "save-fixed", "run"),
        adaptive=False,
    ),
}

#: The friction treatments of the SUNDIALS methods, by ``scene.friction``.
FRICTIONS: dict[str, FrictionInfo] = {
    "regularised": FrictionInfo(
        "regularised",
        "the smoothed sign sgn_ε (scene.eps, scene.regularization); the one root is the stop",
        "brake_mol.solvers.driver:TerminalStop.for_run",
    ),
    "switching": FrictionInfo(
        "switching",
        "the exact inclusion by event-driven stick/slip mode switching",
        "brake_mol.solvers.switching:StickSlip.for_run",
        groups=("switching",),
    ),
}

#: The wheel-field couplings, by the ``wheel_coupling`` option.
COUPLINGS: dict[str, CouplingInfo] = {
    "staggered": CouplingInfo(
        "staggered",
        "the field after the mechanics, from the recorded P_f, u(0), ω",
        after="brake_mol.wheel.coupling:wheel_field_after",
        options=(
            "wheel_mesh",
            "wheel_resolution",
            "wheel_dt",
            "wheel_integrator",
            "wheel_snapshots",
        ),
    ),
    "monolithic": CouplingInfo(
        "monolithic",
        "θ_w in IDA's state (in the wheel's eigenmodes or as nodal values)",
        system="brake_mol.solvers.monolithic:monolithic_system",
        drives=("free",),
        options=("wheel_mesh", "wheel_resolution", "wheel_basis", "wheel_snapshots"),
    ),
}


def options_of(method: str, friction: str = "regularised") -> tuple[str, ...]:
    """The options ``method`` takes with the friction treatment ``friction`` (the wheel
    options of :func:`~brake_mol.simulate` aside)."""
    from brake_mol.solvers.options import GROUPS

    info = method_info(method)
    groups = info.groups + (
        FRICTIONS[friction].groups if info.systems and friction in FRICTIONS else ()
    )
    return tuple(dict.fromkeys(n for g in groups for n in GROUPS.get(g, ())))


def method_info(method: str) -> MethodInfo:
    """The registry entry of ``method``; an unknown name raises :class:`SceneError`."""
    if not isinstance(method, str) or method not in METHODS:
        raise SceneError(f"method = {method!r}: must be one of {', '.join(map(repr, METHODS))}")
    return METHODS[method]


def resolve_friction(scene) -> str:
    """The friction treatment a plain simulation solves: ``"auto"`` is the regularised sign
    (stop-time queries resolve it themselves: :func:`brake_mol.solvers.stop_time_scene`)."""
    return "regularised" if scene.friction == "auto" else scene.friction


def check_capabilities(
    method: str, scene, coupling: str | None = None, beam_model: str = "full"
) -> MethodInfo:
    """Refuse a scene the method cannot solve, in one line naming the field and the choice."""
    info = method_info(method)
    if beam_model not in info.beam_models:
        able = [m for m, i in METHODS.items() if beam_model in i.beam_models]
        raise SceneError(
            f"beam_model = {beam_model!r} runs with method {' or '.join(map(repr, able))}, "
            f"not {method!r} (which solves the full beam)"
        )
    if beam_model != "full" and coupling == "monolithic":
        raise SceneError(
            f"wheel_coupling = 'monolithic' puts the wheel in the full model's state; "
            f"beam_model = {beam_model!r} takes the staggered coupling"
        )
    friction = resolve_friction(scene)
    if friction not in info.frictions:
        able = [m for m, i in METHODS.items() if friction in i.frictions]
        extra = " (the scheme takes the exact sign of the slip itself)" if method == "paper" else ""
        raise SceneError(
            f"friction = {friction!r} (the exact stick-slip inclusion) runs with "
            f"method {' or '.join(map(repr, able))}, not {method!r}{extra}"
        )
    drive = "free" if scene.omega_prescribed is None else "prescribed"
    if drive not in info.drives:
        raise SceneError(f"omega_prescribed: method {method!r} has no prescribed-speed drive")
    if coupling is not None and coupling not in info.couplings:
        raise SceneError(
            f"wheel_coupling = {coupling!r} runs with method(s) "
            f"{', '.join(repr(m) for m, i in METHODS.items() if coupling in i.couplings)}"
            f", not {method!r}"
        )
    if coupling is not None and drive not in COUPLINGS[coupling].drives:
        raise SceneError(
            f"wheel_coupling = {coupling!r} needs a free wheel (omega_prescribed "
            "= None); the staggered coupling takes a prescribed speed"
        )
    return info


def check_options(method: str, scene, options: dict) -> dict:
    """Refuse options the method does not take (naming them, with a close match and the
    valid ones) and bad values (:mod:`.options`); return them normalised."""
    from brake_mol.solvers.options import validate

    friction = resolve_friction(scene)
    valid = options_of(method, friction)
    switching = friction == "switching" and bool(method_info(method).systems)
    what = "the exact inclusion (friction='switching')" if switching else f"method {method!r}"
    return validate(valid, what, scene, options)


def load(path: str) -> Any:
    """The object named by ``"module:name"`` (``name`` may be dotted: ``Class.method``),
    imported on first use: the registry imports no solver module, so a solver module may
    import this one."""
    import functools

    module, name = path.split(":")
    return functools.reduce(getattr, name.split("."), importlib.import_module(module))


def runner(method: str, scene=None) -> Callable[..., Any]:
    """The function that runs a checked spec of ``method``: ``run(scene, spec)``."""
    return load(method_info(method).run)
