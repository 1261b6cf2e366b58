"""The physical inputs of a brake in SI (:class:`~brake_mol.scene.physical.PhysicalBrake`):
each one's unit, meaning and default (:data:`QUANTITIES`), which are required where
(:func:`missing`), their conversion from numbers, pint quantities or strings with units
(:func:`to_si`), and the scaled fields they set (:data:`DERIVED`, :data:`BACK`)."""

from __future__ import annotations

import math
from typing import Any

from brake_mol.errors import SceneError

__all__ = [
    "QUANTITIES", "DERIVED", "BACK", "AXIAL", "BETA1", "FIELD_NAMES", "NOT_GIVEN", "missing",
    "to_si",
]  # fmt: skip

#: Each physical input: (SI unit in pint's notation, meaning, default or None if required).
QUANTITIES: dict[str, tuple[str, str, Any]] = {
    # beam
    "youngs_modulus": ("Pa", "beam Young's modulus E", None),
    "density": ("kg/m**3", "beam density ρ", None),
    "length": ("m", "beam length L (tip to clamp)", None),
    "area": ("m**2", "beam cross-section |A_b| (or width × height)", 0.0),
    "second_moment": ("m**4", "beam second moment I of the section (or width·height³/12)", 0.0),
    "width": ("m", "rectangular section: width (across the bending plane)", 0.0),
    "height": ("m", "rectangular section: height (in the bending plane)", 0.0),
    "viscosity": ("Pa*s", "Kelvin–Voigt viscosity η (σ = Eε + ηε_t)", 0.0),
    "loss_factor": (
        "",
        "material loss factor at the first bending mode (η = loss_factor·E/ω₁)",
        0.0,
    ),
    "conductivity": ("W/(m*K)", "beam thermal conductivity κ", None),
    "heat_capacity": ("J/(kg*K)", "beam specific heat capacity c", None),
    "expansion": ("1/K", "beam thermal expansion coefficient α_T", 0.0),
    # wheel
    "inertia": ("kg*m**2", "wheel moment of inertia J (or from wheel_mass: ½ m R²)", 0.0),
    "wheel_mass": ("kg", "wheel mass (a uniform disc: J = ½ m R²)", 0.0),
    "wheel_radius": ("m", "wheel radius R", 0.0),
    "wheel_thickness": ("m", "wheel thickness", 0.0),
    "wheel_density": ("kg/m**3", "wheel density ρ_w", 0.0),
    "wheel_conductivity": ("W/(m*K)", "wheel thermal conductivity κ_w", 0.0),
    "wheel_heat_capacity": ("J/(kg*K)", "wheel specific heat capacity c_w", 0.0),
    "heat_transfer": ("W/(m**2*K)", "wheel surface heat transfer coefficient H", 0.0),
    # contact
    "arm": ("m", "height h of the contact above the wheel axis", None),
    "force": ("N", "applied force P* (a number; a t/force table: force_t, force_values)", None),
    "omega0": ("rad/s", "initial wheel speed (rpm accepted with pint)", None),
    "stop_omega": ("rad/s", "speed that counts as stopped", 0.0),
    "lambda1": ("", "friction law (4.8): λ1 (μ = ½λ1 e^{−λ2|s|}(1 + e^{−λ3 θ}))", 0.4),
    "lambda2": ("s/m", "friction law (4.8): λ2, per sliding speed", 0.0),
    "lambda3": ("1/K", "friction law (4.8): λ3, per tip temperature rise", 0.0),
    "gamma": (
        "",
        "fraction of the frictional power that enters the beam (default: the "
        "effusivity split √(κρc)_beam / (√(κρc)_beam + √(κρc)_wheel))",
        math.nan,
    ),
    "wear_coefficient": ("m**3/(N*m)", "Archard's dimensional wear coefficient k_A", 0.0),
    "contact_stiffness": (
        "N/m",
        "stiffness k_c of the actuator behind the contact: 0 (the "
        "default) a force-controlled one (dead weight, hydraulics: no "
        "thermal or wear pressure), 'axial' the beam's EA/L (a rigid stop)",
        0.0,
    ),
    "patch_radius": ("m", "contact patch radius on the wheel face (default √(|A_b|/π))", 0.0),
    "eps": ("m/s", "regularisation width of sgn (default 1e-3 × arm × omega0)", 0.0),
    # temperatures
    "temperature": ("K", "initial temperature of beam and wheel T_ref (°C accepted)", 293.15),
    "device_temperature": ("K", "temperature of the clamp (default T_ref)", 0.0),
    "ambient_temperature": ("K", "ambient temperature (default T_ref)", 0.0),
    "temperature_limit": (
        "K",
        "the highest temperature the beam's material stands (a "
        "plausibility bound: beyond it a PlausibilityWarning)",
        1273.15,
    ),
    # run
    "t_end": ("s", "simulated time", 1.0),
}

_TEMPERATURES = ("temperature", "device_temperature", "ambient_temperature", "temperature_limit")
#: β₁ of the clamped–free beam: its first bending frequency is β₁²/t_s
BETA1 = 1.8751040687119611
#: contact_stiffness = "axial": the beam's own axial stiffness EA/L (a rigid stop)
AXIAL = -1.0
#: inputs whose default 0 means "not given" (required only where the scene uses them)
NOT_GIVEN = ("wheel_radius", "wheel_thickness", "wheel_density", "wheel_conductivity",
              "wheel_heat_capacity")  # fmt: skip
