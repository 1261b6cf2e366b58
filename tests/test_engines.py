"""Issue 15: sweeps on a Dask cluster, N-D grids, SweepResult as xarray / NetCDF.

The Dask tests need the optional extra (``pip install -e ".[test,dask]"``, as .ci/run does);
the grid and CSV tests do not."""

import importlib
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.sweeps.run import read_sweep_file

SCENE = bm.Scene.paper_example(3).replace(n_elements=10)
GRID = {"p_star": [60.0, 200.0, 400.0], "omega0": [5.0, 10.0]}


@pytest.fixture(scope="module")
def grid_result():
    return bm.sweep(SCENE, GRID, rtol=1e-6, progress=False)


# ---------------------------------------------------------------------- N-D grids
def test_a_grid_point_equals_the_single_query(grid_result):
    res = grid_result
    assert res.stop_times.shape == (3, 2) and res.params == ("p_star", "omega0")
    assert res.values.shape == (3, 2, 2) and tuple(res.values[1, 0]) == (200.0, 5.0)
    for i, p in enumerate(GRID["p_star"]):
        for j, w in enumerate(GRID["omega0"]):
            T = bm.stopping_time(SCENE.replace(p_star=p, omega0=w), rtol=1e-6)
            assert res.stop_times[i, j] == T  # bit for bit
    # the exact inclusion counts its stick phases; T* grows with omega0 at fixed p*
    assert np.all(res.stick_phases >= 1) and np.all(np.diff(res.stop_times, axis=1) > 0)
    assert not res.failed.any() and res.failed.shape == (3, 2)


def test_a_grid_file_resumes_and_refuses_another_grid(tmp_path, grid_result):
    out = tmp_path / "g.csv"
    part = bm.sweep(
        SCENE, {"p_star": [60.0, 200.0], "omega0": [5.0, 10.0]}, rtol=1e-6, progress=False, out=out
    )
    assert part.meta["computed"] == 4
    full = bm.sweep(SCENE, GRID, rtol=1e-6, progress=False, out=out)
    assert full.meta["computed"] == 2 and full.meta["from_file"] == 4
    np.testing.assert_array_equal(full.stop_times, grid_result.stop_times)
    f = read_sweep_file(out)
    assert f.param == "p_star,omega0" and len(f.rows) == 6 and f.clean
    assert list(f.rows)[:2] == [(60.0, 5.0), (60.0, 10.0)]  # C order, first axis slowest
    with pytest.raises(bm.SceneError, match="holds a sweep of 'p_star,omega0', not 'p_star'"):
        bm.sweep(SCENE, "p_star", [60.0], rtol=1e-6, progress=False, out=out)
    back = bm.load_sweep(out)
    np.testing.assert_array_equal(back.stop_times, grid_result.stop_times)
    assert back.axes.keys() == grid_result.axes.keys()


def test_bad_grids_are_refused_in_one_line():
    cases = [
        ({"p_star": [1.0], "omgea0": [1.0]}, "unknown scene field 'omgea0'"),
        ({"p_star": [1.0, 1.0], "omega0": [5.0]}, "each value once"),
        ({"p_star": [], "omega0": [5.0]}, "non-empty"),
        ({}, "empty grid"),
        ({"p_star": "1,2"}, "not text"),
    ]
    for grid, words in cases:
        with pytest.raises(bm.SceneError, match=words):
            bm.sweep(SCENE, grid, progress=False)
    with pytest.raises(bm.SceneError, match="give no values argument"):
        bm.sweep(SCENE, GRID, [1.0, 2.0], progress=False)
    with pytest.raises(bm.SceneError, match="engine = 'dusk'"):
        bm.sweep(SCENE, "p_star", [100.0], engine="dusk", progress=False)
    with pytest.raises(bm.SceneError, match="needs|engine='dask'"):
        bm.sweep(SCENE, "p_star", [100.0], scheduler="tcp://x:1", progress=False)


