"""The ecosystem's own checks: Gymnasium's and SB3's env checkers, and SB3 training with EECL."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from eecl_lite import EECL
from eecl_lite.bonus import DecayOnly
from eecl_lite.envs import make_env
from eecl_lite.wrappers import NoveltyBonus


def test_lift_env_passes_gymnasium_and_sb3_checkers():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = make_env("Lift", horizon=20)
    assert isinstance(env.unwrapped, gym.Env) and env.unwrapped.metadata["render_fps"] == 20
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped)
        sb3_check_env(env)


def test_novelty_bonus_adds_the_bonus_and_keeps_the_parts_apart():
    env = NoveltyBonus(gym.make("Pendulum-v1"), EECL(3, threshold=0.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # check_env warns that a wrapper is applied
        check_env(env, skip_render_check=True)  # Pendulum renders with pygame, which is not installed
    env.reset(seed=0)
    _, reward, _, _, info = env.step(env.action_space.sample())
    assert info["novel"] and info["bonus"] > 0  # threshold 0: every state is novel
    assert reward == pytest.approx(info["env_reward"] + info["bonus"])


def test_sb3_td3_and_sac_train_with_the_wrapper_unchanged():
    from stable_baselines3 import SAC, TD3

    for algo, module in ((TD3, EECL(3, threshold=0.1)), (SAC, DecayOnly(0.75, 0.997))):
        env = NoveltyBonus(gym.make("Pendulum-v1"), module)
        model = algo("MlpPolicy", env, learning_starts=50, batch_size=32, policy_kwargs={"net_arch": [32, 32]}, seed=0, device="cpu")
        model.learn(300)
        assert 0 < module.n_novel <= 300 and (module.n_novel == 300) == isinstance(module, DecayOnly)  # decay-only pays every step
        # what SB3 stored is the environment's reward plus the bonus: above Pendulum's own rewards (all <= 0) by the bonus paid
        stored = model.replay_buffer.rewards[: model.replay_buffer.pos].ravel()
        assert len(stored) == 300 and stored.max() > 0


def test_novelty_bonus_refuses_image_observations():
    class Images(gym.Env):
        observation_space = gym.spaces.Box(0, 255, (8, 8, 3), np.uint8)
        action_space = gym.spaces.Discrete(2)

    with pytest.raises(ValueError, match="flat Box"):
        NoveltyBonus(Images(), EECL(3))
