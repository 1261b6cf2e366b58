"""A scene's scales (brake_mol.analysis.scales) against hand formulas, the rigid brake and the
rod's heat against closed forms, and what a run that cannot be afforded now does: the
ringing beam's run ends early naming its cause, the fixed-step scheme says its step count
before it starts."""

import math

import numpy as np
import pytest
from conftest import rigid_beam_scene, rigid_beam_stop_time

import brake_mol as bm
from brake_mol.analysis.rigid import (
    finite_rod_tip_temperature,
    rigid_brake,
    semi_infinite_tip_temperature,
)
from brake_mol.errors import FAILURE_CODES
from brake_mol.solvers import stop_time_run

#: the steel pin of issue 37 (handbook steel: E = 210 GPa, ρ = 7850 kg/m³, κ = 50 W/(m K),
#: c = 460 J/(kg K)), 200 N at 3 m/s (arm 0.03 m, 100 rad/s), μ = 0.35, undamped
PIN = dict(
    youngs_modulus=210e9, density=7850.0, length=0.1, width=0.01, height=0.01,
    conductivity=50.0, heat_capacity=460.0, inertia=0.02, wheel_radius=0.15,
    wheel_thickness=0.02, wheel_density=7850.0, wheel_conductivity=50.0,
    wheel_heat_capacity=460.0, arm=0.03, force=200.0, omega0=100.0, lambda1=0.35,
)  # fmt: skip


@pytest.mark.reference
def test_every_scale_of_the_steel_pin_against_hand_formulas():
    s = bm.Scene.from_physical(**PIN, n_elements=20)
    sc = bm.scene_scales(s)
    assert sc.units == "SI"
    E, rho, L, A = 210e9, 7850.0, 0.1, 1e-4
    I = 0.01**4 / 12
    f1 = 1.8751040687119611**2 / (2 * math.pi) * math.sqrt(E * I / (rho * A * L**4))
    assert sc.first_frequency == pytest.approx(f1, rel=1e-12)
    assert sc.first_frequency == pytest.approx(835.5, abs=0.1)
    assert sc.first_period == pytest.approx(1 / f1, rel=1e-12)
    # the mesh's highest mode: c √λ_max ≈ 59.88 c n² (Hermite cubics)
    assert sc.highest_frequency == pytest.approx(
        math.sqrt(3585.34) * 400 / (2 * math.pi) / s.physical.scales().time, rel=1e-3
    )
    assert sc.damping_ratio_first == 0.0 and sc.damping_ratio_highest == 0.0
    mu, P, h, J = 0.35, 200.0, 0.03, 0.02
    T = J * (100.0 - s.stop_omega / s.physical.scales().time) / (h * mu * P)
    assert sc.rigid_stop_time == pytest.approx(T, rel=1e-8)
    assert sc.rigid_stop_time == pytest.approx(0.9523, abs=1e-4)
    assert sc.periods_per_stop == pytest.approx(T * f1, rel=1e-8)
    kappa = 50.0 / (rho * 460.0)
    assert sc.penetration_depth == pytest.approx(math.sqrt(kappa * T), rel=1e-8)
    assert sc.heat_time == pytest.approx(L**2 / kappa, rel=1e-12)
    assert sc.element_size == pytest.approx(L / 20) and sc.beam_length == pytest.approx(L)
    assert sc.static_tip_deflection == pytest.approx(mu * P * L**3 / (3 * E * I), rel=1e-12)
    assert sc.sliding_speed == pytest.approx(3.0) and sc.friction_force == pytest.approx(70.0)
    assert sc.frictional_power == pytest.approx(210.0)
    # the tip's peak rise under the linearly falling flux q(t) = q0 (1 − t/T) of a
    # semi-infinite rod: (4/3) q0 √(T/2) / √(π ρ c κ) at t = T/2 (penetration 3.6 mm ≪ L)
    q0 = 0.5 * mu * P * 3.0 / A
    rise = 4 / 3 * q0 * math.sqrt(T / 2) / math.sqrt(math.pi * rho * 460.0 * 50.0)
    assert sc.tip_temperature_rise == pytest.approx(rise, rel=1e-4)
    assert sc.wear == 0.0
    notes = " ".join(sc.notes)
    assert "undamped" in notes and "835.5 Hz" in notes and "loss_factor" in notes
    assert "under-resolved" in notes  # 3.6 mm of heat in a 5 mm element
    assert "marginal" in sc.stability
    # damped (a loss factor of 1e-3) and a mesh for the heat: no ringing, no mesh note
    ok = bm.scene_scales(bm.Scene.from_physical(**PIN, loss_factor=1e-3, n_elements=100))
    assert ok.damping_ratio_first == pytest.approx(5e-4, rel=1e-9)
    assert ok.notes == [] and ok.stability == "stable"
    text = str(sc)
    assert "835.5 Hz" in text and "0.9523 s" in text and " m\n" in text


