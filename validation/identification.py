"""Parameter identification (issue 14): recovery, coverage, identifiability, the objective, speed.

Synthetic data come from a finer mesh (40 elements) and a tighter tolerance (rtol 1e-10) than
the fits use (10 or 20 elements, rtol 1e-8): no inverse crime. Sections:

1. recovery of true values at three noise levels (a braking run: λ1, λ3 from ω with σ given;
   a pin-on-disc test: λ1, k_wear from the friction force and the wear, σ estimated);
2. coverage: over noise seeds, the fraction of true values inside the reported 95 %
   intervals (with, in the full run, the inverse-crime control: data on the fit's own mesh);
3. identifiability of six parameters from four data sets (the information matrix at the
   true values);
4. the finite-difference step against the forward tolerance;
5. the objective in λ1 over its range, regularised sign against the exact inclusion;
6. speed: a 3-parameter fit of a 3-s braking run on 20 elements, 1 and 2 processes;
   multi-start from a far first guess.

Writes ``identification.md``, ``identification_scan.png``, ``identification_fit.png`` and
``identification_coverage.csv`` in ``--outdir``.

    python validation/identification.py [--quick] [--outdir DIR] [--workers 2]
"""

from __future__ import annotations

import functools
import importlib
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

import brake_mol as bm

try:
    from _common import parser, table, write_csv
except ImportError:  # imported as validation._common
    from validation._common import parser, table, write_csv

idm = importlib.import_module("brake_mol.identification.fit")

DATA_MESH, DATA_RTOL = 40, 1e-10
FIT_MESH = 10


# ---------------------------------------------------------------------- the cases
def case(name: str, quick: bool) -> dict:
    """A synthetic experiment: the true scene, the measured series and times, the noise
    levels, the fitted fields and the first guess."""
    ex1 = bm.Scene.paper_example(1)
    if name == "braking":
        te = 1.5 if quick else 2.0
        return dict(
            name=name,
            true=ex1.replace(t_end=te),
            names=["omega"],
            t=np.linspace(te / 100, te, 100),
            levels=[{"omega": s} for s in (0.003, 0.01, 0.03)],
            sigma_given=True,
            fit={"lambda1": (0.05, 1.0), "lambda3": (0.05, 5.0)},
            guess={"lambda1": 0.3, "lambda3": 1.5},
            stages=1,
        )
    if name == "pin":
        return dict(
            name=name,
            true=ex1.replace(t_end=1.0, omega_prescribed=5.0),
            names=["friction_force", "wear"],
            t=np.linspace(0.01, 1.0, 100),
            levels=[
                {"friction_force": f, "wear": w}
                for f, w in ((0.2, 2e-5), (0.5, 5e-5), (1.5, 1.5e-4))
            ],
            sigma_given=False,
            fit={"lambda1": (0.05, 1.0), "k_wear": (1e-6, 1e-2)},
            guess={"lambda1": 0.3, "k_wear": 3e-4},
            stages=3,
        )
    raise KeyError(name)


@functools.cache
def truth(name: str, quick: bool, mesh: int = DATA_MESH):
    """The noise-free series of a case on ``mesh`` elements at rtol 1e-10."""
    c = case(name, quick)
    sol = bm.simulate(
        c["true"].replace(n_elements=mesh, friction="switching"),
        "ida",
        rtol=DATA_RTOL,
        t_eval=c["t"],
        fields=False,
        energy=False,
    )
    return {n: np.interp(c["t"], sol.t, getattr(sol, n)) for n in c["names"]}


def measurements(name: str, quick: bool, level: int, seed: int, mesh: int = DATA_MESH):
    c = case(name, quick)
    clean = truth(name, quick, mesh)
    noise = c["levels"][level]
    rng = np.random.default_rng(1000 * level + seed)
    series = {n: clean[n] + rng.normal(0.0, noise[n], clean[n].size) for n in c["names"]}
    return bm.Measurements(
        c["t"],
        sigma=dict(noise) if c["sigma_given"] else None,
        source=f"{name} level {level} seed {seed}",
        **series,
    )


@functools.cache
def one_fit(
    name: str, quick: bool, level: int, seed: int, mesh: int = DATA_MESH, workers: int = 1
) -> dict:
    """One synthetic fit's row (cached: the coverage section's seed 0 is the recovery's fit,
    computed once)."""
    c = case(name, quick)
    data = measurements(name, quick, level, seed, mesh)
    guess = c["true"].replace(n_elements=FIT_MESH, **c["guess"])
    res = bm.identify(guess, data, fit=c["fit"], workers=workers, stages=c["stages"])
    row = {
        "case": name,
        "level": level,
        "seed": seed,
        "mesh": mesh,
        "solves": res.n_solves,
        "wall_s": res.wall_time,
        "success": res.success,
        "noise_like": res.noise_like,
    }
    for p in c["fit"]:
        true = getattr(c["true"], p)
        lo, hi = res.interval[p]
        lo2, hi2 = res.interval_total[p]
        row.update(
            {
                f"{p}": res.values[p],
                f"{p}_se": res.stderr[p],
                f"{p}_mesh": res.mesh_error[p],
                f"{p}_z": (res.values[p] - true) / res.stderr[p],
                f"{p}_covered": bool(lo <= true <= hi),
                f"{p}_covered_total": bool(lo2 <= true <= hi2),
                f"{p}_identifiable": res.identifiable[p],
            }
        )
    for n, s in res.sigma.items():
        row[f"sigma_{n}"] = float(np.mean(s))
    return row


