"""Issue 12, the Scene and TOML items: every bad input refused up front, in one line naming
the input, the value and what is valid (with the close match for a misspelt name)."""

import dataclasses
import inspect
import math
import pickle
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import brake_mol as bm
from brake_mol.scene.fields import FIELDS, FIELDS_BY_NAME


def refused(fn, *names):
    """The one-line SceneError of ``fn()``, checked to name each of ``names``."""
    with pytest.raises(bm.SceneError) as info:
        fn()
    msg = str(info.value)
    assert "\n" not in msg, msg
    for name in names:
        assert name in msg, (name, msg)
    return msg


# ---------------------------------------------------------------------- names
def test_constructor_refuses_an_unknown_name_with_the_close_match():
    msg = refused(lambda: bm.Scene(foo=1), "'foo'")
    assert msg.startswith("unknown scene field 'foo'; fields are: c2, d,")
    assert (
        refused(lambda: bm.Scene(omgea0=5))
        == "unknown scene field 'omgea0' — did you mean 'omega0'?"
    )


def test_replace_refuses_an_unknown_name_with_the_close_match():
    assert (
        refused(lambda: bm.Scene().replace(omgea0=5))
        == "unknown scene field 'omgea0' — did you mean 'omega0'?"
    )
    refused(lambda: bm.Scene().replace(n_element=50), "'n_element'", "'n_elements'")


def test_constructor_refuses_positional_arguments():
    refused(lambda: bm.Scene(100.0), "by name", "positional", "Scene(c2=100.0)")
    refused(lambda: bm.Scene("ida"), "positional", "c2='ida'")
    refused(lambda: bm.Scene(*([1.0] * 40)), "40 positional", "c2=1.0, d=1.0, ...")


def test_assigning_a_field_is_refused_in_one_line():
    scene = bm.Scene()
    with pytest.raises(bm.SceneError, match=r"^cannot assign to field 'c2'.*replace\(c2=") as info:
        scene.c2 = 5.0
    assert isinstance(info.value, dataclasses.FrozenInstanceError)
    with pytest.raises(bm.SceneError, match="cannot delete field 'c2'"):
        del scene.c2
    assert scene.c2 == 100.0


def test_scene_stays_a_frozen_keyword_dataclass():
    scene = bm.Scene(n_elements=50)
    assert dataclasses.is_dataclass(scene) and len(dataclasses.fields(scene)) == len(FIELDS)
    assert dataclasses.replace(scene, p_star=5.0) == bm.Scene(n_elements=50, p_star=5.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        scene.c2 = 1.0
    params = inspect.signature(bm.Scene).parameters
    assert list(params) == [f.name for f in FIELDS]
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in params.values())
    assert pickle.loads(pickle.dumps(scene)) == scene  # sweeps send scenes to workers
    refused(lambda: dataclasses.replace(scene, viscosity=1.0), "'viscosity'")


def test_functions_must_take_their_arguments():
    refused(lambda: bm.Scene(p_star=lambda t, s: 1.0), "p_star = ", "one argument")
    refused(lambda: bm.Scene(friction_law=lambda s: 0.3), "friction_law = ", "two arguments")
    refused(
        lambda: bm.Scene(friction_law=bm.PiecewiseLinear([0], [1])),
        "friction_law = ",
        "two arguments",
    )
    assert bm.Scene(p_star=lambda t: 5.0 + 0 * t).p_star_value(1.0) == 5.0
    assert bm.Scene(p_star=bm.PiecewiseLinear([0, 1], [0, 2])).p_star_value(0.5) == 1.0
    assert isinstance(bm.Scene(friction_law=lambda s, th, *rest: 0.3).friction_law, bm.FrictionLaw)


T = np.linspace(0.0, 1.0, 5)