@pytest.mark.reference
def test_the_archard_wear_of_the_rigid_brake():
    """ΔL = (k_A/A) P × the sliding distance h (ω0 + ω_stop) T/2 (constant deceleration; the wear's own
    pressure loss δ_w ξ switched off: with the default contact stiffness EA/L it is 63 N)."""
    s = bm.Scene.from_physical(**PIN, wear_coefficient=1e-13, n_elements=10, wear_feedback=False)
    sc = bm.scene_scales(s)
    distance = 0.03 * (100.0 + 0.01) * sc.rigid_stop_time / 2  # ω_stop = 1e-4 ω0
    assert sc.wear == pytest.approx(1e-13 / 1e-4 * 200.0 * distance, rel=1e-6)


@pytest.mark.reference
def test_the_rigid_brake_against_its_closed_form():
    scene = rigid_beam_scene(p_star=50.0, omega0=8.0)
    rb = rigid_brake(scene)
    assert rb.stop_time == pytest.approx(rigid_beam_stop_time(scene), rel=1e-8)
    driven = rigid_brake(scene.replace(omega_prescribed=3.0, t_end=2.0))
    assert driven.stop_time == math.inf and driven.horizon == 2.0
    assert np.allclose(driven.omega, 3.0)


@pytest.mark.reference
def test_the_rod_s_tip_temperature_closed_forms():
    """A constant flux: 2 q √(t/(π k)) while the heat is near the tip, q/k once the rod of
    length 1 clamped at 0 has reached its linear profile."""
    t = np.linspace(0.0, 4.0, 201)
    q = np.full(t.size, 3.0)
    k = 1e-3
    exact = 2 * 3.0 * np.sqrt(t / (math.pi * k))
    assert np.allclose(semi_infinite_tip_temperature(t, q, k), exact, rtol=1e-12, atol=0)
    assert np.allclose(finite_rod_tip_temperature(t, q, k)[1:], exact[1:], rtol=1e-8)
    late = finite_rod_tip_temperature(np.linspace(0, 5.0, 501), np.full(501, 3.0), 10.0)
    assert late[-1] == pytest.approx(3.0 / 10.0, rel=1e-9)


@pytest.mark.slow(seconds=4)
def test_the_undamped_pin_ends_early_with_its_cause():
    """The undamped steel pin (20 elements) used to run 2,000,000 steps (57-107 s) and
    advise raising max_steps; its scales predict ~1e8 ringing steps, and the run ends at
    the first checks of its projection, naming the ringing and the remedies."""
    scene = bm.Scene.from_physical(**PIN, n_elements=20, beam_model="full")
    with pytest.raises(bm.SolverError) as err:
        bm.stopping_time(scene)
    exc = err.value
    assert exc.code == FAILURE_CODES["budget"]
    text = str(exc)
    assert "undamped" in text and "loss_factor" in text and "835.5 Hz" in text
    assert "raise max_steps or loosen" not in text
    assert exc.partial is not None and exc.partial.stats["steps"] < 100_000
    # damped, the same pin's full model is affordable and unwatched: the rigid value to 1e-5
    damped = bm.Scene.from_physical(**PIN, loss_factor=2e-2, n_elements=4, beam_model="full")
    T = bm.stopping_time(damped) * damped.physical.scales().time
    assert T == pytest.approx(bm.scene_scales(damped).rigid_stop_time, rel=1e-5)
    # at its defaults (beam_model "auto": the quasi-static beam) the undamped pin answers
    auto = stop_time_run(bm.Scene.from_physical(**PIN))
    assert auto.model == "quasi-static" and "extinguishes" in auto.model_reason
    assert auto.stop_time * auto.scene.physical.scales().time == pytest.approx(0.9523, abs=1e-4)


def test_the_paper_scheme_says_its_steps_before_it_starts():
    scene = bm.Scene.paper_example(3).replace(p_star=50.0, t_end=1.0)
    with pytest.raises(bm.SceneError, match=r"1e\+09 steps of dt = 1e-09 .* max_steps"):
        bm.simulate(scene, "paper", dt=1e-9)
    with pytest.raises(bm.SceneError, match="more than max_steps = 5000"):
        bm.simulate(scene, "paper", dt=1e-4, max_steps=5000)
    sol = bm.simulate(scene, "paper", dt=1e-4, max_steps=20_000, fields=False)
    assert sol.status == "t_end" and sol.options["max_steps"] == 20_000


def test_the_cli_scales_and_stability(tmp_path, capsys):
    from brake_mol.cli.main import main

    assert main(["scales", "example2", "--set", "n_elements=20"]) == 0
    out = capsys.readouterr().out
    assert "rigid-beam stopping time" in out and "430.3" in out and "stable" in out
    png = tmp_path / "ex2.png"
    assert main(["stability", "example2", "--omega", "100:5:20", "--plot", str(png),
                 "--n-elements", "20"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "becomes unstable (mode 1) at omega = 25.79" in out and png.stat().st_size > 10_000
    assert main(["stability", "example1", "--n-elements", "10"]) == 0
    assert "unstable (mode 1)" in capsys.readouterr().out
    assert main(["stability", "example1", "--omega", "0"]) == 2
    assert "omega = 0" in capsys.readouterr().err
