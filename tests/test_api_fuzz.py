"""Property-based API fuzzing (schemathesis) against the app's own OpenAPI schema.

Every operation gets its documented examples and bounded, derandomized generated cases, sent to
a real uvicorn server: no answer may be a 5xx, and every answer must conform to the schema
(status code, content type, headers, body). Plans are capped at 0.3 s by the server; jobs by
small grid, K and queue limits.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from api.core.config import Settings
from api.testing import Server, serve
from api.web.app import create_app

SCHEMA = schemathesis.openapi.from_dict(create_app(Settings()).openapi())
CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance, response_headers_conformance,
          response_schema_conformance]


@pytest.fixture(scope="module")
def server() -> Iterator[Server]:
    # jobs: small limits, so that what the fuzzer submits stays cheap (and a full queue is a 503)
    with serve({"GRASP_PLANNER_MAX_TIME_LIMIT": "0.3", "GRASP_PLANNER_WORKERS": "2",
                "GRASP_PLANNER_QUEUE": "8", "GRASP_PLANNER_JOB_WORKERS": "1", "GRASP_PLANNER_MAX_SWEEP_POINTS": "20",
                "GRASP_PLANNER_MAX_CATALOG_K": "4", "GRASP_PLANNER_MAX_QUEUED_JOBS": "4"}) as s:
        yield s


@SCHEMA.parametrize()
@settings(max_examples=30, derandomize=True, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
def test_no_server_error_and_conformance(case: schemathesis.Case, server: Server) -> None:
    case.call_and_validate(base_url=server.url, checks=CHECKS, timeout=30)
