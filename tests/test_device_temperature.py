"""The device temperature at the clamp, θ(L, t) = θ_dev(t) (§2, (2.12)), in every method:
closed forms of the beam's heat equation with the clamp held at θ_dev."""

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.scene import DeviceTemperature
from brake_mol.wheel import WheelMesh

#: closed forms: run in every CI configuration
pytestmark = pytest.mark.reference

METHODS = [("ida", {"rtol": 1e-9}), ("cvode", {"rtol": 1e-9}), ("paper", {"dt": 2e-4})]


def _steady_scene(theta_dev):
    """A pin-on-disc run whose frictional power settles: ω prescribed, μ = λ1 (λ2 = λ3 = 0),
    p = p* (no thermal expansion, no wear feedback), a well-damped beam (d = 0.05)."""
    return bm.Scene.paper_example(1).replace(
        n_elements=20,
        t_end=1.5,
        omega_prescribed=5.0,
        lambda2=0.0,
        lambda3=0.0,
        thermal_expansion=False,
        wear_feedback=False,
        d=0.05,
        theta_dev=theta_dev,
    )


@pytest.mark.parametrize("method, opts", METHODS)
def test_steady_temperature_is_linear_between_the_tip_flux_and_the_device(method, opts):
    """Steady: k_B θ'' = 0, k_B θ'(0) = −γ P_f, θ(1) = θ_dev, so θ(x) = θ_dev + γ P_f (1 − x)/k_B
    — linear, which P1 elements hold exactly: the run's last field against it."""
    scene = _steady_scene(-0.75)
    sol = bm.simulate(scene, method, **opts)
    pf = sol.frictional_power[-1]
    assert pf == pytest.approx(scene.lambda1 * scene.p_star * scene.h * 5.0, rel=1e-6)
    exact = scene.theta_dev + scene.gamma * pf * (1 - sol.x) / scene.k_beam
    th = sol.temperature[-1]
    assert th[-1] == scene.theta_dev  # the clamp node holds θ_dev
    tol = 2e-4 if method == "paper" else 1e-6  # paper: first order in time, still settling
    np.testing.assert_allclose(th, exact, rtol=0, atol=tol * np.max(np.abs(exact)))
    assert sol.tip_temperature[-1] == pytest.approx(exact[0], rel=tol)


@pytest.mark.parametrize("method, opts", METHODS)
def test_a_ramped_device_temperature_drives_the_quasi_steady_profile(method, opts):
    """No friction (p* = 0, no thermal expansion): θ_t = k_B θ_xx, θ_x(0) = 0, θ(1, t) = a t.
    Past the transient (slowest mode e^{−k_B π² t/4}) θ = a t − a (1 − x²)/(2 k_B); P1 is
    second order in Δx for the quadratic part. It checks the lifted θ_dev' term."""
    a = 2.0
    scene = bm.Scene.paper_example(1).replace(
        n_elements=40,
        t_end=1.0,
        p_star=0.0,
        thermal_expansion=False,
        theta_dev=DeviceTemperature([0.0, 10.0], [0.0, 10.0 * a]),
    )
    sol = bm.simulate(scene, method, **opts)
    t = sol.field_t[-1]
    exact = a * t - a * (1 - sol.x**2) / (2 * scene.k_beam)
    th = sol.temperature[-1]
    assert th[-1] == pytest.approx(a * t, rel=1e-12)
    # measured: ida/cvode 1.6e-5, paper 1.2e-4 (its first-order time step lags the ramp)
    tol = 5e-4 if method == "paper" else 1e-4
    np.testing.assert_allclose(th, exact, rtol=0, atol=tol * a * t)
    # ∫θ is what the pressure would see: P1's trapezoid of the profile, clamp included
    assert sol.frictional_power.max() == 0.0


def test_zero_device_temperature_is_the_clamp_of_the_paper():
    """θ_dev = 0 given as points runs the varying path and gives the constant path's numbers,
    bit for bit (the lifted terms add exact zeros)."""
    base = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.3)
    pts = base.replace(theta_dev=DeviceTemperature([0.0, 1.0], [0.0, 0.0]))
    for method in ("ida", "cvode"):
        a, b = bm.simulate(base, method), bm.simulate(pts, method)
        assert a.omega.tobytes() == b.omega.tobytes(), method
        assert a.tip_temperature.tobytes() == b.tip_temperature.tobytes(), method


