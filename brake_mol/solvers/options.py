"""The options of the methods and of :func:`~brake_mol.simulate`, declared once: meaning,
check, default, group and command-line flag.

The groups: ``adaptive`` (IDA and CVODE), ``switching`` (the exact inclusion adds them),
``fixed`` (the paper's scheme), ``save`` / ``save-fixed`` (what is saved: the save-at part
of a :class:`~.spec.RunSpec`), ``wheel`` (the wheel temperature, every method) and ``run``.
Which method takes which group is the registry's (:func:`.registry.options_of`).

:func:`validate` checks a call's options before any work: an unknown name is refused with a
close-match suggestion and the list of the method's options, a bad value with one line naming
the option, the value and the valid range or choices. :func:`.spec.make_spec` fills the
defaults; the CLI's flags (:func:`brake_mol.cli.parser.build_parser`) and the docstring of
:func:`~brake_mol.simulate` are made from these declarations.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from brake_mol.errors import SceneError
from brake_mol.solvers.option_checks import (
    _atol,
    _choice,
    _dt,
    _flag,
    _integer,
    _max_step,
    _progress,
    _real,
    _snapshots,
    _t_eval,
    _wheel_mesh,
)

__all__ = [
    "Option",
    "OptionSpec",
    "OPTIONS",
    "WHEEL_OPTIONS",
    "validate",
    "check_value",
    "options_doc",
]


@dataclass(frozen=True)
class Option:
    """One option: what it is, what values it takes, its default and where it is given.

    Attributes
    ----------
    name, meaning : str
    check : callable
        ``check(value, scene) -> value`` (normalised) or raises :class:`SceneError`.
    default : Any
        Its value when not given (None: none, or chosen by the method: ``save_every``,
        ``wheel_integrator``).
    group : str
        ``adaptive``, ``switching``, ``fixed``, ``save``, ``save-fixed``, ``wheel``, ``run``.
    flag : str
        Its command-line flag ("" if none), with ``flag_type`` (a parser of the text) and
        ``choices``.
    commands : tuple of str
        The CLI commands that have the flag.
    """

    name: str
    meaning: str
    check: Callable[[Any, Any], Any]
    default: Any = None
    group: str = "run"
    flag: str = ""
    flag_type: Callable[[str], Any] | None = None
    choices: tuple[str, ...] = ()
    commands: tuple[str, ...] = ("run", "stop-time", "sweep", "identify")


OptionSpec = Option  # the name of earlier versions


#: Environment variable: a factor on the rtol every adaptive run hands to SUNDIALS.
RTOL_FACTOR_VARIABLE = "BRAKE_MOL_RTOL_FACTOR"


def solver_rtol(rtol: float) -> float:
    """The rtol handed to SUNDIALS: ``rtol`` × ``$BRAKE_MOL_RTOL_FACTOR`` (default 1).

    A deliberate perturbation for reproducibility checks (.ci/run's ``perturbed``
    configuration sets 0.7): every adaptive run then takes another step sequence, as another
    install or CPU would, while the options a Solution reports stay as asked. A number that
    only holds at one step sequence fails the numerical-reference tests under it."""
    import os

    raw = os.environ.get(RTOL_FACTOR_VARIABLE, "")
    if not raw:
        return rtol
    try:
        f = float(raw)
    except ValueError:
        f = math.nan
    if not 0.1 <= f <= 10.0:
        raise SceneError(
            f"{RTOL_FACTOR_VARIABLE} = {raw!r}: must be a number in [0.1, 10] "
            "(a factor on every rtol; unset it for the tolerances as asked)"
        )
    return rtol * f


_FIELD = ("run",)
_SPECS = [
    Option(
        "rtol",
        "relative tolerance of the adaptive methods (above 1e-4 the stick-slip is "
        "under-resolved: measured energy balance off by 0.02-8 at rtol 3e-4-1e-3, T* 17 % "
        "off at 1e-2)",
        _real("rtol", 1e-13, 1e-4),
        1e-6,
        "adaptive",
        "--rtol",
        float,
    ),
    Option(
        "atol",
        "absolute tolerance of every unknown (None: rtol x its typical size)",
        _atol,
        None,
        "adaptive",
        "--atol",
        float,
    ),
    Option(
        "linsolver",
        "IDA's linear solver (auto: band, or GMRES with the wheel in the state)",
        _choice("linsolver", ("auto", "band", "sparse", "gmres")),
        "auto",
        "adaptive",
    ),
    Option(
        "max_steps",
        "steps allowed: internal steps (ida, cvode; a ringing beam's run ends early when its "
        "projected steps pass it), or steps of dt to t_end (paper, refused before it starts)",
        _integer("max_steps", 1),
        2_000_000,
        "adaptive",
        "--max-steps",
        int,
        (),
        ("run", "stop-time", "sweep"),
    ),
    Option("max_step", "largest step (0: unbounded)", _max_step, 0.0, "adaptive"),
    Option("first_step", "first step (0: automatic)", _real("first_step", 0.0), 0.0, "adaptive"),
    Option("max_order", "highest BDF order", _integer("max_order", 1, 5), 5, "adaptive"),
    Option("t_eval", "output times (interpolated; default every step)", _t_eval, None, "save"),
    Option("fields", "keep the beam fields u(x,t), theta(x,t)", _flag("fields"), True, "save"),
    Option(
        "energy", "carry the work quadratures of the energy balance", _flag("energy"), True, "save"
    ),
    Option(
        "n_field_times",
        "field snapshots when saving every step",
        _integer("n_field_times", 2),
        501,
        "save",
    ),
    Option(
        "max_switches",
        "stick/slip switches allowed",
        _integer("max_switches", 1),
        1_000_000,
        "switching",
    ),
    Option(
        "zeno_window",
        "Zeno guard: a switch this soon after the last one counts",
        _real("zeno_window", 0.0, lo_open=True),
        1e-9,
        "switching",
    ),
    Option(
        "zeno_count",
        "Zeno guard: this many counted switches raise",
        _integer("zeno_count", 1),
        50,
        "switching",
    ),
    Option("dt", "time step of the paper's scheme", _dt, 1e-3, "fixed", "--dt", float),
    Option("max_steps", "steps of dt allowed", _integer("max_steps", 1), 2_000_000, "fixed"),
    Option(
        "slip_sign",
        "the paper scheme's friction direction: sgn(s) kept, or +1 (the paper's)",
        _choice("slip_sign", ("kept", "paper")),
        "kept",
        "fixed",
        "--slip-sign",
        str,
        ("kept", "paper"),
    ),
    Option(
        "integral",
        "the paper scheme's integral of theta",
        _choice("integral", ("exact", "right")),
        "exact",
        "fixed",
    ),
    Option(
        "allow_unstable",
        "run the paper scheme at a step above its stability limit (to watch it blow up)",
        _flag("allow_unstable"),
        False,
        "fixed",
        flag="--allow-unstable",
        flag_type=bool,
        commands=("run", "stop-time"),
    ),
    Option(
        "fields", "keep the beam fields u(x,t), theta(x,t)", _flag("fields"), True, "save-fixed"
    ),
    Option(
        "save_every",
        "the paper scheme saves every this many steps (None: about 1000 rows)",
        lambda v, s: None if v is None else _integer("save_every", 1)(v, s),
        None,
        "save-fixed",
    ),
    Option("progress", "report t, omega and steps on stderr", _progress, None, "run"),
    Option(
        "wheel", "compute the wheel temperature of scene.wheel_model", _flag("wheel"), True, "wheel"
    ),
    Option(
        "wheel_coupling",
        "wheel_model=field: the field after the mechanics (staggered) "
        "or in IDA's state (monolithic)",
        _choice("wheel_coupling", ("staggered", "monolithic")),
        "staggered",
        "wheel",
        "--wheel-coupling",
        str,
        ("staggered", "monolithic"),
        _FIELD,
    ),
    Option(
        "wheel_mesh",
        "wheel_model=field: the field's mesh (a WheelMesh)",
        _wheel_mesh,
        None,
        "wheel",
    ),
    Option(
        "wheel_resolution",
        "wheel_model=field: elements per patch radius over the band the patch sweeps (default 2.5)",
        lambda v, s: None if v is None else _real("wheel_resolution", 0.0, lo_open=True)(v, s),
        None,
        "wheel",
        "--wheel-resolution",
        float,
        (),
        _FIELD,
    ),
    Option(
        "wheel_dt",
        "wheel_model=field, staggered: output step (modal) or time step (BDF2)",
        lambda v, s: None if v is None else _real("wheel_dt", 0.0, lo_open=True)(v, s),
        None,
        "wheel",
        "--wheel-dt",
        float,
        (),
        _FIELD,
    ),
    Option(
        "wheel_integrator",
        "wheel_model=field, staggered: exact in the eigenmodes (modal, default) or BDF2",
        lambda v, s: None if v is None else _choice("wheel_integrator", ("modal", "bdf2"))(v, s),
        None,
        "wheel",
        "--wheel-integrator",
        str,
        ("modal", "bdf2"),
        _FIELD,
    ),
    Option(
        "wheel_basis",
        "wheel_model=field, monolithic: the field in the wheel's eigenmodes or as nodal values",
        _choice("wheel_basis", ("modal", "nodal")),
        "modal",
        "wheel",
    ),
    Option(
        "wheel_snapshots",
        "wheel_model=field: times of the contact-face snapshots ('auto': four, end included)",
        _snapshots,
        "auto",
        "wheel",
        "--wheel-times",
        None,
        (),
        _FIELD,
    ),
]
#: Every option, by name (an option of two groups, ``fields`` and ``max_steps``, by the first
#: declared).
OPTIONS: dict[str, Option] = {}
for _o in _SPECS:
    OPTIONS.setdefault(_o.name, _o)
del _o
#: Per group, its options (``fields`` is in ``save`` and ``save-fixed``).
GROUPS: dict[str, tuple[str, ...]] = {}
for _o in _SPECS:
    GROUPS[_o.group] = GROUPS.get(_o.group, ()) + (_o.name,)
del _o
#: The options of :func:`~brake_mol.simulate` itself, for every method (the wheel).
WHEEL_OPTIONS = GROUPS["wheel"]


def check_value(name: str, value: Any, scene) -> Any:
    """One option's value, checked (and normalised)."""
    return OPTIONS[name].check(value, scene)


