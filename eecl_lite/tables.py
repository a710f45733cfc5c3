"""Result tables as the book shows them: HTML for the reader, stable text for nbval.

A pandas ``Styler`` renders well but its plain-text form carries a memory address and its HTML a
random id, so a notebook check on it could never pass twice. ``Table`` renders the same HTML with
a fixed id and offers the frame's own text as its plain form: both are the same on every run, so
nbval checks the numbers while the page shows a table.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Mapping

import pandas as pd

__all__ = ["Table", "html_table"]

Format = str | Callable[[object], str]


class Table:
    """A frame shown as an HTML table (``_repr_html_``) whose plain text is the frame's text."""

    def __init__(self, frame: pd.DataFrame, html: str) -> None:
        self.frame = frame
        self._html = html

    def _repr_html_(self) -> str:
        return self._html

    def __repr__(self) -> str:
        return self.frame.to_string()


def html_table(frame: pd.DataFrame | pd.Series, *, caption: str | None = None, formats: Mapping[str, Format] | Format | None = None,
               index: bool = True, na_rep: str = "—", precision: int = 1) -> Table:
    """``frame`` as a captioned HTML table, each column formatted by ``formats`` (one format for all, or per column).

    Numbers without a format show ``precision`` decimals and thousands separators.

    The table's id comes from its caption and columns, so the same table renders to the same HTML.
    """
    if isinstance(frame, pd.Series):
        frame = frame.to_frame()
    if isinstance(formats, Mapping):
        unknown = [k for k in formats if k not in frame.columns]  # pandas would skip them silently
        if unknown:
            raise KeyError(f"formats: no column {unknown} in the table (columns: {list(frame.columns)})")
    uid = hashlib.sha256(f"{caption}|{list(map(str, frame.columns))}".encode()).hexdigest()[:8]
    styler = frame.style.set_uuid(uid).format(formats, na_rep=na_rep, precision=precision, thousands=",")
    for axis in (0, 1):  # 0.1, 1.7, 0.991027: a value as it was set
        styler = styler.format_index(lambda v: f"{v:.12g}" if isinstance(v, float) else v, axis=axis)
    styler = styler.set_table_styles([{"selector": "th, td", "props": "padding: 0.15em 0.6em; font-size: 0.9em;"},
                                      {"selector": "caption", "props": "caption-side: top; font-weight: 600; text-align: left;"}])
    if caption:
        styler = styler.set_caption(caption)
    if not index:
        styler = styler.hide(axis="index")
    # a wide table scrolls inside the page's column rather than running past it
    return Table(frame, f'<div style="overflow-x: auto;">{styler.to_html()}</div>')
