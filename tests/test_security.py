"""What the service promises a careful attacker and a careless user (docs/security.md): bounded
work per request, jobs with owners, no unbounded input, safe answers. Real server processes on
127.0.0.1 where the behaviour is the server's (slow clients, pools); the app in process where it
is the app's."""

from __future__ import annotations

import http.client
import json
import os
import socket
import sqlite3
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient

import problems
from api.client import PlannerClient, PlannerError
from api.core.config import Settings
from api.core.store import NameFull, Store, sqlite_url
from api.testing import Server, serve
from api.web.app import create_app
from planner.instances import finger_dict, heavy_check

JSON = {"Content-Type": "application/json"}
PRIMARY = problems.load("primary_2pi3_rho2")


# -- bounded work per request ------------------------------------------------------------------


@pytest.fixture(scope="module")
def server() -> Iterator[Server]:
    # a long analysis limit: the heavy requests must finish however slow the machine is (the
    # limit itself is test_the_analysis_budget_and_time_limit_name_their_settings's)
    with serve({"GRASP_PLANNER_WORKERS": "1", "GRASP_PLANNER_ANALYSIS_WORKERS": "1",
                "GRASP_PLANNER_ANALYSIS_TIME_LIMIT": "300", "GRASP_PLANNER_REQUEST_TIMEOUT": "1"}) as s:
        yield s


@pytest.mark.slow
def test_plan_is_answered_while_heavy_verify_and_render_requests_run(server: Server) -> None:
    body = heavy_check()
    answers: dict[str, httpx.Response] = {}

    def post(path: str) -> None:
        answers[path] = httpx.post(server.url + path, json=body, timeout=120)

    heavy = [threading.Thread(target=post, args=(p,)) for p in ("/v1/verify", "/v1/render")]
    for t in heavy:
        t.start()
    end = time.monotonic() + 60
    while (load := httpx.get(server.url + "/health").json()["analysis"])["busy"] + load["waiting"] < 2:
        assert time.monotonic() < end, load
        time.sleep(0.02)
    planned = httpx.post(server.url + "/v1/plan", json=PRIMARY, timeout=60)
    still = httpx.get(server.url + "/health").json()["analysis"]
    assert planned.status_code == 200 and planned.json()["status"] == "optimal"
    assert still["busy"] == 1, "the plan waited for the heavy requests"
    for t in heavy:
        t.join(120)
    assert answers["/v1/verify"].status_code == 200 and len(answers["/v1/verify"].json()["reports"]) == 50
    assert answers["/v1/render"].status_code == 200
    assert answers["/v1/render"].headers["content-type"].startswith("image/svg+xml")


