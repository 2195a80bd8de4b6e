"""Input limits and the service's fixed bounds (the settings are :mod:`api.core.config`'s).

The schema's own limits (:mod:`planner.model.schema`) apply on top: K <= 40 phalanges, <= 10 fingers,
``time_limit <= 300`` s, ``max_solutions <= 50``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from planner.check.verify import work
from planner.model.schema import MAX_FINGERS, MAX_PHALANGES, MAX_SOLUTIONS, MAX_TIME_LIMIT_S, Problem

if TYPE_CHECKING:
    from ..core.config import Settings

#: POST /v1/family: largest number of prepended control pairs (4 + 16 + 64 + 256 circles)
MAX_FAMILY_DEPTH = 4
#: POST /v1/reachable: largest K (4^12 = 16.8 M endpoints, about 2 s and 1 GB in a worker)
MAX_REACHABLE_DEPTH = 12
#: POST /v1/reachable: default and largest number of endpoints returned
DEFAULT_MAX_POINTS = 4096
MAX_POINTS = 65536
#: POST /v1/verify: grasps per request
MAX_GRASPS = MAX_SOLUTIONS
#: a worker still busy this long after its deadline is killed and replaced
KILL_GRACE_S = 1.0
#: Retry-After (seconds) sent with a 503
RETRY_AFTER_S = 1



def check_work(problem: Problem, grasps: int, settings: Settings) -> None:
    """A verify or render request's estimated cost (:func:`planner.check.verify.work`, in
    segment pairs) within ``GRASP_PLANNER_MAX_ANALYSIS_WORK``, else a 422 naming the setting."""
    from .errors import BadInput  # errors -> models -> limits: imported when first needed

    cost = work(problem, grasps)
    limit = settings.max_analysis_work
    if cost > limit:
        raise BadInput(f"grasps: {grasps} grasp(s) of this hand are an estimated {cost:,} segment pairs to check, "
                       f"more than this server's limit of {limit:,} (GRASP_PLANNER_MAX_ANALYSIS_WORK)")


__all__ = ["check_work",
    "MAX_FAMILY_DEPTH", "MAX_REACHABLE_DEPTH", "DEFAULT_MAX_POINTS", "MAX_POINTS", "MAX_GRASPS",
    "KILL_GRACE_S", "RETRY_AFTER_S", "MAX_FINGERS", "MAX_PHALANGES", "MAX_TIME_LIMIT_S",
]
