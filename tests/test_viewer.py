"""The drawing endpoint and the web viewer (issue 5).

``POST /v1/render`` through the app (in-process, real worker pool), then the page at ``/`` driven
end to end in headless Chromium (Debian's ``chromium`` with the Python ``playwright`` package as
the driver; its own browser download is never used) against the real server of
:func:`api.testing.serve` (the harness: tests/browser_harness.py). What the browser test needs is
installed when missing: Chromium with ``apt-get`` (as root), the ``playwright`` package with pip;
if that fails the test fails and says why, it never skips.

``GRASP_PLANNER_SCREENSHOT=docs/screenshot.png python -m pytest tests/test_viewer.py`` regenerates
the README's screenshot (otherwise the screenshot goes to a temporary directory).
"""

from __future__ import annotations

import copy
import json
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path
from typing import Any, get_args

import browser_harness
import pytest
from browser_harness import TOKEN  # the server, browser and page fixtures: tests/browser_harness.py
from fastapi.testclient import TestClient

import problems
from api.client import PlannerClient, PlannerError
from api.core.config import Settings
from api.testing import Server
from api.web.app import create_app
from planner import plan
from planner.check.verify import verify
from planner.draw.render_batch import STATUS_COLOURS
from planner.model.methods import method_names
from planner.model.schema import Objective

NS = "{http://www.w3.org/2000/svg}"
PRIMARY = "primary_2pi3_rho2"  # one finger, optimal in a few ms
SHOWN = "primary_2pi5"  # the screenshot: three contacts with unequal forces
CYLINDER = "cylinder_five_fingers"
FRICTION = "pinch_friction"  # infeasible at mu = 0, optimal at mu = 0.3 (docs/conventions.md, friction)
STATIC = Path(__file__).resolve().parents[1] / "api" / "web" / "static"


def load(name: str = PRIMARY) -> dict[str, Any]:
    return problems.load(name)


def parse_svg(text: str) -> ET.Element:
    root = ET.fromstring(text)
    assert root.tag == f"{NS}svg"
    return root


def with_class(root: ET.Element, cls: str, tag: str) -> list[ET.Element]:
    return [e for e in root.iter(f"{NS}{tag}") if cls in (e.get("class") or "").split()]


# --------------------------------------------------------------------------------------------
# POST /v1/render through the app
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(workers=1, queue=4, max_time_limit=20))) as c:
        yield c


def test_render_expected_grasp_is_well_formed_svg(client: TestClient) -> None:
    data = load()
    grasp = data["expected"]["grasp"]
    response = client.post("/v1/render", json={"problem": data, "grasps": [grasp]})
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "image/svg+xml"
    root = parse_svg(response.text)
    report = verify(data, grasp)
    assert [p.get("data-finger") for p in with_class(root, "finger", "path")] == ["index"]
    assert len(with_class(root, "contact", "circle")) == len(report.contacts) > 0
    assert len(with_class(root, "force", "path")) == sum(1 for c in report.contacts if c.alpha > 1e-6)
    (circle,) = with_class(root, "object", "circle")
    assert float(circle.get("r")) == pytest.approx(data["object"]["radius"] * float(root.get("data-scale")))


def test_render_a_plan_result_and_no_grasp(client: TestClient) -> None:
    data = load(CYLINDER)
    result = client.post("/v1/plan", json=data).json()
    assert result["status"] == "optimal" and result["grasps"]
    # the result's grasp entries (junctions, contacts, certificate, ...) are accepted as they are
    drawn = client.post("/v1/render", json={"problem": data, "grasps": result["grasps"]})
    assert drawn.status_code == 200, drawn.text
    root = parse_svg(drawn.text)
    contacts = result["grasps"][0]["contacts"]
    assert len(with_class(root, "contact", "circle")) == len(contacts)
    assert len(with_class(root, "force", "path")) == sum(1 for c in contacts if c["alpha"] > 1e-6)
    alone = client.post("/v1/render", json={"problem": data})
    assert alone.status_code == 200
    root = parse_svg(alone.text)
    assert not with_class(root, "contact", "circle") and with_class(root, "object", "circle")


@pytest.mark.parametrize(("body", "field"), [
    ({"problem": {**load(), "hand": {"fingers": [{**load()["hand"]["fingers"][0], "rho": 0.5}]}}},
     "problem.hand.fingers.0.rho"),
    ({"problem": {"hand": {"fingers": []}}}, "problem.hand.fingers"),
    ({"grasps": []}, "problem"),
    ({"problem": load(), "grasps": [{"fingers": []}]}, "grasps.0.fingers"),
    ({"problem": load(), "grasps": [load()["expected"]["grasp"]] * 51}, "grasps"),
    ({"problem": load(), "extra": 1}, "extra"),
])
def test_render_rejects_with_the_field(client: TestClient, body: dict[str, Any], field: str) -> None:
    response = client.post("/v1/render", json=body)
    assert response.status_code == 422, response.text
    data = response.json()
    assert set(data) == {"detail", "errors"}
    assert field in [e["field"] for e in data["errors"]], data


