"""Exploration bonuses behind one small protocol, and the modules a run's method builds.

A bonus module scores each state it is shown (``bonus(state) -> float``; it may remember the
state), counts what it found new (``n_novel``), learns from a batch of the states it scores
(``update(states)``; a no-op for a bonus that does not learn) and saves and restores itself
exactly (``state_dict`` / ``load_state_dict``). ``EECL`` is one; ``DecayOnly`` is the control
that pays EECL's schedule at every step with no novelty test; a module with ``r_max = 0`` only
measures.

Which modules a run builds is its method's (``eecl_lite.method``, one file per method in
``eecl_lite/methods``); ``bonus_modules`` asks the registry.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from eecl_lite import method as method_registry
from eecl_lite.config import RunConfig
from eecl_lite.eecl import EECL
from eecl_lite.standardize import Standardizer

__all__ = ["Bonus", "DecayOnly", "OnStandardized", "eecl_module", "EECL_FIELDS", "bonus_modules", "probe_modules", "bonus_schedules", "bonus_ceiling",
           "AUTHORS_SECOND_MODULE"]

#: The fields of ``EECLConfig`` an EECL module reads (a method that builds one reads them all).
EECL_FIELDS = frozenset({"threshold", "max_exploration_reward", "reward_decay", "max_states", "standardize"})

#: The second EECL module that the authors' ``main.py`` builds (r_max, decay).
AUTHORS_SECOND_MODULE = {"max_exploration_reward": 0.5, "reward_decay": 0.999}


class Bonus(Protocol):
    n_novel: int

    def bonus(self, state: np.ndarray) -> float: ...
    def update(self, states: np.ndarray) -> None: ...
    def state_dict(self) -> dict[str, Any]: ...
    def load_state_dict(self, state: dict[str, Any]) -> None: ...


class DecayOnly:
    """r_max * gamma_e**t at the t-th call (t = 0, 1, ...): EECL's schedule when every state is
    novel, i.e. a time-decaying reward offset that ignores the state."""

    def __init__(self, max_exploration_reward: float, reward_decay: float) -> None:
        self.max_exploration_reward, self.reward_decay = float(max_exploration_reward), float(reward_decay)
        self.n_novel = 0

    def bonus(self, state: np.ndarray) -> float:
        r_e = self.max_exploration_reward * self.reward_decay**self.n_novel
        self.n_novel += 1
        return r_e

    def update(self, states: np.ndarray) -> None:
        """The schedule learns nothing."""

    def state_dict(self) -> dict[str, Any]:
        return {"n_novel": self.n_novel}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        n = state["n_novel"]
        if not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"DecayOnly state: n_novel must be a non-negative integer, got {n!r}")
        self.n_novel = int(n)


class OnStandardized:
    """A module that is shown standardised states (``eecl_lite.standardize``) instead of raw ones."""

    def __init__(self, module: EECL, standardizer: Standardizer) -> None:
        self.module, self.standardizer = module, standardizer
        self.learns = bool(getattr(module, "learns", False))

    @property
    def n_novel(self) -> int:
        return self.module.n_novel

    def bonus(self, state: np.ndarray) -> float:
        return self.module.bonus(self.standardizer(state))

    def update(self, states: np.ndarray) -> None:
        self.module.update(self.standardizer(states))

    def state_dict(self) -> dict[str, Any]:
        return self.module.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.module.load_state_dict(state)


def eecl_module(config: RunConfig, state_dim: int, **changes: Any) -> Bonus:
    """An EECL module with the run's knobs (``changes`` overriding some), on standardised states
    when the run says so."""
    e = config.eecl
    knobs = {"threshold": e.threshold, "max_exploration_reward": e.max_exploration_reward, "reward_decay": e.reward_decay,
             "max_states": e.max_states, **changes}  # fmt: skip
    module = EECL(state_dim, **knobs)
    return OnStandardized(module, Standardizer(config.observation_set, state_dim)) if e.standardize else module


def bonus_modules(config: RunConfig, state_dim: int) -> list[Bonus]:
    """The modules whose bonuses are summed into the stored reward (none for td3): its method's."""
    return method_registry.get(config.method).build(config, state_dim)


def bonus_schedules(config: RunConfig) -> list[tuple[float, float]]:
    """``(r_max, gamma_e)`` of each module ``bonus_modules`` builds for ``config``, read off modules
    built on one-number raw states (a schedule never depends on the states or their transform)."""
    plain = config.replace(standardize=False) if config.eecl.standardize else config
    modules = bonus_modules(plain, 1)
    if not all(hasattr(m, "reward_decay") for m in modules):
        raise ValueError(f"method {config.method}: its bonus follows no r_max * gamma_e**n schedule")
    return [(float(m.max_exploration_reward), float(m.reward_decay)) for m in modules]  # type: ignore[attr-defined]


def bonus_ceiling(config: RunConfig) -> float:
    """The most bonus a run of ``config`` can ever be paid: the sum over its modules of
    r_max / (1 - gamma_e), the limit of the geometric series r_max * gamma_e**n."""
    return sum(r_max / (1 - gamma_e) for r_max, gamma_e in bonus_schedules(config))


#: Memory size of every probe: fixed, so a probe's numbers depend only on its radius (and the run).
PROBE_CAPACITY = 1000


def probe_modules(config: RunConfig, state_dim: int) -> dict[str, Bonus]:
    """Memories that measure novel-state discovery and pay nothing, by log column name."""
    probes: dict[str, Bonus] = {}
    for eps in config.probe_thresholds:
        probes[f"novel_raw_{eps!r}"] = EECL(state_dim, eps, 0.0, 1.0, PROBE_CAPACITY)
    for eps in config.probe_thresholds_std:
        probes[f"novel_std_{eps!r}"] = OnStandardized(EECL(state_dim, eps, 0.0, 1.0, PROBE_CAPACITY), Standardizer(config.observation_set, state_dim))
    return probes
