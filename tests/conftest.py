import os

import pytest
import torch

# One torch thread, as in every training process: results are then bit-for-bit repeatable.
torch.set_num_threads(1)
os.environ.setdefault("MUJOCO_GL", "egl")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "slow: trains on robosuite Lift or for many steps (run with -m slow)")
