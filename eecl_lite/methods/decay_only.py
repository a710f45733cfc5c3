"""The control: ``r + r_max * gamma_e**t`` at every step t, EECL's schedule with no novelty test
(``bonus.DecayOnly``). It reads only r_max and gamma_e, so only they enter its run id."""

from __future__ import annotations

from eecl_lite.bonus import Bonus, DecayOnly
from eecl_lite.config import RunConfig
from eecl_lite.method import Method, register


def build(config: RunConfig, state_dim: int) -> list[Bonus]:
    return [DecayOnly(config.eecl.max_exploration_reward, config.eecl.reward_decay)]


METHOD = register(Method(name="decay-only", build=build, label="decay-only control", symbol="r_max γ_e^t",
                         eecl_fields=frozenset({"max_exploration_reward", "reward_decay"}), doc=__doc__ or ""))  # fmt: skip
