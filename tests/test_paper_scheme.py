"""The paper's fixed-step scheme (4.1)–(4.7): closed forms, orders, energy, stability."""

import math

import numpy as np
import pytest
from conftest import rigid_beam_stop_time

import brake_mol as bm

#: closed forms, balances, convergence orders: run in every CI configuration
pytestmark = pytest.mark.reference


def test_rigid_beam_stop_time_first_order(rigid_scene):
    T = rigid_beam_stop_time(rigid_scene)
    errs = np.array(
        [bm.stopping_time(rigid_scene, method="paper", dt=dt) - T for dt in (1e-3, 5e-4, 2.5e-4)]
    )
    assert abs(errs[-1]) / T < 1e-5
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all((orders > 0.9) & (orders < 1.25)), orders


def test_stop_time_is_interpolated_between_steps(rigid_scene):
    sol = bm.simulate(rigid_scene, method="paper", dt=1e-3, save_every=1)
    assert sol.stop_time is not None
    assert sol.t[-2] < sol.stop_time <= sol.t[-1]
    assert sol.omega[-2] > rigid_scene.stop_omega >= sol.omega[-1]


def test_not_stopped_gives_none_and_inf():
    scene = bm.Scene.paper_example(2).replace(n_elements=20, t_end=0.2)
    assert bm.simulate(scene, method="paper").stop_time is None
    with pytest.warns(bm.NoStopWarning, match=r"t_end = 0\.2 "):
        assert bm.stopping_time(scene, method="paper", t_end=0.2) == math.inf


def test_energy_balance_example2_first_order():
    scene = bm.Scene.paper_example(2).replace(n_elements=50)
    mism = np.array(
        [
            bm.simulate(scene, method="paper", dt=dt, fields=False).relative_energy_mismatch()
            for dt in (1e-3, 5e-4, 2.5e-4)
        ]
    )
    assert mism[0] < 1e-5
    orders = np.log2(mism[:-1] / mism[1:])
    assert np.all((orders > 0.8) & (orders < 1.3)), (mism, orders)


def test_example2_permanent_slip_both_conventions_agree():
    scene = bm.Scene.paper_example(2).replace(n_elements=50)
    kept = bm.simulate(scene, method="paper", fields=False)
    paper = bm.simulate(scene, method="paper", slip_sign="paper", fields=False)
    assert np.all(kept.slip > 0)  # the tip never outruns the wheel
    np.testing.assert_allclose(kept.omega, paper.omega, rtol=1e-14)


def test_heat_balance_of_the_scheme():
    """SPEC §8: d/dt ∫θ = γ P_f − (heat leaving at x = 1), exactly for the discrete step.

    Summing the rows of (4.4): 1ᵀM_t(θ_n − θ_{n−1}) = k γ μH|s_n| − k k_B 1ᵀK_t θ_n, where
    k_B 1ᵀK_t θ is the flux through the clamped end.
    """
    from brake_mol.fem import HeatFEM

    scene = bm.Scene.paper_example(2).replace(n_elements=40, t_end=0.5)
    sol = bm.simulate(scene, method="paper", save_every=1, fields=True)
    heat = HeatFEM(scene.n_elements)
    th = sol.temperature[:, :-1]
    k = sol.stats["dt"]
    stored = th @ (heat.mass @ np.ones(heat.ndof))
    out = scene.k_beam * th @ (heat.stiffness @ np.ones(heat.ndof))
    lost = k * np.concatenate([[0.0], np.cumsum(out[1:])])
    balance = scene.gamma * sol.energy["friction_work"] - lost
    np.testing.assert_allclose(stored, balance, rtol=1e-10, atol=1e-12)
    assert lost[-1] > 0.01 * stored[-1]  # heat does reach the device in 0.5 s