def _fit_task(args):
    return one_fit(*args)


def run_fits(tasks: list, workers: int) -> list:
    if workers <= 1:
        return [dict(one_fit(*a)) for a in tasks]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_fit_task, tasks))


# ---------------------------------------------------------------------- sections
#: The noise levels of the recovery section. ``--quick`` (the test suite) fits the smallest and
#: the largest: level 1 is refitted by the headline check (validation/headline.py), and the
#: quick coverage section reuses the level-2 fit.
RECOVERY_LEVELS = {False: (0, 1, 2), True: (0, 2)}


def recovery(quick: bool, workers: int) -> tuple[list, list]:
    tasks = [(n, quick, lev, 0) for n in ("braking", "pin") for lev in RECOVERY_LEVELS[quick]]
    fits = run_fits(tasks, workers)
    rows = []
    for f in fits:
        c = case(f["case"], quick)
        noise = c["levels"][f["level"]]
        for p in c["fit"]:
            true = getattr(c["true"], p)
            rows.append(
                {
                    "case": f["case"],
                    "noise σ": ", ".join(f"{n} {v:g}" for n, v in noise.items()),
                    "field": p,
                    "true": true,
                    "fitted": f[p],
                    "± stderr": f[f"{p}_se"],
                    "± mesh": f[f"{p}_mesh"],
                    "(fit − true)/stderr": f[f"{p}_z"],
                    "relative error": (f[p] - true) / true,
                    "identifiable": "yes" if f[f"{p}_identifiable"] else "NO",
                    "solves": f["solves"],
                    "wall s": f["wall_s"],
                }
            )
    return rows, fits


#: A fit recovers the truth when it lies within this many (noise + mesh) standard errors.
RECOVERY_Z = 3.0


def recovery_z(row: dict) -> float:
    """|fit − true| in (noise + mesh) standard errors, for a row of :func:`recovery`."""
    total = math.hypot(row["± stderr"], row["± mesh"])
    return abs(row["fitted"] - row["true"]) / total if total > 0 else math.inf


def recovery_verdict(rows: list[dict]) -> str:
    """A sentence that judges the recovery table: the misses named with their z-score and
    whether the fit flagged them (a miss is never worded as a pass)."""
    z = [recovery_z(r) for r in rows]
    misses = [(r, zz) for r, zz in zip(rows, z) if not zz <= RECOVERY_Z]
    if not misses:
        return (
            f"All {len(rows)} fitted values recover the truth: the largest distance is "
            f"{max(z):.2g} (noise + mesh) standard errors (bound {RECOVERY_Z:g}); the "
            "error bars scale with the noise."
        )
    named = "; ".join(
        f"{r['case']} {r['field']} at noise {r['noise σ']}: {r['fitted']:.4g} "
        f"against {r['true']:.4g}, z = {zz:.3g}, "
        + ("flagged not identifiable" if r["identifiable"] != "yes" else "NOT flagged")
        for r, zz in misses
    )
    return (
        f"**{len(misses)} of {len(rows)} fitted values MISS the truth** (more than "
        f"{RECOVERY_Z:g} (noise + mesh) standard errors): {named}."
    )


def coverage(quick: bool, workers: int, seeds: int) -> tuple[list, list]:
    levels = (2,) if quick else (0, 1, 2)
    tasks = [(n, quick, lev, s) for n in ("braking", "pin") for lev in levels for s in range(seeds)]
    if not quick:  # the inverse-crime control at the smallest noise: data on the fit's mesh
        tasks += [(n, quick, 0, s, FIT_MESH) for n in ("braking", "pin") for s in range(seeds)]
    fits = run_fits(tasks, workers)
    rows = []
    keys = sorted(
        {(f["case"], f["level"], f["mesh"]) for f in fits}, key=lambda k: (k[0], -k[2], k[1])
    )
    for name, lev, mesh in keys:
        group = [f for f in fits if (f["case"], f["level"], f["mesh"]) == (name, lev, mesh)]
        c = case(name, quick)
        for p in c["fit"]:
            z = np.array([f[f"{p}_z"] for f in group])
            ok = [f for f in group if f["noise_like"]]
            rows.append(
                {
                    "case": name,
                    "noise σ": ", ".join(f"{n} {v:g}" for n, v in c["levels"][lev].items()),
                    "data mesh": mesh,
                    "field": p,
                    "seeds": len(group),
                    "inside 95 %": float(np.mean([f[f"{p}_covered"] for f in group])),
                    "inside 95 % (noise + mesh)": float(
                        np.mean([f[f"{p}_covered_total"] for f in group])
                    ),
                    "flagged not noise-like": len(group) - len(ok),
                    "inside (noise + mesh), unflagged": float(
                        np.mean([f[f"{p}_covered_total"] for f in ok])
                    )
                    if ok
                    else float("nan"),
                    "mean z": float(np.mean(z)),
                    "median |z|": float(np.median(np.abs(z))),
                    "median stderr": float(np.median([f[f"{p}_se"] for f in group])),
                    "median mesh": float(np.median([f[f"{p}_mesh"] for f in group])),
                    "mean solves": float(np.mean([f["solves"] for f in group])),
                }
            )
    return rows, fits


