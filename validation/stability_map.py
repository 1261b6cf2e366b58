"""Where methods fail: the paper scheme's step limit, stick phases, explicit RK, ε → 0.

1. The paper scheme on Example 1 over a grid of mesh × Δt: stable or blew up (and when),
   against the modal prediction: the beam update of (4.1)/(4.7) applied to a mode λ of
   K_b φ = λ M_b φ has the amplification matrix [[1/(1+a), −kc²λ/(1+a)], [k/(1+a),
   1 − k²c²λ/(1+a)]] (a = k d c² λ) on (v, u); it is unstable when its spectral radius
   exceeds 1, i.e. for k² c² λ ≥ 4 + 2 k c² d λ — for every fine mesh once k > 2d.
2. Stick phases: the paper scheme under both sign conventions against IDA and the exact
   switching method, with the energy balance of each.
3. Explicit RK45 (scipy) on the stiff semi-discrete system.
4. IDA and CVODE as ε → 0: steps, time, T*, failures.

Writes ``stability_map.png``, ``stability_map.csv`` and ``stability_map.md``.

    python validation/stability_map.py [--quick]
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

import brake_mol as bm
from brake_mol.fem import BeamFEM

try:
    from _common import parser, table, write_csv
except ImportError:
    from validation._common import parser, table, write_csv

import matplotlib.pyplot as plt
import matplotlib.ticker as mticker


def spectral_radius(n: int, dt: float, c2: float, d: float) -> float:
    """max over the beam's modes of the paper scheme's amplification (friction-free)."""
    import scipy.linalg as sl

    beam = BeamFEM(n)
    lam = sl.eigh(beam.stiffness.toarray(), beam.mass.toarray(), eigvals_only=True)
    a = dt * d * c2 * lam
    b = dt * dt * c2 * lam
    tr = 1.0 / (1 + a) + 1.0 - b / (1 + a)
    det = 1.0 / (1 + a)
    disc = tr * tr - 4 * det + 0j
    r = np.maximum(np.abs((tr + np.sqrt(disc)) / 2), np.abs((tr - np.sqrt(disc)) / 2))
    return float(r.max())


def paper_grid(meshes, dts, t_end):
    rows = []
    for n in meshes:
        scene = bm.Scene.paper_example(1).replace(n_elements=n, t_end=t_end)
        for dt in dts:
            rho = spectral_radius(n, dt, scene.c2, scene.d)
            try:
                bm.simulate(scene, method="paper", dt=dt, fields=False, allow_unstable=True)
                outcome, t_fail = "stable", math.nan
            except bm.InstabilityError as exc:
                outcome, t_fail = "blew up", exc.t
            rows.append(
                {
                    "elements": n,
                    "dt": dt,
                    "predicted": "unstable" if rho > 1 + 1e-12 else "stable",
                    "spectral_radius": rho,
                    "observed": outcome,
                    "t_blow_up": t_fail,
                }
            )
    return rows


def stick_phases(n, quick):
    scene = bm.Scene.paper_example(1).replace(n_elements=n, t_end=20.0)
    ref = bm.simulate(scene.replace(friction="switching"), method="ida", rtol=1e-9, fields=False)
    rows = [
        {
            "method": "ida switching (exact inclusion)",
            "T*": ref.stop_time or math.inf,
            "energy_mismatch": ref.relative_energy_mismatch(),
            "sign_flips_per_s": math.nan,
        }
    ]
    reg = bm.simulate(scene, method="ida", rtol=1e-9, fields=False)
    rows.append(
        {
            "method": "ida ε = 1e-3",
            "T*": reg.stop_time or math.inf,
            "energy_mismatch": reg.relative_energy_mismatch(),
            "sign_flips_per_s": math.nan,
        }
    )
    for dt in (1e-3,) if quick else (1e-3, 5e-4, 2.5e-4, 1.25e-4):
        for conv in ("kept", "paper"):
            sol = bm.simulate(
                scene, method="paper", dt=dt, slip_sign=conv, fields=False, save_every=1
            )
            sg = np.sign(sol.slip)
            flips = np.sum(sg[1:] != sg[:-1]) / max(sol.t[-1], 1e-12)
            rows.append(
                {
                    "method": f"paper Δt = {dt:g}, sgn {conv}",
                    "T*": sol.stop_time if sol.stop_time is not None else math.inf,
                    "energy_mismatch": sol.relative_energy_mismatch(),
                    "sign_flips_per_s": float(flips),
                }
            )
    return rows


def explicit_rk(meshes, time_limit, horizon=1.0):
    """RK45 (scipy) on the CVODE right-hand side of Example 1 over ``horizon`` s: explicit
    steps are bounded by the stiffest beam mode, ≈ 3/(d c² λ_max), whatever the tolerance."""
    from scipy.integrate import solve_ivp

    from brake_mol.solvers.cvode import CVODESystem

    rows = []
    for n in meshes:
        scene = bm.Scene.paper_example(1).replace(n_elements=n, t_end=horizon)
        S = CVODESystem(scene, energy=False)
        t0 = time.perf_counter()
        calls = [0]

        class TimeOut(Exception):
            pass

        def f(t, y):
            calls[0] += 1
            if time.perf_counter() - t0 > time_limit:
                raise TimeOut(t)
            return S.rhs(t, y)

        try:
            sol = solve_ivp(f, (0, horizon), S.initial_state(), method="RK45", rtol=1e-6, atol=1e-9)
            outcome = f"finished, {sol.t.size - 1} steps"
        except TimeOut as exc:
            outcome = f"time-out after {time_limit:g} s at t = {float(exc.args[0]):.3g}"
        lam_max = float(S.lam_b.max())
        rows.append(
            {
                "elements": n,
                "stiffest eigenvalue d·c²·λ_max": scene.d * scene.c2 * lam_max,
                "RK45 stability step ≈ 3/(d c² λ_max)": 3.0 / (scene.d * scene.c2 * lam_max),
                f"outcome ({horizon:g} s of Example 1, rtol 1e-6)": outcome,
                "f calls": calls[0],
                "wall_s": time.perf_counter() - t0,
            }
        )
    return rows


def eps_limit(n, epss, max_steps=400_000):
    rows = []
    scene = bm.Scene.paper_example(1).replace(n_elements=n, t_end=20.0)
    for method in ("ida", "cvode"):
        for e in epss:
            t0 = time.perf_counter()
            try:
                sol = bm.simulate(
                    scene.replace(eps=e),
                    method=method,
                    rtol=1e-7,
                    t_eval=[0.0, 20.0],
                    fields=False,
                    energy=False,
                    max_steps=max_steps,
                )
                rows.append(
                    {
                        "method": method,
                        "eps": e,
                        "T*": sol.stop_time or math.inf,
                        "steps": sol.stats["steps"],
                        "wall_s": time.perf_counter() - t0,
                        "outcome": "converged",
                    }
                )
            except bm.SolverError as exc:
                rows.append(
                    {
                        "method": method,
                        "eps": e,
                        "T*": math.nan,
                        "steps": -1,
                        "wall_s": time.perf_counter() - t0,
                        "outcome": f"failed: {str(exc)[:90]}",
                    }
                )
    sw = bm.simulate(
        scene.replace(friction="switching"),
        method="ida",
        rtol=1e-7,
        t_eval=[0.0, 20.0],
        fields=False,
        energy=False,
    )
    rows.append(
        {
            "method": "ida switching",
            "eps": 0.0,
            "T*": sw.stop_time,
            "steps": sw.stats["steps"],
            "wall_s": sw.stats["wall_time"],
            "outcome": "exact inclusion",
        }
    )
    # ε → 0 should approach the inclusion; where it does not, the answer is wrong
    for r in rows[:-1]:
        if r["outcome"] == "converged" and math.isfinite(r["T*"]):
            off = abs(r["T*"] - sw.stop_time) / sw.stop_time
            if r["eps"] <= 1e-4 and off > 1e-3:
                r["outcome"] = f"wrong answer: {100 * off:.1f} % off the exact inclusion"
    return rows


def main(argv=None) -> dict:
    ap = parser(__doc__)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    q = args.quick
    meshes = (10, 50) if q else (10, 50, 200, 1000)
    dts = (1e-3, 2.5e-3) if q else (5e-4, 1e-3, 1.5e-3, 1.9e-3, 2.1e-3, 2.5e-3, 3e-3)
    grid = paper_grid(meshes, dts, 0.5 if q else 3.0)
    fig, ax = plt.subplots(figsize=(7, 4))
    for r in grid:
        ok = r["observed"] == "stable"
        ax.plot(
            r["dt"], r["elements"], "o" if ok else "x", color="tab:green" if ok else "tab:red", ms=8
        )
        if r["predicted"] != ("stable" if ok else "unstable"):
            ax.plot(r["dt"], r["elements"], "s", mfc="none", mec="k", ms=12)
    ax.axvline(2 * bm.Scene().d, ls="--", color="k", lw=0.8, label="Δt = 2d")
    ax.set_xscale("log")
    ax.set_yscale("log")
    # ticks at the Δt and meshes run, so no matplotlib version's minor log labels can crowd
    ax.set_xticks(dts, [f"{v:g}" for v in dts], rotation=90 if len(dts) > 4 else 0)
    ax.set_yticks(meshes, [str(m) for m in meshes])
    ax.xaxis.set_minor_formatter(mticker.NullFormatter())
    ax.yaxis.set_minor_formatter(mticker.NullFormatter())
    ax.set_xlabel("Δt")
    ax.set_ylabel("elements")
    ax.set_title("paper scheme, Example 1: o stable, x blew up (□: prediction missed)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "stability_map.png", dpi=110)
    plt.close(fig)
    agree = sum(1 for r in grid if (r["observed"] == "stable") == (r["predicted"] == "stable"))
    sticks = stick_phases(10 if q else 50, q)
    rk = explicit_rk((5,) if q else (10, 50), 20.0 if q else 30.0, 0.05 if q else 1.0)
    # --quick: CVODE's failure at ε = 1e-5 shows after 40 000 steps as after 400 000
    eps_rows = eps_limit(
        10 if q else 20,
        (1e-3, 1e-5) if q else (1e-3, 1e-4, 1e-5, 1e-6, 1e-7),
        max_steps=40_000 if q else 400_000,
    )
    write_csv(grid, out / "stability_map.csv")
    lines = [
        "# Where methods fail",
        "",
        "## The paper scheme's step-size limit",
        "",
        "![stability map](stability_map.png)",
        "",
        f"Modal prediction and observation agree in {agree} of {len(grid)} runs.",
        "",
        *table(grid, ".4g"),
        "",
        "## Stick phases (Example 1, stopping time)",
        "",
        "`sign_flips_per_s`: how often the sign of the slip changes per simulated second; "
        "the paper scheme's explicit exact-sign friction chatters in stick phases.",
        "",
        *table(sticks, ".6g"),
        "",
        "## Explicit Runge–Kutta on the stiff system",
        "",
        *table(rk, ".3g"),
        "",
        "## IDA and CVODE as ε → 0 (Example 1)",
        "",
        *table(eps_rows, ".6g"),
        "",
    ]
    (out / "stability_map.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return {"grid": grid, "agree": agree, "sticks": sticks, "rk": rk, "eps": eps_rows}


if __name__ == "__main__":
    main()
