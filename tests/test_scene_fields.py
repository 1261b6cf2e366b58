"""The one declaration of the Scene fields, what is generated from it, and omega_prescribed."""

import dataclasses
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import brake_mol as bm
from brake_mol.cli.inputs import load_scene
from brake_mol.cli.parser import EPILOG
from brake_mol.scene.field_docs import docstring_attributes, markdown_table
from brake_mol.scene.fields import FIELDS, FIELDS_BY_NAME, field_names

README = Path(__file__).resolve().parents[1] / "README.md"


# ---------------------------------------------------------------------- declaration ↔ Scene
def test_declaration_and_dataclass_agree():
    dc = dataclasses.fields(bm.Scene)
    assert [f.name for f in FIELDS] == [f.name for f in dc]
    for spec, f in zip(FIELDS, dc):
        assert f.default is not dataclasses.MISSING, f.name
        assert type(spec.default) is type(f.default) and spec.default == f.default, f.name
    scene = bm.Scene()
    for spec in FIELDS:
        assert getattr(scene, spec.name) == spec.default, spec.name
    assert len(FIELDS_BY_NAME) == len(FIELDS)


def test_kinds_cover_the_fields():
    kinds = {f.name: f.kind for f in FIELDS}
    assert sum(k == "real" for k in kinds.values()) == 25
    assert (
        kinds["n_elements"],
        kinds["p_star"],
        kinds["omega_prescribed"],
        kinds["friction_law"],
    ) == ("int", "force", "speed", "law")
    assert {n for n, k in kinds.items() if k == "choice"} == {
        "regularization",
        "wheel_model",
        "friction",
        "beam_model",
    }
    assert {n for n, k in kinds.items() if k == "bool"} == {"thermal_expansion", "wear_feedback"}
    assert FIELDS_BY_NAME["gamma"].range_text() == "[0, 1]"
    assert FIELDS_BY_NAME["d"].range_text() == ">= 0"
    assert FIELDS_BY_NAME["J"].range_text() == "> 0"
    assert FIELDS_BY_NAME["theta_amb"].range_text() == "any finite number"


@pytest.mark.parametrize("spec", [f for f in FIELDS if f.kind == "real"], ids=lambda f: f.name)
def test_real_field_errors_state_the_declared_range(spec):
    bad = spec.lo - 1.0 if spec.lo > -math.inf else math.nan
    with pytest.raises(bm.SceneError) as info:
        bm.Scene().replace(**{spec.name: bad})
    msg = str(info.value)
    assert msg.startswith(f"{spec.name} = {bad!r}") and f"valid range {spec.range_text()}" in msg


def test_relations_between_fields():
    with pytest.raises(
        bm.SceneError,
        match=r"^h = 0\.2: must be below R = 0\.15, valid range "
        r"\(0, R = 0\.15\)$",
    ):
        bm.Scene(h=0.2)
    with pytest.raises(bm.SceneError, match=r"^patch_radius = 0\.15: .*valid range \(0, R"):
        bm.Scene(patch_radius=0.15)
    with pytest.raises(bm.SceneError, match=r"^stop_omega = 20\.0: must be below omega0 = 10\.0"):
        bm.Scene(stop_omega=20.0)


# ---------------------------------------------------------------------- generated texts
def test_the_docs_table_is_the_generated_one(tmp_path):
    """The docs' scene-field page includes the table the docs build writes from the field
    declarations (docs/_ext/brake_mol_docs.py), so the page cannot drift."""
    root = README.parent
    page = (root / "docs" / "reference" / "scene-fields.md").read_text()
    assert "```{include} _generated/scene_fields.md" in page
    sys.path.insert(0, str(root / "docs" / "_ext"))
    try:
        import brake_mol_docs
    finally:
        sys.path.pop(0)
    (tmp_path / "docs").mkdir()
    (tmp_path / "validation").symlink_to(root / "validation")
    written = brake_mol_docs.write_generated(tmp_path / "docs")
    table = tmp_path / "docs" / "reference" / "_generated" / "scene_fields.md"
    assert table in written and table.read_text() == markdown_table() + "\n"
    pages = [p.name for p in written]
    assert "stop_time_trust.md" in pages and "identification.md" in pages
    # the report's pages carry their figures
    assert (tmp_path / "docs" / "validation" / "_generated" / "fig09_exact.png").exists()