@pytest.mark.parametrize(
    "fn,names",
    [
        (lambda t: 1 / 0, ["p_star(0.0) raised ZeroDivisionError"]),
        (lambda t: "abc", ["p_star(0.0) returned 'abc'", "number"]),
        (lambda t: "100", ["p_star(0.0) returned '100'", "number"]),
        (lambda t: None, ["p_star(0.0) returned None"]),
        (lambda t: 1 + 1j, ["p_star(0.0) returned (1+1j)"]),
        (lambda t: np.ones(3), ["p_star(0.0) returned array("]),
        (lambda t: [1.0, 2.0], ["p_star(0.0) returned [1.0, 2.0]"]),
        (lambda t: float("nan"), ["p_star(0.0) = nan", "finite and >= 0"]),
        (lambda t: 100.0 if t < 0.3 else -5.0, ["p_star(0.5) = -5.0", ">= 0"]),
    ],
)
def test_a_p_star_function_is_checked_where_it_is_evaluated(fn, names):
    refused(lambda: bm.Scene(p_star=fn).p_star_at(T), *names)


def test_p_star_functions_that_work():
    assert bm.Scene(p_star=lambda t: 100.0).p_star_at(T).tolist() == [100.0] * 5
    assert bm.Scene(p_star=lambda t: 50.0 + 0 * t).p_star_at(T).tolist() == [50.0] * 5
    step = bm.Scene(p_star=lambda t: 100.0 if t < 0.3 else 5.0).p_star_at(T)  # scalar-only
    assert step.tolist() == [100.0, 100.0, 5.0, 5.0, 5.0]


def test_choices_suggest_the_close_match():
    msg = refused(lambda: bm.Scene(friction="switchng"), "friction = 'switchng'")
    assert msg.endswith("— did you mean 'switching'?")
    refused(lambda: bm.Scene(wheel_model="FIELD"), "wheel_model = 'FIELD'", "'field'?")
    refused(lambda: bm.Scene().replace(C2=1.0), "'C2'", "did you mean 'c2'?")
    refused(lambda: bm.Scene(regularization="tahn"), "regularization", "'tanh'?")
    refused(lambda: bm.Scene().preset("stoptime"), "preset 'stoptime'", "'stop-time'?")


@pytest.mark.parametrize("n", [0, 5, True, "1", 1.0, None])
def test_paper_example_refuses_anything_but_1_to_4(n):
    refused(lambda: bm.Scene.paper_example(n), "paper example", "1, 2, 3 and 4")


# ---------------------------------------------------------------------- n_elements
@pytest.mark.filterwarnings("ignore:energy balance")  # the paper scheme chatters, as it does
def test_n_elements_lower_bound_is_the_smallest_mesh_every_method_runs():
    assert FIELDS_BY_NAME["n_elements"].lo == 2
    msg = refused(lambda: bm.Scene(n_elements=1), "n_elements = 1", "[2, 1000000]")
    assert "out of range" in msg
    scene = bm.Scene(n_elements=2, t_end=0.05)
    for method, friction in (
        ("ida", "regularised"),
        ("cvode", "regularised"),
        ("paper", "regularised"),
        ("ida", "switching"),
    ):
        sol = bm.simulate(scene.replace(friction=friction), method)
        assert sol.status == "t_end" and np.all(np.isfinite(sol.omega)), (method, friction)


@pytest.mark.parametrize(
    "value,what",
    [
        (2.5, "2.5"),
        (True, "True"),
        ("10", "'10'"),
        (np.bool_(True), "True"),
        (None, "None"),
        ([10], "[10]"),
        (math.inf, "inf"),
        (math.nan, "nan"),
        (10**400, "1000"),
    ],
)
def test_n_elements_refuses_what_is_not_an_integer(value, what):
    refused(lambda: bm.Scene(n_elements=value), f"n_elements = {what}", "integer in [2, ")


def test_n_elements_takes_whole_numbers():
    for value in (10, 10.0, np.int64(10), np.float64(10.0)):
        n = bm.Scene(n_elements=value).n_elements
        assert n == 10 and type(n) is int


