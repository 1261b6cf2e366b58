"""The problem description: a :class:`Scene` holds every parameter of the brake model.

Field names follow SPEC §7; the paper's symbols are given in brackets. Defaults are the
paper's data (5.0) and, where the paper is silent, the documented assumptions of SPEC §2.6.
A Scene is frozen and validated on creation: a bad value raises :class:`SceneError` naming
the field, the value and the valid range.

Each field's kind, valid range, paper symbol, equation and meaning are declared once, in
:data:`brake_mol.scene_fields.FIELDS`; the validation here and the Attributes section of the
Scene docstring are generated from it. TOML input and output live in :mod:`brake_mol.scene_toml`.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Union

import numpy as np

from . import scene_toml
from .errors import SceneError
from .piecewise import PiecewiseLinear, PrescribedSpeed
from .scene_fields import FIELDS, docstring_attributes

__all__ = ["Scene", "PiecewiseLinear", "PrescribedSpeed"]


PStar = Union[float, PiecewiseLinear, Callable[[float], float]]
OmegaPrescribed = Union[None, float, PrescribedSpeed]


@dataclass(frozen=True)
class Scene:
    """Every parameter of the braking-wheel problem (SPEC §1, §3, §7), scaled so L = 1.

    The Attributes below are generated from :data:`brake_mol.scene_fields.FIELDS` (kind,
    meaning, paper symbol and equation, valid values, default); a test checks that FIELDS and
    these dataclass fields agree in names, defaults and order.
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
    p_star: PStar = 100.0
    omega0: float = 10.0
    omega_prescribed: OmegaPrescribed = None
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
        for f in FIELDS:
            object.__setattr__(self, f.name, f.check(getattr(self, f.name)))
        unused = {"omega0"} if self.is_prescribed else set()
        for f in FIELDS:
            if f.below and f.below not in unused:
                value, bound = getattr(self, f.name), getattr(self, f.below)
                if value >= bound:
                    raise SceneError(f"{f.name} = {value!r}: must be below {f.below} = {bound!r}, "
                                     f"valid range {'[' if f.lo_inclusive else '('}{f.lo:g}, "
                                     f"{f.below} = {bound!r})")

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
    def is_prescribed(self) -> bool:
        """Whether the wheel speed is prescribed (``omega_prescribed`` set); False: a free wheel."""
        return self.omega_prescribed is not None

    def drive_points(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The prescribed speed as points for ``np.interp``; None for a free wheel.

        Returns
        -------
        (t, omega) : pair of float64 arrays, or None
            Strictly increasing times and ω at each; ω is linear in between and constant
            outside. A constant speed c gives ``(array([0.0]), array([c]))``. Fresh, writable
            arrays, so solver kernels may keep them.
        """
        w = self.omega_prescribed
        if w is None:
            return None
        if isinstance(w, float):
            return np.array([0.0]), np.array([w])
        return np.array(w.t, dtype=np.float64), np.array(w.values, dtype=np.float64)

    def omega_prescribed_at(self, t: Any) -> np.ndarray:
        """The prescribed wheel speed ω(t) on an array of times (float64, shape of ``t``).

        Raises
        ------
        SceneError
            If the scene has a free wheel (``omega_prescribed = None``): ω is then an unknown.
        """
        points = self.drive_points()
        if points is None:
            raise SceneError("omega_prescribed_at: the scene has a free wheel (omega_prescribed "
                             "= None); omega is an unknown, not a given function of t")
        return np.interp(np.asarray(t, dtype=float), *points)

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
        """The scene as TOML text; :meth:`from_toml` reads it back to an equal Scene.

        See :func:`brake_mol.scene_toml.scene_to_toml`.
        """
        return scene_toml.scene_to_toml(self)

    @classmethod
    def from_toml(cls, source: str | Path) -> "Scene":
        """Read a scene from a TOML file (path) or TOML text.

        Missing fields take the defaults; an optional ``example = N`` key starts from
        ``Scene.paper_example(N)``. ``p_star`` is a number or a table with arrays ``t`` and ``p``;
        ``omega_prescribed`` a number or a table with arrays ``t`` and ``omega``.
        See :func:`brake_mol.scene_toml.scene_from_toml`.
        """
        return scene_toml.scene_from_toml(cls, source)

    @classmethod
    def from_dict(cls, data: dict, where: str = "scene") -> "Scene":
        """A scene from a mapping of field names (as read from TOML).

        See :func:`brake_mol.scene_toml.scene_from_dict`.
        """
        return scene_toml.scene_from_dict(cls, data, where=where)


Scene.__doc__ = f"{Scene.__doc__.rstrip()}\n\n{docstring_attributes()}\n    "


#: Named model choices (:meth:`Scene.preset`), from the measurements of the validation report.
PRESETS: dict[str, dict[str, Any]] = {
    # T* to about 0.2 % (Example 1: 10 elements vs converged), fastest sweeps (the paper's mesh)
    "stop-time-fast": {"n_elements": 10, "wheel_model": "none"},
    # T* to about 0.02 %, exact stick–slip
    "stop-time": {"n_elements": 40, "wheel_model": "none", "friction": "switching"},
    # the paper's figures: fine mesh for the tip fields
    "figures": {"n_elements": 1000},
}
