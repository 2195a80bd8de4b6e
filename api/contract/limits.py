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

#: POST /v1/plan's cost rule (:func:`plan_cost`): a factor per option that multiplies the work
#: per phalanx. Objectives that rank grasps search past the first one (max_quality scores each
#: candidate's wrench space); local methods run an NLP per start; a free pose plans a region of
#: poses; the near miss and the approach run searches of their own after the plan.
OBJECTIVE_COST = {"feasible": 1, "nearest": 1, "min_phalanges": 2, "max_margin": 2, "max_quality": 4}
METHOD_COST = {"continuous": 4, "minlp": 4, "milp": 2}  # other methods (and auto on binary fingers): 1
CONTINUOUS_COST = 4  # a continuous finger: auto routes to the continuous method
FREE_COST = 4
NEAR_MISS_COST = 2
APPROACH_COST = 2


def plan_cost(problem: Problem) -> int:
    """The estimated cost of planning ``problem``, in phalanx units: the phalanges of the hand
    (fingers x K) times a factor per option (``OBJECTIVE_COST``, ``METHOD_COST``, ``FREE_COST``
    for ``object.free``, ``NEAR_MISS_COST`` for ``options.near_miss`` on a fixed pose,
    ``APPROACH_COST`` for ``options.approach``). The service's light lane takes a plan whose cost
    is at most ``GRASP_PLANNER_LIGHT_MAX_COST`` (docs/lanes.md). Only what the problem says counts,
    never a measurement: the same problem is in the same lane on every machine.

    The bundled problems cost 4 (``square_flush``: two fingers of K = 1, near miss on) to 100
    (``prism_three_planes``: 50 phalanges), ``primary_2pi3_rho2`` 8; 10 fingers of K = 40 with
    ``max_quality`` cost 3,200."""
    opts = problem.options
    method = METHOD_COST.get(opts.method, CONTINUOUS_COST if opts.method == "auto" and problem.continuous else 1)
    cost = sum(f.phalanges for f in problem.hand.fingers) * OBJECTIVE_COST.get(opts.objective, 1) * method
    if problem.free is not None:
        cost *= FREE_COST
    elif opts.near_miss:  # the near miss searches around a fixed pose only
        cost *= NEAR_MISS_COST
    return cost * (APPROACH_COST if opts.approach else 1)



def check_work(problem: Problem, grasps: int, settings: Settings) -> None:
    """A verify or render request's estimated cost (:func:`planner.check.verify.work`, in
    segment pairs) within ``GRASP_PLANNER_MAX_ANALYSIS_WORK``, else a 422 naming the setting."""
    from .errors import BadInput  # errors -> models -> limits: imported when first needed

    cost = work(problem, grasps)
    limit = settings.max_analysis_work
    if cost > limit:
        raise BadInput(f"grasps: {grasps} grasp(s) of this hand are an estimated {cost:,} segment pairs to check, "
                       f"more than this server's limit of {limit:,} (GRASP_PLANNER_MAX_ANALYSIS_WORK)")


__all__ = ["check_work", "plan_cost",
    "MAX_FAMILY_DEPTH", "MAX_REACHABLE_DEPTH", "DEFAULT_MAX_POINTS", "MAX_POINTS", "MAX_GRASPS",
    "KILL_GRACE_S", "RETRY_AFTER_S", "MAX_FINGERS", "MAX_PHALANGES", "MAX_TIME_LIMIT_S",
]
