"""The problem description: a :class:`Scene` holds every parameter of the brake model.

Field names follow SPEC §7; the paper's symbols are given in brackets. Defaults are the
paper's data (5.0) and, where the paper is silent, the documented assumptions of SPEC §2.6.
A Scene is frozen and validated on creation: a bad value raises :class:`SceneError` naming
the field, the value and the valid range.

Each field's kind, valid range, paper symbol, equation and meaning are declared once, in
:data:`brake_mol.scene.fields.FIELDS`; the validation here and the Attributes section of the
Scene docstring are generated from it. TOML input and output live in :mod:`brake_mol.scene.toml_io`.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from brake_mol.errors import SceneError
from brake_mol.scene import toml_io as scene_toml
from brake_mol.scene.field_docs import docstring_attributes
from brake_mol.scene.fields import FIELDS, show, suggest, unknown_field_message
from brake_mol.scene.piecewise import DeviceTemperature, PiecewiseLinear, PrescribedSpeed

__all__ = ["Scene", "PiecewiseLinear", "PrescribedSpeed", "FrozenSceneError"]


PStar = float | PiecewiseLinear | Callable[[float], float]
OmegaPrescribed = None | float | PrescribedSpeed


@dataclass(frozen=True, kw_only=True)
class Scene:
    """Every parameter of the braking-wheel problem (SPEC §1, §3, §7), scaled so L = 1.

    Fields are given by name, ``Scene(n_elements=50, p_star=20.0)``; an unknown name, a
    positional argument or a bad value raises :class:`SceneError` in one line.

    The Attributes below are generated from :data:`brake_mol.scene.fields.FIELDS` (kind,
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
    theta_dev: float | DeviceTemperature = 0.0
    gamma_dev: float | None = None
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
    beam_model: str = "auto"
    beam_modes: int = 0
    heat_elements: int = 0
    friction_law: Any = field(default=None, compare=False)
    physical: Any = None

    # ------------------------------------------------------------------ validation
    def __post_init__(self) -> None:
        for f in FIELDS:
            object.__setattr__(self, f.name, f.check(getattr(self, f.name)))
        unused = {"omega0"} if self.is_prescribed else set()
        for f in FIELDS:
            if f.below and f.below not in unused:
                value, bound = getattr(self, f.name), getattr(self, f.below)
                if value >= bound:
                    raise SceneError(
                        f"{f.name} = {value!r}: must be below {f.below} = {bound!r}, "
                        f"valid range {'[' if f.lo_inclusive else '('}{f.lo:g}, "
                        f"{f.below} = {bound!r})"
                    )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def paper_example(cls, n: int) -> Scene:
        """The paper's Examples 1–4 (§5, data 5.0, SPEC §3).

        1: ω0 = 10, p* = 100, 1000 elements, 3 s.  2: ω0 = 100, p* = 10, 1000 elements, 3 s.
        3 and 4: the data of Example 1 on the paper's coarse 10-element mesh, with t_end = 600 so
        that every case of the paper's sweeps (T* against p* and against ω0) stops.
        """
        if (
            isinstance(n, (bool, np.bool_))
            or not isinstance(n, (int, np.integer))
            or n not in (1, 2, 3, 4)
        ):
            raise SceneError(f"paper example {show(n)}: the paper has examples 1, 2, 3 and 4")
        if n == 1:
            return cls()
        if n == 2:
            return cls(omega0=100.0, p_star=10.0)
        if n in (3, 4):
            return cls(n_elements=10, t_end=600.0)
        raise AssertionError(n)  # pragma: no cover

    def preset(self, name: str) -> Scene:
        """This scene with the model choices of a named preset (see :data:`PRESETS`).

        The presets encode what ``validation/scene_needs.py`` measures: the stopping time needs
        no wheel temperature field and little mesh; the exact switching friction removes the
        O(ε) model error of the regularisation.
        """
        if not isinstance(name, str) or name not in PRESETS:
            raise SceneError(
                f"preset {show(name)}: must be one of "
                f"{', '.join(map(repr, PRESETS))}{suggest(name, PRESETS)}"
            )
        return self.replace(**PRESETS[name])

    @classmethod
    def from_physical(cls, **inputs: Any) -> Scene:
        """A scene from a brake in SI units (:mod:`brake_mol.scene.physical`).

        ``inputs`` are the physical quantities of :data:`~brake_mol.scene.physical.QUANTITIES`
        (numbers in SI, or pint quantities / strings with units such as ``"1000 rpm"``,
        ``"20 degC"``) and any scene field they do not set (``n_elements``, ``friction``,
        ``wheel_model``, …). The scaled fields are derived by the scales of the module's
        docstring; the scene keeps the brake as ``scene.physical`` and its outputs report
        in SI (:meth:`Solution.in_units <brake_mol.Solution.in_units>`).
        """
        from brake_mol.scene.physical_scene import scene_from_physical

        return scene_from_physical(cls, inputs)

    def replace(self, **changes: Any) -> Scene:
        """A copy with some fields changed (validated like a new Scene).

        On a physical scene (``self.physical``) the derived fields of
        :data:`~brake_mol.scene.physical.BACK` (``p_star``, ``omega0``, ``stop_omega``,
        ``t_end``, ``lambda1``–``lambda3``, ``gamma``, ``k_wear``: what sweeps, stop-time
        horizons and fits change) change its physical inputs too; the other derived fields
        are refused (change ``physical`` with ``scene.with_physical(...)``, or drop it with
        ``physical=None``).
        """
        _check_names(changes)
        if self.physical is not None and changes.get("physical", self.physical) is not None:
            from brake_mol.scene.physical_scene import physical_changes

            changes = physical_changes(self, changes)
        return dataclasses.replace(self, **changes)

    def with_physical(self, **inputs: Any) -> Scene:
        """This physical scene with some physical inputs changed (SI numbers or quantities);
        the derived fields follow."""
        if self.physical is None:
            raise SceneError(
                "with_physical: the scene has no physical description (physical = None)"
            )
        brake = self.physical.replace(self.wheel_model, **inputs)
        return dataclasses.replace(self, **{**brake.scene_fields(), "physical": brake})

    # ------------------------------------------------------------------ derived quantities
    def p_star_at(self, t) -> np.ndarray:
        """p*(t) on an array of times, checked finite and ≥ 0.

        A function ``p_star`` is called on the whole array first and, if that fails or does
        not give one number per time, on each time alone. Whatever goes wrong (it raises,
        returns a string, None, a complex number, a list, NaN, a negative force) is a
        one-line :class:`SceneError` naming p_star, the time and what it gave.
        """
        t = np.asarray(t, dtype=float)
        ps = self.p_star
        if isinstance(ps, (int, float)):
            out = np.full(t.shape, float(ps))
        else:
            try:
                with np.errstate(all="ignore"):
                    out = _force_values(ps(t), t.shape)
            except Exception:  # noqa: BLE001 - retried time by time, where it is named
                out = np.empty(t.shape)
                flat = out.reshape(-1)
                for i, ti in enumerate(t.ravel()):
                    try:
                        with np.errstate(all="ignore"):
                            got = ps(float(ti))
                    except Exception as exc:  # noqa: BLE001 - the user's function failed
                        raise SceneError(
                            f"p_star({float(ti)!r}) raised {type(exc).__name__}: "
                            f"{' '.join(str(exc).split())}"
                        ) from None
                    try:
                        flat[i] = _force_values(got, ())
                    except (TypeError, ValueError):
                        raise SceneError(
                            f"p_star({float(ti)!r}) returned {show(got)}: the "
                            "applied force must be a number (finite, >= 0)"
                        ) from None
        bad = ~np.isfinite(out) | (out < 0)
        if np.any(bad):
            i = int(np.flatnonzero(bad.ravel())[0])
            raise SceneError(
                f"p_star({float(t.ravel()[i])!r}) = {float(out.ravel()[i])!r}: the "
                "applied force must be finite and >= 0"
            )
        return out

    def theta_dev_at(self, t: Any) -> np.ndarray:
        """The device temperature θ_dev(t) at the clamp on an array of times."""
        th = self.theta_dev
        if isinstance(th, float):
            return np.full(np.shape(t), th)
        return np.interp(np.asarray(t, dtype=float), th.t, th.values)

    def theta_dev_points(self) -> tuple[np.ndarray, np.ndarray]:
        """θ_dev as (t, θ) points for ``np.interp`` (a constant: one point); fresh arrays."""
        th = self.theta_dev
        if isinstance(th, float):
            return np.zeros(1), np.array([th])
        return np.array(th.t, dtype=float), np.array(th.values, dtype=float)

    def p_star_value(self, t: float) -> float:
        """p*(t) at one time (a number scene returns its constant without evaluation)."""
        ps = self.p_star
        if isinstance(ps, float):
            return ps
        if isinstance(ps, PiecewiseLinear):  # points checked finite and >= 0 when made
            return float(np.interp(t, ps.t, ps.values))
        return float(self.p_star_at(np.array([t]))[0])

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
            raise SceneError(
                "omega_prescribed_at: the scene has a free wheel (omega_prescribed "
                "= None); omega is an unknown, not a given function of t"
            )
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
        """The scene as TOML text; :meth:`from_toml_text` reads it back to an equal Scene
        (:meth:`from_toml` from a file).

        See :func:`brake_mol.scene.toml_io.scene_to_toml`.
        """
        return scene_toml.scene_to_toml(self)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scene:
        """Read a scene from the TOML file at ``path`` (a str or :class:`~pathlib.Path`).

        Missing fields take the defaults; an optional ``example = N`` key starts from
        ``Scene.paper_example(N)``. ``p_star`` is a number or a table with arrays ``t`` and ``p``;
        ``omega_prescribed`` a number or a table with arrays ``t`` and ``omega``.
        TOML text goes to :meth:`from_toml_text`. (For older code a string that names no
        existing file and holds a newline or ``=`` is still read as text; an existing file
        always wins; ``""``, ``None`` or another name of no file are refused in one line.)
        See :func:`brake_mol.scene.toml_io.scene_from_toml`.
        """
        return scene_toml.scene_from_toml(cls, path)

    @classmethod
    def from_toml_text(cls, text: str) -> Scene:
        """A scene from TOML text (the inverse of :meth:`to_toml`); as :meth:`from_toml`.

        See :func:`brake_mol.scene.toml_io.scene_from_toml_text`.
        """
        return scene_toml.scene_from_toml_text(cls, text)

    @classmethod
    def from_dict(cls, data: dict, where: str = "scene") -> Scene:
        """A scene from a mapping of field names (as read from TOML).

        See :func:`brake_mol.scene.toml_io.scene_from_dict`.
        """
        return scene_toml.scene_from_dict(cls, data, where=where)


def _force_values(got: Any, shape: tuple) -> np.ndarray:
    """A p* function's result as floats of ``shape``; TypeError/ValueError if it is no
    number per time (a string, None, complex, an array of another shape)."""
    if got is None or isinstance(got, (str, bytes)):
        raise TypeError(f"not a number: {got!r}")
    a = np.asarray(got)
    if a.dtype.kind not in "biuf":
        raise TypeError(f"not a real number: {got!r}")
    if a.shape != shape:
        if a.size != 1:
            raise ValueError(f"shape {a.shape}, expected {shape}")
        a = np.full(shape, a.reshape(()))
    return a.astype(float)


Scene.__doc__ = f"{Scene.__doc__.rstrip()}\n\n{docstring_attributes()}\n    "

_FIELD_NAMES = tuple(f.name for f in dataclasses.fields(Scene))


def _check_names(given: dict) -> None:
    """Refuse a name that is no Scene field, with the close match."""
    for key in given:
        if key not in _FIELD_NAMES:
            raise SceneError(unknown_field_message(key, _FIELD_NAMES))


_dataclass_init = Scene.__init__


@functools.wraps(_dataclass_init)
def _scene_init(self, *args: Any, **changes: Any) -> None:
    # the generated __init__, behind a check that turns its TypeErrors into one-line
    # SceneErrors (dataclasses.replace and pickling go through it or around it unchanged)
    if args:
        named = ", ".join(f"{n}={show(v, 20)}" for n, v in zip(_FIELD_NAMES, args[:2]))
        raise SceneError(
            f"Scene takes its fields by name: got {len(args)} positional "
            f"argument(s) {show(args, 40)}; write e.g. Scene({named}"
            f"{', ...' if len(args) > 2 else ''})"
        )
    _check_names(changes)
    _dataclass_init(self, **changes)


Scene.__init__ = _scene_init


class FrozenSceneError(SceneError, dataclasses.FrozenInstanceError):
    """Assigning to a field of a (frozen) Scene: use ``scene.replace(name=value)``."""


def _frozen(self, name: str, value: Any = None) -> None:
    raise FrozenSceneError(
        f"cannot assign to field {name!r}: a Scene is frozen; use "
        f"scene.replace({name}=...) for a changed copy"
    )


def _frozen_del(self, name: str) -> None:
    raise FrozenSceneError(f"cannot delete field {name!r}: a Scene is frozen")


# the dataclass's own __setattr__ raises a bare FrozenInstanceError; this one is also a
# SceneError (one line, names the field)
Scene.__setattr__ = _frozen
Scene.__delattr__ = _frozen_del


#: Named model choices (:meth:`Scene.preset`), from the measurements of the validation report.
PRESETS: dict[str, dict[str, Any]] = {
    # T* to about 0.2 % (Example 1: 10 elements vs converged), fastest sweeps (the paper's mesh)
    "stop-time-fast": {"n_elements": 10, "wheel_model": "none"},
    # T* to about 0.02 %, exact stick–slip
    "stop-time": {"n_elements": 40, "wheel_model": "none", "friction": "switching"},
    # the paper's figures: fine mesh for the tip fields
    "figures": {"n_elements": 1000},
}
