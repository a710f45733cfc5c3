"""Training throughput on Panda Lift: eecl_lite's TD3 (and TD3+EECL, and TD3 with the opt-in
bf16-autocast arithmetic) against Stable-Baselines3's TD3.

SB3 runs twice: on robosuite's own Lift step (``env_backend="robosuite"``, what a user would
run instead; the headline ratio) and on eecl_lite's fast step, which gives the same numbers,
so that the two learners are compared apart from the environment.

Measured side by side in one run, one torch thread and one BLAS thread per process. The
training-phase rate is what matters for long runs, so the warm-up is subtracted: each learner is
timed for ``warmup`` steps and for ``warmup + steps`` steps, and the rate is ``steps`` over the
difference. Evaluation is excluded (eecl_lite's own phase timers). The environment's share is
timed inside ``env.step`` for both libraries, so what each learner adds can be compared apart
from robosuite, whose cost depends on where the policy drives the arm.

Then the scaling of sweeps over the two cores: two eecl_lite processes at once against one (each
process's own training time, so starting Python and importing robosuite is not counted), beside
what the machine itself gives two processes on pure matrix products and on pure Python.

    python benchmarks/throughput.py [--steps 1500]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import multiprocessing as mp
import tempfile
import time
from pathlib import Path

import gymnasium as gym

RESULTS = Path(__file__).resolve().parent / "results"
HORIZON = 200


def ours(method: str, total: int, seed: int = 0, arithmetic: str = "exact") -> dict:
    """Wall seconds of ``total`` training steps (evaluation excluded) and the phase timers."""
    import torch

    torch.set_num_threads(1)
    from eecl_lite import RunConfig
    from eecl_lite.train import train

    config = RunConfig(env="Lift", method=method, seed=seed, total_steps=total, eval_every=10**9, eval_episodes=1, horizon=HORIZON).replace(arithmetic=arithmetic)
    with tempfile.TemporaryDirectory() as tmp:
        began = time.time()
        result = json.loads((train(config, tmp, progress=False) / "result.json").read_text())
        ended = time.time()
    timers = result["time_s"]
    return {"train_s": result["wall_s"] - timers["eval"], "began": began, "ended": ended, "pid": os.getpid(),
            **{f"{k}_s": v for k, v in timers.items()}}  # fmt: skip


def sb3(total: int, backend: str, seed: int = 0) -> dict:
    import numpy as np
    import torch

    torch.set_num_threads(1)
    from stable_baselines3 import TD3
    from stable_baselines3.common.noise import NormalActionNoise

    from eecl_lite.envs import make_env

    env = TimedEnv(make_env("Lift", horizon=HORIZON, seed=seed, env_backend=backend))
    model = TD3("MlpPolicy", env, learning_rate=1e-3, buffer_size=1_000_000, learning_starts=1000, batch_size=128, tau=0.005,
                gamma=0.99, train_freq=1, gradient_steps=1, policy_delay=2, target_policy_noise=0.2, target_noise_clip=0.5,
                action_noise=NormalActionNoise(np.zeros(7), 0.1 * np.ones(7)), policy_kwargs={"net_arch": [400, 300]},
                seed=seed, device="cpu", verbose=0)  # fmt: skip
    start = time.perf_counter()
    model.learn(total_timesteps=total)
    return {"train_s": time.perf_counter() - start, "env_s": env.seconds}


class TimedEnv(gym.Wrapper):
    """Adds up the wall time spent inside ``step``."""

    seconds = 0.0

    def step(self, action):
        start = time.perf_counter()
        out = self.env.step(action)
        self.seconds += time.perf_counter() - start
        return out


def env_only(steps: int, backend: str) -> dict:
    """The Lift env alone under uniformly random actions: the anchors' 'env only' figure."""
    import numpy as np

    from eecl_lite.envs import make_env

    env, rng = make_env("Lift", horizon=HORIZON, seed=0, env_backend=backend), np.random.default_rng(0)
    env.reset(seed=0)
    start = time.perf_counter()
    for t in range(steps):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 7).astype(np.float32))
        if terminated or truncated:
            env.reset(seed=t)
    return {"train_s": time.perf_counter() - start}


def spin(kind: str, seconds: float = 8.0) -> float:
    """Work units per second of pure matrix products or pure Python, for the machine's scaling."""
    import torch

    torch.set_num_threads(1)
    a, b = torch.randn(128, 400), torch.randn(400, 300)
    start, n = time.perf_counter(), 0
    while time.perf_counter() - start < seconds:
        if kind == "matrix products":
            torch.mm(a, b)
        else:
            sum(range(20_000))
        n += 1
    return n / (time.perf_counter() - start)