IDENT_PARAMS = ("lambda1", "lambda2", "lambda3", "k_wear", "gamma", "delta_w")


def identifiability(quick: bool) -> tuple[list, list, dict]:
    """The information at the true values (no fit): noise-free data on the fit's mesh with
    the σ a test would have; which fields each data set determines."""
    n, te = (10, 0.5) if quick else (20, 3.0)
    base = bm.Scene.paper_example(1).replace(n_elements=n, t_end=te, friction="switching")
    t = np.linspace(te / 100, te, 100)

    def data(scene, names, sig):
        own = "wheel_contact_temperature" in names
        sol = bm.simulate(
            scene, "ida", rtol=1e-8, fields=False, **({} if own else {"t_eval": t, "energy": False})
        )
        raw = {k: np.interp(t, sol.t, getattr(sol, k)) for k in names}
        s = {
            k: (v if not isinstance(v, str) else float(v[1:]) * np.max(np.abs(raw[k])))
            for k, v in sig.items()
        }
        return bm.Measurements(t, sigma=s, **raw)

    wheel, pin = base.replace(wheel_model="lumped"), base.replace(omega_prescribed=5.0)
    dA = data(base, ["omega"], {"omega": 0.01})
    dB = data(
        wheel,
        ["omega", "wheel_contact_temperature"],
        {"omega": 0.01, "wheel_contact_temperature": "r0.005"},
    )
    dC = data(pin, ["friction_force", "wear"], {"friction_force": 0.5, "wear": "r0.01"})
    fit = {p: None for p in IDENT_PARAMS}
    fit.update(lambda2=(0.0, 1.0), delta_w=(0.0, 0.1))
    sets = [
        ("ω alone (braking)", [(base, dA)]),
        ("ω + wheel contact temperature (braking, lumped wheel)", [(wheel, dB)]),
        ("pin-on-disc: friction force + wear (ω = 5)", [(pin, dC)]),
        ("combined: braking ω + wheel T, and the pin-on-disc test", [(wheel, dB), (pin, dC)]),
    ]
    rows, spectra = [], []
    never = set(IDENT_PARAMS)
    for label, exps in sets:
        r = bm.identify(exps, fit=fit, optimize=False)
        row = {"data": label}
        for p in IDENT_PARAMS:
            rel = r.stderr[p] / abs(r.values[p])
            row[p] = (f"{rel:.2g}" if math.isfinite(rel) else "∞") + (
                "" if r.identifiable[p] else " ✗"
            )
            if r.identifiable[p]:
                never.discard(p)
        rows.append(row)
        spectra.append(
            {
                "data": label,
                "relative singular values": " ".join(f"{s:.2g}" for s in r.singular_values),
                "below the forward runs' accuracy": ", ".join(
                    p for p in IDENT_PARAMS if "accuracy" in r.why[p]
                )
                or "none",
                "solves": r.n_solves,
                "wall s": round(r.wall_time, 1),
            }
        )
    sig = {
        "ω": "0.01",
        "wheel T": "0.5 % of its peak",
        "friction force": "0.5",
        "wear": "1 % of its final value",
    }
    return rows, spectra, {"never": sorted(never), "sigma": sig, "n": n, "t_end": te}


