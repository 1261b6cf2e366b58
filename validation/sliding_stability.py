"""Stability of steady sliding (issue 37): the complex eigenvalue analysis against the runs.

The beam linearised about steady sliding at a frozen wheel speed, tip temperature and
pressure (brake_mol.analysis; the friction's slope a negative damping λ2 μ H(p) at the tip)
predicts whether the tip's vibration grows. Checked here:

1. the verdicts of Examples 1–4 at t = 0, beside their transient runs (the exact inclusion):
   an unstable start sticks within the first vibration periods, a stable one does not;
2. the speed at which Example 2 loses stability: 25.797 at the initial tip temperature, and
   along its own run (its ω, θ(0) and p) against the run's first stick;
3. the convergence of the eigenvalues with the mesh (Δx⁴);
4. the growth rates against transient runs at a prescribed wheel speed on both sides of the
   threshold (Example 2 with λ3 = 0, no thermal expansion, no wear: the linearisation's
   frozen state holds; the force ramped on over t ≤ 20 so the vibration starts small and
   stays linear; rtol 1e-10, the oscillation is 1e-3 of the deflection): the envelope of
   u(0, t) − F₀/(3c²) fitted after t = 40;
5. the undamped steel pin of issue 37: what a stop-time query of it does now, on the full
   beam and on the model auto picks.

Writes sliding_stability.md, sliding_stability.csv and sliding_stability.png.

    python validation/sliding_stability.py [--quick] [--outdir DIR]
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from scipy.integrate import trapezoid

import brake_mol as bm

try:
    from _common import parser, table, write_csv
except ImportError:  # imported as validation.sliding_stability
    from validation._common import parser, table, write_csv

#: the steel pin of issue 37 (handbook steel), undamped, 200 N at 3 m/s
PIN = dict(
    youngs_modulus=210e9, density=7850.0, length=0.1, width=0.01, height=0.01,
    conductivity=50.0, heat_capacity=460.0, inertia=0.02, wheel_radius=0.15,
    wheel_thickness=0.02, wheel_density=7850.0, wheel_conductivity=50.0,
    wheel_heat_capacity=460.0, arm=0.03, force=200.0, omega0=100.0, lambda1=0.35,
)  # fmt: skip


def first_stick(sol) -> float:
    """The start of the first stick phase of an exact-inclusion run (inf: none)."""
    for start, _end, mode in sol.friction_modes or []:
        if mode == "stick":
            return float(start)
    return math.inf


def envelope_rate(t, x, after: float) -> tuple[float, np.ndarray, np.ndarray]:
    """The growth rate of |x|'s peaks after ``after`` (a least-squares line of log |peak|)."""
    from scipy.signal import find_peaks

    pk, _ = find_peaks(np.abs(x))
    tp, ap = t[pk], np.abs(x[pk])
    keep = tp > after
    return float(np.polyfit(tp[keep], np.log(ap[keep]), 1)[0]), tp, ap


def verdicts(n_cea: int, n_run: int) -> list[dict]:
    rows = []
    d_c2_b4 = 1e-3 * 100.0 * 1.8751040687119611**4
    for ex in (1, 2, 3, 4):
        scene = bm.Scene.paper_example(ex)
        r = bm.stability(scene, n_elements=n_cea)
        run = bm.simulate(
            scene.replace(n_elements=n_run, friction="switching", t_end=3.0),
            rtol=1e-8,
            fields=False,
            t_eval=np.linspace(0, 3, 3001),
        )
        i = r.least_stable
        sticks = [a for a, _b, m in run.friction_modes or [] if m == "stick"]
        rows.append(
            {
                "example": ex,
                "omega0": scene.omega0,
                "p*": scene.p_star,
                "c_neg": r.negative_damping,
                "first-order threshold d c² β₁⁴/4": d_c2_b4 / 4,
                "growth rate": float(r.growth_rates[i]),
                "frequency": float(r.frequencies[i]),
                "verdict": r.verdict,
                "run: stick phases, t ≤ 3": len(sticks),
                "run: stick phases, 2 ≤ t ≤ 3": sum(a >= 2.0 for a in sticks),
            }
        )
    return rows


def example2_along_its_run(n: int, rtol: float):
    """Example 2 to its stop (the exact inclusion): the map along its own state, and the
    transient's first stick."""
    scene = bm.Scene.paper_example(2).replace(n_elements=n, friction="switching")
    T = bm.stopping_time(scene, rtol=rtol)
    sol = bm.simulate(
        scene.replace(t_end=T), rtol=rtol, fields=False, t_eval=np.linspace(0, T, 4001)
    )
    smap = bm.stability_map(sol, n_elements=n)
    at_start = bm.stability_map(scene, omega=np.linspace(100, 2, 99), n_elements=max(n, 20))
    return scene, T, sol, smap, at_start


