"""A method is an object: how a bonus joins TD3, owned in one place and registered by name.

Each method of joining a bonus to TD3 (``RunConfig.method``) is a ``Method`` registered from its
own file in ``eecl_lite/methods/``. The entry owns everything the rest of the code needs to know
about it, so no module outside that file branches on the method's name:

* ``build`` -- the bonus modules whose bonuses are summed into the stored reward;
* ``scores`` -- which state they score: ``"s'"`` after ``env.step`` (the paper's Algorithm 1) or
  ``"s"`` before it (the authors' code);
* ``eecl_fields`` -- the fields of ``EECLConfig`` the method reads: the only bonus fields that
  enter its run id, and the only ones its flags mean;
* ``options`` -- knobs of its own, fixed in its file; they enter the run id under its name;
* ``rebuildable`` -- whether a portable checkpoint can rebuild its bonus by replaying actions
  (false for a bonus that learns);
* ``label`` and ``symbol`` -- its name in the book's legends and tables.

Adding a bonus is one file in ``eecl_lite/methods/`` and its line in ``methods/__init__.py``.
This module sits under ``eecl_lite.config`` and imports nothing of the package.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Method", "register", "get", "names", "registered"]

#: Which state a method's modules score.
SCORED_STATES = ("s'", "s")


@dataclass(frozen=True)
class Method:
    """One way of joining a bonus to TD3; see the module docstring for what each field means."""

    name: str
    build: Callable[[Any, int], list[Any]]  # (the run's RunConfig, state_dim) -> its bonus modules (eecl_lite.bonus.Bonus)
    label: str
    symbol: str = ""
    scores: str = "s'"
    eecl_fields: frozenset[str] = frozenset()
    options: Mapping[str, Any] = field(default_factory=dict)
    rebuildable: bool = True
    doc: str = ""

    def __post_init__(self) -> None:
        if self.scores not in SCORED_STATES:
            raise ValueError(f"method {self.name}: scores must be one of {SCORED_STATES}, got {self.scores!r}")

    def identity(self) -> dict[str, Any]:
        """What the method adds to a run's identity beyond the config's fields: its own options."""
        return {self.name: dict(self.options)} if self.options else {}


_REGISTRY: dict[str, Method] = {}


def register(method: Method) -> Method:
    """Register ``method`` under its name (once: a second method of one name is a mistake)."""
    if method.name in _REGISTRY:
        raise ValueError(f"method {method.name!r} is registered twice")
    _REGISTRY[method.name] = method
    return method


def get(name: str) -> Method:
    """The registered method ``name``.

    :raises KeyError: no method of that name is registered (the message lists those that are).
    """
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"no method {name!r}; registered: {', '.join(names())}") from None


def names() -> tuple[str, ...]:
    """The registered methods' names, in registration order."""
    return tuple(_REGISTRY)


def registered() -> tuple[Method, ...]:
    return tuple(_REGISTRY.values())
