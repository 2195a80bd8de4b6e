"""Jobs (issue 11): every endpoint, auth on each, limits, paging, cancel, delete, retention, the
store's SQLite file (WAL), a job on a real Dask cluster, and the scenario the issue names: a sweep
submitted over HTTP to a real server process that is killed -9 mid-run, started again on the
same SQLite file, and finishes with every row exactly once."""

from __future__ import annotations

import copy
import functools
import io
import json
import os
import re
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest
from conftest import Backend, until
from fastapi.testclient import TestClient

import problems
from api.client import JobFailed, PlannerClient
from api.core.config import Settings
from api.core.pool import HEAVY_WORKER_NICE, JOB_WORKER_NICE, WORKER_NICE
from api.core.store import NameFull, Store
from api.testing import DaskCluster, serve
from api.web.app import create_app
from planner.batch.sweep import SweepSpec, run_points
from planner.check.verify import verify
from planner.solve import catalog as catalog_mod
from planner.solve.plan import plan

PRIMARY = problems.load("primary_2pi3_rho2")
C0 = PRIMARY["object"]["center"]
SMALL_SWEEP = {"problem": "primary_2pi3_rho2", "axes": [
    {"field": "object.center.0", "linspace": [C0[0] - 0.05, C0[0] + 0.05, 5]},
    {"field": "object.center.1", "linspace": [C0[1] - 0.05, C0[1] + 0.05, 4]}]}
FINGER = {"name": "f", "rho": 2.0, "omega": 2.0943951023931953, "phalanges": 5}
#: the header of a POST without a body (the server takes only JSON POSTs)
JSON = {"Content-Type": "application/json"}


def slow_sweep(points: int) -> dict[str, Any]:
    """A sweep of the five-finger cylinder (~80 ms a point): long enough to be stopped mid-run."""
    base = problems.load("cylinder_five_fingers")
    r = base["object"]["radius"]
    return {"problem": "cylinder_five_fingers", "options": {"time_limit": 5},
            "axes": [{"field": "object.radius", "linspace": [r * 0.995, r * 1.005, points]}]}


@functools.cache
def _expected_rows(spec_json: str) -> str:
    s = SweepSpec.model_validate_json(spec_json)
    return json.dumps(run_points(s.model_dump_json(), 0, s.size))


def expected_rows(spec: dict[str, Any]) -> list[dict[str, Any]]:
    """The sweep's rows computed in this process (once per spec: the kill -9 scenarios share theirs)."""
    return json.loads(_expected_rows(json.dumps(spec, sort_keys=True)))


