"""The paper's EECL (Section III-E): after each step the bonus of s' is computed and the stored
reward is ``r + r_e(s')``, from one module with the configured knobs."""

from __future__ import annotations

from eecl_lite.bonus import EECL_FIELDS, Bonus, eecl_module
from eecl_lite.config import RunConfig
from eecl_lite.method import Method, register


def build(config: RunConfig, state_dim: int) -> list[Bonus]:
    return [eecl_module(config, state_dim)]


METHOD = register(Method(name="eecl", build=build, label="TD3+EECL (paper)", symbol="r_e(s')", scores="s'", eecl_fields=EECL_FIELDS, doc=__doc__ or ""))
