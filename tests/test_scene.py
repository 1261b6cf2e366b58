"""Scene validation, presets, TOML round trip, CLI errors."""

import math
import subprocess
import sys

import pytest

import brake_mol as bm
from brake_mol.cli.main import main
from brake_mol.scene.fields import FIELDS


def test_paper_examples():
    e1, e2, e3, e4 = (bm.Scene.paper_example(n) for n in (1, 2, 3, 4))
    assert (e1.omega0, e1.p_star, e1.n_elements, e1.t_end) == (10.0, 100.0, 1000, 3.0)
    assert (e2.omega0, e2.p_star) == (100.0, 10.0)
    assert e3.n_elements == e4.n_elements == 10 and e3.t_end >= 600
    assert (e1.c2, e1.d, e1.k_beam, e1.alpha, e1.h, e1.J, e1.gamma, e1.delta_w) == (
        100.0,
        0.001,
        10.0,
        10.0,
        0.1,
        1.0,
        0.5,
        0.01,
    )
    with pytest.raises(bm.SceneError, match="examples 1, 2, 3 and 4"):
        bm.Scene.paper_example(5)


BAD = {
    name: [
        (-1.0 if lo_in or lo > -math.inf else math.nan) if lo > -math.inf else math.nan,
        math.nan,
        math.inf,
        "x",
    ]
    for name, lo, lo_in in ((f.name, f.lo, f.lo_inclusive) for f in FIELDS if f.kind == "real")
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_every_real_field_rejects_bad_values(name):
    for value in BAD[name]:
        with pytest.raises(bm.SceneError) as info:
            bm.Scene().replace(**{name: value})
        msg = str(info.value)
        assert name in msg and ("range" in msg or "number" in msg or "below" in msg), msg


@pytest.mark.parametrize(
    "name,value",
    [
        ("n_elements", 0),
        ("n_elements", 2.5),
        ("n_elements", "ten"),
        ("J", 0.0),
        ("gamma", 1.5),
        ("regularization", "atan"),
        ("wheel_model", "fem"),
        ("friction", "coulomb"),
        ("thermal_expansion", "yes"),
        ("p_star", math.nan),
        ("p_star", -1.0),
        ("p_star", "big"),
        ("stop_omega", 20.0),
        ("h", 0.2),
        ("d", -0.001),
    ],
)
def test_named_errors(name, value):
    with pytest.raises(bm.SceneError, match=name):
        bm.Scene().replace(**{name: value})


def test_unknown_field():
    with pytest.raises(bm.SceneError, match="unknown scene field 'viscosity'"):
        bm.Scene().replace(viscosity=1.0)


def test_pstar_function_checked_on_evaluation():
    scene = bm.Scene(p_star=lambda t: math.nan * t)
    with pytest.raises(bm.SceneError, match="p_star"):
        scene.p_star_at([0.0, 1.0])


def test_toml_round_trip_exact(tmp_path):
    scene = bm.Scene.paper_example(2).replace(
        eps=1.0 / 3.0, n_elements=37, wear_feedback=False, regularization="sqrt", d=1e-3 + 1e-17
    )
    path = tmp_path / "s.toml"
    path.write_text(scene.to_toml())
    assert bm.Scene.from_toml(path) == scene
    pts = scene.replace(p_star=bm.PiecewiseLinear([0, 1.5, 2], [10, 20.125, 0.1]))
    assert bm.Scene.from_toml_text(pts.to_toml()) == pts


def test_toml_example_key_and_errors(tmp_path):
    f = tmp_path / "a.toml"
    f.write_text("example = 3\np_star = 50.0\n")
    s = bm.Scene.from_toml(f)
    assert s.n_elements == 10 and s.p_star == 50.0
    f.write_text("p_star = [1, 2\n")
    with pytest.raises(bm.SceneError, match=r"a\.toml: malformed TOML"):
        bm.Scene.from_toml(f)
    f.write_text("J = -1.0\n")
    with pytest.raises(bm.SceneError, match=r"a\.toml: J = -1.0 is out of range"):
        bm.Scene.from_toml(f)
    f.write_text("viscosity = 1.0\n")
    with pytest.raises(bm.SceneError, match="unknown field"):
        bm.Scene.from_toml(f)
    with pytest.raises(bm.SceneError, match="cannot read"):
        bm.Scene.from_toml(tmp_path / "missing.toml")
    with pytest.raises(bm.SceneError, match="Python function"):
        bm.Scene(p_star=lambda t: 1.0).to_toml()


def test_unknown_method():
    with pytest.raises(bm.SceneError, match="method = 'rk4'"):
        bm.simulate(bm.Scene(), method="rk4")


def test_cli_errors_are_one_line(capsys, tmp_path):
    assert main(["run", "example1", "--set", "d=-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "d = -1" in err[0] and "range" in err[0]
    bad = tmp_path / "b.toml"
    bad.write_text("= 3")
    assert main(["stop-time", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "b.toml" in err[0] and "malformed" in err[0]


def test_cli_stop_time_and_run(tmp_path, capsys):
    assert (
        main(
            [
                "stop-time",
                "example3",
                "--method",
                "paper",
                "--set",
                "p_star=400",
                "--set",
                "t_end=100",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    text = out.split("=")[1].split("[")[0].split("(")[0]  # "V ± E" (E: a run at dt/2) or inf
    T, err = (float(x) for x in text.split("±")) if "±" in text else (float(text), 0.0)
    # the command runs the query it was asked (the paper scheme's T* itself is no number to
    # pin here: at dt = 1e-3 it moves from 55 to inf under p* x (1 ± 1e-13), its stick phases
    # chatter; validation/fig09_10_sweeps.md)
    scene = bm.Scene.paper_example(3).replace(p_star=400.0, t_end=100.0)
    want = bm.stopping_time(scene, method="paper", t_end=100.0)  # --set t_end caps the query
    assert T == want if math.isinf(want) else abs(T - want) <= max(err, 1e-9 * want)
    png, csv = tmp_path / "r.png", tmp_path / "r.csv"
    assert (
        main(
            [
                "run",
                "example1",
                "--method",
                "paper",
                "--set",
                "n_elements=10",
                "--set",
                "t_end=0.2",
                "--plot",
                str(png),
                "--csv",
                str(csv),
            ]
        )
        == 0
    )
    assert png.stat().st_size > 10_000 and csv.read_text().count("\n") > 10


def test_console_script_help():
    out = subprocess.run(
        [sys.executable, "-m", "brake_mol.cli", "--help"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "stop-time" in out and "example1" in out
