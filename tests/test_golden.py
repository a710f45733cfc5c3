"""The golden runs: short runs whose logs are pinned byte for byte.

Every later change -- a faster env, a leaner update, a restructured package, fault handling --
must keep these hashes, or change them on purpose: then regenerate them
(``python -m tests.test_golden --write``), bump ``run_folder.ALGORITHM_VERSION`` and say in the
commit why, and retrain or label the stored runs it affects. The runs cover the study's
observation set, methods, probes, evaluation schedule and state sample, and the quick profile's
shape. The hashes hold on the CPU they were recorded on (float kernels differ between CPU types).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import pytest

from eecl_lite import RunConfig
from eecl_lite.run_folder import ALGORITHM_VERSION, LOG_FILES, provenance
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
def test_golden_run_logs_are_byte_identical(name, tmp_path):
    recorded = golden()
    folder = train(RUNS[name], tmp_path)
    cpu = provenance()["machine"]
    assert log_digests(folder) == recorded["hashes"][name], (
        f"the logs of golden run {name} changed (recorded on {recorded['machine']}, now {cpu}, algorithm version "
        f"{recorded['algorithm_version']}). If on purpose: python -m tests.test_golden --write, bump ALGORITHM_VERSION, say why."
    )
    assert json.loads((folder / "config.json").read_text())["algorithm_version"] == recorded["algorithm_version"] == ALGORITHM_VERSION


if __name__ == "__main__" and "--write" in sys.argv:
    import tempfile

    import torch

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        import os

        os.environ["EECL_LITE_CHECKPOINTS"] = str(Path(tmp) / "checkpoints")
        hashes = {name: log_digests(train(config, Path(tmp) / "store")) for name, config in RUNS.items()}
    GOLDEN.write_text(json.dumps({
        "algorithm_version": ALGORITHM_VERSION, "machine": provenance()["machine"],
        "run_ids": {k: c.run_id() for k, c in RUNS.items()}, "hashes": hashes,
    }, indent=1, sort_keys=True) + "\n")  # fmt: skip
    print(f"wrote {GOLDEN}")
