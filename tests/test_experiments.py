"""The study's runs: radii read off the committed novelty scan, and the runs' shape."""

import dataclasses

import pandas as pd
import pytest

from eecl_lite import experiments
from eecl_lite.novelty_scan import radius_at
from eecl_lite.seed_statistics import min_detectable_effect
from eecl_lite.standardize import DATA


@pytest.fixture(scope="module")
def authors_set():
    curve = pd.read_csv(DATA / "random_actions.csv")
    return curve[curve["observation_set"] == "robosuite-1.4.0"]


def test_study_radii_are_those_the_novelty_scan_gives(authors_set):
    raw, std = authors_set[authors_set["states"] == "raw"], authors_set[authors_set["states"] == "standardised"]
    assert round(radius_at(std, 0.5), 1) == experiments.SELECTIVE_EPS_STD
    assert (0.1, round(radius_at(raw, 0.5), 1), round(radius_at(raw, 0.1), 1)) == experiments.RAW_EPS_GRID
    assert raw.loc[raw["threshold"] == 0.1, "novel_fraction"].item() == 1.0  # the paper's radius selects nothing


def test_study_pilot_comes_first_and_runs_are_defined_once():
    runs = experiments.study_runs()
    assert [g for g, _ in runs[:4]] == ["pilot"] * 4
    assert all(c.total_steps == experiments.PILOT_STEPS for _, c in runs[:4])
    assert len({c.run_id() for _, c in runs}) == len(runs)
    assert all(c.observation_set == "robosuite-1.4.0" and c.state_sample_every == 50 for _, c in runs)
    headline = [c for g, c in runs if g == "headline"]
    assert {c.method for c in headline} == {"td3", "eecl", "decay-only", "eecl-authors-code"}
    assert sum(c.eecl.standardize for c in headline) == 5


def test_decay_grid_halves_the_papers_half_life_as_stated():
    import math

    half_life = lambda g: math.log(0.5) / math.log(g)  # noqa: E731
    lives = [half_life(g) / half_life(0.997) for g in experiments.DECAY_GRID]
    assert lives == pytest.approx([1 / 3, 1, 6], rel=1e-3)


def test_a_profile_field_no_run_config_has_is_refused_by_name():
    """A profile is a base RunConfig plus overrides by field name, so a misspelt one would
    otherwise drop out of every run silently."""
    with pytest.raises(TypeError, match="eval_episode"):
        experiments.Profile(seeds=(0,), overrides={"total_steps": 600, "eval_episode": 3})
    with pytest.raises(ValueError, match="kind"):
        experiments.Profile(seeds=(0,), overrides={}, kind="studdy")
    study = experiments.PROFILES["study"]
    assert study.total_steps == experiments.base_config("study").total_steps
    # read from the base, not copied: no profile field or instance attribute holds a run field
    assert "total_steps" not in {f.name for f in dataclasses.fields(study)} and "total_steps" not in vars(study)
    assert experiments.base_config("smoke").td3.start_steps == experiments.PROFILES["smoke"].start_steps  # a TD3 field passes too


