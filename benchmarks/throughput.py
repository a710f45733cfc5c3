"""Training throughput on Panda Lift: eecl_lite's TD3 (and TD3+EECL) against Stable-Baselines3's TD3.

Measured side by side in one run, one torch thread and one BLAS thread per process. The
training-phase rate is what matters for long runs, so the warm-up is subtracted: each learner is
timed for ``warmup`` steps and for ``warmup + steps`` steps, and the rate is ``steps`` over the
difference. Evaluation is excluded (eecl_lite's own phase timers). Then two eecl_lite processes
at once against one, for the scaling of sweeps over the two cores.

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

RESULTS = Path(__file__).resolve().parent / "results"
HORIZON = 200


def ours(method: str, total: int, seed: int = 0) -> dict:
    """Wall seconds of ``total`` training steps (evaluation excluded) and the phase timers."""
    import torch

    torch.set_num_threads(1)
    from eecl_lite import RunConfig
    from eecl_lite.train import train

    config = RunConfig(env="Lift", method=method, seed=seed, total_steps=total, eval_every=10**9, eval_episodes=1, horizon=HORIZON)
    with tempfile.TemporaryDirectory() as tmp:
        result = json.loads((train(config, tmp, progress=False) / "result.json").read_text())
    timers = result["time_s"]
    return {"train_s": result["wall_s"] - timers["eval"], **{f"{k}_s": v for k, v in timers.items()}}


def sb3(total: int, seed: int = 0) -> dict:
    import numpy as np
    import torch

    torch.set_num_threads(1)
    from stable_baselines3 import TD3
    from stable_baselines3.common.noise import NormalActionNoise

    from eecl_lite.envs import make_env

    env = make_env("Lift", horizon=HORIZON)
    model = TD3("MlpPolicy", env, learning_rate=1e-3, buffer_size=1_000_000, learning_starts=1000, batch_size=128, tau=0.005,
                gamma=0.99, train_freq=1, gradient_steps=1, policy_delay=2, target_policy_noise=0.2, target_noise_clip=0.5,
                action_noise=NormalActionNoise(np.zeros(7), 0.1 * np.ones(7)), policy_kwargs={"net_arch": [400, 300]},
                seed=seed, device="cpu", verbose=0)  # fmt: skip
    start = time.perf_counter()
    model.learn(total_timesteps=total)
    return {"train_s": time.perf_counter() - start}


def job(spec: tuple[str, str, int]) -> dict:
    impl, method, total = spec
    out = sb3(total) if impl == "sb3" else ours(method, total)
    return {"impl": impl, "method": method, "total_steps": total, **out}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1500, help="timed training steps after the 1000-step warm-up")
    args = parser.parse_args()
    warm, full = 1000, 1000 + args.steps
    specs = [(impl, method, n) for n in (warm, full) for impl, method in (("eecl_lite", "td3"), ("eecl_lite", "eecl"), ("sb3", "td3"))]
    rows = []
    with mp.get_context("spawn").Pool(1) as pool:  # one at a time: nothing else competes for the core
        for spec in specs:
            rows.append(pool.apply(job, (spec,)))
            print(rows[-1], flush=True)
    # Two eecl_lite processes at once, for the scaling of a sweep over both cores.
    with mp.get_context("spawn").Pool(2) as pool:
        start = time.perf_counter()
        pair = pool.map(job, [("eecl_lite", "td3", full)] * 2)
        pair_wall = time.perf_counter() - start
    import pandas as pd

    df = pd.DataFrame(rows)
    rates = []
    for (impl, method), g in df.groupby(["impl", "method"]):
        t = g.set_index("total_steps")["train_s"]
        rate = args.steps / (t[full] - t[warm])
        rates.append({"impl": impl, "method": method, "train_steps_per_s": rate})
        if impl == "eecl_lite":
            g2 = g.set_index("total_steps")
            for phase in ("env", "act", "sample", "update", "eecl"):
                rates[-1][f"{phase}_ms_per_step"] = (g2.loc[full, f"{phase}_s"] - g2.loc[warm, f"{phase}_s"]) / args.steps * 1e3
    rates = pd.DataFrame(rates)
    single = df[(df.impl == "eecl_lite") & (df.method == "td3") & (df.total_steps == full)]["train_s"].iloc[0]
    scaling = {"one_process_steps_per_s": full / single, "two_processes_steps_per_s": 2 * full / pair_wall,
               "pair_train_s": [p["train_s"] for p in pair]}  # fmt: skip
    scaling["ratio"] = scaling["two_processes_steps_per_s"] / scaling["one_process_steps_per_s"]
    RESULTS.mkdir(exist_ok=True)
    rates.to_csv(RESULTS / "throughput.csv", index=False)
    from eecl_lite.train import provenance

    (RESULTS / "throughput.json").write_text(json.dumps({**provenance(), "steps": args.steps, "scaling": scaling}, indent=2) + "\n")
    print(rates.round(2).to_string(index=False))
    sb3_rate = rates.query("impl == 'sb3'")["train_steps_per_s"].iloc[0]
    for method in ("td3", "eecl"):
        r = rates.query("impl == 'eecl_lite' and method == @method")["train_steps_per_s"].iloc[0]
        print(f"eecl_lite {method} / SB3 TD3 training steps/s: {r / sb3_rate:.2f}x (target 1.6x)")
    print(f"two processes / one process: {scaling['ratio']:.2f}x (target 1.8x)")


if __name__ == "__main__":
    main()
