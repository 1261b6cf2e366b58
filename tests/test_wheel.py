"""Wheel temperature: closed form, heat balance, lumped vs field (issue 4, staggered part)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.special import erfc

import brake_mol as bm
from brake_mol.wheel import WheelField, WheelMesh, lumped_wheel, wheel_field


def _recorded(scene, power, t_end, u=0.0, omega=0.0, n=51):
    """A mechanics record with constant frictional power (what wheel_field reads)."""
    t = np.linspace(0.0, t_end, n)
    return SimpleNamespace(scene=scene, t=t, frictional_power=np.full(n, power),
                           tip_displacement=np.full(n, u), omega=np.full(n, omega))


def test_fourier_solve_is_exact():
    scene = bm.Scene()
    F = WheelField(scene, WheelMesh.for_scene(scene, per_radius=1.0))
    rhs = np.random.default_rng(3).standard_normal(F.mesh.size)
    z = F.solver(1.5, 0.01)(rhs)
    np.testing.assert_allclose((1.5 * F.M + 0.01 * F.A) @ z, rhs, atol=1e-10)


def test_stationary_patch_against_carslaw_jaeger():
    """ω = 0, thick insulated wheel: centre temperature under a uniform disc flux on a
    half-space, T = 2q√(κt)/K (1/√π − ierfc(a / 2√(κt))), before heat reaches the far faces."""
    scene = bm.Scene(wheel_thickness=0.1, h_exchange=0.0, gamma=0.5, t_end=0.5)
    rec = _recorded(scene, 2.0, 0.5)  # (1 − γ) P_f = 1 into the wheel
    mesh = WheelMesh.for_scene(scene, per_radius=4.0)
    W = wheel_field(rec, mesh=mesh, dt=0.0025, snapshot_times=[0.5])
    F = WheelField(scene, mesh)
    nr, nphi, nx = mesh.shape
    full = np.zeros((nr, nphi, nx))
    full[:, :, -1] = W.snapshots[-1]
    nodes, w = F.face_values(np.array([scene.h]), np.array([math.pi / 2]))
    Tc = float(np.sum(w * full.ravel()[nodes]))
    k, a, t = scene.k_wheel, scene.patch_radius, 0.5
    q = 1.0 / (math.pi * a * a)
    ierfc = lambda x: math.exp(-x * x) / math.sqrt(math.pi) - x * erfc(x)
    exact = 2 * q * math.sqrt(k * t) / k * (1 / math.sqrt(math.pi) - ierfc(a / (2 * math.sqrt(k * t))))
    assert Tc == pytest.approx(exact, rel=1e-2)
    # insulated: every joule stays in the wheel
    assert W.heat[-1] == pytest.approx(0.5, rel=1e-12)


def test_heat_balance_with_rotation_and_robin_loss():
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.3)
    sol = bm.simulate(scene, method="ida", rtol=1e-6, fields=False, wheel=False)
    W = wheel_field(sol, mesh=WheelMesh.for_scene(scene, per_radius=2.0))
    H, qin, qout = W.heat, W.heat_in, W.heat_lost
    assert qout[-1] > 0.01 * qin[-1]
    # BDF2 conserves exactly: 1.5 ΔH_N − 0.5 ΔH_{N−1} = heat in − heat lost since step 1
    lhs = 1.5 * (H[2:] - H[1]) - 0.5 * (H[1:-1] - H[0])
    rhs = (qin[2:] - qin[1]) - (qout[2:] - qout[1])
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-12 * qin[-1])

    # the heat that entered is (1 − γ) ∫ P_f dt of the mechanics
    pin = np.trapezoid((1 - scene.gamma) * sol.frictional_power, sol.t)
    assert W.heat_in[-1] == pytest.approx(pin, rel=1e-2)


def test_lumped_equals_field_average_for_fast_conduction():
    scene = bm.Scene(k_wheel=50.0, t_end=0.5, h_exchange=0.5)
    rec = _recorded(scene, 2.0, 0.5, omega=5.0)
    W = wheel_field(rec, mesh=WheelMesh.for_scene(scene, per_radius=1.0), dt=0.005)
    L = lumped_wheel(rec)
    F = WheelField(scene, WheelMesh.for_scene(scene, per_radius=1.0))
    V_field = F.volume_weights.sum()
    avg = W.heat / V_field
    # same heat input; the field's annulus (insulated hole r < R/15) has 0.4 % less volume
    # (the first two BDF2 steps carry the start-up error of the field run)
    np.testing.assert_allclose(avg[3:], np.interp(W.t, L.t, L.contact_temperature)[3:], rtol=2e-2)


def test_lumped_closed_form_constant_power():
    scene = bm.Scene(t_end=2.0, h_exchange=0.3)
    rec = _recorded(scene, 4.0, 2.0, n=201)
    L = lumped_wheel(rec)
    V = math.pi * scene.R ** 2 * scene.wheel_thickness
    A = 2 * math.pi * scene.R ** 2 + 2 * math.pi * scene.R * scene.wheel_thickness
    lam, P = scene.h_exchange * A / V, (1 - scene.gamma) * 4.0
    np.testing.assert_allclose(L.contact_temperature, P / (V * lam) * (1 - np.exp(-lam * rec.t)),
                               rtol=1e-10)


def test_simulate_attaches_the_wheel_and_stop_time_skips_it():
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.2, wheel_model="lumped")
    sol = bm.simulate(scene, method="ida")
    assert sol.wheel.model == "lumped" and sol.wheel_heat[-1] > 0
    with pytest.raises(AttributeError, match="wheel_model"):
        bm.simulate(scene.replace(wheel_model="none"), method="ida").wheel_heat


def test_wheel_plots_and_cli(tmp_path):
    from brake_mol.cli import main

    png = tmp_path / "w.png"
    assert main(["run", "example1", "--set", "n_elements=10", "--set", "t_end=0.3",
                 "--set", "wheel_model=field", "--set", "patch_radius=0.02",
                 "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000
    assert (tmp_path / "w_face.png").stat().st_size > 10_000
