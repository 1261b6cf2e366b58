"""Stability of steady sliding (brake_mol.analysis): the complex eigenvalues of the beam
linearised about it, against the Kelvin–Voigt cantilever's closed form, first-order
perturbation theory, an independent modal calculation with the analytic mode shapes, and
the transient runs they predict."""

import math

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.analysis.pencil import BeamPencil
from brake_mol.analysis.sliding import sliding_point
from brake_mol.fem import beam_modes, cantilever_beta


def _beta(n: int) -> np.ndarray:
    """β_n of cos β cosh β = −1: the first ten solved, the rest (n − ½)π (to 1e-15)."""
    b = (np.arange(1, max(n, 10) + 1) - 0.5) * np.pi
    b[:10] = cantilever_beta(10)
    return b[:n]


def _kv_roots(c2: float, d: float, beta: np.ndarray) -> np.ndarray:
    w = math.sqrt(c2) * beta**2
    z = d * w / 2
    return -z * w + 1j * w * np.sqrt(1 - z**2)


@pytest.mark.reference
def test_constant_friction_gives_the_kelvin_voigt_cantilever_at_the_mesh_rate():
    """λ2 = 0: μ does not depend on the slip, the tip has no dashpot and the eigenvalues are
    the cantilever's, ω_n = c β_n², ζ_n = d ω_n / 2, converging as Δx⁴; the mesh error bar
    covers the true error."""
    exact = _kv_roots(100.0, 1e-3, _beta(3))
    errors = []
    for n in (5, 10, 20, 40):
        scene = bm.Scene.paper_example(1).replace(lambda2=0.0, n_elements=n)
        r = bm.stability(scene)
        assert r.sliding.tip_damping == 0.0
        s = r.eigenvalues[:3]
        err = np.abs(s - exact)
        errors.append(err)
        assert np.all(err <= 2.0 * r.mesh_error[:3] + 1e-9 * np.abs(exact)), n
        assert abs(r.eigenvalues[0]) == pytest.approx(10 * 1.8751040687**2, rel=2e-5)  # n = 5
        assert r.damping_ratios[0] == pytest.approx(1e-3 * 10 * 1.8751040687**2 / 2, rel=3e-5)
        assert r.stable
    errors = np.array(errors)
    order = np.log2(errors[:-1] / errors[1:])
    assert np.all((order[:, :2] > 3.8) & (order[:, :2] < 4.2)), order


@pytest.mark.reference
def test_first_order_perturbation_of_the_least_stable_mode():
    """A small tip negative damping c_neg moves the first root's real part by
    c_neg φ₁(0)²/2 (unit modal mass) to second order in c_neg."""
    n = 20
    lam, Phi = beam_modes(n, 1)
    P = BeamPencil(n, 100.0, 1e-3, 8)
    base = P.roots(0.0)[0][0].real
    gaps = []
    for c_neg in (1e-3, 2e-3, 4e-3):
        s = P.roots(-c_neg)[0][0]
        gaps.append(abs(s.real - (base + c_neg * Phi[0, 0] ** 2 / 2)))
    gaps = np.array(gaps)
    assert Phi[0, 0] ** 2 == pytest.approx(4.0, rel=1e-5)  # the free end of a unit mode: 2
    assert np.all(gaps < 0.5 * np.array([1e-3, 2e-3, 4e-3]) ** 2)
    assert gaps[1] / gaps[0] > 3.5 and gaps[2] / gaps[1] > 3.5  # at least second order


def test_the_modal_receptance_is_the_whole_mesh_s():
    """The receptance summed over the modes (with the static rest of those above them)
    equals one banded solve of the whole pencil."""
    for n in (20, 60):
        P = BeamPencil(n, 100.0, 1e-3, 8)
        for s in (6 + 34j, 5j, -100 + 200j, 0.3 + 0j):
            G, _ = P.receptance(s)
            assert G == pytest.approx(P.receptance_banded(s), rel=2e-7)


