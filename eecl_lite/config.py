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

from eecl_lite import method as method_registry
from eecl_lite import task as task_registry

__all__ = ["ConfigError", "TD3Config", "EECLConfig", "RunConfig", "field_docs", "OBSERVATION_SETS", "IDENTITY_SCHEMA", "NOT_IDENTITY", "check_env_id", "ENV_BACKENDS", "ARITHMETICS",
           "AUTHORS_TD3"]

#: Lift observation sets: robosuite 1.5.2's default (60-D) and the one robosuite 1.4.0 produced
#: for the authors' code (42-D: no joint_acc, joint_pos or eef_quat_site); see ``eecl_lite.envs``.
OBSERVATION_SETS = ("robosuite-1.5.2", "robosuite-1.4.0")
#: How a Lift step is computed; both give the same numbers bit for bit (``eecl_lite.fast_lift``).
ENV_BACKENDS = ("fast", "robosuite")
#: How a TD3 update does its arithmetic: "exact" (float32, the default; every committed run), or
#: one of two opt-ins, which change the numbers and so are part of a run's identity:
#: "bf16-autocast" runs the update's forward and backward passes in bfloat16 under torch.autocast
#: (weights and optimiser state in float32); "flush-subnormals" runs the optimiser steps with
#: subnormal numbers flushed to zero, which late in a long run saves the time Adam spends on the
#: moments of dead units (benchmarks/late_training.py). Acting and evaluation stay exact float32.
ARITHMETICS = ("exact", "bf16-autocast", "flush-subnormals")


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
    arithmetic: str = "exact"
    """The update's arithmetic: exact (float32), or opt-in bf16-autocast or flush-subnormals (faster, other numbers; see ARITHMETICS)."""
    # The authors' code deviates from the paper's TD3 in these (each off by default; AUTHORS_TD3 sets them all).
    start_action_std: float = 0.0
    """Warm-up actions: 0 draws them uniformly over the action range; > 0 draws N(0, std) around zero, clipped to the bounds (the authors' code: 0.1)."""
    learning_starts: int = 0
    """Also wait until this many transitions are stored before the first update (the authors' code: 1280, ten batches; 0: right after the warm-up)."""
    expl_noise_shared: bool = False
    """One exploration noise value per step, added to every action dimension alike (the authors' code), instead of one per dimension."""
    policy_noise_shared: bool = False
    """One target smoothing noise value per mini-batch, added to every sample and dimension (the authors' code), instead of one per entry."""
    terminal_at_horizon: bool = False
    """Store the horizon's end as terminal, so the target does not bootstrap there (the authors' code); off, it is a truncation."""

    def __post_init__(self) -> None:
        sizes = self.hidden_sizes
        _require(self, "hidden_sizes", isinstance(sizes, (tuple, list)) and all(_is_int(h) for h in sizes), "a sequence of integers")
        object.__setattr__(self, "hidden_sizes", tuple(int(h) for h in sizes))
        _require(self, "hidden_sizes", len(self.hidden_sizes) >= 1 and all(h >= 1 for h in self.hidden_sizes), "one or more positive widths")
        _require_types(self)
        for name in ("actor_lr", "critic_lr", "tau"):
            _require(self, name, 0 < getattr(self, name) <= 1, "in (0, 1]")
        _require(self, "critic_weight_decay", self.critic_weight_decay >= 0, ">= 0")
        _require(self, "discount", 0 <= self.discount <= 1, "in [0, 1]")
        for name in ("batch_size", "buffer_size", "policy_freq"):
            _require(self, name, getattr(self, name) >= 1, ">= 1")
        _require(self, "start_steps", self.start_steps >= 0, ">= 0")
        for name in ("policy_noise", "noise_clip", "expl_noise"):
            _require(self, name, getattr(self, name) >= 0, ">= 0")
        _require(self, "arithmetic", self.arithmetic in ARITHMETICS, f"one of {', '.join(ARITHMETICS)}")
        _require(self, "start_action_std", self.start_action_std >= 0, ">= 0")
        _require(self, "learning_starts", self.learning_starts >= 0, ">= 0")

    def stored_terminal(self, terminated: bool, truncated: bool) -> bool:
        """The done flag a transition is stored with: a true terminal state, and also the
        horizon's end under ``terminal_at_horizon``."""
        return bool(terminated or (truncated and self.terminal_at_horizon))

    def learns_at(self, t: int) -> bool:
        """Whether the loop updates after storing its t-th transition: past the warm-up, and
        once ``learning_starts`` transitions are stored."""
        return t > self.start_steps and t >= self.learning_starts


