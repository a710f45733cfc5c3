"""The plan's statistics: IQM and a success that a momentary knock does not satisfy."""

import numpy as np
import pandas as pd
import pytest

from eecl_lite.report import HELD_STEPS, held_success, iqm, mechanism_summary


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([0, 1, 2, 3, 4, 5, 6, 100]) == pytest.approx(3.5)
    assert iqm([1.0, 1.0, 1.0, 1.0]) == 1.0
    assert iqm([-50.0, 2.0, 3.0, 4.0, 100.0]) == pytest.approx(3.0)  # of five seeds, as the book states: the middle three


def test_a_momentary_knock_is_not_a_held_success():
    rows = pd.DataFrame({
        "run_id": ["a"] * 3, "step": [0] * 3, "episode": [0, 1, 2], "return": [2.5, 300.0, 5.0], "length": [500] * 3,
        "success_steps": [3, 200, HELD_STEPS - 1], "longest_success": [3, 180, HELD_STEPS - 1],
    })  # fmt: skip
    out = held_success(rows).iloc[0]
    assert out["raw"] == 1.0  # robosuite's criterion counts every one of them
    assert out["held"] == pytest.approx(1 / 3)  # only the lift held for a second counts


def test_probability_of_improvement_counts_ties_half():
    from eecl_lite.report import probability_of_improvement

    assert probability_of_improvement([1, 2], [3, 4]) == 1.0
    assert probability_of_improvement([1, 2], [1, 2]) == 0.5


def test_iqm_difference_interval_brackets_the_estimate_and_pairs_by_seed():
    import numpy as np

    from eecl_lite.report import iqm_difference

    rng = np.random.default_rng(0)
    a = rng.normal(0, 1, 10)
    out = iqm_difference(a, a + 5, paired=True)
    assert out["diff"] == pytest.approx(5) and out["ci_low"] == pytest.approx(5) and out["ci_high"] == pytest.approx(5)
    unpaired = iqm_difference(a, a + 5)
    assert unpaired["ci_low"] < 5 < unpaired["ci_high"]
    with pytest.raises(ValueError, match="paired"):
        iqm_difference([1, 2], [1, 2, 3], paired=True)


def test_holm_adjusts_like_the_textbook():
    from eecl_lite.report import holm

    assert holm([0.01, 0.04, 0.03]).tolist() == pytest.approx([0.03, 0.06, 0.06])


def test_seed_count_follows_the_plan_and_never_drops_below_five():
    from eecl_lite.report import min_detectable_effect, seeds_needed

    assert seeds_needed(sd=1.0, delta=10.0) == 5
    assert seeds_needed(sd=1.0, delta=1.0) == 16  # 2 * (1.96 + 0.84)^2 = 15.7
    assert min_detectable_effect(1.0, 1.0, 16, 16) == pytest.approx(0.99, abs=0.01)
    with pytest.raises(ValueError, match="at least one seed per method, got n_a=0"):
        min_detectable_effect(1.0, 1.0, 0, 5)


@pytest.mark.parametrize(("pairs", "alpha", "power"), [(2, 0.05, 0.8), (2, 0.05 / 6, 0.8), (3, 0.05, 0.8), (3, 0.05 / 6, 0.8),
                                                     (6, 0.01, 0.8), (2, 1e-4, 0.99)])
def test_the_paired_mde_is_the_difference_a_paired_t_test_detects_with_the_power_asked(pairs, alpha, power):
    from scipy import stats

    from eecl_lite.seed_statistics import paired_min_detectable_effect

    mde = paired_min_detectable_effect(2.0, pairs, alpha, power)
    rng = np.random.default_rng(0)
    diffs = rng.normal(mde, 2.0, (40_000, pairs))  # 40,000 experiments whose true mean difference is the MDE
    rejected = stats.ttest_1samp(diffs, 0.0, axis=1).pvalue < alpha
    assert rejected.mean() == pytest.approx(power, abs=0.01)  # 5 standard errors of a simulated power of 0.8


def test_the_paired_mde_scales_with_the_spread_and_meets_the_normal_approximation_with_many_pairs():
    from eecl_lite.seed_statistics import min_detectable_effect, paired_min_detectable_effect

    assert paired_min_detectable_effect(3.0, 3) == pytest.approx(3 * paired_min_detectable_effect(1.0, 3))
    assert paired_min_detectable_effect(0.0, 3) == 0.0
    few, many = (paired_min_detectable_effect(1.0, n) for n in (3, 5_000))
    assert few > 2 * min_detectable_effect(1.0, 0.0, 3, 1)  # the t-test with 2 degrees of freedom needs twice the normal's
    assert many == pytest.approx(min_detectable_effect(1.0, 0.0, 5_000, 1), rel=1e-3)


@pytest.mark.parametrize(("sd", "pairs", "alpha", "power", "match"), [
    (1.0, 1, 0.05, 0.8, "at least 2 pairs, got 1"), (float("nan"), 3, 0.05, 0.8, "sd_diff"), (-1.0, 3, 0.05, 0.8, "sd_diff"),
    (1.0, 3, 0.0, 0.8, "alpha < power"), (1.0, 3, 0.8, 0.8, "alpha < power"), (1.0, 3, 0.05, 1.0, "alpha < power")])
def test_the_paired_mde_refuses_what_has_no_answer_by_name(sd, pairs, alpha, power, match):
    from eecl_lite.seed_statistics import paired_min_detectable_effect

    with pytest.raises(ValueError, match=match):
        paired_min_detectable_effect(sd, pairs, alpha, power)


@pytest.mark.parametrize(("sd", "delta"), [(1.0, 0.0), (1.0, -2.0), (float("nan"), 1.0), (float("inf"), 1.0)])
def test_seed_count_refuses_a_meaningless_effect_or_spread_by_name(sd, delta):
    from eecl_lite.seed_statistics import seeds_needed

    with pytest.raises(ValueError, match="delta"):
        seeds_needed(sd=sd, delta=delta)


def test_performance_profile_is_the_fraction_above_each_threshold():
    from eecl_lite.report import performance_profile

    assert performance_profile([1, 2, 3, 4], [0, 2.5, 5]).tolist() == [1.0, 0.5, 0.0]


def test_area_under_the_curve_leaves_out_the_untrained_step_zero():
    from eecl_lite.report import per_run

    evals = pd.DataFrame({"method": "td3", "seed": 0, "step": [0, 100, 200], "return_mean": [50.0, 1.0, 3.0], "success_rate": 0.0})
    row = per_run(evals, ["method"]).iloc[0]
    assert row["auc"] == 2.0 and row["final"] == 3.0


