"""A typed Python client for the grasp-planner service.

    from api.client import PlannerClient

    with PlannerClient("http://localhost:8000", token=None) as client:
        problem = client.problem("primary_2pi3_rho2")
        result = client.plan(problem, time_limit=10)
        print(result.status, result.grasps[0].certificate.valid)

Every method returns the response model of :mod:`api.contract.models` and raises :class:`PlannerError`
(HTTP status and the server's message) on a 4xx/5xx answer. Inputs may be the planner's models
(:class:`planner.model.schema.Problem`, :class:`~planner.model.schema.Finger`, ...) or plain dicts.

No server needed? Call :func:`planner.plan` and :func:`planner.verify` in-process instead.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from types import TracebackType
from typing import Any, TypeVar
from urllib.parse import quote

import httpx
from pydantic import BaseModel

from planner.model.schema import Finger, GraspSpec, Problem

from .contract.models import (
    FamilyResponse,
    Health,
    KinematicsResponse,
    PlanResponse,
    PrimaryResponse,
    ProblemList,
    ProblemSummary,
    ReachableResponse,
    Report,
    VerifyResponse,
    VersionInfo,
)
from .work.job_models import Job, JobList

__all__ = ["PlannerClient", "PlannerError", "JobFailed", "Unreachable"]

#: the job statuses after which nothing changes
FINISHED = ("done", "failed", "cancelled")

M = TypeVar("M", bound=BaseModel)
Json = dict[str, Any]


class PlannerError(Exception):
    """A 4xx/5xx answer: ``status_code``, the server's ``message`` (``detail``), ``errors`` (the
    offending fields, for a 422) and ``retry_after`` (seconds, for a 503)."""

    def __init__(self, status_code: int, message: str, errors: Sequence[Mapping[str, str]] = (),
                 retry_after: float | None = None) -> None:
        super().__init__(f"HTTP {status_code}: {message}")
        self.status_code = status_code
        self.message = message
        self.errors = [dict(e) for e in errors]
        self.retry_after = retry_after


class Unreachable(ConnectionError):
    """The service did not answer at all (not running, wrong address, a network error): ``url``
    and the transport's ``reason``."""

    def __init__(self, url: str, reason: str) -> None:
        super().__init__(f"cannot reach the grasp-planner service at {url} (is `grasp-planner serve` running "
                         f"there?): {reason}")
        self.url = url
        self.reason = reason


class JobFailed(Exception):
    """:meth:`PlannerClient.wait` saw the job end ``failed`` or ``cancelled``; ``job`` is its record."""

    def __init__(self, job: Job) -> None:
        super().__init__(f"job {job.id} {job.status}" + (f": {job.error}" if job.error else ""))
        self.job = job


def _json(value: BaseModel | Mapping[str, Any]) -> Json:
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json", by_alias=True)
    return dict(value)


