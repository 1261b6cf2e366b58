"""Benchmark: exact stick–slip (switching) against regularised IDA, and T*(ε) → T*(switching).

Example 1 on 50 elements (t_end = 20 so the wheel stops): T*, wall time (minimum of repeated
runs), steps, switches and the time spent restarting IDA, at the same rtol; then the
regularised T* for ε = 1e-2 … 1e-5 against the switching T*. Writes ``bench_switching.md``
in ``--outdir`` (default: ``validation/out/``, untracked).

    python validation/bench_switching.py [--quick] [--outdir DIR]
"""

from __future__ import annotations

from pathlib import Path

import brake_mol as bm

try:
    from _common import parser
except ImportError:  # imported as validation._common
    from validation._common import parser


def best_run(scene, rtol, repeats):
    best = None
    for _ in range(repeats):
        s = bm.simulate(
            scene, method="ida", rtol=rtol, t_eval=[0.0, scene.t_end], fields=False, energy=False
        )
        if best is None or s.stats["solver_time"] < best.stats["solver_time"]:
            best = s
    return best


def main(argv=None) -> dict:
    args = parser(__doc__).parse_args(argv)
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    n, repeats = (10, 1) if args.quick else (50, 3)
    rtols = (1e-6,) if args.quick else (1e-6, 1e-8)
    epss = (1e-2, 1e-3) if args.quick else (1e-2, 1e-3, 1e-4, 1e-5)
    scene = bm.Scene.paper_example(1).replace(n_elements=n, t_end=20.0, friction="regularised")
    best_run(scene.replace(t_end=0.05, friction="switching"), 1e-6, 1)  # warm caches
    rows = []
    for rtol in rtols:
        reg = best_run(scene, rtol, repeats)
        sw = best_run(scene.replace(friction="switching"), rtol, repeats)
        rows.append(
            {
                "rtol": rtol,
                "T_regularised": reg.stop_time,
                "T_switching": sw.stop_time,
                "time_regularised_s": reg.stats["solver_time"],
                "time_switching_s": sw.stats["solver_time"],
                "ratio": sw.stats["solver_time"] / reg.stats["solver_time"],
                "steps_reg": reg.stats["steps"],
                "steps_sw": sw.stats["steps"],
                "switches": sw.stats["switches"],
                "stick_phases": sw.stats["stick_phases"],
                "restart_s": sw.stats["restart_time"],
            }
        )
    T_sw = best_run(
        scene.replace(friction="switching"), 1e-10 if not args.quick else 1e-8, 1
    ).stop_time
    eps_rows = []
    for e in epss:
        T = bm.stopping_time(scene.replace(eps=e), method="ida", rtol=1e-9)
        eps_rows.append({"eps": e, "T": T, "T - T_switching": T - T_sw})
    L = [
        "# Exact stick–slip against the regularised friction",
        "",
        f"Example 1, {n} elements; solver time is the minimum of {repeats} runs.",
        "",
        "| " + " | ".join(rows[0]) + " |",
        "|" + "---|" * len(rows[0]),
    ]
    L += [
        "| " + " | ".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in r.values()) + " |"
        for r in rows
    ]
    L += [
        "",
        f"T*(switching, rtol 1e-10) = {T_sw!r}",
        "",
        "| eps | T*(eps), rtol 1e-9 | T*(eps) − T*(switching) |",
        "|---|---|---|",
    ]
    L += [f"| {r['eps']:g} | {r['T']:.10g} | {r['T - T_switching']:.3e} |" for r in eps_rows]
    (out / "bench_switching.md").write_text("\n".join(L) + "\n")
    print("\n".join(L))
    return {"rows": rows, "eps": eps_rows, "T_switching": T_sw}


if __name__ == "__main__":
    main()
