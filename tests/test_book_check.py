"""The built book's check (book/check_html.py): each rule fails the page it names, and only it."""

import importlib.util
from pathlib import Path

import pytest

spec = importlib.util.spec_from_file_location("check_html", Path(__file__).resolve().parent.parent / "book" / "check_html.py")
check_html = importlib.util.module_from_spec(spec)
spec.loader.exec_module(check_html)


def page(body: str) -> str:
    return f"<html><body><nav><p>{'nav ' * 500}</p></nav><article role='main'>{body}</article></body></html>"


def build(tmp_path: Path, pages: dict[str, str]) -> tuple[Path, Path]:
    (tmp_path / "html" / "book").mkdir(parents=True)
    for name, body in pages.items():
        (tmp_path / "html" / "book" / f"{name}.html").write_text(page(body))
    names = list(pages)
    toc = tmp_path / "_toc.yml"
    toc.write_text(f"format: jb-book\nroot: book/{names[0]}\nchapters:\n" + "".join(f"  - file: book/{n}\n" for n in names[1:]))
    return tmp_path / "html", toc


ANSWER = "<p>The question.</p><table><tr><td>higher return</td></tr></table>"


def test_a_clean_book_passes_and_navigation_is_not_prose(tmp_path):
    html, toc = build(tmp_path, {"01_intro": ANSWER, "02_td3": "<p>" + "word " * 2000 + "</p>"})
    findings, counts = check_html.check_book(html, toc)
    assert findings == [] and counts["02_td3"] == 2000


def test_a_long_page_fails_but_folded_text_and_plans_do_not_count(tmp_path):
    long = "<p>" + "word " * 2600 + "</p>"
    folded = "<details><p>" + "word " * 5000 + "</p></details>"
    html, toc = build(tmp_path, {"01_intro": ANSWER, "06_comparison": long, "07_claims": folded, "05_plan": long})
    findings, _ = check_html.check_book(html, toc)
    assert findings == ["06_comparison: 2,600 words of prose, more than 2,500"]


def test_the_answer_must_be_a_table_within_300_words(tmp_path):
    late = "<p>" + "word " * 301 + "</p><table><tr><td>x</td></tr></table>"
    html, toc = build(tmp_path, {"01_intro": late})
    assert check_html.check_book(html, toc)[0] == ["01_intro: the answer's table comes after 301 words of prose, more than 300"]
    html, toc = build(tmp_path / "b", {"01_intro": "<p>no table</p>"})
    assert check_html.check_book(html, toc)[0] == ["01_intro: no table states the answer"]


def test_text_tables_markers_and_parameter_cells_fail(tmp_path):
    text_table = "<div class='cell'><div class='cell_output'><pre>seed  final  auc\n0     1.0    2.0\n1     3.0    4.0</pre></div></div>"
    marker = "<div class='cell'><div class='cell_input'><pre># NBVAL_CHECK_OUTPUT</pre></div></div>"
    params = "<div class='cell tag_parameters'><pre>profile = 'quick'</pre></div>"
    html, toc = build(tmp_path, {"01_intro": ANSWER, "02_td3": text_table, "03_eecl": marker, "04_paper_vs_code": params})
    findings = check_html.check_book(html, toc)[0]
    assert [f.split(":")[0] for f in findings] == ["02_td3", "03_eecl", "04_paper_vs_code"]
    assert "text table" in findings[0] and "nbval marker" in findings[1] and "parameters cell" in findings[2]


def test_a_page_missing_from_the_build_is_an_error(tmp_path):
    html, toc = build(tmp_path, {"01_intro": ANSWER})
    toc.write_text(toc.read_text() + "chapters:\n  - file: book/02_td3\n")
    with pytest.raises(FileNotFoundError, match="02_td3"):
        check_html.check_book(html, toc)
