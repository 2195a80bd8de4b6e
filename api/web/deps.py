"""What the routers get injected (``Depends``): the settings, the plans' two lanes (:class:`Lanes`:
the light and the heavy worker pool), the analysis pool (the rest), the job service, the caller's
token name. All are built once per app by
:func:`api.web.app.create_app` and kept on ``app.state``.

The providers are ``async def`` on purpose: FastAPI runs a plain ``def`` dependency in a thread
(a hop there and back, ~0.7 ms per request on this machine); these only read ``app.state``."""

import logging
import time
from collections.abc import Callable, Sequence
from typing import Annotated, Any

from fastapi import Depends, Request
from starlette.exceptions import HTTPException

from ..contract.errors import BadInput
from ..contract.limits import RETRY_AFTER_S
from ..core.config import Settings
from ..core.pool import Overloaded, TaskError, TaskTimeout, WorkerPool
from ..work.jobs import JobService

log = logging.getLogger("grasp_planner.api")


class Compute:
    """``await compute(fn, args)``: ``fn(*args)`` in a pool within ``timeout`` seconds (the
    setting ``setting`` names it in the 503). Over capacity -> 503, the task's ValueError -> 422,
    overrun -> ``on_timeout(reason)`` if given, else 503."""

    def __init__(self, pool: WorkerPool, timeout: float, setting: str) -> None:
        self.pool = pool
        self.timeout = timeout
        self.setting = setting

    async def __call__(self, fn: Callable[..., Any], args: Sequence[Any], timeout: float | None = None,
                       on_timeout: Callable[[str], Any] | None = None) -> Any:
        limit = self.timeout if timeout is None else timeout
        try:
            return await self.pool.run(fn, args, limit)
        except (Overloaded, TaskTimeout, TaskError) as exc:
            return self.failed(exc, fn, limit, timeout is None, on_timeout)

    def failed(self, exc: Exception, fn: Callable[..., Any], limit: float, named: bool,
               on_timeout: Callable[[str], Any] | None) -> Any:
        """The answer to a call that failed with ``exc``: raised (503, 422, 500), or
        ``on_timeout``'s value for an overrun."""
        retry = {"Retry-After": str(RETRY_AFTER_S)}
        if isinstance(exc, Overloaded):
            raise HTTPException(503, f"{exc}: retry later", headers=retry) from None
        if isinstance(exc, TaskTimeout):
            if on_timeout is not None:
                return on_timeout(str(exc))
            setting = f" ({self.setting})" if named else ""
            raise HTTPException(503, f"computation exceeded the server limit of {limit:g} s{setting}: {exc}",
                                headers=retry) from None
        assert isinstance(exc, TaskError)
        if exc.kind == "value_error":
            raise BadInput(exc.message) from None
        raise RuntimeError(f"worker task {getattr(fn, '__name__', fn)} failed:\n{exc.message}") from None


class Lanes:
    """``await lanes(cost, fn, args, timeout, on_timeout)``: a plan in the light lane when its
    estimated cost (:func:`api.contract.limits.plan_cost`) is at most ``max_cost``, else in the heavy
    lane (docs/lanes.md). A light call still running ``cap`` seconds after it was admitted
    (waiting included) is abandoned, its worker killed and replaced, and the call started again in
    the heavy lane with what is left of ``timeout``: a light request that turns out heavy is moved,
    not stopped, and the light lane never holds one for longer than ``cap``. Each lane's queue is
    bounded (then 503 + Retry-After, :class:`Compute`)."""

    def __init__(self, light: Compute, heavy: Compute, max_cost: int, cap: float) -> None:
        self.light = light
        self.heavy = heavy
        self.max_cost = max_cost
        self.cap = cap
        #: light calls moved to the heavy lane since the server started
        self.moved = 0

    async def __call__(self, cost: int, fn: Callable[..., Any], args: Sequence[Any], timeout: float,
                       on_timeout: Callable[[str], Any] | None = None) -> Any:
        if cost > self.max_cost:
            return await self.heavy(fn, args, timeout, on_timeout)
        if timeout <= self.cap:
            return await self.light(fn, args, timeout, on_timeout)
        t0 = time.monotonic()
        try:
            return await self.light.pool.run(fn, args, self.cap)
        except TaskTimeout as exc:
            self.moved += 1
            log.info("light lane cap reached: moved to the heavy lane",
                     extra={"fields": {"event": "lane_moved", "cost": cost, "cap": self.cap, "reason": str(exc)}})
        except (Overloaded, TaskError) as exc:
            return self.light.failed(exc, fn, self.cap, False, on_timeout)
        return await self.heavy(fn, args, timeout - (time.monotonic() - t0), on_timeout)


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_lanes(request: Request) -> Lanes:
    return request.app.state.lanes


async def get_analysis(request: Request) -> Compute:
    return request.app.state.analysis


async def get_jobs(request: Request) -> JobService:
    return request.app.state.jobs


async def get_principal(request: Request) -> str | None:
    """The name of the caller's token (None without tokens: local use, no owners)."""
    return getattr(request.state, "principal", None)


SettingsDep = Annotated[Settings, Depends(get_settings)]
#: the plans' light and heavy lanes
LanesDep = Annotated[Lanes, Depends(get_lanes)]
#: the analysis pool (verify, render, kinematics, theory), with its own short time limit
AnalysisDep = Annotated[Compute, Depends(get_analysis)]
PrincipalDep = Annotated[str | None, Depends(get_principal)]
JobsDep = Annotated[JobService, Depends(get_jobs)]
