"""Adversarial inputs (issue 12): is every bad input refused up front in one clear line, and
does every valid extreme run to a correct result?

Each case is one call of the public API (``bm.Scene``, ``replace``, ``simulate``,
``stopping_time``, ``stopping_time_estimate``, ``sweep``, ``Scene.from_toml`` …) or one
command line of ``brake-mol``, labelled with what it should do:

* ``refuse``: a bad input. OK only if refused **clearly**: a ``brake_mol.BrakeMolError`` (CLI:
  exit status 2 and one line on stderr starting ``brake-mol: error:``) whose message is one
  line, names the input (the field / option / file name appears in it) and states the value
  or the valid range / choices.
* ``run``: a valid input, often an extreme. OK only if it runs and the result is sane: finite
  series, 0 <= omega <= omega0 for a free wheel, omega = omega_p(t) for a driven one, p >= 0,
  wear non-decreasing, the energy balance (SPEC §8) within 1e-3 for ida/cvode, and the
  case's own check (a reference run, an exact formula, a round trip).
* ``either``: an in-range extreme where a clear refusal and a correct run are both
  acceptable (c2 = 1e300, J = 1e-300, ...); a wrong result or an unclear failure is not.

Outcomes: ``clear``, ``unclear`` (any other exception, a multi-line message, a message that
does not name the input, a SUNDIALS flag with a tolerance hint for a cause that is not a
tolerance), ``silent-ok`` (accepted, sane result), ``silent-wrong`` (accepted, wrong or
implausible result), ``clear-late`` (CLI: a clear error, but only after the computation ran
and printed its summary), ``hang`` (no answer within the per-case timeout) and ``crash``
(the process died).

Every case runs in a subprocess (batches per class; a hang or a crash restarts the batch
after the case that caused it, so it is attributed to that case) with ``PYTHONPATH`` set to
the package tree under test, so one script measures a frozen copy and the live tree:

    python validation/adversarial.py                       # the tree this file is in
    python validation/adversarial.py --quick               # <= 60 cases, for the test suite
    python validation/adversarial.py --before /tmp/adv_before --outdir /tmp/adv_out_before

Writes ``adversarial.csv`` (one row per case) and ``adversarial.md`` (counts per class and
overall, and every case that is not OK with its call and message).
"""

from __future__ import annotations

import ast
import csv
import json
import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
MARK = "@@ADV@@ "

# ----------------------------------------------------------------------------------- cases


@dataclass
class Case:
    id: str
    cls: str
    desc: str
    expect: str  # "refuse" | "run" | "either"
    code: str = ""  # API: Python statements, the last expression is the result
    argv: tuple | None = None  # CLI: arguments after ``python -m brake_mol.cli``
    names: tuple = ()  # the input's name(s): one must appear in the message
    vals: tuple = ()  # the value / range words: one must appear (or a range word)
    check: str = ""  # API: expression on ``r`` -> (bool, note); CLI: a name in CLI_CHECKS
    files: dict = field(default_factory=dict)  # CLI: files written into the case folder first
    tol: bool = False  # the cause is a tolerance (a SUNDIALS tolerance hint is fair)
    quick: bool = False
    batch1: bool = False  # run alone in its own process (user laws: numba state)

    @property
    def kind(self) -> str:
        return "cli" if self.argv is not None else "api"

    @property
    def call(self) -> str:
        if self.argv is not None:
            return ("brake-mol " + " ".join(_shell(a) for a in self.argv)).strip()
        return self.code.strip()


def _shell(a: str) -> str:
    return a if re.fullmatch(r"[\w@%+=:,./{}-]+", a) else "'" + a.replace("'", "'\\''") + "'"


CASES: list[Case] = []
_COUNT: dict[str, int] = {}
PREFIX = {
    "scene": "SC",
    "p_star": "PS",
    "omega_prescribed": "OP",
    "friction_law": "FL",
    "method": "ME",
    "output": "OU",
    "stop_time": "ST",
    "sweep": "SW",
    "toml": "TO",
    "cli": "CL",
    "interrupt": "IN",
    "files": "FI",
    "cluster": "DA",
}


def add(
    cls: str,
    desc: str,
    expect: str = "refuse",
    code: str = "",
    *,
    argv=None,
    names=(),
    vals=(),
    check: str = "",
    files=None,
    tol=False,
    quick=False,
    batch1=False,
) -> Case:
    if expect not in ("refuse", "run", "either"):
        raise ValueError(expect)
    _COUNT[cls] = _COUNT.get(cls, 0) + 1
    c = Case(
        f"{PREFIX[cls]}{_COUNT[cls]:03d}",
        cls,
        desc,
        expect,
        code,
        None if argv is None else tuple(argv),
        tuple(names),
        tuple(vals),
        check,
        dict(files or {}),
        tol,
        quick,
        batch1,
    )
    CASES.append(c)
    return c


# ---- Scene fields -----------------------------------------------------------------------
# (name, the valid range as documented, a value just outside it, whether the field is used
#  by the base scene B: the wheel fields are not with wheel_model = "none")
REAL_FIELDS = [
    ("c2", "> 0", 0.0),
    ("d", ">= 0", -1e-3),
    ("k_beam", "> 0", 0.0),
    ("k_wheel", "> 0", 0.0),
    ("alpha", ">= 0", -1.0),
    ("h", "(0, R)", 0.0),
    ("J", "> 0", 0.0),
    ("gamma", "[0, 1]", 1.5),
    ("delta_w", ">= 0", -0.01),
    ("lambda1", "> 0", 0.0),
    ("lambda2", ">= 0", -0.1),
    ("lambda3", ">= 0", -1.0),
    ("k_wear", ">= 0", -1e-4),
    ("delta_star", ">= 0", -1e-3),
    ("omega0", "> 0", 0.0),
    ("xi0", ">= 0", -0.1),
    ("t_end", "> 0", 0.0),
    ("stop_omega", ">= 0", -1e-3),
    ("eps", "> 0", 0.0),
    ("R", "> 0", 0.0),
    ("wheel_thickness", "> 0", 0.0),
    ("patch_radius", "(0, R)", -0.01),
    ("h_exchange", ">= 0", -0.01),
    ("theta_amb", "any finite", None),
    ("theta_w0", "any finite", None),
]

QUICK_FIELDS = {"c2", "gamma", "n_elements", "t_end"}

for name, rng, outside in REAL_FIELDS:
    q = name in QUICK_FIELDS
    add(
        "scene",
        f"{name} = NaN",
        code=f"bm.simulate(B.replace({name}=float('nan')))",
        names=(name,),
        vals=("nan",),
        quick=q,
    )
    inf = "-inf" if name.startswith("theta") else "inf"
    add(
        "scene",
        f"{name} = {inf}",
        code=f"bm.simulate(B.replace({name}=float('{inf}')))",
        names=(name,),
        vals=("inf",),
    )
    add(
        "scene",
        f"{name} = '1' (a string)",
        code=f"bm.simulate(B.replace({name}='1'))",
        names=(name,),
        vals=("'1'",),
        quick=q and name == "c2",
    )
    if outside is not None:
        add(
            "scene",
            f"{name} = {outside!r} (outside {rng})",
            code=f"bm.simulate(B.replace({name}={outside!r}))",
            names=(name,),
            vals=(repr(outside), str(outside)),
            quick=q,
        )

add("scene", "c2 = None", code="bm.simulate(B.replace(c2=None))", names=("c2",), vals=("None",))
add("scene", "c2 = 1j (complex)", code="bm.simulate(B.replace(c2=1j))", names=("c2",), vals=("1j",))
add("scene", "c2 = [100.0] (a list)", code="bm.simulate(B.replace(c2=[100.0]))", names=("c2",))
add(
    "scene",
    "c2 = True (a bool)",
    code="bm.simulate(B.replace(c2=True))",
    names=("c2",),
    vals=("True",),
)
add(
    "scene",
    "J = np.array([1.0]) (1-element array)",
    code="bm.simulate(B.replace(J=np.array([1.0])))",
    names=("J",),
)
add(
    "scene",
    "h = R exactly (the contact point on the rim)",
    code="bm.simulate(B.replace(h=0.15))",
    names=("h",),
    vals=("0.15", "R"),
)
add(
    "scene",
    "R = 0.05 below h = 0.1",
    code="bm.simulate(B.replace(R=0.05))",
    names=("R",),
    vals=("0.05",),
    quick=True,
)
add(
    "scene",
    "patch_radius = R",
    code="bm.simulate(B.replace(patch_radius=0.15))",
    names=("patch_radius",),
    vals=("0.15",),
)
add(
    "scene",
    "stop_omega = omega0",
    code="bm.simulate(B.replace(stop_omega=10.0))",
    names=("stop_omega",),
    vals=("10.0", "omega0"),
)
add(
    "scene",
    "omega0 = 1e-4 below stop_omega = 1e-3",
    code="bm.simulate(B.replace(omega0=1e-4))",
    names=("omega0", "stop_omega"),
    vals=("0.0001", "1e-4"),
)
add("scene", "gamma = 1.0000001", code="bm.simulate(B.replace(gamma=1.0000001))", names=("gamma",))
# n_elements
for v, rep in [
    ("0", "0"),
    ("-1", "-1"),
    ("2.5", "2.5"),
    ("True", "True"),
    ("'10'", "'10'"),
    ("10**7", "10000000"),
    ("float('nan')", "nan"),
    ("None", "None"),
    ("10.000001", "10.000001"),
]:
    add(
        "scene",
        f"n_elements = {v}",
        code=f"bm.simulate(B.replace(n_elements={v}))",
        names=("n_elements",),
        vals=(rep,),
        quick=v in ("0", "2.5", "True"),
    )
# choice and bool fields
for fname, v in [
    ("regularization", "'foo'"),
    ("regularization", "'TANH'"),
    ("regularization", "None"),
    ("wheel_model", "'foo'"),
    ("wheel_model", "'Field'"),
    ("wheel_model", "True"),
    ("friction", "'exact'"),
    ("friction", "0"),
    ("thermal_expansion", "1"),
    ("thermal_expansion", "'true'"),
    ("thermal_expansion", "None"),
    ("wear_feedback", "'no'"),
    ("wear_feedback", "0.0"),
]:
    add(
        "scene",
        f"{fname} = {v}",
        code=f"bm.simulate(B.replace({fname}={v}))",
        names=(fname,),
        vals=(v.strip("'"),),
        quick=(fname, v) == ("regularization", "'foo'"),
    )
# unknown names, constructor misuse
add(
    "scene",
    "Scene(foo=1): unknown field in the constructor",
    code="bm.Scene(foo=1, n_elements=10, t_end=0.5)",
    names=("foo",),
    quick=True,
)
add("scene", "replace(foo=1): unknown field", code="B.replace(foo=1)", names=("foo",), quick=True)
add("scene", "replace(C2=50): wrong case", code="B.replace(C2=50.0)", names=("C2",))
add("scene", "replace(omega_0=5): typo", code="B.replace(omega_0=5.0)", names=("omega_0",))
add(
    "scene",
    "Scene(*40 positional values)",
    code="bm.Scene(*([1.0] * 40))",
    names=("positional", "argument", "field"),
)
add(
    "scene",
    "Scene('ida'): a string as the first positional (c2)",
    code="bm.Scene('ida')",
    names=("c2",),
    vals=("'ida'",),
)
add("scene", "assigning a field of a frozen Scene", code="B.c2 = 5.0", names=("c2",))
add(
    "scene",
    "Scene.paper_example(5)",
    code="bm.Scene.paper_example(5)",
    names=("example",),
    vals=("5",),
)
add(
    "scene",
    "Scene.paper_example('1')",
    code="bm.Scene.paper_example('1')",
    names=("example",),
    vals=("'1'",),
)
add(
    "scene",
    "Scene.paper_example(True) (bool taken as 1)",
    code="bm.Scene.paper_example(True)",
    names=("example",),
    vals=("True",),
)
add("scene", "Scene.preset('foo')", code="B.preset('foo')", names=("preset", "foo"))
# valid boundaries: must run
for ch, chk, q in [
    ("d=0.0", "sol_ok(r)", True),
    ("alpha=0.0", "sol_ok(r)", False),
    ("gamma=0.0", "sol_ok(r)", False),
    ("gamma=1.0", "sol_ok(r)", False),
    ("lambda2=0.0", "sol_ok(r)", False),
    ("lambda3=0.0", "sol_ok(r)", False),
    ("k_wear=0.0", "sol_ok(r, xi_const=True)", False),
    ("delta_w=0.0", "sol_ok(r)", False),
    ("delta_star=0.01", "sol_ok(r, const_omega=1e-6)", False),
    ("stop_omega=0.0", "sol_ok(r)", False),
    ("xi0=0.5", "sol_ok(r)", False),
    ("h=0.1499", "sol_ok(r)", False),
    ("c2=100", "sol_ok(r)", False),
    ("n_elements=2", "sol_ok(r)", False),
    ("n_elements=10.0", "sol_ok(r)", False),
    ("n_elements=np.int64(10)", "sol_ok(r)", False),
    ("c2=np.float32(100.0)", "sol_ok(r)", False),
    ("regularization='sqrt'", "sol_ok(r)", False),
    ("thermal_expansion=np.bool_(False)", "sol_ok(r)", False),
    ("stop_omega=1e-300", "sol_ok(r)", False),
    ("t_end=1e300", "sol_ok(r, stopped=True)", False),
]:
    add(
        "scene",
        f"valid boundary {ch}",
        "run",
        f"bm.simulate(B.replace({ch}), fields=False)",
        check=chk,
        quick=q,
    )
add(
    "scene",
    "n_elements=1 (a single element: three methods break on it; refused, range [2, ...])",
    "refuse",
    "bm.simulate(B.replace(n_elements=1), fields=False)",
    names=("n_elements",),
)
add(
    "scene",
    "valid boundary delta_star=0.01 with paper: H(p*) = 0, friction only from the wear's pressure drop",
    "run",
    "bm.simulate(B.replace(delta_star=0.01), 'paper')",
    check="sol_ok(r, const_omega=1e-6)",
)
add(
    "scene",
    "rigid beam (c2 = 1e6, no heat, no pressure feedback): T* against the exact formula",
    "run",
    "bm.stopping_time(RIGID)",
    check="T_ok(r, ref=rigid_T(RIGID), rel=2e-3)",
)
# extremes: a clear refusal or a correct run
for ch in [
    "c2=1e300",
    "c2=1e-300",
    "J=1e-300",
    "J=1e300",
    "p_star=1e300",
    "eps=1e-300",
    "d=1e300",
    "k_beam=1e-300",
    "lambda1=1e300",
    "omega0=1e300",
    "h=1e-300",
    "t_end=1e-300",
    "k_wear=1e300",
    "alpha=1e300",
    "xi0=1e300",
    "delta_star=1e300",
]:
    name = ch.split("=")[0]
    add(
        "scene",
        f"extreme {ch}",
        "either",
        f"bm.simulate(B.replace({ch}), fields=False)",
        names=(name,),
        vals=(ch.split("=")[1], repr(float(ch.split("=")[1]))),
        check="sol_ok(r)",
        quick=ch == "c2=1e300",
    )
add(
    "scene",
    "extreme eps=1e300 (sgn_eps ~ 0: friction switched off)",
    "refuse",
    "bm.simulate(B.replace(eps=1e300), fields=False)",
    names=("eps",),
    vals=("1e+300",),
)
add(
    "scene",
    "extreme theta_w0=1e300 with the lumped wheel",
    "either",
    "bm.simulate(B.replace(theta_w0=1e300, wheel_model='lumped'), fields=False)",
    names=("theta_w0",),
    check="sol_ok(r)",
)
add(
    "scene",
    "extreme theta_amb=-1e300 with the lumped wheel",
    "either",
    "bm.simulate(B.replace(theta_amb=-1e300, wheel_model='lumped'), fields=False)",
    names=("theta_amb",),
    check="sol_ok(r)",
)
add(
    "scene",
    "c2=1e300 with the paper scheme",
    "either",
    "bm.simulate(B.replace(c2=1e300), 'paper')",
    names=("c2",),
    check="sol_ok(r)",
)
add(
    "scene",
    "t_end=1e300 with the paper scheme (10^303 steps)",
    "refuse",
    "bm.simulate(B.replace(t_end=1e300), 'paper')",
    names=("t_end", "dt"),
    vals=("1e+300",),
)

# ---- p_star -----------------------------------------------------------------------------
PS = "p_star"
for desc, fn, q in [
    ("raises ZeroDivisionError", "lambda t: 1 / 0", True),
    ("raises ValueError", "lambda t: (_ for _ in ()).throw(ValueError('boom'))", False),
    ("returns NaN", "lambda t: float('nan')", True),
    ("returns NaN (array form)", "lambda t: np.nan * np.asarray(t)", False),
    ("returns inf", "lambda t: math.inf", False),
    ("returns -1", "lambda t: -1.0", True),
    ("negative after t = 0: -t", "lambda t: -np.asarray(t)", False),
    ("negative from t = 0.3 (scalar-only function)", "lambda t: 100.0 if t < 0.3 else -5.0", False),
    (
        "negative in a spike between samples",
        "lambda t: np.where(np.abs(np.asarray(t) - 0.2345) < 1e-3, -50.0, 100.0)",
        False,
    ),
    ("returns an array of wrong shape", "lambda t: np.ones(3)", True),
    ("returns a string", "lambda t: 'abc'", False),
    ("returns None", "lambda t: None", False),
    ("returns a complex number", "lambda t: 1 + 1j", False),
    ("takes no argument", "lambda: 1.0", False),
    ("takes two arguments", "lambda t, x: 1.0", False),
    ("returns a list", "lambda t: [1.0, 2.0]", False),
]:
    add(
        "p_star",
        f"p_star callable {desc}",
        code=f"bm.simulate(B.replace(p_star={fn}))",
        names=(PS,),
        quick=q,
    )
