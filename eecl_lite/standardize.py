"""Standardised states for the novelty test: ``(s - mean) / scale``, fixed once and for all.

Lift's raw observation mixes units (joint velocities of several rad/s beside cube coordinates
in metres), so a Euclidean radius on it measures mostly the fastest-moving parts. Dividing each
coordinate by its spread under uniformly random actions puts every part on one scale. The mean
and scale were computed once from random-action states (``python -m eecl_lite.standardize``,
which also writes the states to ``data/novelty``) and are stored with the code in
``standardization.json``: the transform never changes during or between runs, so the bonus works
from step 0 as the paper's does, and a run's numbers do not depend on what it has seen.
"""

from __future__ import annotations

import argparse
import json
import sys
from functools import cache
from pathlib import Path

import numpy as np

__all__ = ["Standardizer", "collect_random_states", "observation_keep", "STATS_FILE"]

STATS_FILE = Path(__file__).with_name("standardization.json")
DATA = Path(__file__).resolve().parent.parent / "data" / "novelty"
MIN_SCALE = 1e-6  # a coordinate that random actions never move keeps its raw scale


@cache
def _stats() -> dict:
    if not STATS_FILE.exists():
        raise FileNotFoundError(f"{STATS_FILE} is missing; run `python -m eecl_lite.standardize` to create it")
    return json.loads(STATS_FILE.read_text())


class Standardizer:
    """The fixed affine map of one observation set: ``(s - mean) / scale``, in float64."""

    def __init__(self, observation_set: str, state_dim: int) -> None:
        sets = _stats()["sets"]
        if observation_set not in sets:
            raise ValueError(f"no standardisation for observation set {observation_set!r} (have: {', '.join(sets)})")
        self.mean = np.asarray(sets[observation_set]["mean"], dtype=np.float64)
        self.scale = np.asarray(sets[observation_set]["scale"], dtype=np.float64)
        if self.mean.shape != (state_dim,):
            raise ValueError(f"standardisation of {observation_set} has {self.mean.size} entries, states have {state_dim}")

    def __call__(self, state: np.ndarray) -> np.ndarray:
        return (np.asarray(state, dtype=np.float64) - self.mean) / self.scale


def collect_random_states(episodes: int, horizon: int = 500, seed: int = 0) -> np.ndarray:
    """Lift states (the full 1.5.2 set, float32) under uniformly random actions, the study's env
    settings, ``episodes`` episodes of ``horizon`` steps; the initial states are included."""
    from eecl_lite.envs import episode_seed, make_env

    env = make_env("Lift", horizon=horizon, seed=seed)
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    states = []
    for j in range(episodes):
        obs, _ = env.reset(seed=episode_seed(seed + 10_000, j))
        states.append(obs)
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(rng.uniform(low, high).astype(np.float32))
            states.append(obs)
            done = terminated or truncated
    env.close()
    return np.asarray(states, dtype=np.float32)


def observation_keep(observation_set: str) -> np.ndarray:
    """Columns of a full (robosuite 1.5.2) Lift observation that ``observation_set`` keeps."""
    from eecl_lite.envs import make_env

    env = make_env("Lift", horizon=10, observation_set=observation_set)
    keep = env.get_wrapper_attr("_keep")
    env.close()
    return np.arange(60) if keep is None else keep


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eecl_lite.standardize", description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--horizon", type=int, default=500)
    args = parser.parse_args(argv)
    from eecl_lite.envs import OBSERVATION_PARTS

    states = collect_random_states(args.episodes, args.horizon)
    DATA.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(DATA / "random_states.npz", states=states)
    sets = {}
    for name in OBSERVATION_PARTS:
        x = states[:, observation_keep(name)].astype(np.float64)
        scale = x.std(axis=0)
        sets[name] = {"mean": x.mean(axis=0).tolist(), "scale": np.where(scale < MIN_SCALE, 1.0, scale).tolist()}
    STATS_FILE.write_text(json.dumps({
        "source": f"python -m eecl_lite.standardize --episodes {args.episodes} --horizon {args.horizon}",
        "states": len(states), "sets": sets,
    }, indent=1) + "\n")  # fmt: skip
    print(f"{len(states)} states -> {DATA / 'random_states.npz'}, {STATS_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
