"""api.client.PlannerClient against the real service (uvicorn on a loopback port), with auth."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

import problems
from api.client import PlannerClient, PlannerError, Unreachable
from api.contract.models import FamilyResponse, PlanResponse, PrimaryResponse, ReachableResponse
from api.testing import Server, free_port, serve
from planner.check.verify import verify
from planner.model.schema import Finger, Problem

TOKEN = "test-token"
PRIMARY = "primary_2pi3_rho2"


@pytest.fixture(scope="module")
def server() -> Iterator[Server]:
    with serve({"GRASP_PLANNER_TOKEN": TOKEN, "GRASP_PLANNER_WORKERS": "1", "GRASP_PLANNER_MAX_TIME_LIMIT": "20"}) as s:
        yield s


@pytest.fixture()
def client(server: Server) -> Iterator[PlannerClient]:
    with PlannerClient(server.url, token=TOKEN, timeout=60) as c:
        yield c


def test_open_endpoints_without_token(server: Server) -> None:
    with PlannerClient(server.url) as anonymous:
        assert anonymous.health().status == "ok"
        assert anonymous.version().name == "grasp-planner"
        with pytest.raises(PlannerError) as err:
            anonymous.problems()
        assert err.value.status_code == 401 and "bearer token" in err.value.message
    with PlannerClient(server.url, token="wrong") as wrong, pytest.raises(PlannerError) as err:
        wrong.plan(problems.load(PRIMARY))
    assert err.value.status_code == 401


def test_problems_and_plan(client: PlannerClient) -> None:
    names = [p.name for p in client.problems()]
    assert names == problems.names()
    problem = client.problem(PRIMARY)
    assert isinstance(problem, Problem)
    result = client.plan(problem, time_limit=10, objective="min_phalanges")
    assert isinstance(result, PlanResponse)
    assert result.status == "optimal" and result.time_limit == 10
    grasp = result.grasps[0]
    assert grasp.certificate.valid
    assert verify(problem, grasp.model_dump(by_alias=True)).valid
    capped = client.plan(problems.load(PRIMARY), time_limit=300)  # a plain dict works too
    assert capped.time_limit == 20  # GRASP_PLANNER_MAX_TIME_LIMIT
    reports = client.verify(problem, [grasp.model_dump(), problems.load(PRIMARY)["expected"]["grasp"]])
    assert [r.valid for r in reports] == [True, True]
    # with the approach: the schedule comes back typed, and the server certifies it again
    moved = client.plan(problem, time_limit=10, approach=True).grasps[0]
    assert moved.approach_info is not None and moved.approach_info.certified and moved.approach
    again = client.verify(problem, [moved.model_dump()])[0]
    assert again.valid and again.approach is not None and again.approach.certified


def test_theory_endpoints(client: PlannerClient) -> None:
    finger = client.problem(PRIMARY).hand.fingers[0]
    assert isinstance(finger, Finger)
    kin = client.kinematics(finger, [1, 1, 1, 1], [1, 1, 1, 0])
    assert len(kin.junctions) == 5 and not kin.self_intersects
    primary = client.primary(finger)
    assert isinstance(primary, PrimaryResponse) and primary.exists and primary.J == 2
    assert primary.grasp is not None and primary.circle is not None
    family = client.family(finger, depth=1)
    assert isinstance(family, FamilyResponse) and family.count == 4
    base = {"u": family.base.u, "v": family.base.v, "alpha": family.base.alpha,
            "center": list(family.base.center), "radius": family.base.radius}
    assert client.family(finger.model_dump(), depth=1, base=base, tolerance=1e-6).base.source == "request"
    reach = client.reachable(finger, depth=5, max_points=64)
    assert isinstance(reach, ReachableResponse) and reach.count == 1024 and reach.returned == 64
    assert reach.hull is not None and len(reach.hull.vertices) == 4


def test_errors_carry_the_server_message(client: PlannerClient) -> None:
    with pytest.raises(PlannerError) as err:
        client.problem("no_such_problem")
    assert err.value.status_code == 404 and "unknown problem" in err.value.message
    bad = problems.load(PRIMARY)
    bad["hand"]["fingers"][0]["rho"] = 0.5
    with pytest.raises(PlannerError) as err:
        client.plan(bad)
    assert err.value.status_code == 422
    assert err.value.message == "hand.fingers.0.rho: Input should be greater than 1"
    assert err.value.errors == [{"field": "hand.fingers.0.rho", "message": "Input should be greater than 1"}]
    assert "HTTP 422" in str(err.value)
    with pytest.raises(PlannerError) as err:
        client.reachable(client.problem(PRIMARY).hand.fingers[0], depth=13)
    assert err.value.status_code == 422 and err.value.message.startswith("depth:")


def test_a_server_that_is_not_there_is_unreachable_not_a_transport_error() -> None:
    url = f"http://127.0.0.1:{free_port()}"
    with PlannerClient(url) as client, pytest.raises(Unreachable) as err:
        client.health()
    assert err.value.url == url and "is `grasp-planner serve` running there?" in str(err.value)
    assert isinstance(err.value, ConnectionError) and "ConnectError" in err.value.reason
