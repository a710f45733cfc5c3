"""Pairing runs by seed: the one guard every paired comparison goes through.

A paired comparison sets run i of one arm beside run i of the other, matched by seed. Two runs of
one arm on one seed would pair twice, or be merged silently (``pivot_table`` averages them;
``pivot`` raises without naming them), so the rows are grouped here and a duplicate is refused
by name, with its seed.
"""

from __future__ import annotations

from typing import Any

import pandas as pd

__all__ = ["rows_by_seed", "scores_by_seed"]


def rows_by_seed(table: pd.DataFrame, column: str, where: str) -> dict[Any, pd.DataFrame]:
    """``table``'s rows for each value of ``column``, indexed by seed. ``where`` names the caller
    in the error raised when one value has more than one row on one seed."""
    by = {k: g.set_index("seed") for k, g in table.groupby(column)}
    twice = [f"{k} seed {s}" for k, rows in by.items() for s in sorted(rows.index[rows.index.duplicated()].unique())]
    if twice:
        raise ValueError(f"{where}: more than one run per seed for one {column} ({', '.join(twice)})")
    return by


def scores_by_seed(table: pd.DataFrame, column: str, where: str, score: str = "return_mean") -> dict[Any, pd.Series]:
    """Each ``column`` value's ``score`` indexed by seed, for pairing by seed (``rows_by_seed``'s
    guard applies)."""
    return {k: rows[score] for k, rows in rows_by_seed(table, column, where).items()}