def comparable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows without wall times (everything else in a row is deterministic)."""
    out = []
    for r in rows:
        r = {k: v for k, v in r.items() if k != "wall_time"}
        if r.get("grasp"):
            g = json.loads(r["grasp"]) if isinstance(r["grasp"], str) else dict(r["grasp"])
            g.pop("wall_time", None)
            r["grasp"] = g
        out.append(r)
    return out


def wait(c: TestClient, job_id: str, timeout: float = 120.0, headers: dict[str, str] | None = None) -> dict:
    end = time.monotonic() + timeout
    while True:
        job = c.get(f"/v1/jobs/{job_id}", headers=headers).json()
        if job["status"] in ("done", "failed", "cancelled") or time.monotonic() > end:
            return job
        time.sleep(0.1)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("jobs-data")


@pytest.fixture(scope="module")
def client(data_dir: Path, backend: Backend) -> Iterator[TestClient]:
    """The app on a store of each kind (the tests that take it run once on SQLite, once on PostgreSQL)."""
    settings = backend.settings(data_dir / backend.name, workers=1, job_workers=2, max_sweep_points=2000,
                                max_catalog_k=6,
                        max_queued_jobs=3)
    with TestClient(create_app(settings)) as c:
        yield c


# -- endpoints ----------------------------------------------------------------------------------


def test_a_sweep_job_from_submit_to_every_result_format(client: TestClient, data_dir: Path) -> None:
    r = client.post("/v1/jobs", json={"kind": "sweep", "spec": SMALL_SWEEP})
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["status"] == "queued" and job["progress"] == {"done": 0, "total": 20, "unit": "points"}
    assert r.headers["Location"] == job["links"]["self"] == f"/v1/jobs/{job['id']}"
    assert re.fullmatch(r"[A-Za-z0-9_-]{22}", job["id"])  # 128 random bits, URL-safe
    done = wait(client, job["id"])
    assert done["status"] == "done" and done["rows"] == 20 and done["progress"]["done"] == 20
    assert done["started_at"] >= done["created_at"] and done["finished_at"] >= done["started_at"]
    assert done["expires_at"] > done["finished_at"]

    want = comparable(expected_rows(SMALL_SWEEP))
    url = done["links"]["result"]
    everything = client.get(url)
    assert everything.headers["content-type"] == "application/x-ndjson" and everything.headers["x-total-count"] == "20"
    assert "link" not in everything.headers
    assert comparable([json.loads(line) for line in everything.text.splitlines()]) == want

    pages, offset = [], 0  # paging by offset and limit, following the Link header
    page_url = f"{url}?offset=0&limit=6"
    while page_url:
        page = client.get(page_url)
        rows = [json.loads(line) for line in page.text.splitlines()]
        assert [row["point"] for row in rows] == list(range(offset, offset + len(rows)))
        pages.append(rows)
        offset += len(rows)
        link = page.headers.get("link")
        page_url = re.match(r"<([^>]+)>; rel=\"next\"", link).group(1) if link else None
    assert [len(p) for p in pages] == [6, 6, 6, 2]
    assert comparable([row for p in pages for row in p]) == want

    parquet = client.get(url, headers={"Accept": "application/vnd.apache.parquet"})
    assert parquet.headers["content-type"] == "application/vnd.apache.parquet"
    assert comparable(pq.read_table(io.BytesIO(parquet.content)).to_pylist()) == want
    svg = client.get(url, headers={"Accept": "image/svg+xml"})
    assert svg.headers["content-type"].startswith("image/svg+xml") and svg.text.startswith("<svg")
    refused = client.get(url, headers={"Accept": "text/csv"})
    assert refused.status_code == 406 and "application/x-ndjson" in refused.json()["detail"]

    # the store (SQLite: a file in the data directory, WAL journal): the rows saved once each
    db = Backend.store_url(client.app.state.settings)
    if db.startswith("sqlite"):
        assert Backend.sql(db, "PRAGMA journal_mode") == [("wal",)]
    assert Backend.sql(db, "SELECT count(*), count(DISTINCT idx) FROM job_rows WHERE job_id = :id",
                       id=job["id"]) == [(20, 20)]
    assert Backend.sql(db, "SELECT count(*) FROM job_parts WHERE job_id = :id", id=job["id"]) == [(0,)]


def test_a_plan_job_and_a_catalog_job(client: TestClient) -> None:
    problem = {k: v for k, v in PRIMARY.items() if k != "expected"}
    plan_job = client.post("/v1/jobs", json={"kind": "plan", "spec": problem}).json()
    cat_spec = {"finger": FINGER | {"phalanges": 4}, "phalanges": 4}
    cat_job = client.post("/v1/jobs", json={"kind": "catalog", "spec": cat_spec}).json()
    assert wait(client, plan_job["id"])["status"] == "done"
    result = client.get(plan_job["links"]["result"])
    assert result.headers["content-type"] == "application/json"
    got, want = result.json(), plan(problem).to_dict()
    assert got["status"] == want["status"] == "optimal"
    assert [g["fingers"] for g in got["grasps"]] == [g["fingers"] for g in json.loads(json.dumps(want["grasps"]))]

    done = wait(client, cat_job["id"])
    assert done["status"] == "done" and done["progress"]["unit"] == "configurations"
    rows = [json.loads(line) for line in client.get(cat_job["links"]["result"]).text.splitlines()]
    assert rows == json.loads(json.dumps(catalog_mod.catalog(FINGER | {"phalanges": 4}, 4)))
    assert sum(r["kind"] == "circle" for r in rows) == 13  # docs/contract.md: K = 4 has 13 circles


def test_listing_is_paged_newest_first(client: TestClient) -> None:
    ids = [client.post("/v1/jobs", json={"kind": "sweep", "spec": SMALL_SWEEP}).json()["id"] for _ in range(2)]
    first = client.get("/v1/jobs", params={"limit": 1}).json()
    second = client.get("/v1/jobs", params={"limit": 1, "offset": 1}).json()
    assert first["total"] >= 2 and first["limit"] == 1 and len(first["jobs"]) == 1
    assert [first["jobs"][0]["id"], second["jobs"][0]["id"]] == ids[::-1]
    for job_id in ids:
        wait(client, job_id)
    done = client.get("/v1/jobs", params={"status": "done", "limit": 100}).json()
    assert all(j["status"] == "done" for j in done["jobs"]) and set(ids) <= {j["id"] for j in done["jobs"]}
    bad = client.get("/v1/jobs", params={"status": "finished"})
    assert bad.status_code == 422 and bad.json()["errors"][0]["field"] == "status"
    assert client.get("/v1/jobs", params={"limit": 1000}).status_code == 422


def test_unknown_jobs_are_404_and_unfinished_results_409(client: TestClient) -> None:
    for method, path in (("GET", "/v1/jobs/nope"), ("GET", "/v1/jobs/nope/result"),
                         ("POST", "/v1/jobs/nope/cancel"), ("DELETE", "/v1/jobs/nope")):
        r = client.request(method, path, headers=JSON)
        assert r.status_code == 404 and r.json()["detail"].startswith("job_id: no job"), (method, path)
    job = client.post("/v1/jobs", json={"kind": "sweep", "spec": slow_sweep(40)}).json()
    early = client.get(job["links"]["result"])
    assert early.status_code == 409 and "poll the job" in early.json()["detail"]
    client.post(job["links"]["cancel"], headers=JSON)
    assert wait(client, job["id"])["status"] == "cancelled"
    again = client.post(job["links"]["cancel"], headers=JSON)  # it has ended: nothing to cancel
    assert again.status_code == 409
    assert again.json()["detail"] == "job_id: the job is cancelled already: nothing to cancel"
    assert client.get(job["links"]["result"]).status_code == 409


def test_bad_specs_and_limits_are_422_naming_the_field(client: TestClient) -> None:
    cases = [
        ({"kind": "sweeps", "spec": {}}, "kind", "Input should be"),
        ({"kind": "sweep", "spec": {"problem": "primary_2pi3_rho2", "axes": [{"field": "x", "linspace": [0, 1, 0]}]}},
         "spec.axes.0", "num >= 1"),
        ({"kind": "sweep", "spec": {"problem": "nope", "axes": [{"field": "x", "values": [1]}]}},
         "spec.problem", "no bundled problem"),
        ({"kind": "sweep", "spec": {"problem": "primary_2pi3_rho2", "axes": [
            {"field": "object.radius", "linspace": [0.1, 0.2, 50]}, {"field": "object.center.0",
                                                                     "linspace": [0, 1, 50]}]}},
         "spec.axes", "GRASP_PLANNER_MAX_SWEEP_POINTS"),
        ({"kind": "sweep", "spec": {"problem": "primary_2pi3_rho2", "axes": [
            {"field": "object.radius", "linspace": [0.1, 0.2, 10**12]}]}}, "spec.axes",
         "GRASP_PLANNER_MAX_SWEEP_POINTS"),
        ({"kind": "catalog", "spec": {"finger": {**FINGER, "phalanges": 7}}}, "spec.phalanges",
         "GRASP_PLANNER_MAX_CATALOG_K"),
        ({"kind": "catalog", "spec": {"finger": FINGER, "phalanges": 4}}, "spec.phalanges",
         "disagrees with the finger's phalanges = 5"),  # two K values: never one read silently
        ({"kind": "catalog", "spec": {"finger": {**FINGER, "rho": 0.5}, "phalanges": 3}}, "spec.finger.rho",
         "greater than 1"),
        ({"kind": "sweep", "spec": {"problem": "primary_2pi3_rho2", "axes": [
            {"field": "object.radius", "values": [0.2]}, {"field": "hand.fingers.3.rho", "values": [2]}]}},
         "spec.axes.1.field", "out of range"),
        ({"kind": "plan", "spec": {**PRIMARY, "object": {"shape": "circle", "center": [0, 0], "radius": -1}}},
         "spec.object.radius", "greater than 0"),
    ]
    for body, field, words in cases:
        r = client.post("/v1/jobs", json=body)
        assert r.status_code == 422, (body, r.text)
        fields = {e["field"]: e["message"] for e in r.json()["errors"]}
        assert field in fields and words in fields[field], (field, fields)


def test_cancel_stops_a_running_job_within_seconds(client: TestClient) -> None:
    job = client.post("/v1/jobs", json={"kind": "sweep", "spec": slow_sweep(400)}).json()
    until(lambda: client.get(job["links"]["self"]).json()["progress"]["done"] > 0, 60, "the first point", step=0.05)
    # a running sweep does not starve requests: they have their own workers, at a higher priority
    planned = client.post("/v1/plan", json={k: v for k, v in PRIMARY.items() if k != "expected"})
    assert planned.status_code == 200 and planned.json()["status"] == "optimal"
    base = os.getpriority(os.PRIO_PROCESS, 0)
    state = client.app.state
    light_nice = {os.getpriority(os.PRIO_PROCESS, w.process.pid) for w in state.light_pool._workers}
    heavy_nice = {os.getpriority(os.PRIO_PROCESS, w.process.pid) for w in state.pool._workers}
    job_nice = {os.getpriority(os.PRIO_PROCESS, w.process.pid) for w in state.jobs._pool._workers}
    # the light lane above the heavy lane above the jobs (docs/lanes.md)
    assert light_nice == {min(19, base + WORKER_NICE)} and heavy_nice == {min(19, base + HEAVY_WORKER_NICE)}
    assert job_nice == {min(19, base + JOB_WORKER_NICE)} and WORKER_NICE < HEAVY_WORKER_NICE < JOB_WORKER_NICE
    t0 = time.monotonic()
    r = client.post(job["links"]["cancel"], headers=JSON)
    assert r.status_code == 202 and r.json()["cancel_requested"]
    final = wait(client, job["id"])
    stopped = time.monotonic() - t0
    assert final["status"] == "cancelled" and final["progress"]["done"] < 400
    assert stopped < 10, stopped  # the 2 s, with room for a loaded machine
    again = client.post("/v1/jobs", json={"kind": "sweep", "spec": SMALL_SWEEP}).json()
    assert wait(client, again["id"])["status"] == "done"  # the job workers are free again


def test_delete_cancels_and_removes_everything(client: TestClient, data_dir: Path) -> None:
    job = client.post("/v1/jobs", json={"kind": "sweep", "spec": slow_sweep(400)}).json()
    until(lambda: client.get(job["links"]["self"]).json()["status"] == "running", 60, "the job's start", step=0.05)
    assert client.delete(job["links"]["self"]).status_code == 204
    assert client.get(job["links"]["self"]).status_code == 404
    runs = client.app.state.jobs._runs  # this process's runs: the deleted job's ends, having written nothing
    until(lambda: job["id"] not in runs, 30, "the deleted job's run ending")
    db = Backend.store_url(client.app.state.settings)
    for table in ("jobs", "job_parts", "job_rows"):
        key = "id" if table == "jobs" else "job_id"
        assert Backend.sql(db, f"SELECT count(*) FROM {table} WHERE {key} = :id", id=job["id"]) == [(0,)]
    done = client.post("/v1/jobs", json={"kind": "sweep", "spec": SMALL_SWEEP}).json()
    assert wait(client, done["id"])["status"] == "done"
    assert client.delete(done["links"]["self"]).status_code == 204
    assert client.get(done["links"]["result"]).status_code == 404


def test_a_full_queue_is_503_with_retry_after(client: TestClient) -> None:
    running = client.post("/v1/jobs", json={"kind": "sweep", "spec": slow_sweep(400)}).json()
    until(lambda: client.get(running["links"]["self"]).json()["status"] == "running", 60, "the job's start", step=0.05)
    queued = [client.post("/v1/jobs", json={"kind": "sweep", "spec": SMALL_SWEEP}) for _ in range(3)]
    assert all(r.status_code == 202 for r in queued)
    full = client.post("/v1/jobs", json={"kind": "sweep", "spec": SMALL_SWEEP})
    assert full.status_code == 503 and full.headers["Retry-After"] == "1"
    assert "GRASP_PLANNER_MAX_QUEUED_JOBS" in full.json()["detail"]
    cancelled = client.post(queued[0].json()["links"]["cancel"], headers=JSON).json()  # a queued job ends at once
    assert cancelled["status"] == "cancelled"
    for job in (running, *(r.json() for r in queued)):
        client.delete(job["links"]["self"])


def test_retention_deletes_finished_jobs_after_the_ttl(tmp_path: Path, backend: Backend) -> None:
    with TestClient(create_app(backend.settings(tmp_path, workers=1, job_workers=1, job_ttl=1.0))) as c:
        job = c.post("/v1/jobs", json={"kind": "sweep", "spec": SMALL_SWEEP}).json()
        done = wait(c, job["id"])
        assert done["status"] == "done"
        until(lambda: c.get(job["links"]["self"]).status_code == 404, 30, "the job's expiry", step=0.2)
        assert c.get(job["links"]["self"]).status_code == 404
        assert c.get(job["links"]["result"]).status_code == 404


def test_every_job_endpoint_needs_the_token(tmp_path: Path) -> None:
    with TestClient(create_app(Settings(data_dir=str(tmp_path), workers=1, job_workers=1, token="s3cret"))) as c:
        good = {"Authorization": "Bearer s3cret"}
        job = c.post("/v1/jobs", json={"kind": "sweep", "spec": SMALL_SWEEP}, headers=good).json()
        paths = [("POST", "/v1/jobs"), ("GET", "/v1/jobs"), ("GET", f"/v1/jobs/{job['id']}"),
                 ("GET", f"/v1/jobs/{job['id']}/result"), ("POST", f"/v1/jobs/{job['id']}/cancel"),
                 ("DELETE", f"/v1/jobs/{job['id']}")]
        for method, path in paths:
            for headers in ({}, {"Authorization": "Bearer wrong"}):
                r = c.request(method, path, headers=headers, json={"kind": "sweep", "spec": SMALL_SWEEP})
                assert r.status_code == 401, (method, path, headers)
        assert wait(c, job["id"], headers=good)["status"] == "done"
        assert c.get(f"/v1/jobs/{job['id']}/result", headers=good).status_code == 200


# -- a real server: the client, kill -9 and resume, Dask ------------------------------------------


@pytest.mark.slow
def test_the_client_submits_waits_and_reads_results(tmp_path: Path, backend: Backend) -> None:
    with serve({**backend.env(tmp_path), "GRASP_PLANNER_JOB_WORKERS": "1",
                "GRASP_PLANNER_WORKERS": "1"}) as server, PlannerClient(server.url) as client:
        job = client.submit("sweep", SMALL_SWEEP)
        seen: list[tuple[str, int]] = []
        done = client.wait(job.id, timeout=120, progress=lambda j: seen.append((j.status, j.progress.done)))
        assert done.status == "done" and seen[-1] == ("done", 20)
        assert all(a[1] <= b[1] for a, b in zip(seen, seen[1:], strict=False))  # progress only grows
        assert comparable(client.result(job.id)) == comparable(expected_rows(SMALL_SWEEP))
        assert len(client.result(job.id, offset=5, limit=4)) == 4
        assert pq.read_table(io.BytesIO(client.result_parquet(job.id))).num_rows == 20
        planned = client.wait(client.submit("plan", {k: v for k, v in PRIMARY.items() if k != "expected"}).id, 60)
        assert client.result(planned.id).status == "optimal"
        assert {j.id for j in client.jobs(limit=10).jobs} >= {job.id, planned.id}
        slow = client.submit("sweep", slow_sweep(400))
        client.cancel(slow.id)
        with pytest.raises(JobFailed) as stopped:
            client.wait(slow.id, timeout=60)
        assert stopped.value.job.status == "cancelled"
        client.delete(job.id)
        with pytest.raises(Exception, match="404"):
            client.job(job.id)


@pytest.mark.slow
def test_a_sweep_survives_kill_9_of_the_server_and_every_row_is_there_once(tmp_path: Path, backend: Backend) -> None:
    """The issue's scenario: submit over HTTP, kill -9 the server mid-sweep, start it again on the
    same SQLite file; the job is resumed from its saved parts and the table has each point once."""
    spec = slow_sweep(80)
    # stale after an hour: the restarted instance (same host and data directory) takes its run back at once
    env = {**backend.env(tmp_path), "GRASP_PLANNER_JOB_WORKERS": "2", "GRASP_PLANNER_WORKERS": "1",
           "GRASP_PLANNER_JOB_STALE_AFTER": "3600"}
    with serve(env) as server, PlannerClient(server.url) as client:
        job = client.submit("sweep", spec)
        done = until(lambda: (d := client.job(job.id).progress.done) >= 15 and d, 120, "15 points done")
        os.kill(server.process.pid, signal.SIGKILL)
        server.process.wait(10)
    assert 0 < done < 80, f"killed at {done} of 80 points: the sweep must be mid-run"
    db = Backend.store_url(env)
    ((status, saved),) = Backend.sql(db, "SELECT status, done FROM jobs WHERE id = :id", id=job.id)
    ((parts,),) = Backend.sql(db, "SELECT count(*) FROM job_parts WHERE job_id = :id", id=job.id)
    assert status == "running" and saved >= done and parts > 0  # died running, its finished parts kept

    with serve(env) as server, PlannerClient(server.url) as client:
        final = client.wait(job.id, timeout=240)
        rows = client.result(job.id)
        taken = [json.loads(line) for line in server.log_lines() if '"job_reclaimed"' in line]
    assert [t["job"] for t in taken] == [job.id]
    assert final.runs == 2 and final.rows == 80
    assert [r["point"] for r in rows] == list(range(80))  # every row exactly once, in grid order
    assert comparable(rows) == comparable(expected_rows(spec))


@pytest.mark.slow
def test_jobs_run_on_a_dask_cluster_when_a_scheduler_is_set(tmp_path: Path) -> None:
    """On the SQLite store: the cluster's part does not depend on the store, and the two
    replicas' test below runs a cluster on both stores."""
    cluster = DaskCluster(1)
    try:
        env = {**Backend("sqlite").env(tmp_path), "GRASP_PLANNER_DASK_SCHEDULER": cluster.address,
               "GRASP_PLANNER_WORKERS": "1"}
        with serve(env) as server, PlannerClient(server.url) as client:
            assert client.health().jobs == "dask"
            ready = next(json.loads(line) for line in server.log_lines() if '"event": "startup"' in line)
            assert ready["jobs"] == f"dask {cluster.address}"
            sweep = client.submit("sweep", SMALL_SWEEP)
            cat = client.submit("catalog", {"finger": FINGER | {"phalanges": 4}})
            client.wait(sweep.id, timeout=120)
            client.wait(cat.id, timeout=120)
            assert comparable(client.result(sweep.id)) == comparable(expected_rows(SMALL_SWEEP))
            assert len(client.result(cat.id)) == len(catalog_mod.catalog(FINGER | {"phalanges": 4}, 4))
            slow = client.submit("sweep", slow_sweep(200))
            until(lambda: client.job(slow.id).progress.done > 0, 60, "the first point")
            t0 = time.monotonic()
            client.cancel(slow.id)
            with pytest.raises(JobFailed) as stopped:
                client.wait(slow.id, timeout=60)
            assert stopped.value.job.status == "cancelled" and stopped.value.job.error is None
            assert time.monotonic() - t0 < 10

            # the cluster goes away mid-sweep: the job is given back to the queue (not failed), its
            # saved parts kept, and finishes once a scheduler is back at the address
            lost = client.submit("sweep", slow_sweep(100))
            until(lambda: client.job(lost.id).progress.done >= 10, 120, "10 points done")
            cluster.close()
            job = until(lambda: (j := client.job(lost.id)).status != "running" and j, 90, "the job given back",
                        step=0.2)
            assert job.status == "queued" and 10 <= job.progress.done < 100 and job.error is None, job.error
            cluster.start()
            done = client.wait(lost.id, timeout=240)
            assert done.runs >= 2 and [r["point"] for r in client.result(lost.id)] == list(range(100))
    finally:
        cluster.close()