@pytest.mark.reference
def test_example_2_threshold_against_an_analytic_modal_calculation():
    """Example 2 slides stably at ω0 = 100 and turns unstable as ω falls; the threshold speed
    on a fine mesh agrees with the same characteristic equation 1 − s c_neg G(s) = 0 summed
    over 4000 analytic cantilever modes (φ_n(0)² = 4), found independently."""
    scene = bm.Scene.paper_example(2)
    beta = _beta(4000)

    def growth_analytic(w):
        mu = 0.4 * math.exp(-0.1 * 0.1 * w)  # (4.8) at θ = 0
        c_neg = 0.1 * mu * 10.0
        s = -0.3 + 35.16j
        for _ in range(60):
            q = s * s + (1 + s * 1e-3) * 100.0 * beta**4
            G = np.sum(4.0 / q)
            dG = -np.sum(4.0 * (2 * s + 1e-3 * 100.0 * beta**4) / q**2)
            step = (1 - s * c_neg * G) / (-c_neg * (G + s * dG))
            s -= step
            if abs(step) < 1e-14:
                break
        return s.real

    import scipy.optimize as so

    analytic = so.brentq(growth_analytic, 20.0, 30.0, xtol=1e-12)
    smap = bm.stability_map(scene, omega=np.linspace(100, 5, 40), n_elements=40)
    (th,) = smap.thresholds
    assert th["becomes"] == "unstable" and th["mode"] == 1
    assert th["omega"] == pytest.approx(analytic, rel=1e-6)
    assert th["omega"] == pytest.approx(25.797, abs=1e-3)
    assert bm.stability(scene, n_elements=40).stable
    assert not bm.stability(scene, omega=20.0, n_elements=40).stable


@pytest.mark.reference
@pytest.mark.parametrize("example, stable", [(1, False), (2, True), (3, False), (4, False)])
def test_the_paper_examples_verdicts_at_the_start(example, stable):
    """λ2 = 0.1, p* = 100, ω0 = 10 (Examples 1, 3, 4): c_neg = λ2 μ p* = 3.62 against the
    threshold d c² β₁⁴/4 = 0.309: unstable; Example 2 (p* = 10, ω0 = 100): c_neg = 0.147."""
    scene = bm.Scene.paper_example(example).replace(n_elements=20)
    r = bm.stability(scene)
    assert r.stable is stable
    assert r.unstable.sum() == (0 if stable else 1)
    c_neg = 0.1 * 0.4 * math.exp(-0.1 * 0.1 * scene.omega0) * scene.p_star
    assert r.negative_damping == pytest.approx(c_neg, rel=1e-12)
    # first-order estimate −d ω₁²/2 + 2 c_neg has the verdict's sign here
    w1 = 10 * 1.8751040687**2
    assert (-1e-3 * w1**2 / 2 + 2 * c_neg < 0) is stable


def test_the_regularised_sign_s_dashpot_is_the_slope_of_its_force():
    """friction='regularised': c_tip = dF/ds of F(s) = μ(|s|_ε) H sgn_ε(s), checked by central
    differences, near the regularisation (s ~ ε) where its viscous part dominates."""
    from brake_mol.physics.friction import mu_law_value

    scene = bm.Scene.paper_example(1).replace(friction="regularised", eps=0.05)
    for w in (0.2, 1.0, 10.0):
        sp = sliding_point(scene, w, 0.3, 80.0)

        def force(s):
            sg = math.tanh(s / scene.eps)
            return mu_law_value(scene, s * sg, 0.3) * 80.0 * sg

        s0, h = scene.h * w, 1e-6
        fd = (force(s0 + h) - force(s0 - h)) / (2 * h)
        assert sp.tip_damping == pytest.approx(fd, rel=1e-6, abs=1e-9)
    exact = sliding_point(scene.replace(friction="switching"), 10.0, 0.3, 80.0)
    assert sp.tip_damping == pytest.approx(exact.tip_damping, rel=1e-6)  # s = 1 ≫ ε
    assert sliding_point(scene, 0.2, 0.3, 80.0).tip_damping > 0  # s = 0.02 < ε: damping


