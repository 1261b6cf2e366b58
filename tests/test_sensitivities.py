"""Forward sensitivities (issue 39): closed forms of the rigid brake, converged central
differences (Richardson in the step, a tight tolerance) on Example 2, on the worked physical
brake in SI and on Example 3 (p* = 300) through stick–slip, and the API's refusals."""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.derivatives.run import resolved_scene
from brake_mol.errors import SceneError

OUTPUTS = ("stop_time", "peak_tip_temperature", "wear")


def rigid_scene():
    """The quasi-static beam with constant μ and no feedback: T* = J(ω0 − ω_stop)/(h λ1 p*)."""
    return bm.Scene.paper_example(2).replace(
        beam_model="quasi-static", lambda2=0.0, lambda3=0.0, alpha=0.0, d=0.0,
        wear_feedback=False,
    )  # fmt: skip


def test_rigid_brake_closed_forms():
    sc = rigid_scene()
    s = bm.sensitivities(sc, "stop_time", ("lambda1", "p_star", "J", "omega0"), rtol=1e-8)
    T = s.values["stop_time"]
    assert T == pytest.approx(sc.J * (sc.omega0 - sc.stop_omega) / (sc.h * sc.lambda1 * sc.p_star),
                              rel=1e-8)  # fmt: skip
    exact = {
        "lambda1": -T / sc.lambda1,
        "p_star": -T / sc.p_star,
        "J": T / sc.J,
        "omega0": T / (sc.omega0 - sc.stop_omega),
    }
    for name, d in exact.items():
        assert s.derivative("stop_time", name) == pytest.approx(d, rel=1e-6), name
    assert s.elasticity("stop_time", "p_star") == pytest.approx(-1.0, rel=1e-6)
    # delta method: σ_T = |dT/dp*| σ_p for one spread
    assert s.delta_method({"p_star": 0.1})["stop_time"] == pytest.approx(0.1 * T / sc.p_star)


def _differences(scene, names, model, *, physical=False, steps=(1e-2, 4e-3), rtol=1e-11):
    """Central differences of the outputs on a fixed heat mesh, Richardson-extrapolated at
    two steps (validation/sensitivities.py's ``differences``): {name: {output: (value, its
    error = the two extrapolations' distance)}}."""
    from conftest import load_validation

    bench = load_validation("sensitivities")
    return bench.differences(scene, names, model, physical=physical, steps=steps, rtol=rtol)


def _agree(s, fd, bar=1e-5):
    for name, per in fd.items():
        for o, (ref, err) in per.items():
            d, e = s.derivative(o, name), s.error(o, name)
            assert abs(d - ref) <= e + err + 1e-12 * abs(ref), (o, name, d, ref, e, err)
            # and the bar is small: the elasticity's error below ``bar``
            y = s.values[o] - s.offsets[o]
            assert e * abs(s.parameter_values[name]) <= bar * abs(y), (o, name, "bar", e)


def test_example2_agrees_with_central_differences():
    sc, model, _, _ = resolved_scene(bm.Scene.paper_example(2))
    assert model == "quasi-static"
    names = ("p_star", "lambda1", "J")
    s = bm.sensitivities(sc, OUTPUTS, names)
    assert s.model == "quasi-static"
    _agree(s, _differences(sc, names, model, rtol=1e-10))


def test_worked_physical_brake_in_si():
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))
    from physical_brake import BRAKE

    scene = bm.Scene.from_physical(**BRAKE)
    names = ("force", "wheel_mass", "conductivity")
    s = bm.sensitivities(scene, OUTPUTS, names)
    assert s.output_units["stop_time"] == "s" and s.parameter_units["force"] == "N"
    sc, model, _, _ = resolved_scene(scene)
    _agree(s, _differences(sc, names, model, physical=True))
    # SI: T* in s; a nearly rigid brake: T* ∝ J/(μ h P): elasticities near −1, +1
    assert s.values["stop_time"] == pytest.approx(1.6566, rel=1e-3)
    assert s.elasticity("stop_time", "force") == pytest.approx(-1.0, abs=0.01)
    assert s.elasticity("stop_time", "wheel_mass") == pytest.approx(1.0, abs=0.01)
    assert "s/N" in s.summary()


