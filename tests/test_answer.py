"""The book's answer: the README states the numbers the committed logs give."""

import re
from pathlib import Path

from eecl_lite.answer import answer_table

README = Path(__file__).resolve().parent.parent / "README.md"


def test_the_readme_states_the_answer_the_committed_logs_give():
    table, study = answer_table()
    text = README.read_text().replace("−", "-")
    section = text[text.index("## The answer so far"):text.index("## Two commands")]
    column = [c for c in table.columns if c.startswith("benchmark setting")][0]
    for claim, cell in zip(table["the paper's claim"], table[column]):
        if claim == "held success":
            continue
        word = re.search(r"\*\*(\w+)\*\*", cell).group(1)
        number = r"[-+]?\d{1,3}(?:,\d{3})*(?:\.\d+)?"
        estimate, low, high = re.search(rf": ({number}) [^\[]*\[({number}), ({number})\]", cell).groups()  # the estimate and its interval
        assert word in section, f"{claim}: the README lacks the verdict {word!r}"
        for n in (estimate, low, high):
            assert n.lstrip("+") in section, f"{claim}: the README lacks {n} ({cell})"
    registered = re.findall(r"[-+]?\d+\.\d", study.registered)  # the plan's registered verdict: estimate and interval
    assert registered and all(n in section for n in registered), study.registered
