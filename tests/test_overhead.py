"""The fast path of ``POST /v1/plan`` (issue 11, request overhead) keeps what the slow one gave:
the same bytes as the in-process result, the pool's protections (an overrunning worker killed and
replaced, 503 + Retry-After when full), and :class:`api.core.pool.WorkerPool`'s behaviour when calls
are cancelled, die, return large values or cannot be pickled. Functional only: nothing here
asserts a duration beyond generous upper bounds on kills."""

from __future__ import annotations

import asyncio
import json
import os
import re
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pytest
from conftest import until, until_async
from fastapi import FastAPI
from fastapi.testclient import TestClient
from starlette.exceptions import HTTPException

import api.work.tasks
import problems
from api.contract.limits import KILL_GRACE_S
from api.contract.models import PlanResponse
from api.core.config import Settings
from api.core.pool import Overloaded, TaskError, TaskTimeout, WorkerPool
from api.web.app import create_app
from api.web.deps import Compute
from planner.solve.plan import plan

PRIMARY = "primary_2pi3_rho2"
#: the measured times: the result's wall_time and the stats' wall_time, master_time, columns_time, ...
WALL_TIME = re.compile(rb'"([a-z_]*_time)":[-+0-9.eE]+')
MAX_TIME_LIMIT = 30.0


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(workers=1, queue=2, max_time_limit=MAX_TIME_LIMIT))) as c:
        yield c


def reference_body(data: dict[str, Any]) -> bytes:
    """What the endpoint answered before the fast path: the in-process result, validated as
    PlanResponse and serialised by FastAPI itself (a throw-away app with that response_model)."""
    limit = min(data["options"]["time_limit"], MAX_TIME_LIMIT)
    result = api.work.tasks.json_ready(plan(data, time_limit=limit).to_dict())
    result["time_limit"] = limit
    app = FastAPI()

    @app.get("/reference", response_model=PlanResponse)
    async def reference() -> PlanResponse:
        return PlanResponse.model_validate(result)

    with TestClient(app) as c:
        return c.get("/reference").content


def without_wall_times(body: bytes) -> bytes:
    return WALL_TIME.sub(rb'"\1":0', body)


@pytest.mark.parametrize("name", problems.names())
def test_answer_is_the_in_process_result_byte_for_byte(client: TestClient, name: str) -> None:
    data = problems.load(name)
    response = client.post("/v1/plan", content=json.dumps(data), headers={"content-type": "application/json"})
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "application/json"
    # the result's and its stats' (and an infeasible answer's near miss's and nearest radius's)
    body = json.loads(response.content)
    near = (body["near_miss"] is not None) + (body["nearest_radius"] is not None)
    assert WALL_TIME.findall(response.content).count(b"wall_time") == 2 + near
    assert without_wall_times(response.content) == without_wall_times(reference_body(data))
    assert PlanResponse.model_validate_json(response.content).status == data["expected"]["status"]


def test_plan_task_takes_a_dict_or_the_model() -> None:
    data = problems.load(PRIMARY)
    from planner.model.schema import Problem

    deadline = time.monotonic() + 30
    method, status, body = api.work.tasks.plan_task(data, 30.0, deadline)
    method2, _, body2 = api.work.tasks.plan_task(Problem.model_validate(data), 30.0, deadline)
    assert method == method2 == json.loads(body)["method"] and status == json.loads(body)["status"] == "optimal"
    assert without_wall_times(body) == without_wall_times(body2)
    # no time left: a timeout answer, in the same encoding
    method, status, body = api.work.tasks.plan_task(data, 5.0, time.monotonic())
    result = json.loads(body)
    assert status == "timeout"
    assert result["status"] == "timeout" and result["time_limit"] == 5.0 and method == "auto"


def test_openapi_still_documents_the_model(client: TestClient) -> None:
    op = client.get("/openapi.json").json()["paths"]["/v1/plan"]["post"]
    schema = op["responses"]["200"]["content"]["application/json"]["schema"]
    assert schema["$ref"].endswith("/PlanResponse")
    assert {"422", "503"} <= set(op["responses"])
    assert op["requestBody"]["content"]["application/json"]["schema"]["$ref"].endswith("/Problem")