def fd_steps(quick: bool) -> list:
    """The forward-difference derivative of ω(t) in λ1 against the step, per rtol, for the
    exact inclusion and the regularised sign (relative L2 error against a central
    difference at rtol 1e-11)."""
    sc = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.5 if quick else 2.0)
    t = np.linspace(sc.t_end / 100, sc.t_end, 100)

    def om(fr, rtol, lam):
        sol = bm.simulate(
            sc.replace(friction=fr, lambda1=lam),
            "ida",
            rtol=rtol,
            t_eval=t,
            fields=False,
            energy=False,
        )
        return np.interp(t, sol.t, sol.omega)

    rows = []
    steps = (1e-2, 1e-4, 1e-6) if quick else (1e-2, 1e-3, 1e-4, 1e-5, 1e-6)
    rtols = (1e-6, 1e-8) if quick else (1e-6, 1e-8, 1e-10)
    for fr in ("switching", "regularised"):
        h = 1e-3 * 0.4
        ref = (om(fr, 1e-11, 0.4 + h) - om(fr, 1e-11, 0.4 - h)) / (2 * h)
        for rtol in rtols:
            base = om(fr, rtol, 0.4)
            row = {"friction": fr, "rtol": rtol}
            for s in steps:
                d = (om(fr, rtol, 0.4 * (1 + s)) - base) / (0.4 * s)
                row[f"step {s:g}"] = float(np.linalg.norm(d - ref) / np.linalg.norm(ref))
            row["best step"] = min(steps, key=lambda s: row[f"step {s:g}"])
            row["sqrt(rtol)"] = math.sqrt(rtol)
            rows.append(row)
    return rows


def scan(quick: bool, out: Path) -> dict:
    """The objective over λ1 (the other field at its true value), the regularised sign
    (ε = 1e-3) against the exact inclusion, for the braking data (ω, σ 0.01) and the
    pin-on-disc data (friction force σ 0.5, wear 5e-5), seed 0, on the fit's mesh at rtol
    1e-8: over the range, around the optimum (±1.25 %) and over ±2e-4 (the scale of the
    difference step, 1e-4)."""
    import matplotlib.pyplot as plt

    grids = {
        "wide": np.linspace(0.05, 1.0, 3 if quick else 60),
        "zoom": np.linspace(0.395, 0.405, 3 if quick else 41),
        "step": 0.4 * (1 + np.linspace(-2e-4, 2e-4, 3 if quick else 21)),
    }
    sig = {"braking": {"omega": 0.01}, "pin": {"friction_force": 0.5, "wear": 5e-5}}
    labels = {"regularised": "regularised sign (ε = 1e-3)", "switching": "exact inclusion"}
    fig, ax = plt.subplots(2, 3, figsize=(15, 8))
    stats = {}
    for row, name in enumerate(("braking", "pin")):
        c = case(name, quick)
        data = measurements(name, quick, 1, 0)
        sc = c["true"].replace(n_elements=FIT_MESH)

        def cost(fr, lam):
            sol = bm.simulate(
                sc.replace(friction=fr, lambda1=lam),
                "ida",
                rtol=1e-8,
                t_eval=data.t,
                fields=False,
                energy=False,
            )
            total = 0.0
            for n, s_n in sig[name].items():
                m = np.interp(data.t, sol.t, getattr(sol, n))
                if sol.stop_time is not None and n == "omega":
                    m[data.t > sol.t[-1]] = 0.0
                total += 0.5 * float(np.sum(((m - data[n]) / s_n) ** 2))
            return total

        for fr, st in (("regularised", "C1-"), ("switching", "C0--")):
            cv = {g: np.array([cost(fr, v) for v in x]) for g, x in grids.items()}
            for j, g in enumerate(grids):
                y = cv[g] if g == "wide" else cv[g] - cv[g].min()
                x = 1e4 * (grids[g] / 0.4 - 1.0) if g == "step" else grids[g]
                ax[row, j].plot(x, y, st, marker=".", ms=4, label=labels[fr])
            w, z, q = cv["wide"], cv["zoom"], cv["step"]
            d = np.diff(w)
            fit2 = np.polyval(np.polyfit(grids["zoom"], z, 2), grids["zoom"])
            fit1 = np.polyval(np.polyfit(grids["step"], q, 2), grids["step"])
            stats[(name, fr)] = {
                "argmin over the range": float(grids["wide"][int(np.argmin(w))]),
                "local minima on the range grid": int(np.sum((d[:-1] < 0) & (d[1:] > 0))),
                "argmin around 0.4": float(grids["zoom"][int(np.argmin(z))]),
                "minimum cost": float(min(z.min(), q.min())),
                "rise over ±1.25 %": float(z.max() - z.min()),
                "off a parabola (±1.25 %)": float(np.max(np.abs(fit2 - z))),
                "rise over ±2e-4": float(q.max() - q.min()),
                "off a parabola (±2e-4)": float(np.max(np.abs(fit1 - q))),
            }
        what = "braking ω" if name == "braking" else "pin-on-disc F + wear"
        ax[row, 0].set_yscale("log")
        ax[row, 0].set_ylabel(f"{what}: cost ½Σr²")
        ax[row, 1].set_ylabel("cost − its minimum")
        ax[row, 2].set_ylabel("cost − its minimum")
        ax[row, 2].set_xlim(-2.1, 2.1)
        for j, title in enumerate(
            (
                "over the range",
                "around the optimum (±1.25 %)",
                "at the difference step's scale (±2e-4)",
            )
        ):
            ax[row, j].set_title(f"{what}, {title}", fontsize=9)
            ax[row, j].axvline(0.0 if j == 2 else 0.4, color="0.6", lw=0.6)
            ax[row, j].set_xlabel("(λ1/0.4 − 1) × 10⁴" if j == 2 else "λ1 [scaled]")
            ax[row, j].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "identification_scan.png", dpi=100)
    plt.close(fig)
    return stats


