"""The regime map T*(p*, ω0) of Example 3 with the exact stick–slip inclusion, on a Dask
LocalCluster; the Dask engine's per-point overhead and its cost against the local engine.

1. Overhead: points that cost almost nothing (Example 3 from ω0 = 1 at p* = 400–500, 20 ms
   each), in this process and on a 1-worker
   LocalCluster (the cluster started before the clock): the difference per point.
2. Fig 9 (200 points, rtol 1e-7) on the local engine (2 processes) and on a 2-worker
   LocalCluster, timed in the same run; the numbers must agree bit for bit.
3. The map: p* × ω0 on a 100 × 30 grid (``--quick``: 4 × 3), 10 elements, rtol 1e-6, the
   exact inclusion (``friction="auto"`` with ida), on a 2-worker LocalCluster; the lines where
   the number of stick phases changes drawn on it; the per-point cost, and what N workers
   would take. The grid's points are appended to ``regime_map.csv`` as they finish (a rerun
   resumes it) and the result is written as ``regime_map.nc`` (xarray / NetCDF).

Writes ``regime_map.png``, ``regime_map.nc``, ``regime_map.csv`` and ``regime_map.md``.

    python validation/regime_map.py [--quick] [--outdir DIR] [--workers 2]
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

import brake_mol as bm

try:
    from _common import parser, table
except ImportError:
    from validation._common import parser, table

RTOL_MAP = 1e-6
RTOL_FIG9 = 1e-7


def overhead(client, n: int) -> dict:
    """Per-point cost of the Dask engine over an in-process sweep, for points that cost
    ~nothing (min of 3 repeats): Example 3 from omega0 = 1 at p* = 400-500 stops at
    T* = 0.91 in about 20 ms. (A sweep runs each point to its stop, whatever t_end says:
    until 2026-12 this measured p* = 20-500 from omega0 = 10, 0.2 s a point, and took the
    overhead as a small difference of two large times.)"""
    sc = bm.Scene.paper_example(3).replace(n_elements=10, omega0=1.0)
    values = np.linspace(400, 500, n)
    bm.sweep(sc, "p_star", values[:2], progress=False)  # kernels loaded here
    local, dask = [], []
    for _ in range(3):
        t0 = time.perf_counter()
        a = bm.sweep(sc, "p_star", values, progress=False)
        local.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        b = bm.sweep(sc, "p_star", values, engine="dask", scheduler=client, progress=False)
        dask.append(time.perf_counter() - t0)
        assert np.array_equal(a.stop_times, b.stop_times)
    return {
        "points": n,
        "in process s (min of 3)": min(local),
        "Dask, 1 worker s (min of 3)": min(dask),
        "overhead per point ms": 1e3 * (min(dask) - min(local)) / n,
    }


def fig9(client, workers: int, n: int, repeats: int = 2) -> dict:
    """Fig 9 on the local engine (a new pool per call, as always) and on the LocalCluster:
    its first sweep (cold: the spawned workers load brake_mol and the compiled kernels) and,
    with ``repeats`` 2, its second (warm, a cluster that has run before); the local engine
    as often, the fastest kept."""
    sc = bm.Scene.paper_example(3)
    values = np.linspace(20, 500, n)
    t_dask, t_local, results = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        b = bm.sweep(
            sc, "p_star", values, engine="dask", scheduler=client, progress=False, rtol=RTOL_FIG9
        )
        t_dask.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        a = bm.sweep(sc, "p_star", values, workers=workers, progress=False, rtol=RTOL_FIG9)
        t_local.append(time.perf_counter() - t0)
        results += [a.stop_times, b.stop_times]
    same = all(np.array_equal(results[0], r, equal_nan=True) for r in results[1:])
    local = min(t_local)
    return {
        "points": n,
        "workers": workers,
        f"local engine s (min of {repeats})": local,
        "Dask, cold cluster s": t_dask[0],
        "Dask, warm cluster s": t_dask[-1] if repeats > 1 else math.nan,
        "Dask / local, cold": t_dask[0] / local,
        "Dask / local, warm": t_dask[-1] / local if repeats > 1 else math.nan,
        "same numbers": "yes" if same else "NO",
        "failed": int(a.failed.sum()),
    }


def regime_map(client, quick: bool, out: Path):
    sc = bm.Scene.paper_example(3).replace(n_elements=10)
    grid = {
        # --quick (the test suite): 4 x 3 points off the long corner (p* 20 from ω0 30)
        "p_star": np.linspace(100, 500, 4) if quick else np.linspace(20, 500, 100),
        "omega0": np.linspace(1, 15, 3) if quick else np.linspace(1, 30, 30),
    }
    t0 = time.perf_counter()
    res = bm.sweep(
        sc,
        grid,
        engine="dask",
        scheduler=client,
        rtol=RTOL_MAP,
        out=out / "regime_map.csv",
        progress=True,
    )
    wall = time.perf_counter() - t0
    timing = out / "regime_map_timing.json"
    import json

    if res.meta["computed"] == res.stop_times.size:  # computed here in one go: keep its time
        timing.write_text(json.dumps({"wall_time": wall, "points": res.stop_times.size}))
    elif timing.exists():  # resumed: the time of the run that computed the map
        wall = json.loads(timing.read_text())["wall_time"]
    res.to_netcdf(out / "regime_map.nc")
    from brake_mol.plotting import plot_sweep_map

    plot_sweep_map(res, out / "regime_map.png")
    return res, wall


def main(argv=None) -> dict:
    ap = parser(__doc__)
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster workers")
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    quick = args.quick
    import logging

    import distributed

    t_start = time.perf_counter()
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, dashboard_address=None, silence_logs=logging.ERROR
        ) as c1,
        distributed.Client(c1) as cl1,
    ):
        oh = overhead(cl1, 10 if quick else 200)
    with (
        distributed.LocalCluster(
            n_workers=args.workers,
            threads_per_worker=1,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        f9 = fig9(client, args.workers, 4 if quick else 200, 1 if quick else 2)
        res, wall = regime_map(client, quick, out)
    K = res.stick_phases
    T = res.stop_times
    w = res.wall_times[np.isfinite(res.wall_times)]
    computed = res.meta["computed"]
    n_pts = T.size
    changes = int(np.sum(np.diff(K, axis=0) != 0) + np.sum(np.diff(K, axis=1) != 0))

    cpu = float(w.sum())
    # the one-stick-phase regime: its T* spread and its boundary omega0(p*)
    one = K == 1
    (na, a), (nb, b) = res.axes.items()
    edge = np.array([(a[i], b[one[i]].max()) for i in range(len(a)) if one[i].any()])
    slope, icpt = np.polyfit(edge[:, 0], edge[:, 1], 1) if len(edge) > 1 else (np.nan, np.nan)
    proj = [
        {
            "workers": n,
            "estimated wall s": cpu / n + n_pts * oh["overhead per point ms"] / 1e3 / n,
            "from": "sum of the points' wall times / N + overhead",
        }
        for n in (1, 2, 8, 32, 128)
    ]
    L = [
        "# The regime map T*(p*, ω0) on a Dask cluster",
        "",
        f"`validation/regime_map.py{' --quick' if quick else ''}`: Example 3 on 10 elements, "
        f"the exact stick–slip inclusion (ida, rtol {RTOL_MAP:g}), T* over p* × ω0 on a "
        f"{len(a)} × {len(b)} grid, computed with `bm.sweep(scene, {{'p_star': …, "
        f"'omega0': …}}, engine='dask')` on a LocalCluster of {args.workers} single-threaded "
        "worker processes (this machine has 2 cores).",
        "",
        "## 1. The Dask engine's overhead per point",
        "",
        "Points that cost almost nothing (Example 3 from ω0 = 1 at p* = 400–500: T* = 0.91 "
        "in about 20 ms each), in this process and on a LocalCluster of one worker "
        "(started before the clock); min of 3 repeats each.",
        "",
        *table([oh], ".4g"),
        "",
        f"Overhead per point: **{oh['overhead per point ms']:.2f} ms** (goal ≤ 10 ms): the "
        "tasks' round trips through the scheduler, shared by the points of a task (up to "
        "8, about 16 tasks per worker: `brake_mol.parallel.engines.chunk_size`; one point per task "
        "measured 7.8 – 8.7 ms); the scene travels once per worker (`scatter`, broadcast) "
        "and a task carries its values only.",
        "",
        "## 2. Fig 9 (200 points) on the local engine and on Dask",
        "",
        *table([f9], ".4g"),
        "",
        (
            f"On a cluster that has run before the Dask engine takes "
            f"{f9['Dask / local, warm']:.2f}× the local engine's time on the same "
            f"{args.workers} cores (goal ≤ 1.3×), with the same numbers; the first sweep on a "
            if not math.isnan(f9["Dask / local, warm"])
            else "(`--quick`: one sweep each, no warm cluster), with the same numbers; "
            "the first sweep on a "
        )
        + "fresh cluster, whose spawned workers import brake_mol and load the compiled "
        f"kernels first, {f9['Dask / local, cold']:.2f}×. (With one point per task it "
        "was 1.28 – 1.47×: the scheduler, in this process beside the 2 workers on 2 cores, "
        "took its share of the CPU for every point.)",
        "",
        "## 3. The map",
        "",
        "![regime map](regime_map.png)",
        "",
        f"{n_pts} points, {int(res.failed.sum())} failed, computed in {wall:.0f} s on "
        f"{args.workers} workers"
        + (
            ""
            if computed == n_pts
            else f" (by an earlier run; this one took {n_pts - computed}"
            " points from `regime_map.csv`)"
        )
        + ". T* from "
        f"{np.nanmin(T):.4g} to {np.nanmax(T):.4g}; the number of stick phases from "
        f"{np.nanmin(K):.0f} to {np.nanmax(K):.0f}; it changes across {changes} of the grid's "
        f"edges; the white lines are where it goes from k to k + 1, for k < 12. "
        "Along ω0 the wheel has more to lose before it stops, so T* and the "
        "number of stick–slip cycles grow with ω0; along p* the friction torque grows and "
        "T* falls, with the jumps of Fig 9 where a stick phase appears or disappears near "
        "the stop.",
        "",
        f"The dark region (one stick phase, {int(one.sum())} points) is a regime of its "
        f"own: T* = {np.nanmin(T[one]):.4g} – {np.nanmax(T[one]):.4g} there, whatever ω0 "
        "and p*. The tip sticks to the wheel and stays stuck: wheel and beam move as one "
        "linear (damped) oscillator, which comes to rest at a fixed fraction of its period "
        "whatever its amplitude ω0. It stays stuck while the force it needs, proportional "
        "to ω0, is below μH(p), proportional to p*: the boundary is a straight line, "
        f"ω0 ≈ {slope:.4f} p* {icpt:+.2f} (least squares over the largest ω0 with one "
        "stick phase at each p*). Above it the wheel slips first and stick–slip cycles "
        "follow.",
        "",
        "Per-point cost (the points' own wall times): "
        f"median {np.median(w):.3f} s, mean {np.mean(w):.3f} s, max {np.max(w):.3f} s; "
        f"sum {cpu:.0f} s.",
        "",
        "What N workers would take for this grid (the points are independent; overhead "
        "as measured in 1):",
        "",
        *table(proj, ".4g"),
        "",
        "Files: `regime_map.nc` (`bm.load_sweep`; dims p_star, omega0; variables "
        "stop_time, error, wall_time, stick_phases; the scene's TOML and the versions in its "
        "attrs), `regime_map.csv` (the resumable sweep file).",
        "",
        f"Section time {time.perf_counter() - t_start:.0f} s.",
    ]
    (out / "regime_map.md").write_text("\n".join(L) + "\n")
    return {"overhead": oh, "fig9": f9, "map": res, "wall": wall, "projection": proj}


if __name__ == "__main__":
    main()