add(
    "p_star",
    "p_star callable returns NaN, method cvode",
    code="bm.simulate(B.replace(p_star=lambda t: float('nan')), 'cvode')",
    names=(PS,),
)
add(
    "p_star",
    "p_star callable returns NaN, method paper",
    code="bm.simulate(B.replace(p_star=lambda t: float('nan')), 'paper')",
    names=(PS,),
)
add(
    "p_star",
    "p_star callable raises, stopping_time (exact inclusion)",
    code="bm.stopping_time(S.replace(p_star=lambda t: 1 / 0))",
    names=(PS,),
)
add(
    "p_star",
    "p_star callable negative later, stopping_time",
    code="bm.stopping_time(S.replace(p_star=lambda t: 100.0 - 1000.0 * np.asarray(t)))",
    names=(PS,),
)
add(
    "p_star",
    "p_star callable returns 1e300",
    "either",
    "bm.simulate(B.replace(p_star=lambda t: 1e300), fields=False)",
    names=(PS,),
    check="sol_ok(r)",
)
for v, rep, q in [
    ("'100'", "'100'", True),
    ("None", "None", True),
    ("[0.0, 100.0]", "[0.0, 100.0]", False),
    ("{'t': [0, 1], 'p': [0, 100]}", "{", False),
    ("np.array([1.0, 2.0])", "array", False),
    ("True", "True", False),
    ("-1", "-1", False),
    ("float('nan')", "nan", False),
    ("float('inf')", "inf", False),
    ("1j", "1j", False),
]:
    add(
        "p_star",
        f"p_star = {v}",
        code=f"bm.simulate(B.replace(p_star={v}))",
        names=(PS,),
        vals=(rep,),
        quick=q,
    )
add(
    "p_star",
    "p_star = np.array(50.0) (0-d array)",
    "either",
    "bm.simulate(B.replace(p_star=np.array(50.0)), fields=False)",
    names=(PS,),
    check="sol_ok(r)",
)
for desc, pts, q in [
    ("times decreasing", "[1.0, 0.0], [0.0, 100.0]", True),
    ("repeated time", "[0.0, 0.0], [0.0, 100.0]", False),
    ("negative force", "[0.0, 1.0], [0.0, -1.0]", True),
    ("NaN time", "[0.0, float('nan')], [0.0, 100.0]", False),
    ("inf force", "[0.0, 1.0], [0.0, float('inf')]", False),
    ("lengths differ", "[0.0, 1.0, 2.0], [0.0, 100.0]", False),
    ("empty", "[], []", False),
    ("2-D", "[[0.0, 1.0]], [[0.0, 100.0]]", False),
    ("strings", "['a', 'b'], [0.0, 1.0]", False),
    ("t = None", "None, [0.0]", False),
    ("scalars", "0.0, 100.0", False),
]:
    add(
        "p_star", f"PiecewiseLinear {desc}", code=f"bm.PiecewiseLinear({pts})", names=(PS,), quick=q
    )
for desc, code, chk, q in [
    (
        "p_star = 0: no force, omega constant",
        "bm.simulate(B.replace(p_star=0.0))",
        "sol_ok(r, const_omega=True)",
        True,
    ),
    ("p_star = 50 (int)", "bm.simulate(B.replace(p_star=50))", "sol_ok(r)", False),
    (
        "p_star = np.float64(50)",
        "bm.simulate(B.replace(p_star=np.float64(50.0)))",
        "sol_ok(r)",
        False,
    ),
    (
        "p_star = np.float32(50)",
        "bm.simulate(B.replace(p_star=np.float32(50.0)))",
        "sol_ok(r)",
        False,
    ),
    (
        "p_star ramp callable (vectorised)",
        "bm.simulate(B.replace(p_star=lambda t: 100.0 * np.minimum(np.asarray(t) / 0.1, 1.0)))",
        "sol_ok(r)",
        False,
    ),
    (
        "p_star scalar-only callable (math.sin)",
        "bm.simulate(B.replace(p_star=lambda t: 50.0 + 50.0 * math.sin(t)))",
        "sol_ok(r)",
        False,
    ),
    (
        "p_star = constant callable lambda t: 100.0, equal to p_star = 100",
        "bm.simulate(B.replace(p_star=lambda t: 100.0))",
        "sol_ok(r, ref=bm.simulate(B))",
        False,
    ),
    (
        "p_star PiecewiseLinear points, ida",
        "bm.simulate(B.replace(p_star=bm.PiecewiseLinear([0.0, 0.1, 0.5], [0.0, 100.0, 100.0])))",
        "sol_ok(r)",
        True,
    ),
    (
        "p_star PiecewiseLinear points, paper",
        "bm.simulate(P.replace(p_star=bm.PiecewiseLinear([0.0, 0.1, 0.5], [0.0, 10.0, 10.0])), 'paper')",
        "sol_ok(r, energy_tol=1e-3)",
        False,
    ),
    (
        "p_star PiecewiseLinear points, cvode",
        "bm.simulate(B.replace(p_star=bm.PiecewiseLinear([0.0, 0.1, 0.5], [0.0, 100.0, 100.0])), 'cvode')",
        "sol_ok(r)",
        False,
    ),
    (
        "p_star PiecewiseLinear one point = constant, equal to p_star = 100",
        "bm.simulate(B.replace(p_star=bm.PiecewiseLinear([0.0], [100.0])))",
        "sol_ok(r, ref=bm.simulate(B))",
        False,
    ),
    (
        "p_star PiecewiseLinear starting after t = 0 (constant before)",
        "bm.simulate(B.replace(p_star=bm.PiecewiseLinear([0.2, 0.4], [50.0, 100.0])))",
        "sol_ok(r)",
        False,
    ),
    (
        "p_star PrescribedSpeed points given as p_star (converted)",
        "bm.simulate(B.replace(p_star=bm.PrescribedSpeed([0.0, 0.5], [50.0, 100.0])))",
        "sol_ok(r)",
        False,
    ),
    (
        "p_star callable, exact inclusion stop time equals the constant's",
        "bm.stopping_time(S.replace(p_star=lambda t: 100.0))",
        "T_ok(r, ref=bm.stopping_time(S), rel=1e-6)",
        False,
    ),
]:
    add("p_star", desc, "run", code, check=chk, quick=q)

# ---- omega_prescribed -------------------------------------------------------------------
OPN = ("omega_prescribed",)
for desc, code, chk, q in [
    (
        "omega_prescribed = 5, ida",
        "bm.simulate(B.replace(omega_prescribed=5.0))",
        "sol_ok(r)",
        True,
    ),
    (
        "omega_prescribed = 5, cvode",
        "bm.simulate(B.replace(omega_prescribed=5.0), 'cvode')",
        "sol_ok(r)",
        False,
    ),
    (
        "omega_prescribed = 100, paper (Example 2-like scene)",
        "bm.simulate(P.replace(omega_prescribed=100.0), 'paper')",
        "sol_ok(r, energy_tol=1e-3)",
        False,
    ),
    (
        "omega_prescribed = 5, paper, Example 1 data: the energy balance (within 10 %)",
        "bm.simulate(B.replace(omega_prescribed=5.0), 'paper')",
        "sol_ok(r, energy_tol=0.1)",
        False,
    ),
    (
        "omega_prescribed = 5, exact inclusion",
        "bm.simulate(B.replace(omega_prescribed=5.0, friction='switching'))",
        "sol_ok(r)",
        False,
    ),
    (
        "omega_prescribed = 0: a wheel held at rest",
        "bm.simulate(B.replace(omega_prescribed=0.0))",
        "sol_ok(r)",
        False,
    ),
    (
        "omega_prescribed = 5 (int)",
        "bm.simulate(B.replace(omega_prescribed=5))",
        "sol_ok(r)",
        False,
    ),
    (
        "omega_prescribed = None: a free wheel, equal to the default",
        "bm.simulate(B.replace(omega_prescribed=None))",
        "sol_ok(r, ref=bm.simulate(B))",
        False,
    ),
    (
        "omega_prescribed with omega0 below stop_omega (unused relation)",
        "bm.simulate(B.replace(omega_prescribed=5.0, omega0=1e-4))",
        "sol_ok(r)",
        False,
    ),
    (
        "PrescribedSpeed ramp 0 -> 5, ida",
        "bm.simulate(B.replace(omega_prescribed=bm.PrescribedSpeed([0.0, 0.25], [0.0, 5.0])))",
        "sol_ok(r)",
        True,
    ),
    (
        "PrescribedSpeed ramp, exact inclusion",
        "bm.simulate(B.replace(omega_prescribed=bm.PrescribedSpeed([0.0, 0.25], [0.0, 5.0]), friction='switching'))",
        "sol_ok(r)",
        False,
    ),
    (
        "PrescribedSpeed ramp 50 -> 100, paper (Example 2-like scene)",
        "bm.simulate(P.replace(omega_prescribed=bm.PrescribedSpeed([0.0, 0.25], [50.0, 100.0])), 'paper')",
        "sol_ok(r, energy_tol=1e-3)",
        False,
    ),
    (
        "PrescribedSpeed ramp 0 -> 5, paper, Example 1 data: the energy balance (within 10 %)",
        "bm.simulate(B.replace(omega_prescribed=bm.PrescribedSpeed([0.0, 0.25], [0.0, 5.0])), 'paper')",
        "sol_ok(r, energy_tol=0.1)",
        False,
    ),
    (
        "PrescribedSpeed one point, equal to the number",
        "bm.simulate(B.replace(omega_prescribed=bm.PrescribedSpeed([0.0], [5.0])))",
        "sol_ok(r, ref=bm.simulate(B.replace(omega_prescribed=5.0)))",
        False,
    ),
    (
        "PiecewiseLinear points given as omega_prescribed (converted)",
        "bm.simulate(B.replace(omega_prescribed=bm.PiecewiseLinear([0.0, 0.5], [5.0, 5.0])))",
        "sol_ok(r, ref=bm.simulate(B.replace(omega_prescribed=5.0)))",
        False,
    ),
    (
        "omega_prescribed = 5 with the lumped wheel",
        "bm.simulate(B.replace(omega_prescribed=5.0, wheel_model='lumped'))",
        "sol_ok(r)",
        False,
    ),
]:
    add("omega_prescribed", desc, "run", code, check=chk, quick=q)
for v, rep, q in [
    ("-1.0", "-1", True),
    ("float('nan')", "nan", True),
    ("float('inf')", "inf", False),
    ("'5'", "'5'", True),
    ("True", "True", False),
    ("[0.0, 5.0]", "[0.0, 5.0]", False),
    ("(0.0, 5.0)", "(0.0, 5.0)", False),
    ("{'t': [0, 1], 'omega': [5, 5]}", "{", False),
    ("np.array([5.0])", "array", False),
    ("lambda t: 5.0", "function", False),
]:
    add(
        "omega_prescribed",
        f"omega_prescribed = {v}",
        code=f"bm.simulate(B.replace(omega_prescribed={v}))",
        names=OPN,
        vals=(rep,),
        quick=q,
    )
add(
    "omega_prescribed",
    "omega_prescribed = 1e300",
    "either",
    "bm.simulate(B.replace(omega_prescribed=1e300), fields=False)",
    names=OPN,
    check="sol_ok(r)",
)
for desc, pts in [
    ("negative speed", "[0.0, 1.0], [5.0, -1.0]"),
    ("NaN speed", "[0.0, 1.0], [5.0, float('nan')]"),
    ("times decreasing", "[1.0, 0.0], [5.0, 5.0]"),
    ("lengths differ", "[0.0, 1.0], [5.0]"),
    ("empty", "[], []"),
    ("strings", "['0', 'x'], [5.0, 5.0]"),
]:
    add("omega_prescribed", f"PrescribedSpeed {desc}", code=f"bm.PrescribedSpeed({pts})", names=OPN)
add(
    "omega_prescribed",
    "stopping_time of a driven wheel",
    code="bm.stopping_time(S.replace(omega_prescribed=5.0))",
    names=OPN,
    quick=True,
)
add(
    "omega_prescribed",
    "stopping_time_estimate of a driven wheel",
    code="bm.stopping_time_estimate(S.replace(omega_prescribed=5.0))",
    names=OPN,
)
add(
    "omega_prescribed",
    "sweep of a driven wheel",
    code="bm.sweep(S.replace(omega_prescribed=5.0), 'p_star', [50.0, 60.0], progress=False)",
    names=OPN,
)
add(
    "omega_prescribed",
    "sweep over omega_prescribed (every point is a driven wheel)",
    code="bm.sweep(S, 'omega_prescribed', [1.0, 2.0], progress=False)",
    names=OPN,
)
add(
    "omega_prescribed",
    "driven wheel with wheel_coupling = 'monolithic'",
    code="bm.simulate(B.replace(omega_prescribed=5.0, wheel_model='field'), wheel_coupling='monolithic')",
    names=OPN + ("monolithic",),
)
add(
    "omega_prescribed",
    "omega_prescribed_at on a free wheel",
    code="B.omega_prescribed_at([0.1])",
    names=OPN,
)

# ---- friction_law -----------------------------------------------------------------------
FLN = ("friction_law", "mu", "FrictionLaw")
for desc, code, q in [
    (
        "returns a negative mu (-0.3), ida",
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: -0.3)))",
        True,
    ),
    (
        "returns a negative mu, paper",
        "bm.simulate(P.replace(friction_law=bm.FrictionLaw(lambda s, th: -0.3)), 'paper')",
        False,
    ),
    (
        "returns NaN",
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: math.nan)))",
        False,
    ),
    (
        "returns inf",
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: math.inf)))",
        False,
    ),
    (
        "raises at run time",
        "def mu(s, th):\n    if s > 0.5:\n        raise ValueError('mu failed')\n    return 0.3\n"
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(mu)))",
        False,
    ),
    (
        "cannot be compiled by numba (str)",
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: float(str(s)))))",
        False,
    ),
    (
        "cannot be compiled by numba (Python object)",
        "import fractions\nbm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: float(fractions.Fraction(3, 10)))))",
        False,
    ),
    (
        "wrong arity mu(s)",
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s: 0.3)))",
        False,
    ),
    (
        "returns a tuple",
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: (0.3, 0.3))))",
        False,
    ),
    (
        "plain callable returning NaN as friction_law",
        "bm.simulate(B.replace(friction_law=lambda s, th: math.nan), 'cvode')",
        False,
    ),
]:
    add("friction_law", f"user friction law {desc}", code=code, names=FLN, batch1=True, quick=q)
add(
    "friction_law",
    "FrictionLaw(0.3): mu not callable",
    code="bm.FrictionLaw(0.3)",
    names=FLN,
    quick=True,
)
add(
    "friction_law",
    "FrictionLaw with dmu_ds = 1.0 (not callable)",
    code="bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: 0.3, dmu_ds=1.0)))",
    names=("dmu_ds",),
    batch1=True,
)
add(
    "friction_law",
    "friction_law = 0.3 (a number)",
    code="bm.simulate(B.replace(friction_law=0.3))",
    names=("friction_law",),
    vals=("0.3",),
    quick=True,
)
add(
    "friction_law",
    "friction_law = 'paper' (a string)",
    code="bm.simulate(B.replace(friction_law='paper'))",
    names=("friction_law",),
    vals=("'paper'",),
)
add(
    "friction_law",
    "to_toml of a scene with a user law",
    code="B.replace(friction_law=bm.FrictionLaw(lambda s, th: 0.3)).to_toml()",
    names=("friction_law",),
)
add(
    "friction_law",
    "user law returning 1e300",
    "either",
    "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: 1e300)), fields=False)",
    names=FLN,
    check="sol_ok(r)",
    batch1=True,
)
for desc, code, chk in [
    (
        "constant mu = 0.3, ida",
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: 0.3)))",
        "sol_ok(r)",
    ),
    (
        "constant mu = 0.3, cvode",
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: 0.3)), 'cvode')",
        "sol_ok(r)",
    ),
    (
        "constant mu = 0.3, paper",
        "bm.simulate(P.replace(friction_law=bm.FrictionLaw(lambda s, th: 0.3)), 'paper')",
        "sol_ok(r, energy_tol=1e-3)",
    ),
    (
        "constant mu = 0.3, exact inclusion",
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: 0.3), friction='switching'))",
        "sol_ok(r)",
    ),
    (
        "mu = 0 (int): no friction, omega constant",
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: 0)))",
        "sol_ok(r, const_omega=True)",
    ),
    (
        "plain callable as friction_law (wrapped)",
        "bm.simulate(B.replace(friction_law=lambda s, th: 0.2 * (1.0 + math.exp(-th))))",
        "sol_ok(r)",
    ),
    (
        "the paper's law (4.8) as a user law equals the built-in",
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: 0.2 * math.exp(-0.1 * s) * (1.0 + math.exp(-th)))))",
        "sol_ok(r, ref=bm.simulate(B), rel=1e-4)",
    ),
    (
        "a wrong dmu_ds (Jacobian only) still gives the right answer",
        "bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: 0.3, dmu_ds=lambda s, th: 5.0)))",
        "sol_ok(r, ref=bm.simulate(B.replace(friction_law=bm.FrictionLaw(lambda s, th: 0.3))), rel=1e-4)",
    ),
    (
        "a numba-jitted function as mu",
        "import numba\nbm.simulate(B.replace(friction_law=bm.FrictionLaw(numba.njit(lambda s, th: 0.3))))",
        "sol_ok(r)",
    ),
    (
        "user law with a sweep over 2 processes (the law must reach the workers)",
        "bm.sweep(S.replace(friction_law=bm.FrictionLaw(lambda s, th: 0.3)), 'p_star', [50.0, 60.0], workers=2, progress=False)",
        "sweep_ok(r)",
    ),
]:
    add("friction_law", f"user friction law {desc}", "run", code, check=chk, batch1=True)

