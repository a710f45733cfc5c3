"""Checks of the built book that a reader would notice, run by ``make book`` on ``_build/html``.

    python book/check_html.py [_build/html] [--toc _toc.yml] [--words]

Prose is the words of paragraphs and list items outside code and printed text: the text a cell
writes as Markdown counts, since a reader reads it as the page's own; folded text (a dropdown, a
hidden cell output) does not, since a reader opens it on purpose. It fails (exit 1, one line per finding) when:

- the intro does not state the answer in a table within its first ``ANSWER_WORDS`` words of prose;
- a page other than the plans (whose amendments stay as written) has more than ``PAGE_WORDS``;
- a cell prints a text table (aligned columns in plain-text output) instead of an HTML table;
- a page shows an nbval marker, or a parameters cell (the chapter's own or papermill's injected one).

``--words`` prints every page's prose count as well.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from bs4 import BeautifulSoup, Tag

ANSWER_WORDS = 300
PAGE_WORDS = 2_500
#: Pages exempt from the length rule: the pre-registered plans, whose amendments stay as written.
PLANS = ("05_plan", "08_plan_paper_setting")
#: Cells whose output is plain text aligned in columns: at least this many lines of at least three
#: fields separated by two or more spaces.
TABLE_LINES = 3


def _article(soup: BeautifulSoup) -> Tag:
    article = soup.find("article", attrs={"role": "main"}) or soup.find("main")
    if article is None:
        raise ValueError("no <article role=main> or <main>: is this a Jupyter Book page?")
    return article


def _in_code(node: Tag) -> bool:
    """Inside a cell's source, preformatted output, or a fold (a dropdown or a hidden output)."""
    return node.find_parent(["pre", "details"]) is not None or any(
        {"cell_input", "dropdown"} & set(parent.get("class") or []) for parent in node.parents if isinstance(parent, Tag))


def prose(article: Tag) -> list[tuple[Tag, int]]:
    """Every paragraph or list item outside code, with its word count, in document order."""
    blocks = []
    for node in article.find_all(["p", "li"]):
        if _in_code(node) or node.find_parent(["p", "li"]) is not None:
            continue  # a list item's own paragraphs are counted once, with the item
        blocks.append((node, len(node.get_text(" ", strip=True).split())))
    return blocks


def words_before_first_table(article: Tag) -> int | None:
    """Prose words before the page's first table, or None when it has none."""
    table = article.find("table")
    if table is None:
        return None
    before = 0
    for node, count in prose(article):
        if node.sourceline is not None and table.sourceline is not None and (node.sourceline, node.sourcepos) > (table.sourceline, table.sourcepos):
            break
        before += count
    return before


def text_tables(article: Tag) -> list[str]:
    """The first line of every plain-text output that is laid out as a table."""
    found = []
    for pre in article.select("div.cell_output pre"):
        rows = [line for line in pre.get_text().splitlines() if len(re.split(r"\s{2,}", line.strip())) >= 3]
        if len(rows) >= TABLE_LINES:
            found.append(rows[0].strip()[:60])
    return found


def check_page(path: Path) -> tuple[list[str], int]:
    """The page's findings and its prose count."""
    soup = BeautifulSoup(path.read_text(encoding="utf-8"), "html.parser")
    article = _article(soup)
    name = path.stem
    words = sum(count for _, count in prose(article))
    findings = []
    if name not in PLANS and words > PAGE_WORDS:
        findings.append(f"{words:,} words of prose, more than {PAGE_WORDS:,}")
    for first in text_tables(article):
        findings.append(f"prints a text table ({first!r} ...): show it as an HTML table")
    if "NBVAL" in article.get_text():
        findings.append("shows an nbval marker: make it a cell tag (nbval-check-output) instead")
    for tag in ("tag_parameters", "tag_injected-parameters"):
        if article.select(f"div.{tag}"):
            findings.append(f"shows a {tag[4:]} cell: tag it remove-cell")
    return findings, words


def toc_pages(toc: Path) -> list[str]:
    """The page names ``_toc.yml`` lists, root first (a build folder may hold stale pages besides)."""
    import yaml

    spec = yaml.safe_load(toc.read_text(encoding="utf-8"))
    return [Path(f).name for f in [spec["root"], *(c["file"] for c in spec.get("chapters") or [])]]


def check_book(html: Path, toc: Path = Path("_toc.yml"), intro: str = "01_intro") -> tuple[list[str], dict[str, int]]:
    """Every finding on the built book's pages (those ``toc`` lists), as ``page: finding`` lines,
    and every page's prose count."""
    pages = [html / "book" / f"{name}.html" for name in toc_pages(toc)]
    missing = [p.name for p in pages if not p.exists()]
    if missing:
        raise FileNotFoundError(f"{html}/book lacks {', '.join(missing)}: build the book first (make book)")
    findings, counts = [], {}
    for page in pages:
        page_findings, counts[page.stem] = check_page(page)
        findings += [f"{page.stem}: {f}" for f in page_findings]
    intro_page = html / "book" / f"{intro}.html"
    if not intro_page.exists():
        findings.append(f"{intro}: no such page")
    else:
        before = words_before_first_table(_article(BeautifulSoup(intro_page.read_text(encoding="utf-8"), "html.parser")))
        if before is None:
            findings.append(f"{intro}: no table states the answer")
        elif before > ANSWER_WORDS:
            findings.append(f"{intro}: the answer's table comes after {before} words of prose, more than {ANSWER_WORDS}")
    return findings, counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python book/check_html.py", description=__doc__.splitlines()[0])
    parser.add_argument("html", nargs="?", type=Path, default=Path("_build/html"))
    parser.add_argument("--toc", type=Path, default=Path("_toc.yml"), help="the table of contents whose pages are checked")
    parser.add_argument("--words", action="store_true", help="print every page's prose count")
    args = parser.parse_args(argv)
    findings, counts = check_book(args.html, args.toc)
    if args.words:
        for page, count in counts.items():
            print(f"{count:>6,}  {page}")
    for line in findings:
        print(line, file=sys.stderr)
    print(f"book check: {len(counts)} pages, {len(findings)} finding(s)", file=sys.stderr)
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