def speed_case(quick: bool) -> tuple[float, int]:
    """The speed section's braking run: (duration, fit mesh); shorter and coarser with
    ``--quick`` (the test suite's configuration: the same fit over 0.3 s, its data
    on 20 elements)."""
    return (0.3, 10) if quick else (3.0, 20)


def speed(quick: bool) -> tuple[list, dict]:
    """A 3-parameter fit (λ1, λ2, λ3) of a 3-s braking run on 20 elements from ω and the
    wheel temperature (lumped wheel; data on 40 elements at rtol 1e-10, σ 0.01 and 0.5 % of
    the wheel temperature's peak), from a first guess 15–30 % off."""
    t_end, n_fit = speed_case(quick)
    true = bm.Scene.paper_example(1).replace(t_end=t_end, wheel_model="lumped")
    t = np.linspace(0.01 * t_end, t_end, 100)
    sol = bm.simulate(
        true.replace(n_elements=20 if quick else DATA_MESH, friction="switching"),
        "ida",
        rtol=DATA_RTOL,
        fields=False,
    )
    names = ("omega", "wheel_contact_temperature")
    clean = {n: np.interp(t, sol.t, getattr(sol, n)) for n in names}
    sig = {"omega": 0.01, "wheel_contact_temperature": 0.005 * float(np.max(clean[names[1]]))}
    rng = np.random.default_rng(7)
    data = bm.Measurements(
        t,
        sigma=sig,
        source="3-s braking run",
        **{n: v + rng.normal(0, sig[n], v.size) for n, v in clean.items()},
    )
    guess = true.replace(n_elements=n_fit, lambda1=0.34, lambda2=0.13, lambda3=0.8)
    fit = {"lambda1": (0.05, 1.0), "lambda2": (0.0, 1.0), "lambda3": (0.05, 5.0)}
    configs = (
        [(1, False, 1)] if quick else [(2, True, 1), (1, False, 3), (2, False, 3), (2, True, 3)]
    )
    rows, last = [], None
    for workers, spec, stages in configs:
        res = bm.identify(guess, data, fit=fit, workers=workers, speculative=spec, stages=stages)
        last = res
        row = {
            "workers": workers,
            "difference runs with the trial point": "yes" if spec else "no",
            "stages": stages,
            "wall s": res.wall_time,
            "forward solves": res.n_solves,
            "residual evaluations": sum(s["nfev"] for s in res.starts),
        }
        for p in fit:
            row[p] = f"{res.values[p]:.5g} ± {res.stderr[p]:.2g}"
        row["noise-like residuals"] = "yes" if res.noise_like else "NO (local minimum)"
        row["goal ≤ 60 s"] = "met" if res.wall_time <= 60 else "NOT met"
        rows.append(row)
    return rows, {"sigma": sig, "summary": last.summary(), "result": last}


def multistart(quick: bool) -> list:
    """The pin-on-disc fit from a far first guess (λ1 = 0.3, k_wear = 3e-4): the friction
    force oscillates with the stick–slip cycle, a wrong λ1 puts the cycles out of phase and
    the objective has local minima. One start on the whole data; 3 Latin-hypercube starts
    more; one start with stages = 3 (horizons 1/4, 1/2, 1)."""
    c = case("pin", quick)
    data = measurements("pin", quick, 1, 0)
    far = c["true"].replace(n_elements=FIT_MESH, lambda1=0.3, k_wear=3e-4)
    rows = []
    for k, stages in ((0, 1), (3, 1), (0, 3)):
        res = bm.identify(far, data, fit=c["fit"], workers=2, multistart=k, stages=stages)
        for j, s in enumerate(res.starts):
            rows.append(
                {
                    "multistart": k,
                    "stages": stages,
                    "start": j,
                    "from (λ1, k_wear)": ", ".join(f"{v:.3g}" for v in s["start"].values()),
                    "to": ", ".join(f"{v:.4g}" for v in s["end"].values())
                    if s["end"]
                    else "failed",
                    "cost (first weights)": s["cost"],
                    "evaluations": s["nfev"],
                }
            )
        rows.append(
            {
                "multistart": k,
                "stages": stages,
                "start": "kept",
                "from (λ1, k_wear)": "",
                "to": ", ".join(f"{res.values[p]:.4g} ± {res.stderr[p]:.2g}" for p in c["fit"]),
                "cost (first weights)": float("nan"),
                "evaluations": res.n_solves,
                "noise-like residuals": "yes" if res.noise_like else "NO",
                "wall s": res.wall_time,
            }
        )
    for r in rows:
        r.setdefault("noise-like residuals", "")
        r.setdefault("wall s", float("nan"))
    return rows