# ---- method and options -----------------------------------------------------------------
for m, q in [("'foo'", True), ("None", False), ("'IDA'", False), ("1", False), ("['ida']", False)]:
    add(
        "method",
        f"method = {m}",
        code=f"bm.simulate(B, {m})",
        names=("method",),
        vals=(m.strip("'"),),
        quick=q,
    )
for desc, code, names, q in [
    ("unknown option foo=1", "bm.simulate(B, foo=1)", ("foo",), True),
    ("dt with ida", "bm.simulate(B, 'ida', dt=1e-3)", ("dt",), True),
    ("rtol with paper", "bm.simulate(B, 'paper', rtol=1e-6)", ("rtol",), True),
    ("slip_sign with cvode", "bm.simulate(B, 'cvode', slip_sign='paper')", ("slip_sign",), False),
    (
        "max_switches with the regularised sign",
        "bm.simulate(B, 'ida', max_switches=5)",
        ("max_switches",),
        False,
    ),
]:
    add("method", desc, code=code, names=names, quick=q)
for v, q in [
    ("0", True),
    ("-1", False),
    ("float('nan')", True),
    ("1e-20", False),
    ("'a'", False),
    ("None", False),
    ("True", False),
    ("float('inf')", False),
    ("1.0", False),
]:
    add(
        "method",
        f"rtol = {v}",
        code=f"bm.simulate(B, rtol={v})",
        names=("rtol",),
        vals=(v.strip("'"),),
        tol=True,
        quick=q,
    )
add(
    "method",
    "rtol = np.float32(1e-6) (a valid value as numpy float32)",
    "run",
    "bm.simulate(B, rtol=np.float32(1e-6))",
    check="sol_ok(r)",
)
add(
    "method",
    "rtol = np.float64(1e-6)",
    "run",
    "bm.simulate(B, rtol=np.float64(1e-6))",
    check="sol_ok(r)",
)
add(
    "method",
    "rtol = 1e-2 (above the loosest allowed 1e-4: stick-slip under-resolved, energy off by 0.14)",
    "refuse",
    "bm.simulate(B, rtol=1e-2)",
    names=("rtol",),
    vals=("0.01",),
    tol=True,
)
add(
    "method",
    "rtol = 1e-4 (loosest allowed)",
    "run",
    "bm.simulate(B, rtol=1e-4)",
    check="sol_ok(r, energy_tol=0.05)",
)
add(
    "method",
    "rtol = 1e-13 (tightest allowed), cvode",
    "either",
    "bm.simulate(B, 'cvode', rtol=1e-13, fields=False)",
    names=("rtol",),
    tol=True,
    check="sol_ok(r)",
)
for v, q in [
    ("0", True),
    ("-1.0", False),
    ("float('nan')", False),
    ("1e300", True),
    ("'a'", False),
    ("float('inf')", False),
    ("np.array([1e-8, 1e-8, 1e-8])", False),
]:
    add(
        "method",
        f"atol = {v}",
        code=f"bm.simulate(B, atol={v})",
        names=("atol",),
        vals=(v.strip("'"),),
        tol=True,
        quick=q,
        check="sol_ok(r)",
    )
add(
    "method",
    "atol = 1e-300",
    "either",
    "bm.simulate(B, atol=1e-300, fields=False)",
    names=("atol",),
    tol=True,
    check="sol_ok(r)",
)
for v, q in [
    ("[float('nan')]", True),
    ("[0.3, 0.1]", True),
    ("[0.1, 0.6]", False),
    ("[]", True),
    ("[0.0]", False),
    ("[[0.1, 0.2]]", False),
    ("['a']", False),
    ("[-0.1, 0.2]", False),
    ("[0.1, 0.1]", False),
    ("'abc'", False),
    ("0.25", False),
]:
    add("method", f"t_eval = {v}", code=f"bm.simulate(B, t_eval={v})", names=("t_eval",), quick=q)
add(
    "method",
    "t_eval = [0.25]: one output, equal to the full run at 0.25",
    "run",
    "bm.simulate(B, t_eval=[0.25])",
    check="interp_ok(r, bm.simulate(B, rtol=1e-9), 't', 0.25, rel=1e-4)",
)
add(
    "method",
    "t_eval = 11 times, cvode",
    "run",
    "bm.simulate(B, 'cvode', t_eval=np.linspace(0, 0.5, 11))",
    check="sol_ok(r, n=11)",
)
add("method", "t_eval = [0.5] only", "run", "bm.simulate(B, t_eval=[0.5])", check="sol_ok(r, n=1)")
add("method", "t_eval with paper", code="bm.simulate(B, 'paper', t_eval=[0.25])", names=("t_eval",))
for opt, v, q in [
    ("max_steps", "0", True),
    ("max_steps", "2.5", False),
    ("max_steps", "-1", False),
    ("max_steps", "'a'", False),
    ("max_step", "-1.0", True),
    ("max_step", "float('nan')", False),
    ("max_step", "'a'", False),
    ("max_order", "0", False),
    ("max_order", "6", False),
    ("max_order", "2.5", False),
    ("first_step", "-1.0", False),
    ("first_step", "float('nan')", False),
    ("linsolver", "'foo'", True),
    ("linsolver", "None", False),
    ("n_field_times", "0", False),
    ("n_field_times", "-1", False),
    ("fields", "'no'", False),
    ("energy", "'no'", False),
    ("progress", "'x'", False),
]:
    add(
        "method",
        f"{opt} = {v}",
        code=f"bm.simulate(B, {opt}={v})",
        names=(opt,),
        vals=(v.strip("'"),),
        quick=q,
    )
add(
    "method",
    "max_steps = 1 (a clear 'too many steps')",
    code="bm.simulate(B, max_steps=1)",
    names=("max_steps",),
    tol=True,
)
add(
    "method",
    "max_step = 1e-300 (would need 10^300 steps)",
    code="bm.simulate(B, max_step=1e-300)",
    names=("max_step",),
)
add(
    "method",
    "first_step = 1e300",
    "either",
    "bm.simulate(B, first_step=1e300)",
    names=("first_step",),
    check="sol_ok(r)",
)
add(
    "method",
    "linsolver = 'sparse'",
    "run",
    "bm.simulate(B, linsolver='sparse')",
    check="sol_ok(r, ref=bm.simulate(B), rel=1e-3)",
)
add(
    "method",
    "linsolver = 'gmres', ida",
    "run",
    "bm.simulate(B, linsolver='gmres')",
    check="sol_ok(r, ref=bm.simulate(B), rel=1e-3)",
)
add(
    "method",
    "linsolver = 'gmres', cvode",
    "either",
    "bm.simulate(B, 'cvode', linsolver='gmres')",
    names=("linsolver",),
    check="sol_ok(r)",
)
add(
    "method",
    "energy = False, then relative_energy_mismatch()",
    "either",
    "bm.simulate(B, energy=False).relative_energy_mismatch()",
    names=("energy",),
    check="(False, f'returned {r!r} for a run without energy terms')",
)
add("method", "max_steps = 10**12", "run", "bm.simulate(B, max_steps=10**12)", check="sol_ok(r)")
add(
    "method",
    "max_steps = 10 with t_eval = [0.1, 0.5] (an IndexError once)",
    code="bm.simulate(B, max_steps=10, t_eval=[0.1, 0.5])",
    names=("max_steps",),
    vals=("10",),
)
# the paper scheme
for v, q in [
    ("0", True),
    ("-1e-3", False),
    ("float('nan')", False),
    ("'a'", False),
    ("1.0", False),
    ("None", False),
]:
    add(
        "method",
        f"paper dt = {v}",
        code=f"bm.simulate(B, 'paper', dt={v})",
        names=("dt",),
        vals=(v.strip("'"),),
        quick=q,
    )
add(
    "method",
    "paper dt = np.float32(1e-3) (a valid value as numpy float32)",
    "run",
    "bm.simulate(P, 'paper', dt=np.float32(1e-3))",
    check="sol_ok(r, energy_tol=1e-3)",
)
add(
    "method",
    "paper dt = t_end = 0.5 (one step, 250 x the stability limit 2d)",
    "either",
    "bm.simulate(P, 'paper', dt=0.5)",
    names=("dt",),
    vals=("0.5", "2d"),
    check="sol_ok(r, n=2, energy_tol=0.1)",
)
add(
    "method",
    "paper dt = 0.0021 > 2d = 0.002 on 50 elements, t_end = 0.2 (unstable)",
    code="bm.simulate(B50, 'paper', dt=0.0021)",
    names=("dt",),
    vals=("0.002", "2d"),
    quick=True,
    check="sol_ok(r, energy_tol=1e-2)",
)
add(
    "method",
    "paper dt = 0.003 > 2d on 50 elements, t_end = 0.5",
    code="bm.simulate(B50.replace(t_end=0.5), 'paper', dt=0.003)",
    names=("dt",),
    vals=("0.002", "2d"),
    check="sol_ok(r, energy_tol=1e-2)",
)
add(
    "method",
    "paper with d = 0 (no viscosity: unstable for every dt on fine meshes)",
    code="bm.simulate(B50.replace(d=0.0), 'paper')",
    names=("d", "dt"),
    vals=("0", "2d"),
    check="sol_ok(r, energy_tol=1e-2)",
)
add(
    "method",
    "ida with d = 0 on 50 elements (t_end = 0.02)",
    "run",
    "bm.simulate(B50.replace(d=0.0, t_end=0.02), fields=False)",
    check="sol_ok(r)",
)
for opt, v in [
    ("slip_sign", "'foo'"),
    ("integral", "'foo'"),
    ("save_every", "0"),
    ("save_every", "2.5"),
    ("save_every", "'a'"),
]:
    add(
        "method",
        f"paper {opt} = {v}",
        code=f"bm.simulate(B, 'paper', {opt}={v})",
        names=(opt,),
        vals=(v.strip("'"),),
    )
add(
    "method",
    "paper slip_sign = 'paper' (Example 2-like scene)",
    "run",
    "bm.simulate(P, 'paper', slip_sign='paper')",
    check="sol_ok(r, energy_tol=1e-3)",
)
add(
    "method",
    "paper save_every = 10**9 (first and last only)",
    "run",
    "bm.simulate(P, 'paper', save_every=10**9)",
    check="sol_ok(r)",
)
# wheel options
for opt, v, q in [
    ("wheel_coupling", "'monolithic'", True),
    ("wheel_dt", "0.01", False),
    ("wheel_resolution", "5.0", False),
    ("wheel_integrator", "'bdf2'", False),
    ("wheel_basis", "'nodal'", False),
    ("wheel_snapshots", "[0.1]", False),
]:
    add(
        "method",
        f"{opt} = {v} with wheel_model = 'none' (no effect)",
        code=f"bm.simulate(B, {opt}={v})",
        names=(opt, "wheel_model"),
        quick=q,
        check="sol_ok(r)",
    )
for desc, code, names in [
    (
        "wheel_coupling = 'foo'",
        "bm.simulate(B.replace(wheel_model='field'), wheel_coupling='foo')",
        ("wheel_coupling",),
    ),
    (
        "wheel_coupling monolithic with cvode",
        "bm.simulate(B.replace(wheel_model='field'), 'cvode', wheel_coupling='monolithic')",
        ("wheel_coupling", "cvode"),
    ),
    (
        "wheel_coupling monolithic with paper",
        "bm.simulate(B.replace(wheel_model='field'), 'paper', wheel_coupling='monolithic')",
        ("wheel_coupling", "paper"),
    ),
    (
        "wheel_basis = 'foo'",
        "bm.simulate(B.replace(wheel_model='field'), wheel_basis='foo')",
        ("wheel_basis",),
    ),
    (
        "wheel_mesh and wheel_resolution both",
        "bm.simulate(B.replace(wheel_model='field'), wheel_mesh=object(), wheel_resolution=2.0)",
        ("wheel_mesh", "wheel_resolution"),
    ),
    (
        "wheel_resolution = 0",
        "bm.simulate(B.replace(wheel_model='field'), wheel_resolution=0.0)",
        ("wheel_resolution",),
    ),
    (
        "wheel_resolution = NaN",
        "bm.simulate(B.replace(wheel_model='field'), wheel_resolution=float('nan'))",
        ("wheel_resolution",),
    ),
    (
        "wheel_dt = -0.01",
        "bm.simulate(B.replace(wheel_model='field'), wheel_dt=-0.01)",
        ("wheel_dt",),
    ),
    (
        "wheel_integrator = 'foo'",
        "bm.simulate(B.replace(wheel_model='field'), wheel_integrator='foo')",
        ("wheel_integrator",),
    ),
    (
        "wheel_snapshots = [-1.0]",
        "bm.simulate(B.replace(wheel_model='field'), wheel_snapshots=[-1.0])",
        ("wheel_snapshots",),
    ),
    (
        "wheel_dt with the monolithic coupling",
        "bm.simulate(B.replace(wheel_model='field'), wheel_coupling='monolithic', wheel_dt=0.01)",
        ("wheel_dt",),
    ),
    (
        "lumped wheel with t_eval = [0.5]",
        "bm.simulate(B.replace(wheel_model='lumped'), t_eval=[0.5])",
        ("t_eval", "wheel_model"),
    ),
    (
        "wheel_mesh = 'coarse' (not a WheelMesh)",
        "bm.simulate(B.replace(wheel_model='field'), wheel_mesh='coarse')",
        ("wheel_mesh",),
    ),
]:
    add("method", desc, code=code, names=names)
add(
    "method",
    "lumped wheel, ida",
    "run",
    "bm.simulate(B.replace(wheel_model='lumped'))",
    check="sol_ok(r)",
)
add(
    "method",
    "lumped wheel, paper",
    "run",
    "bm.simulate(P.replace(wheel_model='lumped'), 'paper')",
    check="sol_ok(r, energy_tol=1e-3)",
)
add(
    "method",
    "wheel field, staggered (ida)",
    "run",
    "bm.simulate(B.replace(wheel_model='field'), fields=False)",
    check="sol_ok(r)",
)
add(
    "method",
    "wheel = False with wheel_model = 'lumped'",
    "run",
    "bm.simulate(B.replace(wheel_model='lumped'), wheel=False)",
    check="sol_ok(r)",
)
add(
    "method",
    "friction = 'switching' with cvode",
    code="bm.simulate(B.replace(friction='switching'), 'cvode')",
    names=("friction", "switching"),
    quick=True,
)
add(
    "method",
    "friction = 'switching' with paper",
    code="bm.simulate(B.replace(friction='switching'), 'paper')",
    names=("friction", "switching"),
)
add(
    "method",
    "simulate('example1'): a string as the scene",
    code="bm.simulate('example1')",
    names=("scene",),
    quick=True,
)
add("method", "simulate(None)", code="bm.simulate(None)", names=("scene",))
add("method", "simulate(TOML text)", code="bm.simulate(B.to_toml())", names=("scene",))

TMP = "{tmp}"

# ---- output -----------------------------------------------------------------------------
add(
    "output",
    "Solution.to_csv to /proc/x.csv (unwritable)",
    code="bm.simulate(B).to_csv('/proc/x.csv')",
    names=("/proc/x.csv",),
)
add(
    "output", "Solution.to_csv to a directory", code="bm.simulate(B).to_csv(str(tmp))", names=(TMP,)
)
add(
    "output",
    "plot_solution to /proc/x.png",
    code="from brake_mol.plotting import plot_solution\nplot_solution(bm.simulate(B), '/proc/x.png')",
    names=("/proc/x.png",),
)
add(
    "output",
    "plot_solution to a directory",
    code="from brake_mol.plotting import plot_solution\nplot_solution(bm.simulate(B), str(tmp))",
    names=(TMP,),
)
add(
    "output",
    "plot_solution to an unknown format x.xyz",
    code="from brake_mol.plotting import plot_solution\nplot_solution(bm.simulate(B), str(tmp / 'x.xyz'))",
    names=("x.xyz", "xyz"),
)
add(
    "output",
    "SweepResult.to_csv to /proc/x.csv",
    code="bm.sweep(S, 'p_star', [50.0], progress=False).to_csv('/proc/x.csv')",
    names=("/proc/x.csv",),
)
add(
    "output",
    "Solution.to_csv to a file, read back",
    "run",
    "sol = bm.simulate(B)\nsol.to_csv(str(tmp / 'x.csv'))\nnp.loadtxt(str(tmp / 'x.csv'), delimiter=',', skiprows=2)",
    check="(r.shape[0] > 10 and np.all(np.isfinite(r)), f'{r.shape} rows x cols')",
)
add(
    "output",
    "sol.wheel_heat with wheel_model = 'none'",
    code="bm.simulate(B).wheel_heat",
    names=("wheel_model", "wheel_heat"),
)

