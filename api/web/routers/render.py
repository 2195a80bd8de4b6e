"""``POST /v1/render``: a problem and its grasps drawn as SVG."""

from typing import Annotated

from fastapi import APIRouter, Body
from fastapi.responses import Response

from ...contract.limits import check_work
from ...contract.models import RenderRequest
from ...core.examples import examples
from ...work import tasks
from ..deps import AnalysisDep, SettingsDep

router = APIRouter(tags=["render"])


@router.post("/render", operation_id="render", response_class=Response,
             summary="Draw a problem and its grasps as SVG",
             responses={200: {"description": "the SVG document (no XML declaration)",
                              "content": {"image/svg+xml": {"schema": {"type": "string"}}}}})
async def post_render(body: Annotated[RenderRequest, Body(openapi_examples=examples()["render"])],
                      analysis: AnalysisDep, settings: SettingsDep) -> Response:
    """The object, each finger's extended phalanges and junctions, contacts, force arrows
    scaled by alpha, bases, headings, a legend and a scale bar (:func:`planner.draw.render.render_problem`):
    one panel per grasp, or the problem alone without grasps. Every grasp is checked by the
    exact verifier: contacts and forces are its, the panel title its verdict (with ``frame``, a
    state of an approach: whether it keeps clear of the object and of itself)."""
    check_work(body.problem, len(body.grasps), settings)
    grasps = [g.model_dump(mode="json") for g in body.grasps]
    frame = (body.frame.stage, body.frame.stages) if body.frame is not None else None
    svg = await analysis(tasks.render_task, (body.problem.model_dump(mode="json"), grasps, frame))
    return Response(content=svg, media_type="image/svg+xml")