def test_slow_and_silent_clients_are_cut_off_at_the_request_timeout(server: Server) -> None:
    port = int(server.url.rsplit(":", 1)[1])
    silent, half_headers, half_body = [], [], []
    for i in range(60):
        s = socket.create_connection(("127.0.0.1", port), timeout=10)
        if i % 3 == 1:
            s.sendall(b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n")
            half_headers.append(s)
        elif i % 3 == 2:
            s.sendall(b"POST /v1/plan HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                      b"Content-Length: 500\r\n\r\n{\"hand\": ")
            half_body.append(s)
        else:
            silent.append(s)
    assert httpx.get(server.url + "/health", timeout=5).status_code == 200  # served meanwhile
    for s in silent + half_headers + half_body:
        assert s.recv(1024) == b"", "the server answered or kept the connection instead of closing it"
        s.close()
    kept = http.client.HTTPConnection("127.0.0.1", port, timeout=10)  # kept alive: idle is not late
    for _ in range(2):
        kept.request("GET", "/version")
        assert kept.getresponse().read().startswith(b'{"name":"grasp-planner"')
        sock = kept.sock
        time.sleep(1.5)  # longer than the request timeout, shorter than the keep-alive
    assert kept.sock is sock
    kept.close()
    logged = [json.loads(line) for line in server.log_lines() if '"request_timeout"' in line]
    assert len(logged) >= 60 and all(r["client"].startswith("127.0.0.1:") for r in logged)


def test_echoes_and_log_lines_are_cut_and_carry_the_client(server: Server) -> None:
    name = "n" * 10_000  # a request line that uvicorn still reads (its limit is 16 KB)
    missing = httpx.get(f"{server.url}/v1/problems/{name}", timeout=10)
    assert missing.status_code == 404 and len(missing.content) < 1000
    assert missing.json()["errors"][0]["field"] == "name"
    assert httpx.get(f"{server.url}/{name}", timeout=10).status_code == 404
    spec = {"problem": "n" * 70_000, "axes": [{"field": "object.radius", "values": [0.1]}]}
    unknown = httpx.post(f"{server.url}/v1/jobs", json={"kind": "sweep", "spec": spec}, timeout=10)
    assert unknown.status_code == 422 and len(unknown.content) < 2000
    assert unknown.json()["errors"][0]["field"] == "spec.problem"
    outside = {"problem": "../pyproject", "axes": [{"field": "object.radius", "values": [0.1]}]}
    traversal = httpx.post(f"{server.url}/v1/jobs", json={"kind": "sweep", "spec": outside}, timeout=10)
    assert traversal.status_code == 422 and "no bundled problem named '../pyproject'" in traversal.json()["detail"]
    time.sleep(0.2)
    lines = [json.loads(line) for line in server.log_lines() if '"event": "request"' in line]
    assert all(r["client"].startswith("127.0.0.1:") for r in lines)
    assert max(len(json.dumps(r)) for r in lines) < 1000


def test_the_analysis_budget_and_time_limit_name_their_settings() -> None:
    body = heavy_check(grasps=5)
    with TestClient(create_app(Settings(workers=1, max_analysis_work=100_000))) as c:
        refused = c.post("/v1/verify", json=body)
        assert refused.status_code == 422
        assert refused.json()["errors"][0]["field"] == "grasps"
        assert "GRASP_PLANNER_MAX_ANALYSIS_WORK" in refused.json()["detail"]
        assert c.post("/v1/render", json=body).status_code == 422
        one = {"problem": body["problem"], "grasps": body["grasps"][:0]}
        assert c.post("/v1/render", json=one).status_code == 422  # the hand alone: 159,800 segment pairs
    with TestClient(create_app(Settings(workers=1, analysis_time_limit=0.5))) as c:
        t0 = time.monotonic()
        stopped = c.post("/v1/verify", json=heavy_check())
        assert stopped.status_code == 503 and "GRASP_PLANNER_ANALYSIS_TIME_LIMIT" in stopped.json()["detail"]
        assert time.monotonic() - t0 < 30
        end = time.monotonic() + 60  # its worker was killed: a new one serves the next request
        while c.get("/health").json()["analysis"]["idle"] < 1 and time.monotonic() < end:
            time.sleep(0.05)
        assert c.post("/v1/kinematics", json={"finger": finger_dict(3), "u": [1] * 3, "v": [0] * 3}).status_code == 200


# -- owners ------------------------------------------------------------------------------------

TOKENS = {"alice": "alice-token", "bob": "bob-token", "zoë": "clé-ünï"}


def auth(name: str) -> dict[str, Any]:
    return {"Authorization": f"Bearer {TOKENS[name]}".encode()}


def test_jobs_belong_to_the_token_name_that_submitted_them(tmp_path: Path) -> None:
    settings = Settings(data_dir=str(tmp_path), workers=1, job_workers=1, tokens=json.dumps(TOKENS))
    sweep = {"problem": "primary_2pi3_rho2", "axes": [{"field": "object.radius", "values": [0.1, 0.2]}]}
    with TestClient(create_app(settings)) as c:
        job = c.post("/v1/jobs", json={"kind": "sweep", "spec": sweep}, headers=auth("alice")).json()
        assert job["submitted_by"] == "alice"
        mine = c.post("/v1/jobs", json={"kind": "sweep", "spec": sweep}, headers=auth("zoë"))
        assert mine.status_code == 202 and mine.json()["submitted_by"] == "zoë"  # a UTF-8 token
        for method, path in (("GET", ""), ("GET", "/result"), ("POST", "/cancel"), ("DELETE", "")):
            other = c.request(method, f"/v1/jobs/{job['id']}{path}", headers={**auth("bob"), **JSON})
            assert other.status_code == 404 and other.json()["errors"][0]["field"] == "job_id", (method, path)
        assert c.get("/v1/jobs", headers=auth("bob")).json()["total"] == 0
        listed = c.get("/v1/jobs", headers=auth("alice")).json()
        assert [j["id"] for j in listed["jobs"]] == [job["id"]] and listed["total"] == 1
        assert c.get(f"/v1/jobs/{job['id']}", headers=auth("alice")).status_code == 200
        assert c.get("/v1/jobs", headers={"Authorization": "Bearer nobody"}).status_code == 401
        assert c.get("/v1/jobs", headers={"Authorization": "Bearer " + TOKENS["alice"] + "x"}).status_code == 401
        assert c.delete(f"/v1/jobs/{job['id']}", headers=auth("alice")).status_code == 204


def test_the_client_sends_a_non_ascii_token(tmp_path: Path) -> None:
    env = {"GRASP_PLANNER_TOKENS": json.dumps(TOKENS), "GRASP_PLANNER_DATA_DIR": str(tmp_path),
           "GRASP_PLANNER_WORKERS": "1"}
    with serve(env) as s, PlannerClient(s.url, token=TOKENS["zoë"]) as client:
        job = client.submit("plan", PRIMARY)
        assert job.submitted_by == "zoë" and [j.id for j in client.jobs().jobs] == [job.id]
        client.wait(job.id, timeout=60)
        with PlannerClient(s.url, token=TOKENS["bob"]) as other, pytest.raises(PlannerError) as err:
            other.job(job.id)
        assert err.value.status_code == 404


def test_bad_token_settings_stop_the_server_in_one_line_without_the_tokens(monkeypatch: pytest.MonkeyPatch) -> None:
    secret = "s3cret-alice"
    for env in ({"GRASP_PLANNER_TOKENS": json.dumps({"alice": secret, "bob": secret})},
                {"GRASP_PLANNER_TOKENS": "{" + secret}, {"GRASP_PLANNER_TOKEN": f" {secret} "},
                {"GRASP_PLANNER_TOKEN": "   "},
                {"GRASP_PLANNER_TOKEN": secret, "GRASP_PLANNER_TOKENS": json.dumps({"default": secret + "2"})}):
        done = subprocess.run([sys.executable, "-m", "api.web.server", "--port", "1"], env={**os.environ, **env},
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 2, done.stderr
        (line,) = done.stderr.strip().splitlines()
        assert line.startswith("grasp-planner serve: GRASP_PLANNER_TOKEN") and secret not in line, line


def test_serve_on_a_busy_port_fails_before_the_app_starts(tmp_path: Path) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        done = subprocess.run([sys.executable, "-m", "api.web.server", "--port", str(port)], capture_output=True,
                              text=True, timeout=60, env={**os.environ, "GRASP_PLANNER_DATA_DIR": str(tmp_path)})
    assert done.returncode != 0 and "Address already in use" in done.stderr
    assert '"ready"' not in done.stderr + done.stdout  # no pools were started, no "ready" was logged


def test_named_tokens_are_checked_at_start_up() -> None:
    for bad in ("not json", "[]", "{}", '{"a": ""}', '{"a": "t", "b": "t"}', '{"": "t"}', '{"a": " t"}'):
        with pytest.raises(ValueError, match="tokens"):
            Settings(tokens=bad)
    with pytest.raises(ValueError, match="default"):
        Settings(token="t", tokens='{"default": "u"}')
    both = Settings(token="t", tokens='{"alice": "u"}')
    assert both.principals == {"alice": "u", "default": "t"}
    assert Settings().principals is None


def test_without_tokens_a_post_must_be_json_even_when_empty(tmp_path: Path) -> None:
    with TestClient(create_app(Settings(data_dir=str(tmp_path), workers=1, job_workers=1))) as c:
        job = c.post("/v1/jobs", json={"kind": "plan", "spec": PRIMARY}).json()
        assert job["submitted_by"] is None
        for headers in ({}, {"Content-Type": "application/x-www-form-urlencoded"}, {"Content-Type": "text/plain"}):
            forged = c.post(job["links"]["cancel"], headers=headers)  # what a cross-site form can send
            assert forged.status_code == 415 and forged.json()["errors"][0]["field"] == "Content-Type", headers
        assert c.post(job["links"]["cancel"], headers=JSON).status_code in (202, 409)


def test_unbounded_forces_names_xml_cannot_hold_and_far_catalogs_are_422(tmp_path: Path) -> None:
    body = heavy_check(1)
    body["grasps"][0]["fingers"][0]["alpha"][0] = 1e155
    with TestClient(create_app(Settings(data_dir=str(tmp_path), workers=1, job_workers=1))) as c:
        huge = c.post("/v1/verify", json=body)
        assert huge.status_code == 422 and huge.json()["errors"][0]["field"] == "grasps.0.fingers.0.alpha.0"
        assert c.post("/v1/render", json=body).status_code == 422
        for name in ("\ufffe", "a\uffffb"):
            odd = c.post("/v1/render", json={"problem": {**PRIMARY, "name": name}, "grasps": []})
            assert odd.status_code == 422 and odd.json()["errors"][0]["field"] == "problem.name", name
        far = {"finger": {**finger_dict(3), "base": [1e9, 0, 0]}, "phalanges": 3}
        refused = c.post("/v1/jobs", json={"kind": "catalog", "spec": far})
        assert refused.status_code == 422 and refused.json()["errors"][0]["field"] == "spec.finger.base"


def test_only_the_configured_hosts_are_served() -> None:
    app = create_app(Settings(workers=1, allowed_hosts="planner.example, *.lab.example"))
    with TestClient(app, base_url="http://rebound.attacker.example") as c:
        refused = c.get("/v1/problems")
        assert refused.status_code == 400 and refused.json()["errors"] == [
            {"field": "Host", "message": "this server does not serve that host name (GRASP_PLANNER_ALLOWED_HOSTS)"}]
        assert c.get("/").status_code == 400
        assert c.get("/health").status_code == 200 and c.head("/health").status_code == 200  # probes ask by address
    for base in ("http://planner.example:8000", "http://a.lab.example"):
        with TestClient(app, base_url=base) as c:
            assert c.get("/v1/problems").status_code == 200, base


# -- budgets for jobs --------------------------------------------------------------------------


def test_job_budgets_name_their_settings(tmp_path: Path) -> None:
    with TestClient(create_app(Settings(data_dir=str(tmp_path), workers=1, job_workers=1))) as c:
        starving = {"problem": "cylinder_five_fingers", "options": {"time_limit": 300, "objective": "max_quality"},
                    "axes": [{"field": "object.radius", "linspace": [0.5, 0.6, 100_000]}]}
        refused = c.post("/v1/jobs", json={"kind": "sweep", "spec": starving})
        assert refused.status_code == 422 and refused.json()["errors"][0]["field"] == "spec.options.time_limit"
        assert "GRASP_PLANNER_MAX_JOB_SECONDS" in refused.json()["detail"]
        script = {"problem": "primary_2pi3_rho2", "axes": [{"field": "<script>", "values": [1, 2]}]}
        bad_axis = c.post("/v1/jobs", json={"kind": "sweep", "spec": script})
        assert bad_axis.status_code == 422 and bad_axis.json()["errors"][0]["field"] == "spec.axes.0.field"
        for axis in ({"field": "options.time_limit", "values": [300] * 999 + [0.1]},
                     {"field": "options.time_limit", "linspace": [300, 0.1, 1000]},
                     {"field": "options", "values": [{"time_limit": 300}] * 999 + [{"time_limit": 0.1}]}):
            varied = {"problem": "primary_2pi3_rho2", "axes": [axis]}  # the longest limit counts for every point
            assert c.post("/v1/jobs", json={"kind": "sweep", "spec": varied}).status_code == 422, axis
        unknown = {"problem": "primary_2pi3_rho2", "axes": [{"field": "object.radiuss", "values": [0.1, -1]}]}
        refused = c.post("/v1/jobs", json={"kind": "sweep", "spec": unknown}).json()
        assert refused["errors"][0]["field"] == "spec.axes.0.field" and "did you mean 'radius'" in refused["detail"]
    with TestClient(create_app(Settings(data_dir=str(tmp_path), workers=1, job_workers=1, max_job_seconds=20))) as c:
        plan = c.post("/v1/jobs", json={"kind": "plan", "spec": {**PRIMARY, "options": {"time_limit": 30}}})
        assert plan.status_code == 422 and "GRASP_PLANNER_MAX_JOB_SECONDS" in plan.json()["detail"]


def test_at_most_n_jobs_of_one_name_run_at_once(tmp_path: Path) -> None:
    store = Store(sqlite_url(str(tmp_path)))
    store.init()
    for i, name in enumerate(("alice", "alice", "alice", "bob", None)):
        store.create(f"job{i}", "plan", {}, 1, "solve", 100, name)
        time.sleep(0.002)  # created_at orders the queue
    claimed = [store.claim("p1", per_name=2) for _ in range(5)]
    taken = [j["id"] if j else None for j in claimed]
    assert taken == ["job0", "job1", "job3", "job4", None]  # alice's third waits; bob and the unnamed run
    store.end("job0", "p1", "failed", "test")
    assert store.claim("p2", per_name=2)["id"] == "job2"
    store.close()


def test_one_name_cannot_fill_the_queue(tmp_path: Path) -> None:
    store = Store(sqlite_url(str(tmp_path)))
    store.init()
    assert store.create("a1", "plan", {}, 1, "solve", 10, "alice", max_queued_per_name=1) is not None
    with pytest.raises(NameFull):
        store.create("a2", "plan", {}, 1, "solve", 10, "alice", max_queued_per_name=1)
    assert store.create("b1", "plan", {}, 1, "solve", 10, "bob", max_queued_per_name=1) is not None
    assert store.create("x", "plan", {}, 1, "solve", 2, "carol", max_queued_per_name=1) is None  # the whole queue
    store.close()


def test_an_old_store_gains_the_owner_column(tmp_path: Path) -> None:
    store = Store(sqlite_url(str(tmp_path)))
    store.init()
    store.create("old", "plan", {}, 1, "solve", 100)
    store.close()
    with sqlite3.connect(tmp_path / "jobs.sqlite3") as conn:  # the table as the previous release made it
        conn.execute("DROP INDEX ix_jobs_submitted_by")
        conn.execute("ALTER TABLE jobs DROP COLUMN submitted_by")
    store = Store(sqlite_url(str(tmp_path)))
    store.init()
    assert store.get("old")["submitted_by"] is None
    assert store.list(0, 10, name="default")[1] == 1 and store.list(0, 10, name="alice")[1] == 0
    store.close()
