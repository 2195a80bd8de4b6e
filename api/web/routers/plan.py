"""``POST /v1/plan``: problem -> result.

The service's hot path, kept short (issue 11; ``python -m bench.http`` measures it): FastAPI
validates the body once as :class:`planner.model.schema.Problem` (its 422s); that model is pickled to
a worker as it is (no second validation there), and the worker answers with the response's JSON
bytes (:func:`api.work.tasks.plan_task`: :class:`api.contract.models.PlanResponse` encoded as FastAPI
would encode it), which are sent untouched; ``response_model`` still documents them. A plan runs in the
light or the heavy lane by its estimated cost (:func:`api.contract.limits.plan_cost`, docs/lanes.md). The settings and
the lanes come by ``Depends`` (:mod:`api.web.deps`: async providers, no thread hop).
"""

import time
from typing import Annotated, Any

from fastapi import APIRouter, Body, Request, Response

from planner.model.methods import AUTO
from planner.model.schema import Problem

from ...contract.errors import BadInput
from ...contract.limits import KILL_GRACE_S, plan_cost
from ...contract.models import PlanResponse
from ...core.examples import examples
from ...work import tasks
from ..deps import LanesDep, SettingsDep

router = APIRouter(tags=["plan"])


@router.post("/plan", operation_id="plan", response_model=PlanResponse, summary="Plan a grasp: problem -> result")
async def post_plan(request: Request, problem: Annotated[Problem, Body(openapi_examples=examples()["plan"])],
                    settings: SettingsDep, lanes: LanesDep) -> Any:
    """Solve a problem. ``options.time_limit`` is capped at the server maximum
    (``GRASP_PLANNER_MAX_TIME_LIMIT``) and covers the whole request, waiting for a worker
    included. A solve still running a grace second after the limit is stopped and its worker
    replaced: status ``timeout``. Cheap plans take the light lane, which moves one that outgrows
    ``GRASP_PLANNER_LIGHT_TIME_CAP`` to the heavy lane; a full heavy lane answers 503 +
    ``Retry-After`` (docs/lanes.md)."""
    t0 = time.monotonic()
    limit = min(problem.options.time_limit, settings.max_time_limit)
    refusal = problem.auto_refusal() if problem.options.method == AUTO else None
    if refusal:
        raise BadInput(refusal)

    def stopped(reason: str) -> PlanResponse:
        return PlanResponse.model_validate(
            tasks.timeout_result(problem.options.method, limit, time.monotonic() - t0, reason))

    # the approach's and the near miss's caps come after the limit: the kill deadline waits for them
    out = await lanes(plan_cost(problem), tasks.plan_task, (problem, limit, t0 + limit),
                      limit + problem.options.extra_seconds + KILL_GRACE_S, on_timeout=stopped)
    if isinstance(out, PlanResponse):  # stopped: FastAPI encodes it (the rare path)
        request.state.planner_method = out.method
        request.state.planner_status = str(out.status)
        return out
    method, status, body = out
    request.state.planner_method = method
    request.state.planner_status = status
    return Response(body, media_type="application/json")
