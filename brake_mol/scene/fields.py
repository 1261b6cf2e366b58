"""The Scene's fields, declared once: kind, default, valid range, paper symbol, equation, meaning.

:data:`FIELDS` is the one source of a field's metadata. From it come

* the validation of :class:`~brake_mol.scene.scene.Scene` (:meth:`SceneField.check` for one value,
  :attr:`SceneField.below` for the relations to another field),
* the Attributes section of the Scene docstring (:func:`.field_docs.docstring_attributes`),
* the table of scene fields in README.md (:func:`.field_docs.markdown_table`; a test keeps the README equal
  to it),
* the list of fields in the CLI help (:func:`field_names`).

Equation numbers are the paper's (Bajkowski et al. 2003); "SPEC §n" points to the
specification, ``*`` marks a default that is our assumption where the paper gives nothing
(SPEC §2.6).
"""

from __future__ import annotations

import math
from typing import Any

from brake_mol.scene.checks import show, suggest, unknown_field_message
from brake_mol.scene.field import KINDS, SceneField

__all__ = [
    "SceneField",
    "FIELDS",
    "FIELDS_BY_NAME",
    "KINDS",
    "field_names",
    "show",
    "suggest",
    "unknown_field_message",
]


def _real(
    name: str,
    default: float,
    meaning: str,
    symbol: str = "—",
    equation: str = "",
    *,
    lo: float = 0.0,
    lo_inclusive: bool = False,
    hi: float = math.inf,
    hi_inclusive: bool = False,
    **kw: Any,
) -> SceneField:
    return SceneField(
        name,
        "real",
        default,
        meaning,
        symbol,
        equation,
        lo=lo,
        lo_inclusive=lo_inclusive,
        hi=hi,
        hi_inclusive=hi_inclusive,
        **kw,
    )


_ANY = {"lo": -math.inf}

