"""The golden runs: short runs whose logs are pinned byte for byte.

Every later change -- a faster env, a leaner update, a restructured package, fault handling --
must keep these hashes, or change them on purpose: then bump ``run_folder.ALGORITHM_VERSION``,
regenerate them (``python -m tests.test_golden --write``), say in the commit why, and retrain or
label the stored runs it affects. The runs cover the study's observation set, methods, probes,
evaluation schedule and state sample, and the quick profile's shape.

Float kernels differ between CPU types, so the hashes are kept per CPU type
(``run_folder.cpu_type``). ``--write`` on another CPU type adds its hashes beside the others when
the algorithm version and run ids are those recorded, and refuses to change a recorded type's
hashes without a new algorithm version. On a CPU type with no hashes the test checks what it
still can: that the run repeats itself bit for bit, and it warns that nothing is pinned there.
"""

from __future__ import annotations

import hashlib
import json
import sys
import warnings
from pathlib import Path

import pytest

from eecl_lite import RunConfig
from eecl_lite.run_folder import ALGORITHM_VERSION, LOG_FILES, cpu_type
from eecl_lite.train import train

GOLDEN = Path(__file__).with_name("golden.json")

_LIFT = dict(env="Lift", seed=0, total_steps=400, eval_every=200, eval_episodes=1, horizon=100, checkpoint_every=100)
_STUDY = dict(_LIFT, observation_set="robosuite-1.4.0", early_eval_every=100, early_eval_until=200, state_sample_every=50,
              probe_thresholds=(0.1,), probe_thresholds_std=(2.4,))  # fmt: skip
RUNS: dict[str, RunConfig] = {
    "lift-td3-study": RunConfig(method="td3", **_STUDY).replace(start_steps=100),
    "lift-eecl-study": RunConfig(method="eecl", **_STUDY).replace(start_steps=100),
    "lift-eecl-std-study": RunConfig(method="eecl", **_STUDY).replace(start_steps=100, standardize=True, threshold=2.4),
    "lift-decay-only-study": RunConfig(method="decay-only", **_STUDY).replace(start_steps=100),
    "lift-eecl-authors-code-study": RunConfig(method="eecl-authors-code", **_STUDY).replace(start_steps=100),
    "lift-eecl-quick": RunConfig(method="eecl", **_LIFT).replace(start_steps=100),
    "pendulum-td3": RunConfig(env="Pendulum-v1", method="td3", total_steps=1000, eval_every=500, eval_episodes=2).replace(start_steps=200),
    "pendulum-eecl": RunConfig(env="Pendulum-v1", method="eecl", total_steps=1000, eval_every=500, eval_episodes=2).replace(start_steps=200),
}


def log_digests(folder: Path) -> dict[str, str]:
    return {name: hashlib.sha256((folder / name).read_bytes()).hexdigest() for name in LOG_FILES if (folder / name).exists()}


def golden() -> dict:
    return json.loads(GOLDEN.read_text())


def test_golden_runs_keep_their_run_ids():
    ids = golden()["run_ids"]
    assert {k: c.run_id() for k, c in RUNS.items()} == ids


@pytest.mark.parametrize("name", list(RUNS))
def test_golden_run_logs_are_byte_identical(name, tmp_path, monkeypatch):
    recorded = golden()
    folder = train(RUNS[name], tmp_path / "store")
    assert json.loads((folder / "config.json").read_text())["algorithm_version"] == recorded["algorithm_version"] == ALGORITHM_VERSION
    pinned = recorded["hashes"].get(cpu_type())
    if pinned is None:  # nothing recorded for this CPU type: the run must at least repeat itself
        monkeypatch.setenv("EECL_LITE_CHECKPOINTS", str(tmp_path / "checkpoints-again"))
        again = train(RUNS[name], tmp_path / "again")
        assert log_digests(folder) == log_digests(again), f"golden run {name} gave two different logs on {cpu_type()}"
        warnings.warn(f"no golden hashes for {cpu_type()} (recorded: {'; '.join(recorded['hashes'])}): only repeatability was checked; "
                      "record them with python -m tests.test_golden --write", stacklevel=1)  # fmt: skip
        return
    assert log_digests(folder) == pinned[name], (
        f"the logs of golden run {name} changed on {cpu_type()} (algorithm version {recorded['algorithm_version']}). "
        "If on purpose: bump ALGORITHM_VERSION, then python -m tests.test_golden --write, and say why."
    )


