"""``/v1/jobs``: long work in the background (:mod:`api.jobs`), stored (:mod:`api.store`)."""

import asyncio
import copy
import io
import json
import re
from datetime import UTC, datetime
from typing import Annotated, Any

from fastapi import APIRouter, Body, Query, Request
from fastapi.responses import JSONResponse, Response
from pydantic import ValidationError
from starlette.exceptions import HTTPException

from planner.schema import Problem
from planner.sweep import FieldPathError, SweepSpec, set_field

from ..deps import JobsDep, SettingsDep
from ..errors import BadInput, field_errors, invalid
from ..jobs import JobService, QueueFull, plan_of
from ..limits import RETRY_AFTER_S, Settings
from ..models import CatalogSpec, ErrorResponse, Job, JobList, JobRequest
from ..store import CANCELLED, DONE, STATUSES

router = APIRouter(tags=["jobs"])

#: ``GET /v1/jobs/{id}/result`` as JSON lines: rows per page by default and at most
DEFAULT_PAGE = 1000
MAX_PAGE = 100_000
#: ``GET /v1/jobs``: jobs per page by default and at most
DEFAULT_LIST = 20
MAX_LIST = 100

NDJSON = "application/x-ndjson"
PARQUET = "application/vnd.apache.parquet"
SVG = "image/svg+xml"
TABLE_TYPES = (NDJSON, PARQUET, SVG)

NOT_FOUND = {404: {"model": ErrorResponse, "description": "no job with this id (never was, deleted or expired)"}}
EXAMPLES = {
    "sweep": {"summary": "a 5 x 5 sweep of the primary circle's centre", "value": {
        "kind": "sweep", "spec": {"problem": "primary_2pi3_rho2", "axes": [
            {"field": "object.center.0", "linspace": [-0.1, 0.1, 5]},
            {"field": "object.center.1", "linspace": [0.5, 0.7, 5]}]}}},
    "catalog": {"summary": "every circle a K = 5 finger (rho 2, omega 2 pi / 3) grasps", "value": {
        "kind": "catalog", "spec": {"finger": {"name": "f", "rho": 2.0, "omega": 2.0943951023931953, "phalanges": 5},
                                    "phalanges": 5}}},
    "plan": {"summary": "a plan as a job", "value": {"kind": "plan", "spec": {
        "hand": {"fingers": [{"name": "f", "rho": 2.0, "omega": 2.0943951023931953, "phalanges": 3}]},
        "object": {"shape": "circle", "center": [-0.09622504486493764, 0.6666666666666666],
                   "radius": 0.19245008972987526}}}},
}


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
        "links": {"self": base, "result": f"{base}/result", "cancel": f"{base}/cancel"},
    })


def _validated(kind: str, spec: dict[str, Any], settings: Settings) -> dict[str, Any]:
    """The spec checked by its kind's model and the server's limits, as stored (JSON)."""
    if kind == "plan":
        return Problem.model_validate(spec).model_dump(mode="json")
    if kind == "sweep":
        sweep = SweepSpec.model_validate(spec)
        if sweep.size > settings.max_sweep_points:
            raise BadInput(f"spec.axes: the grid has {sweep.size} points, more than this server's limit of "
                           f"{settings.max_sweep_points} (GRASP_PLANNER_MAX_SWEEP_POINTS)")
        try:
            base = sweep.base()
        except ValueError as exc:
            raise BadInput(f"spec.{exc}") from None
        for i, axis in enumerate(sweep.axes):  # a path that leads nowhere would make every row an error
            try:
                set_field(copy.deepcopy(base), axis.field, axis.points()[0])
            except FieldPathError as exc:
                raise BadInput(f"spec.axes.{i}.field: {exc}") from None
        return sweep.model_dump(mode="json")
    cat = CatalogSpec.model_validate(spec)
    if cat.phalanges > settings.max_catalog_k:
        raise BadInput(f"spec.phalanges: K = {cat.phalanges} is more than this server's limit of "
                       f"{settings.max_catalog_k} (GRASP_PLANNER_MAX_CATALOG_K)")
    return cat.model_dump(mode="json")


#: what a job id looks like (:func:`secrets.token_urlsafe` of 16 bytes); anything else is no job
JOB_ID = re.compile(r"[A-Za-z0-9_-]{22}")


def _no_job(job_id: str) -> HTTPException:
    shown = job_id if len(job_id) <= 40 else job_id[:40] + "..."
    return HTTPException(404, f"job_id: no job {shown!r} (never was, deleted or expired)")


