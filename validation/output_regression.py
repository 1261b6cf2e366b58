"""Outputs of Examples 1–4 for every method, kept so a refactoring can show they did not change.

For each example and method (the paper's scheme, IDA, CVODE, IDA with the exact stick–slip
inclusion) the stopping time T* (run to the stop; Example 2 on 50 elements) and ω, u(0),
θ(0), ξ at t = 3 s on the example's mesh, and the
wheel temperatures of the lumped and field models (staggered and monolithic couplings).
``--write`` stores them in ``output_regression.json``; the default compares a fresh run with
the stored file and writes ``output_regression.md`` (before, after, relative change) in
``--outdir`` (default: this folder). The stored reference is always read from and written to
this folder (``--quick``: ``output_regression_quick.json`` / ``.md``).

    python validation/output_regression.py [--write] [--quick] [--outdir DIR]
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import brake_mol as bm

try:
    from _common import HERE, parser, table
except ImportError:  # imported as validation._common
    from validation._common import HERE, parser, table

#: example -> t_end long enough for the wheel to stop
STOP_T_END = {1: 20.0, 2: 600.0, 3: 600.0, 4: 600.0}
#: example -> mesh of the stop-time run where the example's own is too costly (Example 2
#: slips for 427 s: IDA on 1000 elements takes over 15 minutes)
STOP_MESH = {2: 50}
METHODS = (("paper", {"dt": 1e-3}), ("ida", {"rtol": 1e-7}), ("cvode", {"rtol": 1e-7}),
           ("ida-switching", {"rtol": 1e-7}))


def _scene(example: int, method: str, quick: bool) -> bm.Scene:
    s = bm.Scene.paper_example(example)
    if quick:
        s = s.replace(n_elements=min(s.n_elements, 20))
    friction = "switching" if method == "ida-switching" else "regularised"
    return s.replace(friction=friction)


def _solver(method: str) -> str:
    return "ida" if method == "ida-switching" else method


def case_rows(quick: bool = False) -> dict[str, float]:
    """name -> value for every case."""
    out: dict[str, float] = {}
    examples = (1, 3) if quick else (1, 2, 3, 4)
    for ex in examples:
        for method, opts in METHODS:
            scene = _scene(ex, method, quick)
            t0 = time.perf_counter()
            stop_scene = scene.replace(t_end=STOP_T_END[ex])
            if ex in STOP_MESH and not quick:
                stop_scene = stop_scene.replace(n_elements=STOP_MESH[ex])
            ts = bm.stopping_time(stop_scene, _solver(method), **opts)
            sol = bm.simulate(scene.replace(t_end=3.0), _solver(method), fields=False, **opts)
            key = f"ex{ex}/{method}"
            out[f"{key}/T*"] = ts
            for name in ("omega", "tip_displacement", "tip_temperature", "wear"):
                out[f"{key}/{name}(3)"] = float(getattr(sol, name)[-1])
            print(f"{key}: T* = {ts:.10g}, omega(3) = {sol.omega[-1]:.10g} "
                  f"({time.perf_counter() - t0:.1f} s)", flush=True)
    base = bm.Scene.paper_example(1).replace(n_elements=20 if quick else 50, t_end=3.0,
                                             friction="regularised")
    lumped = bm.simulate(base.replace(wheel_model="lumped"), "ida", rtol=1e-7)
    out["ex1-50el/lumped/contact_temperature(3)"] = float(lumped.wheel.contact_temperature[-1])
    field = base.replace(wheel_model="field", t_end=1.0)  # monolithic: ~20 s at rtol 1e-4
    for coupling in () if quick else ("staggered", "monolithic"):
        sol = bm.simulate(field, "ida", rtol=1e-4, wheel_coupling=coupling)
        out[f"ex1-50el-1s/field-{coupling}/contact_temperature(1)"] = \
            float(sol.wheel.contact_temperature[-1])
        out[f"ex1-50el-1s/field-{coupling}/omega(1)"] = float(sol.omega[-1])
        print(f"field {coupling}: {sol.wheel.contact_temperature[-1]:.10g}", flush=True)
    return out


def main(argv=None) -> None:
    ap = parser(__doc__)
    ap.add_argument("--write", action="store_true", help="store the outputs as the reference")
    args = ap.parse_args(argv)
    name = "output_regression_quick.json" if args.quick else "output_regression.json"
    path = HERE / name
    values = case_rows(args.quick)
    if args.write:
        path.write_text(json.dumps(values, indent=1))
        print(f"wrote {path}")
        return
    before = json.loads(path.read_text())
    rows, worst = [], 0.0
    for key, now in values.items():
        old = before.get(key, math.nan)
        rel = abs(now - old) / max(abs(old), 1e-300) if math.isfinite(old) and old != now else 0.0
        worst = max(worst, rel)
        rows.append({"output": key, "before": old, "after": now, "relative change": rel})
    lines = ["# Outputs before and after", "",
             f"Stored reference: `{name}`. Largest relative change: {worst:.2e}.", ""]
    lines += table(rows, ".10g")
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    (out / name.replace(".json", ".md")).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
