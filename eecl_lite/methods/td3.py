"""Plain TD3: no bonus; the stored reward is the environment's r."""

from __future__ import annotations

from eecl_lite.bonus import Bonus
from eecl_lite.config import RunConfig
from eecl_lite.method import Method, register


def build(config: RunConfig, state_dim: int) -> list[Bonus]:
    return []


METHOD = register(Method(name="td3", build=build, label="TD3", doc=__doc__ or ""))
