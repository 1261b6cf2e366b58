"""IDA and CVODE: closed forms, Jacobian, energy, tolerance/mesh/ε convergence, cross-checks."""

import math

import numpy as np
import pytest
from conftest import rigid_beam_scene, rigid_beam_stop_time

import brake_mol as bm
from brake_mol.solvers.ida import IDASystem

#: closed forms, balances, convergence orders: run in every CI configuration
pytestmark = pytest.mark.reference

# Example 1 stopping time on 50 elements, eps = 1e-3 (IDA, rtol = 1e-11; rtol 1e-10 and 1e-11
# with and without the energy quadratures agree to 3e-10 relative)
T_EX1_50 = 4.4805321313


@pytest.mark.parametrize("method", ["ida", "cvode"])
def test_rigid_beam_closed_form(method):
    scene = rigid_beam_scene(eps=1e-8)  # |s| >= h*stop_omega = 1e-4 >> eps: exact sign
    T = rigid_beam_stop_time(scene)
    Ts = bm.stopping_time(scene, method=method, rtol=1e-8)
    assert abs(Ts - T) / T < 1e-6


@pytest.mark.parametrize("energy", [True, False])
def test_analytic_jacobian_matches_finite_differences(energy):
    scene = bm.Scene.paper_example(1).replace(
        friction="regularised", n_elements=5, delta_star=1e-3, eps=0.05
    )
    system = IDASystem(scene, energy=energy)
    N = system.layout.size
    rng = np.random.default_rng(7)
    for trial in range(3):
        y = 0.1 * rng.standard_normal(N)
        y[0] = 2.0 + trial
        yp = rng.standard_normal(N)
        cj = 10.0 ** rng.uniform(0, 4)
        J = system.jacobian_matrix(0.2, y, cj).toarray()
        Jfd = np.zeros((N, N))
        r1, r2 = np.zeros(N), np.zeros(N)
        for k in range(N):
            e = 1e-6 * max(1.0, abs(y[k]))
            y1, y2, p1, p2 = y.copy(), y.copy(), yp.copy(), yp.copy()
            y1[k] += e
            y2[k] -= e
            p1[k] += cj * e
            p2[k] -= cj * e
            system.residual(0.2, y1, p1, r1)
            system.residual(0.2, y2, p2, r2)
            Jfd[:, k] = (r1 - r2) / (2 * e)
        scale = np.abs(Jfd).max(axis=1, keepdims=True) + 1.0
        assert np.max(np.abs(J - Jfd) / scale) < 1e-7
        # the pattern holds every nonzero and the band of the layout
        P = system.pattern.toarray() != 0
        assert np.all(Jfd[~P] == 0.0)
    r, c = np.nonzero(system.pattern.toarray())
    assert (r - c).max() <= system.layout.bandwidths[0]
    assert (c - r).max() <= system.layout.bandwidths[1]


@pytest.mark.parametrize("linsolver", ["band", "sparse"])
def test_sundials_uses_the_analytic_jacobian(linsolver):
    scene = bm.Scene.paper_example(1).replace(friction="regularised", n_elements=8, t_end=0.3)
    sol = bm.simulate(scene, method="ida", rtol=1e-6, linsolver=linsolver)
    st = sol.stats
    assert st["jacobian_evals"] > 0
    assert st["jacobian_evals"] == st["sundials_jacobian_evals"]
    assert st["residual_evals"] == st["sundials_function_evals"]  # no difference quotients


def test_energy_balance_example1():
    rtol = 1e-6
    scene = bm.Scene.paper_example(1).replace(friction="regularised", n_elements=20)
    sol = bm.simulate(scene, method="ida", rtol=rtol, fields=False)
    assert sol.relative_energy_mismatch() < 100 * rtol
    # the tip does outrun the wheel in Example 1: friction reverses, and still the balance holds
    assert np.any(sol.slip < 0)


