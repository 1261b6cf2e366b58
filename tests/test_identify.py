"""Issue 14: parameter identification from measurements (bm.Measurements, bm.identify).

Synthetic data come from a finer mesh and a tighter tolerance than the fit uses (no inverse
crime), plus Gaussian noise; the fits are small (10 elements, t_end <= 1.5)."""

import importlib
import math
import re

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.cli.main import main

idm = importlib.import_module("brake_mol.identification.fit")  # bm.identify is the function
runs = importlib.import_module("brake_mol.identification.runs")  # the forward runs

LAMBDA_BOUNDS = {"lambda1": (0.05, 1.0), "lambda3": (0.05, 5.0)}


def synthetic(scene, names, t, noise, seed, sigma="noise"):
    """Measurements of ``scene`` on 20 elements at rtol 1e-10 with noise."""
    sol = bm.simulate(
        scene.replace(n_elements=20, friction="switching"),
        "ida",
        rtol=1e-10,
        t_eval=t,
        fields=False,
        energy=False,
    )
    return bm.Measurements.from_solution(sol, names, t=t, noise=noise, seed=seed, sigma=sigma)


@pytest.fixture(scope="module")
def braking():
    """Example 1 over 1.5 s: ω measured every ~0.02 s with σ = 0.01."""
    true = bm.Scene.paper_example(1).replace(t_end=1.5)
    t = np.linspace(0.015, 1.5, 80)
    data = synthetic(true, ["omega"], t, 0.01, seed=3)
    guess = true.replace(n_elements=10, lambda1=0.35, lambda3=1.3)
    return true, guess, data


@pytest.fixture(scope="module")
def braking_fit(braking):
    true, guess, data = braking
    return bm.identify(guess, data, fit=LAMBDA_BOUNDS)


# ---------------------------------------------------------------------- recovery
def test_braking_run_recovers_lambda1_and_lambda3_within_the_reported_error(braking, braking_fit):
    true, guess, data = braking
    res = braking_fit
    assert res.success, res.message
    for name in ("lambda1", "lambda3"):
        v, s = res.values[name], res.stderr[name]
        assert res.identifiable[name]
        assert 0 < s < 0.05 * abs(v), (name, v, s)  # a real measurement
        assert abs(v - getattr(true, name)) < 3 * s, (name, v, s)  # within 3 sigma
        lo, hi = res.interval[name]
        assert lo < v < hi
        # the mesh part: the model on 20 elements at the optimum (the data's mesh)
        assert 0 < res.mesh_error[name] < res.stderr[name]
        assert res.total_error[name] == pytest.approx(math.hypot(s, res.mesh_error[name]))
        assert res.interval_total[name][0] < lo
    assert res.scene.lambda1 == res.values["lambda1"] and res.scene.n_elements == 10
    assert res.scene.friction == "switching"  # friction auto: the exact inclusion
    assert res.n_solves > 3 and res.n_failed == 0 and res.wall_time > 0
    assert res.correlation.shape == (2, 2) and res.correlation[0, 0] == 1.0
    assert -1 <= res.correlation[0, 1] <= 1
    assert set(res.residuals) == {"omega"} and res.residuals["omega"].shape == data.t.shape
    # the residuals look like the noise: their rms is close to the sigma given
    rms = float(np.sqrt(np.mean(res.residuals["omega"] ** 2)))
    assert 0.7 * 0.01 < rms < 1.4 * 0.01
    text = res.summary()
    for word in ("lambda1", "lambda3", "95 %", "identifiable", "yes"):
        assert word in text


@pytest.fixture(scope="module")
def pin():
    """ω prescribed (5) for 1 s: the friction force and the wear measured, σ not given."""
    true = bm.Scene.paper_example(1).replace(t_end=1.0, omega_prescribed=5.0)
    t = np.linspace(0.01, 1.0, 80)
    data = synthetic(
        true,
        ["friction_force", "wear"],
        t,
        {"friction_force": 0.5, "wear": 5e-5},
        seed=1,
        sigma=None,
    )
    far = true.replace(n_elements=10, lambda1=0.3, k_wear=3e-4)
    return true, far, data


PIN_BOUNDS = {"lambda1": (0.05, 1.0), "k_wear": (1e-6, 1e-2)}


