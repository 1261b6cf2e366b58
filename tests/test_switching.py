"""Exact stick–slip (friction="switching"): closed form, ε → 0 limit, energy, Example 2."""

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.solvers.block_on_belt import BlockOnBelt
from brake_mol.solvers.driver import integrate
from brake_mol.solvers.switching import STICK, StickSlip


def run_phases(block, solver, t_end, **kw):
    """The one driver with the exact inclusion's handler on a block: (record, phases)."""
    handler = StickSlip(block)
    rec = integrate(block, solver, t_end, handler=handler, **kw)
    return rec, handler.close()


#: closed forms, balances, convergence orders: run in every CI configuration
pytestmark = pytest.mark.reference


def test_block_on_belt_limit_cycle_closed_form():
    block = BlockOnBelt(m=1.0, k=4.0, N=2.0, mu_s=0.5, mu_k=0.3, v_belt=0.2)
    exact = block.closed_form()
    r, modes = run_phases(block, block.make_solver(1e-10), 40.0, fields=False)
    assert [m[2] for m in modes[:4]] == [STICK, "slip+", STICK, "slip+"]
    # the first stick starts at x = 0, the cycle's at x = 2 x_k − x_s: compare from the second
    stick = [b - a for a, b, m in modes[:-1] if m == STICK][1:]
    slip = [b - a for a, b, m in modes[:-1] if m == "slip+"]
    np.testing.assert_allclose(stick, exact["stick"], rtol=1e-7)
    np.testing.assert_allclose(slip, exact["slip"], rtol=1e-7)
    # amplitude of the cycle: x over one slip phase, on a fine output grid
    t0, t1 = modes[1][0], modes[1][1]
    block2 = BlockOnBelt(m=1.0, k=4.0, N=2.0, mu_s=0.5, mu_k=0.3, v_belt=0.2)
    r2, _ = run_phases(
        block2, block2.make_solver(1e-10), t1, t_eval=np.linspace(t0, t1, 4001)[1:-1], fields=False
    )
    o = r2.obs
    x = o[(o[:, 0] > t0) & (o[:, 0] < t1), 1]
    assert x.size > 3000
    assert x.max() == pytest.approx(exact["x_max"], abs=1e-7)
    assert x.min() == pytest.approx(exact["x_min"], abs=1e-7)
    # the slip ends where the closed form says, at x = 2 x_k − x_s
    x_end = [o[1] for o in r.obs if abs(o[0] - t1) < 1e-12][0]
    assert x_end == pytest.approx(exact["x_stick"], abs=1e-7)


def _T(scene, **kw):
    return bm.stopping_time(scene, method="ida", **kw)


def test_regularised_converges_to_switching_example1_coarse():
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=20.0, friction="regularised")
    T_sw = _T(scene.replace(friction="switching"), rtol=1e-10)
    d = [abs(_T(scene.replace(eps=e), rtol=1e-9) - T_sw) for e in (1e-2, 1e-3, 1e-4, 1e-5)]
    assert all(a > b for a, b in zip(d, d[1:])), d
    assert d[-1] / T_sw < 1e-5


def test_regularised_converges_to_switching_example3_small_pstar():
    scene = bm.Scene.paper_example(3).replace(p_star=20.0, friction="regularised")
    T_sw = _T(scene.replace(friction="switching"), rtol=1e-10)
    d = [abs(_T(scene.replace(eps=e), rtol=1e-9) - T_sw) for e in (1e-2, 1e-3, 1e-4)]
    assert d[0] > d[1] > d[2], d


