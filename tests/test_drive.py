"""The prescribed-speed (pin-on-disc) wheel, in every method, and the output contract."""

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.solution.result import OBSERVATIONS, STATS_KEYS

#: closed forms, balances, convergence orders: run in every CI configuration
pytestmark = pytest.mark.reference

RUNS = {  # name: (method, friction, options)
    "paper": ("paper", "regularised", {"dt": 1e-3}),
    "ida": ("ida", "regularised", {"rtol": 1e-7}),
    "cvode": ("cvode", "regularised", {"rtol": 1e-7}),
    "switching": ("ida", "switching", {"rtol": 1e-7}),
}


def _pin_scene(**kw):
    base = dict(n_elements=10, t_end=1.0, omega_prescribed=5.0)
    base.update(kw)
    return bm.Scene.paper_example(1).replace(**base)


def _run(name, scene, **extra):
    method, friction, opts = RUNS[name]
    return bm.simulate(scene.replace(friction=friction), method, **{**opts, **extra})


@pytest.mark.parametrize("name", list(RUNS))
def test_omega_stays_on_the_prescribed_curve(name):
    drive = bm.PiecewiseLinear([0.0, 0.3, 0.6], [2.0, 6.0, 0.0005])  # ends below stop_omega
    sol = _run(name, _pin_scene(omega_prescribed=drive))
    assert np.array_equal(sol.omega, np.interp(sol.t, drive.t, drive.p))
    assert sol.status == "t_end" and sol.stop_time is None  # stop_omega does not apply
    assert sol.t[-1] == pytest.approx(1.0)
    assert np.isfinite(sol.friction_force).all()


@pytest.mark.parametrize("name", ["ida", "cvode", "switching"])
def test_energy_balance_counts_the_drive(name):
    """drive work = ∫P_f + kinetic + strain + viscous work, to the tolerance."""
    sol = _run(name, _pin_scene(t_end=2.0))
    W = sol.energy["drive_work"]
    assert W[-1] > 1.0
    assert sol.relative_energy_mismatch() < 5e-5
    # the drive's work is the integral of its power h F ω
    power = sol.drive_torque * sol.omega
    trap = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(sol.t) * (power[1:] + power[:-1]))])
    assert trap[-1] == pytest.approx(W[-1], rel=2e-3)


def test_paper_scheme_drive_work():
    """The paper's scheme sums W += k h F ω: within its own O(1) energy error."""
    sol = _run("paper", _pin_scene(t_end=2.0))
    assert sol.energy["drive_work"][-1] > 1.0
    assert sol.relative_energy_mismatch() < 0.5


@pytest.mark.parametrize("name", ["ida", "cvode", "switching", "paper"])
def test_steady_sliding_static_deflection_and_wear(name):
    """Constant speed, α = δ_w = 0, μ = λ1 constant (λ2 = λ3 = 0: a μ falling with |s| or
    with θ drives stick–slip, so steady sliding needs neither): the tip settles at the
    static cantilever deflection F/(3c²) under the steady friction force F = λ1 p*, and the
    wear grows at k_we p |s| (2.23)."""
    scene = _pin_scene(
        t_end=8.0, alpha=0.0, delta_w=0.0, lambda2=0.0, lambda3=0.0, d=0.02, omega_prescribed=3.0
    )
    sol = _run(
        name, scene, **({"dt": 2e-3} if name == "paper" else {"t_eval": np.linspace(0.0, 8.0, 801)})
    )
    F = sol.friction_force[-1]
    assert F == pytest.approx(scene.lambda1 * scene.p_star, rel=1e-6)
    assert sol.tip_displacement[-1] == pytest.approx(F / (3 * scene.c2), rel=1e-3)
    assert sol.slip[-1] == pytest.approx(scene.h * 3.0, rel=1e-3)  # the tip is at rest
    k = sol.t > 6.0
    rate = np.gradient(sol.wear[k], sol.t[k])
    expect = scene.k_wear * sol.pressure[k] * np.abs(sol.slip[k])
    assert np.max(np.abs(rate[2:-2] / expect[2:-2] - 1.0)) < 1e-3