def test_pin_on_disc_recovers_lambda1_and_k_wear(pin, tmp_path):
    """σ estimated for both series (the weights re-estimated at the optimum); a first guess
    25 % off: on the whole second the friction force's stick-slip cycles are out of phase
    (local minima), the horizons 1/4, 1/2, 1 (stages=3) lead into the right basin."""
    true, far, data = pin
    res = bm.identify(far, data, fit=PIN_BOUNDS, stages=3)
    assert [s["stage"] for s in res.starts] == [1, 2, 3]
    assert res.success and res.noise_like, res.summary()
    for name in ("lambda1", "k_wear"):
        v, s = res.values[name], res.stderr[name]
        assert res.identifiable[name], res.why[name]
        assert abs(v - getattr(true, name)) < 3 * s, (name, v, s)
    assert res.sigma_estimated == {"friction_force": True, "wear": True}
    # the estimated sigmas are those of the noise (within 30 %)
    assert 0.35 < res.sigma["friction_force"] < 0.65
    assert 3.5e-5 < res.sigma["wear"] < 6.5e-5
    res.plot_fit(tmp_path / "pin.png")
    assert (tmp_path / "pin.png").stat().st_size > 5000


@pytest.mark.slow(seconds=22)
def test_a_local_minimum_is_flagged_by_its_residuals_and_rescued(pin, monkeypatch):
    """The same fit on the whole data at once stops in a local minimum (λ1 ≈ 0.25): its
    error bars say nothing of that, its residuals do (lag-1 autocorrelation ≫ 0). Without
    the rescue such a fit comes back flagged; with it (the default) identify fits again with
    stages=3 and keeps the noise-like optimum, the truth.

    The first try is computed once: the rescued call's first fit is what ``rescue=False``
    returns (identify settles the tries it made; with one try and no rescue, that try)."""
    true, far, data = pin
    tries = []

    def spy(*a, **k):
        out = real(*a, **k)
        if hasattr(out, "noise_like"):  # a fit (not the dry run that lists the setups)
            tries.append(out)
        return out

    real = idm._identify
    monkeypatch.setattr(idm, "_identify", spy)
    res = bm.identify(far, data, fit=PIN_BOUNDS, mesh_check=False)
    monkeypatch.undo()
    a0 = res.attempts[0]  # identify(..., rescue=False):
    stuck = idm._settle([(tries[0], a0["stages"], a0["multistart"])], 0.0, False)
    assert abs(stuck.values["lambda1"] - 0.4) > 10 * stuck.stderr["lambda1"]  # a wrong value
    assert not stuck.noise_like
    assert max(stuck.residual_autocorrelation.values()) > idm.ACF_TOL
    assert "WARNING: the residuals are not noise-like" in stuck.summary()
    assert len(stuck.attempts) == 1 and stuck.attempts[0]["kept"]
    # each try is reported with its values, error bars and residual autocorrelation
    first = res.attempts[0]
    assert first["values"] == stuck.values and first["stderr"] == stuck.stderr
    assert first["residual_autocorrelation"] == stuck.residual_autocorrelation

    assert res.noise_like and len(res.attempts) == 2 == len(tries), res.summary()
    assert [a["noise_like"] for a in res.attempts] == [False, True]
    assert res.attempts[1]["kept"] and res.attempts[1]["stages"] == 3
    assert res.attempts[1]["cost"] < res.attempts[0]["cost"] / 10
    assert res.n_solves == sum(a["n_solves"] for a in res.attempts)
    assert abs(res.values["lambda1"] - true.lambda1) < 3 * res.stderr["lambda1"]
    assert all(res.identifiable.values())
    assert "rescue" in res.summary() and "rescue" in res.message


@pytest.mark.slow(seconds=14)
def test_a_fit_that_no_rescue_makes_noise_like_is_not_identifiable(pin, monkeypatch):
    """If every try ends with patterned residuals (here: the acceptance bound set so low that
    no residuals pass), every parameter is reported not identifiable, with a warning."""
    true, far, data = pin
    monkeypatch.setattr(
        importlib.import_module("brake_mol.identification.assemble"), "ACF_TOL", -2.0
    )
    # the grid search's resolution is not what this test is about: 8 values, not 48
    monkeypatch.setattr(
        importlib.import_module("brake_mol.identification.search"), "PROFILE_POINTS", 8
    )
    near = far.replace(lambda1=0.41, k_wear=1e-4)
    with pytest.warns(bm.IdentificationWarning, match="not noise-like"):
        res = bm.identify(near, data, fit=PIN_BOUNDS, mesh_check=False, max_nfev=4)
    assert len(res.attempts) == 3 and not any(a["noise_like"] for a in res.attempts)
    assert not any(res.identifiable.values())
    assert all("not noise-like" in res.why[n] for n in res.names)


