"""Output paths, checked before any work: writable, a file (not a directory), creating
nothing when refused."""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from pathlib import Path

from brake_mol.errors import BrakeMolError

__all__ = ["check_writable", "check_figure"]

#: Figure formats matplotlib writes (by suffix).
FIGURE_SUFFIXES = (
    ".png",
    ".pdf",
    ".svg",
    ".svgz",
    ".eps",
    ".ps",
    ".jpg",
    ".jpeg",
    ".tif",
    ".tiff",
    ".webp",
    ".gif",
    ".pgf",
    ".raw",
    ".rgba",
    ".avif",
)


def check_writable(flag: str, path) -> None:
    """Refuse an output path that cannot be written, before any work and creating nothing:
    an empty name, a directory, a missing or non-directory parent, no permission. An
    existing file is opened for appending (its contents stay as they are); a new one is
    created and removed."""
    path = os.fspath(path) if path is not None else ""
    if not path:
        raise BrakeMolError(f"{flag} {path!r}: an empty file name")
    p = Path(path)
    if p.is_dir():
        raise BrakeMolError(f"{flag} {path}: is a directory; give a file name")
    parent = p.parent
    if not p.exists():
        if not parent.exists():
            raise BrakeMolError(f"{flag} {path}: the directory {parent} does not exist")
        if not parent.is_dir():
            raise BrakeMolError(f"{flag} {path}: {parent} is not a directory")
    try:
        if p.exists():
            with open(p, "ab"):
                pass
        else:
            fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            os.close(fd)
            os.unlink(p)
    except OSError as exc:
        raise BrakeMolError(
            f"{flag} {path}: cannot write this file ({exc.strerror or exc})"
        ) from None


def check_figure(flag: str, path) -> None:
    """A figure path: writable (:func:`check_writable`) with a suffix matplotlib writes."""
    check_writable(flag, path)
    suffix = Path(os.fspath(path)).suffix.lower()
    if suffix not in FIGURE_SUFFIXES:
        raise BrakeMolError(
            f"{flag} {os.fspath(path)}: "
            + ("no file type" if not suffix else f"cannot write {suffix} figures")
            + f"; use one of {', '.join(FIGURE_SUFFIXES[:4])}, …"
        )


class WriteError(BrakeMolError, OSError):
    """A file could not be written (a full disk, no permission): one line naming it, and
    whether the old file is kept (it always is: writes go to a temporary file first)."""

    def __init__(self, message: str, errno: int | None = None) -> None:
        BrakeMolError.__init__(self, message)
        self.errno = errno
        self.strerror = message

    def __str__(self) -> str:
        return self.strerror


def replace_atomically(path: str | os.PathLike, write: Callable[[Path], None]) -> None:
    """Replace ``path`` in one step: ``write(tmp)`` makes the new file beside it (same
    folder, ``.<name>.<pid>.tmp``), which is synced, given the old file's mode and renamed
    over ``path`` (``os.replace``), then the rename itself synced. A kill or an error leaves
    the old file or the new one, never a part, and no temporary file after an error."""
    path = Path(os.fspath(path))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        if path.exists():
            try:
                shutil.copymode(path, tmp)
            except OSError:
                pass
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        if isinstance(exc, OSError) and not isinstance(exc, WriteError):  # a full disk, …
            raise WriteError(
                f"{path}: cannot write it ({exc.strerror or exc}); "
                + ("the old file is kept" if path.exists() else "nothing was written"),
                exc.errno,
            ) from None
        raise
    if os.name == "posix":  # the rename itself to disk
        try:
            fd = os.open(path.parent, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError:
            pass


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """:func:`replace_atomically` with ``text`` (UTF-8, newlines as given)."""

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            fh.write(text)

    replace_atomically(path, write)


def check_format(where: str, kind: str, found, supported: int, writer: str | None = None) -> None:
    """Refuse a file of a newer layout than this brake_mol reads, in one line: ``found`` is
    the file's format number (None or unreadable: the file's own checks decide)."""
    try:
        fmt = int(found)
    except (TypeError, ValueError):
        return
    if fmt > supported:
        from brake_mol._version import __version__
        from brake_mol.errors import BrakeMolError

        raise BrakeMolError(
            f"{where}: a {kind} written by brake_mol {writer or '?'} in format {fmt}; this "
            f"brake_mol ({__version__}) reads format {supported} and older: upgrade brake_mol"
        )
