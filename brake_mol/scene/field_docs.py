"""The scene fields' table as the README and the Scene docstring show it (generated from
:data:`~brake_mol.scene.fields.FIELDS`)."""

from __future__ import annotations

import textwrap

from brake_mol.scene.fields import FIELDS, KINDS


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def markdown_table() -> str:
    """The README's table of scene fields (markdown, one row per field, no trailing newline)."""
    rows = ["| name | paper | eq. | meaning | valid | default |", "|---|---|---|---|---|---|"]
    for f in FIELDS:
        rows.append(
            "| "
            + " | ".join(
                _cell(c)
                for c in (
                    f"`{f.name}`",
                    f.symbol,
                    f.equation or "—",
                    f.meaning,
                    f.valid_text(),
                    f.default_text(),
                )
            )
            + " |"
        )
    return "\n".join(rows)


def docstring_attributes(indent: str = "    ") -> str:
    """The numpy-style Attributes section of the Scene docstring, each line indented."""
    lines = ["Attributes", "----------"]
    for f in FIELDS:
        ref = ", ".join(x for x in (f.symbol if f.symbol != "—" else "", f.equation) if x)
        valid, default = f.valid_text(), f.default_text(star=False)
        text = (
            f"{f.meaning}{f' Paper: {ref}.' if ref else ''} Valid: {valid}. Default: {default}."
        ).replace("`", "")
        lines.append(f"{f.name} : {KINDS[f.kind]}")
        lines.extend(
            textwrap.wrap(
                text,
                width=88,
                initial_indent="    ",
                subsequent_indent="    ",
                break_on_hyphens=False,
            )
        )
    return "\n".join(indent + line for line in lines)
