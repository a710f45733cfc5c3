"""One transition of Algorithm 1: act in the environment, score, probe, store ``r + r_e``.

The training loop (``eecl_lite.train``) and the portable checkpoint's rebuild
(``eecl_lite.portable``) both call ``Transition``: the rebuild must refill the replay buffer and
the memories bit for bit as the loop filled them, so there is one copy of this code, not two.
Which state the bonus modules score is the run's method's (``Method.scores``): s' after the
step (the paper's Algorithm 1) or s before it (the authors' code). Probe memories score s' and
pay nothing. Timers wrap it from outside, through ``lap``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from eecl_lite import method as method_registry
from eecl_lite.bonus import Bonus
from eecl_lite.config import RunConfig
from eecl_lite.replay_buffer import Batch, ReplayBuffer

__all__ = ["Transition", "Step", "Diverged"]


class Diverged(RuntimeError):
    """A loss, action, observation or parameter became NaN or infinite."""


class Step(NamedTuple):
    """What one transition saw: s', the environment's reward r, the bonus r_e, and the flags."""

    next_obs: np.ndarray
    reward: float
    r_e: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]


def _no_lap(part: str) -> None:
    pass


class Transition:
    """``transition(s, a, t)`` steps ``env`` with action a from state s (the run's t-th step),
    adds the bonus of the scored state to the reward, and stores ``(s, a, r + r_e, s', done)``.

    ``lap(part)`` is called after each part ("bonus", "env", "bonus"), so a caller can time
    them; ``learn(batch)`` passes a TD3 mini-batch's scored states to bonuses that learn.
    """

    def __init__(self, env: Any, buffer: ReplayBuffer, modules: Sequence[Bonus], probes: Mapping[str, Bonus], config: RunConfig) -> None:
        self.env, self.buffer, self.modules, self.probes = env, buffer, list(modules), list(probes.values())
        self.scores_s = method_registry.get(config.method).scores == "s"
        self.stored_terminal = config.td3.stored_terminal
        self.learners = [m for m in self.modules if getattr(m, "learns", False)]

    def __call__(self, obs: np.ndarray, action: np.ndarray, t: int, lap: Callable[[str], None] = _no_lap) -> Step:
        r_e = sum(m.bonus(obs) for m in self.modules) if self.scores_s else 0.0  # bonus of s
        lap("bonus")
        next_obs, reward, terminated, truncated, info = self.env.step(action)
        lap("env")
        if not np.isfinite(next_obs).all():
            raise Diverged(f"observation is not finite at step {t + 1}")
        if self.modules and not self.scores_s:
            r_e = sum(m.bonus(next_obs) for m in self.modules)  # bonus of s' (decay-only: of step t)
        for probe in self.probes:
            probe.bonus(next_obs)
        lap("bonus")
        # A time limit is a truncation: the target still bootstraps from s' (unless terminal_at_horizon).
        self.buffer.add(obs, action, reward + r_e, next_obs, self.stored_terminal(terminated, truncated))
        return Step(next_obs, float(reward), float(r_e), bool(terminated), bool(truncated), info)

    def learn(self, batch: Batch) -> None:
        """One update of each bonus that learns, on the batch's scored states (s, or s')."""
        if self.learners:
            states = (batch.state if self.scores_s else batch.next_state).numpy()
            for module in self.learners:
                module.update(states)

    def n_novel(self) -> int:
        """Novel states found so far by the configured module (0 for plain TD3)."""
        return self.modules[0].n_novel if self.modules else 0
