"""A real brake in SI units, and the scales that turn it into the paper's scaled scene.

The model (SPEC §1) is written in scaled variables: the beam of length L = 1, the equations
divided by ρ|A_b|. :class:`PhysicalBrake` holds a brake's quantities in SI;
:meth:`PhysicalBrake.scales` gives the factors (:class:`Scales`) and
:meth:`PhysicalBrake.scene_fields` the scaled scene fields. The derivation, term by term,
with X = L x, T = t_s t, U = L u, P = F_s p, Θ = T_ref + Θ_s θ (beam), Θ_w = T_ref + Θ_ws θ_w:

- beam (2.8): ρA U_TT + EI U_XXXX + ηI U_TXXXX = 0 (Kelvin–Voigt, σ = Eε + ηε_t), divided
  by ρA L/t_s²: **t_s = L² √(ρA/(EI))** (the bending time) makes c² = EI t_s²/(ρA L⁴) = 1,
  and d = η/(E t_s). A ``loss_factor`` ℓ instead of η gives η = ℓ E/ω₁ at the first bending
  frequency ω₁ = β₁²/t_s (β₁ = 1.8751): d = ℓ/β₁², the first mode's damping ratio ℓ/2 (a
  Kelvin–Voigt beam's ratio grows with the frequency: ζ_n = ℓ β_n²/(2β₁²)). Typical loss
  factors (flexural, room temperature): steel 1e-4–1e-3, cast iron 1e-3–1e-2 (Cremer &
  Heckl, *Structure-Borne Sound*, the tables of material loss factors; grey cast iron at the
  top of the range), friction composites (polymer-bonded pads) 1e-2–1e-1.
- tip force (2.20): the friction force F = μ H(P) enters the weak form as F w(0); divided
  like the beam, its scale is **F_s = ρA L²/t_s² = EI/L²**: p* = P*/F_s.
- wheel (2.22): J_phys Ω_T = −h_phys μ H(P): J = J_phys/(ρA L³), h = h_phys/L, ω = Ω t_s.
- contact pressure (2.6): the beam's thermal elongation α_T ∫(Θ − T_ref) dX and its wear Ξ
  against a contact stiffness k_c (default the beam's axial stiffness EA/L):
  P = P* + k_c (α_T ∫(Θ − T_ref) dX − Ξ), so α = k_c α_T L Θ_s/F_s and δ_w = k_c L/F_s.
- beam heat (2.9), (2.19): ρ c A Θ_T = κ A Θ_XX, κ A Θ_X(0) = −γ P_f (W):
  k_B = κ t_s/(ρ c L²) and **Θ_s = F_s/(ρ c A)** (the frictional work F_s L heating the
  beam's heat capacity ρ c A L).
- friction law (4.8): λ1 as given, λ2 = λ2_phys L/t_s (λ2_phys in s/m), λ3 = λ3_phys Θ_s
  (λ3_phys in 1/K).
- wear (2.23): Archard, Ξ_T = (k_A/A) P |S| with k_A in m³/(N m): k_we = k_A F_s/A.
- wheel heat (2.13–2.16): ρ_w c_w Θ_T = κ_w ΔΘ, κ_w ∂_nΘ = H (Θ_amb − Θ):
  k_w = κ_w t_s/(ρ_w c_w L²), h* = H t_s/(ρ_w c_w L) and **Θ_ws = F_s/(ρ_w c_w L²)** (the
  model's wheel has unit heat capacity per scaled volume); R, thickness and the patch
  radius in units of L.
- regularisation: ε = ε_phys t_s/L; by default 1e-3 of the initial sliding speed h ω0 (the
  paper's examples have h ω0 = 1, ε = 1e-3).

Outputs map back by the same factors (:meth:`Scales.factor`): time t_s, angular speed 1/t_s,
lengths L, speeds L/t_s, forces F_s, powers F_s L/t_s, energies (and the wheel's heat)
F_s L, beam temperatures Θ_s and wheel temperatures Θ_ws above T_ref.

Quantities are numbers in SI, or pint quantities / strings with units ("1000 rpm",
"20 degC", "5 mm") when pint is installed (``pip install 'brake-mol[units]'``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from brake_mol.errors import SceneError
from brake_mol.scene.physical_inputs import (
    AXIAL,
    BACK,
    BETA1,
    DERIVED,
    FIELD_NAMES,
    NOT_GIVEN,
    QUANTITIES,
    missing,
    to_si,
)

__all__ = ["PhysicalBrake", "Scales", "QUANTITIES", "DERIVED", "BACK", "si_factor", "to_si"]


def si_factor(brake: PhysicalBrake, field: str) -> tuple[str, float]:
    """(physical input, SI value per unit of the scaled ``field``) of a field in :data:`BACK`."""
    name, f = BACK[field]
    return name, f(brake.scales(), brake.section()[0])


@dataclass(frozen=True)
class Scales:
    """The factors between the scaled model and SI (module docstring).

    Attributes
    ----------
    length, time, force, temperature, wheel_temperature : float
        L (m), t_s (s), F_s (N), Θ_s and Θ_ws (K).
    reference_temperature : float
        T_ref (K): a scaled temperature 0.
    """

    length: float
    time: float
    force: float
    temperature: float
    wheel_temperature: float
    reference_temperature: float

    def factor(self, quantity: str) -> tuple[float, float]:
        """(scale, offset) with SI = scale × scaled + offset, for a quantity of
        :data:`brake_mol.solution.units.QUANTITY_UNITS`."""
        L, t, F = self.length, self.time, self.force
        return {
            "time": (t, 0.0),
            "angular_speed": (1.0 / t, 0.0),
            "length": (L, 0.0),
            "speed": (L / t, 0.0),
            "force": (F, 0.0),
            "power": (F * L / t, 0.0),
            "energy": (F * L, 0.0),
            "wheel_heat": (F * L, 0.0),
            "temperature": (self.temperature, self.reference_temperature),
            "wheel_temperature": (self.wheel_temperature, self.reference_temperature),
            "angle": (1.0, 0.0),
            "count": (1.0, 0.0),
            "none": (1.0, 0.0),
        }[quantity]


@dataclass(frozen=True)
class PhysicalBrake:
    """A brake in SI units (:data:`QUANTITIES` names each input, its unit and default).

    Build it with :meth:`Scene.from_physical <brake_mol.Scene.from_physical>` or a
    ``[physical]`` TOML table; every value is stored in SI.
    """

    items: tuple[tuple[str, Any], ...] = ()

    @property
    def values(self) -> dict[str, Any]:
        """Every input in SI, by name (:data:`QUANTITIES`; a force table as force_t and
        force_values)."""
        return dict(self.items)

    @classmethod
    def from_inputs(cls, wheel_model: str = "none", **inputs: Any) -> PhysicalBrake:
        """Check and convert the inputs (numbers in SI, pint quantities, strings).

        Every missing or contradictory input is named in one SceneError. An input the
        scene does not use is not required: the wheel's geometry and material only with a
        wheel temperature (``wheel_model`` "lumped" or "field"), its radius also for an
        inertia from ``wheel_mass``, its material also for the effusivity heat partition
        (no ``gamma`` given).
        """
        from brake_mol.scene.checks import suggest

        unknown = [k for k in inputs if k not in FIELD_NAMES]
        if unknown:
            raise SceneError(
                "physical: unknown quantit"
                + ("y " if len(unknown) == 1 else "ies ")
                + ", ".join(f"{k!r}{suggest(k, FIELD_NAMES)}" for k in unknown)
                + f"; the quantities: {', '.join(QUANTITIES)}"
            )
        table = inputs.pop("force_t", None), inputs.pop("force_values", None)
        if isinstance(inputs.get("force"), dict):
            d = inputs.pop("force")
            table = d.get("t"), d.get("force")
        # the values of another brake (``brake.values``) hand their defaults on as such: a
        # nan gamma is the effusivity split, a 0 of the wheel's inputs not given
        inputs = {
            k: v
            for k, v in inputs.items()
            if not (k == "gamma" and isinstance(v, float) and math.isnan(v))
            and not (k in NOT_GIVEN and isinstance(v, (int, float)) and v == 0)
        }
        problems: list[str] = []
        if "force" in inputs and table[0] is not None:
            problems.append("force and a force table both given (give one)")
        vals: dict[str, float] = {}
        for k, (_, _, default) in QUANTITIES.items():
            if k in inputs:
                if k == "contact_stiffness" and str(inputs[k]).strip().lower() == "axial":
                    vals[k] = AXIAL
                    continue
                try:
                    vals[k] = to_si(k, inputs[k])
                except SceneError as exc:
                    problems.append(str(exc).removeprefix("physical "))
            elif k == "force" and table[0] is not None:
                continue
            elif default is not None:
                vals[k] = float(default)
        if table[0] is not None:
            vals["force_t"] = tuple(to_si("force_t", x) for x in table[0])
            vals["force_values"] = tuple(to_si("force_values", x) for x in table[1] or ())
        given = set(inputs) | ({"force"} if table[0] is not None else set())
        absent = missing(vals, given, wheel_model)
        if absent:
            problems.insert(0, "missing " + "; ".join(absent))
        if problems:
            raise SceneError("physical: " + "; ".join(problems))
        out = cls(tuple(vals.items()))
        out._check()
        return out

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_") or name == "items":
            raise AttributeError(name)
        try:
            return dict(self.__dict__["items"])[name]
        except KeyError:
            raise AttributeError(name) from None

    # ------------------------------------------------------------------ derived
    def section(self) -> tuple[float, float]:
        """(|A_b|, I) in m², m⁴: given, or from width and height."""
        v = self.values
        A, I = v["area"], v["second_moment"]
        if v["width"] > 0 and v["height"] > 0:
            A = A or v["width"] * v["height"]
            I = I or v["width"] * v["height"] ** 3 / 12.0
        return A, I

    def inertia_si(self) -> float:
        v = self.values
        return v["inertia"] or 0.5 * v["wheel_mass"] * v["wheel_radius"] ** 2

    def scales(self) -> Scales:
        v = self.values
        A, I = self.section()
        E, rho, L = v["youngs_modulus"], v["density"], v["length"]
        t_s = L**2 * math.sqrt(rho * A / (E * I))
        F_s = E * I / L**2
        return Scales(
            length=L,
            time=t_s,
            force=F_s,
            temperature=F_s / (rho * v["heat_capacity"] * A),
            wheel_temperature=F_s / (self.wheel_material()[0] * self.wheel_material()[2] * L**2),
            reference_temperature=v["temperature"],
        )

    def scene_fields(self) -> dict[str, Any]:
        """The scaled scene fields this brake sets (module docstring, term by term)."""
        from brake_mol.scene.piecewise import PiecewiseLinear

        v = self.values
        A, I = self.section()
        sc = self.scales()
        L, t_s, F_s = sc.length, sc.time, sc.force
        E, rho = v["youngs_modulus"], v["density"]
        k_c = E * A / L if v["contact_stiffness"] == AXIAL else v["contact_stiffness"]
        h = v["arm"] / L
        omega0 = v["omega0"] * t_s
        T0 = v["temperature"]
        t_dev = v["device_temperature"] or T0
        t_amb = v["ambient_temperature"] or T0
        if "force_t" in v:
            p_star: Any = PiecewiseLinear(
                [t / t_s for t in v["force_t"]], [f / F_s for f in v["force_values"]]
            )
        else:
            p_star = v["force"] / F_s
        rho_w, k_w, c_w = self.wheel_material()
        out = {
            "c2": E * I * t_s**2 / (rho * A * L**4),
            "d": v["viscosity"] / (E * t_s) or v["loss_factor"] / BETA1**2,
            "k_beam": v["conductivity"] * t_s / (rho * v["heat_capacity"] * L**2),
            "k_wheel": k_w * t_s / (rho_w * c_w * L**2),
            "alpha": k_c * v["expansion"] * L * sc.temperature / F_s,
            "delta_w": k_c * L / F_s,
            "h": h,
            "J": self.inertia_si() / (rho * A * L**3),
            "gamma": self.heat_partition(),
            "lambda1": v["lambda1"],
            "lambda2": v["lambda2"] * L / t_s,
            "lambda3": v["lambda3"] * sc.temperature,
            "k_wear": v["wear_coefficient"] * F_s / A,
            "p_star": p_star,
            "omega0": omega0,
            "stop_omega": (v["stop_omega"] * t_s) or 1e-4 * omega0,
            "theta_dev": (t_dev - T0) / sc.temperature,
            "theta_amb": (t_amb - T0) / sc.wheel_temperature,
            "theta_w0": 0.0,
            "R": self.wheel_radius_si() / L,
            "wheel_thickness": (v["wheel_thickness"] or 0.1 * self.wheel_radius_si()) / L,
            "h_exchange": v["heat_transfer"] * t_s / (rho_w * c_w * L),
            "eps": (v["eps"] * t_s / L) or 1e-3 * h * omega0,
            "t_end": v["t_end"] / t_s,
        }
        out["patch_radius"] = (v["patch_radius"] or math.sqrt(A / math.pi)) / L
        return out

    def _check(self) -> None:
        """Every bad value at once, in one SceneError."""
        v = self.values
        A, I = self.section()
        bad: list[str] = []
        if not (A > 0 and I > 0):
            bad.append(
                "the beam's section needs area and second_moment, or width and height (got "
                f"area = {v['area']:g}, second_moment = {v['second_moment']:g}, width = "
                f"{v['width']:g}, height = {v['height']:g})"
            )
        if not self.inertia_si() > 0:
            bad.append("give the wheel's inertia (kg m²) or its wheel_mass (kg) and wheel_radius")
        for k in ("youngs_modulus", "density", "length", "conductivity", "heat_capacity",
                  "arm", "omega0", "t_end"):  # fmt: skip
            if not v[k] > 0:
                bad.append(f"{k} = {v[k]:g}: must be > 0 ({QUANTITIES[k][0]})")
        for k in ("wheel_radius", "wheel_thickness", "wheel_density", "wheel_conductivity",
                  "wheel_heat_capacity", "viscosity", "loss_factor", "expansion",
                  "heat_transfer", "wear_coefficient", "stop_omega", "lambda2", "lambda3",
                  "eps", "patch_radius"):  # fmt: skip
            if v[k] < 0:
                bad.append(f"{k} = {v[k]:g}: must be >= 0 ({QUANTITIES[k][0]})")
        if v["contact_stiffness"] < 0 and v["contact_stiffness"] != AXIAL:
            bad.append(
                f"contact_stiffness = {v['contact_stiffness']:g}: must be >= 0 (N/m) or 'axial'"
            )
        if math.isfinite(v["gamma"]) and not 0 <= v["gamma"] <= 1:
            bad.append(f"gamma = {v['gamma']:g}: must be in [0, 1]")
        if "force" in v and v["force"] < 0:
            bad.append(f"force = {v['force']:g}: must be >= 0 (N)")
        if v["viscosity"] > 0 and v["loss_factor"] > 0:
            bad.append(
                f"viscosity = {v['viscosity']:g} Pa s and loss_factor = {v['loss_factor']:g} "
                "both given; give one (loss_factor sets the viscosity loss_factor·E/ω₁ at the "
                "first bending frequency)"
            )
        if not v["loss_factor"] < 2.0:
            bad.append(
                f"loss_factor = {v['loss_factor']:g}: must be in [0, 2) (a damping ratio of "
                "loss_factor/2 at the first mode; 1e-4 steel .. 1e-1 pad materials)"
            )
        R = self.wheel_radius_si()
        if v["arm"] > 0 and v["arm"] >= R:
            bad.append(
                f"arm = {v['arm']:g} m: must be below wheel_radius = {R:g} m (the contact "
                "is on the wheel's face)"
            )
        if v["stop_omega"] >= v["omega0"] > 0:
            bad.append("stop_omega: must be below omega0")
        if bad:
            raise SceneError("physical: " + "; ".join(bad))

    # ------------------------------------------------------------------ unused inputs
    def wheel_radius_si(self) -> float:
        """R: given, or (not used: no wheel temperature, the inertia given) 2 (arm + patch
        radius), so that the scene's geometry checks hold."""
        v = self.values
        if v["wheel_radius"] > 0:
            return v["wheel_radius"]
        return 2.0 * (
            v["arm"] + (v["patch_radius"] or math.sqrt(max(self.section()[0], 0) / math.pi))
        )

    def wheel_material(self) -> tuple[float, float, float]:
        """(ρ_w, κ_w, c_w): given, or (not used) the beam's, so that the wheel's scale and
        fields stay defined."""
        v = self.values
        return (
            v["wheel_density"] or v["density"],
            v["wheel_conductivity"] or v["conductivity"],
            v["wheel_heat_capacity"] or v["heat_capacity"],
        )

    def heat_partition(self) -> float:
        """γ: given, or the effusivity split e_b/(e_b + e_w), e = √(κρc) (Charron's
        partition of the frictional heat between two bodies in sliding contact, as in
        Limpert's *Brake Design and Safety*: 0.5 for steel on steel, ~0.1 for a friction
        composite on cast iron)."""
        v = self.values
        if math.isfinite(v["gamma"]):
            return v["gamma"]
        rho_w, k_w, c_w = self.wheel_material()
        e_b = math.sqrt(v["conductivity"] * v["density"] * v["heat_capacity"])
        e_w = math.sqrt(k_w * rho_w * c_w)
        return e_b / (e_b + e_w)

    def to_toml_table(self) -> dict[str, Any]:
        """The values of a ``[physical]`` table (SI numbers; the defaults left out)."""
        out: dict[str, Any] = {}
        for k, (_, _, default) in QUANTITIES.items():
            v = self.values.get(k)
            if v is None or (isinstance(v, float) and math.isnan(v)):
                continue
            if default is None or v != default:
                out[k] = "axial" if (k == "contact_stiffness" and v == AXIAL) else v
        if "force_t" in self.values:
            out["force"] = {
                "t": list(self.values["force_t"]),
                "force": list(self.values["force_values"]),
            }
        return out

    def replace(self, wheel_model: str = "none", **changes: Any) -> PhysicalBrake:
        """A copy with some inputs changed (checked again, for a scene of ``wheel_model``)."""
        base = {
            k: x
            for k, x in self.values.items()
            if k not in ("force_t", "force_values")
            and not (k in NOT_GIVEN and x == QUANTITIES[k][2])
            and not (isinstance(x, float) and math.isnan(x))
        }
        if base.get("contact_stiffness") == AXIAL:
            base["contact_stiffness"] = "axial"
        if "force_t" in self.values and "force" not in changes:
            changes.setdefault("force_t", self.values["force_t"])
            changes.setdefault("force_values", self.values["force_values"])
        return PhysicalBrake.from_inputs(wheel_model, **{**base, **changes})
