"""The time a run spends compiling numba kernels, kept apart from the solver's time.

A fresh install compiles each kernel at its first call (numba caches it on disk for later
runs); that time is not the solver's. :func:`compile_clock` listens to numba's compile
events during a run: ``clock.seconds`` is the wall time spent compiling (outermost compiles
only), and ``note`` is called once, at the first compile (the CLI says "compiling kernels,
once").
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["CompileClock", "compile_clock", "compiling_note", "take_compile_time"]


class CompileClock:
    """Seconds spent in numba compiles (outermost compiles only)."""

    def __init__(self, note: Callable[[], None] | None = None) -> None:
        self.seconds = 0.0
        self._depth = 0
        self._t0 = 0.0
        self._note = note

    def start(self) -> None:
        if self._depth == 0:
            self._t0 = time.perf_counter()
            if self._note is not None:
                note, self._note = self._note, None
                note()
        self._depth += 1

    def end(self) -> None:
        self._depth = max(0, self._depth - 1)
        if self._depth == 0:
            self.seconds += time.perf_counter() - self._t0


@contextmanager
def compile_clock(note: Callable[[], None] | None = None) -> Iterator[CompileClock]:
    """A :class:`CompileClock` that counts the numba compiles inside the ``with`` block."""
    clock = CompileClock(note)
    try:
        from numba.core import event
    except ImportError:  # pragma: no cover - numba is a core dependency
        yield clock
        return

    class _Listener(event.Listener):
        def on_start(self, ev) -> None:
            clock.start()

        def on_end(self, ev) -> None:
            clock.end()

    with event.install_listener("numba:compile", _Listener()):
        yield clock


def compiling_note(progress) -> Callable[[], None] | None:
    """The one-line note at a run's first numba compile, on the progress stream (None when
    progress is off)."""
    if progress is None or progress is False:
        return None
    from brake_mol.progress import note

    return lambda: note(
        progress,
        "compiling numba kernels: once per install (then cached on disk), and once per "
        "user friction law",
    )


def take_compile_time(stats: dict, seconds: float, in_setup: float = 0.0) -> None:
    """Record ``seconds`` of compiling in a run's ``stats`` and take them out of the times
    they were counted in: ``in_setup`` of them out of ``setup_time``, the rest out of
    ``solver_time`` (where the kernels' first calls are)."""
    stats["compile_time"] = seconds
    for key, part in (("setup_time", in_setup), ("solver_time", seconds - in_setup)):
        if key in stats:
            stats[key] = max(0.0, stats[key] - part)
