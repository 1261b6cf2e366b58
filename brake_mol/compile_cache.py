"""Fill numba's cache of brake_mol's kernels ahead of use.

Every kernel is compiled at its first call and cached on disk (``cache=True``); a fresh
install compiles on its first runs (about 50 s for all of them, one core). Processes that
start together on an empty cache (pytest-xdist's workers, a sweep's pool) each compile the
same kernels. :func:`warm` compiles one group with tiny runs; ``python -m
brake_mol.compile_cache`` compiles both groups in two processes side by side (the test
suite's ``conftest.py`` does so once before its workers start).

User friction laws (:class:`~brake_mol.FrictionLaw`) are compiled per law and not cached.
"""

from __future__ import annotations

import subprocess
import sys
import time

#: the groups of :func:`warm`, each about half of the compile time
GROUPS = ("mechanics", "fields")


def warm(group: str) -> float:
    """Compile the kernels of ``group`` (:data:`GROUPS`) with tiny runs; seconds taken."""
    import brake_mol as bm

    if group not in GROUPS:
        raise ValueError(f"group = {group!r}: must be one of {', '.join(GROUPS)}")
    t0 = time.perf_counter()
    s = bm.Scene.paper_example(1).replace(n_elements=4, t_end=0.02)
    if group == "mechanics":
        bm.simulate(s, "ida")
        bm.simulate(s, "cvode")
        bm.simulate(s.replace(friction="switching"), "ida")
        bm.simulate(s.replace(wheel_model="lumped"), "ida")
        bm.simulate(s.replace(omega_prescribed=5.0), "ida")
        bm.simulate(s, "paper")
        # the stop-time path (exact inclusion, outputs at the end, no energy quadratures)
        bm.stopping_time(s, t_end=s.t_end)
        bm.simulate(s.replace(omega_prescribed=5.0), "ida", fields=False, energy=False)
    else:  # the wheel field's steps are costly (its modal load): a shorter run compiles the same
        w = s.replace(wheel_model="field", t_end=0.004)
        bm.simulate(w, "ida")
        bm.simulate(w, "ida", wheel_coupling="monolithic")
    return time.perf_counter() - t0


def warm_all(timeout: float = 600.0) -> dict[str, float | str]:
    """Both groups in two processes at once; each group's seconds, or why it failed."""
    procs = {
        g: subprocess.Popen(
            [sys.executable, "-m", "brake_mol.compile_cache", g],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for g in GROUPS
    }
    out: dict[str, float | str] = {}
    for g, p in procs.items():
        try:
            so, se = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            out[g] = f"timed out after {timeout:g} s"
            continue
        lines = (se or "").strip().splitlines()
        out[g] = (
            float(so) if p.returncode == 0 else (lines[-1] if lines else f"exit {p.returncode}")
        )
    return out


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args:
        print(f"{warm(args[0]):.2f}")
        return 0
    for g, r in warm_all().items():
        print(f"{g}: {r if isinstance(r, str) else f'{r:.1f} s'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
