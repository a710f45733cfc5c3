"""Lift env step: the fast backend against robosuite's own, interleaved in one process.

Both backends step the same seeded episodes with the same uniformly random actions (study
settings: horizon 500, OSC_POSE, the 42-D observation set); rounds alternate between them so
drift on a shared machine hits both alike. Writes benchmarks/results/env_step.csv (one row per
round) and env_step.json (medians, the ratio and its spread over rounds, and where a fast step's
time goes); checks on the way that both backends returned the same observations.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
import pandas as pd

RESULTS = Path(__file__).resolve().parent / "results"


def split(env, actions: np.ndarray, seed: int) -> dict[str, float]:
    """Where a fast step's time goes, in ms per step: the substep that takes the action
    (robosuite's own code), the 24 flat substeps, the observable updates, and everything else
    (MuJoCo's physics, rewards, observations, the wrappers). Each part is timed around its call,
    which adds a few perf_counter calls per substep."""
    raw = env.unwrapped.robosuite_env
    spent = {"action substep": 0.0, "24 flat substeps": 0.0, "observable updates": 0.0}

    def timed(fn, part_of):
        def call(*args, **kwargs):
            t = time.perf_counter()
            out = fn(*args, **kwargs)
            spent[part_of(*args, **kwargs)] += time.perf_counter() - t
            return out

        return call

    env.reset(seed=seed)  # shortcuts are rebuilt at a reset, so the timers go on after it
    raw._pre_action = timed(raw._pre_action, lambda action, policy_step=False: "action substep" if policy_step else "24 flat substeps")
    raw._update_observables = timed(raw._update_observables, lambda force=False: "observable updates")
    start = time.perf_counter()
    for a in actions:
        env.step(a)
    total = time.perf_counter() - start
    env.reset(seed=seed)  # back to the untimed shortcuts
    out = {k: v / len(actions) * 1e3 for k, v in spent.items()}
    out["everything else (physics, reward, observations, wrappers)"] = total / len(actions) * 1e3 - sum(out.values())
    return out


def main(rounds: int = 7, steps: int = 400) -> None:
    from eecl_lite.envs import episode_seed, make_env
    from eecl_lite.run_folder import provenance

    envs = {b: make_env("Lift", horizon=500, seed=0, observation_set="robosuite-1.4.0", env_backend=b) for b in ("robosuite", "fast")}
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, 7)).astype(np.float32)
    rows = []
    for r in range(rounds):
        outputs = {}
        for backend in (("robosuite", "fast") if r % 2 == 0 else ("fast", "robosuite")):
            env = envs[backend]
            env.reset(seed=episode_seed(0, r))
            obs = []
            t0 = time.perf_counter()
            for a in actions:
                obs.append(env.step(a)[0])
            rows.append({"round": r, "backend": backend, "ms_per_step": (time.perf_counter() - t0) / steps * 1e3})
            outputs[backend] = np.asarray(obs)
        if not np.array_equal(outputs["fast"], outputs["robosuite"]):
            raise SystemExit("the backends' observations differ: the fast backend is not exact here")
    df = pd.DataFrame(rows)
    RESULTS.mkdir(exist_ok=True)
    df.to_csv(RESULTS / "env_step.csv", index=False)
    wide = df.pivot(index="round", columns="backend", values="ms_per_step")
    ratios = wide["robosuite"] / wide["fast"]
    summary = {"ms_per_step_median": wide.median().to_dict(), "ratio_median": float(ratios.median()),
               "ratio_min": float(ratios.min()), "ratio_max": float(ratios.max()), "rounds": rounds, "steps_per_round": steps,
               "machine": provenance()["machine"], "fast_step_split_ms": split(envs["fast"], actions, episode_seed(0, rounds))}  # fmt: skip
    (RESULTS / "env_step.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"robosuite {summary['ms_per_step_median']['robosuite']:.2f} ms/step, fast {summary['ms_per_step_median']['fast']:.2f} ms/step: "
          f"{summary['ratio_median']:.2f}x (rounds {summary['ratio_min']:.2f}-{summary['ratio_max']:.2f}x), identical observations")
    print("a fast step, by part (ms): " + ", ".join(f"{k} {v:.2f}" for k, v in summary["fast_step_split_ms"].items()))


if __name__ == "__main__":
    main()
