"""What a file keeps of a run: every k-th saved row (issue 40).

An adaptive run saves every internal step: a 1-s stop of a steel pin on the full beam is
230,000 rows, a 65 MB CSV. A plot and the error need far fewer. Files keep, by default,
every k-th row with k = ⌈rows / :data:`MAX_ROWS`⌉ (so at most ~5000 rows, a few MB),
always the first and the last; ``every=1`` keeps them all, ``every=k`` every k-th
(``--every`` on the command line). The stop time, the status, the friction phases and the
beam-field snapshots are kept whole.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["MAX_ROWS", "default_every", "thin"]

#: the most rows a file keeps by default
MAX_ROWS = 5000


def default_every(rows: int) -> int:
    """k of the default rule: ⌈rows / MAX_ROWS⌉ (1 for a short run)."""
    return max(1, math.ceil(rows / MAX_ROWS))


def thin(sol, every: int | None = None):
    """``sol`` with every ``every``-th saved row (default :func:`default_every`), the last
    kept; the same Solution when nothing is dropped."""
    from brake_mol.errors import SceneError

    n = len(sol.t)
    k = default_every(n) if every is None else every
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise SceneError(f"every = {every!r}: must be an integer >= 1 (1 keeps every saved row)")
    if k == 1 or n <= 2:
        return sol
    keep = np.arange(0, n, k)
    if keep[-1] != n - 1:
        keep = np.append(keep, n - 1)
    cut = lambda a: None if a is None else np.ascontiguousarray(np.asarray(a)[keep])  # noqa: E731
    return dataclasses.replace(
        sol,
        series={name: cut(v) for name, v in sol.series.items()},
        energy={name: cut(v) for name, v in sol.energy.items()},
        warnings=list(sol.warnings),
        stats={**sol.stats, "rows_written": int(keep.size), "rows_saved": n},
    )
