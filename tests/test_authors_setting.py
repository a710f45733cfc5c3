"""The authors' environment itself (robosuite 1.4.0): run under its own interpreter.

``make test`` runs this file with ``.venv-authors/bin/python`` (``make setup-authors``); under
any other robosuite it skips, since 1.4.0 and 1.5.2 cannot share a process. It checks the
environment against the 42-D set already in the project, pins a short run of each arm of the
paper's-setting plan byte for byte (per CPU type, as ``test_golden`` does), and takes those
runs through the pack -> rebuild -> continue path and a kill -9.

``python -m tests.test_authors_setting --write`` (with that interpreter) records the hashes.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

robosuite = pytest.importorskip("robosuite")
if robosuite.__version__ != "1.4.0":
    pytest.skip(f"the authors' setting runs under robosuite 1.4.0 (make setup-authors), not {robosuite.__version__}", allow_module_level=True)

from eecl_lite import RunConfig, portable  # noqa: E402
from eecl_lite.checkpoints import checkpoint_dir  # noqa: E402
from eecl_lite.envs import OBSERVATION_PARTS, observation_layout, run_env  # noqa: E402
from eecl_lite.paper_setting import ARMS, arm  # noqa: E402
from eecl_lite.run_folder import ALGORITHM_VERSION, LOG_FILES, cpu_type  # noqa: E402
from eecl_lite.train import train  # noqa: E402

GOLDEN = Path(__file__).with_name("golden_authors.json")
#: A short run of each arm of the plan, at the smoke profile's size (learning starts at 150).
RUNS: dict[str, RunConfig] = {name: arm(name, 0, 400, "paper-smoke").replace(checkpoint_every=100) for name in ARMS}


def digests(folder: Path) -> dict[str, str]:
    return {name: hashlib.sha256((folder / name).read_bytes()).hexdigest() for name in LOG_FILES if (folder / name).exists()}


def test_the_authors_lift_has_their_shapes_parts_order_and_seeded_resets():
    config = RunConfig(env="Lift", **{k: v for k, v in arm("TD3", 0, 400, "paper").flat().items() if k in ("setting", "controller", "horizon",
                       "observation_set", "env_backend")})  # fmt: skip
    env = run_env(config)
    assert env.action_space.shape == (8,) and env.observation_space.shape == (42,)
    assert [name for name, _ in observation_layout(env)] == list(OBSERVATION_PARTS["robosuite-1.4.0"])
    raw = env.unwrapped.robosuite_env
    assert (raw.hard_reset, raw.horizon, raw.control_freq, raw.reward_shaping) == (True, 300, 20, True)
    controller = raw.robots[0].controller
    assert type(controller).__name__ == "JointVelocityController"
    low, high = controller.actuator_limits  # robosuite 1.4.0 scales a scalar kp by the actuators' range
    assert np.allclose(controller.kp, 3.0 * (high - low)) and controller.interpolator is None
    assert np.allclose(controller.input_max, 1) and np.allclose(controller.output_max, 0.5)
    np.random.seed(1)
    before = np.random.get_state()[1].copy()
    first, _ = env.reset(seed=123)
    again, _ = env.reset(seed=123)
    other, _ = env.reset(seed=124)
    assert np.array_equal(first, again) and not np.array_equal(first, other)
    assert np.array_equal(np.random.get_state()[1], before)  # the caller's global stream is left as it was
    obs = raw._get_observations(force_update=True)  # after the last reset (seed 124): robosuite's own flat groups, in GymWrapper's order
    assert np.array_equal(other, np.concatenate([obs["object-state"], obs["robot0_proprio-state"]]).astype(np.float32))
    steps, truncated = 0, False
    while not truncated:
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        steps += 1
        assert not terminated and "is_success" in info
    assert steps == 300


def test_the_authors_run_records_which_robosuite_trained_it(tmp_path):
    folder = train(RUNS["TD3"], tmp_path)
    meta = json.loads((folder / "config.json").read_text())
    assert meta["provenance"]["versions"]["robosuite"] == "1.4.0" and meta["config"]["setting"] == "authors"


@pytest.mark.parametrize("name", list(RUNS))
def test_the_authors_short_runs_are_byte_identical(name, tmp_path, monkeypatch):
    recorded = json.loads(GOLDEN.read_text())
    assert recorded["run_ids"][name] == RUNS[name].run_id()
    folder = train(RUNS[name], tmp_path / "store")
    pinned = recorded["hashes"].get(cpu_type())
    if pinned is None:
        monkeypatch.setenv("EECL_LITE_CHECKPOINTS", str(tmp_path / "again-checkpoints"))
        assert digests(folder) == digests(train(RUNS[name], tmp_path / "again"))
        warnings.warn(f"no golden hashes of the authors' setting for {cpu_type()}: only repeatability was checked", stacklevel=1)
        return
    assert recorded["algorithm_version"] == ALGORITHM_VERSION
    assert digests(folder) == pinned[name], f"the logs of the authors' short run {name!r} changed on {cpu_type()}"


@pytest.mark.parametrize("name", ["TD3+EECL", "authors' TD3+EECL (their code)"])
def test_a_paused_authors_run_rebuilds_from_its_actions_and_continues_to_the_uninterrupted_logs(name, tmp_path):
    config = RUNS[name]
    reference = digests(train(config, tmp_path / "reference"))
    store = tmp_path / "store"
    train(config, store, stop_at=200)
    assert [s for _, s, _ in portable.pack_store(store)[0]] == [200]
    shutil.rmtree(checkpoint_dir(store, config.run_id()))  # a new machine: the committed folder, no cache
    folder = train(config, store)
    assert digests(folder) == reference
    assert json.loads((folder / "result.json").read_text())["sittings"][-1]["rebuilt_from_portable_at"] == 200


def test_an_authors_run_killed_with_sigkill_resumes_to_the_uninterrupted_logs(tmp_path):
    config = RUNS["authors' TD3+EECL (their code)"].replace(total_steps=600, mechanism_at=(100, 200, 600))
    reference = digests(train(config, tmp_path / "reference"))
    store = tmp_path / "store"
    cmd = [sys.executable, "-m", "eecl_lite", "train", *config.to_argv(), "--out", str(store), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    progress = store / config.run_id() / "progress.json"
    deadline = time.time() + 300
    while time.time() < deadline and not (progress.exists() and json.loads(progress.read_text())["step"] >= 300):
        time.sleep(0.2)
    assert time.time() < deadline and proc.poll() is None, "the run never got to step 300 while running"
    os.kill(proc.pid, signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL and not (store / config.run_id() / "result.json").exists()  # killed mid-run
    assert subprocess.run(cmd, capture_output=True).returncode == 0
    assert digests(store / config.run_id()) == reference


def test_the_paper_setting_sweep_trains_its_runs_with_the_authors_interpreter(tmp_path, capsys):
    from eecl_lite.paper_setting import main, runs
    from eecl_lite.store import interpreter, is_done

    literal = [c for group, c in runs("paper-smoke") if group == "literal"]
    assert literal and all(interpreter(c) == os.environ.get("EECL_LITE_AUTHORS_PYTHON", sys.executable) for c in literal)
    from eecl_lite.sweep import sweep

    assert sweep(literal, tmp_path) == 0 and all(is_done(c, tmp_path) for c in literal)
    capsys.readouterr()
    assert main(["paper-smoke", "--store", str(tmp_path), "--gate"]) == 0
    # the literal runs are not TD3's primary runs: the gate waits, and prints TD3's seeds only
    assert capsys.readouterr().out.strip().endswith(": waiting (seed 0: not yet, seed 1: not yet)")


if __name__ == "__main__" and "--write" in sys.argv:
    import tempfile

    import torch

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["EECL_LITE_CHECKPOINTS"] = str(Path(tmp) / "checkpoints")
        hashes = {name: digests(train(config, Path(tmp) / "store")) for name, config in RUNS.items()}
    recorded = json.loads(GOLDEN.read_text()) if GOLDEN.exists() else {}
    ids = {k: c.run_id() for k, c in RUNS.items()}
    if recorded and (recorded["algorithm_version"] != ALGORITHM_VERSION or recorded["run_ids"] != ids):
        raise SystemExit("the algorithm version or the short runs' ids changed: bump ALGORITHM_VERSION and start the file anew")
    if cpu_type() in recorded.get("hashes", {}) and recorded["hashes"][cpu_type()] != hashes:
        raise SystemExit(f"the hashes of {cpu_type()} changed without a new ALGORITHM_VERSION")
    written = {"algorithm_version": ALGORITHM_VERSION, "run_ids": ids, "hashes": {**recorded.get("hashes", {}), cpu_type(): hashes}}
    GOLDEN.write_text(json.dumps(written, indent=1, sort_keys=True) + "\n")
    print(f"golden hashes of the authors' setting for {'; '.join(written['hashes'])} in {GOLDEN}")
