"""Work-precision: error against a tight-tolerance reference versus wall time, every method.

SciMLBenchmarks style: for each case (Example 1 and 2, 50 and 1000 elements) every method is
run over a range of tolerances (or steps), the error of one scalar answer is taken against a
reference computed by IDA at a much tighter tolerance on the same mesh and ε, the wall time is
the minimum of repeated runs, and runs that fail are listed with their cause, not dropped.

* Example 1: the stopping time T* (t_end = 20 so that the wheel stops).
* Example 2: the speed lost by the paper's horizon, Δω(3) = ω0 − ω(3) (the wheel does not
  stop for minutes; Fig 7; ω(3) itself changes by only 0.45 %).

Methods: ``ida``, ``cvode``, ``paper`` (Δt from 1e-3 down; its model is the exact-sign one,
so its "error" includes the regularisation ε — see the note in the table), and scipy's
``solve_ivp`` BDF and Radau on the modal explicit form with ``jac_sparsity`` (the integrator a
Python user would reach for; the friction couples every mode, so its finite-difference
Jacobian needs one f evaluation per column).

Writes ``work_precision.csv``, ``work_precision.png`` and ``work_precision.md`` in
``--outdir`` (default: ``validation/out/``, untracked; ``--quick``: a 10-element case only, for the test suite).

    python validation/work_precision.py [--quick] [--outdir DIR] [--cases ex1-50,ex2-50,...]
"""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path

import numpy as np

import brake_mol as bm

try:
    from _common import parser, timed
except ImportError:  # imported as validation._common
    from validation._common import parser, timed


class TimeOut(Exception):
    pass


def case_scene(name: str) -> tuple[bm.Scene, str]:
    ex, n = name.split("-")
    if ex == "ex1":
        return bm.Scene.paper_example(1).replace(
            n_elements=int(n), t_end=20.0, friction="regularised"
        ), "T*"
    return bm.Scene.paper_example(2).replace(
        n_elements=int(n), t_end=3.0, friction="regularised"
    ), "dOmega(3)"


def answer(sol: bm.Solution, quantity: str) -> float:
    if quantity == "T*":
        return math.inf if sol.stop_time is None else sol.stop_time
    return sol.scene.omega0 - float(sol.omega[-1])


# the time series ω(t), u(0,t) are compared on this grid (within the first 3 s of both cases)
GRID = np.linspace(0.0, 3.0, 61)


def series(sol):
    """(ω, u(0,t)) interpolated on GRID (the outputs hit GRID exactly for every method)."""
    return (np.interp(GRID, sol.t, sol.omega), np.interp(GRID, sol.t, sol.tip_displacement))


def run_sundials(scene, method, rtol, quantity):
    t_eval = np.unique(np.concatenate([GRID, [scene.t_end]]))
    sol = bm.simulate(scene, method=method, rtol=rtol, t_eval=t_eval, fields=False, energy=False)
    return answer(sol, quantity), sol.stats.get("steps"), series(sol)


def run_paper(scene, dt, quantity):
    sol = bm.simulate(
        scene,
        method="paper",
        dt=dt,
        fields=False,
        save_every=max(1, int(round((GRID[1] - GRID[0]) / dt))),
    )
    return answer(sol, quantity), sol.stats["steps"], series(sol)


def run_scipy(scene, method, rtol, quantity, time_limit):
    """solve_ivp on the modal form y' = f(y) (the CVODE right-hand side) with jac_sparsity."""
    import scipy.sparse as sp
    from scipy.integrate import solve_ivp

    from brake_mol.solvers.cvode import CVODESystem

    S = CVODESystem(scene, energy=False)
    m, nt, N = S.m, S.nt, S.size
    ib, ic = 4 + np.arange(m) + m, 4 + 2 * m + np.arange(nt)
    rows, cols = [], []
    ia = 4 + np.arange(m)
    rows += [ia, ib, ib, ic]
    cols += [ib, ia, ib, ic]
    frow = np.concatenate([[0, 1, 2], ib, ic])
    fcol = np.concatenate([[0, 1], ib, ic])
    R, C = np.meshgrid(frow, fcol, indexing="ij")
    rows += [R.ravel(), np.full(m, 3)]
    cols += [C.ravel(), ib]
    pattern = sp.csc_matrix(
        (np.ones(sum(r.size for r in rows)), (np.concatenate(rows), np.concatenate(cols))),
        shape=(N, N),
    )
    t0 = time.perf_counter()

    def f(t, y):
        if time.perf_counter() - t0 > time_limit:
            raise TimeOut(f"time-out after {time_limit:.0f} s at t = {t:.4g}")
        return S.rhs(t, y)

    def stop(t, y):
        return y[0] - scene.stop_omega

    stop.terminal, stop.direction = True, -1
    atol = S.atol_vector(rtol, None)
    atol = np.where(np.isfinite(atol) & (atol < 1e29), atol, 1.0)
    extra = {} if method == "LSODA" else {"jac_sparsity": pattern}
    sol = solve_ivp(
        f,
        (0.0, scene.t_end),
        S.initial_state(),
        method=method,
        rtol=rtol,
        atol=atol,
        events=stop if quantity == "T*" else None,
        dense_output=True,
        **extra,
    )
    if sol.status < 0:
        raise RuntimeError(sol.message)
    Y = sol.sol(GRID)
    ser = (Y[0], S.phi @ Y[4 : 4 + S.m])
    steps = sol.t.size - 1
    if quantity == "T*":
        return (float(sol.t_events[0][0]) if sol.t_events[0].size else math.inf), steps, ser
    return scene.omega0 - float(sol.y[0, -1]), steps, ser


