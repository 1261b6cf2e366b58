"""Pages generated at build time from the code and the reports, so that none can drift:

- ``reference/_generated/scene_fields.md``: the scene-field table, from the one declaration of
  each field (``brake_mol.scene.field_docs.markdown_table``);
- ``validation/_generated/<section>.md`` and their figures: the validation report's sections
  as committed in ``validation/`` (made by ``brake-mol validate``), each page with its
  figures and verdicts.

The generated folders are rewritten at every build and are not tracked (.gitignore).
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

#: the report's sections shown as pages, in the order of the validation index
REPORT_PAGES = (
    "fig03_08_examples",
    "fig09_10_sweeps",
    "stop_time_trust",
    "work_precision",
    "stability_map",
    "sliding_stability",
    "beam_models",
    "real_brakes",
    "scene_needs",
    "bench_switching",
    "bench_paper_step",
    "bench_ida_cost",
    "wheel_field",
    "identification",
    "sensitivities",
    "uncertainty",
    "design",
    "regime_map",
    "physical_brake",
    "reproducibility",
    "soak",
    "adversarial",
)


def _demote_headings(text: str) -> str:
    """A report's first heading stays the page title (H1); its other H1s become H2s, and a
    heading never jumps more than one level below the one before it (MyST warns)."""
    out, last, seen_title = [], 1, False
    fence = False
    for line in text.splitlines():
        if line.startswith("```"):
            fence = not fence
        m = None if fence else re.match(r"^(#{1,6}) (.*)$", line)
        if m:
            level = len(m.group(1))
            if level == 1 and seen_title:
                level = 2
            seen_title = True
            level = min(level, last + 1)
            last = level
            line = "#" * level + " " + m.group(2)
        out.append(line)
    return "\n".join(out) + "\n"


def write_generated(docs: Path) -> list[Path]:
    """Write the generated pages under ``docs``; the files written."""
    from brake_mol.scene.field_docs import markdown_table

    root = docs.parent
    written = []
    ref = docs / "reference" / "_generated"
    ref.mkdir(parents=True, exist_ok=True)
    p = ref / "scene_fields.md"
    p.write_text(markdown_table() + "\n")
    written.append(p)
    val = docs / "validation" / "_generated"
    if val.exists():
        shutil.rmtree(val)
    val.mkdir(parents=True)
    src = root / "validation"
    for name in REPORT_PAGES:
        md = src / f"{name}.md"
        if not md.exists():
            continue
        text = _demote_headings(md.read_text())
        for img in re.findall(r"!\[[^\]]*\]\(([^)\s]+\.png)\)", text):
            if (src / img).exists():
                shutil.copy2(src / img, val / Path(img).name)
        p = val / f"{name}.md"
        p.write_text(text)
        written.append(p)
    return written


_LITERAL = re.compile(r"(``.*?``|`[^`]*`)")
_BARS = re.compile(r"\|([^|\s][^|]*?)\|")
_TRAILING = re.compile(r"\b(\w+)_(?=[\s,.;:)]|$)")


def _escape(line: str) -> str:
    """The docstrings write |s| and names such as ``sigma_``; in reST a pair of bars is a
    substitution and a trailing underscore a link. Escape both outside literals (the
    docstrings stay plain text for ``help()``)."""
    parts = _LITERAL.split(line)
    for i in range(0, len(parts), 2):
        parts[i] = _TRAILING.sub(r"\1\\_", _BARS.sub(r"\\|\1\\|", parts[i]))
    return "".join(parts)


def _on_docstring(app, what, name, obj, options, lines) -> None:
    lines[:] = [_escape(line) for line in lines]


def _on_builder_inited(app) -> None:
    write_generated(Path(app.srcdir))


def setup(app):
    app.connect("builder-inited", _on_builder_inited)
    app.connect("autodoc-process-docstring", _on_docstring)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
