"""The forest plot's rows: effects in different units on one axis, in the bonus's favour to the right."""

import matplotlib
import numpy as np
import pandas as pd
import pytest

from eecl_lite.effects import Effect, forest_plot
from eecl_lite.seed_statistics import iqm, trimmed_interval

matplotlib.use("Agg")


def test_scaled_effect_is_percent_of_reference_in_the_bonus_favour():
    higher = Effect("return", "g", -20.0, -50.0, 10.0, 100.0, True, False, 0.3)
    assert higher.scaled() == pytest.approx((-20.0, -50.0, 10.0))
    slower = Effect("steps to 100", "g", 256_000.0, 155_000.0, 356_000.0, 64_000.0, False, True, 0.001)
    x, low, high = slower.scaled()  # more steps is worse: left of zero, interval still ordered
    assert x == pytest.approx(-400.0) and low < high < 0 and high == pytest.approx(-100 * 155_000 / 64_000)


def test_trimmed_interval_covers_the_iqm_at_its_nominal_rate():
    rng = np.random.default_rng(42)
    covered = [lo <= 0.0 <= hi for lo, hi in (trimmed_interval(rng.normal(size=10)) for _ in range(2000))]
    assert 0.92 <= np.mean(covered) <= 0.98
    lo, hi = trimmed_interval([1.0, 2.0, 3.0, 4.0, 50.0])  # winsorised [2, 2, 3, 4, 4]: variance 1, se sqrt(2/3), t(0.975, 2)
    assert iqm([1.0, 2.0, 3.0, 4.0, 50.0]) == 3.0 and (lo, hi) == pytest.approx((3 - 4.302653 * (2 / 3) ** 0.5, 3 + 4.302653 * (2 / 3) ** 0.5))
    assert trimmed_interval([1.0]) == (-np.inf, np.inf)


def test_forest_plot_draws_every_effect_and_marks_those_past_the_axis():
    rows = [Effect("a", "primary comparison", -20.0, -50.0, 10.0, 100.0, True, False, np.nan),
            Effect("b", "post hoc (Holm)", 256_000.0, 155_000.0, 356_000.0, 64_000.0, False, True, 0.001)]
    table = pd.DataFrame([vars(e) | dict(zip(("x", "x_low", "x_high"), e.scaled())) for e in rows])
    ax = forest_plot(table, limit=250.0)
    assert sorted(t.get_text() for t in ax.get_yticklabels()) == ["a", "b"]
    assert any("-400%" in t.get_text() for t in ax.texts)  # the estimate past the axis is printed at its edge