# ---- stop time --------------------------------------------------------------------------
for desc, code, names, q in [
    (
        "stopping_time with paper and rtol",
        "bm.stopping_time(S, 'paper', rtol=1e-8)",
        ("rtol",),
        True,
    ),
    ("stopping_time with ida and dt", "bm.stopping_time(S, dt=1e-3)", ("dt",), False),
    ("stopping_time method 'foo'", "bm.stopping_time(S, 'foo')", ("method",), False),
    ("stopping_time('example1')", "bm.stopping_time('example1')", ("scene",), True),
    ("stopping_time(None)", "bm.stopping_time(None)", ("scene",), False),
    ("stopping_time rtol = 0", "bm.stopping_time(S, rtol=0.0)", ("rtol",), False),
    (
        "stopping_time max_switches = 0",
        "bm.stopping_time(S, max_switches=0)",
        ("max_switches",),
        False,
    ),
    (
        "stopping_time max_switches = -1",
        "bm.stopping_time(S, max_switches=-1)",
        ("max_switches",),
        False,
    ),
    (
        "stopping_time zeno_window = -1",
        "bm.stopping_time(S, zeno_window=-1.0)",
        ("zeno_window",),
        False,
    ),
    ("stopping_time zeno_count = 0", "bm.stopping_time(S, zeno_count=0)", ("zeno_count",), False),
    (
        "stopping_time max_switches with friction = 'regularised'",
        "bm.stopping_time(S.replace(friction='regularised'), max_switches=5)",
        ("max_switches",),
        False,
    ),
    (
        "stopping_time t_eval = [0.1] (T* after the last output)",
        "bm.stopping_time(S, t_eval=[0.1])",
        ("t_eval",),
        False,
    ),
    (
        "stopping_time_estimate with paper",
        "bm.stopping_time_estimate(S, 'paper')",
        ("paper", "method"),
        False,
    ),
    ("stopping_time t_end = -1", "bm.stopping_time(S, t_end=-1.0)", ("t_end",), False),
    ("stopping_time_estimate rtol = 0", "bm.stopping_time_estimate(S, rtol=0.0)", ("rtol",), False),
    ("stopping_time_estimate foo = 1", "bm.stopping_time_estimate(S, foo=1)", ("foo",), False),
    (
        "stopping_time_estimate('example1')",
        "bm.stopping_time_estimate('example1')",
        ("scene",),
        False,
    ),
]:
    add("stop_time", desc, code=code, names=names, quick=q, tol=names == ("rtol",))
for desc, code, chk, q in [
    (
        "stopping_time, exact inclusion, equals simulate's stop",
        "bm.stopping_time(S)",
        "T_ok(r, ref=bm.simulate(S.replace(friction='switching')).stop_time, rel=1e-5)",
        True,
    ),
    (
        "stopping_time, cvode, close to ida",
        "bm.stopping_time(S, 'cvode')",
        "T_ok(r, ref=bm.stopping_time(S), rel=1e-3)",
        False,
    ),
    (
        "stopping_time, paper, finite",
        "bm.stopping_time(S, 'paper')",
        "T_ok(r, ref=bm.stopping_time(S), rel=0.3)",
        False,
    ),
    (
        "stopping_time capped by a t_end before the stop: inf",
        "bm.stopping_time(B, t_end=B.t_end)",
        "(r == math.inf, repr(r))",
        False,
    ),
    (
        "stopping_time runs past the scene's t_end until the stop",
        "bm.stopping_time(B)",
        "(math.isfinite(r) and r > B.t_end, repr(r))",
        False,
    ),
    (
        "stopping_time with stop_omega = 0 (never reached): inf or a stop",
        "bm.stopping_time(S.replace(stop_omega=0.0))",
        "(r == math.inf or 0 < r < 0.5, repr(r))",
        False,
    ),
    (
        "stopping_time_estimate",
        "bm.stopping_time_estimate(S)",
        "(math.isfinite(r.value) and 0 <= r.error < 1e-2 * r.value, str(r))",
        False,
    ),
    (
        "stopping_time_estimate, regularised friction",
        "bm.stopping_time_estimate(S.replace(friction='regularised'))",
        "(math.isfinite(r.value) and 0 <= r.error < 1e-2 * r.value, str(r))",
        False,
    ),
    (
        "stopping_time with rtol = 1e-4 (loosest allowed): T* within 1 %",
        "bm.stopping_time(S, rtol=1e-4)",
        "T_ok(r, ref=bm.stopping_time(S), rel=0.01)",
        False,
    ),
    (
        "stopping_time with fields=True, wheel model lumped (ignored)",
        "bm.stopping_time(S.replace(wheel_model='lumped'), fields=True)",
        "T_ok(r, ref=bm.stopping_time(S), rel=1e-9)",
        False,
    ),
]:
    add("stop_time", desc, "run", code, check=chk, quick=q)

# ---- sweep ------------------------------------------------------------------------------
SWN = ("sweep",)
for desc, code, names, q in [
    ("param 'foo'", "bm.sweep(S, 'foo', [1.0], progress=False)", ("foo",), True),
    (
        "param 'friction_law'",
        "bm.sweep(S, 'friction_law', [1.0], progress=False)",
        ("friction_law",),
        False,
    ),
    (
        "param 'regularization' with numbers",
        "bm.sweep(S, 'regularization', [1.0], progress=False)",
        ("regularization",),
        False,
    ),
    (
        "param 'thermal_expansion' with 0/1",
        "bm.sweep(S, 'thermal_expansion', [0.0, 1.0], progress=False)",
        ("thermal_expansion",),
        False,
    ),
    (
        "param 'n_elements' = [10, 20.5] (second not an integer)",
        "bm.sweep(S, 'n_elements', [10, 20.5], progress=False)",
        ("n_elements",),
        False,
    ),
    (
        "param 'n_elements' = [2.5]",
        "bm.sweep(S, 'n_elements', [2.5], progress=False)",
        ("n_elements",),
        False,
    ),
    ("empty values", "bm.sweep(S, 'p_star', [], progress=False)", ("values",), True),
    ("NaN value", "bm.sweep(S, 'p_star', [50.0, float('nan')], progress=False)", ("values",), True),
    ("inf value", "bm.sweep(S, 'p_star', [float('inf')], progress=False)", ("values",), False),
    ("2-D values", "bm.sweep(S, 'p_star', [[50.0, 60.0]], progress=False)", ("values",), False),
    ("string values", "bm.sweep(S, 'p_star', ['a'], progress=False)", ("values",), False),
    ("values = None", "bm.sweep(S, 'p_star', None, progress=False)", ("values",), False),
    (
        "values = '50,60' (a string)",
        "bm.sweep(S, 'p_star', '50,60', progress=False)",
        ("values",),
        False,
    ),
    (
        "second value out of range (omega0 below stop_omega)",
        "bm.sweep(S, 'omega0', [10.0, 0.0005], progress=False)",
        ("omega0",),
        True,
    ),
    (
        "second value negative (p_star = -1)",
        "bm.sweep(S, 'p_star', [50.0, -1.0], progress=False)",
        ("p_star",),
        False,
    ),
    ("workers = 0", "bm.sweep(S, 'p_star', [50.0], workers=0, progress=False)", ("workers",), True),
    (
        "workers = -1",
        "bm.sweep(S, 'p_star', [50.0], workers=-1, progress=False)",
        ("workers",),
        False,
    ),
    (
        "workers = 2.5",
        "bm.sweep(S, 'p_star', [50.0], workers=2.5, progress=False)",
        ("workers",),
        False,
    ),
    (
        "workers = '2'",
        "bm.sweep(S, 'p_star', [50.0], workers='2', progress=False)",
        ("workers",),
        False,
    ),
    (
        "workers = True",
        "bm.sweep(S, 'p_star', [50.0], workers=True, progress=False)",
        ("workers",),
        False,
    ),
    (
        "method 'paper' with rtol",
        "bm.sweep(S, 'p_star', [50.0], method='paper', rtol=1e-7, progress=False)",
        ("rtol",),
        False,
    ),
    (
        "method 'foo'",
        "bm.sweep(S, 'p_star', [50.0], method='foo', progress=False)",
        ("method",),
        False,
    ),
    (
        "unknown option foo = 1",
        "bm.sweep(S, 'p_star', [50.0], foo=1, progress=False)",
        ("foo",),
        False,
    ),
    (
        "unknown option with error_bars",
        "bm.sweep(S, 'p_star', [50.0], error_bars=True, foo=1, progress=False)",
        ("foo",),
        False,
    ),
    ("rtol = 0", "bm.sweep(S, 'p_star', [50.0], rtol=0.0, progress=False)", ("rtol",), False),
    (
        "out = a directory",
        "bm.sweep(S, 'p_star', [50.0], out=str(tmp), progress=False)",
        (TMP, "out"),
        False,
    ),
    (
        "out = /proc/x.csv (unwritable)",
        "bm.sweep(S, 'p_star', [50.0], out='/proc/x.csv', progress=False)",
        ("/proc/x.csv", "out"),
        False,
    ),
    (
        "out file of a sweep over another param",
        "f = str(tmp / 's.csv')\nbm.sweep(S, 'p_star', [50.0], out=f, progress=False)\nbm.sweep(S, 'omega0', [10.0], out=f, progress=False)",
        ("s.csv",),
        True,
    ),
    (
        "out file with error bars, resumed without",
        "f = str(tmp / 's.csv')\nbm.sweep(S, 'p_star', [50.0], out=f, error_bars=True, progress=False)\nbm.sweep(S, 'p_star', [50.0], out=f, progress=False)",
        ("s.csv",),
        False,
    ),
    (
        "out file binary garbage",
        "f = tmp / 's.csv'\nf.write_bytes(bytes(range(256)))\nbm.sweep(S, 'p_star', [50.0], out=str(f), progress=False)",
        ("s.csv",),
        False,
    ),
    (
        "out file written for another scene (omega0 = 10), resumed with omega0 = 5",
        "f = str(tmp / 's.csv')\nbm.sweep(S, 'p_star', [50.0, 60.0], out=f, progress=False)\n"
        "bm.sweep(S.replace(omega0=5.0), 'p_star', [50.0, 60.0], out=f, progress=False)",
        ("s.csv", "scene"),
        True,
    ),
    (
        "out file written with ida, resumed with method paper",
        "f = str(tmp / 's.csv')\nbm.sweep(S, 'p_star', [50.0, 60.0], out=f, progress=False)\n"
        "bm.sweep(S, 'p_star', [50.0, 60.0], out=f, method='paper', progress=False)",
        ("s.csv", "method"),
        False,
    ),
    (
        "out file written at rtol 1e-7, resumed at rtol 1e-3",
        "f = str(tmp / 's.csv')\nbm.sweep(S, 'p_star', [50.0], out=f, rtol=1e-7, progress=False)\n"
        "bm.sweep(S, 'p_star', [50.0], out=f, rtol=1e-3, progress=False)",
        ("s.csv", "rtol"),
        False,
    ),
]:
    add(
        "sweep",
        f"sweep {desc}",
        code=code,
        names=names,
        quick=q,
        tol=names == ("rtol",),
        check="sweep_ok(r)",
    )
# the silent resumes are wrong if they differ from a fresh sweep of what was asked
for c in CASES[-3:]:
    last = c.code.splitlines()[-1].replace(", out=f", "")
    c.check = f"sweep_ok(r, ref={last})"
for desc, code, chk, q in [
    (
        "two points, equal to stopping_time",
        "bm.sweep(S, 'p_star', [50.0, 60.0], progress=False)",
        "sweep_ok(r, ref_T=[bm.stopping_time(S.replace(p_star=50.0), rtol=1e-8), bm.stopping_time(S.replace(p_star=60.0), rtol=1e-8)], rel=1e-4)",
        True,
    ),
    (
        "duplicate values",
        "bm.sweep(S, 'p_star', [50.0, 50.0], progress=False)",
        "sweep_ok(r)",
        False,
    ),
    (
        "n_elements = [10, 20] (floats that are integers)",
        "bm.sweep(S, 'n_elements', [10, 20], progress=False)",
        "sweep_ok(r)",
        False,
    ),
    (
        "two processes",
        "bm.sweep(S, 'p_star', [50.0, 60.0], workers=2, progress=False)",
        "sweep_ok(r, ref=bm.sweep(S, 'p_star', [50.0, 60.0], progress=False))",
        False,
    ),
    (
        "resumed from a file whose last row was cut",
        "f = tmp / 's.csv'\nbm.sweep(S, 'p_star', [50.0, 60.0], out=str(f), progress=False)\n"
        "f.write_text(f.read_text()[:-25])\nbm.sweep(S, 'p_star', [50.0, 60.0, 70.0], out=str(f), progress=False)\n"
        "bm.sweep(S, 'p_star', [50.0, 60.0, 70.0], out=str(f), progress=False)",
        "sweep_ok(r, ref=bm.sweep(S, 'p_star', [50.0, 60.0, 70.0], progress=False), rows=(tmp / 's.csv', 3))",
        True,
    ),
    (
        "out file empty (0 bytes)",
        "f = tmp / 's.csv'\nf.write_text('')\nbm.sweep(S, 'p_star', [50.0], out=str(f), progress=False)",
        "sweep_ok(r)",
        False,
    ),
    (
        "with error bars",
        "bm.sweep(S, 'p_star', [50.0], error_bars=True, progress=False)",
        "sweep_ok(r)",
        False,
    ),
    (
        "paper method",
        "bm.sweep(S, 'p_star', [50.0], method='paper', progress=False)",
        "sweep_ok(r)",
        False,
    ),
]:
    add("sweep", f"sweep {desc}", "run", code, check=chk, quick=q)
add(
    "sweep",
    "sweep resumed from a file cut inside its header ('p_st')",
    "either",
    "f = tmp / 's.csv'\nf.write_text('p_st')\nbm.sweep(S, 'p_star', [50.0], out=str(f), progress=False)",
    names=("s.csv",),
    check="sweep_ok(r)",
)
add(
    "sweep",
    "sweep p_star = [1e300]",
    "either",
    "bm.sweep(S, 'p_star', [1e300], progress=False)",
    names=("p_star",),
    check="sweep_ok(r)",
)

# ---- Ctrl-C, files, cluster (issue 24) ---------------------------------------------------
# A cut run: ``cut(at)`` is a progress report that raises KeyboardInterrupt past t = at; the
# case catches the bm.Interrupted it must raise and returns it (its check: cut_ok).
CUT = (
    "import io\n"
    "from brake_mol.progress import Progress\n"
    "class cut(Progress):\n"
    "    def __init__(self, t_end, at):\n"
    "        super().__init__(t_end, stream=io.StringIO(), interval=0.0); self.at = at\n"
    "    def update(self, t, omega, steps):\n"
    "        if t > self.at: raise KeyboardInterrupt\n"
)


def _cut_case(desc, call, at, q=False):
    code = CUT + f"try:\n    {call}\n    r = None\nexcept bm.Interrupted as e:\n    r = e\nr"
    add("interrupt", desc, "run", code, check=f"cut_ok(r, {at!r})", quick=q)


for desc, call, at, q in [
    ("ida run cut", "bm.simulate(B, progress=cut(0.5, 0.05))", 0.05, True),
    ("cvode run cut", "bm.simulate(B, 'cvode', progress=cut(0.5, 0.05))", 0.05, False),
    (
        "exact inclusion cut",
        "bm.simulate(B.replace(friction='switching'), progress=cut(0.5, 0.05))",
        0.05,
        False,
    ),
    (
        "paper scheme cut between blocks",
        "bm.simulate(B.replace(t_end=3.0), 'paper', dt=1e-5, progress=cut(3.0, 0.5))",
        0.5,
        True,
    ),
    (
        "lumped wheel cut",
        "bm.simulate(B.replace(wheel_model='lumped'), progress=cut(0.5, 0.05))",
        0.05,
        False,
    ),
    (
        "pin-on-disc cut",
        "bm.simulate(B.replace(omega_prescribed=5.0), progress=cut(0.5, 0.05))",
        0.05,
        False,
    ),
    (
        "t_eval run cut",
        "bm.simulate(B, t_eval=np.linspace(0.01, 0.5, 50), progress=cut(0.5, 0.05))",
        0.05,
        False,
    ),
    (
        "fields off, cut",
        "bm.simulate(B, fields=False, energy=False, progress=cut(0.5, 0.05))",
        0.05,
        False,
    ),
    ("cut at the first step", "bm.simulate(B, progress=cut(0.5, 0.0))", 0.0, False),
    ("cut near t_end", "bm.simulate(B, progress=cut(0.5, 0.45))", 0.45, False),
    ("stop-time query cut", "bm.stopping_time(B, progress=cut(0.5, 0.05))", 0.05, False),
    (
        "cvode pin-on-disc cut",
        "bm.simulate(B.replace(omega_prescribed=5.0), 'cvode', progress=cut(0.5, 0.05))",
        0.05,
        False,
    ),
]:
    _cut_case(desc, call, at, q)

