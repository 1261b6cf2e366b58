"""The house (issue 22): one driver, the registry, options checked once, one output schema,
failures as results, one execution layer — each with a test that asserts numbers."""

import ast
import math
import pathlib

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.solution.schema import COLUMNS, MEASURABLE, PANELS, SERIES, Col
from brake_mol.wheel import WheelMesh

PACKAGE = pathlib.Path(bm.__file__).parent


# ---------------------------------------------------------------------- the shape
def _imports(path: pathlib.Path, module: str, modules: set) -> set:
    tree = ast.parse(path.read_text())
    for n in ast.walk(tree):  # TYPE_CHECKING imports are not imports at run time
        if isinstance(n, ast.If) and getattr(n.test, "id", "") == "TYPE_CHECKING":
            n.body = []
    out = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.ImportFrom) and n.module and n.module.startswith("brake_mol"):
            for a in n.names:
                sub = f"{n.module}.{a.name}"
                out.add(sub if sub in modules else n.module)
        elif isinstance(n, ast.Import):
            out |= {a.name for a in n.names if a.name.startswith("brake_mol")}
        elif isinstance(n, ast.ImportFrom) and n.level:
            raise AssertionError(f"{module}: a relative import")
    return out & modules


def test_no_import_circle_and_no_module_over_450_lines():
    files = {}
    for p in PACKAGE.rglob("*.py"):
        rel = p.relative_to(PACKAGE.parent).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        files[name] = p
    long = {
        n: len(p.read_text().splitlines())
        for n, p in files.items()
        if len(p.read_text().splitlines()) > 450
    }
    assert not long, long
    graph = {n: _imports(p, n, set(files)) - {n} for n, p in files.items()}
    # Tarjan's strongly connected components: a component of two or more is a circle
    index, low, stack, on, circles, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    assert not circles, circles


def test_every_choice_comes_from_the_registry():
    from brake_mol.solvers.registry import COUPLINGS, FRICTIONS, METHODS, load, options_of

    for _name, info in METHODS.items():
        assert callable(load(info.run))
        for friction, system in info.systems:
            assert friction in FRICTIONS and isinstance(load(system), type)
        for c in info.couplings:
            assert c in COUPLINGS
    for f in FRICTIONS.values():
        assert callable(load(f.handler))
    for c in COUPLINGS.values():
        assert callable(load(c.system or c.after))
    assert "max_switches" in options_of("ida", "switching")
    assert "max_switches" not in options_of("ida", "regularised")
    assert "dt" in options_of("paper") and "rtol" not in options_of("paper")


# ---------------------------------------------------------------------- one driver
@pytest.fixture(scope="module")
def wheel_runs():
    """The exact inclusion with the wheel field in IDA's state (refused before issue 22)
    and with the staggered coupling: Example 1, 20 elements, 0.1 s (R = 0.25: the patch
    stays on the face)."""
    scene = bm.Scene.paper_example(1).replace(
        n_elements=20, R=0.25, t_end=0.1, wheel_model="field", friction="switching"
    )
    mesh = WheelMesh.for_scene(scene, per_radius=1.0)
    mono = bm.simulate(scene, rtol=1e-7, wheel_coupling="monolithic", wheel_mesh=mesh)
    stag = bm.simulate(scene, rtol=1e-7, wheel_mesh=mesh)
    return scene, mono, stag


@pytest.mark.reference
def test_monolithic_wheel_runs_with_the_exact_inclusion(wheel_runs):
    scene, mono, stag = wheel_runs
    assert mono.friction_modes is not None and stag.friction_modes is not None
    # the same stick-slip sequence, switch times to the tolerance
    assert [m[2] for m in mono.friction_modes] == [m[2] for m in stag.friction_modes]
    switch_m = np.array([m[1] for m in mono.friction_modes[:-1]])
    switch_s = np.array([m[1] for m in stag.friction_modes[:-1]])
    assert np.max(np.abs(switch_m - switch_s)) < 1e-5
    assert mono.omega[-1] == pytest.approx(stag.omega[-1], rel=1e-6)
    # no frictional heating in stick: the wheel takes none either, in both couplings
    stuck = mono.slip == 0.0
    assert np.all(mono.frictional_power[stuck] == 0.0)
    W, S = mono.wheel, stag.wheel
    keep = S.t >= 0.01  # past the √t start-up of the field (as test_wheel's couplings)
    for q in ("contact_temperature", "max_temperature", "heat"):
        gap = np.max(np.abs(np.interp(S.t[keep], W.t, getattr(W, q)) - getattr(S, q)[keep]))
        assert gap < 5e-4 * np.max(np.abs(getattr(W, q))), q
    # the heat that entered the wheel is (1 − γ) ∫ P_f dt of the mechanics, in both
    heat_in = (1 - scene.gamma) * mono.energy["friction_work"][-1]
    assert W.heat_in[-1] == pytest.approx(heat_in, rel=2e-3)
    assert S.heat_in[-1] == pytest.approx(
        (1 - scene.gamma) * stag.energy["friction_work"][-1], rel=2e-3
    )


