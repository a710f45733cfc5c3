"""Tasks as registered objects: each owns its construction, interpreter, fields and backends."""

import inspect
import sys

import gymnasium as gym
import pandas as pd
import pytest

from eecl_lite import ConfigError, RunConfig, task
from eecl_lite.envs import make_env, run_env
from eecl_lite.store import interpreter
from eecl_lite.tasks.lift_authors import FIELDS
from eecl_lite.train import train


def test_each_run_finds_its_task_from_its_env_and_setting():
    assert {t.name for t in task.registered()} == {"lift", "lift-authors", "gymnasium"}
    assert RunConfig().task().name == "lift"
    assert RunConfig(**FIELDS).task().name == "lift-authors"
    assert RunConfig(env="Pendulum-v1").task().name == "gymnasium"
    assert task.settings() == ("benchmark", "authors")
    with pytest.raises(ConfigError, match=r"setting must be one Pendulum-v1 runs in \(benchmark\)"):
        RunConfig(env="Pendulum-v1", setting="authors")


def test_a_task_says_which_python_runs_it(tmp_path, monkeypatch):
    assert interpreter(RunConfig()) == sys.executable == interpreter(RunConfig(env="Pendulum-v1"))
    other = tmp_path / "python"  # robosuite 1.4.0's own venv, wherever the variable puts it
    other.write_text("")
    monkeypatch.setenv("EECL_LITE_AUTHORS_PYTHON", str(other))
    assert interpreter(RunConfig(**FIELDS)) == str(other)
    monkeypatch.setenv("EECL_LITE_AUTHORS_PYTHON", str(tmp_path / "missing"))
    with pytest.raises(ConfigError, match="make setup-authors"):
        interpreter(RunConfig(**FIELDS))


def test_a_tasks_fields_are_checked_by_its_entry():
    with pytest.raises(ConfigError, match="controller must be one of JOINT_VELOCITY"):
        RunConfig(**{**FIELDS, "controller": "BASIC"})
    with pytest.raises(ConfigError, match="env_backend must be one of robosuite in Lift"):
        RunConfig(**{**FIELDS, "env_backend": "fast"})
    with pytest.raises(ConfigError, match="probe_thresholds_std must be empty for Lift \\(robosuite 1.4.0"):
        RunConfig(**FIELDS, probe_thresholds_std=(1.0,))


def test_the_papers_setting_is_built_only_through_its_task():
    # make_env is the benchmark setting's builder; robosuite 1.4.0's Lift has one way in, its task
    assert "setting" not in inspect.signature(make_env).parameters
    with pytest.raises(ConfigError, match=r"needs robosuite 1\.4\.0, this interpreter .* has 1\.5\.2"):
        run_env(RunConfig(**FIELDS))


def _third_task(monkeypatch, **fields):
    """A third task, registered as its own file would register it: Pendulum under another name."""
    fields = {"robosuite_fields": False, **fields}
    third = task.Task(name="pendulum-again", env="PendulumAgain", setting="benchmark", label="Pendulum, renamed",
                      make=lambda config, render_size=None: gym.make("Pendulum-v1"), **fields)  # fmt: skip
    monkeypatch.setitem(task._REGISTRY, third.name, third)
    return third


def test_a_third_task_is_one_registration_and_trains_through_the_loop(tmp_path, monkeypatch):
    _third_task(monkeypatch)
    config = RunConfig(env="PendulumAgain", method="eecl", total_steps=400, eval_every=200, eval_episodes=1).replace(
        hidden_sizes=(16, 16), start_steps=100, batch_size=16)  # fmt: skip
    assert config.run_id().startswith("PendulumAgain-eecl-s0-")
    evals = pd.read_csv(train(config, tmp_path) / "evals.csv")
    assert evals["step"].tolist() == [0, 200, 400]


def test_the_backend_leaves_a_runs_id_only_where_its_task_proves_the_backends_identical(monkeypatch):
    lift = RunConfig(method="eecl")
    assert lift.run_id() == lift.replace(env_backend="robosuite").run_id()  # proven: tests/test_fast_lift.py
    _third_task(monkeypatch, robosuite_fields=True, observation_sets=("robosuite-1.5.2",), identical_backends=("robosuite",))
    third = RunConfig(env="PendulumAgain")
    assert third.replace(env_backend="fast").run_id() != third.replace(env_backend="robosuite").run_id()
    assert third.replace(env_backend="fast").identity()["added"]["env_backend"] == "fast"