async def _job(jobs: JobService, job_id: str) -> dict[str, Any]:
    job = await asyncio.to_thread(jobs.store.get, job_id) if JOB_ID.fullmatch(job_id) else None
    if job is None:
        raise _no_job(job_id)
    return job


@router.post("/jobs", operation_id="submit_job", status_code=202, response_model=Job, summary="Submit a job",
             responses={202: {"description": "queued; poll its links.self", "headers": {
                 "Location": {"description": "the job's URL", "schema": {"type": "string"}}}}})
async def post_job(body: Annotated[JobRequest, Body(openapi_examples=EXAMPLES)], settings: SettingsDep,
                   jobs: JobsDep) -> Response:
    """Queue a plan, a sweep or a catalog; it runs on the job workers (or the Dask cluster)
    and its results are stored until deleted or ``GRASP_PLANNER_JOB_TTL`` after it ends.
    Limits: ``GRASP_PLANNER_MAX_SWEEP_POINTS``, ``GRASP_PLANNER_MAX_CATALOG_K`` (422) and
    ``GRASP_PLANNER_MAX_QUEUED_JOBS`` (503 + Retry-After)."""
    try:
        spec = _validated(body.kind, body.spec, settings)
    except ValidationError as exc:
        return invalid(field_errors(exc.errors(), prefix=("spec",)))
    try:
        work = await asyncio.to_thread(plan_of, body.kind, spec)
    except ValueError as exc:
        raise BadInput(f"spec: {exc}") from None
    try:
        job = await jobs.submit(body.kind, spec, work)
    except QueueFull as exc:
        raise HTTPException(503, f"{exc}: retry later", headers={"Retry-After": str(RETRY_AFTER_S)}) from None
    out = _job_out(job, settings)
    return JSONResponse(out.model_dump(mode="json", by_alias=True), status_code=202,
                        headers={"Location": out.links.self_})


@router.get("/jobs", operation_id="list_jobs", response_model=JobList, summary="List the jobs, newest first")
async def get_jobs_list(settings: SettingsDep, jobs: JobsDep,
                        offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
                        limit: Annotated[int, Query(ge=1, le=MAX_LIST)] = DEFAULT_LIST,
                        status: Annotated[str | None, Query(description=f"one of {', '.join(STATUSES)}")] = None,
                        ) -> JobList:
    if status is not None and status not in STATUSES:
        raise BadInput(f"status: must be one of {', '.join(STATUSES)} (got {status!r})")
    rows, total = await asyncio.to_thread(jobs.store.list, offset, limit, status)
    return JobList(jobs=[_job_out(r, settings) for r in rows], total=total, offset=offset, limit=limit)


@router.get("/jobs/{job_id}", operation_id="get_job", response_model=Job, summary="A job's status and progress",
            responses=NOT_FOUND)
async def get_job(job_id: str, settings: SettingsDep, jobs: JobsDep) -> Job:
    return _job_out(await _job(jobs, job_id), settings)


def _media(accept: str, offered: tuple[str, ...]) -> str | None:
    """The offered type the Accept header prefers (RFC 9110: each offered type takes the q of the
    most specific range that matches it, q = 0 refuses it; ties go to the order of ``offered``);
    no header: the first offered. Case-insensitive."""
    if not accept.strip():
        return offered[0]
    ranges: list[tuple[str, float]] = []
    for item in accept.lower().split(","):
        media, *params = (p.strip() for p in item.split(";"))
        q = 1.0
        for p in params:
            if p.startswith("q="):
                try:
                    q = float(p[2:])
                except ValueError:
                    q = 0.0
                if not 0.0 <= q <= 1.0:  # also NaN
                    q = 0.0
        if media:
            ranges.append((media, q))
    best: tuple[float, int, str] | None = None
    for n, o in enumerate(offered):
        specificity = {o: 3, o.split("/")[0] + "/*": 2, "*/*": 1}
        matches = [(specificity[r], q) for r, q in ranges if r in specificity]
        if not matches:
            continue
        q = max(matches)[1]  # the most specific range decides
        if q > 0 and (best is None or (q, -n) > best[:2]):
            best = (q, -n, o)
    return best[2] if best else None


@router.get("/jobs/{job_id}/result", operation_id="get_job_result", summary="A finished job's result",
            response_class=Response, responses={
                200: {"description": "plan: the result (application/json). Sweep / catalog: the table, as JSON "
                                     "lines (paged: offset, limit; X-Total-Count and a Link rel=next header), "
                                     "Parquet (all rows unless limit) or an SVG map, by the Accept header",
                      "content": {"application/json": {"schema": {"type": "object"}},
                                  NDJSON: {"schema": {"type": "string"}},
                                  PARQUET: {"schema": {"type": "string", "format": "binary"}},
                                  SVG: {"schema": {"type": "string"}}}},
                406: {"model": ErrorResponse, "description": "the Accept header names no type offered"},
                409: {"model": ErrorResponse, "description": "the job is not done (queued, running, failed, "
                                                             "cancelled)"},
                **NOT_FOUND})
