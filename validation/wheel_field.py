"""Wheel temperature field: convergence of the peak surface temperature, and what it costs.

Example 1 over 3 s (50 elements, IDA rtol 1e-7) with R = 0.25 — with the default R = 0.15
the tip displacement (up to 0.149) carries the patch beyond the rim (half-chord
√(R² − h²) = 0.112), which the code reports with a warning. On that mechanics:

1. mesh convergence of the peak surface temperature max θ_w (and of the temperature under
   the patch and the heat stored at t = 3), staggered coupling at a fixed fine dt, elements
   per patch radius 1 … 6 (quick: 1 … 3); observed orders, Richardson limit;
2. time-step convergence of the staggered BDF2 on one mesh;
3. work-precision of the two couplings on that mesh — staggered (dt series) and monolithic
   (rtol series) — against a tight reference, wall time of the wheel part (staggered: the
   field after the mechanics; monolithic: the whole IDA run, mechanics included, since it
   cannot be separated), minimum of repeats;
4. the cheapest run of each coupling whose peak is within 1 % of the converged value, with
   mesh size, unknowns and where the time goes; the ratio monolithic / staggered.

Writes ``wheel_field.md``, ``wheel_field.csv``, ``wheel_convergence.png``,
``wheel_work_precision.png``, ``wheel_face.png`` and ``wheel_track.png``.

    python validation/wheel_field.py [--quick]
"""
from __future__ import annotations

import math
import time
import warnings
from pathlib import Path

import numpy as np

import brake_mol as bm
from brake_mol.wheel import WheelMesh, patch_speed, wheel_field

try:
    from _common import parser, table, write_csv
except ImportError:
    from validation._common import parser, table, write_csv


def quantities(W) -> dict:
    return {"peak": float(W.max_temperature.max()),
            "t_peak": float(W.t[int(np.argmax(W.max_temperature))]),
            "contact_end": float(W.contact_temperature[-1]), "heat_end": float(W.heat[-1]),
            "undershoot": float(-min(W.min_temperature.min(), 0.0) / W.max_temperature.max())}


def orders(v):
    d = np.abs(np.diff(v))
    return [float("nan")] * 2 + [math.log2(d[i] / d[i + 1]) if d[i + 1] > 0 else float("nan")
                             for i in range(d.size - 1)]


