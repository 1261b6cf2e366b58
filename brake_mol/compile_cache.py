"""Fill numba's cache of brake_mol's kernels ahead of use.

Every kernel is compiled at its first call and cached on disk (``cache=True``); a fresh
install compiles on its first runs (about 50 s for all of them, one core). Processes that
start together on an empty cache (pytest-xdist's workers, a sweep's pool) each compile the
same kernels. :func:`warm` compiles one group with tiny runs; :func:`warm_all` (``python -m
brake_mol.compile_cache``) compiles every item in two processes that take the next item as
each finishes, the longest first, so neither core waits for the other (the test suite's
``conftest.py`` does so once before its workers start).

User friction laws (:class:`~brake_mol.FrictionLaw`) are compiled per law and not cached.
"""

from __future__ import annotations

import selectors
import subprocess
import sys
import time

#: the groups of :func:`warm`
GROUPS = ("mechanics", "fields")  # the keys of ITEMS, in the order warm_all reports them

#: the items of each group, the longest to compile first (a run each, :func:`warm_item`)
ITEMS = {
    "fields": ("wheel field, monolithic", "wheel field, staggered"),
    "mechanics": (
        "ida",
        "switching",
        "cvode",
        "paper",
        "stop-time",
        "lumped wheel",
        "pin-on-disc",
        "pin-on-disc, no energy",
        "quasi-static",
        "modal",
    ),
}


def warm_item(item: str) -> float:
    """Compile the kernels of one item of :data:`ITEMS` with a tiny run; seconds taken."""
    import brake_mol as bm

    t0 = time.perf_counter()
    s = bm.Scene.paper_example(1).replace(n_elements=4, t_end=0.02)
    # the wheel field's steps are costly (its modal load): a shorter run compiles the same
    w = s.replace(wheel_model="field", t_end=0.004)
    q = bm.Scene.paper_example(2).replace(n_elements=4, t_end=0.02, beam_model="quasi-static")
    runs = {
        "ida": lambda: bm.simulate(s, "ida"),
        "switching": lambda: bm.simulate(s.replace(friction="switching"), "ida"),
        "cvode": lambda: bm.simulate(s, "cvode"),
        "paper": lambda: bm.simulate(s, "paper"),
        # the stop-time path (exact inclusion, outputs at the end, no energy quadratures)
        "stop-time": lambda: bm.stopping_time(s, t_end=s.t_end),
        "lumped wheel": lambda: bm.simulate(s.replace(wheel_model="lumped"), "ida"),
        "pin-on-disc": lambda: bm.simulate(s.replace(omega_prescribed=5.0), "ida"),
        "pin-on-disc, no energy": lambda: bm.simulate(
            s.replace(omega_prescribed=5.0), "ida", fields=False, energy=False
        ),
        # the quasi-static beam (issue 38): a series and the stop-time path
        "quasi-static": lambda: (bm.simulate(q, "ida"), bm.stopping_time(q, t_end=q.t_end)),
        # the modal beam: the regularised sign and the exact inclusion's stop-time path
        "modal": lambda: (
            bm.simulate(s.replace(beam_model="modal"), "ida"),
            bm.stopping_time(s.replace(beam_model="modal"), t_end=s.t_end),
        ),
        "wheel field, staggered": lambda: bm.simulate(w, "ida"),
        "wheel field, monolithic": lambda: bm.simulate(w, "ida", wheel_coupling="monolithic"),
    }
    if item not in runs:
        raise ValueError(f"item = {item!r}: must be one of {', '.join(runs)}")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # tiny runs: no stop by t_end, the paper's energy
        runs[item]()
    return time.perf_counter() - t0


def warm(group: str) -> float:
    """Compile the kernels of ``group`` (:data:`GROUPS`) with tiny runs; seconds taken."""
    if group not in GROUPS:
        raise ValueError(f"group = {group!r}: must be one of {', '.join(GROUPS)}")
    return sum(warm_item(item) for item in ITEMS[group])


def warm_all(timeout: float = 600.0, processes: int = 2) -> dict[str, float | str]:
    """Every item in ``processes`` processes, each taking the next item as it finishes; the
    seconds of each group (summed over its items), or why it failed."""
    # the monolithic field first (its own residual: the longest); beside it ida, then the
    # staggered field, which reuses ida's kernels, then the rest as processes come free
    first = ["wheel field, monolithic", "ida", "wheel field, staggered"]
    order = first + [i for g in GROUPS for i in ITEMS[g] if i not in first]
    group_of = {i: g for g, items in ITEMS.items() for i in items}
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "brake_mol.compile_cache", "--serve"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            bufsize=1,
        )
        for _ in range(processes)
    ]
    out: dict[str, float | str] = {g: 0.0 for g in GROUPS}
    sel = selectors.DefaultSelector()
    t_end = time.monotonic() + timeout
    doing: dict[int, str | None] = {}  # each process's item, None once it has been let go

    def give(p) -> None:
        if order:
            doing[p.pid] = order.pop(0)
            p.stdin.write(doing[p.pid] + "\n")
        else:
            doing[p.pid] = None
            p.stdin.close()

    try:
        for p in procs:
            give(p)
            sel.register(p.stdout, selectors.EVENT_READ, p)
        busy = len(procs)
        while busy:
            events = sel.select(timeout=max(0.0, t_end - time.monotonic()))
            if not events:
                for g in GROUPS:
                    out[g] = f"timed out after {timeout:g} s"
                break
            for key, _ in events:
                p = key.data
                line = p.stdout.readline()
                if not line:  # the process ended: done, or its last stderr line says why
                    sel.unregister(p.stdout)
                    busy -= 1
                    rc = p.wait()
                    if doing.get(p.pid) is not None or rc != 0:
                        err = (p.stderr.read() or "").strip().splitlines()
                        g = group_of.get(doing.get(p.pid) or "", GROUPS[0])
                        out[g] = err[-1] if err else f"exit {rc}"
                    continue
                item, _, seconds = line.rstrip("\n").rpartition(" ")
                g = group_of.get(item)
                if g is not None and not isinstance(out[g], str):
                    out[g] += float(seconds)
                give(p)
    finally:
        for p in procs:
            if p.poll() is None:
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
    return out


def _serve() -> int:
    """``--serve``: warm the items named on stdin, one per line; print "ITEM SECONDS"."""
    for line in sys.stdin:
        item = line.strip()
        if item:
            print(f"{item} {warm_item(item):.3f}", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args == ["--serve"]:
        return _serve()
    if args:
        print(f"{warm(args[0]):.2f}")
        return 0
    for g, r in warm_all().items():
        print(f"{g}: {r if isinstance(r, str) else f'{r:.1f} s'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
