"""Derivatives of every answer (issue 39): forward sensitivities against closed forms and
converged central differences, and what they cost against the value alone.

1. the rigid brake (quasi-static beam, constant μ, no feedback): dT*/dλ1 = −T*/λ1,
   dT*/dp* = −T*/p*, dT*/dJ = T*/J, dT*/dω0 = T*/(ω0 − ω_stop);
2. every derivative of T*, the peak tip temperature and the wear against central
   differences (Richardson-extrapolated at two steps; the heat mesh held fixed) on Example 2
   (the quasi-static beam auto picks), the worked physical brake in SI, Example 3 at
   p* = 300 through stick–slip (the full beam, regularised sign, 10 elements) and the car
   pad of validation/beam_models.py (the modal beam auto picks, in SI): the distance
   against the stated error (the tolerance part: a companion at rtol/10, and the error
   test's floor);
3. the cost of the value and its gradient in 3 parameters against the value alone and
   against central differences (7 solves), min of repeated runs, ratios in the same run;
4. work-precision of dT*/dp* on Example 2: the error against a tight reference vs wall
   time, sensitivities at rtol 1e-5 … 1e-10 beside central differences at the same
   tolerances (step h = 1e-3 and h = rtol^(1/3)).

Writes sensitivities.md, sensitivities.csv and sensitivities_work_precision.png.

    python validation/sensitivities.py [--quick] [--outdir DIR]
"""

from __future__ import annotations

import csv
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import numpy as np  # noqa: E402
from _common import parser, table  # noqa: E402
from physical_brake import BRAKE  # noqa: E402

import brake_mol as bm  # noqa: E402
from brake_mol.analysis.model_choice import heat_mesh  # noqa: E402
from brake_mol.derivatives.parameters import parameters  # noqa: E402
from brake_mol.derivatives.run import forward_run, resolved_scene  # noqa: E402

OUTPUTS = ("stop_time", "peak_tip_temperature", "wear")


def best_of(f, k: int):
    ts, out = [], None
    for _ in range(k):
        t0 = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t0)
    return min(ts), out


# ---------------------------------------------------------------------- 1. closed forms
def closed_forms() -> list[dict]:
    sc = bm.Scene.paper_example(2).replace(
        beam_model="quasi-static", lambda2=0.0, lambda3=0.0, alpha=0.0, d=0.0,
        wear_feedback=False,
    )  # fmt: skip
    s = bm.sensitivities(sc, "stop_time", ("lambda1", "p_star", "J", "omega0"), rtol=1e-8)
    T = s.values["stop_time"]
    exact = {
        "lambda1": ("−T*/λ1", -T / sc.lambda1),
        "p_star": ("−T*/p*", -T / sc.p_star),
        "J": ("T*/J", T / sc.J),
        "omega0": ("T*/(ω0 − ω_stop)", T / (sc.omega0 - sc.stop_omega)),
    }
    return [
        dict(
            wrt=k,
            closed_form=f,
            exact=v,
            sensitivity=s.derivative("stop_time", k),
            rel_error=abs(s.derivative("stop_time", k) / v - 1.0),
        )
        for k, (f, v) in exact.items()
    ]


# ---------------------------------------------------------------------- 2. differences
def differences(scene, names, model, *, physical, steps, rtol):
    """Richardson-extrapolated central differences at two steps h (each from h and h/2):
    {name: {output: (value, error = the two extrapolations' distance)}}."""
    heat = heat_mesh(scene) if model in ("quasi-static", "modal") else None
    out = {}
    for name in names:
        v = scene.physical.values[name] if physical else getattr(scene, name)

        def central(h, name=name, v=v):
            sides = []
            for sign in (1, -1):
                x = v * (1 + sign * h)
                sc = scene.with_physical(**{name: x}) if physical else scene.replace(**{name: x})
                sides.append(forward_run(sc, [], OUTPUTS, model=model, rtol=rtol, heat=heat))
            return {
                o: (sides[0]["values"][o] - sides[1]["values"][o]) / (2 * h * v) for o in OUTPUTS
            }

        rich = []
        for h in steps:
            a, b = central(h), central(h / 2)
            rich.append({o: (4 * b[o] - a[o]) / 3 for o in OUTPUTS})
        out[name] = {o: (rich[1][o], abs(rich[1][o] - rich[0][o])) for o in OUTPUTS}
    return out


