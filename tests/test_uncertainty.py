"""Issue 26: input distributions carried into predictions (bm.propagate), global sensitivity
(bm.sensitivity, SALib) and forecasts from a fit."""

import numpy as np
import pytest
from conftest import load_validation, rigid_beam_scene
from scipy import stats

import brake_mol as bm

EX3 = bm.Scene.paper_example(3).replace(n_elements=10)


def rigid(**changes) -> bm.Scene:
    """conftest's rigid beam (c2 = 1e6, no heating, no pressure feedback) with constant
    μ = λ1 (λ2 = λ3 = 0): T* = J (ω0 − ω_stop) / (h λ1 p*) exactly for the stick-slip
    inclusion."""
    return rigid_beam_scene(lambda2=0.0, lambda3=0.0, **changes)


def _explains_itself(fig):
    """A figure function's figure: titled, labelled, legible (brake_mol.figure_checks)."""
    import matplotlib.pyplot as plt

    from brake_mol.figure_checks import figure_problems

    problems = figure_problems(fig)
    plt.close(fig)
    assert not problems, problems


@pytest.mark.reference
def test_sobol_indices_of_the_rigid_beam_against_the_closed_form():
    """T* = J (ω0 − ω_stop) / (h λ1 p*): a product of independent factors, whose Sobol
    indices are exact from the factors' moments. The package's estimates (N = 64, 320 exact
    runs) lie within twice their 95 % half-widths of them."""
    pytest.importorskip("SALib")
    ranges = {"lambda1": (0.3, 0.5), "p_star": (50.0, 150.0), "omega0": (5.0, 15.0)}
    res = bm.sensitivity(rigid(), ranges, n=64, seed=1, progress=False)
    s = rigid().stop_omega
    closed = load_validation("uncertainty")  # the exact indices of a product (its moments)
    S1, ST = closed.product_indices(
        [closed.moments(0.3, 0.5, -1), closed.moments(50, 150, -1),
         closed.moments(5 - s, 15 - s, 1)]
    )  # fmt: skip
    d = res.indices["stop_time"]
    assert res.names == ("lambda1", "p_star", "omega0") and len(res.runs.failures) == 64 * 5
    # the runs are the closed form to rounding (the rigid beam sticks: no mesh error)
    x = res.runs.inputs
    exact = (x[:, 2] - s) / (0.1 * x[:, 0] * x[:, 1])
    np.testing.assert_allclose(res.runs.outputs["stop_time"], exact, rtol=1e-6)
    for key, want in (("S1", S1), ("ST", ST)):
        err = np.abs(d[key] - want)
        assert np.all(err <= 2 * d[f"{key}_conf"] + 0.01), (key, d[key], want, d[f"{key}_conf"])
    # p*'s range decides most; a product has interactions: ΣS1 < 1 < ΣST (0.94, 1.06 here)
    assert np.argmax(d["ST"]) == np.argmax(ST) == 1 and S1.sum() < 1.0 < ST.sum()
    _explains_itself(res.plot())


def test_propagation_is_reproducible_and_its_file_resumes_after_a_cut(tmp_path):
    """The same seed draws the same points; a file cut after some points (a kill) is
    resumed: its points are not recomputed, the numbers are the same."""
    inputs = {"p_star": stats.norm(200, 10), "lambda1": stats.uniform(0.35, 0.1)}
    out = tmp_path / "prop.csv"
    full = bm.propagate(EX3, inputs, n=8, out=out, progress=False)
    assert full.meta["computed"] == 8 and not full.failed.any()
    lines = out.read_text().splitlines()
    assert lines[0] == "sample,p_star,lambda1,stop_time,failure,wall_time"
    out.write_text("\n".join(lines[:6]) + "\n" + lines[6][:10])  # 2 rows kept, 1 cut
    again = bm.propagate(EX3, inputs, n=8, out=out, progress=False)
    assert again.meta["from_file"] == 2 and again.meta["computed"] == 6
    np.testing.assert_array_equal(again.inputs, full.inputs)
    np.testing.assert_allclose(again.outputs["stop_time"], full.outputs["stop_time"], rtol=1e-12)
    # the same call once more computes nothing; another seed is another propagation
    assert bm.propagate(EX3, inputs, n=8, out=out, progress=False).meta["computed"] == 0
    with pytest.raises(bm.SceneError, match="holds a different propagation"):
        bm.propagate(EX3, inputs, n=8, seed=1, out=out, progress=False)
    _explains_itself(full.plot())
    s = full.stats("stop_time")
    assert s["95%"][0] <= s["68%"][0] <= s["median"] <= s["68%"][1] <= s["95%"][1]