# ---------------------------------------------------------------------- report
def main(argv=None) -> dict:
    ap = parser(__doc__)
    ap.add_argument("--workers", type=int, default=2, help="processes for the seeds")
    ap.add_argument(
        "--seeds",
        type=int,
        help="noise seeds of the coverage section (default 5 with --quick, else 20)",
    )
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    quick, workers = args.quick, args.workers
    seeds = args.seeds or (5 if quick else 20)
    t0 = time.perf_counter()
    timings = {}

    def timed(name, fn, *a):
        s = time.perf_counter()
        r = fn(*a)
        timings[name] = time.perf_counter() - s
        print(f"  {name}: {timings[name]:.0f} s", flush=True)
        return r

    rec_rows, rec_fits = timed("recovery", recovery, quick, workers)
    write_csv(rec_rows, out / "identification_recovery.csv")
    cov_rows, cov_fits = timed("coverage", coverage, quick, workers, seeds)
    keys = list(dict.fromkeys(k for f in cov_fits for k in f))
    write_csv(
        [{k: f.get(k, "") for k in keys} for f in cov_fits], out / "identification_coverage.csv"
    )
    id_rows, id_spectra, id_info = timed("identifiability", identifiability, quick)
    fd_rows = timed("fd steps", fd_steps, quick)
    scan_stats = timed("scan", scan, quick, out)
    sp_rows, sp_info = timed("speed", speed, quick)
    ms_rows = [] if quick else timed("multistart", multistart, quick)
    sp_info["result"].plot_fit(out / "identification_fit.png")
    cover_all = [r["inside 95 %"] for r in cov_rows if r["data mesh"] == DATA_MESH]

    L = [
        "# Parameter identification from measurements",
        "",
        f"`validation/identification.py{' --quick' if quick else ''}`. Synthetic data on "
        f"{DATA_MESH} elements at rtol {DATA_RTOL:g}, fits on {FIT_MESH} elements (20 for the "
        "speed and identifiability sections) at the fit default rtol 1e-8 with the exact "
        'stick–slip inclusion (`friction="auto"` → `"switching"` with ida): the data are '
        "not made by the model that fits them. Forward-difference Jacobian with the relative "
        "step sqrt(rtol) = 1e-4; `scipy.optimize.least_squares` (trf, bounds) in the "
        "parameters scaled to [0, 1] by their bounds.",
        "",
        f"## 1. Recovery at {('two', 'three')[len(RECOVERY_LEVELS[quick]) - 2]} noise levels",
        "",
        "Braking run (Example 1, ω measured at 100 times, σ given): λ1, λ3 from the first "
        "guess λ1 = 0.3, λ3 = 1.5. Pin-on-disc test (ω = 5 prescribed, 1 s; friction force and "
        "wear measured, σ *estimated* from the residuals): λ1, k_wear from λ1 = 0.3, "
        "k_wear = 3e-4 with `stages=3` (horizons 1/4, 1/2, 1 of the data: section 7 shows "
        "why). One noise draw per level.",
        "",
    ]
    L += table(rec_rows, ".4g")
    L += [
        "",
        recovery_verdict(rec_rows),
        "",
        f"## 2. Coverage over {seeds} noise seeds",
        "",
        "The fraction of true values inside the reported 95 % intervals (goal 0.90–0.99): "
        "the noise's (`interval`, from (JᵀJ)⁻¹) and with the mesh part added "
        "(`interval_total`: the model on twice the elements at the optimum, "
        "`mesh_error`); the fits whose residuals were flagged not noise-like (lag-1 "
        f"autocorrelation > {idm.ACF_TOL:g}: a local minimum) counted and left out in the "
        "last coverage column; z = (fit − true)/stderr."
        + (
            ""
            if quick
            else " The rows with data mesh 10 are the inverse-crime control: data "
            "from the fit's own mesh and tolerance, so that only the noise is left."
        ),
        "",
    ]
    L += table(cov_rows, ".3g")
    cover_tot = [
        r["inside (noise + mesh), unflagged"] for r in cov_rows if r["data mesh"] == DATA_MESH
    ]
    L += [
        "",
        f"Coverage with data from the finer mesh: {min(cover_all):.2f} – "
        f"{max(cover_all):.2f} with the noise's intervals, {np.nanmin(cover_tot):.2f} – "
        f"{np.nanmax(cover_tot):.2f} with the mesh part added (unflagged fits). "
        + _coverage_text(cov_rows, quick),
        "",
        "## 3. Identifiability: which data determine which parameters",
        "",
        f"The information matrix at the true values of Example 1 ({id_info['n']} elements, "
        f"{id_info['t_end']:g} s, 100 times), σ: "
        + ", ".join(f"{k} {v}" for k, v in id_info["sigma"].items())
        + ". Cells: relative "
        "standard error stderr/|value|; ✗ = not identifiable (near-singular information, an "
        "error bar above |value|, or a Jacobian column that is the forward runs' noise: in "
        f"every series the difference quotients at steps h and {idm.CHECK_FACTOR:g}h differ "
        f"by more than {100 * idm.NOISE_TOL:.0f} % on most values).",
        "",
    ]
    L += table(id_rows)
    L += [
        "",
        "The spectrum of J·diag(|x|) (relative singular values) and the fields whose "
        "Jacobian columns are the forward runs' noise in every series:",
        "",
    ]
    L += table(id_spectra)
    L += [
        "",
        (
            "No data set here determines: "
            + ", ".join(id_info["never"])
            + (
                " — δ_w enters only through δ_w ξ ~ 1e-4 of p* in these runs, its effect on "
                "every series is below the forward runs' accuracy (rtol 1e-8)."
                if "delta_w" in id_info["never"]
                else ""
            )
            if id_info["never"]
            else "Every parameter is determined by one of the data sets."
        ),
        "k_wear is invisible in ω and the wheel temperature (the wear feeds back on p by "
        "δ_w ξ only) and well determined by the wear of a pin-on-disc test; the wheel "
        "temperature adds γ (the heat split) and sharpens λ2, λ3.",
        "",
        "## 4. The difference step against the forward tolerance",
        "",
        "Relative L2 error of the forward-difference ∂ω(t)/∂λ1 (100 times) against a "
        "central difference at rtol 1e-11, per relative step:",
        "",
    ]
    L += table(fd_rows, ".2g")
    L += [
        "",
        "Truncation grows with the step (1e-2: ~15 %), the forward runs' noise ~rtol/step "
        "below it: the best step sits near sqrt(rtol), the default (`diff_step`).",
        "",
        "## 5. The objective in one parameter",
        "",
        "![objective](identification_scan.png)",
        "",
    ]
    L += table([{"data": k[0], "friction": k[1], **v} for k, v in scan_stats.items()], ".4g")
    L += [
        "",
        _scan_text(scan_stats),
        "",
        "## 6. Speed: a 3-parameter fit of a {:g}-s braking run on {} elements".format(
            *speed_case(quick)
        ),
        "",
        "λ1, λ2, λ3 from ω and the wheel contact temperature (lumped wheel; σ "
        + ", ".join(f"{k} {v:.3g}" for k, v in sp_info["sigma"].items())
        + "), first guess "
        f"(0.34, 0.13, 0.8), true (0.4, 0.1, 1); data on {20 if quick else DATA_MESH} "
        "elements at rtol 1e-10. The "
        "machine's 2 cores are shared with other work, so wall times vary by tens of "
        "percent.",
        "",
    ]
    L += table(sp_rows, ".3g")
    L += [
        "",
        "The fit of the last speed run:",
        "",
        "```",
        sp_info["summary"],
        "```",
        "",
        "![fit](identification_fit.png)",
        "",
        "## 7. Local minima and multi-start",
        "",
    ]
    if ms_rows:
        L += [
            "The pin-on-disc fit of section 1 (σ 0.5 / 5e-5) from the far first guess "
            "λ1 = 0.3, k_wear = 3e-4: on the whole data at once, with 3 Latin-hypercube "
            "starts more, and with `stages=3`. The friction force follows the stick–slip "
            "cycle; a wrong λ1 puts the cycles out of phase and the objective has local "
            "minima (section 5). Each start's end point and cost (with the first pass's "
            "weights), then the kept fit:",
            "",
        ]
        L += table(ms_rows, ".4g")
        L += [
            "",
            "A fit stuck in a local minimum shows itself in its residuals: their lag-1 "
            "autocorrelation (in `summary()`, `residual_autocorrelation`, `noise_like`) "
            f"is far above the {idm.ACF_TOL:g} of noise.",
        ]
    else:
        L += ["(not run with --quick: it takes minutes)"]
    L += [
        "",
        "## Choices",
        "",
        "* Jacobian: forward differences, p runs per Jacobian (the base run is the "
        "residual's), in parallel with `workers`; with `speculative` (default for "
        "workers > 1) each trial point's p difference runs go with it, so an accepted step "
        "costs one round of the pool. `jacobian='sensitivities'` takes one forward-"
        "sensitivity run per Jacobian instead (`bm.sensitivities`' machinery, through the "
        "exact inclusion's switches): validation/sensitivities.md §5 fits Example 3's "
        "λ1–λ3 through stick–slip in 18 solves against these differences' 90.",
        "* The exact inclusion for the forward runs: a stick–slip run's ω(t) depends on the "
        "parameters through the switch times, which the inclusion locates as roots to the "
        "tolerance; section 5 shows the objective it gives against the regularised sign's.",
        "* σ: given per series (or per point), else estimated from the residuals at the "
        "optimum, s² = RSS/(n − p·n/N), with the weights re-estimated and the fit re-run "
        "when several series are fitted; cov = (JᵀJ)⁻¹ in the weighted form.",
        "* Discretisation: the error bars of (JᵀJ)⁻¹ are the noise's. `mesh_check` (default "
        "on) runs the model on twice the elements at the optimum and turns the difference "
        "into the move of the optimum (the same pseudo-inverse), ×4/3 for second-order "
        "convergence: `mesh_error`, `interval_total` (section 2).",
        "* Stopping: a least_squares callback ends the fit once the Gauss–Newton step left "
        f"is below {idm.STOP_STEP:g} standard errors; near the optimum the forward runs' "
        "noise otherwise makes trial steps fail until the trust region reaches xtol "
        "(measured: 36 → 20 forward solves on the braking case).",
        "* `stages`: the first 1/2^(k−1), …, 1/2 of the data's span first (sections 6, 7): "
        "a long stick–slip record has local minima a short one lacks.",
        "* Identifiability: relative singular values of J·diag(|x|) below 1e-8, error bars "
        "above |value|, and a check of each column at a 10× step (section 3): a parameter "
        "whose effect is below the forward runs' accuracy has difference quotients that "
        "are rtol/step noise, which a plain (JᵀJ)⁻¹ would read as information.",
        "",
        "Section times: "
        + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items())
        + f"; total {time.perf_counter() - t0:.0f} s.",
    ]
    (out / "identification.md").write_text("\n".join(L) + "\n")
    return {
        "recovery": rec_rows,
        "coverage": cov_rows,
        "identifiability": id_rows,
        "spectra": id_spectra,
        "never": id_info["never"],
        "fd": fd_rows,
        "scan": scan_stats,
        "speed": sp_rows,
        "multistart": ms_rows,
        "timings": timings,
    }


