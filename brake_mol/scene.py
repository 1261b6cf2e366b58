"""The problem description: a :class:`Scene` holds every parameter of the brake model.

Field names follow SPEC §7; the paper's symbols are given in brackets. Defaults are the
paper's data (5.0) and, where the paper is silent, the documented assumptions of SPEC §2.6.
A Scene is frozen and validated on creation: a bad value raises :class:`SceneError` naming
the field, the value and the valid range.
"""
from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Union

import numpy as np

from .errors import SceneError
from .physics import FrictionLaw

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Scene", "PiecewiseLinear"]


class PiecewiseLinear:
    """Applied force p*(t) given by points (t_i, p_i), linear in between, constant outside.

    Parameters
    ----------
    t, p : sequence of float
        Strictly increasing times and the force at each (p ≥ 0, finite).
    """

    def __init__(self, t, p) -> None:
        t = np.asarray(t, dtype=float)
        p = np.asarray(p, dtype=float)
        if t.ndim != 1 or t.size < 1 or t.shape != p.shape:
            raise SceneError(f"p_star: points need equal-length 1-D t and p, got {t.shape} and {p.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise SceneError("p_star: points must be finite numbers")
        if np.any(np.diff(t) <= 0):
            raise SceneError("p_star: point times t must be strictly increasing")
        if np.any(p < 0):
            raise SceneError(f"p_star: applied force must be >= 0, got min {p.min()!r}")
        self.t = t
        self.p = p
        self.t.setflags(write=False)
        self.p.setflags(write=False)

    def __call__(self, t):
        return np.interp(t, self.t, self.p)

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, PiecewiseLinear) and np.array_equal(self.t, other.t)
                and np.array_equal(self.p, other.p))

    def __hash__(self) -> int:
        return hash((self.t.tobytes(), self.p.tobytes()))

    def __repr__(self) -> str:
        return f"PiecewiseLinear(t={self.t.tolist()}, p={self.p.tolist()})"


PStar = Union[float, PiecewiseLinear, Callable[[float], float]]

# name: (kind, low, low_inclusive, high, high_inclusive, meaning)
_REAL_RANGES: dict[str, tuple[float, bool, float, bool]] = {
    "c2": (0.0, False, math.inf, False),
    "d": (0.0, True, math.inf, False),
    "k_beam": (0.0, False, math.inf, False),
    "k_wheel": (0.0, False, math.inf, False),
    "alpha": (0.0, True, math.inf, False),
    "h": (0.0, False, math.inf, False),
    "J": (0.0, False, math.inf, False),
    "gamma": (0.0, True, 1.0, True),
    "delta_w": (0.0, True, math.inf, False),
    "lambda1": (0.0, False, math.inf, False),
    "lambda2": (0.0, True, math.inf, False),
    "lambda3": (0.0, True, math.inf, False),
    "k_wear": (0.0, True, math.inf, False),
    "delta_star": (0.0, True, math.inf, False),
    "omega0": (0.0, False, math.inf, False),
    "xi0": (0.0, True, math.inf, False),
    "t_end": (0.0, False, math.inf, False),
    "stop_omega": (0.0, True, math.inf, False),
    "eps": (0.0, False, math.inf, False),
    "R": (0.0, False, math.inf, False),
    "wheel_thickness": (0.0, False, math.inf, False),
    "patch_radius": (0.0, False, math.inf, False),
    "h_exchange": (0.0, True, math.inf, False),
    "theta_amb": (-math.inf, False, math.inf, False),
    "theta_w0": (-math.inf, False, math.inf, False),
}

_CHOICES: dict[str, tuple[str, ...]] = {
    "regularization": ("tanh", "sqrt"),
    "wheel_model": ("none", "lumped", "field"),
    "friction": ("auto", "regularised", "switching"),
}

_BOOLS = ("thermal_expansion", "wear_feedback")


def _range_text(lo: float, lo_in: bool, hi: float, hi_in: bool) -> str:
    if hi == math.inf and lo == -math.inf:
        return "any finite number"
    if hi == math.inf:
        return f"{'>=' if lo_in else '>'} {lo:g}"
    return f"{'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"


