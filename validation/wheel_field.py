"""Wheel temperature field: convergence of the peak surface temperature, and what it costs.

Example 1 (50 elements, IDA rtol 1e-7) with R = 0.25 — with the default R = 0.15 the tip
displacement (up to 0.149) carries the patch beyond the rim (half-chord √(R² − h²) = 0.112),
which the code reports with a warning. The peak surface temperature occurs at t ≈ 0.2, so:

1. mesh convergence of the peak on [0, 0.5] (staggered, dt0/2), lumped and consistent mass
   (they bracket the peak), elements per patch radius 1 … 4 (quick: 1, 2), on the band the
   patch sweeps; the bracket's half-width and its observed order;
2. time convergence and work-precision of both couplings on the chosen mesh — staggered (dt
   series) and monolithic (rtol series) — against a dt0/16 reference;
3. Example 1 over 3 s on that mesh with the cheapest setting of each coupling: wall time,
   unknowns, where the time goes, the ratio monolithic / staggered.

Writes ``wheel_field.md``, ``wheel_field.csv``, ``wheel_work_precision.png``,
``wheel_face.png`` and ``wheel_track.png``.

    python validation/wheel_field.py [--quick]
"""
from __future__ import annotations

import math
import os
import time
import warnings
from pathlib import Path

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")  # single-threaded timings on the shared machine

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


