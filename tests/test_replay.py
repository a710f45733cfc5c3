"""Replaying a committed run's prefix with the mechanism logs: the same numbers, and a label if not."""

import json

import pytest

from eecl_lite import RunConfig
from eecl_lite.config import ConfigError
from eecl_lite.replay import MECHANISM_RUNS, ROOT, mechanism_logs, prefix_matches, replay
from eecl_lite.train import train


def test_a_replayed_prefix_matches_the_committed_run_and_adds_the_mechanism_logs(tmp_path):
    config = RunConfig(env="Pendulum-v1", method="eecl", total_steps=800, eval_every=200, eval_episodes=1).replace(
        hidden_sizes=(16, 16), start_steps=100, batch_size=16)
    committed = train(config, tmp_path / "runs")
    record = replay(committed, 400, tmp_path / "replays", mechanism_at=(200, 400))
    assert record["prefix_matches"] and record["of"] == committed.name
    folder = next((tmp_path / "replays").glob("*/replay.json")).parent
    assert (folder / "q_probe.csv").exists() and (folder / "dead_units.csv").exists()
    assert prefix_matches(folder, committed, 400)
    q, dead, state = mechanism_logs(tmp_path / "replays", [committed.name], tmp_path / "runs", until=400)
    assert state.to_dict("records") == [{"method": "eecl", "seed": 0, "of": committed.name, "logged to": 400, "prefix": "matches the committed run"}]
    assert set(q["step"]) == set(dead["step"]) == {200, 400} and set(q["method"]) == {"eecl"}
    lines = (folder / "evals.csv").read_text().splitlines()
    (folder / "evals.csv").write_text("\n".join([lines[0], lines[1].replace(lines[1].split(",")[1], "0.0", 1), *lines[2:]]) + "\n")
    assert not prefix_matches(folder, committed, 400)  # a different number is caught
    with pytest.raises(ConfigError, match="within its budget"):
        replay(committed, 1000, tmp_path / "replays")
    before = sorted(p.name for p in (tmp_path / "replays").iterdir())
    with pytest.raises(ConfigError, match=r"ends at one of its evaluation steps \(every 200\), not at 300"):
        replay(committed, 300, tmp_path / "replays")  # it would evaluate at 300, where the log has no row
    assert sorted(p.name for p in (tmp_path / "replays").iterdir()) == before  # nothing half-written


def test_the_mechanism_replays_are_the_studys_td3_eecl_and_decay_only_seeds_0_to_2():
    seen = set()
    for run_id in MECHANISM_RUNS:
        meta = json.loads((ROOT / "data" / "runs" / run_id / "config.json").read_text())
        config = RunConfig.from_dict(meta["config"])
        assert config.total_steps == 500_000 and config.observation_set == "robosuite-1.4.0" and not config.eecl.standardize
        assert config.method != "eecl" or config.eecl.threshold == 0.1
        seen.add((config.method, config.seed))
    assert seen == {(m, s) for m in ("td3", "eecl", "decay-only") for s in (0, 1, 2)}


def test_a_paused_replay_records_no_verdict_on_the_prefix(tmp_path):
    from eecl_lite import run_folder as rf

    config = RunConfig(env="Pendulum-v1", method="td3", total_steps=400, eval_every=200, eval_episodes=1).replace(
        hidden_sizes=(16, 16), start_steps=100, batch_size=16)
    committed = train(config, tmp_path / "runs")
    (tmp_path / "replays").mkdir()
    (tmp_path / "replays" / rf.PAUSE_FILE).touch()  # a pause before the replay starts
    record = replay(committed, 400, tmp_path / "replays")
    assert record["prefix_matches"] is None and "paused" in record["note"]
    assert not list((tmp_path / "replays").glob("*/replay.json"))
