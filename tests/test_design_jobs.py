"""Design jobs over HTTP (issue 20, item 2): a design job's two tables equal the CLI's, its limits
are 422s naming the setting, and it survives a kill -9 of the service like a sweep (on SQLite
and on PostgreSQL: the ``backend`` fixture)."""

from __future__ import annotations

import io
import json
import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest
from conftest import Backend
from fastapi.testclient import TestClient
from test_jobs import comparable, wait

import problems
from api.client import PlannerClient
from api.testing import serve
from api.web.app import create_app
from api.work.kinds import KINDS
from planner.batch import design

SPEC = KINDS["design"].example["spec"]


def local(spec: dict[str, Any]) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The design's tables computed in this process (every task run in order, merged as the CLI does)."""
    d = design.parse_design(spec)
    designs = design.grid_designs(d)
    parts = [t.target(*t.args) for t in design.tasks(d, designs)]
    evaluations, fractions = design.split(parts)
    return json.loads(json.dumps(design.design_rows(d, designs, evaluations, fractions))), \
        json.loads(json.dumps(evaluations))


def slow_design(targets: int) -> dict[str, Any]:
    """Two five-finger cylinder hands (~80 ms a plan) on ``targets`` cylinder radii: long enough to kill."""
    base = problems.load("cylinder_five_fingers")
    r = base["object"]["radius"]
    return {"problem": "cylinder_five_fingers", "options": {"time_limit": 5},
            "axes": [{"field": "hand.fingers.*.rho", "values": [2.0, 2.05]}],
            "targets": {"object": base["object"], "axes": [{"field": "radius",
                                                            "linspace": [r * 0.995, r * 1.005, targets]}]}}


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory, backend: Backend) -> Iterator[TestClient]:
    settings = backend.settings(tmp_path_factory.mktemp("design-jobs") / backend.name, workers=1, job_workers=2,
                                max_design_evaluations=100, max_job_seconds=1000)
    with TestClient(create_app(settings)) as c:
        yield c


def test_a_design_job_gives_both_tables_in_every_format(client: TestClient) -> None:
    job = client.post("/v1/jobs", json={"kind": "design", "spec": SPEC}).json()
    done = wait(client, job["id"])
    assert done["status"] == "done" and done["progress"]["unit"] == "evaluations"
    assert done["progress"]["done"] == done["progress"]["total"] == 24
    want_designs, want_evaluations = local(SPEC)
    r = client.get(job["links"]["result"])
    assert r.headers["X-Table"] == "designs" and r.headers["X-Total-Count"] == "4"
    designs = [json.loads(line) for line in r.text.splitlines()]
    assert designs == want_designs and any(d["pareto"] for d in designs)
    r = client.get(job["links"]["result"], params={"table": "evaluations", "limit": 10})
    assert r.headers["X-Table"] == "evaluations" and r.headers["X-Total-Count"] == "24"
    assert "table=evaluations" in r.headers["Link"]
    first = [json.loads(line) for line in r.text.splitlines()]
    rest = [json.loads(line) for line in client.get(job["links"]["result"], params={
        "table": "evaluations", "offset": 10}).text.splitlines()]
    assert comparable(first + rest) == comparable(want_evaluations)
    parquet = client.get(job["links"]["result"], params={"table": "evaluations"},
                         headers={"Accept": "application/vnd.apache.parquet"})
    assert pq.read_table(io.BytesIO(parquet.content)).num_rows == 24
    svg = client.get(job["links"]["result"], headers={"Accept": "image/svg+xml"}).text
    assert svg.count('class="design-point"') == 4 and 'class="pareto-front"' in svg
    # the evaluations have no picture: 406 naming what they are offered as (never a 500)
    r = client.get(job["links"]["result"], params={"table": "evaluations"}, headers={"Accept": "image/svg+xml"})
    assert r.status_code == 406 and "evaluations table" in r.json()["detail"]
    # a page whose designs all have an error has nothing to draw: an SVG that says so, not a 500
    broken = json.loads(json.dumps(SPEC))
    broken["axes"][0]["values"] = [1.5, 0.9, 2.0]  # rho 0.9: designs 2 and 3 are no hand
    broken["options"] = {"time_limit": 10}  # 36 plans within this server's 1000 s
    bjob = client.post("/v1/jobs", json={"kind": "design", "spec": broken}).json()
    assert wait(client, bjob["id"])["status"] == "done"
    page = client.get(bjob["links"]["result"], params={"offset": 2, "limit": 1}, headers={"Accept": "image/svg+xml"})
    assert page.status_code == 200 and "nothing to draw" in page.text
    bad = client.get(job["links"]["result"], params={"table": "rows"})
    assert bad.status_code == 422 and "designs, evaluations" in bad.json()["detail"]
    sweep = client.post("/v1/jobs", json={"kind": "sweep", "spec": {
        "problem": "primary_2pi3_rho2", "axes": [{"field": "object.radius", "values": [0.07]}]}}).json()
    assert wait(client, sweep["id"])["status"] == "done"
    r = client.get(sweep["links"]["result"], params={"table": "evaluations"})
    assert r.status_code == 422 and "one table" in r.json()["detail"]