# ---------------------------------------------------------------------- from_toml
@pytest.mark.parametrize(
    "source,names",
    [
        ("", ["''", "empty path", "from_toml_text"]),
        (None, ["None", "NoneType", "from_toml_text"]),
        ("[p_star]", ["'[p_star]'", "no such file", "table header", "from_toml_text"]),
        ("a=b.toml", ["'a=b.toml'", "no such file", "as TOML text", "from_toml_text"]),
        ("c2 = ", ["'c2 = '", "no such file", "malformed TOML", "from_toml_text"]),
        ("nope.toml", ["nope.toml", "cannot read scene file", "No such file"]),
        (b"x.toml", ["bytes", "str or Path"]),
        (3, ["from_toml(3)", "int"]),
    ],
)
def test_from_toml_refusals(source, names):
    refused(lambda: bm.Scene.from_toml(source), *names)


def test_from_toml_reads_an_existing_file_whatever_its_name(tmp_path, monkeypatch):
    for name in ("p=50.toml", "c2 = 7.0", "scene.txt"):
        f = tmp_path / name
        f.write_text("example = 3\np_star = 50.0\n")
        assert bm.Scene.from_toml(str(f)).p_star == 50.0 == bm.Scene.from_toml(f).p_star
    monkeypatch.chdir(tmp_path)
    assert bm.Scene.from_toml("c2 = 7.0").c2 == 100.0  # the file, not the text


def test_from_toml_still_reads_text_that_names_no_file():
    # older code passes text: a string naming no file, with a newline or '=', is TOML text
    assert bm.Scene.from_toml("p_star = 5.0\n").p_star == 5.0
    assert bm.Scene.from_toml("c2 = 50.0").c2 == 50.0
    scene = bm.Scene(n_elements=20, p_star=bm.PiecewiseLinear([0, 1], [0, 100]))
    assert bm.Scene.from_toml(scene.to_toml()) == scene
    refused(lambda: bm.Scene.from_toml("[p_star]\n"), "scene TOML: [p_star] table needs")


def test_toml_omega_prescribed_none_says_leave_it_out():
    refused(
        lambda: bm.Scene.from_toml_text('omega_prescribed = "none"\n'),
        "omega_prescribed = 'none'",
        "leave it out",
    )


def test_from_toml_text_parses_text_only():
    scene = bm.Scene(n_elements=37, p_star=bm.PiecewiseLinear([0, 1], [0, 100]))
    assert bm.Scene.from_toml_text(scene.to_toml()) == scene
    assert bm.Scene.from_toml_text("") == bm.Scene()  # empty text: every default
    refused(lambda: bm.Scene.from_toml_text(None), "from_toml_text(None)", "NoneType")
    refused(lambda: bm.Scene.from_toml_text(b"p_star = 5"), "bytes", "decode")


def test_a_binary_file_is_named_as_not_utf8(tmp_path):
    f = tmp_path / "scene.toml"
    f.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    refused(lambda: bm.Scene.from_toml(f), str(f), "not UTF-8 text", "0x89")


def test_a_directory_is_no_scene_file(tmp_path):
    refused(lambda: bm.Scene.from_toml(tmp_path), str(tmp_path), "directory")


@pytest.mark.parametrize(
    "text,names",
    [
        ('[p_star]\nt = ["a"]\np = [1.0]\n', ["p_star", "t[0] = 'a'", "numbers"]),
        ("[p_star]\nt = [0.0, 1.0]\np = [1.0, true]\n", ["p_star", "p[1] = True", "numbers"]),
        (
            '[omega_prescribed]\nt = [0.0, "1"]\nomega = [1.0, 2.0]\n',
            ["omega_prescribed", "t[1] = '1'"],
        ),
        ("[p_star]\nt = 0.0\np = 1.0\n", ["p_star", "t = 0.0", "list"]),
        ("p_star = [1.0, 2.0]\n", ["p_star = [1.0, 2.0]", "[p_star] table"]),
        ("example = 7\n", ["example = 7", "1, 2, 3 and 4"]),
        ("example = true\n", ["example = True", "1, 2, 3 and 4"]),
        ('example = "1"\n', ["example = '1'", "1, 2, 3 and 4"]),
        ("omgea0 = 5.0\n", ["unknown field 'omgea0'", "did you mean 'omega0'?"]),
        ("exmaple = 1\n", ["unknown field 'exmaple'", "did you mean 'example'?"]),
        ("friction_law = 1\n", ["friction_law", "Python only"]),
        ("n_elements = 1\n", ["n_elements = 1", "[2, 1000000]"]),
        ("n_elements = 2.5\n", ["n_elements = 2.5", "integer"]),
        ('n_elements = "10"\n', ["n_elements = '10'", "integer"]),
    ],
)
def test_toml_refusals_name_the_entry(text, names):
    msg = refused(lambda: bm.Scene.from_toml_text(text), "scene TOML: ", *names)
    assert msg.startswith("scene TOML: ")


