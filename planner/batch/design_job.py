"""A design job's entry point (docs/contract.md, hand design): a grid design
(:func:`planner.batch.design.run_grid`) or an Optuna search
(:func:`planner.batch.design_search.run_search`)."""

from __future__ import annotations

from typing import Any

from .design import DesignSpec, check, parse_design, run_grid
from .design_search import run_search


def run_design(spec: DesignSpec | dict[str, Any], output: str, **kw: Any):
    """Score every design on every target and write the designs table to ``output`` and the
    evaluations table beside it (planner.batch.design.evaluations_path); planner.batch.runner.run_job
    options. With a ``search``, the designs are the search's trials."""
    spec = parse_design(spec)
    check(spec)
    if spec.search is not None:
        return run_search(spec, output, **kw)
    return run_grid(spec, output, **kw)
