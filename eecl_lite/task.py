"""A task is an object: an environment a run trains in, owned in one place and registered.

A run's task follows from two of its fields: ``env`` and ``setting``. Each ``Task`` registered from
its own file in ``eecl_lite/tasks/`` owns what the rest of the code needs to know about it:

* ``make`` -- the ``gymnasium.Env`` a run of it trains and evaluates in;
* ``python`` -- the interpreter that runs it (robosuite 1.4.0 needs a venv of its own);
* ``observation_sets``, ``controllers`` and ``backends`` -- the values those fields may take;
* ``identical_backends`` -- the backends proven to give the same numbers bit for bit, so the
  backend leaves a run's id only where that proof holds;
* ``standardized`` -- whether the fixed state standardisation (``eecl_lite.standardize``) was
  measured on it;
* ``robosuite_fields`` -- whether the robosuite fields (horizon, reward shaping, control
  frequency, controller, observation set, setting) mean anything for it, and so enter its id.

Adding a task is one file in ``eecl_lite/tasks/`` and its line in ``tasks/__init__.py``. This
module sits under ``eecl_lite.config`` and imports nothing of the package.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["Task", "register", "find", "registered", "settings"]


@dataclass(frozen=True)
class Task:
    """One environment a run can train in; see the module docstring for what each field means."""

    name: str
    env: str | None  # the run's ``env`` field: "Lift", or None for any registered Gymnasium id
    setting: str
    make: Callable[[Any, int | None], Any]  # (the run's RunConfig, render_size) -> its gymnasium.Env
    label: str
    observation_sets: tuple[str, ...] = ()
    controllers: tuple[str, ...] | None = None  # None: whatever the environment itself accepts
    backends: tuple[str, ...] = ("fast", "robosuite")
    identical_backends: tuple[str, ...] = ("fast", "robosuite")
    standardized: bool = False
    robosuite_fields: bool = True
    python: Callable[[], str] = lambda: sys.executable
    doc: str = ""


_REGISTRY: dict[str, Task] = {}


def register(task: Task) -> Task:
    """Register ``task`` (once; two tasks claiming one env and setting is a mistake)."""
    if task.name in _REGISTRY:
        raise ValueError(f"task {task.name!r} is registered twice")
    if any(t.env == task.env and t.setting == task.setting for t in _REGISTRY.values()):
        raise ValueError(f"task {task.name!r}: another task already runs env {task.env!r} in setting {task.setting!r}")
    _REGISTRY[task.name] = task
    return task


def find(env: str, setting: str) -> Task | None:
    """The task a run of ``env`` in ``setting`` trains in (a named env's own task before the
    Gymnasium catch-all), or None when no task runs that pair."""
    named = [t for t in _REGISTRY.values() if t.env == env and t.setting == setting]
    if named:
        return named[0]
    if any(t.env == env for t in _REGISTRY.values()):
        return None  # a named env in a setting it does not have
    return next((t for t in _REGISTRY.values() if t.env is None and t.setting == setting), None)


def registered() -> tuple[Task, ...]:
    return tuple(_REGISTRY.values())


def settings() -> tuple[str, ...]:
    """Every setting some task runs in, in registration order."""
    return tuple(dict.fromkeys(t.setting for t in _REGISTRY.values()))