def test_example3_through_stick_slip_agrees_with_central_differences():
    """The full beam, regularised sign, p* = 300: the tip sticks and slips; more force, a
    later stop (the force elasticity of T* is positive)."""
    scene = bm.Scene.paper_example(3).replace(
        p_star=300.0, n_elements=4, beam_model="full", friction="regularised"
    )
    sc, model, _, note = resolved_scene(scene)
    assert model == "full" and note == ""
    s = bm.sensitivities(sc, OUTPUTS, ("p_star",), rtol=1e-7)
    assert s.stats["peaks"] >= 2  # several maxima of the tip temperature: stick–slip
    fd = _differences(sc, ("p_star",), model, steps=(8e-5, 4e-5), rtol=1e-10)
    # stick–slip amplifies the tolerance's error: the bar is 1e-3 of the elasticity (seen:
    # 5.5e-5 and, with the oldest allowed libraries, 3.3e-4; the differences' own: 2.5e-4)
    _agree(s, fd, bar=1e-3)
    assert s.elasticity("stop_time", "p_star") > 2.0


@pytest.mark.reference
@pytest.mark.slow(seconds=13)
@pytest.mark.parametrize("model", ["full", "modal"])
def test_the_exact_inclusion_s_switches_carry_the_sensitivities(model):
    """Example 3 at p* = 300 with the exact inclusion: nine stick ⇄ slip switches, five
    stick phases. The switch times move with p* and λ1 and the sensitivities jump there
    (their saltation): every derivative within its error of central differences of the
    switching runs. Without the jump (dτ/dθ = 0) dT*/dp* comes out −25.75 on the full beam
    (FD: 0.034125); the regularised sign's own is 0.02974: ε's smoothing is 13 % of it."""
    beam = dict(beam_model="modal", beam_modes=4, n_elements=10) if model == "modal" else {}
    beam = {"beam_model": "full", "n_elements": 4, **beam}
    scene = bm.Scene.paper_example(3).replace(p_star=300.0, friction="switching", **beam)
    sc, resolved, _, note = resolved_scene(scene)
    assert resolved == model and sc.friction == "switching" and note == ""
    wrt = ("p_star", "lambda1") if model == "full" else ("p_star",)
    s = bm.sensitivities(sc, OUTPUTS, wrt, rtol=1e-7)
    assert s.stats["switches"] == 9 and s.stats["stick_phases"] == 5
    fd = _differences(sc, wrt, model, steps=(4e-4, 2e-4), rtol=1e-11)
    _agree(s, fd, bar=2e-3 if model == "full" else 5e-3)
    assert s.derivative("stop_time", "p_star") == pytest.approx(
        0.034125, rel=2e-3 if model == "full" else 3e-2
    )


def test_values_agree_with_stopping_time():
    """The forward run's T* is the stop-time query's, within the tolerance error."""
    sc = bm.Scene.paper_example(2)
    s = bm.sensitivities(sc, "stop_time", "p_star", rtol=1e-8)
    T = bm.stopping_time(sc, rtol=1e-9)
    assert abs(s.values["stop_time"] - T) <= 1e-6 * T


def test_result_tables_and_lookup():
    s = bm.sensitivities(rigid_scene(), ("stop_time", "wear"), ("p_star", "lambda2"), error=False)
    rows = s.rows()
    assert len(rows) == 4 and {r["wrt"] for r in rows} == {"p_star", "lambda2"}
    assert math.isnan(s.error("stop_time", "p_star"))
    assert math.isnan(s.elasticity("stop_time", "lambda2"))  # λ2 = 0: no relative change
    assert s.derivative("stop_time", "lambda2") > 0  # μ falls with λ2 > 0: a later stop
    with pytest.raises(SceneError, match="was not asked"):
        s.derivative("peak_tip_temperature", "p_star")
    with pytest.raises(SceneError, match="was not asked"):
        s.derivative("stop_time", "J")
    with pytest.raises(SceneError, match="std"):
        s.delta_method({"J": 1.0})


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(wrt=("lambda9",)), "unknown scene field 'lambda9'"),
        (dict(wrt=("p_star", "p_star")), "given twice"),
        (dict(wrt=("n_elements",)), "not a real number"),
        (dict(wrt=()), "no parameter"),
        (dict(outputs=("T*",)), "unknown output"),
        (dict(rtol=1.0), "rtol"),
    ],
)
def test_bad_input_is_named(kwargs, match):
    with pytest.raises(SceneError, match=match):
        bm.sensitivities(bm.Scene.paper_example(2), **kwargs)