def test_the_cli_sweeps_a_grid_and_writes_netcdf(tmp_path, capsys):
    pytest.importorskip("h5netcdf")
    from brake_mol.cli.main import main

    nc, png = tmp_path / "map.nc", tmp_path / "map.png"
    assert (
        main(
            [
                "sweep",
                "example3",
                "p_star",
                "60,200,400",
                "omega0",
                "5,10",
                "--set",
                "n_elements=10",
                "--rtol",
                "1e-6",
                "--out",
                str(nc),
                "--plot",
                str(png),
                "--quiet",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "6 points (3x2), 0 failed" in out and f"wrote {nc}" in out
    assert png.stat().st_size > 5000
    back = bm.load_sweep(nc)
    assert back.stop_times.shape == (3, 2)
    assert main(["sweep", "example3", "p_star", "60", "omega0", "--quiet"]) == 2
    assert "PARAM VALUES pairs" in capsys.readouterr().err
    assert main(["sweep", "example3", "p_star", "60", "--out", str(tmp_path / "x.csv")]) == 2
    assert "a NetCDF file" in capsys.readouterr().err


# ---------------------------------------------------------------------- xarray / NetCDF
def test_sweep_result_round_trips_through_netcdf_and_csv(tmp_path, grid_result):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    ds = grid_result.to_xarray()
    assert ds["stop_time"].dims == ("p_star", "omega0")
    np.testing.assert_array_equal(ds["stop_time"].values, grid_result.stop_times)
    assert ds["stop_time"].sel(p_star=200.0, omega0=10.0) == grid_result.stop_times[1, 1]
    assert bm.Scene.from_toml_text(ds.attrs["scene_toml"]) == SCENE
    assert "scikit-sundae" in ds.attrs["versions"] and ds.attrs["method"] == "ida"
    path = tmp_path / "g.nc"
    grid_result.to_netcdf(path)
    back = bm.load_sweep(path)
    for name in ("stop_times", "wall_times", "stick_phases", "values"):
        np.testing.assert_array_equal(getattr(back, name), getattr(grid_result, name))
    assert (
        back.param == grid_result.param
        and back.meta["fingerprint"] == grid_result.meta["fingerprint"]
    )
    assert np.array_equal(back.errors, grid_result.errors)
    # a loaded result exported as CSV resumes its sweep: nothing recomputed
    csv = tmp_path / "g.csv"
    back.to_csv(csv)
    again = bm.sweep(SCENE, GRID, rtol=1e-6, progress=False, out=csv)
    assert again.meta["computed"] == 0
    with xr.open_dataset(path, engine="h5netcdf") as opened:
        assert opened["stick_phases"].attrs["long_name"].startswith("stick phases")


def test_a_1d_sweep_with_failures_and_error_bars_round_trips(tmp_path):
    pytest.importorskip("h5netcdf")
    res = bm.sweep(
        SCENE.replace(n_elements=6),
        "p_star",
        [100.0, 300.0],
        rtol=1e-6,
        progress=False,
        error_bars=True,
    )
    bad = bm.sweep(SCENE, "p_star", [100.0], rtol=1e-6, max_steps=20, progress=False)
    for r in (res, bad):
        path = tmp_path / "r.nc"
        r.to_netcdf(path)
        back = bm.load_sweep(path)
        np.testing.assert_array_equal(back.stop_times, r.stop_times)
        assert back.errors == r.errors and back.values.tolist() == r.values.tolist()
    assert back.failed.all() and "max_steps" in back.errors[0]
    np.testing.assert_array_equal(bm.load_sweep(tmp_path / "r.nc").stop_times, bad.stop_times)
    path = tmp_path / "bars.nc"
    res.to_netcdf(path)
    back = bm.load_sweep(path)
    np.testing.assert_array_equal(back.stop_time_errors, res.stop_time_errors)
    np.testing.assert_array_equal(back.near_jump, res.near_jump)
    with pytest.raises(bm.SceneError, match="no such file"):
        bm.load_sweep(tmp_path / "none.nc")


def test_missing_extra_is_one_clear_line(monkeypatch):
    real = importlib.import_module

    def fake(name, *a, **k):
        if name in ("distributed", "xarray", "h5netcdf"):
            raise ImportError(name)
        return real(name, *a, **k)

    monkeypatch.setattr(importlib, "import_module", fake)
    with pytest.raises(
        ImportError,
        match=r"needs the optional extra: pip install "
        r"'brake-mol\[dask\]'",
    ):
        bm.sweep(SCENE, "p_star", [100.0], engine="dask", progress=False)
    res = bm.sweep(SCENE.replace(n_elements=4), "p_star", [100.0], rtol=1e-6, progress=False)
    with pytest.raises(ImportError, match="SweepResult.to_xarray needs the optional extra"):
        res.to_xarray()


# ---------------------------------------------------------------------- the Dask engine
@pytest.fixture(scope="module")
def local_cluster():
    distributed = pytest.importorskip("distributed")
    import logging

    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, dashboard_address=None, silence_logs=logging.ERROR
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        yield client


def test_a_local_cluster_sweep_equals_the_local_engine(local_cluster, grid_result, tmp_path):
    values = np.linspace(60, 400, 8)
    local = bm.sweep(SCENE, "p_star", values, rtol=1e-6, progress=False, workers=2)
    dask = bm.sweep(
        SCENE,
        "p_star",
        values,
        rtol=1e-6,
        progress=False,
        engine="dask",
        scheduler=local_cluster,
        out=tmp_path / "d.csv",
    )
    np.testing.assert_array_equal(dask.stop_times, local.stop_times)
    np.testing.assert_array_equal(dask.stick_phases, local.stick_phases)
    assert dask.meta["engine"] == "dask" and dask.meta["computed"] == 8
    assert len(read_sweep_file(tmp_path / "d.csv").rows) == 8
    g = bm.sweep(SCENE, GRID, rtol=1e-6, progress=False, engine="dask", scheduler=local_cluster)
    np.testing.assert_array_equal(g.stop_times, grid_result.stop_times)
    # a lambda p_star travels to the workers by cloudpickle (no file: not fingerprinted)
    ramp = SCENE.replace(p_star=lambda t: 150.0 + 50.0 * t)
    a = bm.sweep(ramp, "omega0", [5.0, 10.0], rtol=1e-6, progress=False)
    b = bm.sweep(
        ramp,
        "omega0",
        [5.0, 10.0],
        rtol=1e-6,
        progress=False,
        engine="dask",
        scheduler=local_cluster,
    )
    np.testing.assert_array_equal(a.stop_times, b.stop_times)


def _start(cmd, **kw):
    return subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, **kw
    )


def _kill(proc):
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=30)


@pytest.mark.slow(seconds=10)
def test_a_worker_killed_mid_sweep_loses_nothing(tmp_path):
    """A real ``dask scheduler`` and two ``dask worker`` processes; one worker (and its
    nanny) SIGKILLed after a few points: the other finishes the sweep, every point is stored
    once and equals the local engine's."""
    pytest.importorskip("distributed")
    sched_file = tmp_path / "scheduler.json"
    env = dict(os.environ, DASK_DISTRIBUTED__WORKER__DAEMON="False")
    sched = _start(
        [
            sys.executable,
            "-m",
            "distributed.cli.dask_scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(sched_file),
        ],
        env=env,
    )
    workers = []
    try:
        t0 = time.time()
        while not sched_file.exists() and time.time() - t0 < 60:
            time.sleep(0.1)
        assert sched_file.exists(), "the scheduler did not start"
        for _ in range(2):
            workers.append(
                _start(
                    [
                        sys.executable,
                        "-m",
                        "distributed.cli.dask_worker",
                        "--scheduler-file",
                        str(sched_file),
                        "--nthreads",
                        "1",
                        "--nworkers",
                        "1",
                        "--no-dashboard",
                    ],
                    env=env,
                )
            )
        import distributed

        with distributed.Client(scheduler_file=str(sched_file), timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
            out = tmp_path / "k.csv"
            values = np.linspace(60, 400, 16)
            box = {}
            th = threading.Thread(
                target=lambda: box.update(
                    res=bm.sweep(
                        SCENE,
                        "p_star",
                        values,
                        rtol=1e-7,
                        progress=False,
                        engine="dask",
                        scheduler=str(sched_file),
                        out=out,
                    )
                )
            )
            th.start()
            t0 = time.time()

            def stored():  # the file is replaced as points come in: a read can miss it
                try:
                    return sum(1 for l in out.read_text().splitlines()[1:] if not l.startswith("#"))
                except FileNotFoundError:
                    return 0

            while time.time() - t0 < 120:
                if stored() >= 3:
                    break
                time.sleep(0.02)
            at_kill = stored()
            _kill(workers[0])
            assert 3 <= at_kill < 16, at_kill  # killed mid-sweep
            th.join(timeout=300)
            assert not th.is_alive(), "the sweep did not finish after a worker was lost"
        res = box["res"]
        rows = [l for l in out.read_text().splitlines()[1:] if not l.startswith("#")]
        assert sorted(float(l.split(",")[0]) for l in rows) == sorted(values.tolist())
        assert len(rows) == 16 and not res.failed.any()
        local = bm.sweep(SCENE, "p_star", values, rtol=1e-7, progress=False)
        np.testing.assert_array_equal(res.stop_times, local.stop_times)
    finally:
        for w in workers:
            _kill(w)
        _kill(sched)


def test_identify_runs_its_forward_solves_on_dask(local_cluster):
    """The same fit on the Dask engine: the forward runs are deterministic, so the optimum
    and its error bars are the local engine's, bit for bit."""
    data = bm.Measurements.example("example1-pin")
    guess = bm.Scene.paper_example(1).replace(
        n_elements=8, t_end=1.0, omega_prescribed=5.0, lambda1=0.37
    )
    fit = {"lambda1": (0.05, 1.0)}
    a = bm.identify(guess, data, fit=fit, workers=2, mesh_check=False)
    b = bm.identify(guess, data, fit=fit, engine="dask", scheduler=local_cluster, mesh_check=False)
    assert a.values == b.values and a.stderr == b.stderr and a.n_solves == b.n_solves
    assert abs(b.values["lambda1"] - 0.4) < 5 * b.stderr["lambda1"] + 1e-3
    with pytest.raises(bm.SceneError, match="lamda1"):
        bm.identify(guess, data, fit={"lamda1": None}, engine="dask", scheduler=local_cluster)