@pytest.mark.parametrize(
    ("returns", "needed", "added"),
    [
        ({0: 116.6, 1: 193.4, 2: 75.3, 3: 270.0, 4: 150.0}, 94, (5, 6, 7, 8, 9)),  # a wide spread: capped at twice the seeds
        ({0: 100.0, 1: 104.0, 2: 96.0, 3: 110.0, 4: 90.0}, 5, ()),  # a narrow one: the plan's five suffice
        ({0: 100.0, 1: 115.0, 2: 85.0, 3: 110.0, 4: 90.0}, 7, (5, 6)),  # in between: the rule's own count
        ({0: 116.6, 1: 193.4, 2: 75.3, 3: 270.0, 4: None}, None, ()),  # one seed short: nothing decided
        ({0: 0.0, 1: 0.0, 2: 0.0, 3: 0.0, 4: 0.0}, None, ()),  # nothing learned: a 20% effect means nothing
    ],
)
def test_seed_rule_adds_seeds_only_once_all_five_are_there_and_at_most_doubles_them(monkeypatch, returns, needed, added):
    """Amendment 2 (book/05_plan.md): n from TD3's five seeds at 500k, extra seeds up to ten pairs."""
    monkeypatch.setattr(experiments, "_returns_at", lambda configs, store, step: returns)
    count = experiments.seed_count("study", "unused")
    assert (count.step, count.needed, count.added) == (500_000, needed, added)
    assert ("not computable" in count.sentence()) == (needed is None)
    assert ("fewer than the rule asks for" in count.sentence()) == (needed is not None and needed > 10)  # the cap is said
    if needed is not None and needed > 10:  # what 10 pairs detect, beside 5 pairs' by the same formula
        ten, five = (min_detectable_effect(count.sd, count.sd, n, n) for n in (10, 5))
        assert f"10 pairs detect a difference of about {ten:.1f} (and 5 pairs about {five:.1f})" in count.sentence()


def test_added_seeds_come_last_as_td3_and_eecl_pairs_and_leave_every_other_run_id_alone():
    before = experiments.long_study_runs("study")
    after = experiments.long_study_runs("study", added_seeds=(5, 6))
    assert after[: len(before)] == before
    extension = after[len(before):]
    assert [(g, c.method, c.seed, c.total_steps) for g, c in extension] == [("extension", m, s, 500_000) for s in (5, 6) for m in ("td3", "eecl")]
    base = {c.replace(seed=0).run_id() for g, c in before if g == "primary"}
    assert {c.replace(seed=0).run_id() for _, c in extension} <= base  # the primary runs' configs, on other seeds
    assert experiments.long_study_runs("study", second_gate_passed=False, added_seeds=(5, 6)) == experiments.long_study_runs("study", False)


GATES = [("failed", "passed"), ("failed", "undecided"), ("failed", "failed"), ("passed", "passed"), ("undecided", "undecided")]


def _fake_gates(monkeypatch, first: str, second: str, added_seeds: tuple[int, ...] = (5, 6)) -> None:
    """The gate at the milestone (200k) says ``first``, at the pilot's budget ``second``; the seed rule adds ``added_seeds``."""
    gate = lambda profile, store, step=None: experiments.Gate(step or 200_000, first if (step or 200_000) == 200_000 else second, {})  # noqa: E731
    monkeypatch.setattr(experiments, "learning_gate", gate)
    count = experiments.SeedCount(500_000, {}, 350, added_seeds, 121.2, 128.4)
    monkeypatch.setattr(experiments, "seed_count", lambda profile, store: count)


@pytest.mark.parametrize(("first", "second"), GATES)
def test_every_study_group_is_the_headline_or_analysed_apart(monkeypatch, first, second):
    """The pages pick the headline by ``HEADLINE_GROUPS``: a group added to the plan without being
    placed there or among the ones analysed apart would silently drop out of (or into) it."""
    _fake_gates(monkeypatch, first, second, added_seeds=(5, 6))
    groups = {g for g, _ in experiments.current_study_runs("study", "unused")}
    assert groups - {"ablation", "extension"} <= set(experiments.HEADLINE_GROUPS)
    assert "pilot" in groups


@pytest.mark.parametrize(("first", "second"), GATES)
def test_the_primary_comparison_is_td3_against_the_papers_eecl_at_the_budget_the_gate_leaves(monkeypatch, first, second):
    """Chapter 6's runs: every headline seed of TD3 and the paper's TD3+EECL, never a control, an
    ablation or amendment 2's added seeds; 500k once the gate failed at 200k (amendment 1), else 200k."""
    _fake_gates(monkeypatch, first, second, added_seeds=(5, 6, 7, 8, 9))
    runs = experiments.primary_runs("study", "unused")
    budget = experiments.headline_budget("study", "unused")
    assert budget == (500_000 if first == "failed" else 200_000)
    assert sorted((c.method, c.seed) for c in runs) == [(m, s) for m in ("eecl", "td3") for s in range(5)]
    assert all(c.eecl.threshold == 0.1 and not c.eecl.standardize and c.total_steps >= budget for c in runs)
    groups = {c.run_id(): g for g, c in experiments.current_study_runs("study", "unused")}
    assert {c.run_id() for c in runs} <= set(groups)  # the ids the sweep trains, not new ones
    if first == "failed" and second == "passed":  # the store's case: controls, ablations and added seeds defined, and left out
        assert {"headline", "ablation", "extension"} <= set(groups.values())
        assert {groups[c.run_id()] for c in runs} == {"pilot", "primary"}