def test_a_sweep_of_a_problem_object_with_option_overrides(client: TestClient) -> None:
    problem = copy.deepcopy({k: v for k, v in PRIMARY.items() if k != "expected"})
    spec = {"problem": problem, "options": {"method": "master"},
            "axes": [{"field": "hand.fingers.0.rho", "values": [1.9, 2.0, 2.1]}]}
    job = client.post("/v1/jobs", json={"kind": "sweep", "spec": spec}).json()
    assert wait(client, job["id"])["status"] == "done"
    rows = [json.loads(line) for line in client.get(job["links"]["result"]).text.splitlines()]
    assert [r["method"] for r in rows] == ["master"] * 3 and rows[1]["status"] == "optimal"


def test_a_graceful_stop_queues_running_jobs_and_the_next_start_resumes_them(tmp_path: Path, backend: Backend) -> None:
    settings = backend.settings(tmp_path, workers=1, job_workers=2)
    spec = slow_sweep(50)
    with TestClient(create_app(settings)) as c:
        job = c.post("/v1/jobs", json={"kind": "sweep", "spec": spec}).json()
        until(lambda: c.get(job["links"]["self"]).json()["progress"]["done"] >= 10, 60, "10 points done", step=0.05)
    ((status, owner, done),) = Backend.sql(Backend.store_url(settings), "SELECT status, owner, done FROM jobs "
                                           "WHERE id = :id", id=job["id"])
    assert status == "queued" and owner is None and 0 < done < 50  # given back at once, its parts kept
    with TestClient(create_app(settings)) as c:
        final = wait(c, job["id"])
        rows = [json.loads(line) for line in c.get(job["links"]["result"], params={"limit": 1000}).text.splitlines()]
    assert final["status"] == "done" and final["runs"] == 2
    assert [r["point"] for r in rows] == list(range(50))  # each once (the kill -9 test compares the values too)


