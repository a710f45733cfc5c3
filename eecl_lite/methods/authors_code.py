"""What the authors' public code does: the bonus of the *current* state s, from two modules, one
with the configured knobs (0.75 / 0.997 by default) and one with 0.5 / 0.999
(``bonus.AUTHORS_SECOND_MODULE``), both added: ``r + r_e1(s) + r_e2(s)``."""

from __future__ import annotations

from eecl_lite.bonus import AUTHORS_SECOND_MODULE, EECL_FIELDS, Bonus, eecl_module
from eecl_lite.config import RunConfig
from eecl_lite.method import Method, register


def build(config: RunConfig, state_dim: int) -> list[Bonus]:
    return [eecl_module(config, state_dim), eecl_module(config, state_dim, **AUTHORS_SECOND_MODULE)]


METHOD = register(Method(name="eecl-authors-code", build=build, label="TD3+EECL (authors' code)", symbol="r_e1(s) + r_e2(s)",
                         scores="s", eecl_fields=EECL_FIELDS, doc=__doc__ or ""))  # fmt: skip