# a sweep cut at its third point: the two points before it kept, the file resumable
SWEEP_CUT = (
    "import importlib\n"
    "run = importlib.import_module('brake_mol.sweeps.run')\n"
    "real, n = run.point_task, [0]\n"
    "def task(*a, **k):\n"
    "    n[0] += 1\n"
    "    if n[0] == 3: raise KeyboardInterrupt\n"
    "    return real(*a, **k)\n"
    "run.point_task = task\n"
    "try:\n"
    "    bm.sweep(S, 'p_star', [100.0, 200.0, 300.0, 400.0], out=str(tmp / 's.csv'), progress=False)\n"
    "    r = None\n"
    "except bm.Interrupted as e:\n"
    "    r = e\n"
    "finally:\n"
    "    run.point_task = real\n"
    "r"
)
add(
    "interrupt",
    "sweep cut at its third point",
    "run",
    SWEEP_CUT,
    check="sweep_cut_ok(r, 2, tmp / 's.csv')",
    quick=True,
)
add(
    "interrupt",
    "sweep cut, then resumed",
    "run",
    SWEEP_CUT
    + "\nres = bm.sweep(S, 'p_star', [100.0, 200.0, 300.0, 400.0], out=str(tmp / 's.csv'), progress=False)\n(res, r)",
    check="sweep_ok(r[0]) if r[0].meta['from_file'] == 2 else (False, r[0].meta)",
)
FIT_CUT = (
    "import importlib\n"
    "runs = importlib.import_module('brake_mol.identification.runs')\n"
    "real, n = runs._forward, [0]\n"
    "def fwd(*a):\n"
    "    n[0] += 1\n"
    "    if n[0] == {k}: raise KeyboardInterrupt\n"
    "    return real(*a)\n"
    "runs._forward = fwd\n"
    "t = np.linspace(0.01, 0.5, 30)\n"
    "sol = bm.simulate(B.replace(friction='switching'), t_eval=t, fields=False, energy=False)\n"
    "data = bm.Measurements.from_solution(sol, ['omega'], t=t, noise=0.01, seed=1, sigma=0.01)\n"
    "try:\n"
    "    bm.identify(B.replace(lambda1=0.3), data, fit={{'lambda1': (0.05, 1.0)}})\n"
    "    r = None\n"
    "except bm.Interrupted as e:\n"
    "    r = e\n"
    "finally:\n"
    "    runs._forward = real\n"
    "r"
)
add(
    "interrupt", "fit cut at its 5th forward run", "run", FIT_CUT.format(k=5), check="fit_cut_ok(r)"
)
add(
    "interrupt",
    "fit cut at its first forward run",
    "run",
    FIT_CUT.format(k=1),
    check="fit_cut_ok(r, nothing=True)",
)

# files: one sweep per out file, atomic writes, format versions
FULL = (
    "import os, errno\n"
    "real = os.fsync\n"
    "def full(fd): raise OSError(errno.ENOSPC, 'No space left on device')\n"
    "os.fsync = full\n"
    "try:\n"
    "    {call}\n"
    "finally:\n"
    "    os.fsync = real\n"
)
for desc, prep, call in [
    (
        "Solution.to_csv on a full disk",
        "sol = bm.simulate(B, fields=False)",
        "sol.to_csv(write('old.csv', 'old'))",
    ),
    (
        "Solution.to_netcdf on a full disk",
        "sol = bm.simulate(B, fields=False)",
        "sol.to_netcdf(write('old.nc', 'old'))",
    ),
    (
        "SweepResult.to_csv on a full disk",
        "res = bm.sweep(S, 'p_star', [200.0], progress=False)",
        "res.to_csv(write('old.csv', 'old'))",
    ),
    (
        "SweepResult.to_netcdf on a full disk",
        "res = bm.sweep(S, 'p_star', [200.0], progress=False)",
        "res.to_netcdf(write('old.nc', 'old'))",
    ),
    (
        "Measurements.to_csv on a full disk",
        "m = bm.Measurements(np.array([0.1, 0.2]), omega=np.array([1.0, 0.9]))",
        "m.to_csv(write('old.csv', 'old'))",
    ),
    (
        "a sweep's out file on a full disk",
        "pass",
        "bm.sweep(S, 'p_star', [200.0], out=write('old.csv', 'old'), progress=False, on_mismatch='overwrite')",
    ),
]:
    add(
        "files",
        desc,
        code=prep + "\n" + FULL.format(call=call),
        names=("old.",),
        vals=("!No space left",),
    )
add(
    "files",
    "a sweep on an out file another sweep owns",
    code="from brake_mol.sweeps.lock import owning\nfrom pathlib import Path\n"
    "with owning(Path(tmp / 'busy.csv')):\n    bm.sweep(S, 'p_star', [200.0], out=str(tmp / 'busy.csv'), progress=False)",
    names=("busy.csv",),
    vals=("!in use by another sweep (process",),
    quick=True,
)
add(
    "files",
    "a stale lock file (its owner died) does not hold the sweep",
    "run",
    "write('s.csv.lock', '')\nwrite('s.csv.lock.owner', 'process 1 on nowhere since 1999')\n"
    "bm.sweep(S, 'p_star', [200.0], out=str(tmp / 's.csv'), progress=False)",
    check="sweep_ok(r)",
)
for desc, code, names, vals in [
    (
        "load_sweep of a newer sweep CSV format",
        "res = bm.sweep(S, 'p_star', [200.0], out=str(tmp / 's.csv'), progress=False)\n"
        "t = (tmp / 's.csv').read_text().replace('# format: 2', '# format: 9')\nbm.load_sweep(write('n.csv', t))",
        ("n.csv",),
        ("!format 9",),
    ),
    (
        "load_solution of a newer CSV format",
        "bm.simulate(B, fields=False).to_csv(tmp / 'r.csv')\n"
        "t = (tmp / 'r.csv').read_text().replace('# format: 2', '# format: 8')\nbm.load_solution(write('n.csv', t))",
        ("n.csv",),
        ("!format 8",),
    ),
    (
        "Measurements.from_csv of a newer format",
        "bm.Measurements(np.array([0.1, 0.2]), omega=np.array([1.0, 0.9])).to_csv(tmp / 'm.csv')\n"
        "t = (tmp / 'm.csv').read_text().replace('# format: 1', '# format: 4')\nbm.Measurements.from_csv(write('n.csv', t))",
        ("n.csv",),
        ("!format 4",),
    ),
    (
        "load_sweep of a newer NetCDF format",
        "import h5py\nres = bm.sweep(S, 'p_star', [200.0], progress=False)\nres.to_netcdf(tmp / 's.nc')\n"
        "f = h5py.File(tmp / 's.nc', 'a'); f.attrs['brake_mol_format'] = 7; f.close()\nbm.load_sweep(tmp / 's.nc')",
        ("load_sweep",),
        ("!format 7",),
    ),
    (
        "load_solution of a newer NetCDF format",
        "import h5py\nbm.simulate(B, fields=False).to_netcdf(tmp / 'r.nc')\n"
        "f = h5py.File(tmp / 'r.nc', 'a'); f.attrs['brake_mol_format'] = 6; f.close()\nbm.load_solution(tmp / 'r.nc')",
        ("r.nc",),
        ("!format 6",),
    ),
    ("load_sweep of an empty file", "bm.load_sweep(write('e.csv', ''))", ("e.csv",), ()),
    (
        "load_sweep of a Solution CSV",
        "bm.simulate(B, fields=False).to_csv(tmp / 'r.csv')\nbm.load_sweep(tmp / 'r.csv')",
        ("r.csv",),
        (),
    ),
    ("load_sweep of a directory", "bm.load_sweep(tmp)", ("load_sweep",), ()),
    ("load_sweep of a missing file", "bm.load_sweep(tmp / 'none.csv')", ("none.csv",), ()),
    (
        "Solution.to_csv into a directory",
        "bm.simulate(B, fields=False).to_csv(tmp)",
        ("to_csv",),
        (),
    ),
    (
        "Solution.to_csv into a missing folder",
        "bm.simulate(B, fields=False).to_csv(tmp / 'no' / 'x.csv')",
        ("x.csv",),
        (),
    ),
    (
        "SweepResult.to_csv into a missing folder",
        "bm.sweep(S, 'p_star', [200.0], progress=False).to_csv(tmp / 'no' / 'x.csv')",
        ("x.csv",),
        (),
    ),
    (
        "Measurements.to_csv into a missing folder",
        "bm.Measurements(np.array([0.1, 0.2]), omega=np.array([1.0, 0.9])).to_csv(tmp / 'no' / 'x.csv')",
        ("x.csv",),
        (),
    ),
    (
        "sweep out into a missing folder",
        "bm.sweep(S, 'p_star', [200.0], out=str(tmp / 'no' / 'x.csv'), progress=False)",
        ("x.csv",),
        (),
    ),
]:
    add("files", desc, code=code, names=names, vals=vals)
add(
    "files",
    "an atomic rewrite keeps the file's mode",
    "run",
    "import os\np = write('m.csv', 'x')\nos.chmod(p, 0o640)\n"
    "bm.Measurements(np.array([0.1, 0.2]), omega=np.array([1.0, 0.9])).to_csv(p)\n"
    "oct(os.stat(p).st_mode & 0o777)",
    check="(r == '0o640', r)",
)

# the cluster: no plain TCP to another machine, TLS only with certificates
SW1 = "bm.sweep(S, 'p_star', [200.0], engine='dask', scheduler="
MEAS = "bm.Measurements(np.array([0.1, 0.2, 0.3]), omega=np.array([9.0, 8.0, 7.0]))"
for desc, code, names, vals, q in [
    ("sweep on a plain-TCP scheduler of another machine", SW1 + "'tcp://10.1.2.3:8786')",
     ("tcp://10.1.2.3:8786",), ("!runs the code any client sends",), True),
    ("sweep on a scheduler address without a port", SW1 + "'tcp://10.1.2.3')",
     ("tcp://10.1.2.3",), ("!plain tcp://",), False),
    ("sweep on a public address", SW1 + "'tcp://8.8.8.8:8786')", ("tcp://8.8.8.8:8786",),
     ("!ssh",), False),
    ("sweep on a websocket scheduler of another machine", SW1 + "'ws://10.1.2.3:8786')",
     ("ws://10.1.2.3:8786",), ("!plain ws://",), False),
    ("sweep on a TLS scheduler without certificates", SW1 + "'tls://10.1.2.3:8786')",
     ("tls://10.1.2.3:8786",), ("!needs certificates",), False),
    ("sweep with a scheduler file of another machine",
     SW1 + "write('s.json', '{\"address\": \"tcp://10.9.9.9:8786\"}'))", ("s.json",),
     ("!plain tcp://",), False),
    ("sweep with a scheduler file that is not JSON", SW1 + "write('s.json', 'tcp://127.0.0.1:1'))",
     ("s.json",), ("!not a scheduler file",), False),
    ("sweep with a scheduler file without an address",
     SW1 + "write('s.json', '{\"type\": \"Scheduler\"}'))", ("s.json",),
     ("!not a scheduler file",), False),
    ("identify on a plain-TCP scheduler of another machine",
     f"bm.identify(B, {MEAS}, fit=['lambda1'], engine='dask', scheduler='tcp://10.1.2.3:8786')",
     ("tcp://10.1.2.3:8786",), ("!runs the code",), False),
    ("security with the local engine", "bm.sweep(S, 'p_star', [200.0], security=object())",
     ("security",), ("!engine='dask'",), False),
    ("cluster_security of a folder without certificates",
     "from brake_mol.parallel.security import cluster_security\ncluster_security(tmp)",
     ("ca.pem",), ("!python -m brake_mol.parallel.security",), False),
]:  # fmt: skip
    add("cluster", desc, code=code, names=names, vals=vals, quick=q)
add(
    "cluster",
    "certificates made, and their key private",
    "run",
    "import os\nfrom brake_mol.parallel.security import make_certificates\np = make_certificates(tmp / 'c')\n"
    "(sorted(x.name for x in p.values()), oct(os.stat(p['key']).st_mode & 0o777))",
    check="(r == (['ca.pem', 'node.key', 'node.pem'], '0o600'), r)",
)
add(
    "cluster",
    "a loopback address is allowed (then no scheduler answers)",
    "either",
    "from brake_mol.parallel.security import check_address\ncheck_address('tcp://127.0.0.1:1', None)\n'allowed'",
    check="(r == 'allowed', r)",
)

# the fixed-step scheme: steps counted as it counts them, its record bounded
for desc, code, names, vals in [
    (
        "paper dt just past 1e9 steps",
        "bm.simulate(B.replace(t_end=1.0), 'paper', dt=1.0 / (1e9 + 2))",
        ("dt", "t_end"),
        ("!1e+09",),
    ),
    (
        "paper save_every = 1 over 2e8 steps",
        "bm.simulate(B.replace(t_end=2.0), 'paper', dt=1e-8, save_every=1)",
        ("save_every",),
        ("!GiB",),
    ),
    (
        "paper fields over 5e7 saved rows",
        "bm.simulate(B.replace(t_end=0.5), 'paper', dt=1e-8, save_every=1)",
        ("save_every",),
        ("!raise save_every",),
    ),
]:
    add("method", desc, code=code, names=names, vals=vals)

# the CLI: its own flags in its messages
for desc, argv, names, vals in [
    (
        "--allow-unstable with ida",
        ["run", "example1", "--allow-unstable"],
        ("--allow-unstable",),
        ("!--method paper",),
    ),
    (
        "paper dt above the limit names --allow-unstable",
        ["run", "example1", "--method", "paper", "--dt", "0.01"],
        ("dt",),
        ("!--allow-unstable",),
    ),
    (
        "--tls without --engine dask",
        ["sweep", "example3", "p_star", "100", "--tls", "certs"],
        ("--tls",),
        ("!--engine dask",),
    ),
    (
        "--tls of a folder without certificates",
        ["sweep", "example3", "p_star", "100", "--engine", "dask", "--tls", "nocerts"],
        ("nocerts",),
        ("!python -m brake_mol.parallel.security",),
    ),
    (
        "--scheduler of another machine over plain TCP",
        [
            "sweep",
            "example3",
            "p_star",
            "100",
            "--engine",
            "dask",
            "--scheduler",
            "tcp://10.1.2.3:8786",
        ],
        ("tcp://10.1.2.3:8786",),
        ("!--tls DIR",),
    ),
    (
        "identify --scheduler of another machine",
        [
            "identify",
            "example1",
            "d.csv",
            "--fit",
            "lambda1",
            "--engine",
            "dask",
            "--scheduler",
            "tcp://10.1.2.3:8786",
        ],
        ("tcp://10.1.2.3:8786", "d.csv"),
        (),
    ),
    (
        "identify --tls without --engine dask",
        ["identify", "example1", "d.csv", "--fit", "lambda1", "--tls", "certs"],
        ("--tls",),
        ("!--engine dask",),
    ),
]:
    add(
        "cli",
        desc,
        argv=argv,
        names=names,
        vals=vals,
        files={"d.csv": "t,omega\n0.1,9.9\n0.2,9.8\n0.3,9.7\n"},
    )
add(
    "cli",
    "sweep --overwrite on a fresh file",
    "run",
    argv=["sweep", "example3", "p_star", "100,200", "--csv", "fresh.csv", "--overwrite", "--quiet"],
    check="files:fresh.csv",
)

