"""Wheel temperature field: convergence of the peak surface temperature, and what it costs.

Example 1 (50 elements, IDA rtol 1e-7) over 3 s with R = 0.25 — with the default R = 0.15 the
tip displacement (up to 0.149) carries the patch beyond the rim (half-chord √(R² − h²) =
0.112), which the code reports with a warning. The peak surface temperature is the maximum
over the contact face and over the whole run.

1. mesh convergence of the peak, staggered modal integrator with a fine time setting: mixed
   mass (the default) at 1 … 4 elements per patch radius, lumped and consistent mass (they
   bracket it) at 1 … 3; the finest mixed run is the reference, its distance to the next one
   its uncertainty;
2. time convergence and work-precision on the default mesh (2 per radius): the modal
   integrator (load samples per step), BDF2 (dt series) and the monolithic coupling (IDA,
   rtol series), against the modal run at dt0/2 with 8 samples;
3. the default run of Example 1 (what ``simulate`` does): wall time, unknowns and modes,
   where the time goes, its error; the monolithic coupling's cheapest setting within 1 %,
   and the ratio of the two.
4. sensitivity of the peak to the mechanics' tolerance (the staggered field reads P_f, u(0),
   ω from it).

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
    from _common import parser, table, timed, write_csv
except ImportError:
    from validation._common import parser, table, timed, write_csv


def quantities(W) -> dict:
    return {
        "peak": float(W.max_temperature.max()),
        "t_peak": float(W.t[int(np.argmax(W.max_temperature))]),
        "contact_end": float(W.contact_temperature[-1]),
        "heat_end": float(W.heat[-1]),
        "undershoot": float(-min(W.min_temperature.min(), 0.0) / W.max_temperature.max()),
    }


def stag_row(W, setting, wall, integrator) -> dict:
    st = W.stats
    return {
        "coupling": "staggered",
        "integrator": integrator,
        "setting": setting,
        "wall_s": wall,
        **quantities(W),
        "steps": st["steps"],
        "unknowns": st["unknowns"],
        "setup_s": st["factor_time"],
        "load_s": st["load_time"],
        "solve_s": st["solve_time"],
        "failure": "",
    }


def mono_row(sol, setting, wall) -> dict:
    st, ws = sol.stats, sol.wheel.stats
    return {
        "coupling": "monolithic",
        "integrator": "IDA",
        "setting": setting,
        "wall_s": wall,
        **quantities(sol.wheel),
        "steps": st["steps"],
        "unknowns": ws["unknowns"],
        "setup_s": ws["wheel_factor_time"],
        "load_s": ws["wheel_residual_time"] + ws["wheel_jv_time"],
        "solve_s": ws["wheel_precond_time"],
        "outputs_s": ws["outputs_time"],
        "mechanics_s": ws["mechanics_time"],
        "failure": "",
        "linear_solves": st["linear_solves"],
        "newton_iterations": st["residual_evals"],
    }


def main(argv=None) -> dict:
    ap = parser(__doc__)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    q = args.quick
    t_end = 0.15 if q else 3.0
    scene = bm.Scene.paper_example(1).replace(
        n_elements=20 if q else 50, R=0.25, t_end=t_end, wheel_model="field"
    )
    mech_rtol = 1e-7
    t_mech, mech = timed(
        lambda: bm.simulate(scene, rtol=mech_rtol, wheel=False, fields=False, energy=False),
        1 if q else 3,
    )
    dt0 = min(scene.patch_radius / (4 * patch_speed(mech)), t_end / 600)  # the default dt
    repeats = 1 if q else 2
    pr_default = 2.5

    def field(pr, mass="mixed", **kw):
        mesh = WheelMesh.for_path(scene, mech, per_radius=pr, mass=mass)
        c0 = time.perf_counter()
        W = wheel_field(mech, mesh=mesh, snapshot_times=None, **kw)
        return time.perf_counter() - c0, W

    # 1. mesh convergence (modal, dt0, 8 load samples per step: time error ≲ 0.1 %)
    fine_time = {"dt": dt0, "substeps": 8}
    res_mixed = (0.5, 0.75) if q else (1.0, 1.5, 2.0, 2.5, 3.0, 4.0)
    res_bracket = (0.5, 0.75) if q else (1.0, 2.0, 3.0)
    mesh_rows = []
    for pr in sorted(set(res_mixed) | set(res_bracket)):
        row = {"per_radius": pr}
        for mass in [
            m
            for m in ("lumped", "mixed", "consistent")
            if pr in (res_mixed if m == "mixed" else res_bracket)
        ]:
            wall, W = field(pr, mass, **fine_time)
            Q = quantities(W)
            print(f"  mesh {pr} {mass}: {W.stats['unknowns']} unknowns, {wall:.1f} s", flush=True)
            row.update(
                {
                    "mesh (r, φ, x)": str(W.stats["mesh"]),
                    "unknowns": W.stats["unknowns"],
                    f"peak_{mass}": Q["peak"],
                    f"t_peak_{mass}": Q["t_peak"],
                    f"undershoot_{mass}": Q["undershoot"],
                    f"wall_s_{mass}": wall,
                }
            )
        mesh_rows.append(row)
    mixed = [r for r in mesh_rows if "peak_mixed" in r]
    peak_ref = mixed[-1]["peak_mixed"]
    ref_unc = abs(mixed[-1]["peak_mixed"] - mixed[-2]["peak_mixed"]) / peak_ref
    for r in mesh_rows:
        for mass in ("lumped", "mixed", "consistent"):
            if f"peak_{mass}" in r:
                r[f"error_{mass}"] = (r[f"peak_{mass}"] - peak_ref) / peak_ref
        if "peak_lumped" in r and "peak_consistent" in r:
            r["bracket_halfwidth"] = (
                0.5
                * (r["peak_consistent"] - r["peak_lumped"])
                / (0.5 * (r["peak_consistent"] + r["peak_lumped"]))
            )
    default_row = next(r for r in mixed if r["per_radius"] == (0.5 if q else pr_default))
    mesh_error = abs(default_row["error_mixed"])

    # 2. time convergence / work-precision on the default mesh
    pr_use = 0.5 if q else pr_default
    mesh = WheelMesh.for_path(scene, mech, per_radius=pr_use)
    ref_wall, ref = field(pr_use, dt=dt0 / 2, substeps=8)
    peak_t_ref = quantities(ref)["peak"]
    wp = []
    for sub in (1, 2, 4) if q else (1, 2, 4, 8):
        wall, W = timed(
            lambda: wheel_field(mech, mesh=mesh, dt=dt0, substeps=sub, snapshot_times=None), repeats
        )
        wp.append(stag_row(W, f"dt0, {sub} samples", wall, "modal"))
    print("modal time series done", flush=True)
    for f in (1,) if q else (1, 0.5):
        wall, W = timed(
            lambda: wheel_field(
                mech, mesh=mesh, dt=dt0 * f, integrator="bdf2", snapshot_times=None
            ),
            1,
        )
        wp.append(stag_row(W, f"dt = {dt0 * f:.3g}", wall, "BDF2"))
    print("BDF2 series done", flush=True)
    for rtol in (1e-4,) if q else (1e-4, 3e-5, 1e-5):
        try:
            wall, sol = timed(
                lambda: bm.simulate(
                    scene,
                    rtol=rtol,
                    wheel_coupling="monolithic",
                    wheel_mesh=mesh,
                    wheel_snapshots=None,
                    fields=False,
                    energy=False,
                ),
                1,
            )
            wp.append(mono_row(sol, f"rtol = {rtol:g}", wall))
        except bm.BrakeMolError as exc:
            wp.append(
                {
                    "coupling": "monolithic",
                    "integrator": "IDA",
                    "setting": f"rtol = {rtol:g}",
                    "wall_s": float("nan"),
                    "peak": float("nan"),
                    "failure": str(exc)[:120],
                }
            )
        print(f"monolithic rtol {rtol:g} done", flush=True)
    # the mesh study's common time setting (dt0, 8 samples) is itself slightly low: correct
    # the mesh reference by the time error measured on the default mesh
    time_bias = default_row["peak_mixed"] / peak_t_ref - 1
    peak_mesh_ref = peak_ref
    peak_ref = peak_mesh_ref / (1 + time_bias)
    for r in wp:
        r["time_error"] = (
            (r["peak"] - peak_t_ref) / peak_t_ref if math.isfinite(r["peak"]) else float("nan")
        )
        r["total_error"] = (
            (r["peak"] - peak_ref) / peak_ref if math.isfinite(r["peak"]) else float("nan")
        )

    # 3. the default run, and the monolithic coupling's cheapest setting within 1 %
    wall_default, W_default = timed(
        lambda: wheel_field(mech, mesh=mesh, snapshot_times=None), repeats
    )
    d = stag_row(W_default, "default (dt0, 4 samples)", wall_default, "modal")
    d["total_error"] = (d["peak"] - peak_ref) / peak_ref
    d["modes"] = W_default.stats["modes"]
    mono_ok = [
        r
        for r in wp
        if r["coupling"] == "monolithic" and abs(r.get("total_error", math.inf)) < 1e-2
    ]
    best_m = min(mono_ok, key=lambda r: r["wall_s"]) if mono_ok else None
    ratio = best_m["wall_s"] / (wall_default + t_mech) if best_m else float("nan")
    stag_total = wall_default + t_mech

    # 4. the mechanics' tolerance
    tol_rows = []
    for rt in (1e-6,) if q else (1e-6, 1e-5):
        m2 = bm.simulate(scene, rtol=rt, wheel=False, fields=False, energy=False)
        W2 = wheel_field(m2, mesh=mesh, snapshot_times=None)
        tol_rows.append(
            {
                "mechanics rtol": rt,
                "steps": m2.t.size,
                "peak": float(W2.max_temperature.max()),
                "vs rtol 1e-7": (float(W2.max_temperature.max()) - d["peak"]) / d["peak"],
            }
        )

    # figures
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10.5, 4))
    for mass, mk in (("lumped", "o-"), ("mixed", "^-"), ("consistent", "s-")):
        rr = [r for r in mesh_rows if f"peak_{mass}" in r]
        ax[0].semilogx(
            [r["unknowns"] for r in rr], [r[f"peak_{mass}"] for r in rr], mk, label=f"{mass} mass"
        )
    ax[0].axhspan(peak_ref * 0.99, peak_ref * 1.01, color="0.85", label="reference ± 1 %")
    from matplotlib.ticker import NullFormatter

    ax[0].xaxis.set_minor_formatter(NullFormatter())  # the minor labels ran into each other
    ax[0].set_xlabel("wheel unknowns")
    ax[0].set_ylabel(f"peak surface temperature over [0, {t_end:g}] [scaled]")
    ax[0].set_title("mesh: the mass matrices bracket the peak", fontsize=9)
    ax[0].legend(fontsize=8)
    ax[0].grid(alpha=0.3, which="both")
    for name, mk in (("modal", "o-"), ("BDF2", "s-"), ("IDA", "^-")):
        rr = [r for r in wp if r["integrator"] == name and math.isfinite(r["wall_s"])]
        if rr:
            lab = {
                "modal": "staggered, modal (field only)",
                "BDF2": "staggered, BDF2 (field only)",
                "IDA": "monolithic IDA (whole run)",
            }[name]
            ax[1].loglog(
                [max(abs(r["time_error"]), 1e-6) for r in rr],
                [r["wall_s"] for r in rr],
                mk,
                label=lab,
            )
    ax[1].axvline(1e-2, color="k", lw=0.6, ls=":")
    ax[1].set_xlabel(f"|peak error| vs modal dt0/2 reference (per_radius {pr_use:g})")
    ax[1].set_ylabel("wall time [s]")
    ax[1].set_title("time integration: error against cost", fontsize=9)
    ax[1].legend(fontsize=8)
    ax[1].grid(alpha=0.3, which="both")
    fig.suptitle(f"wheel field, Example 1 over {t_end:g} s (R = 0.25)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "wheel_work_precision.png", dpi=110)
    plt.close(fig)
    from brake_mol.plotting import plot_wheel_face, plot_wheel_track

    show = bm.simulate(scene, rtol=mech_rtol, wheel_mesh=mesh, fields=False, energy=False)
    plot_wheel_face(show, out / "wheel_face.png")
    plot_wheel_track(show, out / "wheel_track.png")

    rows = (
        [dict(r, section="mesh") for r in mesh_rows]
        + [dict(r, section="time") for r in wp]
        + [dict(d, section="default")]
        + [dict(r, section="mechanics_rtol") for r in tol_rows]
    )
    keys = sorted({k for r in rows for k in r})
    write_csv([{k: r.get(k, "") for k in keys} for r in rows], out / "wheel_field.csv")

    mesh_cols = [
        "per_radius",
        "mesh (r, φ, x)",
        "unknowns",
        "peak_mixed",
        "error_mixed",
        "peak_lumped",
        "error_lumped",
        "peak_consistent",
        "error_consistent",
        "bracket_halfwidth",
        "undershoot_mixed",
        "wall_s_mixed",
    ]
    wp_cols = [
        "coupling",
        "integrator",
        "setting",
        "wall_s",
        "steps",
        "peak",
        "time_error",
        "total_error",
        "setup_s",
        "load_s",
        "solve_s",
        "failure",
    ]
    failed = [r for r in wp if r["failure"]]
    verdict = (
        "within" if abs(d["total_error"]) + ref_unc < 1e-2 else "NOT within"
    ) + f" 1 % (with the reference's ± {100 * ref_unc:.2f} %)"
    mono_line = (
        f"- monolithic ({best_m['setting']}, modal basis): {best_m['wall_s']:.1f} s "
        f"(mechanics included), {best_m['steps']} steps, peak error "
        f"{100 * best_m['total_error']:+.2f} %; residual + Jv {best_m['load_s']:.1f} s, "
        f"preconditioner {best_m['solve_s']:.1f} s, set-ups {best_m['setup_s']:.1f} s, "
        f"face outputs {best_m['outputs_s']:.1f} s, the rest IDA itself; "
        f"{best_m['linear_solves']} preconditioner solves over "
        f"{best_m['newton_iterations']} Newton iterations"
        if best_m
        else "- monolithic: no setting within 1 %."
    )
    md = [
        "# Wheel temperature field",
        "",
        f"Example 1, {scene.n_elements} beam elements, R = 0.25 (see the notes), over {t_end:g} s; "
        f"the mechanics by IDA (rtol {mech_rtol:g}: {mech.t.size} steps, {t_mech:.2f} s). "
        f"Default staggered step dt0 = r_p/(4 max |patch speed|) = {dt0:.3g} (the patch moves "
        f"over the material at up to {patch_speed(mech):.2f}, Péclet |v| r_p/k_w = "
        f"{patch_speed(mech) * scene.patch_radius / scene.k_wheel:.0f}). Peak = the largest "
        f"contact-face temperature over the whole run. Wall times: minimum of {repeats} runs "
        "on a shared 2-core machine.",
        "",
        "The staggered field is integrated in the eigenmodes of the wheel's operator "
        '(`integrator="modal"`): exact in time for a load linear between samples of the '
        "patch path, so its only time error is that sampling; BDF2 is kept as the "
        "cross-check.",
        "",
        "## Mesh convergence of the peak (modal, dt0, 8 load samples per step)",
        "",
        f"Reference: mixed mass at per_radius {mixed[-1]['per_radius']:g}, peak "
        f"{peak_mesh_ref:.6g} (per_radius {mixed[-2]['per_radius']:g} is "
        f"{100 * ref_unc:.2f} % from it: its uncertainty). Lumped mass lies below, consistent above, mixed in between and "
        "nearest; the convergence is not monotone below 2 per radius.",
        "",
        *table([{k: r.get(k, "") for k in mesh_cols} for r in mesh_rows], ".4g"),
        "",
        f"The default mesh (mixed, per_radius {pr_use:g}, {default_row['unknowns']} unknowns): "
        f"peak error {100 * default_row['error_mixed']:+.2f} % (± {100 * ref_unc:.2f} % "
        "reference uncertainty).",
        "",
        "## Time convergence and work-precision on the default mesh",
        "",
        f"Time reference: modal at dt0/2 with 8 samples per step, peak {peak_t_ref:.6g} "
        f"({ref_wall:.1f} s); the mesh study's setting (dt0, 8 samples) is "
        f"{100 * time_bias:+.2f} % from it, so the reference for `total_error` is the finest "
        f"mesh's peak corrected by that much: {peak_ref:.6g}. `time_error` is against the "
        "time reference. Staggered wall time is the field alone (the mechanics comes first and "
        "is shared); monolithic is the whole IDA run. setup = the modes' eigen-"
        "decomposition (BDF2: factorisations), load = patch loads (and BDF2's M/A products; "
        "monolithic: residual and Jv), solve = face outputs (BDF2: FFT + band solves; "
        "monolithic: preconditioner).",
        "",
        *table([{k: r.get(k, "") for k in wp_cols} for r in wp], ".3g"),
        "",
        "Failed runs: "
        + ("; ".join(f"{r['setting']}: {r['failure']}" for r in failed) if failed else "none."),
        "",
        f"## Example 1 over {t_end:g} s: the default run",
        "",
        f"- staggered, modal (`simulate(scene)` with wheel_model='field'): {wall_default:.2f} s "
        f"for the field + {t_mech:.2f} s mechanics = {stag_total:.2f} s; mesh "
        f"{d['unknowns']} unknowns, {d['modes']} modes × 2 (re/im); {d['steps']} steps × 4 "
        f"load samples; eigen-decomposition {d['setup_s']:.2f} s, load sub-steps "
        f"{d['load_s']:.2f} s, face outputs {d['solve_s']:.2f} s, the rest set-up and "
        f"bookkeeping; peak {d['peak']:.6g} at t = {d['t_peak']:.3g}, error "
        f"{100 * d['total_error']:+.2f} % — {verdict}.",
        mono_line,
        f"- monolithic / (staggered + its mechanics): {ratio:.2f}",
        "",
        "## Sensitivity to the mechanics' tolerance",
        "",
        "The staggered field reads P_f(t), u(0,t), ω(t) from the mechanics; the peak of the "
        "default run with other mechanics tolerances:",
        "",
        *table(tol_rows, ".4g"),
        "",
        "## Notes",
        "",
        "- The paper's data make the wheel temperatures large (~10⁵): k_w = 0.001 with "
        "(1 − γ)P_f up to ≈ 30 over a patch of radius 0.01 gives q r_p/k_w ≈ 10⁶. The numbers "
        "are the model's, in the paper's scaled units.",
        "- With the default R = 0.15 the patch leaves the face in Example 1 (u(0) up to 0.149 "
        "> √(R² − h²) = 0.112) during ~27 % of the run; the code warns and puts that heat on "
        "the rim nodes. Every run here uses R = 0.25.",
        "- The peak sits in a thin layer under a patch moving at Péclet ≈ 37: the x-layers "
        "(first one δ/(8 per_radius), δ = √(2 k_w r_p/v)) matter most; a first layer of δ/4 "
        "left the peak 1.3 % low at 2 per radius (measured on [0, 0.5]).",
        "- `undershoot` = −min θ_w / max θ_w on the face (the exact field is ≥ θ_amb = 0). The "
        "co-rotating frame has no advection term, so nothing oscillates; the Galerkin dip "
        "ahead of the fast patch shrinks with the mesh.",
        "- Monolithic: the mechanics is integrated at the same rtol as the wheel; the stick–"
        "slip trajectory moves the peak by 0.3 % between mechanics rtol 1e-7 and 1e-5 (section "
        "above), so the monolithic errors are not monotone in rtol; "
        "the tolerances are rescaled by √(n_mech/N) so that the wheel's unknowns do not dilute "
        "the mechanics' error test, and each modal unknown's atol is the temperature atol "
        "over its largest effect on the face.",
        "",
        "![wheel work precision](wheel_work_precision.png)",
        "",
        "![wheel face](wheel_face.png)",
        "",
        "![wheel track](wheel_track.png)",
        "",
    ]
    (out / "wheel_field.md").write_text("\n".join(md))
    return {
        "mesh": mesh_rows,
        "wp": wp,
        "default": d,
        "peak_ref": peak_ref,
        "ref_uncertainty": ref_unc,
        "mesh_error": mesh_error,
        "ratio": ratio,
        "mechanics_s": t_mech,
        "monolithic": best_m,
        "mechanics_rtol": tol_rows,
        "within_1pct": abs(d["total_error"]) + ref_unc < 1e-2,
        "time_bias": time_bias,
    }


if __name__ == "__main__":
    warnings.simplefilter("default")
    main()
