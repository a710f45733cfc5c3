"""A finished run's final policy evaluated again: the replay checks the log, then a larger sample."""

import json

import pandas as pd
import pytest

from eecl_lite import RunConfig
from eecl_lite.final_eval import CSV, SUMMARY, evaluate_final, main
from eecl_lite.train import train


def _run(tmp_path):
    config = RunConfig(env="Pendulum-v1", method="td3", total_steps=600, eval_every=300, eval_episodes=2).replace(
        hidden_sizes=(16, 16), start_steps=200, batch_size=16)
    return train(config, tmp_path / "store")


def test_the_replay_of_the_logged_final_evaluation_matches_and_the_new_sample_is_written(tmp_path):
    folder = _run(tmp_path)
    summary = evaluate_final(folder, episodes=5)
    assert summary["replay_matches_log"] and summary["note"] == "the logged final evaluation replayed exactly"
    rows = pd.read_csv(folder / CSV)
    assert len(rows) == 5 and list(rows.columns) == ["episode", "return", "length", "success_steps", "longest_success"]
    assert json.loads((folder / SUMMARY).read_text())["return_mean"] == pytest.approx(rows["return"].mean())
    assert (folder / "result.json").exists()  # the run's own logs are untouched: verify still passes
    from eecl_lite.store import verify

    assert verify(RunConfig.from_dict(json.loads((folder / "config.json").read_text())["config"]), tmp_path / "store") == "verified"


def test_an_unfinished_run_is_refused_and_the_command_skips_short_runs(tmp_path, capsys):
    config = RunConfig(env="Pendulum-v1", method="td3", total_steps=600, eval_every=200, eval_episodes=1).replace(hidden_sizes=(8,), start_steps=100)
    folder = train(config, tmp_path / "store", stop_at=200)
    with pytest.raises(FileNotFoundError, match="not finished"):
        evaluate_final(folder)
    assert main([str(tmp_path / "store")]) == 0 and "0 finished run(s)" in capsys.readouterr().out
    train(config, tmp_path / "store")  # now finished, at 600 steps: below the default budget, so still skipped
    assert main([str(tmp_path / "store"), "--episodes", "2"]) == 0 and "0 finished run(s)" in capsys.readouterr().out
    assert not (folder / CSV).exists()
    assert main([str(tmp_path / "store"), "--min-steps", "600", "--episodes", "2"]) == 0
    out = capsys.readouterr().out
    assert "1 finished run(s)" in out and f"{folder.name}: mean return" in out and len(pd.read_csv(folder / CSV)) == 2
    assert "0 finished run(s)" in (main([str(tmp_path / "store"), "--min-steps", "600"]), capsys.readouterr().out)[1]  # done once
