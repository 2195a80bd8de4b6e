"""``/health`` and ``/version`` (never need the token)."""

import platform

from fastapi import APIRouter

from planner import __version__

from ..deps import PoolDep
from ..models import Health, VersionInfo

router = APIRouter(tags=["health"])


@router.api_route("/health", methods=["GET", "HEAD"], operation_id="health", response_model=Health,
                  summary="Liveness (no token needed; HEAD too)")
async def get_health(pool: PoolDep) -> Health:
    return Health(status="ok", workers=pool.size, idle=pool.idle, busy=pool.busy, waiting=pool.waiting)


@router.get("/version", operation_id="version", response_model=VersionInfo, summary="Package version")
async def get_version() -> VersionInfo:
    return VersionInfo(name="grasp-planner", version=__version__, api="v1", python=platform.python_version())