def test_a_run_that_lost_its_job_stops_and_the_next_run_finishes_it(client: TestClient, data_dir: Path) -> None:
    """A takeover (another process found the job stale while this one still ran it): this run
    stops within a heartbeat without writing, and does not stop the next run (flags are per run)."""
    spec = slow_sweep(60)
    job = client.post("/v1/jobs", json={"kind": "sweep", "spec": spec}).json()
    until(lambda: client.get(job["links"]["self"]).json()["progress"]["done"] >= 10, 60, "10 points done", step=0.05)
    db = Backend.store_url(client.app.state.settings)
    Backend.sql(db, "UPDATE jobs SET owner = 'elsewhere', heartbeat_at = :t WHERE id = :id",  # as a takeover does it
                t=time.time(), id=job["id"])
    ((done_then,),) = Backend.sql(db, "SELECT done FROM jobs WHERE id = :id", id=job["id"])
    runs = client.app.state.jobs._runs  # this process notices at its next heartbeat and stops the run
    until(lambda: job["id"] not in runs, 30, "the old run stopping")
    ((done_later, owner),) = Backend.sql(db, "SELECT done, owner FROM jobs WHERE id = :id", id=job["id"])
    assert done_later == done_then and owner == "elsewhere"  # nothing written by the old run after the takeover
    Backend.sql(db, "UPDATE jobs SET status = 'queued', owner = NULL WHERE id = :id", id=job["id"])  # it gives up
    final = wait(client, job["id"])
    assert final["status"] == "done" and final["runs"] == 2
    rows = [json.loads(line) for line in client.get(job["links"]["result"], params={"limit": 1000}).text.splitlines()]
    assert [r["point"] for r in rows] == list(range(60))


