"""Checkpoints outside the work tree: found again by a fresh clone, two kept, damage healed."""

import shutil
import subprocess
import sys

import pytest
import torch

from eecl_lite import RunConfig
from eecl_lite.checkpoints import checkpoint_dir, store_key
from eecl_lite.train import train
from tests.conftest import checkpoint_files


def pendulum(**changes):
    base = RunConfig(env="Pendulum-v1", method="eecl", seed=0, total_steps=1000, eval_every=200, eval_episodes=1, checkpoint_every=200)
    return base.replace(hidden_sizes=(32, 32), start_steps=200, batch_size=32, buffer_size=10_000, **changes)


def logs(folder):
    return {n: (folder / n).read_bytes() for n in ("evals.csv", "episodes.csv", "eval_episodes.csv")}


@pytest.fixture
def reference(tmp_path):
    return logs(train(pendulum(), tmp_path / "reference"))


def test_checkpoints_live_outside_the_store_and_the_last_two_are_kept(tmp_path):
    store = tmp_path / "store"
    folder = train(pendulum(), store, stop_at=800)
    assert not (folder / "result.json").exists() and not list(folder.glob("*.pt"))
    assert [p.name for p in checkpoint_files(store, pendulum().run_id())] == ["checkpoint-600.pt", "checkpoint-800.pt"]


def test_fresh_clone_on_the_same_machine_resumes_from_the_checkpoint_directory(tmp_path, reference):
    """Two clones of one repository: the second resumes what the first checkpointed."""
    first, second = tmp_path / "clone1", tmp_path / "clone2"
    for clone in (first, second):
        subprocess.run(["git", "init", "-q", str(clone)], check=True)
    assert store_key(first / "data" / "runs") == store_key(second / "data" / "runs") == "data-runs"
    config = pendulum()
    folder = train(config, first / "data" / "runs", stop_at=600)
    shutil.copytree(folder, second / "data" / "runs" / folder.name)  # what a commit carries: the logs
    (second / "data" / "runs" / folder.name / "config.json").unlink()  # even without config.json
    resumed = train(config, second / "data" / "runs")
    assert logs(resumed) == reference
    assert (resumed / "config.json").exists()
    assert not checkpoint_dir(second / "data" / "runs", config.run_id()).exists()  # a finished run's are removed


def test_checkpoint_in_the_run_folder_is_adopted_once_and_moved(tmp_path, reference):
    store = tmp_path / "store"
    config = pendulum()
    folder = train(config, store, stop_at=400)
    newest = checkpoint_files(store, config.run_id())[-1]
    shutil.move(str(newest), folder / "checkpoint.pt")  # where earlier versions kept it
    for older in checkpoint_files(store, config.run_id()):
        older.unlink()
    assert logs(train(config, store)) == reference
    assert not (folder / "checkpoint.pt").exists()


@pytest.mark.parametrize("damage", [b"", b"garbage" * 10, "truncate"])
def test_damaged_checkpoint_is_set_aside_and_the_previous_one_resumes(tmp_path, reference, damage, capfd):
    store = tmp_path / "store"
    config = pendulum()
    train(config, store, stop_at=600)
    newest = checkpoint_files(store, config.run_id())[-1]
    data = newest.read_bytes()
    newest.write_bytes(data[: len(data) // 2] if damage == "truncate" else damage)
    train(config, store, stop_at=600)  # resumes from step 400, the previous checkpoint
    err = capfd.readouterr().err
    assert str(newest) in err and "damaged" in err and "restarts from step 0" not in err
    assert newest.with_name(newest.name + ".damaged").exists()
    folder = train(config, store)
    assert logs(folder) == reference
    import json

    # the second sitting began at the previous checkpoint (400), not at step 0: a restart would give the same logs
    assert [s["from_step"] for s in json.loads((folder / "result.json").read_text())["sittings"]] == [0, 400, 600]


def test_every_checkpoint_damaged_restarts_from_zero_saying_so(tmp_path, reference, capfd):
    store = tmp_path / "store"
    config = pendulum()
    train(config, store, stop_at=600)
    for path in checkpoint_files(store, config.run_id()):
        path.write_bytes(b"")
    assert logs(train(config, store)) == reference
    assert "restarts from step 0" in capfd.readouterr().err


def test_cli_resume_with_a_damaged_checkpoint_prints_no_traceback(tmp_path):
    store = tmp_path / "store"
    config = pendulum()
    train(config, store, stop_at=600)
    checkpoint_files(store, config.run_id())[-1].write_bytes(b"not a checkpoint")
    out = subprocess.run([sys.executable, "-m", "eecl_lite", "train", *config.to_argv(), "--out", str(store), "--no-progress"],
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert out.returncode == 0 and "Traceback" not in out.stderr and "damaged" in out.stderr


def test_checkpoint_holds_the_config_json(tmp_path):
    store = tmp_path / "store"
    train(pendulum(), store, stop_at=400)
    import json

    state = torch.load(checkpoint_files(store, pendulum().run_id())[-1], weights_only=False)
    written = json.loads((store / pendulum().run_id() / "config.json").read_text())
    assert state["meta"]["run_id"] == pendulum().run_id()
    assert {k: state["meta"][k] for k in ("run_id", "command", "algorithm_version")} == {k: written[k] for k in ("run_id", "command", "algorithm_version")}
    # the checkpoint keeps the config's identity, config.json every field: the same run either way
    assert RunConfig.from_dict(state["meta"]["config"]) == RunConfig.from_dict(written["config"]) == pendulum()


def test_every_sitting_that_trained_a_run_is_recorded(tmp_path):
    import json

    store = tmp_path / "store"
    train(pendulum(), store, stop_at=400)
    folder = train(pendulum(env_backend="robosuite"), store)  # same run: the backend is not part of its id
    sittings = json.loads((folder / "result.json").read_text())["sittings"]
    assert [s["from_step"] for s in sittings] == [0, 400]
    assert [s["env_backend"] for s in sittings] == ["fast", "robosuite"]


def test_an_unfinished_run_commits_its_cost_so_far_and_a_finished_one_its_result(tmp_path):
    """progress.json (step, wall seconds, phase timers, sittings) is rewritten at each checkpoint,
    so a study chapter can state the cost of runs still training; result.json replaces it."""
    import json

    from eecl_lite import RunConfig
    from eecl_lite.train import train

    config = RunConfig(env="Pendulum-v1", method="td3", total_steps=600, eval_every=200, eval_episodes=1,
                       checkpoint_every=200).replace(start_steps=100, hidden_sizes=(8,), batch_size=8)  # fmt: skip
    folder = train(config, tmp_path / "runs", stop_at=400, checkpoint_root=tmp_path / "ckpt")
    progress = json.loads((folder / "progress.json").read_text())
    assert progress["step"] == 400 and progress["wall_s"] > 0 and progress["time_s"]["update"] > 0
    assert progress["sittings"][0]["from_step"] == 0
    train(config, tmp_path / "runs", checkpoint_root=tmp_path / "ckpt")
    assert not (folder / "progress.json").exists() and (folder / "result.json").exists()