def test_k_wear_from_omega_alone_is_not_identifiable(braking):
    """On a short braking run the wear changes p by δ_w ξ ~ 1e-4 of p*: ω cannot see k_wear.
    The difference quotients of its column are the forward runs' noise (a naive Jacobian
    would report k_wear known to ~30 %)."""
    true, guess, data = braking
    res = bm.identify(
        guess.replace(lambda3=1.0, lambda1=0.38),
        data,
        fit={"lambda1": (0.05, 1.0), "k_wear": (1e-6, 1e-2)},
    )
    assert res.identifiable["lambda1"] and not res.identifiable["k_wear"]
    assert math.isinf(res.stderr["k_wear"]) or res.stderr["k_wear"] > res.values["k_wear"]
    assert res.jacobian_check["k_wear"] < 0.5 < 0.9 < res.jacobian_check["lambda1"]
    assert "NO (" in res.summary()


# ---------------------------------------------------------------------- failures
def test_a_failed_forward_run_is_counted_not_fatal(braking, monkeypatch):
    true, guess, data = braking
    real = runs._forward
    calls = {"n": 0}

    def flaky(*args):
        calls["n"] += 1
        if calls["n"] == 4:  # a trial point or a difference run: either must be survived
            return None, "SolverError: injected failure", False, 0.0
        return real(*args)

    monkeypatch.setattr(runs, "_forward", flaky)
    res = bm.identify(guess.replace(lambda1=0.38, lambda3=1.0), data, fit={"lambda1": (0.05, 1.0)})
    assert res.n_failed == 1 and "injected failure" in res.message
    assert abs(res.values["lambda1"] - 0.4) < 3 * res.stderr["lambda1"] + 2e-3


def test_a_first_guess_that_does_not_run_is_refused(braking, monkeypatch):
    true, guess, data = braking
    monkeypatch.setattr(
        runs, "_forward", lambda *a: (None, "SolverError: injected failure", False, 0.0)
    )
    with pytest.raises(bm.BrakeMolError, match="first guess.*injected failure"):
        bm.identify(guess, data, fit={"lambda1": (0.05, 1.0)})


# ---------------------------------------------------------------------- bad inputs
def write(tmp_path, text, name="data.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "text,words",
    [
        ("t,omgea\n0,10\n0.1,9.9\n", ["omgea", "did you mean 'omega'"]),
        ("t,omega\n0,10\n0.2,9.9\n0.1,9.8\n", ["strictly increasing", "0.2", "row 2", "row 3"]),
        ("t,omega\n0,10\n0.1,nan\n", ["line 3", "omega", "nan"]),
        ("t,omega,sigma_omega\n0,10,0.01\n0.1,9.9,-1\n", ["sigma of omega", "> 0", "-1"]),
        ("t,omega,sigma_wear\n0,10,0.01\n0.1,9.9,0.01\n", ["sigma_wear", "no wear column"]),
        ("t,omega\n0,10\n0.1\n", ["line 3", "1 values", "header 2"]),
        ("omega\n10\n9.9\n", ["no 't' column"]),
        ("t,omega\n0,10\n0.1,abc\n", ["line 3", "column omega", "'abc'"]),
        ("# only a comment\n", ["empty"]),
        ("t,omega,omega\n0,1,1\n0.1,1,1\n", ["appears twice"]),
    ],
)
def test_bad_measurement_files_are_refused_in_one_line(tmp_path, text, words):
    p = write(tmp_path, text)
    with pytest.raises(bm.SceneError) as info:
        bm.Measurements.from_csv(p)
    msg = str(info.value)
    assert "\n" not in msg and str(p) in msg, msg
    for w in words:
        assert w in msg, (w, msg)


def test_bad_measurements_in_python_are_refused():
    t = [0.0, 0.1, 0.2]
    cases = [
        (dict(t=t, omega=[1, 2]), "2 values and t has 3"),
        (dict(t=t, omega=[1, 2, 3], sigma={"omega": [0.1, 0.1]}), "sigma of omega has 2"),
        (dict(t=t, omega=[1, 2, 3], sigma={"wear": 0.1}), "wear is not measured"),
        (dict(t=t, omega=[1, 2, 3], sigma=0.0), "> 0"),
        (dict(t=[-1, 0, 1], omega=[1, 2, 3]), ">= 0"),
        (dict(t=[0, 1, math.inf], omega=[1, 2, 3]), "finite"),
        (dict(t=t), "no measured series"),
        (dict(t=t, temperature=[1, 2, 3]), "unknown series"),
    ]
    for kwargs, words in cases:
        with pytest.raises(bm.SceneError, match=re.escape(words)):
            bm.Measurements(**kwargs)


