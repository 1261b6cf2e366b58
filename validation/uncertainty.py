"""Uncertainty (issue 26): forecasts from a fit, propagation and Sobol indices, checked.

1. Sobol indices against a closed form: the rigid beam (c2 = 1e6, no heating, constant μ =
   λ1), where T* = J (ω0 − ω_stop) / (h λ1 p*), a product of independent factors whose
   indices follow from the factors' moments (computed by quadrature); the package's
   estimates must lie within twice their 95 % half-widths.
2. Coverage of forecasts: synthetic braking data (Example 1 over 1.5 s on 20 elements at
   rtol 1e-10, σ = 0.01) for ``--seeds`` noise seeds; λ1 and λ3 fitted on 10 elements; T*
   forecast at two operating points of Example 3 (10 elements): p* = 200 (smooth) and
   p* = 308 (next to the jump of T* at 309); the truth (the true parameters, same model) must
   be inside the 95 % interval in at least 90 % of the seeds, and the near-jump forecast
   flagged and sampled.
3. Linear and sampled forecasts on the smooth case (256 points) agree to the sampling error.
4. Cost: a 1000-point propagation of Example 3's T* (10 elements, exact inclusion) on 2
   local processes (goal ≤ 150 s), and Sobol indices of 4 inputs (N = 256) on a 2-worker
   Dask LocalCluster with the time projected to 32 workers.

Writes ``uncertainty.md``, ``uncertainty_sobol.png``, ``uncertainty_forecast.png`` and
``uncertainty_coverage.csv`` in ``--outdir``.

    python validation/uncertainty.py [--quick] [--outdir DIR] [--seeds 20] [--workers 2]
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy import stats
from scipy.integrate import quad

import brake_mol as bm

try:
    from _common import parser, table, write_csv
except ImportError:  # imported as validation._common
    from validation._common import parser, table, write_csv

TRUE = {"lambda1": 0.4, "lambda3": 1.0}
POINTS = {"smooth": 200.0, "near a jump": 308.0}
#: Points of a sampled forecast in the coverage study (predict's default)
N_FORECAST = 256


def rigid(**changes) -> bm.Scene:
    base = dict(c2=1e6, gamma=0.0, alpha=0.0, delta_w=0.0, n_elements=10, lambda2=0.0,
                lambda3=0.0, t_end=5.0)  # fmt: skip
    base.update(changes)
    return bm.Scene(**base)


def moments(a: float, b: float, power: float) -> tuple[float, float]:
    """E[X^p] and E[X^2p] for X uniform on [a, b] (quadrature, and the closed form)."""
    m = [quad(lambda x, q=q: x**q, a, b, epsabs=0, epsrel=1e-13)[0] / (b - a)
         for q in (power, 2 * power)]  # fmt: skip
    exact = [
        (b ** (q + 1) - a ** (q + 1)) / ((q + 1) * (b - a)) if q != -1 else np.log(b / a) / (b - a)
        for q in (power, 2 * power)
    ]
    assert np.allclose(m, exact, rtol=1e-12, atol=0)
    return m[0], m[1]


def product_indices(factors):
    m = np.array([f[0] for f in factors])
    q = np.array([f[1] for f in factors])
    V = np.prod(q) - np.prod(m) ** 2
    S1 = np.array([np.prod(np.delete(m, i) ** 2) * (q[i] - m[i] ** 2) for i in range(len(m))])
    ST = np.array([np.prod(np.delete(q, i)) * (q[i] - m[i] ** 2) for i in range(len(m))])
    return S1 / V, ST / V


def sobol_section(quick: bool, out: Path | None, engine: str = "local", workers: int = 1):
    ranges = {
        "lambda1": (0.3, 0.5),
        "p_star": (50.0, 150.0),
        "omega0": (5.0, 15.0),
        "J": (0.5, 1.5),
    }
    if quick:
        ranges.pop("J")
    N = 64 if quick else 256
    t0 = time.perf_counter()
    res = bm.sensitivity(rigid(), ranges, n=N, seed=1, engine=engine, workers=workers,
                         progress=False)  # fmt: skip
    wall = time.perf_counter() - t0
    s = rigid().stop_omega
    factors = {
        "lambda1": moments(0.3, 0.5, -1),
        "p_star": moments(50, 150, -1),
        "omega0": moments(5 - s, 15 - s, 1),
        "J": moments(0.5, 1.5, 1),
    }
    S1, ST = product_indices([factors[k] for k in ranges])
    d = res.indices["stop_time"]
    rows = []
    for j, name in enumerate(ranges):
        rows.append(
            {
                "input": f"{name} ~ U{ranges[name]}",
                "S1 exact": S1[j],
                "S1 estimate": d["S1"][j],
                "± (95 %)": d["S1_conf"][j],
                "ST exact": ST[j],
                "ST estimate": d["ST"][j],
                "±  (95 %)": d["ST_conf"][j],
                "within 2×": bool(
                    abs(d["S1"][j] - S1[j]) <= 2 * d["S1_conf"][j] + 0.01
                    and abs(d["ST"][j] - ST[j]) <= 2 * d["ST_conf"][j] + 0.01
                ),
            }
        )
    if out is not None:
        res.plot(out / "uncertainty_sobol.png")
    runs = len(res.runs.failures)
    cpu = float(np.sum(res.runs.wall_times))
    return rows, {"N": N, "runs": runs, "wall": wall, "cpu": cpu}


def _truth(p_star: float) -> float:
    sc = bm.Scene.paper_example(3).replace(n_elements=10, p_star=p_star, **TRUE)
    return bm.stopping_time(sc, rtol=1e-9)


def fit_seed(seed: int) -> dict:
    true = bm.Scene.paper_example(1).replace(t_end=1.5, n_elements=10, **TRUE)
    t = np.linspace(0.015, 1.5, 80)
    sol = bm.simulate(true.replace(n_elements=20, friction="switching"), rtol=1e-10, t_eval=t,
                      fields=False, energy=False)  # fmt: skip
    data = bm.Measurements.from_solution(sol, ["omega"], t=t, noise=0.01, seed=seed,
                                         sigma="noise")  # fmt: skip
    fit = bm.identify(true.replace(lambda1=0.3, lambda3=1.5), data,
                      fit={"lambda1": (0.05, 1.0), "lambda3": (0.05, 5.0)})  # fmt: skip
    from brake_mol.uncertainty.forecast import fit_distribution, mahalanobis2

    names, theta, C = fit_distribution(fit, "coverage")
    truth = np.array([[TRUE[k] for k in names]])
    out = {
        "seed": seed,
        "lambda1": fit.values["lambda1"],
        "lambda3": fit.values["lambda3"],
        "truth's (θ − θ̂)ᵀ C⁻¹ (θ − θ̂)": float(mahalanobis2(truth, theta, C)[0]),
    }
    for label, p in POINTS.items():
        f = fit.predict(bm.Scene.paper_example(3).replace(n_elements=10, p_star=p), n=N_FORECAST)
        r = f.row()
        T = _truth(p)
        q_lo, q_hi = r.get("quantile_95", r["95%"])  # sampled: the quantiles' own interval
        out.update(
            {
                f"{label}: how": r["how"],
                f"{label}: flagged": not r["linear_valid"],
                f"{label}: value": r["value"],
                f"{label}: 95% lo": r["95%"][0],
                f"{label}: 95% hi": r["95%"][1],
                f"{label}: truth": T,
                f"{label}: covered": bool(r["95%"][0] <= T <= r["95%"][1]),
                f"{label}: covered by the quantiles": bool(q_lo <= T <= q_hi),
            }
        )
    return out


def _misses_text(cov: list[dict]) -> str:
    """What the forecasts that missed have in common: is the truth outside the fit's own 95 %
    region of the parameters (then no interval built from the fit need hold it)?"""
    limit = float(stats.chi2.ppf(0.95, len(TRUE)))
    key = "truth's (θ − θ̂)ᵀ C⁻¹ (θ − θ̂)"
    parts = []
    for label in POINTS:
        miss = [r for r in cov if not r[f"{label}: covered"]]
        out = [r for r in miss if r[key] > limit]
        seeds = ", ".join(f"{r['seed']} ({r[key]:.3g})" for r in miss) or "none"
        parts.append(
            f"p* = {POINTS[label]:g}: missed by seeds {seeds}; {len(out)} of {len(miss)} with "
            f"the truth outside the fit's 95 % region (distance² > {limit:.3g})"
        )
    return "The misses (seed, the truth's distance² from the fit): " + "; ".join(parts) + "."


def coverage_section(seeds: int, workers: int):
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            return list(pool.map(fit_seed, range(seeds)))
    return [fit_seed(s) for s in range(seeds)]


def agreement_section(quick: bool, out: Path) -> list[dict]:
    true = bm.Scene.paper_example(1).replace(t_end=1.5, n_elements=10, **TRUE)
    t = np.linspace(0.015, 1.5, 80)
    sol = bm.simulate(true.replace(n_elements=20, friction="switching"), rtol=1e-10, t_eval=t,
                      fields=False, energy=False)  # fmt: skip
    data = bm.Measurements.from_solution(sol, ["omega"], t=t, noise=0.01, seed=0, sigma="noise")
    fit = bm.identify(true.replace(lambda1=0.3, lambda3=1.5), data,
                      fit={"lambda1": (0.05, 1.0), "lambda3": (0.05, 5.0)})  # fmt: skip
    n = 64 if quick else 256
    rows, fc = [], {}
    for label, p in POINTS.items():
        op = bm.Scene.paper_example(3).replace(n_elements=10, p_star=p)
        lin = fit.predict(op, how="linear")
        smp = fit.predict(op, how="sample", n=n)
        fc[label] = (lin, smp)
        a, b = lin.row(), smp.row()
        rows.append(
            {
                "operating point": f"p* = {p:g} ({label})",
                "linear T*": a["value"],
                "linear ± (params)": a["parameter_std"],
                "linear valid": a["linear_valid"],
                "sampled median": b["value"],
                "sampled std": b["parameter_std"],
                "sampling error of the median": 1.2533 * b["parameter_std"] / np.sqrt(n),
                "bimodal": b["bimodal"],
                "sampled 95 %": f"[{b['95%'][0]:.4g}, {b['95%'][1]:.4g}]",
                "why not linear": a["why"] or "—",
            }
        )
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for k, (label, (lin, smp)) in enumerate(fc.items()):
        v = smp.samples[(0, "stop_time")]
        ax[k].hist(v, bins=30, color="C0", alpha=0.7, label=f"sampled ({v.size} points)")
        lo, hi = lin.row()["95%"]
        ax[k].axvspan(lo, hi, color="C1", alpha=0.3, label="linear 95 % interval")
        for j, end in enumerate(smp.row()["95%"]):
            ax[k].axvline(end, color="C0", ls="--", lw=1.2,
                          label="sampled 95 % interval" if j == 0 else None)  # fmt: skip
        ax[k].axvline(_truth(POINTS[label]), color="k", lw=1, label="truth")
        ax[k].set_xlabel("forecast stopping time T* [scaled]")
        ax[k].set_ylabel("points")
        ax[k].set_title(f"p* = {POINTS[label]:g} ({label})", fontsize=9)
        ax[k].legend(fontsize=7)
    fig.suptitle("Forecasts of T* from a fit of λ1, λ3: linear against sampled", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(out / "uncertainty_forecast.png", dpi=110)
    plt.close(fig)
    return rows


def cost_section(quick: bool, workers: int) -> list[dict]:
    n = 64 if quick else 1000
    sc = bm.Scene.paper_example(3).replace(n_elements=10)
    inputs = {"p_star": stats.uniform(100, 300), "lambda1": stats.uniform(0.35, 0.1)}
    rows = []
    for w in sorted({1, workers}) if quick else (workers,):
        t0 = time.perf_counter()
        res = bm.propagate(sc, inputs, n=n, workers=w, sampling="lhs", progress=False)
        wall = time.perf_counter() - t0
        rows.append(
            {
                "run": f"{n}-point propagation (Latin hypercube) of Example 3's T* (10 "
                "elements, exact inclusion)",
                "engine": f"local, {w} process(es)",
                "wall s": wall,
                "cpu s (sum over points)": float(np.sum(res.wall_times)),
                "failed": int(res.failed.sum()),
                "goal": "≤ 150 s (1000 points, 2 workers)",
            }
        )
    return rows


def main(argv=None) -> dict:
    ap = parser(__doc__)
    ap.add_argument("--seeds", type=int, default=None, help="noise seeds (default 20; quick 3)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    seeds = args.seeds or (3 if args.quick else 20)
    L = ["# Uncertainty: forecasts, propagation and Sobol indices", ""]
    t0 = time.perf_counter()
    sob, sob_cost = sobol_section(args.quick, out)
    L += [
        "## Sobol indices against the closed form",
        "",
        "The rigid beam (c2 = 1e6, no heating, no pressure feedback, constant μ = λ1): "
        "T* = J (ω0 − ω_stop)/(h λ1 p*) exactly (the exact inclusion reproduces it to "
        "rounding). For a product of independent factors g_i(X_i) the indices are "
        "S1_i = Π_{j≠i} m_j² (q_i − m_i²)/V and ST_i = Π_{j≠i} q_j (q_i − m_i²)/V with "
        "m = E[g], q = E[g²], V = Π q − Π m²; the moments by quadrature (checked against "
        f"their closed forms to 1e-12). `bm.sensitivity`, N = {sob_cost['N']} "
        f"({sob_cost['runs']} runs, {sob_cost['wall']:.1f} s in one process):",
        "",
        *table(sob, ".3g"),
        "",
        f"**{sum(r['within 2×'] for r in sob)} of {len(sob)}** inputs have both estimates "
        "within twice their 95 % half-widths (+0.01) of the exact indices.",
        "",
        "![sobol](uncertainty_sobol.png)",
        "",
    ]
    cov = coverage_section(seeds, args.workers)
    write_csv(cov, out / "uncertainty_coverage.csv")
    crow = []
    for label in POINTS:
        crow.append(
            {
                "operating point": f"p* = {POINTS[label]:g} ({label})",
                "seeds": len(cov),
                "truth inside the 95 % interval": sum(r[f"{label}: covered"] for r in cov),
                "coverage": np.mean([r[f"{label}: covered"] for r in cov]),
                "by the samples' quantiles alone": sum(
                    r[f"{label}: covered by the quantiles"] for r in cov
                ),
                "linearisation flagged": sum(r[f"{label}: flagged"] for r in cov),
                "sampled": sum(r[f"{label}: how"] == "sample" for r in cov),
            }
        )
    L += [
        "## Coverage of forecasts",
        "",
        f"{seeds} noise seeds; per seed a fit of λ1, λ3 and the forecast of T* (default "
        f"`how='auto'`: linear, sampled with {N_FORECAST} points where the linear check fails) at two "
        "operating points; the truth is T* of the true parameters on the same model "
        "(rtol 1e-9):",
        "",
        *table(crow, ".3g"),
        "",
        "Where the linear check fails, the sampled interval holds the samples' equal-tailed "
        "quantiles and also the image of the parameters' region of the same probability "
        "(the samples with (θ − θ̂)ᵀ C⁻¹ (θ − θ̂) ≤ χ²₀.₉₅(2)). Next to the jump, T* is not "
        "monotone in θ: on the branch before the jump it rises to a sawtooth top, so the "
        "largest T* come from central parameters, which equal-tailed quantiles cut off. The "
        "column 'by the samples' quantiles alone' counts the seeds those would have covered. "
        + _misses_text(cov),
        "",
    ]
    agr = agreement_section(args.quick, out)
    L += [
        "## Linear and sampled forecasts",
        "",
        *table(agr, ".4g"),
        "",
        "![forecast](uncertainty_forecast.png)",
        "",
    ]
    cost = cost_section(args.quick, args.workers)
    L += ["## Cost", "", *table(cost, ".3g"), ""]
    dask_row = None
    if not args.quick:
        t1 = time.perf_counter()
        try:
            _, dc = sobol_section(False, None, engine="dask", workers=args.workers)
            dask_row = {
                "run": f"Sobol, 4 inputs, N = 256 ({dc['runs']} runs) on a {args.workers}-worker "
                "Dask LocalCluster",
                "wall s": time.perf_counter() - t1,
                "cpu s (sum over points)": dc["cpu"],
                "projected on 32 workers (s)": dc["cpu"] / 32 + 5.0,
            }
        except ImportError as exc:
            dask_row = {"run": "Sobol on Dask", "wall s": float("nan"), "note": str(exc)}
        L += [*table([dask_row], ".3g"), "",
              "The projection: the points' CPU time over 32 workers plus 5 s of cluster start "
              "and scheduling (the 2-worker run's overhead above its CPU/2).", ""]  # fmt: skip
    L += [f"Total {time.perf_counter() - t0:.0f} s. `validation/uncertainty.py"
          f"{' --quick' if args.quick else ''}`."]  # fmt: skip
    (out / "uncertainty.md").write_text("\n".join(L) + "\n")
    print("\n".join(L))
    return {"sobol": sob, "coverage": crow, "agreement": agr, "cost": cost, "dask": dask_row}


if __name__ == "__main__":
    main()
