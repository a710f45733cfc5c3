"""Why a long run trains slower than a fresh one: subnormal numbers and dead units, measured.

The sweep's TD3 update costs several times what ``update_time.py`` measures on a fresh agent.
This loads a late checkpoint of a study run (networks, Adam moments, replay buffer) and, in one
process on one thread, times in interleaved rounds:

* ``update, fresh agent`` -- the same networks freshly initialised, on the run's own batches;
* ``update, late agent`` -- the checkpoint's agent, exact arithmetic (what the sweep runs);
* ``update, late agent, flush-to-zero ...`` -- the same with subnormal inputs and results
  flushed to zero (``torch.set_flush_denormal``), in the whole update or in the optimiser steps
  only. Flushing changes the numbers Adam keeps (its moments), so it is a measurement of what
  subnormals cost, not an option the default path can take; the script compares the parameters
  and the moments after the timed updates with the exact path's and prints which stayed equal.

It also counts, per tensor, the subnormal values (non-zero, smaller than float32's smallest
normal, 1.18e-38) and the dead ReLU units (zero for every state of 1024 drawn from the buffer).
A unit that is dead gets a zero gradient; Adam's moments then decay by beta1 = 0.9 and
beta2 = 0.999 per step, but once they are subnormal the rounding of ``0.9 * m`` returns ``m`` (for
a moment of a few units in the last place), so they never reach zero and every later step
computes on subnormals, which this CPU handles in slow microcode.

    python benchmarks/late_training.py [--checkpoint PATH] [--updates 200] [--rounds 5]

Without ``--checkpoint`` it takes the newest checkpoint of a study TD3 run on this machine
(``~/.cache/eecl_lite/checkpoints/data-runs``). Checkpoints are machine-local, so a fresh clone
must have trained (or resumed) a study run first; the results of this machine's last run are
in ``results/late_training.csv`` and ``.json``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import copy  # noqa: E402
import json  # noqa: E402
import re  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
REPO = Path(__file__).resolve().parent.parent
TINY = torch.finfo(torch.float32).tiny


def newest_td3_checkpoint() -> Path | None:
    """The highest-step checkpoint of any study TD3 run on this machine, or None."""
    from eecl_lite.checkpoints import checkpoint_dir

    store = REPO / "data" / "runs"
    found = []
    for run in store.glob("Lift-td3-s*"):
        for path in checkpoint_dir(store, run.name).glob("checkpoint-*.pt"):
            found.append((int(re.search(r"checkpoint-(\d+)\.pt", path.name).group(1)), path))
    return max(found)[1] if found else None


def subnormal_census(agent) -> list[dict]:
    """Subnormal values per group of tensors: parameters, target networks, Adam's two moments."""
    groups: dict[str, list[torch.Tensor]] = {
        "parameters (actor and critics)": [*agent.actor.parameters(), *agent.critic.parameters()],
        "target networks": [*agent.actor_target.parameters(), *agent.critic_target.parameters()],
    }
    for name, opt in (("actor", agent.actor_optimizer), ("critic", agent.critic_optimizer)):
        for moment in ("exp_avg", "exp_avg_sq"):
            groups[f"{name} Adam {moment}"] = [s[moment] for s in opt.state.values()]
    rows = []
    for name, tensors in groups.items():
        flat = torch.cat([t.detach().reshape(-1) for t in tensors])
        rows.append({"tensors": name, "values": flat.numel(), "subnormal": int(((flat != 0) & (flat.abs() < TINY)).sum()), "zero": int((flat == 0).sum())})
    return rows


def stuck_moments(steps: int = 5000) -> dict[str, int]:
    """The largest subnormal Adam moment, in units of the smallest subnormal (2^-149), that a zero
    gradient leaves unchanged: torch's fused AdamW with the study's settings, run from moments of
    1 to 2000 units for ``steps`` zero-gradient steps. A moment at or below it never reaches zero."""
    units = torch.arange(1, 2001, dtype=torch.float64)
    p = torch.nn.Parameter(torch.ones(len(units)))
    opt = torch.optim.AdamW([p], lr=1e-3, weight_decay=0.005, fused=True)
    p.grad = torch.zeros_like(p)
    opt.step()  # creates the moments
    start = (units * 2.0**-149).float()
    for name in ("exp_avg", "exp_avg_sq"):
        opt.state[p][name].copy_(start)
    for _ in range(steps):
        p.grad = torch.zeros_like(p)
        opt.step()
    return {name: int((units * (opt.state[p][name] == start)).max()) for name in ("exp_avg", "exp_avg_sq")}