def _coverage_text(rows, quick) -> str:
    fine = [r for r in rows if r["data mesh"] == DATA_MESH]
    low = [r for r in fine if r["inside 95 %"] < 0.9]
    ctrl = [r for r in rows if r["data mesh"] == FIT_MESH]
    flagged = sum(r["flagged not noise-like"] for r in fine if r["field"] == "lambda1")
    text = ""
    if low:
        text += (
            "With the noise's intervals alone, below the goal: "
            + "; ".join(
                f"{r['case']} {r['field']} at σ {r['noise σ']} ({r['inside 95 %']:.2f}, mean z "
                f"{r['mean z']:+.2f}, mesh part {r['median mesh']:.2g} against stderr "
                f"{r['median stderr']:.2g})"
                for r in low
            )
            + " — a mean z away from 0 is a "
            "bias, the model error of the coarser fit mesh, which a small noise no longer "
            "hides; the mesh part of the error bar measures it. "
        )
    else:
        text += "With the noise's intervals alone every row meets the goal. "
    if flagged:
        text += (
            f"{flagged} fit(s) ended in a local minimum; each was flagged by its "
            "residuals (not noise-like). "
        )
    if ctrl:
        text += (
            "With data from the fit's own mesh (the control) the noise's intervals "
            "cover "
            + ", ".join(f"{r['case']} {r['field']} {r['inside 95 %']:.2f}" for r in ctrl)
            + "."
        )
    return text


