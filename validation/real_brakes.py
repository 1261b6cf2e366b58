"""Three real brakes as an engineer meets them, at every default (issue 40).

Representative inputs, with their sources:

* **steel pin-on-disc rig** (ASTM G99-like): a 10 × 10 × 100 mm steel pin (carbon steel:
  E = 210 GPa, ρ = 7850 kg/m³, κ = 50 W/(m K), c = 460 J/(kg K), α_T = 12e-6 1/K, loss
  factor 1e-3: Cremer & Heckl's flexural loss factors of steel) pressed with 200 N by a dead
  weight on a steel disc (J = 0.02 kg m², track radius 30 mm, 100 rad/s), μ = 0.35 (dry
  steel on steel);
* **car pad on a cast-iron disc**: a friction-composite pad 60 mm long (the beam's axis,
  through its thickness and backing), 50 × 12 mm section (E = 2 GPa, ρ = 2500 kg/m³,
  κ = 1 W/(m K), c = 1000 J/(kg K), α_T = 20e-6 1/K, loss factor 0.05: Limpert, *Brake
  Design and Safety*, the friction materials' data) on grey cast iron (ρ = 7200 kg/m³,
  κ = 50 W/(m K), c = 500 J/(kg K)), a hydraulic caliper's 5 kN, J = 1 kg m² at 100 rad/s,
  effective radius 0.12 m, μ = 0.4;
* **bicycle disc brake**: a resin pad 4 mm thick (beam length), 18 × 15 mm (E = 5 GPa,
  ρ = 2400 kg/m³, κ = 1.5 W/(m K), c = 1000 J/(kg K), loss factor 0.05) on a 160 mm steel
  rotor 1.8 mm thick (stainless: ρ = 7900 kg/m³, κ = 16 W/(m K), c = 500 J/(kg K)),
  1000 N of a hydraulic caliper at a 70 mm effective radius, the wheel's share of rider and
  bike (J = m r² = 45 kg × (0.34 m)² = 5.2 kg m²) at 25 rad/s (8.5 m/s), μ = 0.45.

For each: the scales, the beam model auto picks, T* with its error bar against the
rigid-beam estimate, the peak tip temperature and deflection, the plausibility warnings and
the wall time. Before issue 40 the defaults (the contact stiffness EA/L, γ = 0.5) put the
pin rig's T* 46 % short and the bicycle's 27 % short, the pad's tip at 2154 K, silently.

Writes real_brakes.md.

    python validation/real_brakes.py [--quick] [--outdir DIR]
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np

import brake_mol as bm

try:
    from _common import parser, table
except ImportError:  # imported as validation.real_brakes
    from validation._common import parser, table

BRAKES = {
    "steel pin-on-disc rig": dict(
        youngs_modulus=210e9, density=7850.0, length=0.1, width=0.01, height=0.01,
        conductivity=50.0, heat_capacity=460.0, expansion=12e-6, loss_factor=1e-3,
        inertia=0.02, wheel_density=7850.0, wheel_conductivity=50.0,
        wheel_heat_capacity=460.0, arm=0.03, force=200.0, omega0=100.0, lambda1=0.35,
    ),
    "car pad on a cast-iron disc": dict(
        youngs_modulus=2e9, density=2500.0, length=0.06, width=0.05, height=0.012,
        conductivity=1.0, heat_capacity=1000.0, expansion=20e-6, loss_factor=0.05,
        inertia=1.0, wheel_density=7200.0, wheel_conductivity=50.0, wheel_heat_capacity=500.0,
        arm=0.12, force=5000.0, omega0=100.0, lambda1=0.4,
    ),
    "bicycle disc brake": dict(
        youngs_modulus=5e9, density=2400.0, length=0.004, width=0.018, height=0.015,
        conductivity=1.5, heat_capacity=1000.0, expansion=20e-6, loss_factor=0.05,
        inertia=5.2, wheel_density=7900.0, wheel_conductivity=16.0, wheel_heat_capacity=500.0,
        arm=0.07, force=1000.0, omega0=25.0, lambda1=0.45,
    ),
}  # fmt: skip


def rigid_estimate(inputs: dict) -> float:
    """J ω0 / (h μ P): the rigid-beam stop at constant friction, in s."""
    return (
        inputs["inertia"] * inputs["omega0"] / (inputs["arm"] * inputs["lambda1"] * inputs["force"])
    )


def answer(name: str, inputs: dict) -> dict:
    scene = bm.Scene.from_physical(**inputs)  # every default
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t0 = time.perf_counter()
        est = bm.stopping_time_estimate(scene)
        wall = time.perf_counter() - t0
        T, err = est.in_si(scene)
        run = bm.simulate(scene.replace(t_end=1.01 * est.value), fields=False)
    si = run.in_units()
    told = [str(w.message) for w in caught if issubclass(w.category, bm.PlausibilityWarning)]
    told = list(dict.fromkeys(told + [w for w in run.warnings if "energy balance" not in w]))
    L = scene.physical.length
    return {
        "brake": name,
        "model": est.model,
        "gamma (effusivity)": scene.gamma,
        "T* [s]": T,
        "± [s]": err,
        "rigid J ω0/(h μ P) [s]": rigid_estimate(inputs),
        "T*/rigid": T / rigid_estimate(inputs),
        "peak tip temperature [K]": float(np.max(si.tip_temperature)),
        "tip deflection / L": float(np.max(np.abs(si.tip_displacement))) / L,
        "warnings": "; ".join(told) or "none",
        "wall [s]": wall,
    }


def main(argv=None) -> list[dict]:
    ap = parser(__doc__)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    t0 = time.perf_counter()
    rows = [answer(n, b) for n, b in BRAKES.items()]
    lines = [
        "# Three real brakes at their defaults",
        "",
        f"`validation/real_brakes.py{' --quick' if args.quick else ''}`: every input default "
        "but the brake's own (the module docstring names them and their sources): a "
        "force-controlled actuator (no thermal or wear pressure), the effusivity heat "
        "partition, the beam model auto picks, its meshes.",
        "",
        *table(rows, ".5g"),
        "",
        "Before issue 40 the defaults (contact stiffness EA/L: the beam's expansion became "
        "force; γ = 0.5) put the pin rig's T* 46 % short and the bicycle's 27 % short, and the "
        "pad's tip at 2154 K, without a warning.",
        "",
        f"{time.perf_counter() - t0:.0f} s for the section.",
        "",
    ]
    (out / "real_brakes.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    for r in rows:
        assert 0.95 < r["T*/rigid"] < 1.3, r
    return rows


if __name__ == "__main__":
    main()
