"""``NoveltyBonus``: any bonus module as a Gymnasium wrapper, for learners that are not ours.

The wrapper adds the bonus of each new observation s' to the reward, as the paper's variant of
EECL does, and keeps the parts apart in ``info``: ``env_reward`` (what the environment paid),
``bonus`` (r_e) and ``novel`` (whether the module found s' new). Stable-Baselines3's TD3 and SAC
train with it unchanged::

    from stable_baselines3 import TD3
    from eecl_lite import EECL
    from eecl_lite.wrappers import NoveltyBonus

    env = NoveltyBonus(gym.make("Pendulum-v1"), EECL(3, threshold=0.1))
    TD3("MlpPolicy", env).learn(10_000)

The bonus module's memory persists across episodes, as the paper's does. A module that learns
(``learns = True``, e.g. ``RND``) is trained by the wrapper: one ``update`` per step on the last
``learn_batch`` observations. A *seeded* reset
(``reset(seed=...)``) starts it afresh, because that is what seeding means in Gymnasium: the
env's future is then a function of the seed alone (and its checker tests exactly that).
"""

from __future__ import annotations

import copy
from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np

from eecl_lite.bonus import Bonus

__all__ = ["NoveltyBonus"]


class NoveltyBonus(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Adds ``module.bonus(s')`` to every reward; ``info`` keeps ``env_reward``, ``bonus``, ``novel``.

    :param env: a Gymnasium env with a flat (1-D) ``Box`` observation space.
    :param module: a bonus module (``eecl_lite.bonus.Bonus``), e.g. ``EECL(state_dim, ...)`` or ``RND(state_dim)``.
    :param learn_batch: how many recent observations a learning module learns from at each step.
    """

    def __init__(self, env: gym.Env, module: Bonus, learn_batch: int = 32) -> None:
        space = env.observation_space
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"NoveltyBonus needs a flat Box observation space, got {space}")
        gym.utils.RecordConstructorArgs.__init__(self, module=module)  # lets Gymnasium recreate the wrapped env
        gym.Wrapper.__init__(self, env)
        self.module = module
        self._fresh = copy.deepcopy(module.state_dict())  # what a seeded reset restores (a copy: a network's state dict is its live weights)
        self._learns = bool(getattr(module, "learns", False))
        self._recent: deque[np.ndarray] = deque(maxlen=learn_batch)  # what a learning module learns from

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        if seed is not None:
            self.module.load_state_dict(self._fresh)
            self._recent.clear()
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        before = self.module.n_novel
        r_e = float(self.module.bonus(np.asarray(obs)))
        if self._learns:
            self._recent.append(np.asarray(obs, dtype=np.float64))
            self.module.update(np.stack(self._recent))
        info = {**info, "env_reward": float(reward), "bonus": r_e, "novel": self.module.n_novel > before}
        return obs, float(reward) + r_e, terminated, truncated, info