def test_tolerance_proportionality():
    scene = bm.Scene.paper_example(3).replace(friction="regularised", p_star=50.0)
    ref = bm.stopping_time(scene, method="ida", rtol=1e-11)
    rtols = np.array([1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9])
    errs = np.array([abs(bm.stopping_time(scene, method="ida", rtol=r) - ref) / ref for r in rtols])
    # the error of T* is proportional to rtol on average; a single decade can gain little
    # or much (the step sequence, not the tolerance, decides it), two decades always gain
    slope = np.polyfit(np.log10(rtols), np.log10(errs), 1)[0]
    assert 0.8 < slope < 1.6, (slope, errs)
    assert np.all(errs[2:] < errs[:-2] / 5), errs
    assert errs[-1] < 1e-8


def test_mesh_convergence_example1():
    scene = bm.Scene.paper_example(1).replace(friction="regularised", t_end=20.0)
    T = [
        bm.stopping_time(scene.replace(n_elements=n), method="ida", rtol=1e-9)
        for n in (10, 20, 40, 80)
    ]
    d = np.abs(np.diff(T))
    assert d[0] > d[1] > d[2] and d[2] / T[-1] < 1e-4, (T, d)


def test_eps_study_example1():
    scene = bm.Scene.paper_example(1).replace(friction="regularised", n_elements=50, t_end=20.0)
    T = [
        bm.stopping_time(scene.replace(eps=e), method="ida", rtol=1e-9) for e in (1e-2, 1e-3, 1e-4)
    ]
    d = np.abs(np.diff(T))
    assert d[0] > d[1], (T, d)
    assert abs(T[1] - T_EX1_50) / T_EX1_50 < 1e-7


def test_ida_and_cvode_agree_example1():
    """Both reach the rtol-1e-11 reference within 3-4 of their own tolerance errors at rtol
    1e-8, max(|T − T(1e-10)|, 10|T(1e-9) − T(1e-10)|), measured: IDA 1.75e-6 (3.9e-7
    relative, on numpy 1.24 and 2.4 alike); CVODE 4.4e-5 (numpy 2.4 / numba 0.68) and
    1.7e-5 (numpy 1.24 / numba 0.58), 1e-5 relative: its modal form's error moves with the
    install (T* 4.4805347 against 4.4805145)."""
    scene = bm.Scene.paper_example(1).replace(friction="regularised", n_elements=50, t_end=20.0)
    Ti = bm.stopping_time(scene, method="ida", rtol=1e-8)
    Tc = bm.stopping_time(scene, method="cvode", rtol=1e-8)
    assert abs(Ti - T_EX1_50) / T_EX1_50 < 1.5e-6
    assert abs(Tc - T_EX1_50) / T_EX1_50 < 3e-5


def test_paper_scheme_converges_to_ida_example2():
    """Permanent slip: the fixed-step scheme approaches IDA at first order in dt."""
    scene = bm.Scene.paper_example(2).replace(friction="regularised", n_elements=10, t_end=3.0)
    ref = bm.simulate(scene, method="ida", rtol=1e-10, t_eval=np.linspace(0, 3, 31))
    errs = []
    for dt in (1e-3, 5e-4, 2.5e-4):
        sol = bm.simulate(scene, method="paper", dt=dt, save_every=int(round(0.1 / dt)))
        assert np.allclose(sol.t, ref.t)
        errs.append(
            [
                np.max(np.abs(sol.omega - ref.omega)),
                np.max(np.abs(sol.tip_temperature - ref.tip_temperature)),
            ]
        )
    errs = np.array(errs)
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all((orders > 0.8) & (orders < 1.3)), (errs, orders)


def test_paper_scheme_stop_time_example2_first_order():
    """T* to ω = 99 in Example 2: permanent slip all the way, both methods agree at O(dt).

    (Down to ω = 0.001 the tip outruns the wheel near the end, and at dt = 1e-3 the paper
    scheme's exact-sign friction chatters and the wheel hangs — see the validation report.)
    """
    scene = bm.Scene.paper_example(2).replace(
        friction="regularised", n_elements=10, stop_omega=99.0, t_end=20.0
    )
    ref_sol = bm.simulate(scene, method="ida", rtol=1e-10, fields=False)
    ref = ref_sol.stop_time
    assert ref is not None and np.all(ref_sol.slip > 0)
    errs = np.array(
        [bm.stopping_time(scene, method="paper", dt=dt) - ref for dt in (1e-3, 5e-4, 2.5e-4)]
    )
    orders = np.log2(np.abs(errs[:-1] / errs[1:]))
    assert np.all((orders > 0.7) & (orders < 1.4)), (errs, orders)


