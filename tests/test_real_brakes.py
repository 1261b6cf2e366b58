"""A real brake as an engineer meets it (issue 40): sound defaults, plausibility warnings, SI
in every printed line, physical inputs on the command line, every missing input at once,
honest small numbers, files a user can open."""

import math
import re
import warnings

import numpy as np
import pytest
from conftest import load_validation

import brake_mol as bm
from brake_mol.cli.main import main
from brake_mol.solvers import stop_time_run

BRAKES = load_validation("real_brakes").BRAKES


@pytest.mark.reference
@pytest.mark.parametrize("name", list(BRAKES))
def test_three_real_brakes_at_their_defaults(name, capsys):
    """T* within the band of the rigid estimate (the pin rig with its expansion, and no
    contact stiffness given, is not 46 % short any more), the tip temperature and
    deflection plausible or warned, the answer in SI."""
    inputs = BRAKES[name]
    scene = bm.Scene.from_physical(**inputs)
    with warnings.catch_warnings(record=True) as told:
        warnings.simplefilter("always")
        sol = stop_time_run(scene)
    T = sol.stop_time * scene.physical.scales().time
    rigid = (
        inputs["inertia"] * inputs["omega0"] / (inputs["arm"] * inputs["lambda1"] * inputs["force"])
    )
    assert 0.95 < T / rigid < 1.3, (T, rigid)
    said = [str(w.message) for w in told if w.category is bm.PlausibilityWarning]
    est = bm.scene_scales(scene)
    if est.static_tip_deflection > 0.1 * inputs["length"]:
        assert any("tip deflection" in w for w in said), said
    if inputs.get("temperature_limit", 1273.15) < 293.15 + est.tip_temperature_rise:
        assert any("tip temperature" in w for w in said), said
    # SI in every printed line of the stop-time answer
    import tempfile
    from pathlib import Path

    path = Path(tempfile.mkdtemp()) / "brake.toml"
    path.write_text(scene.to_toml())
    assert main(["stop-time", str(path), "--quiet"]) == 0
    out = capsys.readouterr().out
    head = out.splitlines()[0]
    assert re.match(r"T\* = [0-9.]+ ± [0-9.]+ s \(scaled ", head), head


def test_defaults_a_brake_engineer_signs():
    pin = BRAKES["steel pin-on-disc rig"]
    s = bm.Scene.from_physical(**pin)
    assert s.alpha == 0.0 and s.delta_w == 0.0  # a force-controlled actuator: no pressure
    stiff = bm.Scene.from_physical(**pin, contact_stiffness="axial")
    A, L = 1e-4, 0.1
    assert stiff.delta_w == pytest.approx(210e9 * A / L * L / stiff.physical.scales().force)
    assert s.gamma == pytest.approx(0.5)  # steel on steel: equal effusivities
    pad = bm.Scene.from_physical(**BRAKES["car pad on a cast-iron disc"])
    e_pad, e_iron = math.sqrt(1.0 * 2500 * 1000), math.sqrt(50.0 * 7200 * 500)
    assert pad.gamma == pytest.approx(e_pad / (e_pad + e_iron), rel=1e-12)
    assert 0.09 < pad.gamma < 0.12
    assert bm.Scene.from_physical(**pin, gamma=0.3).gamma == 0.3  # a given partition wins
    # the TOML round trip keeps the defaults as defaults
    back = bm.Scene.from_toml_text(stiff.to_toml())
    assert back.delta_w == pytest.approx(stiff.delta_w) and "axial" in stiff.to_toml()


def test_every_missing_input_in_one_error_and_no_unused_one_required(tmp_path):
    pin = dict(BRAKES["steel pin-on-disc rig"])
    for k in ("conductivity", "force"):
        pin.pop(k)
    path = tmp_path / "pin.toml"
    lines = ["[physical]"] + [f"{k} = {v!r}" for k, v in pin.items()]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(bm.SceneError) as err:
        bm.Scene.from_toml(path)
    text = str(err.value)
    assert "conductivity" in text and "force" in text and text.count("physical: missing") == 1
    # a free wheel with its inertia and no wheel temperature needs no wheel geometry
    ok = dict(BRAKES["steel pin-on-disc rig"], gamma=0.5)
    for k in ("wheel_density", "wheel_conductivity", "wheel_heat_capacity"):
        ok.pop(k)
    s = bm.Scene.from_physical(**ok)
    assert s.R > s.h and s.physical.values["wheel_radius"] == 0.0  # not given, not needed
    with pytest.raises(bm.SceneError, match="wheel_radius.*wheel_thickness"):
        s.replace(wheel_model="lumped")


def test_the_cli_takes_physical_inputs_with_units(tmp_path, capsys):
    pytest.importorskip("pint")
    path = tmp_path / "pin.toml"
    path.write_text(bm.Scene.from_physical(**BRAKES["steel pin-on-disc rig"]).to_toml())
    assert main(["stop-time", str(path), "--set", "viscosity=8e4", "--set", "loss_factor=0",
                 "--set", "omega0=1000 rpm", "--quiet"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    T = float(re.match(r"T\* = ([0-9.]+)", out).group(1))
    assert T == pytest.approx(0.02 * 1000 * 2 * math.pi / 60 / (0.03 * 0.35 * 200), rel=1e-3)
    assert main(["stop-time", str(path), "--set", "p_star=3"]) == 2
    assert "--set force=VALUE" in capsys.readouterr().err
    assert main(["scene", "new", "--physical", "--out", str(tmp_path / "new.toml")]) == 0
    capsys.readouterr()
    assert main(["stop-time", str(tmp_path / "new.toml"), "--quiet"]) == 0
    assert " s (scaled " in capsys.readouterr().out


def test_honest_small_numbers_and_files_a_user_can_open(tmp_path, capsys):
    """Wear never below 0 (wear off: printed as such); run and stop-time agree within their
    stated bars; a long run's default CSV holds at most ~5000 rows."""
    s = bm.Scene.from_physical(**BRAKES["steel pin-on-disc rig"])
    sol = bm.simulate(s)
    assert np.all(sol.wear >= 0) and "0 (wear off" in sol.summary()
    assert main(["run", "example3", "--set", "p_star=300", "--set", "n_elements=10",
                 "--set", "t_end=20", "--quiet"]) == 0  # fmt: skip
    line = [l for l in capsys.readouterr().out.splitlines() if l.startswith("stop time")][0]
    T_run, e_run = map(float, re.search(r"([0-9.]+) ± ([0-9.]+)", line).groups())
    est = bm.stopping_time_estimate(bm.Scene.paper_example(3).replace(p_star=300.0, n_elements=10))
    assert abs(T_run - est.value) <= e_run + est.error
    long = bm.simulate(bm.Scene.paper_example(1).replace(n_elements=10, t_end=3.0), rtol=1e-8)
    assert len(long.t) > 5000
    path = tmp_path / "long.csv"
    long.to_csv(path)
    rows = [l for l in path.read_text().splitlines() if l and not l.startswith(("#", "t,"))]
    assert len(rows) <= 5001 and float(rows[-1].split(",")[0]) == long.t[-1]
    assert path.stat().st_size < 3e6
    back = bm.load_solution(path)
    assert back.stats["rows_saved"] == len(long.t)
    long.to_csv(tmp_path / "all.csv", every=1)
    assert bm.load_solution(tmp_path / "all.csv").t.size == long.t.size
