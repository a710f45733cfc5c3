"""The performance targets and what the committed benchmark results say of each.

``table()`` reads ``benchmarks/results`` and returns one row per target: what was measured and
whether it meets the target (None where the figure is only reported). ``make bench`` prints it
after the benchmarks; the performance chapter (book/chapters/14_performance.md) shows the same table.

    python benchmarks/targets.py
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

RESULTS = Path(__file__).resolve().parent / "results"


def _read(results: Path, name: str) -> pd.DataFrame | dict | None:
    path = results / name
    if not path.exists():
        return None
    return pd.read_csv(path) if path.suffix == ".csv" else json.loads(path.read_text())


def late_measurements(results: Path = RESULTS) -> list[dict]:
    """The late-training measurements (``late_training.json``), one per CPU type; none without
    the file. A file from before it kept one per CPU type holds a single measurement, and is
    read as that one: the one place that rule lives (the script, the table, the performance chapter)."""
    data = _read(results, "late_training.json")
    return [] if data is None else data.get("measurements", [data])


def table(results: Path = RESULTS) -> pd.DataFrame:
    """Target, measured value and whether it is met, for every figure the results hold."""
    rows: list[tuple[str, str, bool | None]] = []
    cost = _read(results, "eecl_cost.csv")
    if cost is not None:
        lift1k = cost[(cost["states"] == "lift") & (cost["max_states"] == 1000)].set_index("index")["us_per_step"]
        ratio = lift1k["sklearn KDTree, rebuilt (authors)"] / lift1k["eecl_lite"]
        rows.append(("EECL at 1,000 real Lift states: ≤ 50 µs/step and ≥ 30× cheaper than the authors' rebuilt KD-tree",
                     f"{lift1k['eecl_lite']:.1f} µs/step, {ratio:.0f}×", bool(lift1k["eecl_lite"] <= 50 and ratio >= 30)))
        for kind in ("lift", "random"):
            big = cost[(cost["states"] == kind) & (cost["max_states"] == 100_000) & (cost["index"] == "eecl_lite")]
            what = f"EECL at 100,000 {'real Lift' if kind == 'lift' else 'random 60-D'} states: ≤ 1 ms/step"
            rows.append((what, f"{big['us_per_step'].iloc[0]:.0f} µs/step", bool(big["us_per_step"].iloc[0] <= 1000)) if len(big) else (what, "not measured", None))
    tp, meta = _read(results, "throughput.csv"), _read(results, "throughput.json")
    if tp is not None and meta is not None:
        sb3 = tp[tp["impl"] == "sb3"].iloc[0]
        sb3_fast = tp[tp["impl"] == "sb3 on the fast env"].iloc[0]
        td3 = tp[(tp["impl"] == "eecl_lite") & (tp["method"] == "td3")].iloc[0]
        r = td3["train_steps_per_s"] / sb3["train_steps_per_s"]
        rows.append(("Lift training step, TD3, default (bit-identical) path: ≥ 2× SB3's TD3 on robosuite's own step", f"{r:.2f}×", bool(r >= 2)))
        opt_in = tp[tp["impl"] == "eecl_lite, bf16-autocast"]
        if len(opt_in):
            r3 = opt_in["train_steps_per_s"].iloc[0] / sb3["train_steps_per_s"]
            curves = (results.parent.parent / "data" / "arithmetic").glob("*/result.json")  # the equivalence runs (arithmetic_curves.py)
            finished = sum(1 for _ in curves)
            rows.append(("the same with opt-in arithmetic paths: ≥ 3×, with equivalence curves",
                         f"{r3:.2f}× (bf16-autocast; {finished} equivalence runs finished)", bool(r3 >= 3 and finished > 0)))
        else:
            rows.append(("the same with opt-in arithmetic paths: ≥ 3×, with equivalence curves", "not measured", None))
        rows.append(("the same against SB3 on the fast step (isolates the learner)",
                     f"{td3['train_steps_per_s'] / sb3_fast['train_steps_per_s']:.2f}×", None))
    share = _read(results, "eecl_share.json")
    if share is not None:
        lo, hi = share["eecl_share_ci95"]
        rows.append(("EECL's share of a TD3+EECL step: ≤ 2%", f"{share['eecl_share_mean']:.2%} (95% CI {lo:.2%}–{hi:.2%}, "
                     f"{share['seeds']} seeds)", bool(hi <= 0.02)))  # fmt: skip
    env = _read(results, "env_step.json")
    if env is not None:
        rows.append(("Lift env step: ≥ 3× robosuite's, bit-identical", f"{env['ratio_median']:.2f}× (rounds {env['ratio_min']:.2f}–"
                     f"{env['ratio_max']:.2f}×)", bool(env["ratio_median"] >= 3)))  # fmt: skip
    upd = _read(results, "update_time.csv")
    if upd is not None:
        ours = upd[upd["what"] == "update: fused optimisers, actor-loss gradients for the actor only (eecl_lite)"].iloc[0]
        products = upd[upd["what"] == "matrix products alone"].iloc[0]
        peak = upd[upd["what"].str.startswith("1024")].iloc[0]["gflop_per_s"]
        overhead = ours["ms"] - products["ms"]
        # The 4.7 ms (9.9 - 5.2) was measured when the host ran slower; the host's speed
        # drifts between sessions, so the target is judged on a ratio from one run: the overhead
        # per ms of products, 4.7 / 5.2 = 0.90 then, at most half that (0.45) to meet it.
        start_ratio = (9.9 - 5.2) / 5.2
        ratio = overhead / products["ms"]
        rows.append(("one TD3 update, default path: the overhead around the products at least halved (per ms of products: "
                     f"{start_ratio:.2f} at the start, so ≤ {start_ratio / 2:.2f})",
                     f"{overhead:.2f} ms over {products['ms']:.2f} ms of products ({ratio:.2f} per ms) in a {ours['ms']:.2f} ms update",
                     bool(ratio <= start_ratio / 2)))
        rows.append(("achieved GFLOP/s of one update, against one core's peak", f"{ours['gflop_per_s']:.0f} of {peak:.0f} GFLOP/s", None))
    if meta is not None:
        sc = meta["scaling"]
        rows.append(("sweep throughput, 2 workers vs 1, beside the machine's own scaling",
                     f"{sc['ratio']:.2f}× (machine: " + ", ".join(f"{k} {v:.2f}×" for k, v in sc["machine"].items()) + ")", None))
    for late in late_measurements(results):
        ms = late["median_ms"]
        rows.append((f"one TD3 update late in a study run (step {late['step']:,}) against a fresh agent of the same shape, "
                     f"on {late['machine']}",
                     f"{ms['update, late agent']:.2f} against {ms['update, fresh agent']:.2f} ms ({late['late_over_fresh']:.2f}×); "
                     "subnormal Adam moments of dead units", None))
    return pd.DataFrame(rows, columns=["target", "measured", "met"])


def main() -> None:
    t = table()
    t["met"] = t["met"].map(lambda ok: "—" if ok is None else ("yes" if ok else "NO"))
    with pd.option_context("display.max_colwidth", 120, "display.width", 250):
        print(t.to_string(index=False))


if __name__ == "__main__":
    main()