def test_results_of_odd_tables_and_accept_rules(client: TestClient) -> None:
    empty = client.post("/v1/jobs", json={"kind": "catalog", "spec": {"finger": {**FINGER, "phalanges": 1},
                                                                       "phalanges": 1}}).json()
    mixed = client.post("/v1/jobs", json={"kind": "sweep", "spec": {"problem": "primary_2pi3_rho2", "axes": [
        {"field": "hand.fingers.0.rho", "values": [2, "x", 3]}]}}).json()  # the grid's ends are problems
    assert wait(client, empty["id"])["rows"] == 0 and wait(client, mixed["id"])["rows"] == 3
    svg = client.get(empty["links"]["result"], headers={"Accept": "image/svg+xml"})
    assert svg.status_code == 200 and "no rows" in svg.text
    assert client.get(empty["links"]["result"]).text == ""
    parquet = client.get(mixed["links"]["result"], headers={"Accept": "application/vnd.apache.parquet"})
    table = pq.read_table(io.BytesIO(parquet.content)).to_pylist()
    assert [r["hand.fingers.0.rho"] for r in table] == ["2", '"x"', "3"]  # mixed types: JSON text
    assert [r["status"] is None for r in table] == [False, True, False]  # "x": an error row
    past = client.get(mixed["links"]["result"], params={"offset": 10}, headers={"Accept": "image/svg+xml"})
    assert past.status_code == 200 and "no rows" in past.text
    for accept, media in (("application/x-ndjson;q=0, */*", "application/vnd.apache.parquet"),
                          ("Application/X-NDJSON", "application/x-ndjson"), ("image/*", "image/svg+xml")):
        assert client.get(mixed["links"]["result"], headers={"Accept": accept}).headers["content-type"].startswith(
            media), accept
    refused = client.get(mixed["links"]["result"], headers={"Accept": "*/*;q=0"})
    assert refused.status_code == 406 and refused.json()["errors"][0]["field"] == "Accept"
    missing = client.get("/v1/jobs/" + "x" * 5000)
    assert missing.status_code == 404 and len(missing.json()["detail"]) < 200
    assert missing.json()["errors"] == [{"field": "job_id", "message": missing.json()["detail"][len("job_id: "):]}]


