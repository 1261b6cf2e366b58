"""Outputs of Examples 1–4 for every method, kept so a refactoring can show they did not change.

For each example and method (the paper's scheme, IDA, CVODE, IDA with the exact stick–slip
inclusion) the stopping time T* (run to the stop; Example 2 on 50 elements) and ω, u(0),
θ(0), ξ at t = 3 s on the example's mesh (CVODE: at most 50 elements), and the
wheel temperatures of the lumped and field models (staggered and monolithic couplings).
``--write`` stores them in ``output_regression.json``, each with its own error (below); the
default compares a fresh run with the stored file and writes ``output_regression.md`` (before,
after, change, the stored error and the change in units of it) in ``--outdir`` (default:
``validation/out/``, untracked). The stored reference is always read from and written to this folder (``--quick``:
``output_regression_quick.json`` / ``.md``).

Every stored number carries the error it is known to (issue 21): stick–slip amplifies
rounding, so a number that moves with a library version, a CPU or a change in the order of a
sum is compared within that error, not bit for bit.

- adaptive methods (IDA, CVODE): the **tolerance error**, max(|v − v₁₀₀|, 10·|v₁₀ − v₁₀₀|,
  |v(f·rtol) − v₁₀₀| for nine f from 0.5 to 2), v₁₀ and v₁₀₀ the same case at rtol/10 and
  rtol/100 on the same mesh (``_common.tolerance_error``: one run is one sample of a
  stick–slip run's error; the second term keeps an accidental near-agreement at rtol from
  passing as a small error);
- the paper's fixed-step scheme: its **rounding sensitivity**, the largest change under a
  relative perturbation of 1e-13 of p* either way (a change at the level of rounding; the
  explicit exact sign can amplify it in stick phases).

A comparison passes when |v − v_ref| <= REFERENCE_MULTIPLE·error + 1e-12·|v_ref|.

    python validation/output_regression.py [--write] [--quick] [--outdir DIR] [--rtol-scale F]
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import brake_mol as bm

try:
    from _common import (
        HERE,
        SPREAD_FACTORS,
        configuration,
        configuration_line,
        parser,
        table,
        tolerance_error,
    )
except ImportError:  # imported as validation._common
    from validation._common import (
        HERE,
        SPREAD_FACTORS,
        configuration,
        configuration_line,
        parser,
        table,
        tolerance_error,
    )

#: example -> t_end long enough for the wheel to stop
STOP_T_END = {1: 20.0, 2: 600.0, 3: 600.0, 4: 600.0}
#: example -> mesh of the stop-time run where the example's own is too costly (Example 2
#: slips for 427 s: IDA on 1000 elements takes over 15 minutes)
STOP_MESH = {2: 50}
#: method -> mesh cap of the full run: CVODE's modal form on 1000 elements at the rtol/100 of
#: its error measurement (1e-9) does not finish in an hour (at rtol 1e-5 it took 45 s)
MESH_CAP = {"cvode": 50}
METHODS = (
    ("paper", {"dt": 1e-3}),
    ("ida", {"rtol": 1e-7}),
    ("cvode", {"rtol": 1e-7}),
    ("ida-switching", {"rtol": 1e-7}),
)


def _scene(example: int, method: str, quick: bool) -> bm.Scene:
    s = bm.Scene.paper_example(example)
    if quick:
        s = s.replace(n_elements=min(s.n_elements, 20))
    elif method in MESH_CAP:
        s = s.replace(n_elements=min(s.n_elements, MESH_CAP[method]))
    friction = "switching" if method == "ida-switching" else "regularised"
    return s.replace(friction=friction)


def _solver(method: str) -> str:
    return "ida" if method == "ida-switching" else method


#: A fresh value may differ from the stored one by this many of the stored errors.
REFERENCE_MULTIPLE = 3.0
#: Relative perturbation of p* that measures the fixed-step scheme's rounding sensitivity.
ROUNDING_PERTURBATION = 1e-13
FORMAT = 2


def case_rows(
    quick: bool = False,
    rtol_scale: float = 1.0,
    pstar_scale: float = 1.0,
    methods=None,
    verbose: bool = True,
    examples=None,
) -> dict[str, float]:
    """name -> value for every case; ``rtol_scale`` multiplies every adaptive run's rtol,
    ``pstar_scale`` every p*; ``methods``: only these (None: all, and the wheel cases);
    ``examples``: default (1, 3) with ``quick``, else 1–4."""
    out: dict[str, float] = {}
    examples = examples or ((1, 3) if quick else (1, 2, 3, 4))
    for ex in examples:
        for method, opts in METHODS:
            if methods is not None and method not in methods:
                continue
            opts = {k: (v * rtol_scale if k == "rtol" else v) for k, v in opts.items()}
            scene = _scene(ex, method, quick)
            scene = scene.replace(p_star=scene.p_star * pstar_scale)
            t0 = time.perf_counter()
            stop_scene = scene.replace(t_end=STOP_T_END[ex])
            if ex in STOP_MESH and not quick:
                stop_scene = stop_scene.replace(
                    n_elements=min(STOP_MESH[ex], stop_scene.n_elements)
                )
            ts = bm.stopping_time(stop_scene, _solver(method), **opts)
            sol = bm.simulate(scene.replace(t_end=3.0), _solver(method), fields=False, **opts)
            key = f"ex{ex}/{method}"
            out[f"{key}/T*"] = ts
            for name in ("omega", "tip_displacement", "tip_temperature", "wear"):
                out[f"{key}/{name}(3)"] = float(getattr(sol, name)[-1])
            if verbose:
                print(
                    f"{key}: T* = {ts:.10g}, omega(3) = {sol.omega[-1]:.10g} "
                    f"({time.perf_counter() - t0:.1f} s)",
                    flush=True,
                )
    if methods is not None and "wheel" not in methods:
        return out
    base = bm.Scene.paper_example(1).replace(
        n_elements=20 if quick else 50, t_end=3.0, friction="regularised"
    )
    base = base.replace(p_star=base.p_star * pstar_scale)
    lumped = bm.simulate(base.replace(wheel_model="lumped"), "ida", rtol=1e-7 * rtol_scale)
    out["ex1-50el/lumped/contact_temperature(3)"] = float(lumped.wheel.contact_temperature[-1])
    field = base.replace(wheel_model="field", t_end=1.0)  # monolithic: ~20 s at rtol 1e-4
    for coupling in () if quick else ("staggered", "monolithic"):
        sol = bm.simulate(field, "ida", rtol=1e-4 * rtol_scale, wheel_coupling=coupling)
        out[f"ex1-50el-1s/field-{coupling}/contact_temperature(1)"] = float(
            sol.wheel.contact_temperature[-1]
        )
        out[f"ex1-50el-1s/field-{coupling}/omega(1)"] = float(sol.omega[-1])
        if verbose:
            print(f"field {coupling}: {sol.wheel.contact_temperature[-1]:.10g}", flush=True)
    return out


def _adaptive(key: str) -> bool:
    return "/paper/" not in key


def _diff(a: float, b: float) -> float:
    if a == b:  # also inf == inf
        return 0.0
    return abs(a - b) if math.isfinite(a) and math.isfinite(b) else math.inf


def reference_errors(
    values: dict, quick: bool, examples=None, wheel: bool = True
) -> dict[str, float]:
    """The error of every value (see the module's docstring): runs at rtol/10 and rtol/100
    for the adaptive methods, p* perturbed by ±1e-13 for the fixed-step scheme."""
    adaptive = [m for m, _ in METHODS if m != "paper"] + (["wheel"] if wheel else [])
    kw = dict(verbose=False, examples=examples)
    r10 = case_rows(quick, rtol_scale=0.1, methods=adaptive, **kw)
    r100 = case_rows(quick, rtol_scale=0.01, methods=adaptive, **kw)
    spread = [case_rows(quick, rtol_scale=f, methods=adaptive, **kw) for f in SPREAD_FACTORS]
    p_up = case_rows(quick, pstar_scale=1 + ROUNDING_PERTURBATION, methods=["paper"], **kw)
    p_dn = case_rows(quick, pstar_scale=1 - ROUNDING_PERTURBATION, methods=["paper"], **kw)
    err = {}
    for key, v in values.items():
        if _adaptive(key):
            err[key] = tolerance_error(v, r10[key], r100[key], [r[key] for r in spread])
        else:
            err[key] = max(_diff(v, p_up[key]), _diff(v, p_dn[key]))
    return err


def load_reference(quick: bool) -> dict[str, dict]:
    """The stored reference: name -> {"value", "error"}, and its "made_with"."""
    path = HERE / ("output_regression_quick.json" if quick else "output_regression.json")
    data = json.loads(path.read_text())
    if data.get("format") != FORMAT:
        raise ValueError(
            f"{path.name}: format {data.get('format', 1)}, this script reads "
            f"{FORMAT}: rewrite it with --write"
        )
    return data


def within(value: float, ref: dict) -> bool:
    """|value − ref| <= REFERENCE_MULTIPLE·error + 1e-12·|ref| (equal infinities pass)."""
    v0, e = ref["value"], ref["error"]
    if value == v0:
        return True
    if not (math.isfinite(value) and math.isfinite(v0)):
        return False
    return abs(value - v0) <= REFERENCE_MULTIPLE * e + 1e-12 * abs(v0)


def main(argv=None) -> dict:
    ap = parser(__doc__)
    ap.add_argument(
        "--write", action="store_true", help="store the outputs and their errors as the reference"
    )
    ap.add_argument(
        "--rtol-scale",
        type=float,
        default=1.0,
        help="multiply every adaptive run's rtol (a deliberately perturbed run)",
    )
    args = ap.parse_args(argv)
    name = "output_regression_quick.json" if args.quick else "output_regression.json"
    path = HERE / name
    values = case_rows(args.quick, rtol_scale=args.rtol_scale)
    if args.write:
        errors = reference_errors(values, args.quick)
        data = {
            "format": FORMAT,
            "made_with": configuration(),
            "quick": args.quick,
            "multiple": REFERENCE_MULTIPLE,
            "cases": {k: {"value": v, "error": errors[k]} for k, v in values.items()},
        }
        path.write_text(json.dumps(data, indent=1))
        print(f"wrote {path}")
        return data
    before = load_reference(args.quick)
    rows, worst, bad = [], 0.0, []
    for key, now in values.items():
        ref = before["cases"].get(key)
        old, err = (ref["value"], ref["error"]) if ref else (math.nan, math.nan)
        d = _diff(now, old) if ref else math.nan
        units = d / err if err else (0.0 if d == 0 else math.inf)
        ok = bool(ref) and within(now, ref)
        if not ok:
            bad.append(key)
        worst = max(worst, units) if math.isfinite(units) else worst
        rows.append(
            {
                "output": key,
                "stored": old,
                "now": now,
                "change": d,
                "stored error": err,
                "change / error": units,
                "within": "yes" if ok else "NO",
            }
        )
    lines = [
        "# Outputs against the stored reference",
        "",
        f"Stored reference: `{name}`, {configuration_line(before['made_with'])}",
        "",
        f"This run: {configuration_line()}"
        + (f" Every adaptive rtol × {args.rtol_scale:g}." if args.rtol_scale != 1 else ""),
        "",
        f"A value passes within {REFERENCE_MULTIPLE:g} stored errors (+1e-12 "
        f"relative). Largest change: {worst:.3g} errors; "
        f"{len(bad)} of {len(rows)} outside" + (f": {', '.join(bad)}." if bad else "."),
        "",
    ]
    lines += table(rows, ".10g")
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    (out / name.replace(".json", ".md")).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return {"rows": rows, "outside": bad}


if __name__ == "__main__":
    main()
