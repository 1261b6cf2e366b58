"""Solution as xarray / NetCDF / CSV (brake_mol.solution): bit-for-bit round trips of every
kind of run, the Dataset layout, the CSV readers, refusals and the missing optional extra."""

import csv
import dataclasses
import importlib.util
import io
import subprocess
import sys
import warnings

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.errors import BrakeMolError, SceneError
from brake_mol.progress import Progress
from brake_mol.solution.encoding import FORMAT, WHEEL_FIELDS
from brake_mol.solution.load import load_solution, solution_from_xarray
from brake_mol.solution.schema import SERIES, VARIABLES
from brake_mol.wheel import WheelMesh
from brake_mol.wheel.result import WheelResult

EX1 = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.2)
NETCDF = all(importlib.util.find_spec(m) is not None for m in ("xarray", "h5netcdf", "h5py"))
needs_netcdf = pytest.mark.skipif(
    not NETCDF, reason="needs the [dask] extra: xarray, h5netcdf, h5py"
)


def _same_array(a, b, what):
    assert (a is None) == (b is None), what
    if a is None:
        return
    assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape, what
    assert a.tobytes() == b.tobytes(), what  # bit for bit, NaNs included


def assert_same_solution(a: bm.Solution, b: bm.Solution, wheel: bool = True, fields: bool = True):
    """Every dataclass field of the two Solutions equal (arrays bit for bit), and the summary."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name in ("displacement", "temperature", "field_t") and not fields:
            assert y is None, f.name
        elif f.name == "wheel" and not wheel:
            assert y is None
        elif f.name == "wheel":
            _same_wheel(x, y)
        elif f.name in ("energy", "series"):
            assert list(x) == list(y)
            for k in x:
                _same_array(x[k], y[k], f"{f.name}[{k}]")
        elif isinstance(x, np.ndarray) or x is None and f.type.startswith("np.ndarray"):
            _same_array(x, y, f.name)
        else:
            assert x == y, (f.name, x, y)
            assert type(x) is type(y) or f.name == "stop_time", f.name
    if wheel and fields:
        assert a.summary() == b.summary()


def _same_wheel(x: WheelResult | None, y: WheelResult | None):
    assert (x is None) == (y is None)
    if x is None:
        return
    for g in dataclasses.fields(x):
        u, v = getattr(x, g.name), getattr(y, g.name)
        if g.name == "mesh":
            assert (u is None) == (v is None)
            if u is not None:
                for k in ("r", "phi", "x"):
                    _same_array(getattr(u, k), getattr(v, k), f"wheel.mesh.{k}")
                assert u.mass == v.mass
        elif g.name == "snapshots":
            assert len(u) == len(v)
            for i, (p, q) in enumerate(zip(u, v)):
                _same_array(p, q, f"wheel.snapshots[{i}]")
        elif isinstance(u, np.ndarray) or u is None:
            _same_array(u, v, f"wheel.{g.name}")
        else:
            assert u == v and type(u) is type(v), (g.name, u, v)


class _Cut(Progress):
    """Ctrl-C once the run is past ``at`` (simulate raises bm.Interrupted with the run up to
    there, status "interrupted")."""

    def __init__(self, t_end, at):
        super().__init__(t_end, stream=io.StringIO(), interval=0.0)
        self.at = at

    def update(self, t, omega, steps):
        if t > self.at:
            raise KeyboardInterrupt


def _interrupted(scene, at):
    with pytest.raises(bm.Interrupted) as cut:
        bm.simulate(scene, progress=_Cut(scene.t_end, at))
    return cut.value.solution


@pytest.fixture(scope="module")
def runs():
    field = EX1.replace(wheel_model="field", R=0.25, t_end=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", bm.EnergyBalanceWarning)
        return {
            "ida": bm.simulate(EX1, method="ida"),
            "paper": bm.simulate(EX1, method="paper"),  # warned: its energy balance
            # exact inclusion, several slip and stick phases, to t_end
            "switching": bm.simulate(EX1.replace(friction="switching", t_end=0.5), rtol=1e-7),
            # exact inclusion that sticks until the wheel stops
            "stopped": bm.simulate(
                EX1.replace(friction="switching", omega0=1.0, t_end=20.0), rtol=1e-6
            ),
            "interrupted": _interrupted(EX1, 0.05),
            "lumped": bm.simulate(EX1.replace(wheel_model="lumped")),
            "field": bm.simulate(field, wheel_mesh=WheelMesh.for_scene(field, per_radius=1.0)),
            "pin": bm.simulate(
                EX1.replace(
                    omega_prescribed=bm.PrescribedSpeed([0, 1], [0, 5.0]),
                    p_star=bm.PiecewiseLinear([0, 0.1, 1], [0, 100, 100]),
                )
            ),
            "t_eval": bm.simulate(EX1, t_eval=np.linspace(0.01, 0.2, 7), fields=False),
        }


def test_the_runs_are_what_the_tests_need(runs):
    assert runs["ida"].displacement.shape == (runs["ida"].field_t.size, 11)
    assert runs["paper"].warnings and "energy balance" in runs["paper"].message
    modes = [m for _, _, m in runs["switching"].friction_modes]
    assert modes.count("stick") >= 2 and "slip+" in modes
    st = runs["stopped"]
    assert st.status == "stopped" and st.friction_modes[-1][2] == "stick"
    assert st.stop_time == st.friction_modes[-1][1]
    cut = runs["interrupted"]
    assert cut.status == "interrupted" and 0.05 < cut.t[-1] < 0.1 and cut.stop_time is None
    assert runs["field"].wheel.model == "field" and len(runs["field"].wheel.snapshots) == 4
    assert runs["lumped"].wheel.model == "lumped" and runs["lumped"].wheel.mesh is None
    assert "drive_work" in runs["pin"].energy
    assert runs["t_eval"].displacement is None and runs["t_eval"].field_t is None


# ---------------------------------------------------------------------------- NetCDF
@needs_netcdf
@pytest.mark.parametrize(
    "kind",
    ["ida", "paper", "switching", "stopped", "interrupted", "lumped", "field", "pin", "t_eval"],
)
def test_netcdf_round_trip_is_bit_for_bit(runs, kind, tmp_path):
    sol = runs[kind]
    path = tmp_path / f"{kind}.nc"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # reading back judges nothing anew
        sol.to_netcdf(path)
        back = load_solution(path)
    assert_same_solution(sol, back)
    assert back.scene == sol.scene and back.status == sol.status
    assert back.stop_time == sol.stop_time and back.stats == sol.stats
    # what reads a Solution reads the loaded one as the original
    assert back.to_csv() == sol.to_csv()
    if sol.energy:
        assert back.relative_energy_mismatch() == sol.relative_energy_mismatch()
    from brake_mol.plotting import plot_solution

    plot_solution(back, tmp_path / f"{kind}.png")
    assert (tmp_path / f"{kind}.png").stat().st_size > 1000
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([f"{kind}.nc", f"{kind}.png"])


@needs_netcdf
def test_switching_run_keeps_phases_and_stick_force(runs, tmp_path):
    sol = runs["switching"]
    ds = sol.to_xarray()
    assert ds.sizes["phase"] == len(sol.friction_modes)
    assert list(ds["phase_mode"].values) == [m for _, _, m in sol.friction_modes]
    sol.to_netcdf(tmp_path / "s.nc")
    back = load_solution(tmp_path / "s.nc")
    assert back.friction_modes == sol.friction_modes
    assert all(
        type(a) is float and type(b) is float and type(m) is str for a, b, m in back.friction_modes
    )
    a, b, _ = next(m for m in sol.friction_modes if m[2] == "stick")
    inside = (sol.t > a) & (sol.t < b)
    assert inside.sum() > 10 and np.all(back.slip[inside] == sol.slip[inside])
    _same_array(sol.stick_force, back.stick_force, "stick_force")


@needs_netcdf
def test_wheel_field_round_trip_serves_its_plots(runs, tmp_path):
    from brake_mol.plotting import plot_wheel_face, plot_wheel_track

    sol = runs["field"]
    sol.to_netcdf(tmp_path / "w.nc")
    back = load_solution(tmp_path / "w.nc")
    W, V = sol.wheel, back.wheel
    _same_array(sol.wheel_contact_temperature, back.wheel_contact_temperature, "on t")
    for i in range(len(W.snapshots)):
        for p, q in zip(W.track(i), V.track(i)):
            _same_array(p, q, f"track({i})")
    assert V.stats == W.stats and type(V.stats["mesh"]) is tuple  # tuples stay tuples
    assert "wheel theta" in back.summary() and back.summary() == sol.summary()
    plot_wheel_face(back, tmp_path / "face.png")
    plot_wheel_track(back, tmp_path / "track.png")
    ds = sol.to_xarray()
    assert ds["wheel_snapshots"].dims == ("wheel_snapshot_t", "wheel_r", "wheel_phi")
    assert ds.sizes["wheel_r"] == W.mesh.r.size and ds.sizes["wheel_x"] == W.mesh.x.size
    assert ds["wheel_contact_temperature"].dims == ("wheel_t",)


def test_wheel_fields_are_all_stored():
    # a WheelResult field the Dataset does not know would be lost without a word
    assert set(WHEEL_FIELDS) == {f.name for f in dataclasses.fields(WheelResult)}


@needs_netcdf
def test_dataset_layout_units_and_attributes(runs):
    sol = runs["stopped"]
    ds = sol.to_xarray()
    assert set(ds.dims) == {"t", "field_t", "x", "phase"}
    for name in (
        "omega",
        "tip_displacement",
        "tip_temperature",
        "wear",
        "pressure",
        "frictional_power",
        "slip",
        "friction_force",
        "energy_kinetic",
        "energy_strain",
        "energy_viscous_work",
        "energy_friction_work",
    ):
        assert ds[name].dims == ("t",), name
        np.testing.assert_array_equal(
            ds[name].values,
            getattr(sol, name) if not name.startswith("energy_") else sol.energy[name[7:]],
        )
    assert ds["displacement"].dims == ("field_t", "x") == ds["temperature"].dims
    for name, var in ds.variables.items():  # strings (phase_mode) have no units (CF)
        assert "long_name" in var.attrs and name in VARIABLES, name
        assert "units" in var.attrs or var.dtype.kind not in "fiu", name
    # a scaled scene: pure numbers, never s or rad/s; the long name says which scaled variable
    assert ds["omega"].attrs["units"] == "1" == ds["t"].attrs["units"]
    assert "scaled angular speed" in ds["omega"].attrs["long_name"]
    assert a_cf(ds.attrs)
    a = ds.attrs
    assert a["brake_mol_format"] == FORMAT == 2 and a["brake_mol_version"] == bm.__version__
    assert a["method"] == "ida" and a["status"] == "stopped" and a["stop_time"] == sol.stop_time
    assert bm.Scene.from_toml_text(a["scene_toml"]) == sol.scene
    assert solution_from_xarray(ds).stats == sol.stats
    assert np.isnan(runs["ida"].to_xarray().attrs["stop_time"])  # did not stop
    assert "phase" not in runs["ida"].to_xarray().dims  # regularised: no phases


@needs_netcdf
def test_scene_with_python_code_is_refused_by_netcdf_and_kept_out_of_xarray(runs, tmp_path):
    sol = runs["ida"]
    fn = dataclasses.replace(sol, scene=sol.scene.replace(p_star=lambda t: 100.0 + 0 * t))
    law = dataclasses.replace(
        sol, scene=sol.scene.replace(friction_law=bm.FrictionLaw(lambda s, th: 0.3))
    )
    for bad, name in ((fn, "p_star"), (law, "friction_law")):
        path = tmp_path / f"{name}.nc"
        with pytest.raises(SceneError, match=name) as info:
            bad.to_netcdf(path)
        assert "\n" not in str(info.value) and "to_netcdf" in str(info.value)
        assert not path.exists() and not list(tmp_path.iterdir())
        ds = bad.to_xarray()
        assert "scene_toml" not in ds.attrs and name in ds.attrs["scene_not_stored"]
        with pytest.raises(SceneError, match="scene="):
            solution_from_xarray(ds)
        assert solution_from_xarray(ds, scene=bad.scene).scene is bad.scene


@needs_netcdf
def test_write_is_atomic_and_refusals_are_one_line(runs, tmp_path, monkeypatch):
    import xarray

    sol = runs["ida"]
    path = tmp_path / "r.nc"
    sol.to_netcdf(path)
    old = path.read_bytes()

    def broken(self, *a, **k):
        open(a[0], "wb").write(b"half a file")
        raise OSError("disk full")

    monkeypatch.setattr(xarray.Dataset, "to_netcdf", broken)
    with pytest.raises(OSError, match="disk full"):
        sol.to_netcdf(path)
    monkeypatch.undo()
    assert path.read_bytes() == old and [p.name for p in tmp_path.iterdir()] == ["r.nc"]
    with pytest.raises(BrakeMolError, match="is a directory"):
        sol.to_netcdf(tmp_path)
    with pytest.raises(BrakeMolError, match="does not exist"):
        sol.to_netcdf(tmp_path / "no" / "r.nc")
    # a newer format, a file that is not a solution, no file
    ds = sol.to_xarray()
    ds.attrs["brake_mol_format"] = 99
    with pytest.raises(BrakeMolError, match="format 99"):
        solution_from_xarray(ds)
    (tmp_path / "x.txt").write_text("a,b\n1,2\n")
    with pytest.raises(BrakeMolError, match="not a brake_mol solution file"):
        load_solution(tmp_path / "x.txt")
    with pytest.raises(BrakeMolError, match="no such file"):
        load_solution(tmp_path / "missing.nc")


# ---------------------------------------------------------------------------- CSV
def test_csv_names_first_then_metadata(runs, tmp_path):
    sol = runs["stopped"]
    path = tmp_path / "s.csv"
    text = sol.to_csv(path)
    assert path.read_text() == text
    lines = text.splitlines()
    cols = [
        "t",
        "omega",
        "tip_displacement",
        "tip_temperature",
        "wear",
        "pressure",
        "frictional_power",
        "slip",
        "friction_force",
        "beam_heat_flux",
        "energy_kinetic",
        "energy_strain",
        "energy_viscous_work",
        "energy_friction_work",
    ]
    assert lines[0] == ",".join(cols)
    meta = [l for l in lines if l.startswith("#")]
    assert lines[1 : 1 + len(meta)] == meta  # all metadata before the rows
    units = next(l for l in meta if l.startswith("# units: "))
    assert "t=1" in units and "omega=1" in units and units.count("=") == len(cols)
    assert "# units_system: scaled" in meta
    assert "# method: ida" in meta and "# status: stopped" in meta
    assert f"# stop_time: {sol.stop_time!r}" in meta
    toml = meta[meta.index("# scene:") + 1 :]
    assert bm.Scene.from_toml_text("\n".join(l[2:] for l in toml)) == sol.scene

    tab = np.genfromtxt(path, names=True, delimiter=",", comments="#")
    assert list(tab.dtype.names) == cols
    for c in cols:
        want = sol.energy[c[7:]] if c.startswith("energy_") else getattr(sol, c)
        _same_array(np.ascontiguousarray(tab[c]), want, c)  # %.17g: bit for bit
    rows = list(csv.reader(l for l in io.StringIO(text) if not l.startswith("#")))
    assert rows[0] == cols and len(rows) == sol.t.size + 1
    assert [float(r[1]) for r in rows[1:]] == sol.omega.tolist()
    # what the callers of the old layout used still reads the rows
    assert np.loadtxt(path, delimiter=",", skiprows=2).shape == (sol.t.size, len(cols))


def test_csv_reads_with_pandas(runs, tmp_path):
    pd = pytest.importorskip("pandas")
    sol = runs["pin"]
    sol.to_csv(tmp_path / "p.csv")
    # round_trip: the parser that gives back the written digits on every pandas (the older
    # default parser is fast but may be 1 ulp off)
    frame = pd.read_csv(tmp_path / "p.csv", comment="#", float_precision="round_trip")
    assert (
        frame.shape == (sol.t.size, len(SERIES) + len(sol.energy)) and "energy_drive_work" in frame
    )
    assert frame["slip"].to_numpy().tobytes() == sol.slip.tobytes()
    assert frame["energy_drive_work"].to_numpy().tobytes() == sol.energy["drive_work"].tobytes()


@pytest.mark.parametrize("kind", ["ida", "paper", "stopped", "interrupted", "field", "pin"])
def test_load_solution_from_csv_keeps_the_series(runs, kind, tmp_path):
    sol = runs[kind]
    sol.to_csv(tmp_path / "s.csv")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        back = load_solution(tmp_path / "s.csv")
    # the series, scene, status, stats, phases and warnings; beam fields and wheel are lost
    assert_same_solution(sol, back, wheel=False, fields=False)
    assert back.to_csv() == sol.to_csv()
    if sol.wheel is None:
        assert back.summary() == sol.summary()


def test_csv_of_a_scene_with_code(runs, tmp_path):
    sol = runs["ida"]
    fn = dataclasses.replace(sol, scene=sol.scene.replace(p_star=lambda t: 100.0 + 0 * t))
    fn.to_csv(tmp_path / "f.csv")
    assert "# scene: not written: p_star" in (tmp_path / "f.csv").read_text()
    with pytest.raises(SceneError, match="holds no scene.*scene="):
        load_solution(tmp_path / "f.csv")
    back = load_solution(tmp_path / "f.csv", scene=fn.scene)
    _same_array(back.omega, sol.omega, "omega")
    sol.to_csv(tmp_path / "g.csv")
    with pytest.raises(SceneError, match="differs"):
        load_solution(tmp_path / "g.csv", scene=sol.scene.replace(lambda1=0.3))


# ---------------------------------------------------------------------------- the extra
def test_missing_extra_is_one_clear_line(runs, monkeypatch, tmp_path):
    sol = runs["ida"]
    monkeypatch.setitem(sys.modules, "xarray", None)  # import xarray -> ImportError
    with pytest.raises(ImportError) as info:
        sol.to_xarray()
    msg = str(info.value)
    assert (
        msg.startswith("Solution.to_xarray needs the optional extra: pip install 'brake-mol[dask]'")
        and "\n" not in msg
    )
    with pytest.raises(ImportError, match=r"Solution.to_netcdf needs the optional extra"):
        sol.to_netcdf(tmp_path / "x.nc")
    assert not list(tmp_path.iterdir())
    sol.to_csv(tmp_path / "x.csv")  # CSV needs no extra
    assert load_solution(tmp_path / "x.csv").status == sol.status
    if importlib.util.find_spec("xarray") is not None:
        monkeypatch.delitem(sys.modules, "xarray")
        monkeypatch.setitem(sys.modules, "h5netcdf", None)
        with pytest.raises(ImportError, match=r"needs the optional extra.*h5netcdf"):
            sol.to_netcdf(tmp_path / "x.nc")


def test_core_package_works_without_the_extra(tmp_path):
    code = (
        "import sys\n"
        "for m in ('xarray', 'h5netcdf', 'h5py', 'dask', 'pandas'): sys.modules[m] = None\n"
        "import brake_mol as bm\n"
        "from brake_mol.solution.load import load_solution\n"
        "s = bm.simulate(bm.Scene.paper_example(1).replace(n_elements=5, t_end=0.02), 'paper')\n"
        f"s.to_csv({str(tmp_path / 'c.csv')!r})\n"
        f"b = load_solution({str(tmp_path / 'c.csv')!r})\n"
        "assert (b.omega == s.omega).all()\n"
        "try:\n    s.to_xarray()\nexcept ImportError as e:\n    print(e)\n"
    )
    out = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", code], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    line = out.stdout.strip()
    assert line.startswith(
        "Solution.to_xarray needs the optional extra: pip install 'brake-mol[dask]'"
    ) and line.endswith("xarray is not installed)")


def a_cf(attrs) -> bool:
    """The CF-1.8 global attributes a Solution or sweep file carries."""
    return attrs["Conventions"] == "CF-1.8" and "brake_mol" in attrs["history"]
