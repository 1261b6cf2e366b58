"""A real brake in SI units (brake_mol.scene.physical): the scales, similarity, a closed form
in SI, unit handling against pint, SI files that read back, and the CF-1.8 checks of every
NetCDF file kind (compliance-checker)."""

import json
import math

import numpy as np
import pytest
from conftest import load_validation

import brake_mol as bm
from brake_mol.solution.units import units_of

#: the worked brake of validation/physical_brake.py: a steel pin (10 × 10 mm, 0.1 m) on a
#: steel disc, 20 N at 100 rpm (handbook steel values; its docstring gives the sources)
BRAKE = load_validation("physical_brake").BRAKE


def test_the_scales_as_documented():
    s = bm.Scene.from_physical(**BRAKE, n_elements=10)
    sc = s.physical.scales()
    A, I = 1e-4, 0.01 * 0.01**3 / 12
    assert sc.time == pytest.approx(0.1**2 * math.sqrt(7850 * A / (2e11 * I)), rel=1e-14)
    assert sc.force == pytest.approx(2e11 * I / 0.1**2, rel=1e-14)
    assert sc.temperature == pytest.approx(sc.force / (7850 * 460 * A), rel=1e-14)
    assert s.c2 == pytest.approx(1.0, rel=1e-14) and s.h == pytest.approx(1.0)
    assert s.p_star == pytest.approx(20.0 / sc.force, rel=1e-14)
    assert s.J == pytest.approx(0.5 * 11.1 * 0.15**2 / (7850 * A * 0.1**3), rel=1e-14)
    assert s.omega0 == pytest.approx(BRAKE["omega0"] * sc.time, rel=1e-14)
    assert s.delta_w == pytest.approx(2e5 * 0.1 / sc.force, rel=1e-14)


def test_similar_brakes_have_the_same_scaled_scene_and_results_that_map():
    """Every length × k: t_s = L² sqrt(ρA/EI) × k and F_s = EI/L² × k², Θ_s = F_s/(ρcA) × 1;
    each input scaled by its dimension (L^a t^b F^c) keeps every dimensionless group, so the
    scaled scenes are equal and T* in s is × k."""
    a = bm.Scene.from_physical(**BRAKE, n_elements=10)
    k = 2.0
    L, t, F = k, k, k**2
    M = F * t**2 / L  # mass
    dims = {  # input: its factor
        "length": L, "width": L, "height": L, "wheel_radius": L, "wheel_thickness": L,
        "arm": L, "wheel_mass": M, "force": F, "omega0": 1 / t, "t_end": t,
        "viscosity": F / L**2 * t, "conductivity": F / t, "wheel_conductivity": F / t,
        "heat_transfer": F / (L * t), "contact_stiffness": F / L, "lambda2": t / L,
        "wear_coefficient": L**2 / F, "youngs_modulus": F / L**2, "density": M / L**3,
        "wheel_density": M / L**3, "heat_capacity": F * L / M, "wheel_heat_capacity": F * L / M,
    }  # fmt: skip
    b = bm.Scene.from_physical(**{n: v * dims.get(n, 1.0) for n, v in BRAKE.items()}, n_elements=10)
    sa, sb = a.physical.scales(), b.physical.scales()
    assert sb.time == pytest.approx(t * sa.time, rel=1e-14)
    assert sb.force == pytest.approx(F * sa.force, rel=1e-14)
    assert sb.temperature == pytest.approx(sa.temperature, rel=1e-14)
    for f in a.__dataclass_fields__:
        va, vb = getattr(a, f), getattr(b, f)
        if isinstance(va, float):
            assert vb == pytest.approx(va, rel=1e-12, abs=1e-300), f
    # the same scaled run (to rounding), whose SI outputs map by the scales
    ra = bm.simulate(a.replace(t_end=40.0), fields=False)
    rb = bm.simulate(b.replace(t_end=40.0), fields=False)
    np.testing.assert_allclose(rb.omega, ra.omega, rtol=1e-9)
    ua, ub = units_of(a), units_of(b)
    np.testing.assert_allclose(ub.convert("time", rb.t), t * ua.convert("time", ra.t), rtol=1e-9)
    np.testing.assert_allclose(
        ub.convert("force", rb.friction_force), F * ua.convert("force", ra.friction_force),
        rtol=1e-9, atol=1e-9 * F,
    )  # fmt: skip


def test_rigid_beam_closed_form_in_si():
    """Constant μ, a well-damped beam (η = 1e7 Pa s: no ringing, the tip never outruns the
    wheel), no heating: T* = J (ω0 − ω_stop) / (h μ P) in s, by hand from the SI inputs."""
    mu = 0.3  # the paper's law (4.8) at λ2 = λ3 = 0: μ = λ1 (a user law compiles its kernels)
    inputs = dict(
        BRAKE, viscosity=1e7, expansion=0.0, gamma=0.0, wear_coefficient=0.0,
        omega0="5 rad/s", force="200 N", stop_omega=0.5,
    )  # fmt: skip
    s = bm.Scene.from_physical(**inputs, n_elements=10).replace(
        lambda1=mu, lambda2=0.0, lambda3=0.0
    )
    J = 0.5 * 11.1 * 0.15**2  # kg m², the disc's ½ m R²
    want = J * (5.0 - 0.5) / (0.1 * mu * 200.0)
    T = bm.stopping_time(s) * s.physical.scales().time
    assert T == pytest.approx(want, rel=1e-6)