# ---- TOML -------------------------------------------------------------------------------
TN = ("TOML", "toml")
for desc, code, names, vals, q in [
    ("malformed text 'c2 = '", "bm.Scene.from_toml('c2 = ')", TN, (), True),
    ("duplicate key", "bm.Scene.from_toml('c2 = 1.0\\nc2 = 2.0')", TN + ("c2",), (), False),
    (
        "binary file",
        "bm.Scene.from_toml(write('bin.toml', bytes(range(256))))",
        ("bin.toml",),
        (),
        True,
    ),
    (
        "non-UTF-8 file (latin-1 e-acute in a comment)",
        "bm.Scene.from_toml(write('latin.toml', 'c2 = 50.0 # caf\\xe9\\n'.encode('latin-1')))",
        ("latin.toml",),
        (),
        True,
    ),
    ("None", "bm.Scene.from_toml(None)", ("None", "NoneType", "source"), (), True),
    ("an int 5", "bm.Scene.from_toml(5)", ("5", "int", "source"), (), False),
    (
        "text '[p_star]' only (no newline)",
        "bm.Scene.from_toml('[p_star]')",
        ("p_star",),
        ("!table", "!t and p"),
        True,
    ),
    (
        "text '[p_star]\\n' (empty table)",
        "bm.Scene.from_toml('[p_star]\\n')",
        ("p_star",),
        (),
        False,
    ),
    (
        "strings in a [p_star] table",
        'bm.Scene.from_toml(\'[p_star]\\nt = ["a"]\\np = ["b"]\\n\')',
        ("p_star",),
        (),
        True,
    ),
    (
        "[p_star] lengths differ",
        "bm.Scene.from_toml('[p_star]\\nt = [0.0, 1.0]\\np = [0.0]\\n')",
        ("p_star",),
        (),
        False,
    ),
    (
        "[p_star] extra key",
        "bm.Scene.from_toml('[p_star]\\nt = [0.0]\\np = [1.0]\\nq = [1.0]\\n')",
        ("p_star",),
        ("q",),
        False,
    ),
    (
        "[p_star] t a scalar",
        "bm.Scene.from_toml('[p_star]\\nt = 0.0\\np = 1.0\\n')",
        ("p_star",),
        (),
        False,
    ),
    (
        "[p_star] negative force",
        "bm.Scene.from_toml('[p_star]\\nt = [0.0, 1.0]\\np = [0.0, -5.0]\\n')",
        ("p_star",),
        ("-5",),
        False,
    ),
    ("unknown key foo", "bm.Scene.from_toml('foo = 1\\n')", ("foo",), (), True),
    ("unknown key C2 (case)", "bm.Scene.from_toml('C2 = 1.0\\n')", ("C2",), (), False),
    ("unknown table [foo]", "bm.Scene.from_toml('[foo]\\nx = 1\\n')", ("foo",), (), False),
    ("example = 7", "bm.Scene.from_toml('example = 7\\n')", ("example",), ("7",), True),
    (
        "example = '1' (a string)",
        "bm.Scene.from_toml('example = \"1\"\\n')",
        ("example",),
        ("'1'",),
        False,
    ),
    (
        "example = true",
        "bm.Scene.from_toml('example = true\\n')",
        ("example",),
        ("True", "true"),
        False,
    ),
    ("example = 1.5", "bm.Scene.from_toml('example = 1.5\\n')", ("example",), ("1.5",), False),
    (
        "n_elements = 10.5",
        "bm.Scene.from_toml('n_elements = 10.5\\n')",
        ("n_elements",),
        ("10.5",),
        False,
    ),
    (
        "n_elements = '10'",
        "bm.Scene.from_toml('n_elements = \"10\"\\n')",
        ("n_elements",),
        ("'10'",),
        False,
    ),
    ("p_star = '100'", "bm.Scene.from_toml('p_star = \"100\"\\n')", ("p_star",), ("'100'",), False),
    ("p_star = nan", "bm.Scene.from_toml('p_star = nan\\n')", ("p_star",), ("nan",), True),
    (
        "p_star = [1, 2] (an array)",
        "bm.Scene.from_toml('p_star = [1.0, 2.0]\\n')",
        ("p_star",),
        (),
        False,
    ),
    ("t_end = inf", "bm.Scene.from_toml('t_end = inf\\n')", ("t_end",), ("inf",), False),
    (
        "c2 = 1e400 (overflows to inf)",
        "bm.Scene.from_toml('c2 = 1e400\\n')",
        ("c2",),
        ("inf",),
        False,
    ),
    (
        "wheel_model = 'FIELD'",
        "bm.Scene.from_toml('wheel_model = \"FIELD\"\\n')",
        ("wheel_model",),
        ("FIELD",),
        False,
    ),
    (
        "thermal_expansion = 1",
        "bm.Scene.from_toml('thermal_expansion = 1\\n')",
        ("thermal_expansion",),
        ("1",),
        False,
    ),
    (
        "friction_law = 'x'",
        "bm.Scene.from_toml('friction_law = \"x\"\\n')",
        ("friction_law",),
        (),
        False,
    ),
    (
        "omega_prescribed = 'none' (TOML has no null)",
        "bm.Scene.from_toml('omega_prescribed = \"none\"\\n')",
        ("omega_prescribed",),
        ("none",),
        False,
    ),
    (
        "[omega_prescribed] with p instead of omega",
        "bm.Scene.from_toml('[omega_prescribed]\\nt = [0.0]\\np = [5.0]\\n')",
        ("omega_prescribed",),
        ("omega",),
        False,
    ),
    (
        "[omega_prescribed] negative speed",
        "bm.Scene.from_toml('[omega_prescribed]\\nt = [0.0, 1.0]\\nomega = [5.0, -5.0]\\n')",
        ("omega_prescribed",),
        ("-5",),
        False,
    ),
    (
        "a file that does not exist",
        "bm.Scene.from_toml(str(tmp / 'nope.toml'))",
        ("nope.toml",),
        (),
        True,
    ),
    ("a directory", "bm.Scene.from_toml(str(tmp))", (TMP,), (), False),
    ("Path to a directory", "bm.Scene.from_toml(tmp)", (TMP,), (), False),
    ("bytes b'c2 = 50.0'", "bm.Scene.from_toml(b'c2 = 50.0')", ("bytes", "source"), (), False),
    ("from_dict(None)", "bm.Scene.from_dict(None)", ("None", "dict", "mapping"), (), False),
    ("from_dict({'foo': 1})", "bm.Scene.from_dict({'foo': 1})", ("foo",), (), False),
    (
        "to_toml with a callable p_star",
        "B.replace(p_star=lambda t: 100.0).to_toml()",
        ("p_star",),
        (),
        True,
    ),
    (
        "text with a tab-indented key and garbage '\\x00'",
        "bm.Scene.from_toml('c2 = 1.0\\n\\x00\\n')",
        TN,
        (),
        False,
    ),
]:
    add(
        "toml",
        f"from_toml {desc}" if "from_" not in desc and "to_toml" not in desc else desc,
        code=code,
        names=names,
        vals=vals,
        quick=q,
    )
add(
    "toml",
    "from_toml a file with a UTF-8 BOM (read it, or refuse it clearly)",
    "either",
    "bm.Scene.from_toml(write('bom.toml', '\\ufeffc2 = 50.0\\n'.encode('utf-8')))",
    names=("bom.toml",),
    check="scene_is(r, c2=50.0)",
)
add(
    "toml",
    "from_toml('') (empty text: the default scene, or a clear error)",
    "either",
    "bm.Scene.from_toml('')",
    names=("empty", "''", '""'),
    check="scene_is(r, bm.Scene())",
    quick=True,
)
for desc, code, chk, q in [
    (
        "a path containing '=' (str)",
        "bm.Scene.from_toml(write('a=b.toml', 'c2 = 50.0\\n'))",
        "scene_is(r, c2=50.0)",
        True,
    ),
    (
        "a path containing '=' (Path)",
        "bm.Scene.from_toml(Path(write('a=b.toml', 'c2 = 50.0\\n')))",
        "scene_is(r, c2=50.0)",
        False,
    ),
    (
        "an empty file: the defaults",
        "bm.Scene.from_toml(write('e.toml', ''))",
        "scene_is(r, bm.Scene())",
        False,
    ),
    (
        "a file without .toml suffix",
        "bm.Scene.from_toml(write('scene.txt', 'c2 = 50.0\\n'))",
        "scene_is(r, c2=50.0)",
        False,
    ),
    (
        "example = 3 with overrides, simulated",
        "bm.simulate(bm.Scene.from_toml('example = 3\\nt_end = 0.5\\nJ = 0.05\\n'))",
        "sol_ok(r, stopped=True)",
        True,
    ),
    (
        "[p_star] points",
        "bm.Scene.from_toml('[p_star]\\nt = [0.0, 1.0]\\np = [0.0, 100.0]\\n')",
        "scene_is(r, p_star=bm.PiecewiseLinear([0.0, 1.0], [0.0, 100.0]))",
        False,
    ),
    (
        "inline table p_star = {t = [...], p = [...]}",
        "bm.Scene.from_toml('p_star = {t = [0.0, 1.0], p = [0.0, 100.0]}\\n')",
        "scene_is(r, p_star=bm.PiecewiseLinear([0.0, 1.0], [0.0, 100.0]))",
        False,
    ),
    (
        "dotted keys p_star.t / p_star.p",
        "bm.Scene.from_toml('p_star.t = [0.0, 1.0]\\np_star.p = [0.0, 100.0]\\n')",
        "scene_is(r, p_star=bm.PiecewiseLinear([0.0, 1.0], [0.0, 100.0]))",
        False,
    ),
    (
        "[omega_prescribed] points, simulated",
        "bm.simulate(bm.Scene.from_toml('n_elements = 10\\nt_end = 0.5\\n[omega_prescribed]\\nt = [0.0, 0.25]\\nomega = [0.0, 5.0]\\n'))",
        "sol_ok(r)",
        False,
    ),
    (
        "omega_prescribed = 5",
        "bm.Scene.from_toml('omega_prescribed = 5\\n')",
        "scene_is(r, omega_prescribed=5.0)",
        False,
    ),
    (
        "round trip of points and a driven wheel",
        "sc = B.replace(p_star=bm.PiecewiseLinear([0.0, 0.2], [0.0, 100.0]), omega_prescribed=bm.PrescribedSpeed([0.0, 0.5], [1.0, 5.0]), theta_amb=-5.0)\n"
        "(sc, bm.Scene.from_toml(sc.to_toml()))",
        "(r[0] == r[1], 'round trip')",
        True,
    ),
    (
        "round trip of every default",
        "bm.Scene.from_toml(bm.Scene().to_toml())",
        "scene_is(r, bm.Scene())",
        False,
    ),
    (
        "from_dict with example and a points table",
        "bm.Scene.from_dict({'example': 3, 'p_star': {'t': [0.0, 1.0], 'p': [0.0, 1.0]}})",
        "scene_is(r, n_elements=10, p_star=bm.PiecewiseLinear([0.0, 1.0], [0.0, 1.0]))",
        False,
    ),
]:
    add(
        "toml",
        f"from_toml {desc}" if not desc.startswith(("round", "from_dict")) else desc,
        "run",
        code,
        check=chk,
        quick=q,
    )

# ---- CLI --------------------------------------------------------------------------------
RUN = ["run", "example1", "--set", "n_elements=10", "--set", "t_end=0.5", "--quiet"]
STOP = [
    "stop-time",
    "example1",
    "--set",
    "n_elements=10",
    "--set",
    "t_end=0.5",
    "--set",
    "J=0.05",
    "--quiet",
]


def sweep_argv(values: str, *extra: str) -> list[str]:
    return [
        "sweep",
        "example3",
        "p_star",
        values,
        "--set",
        "t_end=0.5",
        "--set",
        "J=0.05",
        "--quiet",
        *extra,
    ]


for desc, argv, names, q in [
    ("run example5", ["run", "example5", "--quiet"], ("example",), True),
    ("run example0", ["run", "example0", "--quiet"], ("example",), False),
    ("run examplex", ["run", "examplex", "--quiet"], ("examplex",), False),
    ("run a missing file nope.toml", ["run", "nope.toml", "--quiet"], ("nope.toml",), True),
    ("run a directory as SCENE", ["run", "{tmp}", "--quiet"], (TMP,), False),
    ("run a malformed TOML file", ["run", "{tmp}/bad.toml", "--quiet"], ("bad.toml",), False),
    ("run a non-UTF-8 TOML file", ["run", "{tmp}/latin.toml", "--quiet"], ("latin.toml",), True),
    (
        "run a TOML file with an unknown key",
        ["run", "{tmp}/unk.toml", "--quiet"],
        ("foo", "unk.toml"),
        False,
    ),
    ("--set without '='", RUN + ["--set", "n_elements"], ("n_elements", "--set"), True),
    ("--set foo=1 (unknown field)", RUN + ["--set", "foo=1"], ("foo",), True),
    ("--set n_elements=abc", RUN + ["--set", "n_elements=abc"], ("n_elements",), False),
    ("--set n_elements=2.5", RUN + ["--set", "n_elements=2.5"], ("n_elements",), False),
    ("--set =5 (empty name)", RUN + ["--set", "=5"], ("--set", "''"), False),
    ("--set p_star=-1", RUN + ["--set", "p_star=-1"], ("p_star",), False),
    ("--set p_star=[1,2]", RUN + ["--set", "p_star=[1,2]"], ("p_star",), False),
    (
        "--set thermal_expansion=1",
        RUN + ["--set", "thermal_expansion=1"],
        ("thermal_expansion",),
        False,
    ),
    (
        "--set regularization=TANH",
        RUN + ["--set", "regularization=TANH"],
        ("regularization",),
        False,
    ),
    ("--set c2=nan", RUN + ["--set", "c2=nan"], ("c2",), False),
    (
        "--set friction_law=x (Python only)",
        RUN + ["--set", "friction_law=x"],
        ("friction_law",),
        False,
    ),
    (
        "--set omega_prescribed=-1",
        RUN + ["--set", "omega_prescribed=-1"],
        ("omega_prescribed",),
        False,
    ),
    ("--method foo", RUN + ["--method", "foo"], ("--method", "method"), True),
    (
        "--rtol with --method paper (ignored)",
        RUN + ["--method", "paper", "--rtol", "1e-6"],
        ("--rtol", "rtol"),
        True,
    ),
    (
        "--atol with --method paper (ignored)",
        RUN + ["--method", "paper", "--atol", "1e-9"],
        ("--atol", "atol"),
        False,
    ),
    ("--dt with ida (ignored)", RUN + ["--dt", "0.001"], ("--dt", "dt"), True),
    (
        "--slip-sign with ida (ignored)",
        RUN + ["--slip-sign", "paper"],
        ("--slip-sign", "slip_sign"),
        False,
    ),
    ("--rtol 0", RUN + ["--rtol", "0"], ("rtol",), False),
    ("--rtol nan", RUN + ["--rtol", "nan"], ("rtol",), False),
    ("--rtol abc", RUN + ["--rtol", "abc"], ("rtol",), False),
    ("--atol -1", RUN + ["--atol", "-1"], ("atol",), False),
    ("--dt 0 --method paper", RUN + ["--method", "paper", "--dt", "0"], ("dt",), False),
    (
        "--dt 0.0021 --method paper on 50 elements, t_end 0.2 (unstable)",
        [
            "run",
            "example1",
            "--set",
            "n_elements=50",
            "--set",
            "t_end=0.2",
            "--method",
            "paper",
            "--dt",
            "0.0021",
            "--quiet",
        ],
        ("dt",),
        True,
    ),
    ("--plot to a directory", RUN + ["--plot", "{tmp}"], (TMP, "--plot"), True),
    ("--plot /proc/x.png (unwritable)", RUN + ["--plot", "/proc/x.png"], ("/proc/x.png",), True),
    ("--csv /proc/x.csv (unwritable)", RUN + ["--csv", "/proc/x.csv"], ("/proc/x.csv",), False),
    ("--csv to a directory", RUN + ["--csv", "{tmp}"], (TMP, "--csv"), False),
    ("--plot x.xyz (unknown format)", RUN + ["--plot", "{tmp}/x.xyz"], ("xyz",), False),
    (
        "--plot into a missing folder",
        RUN + ["--plot", "{tmp}/no/such/x.png"],
        ("x.png", "no/such"),
        False,
    ),
    (
        "--wheel-dt without wheel_model=field",
        RUN + ["--wheel-dt", "0.1"],
        ("--wheel-dt", "wheel_model"),
        False,
    ),
    (
        "--wheel-resolution -1 with the field",
        RUN + ["--set", "wheel_model=field", "--wheel-resolution", "-1"],
        ("--wheel-resolution",),
        False,
    ),
    (
        "--wheel-times a,b with the field",
        RUN + ["--set", "wheel_model=field", "--wheel-times", "a,b"],
        ("--wheel-times", "a,b"),
        False,
    ),
    (
        "--wheel-coupling monolithic with cvode",
        RUN + ["--set", "wheel_model=field", "--method", "cvode", "--wheel-coupling", "monolithic"],
        ("monolithic", "wheel_coupling", "wheel-coupling"),
        False,
    ),
    ("brake-mol (no command)", [], ("COMMAND", "command"), False),
    ("brake-mol foo (unknown command)", ["foo"], ("foo",), False),
    ("brake-mol run (no SCENE)", ["run"], ("SCENE",), False),
    ("sweep range 1:2 (two fields)", sweep_argv("1:2"), ("VALUES", "1:2"), True),
    ("sweep range 1:2:x", sweep_argv("1:2:x"), ("VALUES", "1:2:x"), False),
    ("sweep range 50:60:0 (no point)", sweep_argv("50:60:0"), ("VALUES", "values"), False),
    ("sweep range 50:60:-3", sweep_argv("50:60:-3"), ("VALUES", "-3"), False),
    ("sweep range 50:60:2.5", sweep_argv("50:60:2.5"), ("VALUES", "2.5"), False),
    ("sweep values a,b", sweep_argv("a,b"), ("VALUES", "a,b"), False),
    ("sweep values '' (empty)", sweep_argv(""), ("VALUES", "values"), False),
    ("sweep values nan,50", sweep_argv("nan,50"), ("VALUES", "values", "nan"), False),
    ("sweep param foo", ["sweep", "example3", "foo", "1,2", "--quiet"], ("foo",), False),
    ("sweep --workers 0", sweep_argv("50,60", "--workers", "0"), ("workers",), False),
    ("sweep --workers x", sweep_argv("50,60", "--workers", "x"), ("workers",), False),
    (
        "sweep --method paper --rtol 1e-7 (ignored)",
        sweep_argv("50,60", "--method", "paper", "--rtol", "1e-7"),
        ("rtol",),
        False,
    ),
    (
        "sweep --csv /proc/x.csv",
        sweep_argv("50,60", "--csv", "/proc/x.csv"),
        ("/proc/x.csv",),
        False,
    ),
    (
        "sweep --csv of another param",
        sweep_argv("50,60", "--csv", "{tmp}/om.csv"),
        ("om.csv",),
        False,
    ),
    (
        "stop-time of a driven wheel",
        STOP + ["--set", "omega_prescribed=5"],
        ("omega_prescribed",),
        True,
    ),
    (
        "stop-time --error-bar --method paper",
        STOP + ["--error-bar", "--method", "paper"],
        ("--error-bar", "paper"),
        False,
    ),
    ("stop-time --dt with ida (ignored)", STOP + ["--dt", "0.001"], ("--dt", "dt"), False),
    (
        "stop-time --method paper --rtol 1e-8 (ignored)",
        STOP + ["--method", "paper", "--rtol", "1e-8"],
        ("--rtol", "rtol"),
        False,
    ),
    (
        "validate --only foo (unknown section)",
        ["validate", "--only", "foo", "--outdir", "{tmp}"],
        ("foo", "--only"),
        False,
    ),
]:
    files = {
        "bad.toml": "c2 = \n",
        "latin.toml": "c2 = 50.0 # caf\xe9\n".encode("latin-1"),
        "unk.toml": "foo = 1\n",
        "om.csv": 'omega0,stop_time,error,wall_time\n10.0,0.2,"",0.1\n',
    }
    add("cli", desc, argv=argv, names=names, quick=q, files=files)
