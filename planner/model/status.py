"""The one status type, and the one rule that turns what a search found and proved into it.

Every result, every backend's outcome and every sub-solver's answer (the master's MILP, the
conic force problems) is typed with :class:`Status`; nothing compares status strings. The
meanings (docs/contract.md):

* ``OPTIMAL``: grasps found, and the best for the objective proven (for ``feasible`` any
  grasp is optimal). For a sub-solver: solved (to optimality, or a feasibility problem solved).
* ``FEASIBLE``: grasps found, but a limit stopped the proof of optimality. For a sub-solver: a
  solution at a limit.
* ``INFEASIBLE``: proven that none exists.
* ``TIMEOUT``: neither an answer nor a proof (a limit, or a solver status that proves nothing).
"""

from __future__ import annotations

from enum import StrEnum
from typing import Literal

#: why a free-pose search (a near miss, a nearest radius) stopped short of a proof
#: (``stats.stopped_by``; docs/contract.md, free pose): its work budget, its time, an angle it
#: searched at its candidates only (friction, a load, an ellipse), a load, a segment of poses not
#: decided along its length
StoppedBy = Literal["budget", "time_limit", "angle", "load", "family"]


class Status(StrEnum):
    """A ``str``: it compares and serialises as its value."""

    OPTIMAL = "optimal"
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    TIMEOUT = "timeout"

    @property
    def has_answer(self) -> bool:
        return self in (Status.OPTIMAL, Status.FEASIBLE)


def status_of(found: bool, proven: bool, objective: str = "feasible") -> Status:
    """The status of a search that ``found`` grasps (or not) and completed its proof (``proven``:
    its search space was exhausted, or its relaxation is infeasible). ``feasible`` needs no
    proof of optimality: any grasp is optimal."""
    if found:
        return Status.OPTIMAL if proven or objective == "feasible" else Status.FEASIBLE
    return Status.INFEASIBLE if proven else Status.TIMEOUT