def test_outputs_do_not_force_steps():
    scene = bm.Scene.paper_example(3).replace(friction="regularised", p_star=50.0)
    few = bm.simulate(scene, method="ida", rtol=1e-7, t_eval=[0.0, scene.t_end], fields=False)
    many = bm.simulate(
        scene, method="ida", rtol=1e-7, t_eval=np.linspace(0, scene.t_end, 20001), fields=False
    )
    assert few.stop_time == pytest.approx(many.stop_time, rel=1e-12)
    assert many.stats["steps"] == few.stats["steps"]
    assert many.t[-1] == many.stop_time and np.all(np.diff(many.t) > 0)


def test_not_stopped_is_inf_and_none():
    scene = bm.Scene.paper_example(2).replace(friction="regularised", n_elements=10, t_end=1.0)
    with pytest.warns(bm.NoStopWarning, match=r"t_end = 1 \(omega = 9\d\.\d+ there\).*caps"):
        assert bm.stopping_time(scene, method="ida", t_end=1.0) == math.inf
    assert bm.simulate(scene, method="cvode", fields=False).stop_time is None


def test_solver_failure_is_reported():
    scene = bm.Scene.paper_example(1).replace(friction="regularised", n_elements=10)
    with pytest.raises(bm.SolverError) as info:
        bm.simulate(scene, method="ida", rtol=1e-8, max_steps=50)
    msg = str(info.value)
    assert "t =" in msg and "omega" in msg and info.value.t > 0


@pytest.mark.parametrize(
    "opts,field",
    [
        ({"rtol": 0.5}, "rtol"),
        ({"atol": -1.0}, "atol"),
        ({"linsolver": "lu"}, "linsolver"),
        ({"t_eval": [0.0, 99.0]}, "t_eval"),
    ],
)
def test_bad_solver_options(opts, field):
    with pytest.raises(bm.SceneError, match=field):
        bm.simulate(
            bm.Scene.paper_example(1).replace(friction="regularised", n_elements=5),
            method="ida",
            **opts,
        )


def test_user_laws_in_adaptive_methods_and_the_paper_law_after_them():
    """A constant μ gives the rigid-beam closed form ω(t) = ω0 − h μ p t/J with ida and
    cvode, in a fresh process (the kernels come from the on-disk cache as a user's would).
    Kernels specialised for a user law carry names of their own: numba links cached
    kernels' callees by mangled name, and a copy named like the paper-law helper once took its
    place (a user law compiled first made Example 1's P_f 25.0 instead of 36.2): after two
    user laws the paper law's run in the same process equals one in a clean process."""
    import subprocess
    import sys

    code = """
import brake_mol as bm
base = bm.Scene(friction="regularised", c2=1e6, gamma=0.0, alpha=0.0, delta_w=0.0, n_elements=5, t_end=1.0, eps=1e-8)
for mu, methods in ((0.25, ("ida", "cvode")), (0.5, ("ida",))):
    law = bm.FrictionLaw(lambda s, th, mu=mu: mu, name=str(mu))
    for method in methods:
        print(bm.simulate(base.replace(friction_law=law), method=method, rtol=1e-8).omega[-1])
s = bm.Scene.paper_example(1).replace(friction="regularised", n_elements=10, t_end=0.05)
print(bm.simulate(s, rtol=1e-7).frictional_power[3])
"""
    w1, w1_cvode, w2, pf = (
        float(x)
        for x in subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout.split()
    )
    for w in (w1, w1_cvode):
        assert w == pytest.approx(10.0 - 0.1 * 0.25 * 100, rel=1e-7)
    assert w2 == pytest.approx(10.0 - 0.1 * 0.5 * 100, rel=1e-7)
    ref = bm.simulate(
        _s := bm.Scene.paper_example(1).replace(friction="regularised", n_elements=10, t_end=0.05),
        rtol=1e-7,
    ).frictional_power[3]
    assert pf == pytest.approx(ref, rel=1e-9)
