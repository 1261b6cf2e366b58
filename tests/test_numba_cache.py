"""A stale or corrupt numba cache is rebuilt, never a traceback (issue 24): numba raised
from inside its loader on an index cut by a kill or left by an older kernel version."""

import subprocess
import sys
import textwrap

import pytest

KERNEL = textwrap.dedent(
    """
    import numba as nb

    @nb.njit(cache=True)
    def twice(x):
        return 2.0 * x
    """
)

RUN = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, sys.argv[1])
    if sys.argv[2] == "brake_mol":
        import brake_mol  # noqa: F401 - hardens numba's cache
        from brake_mol.numba_cache import REBUILT
    else:
        REBUILT = []
    import kernel
    print(kernel.twice(21.0), len(REBUILT))
    """
)


def _run(tmp_path, who):
    return subprocess.run(
        [sys.executable, "-c", RUN, str(tmp_path), who],
        capture_output=True,
        text=True,
        env={"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"},
        cwd=tmp_path,
    )


@pytest.mark.parametrize("what", ["index", "data"])
def test_a_corrupt_cache_file_is_rebuilt(tmp_path, what):
    (tmp_path / "kernel.py").write_text(KERNEL)
    first = _run(tmp_path, "brake_mol")
    assert first.returncode == 0 and first.stdout.split() == ["42.0", "0"], first.stderr
    files = sorted((tmp_path / "cache").rglob("*.nbi" if what == "index" else "*.nbc"))
    assert files
    for f in files:  # cut, as a kill or a full disk leaves it
        f.write_bytes(f.read_bytes()[: len(f.read_bytes()) // 3])
    if what == "index":  # numba alone: a traceback from its loader
        plain = _run(tmp_path, "numba")
        assert plain.returncode != 0 and "pickle" in plain.stderr.lower(), plain
    again = _run(tmp_path, "brake_mol")
    assert again.returncode == 0, again.stderr
    value, rebuilt = again.stdout.split()
    assert value == "42.0" and int(rebuilt) >= 1 and "Traceback" not in again.stderr
    third = _run(tmp_path, "brake_mol")  # rewritten: it loads cleanly
    assert third.stdout.split() == ["42.0", "0"], third


def test_the_package_hardens_numba_on_import():
    import numba.core.caching as caching

    import brake_mol  # noqa: F401

    assert getattr(caching.Cache, "_brake_mol_hardened", False)