def agreement(label, scene, names, *, physical=False, steps=(1e-2, 4e-3), rtol_fd=1e-10,
              rtol=1e-7) -> list[dict]:  # fmt: skip
    sc, model, _, _ = resolved_scene(scene)
    s = bm.sensitivities(sc, OUTPUTS, names, rtol=rtol)
    fd = differences(sc, names, model, physical=physical, steps=steps, rtol=rtol_fd)
    rows = []
    for name in names:
        for o in OUTPUTS:
            ref, e_fd = fd[name][o]
            d, e = s.derivative(o, name), s.error(o, name)
            rows.append(
                dict(
                    scene=label,
                    output=o,
                    wrt=name,
                    unit=_unit(s, o, name),
                    sensitivity=d,
                    stated_error=e,
                    differences=ref,
                    differences_error=e_fd,
                    distance=abs(d - ref),
                    within=bool(abs(d - ref) <= e + e_fd),
                    elasticity=s.elasticity(o, name),
                )
            )
    return rows


def _unit(s, o, name):
    from brake_mol.derivatives.result import per_unit

    return per_unit(s.output_units[o], s.parameter_units[name]) or "scaled"


# ---------------------------------------------------------------------- 3. cost
def cost(label, scene, names, k: int) -> dict:
    sc, model, _, _ = resolved_scene(scene)
    rtol = 1e-7
    # interleaved pairs (the machine's speed drifts): the ratio is the median of the pairs'
    # ratios, the times the minima
    tv, tg = [], []
    for _ in range(k):
        a, _T = best_of(lambda: bm.stopping_time(sc, rtol=rtol), 1)
        b, s = best_of(lambda: bm.sensitivities(sc, "stop_time", names, rtol=rtol, error=False), 1)
        tv.append(a)
        tg.append(b)
    t_value, t_grad = min(tv), min(tg)
    ratio = float(np.median(np.array(tg) / np.array(tv)))
    t_err, _ = best_of(lambda: bm.sensitivities(sc, "stop_time", names, rtol=rtol), max(1, k // 2))
    pars = parameters(sc, names)

    def central():
        out = [bm.stopping_time(sc, rtol=rtol)]
        for p in pars:
            for x in (p.value + p.step * 1e2, p.value - p.step * 1e2):  # h = 1e-3 θ̂
                c = (
                    sc.with_physical(**{p.name: x})
                    if p.kind == "physical"
                    else sc.replace(**{p.name: x})
                )
                out.append(bm.stopping_time(c, rtol=rtol))
        return out

    t_fd, _ = best_of(central, max(1, k // 2))
    return dict(
        scene=label,
        model=model,
        parameters=len(names),
        value_s=t_value,
        value_and_gradient_s=t_grad,
        ratio=ratio,
        with_error_bars_s=t_err,
        central_differences_s=t_fd,
        fd_ratio=t_fd / t_value,
        repeats=k,
        steps=s.stats["steps"],
        unknowns=s.stats["unknowns"],
    )


# ---------------------------------------------------------------------- 4. work-precision
def work_precision(rtols, k: int) -> tuple[list[dict], float]:
    sc, model, _, _ = resolved_scene(bm.Scene.paper_example(2))
    pars = parameters(sc, ("p_star",))
    ref = forward_run(sc, pars, ("stop_time",), model=model, rtol=1e-11)["derivatives"][
        "stop_time"
    ][0]
    heat = heat_mesh(sc)
    rows = []
    for rt in rtols:
        t, r = best_of(lambda rt=rt: forward_run(sc, pars, ("stop_time",), model=model, rtol=rt), k)
        d = float(r["derivatives"]["stop_time"][0])
        rows.append(dict(method="sensitivities", rtol=rt, h=math.nan, wall_s=t,
                         derivative=d, rel_error=abs(d / ref - 1)))  # fmt: skip
        for label, h in (("central h=1e-3", 1e-3), ("central h=rtol^(1/3)", rt ** (1 / 3))):

            def fd(rt=rt, h=h):
                a = forward_run(sc.replace(p_star=sc.p_star * (1 + h)), [], ("stop_time",),
                                model=model, rtol=rt, heat=heat)  # fmt: skip
                b = forward_run(sc.replace(p_star=sc.p_star * (1 - h)), [], ("stop_time",),
                                model=model, rtol=rt, heat=heat)  # fmt: skip
                return (a["values"]["stop_time"] - b["values"]["stop_time"]) / (2 * h * sc.p_star)

            t, d = best_of(fd, k)
            rows.append(dict(method=label, rtol=rt, h=h, wall_s=t, derivative=d,
                             rel_error=abs(d / ref - 1)))  # fmt: skip
    return rows, float(ref)


def plot(path, rows):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for method, mark in (("sensitivities", "o-"), ("central h=1e-3", "s--"),
                         ("central h=rtol^(1/3)", "^:")):  # fmt: skip
        rr = [r for r in rows if r["method"] == method]
        ax.loglog([r["wall_s"] for r in rr], [max(r["rel_error"], 1e-16) for r in rr], mark,
                  label=method)  # fmt: skip
        for r in rr:
            ax.annotate(f"{r['rtol']:.0e}", (r["wall_s"], max(r["rel_error"], 1e-16)),
                        fontsize=6, alpha=0.6)  # fmt: skip
    ax.set_xlabel("wall time (s, min of repeats)")
    ax.set_ylabel("relative error of dT*/dp*")
    ax.set_title("Example 2 (quasi-static beam): dT*/dp*, error vs cost")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def fits(quick: bool) -> list[dict]:
    """λ1, λ2, λ3 of Example 3 from 2 s of ω and the tip temperature (the tip sticks and
    slips throughout: the exact inclusion): data on 40 elements at rtol 1e-10, σ 0.01 and
    0.5 % of the temperature's peak, the fit on 10 elements from a guess 15–30 % off, by
    the sensitivities' Jacobian and by forward differences."""
    import warnings

    true = bm.Scene.paper_example(3).replace(t_end=1.0 if quick else 2.0)
    t = np.linspace(0.01 * true.t_end, true.t_end, 100)
    sol = bm.simulate(
        true.replace(n_elements=20 if quick else 40, friction="switching"),
        "ida",
        rtol=1e-10,
        t_eval=t,
        fields=False,
        energy=False,
    )
    clean = {n: np.interp(t, sol.t, getattr(sol, n)) for n in ("omega", "tip_temperature")}
    sig = {"omega": 0.01, "tip_temperature": 0.005 * float(np.max(clean["tip_temperature"]))}
    rng = np.random.default_rng(7)
    data = bm.Measurements(
        t,
        sigma=sig,
        source="Example 3",
        **{n: v + rng.normal(0, sig[n], v.size) for n, v in clean.items()},
    )
    guess = true.replace(n_elements=10, lambda1=0.34, lambda2=0.13, lambda3=0.8)
    fit = {"lambda1": (0.05, 1.0), "lambda2": (0.0, 1.0), "lambda3": (0.05, 5.0)}
    rows = []
    for jac in ("sensitivities", "differences"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = bm.identify(guess, data, fit=fit, jacobian=jac, mesh_check=False)
        row = {"jacobian": jac, "friction": r.scene.friction, "model solves": r.n_solves,
               "wall s": r.wall_time}  # fmt: skip
        for p in fit:
            row[p] = f"{r.values[p]:.5g} ± {r.stderr[p]:.2g}"
        rows.append(row)
    return rows


def main(argv=None) -> dict:
    ap = parser(__doc__)
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    q = args.quick
    k = 1 if q else 7
    t0 = time.perf_counter()
    forms = closed_forms()
    ex3 = bm.Scene.paper_example(3).replace(
        p_star=300.0, n_elements=4 if q else 10, beam_model="full", friction="regularised"
    )
    brake = bm.Scene.from_physical(**BRAKE)
    agree = agreement("Example 2", bm.Scene.paper_example(2), ("p_star", "lambda1", "J"))
    costs = [cost("Example 2", bm.Scene.paper_example(2), ("p_star", "lambda1", "J"), k)]
    if not q:  # (the test suite checks these two in tests/test_sensitivities.py)
        agree += agreement("worked brake (SI)", brake, ("force", "wheel_mass", "conductivity"),
                           physical=True)  # fmt: skip
        agree += agreement(
            f"Example 3, p*=300, {ex3.n_elements} el.",
            ex3,
            ("p_star", "lambda1", "J"),
            steps=(8e-5, 4e-5),
            rtol_fd=1e-12,
        )
        # the exact inclusion: the sensitivities jump at every stick ⇄ slip switch
        exact = ex3.replace(friction="switching")
        for label, scene, names in (
            (f"Example 3, p*=300, {ex3.n_elements} el., exact inclusion", exact,
             ("p_star", "lambda1", "J")),
            ("Example 3, p*=300, modal (4 modes), exact inclusion",
             exact.replace(beam_model="modal", beam_modes=4), ("p_star",)),
            ("Example 1, 10 el., exact inclusion",
             bm.Scene.paper_example(1).replace(n_elements=10, friction="switching"),
             ("p_star", "J")),
        ):  # fmt: skip
            agree += agreement(label, scene, names, steps=(4e-4, 2e-4), rtol_fd=1e-11)
        from beam_models import PAD

        pad = bm.Scene.from_physical(**PAD)
        agree += agreement("car pad (SI, modal)", pad, ("force",), physical=True, rtol_fd=1e-10)
        costs += [
            cost("worked brake (SI)", brake, ("force", "wheel_mass", "lambda1"), k),
        ] + [
            cost(f"Example 3, p*=300, {ex3.n_elements} el.{tail}", scene,
                 ("p_star", "lambda1", "J"), max(1, k // 3))
            for tail, scene in (("", ex3), (", exact inclusion", exact))
        ]  # fmt: skip
    fit_rows = [] if q else fits(q)  # (tests/test_sensitivities.py fits through stick–slip)
    wp, ref = work_precision((1e-5, 1e-7) if q else (1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10), k)
    plot(out / "sensitivities_work_precision.png", wp)
    with open(out / "sensitivities.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(agree[0]))
        w.writeheader()
        w.writerows(agree)
    n_in = sum(r["within"] for r in agree)
    lines = [
        "# Derivatives of every answer: forward sensitivities",
        "",
        f"`validation/sensitivities.py{' --quick' if q else ''}`. `bm.sensitivities` appends "
        "the sensitivity equations F_y s + F_y' s' + θ̂ F_θ = 0 to the DAE and solves them "
        "with the state by IDA (a block-diagonal Newton matrix from the analytic Jacobian, "
        "SuperLU_MT on its pattern; F_θ differenced from perturbed systems' residuals in one "
        "compiled call); dT*/dθ from the root ω = ω_stop, the peak's by the envelope "
        "theorem at the root θ_tip' = 0, the wear's at the stop. With the exact inclusion "
        "every stick ⇄ slip switch is a root too: its time moves with θ, dτ/dθ = −(g_y s + "
        "g_y' s' + g_θ)/ġ, and the sensitivities jump there, s⁺ = s⁻ + (ẏ⁻ − ẏ⁺) dτ/dθ "
        "(the saltation of a hybrid system; `brake_mol/derivatives/switches.py`). "
        "The official SUNDIALS "
        "bindings (`sundials4py`, IDAS) do not install here: no distribution for this "
        "platform on the package index.",
        "",
        "## 1. The rigid brake's closed forms",
        "",
        "The quasi-static beam with constant μ (λ2 = λ3 = 0), no thermal expansion, no wear "
        "feedback, d = 0: T* = J(ω0 − ω_stop)/(h λ1 p*). rtol 1e-8.",
        "",
        *table(forms, ".10g"),
        "",
        "## 2. Against converged central differences",
        "",
        "Central differences of the outputs (runs of the same model on the same heat mesh: "
        "the derivatives are the discretised model's), Richardson-extrapolated from h and "
        "h/2 at two steps; `differences_error` is the two extrapolations' distance. The "
        "sensitivities at rtol 1e-7 with their stated error (the companion at 1e-8; through "
        "stick–slip a second at 1e-9, the bar the larger difference). "
        f"**{n_in} of {len(agree)} within** `stated_error + differences_error`.",
        "",
        *table(agree, ".8g"),
        "",
        "## 3. Cost: the value and its gradient against the value alone",
        "",
        f"Wall times, min of {k} runs (Example 3: fewer), rtol 1e-7, the same model; "
        "`ratio` the median over interleaved pairs of gradient run / value run: "
        "`value_s` a stop-time query (`bm.stopping_time`), `value_and_gradient_s` "
        "`bm.sensitivities(..., error=False)` in 3 parameters, `with_error_bars_s` with its "
        "companion at rtol/10, `central_differences_s` the 7 stop-time queries of central "
        "differences.",
        "",
        *table(costs, ".4g"),
        "",
        "The quasi-static beam's gradient costs less than twice the value: the state's "
        "error test holds with about as many steps, the sensitivities' residuals are one "
        "compiled call and the block-diagonal LU grows linearly with the parameters. "
        "Through stick–slip (Example 3) it does not: the sensitivities swing at every "
        "stick ⇄ slip transition of the regularised sign and their error test asks for "
        "about twice the steps; still fewer solves' worth than central differences, whose "
        "steps there must be ~1e-5 of θ (larger ones cross the switches' non-smoothness) "
        "at rtol ~1e-11. The exact inclusion's switches are roots and restarts, their "
        "jumps a few linear solves each: its gradient costs what its switching run costs "
        "times the same factor. Its derivatives are not the regularised sign's: dT*/dp* on "
        "Example 3 (10 elements) is 0.03362 with the exact inclusion, 0.02938 with ε = 1e-3 "
        "(13 % less: the smoothing slips through every stick phase).",
        "",
        "## 4. Work-precision: dT*/dp* on Example 2",
        "",
        f"Error against the sensitivity at rtol 1e-11 ({ref:.12g}), wall time min of {k}. "
        "Central differences at h = 1e-3 level off at their truncation error; at "
        "h = rtol^(1/3) they trade truncation against the runs' tolerance noise (each "
        "difference is two solves, the sensitivity one run of the augmented DAE).",
        "",
        "![work-precision](sensitivities_work_precision.png)",
        "",
        *table(wp, ".4g"),
        "",
        "## 5. Use: a fit through stick–slip",
        "",
        "`bm.identify(..., jacobian=...)`: λ1, λ2, λ3 (true 0.4, 0.1, 1) of Example 3 from "
        f"{'1' if q else '2'} s of ω and the tip temperature, 100 times each (σ 0.01 and "
        "0.5 % of the temperature's peak; data on a finer mesh at rtol 1e-10, the fit on 10 "
        "elements from λ = 0.34, 0.13, 0.8). The tip sticks and slips throughout: "
        "`friction='auto'` is the exact inclusion, and the sensitivities' Jacobian goes "
        "through its switches; the differences' is p + 1 runs per Jacobian. `model solves` "
        "counts forward runs (a sensitivity run is one).",
        "",
        *(table(fit_rows, ".4g") if fit_rows else ["(not run with --quick)"]),
        "",
        "## What is not here",
        "",
        "* the wheel temperature (no output here); a grazing switch (a phase end tangent "
        "to the flow, where the switch time has no derivative: refused with advice);",
        "* the error bar is the tolerance part: the mesh's and the model's parts of the "
        "values are `bm.error_bars`'. Through stick–slip the error does not fall steadily "
        "with the tolerance: with one companion (rtol 1e-7 against 1e-8) Example 3's "
        "derivatives were up to 10× outside their bars (the two runs agreed by chance, both "
        "~2e-5 off), hence the second companion there.",
        "",
        f"Total {time.perf_counter() - t0:.0f} s.",
    ]
    (out / "sensitivities.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {out / 'sensitivities.md'}")
    return dict(closed_forms=forms, agreement=agree, cost=costs, work_precision=wp, fits=fit_rows)


if __name__ == "__main__":
    main()