for desc, argv, chk, q in [
    (
        "run, CSV and plot written",
        RUN + ["--csv", "{tmp}/r.csv", "--plot", "{tmp}/r.png"],
        "files:r.csv,r.png",
        True,
    ),
    ("run a TOML file", ["run", "{tmp}/ok.toml", "--quiet"], "stdout:status", False),
    (
        "run --set omega_prescribed=5",
        RUN + ["--set", "omega_prescribed=5"],
        "stdout:prescribed",
        False,
    ),
    (
        "run --set omega_prescribed=none",
        RUN + ["--set", "omega_prescribed=none"],
        "stdout:status",
        False,
    ),
    (
        "run --method paper --dt 0.0005",
        RUN + ["--method", "paper", "--dt", "0.0005"],
        "stdout:status",
        False,
    ),
    ("run --plot x.pdf", RUN + ["--plot", "{tmp}/x.pdf"], "files:x.pdf", False),
    ("stop-time", STOP, "stdout:T* =", True),
    ("stop-time --error-bar", STOP + ["--error-bar"], "stdout:±", False),
    ("sweep 50,60 with --csv", sweep_argv("50,60", "--csv", "{tmp}/sw.csv"), "files:sw.csv", False),
    ("--help", ["--help"], "stdout:usage", False),
    ("run --help", ["run", "--help"], "stdout:usage", False),
    ("--version", ["--version"], "stdout:0.", True),
    ("the brake-mol entry point: --help", ["@entry", "--help"], "stdout:usage", False),
]:
    add(
        "cli",
        desc,
        "run",
        argv=argv,
        check=chk,
        quick=q,
        files={"ok.toml": "example = 1\nn_elements = 10\nt_end = 0.5\n"},
    )

# ---------------------------------------------------------------------------- worker side


def _worker_namespace(bm):
    import math

    import numpy as np

    B = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.5)
    ns = {
        "bm": bm,
        "np": np,
        "math": math,
        "Path": Path,
        "B": B,
        "S": B.replace(J=0.05),
        "P": B.replace(omega0=100.0, p_star=10.0),
        "B50": B.replace(n_elements=50, t_end=0.2),
        "RIGID": bm.Scene(
            c2=1e6, gamma=0.0, alpha=0.0, delta_w=0.0, n_elements=10, t_end=0.5, J=0.05
        ),
    }
    return ns


def _checks(bm, ns):
    """The helpers a case's check expression may call; each returns (sane, note)."""
    import math

    import numpy as np

    def sol_ok(
        sol,
        energy_tol="auto",
        const_omega=False,
        stopped=None,
        ref=None,
        rel=1e-5,
        n=None,
        xi_const=False,
    ):
        if not isinstance(sol, bm.Solution):
            return False, f"not a Solution: {type(sol).__name__}"
        bad = []
        sc = sol.scene
        for name in (
            "t",
            "omega",
            "tip_displacement",
            "tip_temperature",
            "wear",
            "pressure",
            "frictional_power",
            "slip",
        ):
            a = np.asarray(getattr(sol, name), dtype=float)
            if a.size == 0:
                bad.append(f"{name} empty")
            elif not np.all(np.isfinite(a)):
                bad.append(f"{name} not finite ({int(np.sum(~np.isfinite(a)))} values)")
        t, w = np.asarray(sol.t, float), np.asarray(sol.omega, float)
        if bad:
            return False, "; ".join(bad)
        if n is not None and t.size != n:
            bad.append(f"{t.size} outputs, expected {n}")
        if t.size > 1 and np.any(np.diff(t) <= 0):
            bad.append("t not increasing")
        if sol.status == "interrupted":
            bad.append("status interrupted")
        if sol.stop_time is None and n is None and not t[-1] >= sc.t_end * (1 - 1e-9):
            bad.append(f"ended at t = {t[-1]:.6g} < t_end = {sc.t_end:.6g} without a stop")
        if stopped is not None and (sol.stop_time is not None) != stopped:
            bad.append(f"stop_time = {sol.stop_time}, expected {'a stop' if stopped else 'none'}")
        if sc.omega_prescribed is None:
            w0 = sc.omega0
            if np.max(w) > w0 * (1 + 1e-6) + 1e-12:
                bad.append(f"omega rose to {np.max(w):.6g} > omega0 = {w0:.6g}")
            if np.min(w) < -1e-6 * w0:
                bad.append(f"omega fell to {np.min(w):.6g} < 0")
            ctol = 1e-9 if const_omega is True else float(const_omega)
            if const_omega and np.max(np.abs(w - w0)) > ctol * w0:
                bad.append(
                    f"omega changed by {np.max(np.abs(w - w0)):.3g} (> {ctol:g} omega0) "
                    "with (almost) no friction"
                )
        else:
            wp = sc.omega_prescribed_at(t)
            if np.max(np.abs(w - wp) / (1 + np.abs(wp))) > 1e-9:
                bad.append("omega differs from omega_prescribed(t)")
        if np.min(sol.pressure) < -1e-12 * max(1.0, float(np.max(np.abs(sol.pressure)))):
            bad.append(f"pressure < 0 ({np.min(sol.pressure):.3g})")
        xi = np.asarray(sol.wear, float)
        scale = max(1.0, float(np.max(np.abs(xi))))
        if xi.size > 1 and np.min(np.diff(xi)) < -1e-9 * scale:
            bad.append("wear decreased")
        if xi_const and np.max(np.abs(xi - sc.xi0)) > 1e-12 * scale:
            bad.append("wear changed with k_wear = 0")
        mismatch = None
        if sol.energy:
            mismatch = sol.relative_energy_mismatch()
            tol = (
                (1e-3 if sol.method in ("ida", "cvode") else None)
                if energy_tol == "auto"
                else energy_tol
            )
            if not math.isfinite(mismatch):
                bad.append(f"energy mismatch {mismatch}")
            elif tol is not None and mismatch > tol:
                bad.append(f"energy mismatch {mismatch:.3g} > {tol:g}")
        if ref is not None:
            tr, wr = np.asarray(ref.t, float), np.asarray(ref.omega, float)
            wi = np.interp(tr, t, w)
            d = float(np.max(np.abs(wi - wr))) / max(1e-300, float(np.max(np.abs(wr))))
            if (sol.stop_time is None) != (ref.stop_time is None):
                bad.append(f"stop {sol.stop_time} vs reference {ref.stop_time}")
            if not d <= rel:
                bad.append(f"omega differs from the reference by {d:.3g} (> {rel:g})")
        note = f"omega {w[0]:.6g} -> {w[-1]:.6g}, t_end {t[-1]:.6g}, stop {sol.stop_time}" + (
            f", energy mismatch {mismatch:.2g}" if mismatch is not None else ""
        )
        return (not bad), ("; ".join(bad) + " | " + note) if bad else note

    def T_ok(T, ref=None, rel=1e-6):
        if not isinstance(T, float):
            return False, f"not a float: {T!r}"
        if not (T == math.inf or (math.isfinite(T) and T > 0)):
            return False, f"T* = {T!r}"
        if ref is not None:
            if ref is None or (math.isinf(ref) != math.isinf(T)):
                return False, f"T* = {T!r}, reference {ref!r}"
            if math.isfinite(T) and abs(T - ref) > rel * abs(ref):
                return (
                    False,
                    f"T* = {T:.9g} differs from the reference {ref:.9g} by more than {rel:g}",
                )
        return True, f"T* = {T:.9g}" + (f" (reference {ref:.9g})" if ref is not None else "")

    def cut_ok(exc, at):
        """A run cut by Ctrl-C: bm.Interrupted (a KeyboardInterrupt) with the run up to where
        the solver was (past ``at``), finite, status "interrupted"."""
        if not isinstance(exc, bm.Interrupted) or not isinstance(exc, KeyboardInterrupt):
            return False, f"no bm.Interrupted raised: {type(exc).__name__}"
        sol = exc.solution
        if sol is None or sol.status != "interrupted":
            return False, f"partial = {type(exc.partial).__name__}"
        if not (sol.t[-1] >= at and np.all(np.isfinite(sol.omega))):
            return False, f"the record ends at t = {sol.t[-1]:g} (cut past {at:g})"
        return True, f"Interrupted at t = {sol.t[-1]:.6g}: {str(exc)[:80]}"

    def sweep_cut_ok(exc, n_done, path):
        if not isinstance(exc, bm.Interrupted) or exc.result is None:
            return False, f"no Interrupted with a result: {exc!r}"[:200]
        res = exc.result
        T = np.asarray(res.stop_times, float)
        rows = [
            ln for ln in Path(path).read_text().splitlines()[1:] if ln and not ln.startswith("#")
        ]
        ok = int(np.isfinite(T).sum()) == n_done and len(rows) == n_done
        return ok, f"{np.isfinite(T).sum()} points kept, {len(rows)} rows in the file: {exc}"[:300]

    def fit_cut_ok(exc, nothing=False):
        if not isinstance(exc, bm.Interrupted):
            return False, f"no Interrupted: {exc!r}"[:200]
        if nothing:
            return exc.fit is None, str(exc)[:200]
        f = exc.fit
        if f is None or f.success or not math.isnan(f.stderr["lambda1"]):
            return False, f"fit = {f!r}"[:200]
        return "interrupted" in f.summary(), str(exc)[:200]

    def sweep_ok(res, ref=None, ref_T=None, rel=1e-9, rows=None):
        if not isinstance(res, bm.SweepResult):
            return False, f"not a SweepResult: {type(res).__name__}"
        T = np.asarray(res.stop_times, float)
        errs = [e for e in res.failures if e]
        if errs:
            return False, f"{len(errs)} of {T.size} points failed: {errs[0][:160]}"
        if np.any(np.isnan(T)) or np.any(T <= 0):
            return False, f"T* = {T.tolist()}"
        if ref is not None:
            ref_T = list(ref.stop_times)
        if ref_T is not None:
            R = np.asarray(ref_T, float)
            if R.shape != T.shape or np.any(np.abs(T - R) > rel * np.abs(R)):
                return False, f"T* = {T.tolist()} but a fresh computation gives {R.tolist()}"
        if rows is not None:
            path, n = rows
            lines = [ln for ln in Path(path).read_text().splitlines()[1:] if ln.count(",") >= 3]
            if len(lines) < n:
                return False, f"{path.name} holds {len(lines)} complete rows, expected {n}"
        return True, f"T* = {T.tolist()}"

    def interp_ok(sol, ref, name, t, rel=1e-4):
        ok, note = sol_ok(sol, n=1)
        if not ok:
            return ok, note
        w = float(np.interp(t, ref.t, ref.omega))
        if abs(float(sol.omega[-1]) - w) > rel * abs(w):
            return False, f"omega({t}) = {float(sol.omega[-1])!r}, the full run gives {w!r}"
        return True, f"omega({t}) = {float(sol.omega[-1]):.9g} (full run {w:.9g})"

    def scene_is(scene, other=None, **fields):
        if not isinstance(scene, bm.Scene):
            return False, f"not a Scene: {type(scene).__name__}"
        if other is not None and scene != other:
            diff = [
                f.name
                for f in __import__("dataclasses").fields(scene)
                if getattr(scene, f.name) != getattr(other, f.name)
            ]
            return False, f"differs from the expected scene in {diff}"
        for k, v in fields.items():
            if getattr(scene, k) != v:
                return False, f"{k} = {getattr(scene, k)!r}, expected {v!r}"
        return True, "scene as expected"

    def rigid_T(s):
        return (
            s.J
            * (math.exp(s.lambda2 * s.h * s.omega0) - math.exp(s.lambda2 * s.h * s.stop_omega))
            / (s.lambda1 * s.lambda2 * s.h**2 * s.p_star)
        )

    return {
        "sol_ok": sol_ok,
        "T_ok": T_ok,
        "sweep_ok": sweep_ok,
        "cut_ok": cut_ok,
        "sweep_cut_ok": sweep_cut_ok,
        "fit_cut_ok": fit_cut_ok,
        "interp_ok": interp_ok,
        "scene_is": scene_is,
        "rigid_T": rigid_T,
    }


def _default_check(r, helpers, bm):
    if isinstance(r, bm.Solution):
        return helpers["sol_ok"](r)
    if isinstance(r, bm.SweepResult):
        return helpers["sweep_ok"](r)
    if isinstance(r, float):
        return helpers["T_ok"](r)
    return True, f"returned {type(r).__name__}"


def _exec(code: str, ns: dict):
    tree = ast.parse(code, mode="exec")
    last = tree.body[-1] if tree.body and isinstance(tree.body[-1], ast.Expr) else None
    if last is not None:
        tree.body = tree.body[:-1]
    exec(compile(tree, "<case>", "exec"), ns)
    if last is None:
        return None
    return eval(compile(ast.Expression(last.value), "<case>", "eval"), ns)


def _words(msg: str, words) -> bool:
    low = msg.lower()
    for w in words:
        w = w.lower()
        if re.fullmatch(r"[a-z_][a-z0-9_]*", w):
            if re.search(rf"(?<![a-z0-9_]){re.escape(w)}(?![a-z0-9_])", low):
                return True
        elif w in low:
            return True
    return False


RANGE_WORDS = (
    "range",
    "must",
    "valid",
    "one of",
    "expected",
    "needs",
    ">",
    "<",
    "choose from",
    "integer",
    "number",
    "finite",
)


def judge_message(case: Case, msg: str, is_bm_error: bool, exc_type: str, tmp: str) -> list[str]:
    """Why a refusal is not clear ([] if it is)."""
    reasons = []
    text = msg.strip()
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not is_bm_error:
        reasons.append(f"{exc_type}, not a BrakeMolError")
    if len(lines) > 1:
        reasons.append(f"{len(lines)} lines")
    if not lines:
        reasons.append("empty message")
    names = [n.replace("{tmp}", tmp) for n in case.names]
    if names and not _words(text, names):
        reasons.append("does not name the input (" + " / ".join(case.names) + ")")
    strict = [v[1:] for v in case.vals if v.startswith("!")]
    if strict and not _words(text, strict):
        reasons.append("does not say what is wrong (" + " / ".join(strict) + ")")
    elif (
        case.vals
        and not strict
        and not (_words(text, case.vals) or any(w in text.lower() for w in RANGE_WORDS))
    ):
        reasons.append("gives neither the value nor the valid range")
    if re.search(r"flag -?\d+", text) and "loosen rtol" in text and not case.tol:
        reasons.append("a SUNDIALS flag with a tolerance hint for a non-tolerance cause")
    return reasons


def run_case_in_worker(case: Case, bm, base_ns: dict, tmp: Path) -> dict:
    import warnings

    ns = dict(base_ns)
    ns["tmp"] = tmp

    def write(name, content):
        p = tmp / name
        if isinstance(content, str):
            p.write_text(content, encoding="utf-8")
        else:
            p.write_bytes(content)
        return str(p)

    ns["write"] = write
    helpers = _checks(bm, ns)
    ns.update(helpers)
    out = {"id": case.id}
    cwd = os.getcwd()
    os.chdir(tmp)
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            r = _exec(case.code, ns)
            exc = None
        except (Exception, SystemExit) as e:  # noqa: BLE001 - the outcome of the case
            exc = e
        out["seconds"] = time.perf_counter() - t0
        if exc is not None:
            msg = str(exc) if not isinstance(exc, SystemExit) else f"SystemExit({exc.code})"
            reasons = judge_message(
                case, msg, isinstance(exc, bm.BrakeMolError), type(exc).__name__, str(tmp)
            )
            lines = [ln for ln in msg.strip().splitlines() if ln.strip()]
            out.update(
                outcome="clear" if not reasons else "unclear",
                message=f"{type(exc).__name__}: {lines[0] if lines else ''}"[:400],
                lines=len(lines),
                reasons="; ".join(reasons),
            )
        else:
            try:
                ns["r"] = r
                res = eval(case.check, ns) if case.check else _default_check(r, helpers, bm)
                sane, note = res if isinstance(res, tuple) else (bool(res), "")
            except Exception as e:  # noqa: BLE001
                sane, note = False, f"the check failed: {type(e).__name__}: {e}"
            out.update(
                outcome="silent-ok" if sane else "silent-wrong",
                message="",
                lines=0,
                reasons=str(note)[:400],
            )
    warn = [
        str(w.message).splitlines()[0]
        for w in caught
        if "numba" not in type(w.message).__module__.lower()
    ]
    flagged = any(type(w.message).__name__ == "EnergyBalanceWarning" for w in caught)
    if out.get("outcome") == "silent-wrong" and flagged:
        out["outcome"] = "warned"  # returned, but the package says it is off (and why)
    if warn:
        out["reasons"] = (out.get("reasons", "") + f" [warning: {warn[0][:200]}]").strip()
    for key in ("message", "reasons"):
        out[key] = out.get(key, "").replace(str(tmp), "{tmp}").replace(str(tmp.parent), "{tmproot}")
    os.chdir(cwd)
    return out


