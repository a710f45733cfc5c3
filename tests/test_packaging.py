"""What a plain ``pip install .`` (not the editable install the Makefile makes) carries."""

import tomllib
from pathlib import Path

import setuptools

ROOT = Path(__file__).resolve().parent.parent


def test_a_plain_install_carries_every_room_of_the_package():
    """``methods/``, ``tasks/`` and ``report/`` are packages of their own: a package list that names
    only ``eecl_lite`` installs a library whose registry imports fail."""
    find = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]
    installed = set(setuptools.find_packages(where=str(ROOT), include=find["include"]))
    rooms = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "eecl_lite").rglob("__init__.py")}
    assert {"eecl_lite", "eecl_lite.methods", "eecl_lite.tasks", "eecl_lite.report"} <= rooms
    assert installed == rooms  # every room, and nothing outside the package (tests, benchmarks, book)
