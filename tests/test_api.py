"""The HTTP API against the real app: in-process (Starlette's TestClient runs the lifespan, so the
worker pool is real) and as a uvicorn subprocess on a loopback port (concurrency, 503, logs)."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import httpx
import pytest
from conftest import until
from fastapi.testclient import TestClient

import problems
from api.contract.limits import KILL_GRACE_S, MAX_FAMILY_DEPTH, MAX_REACHABLE_DEPTH
from api.core.config import Settings
from api.testing import serve
from api.web.app import create_app
from planner.check.verify import verify
from planner.geometry.kinematics import junctions_3d
from planner.model.methods import OBJECTIVES, method_names
from planner.model.schema import Finger
from planner.theory import circle_problem, primary_report, reachable_endpoints

NAMES = problems.names()
PRIMARY = "primary_2pi3_rho2"  # single finger, optimal in a few ms


def load(name: str = PRIMARY) -> dict[str, Any]:
    return problems.load(name)


def finger(name: str = PRIMARY) -> dict[str, Any]:
    return load(name)["hand"]["fingers"][0]


def big_problem() -> dict[str, Any]:
    """10 fingers of K = 40 around a circle: at the schema's limits, slow for any backend."""
    fingers = [{"name": f"f{i}", "rho": 1.3, "omega": 2.0 + 0.01 * i, "phalanges": 40,
                "base": [math.cos(i), math.sin(i), 0.0], "heading": 3.0 + i} for i in range(10)]
    return {"name": "big", "hand": {"fingers": fingers},
            "object": {"shape": "circle", "center": [0.0, 0.0], "radius": 0.3, "z": 0.0},
            "options": {"time_limit": 300}}


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(workers=2, queue=4, max_time_limit=30))) as c:
        yield c


def detail(response: httpx.Response) -> str:
    body = response.json()
    assert set(body) == {"detail", "errors"}
    return str(body["detail"])


# --------------------------------------------------------------------------------------------
# every endpoint
# --------------------------------------------------------------------------------------------


def test_health_version_docs(client: TestClient) -> None:
    assert client.get("/health").json() == {"status": "ok", "workers": 2, "idle": 2, "busy": 0, "waiting": 0,
                                         "light": {"workers": 1, "idle": 1, "busy": 0, "waiting": 0},
                                         "analysis": {"workers": 1, "idle": 1, "busy": 0, "waiting": 0},
                                         "jobs": "local"}
    version = client.get("/version").json()
    assert version["name"] == "grasp-planner" and version["api"] == "v1"
    assert client.get("/docs").status_code == 200