def timed(fn, repeats):
    best, out = math.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None) -> dict:
    ap = parser(__doc__)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    q = args.quick
    t_end = 0.3 if q else 3.0
    scene = bm.Scene.paper_example(1).replace(n_elements=20 if q else 50, R=0.25, t_end=t_end,
                                              wheel_model="field")
    t0 = time.perf_counter()
    mech = bm.simulate(scene, rtol=1e-7, wheel=False, fields=False, energy=False)
    t_mech = time.perf_counter() - t0
    dt0 = min(scene.patch_radius / (4 * patch_speed(mech)), t_end / 600)  # the default dt
    repeats = 1 if q else 3

    # 1. mesh convergence (staggered, dt = default / 2)
    resolutions = (1, 2, 3) if q else (1, 2, 3, 4, 6)
    mesh_rows = []
    for pr in resolutions:
        mesh = WheelMesh.for_path(scene, mech, per_radius=pr)
        c0 = time.perf_counter()
        W = wheel_field(mech, mesh=mesh, dt=dt0 / 2, snapshot_times=None)
        mesh_rows.append({"per_radius": pr, "mesh (r, φ, x)": str(mesh.shape),
                          "unknowns": mesh.size, **quantities(W),
                          "wall_s": time.perf_counter() - c0})
    for key in ("peak", "contact_end", "heat_end"):
        for r, o in zip(mesh_rows, orders([r[key] for r in mesh_rows])):
            r[f"order_{key}"] = o
    p = [r["peak"] for r in mesh_rows]
    o_last = mesh_rows[-1]["order_peak"]
    o_use = o_last if (math.isfinite(o_last) and 0.5 < o_last < 4) else 2.0
    ratio = resolutions[-1] / resolutions[-2]
    peak_mesh_limit = p[-1] + (p[-1] - p[-2]) / (ratio ** o_use - 1)
    for r in mesh_rows:
        r["mesh_error"] = (r["peak"] - peak_mesh_limit) / peak_mesh_limit
    # the coarsest mesh within 0.5 % of the limit (half of the 1 % budget)
    pr_use = next((r["per_radius"] for r in mesh_rows if abs(r["mesh_error"]) < 5e-3),
                  resolutions[-1])
    mesh = WheelMesh.for_path(scene, mech, per_radius=pr_use)

    # 2./3. time convergence and work-precision on that mesh
    ref = wheel_field(mech, mesh=mesh, dt=dt0 / 16, snapshot_times=None)
    peak_ref = quantities(ref)["peak"]
    # converged in mesh and time: the mesh limit at dt0/2, plus the chosen mesh's time error
    peak_limit = peak_mesh_limit + (peak_ref - p[resolutions.index(pr_use)])
    wp = []
    factors = (4, 2, 1, 0.5, 0.25) if not q else (4, 2, 1, 0.5)
    for f in factors:
        wall, W = timed(lambda: wheel_field(mech, mesh=mesh, dt=dt0 * f, snapshot_times=None),
                        repeats)
        wp.append({"coupling": "staggered", "setting": f"dt = {dt0 * f:.3g}", "wall_s": wall,
                   **quantities(W), "steps": W.stats["steps"],
                   "factor_s": W.stats["factor_time"], "load_s": W.stats["load_time"],
                   "solve_s": W.stats["solve_time"], "failure": ""})
    for rtol in ((1e-3, 1e-4, 1e-5) if not q else (1e-3, 1e-4)):
        try:
            wall, sol = timed(lambda: bm.simulate(scene, rtol=rtol, wheel_coupling="monolithic",
                                                  wheel_mesh=mesh, wheel_snapshots=None,
                                                  fields=False, energy=False), repeats)
            st, ws = sol.stats, sol.wheel.stats
            wp.append({"coupling": "monolithic", "setting": f"rtol = {rtol:g}", "wall_s": wall,
                       **quantities(sol.wheel), "steps": st["steps"],
                       "factor_s": ws["wheel_factor_time"],
                       "load_s": ws["wheel_residual_time"] + ws["wheel_jv_time"],
                       "solve_s": ws["wheel_precond_time"], "failure": "",
                       "mechanics_s": ws["mechanics_time"], "outputs_s": ws["outputs_time"],
                       "linear_solves": st["linear_solves"],
                       "newton_iterations": st["residual_evals"]})
        except bm.BrakeMolError as exc:
            wp.append({"coupling": "monolithic", "setting": f"rtol = {rtol:g}",
                       "wall_s": float("nan"), "peak": float("nan"), "failure": str(exc)[:120]})
    for r in wp:
        r["peak_error"] = abs(r["peak"] - peak_ref) / peak_ref if math.isfinite(r["peak"]) else \
            float("nan")
        # against the converged value (mesh and time): what a user is told
        r["peak_error_vs_limit"] = abs(r["peak"] - peak_limit) / peak_limit \
            if math.isfinite(r["peak"]) else float("nan")

    def cheapest(coupling):
        ok = [r for r in wp if r["coupling"] == coupling and r["peak_error_vs_limit"] < 1e-2]
        return min(ok, key=lambda r: r["wall_s"]) if ok else None

    best_s, best_m = cheapest("staggered"), cheapest("monolithic")
    ratio_mono = best_m["wall_s"] / (best_s["wall_s"] + t_mech) if best_s and best_m else \
        float("nan")

    # figures
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].loglog([r["unknowns"] for r in mesh_rows[:-1]],
                 [abs(r["peak"] - p[-1]) / p[-1] for r in mesh_rows[:-1]], "o-",
                 label="peak θ_w, vs finest")
    c = [r["contact_end"] for r in mesh_rows]
    ax[0].loglog([r["unknowns"] for r in mesh_rows[:-1]],
                 [abs(x - c[-1]) / c[-1] for x in c[:-1]], "s-", label="θ_w under patch, t = end")
    ax[0].set_xlabel("wheel unknowns")
    ax[0].set_ylabel("relative difference")
    ax[0].legend(fontsize=8)
    ax[0].grid(alpha=0.3, which="both")
    st = [r for r in wp if r["coupling"] == "staggered"]
    ax[1].loglog([r["peak_error"] for r in st], [r["wall_s"] for r in st], "o-",
                 label=f"staggered BDF2 (+ mechanics {t_mech:.2f} s)")
    mo = [r for r in wp if r["coupling"] == "monolithic" and math.isfinite(r["wall_s"])]
    ax[1].loglog([r["peak_error"] for r in mo], [r["wall_s"] for r in mo], "s-",
                 label="monolithic IDA (whole run)")
    ax[1].axvline(1e-2, color="k", lw=0.6, ls=":")
    ax[1].set_xlabel(f"peak θ_w error vs reference (same mesh, per_radius {pr_use:g})")
    ax[1].set_ylabel("wall time [s]")
    ax[1].legend(fontsize=8)
    ax[1].grid(alpha=0.3, which="both")
    fig.suptitle(f"wheel field, Example 1 over {t_end:g} s (R = 0.25)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "wheel_work_precision.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.semilogx([r["unknowns"] for r in mesh_rows], p, "o-")
    ax.axhline(peak_mesh_limit, color="k", ls=":", lw=0.8, label="Richardson limit")
    ax.set_xlabel("wheel unknowns")
    ax.set_ylabel("peak surface temperature")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "wheel_convergence.png", dpi=110)
    plt.close(fig)
    from brake_mol.plotting import plot_wheel_face, plot_wheel_track

    show = bm.simulate(scene, rtol=1e-7, wheel_mesh=mesh, fields=False, energy=False)
    plot_wheel_face(show, out / "wheel_face.png")
    plot_wheel_track(show, out / "wheel_track.png")

    rows = [dict(r, section="mesh") for r in mesh_rows] + [dict(r, section="time") for r in wp]
    keys = sorted({k for r in rows for k in r})
    write_csv([{k: r.get(k, "") for k in keys} for r in rows], out / "wheel_field.csv")

    def fmt_best(r, name):
        if r is None:
            return f"- {name}: no run reached 1 %."
        extra = (f", mechanics {t_mech:.2f} s before it (IDA rtol 1e-7)" if name == "staggered"
                 else "")
        return (f"- {name} ({r['setting']}): {r['wall_s']:.2f} s{extra}; "
                f"peak error {100 * r['peak_error_vs_limit']:.2f} % of the converged value; "
                f"{r['steps']} steps; factorisations {r['factor_s']:.2f} s, load/products "
                f"{r['load_s']:.2f} s, solves {r['solve_s']:.2f} s")

    mesh_cols = ["per_radius", "mesh (r, φ, x)", "unknowns", "peak", "order_peak", "mesh_error",
                 "t_peak", "contact_end", "order_contact_end", "heat_end", "undershoot",
                 "wall_s"]
    wp_cols = ["coupling", "setting", "wall_s", "steps", "peak", "peak_error",
               "peak_error_vs_limit", "undershoot", "factor_s", "load_s", "solve_s", "failure"]
    failed = [r for r in wp if r["failure"]]
    md = [
        "# Wheel temperature field", "",
        f"Example 1 over {t_end:g} s, {scene.n_elements} beam elements, R = 0.25 (see below), "
        f"wheel Q1 mesh graded to the track and the contact face; the mechanics once by IDA "
        f"(rtol 1e-7, {mech.t.size} steps, {t_mech:.2f} s). Default staggered step "
        f"dt0 = r_p/(4 max|patch speed|) = {dt0:.3g} (patch speed over the material up to "
        f"{patch_speed(mech):.2f}). Wall times are the minimum of {repeats} runs, on a "
        "shared 2-core machine.", "",
        "## Mesh convergence of the peak surface temperature (staggered, dt = dt0/2)", "",
        *table([{k: r[k] for k in mesh_cols} for r in mesh_rows], ".4g"), "",
        f"Richardson limit of the peak (order {o_use:.2f}): {peak_mesh_limit:.6g}; with the "
        f"time error of the chosen mesh's dt0/2 run removed: {peak_limit:.6g}. "
        f"Mesh chosen below: the coarsest within 0.5 %: per_radius = {pr_use:g}, "
        f"{mesh.shape} = {mesh.size} unknowns.", "",
        "## Time convergence and work-precision on that mesh", "",
        f"Reference: staggered dt = dt0/16 = {dt0 / 16:.3g}, peak {peak_ref:.6g}. "
        "`peak_error`: against it (time error alone); `peak_error_vs_limit`: against the "
        "mesh-and-time converged value. Staggered wall time is the field alone (the mechanics "
        "comes first and is shared); monolithic is the whole IDA run. 'load' is the patch load "
        "and the M/A products, 'solve' the FFT + band solves (monolithic: the preconditioner).",
        "",
        *table([{k: r.get(k, "") for k in wp_cols} for r in wp], ".3g"), "",
        "Failed runs: " + ("; ".join(f"{r['setting']}: {r['failure']}" for r in failed)
                           if failed else "none."), "",
        "## The cheapest run within 1 % of the converged peak", "",
        fmt_best(best_s, "staggered"), fmt_best(best_m, "monolithic"),
        f"- monolithic / (staggered + its mechanics): {ratio_mono:.2f}", "",
        "Where the monolithic time goes (cheapest run): " + (
            f"mechanics {best_m['mechanics_s']:.2f} s, wheel residual + Jv "
            f"{best_m['load_s']:.2f} s, preconditioner solves {best_m['solve_s']:.2f} s, "
            f"factorisations {best_m['factor_s']:.2f} s, outputs {best_m['outputs_s']:.2f} s, "
            f"the rest IDA itself; {best_m['linear_solves']} preconditioner solves over "
            f"{best_m['newton_iterations']} Newton iterations." if best_m else "n/a"), "",
        "## Notes", "",
        "- The paper's data make the wheel temperatures large (~10⁵–10⁶): k_w = 0.001 with "
        "(1 − γ)P_f ≈ 20 over a patch of radius 0.01 gives q r_p/k_w ≈ 6·10⁵. The numbers are "
        "the model's in the paper's scaled units.",
        "- With the default R = 0.15 the patch leaves the face in Example 1 (u(0) up to 0.149 "
        "> √(R² − h²) = 0.112) during ~27 % of the run; the code warns and puts that heat on "
        "the rim nodes. Every run here uses R = 0.25.",
        "- `undershoot` = −min θ_w / max θ_w over the run (the exact field is ≥ θ_amb = 0): "
        "the consistent-mass Q1 Galerkin field dips slightly below zero ahead of the moving "
        "patch on coarse meshes; no oscillation grows, at the Péclet number "
        f"{patch_speed(mech) * scene.patch_radius / scene.k_wheel:.0f} of this run "
        "(|patch speed| r_p / k_w): the co-rotating frame has no advection term.",
        "- The staggered load is averaged over [t_{n+1} − dt/2, t_{n+1} + dt/2] (second order "
        "for BDF2); averaging over the step [t_n, t_{n+1}] lags by dt/2 and was first order.",
        "- The monolithic error test is rescaled by √(n_mech/N) so that the 10⁴–10⁵ wheel "
        "unknowns do not dilute IDA's RMS norm; IDA's left-preconditioned GMRES needs two "
        "preconditioner solves per Newton iteration even with the exact inverse.", "",
        "![wheel work precision](wheel_work_precision.png)", "",
        "![wheel convergence](wheel_convergence.png)", "",
        "![wheel face](wheel_face.png)", "", "![wheel track](wheel_track.png)", "",
    ]
    (out / "wheel_field.md").write_text("\n".join(md))
    return {"mesh": mesh_rows, "wp": wp, "peak_limit": peak_limit, "per_radius": pr_use,
            "best_staggered": best_s, "best_monolithic": best_m, "ratio": ratio_mono,
            "mechanics_s": t_mech}


if __name__ == "__main__":
    warnings.simplefilter("default")
    main()
