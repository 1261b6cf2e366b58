"""What a scene needs: the effect and the cost of each model ingredient.

For Example 1 (T*, ω(3), peak tip temperature) and Example 3 at p* = 300 (T*): mesh size,
flexible vs (nearly) rigid beam, thermal expansion, wear feedback, the friction smoothing ε
against the exact switching method. Each variant is compared with a reference (40 elements,
exact switching friction, rtol 1e-9) and timed, so a user can pick the cheapest model that
answers their question to a stated accuracy. The wheel temperature does not feed back in the
paper's model, so it changes none of these numbers and costs nothing when ``wheel_model``
is ``"none"``. Writes ``scene_needs.csv`` and ``scene_needs.md``.

    python validation/scene_needs.py [--quick]
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import brake_mol as bm

try:
    from _common import parser, table, write_csv
except ImportError:
    from validation._common import parser, table, write_csv


def measure(scene, rtol):
    t0 = time.perf_counter()
    T = bm.stopping_time(scene, rtol=rtol)
    t_T = time.perf_counter() - t0
    sol = bm.simulate(scene.replace(t_end=3.0), rtol=rtol, fields=False, energy=False)
    return T, float(sol.omega[-1]), float(sol.tip_temperature.max()), t_T


def main(argv=None) -> dict:
    ap = parser(__doc__)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    q = args.quick
    ref_n = 20 if q else 40
    rtol = 1e-7 if q else 1e-9
    cases = [
        ("Example 1", bm.Scene.paper_example(1).replace(t_end=20.0, friction="regularised")),
        (
            "Example 3, p* = 300",
            bm.Scene.paper_example(3).replace(p_star=300.0, t_end=20.0, friction="regularised"),
        ),
    ]
    variants = [
        ("reference: switching friction", {"friction": "switching"}),
        ("ε = 1e-2", {"eps": 1e-2}),
        ("ε = 1e-3 (default)", {"eps": 1e-3}),
        ("ε = 1e-4", {"eps": 1e-4}),
        ("10 elements", {"n_elements": 10, "friction": "switching"}),
        ("20 elements", {"n_elements": 20, "friction": "switching"}),
        ("80 elements", {"n_elements": 80, "friction": "switching"}),
        (
            "no thermal expansion (α = 0 in p)",
            {"thermal_expansion": False, "friction": "switching"},
        ),
        ("no wear feedback (δ_w = 0 in p)", {"wear_feedback": False, "friction": "switching"}),
        ("rigid beam (c² = 1e6)", {"c2": 1e6, "friction": "switching"}),
    ]
    if q:
        variants = variants[:2] + variants[4:5] + variants[7:8]
    rows = []
    for cname, base in cases:
        base = base.replace(n_elements=ref_n)
        ref = None
        for vname, ch in variants:
            T, w3, thmax, cost = measure(base.replace(**ch), rtol)
            if ref is None:
                ref = (T, w3, thmax)
            rows.append(
                {
                    "case": cname,
                    "variant": vname,
                    "T*": T,
                    "ΔT*/T*": (T - ref[0]) / ref[0] if math.isfinite(T) else math.inf,
                    "ω(3)": w3,
                    "Δω(3)/ω(3)": (w3 - ref[1]) / ref[1],
                    "max θ(0,t≤3)": thmax,
                    "cost of T* [s]": cost,
                }
            )
    write_csv(rows, out / "scene_needs.csv")
    lines = [
        "# What a scene needs",
        "",
        f"Reference: {ref_n} elements, exact switching friction, rtol {rtol:g}. Relative "
        "differences against it; cost is the wall time of one stopping-time run.",
        "",
        *table(rows, ".4g"),
        "",
        "Presets (`Scene.preset(name)`) built from these numbers:",
        "",
        *[f"* `{k}`: {v}" for k, v in bm.scene.PRESETS.items()],
        "",
    ]
    (out / "scene_needs.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return {"rows": rows}


if __name__ == "__main__":
    main()
