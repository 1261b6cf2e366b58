"""Issue 12, the command-line items: every bad input refused before any work, in one line
naming it; --version; each command's own examples; the defaults the help states are the
ones passed; the README's commands write distinct files."""

import importlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import brake_mol as bm
from brake_mol.cli.inputs import DEFAULTS, check_writable, load_scene, parse_set
from brake_mol.cli.main import main
from brake_mol.cli.parser import EPILOG, EXAMPLES, _num, build_parser
from brake_mol.errors import BrakeMolError

README = Path(__file__).resolve().parents[1] / "README.md"


class Ran(Exception):
    """Raised by the stand-ins of the runners: the command got as far as the run."""


@pytest.fixture
def runners(monkeypatch):
    """The runners replaced by stand-ins that record their call and raise :class:`Ran`."""
    solvers, sweep, estimate = (
        importlib.import_module(f"brake_mol.{m}") for m in ("solvers", "sweeps.run", "estimate")
    )
    calls = []

    def stand_in(name):
        def fn(*args, **kwargs):
            calls.append((name, args, kwargs))
            raise Ran(name)

        return fn

    monkeypatch.setattr(solvers, "simulate", stand_in("simulate"))
    monkeypatch.setattr(solvers, "stop_time_run", stand_in("stop_time_run"))
    monkeypatch.setattr(sweep, "sweep", stand_in("sweep"))
    monkeypatch.setattr(estimate, "stopping_time_estimate", stand_in("stopping_time_estimate"))
    return calls