def mono_row(sol, setting, wall) -> dict:
    st, ws = sol.stats, sol.wheel.stats
    return {"coupling": "monolithic", "setting": setting, "wall_s": wall,
            **quantities(sol.wheel), "steps": st["steps"], "factor_s": ws["wheel_factor_time"],
            "load_s": ws["wheel_residual_time"] + ws["wheel_jv_time"],
            "solve_s": ws["wheel_precond_time"], "failure": "",
            "mechanics_s": ws["mechanics_time"], "outputs_s": ws["outputs_time"],
            "linear_solves": st["linear_solves"], "newton_iterations": st["residual_evals"]}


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
    t_win = 0.15 if q else 0.5    # the peak happens at t ≈ 0.2: studies on [0, t_win]
    scene = bm.Scene.paper_example(1).replace(n_elements=20 if q else 50, R=0.25, t_end=t_end,
                                              wheel_model="field")
    t0 = time.perf_counter()
    mech = bm.simulate(scene, rtol=1e-7, wheel=False, fields=False, energy=False)
    t_mech = time.perf_counter() - t0
    win = scene.replace(t_end=t_win)
    mech_w = bm.simulate(win, rtol=1e-7, wheel=False, fields=False, energy=False)
    dt0 = min(scene.patch_radius / (4 * patch_speed(mech)), t_end / 600)  # the default dt
    repeats = 1

    # 1. mesh convergence on [0, t_win] (staggered, dt = dt0/2): lumped and consistent mass
    resolutions = (0.75, 1.5) if q else (1, 2, 3)
    mesh_rows = []
    for pr in resolutions:
        row = {"per_radius": pr}
        for mass in ("lumped", "consistent"):
            mesh = WheelMesh.for_path(win, mech_w, per_radius=pr, mass=mass)
            c0 = time.perf_counter()
            W = wheel_field(mech_w, mesh=mesh, dt=dt0 / 2, snapshot_times=None)
            print(f"  mesh {pr} {mass}: {mesh.size} unknowns, {time.perf_counter() - c0:.1f} s",
                  flush=True)
            Q = quantities(W)
            row.update({"mesh (r, φ, x)": str(mesh.shape), "unknowns": mesh.size,
                        f"peak_{mass}": Q["peak"], f"undershoot_{mass}": Q["undershoot"],
                        f"contact_end_{mass}": Q["contact_end"],
                        f"wall_s_{mass}": time.perf_counter() - c0})
        row["peak_mid"] = 0.5 * (row["peak_lumped"] + row["peak_consistent"])
        row["bracket_halfwidth"] = 0.5 * abs(row["peak_consistent"] - row["peak_lumped"]) / \
            row["peak_mid"]
        mesh_rows.append(row)
    gaps = [r["bracket_halfwidth"] for r in mesh_rows]
    for i, r in enumerate(mesh_rows):
        r["order_bracket"] = math.log(gaps[i - 1] / gaps[i]) / math.log(
            resolutions[i] / resolutions[i - 1]) if i > 0 and gaps[i] > 0 else float("nan")
    # the coarsest mesh whose bracket is within 1 % (midpoint within 1 % of the truth)
    ok = [r for r in mesh_rows if r["bracket_halfwidth"] < 1e-2]
    reached = bool(ok)
    pr_use = ok[0]["per_radius"] if ok else resolutions[-1]
    o = mesh_rows[-1]["order_bracket"]
    pr_needed = resolutions[-1] * (gaps[-1] / 1e-2) ** (1 / o) if (
        not reached and math.isfinite(o) and o > 0) else pr_use
    peak_mid = next(r["peak_mid"] for r in mesh_rows if r["per_radius"] == pr_use)
    mesh = WheelMesh.for_path(win, mech_w, per_radius=pr_use)           # lumped
    mesh_full = WheelMesh.for_path(scene, mech, per_radius=pr_use)

    # 2./3. time convergence and work-precision on that mesh, on [0, t_win]
    ref_div = 8
    ref = wheel_field(mech_w, mesh=mesh, dt=dt0 / ref_div, snapshot_times=None)
    peak_ref = quantities(ref)["peak"]
    wp = []
    factors = (4, 2, 1, 0.5) if not q else (4, 2, 1)
    print(f"mesh study done: per_radius {pr_use}, {mesh.size} unknowns", flush=True)
    for f in factors:
        wall, W = timed(lambda: wheel_field(mech_w, mesh=mesh, dt=dt0 * f, snapshot_times=None),
                        repeats)
        wp.append({"coupling": "staggered", "setting": f"dt = {dt0 * f:.3g}", "wall_s": wall,
                   **quantities(W), "steps": W.stats["steps"],
                   "factor_s": W.stats["factor_time"], "load_s": W.stats["load_time"],
                   "solve_s": W.stats["solve_time"], "failure": ""})
    print("staggered work-precision done", flush=True)
    for rtol in ((1e-3, 1e-4) if not q else (1e-3,)):
        try:
            wall, sol = timed(lambda: bm.simulate(win, rtol=rtol, wheel_coupling="monolithic",
                                                  wheel_mesh=mesh, wheel_snapshots=None,
                                                  fields=False, energy=False), 1)
            wp.append(mono_row(sol, f"rtol = {rtol:g}", wall))
        except bm.BrakeMolError as exc:
            wp.append({"coupling": "monolithic", "setting": f"rtol = {rtol:g}",
                       "wall_s": float("nan"), "peak": float("nan"), "failure": str(exc)[:120]})
    for r in wp:
        r["peak_error"] = abs(r["peak"] - peak_ref) / peak_ref if math.isfinite(r["peak"]) else \
            float("nan")

    # 4. the whole of Example 1 over t_end on that mesh: the cheapest settings whose time
    # error (on the window) is below 0.5 %, staggered and monolithic
    def cheapest(coupling):
        c = [r for r in wp if r["coupling"] == coupling and r["peak_error"] < 5e-3]
        return max(c, key=lambda r: -r["wall_s"]) if c else None

    best_s, best_m = cheapest("staggered"), cheapest("monolithic")
    print("work-precision done", flush=True)
    full = {}
    if best_s:
        dt_s = float(best_s["setting"].split("=")[1])
        wall, W = timed(lambda: wheel_field(mech, mesh=mesh_full, dt=dt_s), repeats)
        full["staggered"] = {"coupling": "staggered", "setting": best_s["setting"],
                             "wall_s": wall, "mechanics_s": t_mech, **quantities(W),
                             "steps": W.stats["steps"], "factor_s": W.stats["factor_time"],
                             "load_s": W.stats["load_time"], "solve_s": W.stats["solve_time"],
                             "unknowns": mesh_full.size, "mesh": str(mesh_full.shape)}
    if best_m:
        rt = float(best_m["setting"].split("=")[1])
        wall, sol = timed(lambda: bm.simulate(scene, rtol=rt, wheel_coupling="monolithic",
                                              wheel_mesh=mesh_full, fields=False, energy=False),
                          1)
        full["monolithic"] = dict(mono_row(sol, best_m["setting"], wall),
                                  unknowns=sol.stats["unknowns"], mesh=str(mesh_full.shape))
    ratio_mono = (full["monolithic"]["wall_s"] / (full["staggered"]["wall_s"] + t_mech)
                  if len(full) == 2 else float("nan"))

    # figures
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    n = [r["unknowns"] for r in mesh_rows]
    ax[0].semilogx(n, [r["peak_lumped"] for r in mesh_rows], "o-", label="lumped mass")
    ax[0].semilogx(n, [r["peak_consistent"] for r in mesh_rows], "s-", label="consistent mass")
    ax[0].set_xlabel("wheel unknowns")
    ax[0].set_ylabel(f"peak surface temperature on [0, {t_win:g}]")
    ax[0].legend(fontsize=8)
    ax[0].grid(alpha=0.3, which="both")
    st = [r for r in wp if r["coupling"] == "staggered"]
    ax[1].loglog([r["peak_error"] for r in st], [r["wall_s"] for r in st], "o-",
                 label="staggered BDF2 (field only)")
    mo = [r for r in wp if r["coupling"] == "monolithic" and math.isfinite(r["wall_s"])]
    ax[1].loglog([r["peak_error"] for r in mo], [r["wall_s"] for r in mo], "s-",
                 label="monolithic IDA (whole run)")
    ax[1].axvline(5e-3, color="k", lw=0.6, ls=":")
    ax[1].set_xlabel(f"peak error vs dt0/{ref_div} reference (per_radius {pr_use:g}, lumped)")
    ax[1].set_ylabel("wall time [s]")
    ax[1].legend(fontsize=8)
    ax[1].grid(alpha=0.3, which="both")
    fig.suptitle(f"wheel field, Example 1 on [0, {t_win:g}] (R = 0.25)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "wheel_work_precision.png", dpi=110)
    plt.close(fig)
    from brake_mol.plotting import plot_wheel_face, plot_wheel_track

    show = bm.simulate(scene, rtol=1e-7, wheel_mesh=WheelMesh.for_path(scene, mech, 1.0 if q
                                                                       else 2.0),
                       fields=False, energy=False)
    plot_wheel_face(show, out / "wheel_face.png")
    plot_wheel_track(show, out / "wheel_track.png")

    rows = [dict(r, section="mesh") for r in mesh_rows] + \
        [dict(r, section="time") for r in wp] + [dict(r, section="full") for r in full.values()]
    keys = sorted({k for r in rows for k in r})
    write_csv([{k: r.get(k, "") for k in keys} for r in rows], out / "wheel_field.csv")

    def fmt_full(name):
        r = full.get(name)
        if r is None:
            return f"- {name}: no setting reached 0.5 % time error."
        extra = (f" + mechanics {t_mech:.2f} s before it (IDA rtol 1e-7)"
                 if name == "staggered" else " (mechanics included)")
        more = (f"; mechanics {r['mechanics_s']:.2f} s, outputs {r['outputs_s']:.2f} s, the "
                f"rest IDA itself; {r['linear_solves']} preconditioner solves over "
                f"{r['newton_iterations']} Newton iterations" if name == "monolithic" else "")
        return (f"- {name} ({r['setting']}): {r['wall_s']:.2f} s{extra}; {r['steps']} steps; "
                f"factorisations {r['factor_s']:.2f} s, load/products {r['load_s']:.2f} s, "
                f"solves {r['solve_s']:.2f} s{more}; peak {r['peak']:.6g} at t = "
                f"{r['t_peak']:.3g}")

    mesh_cols = ["per_radius", "mesh (r, φ, x)", "unknowns", "peak_lumped", "peak_consistent",
                 "peak_mid", "bracket_halfwidth", "order_bracket", "undershoot_lumped",
                 "undershoot_consistent", "wall_s_lumped", "wall_s_consistent"]
    wp_cols = ["coupling", "setting", "wall_s", "steps", "peak", "peak_error", "undershoot",
               "factor_s", "load_s", "solve_s", "failure"]
    failed = [r for r in wp if r["failure"]]
    verdict = (f"the coarsest mesh whose bracket half-width is below 1 %: per_radius = "
               f"{pr_use:g}" if reached else
               f"NOT reached on these meshes: the finest (per_radius {resolutions[-1]:g}) "
               f"still has a half-width of {100 * gaps[-1]:.2f} %; at the observed order "
               f"{o:.2f} about per_radius {pr_needed:.1f} would be needed. The runs below use "
               f"per_radius {pr_use:g}")
    md = [
        "# Wheel temperature field", "",
        f"Example 1, {scene.n_elements} beam elements, R = 0.25 (see the notes), the mechanics "
        f"by IDA (rtol 1e-7: {mech.t.size} steps, {t_mech:.2f} s over {t_end:g} s). Default "
        f"staggered step dt0 = r_p/(4 max |patch speed|) = {dt0:.3g} (the patch moves over "
        f"the material at up to {patch_speed(mech):.2f}, Péclet |v| r_p/k_w = "
        f"{patch_speed(mech) * scene.patch_radius / scene.k_wheel:.0f}). The peak surface "
        f"temperature occurs at t ≈ 0.2, so the convergence studies run on [0, {t_win:g}]. "
        f"Wall times: minimum of {repeats} runs on a shared 2-core machine.", "",
        f"## Mesh convergence of the peak surface temperature (staggered, dt = dt0/2)", "",
        "Lumped mass converges from below, consistent mass from above: their midpoint "
        "estimates the peak and the half-width bounds its error.", "",
        *table([{k: r[k] for k in mesh_cols} for r in mesh_rows], ".4g"), "",
        f"Verdict (1 % target): {verdict}, {mesh.size} unknowns on the window "
        f"({mesh_full.size} for the whole run's band).", "",
        "## Time convergence and work-precision on that mesh (lumped)", "",
        f"Reference: staggered dt = dt0/{ref_div} = {dt0 / ref_div:.3g}, peak {peak_ref:.6g}. "
        "Staggered "
        "wall time is the field alone (the mechanics comes first and is shared); monolithic "
        "is the whole IDA run. 'load' = patch load and M/A products, 'solve' = FFT + band "
        "solves (monolithic: the preconditioner).", "",
        *table([{k: r.get(k, "") for k in wp_cols} for r in wp], ".3g"), "",
        "Failed runs: " + ("; ".join(f"{r['setting']}: {r['failure']}" for r in failed)
                           if failed else "none."), "",
        f"## Example 1 over {t_end:g} s at that mesh", "",
        "The cheapest setting of each coupling with a time error below 0.5 % on the window:",
        "", fmt_full("staggered"), fmt_full("monolithic"),
        f"- monolithic / (staggered + its mechanics): {ratio_mono:.2f}", "",
        "## Notes", "",
        "- The paper's data make the wheel temperatures large (~10⁵): k_w = 0.001 with "
        "(1 − γ)P_f up to ≈ 30 over a patch of radius 0.01 gives q r_p/k_w ≈ 10⁶. The numbers "
        "are the model's, in the paper's scaled units.",
        "- With the default R = 0.15 the patch leaves the face in Example 1 (u(0) up to 0.149 "
        "> √(R² − h²) = 0.112) during ~27 % of the run; the code warns and puts that heat on "
        "the rim nodes. Every run here uses R = 0.25.",
        "- `undershoot` = −min θ_w / max θ_w (the exact field is ≥ θ_amb = 0). The co-rotating "
        "frame has no advection term, so nothing oscillates; the consistent-mass Galerkin "
        "field dips below zero ahead of the fast patch until the mesh resolves it, the lumped "
        "one only through the flat elements of the graded thickness.",
        "- The staggered load is averaged over [t_{n+1} − dt/2, t_{n+1} + dt/2] (second order "
        "for BDF2); averaging over [t_n, t_{n+1}] lags by dt/2 and was first order.",
        "- The monolithic error test is rescaled by √(n_mech/N) so that the 10⁴–10⁵ wheel "
        "unknowns do not dilute IDA's RMS norm; IDA's left-preconditioned GMRES needs two "
        "preconditioner solves per Newton iteration even with the exact inverse.", "",
        "![wheel work precision](wheel_work_precision.png)", "",
        "![wheel face](wheel_face.png)", "", "![wheel track](wheel_track.png)", "",
    ]
    (out / "wheel_field.md").write_text("\n".join(md))
    return {"mesh": mesh_rows, "wp": wp, "per_radius": pr_use, "reached": reached,
            "full": full, "ratio": ratio_mono, "mechanics_s": t_mech}


if __name__ == "__main__":
    warnings.simplefilter("default")
    main()
