"""Model no more than a scene needs (issue 38): the quasi-static beam against closed forms and
the full model within its stated error, its heat on a graded mesh at the stated order, and
what ``beam_model = "auto"`` picks, and why, on the paper's examples and real brakes."""

import math

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.analysis.model_choice import choose, needs, quasi_static_error
from brake_mol.fem import HeatFEM
from brake_mol.fem.graded_heat import GradedHeatFEM, graded_nodes
from brake_mol.solvers import stop_time_run

#: the steel pin of issue 37 (handbook steel), 200 N at 3 m/s, μ = 0.35, undamped
PIN = dict(
    youngs_modulus=210e9, density=7850.0, length=0.1, width=0.01, height=0.01,
    conductivity=50.0, heat_capacity=460.0, inertia=0.02, wheel_radius=0.15,
    wheel_thickness=0.02, wheel_density=7850.0, wheel_conductivity=50.0,
    wheel_heat_capacity=460.0, arm=0.03, force=200.0, omega0=100.0, lambda1=0.35,
)  # fmt: skip
#: a car-pad-like brake (issue 38): a 60 mm friction-composite pad on a disc, 5 kN
PAD = dict(
    youngs_modulus=2e9, density=2500.0, length=0.06, width=0.05, height=0.012,
    loss_factor=0.05, conductivity=1.0, heat_capacity=1000.0, inertia=1.0,
    wheel_radius=0.15, wheel_thickness=0.02, wheel_density=7200.0, wheel_conductivity=50.0,
    wheel_heat_capacity=500.0, arm=0.12, force=5000.0, omega0=100.0, lambda1=0.4,
)  # fmt: skip


def test_the_graded_heat_mesh_is_the_uniform_one_when_uniform():
    uni, gr = HeatFEM(8), GradedHeatFEM(tuple(np.linspace(0, 1, 9)))
    for a in ("mass_band", "stiffness_band", "integral_weights"):
        assert np.allclose(getattr(uni, a), getattr(gr, a), rtol=1e-14, atol=1e-15), a
    assert np.allclose(uni.clamp_coefficients, gr.clamp_coefficients, rtol=1e-14)
    x = graded_nodes(30, 1e-3)
    assert x[0] == 0 and x[-1] == 1 and x[1] == pytest.approx(1e-3)
    r = np.diff(x)[1:] / np.diff(x)[:-1]
    assert np.allclose(r, r[0]) and r[0] > 1
    g = GradedHeatFEM(tuple(x))
    assert g.integral_weights.sum() + g.clamp_coefficients[2] == pytest.approx(1.0, rel=1e-14)


@pytest.mark.reference
def test_the_quasi_static_rigid_closed_form_in_si():
    """Constant μ, no heating feedback, no expansion, no wear: T* = J (ω0 − ω_stop)/(h μ P),
    in seconds, to 1e-6 (the quasi-static beam has the tip at rest in the slip)."""
    s = bm.Scene.from_physical(**PIN, loss_factor=1e-3, beam_model="quasi-static")
    T = bm.stopping_time(s, rtol=1e-8) * s.physical.scales().time
    w_stop = s.stop_omega / s.physical.scales().time
    assert T == pytest.approx(0.02 * (100.0 - w_stop) / (0.03 * 0.35 * 200.0), rel=1e-6)


@pytest.mark.reference
def test_the_tip_temperature_of_a_steel_pin_against_the_semi_infinite_rod():
    """A constant frictional flux (a driven wheel, constant μ, no expansion) into a steel
    pin: θ(0, t) = 2 q √(t/(π ρ c κ)), 62.35 K at 0.5 s, met to 1 % at the default meshes
    (20 uniform elements were 9 % low); the graded heat mesh converges at second order."""
    s = bm.Scene.from_physical(**PIN)
    s = s.replace(omega_prescribed=s.omega0)
    sc = s.physical.scales()
    exact = 2 * 0.5 * 0.35 * 200 * 3 / 1e-4 * math.sqrt(0.5 / (math.pi * 7850 * 460 * 50))
    assert exact == pytest.approx(62.35, abs=0.01)

    def tip_at_half(scene):
        sol = bm.simulate(scene, rtol=1e-9, fields=False, t_eval=np.linspace(0, 1 / sc.time, 201))
        return np.interp(0.5 / sc.time, sol.t, sol.tip_temperature) * sc.temperature, sol

    default, sol = tip_at_half(s)
    assert sol.model == "quasi-static" and "average out" in sol.model_reason
    assert abs(default - exact) < 0.01 * exact
    errors = [abs(tip_at_half(s.replace(heat_elements=n))[0] - exact) for n in (10, 20, 40, 80)]
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((order > 1.8) & (order < 2.2)), order


