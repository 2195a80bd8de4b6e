"""Job budgets (issue 30, item 7): every kind's cost estimated at submission against the server's
budget (GRASP_PLANNER_MAX_JOB_SECONDS) and a job worker's memory cap (GRASP_PLANNER_JOB_MEMORY_MB),
each a 422 naming its setting; the catalog's estimate against its measured CPU time; the cap
enforced in the job workers (the job fails, the service goes on); a catalog's progress in
configurations."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import Backend
from fastapi.testclient import TestClient

from api.core.config import Settings
from api.web.app import create_app
from planner.batch import catalog
from planner.model.schema import Finger

FINGER = {"name": "f", "rho": 2.0, "omega": 2.0943951023931953}


def catalog_spec(k: int) -> dict:
    return {"finger": FINGER | {"phalanges": k}, "phalanges": k}


def wait(c: TestClient, job_id: str, timeout: float = 120.0) -> dict:
    end = time.monotonic() + timeout
    while True:
        job = c.get(f"/v1/jobs/{job_id}").json()
        if job["status"] in ("done", "failed", "cancelled") or time.monotonic() > end:
            return job
        time.sleep(0.1)


def refusal(settings: Settings, kind: str, spec: dict) -> tuple[str, list[str]]:
    with TestClient(create_app(settings)) as c:
        r = c.post("/v1/jobs", json={"kind": kind, "spec": spec})
    assert r.status_code == 422, r.text
    body = r.json()
    return body["detail"], [e["field"] for e in body["errors"]]


def test_a_k12_catalog_is_refused_at_submission_on_the_default_settings(tmp_path: Path) -> None:
    """It was accepted, and its largest task took about 1 GB of a worker with nothing done after 45 s."""
    detail, fields = refusal(Settings(data_dir=str(tmp_path)), "catalog", catalog_spec(12))
    assert "GRASP_PLANNER_JOB_MEMORY_MB" in detail and "K = 12" in detail
    assert fields == ["spec.phalanges"]


@pytest.mark.parametrize(("kind", "spec", "field"), [
    # 20 points x 5 s = 100 s at worst (the rule before this item: kept)
    ("sweep", {"problem": "primary_2pi3_rho2", "options": {"time_limit": 5},
               "axes": [{"field": "object.radius", "linspace": [0.18, 0.2, 20]}]}, "spec.options.time_limit"),
    # K = 9: 42,810 configurations in 277 tasks, about 7 s (none was estimated before)
    ("catalog", catalog_spec(9), "spec.phalanges"),
])
def test_a_small_budget_refuses_what_it_cannot_afford(tmp_path: Path, kind: str, spec: dict, field: str) -> None:
    detail, fields = refusal(Settings(data_dir=str(tmp_path), max_job_seconds=5), kind, spec)
    assert "GRASP_PLANNER_MAX_JOB_SECONDS" in detail and "5 s" in detail
    assert fields == [field]


def test_the_catalog_estimate_is_within_a_factor_of_its_measured_cpu_time() -> None:
    """K = 7 on one process (the estimate's terms: per task and per configuration); the bounds are
    generous (other processes share the machine), the table is bench/job_budgets.py's."""
    finger = Finger.model_validate(FINGER | {"phalanges": 7})
    cost = catalog.cost(finger, 7)
    tasks = catalog.tasks(finger, 7)
    t0 = time.process_time()
    for t in tasks:
        t.target(*t.args)
    spent = time.process_time() - t0
    assert cost.tasks == len(tasks) and cost.configurations == sum(t.weight for t in tasks)
    assert 1 / 4 < cost.seconds / spent < 4, (cost.seconds, spent)


@pytest.fixture(scope="module")
def capped(tmp_path_factory: pytest.TempPathFactory, backend: Backend) -> Iterator[TestClient]:
    """One job worker capped at 16 MiB beyond its start, on each store."""
    data_dir = tmp_path_factory.mktemp("budgets") / backend.name
    with TestClient(create_app(backend.settings(data_dir, workers=1, job_workers=1, job_memory_mb=16))) as c:
        yield c


def test_a_task_past_the_memory_cap_fails_its_job_and_the_service_goes_on(
        capped: TestClient, monkeypatch: pytest.MonkeyPatch) -> None:
    # the estimate would refuse K = 10 under a 16 MiB cap: a wrong estimate still meets the cap
    monkeypatch.setattr(catalog, "CONFIGURATION_BYTES", 0)
    job = capped.post("/v1/jobs", json={"kind": "catalog", "spec": catalog_spec(10)}).json()
    failed = wait(capped, job["id"])
    assert failed["status"] == "failed"
    assert "out of memory" in failed["error"] and "GRASP_PLANNER_JOB_MEMORY_MB" in failed["error"]
    # the same worker (its memory freed) runs the next job; a catalog's progress counts configurations
    small = capped.post("/v1/jobs", json={"kind": "catalog", "spec": catalog_spec(5)}).json()
    done = wait(capped, small["id"])
    expected = catalog.cost(Finger.model_validate(FINGER | {"phalanges": 5}), 5).configurations
    assert done["status"] == "done"
    assert done["progress"] == {"done": expected, "total": expected, "unit": "configurations"}
    assert capped.get("/health").status_code == 200


def test_a_catalog_job_stored_with_the_former_unit_is_still_read(tmp_path: Path) -> None:
    """Catalog jobs stored before the unit became configurations counted tasks."""
    from api.core.store import Store, sqlite_url

    store = Store(sqlite_url(str(tmp_path)))
    store.init()
    job_id = "A" * 22
    store.create(job_id, "catalog", catalog_spec(4), 37, "tasks", 16, None, None)
    store.close()
    with TestClient(create_app(Settings(data_dir=str(tmp_path)))) as c:
        r = c.get(f"/v1/jobs/{job_id}")
    assert r.status_code == 200, r.text
    assert r.json()["progress"]["unit"] == "tasks"