def test_outputs_from_the_schema_and_correlated_normals():
    """max:, end: and @t outputs are the Solution's; a joint normal's points have its
    correlation (256 points drawn, none run) and its marginals."""
    from brake_mol.uncertainty.inputs import check_inputs, sample_points

    mvn = stats.multivariate_normal([0.4, 1.0], [[1e-4, 0.8e-4], [0.8e-4, 1e-4]])
    pts = sample_points(check_inputs(EX3, {("lambda1", "lambda3"): mvn}), 256, "sobol", 0)
    assert abs(np.corrcoef(pts.T)[0, 1] - 0.8) < 0.05
    np.testing.assert_allclose(pts.mean(axis=0), [0.4, 1.0], atol=2e-3)
    np.testing.assert_allclose(pts.std(axis=0), [0.01, 0.01], rtol=0.1)
    res = bm.propagate(
        EX3.replace(t_end=6.0), {("lambda1", "lambda3"): mvn}, n=2, sampling="lhs",
        outputs=("stop_time", "max:tip_temperature", "end:wear", "omega@1.0"), progress=False,
    )  # fmt: skip
    sol = bm.simulate(
        EX3.replace(
            t_end=6.0,
            friction="switching",
            lambda1=float(res.inputs[0, 0]),
            lambda3=float(res.inputs[0, 1]),
        ),
        fields=False,
        energy=False,
    )  # fmt: skip  (the point's run: no energy quadratures, which change the steps)
    assert res.outputs["stop_time"][0] == pytest.approx(sol.stop_time, rel=1e-9)
    assert res.outputs["max:tip_temperature"][0] == pytest.approx(
        sol.tip_temperature.max(), rel=1e-9
    )
    assert res.outputs["end:wear"][0] == pytest.approx(sol.wear[-1], rel=1e-9)
    assert res.outputs["omega@1.0"][0] == pytest.approx(np.interp(1.0, sol.t, sol.omega), rel=1e-9)


@pytest.mark.parametrize(
    "inputs, match",
    [
        ({"p_star": stats.norm(200, -1)}, "finite, positive spread"),
        ({"n_elements": stats.uniform(5, 10)}, "cannot vary"),
        ({"friction": stats.uniform(0, 1)}, "cannot vary"),
        ({"lambda1": stats.norm(0.4, 0.3)}, "mass outside the field's valid range"),
        ({"lambdaa1": stats.norm(0.4, 0.01)}, "did you mean 'lambda1'"),
        ({"p_star": "normal"}, "not a frozen scipy.stats distribution"),
        ({}, "non-empty dict"),
    ],
)
def test_a_bad_distribution_is_refused_in_one_line(inputs, match):
    with pytest.raises(bm.SceneError, match=match) as err:
        bm.propagate(EX3, inputs, n=4, progress=False)
    assert "\n" not in str(err.value)


def test_bad_outputs_and_options_are_refused_in_one_line():
    ok = {"p_star": stats.uniform(100, 50)}
    for kw, match in (
        (dict(outputs=("peak",)), "must be one of"),
        (dict(outputs=("max:omegaa",)), "no series 'omegaa'"),
        (dict(outputs=("omega@-1",)), "number >= 0"),
        (dict(sampling="grid"), "sampling = 'grid'"),
        (dict(n=1), "n = 1"),
    ):
        with pytest.raises(bm.SceneError, match=match):
            bm.propagate(EX3, ok, progress=False, **kw)
    with pytest.raises(bm.SceneError, match="power of 2"):
        bm.sensitivity(EX3, {"p_star": (100, 150)}, n=10, progress=False)
    with pytest.raises(bm.SceneError, match="independent inputs"):
        bm.sensitivity(EX3, {"lambda1": stats.multivariate_normal([0.4], [[1e-4]])}, n=8)


@pytest.fixture(scope="module")
def braking_fit():
    """λ1 and λ3 fitted to ω(t) of Example 1 over 1.5 s (data: 20 elements, rtol 1e-10,
    σ = 0.01), the truth (λ1, λ3) = (0.4, 1.0)."""
    true = bm.Scene.paper_example(1).replace(t_end=1.5, n_elements=10)
    t = np.linspace(0.015, 1.5, 80)
    sol = bm.simulate(
        true.replace(n_elements=20, friction="switching"), rtol=1e-10, t_eval=t, fields=False,
        energy=False,
    )  # fmt: skip
    data = bm.Measurements.from_solution(sol, ["omega"], t=t, noise=0.01, seed=3, sigma="noise")
    guess = true.replace(lambda1=0.3, lambda3=1.5)
    return bm.identify(guess, data, fit={"lambda1": (0.05, 1.0), "lambda3": (0.05, 5.0)})


@pytest.mark.reference
def test_forecast_linear_and_sampled_agree_where_T_is_smooth(braking_fit):
    """At p* = 200 (Example 3, 10 elements) T* is smooth in (λ1, λ3): the linear forecast is
    valid and the sampled one (64 points of the fit's joint normal) agrees with it to the
    sampling error; the truth's T* lies inside the 95 % interval."""
    op = EX3.replace(p_star=200.0)
    lin_forecast = braking_fit.predict(op, how="linear")
    lin = lin_forecast.row()
    smp = braking_fit.predict(op, how="sample", n=64).row()
    assert lin["linear_valid"] and lin["how"] == "linear" and smp["how"] == "sample"
    sd = lin["parameter_std"]
    assert 0 < sd < 0.05 * lin["value"]
    assert abs(smp["value"] - lin["value"]) < 0.3 * sd  # the medians: sampling error ~ sd/8
    assert abs(smp["parameter_std"] / sd - 1) < 0.3  # 64 points: the spread to ~10 %
    truth = bm.stopping_time(op.replace(lambda1=0.4, lambda3=1.0), rtol=1e-6)
    assert lin["95%"][0] <= truth <= lin["95%"][1]
    _explains_itself(lin_forecast.plot())


