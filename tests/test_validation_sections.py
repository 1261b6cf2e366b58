"""Each validation section runs in its quick configuration and writes its figure and table;
the report stitches them; the verdicts it prints are computed, not copied."""

import math

import numpy as np
import pytest
from conftest import load_validation as load


@pytest.fixture(autouse=True)
def _every_saved_figure_explains_itself(monkeypatch):
    """Each figure a section saves has a title, labelled axes and colour bars, and tick labels
    that do not overlap at its size (brake_mol.figure_checks, issue 25): checked as it is
    saved, so every figure function of every section run here is covered."""
    from matplotlib.figure import Figure

    from brake_mol.figure_checks import figure_problems

    found, save = [], Figure.savefig

    def checked(self, fname, *a, **k):
        found.extend(f"{getattr(fname, 'name', fname)}: {p}" for p in figure_problems(self))
        return save(self, fname, *a, **k)

    monkeypatch.setattr(Figure, "savefig", checked)
    yield
    assert not found, found


def test_fig03_08_quick(tmp_path):
    res = load("fig03_08_examples").main(["--quick", "--outdir", str(tmp_path)])
    for f in (
        "fig03_05_example1.png",
        "fig06_08_example2.png",
        "fig03_08_examples.csv",
        "fig03_08_examples.md",
    ):
        assert (tmp_path / f).stat().st_size > 200
    verdicts = {r["claim"]: r["verdict"] for r in res["claims"][1]}
    assert verdicts["ω falls almost linearly"] == "reproduced"
    ida = [r for r in res["numbers"] if r["method"] == "ida"]
    assert all(r["energy_mismatch"] < 1e-4 for r in ida)
    plus = [r for r in res["numbers"] if r["method"] == "paper-sign+1" and r["example"] == 1][0]
    assert plus["energy_mismatch"] > 0.1  # the permanent-slip sign creates energy in Example 1


@pytest.mark.slow(seconds=24)
def test_fig09_10_quick(tmp_path):
    res = load("fig09_10_sweeps").main(["--quick", "--outdir", str(tmp_path), "--workers", "1"])
    for f in (
        "fig09_stop_time_vs_pstar.png",
        "fig10_stop_time_vs_omega0.png",
        "fig09_10_sweeps.md",
        "fig09_sweep.csv",
        "fig09_error_bars.csv",
    ):
        assert (tmp_path / f).stat().st_size > 100
    assert res["fig10_r2"] > 0.98
    for r in res["fig09"]["bars"]:
        assert r["tolerance"] < 1e-4 * r["T*_10"]


@pytest.mark.slow(seconds=9)
def test_stability_map_quick(tmp_path):
    res = load("stability_map").main(["--quick", "--outdir", str(tmp_path)])
    assert (tmp_path / "stability_map.png").stat().st_size > 1000
    assert res["agree"] == len(res["grid"])  # the modal prediction holds on every run
    assert any(r["observed"] == "blew up" for r in res["grid"])
    # explicit RK is step-limited by the stiffness: over 0.05 s it needs at least about
    # 0.05 / (3 / (d c² λ_max)) steps whatever its tolerance (rtol 1e-6 alone would take a few)
    import re

    row = res["rk"][0]
    out = row["outcome (0.05 s of Example 1, rtol 1e-6)"]
    steps = re.search(r"finished, (\d+) steps", out)
    assert steps, out
    assert int(steps.group(1)) >= 0.5 * 0.05 / row["RK45 stability step ≈ 3/(d c² λ_max)"], out


@pytest.mark.slow(seconds=12)
def test_sliding_stability_quick(tmp_path):
    """The CEA section on a tiny case: the verdicts with the runs' stick phases, the growth
    rate of a prescribed-speed run against the prediction (asserted inside to 5 %)."""
    res = load("sliding_stability").main(["--quick", "--outdir", str(tmp_path)])
    assert abs(res["threshold"] - 25.797) < 1e-3
    assert abs(res["growth"][0]["relative difference"]) < 0.05
    assert (tmp_path / "sliding_stability.png").stat().st_size > 20_000


def test_scene_needs_quick(tmp_path):
    res = load("scene_needs").main(["--quick", "--outdir", str(tmp_path)])
    rows = {(r["case"], r["variant"]): r for r in res["rows"]}
    # thermal expansion raises the pressure and shortens T* in Example 1
    assert rows[("Example 1", "no thermal expansion (α = 0 in p)")]["ΔT*/T*"] > 0.05