def validate(valid: tuple[str, ...], what: str, scene, options: dict) -> dict:
    """Check ``options`` against the names ``valid`` (those of ``what``, e.g. "method 'ida'")
    and each value against its declaration; return the normalised options.

    Wheel options need a wheel: with ``scene.wheel_model = "none"`` they are refused.
    """
    names = tuple(valid) + WHEEL_OPTIONS
    for key in options:
        if key not in names:
            near = difflib.get_close_matches(key, names, n=1)
            hint = f" — did you mean {near[0]!r}?" if near else ""
            raise SceneError(
                f"option {key!r} is not taken by {what}{hint}; its options: "
                f"{', '.join(valid)} (and {', '.join(WHEEL_OPTIONS)})"
            )
    if scene.wheel_model == "none":
        given = [k for k in options if k in WHEEL_OPTIONS and k != "wheel"]
        if given:
            raise SceneError(
                f"{given[0]}: scene.wheel_model is 'none' (no wheel temperature "
                "to compute); set wheel_model = 'lumped' or 'field', or drop it"
            )
    return {k: check_value(k, v, scene) for k, v in options.items()}


def options_doc(names: tuple[str, ...], indent: str = "    ") -> str:
    """Lines ``name``: meaning (default ...) of the options ``names``, for a docstring."""
    out = []
    for n in names:
        o = OPTIONS[n]
        d = "" if o.default is None else f" (default {o.default!r})"
        out.append(f"{indent}``{n}``: {o.meaning}{d}")
    return "\n".join(out)