def test_device_temperature_is_a_scene_field():
    s = bm.Scene(theta_dev=DeviceTemperature([0.0, 2.0], [1.0, -1.0]))
    assert bm.Scene.from_toml_text(s.to_toml()) == s
    np.testing.assert_allclose(s.theta_dev_at([0.0, 1.0, 5.0]), [1.0, 0.0, -1.0])
    with pytest.raises(bm.SceneError, match="theta_dev"):
        bm.Scene(theta_dev=float("nan"))
    with pytest.raises(bm.SceneError, match="theta_dev"):
        bm.Scene(theta_dev="hot")


@pytest.mark.parametrize("method, opts", METHODS)
def test_exchange_at_the_clamp_steady_closed_form(method, opts):
    """The exchange condition k_B θ_x(1) = γ_dev (θ_dev − θ(1)) (``gamma_dev``), θ(1) a dof:
    steady θ(x) = θ_dev + γ P_f/γ_dev + γ P_f (1 − x)/k_B, linear, held exactly by P1.
    Measured: ida 7e-9, cvode 8e-8, paper 8e-9 of the profile's size."""
    scene = _steady_scene(-0.75).replace(gamma_dev=40.0)
    sol = bm.simulate(scene, method, **opts)
    pf = sol.frictional_power[-1]
    g = scene.gamma * pf
    exact = scene.theta_dev + g / scene.gamma_dev + g * (1 - sol.x) / scene.k_beam
    np.testing.assert_allclose(
        sol.temperature[-1], exact, rtol=0, atol=1e-6 * np.max(np.abs(exact))
    )
    assert sol.temperature[-1][-1] != scene.theta_dev  # the clamp node is free


@pytest.mark.parametrize("method, opts", METHODS)
def test_an_insulated_clamp_keeps_all_the_heat(method, opts):
    """γ_dev = 0: nothing leaves through x = 1, so ∫θ dx = γ ∫P_f dt at every time (SPEC §8's
    heat balance with no outflow); ∫θ from the saved field by P1's trapezoid."""
    scene = bm.Scene.paper_example(1).replace(n_elements=20, t_end=0.3, gamma_dev=0.0)
    sol = bm.simulate(scene, method, **opts)
    dx = 1.0 / scene.n_elements
    w = np.full(scene.n_elements + 1, dx)
    w[0] = w[-1] = dx / 2
    stored = sol.temperature @ w
    put_in = scene.gamma * np.interp(sol.field_t, sol.t, sol.energy["friction_work"])
    # measured: ida/cvode at rtol 1e-9 1e-8, paper 3e-3 (its explicit ∫P_f lags a step)
    tol = 5e-3 if method == "paper" else 1e-6
    np.testing.assert_allclose(stored, put_in, rtol=0, atol=tol * put_in[-1])


@pytest.mark.slow(seconds=11)
def test_exchange_with_the_exact_inclusion_and_the_wheel_in_the_state():
    """Every method: the exact inclusion and the monolithic wheel coupling take the clamp's
    exchange condition too (the state's tail holds θ(1))."""
    scene = bm.Scene.paper_example(1).replace(
        n_elements=10, t_end=0.1, gamma_dev=5.0, theta_dev=0.3, friction="switching"
    )
    sol = bm.simulate(scene, rtol=1e-8)
    reg = bm.simulate(scene.replace(friction="regularised", eps=1e-6), rtol=1e-8)
    assert sol.temperature[-1][-1] == pytest.approx(reg.temperature[-1][-1], rel=1e-3)
    field = scene.replace(wheel_model="field", R=0.25)
    mesh = WheelMesh.for_scene(field, per_radius=1.0)  # coarse: the mechanics is the check
    mono = bm.simulate(field, wheel_coupling="monolithic", wheel_mesh=mesh, rtol=1e-7)
    assert mono.temperature[-1][-1] == pytest.approx(sol.temperature[-1][-1], rel=1e-4)