def test_forecast_near_a_jump_is_flagged_and_sampled(braking_fit):
    """At p* = 308, T*(p*) jumps (3.4 → 1.7 between 307 and 309 in the exact model): within
    the parameters' uncertainty T* takes both branches. The linear check fails, the default
    samples, and the sample is flagged bimodal with an interval spanning both branches."""
    f = braking_fit.predict(EX3.replace(p_star=308.0), n=32)
    r = f.row()
    assert not r["linear_valid"] and r["how"] == "sample" and r["bimodal"], r
    v = f.samples[(0, "stop_time")]
    assert v.min() < 2.0 < 3.0 < v.max()
    assert r["95%"][0] < 2.0 and r["95%"][1] > 3.0
    assert "linearisation not valid" in f.summary() and "bimodal" in f.summary()
    # T* is not monotone in θ here: the interval holds the quantiles' own and every sampled
    # T* of a parameter point inside the parameters' 95 % region (its image)
    from scipy import stats

    lo, hi = r["95%"]
    assert lo <= r["quantile_95"][0] and r["quantile_95"][1] <= hi
    dx = f.meta["inputs"][0] - f.meta["theta"]
    assert len(dx) == v.size  # every point stopped
    d2 = np.einsum("ij,ij->i", dx, np.linalg.solve(f.meta["covariance"], dx.T).T)
    central = v[d2 <= stats.chi2.ppf(0.95, dx.shape[1])]
    assert central.size > 0.8 * v.size and np.all((lo <= central) & (central <= hi))


@pytest.mark.reference
def test_forecast_coverage_over_a_small_seed_set():
    """Coverage on 20 noise seeds (issue 26): ω(t) of the rigid beam with constant μ = λ1
    (σ = 0.01 at 30 times), λ1 fitted, T* forecast at p* = 150, where the truth is the closed
    form J (ω0 − ω_stop) / (h λ1 p*). The 95 % interval holds the truth in at least 17 of 20
    seeds (19 here; 17 or more has probability 0.98 for a true 95 % interval), and the
    z-scores' RMS is 1 within the spread of 20 draws (1.12 here)."""
    import warnings

    base = rigid_beam_scene(lambda2=0.0, lambda3=0.0, n_elements=4, t_end=1.0)
    t = np.linspace(0.05, 1.0, 30)
    sol = bm.simulate(
        base.replace(friction="switching"), rtol=1e-10, t_eval=t, fields=False, energy=False
    )
    op = base.replace(p_star=150.0, t_end=5.0)
    truth = op.J * (op.omega0 - op.stop_omega) / (op.h * 0.4 * op.p_star)
    inside, z = 0, []
    for seed in range(20):
        data = bm.Measurements.from_solution(
            sol, ["omega"], t=t, noise=0.01, seed=seed, sigma="noise"
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fit = bm.identify(
                base.replace(lambda1=0.3), data, fit={"lambda1": (0.05, 1.0)}, progress=False
            )
        r = fit.predict(op, how="linear").row()
        lo, hi = r["95%"]
        assert r["linear_valid"], r["why"]
        inside += lo <= truth <= hi
        z.append((r["value"] - truth) / ((hi - lo) / (2 * 1.959963984540054)))
    rms = float(np.sqrt(np.mean(np.square(z))))
    assert inside >= 17, (inside, z)
    assert 0.7 <= rms <= 1.4, z


def test_a_forecast_carries_the_numerical_error_of_its_method():
    """The numerical part of a forecast is the method's tolerance error, as
    :func:`brake_mol.tolerance_error` measures it: rtol/10 for ida, the Richardson estimate
    2 |T*(Δt) − T*(Δt/2)| for the paper's first-order scheme (it was 0 for the paper
    scheme)."""
    from brake_mol.uncertainty.forecast import _numerical_errors

    for method, opts in (("paper", {"dt": 1e-3}), ("ida", {"rtol": 1e-6})):
        # the exact inclusion for ida, as a forecast's stop-time runs take it
        sc = EX3.replace(p_star=200.0, friction="switching" if method == "ida" else "auto")
        sol = bm.simulate(sc, method, fields=False, **opts)
        y0 = np.array([sol.stop_time])
        e = _numerical_errors(sc, ["lambda1"], np.array([sc.lambda1]), ("stop_time",), method,
                              opts, y0)[0]  # fmt: skip
        assert e == pytest.approx(bm.tolerance_error(sol), rel=1e-6, abs=1e-12), method
        assert e > 0, method