def test_invalid_body_is_still_a_422_naming_the_field(client: TestClient) -> None:
    data = problems.load(PRIMARY)
    data["hand"]["fingers"][0]["rho"] = 0.5
    response = client.post("/v1/plan", json=data)
    assert response.status_code == 422
    body = response.json()
    assert set(body) == {"detail", "errors"}
    assert body["errors"][0]["field"] == "hand.fingers.0.rho"


def sleepy_plan(problem: Any, time_limit: float, deadline: float) -> Any:
    """A solve that ignores its deadline (runs in the worker process)."""
    time.sleep(60)
    raise AssertionError("not reached")


def worker_pid(c: TestClient) -> int:
    return int(c.portal.call(c.app.state.pool.run, os.getpid, (), 10.0))


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie still answers kill(0): look at its state
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_overrun_answers_timeout_and_the_worker_is_killed_and_replaced(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(api.work.tasks, "plan_task", sleepy_plan)
    # every plan in the heavy lane (a cost of 0 at most is light): its one worker busy, no queue
    with TestClient(create_app(Settings(workers=1, heavy_queue=0, light_max_cost=0, max_time_limit=5))) as c:
        before = worker_pid(c)
        data = problems.load(PRIMARY)
        data["options"]["time_limit"] = 0.3
        t0 = time.monotonic()
        response = c.post("/v1/plan", json=data)
        assert time.monotonic() - t0 < 0.3 + KILL_GRACE_S + 5.0
        assert response.status_code == 200
        result = response.json()
        assert result["status"] == "timeout" and result["grasps"] == [] and "stopped" in result["message"]
        assert result["time_limit"] == 0.3
        monkeypatch.undo()
        until(lambda: c.get("/health").json()["idle"] >= 1, 30, "the worker's replacement")
        after = worker_pid(c)
        assert after != before and not pid_alive(before)
        assert c.post("/v1/plan", json=problems.load(PRIMARY)).json()["status"] == "optimal"


def test_a_full_pool_answers_503_with_retry_after(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(api.work.tasks, "plan_task", sleepy_plan)
    # every plan in the heavy lane (a cost of 0 at most is light): its one worker busy, no queue
    with TestClient(create_app(Settings(workers=1, heavy_queue=0, light_max_cost=0, max_time_limit=5))) as c:
        data = problems.load(PRIMARY)
        data["options"]["time_limit"] = 1.0
        with ThreadPoolExecutor(1) as ex:
            slow = ex.submit(c.post, "/v1/plan", json=data)
            until(lambda: c.get("/health").json()["busy"] >= 1, 10, "the slow plan's start", step=0.02)
            busy = c.post("/v1/plan", json=data)
            assert busy.status_code == 503
            assert busy.headers["retry-after"] == "1"
            assert set(busy.json()) == {"detail", "errors"} and "busy" in busy.json()["detail"]
            assert slow.result(timeout=30).json()["status"] == "timeout"


# --------------------------------------------------------------------------------------------
# the pool itself
# --------------------------------------------------------------------------------------------


def run_pool(scenario: Any, size: int = 1, queue: int = 2) -> None:
    async def main() -> None:
        pool = WorkerPool(size=size, queue=queue)
        await pool.start()
        try:
            await scenario(pool)
        finally:
            await pool.close()

    asyncio.run(main())


def test_pool_compute_maps_full_to_503() -> None:
    async def scenario(pool: WorkerPool) -> None:
        compute = Compute(pool, 5.0, "GRASP_PLANNER_MAX_TIME_LIMIT")
        first = asyncio.create_task(compute(time.sleep, (0.5,), 5.0))
        await until_async(lambda: pool.busy == 1, what="the first call's start")
        with pytest.raises(HTTPException) as err:
            await compute(time.sleep, (0,), 5.0)
        assert err.value.status_code == 503 and err.value.headers == {"Retry-After": "1"}
        await first
        assert await compute(abs, (-3,)) == 3

    run_pool(scenario, size=1, queue=0)


def test_pool_timeout_kills_the_process() -> None:
    async def scenario(pool: WorkerPool) -> None:
        before = await pool.run(os.getpid, (), 10)
        with pytest.raises(TaskTimeout):
            await pool.run(time.sleep, (30,), timeout=0.2)
        assert await pool.run(abs, (-2,), timeout=30) == 2  # waits for the replacement
        assert await pool.run(os.getpid, (), 10) != before
        assert not pid_alive(before)
        assert (pool.busy, pool.waiting, pool.idle) == (0, 0, 1)

    run_pool(scenario)


def test_pool_cancelled_call_keeps_its_worker_until_it_ends() -> None:
    async def scenario(pool: WorkerPool) -> None:
        call = asyncio.create_task(pool.run(time.sleep, (0.4,), 10))
        await until_async(lambda: pool.busy == 1, what="the call's start")
        call.cancel()
        with pytest.raises(asyncio.CancelledError):
            await call
        assert pool.busy == 1 and pool.idle == 0  # still sleeping in the worker
        # the next call waits for it, and gets its own answer, not the cancelled call's
        assert await pool.run(abs, (-7,), 10) == 7
        assert (pool.busy, pool.waiting, pool.idle) == (0, 0, 1)

    run_pool(scenario)


def test_pool_large_values_both_ways() -> None:
    async def scenario(pool: WorkerPool) -> None:
        big = os.urandom(3_000_000)
        assert await pool.run(bytes, (big,), 30) == big
        assert len(await pool.run(bytes, (5_000_000,), 30)) == 5_000_000

    run_pool(scenario)


def test_pool_worker_dying_mid_call_is_an_error_and_replaced() -> None:
    async def scenario(pool: WorkerPool) -> None:
        with pytest.raises(TaskError) as err:
            await pool.run(os._exit, (3,), 10)
        assert err.value.kind == "error" and "died" in err.value.message
        assert await pool.run(abs, (-1,), 30) == 1

    run_pool(scenario)


def test_pool_unpicklable_call_leaves_the_worker_alone() -> None:
    async def scenario(pool: WorkerPool) -> None:
        before = await pool.run(os.getpid, (), 10)
        with pytest.raises(Exception):  # noqa: B017 - pickle's error, whichever it is
            await pool.run(abs, (lambda: 0,), 10)
        assert (pool.busy, pool.idle) == (0, 1)
        assert await pool.run(os.getpid, (), 10) == before

    run_pool(scenario)


def test_pool_task_errors_keep_their_kind() -> None:
    async def scenario(pool: WorkerPool) -> None:
        with pytest.raises(TaskError) as err:
            await pool.run(int, ("x",), 10)
        assert err.value.kind == "value_error"
        with pytest.raises(TaskError) as err:
            await pool.run(os.listdir, ("/no/such/dir",), 10)
        assert err.value.kind == "error" and "FileNotFoundError" in err.value.message

    run_pool(scenario)


def test_pool_queued_calls_are_served_in_order() -> None:
    async def scenario(pool: WorkerPool) -> None:
        finished: list[int] = []

        async def one(i: int) -> None:
            await pool.run(time.sleep, (0.05,), 10)
            finished.append(i)

        first = asyncio.create_task(one(0))
        await until_async(lambda: pool.busy == 1, what="the first call's start")
        rest = [asyncio.create_task(one(i)) for i in (1, 2)]
        await until_async(lambda: pool.waiting == 2, what="two calls queued")
        assert (pool.busy, pool.waiting) == (1, 2)
        with pytest.raises(Overloaded):  # the worker busy, the queue full: refused at once
            await pool.run(abs, (0,), 10)
        await asyncio.gather(first, *rest)
        assert finished == [0, 1, 2]
        assert (pool.busy, pool.waiting) == (0, 0)

    run_pool(scenario, size=1, queue=2)
