"""The plan's statistics: IQM and a success that a momentary knock does not satisfy."""

import pandas as pd
import pytest

from eecl_lite.report import HELD_STEPS, held_success, iqm


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([0, 1, 2, 3, 4, 5, 6, 100]) == pytest.approx(3.5)
    assert iqm([1.0, 1.0, 1.0, 1.0]) == 1.0


def test_a_momentary_knock_is_not_a_held_success():
    rows = pd.DataFrame({
        "run_id": ["a"] * 3, "step": [0] * 3, "episode": [0, 1, 2], "return": [2.5, 300.0, 5.0], "length": [500] * 3,
        "success_steps": [3, 200, HELD_STEPS - 1], "longest_success": [3, 180, HELD_STEPS - 1],
    })  # fmt: skip
    out = held_success(rows).iloc[0]
    assert out["raw"] == 1.0  # robosuite's criterion counts every one of them
    assert out["held"] == pytest.approx(1 / 3)  # only the lift held for a second counts