def refused(argv, capsys, *names):
    """Run ``main(argv)``: exit status 2, one stderr line naming each of ``names``."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("brake-mol: error: "), err
    for name in names:
        assert name in err[0], (name, err[0])
    return err[0]


# ---------------------------------------------------------------------- method options
@pytest.mark.parametrize(
    "command",
    [["run", "example1"], ["stop-time", "example1"], ["sweep", "example3", "p_star", "50,60"]],
)
@pytest.mark.parametrize("flag,value", [("--rtol", "1e-8"), ("--atol", "1e-9")])
def test_tolerances_refused_with_the_fixed_step_scheme(command, flag, value, capsys, runners):
    refused(command + ["--method", "paper", flag, value], capsys, flag, "--method paper", "--dt")
    assert not runners


@pytest.mark.parametrize("method", ["ida", "cvode"])
@pytest.mark.parametrize("flag,value", [("--dt", "1e-3"), ("--slip-sign", "paper")])
def test_step_options_refused_with_the_adaptive_methods(method, flag, value, capsys, runners):
    for command in (
        ["run", "example1"],
        ["stop-time", "example1"],
        ["sweep", "example3", "p_star", "50,60"],
    ):
        refused(
            command + ["--method", method, flag, value],
            capsys,
            flag,
            f"--method {method}",
            "--rtol",
        )
    assert not runners


def test_error_bars_refused_with_the_fixed_step_scheme(capsys, runners):
    refused(
        ["stop-time", "example1", "--method", "paper", "--error-bar"],
        capsys,
        "--error-bar",
        "paper",
    )
    refused(
        ["sweep", "example3", "p_star", "50,60", "--method", "paper", "--error-bars"],
        capsys,
        "--error-bars",
        "paper",
    )
    assert not runners


@pytest.mark.parametrize(
    "flag,value",
    [
        ("--wheel-coupling", "monolithic"),
        ("--wheel-resolution", "2"),
        ("--wheel-integrator", "bdf2"),
        ("--wheel-dt", "0.1"),
        ("--wheel-times", "0.1,0.2"),
    ],
)
@pytest.mark.parametrize("model", ["none", "lumped"])
def test_wheel_options_refused_without_the_wheel_field(flag, value, model, capsys, runners):
    refused(
        ["run", "example1", "--set", f"wheel_model={model}", flag, value],
        capsys,
        flag,
        f"wheel_model = '{model}'",
        "wheel_model=field",
    )
    assert not runners


def test_bad_wheel_option_values_refused(capsys, runners):
    field = ["run", "example1", "--set", "wheel_model=field", "--set", "R=0.25"]
    refused(field + ["--wheel-resolution", "-1"], capsys, "--wheel-resolution", "-1")
    refused(field + ["--wheel-dt", "nan"], capsys, "--wheel-dt", "nan")
    refused(field + ["--wheel-times", "0.1,x"], capsys, "--wheel-times", "0.1,x")
    assert not runners


# ---------------------------------------------------------------------- output paths
def test_plot_directory_refused_and_nothing_written(tmp_path, capsys, runners):
    out = tmp_path / "results"
    out.mkdir()
    refused(
        ["run", "example1", "--plot", str(out)],
        capsys,
        f"--plot {out}",
        "directory",
        os.path.join(str(out), "run.png"),
    )
    refused(
        ["sweep", "example3", "p_star", "50,60", "--plot", str(out)],
        capsys,
        f"--plot {out}",
        "directory",
    )
    assert list(tmp_path.iterdir()) == [out] and not list(out.iterdir())
    assert not runners


def test_plot_name_needs_a_figure_suffix(tmp_path, capsys, runners):
    refused(
        ["run", "example1", "--plot", str(tmp_path / "fig")],
        capsys,
        "fig",
        "no file type",
        "fig.png",
    )
    refused(
        ["run", "example1", "--plot", str(tmp_path / "fig.pgn")],
        capsys,
        "fig.pgn",
        ".pgn",
        "did you mean 'png'?",
    )
    assert not list(tmp_path.iterdir()) and not runners


@pytest.mark.parametrize("flag", ["--csv", "--plot"])
def test_unwritable_outputs_refused_before_the_run(flag, tmp_path, capsys, runners):
    refused(
        ["run", "example1", flag, "/proc/brake_mol_x.png"],
        capsys,
        f"{flag} /proc/brake_mol_x.png",
        "cannot write",
    )
    missing = tmp_path / "missing" / "x.png"
    refused(["run", "example1", flag, str(missing)], capsys, f"{flag} {missing}", "does not exist")
    refused(["sweep", "example3", "p_star", "50,60", flag, str(missing)], capsys, str(missing))
    afile = tmp_path / "afile"
    afile.write_text("x")
    refused(["run", "example1", flag, str(afile / "x.png")], capsys, "is not a directory")
    assert not runners and sorted(tmp_path.iterdir()) == [afile]


def test_csv_directory_and_empty_name_refused(tmp_path, capsys, runners):
    refused(["run", "example1", "--csv", str(tmp_path)], capsys, f"--csv {tmp_path}", "directory")
    refused(["run", "example1", "--csv", ""], capsys, "--csv ''", "empty")
    assert not runners


def test_the_same_file_twice_refused(tmp_path, capsys, runners):
    same = str(tmp_path / "a.png")
    refused(
        ["run", "example1", "--csv", same, "--plot", same],
        capsys,
        "--csv",
        "--plot",
        "the same file",
    )
    wheel = str(tmp_path / "w_face.png")  # the face figure of --plot w.png
    refused(
        [
            "run",
            "example1",
            "--set",
            "wheel_model=field",
            "--set",
            "R=0.25",
            "--csv",
            wheel,
            "--plot",
            str(tmp_path / "w.png"),
        ],
        capsys,
        "w_face.png",
    )
    assert not list(tmp_path.iterdir()) and not runners


def test_outputs_checked_leave_nothing_behind_and_existing_files_alone(tmp_path):
    new = tmp_path / "new.csv"
    check_writable("--csv", str(new))
    assert not new.exists()
    old = tmp_path / "sweep.csv"
    old.write_text("p_star,stop_time\n")
    stamp = old.stat().st_mtime_ns
    check_writable("--csv", str(old))
    assert old.read_text() == "p_star,stop_time\n" and old.stat().st_mtime_ns == stamp


@pytest.mark.filterwarnings("ignore:energy balance")  # the paper scheme chatters, as it does
def test_a_run_reports_the_paths_it_wrote(tmp_path, capsys):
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
                "t_end=0.05",
                "--plot",
                str(png),
                "--csv",
                str(csv),
                "--quiet",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert f"wrote {csv}" in out and f"wrote {png}" in out
    assert png.stat().st_size > 1000 and csv.stat().st_size > 100


# ---------------------------------------------------------------------- --set, scene, sweep
@pytest.mark.parametrize(
    "item,names",
    [
        ("n_elements", ["--set 'n_elements'", "NAME=VALUE", "n_elements=1000"]),
        ("=3", ["--set '=3'", "no field name"]),
        ("foo=1", ["--set foo=1", "unknown scene field 'foo'", "fields are: c2"]),
        ("omgea0=5", ["--set omgea0=5", "did you mean 'omega0'?"]),
        ("omgea0", ["--set 'omgea0'", "NAME=VALUE", "did you mean 'omega0'?"]),
        ("n_elements=", ["--set 'n_elements='", "no value"]),
        ("friction_law=x", ["--set friction_law=x", "Python only"]),
        ("n_elements=2.5", ["n_elements = 2.5", "integer"]),
        ("n_elements=true", ["n_elements = True", "integer"]),
        ("friction=switchng", ["friction = 'switchng'", "did you mean 'switching'?"]),
    ],
)
def test_set_refusals(item, names, capsys, runners):
    refused(["run", "example1", "--set", item], capsys, *names)
    assert not runners


def test_set_parses_values():
    assert parse_set("n_elements=50") == ("n_elements", 50)
    assert parse_set(" p_star = 2.5 ") == ("p_star", 2.5)
    assert parse_set("wear_feedback=False") == ("wear_feedback", False)
    assert parse_set("omega_prescribed=none") == ("omega_prescribed", None)
    assert parse_set("friction='switching'") == ("friction", "switching")
    with pytest.raises(BrakeMolError, match="did you mean 'omega0'"):
        load_scene("example1", ["omgea0=5"])


@pytest.mark.parametrize(
    "scene,names",
    [
        ("exmple1", ["scene 'exmple1'", "did you mean 'example1'?"]),
        ("example5", ["scene 'example5'", "no such paper example", "1, 2, 3 and 4"]),
        ("missing.toml", ["missing.toml", "cannot read"]),
    ],
)
def test_scene_name_refusals(scene, names, capsys, runners):
    refused(["stop-time", scene], capsys, *names)
    assert not runners


def test_binary_scene_file_refused(tmp_path, capsys, runners):
    f = tmp_path / "s.toml"
    f.write_bytes(b"\xff\xfe\x00\x01")
    refused(["run", str(f)], capsys, str(f), "not UTF-8 text")
    assert not runners


@pytest.mark.parametrize(
    "argv,names",
    [
        (["p_stra", "50,60"], ["sweep PARAM", "'p_stra'", "did you mean 'p_star'?"]),
        (["p_star", "1:2:0"], ["VALUES '1:2:0'", "num = 0"]),
        (["p_star", "1:2"], ["VALUES '1:2'", "start:stop:num"]),
        (["p_star", "50,nan"], ["VALUES '50,nan'", "nan", "finite"]),
        (["p_star", ","], ["VALUES ','", "no values"]),
        (["p_star", "50,60", "--workers", "0"], ["--workers 0", ">= 1"]),
    ],
)
def test_sweep_refusals(argv, names, capsys, runners):
    refused(["sweep", "example3"] + argv, capsys, *names)
    assert not runners


@pytest.mark.parametrize(
    "argv,names",
    [
        ([], ["COMMAND", "brake-mol --help"]),
        (["foo"], ["'foo'", "invalid choice"]),
        (["run"], ["SCENE", "brake-mol run --help"]),
        (["run", "example1", "--rtol", "abc"], ["--rtol", "'abc'"]),
        (["run", "example1", "--method", "IDA"], ["--method", "'IDA'", "did you mean 'ida'?"]),
        (["stop-time", "example1", "--slip-sign", "kpt"], ["--slip-sign", "did you mean 'kept'?"]),
        (["sweep", "example3", "p_star", "1,2", "--workers", "x"], ["--workers", "'x'"]),
    ],
)
def test_argument_errors_are_one_line(argv, names, capsys, runners):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("brake-mol: error: "), err
    for name in names:
        assert name in err[0], (name, err[0])
    assert not runners


def test_validate_refuses_an_unknown_section(tmp_path, capsys):
    refused(
        ["validate", "--only", "fig09_sweeps", "--outdir", str(tmp_path)],
        capsys,
        "--only fig09_sweeps",
        "did you mean 'fig09_10_sweeps'?",
    )
    refused(
        ["validate", "--only", "foo", "--outdir", str(tmp_path)],
        capsys,
        "'foo'",
        "sections: fig03_08_examples",
    )
    assert not list(tmp_path.iterdir())


# ---------------------------------------------------------------------- help, defaults
def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"brake-mol {bm.__version__}"


def _subparsers():
    parser = build_parser()
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return action.choices


def test_each_command_has_its_own_examples():
    subs = _subparsers()
    assert (
        set(subs)
        == set(EXAMPLES)
        == {
            "run",
            "stop-time",
            "sweep",
            "propagate",
            "design",
            "pareto",
            "validate",
            "identify",
            "scales",
            "stability",
            "sensitivities",
            "scene",
        }  # fmt: skip
    )
    epilogs = {name: p.epilog for name, p in subs.items()}
    assert len(set(epilogs.values())) == len(epilogs)
    for name, text in epilogs.items():
        shown = re.findall(r"^  (brake-mol \S+)", text, flags=re.M)
        assert shown and set(shown) == {f"brake-mol {name}"}, (name, shown)
        for cmd, _ in EXAMPLES[name]:
            assert cmd in text
    assert "brake-mol COMMAND --help" in EPILOG


@pytest.mark.parametrize("command", ["run", "stop-time", "sweep"])
def test_help_states_the_defaults_the_command_passes(command, runners, capsys):
    sub = _subparsers()[command]
    helps = {a.dest: a.help for a in sub._actions}
    d = DEFAULTS[command]
    assert f"(default {_num(d['rtol'])})" in helps["rtol"]
    assert f"(default {_num(d['dt'])})" in helps["dt"]
    assert float(_num(d["rtol"])) == d["rtol"] and float(_num(d["dt"])) == d["dt"]
    assert f"(default {d['slip_sign']})" in helps["slip_sign"]
    head = {
        "run": ["run", "example1"],
        "stop-time": ["stop-time", "example1"],
        "sweep": ["sweep", "example3", "p_star", "50,60"],
    }[command]
    for method, expected in (
        ("ida", {"rtol": d["rtol"]}),
        ("paper", {"dt": d["dt"], "slip_sign": d["slip_sign"]}),
    ):
        with pytest.raises(Ran):
            main(head + ["--method", method, "--quiet"])
        name, args, kwargs = runners.pop()
        for key, value in expected.items():
            assert kwargs[key] == value, (command, method, key, kwargs)
        assert (
            not {"dt", "slip_sign"} & set(kwargs)
            if method == "ida"
            else not {"rtol", "atol"} & set(kwargs)
        )
    assert (
        DEFAULTS["run"]["rtol"] == 1e-6
        and DEFAULTS["stop-time"]["rtol"] == 1e-8
        and DEFAULTS["sweep"]["rtol"] == 1e-7
    )


def test_error_bar_passes_the_stop_time_tolerance(runners):
    with pytest.raises(Ran):
        main(["stop-time", "example1", "--error-bar"])
    assert runners[-1][0] == "stopping_time_estimate"
    assert runners[-1][2]["rtol"] == DEFAULTS["stop-time"]["rtol"]


def test_console_script_version():
    out = subprocess.run(
        [sys.executable, "-m", "brake_mol.cli", "--version"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert out.strip() == f"brake-mol {bm.__version__}"


# ---------------------------------------------------------------------- README
def _written_by_readme():
    """(file, where) for every file the code blocks of the README and the docs' pages write
    (a reader who runs them in one folder must not overwrite one page's file by another's)."""
    from test_docs import pages

    text = "\n".join(p.read_text() for p in pages())
    files = []
    for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            line = line.split("#")[0]
            for flag, name in re.findall(r"(--csv|--plot)\s+(\S+)", line):
                files.append((name, line.strip()))
                if flag == "--plot" and "wheel_model=field" in line:
                    stem = name.rsplit(".", 1)[0]
                    files += [
                        (stem + "_face.png", line.strip()),
                        (stem + "_track.png", line.strip()),
                    ]
    for block in re.findall(r"```(?:\{code-block\}\s*)?python\n(.*?)```", text, flags=re.S):
        for name in re.findall(
            r"""(?:out=|to_csv\(|plot_solution\(sol, )["']([^"']+)["']""", block
        ):
            files.append((name, "python"))
    return files


def test_readme_commands_write_distinct_files():
    files = sorted(set(_written_by_readme()))  # the same command on two pages writes one file
    names = [n for n, _ in files]
    assert {"example1.png", "example1_50.png", "run.csv", "resume_demo.csv"} <= set(names)
    dup = {n: [w for m, w in files if m == n] for n in names if names.count(n) > 1}
    assert not dup, dup


def test_write_scene_writes_the_scene_a_later_command_reads(tmp_path, capsys):
    """``--write-scene`` writes the scene after --preset and --set, and runs nothing: the
    file reads back as the same scene (the --help example that a scene-file example uses)."""
    f = tmp_path / "my_brake.toml"
    assert (
        main(["run", "example1", "--set", "J=2", "--set", "n_elements=12", "--write-scene", str(f)])
        == 0
    )
    assert "wrote" in capsys.readouterr().out
    back = bm.Scene.from_toml(f)
    assert back == bm.Scene.paper_example(1).replace(J=2.0, n_elements=12)
