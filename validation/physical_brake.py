"""A worked real brake in SI units (issue 23): a steel pin pressed on a steel disc.

The inputs are handbook values for carbon steel (E = 200 GPa, ρ = 7850 kg/m³, κ = 50 W/(m K),
c = 460 J/(kg K), α_T = 12e-6 /K), a pin-on-disc load and speed in the range of ASTM G99
rigs (20 N at 100 rpm on a 0.1 m track: about 1 m/s), μ ≈ 0.4 (λ1; dry steel on steel), a
mild-wear Archard coefficient k_A = 1e-13 m³/(N m), a Kelvin–Voigt viscosity η = 8e4 Pa s
(a loss factor of 2e-3, a damping ratio of 1e-3, at the pin's first bending frequency) and a
spring-loaded arm of contact stiffness 2e5 N/m. The run is at the defaults (issue 38): no
mesh is given, the beam model is the one its scales call for (``beam_model = "auto"``: the
quasi-static beam, its heat on a mesh graded to the tip), and the estimate's error bar holds
the model's error. The results: the stopping time with its error bar (s), the pin tip's
temperature rise (K), the wear (µm); and the same numbers from the scaled scene times the
scales (scene/physical.py).

    python validation/physical_brake.py [--quick] [--outdir DIR]
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import brake_mol as bm

try:
    from _common import parser, table
except ImportError:  # imported as validation.physical_brake
    from validation._common import parser, table

#: the brake (SI numbers; strings with units work with pint: "100 rpm", "20 degC")
BRAKE = dict(
    youngs_modulus=2.0e11,
    density=7850.0,
    length=0.1,
    width=0.01,
    height=0.01,
    viscosity=8e4,
    conductivity=50.0,
    heat_capacity=460.0,
    expansion=1.2e-5,
    contact_stiffness=2e5,
    wheel_mass=11.1,
    wheel_radius=0.15,
    wheel_thickness=0.02,
    wheel_density=7850.0,
    wheel_conductivity=50.0,
    wheel_heat_capacity=460.0,
    heat_transfer=20.0,
    arm=0.1,
    force=20.0,
    omega0=100 * 2 * math.pi / 60,
    lambda1=0.4,
    lambda2=0.01,
    lambda3=0.01,
    wear_coefficient=1e-13,
    temperature=293.15,
    t_end=1.0,
)


def main(argv=None) -> dict:
    ap = parser(__doc__)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    scene = bm.Scene.from_physical(**BRAKE, wheel_model="lumped")  # every default
    sc = scene.physical.scales()
    t0 = time.perf_counter()
    est = bm.stopping_time_estimate(scene, rtol=1e-7)
    t_est = time.perf_counter() - t0
    T = est.value * sc.time
    run = bm.simulate(
        scene.replace(friction="switching", t_end=1.02 * est.value), rtol=1e-7, fields=False
    )
    scales = bm.scene_scales(scene)
    rise = (run.tip_temperature.max()) * sc.temperature
    wear_um = run.wear[-1] * sc.length * 1e6
    wheel_rise = run.wheel_max_temperature.max() * sc.wheel_temperature
    J = 0.5 * BRAKE["wheel_mass"] * BRAKE["wheel_radius"] ** 2
    mu0 = 0.5 * 0.4 * math.exp(-0.01 * 0.1 * BRAKE["omega0"]) * 2
    rigid = J * BRAKE["omega0"] / (BRAKE["arm"] * mu0 * BRAKE["force"])
    from brake_mol.plotting import plot_solution

    plot_solution(
        run,
        out / "physical_brake.png",
        panels=("omega", "tip_temperature", "wear", "friction_force"),
        title="steel pin on a steel disc, 20 N at 100 rpm (SI units)",
    )
    rows = [
        {"quantity": "stopping time T*", "SI": f"{T:.6g} s ± {est.error * sc.time:.2g} s",
         "scaled × scale": f"{est.value:.6g} × t_s {sc.time:.4g} s = {est.value * sc.time:.6g} s"},
        {"quantity": "pin tip temperature rise", "SI": f"{rise:.4g} K",
         "scaled × scale": f"{run.tip_temperature.max():.4g} × Θ_s {sc.temperature:.4g} K"},
        {"quantity": "wear (pin shortening)", "SI": f"{wear_um:.3g} µm",
         "scaled × scale": f"{run.wear[-1]:.4g} × L {sc.length:g} m"},
        {"quantity": "disc temperature rise (lumped)", "SI": f"{wheel_rise:.3g} K",
         "scaled × scale": f"{run.wheel_max_temperature.max():.4g} × Θ_ws {sc.wheel_temperature:.4g} K"},
    ]  # fmt: skip
    lines = [
        "# A real brake in SI units: a steel pin on a steel disc",
        "",
        f"`validation/physical_brake.py{' --quick' if args.quick else ''}` "
        f"(every default: the {est.model} beam — {est.model_reason}; the exact stick–slip "
        "inclusion, rtol 1e-7). Inputs: "
        + ", ".join(f"{k} = {v:g}" for k, v in BRAKE.items() if isinstance(v, float))
        + " (SI). Sources: the module docstring.",
        "",
        "Scales (scene/physical.py): "
        f"L = {sc.length:g} m, t_s = L² √(ρA/EI) = {sc.time:.4g} s, F_s = EI/L² = "
        f"{sc.force:.4g} N, Θ_s = F_s/(ρcA) = {sc.temperature:.4g} K, Θ_ws = "
        f"F_s/(ρ_w c_w L²) = {sc.wheel_temperature:.4g} K.",
        "",
        *table(rows),
        "",
        f"The rigid-beam estimate at the initial friction, J ω0/(h μ P) = {rigid:.4g} s, is "
        f"{'above' if rigid > T else 'below'} T*: the pin heats, μ (4.8) falls with θ, and the "
        "thermal expansion against the arm's stiffness adds pressure. The error bar: "
        + ", ".join(f"{k} {v * sc.time:.2g} s" for k, v in est.components.items())
        + f"; {t_est:.0f} s for the estimate.",
        "",
        f"Before the run (`bm.scene_scales`): the first bending mode {scales.first_frequency:.4g} "
        f"Hz ({scales.periods_per_stop:.4g} periods per stop, damping ratio "
        f"{scales.damping_ratio_first:.2g}), the heat's penetration "
        f"{scales.penetration_depth * 1e3:.3g} mm of the {scales.beam_length * 1e3:.3g} mm pin, "
        f"steady sliding {scales.stability} (`bm.stability`). The run took "
        f"{run.stats['steps']} steps ({run.model} beam, its heat on "
        f"{run.stats.get('heat_elements', scene.n_elements)} elements); before issue 38 the "
        "same estimate ran the full beam on 20 uniform elements for 63 s, its tip "
        "temperature under-resolved (T* = 1.65603 ± 0.00092 s).",
        "",
        "![run](physical_brake.png)",
        "",
    ]
    (out / "physical_brake.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return {"T": T, "error": est.error * sc.time, "rise": rise, "wear_um": wear_um, "rigid": rigid}


if __name__ == "__main__":
    main()
