"""Benchmark: cost of the paper scheme (Example 1, 1000 elements, dt = 1e-3, 3000 steps).

Compares the time per step with the linear algebra a step cannot avoid — one banded solve
and one banded matrix–vector product of the beam's size (2n unknowns, half-bandwidth 3) —
measured in the same run. Writes ``bench_paper_step.md`` in ``--outdir`` (default: ``validation/out/``, untracked).

    python validation/bench_paper_step.py [--quick] [--outdir DIR]
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import scipy.linalg as sl

import brake_mol as bm
from brake_mol.fem import BeamFEM
from brake_mol.fem.banded import ldl_factor, ldl_solve, sym_band_matvec

try:
    from _common import parser
except ImportError:  # imported as validation._common
    from validation._common import parser


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None) -> dict:
    args = parser(__doc__).parse_args(argv)
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    n, repeats = (50, 3) if args.quick else (1000, 7)
    scene = bm.Scene.paper_example(1).replace(n_elements=n)
    bm.simulate(scene, method="paper", fields=False)  # compile / load the cache
    sols = []
    best_of(lambda: sols.append(bm.simulate(scene, method="paper", fields=False)), repeats)
    solver_times = [s.stats["solver_time"] for s in sols]
    steps = sols[-1].stats["steps"]

    beam = BeamFEM(n)
    k = 1e-3
    A = beam.mass_band + k * scene.d * scene.c2 * beam.stiffness_band
    L, D = ldl_factor(A)
    x = np.random.default_rng(0).standard_normal(beam.ndof)
    y = np.empty_like(x)
    w = np.empty_like(x)

    def linalg_steps():
        for _ in range(steps):
            w[:] = x
            ldl_solve(L, D, w)
            sym_band_matvec(beam.stiffness_band, w, y)

    linalg_steps()
    t_lin = best_of(linalg_steps, repeats)
    # the same with LAPACK (scipy cho_solve_banded) for reference: per-call overhead included
    cb = sl.cholesky_banded(A, lower=True)
    reps = 300

    def lapack_steps():
        for _ in range(reps):
            sl.cho_solve_banded((cb, True), x)

    t_lapack = best_of(lapack_steps, 3) / reps * steps
    per_step = min(solver_times) / steps
    res = {
        "elements": n,
        "steps": steps,
        "solver_time_min_s": min(solver_times),
        "solver_time_median_s": float(np.median(solver_times)),
        "per_step_us": per_step * 1e6,
        "linalg_per_step_us": t_lin / steps * 1e6,
        "ratio_step_to_linalg": per_step / (t_lin / steps),
        "lapack_solve_per_step_us": t_lapack / steps * 1e6,
    }
    lines = [
        "# Paper scheme: cost per step",
        "",
        f"Example 1, {n} elements, dt = 1e-3, {steps} steps; minimum of {repeats} runs.",
        "",
        "| quantity | value |",
        "|---|---|",
    ]
    lines += [
        f"| {k_} | {v:.4g} |" if isinstance(v, float) else f"| {k_} | {v} |"
        for k_, v in res.items()
    ]
    lines += [
        "",
        "`linalg_per_step_us`: one band LDLᵀ solve + one banded product of size 2n "
        "(numba, the kernels the scheme uses). `lapack_solve_per_step_us`: scipy "
        "`cho_solve_banded` alone, Python call overhead included.",
    ]
    (out / "bench_paper_step.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return res


if __name__ == "__main__":
    main()