@pytest.mark.reference
@pytest.mark.slow(seconds=10)
def test_quasi_static_and_full_agree_within_the_stated_error():
    """Example 2 with a lighter wheel (J = 0.05: a stop of ~21 time units, 120 first
    periods, sliding stable throughout): T*, the peak tip temperature and the wear of the
    quasi-static beam against the full model, within the quasi-static error bound 2 δ/S."""
    scene = bm.Scene.paper_example(2).replace(J=0.05, n_elements=20)
    assert choose(scene, "stop-time")[0] == "quasi-static"
    bound = quasi_static_error(scene)
    runs = {}
    for m in ("full", "quasi-static"):
        T = bm.stopping_time(scene.replace(beam_model=m, friction="switching"), rtol=1e-10)
        sol = bm.simulate(
            scene.replace(beam_model=m, friction="switching", t_end=T), rtol=1e-10, fields=False
        )
        runs[m] = (T, sol.tip_temperature.max(), sol.wear[-1])
    (Tf, thf, xf), (Tq, thq, xq) = runs["full"], runs["quasi-static"]
    assert abs(Tq - Tf) <= bound * Tf
    assert abs(xq - xf) <= bound * xf
    assert abs(thq - thf) <= bound * thf + 1e-3 * thf  # + the heat meshes' difference
    assert abs(Tq - Tf) > 1e-3 * bound * Tf  # the bound is a bound, not a far guess


@pytest.mark.reference
def test_auto_picks_by_the_scales_and_says_why():
    """Examples 1, 3 and 4 slide unstably: the full model, so their stop-time numbers are
    today's; Example 2 slides stably with 2400 first periods per stop: quasi-static; the
    steel pin: quasi-static; the car pad's applied force flings the soft tip past the
    wheel's speed: the modal beam. A scaled scene's time series keeps the full model."""
    for k in (1, 3, 4):
        model, why = choose(bm.Scene.paper_example(k), "stop-time")
        assert model == "full" and "unstable at the start" in why
    model, why = choose(bm.Scene.paper_example(2), "stop-time")
    assert model == "quasi-static" and "2.41e+03 periods" in why
    assert choose(bm.Scene.paper_example(2), "series")[0] == "full"
    pin = bm.Scene.from_physical(**PIN)
    assert choose(pin, "series")[0] == "quasi-static"
    assert choose(pin, "fields")[0] == "full"
    pad = bm.Scene.from_physical(**PAD)
    model, why = choose(pad, "stop-time")
    assert model == "modal" and "flings the tip" in why and "4 lowest" in why
    assert needs(pad)["ring"] > 1.0  # the ring's tip velocity outruns the wheel
    # the model and its reason travel with the answer
    sol = bm.simulate(bm.Scene.paper_example(3).replace(n_elements=10, t_end=0.2))
    assert sol.model == "full"
    est = bm.stopping_time_estimate(bm.Scene.paper_example(2).replace(n_elements=10))
    assert est.model == "quasi-static" and est.components["model"] > 0
    assert est.error == pytest.approx(sum(est.components.values()))
    assert "[quasi-static beam]" in str(est)


def test_the_quasi_static_beam_refuses_what_it_cannot_do():
    s = bm.Scene.paper_example(2).replace(n_elements=10, beam_model="quasi-static")
    with pytest.raises(bm.SceneError, match="runs with method 'ida'"):
        bm.simulate(s, "cvode")
    with pytest.raises(bm.SceneError, match="runs with method 'ida'"):
        bm.simulate(s, "paper")
    with pytest.raises(bm.SceneError, match="monolithic"):
        bm.simulate(s.replace(wheel_model="field", R=0.25), wheel_coupling="monolithic")
    # auto with a method that solves the full beam only: the full beam, said so
    sol = bm.simulate(bm.Scene.from_physical(**PIN, n_elements=4, t_end=1e-4), "cvode")
    assert sol.model == "full" and "full beam only" in sol.model_reason


@pytest.mark.reference
def test_a_quasi_static_solution_reads_back_with_its_model(tmp_path):
    s = bm.Scene.paper_example(2).replace(n_elements=10, beam_model="quasi-static")
    sol = bm.simulate(s, rtol=1e-8)
    assert sol.stats["heat_elements"] == 40
    assert sol.displacement.shape[1] == 11 and sol.temperature.shape[1] == 11
    # the static shape: u(x) = u(0)(2 − 3x + x³)/2, zero at the clamp
    x = sol.x
    assert np.allclose(sol.displacement[-1], sol.tip_displacement[-1] * (2 - 3 * x + x**3) / 2)
    sol.to_csv(tmp_path / "qs.csv")
    back = bm.load_solution(tmp_path / "qs.csv")
    assert back.model == "quasi-static" and back.model_reason == sol.model_reason
    # the energy balance holds up to the spring's energy, stored and lost in its
    # Kelvin–Voigt lag (the tip's neglected velocity: the model's own error)
    put_in = 0.5 * s.J * (s.omega0**2 - sol.omega[-1] ** 2)
    m, spring = sol.relative_energy_mismatch(), sol.energy["strain"][-1] / put_in
    assert spring <= m <= 3 * spring and m < 1e-3


