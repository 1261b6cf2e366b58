"""Bad options, user code and extreme scenes are refused in one line naming the input; a run
judges its own energy balance."""

import math
import warnings

import numpy as np
import pytest

import brake_mol as bm

SCENE = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.3, friction="regularised")


def _one_line(exc_info, *names):
    text = str(exc_info.value)
    assert "\n" not in text
    for name in names:
        assert name in text, (name, text)
    return text


@pytest.mark.parametrize(
    "method, options, names",
    [
        ("ida", {"rtol": 0.0}, ["rtol = 0.0", "[1e-13, 0.0001]"]),
        ("ida", {"rtol": 1e-2}, ["rtol = 0.01", "[1e-13, 0.0001]"]),
        ("ida", {"atol": 1e-300}, ["atol = 1e-300", "[1e-20, 1)"]),
        ("ida", {"max_step": 1e-300}, ["max_step = 1e-300", "1e-12 t_end"]),
        ("ida", {"rtol": float("nan")}, ["rtol = nan"]),
        ("ida", {"rtol": "1e-6"}, ["rtol = '1e-6'"]),
        ("cvode", {"atol": 1e300}, ["atol = 1e+300", "[1e-20, 1)"]),
        ("ida", {"atol": -1.0}, ["atol = -1.0"]),
        ("ida", {"t_eval": [0.1, float("nan")]}, ["t_eval", "finite"]),
        ("ida", {"t_eval": [0.2, 0.1]}, ["t_eval", "increasing"]),
        ("ida", {"t_eval": [0.1, 5.0]}, ["t_eval", "t_end = 0.3"]),
        ("ida", {"t_eval": []}, ["t_eval", "non-empty"]),
        ("ida", {"max_steps": 0}, ["max_steps = 0", "integer >= 1"]),
        ("ida", {"max_steps": 2.5}, ["max_steps = 2.5"]),
        ("ida", {"max_order": 9}, ["max_order = 9", "[1, 5]"]),
        ("ida", {"linsolver": "foo"}, ["linsolver = 'foo'", "'band'"]),
        ("ida", {"max_step": -1.0}, ["max_step = -1.0"]),
        # SCENE's t_end = 0.3 needs 3e8 steps of 1e-9: refused, not 2e6 steps then a failure
        ("ida", {"max_step": 1e-9}, ["max_step = 1e-09", "max_steps = 2000000", "t_end = 0.3"]),
        ("cvode", {"max_step": 1e-3, "max_steps": 100}, ["max_step = 0.001", ">= 0.003"]),
        ("paper", {"dt": 0.0}, ["dt = 0.0", "t_end = 0.3"]),
        ("paper", {"save_every": 0}, ["save_every = 0"]),
        ("paper", {"slip_sign": "always"}, ["slip_sign = 'always'", "'kept'"]),
        ("ida", {"rtoll": 1e-6}, ["'rtoll'", "did you mean 'rtol'"]),
        ("ida", {"dt": 1e-3}, ["'dt'", "method 'ida'"]),
        ("paper", {"rtol": 1e-6}, ["'rtol'", "method 'paper'"]),
        ("ida", {"wheel_coupling": "monolithic"}, ["wheel_coupling", "wheel_model is 'none'"]),
        ("ida", {"wheel_dt": 0.01}, ["wheel_dt", "wheel_model is 'none'"]),
    ],
)
def test_bad_options_refused_up_front(method, options, names):
    with pytest.raises(bm.SceneError) as info:
        bm.simulate(SCENE, method, **options)
    _one_line(info, *names)


def test_switching_takes_its_own_options_only():
    sw = SCENE.replace(friction="switching")
    with pytest.raises(bm.SceneError) as info:
        bm.simulate(sw, "ida", dt=1e-3)
    _one_line(info, "dt", "exact inclusion")
    with pytest.raises(bm.SceneError) as info:
        bm.simulate(sw, "ida", zeno_count=0)
    _one_line(info, "zeno_count = 0")


