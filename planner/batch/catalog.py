"""The catalog as batch work (docs/contract.md, batch work): one task per subtree of the
finger's configurations (planner.solve.catalog.catalog_rows), merged into one table."""

from __future__ import annotations

import math
from typing import Any

from ..model.deadline import Deadline, DeadlineReached
from ..model.schema import Finger
from ..solve.catalog import MAX_PHALANGES, catalog_rows, finger_size, merge, task_starts


def catalog_task(finger_json: str, k: int, start: list[list[int]], cancel: Any = None) -> list[dict[str, Any]]:
    """One distributed task: the rows of one subtree (JSON-friendly arguments). ``cancel()`` True
    (the job's flag) stops it through its deadline, and then :class:`~planner.batch.sweep.Cancelled`
    is raised: a cut-short subtree is no result."""
    from .sweep import Cancelled

    finger = Finger.model_validate_json(finger_json)
    stop = None if cancel is None else Deadline(math.inf, cancel)
    try:
        return catalog_rows(finger, k, tuple((int(j), int(m)) for j, m in start), stop)
    except DeadlineReached:
        raise Cancelled("catalog task cancelled") from None


def tasks(finger: Finger, k: int) -> list[Any]:
    from .runner import Task

    text = finger.model_dump_json()
    return [Task("-".join(f"{j}.{m}" for j, m in s), catalog_task, (text, k, [list(p) for p in s]))
            for s in task_starts(finger, k)]


def run_catalog(finger: Finger | dict[str, Any], k: int, output: str, **kw: Any):
    """The catalog as a batch job (planner.batch.runner.run_job options: workers, scheduler, resume)."""
    from .runner import run_job

    finger = finger if isinstance(finger, Finger) else Finger.model_validate(finger)
    if not 1 <= k <= MAX_PHALANGES:
        raise ValueError(f"phalanges: the catalog takes 1 <= K <= {MAX_PHALANGES} (got {k})")
    size = finger_size(finger, k)
    spec = {"finger": finger.model_dump(mode="json"), "phalanges": k}
    return run_job("catalog", spec, tasks(finger, k), output, merge=lambda parts: merge(parts, size), **kw)
