"""Braking design (issue 27): schedules, the known optimum, constraint handling, resume, the
Pareto front against its closed form, robust quantiles, bad input, and the CLI.

The rigid-beam limit with constant friction (λ2 = λ3 = 0, no heating, c² large) has closed
forms: J dω/dt = −h μ p, the frictional power μ p h ω. With p ≤ p_max and the power ≤ P_max
the fastest stop is bang-bang, T* = J(ω0² − ω_c²)/(2 P_max) + J(ω_c − ω_stop)/(h μ p_max),
ω_c = P_max/(μ h p_max); with a constant p, T* = J(ω0 − ω_stop)/(h μ p) and the peak power
μ p h ω0, so on the front of (T*, peak power) T* · P = J ω0 (ω0 − ω_stop).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import brake_mol as bm

pytest.importorskip("cma")

J, H, MU, W0, WS = 1.0, 0.1, 0.4, 10.0, 0.001
P_MAX, POWER = 100.0, 20.0


def rigid(**kw) -> bm.Scene:
    base = dict(
        c2=1e6, gamma=0.0, alpha=0.0, delta_w=0.0, lambda2=0.0, lambda3=0.0, n_elements=4,
        t_end=20.0,
    )  # fmt: skip
    base.update(kw)
    return bm.Scene(**base)


def bang_bang_stop_time() -> float:
    wc = POWER / (MU * H * P_MAX)
    return J * (W0**2 - wc**2) / (2 * POWER) + J * (wc - WS) / (H * MU * P_MAX)


# -- schedules -----------------------------------------------------------------------------
def test_schedule_repairs_into_bounds_rate_limit_and_hold():
    s = bm.Schedule(knots=5, bounds=(10.0, 100.0), horizon=4.0, rate_limit=20.0)
    v = s.repair([0.0, 100.0, 100.0, 100.0, 200.0])
    assert v[0] == 10.0  # clipped into the bounds
    assert np.all(np.abs(np.diff(v)) <= 20.0 * 1.0 + 1e-12)  # knots 1 apart
    assert np.allclose(v, [10.0, 30.0, 50.0, 70.0, 90.0])
    held = bm.Schedule(knots=4, bounds=(0.0, 100.0), horizon=3.0, rate_limit=30.0, hold=0.0)
    assert held.free == 3
    w = held.repair([100.0, 100.0, 100.0])
    assert w[-1] == 0.0 and np.allclose(w, [90.0, 60.0, 30.0, 0.0])  # back from the hold


def test_a_schedule_is_a_table_a_scene_runs_and_writes():
    s = bm.Schedule(knots=3, bounds=(0.0, 200.0), horizon=2.0, values=[50.0, 150.0, 100.0])
    scene = bm.Scene.paper_example(1).replace(p_star=s, n_elements=4, t_end=0.5)
    assert isinstance(scene.p_star, bm.PiecewiseLinear)
    assert np.allclose(
        scene.p_star_at(np.array([0.0, 0.5, 1.0, 3.0])), [50, 100, 150, 100]
    )  # knots at 0, 1, 2
    back = bm.Scene.from_toml_text(scene.to_toml())
    assert np.allclose(back.p_star.t, s.t) and np.allclose(back.p_star.values, s.values)
    sol = bm.simulate(scene, fields=False)
    assert np.isfinite(sol.omega[-1])


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: bm.Schedule(knots=1, bounds=(0, 1), horizon=1), "K >= 2"),
        (lambda: bm.Schedule(knots=3, bounds=(5, 1), horizon=1), "0 <= lo < hi"),
        (lambda: bm.Schedule(knots=3, bounds=(0, 1), horizon=-1), "horizon = -1"),
        (lambda: bm.Schedule(knots=3, bounds=(0, 1), horizon=1, hold=2), "hold = 2"),
        (lambda: bm.Schedule(knots=3, bounds=(0, 1), horizon=1, rate_limit=0), "rate_limit"),
    ],
)
def test_bad_schedules_are_refused_in_one_line(call, match):
    with pytest.raises(bm.SceneError, match=match) as info:
        call()
    assert "\n" not in str(info.value)


def test_bad_design_input_is_refused_in_one_line():
    s = bm.Schedule(knots=3, bounds=(0.0, 100.0), horizon=2.5)
    for kw, match in (
        (dict(minimize="peak"), "objective: 'peak'"),
        (dict(subject_to={"max:temperture": ("<=", 1)}), "no series 'temperture'"),
        (dict(vary={"p_star": s, "gamma": (0.5, 1.5)}), r"outside the field's valid range"),
        (dict(vary={"lambda1": s}), "vary p_star with it"),
        (dict(vary={"n_elements": (4, 8)}), "cannot vary"),
        (dict(subject_to={"wear": ("<", 1)}), r"\('<=', limit\)"),
        (dict(method="bfgs"), "method = 'bfgs'"),
        (dict(budget=5), "budget = 5"),
        (dict(population=64, budget=20), "more than budget"),
    ):
        args = dict(vary={"p_star": s}, minimize="stop_time", budget=20, progress=False)
        args.update(kw)
        with pytest.raises(bm.SceneError, match=match) as info:
            bm.design(rigid(), **args)
        assert "\n" not in str(info.value), kw


# -- the known optimum ---------------------------------------------------------------------
@pytest.mark.reference
def test_design_finds_the_bang_bang_optimum_of_the_rigid_beam():
    """Feasible, never below the closed form beyond its error bar (no schedule beats the
    bang-bang one), and within 3.5 % of it with 4 knots and 300 runs: 4 knots over 2.5 can
    come no closer than about 2.5 % (an independent ODE solve, knot by knot: 2.57 %; the
    design gives 2.5–2.8 % over seeds 0–3; the validation's 6 knots reach < 1 %). Its first
    knot is where the closed form starts, P_max/(μ h ω0), and its last at p_max."""
    T = bang_bang_stop_time()
    s = bm.Schedule(knots=4, bounds=(0.0, P_MAX), horizon=2.5)
    best = bm.design(
        rigid(), {"p_star": s}, "stop_time", {"max_frictional_power": ("<=", POWER)},
        budget=300, seed=0, progress=False,
    )  # fmt: skip
    assert best.feasible and best.verified
    got, err = best.outputs["stop_time"], best.errors["stop_time"]
    assert got >= T - 3 * err - 1e-4
    assert (got - T) / T < 0.035, best.summary()
    c = best.constraints[0]
    assert c["value"] <= POWER and c["margin"] >= 0 and c["holds"]
    p0 = POWER / (MU * H * W0)
    assert abs(best.schedule.values[0] - p0) / p0 < 0.05
    assert best.schedule.values[-1] > 0.95 * P_MAX
    sol = bm.simulate(best.scene, fields=False)
    assert np.max(sol.frictional_power) <= POWER * (1 + 1e-3)  # the scene replays it


# -- limits --------------------------------------------------------------------------------
def test_an_infeasible_start_ends_feasible():
    s = bm.Schedule(knots=3, bounds=(0.0, P_MAX), horizon=2.5, values=[P_MAX] * 3)
    best = bm.design(
        rigid(), {"p_star": s}, "stop_time", {"max_frictional_power": ("<=", POWER)},
        budget=80, seed=1, progress=False,
    )  # fmt: skip
    first = best.history[0]
    assert first["violation"] > 0  # the start: p = 100 at ω0 gives 40 > 20
    assert best.feasible and best.outputs["max_frictional_power"] <= POWER
    _explains_itself(best.plot())


def _explains_itself(fig):
    """Titled, labelled, legible (brake_mol.figure_checks, issue 25)."""
    import matplotlib.pyplot as plt

    from brake_mol.figure_checks import figure_problems

    try:
        assert figure_problems(fig) == []
    finally:
        plt.close(fig)


def test_a_limit_no_schedule_meets_is_reported_infeasible_with_the_least_violation():
    """p* >= 60 gives at least μ·60·h·ω0 = 24 at t = 0: no schedule meets 20. The least
    violation is (24 − 20)/20 = 0.2, with the first knot at its lower bound."""
    s = bm.Schedule(knots=3, bounds=(60.0, P_MAX), horizon=2.5)
    best = bm.design(
        rigid(), {"p_star": s}, "stop_time", {"max_frictional_power": ("<=", POWER)},
        budget=60, seed=0, progress=False,
    )  # fmt: skip
    assert not best.feasible
    assert best.violation == pytest.approx(0.2, rel=2e-3)
    assert best.schedule.values[0] == pytest.approx(60.0, rel=1e-3)
    assert not best.constraints[0]["holds"]
    assert "least violation" in best.note and "INFEASIBLE" in best.summary()


# -- resume --------------------------------------------------------------------------------
def test_a_cut_design_file_resumes_to_the_same_design(tmp_path):
    s = bm.Schedule(knots=3, bounds=(0.0, P_MAX), horizon=2.5)
    args = (rigid(), {"p_star": s}, "stop_time", {"max_frictional_power": ("<=", POWER)})
    kw = dict(budget=48, seed=3, progress=False)
    whole = bm.design(*args, **kw)
    out = tmp_path / "d.csv"
    bm.design(*args, out=out, **kw)
    lines = out.read_text().splitlines()
    head, rows = lines[:4], lines[4:]
    assert len(rows) >= len(whole.history) - 1
    out.write_text("\n".join(head + rows[:20]) + "\n" + rows[20][:7])  # cut mid-line
    again = bm.design(*args, out=out, **kw)
    # each ask is computed, read from the file, or a repeat of an x asked before (a search
    # can ask for one twice: how often depends on the search's path, not the file)
    for r in (whole, again):
        m = r.meta
        assert m["computed"] + m["from_file"] + m["repeated"] == len(r.history)
    assert whole.meta["from_file"] == 0
    assert again.meta["from_file"] == 20
    assert again.meta["repeated"] == whole.meta["repeated"]
    assert again.meta["computed"] == whole.meta["computed"] - 20
    assert np.array_equal(again.x, whole.x)
    assert again.outputs["stop_time"] == whole.outputs["stop_time"]
    more = bm.design(*args, out=out, **dict(kw, budget=64))  # a larger budget continues
    assert more.meta["from_file"] >= whole.meta["computed"]
    assert more.outputs["stop_time"] <= whole.outputs["stop_time"]
    other = (rigid(J=2.0), *args[1:])
    with pytest.raises(bm.SceneError, match="a file of another design"):
        bm.design(*other, out=out, **kw)


# -- the Pareto front ----------------------------------------------------------------------
@pytest.mark.reference
def test_pareto_front_of_constant_force_follows_its_closed_form(tmp_path):
    pytest.importorskip("pymoo")
    front = bm.pareto(
        rigid(), {"p_star": (20.0, 100.0)}, ("stop_time", "max_frictional_power"),
        population=8, generations=4, seed=0, progress=False,
    )  # fmt: skip
    T, P = front.outputs["stop_time"], front.outputs["max_frictional_power"]
    assert len(front) >= 4
    assert np.allclose(T * P, J * W0 * (W0 - WS), rtol=2e-4)  # T* · P on the front
    F = np.c_[T, P]
    for i in range(len(F)):  # no point dominates another
        assert not np.any(np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1))
    assert front.reproduced.all()
    _explains_itself(front.plot())
    assert np.all(front.errors["stop_time"] < 1e-3)
    again = bm.pareto(  # its file resumes: every run read back, the same front
        rigid(), {"p_star": (20.0, 100.0)}, ("stop_time", "max_frictional_power"),
        population=8, generations=4, seed=0, progress=False, out=tmp_path / "f.csv",
    )  # fmt: skip
    resumed = bm.pareto(
        rigid(), {"p_star": (20.0, 100.0)}, ("stop_time", "max_frictional_power"),
        population=8, generations=4, seed=0, progress=False, out=tmp_path / "f.csv",
    )  # fmt: skip
    m = again.meta
    assert m["computed"] + m["from_file"] + m["repeated"] == len(again.history)
    assert resumed.meta["computed"] == 0 and resumed.meta["from_file"] == m["computed"]
    assert resumed.meta["repeated"] == m["repeated"]
    assert np.array_equal(resumed.x, front.x) and np.array_equal(again.x, front.x)
    xr = pytest.importorskip("xarray")
    path = front.to_netcdf(tmp_path / "front.nc")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert np.allclose(ds["stop_time"].values, T)
        assert ds.attrs["objectives"] == "stop_time, max_frictional_power"


def test_pareto_needs_two_or_three_objectives():
    pytest.importorskip("pymoo")
    with pytest.raises(bm.SceneError, match="two or three"):
        bm.pareto(rigid(), {"p_star": (20.0, 100.0)}, ("stop_time",), progress=False)


# -- robust design -------------------------------------------------------------------------
def test_robust_objective_is_the_quantile_over_the_same_parameter_points():
    """Each candidate's T* is the 0.9 quantile over the same 8 draws of λ1: at the optimum
    p = p_max it is the quantile of the closed form J(ω0 − ω_stop)/(h λ1 p_max) at them."""
    from scipy import stats

    from brake_mol.design.problem import make_problem
    from brake_mol.design.robust import robust_points

    robust = {"inputs": {"lambda1": stats.uniform(0.3, 0.2)}, "quantile": 0.9, "n": 8}
    best = bm.design(
        rigid(), {"p_star": (50.0, P_MAX)}, "stop_time", robust=robust, budget=24,
        population=8, progress=False,
    )  # fmt: skip
    p = best.values["p_star"]
    problem = make_problem(rigid(), {"p_star": (50.0, P_MAX)}, ("stop_time",), None, "t")
    _, pts, q, _ = robust_points(problem, robust, "t")
    closed = np.quantile(J * (W0 - WS) / (H * pts[:, 0] * p), q)
    assert best.outputs["stop_time"] == pytest.approx(closed, rel=1e-4)
    assert p > 0.9 * P_MAX


def test_robust_design_under_a_fit_draws_from_its_covariance():
    """``robust={"fit": fit}`` draws the fitted parameters from N(θ̂, C + diag(mesh²)):
    the points' mean and spread follow the fit's (Sobol points, 64 of them)."""
    from types import SimpleNamespace

    from scipy import stats

    from brake_mol.design.problem import make_problem
    from brake_mol.design.robust import robust_points

    fit = SimpleNamespace(
        names=["lambda1"], values={"lambda1": 0.4}, stderr={"lambda1": 0.01},
        identifiable={"lambda1": True}, mesh_error={"lambda1": 0.0075},
        covariance=np.array([[1e-4]]),
    )  # fmt: skip
    problem = make_problem(rigid(), {"p_star": (50.0, P_MAX)}, ("stop_time",), None, "t")
    names, pts, q, sides = robust_points(problem, {"fit": fit, "n": 64}, "t")
    assert names == ("lambda1",) and q == 0.9 and sides == ("high",)
    assert np.mean(pts) == pytest.approx(0.4, abs=2e-4)
    assert np.std(pts) == pytest.approx(math.hypot(0.01, 0.0075), rel=0.05)
    fit.identifiable = {"lambda1": False}
    with pytest.raises(bm.SceneError, match="not identifiable"):
        robust_points(problem, {"fit": fit}, "t")
    with pytest.raises(bm.SceneError, match="both designed"):
        robust_points(
            make_problem(rigid(), {"lambda1": (0.3, 0.5)}, ("stop_time",), None, "t"),
            {"inputs": {"lambda1": stats.uniform(0.3, 0.1)}}, "t",
        )  # fmt: skip


def test_stick_phases_is_an_output_of_the_exact_inclusion():
    from scipy import stats

    from brake_mol.solvers import stop_time_run

    scene = bm.Scene.paper_example(3).replace(n_elements=4, p_star=100.0)
    res = bm.propagate(
        scene, {"p_star": stats.uniform(99.0, 2.0)}, ("stop_time", "stick_phases"), n=2,
        progress=False,
    )  # fmt: skip
    for p, k in zip(res.inputs[:, 0], res.outputs["stick_phases"]):
        run = stop_time_run(scene.replace(p_star=float(p)), "ida")
        assert k == run.stats["stick_phases"] and k >= 1
    with pytest.raises(bm.SceneError, match="stick phases of the exact inclusion"):
        bm.design(
            scene.replace(friction="regularised"), {"p_star": (50.0, 150.0)},
            subject_to={"stick_phases": ("<=", 3)}, budget=10, progress=False,
        )  # fmt: skip


# -- the CLI -------------------------------------------------------------------------------
def test_cli_design_runs_a_design_file_and_refuses_a_bad_one(tmp_path, capsys):
    from brake_mol.cli.main import main
    from brake_mol.design.files import BUILTIN

    f = tmp_path / "d.toml"
    f.write_text(BUILTIN["rigid-power"][1].replace("knots = 6", "knots = 3"))
    assert (
        main(["design", str(f), "--budget", "30", "--quiet", "--csv", str(tmp_path / "d.csv")]) == 0
    )
    out = capsys.readouterr().out
    assert "design (cmaes" in out and "max_frictional_power <= 20" in out
    bad = tmp_path / "bad.toml"
    bad.write_text("[scene\nexample = 3")
    assert main(["design", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "not valid TOML" in err and len(err.strip().splitlines()) == 1
    bad.write_text(BUILTIN["rigid-power"][1] + "\n[extra]\nx = 1\n")
    assert main(["design", str(bad)]) == 2
    assert "unknown key(s) ['extra']" in capsys.readouterr().err
    assert main(["design", "example3-limits", "--show"]) == 0
    assert "[subject_to]" in capsys.readouterr().out


def test_every_builtin_design_file_loads():
    from brake_mol.design.files import BUILTIN
    from brake_mol.design.problem import make_problem
    from brake_mol.design.toml_io import load_design_file

    for name in BUILTIN:
        kind = "pareto" if "front" in name else "design"
        kw = load_design_file(name, kind)
        objs = kw.get("objectives", (kw.get("minimize"),))
        make_problem(kw["scene"], kw["vary"], objs, kw["subject_to"], name)
    assert math.isclose(bang_bang_stop_time(), 3.12475, rel_tol=1e-6)


def test_the_gradient_polish_lands_on_a_binding_limit():
    """A constant force on a stiff beam with heat (quasi-static, no stick–slip: T* and the
    peak are smooth in p*), the stop minimised within the peak tip temperature that p* = 100
    gives: the optimum is p* = 100, on the limit. SLSQP on the sensitivities' gradients
    lands there (to the verification's rounding) in a few sensitivity runs; the compass
    search, on the same budget, stops short of it."""
    sc = rigid(gamma=0.5)
    peak = bm.simulate(
        bm.solvers.stop_time_scene(sc.replace(p_star=100.0), "ida"), fields=False, rtol=1e-10
    ).tip_temperature.max()
    out = {}
    for polish in ("compass", "gradient"):
        out[polish] = bm.design(
            sc, {"p_star": (20.0, 400.0)}, "stop_time", {"max_tip_temperature": ("<=", peak)},
            budget=40, seed=0, progress=False, polish=polish,
        )  # fmt: skip
    g, c = out["gradient"], out["compass"]
    assert g.feasible and c.feasible
    assert g.values["p_star"] == pytest.approx(100.0, rel=2e-4)
    assert g.outputs["stop_time"] < c.outputs["stop_time"]
    info = g.meta["gradient_polish"]
    assert info["sensitivity_runs"] <= 10 and "success" in info["message"]
    with pytest.raises(bm.SceneError, match="polish='gradient'.*max_frictional_power"):
        bm.design(sc, {"p_star": (20.0, 400.0)}, "stop_time",
                  {"max_frictional_power": ("<=", 1.0)}, polish="gradient")  # fmt: skip
