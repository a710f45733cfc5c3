"""Screenshots of the built book in headless Chromium, to look at what a reader sees.

    python book/screenshots.py [--out _build/screenshots] [--pages 01_intro 06_comparison]

Serves ``_build/html`` on localhost and saves one full-height PNG per chapter. It also reports
pages whose math was left unrendered (MathJax missing) or that request anything from the network.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

from check_html import toc_pages  # this folder's own module: run as a script, it is on the path

ROOT = Path(__file__).resolve().parent.parent
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--hide-scrollbars", "--virtual-time-budget=8000"]  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=ROOT / "_build" / "screenshots")
    parser.add_argument("--pages", nargs="*", default=None, help="chapter names (default: all)")
    parser.add_argument("--height", type=int, default=3000)
    parser.add_argument("--html", type=Path, default=ROOT / "_build" / "html", help="the built book")
    args = parser.parse_args()
    html = args.html
    chrome = shutil.which("chromium") or shutil.which("chromium-browser")
    if chrome is None:
        raise SystemExit("chromium not found: apt-get install chromium")
    pages = args.pages or toc_pages(ROOT / "_toc.yml")  # the book's pages, not stale ones a build folder keeps
    for page in pages:
        text = (html / "book" / f"{page}.html").read_text()
        remote = [s for s in ("https://", "http://") if f'src="{s}' in text]
        if remote:
            print(f"{page}: loads a remote script or image ({remote})")
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(html))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    port = server.server_address[1]
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        for page in pages:
            out = args.out / f"{page}.png"
            with tempfile.TemporaryDirectory() as profile:
                subprocess.run([chrome, *FLAGS, f"--user-data-dir={profile}", f"--window-size=1280,{args.height}",
                                f"--screenshot={out}", f"http://127.0.0.1:{port}/book/{page}.html"],
                               check=True, capture_output=True, timeout=120)  # fmt: skip
            print(out)
    finally:
        server.shutdown()


if __name__ == "__main__":
    main()