def test_toml_refusals_from_a_file_name_the_file(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('[p_star]\nt = ["a"]\np = [1.0]\n')
    refused(lambda: bm.Scene.from_toml(f), f"{f}: p_star: t[0] = 'a'")


def test_from_dict_refuses_a_non_mapping():
    refused(lambda: bm.Scene.from_dict([("c2", 1.0)]), "mapping", "list")


# ---------------------------------------------------------------------- property
_LITERALS = [
    0,
    1,
    2,
    -1,
    0.0,
    -0.0,
    1.0,
    0.5,
    1e-3,
    5e-324,
    1e-300,
    1e300,
    -1e300,
    1e308,
    10**400,
    -(10**400),
    math.nan,
    math.inf,
    -math.inf,
    np.float64(3.0),
    np.int64(7),
    np.bool_(True),
    np.float32(0.25),
    "",
    "10",
    "none",
    "nan",
    "tanh",
    "sqrt",
    "none",
    "lumped",
    "field",
    "auto",
    "regularised",
    "switching",
    "x" * 200,
    "line\nbreak",
    None,
    [],
    [1.0],
    [0.0, 1.0],
    {"t": [0.0], "p": [1.0]},
    (1, 2),
    bm.PiecewiseLinear([0.0, 1.0], [1.0, 2.0]),
    bm.PrescribedSpeed([0.0], [3.0]),
]
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-10.0, max_value=10.0),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.integers(min_value=-5, max_value=2_000_000),
    st.booleans(),
    st.text(max_size=12),
    st.none(),
    st.lists(st.one_of(st.floats(), st.integers(), st.text(max_size=3), st.none()), max_size=4),
    st.sampled_from(_LITERALS),
)
NAMES = st.sampled_from([f.name for f in FIELDS])


def _check_outcome(changes: dict) -> None:
    try:
        scene = bm.Scene(**changes)
    except bm.SceneError as exc:
        msg = str(exc)
        assert "\n" not in msg, msg
        # the message names a given field: "<name> = …" (its own range, or the relation to
        # another field, "… must be below <name> = …")
        assert any(re.search(rf"(^|\s){re.escape(n)} = ", msg) for n in changes), (changes, msg)
        return
    for name, value in changes.items():
        spec = FIELDS_BY_NAME[name]
        got = getattr(scene, name)
        want = spec.check(value)  # the normalised value
        assert type(got) is type(want), (name, value, got)
        if spec.kind == "law":  # a FrictionLaw compares by identity: compare what it wraps
            assert got is None or got.mu is want.mu, (name, value, got)
            continue
        assert got == want, (name, value, got)
        assert spec.check(got) == got  # within its own range


@settings(max_examples=1500, deadline=None)
@given(name=NAMES, value=VALUES)
def test_any_value_of_any_field_builds_or_is_refused_in_one_line(name, value):
    _check_outcome({name: value})


@settings(max_examples=400, deadline=None)
@given(changes=st.dictionaries(NAMES, VALUES, max_size=4))
def test_any_fields_together_build_or_are_refused_in_one_line(changes):
    _check_outcome(changes)