@dataclass(frozen=True)
class Scene:
    """Every parameter of the braking-wheel problem (SPEC §1, §3, §7), scaled so L = 1.

    Attributes
    ----------
    c2 : float
        Scaled bending stiffness c² = EI/(ρ|A_b|) of (2.8).
    d : float
        Kelvin–Voigt viscosity of (2.1), d ≥ 0.
    k_beam : float
        Beam thermal diffusivity k_B of (2.9).
    k_wheel : float
        Wheel thermal diffusivity k_w of (2.13).
    alpha : float
        Thermal-expansion coefficient α of the pressure (2.6).
    h : float
        Height of the contact point above the wheel axis (torque arm of (2.22)).
    J : float
        Wheel moment of inertia.
    gamma : float
        Fraction γ of the frictional heat entering the beam (2.19).
    delta_w : float
        Wear–pressure coefficient δ_w of (2.6).
    lambda1, lambda2, lambda3 : float
        Parameters of the friction law (4.8).
    k_wear : float
        Archard wear coefficient k_we of (2.23) (not given by the paper; SPEC §2.6).
    delta_star : float
        δ* of the hardness law H(p) = p (1 − δ* p)₊; 0 is Coulomb.
    p_star : float, PiecewiseLinear or callable
        Applied force p*(t) of (2.6): a number, points (t, p), or a function of t.
    omega0, xi0 : float
        Initial angular speed and wear (2.24).
    n_elements : int
        Number of beam elements (uniform mesh).
    t_end : float
        Final time.
    stop_omega : float
        The wheel counts as stopped when ω reaches this value (paper: 0.001).
    eps, regularization : float, str
        Friction smoothing sgn_ε for the adaptive methods (SPEC §4): ``"tanh"`` or ``"sqrt"``.
    wheel_model : str
        ``"none"``, ``"lumped"`` or ``"field"`` (SPEC §5).
    R, wheel_thickness, patch_radius, h_exchange : float
        Wheel radius, thickness, contact-patch radius and Robin coefficient h* (SPEC §2.6).
    theta_amb, theta_w0 : float
        Ambient and initial wheel temperature.
    thermal_expansion, wear_feedback : bool
        Keep the α ∫θ and −δ_w ξ terms of (2.6).
    friction : str
        ``"auto"`` (default): the exact stick–slip inclusion for stop-time queries with IDA
        (:func:`~brake_mol.stopping_time`, :func:`~brake_mol.sweep`,
        :func:`~brake_mol.stopping_time_estimate`, ``brake-mol stop-time``), where it is as
        fast as the regularised sign and has no ε; the regularised sign in
        :func:`~brake_mol.simulate` and with the other methods. ``"regularised"``: sgn_ε
        everywhere; ``"switching"``: the exact inclusion everywhere (IDA only).
    friction_law : FrictionLaw or None
        A user-supplied μ(|s|, θ_tip); ``None`` is the paper's law (4.8).
    """

    c2: float = 100.0
    d: float = 0.001
    k_beam: float = 10.0
    k_wheel: float = 0.001
    alpha: float = 10.0
    h: float = 0.1
    J: float = 1.0
    gamma: float = 0.5
    delta_w: float = 0.01
    lambda1: float = 0.4
    lambda2: float = 0.1
    lambda3: float = 1.0
    k_wear: float = 1e-4
    delta_star: float = 0.0
    p_star: Any = 100.0
    omega0: float = 10.0
    xi0: float = 0.0
    n_elements: int = 1000
    t_end: float = 3.0
    stop_omega: float = 0.001
    eps: float = 1e-3
    regularization: str = "tanh"
    wheel_model: str = "none"
    R: float = 0.15
    wheel_thickness: float = 0.02
    patch_radius: float = 0.01
    h_exchange: float = 0.01
    theta_amb: float = 0.0
    theta_w0: float = 0.0
    thermal_expansion: bool = True
    wear_feedback: bool = True
    friction: str = "auto"
    friction_law: Any = field(default=None, compare=False)

    # ------------------------------------------------------------------ validation
    def __post_init__(self) -> None:
        for name, (lo, lo_in, hi, hi_in) in _REAL_RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise SceneError(f"{name} = {value!r}: must be a number, valid range "
                                 f"{_range_text(lo, lo_in, hi, hi_in)}")
            v = float(value)
            ok = math.isfinite(v) and (v > lo or (lo_in and v == lo)) and (v < hi or (hi_in and v == hi))
            if not ok:
                raise SceneError(f"{name} = {value!r} is out of range: valid range "
                                 f"{_range_text(lo, lo_in, hi, hi_in)}")
            object.__setattr__(self, name, v)
        n = self.n_elements
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or float(n) != int(n) \
                or not 1 <= int(n) <= 1_000_000:
            if isinstance(n, float) and n.is_integer() and 1 <= n <= 1_000_000:
                object.__setattr__(self, "n_elements", int(n))
            else:
                raise SceneError(f"n_elements = {n!r}: must be an integer in [1, 1000000]")
        object.__setattr__(self, "n_elements", int(self.n_elements))
        for name, choices in _CHOICES.items():
            value = getattr(self, name)
            if value not in choices:
                raise SceneError(f"{name} = {value!r}: must be one of {', '.join(map(repr, choices))}")
        for name in _BOOLS:
            value = getattr(self, name)
            if not isinstance(value, (bool, np.bool_)):
                raise SceneError(f"{name} = {value!r}: must be true or false")
            object.__setattr__(self, name, bool(value))
        if self.stop_omega >= self.omega0:
            raise SceneError(f"stop_omega = {self.stop_omega!r}: must be below omega0 = {self.omega0!r}")
        if self.h >= self.R:
            raise SceneError(f"h = {self.h!r}: the contact point must lie on the wheel face, "
                             f"valid range (0, R = {self.R!r})")
        if self.patch_radius >= self.R:
            raise SceneError(f"patch_radius = {self.patch_radius!r}: valid range (0, R = {self.R!r})")
        object.__setattr__(self, "p_star", _check_p_star(self.p_star))
        if self.friction_law is not None and not isinstance(self.friction_law, FrictionLaw):
            if callable(self.friction_law):
                object.__setattr__(self, "friction_law", FrictionLaw(self.friction_law))
            else:
                raise SceneError(f"friction_law = {self.friction_law!r}: must be None (the paper's "
                                 "law 4.8) or a FrictionLaw / callable mu(s_abs, theta_tip)")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def paper_example(cls, n: int) -> "Scene":
        """The paper's Examples 1–4 (§5, data 5.0, SPEC §3).

        1: ω0 = 10, p* = 100, 1000 elements, 3 s.  2: ω0 = 100, p* = 10, 1000 elements, 3 s.
        3 and 4: the data of Example 1 on the paper's coarse 10-element mesh, with t_end = 600 so
        that every case of the paper's sweeps (T* against p* and against ω0) stops.
        """
        if n == 1:
            return cls()
        if n == 2:
            return cls(omega0=100.0, p_star=10.0)
        if n in (3, 4):
            return cls(n_elements=10, t_end=600.0)
        raise SceneError(f"paper example {n!r}: the paper has examples 1, 2, 3 and 4")

    def preset(self, name: str) -> "Scene":
        """This scene with the model choices of a named preset (see :data:`PRESETS`).

        The presets encode what ``validation/scene_needs.py`` measures: the stopping time needs
        no wheel temperature field and little mesh; the exact switching friction removes the
        O(ε) model error of the regularisation.
        """
        if name not in PRESETS:
            raise SceneError(f"preset {name!r}: must be one of {', '.join(map(repr, PRESETS))}")
        return self.replace(**PRESETS[name])

    def replace(self, **changes: Any) -> "Scene":
        """A copy with some fields changed (validated like a new Scene)."""
        names = {f.name for f in fields(self)}
        for key in changes:
            if key not in names:
                raise SceneError(f"unknown scene field {key!r}; fields are: {', '.join(sorted(names))}")
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ derived quantities
    def p_star_at(self, t) -> np.ndarray:
        """p*(t) on an array of times, checked finite and ≥ 0."""
        t = np.asarray(t, dtype=float)
        ps = self.p_star
        if isinstance(ps, (int, float)):
            out = np.full(t.shape, float(ps))
        else:
            try:
                out = np.asarray(ps(t), dtype=float)
                if out.shape != t.shape:
                    out = np.broadcast_to(out, t.shape).astype(float)
            except Exception:
                out = np.array([float(ps(float(ti))) for ti in t.ravel()]).reshape(t.shape)
        bad = ~np.isfinite(out) | (out < 0)
        if np.any(bad):
            i = int(np.flatnonzero(bad.ravel())[0])
            raise SceneError(f"p_star({t.ravel()[i]!r}) = {out.ravel()[i]!r}: the applied force must be "
                             "finite and >= 0")
        return out

    def p_star_value(self, t: float) -> float:
        """p*(t) at one time (a number scene returns its constant without evaluation)."""
        ps = self.p_star
        return ps if isinstance(ps, float) else float(self.p_star_at(np.array([t]))[0])

    @property
    def alpha_eff(self) -> float:
        """α as it enters (2.6): 0 when ``thermal_expansion`` is off."""
        return self.alpha if self.thermal_expansion else 0.0

    @property
    def delta_w_eff(self) -> float:
        """δ_w as it enters (2.6): 0 when ``wear_feedback`` is off."""
        return self.delta_w if self.wear_feedback else 0.0

    # ------------------------------------------------------------------ TOML
    def to_toml(self) -> str:
        """The scene as TOML text; :meth:`from_toml` reads it back to an equal Scene."""
        lines = ["# brake_mol scene (scaled units, L = 1); see README for each field"]
        table = None
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "friction_law":
                if value is not None:
                    raise SceneError("friction_law: a user friction law is Python code and cannot be "
                                     "written to TOML")
                continue
            if f.name == "p_star" and not isinstance(value, (int, float)):
                if not isinstance(value, PiecewiseLinear):
                    raise SceneError("p_star: a Python function cannot be written to TOML; "
                                     "use a number or PiecewiseLinear points")
                table = value
                continue
            lines.append(f"{f.name} = {_toml_value(value)}")
        if table is not None:
            lines.append("")
            lines.append("[p_star]")
            lines.append("t = [" + ", ".join(_toml_value(float(x)) for x in table.t) + "]")
            lines.append("p = [" + ", ".join(_toml_value(float(x)) for x in table.p) + "]")
        return "\n".join(lines) + "\n"

    @classmethod
    def from_toml(cls, source: str | Path) -> "Scene":
        """Read a scene from a TOML file (path) or TOML text.

        Missing fields take the defaults; an optional ``example = N`` key starts from
        ``Scene.paper_example(N)``. ``p_star`` is a number or a table with arrays ``t`` and ``p``.
        """
        path = None
        if isinstance(source, Path) or (isinstance(source, str) and "\n" not in source
                                         and "=" not in source):
            path = Path(source)
            try:
                text = path.read_text()
            except OSError as exc:
                raise SceneError(f"{path}: cannot read scene file ({exc.strerror})") from None
        else:
            text = str(source)
        where = str(path) if path is not None else "scene TOML"
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{where}: malformed TOML: {exc}") from None
        return cls.from_dict(data, where=where)

    @classmethod
    def from_dict(cls, data: dict, where: str = "scene") -> "Scene":
        """A scene from a mapping of field names (as read from TOML)."""
        data = dict(data)
        base = cls()
        if "example" in data:
            base = cls.paper_example(data.pop("example"))
        names = {f.name for f in fields(cls)} - {"friction_law"}
        unknown = sorted(set(data) - names)
        if unknown:
            raise SceneError(f"{where}: unknown field(s) {', '.join(unknown)}")
        if isinstance(data.get("p_star"), dict):
            tab = data["p_star"]
            if set(tab) != {"t", "p"}:
                raise SceneError(f"{where}: [p_star] table needs exactly the arrays t and p")
            data["p_star"] = PiecewiseLinear(tab["t"], tab["p"])
        try:
            return base.replace(**data)
        except SceneError as exc:
            raise SceneError(f"{where}: {exc}") from None


