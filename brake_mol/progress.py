"""Progress of a long run on stderr: one rewritten line on a terminal, a quiet line per
interval otherwise (a log file gets readable lines, not carriage returns)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

#: seconds of wall time before the first line at most
FIRST_REPORT = 2.0


class Progress:
    """Reports simulated time, ω and steps of a run.

    Parameters
    ----------
    t_end : float or None
        The run's final time, shown in each line; None: the time the run is given (set by
        :func:`make_progress`).
    stream : file, optional
        Default ``sys.stderr``.
    interval : float, optional
        Seconds of wall time between reports: 0.2 on a terminal, 10 otherwise.
    label : str
        Put in front of each report.
    """

    def __init__(
        self,
        t_end: float | None,
        stream: TextIO | None = None,
        interval: float | None = None,
        label: str = "",
    ) -> None:
        self.t_end = None if t_end is None else float(t_end)
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty()) if callable(isatty) else False
        self.interval = interval if interval is not None else (0.2 if self.tty else 10.0)
        self.label = label
        self.t0 = time.perf_counter()
        self._last = self.t0
        self._written = False
        #: seconds per scaled time unit of a physical scene (the lines in s, rad/s), or None
        self.time_scale: float | None = None
        #: the first line comes after this much wall time at most (a run said within seconds)
        self.first = min(self.interval, FIRST_REPORT)

    def update(self, t: float, omega: float, steps: int) -> None:
        """Called by the drivers after each step or output; prints at most once per interval."""
        now = time.perf_counter()
        if now - self._last < (self.interval if self._written else self.first):
            return
        self._last = now
        ts = self.time_scale
        if ts:  # a physical scene: SI
            text = (
                f"{self.label}t = {t * ts:.6g} s (t_end {self.t_end * ts:g} s)  omega = "
                f"{omega / ts:.6g} rad/s  steps {steps}  {now - self.t0:.1f} s"
            )
        else:
            text = (
                f"{self.label}t = {t:.6g} (t_end {self.t_end:g})  omega = {omega:.6g}  "
                f"steps {steps}  {now - self.t0:.1f} s"
            )
        if self.tty:
            self.stream.write("\r" + text + "\033[K")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
        self._written = True

    def close(self) -> None:
        if self._written and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def make_progress(progress, t_end: float, label: str = "", scene=None) -> Progress | None:
    """``progress`` as given to :func:`~brake_mol.simulate`: None/False (none), True (stderr),
    or a :class:`Progress`; its lines in SI for a physical ``scene``."""
    if progress is None or progress is False:
        return None
    if progress is True:
        progress = Progress(t_end, label=label)
    if isinstance(progress, Progress):
        if progress.t_end is None:
            progress.t_end = float(t_end)
        phys = getattr(scene, "physical", None)
        if phys is not None and progress.time_scale is None:
            progress.time_scale = phys.scales().time
        return progress
    from brake_mol.errors import SceneError

    raise SceneError(
        f"progress = {progress!r}: must be True, False, None or a brake_mol.progress.Progress"
    )


def note(progress, text: str, stream: TextIO | None = None) -> None:
    """One line on stderr (or ``progress``'s stream) when progress is on: what a long,
    silent stage is about to do (a dense eigenproblem, the wheel field)."""
    if progress is None or progress is False:
        return
    out = progress.stream if isinstance(progress, Progress) else (stream or sys.stderr)
    out.write(text + "\n")
    out.flush()