@pytest.mark.parametrize(("change", "field"), [
    (lambda s: s["targets"]["axes"][0].update(linspace=[0.05, 0.3, 30]), "GRASP_PLANNER_MAX_DESIGN_EVALUATIONS"),
    (lambda s: s.update(search={"method": "optuna", "trials": 4}), "spec.search"),
    (lambda s: s["axes"].append({"field": "hand.nosuch.x", "values": [1]}), "spec.axes.2.field"),
    (lambda s: s["problem"].update(options={"friction": 0.3}), "spec.targets: options.friction"),
    (lambda s: s.update(options={"time_limit": 300}), "GRASP_PLANNER_MAX_JOB_SECONDS"),  # 24 x 300 s > 1000 s
    (lambda s: (s.clear(), s.update(name="one_finger_radii")), "GRASP_PLANNER_MAX_DESIGN_EVALUATIONS"),
    (lambda s: (s.clear(), s.update(name="no_such_design")), "no bundled design named 'no_such_design'"),
])
def test_design_limits_are_422_naming_the_setting_or_field(client: TestClient, change: Any, field: str) -> None:
    spec = json.loads(json.dumps(SPEC))
    change(spec)
    body = spec.get("name", spec)  # a bundled design by its name (1,200 evaluations: over this server's 100)
    r = client.post("/v1/jobs", json={"kind": "design", "spec": body})
    assert r.status_code == 422, r.text
    assert field in r.json()["detail"]


@pytest.mark.slow
def test_a_design_survives_kill_9_of_the_server_and_every_row_is_there_once(tmp_path: Path,
                                                                             backend: Backend) -> None:
    spec = slow_design(41)  # odd: the middle target is the paper's cylinder itself
    env = {**backend.env(tmp_path), "GRASP_PLANNER_JOB_WORKERS": "2", "GRASP_PLANNER_WORKERS": "1",
           "GRASP_PLANNER_JOB_STALE_AFTER": "3600"}
    with serve(env) as server, PlannerClient(server.url) as client:
        job = client.submit("design", spec)
        end = time.monotonic() + 120
        while (done := client.job(job.id).progress.done) < 10 and time.monotonic() < end:
            time.sleep(0.05)
        os.kill(server.process.pid, signal.SIGKILL)
        server.process.wait(10)
    assert 0 < done < 82, f"killed at {done} of 82 evaluations: the design must be mid-run"
    with serve(env) as server, PlannerClient(server.url) as client:
        final = client.wait(job.id, timeout=240)
        designs = client.result(job.id)
        evaluations = client.result(job.id, table="evaluations")
    assert final.runs == 2
    assert [(e["design"], e["target"]) for e in evaluations] == [(d, t) for d in range(2) for t in range(41)]
    want_designs, want_evaluations = local(spec)
    assert designs == want_designs and comparable(evaluations) == comparable(want_evaluations)
    # at exact contact rho = 2 grasps the paper's cylinder and no other radius; rho = 2.05 none
    assert designs[0]["coverage"] == 1 / 41 and designs[1]["coverage"] == 0