#: Named model choices (:meth:`Scene.preset`), from the measurements of the validation report.
PRESETS: dict[str, dict[str, Any]] = {
    # T* to about 0.2 % (Example 1: 10 elements vs converged), fastest sweeps (the paper's mesh)
    "stop-time-fast": {"n_elements": 10, "wheel_model": "none"},
    # T* to about 0.02 %, exact stick–slip
    "stop-time": {"n_elements": 40, "wheel_model": "none", "friction": "switching"},
    # the paper's figures: fine mesh for the tip fields
    "figures": {"n_elements": 1000},
}


def _check_p_star(ps: Any) -> PStar:
    if isinstance(ps, bool):
        raise SceneError(f"p_star = {ps!r}: must be a number >= 0, PiecewiseLinear points or a function of t")
    if isinstance(ps, (int, float, np.floating, np.integer)):
        v = float(ps)
        if not math.isfinite(v) or v < 0:
            raise SceneError(f"p_star = {ps!r} is out of range: valid range finite and >= 0")
        return v
    if isinstance(ps, PiecewiseLinear) or callable(ps):
        return ps
    raise SceneError(f"p_star = {ps!r}: must be a number >= 0, PiecewiseLinear points or a function of t")


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if math.isnan(v):
            return "nan"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    raise SceneError(f"cannot write {v!r} to TOML")