def test_each_runs_held_success_is_read_at_its_own_last_evaluation_beside_the_raw_count():
    from eecl_lite.report import per_run, summary_table

    evals = pd.DataFrame({"method": "td3", "seed": [0, 0, 1, 1], "step": [100, 200, 100, 200], "return_mean": 1.0,
                          "success_rate": [0.0, 1.0, 0.0, 0.5]})  # fmt: skip
    # seed 0's last evaluation: one episode held the cube 25 steps, one only knocked it (3); seed 1's: a knock and nothing
    episodes = pd.DataFrame({"method": "td3", "seed": [0, 0, 0, 0, 1, 1], "step": [100, 100, 200, 200, 200, 200], "episode": [0, 1] * 3,
                             "return": 1.0, "length": 500, "success_steps": [30, 0, 25, 3, 2, 0],
                             "longest_success": [30, 0, 25, 3, 2, 0]})  # fmt: skip
    runs = per_run(evals, ["method"], episodes).set_index("seed")
    assert runs.loc[0, "final_held_success"] == 0.5 and runs.loc[1, "final_held_success"] == 0.0  # not step 100's 50%
    assert runs.loc[0, "final_raw_success"] == 1.0 and runs.loc[1, "final_raw_success"] == 0.5  # a knock counts there
    table = summary_table(runs.reset_index(), ["method"])
    assert table.loc["td3", "held_success_mean"] == 0.25 and table.loc["td3", "raw_success_mean"] == 0.75
    assert "held_success_mean" not in summary_table(per_run(evals, ["method"]), ["method"])  # no episodes, no held column


def test_steps_to_a_level_is_the_first_evaluation_reaching_it_or_censored():
    from eecl_lite.report import steps_to

    evals = pd.DataFrame({"step": [0, 10, 20, 30], "return_mean": [1.0, 120.0, 90.0, 260.0]})
    assert steps_to(evals, 100) == 10 and steps_to(evals, 250) == 30
    assert np.isnan(steps_to(evals, 500))


def test_step_weighted_mean_weighs_each_evaluation_by_the_steps_it_covers():
    from eecl_lite.report import step_weighted_mean

    # evaluations 5 steps apart early, 10 later: the plain mean (10.0) over-weighs the early ones
    evals = pd.DataFrame({"step": [20, 5, 10], "return_mean": [0.0, 20.0, 10.0]})  # unsorted on purpose
    assert step_weighted_mean(evals) == pytest.approx((15 * 5 + 5 * 10) / 15)
    even = pd.DataFrame({"step": [10, 20, 30], "return_mean": [3.0, 6.0, 9.0]})
    assert step_weighted_mean(even) == pytest.approx(6.0)  # a straight line's mean is its midpoint
    assert step_weighted_mean(even.iloc[:1]) == 3.0  # one evaluation is the whole curve
    with pytest.raises(ValueError, match="at least one evaluation"):
        step_weighted_mean(even.iloc[:0])


def test_novel_states_are_counted_per_window_where_the_episode_ends():
    from eecl_lite.report import novel_per_window

    episodes = pd.DataFrame({"step": [500, 1000, 1500, 2000], "novel_raw_0.1": [5, 3, 2, 1]})
    out = novel_per_window(episodes, "novel_raw_0.1", window=1000)
    assert out["step"].tolist() == [1000, 2000] and out["novel"].tolist() == [8, 3]
    assert list(out.columns) == ["step", "novel"]  # no lengths, so no fraction


def test_novel_fraction_per_window_divides_by_the_steps_of_that_window_and_group():
    from eecl_lite.report import novel_per_window

    episodes = pd.DataFrame({"seed": [0, 0, 0, 1, 1], "step": [500, 1000, 1500, 1000, 2000],
                             "length": [500, 500, 500, 1000, 1000], "novel_raw_0.1": [50, 150, 100, 1000, 0]})
    out = novel_per_window(episodes, "novel_raw_0.1", window=1000, by=["seed"])
    assert out[["seed", "step"]].values.tolist() == [[0, 1000], [0, 2000], [1, 1000], [1, 2000]]
    assert out["steps"].tolist() == [1000, 500, 1000, 1000]
    assert out["fraction"].tolist() == [0.2, 0.2, 1.0, 0.0]


def test_a_runs_novel_rate_is_its_mean_over_its_own_windows():
    from eecl_lite.report import novel_rate

    episodes = pd.DataFrame({"run_id": ["a", "a", "a", "b", "b"], "step": [500, 1000, 1500, 1000, 3000],
                             "novel_raw_0.1": [5, 3, 2, 10, 20]})
    rate = novel_rate(episodes, "novel_raw_0.1", window=1000)
    assert rate.to_dict() == {"a": 5.0, "b": 15.0}  # a: windows of 8 and 2; b: 10 and 20 (its empty window is not one)


def test_novel_rate_gives_nan_for_a_requested_run_without_training_episodes():
    from eecl_lite.report import novel_rate

    episodes = pd.DataFrame({"run_id": ["a", "a"], "step": [500, 1000], "novel_raw_0.1": [5, 3]})
    rate = novel_rate(episodes, "novel_raw_0.1", window=1000, run_ids=["b", "a"])
    assert rate.index.tolist() == ["b", "a"]
    assert np.isnan(rate["b"]) and rate["a"] == 8.0


def _bonus_episodes() -> pd.DataFrame:
    """Two values of a knob: value 1 pays 6, 3, 1 over seed 0's episodes and 4, 4, 2, 0.01 over
    seed 1's; value 2 pays nothing on its one seed (shuffled, so the functions must sort by step)."""
    rows = [(1, 0, 500, 6.0), (1, 0, 1000, 3.0), (1, 0, 1500, 1.0),
            (1, 1, 500, 4.0), (1, 1, 1000, 4.0), (1, 1, 1500, 2.0), (1, 1, 2000, 0.01),
            (2, 0, 500, 0.0), (2, 0, 1000, 0.0)]  # fmt: skip
    frame = pd.DataFrame(rows, columns=["threshold", "seed", "step", "bonus_sum"])
    frame = frame.assign(length=500, novel_states=[500, 250, 0, 500, 500, 0, 0, 50, 0], env_return=1.0)
    return frame.sample(frac=1.0, random_state=0)


