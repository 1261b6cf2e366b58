"""Every code block of the README and of the documentation pages runs (issue 25), so none can
drift from the code. The tutorials (``docs/tutorials/``, MyST notebooks) are executed by the
docs build itself (``nb_execution_raise_on_error``); here run the README's blocks and the
static pages' ``python`` and ``bash`` blocks, each page in one fresh process in a temporary
folder (a page's blocks build on each other, as a reader runs them).

These run with ``pytest -m docs`` (the docs configuration of ``.ci/run``, beside the docs
build; about 130 s on one core), not in the README's test command, which stays under 5
minutes on 2 cores. A block that cannot run here says so on the line before it,
``<!-- docs-test: skip (why) -->``; the install and docs-build commands of the README are
what CI runs itself (``.ci/run``) and are left out."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
FENCE = re.compile(
    r"(?P<before>[^\n]*)\n```(?:\{code-block\}\s*)?(?P<lang>python|bash)[^\n]*\n(?P<body>.*?)\n```",
    re.S,
)
#: commands CI runs itself: the installs and the docs build
NOT_HERE = ("pip install", "python -m sphinx")


def pages() -> list[Path]:
    """The README and the docs' static pages (not the executed tutorials, not generated)."""
    out = [ROOT / "README.md"]
    for p in sorted(DOCS.rglob("*.md")):
        rel = p.relative_to(DOCS).parts
        if rel[0] in ("tutorials", "_build", "jupyter_execute") or "_generated" in rel:
            continue
        out.append(p)
    return out


def blocks(text: str) -> list[tuple[str, str]]:
    """(language, code) of the runnable blocks of a page."""
    found = []
    for m in FENCE.finditer("\n" + text):
        if "docs-test: skip" in m.group("before"):
            continue
        found.append((m.group("lang"), m.group("body")))
    return found


def script(page: Path) -> str:
    """One Python script that runs a page's blocks in order (bash lines via subprocess)."""
    parts = ["import subprocess, sys, os", "os.environ.setdefault('MPLBACKEND', 'Agg')"]
    for lang, code in blocks(page.read_text()):
        if lang == "python":
            parts.append(code)
            continue
        for line in code.splitlines():
            cmd = line.split("  #")[0].strip()
            if not cmd or cmd.startswith("#") or cmd.startswith(NOT_HERE):
                continue
            for part in cmd.split(" && "):
                if part.startswith(NOT_HERE):
                    continue
                parts.append(
                    f"r = subprocess.run({part!r}, shell=True, capture_output=True, text=True)\n"
                    f"assert r.returncode == 0, ({part!r}, r.stdout[-2000:], r.stderr[-2000:])"
                )
    return "\n".join(parts) + "\n"


def test_every_page_has_its_blocks_found():
    """The parser sees the blocks (a change of fence style would silently test nothing)."""
    readme = blocks((ROOT / "README.md").read_text())
    assert {lang for lang, _ in readme} == {"python", "bash"}
    assert sum(len(blocks(p.read_text())) for p in pages()) >= 20


@pytest.mark.docs
@pytest.mark.parametrize("page", pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_code_blocks_run(page, tmp_path):
    code = script(page)
    if code.count("\n") <= 2:
        pytest.skip("no code blocks")
    (tmp_path / "page.py").write_text(code)
    r = subprocess.run(
        [sys.executable, "page.py"], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stderr[-3000:]


def test_the_link_check_finds_a_missing_page_and_a_missing_anchor(tmp_path):
    """docs/link_check.py (CI's docs job, after the build): a link to a page the build does
    not have and one to an anchor its page does not have are each named; good links, outside
    links and the theme's templates are not."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("link_check", DOCS / "link_check.py")
    lc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(lc)
    (tmp_path / "sub").mkdir()
    (tmp_path / "_static").mkdir()
    (tmp_path / "index.html").write_text(
        '<a href="sub/a.html#there">ok</a> <a href="sub/a.html#gone">x</a> '
        '<a href="missing.html">x</a> <img src="sub/fig.png"> <a href="https://x.org/y">out</a>'
    )
    (tmp_path / "sub" / "a.html").write_text('<h1 id="there">A</h1><a href="../index.html">up</a>')
    (tmp_path / "sub" / "fig.png").write_bytes(b"png")
    (tmp_path / "_static" / "t.html").write_text('<a href="{{ pathto(x) }}">template</a>')
    checked, broken = lc.broken_links(tmp_path)
    assert checked == 5 and len(broken) == 2, broken
    assert any("#gone" in b for b in broken) and any("missing.html" in b for b in broken)
    assert lc.main(["--html", str(tmp_path)]) == 1