def test_the_token_holds_behind_a_root_path(tmp_path: Path) -> None:
    app = create_app(Settings(data_dir=str(tmp_path), workers=1, job_workers=1, token="s3cret"))
    with TestClient(app, root_path="/grasp") as c:
        assert c.get("/grasp/v1/jobs").status_code == 401
        assert c.get("/grasp/v1/jobs", headers={"Authorization": "Bearer s3cret"}).status_code == 200


def test_a_plan_job_and_a_sweep_job_on_a_polygon(client: TestClient) -> None:
    """Convex objects as durable jobs: the plan job's result keeps the line contacts' ends (it
    verifies again), the sweep moves the square by its offset."""
    square = {k: v for k, v in problems.load("square_flush").items() if k != "expected"}
    job = client.post("/v1/jobs", json={"kind": "plan", "spec": square}).json()
    assert wait(client, job["id"])["status"] == "done"
    got = client.get(job["links"]["result"]).json()
    assert got["status"] == "optimal"
    assert verify(square, got["grasps"][0]).valid
    spec = {"problem": square, "axes": [{"field": "object.offset.0", "values": [0.0, 0.5]}]}
    job = client.post("/v1/jobs", json={"kind": "sweep", "spec": spec}).json()
    assert wait(client, job["id"])["status"] == "done"
    rows = [json.loads(line) for line in client.get(job["links"]["result"]).text.splitlines()]
    assert [r["status"] for r in rows] == ["optimal", "infeasible"]