def test_stick_slip_on_a_driven_wheel_holds_the_inclusion():
    """The exact inclusion on a driven wheel: stick phases where the tip moves with the
    wheel surface (s = 0) under a force inside the friction cone, slip outside."""
    sol = _run("switching", _pin_scene(t_end=3.0, n_elements=20))
    stick = [(a, b) for a, b, m in sol.friction_modes if m == "stick"]
    assert len(stick) >= 3
    for a, b in stick:
        inside = (sol.t > a + 1e-6) & (sol.t < b - 1e-6)
        assert np.all(np.abs(sol.slip[inside]) < 1e-6 * 0.5)
        bound = (
            0.5
            * sol.scene.lambda1
            * (1 + np.exp(-sol.scene.lambda3 * sol.tip_temperature[inside]))
            * sol.pressure[inside]
        )  # μ(0, θ_0) H(p), δ* = 0
        assert np.all(np.abs(sol.friction_force[inside]) <= bound * (1 + 1e-6))
        assert np.all(np.diff(sol.wear[inside]) == 0.0)  # no wear while stuck


def test_driven_wheel_agrees_across_methods():
    """On the driven wheel IDA and CVODE agree, and the regularised sign converges to the
    exact inclusion at first order in ε (measured: 2.2e-3, 2.3e-4, 2.3e-5 relative in the
    wear for ε = 1e-3, 1e-4, 1e-5)."""
    scene = _pin_scene()
    sw = bm.simulate(scene.replace(friction="switching"), "ida", rtol=1e-8)
    err = {}
    for eps in (1e-3, 1e-4):
        reg = bm.simulate(scene.replace(friction="regularised", eps=eps), "ida", rtol=1e-8)
        err[eps] = abs(reg.wear[-1] / sw.wear[-1] - 1.0)
        if eps == 1e-3:
            cv = bm.simulate(scene.replace(friction="regularised", eps=eps), "cvode", rtol=1e-8)
            assert cv.wear[-1] == pytest.approx(reg.wear[-1], rel=1e-4)
            assert cv.energy["drive_work"][-1] == pytest.approx(
                reg.energy["drive_work"][-1], rel=1e-4
            )
    assert err[1e-4] < 5e-4
    assert 5.0 < err[1e-3] / err[1e-4] < 20.0  # order 1 in ε


def test_free_wheel_has_no_drive_work_and_the_same_contract():
    for name in RUNS:
        sol = _run(name, bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.5))
        assert "drive_work" not in sol.energy
        assert set(STATS_KEYS) <= set(sol.stats), name
        assert sol.friction_force.shape == sol.t.shape
        assert sol.status in ("t_end", "stopped")
        if name != "switching":
            assert sol.friction_modes is None
        # the friction force gives the frictional power P_f = F s in slip
        slipping = np.abs(sol.slip) > 1e-3
        assert np.allclose(
            sol.friction_force[slipping] * sol.slip[slipping],
            sol.frictional_power[slipping],
            rtol=1e-9,
            atol=1e-12,
        )


def test_observation_columns_are_named_once():
    assert OBSERVATIONS[:2] == ("t", "omega") and len(set(OBSERVATIONS)) == len(OBSERVATIONS)
    with pytest.raises(ValueError, match="columns"):
        bm.Solution.from_observations(
            bm.Scene(), "ida", np.zeros((3, 5)), energy=False, stats=dict.fromkeys(STATS_KEYS, 0)
        )


def test_registry_refuses_what_a_method_cannot_do():
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.1)
    with pytest.raises(bm.SceneError, match="method = 'foo'"):
        bm.simulate(scene, "foo")
    with pytest.raises(bm.SceneError, match="rtoll"):
        bm.simulate(scene, "ida", rtoll=1e-6)
    with pytest.raises(bm.SceneError, match="dt.*not taken by method 'ida'"):
        bm.simulate(scene, "ida", dt=1e-3)
    with pytest.raises(bm.SceneError, match="runs with method 'ida', not 'cvode'"):
        bm.simulate(scene.replace(friction="switching"), "cvode")
    with pytest.raises(bm.SceneError, match="monolithic.*free wheel"):
        bm.simulate(
            scene.replace(omega_prescribed=2.0, wheel_model="field"),
            "ida",
            wheel_coupling="monolithic",
        )
    assert set(bm.METHODS) == {"paper", "ida", "cvode"}
    assert all("prescribed" in info.drives for info in bm.METHODS.values())


def test_staggered_wheel_temperature_on_a_driven_wheel():
    sol = bm.simulate(_pin_scene(wheel_model="lumped", friction="regularised"), "ida")
    assert sol.wheel is not None and sol.wheel.heat[-1] > 0.0
