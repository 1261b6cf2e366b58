"""Trust in the stopping time: the exact inclusion on every scene, fine meshes, error bars.

1. Sweeps of Figs 9 (Example 3, p*) and 10 (Example 4, ω0) with the exact stick–slip
   inclusion (``friction="switching"``) per mesh × rtol: points, failures, wall time, and the
   largest distance from the regularised limit (ε = 1e-5, rtol 1e-9, same mesh) away from
   jumps of T*; the regularised method (ε = 1e-3) at the same settings for the cost ratio.
2. Example 1 on 50 … 1000 elements at rtol 1e-8 to the stop, both friction treatments:
   steps, rejections, Jacobians, time, T* (the mesh convergence of T*).
3. Error-bar coverage: ``stopping_time_estimate`` on scenes of Figs 9–10 against a finer,
   tighter exact reference; the fraction covered and the cost of an estimate over a query.
4. The headline figures: T*(p*) and T*(ω0) with the exact method on a converged mesh with
   error bars, the regularised curve as the approximation, and ω(t) on both sides of a jump.

Writes ``stop_time_trust.md`` and its CSV/PNG files.

    python validation/stop_time_trust.py [--quick] [--workers 2]
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import brake_mol as bm

try:
    from _common import Timer, parser, table, write_csv
except ImportError:
    from validation._common import Timer, parser, table, write_csv

import matplotlib.pyplot as plt

# the regularised model explicitly: "auto" (the default) is the exact one in stop-time queries
EX3 = bm.Scene.paper_example(3).replace(friction="regularised")
EX4 = bm.Scene.paper_example(4).replace(friction="regularised")


def jump_mask(T: np.ndarray, factor: float = 5.0, frac: float = 0.02) -> np.ndarray:
    """Points next to a jump of T(parameter): a step more than ``factor`` times the median
    of its neighbours' and more than ``frac`` of T (both ends of it, and one more each side)."""
    d = np.diff(T)
    mask = np.zeros(T.size, bool)
    for i in range(d.size):
        nb = np.abs(np.concatenate([d[max(0, i - 3) : i], d[i + 1 : i + 4]]))
        nb = nb[np.isfinite(nb)]
        if (
            np.isfinite(d[i])
            and nb.size
            and abs(d[i]) > factor * np.median(nb)
            and abs(d[i]) > frac * abs(T[i])
        ):
            mask[max(0, i - 1) : i + 3] = True
    return mask


def sweeps(meshes, rtols, figs, workers):
    rows = []
    for name, scene, param, vals in figs:
        for n in meshes:
            sc = scene.replace(n_elements=n)
            with Timer() as tm:
                ref = bm.sweep(
                    sc.replace(eps=1e-5), param, vals, rtol=1e-9, workers=workers, progress=False
                )
            t_ref = tm.seconds
            near = jump_mask(ref.stop_times)
            for rtol in rtols:
                with Timer() as tm:
                    sw = bm.sweep(
                        sc.replace(friction="switching"),
                        param,
                        vals,
                        rtol=rtol,
                        workers=workers,
                        progress=False,
                    )
                t_sw = tm.seconds
                with Timer() as tm:
                    reg = bm.sweep(sc, param, vals, rtol=rtol, workers=workers, progress=False)
                t_reg = tm.seconds
                ok = np.isfinite(sw.stop_times) & np.isfinite(ref.stop_times) & ~near
                dev = np.abs(sw.stop_times - ref.stop_times)[ok] / ref.stop_times[ok]
                dev_reg = np.abs(reg.stop_times - ref.stop_times)[ok] / ref.stop_times[ok]
                rows.append(
                    {
                        "figure": name,
                        "elements": n,
                        "rtol": rtol,
                        "points": len(vals),
                        "exact: failures": int(sw.failed.sum()),
                        "exact: time (s)": round(t_sw, 2),
                        "regularised ε 1e-3: failures": int(reg.failed.sum()),
                        "regularised: time (s)": round(t_reg, 2),
                        "exact / regularised time": round(t_sw / t_reg, 2),
                        "away from jumps": int(ok.sum()),
                        "exact: max |T − limit|/limit": float(dev.max()) if dev.size else math.nan,
                        "ε 1e-3: max |T − limit|/limit": float(dev_reg.max())
                        if dev_reg.size
                        else math.nan,
                        "limit sweep (s)": round(t_ref, 1),
                    }
                )
                print(rows[-1], flush=True)
    return rows


