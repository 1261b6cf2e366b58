"""The progress report of a sweep: a bar rewritten in place on a terminal, a plain line
every :data:`_LOG_INTERVAL` seconds in a log."""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO

_LOG_INTERVAL = 10.0  # s between progress lines when stderr is not a terminal
_TTY_INTERVAL = 0.2  # s between redraws of the bar on a terminal


class SweepProgress:
    """A bar rewritten in place on a terminal; a plain line per interval otherwise."""

    def __init__(self, param: str, total: int, stream: TextIO | None = None) -> None:
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty()) if callable(isatty) else False
        self.param, self.total = param, total
        self.t0 = time.perf_counter()
        self._last = -math.inf if self.tty else self.t0  # a bar at once, a log line per interval
        self._drawn = False

    def line(self, text: str) -> None:
        self.stream.write(text + "\n")
        self.stream.flush()

    def update(self, n: int, failed: int) -> None:
        now = time.perf_counter()
        final = n >= self.total
        if not final and now - self._last < (_TTY_INTERVAL if self.tty else _LOG_INTERVAL):
            return
        self._last = now
        el = now - self.t0
        eta = "" if final else f" eta {el / n * (self.total - n):.0f} s" if n else " eta ?"
        if self.tty:
            k = int(20 * n / self.total) if self.total else 20
            self.stream.write(
                f"\rsweep {self.param} [{'#' * k}{'.' * (20 - k)}] "
                f"{n}/{self.total} {failed} failed {el:.1f} s{eta}\033[K"
            )
            self._drawn = True
            if final:
                self.stream.write("\n")
                self._drawn = False
            self.stream.flush()
        else:
            self.line(
                f"sweep {self.param}: {n}/{self.total} computed, {failed} failed, "
                f"{el:.1f} s" + eta.replace(" eta", ", eta")
            )

    def close(self) -> None:
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