def transient_growth(speeds, n: int, t_end: float, rtol: float) -> list[dict]:
    base = bm.Scene.paper_example(2).replace(
        lambda3=0.0,
        thermal_expansion=False,
        wear_feedback=False,
        k_wear=0.0,
        n_elements=n,
        friction="switching",
        p_star=bm.PiecewiseLinear([0.0, 20.0], [0.0, 10.0]),
    )
    rows, curves = [], []
    for w in speeds:
        scene = base.replace(omega_prescribed=w, t_end=t_end)
        pred = bm.stability(scene, omega=w, pressure=10.0)
        t0 = time.perf_counter()
        sol = bm.simulate(
            scene, rtol=rtol, fields=False, t_eval=np.linspace(0, t_end, int(200 * t_end) + 1)
        )
        wall = time.perf_counter() - t0
        x = sol.tip_displacement - pred.sliding.friction_force / (3 * scene.c2)
        g, tp, ap = envelope_rate(sol.t, x, 40.0)
        s1 = pred.eigenvalues[0]
        rows.append(
            {
                "omega": w,
                "predicted growth": float(s1.real),
                "measured growth": g,
                "relative difference": (g - s1.real) / abs(s1.real),
                "predicted frequency": float(abs(s1.imag) / (2 * math.pi)),
                "min slip": float(sol.slip.min()),
                "wall [s]": wall,
            }
        )
        curves.append((w, tp, ap, s1.real))
    return rows, curves


def mesh_convergence(meshes, reference: int) -> list[dict]:
    rows = []
    for ex in (1, 2):
        scene = bm.Scene.paper_example(ex)
        ref = bm.stability(scene, n_elements=reference, mesh_check=False).eigenvalues[0]
        last = None
        for n in meshes:
            r = bm.stability(scene, n_elements=n)
            err = abs(r.eigenvalues[0] - ref)
            rows.append(
                {
                    "example": ex,
                    "elements": n,
                    "mode 1 eigenvalue": f"{r.eigenvalues[0]:.10g}",
                    "error": err,
                    "error bar (Richardson)": float(r.mesh_error[0]),
                    "observed order": math.log2(last / err) if last else math.nan,
                }
            )
            last = err
    return rows


def pin_now(damped: bool = True) -> dict:
    """The undamped pin's stop-time query on the full beam (20 elements: it stops and says
    why) and as a physical scene asks it by default (beam_model "auto": the quasi-static
    beam, sliding being stable)."""
    scene = bm.Scene.from_physical(**PIN, n_elements=20)
    t0 = time.perf_counter()
    try:
        bm.stopping_time(scene.replace(beam_model="full"))
        what, steps = "stopped", math.nan
    except bm.SolverError as exc:
        what, steps = str(exc), exc.partial.stats["steps"]
    wall = time.perf_counter() - t0
    row = {"full beam: message": what, "full beam: steps": steps, "full beam: wall [s]": wall}
    t0 = time.perf_counter()
    T = bm.stopping_time(scene) * scene.physical.scales().time
    row["auto: model"] = bm.solvers.stop_time_scene(scene, "ida").beam_model
    row["auto: T* [s]"] = T
    row["auto: wall [s]"] = time.perf_counter() - t0
    if damped:
        scene = bm.Scene.from_physical(**PIN, loss_factor=2e-3, n_elements=10)
        t1 = time.perf_counter()
        row["loss factor 2e-3: T* [s]"] = bm.stopping_time(scene) * scene.physical.scales().time
        row["rigid T* [s]"] = bm.scene_scales(scene).rigid_stop_time
        row["loss factor 2e-3: wall [s]"] = time.perf_counter() - t1
    return row


