"""The plans' lanes and the connection limits (docs/lanes.md; issue 30, items 2 and 4), against
real server processes: heavy plans cannot starve a light one, a light plan that outgrows its cap
is moved rather than stopped, the heavy lane's queue is bounded (503 + Retry-After), and idle
connections neither count against the request limit nor stay open."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

import problems
from api.contract.limits import plan_cost
from api.testing import Server, serve
from planner.instances import heavy_plan
from planner.model.schema import Problem

PRIMARY = problems.load("primary_2pi3_rho2")
#: the ring's max_quality plan with the near miss off costs 1,600: light on this server; with it on,
#: 3,200: heavy
LIGHT_MAX_COST = 1600
#: GRASP_PLANNER_MAX_CONNECTIONS: requests being answered at once
MAX_REQUESTS = 64


def _wait(server: Server, ready: Any, within: float = 60.0) -> dict[str, Any]:
    """Poll ``/health`` until ``ready(health)``."""
    end = time.monotonic() + within
    while not ready(health := httpx.get(server.url + "/health", timeout=10).json()):
        assert time.monotonic() < end, health
        time.sleep(0.05)
    return health


def _error_shape(r: httpx.Response) -> None:
    body = r.json()
    assert r.headers["content-type"] == "application/json" and set(body) == {"detail", "errors"}
    assert int(r.headers["retry-after"]) >= 1


@pytest.fixture(scope="module")
def server() -> Iterator[Server]:
    # one server for the module (a start takes seconds): the connection tests run before the heavy
    # plans' test, whose plans are still running when the module ends
    with serve({"GRASP_PLANNER_WORKERS": "2", "GRASP_PLANNER_HEAVY_QUEUE": "0", "GRASP_PLANNER_LIGHT_WORKERS": "1",
                "GRASP_PLANNER_LIGHT_MAX_COST": str(LIGHT_MAX_COST), "GRASP_PLANNER_LIGHT_TIME_CAP": "1",
                "GRASP_PLANNER_MAX_CONNECTIONS": str(MAX_REQUESTS), "GRASP_PLANNER_HEADER_TIMEOUT": "1",
                "GRASP_PLANNER_REQUEST_TIMEOUT": "60"}) as s:
        yield s


def test_the_cost_rule_puts_the_heavy_probe_above_the_light_limit() -> None:
    assert plan_cost(Problem.model_validate(heavy_plan(near_miss=False))) == LIGHT_MAX_COST
    assert plan_cost(Problem.model_validate(heavy_plan())) == 2 * LIGHT_MAX_COST
    assert plan_cost(Problem.model_validate(PRIMARY)) == 8
    free = {**PRIMARY, "object": {**PRIMARY["object"], "free": {"center": 0.01}}}
    assert plan_cost(Problem.model_validate(free)) == 4 * 4  # a free pose: x 4, and no near miss


def test_a_light_plan_that_outgrows_its_cap_is_moved_to_the_heavy_lane(server: Server) -> None:
    _wait(server, lambda h: h["busy"] == 0 and h["light"]["idle"] == 1)
    body = heavy_plan(time_limit=4.0, near_miss=False)  # light by its cost, but runs to its limit
    r = httpx.post(server.url + "/v1/plan", json=body, timeout=60)
    assert r.status_code == 200, r.text
    result = r.json()
    # stopped in the light lane, it would be the kill's answer: "still running after 1 s", no stats
    assert "still running" not in (result["message"] or "") and result["stats"], result
    moved = [json.loads(line) for line in server.log_lines() if '"lane_moved"' in line]
    assert len(moved) == 1 and moved[0]["cost"] == LIGHT_MAX_COST and moved[0]["cap"] == 1.0
    metrics = httpx.get(server.url + "/metrics", timeout=10).text
    assert 'grasp_planner_worker_restarts_total{pool="light"} 1.0' in metrics  # the light run was abandoned
    assert 'grasp_planner_worker_restarts_total{pool="solver"} 0.0' in metrics  # the heavy one finished


# -- connections ---------------------------------------------------------------------------------


def _port(server: Server) -> int:
    return int(server.url.rsplit(":", 1)[1])


def test_idle_connections_do_not_count_and_are_closed_at_the_header_timeout(server: Server) -> None:
    idle = [socket.create_connection(("127.0.0.1", _port(server)), timeout=20) for _ in range(300)]
    try:
        r = httpx.get(server.url + "/health", timeout=20)
        assert r.status_code == 200 and r.json()["status"] == "ok"
        for s in idle:  # well before the request timeout (60 s)
            assert s.recv(16) == b"", "the server answered or kept the idle connection"
    finally:
        for s in idle:
            s.close()
    logged = [json.loads(line) for line in server.log_lines() if '"header_timeout"' in line]
    assert len(logged) >= 300 and all(r["timeout"] == 1.0 for r in logged)


def test_requests_beyond_the_limit_get_a_json_503_with_retry_after(server: Server) -> None:
    held = []
    for _ in range(MAX_REQUESTS):  # each a request being answered: its head is whole, its body still coming
        s = socket.create_connection(("127.0.0.1", _port(server)), timeout=20)
        s.sendall(b"POST /v1/plan HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                  b"Content-Length: 500\r\n\r\n{\"hand\": ")
        held.append(s)
    try:
        end = time.monotonic() + 30
        while (r := httpx.get(server.url + "/health", timeout=20)).status_code == 200:
            assert time.monotonic() < end, "the held requests were never counted"
            time.sleep(0.05)
        assert r.status_code == 503
        _error_shape(r)
        assert "GRASP_PLANNER_MAX_CONNECTIONS" in r.json()["detail"]
        assert r.headers["x-content-type-options"] == "nosniff"
    finally:
        for s in held:
            s.close()
    end = time.monotonic() + 30
    while httpx.get(server.url + "/health", timeout=20).status_code != 200:
        assert time.monotonic() < end, "closed requests still counted"
        time.sleep(0.05)


def test_a_light_plan_is_answered_while_two_heavy_plans_run_and_a_third_gets_503(server: Server) -> None:
    _wait(server, lambda h: h["busy"] == 0 and h["light"]["idle"] == 1)
    # 8 s: they must still run while the light plan is answered and the third is refused (a few
    # seconds on a busy machine); the module's server waits for them at its end
    heavy = heavy_plan(time_limit=8.0)
    answers: list[int] = []

    def post() -> None:
        try:
            answers.append(httpx.post(server.url + "/v1/plan", json=heavy, timeout=90).status_code)
        except httpx.HTTPError:  # the server stopped at the end of the module
            pass

    threads = [threading.Thread(target=post, daemon=True) for _ in range(2)]
    for t in threads:
        t.start()
    _wait(server, lambda h: h["busy"] == 2)  # both heavy plans compute in the heavy lane
    planned = httpx.post(server.url + "/v1/plan", json=PRIMARY, timeout=60)
    assert planned.status_code == 200 and planned.json()["status"] == "optimal"
    still = httpx.get(server.url + "/health", timeout=10).json()
    assert still["busy"] == 2 and not answers, "the light plan waited for the heavy ones"
    third = httpx.post(server.url + "/v1/plan", json=heavy, timeout=60)
    assert third.status_code == 503, third.text
    _error_shape(third)
    assert "retry later" in third.json()["detail"]
