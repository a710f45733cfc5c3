"""The calibrated comparison: its false-rejection rate under the null, its power, its CLI."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from eecl_lite.seed_statistics import compare, iqm, upper_bound, verdicts

#: The study's seed-to-seed spread: its ten TD3 runs' returns at 500k have a coefficient of
#: variation of about 0.55; the simulations use 100 ± 55 (normal) and a lognormal of that CV.
MEAN, SD = 100.0, 55.0
#: Pairs share a seed: half of each score's variance is the seed's, in the paired cells.
SEED_SHARE = 0.5
DATASETS = 2000


def _null_datasets(dist: str, n: int, paired: bool, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """DATASETS null datasets of n scores per method (both methods drawn from one distribution)."""
    shared = rng.normal(size=(DATASETS, 1, n)) if paired else np.zeros((DATASETS, 1, n))
    w = np.sqrt(SEED_SHARE) if paired else 0.0
    z = w * shared + np.sqrt(1 - w**2) * rng.normal(size=(DATASETS, 2, n))
    if dist == "normal":
        x = MEAN + SD * z
    else:
        s = np.sqrt(np.log(1 + (SD / MEAN) ** 2))
        x = MEAN * np.exp(s * z - s**2 / 2)
    return x[:, 0], x[:, 1]


@pytest.mark.parametrize("statistic", ["iqm", "mean"])
@pytest.mark.parametrize("paired", [True, False])
@pytest.mark.parametrize("n", [5, 10])
@pytest.mark.parametrize("dist", ["normal", "lognormal"])
def test_compare_holds_its_level_on_null_data_of_few_seeds(dist: str, n: int, paired: bool, statistic: str) -> None:
    rng = np.random.default_rng([7, n, int(paired), len(dist), len(statistic)])
    a, b = _null_datasets(dist, n, paired, rng)
    results = [compare(x, y, paired=paired, statistic=statistic) for x, y in zip(a, b)]
    excludes_zero = np.mean([r.low > 0 or r.high < 0 for r in results])
    rejects = np.mean([r.p_value < 0.05 for r in results])
    assert excludes_zero <= 0.07, f"{results[0].method}: the 95% interval excludes 0 in {excludes_zero:.1%} of null datasets"
    assert rejects <= 0.07, f"{results[0].method}: p < 0.05 in {rejects:.1%} of null datasets"


@pytest.mark.parametrize("statistic", ["iqm", "mean"])
@pytest.mark.parametrize("paired", [True, False])
def test_compare_detects_a_large_effect_on_ten_seeds(paired: bool, statistic: str) -> None:
    # A level is easy to hold by never rejecting; a difference of two standard deviations must be found.
    rng = np.random.default_rng(11)
    a, b = _null_datasets("normal", 10, paired, rng)
    found = np.mean([compare(x, y + 2 * SD, paired=paired, statistic=statistic).rejects for x, y in zip(a[:500], b[:500])])
    assert found >= 0.6


def test_compare_estimate_is_the_statistic_of_b_minus_that_of_a_and_the_interval_matches_the_test() -> None:
    a, b = [10.0, 50.0, 20.0, 90.0, 40.0], [30.0, 45.0, 80.0, 100.0, 60.0]
    for paired in (True, False):
        c = compare(a, b, paired=paired)
        assert c.estimate == pytest.approx(iqm(b) - iqm(a))
        assert c.low < c.estimate < c.high
        assert (c.low > 0 or c.high < 0) == (c.p_value < 0.05)
    m = compare(a, b, paired=True, statistic="mean")
    assert m.estimate == pytest.approx(np.mean(b) - np.mean(a)) and m.method == "paired t"
    from scipy import stats

    assert m.p_value == pytest.approx(stats.ttest_rel(b, a).pvalue)
    assert compare(a, b, paired=False, statistic="mean").p_value == pytest.approx(stats.ttest_ind(b, a, equal_var=False).pvalue)


def test_compare_says_what_is_wrong_with_bad_input() -> None:
    with pytest.raises(ValueError, match="paired scores need one of each method per seed"):
        compare([1, 2, 3], [1, 2], paired=True)
    with pytest.raises(ValueError, match="statistic must be one of"):
        compare([1, 2, 3], [1, 2, 3], paired=True, statistic="median")
    with pytest.raises(ValueError, match="at least 2 finite scores"):
        compare([1, float("nan")], [1, 2], paired=False)
    with pytest.raises(ValueError, match="alpha"):
        compare([1, 2], [1, 2], paired=False, alpha=1.5)


def test_three_seeds_are_descriptive_and_earn_no_direction_word() -> None:
    c = compare([1.0, 2.0, 3.0], [101.0, 102.0, 103.5], paired=True, statistic="mean")
    assert c.descriptive and not c.rejects
    assert verdicts({"return": c})["return"].word == "inconclusive"


def test_verdicts_give_direction_words_only_where_the_holm_corrected_test_rejects() -> None:
    a = np.array([10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0])
    clear = compare(a, a - 40 + np.linspace(-1, 1, 10), paired=True, statistic="mean")
    weak = compare(a, a + np.array([5, -3, 8, -6, 4, 7, -2, 6, -5, 3.0]), paired=True, statistic="mean")
    v = verdicts({"steps to 100": clear, "return": weak}, words={"steps to 100": ("slower", "faster")})
    assert v["steps to 100"].word == "faster" and v["steps to 100"].conclusive
    assert v["return"].word == "inconclusive" and "leans higher" in v["return"].leaning
    # Holm's step-down over two: the smaller p doubled, the larger kept (it is above the doubled one)
    assert v["steps to 100"].p_holm == pytest.approx(2 * clear.p_value) and v["return"].p_holm == pytest.approx(weak.p_value)


def test_upper_bound_is_the_one_sided_bound() -> None:
    a, b = [10.0, 50.0, 20.0, 90.0, 40.0], [30.0, 45.0, 80.0, 100.0, 60.0]
    assert upper_bound(a, b, paired=True, statistic="mean") == pytest.approx(compare(a, b, paired=True, statistic="mean", alpha=0.10).high)
    assert upper_bound(a, b, paired=True, statistic="mean") < compare(a, b, paired=True, statistic="mean").high


def test_the_command_line_compares_two_csvs_paired_by_seed(tmp_path) -> None:
    (tmp_path / "a.csv").write_text("seed,score\n0,10\n1,50\n2,20\n3,90\n4,40\n")
    (tmp_path / "b.csv").write_text("seed,score\n4,60\n3,100\n2,80\n1,45\n0,30\n")  # another order: matched by seed
    out = subprocess.run([sys.executable, "-m", "eecl_lite.seed_statistics", str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--paired"],
                         capture_output=True, text=True, check=True).stdout  # fmt: skip
    c = compare([10, 50, 20, 90, 40], [30, 45, 80, 100, 60], paired=True)
    assert f"{c.estimate:.4g}" in out and "paired Yuen t" in out
    (tmp_path / "bad.csv").write_text("seed,score\n0,ten\n")
    bad = subprocess.run([sys.executable, "-m", "eecl_lite.seed_statistics", str(tmp_path / "a.csv"), str(tmp_path / "bad.csv")],
                         capture_output=True, text=True)  # fmt: skip
    assert bad.returncode != 0 and "not numbers" in bad.stderr


def test_a_winsorised_spread_of_zero_over_varying_scores_rejects_nothing():
    # Yuen's variance winsorises the extremes away: scores that vary only there leave no spread to test against.
    for paired in (True, False):
        c = compare([0.0, 0.0, 0.0, 0.0, 100.0], [5.0, 5.0, 5.0, 5.0, -100.0], paired=paired)
        assert c.p_value == 1.0 and not c.rejects and c.low == -np.inf and c.high == np.inf
    certain = compare([1.0, 2.0, 3.0, 4.0, 5.0], [3.0, 4.0, 5.0, 6.0, 7.0], paired=True, statistic="mean")  # every pair +2
    assert certain.p_value == 0.0 and certain.low == certain.high == 2.0


def test_the_command_line_refuses_seeds_it_cannot_pair(tmp_path):
    (tmp_path / "a.csv").write_text("seed,score\n0,1\n0,2\n1,3\n")
    (tmp_path / "b.csv").write_text("seed,score\n0,1\n1,2\n1,3\n")
    (tmp_path / "plain.csv").write_text("1\n2\n3\n")
    for b in ("b.csv", "plain.csv"):
        out = subprocess.run([sys.executable, "-m", "eecl_lite.seed_statistics", str(tmp_path / "a.csv"), str(tmp_path / b), "--paired"],
                             capture_output=True, text=True)  # fmt: skip
        assert out.returncode != 0 and ("twice" in out.stderr or "both files or in neither" in out.stderr)
