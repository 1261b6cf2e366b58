"""Is the new house slower? (issue 22) The 200-point Fig 9 sweep and the T* error bar.

* **Fig 9 sweep**: Example 3 on 10 elements, p* from 1 to 500 (200 points), default rtol, 2
  workers — the code of this checkout against the code of older commits, each from its own
  copy (``git archive``) with its own numba cache, in interleaved rounds (``--rounds``), each
  after a warm-up (the kernels compiled); the wall time of ``bm.sweep`` only.
* **T* with its error bar**: ``stopping_time_estimate`` of Example 1 (``--estimate-elements``
  elements, t_end = 20, rtol 1e-8) with ``workers=1`` and ``workers=2``, interleaved, the
  same numbers asserted.

Writes ``bench_house.md`` and ``bench_house.json``. Machines are noisy: the minimum and the
median of the rounds are quoted, and compared only within one run of this script.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SWEEP = """
import time, numpy as np, brake_mol as bm
scene = bm.Scene.paper_example(3).replace(n_elements=10)
values = np.linspace(1.0, 500.0, {n})
bm.sweep(scene, "p_star", values[:4], workers=2, progress=False)   # warm: kernels loaded
t0 = time.perf_counter()
res = bm.sweep(scene, "p_star", values, workers=2, progress=False)
wall = time.perf_counter() - t0
import math
print("RESULT", wall, sum(1 for e in res.failures if e), float(np.nansum(np.where(np.isfinite(res.stop_times), res.stop_times, 0))))
"""

ESTIMATE = """
import time, brake_mol as bm
scene = bm.Scene.paper_example(1).replace(n_elements={n}, t_end=20.0)
bm.stopping_time(scene.replace(t_end=0.01))   # warm
t0 = time.perf_counter()
est = bm.stopping_time_estimate(scene, rtol=1e-8, workers={w})
print("RESULT", time.perf_counter() - t0, repr(est.value), repr(est.error))
"""


def checkout(commit: str, into: Path) -> Path:
    """The tree of ``commit`` in ``into`` (its brake_mol importable from there)."""
    into.mkdir(parents=True, exist_ok=True)
    data = subprocess.run(
        ["git", "-C", str(ROOT), "archive", commit], check=True, capture_output=True
    ).stdout
    with tempfile.TemporaryFile() as fh:
        fh.write(data)
        fh.seek(0)
        with tarfile.open(fileobj=fh) as tar:
            tar.extractall(into, filter="data") if sys.version_info >= (3, 12) else tar.extractall(
                into
            )
    return into


def run(code: str, tree: Path, cache: Path) -> list[str]:
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tree, env=env, check=True, capture_output=True, text=True
    ).stdout
    line = next(ln for ln in out.splitlines() if ln.startswith("RESULT"))
    return line.split()[1:]


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--commits",
        default="6ca7381,8b50b7d",
        help="older commits to compare with this checkout (comma list)",
    )
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument("--estimate-elements", type=int, default=50)
    ap.add_argument("--outdir", default=str(Path(__file__).parent))
    ap.add_argument("--quick", action="store_true", help="1 round, 20 points, 10 elements")
    args = ap.parse_args(argv)
    if args.quick:
        args.rounds, args.points, args.estimate_elements = 1, 20, 10
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="bench_house_"))
    trees = {"this checkout": ROOT}
    for c in [c for c in args.commits.split(",") if c]:
        trees[c] = checkout(c, work / c)
    caches = {k: work / f"cache-{i}" for i, k in enumerate(trees)}
    sweep: dict[str, list[float]] = {k: [] for k in trees}
    check: dict[str, tuple] = {}
    for r in range(args.rounds):
        for name, tree in trees.items():
            wall, failed, total = run(SWEEP.format(n=args.points), tree, caches[name])
            sweep[name].append(float(wall))
            check[name] = (int(failed), float(total))
            print(f"round {r + 1}: {name:14s} sweep {float(wall):.2f} s", flush=True)
    est: dict[int, list[float]] = {1: [], 2: []}
    values = {}
    for r in range(args.rounds):
        for w in (1, 2):
            wall, value, error = run(
                ESTIMATE.format(n=args.estimate_elements, w=w), ROOT, caches["this checkout"]
            )
            est[w].append(float(wall))
            values[w] = (value, error)
            print(
                f"round {r + 1}: estimate workers={w} {float(wall):.2f} s  T* {value}", flush=True
            )
    assert values[1] == values[2], values
    res = {
        "sweep": sweep,
        "sweep_check": check,
        "estimate": est,
        "estimate_values": values,
        "points": args.points,
        "rounds": args.rounds,
        "estimate_elements": args.estimate_elements,
        "cpus": os.cpu_count(),
    }
    (out / "bench_house.json").write_text(json.dumps(res, indent=1))

    def f(xs):
        return f"{min(xs):.2f} / {statistics.median(xs):.2f}"

    L = [
        "# The house's cost (issue 22)",
        "",
        f"`python validation/bench_house.py` on {os.cpu_count()} CPUs, {args.rounds} "
        "interleaved rounds; wall time in s, min / median.",
        "",
        f"## Fig 9 sweep: Example 3, 10 elements, {args.points} values of p* in [1, 500], "
        "default rtol, 2 workers",
        "",
        "| code | wall (min / median) | failed points | Σ T* |",
        "|---|---|---|---|",
    ]
    for name in trees:
        L.append(f"| {name} | {f(sweep[name])} | {check[name][0]} | {check[name][1]:.10g} |")
    L += [
        "",
        f"## T* with its error bar: Example 1, {args.estimate_elements} elements, "
        "t_end 20, rtol 1e-8 (query, rtol/10, twice the elements, the exact inclusion)",
        "",
        "| workers | wall (min / median) | T* | error |",
        "|---|---|---|---|",
    ]
    for w in (1, 2):
        L.append(f"| {w} | {f(est[w])} | {values[w][0]} | {values[w][1]} |")
    ratio = statistics.median(est[1]) / statistics.median(est[2])
    L += [
        "",
        f"workers=2 is {ratio:.2f}x faster than workers=1 (median), to the same T* and "
        "error (asserted).",
    ]
    (out / "bench_house.md").write_text("\n".join(L) + "\n")
    print("\n".join(L))
    return res


if __name__ == "__main__":
    main()
