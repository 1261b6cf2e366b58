"""Wheel temperature: closed form, heat balance, lumped vs field (issue 4, staggered part)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.integrate import trapezoid  # numpy's is 2.0+; scipy's on every supported install
from scipy.special import erfc

import brake_mol as bm
from brake_mol.wheel import WheelField, WheelMesh, lumped_wheel, wheel_field

#: closed forms, balances, convergence orders: run in every CI configuration
pytestmark = pytest.mark.reference


def _recorded(scene, power, t_end, u=0.0, omega=0.0, n=51):
    """A mechanics record with constant frictional power (what wheel_field reads)."""
    t = np.linspace(0.0, t_end, n)
    return SimpleNamespace(
        scene=scene,
        t=t,
        frictional_power=np.full(n, power),
        tip_displacement=np.full(n, u),
        omega=np.full(n, omega),
        slip=np.full(n, scene.h * omega),
    )


def _orders(values):
    d = np.abs(np.diff(values))
    return np.log2(d[:-1] / d[1:])


MASSES = ("lumped", "mixed", "consistent")


@pytest.mark.parametrize("mass", MASSES)
def test_fourier_solve_is_exact(mass):
    scene = bm.Scene()
    F = WheelField(scene, WheelMesh.for_scene(scene, per_radius=1.0, mass=mass))
    rhs = np.random.default_rng(3).standard_normal(F.mesh.size)
    z = F.solver(1.5, 0.01)(rhs)
    np.testing.assert_allclose((1.5 * F.M + 0.01 * F.A) @ z, rhs, atol=1e-10)


@pytest.mark.parametrize("mass", MASSES)
def test_modes_diagonalise_the_wheel_operators(mass):
    """V is M-orthonormal and VᵀA = ΛVᵀM; the face-only load projection and face
    reconstruction equal the full transforms; the steady state Λ⁻¹Vᵀf solves A θ = f."""
    import scipy.sparse.linalg as spl

    scene = bm.Scene(patch_radius=0.02)
    F = WheelField(scene, WheelMesh.for_scene(scene, per_radius=1.0, mass=mass))
    T = F.modes()
    rng = np.random.default_rng(2)
    th = rng.standard_normal(F.mesh.size)
    eta = T.coefficients(th, F.M)
    np.testing.assert_allclose(T.field(eta), th, atol=1e-12)  # V Vᵀ M = I
    np.testing.assert_allclose(
        T.project(F.A @ th), T.lam * eta, rtol=1e-10, atol=1e-11 * abs(T.lam * eta).max()
    )  # VᵀA = ΛVᵀM
    assert T.lam.min() > 0  # Robin loss: A is SPD
    f = F.patch_load(0.01, 0.3, 1.0)
    nodes, w, *_ = F.patch(0.01, 0.3)
    out = np.zeros(T.lam.shape + (2,))
    T.face_load(nodes.copy(), w.copy(), out)
    g = T.project(f)
    np.testing.assert_allclose(out[..., 0] + 1j * out[..., 1], g, atol=1e-14 * abs(g).max())
    steady = spl.spsolve(F.A.tocsc(), f)
    np.testing.assert_allclose(T.field(g / T.lam), steady, atol=1e-11 * abs(steady).max())
    np.testing.assert_allclose(T.face(g / T.lam), F.face(steady), atol=1e-11 * abs(steady).max())


def test_stationary_patch_against_carslaw_jaeger():
    """ω = 0, thick insulated wheel: centre temperature under a uniform disc flux on a
    half-space, T = 2q√(κt)/K (1/√π − ierfc(a / 2√(κt))), before heat reaches the far faces.
    Measured (mixed mass): −0.51 % at 2 elements per patch radius, −0.21 % at 4."""
    scene = bm.Scene(wheel_thickness=0.1, h_exchange=0.0, gamma=0.5, t_end=0.5)
    rec = _recorded(scene, 2.0, 0.5)  # (1 − γ) P_f = 1 into the wheel
    k, a, t = scene.k_wheel, scene.patch_radius, 0.5
    q = 1.0 / (math.pi * a * a)
    ierfc = lambda x: math.exp(-x * x) / math.sqrt(math.pi) - x * erfc(x)
    exact = (
        2 * q * math.sqrt(k * t) / k * (1 / math.sqrt(math.pi) - ierfc(a / (2 * math.sqrt(k * t))))
    )
    err = []
    for pr in (2.0, 4.0):
        mesh = WheelMesh.for_scene(scene, per_radius=pr)
        W = wheel_field(rec, mesh=mesh, dt=0.0025, snapshot_times=[0.5])
        F = WheelField(scene, mesh)
        nr, nphi, nx = mesh.shape
        full = np.zeros((nr, nphi, nx))
        full[:, :, -1] = W.snapshots[-1]
        nodes, w = F.face_values(np.array([scene.h]), np.array([math.pi / 2]))
        err.append(float(np.sum(w * full.ravel()[nodes])) / exact - 1)
        # insulated: every joule stays in the wheel
        assert W.heat[-1] == pytest.approx(0.5, rel=1e-12)
    assert abs(err[0]) < 1e-2 and abs(err[1]) < 0.5 * abs(err[0])


def test_heat_balance_with_rotation_and_robin_loss():
    """Modal: ∫θ_w − ∫θ_w0 = heat in − heat lost to rounding (the steps are exact, the loss
    integrated exactly mode by mode); BDF2 conserves its own heat content exactly."""
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.3, R=0.25)
    sol = bm.simulate(scene, method="ida", rtol=1e-6, fields=False, wheel=False)
    mesh = WheelMesh.for_path(scene, sol, per_radius=1.0)
    M = wheel_field(sol, mesh=mesh)
    assert M.heat_lost[-1] > 0.01 * M.heat_in[-1]
    np.testing.assert_allclose(M.heat, M.heat_in - M.heat_lost, rtol=0, atol=1e-12 * M.heat_in[-1])
    # the loss is an independent integral: it equals h* ∫(θ − θ_amb) dS dt of the face fields
    W = wheel_field(sol, mesh=mesh, integrator="bdf2")
    H, qin, qout = W.heat, W.heat_in, W.heat_lost
    assert qout[-1] > 0.01 * qin[-1]
    # BDF2 conserves exactly: 1.5 ΔH_N − 0.5 ΔH_{N−1} = heat in − heat lost since step 1
    lhs = 1.5 * (H[2:] - H[1]) - 0.5 * (H[1:-1] - H[0])
    rhs = (qin[2:] - qin[1]) - (qout[2:] - qout[1])
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-12 * qin[-1])

    # the heat that entered is (1 − γ) ∫ P_f dt of the mechanics
    pin = trapezoid((1 - scene.gamma) * sol.frictional_power, sol.t)
    assert W.heat_in[-1] == pytest.approx(pin, rel=1e-2)
    assert M.heat_in[-1] == pytest.approx(pin, rel=1e-3)
    # the two integrators describe the same field
    assert M.heat[-1] == pytest.approx(W.heat[-1], rel=1e-2)


def test_lumped_equals_field_average_for_fast_conduction():
    scene = bm.Scene(k_wheel=50.0, t_end=0.5, h_exchange=0.5)
    rec = _recorded(scene, 2.0, 0.5, omega=5.0)
    W = wheel_field(rec, mesh=WheelMesh.for_scene(scene, per_radius=1.0), dt=0.005)
    L = lumped_wheel(rec)
    F = WheelField(scene, WheelMesh.for_scene(scene, per_radius=1.0))
    V_field = F.volume_weights.sum()
    avg = W.heat / V_field
    # same heat input; the field's annulus (insulated hole r < R/15) has 0.4 % less volume
    np.testing.assert_allclose(np.interp(L.t, W.t, avg)[1:], L.contact_temperature[1:], rtol=1e-2)


def test_lumped_closed_form_constant_power():
    scene = bm.Scene(t_end=2.0, h_exchange=0.3)
    rec = _recorded(scene, 4.0, 2.0, n=201)
    L = lumped_wheel(rec)
    V = math.pi * scene.R**2 * scene.wheel_thickness
    A = 2 * math.pi * scene.R**2 + 2 * math.pi * scene.R * scene.wheel_thickness
    lam, P = scene.h_exchange * A / V, (1 - scene.gamma) * 4.0
    np.testing.assert_allclose(
        L.contact_temperature, P / (V * lam) * (1 - np.exp(-lam * rec.t)), rtol=1e-10
    )


def test_simulate_attaches_the_wheel_and_stop_time_skips_it():
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.2, wheel_model="lumped")
    sol = bm.simulate(scene, method="ida")
    assert sol.wheel.model == "lumped" and sol.wheel_heat[-1] > 0
    with pytest.raises(AttributeError, match="wheel_model"):
        bm.simulate(scene.replace(wheel_model="none"), method="ida").wheel_heat  # noqa: B018


def test_wheel_plots_and_cli(tmp_path):
    from brake_mol.cli.main import main

    png = tmp_path / "w.png"
    assert (
        main(
            [
                "run",
                "example1",
                "--set",
                "n_elements=10",
                "--set",
                "t_end=0.1",
                "--set",
                "wheel_model=field",
                "--set",
                "patch_radius=0.02",
                "--set",
                "R=0.25",
                "--wheel-resolution",
                "0.5",
                "--plot",
                str(png),
            ]
        )
        == 0
    )
    assert png.stat().st_size > 10_000
    assert (tmp_path / "w_face.png").stat().st_size > 10_000
    assert (tmp_path / "w_track.png").stat().st_size > 10_000
    # the monolithic coupling from the command line, with chosen snapshot times
    assert (
        main(
            [
                "run",
                "example1",
                "--set",
                "n_elements=10",
                "--set",
                "t_end=0.05",
                "--set",
                "wheel_model=field",
                "--set",
                "R=0.25",
                "--wheel-coupling",
                "monolithic",
                "--wheel-resolution",
                "0.5",
                "--wheel-times",
                "0.02,0.05",
                "--plot",
                str(png),
            ]
        )
        == 0
    )
    assert main(["run", "example1", "--wheel-coupling", "monolithic"]) == 2  # needs field
    assert main(["run", "example1", "--wheel-integrator", "bdf2"]) == 2
    assert (
        main(
            [
                "run",
                "example1",
                "--set",
                "n_elements=10",
                "--set",
                "t_end=0.05",
                "--set",
                "wheel_model=field",
                "--set",
                "R=0.25",
                "--wheel-integrator",
                "bdf2",
                "--wheel-resolution",
                "0.5",
            ]
        )
        == 0
    )


def test_tensor_product_operators_match_the_sparse_matrices():
    scene = bm.Scene(patch_radius=0.02)
    F = WheelField(scene, WheelMesh.for_scene(scene, per_radius=1.0))
    rng = np.random.default_rng(7)
    v, w = rng.standard_normal((2, F.mesh.size))
    np.testing.assert_allclose(
        F.apply(0.7, v, 1.3, w),
        0.7 * (F.M @ v) + 1.3 * (F.A @ w),
        rtol=1e-12,
        atol=1e-12 * abs(F.A @ w).max(),
    )
    # A 1 = Robin only (conduction annihilates constants); its column sums are the loss weights
    np.testing.assert_allclose(F.A @ F.ones, F.robin @ F.ones, atol=1e-12)
    assert F.robin_weights.sum() == pytest.approx(
        scene.h_exchange
        * (
            2 * math.pi * (scene.R**2 - F.mesh.r[0] ** 2)
            + 2 * math.pi * scene.R * scene.wheel_thickness
        ),
        rel=1e-12,
    )


def test_patch_weights_sum_to_one_and_their_derivatives():
    scene = bm.Scene()
    F = WheelField(scene, WheelMesh.for_scene(scene, per_radius=2.0))
    nodes, w, wu, wa, off = (x.copy() if hasattr(x, "copy") else x for x in F.patch(0.013, 0.4))
    assert w.sum() == pytest.approx(1.0, abs=1e-12) and off == 0.0
    assert np.all(nodes % F.mesh.x.size == F.mesh.x.size - 1)  # on the face x = 0
    # derivatives against central differences of the load (a smooth functional of them)
    g = np.random.default_rng(1).standard_normal(F.mesh.size)
    load = lambda u, a: F.patch_load(u, a, 1.0) @ g
    h = 1e-7
    assert (wu @ g[nodes]) == pytest.approx(
        (load(0.013 + h, 0.4) - load(0.013 - h, 0.4)) / (2 * h), rel=1e-3
    )
    assert (wa @ g[nodes]) == pytest.approx(
        (load(0.013, 0.4 + h) - load(0.013, 0.4 - h)) / (2 * h), rel=1e-3
    )
    # beyond the rim: the fraction outside is reported and a warning names the cure
    *_, off = F.patch(0.12, 0.0)
    assert 0.0 < off <= 1.0


@pytest.mark.slow(seconds=16)
def test_peak_and_contact_temperature_converge_in_space_and_time():
    """A patch on a turning wheel (ω = 2, constant power). The nodal peak is bracketed by
    the lumped-mass (below) and consistent-mass (above) fields, and the bracket closes at
    second order in the mesh; the mixed mass sits inside it, and from 4 elements per radius
    on nearer the limit than either;
    the temperature under the patch converges at order ≥ 1.3 in the mesh. In time: the
    modal integrator converges at second order in its load sampling, BDF2 at second order
    in dt, onto the same field."""
    scene = bm.Scene(t_end=0.3, patch_radius=0.02)
    rec = _recorded(scene, 2.0, 0.3, omega=2.0)
    dt = scene.patch_radius / (8 * 2.0 * scene.h)
    peak, contact = {}, {}
    for mass in MASSES:
        runs = [
            wheel_field(
                rec,
                mesh=WheelMesh.for_scene(scene, per_radius=pr, mass=mass),
                dt=dt,
                substeps=4,
                snapshot_times=None,
            )
            for pr in (1, 2, 4, 8)
        ]
        peak[mass] = np.array([W.max_temperature.max() for W in runs])
        contact[mass] = [W.contact_temperature[-1] for W in runs]
    assert np.all(peak["lumped"] < peak["consistent"])
    gap = peak["consistent"] - peak["lumped"]
    assert np.all(np.log2(gap[1:-1] / gap[2:]) > 1.7)  # 1.94, 2.04
    assert gap[-1] < 5e-3 * peak["lumped"][-1]
    assert np.all((peak["mixed"] > peak["lumped"]) & (peak["mixed"] < peak["consistent"]))
    # from 4 per radius on (at 2 it overshoots by 1.3 %, lumped undershoots by 0.4 %)
    limit = 0.5 * (peak["lumped"][-1] + peak["consistent"][-1])
    err = {m: abs(peak[m][2] - limit) for m in MASSES}
    assert err["mixed"] < 0.5 * min(err["lumped"], err["consistent"])  # 11, 29, 50
    for mass in contact:
        assert np.all(_orders(contact[mass]) > 1.3)
    mesh = WheelMesh.for_scene(scene, per_radius=2)
    c = [
        wheel_field(rec, mesh=mesh, dt=dt, substeps=k, snapshot_times=None).contact_temperature[-1]
        for k in (1, 2, 4, 8, 16, 32)
    ]
    o = _orders(c)  # 2.13, 1.69, 2.13, 1.93
    assert np.all(o > 1.6) and 1.8 < o.mean() < 2.2
    runs = [
        wheel_field(
            rec,
            mesh=mesh,
            dt=scene.patch_radius / (f * 2.0 * scene.h),
            snapshot_times=None,
            integrator="bdf2",
        )
        for f in (8, 16, 32, 64)
    ]
    b = [W.contact_temperature[-1] for W in runs]
    assert np.all((_orders(b) > 1.8) & (_orders(b) < 2.2))  # 1.90, 1.98
    # BDF2's error against the modal limit shrinks fourfold per halving of dt
    e = np.abs(np.array(b) - c[-1])
    assert np.all(e[:-1] / e[1:] > 3.0) and e[-1] < 2e-4 * c[-1]


@pytest.fixture(scope="module")
def couplings():
    """Example 1 (R = 0.25: the patch stays on the face) over 0.1 s, both couplings."""
    scene = bm.Scene.paper_example(1).replace(n_elements=20, R=0.25, t_end=0.1, wheel_model="field")
    mesh = WheelMesh.for_scene(scene, per_radius=1.0)
    mono = bm.simulate(scene, rtol=1e-7, wheel_coupling="monolithic", wheel_mesh=mesh)
    nodal = bm.simulate(
        scene, rtol=1e-7, wheel_coupling="monolithic", wheel_mesh=mesh, wheel_basis="nodal"
    )
    stag_ = {"nodal monolithic": nodal}
    stag = {
        dt: bm.simulate(scene, rtol=1e-7, wheel_mesh=mesh, wheel_dt=dt, wheel_integrator="bdf2")
        for dt in (5e-4, 1.25e-4)
    }
    stag["modal"] = bm.simulate(scene, rtol=1e-7, wheel_mesh=mesh)
    stag.update(stag_)
    return scene, mono, stag


@pytest.mark.slow(seconds=14)
def test_monolithic_and_staggered_couplings_agree_and_balance_heat(couplings):
    """Past the first 10 ms (where the flux switches on and θ_w grows like √t) the
    couplings agree to a few 1e-4 of the peak — staggered modal and BDF2, monolithic in the
    eigenmodes and in nodal values — and the BDF2 heat content converges onto the
    monolithic one as dt shrinks. The monolithic run's heat balance holds along the steps,
    and its block-triangular preconditioner is exact (two solves per Newton iteration)."""
    scene, mono, stag = couplings
    W = mono.wheel
    gaps = {}
    for dt, sol in stag.items():
        S = sol.wheel
        keep = S.t >= 0.01
        gaps[dt] = {
            q: np.max(np.abs(np.interp(S.t[keep], W.t, getattr(W, q)) - getattr(S, q)[keep]))
            / np.max(np.abs(getattr(W, q)))
            for q in ("contact_temperature", "max_temperature", "heat")
        }
    # measured (BDF2, dt = 1.25e-4): 1.5e-4, 4.0e-5, 1.5e-5
    assert max(gaps[1.25e-4].values()) < 5e-4
    assert max(gaps["modal"].values()) < 5e-4
    # the monolithic coupling in nodal values and in the eigenmodes: the same field
    # measured 3.8e-5, 1.8e-4 (max: interpolated between different step times), 5.5e-6
    assert max(gaps["nodal monolithic"].values()) < 3e-4
    assert gaps["nodal monolithic"]["heat"] < 3e-5
    assert gaps[5e-4]["heat"] / gaps[1.25e-4]["heat"] > 2 ** (2 * 1.5)  # measured 26
    # the mechanics is the same problem in both (rtol-level agreement)
    sol = stag[1.25e-4]
    assert mono.omega[-1] == pytest.approx(sol.omega[-1], rel=1e-6)
    assert W.heat_in[-1] == pytest.approx(sol.wheel.heat_in[-1], rel=1e-4)

    # (one test with the one above: pytest-xdist would compute the fixture on each worker)
    # d/dt ∫θ_w = (1 − γ)P_f − ∫_Γe h*(θ_w − θ_amb), integrated along the steps
    np.testing.assert_allclose(W.heat, W.heat_in - W.heat_lost, rtol=0, atol=1e-4 * W.heat_in[-1])
    pin = trapezoid((1 - scene.gamma) * mono.frictional_power, mono.t)
    assert W.heat_in[-1] == pytest.approx(pin, rel=1e-12)
    # the block-triangular preconditioner is J⁻¹ at the current iterate: IDA's left-
    # preconditioned GMRES needs its minimum of two preconditioner solves per Newton iteration
    for sol in (mono, couplings[2]["nodal monolithic"]):
        st = sol.stats
        assert st["linear_solves"] / st["residual_evals"] < 2.2
        assert sol.wheel.stats["coupling"] == "monolithic"
    assert W.stats["basis"] == "modal" and mono.stats["wheel_unknowns"] == 2 * W.stats["modes"]


@pytest.mark.parametrize("basis", ["modal", "nodal"])
def test_monolithic_system_composes_mechanics_and_wheel_block(basis):
    """The monolithic system holds the mechanics' IDASystem and a wheel block: its analytic
    J v (J = ∂F/∂Y + c_j ∂F/∂Y') is the derivative of its residual, and the block-triangular
    preconditioner inverts it exactly at the set-up state."""
    from brake_mol.solvers.ida import IDASystem
    from brake_mol.solvers.monolithic import ModalMonolithicSystem, MonolithicSystem
    from brake_mol.wheel import ModalWheelBlock, NodalWheelBlock

    scene = bm.Scene.paper_example(1).replace(n_elements=6, R=0.25, t_end=0.1, wheel_model="field")
    cls = ModalMonolithicSystem if basis == "modal" else MonolithicSystem
    S = cls(scene, mesh=WheelMesh.for_scene(scene, per_radius=1.0))
    assert not isinstance(S, IDASystem) and isinstance(S.mechanics, IDASystem)
    assert isinstance(S.wheel, ModalWheelBlock if basis == "modal" else NodalWheelBlock)
    assert S.size == S.mechanics.layout.size + S.wheel.size
    S.make_solver(rtol=1e-6, atol=None)
    y, yp = S.initial_state()
    y[S.nm] = 0.3  # Θ: the patch between grid lines
    y[S.mechanics.iu[0]] = 2e-3  # u(0)
    y[S.mechanics.iv[0]] = 0.5  # s = hω − v_0 ≠ 0
    sc = np.where(np.isfinite(S.scales()), S.scales(), 1.0)
    v = sc * np.random.default_rng(4).standard_normal(S.size)
    t, cj, eps = 0.01, 40.0, 1e-6
    from brake_mol.solvers.residual import readonly  # as SUNDIALS hands them: no recompile

    F = lambda a, b: (lambda r: (S._resfn(t, readonly(a), readonly(b), r), r)[1])(np.zeros(S.size))
    fd = (F(y + eps * v, yp + cj * eps * v) - F(y - eps * v, yp - cj * eps * v)) / (2 * eps)
    res = F(y, yp)
    y, yp = readonly(y), readonly(yp)
    S._jtsetup(t, y, yp, res, cj)
    Jv = np.zeros(S.size)
    S._jtsolve(t, y, yp, res, readonly(v), Jv, cj)
    # measured ≤ 2e-10 (FD error); leaving out the source's P ∂L terms gives 1e-5 (modal)
    for rows in (slice(0, S.nm), slice(S.nm, S.nm + 1), slice(S.nm + 1, None)):
        np.testing.assert_allclose(Jv[rows], fd[rows], rtol=0, atol=1e-8 * np.abs(fd[rows]).max())
    z = np.zeros(S.size)
    S._psolve(t, y, yp, res, readonly(Jv), z, cj, 0.0)
    np.testing.assert_allclose(z, v, rtol=0, atol=1e-8 * np.abs(v).max())


def test_wheel_option_errors():
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.05, wheel_model="field")
    with pytest.raises(bm.SceneError, match="wheel_coupling"):
        bm.simulate(scene, wheel_coupling="implicit")
    with pytest.raises(bm.SceneError, match="'ida', not 'paper'"):
        bm.simulate(scene, method="paper", wheel_coupling="monolithic")
    with pytest.raises(bm.SceneError, match="wheel_dt"):
        bm.simulate(scene, wheel_coupling="monolithic", wheel_dt=1e-3)
    # the monolithic coupling runs with the exact inclusion (issue 22: test_architecture)
    with pytest.raises(bm.SceneError, match="free wheel"):
        bm.simulate(scene.replace(omega_prescribed=5.0), wheel_coupling="monolithic")
    with pytest.raises(bm.SceneError, match="wheel_basis"):
        bm.simulate(scene, wheel_coupling="monolithic", wheel_basis="fourier")
    with pytest.raises(bm.SceneError, match="integrator"):
        bm.simulate(scene, wheel_integrator="rk4")
    with pytest.raises(bm.SceneError, match="mass"):
        WheelMesh.for_scene(scene, mass="diagonal")
    with pytest.raises(bm.SceneError, match="substeps"):
        wheel_field(_recorded(scene, 1.0, 0.05), mesh=WheelMesh.for_scene(scene, 1.0), substeps=0)


def test_patch_beyond_the_rim_warns():
    from brake_mol.wheel import WheelGeometryWarning

    scene = bm.Scene(R=0.105, patch_radius=0.01)  # track at h = 0.1: the patch overhangs
    with pytest.warns(WheelGeometryWarning, match="Raise R"):
        W = wheel_field(
            _recorded(scene, 2.0, 0.05, omega=1.0),
            mesh=WheelMesh.for_scene(scene, per_radius=1.0),
            dt=0.005,
        )
    assert 0 < W.stats["patch_off_face"] < 1
    # the heat still all enters the wheel: (1 − γ) P_f t = 0.05, and stays in it up to the loss
    assert W.heat_in[-1] == pytest.approx(0.05, rel=1e-12)
    assert W.heat[-1] == pytest.approx(W.heat_in[-1] - W.heat_lost[-1], rel=1e-12)


def test_rotation_sense_matches_the_slip():
    """v = ω(z, −y) (2.14): the face at the contact moves along +y. A tip that rides with the
    wheel (u_t(0) = hω, s = 0) keeps the patch on the same material spot; a tip at rest sees
    the material pass at speed hω (SPEC §1: s = hω − u_t(0))."""
    scene = bm.Scene()
    F = WheelField(scene, WheelMesh.for_scene(scene, per_radius=2.0))
    g = np.random.default_rng(5).standard_normal(F.mesh.size)
    at = lambda u, a: F.patch_load(u, a, 1.0) @ g
    da = 1e-4
    # riding with the wheel: u advances by h·dΘ as the wheel turns by dΘ → load unchanged
    ride = at(scene.h * da, da) - at(0.0, 0.0)
    rest = at(0.0, da) - at(0.0, 0.0)
    # measured 1.5 % (a translated disc is a rotated one up to its quadrature points'
    # spin about the centre); the opposite sense of rotation gives 200 %
    assert abs(ride) < 0.05 * abs(rest)


def test_a_wheel_after_the_mechanics_needs_a_fine_series():
    """The lumped wheel (and the staggered field) are integrated along the saved series:
    with t_eval = [0.5] the lumped wheel came out at θ_w = 0 (against 2441 along the steps),
    silently. A coarse t_eval is refused; a fine one agrees with the steps' series."""
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.5, wheel_model="lumped")
    with pytest.raises(bm.SceneError, match=r"t_eval: 1 output time\(s\), and wheel_model"):
        bm.simulate(scene, t_eval=[0.5])
    steps = bm.simulate(scene, fields=False).wheel_contact_temperature[-1]
    fine = bm.simulate(scene, t_eval=np.linspace(0.0025, 0.5, 200), fields=False)
    # within 1 % (0.31 % measured at 200 times, 0.37 % at 50: the frictional power
    # oscillates between the outputs, the wheel integrates its samples)
    assert fine.wheel_contact_temperature[-1] == pytest.approx(steps, rel=1e-2)
    assert bm.simulate(scene, t_eval=[0.5], wheel=False).t.tolist() == [0.5]
