"""Sweeps: results and failures kept, resume after a kill, CLI."""
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.cli import main


def test_sweep_matches_single_runs_and_keeps_failures(tmp_path):
    scene = bm.Scene.paper_example(3).replace(t_end=5.0)
    values = [100.0, 300.0, 1e-3]  # the last one cannot stop in 5 s
    res = bm.sweep(scene, "p_star", values, rtol=1e-7, progress=False)
    assert res.stop_times[0] == bm.stopping_time(scene.replace(p_star=100.0), rtol=1e-7)
    assert res.stop_times[2] == math.inf and res.errors == ["", "", ""]
    # a failing point: NaN and its message, the others kept
    bad = bm.sweep(scene, "p_star", [100.0, 200.0], rtol=1e-7, max_steps=20, progress=False)
    assert np.all(np.isnan(bad.stop_times)) and all("max_steps" in e for e in bad.errors)
    text = res.to_csv(tmp_path / "r.csv")
    assert text.splitlines()[0] == "p_star,stop_time,error,wall_time"


def test_sweep_resume_skips_finished_points(tmp_path):
    scene = bm.Scene.paper_example(3)
    out = tmp_path / "s.csv"
    first = bm.sweep(scene, "p_star", [100.0, 200.0], rtol=1e-6, out=out, progress=False)
    # a line cut off by a kill is recomputed, finished lines are not
    with open(out, "a") as fh:
        fh.write("300.0,3.0")
    full = bm.sweep(scene, "p_star", [100.0, 200.0, 300.0, 400.0], rtol=1e-6, out=out,
                    progress=False)
    assert full.meta["computed"] == 2
    np.testing.assert_array_equal(full.stop_times[:2], first.stop_times)
    again = bm.sweep(scene, "p_star", [100.0, 200.0, 300.0, 400.0], rtol=1e-6, out=out,
                     progress=False)
    assert again.meta["computed"] == 0
    np.testing.assert_array_equal(again.stop_times, full.stop_times)
    with pytest.raises(bm.SceneError, match="holds a sweep of 'p_star'"):
        bm.sweep(scene, "omega0", [5.0], out=out, progress=False)


def test_sweep_killed_half_way_resumes_without_loss(tmp_path):
    out = tmp_path / "k.csv"
    cmd = [sys.executable, "-m", "brake_mol.cli", "sweep", "example3", "p_star", "60:400:40",
           "--rtol", "1e-7", "--csv", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while time.time() - t0 < 120:
        if out.exists() and out.read_text().count("\n") >= 6:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = {float(l.split(",")[0]): l for l in out.read_text().splitlines()[1:]
              if l.count(",") == 3}
    assert 5 <= len(before) < 40
    res = bm.sweep(bm.Scene.paper_example(3), "p_star", np.linspace(60, 400, 40), rtol=1e-7,
                   out=out, progress=False)
    assert res.meta["computed"] == 40 - len(before)
    after = {float(l.split(",")[0]): l for l in out.read_text().splitlines()[1:]
             if l.count(",") == 3}
    for v, line in before.items():
        assert after[v] == line  # nothing finished was recomputed or lost
    assert np.all(np.isfinite(res.stop_times))


def test_sweep_cli_and_bad_input(capsys, tmp_path):
    assert main(["sweep", "example3", "p_star", "100,200", "--rtol", "1e-6"]) == 0
    out = capsys.readouterr().out
    assert "2 points, 0 failed" in out
    assert main(["sweep", "example3", "p_star", "1:2"]) == 2
    assert "start:stop:num" in capsys.readouterr().err
    with pytest.raises(bm.SceneError, match="unknown scene field"):
        bm.sweep(bm.Scene(), "viscosity", [1.0])
    with pytest.raises(bm.SceneError, match="p_star"):
        bm.sweep(bm.Scene(), "p_star", [-1.0])