def test_energy_balance_and_no_heating_while_stuck():
    rtol = 1e-7
    scene = bm.Scene.paper_example(1).replace(n_elements=20, friction="switching")
    sol = bm.simulate(scene, method="ida", rtol=rtol)
    assert sol.stats["stick_phases"] >= 5
    assert sol.relative_energy_mismatch() < 100 * rtol
    for a, b, mode in sol.friction_modes:
        inside = (sol.t > a) & (sol.t < b)
        if mode == STICK and inside.sum() > 2:
            assert np.all(sol.frictional_power[inside] == 0.0)
            assert np.all(np.abs(sol.slip[inside]) < 1e-6)
            work = sol.energy["friction_work"][inside]
            assert np.ptp(work) <= 1e-9 * max(work.max(), 1.0)
            bound = np.abs(sol.stick_force[inside])
            mu_h = (
                0.5
                * scene.lambda1
                * (1 + np.exp(-scene.lambda3 * sol.tip_temperature[inside]))
                * sol.pressure[inside]
            )
            assert np.all(bound <= mu_h * (1 + 1e-6))  # |σ| ≤ μ(0, θ)H(p) while stuck


def test_example2_switching_has_no_stick_and_agrees():
    scene = bm.Scene.paper_example(2).replace(n_elements=20)
    sw = bm.simulate(
        scene.replace(friction="switching"), method="ida", rtol=1e-9, t_eval=np.linspace(0, 3, 31)
    )
    reg = bm.simulate(
        scene.replace(eps=1e-8), method="ida", rtol=1e-9, t_eval=np.linspace(0, 3, 31)
    )
    assert [m[2] for m in sw.friction_modes] == ["slip+"]
    np.testing.assert_allclose(sw.omega, reg.omega, rtol=1e-8)
    np.testing.assert_allclose(sw.tip_temperature, reg.tip_temperature, rtol=1e-6, atol=1e-9)


def test_switching_only_with_ida():
    with pytest.raises(bm.SceneError, match="switching"):
        bm.simulate(bm.Scene(friction="switching", n_elements=5), method="cvode")
    with pytest.raises(bm.SceneError, match="switching"):
        bm.simulate(bm.Scene(friction="switching", n_elements=5), method="paper")


def test_zeno_guard_raises():
    # a window so wide that ordinary switches count as an accumulation: the guard must fire
    scene = bm.Scene.paper_example(1).replace(n_elements=10, friction="switching")
    with pytest.raises(bm.SolverError, match="Zeno"):
        bm.simulate(scene, method="ida", rtol=1e-6, zeno_window=10.0, zeno_count=2)


# Example 3 on 40 elements: scenes where the exact method used to stop with a "Zeno" error at
# rtol 1e-8 (a slip phase started on s = 0 fell back across it through corrector noise, and
# the same switch repeated). Now each runs through and lands on the ε → 0 limit of the
# regularised model (measured: 4e-5 … 2e-4 relative at every rtol from 1e-6 to 1e-9).
@pytest.mark.parametrize("p_star", [53.768844221105525, 299.79899497487435, 405.929648241206])
def test_switching_former_zeno_scenes_reach_regularised_limit(p_star):
    scene = bm.Scene.paper_example(3).replace(n_elements=40, p_star=p_star, friction="regularised")
    limit = bm.stopping_time(scene.replace(eps=1e-5), rtol=1e-9)
    for rtol in (1e-6, 1e-8):
        T = bm.stopping_time(scene.replace(friction="switching"), rtol=rtol)
        assert abs(T - limit) < 1e-3 * limit, (rtol, T, limit)