def test_bonus_paid_by_is_the_first_episode_end_past_the_share_and_skips_runs_without_bonus():
    from eecl_lite.report import bonus_paid_by

    by90 = bonus_paid_by(_bonus_episodes(), ["threshold", "seed"])
    assert by90.to_dict() == {(1, 0): 1000, (1, 1): 1500}  # seed 0 has 9 of its 10 by step 1000, seed 1 only 8 of 10.01
    half = bonus_paid_by(_bonus_episodes(), ["threshold", "seed"], share=0.5)
    assert half.to_dict() == {(1, 0): 500, (1, 1): 1000}  # seed 0: 6 of 10 at once; seed 1: 4, then 8
    assert bonus_paid_by(_bonus_episodes(), ["threshold", "seed"], share=1.0).to_dict() == {(1, 0): 1500, (1, 1): 2000}
    with pytest.raises(ValueError, match="share"):
        bonus_paid_by(_bonus_episodes(), ["threshold", "seed"], share=0.0)


def test_bonus_paid_by_counts_a_share_that_rounding_left_a_hair_short():
    from eecl_lite.report import bonus_paid_by

    episodes = pd.DataFrame({"seed": 0, "step": [500, 1000, 1500], "bonus_sum": [0.7, 0.2, 0.1]})
    assert (0.7 + 0.2) / 1.0 < 0.9  # the running share after two episodes, in floating point
    assert bonus_paid_by(episodes, "seed").to_dict() == {0: 1000}  # a plain column name works as well as a list


def test_bonus_use_averages_each_runs_numbers_over_the_seeds_of_a_value():
    from eecl_lite.report import BONUS_COLUMNS, bonus_use

    out = bonus_use(_bonus_episodes(), "threshold")
    assert out.columns.tolist() == list(BONUS_COLUMNS)
    assert out.loc[1, "novel fraction"] == pytest.approx((750 / 1500 + 1000 / 2000) / 2)
    assert out.loc[1, "bonus collected"] == pytest.approx(10.005) and out.loc[2, "bonus collected"] == 0.0
    assert out.loc[1, "environment reward collected"] == 3.5
    assert out.loc[1, "bonus below 1% for good from step"] == 2000  # only seed 1 got there (0.01 < 1% of 4): the mean is over it alone
    assert np.isnan(out.loc[2, "bonus below 1% for good from step"])  # 0 is not below 1% of 0
    assert out.loc[1, "90% of bonus paid by step"] == 1250 and np.isnan(out.loc[2, "90% of bonus paid by step"])
    assert bonus_use(_bonus_episodes().iloc[:0], "threshold").columns.tolist() == list(BONUS_COLUMNS)


def test_a_quiet_episode_before_a_novel_stretch_does_not_end_the_bonus():
    from eecl_lite.report import bonus_per_run

    # seed 0 pays 10, then almost nothing, then 5 again before it fades for good; seed 1 fades at once and stays faded
    episodes = pd.DataFrame({"seed": [0, 0, 0, 0, 0, 1, 1, 1], "step": [500, 1000, 1500, 2000, 2500, 500, 1000, 1500],
                             "bonus_sum": [10.0, 0.05, 5.0, 0.05, 0.01, 10.0, 0.05, 0.01],
                             "length": 500, "novel_states": 1, "env_return": 0.0})
    assert bonus_per_run(episodes, "seed")["bonus below 1% for good from step"].to_dict() == {0: 2000, 1: 1000}


def test_bonus_per_run_keeps_each_seeds_own_numbers_that_bonus_use_averages():
    from eecl_lite.report import BONUS_COLUMNS, bonus_per_run, bonus_use

    runs = bonus_per_run(_bonus_episodes(), ["threshold", "seed"])
    assert runs.columns.tolist() == list(BONUS_COLUMNS)
    paid = runs["90% of bonus paid by step"]
    assert paid[(1, 0)] == 1000 and paid[(1, 1)] == 1500 and np.isnan(paid[(2, 0)])  # value 2 paid nothing
    assert runs.loc[(1, 0), "novel fraction"] == pytest.approx(750 / 1500)
    assert runs.loc[(1, 1), "bonus collected"] == pytest.approx(10.01) and runs.loc[(2, 0), "bonus collected"] == 0.0
    one = bonus_per_run(_bonus_episodes().query("threshold == 1"), "seed")  # a single column names the runs as well
    assert one.index.name == "seed" and one["90% of bonus paid by step"].to_dict() == {0: 1000, 1: 1500}
    for by in ("seed", ["threshold", "seed"]):  # no episodes: the same shape, no rows, so a caller can group it
        empty = bonus_per_run(_bonus_episodes().iloc[:0], by)
        assert empty.columns.tolist() == list(BONUS_COLUMNS) and empty.empty and list(empty.index.names) == ([by] if by == "seed" else by)
    assert bonus_use(_bonus_episodes().iloc[:0], "threshold").empty


def test_knob_text_writes_every_grid_value_so_it_reads_back_exactly():
    from eecl_lite.experiments import GRIDS, STUDY_GRIDS
    from eecl_lite.report import knob_text

    values = [v for grid in (*GRIDS.values(), *STUDY_GRIDS.values()) for v in grid]
    assert all(float(knob_text(v)) == v for v in values)
    assert knob_text(0.999499) == "0.999499" and knob_text(2.4) == "2.4" and knob_text(1.0) == "1"


def test_tests_text_prints_an_ablations_tests_narrow_with_a_dash_where_none_is_computable():
    from eecl_lite.report import KNOB_SYMBOLS, holm_family, tests_text

    family = holm_family({"a": ([10.0, 20.0, 30.0], [5.0, 12.0, 31.0]), "b": ([10.0], [12.0])})
    family.insert(0, "value", [0.999499, 0.991027])
    text = tests_text(family, "reward_decay")
    assert text.columns.tolist() == ["γ_e (b)", "pairs", "Δ IQM", "95% CI", "p", "Holm p", "MDE", "P(b>a)", "verdict"]
    assert text["γ_e (b)"].tolist() == ["0.999499", "0.991027"] and text["pairs"].tolist() == [3, 1]
    first = family.iloc[0]
    assert text.loc[0, "Δ IQM"] == f"{first['diff']:+.1f}" and text.loc[0, "Holm p"] == f"{first['p_holm']:.3f}"
    assert text.loc[0, "95% CI"] == f"[{first['ci_low']:.1f}, {first['ci_high']:.1f}]"
    assert text.loc[0, "MDE"] == f"{first['mde']:.1f}" and text.loc[0, "P(b>a)"] == f"{first['p_improvement']:.2f}"
    assert text.loc[1, ["Δ IQM", "95% CI", "p", "Holm p", "MDE", "P(b>a)"]].tolist() == ["-"] * 6 and text.loc[1, "verdict"] == "not yet tested"
    # the widest numbers a Lift return difference can print (an MDE of 2 pairs at 0.05/6: 69 × a spread of at most 707), on every
    # knob's page: within a code cell's 86 characters
    worst = family.assign(value=[0.999499, 0.991027], diff=[-234.5, 0.0], ci_low=[-345.6, 0.0], ci_high=[-123.4, 0.0], mde=[48953.1, 0.0])
    for knob in KNOB_SYMBOLS:
        assert max(map(len, tests_text(worst, knob).to_string(index=False).splitlines())) <= 86, knob


