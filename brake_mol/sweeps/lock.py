"""One sweep per ``out`` file: an exclusive lock while a sweep owns the file.

A sweep reads its ``out`` file, appends each point as it is computed and rewrites the file
at the end; two sweeps on the same file at once would interleave their rows and overwrite
each other's. :func:`owning` holds an operating-system lock (the ``filelock`` library, the
well-kept one for this: ``fcntl``/``msvcrt`` locks, released by the kernel when the owner
dies, even by SIGKILL) on ``<out>.lock`` beside the file, and writes who owns it to
``<out>.lock.owner`` so that a second sweep is refused in one line naming the process.
"""

from __future__ import annotations

import contextlib
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

from brake_mol.errors import BrakeMolError

__all__ = ["owning", "SweepFileBusy"]


class SweepFileBusy(BrakeMolError):
    """The sweep's ``out`` file is owned by another sweep (a running process)."""


def _lock_path(path: Path) -> Path:
    return path.with_name(path.name + ".lock")


def _owner_path(path: Path) -> Path:
    return path.with_name(path.name + ".lock.owner")


@contextlib.contextmanager
def owning(path: Path | None, timeout: float = 0.0) -> Iterator[None]:
    """Hold the lock of sweep file ``path`` (None: nothing to lock) for the block.

    Parameters
    ----------
    path : Path or None
        The sweep's ``out`` file.
    timeout : float
        Seconds to wait for another sweep to release it (0: refuse at once).

    Raises
    ------
    SweepFileBusy
        Another sweep holds it: the message names its process, host and start time.
    """
    if path is None:
        yield
        return
    from filelock import FileLock, Timeout

    lock = FileLock(str(_lock_path(path)))
    try:
        lock.acquire(timeout=timeout)
    except Timeout:
        raise SweepFileBusy(
            f"sweep: out {path}: in use by another sweep ({_owner(path)}); wait for it to "
            "finish (a rerun then resumes from the file) or give another file"
        ) from None
    owner = _owner_path(path)
    try:
        owner.write_text(
            f"process {os.getpid()} on {socket.gethostname()} since "
            f"{time.strftime('%Y-%m-%d %H:%M:%S')}\n"
        )
    except OSError:
        pass  # the lock holds without its note
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            owner.unlink()
        lock.release()


def _owner(path: Path, wait: float = 2.0) -> str:
    """Who holds the lock, from its note; the owner writes the note just after taking the
    lock, so a sweep refused in that instant waits up to ``wait`` s for it (a test that
    started two sweeps at once once saw "owner unknown")."""
    deadline = time.monotonic() + wait
    while True:
        try:
            text = _owner_path(path).read_text().strip()
        except OSError:
            text = ""
        if text or time.monotonic() >= deadline:
            return text or "owner unknown"
        time.sleep(0.02)
