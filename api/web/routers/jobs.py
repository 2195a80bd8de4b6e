"""``/v1/jobs``: HTTP to the job service (:mod:`api.work.jobs`); results by :mod:`api.work.results`."""

from datetime import UTC, datetime
from typing import Annotated, Any

from fastapi import APIRouter, Body, Query, Request
from fastapi.responses import JSONResponse, Response
from pydantic import ValidationError
from starlette.exceptions import HTTPException

from ...contract.errors import BadInput, ErrorResponse, field_errors, invalid, shown
from ...contract.limits import RETRY_AFTER_S
from ...core.config import Settings
from ...core.store import CANCELLED, DONE, FAILED, FINISHED, STATUSES
from ...work import results
from ...work.job_models import Job, JobList, JobRequest
from ...work.jobs import JobService, QueueFull
from ...work.kinds import KINDS, SpecError
from ..deps import JobsDep, PrincipalDep, SettingsDep

router = APIRouter(tags=["jobs"])

#: ``GET /v1/jobs``: jobs per page by default and at most
DEFAULT_LIST = 20
MAX_LIST = 100

NOT_FOUND = {404: {"model": ErrorResponse, "description": "no job with this id (never was, deleted, expired, or "
                                                         "another token name's)"}}
EXAMPLES = {k.name: {"summary": k.example["summary"], "value": {"kind": k.name, "spec": k.example["spec"]}}
            for k in KINDS.values()}


