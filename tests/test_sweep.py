"""Sweeps: results and failures kept, resume after a kill, the fingerprinted file, CLI."""

import csv
import importlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import brake_mol as bm
from brake_mol.cli.main import main
from brake_mol.sweeps.run import read_sweep_file, sweep_description, sweep_fingerprint

sweep_module = importlib.import_module("brake_mol.sweeps.run")  # bm.sweep is the function
sweep_file = importlib.import_module("brake_mol.sweeps.file")
progress_bar = importlib.import_module("brake_mol.sweeps.progress_bar")
SCENE = bm.Scene.paper_example(3)  # 10 elements


def test_sweep_matches_single_runs_and_keeps_failures(tmp_path):
    scene = bm.Scene.paper_example(3).replace(t_end=5.0)
    values = [100.0, 300.0, 1e-3]  # the last one cannot stop by the t_end = 5 given
    res = bm.sweep(scene, "p_star", values, rtol=1e-7, t_end=5.0, progress=False)
    assert res.stop_times[0] == bm.stopping_time(scene.replace(p_star=100.0), rtol=1e-7)
    assert res.stop_times[2] == math.inf and res.errors == ["", "", ""]
    # a failing point: NaN and its message, the others kept
    bad = bm.sweep(scene, "p_star", [100.0, 200.0], rtol=1e-7, max_steps=20, progress=False)
    assert np.all(np.isnan(bad.stop_times)) and all("max_steps" in e for e in bad.errors)
    text = res.to_csv(tmp_path / "r.csv")
    assert text.splitlines()[0] == "p_star,stop_time,failure,wall_time,stick_phases"


def test_sweep_resume_skips_finished_points(tmp_path):
    scene = bm.Scene.paper_example(3)
    out = tmp_path / "s.csv"
    first = bm.sweep(scene, "p_star", [100.0, 200.0], rtol=1e-6, out=out, progress=False)
    # a line cut off by a kill is recomputed, finished lines are not
    with open(out, "a") as fh:
        fh.write("300.0,3.0")
    with pytest.warns(RuntimeWarning, match=r"dropped 1 cut .*line \d+: cut"):
        full = bm.sweep(
            scene, "p_star", [100.0, 200.0, 300.0, 400.0], rtol=1e-6, out=out, progress=False
        )
    assert full.meta["computed"] == 2
    np.testing.assert_array_equal(full.stop_times[:2], first.stop_times)
    again = bm.sweep(
        scene, "p_star", [100.0, 200.0, 300.0, 400.0], rtol=1e-6, out=out, progress=False
    )
    assert again.meta["computed"] == 0
    np.testing.assert_array_equal(again.stop_times, full.stop_times)
    with pytest.raises(bm.SceneError, match="holds a sweep of 'p_star'"):
        bm.sweep(scene, "omega0", [5.0], out=out, progress=False)