@pytest.mark.parametrize("p_star", [150.0, bm.PiecewiseLinear(t=[0.0, 1.0], p=[100.0, 300.0])])
def test_bound_once_phase_gap_is_the_inclusions_distance(p_star):
    """The root function's gap, with the scene's numbers bound once, is phase_gap to the bit
    and the inclusion's distance (2.20)–(2.22): g s in slip, μ(0, θ_0) H(p) − (J/h²)|v_0'| in
    stick, with p = p* + α ∫θ − δ_w ξ and H(p) = p (1 − δ* p)₊."""
    from brake_mol.solvers.layout import OMEGA, XI
    from brake_mol.solvers.switching import SwitchingSystem

    s = bm.Scene.paper_example(1).replace(
        n_elements=6, friction="switching", p_star=p_star, delta_star=1e-4, delta_w=0.5
    )
    S = SwitchingSystem(s)
    gap = S._gap_function()
    assert gap != S.phase_gap  # the bound-once path is taken for a free wheel, paper law
    y0, yp0 = S.initial_state()
    rng = np.random.default_rng(2)
    for mode, sign in (("slip", 1.0), ("slip", -1.0), (STICK, 0.0)):
        S.set_mode(mode, sign)
        for _ in range(50):
            y = y0 + 0.1 * rng.standard_normal(y0.size)
            yp = yp0 + rng.standard_normal(y0.size)
            t = float(rng.uniform(0.0, 1.0))
            g = gap(t, y, yp)
            assert g == S.phase_gap(t, y, yp)
            v0, th0, q0 = y[S.iv[0]], y[S.ith[0]], y[S.iq[0]]
            if mode == STICK:
                p = max(s.p_star_value(t) + s.alpha_eff * q0 - s.delta_w_eff * y[XI], 0.0)
                mu = 0.5 * s.lambda1 * (1 + np.exp(-s.lambda3 * th0))
                want = mu * p * max(1 - s.delta_star * p, 0.0) - s.J / s.h**2 * abs(yp[S.iv[0]])
            else:
                want = sign * (s.h * y[OMEGA] - v0)
            assert g == pytest.approx(want, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("model", ["full", "modal"])
def test_entering_stick_is_an_impact_that_keeps_momentum(model):
    """project_stick closes the slip a switch leaves (a hysteresis band after a fall-back)
    as an impact: s = 0 exactly, J ω/h + φᵀM v kept (φ the static tip-load shape), the
    wheel moved by m h²/J of the slip's share only, and the beam's velocities jump in the
    smooth shape φ: the Kelvin–Voigt force at the tip changes by the tip stiffness's share,
    3 d c² |Δv_0|, not by the mesh's (before: ω = v_0/h moved the wheel by s/h, 3.5e-5 of
    a car pad's stop time)."""
    from brake_mol.solvers.modal import ModalSwitchingSystem
    from brake_mol.solvers.switching import SwitchingSystem

    scene = bm.Scene.paper_example(3).replace(n_elements=40)
    cls = SwitchingSystem if model == "full" else ModalSwitchingSystem
    system = cls(scene, energy=False)
    y, _ = system.initial_state()
    rng = np.random.default_rng(1)
    y[system.iv] = 1e-3 * rng.standard_normal(system.iv.size)  # a vibrating beam
    y[system.iu] = 1e-3 * rng.standard_normal(system.iu.size)
    slip = -5e-4
    y[system.iv[0]] = scene.h * y[0] - slip  # s = hω − v_0
    assert system.slip_rate(0.0, y) == pytest.approx(slip, rel=1e-12)
    phi, mass = system.tip_shape()
    M = system.beam.mass.toarray() if model == "full" else np.array(system.Mr)
    K = system.beam.stiffness.toarray() if model == "full" else np.array(system.Kr)
    assert phi[0] == 1.0 and mass == pytest.approx(phi @ M @ phi, rel=1e-12)

    def momentum(state):
        return scene.J / scene.h * state[0] + phi @ M @ state[system.iv]

    z = system.project_stick(0.0, y)
    assert abs(system.slip_rate(0.0, z)) <= 1e-15 * scene.h * y[0]
    assert momentum(z) == pytest.approx(momentum(y), rel=1e-12)
    share = mass * scene.h**2 / scene.J
    assert abs(z[0] - y[0]) == pytest.approx(abs(slip) / scene.h * share / (1 + share), rel=1e-6)
    dv = z[system.iv] - y[system.iv]
    tip_force = scene.d * scene.c2 * (K @ dv)[0]
    assert abs(tip_force) <= 3.0001 * scene.d * scene.c2 * abs(dv[0])
