"""The bundled problems and the planning methods."""

from fastapi import APIRouter
from starlette.exceptions import HTTPException

import problems
from planner.model.methods import METHODS, OBJECTIVE_SUMMARIES, describe_auto
from planner.model.schema import Problem

from ...contract.errors import ErrorResponse, shown
from ...contract.models import MethodList, MethodSummary, ObjectiveSummary, ProblemList, ProblemSummary

router = APIRouter(tags=["problems"])


@router.get("/methods", operation_id="list_methods", response_model=MethodList,
            summary="The planning methods and their capabilities")
async def get_methods() -> MethodList:
    return MethodList(
        auto=describe_auto(),
        methods=[MethodSummary(name=m.name, summary=m.summary, proves_infeasibility=m.proves_infeasibility,
                               exact=m.exact, solvers=list(m.solvers), max_fingers=m.max_fingers,
                               max_phalanges=m.max_phalanges, free_sections=list(m.free_sections))
                 for m in METHODS],
        objectives=[ObjectiveSummary(name=name, summary=text) for name, text in OBJECTIVE_SUMMARIES.items()])


@router.get("/problems", operation_id="list_problems", response_model=ProblemList, summary="The bundled problems")
async def get_problems() -> ProblemList:
    rows = []
    for name in problems.names():
        d = problems.load(name)
        rows.append(ProblemSummary(name=name, description=d.get("description"),
                                   expected_status=(d.get("expected") or {}).get("status")))
    return ProblemList(problems=rows)


@router.get("/problems/{name}", operation_id="get_problem", response_model=Problem, summary="One bundled problem",
            responses={404: {"model": ErrorResponse, "description": "unknown problem"}})
async def get_problem(name: str) -> Problem:
    if name not in problems.names():
        raise HTTPException(404, f"name: unknown problem {shown(name)}; known: {', '.join(problems.names())}")
    return Problem.model_validate(problems.load(name))