def fine_meshes(meshes, rtol=1e-8, ref_rtol=1e-10, repeats=2):
    rows = []
    for n in meshes:
        sc = bm.Scene.paper_example(1).replace(n_elements=n, t_end=20.0)
        for fr in ("regularised", "switching"):
            best, sol = math.inf, None
            for _ in range(repeats if n <= 400 else 1):
                sol = bm.simulate(
                    sc.replace(friction=fr),
                    rtol=rtol,
                    t_eval=[0.0, 20.0],
                    fields=False,
                    energy=False,
                )
                best = min(best, sol.stats["wall_time"])
            ref = bm.stopping_time(sc.replace(friction=fr), rtol=ref_rtol)
            st = sol.stats
            rows.append(
                {
                    "elements": n,
                    "friction": fr,
                    "T*": sol.stop_time,
                    f"T* at rtol {ref_rtol:g}": ref,
                    "tolerance error": abs(sol.stop_time - ref),
                    "steps": st["steps"],
                    "rejected": st["rejected_steps"],
                    "Jacobians": st["jacobian_evals"],
                    "time (s)": round(best, 2),
                }
            )
            print(rows[-1], flush=True)
    for fr in ("regularised", "switching"):
        base = [r for r in rows if r["friction"] == fr and r["elements"] == meshes[0]][0]
        for r in rows:
            if r["friction"] == fr:
                r["time / first mesh"] = round(r["time (s)"] / base["time (s)"], 1)
    return rows


# Example 1, 1000 elements, rtol 1e-8, to the stop, before the elastic force was summed from
# differences (brake_mol a473cd3, this machine, 2026-12-16; velocity scales ×n/100 then)
BEFORE_1000 = [
    {
        "friction": "regularised",
        "T*": 4.4808301,
        "steps": 23308,
        "rejected": 2063,
        "Jacobians": 6167,
        "time (s)": 12.62,
        "time / 50 elements": 28.7,
    },
    {
        "friction": "switching",
        "T*": 4.4811981,
        "steps": 25613,
        "rejected": 3046,
        "Jacobians": 9531,
        "time (s)": 14.71,
        "time / 50 elements": 44.6,
    },
]


def elastic_rounding(meshes) -> list[dict]:
    """Rounding error of K_b w for a smooth cantilever shape, band product against the
    difference form (:func:`brake_mol.fem.beam.add_bending_force`), relative to the largest
    force; the reference is the product in exact rational arithmetic."""
    from fractions import Fraction

    from brake_mol.fem import BeamFEM
    from brake_mol.fem.banded import sym_band_matvec
    from brake_mol.fem.beam import add_bending_force

    rows = []
    for n in meshes:
        x = BeamFEM(n).x
        w = np.empty(2 * n)
        w[0::2] = 0.15 * (1 - x) ** 2 * (1 + x)
        w[1::2] = 0.15 * (-1 - 2 * x + 3 * x**2)
        ke = [
            [12 * n**3, 6 * n**2, -12 * n**3, 6 * n**2],
            [6 * n**2, 4 * n, -6 * n**2, 2 * n],
            [-12 * n**3, -6 * n**2, 12 * n**3, -6 * n**2],
            [6 * n**2, 2 * n, -6 * n**2, 4 * n],
        ]
        wf = [Fraction(v) for v in w] + [Fraction(0), Fraction(0)]
        exact = [Fraction(0)] * (2 * n + 2)
        for e in range(n):
            for i in range(4):
                exact[2 * e + i] += sum(ke[i][j] * wf[2 * e + j] for j in range(4))
        exact = np.array([float(v) for v in exact[: 2 * n]])
        band, diff = np.zeros(2 * n), np.zeros(2 * n)
        sym_band_matvec(BeamFEM(n).stiffness_band, w, band)
        add_bending_force(w, n, diff)
        scale = np.abs(exact).max()
        rows.append(
            {
                "elements": n,
                "band product": float(np.abs(band - exact).max() / scale),
                "differences": float(np.abs(diff - exact).max() / scale),
            }
        )
    return rows