def job(spec: tuple[str, str, int]) -> dict:
    impl, method, total = spec
    if impl.startswith("sb3"):
        out = sb3(total, "fast" if impl == "sb3 on the fast env" else "robosuite")
    elif impl.startswith("env alone"):
        out = env_only(total, impl.removeprefix("env alone, "))
    else:
        out = ours(method, total, arithmetic=impl.removeprefix("eecl_lite").removeprefix(", ") or "exact")
    return {"impl": impl, "method": method, "total_steps": total, **out}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1500, help="timed training steps after the 1000-step warm-up")
    args = parser.parse_args()
    warm, full = 1000, 1000 + args.steps
    learners = (("eecl_lite", "td3"), ("eecl_lite", "eecl"), ("eecl_lite, bf16-autocast", "td3"), ("sb3", "td3"), ("sb3 on the fast env", "td3"))
    specs = [(impl, method, n) for n in (warm, full) for impl, method in learners]
    specs += [(f"env alone, {backend}", "random actions", args.steps) for backend in ("robosuite", "fast")]
    rows = []
    # One job at a time, each in a fresh process, so no run inherits another's warmed-up torch.
    with mp.get_context("spawn").Pool(1, maxtasksperchild=1) as pool:
        for spec in specs:
            rows.append(pool.apply(job, (spec,)))
            print(rows[-1], flush=True)
        machine_one = {kind: pool.apply(spin, (kind,)) for kind in ("matrix products", "pure Python")}
    # Two eecl_lite processes at once, for the scaling of a sweep over both cores.
    with mp.get_context("spawn").Pool(2) as pool:
        pair = pool.map(job, [("eecl_lite", "td3", full)] * 2, chunksize=1)
        machine_two = {kind: sum(pool.map(spin, [kind] * 2, chunksize=1)) for kind in ("matrix products", "pure Python")}
    import pandas as pd

    df = pd.DataFrame(rows)
    env_alone = {impl.removeprefix("env alone, "): g.iloc[0] for impl, g in df[df.impl.str.startswith("env alone")].groupby("impl")}
    df = df[~df.impl.str.startswith("env alone")]
    rates = []
    for (impl, method), g in df.groupby(["impl", "method"]):
        g = g.set_index("total_steps")
        per_step = lambda col: (g.loc[full, col] - g.loc[warm, col]) / args.steps  # noqa: B023,E731
        row = {"impl": impl, "method": method, "train_steps_per_s": 1 / per_step("train_s"), "env_ms_per_step": per_step("env_s") * 1e3}
        row["learner_ms_per_step"] = (per_step("train_s") - per_step("env_s")) * 1e3  # all but env.step (resets count here, alike for both)
        if impl.startswith("eecl_lite"):
            for phase in ("act", "sample", "update", "eecl"):
                row[f"{phase}_ms_per_step"] = per_step(f"{phase}_s") * 1e3
        rates.append(row)
    rates = pd.DataFrame(rates)
    # Both sides timed the same way: from entering train() to its return, evaluation included
    # (one episode at step 0), Python start-up and imports excluded.
    single = df[(df.impl == "eecl_lite") & (df.method == "td3") & (df.total_steps == full)].iloc[0]
    if pair[0]["pid"] == pair[1]["pid"]:
        raise SystemExit("the two concurrent runs landed in one process; the scaling figure would be meaningless")
    overlap = min(p["ended"] for p in pair) - max(p["began"] for p in pair)
    span = max(p["ended"] for p in pair) - min(p["began"] for p in pair)
    scaling = {
        "one_process_steps_per_s": full / (single["ended"] - single["began"]),
        "two_processes_steps_per_s": 2 * full / span,
        "overlap_fraction": overlap / span,
        "machine": {kind: machine_two[kind] / machine_one[kind] for kind in machine_one},
    }  # fmt: skip
    scaling["ratio"] = scaling["two_processes_steps_per_s"] / scaling["one_process_steps_per_s"]
    env_only_ms = {backend: row["train_s"] / args.steps * 1e3 for backend, row in env_alone.items()}
    RESULTS.mkdir(exist_ok=True)
    rates.to_csv(RESULTS / "throughput.csv.tmp", index=False)
    (RESULTS / "throughput.csv.tmp").replace(RESULTS / "throughput.csv")
    from eecl_lite.run_folder import provenance

    meta = {**provenance(), "steps": args.steps, "env_only_ms_per_step": env_only_ms, "scaling": scaling}
    (RESULTS / "throughput.json").write_text(json.dumps(meta, indent=2) + "\n")
    print(rates.round(2).to_string(index=False))
    print(f"Lift env alone, random actions: robosuite {env_only_ms['robosuite']:.2f} ms/step, fast {env_only_ms['fast']:.2f} ms/step")
    for sb3_impl in ("sb3", "sb3 on the fast env"):
        sb3_row = rates.query("impl == @sb3_impl").iloc[0]
        for method in ("td3", "eecl"):
            r = rates.query("impl == 'eecl_lite' and method == @method").iloc[0]
            print(f"eecl_lite {method} / {sb3_impl} TD3 training steps/s: {r.train_steps_per_s / sb3_row.train_steps_per_s:.2f}x"
                  + (" (target 2x)" if sb3_impl == "sb3" and method == "td3" else "")
                  + f"; time per step outside env.step {sb3_row.learner_ms_per_step:.2f} / {r.learner_ms_per_step:.2f} ms "
                  f"= {sb3_row.learner_ms_per_step / r.learner_ms_per_step:.2f}x")  # fmt: skip
        opt_in = rates.query("impl == 'eecl_lite, bf16-autocast'").iloc[0]
        print(f"eecl_lite td3, opt-in bf16-autocast / {sb3_impl} TD3 training steps/s: {opt_in.train_steps_per_s / sb3_row.train_steps_per_s:.2f}x"
              + (" (target 3x)" if sb3_impl == "sb3" else ""))  # fmt: skip
    print(f"two processes / one process: {scaling['ratio']:.2f}x; the machine itself: "
          + ", ".join(f"{k} {v:.2f}x" for k, v in scaling["machine"].items()))


if __name__ == "__main__":
    main()
