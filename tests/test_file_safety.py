"""Files under concurrency and failure (issue 24): one sweep per ``out`` file (a second one
is refused in one line naming the owner), every writer atomic (a kill leaves the old or the
new complete file; a full disk one line and the old file), every reader checks the format."""

import errno
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.paths import WriteError, write_text_atomic

EX3 = bm.Scene.paper_example(3).replace(friction="regularised")

SWEEP = textwrap.dedent(
    """
    import sys, numpy as np, brake_mol as bm
    scene = bm.Scene.paper_example(3).replace(friction="regularised")
    try:
        res = bm.sweep(scene, "p_star", np.linspace(40, 500, 30), out=sys.argv[1], progress=False)
    except bm.BrakeMolError as exc:
        print("REFUSED", exc)
        sys.exit(3)
    print("DONE", res.meta["computed"], res.meta["from_file"])
    """
)


def test_two_sweeps_on_one_file_at_once_store_every_point_once(tmp_path):
    out = tmp_path / "s.csv"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", SWEEP, str(out)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    res = [p.communicate(timeout=300) for p in procs]
    codes = sorted(p.returncode for p in procs)
    outs = [o for o, _ in res]
    assert codes == [0, 3], res
    refused = next(o for o in outs if o.startswith("REFUSED"))
    # one line, naming the file and the process that owns it
    assert len(refused.strip().splitlines()) == 1 and str(out) in refused
    assert "in use by another sweep (process " in refused, refused
    done = next(o for o in outs if o.startswith("DONE"))
    assert done.split()[1:] == ["30", "0"]
    back = bm.load_sweep(out)
    assert back.values.size == 30 and np.isfinite(back.stop_times).all()
    rows = [ln for ln in out.read_text().splitlines() if ln and not ln.startswith("#")][1:]
    assert len(rows) == 30  # every point once, none lost
    # the lock went with its owner: the same sweep now resumes everything from the file
    again = subprocess.run(
        [sys.executable, "-c", SWEEP, str(out)], capture_output=True, text=True, timeout=300
    )
    assert again.stdout.split()[:3] == ["DONE", "0", "30"], again


def test_a_killed_sweep_leaves_its_file_free(tmp_path):
    """The lock is the operating system's: a sweep killed by SIGKILL holds nothing."""
    out = tmp_path / "s.csv"
    slow = SWEEP.replace("np.linspace(40, 500, 30)", "np.linspace(5, 30, 40)")
    p = subprocess.Popen([sys.executable, "-c", slow, str(out)], stdout=subprocess.PIPE)
    deadline = time.time() + 120
    while not (out.with_name("s.csv.lock.owner")).exists() and time.time() < deadline:
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    res = bm.sweep(EX3, "p_star", np.linspace(60, 500, 3), out=tmp_path / "s.csv", progress=False,
                   on_mismatch="overwrite")  # fmt: skip
    assert np.isfinite(res.stop_times).all()


WRITER = textwrap.dedent(
    """
    import sys
    from brake_mol.paths import write_text_atomic
    path, n = sys.argv[1], int(sys.argv[2])
    a, b = "A" * n + "\\n", "B" * n + "\\n"
    print("ready", flush=True)
    k = 0
    while True:
        write_text_atomic(path, a if k % 2 else b)
        k += 1
    """
)


def test_sigkill_during_writes_leaves_the_old_or_the_new_file(tmp_path):
    """A child rewrites a 4 MB file (all A or all B) as fast as it can; SIGKILL at random
    moments: the file is always one of the two, whole."""
    path = tmp_path / "f.txt"
    n = 4_000_000
    path.write_text("A" * n + "\n")
    rng = np.random.default_rng(5)
    for _ in range(8):
        p = subprocess.Popen(
            [sys.executable, "-c", WRITER, str(path), str(n)], stdout=subprocess.PIPE, text=True
        )
        assert p.stdout.readline().strip() == "ready"
        time.sleep(float(rng.uniform(0.02, 0.3)))
        p.send_signal(signal.SIGKILL)
        p.wait()
        text = path.read_text()
        assert text in ("A" * n + "\n", "B" * n + "\n"), (len(text), text[:3], text[-3:])
    left = [f for f in os.listdir(tmp_path) if f.endswith(".tmp")]
    assert len(left) <= 8  # a killed writer's temporary file may stay; never the target


