"""A finished run's final policy, evaluated again: its logged final evaluation replayed, then 100 fixed initial states.

One evaluation of ten episodes is a noisy endpoint for a handful of seeds; the committed final
policy (``policy.npz``) can be evaluated on many more initial states by inference alone. First the
logged final evaluation is replayed (the same ten seeded initial states): on the CPU type that
trained the run it matches the log exactly, which shows the policy file and the environment are
the run's own. Then ``EPISODES`` episodes from initial states that are the same for every run
(reset seeds ``episode_seed(FIXED_SEED, j)``). Written into the run folder:

* ``final_eval.csv``: one row per episode of the 100 (``episode``, ``return``, ``length``,
  ``success_steps``, ``longest_success``);
* ``final_eval.json``: whether the replay matched, the CPU types (training and here), the policy
  file and the mean; on another CPU type it says the replay is a new sample, not a check.

``python -m eecl_lite.final_eval data/runs`` evaluates every finished run of at least
``--min-steps`` steps that has no ``final_eval.csv`` yet (inference only: one torch thread, no
training).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from threadpoolctl import threadpool_limits

from eecl_lite import run_folder as rf
from eecl_lite.envs import run_env
from eecl_lite.train import EVAL_EPISODE_COLUMNS, evaluate
from eecl_lite.video import load_policy

__all__ = ["EPISODES", "FIXED_SEED", "CSV", "SUMMARY", "evaluate_final", "main"]

EPISODES = 100
#: The base seed of the 100 initial states, the same for every run (and unlike any run's seed + 100).
FIXED_SEED = 1_000_003
CSV, SUMMARY = rf.FINAL_EVAL, rf.FINAL_EVAL_SUMMARY


class _Policy:
    """The ``select_action`` that ``train.evaluate`` calls, from a loaded actor."""

    def __init__(self, actor: torch.nn.Module) -> None:
        self.actor = actor

    @torch.no_grad()
    def select_action(self, state: np.ndarray) -> np.ndarray:
        return self.actor(torch.as_tensor(state, dtype=torch.float32).reshape(1, -1))[0].numpy()


def evaluate_final(run_dir: str | Path, episodes: int = EPISODES) -> dict[str, Any]:
    """Replay the run's logged final evaluation, then evaluate its final policy on ``episodes``
    fixed initial states; write ``final_eval.csv`` and ``final_eval.json``; return the summary.

    :raises FileNotFoundError: the run has not finished (no ``result.json`` or policy).
    """
    run_dir = Path(run_dir)
    if not (run_dir / rf.RESULT).exists():
        raise FileNotFoundError(f"{run_dir.name}: not finished (no {rf.RESULT}); only a finished run's final policy is evaluated")
    actor, config, source = load_policy(run_dir)
    meta = json.loads((run_dir / rf.CONFIG).read_text())
    logged = pd.read_csv(run_dir / rf.EVAL_EPISODES, float_precision="round_trip")
    final_step = int(logged["step"].max())
    logged = logged[logged["step"] == final_step].sort_values("episode")
    threads = torch.get_num_threads()
    env = run_env(config)
    began = time.perf_counter()
    try:
        with threadpool_limits(limits=1, user_api="blas"):
            torch.set_num_threads(config.torch_threads)  # the run's own: another would sum in another order
            _, replay = evaluate(_Policy(actor), env, config.seed + 100, len(logged))
            _, rows = evaluate(_Policy(actor), env, FIXED_SEED, episodes)
    finally:
        torch.set_num_threads(threads)
        env.close()
    # The logged final evaluation ran where the run's last sitting trained (older runs name only their first machine).
    sittings = json.loads((run_dir / rf.RESULT).read_text()).get("sittings") or [{}]
    trained_on = sittings[-1].get("cpu_type") or meta["provenance"].get("cpu_type")
    if trained_on is None:  # older runs: the machine line "<system> <cpu type>, <n> cores"
        machine = meta["provenance"].get("machine", "")
        trained_on = machine.split(" ", 1)[-1].rsplit(", ", 1)[0] if machine else None
    same_cpu = trained_on == rf.cpu_type()
    matches = [r["return"] for r in replay] == logged["return"].tolist() and [r["longest_success"] for r in replay] == logged["longest_success"].tolist()
    summary = {
        "run_id": config.run_id(), "step": final_step, "policy_file": source, "episodes": episodes, "fixed_seed": FIXED_SEED,
        "return_mean": float(np.mean([r["return"] for r in rows])), "trained_on": trained_on, "evaluated_on": rf.cpu_type(),
        "replay_matches_log": bool(matches), "replay_returns": [r["return"] for r in replay], "logged_returns": logged["return"].tolist(),
        "note": ("the logged final evaluation replayed exactly" if matches else
                 "the replay of the logged final evaluation differs from the log" + ("" if same_cpu else
                 " (another CPU type: its float kernels round differently, so these episodes are a new sample of the policy)")),
        "seconds": round(time.perf_counter() - began, 1), "when": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }  # fmt: skip
    rf.write_csv(run_dir / CSV, [{k: r[k] for k in EVAL_EPISODE_COLUMNS if k != "step"} for r in rows], [c for c in EVAL_EPISODE_COLUMNS if c != "step"])
    rf.write_json(run_dir / SUMMARY, summary)
    return summary


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eecl_lite.final_eval", description=__doc__.splitlines()[0])
    parser.add_argument("store", type=Path, help="a run store (e.g. data/runs)")
    parser.add_argument("--min-steps", type=int, default=500_000, help="only runs of at least this budget (default 500000)")
    parser.add_argument("--episodes", type=int, default=EPISODES, help=f"initial states (default {EPISODES})")
    parser.add_argument("--again", action="store_true", help="evaluate runs that already have final_eval.csv too")
    args = parser.parse_args(argv)
    if not args.store.is_dir():
        parser.error(f"{args.store} is not a run store (no such folder)")
    todo = []
    for folder in sorted(p.parent for p in args.store.glob(f"*/{rf.RESULT}")):
        steps = int(json.loads((folder / rf.RESULT).read_text())["steps"])
        if steps >= args.min_steps and (args.again or not (folder / CSV).exists()):
            todo.append(folder)
    print(f"{len(todo)} finished run(s) to evaluate in {args.store}", flush=True)
    for folder in todo:
        s = evaluate_final(folder, args.episodes)
        print(f"{folder.name}: mean return {s['return_mean']:.1f} over {s['episodes']} initial states; {s['note']} ({s['seconds']} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