def test_refusals_say_why():
    with pytest.raises(SceneError, match="prescribed speed"):
        bm.sensitivities(bm.Scene.paper_example(2).replace(omega_prescribed=5.0))
    with pytest.raises(SceneError, match="p_star"):
        bm.sensitivities(
            bm.Scene.paper_example(2).replace(p_star=bm.PiecewiseLinear([0, 1], [10, 10])),
            wrt="p_star",
        )
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))
    from physical_brake import BRAKE

    scene = bm.Scene.from_physical(**BRAKE)
    with pytest.raises(SceneError, match="inertia.*not given.*wheel_mass"):
        bm.sensitivities(scene, wrt="inertia")


def test_cli_prints_the_table(tmp_path, capsys):
    from brake_mol.cli.main import main

    out = tmp_path / "s.csv"
    rc = main(["sensitivities", "example2", "--wrt", "p_star,J", "--outputs", "stop_time",
               "--no-error", "--csv", str(out)])  # fmt: skip
    assert rc == 0
    text = capsys.readouterr().out
    assert "d/d p_star" in text and "elasticity" in text
    lines = out.read_text().splitlines()
    assert len(lines) == 3 and lines[0].startswith("output,wrt,value")
    assert np.isfinite(float(lines[1].split(",")[8]))
    rc = main(["sensitivities", "example2", "--wrt", "lambda9"])
    assert rc == 2
    assert "lambda9" in capsys.readouterr().err


