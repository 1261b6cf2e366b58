"""Stopping time with an error bar, progress reports and Ctrl-C (issue: trustworthy T*)."""

import io
import math
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest
from conftest import sigint_as_from_a_terminal, sigint_state

import brake_mol as bm
from brake_mol.estimate import tolerance_error
from brake_mol.progress import Progress
from brake_mol.solution.digits import format_stop_time, format_with_error
from brake_mol.wheel import WheelMesh


def test_error_bar_covers_finer_tighter_exact_reference():
    # Example 1 on 50 elements: the bar must cover the distance to the exact T* on a mesh
    # four times finer at a tolerance 100 times tighter, and must not be vacuous
    scene = bm.Scene.paper_example(1).replace(n_elements=50, t_end=20.0, friction="switching")
    est = bm.stopping_time_estimate(scene, rtol=1e-8)
    ref = bm.stopping_time(scene.replace(n_elements=200), rtol=1e-10)
    assert abs(est.value - ref) <= est.error
    assert est.error < 0.02 * est.value
    assert est.components["friction"] == 0.0  # the exact inclusion has no ε
    assert est.components["mesh"] > est.components["tolerance"]  # 50 elements: mesh-bound
    assert not est.near_jump
    assert [r["label"] for r in est.runs] == ["query", "tolerance", "mesh"]
    assert est.runs[2]["n_elements"] == 100 and est.runs[1]["rtol"] == pytest.approx(1e-9)


def test_error_bar_of_regularised_model_counts_epsilon():
    scene = bm.Scene.paper_example(3).replace(n_elements=10, p_star=300.0, friction="regularised")
    est = bm.stopping_time_estimate(scene, rtol=1e-7)
    exact = bm.stopping_time(scene.replace(friction="switching"), rtol=1e-7)
    assert est.components["friction"] == pytest.approx(abs(est.value - exact))
    assert est.error == pytest.approx(sum(est.components.values()))
    assert len(est.runs) == 4


def test_auto_friction_is_exact_for_stop_time_queries_only():
    scene = bm.Scene.paper_example(3).replace(n_elements=10, p_star=300.0)
    assert scene.friction == "auto"
    exact = bm.stopping_time(scene.replace(friction="switching"), rtol=1e-7)
    reg = bm.stopping_time(scene.replace(friction="regularised"), rtol=1e-7)
    assert bm.stopping_time(scene, rtol=1e-7) == exact != reg
    assert bm.stopping_time(scene, method="cvode", rtol=1e-7) == bm.stopping_time(
        scene.replace(friction="regularised"), method="cvode", rtol=1e-7
    )
    sol = bm.simulate(scene.replace(t_end=0.5), rtol=1e-7)  # simulate: the regularised sign
    assert not hasattr(sol, "friction_modes") or sol.friction_modes is None


def test_format_with_error_cuts_digits_at_the_error():
    assert format_with_error(4.480834, 3.4e-4) == "4.4808 ± 0.0004"
    assert format_with_error(4.480834, 1.2e-4) == "4.48083 ± 0.00012"
    assert format_with_error(12.7, 2.0) == "13 ± 2"
    assert format_with_error(math.inf, 0.0) == "inf"


@pytest.mark.reference
@pytest.mark.parametrize(
    "method, rtol",
    [("ida", 1e-5), ("ida", 1e-6), ("cvode", 1e-6)],
    ids=["ida-5", "ida-6", "cvode-6"],
)
def test_tolerance_error_measures_the_distance_to_a_tight_run(method, rtol):
    """The tolerance part of T*'s error, |T* − T*(rtol/10)|, against the distance to the same
    run at rtol 1e-11 (Example 3, regularised: measured ratios 1.00, 1.17, 1.04)."""
    scene = bm.Scene.paper_example(3)
    sol = bm.simulate(scene, method, rtol=rtol, fields=False)
    tight = bm.simulate(scene, method, rtol=1e-11, fields=False)
    err, true = tolerance_error(sol), abs(sol.stop_time - tight.stop_time)
    assert 0.3 * true < err < 3.0 * true, (err, true)
    with pytest.raises(bm.SceneError, match="no stop time"):
        tolerance_error(bm.simulate(scene.replace(t_end=1.0), method, rtol=rtol, fields=False))


