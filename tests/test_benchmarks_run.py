"""The benchmark scripts in validation/ run on a tiny case and write their tables and figures."""

import math

import pytest
from conftest import load_validation as load


def test_bench_paper_step_quick(tmp_path):
    res = load("bench_paper_step").main(["--quick", "--outdir", str(tmp_path)])
    assert res["steps"] == 3000 and res["ratio_step_to_linalg"] > 0
    assert "per_step_us" in (tmp_path / "bench_paper_step.md").read_text()


def test_work_precision_quick(tmp_path):
    out = tmp_path / "work_precision"
    res = load("work_precision").main(["--quick", "--outdir", str(tmp_path)])
    for ext in (".csv", ".png", ".md"):
        assert out.with_suffix(ext).stat().st_size > 100
    ida = [r for r in res["rows"] if r["method"] == "ida"]
    # tighter tolerance, smaller error against the reference
    assert ida[-1]["rel_error"] < ida[0]["rel_error"] and ida[-1]["rel_error"] < 1e-6
    md = out.with_suffix(".md").read_text()
    assert "Omissions" in md
    # the paper scheme's hang on the 10-element mesh is listed, not dropped: at dt = 1e-3 it
    # never stops (under p* x (1 ± 1e-13) too); at 5e-4 whether it stops flips with a 1e-13
    # change of p* (its stated error), so only "a hang is listed" is asserted there
    paper = [r for r in res["rows"] if r["method"] == "paper"]
    assert not math.isfinite(next(r["value"] for r in paper if r["setting"] == 1e-3))
    listed = {f["setting"] for f in res["failures"] if f["method"] == "paper"}
    assert {r["setting"] for r in paper if not math.isfinite(r["value"])} <= listed
    assert 1e-3 in listed


def test_bench_ida_cost_quick(tmp_path):
    res = load("bench_ida_cost").main(["--quick", "--outdir", str(tmp_path)])
    assert "linalg_alone_s" in (tmp_path / "bench_ida_cost.md").read_text()
    for r in res["rows"]:
        assert r["steps"] > 0 and r["linalg_alone_s"] > 0 and r["ratio_to_linalg"] > 1.0


def test_bench_switching_quick(tmp_path):
    res = load("bench_switching").main(["--quick", "--outdir", str(tmp_path)])
    assert "T_switching" in (tmp_path / "bench_switching.md").read_text()
    assert res["rows"][0]["switches"] > 5
    d = [abs(r["T - T_switching"]) for r in res["eps"]]
    assert d[0] > d[1]


def test_sensitivities_quick(tmp_path):
    res = load("sensitivities").main(["--quick", "--outdir", str(tmp_path)])
    assert all(r["rel_error"] < 1e-6 for r in res["closed_forms"])
    assert all(r["within"] for r in res["agreement"])
    wp = {(r["method"], r["rtol"]): r["rel_error"] for r in res["work_precision"]}
    assert wp[("sensitivities", 1e-7)] < wp[("sensitivities", 1e-5)]
    assert (tmp_path / "sensitivities_work_precision.png").stat().st_size > 1000
    assert "within" in (tmp_path / "sensitivities.md").read_text()


@pytest.mark.reference
@pytest.mark.parametrize("rtol_scale", [1.0, 0.7], ids=["as stored", "rtol x 0.7"])
def test_outputs_match_the_stored_reference(rtol_scale):
    """Examples 1 and 3 (20 elements) with every method and the lumped wheel give the numbers
    stored in validation/output_regression_quick.json within 3 of each number's own stored
    error (its tolerance error against rtol/100 on the same mesh; the paper scheme's rounding
    sensitivity), also when every rtol is deliberately changed (x 0.7): a refactoring, a
    library version or a CPU may move a stick-slip number within its error, not beyond."""
    reg = load("output_regression")
    stored = reg.load_reference(quick=True)["cases"]
    now = reg.case_rows(quick=True, rtol_scale=rtol_scale, verbose=False)
    assert set(now) == set(stored)
    bad = {k: (v, stored[k]) for k, v in now.items() if not reg.within(v, stored[k])}
    assert not bad, bad


@pytest.mark.reference
def test_stored_reference_errors_are_real():
    """Every stored error is a measured number (not 0 for an adaptive value, nor a stand-in
    large enough to pass anything): at most 1 % of the value for the adaptive methods, and
    a 30 % change of p* in Example 1 moves the IDA outputs by hundreds of their errors."""
    reg = load("output_regression")
    ref = reg.load_reference(quick=True)
    assert ref["multiple"] == reg.REFERENCE_MULTIPLE >= 1.0
    for key, c in ref["cases"].items():
        if reg._adaptive(key) and math.isfinite(c["value"]):
            assert 0 < c["error"] < 1e-2 * abs(c["value"]), key
    moved = reg.case_rows(quick=True, pstar_scale=1.3, methods=["ida"], verbose=False)
    assert not any(reg.within(v, ref["cases"][k]) for k, v in moved.items() if k.startswith("ex1/"))