def _fits_both_ways(guess, data, fit):
    """The fit with the sensitivities' Jacobian and with forward differences."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return tuple(
            bm.identify(guess, data, fit=fit, jacobian=jac, mesh_check=False)
            for jac in ("sensitivities", "differences")
        )


def test_identify_with_sensitivities_reaches_the_same_fit_in_fewer_solves():
    """A 3-parameter fit (λ1, λ2, λ3 from ω and the tip temperature, Example 2 on the
    quasi-static beam): the sensitivities' Jacobian reaches the differences' optimum within
    a tenth of its error bars, with the same error bars, in ≥ 3× fewer model solves."""

    sc = bm.Scene.paper_example(2).replace(beam_model="quasi-static")
    t = np.linspace(0.0, 450.0, 60)
    sol = bm.simulate(sc.replace(t_end=460.0, heat_elements=80), "ida", rtol=1e-10, t_eval=t,
                      fields=False, energy=False)  # fmt: skip
    data = bm.Measurements.from_solution(
        sol, ["omega", "tip_temperature"], t=t, noise={"omega": 0.05, "tip_temperature": 2e-3},
        seed=1,
    )  # fmt: skip
    guess = sc.replace(lambda1=0.3, lambda2=0.05, lambda3=0.7, t_end=460.0)
    fit = {"lambda1": (0.1, 1.0), "lambda2": (0.01, 1.0), "lambda3": (0.1, 5.0)}
    s, d = _fits_both_ways(guess, data, fit)
    for name in fit:
        assert abs(s.values[name] - d.values[name]) < 0.1 * d.stderr[name], name
        assert s.stderr[name] == pytest.approx(d.stderr[name], rel=0.01), name
        assert abs(s.values[name] - getattr(sc, name)) < 3 * s.stderr[name], name  # truth
    assert 3 * s.n_solves <= d.n_solves


def test_identify_sensitivities_through_stick_slip():
    """λ1 of Example 1 from its ω record with the exact inclusion (the tip sticks and slips
    throughout): the fit on the sensitivities through the switches lands on the fit by
    differences, with the same error bar, in fewer solves."""
    data = bm.Measurements.example("example1-omega")
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=2.0)  # the exact inclusion
    fit = {"lambda1": (0.05, 1.0)}
    s, d = _fits_both_ways(scene, data, fit)
    assert s.scene.friction == "switching"
    assert abs(s.values["lambda1"] - d.values["lambda1"]) < 0.1 * d.stderr["lambda1"]
    assert s.stderr["lambda1"] == pytest.approx(d.stderr["lambda1"], rel=0.02)
    assert s.n_solves < d.n_solves


def test_identify_sensitivities_refuse_what_they_cannot_differentiate():
    from brake_mol.derivatives.series import series_sensitivities

    data = bm.Measurements.example("example1-omega")
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=2.0)  # the exact inclusion
    with pytest.raises(SceneError, match="jacobian"):
        bm.identify(scene, data, fit={"lambda1": (0.05, 1.0)}, jacobian="adjoint")
    # a series whose formula the friction mode changes (0 while stuck)
    sc = scene.replace(friction="switching")
    with pytest.raises(SceneError, match="frictional_power.*friction mode"):
        series_sensitivities(sc, ("frictional_power",), ("lambda1",), [0.5, 1.0], rtol=1e-6)


def test_first_order_propagation():
    """The delta method: the rigid brake's σ_T = T* √((σ_p/p*)² + (σ_λ/λ1)²) exactly, the
    variance shares, and on Example 2 the spread of 32 Sobol samples."""
    import scipy.stats as st

    sc = rigid_scene()
    inputs = {"p_star": st.norm(10.0, 0.2), "lambda1": st.norm(0.4, 0.004)}
    fo = bm.propagate(sc, inputs, ("stop_time", "end:wear"), sampling="first-order", rtol=1e-8)
    T = fo.mean["stop_time"]
    assert fo.std["stop_time"] == pytest.approx(T * math.hypot(0.02, 0.01), rel=1e-6)
    assert fo.shares["stop_time"]["p_star"] == pytest.approx(0.8, rel=1e-6)
    assert "shares" in fo.summary()
    ex2 = bm.Scene.paper_example(2).replace(t_end=600.0)
    inputs = {"p_star": st.norm(10.0, 0.3)}
    fo = bm.propagate(ex2, inputs, ("stop_time", "max:tip_temperature"), sampling="first-order")
    pr = bm.propagate(ex2, inputs, ("stop_time", "max:tip_temperature"), n=32, progress=False)
    for o in fo.std:
        assert fo.std[o] == pytest.approx(pr.stats(o)["std"], rel=0.1), o
    with pytest.raises(SceneError, match="first-order.*slip"):
        bm.propagate(ex2, inputs, ("max:slip",), sampling="first-order")


def test_difference_linearisation_matches_the_analytic_one():
    """The modal beam's Jacobian access (differences on its band, F_y s + F_y' s' along
    (s, s')) against the full beam's analytic one, on the full beam itself."""
    from brake_mol.derivatives.linearisation import _Differences, _Sparse
    from brake_mol.solvers.ida import IDASystem

    sc = bm.Scene.paper_example(3).replace(n_elements=6, friction="regularised")
    system = IDASystem(sc, energy=False)
    y, yp = system.initial_state()
    rng = np.random.default_rng(3)
    y = y + 1e-3 * rng.standard_normal(y.size)
    y[0] = sc.omega0
    system.bandwidth = max(system.layout.bandwidths)
    system.size = system.layout.size
    exact, diff = _Sparse(system), _Differences(system)
    A = exact.to_matrix(exact.newton(0.0, y, yp, 7.0)).toarray()
    P = diff.pattern
    import scipy.sparse as sparse

    D = sparse.csc_matrix((diff.newton(0.0, y, yp, 7.0), P.indices, P.indptr), shape=P.shape)
    assert np.max(np.abs(D.toarray() - A)) <= 1e-6 * np.max(np.abs(A))
    S, SP = rng.standard_normal((2, y.size)), rng.standard_normal((2, y.size))
    B = exact.newton(0.0, y, yp, 1.0) - exact.newton(0.0, y, yp, 0.0)
    out_e, out_d, tmp = np.zeros_like(S), np.zeros_like(S), np.zeros_like(S)
    exact.sensitivity_residual(0.0, y, yp, S, SP, B, out_e, tmp)
    diff.sensitivity_residual(0.0, y, yp, S, SP, B, out_d, tmp)
    assert np.max(np.abs(out_d - out_e)) <= 1e-6 * np.max(np.abs(out_e))


def test_a_wheel_that_does_not_stop_says_so():
    sc = rigid_scene().replace(p_star=0.0, t_end=5.0)
    with pytest.warns(bm.NoStopWarning, match="did not stop"):
        s = bm.sensitivities(sc, ("stop_time", "wear"), "lambda1", error=False)
    assert math.isnan(s.values["stop_time"]) and "did not stop" in s.note
    assert s.values["wear"] == 0.0


def test_progress_reports_each_run():
    from brake_mol.progress import Progress

    class Lines(Progress):
        def __init__(self):
            super().__init__(None)
            self.seen = []

        def update(self, t, omega, steps):
            self.seen.append((t, omega))

    rep = Lines()
    s = bm.sensitivities(bm.Scene.paper_example(2), "stop_time", "p_star", progress=rep)
    ts = [t for t, _ in rep.seen]
    assert len(ts) >= 100 and max(ts) == pytest.approx(s.values["stop_time"], rel=1e-6)
    with pytest.raises(SceneError, match="progress"):
        bm.sensitivities(bm.Scene.paper_example(2), progress="yes")


def test_stopping_time_estimate_with_its_gradient():
    sc = rigid_scene()
    est = bm.stopping_time_estimate(sc, gradient=("p_star", "J"))
    g = est.gradient
    assert g.derivative("stop_time", "p_star") == pytest.approx(-est.value / sc.p_star, rel=1e-6)
    assert g.derivative("stop_time", "J") == pytest.approx(est.value / sc.J, rel=1e-6)
    assert bm.stopping_time_estimate(sc).gradient is None


@pytest.mark.reference
def test_the_jump_at_a_stick_keeps_the_graded_heat_mesh_s_sensitivities():
    """The car pad on the modal beam (its graded heat mesh: tip elements 1e-7 of the wheel's
    inertia in F_y'): in the first stick phase (t = 0.2, after the switch at 0.088) the
    sensitivities of the tip temperature, its integral and ω to p* against central
    differences of the switching runs (before: the heat rows were taken for algebraic ones
    and the tip temperature's came out +0.27 against −0.92)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from test_beam_models import PAD

    from brake_mol.derivatives.parameters import parameters
    from brake_mol.derivatives.run import forward_run

    pad = bm.Scene.from_physical(**PAD)
    sc, model, _, _ = resolved_scene(pad)
    assert model == "modal" and sc.friction == "switching"
    t = np.array([0.2])
    pars = parameters(sc, ("p_star",))
    run = forward_run(sc, pars, (), model=model, rtol=1e-10, t_eval=t)
    assert run["stats"]["switches"] == 1  # in the first stick phase
    base, n = run["systems"][0], run["stats"]["state_unknowns"]
    S = run["states"][-1][1][n:] / pars[0].scale
    sides = []
    for sign in (1, -1):
        other = sc.replace(p_star=sc.p_star * (1 + sign * 5e-5))
        r = forward_run(other, [], (), model=model, rtol=1e-11, t_eval=t, heat=base.heat)
        sides.append(r["states"][-1][1][:n])
    fd = (sides[0] - sides[1]) / (2 * 5e-5 * sc.p_star)
    for i in (int(base.ith[0]), int(base.iq[0]), 0):  # θ_0, ∫θ, ω
        assert S[i] == pytest.approx(fd[i], rel=1e-4), i