def test_sweep_killed_half_way_resumes_without_loss(tmp_path):
    out = tmp_path / "k.csv"
    cmd = [
        sys.executable,
        "-m",
        "brake_mol.cli",
        "sweep",
        "example3",
        "p_star",
        "60:400:40",
        "--rtol",
        "1e-7",
        "--csv",
        str(out),
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while time.time() - t0 < 120:
        if (
            out.exists()
            and sum(not l.startswith("#") for l in out.read_text().splitlines()[1:]) >= 6
        ):
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = {
        float(l.split(",")[0]): l
        for l in out.read_text().splitlines()[1:]
        if l.count(",") == 4 and not l.startswith("#")
    }
    assert 5 <= len(before) < 40
    res = bm.sweep(
        bm.Scene.paper_example(3),
        "p_star",
        np.linspace(60, 400, 40),
        rtol=1e-7,
        out=out,
        progress=False,
    )
    assert res.meta["computed"] == 40 - len(before)
    after = {
        float(l.split(",")[0]): l
        for l in out.read_text().splitlines()[1:]
        if l.count(",") == 4 and not l.startswith("#")
    }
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


# ------------------------------------------------------------------ the fingerprinted file
def _data_lines(path):
    """The file's data rows (after the column line, without the '#' metadata)."""
    return [l for l in path.read_text().splitlines()[1:] if not l.startswith("#")]


def _quick(values, out, scene=SCENE, **kw):
    kw.setdefault("progress", False)
    kw.setdefault("rtol", 1e-6)
    return bm.sweep(scene, "p_star", values, out=out, **kw)


def test_fingerprint_covers_what_sets_the_numbers_and_is_stable_across_processes():
    fp = sweep_fingerprint(SCENE, "p_star", "ida", {"rtol": 1e-6})
    assert len(fp) == 64 and int(fp, 16) >= 0
    # the swept field's own value does not matter; numpy scalars are plain numbers
    assert (
        sweep_fingerprint(SCENE.replace(p_star=3.0), "p_star", "ida", {"rtol": np.float64(1e-6)})
        == fp
    )
    others = [
        sweep_fingerprint(SCENE.replace(n_elements=11), "p_star", "ida", {"rtol": 1e-6}),
        sweep_fingerprint(SCENE, "omega0", "ida", {"rtol": 1e-6}),
        sweep_fingerprint(SCENE, "p_star", "cvode", {"rtol": 1e-6}),
        sweep_fingerprint(SCENE, "p_star", "ida", {"rtol": 1e-7}),
        sweep_fingerprint(SCENE, "p_star", "ida", {"rtol": 1e-6, "max_steps": 9}),
        sweep_fingerprint(SCENE, "p_star", "ida", {"rtol": 1e-6}, error_bars=True),
    ]
    assert len({fp, *others}) == 1 + len(others)
    desc = sweep_description(SCENE, "p_star", "ida", {"rtol": 1e-6})
    assert "p_star" not in desc["scene"] and desc["scene"]["n_elements"] == 10
    assert desc["brake_mol"] == bm.__version__ and desc["options"] == {"rtol": "1e-06"}
    # another interpreter (another hash seed) gets the same digest
    code = (
        "import brake_mol as bm; from brake_mol.sweeps.run import sweep_fingerprint; "
        "print(sweep_fingerprint(bm.Scene.paper_example(3), 'p_star', 'ida', "
        "{'rtol': 1e-6}))"
    )
    other = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONHASHSEED": "12345"},
        check=True,
    )
    assert other.stdout.strip() == fp


def test_python_code_in_the_scene_refuses_a_file(tmp_path):
    fn = SCENE.replace(p_star=lambda t: 100.0 + 0.0 * t)
    with pytest.raises(bm.SceneError, match="p_star is a Python function.*without out="):
        sweep_fingerprint(fn, "omega0")
    with pytest.raises(bm.SceneError, match="p_star is a Python function"):
        bm.sweep(fn, "omega0", [5.0], out=tmp_path / "f.csv", progress=False)
    assert not (tmp_path / "f.csv").exists()
    # sweeping p_star itself replaces the function at every point: fine
    assert sweep_fingerprint(fn, "p_star") == sweep_fingerprint(SCENE, "p_star")
    law = SCENE.replace(friction_law=lambda s, theta: 0.4 + 0.0 * s)
    with pytest.raises(bm.SceneError, match="friction_law is a user friction law"):
        bm.sweep(law, "p_star", [100.0], out=tmp_path / "g.csv", progress=False)


