"""Figures 3–8: Examples 1 and 2 over 3 s — IDA at tight tolerance with the paper's scheme
(Δt = 1e-3, both slip-sign conventions) overlaid, and a verdict on each of the paper's claims.

Writes ``fig03_05_example1.png``, ``fig06_08_example2.png``, ``fig03_08_examples.csv`` (the
numbers behind the verdicts) and ``fig03_08_examples.md``.

    python validation/fig03_08_examples.py [--quick]
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import brake_mol as bm
from brake_mol.plotting import plot_solution

try:
    from _common import SPREAD_FACTORS, parser, table, tolerance_error, write_csv
except ImportError:  # imported as validation._common
    from validation._common import SPREAD_FACTORS, parser, table, tolerance_error, write_csv


def runs(example: int, n: int, rtol: float):
    scene = bm.Scene.paper_example(example).replace(n_elements=n)
    ida = bm.simulate(scene, method="ida", rtol=rtol)
    kept = bm.simulate(scene, method="paper", dt=1e-3, slip_sign="kept")
    paper = bm.simulate(scene, method="paper", dt=1e-3, slip_sign="paper")
    return scene, ida, kept, paper


def summary_numbers(sol) -> dict:
    """The numbers of the side-by-side table for one run."""
    return {
        "omega(3)": float(sol.omega[-1]),
        "u_tip_max": float(sol.tip_displacement.max()),
        "u_tip_min": float(sol.tip_displacement.min()),
        "theta_tip_max": float(sol.tip_temperature.max()),
        "wear(3)": float(sol.wear[-1]),
        "slip_negative_fraction": float(np.mean(sol.slip < 0)),
        "energy_mismatch": sol.relative_energy_mismatch(),
    }


def _corr(a, b):
    a, b = a - a.mean(), b - b.mean()
    d = np.sqrt((a * a).sum() * (b * b).sum())
    return float((a * b).sum() / d) if d > 0 else 0.0


def _uniform(sol, n=3001):
    t = np.linspace(0, sol.t[-1], n)
    f = lambda y: np.interp(t, sol.t, y)
    return t, f


def claims_example1(scene, sol):
    t, f = _uniform(sol)
    u, om, xi, p, pf, th, s = (
        f(getattr(sol, k))
        for k in (
            "tip_displacement",
            "omega",
            "wear",
            "pressure",
            "frictional_power",
            "tip_temperature",
            "slip",
        )
    )
    stuck = np.abs(s) < 10 * scene.eps
    peaks = int(np.sum((u[1:-1] > u[:-2]) & (u[1:-1] >= u[2:]) & (u[1:-1] > 0.5 * u.max())))
    c = np.polyfit(t, om, 1)
    resid = om - np.polyval(c, t)
    r2 = 1 - resid.var() / om.var()
    dxi = np.gradient(xi, t)
    lag = max(range(0, 200), key=lambda k: _corr(pf[: len(pf) - k], th[k:]))
    third = len(u) // 3
    rows = [
        {
            "claim": "tip oscillates about a drifting deflection",
            "measure": f"{peaks} oscillations in 3 s; mean u(0,t) {u[:third].mean():.4f} (first s) → "
            f"{u[-third:].mean():.4f} (last s); tip stuck to the wheel {100 * stuck.mean():.0f} % of the time",
            "verdict": "reproduced (as a stick–slip sawtooth, not a free oscillation)"
            if peaks >= 3
            else "not reproduced",
        },
        {
            "claim": "ω falls almost linearly",
            "measure": f"linear fit R² = {r2:.5f}, largest deviation {np.abs(resid).max():.3f} "
            f"(ω0 = {scene.omega0:g})",
            "verdict": "reproduced" if r2 > 0.99 else "not reproduced",
        },
        {
            "claim": "wear grows fastest when the pressure is high",
            "measure": f"corr(ξ', p) = {_corr(dxi, p):.2f}, corr(ξ', |s|) = {_corr(dxi, np.abs(s)):.2f}",
            "verdict": "reproduced"
            if _corr(dxi, p) > 0.5
            else "not reproduced: ξ' = k_we p|s| follows the slip bursts, not the pressure",
        },
        {
            "claim": "P_f oscillates with the tip temperature",
            "measure": f"corr(P_f(t), θ(0, t + {t[lag]:.3f})) = {_corr(pf[: len(pf) - lag], th[lag:]):.2f}",
            "verdict": "reproduced"
            if _corr(pf[: len(pf) - lag], th[lag:]) > 0.5
            else "not reproduced",
        },
    ]
    return rows


def claims_example2(scene, sol):
    t, f = _uniform(sol)
    u, om, th = f(sol.tip_displacement), f(sol.omega), f(sol.tip_temperature)
    far = np.abs(u - u[-1]) > 0.02 * abs(u[-1])
    settle = float(t[np.flatnonzero(far)[-1] + 1]) if far.any() else 0.0
    i2 = np.searchsorted(t, 2.0)
    dth = abs(th[-1] - th[i2]) / max(abs(th[-1]), 1e-12)
    drop = (scene.omega0 - om[-1]) / scene.omega0
    early, late = u[(t > 0.25) & (t < 0.75)], u[t > 2.5]
    return [
        {
            "claim": "tip settles quickly to a steady position",
            "measure": f"mean u(0,t) {early.mean():.5f} → {late.mean():.5f}, but the first mode rings "
            f"down slowly: peak-to-peak {np.ptp(early):.5f} (t ≈ 0.5) → {np.ptp(late):.5f} "
            f"(t ≈ 3); within 2 % of u(0,3) only from t = {settle:.2f}",
            "verdict": "reproduced"
            if settle < 1.0
            else "not reproduced: the mean settles, the oscillation does not (velocity-weakening μ "
            "offsets part of the viscous damping)",
        },
        {
            "claim": "ω falls very slowly",
            "measure": f"ω(3) = {om[-1]:.4f}: {100 * drop:.2f} % of ω0 lost in 3 s",
            "verdict": "reproduced" if drop < 0.02 else "not reproduced",
        },
        {
            "claim": "tip temperature settles",
            "measure": f"θ(0,t) changes by {100 * dth:.1f} % over t ∈ [2, 3] (θ(0,3) = {th[-1]:.4f})",
            "verdict": "reproduced" if dth < 0.05 else "not reproduced",
        },
    ]


def main(argv=None) -> dict:
    ap = parser(__doc__)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    # 1000 elements: rtol 1e-6 (tighter tolerances get expensive on this mesh, see the
    # work-precision section); the tip fields are mesh-converged there
    n, rtol = (20, 1e-6) if args.quick else (1000, 1e-6)
    result = {}
    numbers, lines = [], ["# Figures 3–8: Examples 1 and 2", ""]
    for example, fig, claims in (
        (1, "fig03_05_example1.png", claims_example1),
        (2, "fig06_08_example2.png", claims_example2),
    ):
        scene, ida, kept, paper = runs(example, n, rtol)
        plot_solution(
            [ida, kept, paper],
            out / fig,
            labels=[
                f"ida rtol {rtol:g}, ε {scene.eps:g}",
                "paper Δt 1e-3, sgn kept",
                "paper Δt 1e-3, sgn ≡ +1",
            ],
            title=f"Example {example}: ω0 = {scene.omega0:g}, p* = {scene.p_star:g}, {n} elements",
        )
        rows = claims(scene, ida)
        for sol, name in ((ida, "ida"), (kept, "paper-kept"), (paper, "paper-sign+1")):
            numbers.append({"example": example, "method": name, **summary_numbers(sol)})
        # the IDA row's own error: the same run at rtol/10 and rtol/100 (the headline check
        # reruns the row and compares within 3 of these, validation/headline.py)
        n10, n100, *spread = (
            summary_numbers(bm.simulate(scene, method="ida", rtol=rtol * f))
            for f in (0.1, 0.01) + SPREAD_FACTORS
        )
        numbers.append(
            {
                "example": example,
                "method": "ida tolerance error",
                **{
                    k: tolerance_error(v, n10[k], n100[k], [s[k] for s in spread])
                    for k, v in numbers[-3].items()
                    if k not in ("example", "method")
                },
            }
        )
        lines += [
            f"## Example {example} ({n} elements)",
            "",
            f"![Example {example}]({fig})",
            "",
            *table(rows),
            "",
        ]
        result[example] = rows
    lines += [
        "## The three runs side by side",
        "",
        "`energy_mismatch`: SPEC §8 balance, max |mismatch| / energy the wheel gave up. "
        "With the paper's sign (+1) the friction keeps pushing the tip forward while the "
        "tip outruns the wheel, which creates energy; with the kept sign the explicit "
        "exact-sign friction chatters in stick phases. `ida tolerance error`: each IDA "
        "number's error, max(|v − v₁₀₀|, 10·|v₁₀ − v₁₀₀|, |v(f·rtol) − v₁₀₀| for f = "
        f"{', '.join(f'{f:g}' for f in SPREAD_FACTORS)}) from the same run at rtol/10, "
        "rtol/100 and those rtols on the same mesh (one run is one sample of a "
        "stick–slip run's error).",
        "",
        *table(numbers, ".5g"),
        "",
    ]
    write_csv(numbers, out / "fig03_08_examples.csv")
    (out / "fig03_08_examples.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return {"claims": result, "numbers": numbers}


if __name__ == "__main__":
    main()
