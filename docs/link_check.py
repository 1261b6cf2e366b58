"""Check every internal link of the built documentation (issue 25).

    python docs/link_check.py [--html docs/_build/html]

For every page of the build: each ``href`` and ``src`` that points inside the site (no
scheme, not ``mailto:``) must resolve to a file of the build, and a ``#fragment`` must name
an ``id`` of the page it points to. Sphinx's ``-W`` already refuses a cross-reference it
cannot resolve; this also catches what it does not see (raw HTML, a link into a generated
page, an image a notebook wrote, a heading anchor that moved). Exit status 0 when every link
resolves; each broken one is one line, with the page it is on.
"""

from __future__ import annotations

import argparse
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

#: Pages Sphinx writes for its own machinery, not for a reader.
SKIP = {"genindex.html", "search.html", "py-modindex.html"}


def _pages(root: Path) -> list[Path]:
    """The site's pages (not the theme's templates under ``_static``)."""
    return [
        p
        for p in sorted(root.rglob("*.html"))
        if p.name not in SKIP and p.relative_to(root).parts[0] != "_static"
    ]


class _Page(HTMLParser):
    """The links and the ids of one page."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if value is None:
                continue
            if name in ("id", "name"):
                self.ids.add(value)
            elif name in ("href", "src") and not (tag == "link" and "://" in value):
                self.links.append(value)


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8", errors="replace"))
    return page


def broken_links(root: Path) -> tuple[int, list[str]]:
    """(links checked, one line per broken internal link) of the site built in ``root``."""
    pages = {p: _parse(p) for p in _pages(root)}
    checked, broken = 0, []
    for page, parsed in pages.items():
        for link in parsed.links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc or link.startswith(("mailto:", "javascript:", "data:")):
                continue
            checked += 1
            target = page if not parts.path else (page.parent / unquote(parts.path)).resolve()
            if target.is_dir():
                target = target / "index.html"
            where = page.relative_to(root)
            if not target.is_file():
                broken.append(f"{where}: {link} -> no such file in the build")
                continue
            frag = unquote(parts.fragment)
            if frag and target.suffix == ".html":
                ids = pages[target].ids if target in pages else _parse(target).ids
                if frag not in ids:
                    broken.append(f"{where}: {link} -> no anchor #{frag} on {target.name}")
    return checked, broken


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--html", default=str(Path(__file__).parent / "_build" / "html"))
    args = ap.parse_args(argv)
    root = Path(args.html).resolve()
    if not (root / "index.html").is_file():
        print(f"link check: no built site in {root} (build it first: python -m sphinx ...)")
        return 2
    checked, broken = broken_links(root)
    for line in broken:
        print(line)
    print(
        f"link check: {checked} internal links on {len(_pages(root))} pages, {len(broken)} broken"
    )
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