def merged(recorded: dict, cpu: str, hashes: dict, run_ids: dict) -> dict:
    """The golden file after ``--write`` on ``cpu``: a new algorithm version replaces every CPU
    type's hashes (theirs were for other numbers); the same version adds or keeps this type's,
    and refuses to change them (a change of bits needs a new version) or to mix run ids."""
    if set(recorded.get("hashes", {})) & set(run_ids):
        raise SystemExit("golden.json keeps its hashes by run name, not by CPU type: move them under the CPU type that recorded them")
    if recorded.get("algorithm_version") != ALGORITHM_VERSION:
        return {"algorithm_version": ALGORITHM_VERSION, "run_ids": run_ids, "hashes": {cpu: hashes}}
    if recorded["run_ids"] != run_ids:
        raise SystemExit("the golden runs' ids changed without a new ALGORITHM_VERSION: bump it, then --write")
    if cpu in recorded["hashes"] and recorded["hashes"][cpu] != hashes:
        raise SystemExit(f"the golden hashes of {cpu} changed without a new ALGORITHM_VERSION: bump it, then --write")
    return {**recorded, "hashes": {**recorded["hashes"], cpu: hashes}}


def test_writing_the_golden_file_adds_a_cpu_type_and_refuses_to_change_one_without_a_new_version():
    ids = {"a": "Lift-td3-s0-0"}
    one = {"algorithm_version": ALGORITHM_VERSION, "run_ids": ids, "hashes": {"cpu A": {"a": {"evals.csv": "1"}}}}
    two = merged(one, "cpu B", {"a": {"evals.csv": "2"}}, ids)
    assert two["hashes"] == {"cpu A": {"a": {"evals.csv": "1"}}, "cpu B": {"a": {"evals.csv": "2"}}}
    assert merged(two, "cpu A", {"a": {"evals.csv": "1"}}, ids) == two  # the same bits again: nothing changes
    with pytest.raises(SystemExit, match="cpu A changed without a new ALGORITHM_VERSION"):
        merged(two, "cpu A", {"a": {"evals.csv": "3"}}, ids)
    with pytest.raises(SystemExit, match="ids changed"):
        merged(two, "cpu B", {"a": {"evals.csv": "2"}}, {"a": "Lift-td3-s0-1"})
    with pytest.raises(SystemExit, match="by run name, not by CPU type"):
        merged({**two, "hashes": {"a": {"evals.csv": "1"}}}, "cpu B", {"a": {"evals.csv": "2"}}, ids)
    older = {**two, "algorithm_version": ALGORITHM_VERSION - 1}
    assert merged(older, "cpu B", {"a": {"evals.csv": "4"}}, ids)["hashes"] == {"cpu B": {"a": {"evals.csv": "4"}}}


if __name__ == "__main__" and "--write" in sys.argv:
    import tempfile

    import torch

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        import os

        os.environ["EECL_LITE_CHECKPOINTS"] = str(Path(tmp) / "checkpoints")
        hashes = {name: log_digests(train(config, Path(tmp) / "store")) for name, config in RUNS.items()}
    written = merged(golden() if GOLDEN.exists() else {}, cpu_type(), hashes, {k: c.run_id() for k, c in RUNS.items()})
    GOLDEN.write_text(json.dumps(written, indent=1, sort_keys=True) + "\n")
    print(f"golden hashes for {'; '.join(written['hashes'])} in {GOLDEN}")
