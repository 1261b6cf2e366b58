"""The contract every time-integration method keeps, and the registry of methods.

A method is a function ``run(scene, **options) -> Solution`` (:func:`.paper.simulate_paper`,
:func:`.adaptive.simulate_adaptive`, :func:`.switching.simulate_switching`) declared here by
a :class:`MethodInfo`: what it can solve (friction treatments, wheel drives, wheel couplings)
and the options it takes. :func:`~brake_mol.simulate`, :func:`~brake_mol.stopping_time`,
the CLI and the option checks read the registry, so a new method is one entry here and one
module. The adaptive methods drive a *system* (:class:`System`) through SUNDIALS; a new
SUNDIALS formulation implements that protocol.

Every method returns its :class:`~brake_mol.solution.Solution` through
:meth:`~brake_mol.solution.Solution.from_observations` (the columns of
:data:`~brake_mol.solution.OBSERVATIONS`, the statistics keys of
:data:`~brake_mol.solution.STATS_KEYS`, a status).
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Callable, Protocol

import numpy as np

from ..errors import SceneError

__all__ = ["AttemptCounter", "MethodInfo", "METHODS", "System", "load", "method_info", "resolve_friction",
           "check_capabilities", "check_options", "runner"]


class System(Protocol):
    """What an adaptive method's system provides to the drivers of :mod:`.adaptive` and
    :mod:`.switching` (IDA: :class:`.ida.IDASystem`; CVODE: :class:`.cvode.CVODESystem`).

    The state vector's slot 0 is ω for a free wheel and the drive's work for a prescribed
    speed (:mod:`brake_mol.contact`); read ω through :meth:`omega`.
    """

    scene: Any

    def make_solver(self, *, rtol: float, atol: float | None, linsolver: str, max_step: float,
                    first_step: float, max_order: int, max_steps: int) -> Any:
        """A scikit-sundae solver whose first root function is the terminal stop."""

    def start(self, solver: Any) -> np.ndarray:
        """Initialise ``solver`` at t = 0 with a consistent state; return y(0)."""

    def omega(self, t: float, y: np.ndarray) -> float:
        """The wheel speed at (t, y)."""

    def observe(self, t: float, y: np.ndarray) -> np.ndarray:
        """One row of :data:`~brake_mol.solution.OBSERVATIONS`."""

    def fields(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, θ) at the beam nodes."""

    def stats(self, solver: Any) -> dict:
        """Counters, with the keys of :data:`~brake_mol.solution.STATS_KEYS` that a system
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
    """A registered method: its runner and capabilities.

    Attributes
    ----------
    name, summary : str
    run : str
        ``"module:function"`` of the runner (imported on first use).
    frictions : tuple of str
        Scene ``friction`` values it solves (after ``"auto"`` is resolved).
    drives : tuple of str
        ``"free"`` (J ω' = −hF, (2.22)) and/or ``"prescribed"`` (``scene.omega_prescribed``).
    couplings : tuple of str
        Wheel-temperature couplings for ``wheel_model = "field"``.
    options : tuple of str
        Keyword options the runner takes.
    fixed : dict
        Keyword arguments the registry passes (e.g. ``method="cvode"``).
    system : str
        ``"module:Class"`` of the :class:`System` an adaptive method drives ("" if none).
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
    options: tuple[str, ...]
    fixed: tuple[tuple[str, Any], ...] = ()
    system: str = ""
    adaptive: bool = True


_ADAPTIVE_OPTIONS = ("rtol", "atol", "t_eval", "fields", "energy", "max_steps", "max_step",
                     "max_order", "n_field_times", "progress")

#: The methods, by name (the ``method`` argument of :func:`~brake_mol.simulate`).
METHODS: dict[str, MethodInfo] = {
    "ida": MethodInfo(
        "ida", "SUNDIALS IDA on the residual form (variable-step BDF), regularised friction "
        "or the exact stick-slip inclusion", "brake_mol.solvers.adaptive:simulate_adaptive",
        frictions=("regularised", "switching"), drives=("free", "prescribed"),
        couplings=("staggered", "monolithic"),
        options=_ADAPTIVE_OPTIONS + ("linsolver", "first_step", "system_factory"),
        fixed=(("method", "ida"),), system="brake_mol.solvers.ida:IDASystem"),
    "cvode": MethodInfo(
        "cvode", "SUNDIALS CVODE (BDF) on the modal explicit form, regularised friction",
        "brake_mol.solvers.adaptive:simulate_adaptive", frictions=("regularised",),
        drives=("free", "prescribed"), couplings=("staggered",),
        options=_ADAPTIVE_OPTIONS + ("linsolver", "first_step"), fixed=(("method", "cvode"),),
        system="brake_mol.solvers.cvode:CVODESystem"),
    "paper": MethodInfo(
        "paper", "the paper's fixed-step scheme (4.1)-(4.7), exact sign of the slip",
        "brake_mol.solvers.paper:simulate_paper", frictions=("regularised",),
        drives=("free", "prescribed"), couplings=("staggered",),
        options=("dt", "slip_sign", "integral", "save_every", "fields", "progress",
                 "allow_unstable"),
        adaptive=False),
}

#: Options of the exact inclusion's runner (IDA with ``friction="switching"``).
SWITCHING_RUN = "brake_mol.solvers.switching:simulate_switching"
SWITCHING_OPTIONS = _ADAPTIVE_OPTIONS + ("max_switches", "zeno_window", "zeno_count")


def method_info(method: str) -> MethodInfo:
    """The registry entry of ``method``; an unknown name raises :class:`SceneError`."""
    if not isinstance(method, str) or method not in METHODS:
        raise SceneError(f"method = {method!r}: must be one of {', '.join(map(repr, METHODS))}")
    return METHODS[method]


def resolve_friction(scene) -> str:
    """The friction treatment a plain simulation solves: ``"auto"`` is the regularised sign
    (stop-time queries resolve it themselves: :func:`brake_mol.solvers.stop_time_scene`)."""
    return "regularised" if scene.friction == "auto" else scene.friction


def check_capabilities(method: str, scene, coupling: str | None = None) -> MethodInfo:
    """Refuse a scene the method cannot solve, in one line naming the field and the choice."""
    info = method_info(method)
    friction = resolve_friction(scene)
    if friction not in info.frictions:
        able = [m for m, i in METHODS.items() if friction in i.frictions]
        extra = (" (the scheme takes the exact sign of the slip itself)"
                 if method == "paper" else "")
        raise SceneError(f"friction = {friction!r} (the exact stick-slip inclusion) runs with "
                         f"method {' or '.join(map(repr, able))}, not {method!r}{extra}")
    drive = "free" if scene.omega_prescribed is None else "prescribed"
    if drive not in info.drives:
        raise SceneError(f"omega_prescribed: method {method!r} has no prescribed-speed drive")
    if coupling is not None and coupling not in info.couplings:
        raise SceneError(f"wheel_coupling = {coupling!r} runs with method(s) "
                         f"{', '.join(repr(m) for m, i in METHODS.items() if coupling in i.couplings)}"
                         f", not {method!r}")
    if coupling == "monolithic" and drive == "prescribed":
        raise SceneError("wheel_coupling = 'monolithic' needs a free wheel (omega_prescribed "
                         "= None); the staggered coupling takes a prescribed speed")
    return info


def check_options(method: str, scene, options: dict) -> dict:
    """Refuse options the method does not take (naming them, with a close match and the
    valid ones) and bad values (:mod:`.options`); return them normalised."""
    from .options import validate

    info = method_info(method)
    switching = method == "ida" and resolve_friction(scene) == "switching"
    valid = SWITCHING_OPTIONS if switching else info.options
    what = "the exact inclusion (friction='switching')" if switching else f"method {method!r}"
    return validate(valid, what, scene, options)


def load(path: str) -> Any:
    """The object named by ``"module:name"`` (imported on first use: the registry imports
    no solver module, so a solver module may import this one)."""
    module, name = path.split(":")
    return getattr(importlib.import_module(module), name)


def runner(method: str, scene) -> Callable[..., Any]:
    """The function that runs ``scene`` with ``method`` (keyword options bound)."""
    info = method_info(method)
    path = SWITCHING_RUN if (method == "ida" and resolve_friction(scene) == "switching") \
        else info.run
    fn = load(path)
    fixed = dict(info.fixed) if path == info.run else {}
    if not fixed:
        return fn
    return lambda sc, **opts: fn(sc, **fixed, **opts)