@pytest.mark.slow(seconds=29)
def test_wheel_field_quick(tmp_path):
    res = load("wheel_field").main(["--quick", "--outdir", str(tmp_path)])
    for f in (
        "wheel_field.md",
        "wheel_field.csv",
        "wheel_work_precision.png",
        "wheel_face.png",
        "wheel_track.png",
    ):
        assert (tmp_path / f).stat().st_size > 200
    # lumped and consistent mass bracket the peak, mixed lies inside the bracket
    m = [r for r in res["mesh"] if "peak_lumped" in r]
    assert all(r["peak_lumped"] < r["peak_mixed"] < r["peak_consistent"] for r in m)
    assert m[-1]["bracket_halfwidth"] < m[0]["bracket_halfwidth"]
    # the modal integrator's time error falls with the load samples (second order), BDF2 at
    # the same dt is far less accurate; the monolithic coupling ran
    modal = [r for r in res["wp"] if r["integrator"] == "modal"]
    assert abs(modal[0]["time_error"]) > 3 * abs(modal[-1]["time_error"])
    bdf2 = next(r for r in res["wp"] if r["integrator"] == "BDF2")
    assert abs(bdf2["time_error"]) > abs(modal[-1]["time_error"])
    assert any(r["coupling"] == "monolithic" and not r["failure"] for r in res["wp"])
    assert res["default"]["modes"] > 0 and math.isfinite(res["default"]["total_error"])


def test_report_stitches_sections(tmp_path, capsys):
    status = load("report").main(
        ["--quick", "--outdir", str(tmp_path), "--only", "scene_needs,bench_paper_step"]
    )
    assert all(s.startswith("ok") for s in status.values()), status
    text = (tmp_path / "REPORT.md").read_text()
    assert "What a scene needs" in text and "Paper scheme: cost per step" in text
    # the head names what made it; the terminal gets a line per section, not the Markdown
    assert "commit" in text.splitlines()[2] and "numba" in text.splitlines()[2]
    out = capsys.readouterr().out
    assert "2 of 2 sections ok" in out and "| " not in out, out[-2000:]
    assert (tmp_path / "logs" / "scene_needs.log").stat().st_size > 100
    # a section the report loads can send its functions to a process pool (pickled by
    # module and name): brake-mol validate once failed on identification's fits
    import pickle

    mod = load("report").load("identification")
    assert pickle.loads(pickle.dumps(mod._fit_task)) is mod._fit_task


@pytest.mark.slow(seconds=48)
def test_stop_time_trust_quick(tmp_path):
    res = load("stop_time_trust").main(["--quick", "--outdir", str(tmp_path), "--workers", "1"])
    for f in (
        "stop_time_trust.md",
        "fig09_exact.png",
        "fig10_exact.png",
        "fig09_jump_omega.png",
        "stop_time_trust_sweeps.csv",
        "stop_time_trust_coverage.csv",
    ):
        assert (tmp_path / f).stat().st_size > 100
    assert res["failures"] == 0
    assert res["coverage"] == 1.0
    assert res["cost_ratio"] < 6.0


@pytest.mark.slow(seconds=23)
def test_adversarial_quick_all_clear(tmp_path):
    """The adversarial set's quick subset (validation/adversarial.py): every bad input refused
    in one clear line, every valid extreme runs sanely."""
    from conftest import load_validation

    res = load_validation("adversarial").main(["--quick", "--outdir", str(tmp_path)])
    bad = [r for r in res["rows"] if not r["ok"]]
    assert not bad, bad[:3]
    assert (tmp_path / "adversarial.md").exists()


@pytest.mark.reference
@pytest.mark.slow(seconds=75)
def test_identification_quick(tmp_path):
    """validation/identification.py on its quick configuration (1 seed; one process: the
    suite runs on pytest-xdist's workers beside it): the synthetic fits
    recover the true values within the reported error (noise and mesh), the identifiability
    table names what no data here fix, and the report's files are written."""
    res = load("identification").main(
        ["--quick", "--outdir", str(tmp_path), "--workers", "1", "--seeds", "1"]
    )
    mod = load("identification")
    for row in res["recovery"]:  # within 3 (noise + mesh) standard errors, on every install
        assert mod.recovery_z(row) <= 3.0, row
        assert row["identifiable"] == "yes", row
    # the generated sentence judges the numbers it stands on: a miss is named as a miss
    assert mod.recovery_verdict(res["recovery"]).startswith("All ")
    bad = dict(res["recovery"][0], fitted=res["recovery"][0]["true"] * 1.5)
    verdict = mod.recovery_verdict([bad])
    assert "MISS" in verdict and "z = " in verdict
    for name in (
        "identification.md",
        "identification_fit.png",
        "identification_scan.png",
        "identification_coverage.csv",
    ):
        assert (tmp_path / name).stat().st_size > 500, name
    text = (tmp_path / "identification.md").read_text()
    assert "Coverage" in text and "Identifiability" in text


