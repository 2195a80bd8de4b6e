"""``POST /v1/plan``: problem -> result."""

import time
from typing import Annotated, Any

from fastapi import APIRouter, Body, Request

from planner.schema import Problem

from .. import tasks
from ..deps import ComputeDep, SettingsDep
from ..examples import examples
from ..limits import KILL_GRACE_S
from ..models import PlanResponse

router = APIRouter(tags=["plan"])


@router.post("/plan", operation_id="plan", response_model=PlanResponse, summary="Plan a grasp: problem -> result")
async def post_plan(request: Request, problem: Annotated[Problem, Body(openapi_examples=examples()["plan"])],
                    settings: SettingsDep, compute: ComputeDep) -> PlanResponse:
    """Solve a problem. ``options.time_limit`` is capped at the server maximum
    (``GRASP_PLANNER_MAX_TIME_LIMIT``) and covers the whole request, waiting for a worker
    included. A solve still running a grace second after the limit is stopped and its worker
    replaced: status ``timeout``."""
    t0 = time.monotonic()
    limit = min(problem.options.time_limit, settings.max_time_limit)

    def stopped(reason: str) -> dict[str, Any]:
        return tasks.timeout_result(problem.options.method, limit, time.monotonic() - t0, reason)

    data = await compute(tasks.plan_task, (problem.model_dump(mode="json"), limit, t0 + limit),
                         limit + KILL_GRACE_S, on_timeout=stopped)
    request.state.planner_method = data["method"]
    return PlanResponse.model_validate(data)
