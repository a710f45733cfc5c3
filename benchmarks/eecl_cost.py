"""The cost of EECL's novelty test per environment step, for several exact indexes.

Feeds one stream of states to each index and times ``bonus(state)`` per step, with memories of
1,000 to 100,000 states, on real Panda Lift states (from random-action rollouts) and on random
60-D states. Every index must give the bonus sequence of ``eecl_lite.EECL`` exactly; the script
checks that on the timed stream and stops if one does not.

Indexes:
* ``eecl_lite`` -- the package's exact scan (float64 filter by one matrix-vector product, exact
  distances for the few candidates).
* ``sklearn KDTree, rebuilt`` -- what the authors' code does: a KD-tree rebuilt after every novel state.
* ``scipy cKDTree, rebuilt`` -- the same with scipy's faster tree.
* ``brute float64`` -- exact distances to every stored state, no filter.

    python benchmarks/eecl_cost.py [--sizes 1000 10000 100000] [--steps 2000]
    python benchmarks/eecl_cost.py --library-path [--rounds 7] [--tag loaded]

``--library-path`` measures ``EECL`` as a library user meets it, a plain script with the BLAS
threads it has by default, against the CLI's one BLAS thread: each arm in a fresh process, the
arms in turn, round after round, and the ratio taken within each round.
"""

from __future__ import annotations

import os

THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
for _var in THREAD_VARS:
    os.environ.setdefault(_var, "1")  # one BLAS thread, as in training processes (before numpy loads)

import argparse
import json
import time
from pathlib import Path

import numpy as np

from eecl_lite.eecl import EECL, exact_distances

RESULTS = Path(__file__).resolve().parent / "results"


class Rebuilt:
    """The rule with a tree rebuilt after each insertion (authors' code: sklearn's KDTree)."""

    def __init__(self, dim: int, threshold: float, max_states: int, tree: str) -> None:
        self.threshold, self.max_states, self.tree_kind = threshold, max_states, tree
        self.states: list[np.ndarray] = []
        self.tree = None
        self.n = 0

    def load(self, memory: np.ndarray, n_novel: int) -> None:
        """Start from the rule's memory (oldest first) without a rebuild per state (untimed)."""
        self.states, self.n = list(memory), n_novel
        self._build()

    def _build(self) -> None:
        data = np.array(self.states)
        if self.tree_kind == "sklearn":
            from sklearn.neighbors import KDTree

            self.tree = KDTree(data)
        else:
            from scipy.spatial import cKDTree

            self.tree = cKDTree(data)

    def bonus(self, s: np.ndarray) -> float:
        if self.states:
            if self.tree_kind == "sklearn":
                d = self.tree.query(s[None], k=1)[0][0, 0]
            else:
                d = self.tree.query(s, k=1)[0]
            # Trees compute distances their own way; near the threshold, decide with the rule's distance.
            if abs(d - self.threshold) < 1e-9 * max(1.0, self.threshold):
                d = exact_distances(np.array(self.states), s).min()
            if d < self.threshold:
                return 0.0
        if len(self.states) == self.max_states:
            self.states.pop(0)
        self.states.append(s.copy())
        self._build()
        r = 0.75 * 0.997**self.n
        self.n += 1
        return r


class Brute:
    """Exact distances to every stored state: the rule, without a filter."""

    def __init__(self, dim: int, threshold: float, max_states: int) -> None:
        self.threshold, self.max_states = threshold, max_states
        self.x = np.zeros((max_states, dim))
        self.size, self.next, self.n = 0, 0, 0

    def load(self, memory: np.ndarray, n_novel: int) -> None:
        self.x[: len(memory)] = memory
        self.size, self.next, self.n = len(memory), len(memory) % self.max_states, n_novel

    def bonus(self, s: np.ndarray) -> float:
        if self.size and exact_distances(self.x[: self.size], s).min() < self.threshold:
            return 0.0
        self.x[self.next] = s
        self.next = (self.next + 1) % self.max_states
        self.size = min(self.size + 1, self.max_states)
        r = 0.75 * 0.997**self.n
        self.n += 1
        return r