@pytest.mark.parametrize("kind", ["solution", "sweep", "measurements", "text"])
def test_a_full_disk_gives_one_line_and_keeps_the_old_file(tmp_path, monkeypatch, kind):
    path = tmp_path / "out.csv"
    sol = bm.simulate(bm.Scene.paper_example(1).replace(n_elements=4, t_end=0.01), fields=False)
    swept = bm.sweep(EX3, "p_star", [200.0, 300.0], progress=False)
    data = bm.Measurements(np.array([0.1, 0.2]), omega=np.array([9.0, 8.0]))
    write = {
        "solution": lambda: sol.to_csv(path),
        "sweep": lambda: swept.to_csv(path),
        "measurements": lambda: data.to_csv(path),
        "text": lambda: write_text_atomic(path, "new\n"),
    }[kind]
    path.write_text("old\n")
    real_fsync = os.fsync

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(WriteError) as info:
        write()
    monkeypatch.setattr(os, "fsync", real_fsync)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg and "No space left" in msg, msg
    assert "the old file is kept" in msg
    assert isinstance(info.value, OSError) and isinstance(info.value, bm.BrakeMolError)
    assert path.read_text() == "old\n"
    assert [f for f in os.listdir(tmp_path) if f.endswith(".tmp")] == []


def test_the_cli_names_a_full_disk_in_one_line(tmp_path, monkeypatch, capsys):
    from brake_mol.cli.main import main

    monkeypatch.setattr(
        os,
        "fsync",
        lambda fd: (_ for _ in ()).throw(OSError(errno.ENOSPC, "No space left on device")),
    )
    rc = main(["run", "example1", "--set", "n_elements=4", "--set", "t_end=0.01", "--csv",
               str(tmp_path / "x.csv"), "--quiet"])  # fmt: skip
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "No space left on device" in err, err


def test_readers_refuse_a_newer_format_in_one_line(tmp_path):
    swept = bm.sweep(EX3, "p_star", [200.0, 300.0], progress=False, out=tmp_path / "s.csv")
    text = (tmp_path / "s.csv").read_text()
    (tmp_path / "new.csv").write_text(text.replace("# format: 2", "# format: 99"))
    with pytest.raises(bm.BrakeMolError, match=r"in format 99; this brake_mol .* reads format 2"):
        bm.load_sweep(tmp_path / "new.csv")
    data = bm.Measurements(np.array([0.1, 0.2]), omega=np.array([9.0, 8.0]))
    data.to_csv(tmp_path / "m.csv")
    assert bm.Measurements.from_csv(tmp_path / "m.csv").series["omega"].tolist() == [9.0, 8.0]
    m = (tmp_path / "m.csv").read_text().replace("# format: 1", "# format: 7")
    (tmp_path / "m7.csv").write_text(m)
    with pytest.raises(bm.BrakeMolError, match="measurements file .* in format 7"):
        bm.Measurements.from_csv(tmp_path / "m7.csv")
    sol = bm.simulate(bm.Scene.paper_example(1).replace(n_elements=4, t_end=0.01), fields=False)
    sol.to_csv(tmp_path / "r.csv")
    r = (tmp_path / "r.csv").read_text().replace("# format: 2", "# format: 5")
    (tmp_path / "r5.csv").write_text(r)
    with pytest.raises(bm.BrakeMolError, match="in format 5"):
        bm.load_solution(tmp_path / "r5.csv")
    pytest.importorskip("h5netcdf")
    swept.to_netcdf(tmp_path / "s.nc")
    import h5py

    with h5py.File(tmp_path / "s.nc", "a") as f:
        f.attrs["brake_mol_format"] = 9
    with pytest.raises(bm.BrakeMolError, match="sweep dataset .* in format 9"):
        bm.load_sweep(tmp_path / "s.nc")
