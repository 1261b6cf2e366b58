"""Sweeps with real worker processes: a killed sweep leaves no orphans and resumes exactly."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import sigint_as_from_a_terminal, sigint_state

import brake_mol as bm
from brake_mol.sweeps.run import read_sweep_file

pytestmark = pytest.mark.skipif(
    not Path("/proc/self/stat").exists(), reason="scans /proc for the worker processes"
)

VALUES = np.linspace(60.0, 400.0, 16)
SCRIPT = """
import sys, numpy as np, brake_mol as bm
bm.sweep(bm.Scene.paper_example(3), "p_star", np.linspace(60.0, 400.0, 16), workers=2,
         out=sys.argv[1], rtol=1e-6, progress=False)
"""


def _stat(pid):
    """(state, ppid) of a process, or None when it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    fields = text.rsplit(")", 1)[1].split()
    return fields[0], int(fields[1])


def _running(pid):
    st = _stat(pid)
    return st is not None and st[0] not in ("Z", "X")  # a zombie is dead (not yet reaped)


def _descendants(pid):
    children = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            st = _stat(int(entry))
            if st is not None:
                children.setdefault(st[1], []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def _rows(path):
    return [l for l in path.read_text().splitlines()[1:] if l and not l.startswith("#")]


def _start(out, env=None, cmd=None):
    cmd = cmd or [sys.executable, "-c", SCRIPT, str(out)]
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, **(env or {})},
        preexec_fn=sigint_as_from_a_terminal,
    )
    t0 = time.time()
    workers = []
    while time.time() - t0 < 120 and proc.poll() is None:
        workers = [p for p in _descendants(proc.pid) if _running(p)]
        if out.exists() and len(_rows(out)) >= 3 and len(workers) >= 2:
            return proc, workers
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    pytest.fail(f"the sweep did not get going (rc {proc.returncode}, workers {workers})")


def _wait_gone(pids, timeout):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if not any(_running(p) for p in pids):
            return time.time() - t0
        time.sleep(0.02)
    return None


@pytest.mark.parametrize("death_signal", ["prctl", "thread"])
def test_sigkilled_sweep_leaves_no_workers_and_resumes_exactly(tmp_path, death_signal):
    out = tmp_path / "k.csv"
    env = {"BRAKE_MOL_SWEEP_PDEATHSIG": "0"} if death_signal == "thread" else {}
    proc, workers = _start(out, env)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    gone = _wait_gone(workers, timeout=5.0)
    left = [p for p in workers if _running(p)]
    for p in left:  # do not leave them behind for the next test
        os.kill(p, signal.SIGKILL)
    assert gone is not None, f"workers {left} outlived their SIGKILLed sweep"
    print(f"{death_signal}: {len(workers)} workers gone {gone:.3f} s after the SIGKILL")
    if death_signal == "thread":
        return  # the resume is the same either way
    f = read_sweep_file(out)
    before = {float(l.split(",")[0]): l for l in _rows(out) if l.count(",") == 4}
    assert 3 <= len(f.rows) < len(VALUES) and set(f.rows) <= set(VALUES.tolist())
    res = bm.sweep(
        bm.Scene.paper_example(3), "p_star", VALUES, workers=2, out=out, rtol=1e-6, progress=False
    )
    assert res.meta["computed"] == len(VALUES) - len(f.rows)  # only the missing ones
    rows = _rows(out)
    assert [float(l.split(",")[0]) for l in rows] == VALUES.tolist()  # once each, in order
    after = dict(zip(VALUES.tolist(), rows))
    for v in f.rows:
        assert after[v] == before[v]  # nothing finished was recomputed or lost
    assert np.all(np.isfinite(res.stop_times)) and not any(res.errors)
    assert read_sweep_file(out).clean


def test_ctrl_c_stops_the_workers_at_once_and_keeps_the_file(tmp_path):
    out = tmp_path / "i.csv"
    # one point first, so that every kernel the sweep needs is in numba's cache (on a cold
    # clone the test failed: processes still compiling when SIGINT came)
    subprocess.run(
        [sys.executable, "-m", "brake_mol.cli", "stop-time", "example3", "--set", "p_star=60",
         "--rtol", "1e-6", "--quiet"],
        capture_output=True, check=True,
    )  # fmt: skip
    cmd = [
        sys.executable,
        "-m",
        "brake_mol.cli",
        "sweep",
        "example3",
        "p_star",
        "60:400:40",
        "--rtol",
        "1e-6",
        "--workers",
        "2",
        "--csv",
        str(out),
        "--quiet",
    ]
    proc, workers = _start(out, cmd=cmd)
    state = sigint_state(proc.pid)
    t0 = time.time()
    proc.send_signal(signal.SIGINT)
    rc = proc.wait(timeout=60)
    took = time.time() - t0
    # "at once": a point's worth of time, not the sweep's (40 points); 20 s leaves room for a
    # loaded machine (the suite's 2 xdist workers beside the sweep's 2)
    assert rc == 130 and took < 20.0, (rc, took, state)
    assert _wait_gone(workers, timeout=10.0) is not None
    f = read_sweep_file(out)
    assert f.clean and 3 <= len(f.rows) < 40, (f.clean, len(f.rows))
    values = np.linspace(60, 400, 40).tolist()
    assert list(f.rows) == [v for v in values if v in f.rows]  # rewritten in order
