"""A stale or corrupt numba cache is rebuilt, never a traceback.

Every kernel is compiled with ``cache=True``: numba keeps an index (``*.nbi``) and data files
(``*.nbc``) per function, next to the source (``__pycache__``) or in ``NUMBA_CACHE_DIR``.
numba itself only survives a missing file or an index of another numba version: an index
cut by a kill or a full disk, or written by an older version of a kernel whose pickled
types no longer exist, raises from inside its loader (``UnpicklingError``, ``AttributeError``,
``EOFError``) at the kernel's first call, and again at every run — a user who upgrades in
place meets it. :func:`harden` makes numba's cache treat such files as absent: the kernel
is compiled and the files rewritten. It patches three methods of ``numba.core.caching`` (the
index read, the data read, the rebuild of a loaded kernel) where they exist, once.
"""

from __future__ import annotations

import functools

__all__ = ["harden", "REBUILT"]

#: The cache files found unreadable in this process (path or function, and why).
REBUILT: list[tuple[str, str]] = []


def _note(where: str, exc: BaseException) -> None:
    if len(REBUILT) < 1000:
        REBUILT.append((where, f"{type(exc).__name__}: {exc}"))


def harden() -> bool:
    """Patch numba's cache loader (idempotent); False if this numba has not the methods."""
    try:
        from numba.core import caching
    except ImportError:  # pragma: no cover - numba is a dependency
        return False
    index_file = getattr(caching, "IndexDataCacheFile", None)
    cache = getattr(caching, "Cache", None)
    if index_file is None or cache is None or getattr(cache, "_brake_mol_hardened", False):
        return getattr(cache, "_brake_mol_hardened", False)
    load_index = getattr(index_file, "_load_index", None)
    load = getattr(index_file, "load", None)
    load_overload = getattr(cache, "load_overload", None)
    if load_index is None or load is None or load_overload is None:
        return False

    @functools.wraps(load_index)
    def _load_index(self):
        try:
            return load_index(self)
        except Exception as exc:  # noqa: BLE001 - an unreadable index is an empty one
            _note(str(getattr(self, "_index_path", "?")), exc)
            return {}

    @functools.wraps(load)
    def _load(self, key):
        try:
            return load(self, key)
        except Exception as exc:  # noqa: BLE001 - an unreadable data file is a miss
            _note(str(getattr(self, "_index_path", "?")), exc)
            return None

    @functools.wraps(load_overload)
    def _load_overload(self, sig, target_context):
        try:
            return load_overload(self, sig, target_context)
        except Exception as exc:  # noqa: BLE001 - a kernel that does not rebuild: compile it
            _note(repr(self), exc)
            return None

    index_file._load_index = _load_index
    index_file.load = _load
    cache.load_overload = _load_overload
    cache._brake_mol_hardened = True
    return True


harden()  # on import (brake_mol/__init__.py): before any kernel's first call