def _rest(data: dict[str, Any]) -> dict[str, Any]:
    return {"fingers": [{"name": f["name"], "u": [0] * f["phalanges"], "v": [0] * f["phalanges"],
                         "alpha": [0] * f["phalanges"]} for f in data["hand"]["fingers"]]}


def test_render_draws_a_frame_of_an_approach(client: TestClient) -> None:
    """``frame`` (docs/contract.md, approach): the one grasp is a state of the motion, captioned by
    whether it keeps clear (planner.check.verify.MOTION_KINDS), not as a grasp."""
    data = load()
    body = {"problem": data, "grasps": [_rest(data)], "frame": {"stage": 0, "stages": 2}}
    drawn = client.post("/v1/render", json=body)
    assert drawn.status_code == 200, drawn.text
    (top,) = [p for p in with_class(parse_svg(drawn.text), "panel", "g") if p.get("data-view") == "top"]
    assert next(t.text for t in top.iter(f"{NS}text") if "title" in (t.get("class") or "")) == "rest: clear"
    assert top.get("data-stage") == "0"


@pytest.mark.parametrize(("frame", "grasps", "field"), [
    ({"stage": 3, "stages": 2}, 1, "frame"),
    ({"stage": 0, "stages": 0}, 1, "frame.stages"),
    ({"stage": -1, "stages": 2}, 1, "frame.stage"),
    ({"stage": 1, "stages": 65}, 1, "frame.stages"),
    ({"stage": True, "stages": 2}, 1, "frame.stage"),
    ({"stage": 1}, 1, "frame.stages"),
    ({"stage": 1, "stages": 2, "s": 0.5}, 1, "frame.s"),
    ("1/2", 1, "frame"),
    ({"stage": 1, "stages": 2}, 2, "frame"),
    ({"stage": 1, "stages": 2}, 0, "frame"),
])
def test_render_rejects_a_bad_frame(client: TestClient, frame: Any, grasps: int, field: str) -> None:
    data = load()
    response = client.post("/v1/render", json={"problem": data, "grasps": [_rest(data)] * grasps, "frame": frame})
    assert response.status_code == 422, response.text
    assert field in [e["field"] for e in response.json()["errors"]], response.json()


def test_render_needs_the_token_and_the_page_does_not() -> None:
    body = {"problem": load(), "grasps": [load()["expected"]["grasp"]]}
    with TestClient(create_app(Settings(token="s3cret", workers=1))) as c:
        missing = c.post("/v1/render", json=body)
        assert missing.status_code == 401 and missing.headers["www-authenticate"] == "Bearer"
        assert "bearer token" in missing.json()["detail"]
        assert c.post("/v1/render", json=body, headers={"Authorization": "Bearer nope"}).status_code == 401
        ok = c.post("/v1/render", json=body, headers={"Authorization": "Bearer s3cret"})
        assert ok.status_code == 200 and ok.headers["content-type"] == "image/svg+xml"
        # the page and its assets are open; only its API calls carry the token
        page = c.get("/")
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        assert 'id="token"' in page.text and '<script type="module" src="/static/app.js">' in page.text
        # the viewer's ES modules, followed from app.js: every one served as JavaScript (a browser
        # refuses a module script of another type) and every file of the folder reached
        seen, todo, code = set(), ["app.js"], ""
        while todo:
            name = todo.pop()
            if name not in seen:
                seen.add(name)
                script = c.get(f"/static/{name}")
                assert script.status_code == 200 and "javascript" in script.headers["content-type"], name
                code += script.text
                todo += re.findall(r'^import \{[^}]*\} from "\./([\w-]+\.js)";$', script.text, re.M)
        assert seen == {p.name for p in STATIC.glob("*.js")} and len(seen) > 1
        assert "Authorization" in code and "/v1/render" in code
        assert c.get("/static/style.css").headers["content-type"].startswith("text/css")
        assert c.get("/static/nothing.js").status_code == 404


def test_the_viewer_has_an_icon() -> None:
    with TestClient(create_app(Settings(token="s3cret", workers=1))) as c:  # open, as the page is
        href = re.search(r'<link rel="icon" href="([^"]+)"', c.get("/").text)
        assert href, "index.html links no icon (the browser then asks /favicon.ico)"
        for path in (href.group(1), "/favicon.ico"):
            icon = c.get(path)
            assert icon.status_code == 200 and icon.headers["content-type"].startswith("image/svg+xml"), path
            assert icon.text.lstrip().startswith("<svg")


