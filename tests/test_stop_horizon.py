"""A stop-time question always gets an answer (brake_mol.solvers.horizon): the query runs
until the wheel stops, past the scene's t_end; a t_end given caps it, and an inf answer says
which t_end ended it."""

import math
import warnings

import pytest

import brake_mol as bm
from brake_mol.cli.main import main
from brake_mol.solvers import stop_time_run
from brake_mol.solvers.horizon import first_horizon, rigid_estimate

EX1 = bm.Scene.paper_example(1).replace(n_elements=10)  # t_end = 3: before its stop


def test_the_query_runs_past_t_end_to_the_stop_and_equals_a_long_enough_run():
    scene = EX1.replace(p_star=120.0, omega0=15.0)
    sol = stop_time_run(scene)
    assert sol.status == "stopped" and sol.stop_time > scene.t_end
    assert sol.scene.t_end >= sol.stop_time  # the horizon it reached
    with warnings.catch_warnings():
        warnings.simplefilter("error", bm.NoStopWarning)
        capped = bm.stopping_time(scene, t_end=50.0)  # one run, far past the stop
    # within the tolerance error at rtol 1e-8: 3e-5 of T* against rtol 1e-10 (measured); the
    # two runs differ only in their horizon
    assert sol.stop_time == pytest.approx(capped, rel=1e-4)


def test_rigid_beam_closed_form_needs_no_t_end():
    """Rigid beam, constant μ: T* = J (ω0 − ω_stop) / (h μ p*), whatever the scene's t_end."""
    law = bm.FrictionLaw(lambda s, th: 0.3, name="constant")
    scene = EX1.replace(
        friction_law=law, gamma=0.0, alpha=0.0, delta_w=0.0, c2=1e6, t_end=0.01, p_star=40.0
    )
    want = scene.J * (scene.omega0 - scene.stop_omega) / (scene.h * 0.3 * 40.0)
    assert rigid_estimate(scene) == pytest.approx(want, rel=1e-12)
    assert first_horizon(scene) == pytest.approx(3 * want, rel=1e-12)
    # the run with the paper's law at λ2 = λ3 = 0, the same constant μ = λ1: a user law's run
    # compiles its own kernels (7 s; test_adaptive and test_paper_scheme run user laws)
    paper = scene.replace(friction_law=None, lambda1=0.3, lambda2=0.0, lambda3=0.0)
    assert rigid_estimate(paper) == pytest.approx(want, rel=1e-12)
    assert bm.stopping_time(paper) == pytest.approx(want, rel=2e-3)


def test_a_t_end_given_caps_the_query_and_the_answer_names_it():
    with pytest.warns(bm.NoStopWarning, match=r"did not stop by t_end = 2 \(omega = .*caps"):
        assert bm.stopping_time(EX1, t_end=2.0) == math.inf
    sol = stop_time_run(EX1, t_end=2.0)
    assert sol.stop_time is None and sol.scene.t_end == 2.0 and "t_end = 2" in sol.message
    est = bm.stopping_time_estimate(EX1, t_end=2.0)
    assert math.isinf(est.value) and "t_end = 2" in str(est)
    with pytest.raises(bm.SceneError, match="t_end"):
        bm.stopping_time(EX1, t_end=-1.0)


def test_no_contact_no_stop_said_in_one_line():
    with pytest.warns(bm.NoStopWarning, match="omega stopped falling since the start") as rec:
        assert bm.stopping_time(EX1.replace(p_star=0.0)) == math.inf
    assert "\n" not in str(rec[0].message)


def test_estimate_and_sweep_run_to_the_stop():
    est = bm.stopping_time_estimate(EX1)
    assert math.isfinite(est.value) and est.value > EX1.t_end
    assert all(r["horizon"] >= r["stop_time"] for r in est.runs)
    res = bm.sweep(EX1, "p_star", [80.0, 120.0], progress=False)
    assert all(t > EX1.t_end for t in res.stop_times)
    capped = bm.sweep(EX1, "p_star", [80.0, 120.0], t_end=1.0, progress=False)
    assert all(math.isinf(t) for t in capped.stop_times)


def test_cli_stop_time_answers_and_a_short_t_end_is_named(capsys):
    argv = ["stop-time", "example1", "--set", "p_star=120", "--set", "omega0=15"]
    fast = ["--set", "n_elements=10"]
    assert main(argv + fast + ["--error-bar"]) == 0
    out = capsys.readouterr().out
    value, error = (float(x) for x in out.split("=")[1].split("(")[0].split("±"))
    assert 6.0 < value < 6.6 and 0 < error < 1e-2 * value
    assert main(argv + fast + ["--t-end", "2"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("T* = inf") and "t_end = 2" in out
    assert main(argv + fast + ["--set", "t_end=2"]) == 0
    assert "t_end = 2" in capsys.readouterr().out
    assert main(argv + ["--t-end", "-1"]) == 2
    assert "--t-end" in capsys.readouterr().err


def test_presets_on_the_command_line_and_in_toml(tmp_path, capsys):
    assert main(["stop-time", "example1", "--preset", "stop-time-fast"]) == 0
    out = capsys.readouterr().out
    assert "10 elements" in out and math.isfinite(float(out.split("=")[1].split()[0]))
    f = tmp_path / "s.toml"
    f.write_text('example = 1\npreset = "stop-time"\nn_elements = 12\n')
    s = bm.Scene.from_toml(f)
    assert s.n_elements == 12 and s.friction == "switching" and s.wheel_model == "none"
    f.write_text('example = 1\npreset = "fast"\n')
    with pytest.raises(bm.SceneError) as info:
        bm.Scene.from_toml(f)
    assert "preset" in str(info.value) and "'stop-time'" in str(info.value)
    assert "\n" not in str(info.value)
