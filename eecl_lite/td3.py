"""Twin Delayed DDPG (Fujimoto et al., 2018) as configured in the paper's Section IV-C.

Paper symbols and their names here:

==========================  ====================  ===============================================
paper                       code                  meaning
==========================  ====================  ===============================================
pi_phi, pi_phi'             ``actor``, ``actor_target``      deterministic policy and its target
Q_theta1, Q_theta2          ``critic`` (``q1``, ``q2``)      twin critics, one module
Q_theta1', Q_theta2'        ``critic_target``     target critics
y                           ``target_q``          clipped double-Q target
sigma', c                   ``policy_noise``, ``noise_clip``  target policy smoothing
d                           ``policy_freq``       delay of actor and target updates
tau                         ``tau``               soft target update rate
gamma                       ``discount``          discount factor
==========================  ====================  ===============================================
"""

from __future__ import annotations

import contextlib
import copy
import functools
from collections.abc import Iterator
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from eecl_lite.config import TD3Config
from eecl_lite.replay_buffer import Batch

__all__ = ["Actor", "Critic", "TD3", "flushed_subnormals"]


def mlp(sizes: list[int]) -> nn.Sequential:
    """Linear layers of the given widths with ReLU between them (none after the last)."""
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(zip(sizes, sizes[1:])):
        layers.append(nn.Linear(n_in, n_out))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


@contextlib.contextmanager
def flushed_subnormals() -> Iterator[None]:
    """Subnormal numbers flushed to zero inside the block, and only there.

    A dead ReLU unit's weights get zero gradients, and Adam's moments for them shrink into the
    subnormal range, where the rounding stops shrinking them; this CPU computes on subnormals
    slowly. The mode is the thread's, shared with numpy and MuJoCo, so it is switched off again on
    exit (torch offers no way to read it first; off is the process default).
    """
    if not torch.set_flush_denormal(True):
        raise RuntimeError("arithmetic='flush-subnormals': this CPU cannot flush subnormal numbers to zero")
    try:
        yield
    finally:
        torch.set_flush_denormal(False)


class Actor(nn.Module):
    """pi_phi(s): a ReLU MLP whose tanh output is scaled to the action bounds."""

    def __init__(self, state_dim: int, action_dim: int, hidden: tuple[int, ...], low: np.ndarray, high: np.ndarray) -> None:
        super().__init__()
        self.net = mlp([state_dim, *hidden, action_dim])
        self.register_buffer("scale", torch.as_tensor((high - low) / 2, dtype=torch.float32))
        self.register_buffer("bias", torch.as_tensor((high + low) / 2, dtype=torch.float32))

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        return self.bias + self.scale * torch.tanh(self.net(state))