def plot(path, at_start, smap, T_stick, curves):
    import matplotlib.pyplot as plt

    from brake_mol.plotting import plot_stability_map

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    plot_stability_map(at_start, ax=axes[0])
    axes[0].set_title("Example 2 at θ(0) = 0: unstable below ω = 25.8", fontsize=9)
    ax = axes[1]
    ax.plot(smap.t, smap.max_growth, lw=1.0, label="least stable mode (CEA along the run)")
    ax.axhline(0, color="k", lw=0.6)
    if math.isfinite(T_stick):
        ax.axvline(T_stick, color="tab:red", ls="--", lw=0.8, label="the run's first stick")
    ax.set_xlabel("time t [scaled]")
    ax.set_ylabel("growth rate Re s [scaled]")
    ax.set_title("Example 2 along its own run (ω, θ(0), p of the run)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax = axes[2]
    for w, tp, ap, g in curves:
        (line,) = ax.semilogy(tp, ap, ".", ms=1.5, label=f"ω = {w:g}: run")
        ref = ap[np.searchsorted(tp, 40.0)]
        ax.semilogy(tp, ref * np.exp(g * (tp - 40.0)), "-", lw=0.8, color=line.get_color())
    ax.set_xlabel("time t [scaled]")
    ax.set_ylabel("|u(0,t) − F₀/(3c²)| at its peaks [scaled]")
    ax.set_title("Envelopes (dots) and the CEA growth rates (lines)", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6, ncol=2)
    fig.suptitle("Stability of steady sliding: complex eigenvalues against transient runs")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> dict:
    ap = parser(__doc__)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    q = args.quick
    t0 = time.perf_counter()
    v = verdicts(n_cea=20 if q else 40, n_run=10 if q else 20)
    scene2, T2, sol2, smap2, at_start = example2_along_its_run(5 if q else 20, 1e-6 if q else 1e-8)
    T_stick = first_stick(sol2)
    lost = [th for th in smap2.thresholds if th["becomes"] == "unstable"]
    g = np.nan_to_num(smap2.max_growth)
    cut = lost[0]["t"] if lost else smap2.t[-1]
    early = smap2.t <= cut
    before = float(trapezoid(g[early], smap2.t[early]))
    after = float(trapezoid(g[~early], smap2.t[~early])) if (~early).any() else 0.0
    gain = before + after
    speeds = (22.0,) if q else (22.0, 24.0, 25.0, 26.5, 27.5, 30.0)
    grow, curves = transient_growth(speeds, 5 if q else 20, 100.0 if q else 220.0, 1e-10)
    conv = mesh_convergence((5, 10, 20) if q else (5, 10, 20, 40, 80), 160 if q else 640)
    pin = pin_now(damped=not q)
    write_csv(grow, out / "sliding_stability.csv")
    plot(out / "sliding_stability.png", at_start, smap2, T_stick, curves)
    (th0,) = at_start.thresholds
    lines = [
        "# Stability of steady sliding: complex eigenvalues against the runs",
        "",
        f"`validation/sliding_stability.py{' --quick' if q else ''}`. The beam linearised "
        "about steady sliding at a frozen wheel speed, tip temperature and pressure "
        "(`bm.stability`, `bm.stability_map`): the friction law (4.8) falls with the slip "
        "speed, a negative damping c_neg = λ2 μ H(p) at the tip; to first order a mode grows "
        "at −d ω_n²/2 + 2 c_neg.",
        "",
        "## The paper's examples at t = 0, and their runs",
        "",
        *table(v, ".4g"),
        "",
        "Where steady sliding is unstable the runs stick and slip throughout (stick phases "
        "of the exact inclusion to the end of the window, long after the start-up); Example "
        "2's stable start never sticks.",
        "",
        "## Where Example 2 loses stability",
        "",
        f"At the initial tip temperature: below ω = {th0['omega']:.6g} (mode {th0['mode']}; "
        "tests/test_stability.py checks it against 4000 analytic cantilever modes to 1e-6). "
        f"Along its own run ({scene2.n_elements} elements, the exact inclusion, T* = {T2:.6g}), "
        "with the tip temperature and pressure the run reached: "
        + (
            f"unstable from t = {lost[0]['t']:.6g} (ω = {lost[0]['omega']:.6g})"
            if lost
            else "no loss of stability before the stop"
        )
        + f"; the run's first stick at t = {T_stick:.6g}"
        + (f" (ω = {np.interp(T_stick, sol2.t, sol2.omega):.6g})" if math.isfinite(T_stick) else "")
        + f". The first mode's net amplitude factor over the run, exp ∫σ dt: e^{gain:.4g} "
        f"(decay e^{before:.4g} before the threshold, growth e^{after:.4g} after it): the "
        "vibration the late instability amplifies has decayed to nothing by then, so the run "
        "reaches its stop sliding; a brake that slows through the threshold from a "
        "vibrating state would stick (the growth-rate table below).",
        "",
        "## Growth rates against transient runs at a prescribed wheel speed",
        "",
        "Example 2 with λ3 = 0, no thermal expansion and no wear (the frozen state of the "
        "analysis holds exactly), 10 → ramped force, rtol 1e-10:",
        "",
        *table(grow, ".4g"),
        "",
        "## Eigenvalue convergence with the mesh",
        "",
        *table(conv, ".3g"),
        "",
        "The order is 4 (Hermite cubics) until the rounding of the receptance (1e-11).",
        "",
        "## The undamped steel pin of issue 37",
        "",
        *table([pin], ".4g"),
        "",
        "Before: 2,000,000 steps in 57–107 s, then 'raise max_steps or loosen the "
        "tolerances'; the default mesh ran > 10 minutes.",
        "",
        "![sliding stability](sliding_stability.png)",
        "",
        f"{time.perf_counter() - t0:.0f} s for the section.",
        "",
    ]
    (out / "sliding_stability.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    worst = max(abs(r["relative difference"]) for r in grow)
    assert worst < 0.05, f"CEA and transient growth rates differ by {worst:.3g}"
    assert [r["verdict"].startswith("unstable") for r in v] == [True, False, True, True]
    assert [r["run: stick phases, 2 ≤ t ≤ 3"] > 0 for r in v] == [True, False, True, True]
    assert abs(th0["omega"] - 25.797) < 1e-3
    return {"growth": grow, "verdicts": v, "threshold": th0["omega"], "stick": T_stick}


if __name__ == "__main__":
    main()
