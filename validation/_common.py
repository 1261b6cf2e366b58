"""Shared helpers of the validation scripts: arguments, output paths, tables."""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

HERE = Path(__file__).resolve().parent
#: Where a section run on its own writes (untracked): the committed figures and tables of
#: this folder are the report's (``brake-mol validate``, ``report.py``, which pass
#: ``--outdir`` explicitly), so trying a benchmark never rewrites a tracked file.
SCRATCH = HERE / "out"


def parser(doc: str) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small configuration (test suite)")
    ap.add_argument(
        "--outdir",
        default=str(SCRATCH),
        type=_outdir,
        help="where figures and tables go (made; default validation/out/, untracked: the "
        "committed files of validation/ are written by brake-mol validate)",
    )
    return ap


def _outdir(path: str) -> str:
    """``--outdir``: made if missing (with its parents), so that every section writes there."""
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"cannot make the directory {path!r}: {exc}") from exc
    return path


def table(rows: list[dict], fmt: str = ".6g") -> list[str]:
    """Markdown table lines from a list of dicts (same keys)."""
    if not rows:
        return ["(no rows)"]
    keys = list(rows[0])
    out = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for r in rows:
        cells = []
        for k in keys:
            v = r[k]
            if isinstance(v, float):
                cells.append(
                    "inf" if math.isinf(v) else ("nan" if math.isnan(v) else format(v, fmt))
                )
            else:
                cells.append(str(v))
        out.append("| " + " | ".join(cells) + " |")
    return out


def write_csv(rows: list[dict], path: Path) -> None:
    import csv

    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


class Timer:
    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.t0


def timed(fn, repeats: int, stop_after: float = math.inf):
    """(minimum wall time over ``repeats`` calls of ``fn``, its last result); a run slower
    than ``stop_after`` seconds is not repeated."""
    best, value = math.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - t0)
        if best > stop_after:
            break
    return best, value


#: The rtol factors of the spread runs of :func:`tolerance_error`, geometric over a factor
#: of 4 (0.7, the perturbed CI configuration's factor, is left out on purpose: that run must
#: be an independent sample).
SPREAD_FACTORS = (0.5, 0.6, 0.8, 0.9, 1.1, 1.25, 1.4, 1.7, 2.0)


def tolerance_error(v: float, v10: float, v100: float, spread=()) -> float:
    """The tolerance error of a value computed at rtol, from the same case at rtol/10 (v10),
    rtol/100 (v100) and at the rtols ``SPREAD_FACTORS``·rtol (``spread``) on the same mesh:
    max(|v − v100|, 10·|v10 − v100|, max |s − v100|).

    One run at rtol is one sample of its error: a stick–slip run's error is not smooth in
    rtol (another step sequence can end a stick phase a step earlier). Measured on Example 1,
    1000 elements, rtol 1e-6: |ω(3) − ω(3) at 1e-8| is 3.7e-5 at rtol, 6.9e-5, 2.0e-4,
    2.7e-3, 3.1e-4 at 0.5, 0.7, 1.4, 2 × rtol. The spread runs take the error's size from
    several samples; the second term keeps an accidental near-agreement with v100 from passing
    as a small error. Equal infinities: 0; one infinite: inf."""

    def d(a, b):
        if a == b:
            return 0.0
        return abs(a - b) if math.isfinite(a) and math.isfinite(b) else math.inf

    return max([d(v, v100), 10.0 * d(v10, v100)] + [d(s, v100) for s in spread])


def configuration() -> dict:
    """What a stored number was made with: the package and library versions, the commit
    (where this is a git checkout), the CPU numba compiles for, and the CI configuration's
    name (``BRAKE_MOL_CONFIG``, set by .ci/run; else 'local')."""
    import os
    import platform
    import subprocess

    import llvmlite
    import matplotlib as mpl
    import numba
    import numpy
    import scipy
    import sksundae

    import brake_mol

    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short=12", "HEAD"],
            cwd=HERE,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=HERE,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        commit = (commit + (" (with uncommitted changes)" if dirty else "")) or "unknown"
    except (OSError, subprocess.SubprocessError):
        commit = "unknown (not a git checkout)"
    from numba.core import config as nbconfig

    return {
        "config": os.environ.get("BRAKE_MOL_CONFIG", "local"),
        "brake_mol": brake_mol.__version__,
        "commit": commit,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "llvmlite": llvmlite.__version__,
        "scikit-sundae": sksundae.__version__,
        "matplotlib": mpl.__version__,
        "machine": platform.machine(),
        "numba_cpu": nbconfig.CPU_NAME or "host",
        "numba_host_cpu": _host_cpu(),
        "date": time.strftime("%Y-%m-%d %H:%M"),
    }


def _host_cpu() -> str:
    try:
        import llvmlite.binding as llvm

        return llvm.get_host_cpu_name()
    except Exception:  # noqa: BLE001 - informative only
        return "unknown"


def configuration_line(c: dict | None = None) -> str:
    """One Markdown line naming :func:`configuration`."""
    c = c or configuration()
    return (
        f"Made with brake_mol {c['brake_mol']} (commit {c['commit']}), configuration "
        f"`{c['config']}`: Python {c['python']}, numpy {c['numpy']}, scipy {c['scipy']}, "
        f"numba {c['numba']} / llvmlite {c['llvmlite']} (code for CPU "
        f"`{c['numba_cpu']}`, host `{c['numba_host_cpu']}`), scikit-sundae "
        f"{c['scikit-sundae']}, matplotlib {c['matplotlib']}; {c['machine']}, "
        f"{c['date']}."
    )