def test_common_steps_keeps_only_the_steps_every_seed_of_a_method_has_reached():
    from eecl_lite.report import common_steps

    frame = pd.DataFrame({"method": ["td3"] * 5 + ["eecl"] * 2, "seed": [0, 1, 0, 1, 0, 0, 1],
                          "step": [0, 0, 10, 10, 20, 0, 0]})
    assert common_steps(frame).tolist() == [True, True, True, True, False, True, True]


def test_paired_verdict_needs_the_interval_clear_of_zero_and_knows_which_way_is_better():
    from eecl_lite.report import paired_verdict

    a, b = [10.0, 20.0, 30.0, 40.0, 50.0], [20.0, 31.0, 39.0, 52.0, 60.0]
    assert paired_verdict(a, b)["verdict"] == "better" and not paired_verdict(a, b)["provisional"]
    assert paired_verdict(b, a)["verdict"] == "worse"
    assert paired_verdict(b, a, higher_is_better=False)["verdict"] == "better"  # fewer steps to a level
    mixed = paired_verdict([10.0, 20.0], [15.0, 12.0])
    assert mixed["verdict"] == "inconclusive" and mixed["provisional"]


def test_paired_verdict_gives_each_methods_iqm_over_the_pairs_it_compared():
    from eecl_lite.report import paired_verdict

    v = paired_verdict([10.0, 20.0, np.nan, 1000.0], [12.0, 25.0, 30.0, np.nan])  # only the first two pairs have both scores
    assert v["pairs"] == 2 and v["iqm_a"] == 15.0 and v["iqm_b"] == 18.5 and v["diff"] == pytest.approx(3.5)