def test_resume_refuses_another_scene_method_options_or_param(tmp_path):
    out = tmp_path / "s.csv"
    first = _quick([100.0], out)
    text = out.read_text()
    lines = text.splitlines()
    assert (
        lines[0] == "p_star,stop_time,failure,wall_time,stick_phases"
        and lines[1] == "# brake_mol sweep"
    )
    assert f"# fingerprint: {first.meta['fingerprint']}" in lines
    assert first.meta["fingerprint"] == sweep_fingerprint(SCENE, "p_star", "ida", {"rtol": 1e-6})
    cases = [
        (
            dict(scene=SCENE.replace(n_elements=12, t_end=500.0)),
            r"scene n_elements = 10 \(now 12\), t_end = 600.0 \(now 500.0\)",
        ),
        (dict(method="cvode"), r"method 'ida' \(now 'cvode'\)"),
        (dict(rtol=1e-7), r"options rtol = 1e-06 \(now 1e-07\)"),
        (dict(error_bars=True), r"error_bars False \(now True\)"),
    ]
    for kw, what in cases:
        with pytest.raises(bm.SceneError, match=what) as err:
            _quick([100.0, 200.0], out, **kw)
        msg = str(err.value)
        assert msg.startswith(f"{out}: holds a different sweep") and "\n" not in msg
        assert "on_mismatch='overwrite'" in msg
        assert out.read_text() == text  # refused: the file is left alone
    with pytest.raises(bm.SceneError, match=r"holds a sweep of 'p_star', not 'omega0'"):
        bm.sweep(SCENE, "omega0", [5.0], out=out, rtol=1e-6, progress=False)
    # the swept field's value in the scene is not part of the sweep: resumed
    again = _quick([100.0], out, scene=SCENE.replace(p_star=7.0))
    assert again.meta["computed"] == 0 and again.stop_times[0] == first.stop_times[0]
    assert out.read_text() == text  # nothing computed, a clean file: untouched
    with pytest.raises(bm.SceneError, match="on_mismatch"):
        _quick([100.0], out, on_mismatch="new")


def test_old_format_file_refused_and_overwrite_starts_afresh(tmp_path):
    out = tmp_path / "old.csv"
    out.write_text('p_star,stop_time,error,wall_time\n100.0,4.0,"",0.1\n200.0,3.0,"",0.1\n')
    old = out.read_text()
    with pytest.raises(
        bm.SceneError,
        match=r"old.csv: has no fingerprint header .*"
        r"on_mismatch='overwrite'",
    ):
        _quick([100.0, 200.0], out)
    assert out.read_text() == old
    res = _quick([100.0, 200.0], out, on_mismatch="overwrite")
    assert res.meta["computed"] == 2 and res.stop_times[0] != 4.0
    assert read_sweep_file(out).fingerprint == res.meta["fingerprint"]
    assert [l.split(",")[0] for l in _data_lines(out)] == ["100.0", "200.0"]
    # a file of another sweep, overwritten: the new sweep's rows only, then resumed
    other = _quick([300.0], out, scene=SCENE.replace(omega0=9.0), on_mismatch="overwrite")
    assert other.meta["computed"] == 1 and len(_data_lines(out)) == 1
    assert _quick([300.0], out, scene=SCENE.replace(omega0=9.0)).meta["computed"] == 0
    with pytest.raises(bm.SceneError, match="omega0 = 9.0 \\(now 10.0\\)"):
        _quick([300.0], out)
    notsweep = tmp_path / "x.csv"
    notsweep.write_text("a,b\n1,2\n")
    with pytest.raises(bm.SceneError, match="is not a sweep file"):
        _quick([100.0], notsweep)


def _replace_row(path, value, new_line):
    lines = path.read_text().splitlines()
    i = next(i for i, l in enumerate(lines) if l.startswith(f"{value!r},"))
    lines[i] = new_line
    path.write_text("\n".join(lines) + "\n")


def test_failed_points_retried_on_resume_unless_kept(tmp_path):
    out = tmp_path / "f.csv"
    good = _quick([100.0, 200.0, 300.0], out)
    _replace_row(out, 200.0, "200.0,nan,SolverError: boom; at t = 1,0.5,nan")
    kept = _quick([100.0, 200.0, 300.0], out, retry_failed=False)
    assert kept.meta["computed"] == 0 and kept.errors == ["", "SolverError: boom; at t = 1", ""]
    assert math.isnan(kept.stop_times[1])
    res = _quick([100.0, 200.0, 300.0], out)
    assert res.meta["computed"] == 1 and res.meta["retried"] == 1
    assert res.errors == ["", "", ""]
    np.testing.assert_array_equal(res.stop_times, good.stop_times)
    rows = _data_lines(out)
    assert [l.split(",")[0] for l in rows] == ["100.0", "200.0", "300.0"]  # once each
    assert read_sweep_file(out).rows[200.0][1] == ""
    # a duplicate row of a value (a retried point appended before a kill): the last wins,
    # the file is rewritten with one row for it
    with open(out, "a") as fh:
        fh.write("100.0,nan,SolverError: old,0.1,nan\n" + rows[0] + "\n")
    assert read_sweep_file(out).superseded == 2
    again = _quick([100.0, 200.0, 300.0], out)
    assert again.meta["computed"] == 0 and again.stop_times[0] == good.stop_times[0]
    assert _data_lines(out) == rows


