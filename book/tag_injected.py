"""Tag papermill's injected-parameters cell ``remove-cell`` in executed notebooks: plumbing, not reading.

    python book/tag_injected.py book/10_ablation_threshold.ipynb [...]

The cell stays in the notebook (nbval still runs it); only the built page leaves it out.
"""

from __future__ import annotations

import sys

import nbformat


def tag_injected(path: str) -> int:
    """Tag the notebook's injected cells in place; the number tagged."""
    notebook = nbformat.read(path, as_version=4)
    tagged = 0
    for cell in notebook.cells:
        tags = cell.metadata.setdefault("tags", [])
        if "injected-parameters" in tags and "remove-cell" not in tags:
            tags.append("remove-cell")
            tagged += 1
    if tagged:
        nbformat.write(notebook, path)
    return tagged


if __name__ == "__main__":
    for path in sys.argv[1:]:
        tag_injected(path)
