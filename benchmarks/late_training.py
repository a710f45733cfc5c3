"""Why a long run trains slower than a fresh one: subnormal numbers and dead units, measured.

The sweep's TD3 update costs several times what ``update_time.py`` measures on a fresh agent.
This loads a late checkpoint of a study run (networks, Adam moments, replay buffer) and, in one
process on one thread, times in interleaved rounds:

* ``update, fresh agent`` -- the same networks freshly initialised, on the run's own batches;
* ``update, late agent`` -- the checkpoint's agent, exact arithmetic (what the sweep runs);
* ``update, late agent, flush-to-zero ...`` -- the same with subnormal inputs and results
  flushed to zero (``torch.set_flush_denormal``), in the whole update or in the optimiser steps
  only (the latter is the opt-in ``TD3Config(arithmetic="flush-subnormals")``). Flushing changes
  the numbers Adam keeps (its moments), so the default path cannot take it; the script compares
  the parameters and the moments after the timed updates with the exact path's and prints which
  stayed equal.

It also counts, per tensor, the subnormal values (non-zero, smaller than float32's smallest
normal, 1.18e-38) and the dead ReLU units (zero for every state of 1024 drawn from the buffer).
A unit that is dead gets a zero gradient; Adam's moments then decay by beta1 = 0.9 and
beta2 = 0.999 per step, but once they are subnormal the rounding of ``0.9 * m`` returns ``m`` (for
a moment of a few units in the last place), so they never reach zero and every later step
computes on subnormals, which some CPUs handle in slow microcode (a late update took 1.8x a
fresh one's time on the Intel Xeon measured here, and 0.96x on the AMD EPYC).

    python benchmarks/late_training.py [--checkpoint PATH] [--updates 200] [--rounds 5]

Without ``--checkpoint`` it takes the newest checkpoint of a study TD3 run on this machine
(``~/.cache/eecl_lite/checkpoints/data-runs``); any study run's checkpoint will do, since every
method trains the same TD3 agent. Checkpoints are machine-local, so a fresh clone must have
trained (or resumed) a study run first. The results keep one measurement per CPU type
(``results/late_training.json``, and ``.csv`` with a ``cpu_type`` column): how slowly a CPU
computes on subnormal numbers is a property of the CPU, so a run on one type replaces that
type's earlier measurement and leaves the others'.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import contextlib
import copy
import dataclasses
import json
import statistics
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

if TYPE_CHECKING:  # pandas is imported only where the earlier CSVs are read
    import pandas as pd

RESULTS = Path(__file__).resolve().parent / "results"
REPO = Path(__file__).resolve().parent.parent
TINY = torch.finfo(torch.float32).tiny


def earlier_rows(path: Path, earlier: list[dict]) -> pd.DataFrame:
    """The timing rows a results CSV holds, with their CPU type (a CSV from before the column
    existed belongs to the one measurement its JSON held)."""
    import pandas as pd

    if not path.exists():
        return pd.DataFrame(columns=["figure", "ms_per_update", "rounds_ms", "cpu_type"])
    rows = pd.read_csv(path)
    if "cpu_type" not in rows:
        if len(earlier) != 1:
            raise SystemExit(f"{path}: no cpu_type column, and late_training.json holds {len(earlier)} measurements; "
                             "which CPU type its rows belong to is unknown (delete the CSV to start it again)")
        from eecl_lite.run_folder import recorded_cpu_type

        rows["cpu_type"] = recorded_cpu_type(earlier[0])
    return rows


def merged(earlier: list[dict], new: dict) -> list[dict]:
    """``earlier`` with ``new`` in place of the measurement of its CPU type, ordered by CPU type."""
    from eecl_lite.run_folder import recorded_cpu_type

    kept = {recorded_cpu_type(m): m for m in earlier}
    kept[recorded_cpu_type(new)] = new
    return [kept[k] for k in sorted(kept, key=str)]


def newest_td3_checkpoint() -> Path | None:
    """The highest-step checkpoint of any study TD3 run on this machine, or None."""
    from eecl_lite.checkpoints import checkpoint_dir, files

    store = REPO / "data" / "runs"
    found = [(int(path.stem.removeprefix("checkpoint-")), path)
             for run in store.glob("Lift-td3-s*") for path in files(checkpoint_dir(store, run.name))]
    return max(found)[1] if found else None


def is_subnormal(t: torch.Tensor) -> torch.Tensor:
    return (t != 0) & (t.abs() < TINY)


def subnormal_census(agent, dead: dict[str, list[torch.Tensor]]) -> list[dict]:
    """Subnormal values per group of tensors (parameters, target networks, Adam's two moments),
    and how many of the moments' subnormals belong to a dead unit: its row of the weight and its
    bias entry in the layer that feeds it, its column of the weight in the layer it feeds.
    ``dead`` maps each network to the boolean dead-unit mask of each hidden layer."""
    groups: dict[str, list[torch.Tensor]] = {
        "parameters (actor and critics)": [*agent.actor.parameters(), *agent.critic.parameters()],
        "target networks": [*agent.actor_target.parameters(), *agent.critic_target.parameters()],
    }
    linears = {"actor": agent.actor.net, "critic 1": agent.critic.q1_net, "critic 2": agent.critic.q2_net}
    owned: dict[int, torch.Tensor] = {}  # id(parameter) -> mask of its entries that belong to dead units
    for name, net in linears.items():
        layers = [m for m in net if isinstance(m, torch.nn.Linear)]
        for i, mask in enumerate(dead[name]):
            into, out_of = layers[i], layers[i + 1]
            for param, entries in ((into.weight, mask[:, None].expand_as(into.weight)), (into.bias, mask),
                                   (out_of.weight, mask[None, :].expand_as(out_of.weight))):
                owned[id(param)] = owned.get(id(param), torch.zeros_like(param, dtype=torch.bool)) | entries
    rows = []
    for name, opt in (("actor", agent.actor_optimizer), ("critic", agent.critic_optimizer)):
        for moment in ("exp_avg", "exp_avg_sq"):
            groups[f"{name} Adam {moment}"] = [opt.state[p][moment] for g in opt.param_groups for p in g["params"]]
            in_dead = sum(int((is_subnormal(opt.state[p][moment]) & owned.get(id(p), torch.zeros_like(p, dtype=torch.bool))).sum())
                          for g in opt.param_groups for p in g["params"])
            rows.append((f"{name} Adam {moment}", in_dead))
    in_dead_units = dict(rows)
    out = []
    for name, tensors in groups.items():
        flat = torch.cat([t.detach().reshape(-1) for t in tensors])
        row = {"tensors": name, "values": flat.numel(), "subnormal": int(is_subnormal(flat).sum()), "zero": int((flat == 0).sum())}
        if name in in_dead_units:
            row["subnormal in dead units' weights"] = in_dead_units[name]
        out.append(row)
    return out


def stuck_moments(lr: float, weight_decay: float, betas: tuple[float, float], eps: float, steps: int = 5000) -> dict[str, object]:
    """Where a zero gradient stops shrinking Adam's moments: torch's fused AdamW with the run's
    own hyperparameters, run for ``steps`` zero-gradient steps from moments of 1 to 2000 units of
    the smallest subnormal (2^-149). Returns, per moment, the largest start that stays unchanged,
    whether every smaller start stays unchanged too, whether any start reached zero, and the
    largest value any start ends at (larger starts shrink onto a non-zero value as well)."""
    units = torch.arange(1, 2001, dtype=torch.float64)
    p = torch.nn.Parameter(torch.ones(len(units)))
    opt = torch.optim.AdamW([p], lr=lr, weight_decay=weight_decay, betas=betas, eps=eps, fused=True)
    p.grad = torch.zeros_like(p)
    opt.step()  # creates the moments
    start = (units * 2.0**-149).float()
    for name in ("exp_avg", "exp_avg_sq"):
        opt.state[p][name].copy_(start)
    for _ in range(steps):
        p.grad = torch.zeros_like(p)
        opt.step()
    out: dict[str, object] = {}
    for name in ("exp_avg", "exp_avg_sq"):
        end = opt.state[p][name]
        unchanged = end == start
        k = int((units * unchanged).max())
        out[name] = {"largest unchanged (units)": k, "every smaller start unchanged": bool(unchanged[:k].all()),
                     "any reached zero": bool((end == 0).any()), "largest end value (units)": float(end.double().max() / 2.0**-149)}
    return out


def dead_units(agent, states: torch.Tensor, actions: torch.Tensor) -> tuple[list[dict], dict[str, list[torch.Tensor]]]:
    """ReLU units that output zero for every one of ``states`` (and the buffer's actions, for the
    critics): a row per hidden layer, and the boolean masks per network."""
    rows, masks = [], {}
    sa = torch.cat([states, actions], 1)
    nets = {"actor": (agent.actor.net, states), "critic 1": (agent.critic.q1_net, sa), "critic 2": (agent.critic.q2_net, sa)}
    with torch.no_grad():
        for name, (net, x) in nets.items():
            masks[name] = []
            for module in net:
                x = module(x)
                if isinstance(module, torch.nn.ReLU):
                    mask = x.amax(0) == 0
                    masks[name].append(mask)
                    dead = int(mask.sum())
                    rows.append({"network": name, "hidden layer": len(masks[name]), "units": x.shape[1], "dead": dead, "dead fraction": dead / x.shape[1]})
    return rows, masks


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
    from eecl_lite.td3 import flushed_subnormals

    path = args.checkpoint or newest_td3_checkpoint()
    if path is None:  # a fresh machine: keep the committed results rather than fail `make bench`
        print("skipped: no checkpoint of a study TD3 run on this machine (train or resume one, or pass --checkpoint PATH); "
              "benchmarks/results/late_training.* keep the last measurement")
        return
    if not path.is_file():
        raise SystemExit(f"--checkpoint {path}: no such file")
    started = provenance()  # when this measurement began, and on what code
    # the other CPU types' results, read (and checked) before the minutes of timing, not after
    from targets import late_measurements  # a sibling script: on the path when this one runs as a script

    earlier = late_measurements(RESULTS)
    before = earlier_rows(RESULTS / "late_training.csv", earlier)
    run_dir = REPO / "data" / "runs" / path.parent.name
    if not (run_dir / "config.json").is_file():  # without it every hyperparameter would silently be a default
        raise SystemExit(f"{run_dir / 'config.json'}: missing; the checkpoint's run must be in data/runs")
    config = RunConfig.from_dict(json.loads((run_dir / "config.json").read_text())["config"])
    state = torch.load(path, weights_only=False, map_location="cpu")
    buf = state["buffer"]
    state_dim, action_dim = buf["state"].shape[1], buf["action"].shape[1]
    td3_config = config.td3
    actor = state["agent"]["actor"]  # the action bounds the run used: bias -/+ scale
    low, high = (actor["bias"] - actor["scale"]).numpy(), (actor["bias"] + actor["scale"]).numpy()

    replay = ReplayBuffer(state_dim, action_dim, int(buf["size"]))
    replay.load_state_dict(buf)
    late = TD3(state_dim, low, high, td3_config)
    late.load_state_dict(state["agent"])
    torch.manual_seed(0)
    fresh = TD3(state_dim, low, high, td3_config)
    rng = np.random.default_rng(0)
    batches = [replay.sample(late.config.batch_size, rng) for _ in range(args.updates)]

    def copy_of(source: TD3, arithmetic: str = td3_config.arithmetic) -> TD3:
        agent = TD3(state_dim, low, high, dataclasses.replace(td3_config, arithmetic=arithmetic))
        # a deep copy: Optimizer.load_state_dict keeps the given moment tensors, so updating the
        # copy would otherwise change the source's moments and the next round's starting state
        agent.load_state_dict(copy.deepcopy(source.state_dict()))
        return agent

    def timed(source: TD3, flush: str) -> tuple[float, dict[str, list[torch.Tensor]]]:
        # the opt-in flushes in the optimiser steps only (TD3Config.arithmetic="flush-subnormals");
        # either flush raises on a CPU that cannot, rather than timing the exact path unawares
        agent = copy_of(source, "flush-subnormals" if flush == "optimiser steps" else td3_config.arithmetic)
        torch.manual_seed(0)  # the target-policy noise: the same in every variant
        with flushed_subnormals() if flush == "whole update" else contextlib.nullcontext():
            start = time.perf_counter()
            for batch in batches:
                agent.update(batch)
            ms = (time.perf_counter() - start) / len(batches) * 1e3
        nets = [agent.actor, agent.critic, agent.actor_target, agent.critic_target]
        moments = [t for opt in (agent.actor_optimizer, agent.critic_optimizer) for st in opt.state.values() for t in (st["exp_avg"], st["exp_avg_sq"])]
        return ms, {"parameters": [p.detach().clone() for n in nets for p in n.parameters()], "moments": [m.clone() for m in moments]}

    variants = {
        "update, fresh agent": (fresh, "no"),
        "update, late agent": (late, "no"),
        "update, late agent, flush-to-zero in the whole update": (late, "whole update"),
        "update, late agent, flush-to-zero in the optimiser steps only (the opt-in arithmetic='flush-subnormals')": (late, "optimiser steps"),
    }
    times: dict[str, list[float]] = {k: [] for k in variants}
    finals: dict[str, list[dict[str, list[torch.Tensor]]]] = {k: [] for k in variants}
    for _ in range(args.rounds):
        for name, (source, flush) in variants.items():
            ms, state_after = timed(source, flush)
            times[name].append(ms)
            finals[name].append(state_after)

    def equal(a: list[torch.Tensor], b: list[torch.Tensor]) -> bool:
        return all(torch.equal(x, y) for x, y in zip(a, b, strict=True))

    # every round starts from the same state, so each variant must end every round the same way
    for name, ends in finals.items():
        if not all(equal(ends[0][part], e[part]) for e in ends[1:] for part in ("parameters", "moments")):
            raise SystemExit(f"{name}: the rounds ended in different states; the comparison would be meaningless")

    def same(name: str, part: str) -> bool:
        return equal(finals["update, late agent"][0][part], finals[name][0][part])

    identical = {name: {part: same(name, part) for part in ("parameters", "moments")} for name in variants if "flush" in name}

    # Where the difference goes: the optimisers' fused kernels, per update, under torch's profiler.
    from torch.profiler import ProfilerActivity, profile

    kernels = []
    profiled: dict[str, list[dict[str, float]]] = {name: [] for name in list(variants)[:2]}  # fresh and late, exact
    ops = {"critic AdamW kernel ms": "aten::_fused_adamw_", "actor Adam kernel ms": "aten::_fused_adam_", "addmm ms": "aten::addmm", "mm ms": "aten::mm"}
    for _ in range(3):  # interleaved rounds, medians kept: one profiled pass is at the mercy of the host's drift
        for name in profiled:
            agent = copy_of(variants[name][0])
            with profile(activities=[ProfilerActivity.CPU]) as prof:
                for batch in batches:
                    agent.update(batch)
            self_ms = {e.key: e.self_cpu_time_total / 1e3 / len(batches) for e in prof.key_averages()}
            missing = [op for op in ops.values() if op not in self_ms]
            if missing:
                raise SystemExit(f"the profiler shows no {missing}: torch's kernel names changed, update this script")
            profiled[name].append({**{k: self_ms[op] for k, op in ops.items()}, "all ops ms": sum(self_ms.values())})
    for name, passes in profiled.items():
        kernels.append({"figure": name, **{k: statistics.median(p[k] for p in passes) for k in passes[0]}})
    sample = replay.sample(1024, np.random.default_rng(1))
    dead, masks = dead_units(late, sample.state, sample.action)
    census = subnormal_census(late, masks)
    group = late.critic_optimizer.param_groups[0]
    medians = {k: statistics.median(v) for k, v in times.items()}
    rows = [{"figure": k, "ms_per_update": medians[k], "rounds_ms": " ".join(f"{x:.2f}" for x in v)} for k, v in times.items()]
    RESULTS.mkdir(exist_ok=True)
    import pandas as pd

    out = {
        **started,
        "checkpoint": f"{path.parent.name}/{path.name}",
        "step": int(state["t"]),
        "updates_per_round": args.updates,
        "rounds": args.rounds,
        "median_ms": medians,
        "late_over_fresh": medians["update, late agent"] / medians["update, fresh agent"],
        "flush_to_zero_saves": {k: 1 - medians[k] / medians["update, late agent"] for k in identical},
        "same_as_exact_after_all_updates": identical,
        "optimiser_kernels_per_update": kernels,
        "stuck_moment_units": stuck_moments(group["lr"], group["weight_decay"], tuple(group["betas"]), group["eps"]),
        "subnormals": census,
        "dead_units": dead,
    }
    from eecl_lite.run_folder import atomic_write, recorded_cpu_type

    # one measurement per CPU type: this one replaces its type's, the other types' stay
    cpu = recorded_cpu_type(out)
    every = merged(earlier, out)
    table = pd.concat([before[before["cpu_type"] != cpu], pd.DataFrame(rows).assign(cpu_type=cpu)]).sort_values("cpu_type", kind="stable")
    atomic_write(RESULTS / "late_training.csv", table.to_csv(index=False).encode())
    atomic_write(RESULTS / "late_training.json", (json.dumps({"measurements": every}, indent=2) + "\n").encode())
    print(pd.DataFrame(rows).to_string(index=False))
    print(pd.DataFrame(kernels).to_string(index=False))
    print(pd.DataFrame(census).to_string(index=False))
    print(pd.DataFrame(dead).to_string(index=False))
    print(f"step {out['step']:,}: late agent / fresh agent {out['late_over_fresh']:.2f}x")
    print(f"a zero gradient and the critic's AdamW: {out['stuck_moment_units']}")
    for name, parts in identical.items():
        print(f"{name}: saves {out['flush_to_zero_saves'][name]:.0%}; after {args.updates} updates, the same as exact in "
              + ", ".join(f"{part}: {'yes' if ok else 'NO'}" for part, ok in parts.items()))


if __name__ == "__main__":
    main()