def test_units_convert_as_pint_does_and_wrong_ones_are_refused():
    pint = pytest.importorskip("pint")
    u = pint.UnitRegistry()
    s = bm.Scene.from_physical(
        **dict(BRAKE, omega0="1000 rpm", length="100 mm", temperature="20 degC", force="2 daN")
    )
    p = s.physical
    assert p.omega0 == pytest.approx(u.Quantity(1000, "rpm").to("rad/s").magnitude, rel=1e-14)
    assert p.length == pytest.approx(0.1, rel=1e-14) and p.force == pytest.approx(20.0)
    assert p.temperature == pytest.approx(293.15, rel=1e-14)
    s2 = bm.Scene.from_physical(**dict(BRAKE, inertia=u.Quantity(0.125, "N*m*s**2")))
    assert s2.physical.inertia_si() == pytest.approx(0.125, rel=1e-14)
    for name, bad, words in (
        ("force", "5 mm", "force"),
        ("temperature", -3.0, "absolute temperature"),
        ("omega0", "3 kg", "omega0"),
        ("lenght", 0.1, "did you mean 'length'"),
        ("length", float("nan"), "finite"),
    ):
        with pytest.raises(bm.SceneError) as info:
            bm.Scene.from_physical(**dict(BRAKE, **{name: bad}))
        text = str(info.value)
        assert words in text and name in text and "\n" not in text, text


def test_si_files_read_back_and_name_their_units(tmp_path):
    s = bm.Scene.from_physical(**BRAKE, n_elements=10, wheel_model="lumped")
    sol = bm.simulate(s.replace(t_end=0.05 / s.physical.scales().time))
    text = sol.to_csv(tmp_path / "r.csv")
    assert "# units_system: SI" in text and "t=s" in text and "omega=rad s-1" in text
    assert "tip_temperature=K" in text and "wheel_contact_temperature" not in text.split("\n")[0]
    back = bm.load_solution(tmp_path / "r.csv")
    np.testing.assert_allclose(back.omega, sol.omega, rtol=1e-14)
    np.testing.assert_allclose(back.t, sol.t, rtol=1e-14)
    assert back.scene == sol.scene
    pytest.importorskip("xarray")
    ds = sol.to_xarray()
    sc = s.physical.scales()
    assert ds["t"].attrs["units"] == "s" and ds["omega"].attrs["units"] == "rad s-1"
    np.testing.assert_allclose(ds["omega"].values, sol.omega / sc.time, rtol=1e-14)
    np.testing.assert_allclose(
        ds["tip_temperature"].values, sol.tip_temperature * sc.temperature + 293.15, rtol=1e-14
    )
    si = sol.in_units()  # the view: SI by default for a physical scene
    np.testing.assert_allclose(si.omega, ds["omega"].values, rtol=1e-15)
    assert si.units["t"] == "s" and si.units["tip_temperature"] == "K"
    np.testing.assert_allclose(sol.in_units("degC").tip_temperature, si.tip_temperature - 273.15)
    assert sol.in_units("scaled").omega is not None
    sol.to_netcdf(tmp_path / "r.nc")
    nc = bm.load_solution(tmp_path / "r.nc")
    np.testing.assert_allclose(nc.omega, sol.omega, rtol=1e-14)


def _cf_errors(path) -> list:
    checker = pytest.importorskip("compliance_checker.runner")
    checker.CheckSuite().load_all_available_checkers()
    out = path.with_suffix(".json")
    checker.ComplianceChecker.run_checker(
        str(path), ["cf:1.8"], 0, "normal", output_filename=str(out), output_format="json"
    )
    report = json.loads(out.read_text())["cf:1.8"]
    return [
        (i["name"], i["msgs"]) for i in report["high_priorities"] if i["value"][0] < i["value"][1]
    ]


