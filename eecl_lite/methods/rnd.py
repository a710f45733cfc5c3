"""Random network distillation (Burda et al., 2018) as a bonus: the second bonus, registered here.

A fixed, randomly initialised *target* network f maps a state to an embedding; a *predictor*
network f̂ of the same shape is trained to match it on the states the run visits. A state like
many seen before is predicted well; a new one is not, so the prediction error is a novelty signal
that needs no distance between states::

    x      = clip((s - mean) / std, -c, c)            running mean and std of the scored states
    e(s)   = ||f̂(x) - f(x)||² / k                      k: the embedding's width
    r_e(s) = scale * e(s) / sqrt(running mean of e²)   the error in units of its own running RMS

The predictor learns from mini-batches of scored states (``update``): in a run, the states s' of
each TD3 mini-batch, one Adam step per TD3 update; under ``NoveltyBonus``, the wrapper's last
few observations, once a step. Unlike EECL there is no novelty test, so ``n_novel`` stays 0
(the probe memories measure discovery for every method alike).

Its hyperparameters are fixed here, before any Lift run (``OPTIONS``): they enter a run's id, so
a change of any of them names new runs. A bonus that learns cannot be rebuilt by replaying
actions, so a run of it is not packed into a portable checkpoint; its full checkpoints (the
networks, optimiser and running statistics) resume it exactly.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from eecl_lite.bonus import Bonus
from eecl_lite.config import RunConfig
from eecl_lite.method import Method, register

__all__ = ["RND", "OPTIONS"]

#: The fixed hyperparameters of every RND run (written down before the first Lift run).
OPTIONS: dict[str, Any] = {
    "hidden_sizes": (128, 128),  # each network: two hidden ReLU layers
    "embedding_dim": 64,  # k, the width of f(x)
    "learning_rate": 1e-4,  # Adam, the predictor (Burda et al.'s value)
    "scale": 0.1,  # r_e of a state at the running RMS of the error; Lift pays at most 1 a step
    "obs_clip": 5.0,  # c, as Burda et al. clip normalised observations
}


class RND:
    """The RND bonus of one state at a time; ``RND(state_dim)`` takes ``OPTIONS``' values.

    :param state_dim: length of a state.
    :param seed: seeds the two networks' initial weights (in a stream of their own: building an
        RND leaves torch's global random state as it was).
    """

    learns = True  # its ``update`` trains the predictor (``NoveltyBonus`` calls it)

    def __init__(
        self,
        state_dim: int,
        hidden_sizes: Sequence[int] = OPTIONS["hidden_sizes"],
        embedding_dim: int = OPTIONS["embedding_dim"],
        learning_rate: float = OPTIONS["learning_rate"],
        scale: float = OPTIONS["scale"],
        obs_clip: float = OPTIONS["obs_clip"],
        seed: int = 0,
    ) -> None:
        _check("state_dim", state_dim, isinstance(state_dim, int) and state_dim >= 1, "a positive integer")
        _check("hidden_sizes", hidden_sizes, len(hidden_sizes) >= 1 and all(isinstance(h, int) and h >= 1 for h in hidden_sizes), "positive widths")
        _check("embedding_dim", embedding_dim, isinstance(embedding_dim, int) and embedding_dim >= 1, "a positive integer")
        _check("learning_rate", learning_rate, 0 < learning_rate <= 1, "in (0, 1]")
        _check("scale", scale, math.isfinite(scale) and scale >= 0, "finite and >= 0")
        _check("obs_clip", obs_clip, obs_clip > 0, "> 0")
        self.state_dim, self.scale, self.obs_clip = state_dim, float(scale), float(obs_clip)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.target = _mlp(state_dim, hidden_sizes, embedding_dim)
            self.predictor = _mlp(state_dim, hidden_sizes, embedding_dim)
        self.target.requires_grad_(False)
        self.optimizer = torch.optim.Adam(self.predictor.parameters(), lr=learning_rate)
        self.n_novel = 0  # no novelty test: see the module docstring
        self._count = 0  # states scored
        self._mean = np.zeros(state_dim)  # their running mean and sum of squared deviations (Welford)
        self._m2 = np.zeros(state_dim)
        self._err_sq_mean = 0.0  # running mean of e²

    # -- the bonus ----------------------------------------------------------------------------
    def bonus(self, state: np.ndarray) -> float:
        """r_e of ``state``; it joins the running statistics of states and errors."""
        s = np.asarray(state, dtype=np.float64).reshape(-1)
        if s.shape != (self.state_dim,) or not np.all(np.isfinite(s)):
            raise ValueError(f"RND scores one finite state of shape ({self.state_dim},), got shape {np.shape(state)}")
        self._count += 1
        delta = s - self._mean
        self._mean += delta / self._count
        self._m2 += delta * (s - self._mean)
        err = float(self._errors(s[None])[0])
        self._err_sq_mean += (err * err - self._err_sq_mean) / self._count
        rms = math.sqrt(self._err_sq_mean)
        return self.scale * err / rms if rms > 0 else 0.0

    def update(self, states: np.ndarray) -> None:
        """One Adam step of the predictor towards the target on ``states`` (a batch, one per row)."""
        x = self._normalise(np.asarray(states, dtype=np.float64).reshape(-1, self.state_dim))
        with torch.no_grad():
            goal = self.target(x)
        loss = (self.predictor(x) - goal).pow(2).mean()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()

    def _normalise(self, states: np.ndarray) -> torch.Tensor:
        std = np.sqrt(self._m2 / self._count) if self._count > 1 else np.ones(self.state_dim)
        x = np.clip((states - self._mean) / np.maximum(std, 1e-8), -self.obs_clip, self.obs_clip)
        return torch.from_numpy(x.astype(np.float32))

    def _errors(self, states: np.ndarray) -> np.ndarray:
        x = self._normalise(states)
        with torch.no_grad():
            return (self.predictor(x) - self.target(x)).pow(2).mean(dim=1).double().numpy()

    # -- exact save and restore -----------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """A copy (torch's state dicts are the live tensors: a later update would change them)."""
        return copy.deepcopy({"target": self.target.state_dict(), "predictor": self.predictor.state_dict(), "optimizer": self.optimizer.state_dict(),
                "count": self._count, "mean": self._mean.copy(), "m2": self._m2.copy(), "err_sq_mean": self._err_sq_mean})  # fmt: skip

    def load_state_dict(self, state: dict[str, Any]) -> None:
        state = copy.deepcopy(state)  # torch keeps the optimiser tensors it is given: later steps would change the caller's dict
        mean, m2 = np.asarray(state["mean"], dtype=np.float64), np.asarray(state["m2"], dtype=np.float64)
        if mean.shape != (self.state_dim,) or m2.shape != (self.state_dim,) or int(state["count"]) < 0:
            raise ValueError(f"RND state does not fit state_dim={self.state_dim} (statistics of shape {mean.shape}, count {state['count']!r})")
        self.target.load_state_dict(state["target"])
        self.predictor.load_state_dict(state["predictor"])
        self.optimizer.load_state_dict(state["optimizer"])
        self._count, self._mean, self._m2 = int(state["count"]), mean.copy(), m2.copy()
        self._err_sq_mean = float(state["err_sq_mean"])


def _mlp(state_dim: int, hidden_sizes: Sequence[int], out: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    width = state_dim
    for h in hidden_sizes:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    return nn.Sequential(*layers, nn.Linear(width, out))


def _check(name: str, value: object, ok: bool, expected: str) -> None:
    if not ok:
        raise ValueError(f"{name} must be {expected}, got {value!r}")


def build(config: RunConfig, state_dim: int) -> list[Bonus]:
    return [RND(state_dim, seed=config.seed, **OPTIONS)]


METHOD = register(Method(name="rnd", build=build, label="TD3+RND", symbol="r_e(s') = β e(s') / RMS(e)", scores="s'",
                         options=OPTIONS, rebuildable=False, doc=__doc__ or ""))  # fmt: skip