def _time(t: float | None) -> str | None:
    if t is None:
        return None
    return datetime.fromtimestamp(t, UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def _job_out(job: dict[str, Any], settings: Settings) -> Job:
    base = f"/v1/jobs/{job['id']}"
    expires = job["finished_at"] + settings.job_ttl if job["finished_at"] is not None and settings.job_ttl > 0 else None
    return Job.model_validate({
        "id": job["id"], "kind": job["kind"], "status": job["status"],
        "progress": {"done": job["done"], "total": job["total"], "unit": job["unit"]},
        "created_at": _time(job["created_at"]), "started_at": _time(job["started_at"]),
        "finished_at": _time(job["finished_at"]), "expires_at": _time(expires), "error": job["error"],
        "rows": job["row_count"], "cancel_requested": bool(job["cancel_requested"]), "runs": job["runs"],
        "submitted_by": job["submitted_by"],
        "links": {"self": base, "result": f"{base}/result", "cancel": f"{base}/cancel"},
    })


def _no_job(job_id: str) -> HTTPException:
    return HTTPException(404, f"job_id: no job {shown(job_id)} (never was, deleted or expired)")


async def _job(jobs: JobService, job_id: str, name: str | None) -> dict[str, Any]:
    """The job, if the caller's token name may see it (another name's job is "no job": 404)."""
    job = await jobs.get(job_id, name)
    if job is None:
        raise _no_job(job_id)
    return job


@router.post("/jobs", operation_id="submit_job", status_code=202, response_model=Job, summary="Submit a job",
             responses={202: {"description": "queued; poll its links.self", "headers": {
                 "Location": {"description": "the job's URL", "schema": {"type": "string"}}}}})
async def post_job(body: Annotated[JobRequest, Body(openapi_examples=EXAMPLES)], settings: SettingsDep,
                   jobs: JobsDep, name: PrincipalDep) -> Response:
    """Queue a plan, a sweep or a catalog; it runs on the job workers (or the Dask cluster)
    and its results are stored until deleted or ``GRASP_PLANNER_JOB_TTL`` after it ends.
    Limits: ``GRASP_PLANNER_MAX_SWEEP_POINTS``, ``GRASP_PLANNER_MAX_CATALOG_K`` (422) and
    ``GRASP_PLANNER_MAX_QUEUED_JOBS`` (503 + Retry-After)."""
    try:
        job = await jobs.submit(body.kind, body.spec, name)
    except ValidationError as exc:
        return invalid(field_errors(exc.errors(), prefix=("spec",)))
    except SpecError as exc:
        raise BadInput(str(exc)) from None
    except QueueFull as exc:
        raise HTTPException(503, f"{exc}: retry later", headers={"Retry-After": str(RETRY_AFTER_S)}) from None
    out = _job_out(job, settings)
    return JSONResponse(out.model_dump(mode="json", by_alias=True), status_code=202,
                        headers={"Location": out.links.self_})


@router.get("/jobs", operation_id="list_jobs", response_model=JobList, summary="List the jobs, newest first")
async def get_jobs_list(settings: SettingsDep, jobs: JobsDep, name: PrincipalDep,
                        offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
                        limit: Annotated[int, Query(ge=1, le=MAX_LIST)] = DEFAULT_LIST,
                        status: Annotated[str | None, Query(description=f"one of {', '.join(STATUSES)}")] = None,
                        ) -> JobList:
    if status is not None and status not in STATUSES:
        raise BadInput(f"status: must be one of {', '.join(STATUSES)} (got {shown(status)})")
    rows, total = await jobs.list(offset, limit, status, name)
    return JobList(jobs=[_job_out(r, settings) for r in rows], total=total, offset=offset, limit=limit)


@router.get("/jobs/{job_id}", operation_id="get_job", response_model=Job, summary="A job's status and progress",
            responses=NOT_FOUND)
async def get_job(job_id: str, settings: SettingsDep, jobs: JobsDep, name: PrincipalDep) -> Job:
    return _job_out(await _job(jobs, job_id, name), settings)


@router.get("/jobs/{job_id}/result", operation_id="get_job_result", summary="A finished job's result",
            response_class=Response, responses={
                200: {"description": "plan: the result (application/json). Sweep / catalog / design (its "
                                     "`table`): the table, as JSON "
                                     "lines (paged: offset, limit; X-Total-Count and a Link rel=next header), "
                                     "Parquet (all rows unless limit) or an SVG map, by the Accept header",
                      "content": {results.JSON: {"schema": {"type": "object"}},
                                  results.NDJSON: {"schema": {"type": "string"}},
                                  results.PARQUET: {"schema": {"type": "string", "format": "binary"}},
                                  results.SVG: {"schema": {"type": "string"}}}},
                406: {"model": ErrorResponse, "description": "the Accept header names no type offered"},
                409: {"model": ErrorResponse, "description": "the job is not done (queued, running, failed, "
                                                             "cancelled)"},
                **NOT_FOUND})
async def get_job_result(job_id: str, request: Request, jobs: JobsDep, name: PrincipalDep,
                         offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
                         limit: Annotated[int | None, Query(ge=1, le=results.MAX_PAGE)] = None,
                         table: Annotated[str | None, Query(max_length=64, description=(
                             "a design job's table: designs (the default) or evaluations"))] = None) -> Response:
    job = await _job(jobs, job_id, name)
    if job["status"] != DONE:
        why = f": {job['error']}" if job["error"] else ""
        when = "" if job["status"] in (CANCELLED, FAILED) else " (poll the job until status is done)"
        raise HTTPException(409, f"job_id: the job is {job['status']}{why}; no result{when}")
    return await results.response(jobs, job, request.headers.get("accept", ""), offset, limit, table)


@router.post("/jobs/{job_id}/cancel", operation_id="cancel_job", status_code=202, response_model=Job,
             summary="Cancel a job", responses={**NOT_FOUND, 409: {"model": ErrorResponse,
                                                                    "description": "the job has ended already"}})
async def post_cancel(job_id: str, settings: SettingsDep, jobs: JobsDep, name: PrincipalDep) -> Job:
    """A queued job is cancelled at once; a running one stops within about 2 s (its tasks
    watch a flag), its saved parts dropped. A job that has ended (done, failed, cancelled) is a
    409 naming its status."""
    job = await _job(jobs, job_id, name)
    if job["status"] in FINISHED:
        raise HTTPException(409, f"job_id: the job is {job['status']} already: nothing to cancel")
    job = await jobs.cancel(job_id)
    if job is None:
        raise _no_job(job_id)
    return _job_out(job, settings)


@router.delete("/jobs/{job_id}", operation_id="delete_job", status_code=204, response_class=Response,
               summary="Delete a job and its results", responses=NOT_FOUND)
async def delete_job(job_id: str, jobs: JobsDep, name: PrincipalDep) -> Response:
    """Cancels it first if it runs."""
    await _job(jobs, job_id, name)
    if not await jobs.delete(job_id):
        raise _no_job(job_id)
    return Response(status_code=204)
