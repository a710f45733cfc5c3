"""Configuration: invalid values fail early naming the field; the CLI exits 2 and writes nothing."""

import subprocess
import sys

import pytest

from eecl_lite import ConfigError, EECLConfig, RunConfig, TD3Config
from eecl_lite.cli import build_parser, config_from_args, config_to_argv
from eecl_lite.config import field_docs


@pytest.mark.parametrize(
    "make,field",
    [
        (lambda: EECLConfig(threshold=-0.1), "threshold"),
        (lambda: EECLConfig(max_states=0), "max_states"),
        (lambda: EECLConfig(reward_decay=0.0), "reward_decay"),
        (lambda: EECLConfig(reward_decay=1.01), "reward_decay"),
        (lambda: TD3Config(batch_size=0), "batch_size"),
        (lambda: TD3Config(tau=0.0), "tau"),
        (lambda: TD3Config(hidden_sizes=()), "hidden_sizes"),
        (lambda: RunConfig(method="ppo"), "method"),
        (lambda: RunConfig(env="NoSuchEnv-v9"), "env"),
        (lambda: RunConfig(total_steps=0), "total_steps"),
        (lambda: RunConfig(eval_every=-5), "eval_every"),
        (lambda: RunConfig(eval_episodes=0), "eval_episodes"),
        (lambda: RunConfig(seed=-1), "seed"),
    ],
)
def test_invalid_value_raises_config_error_naming_the_field(make, field):
    with pytest.raises(ConfigError, match=field):
        make()


def test_run_id_is_stable_and_changes_with_what_is_computed():
    a = RunConfig(method="eecl", seed=1)
    assert a.run_id() == RunConfig(method="eecl", seed=1).run_id()
    assert a.run_id() != a.replace(threshold=0.2).run_id()
    assert a.run_id() != a.replace(seed=2).run_id()
    assert a.run_id() == a.replace(checkpoint_every=7).run_id()  # bookkeeping only
    td3 = RunConfig(method="td3")
    assert td3.run_id() == td3.replace(threshold=0.5).run_id()  # TD3 ignores EECL's knobs


def test_dict_and_argv_round_trips():
    c = RunConfig(env="Pendulum-v1", method="eecl-authors-code", seed=4, reward_shaping=False).replace(hidden_sizes=(32, 16), reward_decay=0.99)
    assert RunConfig.from_dict(c.to_dict()) == c
    assert config_from_args(build_parser().parse_args(["train", *config_to_argv(c)])) == c


def test_from_dict_rejects_unknown_fields():
    with pytest.raises(ConfigError, match="thresold"):
        RunConfig.from_dict({"eecl": {"thresold": 0.1}})


def test_every_field_has_help_text():
    for cls in (TD3Config, EECLConfig, RunConfig):
        docs = field_docs(cls)
        missing = [f for f in cls.__dataclass_fields__ if not docs.get(f)]
        assert not missing, f"{cls.__name__} fields without a docstring: {missing}"


@pytest.mark.parametrize(
    "flags,field",
    [
        (["--threshold", "-1"], "threshold"),
        (["--max-states", "0"], "max_states"),
        (["--reward-decay", "1.5"], "reward_decay"),
        (["--env", "Bogus-v0"], "Bogus-v0"),
        (["--total-steps", "0"], "total_steps"),
        (["--controller", "NOPE"], "controller"),
    ],
)
def test_cli_rejects_bad_config_with_status_2_and_writes_nothing(tmp_path, flags, field):
    out = tmp_path / "store"
    proc = subprocess.run(
        [sys.executable, "-m", "eecl_lite", "train", *flags, "--out", str(out)], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 2, proc.stderr
    assert field in proc.stderr
    assert not out.exists()


def test_cli_help_explains_the_flags():
    proc = subprocess.run([sys.executable, "-m", "eecl_lite", "train", "--help"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0
    for text in ("--method", "eecl-authors-code", "--reward-decay", "Novelty radius", "--total-steps"):
        assert text in proc.stdout


def test_config_rebuilds_itself_from_its_own_flags():
    for c in (RunConfig(), RunConfig(method="eecl", seed=3, reward_shaping=False, probe_thresholds=(0.1, 2.4)).replace(standardize=True),
              RunConfig(env="Pendulum-v1").replace(hidden_sizes=(64, 64))):  # fmt: skip
        assert RunConfig.from_argv(c.to_argv()) == c
    with pytest.raises(ConfigError, match="unknown flag"):
        RunConfig.from_argv(["--no-such-flag", "1"])