@pytest.mark.reference
def test_the_exact_inclusion_takes_any_linear_solver():
    """One driver: the exact inclusion runs with IDA's band, sparse or GMRES solver (the
    last with the exact Newton inverse as preconditioner, stick phases included)."""
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.5, friction="switching")
    runs = {ls: bm.simulate(scene, rtol=1e-8, linsolver=ls) for ls in ("band", "sparse", "gmres")}
    ref = runs["band"]
    for ls, sol in runs.items():
        assert [m[2] for m in sol.friction_modes] == [m[2] for m in ref.friction_modes], ls
        assert sol.omega[-1] == pytest.approx(ref.omega[-1], rel=1e-7), ls
        assert sol.stats["linear_solver"].startswith(ls)


# ---------------------------------------------------------------------- options, once
def test_options_record_the_run_in_full_and_replay_it():
    scene = bm.Scene.paper_example(2).replace(n_elements=10, t_end=0.2)
    sol = bm.simulate(scene, "ida", rtol=1e-7, t_eval=np.linspace(0, 0.2, 11))
    assert (
        set(sol.options) >= {"rtol", "atol", "linsolver", "max_steps", "t_eval", "fields", "energy"}
        and sol.options["rtol"] == 1e-7
    )
    again = bm.simulate(sol.scene, sol.method, **sol.options)
    assert again.omega.tobytes() == sol.omega.tobytes()
    pap = bm.simulate(scene, "paper", dt=1e-3)
    assert pap.options["dt"] == 1e-3 and pap.options["slip_sign"] == "kept"
    assert bm.simulate(pap.scene, "paper", **pap.options).omega.tobytes() == pap.omega.tobytes()
    # the options travel with the files
    assert bm.load_solution(_csv(sol)).options == sol.options


def _csv(sol, tmp=pathlib.Path("/tmp")):
    import tempfile

    path = pathlib.Path(tempfile.mkdtemp()) / "s.csv"
    sol.to_csv(path)
    return path


def test_the_cli_flags_and_the_docstring_come_from_the_declarations():
    from brake_mol.cli.parser import build_parser
    from brake_mol.solvers.options import OPTIONS

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices
    flags = {s for a in sub["run"]._actions for s in a.option_strings}
    declared = {o.flag for o in OPTIONS.values() if o.flag and "run" in o.commands}
    assert declared <= flags
    for name, o in OPTIONS.items():
        assert f"``{name}``" in bm.simulate.__doc__
        assert o.meaning.split("(")[0].strip() in bm.simulate.__doc__


# ---------------------------------------------------------------------- one output schema
@pytest.mark.reference
def test_the_heat_flux_column_is_gamma_pf_in_every_method_and_every_output(tmp_path):
    """One schema row and one kernel line: the heat flux into the beam at the tip, γ P_f
    (2.19), in every method, CSV, NetCDF, plot_solution and as an identify series."""
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=0.3)
    runs = [bm.simulate(scene, m) for m in ("ida", "cvode", "paper")]
    runs.append(bm.simulate(scene.replace(friction="switching")))
    for sol in runs:
        np.testing.assert_allclose(
            sol.beam_heat_flux, scene.gamma * sol.frictional_power, rtol=1e-15, atol=0
        )
    sw = runs[-1]
    assert np.any(sw.beam_heat_flux == 0.0) and np.all(sw.beam_heat_flux[sw.slip == 0] == 0)
    ida = runs[0]
    text = ida.to_csv(tmp_path / "s.csv")
    assert "beam_heat_flux" in text.splitlines()[0]
    back = bm.load_solution(tmp_path / "s.csv")
    assert back.beam_heat_flux.tobytes() == ida.beam_heat_flux.tobytes()
    pytest.importorskip("xarray")
    ds = ida.to_xarray()
    assert ds["beam_heat_flux"].attrs["units"] == "1"  # scaled (a physical scene: W)
    assert "scaled power" in ds["beam_heat_flux"].attrs["long_name"]
    assert "beam_heat_flux" in PANELS and "beam_heat_flux" in MEASURABLE
    from brake_mol.plotting import plot_solution

    fig = plot_solution(ida, panels=("omega", "beam_heat_flux"))
    assert len(fig.axes) >= 2
    m = bm.Measurements.from_solution(ida, series="beam_heat_flux")
    assert "beam_heat_flux" in m.series