def _scan_text(stats) -> str:
    out = []
    for name, what in (("braking", "Braking ω"), ("pin", "Pin-on-disc F + wear")):
        r, s = stats[(name, "regularised")], stats[(name, "switching")]
        out.append(
            f"{what}: over the range, {r['local minima on the range grid']} (regularised) and "
            f"{s['local minima on the range grid']} (exact) local minima on the grid. Around "
            f"the optimum the cost rises by {r['rise over ±1.25 %']:.3g} / "
            f"{s['rise over ±1.25 %']:.3g} and leaves a parabola by "
            f"{r['off a parabola (±1.25 %)']:.3g} / {s['off a parabola (±1.25 %)']:.3g}; the "
            f"minimum is at λ1 = {r['argmin around 0.4']:.4g} / {s['argmin around 0.4']:.4g} "
            f"with cost {r['minimum cost']:.4g} / {s['minimum cost']:.4g} (the data were made "
            "with the exact inclusion: the regularised model's extra cost is its O(ε) model "
            "error). At the difference step's scale the cost changes by "
            f"{r['rise over ±2e-4']:.3g} / {s['rise over ±2e-4']:.3g} and leaves a parabola by "
            f"{r['off a parabola (±2e-4)']:.2g} / {s['off a parabola (±2e-4)']:.2g}."
        )
    return " ".join(out)


if __name__ == "__main__":
    main()