def dead_units(agent, states: torch.Tensor, actions: torch.Tensor) -> list[dict]:
    """ReLU units that output zero for every one of ``states`` (and the buffer's actions, for the critics)."""
    rows = []
    nets = {"actor": (agent.actor.net, states), "critic 1": (agent.critic.q1_net, torch.cat([states, actions], 1)), "critic 2": (agent.critic.q2_net, torch.cat([states, actions], 1))}
    with torch.no_grad():
        for name, (net, x) in nets.items():
            layer = 0
            for module in net:
                x = module(x)
                if isinstance(module, torch.nn.ReLU):
                    layer += 1
                    dead = int((x.amax(0) == 0).sum())
                    rows.append({"network": name, "hidden layer": layer, "units": x.shape[1], "dead": dead, "dead fraction": dead / x.shape[1]})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", type=Path, default=None)
    parser.add_argument("--updates", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)

    from eecl_lite import TD3, RunConfig
    from eecl_lite.replay_buffer import ReplayBuffer
    from eecl_lite.run_folder import provenance

    path = args.checkpoint or newest_td3_checkpoint()
    if path is None:  # a fresh machine: keep the committed results rather than fail `make bench`
        print("skipped: no checkpoint of a study TD3 run on this machine (train or resume one, or pass --checkpoint PATH); "
              "benchmarks/results/late_training.* keep the last measurement")
        return
    if not path.is_file():
        raise SystemExit(f"--checkpoint {path}: no such file")
    state = torch.load(path, weights_only=False, map_location="cpu")
    run_dir = REPO / "data" / "runs" / path.parent.name
    config = RunConfig.from_dict(json.loads((run_dir / "config.json").read_text())["config"]) if (run_dir / "config.json").exists() else None
    buf = state["buffer"]
    state_dim, action_dim = buf["state"].shape[1], buf["action"].shape[1]
    td3_config = config.td3 if config is not None else None
    low, high = -np.ones(action_dim, np.float32), np.ones(action_dim, np.float32)  # Lift's bounds

    replay = ReplayBuffer(state_dim, action_dim, int(buf["size"]))
    replay.load_state_dict(buf)
    late = TD3(state_dim, low, high, td3_config)
    late.load_state_dict(state["agent"])
    torch.manual_seed(0)
    fresh = TD3(state_dim, low, high, td3_config)
    rng = np.random.default_rng(0)
    batches = [replay.sample(late.config.batch_size, rng) for _ in range(args.updates)]

    def flushed(step):  # an optimiser step with subnormals flushed to zero, and only it
        def call(*a, **k):
            torch.set_flush_denormal(True)
            try:
                return step(*a, **k)
            finally:
                torch.set_flush_denormal(False)

        return call

    def timed(source, flush: str) -> tuple[float, dict[str, list[torch.Tensor]]]:
        agent = TD3(state_dim, low, high, td3_config)
        # a deep copy: Optimizer.load_state_dict keeps the given moment tensors, so updating the
        # copy would otherwise change the source's moments and the next round's starting state
        agent.load_state_dict(copy.deepcopy(source.state_dict()))
        if flush == "optimiser steps":
            for opt in (agent.actor_optimizer, agent.critic_optimizer):
                opt.step = flushed(opt.step)
        torch.manual_seed(0)  # the target-policy noise: the same in every variant
        torch.set_flush_denormal(flush == "whole update")
        try:
            start = time.perf_counter()
            for batch in batches:
                agent.update(batch)
            ms = (time.perf_counter() - start) / len(batches) * 1e3
        finally:
            torch.set_flush_denormal(False)
        nets = [agent.actor, agent.critic, agent.actor_target, agent.critic_target]
        moments = [t for opt in (agent.actor_optimizer, agent.critic_optimizer) for st in opt.state.values() for t in (st["exp_avg"], st["exp_avg_sq"])]
        return ms, {"parameters": [p.detach().clone() for n in nets for p in n.parameters()], "moments": [m.clone() for m in moments]}

    variants = {
        "update, fresh agent": (fresh, "no"),
        "update, late agent": (late, "no"),
        "update, late agent, flush-to-zero in the whole update": (late, "whole update"),
        "update, late agent, flush-to-zero in the optimiser steps only": (late, "optimiser steps"),
    }
    times: dict[str, list[float]] = {k: [] for k in variants}
    finals: dict[str, dict[str, list[torch.Tensor]]] = {}
    for _ in range(args.rounds):
        for name, (source, flush) in variants.items():
            ms, state_after = timed(source, flush)
            times[name].append(ms)
            finals[name] = state_after

    def same(name: str, part: str) -> bool:
        return all(torch.equal(a, b) for a, b in zip(finals["update, late agent"][part], finals[name][part]))

    identical = {name: {part: same(name, part) for part in ("parameters", "moments")} for name in variants if "flush" in name}

    # Where the difference goes: the optimisers' fused kernels, per update, under torch's profiler.
    from torch.profiler import ProfilerActivity, profile

    kernels = []
    for name, (source, _) in list(variants.items())[:2]:  # fresh and late, exact
        agent = TD3(state_dim, low, high, td3_config)
        agent.load_state_dict(copy.deepcopy(source.state_dict()))
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            for batch in batches:
                agent.update(batch)
        self_ms = {e.key: e.self_cpu_time_total / 1e3 / len(batches) for e in prof.key_averages()}
        kernels.append({"figure": name, "critic AdamW kernel ms": self_ms.get("aten::_fused_adamw_", 0.0),
                        "actor Adam kernel ms": self_ms.get("aten::_fused_adam_", 0.0), "all ops ms": sum(self_ms.values())})
    sample = replay.sample(1024, np.random.default_rng(1))
    census, dead = subnormal_census(late), dead_units(late, sample.state, sample.action)
    medians = {k: statistics.median(v) for k, v in times.items()}
    rows = [{"figure": k, "ms_per_update": medians[k], "rounds_ms": " ".join(f"{x:.2f}" for x in v)} for k, v in times.items()]
    RESULTS.mkdir(exist_ok=True)
    import pandas as pd

    pd.DataFrame(rows).to_csv(RESULTS / "late_training.csv", index=False)
    out = {
        **provenance(),
        "checkpoint": f"{path.parent.name}/{path.name}",
        "step": int(state["t"]),
        "updates_per_round": args.updates,
        "rounds": args.rounds,
        "median_ms": medians,
        "late_over_fresh": medians["update, late agent"] / medians["update, fresh agent"],
        "flush_to_zero_saves": {k: 1 - medians[k] / medians["update, late agent"] for k in identical},
        "same_as_exact_after_all_updates": identical,
        "optimiser_kernels_per_update": kernels,
        "stuck_moment_units": stuck_moments(),
        "subnormals": census,
        "dead_units": dead,
    }
    (RESULTS / "late_training.json").write_text(json.dumps(out, indent=2) + "\n")
    print(pd.DataFrame(rows).to_string(index=False))
    print(pd.DataFrame(kernels).to_string(index=False))
    print(pd.DataFrame(census).to_string(index=False))
    print(pd.DataFrame(dead).to_string(index=False))
    print(f"step {out['step']:,}: late agent / fresh agent {out['late_over_fresh']:.2f}x; a zero gradient leaves Adam's moments "
          f"unchanged at or below {out['stuck_moment_units']} units of 2^-149")
    for name, parts in identical.items():
        print(f"{name}: saves {out['flush_to_zero_saves'][name]:.0%}; after {args.updates} updates, the same as exact in "
              + ", ".join(f"{part}: {'yes' if ok else 'NO'}" for part, ok in parts.items()))


if __name__ == "__main__":
    main()
