"""What the routers get injected (``Depends``): the settings, the worker pools' ``compute`` (plans)
and ``analysis`` (the rest), the job service, the caller's token name. All are built once per app by
:func:`api.web.app.create_app` and kept on ``app.state``.

The providers are ``async def`` on purpose: FastAPI runs a plain ``def`` dependency in a thread
(a hop there and back, ~0.7 ms per request on this machine); these only read ``app.state``."""

from collections.abc import Callable, Sequence
from typing import Annotated, Any

from fastapi import Depends, Request
from starlette.exceptions import HTTPException

from ..contract.errors import BadInput
from ..contract.limits import RETRY_AFTER_S
from ..core.config import Settings
from ..core.pool import Overloaded, TaskError, TaskTimeout, WorkerPool
from ..work.jobs import JobService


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
        retry = {"Retry-After": str(RETRY_AFTER_S)}
        try:
            return await self.pool.run(fn, args, limit)
        except Overloaded as exc:
            raise HTTPException(503, f"{exc}: retry later", headers=retry) from None
        except TaskTimeout as exc:
            if on_timeout is not None:
                return on_timeout(str(exc))
            named = f" ({self.setting})" if timeout is None else ""
            raise HTTPException(503, f"computation exceeded the server limit of {limit:g} s{named}: {exc}",
                                headers=retry) from None
        except TaskError as exc:
            if exc.kind == "value_error":
                raise BadInput(exc.message) from None
            raise RuntimeError(f"worker task {getattr(fn, '__name__', fn)} failed:\n{exc.message}") from None


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_compute(request: Request) -> Compute:
    return request.app.state.compute


async def get_analysis(request: Request) -> Compute:
    return request.app.state.analysis


async def get_jobs(request: Request) -> JobService:
    return request.app.state.jobs


async def get_principal(request: Request) -> str | None:
    """The name of the caller's token (None without tokens: local use, no owners)."""
    return getattr(request.state, "principal", None)


SettingsDep = Annotated[Settings, Depends(get_settings)]
ComputeDep = Annotated[Compute, Depends(get_compute)]
#: the analysis pool (verify, render, kinematics, theory), with its own short time limit
AnalysisDep = Annotated[Compute, Depends(get_analysis)]
PrincipalDep = Annotated[str | None, Depends(get_principal)]
JobsDep = Annotated[JobService, Depends(get_jobs)]