CACHE = Path(__file__).resolve().parent / "cache"  # gitignored: collecting 100k states takes ~25 min


def lift_states(n: int, seed: int = 0) -> np.ndarray:
    """``n`` consecutive Lift observations under uniformly random actions (horizon 200), cached."""
    path = CACHE / f"lift_states_{n}_seed{seed}.npy"
    if path.exists():
        return np.load(path)
    states = _collect_lift_states(n, seed)
    CACHE.mkdir(exist_ok=True)
    tmp = path.with_suffix(".tmp.npy")
    np.save(tmp, states)
    tmp.replace(path)
    return states


def _collect_lift_states(n: int, seed: int) -> np.ndarray:
    from eecl_lite.envs import make_env

    env = make_env("Lift", horizon=200, seed=seed)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for t in range(n - 1):
        obs, _, _, truncated, _ = env.step(rng.uniform(-1, 1, 7).astype(np.float32))
        if truncated:
            obs, _ = env.reset(seed=seed + t + 1)
        out.append(obs)
    return np.asarray(out, dtype=np.float64)


def time_index(index, stream: np.ndarray, budget_s: float) -> tuple[float, list[float]]:
    """Mean µs per ``bonus`` call over ``stream`` (or as much of it as ``budget_s`` allows)."""
    got, start = [], time.perf_counter()
    for s in stream:
        got.append(index.bonus(s))
        if time.perf_counter() - start > budget_s:
            break
    return (time.perf_counter() - start) / len(got) * 1e6, got


#: One library-path measurement, run in a fresh process: EECL(60) filled with 1,000 states
#: (untimed), then timed over a 6,000-state stream of 60-D states.
LIBRARY_CHILD = """
import json, time
import numpy as np
from eecl_lite import EECL
rng = np.random.default_rng(0)
states = rng.uniform(-1, 1, size=(7000, 60))
rule = EECL(60)
for s in states[:1000]:
    rule.bonus(s)
start = time.perf_counter()
got = [rule.bonus(s) for s in states[1000:]]
us = (time.perf_counter() - start) / len(got) * 1e6
from threadpoolctl import threadpool_info
print(json.dumps({"us_per_step": us, "bonus_sum": float(sum(got)),
                  "blas_threads": [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]}))
"""

#: The library-path arms: (name, BLAS threads from the environment).
LIBRARY_ARMS = (("library, default threads", "default"), ("CLI, one BLAS thread", "1"))


