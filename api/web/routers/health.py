"""``/health`` and ``/version`` (never need the token)."""

import platform

from fastapi import APIRouter, Request

from planner import __version__

from ...contract.models import Health, PoolLoad, VersionInfo
from ...core.pool import WorkerPool

router = APIRouter(tags=["health"])


@router.get("/health", operation_id="health", response_model=Health, summary="Liveness (no token needed; HEAD too)")
async def get_health(request: Request) -> Health:
    state = request.app.state
    return Health(status="ok", **_load(state.pool).model_dump(), light=_load(state.light_pool),
                  analysis=_load(state.analysis_pool),
                  jobs="dask" if state.settings.dask_scheduler else "local")


def _load(pool: WorkerPool) -> PoolLoad:
    return PoolLoad(workers=pool.size, idle=pool.idle, busy=pool.busy, waiting=pool.waiting)


# HEAD /health: the same answer without a body (monitors and load balancers probe with it)
router.add_api_route("/health", get_health, methods=["HEAD"], include_in_schema=False)


@router.get("/version", operation_id="version", response_model=VersionInfo, summary="Package version")
async def get_version() -> VersionInfo:
    return VersionInfo(name="grasp-planner", version=__version__, api="v1", python=platform.python_version())
