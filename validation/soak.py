"""Soak: long runs stay flat, and a long sweep on a cluster that loses workers loses nothing.

1. Many ``simulate`` calls in one process (every method, the exact inclusion, the lumped
   wheel, and a figure every 50 calls): the resident memory after each block of 100 calls.
   Goal: growth < 10 % after the first 100 (numba, SUNDIALS and matplotlib handles
   released).
2. A long sweep of Example 3 (10 elements, regularised, p* over [200, 500]) on a 2-worker
   LocalCluster, its workers SIGKILLed at random moments (the nannies restart them), the
   client stopped once half-way (Ctrl-C) and the sweep resumed from its file by a new
   client on a new cluster. Goal: every point stored once, none lost, and the numbers equal
   the local engine's on a sample of points.

Writes ``soak.md``.

    python validation/soak.py [--quick] [--outdir DIR]
"""

from __future__ import annotations

import gc
import logging
import os
import random
import signal
import threading
import time
from pathlib import Path

import numpy as np

import brake_mol as bm

try:
    from _common import parser, table
except ImportError:
    from validation._common import parser, table


def rss_mb() -> float:
    """This process's resident memory (MB), from /proc (Linux) or resource."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def calls(n: int, out: Path) -> tuple[list[dict], dict]:
    """``n`` simulate calls in a cycle of scenes and methods; RSS every 100 calls (every
    n/3 calls below 300, so that a short run still compares a later block with the first)."""
    import warnings

    from brake_mol.plotting import plot_solution

    base = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.05)
    cycle = [
        (base, "ida", {}),
        (base, "cvode", {}),
        (base, "paper", {}),
        (base.replace(friction="switching"), "ida", {}),
        (base.replace(wheel_model="lumped"), "ida", {}),
        (base.replace(omega_prescribed=5.0), "ida", {"fields": False}),
    ]
    every = 100 if n >= 300 else max(1, n // 3)
    rows, t0 = [], time.perf_counter()
    first = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", bm.EnergyBalanceWarning)
        for i in range(1, n + 1):
            scene, method, opts = cycle[i % len(cycle)]
            sol = bm.simulate(scene.replace(p_star=100.0 + (i % 7)), method, **opts)
            if i % 50 == 0:
                plot_solution(sol, out / "soak_last.png")
            if i % every == 0:
                gc.collect()
                m = rss_mb()
                first = m if first is None else first
                rows.append(
                    {
                        "calls": i,
                        "RSS MB": round(m, 1),
                        f"growth since call {every}": f"{100 * (m / first - 1):+.1f} %",
                        "s per call": round((time.perf_counter() - t0) / i, 4),
                    }
                )
                print(rows[-1], flush=True)
    growth = rows[-1]["RSS MB"] / rows[0]["RSS MB"] - 1
    (out / "soak_last.png").unlink(missing_ok=True)
    return rows, {"growth": growth, "calls": n, "every": every}


def _children(pid: int) -> list[int]:
    """The child processes of ``pid`` (Linux /proc)."""
    out = []
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{task}/children") as fh:
                out += [int(x) for x in fh.read().split()]
    except OSError:
        pass
    return out


def _killer(client, kills: int, duration: float, stop: threading.Event, log: list) -> None:
    """SIGKILL a random worker process ``kills`` times, spread over ``duration`` seconds.

    The worker processes are found as the children of the nannies (asked once, while all
    are up): a ``client.run`` to a worker that is restarting waits for it, and the soak hung
    there once."""
    rng = random.Random(11)
    times = sorted(rng.uniform(0.1, 0.9) * duration for _ in range(kills))
    try:
        nannies = sorted(client.run(os.getpid, nanny=True).values())
    except Exception as exc:  # noqa: BLE001
        log.append(f"no nanny pids ({type(exc).__name__}): no kills")
        return
    t0 = time.perf_counter()
    for at in times:
        while time.perf_counter() - t0 < at:
            if stop.wait(0.05):
                return
        workers = [c for n in nannies for c in _children(n)]
        workers = [w for w in workers if "spawn_main" in _cmdline(w)]
        if not workers:
            log.append(f"t={time.perf_counter() - t0:.1f}s: no worker process up")
            continue
        pid = rng.choice(workers)
        try:
            os.kill(pid, signal.SIGKILL)
            log.append(f"t={time.perf_counter() - t0:.1f}s: SIGKILL worker pid {pid}")
        except ProcessLookupError:
            log.append(f"t={time.perf_counter() - t0:.1f}s: pid {pid} gone already")


def _cmdline(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            return fh.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def cluster_sweep(n: int, kills: int, out: Path, cut: str = "sigint") -> dict:
    """The long sweep with worker kills and one client restart (see the module doc).

    ``cut``: how the first client stops half-way: ``"sigint"`` (Ctrl-C in this process, the
    user's way) or ``"subset"`` (it sweeps the first half of the values, then the second
    client sweeps all of them: for a process whose SIGINT is not the user's, e.g. a
    pytest-xdist worker)."""
    import distributed

    scene = bm.Scene.paper_example(3).replace(n_elements=10, friction="regularised")
    values = np.linspace(200.0, 500.0, n)
    path = out / "soak_sweep.csv"
    path.unlink(missing_ok=True)
    # a first estimate of the cost per point, to spread the kills over the sweep
    t0 = time.perf_counter()
    bm.sweep(scene, "p_star", values[:: max(1, n // 20)], progress=False)
    per_point = (time.perf_counter() - t0) / len(values[:: max(1, n // 20)])
    log: list[str] = []
    cut_after = n // 2
    parts = []
    for part in (1, 2):
        with (
            distributed.LocalCluster(
                n_workers=2,
                threads_per_worker=1,
                dashboard_address=None,
                silence_logs=logging.CRITICAL,
                host="127.0.0.1",
            ) as cluster,
            distributed.Client(cluster) as client,
        ):
            stop = threading.Event()
            share = kills // 2 if part == 1 else kills - kills // 2
            expect = per_point * (cut_after if part == 1 else n - cut_after) / 2
            th = threading.Thread(
                target=_killer, args=(client, share, expect, stop, log), daemon=True
            )
            th.start()
            cutter = None
            if part == 1 and cut == "sigint":  # the client stops half-way: Ctrl-C

                def cut():
                    while stop.wait(0.2) is False:
                        done = _rows(path)
                        if done >= cut_after:
                            os.kill(os.getpid(), signal.SIGINT)
                            return

                cutter = threading.Thread(target=cut, daemon=True)
                cutter.start()
            t1 = time.perf_counter()
            todo = values[:cut_after] if part == 1 and cut == "subset" else values
            try:
                res = bm.sweep(scene, "p_star", todo, engine="dask", scheduler=client,
                               out=path, progress=False)  # fmt: skip
                interrupted = False
            except bm.Interrupted as exc:
                res, interrupted = exc.result, True
            stop.set()
            th.join(timeout=30)
            if cutter is not None:
                cutter.join(timeout=30)
            parts.append(
                {
                    "part": part,
                    "interrupted": interrupted,
                    "points computed": int(np.isfinite(res.stop_times).sum())
                    - (0 if part == 1 else parts[0]["points computed"]),
                    "from the file": int(res.meta.get("from_file", 0)),
                    "wall s": round(time.perf_counter() - t1, 1),
                }
            )
            print(parts[-1], flush=True)
    back = bm.load_sweep(path)
    lines = [ln for ln in path.read_text().splitlines() if ln and not ln.startswith("#")][1:]
    keys = [float(ln.split(",")[0]) for ln in lines]
    sample = values[:: max(1, n // 40)]
    ref = bm.sweep(scene, "p_star", sample, progress=False)
    got = np.array([back.stop_times[np.flatnonzero(back.values == v)[0]] for v in sample])
    return {
        "points": n,
        "rows in the file": len(lines),
        "distinct points": len(set(keys)),
        "failed points": int(back.failed.sum()),
        "lost": n - len(set(keys) & {float(v) for v in values}),
        "duplicated": len(keys) - len(set(keys)),
        "sample equal to the local engine": bool(np.array_equal(got, ref.stop_times)),
        "sample points": len(sample),
        "parts": parts,
        "kills": log,
    }


def _rows(path: Path) -> int:
    try:
        return sum(1 for ln in path.read_text().splitlines() if ln and not ln.startswith("#")) - 1
    except OSError:
        return 0


def main(argv=None) -> dict:
    ap = parser(__doc__)
    ap.add_argument("--calls", type=int, help="simulate calls (default 2000; 200 with --quick)")
    ap.add_argument("--points", type=int, help="sweep points (default 5000; 200 with --quick)")
    ap.add_argument(
        "--cut",
        choices=("sigint", "subset"),
        default="sigint",
        help="how the first client stops half-way: Ctrl-C (default) or a first half-sweep",
    )
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    n_calls = args.calls or (200 if args.quick else 2000)
    n_points = args.points or (200 if args.quick else 5000)
    kills = 2 if args.quick else 10
    rss_rows, flat = calls(n_calls, out)
    sweep = cluster_sweep(n_points, kills, out, args.cut)
    for name in ("soak_sweep.csv", "soak_sweep.csv.lock", "soak_sweep.csv.lock.owner"):
        (out / name).unlink(missing_ok=True)  # the sweep's file and its lock: scratch
    ok_mem = flat["growth"] < 0.10
    ok_sweep = (
        sweep["lost"] == 0
        and sweep["duplicated"] == 0
        and sweep["failed points"] == 0
        and sweep["sample equal to the local engine"]
    )
    L = [
        "# Soak: long runs stay flat, a long sweep on a failing cluster loses nothing",
        "",
        f"`validation/soak.py{' --quick' if args.quick else ''}`.",
        "",
        f"## {n_calls} simulate calls in one process",
        "",
        "A cycle of six scenes (10 elements, 0.05 s): ida, cvode, the paper scheme, the exact "
        "inclusion, the lumped wheel, a pin-on-disc run; a figure every 50 calls. Resident "
        f"memory after a garbage collection every {flat['every']} calls:",
        "",
        *table(rss_rows),
        "",
        f"Growth from call {flat['every']} to call {n_calls}: **{100 * flat['growth']:+.1f} %** (goal "
        f"< 10 %): {'met' if ok_mem else 'NOT met'}.",
        "",
        f"## A {n_points}-point sweep on a 2-worker cluster that loses workers",
        "",
        f"Example 3 (10 elements, regularised), p* over [200, 500]; {kills} SIGKILLs of "
        "random worker processes (the nannies restart them; the scheduler reruns their "
        "tasks); "
        + (
            "the client stopped by Ctrl-C once half the points were in the file, then "
            if args.cut == "sigint"
            else "a first client swept the first half of the values, then "
        )
        + "the same sweep resumed from the file on a new cluster:",
        "",
        *table(sweep["parts"]),
        "",
        *table([{k: v for k, v in sweep.items() if k not in ("parts", "kills")}]),
        "",
        "Kills: " + "; ".join(sweep["kills"]) + ".",
        "",
        f"Every point stored once, none lost, none failed, the sample equal to the local "
        f"engine's: {'yes' if ok_sweep else 'NO'}.",
        "",
    ]
    (out / "soak.md").write_text("\n".join(L))
    print("\n".join(L))
    return {"rss": rss_rows, "growth": flat["growth"], "sweep": sweep, "ok": ok_mem and ok_sweep}


if __name__ == "__main__":
    main()