def test_openapi_has_examples_and_models(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    operations = [(path, verb, op) for path, item in spec["paths"].items() for verb, op in item.items()]
    assert len(operations) == 19
    for path, verb, op in operations:
        if verb == "post" and not path.endswith("/cancel"):  # cancel has no body
            examples = op["requestBody"]["content"]["application/json"]["examples"]
            assert examples, path
        success = next(code for code in op["responses"] if code.startswith("2"))
        if path == "/v1/render":  # the drawing: image/svg+xml, no JSON model
            assert list(op["responses"][success]["content"]) == ["image/svg+xml"]
        elif path == "/v1/jobs/{job_id}/result":  # JSON, JSON lines, Parquet or SVG
            assert set(op["responses"][success]["content"]) == {
                "application/json", "application/x-ndjson", "application/vnd.apache.parquet", "image/svg+xml"}
        elif verb == "delete":
            assert success == "204"
        elif path == "/metrics":  # the Prometheus text format
            assert list(op["responses"][success]["content"]) == ["text/plain"]
        else:
            ok = op["responses"][success]["content"]["application/json"]["schema"]
            assert "$ref" in ok, f"{verb} {path}: the {success} response has no model"
        if path.startswith("/v1"):
            for code in ("422", "413", "503"):
                assert code in op["responses"], (path, code)
    plan_examples = spec["paths"]["/v1/plan"]["post"]["requestBody"]["content"]["application/json"]["examples"]
    assert set(plan_examples) == set(NAMES)


def test_methods_lists_the_registry(client: TestClient) -> None:
    data = client.get("/v1/methods").json()
    assert [m["name"] for m in data["methods"]] == list(method_names())
    by_name = {m["name"]: m for m in data["methods"]}
    assert by_name["master"]["proves_infeasibility"] and by_name["master"]["solvers"] == ["highs", "scip"]
    assert not by_name["minlp"]["proves_infeasibility"]
    assert by_name["bruteforce"]["max_fingers"] == 1 and by_name["bruteforce"]["max_phalanges"] == 14
    assert "master" in data["auto"]
    # one finger with friction, a load or max_quality: the fallback is the master (the MILP plans none)
    assert "with friction, a load or max_quality: enumeration (master as the fallback)" in data["auto"]
    assert [o["name"] for o in data["objectives"]] == list(OBJECTIVES) and all(o["summary"] for o in data["objectives"])


def test_problems(client: TestClient) -> None:
    rows = client.get("/v1/problems").json()["problems"]
    assert [r["name"] for r in rows] == NAMES
    for r in rows:
        assert r["expected_status"] == (load(r["name"]).get("expected") or {}).get("status")
    one = client.get(f"/v1/problems/{PRIMARY}").json()
    assert one["hand"]["fingers"][0]["rho"] == finger()["rho"]
    missing = client.get("/v1/problems/no_such_problem")
    assert missing.status_code == 404
    assert "no_such_problem" in detail(missing) and PRIMARY in detail(missing)


@pytest.mark.parametrize("name", NAMES)
def test_plan_every_bundled_problem(client: TestClient, name: str) -> None:
    data = load(name)
    response = client.post("/v1/plan", json=data)
    assert response.status_code == 200, response.text
    result = response.json()
    assert result["status"] == data["expected"]["status"], result["message"]
    assert result["time_limit"] == min(data["options"]["time_limit"], 30)
    if result["status"] in ("optimal", "feasible"):
        assert result["grasps"]
    for grasp in result["grasps"]:
        assert grasp["certificate"]["valid"] is True
        assert verify(data, grasp).valid  # independently, in this process


def test_verify(client: TestClient) -> None:
    data = load()
    good = data["expected"]["grasp"]
    bad = copy.deepcopy(good)
    bad["fingers"][0]["alpha"] = [0.5] * len(bad["fingers"][0]["alpha"])
    response = client.post("/v1/verify", json={"problem": data, "grasps": [good, bad]})
    assert response.status_code == 200, response.text
    first, second = response.json()["reports"]
    assert first["valid"] is True and first["violations"] == []
    assert second["valid"] is False
    assert {v["kind"] for v in second["violations"]} >= {"trivial"}
    assert first == json.loads(json.dumps(verify(data, good).to_dict()))
    too_many = client.post("/v1/verify", json={"problem": data, "grasps": [good] * 51})
    assert too_many.status_code == 422 and detail(too_many).startswith("grasps:")


def test_kinematics(client: TestClient) -> None:
    f = finger()
    u, v = [1, 1, 1, 1], [1, 1, 1, 0]
    out = client.post("/v1/kinematics", json={"finger": f, "u": u, "v": v}).json()
    assert out["junctions"] == junctions_3d(Finger.model_validate(f), u, v).tolist()
    assert out["endpoint"] == out["junctions"][-1]
    assert out["self_intersections"] == [] and out["self_intersects"] is False
    # Theorem 13: at rho = 1.5, omega = 2 pi/3 some configurations self-intersect
    f15 = {"name": "f", "rho": 1.5, "omega": 2 * math.pi / 3, "phalanges": 6}
    out = client.post("/v1/kinematics", json={"finger": f15, "u": [0, 0, 1, 1, 1, 1], "v": [0, 0, 0, 1, 1, 0]}).json()
    assert out["self_intersections"] == [[3, 6]] and out["self_intersects"] is True
    short = client.post("/v1/kinematics", json={"finger": f, "u": [1, 1, 1], "v": v})
    assert short.status_code == 422 and detail(short) == "u: needs K = 4 entries, one per phalanx (got 3)"


def test_primary(client: TestClient) -> None:
    f = finger()
    out = client.post("/v1/primary", json={"finger": f}).json()
    assert out == json.loads(json.dumps(primary_report(Finger.model_validate(f))))
    assert out["exists"] and out["grasp"]["fingers"][0]["u"] == [1, 1, 1, 1]
    above = client.post("/v1/primary", json={"finger": {**f, "rho": 3.5}}).json()
    assert above["exists"] is False and above["grasp"] is None and above["threshold_rho"] == pytest.approx(3.0)


def test_family(client: TestClient) -> None:
    f = finger()
    out = client.post("/v1/family", json={"finger": f, "depth": 2}).json()
    assert out["base"]["source"] == "primary" and out["depth"] == 2
    assert out["count"] == len(out["circles"]) == 4 + 16  # Remark 20: every prefix works for rho = 2
    for child in out["circles"]:
        c = child["circle"]
        problem = circle_problem([Finger.model_validate({**f, "phalanges": child["phalanges"]})],
                                 complex(*c["center"]), c["radius"])
        assert verify(problem, child["grasp"]).valid
    base = {k: out["base"][k] for k in ("u", "v", "alpha", "center", "radius")}
    given = client.post("/v1/family", json={"finger": f, "depth": 1, "base": base}).json()
    assert given["base"]["source"] == "request" and given["count"] == 4
    wrong = client.post("/v1/family", json={"finger": f, "depth": 1, "base": {**base, "radius": 1.0}})
    assert wrong.status_code == 422 and detail(wrong).startswith("base: not a valid grasp")
    deep = client.post("/v1/family", json={"finger": f, "depth": MAX_FAMILY_DEPTH + 1})
    assert deep.status_code == 422 and detail(deep).startswith("depth:")
    fib = client.post("/v1/family", json={"finger": {**f, "lengths": "fibonacci"}, "depth": 1})
    assert fib.status_code == 422 and detail(fib).startswith("finger:")
    none = client.post("/v1/family", json={"finger": {**f, "rho": 3.5}, "depth": 1})
    assert none.status_code == 422 and detail(none).startswith("finger: no primary grasp")


def test_reachable(client: TestClient) -> None:
    f = finger()
    out = client.post("/v1/reachable", json={"finger": f, "depth": 4}).json()
    expected = reachable_endpoints(Finger.model_validate(f), 4)
    assert out["count"] == out["returned"] == 256 and not out["truncated"]
    assert out["endpoints"] == [[p.real, p.imag] for p in expected]
    assert len(out["hull"]["vertices"]) == 4  # Lemma 12
    sub = client.post("/v1/reachable", json={"finger": f, "depth": 6, "max_points": 100, "hull": False}).json()
    assert sub["count"] == 4096 and sub["returned"] == 100 and sub["truncated"] and sub["hull"] is None
    deep = client.post("/v1/reachable", json={"finger": f, "depth": MAX_REACHABLE_DEPTH + 1})
    assert deep.status_code == 422 and detail(deep).startswith("depth:")
    explicit = {**f, "lengths": [0.5, 0.25, 0.125, 0.0625]}
    bad = client.post("/v1/reachable", json={"finger": explicit, "depth": 5})
    assert bad.status_code == 422 and "explicit length list" in detail(bad)
    ok = client.post("/v1/reachable", json={"finger": explicit, "depth": 4}).json()
    assert ok["hull"] is None and ok["hull_message"]


# --------------------------------------------------------------------------------------------
# input limits: 413 / 422 naming the field, never 500
# --------------------------------------------------------------------------------------------


def _with(path: str, value: Any) -> dict[str, Any]:
    data = load()
    node: Any = data
    keys = path.split(".")
    for key in keys[:-1]:
        node = node[int(key)] if isinstance(node, list) else node[key]
    node[keys[-1]] = value
    return data


@pytest.mark.parametrize(("path", "value", "message"), [
    ("hand.fingers.0.rho", 0.5, "hand.fingers.0.rho: Input should be greater than 1"),
    ("hand.fingers.0.phalanges", 41, "hand.fingers.0.phalanges: Input should be less than or equal to 40"),
    ("options.time_limit", 301, "options.time_limit: Input should be less than or equal to 300"),
    ("options.time_limit", 0, "options.time_limit: Input should be greater than 0"),
    ("hand.fingers.0.omega", "fast",
     "hand.fingers.0.omega: Input should be a valid number, unable to parse string as a number"),
    ("options.method", "magic",
     "options.method: Input should be 'auto', 'enumeration', 'master', 'milp', 'bruteforce', 'minlp' or 'continuous'"),
])
def test_plan_rejects_with_the_field(client: TestClient, path: str, value: Any, message: str) -> None:
    response = client.post("/v1/plan", json=_with(path, value))
    assert response.status_code == 422
    assert detail(response) == message
    assert response.json()["errors"][0]["field"] == path


def test_too_many_fingers(client: TestClient) -> None:
    data = load()
    data["hand"]["fingers"] = [{**finger(), "name": f"f{i}"} for i in range(11)]
    response = client.post("/v1/plan", json=data)
    assert response.status_code == 422 and detail(response).startswith("hand.fingers: List should have at most 10")


def test_bad_json_missing_body_and_wrong_type(client: TestClient) -> None:
    broken = client.post("/v1/plan", content=b'{"name": ', headers={"content-type": "application/json"})
    assert broken.status_code == 422 and detail(broken).startswith("body: invalid JSON")
    assert client.post("/v1/plan", headers={"content-type": "application/json"}).status_code == 422  # no body
    assert client.post("/v1/plan", json=[1, 2]).status_code == 422
    assert client.post("/v1/verify", json={"problem": load()}).status_code == 422
    nan = client.post("/v1/plan", content=json.dumps(_with("object.radius", float("nan"))).encode(),
                      headers={"content-type": "application/json"})
    assert nan.status_code == 422


def test_body_too_large(client: TestClient) -> None:
    data = load()
    data["description"] = "x" * (300 * 1024)
    response = client.post("/v1/plan", json=data)
    assert response.status_code == 413 and detail(response).startswith("body: larger than the server limit")

    def chunks() -> Iterator[bytes]:  # no Content-Length: the limit is enforced while reading
        yield b'{"name": "'
        for _ in range(300):
            yield b"x" * 1024
        yield b'"}'

    chunked = client.post("/v1/plan", content=chunks(), headers={"content-type": "application/json"})
    assert chunked.status_code == 413


# --------------------------------------------------------------------------------------------
# auth
# --------------------------------------------------------------------------------------------


def test_auth_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GRASP_PLANNER_TOKEN", "s3cret")
    monkeypatch.setenv("GRASP_PLANNER_WORKERS", "1")
    with TestClient(create_app()) as c:
        assert c.get("/health").status_code == 200
        assert c.get("/version").status_code == 200
        for method, path, body in [("GET", "/v1/problems", None), ("GET", f"/v1/problems/{PRIMARY}", None),
                                   ("POST", "/v1/plan", load()), ("POST", "/v1/primary", {"finger": finger()})]:
            missing = c.request(method, path, json=body)
            assert missing.status_code == 401 and missing.headers["www-authenticate"] == "Bearer"
            assert "bearer token" in detail(missing)
            wrong = c.request(method, path, json=body, headers={"Authorization": "Bearer nope"})
            assert wrong.status_code == 401
            ok = c.request(method, path, json=body, headers={"Authorization": "Bearer s3cret"})
            assert ok.status_code == 200, ok.text
        # 401 comes before the body is even read
        huge = c.post("/v1/plan", content=b"x" * 300_000)
        assert huge.status_code == 401
        spec = c.get("/openapi.json").json()
        assert spec["components"]["securitySchemes"]["HTTPBearer"]["scheme"] == "bearer"
        assert "401" in spec["paths"]["/v1/plan"]["post"]["responses"]


def test_settings_from_env(monkeypatch: pytest.MonkeyPatch) -> None:
    def from_env(env: dict[str, str]) -> Settings:
        for name in Settings.model_fields:
            monkeypatch.delenv(f"GRASP_PLANNER_{name.upper()}", raising=False)
        for var, value in env.items():
            monkeypatch.setenv(var, value)
        return Settings.from_env()

    s = from_env({"GRASP_PLANNER_WORKERS": "3", "GRASP_PLANNER_MAX_TIME_LIMIT": "5",
                  "GRASP_PLANNER_QUEUE": "0", "GRASP_PLANNER_TOKEN": "", "GRASP_PLANNER_MAX_BODY": " "})
    assert (s.workers, s.queue, s.max_time_limit, s.token, s.max_body) == (3, 0, 5.0, None, 262144)
    with pytest.raises(ValueError, match="GRASP_PLANNER_WORKERS"):
        from_env({"GRASP_PLANNER_WORKERS": "many"})
    with pytest.raises(ValueError, match="GRASP_PLANNER_MAX_TIME_LIMIT"):
        from_env({"GRASP_PLANNER_MAX_TIME_LIMIT": "1000"})
    with pytest.raises(ValueError, match="GRASP_PLANNER_WORKERS: Input should be a valid integer"):
        from_env({"GRASP_PLANNER_WORKERS": "2.7"})  # was silently 2


# --------------------------------------------------------------------------------------------
# time limits, the pool
# --------------------------------------------------------------------------------------------


@pytest.mark.exclusive  # a wall-clock bound: measured with the machine to itself, after the parallel run
def test_time_limit_is_capped_and_honoured() -> None:
    cap = 0.5
    with TestClient(create_app(Settings(workers=1, queue=0, max_time_limit=cap))) as c:
        t0 = time.monotonic()
        response = c.post("/v1/plan", json=big_problem())
        elapsed = time.monotonic() - t0
        assert response.status_code == 200, response.text
        result = response.json()
        assert result["time_limit"] == cap
        # the limit, the kill grace, and slack for a loaded machine (the issue: "a small margin")
        assert elapsed < cap + KILL_GRACE_S + 2.5, result
        assert result["status"] in ("timeout", "feasible", "infeasible", "optimal")
        # the worker is usable afterwards (replaced if it had to be killed)
        until(lambda: c.get("/health").json()["idle"] >= 1, 30, "the worker's replacement")
        # a quick exact solve, so the 0.5 s cap cannot bite on a loaded machine
        quick = {**load(), "options": {"method": "enumeration"}}
        assert c.post("/v1/plan", json=quick).json()["status"] == "optimal"


# --------------------------------------------------------------------------------------------
# the real server: concurrency, 503, logs
# --------------------------------------------------------------------------------------------


#: measures GET /health latency in its own process (this one's GIL and garbage collector would
#: add their pauses to the server's) until its stdin closes; prints the latencies as JSON
PROBE = """
import json, select, sys, time, httpx
latencies = []
with httpx.Client(base_url=sys.argv[1], timeout=5) as h:
    h.get("/health")
    print("ready", flush=True)
    while not select.select([sys.stdin], [], [], 0.02)[0]:
        t0 = time.perf_counter()
        assert h.get("/health").status_code == 200
        latencies.append(time.perf_counter() - t0)
print(json.dumps(latencies))
"""


@pytest.mark.exclusive  # /health within 100 ms is measured with the machine to itself
def test_concurrent_plans_and_health_latency() -> None:
    """20 concurrent plans: each answers 200 with verified grasps or 503 (Retry-After); /health
    answers within 100 ms all along."""
    data = load("selfsimilar_depth2")
    data["options"] = {**data.get("options", {}), "method": "milp"}  # ~0.3 s a plan: the workers stay busy
    body = json.dumps(data).encode()
    with serve({"GRASP_PLANNER_WORKERS": "2", "GRASP_PLANNER_QUEUE": "4"}) as server:
        probe = subprocess.Popen([sys.executable, "-c", PROBE, server.url], stdin=subprocess.PIPE,
                                 stdout=subprocess.PIPE, text=True)
        assert probe.stdout is not None and probe.stdin is not None
        assert probe.stdout.readline().strip() == "ready"
        with httpx.Client(base_url=server.url, timeout=60, limits=httpx.Limits(max_connections=40)) as shared:
            def one(_i: int) -> httpx.Response:
                return shared.post("/v1/plan", content=body, headers={"content-type": "application/json"})

            with ThreadPoolExecutor(20) as ex:
                responses = list(ex.map(one, range(20)))
        out, _ = probe.communicate("stop\n", timeout=30)
        latencies = json.loads(out.strip().splitlines()[-1])
        codes = [r.status_code for r in responses]
        assert set(codes) <= {200, 503}, codes
        assert codes.count(200) >= 2
        for r in responses:
            if r.status_code == 503:
                assert int(r.headers["retry-after"]) >= 1
            else:
                result = r.json()
                assert result["status"] == "optimal"
                assert all(verify(data, g).valid for g in result["grasps"])
        assert len(latencies) >= 5
        assert max(latencies) < 0.1, sorted(latencies)[-5:]

        # one JSON log line per request, with endpoint, status, planner method and wall time
        lines = [json.loads(line) for line in server.log_lines() if line.startswith("{")]
        plans = [entry for entry in lines if entry.get("event") == "request" and entry["endpoint"] == "/v1/plan"]
        assert len(plans) == 20
        assert {e["status"] for e in plans} == set(codes)
        assert all(e["planner_method"] == "milp" for e in plans if e["status"] == 200)
        assert all(isinstance(e["wall_time"], float) for e in plans)


def test_docs_are_served_without_a_cdn(client: TestClient) -> None:
    page = client.get("/docs")
    assert page.status_code == 200
    assert "cdn." not in page.text and "/docs-assets/swagger-ui-bundle.js" in page.text
    assert client.get("/docs-assets/swagger-ui-bundle.js").status_code == 200
    assert client.get("/docs-assets/swagger-ui.css").status_code == 200


def test_a_body_that_is_not_json_is_a_415_naming_the_media_type(client: TestClient) -> None:
    for media in ("text/plain", "application/x-www-form-urlencoded"):
        r = client.post("/v1/plan", content=json.dumps(load()), headers={"Content-Type": media})
        assert r.status_code == 415, r.text
        assert "Content-Type: application/json" in r.json()["detail"] and media in r.json()["detail"]
    ok = client.post("/v1/plan", content=json.dumps(load()),
                     headers={"Content-Type": "application/json; charset=utf-8"})
    assert ok.status_code == 200


def test_error_fields_are_the_json_keys(client: TestClient) -> None:
    data = load()
    data["object"]["radius"] = -1.0
    r = client.post("/v1/plan", json=data)
    assert r.status_code == 422 and [e["field"] for e in r.json()["errors"]] == ["object.radius"]


def test_operation_ids_read_as_verbs_and_every_operation_has_a_tag() -> None:
    """A client generated from /openapi.json gets plan(), verify(), list_problems(), ... (issue 11),
    not post_plan_v1_plan_post."""
    ops = [op for path in create_app(Settings()).openapi()["paths"].values() for op in path.values()]
    ids = [op["operationId"] for op in ops]
    assert len(ids) == len(set(ids))
    assert {"plan", "verify", "render", "list_problems", "get_problem", "list_methods", "health"} <= set(ids)
    assert all("_v1_" not in i and not i.endswith(("_post", "_get")) for i in ids)
    assert all(op.get("tags") for op in ops)


def test_security_headers_and_head_health(client: TestClient) -> None:
    """Every response says nosniff; SVG drawings run and load nothing; pages are never framed;
    HEAD /health answers (issue 18, item 5)."""
    health = client.head("/health")
    assert health.status_code == 200 and health.headers["x-content-type-options"] == "nosniff"
    data = {k: v for k, v in load().items() if k != "expected"}
    svg = client.post("/v1/render", json={"problem": data, "grasps": []})
    assert svg.status_code == 200
    assert "default-src 'none'" in svg.headers["content-security-policy"]
    page = client.get("/")
    assert page.headers["content-security-policy"] == "frame-ancestors 'none'"
    bad = client.post("/v1/plan", json={**data, "name": "a\x1bb"})
    assert bad.status_code == 422 and bad.json()["errors"][0]["field"] == "name"
