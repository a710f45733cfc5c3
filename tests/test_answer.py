"""The book's answer: the README states the numbers the committed logs give."""

import re
from pathlib import Path

from eecl_lite.answer import answer_table, mechanism_sentence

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


def test_the_readme_states_what_the_mechanism_replays_show_of_the_critics():
    said = mechanism_sentence()
    assert "running" not in said, said  # the committed replays have all reached 100,000 steps
    text = README.read_text()
    section = text[text.index("## The answer so far"):text.index("## Two commands")]
    methods = re.findall(r"(\d+\.\d) against (\d+\.\d) \(Q above it on (\d) of (\d) seeds\)", said)
    assert len(methods) == 3, said  # TD3, TD3+EECL and the decay-only control
    flat = section.replace("\n", " ")
    for i, (q, ret, above, seeds) in enumerate(methods):  # each method's numbers together, as the README words them
        assert f"{q} against {ret} ({'Q above it on ' if i == 0 else ''}{above} of {seeds}" in flat, (q, ret, said)


def test_the_mechanism_sentence_says_how_many_replays_have_reached_the_step_until_all_have(tmp_path):
    assert mechanism_sentence(store=tmp_path) == "The mechanism replays are running: 0 of 9 have reached 100,000 steps."


def test_the_readmes_map_names_every_module_of_the_package():
    text = README.read_text()
    table = text[text.index("## What is here"):text.index("## Use it")]
    named = set(re.findall(r"`(?:eecl_lite/)?([a-z_0-9]+)(?:\.py|/)`", table))
    package = Path(__file__).resolve().parents[1] / "eecl_lite"
    modules = {p.stem for p in package.glob("*.py") if p.stem != "__init__"} | {p.name for p in package.iterdir() if (p / "__init__.py").exists()}
    assert modules - named == set(), f"eecl_lite modules the README's 'What is here' does not name: {sorted(modules - named)}"
