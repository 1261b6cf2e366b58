"""Cross-install reproducibility: the same cases in each configuration, judged by error bars.

Issue 21: every difference between configurations is judged against the case's own error bar.

Stick–slip amplifies rounding: which phase sequence a run takes, and which local minimum a
fit lands in, can change with a library version or a CPU. This study runs the same cases in
each configuration (CI's three: ``latest`` — the newest versions pyproject.toml allows,
``oldest`` — its lower bounds, ``generic`` — numba's portable code generation) and reports
every difference against the case's own error:

A. Examples 1–4 on every method (20 elements; T* and ω, u(0), θ(0), ξ at t = 3): each value
   against its tolerance error (IDA, CVODE: max(|v − v₁₀₀|, 10·|v₁₀ − v₁₀₀|) at rtol/10 and
   rtol/100 on the same mesh) or the paper scheme's rounding sensitivity (p* ± 1e-13), as in
   ``output_regression.py``, measured in the first configuration. Inside: |Δ| ≤ 3 errors.
B. Fig 9 (Example 3, T*(p*)) and Fig 10 (Example 4, T*(ω0)) with the exact inclusion on 40
   elements at rtol 1e-7, with error bars (``stopping_time_estimate``), including the points
   on both sides of the jump at p* ≈ 308. Inside: |ΔT*| ≤ the larger of the two error bars.
   A T* that moves by more than its tolerance component must be flagged ``near_jump`` (in
   either configuration).
C. Identification: the recovery cases (braking and pin-on-disc, three noise levels) and a
   coverage set (noise level 1, ``--seeds`` seeds). Recovered: |fit − true| ≤ 3 (noise +
   mesh) standard errors. A case recovered in one configuration and missed in another must
   be flagged (not identifiable) where it misses.

    python validation/reproducibility.py collect --out results/latest.json [--quick]
    python validation/reproducibility.py compare results/*.json [--outdir validation]
    python validation/reproducibility.py run --config latest=.ci/venv-latest/bin/python \\
        --config oldest=.ci/venv-oldest/bin/python \\
        --config generic=.ci/venv-latest/bin/python:NUMBA_CPU_NAME=generic [--quick]

``run`` collects in each configuration (a subprocess with its interpreter and environment,
a numba cache of its own), then compares; it writes ``reproducibility.md`` and
``reproducibility.json`` in ``--outdir`` (default: ``validation/out/``, untracked; ``--outdir validation`` to rewrite the committed study).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

try:
    from _common import HERE, configuration, configuration_line, table
except ImportError:  # imported as validation._common
    from validation._common import HERE, configuration, configuration_line, table

#: A value of section A is inside when it moved by at most this many of its errors.
MULTIPLE = 3.0
#: A fit recovers the truth within this many (noise + mesh) standard errors.
RECOVERY_Z = 3.0


# ---------------------------------------------------------------------- the cases
def _section_a(quick: bool) -> dict:
    import output_regression as reg

    examples = (1, 3) if quick else (1, 2, 3, 4)
    values = reg.case_rows(quick=True, examples=examples, verbose=False)
    errors = reg.reference_errors(values, quick=True, examples=examples)
    return {k: {"value": v, "error": errors[k]} for k, v in values.items()}


def _points(quick: bool) -> list[tuple[str, int, str, float]]:
    if quick:
        p9, o10 = [100.0, 307.0, 309.0], [5.0, 20.0]
    else:
        p9 = sorted(
            set(
                np.round(np.linspace(20, 500, 17), 6).tolist() + [305.0, 307.0, 308.0, 309.0, 311.0]
            )
        )
        o10 = np.round(np.linspace(1, 30, 12), 6).tolist()
    return [("fig9", 3, "p_star", float(v)) for v in p9] + [
        ("fig10", 4, "omega0", float(v)) for v in o10
    ]


def _estimate(args) -> dict:
    import brake_mol as bm

    fig, ex, field, v = args
    scene = bm.Scene.paper_example(ex).replace(n_elements=40, friction="switching", **{field: v})
    est = bm.stopping_time_estimate(scene, rtol=1e-7)
    return {
        "case": f"{fig}/{field}={v:g}",
        "T*": est.value,
        "error": est.error,
        "tolerance": est.components.get("tolerance", math.nan),
        "near_jump": bool(est.near_jump),
    }


def _section_b(quick: bool, workers: int) -> dict:
    pts = _points(quick)
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            rows = list(pool.map(_estimate, pts))
    else:
        rows = [_estimate(p) for p in pts]
    return {r["case"]: r for r in rows}


def _section_c(quick: bool, workers: int, seeds: int) -> dict:
    import identification as idn

    tasks = [(n, quick, lev, 0) for n in ("braking", "pin") for lev in range(3)]
    tasks += [(n, quick, 1, s) for n in ("braking", "pin") for s in range(1, seeds)]
    fits = idn.run_fits(tasks, workers)
    out = {}
    for f in fits:
        c = idn.case(f["case"], quick)
        for p in c["fit"]:
            true = getattr(c["true"], p)
            total = math.hypot(f[f"{p}_se"], f[f"{p}_mesh"])
            z = abs(f[p] - true) / total if total > 0 else math.inf
            out[f"{f['case']}/level {f['level']}/seed {f['seed']}/{p}"] = {
                "fitted": f[p],
                "true": true,
                "total_stderr": total,
                "z": z,
                "recovered": bool(z <= RECOVERY_Z),
                "flagged": not f[f"{p}_identifiable"],
            }
    return out


def collect(quick: bool, workers: int, seeds: int) -> dict:
    t0 = time.perf_counter()
    res = {"configuration": configuration(), "quick": quick}
    for name, fn in (
        ("A", lambda: _section_a(quick)),
        ("B", lambda: _section_b(quick, workers)),
        ("C", lambda: _section_c(quick, workers, seeds)),
    ):
        t = time.perf_counter()
        res[name] = fn()
        print(f"reproducibility: section {name} in {time.perf_counter() - t:.0f} s", flush=True)
    res["wall_s"] = time.perf_counter() - t0
    return res


# ---------------------------------------------------------------------- the comparison
def _d(a: float, b: float) -> float:
    if a == b:
        return 0.0
    return abs(a - b) if math.isfinite(a) and math.isfinite(b) else math.inf


def compare(results: list[dict]) -> dict:
    """Every configuration against the first (the reference: its errors are the bars)."""
    ref = results[0]
    name0 = ref["configuration"]["config"]
    a_rows, b_rows, c_rows = [], [], []
    verdict = {
        "A outside": 0,
        "B outside": 0,
        "B moved unflagged": 0,
        "C recovered in one, missed unflagged in another": 0,
        "C missed": 0,
        "C missed unflagged": 0,
    }
    for other in results[1:]:
        name = other["configuration"]["config"]
        for key, r in ref["A"].items():
            v = other["A"].get(key, {}).get("value", math.nan)
            d = _d(v, r["value"])
            units = d / r["error"] if r["error"] else (0.0 if d == 0 else math.inf)
            inside = (
                d <= MULTIPLE * r["error"] + 1e-12 * abs(r["value"]) if math.isfinite(d) else d == 0
            )
            verdict["A outside"] += not inside
            a_rows.append(
                {
                    "configuration": name,
                    "output": key,
                    name0: r["value"],
                    "value": v,
                    "Δ": d,
                    "error": r["error"],
                    "Δ / error": units,
                    "inside": "yes" if inside else "NO",
                }
            )
        for key, r in ref["B"].items():
            o = other["B"][key]
            d = _d(o["T*"], r["T*"])
            bar = max(r["error"], o["error"])
            inside = d <= bar if math.isfinite(d) else d == 0
            moved = d > max(r["tolerance"], o["tolerance"]) if math.isfinite(d) else d != 0
            flagged = r["near_jump"] or o["near_jump"]
            verdict["B outside"] += not inside
            verdict["B moved unflagged"] += bool(moved and not flagged)
            b_rows.append(
                {
                    "configuration": name,
                    "case": key,
                    f"T* {name0}": r["T*"],
                    "T*": o["T*"],
                    "ΔT*": d,
                    "error bar": bar,
                    "tolerance part": max(r["tolerance"], o["tolerance"]),
                    "inside": "yes" if inside else "NO",
                    "near_jump": "yes" if flagged else "no",
                    "moved > tolerance": "yes" if moved else "no",
                }
            )
    for key in ref["C"]:
        per = {res["configuration"]["config"]: res["C"][key] for res in results}
        rec = [c for c, r in per.items() if r["recovered"]]
        missed_unflagged = [c for c, r in per.items() if not r["recovered"] and not r["flagged"]]
        verdict["C missed"] += sum(not r["recovered"] for r in per.values())
        verdict["C missed unflagged"] += len(missed_unflagged)
        if rec and missed_unflagged:
            verdict["C recovered in one, missed unflagged in another"] += 1
        row = {"fit": key, "true": per[name0]["true"]}
        for c, r in per.items():
            row[f"{c}: fitted (z)"] = (
                f"{r['fitted']:.6g} ({r['z']:.2f})"
                + ("" if r["recovered"] else " MISSED")
                + (" flagged" if r["flagged"] else "")
            )
        c_rows.append(row)
    return {"A": a_rows, "B": b_rows, "C": c_rows, "verdict": verdict}


def report(results: list[dict], comp: dict, outdir: Path) -> str:
    v = comp["verdict"]
    n_a, n_b, n_c = len(comp["A"]), len(comp["B"]), len(comp["C"])
    name0 = results[0]["configuration"]["config"]
    lines = [
        "# Cross-install reproducibility",
        "",
        "The same cases in each configuration; every difference against the case's own "
        f"error bar, taken from the first configuration (`{name0}`). See the script's "
        "docstring for the cases and the error of each.",
        "",
        "## Configurations",
        "",
    ]
    for res in results:
        c = res["configuration"]
        lines.append(f"- **{c['config']}** ({res['wall_s']:.0f} s): {configuration_line(c)}")
    a_out, b_out = v["A outside"], v["B outside"]
    lines += [
        "",
        "## Verdict",
        "",
        f"- A (Examples 1–4, every method): {n_a - a_out} of {n_a} differences inside "
        f"{MULTIPLE:g} errors" + ("." if not a_out else f"; **{a_out} outside**."),
        f"- B (Figs 9–10, exact inclusion, 40 elements): {n_b - b_out} of {n_b} T* "
        "differences inside the error bar"
        + ("" if not b_out else f" (**{b_out} outside**)")
        + f"; {v['B moved unflagged']} T* moved by more than the tolerance error without "
        "a near_jump flag.",
        f"- C (identification, {n_c} fitted values): {v['C missed']} misses over all "
        f"configurations, {v['C missed unflagged']} of them unflagged; "
        f"{v['C recovered in one, missed unflagged in another']} recovered in one "
        "configuration and missed without a flag in another.",
        "",
        "Goal (issue 21): every difference inside its error bar, every T* that moves by "
        "more than its tolerance error flagged near_jump, no identification recovered "
        "in one configuration and missed in another without a flag.",
        "",
    ]
    worst_a = sorted(
        comp["A"], key=lambda r: -r["Δ / error"] if math.isfinite(r["Δ / error"]) else -1e300
    )
    lines += [
        "## A. Examples 1–4 on every method (20 elements)",
        "",
        "The 12 largest differences in units of the error (all rows: `reproducibility.json`).",
        "",
        *table(worst_a[:12], ".4g"),
        "",
    ]
    lines += [
        "## B. Fig 9 and Fig 10 at 40 elements with error bars",
        "",
        *table(comp["B"], ".6g"),
        "",
    ]
    lines += [
        "## C. Identification: recovery and coverage",
        "",
        f"Recovered: |fit − true| ≤ {RECOVERY_Z:g} (noise + mesh) standard errors; "
        "`flagged`: reported not identifiable.",
        "",
        *table(comp["C"]),
        "",
    ]
    text = "\n".join(lines) + "\n"
    outdir.mkdir(parents=True, exist_ok=True)
    (outdir / "reproducibility.md").write_text(text)
    (outdir / "reproducibility.json").write_text(
        json.dumps({"results": results, "comparison": comp}, indent=1, default=float)
    )
    return text


# ---------------------------------------------------------------------- driver
def _run_configs(
    configs: list[str], quick: bool, workers: int, seeds: int, outdir: Path
) -> list[dict]:
    results = []
    for spec in configs:
        name, _, rest = spec.partition("=")
        python, *envs = rest.split(":")
        env = dict(
            os.environ, BRAKE_MOL_CONFIG=name, NUMBA_CACHE_DIR=str(outdir / f".numba-cache-{name}")
        )
        for e in envs:
            k, _, val = e.partition("=")
            env[k] = val
        out = outdir / f"reproducibility_{name}.json"
        cmd = [
            python,
            str(Path(__file__).resolve()),
            "collect",
            "--out",
            str(out),
            "--workers",
            str(workers),
            "--seeds",
            str(seeds),
        ] + (["--quick"] if quick else [])
        print(f"reproducibility: collecting in {name}: {' '.join(cmd)}", flush=True)
        subprocess.run(cmd, env=env, check=True, cwd=str(HERE.parent))
        results.append(json.loads(out.read_text()))
    return results


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("collect", help="run the cases in this interpreter")
    c.add_argument("--out", required=True)
    r = sub.add_parser("run", help="collect in each --config, then compare")
    r.add_argument(
        "--config",
        action="append",
        required=True,
        help="NAME=PYTHON[:VAR=VALUE...] (the first is the reference)",
    )
    for p in (c, r):
        p.add_argument("--quick", action="store_true")
        p.add_argument("--workers", type=int, default=2)
        p.add_argument("--seeds", type=int, default=5)
    m = sub.add_parser("compare", help="compare collected files (the first is the reference)")
    m.add_argument("files", nargs="+")
    for p in (r, m):
        p.add_argument("--outdir", default=str(HERE / "out"))
    args = ap.parse_args(argv)
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    if args.cmd == "collect":
        res = collect(args.quick, args.workers, args.seeds)
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(res, indent=1, default=float))
        print(f"wrote {args.out}")
        return res
    outdir = Path(args.outdir)
    results = (
        _run_configs(args.config, args.quick, args.workers, args.seeds, outdir)
        if args.cmd == "run"
        else [json.loads(Path(f).read_text()) for f in args.files]
    )
    comp = compare(results)
    text = report(results, comp, outdir)
    print(text)
    return comp


if __name__ == "__main__":
    main()
