"""A script that starts worker processes without the ``if __name__ == "__main__":`` guard.

Dask's LocalCluster starts its workers with the ``spawn`` method: each one imports the main
script again, and a script whose sweep is not under the guard starts a cluster in every
worker, which fails as "Nanny failed to start" after a traceback of hundreds of lines.
:func:`check_main_guard` reads the script before the cluster starts and names the line and
the fix in one line instead.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

from brake_mol.errors import SceneError

__all__ = ["check_main_guard", "guarded"]


def _is_main_test(node: ast.expr) -> bool:
    """``__name__ == "__main__"`` (either side)."""
    if not isinstance(node, ast.Compare) or len(node.ops) != 1:
        return False
    if not isinstance(node.ops[0], ast.Eq):
        return False
    sides = [node.left, node.comparators[0]]
    names = [s.id for s in sides if isinstance(s, ast.Name)]
    consts = [s.value for s in sides if isinstance(s, ast.Constant)]
    return names == ["__name__"] and consts == ["__main__"]


def guarded(source: str, line: int) -> bool:
    """Whether top-level line ``line`` of ``source`` runs under the guard, or inside a
    function or class body (they run when called, from wherever)."""
    tree = ast.parse(source)
    for node in tree.body:
        start, end = node.lineno, getattr(node, "end_lineno", node.lineno)
        if not start <= line <= end:
            continue
        if isinstance(node, ast.If) and _is_main_test(node.test):
            return True
        return isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
    return True  # not found: do not guess


def check_main_guard(what: str) -> None:
    """Refuse, in one line, starting spawned worker processes from the top level of a script
    without the guard (or from a worker that is importing the script again)."""
    main = sys.modules.get("__main__")
    if getattr(main, "__name__", "") == "__mp_main__":  # a spawned worker importing the script
        raise SceneError(
            f"{what}: started while a worker process imports the main script: put the "
            'script\'s work under if __name__ == "__main__":'
        )
    path = getattr(main, "__file__", None)
    if not path or not Path(path).is_file():
        return  # an interactive session, python -c, a notebook: no script to import again
    frame = sys._getframe(1)
    line = None
    while frame is not None:  # the outermost frame of the main script
        if frame.f_code.co_filename == path and frame.f_code.co_name == "<module>":
            line = frame.f_lineno
        frame = frame.f_back
    if line is None:
        return
    try:
        ok = guarded(Path(path).read_text(encoding="utf-8"), line)
    except (OSError, SyntaxError, UnicodeDecodeError, ValueError):
        return
    if not ok:
        raise SceneError(
            f"{what}: {Path(path).name} line {line} starts worker processes outside "
            'if __name__ == "__main__": — each worker imports the script again and would '
            'start its own; put the script\'s work under if __name__ == "__main__":'
        )