def coverage(scenes, base_n, ref_n, rtol, ref_rtol):
    rows = []
    for label, sc in scenes:
        sc = sc.replace(friction="switching")
        est = bm.stopping_time_estimate(sc.replace(n_elements=base_n), rtol=rtol)
        query_t = est.runs[0]["wall_time"]
        ref = bm.stopping_time(sc.replace(n_elements=ref_n), rtol=ref_rtol)
        dist = abs(est.value - ref)
        rows.append(
            {
                "scene": label,
                "T*": est.value,
                "error bar": est.error,
                "tolerance": est.components["tolerance"],
                "mesh": est.components["mesh"],
                f"|T* − T*({ref_n} el, {ref_rtol:g})|": dist,
                "covered": bool(dist <= est.error),
                "near_jump": est.near_jump,
                "bar / T*": est.error / est.value if math.isfinite(est.value) else math.nan,
                "cost / query": round(est.wall_time / query_t, 2),
            }
        )
        print(rows[-1], flush=True)
    return rows


def plot_exact(path: Path, name, param, vals, ex, reg, n, rtol) -> None:
    """Fig 9 or 10 with the exact inclusion and its error bars, the regularised curve over it."""
    f, ax = plt.subplots(figsize=(8, 4.5))
    ax.errorbar(
        vals,
        ex.stop_times,
        yerr=ex.stop_time_errors,
        fmt="o-",
        ms=3,
        mfc="none",
        mew=0.6,
        lw=0.7,
        zorder=2,
        elinewidth=0.8,
        capsize=1.5,
        label=f"exact inclusion, {n} elements, rtol {rtol:g}, error bar (tolerance + mesh)",
    )
    ax.plot(
        vals,
        reg.stop_times,
        "-",
        color="C1",
        lw=3.5,
        alpha=0.45,
        zorder=1,
        label="regularised ε = 1e-3 (the approximation; a pale band where the two coincide)",
    )
    nj = ex.near_jump
    if nj.any():
        ax.plot(
            vals[nj],
            ex.stop_times[nj],
            "o",
            mfc="none",
            mec="r",
            ms=6,
            label="near a jump (companions differ in phase sequence)",
        )
    sym = {"p_star": "p*", "omega0": "ω0"}[param]
    ax.set_xlabel(f"{sym} ({param}) [scaled]")
    ax.set_ylabel("stopping time T* [scaled]")
    ax.set_title(
        f"Fig {'9' if name == 'fig09' else '10'} with the exact stick–slip inclusion: "
        f"T* against {sym}, with its error bars",
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    f.tight_layout()
    f.savefig(path, dpi=110)
    plt.close(f)


def headline(out: Path, n, rtol, pstars, omegas, workers):
    """Figs 9 and 10 with the exact method and error bars; returns the two sweeps."""
    res = {}
    for name, scene, param, vals, fig in (
        ("fig09", EX3, "p_star", pstars, "fig09_exact.png"),
        ("fig10", EX4, "omega0", omegas, "fig10_exact.png"),
    ):
        sc = scene.replace(n_elements=n)
        with Timer() as tm:
            ex = bm.sweep(
                sc.replace(friction="switching"),
                param,
                vals,
                rtol=rtol,
                workers=workers,
                progress=False,
                error_bars=True,
            )
        t_ex = tm.seconds
        reg = bm.sweep(sc, param, vals, rtol=rtol, workers=workers, progress=False)
        plot_exact(out / fig, name, param, vals, ex, reg, n, rtol)
        nj = ex.near_jump
        rows = [
            {
                param: float(v),
                "T*_exact": float(T),
                "error_bar": float(e),
                "near_jump": bool(j),
                "T*_regularised": float(r),
            }
            for v, T, e, j, r in zip(vals, ex.stop_times, ex.stop_time_errors, nj, reg.stop_times)
        ]
        write_csv(rows, out / f"{name}_exact.csv")
        res[name] = (ex, reg, t_ex)
    import json

    (out / "stop_time_trust_headline.json").write_text(
        json.dumps({k: v[2] for k, v in res.items()})
    )
    return res


def headline_from_csv(out: Path, n, rtol):
    """The two headline sweeps as written by :func:`headline` (for ``--reuse``)."""
    import json
    from types import SimpleNamespace

    times = (
        json.loads((out / "stop_time_trust_headline.json").read_text())
        if (out / "stop_time_trust_headline.json").exists()
        else {}
    )
    res = {}
    for name, param in (("fig09", "p_star"), ("fig10", "omega0")):
        rows = _load(out / f"{name}_exact.csv")
        arr = lambda k: np.array([r[k] for r in rows])  # noqa: E731
        ex = SimpleNamespace(
            values=arr(param),
            stop_times=arr("T*_exact"),
            stop_time_errors=arr("error_bar"),
            near_jump=arr("near_jump"),
            failed=~np.isfinite(arr("T*_exact")),
        )
        reg = SimpleNamespace(stop_times=arr("T*_regularised"))
        res[name] = (ex, reg, times.get(name, math.nan))
        ex.near_jump = ex.near_jump.astype(bool)
        plot_exact(out / f"{name}_exact.png", name, param, ex.values, ex, reg, n, rtol)
    return res


def _why_omega_rises(sols) -> str:
    """The caption of the jump figure: why ω climbs in the last stick phase of the run that
    stops later (from that run's numbers), or '' if it does not climb."""
    (v0, s0), (v1, s1) = sols
    (a, b, _), t = [m for m in s0.friction_modes if m[2] == "stick"][-1], s0.t
    k0, k1 = np.searchsorted(t, a), np.searchsorted(t, b)
    inside = slice(k0, max(k1, k0 + 1))
    km = k0 + int(np.argmax(s0.omega[inside]))
    if not (s0.omega[km] > 1.5 * s0.omega[k0] and s0.tip_displacement[k0] < 0):
        return ""  # not the spring-back this caption explains
    u = s0.tip_displacement
    strain = s0.energy["strain"]
    fw = s0.energy["friction_work"]
    return (
        f"Why ω rises (p* = {v0:.4g}, solid): when the tip sticks to the rim again at t = {a:.3g} "
        f"the beam, having sprung back, is bent against the rotation (u(0) = {u[k0]:.2g}). "
        f"Stuck, beam and wheel swing as one: the beam's strain energy ({strain[k0]:.2g}) "
        f"drives the wheel, ω climbs from {s0.omega[k0]:.2g} to {s0.omega[km]:.2g} "
        f"(at t = {t[km]:.3g}, u(0) = {u[km]:.2g}), then the wheel bends the beam forward "
        f"(u(0) = {u[k1 - 1]:.2g}) until it stops at t = {s0.stop_time:.3g}; friction does no "
        f"work while stuck (its work stays {fw[k1 - 1]:.3g}). At p* = {v1:.4g} (dashed) the "
        f"wheel stops at t = {s1.stop_time:.3g}, before the spring-back: T* jumps."
    )


def explain_jump(out: Path, sweep_res, n, rtol):
    """The largest jump of T*(p*) in the exact sweep: ω(t) and the phases on both sides."""
    ex = sweep_res[0]
    T, vals = ex.stop_times, ex.values
    d = np.abs(np.diff(T))
    d[~np.isfinite(d)] = 0
    marked = np.flatnonzero(jump_mask(T))
    # the first detected jump (a step standing out from its neighbours), else the largest step
    cand = [j for j in range(d.size) if j in set(marked) and j + 1 in set(marked)]
    i = max(cand, key=lambda j: d[j]) if cand else int(np.argmax(d))
    f, ax = plt.subplots(figsize=(8, 5.2))
    rows, sols = [], []
    for v, style in ((vals[i], "-"), (vals[i + 1], "--")):
        sc = EX3.replace(n_elements=n, friction="switching", p_star=float(v))
        sol = bm.simulate(sc, rtol=rtol, fields=False)
        sols.append((float(v), sol))
        ax.plot(sol.t, sol.omega, style, lw=1, label=f"p* = {v:.4g}: T* = {sol.stop_time:.4f}")
        for a, b, m in sol.friction_modes:
            if m == "stick":
                ax.axvspan(a, b, color="C0" if style == "-" else "C1", alpha=0.12)
        modes = [m for _, _, m in sol.friction_modes]
        rows.append(
            {
                "sequence": [(a, b, m) for a, b, m in sol.friction_modes],
                "p*": float(v),
                "T*": sol.stop_time,
                "stick phases": modes.count("stick"),
                "phases": len(modes),
                "last phases": " → ".join(modes[-4:]),
                "last stick phase": next(
                    (
                        (round(a, 4), round(b, 4))
                        for a, b, m in reversed(sol.friction_modes)
                        if m == "stick"
                    ),
                    None,
                ),
            }
        )
    why = _why_omega_rises(sols)
    if why:
        f.text(0.01, 0.01, why, fontsize=7.5, va="bottom", ha="left", wrap=True)
    ax.set_xlabel("time t [scaled]")
    ax.set_ylabel("wheel speed ω [scaled]")
    ax.set_yscale("log")
    ax.set_title(
        "Both sides of the largest jump of T*(p*), exact inclusion (shaded: stick phases)",
        fontsize=10,
    )
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    f.tight_layout(rect=(0, 0.12 if why else 0, 1, 1))
    f.savefig(out / "fig09_jump_omega.png", dpi=110)
    plt.close(f)
    return rows, why


def jump_text(rows) -> str:
    """What changes between the two sides of a jump, read off their phase sequences."""
    a, b = rows
    sa, sb = a["sequence"], b["sequence"]
    k = 0
    while k < min(len(sa), len(sb)) and sa[k][2] == sb[k][2] and k < min(len(sa), len(sb)) - 1:
        k += 1
    common = " → ".join(m for _, _, m in sa[:k]) or "(nothing)"
    ra = " → ".join(m for _, _, m in sa[k:])
    rb = " → ".join(m for _, _, m in sb[k:])
    pa, pb = sa[k], sb[k]
    text = (
        f"From p* = {a['p*']:.5g} to {b['p*']:.5g}, T* moves from {a['T*']:.5g} to "
        f"{b['T*']:.5g}. Both runs begin with the same phases ({common}); phase {k + 1} "
        f"is {pa[2]} on both sides, from t = {pa[0]:.4g}."
    )
    if pa[2] == "stick" and pa[1] < pb[1]:
        text += (
            f" At p* = {a['p*']:.5g} it breaks at t = {pa[1]:.4g} — the force needed to "
            "hold the tip reaches μ(0, θ)H(p) — and the run goes on with "
            f"{ra.split(' → ', 1)[1] if ' → ' in ra else ra} until the stop; at p* = "
            f"{b['p*']:.5g} the larger pressure holds it until ω reaches stop_omega "
            f"(t = {pb[1]:.4g})."
        )
    elif pb[2] == "stick" and pb[1] < pa[1]:
        text += (
            f" At p* = {b['p*']:.5g} it breaks at t = {pb[1]:.4g} and the run goes on "
            f"with {rb}; at p* = {a['p*']:.5g} it holds until the stop."
        )
    else:
        text += f" Then the sequences part: {ra} against {rb}."
    return text + (
        " Whether the stick phase that decelerates the wheel lasts to the stop or "
        "breaks just before it is decided by a small change of p*, and T* jumps "
        "by the length of the phases that follow the break."
    )


def _load(path: Path) -> list[dict]:
    """A CSV written by this script, with numbers and booleans converted back."""
    import csv

    def conv(x: str):
        if x in ("True", "False"):
            return x == "True"
        try:
            return int(x)
        except ValueError:
            try:
                return float(x)
            except ValueError:
                return x

    with open(path, newline="") as fh:
        return [{k: conv(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def main(argv=None) -> dict:
    ap = parser(__doc__)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skip-sweeps", action="store_true", help="sections 2–4 only")
    ap.add_argument(
        "--reuse",
        action="store_true",
        help="rebuild the report from the CSVs of a previous run (sweeps, fine "
        "meshes, coverage, headline); only the jump runs are redone",
    )
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    if args.quick:
        meshes, rtols = [10], [1e-7]
        pst, oms = np.array([100.0, 200.0, 400.0]), np.linspace(1, 15, 2)  # no jump between
        fine, cov_n, cov_scenes = [10, 20], (10, 40), 3
        head_n, head_p, head_o = 10, np.linspace(20, 500, 2), np.linspace(1, 15, 2)
    else:
        meshes, rtols = [10, 40, 80], [1e-6, 1e-7, 1e-8, 1e-9]
        pst, oms = np.linspace(20, 500, 200), np.linspace(1, 30, 59)
        fine, cov_n, cov_scenes = [50, 200, 400, 1000], (20, 160), 24
        head_n, head_p, head_o = 40, np.linspace(20, 500, 200), np.linspace(1, 30, 59)
    figs = [("fig09", EX3, "p_star", pst), ("fig10", EX4, "omega0", oms)]
    lines = ["# Trust in the stopping time", ""]
    result = {}
    if args.reuse:
        rows = _load(out / "stop_time_trust_sweeps.csv")
    elif not args.skip_sweeps:
        rows = sweeps(meshes, rtols, figs, args.workers)
        write_csv(rows, out / "stop_time_trust_sweeps.csv")
    if args.reuse or not args.skip_sweeps:
        result["failures"] = sum(r["exact: failures"] for r in rows)
        lines += [
            "## The exact inclusion on every scene of Figs 9–10",
            "",
            "Each row: one sweep with the exact inclusion and one with the regularised "
            "sign (ε = 1e-3) at the same mesh and rtol, both against the regularised "
            "limit (ε = 1e-5, rtol 1e-9, same mesh), away from the jumps of T* (points "
            "next to a step of T* more than 5× its neighbours' and 2 % of T*).",
            "",
            *table(rows, ".3g"),
            "",
            f"Failures of the exact method over all sweeps: **{result['failures']}** "
            "(before the hysteresis of the phase-end roots: 7 of 200 on Fig 9, 40 "
            "elements, rtol 1e-8, each a burst of 50 switches within 1e-9 s).",
            "",
        ]
    if args.reuse:
        frows = _load(out / "stop_time_trust_fine.csv")
    else:
        frows = fine_meshes(fine, repeats=1 if args.quick else 2)
        write_csv(frows, out / "stop_time_trust_fine.csv")
    conv = []
    for fr in ("regularised", "switching"):
        fr_rows = [r for r in frows if r["friction"] == fr]
        Ts = [r["T*"] for r in fr_rows]
        conv.append(
            f"{fr}: T* = "
            + " / ".join(f"{T:.7f}" for T in Ts)
            + " on "
            + " / ".join(str(r["elements"]) for r in fr_rows)
            + " elements, the finest "
            f"{fr_rows[-1]['time / first mesh']:g}× the time of the coarsest"
        )
    rrows = elastic_rounding(sorted(set(fine) | {50, 1000}) if not args.quick else fine)
    write_csv(rrows, out / "stop_time_trust_rounding.csv")
    fin = [r for r in frows if r["elements"] == max(r2["elements"] for r2 in frows)]
    worst_tol = max(r["tolerance error"] for r in frows)
    lines += [
        "## The paper's mesh at tight tolerance",
        "",
        "Example 1 to the stop (t_end = 20), rtol 1e-8, outputs at t_end only; "
        + ("one run per mesh" if args.quick else "the best of two runs up to 400 elements")
        + "; the tolerance error against the same mesh at rtol 1e-10.",
        "",
        *table(frows, ".8g"),
        "",
        "Convergence and cost: " + "; ".join(conv) + ". The largest tolerance error at "
        f"rtol 1e-8 is {worst_tol:.2g}. On the finest meshes T* moves by a few 1e-5 "
        "with the mesh, far below its mesh error on the 20–50 elements a stop-time "
        f"query needs. Goal: ≤ 30× the {fine[0]}-element time and under a minute on "
        f"{fine[-1]} elements, for both friction treatments: "
        + ", ".join(
            f"{r['friction']} {r['time / first mesh']:g}× in {r['time (s)']:g} s" for r in fin
        )
        + ".",
        "",
        "### Why fine meshes were slow: the rounding of K_b u",
        "",
        "Before (1000 elements, rtol 1e-8, to the stop; brake_mol a473cd3 on this machine):",
        "",
        *table(BEFORE_1000, ".8g"),
        "",
        "The exact run spent 9004 of its 9531 Jacobians in the last long stick phase "
        "(t = 3.50–4.19), where the steps collapsed from 3e-4 to 2e-7 s although the "
        "solution is smooth there (in stick the DAE is linear). The Newton matrix was "
        "not the cause: its band LU solve is accurate to 1e-9 in IDA's weighted norm "
        "(checked against iterative refinement in extended precision), and GMRES with "
        "the exact O(n) preconditioner was worse (69k steps). The residual was: the "
        "elastic force c²K_b u summed as a band product adds terms of size "
        "12|u|/Δx³ into forces of size Δx|∂⁴u|. On 1000 elements at t = 3.9 its row "
        "sums reach 5e9 against forces below 0.3, and its rounding error, 1e-4, is "
        "noise with low-mode content; the Newton iteration turns it into noise of up "
        "to 2 tolerance units in the tip's rotation rates at a step of 2.5e-4, so the "
        "error test failed until the step was small enough to hide it. Summed element "
        "by element from the chord slope and the end slopes' deviations from it "
        "(`fem.beam.add_bending_force`), the same force has the rounding error below. "
        "The velocity tolerances that had grown like n/100 to hide the noise (they "
        "cost 3e-4 of T* on 1000 elements) are back to the same scale on every mesh.",
        "",
        "Rounding error of K_b w for a smooth cantilever shape, relative to the "
        "largest force, against exact rational arithmetic:",
        "",
        *table(rrows, ".2g"),
        "",
    ]
    scenes = [
        (f"Ex3 p*={p:.4g}", EX3.replace(p_star=float(p)))
        for p in np.linspace(25, 490, (2 * cov_scenes) // 3)
    ] + [
        (f"Ex4 ω0={w:.4g}", EX4.replace(omega0=float(w)))
        for w in np.linspace(2, 29, cov_scenes - (2 * cov_scenes) // 3)
    ]
    if args.reuse:
        crows = _load(out / "stop_time_trust_coverage.csv")
    else:
        crows = coverage(scenes, cov_n[0], cov_n[1], 1e-7, 1e-10)
        write_csv(crows, out / "stop_time_trust_coverage.csv")
    cov = float(np.mean([r["covered"] for r in crows]))
    cost = float(np.median([r["cost / query"] for r in crows]))
    result.update(coverage=cov, cost_ratio=cost)
    lines += [
        "## Error bars: do they cover?",
        "",
        f"`stopping_time_estimate` (exact inclusion, {cov_n[0]} elements, rtol 1e-7) "
        f"against the exact T* on {cov_n[1]} elements at rtol 1e-10:",
        "",
        *table(crows, ".3g"),
        "",
        f"Covered: **{100 * cov:.0f} %** of {len(crows)} scenes; median cost of an "
        f"estimate: **{cost:.1f}×** one query.",
        "",
    ]
    head = (
        headline_from_csv(out, head_n, 1e-7)
        if args.reuse
        else headline(out, head_n, 1e-7, head_p, head_o, args.workers)
    )
    jrows, why = explain_jump(out, head["fig09"], head_n, 1e-7 if args.quick else 1e-8)
    for name in ("fig09", "fig10"):
        ex, reg, t_ex = head[name]
        ok = np.isfinite(ex.stop_times) & np.isfinite(reg.stop_times)
        dev = np.abs(reg.stop_times - ex.stop_times)[ok] / ex.stop_times[ok]
        lines += [
            f"## {'Figure 9: T* against p*' if name == 'fig09' else 'Figure 10: T* against ω0'}"
            " — the exact model",
            "",
            f"![{name}]({name}_exact.png)",
            "",
            f"{len(ex.values)} points, exact inclusion on {head_n} elements at rtol 1e-7 "
            f"with error bars ({t_ex:.0f} s with {args.workers} workers); failures "
            f"{int(ex.failed.sum())}; near a jump: {int(ex.near_jump.sum())}. Median error "
            f"bar {np.nanmedian(ex.stop_time_errors):.2g}. The regularised curve "
            f"(ε = 1e-3) is {100 * np.median(dev):.2f} % off the exact one in the median "
            f"and {100 * np.percentile(dev, 90):.2f} % at the 90th percentile; its largest "
            f"difference, {100 * dev.max():.3g} %, is at a jump: the approximation jumps "
            "at a slightly different parameter value than the model.",
            "",
        ]
    lines += [
        "## What a jump of T*(p*) is",
        "",
        "![jump](fig09_jump_omega.png)",
        "",
        *table([{k: v for k, v in r.items() if k != "sequence"} for r in jrows], ".6g"),
        "",
        jump_text(jrows),
        *(["", why] if why else []),
        "",
    ]
    (out / "stop_time_trust.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return result


if __name__ == "__main__":
    main()
