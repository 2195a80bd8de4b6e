"""The viewer's object form over ``object.free`` (docs/contract.md, free pose):
every key of the region shown and edited, the keys the form does not show kept as they are.

Driven in headless Chromium against a real server, with the harness of tests/browser_harness.py
(its server, browser and page fixtures; what the browser needs is installed there, never
skipped) and test_viewer's helpers.
"""

from __future__ import annotations

import copy
import json
from typing import Any

from test_viewer import PRIMARY, _enter_token, _plan

import problems


def _show_json(page: Any, problem: dict[str, Any]) -> None:
    """The problem typed into the JSON editor: its change refills the object form."""
    page.fill("#problem-json", json.dumps(problem, indent=2))
    page.dispatch_event("#problem-json", "change")


def _edit(page: Any, selector: str, value: str) -> dict[str, Any]:
    """A value typed into an input of the object form and applied: the JSON's object after it."""
    page.fill(selector, value)
    page.dispatch_event(selector, "change")
    return json.loads(page.input_value("#problem-json"))["object"]


def test_page_object_form_keeps_a_free_angle(page: Any) -> None:
    """object.free's every key is in the form (docs/contract.md, free pose): a polygon with a free centre and
    angle fills both, an edit of the centre keeps the angle and every other key of the object as
    the JSON had it, an emptied field removes its key, a negative half-width is refused next to it."""
    _enter_token(page)
    _plan(page, "square_flush")
    problem = json.loads(page.input_value("#problem-json"))
    given = copy.deepcopy(problem["object"])
    problem["object"]["free"] = {"center": 0.05, "angle": 0.1}
    _show_json(page, problem)
    assert page.input_value("#object-free") == "0.05" and page.input_value("#object-free-angle") == "0.1"
    assert page.locator("#object-free-angle").is_visible() and page.locator("#object-free-radius").is_hidden()

    obj = _edit(page, "#object-free", "0.02, 0.03")
    assert obj == {**given, "free": {"center": [0.02, 0.03], "angle": 0.1}}
    page.click("#plan-button")  # planned at the region, nearest first: the given pose is graspable
    page.wait_for_function("document.getElementById('summary-status').textContent === 'optimal'")
    assert json.loads(page.input_value("#problem-json"))["object"]["free"] == {"center": [0.02, 0.03], "angle": 0.1}

    obj = _edit(page, "#object-free", "")
    assert obj == {**given, "free": {"angle": 0.1}}
    obj = _edit(page, "#object-free-angle", "")
    assert "free" not in obj and obj == {k: v for k, v in given.items() if k != "free"}

    page.fill("#object-free-angle", "-0.1")
    page.locator("#object-free-angle").blur()
    err = page.locator("#object-free-angle-error")
    err.wait_for(state="visible")
    assert ">= 0" in err.inner_text()
    assert page.get_attribute("#object-free-angle", "aria-invalid") == "true"
    assert "free" not in json.loads(page.input_value("#problem-json"))["object"]  # nothing written


def test_page_object_form_asks_for_a_free_radius(page: Any) -> None:
    """A circle's free radius typed into the form reaches the JSON beside its free centre and is
    planned; the angle field is not offered for a circle; a new shape keeps the region's keys it has."""
    _enter_token(page)
    _plan(page, PRIMARY)
    page.wait_for_selector("#drawing svg path.finger", state="attached")
    given = problems.load(PRIMARY)["object"]
    assert page.locator("#object-free-radius").is_visible() and page.locator("#object-free-angle").is_hidden()
    assert page.input_value("#object-free-radius") == ""
    obj = _edit(page, "#object-free-radius", "0.01")
    assert obj["free"] == {"radius": 0.01} and obj["radius"] == given["radius"]
    obj = _edit(page, "#object-free", "0.05")
    assert obj["free"] == {"radius": 0.01, "center": 0.05}
    page.click("#plan-button")
    page.wait_for_function("document.getElementById('summary-status').textContent === 'optimal'")
    assert json.loads(page.input_value("#problem-json"))["object"]["free"] == {"radius": 0.01, "center": 0.05}
    page.fill("#object-free-radius", "x")
    page.locator("#object-free-radius").blur()
    page.locator("#object-free-radius-error").wait_for(state="visible")
    assert "not a number" in page.inner_text("#object-free-radius-error")
    # a new shape keeps the keys of the region it has
    page.select_option("#object-shape", "cylinder")
    assert json.loads(page.input_value("#problem-json"))["object"]["free"] == {"center": 0.05, "radius": 0.01}
    assert page.input_value("#object-free-radius") == "0.01"
    page.select_option("#object-shape", "polygon")
    assert json.loads(page.input_value("#problem-json"))["object"]["free"] == {"center": 0.05}
    assert page.input_value("#object-free") == "0.05" and page.input_value("#object-free-angle") == ""


def test_page_plans_a_free_ellipse_angle(page: Any) -> None:
    """A non-round ellipse has an angle (docs/contract.md, free pose) and the methods plan it free:
    the form offers it, and the plan with it is answered (the bundled pose itself, optimal)."""
    _enter_token(page)
    _plan(page, "ellipse_two_fingers")
    page.wait_for_selector('#drawing svg path.object[data-shape="ellipse"]', state="attached")
    assert page.locator("#object-free-angle").is_visible() and page.locator("#object-free-radius").is_hidden()
    obj = _edit(page, "#object-free-angle", "0.1")
    assert obj["free"] == {"angle": 0.1}
    page.click("#plan-button")
    page.wait_for_function("document.getElementById('summary-status').textContent === 'optimal'")
    assert page.locator("#method-error").is_hidden()
    assert json.loads(page.input_value("#problem-json"))["object"]["free"] == {"angle": 0.1}
