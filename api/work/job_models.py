"""Request and response models of the job endpoints (``/v1/jobs``): their ``kind`` and ``unit``
fields come from the job kinds' registry (:mod:`api.work.kinds`)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from ..contract.models import _Request, _Response
from .kinds import NAMES as JOB_KINDS
from .kinds import UNITS as JOB_UNITS


class JobRequest(_Request):
    """``POST /v1/jobs``: a plan, a sweep, a catalog or a design to run in the background."""

    kind: Literal[JOB_KINDS] = Field(description="what to run")
    spec: dict[str, Any] | str = Field(description=(
        'plan: a problem; sweep: a sweep file\'s content ({"problem", "axes", "options"}); catalog: '
        '{"finger": {...}, "phalanges": K}; design: a design file\'s content, or a bundled design\'s name'))

    @model_validator(mode="after")
    def _named_only_for_design(self) -> JobRequest:
        if isinstance(self.spec, str) and self.kind != "design":
            raise ValueError(f"spec: a {self.kind} job's spec is a JSON object (a name is a design's only)")
        return self


class JobProgress(_Response):
    done: int = Field(description="points (sweep), configurations searched (catalog: its tasks count their "
                      "subtrees), evaluations (design) or solves (plan) finished")
    total: int
    unit: Literal[JOB_UNITS]


class JobLinks(_Response):
    self_: str = Field(alias="self")
    result: str
    cancel: str


class Job(_Response):
    """A job's record (``GET /v1/jobs/{id}``). Times are ISO 8601, UTC."""

    id: str = Field(description="random, 22 URL-safe characters (128 bits)")
    kind: Literal[JOB_KINDS]
    status: Literal["queued", "running", "done", "failed", "cancelled"]
    progress: JobProgress
    created_at: str
    started_at: str | None
    finished_at: str | None
    expires_at: str | None = Field(description="when a finished job is deleted (GRASP_PLANNER_JOB_TTL); null: kept")
    error: str | None
    rows: int | None = Field(description="rows of a finished sweep or catalog")
    cancel_requested: bool
    runs: int = Field(description="times it was started (more than 1: resumed after a restart)")
    submitted_by: str | None = Field(default=None, description="the token name that submitted it (null: the "
                                     "server had no tokens); only that name sees it")
    links: JobLinks


class JobList(_Response):
    jobs: list[Job]
    total: int
    offset: int
    limit: int
