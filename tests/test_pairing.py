"""Pairing by seed: the guard every paired comparison goes through (eecl_lite/pairing.py)."""

import pandas as pd
import pytest

from eecl_lite.pairing import rows_by_seed, scores_by_seed


def test_rows_by_seed_keeps_every_column_of_each_arm_indexed_by_seed():
    table = pd.DataFrame({"arm": ["TD3", "TD3", "EECL"], "seed": [1, 0, 0], "final": [2.0, 1.0, 3.0], "area": [20.0, 10.0, 30.0]})
    by = rows_by_seed(table, "arm", "test")
    assert sorted(by) == ["EECL", "TD3"]
    assert by["TD3"].loc[0, "area"] == 10.0 and by["TD3"].loc[1, "final"] == 2.0 and by["EECL"].index.tolist() == [0]


def test_two_runs_of_one_arm_on_one_seed_are_refused_with_the_caller_the_arm_and_the_seed():
    table = pd.DataFrame({"arm": ["TD3", "TD3", "EECL", "EECL", "EECL"], "seed": [0, 1, 2, 2, 0], "final": [1.0, 2.0, 3.0, 4.0, 5.0]})
    with pytest.raises(ValueError, match=r"^chapter 13: more than one run per seed for one arm \(EECL seed 2\)$"):
        rows_by_seed(table, "arm", "chapter 13")
    with pytest.raises(ValueError, match=r"EECL seed 2"):
        scores_by_seed(table, "arm", "chapter 13", score="final")
    assert scores_by_seed(table.iloc[[0, 1, 4]], "arm", "chapter 13", score="final")["EECL"].to_dict() == {0: 5.0}