def test_every_netcdf_file_kind_passes_the_cf_checks(tmp_path):
    pytest.importorskip("xarray")
    scaled = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.1)
    phys = bm.Scene.from_physical(**BRAKE, n_elements=10)
    files = {
        "solution": (bm.simulate(scaled), tmp_path / "s.nc"),
        "physical solution": (bm.simulate(phys.replace(t_end=20.0)), tmp_path / "p.nc"),
        "wheel field": (
            bm.simulate(scaled.replace(wheel_model="field", t_end=0.02)),
            tmp_path / "w.nc",
        ),
        "sweep": (
            bm.sweep(bm.Scene.paper_example(3), "p_star", [100.0, 300.0], progress=False),
            tmp_path / "sw.nc",
        ),
        "grid": (
            bm.sweep(
                bm.Scene.paper_example(3),
                {"p_star": [100.0, 300.0], "omega0": [5.0, 10.0]},
                progress=False,
            ),
            tmp_path / "g.nc",
        ),
    }
    for kind, (result, path) in files.items():
        result.to_netcdf(path)
        assert _cf_errors(path) == [], kind
    hard = phys.with_physical(force=2000.0)  # stops within 0.02 s
    phys_sweep = bm.sweep(hard, "p_star", [hard.p_star, 2 * hard.p_star], progress=False)
    si = phys_sweep.in_units()
    sc = phys.physical.scales()
    assert si["units"] == {"stop_time": "s", "p_star": "N"}
    assert si["axes"]["p_star"] == pytest.approx([2000.0, 4000.0], rel=1e-12)
    assert np.all(np.isfinite(si["stop_times"])) and np.all(si["stop_times"] < 0.05)
    assert si["stop_times"] == pytest.approx(phys_sweep.stop_times * sc.time, rel=1e-15)
    phys_sweep.to_netcdf(tmp_path / "ps.nc")
    assert _cf_errors(tmp_path / "ps.nc") == []
    back = bm.load_sweep(tmp_path / "ps.nc")
    assert back.stop_times == pytest.approx(phys_sweep.stop_times, rel=1e-14)
    assert units_of(phys).unit("time") == "s" and units_of(scaled).unit("time") == "1"


@pytest.mark.slow(seconds=20)
def test_identification_in_si_from_an_si_csv(tmp_path):
    """A physical scene's run written in SI (its CSV: t in s, ω in rad/s), read back as
    measurements in SI and fitted: λ1 with its error bar, and the report in SI; a CSV whose
    header names its units (ω in rpm, t in ms) reads to the same SI values (pint)."""
    pytest.importorskip("pint")
    true = bm.Scene.from_physical(**BRAKE, n_elements=10).replace(t_end=60.0)
    run = bm.simulate(true, fields=False, t_eval=np.linspace(0.6, 60.0, 100))  # 100 samples
    run.to_csv(tmp_path / "run.csv")
    data = bm.Measurements.from_csv(tmp_path / "run.csv", series="omega")
    assert data.units == "SI"
    u = units_of(true)
    np.testing.assert_allclose(data.series["omega"], u.convert("angular_speed", run.omega))
    # the same data as a lab file: t in ms, ω in rpm, with σ in rpm
    t_ms, rpm = data.t * 1e3, data.series["omega"] * 60 / (2 * math.pi)
    rows = "\n".join(f"{float(a)!r},{float(b)!r},0.01" for a, b in zip(t_ms, rpm))
    (tmp_path / "lab.csv").write_text(f"t [ms],omega [rpm],sigma_omega [rpm]\n{rows}\n")
    lab = bm.Measurements.from_csv(tmp_path / "lab.csv")
    np.testing.assert_allclose(lab.t, data.t, rtol=1e-14)
    np.testing.assert_allclose(lab.series["omega"], data.series["omega"], rtol=1e-14)
    assert lab.sigma["omega"][0] == pytest.approx(0.01 * 2 * math.pi / 60, rel=1e-14)
    rng = np.random.default_rng(3)
    sigma = 0.002  # rad/s
    noisy = bm.Measurements(
        lab.t, sigma=sigma, units="SI", omega=lab.series["omega"] + rng.normal(0, sigma, lab.t.size)
    )
    res = bm.identify(true.replace(lambda1=0.3), noisy, fit={"lambda1": (0.05, 1.0)})
    name, value, err, unit = res.in_si()["lambda1"]
    assert name == "lambda1" and unit == "1" and abs(value - 0.4) <= 3 * err, res.summary()
    assert "(SI: 1)" in res.summary()
    with pytest.raises(bm.SceneError, match="physical scene"):
        bm.identify(bm.Scene.paper_example(1).replace(n_elements=10), noisy, fit=["lambda1"])
    (tmp_path / "bad.csv").write_text("t [s],omega [kg]\n0,1\n1,2\n")
    with pytest.raises(bm.SceneError, match=r"omega \[kg\]"):
        bm.Measurements.from_csv(tmp_path / "bad.csv")


def test_a_physical_fit_takes_si_names_and_bounds():
    from brake_mol.identification.inputs import fit_bounds

    s = bm.Scene.from_physical(**BRAKE, n_elements=10)
    sc = s.physical.scales()
    b = fit_bounds(s, {"wear_coefficient": (1e-14, 1e-12), "lambda3": (1e-3, 0.1)})
    A = 0.01 * 0.01
    assert b["k_wear"] == pytest.approx((1e-14 * sc.force / A, 1e-12 * sc.force / A), rel=1e-14)
    assert b["lambda3"] == pytest.approx((1e-3 * sc.temperature, 0.1 * sc.temperature), rel=1e-14)
    moved = s.replace(k_wear=b["k_wear"][1])  # a fit's trial point: the inputs follow
    assert moved.physical.wear_coefficient == pytest.approx(1e-12, rel=1e-14)
