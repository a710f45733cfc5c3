"""Faults and misuse: each gives one line naming its cause, a documented exit status, no
traceback, and loses nothing already written (README: when things go wrong)."""

import errno
import json
import os
import signal
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest

from eecl_lite import EECL, ConfigError, EECLConfig, RunConfig, TD3Config
from eecl_lite import run_folder as rf
from eecl_lite.cli import build_parser, main
from eecl_lite.store import is_failed, load_evals, verify
from eecl_lite.train import Diverged, train
from tests.conftest import checkpoint_files


def pendulum(method="eecl", **changes):
    base = RunConfig(env="Pendulum-v1", method=method, seed=0, total_steps=800, eval_every=400, eval_episodes=1, checkpoint_every=200)
    return base.replace(hidden_sizes=(32, 32), start_steps=200, batch_size=32, buffer_size=10_000, **changes)


def cli(*flags, out=None, timeout=300):
    cmd = [sys.executable, "-m", "eecl_lite", "train", *flags, "--no-progress"] + (["--out", str(out)] if out else [])
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def logs(folder):
    return {n: (folder / n).read_bytes() for n in ("evals.csv", "episodes.csv", "eval_episodes.csv")}


@pytest.mark.parametrize("flag,value", [
    ("--critic-weight-decay", "inf"), ("--expl-noise", "inf"), ("--policy-noise", "inf"), ("--noise-clip", "nan"),
    ("--threshold", "inf"), ("--max-exploration-reward", "inf"), ("--batch-size", "2.5"), ("--buffer-size", "1e13"),
])  # fmt: skip
def test_bad_value_exits_2_naming_the_field_and_writes_nothing(tmp_path, flag, value):
    out = cli("--env", "Pendulum-v1", flag, value, out=tmp_path)
    assert out.returncode == 2 and flag.lstrip("-").replace("-", "_") in out.stderr.replace("-", "_")
    assert "Traceback" not in out.stderr and not any(tmp_path.iterdir())


def test_buffer_larger_than_memory_is_refused_before_allocating(tmp_path):
    out = cli("--env", "Pendulum-v1", "--buffer-size", "10000000000000", "--total-steps", "10000000000000", out=tmp_path)
    assert out.returncode == 2 and "buffer_size" in out.stderr and "GiB" in out.stderr and "Traceback" not in out.stderr
    assert not any(tmp_path.iterdir())


def test_out_naming_a_file_exits_74_with_one_line(tmp_path):
    target = tmp_path / "a-file"
    target.write_text("x")
    out = cli(*pendulum().to_argv(), out=target)
    assert out.returncode == rf.EXIT_IO and str(target) in out.stderr and "Traceback" not in out.stderr
    assert target.read_text() == "x"


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EACCES])
def test_write_failure_exits_74_leaves_no_tmp_and_the_rerun_resumes_exactly(tmp_path, monkeypatch, capsys, code):
    """A full disk or a denied write in the middle of a run (injected at the rename of a log)."""
    reference = logs(train(pendulum(), tmp_path / "reference"))
    config, store = pendulum(), tmp_path / "store"
    train(config, store, stop_at=400)
    real, calls = rf.commit, {"n": 0}

    def failing(tmp, path):
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(code, os.strerror(code), str(tmp))
        real(tmp, path)

    monkeypatch.setattr(rf, "commit", failing)
    assert main(["train", *config.to_argv(), "--out", str(store), "--no-progress"]) == rf.EXIT_IO
    err = capsys.readouterr().err
    assert os.strerror(code) in err and "Traceback" not in err
    assert not list((store / config.run_id()).glob("*.tmp"))  # the failed write left nothing to fill the disk
    monkeypatch.setattr(rf, "commit", real)
    assert logs(train(config, store)) == reference


class NaNAfter(gym.Wrapper):
    """Pendulum whose observations turn NaN after 300 steps: a stand-in for a diverging simulation."""

    def __init__(self, env):
        super().__init__(env)
        self.t = 0

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(action)
        self.t += 1
        return (obs * np.nan if self.t > 300 else obs), r, term, trunc, info


gym.register("NaNPendulum-v0", entry_point=lambda **kw: NaNAfter(gym.make("Pendulum-v1")))


def test_divergence_stops_the_run_and_records_it_as_failed(tmp_path, capsys):
    config = pendulum(env="NaNPendulum-v0")
    assert main(["train", *config.to_argv(), "--out", str(tmp_path), "--no-progress"]) == rf.EXIT_FAILED
    err = capsys.readouterr().err
    assert "observation is not finite at step 301" in err and "Traceback" not in err
    failed = json.loads((tmp_path / config.run_id() / rf.FAILED).read_text())  # strict JSON
    assert failed["step"] == 300 and failed["last_finite_eval"]["step"] == 0
    assert is_failed(config, tmp_path) and not (tmp_path / config.run_id() / rf.RESULT).exists()
    with pytest.raises(Diverged, match="retry"):
        train(config, tmp_path)
    with pytest.raises(FileNotFoundError):
        load_evals([config], tmp_path)  # never plotted as a result
    assert main(["train", *config.to_argv(), "--out", str(tmp_path), "--no-progress", "--retry-failed"]) == rf.EXIT_FAILED


def test_result_json_is_strict_json(tmp_path):
    folder = train(pendulum(), tmp_path)
    json.loads((folder / rf.RESULT).read_text(), parse_constant=lambda c: pytest.fail(f"bare {c} in result.json"))


