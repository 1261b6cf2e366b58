"""Render the built documentation in headless Chromium and check that it loads (issue 25).

    python docs/browser_check.py [--html docs/_build/html] [--out docs/_build/screenshots]

For the landing page, one tutorial and one API page: serve the built site on 127.0.0.1, load
each page in headless Chromium (Debian's ``chromium``; ``--chromium PATH`` for another), and
check that

- the page renders (a screenshot is written, and it is not blank);
- every figure the page shows is there (each ``<img>`` of the rendered DOM resolves to a file
  of the build, and a tutorial page shows at least one figure);
- the browser's console logs no error (Chromium's ``CONSOLE`` lines at level ERROR, or
  uncaught exceptions).

The screenshots stay in ``--out`` as the build's artefacts. Exit status 0 when every page
passes; each failure is one line.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import re
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from urllib.parse import unquote, urlparse

HERE = Path(__file__).resolve().parent

#: (page, at least this many figures)
PAGES = (
    ("index.html", 0),
    ("tutorials/stopping-time.html", 1),
    ("reference/_generated/api/brake_mol.simulate.html", 0),
)
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    "--window-size=1280,1600",
    "--virtual-time-budget=8000",
)


def _serve(root: Path) -> tuple[http.server.ThreadingHTTPServer, str]:
    handler = functools.partial(_Quiet, directory=str(root))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}/"


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:  # noqa: D401 - no request log on stderr
        pass


def _chromium(exe: str, url: str, *extra: str, profile: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [exe, *FLAGS, f"--user-data-dir={profile}", *extra, url],
        capture_output=True,
        text=True,
        timeout=120,
    )


def _console_errors(stderr: str) -> list[str]:
    bad = []
    for line in stderr.splitlines():
        if "CONSOLE" in line and ("ERROR" in line.split("CONSOLE")[0] or "Uncaught" in line):
            bad.append(line.strip())
        elif "Uncaught" in line:
            bad.append(line.strip())
    return bad


def _blank(png: Path) -> bool:
    """A screenshot with (almost) one colour."""
    import matplotlib.image as mpimg
    import numpy as np

    img = mpimg.imread(png)
    return bool(np.ptp(img[..., :3]) < 0.05)


def check_page(exe: str, base: str, root: Path, page: str, figures: int, out: Path) -> list[str]:
    """The failures of one page (empty when it passes)."""
    url = base + page
    problems = []
    shot = out / (page.replace("/", "_").replace(".html", "") + ".png")
    with tempfile.TemporaryDirectory() as profile:
        dom = _chromium(exe, url, "--enable-logging=stderr", "--v=0", "--dump-dom", profile=profile)
    if dom.returncode != 0 or "<html" not in dom.stdout:
        return [f"{page}: Chromium did not render it (exit {dom.returncode}): {dom.stderr[-300:]}"]
    problems += [f"{page}: console: {e}" for e in _console_errors(dom.stderr)]
    srcs = re.findall(r"<img[^>]+src=\"([^\"]+)\"", dom.stdout)
    page_dir = (root / page).parent
    shown = 0
    for src in srcs:
        if src.startswith("data:"):
            shown += 1
            continue
        parsed = urlparse(src)
        if parsed.scheme in ("http", "https") and not src.startswith(base):
            problems.append(f"{page}: an image from outside the site: {src}")
            continue
        path = unquote(parsed.path)
        target = (
            root / path[len(urlparse(base).path) :] if src.startswith(base) else page_dir / path
        )
        if target.is_file() and target.stat().st_size > 0:
            shown += 1
        else:
            problems.append(f"{page}: figure {src} is missing from the build")
    if shown < figures:
        problems.append(f"{page}: {shown} figures shown, expected at least {figures}")
    with tempfile.TemporaryDirectory() as profile:
        shot_run = _chromium(exe, url, f"--screenshot={shot}", profile=profile)
    if shot_run.returncode != 0 or not shot.exists():
        problems.append(f"{page}: no screenshot (exit {shot_run.returncode})")
    elif _blank(shot):
        problems.append(f"{page}: the screenshot is blank ({shot})")
    return problems


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--html", default=str(HERE / "_build" / "html"), help="the built site")
    ap.add_argument("--out", default=str(HERE / "_build" / "screenshots"), help="screenshots")
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    args = ap.parse_args(argv)
    root, out = Path(args.html), Path(args.out)
    if not (root / "index.html").exists():
        print(f"browser check: no built site in {root} (build the docs first)")
        return 2
    if not Path(args.chromium).exists():
        print(f"browser check: Chromium not found at {args.chromium} (apt-get install chromium)")
        return 2
    out.mkdir(parents=True, exist_ok=True)
    server, base = _serve(root)
    try:
        failures = []
        for page, figures in PAGES:
            found = check_page(args.chromium, base, root, page, figures, out)
            print(f"{page}: {'ok' if not found else 'FAILED'}")
            failures += found
    finally:
        server.shutdown()
    for f in failures:
        print(f)
    print(
        f"browser check: {len(PAGES) - len({f.split(':')[0] for f in failures})} of "
        f"{len(PAGES)} pages ok; screenshots in {out}"
    )
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
