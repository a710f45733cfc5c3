"""A run's id hashes only what changes its numbers, in a form that survives the code's changes."""

import dataclasses
import json
from pathlib import Path

import pytest

from eecl_lite import RunConfig
from eecl_lite import config as config_module
from eecl_lite.experiments import study_runs

STORE = Path(__file__).resolve().parent.parent / "data" / "runs"
COMMITTED = sorted(STORE.glob("*/config.json"))
#: The study's first runs, started before later refactors: their ids must never change.
STUDY_IDS = ["Lift-td3-s0-8a89e4d881", "Lift-eecl-s0-769db9b5e9", "Lift-td3-s1-a98a2fe4ef", "Lift-eecl-s1-54f362b642",
             "Lift-decay-only-s0-14eaaf6ea8", "Lift-eecl-s0-d2ef892482", "Lift-eecl-authors-code-s0-e106d5b696"]  # fmt: skip


def test_every_committed_run_keeps_its_id():
    assert len(COMMITTED) >= 28
    for path in COMMITTED:
        meta = json.loads(path.read_text())
        assert RunConfig.from_dict(meta["config"]).run_id() == path.parent.name == meta["run_id"]


def test_study_run_ids_are_pinned():
    assert [c.run_id() for _, c in study_runs()][: len(STUDY_IDS)] == STUDY_IDS


def test_new_field_at_its_neutral_value_leaves_every_id_unchanged(monkeypatch):
    Extended = dataclasses.make_dataclass("Extended", [("new_knob", int, dataclasses.field(default=0))], bases=(RunConfig,), frozen=True)
    monkeypatch.setitem(config_module.ADDED_FIELDS, "new_knob", 0)
    for path in COMMITTED:
        old = RunConfig.from_dict(json.loads(path.read_text())["config"])
        new = Extended(**{f.name: getattr(old, f.name) for f in dataclasses.fields(old)})
        assert new.run_id() == old.run_id()
        assert dataclasses.replace(new, new_knob=1).run_id() != old.run_id()


def test_field_without_identity_rule_is_refused():
    Extended = dataclasses.make_dataclass("Extended", [("unruled", int, dataclasses.field(default=0))], bases=(RunConfig,), frozen=True)
    with pytest.raises(config_module.ConfigError, match="unruled"):
        Extended().run_id()


def test_moving_a_field_between_config_classes_leaves_the_id_unchanged():
    """The identity is a function of the fields by name, not of the class that holds them."""
    for path in COMMITTED[:5]:
        d = json.loads(path.read_text())["config"]
        moved = {k: v for k, v in d.items() if k != "horizon"}
        moved["td3"] = {**d["td3"], "horizon": d["horizon"]}  # as if horizon moved into TD3Config
        eecl_moved = {**d, "eecl": {**d["eecl"], "batch_size": d["td3"]["batch_size"]}, "td3": {k: v for k, v in d["td3"].items() if k != "batch_size"}}
        for variant in (moved, eecl_moved):
            assert RunConfig.from_dict(variant).run_id() == path.parent.name
        flat = RunConfig.from_dict(d).flat()
        assert config_module.canonical_identity(dict(reversed(list(flat.items())))) == RunConfig.from_dict(d).identity()


def test_fields_that_cannot_change_numbers_stay_out_of_the_id():
    c = RunConfig(method="eecl")
    assert c.replace(checkpoint_every=123).run_id() == c.run_id()


def test_fields_that_change_numbers_enter_the_id():
    c = RunConfig(method="eecl")
    for change in ({"torch_threads": 2}, {"observation_set": "robosuite-1.4.0"}, {"standardize": True}, {"probe_thresholds": (0.5,)},
                   {"early_eval_every": 100, "early_eval_until": 1000}, {"state_sample_every": 50}, {"threshold": 0.2}):  # fmt: skip
        assert c.replace(**change).run_id() != c.run_id(), change


def test_knobs_a_method_does_not_read_stay_out_of_its_id():
    td3 = RunConfig(method="td3")
    assert td3.replace(threshold=5.0, standardize=True).run_id() == td3.run_id()
    decay = RunConfig(method="decay-only")
    assert decay.replace(threshold=5.0).run_id() == decay.run_id()
    assert decay.replace(reward_decay=0.99).run_id() != decay.run_id()
