"""grasp-planner: optimisation-based grasp planning for discretely actuated robot hands.

The math lives here (no web code): the problem schema, kinematics, the exact verifier, the
papers' theory and the planning backends. Typical use::

    from planner import plan, verify
    result = plan(problem_dict)          # docs/contract.md result, grasps already verified
    report = verify(problem_dict, grasp) # docs/conventions.md, what a grasp is verdict
"""

from .check.result import PlanResult
from .check.verify import Report, verify
from .model.schema import Finger, GraspSpec, Problem, parse_problem
from .model.status import Status
from .solve.plan import plan

__version__ = "0.1.0"

__all__ = ["plan", "verify", "Problem", "Finger", "GraspSpec", "PlanResult", "Report", "parse_problem",
           "Status", "__version__"]