def test_printed_stop_times_carry_the_digits_their_error_allows(capsys):
    """``run`` prints T* with the digits of its error (the tolerance's and, for the
    regularised sign, the friction smoothing's parts: two companion runs), a sweep without
    error bars four digits: never the six of %.6g, whose 4th was wrong (Example 1: 4.48399
    at rtol 1e-6 against 4.48127 at 1e-8)."""
    from brake_mol.cli.main import main

    assert format_stop_time(4.483994, 2.7e-3) == "4.484 ± 0.003"
    assert format_stop_time(4.483994) == "4.484" and format_stop_time(math.inf) == "inf"
    assert main(["run", "example3", "--set", "n_elements=10", "--quiet"]) == 0
    line = next(l for l in capsys.readouterr().out.splitlines() if l.startswith("stop time T*"))
    value, error = (float(x) for x in line.split("T*")[1].split("(")[0].split("±"))
    decimals = len(line.split("±")[0].split(".")[1].strip())
    assert 0 < error < 5e-3 and 10.0 ** (-decimals) <= 2 * error, line  # no digit below it
    tight = bm.stopping_time(bm.Scene.paper_example(3).replace(friction="regularised"), rtol=1e-10)
    assert abs(value - tight) <= 3 * error, (line, tight)
    exact = bm.stopping_time(bm.Scene.paper_example(3).replace(friction="switching"), rtol=1e-10)
    assert abs(value - exact) <= error, (line, exact)  # the bar holds the friction's part
    assert main(["sweep", "example3", "p_star", "100:200:2", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "p_star = 100  T* = 4.472" in out and "T* to 4 digits" in out, out


def test_estimate_refuses_bad_options():
    scene = bm.Scene.paper_example(3).replace(n_elements=10)
    with pytest.raises(bm.SceneError, match="method"):
        bm.stopping_time_estimate(scene, method="paper")
    with pytest.raises(bm.SceneError, match="refine"):
        bm.stopping_time_estimate(scene, refine=1)


def test_sweep_with_error_bars_resumes_from_its_file(tmp_path):
    scene = bm.Scene.paper_example(3).replace(n_elements=10, friction="switching")
    out = tmp_path / "bars.csv"
    a = bm.sweep(
        scene, "p_star", [100.0, 300.0], out=out, error_bars=True, rtol=1e-7, progress=False
    )
    b = bm.sweep(
        scene, "p_star", [100.0, 300.0, 400.0], out=out, error_bars=True, rtol=1e-7, progress=False
    )
    assert b.meta["computed"] == 1
    np.testing.assert_array_equal(a.stop_time_errors, b.stop_time_errors[:2])
    assert np.all(b.stop_time_errors > 0) and not b.near_jump.any()
    with pytest.raises(bm.SceneError, match=r"error_bars True \(now False\)"):
        bm.sweep(scene, "p_star", [100.0], out=out, rtol=1e-7, progress=False)


def test_progress_lines_when_not_a_terminal():
    buf = io.StringIO()
    rep = Progress(2.0, stream=buf, interval=0.0)
    scene = bm.Scene.paper_example(3).replace(n_elements=10, t_end=2.0)
    sol = bm.simulate(scene, rtol=1e-6, t_eval=np.linspace(0, 2, 5), progress=rep)
    text = buf.getvalue()
    assert "\r" not in text and text.count("\n") >= 3
    assert "omega =" in text and sol.status == "t_end"


def test_long_silent_stages_are_announced():
    """CVODE's dense modal setup (O(n³), ~13 s at 1000 elements) and the staggered wheel
    field (after the mechanics) say what they do before they start; small cases say
    nothing."""
    warnings.simplefilter("ignore", bm.EnergyBalanceWarning)  # 2e-5 s: not the point here
    buf = io.StringIO()
    bm.simulate(  # the note comes before the setup, whatever t_end
        bm.Scene.paper_example(1).replace(n_elements=300, t_end=2e-5),
        "cvode",
        progress=Progress(2e-5, stream=buf, interval=1e9),
    )
    assert "cvode: computing the beam's 600 modes" in buf.getvalue()
    buf = io.StringIO()
    bm.simulate(
        bm.Scene.paper_example(1).replace(n_elements=20, t_end=0.002),
        "cvode",
        progress=Progress(0.002, stream=buf, interval=1e9),
    )
    assert "modes" not in buf.getvalue()
    buf = io.StringIO()
    scene = bm.Scene.paper_example(1).replace(
        n_elements=10, t_end=0.02, wheel_model="field", R=0.25
    )
    coarse = WheelMesh.for_scene(scene, per_radius=0.5)
    with warnings.catch_warnings():  # 0.02 s: the balance of so short a run is not the point
        warnings.simplefilter("ignore", bm.EnergyBalanceWarning)
        bm.simulate(
            scene, "ida", wheel_mesh=coarse, progress=Progress(0.02, stream=buf, interval=1e9)
        )
    assert "wheel field: the wheel's temperature along the mechanics'" in buf.getvalue()


def test_ctrl_c_returns_what_was_computed(tmp_path):
    # a real process: SIGINT mid-run; the CLI writes the partial result and says so
    csv = tmp_path / "partial.csv"
    # the same run for 0.01 s first: every kernel it needs is then in numba's cache (on a cold
    # clone a child still compiling when SIGINT came kept running: the test timed out)
    args = ["run", "example1", "--set", "n_elements=50", "--set", "omega_prescribed=5"]
    short = [*args, "--set", "t_end=0.01", "--rtol", "1e-10", "--quiet"]
    subprocess.run([sys.executable, "-m", "brake_mol.cli", *short], capture_output=True, check=True)
    proc = subprocess.Popen(
        # a pin-on-disc test of 1e4 s never stops by itself (minutes of work on any machine;
        # Example 2 to its stop at t = 427 finished within 6 s on a fast install)
        [
            sys.executable,
            "-m",
            "brake_mol.cli",
            "run",
            "example1",
            "--set",
            "n_elements=50",
            "--set",
            "omega_prescribed=5",
            "--set",
            "t_end=1e4",
            "--rtol",
            "1e-10",
            "--csv",
            str(csv),
            "--progress-every",
            "0.25",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=sigint_as_from_a_terminal,
    )
    try:
        # SIGINT once the run steps (its first progress line on stderr): past the imports and
        # the kernels' load however loaded the machine is (a fixed 6 s failed under xdist)
        seen = []
        while not (seen and seen[-1].startswith("t = ")):  # other lines (a warning) skipped
            line = proc.stderr.readline()
            assert line, ("the run ended before its first progress line", seen, proc.poll())
            seen.append(line)
        # --progress-every 0.25: the next progress line well before the default 10 s
        t_first = time.perf_counter()
        while True:
            line = proc.stderr.readline()
            assert line, ("the run ended before its second progress line", seen, proc.poll())
            seen.append(line)
            if line.startswith("t = "):
                break
        assert time.perf_counter() - t_first < 5.0, seen
        first = "".join(seen) + sigint_state(proc.pid) + "\n"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:  # never leave a 1e4-s run behind (it held a core for the rest of the suite)
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, (out, first + err)
    assert "interrupted" in out and "Traceback" not in err
    rows = np.genfromtxt(csv, delimiter=",", skip_header=2)
    assert rows.shape[0] > 10 and rows[-1, 0] < 1e4  # partial, time series up to the cut
    assert np.all(np.diff(rows[:, 0]) > 0)
