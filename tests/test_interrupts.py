"""Ctrl-C as Python expects (issue 24): a KeyboardInterrupt propagates out of every API call
(``bm.Interrupted``, a KeyboardInterrupt), with what was computed: the run up to where the
solver was, the sweep's points (in its file, a rerun resumes), the fit's best point."""

import importlib
import io
import math
import warnings

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.cli.main import main
from brake_mol.progress import Progress

runs = importlib.import_module("brake_mol.identification.runs")
sweep_run = importlib.import_module("brake_mol.sweeps.run")

EX1 = bm.Scene.paper_example(1).replace(n_elements=10)


class _Cut(Progress):
    """Ctrl-C at the first report past ``at``."""

    def __init__(self, t_end, at):
        super().__init__(t_end, stream=io.StringIO(), interval=0.0)
        self.at, self.last = at, 0.0

    def update(self, t, omega, steps):
        self.last = t
        if t > self.at:
            raise KeyboardInterrupt


def _ctrl_c_at_call(k: int, real):
    """``real``, with Ctrl-C (KeyboardInterrupt) in place of its k-th call."""
    calls = {"n": 0}

    def wrapped(*a, **kw):
        calls["n"] += 1
        if calls["n"] == k:
            raise KeyboardInterrupt
        return real(*a, **kw)

    return wrapped


@pytest.mark.parametrize(
    "method, scene, opts",
    [
        ("ida", EX1, {}),
        ("cvode", EX1, {}),
        ("ida", EX1.replace(friction="switching"), {}),
        # the fixed-step scheme sees Ctrl-C between its blocks of steps (65536 on 10 elements)
        ("paper", EX1.replace(t_end=3.0), {"dt": 1e-5}),
    ],
)
def test_simulate_propagates_the_interrupt_with_the_run_up_to_where_it_was(method, scene, opts):
    at = 0.5 if method == "paper" else 0.05
    cut = _Cut(scene.t_end, at)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", bm.EnergyBalanceWarning)
        with pytest.raises(KeyboardInterrupt) as info:
            bm.simulate(scene, method, progress=cut, **opts)
    exc = info.value
    assert isinstance(exc, bm.Interrupted) and exc.solution is exc.partial
    sol = exc.solution
    assert sol.status == "interrupted" and not sol.success and sol.stop_time is None
    # the record ends where the solver was when the signal came, not at a phase boundary
    assert sol.t[-1] == pytest.approx(cut.last, rel=1e-12) and sol.t[-1] > at
    assert f"t = {sol.t[-1]:.6g}" in str(exc) and "exc.solution" in str(exc)
    # the series up to there are the run's: ω falls from ω0, all finite
    assert sol.omega[0] == scene.omega0 and np.all(np.isfinite(sol.omega))
    if method == "paper":
        assert sol.stats["steps"] % 65536 == 0  # cut between blocks


def test_a_loop_stops_at_the_first_ctrl_c():
    """The issue's script: a loop over three p* needed three Ctrl-C and printed "loop
    finished"; now the first one ends the loop."""
    done = []
    with pytest.raises(KeyboardInterrupt):
        for p in (50.0, 100.0, 200.0):
            bm.simulate(EX1.replace(p_star=p), progress=_Cut(EX1.t_end, 0.02))
            done.append(p)
    assert done == []


def test_the_paper_scheme_memory_is_that_of_its_saved_rows():
    """1e9 steps (max_steps raised to exactly that) no longer allocate p*(t) per step
    (7.45 GiB): the run starts and is cut; 1e9 + 1 steps are refused in one line naming
    the count and the time it would take."""
    sc = bm.Scene.paper_example(3).replace(p_star=50.0, t_end=1.0)
    cut = _Cut(1.0, 1e-3)
    with pytest.raises(bm.Interrupted) as info:
        bm.simulate(sc, "paper", dt=1e-9, max_steps=10**9, progress=cut, fields=False)
    sol = info.value.solution
    assert sol.t[-1] == pytest.approx(cut.last) and 1e-3 < sol.t[-1] < 0.01
    with pytest.raises(bm.SceneError, match=r"1e\+09 steps .* min at .* max_steps = 1000000000"):
        bm.simulate(sc, "paper", dt=1.0 / (1e9 + 1.5), max_steps=10**9)