def test_render_is_documented(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    op = spec["paths"]["/v1/render"]["post"]
    assert list(op["responses"]["200"]["content"]) == ["image/svg+xml"]
    examples = op["requestBody"]["content"]["application/json"]["examples"]
    assert examples and all(set(e["value"]) == {"problem", "grasps"} for e in examples.values())
    for example in examples.values():
        assert client.post("/v1/render", json=example["value"]).status_code == 200
    assert "/" not in spec["paths"] and not any(p.startswith("/static") for p in spec["paths"])


def test_static_files_are_in_the_package_data() -> None:
    import tomllib

    root = Path(__file__).resolve().parents[1]
    import fnmatch

    config = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "api.web.static" in config["packages"]
    patterns = config["package-data"]["api.web.static"]
    files = {p.name for p in (root / "api" / "web" / "static").iterdir() if p.is_file()}
    assert files >= {"index.html", "app.js", "style.css"}
    assert all(any(fnmatch.fnmatch(name, pat) for pat in patterns) for name in files), (files, patterns)


def _enter_token(page: Any) -> None:
    # without the token the page says so next to the token field
    token_error = page.locator("#token-error")
    token_error.wait_for(state="visible")
    assert "bearer token" in token_error.inner_text()
    page.fill("#token", TOKEN)
    page.click("#load-problem")
    page.wait_for_function("document.querySelectorAll('#problem-select option[value]:not([value=\"\"])').length > 0")
    assert page.locator("#token-error").is_hidden()


def _plan(page: Any, name: str) -> None:
    page.select_option("#problem-select", name)
    page.wait_for_function(f"document.getElementById('problem-json').value.includes('\"{name}\"')")
    page.click("#plan-button")


def test_page_plans_a_bundled_problem_and_draws_it(page: Any, server: Server) -> None:
    _enter_token(page)
    names = page.eval_on_selector_all("#problem-select option", "els => els.map(e => e.value)")
    assert names == problems.names()

    _plan(page, PRIMARY)
    page.wait_for_selector("#drawing svg path.finger", state="attached")
    status = page.inner_text("#status")
    assert status.startswith("optimal") and "1 grasp" in status and "enumeration" in status
    assert page.inner_text("#summary-status") == "optimal"
    assert page.inner_text("#summary-method") == "enumeration"
    # the method choices are the registry's (GET /v1/methods)
    methods = page.eval_on_selector_all("#method option", "els => els.map(e => e.value)")
    assert methods == ["auto", *method_names()]
    objectives = page.eval_on_selector_all("#objective option", "els => els.map(e => e.value)")
    assert objectives == ["", *get_args(Objective)]  # "": the problem's own (nearest with a free centre)
    assert page.inner_text("#summary-certificate").startswith("valid")
    float(page.inner_text("#summary-margin"))  # a number
    assert page.locator("#drawing svg path.finger").count() == 1
    report = plan(load()).grasps[0].report  # deterministic: the grasp the page was sent
    expected_contacts = len(report.contacts)
    assert page.locator("#drawing svg circle.contact").count() == expected_contacts
    assert page.locator("#drawing svg path.force").count() == sum(1 for c in report.contacts if c.alpha > 1e-6)
    assert page.locator("#drawing svg circle.object").count() == 1
    rows = page.locator("table.contacts tbody tr")
    assert rows.count() == expected_contacts
    headers = page.eval_on_selector_all("table.contacts thead th", "els => els.map(e => e.textContent)")
    assert headers == ["Finger", "Phalanx", "Point", "Normal", "Alpha", "Beta", "Gamma"]
    assert [rows.nth(i).locator("td").first.inner_text() for i in range(rows.count())] == ["index"] * expected_contacts

    # the same drawing as the client's, the token sent by both
    with PlannerClient(server.url, token=TOKEN) as planner:
        result = planner.plan(load(), time_limit=10)
        svg = planner.render(load(), [g.model_dump(by_alias=True) for g in result.grasps])
        assert len(with_class(parse_svg(svg), "contact", "circle")) == expected_contacts
        assert "rest: clear" in planner.render(load(), [_rest(load())], frame=(0, 2))  # a state of an approach
    with PlannerClient(server.url) as anonymous, pytest.raises(PlannerError) as err:
        anonymous.render(load())
    assert err.value.status_code == 401

    # friction (docs/conventions.md, friction): the form's mu replaces the JSON's, the forces get a tangential part
    page.select_option("#problem-select", FRICTION)
    page.wait_for_function(f"document.getElementById('problem-json').value.includes('\"{FRICTION}\"')")
    assert page.input_value("#friction") == "0.3" and page.input_value("#load") == ""  # from its options
    frictionless = copy.deepcopy(load(FRICTION))
    del frictionless["expected"]
    frictionless["options"]["friction"] = 0.0  # infeasible as it stands: only the input makes it plannable
    page.fill("#problem-json", json.dumps(frictionless, indent=2))
    page.fill("#friction", "0.3")
    with page.expect_request(lambda r: r.url.endswith("/v1/plan")) as sent:
        page.click("#plan-button")
    options = sent.value.post_data_json["options"]
    assert options["friction"] == 0.3 and "load" not in options
    page.wait_for_selector("#drawing svg path.tangential", state="attached")
    assert page.inner_text("#summary-status") == "optimal"
    assert page.inner_text("#summary-certificate").startswith("valid")
    assert float(page.get_attribute("#summary-quality", "data-epsilon-l1")) > 0
    quality = page.inner_text("#summary-quality")
    assert quality.startswith("ε₁ ") and float(quality.split()[1]) > 0 and "volume" in quality
    assert "load margin" not in quality  # no load
    betas = [float(t) for t in page.eval_on_selector_all("table.contacts tbody td:nth-child(6)",
                                                         "els => els.map(e => e.textContent)")]
    # two contacts per side or one (the planner returns a grasp, not a particular one): each
    # carries +-tan 12 degrees, and the tangential forces cancel
    assert len(betas) >= 2 and all(abs(b) > 0.1 for b in betas) and abs(sum(betas)) < 1e-3


def test_page_shows_the_servers_message_next_to_the_field(page: Any) -> None:
    _enter_token(page)
    _plan(page, PRIMARY)
    page.wait_for_selector("#drawing svg path.finger", state="attached")

    # rho = 0.5: the server's 422 names hand.fingers.0.rho, shown next to the JSON editor
    edited = copy.deepcopy(load())
    edited["hand"]["fingers"][0]["rho"] = 0.5
    del edited["expected"]
    page.fill("#problem-json", json.dumps(edited, indent=2))
    page.click("#plan-button")
    json_error = page.locator("#problem-json-error")
    json_error.wait_for(state="visible")
    text = json_error.inner_text()
    assert "hand.fingers.0.rho" in text and "Input should be greater than 1" in text
    assert page.get_attribute("#problem-json", "aria-invalid") == "true"
    assert "rejected" in page.inner_text("#status")
    assert page.locator("#drawing svg").count() == 0  # the old drawing is gone

    # a bad time limit: the message sits next to the time limit input
    edited["hand"]["fingers"][0]["rho"] = 2.0
    page.fill("#problem-json", json.dumps(edited, indent=2))
    page.fill("#time-limit", "-1")
    page.click("#plan-button")
    page.locator("#time-limit-error").wait_for(state="visible")
    assert page.inner_text("#time-limit-error") == "Input should be greater than 0"
    assert page.get_attribute("#time-limit", "aria-invalid") == "true"
    assert page.locator("#problem-json-error").is_hidden()

    # a vertical load on a circle: the server's 422 (options.load.force.2) sits next to the load input
    page.fill("#time-limit", "10")
    page.fill("#load", "0, 0, 1, 0, 0, 0")
    page.click("#plan-button")
    page.locator("#load-error").wait_for(state="visible")
    assert page.inner_text("#load-error").startswith("force.2: a circle is planar")
    assert page.get_attribute("#load", "aria-invalid") == "true"
    assert page.locator("#time-limit-error").is_hidden() and page.locator("#problem-json-error").is_hidden()

    # a malformed load string is refused in the page: its message, no request
    sent: list[str] = []
    page.on("request", lambda r: sent.append(r.url) if "/v1/plan" in r.url else None)
    page.fill("#load", "1, 2, x")
    page.click("#plan-button")
    page.wait_for_function("document.getElementById('load-error').textContent.includes('six')")
    assert page.inner_text("#load-error") == ("expected six comma-separated numbers fx, fy, fz, mx, my, mz; "
                                              "got 3 values")
    assert page.get_attribute("#load", "aria-invalid") == "true"
    assert "nothing was sent" in page.inner_text("#status")
    page.evaluate("() => fetch('/health')")  # a round trip after the click: a request it sent would be seen
    assert sent == []

    # broken JSON never reaches the server
    page.fill("#load", "")
    page.fill("#problem-json", "{ not json")
    page.click("#plan-button")
    page.locator("#problem-json-error").wait_for(state="visible")
    assert "not valid JSON" in page.inner_text("#problem-json-error")


# --------------------------------------------------------------------------------------------
# the sweep panel: a job over the problem's fields, polled, its map shown (issue 11)
# --------------------------------------------------------------------------------------------


def _sweep_ready(page: Any) -> None:
    """The token typed, the first problem loaded and the sweep's default axes filled in from it."""
    _enter_token(page)
    page.wait_for_function(f"document.getElementById('problem-json').value.includes('\"{PRIMARY}\"')")
    page.wait_for_function("document.getElementById('sweep-field-0').value !== ''")


def _set_axis(page: Any, i: int, field: str | None = None, num: str | None = None) -> None:
    if field is not None:
        page.fill(f"#sweep-field-{i}", field)
    if num is not None:
        page.fill(f"#sweep-num-{i}", num)


def _is_job_post(response: Any) -> bool:
    return response.url.endswith("/v1/jobs") and response.request.method == "POST"


def test_page_sweep_runs_and_shows_its_map(page: Any, server: Server) -> None:
    _sweep_ready(page)
    # the defaults: the object's centre, x then y, +- 2 radii in 11 points each
    obj = load()["object"]
    for i in (0, 1):
        assert page.input_value(f"#sweep-field-{i}") == f"object.center.{i}"
        assert float(page.input_value(f"#sweep-start-{i}")) == pytest.approx(obj["center"][i] - 2 * obj["radius"],
                                                                              rel=1e-5)
        assert float(page.input_value(f"#sweep-stop-{i}")) == pytest.approx(obj["center"][i] + 2 * obj["radius"],
                                                                             rel=1e-5)
        assert page.input_value(f"#sweep-num-{i}") == "11"
    assert page.input_value("#sweep-time-limit") == "2"
    assert page.locator("#sweep-cancel").is_hidden()

    _set_axis(page, 0, num="5")  # 5 x 5: the unmoved centre in the middle
    _set_axis(page, 1, num="5")
    with page.expect_response(_is_job_post) as answered:
        page.click("#sweep-run")
    response = answered.value
    assert response.status == 202
    job_id = response.json()["id"]
    body = response.request.post_data_json
    # the problem being edited goes as an object (not its name), the cheap time limit as an option
    assert body["kind"] == "sweep" and isinstance(body["spec"]["problem"], dict)
    assert body["spec"]["problem"]["name"] == PRIMARY and "expected" not in body["spec"]["problem"]
    assert body["spec"]["options"] == {"time_limit": 2}
    assert [a["field"] for a in body["spec"]["axes"]] == ["object.center.0", "object.center.1"]
    assert [a["linspace"][2] for a in body["spec"]["axes"]] == [5, 5]
    assert response.request.headers["authorization"] == f"Bearer {TOKEN}"

    # polled to the end (with the token), then the map: one cell per grid point, in the sweep panel
    page.wait_for_selector("#sweep-panel #sweep-map svg rect.cell", state="attached")
    cells = page.locator("#sweep-map svg rect.cell")
    assert cells.count() == 25
    points = sorted(int(p) for p in page.eval_on_selector_all(
        "#sweep-map svg rect.cell", "els => els.map(e => e.getAttribute('data-point'))"))
    assert points == list(range(25))
    assert page.locator("#sweep-figure").is_visible()
    assert "object.center.0" in page.inner_text("#sweep-caption") and "5 × 5" in page.inner_text("#sweep-caption")
    assert page.inner_text("#sweep-status") == f"Sweep {job_id} done: 25 points"
    assert page.inner_text("#sweep-progress-text") == "25 / 25 points"
    assert page.get_attribute("#sweep-progress", "value") == "25"
    assert page.locator("#sweep-cancel").is_hidden() and page.locator("#sweep-run").is_enabled()
    assert page.locator("#sweep-error").is_hidden()

    # the map is the server's: every cell's status as the job's rows have it
    with PlannerClient(server.url, token=TOKEN) as planner:
        assert planner.job(job_id).status == "done"
        rows = planner.result(job_id)
    statuses = dict(zip(
        page.eval_on_selector_all("#sweep-map svg rect.cell", "els => els.map(e => e.getAttribute('data-point'))"),
        page.eval_on_selector_all("#sweep-map svg rect.cell", "els => els.map(e => e.getAttribute('data-status'))"),
        strict=True))
    assert statuses == {str(r["point"]): r["status"] for r in rows}
    # the primary circle is grasped at its own centre only (a one-finger fixture): the grid's middle
    assert statuses["12"] == "optimal" and list(statuses.values()).count("optimal") == 1
    # a grasp is coloured by its epsilon_l1 (the colour bar), not by a status swatch
    assert page.get_attribute("#sweep-map svg rect.cell[data-point='12']", "fill") not in STATUS_COLOURS.values()
    assert page.inner_text("#sweep-summary") == "1 optimal, 24 infeasible"
    # each cell says which point it is
    first = page.locator("#sweep-map svg rect.cell[data-point='0'] title").text_content()
    assert first.startswith("object.center.0 = ") and rows[0]["status"] in first

    # one axis: a strip of its points
    page.uncheck("#sweep-axis-1-on")
    assert page.locator("#sweep-field-1").is_disabled()
    _set_axis(page, 0, num="3")
    with page.expect_request(lambda r: r.url.endswith("/v1/jobs") and r.method == "POST") as sent:
        page.click("#sweep-run")
    assert [a["field"] for a in sent.value.post_data_json["spec"]["axes"]] == ["object.center.0"]
    page.wait_for_function("document.querySelectorAll('#sweep-map svg rect.cell').length === 3")
    assert page.inner_text("#sweep-status").endswith("done: 3 points")


def test_page_sweep_shows_the_servers_errors(page: Any, server: Server) -> None:
    _sweep_ready(page)
    _set_axis(page, 1, num="3")

    # num 0: the server's 422 (spec.axes.0) under the first axis, no job
    _set_axis(page, 0, num="0")
    with page.expect_response(_is_job_post) as answered:
        page.click("#sweep-run")
    assert answered.value.status == 422
    axis_error = page.locator("#sweep-axis-0-error")
    axis_error.wait_for(state="visible")
    assert axis_error.inner_text() == ("axis 'object.center.0': linspace needs finite start, stop and num >= 1")
    assert "rejected" in page.inner_text("#sweep-status")
    assert page.locator("#sweep-axis-1-error").is_hidden()
    assert page.locator("#sweep-map svg").count() == 0 and page.locator("#sweep-run").is_enabled()

    # a fractional count: the message names the input (linspace.2 -> Points)
    _set_axis(page, 0, num="2.5")
    page.click("#sweep-run")
    page.wait_for_function("document.getElementById('sweep-num-0').getAttribute('aria-invalid') === 'true'")
    assert "integer" in page.inner_text("#sweep-axis-0-error")

    # a field that is not in the problem: refused at submit (every point would fail), next to its axis
    _set_axis(page, 0, num="3")
    _set_axis(page, 1, field="object.nope")
    with page.expect_response(_is_job_post) as answered:
        page.click("#sweep-run")
    assert answered.value.status == 422
    assert answered.value.json()["errors"][0]["field"] == "spec.axes.1.field"
    field_error = page.locator("#sweep-axis-1-error")
    field_error.wait_for(state="visible")
    assert "object.nope" in field_error.inner_text() and "Extra inputs are not permitted" in field_error.inner_text()
    assert page.locator("#sweep-axis-0-error").is_hidden()
    assert "rejected" in page.inner_text("#sweep-status")
    assert page.locator("#sweep-map svg").count() == 0 and page.locator("#sweep-run").is_enabled()


def test_page_sweep_can_be_cancelled(page: Any, server: Server) -> None:
    _sweep_ready(page)
    _set_axis(page, 0, num="60")
    _set_axis(page, 1, num="60")  # 3600 points: seconds of work, cancelled long before the end
    with page.expect_response(_is_job_post) as answered:
        page.click("#sweep-run")
    job_id = answered.value.json()["id"]
    page.locator("#sweep-cancel").wait_for(state="visible")
    assert page.locator("#sweep-run").is_disabled()
    page.wait_for_function("document.getElementById('sweep-progress-text').textContent.endsWith('/ 3600 points')")
    with page.expect_response(lambda r: r.url.endswith(f"/v1/jobs/{job_id}/cancel")) as cancelled:
        page.click("#sweep-cancel")
    assert cancelled.value.status == 202
    page.wait_for_function("document.getElementById('sweep-status').textContent.includes('cancelled')")
    assert page.inner_text("#sweep-status").startswith(f"Sweep {job_id} cancelled after ")
    assert page.locator("#sweep-cancel").is_hidden() and page.locator("#sweep-run").is_enabled()
    assert page.locator("#sweep-map svg").count() == 0
    with PlannerClient(server.url, token=TOKEN) as planner:
        assert planner.job(job_id).status == "cancelled"


def test_page_screenshot(page: Any, tmp_path: Path) -> None:
    """The README's picture: a planned grasp on the cylinder, its status and contacts."""
    _enter_token(page)
    _plan(page, SHOWN)
    page.wait_for_selector("#drawing svg path.finger", state="attached")
    assert page.inner_text("#status").startswith("optimal")
    assert page.locator("table.contacts tbody tr").count() == 3
    assert page.locator("#drawing svg path.force").count() == 3
    target = Path(os.environ.get("GRASP_PLANNER_SCREENSHOT") or tmp_path / "screenshot.png")
    target.parent.mkdir(parents=True, exist_ok=True)
    page.fill("#token", "")  # keep the token out of the picture (it is a password field anyway)
    page.evaluate("document.activeElement.blur()")
    page.screenshot(path=str(target), full_page=True)
    assert target.stat().st_size > 20_000


def test_missing_browser_fails_and_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    """No Chromium and no way to install it: a failure naming the browser, never a skip."""
    monkeypatch.setattr(browser_harness, "_find_chromium", lambda: None)
    monkeypatch.setattr(os, "geteuid", lambda: 1000)
    with pytest.raises(pytest.fail.Exception, match="needs Chromium and cannot install it"):
        browser_harness.ensure_chromium()


def test_page_edits_the_object_shape_and_its_vertices(page: Any) -> None:
    """The object editor (docs/contract.md, convex objects): a bundled polygon fills it, a new
    shape rewrites the JSON's object and is planned and drawn; a clockwise polygon's 422 sits
    next to the vertices; a vertex line that is no number is caught before anything is sent."""
    _enter_token(page)
    _plan(page, "square_flush")
    page.wait_for_selector('#drawing svg path.object[data-shape="polygon"]', state="attached")
    assert page.input_value("#object-shape") == "polygon"
    assert page.input_value("#object-vertices").splitlines()[0] == "-1, -1"
    assert page.locator("#object-radius").is_hidden() and page.locator("#object-vertices").is_visible()
    page.wait_for_selector("#drawing svg path.line-contact", state="attached")

    # an ellipse in its place: the JSON follows, the plan draws it
    page.select_option("#object-shape", "ellipse")
    assert json.loads(page.input_value("#problem-json"))["object"]["shape"] == "ellipse"
    assert page.locator("#object-semi-axes").is_visible() and page.locator("#object-vertices").is_hidden()
    page.fill("#object-semi-axes", "1, 0.8")
    page.click("#plan-button")
    page.wait_for_selector('#drawing svg path.object[data-shape="ellipse"]', state="attached")
    assert json.loads(page.input_value("#problem-json"))["object"]["semi_axes"] == [1, 0.8]

    # back to a polygon, listed clockwise: the server's 422 names object.vertices, shown there
    page.select_option("#object-shape", "polygon")
    page.fill("#object-vertices", "-1, -1\n-1, 1\n1, 1\n1, -1")
    page.click("#plan-button")
    err = page.locator("#object-vertices-error")
    err.wait_for(state="visible")
    assert "clockwise" in err.inner_text()
    assert page.get_attribute("#object-vertices", "aria-invalid") == "true"

    # a line that is no pair of numbers: refused in the page, next to the vertices, as soon as the
    # field is left, and planning is refused until it is fixed
    page.fill("#object-vertices", "-1, -1\n1, x\n1, 1")
    page.locator("#object-vertices").blur()
    err.wait_for(state="visible")
    assert "line 2" in err.inner_text() and "not a number" in err.inner_text()
    page.click("#plan-button")
    page.wait_for_function("document.getElementById('status').textContent.includes('Fix the object first')")


def test_page_design_shows_the_front_and_draws_a_designs_grasp(page: Any, server: Server) -> None:
    _sweep_ready(page)
    page.click("#design-from-problem")
    spec = json.loads(page.input_value("#design-json"))
    assert [a["field"] for a in spec["axes"]] == ["hand.fingers.*.rho", "hand.fingers.*.phalanges"]
    assert spec["axes"][0]["values"] == [1.96, 2, 2.04] and spec["axes"][1]["values"] == [3, 4, 5]
    assert len(spec["targets"]) == 3 and spec["options"]["tolerance"] == 1e-3
    with page.expect_response(_is_job_post) as answered:
        page.click("#design-run")
    assert answered.value.status == 202 and answered.value.request.post_data_json["kind"] == "design"
    job_id = answered.value.json()["id"]
    page.wait_for_selector("#design-front svg circle.design-point", state="attached")
    assert page.locator("#design-front svg circle.design-point").count() == 9
    assert page.locator("#design-table tbody tr").count() == 9
    assert page.inner_text("#design-status").startswith(f"Design {job_id} done: 9 designs")
    with PlannerClient(server.url, token=TOKEN) as planner:
        designs = planner.result(job_id)
    front = [d["design"] for d in designs if d["pareto"]]
    assert front and page.locator("#design-table tbody tr.front").count() == len(front)
    # rho = 2 (the problem's own finger) covers its primary circle; pick it from the picture
    covering = next(d for d in designs if d["hand.fingers.*.rho"] == 2 and d["coverage"] > 0)
    page.click(f"#design-front svg circle.design-point[data-design='{covering['design']}']")
    assert page.get_attribute(f"#design-table tbody tr[data-design='{covering['design']}']", "aria-selected") == "true"
    assert page.locator("#design-evaluations tbody tr").count() == 3
    page.locator("#design-evaluations tbody button").first.click()
    page.wait_for_selector("#design-grasp svg", state="attached")
    assert f"Design {covering['design']}, target" in page.inner_text("#design-grasp-caption")
    assert page.locator("#design-error").is_hidden()

    # the server's word on a bad spec, shown in the panel
    spec["axes"].append({"field": "hand.nosuch.x", "values": [1]})
    page.fill("#design-json", json.dumps(spec))
    page.click("#design-run")
    page.wait_for_selector("#design-error:not([hidden])")
    assert "spec.axes.2.field" in page.inner_text("#design-error")
    page.fill("#design-json", "{not json")
    page.click("#design-run")
    assert "not valid JSON" in page.inner_text("#design-json-error")


PANEL_TITLE = "#drawing svg g.panel[data-view='top'] text.title"


def test_page_plays_the_approach_stage_by_stage(page: Any) -> None:
    """options.approach from the page: the schedule's panel steps back and forth between the
    stages' ends and plays the motion from rest (each frame drawn by /v1/render, a state of the
    motion captioned by whether it keeps clear, the last one the grasp with its verdict)."""
    _enter_token(page)
    page.check("#approach")
    _plan(page, PRIMARY)
    page.locator("#approach-panel").wait_for(state="visible")
    info = plan(load(), approach=True).grasps[0].approach_info  # deterministic: the page's schedule
    n = info["stages"]
    assert page.inner_text("#approach-status").startswith(f"approach: stage {n} of {n}, s = 1")
    page.click("#approach-back")
    page.wait_for_function(f"document.getElementById('approach-status').textContent.startsWith("
                           f"'approach: stage {n - 1} of {n}, s = 1')")
    page.wait_for_function(f"document.getElementById('drawing-caption').textContent.includes('stage {n - 1} of')")
    assert page.text_content(PANEL_TITLE) == f"stage {n - 1} of {n}: clear"
    for _ in range(n):
        page.click("#approach-back")
    page.wait_for_function("document.getElementById('approach-status').textContent.startsWith('approach: rest')")
    page.click("#approach-play")
    assert page.locator("#approach-pause").is_enabled()
    page.wait_for_function(f"document.getElementById('drawing-caption').textContent.startsWith("
                           f"'approach: stage {n} of {n}, s = 1')", timeout=60_000)
    page.wait_for_function("!document.getElementById('approach-play').disabled")
    assert page.locator("#drawing svg path.finger").count() == 1
    assert page.text_content(PANEL_TITLE).startswith("grasp 1: valid, ")  # the grasp: its forces drawn
    assert page.locator("#drawing svg path.force").count() > 0
    # a plan without the option hides the panel
    page.uncheck("#approach")
    page.click("#plan-button")
    page.wait_for_function("document.getElementById('approach-panel').hidden")


def test_page_plans_a_free_centre_and_shows_a_near_miss(page: Any, server: Server) -> None:
    """The primary circle moved by 1e-3: infeasible at the given pose, its near miss in the
    summary and drawn; with a free centre of 0.05, the grasp 1e-3 away, the region drawn."""
    _enter_token(page)
    _plan(page, PRIMARY)
    page.wait_for_selector("#drawing svg path.finger", state="attached")
    c = problems.load(PRIMARY)["object"]["center"]
    page.fill("#object-center", f"{c[0] + 1e-3}, {c[1]}")
    page.dispatch_event("#object-center", "change")
    page.click("#plan-button")
    page.wait_for_function("document.getElementById('summary-status').textContent === 'infeasible'")
    page.wait_for_selector("#drawing svg .given", state="attached")
    assert page.inner_text("#summary-pose").startswith("near miss 0.001")
    page.fill("#object-free", "0.05")
    page.dispatch_event("#object-free", "change")
    page.click("#plan-button")
    page.wait_for_function("document.getElementById('summary-status').textContent === 'optimal'")
    page.wait_for_selector("#drawing svg path.region", state="attached")
    assert page.inner_text("#summary-pose").startswith("moved by 0.001")
    assert '"free"' in page.input_value("#problem-json")