@pytest.mark.reference
def test_the_modal_beam_converges_to_the_full_one_through_stick_slip():
    """Example 3 at p* = 300 (five stick phases): the modal beam with 2, 4, 8 fixed-tip
    modes against the full beam on the same uniform heat mesh: the same phase sequence, and
    T* closing in on the full model's as the modes grow; its stop-time estimate measures its
    truncation with twice the modes."""
    base = bm.Scene.paper_example(3).replace(p_star=300.0, n_elements=20, heat_elements=20)
    full = stop_time_run(base.replace(beam_model="full"), rtol=1e-9)
    gaps = []
    for k in (2, 4, 8):
        sol = stop_time_run(base.replace(beam_model="modal", beam_modes=k), rtol=1e-9)
        assert sol.model == "modal" and sol.stats["beam_modes"] == k
        assert sol.stats["stick_phases"] == full.stats["stick_phases"] == 5
        gaps.append(abs(sol.stop_time - full.stop_time) / full.stop_time)
    assert gaps[2] < gaps[0] and gaps[2] < 2e-5, gaps
    est = bm.stopping_time_estimate(base.replace(beam_model="modal", beam_modes=4))
    assert est.model == "modal" and [r["label"] for r in est.runs][-1] == "model"
    assert abs(est.value - full.stop_time) <= est.error


@pytest.mark.reference
def test_the_car_pad_on_the_modal_beam_agrees_with_the_full_one():
    """The soft pad's stick–slip start (the ring of the step-applied force outruns the
    wheel): the modal beam of auto against the full beam on 200 elements, to 1e-7."""
    pad = bm.Scene.from_physical(**PAD, n_elements=200)
    modal = stop_time_run(pad)
    full = stop_time_run(pad.replace(beam_model="full"))
    assert modal.model == "modal"
    assert modal.stop_time == pytest.approx(full.stop_time, rel=1e-7)
    # the start's stick phases are tens of µs long, and whether the ring touches the
    # surface once more is decided at the rounding level (seen: 3 against 2 in one run of
    # the parallel suite out of three): their number agrees within one
    assert abs(modal.stats["stick_phases"] - full.stats["stick_phases"]) <= 1


@pytest.mark.reference
@pytest.mark.slow(seconds=6)
def test_every_output_s_error_bar_covers_its_true_error():
    """bm.error_bars: T*, the peak tip temperature and the wear of a quasi-static, a modal
    and a full (regularised) run, each bar covering the distance to a fine, tight full
    reference (Example 2 with J = 0.05; Example 3 at p* = 300 through its stick–slip)."""
    ex2 = bm.Scene.paper_example(2).replace(J=0.05, friction="switching", t_end=30.0)
    ex3 = bm.Scene.paper_example(3).replace(p_star=300.0, t_end=10.0)
    cases = [
        (ex2, ex2.replace(beam_model="quasi-static", n_elements=10), "quasi-static"),
        (
            ex3.replace(friction="switching"),
            ex3.replace(beam_model="modal", beam_modes=4, friction="switching", n_elements=10),
            "modal",
        ),  # fmt: skip
        (ex3.replace(friction="switching"), ex3.replace(beam_model="full", n_elements=10), "full"),
    ]
    for ref_scene, scene, model in cases:
        # 60 elements: the full beam's heat shares its mesh, and on 30 the reference's own
        # peak temperature was 6e-4 off (more than the modal run's bar, 5e-4)
        ref = bm.simulate(ref_scene.replace(beam_model="full", n_elements=60), rtol=1e-9,
                          fields=False)  # fmt: skip
        truth = {"stop_time": ref.stop_time, "peak_tip_temperature": ref.tip_temperature.max(),
                 "wear": ref.wear[-1]}  # fmt: skip
        eb = bm.error_bars(bm.simulate(scene, rtol=1e-8, fields=False))
        assert eb.model == model
        for k, v in truth.items():
            assert abs(eb.values[k] - v) <= eb.errors[k], (model, k, eb.values[k], v, eb)
            assert eb.errors[k] == pytest.approx(sum(eb.components[k].values()))
    assert "± " in str(eb) and "friction" in str(eb)


def test_a_sweep_says_each_point_s_beam_model_and_why():
    """``beam_model = "auto"`` chooses per point: the sweep's ``model`` and ``model_reason``
    are the ones each point's stop-time run solved."""
    from brake_mol.solvers import stop_time_run

    scene = bm.Scene.paper_example(2).replace(n_elements=20, omega0=20.0)
    res = bm.sweep(scene, "p_star", [5.0, 10.0], progress=False)
    for i, p in enumerate((5.0, 10.0)):
        sol = stop_time_run(scene.replace(p_star=p))
        assert res.model[i] == sol.model and res.model_reason[i] == sol.model_reason
    assert set(res.model) == {"quasi-static", "full"}  # the choice moves with the force