async def get_job_result(job_id: str, request: Request, jobs: JobsDep,
                         offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
                         limit: Annotated[int | None, Query(ge=1, le=MAX_PAGE)] = None) -> Response:
    job = await _job(jobs, job_id)
    if job["status"] != DONE:
        why = f": {job['error']}" if job["error"] else ""
        when = "" if job["status"] in (CANCELLED, "failed") else " (poll the job until status is done)"
        raise HTTPException(409, f"job_id: the job is {job['status']}{why}; no result{when}")
    accept = request.headers.get("accept", "")
    if job["kind"] == "plan":
        if _media(accept, ("application/json",)) is None:
            raise HTTPException(406, f"Accept: a plan job's result is application/json (got {accept!r})")
        return JSONResponse(await asyncio.to_thread(jobs.store.result, job_id))
    media = _media(accept, TABLE_TYPES)
    if media is None:
        raise HTTPException(406, f"Accept: a {job['kind']} job's result is one of {', '.join(TABLE_TYPES)} "
                                 f"(got {accept!r})")
    total = int(job["row_count"] or 0)
    if media == NDJSON:
        size = limit or DEFAULT_PAGE
        texts = await asyncio.to_thread(jobs.store.page, job_id, offset, size)
        headers = {"X-Total-Count": str(total)}
        if offset + len(texts) < total:
            headers["Link"] = f'</v1/jobs/{job_id}/result?offset={offset + len(texts)}&limit={size}>; rel="next"'
        return Response("".join(t + "\n" for t in texts), media_type=NDJSON, headers=headers)
    texts = await asyncio.to_thread(jobs.store.page, job_id, offset, limit or max(total, 1))
    rows = [json.loads(t) for t in texts]
    headers = {"X-Total-Count": str(total)}
    if media == PARQUET:
        return Response(await asyncio.to_thread(_parquet, rows), media_type=PARQUET, headers=headers)
    from planner.render_batch import table_svg

    svg = await asyncio.to_thread(table_svg, rows, f"{job['kind']} {job_id}") if rows else _empty_svg(job["kind"])
    return Response(svg, media_type=SVG, headers=headers)


def _parquet(rows: list[dict[str, Any]]) -> bytes:
    """The rows as Parquet; a column whose values have mixed types (a sweep axis of ``[2, "x"]``)
    is written as JSON text."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pa.Table.from_pylist(rows) if rows else pa.table({})
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        mixed = {k for k in rows[0] if len({type(r.get(k)) for r in rows if r.get(k) is not None}) > 1}
        table = pa.Table.from_pylist([{k: (json.dumps(v) if k in mixed and v is not None else v) for k, v in r.items()}
                                      for r in rows])
    buf = io.BytesIO()
    pq.write_table(table, buf)
    return buf.getvalue()


def _empty_svg(kind: str) -> str:
    return ('<svg xmlns="http://www.w3.org/2000/svg" width="320" height="60" viewBox="0 0 320 60">'
            f'<text x="10" y="34" font-family="sans-serif" font-size="14">no rows: an empty {kind} table</text></svg>')


@router.post("/jobs/{job_id}/cancel", operation_id="cancel_job", status_code=202, response_model=Job,
             summary="Cancel a job", responses={**NOT_FOUND, 409: {"model": ErrorResponse,
                                                                    "description": "the job has ended already"}})
async def post_cancel(job_id: str, settings: SettingsDep, jobs: JobsDep) -> Job:
    """A queued job is cancelled at once; a running one stops within about 2 s (its tasks
    watch a flag), its saved parts dropped. Cancelling a cancelled job is a no-op."""
    job = await _job(jobs, job_id)
    if job["status"] in (DONE, "failed"):
        raise HTTPException(409, f"job_id: the job is {job['status']} already: nothing to cancel")
    job = await jobs.cancel(job_id)
    if job is None:
        raise _no_job(job_id)
    return _job_out(job, settings)


@router.delete("/jobs/{job_id}", operation_id="delete_job", status_code=204, response_class=Response,
               summary="Delete a job and its results", responses=NOT_FOUND)
async def delete_job(job_id: str, jobs: JobsDep) -> Response:
    """Cancels it first if it runs."""
    if not JOB_ID.fullmatch(job_id) or not await jobs.delete(job_id):
        raise _no_job(job_id)
    return Response(status_code=204)