#: Every Scene field, in the Scene's order.
FIELDS: tuple[SceneField, ...] = (
    _real("c2", 100.0, "Scaled bending stiffness EI/(ρ|A_b|) of the beam.", "c²", "(2.8)"),
    _real("d", 0.001, "Kelvin–Voigt viscosity of the beam.", "d", "(2.1)", lo_inclusive=True),
    _real("k_beam", 10.0, "Thermal diffusivity of the beam.", "k_B", "(2.9)"),
    _real("k_wheel", 0.001, "Thermal diffusivity of the wheel.", "k_w", "(2.13)"),
    _real(
        "alpha",
        10.0,
        "Thermal expansion: the coefficient of α∫θ dx in the contact pressure.",
        "α",
        "(2.6)",
        lo_inclusive=True,
    ),
    _real(
        "h",
        0.1,
        "Height of the contact point above the wheel axis (the torque arm); the "
        "point must lie on the wheel face.",
        "h",
        "(2.22)",
        below="R",
    ),
    _real("J", 1.0, "Moment of inertia of the wheel.", "J", "(2.22)"),
    _real(
        "gamma",
        0.5,
        "Fraction of the frictional heat entering the beam (the rest enters the wheel).",
        "γ",
        "(2.19)",
        lo_inclusive=True,
        hi=1.0,
        hi_inclusive=True,
    ),
    _real(
        "delta_w",
        0.01,
        "Wear–pressure coefficient: the −δ_w ξ term of the contact pressure.",
        "δ_w",
        "(2.6)",
        lo_inclusive=True,
    ),
    _real(
        "lambda1",
        0.4,
        "Scale of the friction law μ = ½λ1 e^{−λ2|s|}(1 + e^{−λ3θ(0)}).",
        "λ1",
        "(4.8)",
    ),
    _real(
        "lambda2",
        0.1,
        "Decay of the friction coefficient with the slip rate |s|.",
        "λ2",
        "(4.8)",
        lo_inclusive=True,
    ),
    _real(
        "lambda3",
        1.0,
        "Decay of the friction coefficient with the tip temperature θ(0).",
        "λ3",
        "(4.8)",
        lo_inclusive=True,
    ),
    _real(
        "k_wear",
        1e-4,
        "Archard wear coefficient: ξ' = k_we p|s|.",
        "k_we",
        "(2.23)",
        lo_inclusive=True,
        assumed=True,
    ),
    _real(
        "delta_star",
        0.0,
        "Hardness law H(p) = p(1 − δ*p)₊ of the friction bound; 0 is Coulomb.",
        "δ*",
        "(2.20)",
        lo_inclusive=True,
    ),
    SceneField(
        "p_star",
        "force",
        100.0,
        "Applied force p*(t): a number, [p_star] t/p points, or a Python function of t.",
        "p*",
        "(2.6)",
        valid="finite, >= 0: a number, points or a function of t",
    ),
    _real(
        "omega0",
        10.0,
        "Initial angular speed of a free wheel (not used when omega_prescribed is set).",
        "ω0",
        "(2.24)",
    ),
    SceneField(
        "omega_prescribed",
        "speed",
        None,
        "Prescribed wheel speed ω(t) (pin-on-disc "
        "drive, paper §1): None for a free wheel; a number or [omega_prescribed] t/omega "
        "points. ω has no equation, stop_omega does not apply.",
        "ω(t)",
        "§1",
        shown_default="none (free wheel)",
        valid="none, or finite, >= 0: a number or points",
    ),
    _real("xi0", 0.0, "Initial wear.", "ξ0", "(2.24)", lo_inclusive=True),
    SceneField(
        "theta_dev",
        "temperature",
        0.0,
        "Device temperature at the clamp x = L (§2, "
        "(2.12)): the beam's end is held at θ(L, t) = θ_dev(t); a number or [theta_dev] "
        "t/theta points.",
        "θ_dev",
        "(2.12)",
        valid="finite: a number or points",
    ),
    SceneField(
        "gamma_dev",
        "exchange",
        None,
        "Heat exchange coefficient at the clamp (§2): None holds the beam's end at "
        "θ(L, t) = θ_dev(t); a number γ_dev ≥ 0 gives the exchange condition "
        "k_B θ_x(L, t) = γ_dev (θ_dev(t) − θ(L, t)) (0: an insulated clamp).",
        "γ_dev",
        "§2",
        shown_default="none (held at θ_dev)",
        valid="none, or finite, >= 0",
    ),
    # lo = 2: the smallest mesh every method runs (one element has no interior beam dof; ida,
    # paper and the exact inclusion fail on it, cvode runs)
    SceneField(
        "n_elements",
        "int",
        1000,
        "Number of beam elements of the uniform mesh (paper: 1000; Examples 3–4: 10).",
        "—",
        "SPEC §4",
        lo=2,
        lo_inclusive=True,
        hi=1_000_000,
        hi_inclusive=True,
    ),
    _real("t_end", 3.0, "Final time.", "T"),
    _real(
        "stop_omega",
        0.001,
        "The wheel counts as stopped when ω reaches this (free wheel only).",
        "—",
        "SPEC §6",
        lo_inclusive=True,
        below="omega0",
    ),
    _real(
        "eps",
        1e-3,
        "Width ε of the regularised friction sign sgn_ε of the adaptive methods.",
        "—",
        "SPEC §4",
    ),
    SceneField(
        "regularization",
        "choice",
        "tanh",
        "Shape of sgn_ε: tanh(s/ε) or s/√(s²+ε²).",
        "—",
        "SPEC §4",
        choices=("tanh", "sqrt"),
    ),
    SceneField(
        "wheel_model",
        "choice",
        "none",
        "Wheel temperature: not computed, one lumped bulk temperature, or the field (2.13)–(2.17).",
        "—",
        "SPEC §5",
        choices=("none", "lumped", "field"),
    ),
    _real("R", 0.15, "Wheel radius.", "R", assumed=True),
    _real("wheel_thickness", 0.02, "Wheel thickness.", "h_w", assumed=True),
    _real(
        "patch_radius",
        0.01,
        "Radius of the contact patch on the wheel face.",
        "r_c",
        "(2.16)",
        below="R",
        assumed=True,
    ),
    _real(
        "h_exchange",
        0.01,
        "Robin heat-exchange coefficient on the free wheel surface.",
        "h*_w",
        "(2.15)",
        lo_inclusive=True,
        assumed=True,
    ),
    _real("theta_amb", 0.0, "Ambient temperature.", "θ_amb", "(2.15)", assumed=True, **_ANY),
    _real("theta_w0", 0.0, "Initial wheel temperature.", "θ_0w", "(2.17)", assumed=True, **_ANY),
    SceneField(
        "thermal_expansion",
        "bool",
        True,
        "Keep the α∫θ dx term of the contact pressure.",
        "—",
        "(2.6)",
    ),
    SceneField(
        "wear_feedback", "bool", True, "Keep the −δ_w ξ term of the contact pressure.", "—", "(2.6)"
    ),
    SceneField(
        "friction",
        "choice",
        "auto",
        "Friction model: auto (the exact stick–slip "
        "inclusion in stop-time queries with ida, the regularised sign in simulate and "
        "the other methods), regularised (sgn_ε everywhere) or switching (the exact "
        "inclusion everywhere, ida only).",
        "—",
        "(2.20)–(2.22)",
        choices=("auto", "regularised", "switching"),
    ),
    SceneField(
        "beam_model",
        "choice",
        "auto",
        "The beam model: auto (by the scene's scales and the stability of sliding: the "
        "quasi-static beam when its dynamics average out, else the full one; a scaled "
        "scene's time series keeps the full model), full (the transient FEM beam), modal "
        "(the beam reduced to its tip and its lowest fixed-tip modes, Craig–Bampton; ida "
        "only), quasi-static (the beam's inertia dropped; ida only); the reduced beams put "
        "the heat on a mesh graded to the tip.",
        "—",
        "(2.8)",
        choices=("auto", "full", "modal", "quasi-static"),
    ),
    SceneField(
        "beam_modes",
        "int",
        0,
        "Fixed-tip modes kept by the modal beam (0: twice the modes unstable at the start, "
        "at least 4).",
        "—",
        "(2.8)",
        lo=0,
        lo_inclusive=True,
        hi=200,
        hi_inclusive=True,
    ),
    SceneField(
        "heat_elements",
        "int",
        0,
        "Elements of the beam temperature's own mesh, graded towards the tip, in the "
        "reduced beam models (0: 40); the full model's heat shares the beam's mesh.",
        "—",
        "SPEC §4",
        lo=0,
        lo_inclusive=True,
        hi=100_000,
        hi_inclusive=True,
    ),
    SceneField(
        "friction_law",
        "law",
        None,
        "A user friction law bm.FrictionLaw(mu(s_abs, "
        "theta)) instead of (4.8); None is the paper's law (Python only, not in TOML).",
        "μ",
        "(4.8)",
        shown_default="(4.8)",
        valid="none, or a FrictionLaw",
    ),
    SceneField(
        "physical",
        "physical",
        None,
        "The brake in SI units (a PhysicalBrake, from Scene.from_physical or a [physical] "
        "TOML table): the scaled fields above are derived from it and the outputs report "
        "in SI; None: a scaled scene.",
        "—",
        "",
        shown_default="none (scaled)",
        valid="none, or a PhysicalBrake",
    ),
)

#: The same records by name.
FIELDS_BY_NAME: dict[str, SceneField] = {f.name: f for f in FIELDS}


def field_names(toml_only: bool = True) -> list[str]:
    """The field names in the Scene's order (by default those a TOML file or ``--set`` takes)."""
    return [f.name for f in FIELDS if f.in_toml or not toml_only]
