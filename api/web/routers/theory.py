"""The papers' theory: kinematics, primary circle (Theorem 15), families (Proposition 19), R_K."""

from typing import Annotated

from fastapi import APIRouter, Body

from ...contract.models import (
    FamilyRequest,
    FamilyResponse,
    FingerRequest,
    KinematicsRequest,
    KinematicsResponse,
    PrimaryResponse,
    ReachableRequest,
    ReachableResponse,
)
from ...core.examples import examples
from ...work import tasks
from ..deps import AnalysisDep

router = APIRouter(tags=["theory"])
EX = examples()


@router.post("/kinematics", operation_id="compute_kinematics", response_model=KinematicsResponse,
             summary="Junctions of a finger configuration")
async def post_kinematics(body: Annotated[KinematicsRequest, Body(openapi_examples=EX["kinematics"])],
                          analysis: AnalysisDep) -> KinematicsResponse:
    """Junctions x_0..x_K from the controls (docs/conventions.md, fingers) and the self-intersecting pairs."""
    data = await analysis(tasks.kinematics_task, (body.finger.model_dump(mode="json"), body.u, body.v))
    return KinematicsResponse.model_validate(data)


@router.post("/primary", operation_id="primary_circle", response_model=PrimaryResponse,
             summary="Primary grasped circle (Theorem 15)")
async def post_primary(body: Annotated[FingerRequest, Body(openapi_examples=EX["primary"])],
                       analysis: AnalysisDep) -> PrimaryResponse:
    """The primary grasped circle, its configuration and alphas (Proposition 17), or why none
    exists (``threshold_rho``)."""
    return PrimaryResponse.model_validate(await analysis(tasks.primary_task, (body.finger.model_dump(mode="json"),)))


@router.post("/family", operation_id="self_similar_family", response_model=FamilyResponse,
             summary="Self-similar grasped circles (Proposition 19)")
async def post_family(body: Annotated[FamilyRequest, Body(openapi_examples=EX["family"])],
                      analysis: AnalysisDep) -> FamilyResponse:
    """Prepending 1..depth control pairs to a grasp maps its circle to smaller grasped circles;
    every child returned is verified. The base is the finger's primary grasp unless given."""
    base = body.base.model_dump(mode="json") if body.base is not None else None
    data = await analysis(tasks.family_task, (body.finger.model_dump(mode="json"), body.depth, base, body.tolerance))
    return FamilyResponse.model_validate(data)


@router.post("/reachable", operation_id="reachable_set", response_model=ReachableResponse,
             summary="Reachable endpoints R_K and the hull")
async def post_reachable(body: Annotated[ReachableRequest, Body(openapi_examples=EX["reachable"])],
                         analysis: AnalysisDep) -> ReachableResponse:
    """All 4^K endpoints x_K (an even subsample beyond ``max_points``) and the convex hull of
    the asymptotic reachable set (Lemma 12)."""
    data = await analysis(tasks.reachable_task, (body.finger.model_dump(mode="json"), body.depth,
                                                body.max_points, body.hull))
    return ReachableResponse.model_validate(data)
