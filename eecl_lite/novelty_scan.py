"""How selective is the novelty test? The fraction of states EECL calls novel, against epsilon.

Run over a stream of states in order, exactly as in training (a FIFO memory of ``max_states``
novel states), for each radius of a log grid. ``python -m eecl_lite.novelty_scan`` does it for the
random-action states of ``eecl_lite.standardize`` on both observation sets, raw and standardised,
and writes ``data/novelty/random_actions.csv``; the book reads the selective radii off it.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np
import pandas as pd

from eecl_lite.eecl import EECL

__all__ = ["novel_fraction", "scan", "radius_at", "EPSILONS"]

#: The grid of radii: 0.01 to 100, eight per decade.
EPSILONS = tuple(float(f"{x:.4g}") for x in np.logspace(-2, 2, 33))


def novel_fraction(states: np.ndarray, threshold: float, max_states: int = 1000) -> float:
    """The fraction of ``states`` (in order) that EECL with this radius finds novel."""
    memory = EECL(states.shape[1], threshold, 0.0, 1.0, max_states)
    for s in states:
        memory.bonus(s)
    return memory.n_novel / len(states)


def scan(states: np.ndarray, epsilons: Sequence[float] = EPSILONS, max_states: int = 1000) -> pd.DataFrame:
    return pd.DataFrame({"threshold": list(epsilons), "novel_fraction": [novel_fraction(states, e, max_states) for e in epsilons]})


def radius_at(curve: pd.DataFrame, fraction: float) -> float:
    """The radius where the novel fraction crosses ``fraction``, interpolated in log-radius
    (the fraction falls as the radius grows)."""
    c = curve.sort_values("threshold")
    x, y = np.log(c["threshold"].to_numpy()), c["novel_fraction"].to_numpy()
    return float(np.exp(np.interp(-fraction, -y, x)))


def main(argv: list[str] | None = None) -> int:
    from eecl_lite.envs import OBSERVATION_PARTS
    from eecl_lite.standardize import DATA, Standardizer, observation_keep

    states = np.load(DATA / "random_states.npz")["states"].astype(np.float64)
    frames = []
    for name in OBSERVATION_PARTS:
        x = states[:, observation_keep(name)]
        for kind, data in (("raw", x), ("standardised", Standardizer(name, x.shape[1])(x))):
            frames.append(scan(data).assign(observation_set=name, states=kind))
            print(name, kind, "50% novel at", round(radius_at(frames[-1], 0.5), 3), flush=True)
    out = pd.concat(frames, ignore_index=True)
    out.to_csv(DATA / "random_actions.csv", index=False, float_format="%.6g")
    print(f"-> {DATA / 'random_actions.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