@pytest.mark.parametrize("method", ["ida", "cvode", "paper"])
@pytest.mark.parametrize(
    "law, names",
    [
        (lambda s, th: 0.3 - s, ["friction_law 'bad'", "mu = ", "|s| = ", "theta_tip = "]),
        (lambda s, th: math.nan, ["friction_law 'bad'", "mu = nan"]),
        (lambda s, th: 1.0 / 0.0, ["friction_law 'bad'", "ZeroDivisionError"]),
        (lambda s, th: [s], ["friction_law 'bad'", "not a float"]),
    ],
)
def test_bad_friction_laws_named_with_where(method, law, names):
    scene = SCENE.replace(friction_law=bm.FrictionLaw(law, name="bad"))
    with pytest.raises(bm.SceneError) as info:
        bm.simulate(scene, method)
    _one_line(info, *names)


def test_friction_law_numba_cannot_compile_is_one_line():
    import fractions

    law = bm.FrictionLaw(lambda s, th: float(fractions.Fraction(1, 3)), name="fractions")
    with pytest.raises(bm.SceneError) as info:
        bm.simulate(SCENE.replace(friction_law=law), "ida")
    _one_line(info, "friction_law 'fractions'", "numba cannot compile mu")


def test_p_star_callable_errors_name_p_star_and_t():
    def table(t):
        if t > 0.1:
            raise KeyError("beyond the measured table")
        return 100.0

    with pytest.raises(bm.SceneError) as info:
        bm.simulate(SCENE.replace(p_star=table), "ida")
    text = _one_line(info, "p_star(", "KeyError")
    assert float(text.split("p_star(")[1].split(")")[0]) > 0.1
    with pytest.raises(bm.SceneError) as info:
        bm.simulate(SCENE.replace(p_star=lambda t: -1.0), "paper")
    _one_line(info, "p_star(0.0) = -1.0", ">= 0")


@pytest.mark.parametrize(
    "changes, names",
    [
        ({"c2": 1e300}, ["c2 = 1e+300", "first period"]),
        ({"p_star": 1e300}, ["p_star = 1e+300", "stopping time"]),
        ({"J": 1e-300}, ["J = 1e-300"]),
        ({"eps": 1e-300}, ["eps = 1e-300"]),
        ({"d": 1e300}, ["d = 1e+300"]),
        ({"k_beam": 1e300}, ["k_beam = 1e+300"]),
        ({"h": 1e-300}, ["h = 1e-300"]),
        ({"eps": 1e300}, ["eps = 1e+300", "nearly off"]),
        ({"t_end": 1e-300}, ["t_end = 1e-300"]),
        ({"alpha": 1e300}, ["alpha = 1e+300", "dwarfs p*"]),
    ],
)
def test_extreme_scenes_refused_naming_the_input(changes, names):
    with pytest.raises(bm.SceneError) as info:
        bm.simulate(SCENE.replace(**changes), "ida")
    _one_line(info, *names)


def test_eps_is_not_judged_where_it_is_not_used():
    """The paper's scheme and the exact inclusion have no ε: a tiny one does not stop them."""
    tiny = SCENE.replace(eps=1e-300)
    bm.simulate(tiny.replace(friction="switching"), "ida")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", bm.EnergyBalanceWarning)
        bm.simulate(tiny, "paper")


