"""The paper's own setting's analysis (book/08_plan_paper_setting.md) on made-up score tables: the
late window, the primary test, the secondary family corrected over all four, the learning gate's
wording, and the states in which no verdict is computed."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from eecl_lite.paper_setting import SECONDARY, Gate, late_window_steps, primary_family, primary_state
from eecl_lite.seed_statistics import compare, holm

#: Made-up primary scores per arm and seed: the late window and the four secondary columns.
TD3 = {"late_window": [50.0, 40.0, 61.0, 45.0, 52.0], "final": [55.0, 38.0, 66.0, 41.0, 50.0],
       "final_eval": [48.0, 42.0, 60.0, 44.0, 51.0], "steps_to": [500_000.0, 500_000.0, 300_000.0, 500_000.0, 420_000.0],
       "novel_per_10k": [300.0, 280.0, 310.0, 295.0, 305.0]}  # fmt: skip
EECL = {"late_window": [30.0, 35.0, 41.0, 20.0, 33.0], "final": [28.0, 36.0, 45.0, 22.0, 30.0],
        "final_eval": [31.0, 30.0, 40.0, 25.0, 29.0], "steps_to": [500_000.0] * 5, "novel_per_10k": [420.0, 400.0, 415.0, 430.0, 410.0]}  # fmt: skip


def table(**change: object) -> pd.DataFrame:
    rows = []
    for arm, scores in (("TD3", TD3), ("TD3+EECL", EECL)):
        for seed in range(5):
            rows.append({"group": "primary", "arm": arm, "seed": seed, "run_id": f"{arm}-s{seed}", "finished": True, "failed": False,
                         **{k: v[seed] for k, v in scores.items()}})  # fmt: skip
    frame = pd.DataFrame(rows)
    for (arm, seed, column), value in change.get("cells", {}).items():  # type: ignore[union-attr]
        frame.loc[(frame["arm"] == arm) & (frame["seed"] == seed), column] = value
    return frame


def test_the_late_window_is_the_five_evaluations_ending_at_each_budget():
    assert late_window_steps(500_000, 20_000) == [420_000, 440_000, 460_000, 480_000, 500_000]
    assert late_window_steps(300_000, 20_000) == [220_000, 240_000, 260_000, 280_000, 300_000]
    with pytest.raises(ValueError, match="5,000 steps has no late window of 5 evaluations 20,000 apart"):
        late_window_steps(5_000, 20_000)


def test_the_primary_test_and_the_secondary_family_corrected_over_all_four():
    family = primary_family(table())
    assert family is not None and family["seeds"] == (0, 1, 2, 3, 4) and family["pairs"] == 5
    expected = compare(TD3["late_window"], EECL["late_window"], paired=True, statistic="mean")
    v = family["primary"]
    assert v.comparison.estimate == pytest.approx(expected.estimate) and v.word == "lower"  # the made-up EECL is clearly worse
    assert family["secondary_missing"] == [] and set(family["secondary"]) == set(SECONDARY)
    raw = [compare(TD3[col], EECL[col], paired=True, statistic="mean").p_value for col, _ in SECONDARY.values()]
    assert [s.p_holm for s in family["secondary"].values()] == pytest.approx(list(holm(raw)))
    words = {name: s.word for name, s in family["secondary"].items()}
    assert words["novel states per 10k steps (first 100k, ε = 0.1)"] == "more"  # the word for b above a on this row


def test_the_pairs_come_in_seed_order_whatever_the_order_of_the_table():
    shuffled = table().sample(frac=1.0, random_state=3).reset_index(drop=True)
    reordered = pd.concat([table()[table()["seed"] == s] for s in (3, 1, 4, 0, 2)], ignore_index=True)  # each arm in one odd order
    for scrambled in (shuffled, reordered):
        family = primary_family(scrambled)
        assert family["seeds"] == family["planned_seeds"] == (0, 1, 2, 3, 4)
        assert family["primary"].comparison.estimate == pytest.approx(primary_family(table())["primary"].comparison.estimate)


def test_a_secondary_member_short_of_the_primary_pairs_holds_back_the_whole_family():
    family = primary_family(table(cells={("TD3+EECL", 3, "final_eval"): np.nan}))  # one final policy not yet evaluated
    assert family is not None and family["secondary"] == {}
    assert family["secondary_missing"] == ["final policy, 100 initial states (4 of 5 pairs)"]
    assert family["primary"].word == "lower"  # the primary test does not wait for the secondary family


def test_no_verdict_while_a_primary_run_is_unfinished_or_failed_and_the_state_says_which():
    unfinished = table(cells={("TD3", 4, "finished"): False})
    assert primary_family(unfinished) is None and primary_state(unfinished) == "9 of the primary comparison's 10 runs have finished"
    failed = table(cells={("TD3+EECL", 2, "finished"): False, ("TD3+EECL", 2, "failed"): True})
    assert primary_family(failed) is None
    assert primary_state(failed).startswith("1 primary run failed (TD3+EECL-s2)") and "--retry-failed" in primary_state(failed)
    assert primary_state(table()) is None


def test_two_runs_of_one_arm_on_one_seed_are_refused_by_name():
    twice = pd.concat([table(), table().iloc[[7]]], ignore_index=True)
    with pytest.raises(ValueError, match=r"primary's late_window: more than one run per seed for one arm \(TD3\+EECL seed 2\)"):
        primary_family(twice)


def test_the_learning_gate_words_the_verdict_as_the_plan_says_for_each_outcome():
    failed = Gate({0: 55.9, 1: 52.6}, 60.0)
    assert failed.verdict == "failed" and "two weak learners" in failed.wording(500_000) and "seeds 0 and 1" in failed.wording(500_000)
    passed = Gate({0: 61.0, 1: 75.0}, 60.0)
    assert passed.verdict == "passed" and "a learning TD3 reaches in 500,000 steps" in passed.wording(500_000)
    waiting = Gate({0: 61.0, 1: None}, 60.0)
    assert waiting.verdict == "waiting" and waiting.wording(500_000) == "the learning gate is not decided yet"
    assert "seed 1: not yet" in waiting.sentence()


def test_a_pair_without_a_late_window_leaves_the_secondary_family_on_the_primarys_pairs():
    family = primary_family(table(cells={("TD3", 3, "late_window"): np.nan}))
    assert family is not None and family["seeds"] == (0, 1, 2, 4) and family["pairs"] == 4
    assert family["secondary_missing"] == [] and set(family["secondary"]) == set(SECONDARY)  # each member on those four
    final = family["secondary"]["return at the budget"].comparison
    assert final.estimate == pytest.approx(np.mean(np.delete(np.subtract(EECL["final"], TD3["final"]), 3)))
    assert all(s.p_holm is None for s in family["secondary"].values())  # four pairs: described, not tested


def test_a_late_window_off_the_evaluation_schedule_is_refused_before_any_log_is_read(tmp_path):
    from eecl_lite.paper_setting import arm, late_window

    td3 = arm("TD3", 0, 500_000)
    assert late_window(td3, tmp_path) is None  # not started: nothing logged yet
    with pytest.raises(ValueError, match="late window ending at 410,000"):
        late_window(td3, tmp_path, end=410_000)