def worker_main(ids: list[str], tmproot: str) -> None:
    proto = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # anything a case prints goes to stderr, not into the protocol
    sys.stdout = sys.stderr
    import brake_mol as bm

    base = _worker_namespace(bm)
    proto.write(MARK + json.dumps({"ready": bm.__file__}) + "\n")
    by_id = {c.id: c for c in CASES}
    for cid in ids:
        case = by_id[cid]
        proto.write(MARK + json.dumps({"start": cid}) + "\n")
        tmp = Path(tempfile.mkdtemp(prefix=cid + "_", dir=tmproot))
        res = run_case_in_worker(case, bm, base, tmp)
        proto.write(MARK + json.dumps({"done": res}) + "\n")
    proto.write(MARK + json.dumps({"bye": True}) + "\n")


# ---------------------------------------------------------------------------- parent side


def _env(pkgdir: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(pkgdir) + (
        os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else ""
    )
    env["MPLBACKEND"] = "Agg"
    env.pop("PYTHONSTARTUP", None)
    return env


def _kill(proc) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait()


def run_api_batch(
    batch: list[Case], pkgdir: Path, tmproot: str, timeout: float, results: dict, log
) -> None:
    pending = [c.id for c in batch]
    while pending:
        errpath = Path(tmproot) / f"worker_{pending[0]}.err"
        with open(errpath, "w") as err:
            proc = subprocess.Popen(
                [
                    sys.executable,
                    str(Path(__file__).resolve()),
                    "--worker",
                    ",".join(pending),
                    "--tmp",
                    tmproot,
                ],
                stdout=subprocess.PIPE,
                stderr=err,
                env=_env(pkgdir),
                text=True,
                start_new_session=True,
                cwd=tmproot,
            )
        q: queue.Queue = queue.Queue()

        def reader():
            for line in proc.stdout:
                if line.startswith(MARK):
                    q.put(json.loads(line[len(MARK) :]))
            q.put(None)

        threading.Thread(target=reader, daemon=True).start()
        current, started = None, time.perf_counter()
        limit = 120.0  # start-up: imports
        while True:
            try:
                msg = q.get(timeout=max(0.1, limit - (time.perf_counter() - started)))
            except queue.Empty:
                _kill(proc)
                cid = current or pending[0]
                results[cid] = {
                    "id": cid,
                    "outcome": "hang",
                    "seconds": time.perf_counter() - started,
                    "message": f"no answer within {limit:g} s",
                    "lines": 0,
                    "reasons": "killed",
                }
                log(cid, results[cid])
                pending = pending[pending.index(cid) + 1 :]
                break
            if msg is None:  # the process died
                rc = proc.wait()
                tail = errpath.read_text(errors="replace").strip().splitlines()[-3:]
                cid = current or pending[0]
                results[cid] = {
                    "id": cid,
                    "outcome": "crash",
                    "seconds": time.perf_counter() - started,
                    "message": f"worker died (exit {rc}): " + " | ".join(tail)[:400],
                    "lines": 0,
                    "reasons": "",
                }
                log(cid, results[cid])
                pending = pending[pending.index(cid) + 1 :]
                break
            if "start" in msg:
                current, started, limit = msg["start"], time.perf_counter(), timeout
            elif "done" in msg:
                res = msg["done"]
                results[res["id"]] = res
                log(res["id"], res)
                pending.remove(res["id"])
                current = None
            elif "bye" in msg:
                proc.wait()
                pending = []
                break


CLI_TIMEOUT_EXTRA = 15.0


def run_cli_case(case: Case, pkgdir: Path, tmproot: str, timeout: float) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix=case.id + "_", dir=tmproot))
    for name, content in case.files.items():
        p = tmp / name
        p.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8"))
    argv = [a.replace("{tmp}", str(tmp)) for a in case.argv]
    if argv and argv[0] == "@entry":
        exe = shutil.which("brake-mol")
        cmd = ([exe] if exe else [sys.executable, "-m", "brake_mol.cli"]) + argv[1:]
    else:
        cmd = [sys.executable, "-m", "brake_mol.cli"] + argv
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(pkgdir),
        cwd=tmp,
        start_new_session=True,
    )
    try:
        out, err = proc.communicate(timeout=timeout + CLI_TIMEOUT_EXTRA)
    except subprocess.TimeoutExpired:
        _kill(proc)
        return {
            "id": case.id,
            "outcome": "hang",
            "seconds": time.perf_counter() - t0,
            "message": f"no exit within {timeout + CLI_TIMEOUT_EXTRA:g} s",
            "lines": 0,
            "reasons": "killed",
        }
    secs = time.perf_counter() - t0
    rc = proc.returncode
    lines = [ln for ln in err.splitlines() if ln.strip()]
    res = {"id": case.id, "seconds": secs, "lines": len(lines)}
    if rc < 0:
        res.update(
            outcome="crash",
            message=f"killed by signal {-rc}: " + " | ".join(lines[-2:])[:300],
            reasons="",
        )
        return res
    if rc == 0:
        sane, note = cli_check(case, out, err, tmp)
        res.update(
            outcome="silent-ok" if sane else "silent-wrong",
            message="",
            reasons=note + (f" [stderr: {lines[-1][:160]}]" if lines else ""),
        )
        return res
    last = next((ln for ln in reversed(lines) if "error" in ln.lower()), lines[-1] if lines else "")
    reasons = []
    if rc != 2:
        reasons.append(f"exit status {rc}")
    if any(ln.startswith("Traceback") for ln in lines):
        reasons.append("a Python traceback")
    if len(lines) != 1:
        usage = any(ln.startswith("usage:") for ln in lines)
        reasons.append(
            f"{len(lines)} lines on stderr" + (" (argparse usage + error)" if usage else "")
        )
    if not last.startswith("brake-mol: error:"):
        reasons.append("the error line does not start 'brake-mol: error:'")
    names = [n.replace("{tmp}", str(tmp)) for n in case.names]
    if names and not _words(last, names):
        reasons.append("does not name the input (" + " / ".join(case.names) + ")")
    if re.search(r"flag -?\d+", last) and "loosen rtol" in last and not case.tol:
        reasons.append("a SUNDIALS flag with a tolerance hint for a non-tolerance cause")
    outcome = "clear" if not reasons else "unclear"
    if outcome == "clear" and out.strip():
        outcome = "clear-late"
        reasons.append("refused only after the computation (stdout has its output)")
    res.update(
        outcome=outcome, message=last[:400].replace(str(tmp), "{tmp}"), reasons="; ".join(reasons)
    )
    return res


def cli_check(case: Case, out: str, err: str, tmp: Path) -> tuple[bool, str]:
    """A run's summary must show a sane energy balance (ida/cvode 1e-3; the paper scheme
    chatters in stick phases on Example 1, so only a blow-up, > 1, counts there)."""
    m = re.search(r"relative mismatch\s+(\S+)", out)
    if m:
        try:
            mis = float(m.group(1))
        except ValueError:
            mis = float("nan")
        paper = "paper" in case.argv and "--method" in case.argv
        if not mis <= (1.0 if paper else 1e-3):
            return False, f"the run's summary shows an energy mismatch {m.group(1)}"
    if any(w in out.lower() for w in (" nan", "inf ")) and "T* = inf" not in out:
        return False, "the output shows nan/inf: " + out.strip().splitlines()[0][:100]
    chk = case.check
    if not chk:
        return True, "exit 0" + (f", energy mismatch {m.group(1)}" if m else "")
    kind, _, arg = chk.partition(":")
    if kind == "files":
        missing = [
            f for f in arg.split(",") if not (tmp / f).exists() or (tmp / f).stat().st_size == 0
        ]
        if "sw.csv" in arg and not missing:  # resume: a second run computes nothing
            return True, f"wrote {arg}"
        return (not missing), f"missing {missing}" if missing else f"wrote {arg}"
    if kind == "stdout":
        return (arg in out), (
            f"stdout has {arg!r}" if arg in out else f"stdout lacks {arg!r}: {out[:120]!r}"
        )
    return True, "exit 0"


OK_RULES = {
    "refuse": {"clear"},
    "run": {"silent-ok", "warned"},
    "either": {"clear", "silent-ok", "warned"},
}
OUTCOMES = (
    "clear",
    "unclear",
    "silent-wrong",
    "warned",
    "silent-ok",
    "clear-late",
    "hang",
    "crash",
)


def _git_rev(pkgdir: Path) -> str:
    try:
        rev = subprocess.run(
            ["git", "-C", str(pkgdir), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(pkgdir), "status", "--porcelain", "--", "brake_mol"],
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        return rev + (" + uncommitted changes in brake_mol/" if dirty else "") if rev else "?"
    except (OSError, subprocess.SubprocessError):
        return "?"


def _md_escape(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ⏎ ")


def write_outputs(
    cases: list[Case], results: dict, outdir: Path, pkgdir: Path, wall: float, quick: bool
) -> dict:
    rows = []
    for c in cases:
        r = results.get(
            c.id, {"outcome": "crash", "message": "no result", "seconds": 0.0, "reasons": ""}
        )
        ok = r["outcome"] in OK_RULES[c.expect]
        rows.append(
            {
                "id": c.id,
                "class": c.cls,
                "description": c.desc,
                "expect": c.expect,
                "outcome": r["outcome"],
                "ok": ok,
                "message": r.get("message", ""),
                "seconds": round(float(r.get("seconds", 0.0)), 3),
                "reasons": r.get("reasons", ""),
                "call": c.call,
            }
        )
    outdir.mkdir(parents=True, exist_ok=True)
    with open(outdir / "adversarial.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    classes = list(dict.fromkeys(c.cls for c in cases))
    head = ["class", "cases", "refuse", "run", "either", *OUTCOMES, "OK", "not OK"]

    def count(sel):
        d = {"cases": len(sel)}
        for e in ("refuse", "run", "either"):
            d[e] = sum(r["expect"] == e for r in sel)
        for o in OUTCOMES:
            d[o] = sum(r["outcome"] == o for r in sel)
        d["OK"] = sum(r["ok"] for r in sel)
        d["not OK"] = len(sel) - d["OK"]
        return d

    counts = {k: count([r for r in rows if r["class"] == k]) for k in classes}
    counts["all"] = count(rows)
    L = [
        "# Adversarial inputs (issue 12)",
        "",
        f"Generated by `validation/adversarial.py{' --quick' if quick else ''}` against the "
        f"package at `{pkgdir}` (git {_git_rev(pkgdir)}), {time.strftime('%Y-%m-%d %H:%M')}; "
        f"{len(rows)} cases in {wall:.0f} s, each in a subprocess (per-case timeout "
        f"{ARGS_TIMEOUT[0]:g} s).",
        "",
        "A case is `refuse` (a bad input: OK only if refused by a one-line `BrakeMolError`, or "
        "CLI exit 2 with one stderr line `brake-mol: error: ...`, naming the input and its "
        "value or range), `run` (a valid input, often an extreme: OK only if it runs and the "
        "result is sane: finite, 0 <= omega <= omega0 or omega = omega_p(t), p >= 0, wear "
        "non-decreasing, energy balance <= 1e-3 for ida/cvode, plus its own reference check) or "
        "`either` (an in-range extreme: a clear refusal or a correct run). Outcomes: `clear`, "
        "`unclear` (another exception, several lines, the input not named, or a SUNDIALS flag "
        "with a tolerance hint for a non-tolerance cause), `silent-ok` / `silent-wrong` (accepted; "
        "the result sane / wrong), `warned` (accepted and off, but the Solution and an "
        "`EnergyBalanceWarning` say so: the paper scheme's own first-order error), `clear-late` (CLI: clear, but only after the run), `hang`, "
        "`crash`.",
        "",
        "Scenes in the calls: `B = Scene.paper_example(1).replace(n_elements=10, t_end=0.5)`; "
        "`S = B.replace(J=0.05)` (stops at T* ~ 0.21); `P = B.replace(omega0=100, p_star=10)` "
        "(Example 2-like: the paper scheme's energy balance holds); `B50 = B.replace(n_elements=50, "
        "t_end=0.2)`; `RIGID = Scene(c2=1e6, gamma=0, alpha=0, delta_w=0, n_elements=10, "
        "t_end=0.5, J=0.05)`; `tmp` is the case's own folder. CLI calls run `python -m "
        "brake_mol.cli ...` in `tmp` (`@entry`: the `brake-mol` script).",
        "",
        "## Counts",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for k, d in counts.items():
        L.append(
            "| "
            + " | ".join([f"**{k}**" if k == "all" else k] + [str(d[h]) for h in head[1:]])
            + " |"
        )
    L += ["", "## Every case that is not OK", ""]
    for k in classes:
        bad = [r for r in rows if r["class"] == k and not r["ok"]]
        L += [f"### {k} ({len(bad)} not OK of {counts[k]['cases']})", ""]
        if not bad:
            L += ["(none)", ""]
            continue
        L += ["| id | expect | outcome | call | message / why |", "|---|---|---|---|---|"]
        for r in bad:
            why = r["message"] + (" — " if r["message"] and r["reasons"] else "") + r["reasons"]
            L.append(
                f"| {r['id']} | {r['expect']} | {r['outcome']} | `{_md_escape(r['call'])}` | "
                f"{_md_escape(why)} |"
            )
        L.append("")
    (outdir / "adversarial.md").write_text("\n".join(L) + "\n")
    return {"rows": rows, "counts": counts}


ARGS_TIMEOUT = [20.0]
QUICK_MAX = 60


#: How many of a class's quick-flagged cases ``--quick`` keeps (evenly spread over them).
QUICK_PER_CLASS = {
    "scene": 9,
    "method": 9,
    "cli": 7,
    "toml": 7,
    "p_star": 6,
    "sweep": 5,
    "omega_prescribed": 4,
    "friction_law": 3,
    "stop_time": 3,
    "output": 0,
    "interrupt": 2,
    "files": 1,
    "cluster": 1,
}


def select(quick: bool, only: str | None) -> list[Case]:
    if quick:
        cases = []
        for cls, k in QUICK_PER_CLASS.items():
            flagged = [c for c in CASES if c.cls == cls and c.quick]
            if len(flagged) > k:
                idx = sorted({round(i * (len(flagged) - 1) / max(1, k - 1)) for i in range(k)})
                flagged = [flagged[i] for i in idx]
            cases += flagged
        cases.sort(key=CASES.index)
    else:
        cases = list(CASES)
    if only:
        keys = only.split(",")
        cases = [c for c in cases if c.cls in keys or c.id in keys]
    return cases


def main(argv=None) -> dict:
    try:
        from _common import parser
    except ImportError:
        from validation._common import parser

    ap = parser(__doc__)
    ap.add_argument(
        "--before",
        metavar="DIR",
        help="measure the package at DIR (PYTHONPATH=DIR) instead of this tree",
    )
    ap.add_argument("--timeout", type=float, default=20.0, help="seconds per case (default 20)")
    ap.add_argument("--only", help="comma list of classes or case ids")
    ap.add_argument("--worker", help=argparse_suppress())
    ap.add_argument("--tmp", help=argparse_suppress())
    args = ap.parse_args(argv)
    if args.worker:
        worker_main(args.worker.split(","), args.tmp)
        return {}
    ARGS_TIMEOUT[0] = args.timeout
    pkgdir = Path(args.before).resolve() if args.before else HERE.parent
    if not (pkgdir / "brake_mol" / "__init__.py").exists():
        raise SystemExit(f"--before {pkgdir}: no brake_mol package there")
    cases = select(args.quick, args.only)
    assert not args.quick or len(cases) <= QUICK_MAX, len(cases)
    ids = [c.id for c in CASES]
    assert len(set(ids)) == len(ids)
    tmproot = tempfile.mkdtemp(prefix="adversarial_")
    results: dict = {}
    t0 = time.perf_counter()
    n = [0]

    def log(cid, res):
        n[0] += 1
        print(
            f"[{n[0]:3d}/{len(cases)}] {cid:6s} {res['outcome']:12s} {res.get('seconds', 0):6.2f} s  "
            f"{(res.get('message') or res.get('reasons') or '')[:110]}",
            flush=True,
        )

    api = [c for c in cases if c.kind == "api"]
    batches: list[list[Case]] = []
    # per class (a crash restarts its class's batch); --quick pools the classes into batches
    # of up to 30, which saves a process start per class (the test suite runs it)
    groups = (
        [api]
        if args.quick
        else [[c for c in api if c.cls == cls] for cls in dict.fromkeys(c.cls for c in api)]
    )
    for group in groups:
        alone = [c for c in group if c.batch1]
        rest = [c for c in group if not c.batch1]
        batches += [[c] for c in alone] + [rest[i : i + 30] for i in range(0, len(rest), 30)]
    for batch in batches:
        if batch:
            run_api_batch(batch, pkgdir, tmproot, args.timeout, results, log)
    for c in cases:
        if c.kind == "cli":
            results[c.id] = run_cli_case(c, pkgdir, tmproot, args.timeout)
            log(c.id, results[c.id])
    wall = time.perf_counter() - t0
    out = write_outputs(cases, results, Path(args.outdir), pkgdir, wall, args.quick)
    shutil.rmtree(tmproot, ignore_errors=True)
    a = out["counts"]["all"]
    print(
        f"{a['cases']} cases: "
        + ", ".join(f"{o} {a[o]}" for o in OUTCOMES)
        + f"; OK {a['OK']}, not OK {a['not OK']} ({wall:.0f} s); wrote "
        f"{Path(args.outdir) / 'adversarial.md'}"
    )
    return out


def argparse_suppress():
    import argparse

    return argparse.SUPPRESS


if __name__ == "__main__":
    main()
