"""Is an opt-in arithmetic safe for a sweep? Learning curves of TD3 with ``arithmetic="exact"``
(the default) and each opt-in (``"bf16-autocast"``, ``"flush-subnormals"``), the same seeds,
side by side.

Pendulum-v1 with the paper's TD3 (400-300 networks, batch 128, 1000 random warm-up steps), 15,000
steps, 10 evaluation episodes every 1,000 steps, seeds 0-2. The runs live in the ``data/arithmetic``
store like any other (resumable, committed); the performance chapter (14) draws them. This is a learning check, not a
timing: the speed of each path is measured in ``throughput.py`` and ``update_time.py``.

Then short Lift pairs: TD3 seed 0 with the study's configuration and each opt-in, 50,000 steps.
Their exact counterpart costs nothing: training never depends on the budget, so the first 50,000
steps of the study's 500k TD3 pilot run of seed 0 (``data/runs``) are that run.

    python benchmarks/arithmetic_curves.py [--workers 1]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from eecl_lite import RunConfig
from eecl_lite.config import ARITHMETICS

STORE = Path(__file__).resolve().parents[1] / "data" / "arithmetic"
OPT_INS = tuple(a for a in ARITHMETICS if a != "exact")
SEEDS = (0, 1, 2)
STEPS, FINAL_WINDOW = 15_000, 5_000


def runs() -> list[RunConfig]:
    """Every (arithmetic, seed) run, seed by seed so a cut-short sweep still gives pairs."""
    base = RunConfig(env="Pendulum-v1", method="td3", total_steps=STEPS, eval_every=1000, eval_episodes=10, checkpoint_every=5000)
    return [base.replace(seed=s, arithmetic=a) for s in SEEDS for a in ARITHMETICS]


LIFT_STEPS = 50_000


def lift_runs() -> dict[str, tuple[RunConfig, Path]]:
    """TD3 seed 0 on Lift per arithmetic, with the store that holds it: the study pilot's exact
    run (its first ``LIFT_STEPS`` steps are the comparison), and one ``LIFT_STEPS`` run per opt-in."""
    from eecl_lite.experiments import STORES, study_runs

    exact = next(c for g, c in study_runs("study") if g == "pilot" and c.method == "td3" and c.seed == 0)
    return {"exact": (exact, STORES["study"]), **{a: (exact.replace(total_steps=LIFT_STEPS, arithmetic=a), STORE) for a in OPT_INS}}


def summary(store: Path = STORE):
    """Per arithmetic (columns) and seed (rows): the mean evaluation return over the last
    ``FINAL_WINDOW`` steps of each finished run; NaN where a run has not finished."""
    import pandas as pd

    from eecl_lite.store import is_done, load_evals

    done = [c for c in runs() if is_done(c, store)]
    if not done:
        return pd.DataFrame()
    ev = load_evals(done, store)  # every config field is a column, "arithmetic" too
    late = ev[ev["step"] > STEPS - FINAL_WINDOW].groupby(["arithmetic", "seed"])["return_mean"].mean().unstack(0)
    return late


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    from eecl_lite.store import ensure

    ensure(runs(), STORE, workers=args.workers)
    ensure([c for a, (c, _) in lift_runs().items() if a != "exact"], STORE, workers=1)
    late = summary()
    print(late.round(1).to_string())
    for opt_in in OPT_INS:
        if {"exact", opt_in} <= set(late.columns):
            d = (late[opt_in] - late["exact"]).dropna()
            print(f"{opt_in} minus exact, mean return over the last {FINAL_WINDOW:,} steps: {d.mean():+.1f} (seeds: {', '.join(f'{v:+.1f}' for v in d)})")


if __name__ == "__main__":
    main()