def test_measurements_round_trip_through_csv(tmp_path):
    d = bm.Measurements(
        [0.0, 0.5, 1.0],
        sigma={"omega": [0.1, 0.2, 0.3]},
        omega=[10, 9.5, 9.0],
        wear=[0, 1e-3, 2e-3],
    )
    d.to_csv(tmp_path / "d.csv")
    e = bm.Measurements.from_csv(tmp_path / "d.csv")
    assert e.names == ["omega", "wear"] and np.array_equal(e.t, d.t)
    assert np.array_equal(e["wear"], d["wear"]) and np.array_equal(
        e.sigma["omega"], d.sigma["omega"]
    )
    assert "wear" not in e.sigma


def test_bad_fits_are_refused_before_any_run(monkeypatch):
    monkeypatch.setattr(runs, "_forward", lambda *a: pytest.fail("a forward run was made"))
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=1.0)
    data = bm.Measurements([0.1, 0.5, 1.0], omega=[9.9, 9.5, 9.0])
    cases = [
        ({"lamda1": (0.1, 1)}, "did you mean 'lambda1'"),
        ({"lambda1": (0.0, 1)}, "lambda1 = 0"),  # the field's own range: > 0
        ({"gamma": (0.1, 2)}, "gamma"),  # [0, 1]
        ({"lambda1": (1, 0.1)}, "lo < hi"),
        ({"n_elements": (5, 20)}, "not a real number"),
        ({"t_end": (1, 2)}, "cannot be fitted"),
        ({"delta_star": None}, "give its bounds"),  # value 0: no default bounds
        (None, "give the fields to fit"),
    ]
    for fit, words in cases:
        with pytest.raises(bm.SceneError, match=re.escape(words)):
            bm.identify(scene, data, fit=fit)
    late = bm.Measurements([0.1, 2.0], omega=[9.9, 8.0])
    with pytest.raises(bm.SceneError, match="beyond the scene's t_end"):
        bm.identify(scene, late, fit=["lambda1"])
    hot = bm.Measurements([0.1, 1.0], wheel_contact_temperature=[1.0, 2.0])
    with pytest.raises(bm.SceneError, match="wheel_model"):
        bm.identify(scene, hot, fit=["lambda1"])
    with pytest.raises(bm.SceneError, match="rtol"):
        bm.identify(scene, data, fit=["lambda1"], rtol=-1)
    assert idm.default_bounds(scene, "lambda1") == pytest.approx((0.04, 4.0))
    assert idm.default_bounds(scene, "gamma") == pytest.approx((0.05, 1.0))
    lo, hi = idm.default_bounds(scene, "h")  # h < R = 0.15
    assert lo == pytest.approx(0.01) and 0.1499 < hi < 0.15


# ---------------------------------------------------------------------- CLI
def test_cli_round_trip(braking, braking_fit, tmp_path, capsys):
    """The data written to a CSV, fitted by ``brake-mol identify`` in two processes: the
    printed values are the Python fit's (the forward runs are deterministic)."""
    true, guess, data = braking
    path = tmp_path / "run.csv"
    data.to_csv(path)
    plot = tmp_path / "fit.png"
    argv = [
        "identify",
        "example1",
        str(path),
        "--set",
        "n_elements=10",
        "--set",
        "t_end=1.5",
        "--set",
        "lambda1=0.35",
        "--set",
        "lambda3=1.3",
        "--fit",
        "lambda1,lambda3",
        "--bounds",
        "lambda1=0.05:1",
        "--bounds",
        "lambda3=0.05:5",
        "--workers",
        "2",
        "--plot",
        str(plot),
        "--quiet",
    ]
    assert main(argv) == 0
    out = capsys.readouterr().out
    for name in ("lambda1", "lambda3"):
        m = re.search(rf"^{name}\s+(\S+)\s+± (\S+)", out, flags=re.M)
        assert m, out
        assert float(m.group(1)) == pytest.approx(braking_fit.values[name], rel=1e-5)
        assert float(m.group(2)) == pytest.approx(braking_fit.stderr[name], rel=1e-2)
    assert plot.stat().st_size > 5000 and f"wrote {plot}" in out


