"""Error bodies in the service's own words (issue 30): every 4xx is ``{"detail", "errors"}`` with
one entry naming what was wrong, never pydantic's union branches, model names, the input's repr
or a link to its pages; a JSON boolean is not a number, nor a number a boolean; a malformed
``Host`` is a 400; a client that vanishes mid-answer is one log line."""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError

import problems
from api.core.config import Settings
from api.web.app import create_app
from planner.model.schema import Problem, error_text

#: what pydantic's own messages and paths show and ours must not
LEAKS = ("dict[", "instance of", "errors.pydantic.dev", "input_value", "input_type", "validation error for",
         "discriminator", "valid dictionary", "valid tuple")


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(workers=1, analysis_workers=1, job_workers=1, token="s3cret"))) as c:
        c.headers["Authorization"] = "Bearer s3cret"
        yield c


def entries(response: Any) -> list[dict[str, str]]:
    body = response.json()
    assert set(body) == {"detail", "errors"} and body["errors"], body
    assert body["detail"] == "\n".join(f"{e['field']}: {e['message']}" for e in body["errors"])
    assert not any(leak in response.text for leak in LEAKS), response.text
    return body["errors"]


def problem(**changes: Any) -> dict[str, Any]:
    data = problems.load("primary_2pi3_rho2")
    data.pop("expected", None)
    return {**data, **changes}


@pytest.mark.parametrize(("body", "want"), [
    ({"kind": "plan", "spec": 5}, [("spec", "Input should be a JSON object or a string")]),
    ({"kind": "plan", "spec": {"hand": 3, "object": {"shape": "x"}}},
     [("spec.hand", "Input should be a JSON object"),
      ("spec.object.shape", "Input should be one of 'circle', 'cylinder', 'ellipse', 'elliptic_cylinder', 'polygon', "
                            "'prism'")]),
    ({"kind": "plan", "spec": {"hand": {"fingers": [5]}, "object": {}}},
     [("spec.hand.fingers.0", "Input should be a JSON object"),
      ("spec.object.shape", "Field required (one of 'circle', 'cylinder', 'ellipse', 'elliptic_cylinder', 'polygon', "
                            "'prism')")]),
    ([1], [("body", "Input should be a JSON object")]),
])
def test_a_bad_job_body_is_named_in_json_words(client: TestClient, body: Any, want: list[tuple[str, str]]) -> None:
    response = client.post("/v1/jobs", json=body)
    assert response.status_code == 422
    assert [(e["field"], e["message"]) for e in entries(response)] == want


def test_a_union_of_literals_and_arrays_is_one_rule(client: TestClient) -> None:
    data = problem()
    data["hand"]["fingers"][0]["lengths"] = 5
    response = client.post("/v1/plan", json=data)
    assert response.status_code == 422
    assert entries(response) == [{"field": "hand.fingers.0.lengths",
                                  "message": "Input should be 'geometric', 'fibonacci' or an array"}]


def test_a_validation_error_as_text_shows_no_repr_nor_link() -> None:
    with pytest.raises(ValidationError) as err:
        Problem.model_validate(problem(object={"shape": "circle", "radius": "big", "center": [0, 0]}))
    assert "errors.pydantic.dev" in str(err.value)  # what a str() of it would have sent
    assert error_text(err.value) == "object.radius: Input should be a valid number, unable to parse string as a number"
    assert error_text(ValueError("spec: plain")) == "spec: plain"


@pytest.mark.parametrize(("path", "body", "field"), [
    ("/v1/plan", lambda: problem(object={"shape": "circle", "radius": True, "center": [0.0, 0.0]}), "object.radius"),
    ("/v1/plan", lambda: problem(object={"shape": "circle", "radius": 0.5, "center": [0.0, False]}), "object.center.1"),
    ("/v1/plan", lambda: problem(options={"time_limit": True}), "options.time_limit"),
    ("/v1/kinematics", lambda: {"finger": problem()["hand"]["fingers"][0], "u": [1, True, 0], "v": [0, 0, 0]}, "u.1"),
    ("/v1/primary", lambda: {"finger": {**problem()["hand"]["fingers"][0], "rho": True}}, "finger.rho"),
    ("/v1/family", lambda: {"finger": problem()["hand"]["fingers"][0], "depth": True}, "depth"),
])
def test_a_boolean_is_not_a_number(client: TestClient, path: str, body: Any, field: str) -> None:
    response = client.post(path, json=body())
    assert response.status_code == 422, response.text
    found = entries(response)
    assert {"field": field, "message": f"Input should be a number (got {json.dumps(_at(body(), field))})"} in found


def _at(data: Any, field: str) -> Any:
    for part in field.split("."):
        data = data[int(part)] if isinstance(data, list) else data[part]
    return data


@pytest.mark.parametrize("value", [0, 1, "yes", "true"])
def test_a_number_or_a_string_is_not_a_boolean(client: TestClient, value: Any) -> None:
    response = client.post("/v1/plan", json=problem(options={"near_miss": value}))
    assert response.status_code == 422, response.text
    assert entries(response) == [{"field": "options.near_miss",
                                  "message": f"Input should be a boolean (got {json.dumps(value)})"}]


