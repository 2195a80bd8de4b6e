"""A job deleted while it runs stays deleted and its runner stops quietly: concurrent clients
that submit a plan or a catalog job and delete it 0-240 ms later, against a real server on
each store (SQLite, PostgreSQL), leave no traceback in the server's log."""

from __future__ import annotations

import random
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

import problems
from api.testing import serve

FINGER = {"name": "f", "rho": 2.0, "omega": 2.0943951023931953, "phalanges": 4}
CLIENTS = 4
TRIES = 40  # per client: 160 submit-then-delete per store


def _client(url: str, seed: int) -> list[str]:
    rng = random.Random(seed)
    plan = problems.load("primary_2pi3_rho2")
    gone = []
    with httpx.Client(base_url=url, timeout=30) as c:
        for i in range(TRIES):
            body = ({"kind": "plan", "spec": plan} if i % 2 else
                    {"kind": "catalog", "spec": {"finger": FINGER, "phalanges": 4}})
            r = c.post("/v1/jobs", json=body)
            assert r.status_code in (202, 503), r.text
            if r.status_code == 503:
                continue
            job_id = r.json()["id"]
            time.sleep(rng.uniform(0.0, 0.24))
            if rng.random() < 0.25:
                c.post(f"/v1/jobs/{job_id}/cancel")  # cancel, then delete
            assert c.delete(f"/v1/jobs/{job_id}").status_code in (200, 204)
            gone.append(job_id)
    return gone


def _wait_idle(c: httpx.Client, limit: float = 60.0) -> None:
    """Until no pool computes or queues a call (``/metrics``: ``grasp_planner_pool_busy`` and
    ``_pool_waiting`` zero for every pool) and no job is running."""
    end = time.monotonic() + limit
    while time.monotonic() < end:
        text = c.get("/metrics").text
        load = [float(line.rsplit(" ", 1)[1]) for line in text.splitlines()
                if line.startswith(("grasp_planner_pool_busy{", "grasp_planner_pool_waiting{",
                                    'grasp_planner_jobs{state="running"}'))]
        if load and not any(load):
            return
        time.sleep(0.05)
    raise AssertionError("the server's pools did not become idle:\n" + text)


@pytest.mark.slow
def test_submit_then_delete_leaves_no_runner_error(backend, tmp_path: Path) -> None:
    env = {**backend.env(tmp_path), "GRASP_PLANNER_JOB_WORKERS": "2", "GRASP_PLANNER_WORKERS": "1",
           "GRASP_PLANNER_MAX_QUEUED_JOBS": "200"}
    with serve(env) as server:
        with ThreadPoolExecutor(CLIENTS) as pool:
            deleted = [j for ids in pool.map(lambda s: _client(server.url, s), range(CLIENTS)) for j in ids]
        with httpx.Client(base_url=server.url, timeout=30) as c:
            _wait_idle(c)  # the runners of the last ones end
            assert all(c.get(f"/v1/jobs/{j}").status_code == 404 for j in deleted)  # a deleted job stays deleted
            assert c.get("/health").status_code == 200
        log = "\n".join(server.log_lines())
    assert len(deleted) >= CLIENTS * TRIES // 2
    assert "Traceback" not in log, log[-4000:]
    assert '"level": "ERROR"' not in log and "failed" not in log.lower().replace('"failed": 0', ""), log[-4000:]
