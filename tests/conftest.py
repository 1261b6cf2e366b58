import importlib.util
import math
import os
import sys
from pathlib import Path

# One BLAS thread per test process: pytest-xdist runs one process per core, and OpenBLAS's
# own threads on top of them (numpy's eigh, matmul) spin for cores that are taken, which
# made tests/test_wheel.py 2.4x slower on 2 workers (30.7 s against 12.7 s). Set before
# numpy loads (the workers' children, sweeps' pools and Dask's, inherit it).
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
if "numpy" in sys.modules:  # too late for the variables: say so rather than run slow
    import warnings

    warnings.warn(
        "numpy was imported before tests/conftest.py: BLAS may run multithreaded", stacklevel=1
    )

import pytest  # noqa: E402

import brake_mol as bm  # noqa: E402


def rigid_beam_scene(**changes) -> bm.Scene:
    """c² = 1e6, no heating, no pressure feedback: μ = λ1 e^{−λ2 hω} (SPEC rigid-beam limit)."""
    base = dict(c2=1e6, gamma=0.0, alpha=0.0, delta_w=0.0, n_elements=10, t_end=5.0)
    base.update(changes)
    return bm.Scene(**base)


def rigid_beam_stop_time(scene: bm.Scene) -> float:
    """T* = J (e^{λ2 h ω0} − e^{λ2 h ω_stop}) / (λ1 λ2 h² p*)."""
    s = scene
    return (
        s.J
        * (math.exp(s.lambda2 * s.h * s.omega0) - math.exp(s.lambda2 * s.h * s.stop_omega))
        / (s.lambda1 * s.lambda2 * s.h**2 * s.p_star)
    )


@pytest.fixture
def rigid_scene():
    return rigid_beam_scene()


VALIDATION = Path(__file__).resolve().parents[1] / "validation"


def load_validation(name: str):
    """Import a script of validation/ as a module (they are not part of the package)."""
    if str(VALIDATION) not in sys.path:
        sys.path.insert(0, str(VALIDATION))
    spec = importlib.util.spec_from_file_location(name, VALIDATION / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # dataclasses with postponed annotations look their module up
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(autouse=True)
def _dask_config_restored():
    """Each test starts from the dask configuration the one before it found: a test that
    fails with a distributed Client open (older dask leaves its scheduler setting behind)
    must not make every later NetCDF write ask for a Client."""
    try:
        import dask
    except ImportError:
        yield
        return
    missing = object()
    saved = dask.config.config.get("scheduler", missing)
    yield
    if saved is missing:
        dask.config.config.pop("scheduler", None)
    else:
        dask.config.config["scheduler"] = saved


@pytest.hookimpl(tryfirst=True)
def pytest_configure(config):
    """With pytest-xdist (the README's ``-n auto``), fill numba's kernel cache once, in two
    processes, before the workers start: on an empty cache (a fresh clone) each worker and
    each process a test starts would otherwise compile the same kernels (about 50 s each;
    brake_mol.compile_cache). ``BRAKE_MOL_NO_WARMUP=1`` leaves it out."""
    import os

    if hasattr(config, "workerinput") or os.environ.get("BRAKE_MOL_NO_WARMUP"):
        return
    if not config.getoption("numprocesses", default=None):
        return
    import time

    from brake_mol.compile_cache import warm_all

    t0 = time.perf_counter()
    done = warm_all()
    parts = ", ".join(f"{g} {r if isinstance(r, str) else f'{r:.0f} s'}" for g, r in done.items())
    sys.stderr.write(
        f"brake_mol kernels compiled or loaded in {time.perf_counter() - t0:.0f} s ({parts})\n"
    )


def _slow_seconds(item) -> float:
    mark = item.get_closest_marker("slow")
    return -1.0 if mark is None else float(mark.kwargs.get("seconds", 10.0))


def pytest_collection_modifyitems(config, items):
    """The tests marked ``slow`` first, the longest (``slow(seconds=...)``, measured alone
    on one core) first among them: with pytest-xdist's work stealing (the README's ``-n auto
    --dist worksteal``) a worker that runs out of tests takes the second half of the other's
    queue, so the long ones must not be left at its end."""
    items.sort(key=_slow_seconds, reverse=True)
    if "docs" not in (config.getoption("markexpr", default="") or ""):
        # the docs pages' code blocks run in the docs job (.ci/run docs: pytest -m docs)
        docs = [i for i in items if i.get_closest_marker("docs") is not None]
        if docs:
            items[:] = [i for i in items if i.get_closest_marker("docs") is None]
            config.hook.pytest_deselected(items=docs)


def sigint_as_from_a_terminal() -> None:
    """``preexec_fn`` of a child that a test will Ctrl-C: SIGINT at its default disposition
    and not blocked, as a shell gives it. A child inherits both from the thread that forks it,
    and in the suite a SIGINT to such a child was twice lost (the run went on, a sweep ended
    with status 0): Python installs its KeyboardInterrupt handler only where SIGINT is not
    ignored."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def sigint_state(pid: int) -> str:
    """How ``pid`` takes SIGINT (ignored / blocked / caught, from /proc), for a message."""
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except OSError as exc:
        return f"pid {pid}: {exc}"
    bits = {}
    for line in lines:
        key, _, value = line.partition(":")
        if key in ("SigBlk", "SigIgn", "SigCgt"):
            bits[key] = bool(int(value.strip(), 16) & 0x2)
    return f"pid {pid} SIGINT " + ", ".join(f"{k} {v}" for k, v in bits.items())
