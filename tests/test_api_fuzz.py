"""Property-based API fuzzing (schemathesis) against the app's own OpenAPI schema.

Every operation gets its documented examples and bounded, derandomized generated cases, sent to
a real uvicorn server: no answer may be a 5xx, and every answer must conform to the schema
(status code, content type, headers, body). Plans are capped at 0.3 s by the server; jobs by
small grid, K and queue limits. ``schemathesis run`` (the CLI) also sends data the schema
forbids, which must be refused (``negative_data_rejection``).
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.config import SchemathesisConfig
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from api.core.config import Settings
from api.testing import Server, serve
from api.web.app import create_app

# the positive cases: the examples and the fuzzing phases. The coverage phase's cases are built
# when the test is collected (12 s, in every pytest process); its schema-violating half is
# test_schemathesis_run_passes' job, through the CLI
SCHEMA = schemathesis.openapi.from_dict(create_app(Settings()).openapi(), config=SchemathesisConfig.from_dict(
    {"phases": {"coverage": {"enabled": False}}}))
CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance, response_headers_conformance,
          response_schema_conformance]
#: the CLI's checks: the above and that data the schema forbids is refused (4xx)
CLI_CHECKS = "not_a_server_error,status_code_conformance,content_type_conformance,response_headers_conformance," \
             "response_schema_conformance,negative_data_rejection"


@pytest.fixture(scope="module")
def server() -> Iterator[Server]:
    # jobs: small limits, so that what the fuzzer submits stays cheap (and a full queue is a 503)
    with serve({"GRASP_PLANNER_MAX_TIME_LIMIT": "0.3", "GRASP_PLANNER_WORKERS": "2",
                "GRASP_PLANNER_QUEUE": "8", "GRASP_PLANNER_JOB_WORKERS": "1", "GRASP_PLANNER_MAX_SWEEP_POINTS": "20",
                "GRASP_PLANNER_MAX_CATALOG_K": "4", "GRASP_PLANNER_MAX_QUEUED_JOBS": "4"}) as s:
        yield s


@SCHEMA.parametrize()
@settings(max_examples=15, derandomize=True, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
def test_no_server_error_and_conformance(case: schemathesis.Case, server: Server) -> None:
    case.call_and_validate(base_url=server.url, checks=CHECKS, timeout=30)


@pytest.mark.slow
def test_schemathesis_run_passes(server: Server, tmp_path: Path) -> None:
    """``schemathesis run`` against the real server, as a user would run it, fixed seed: its
    coverage phase's schema-violating cases (a boolean where a number is expected, a number where
    a boolean is), each of which must be refused, under the six checks (the positive cases are
    the test above's). It found 7 operations accepting such data. About 35 s on an idle machine
    (60 s with other tests beside it)."""
    cli = Path(sys.executable).parent / "schemathesis"
    done = subprocess.run([str(cli), "--no-color", "run", f"{server.url}/openapi.json", "--checks", CLI_CHECKS,
                           "--seed", "1", "--max-examples", "5", "--workers", "1", "--phases", "coverage",
                           "--mode", "negative", "--request-timeout", "30", "--generation-database", "none"],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stdout[-6000:] + done.stderr[-2000:]
    assert " passed" in done.stdout and "failed" not in done.stdout.split("SUMMARY")[-1], done.stdout[-6000:]