#: The authors' TD3 (their main.py and agent.py at 1020b15; rows 4-9 of the book's paper-against-code
#: table): 256-128 networks and the five deviations above.
AUTHORS_TD3: dict[str, Any] = {"hidden_sizes": (256, 128), "start_action_std": 0.1, "learning_starts": 1280, "expl_noise_shared": True,
                               "policy_noise_shared": True, "terminal_at_horizon": True}  # fmt: skip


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
    standardize: bool = False
    """Score standardised states ((s - mean) / scale, fixed from random-action states; see eecl_lite.standardize) instead of raw ones."""

    def __post_init__(self) -> None:
        _require_types(self)
        _require(self, "threshold", self.threshold >= 0, "finite and >= 0")
        _require(self, "max_exploration_reward", self.max_exploration_reward >= 0, "finite and >= 0")
        _require(self, "reward_decay", 0 < self.reward_decay <= 1, "in (0, 1]")
        _require(self, "max_states", self.max_states >= 1, ">= 1")


@dataclass(frozen=True)
class RunConfig:
    """One training run: environment, method, seed and budget."""

    env: str = "Lift"
    """'Lift' (robosuite Panda Lift) or a registered Gymnasium continuous-action id, e.g. Pendulum-v1."""
    method: str = "td3"
    """A registered method (eecl_lite/methods): td3 (no bonus), eecl (the paper: bonus of s' added once), eecl-authors-code (the public code: bonus of s from two modules), decay-only (EECL's schedule, no novelty test) or rnd (random network distillation)."""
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
    observation_set: str = "robosuite-1.5.2"
    """Lift only: robosuite-1.5.2 (the installed robosuite's 60-D default) or robosuite-1.4.0 (the 42-D set of the authors' robosuite)."""
    early_eval_every: int = 0
    """Also evaluate every this many steps up to early_eval_until (0: no extra evaluations)."""
    early_eval_until: int = 0
    """Last step of the denser early evaluation schedule."""
    state_sample_every: int = 0
    """Keep every this many-th visited training state (float16, states.npy) for after-the-fact novelty (0: none)."""
    probe_thresholds: tuple[float, ...] = ()
    """Radii of novelty memories that measure the discovery of novel raw states and pay nothing (logged per episode)."""
    probe_thresholds_std: tuple[float, ...] = ()
    """The same on standardised states."""
    torch_threads: int = 1
    """Torch threads of the training process; float reductions depend on it, so it is part of the run."""
    env_backend: str = "fast"
    """Lift only: fast (robosuite minus repeated per-substep work) or robosuite (unmodified); same numbers, so not part of the run's id."""
    setting: str = "benchmark"
    """Lift only: benchmark (robosuite 1.5.2, hard_reset=False) or authors (robosuite 1.4.0 with its hard resets, run by the interpreter of `make setup-authors`; see eecl_lite/tasks/lift_authors.py)."""
    mechanism_at: tuple[int, ...] = ()
    """Steps at which to log the critics' Q on the evaluation's initial states against their discounted returns, and the dead ReLU units (q_probe.csv, dead_units.csv); changes no number."""
    checkpoint_every: int = 5000
    """Write a resumable checkpoint at the first episode end after every this many steps."""
    td3: TD3Config = field(default_factory=TD3Config)
    """TD3 hyperparameters."""
    eecl: EECLConfig = field(default_factory=EECLConfig)
    """EECL hyperparameters (read by the methods that build EECL modules, and by decay-only: its r_max and gamma_e)."""

    def __post_init__(self) -> None:
        _require(self, "method", self.method in method_registry.names(), f"one of {', '.join(method_registry.names())}")
        reads_standardize = "standardize" in method_registry.get(self.method).eecl_fields
        _require(self, "env", isinstance(self.env, str) and self.env != "", "a non-empty environment name")
        _require(self, "observation_set", self.observation_set in OBSERVATION_SETS, f"one of {', '.join(OBSERVATION_SETS)}")
        _require(self, "env_backend", self.env_backend in ENV_BACKENDS, f"one of {', '.join(ENV_BACKENDS)}")
        _require(self, "setting", self.setting in task_registry.settings(), f"one of {', '.join(task_registry.settings())}")
        _require(self, "mechanism_at", isinstance(self.mechanism_at, (tuple, list)) and all(_is_int(v) and v >= 0 for v in self.mechanism_at),
                 "a sequence of steps >= 0")  # fmt: skip
        object.__setattr__(self, "mechanism_at", tuple(sorted(set(self.mechanism_at))))
        for name in ("probe_thresholds", "probe_thresholds_std"):
            value = getattr(self, name)
            _require(self, name, isinstance(value, (tuple, list)) and all(_is_real(v) and math.isfinite(v) and v > 0 for v in value), "a sequence of positive finite radii")
            object.__setattr__(self, name, tuple(float(v) for v in value))
        _require_types(self)
        for name in ("total_steps", "eval_every", "eval_episodes", "horizon", "control_freq", "checkpoint_every", "torch_threads"):
            _require(self, name, getattr(self, name) >= 1, "a positive integer")
        for name in ("early_eval_every", "early_eval_until", "state_sample_every"):
            _require(self, name, getattr(self, name) >= 0, "an integer >= 0")
        _require(self, "seed", 0 <= self.seed < 2**31, "an integer in [0, 2**31)")
        check_env_id(self.env)
        off = [s for s in self.mechanism_at if s > self.total_steps or not (self.evaluates_at(s) or s == self.total_steps)]
        _require(self, "mechanism_at", not off, f"steps the run evaluates at, within its budget (not {off})")
        task = self.task()  # what the task allows, it says (eecl_lite/tasks)
        if task.robosuite_fields:
            if task.controllers is not None:
                _require(self, "controller", self.controller in task.controllers, f"one of {', '.join(task.controllers)} in {task.label}")
            _require(self, "observation_set", self.observation_set in task.observation_sets, f"one of {', '.join(task.observation_sets)} in {task.label}")
            _require(self, "env_backend", self.env_backend in task.backends, f"one of {', '.join(task.backends)} in {task.label}")
        if not task.standardized:  # the fixed standardisation (eecl_lite/standardization.json) was measured elsewhere
            _require(self, "probe_thresholds_std", not self.probe_thresholds_std, f"empty for {task.label} (the fixed standardisation was not measured on it)")
            if reads_standardize and self.eecl.standardize:
                raise ConfigError(f"standardize: the fixed standardisation was not measured on {task.label}")

    def task(self) -> task_registry.Task:
        """The registered task this run trains in (``eecl_lite.task``), from its env and setting."""
        found = task_registry.find(self.env, self.setting)
        if found is None:
            have = [t.setting for t in task_registry.registered() if t.env == self.env] or [t.setting for t in task_registry.registered() if t.env is None]
            raise ConfigError(f"setting must be one {self.env} runs in ({', '.join(have)}), got {self.setting!r}")
        return found

    def evaluates_at(self, step: int) -> bool:
        """Whether the schedule evaluates after ``step`` environment steps (step 0 always)."""
        if step % self.eval_every == 0:
            return True
        return bool(self.early_eval_every) and step <= self.early_eval_until and step % self.early_eval_every == 0

    # -- identity ---------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RunConfig:
        """Inverse of ``to_dict``; unknown keys are an error, missing ones take defaults.

        Fields are matched by name wherever they sit in ``d`` (top level or a ``td3``/``eecl``
        group), so a ``config.json`` written before a field moved between classes still loads.
        """
        flat = {k: v for k, v in d.items() if k not in ("td3", "eecl")}
        for group in ("td3", "eecl"):
            flat.update(d.get(group, {}))
        groups = {cls: {f.name for f in dataclasses.fields(cls)} - {"td3", "eecl"} for cls in (RunConfig, TD3Config, EECLConfig)}
        unknown = sorted(set(flat) - set().union(*groups.values()))
        if unknown:
            raise ConfigError(f"unknown config field(s): {', '.join(unknown)}")
        pick = {c: {k: v for k, v in flat.items() if k in names} for c, names in groups.items()}
        return cls(**pick[RunConfig], td3=TD3Config(**pick[TD3Config]), eecl=EECLConfig(**pick[EECLConfig]))

    def flat(self) -> dict[str, Any]:
        """Every field by its own name, whichever config class holds it (names are unique)."""
        d = self.to_dict()
        flat = {k: v for k, v in d.items() if k not in ("td3", "eecl")}
        flat.update(d["td3"])
        flat.update(d["eecl"])
        return flat

    def identity(self) -> dict[str, Any]:
        """What a run computes, in the canonical form its id hashes; see ``IDENTITY_SCHEMA``."""
        return canonical_identity(self.flat())

    def run_id(self) -> str:
        """A readable, stable name: ``{env}-{method}-s{seed}-{hash of identity}``."""
        blob = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        digest = hashlib.sha256(blob.encode()).hexdigest()[:10]
        return f"{self.env}-{self.method}-s{self.seed}-{digest}"

    def to_argv(self) -> list[str]:
        """The ``train`` flags that rebuild this config (``eecl_lite.cli`` parses them back)."""
        argv: list[str] = []
        for obj in (self, self.td3, self.eecl):
            for f in dataclasses.fields(obj):
                if f.name in ("td3", "eecl"):
                    continue
                flag, value = "--" + f.name.replace("_", "-"), getattr(obj, f.name)
                if isinstance(value, bool):
                    argv.append(flag if value else "--no-" + f.name.replace("_", "-"))
                elif isinstance(value, tuple):
                    if value:  # an empty sequence is the default of the sequences that may be empty
                        argv += [flag, *(repr(v) if isinstance(v, float) else str(v) for v in value)]
                else:
                    argv += [flag, repr(value) if isinstance(value, float) else str(value)]
        return argv

    @classmethod
    def from_argv(cls, argv: list[str]) -> RunConfig:
        """The config ``to_argv`` flags describe (the CLI parses the same flags with help and errors)."""
        types = {f.name: f.type for c in (RunConfig, TD3Config, EECLConfig) for f in dataclasses.fields(c) if f.name not in ("td3", "eecl")}
        values: dict[str, Any] = {}
        i = 0
        while i < len(argv):
            flag = argv[i]
            name = flag.removeprefix("--").replace("-", "_")
            if name.startswith("no_") and types.get(name[3:]) == "bool":
                values[name[3:]], i = False, i + 1
                continue
            if not flag.startswith("--") or name not in types:
                raise ConfigError(f"unknown flag {flag!r}")
            kind, j = types[name], i + 1
            while j < len(argv) and not argv[j].startswith("--"):
                j += 1
            args = argv[i + 1 : j]
            if kind == "bool":
                values[name] = True
            elif kind.startswith("tuple["):
                values[name] = tuple((int if "int" in kind else float)(a) for a in args)
            elif len(args) != 1:
                raise ConfigError(f"{name} takes one value, got {args}")
            else:
                values[name] = {"int": int, "float": float}.get(kind, str)(args[0])
            i = j
        return cls.from_dict(values)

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


