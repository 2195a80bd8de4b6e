"""grasp-planner: optimisation-based grasp planning for discretely actuated robot hands.

The math lives here (no web code): the problem schema, kinematics, the exact verifier, the
papers' theory and the planning backends. Typical use::

    from planner import plan, verify
    result = plan(problem_dict)          # docs/contract.md result, grasps already verified
    report = verify(problem_dict, grasp) # docs/conventions.md, what a grasp is verdict
"""

from .plan import plan
from .result import PlanResult
from .schema import Finger, GraspSpec, Problem, parse_problem
from .verify import Report, verify

__version__ = "0.1.0"

__all__ = ["plan", "verify", "Problem", "Finger", "GraspSpec", "PlanResult", "Report", "parse_problem",
           "__version__"]