def test_markdown_table_has_a_row_per_field():
    rows = markdown_table().splitlines()
    assert len(rows) == 2 + len(FIELDS)
    for spec, row in zip(FIELDS, rows[2:]):
        assert row.startswith(f"| `{spec.name}` | ") and row.count(" | ") == 5, row
    assert "| `k_wear` | k_we | (2.23) |" in rows[2 + [f.name for f in FIELDS].index("k_wear")]
    assert r"EI/(ρ\|A_b\|)" in rows[2]  # pipes in a cell are escaped


def test_docstring_attributes_are_generated():
    doc = bm.Scene.__doc__
    assert docstring_attributes() in doc
    section = doc.split("Attributes\n    ----------\n", 1)[1]
    heads = re.findall(r"^    (\w+) : ", section, flags=re.M)
    assert heads == [f.name for f in FIELDS]
    assert "omega_prescribed : None, float or PrescribedSpeed" in section


def test_cli_help_lists_the_fields():
    listed = EPILOG.split("Scene fields (see docs/reference/scene-fields):", 1)[1].split()
    assert listed == field_names() and "omega_prescribed" in listed
    assert "friction_law" not in listed  # Python only


# ---------------------------------------------------------------------- omega_prescribed
def test_free_wheel_by_default():
    scene = bm.Scene()
    assert scene.omega_prescribed is None and scene.is_prescribed is False
    assert scene.drive_points() is None
    with pytest.raises(bm.SceneError, match="free wheel"):
        scene.omega_prescribed_at([0.0, 1.0])
    names = [f.name for f in dataclasses.fields(bm.Scene)]
    assert names[names.index("omega0") + 1] == "omega_prescribed"


def test_constant_prescribed_speed():
    scene = bm.Scene(omega_prescribed=5)
    assert scene.omega_prescribed == 5.0 and type(scene.omega_prescribed) is float
    assert scene.is_prescribed and scene != bm.Scene()
    t, w = scene.drive_points()
    assert t.dtype == w.dtype == np.float64
    assert t.tolist() == [0.0] and w.tolist() == [5.0]
    np.testing.assert_array_equal(scene.omega_prescribed_at(np.array([[0.0, 7.0]])), [[5.0, 5.0]])


def test_points_prescribed_speed():
    pts = bm.PrescribedSpeed([0.0, 1.0, 2.0], [4.0, 2.0, 0.0])
    scene = bm.Scene(omega_prescribed=pts)
    assert scene.omega_prescribed == pts and hash(scene) == hash(bm.Scene(omega_prescribed=pts))
    np.testing.assert_allclose(
        scene.omega_prescribed_at([-1.0, 0.5, 1.5, 9.0]), [4.0, 3.0, 1.0, 0.0]
    )
    t, w = scene.drive_points()
    assert t.flags.writeable and w.flags.writeable  # copies: the scene's points stay read-only
    t[0] = 99.0
    assert scene.omega_prescribed.t[0] == 0.0
    np.testing.assert_array_equal(np.interp([0.5], *scene.drive_points()), [3.0])
    assert pts.omega.tolist() == [4.0, 2.0, 0.0]
    # the p_star class serves too, and is turned into the field's own points
    same = bm.Scene(omega_prescribed=bm.PiecewiseLinear([0.0, 1.0, 2.0], [4.0, 2.0, 0.0]))
    assert type(same.omega_prescribed) is bm.PrescribedSpeed and same == scene


def test_prescribed_speed_leaves_omega0_and_stop_omega_alone():
    scene = bm.Scene(omega_prescribed=2.0, stop_omega=20.0)  # no stop_omega < omega0 rule
    assert scene.stop_omega == 20.0 and scene.omega0 == 10.0
    with pytest.raises(bm.SceneError, match="stop_omega"):
        scene.replace(omega_prescribed=None)


@pytest.mark.parametrize(
    "value", [math.nan, -1.0, -1, math.inf, "fast", True, [1.0, 2.0], {"t": [0.0], "omega": [1.0]}]
)
def test_omega_prescribed_bad_values(value):
    with pytest.raises(bm.SceneError) as info:
        bm.Scene(omega_prescribed=value)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"omega_prescribed = {value!r}") and "valid range" in msg, msg
    assert ">= 0" in msg