def test_the_schema_owns_the_positions():
    assert [c.name for c in COLUMNS][:2] == ["t", "omega"] and Col.OMEGA == 1
    assert len({c.name for c in COLUMNS}) == len(COLUMNS)
    assert SERIES[0] == "t" and "beam_heat_flux" in SERIES and "kinetic" not in SERIES


# ---------------------------------------------------------------------- failures as results
def test_a_failed_stop_time_query_says_the_speed_where_it_failed():
    """A stop-time query saves only t = 0 and its end: the failure's ω is SUNDIALS' last
    state, not the last saved row (it said ω0 = 10 at t = 0.025, where ω ≈ 9.9)."""
    import re

    scene = bm.Scene.paper_example(1).replace(n_elements=10, eps=1e-5, friction="regularised")
    with pytest.raises(bm.SolverError) as info:
        bm.stopping_time(scene, "cvode", max_steps=4000)
    m = re.search(r"failed at t = ([\d.e-]+) \(omega = ([\d.e-]+)", str(info.value))
    assert m, str(info.value)
    t, omega = float(m.group(1)), float(m.group(2))
    # J dω/dt = −h μ p* with μ ≤ λ1: ω has fallen, by at most h λ1 p* t / J (plus the slip)
    assert 0 < t and omega < scene.omega0
    assert omega > scene.omega0 - 1.5 * scene.h * scene.lambda1 * scene.p_star * t / scene.J


def test_a_failure_is_a_result_with_throw_false():
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=1.0)
    with pytest.raises(bm.SolverError) as info:
        bm.simulate(scene, max_steps=50)
    exc = info.value
    assert exc.code == -1 and exc.partial is not None and exc.partial.status == "failed"
    sol = bm.simulate(scene, max_steps=50, throw=False)
    assert sol.status == "failed" and not sol.success and sol.code == -1
    assert "max_steps = 50" in sol.message and "failed at t =" in sol.message
    assert 0 < sol.t[-1] < 1.0 and np.all(np.isfinite(sol.omega)) and sol.t.size > 10
    assert sol.stop_time is None and "not reached (run failed)" in sol.summary()
    ok = bm.simulate(scene.replace(t_end=0.05))
    assert ok.success and ok.code == 0 and ok.status == "t_end"
    # the paper scheme's blow-up too
    unstable = bm.simulate(scene, "paper", dt=0.02, allow_unstable=True, throw=False)
    assert unstable.status == "failed" and unstable.code == -101
    with pytest.raises(bm.SceneError):
        bm.simulate(scene, throw="no")


def test_sweeps_store_a_code_per_point(tmp_path):
    scene = bm.Scene.paper_example(3).replace(n_elements=10, t_end=20.0)
    res = bm.sweep(scene, "p_star", [100.0, 200.0], max_steps=30, progress=False)
    assert np.all(res.codes == -1) and all("max_steps" in e for e in res.failures)
    ok = bm.sweep(scene, "p_star", [100.0], progress=False)
    assert ok.codes[0] in (0, 1)


# ---------------------------------------------------------------------- one execution layer
def test_the_estimate_runs_its_companions_in_parallel_to_the_same_numbers():
    scene = bm.Scene.paper_example(1).replace(n_elements=10, t_end=20.0)
    one = bm.stopping_time_estimate(scene, rtol=1e-7)
    two = bm.stopping_time_estimate(scene, rtol=1e-7, workers=2)
    assert one.value == two.value and one.error == two.error
    assert [r["stop_time"] for r in one.runs] == [r["stop_time"] for r in two.runs]
    assert math.isfinite(one.value)
    with pytest.raises(bm.SceneError, match="workers = 0"):
        bm.stopping_time_estimate(scene, workers=0)


def test_every_public_name_has_its_api_page():
    """docs/reference/api.md lists every name of ``brake_mol.__all__`` (issue 25: the API
    reference covers every public name)."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "reference" / "api.md").read_text()
    listed = {line.strip() for line in text.splitlines() if line.startswith("   ")}
    missing = [n for n in bm.__all__ if n not in listed and not n.startswith("__")]
    assert not missing, missing