def test_a_cut_sweep_keeps_its_points_in_the_file_and_resumes(tmp_path, monkeypatch):
    scene = bm.Scene.paper_example(3).replace(friction="regularised")
    values = np.linspace(100, 500, 5)
    out = tmp_path / "s.csv"
    real = sweep_run.point_task
    monkeypatch.setattr(sweep_run, "point_task", _ctrl_c_at_call(3, real))
    with pytest.raises(bm.Interrupted) as info:
        bm.sweep(scene, "p_star", values, out=out, progress=False)
    part = info.value.result
    assert "2 of 5 points computed" in str(info.value) and str(out) in str(info.value)
    assert np.isfinite(part.stop_times[:2]).all() and not np.isfinite(part.stop_times[2:]).any()
    assert all("[-112] Interrupted" in e for e in part.errors[2:])
    assert part.meta["interrupted"]
    monkeypatch.setattr(sweep_run, "point_task", real)
    full = bm.sweep(scene, "p_star", values, out=out, progress=False)
    assert full.meta["from_file"] == 2 and full.meta["computed"] == 3
    np.testing.assert_array_equal(full.stop_times[:2], part.stop_times[:2])
    assert full.failed.sum() == 0


def test_the_cli_sweep_says_what_is_saved_and_how_to_resume(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sweep_run, "point_task", _ctrl_c_at_call(2, sweep_run.point_task))
    csv = tmp_path / "s.csv"
    rc = main(["sweep", "example3", "p_star", "100,200,300", "--csv", str(csv), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 130
    assert "1 of 3 points computed" in err and "--csv" in err and "resumes" in err, err
    assert "out=" not in err and "exc." not in err  # the CLI's words only


def test_a_cut_fit_keeps_its_best_point(monkeypatch, tmp_path):
    true = bm.Scene.paper_example(1).replace(t_end=1.0, n_elements=10)
    t = np.linspace(0.01, 1.0, 40)
    sol = bm.simulate(true.replace(friction="switching"), t_eval=t, fields=False, energy=False)
    data = bm.Measurements.from_solution(sol, ["omega"], t=t, noise=0.01, seed=2, sigma=0.01)
    monkeypatch.setattr(runs, "_forward", _ctrl_c_at_call(6, runs._forward))
    guess = true.replace(lambda1=0.3)
    with pytest.raises(bm.Interrupted) as info:
        bm.identify(guess, data, fit={"lambda1": (0.05, 1.0)})
    fit = info.value.fit
    assert fit is not None and not fit.success and fit.n_solves == 5
    # the best of the five runs, not the first guess; no error bars without more runs
    assert fit.cost < 0.5 * np.sum(((data["omega"] - _omega(guess, t)) / 0.01) ** 2)
    assert math.isnan(fit.stderr["lambda1"]) and not fit.identifiable["lambda1"]
    assert "interrupted" in fit.summary() and "best point so far" in str(info.value)
    fit.plot_fit(tmp_path / "cut.png")
    assert (tmp_path / "cut.png").stat().st_size > 5000


def _omega(scene, t):
    s = bm.simulate(scene.replace(friction="switching"), t_eval=t, fields=False, energy=False)
    return np.interp(t, s.t, s.omega)


def test_cli_messages_name_only_cli_options(tmp_path, capsys):
    """Two messages pointed to Python-only keywords (on_mismatch='overwrite',
    allow_unstable=True): the CLI names its own flags, and the flags exist."""
    assert main(["run", "example1", "--method", "paper", "--dt", "0.01"]) == 2
    err = capsys.readouterr().err
    assert "--allow-unstable" in err and "allow_unstable" not in err, err
    csv = str(tmp_path / "m.csv")
    assert main(["sweep", "example3", "p_star", "100,200", "--csv", csv, "--quiet"]) == 0
    capsys.readouterr()
    other = ["sweep", "example3", "p_star", "100,200", "--csv", csv, "--set", "n_elements=12"]
    assert main([*other, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "pass --overwrite" in err and "on_mismatch" not in err, err
    assert main([*other, "--quiet", "--overwrite"]) == 0
    assert bm.load_sweep(csv).meta["description"]["scene"]["n_elements"] == 12
    rc = main(["run", "example1", "--method", "paper", "--set", "n_elements=4", "--set",
               "t_end=1", "--dt", "0.5", "--allow-unstable"])  # fmt: skip
    assert rc == 2 and "paper scheme unstable" in capsys.readouterr().err