def main(argv=None) -> dict:
    ap = parser(__doc__)
    ap.add_argument("--cases", default=None)
    ap.add_argument("--time-limit", type=float, default=120.0, help="per run, seconds")
    ap.add_argument("--replot", action="store_true", help="redraw the PNG from the CSV only")
    args = ap.parse_args(argv)
    Path(args.outdir).mkdir(parents=True, exist_ok=True)
    out = Path(args.outdir) / "work_precision"  # work_precision.csv / .png / .md
    if args.replot:
        with open(out.with_suffix(".csv")) as fh:
            rows = [
                {k: (v if k in ("case", "quantity", "method") else float(v)) for k, v in r.items()}
                for r in csv.DictReader(fh)
            ]
        cases = list(dict.fromkeys(r["case"] for r in rows))
        plot(rows, cases, out.with_suffix(".png"), _omissions_from_md(out.with_suffix(".md")))
        return {"rows": rows}
    if args.quick:
        cases = ["ex1-10"]
        tols = {"ida": [1e-4, 1e-8], "cvode": [1e-6, 1e-8], "BDF": [1e-4], "Radau": [], "LSODA": []}
        dts = [1e-3, 5e-4]
        ref_rtol, repeats = 1e-9, 1
    else:
        cases = (args.cases or "ex1-10,ex1-50,ex2-50,ex1-1000,ex2-1000").split(",")
        tols = {
            "ida": [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9],
            "cvode": [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9],
            "BDF": [1e-4, 1e-5, 1e-6, 1e-7, 1e-8],
            "Radau": [1e-4, 1e-5, 1e-6, 1e-7, 1e-8],
            "LSODA": [1e-4, 1e-6, 1e-8],
        }
        dts = [1e-3, 5e-4, 2.5e-4, 1.25e-4]
        ref_rtol, repeats = 1e-11, 3
    rows, failures = [], []
    out.with_suffix(".partial.csv").unlink(missing_ok=True)
    for case in cases:
        scene, quantity = case_scene(case)
        # the paper's mesh: the same IDA reference and tolerances (about 20 s at rtol 1e-11
        # since the elastic force is summed from differences); CVODE's dense modal setup,
        # the paper scheme and scipy's integrators get fewer settings there
        big = scene.n_elements >= 500
        bm.simulate(scene.replace(t_end=0.01), method="ida")  # warm the caches
        ref, _, ref_series = run_sundials(scene, "ida", ref_rtol, quantity)
        print(f"{case}: reference {quantity} = {ref!r} (ida rtol {ref_rtol:g})", flush=True)
        jobs = []
        ida_tols = tols["ida"]
        for tol in ida_tols:
            jobs.append(("ida", tol, lambda s=scene, t=tol: run_sundials(s, "ida", t, quantity)))
        for tol in tols["cvode"][:3] if big else tols["cvode"]:
            jobs.append(
                ("cvode", tol, lambda s=scene, t=tol: run_sundials(s, "cvode", t, quantity))
            )
        for dt in dts[:2] if big else dts:
            jobs.append(("paper", dt, lambda s=scene, d=dt: run_paper(s, d, quantity)))
        for meth in ("BDF", "Radau", "LSODA"):
            for tol in tols[meth][:1] if big else tols[meth]:
                jobs.append(
                    (
                        f"scipy-{meth}",
                        tol,
                        lambda s=scene, m=meth, t=tol: run_scipy(
                            s, m, t, quantity, args.time_limit / 2 if big else args.time_limit
                        ),
                    )
                )
        for method, setting, fn in jobs:
            try:
                n_rep = 1 if method.startswith("scipy") or big else repeats
                # slow runs are not repeated
                wall, (value, steps, ser) = timed(fn, n_rep, stop_after=2.0)
            except Exception as exc:  # noqa: BLE001 - every failure is listed with its cause
                failures.append(
                    {
                        "case": case,
                        "method": method,
                        "setting": setting,
                        "cause": f"{type(exc).__name__}: {exc}",
                    }
                )
                print(f"  {method:12s} {setting:8.1e}  FAILED {exc}", flush=True)
                continue
            err = abs(value - ref) / abs(ref) if math.isfinite(value) else math.inf
            if not math.isfinite(value):
                failures.append(
                    {
                        "case": case,
                        "method": method,
                        "setting": setting,
                        "cause": f"wrong answer: {quantity} = inf (wheel did not stop)",
                    }
                )
            e_om = float(np.max(np.abs(ser[0] - ref_series[0])) / scene.omega0)
            e_u = float(np.max(np.abs(ser[1] - ref_series[1])) / np.max(np.abs(ref_series[1])))
            rows.append(
                {
                    "case": case,
                    "quantity": quantity,
                    "method": method,
                    "setting": setting,
                    "value": value,
                    "rel_error": err,
                    "omega_series_error": e_om,
                    "u_tip_series_error": e_u,
                    "wall_s": wall,
                    "steps": steps,
                }
            )
            print(
                f"  {method:12s} {setting:8.1e}  {quantity} = {value:.10g}  err {err:.2e}  "
                f"{wall:.3f} s  steps {steps}",
                flush=True,
            )
            with open(out.with_suffix(".partial.csv"), "a") as fh:  # nothing is lost
                fh.write(
                    f"{case},{method},{setting},{value!r},{err!r},{e_om!r},{e_u!r},"
                    f"{wall!r},{steps}\n"
                )
    with open(out.with_suffix(".csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = summarise(rows, failures, cases)
    plot(rows, cases, out.with_suffix(".png"), failures)
    write_md(rows, failures, summary, out.with_suffix(".md"), args.quick)
    out.with_suffix(".partial.csv").unlink(missing_ok=True)
    return {"rows": rows, "failures": failures, "summary": summary}


def time_to_reach(rows, case, method, target):
    ok = [
        r["wall_s"]
        for r in rows
        if r["case"] == case and r["method"] == method and r["rel_error"] <= target
    ]
    return min(ok) if ok else math.inf


def summarise(rows, failures, cases):
    s = {}
    for case in cases:
        for target in (1e-4, 1e-6):
            t = {
                m: time_to_reach(rows, case, m, target)
                for m in ("ida", "cvode", "paper", "scipy-BDF", "scipy-Radau")
            }
            s[(case, target)] = t
    return s


def _omissions_from_md(path: Path) -> list[dict]:
    """The failed runs as the .md lists them (for --replot, which has the CSV only)."""
    out = []
    if not path.exists():
        return out
    lines = path.read_text().splitlines()
    if "## Omissions (failed runs and their cause)" not in lines:
        return out
    for line in lines[lines.index("## Omissions (failed runs and their cause)") + 1 :]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0] not in ("case", "---") and not cells[0].startswith("-"):
            try:
                setting = float(cells[2])
            except ValueError:
                continue
            out.append(
                {"case": cells[0], "method": cells[1], "setting": setting, "cause": cells[3]}
            )
    return out


def _short_cause(cause: str) -> str:
    if cause.startswith("wrong answer"):
        return "did not stop"
    if cause.startswith("TimeOut"):
        return "time-out"
    return cause.split(":")[0]


def plot(rows, cases, path, failures=()):
    """One row of panels per case, the two error measures side by side (2 x 5 panels in a
    row were 2500 px wide and unreadable); each panel lists the runs it lacks and why."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(cases), 2, figsize=(11, 3.3 * len(cases) + 0.6), squeeze=False)
    marks = {
        "ida": "o-",
        "cvode": "s-",
        "paper": "^-",
        "scipy-BDF": "v-",
        "scipy-Radau": "d-",
        "scipy-LSODA": "p-",
    }
    for r_, case in enumerate(cases):
        q = next(r["quantity"] for r in rows if r["case"] == case)
        missing = [f for f in failures if f["case"] == case]
        note = "; ".join(
            f"{f['method']} {f['setting']:.0e}: {_short_cause(f['cause'])}" for f in missing
        )
        for col, (key, label) in enumerate(
            (
                ("rel_error", f"relative error of {q}"),
                ("u_tip_series_error", "max relative error of u(0,t), t ≤ 3"),
            )
        ):
            ax = axes[r_, col]
            for m, mk in marks.items():
                # joined in the order of the tolerance (or Δt) sequence, loosest first
                pts = sorted(
                    (-r["setting"], r["wall_s"], max(r[key], 1e-16))
                    for r in rows
                    if r["case"] == case and r["method"] == m and math.isfinite(r[key])
                )
                if pts:
                    ax.loglog(
                        [p[2] for p in pts], [p[1] for p in pts], mk, ms=4,
                        label=f"{m} ({len(pts)} run{'s' if len(pts) > 1 else ''})",
                    )  # fmt: skip
            ax.set_xlabel(label + " (← more accurate)")
            ax.set_ylabel("wall time [s], min of repeats")
            ax.set_title(
                case.replace("ex", "Example ").replace("-", ", ") + " elements: " + label.split(" of ")[-1],
                fontsize=9,
            )  # fmt: skip
            ax.grid(True, which="both", alpha=0.3)
            ax.invert_xaxis()
            ax.legend(fontsize=6.5, loc="best")
            if note and col == 0:
                import textwrap

                ax.text(
                    0.01, 0.02, textwrap.fill("not shown: " + note, 60), transform=ax.transAxes,
                    fontsize=6, va="bottom", color="0.3",
                )  # fmt: skip
            from matplotlib.ticker import NullFormatter

            ax.yaxis.set_minor_formatter(NullFormatter())  # 2x10^0 3x10^0 … ran together
    fig.suptitle(
        "Work-precision: error against a tight IDA reference (rtol 1e-11), log-log; "
        "runs that failed are named in their panel",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.985))  # the suptitle above the first row's titles
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_md(rows, failures, summary, path, quick):
    L = [
        "# Work-precision",
        "",
        "Relative error of the answer against an IDA reference at rtol 1e-11, same mesh "
        "(the paper's 1000 elements included) and ε = 1e-3; wall time is the minimum of up "
        "to 3 runs (one run on 1000 elements and for scipy's integrators). "
        "Generated by `validation/work_precision.py`" + (" --quick" if quick else "") + ".",
        "",
        "The `paper` scheme uses the exact sign (no ε), so its error also holds the model "
        "difference of the regularisation; in Example 1 it also meets stick phases, where its "
        "explicit exact-sign friction chatters.",
        "",
        "![work-precision](work_precision.png)",
        "",
        "## Time to reach a relative error",
        "",
        "| case | target | ida | cvode | paper | "
        "scipy BDF | scipy Radau | BDF / ida | paper / ida |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for (case, target), t in summary.items():
        f = lambda x: "—" if not math.isfinite(x) else f"{x:.3g} s"
        ratio = lambda a, b: "—" if not (math.isfinite(a) and math.isfinite(b)) else f"{a / b:.1f}×"
        L.append(
            f"| {case} | {target:g} | {f(t['ida'])} | {f(t['cvode'])} | {f(t['paper'])} | "
            f"{f(t['scipy-BDF'])} | {f(t['scipy-Radau'])} | {ratio(t['scipy-BDF'], t['ida'])} | "
            f"{ratio(t['paper'], t['ida'])} |"
        )
    L += [
        "",
        "## All runs",
        "",
        "Series errors: max over t ∈ [0, 3] of |ω − ω_ref| / ω0 and of "
        "|u(0,t) − u_ref| / max|u_ref|.",
        "",
        "| case | method | rtol / dt | value | rel. error | ω(t) error | u(0,t) error | wall [s] | steps |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        L.append(
            f"| {r['case']} | {r['method']} | {r['setting']:.1e} | {r['value']:.10g} | "
            f"{r['rel_error']:.2e} | {r['omega_series_error']:.2e} | "
            f"{r['u_tip_series_error']:.2e} | {r['wall_s']:.4g} | {r['steps']} |"
        )
    L += ["", "## Omissions (failed runs and their cause)", ""]
    if failures:
        L += ["| case | method | rtol / dt | cause |", "|---|---|---|---|"]
        L += [
            f"| {f['case']} | {f['method']} | {f['setting']:.1e} | {f['cause']} |" for f in failures
        ]
    else:
        L.append("None.")
    path.write_text("\n".join(L) + "\n")


if __name__ == "__main__":
    main()
