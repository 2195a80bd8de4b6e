"""Bundled problem files (the problem format of docs/contract.md, "Problem"), read through importlib.resources.

Each ``<name>.json`` is a problem accepted by :class:`planner.model.schema.Problem`, with an optional
``description`` and an optional ``expected`` block: ``{"status": "optimal" | "infeasible",
"grasp": {"fingers": [{"name", "u", "v", "alpha"}]}}``. ``tests/test_problems.py`` checks every
expected grasp with the verifier and proves every expected infeasibility by enumeration.

``designs/<name>.json`` are bundled design files (docs/contract.md, hand design):
``grasp-planner design NAME`` runs one by name.
"""

from __future__ import annotations

import json
from importlib.resources import files
from importlib.resources.abc import Traversable
from typing import Any

from planner.model.schema import shown

__all__ = ["names", "path", "load", "design_names", "load_design"]


def _root() -> Traversable:
    return files(__name__)


def _stem(name: str) -> str:
    return name[: -len(".json")] if name.endswith(".json") else name


def names() -> list[str]:
    """Sorted names (file stems) of the bundled problems."""
    return sorted(_stem(p.name) for p in _root().iterdir() if p.name.endswith(".json") and p.is_file())


def path(name: str) -> Traversable:
    """The resource of problem ``name`` (with or without ``.json``); KeyError if unknown. Only a
    bundled name is looked up: ``../x`` or a 70,000-character name is unknown, not a path."""
    stem = _stem(name)
    if stem not in names():
        raise KeyError(f"unknown problem {shown(name)}; known: {', '.join(names())}")
    return _root() / f"{stem}.json"


def load(name: str) -> dict[str, Any]:
    """The parsed JSON of problem ``name`` (a dict; validate it with planner.model.schema.Problem)."""
    return json.loads(path(name).read_text(encoding="utf-8"))


def design_names() -> list[str]:
    """Sorted names of the bundled design files."""
    root = _root() / "designs"
    return sorted(_stem(p.name) for p in root.iterdir() if p.name.endswith(".json") and p.is_file())


def load_design(name: str) -> dict[str, Any]:
    """The parsed JSON of bundled design ``name``; KeyError if unknown (bundled names only)."""
    stem = _stem(name)
    if stem not in design_names():
        raise KeyError(f"unknown design {shown(name)}; known: {', '.join(design_names())}")
    return json.loads((_root() / "designs" / f"{stem}.json").read_text(encoding="utf-8"))
