"""The study's runs: radii read off the committed novelty scan, and the runs' shape."""

import pandas as pd
import pytest

from eecl_lite import experiments
from eecl_lite.novelty_scan import radius_at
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


def test_a_profile_field_no_run_config_has_is_refused_by_name(monkeypatch):
    """base_config passes Profile fields to RunConfig by name, so a misspelt one would otherwise
    drop out of every run silently."""
    import dataclasses

    Misspelt = dataclasses.make_dataclass("Misspelt", [("eval_episode", int, dataclasses.field(default=3))], bases=(experiments.Profile,), frozen=True)
    monkeypatch.setitem(experiments.PROFILES, "misspelt", Misspelt(**dataclasses.asdict(experiments.PROFILES["smoke"])))
    with pytest.raises(TypeError, match="eval_episode"):
        experiments.base_config("misspelt")
    assert experiments.base_config("smoke").td3.start_steps == experiments.PROFILES["smoke"].start_steps  # a TD3 field passes too