@pytest.mark.parametrize(("first", "second"), GATES)
def test_defined_runs_put_the_gates_current_runs_first_and_hold_every_definition_once(monkeypatch, first, second):
    """The pages' one lookup: the runs as the gates define them now, in their groups, come first;
    the definitions the gates did not choose follow; no run id twice, none under two groups."""
    _fake_gates(monkeypatch, first, second)
    current = experiments.current_study_runs("study", "unused")
    assert len({c.run_id() for _, c in current}) == len(current)
    defined = experiments.defined_runs("study", "unused")
    assert defined[: len(current)] == current
    ids = [c.run_id() for _, c in defined]
    assert len(ids) == len(set(ids))
    every = current + experiments.long_study_runs("study") + experiments.study_runs("study")
    assert {c.run_id() for _, c in every} == set(ids)
    assert len({(g, c.run_id()) for g, c in every}) == len(set(ids))  # a run keeps one group in every definition
    # the lookups the pages made before ``defined_runs``, written out: the same runs
    for knob in experiments.STUDY_GRIDS:
        eecl, td3 = experiments.study_ablation(knob, "study", "unused", defined)
        budgetless = lambda c: {k: v for k, v in c.identity().items() if k != "total_steps"}  # noqa: E731
        assert all(c == next(d for _, d in every if budgetless(d) == budgetless(c)) for c in eecl + td3)


@pytest.mark.parametrize(("first", "second"), GATES)
def test_study_variants_read_the_headline_as_the_gates_leave_it(monkeypatch, first, second):
    """Chapter 4's runs: TD3, the paper's TD3+EECL and the authors' code, seeds 0-2 each, on raw
    states, the headline as the gates define it now (500k once the milestone failed; the pilot's
    seeds 0-1 of td3 and eecl are 500k runs in either definition)."""
    _fake_gates(monkeypatch, first, second)
    runs = experiments.study_variants("study", "unused")
    assert [(c.method, c.seed) for c in runs] == [(m, s) for s in (0, 1, 2) for m in ("td3", "eecl", "eecl-authors-code")]
    assert not any(c.eecl.standardize for c in runs) and all(c.eecl.threshold == 0.1 for c in runs if c.method != "td3")
    pilot = {c.run_id() for c in experiments.pilot_runs("study")}
    headline = {c.total_steps for c in runs if c.run_id() not in pilot}
    assert headline == ({500_000} if first == "failed" else {200_000})
    assert runs == experiments.study_variants("study", "unused", experiments.defined_runs("study", "unused"))


def test_a_study_ablation_reads_the_headline_run_at_the_papers_value_and_its_own_runs_elsewhere(tmp_path):
    from eecl_lite.config import EECLConfig
    from eecl_lite.experiments import STUDY_GRIDS, current_study_runs, study_ablation, study_runs

    defined = {c.run_id() for _, c in current_study_runs("study", tmp_path)}
    ablations = {c.run_id(): c for g, c in study_runs("study") if g == "ablation"}
    seen = set()
    for knob, grid in STUDY_GRIDS.items():
        eecl, td3 = study_ablation(knob, "study", tmp_path)
        assert [(getattr(c.eecl, knob), c.seed) for c in eecl] == [(v, s) for v in grid for s in (0, 1, 2)]
        assert all(c.eecl.standardize == (knob != "threshold") for c in eecl)
        for c in eecl:  # the paper's value: a headline run as defined now; elsewhere the ablation group's 100k run
            assert c.run_id() in (defined if getattr(c.eecl, knob) == getattr(EECLConfig(), knob) else ablations)
        assert [(c.method, c.seed) for c in td3] == [("td3", s) for s in (0, 1, 2)] and {c.run_id() for c in td3} <= defined
        seen |= {c.run_id() for c in eecl}
    assert set(ablations) <= seen  # every ablation run of the plan is on a page
    with pytest.raises(ValueError, match="unknown EECL knob 'tau'"):
        study_ablation("tau", "study", tmp_path)