def test_bad_operating_points_are_refused_in_one_line():
    scene = bm.Scene.paper_example(1).replace(n_elements=10)
    for kw, word in (
        ({"omega": 0.0}, "omega = 0"),
        ({"omega": -1.0}, "omega = -1"),
        ({"pressure": -2.0}, "pressure = -2"),
        ({"tip_temperature": math.nan}, "tip_temperature = nan"),
    ):
        with pytest.raises(bm.SceneError, match=word):
            bm.stability(scene, **kw)
    with pytest.raises(bm.SceneError, match="n_modes"):
        bm.stability(scene, n_modes=0)


@pytest.mark.reference
def test_a_map_along_a_run_starts_at_the_run_s_initial_state():
    """stability_map(solution) follows the run's ω, θ(0) and p; at t = 0 it is the
    analysis of the scene's initial state, and Example 2's 3 s stay stable."""
    scene = bm.Scene.paper_example(2).replace(n_elements=10)
    sol = bm.simulate(scene, fields=False, t_eval=np.linspace(0, 3, 31))
    smap = bm.stability_map(sol)
    assert smap.t[0] == 0.0 and smap.t.size == 31
    r0 = bm.stability(scene)
    assert smap.growth_rates[0, 0] == pytest.approx(r0.growth_rates[0], rel=1e-10)
    assert not smap.unstable.any() and smap.thresholds == []
    assert "stable throughout" in str(smap)


@pytest.mark.reference
def test_physical_scene_stability_in_si():
    """A steel pin (issue 37): λ2 = 0, so the eigenvalues are the cantilever's, in Hz:
    (β₁²/2π) √(EI/(ρA L⁴)); a loss factor ℓ gives the first mode ζ = ℓ/2."""
    pin = dict(
        youngs_modulus=210e9, density=7850.0, length=0.1, width=0.01, height=0.01,
        conductivity=50.0, heat_capacity=460.0, inertia=0.02, wheel_radius=0.15,
        wheel_thickness=0.02, wheel_density=7850.0, wheel_conductivity=50.0,
        wheel_heat_capacity=460.0, arm=0.03, force=200.0, omega0=100.0, lambda1=0.35,
    )  # fmt: skip
    EI, rhoA = 210e9 * 0.01**4 / 12, 7850 * 1e-4
    f1 = 1.8751040687**2 / (2 * math.pi) * math.sqrt(EI / (rhoA * 0.1**4))
    r = bm.stability(bm.Scene.from_physical(**pin, n_elements=20))
    assert r.units == "SI"
    assert r.frequencies[0] == pytest.approx(f1, rel=1e-6)
    assert r.verdict.startswith("marginal")  # undamped, constant μ
    assert r.omega == pytest.approx(100.0) and r.pressure == pytest.approx(200.0)
    assert r.tip_temperature == pytest.approx(293.15)
    lossy = bm.stability(bm.Scene.from_physical(**pin, loss_factor=2e-3, n_elements=20))
    assert lossy.damping_ratios[0] == pytest.approx(1e-3, rel=1e-5)
    assert lossy.stable and "Hz" in str(lossy) and "rad/s" in str(lossy)
    eta = 2e-3 * 210e9 / (2 * math.pi * f1)
    same = bm.Scene.from_physical(**pin, viscosity=eta, n_elements=20)
    assert same.d == pytest.approx(bm.Scene.from_physical(**pin, loss_factor=2e-3).d, rel=1e-9)
    with pytest.raises(bm.SceneError, match="viscosity .* and loss_factor"):
        bm.Scene.from_physical(**pin, loss_factor=2e-3, viscosity=1.0)
