"""Input limits and the service's fixed bounds (the settings are :mod:`api.config`'s).

The schema's own limits (:mod:`planner.schema`) apply on top: K <= 40 phalanges, <= 10 fingers,
``time_limit <= 300`` s, ``max_solutions <= 50``.
"""

from __future__ import annotations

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
    "MAX_FAMILY_DEPTH", "MAX_REACHABLE_DEPTH", "DEFAULT_MAX_POINTS", "MAX_POINTS", "MAX_GRASPS",
    "COMPUTE_TIMEOUT_S", "KILL_GRACE_S", "RETRY_AFTER_S", "MAX_FINGERS", "MAX_PHALANGES", "MAX_TIME_LIMIT_S",
]
