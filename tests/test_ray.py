"""Sweeps on Ray: a local instance with 2 CPUs, smoke-sized runs, one killed worker."""

import json
import os
import signal
import threading
import time

import pytest

from eecl_lite import RunConfig
from eecl_lite.checkpoints import checkpoint_dir
from eecl_lite.ray_executor import check_shared, ensure_ray
from eecl_lite.train import train

ray = pytest.importorskip("ray")


def pendulum(seed=0, **changes):
    base = RunConfig(env="Pendulum-v1", method="eecl", seed=seed, total_steps=800, eval_every=400, eval_episodes=1, checkpoint_every=200)
    return base.replace(hidden_sizes=(32, 32), start_steps=200, batch_size=32, buffer_size=10_000, **changes)


def logs(folder):
    return {n: (folder / n).read_bytes() for n in ("evals.csv", "episodes.csv", "eval_episodes.csv")}


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_ray_sweep_trains_the_missing_runs_to_the_local_executors_logs(tmp_path, local_ray):
    runs = [pendulum(0), pendulum(1)]
    outcomes = ensure_ray(runs, tmp_path / "ray", checkpoint_root=tmp_path / "ck")
    assert outcomes == {c.run_id(): "done" for c in runs}
    for c in runs:
        assert logs(tmp_path / "ray" / c.run_id()) == logs(train(c, tmp_path / "direct"))


def test_killed_ray_worker_is_retried_and_resumes_to_the_same_logs(tmp_path, local_ray):
    config = pendulum(total_steps=3200, eval_every=400, checkpoint_every=400)  # a window of 2,000 steps to kill in, on a fast machine too
    reference = logs(train(config, tmp_path / "direct"))
    store, root = tmp_path / "ray", tmp_path / "ck"
    result = {}
    worker = threading.Thread(target=lambda: result.update(ensure_ray([config], store, checkpoint_root=root)))
    worker.start()
    status = checkpoint_dir(store, config.run_id(), root) / "status.json"
    deadline = time.time() + 300
    while not (status.exists() and list(status.parent.glob("checkpoint-*.pt")) and json.loads(status.read_text())["step"] < 2400):
        assert worker.is_alive() and time.time() < deadline
        time.sleep(0.1)
    os.kill(json.loads(status.read_text())["pid"], signal.SIGKILL)  # the Ray worker training the run
    worker.join(timeout=600)
    assert result == {config.run_id(): "done"}
    assert logs(store / config.run_id()) == reference


def test_node_local_storage_is_refused_on_a_multi_node_cluster(tmp_path):
    check_shared([tmp_path], nodes=1)  # one machine: any storage will do
    with pytest.raises(RuntimeError, match="shared storage"):
        check_shared([tmp_path], nodes=2)
