"""Convex objects everywhere a user meets an object: problem files, the CLI (solve, verify,
render), the HTTP API (plan, verify, render, its 422s), and sweeps over shape fields."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

import problems
from api.core.config import Settings
from api.web.app import create_app
from planner.batch.runner import read_rows
from planner.check.verify import verify
from planner.cli import main
from planner.solve.plan import plan

SHAPE_PROBLEMS = ["ellipse_two_fingers", "square_flush", "triangle_flush", "hexagon_five_fingers",
                  "prism_three_planes", "card_outline_pinch"]


@pytest.mark.parametrize("name", SHAPE_PROBLEMS)
def test_bundled_shape_problems_are_planned_and_verified(name):
    data = problems.load(name)
    assert data["object"]["shape"] in ("ellipse", "polygon", "prism")
    assert verify(data, data["expected"]["grasp"]).valid
    res = plan(data)
    assert res.status == data["expected"]["status"]
    assert all(g.report.valid for g in res.grasps)


def test_the_triangle_file_has_alphas_one():
    grasp = problems.load("triangle_flush")["expected"]["grasp"]
    assert sorted(f["alpha"][0] for f in grasp["fingers"]) == pytest.approx([1.0, 1.0, 1.0], abs=1e-7)
    assert all(f["ends"][0] is not None for f in grasp["fingers"])  # three line contacts


def test_cli_solves_verifies_and_renders_a_polygon(tmp_path, capsys):
    src = problems.path("square_flush")
    assert main(["solve", str(src)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["status"] == "optimal"
    grasp = result["grasps"][0]
    assert any(c.get("end") == 2 for c in grasp["contacts"])
    gpath = tmp_path / "grasp.json"
    gpath.write_text(json.dumps(grasp))
    capsys.readouterr()
    assert main(["verify", str(src), str(gpath)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["valid"] and {c.get("end") for c in report["contacts"]} == {1, 2}
    svg = tmp_path / "square.svg"
    assert main(["render", str(src), "-o", str(svg)]) == 0
    text = svg.read_text()
    assert 'data-shape="polygon"' in text and "line-contact" in text


def test_http_plans_verifies_renders_and_refuses_bad_shapes():
    with TestClient(create_app(Settings(workers=1, queue=2, max_time_limit=30))) as client:
        data = problems.load("ellipse_two_fingers")
        data.pop("expected")
        r = client.post("/v1/plan", json=data)
        assert r.status_code == 200 and r.json()["status"] == "optimal"
        grasp = r.json()["grasps"][0]
        v = client.post("/v1/verify", json={"problem": data, "grasps": [grasp]})
        assert v.status_code == 200 and v.json()["reports"][0]["valid"]
        svg = client.post("/v1/render", json={"problem": data, "grasps": [grasp]})
        assert svg.status_code == 200 and 'data-shape="ellipse"' in svg.text
        square = problems.load("square_flush")
        square.pop("expected")
        r = client.post("/v1/plan", json=square)
        assert r.status_code == 200
        sq = r.json()["grasps"][0]
        assert any(f.get("ends") for f in sq["fingers"]) and {c.get("end") for c in sq["contacts"]} == {1, 2}
        v = client.post("/v1/verify", json={"problem": square, "grasps": [sq]})
        assert v.json()["reports"][0]["valid"]  # the line contacts' ends survive the round trip
        bad = {**data, "object": {"shape": "polygon", "vertices": [[0, 0], [0, 1], [1, 1], [1, 0]]}}
        r = client.post("/v1/plan", json=bad)
        assert r.status_code == 422 and "object.vertices" in r.text and "clockwise" in r.text
        bad = {**data, "object": {"shape": "ellipse", "center": [0, 0], "semi_axes": [1, -1]}}
        r = client.post("/v1/plan", json=bad)
        assert r.status_code == 422 and "object.semi_axes" in r.text
        bad = {**data, "options": {"method": "milp"}}
        r = client.post("/v1/plan", json=bad)
        assert r.status_code == 422 and "options.method" in r.text


def test_a_sweep_over_shape_fields(tmp_path):
    sweep = {"problem": "square_flush", "options": {"time_limit": 10},
             "axes": [{"field": "object.vertices.2.1", "values": [1.0, 1.2]},
                      {"field": "object.offset.0", "values": [0.0, 0.5]}]}
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(sweep))
    out = tmp_path / "rows.jsonl"
    assert main(["sweep", str(path), "-o", str(out), "--workers", "1"]) == 0
    rows = read_rows(out)
    assert [(r["object.vertices.2.1"], r["object.offset.0"]) for r in rows] == [(1.0, 0.0), (1.0, 0.5), (1.2, 0.0),
                                                                               (1.2, 0.5)]
    assert rows[0]["status"] == "optimal"  # the square itself
    assert rows[1]["status"] == "infeasible"  # moved half its width: the right finger enters it
    ellipse = {"problem": "ellipse_two_fingers", "options": {"time_limit": 10},
               "axes": [{"field": "object.semi_axes.1", "values": [0.6, -1.0, 0.55]}]}
    path.write_text(json.dumps(ellipse))
    assert main(["sweep", str(path), "-o", str(out), "--workers", "1"]) == 0
    rows = read_rows(out)
    assert rows[0]["status"] == "optimal"
    assert rows[1]["error"] and "object.semi_axes" in rows[1]["error"]  # an error row, not a crash
    assert rows[2]["status"] == "infeasible"  # the fingers no longer touch it