def check_env_id(env_id: str) -> None:
    """Raise ``ConfigError`` unless a registered task names ``env_id`` (e.g. 'Lift') or it is a registered Gymnasium id."""
    if any(t.env == env_id for t in task_registry.registered()):
        return
    import gymnasium as gym

    if env_id not in gym.envs.registry:
        raise ConfigError(f"env: unknown environment {env_id!r}: use 'Lift' or a registered Gymnasium id such as 'Pendulum-v1'")


# -- identity ------------------------------------------------------------------------------
#: Version of the identity rule. Schema 1 is the rule every committed run was named by; it is
#: frozen below as data (not read from the classes), so moving a field between config classes
#: or adding one leaves every id as it was.
IDENTITY_SCHEMA = 1
#: Fields that cannot change a run's numbers: never part of its identity.
NOT_IDENTITY = frozenset({"checkpoint_every", "mechanism_at"})  # mechanism_at only logs
#: Leaves the identity where its task proves its backends identical (``Task.identical_backends``).
_BACKEND = "env_backend"
#: Schema 1's layout: the fields it hashed and the group each sat in.
_SCHEMA1_GROUPS: dict[str, tuple[str, ...]] = {
    "": ("env", "method", "seed", "total_steps", "eval_every", "eval_episodes", "horizon", "reward_shaping", "control_freq", "controller"),
    "td3": ("hidden_sizes", "actor_lr", "critic_lr", "critic_weight_decay", "batch_size", "buffer_size", "discount", "tau",
            "policy_noise", "noise_clip", "policy_freq", "start_steps", "expl_noise"),
    "eecl": ("threshold", "max_exploration_reward", "reward_decay", "max_states"),
}  # fmt: skip
_LIFT_ONLY = ("horizon", "reward_shaping", "control_freq", "controller", "observation_set", "setting")
_BONUS_FIELDS = frozenset(_SCHEMA1_GROUPS["eecl"]) | {"standardize"}
#: Fields added after schema 1, each with its neutral value: the value that computes exactly what
#: runs computed before the field existed. At that value a field is left out of the identity, so
#: adding it renamed nothing; at any other value it joins the identity under "added".
ADDED_FIELDS: dict[str, Any] = {
    "observation_set": "robosuite-1.5.2",
    "early_eval_every": 0,
    "early_eval_until": 0,
    "state_sample_every": 0,
    "probe_thresholds": (),
    "probe_thresholds_std": (),
    "torch_threads": 1,  # the committed runs all trained with one torch thread
    "standardize": False,
    "arithmetic": "exact",
    "setting": "benchmark",
    "start_action_std": 0.0,
    "learning_starts": 0,
    "expl_noise_shared": False,
    "policy_noise_shared": False,
    "terminal_at_horizon": False,
}