class PlannerClient:
    """Client of one service. ``timeout`` (seconds) bounds each HTTP call; keep it above the
    ``time_limit`` of your solves (the server caps those at its ``GRASP_PLANNER_MAX_TIME_LIMIT``)."""

    def __init__(self, base_url: str, token: str | None = None, timeout: float = 90.0,
                 transport: httpx.BaseTransport | None = None) -> None:
        # as UTF-8 bytes: the server compares a token as the bytes of its UTF-8 encoding
        headers = {"Authorization": f"Bearer {token}".encode()} if token else {}
        self._http = httpx.Client(base_url=base_url.rstrip("/"), headers=headers, timeout=timeout,
                                  transport=transport)

    # -- plumbing -------------------------------------------------------------------------------

    def close(self) -> None:
        self._http.close()

    def _request(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        """One HTTP call; no answer at all (refused, unresolvable, timed out) is :class:`Unreachable`."""
        try:
            return self._http.request(method, path, **kwargs)
        except httpx.TransportError as exc:
            raise Unreachable(str(self._http.base_url), f"{type(exc).__name__}: {exc}") from None

    def __enter__(self) -> PlannerClient:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def _call(self, model: type[M], method: str, path: str, body: Json | None = None) -> M:
        if body is None and method == "POST":  # the server takes only JSON POSTs, also empty ones
            response = self._request(method, path, headers={"Content-Type": "application/json"})
        else:
            response = self._request(method, path, json=body)
        if response.status_code >= 400:
            raise self._error(response)
        return model.model_validate(response.json())

    @staticmethod
    def _error(response: httpx.Response) -> PlannerError:
        try:
            data = response.json()
        except ValueError:
            data = None
        if isinstance(data, dict) and isinstance(data.get("detail"), str):
            message, errors = data["detail"], data.get("errors") or []
        else:
            message, errors = response.text or response.reason_phrase, []
        retry = response.headers.get("Retry-After")
        try:
            retry_after = float(retry) if retry is not None else None
        except ValueError:
            retry_after = None
        return PlannerError(response.status_code, message, errors, retry_after)

    # -- endpoints ------------------------------------------------------------------------------

    def health(self) -> Health:
        """``GET /health``."""
        return self._call(Health, "GET", "/health")

    def version(self) -> VersionInfo:
        """``GET /version``."""
        return self._call(VersionInfo, "GET", "/version")

    def problems(self) -> list[ProblemSummary]:
        """``GET /v1/problems``: the bundled problems."""
        return self._call(ProblemList, "GET", "/v1/problems").problems

    def problem(self, name: str) -> Problem:
        """``GET /v1/problems/{name}``: one bundled problem (PlannerError 404 if unknown)."""
        return self._call(Problem, "GET", f"/v1/problems/{quote(name, safe='')}")

    def plan(self, problem: Problem | Mapping[str, Any], *, method: str | None = None,
             solver: str | None = None, objective: str | None = None, time_limit: float | None = None,
             max_solutions: int | None = None, approach: bool | None = None,
             free: Mapping[str, Any] | None = None) -> PlanResponse:
        """``POST /v1/plan``; keyword arguments override ``problem.options`` (``approach``: a
        certified schedule from rest with every grasp); ``free`` sets ``object.free``, the region
        where the planner may place the object (docs/contract.md, free pose)."""
        body = _json(problem)
        if free is not None:
            body["object"] = {**body["object"], "free": dict(free)}
        overrides = {"method": method, "solver": solver, "objective": objective, "time_limit": time_limit,
                     "max_solutions": max_solutions, "approach": approach}
        options = {**(body.get("options") or {}), **{k: v for k, v in overrides.items() if v is not None}}
        if options:
            body["options"] = options
        return self._call(PlanResponse, "POST", "/v1/plan", body)

    def verify(self, problem: Problem | Mapping[str, Any],
               grasps: Sequence[GraspSpec | Mapping[str, Any]]) -> list[Report]:
        """``POST /v1/verify``: one report per grasp (entries of a result's ``grasps`` work as they are)."""
        body = {"problem": _json(problem), "grasps": [_json(g) for g in grasps]}
        return self._call(VerifyResponse, "POST", "/v1/verify", body).reports

    def render(self, problem: Problem | Mapping[str, Any],
               grasps: Sequence[GraspSpec | Mapping[str, Any]] = (), frame: tuple[int, int] | None = None) -> str:
        """``POST /v1/render``: the SVG document of the problem and its grasps (a result's
        ``grasps`` entries work as they are; none: the problem alone); ``frame`` ``(stage, stages)``:
        the one grasp is a state of an approach (docs/contract.md, approach)."""
        body: dict[str, Any] = {"problem": _json(problem), "grasps": [_json(g) for g in grasps]}
        if frame is not None:
            body["frame"] = {"stage": frame[0], "stages": frame[1]}
        response = self._request("POST", "/v1/render", json=body)
        if response.status_code >= 400:
            raise self._error(response)
        return response.text

    def kinematics(self, finger: Finger | Mapping[str, Any], u: Sequence[int], v: Sequence[int]) -> KinematicsResponse:
        """``POST /v1/kinematics``: junctions and self-intersecting pairs."""
        return self._call(KinematicsResponse, "POST", "/v1/kinematics",
                          {"finger": _json(finger), "u": list(u), "v": list(v)})

    def primary(self, finger: Finger | Mapping[str, Any]) -> PrimaryResponse:
        """``POST /v1/primary``: the primary grasped circle of the finger."""
        return self._call(PrimaryResponse, "POST", "/v1/primary", {"finger": _json(finger)})

    def family(self, finger: Finger | Mapping[str, Any], depth: int, base: Mapping[str, Any] | None = None,
               tolerance: float | None = None) -> FamilyResponse:
        """``POST /v1/family``: self-similar circles; ``base`` = {u, v, alpha, center, radius}
        (default: the finger's primary grasp)."""
        body: Json = {"finger": _json(finger), "depth": depth}
        if base is not None:
            body["base"] = dict(base)
        if tolerance is not None:
            body["tolerance"] = tolerance
        return self._call(FamilyResponse, "POST", "/v1/family", body)

    def reachable(self, finger: Finger | Mapping[str, Any], depth: int, max_points: int | None = None,
                  hull: bool = True) -> ReachableResponse:
        """``POST /v1/reachable``: the 4^depth endpoints (subsampled to ``max_points``) and the hull."""
        body: Json = {"finger": _json(finger), "depth": depth, "hull": hull}
        if max_points is not None:
            body["max_points"] = max_points
        return self._call(ReachableResponse, "POST", "/v1/reachable", body)

    # -- jobs -----------------------------------------------------------------------------------

    def submit(self, kind: str, spec: Problem | Mapping[str, Any]) -> Job:
        """``POST /v1/jobs``: queue a ``"plan"`` (spec: a problem), a ``"sweep"`` (a sweep file's
        content) or a ``"catalog"`` (``{"finger", "phalanges"}``); the job record (status queued)."""
        return self._call(Job, "POST", "/v1/jobs", {"kind": kind, "spec": _json(spec)})

    def job(self, job_id: str) -> Job:
        """``GET /v1/jobs/{id}``: status, progress, timestamps, error."""
        return self._call(Job, "GET", f"/v1/jobs/{quote(job_id, safe='')}")

    def jobs(self, offset: int = 0, limit: int = 20, status: str | None = None) -> JobList:
        """``GET /v1/jobs``: one page of the jobs, newest first."""
        params: dict[str, Any] = {"offset": offset, "limit": limit}
        if status is not None:
            params["status"] = status
        response = self._request("GET", "/v1/jobs", params=params)
        if response.status_code >= 400:
            raise self._error(response)
        return JobList.model_validate(response.json())

    def wait(self, job_id: str, timeout: float | None = None, poll: float = 0.25,
             progress: Callable[[Job], Any] | None = None) -> Job:
        """Poll until the job is done and return its record; ``progress(job)`` is called on every
        poll (``job.progress.done`` of ``job.progress.total``). Raises :class:`JobFailed` if it
        ended failed or cancelled, TimeoutError after ``timeout`` seconds (the job runs on)."""
        end = None if timeout is None else time.monotonic() + timeout
        while True:
            job = self.job(job_id)
            if progress is not None:
                progress(job)
            if job.status == "done":
                return job
            if job.status in FINISHED:
                raise JobFailed(job)
            if end is not None and time.monotonic() >= end:
                raise TimeoutError(f"job {job_id} still {job.status} after {timeout:g} s")
            time.sleep(poll if end is None else max(0.0, min(poll, end - time.monotonic())))

    def result(self, job_id: str, offset: int = 0, limit: int | None = None, table: str | None = None) -> Any:
        """A done job's result: a plan job's result as :class:`PlanResponse`; a sweep's, a
        catalog's or a design's rows (dicts), all of them (fetched page by page) unless ``limit``;
        ``table``: a design job's ``designs`` (the default) or ``evaluations``."""
        path = f"/v1/jobs/{quote(job_id, safe='')}/result"
        extra = {"table": table} if table else {}
        response = self._request("GET", path, params={"offset": offset, **({"limit": limit} if limit else {}), **extra},
                                  headers={"Accept": "application/json, application/x-ndjson"})
        if response.status_code >= 400:
            raise self._error(response)
        if response.headers.get("content-type", "").startswith("application/json"):
            return PlanResponse.model_validate(response.json())
        rows = [json.loads(line) for line in response.text.splitlines() if line.strip()]
        if limit is not None:
            return rows
        return rows + list(self._pages(path, offset + len(rows), int(response.headers.get("X-Total-Count", 0)), extra))

    def _pages(self, path: str, offset: int, total: int, extra: dict[str, str]) -> Iterator[dict[str, Any]]:
        while offset < total:
            response = self._request("GET", path, params={"offset": offset, **extra},
                                      headers={"Accept": "application/x-ndjson"})
            if response.status_code >= 400:
                raise self._error(response)
            page = [json.loads(line) for line in response.text.splitlines() if line.strip()]
            if not page:
                return
            yield from page
            offset += len(page)

    def result_parquet(self, job_id: str, table: str | None = None) -> bytes:
        """A done sweep's, catalog's or design's table (``table``: a design job's ``designs`` or
        ``evaluations``) as Parquet bytes (``pyarrow.parquet.read_table(io.BytesIO(b))``)."""
        response = self._request("GET", f"/v1/jobs/{quote(job_id, safe='')}/result",
                                  params={"table": table} if table else {},
                                  headers={"Accept": "application/vnd.apache.parquet"})
        if response.status_code >= 400:
            raise self._error(response)
        return response.content

    def cancel(self, job_id: str) -> Job:
        """``POST /v1/jobs/{id}/cancel``: a queued job ends at once, a running one within ~2 s."""
        return self._call(Job, "POST", f"/v1/jobs/{quote(job_id, safe='')}/cancel")

    def delete(self, job_id: str) -> None:
        """``DELETE /v1/jobs/{id}``: the job and its results (cancelled first if it runs)."""
        response = self._request("DELETE", f"/v1/jobs/{quote(job_id, safe='')}")
        if response.status_code >= 400:
            raise self._error(response)