@pytest.mark.parametrize("sig,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_at_an_episode_end_and_the_rerun_resumes_exactly(tmp_path, sig, status):
    config = pendulum(total_steps=1400, eval_every=400, checkpoint_every=400)
    reference = logs(train(config, tmp_path / "reference"))
    store = tmp_path / "store"
    proc = subprocess.Popen([sys.executable, "-m", "eecl_lite", "train", *config.to_argv(), "--out", str(store), "--no-progress"],
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    while not checkpoint_files(store, config.run_id()):  # a checkpoint at step 400 of 1400: mid-run
        assert proc.poll() is None
        time.sleep(0.05)
    proc.send_signal(sig)
    assert proc.wait(timeout=120) == status
    err = proc.stderr.read()
    assert "rerun the same command to resume" in err and "Traceback" not in err
    steps = [int(p.stem.removeprefix("checkpoint-")) for p in checkpoint_files(store, config.run_id())]
    # the stop's checkpoint is after the one the signal followed, at the end of an episode (Pendulum's are 200 steps)
    assert max(steps) > 400 and all(s % 200 == 0 for s in steps), steps
    assert cli(*config.to_argv(), out=store).returncode == 0
    assert logs(store / config.run_id()) == reference


def test_garbled_config_json_of_a_half_done_run_is_restored_from_its_checkpoint(tmp_path):
    reference = logs(train(pendulum(), tmp_path / "reference"))
    config, store = pendulum(), tmp_path / "store"
    folder = train(config, store, stop_at=400)
    original = json.loads((folder / rf.CONFIG).read_text())
    (folder / rf.CONFIG).write_text("{garbled")
    out = cli(*config.to_argv(), out=store)
    assert out.returncode == 0 and "restored from the checkpoint" in out.stderr
    assert json.loads((folder / rf.CONFIG).read_text()) == original and logs(folder) == reference


def test_edited_log_of_a_finished_run_is_refused_naming_the_file(tmp_path):
    folder = train(pendulum(), tmp_path)
    assert verify(pendulum(), tmp_path) == "verified"
    evals = pd.read_csv(folder / "evals.csv")
    evals.loc[1, "return_mean"] = 0.0
    evals.to_csv(folder / "evals.csv", index=False)
    with pytest.raises(ValueError, match="evals.csv"):
        load_evals([pendulum()], tmp_path)


def test_runs_committed_before_hashes_are_unverified_not_tampered():
    from pathlib import Path

    store = Path(__file__).resolve().parent.parent / "data" / "runs"
    meta = json.loads(next(p for p in sorted(store.glob("*/result.json")) if "log_sha256" not in p.read_text()).parent.joinpath("config.json").read_text())
    assert verify(RunConfig.from_dict(meta["config"]), store) == "unverified"


def test_bare_train_writes_to_the_scratch_store_not_the_committed_one():
    assert build_parser().parse_args(["train"]).out == "data/scratch"


@pytest.mark.parametrize("make,field", [
    (lambda: TD3Config(hidden_sizes="64"), "hidden_sizes"), (lambda: TD3Config(batch_size=2.5), "batch_size"),
    (lambda: TD3Config(critic_weight_decay=float("inf")), "critic_weight_decay"), (lambda: EECLConfig(threshold=float("inf")), "threshold"),
    (lambda: RunConfig(total_steps=True), "total_steps"), (lambda: RunConfig(probe_thresholds=(float("nan"),)), "probe_thresholds"),
])  # fmt: skip
def test_misuse_of_config_types_is_refused(make, field):
    with pytest.raises(ConfigError, match=field):
        make()


def test_eecl_refuses_batches_and_bad_saved_state():
    memory = EECL(6)
    with pytest.raises(ValueError, match="shape"):
        memory.bonus(np.ones((2, 3)))
    assert memory.bonus(np.ones((1, 6))) == 0.75  # one state given as a row is fine
    with pytest.raises(ValueError, match="NaN"):
        memory.load_state_dict({"states": np.full((1, 6), np.nan), "n_novel": 1})
    for n_novel in (-1, 0):
        with pytest.raises(ValueError, match="n_novel"):
            memory.load_state_dict({"states": np.ones((1, 6)), "n_novel": n_novel})


def test_logs_without_a_checkpoint_are_not_overwritten_silently(tmp_path, monkeypatch):
    config, store = pendulum(), tmp_path / "store"
    folder = train(config, store, stop_at=600)
    before = (folder / "evals.csv").read_bytes()
    from eecl_lite.checkpoints import checkpoint_dir, discard

    discard(checkpoint_dir(store, config.run_id()))  # as on another machine, or after the cache was cleared
    out = cli(*config.to_argv(), out=store)
    assert out.returncode == 2 and "no checkpoint" in out.stderr and "--restart" in out.stderr and "Traceback" not in out.stderr
    assert (folder / "evals.csv").read_bytes() == before
    assert cli(*config.to_argv(), "--restart", out=store).returncode == 0
    assert (folder / "before-restart" / "evals.csv").read_bytes() == before and (folder / "result.json").exists()
    (folder / "result.json").unlink()  # a second loss of the checkpoint: the first restart's logs are kept too
    second = (folder / "evals.csv").read_bytes()
    assert second != before
    assert cli(*config.to_argv(), "--restart", out=store).returncode == 0
    assert (folder / "before-restart" / "evals.csv").read_bytes() == before and (folder / "before-restart-2" / "evals.csv").read_bytes() == second


def test_standardised_states_outside_lift_are_refused():
    with pytest.raises(ConfigError, match="standardi"):
        pendulum(standardize=True)
    with pytest.raises(ConfigError, match="probe_thresholds_std"):
        pendulum(probe_thresholds_std=(1.0,))
