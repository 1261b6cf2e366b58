"""Results that hold on every supported install (issue 21): CI's oldest configuration is the
declared lower bounds, the committed report's headline rows hold within their stated errors
when rerun here, the report names what it was made with, and the reproducibility study's
verdicts can fail."""

import copy
import math
import re
from pathlib import Path

import pytest
from conftest import load_validation as load

ROOT = Path(__file__).resolve().parents[1]


def _lower_bounds() -> dict[str, str]:
    """name -> lower bound of every requirement of pyproject.toml (core, test, dask)."""
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = list(meta["dependencies"])
    for extra in ("test", "dask"):
        reqs += meta["optional-dependencies"][extra]
    out = {}
    for r in reqs:
        if ";" in r and "python_version < '3.11'" in r:
            continue  # tomli: only on 3.10
        m = re.match(r"^([A-Za-z0-9_.-]+)(\[[^\]]*\])?\s*>=\s*([0-9][^,; ]*)", r)
        assert m, f"pyproject.toml: {r!r} has no lower bound (>=)"
        out[m.group(1).lower()] = m.group(3)
    return out


def test_oldest_constraints_are_the_declared_lower_bounds():
    """.ci/oldest.txt pins exactly the lower bounds of pyproject.toml (a bound raised in one
    place and not the other would test an install nobody declared)."""
    pins = {}
    for line in (ROOT / ".ci" / "oldest.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, _, version = line.partition("==")
            pins[name.strip().lower()] = version.strip()
    bounds = _lower_bounds()
    assert set(pins) == set(bounds), set(pins) ^ set(bounds)
    for name, low in bounds.items():
        assert tuple(int(x) for x in pins[name].split(".")) == tuple(
            int(x) for x in (low + ".0" * (2 - low.count("."))).split(".")
        ), name


def test_ci_runs_the_four_configurations():
    text = (ROOT / ".ci" / "run").read_text()
    assert (
        'pip install -e ".[test,dask]" && versions && python -m pytest -q -n auto --dist worksteal'
        in text
    )
    assert "python -m ruff check . && python -m ruff format --check ." in text
    assert "-c .ci/oldest.txt" in text and "NUMBA_CPU_NAME=generic" in text
    assert "BRAKE_MOL_RTOL_FACTOR=0.7" in text
    readme = (ROOT / "README.md").read_text()
    assert 'pip install -e ".[test,dask]" && python -m pytest -q -n auto --dist worksteal' in readme


def test_the_rtol_perturbation_changes_the_steps_not_the_options(monkeypatch):
    """BRAKE_MOL_RTOL_FACTOR (the perturbed CI configuration) moves every adaptive run to
    another step sequence, within its tolerance error; a bad factor is refused in one line."""
    import brake_mol as bm

    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.5)
    a = bm.simulate(scene, "ida", rtol=1e-6)
    monkeypatch.setenv("BRAKE_MOL_RTOL_FACTOR", "0.7")
    b = bm.simulate(scene, "ida", rtol=1e-6)
    assert b.options["rtol"] == 1e-6 and b.stats["steps"] != a.stats["steps"]
    assert 0 < abs(b.omega[-1] - a.omega[-1]) < 1e-4 * a.omega[-1]
    monkeypatch.setenv("BRAKE_MOL_RTOL_FACTOR", "0")
    with pytest.raises(bm.SceneError, match="BRAKE_MOL_RTOL_FACTOR = '0': must be a number"):
        bm.simulate(scene, "cvode")


@pytest.mark.reference
@pytest.mark.slow(seconds=20)
def test_report_headline_rows_hold():
    """The committed headline rows (Examples 1–2 on 1000 elements, the stop-time table, the
    identification recovery) rerun here within 3 of their stated errors, and each committed
    number is the one REPORT.md prints."""
    head = load("headline")
    rows = head.check()
    assert len(rows) >= 14 + 2 + 4
    bad = [r for r in rows if r["holds"] != "yes"]
    assert not bad, bad
    for r in rows:  # each stated error was measured: finite, and 0 only for a structural 0
        assert 0 <= r["stated error"] < math.inf, r  # (Example 2 never slips backwards)
        assert r["stated error"] > 0 or r["committed"] == 0, r


def test_report_names_what_made_it():
    text = (ROOT / "validation" / "REPORT.md").read_text()
    head = "\n".join(text.splitlines()[:12])
    for word in ("commit", "numpy", "scipy", "numba", "llvmlite", "scikit-sundae", "configuration"):
        assert word in head, word
    # the committed headline numbers are the ones the report prints
    ex = load("headline")._read("fig03_08_examples.csv")
    ida1 = [r for r in ex if r["example"] == "1" and r["method"] == "ida"][0]
    assert f"{float(ida1['omega(3)']):.5g}" in text


def _fake(config, a=1.0, t=4.0, near=False, fitted=0.4, flagged=False):
    return {
        "configuration": {
            "config": config,
            "brake_mol": "0",
            "commit": "x",
            "python": "3",
            "numpy": "2",
            "scipy": "1",
            "numba": "0",
            "llvmlite": "0",
            "scikit-sundae": "1",
            "matplotlib": "3",
            "machine": "x",
            "numba_cpu": "host",
            "numba_host_cpu": "x",
            "date": "today",
        },
        "quick": True,
        "wall_s": 1.0,
        "A": {"ex1/ida/omega(3)": {"value": a, "error": 1e-3}},
        "B": {"fig9/p_star=300": {"T*": t, "error": 0.01, "tolerance": 1e-4, "near_jump": near}},
        "C": {
            "pin/level 1/seed 0/lambda1": {
                "fitted": fitted,
                "true": 0.4,
                "total_stderr": 1e-3,
                "z": abs(fitted - 0.4) / 1e-3,
                "recovered": abs(fitted - 0.4) <= 3e-3,
                "flagged": flagged,
            }
        },
    }


def test_reproducibility_verdicts_can_fail(tmp_path):
    """The study's comparison counts what its goal forbids: a value outside 3 errors, a T*
    that moved past its tolerance unflagged, a fit recovered in one configuration and missed
    silently in another."""
    rep = load("reproducibility")
    same = rep.compare([_fake("a"), _fake("b", a=1.0 + 2e-3, t=4.0 + 5e-5)])
    assert all(v == 0 for v in same["verdict"].values()), same["verdict"]
    bad = rep.compare([_fake("a"), _fake("b", a=1.01, t=4.005, fitted=0.5)])
    v = bad["verdict"]
    assert v["A outside"] == 1 and v["B moved unflagged"] == 1
    assert v["C recovered in one, missed unflagged in another"] == 1
    flagged = rep.compare([_fake("a"), _fake("b", t=4.005, near=True, fitted=0.5, flagged=True)])
    assert flagged["verdict"]["B moved unflagged"] == 0
    assert flagged["verdict"]["C recovered in one, missed unflagged in another"] == 0
    text = rep.report([_fake("a"), copy.deepcopy(_fake("b", a=1.01))], bad, tmp_path)
    assert "1 outside" in text and (tmp_path / "reproducibility.md").exists()
