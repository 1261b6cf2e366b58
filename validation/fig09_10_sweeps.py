"""Figures 9 and 10: the stopping time against p* (Example 3) and against ω0 (Example 4).

IDA (rtol 1e-7) on the paper's 10-element mesh and on a converged 40-element mesh, with an
error bar on every tenth point split into its tolerance (rtol 1e-7 vs 1e-9), mesh (40 vs 80
elements) and regularisation (ε = 1e-3 vs the exact switching method) parts; the paper's scheme
(Δt = 1e-3, 10 elements) overlaid. Jumps of T*(p*) are listed with the friction mode in which
the wheel stops (from the switching method) and checked on the finer mesh.

Writes ``fig09_stop_time_vs_pstar.png``, ``fig10_stop_time_vs_omega0.png``,
``fig09_10_sweeps.csv`` and ``fig09_10_sweeps.md``.

    python validation/fig09_10_sweeps.py [--quick] [--workers 2]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import brake_mol as bm

try:
    from _common import Timer, parser, table, write_csv
except ImportError:
    from validation._common import Timer, parser, table, write_csv

import matplotlib.pyplot as plt


def stop_mode(scene) -> tuple[str, int]:
    """(friction mode when ω reaches stop_omega, number of stick phases) by switching."""
    sol = bm.simulate(
        scene.replace(friction="switching"),
        method="ida",
        rtol=1e-9,
        t_eval=[0.0, scene.t_end],
        fields=False,
        energy=False,
    )
    return sol.friction_modes[-1][2], sol.stats["stick_phases"]


def error_bars(scene, param, values, rtol, fine=40):
    """Per value: T* on 10 elements, its tolerance part (against rtol 1e-9), its mesh part
    (``fine`` against 2 ``fine`` elements) and its ε part (the regularised sign against the
    exact inclusion on ``fine`` elements)."""
    rows = []
    for v in values:
        s = scene.replace(**{param: float(v)})
        T = bm.stopping_time(s, rtol=rtol)
        T_tol = bm.stopping_time(s, rtol=1e-9)
        Tf = bm.stopping_time(s.replace(n_elements=fine), rtol=1e-9)
        T2f = bm.stopping_time(s.replace(n_elements=2 * fine), rtol=1e-9)
        T_sw = bm.stopping_time(s.replace(n_elements=fine, friction="switching"), rtol=1e-9)
        rows.append(
            {
                param: float(v),
                "T*_10": T,
                "tolerance": abs(T - T_tol),
                f"T*_{fine}": Tf,
                f"mesh({fine} vs {2 * fine})": abs(Tf - T2f),
                "eps(1e-3 vs switching)": abs(Tf - T_sw),
                f"T*_switching_{fine}": T_sw,
            }
        )
    return rows


def jumps(values, T, factor=5.0):
    """Indices i where T[i+1] − T[i] stands out from the local steps of the curve.

    A jump: |ΔT_i| more than ``factor`` times the median |ΔT| of its six neighbours and more
    than 2 % of T — a discontinuity, not the steep but smooth part of the curve.
    """
    d = np.diff(T)
    out = []
    for i in range(d.size):
        if not np.isfinite(d[i]):
            continue
        nb = np.abs(np.concatenate([d[max(0, i - 3) : i], d[i + 1 : i + 4]]))
        nb = nb[np.isfinite(nb)]
        if nb.size and abs(d[i]) > factor * np.median(nb) and abs(d[i]) > 0.02 * abs(T[i]):
            out.append(i)
    return out


def main(argv=None) -> dict:
    ap = parser(__doc__)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    rtol = 1e-7
    if args.quick:
        pstars, omegas, fine, bars_every = np.linspace(50, 450, 4), np.linspace(2, 20, 3), 20, 4
    else:
        pstars, omegas, fine, bars_every = np.linspace(20, 500, 200), np.linspace(1, 30, 59), 40, 10
    # the regularised model explicitly ("auto", the default, is exact in stop-time queries);
    # the exact model's Figs 9-10 are in stop_time_trust.py
    ex3 = bm.Scene.paper_example(3).replace(friction="regularised")
    ex4 = bm.Scene.paper_example(4).replace(friction="regularised")
    lines = ["# Figures 9 and 10: stopping time against p* and ω0", ""]
    result = {}
    for name, scene, param, vals, fig in (
        ("fig09", ex3, "p_star", pstars, "fig09_stop_time_vs_pstar.png"),
        ("fig10", ex4, "omega0", omegas, "fig10_stop_time_vs_omega0.png"),
    ):
        with Timer() as tm:
            coarse = bm.sweep(scene, param, vals, rtol=rtol, workers=args.workers, progress=False)
        t_coarse = tm.seconds
        conv = bm.sweep(
            scene.replace(n_elements=fine),
            param,
            vals,
            rtol=rtol,
            workers=args.workers,
            progress=False,
        )
        paper = bm.sweep(scene, param, vals, method="paper", workers=args.workers, progress=False)
        bars = error_bars(scene, param, vals[::bars_every], rtol, fine)
        fig_, ax = plt.subplots(figsize=(8, 4.5))
        # the two meshes lie on each other away from the jumps: the finer as a thick pale band
        # underneath, the 10-element curve as a thin line with open markers on top
        ax.plot(
            vals, conv.stop_times, "-", color="C1", lw=3.5, alpha=0.45, zorder=1,
            label=f"ida, {fine} elements",
        )  # fmt: skip
        ax.plot(
            vals, coarse.stop_times, "o-", color="C0", ms=3, mfc="none", mew=0.6, lw=0.7, zorder=2,
            label=f"ida, 10 elements (rtol {rtol:g})",
        )  # fmt: skip
        pt = np.where(np.isfinite(paper.stop_times), paper.stop_times, np.nan)
        ax.plot(vals, pt, "x", ms=3, label="paper scheme Δt 1e-3, 10 elements")
        hung = ~np.isfinite(paper.stop_times)
        if hung.any():
            top = np.nanmax(np.concatenate([coarse.stop_times, conv.stop_times]))
            ax.plot(
                vals[hung],
                np.full(hung.sum(), 1.05 * top),
                "rv",
                ms=4,
                label=f"paper scheme: no stop by t_end = {scene.t_end:g}",
            )
        b = np.array(
            [
                [
                    r[param],
                    r["T*_10"],
                    r["tolerance"] + r[f"mesh({fine} vs {2 * fine})"] + r["eps(1e-3 vs switching)"],
                ]
                for r in bars
            ]
        )
        ax.errorbar(
            b[:, 0],
            b[:, 1],
            yerr=b[:, 2],
            fmt="none",
            ecolor="k",
            capsize=2,
            label="error bar: tolerance + mesh + ε",
        )
        sym = {"p_star": "p*", "omega0": "ω0"}[param]
        ax.set_xlabel(f"{sym} ({param}) [scaled]")
        ax.set_ylabel("stopping time T* [scaled]")
        ax.set_title(
            f"Fig {'9' if name == 'fig09' else '10'}: T* against {sym}, Example "
            f"{'3' if name == 'fig09' else '4'}, regularised sign (ε = {scene.eps:g})",
            fontsize=9,
        )
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
        fig_.tight_layout()
        fig_.savefig(out / fig, dpi=110)
        plt.close(fig_)
        rows = [
            {
                param: float(v),
                "T*_ida_10": float(a),
                f"T*_ida_{fine}": float(c),
                "T*_paper_10": float(p),
            }
            for v, a, c, p in zip(vals, coarse.stop_times, conv.stop_times, paper.stop_times)
        ]
        write_csv(rows, out / f"{name}_sweep.csv")
        J10, Jfine = jumps(vals, coarse.stop_times), jumps(vals, conv.stop_times)
        jump_rows = []
        for i in J10[:12]:
            m0, k0 = stop_mode(scene.replace(**{param: float(vals[i])}))
            m1, k1 = stop_mode(scene.replace(**{param: float(vals[i + 1])}))
            near = any(abs(j - i) <= 2 for j in Jfine)
            jump_rows.append(
                {
                    f"{param} from": float(vals[i]),
                    "to": float(vals[i + 1]),
                    "T* from": float(coarse.stop_times[i]),
                    "T* to": float(coarse.stop_times[i + 1]),
                    "stops in (from / to)": f"{m0} / {m1}",
                    "stick phases (from / to)": f"{k0} / {k1}",
                    f"jump near it on {fine} elements": "yes" if near else "no",
                }
            )
        rel = np.abs(paper.stop_times - coarse.stop_times) / coarse.stop_times
        wrong = int(np.sum(np.isfinite(paper.stop_times) & (rel > 0.1)))
        lines += [
            f"## {'T* against p* (Fig 9)' if name == 'fig09' else 'T* against ω0 (Fig 10)'}",
            "",
            f"![{name}]({fig})",
            "",
            f"{len(vals)} points; the 10-element IDA sweep took {t_coarse:.1f} s with "
            f"{args.workers} workers. Paper scheme on the same mesh: {int(hung.sum())} of "
            f"{len(vals)} points did not stop by t_end = {scene.t_end:g} and {wrong} more "
            "stop more than 10 % away from IDA (its exact-sign friction chatters while the "
            "tip sticks, and the wheel hangs).",
            "",
        ]
        result[name + "_paper_wrong"] = wrong + int(hung.sum())
        if name == "fig09":
            fin = np.isfinite(coarse.stop_times)
            dec = np.sum(np.diff(coarse.stop_times[fin]) > 0)
            lines += [
                f"T*(p*) is not monotone: it rises in {dec} of {fin.sum() - 1} steps of p* "
                '("larger p* does not always stop sooner"). Jumps (a step more than 5× '
                "its neighbours' and more than 2 % of T*):",
                "",
                *table(jump_rows),
                "",
                "A jump happens where one more stick–slip cycle fits (or no longer fits) "
                "before ω reaches stop_omega: T* is then a discontinuous function of p*.",
                "",
            ]
        else:
            fin = np.isfinite(coarse.stop_times)
            c = np.polyfit(vals[fin], coarse.stop_times[fin], 1)
            r2 = 1 - np.var(coarse.stop_times[fin] - np.polyval(c, vals[fin])) / np.var(
                coarse.stop_times[fin]
            )
            lines += [
                f"Linear fit T* ≈ {c[0]:.4f} ω0 {c[1]:+.4f}: R² = {r2:.4f} — "
                f"{'almost linear, as the paper says' if r2 > 0.98 else 'not linear'}. "
                f"Jumps: {len(J10)} on 10 elements, {len(Jfine)} on {fine}.",
                "",
            ]
            result["fig10_r2"] = r2
        lines += [
            "Error bars (every few points): |T*(rtol 1e-7) − T*(1e-9)| on 10 elements, "
            "|T*(40) − T*(80)|, and |T*(ε = 1e-3) − T*(switching)| on 40 elements:",
            "",
            *table(bars, ".5g"),
            "",
        ]
        write_csv(bars, out / f"{name}_error_bars.csv")
        result[name] = {
            "coarse": coarse,
            "fine": conv,
            "paper": paper,
            "bars": bars,
            "jumps": jump_rows,
            "time": t_coarse,
        }
    (out / "fig09_10_sweeps.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return result


if __name__ == "__main__":
    main()
