"""``GET /metrics``: the Prometheus text format, read back with prometheus_client's own parser."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from prometheus_client.parser import text_string_to_metric_families

import problems
from api.core.config import Settings
from api.core.pool import TaskTimeout
from api.web.app import create_app

PRIMARY = problems.load("primary_2pi3_rho2")


def samples(text: str) -> dict[tuple[str, tuple[tuple[str, str], ...]], float]:
    out = {}
    for family in text_string_to_metric_families(text):
        for s in family.samples:
            out[(s.name, tuple(sorted(s.labels.items())))] = s.value
    return out


def test_metrics_count_requests_plans_jobs_pools_and_restarts(tmp_path: Path) -> None:
    with TestClient(create_app(Settings(data_dir=str(tmp_path), workers=1, job_workers=1))) as c:
        assert c.post("/v1/plan", json=PRIMARY).json()["status"] == "optimal"
        assert c.get("/v1/problems/nope").status_code == 404
        assert c.get("/no/such/path/" + "x" * 300).status_code == 404
        job = c.post("/v1/jobs", json={"kind": "plan", "spec": PRIMARY}).json()
        end = time.monotonic() + 60
        while c.get(job["links"]["self"]).json()["status"] != "done" and time.monotonic() < end:
            time.sleep(0.05)
        with pytest.raises(TaskTimeout):  # a worker past its deadline is killed and replaced
            c.portal.call(c.app.state.pool.run, time.sleep, (10,), 0.2)
        answer = c.get("/metrics")
        assert answer.status_code == 200 and answer.headers["content-type"].startswith("text/plain")
        got = samples(answer.text)
    assert got[("grasp_planner_requests_total", (("endpoint", "/v1/plan"), ("method", "POST"), ("status", "200")))] == 1
    assert got[("grasp_planner_requests_total",
                (("endpoint", "/v1/problems/{name}"), ("method", "GET"), ("status", "404")))] == 1
    unrouted = (("endpoint", "(unrouted)"), ("method", "GET"), ("status", "404"))
    assert got[("grasp_planner_requests_total", unrouted)] == 1
    assert got[("grasp_planner_request_duration_seconds_count", (("endpoint", "/v1/plan"), ("method", "POST")))] == 1
    (plans,) = [v for (name, labels), v in got.items() if name == "grasp_planner_plans_total"
                and dict(labels)["status"] == "optimal"]
    assert plans == 1
    assert got[("grasp_planner_jobs", (("state", "done"),))] == 1
    assert got[("grasp_planner_job_queue_depth", ())] == 0
    assert got[("grasp_planner_pool_workers", (("pool", "solver"),))] == 1
    assert got[("grasp_planner_pool_workers", (("pool", "analysis"),))] == 1
    assert got[("grasp_planner_pool_workers", (("pool", "jobs"),))] == 1
    assert got[("grasp_planner_worker_restarts_total", (("pool", "solver"),))] == 1


def test_metrics_need_the_token(tmp_path: Path) -> None:
    with TestClient(create_app(Settings(data_dir=str(tmp_path), workers=1, token="s3cret"))) as c:
        assert c.get("/metrics").status_code == 401
        assert c.get("/metrics", headers={"Authorization": "Bearer s3cret"}).status_code == 200
        assert "401" in c.get("/openapi.json").json()["paths"]["/metrics"]["get"]["responses"]