@pytest.mark.slow(seconds=25)
def test_regime_map_quick(tmp_path):
    """validation/regime_map.py on its quick grid (4 x 3) on a LocalCluster: every point
    computed, the Dask engine's numbers equal the local engine's, the files written and the
    NetCDF file loads back."""
    pytest.importorskip("distributed")
    import brake_mol as bm

    res = load("regime_map").main(["--quick", "--outdir", str(tmp_path), "--workers", "2"])
    assert res["fig9"]["same numbers"] == "yes" and res["fig9"]["failed"] == 0
    m = res["map"]
    assert m.stop_times.shape == (4, 3) and not m.failed.any()
    assert np.all(m.stick_phases >= 1)
    assert np.all(np.diff(m.stop_times, axis=1) > 0)  # T* grows with omega0 at every p*
    assert res["overhead"]["overhead per point ms"] < 100  # loose: the machine is shared
    back = bm.load_sweep(tmp_path / "regime_map.nc")
    np.testing.assert_array_equal(back.stop_times, m.stop_times)
    for name in ("regime_map.md", "regime_map.png", "regime_map.csv"):
        assert (tmp_path / name).stat().st_size > 500, name


@pytest.mark.slow(seconds=20)
def test_soak_quick(tmp_path):
    """validation/soak.py on a tiny case: memory flat over 60 calls, and a 40-point sweep on
    a 2-worker LocalCluster with 2 worker kills and a client restart stores every point once."""
    pytest.importorskip("distributed")
    # the first client stops after half the values (a Ctrl-C, SIGINT to this process, is not
    # delivered in a pytest-xdist worker: the test hung there; tests/test_interrupts.py and
    # validation/soak.md cover the Ctrl-C'd sweep)
    res = load("soak").main(
        ["--quick", "--outdir", str(tmp_path), "--calls", "60", "--points", "40", "--cut", "subset"]
    )
    assert len(res["rss"]) == 3 and res["growth"] < 0.10  # calls 20, 40, 60
    sw = res["sweep"]
    assert sw["lost"] == 0 and sw["duplicated"] == 0 and sw["failed points"] == 0
    assert sw["sample equal to the local engine"] and sw["rows in the file"] == 40
    assert [p["from the file"] for p in sw["parts"]] == [0, 20]
    assert (tmp_path / "soak.md").stat().st_size > 500


@pytest.mark.slow(seconds=14)
def test_design_quick(tmp_path):
    pytest.importorskip("pymoo")
    res = load("design").main(["--quick", "--outdir", str(tmp_path), "--workers", "1"])
    for f in ("design.md", "design_rigid.png", "design_example3.png", "design_front.png"):
        assert (tmp_path / f).stat().st_size > 200
    row = res["optimum"][0]
    assert row["feasible"] == "yes"
    assert float(row["off the closed form"].split()[0]) >= -0.01  # nothing beats bang-bang
    assert all(r["feasible"] == "yes" for r in res["example3"])
    fr = res["front"]
    assert fr["dominated"] == 0 and fr["reproduced"] == fr["points"] >= 3


def test_a_section_run_alone_writes_no_tracked_file():
    """``python validation/X.py`` without ``--outdir`` writes to validation/out/ (untracked),
    never over the committed report's files (issue 25: bench_paper_step.py rewrote its .md)."""
    import subprocess

    from conftest import VALIDATION

    common = load("_common")
    default = common.parser("doc").parse_args([]).outdir
    assert default == str(VALIDATION / "out")
    tracked = subprocess.run(
        ["git", "ls-files", "validation/out"], cwd=VALIDATION.parent, capture_output=True, text=True
    )
    assert tracked.returncode != 0 or tracked.stdout == ""  # nothing of out/ is committed
    ignored = subprocess.run(
        ["git", "check-ignore", "-q", "validation/out/x.md"], cwd=VALIDATION.parent
    )
    assert ignored.returncode in (0, 128)  # ignored (128: not a git checkout, nothing to ask)
