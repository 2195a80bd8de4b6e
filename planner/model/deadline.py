"""One termination condition for every long search (OMPL's ``PlannerTerminationCondition``).

A :class:`Deadline` is created once per request by the facade (:func:`planner.solve.plan.plan`) and
passed down to every backend in :class:`planner.solve.backends.base.SolveOptions`; every loop that can
run long calls :meth:`Deadline.check` (which raises :class:`DeadlineReached`) or asks
:meth:`Deadline.expired`, and a solver call that cannot be interrupted gets
:meth:`Deadline.remaining` as its own limit.
"""

from __future__ import annotations

import time
from collections.abc import Callable


class DeadlineReached(Exception):
    """The time limit was reached inside a search; the search returns what it has."""


class Deadline:
    """A point in ``time.monotonic()`` time after which searches stop.

    Examples
    --------
    >>> d = Deadline.after(5.0)
    >>> 4.9 < d.remaining() <= 5.0
    True
    >>> d.expired()
    False
    """

    __slots__ = ("at", "cancel")

    def __init__(self, at: float, cancel: Callable[[], bool] | None = None) -> None:
        self.at = float(at)
        #: also expired once ``cancel()`` is True (a job's cancellation flag; it polls cheaply)
        self.cancel = cancel

    @classmethod
    def after(cls, seconds: float) -> Deadline:
        return cls(time.monotonic() + seconds)

    def remaining(self) -> float:
        """Seconds left (0 when expired or cancelled)."""
        if self.cancel is not None and self.cancel():
            return 0.0
        return max(0.0, self.at - time.monotonic())

    def expired(self) -> bool:
        return time.monotonic() >= self.at or (self.cancel is not None and self.cancel())

    def check(self) -> None:
        """Raise :class:`DeadlineReached` when expired (cheap: call it in every long loop)."""
        if time.monotonic() >= self.at or (self.cancel is not None and self.cancel()):
            raise DeadlineReached

    def __repr__(self) -> str:
        return f"Deadline(remaining={self.remaining():.3f} s)"
