"""Benchmark: where IDA's time goes, and how it scales from 50 to 1000 elements.

For Example 1 (stopping time, rtol fixed) on 50 and 1000 elements: solver time, steps,
Jacobian evaluations and linear solves, and — in the same run — the time of the linear algebra
alone: as many band LU factorisations (LAPACK dgbtrf) and band solves (dgbtrs) of the same
size and bandwidths as IDA performed. Writes ``bench_ida_cost.md`` in ``--outdir`` (default:
``validation/out/``, untracked).

    python validation/bench_ida_cost.py [--quick] [--outdir DIR] [--rtol 1e-6]
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import scipy.linalg.lapack as lapack

import brake_mol as bm
from brake_mol.solvers.ida import IDASystem

try:
    from _common import parser
except ImportError:  # imported as validation._common
    from validation._common import parser


def linalg_alone(n_elements: int, n_factor: int, n_solve: int, repeats: int = 3) -> float:
    """Seconds for n_factor band LU factorisations and n_solve band solves of IDA's matrix."""
    system = IDASystem(bm.Scene.paper_example(1).replace(n_elements=n_elements), energy=False)
    kl, ku = system.layout.bandwidths
    y, yp = system.initial_state()
    A = system.jacobian_matrix(0.0, y, 1e3).toarray()
    N = A.shape[0]
    ab = np.zeros((2 * kl + ku + 1, N))
    for j in range(N):
        for i in range(max(0, j - ku), min(N, j + kl + 1)):
            ab[kl + ku + i - j, j] = A[i, j]
    b = np.random.default_rng(0).standard_normal(N)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n_factor):
            lu, piv, info = lapack.dgbtrf(ab, kl, ku)
        time.perf_counter()
        for _ in range(n_solve):
            lapack.dgbtrs(lu, kl, ku, b, piv)
        t2 = time.perf_counter()
        best = min(best, t2 - t0)
    return best


def main(argv=None) -> dict:
    ap = parser(__doc__)
    ap.add_argument("--rtol", type=float, default=1e-6)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    meshes = (10, 20) if args.quick else (50, 1000)
    repeats = 1 if args.quick else 3
    rows = []
    for n in meshes:
        scene = bm.Scene.paper_example(1).replace(n_elements=n, t_end=20.0)
        bm.simulate(scene.replace(t_end=0.01), method="ida")
        best, sol = np.inf, None
        for _ in range(repeats):
            s = bm.simulate(
                scene,
                method="ida",
                rtol=args.rtol,
                t_eval=[0.0, scene.t_end],
                fields=False,
                energy=False,
            )
            if s.stats["solver_time"] < best:
                best, sol = s.stats["solver_time"], s
        st = sol.stats
        lin = linalg_alone(n, st["jacobian_evals"], st["linear_solves"], repeats)
        rows.append(
            {
                "elements": n,
                "unknowns": st["unknowns"],
                "T*": sol.stop_time,
                "steps": st["steps"],
                "rejected": st["rejected_steps"],
                "jacobians": st["jacobian_evals"],
                "linear_solves": st["linear_solves"],
                "solver_s": best,
                "linalg_alone_s": lin,
                "us_per_step": best / st["steps"] * 1e6,
                "ratio_to_linalg": best / lin,
            }
        )
    L = [
        "# IDA: cost per step and scaling",
        "",
        f"Example 1, stopping time, rtol = {args.rtol:g}, band linear solver; minimum of "
        f"{repeats} runs. `linalg_alone_s`: the same number of LAPACK band LU factorisations "
        "and solves of IDA's matrix (same N, bandwidths), timed alone in the same run.",
        "",
        "| " + " | ".join(rows[0]) + " |",
        "|" + "---|" * len(rows[0]),
    ]
    for r in rows:
        L.append(
            "| "
            + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in r.values())
            + " |"
        )
    ratio = rows[-1]["solver_s"] / rows[0]["solver_s"]
    L += [
        "",
        f"Cost ratio {rows[-1]['elements']} / {rows[0]['elements']} elements: {ratio:.1f}× "
        f"(unknowns {rows[-1]['unknowns'] / rows[0]['unknowns']:.0f}×, steps "
        f"{rows[-1]['steps'] / rows[0]['steps']:.2f}×).",
    ]
    (out / "bench_ida_cost.md").write_text("\n".join(L) + "\n")
    print("\n".join(L))
    return {"rows": rows, "ratio": ratio}


if __name__ == "__main__":
    main()