@pytest.mark.parametrize(
    "t,omega,what",
    [
        ([0.0, 2.0, 1.0], [1.0, 1.0, 1.0], r"t = \[0\.0, 2\.0, 1\.0\] must be strictly increasing"),
        ([0.0, 1.0], [1.0, 1.0, 1.0], "equal-length"),
        ([0.0, 1.0], [1.0, -2.0], r"omega = -2\.0 at t = 1\.0 is out of range: valid range >= 0"),
        ([0.0, math.nan], [1.0, 1.0], "finite"),
        ([0.0, 1.0], ["a", "b"], "must be numbers"),
        ([], [], "equal-length"),
    ],
)
def test_prescribed_points_errors_name_the_field(t, omega, what):
    with pytest.raises(bm.SceneError, match="^omega_prescribed: .*" + what):
        bm.PrescribedSpeed(t, omega)
    with pytest.raises(bm.SceneError, match="^p_star: "):
        bm.PiecewiseLinear(t, omega)


def test_piecewise_linear_stays_compatible():
    p = bm.PiecewiseLinear([0, 1], [0, 100])
    assert p.p.tolist() == [0.0, 100.0] and p(0.25) == 25.0
    assert repr(p) == "PiecewiseLinear(t=[0.0, 1.0], p=[0.0, 100.0])"
    assert p != bm.PrescribedSpeed([0, 1], [0, 100])
    assert type(bm.Scene(p_star=bm.PrescribedSpeed([0, 1], [0, 100])).p_star) is bm.PiecewiseLinear
    src = np.array([0.0, 1.0])
    bm.PiecewiseLinear(src, [1.0, 2.0])
    assert src.flags.writeable  # the caller's array is copied, not frozen


def test_toml_round_trip_of_omega_prescribed(tmp_path):
    free = bm.Scene(n_elements=20)
    assert "omega_prescribed" not in free.to_toml()
    assert bm.Scene.from_toml_text(free.to_toml()).omega_prescribed is None
    number = free.replace(omega_prescribed=2.5)
    text = number.to_toml()
    assert "\nomega_prescribed = 2.5\n" in text
    assert text.index("omega0 =") < text.index("omega_prescribed =") < text.index("xi0 =")
    assert bm.Scene.from_toml_text(text) == number
    table = number.replace(
        omega_prescribed=bm.PrescribedSpeed([0, 0.5, 3], [10, 1.0 / 3.0, 0]),
        p_star=bm.PiecewiseLinear([0, 1], [0, 100]),
    )
    text = table.to_toml()
    assert "[omega_prescribed]\nt = [0.0, 0.5, 3.0]\nomega = [10.0, " in text and "[p_star]" in text
    path = tmp_path / "drive.toml"
    path.write_text(text)
    back = bm.Scene.from_toml(path)
    assert back == table and type(back.omega_prescribed) is bm.PrescribedSpeed
    assert back.omega_prescribed.omega[1] == 1.0 / 3.0


def test_toml_omega_prescribed_errors():
    with pytest.raises(
        bm.SceneError,
        match=r"scene TOML: \[omega_prescribed\] table needs "
        "exactly the arrays t and omega, got p, t",
    ):
        bm.Scene.from_toml_text("[omega_prescribed]\nt = [0.0, 1.0]\np = [1.0, 2.0]\n")
    with pytest.raises(
        bm.SceneError,
        match=r"scene TOML: omega_prescribed: wheel speed omega = "
        r"-2\.0 at t = 1\.0 is out of range",
    ):
        bm.Scene.from_toml_text("[omega_prescribed]\nt = [0.0, 1.0]\nomega = [1.0, -2.0]\n")
    with pytest.raises(bm.SceneError, match="scene TOML: omega_prescribed = 'fast'"):
        bm.Scene.from_toml_text('omega_prescribed = "fast"\n')
    with pytest.raises(
        bm.SceneError, match=r"scene TOML: omega_prescribed = -1\.0 is out of range"
    ):
        bm.Scene.from_toml_text("omega_prescribed = -1.0\n")


def test_cli_set_omega_prescribed():
    assert load_scene("example1", ["omega_prescribed=5"]).omega_prescribed == 5.0
    scene = load_scene("example1", ["omega_prescribed=5", "omega_prescribed=none"])
    assert scene.omega_prescribed is None
    assert load_scene("example1", ["wheel_model=none"]).wheel_model == "none"


def test_friction_law_still_accepts_a_callable():
    scene = bm.Scene(friction_law=lambda s, th: 0.3)
    assert isinstance(scene.friction_law, bm.FrictionLaw) and scene == bm.Scene()
    with pytest.raises(bm.SceneError, match="friction_law = 3"):
        bm.Scene(friction_law=3)
    with pytest.raises(bm.SceneError, match="Python code"):
        scene.to_toml()
