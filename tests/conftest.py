import os

import pytest
import torch

# One torch thread, as in every training process: results are then bit-for-bit repeatable.
torch.set_num_threads(1)
os.environ.setdefault("MUJOCO_GL", "egl")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "slow: trains on robosuite Lift or for many steps (run with -m slow)")


@pytest.fixture(autouse=True)
def _own_checkpoints(tmp_path: "os.PathLike[str]", monkeypatch: pytest.MonkeyPatch) -> None:
    """Each test gets its own checkpoint directory (inherited by the processes it starts), so
    tests never resume a sweep's checkpoints or each other's."""
    monkeypatch.setenv("EECL_LITE_CHECKPOINTS", str(tmp_path / "checkpoints"))


def checkpoint_files(store: "os.PathLike[str]", run_id: str) -> list:
    from eecl_lite.checkpoints import checkpoint_dir

    return sorted(checkpoint_dir(store, run_id).glob("checkpoint-*.pt"))