def test_every_run_judges_its_energy_balance():
    """IDA holds the balance to ~rtol: no warning; the paper scheme is off by ~0.2 at
    dt = 1e-3 (its explicit friction): the Solution and a warning say so."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", bm.EnergyBalanceWarning)
        good = bm.simulate(SCENE, "ida", rtol=1e-7)
    assert good.warnings == [] and good.relative_energy_mismatch() < 1e-4
    with pytest.warns(bm.EnergyBalanceWarning, match="energy balance off by"):
        bad = bm.simulate(SCENE.replace(t_end=1.0), "paper")
    assert bad.relative_energy_mismatch() > bm.solution.ENERGY_TOLERANCE
    assert len(bad.warnings) == 1 and "WARNING: energy balance" in bad.message
    assert "ABOVE the threshold" in bad.summary()
    # no energy rows, nothing to judge
    quiet = bm.simulate(SCENE, "ida", energy=False)
    assert quiet.warnings == [] and quiet.energy == {}


def test_valid_extremes_still_run():
    """Large but resolvable numbers run and keep the balance to about rtol.

    Measured at rtol 1e-8 (numpy 2.4, numba 0.68): c² = 1e8 5e-10, p* = 1e4 3.9e-7,
    J = 1e-3 4.1e-7: the bound 1e-5 is 25x the largest. A sharp ε = 1e-6 is not monotone in
    rtol, and its mismatch moves with the install: 1.2e-2, 2.1e-6, 3.9e-5, 7.5e-9, 3.3e-10
    at rtol 1e-6 … 1e-10 here, 2e-7 at 1e-8 on another install (where the steps land on the
    1e-6-wide sign decides it). Its bound at rtol 1e-8 is 2.5x the worst measured, and at
    rtol 1e-10 the balance must have converged."""
    for changes in ({"c2": 1e8}, {"p_star": 1e4}, {"J": 1e-3}):
        sol = bm.simulate(SCENE.replace(**changes), "ida", rtol=1e-8)
        assert np.all(np.isfinite(sol.omega)) and sol.relative_energy_mismatch() < 1e-5
    sharp = SCENE.replace(eps=1e-6)
    sol = bm.simulate(sharp, "ida", rtol=1e-8)
    assert np.all(np.isfinite(sol.omega)) and sol.relative_energy_mismatch() < 1e-4
    assert bm.simulate(sharp, "ida", rtol=1e-10).relative_energy_mismatch() < 1e-6


def test_outputs_and_queries_refuse_bad_targets(tmp_path):
    sol = bm.simulate(SCENE, "ida")
    with pytest.raises(bm.BrakeMolError) as info:
        sol.to_csv("/proc/x.csv")
    _one_line(info, "/proc/x.csv")
    with pytest.raises(bm.BrakeMolError) as info:
        sol.to_csv(tmp_path)
    _one_line(info, "is a directory")
    from brake_mol.plotting import plot_solution

    for bad in (tmp_path, tmp_path / "x.xyz", "/proc/x.png"):
        with pytest.raises(bm.BrakeMolError):
            plot_solution(sol, bad)
    with pytest.raises(bm.BrakeMolError) as info:
        sol.wheel_heat  # noqa: B018 - the property raises
    _one_line(info, "wheel_model = 'none'")
    assert not hasattr(sol, "wheel_contact_temperature")
    with pytest.raises(bm.BrakeMolError) as info:
        bm.simulate(SCENE, energy=False).relative_energy_mismatch()
    _one_line(info, "energy=False")
    for bad in ("example1", None):
        with pytest.raises(bm.SceneError) as info:
            bm.stopping_time(bad)
        _one_line(info, "brake_mol.Scene")
    with pytest.raises(bm.SceneError) as info:
        bm.stopping_time(SCENE, t_eval=[0.1])
    _one_line(info, "t_eval")


def test_friction_law_checks_in_one_line():
    with pytest.raises(bm.SceneError) as info:
        bm.FrictionLaw(0.3)
    _one_line(info, "mu = 0.3", "must be a function")
    with pytest.raises(bm.SceneError) as info:
        bm.FrictionLaw(lambda s, th: 0.3, dmu_ds=1.0)
    _one_line(info, "dmu_ds = 1.0")

    def late(s, th):
        if s > 0.5:
            raise ValueError("table ends")
        return 0.3

    with pytest.raises(bm.SceneError) as info:
        bm.simulate(SCENE.replace(friction_law=bm.FrictionLaw(late, name="late")), "ida")
    _one_line(info, "friction_law 'late' raised ValueError during the run: table ends")
    with pytest.raises(bm.SceneError) as info:
        bm.simulate(SCENE.replace(friction_law=bm.FrictionLaw(lambda s, th: 1e300, name="big")))
    _one_line(info, "mu = 1e+300", "<= 1000", "trial call")  # before its kernels compile


def test_sweep_checks_every_point_and_its_file_up_front(tmp_path):
    S = bm.Scene.paper_example(3).replace(n_elements=10)
    for values, names in (
        ([10, 20.5], ["n_elements = 20.5"]),
        ([50.0, -1.0], ["p_star = -1.0"]),
        ([1e300], ["p_star = 1e+300"]),
        (["a"], ["values"]),
        ("50,60", ["values", "not text"]),
    ):
        param = "n_elements" if values == [10, 20.5] else "p_star"
        with pytest.raises(bm.SceneError) as info:
            bm.sweep(S, param, values, progress=False)
        _one_line(info, *names)
    with pytest.raises(bm.SceneError) as info:
        bm.sweep(S, "omega0", [10.0, 0.0005], progress=False)
    _one_line(info, "omega0 = 0.0005")
    with pytest.raises(bm.SceneError) as info:
        bm.sweep(S, "p_star", [50.0], workers=True, progress=False)
    _one_line(info, "workers = True")
    with pytest.raises(bm.SceneError) as info:
        bm.sweep(S, "p_star", [50.0], error_bars=True, foo=1, progress=False)
    _one_line(info, "'foo'")
    for out in (tmp_path, "/proc/x.csv"):
        with pytest.raises(bm.BrakeMolError):
            bm.sweep(S, "p_star", [50.0], out=out, progress=False)
    with pytest.raises(bm.SceneError) as info:
        bm.sweep(S, "omega_prescribed", [1.0, 2.0], progress=False)
    _one_line(info, "omega_prescribed")


@pytest.mark.slow(seconds=10)
def test_sweep_of_a_scene_with_a_lambda_law_runs_on_workers():
    """The scene reaches the workers through fork, so a lambda law needs no pickling."""
    law = bm.FrictionLaw(lambda s, th: 0.4, name="constant")
    S = bm.Scene.paper_example(3).replace(
        n_elements=10, friction_law=law, gamma=0.0, alpha=0.0, delta_w=0.0, c2=1e6
    )
    # the law's kernels compiled here first (4 s each): the forked workers inherit them
    # with the scene, as a user's would after a first run
    import io

    from brake_mol.progress import Progress

    said = io.StringIO()
    first = bm.simulate(S.replace(p_star=200.0, t_end=1e-3), progress=Progress(None, stream=said))
    # the compile is reported apart from the solver's time, with a note when it starts (issue 25)
    st = first.stats
    assert st["compile_time"] > 0.5 * st["wall_time"] and st["solver_time"] < st["compile_time"]
    assert "compiling numba kernels" in said.getvalue()
    res = bm.sweep(S, "p_star", [50.0, 100.0], workers=2, progress=False)
    # rigid beam, constant mu: T* = J (omega0 - stop) / (h mu p*)
    expect = [(10.0 - 0.001) / (0.1 * 0.4 * p) for p in (50.0, 100.0)]
    np.testing.assert_allclose(res.stop_times, expect, rtol=2e-3)
    assert first.status == "t_end" and res.meta["computed"] == 2


@pytest.mark.slow(seconds=12)
def test_property_any_option_value_runs_sanely_or_is_refused_in_one_line():
    """Hypothesis over the declared options and broad values: simulate either returns a finite,
    energy-consistent result or raises a one-line BrakeMolError naming the option."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    from brake_mol.solvers.options import OPTIONS

    scene = SCENE.replace(t_end=0.05)
    names = [
        "rtol",
        "atol",
        "max_steps",
        "max_step",
        "first_step",
        "max_order",
        "n_field_times",
        "linsolver",
        "fields",
        "energy",
        "t_eval",
    ]
    values = st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-5, 10**7),
        st.booleans(),
        st.text(max_size=5),
        st.none(),
        st.lists(st.floats(0, 0.06), max_size=3),
        st.sampled_from([1e-300, 1e-20, 1e-13, 1e-9, 1e-6, 1e-4, 1e-2, 0.5]),
    )

    @settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck))
    @given(st.sampled_from(names), values)
    def check(name, value):
        assert name in OPTIONS
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", bm.EnergyBalanceWarning)
                sol = bm.simulate(scene, "ida", **{name: value})
        except bm.BrakeMolError as exc:
            text = str(exc)
            assert "\n" not in text and name in text, text
            return
        except bm.EnergyBalanceWarning as w:
            # a loose tolerance (say atol = 0.5) gives a run whose energy does not add up:
            # said in one line, with the remedy, and only for the tolerances
            text = str(w)
            assert name in ("rtol", "atol") and "\n" not in text and "rtol/atol" in text, text
            return
        assert np.all(np.isfinite(sol.omega)) and np.all(np.isfinite(sol.tip_temperature))
        if sol.energy:
            assert sol.relative_energy_mismatch() <= bm.solution.ENERGY_TOLERANCE

    check()
