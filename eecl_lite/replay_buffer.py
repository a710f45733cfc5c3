"""The replay buffer B: a FIFO ring of transitions on preallocated arrays."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch

__all__ = ["ReplayBuffer", "Batch"]


class Batch(NamedTuple):
    """A mini-batch of transitions ``(s, a, r, s', not_done)`` as float32 tensors."""

    state: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor  # shape (N, 1): the stored reward, bonus included when EECL is on
    next_state: torch.Tensor
    not_done: torch.Tensor  # shape (N, 1): 0 only at a true terminal state, never at a time limit


class ReplayBuffer:
    """Holds the last ``capacity`` transitions; samples uniformly with replacement.

    Arrays are allocated once at full size; the operating system only backs the pages that are
    written, so a 1,000,000-transition buffer costs memory in proportion to its use.
    """

    def __init__(self, state_dim: int, action_dim: int, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self.ptr = 0  # next slot to write
        self.size = 0
        self.state = np.zeros((capacity, state_dim), dtype=np.float32)
        self.action = np.zeros((capacity, action_dim), dtype=np.float32)
        self.reward = np.zeros((capacity, 1), dtype=np.float32)
        self.next_state = np.zeros((capacity, state_dim), dtype=np.float32)
        self.not_done = np.zeros((capacity, 1), dtype=np.float32)

    def __len__(self) -> int:
        return self.size

    def add(self, state: np.ndarray, action: np.ndarray, reward: float, next_state: np.ndarray, terminated: bool) -> None:
        i = self.ptr
        self.state[i] = state
        self.action[i] = action
        self.reward[i] = reward
        self.next_state[i] = next_state
        self.not_done[i] = 0.0 if terminated else 1.0
        self.ptr = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """``batch_size`` transitions drawn uniformly with replacement, as in the reference TD3."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        return Batch(
            torch.from_numpy(self.state[idx]),
            torch.from_numpy(self.action[idx]),
            torch.from_numpy(self.reward[idx]),
            torch.from_numpy(self.next_state[idx]),
            torch.from_numpy(self.not_done[idx]),
        )

    def state_dict(self) -> dict[str, Any]:
        """The filled part only, so a checkpoint grows with use, not with capacity."""
        n = self.size
        return {
            "ptr": self.ptr,
            "size": n,
            "state": self.state[:n].copy(),
            "action": self.action[:n].copy(),
            "reward": self.reward[:n].copy(),
            "next_state": self.next_state[:n].copy(),
            "not_done": self.not_done[:n].copy(),
        }

    def load_state_dict(self, d: dict[str, Any]) -> None:
        n = int(d["size"])
        if n > self.capacity:
            raise ValueError(f"checkpoint holds {n} transitions, more than capacity {self.capacity}")
        for name in ("state", "action", "reward", "next_state", "not_done"):
            getattr(self, name)[:n] = d[name]
        self.size, self.ptr = n, int(d["ptr"])
