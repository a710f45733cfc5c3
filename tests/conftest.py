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
    """A run's checkpoint files, oldest (lowest step) first: checkpoint-1000 after checkpoint-800."""
    from eecl_lite.checkpoints import checkpoint_dir, files

    return files(checkpoint_dir(store, run_id))[::-1]


class WallEnv:
    """A point on a line, pushed by the action: the episode *terminates* when it reaches a wall
    (|x| ≥ 0.5) and is *truncated* at 50 steps. Lift and Pendulum never terminate, so this is
    the environment that shows what the loop does with a true terminal state."""

    ID = "EeclLiteWall-v0"
    HORIZON = 50

    @classmethod
    def register(cls) -> str:
        import gymnasium as gym

        if cls.ID not in gym.envs.registry:
            gym.register(cls.ID, entry_point=_make_wall, max_episode_steps=cls.HORIZON)
        return cls.ID


def _make_wall():
    import gymnasium as gym
    import numpy as np

    class Wall(gym.Env):
        observation_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.x, self.v = float(self.np_random.uniform(-0.1, 0.1)), 0.0
            return np.array([self.x, self.v], np.float32), {}

        def step(self, action):
            self.v = 0.1 * float(np.clip(action[0], -1.0, 1.0))
            self.x += self.v
            terminated = abs(self.x) >= 0.5
            return np.array([self.x, self.v], np.float32), -abs(self.x), terminated, False, {}

    return Wall()