def test_parallel_submissions_never_pass_the_queue_limits(tmp_path: Path, backend: Backend) -> None:
    """Twelve processes' worth of submissions at once (a Store each, threads on separate
    connections) against a limit of 5 queued jobs, and of 2 per name: exactly the limits pass."""
    url = backend.url(tmp_path)
    Store(url).init()
    stores = [Store(url) for _ in range(12)]
    start = threading.Barrier(len(stores))
    made: list[str] = []
    full: list[str] = []

    def submit(i: int, store: Store) -> None:
        start.wait()
        try:
            if store.create(f"job{i}", "plan", {}, 1, "solve", 5, f"name{i % 3}", max_queued_per_name=2) is not None:
                made.append(f"name{i % 3}")
        except NameFull:
            full.append(f"name{i % 3}")

    threads = [threading.Thread(target=submit, args=(i, s)) for i, s in enumerate(stores)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert len(made) == 5 and max(made.count(n) for n in set(made)) <= 2, made
    ((queued,),) = Backend.sql(url, "SELECT count(*) FROM jobs WHERE status = 'queued'")
    assert queued == 5
    claimed = [s.claim(f"owner{i}", per_name=1) for i, s in enumerate(stores[:6])]
    names = [Backend.sql(url, "SELECT submitted_by FROM jobs WHERE id = :id", id=j["id"])[0][0] for j in claimed if j]
    assert len(names) == len(set(names)) == 3  # one running per name, the rest wait
    for s in stores:
        s.close()


@pytest.mark.slow
def test_two_service_processes_on_one_store_and_cluster_survive_kill_9_of_either(tmp_path: Path,
                                                                                 backend: Backend) -> None:
    """Two replicas (own data directories: two hosts) on one store and one Dask cluster. The one
    that runs the sweep is killed with -9; the other finds its heartbeat stale and finishes the
    job from the saved parts: every row once."""
    cluster = DaskCluster(2)
    url = backend.url(tmp_path)
    spec = slow_sweep(80)
    try:
        envs = [{"GRASP_PLANNER_DATA_DIR": str(tmp_path / name), "GRASP_PLANNER_DATABASE_URL": url,
                 "GRASP_PLANNER_DASK_SCHEDULER": cluster.address, "GRASP_PLANNER_JOB_STALE_AFTER": "3",
                 "GRASP_PLANNER_WORKERS": "1"} for name in ("a", "b")]
        with serve(envs[0]) as a, serve(envs[1]) as b:
            servers = {}
            for server in (a, b):
                ready = next(json.loads(line) for line in server.log_lines() if '"event": "startup"' in line)
                servers[ready["instance"]] = server
            with PlannerClient(a.url) as client:
                job = client.submit("sweep", spec)
                done = until(lambda: (d := client.job(job.id).progress.done) >= 10 and d, 120, "10 points done")
            ((owner,),) = Backend.sql(url, "SELECT owner FROM jobs WHERE id = :id", id=job.id)
            running = servers[owner.rsplit(":", 1)[0]]
            survivor = b if running is a else a
            os.kill(running.process.pid, signal.SIGKILL)
            running.process.wait(10)
            assert 0 < done < 80
            with PlannerClient(survivor.url) as client:
                final = client.wait(job.id, timeout=240)
                rows = client.result(job.id)
        assert final.runs == 2 and [r["point"] for r in rows] == list(range(80))
        assert comparable(rows) == comparable(expected_rows(spec))
    finally:
        cluster.close()
