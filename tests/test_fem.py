"""Space discretisation against closed forms (SPEC §8)."""

import numpy as np
import pytest
import scipy.sparse.linalg as spl

from brake_mol.fem import BeamFEM, HeatFEM, cantilever_beta
from brake_mol.fem.banded import ldl_factor, ldl_solve, sym_band_matvec

#: closed forms, balances, convergence orders: run in every CI configuration
pytestmark = pytest.mark.reference


def test_cantilever_beta_roots():
    # cos β cosh β = −1; the SPEC quotes β to 5 digits
    np.testing.assert_allclose(cantilever_beta(), [1.8751, 4.6941, 7.8548], atol=6e-5)


def test_cantilever_frequencies_40_elements():
    c2 = 100.0
    exact = cantilever_beta(3) ** 2 * np.sqrt(c2)
    rel = BeamFEM(40).natural_frequencies(c2, 3) / exact - 1.0
    # Hermite cubics with consistent mass approach from above (Rayleigh–Ritz)
    assert np.all(rel > -5e-8)
    assert abs(rel[0]) < 1e-7 and abs(rel[1]) < 1e-6
    # the third mode's discretisation error on 40 elements is 1.03e-6 for this element
    assert abs(rel[2]) < 1.1e-6


def test_cantilever_frequency_order_four():
    exact = cantilever_beta(3) ** 2
    errs = np.array([BeamFEM(n).natural_frequencies(1.0, 3) / exact - 1 for n in (5, 10, 20, 40)])
    # modes 2 and 3 (mode 1 reaches round-off at 40 elements)
    orders = np.log2(errs[:-1, 1:] / errs[1:, 1:])
    assert np.all((orders > 3.7) & (orders < 4.3)), orders


@pytest.mark.parametrize("n", [1, 3, 17])
def test_static_tip_deflection_is_exact(n):
    beam = BeamFEM(n)
    c2, F = 7.0, 2.5
    u = spl.spsolve((c2 * beam.stiffness).tocsc(), F * beam.tip_load)
    assert u[0] == pytest.approx(F / (3 * c2), rel=1e-12)
    # the whole deflection curve is the cubic F/(6c²)(1−x)²(2+x) at the nodes
    x = beam.x
    np.testing.assert_allclose(
        u[0::2], F / (6 * c2) * (1 - x) ** 2 * (2 + x), rtol=1e-10, atol=1e-14
    )


def test_steady_tip_flux_temperature():
    heat = HeatFEM(25)
    kB, q = 10.0, 3.0
    th = spl.spsolve((kB * heat.stiffness).tocsc(), q * heat.tip_load)
    np.testing.assert_allclose(th, q * (1 - heat.x) / kB, rtol=1e-12)
    # the P1 integral weights integrate it exactly: ∫ q(1-x)/kB dx = q/(2 kB)
    assert heat.integral_weights @ th == pytest.approx(q / (2 * kB), rel=1e-12)
    # the paper's right-endpoint sum leaves out the tip node and is low by h/2 θ(0)
    assert heat.right_endpoint_weights @ th == pytest.approx(q / (2 * kB) - heat.dx / 2 * q / kB)


def test_matrices_integrate_exact_fields():
    beam, heat = BeamFEM(8), HeatFEM(8)
    # Σ of the free hats is 1 − φ_n, and ∫(1 − φ_n)² dx = 1 − h + h/3
    ones_t = np.ones(heat.ndof)
    assert ones_t @ heat.mass @ ones_t == pytest.approx(1 - 2 * heat.dx / 3, rel=1e-13)
    # w = (1 − x)² satisfies the clamp and lies in the cubic space: exact energies
    w = np.zeros(beam.ndof)
    w[0::2] = (1 - beam.x) ** 2
    w[1::2] = -2 * (1 - beam.x)
    assert w @ beam.mass @ w == pytest.approx(1.0 / 5.0, rel=1e-12)  # ∫(1−x)⁴ dx
    assert w @ beam.stiffness @ w == pytest.approx(4.0, rel=1e-12)  # ∫ (w_xx)² = ∫ 4


def test_band_ldl_solve_and_product_match_scipy():
    beam = BeamFEM(30)
    A = beam.mass + 1e-3 * beam.stiffness
    from brake_mol.fem.banded import to_lower_band

    ab = to_lower_band(A, 3)
    L, D = ldl_factor(ab)
    rng = np.random.default_rng(0)
    b = rng.standard_normal(beam.ndof)
    x = b.copy()
    ldl_solve(L, D, x)
    np.testing.assert_allclose(A @ x, b, rtol=1e-10, atol=1e-10)
    out = np.empty_like(b)
    sym_band_matvec(ab, b, out)
    np.testing.assert_allclose(out, A @ b, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("n", [1, 2, 7, 1000])
def test_bending_force_from_differences_is_K_b(n):
    """The difference form of K_b w, its tip row and wᵀK_b w equal the assembled matrix's."""
    from brake_mol.fem.beam import add_bending_force, bending_energy, tip_bending_force

    beam = BeamFEM(n)
    w = np.random.default_rng(n).standard_normal(2 * n)
    out = np.zeros(2 * n)
    add_bending_force(w, n, out)
    Kw = beam.stiffness @ w
    assert np.allclose(out, Kw, rtol=1e-12, atol=1e-12 * np.abs(Kw).max())
    assert tip_bending_force(w, n) == pytest.approx(Kw[0], rel=1e-12)
    assert bending_energy(w, n) == pytest.approx(w @ Kw, rel=1e-10)


def test_bending_force_keeps_its_digits_on_the_paper_mesh():
    """On 1000 elements the band product K_b w loses digits to cancellation (terms
    12|w|/Δx³ ≈ 1e10|w| add up to forces ≈ Δx|∂⁴w|): 7e-7 of the largest force for a smooth
    cantilever shape; the difference form's error is 2e-10. Reference: the same K_b w in
    exact rational arithmetic (the benchmark's, validation/stop_time_trust.py)."""
    from conftest import load_validation

    (row,) = load_validation("stop_time_trust").elastic_rounding([1000])
    assert row["band product"] > 1e-8, row  # the cancellation is real
    assert row["differences"] < 1e-9 and row["differences"] < row["band product"] / 1e3, row
