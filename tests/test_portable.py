"""Portable checkpoints: a paused run moves to a machine without its cache and continues bit for bit."""

import shutil

import numpy as np
import pytest

from eecl_lite import RunConfig
from eecl_lite import portable
from eecl_lite.checkpoints import checkpoint_dir
from eecl_lite.sweep import orphaned_at, pause
from eecl_lite.train import NoCheckpoint, train
from tests.conftest import checkpoint_files

LOGS = ("evals.csv", "episodes.csv", "eval_episodes.csv", "states.npy")


def pendulum(method="eecl", **changes):
    base = RunConfig(env="Pendulum-v1", method=method, seed=0, total_steps=1000, eval_every=200, eval_episodes=1, checkpoint_every=200)
    return base.replace(**{"hidden_sizes": (32, 32), "start_steps": 200, "batch_size": 32, "buffer_size": 10_000, "state_sample_every": 10, **changes})


def logs(folder):
    return {n: (folder / n).read_bytes() for n in LOGS}


def move_to_a_new_machine(store, config):
    """What a replaced machine keeps: the committed run folder, and no checkpoint cache."""
    shutil.rmtree(checkpoint_dir(store, config.run_id()))


@pytest.mark.parametrize(
    "config",
    [pendulum("td3"), pendulum("eecl", probe_thresholds=(0.1, 0.5)), pendulum("eecl-authors-code"), pendulum("decay-only")],
    ids=["td3", "eecl-with-probes", "eecl-authors-code", "decay-only"],
)  # fmt: skip
def test_a_paused_run_resumes_from_its_portable_checkpoint_to_the_uninterrupted_logs(tmp_path, config):
    reference = logs(train(config, tmp_path / "reference"))
    store = tmp_path / "store"
    folder = train(config, store, stop_at=600)
    [(run_id, step, _)] = portable.pack_store(store)
    assert (run_id, step) == (config.run_id(), 600)
    move_to_a_new_machine(store, config)
    assert orphaned_at(config, store) == 0  # the sweep resumes it, no --restart needed
    assert logs(train(config, store)) == reference
    assert (folder / "result.json").exists() and not portable.exists(folder)  # a finished run drops its record


def test_the_record_holds_actions_not_the_buffer(tmp_path):
    config = pendulum()
    train(config, tmp_path, stop_at=600)
    portable.pack_store(tmp_path)
    record = portable.read(tmp_path / config.run_id())
    assert not {"buffer", "novelty", "probes"} & set(record)
    assert record["portable"]["actions"].shape == (600, 1) and sum(record["portable"]["lengths"]) == 600


def test_pause_packs_every_paused_run_and_keeps_a_record_already_at_that_step(tmp_path, capsys):
    config = pendulum()
    folder = train(config, tmp_path, stop_at=400)
    assert pause(tmp_path) == 0
    assert "portable checkpoint at step 400" in capsys.readouterr().out
    stamp = (folder / portable.RECORD).read_bytes()
    pause(tmp_path)
    assert (folder / portable.RECORD).read_bytes() == stamp  # no new bytes to commit


def test_a_record_whose_replay_differs_is_refused_and_writes_no_checkpoint(tmp_path):
    config = pendulum()
    folder = train(config, tmp_path, stop_at=600)
    portable.pack_store(tmp_path)
    move_to_a_new_machine(tmp_path, config)
    record = portable.read(folder)
    record["portable"]["actions"][300, 0] = np.nextafter(record["portable"]["actions"][300, 0], np.float32(3))  # one ulp
    portable.write(folder, record)
    before = logs(folder)
    with pytest.raises(NoCheckpoint, match="did not reproduce the run's buffer and memories.*--restart"):
        train(config, tmp_path)
    assert not checkpoint_files(tmp_path, config.run_id()) and logs(folder) == before


def test_an_unusable_record_with_restart_trains_from_zero_and_keeps_it_aside(tmp_path):
    config = pendulum()
    reference = logs(train(config, tmp_path / "reference"))
    folder = train(config, tmp_path / "store", stop_at=600)
    portable.pack_store(tmp_path / "store")
    move_to_a_new_machine(tmp_path / "store", config)
    (folder / portable.RECORD).write_bytes(b"garbage")
    with pytest.raises(NoCheckpoint, match="resume.pt is damaged"):
        train(config, tmp_path / "store")
    assert logs(train(config, tmp_path / "store", restart=True)) == reference
    assert (folder / "before-restart" / portable.RECORD).read_bytes() == b"garbage"


def test_a_record_of_another_run_is_refused_by_name(tmp_path):
    a, b = pendulum(seed=0), pendulum(seed=1)
    train(a, tmp_path, stop_at=400)
    train(b, tmp_path, stop_at=400)
    portable.pack_store(tmp_path)
    move_to_a_new_machine(tmp_path, b)
    shutil.copy(tmp_path / a.run_id() / portable.RECORD, tmp_path / b.run_id() / portable.RECORD)
    with pytest.raises(NoCheckpoint, match=f"belongs to run {a.run_id()}, not {b.run_id()}"):
        train(b, tmp_path)


def test_a_wrapped_buffer_cannot_be_packed(tmp_path):
    config = pendulum(buffer_size=500)
    train(config, tmp_path, stop_at=600)
    with pytest.raises(ValueError, match="it wrapped"):
        portable.pack_store(tmp_path)
    assert not portable.exists(tmp_path / config.run_id())


def test_lift_rebuilds_bit_for_bit_from_its_actions(tmp_path):
    """Real robosuite: the fast backend, float32 observations, standardised EECL and both probes."""
    config = RunConfig(env="Lift", method="eecl", seed=0, total_steps=300, eval_every=100, eval_episodes=1, horizon=50, checkpoint_every=100)
    config = config.replace(hidden_sizes=(32, 32), start_steps=50, batch_size=32, state_sample_every=10, standardize=True, threshold=2.4,
                            probe_thresholds=(0.1,), probe_thresholds_std=(2.4,))  # fmt: skip
    reference = logs(train(config, tmp_path / "reference"))
    store = tmp_path / "store"
    train(config, store, stop_at=150)
    assert [s for _, s, _ in portable.pack_store(store)] == [150]
    move_to_a_new_machine(store, config)
    assert logs(train(config, store)) == reference
