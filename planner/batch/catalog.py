"""The catalog as batch work (docs/contract.md, batch work): one task per subtree of the
finger's configurations (planner.solve.catalog.catalog_rows), merged into one table."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..model.deadline import Deadline, DeadlineReached
from ..model.schema import Finger
from ..solve.catalog import MAX_PHALANGES, _Finger, catalog_rows, finger_size, merge, task_starts

#: the cost of a catalog on one job worker: CPU seconds per task and per configuration searched
#: (least squares on rho 2, omega 2pi/3, K = 8..11: within 7 % of each), and the largest task's
#: resident memory per configuration of its subtree (4.2 KB at K = 11, 4.3 KB at K = 12: 582 MB);
#: ``python -m bench.job_budgets``, README "Job budgets"
TASK_S = 0.0098
CONFIGURATION_S = 1.0e-4
CONFIGURATION_BYTES = 4_400


@dataclass(frozen=True)
class Cost:
    """What a catalog costs (:func:`cost`): the configurations its search visits at most, its
    tasks, their estimated CPU seconds in all, and the estimated memory of its largest task."""

    configurations: int
    tasks: int
    seconds: float
    task_bytes: int


def subtree_sizes(finger: Finger, k: int) -> list[int]:
    """``sizes[j]``: the canonical configurations in the subtree of a node whose last extended
    phalanx is ``j``, itself included (planner.solve.catalog's canonical children; a
    self-intersecting prefix cuts some, so the search visits at most these)."""
    table = _Finger(finger, k).table
    sizes = [1] * (k + 1)
    for j in range(k - 1, -1, -1):
        sizes[j] = 1 + sum(sizes[e] for e in table[j][0].tolist())
    return sizes


def cost(finger: Finger, k: int) -> Cost:
    """The estimated cost of the catalog of ``finger`` at ``K = k`` (its tasks' weights are their
    subtrees' sizes: :func:`tasks`)."""
    weights = [t.weight for t in tasks(finger, k)]
    n = sum(weights)
    return Cost(n, len(weights), len(weights) * TASK_S + n * CONFIGURATION_S,
                max(weights, default=0) * CONFIGURATION_BYTES)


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
    sizes = subtree_sizes(finger, k)
    # a task counts the configurations of its subtree (at most those: the progress is the search's)
    return [Task("-".join(f"{j}.{m}" for j, m in s), catalog_task, (text, k, [list(p) for p in s]), sizes[s[-1][0]])
            for s in task_starts(finger, k)]


def run_catalog(finger: Finger | dict[str, Any], k: int, output: str, **kw: Any):
    """The catalog as a batch job (planner.batch.runner.run_job options: workers, scheduler, resume)."""
    from .runner import run_job

    finger = finger if isinstance(finger, Finger) else Finger.model_validate(finger)
    if not 1 <= k <= MAX_PHALANGES:
        raise ValueError(f"phalanges: the catalog takes 1 <= K <= {MAX_PHALANGES} (got {k})")
    size = finger_size(finger, k)
    spec = {"finger": finger.model_dump(mode="json"), "phalanges": k}
    return run_job("catalog", spec, tasks(finger, k), output, merge=lambda parts: merge(parts, size),
                   unit="configuration", **kw)