def library_path(rounds: int, tag: str = "") -> dict:
    """Every arm once per round, in turn, each in a fresh process; the median per arm and the
    ratio to the CLI's arm, pair by pair within each round."""
    import statistics
    import subprocess
    import sys

    # processes runnable at the start, this one included (/proc/loadavg's 4th field; the load
    # average lags by a minute): about 1 on a quiet machine, 3 beside a two-run sweep
    running = int(Path("/proc/loadavg").read_text().split()[3].split("/")[0]) if Path("/proc/loadavg").exists() else None
    times: dict[str, list[float]] = {name: [] for name, _ in LIBRARY_ARMS}
    sums, threads = {}, {}
    for r in range(rounds):
        for name, blas in LIBRARY_ARMS:
            env = {k: v for k, v in os.environ.items() if k not in THREAD_VARS}
            if blas != "default":
                env.update(dict.fromkeys(THREAD_VARS, blas))
            out = json.loads(subprocess.run([sys.executable, "-c", LIBRARY_CHILD], env=env, check=True, capture_output=True, text=True).stdout)
            times[name].append(out["us_per_step"])
            sums[name], threads[name] = out["bonus_sum"], out["blas_threads"]
            print(f"round {r + 1}: {name:40s} {out['us_per_step']:7.1f} us/step (BLAS threads {out['blas_threads']})", flush=True)
    if len(set(sums.values())) != 1:
        raise SystemExit(f"the arms gave different bonus sums: {sums}")
    cli = times["CLI, one BLAS thread"]
    result = {"rounds": rounds, "runnable_processes_at_start": running, "stream": "EECL(60) with 1,000 stored states, timed over 6,000 uniform 60-D states",
              "blas_threads": threads, "median_us_per_step": {k: statistics.median(v) for k, v in times.items()},
              "median_ratio_to_cli": {k: statistics.median(a / b for a, b in zip(v, cli)) for k, v in times.items()},
              "us_per_step": times}  # fmt: skip
    from eecl_lite.run_folder import provenance

    result["provenance"] = provenance()
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / f"eecl_library_path{'-' + tag if tag else ''}.json").write_text(json.dumps(result, indent=2) + "\n")
    for k, v in result["median_ratio_to_cli"].items():
        print(f"{k:40s} median {result['median_us_per_step'][k]:7.1f} us/step, {v:.2f}x the CLI's")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--library-path", action="store_true", help="only the library-path measurement (see above)")
    parser.add_argument("--rounds", type=int, default=7, help="rounds of the library-path measurement")
    parser.add_argument("--tag", default="", help="suffix of the library-path result's file name (e.g. loaded)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 3000, 10_000, 30_000, 100_000])
    parser.add_argument("--steps", type=int, default=2000, help="timed steps per index and size")
    parser.add_argument("--lift-states", type=int, default=102_000, help="real Lift states to collect, cached in benchmarks/cache (memories larger than this use random states only)")
    parser.add_argument("--budget", type=float, default=20.0, help="seconds at most per index and size")
    args = parser.parse_args()
    if args.library_path:
        library_path(args.rounds, args.tag)
        return
    import torch

    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    lift = lift_states(args.lift_states)
    rows = []
    for kind in ("lift", "random"):
        for size in args.sizes:
            if kind == "lift":
                if size + args.steps > len(lift):
                    continue
                fill, stream = lift[:size], lift[size : size + args.steps]
            else:
                data = rng.uniform(-1, 1, size=(size + args.steps, 60))
                fill, stream = data[:size], data[size:]
            # Fill the memory once (untimed), so the cost is measured with it full; every other
            # index starts from a copy of that same memory.
            rule = EECL(60, 0.1, 0.75, 0.997, size)
            for s in fill:
                rule.bonus(s)
            memory, n_novel = rule.states, rule.n_novel
            indexes = {
                "eecl_lite": lambda filled=rule: filled,  # already holds the memory
                "brute float64": lambda n=size: Brute(60, 0.1, n),
                "scipy cKDTree, rebuilt": lambda n=size: Rebuilt(60, 0.1, n, "scipy"),
                "sklearn KDTree, rebuilt (authors)": lambda n=size: Rebuilt(60, 0.1, n, "sklearn"),
            }
            reference = None
            for name, make in indexes.items():
                index = make()
                if name != "eecl_lite":
                    index.load(memory, n_novel)
                us, got = time_index(index, stream, args.budget)
                if reference is None:
                    reference = got
                elif got != reference[: len(got)]:
                    raise SystemExit(f"{name} gave a different bonus sequence from eecl_lite at {size} states ({kind})")
                novel = float(np.mean(np.asarray(got) > 0))
                rows.append({"states": kind, "max_states": size, "index": name, "us_per_step": us, "steps_timed": len(got), "novel_fraction": novel})
                print(f"{kind:6s} {size:>7d} {name:34s} {us:10.1f} us/step  ({len(got)} steps, {novel:.0%} novel)", flush=True)
    import pandas as pd

    df = pd.DataFrame(rows)
    RESULTS.mkdir(exist_ok=True)
    df.to_csv(RESULTS / "eecl_cost.csv.tmp", index=False)
    (RESULTS / "eecl_cost.csv.tmp").replace(RESULTS / "eecl_cost.csv")
    from eecl_lite.run_folder import provenance

    (RESULTS / "eecl_cost.json").write_text(json.dumps(provenance(), indent=2) + "\n")
    for size, g in df[df["states"] == "lift"].groupby("max_states"):
        ours = g.set_index("index")["us_per_step"]
        print(f"lift, {size} states: authors' rebuilt KD-tree / eecl_lite = {ours['sklearn KDTree, rebuilt (authors)'] / ours['eecl_lite']:.0f}x")


if __name__ == "__main__":
    main()