def test_the_ablation_tests_are_one_holm_family_over_runs_that_reached_the_budget(tmp_path):
    import pandas as pd

    from eecl_lite.experiments import study_ablation
    from eecl_lite.report import ablation_family, holm, iqm, knob_study
    from eecl_lite.store import run_dir

    eecl, td3 = study_ablation("threshold", "study", tmp_path)
    scores = {0.1: [40.0, 60.0, 50.0], 1.0: [70.0, 95.0, 71.0], 1.7: [45.0, 50.0, 61.0], None: [80.0, 70.0, 75.0]}
    for c in eecl + td3:
        folder = run_dir(c, tmp_path)
        folder.mkdir()
        value = c.eecl.threshold if c.method != "td3" else None
        last = 90_000 if (value, c.seed) == (1.7, 2) else 100_000  # one run short of the budget: it does not count
        pd.DataFrame({"step": [0, last], "return_mean": [1.0, scores[value][c.seed]], "return_std": 0.0,
                      "success_rate": 0.0, "length_mean": 500.0}).to_csv(folder / "evals.csv", index=False)
        pd.DataFrame({"episode": [0, 1], "step": [500, 1000], "length": 500, "env_return": 1.0, "novel_states": [500, 100],
                      "bonus_sum": [100.0, 1.0]}).to_csv(folder / "episodes.csv", index=False)  # fmt: skip
    family = ablation_family("study", tmp_path)
    assert len(family) == 6 and family["p_holm"].notna().sum() == 2  # the other knobs' runs have not started
    eps1, eps17 = (family[(family["knob"] == "threshold") & (family["value"] == v)].iloc[0] for v in (1.0, 1.7))
    assert (eps1["pairs"], eps17["pairs"]) == (3, 2)
    assert eps1["diff"] == pytest.approx(iqm(scores[1.0]) - iqm(scores[0.1]))
    # one family of all six: the four not yet computable count at p = 1
    assert [eps1["p_holm"], eps17["p_holm"]] == pytest.approx(list(holm([eps1["p"], eps17["p"], 1, 1, 1, 1])[:2]))
    page = knob_study("threshold", "study", store=tmp_path)
    assert sorted(page.runs["threshold"]) == [0.1] * 3 + [1.0] * 3 + [1.7] * 2 and len(page.td3_runs) == 3
    assert len(page.tests) == 2 and "Holm-adjusted" in page.conclusion and "4 not yet computable counted at p = 1" in page.tests_about
    assert len(knob_study("threshold", "study", values=[0.1, 1.7], store=tmp_path).tests) == 1
    # two pairs that disagree at Holm's level 0.05/6 could detect no difference a 500-step Lift episode allows; the page says so
    assert eps17["mde"] > 500 > eps1["mde"] and "An MDE above 500" in page.tests_about and f"MDE {eps1['mde']:.1f}" in page.conclusion
    assert "An MDE above" not in knob_study("threshold", "study", values=[0.1, 1.0], store=tmp_path).tests_about


def test_a_profile_copies_and_pickles_without_reading_its_base_before_it_has_one():
    import copy
    import pickle

    study = experiments.PROFILES["study"]
    assert copy.deepcopy(study) == study and pickle.loads(pickle.dumps(study)).total_steps == study.total_steps
    with pytest.raises(AttributeError):
        experiments.Profile.__new__(experiments.Profile).seeds  # unset, not an endless lookup