def test_a_misspelt_field_gets_a_suggestion(client: TestClient) -> None:
    response = client.post("/v1/plan", json=problem(object={"shape": "circle", "radis": 0.5, "center": [0.0, 0.0]},
                                                  expcted=None))
    assert response.status_code == 422, response.text
    found = entries(response)
    assert {"field": "object.radis", "message": "Extra inputs are not permitted (did you mean 'radius'?)"} in found
    assert {"field": "expcted", "message": "Extra inputs are not permitted (did you mean 'expected'?)"} in found
    assert {"field": "object.radius", "message": "Field required"} in found
    response = client.post("/v1/jobs", json={"kind": "catalog", "spec": {"finger": problem()["hand"]["fingers"][0],
                                                                        "phalangs": 3}})
    assert response.status_code == 422, response.text
    assert entries(response) == [{"field": "spec.phalangs",
                                  "message": "Extra inputs are not permitted (did you mean 'phalanges'?)"}]


def test_a_boolean_is_still_a_boolean(client: TestClient) -> None:
    response = client.post("/v1/reachable", json={"finger": problem()["hand"]["fingers"][0], "depth": 2,
                                                  "hull": False})
    assert response.status_code == 200, response.text


def test_401_404_405_name_what_was_wrong(client: TestClient) -> None:
    anonymous = client.get("/v1/methods", headers={"Authorization": ""})
    assert anonymous.status_code == 401 and anonymous.headers["www-authenticate"] == "Bearer"
    assert [e["field"] for e in entries(anonymous)] == ["Authorization"]
    missing = client.get("/v1/nowhere")
    assert missing.status_code == 404 and entries(missing) == [
        {"field": "path", "message": "no endpoint at '/v1/nowhere' (GET /openapi.json lists them)"}]
    unknown = client.get("/v1/problems/nope")
    assert unknown.status_code == 404 and [e["field"] for e in entries(unknown)] == ["name"]
    for method in ("PUT", "PATCH", "DELETE", "POST"):  # a GET path: 405, before the JSON rule's 415
        wrong = client.request(method, "/v1/methods")
        assert wrong.status_code == 405 and wrong.headers["allow"] == "GET", method
        assert entries(wrong) == [{"field": "method", "message": f"'{method}' is not allowed here (allowed: GET)"}]
    not_json = client.post("/v1/plan", content=b"x", headers={"Content-Type": "text/plain"})
    assert not_json.status_code == 415 and [e["field"] for e in entries(not_json)] == ["Content-Type"]


@pytest.fixture(scope="module")
def host_clients() -> Iterator[dict[str, TestClient]]:
    """One app per allowed-hosts setting, shared by the host tests (the rule is the request's)."""
    settings = ("localhost, 127.0.0.1", "*", "localhost, 127.0.0.1, ::1")
    clients = [TestClient(create_app(Settings(workers=1, allowed_hosts=hosts))) for hosts in settings]
    for c in clients:
        c.__enter__()
    try:
        yield dict(zip(settings, clients, strict=True))
    finally:
        for c in clients:
            c.__exit__(None, None, None)


@pytest.mark.parametrize("host", ["127.0.0.1:1@evil.com", "127.0.0.1:8000/x", "a b", "[::1", "127.0.0.1:80:80",
                                  "localhost:http"])
@pytest.mark.parametrize("path", ["/health", "/v1/methods", "/"])
def test_a_malformed_host_is_a_400_everywhere(host_clients: dict[str, TestClient], host: str, path: str) -> None:
    for hosts in ("localhost, 127.0.0.1", "*"):
        response = host_clients[hosts].get(path, headers={"Host": host})
        assert response.status_code == 400, (host, path, hosts)
        assert entries(response) == [{"field": "Host", "message": "not a host name with an optional port"}]


@pytest.mark.parametrize("host", ["127.0.0.1:8000", "localhost", "LOCALHOST:1", "[::1]:8000", "localhost."])
def test_a_well_formed_host_is_served(host_clients: dict[str, TestClient], host: str) -> None:
    response = host_clients["localhost, 127.0.0.1, ::1"].get("/v1/methods", headers={"Host": host})
    assert response.status_code == 200, host


@pytest.mark.parametrize("error", [BrokenPipeError, ConnectionResetError])
def test_a_vanished_client_is_one_log_line(error: type[OSError]) -> None:
    """A client killed mid-answer (kill -9): sending raises; the request's line says so, with no
    traceback, no 500 and nothing for uvicorn to log as an exception."""
    import asyncio
    import logging

    app = create_app(Settings(workers=1))
    records: list[logging.LogRecord] = []
    handler = logging.Handler()
    handler.emit = records.append  # type: ignore[method-assign]
    logger = logging.getLogger("grasp_planner.api")
    logger.addHandler(handler)
    scope = {"type": "http", "asgi": {"version": "3.0", "spec_version": "2.4"}, "http_version": "1.1",
             "method": "GET", "scheme": "http", "path": "/v1/methods", "raw_path": b"/v1/methods", "root_path": "",
             "query_string": b"", "headers": [(b"host", b"127.0.0.1")], "client": ("127.0.0.1", 5),
             "server": ("127.0.0.1", 80)}

    async def receive() -> dict[str, Any]:
        return {"type": "http.request", "body": b"", "more_body": False}

    async def send(message: dict[str, Any]) -> None:
        if message["type"] == "http.response.body":
            raise error(32, "Broken pipe")

    try:
        asyncio.run(app(scope, receive, send))  # returns: nothing propagates to uvicorn
    finally:
        logger.removeHandler(handler)
    assert [r.levelname for r in records] == ["INFO"] and not any(r.exc_info for r in records)
    fields = records[0].fields  # type: ignore[attr-defined]
    assert fields["event"] == "request" and fields["client_gone"] == error.__name__
    assert fields["endpoint"] == "/v1/methods" and fields["status"] == 200