class Critic(nn.Module):
    """Q_theta1 and Q_theta2 in one module; each takes (s, a) at its first layer."""

    def __init__(self, state_dim: int, action_dim: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        self.q1_net = mlp([state_dim + action_dim, *hidden, 1])
        self.q2_net = mlp([state_dim + action_dim, *hidden, 1])

    def forward(self, state: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        sa = torch.cat([state, action], dim=1)
        return self.q1_net(sa), self.q2_net(sa)

    def q1(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q_theta1 alone: the actor's loss uses only the first critic."""
        return self.q1_net(torch.cat([state, action], dim=1))


class TD3:
    """The TD3 agent: acting, the clipped double-Q target and the delayed updates.

    :param state_dim: observation length.
    :param action_low: lower action bounds, shape ``(action_dim,)``.
    :param action_high: upper action bounds, shape ``(action_dim,)``.
    :param config: hyperparameters (paper Section IV-C by default).
    """

    def __init__(self, state_dim: int, action_low: np.ndarray, action_high: np.ndarray, config: TD3Config | None = None) -> None:
        self.config = config or TD3Config()
        low = np.asarray(action_low, dtype=np.float32)
        high = np.asarray(action_high, dtype=np.float32)
        if low.shape != high.shape or low.ndim != 1 or not np.all(high > low):
            raise ValueError(f"action bounds must be 1-D with high > low, got low={low}, high={high}")
        self.state_dim, self.action_dim = state_dim, low.shape[0]
        self.action_low, self.action_high = low, high
        cfg = self.config
        self.actor = Actor(state_dim, self.action_dim, cfg.hidden_sizes, low, high)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic = Critic(state_dim, self.action_dim, cfg.hidden_sizes)
        self.critic_target = copy.deepcopy(self.critic)
        for p in [*self.actor_target.parameters(), *self.critic_target.parameters()]:
            p.requires_grad_(False)
        # fused=True: the same Adam arithmetic in one kernel per step (~4% off an update, benchmarks/update_time.py).
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, fused=True)
        # AdamW treats each parameter separately, so one optimiser over both critics is the same
        # as one per critic (as the authors' code has it).
        self.critic_optimizer = torch.optim.AdamW(
            self.critic.parameters(), lr=cfg.critic_lr, weight_decay=cfg.critic_weight_decay, fused=True
        )
        self.total_it = 0  # critic updates so far; the actor moves when total_it % d == 0
        # Parameter lists built once: walking the modules for them costs more than the lerp they feed.
        self._actor_params = list(self.actor.parameters())
        self._soft_pairs = [(list(target.parameters()), list(net.parameters())) for net, target in ((self.critic, self.critic_target), (self.actor, self.actor_target))]
        self._half_range = torch.as_tensor((high - low) / 2)
        self._low, self._high = torch.as_tensor(low), torch.as_tensor(high)
        # The opt-in arithmetics. bf16-autocast: the update's passes in bfloat16 (this CPU's AMX
        # units), the weights and Adam's moments in float32. flush-subnormals: the optimiser steps
        # with subnormal numbers flushed to zero. The exact path enters neither context.
        bf16 = cfg.arithmetic == "bf16-autocast"
        self._arithmetic = functools.partial(torch.autocast, "cpu", dtype=torch.bfloat16) if bf16 else contextlib.nullcontext
        self._optimiser_arithmetic = flushed_subnormals if cfg.arithmetic == "flush-subnormals" else contextlib.nullcontext

    # -- acting -------------------------------------------------------------------------
    @torch.no_grad()
    def select_action(self, state: np.ndarray) -> np.ndarray:
        """pi_phi(s) without noise."""
        s = torch.as_tensor(state, dtype=torch.float32).reshape(1, -1)
        return self.actor(s)[0].numpy()

    def explore(self, state: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """pi_phi(s) + N(0, sigma) per action dimension (``expl_noise_shared``: one draw for all), clipped to the bounds."""
        size = None if self.config.expl_noise_shared else self.action_dim  # None: one scalar, broadcast
        noise = rng.normal(0.0, self.config.expl_noise, size=size) * self._half_range.numpy()
        return np.clip(self.select_action(state) + noise, self.action_low, self.action_high).astype(np.float32)

    # -- learning -----------------------------------------------------------------------
    @torch.no_grad()
    def target_q(self, batch: Batch) -> torch.Tensor:
        """y = r + gamma * not_done * min_i Q'_i(s', pi'(s') + clip(N(0, sigma'), -c, c)).

        The noise is drawn per sample and dimension; with ``policy_noise_shared`` (the authors'
        code) one value serves the whole batch."""
        cfg = self.config
        draw = torch.randn(()) if cfg.policy_noise_shared else torch.randn_like(batch.action)
        noise = (draw * cfg.policy_noise).clamp(-cfg.noise_clip, cfg.noise_clip) * self._half_range
        next_action = (self.actor_target(batch.next_state) + noise).clamp(self._low, self._high)
        target_q1, target_q2 = self.critic_target(batch.next_state, next_action)
        return batch.reward + cfg.discount * batch.not_done * torch.min(target_q1, target_q2)

    def critic_loss(self, batch: Batch, target_q: torch.Tensor) -> torch.Tensor:
        """Sum over both critics of the mean squared TD error."""
        current_q1, current_q2 = self.critic(batch.state, batch.action)
        return F.mse_loss(current_q1, target_q) + F.mse_loss(current_q2, target_q)

    def actor_loss(self, batch: Batch) -> torch.Tensor:
        """-mean Q_theta1(s, pi_phi(s)): the deterministic policy gradient's objective."""
        return -self.critic.q1(batch.state, self.actor(batch.state)).mean()

    def update(self, batch: Batch) -> dict[str, float] | None:
        """One critic update; every d-th call also the actor and the soft target updates.

        Returns the losses as floats on the calls that update the actor, else ``None`` (reading
        a loss back costs time, so the hot loop asks only when it logs).
        """
        self.total_it += 1
        # Compute the target Q value and update both critics
        with self._arithmetic():
            target_q = self.target_q(batch)
            loss_q = self.critic_loss(batch, target_q)
        self.critic_optimizer.zero_grad(set_to_none=True)
        loss_q.backward()
        with self._optimiser_arithmetic():
            self.critic_optimizer.step()

        # Delayed policy updates
        if self.total_it % self.config.policy_freq != 0:
            return None
        with self._arithmetic():
            loss_pi = self.actor_loss(batch)
        self.actor_optimizer.zero_grad(set_to_none=True)
        # Gradients for phi only: the critic's weight gradients from this loss would be discarded
        # (the critic's next step zeroes them first), so they are not computed.
        loss_pi.backward(inputs=self._actor_params)
        with self._optimiser_arithmetic():
            self.actor_optimizer.step()
        self.soft_update()
        return {"critic_loss": loss_q.detach().item(), "actor_loss": loss_pi.detach().item()}

    @torch.no_grad()
    def soft_update(self) -> None:
        """theta' <- tau * theta + (1 - tau) * theta', for actor and critics."""
        for targets, params in self._soft_pairs:
            torch._foreach_lerp_(targets, params, self.config.tau)

    # -- checkpoints --------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {
            "actor": self.actor.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic": self.critic.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "total_it": self.total_it,
        }

    def load_state_dict(self, d: dict[str, Any]) -> None:
        for name in ("actor", "actor_target", "critic", "critic_target", "actor_optimizer", "critic_optimizer"):
            getattr(self, name).load_state_dict(d[name])
        self.total_it = int(d["total_it"])
