"""Server settings and input limits, read from the environment when the app is created.

=============================== ========= ===================================================
environment variable            default   meaning
=============================== ========= ===================================================
``GRASP_PLANNER_TOKEN``         (unset)   when set, every ``/v1`` endpoint needs
                                          ``Authorization: Bearer <token>``
``GRASP_PLANNER_WORKERS``       2         solver worker processes
``GRASP_PLANNER_QUEUE``         4         requests that may wait for a busy worker; more get 503
``GRASP_PLANNER_MAX_TIME_LIMIT`` 60       seconds: a request's ``options.time_limit`` is capped
                                          at this
``GRASP_PLANNER_MAX_BODY``      262144    bytes of request body; more get 413
=============================== ========= ===================================================

The schema's own limits (:mod:`planner.schema`) apply on top: K <= 40 phalanges, <= 10 fingers,
``time_limit <= 300`` s, ``max_solutions <= 50``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass

from planner.schema import MAX_FINGERS, MAX_PHALANGES, MAX_SOLUTIONS, MAX_TIME_LIMIT_S

#: POST /v1/family: largest number of prepended control pairs (4 + 16 + 64 + 256 circles)
MAX_FAMILY_DEPTH = 4
#: POST /v1/reachable: largest K (4^12 = 16.8 M endpoints, about 2 s and 1 GB in a worker)
MAX_REACHABLE_DEPTH = 12
#: POST /v1/reachable: default and largest number of endpoints returned
DEFAULT_MAX_POINTS = 4096
MAX_POINTS = 65536
#: POST /v1/verify: grasps per request
MAX_GRASPS = MAX_SOLUTIONS
#: bound on the other computations (verify, primary, family, reachable), whose inputs are
#: bounded by the limits above: a worker still busy after it is replaced, the request gets 503
COMPUTE_TIMEOUT_S = 120.0
#: a worker still busy this long after its deadline is killed and replaced
KILL_GRACE_S = 1.0
#: Retry-After (seconds) sent with a 503
RETRY_AFTER_S = 1

__all__ = [
    "Settings", "MAX_FAMILY_DEPTH", "MAX_REACHABLE_DEPTH", "DEFAULT_MAX_POINTS", "MAX_POINTS", "MAX_GRASPS",
    "COMPUTE_TIMEOUT_S", "KILL_GRACE_S", "RETRY_AFTER_S", "MAX_FINGERS", "MAX_PHALANGES", "MAX_TIME_LIMIT_S",
]


def _number(env: Mapping[str, str], name: str, default: float, low: float, high: float) -> float:
    raw = env.get(name, "").strip()
    if not raw:
        return default
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"{name}: not a number: {raw!r}") from None
    if not (math.isfinite(value) and low <= value <= high):
        raise ValueError(f"{name}: must be between {low:g} and {high:g} (got {raw})")
    return value


def _integer(env: Mapping[str, str], name: str, default: int, low: int, high: int) -> int:
    """An integer setting: ``2.7`` is refused (naming the variable), not silently truncated."""
    value = _number(env, name, default, low, high)
    if value != int(value):
        raise ValueError(f"{name}: must be a whole number between {low} and {high} (got {env.get(name)})")
    return int(value)


@dataclass(frozen=True)
class Settings:
    token: str | None = None
    workers: int = 2
    queue: int = 4
    max_time_limit: float = 60.0
    max_body: int = 256 * 1024

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> Settings:
        """Settings from ``env`` (default ``os.environ``); a bad value raises ValueError naming it."""
        env = os.environ if env is None else env
        return cls(
            token=env.get("GRASP_PLANNER_TOKEN") or None,
            workers=_integer(env, "GRASP_PLANNER_WORKERS", 2, 1, 64),
            queue=_integer(env, "GRASP_PLANNER_QUEUE", 4, 0, 1024),
            max_time_limit=_number(env, "GRASP_PLANNER_MAX_TIME_LIMIT", 60.0, 0.1, MAX_TIME_LIMIT_S),
            max_body=_integer(env, "GRASP_PLANNER_MAX_BODY", 256 * 1024, 1024, 64 * 1024 * 1024),
        )