def test_cli_refuses_bad_inputs_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(runs, "_forward", lambda *a: pytest.fail("a forward run was made"))
    good = write(tmp_path, "t,omega\n0.1,9.9\n0.5,9.5\n")
    bad = write(tmp_path, "t,omgea\n0.1,9.9\n0.5,9.5\n", "bad.csv")
    cases = [
        (["identify", "example1", str(bad), "--fit", "lambda1"], "did you mean 'omega'"),
        (["identify", "example1", str(good), "--fit", "lamda1"], "did you mean 'lambda1'"),
        (
            ["identify", "example1", str(good), "--fit", "lambda1", "--bounds", "lambda1=1"],
            "NAME=LO:HI",
        ),
        (
            ["identify", "example1", str(good), "--fit", "lambda1", "--bounds", "lambda3=0.1:2"],
            "not in --fit",
        ),
        (
            [
                "identify",
                "example1",
                str(good),
                "--fit",
                "lambda1",
                "--method",
                "paper",
                "--rtol",
                "1e-8",
            ],
            "--rtol",
        ),
        (
            [
                "identify",
                "example1",
                str(good),
                "--fit",
                "lambda1",
                "--plot",
                str(tmp_path / "noext"),
            ],
            "no file type",
        ),
        (
            ["identify", "example1", str(tmp_path / "missing.csv"), "--fit", "lambda1"],
            "no such measurement file",
        ),
    ]
    for argv, words in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("brake-mol: error: "), err
        assert words in err[0], (words, err[0])


def test_a_run_csv_is_read_as_data_with_series(tmp_path):
    """A ``Solution.to_csv`` file holds pressure, slip and energy columns as well: refused as
    a whole (with the hint), read with ``series=``; a column asked for must exist."""
    sol = bm.simulate(
        bm.Scene.paper_example(1).replace(n_elements=6, t_end=0.2),
        "ida",
        t_eval=np.linspace(0.01, 0.2, 12),
    )
    path = tmp_path / "run.csv"
    sol.to_csv(path)
    with pytest.raises(bm.SceneError, match=r"not a measured series.*series="):
        bm.Measurements.from_csv(path)
    d = bm.Measurements.from_csv(path, series="omega,tip_temperature")
    assert d.names == ["omega", "tip_temperature"] and not d.sigma
    np.testing.assert_array_equal(d.t, sol.t)
    np.testing.assert_array_equal(d["omega"], sol.omega)
    with pytest.raises(bm.SceneError, match="no column wheel_contact_temperature"):
        bm.Measurements.from_csv(path, series=["wheel_contact_temperature"])
    with pytest.raises(bm.SceneError, match="did you mean 'omega'"):
        bm.Measurements.from_csv(path, series=["omgea"])
    assert d.select("omega").names == ["omega"]


def test_built_in_example_data_are_fitted_from_the_command_line(capsys):
    """``brake-mol identify example1 example1-omega …`` (the --help example): noisy ω of a
    braking run from a finer mesh; the fit from λ1 = 0.35 recovers λ1 = 0.4, λ3 = 1 within
    its error bars (noise + mesh)."""
    d = bm.Measurements.example("example1-omega")
    assert d.names == ["omega"] and len(d) == 80 and d.sigma["omega"][0] == 0.01
    np.testing.assert_array_equal(d["omega"], bm.Measurements.example("example1-omega")["omega"])
    with pytest.raises(bm.SceneError, match="no such example"):
        bm.Measurements.example("example9")
    argv = [
        "identify",
        "example1",
        "example1-omega",
        "--set",
        "t_end=2",
        "--set",
        "n_elements=10",
        "--set",
        "lambda1=0.35",
        "--fit",
        "lambda1,lambda3",
        "--quiet",
    ]
    assert main(argv) == 0
    out = capsys.readouterr().out
    for name, true in (("lambda1", 0.4), ("lambda3", 1.0)):
        m = re.search(rf"^{name}\s+(\S+)\s+± (\S+)\s+± (\S+)\s+\S+\s+\S+\s+yes", out, flags=re.M)
        assert m, out
        v, s, mesh = (float(m.group(k)) for k in (1, 2, 3))
        assert abs(v - true) < 3 * math.hypot(s, mesh), (name, v, s, mesh)