def test_cut_rows_dropped_recomputed_and_never_swallow_later_rows(tmp_path):
    out = tmp_path / "c.csv"
    full = _quick([100.0, 200.0, 300.0], out)
    lines = out.read_text().splitlines()
    r300 = next(l for l in lines if l.startswith("300.0,"))
    # a row cut inside a quoted error text (the old reader swallowed every later row), a row
    # cut short, and a last row without its end of line
    body = [l for l in lines if l is not r300]
    out.write_text(
        "\n".join(
            body
            + ['150.0,nan,"SolverError: cut in the mid', r300, "250.0,3.5", "260.0,3.0,,0.1,3.0"]
        )
    )
    with pytest.warns(RuntimeWarning, match=r"dropped 3 cut or malformed line\(s\)") as rec:
        res = _quick([100.0, 150.0, 200.0, 250.0, 260.0, 300.0], out)
    msg = str(rec[0].message)
    assert "unclosed quote" in msg and "2 fields, not 5" in msg and "cut (no end of line)" in msg
    assert res.meta["computed"] == 3 and res.meta["dropped_lines"] == 3
    assert res.stop_times[-1] == full.stop_times[-1] and np.all(np.isfinite(res.stop_times))
    rows = _data_lines(out)
    assert [float(l.split(",")[0]) for l in rows] == [100.0, 150.0, 200.0, 250.0, 260.0, 300.0]
    assert rows[-1] == r300  # kept as written
    assert read_sweep_file(out).clean and out.read_text().endswith("\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _quick([100.0, 300.0], out).meta["computed"] == 0


def test_file_in_the_order_of_the_values_and_one_row_per_value(tmp_path):
    out = tmp_path / "o.csv"
    res = _quick([300.0, 100.0, 300.0, 200.0], out)  # a repeated value: one row
    assert (
        list(res.values) == [300.0, 100.0, 300.0, 200.0] and res.stop_times[0] == res.stop_times[2]
    )
    assert [l.split(",")[0] for l in _data_lines(out)] == ["300.0", "100.0", "200.0"]
    assert res.to_csv() == out.read_text()  # the export is the file
    text = out.read_text()
    assert _quick([100.0], out).meta["computed"] == 0 and out.read_text() == text
    ext = _quick([400.0, 100.0], out)  # this sweep's values first, then the file's others
    assert ext.meta["computed"] == 1 and ext.meta["from_file"] == 1
    assert [l.split(",")[0] for l in _data_lines(out)] == ["400.0", "100.0", "300.0", "200.0"]
    # a to_csv export resumes like the sweep's own file
    exported = tmp_path / "e.csv"
    res.to_csv(exported)
    assert _quick([300.0, 100.0, 200.0], exported).meta["computed"] == 0


def test_file_reads_with_common_loaders(tmp_path):
    out = tmp_path / "l.csv"
    _quick([100.0, 200.0], out)
    _quick([300.0], tmp_path / "fail.csv", max_steps=20)  # a real failure message
    fail_row = _data_lines(tmp_path / "fail.csv")[0]
    with open(out, "a") as fh:  # the failure as a row of this file (retry_failed=False below)
        fh.write(fail_row + "\n")
    res = _quick([100.0, 200.0, 300.0], out, retry_failed=False)
    assert res.meta["computed"] == 0 and res.failures[2].startswith("[-1] SolverError")
    assert list(res.codes) == [1, 1, -1]  # stopped, stopped, too many steps (SUNDIALS -1)
    tab = np.genfromtxt(out, names=True, delimiter=",", comments="#", dtype=None, encoding=None)
    assert tab.dtype.names == ("p_star", "stop_time", "failure", "wall_time", "stick_phases")
    np.testing.assert_array_equal(tab["p_star"], [100.0, 200.0, 300.0])
    np.testing.assert_array_equal(tab["stop_time"], res.stop_times)
    assert list(tab["failure"]) == res.failures
    with open(out, newline="") as fh:
        rows = list(csv.reader(l for l in fh if not l.startswith("#")))
    assert (
        rows[0] == ["p_star", "stop_time", "failure", "wall_time", "stick_phases"]
        and len(rows) == 4
    )
    assert [float(r[1]) for r in rows[1:3]] == list(res.stop_times[:2])
    assert rows[3][2] == res.failures[2]
    header = read_sweep_file(out).header
    assert json.loads(header["scene"])["n_elements"] == 10 and header["method"] == "ida"
    pd = pytest.importorskip("pandas")
    frame = pd.read_csv(out, comment="#")
    assert list(frame.columns) == ["p_star", "stop_time", "failure", "wall_time", "stick_phases"]
    assert list(frame["p_star"]) == [100.0, 200.0, 300.0]


def test_error_bars_file_round_trips(tmp_path):
    out = tmp_path / "b.csv"
    res = _quick([200.0], out, error_bars=True)
    assert _data_lines(out)[0].count(",") == 6
    again = _quick([200.0], out, error_bars=True)
    assert again.meta["computed"] == 0
    assert again.stop_time_errors[0] == res.stop_time_errors[0]
    assert again.near_jump[0] == res.near_jump[0]


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_plain_lines_off_a_terminal_and_a_bar_on_one(tmp_path, capsys, monkeypatch):
    _quick([100.0, 200.0], tmp_path / "p.csv", progress=False)
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(progress_bar, "_LOG_INTERVAL", 0.0)
    _quick([100.0, 200.0, 300.0], tmp_path / "p.csv", progress=True)
    err = capsys.readouterr().err
    assert "\r" not in err and "\033" not in err
    lines = err.splitlines()
    assert lines[0] == f"sweep p_star: 3 points, 2 from {tmp_path / 'p.csv'}, 1 to compute"
    assert lines[1].startswith("sweep p_star: 1/1 computed, 0 failed, ") and len(lines) == 2
    tty = _Tty()
    monkeypatch.setattr(progress_bar, "_TTY_INTERVAL", 0.0)
    monkeypatch.setattr(sys, "stderr", tty)
    bm.sweep(SCENE, "p_star", [100.0, 200.0], rtol=1e-6)
    monkeypatch.undo()
    text = tty.getvalue()
    assert text.startswith("sweep p_star: 2 points, 2 to compute\n")
    assert "\r" in text and "[##########..........] 1/2 0 failed" in text
    assert "[####################] 2/2 0 failed" in text and text.endswith("\n")


_num = st.floats(allow_nan=True, allow_infinity=True)
_row = st.tuples(
    st.floats(allow_nan=False, allow_infinity=False),
    _num,
    st.text(max_size=30),
    st.floats(min_value=0.0, max_value=1e6),
    st.one_of(st.just(math.nan), st.integers(0, 50).map(float)),
)


@settings(max_examples=200, deadline=None)
@given(rows=st.lists(_row, max_size=6, unique_by=lambda r: r[0]), cut=st.integers(0, 10**6))
def test_rows_round_trip_and_a_cut_file_keeps_every_complete_row(tmp_path_factory, rows, cut):
    desc = sweep_description(SCENE, "p_star", "ida", {"rtol": 1e-6})
    header = sweep_file.header_lines(desc, sweep_file.digest(desc))
    cols = sweep_file.file_columns("p_star", False)
    items = [(v + 0.0, (T, e, w, k)) for v, T, e, w, k in rows]  # -0.0 is the value 0.0
    text = sweep_file.file_text(cols, header, items)
    head = len(sweep_file.file_text(cols, header, []).encode())
    data = text.encode()
    cut = head + cut % (len(data) - head + 1)  # the header is written atomically: cut after
    path = tmp_path_factory.mktemp("cut") / "r.csv"
    path.write_bytes(data[:cut])
    f = read_sweep_file(path)
    complete = data[:cut].count(b"\n") - (len(header) + 1)
    assert f.fingerprint == sweep_file.digest(desc) and len(f.dropped) <= 1
    assert list(f.rows) == [v for v, _ in items[:complete]]
    for (_v, (T, e, w, k)), got in zip(items, f.rows.values()):
        assert got[0] == T or (math.isnan(T) and math.isnan(got[0]))
        assert got[1] == sweep_file.clean_error(e) and got[2] == w
        assert got[3] == k or (math.isnan(k) and math.isnan(got[3]))
        assert sweep_file.clean_error(got[1]) == got[1]
        assert not set(got[1]) & set(',"#\n\r')
    assert len(f.dropped) == (cut < len(data) and data[cut - 1 : cut] != b"\n" and cut > head)


def test_a_file_from_before_a_new_field_resumes_if_the_field_is_at_its_default(tmp_path):
    """A sweep file written before a scene field existed (here: θ_dev and γ_dev, added in
    issue 22; validation/regime_map.csv is such a file) holds this sweep's points when the new
    fields are at their defaults, which keep the old results; at another value it is refused,
    naming the field."""
    import json

    from brake_mol.sweeps.file import digest

    scene = bm.Scene.paper_example(3).replace(n_elements=10)
    out = tmp_path / "old.csv"
    first = bm.sweep(scene, "p_star", [100.0, 200.0], out=out, progress=False)
    lines = out.read_text().splitlines()
    head = {l.split(": ", 1)[0]: i for i, l in enumerate(lines) if l.startswith("# ")}
    old_scene = json.loads(lines[head["# scene"]].split(": ", 1)[1])
    for k in ("theta_dev", "gamma_dev"):
        old_scene.pop(k, None)
    desc = {
        "format": int(lines[head["# format"]].split(": ", 1)[1]),
        "brake_mol": lines[head["# brake_mol"]].split(": ", 1)[1],
        "param": "p_star",
        "method": "ida",
        "error_bars": False,
        "options": json.loads(lines[head["# options"]].split(": ", 1)[1]),
        "scene": old_scene,
    }
    lines[head["# scene"]] = f"# scene: {json.dumps(old_scene)}"
    lines[head["# fingerprint"]] = f"# fingerprint: {digest(desc)}"
    out.write_text("\n".join(lines) + "\n")
    again = bm.sweep(scene, "p_star", [100.0, 200.0], out=out, progress=False)
    assert again.meta["computed"] == 0
    np.testing.assert_array_equal(again.stop_times, first.stop_times)
    with pytest.raises(bm.SceneError, match="theta_dev"):
        bm.sweep(scene.replace(theta_dev=0.5), "p_star", [100.0], out=out, progress=False)


def test_a_file_with_the_old_error_column_is_resumed(tmp_path):
    """Before issue 25 the failure column was called ``error`` (beside ``stop_time_error``,
    the error bar): such a file is read and resumed as it is, its failures in ``failures``
    (``errors``, the old attribute, still reads them)."""
    out = tmp_path / "old_names.csv"
    _quick([300.0], out, max_steps=20)  # one failed point
    new = out.read_text()
    assert new.startswith("p_star,stop_time,failure,")
    out.write_text(new.replace("p_star,stop_time,failure,", "p_star,stop_time,error,", 1))
    res = _quick([300.0], out, max_steps=20, retry_failed=False)
    assert res.meta["computed"] == 0 and res.meta["from_file"] == 1
    assert res.failures[0].startswith("[-1] SolverError") and res.errors is res.failures
    assert list(res.codes) == [-1]
    more = _quick([300.0, 100.0], out, max_steps=20, retry_failed=False)  # extends the file
    assert more.meta["computed"] == 1 and more.failed.tolist() == [True, True]  # 20 steps
    assert read_sweep_file(out).is_sweep and len(read_sweep_file(out).rows) == 2
