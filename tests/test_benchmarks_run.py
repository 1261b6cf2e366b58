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
    # the paper scheme's hang on the 10-element mesh is listed, not dropped
    paper = [r for r in res["rows"] if r["method"] == "paper"]
    assert all(not math.isfinite(r["value"]) for r in paper)
    assert any(f["method"] == "paper" for f in res["failures"])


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


def test_outputs_match_the_stored_reference(tmp_path):
    """Examples 1 and 3 (20 elements) with every method and the lumped wheel give the
    numbers stored in validation/output_regression_quick.json (a refactoring must not move
    them; 1e-6 leaves room for rounding amplified by the adaptive step sequence)."""
    import json

    reg = load("output_regression")
    stored = json.loads((reg.HERE / "output_regression_quick.json").read_text())
    now = reg.case_rows(quick=True)
    assert set(now) == set(stored)
    for key, value in now.items():
        assert value == pytest.approx(stored[key], rel=1e-6), key
