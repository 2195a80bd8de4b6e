"""``POST /v1/verify``: grasps -> the exact verifier's reports."""

from typing import Annotated

from fastapi import APIRouter, Body

from ...contract.limits import check_work
from ...contract.models import VerifyRequest, VerifyResponse
from ...core.examples import examples
from ...work import tasks
from ..deps import AnalysisDep, SettingsDep

router = APIRouter(tags=["verify"])


@router.post("/verify", operation_id="verify", response_model=VerifyResponse,
             summary="Check grasps with the exact verifier")
async def post_verify(body: Annotated[VerifyRequest, Body(openapi_examples=examples()["verify"])],
                      analysis: AnalysisDep, settings: SettingsDep) -> VerifyResponse:
    """One report per grasp (docs/conventions.md, what a grasp is), each with ``valid`` and the violations."""
    check_work(body.problem, len(body.grasps), settings)
    grasps = [g.model_dump(mode="json") for g in body.grasps]
    reports = await analysis(tasks.verify_task, (body.problem.model_dump(mode="json"), grasps))
    return VerifyResponse.model_validate({"reports": reports})