_ALWAYS = ("youngs_modulus", "density", "length", "conductivity", "heat_capacity", "arm",
           "force", "omega0")  # fmt: skip


def missing(vals: dict, given: set, wheel_model: str) -> list[str]:
    """Each required input not given, with its meaning and unit (:meth:`PhysicalBrake.
    from_inputs`: the wheel's only where the scene uses them)."""
    need = [k for k in _ALWAYS if k not in given]
    wheel = wheel_model in ("lumped", "field")
    if wheel or ("inertia" not in given and "wheel_mass" in given):
        need.append("wheel_radius")
    if wheel:
        need.append("wheel_thickness")
    if wheel or "gamma" not in given:
        need += ["wheel_density", "wheel_conductivity", "wheel_heat_capacity"]
    if "inertia" not in given and "wheel_mass" not in given:
        need.append("inertia")
    out = []
    for k in dict.fromkeys(need):
        if k in given:
            continue
        unit, meaning, _ = QUANTITIES[k]
        why = ""
        if k.startswith("wheel_") and k != "wheel_radius" and not wheel:
            why = ", for the heat partition (or give gamma)"
        elif k == "inertia":
            why = " (or wheel_mass and wheel_radius)"
        out.append(f"{k} ({meaning}, {unit or 'a number'}{why})")
    return out


#: the scaled scene fields a physical brake sets (:meth:`PhysicalBrake.scene_fields`)
DERIVED = (
    "c2", "d", "k_beam", "k_wheel", "alpha", "delta_w", "h", "J", "gamma", "lambda1", "lambda2",
    "lambda3", "k_wear", "p_star", "omega0", "stop_omega", "theta_dev", "theta_amb",
    "theta_w0", "R", "wheel_thickness", "h_exchange", "eps", "t_end", "patch_radius",
)  # fmt: skip
#: derived fields a physical scene's ``replace`` converts back to its inputs (sweeps, the
#: stop-time horizon, identification): scaled field -> (input, SI per scaled unit)
BACK = {
    "p_star": ("force", lambda sc, A: sc.force),
    "omega0": ("omega0", lambda sc, A: 1.0 / sc.time),
    "stop_omega": ("stop_omega", lambda sc, A: 1.0 / sc.time),
    "t_end": ("t_end", lambda sc, A: sc.time),
    "lambda1": ("lambda1", lambda sc, A: 1.0),
    "lambda2": ("lambda2", lambda sc, A: sc.time / sc.length),
    "lambda3": ("lambda3", lambda sc, A: 1.0 / sc.temperature),
    "gamma": ("gamma", lambda sc, A: 1.0),
    "k_wear": ("wear_coefficient", lambda sc, A: A / sc.force),
}


FIELD_NAMES = tuple(QUANTITIES) + ("force_t", "force_values")


def to_si(name: str, value: Any) -> float:
    """``value`` of the physical input ``name`` as a float in SI: a number is SI already; a
    pint Quantity or a string with units ("1000 rpm", "20 degC") is converted with pint.
    Raises SceneError (one line, naming ``name``) for a wrong dimension or a bad value."""
    unit = QUANTITIES[name][0] if name in QUANTITIES else ("s" if name == "force_t" else "N")
    if isinstance(value, bool):
        raise SceneError(f"physical {name} = {value!r}: must be a number or a quantity in {unit}")
    if isinstance(value, (int, float)):
        v = float(value)
    else:
        try:
            import pint
        except ImportError:
            raise SceneError(
                f"physical {name} = {value!r}: quantities with units need pint "
                "(pip install 'brake-mol[units]'); or give the number in SI "
                f"({unit or 'dimensionless'})"
            ) from None
        ureg = _registry()
        try:
            if isinstance(value, str):
                q = ureg.Quantity(value)
            elif hasattr(value, "magnitude") and hasattr(value, "units"):  # any registry's
                q = ureg.Quantity(value.magnitude, str(value.units))
            else:
                q = ureg.Quantity(value)
            q = q.to(unit or "dimensionless")
        except (pint.errors.DimensionalityError, pint.errors.UndefinedUnitError) as exc:
            raise SceneError(
                f"physical {name} = {value!r}: not a {QUANTITIES.get(name, ('', name))[1]} "
                f"in {unit or 'a pure number'} ({type(exc).__name__}: "
                f"{str(exc).splitlines()[0]})"
            ) from None
        except Exception as exc:  # noqa: BLE001 - pint's parse errors have many types
            raise SceneError(
                f"physical {name} = {value!r}: cannot read it as a quantity ({exc})"
            ) from None
        v = float(q.magnitude)
    if not math.isfinite(v):
        raise SceneError(f"physical {name} = {value!r}: must be finite")
    if name in _TEMPERATURES and v <= 0 and QUANTITIES[name][2] is not None and v != 0.0:
        raise SceneError(
            f"physical {name} = {value!r}: an absolute temperature must be > 0 K "
            "(give °C as a string, e.g. '20 degC')"
        )
    return v


_UREG = None


def _registry():
    global _UREG
    if _UREG is None:
        import pint

        _UREG = pint.UnitRegistry()
        _UREG.autoconvert_offset_to_baseunit = True
    return _UREG
