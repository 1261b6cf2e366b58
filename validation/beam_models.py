"""Model no more than a scene needs (issue 38): the quasi-static beam against the full one.

The quasi-static beam drops the beam's inertia (its deflection follows the tip force through
the static compliance) and puts the beam's heat on a mesh graded to the tip; ``beam_model
= "auto"`` picks it when sliding is stable, the first period is far below the stop and the
step load's ring cannot make the tip stick (brake_mol/analysis/model_choice.py). Checked
here:

1. the models' agreement on T*, the peak tip temperature and the wear, with their wall
   times, on Example 2, the worked physical brake (validation/physical_brake.py) and a
   car-pad-like brake (a friction-composite pad, E = 2 GPa, 5 kN: the applied force flings
   the soft tip past the wheel's speed, and auto keeps the full model);
2. the quasi-static error against the scale separation: Example 2's family (J = 0.05) with
   c² from 25 to 1600, |ΔT*|/T* against the bound 2 δ/S (δ the static deflection, S the
   sliding distance), and the observed order in δ/S;
3. the closed forms: the rigid-beam T* in SI, and the semi-infinite rod's tip temperature
   under a constant flux at the default meshes, with the graded mesh's order;
4. what auto picks on Examples 1–4 and the real brakes, and why;
5. the cost: Example 2's T* with its error bar, and the undamped steel pin at its defaults.

Writes beam_models.md and beam_models.csv.

    python validation/beam_models.py [--quick] [--outdir DIR]
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

import brake_mol as bm
from brake_mol.analysis.model_choice import choose, quasi_static_error
from brake_mol.solvers import stop_time_run

try:
    from _common import parser, table, write_csv
    from physical_brake import BRAKE
except ImportError:  # imported as validation.beam_models
    from validation._common import parser, table, write_csv
    from validation.physical_brake import BRAKE

#: the steel pin of issue 37 (handbook steel), 200 N at 3 m/s, undamped
PIN = dict(
    youngs_modulus=210e9, density=7850.0, length=0.1, width=0.01, height=0.01,
    conductivity=50.0, heat_capacity=460.0, inertia=0.02, wheel_radius=0.15,
    wheel_thickness=0.02, wheel_density=7850.0, wheel_conductivity=50.0,
    wheel_heat_capacity=460.0, arm=0.03, force=200.0, omega0=100.0, lambda1=0.35,
)  # fmt: skip
#: a car-pad-like brake: a 60 mm friction-composite pad (E ~ 2 GPa, ρ ~ 2500 kg/m³,
#: κ ~ 1 W/(m K), loss factor ~ 0.05) on a cast-iron disc, 5 kN at 12 m/s
PAD = dict(
    youngs_modulus=2e9, density=2500.0, length=0.06, width=0.05, height=0.012,
    loss_factor=0.05, conductivity=1.0, heat_capacity=1000.0, inertia=1.0,
    wheel_radius=0.15, wheel_thickness=0.02, wheel_density=7200.0, wheel_conductivity=50.0,
    wheel_heat_capacity=500.0, arm=0.12, force=5000.0, omega0=100.0, lambda1=0.4,
)  # fmt: skip


def measure(scene, model: str, rtol: float) -> dict:
    """T*, the peak tip temperature and the wear of one model (SI for a physical scene),
    with the wall time of the stop-time query."""
    s = scene.replace(beam_model=model, friction="switching")
    t0 = time.perf_counter()
    q = stop_time_run(s, rtol=rtol, max_steps=20_000_000)
    wall = time.perf_counter() - t0
    T = q.stop_time
    run = bm.simulate(
        s.replace(t_end=T), rtol=rtol, fields=False, energy=False, max_steps=20_000_000
    )
    si = run.in_units()
    ts = scene.physical.scales().time if scene.physical is not None else 1.0
    return {
        "T*": T * ts,
        "peak tip temperature": float(np.max(si.tip_temperature)),
        "wear": float(si.wear[-1]),
        "wall [s]": wall,
        "steps": q.stats["steps"],
    }


def agreement(cases) -> list[dict]:
    rows = []
    for name, scene, rtol in cases:
        auto, _ = choose(scene, "stop-time")
        bound = quasi_static_error(scene)
        res = {m: measure(scene, m, rtol) for m in ("full", "modal", "quasi-static")}
        f = res["full"]
        for m, r in res.items():
            rows.append(
                {
                    "case": name,
                    "rtol": rtol,
                    "model": m + (" (auto)" if m == auto else ""),
                    **r,
                    "ΔT*/T* vs full": (r["T*"] - f["T*"]) / f["T*"],
                    "Δwear/wear": (r["wear"] - f["wear"]) / f["wear"]
                    if abs(f["wear"]) > 1e-15
                    else math.nan,  # wear off (k_A = 0): rounding only
                    "stated model error": bound if m == "quasi-static" else math.nan,
                }
            )
    return rows


def example1_headline(quick: bool) -> list[dict]:
    """Example 1's T* on the modal beam (k modes, a uniform heat mesh of n elements: its
    tip heats in bursts, so the heat mesh is what limits T*), against the full beam's
    1000 elements at rtol 1e-10."""
    ex1 = bm.Scene.paper_example(1)
    t0 = time.perf_counter()
    ref = stop_time_run(ex1.replace(beam_model="full"), rtol=1e-10).stop_time
    rows = [{"model": "full, 1000 elements", "rtol": 1e-10, "T*": ref, "ΔT*/T*": 0.0,
             "wall [s]": time.perf_counter() - t0}]  # fmt: skip
    for k, n in ((4, 40), (8, 80), (8, 160), (16, 320)) if not quick else ((4, 40),):
        t0 = time.perf_counter()
        T = stop_time_run(
            ex1.replace(beam_model="modal", beam_modes=k, heat_elements=n), rtol=1e-9
        ).stop_time
        rows.append({"model": f"modal, {k} modes, heat on {n}", "rtol": 1e-9, "T*": T,
                     "ΔT*/T*": (T - ref) / ref, "wall [s]": time.perf_counter() - t0})  # fmt: skip
    return rows


def separation(c2s, rtol: float) -> list[dict]:
    rows = []
    for c2 in c2s:
        scene = bm.Scene.paper_example(2).replace(J=0.05, c2=c2, n_elements=20)
        T = {
            m: stop_time_run(scene.replace(beam_model=m, friction="switching"), rtol=rtol).stop_time
            for m in ("full", "quasi-static")
        }
        rows.append(
            {
                "c²": c2,
                "periods per stop": T["full"] * math.sqrt(c2) * 1.8751**2 / (2 * math.pi),
                "auto picks": choose(scene, "stop-time")[0],
                "bound 2δ/S": quasi_static_error(scene),
                "|ΔT*|/T*": abs(T["quasi-static"] - T["full"]) / T["full"],
            }
        )
    ok = [r for r in rows if r["auto picks"] == "quasi-static"]
    for r in rows:
        r["order in δ/S"] = math.nan
    for a, b in zip(ok, ok[1:]):
        b["order in δ/S"] = math.log(a["|ΔT*|/T*"] / b["|ΔT*|/T*"]) / math.log(
            a["bound 2δ/S"] / b["bound 2δ/S"]
        )
    return rows


def closed_forms(quick: bool) -> list[dict]:
    pin = bm.Scene.from_physical(**PIN, loss_factor=1e-3, beam_model="quasi-static")
    ts = pin.physical.scales().time
    T = bm.stopping_time(pin, rtol=1e-8) * ts
    rigid = 0.02 * (100.0 - pin.stop_omega / ts) / (0.03 * 0.35 * 200.0)
    rows = [{"check": "rigid-beam T* in SI (quasi-static)", "value": T, "closed form": rigid,
             "relative error": (T - rigid) / rigid}]  # fmt: skip
    driven = bm.Scene.from_physical(**PIN)
    driven = driven.replace(omega_prescribed=driven.omega0)
    exact = 2 * 0.5 * 0.35 * 200 * 3 / 1e-4 * math.sqrt(0.5 / (math.pi * 7850 * 460 * 50))
    sc = driven.physical.scales()
    last = None
    for n in (10, 20, 40, 80) if not quick else (20, 40):
        sol = bm.simulate(
            driven.replace(heat_elements=n if n != 40 else 0),
            rtol=1e-9,
            fields=False,
            t_eval=np.linspace(0, 1 / sc.time, 201),
        )
        th = np.interp(0.5 / sc.time, sol.t, sol.tip_temperature) * sc.temperature
        err = (th - exact) / exact
        rows.append(
            {
                "check": f"pin tip temperature at 0.5 s, {n} graded heat elements"
                + (" (default)" if n == 40 else ""),
                "value": th,
                "closed form": exact,
                "relative error": err,
                "order": math.log2(last / abs(err)) if last else math.nan,
            }
        )
        last = abs(err)
    rows[0]["order"] = math.nan
    return rows


def decisions() -> list[dict]:
    b = {k: v for k, v in BRAKE.items() if k != "viscosity"} | {"loss_factor": 1e-3}
    cases = [(f"Example {k}", bm.Scene.paper_example(k)) for k in (1, 2, 3, 4)] + [
        ("steel pin, undamped", bm.Scene.from_physical(**PIN)),
        ("steel pin, loss factor 1e-3", bm.Scene.from_physical(**PIN, loss_factor=1e-3)),
        ("worked brake (physical_brake.py)", bm.Scene.from_physical(**b)),
        ("car pad", bm.Scene.from_physical(**PAD)),
    ]
    return [
        {"case": n, "stop-time model": m, "why": w}
        for n, s in cases
        for m, w in [choose(s, "stop-time")]
    ]


def costs(quick: bool) -> list[dict]:
    rows = []
    ex2 = bm.Scene.paper_example(2)
    for model in ("quasi-static",) if quick else ("quasi-static", "full"):
        t0 = time.perf_counter()
        est = bm.stopping_time_estimate(ex2.replace(beam_model=model))
        rows.append({"what": f"Example 2: T* with its error bar ({model}, defaults)",
                     "answer": str(est), "wall [s]": time.perf_counter() - t0})  # fmt: skip
    pin = bm.Scene.from_physical(**PIN)
    t0 = time.perf_counter()
    est = bm.stopping_time_estimate(pin)
    T, e = est.in_si(pin)
    rows.append({"what": "undamped steel pin at its defaults (auto)",
                 "answer": f"T* = {T:.6f} ± {e:.1g} s ({est.model})",
                 "wall [s]": time.perf_counter() - t0})  # fmt: skip
    return rows


def main(argv=None) -> dict:
    ap = parser(__doc__)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    q = args.quick
    t0 = time.perf_counter()
    b = {k: v for k, v in BRAKE.items() if k != "viscosity"} | {"loss_factor": 1e-3}
    ex2 = bm.Scene.paper_example(2)
    cases = (
        [("Example 2 (J = 0.05)", ex2.replace(n_elements=10, J=0.05), 1e-8)]
        if q
        else [
            ("Example 2", ex2.replace(n_elements=40), 1e-8),
            ("worked brake", bm.Scene.from_physical(**b, n_elements=100), 1e-7),
            ("car pad", bm.Scene.from_physical(**PAD, n_elements=200), 1e-8),
        ]
    )
    agree = agreement(cases)
    head = example1_headline(q) if not q else []
    sep = separation((100.0, 400.0) if q else (25.0, 100.0, 400.0, 1600.0, 6400.0), 1e-10)
    closed = closed_forms(q)
    auto = decisions()
    cost = costs(q)
    write_csv(agree, out / "beam_models.csv")
    lines = [
        "# Model no more than a scene needs: the quasi-static beam against the full one",
        "",
        f"`validation/beam_models.py{' --quick' if q else ''}`: the exact inclusion, "
        "rtol as in the table; the full model on the scene's mesh, the "
        "quasi-static one with its heat on 40 elements graded to the tip. SI for the "
        "physical scenes (s, K, m), scaled for Example 2.",
        "",
        "## The models' agreement",
        "",
        *table(agree, ".7g"),
        "",
        "The stated model error is the quasi-static bound 2 δ/S on T*, the wear and the "
        "temperatures (doubled where the ring may stick the tip late); the car pad's "
        "step-applied force flings its soft tip past the wheel (auto takes the modal beam "
        "there), and the quasi-static beam misses the stick–slip start.",
        "",
        "The modal beam keeps the tip and its lowest fixed-tip modes (Craig–Bampton; auto: "
        "twice the unstable ones, at least 4); its own error is measured by the estimate's "
        "companion with twice the modes.",
        "",
        "## Example 1 on the modal beam",
        "",
        *(table(head, ".9g") if head else ["(not in --quick)"]),
        "",
        "Example 1's tip heats in bursts at every stick–slip cycle: its T* is set by the heat "
        "mesh (second order), not by the beam's modes; the modal beam pays for its modes, "
        "not the full mesh's, but 1e-6 of the converged T* needs a heat mesh of hundreds of "
        "elements.",
        "",
        "## The quasi-static error against the scale separation",
        "",
        *table(sep, ".4g"),
        "",
        "A stiffer beam (c² up) has a smaller static deflection δ ∝ 1/c² against the same "
        "sliding distance: the error falls with δ/S (the order among the scenes auto gives "
        "the quasi-static beam). At c² = 25 steady sliding is unstable from the start (the "
        "threshold d c² β₁⁴/4 = 0.077 is below Example 2's c_neg = 0.147): the tip sticks and "
        "slips, the quasi-static beam is 5 % off, and auto keeps the full model.",
        "",
        "## Closed forms",
        "",
        *table(closed, ".6g"),
        "",
        "## What auto picks",
        "",
        *table(auto),
        "",
        "## What it costs",
        "",
        *table(cost, ".3g"),
        "",
        f"{time.perf_counter() - t0:.0f} s for the section.",
        "",
    ]
    (out / "beam_models.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    for r in agree:
        if r["model"].startswith("quasi-static") and "car pad" not in r["case"]:
            assert abs(r["ΔT*/T* vs full"]) <= r["stated model error"], r
    for r in sep:
        if r["auto picks"] == "quasi-static":
            assert r["|ΔT*|/T*"] <= r["bound 2δ/S"], r
    assert abs(closed[0]["relative error"]) < 1e-6
    assert all(abs(r["relative error"]) < 0.01 for r in closed[1:] if "(default)" in r["check"])
    return {"agreement": agree, "separation": sep, "closed": closed, "auto": auto, "cost": cost}


if __name__ == "__main__":
    main()