def test_stability_limit_dt_two_d():
    """dt* = d + sqrt(d² + 4/(c²λ_max)) → 2d on fine meshes: a step at or above it is refused
    up front; allowed explicitly, it blows up and the watch says when."""
    from brake_mol.solvers.paper import stability_limit

    scene = bm.Scene.paper_example(1).replace(n_elements=200)
    limit = stability_limit(scene)
    assert limit == pytest.approx(2 * scene.d, rel=1e-6)
    coarse = scene.replace(n_elements=5)
    assert stability_limit(coarse) == pytest.approx(
        scene.d + np.sqrt(scene.d**2 + 4 / (100.0 * 3585.338374 * 5**4)), rel=1e-4
    )
    assert stability_limit(scene.replace(d=0.0)) == pytest.approx(
        2 / (10.0 * np.sqrt(3585.338374 * 200**4)), rel=1e-6
    )
    sol = bm.simulate(scene, method="paper", dt=0.0015, fields=False)
    assert np.all(np.isfinite(sol.tip_displacement)) and np.max(np.abs(sol.tip_displacement)) < 1.0
    with pytest.raises(bm.SceneError, match=r"dt = 0.0021 is at or above .* dt\* = 0.002"):
        bm.simulate(scene, method="paper", dt=0.0021, fields=False)
    with pytest.raises(bm.InstabilityError) as info:
        bm.simulate(scene, method="paper", dt=0.0021, fields=False, allow_unstable=True)
    err = info.value
    assert 0 < err.t < scene.t_end and err.step == pytest.approx(0.0021, rel=1e-3)
    assert "dt < dt* = 0.002" in str(err)


def test_blow_up_watch_trips_early_just_above_the_limit():
    """Just above dt* the unstable mode grows slowly from rounding; the watch (beam energy
    above 4x the energy put in) trips before it would show in a short run's outputs."""
    scene = bm.Scene.paper_example(1).replace(n_elements=50, t_end=3.0)
    with pytest.raises(bm.InstabilityError) as info:
        bm.simulate(scene, method="paper", dt=0.00205, fields=False, allow_unstable=True)
    assert info.value.t < 3.0


def test_pstar_function_and_points_agree():
    base = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.5)
    pts = bm.PiecewiseLinear([0.0, 0.5], [100.0, 50.0])
    a = bm.simulate(base.replace(p_star=pts), method="paper")
    b = bm.simulate(base.replace(p_star=lambda t: 100.0 - 100.0 * np.asarray(t)), method="paper")
    np.testing.assert_allclose(a.omega, b.omega, rtol=1e-13)
    c = bm.simulate(base, method="paper")
    assert a.omega[-1] > c.omega[-1]  # less force, slower braking


def test_user_friction_law_constant_mu():
    """μ ≡ const, rigid beam, no feedback: ω falls linearly at h μ p*/J."""
    law = bm.FrictionLaw(lambda s, th: 0.25, name="constant")
    scene = bm.Scene(
        c2=1e6, gamma=0.0, alpha=0.0, delta_w=0.0, n_elements=5, t_end=1.0, friction_law=law
    )
    sol = bm.simulate(scene, method="paper", dt=1e-3)
    np.testing.assert_allclose(sol.omega, scene.omega0 - 0.1 * 0.25 * 100 * sol.t, rtol=1e-6)


def test_right_endpoint_integral_option_changes_pressure():
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.5)
    a = bm.simulate(scene, method="paper", integral="exact")
    b = bm.simulate(scene, method="paper", integral="right")
    assert np.all(b.pressure[1:] < a.pressure[1:])  # the paper's sum leaves out the hot tip


def test_csv_round_trip(tmp_path):
    scene = bm.Scene.paper_example(1).replace(n_elements=5, t_end=0.05)
    sol = bm.simulate(scene, method="paper")
    path = tmp_path / "s.csv"
    sol.to_csv(path)
    data = np.genfromtxt(path, delimiter=",", names=True, comments="#")  # names first
    np.testing.assert_array_equal(data["omega"], sol.omega)
    np.testing.assert_array_equal(data["t"], sol.t)
