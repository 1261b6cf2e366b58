"""Shared helpers of the validation scripts: arguments, output paths, tables."""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

HERE = Path(__file__).resolve().parent


def parser(doc: str) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small configuration (test suite)")
    ap.add_argument("--outdir", default=str(HERE), help="where figures and tables go")
    return ap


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
                cells.append("inf" if math.isinf(v) else ("nan" if math.isnan(v) else format(v, fmt)))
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