def test_two_or_three_pairs_are_described_never_given_a_direction_and_the_caution_says_so():
    from eecl_lite.report import few_pairs_caution, paired_verdict

    for a, b in [([10.0, 20.0], [37.4, 86.9]), ([5.0, 9.0, 1.0], [3.0, 2.0, 0.5])]:
        v = paired_verdict(a, b)
        assert v["verdict"] == "inconclusive" and v["provisional"]  # described, not tested (seed_statistics.DESCRIPTIVE_BELOW)
        caution = few_pairs_caution(a, b)
        assert caution.startswith(f"With {len(a)} pairs the numbers are a description") and f"{2 * 0.5 ** len(a):.0%}" in caution
    assert few_pairs_caution([10.0, 20.0], [15.0, 12.0]) == ""  # the pairs disagree
    assert few_pairs_caution([1.0, 2.0, 3.0], [2.0, 3.0, 2.5]) == ""  # three pairs, one against the others
    assert few_pairs_caution([1.0, 2.0], [1.0, 3.0]) == ""  # a pair that did not move
    assert few_pairs_caution([1.0], [2.0]) == ""  # one pair: nothing to say
    assert few_pairs_caution([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [2.0, 3.0, 4.0, 5.0, 6.0, 7.0]) == ""  # six pairs: a sign test reaches 3%
    assert few_pairs_caution([1.0, np.nan, 2.0], [2.0, 5.0, 3.0]).startswith("With 2 pairs")  # a missing score is no pair


def test_five_pairs_get_a_direction_only_where_the_calibrated_paired_test_rejects():
    from eecl_lite.report import few_pairs_caution, paired_verdict
    from eecl_lite.seed_statistics import compare

    td3 = [100.0, 300.0, 50.0, 250.0, 120.0]
    steady = list(np.add(td3, [-10.0, -11.0, -9.5, -10.5, -10.2]))  # a consistent loss: the test rejects
    erratic = list(np.add(td3, [-90.0, -250.0, -1.0, -200.0, -60.0]))  # all one way, but of wildly varying size
    for eecl in (steady, erratic):
        v, c = paired_verdict(td3, eecl), compare(td3, eecl, paired=True, statistic="iqm")
        assert (v["verdict"] == "worse") == c.rejects and (v["ci_high"] < 0) == (c.p_value < 0.05)
        assert few_pairs_caution(td3, eecl).startswith("All 5 pairs moved the same way") and "6% of such experiments" in few_pairs_caution(td3, eecl)
    assert paired_verdict(td3, steady)["verdict"] == "worse"
    assert paired_verdict(td3, erratic)["verdict"] == "inconclusive"  # all five one way, yet the calibrated test does not reject
    assert few_pairs_caution(td3[:4], list(np.add(td3[:4], 1.0))).startswith("With 4 pairs")  # 12%: still cannot reach 5%
    assert few_pairs_caution(td3, [99.0, 290.0, 51.0, 240.0, 110.0]) == ""  # one pair rose: no caution


def test_a_verdict_in_a_family_of_tests_decides_on_holms_adjusted_p():
    from eecl_lite.report import verdict

    result = {"diff": 5.0, "ci_low": 1.0, "ci_high": 9.0, "p_welch": 0.02, "n_a": 3, "n_b": 3}
    assert "higher by 5" in verdict(result, "x")
    adjusted = verdict({**result, "p_holm": 0.08}, "x")
    assert "no detectable difference" in adjusted and "Holm-adjusted Welch p = 0.08" in adjusted


def test_the_secondary_family_is_holm_corrected_together_and_skips_what_cannot_be_tested():
    from eecl_lite.report import holm, holm_family

    rng = np.random.default_rng(0)
    a = rng.normal(100, 5, 5)
    clear = a + 30 + rng.normal(0, 1, 5)  # a large, consistent gain
    faint = a + rng.normal(3, 5, 5)
    table = holm_family({"clear": (a, clear), "faint": (a, faint), "lonely": ([1.0], [2.0])}).set_index("comparison")
    assert table.loc["clear", "verdict"] == "b higher" and table.loc["faint", "verdict"] == "inconclusive"
    assert table.loc["lonely", "verdict"].startswith("not tested") and np.isnan(table.loc["lonely", "p_holm"])
    tested = table.dropna(subset=["p"])
    assert np.allclose(tested["p_holm"], holm([*tested["p"], 1.0])[:2])  # one family of all three, the untested at p = 1
    assert (tested["p_holm"] >= tested["p"]).all()
    lower = holm_family({"x": (clear, a)})
    assert lower["verdict"].iloc[0] == "b lower" and lower["diff"].iloc[0] < 0


def test_each_test_of_a_family_states_the_smallest_difference_it_detects_at_holms_first_level():
    from eecl_lite.report import holm_family, paired_min_detectable_effect

    a, b = np.array([10.0, 20.0, 30.0]), np.array([14.0, 21.0, 39.0])
    table = holm_family({"x": (a, b), "y": (a, a), "lonely": ([1.0], [2.0])}).set_index("comparison")
    assert table.loc["x", "mde"] == pytest.approx(paired_min_detectable_effect(np.std(b - a, ddof=1), 3, 0.05 / 3))
    assert table.loc["y", "mde"] == 0.0 and np.isnan(table.loc["lonely", "mde"])  # pairs without spread; no test, no MDE
    alone = holm_family({"x": (a, b)})  # a family of one asks the full alpha: a smaller MDE
    assert alone["mde"].iloc[0] == pytest.approx(paired_min_detectable_effect(np.std(b - a, ddof=1), 3, 0.05))
    assert alone["mde"].iloc[0] < table.loc["x", "mde"]


def test_the_paired_t_test_p_skips_missing_pairs_and_has_nothing_to_test_without_differences():
    from scipy import stats

    from eecl_lite.report import paired_t_p

    a, b = [10.0, 20.0, 30.0, np.nan], [14.0, 21.0, 39.0, 50.0]
    assert paired_t_p(a, b) == pytest.approx(stats.ttest_rel(b[:3], a[:3]).pvalue)  # the pair without a score is left out
    assert paired_t_p(a, a) == 1.0 and np.isnan(paired_t_p([1.0], [2.0]))


def test_each_test_of_a_family_states_its_probability_of_improvement_and_none_without_a_test():
    from eecl_lite.report import holm_family

    a, b = np.array([10.0, 20.0, 30.0]), np.array([14.0, 21.0, 39.0])
    table = holm_family({"x": (a, b), "tie": (a, a), "lonely": ([1.0], [2.0])}).set_index("comparison")
    # 9 run-against-run pairs: b's 14 beats 10; 21 beats 10, 20; 39 beats all three
    assert table.loc["x", "p_improvement"] == pytest.approx(6 / 9)
    assert table.loc["tie", "p_improvement"] == pytest.approx(0.5)  # 3 ties count half, 3 wins, 3 losses
    assert np.isnan(table.loc["lonely", "p_improvement"])


def test_the_family_says_what_few_pairs_that_all_moved_one_way_can_say():
    from eecl_lite.report import few_pairs_caution, holm_family

    a, b = [50.0, 80.0], [20.0, 70.0]  # both pairs fell, by 30 and 10: the interval is [-30, -10], the t-test weak
    table = holm_family({"two pairs, same way": (a, b), "two pairs, both ways": (a, [60.0, 70.0])}).set_index("comparison")
    assert table.loc["two pairs, same way", "verdict"] == "descriptive"
    assert table.loc["two pairs, same way", "caution"] == few_pairs_caution(a, b) != ""
    assert table.loc["two pairs, both ways", "caution"] == ""  # one rose, one fell: nothing to explain


def _evals(scores: dict[str, dict[int, float]], step: int = 500) -> pd.DataFrame:
    return pd.DataFrame([{"method": m, "seed": s, "step": step, "return_mean": v} for m, by in scores.items() for s, v in by.items()])


def test_the_primary_comparison_pairs_seeds_and_names_a_direction_only_when_the_interval_excludes_zero():
    from eecl_lite.report import iqm, primary_comparison
    from eecl_lite.seed_statistics import compare

    td3 = {0: 10.0, 1: 20.0, 2: 30.0, 3: 40.0, 4: 50.0}
    better = {s: v + 100 + s for s, v in td3.items()} | {7: 999.0}  # seed 7 has no TD3 run: not paired
    result = primary_comparison(_evals({"td3": td3, "eecl": better}), 500)
    assert result.seeds == (0, 1, 2, 3, 4) and result.direction == "EECL helps"
    assert result.diff == iqm([better[s] for s in td3]) - iqm(list(td3.values()))
    registered = compare(list(td3.values()), [better[s] for s in td3], paired=False, statistic="iqm")  # the plan's unpaired interval
    assert (result.ci_low, result.ci_high) == (registered.low, registered.high) and result.method == registered.method
    assert result.verdict("passed", 200).text == "EECL helps" and result.verdict("passed", 200).claim == "supported"
    assert result.verdict(None, 200).text.startswith("No verdict (an early view)") and result.verdict(None, 200).decided is None
    moved = result.verdict("failed", 200)  # a headline moved past the first budget states the failed gate beside it
    assert moved.text.startswith("EECL helps, on a TD3 that failed the learning gate at 500 steps") and moved.decided == "EECL helps"
    assert moved.claim == "supported, on a TD3 that failed the learning gate at 500 steps"
    planned = result.verdict("failed", 500)
    assert "failed" in planned.text and planned.text.startswith("No verdict yet") and planned.claim == "not decided yet"
    four = primary_comparison(_evals({"td3": td3, "eecl": {s: better[s] for s in range(4)}}), 500)
    assert "the plan asks for 5 seed pairs, not 4" in four.verdict("passed", 200).text and four.verdict("passed", 200).decided is None
    assert "a description, not a test" in four.sentence("x", "y") and "SAC" not in four.sentence("x", "y")
    mixed = primary_comparison(_evals({"td3": td3, "eecl": {0: 15.0, 1: 12.0, 2: 35.0, 3: 33.0, 4: 58.0}}), 500)
    assert mixed.direction == "inconclusive" and mixed.verdict("passed", 200).text == "Inconclusive"
    said = mixed.sentence("x", "y")  # the probability of improvement over the seed pairs (seeds 0, 2 and 4 rose), as the plan says
    assert "P(TD3+EECL > TD3) = 0.60 over the 5 seed pairs (TD3+EECL scores higher on 3 of them)" in said
    assert "the two methods' seed-to-seed spreads" in said
    assert mixed.verdict("passed", 200).claim == "not shown"
    worse = primary_comparison(_evals({"eecl": td3, "td3": better}), 500)
    assert worse.direction == "EECL hurts" and worse.diff < 0 and worse.verdict("passed", 200).claim == "contradicted"
    undecided = four.verdict("undecided", 200).text
    assert "not 4" in undecided and "the learning gate at 500 steps is not decided yet" in undecided
    at_anchor = primary_comparison(_evals({"td3": td3, "eecl": better}, step=500_000), 500_000)
    assert "SAC benchmark averages 331 at 500,000 steps" in at_anchor.sentence("x", "y")
    assert primary_comparison(_evals({"td3": td3, "eecl": {0: 1.0}}), 500) is None  # one pair: nothing to compare
    gap = primary_comparison(_evals({"td3": td3, "eecl": better | {4: float("nan")}}), 500)  # a NaN score is no pair
    assert gap.seeds == (0, 1, 2, 3) and np.isfinite([gap.mde, gap.p_improvement]).all()
    assert primary_comparison(_evals({"td3": td3, "eecl": better}), 400) is None  # no evaluation at that step


def test_the_primary_comparison_refuses_two_runs_of_a_method_on_one_seed():
    from eecl_lite.report import primary_comparison

    twice = pd.concat([_evals({"td3": {0: 1.0, 1: 2.0}, "eecl": {0: 1.0, 1: 2.0}}), _evals({"td3": {0: 5.0}})])
    with pytest.raises(ValueError, match=r"primary_comparison at step 500: more than one run per seed for one method \(td3 seed 0\)"):
        primary_comparison(twice, 500)


def test_pairing_by_seed_refuses_two_runs_of_one_kind_on_one_seed_and_names_the_kind():
    from eecl_lite.report import scores_by_seed

    at = pd.DataFrame({"kind": ["td3", "td3", "eecl", "eecl"], "seed": [0, 1, 0, 0], "return_mean": [1.0, 2.0, 3.0, 4.0]})
    with pytest.raises(ValueError, match=r"secondary_family: more than one run per seed for one kind \(eecl seed 0\)"):
        scores_by_seed(at, "kind", "secondary_family")
    by = scores_by_seed(at.iloc[:3], "kind", "secondary_family")
    assert by["td3"].to_dict() == {0: 1.0, 1: 2.0} and by["eecl"].to_dict() == {0: 3.0}
    final = scores_by_seed(at.iloc[:3].assign(final=[5.0, 6.0, 7.0]), "kind", "chapter 4", score="final")
    assert final["td3"].to_dict() == {0: 5.0, 1: 6.0} and final["eecl"].to_dict() == {0: 7.0}


def test_a_results_page_names_the_cpu_types_that_trained_its_runs(tmp_path):
    import json

    from eecl_lite import RunConfig
    from eecl_lite.report import page_note
    from eecl_lite.store import trained_on

    runs = [RunConfig(env="Lift", method="td3", seed=s) for s in range(4)]
    for c, machine in zip(runs, ["Linux x86_64, Intel(R) Xeon(R) Processor, 2 cores", "Linux x86_64, AMD EPYC, 2 cores",
                                 "Linux x86_64, AMD EPYC, 4 cores"]):  # fmt: skip
        (tmp_path / c.run_id()).mkdir()
        (tmp_path / c.run_id() / "config.json").write_text(json.dumps({"config": c.to_dict(), "provenance": {"machine": machine}}))
    assert trained_on(runs[0], tmp_path) == "x86_64, Intel(R) Xeon(R) Processor" and trained_on(runs[3], tmp_path) is None
    moved = RunConfig(env="Lift", method="eecl", seed=0)  # resumed on another CPU type: its sittings say so
    (tmp_path / moved.run_id()).mkdir()
    (tmp_path / moved.run_id() / "config.json").write_text("{torn")
    (tmp_path / moved.run_id() / "progress.json").write_text(json.dumps({"sittings": [
        {"machine": "Linux x86_64, Intel(R) Xeon(R) Processor, 2 cores"}, {"machine": "Linux x86_64, AMD EPYC, 2 cores"}]}))
    assert trained_on(moved, tmp_path) == "x86_64, Intel(R) Xeon(R) Processor then x86_64, AMD EPYC"
    note = page_note(runs, tmp_path, "study", provenance=True)
    assert "Trained on" not in page_note(runs, tmp_path, "study")  # said once, on the page where results begin
    assert "0 of 4 runs finished" in note
    assert "Trained on x86_64, AMD EPYC (2 runs); x86_64, Intel(R) Xeon(R) Processor (1 run)." in note  # cores do not matter
    assert "Trained on" not in page_note(runs[3:], tmp_path, "study", provenance=True)  # not started: nothing to name
    assert "4 with no evaluation past step 0" in note


def test_page_note_says_the_step_each_unfinished_run_has_logged(tmp_path):
    import json

    from eecl_lite import RunConfig
    from eecl_lite.report import page_note

    runs = [RunConfig(env="Lift", method="td3", seed=s, total_steps=500_000) for s in range(3)]
    (tmp_path / runs[0].run_id()).mkdir()
    (tmp_path / runs[0].run_id() / "evals.csv").write_text("step,return_mean\n0,1.0\n20000,5.0\n")
    (tmp_path / runs[1].run_id()).mkdir()
    (tmp_path / runs[1].run_id() / "result.json").write_text(json.dumps({"steps": 500_000}))
    note = page_note(runs, tmp_path, "study")
    assert "1 of 3 runs finished" in note
    assert "TD3 seed 0 to 20,000 (their" in note and "seed 1 to" not in note  # the finished one is not listed
    assert "1 with no evaluation past step 0" in note
    (tmp_path / runs[0].run_id() / "failed.json").write_text("{}")  # a diverged run is not still training
    assert "TD3 seed 0 to 20,000 (failed there)" in page_note(runs, tmp_path, "study")


def test_a_runs_cpu_type_is_read_from_its_own_field_and_from_older_machine_lines(tmp_path):
    import json

    from eecl_lite import RunConfig
    from eecl_lite.run_folder import cpu_type, provenance, recorded_cpu_type
    from eecl_lite.store import trained_on

    assert provenance()["cpu_type"] == cpu_type()
    assert recorded_cpu_type({"cpu_type": "arm64, Some CPU, with commas", "machine": "Linux x86_64, Other, 2 cores"}) == "arm64, Some CPU, with commas"
    assert recorded_cpu_type({"machine": "Linux x86_64, AMD EPYC, 2 cores"}) == "x86_64, AMD EPYC"
    assert recorded_cpu_type({}) is None
    run = RunConfig(env="Lift", method="td3", seed=0)
    (tmp_path / run.run_id()).mkdir()
    (tmp_path / run.run_id() / "progress.json").write_text(json.dumps({"sittings": [
        {"machine": "Linux x86_64, AMD EPYC, 2 cores"}, {"machine": "Linux x86_64, AMD EPYC, 4 cores", "cpu_type": "x86_64, AMD EPYC"}]}))
    assert trained_on(run, tmp_path) == "x86_64, AMD EPYC"  # one type, whichever way each sitting recorded it


def test_a_replay_must_match_on_the_cpu_type_that_trained_the_run_and_names_both_types_elsewhere(tmp_path):
    import json

    from eecl_lite import RunConfig
    from eecl_lite.report import replay_match
    from eecl_lite.run_folder import cpu_type

    here, there = RunConfig(env="Lift", method="td3", seed=0), RunConfig(env="Lift", method="td3", seed=1)
    for c, machine in ((here, f"Linux {cpu_type()}, 2 cores"), (there, "Linux x86_64, Some Other CPU, 2 cores")):
        (tmp_path / c.run_id()).mkdir()
        (tmp_path / c.run_id() / "config.json").write_text(json.dumps({"config": c.to_dict(), "provenance": {"machine": machine}}))
    assert replay_match(here, tmp_path, 105.25, 105.25) == "replayed exactly"
    with pytest.raises(RuntimeError, match="on the same CPU type"):
        replay_match(here, tmp_path, 105.04, 105.17)
    said = replay_match(there, tmp_path, 105.04, 105.17)
    assert "return 105.0, not the logged 105.2" in said and "trained on x86_64, Some Other CPU" in said and cpu_type() in said
    close = replay_match(there, tmp_path, 54.3012, 54.3049)  # equal to one decimal: the caption shows where they part
    assert "return 54.301, not the logged 54.305" in close and "not a check" in close


def test_a_runs_label_names_every_knob_it_sets_away_from_the_papers_value():
    from eecl_lite import RunConfig
    from eecl_lite.report import run_label

    base = RunConfig(env="Lift", method="eecl")
    assert run_label(base) == "TD3+EECL (paper)"
    assert run_label(base.replace(method="td3", threshold=2.0)) == "TD3"  # TD3 has no bonus, so no knobs
    assert run_label(base.replace(threshold=1.7)) == "TD3+EECL (paper), ε = 1.7"
    standardised = base.replace(standardize=True, threshold=2.4, reward_decay=0.999499)
    assert run_label(standardised) == "TD3+EECL (paper) on standardised states, ε = 2.4, γ_e = 0.999499"  # written exactly (knob_text)
    assert run_label(base.replace(method="eecl-authors-code", max_exploration_reward=2.25)) == "TD3+EECL (authors' code), r_max = 2.25"


def test_curves_draw_each_seed_and_say_how_many_each_mean_has():
    import matplotlib

    matplotlib.use("Agg")
    from eecl_lite.report import plot_curves

    evals = pd.DataFrame({"method": ["TD3"] * 4 + ["EECL"] * 2, "seed": [0, 0, 1, 1, 0, 0],
                          "step": [0, 10, 0, 10, 0, 10], "return_mean": [0.0, 2.0, 0.0, 4.0, 1.0, 1.0]})
    ax = plot_curves(evals, hue="method")
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["TD3 (2 seeds, mean)", "EECL (1 seed)"]
    assert len(ax.lines) == 2 + 1 + 1  # TD3's two seeds and their mean; EECL's one seed is its own line
    assert ax.lines[2].get_ydata().tolist() == [0.0, 3.0]


def test_overlaid_curves_say_how_many_seeds_each_iqm_has_where_a_run_is_still_training():
    import matplotlib

    matplotlib.use("Agg")
    from eecl_lite.report import plot_overlaid

    evals = pd.DataFrame({"arm": ["A"] * 5 + ["B"] * 4, "seed": [0, 0, 1, 1, 2, 0, 0, 1, 1],
                          "step": [0, 10, 0, 10, 0, 0, 10, 0, 10], "return_mean": [0.0, 2.0, 0.0, 4.0, 1.0, 1.0, 1.0, 3.0, 3.0]})
    ax = plot_overlaid(evals, "arm", {"A": "C0", "B": "C1"})
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["A: IQM of 2-3 seeds", "B: IQM of 2 seeds"]


def test_every_kind_of_run_has_its_own_colour():
    from eecl_lite.config import RunConfig
    from eecl_lite.report import COLORS, run_color

    assert len(set(COLORS.values())) == len(COLORS)
    std = RunConfig(method="eecl").replace(standardize=True, threshold=2.4)
    assert run_color(std) == COLORS["eecl-std"] != run_color(RunConfig(method="eecl")) == COLORS["eecl"]
    assert run_color(std.replace(max_exploration_reward=0.25)) == COLORS["eecl-std"]  # an ablation keeps its kind's colour


def test_the_extension_is_analysed_once_every_added_run_has_ended_and_says_where_it_disagrees():
    from types import SimpleNamespace

    from eecl_lite.report import EXTENSION_WHAT, extension_comparison, primary_comparison

    td3 = {s: 10.0 * (s + 1) for s in range(10)}
    added = [SimpleNamespace(method=m, seed=s, run_id=lambda m=m, s=s: f"Lift-{m}-s{s}") for s in range(5, 10) for m in ("td3", "eecl")]
    better = _evals({"td3": td3, "eecl": {s: v + 100 + s for s, v in td3.items()}})
    waiting, direction = extension_comparison(better, added, added[:9], [], 500, "passed", 200, "inconclusive")
    assert waiting.startswith("**Extension (amendment 2): not analysed yet.** 9 of its 10 runs (seeds 5-9) have finished;")
    assert "IQM" not in waiting and direction is None  # no running look: no number before the last added run has ended
    agreed, direction = extension_comparison(better, added, added, [], 500, "passed", 200, "EECL helps")
    assert agreed == primary_comparison(better, 500).sentence(EXTENSION_WHAT, "EECL helps") and "on 10 paired seeds" in agreed
    assert "disagree" not in agreed and direction == "EECL helps"
    assert "moved the same way" not in agreed  # ten pairs one way happen by chance in 0.2%: no caution
    disagreed, _ = extension_comparison(better, added, added, [], 500, "passed", 200, "inconclusive")
    assert disagreed.endswith("**The two analyses disagree:** the plan's 5 pairs say inconclusive, all 10 pairs say EECL helps. "
                              "The plan's verdict stands; the disagreement is part of the result.")
    # a failed run ends the wait too; its seed pairs with nothing and the paragraph names it
    no_s9 = better[~((better["method"] == "eecl") & (better["seed"] == 9))]
    with_failure, _ = extension_comparison(no_s9, added, added[:9], added[9:], 500, "passed", 200, "EECL helps")
    assert "on 9 paired seeds" in with_failure
    assert "1 of the 10 added runs failed, so its seed is left unpaired: Lift-eecl-s9." in with_failure
    plan_only = _evals({"td3": {s: td3[s] for s in range(5)}, "eecl": {s: td3[s] + 10 for s in range(5)}})
    with pytest.raises(ValueError, match=r"lack a finished added run \(seeds 5-9\)"):
        extension_comparison(plan_only, added, added, [], 500, "passed", 200, "EECL helps")


def test_the_primary_comparison_states_the_paired_interval_beside_the_registered_one_and_when_it_reads_otherwise():
    from eecl_lite.report import primary_comparison
    from eecl_lite.seed_statistics import compare

    td3 = {0: 10.0, 1: 200.0, 2: 30.0, 3: 400.0, 4: 50.0}  # a wide seed-to-seed spread that pairing removes
    eecl = {s: v + 20 + s for s, v in td3.items()}
    result = primary_comparison(_evals({"td3": td3, "eecl": eecl}), 500)
    paired = compare(list(td3.values()), list(eecl.values()), paired=True, statistic="iqm")
    assert result.paired == (paired.low, paired.high) and result.paired[0] > 0 and result.direction == "inconclusive"
    said = result.sentence("x", "y")
    assert "unpaired as the plan registered" in said
    assert f"it is [{paired.low:.1f}, {paired.high:.1f}], which would read EECL helps)" in said
    same = primary_comparison(_evals({"td3": td3, "eecl": {0: 15.0, 1: 150.0, 2: 35.0, 3: 420.0, 4: 40.0}}), 500)
    assert same.direction == "inconclusive" and "which would read" not in same.sentence("x", "y")


def test_an_extension_whose_added_runs_all_failed_is_not_computable_rather_than_an_error():
    from types import SimpleNamespace

    from eecl_lite.report import extension_comparison

    added = [SimpleNamespace(method=m, seed=5, run_id=lambda m=m: f"Lift-{m}-s5") for m in ("td3", "eecl")]
    one_pair = _evals({"td3": {0: 1.0}, "eecl": {0: 2.0}})  # the plan's pairs alone: one, too few to compare
    text, direction = extension_comparison(one_pair, added, [], added, 500, "passed", 200, None)
    assert text.startswith("**Extension (amendment 2), 500 steps: not computable**") and "2 failed (Lift-td3-s5, Lift-eecl-s5)" in text
    assert direction is None
    assert extension_comparison(pd.DataFrame(), added, [], added, 500, "passed", 200, None)[1] is None  # no logs read at all


def test_one_pair_gets_its_difference_and_no_interval():
    from eecl_lite.report import paired_verdict

    v = paired_verdict([1.0], [3.0])
    assert v["diff"] == 2.0 and np.isnan(v["ci_low"]) and v["verdict"] == "inconclusive" and v["pairs"] == 1 and v["provisional"]
    assert paired_verdict([1.0, np.nan], [np.nan, 2.0])["pairs"] == 0  # no pair with both scores


def test_the_mechanism_summary_averages_critics_probes_then_seeds_and_pools_dead_units():
    q = pd.DataFrame({"method": ["td3"] * 4, "seed": [0, 0, 1, 1], "step": [10] * 4, "probe": [0, 1, 0, 1],
                      "q1": [1.0, 3.0, 10.0, 10.0], "q2": [3.0, 5.0, 10.0, 10.0], "mc_return": [5.0, 5.0, 1.0, 1.0]})
    dead = pd.DataFrame({"method": ["td3"] * 6, "seed": [0, 0, 0, 1, 1, 1], "step": [10] * 6, "network": ["actor", "q1", "q2"] * 2,
                         "layer": [1] * 6, "units": [100, 10, 10, 100, 10, 10], "dead": [90, 1, 2, 90, 3, 4]})
    row = mechanism_summary(q, dead).iloc[0]
    assert row["q"] == pytest.approx((3.0 + 10.0) / 2) and row["mc_return"] == pytest.approx(3.0)
    assert row["seeds"] == 2 and row["q_above"] == 1  # seed 0's critics (3.0) stand below its return (5.0), seed 1's above
    assert row["dead"] == pytest.approx(10 / 40)  # the critics' units only, pooled: the actor's dead units do not count


def test_the_mechanism_figure_has_one_legend_below_its_panels_naming_each_arm_drawn_and_both_line_styles():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from eecl_lite.report import plot_mechanism

    q = pd.DataFrame({"arm": ["a", "a", "b"], "step": [10, 20, 10], "q1": [1.0, 2.0, 3.0], "q2": [1.0, 2.0, 3.0], "mc_return": [0.5, 1.0, 0.2]})
    dead = pd.DataFrame({"arm": ["a", "b"], "step": [10, 10], "network": ["q1", "q1"], "dead": [1, 2], "units": [10, 10]})
    axes = plot_mechanism(q, dead, "arm", {"a": "red", "b": "blue", "not logged": "green"})
    fig = axes[0].figure
    assert all(ax.get_legend() is None for ax in axes) and len(fig.legends) == 1  # no legend over the curves
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["a", "b", "left: critics' Q", "left: discounted return that followed"]
    plt.close(fig)


def test_the_mechanism_words_give_each_methods_q_its_return_and_its_seeds_with_q_above_in_one_wording():
    from eecl_lite.report import LABELS, q_against_return

    mech = pd.DataFrame({"method": ["eecl", "td3", "td3"], "step": [100, 100, 50], "q": [31.26, 30.84, 1.0], "mc_return": [9.6, 26.2, 1.0],
                         "q_above": [3, 1, 0], "seeds": [3, 3, 3]})  # fmt: skip
    assert q_against_return(mech, 100) == (f"{LABELS['td3']} 30.8 against 26.2 (Q above it on 1 of 3 seeds); "
                                           f"{LABELS['eecl']} 31.3 against 9.6 (Q above it on 3 of 3 seeds)")  # TD3 first, as the figure
    with pytest.raises(ValueError, match=r"no row at step 75 for any method"):
        q_against_return(mech, 75)
    with pytest.raises(ValueError, match=r"no row at step 50 for eecl"):
        q_against_return(mech, 50, methods=("td3", "eecl"))  # a sentence never names fewer methods than it was asked for
    with pytest.raises(ValueError, match=r"more than one row per method at step 100 \(td3\)"):
        q_against_return(pd.concat([mech, mech.iloc[[1]]]), 100)