def canonical_identity(flat: dict[str, Any]) -> dict[str, Any]:
    """The canonical form of a run's identity, from its fields by name (``RunConfig.flat``).

    Fields that do not apply are dropped (the bonus knobs a method does not read: its entry's
    ``eecl_fields``; Lift settings for other envs); schema-1 fields keep schema 1's nesting, later
    fields at their neutral value are omitted, and the others go under ``"added"``, with the
    method's own fixed options (``Method.identity``).
    """
    flat = {k: list(v) if isinstance(v, tuple) else v for k, v in flat.items() if k not in NOT_IDENTITY}
    task = task_registry.find(flat["env"], flat.get("setting", "benchmark"))
    if task is None:
        raise ConfigError(f"identity: no task runs env {flat['env']!r} in setting {flat.get('setting')!r}")
    backend = flat.pop(_BACKEND, None)
    unknown = set(flat) - {n for names in _SCHEMA1_GROUPS.values() for n in names} - set(ADDED_FIELDS)
    if unknown:
        raise ConfigError(f"identity: field(s) {', '.join(sorted(unknown))} need an identity rule (ADDED_FIELDS or NOT_IDENTITY)")
    entry = method_registry.get(flat["method"])
    drop: set[str] = set(_BONUS_FIELDS - entry.eecl_fields)
    if not task.robosuite_fields:
        drop |= set(_LIFT_ONLY)
    ident: dict[str, Any] = {}
    for group, names in _SCHEMA1_GROUPS.items():
        values = {n: flat[n] for n in names if n not in drop}
        if group == "":
            ident.update(values)
        elif values:
            ident[group] = values
    neutral = {n: list(v) if isinstance(v, tuple) else v for n, v in ADDED_FIELDS.items()}
    added = {n: flat[n] for n in neutral if n in flat and n not in drop and flat[n] != neutral[n]}
    added.update(_jsonable(entry.identity()))
    if backend is not None and backend not in task.identical_backends:  # a backend not proven identical names other runs
        added[_BACKEND] = backend
    if added:
        ident["added"] = added
    return ident


def _jsonable(value: Any) -> Any:
    """Tuples as lists, as ``json`` writes them, so an id is the same from a config or its file."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    return [_jsonable(v) for v in value] if isinstance(value, (tuple, list)) else value


# -- validation ------------------------------------------------------------------------------
def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_real(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _require_types(obj: object) -> None:
    """Each field holds its declared type: integers stay integers (2.5 is refused, not truncated),
    floats are finite real numbers (an int is accepted and stored as a float)."""
    for f in dataclasses.fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if f.type == "int":
            _require(obj, f.name, _is_int(value), "an integer")
        elif f.type == "float":
            _require(obj, f.name, _is_real(value) and math.isfinite(value), "a finite number")
            object.__setattr__(obj, f.name, float(value))
        elif f.type == "bool":
            _require(obj, f.name, isinstance(value, bool), "true or false")
        elif f.type == "str":
            _require(obj, f.name, isinstance(value, str), "a string")


def _require(obj: object, name: str, ok: bool, expected: str) -> None:
    value = getattr(obj, name)
    if isinstance(value, float) and math.isnan(value):
        ok = False
    if not ok:
        raise ConfigError(f"{name} must be {expected}, got {value!r}")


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
