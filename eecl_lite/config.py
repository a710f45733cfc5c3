"""Typed configuration: one dataclass per concept, one source of truth.

Each field's name is its command-line flag (``reward_decay`` -> ``--reward-decay``) and its
notebook parameter; the string under each field is its ``--help`` text. Invalid values raise
``ConfigError`` naming the field, before any work is done.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import inspect
import json
import math
import textwrap
from dataclasses import dataclass, field
from functools import cache
from typing import Any

__all__ = ["ConfigError", "TD3Config", "EECLConfig", "RunConfig", "field_docs", "METHODS"]

#: Methods of joining EECL to TD3; see ``eecl_lite.train``.
METHODS = ("td3", "eecl", "eecl-authors-code")


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the field."""


@dataclass(frozen=True)
class TD3Config:
    """TD3 as in the paper's Section IV-C."""

    hidden_sizes: tuple[int, ...] = (400, 300)
    """Hidden layer widths of the actor and of each critic (paper: 400 300)."""
    actor_lr: float = 1e-3
    """Adam learning rate of the actor."""
    critic_lr: float = 1e-3
    """AdamW learning rate of the twin critics."""
    critic_weight_decay: float = 0.005
    """AdamW weight decay of the twin critics."""
    batch_size: int = 128
    """Transitions per mini-batch, sampled uniformly with replacement."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity in transitions (FIFO)."""
    discount: float = 0.99
    """Discount factor gamma of the TD target."""
    tau: float = 0.005
    """Soft target update rate."""
    policy_noise: float = 0.2
    """Std of the target policy smoothing noise, as a fraction of the action half-range."""
    noise_clip: float = 0.5
    """Clip of the target policy smoothing noise, as a fraction of the action half-range."""
    policy_freq: int = 2
    """Critic updates per actor and target update (the delay d)."""
    start_steps: int = 1000
    """Initial steps with uniformly random actions and no updates."""
    expl_noise: float = 0.1
    """Std of the Gaussian exploration noise, as a fraction of the action half-range."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "hidden_sizes", tuple(int(h) for h in self.hidden_sizes))
        _require(self, "hidden_sizes", len(self.hidden_sizes) >= 1 and all(h >= 1 for h in self.hidden_sizes), "one or more positive widths")
        for name in ("actor_lr", "critic_lr", "tau"):
            _require(self, name, 0 < getattr(self, name) <= 1, "in (0, 1]")
        _require(self, "critic_weight_decay", self.critic_weight_decay >= 0, ">= 0")
        _require(self, "discount", 0 <= self.discount <= 1, "in [0, 1]")
        for name in ("batch_size", "buffer_size", "policy_freq"):
            _require(self, name, getattr(self, name) >= 1, ">= 1")
        _require(self, "start_steps", self.start_steps >= 0, ">= 0")
        for name in ("policy_noise", "noise_clip", "expl_noise"):
            _require(self, name, getattr(self, name) >= 0, ">= 0")


@dataclass(frozen=True)
class EECLConfig:
    """The EECL novelty bonus (paper Section III and IV-C)."""

    threshold: float = 0.1
    """Novelty radius epsilon: a state is novel when its nearest stored state is at least this far."""
    max_exploration_reward: float = 0.75
    """r_max: the bonus of the first novel state."""
    reward_decay: float = 0.997
    """gamma_e: each novel state multiplies the next bonus by this, in (0, 1]."""
    max_states: int = 1000
    """Capacity of the FIFO state memory."""

    def __post_init__(self) -> None:
        _require(self, "threshold", self.threshold >= 0, ">= 0")
        _require(self, "max_exploration_reward", self.max_exploration_reward >= 0, ">= 0")
        _require(self, "reward_decay", 0 < self.reward_decay <= 1, "in (0, 1]")
        _require(self, "max_states", self.max_states >= 1, ">= 1")


@dataclass(frozen=True)
class RunConfig:
    """One training run: environment, method, seed and budget."""

    env: str = "Lift"
    """'Lift' (robosuite Panda Lift) or a registered Gymnasium continuous-action id, e.g. Pendulum-v1."""
    method: str = "td3"
    """td3 (no bonus), eecl (the paper: bonus of s' added once) or eecl-authors-code (the public code: bonus of s from two modules)."""
    seed: int = 0
    """Seed of networks, noise, replay sampling and environment resets (evaluation uses seed+100)."""
    total_steps: int = 100_000
    """Environment steps to train for."""
    eval_every: int = 5000
    """Evaluate every this many environment steps."""
    eval_episodes: int = 10
    """Episodes per evaluation, without exploration noise (paper: 10)."""
    horizon: int = 500
    """Lift only: steps per episode; its end is a truncation, not a terminal state."""
    reward_shaping: bool = True
    """Lift only: dense shaped reward (True) or the sparse success reward (False)."""
    control_freq: int = 20
    """Lift only: control frequency in Hz."""
    controller: str = "BASIC"
    """Lift only: robosuite composite controller (BASIC is OSC_POSE arm + gripper, action dim 7)."""
    checkpoint_every: int = 5000
    """Write a resumable checkpoint at the first episode end after every this many steps."""
    td3: TD3Config = field(default_factory=TD3Config)
    """TD3 hyperparameters."""
    eecl: EECLConfig = field(default_factory=EECLConfig)
    """EECL hyperparameters (ignored by method td3)."""

    def __post_init__(self) -> None:
        _require(self, "method", self.method in METHODS, f"one of {', '.join(METHODS)}")
        _require(self, "env", isinstance(self.env, str) and self.env != "", "a non-empty environment name")
        for name in ("total_steps", "eval_every", "eval_episodes", "horizon", "control_freq", "checkpoint_every"):
            _require(self, name, isinstance(getattr(self, name), int) and getattr(self, name) >= 1, "a positive integer")
        _require(self, "seed", isinstance(self.seed, int) and 0 <= self.seed < 2**31, "an integer in [0, 2**31)")
        if self.env != "Lift":
            from eecl_lite.envs import check_env_id

            check_env_id(self.env)

    # -- identity ---------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RunConfig:
        """Inverse of ``to_dict``; unknown keys are an error, missing ones take defaults."""
        d = dict(d)
        td3 = TD3Config(**_known(TD3Config, d.pop("td3", {}), "td3"))
        eecl = EECLConfig(**_known(EECLConfig, d.pop("eecl", {}), "eecl"))
        return cls(**_known(cls, d, "run"), td3=td3, eecl=eecl)

    def identity(self) -> dict[str, Any]:
        """The fields that change what a run computes (``checkpoint_every`` does not)."""
        d = self.to_dict()
        d.pop("checkpoint_every")
        if self.method == "td3":
            d.pop("eecl")  # a TD3 run does not depend on EECL's knobs
        if self.env != "Lift":
            for name in ("horizon", "reward_shaping", "control_freq", "controller"):
                d.pop(name)
        return d

    def run_id(self) -> str:
        """A readable, stable name: ``{env}-{method}-s{seed}-{hash of identity}``."""
        blob = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        digest = hashlib.sha256(blob.encode()).hexdigest()[:10]
        return f"{self.env}-{self.method}-s{self.seed}-{digest}"

    def replace(self, **changes: Any) -> RunConfig:
        """A copy with fields changed; TD3 and EECL fields may be given by their own names."""
        td3_names = {f.name for f in dataclasses.fields(TD3Config)}
        eecl_names = {f.name for f in dataclasses.fields(EECLConfig)}
        td3 = {k: changes.pop(k) for k in list(changes) if k in td3_names}
        eecl = {k: changes.pop(k) for k in list(changes) if k in eecl_names}
        return dataclasses.replace(
            self,
            td3=dataclasses.replace(self.td3, **td3),
            eecl=dataclasses.replace(self.eecl, **eecl),
            **changes,
        )


def _require(obj: object, name: str, ok: bool, expected: str) -> None:
    value = getattr(obj, name)
    if isinstance(value, float) and math.isnan(value):
        ok = False
    if not ok:
        raise ConfigError(f"{name} must be {expected}, got {value!r}")


def _known(cls: type, d: dict[str, Any], where: str) -> dict[str, Any]:
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - names)
    if unknown:
        raise ConfigError(f"unknown {where} field(s): {', '.join(unknown)}")
    return d


@cache
def field_docs(cls: type) -> dict[str, str]:
    """The string literal under each field of a dataclass, read from its source."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    body = tree.body[0].body  # type: ignore[attr-defined]
    docs: dict[str, str] = {}
    for node, following in zip(body, body[1:]):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(following, ast.Expr)
            and isinstance(following.value, ast.Constant)
            and isinstance(following.value.value, str)
        ):
            docs[node.target.id] = " ".join(following.value.value.split())
    return docs
