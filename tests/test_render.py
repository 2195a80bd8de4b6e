"""SVG rendering (issue 5): well-formed XML with the expected elements, and the CLI command."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import pytest

import problems
from planner.check.result import Candidate, PlannedGrasp
from planner.check.verify import verify
from planner.cli import main
from planner.draw.render import render_family, render_primary, render_problem, render_reachable
from planner.model.schema import Finger, parse_grasp, parse_problem
from planner.theory import asymptotic_hull, primary_circle

NS = "{http://www.w3.org/2000/svg}"
W3 = 2 * math.pi / 3
G = (1 + math.sqrt(5)) / 2


def parse(svg: str) -> ET.Element:
    assert svg.lstrip().startswith("<svg")
    root = ET.fromstring(svg)
    assert root.tag == f"{NS}svg"
    return root


def classes(el: ET.Element) -> set[str]:
    return set((el.get("class") or "").split())


def find(root: ET.Element, cls: str, tag: str | None = None) -> list[ET.Element]:
    return [e for e in root.iter() if cls in classes(e) and (tag is None or e.tag == f"{NS}{tag}")]


def panels(root: ET.Element, view: str) -> list[ET.Element]:
    return [p for p in find(root, "panel", "g") if p.get("data-view") == view]


def expected(name: str):
    data = problems.load(name)
    return parse_problem(data), data["expected"]["grasp"]


def check_object_circle(root: ET.Element, radius: float) -> None:
    scale = float(root.get("data-scale"))
    circles = find(root, "object", "circle")
    assert circles
    for c in circles:
        assert float(c.get("r")) == pytest.approx(radius * scale, rel=1e-6)


def check_grasp_panel(panel: ET.Element, problem, grasp) -> None:
    """One finger path per finger with an extended phalanx, one marker per verified contact."""
    report = verify(problem, grasp)
    spec = parse_grasp(grasp)
    with_extended = {fc.name for fc in spec.fingers if any(fc.u)}
    paths = find(panel, "finger", "path")
    assert sorted(p.get("data-finger") for p in paths) == sorted(with_extended)
    assert len(find(panel, "contact")) == len(report.contacts)
    assert len(find(panel, "force", "path")) == sum(1 for c in report.contacts if c.alpha > problem.tol)
    verdict = "valid" if report.valid else "INVALID"
    title = next(e for e in panel.iter() if "title" in classes(e)).text
    assert verdict in title
    assert panel.get("data-valid") == ("true" if report.valid else "false")


@pytest.mark.parametrize("name", ["primary_2pi3_rho2", "primary_2pi5", "rhombus_pi2", "selfsimilar_depth2",
                                  "fibonacci_primary"])
def test_circle_problem_with_its_grasp(name):
    problem, grasp = expected(name)
    root = parse(render_problem(problem, [grasp]))
    check_object_circle(root, problem.object.radius)
    (top,) = panels(root, "top")
    check_grasp_panel(top, problem, grasp)
    assert find(root, "contact") and find(root, "force")
    assert find(root, "legend", "g")
    bars = find(root, "scale-bar", "g")
    assert bars and float(bars[0].get("data-length")) > 0
    assert len(find(top, "base")) == len(problem.hand.fingers)
    assert len(find(top, "heading")) == len(problem.hand.fingers)
    legend = find(root, "legend", "g")[0]
    texts = {t.text for t in legend.iter(f"{NS}text")}
    assert {f.name for f in problem.hand.fingers} <= texts


def test_view_box_holds_everything_and_y_points_up():
    problem, grasp = expected("primary_2pi3_rho2")
    root = parse(render_problem(problem, [grasp]))
    w, h = float(root.get("width")), float(root.get("height"))
    assert root.get("viewBox") == f"0 0 {w:.2f} {h:.2f}"
    (top,) = panels(root, "top")
    tx, ty = (float(v) for v in top.get("transform")[len("translate("):-1].split(","))
    frame = find(top, "frame", "rect")[0]
    fw, fh = float(frame.get("width")), float(frame.get("height"))
    assert tx + fw <= w and ty + fh <= h
    for c in find(top, "junction") + find(top, "contact") + find(top, "object", "circle"):
        cx, cy, r = float(c.get("cx")), float(c.get("cy")), float(c.get("r"))
        assert r <= cx <= fw - r and r <= cy <= fh - r
    # the base (0, 0) lies above the circle's centre (y < 0): smaller screen y
    base = find(top, "base")[0]
    obj = find(top, "object", "circle")[0]
    assert float(base.get("y")) < float(obj.get("cy"))
    assert problem.object.center[1] < 0


def test_planned_grasp_spec_and_several_grasps_side_by_side():
    problem, grasp = expected("primary_2pi3_rho2")
    spec = parse_grasp(grasp)
    report = verify(problem, spec)
    fc = spec.fingers[0]
    planned = PlannedGrasp(Candidate({fc.name: (tuple(fc.u), tuple(fc.v), tuple(fc.alpha))}), report, 0.0, sum(fc.u))
    bad = json.loads(json.dumps(grasp))
    bad["fingers"][0]["alpha"] = [1.0, 0.5, 1.0, 0.0][: len(bad["fingers"][0]["alpha"])]
    root = parse(render_problem(problem, [planned, spec, planned.to_dict(), bad]))
    tops = panels(root, "top")
    assert [p.get("data-grasp") for p in tops] == ["0", "1", "2", "3"]
    for p, g in zip(tops, [grasp, grasp, grasp, bad], strict=True):
        check_grasp_panel(p, problem, g)
    assert tops[3].get("data-valid") == "false"
    assert len({p.get("data-scale") for p in tops}) == 1
    check_object_circle(root, problem.object.radius)


def test_contacts_come_from_the_verifier_not_the_input():
    problem, grasp = expected("primary_2pi3_rho2")
    lying = {"fingers": [{**grasp["fingers"][0], "junctions": [[9, 9, 0]] * 5}], "contacts": [{"point": [9, 9, 0]}]}
    assert render_problem(problem, [lying]) == render_problem(problem, [grasp])


def test_no_grasp_draws_the_problem_and_output_is_deterministic():
    problem = parse_problem(problems.load("no_grasp_far_circle"))
    svg = render_problem(problem)
    assert svg == render_problem(problem)
    root = parse(svg)
    assert not find(root, "contact") and not find(root, "force")
    assert len(find(root, "idle", "path")) == len(problem.hand.fingers)
    check_object_circle(root, problem.object.radius)


def test_retracted_phalanges_are_not_drawn():
    problem, grasp = expected("primary_2pi5")  # J = 3: phalanx 2 is retracted
    u = grasp["fingers"][0]["u"]
    assert 0 in u
    root = parse(render_problem(problem, [grasp]))
    (path,) = find(root, "finger", "path")
    assert path.get("d").count("L") == sum(u)  # x_0 then one vertex per extended phalanx


def test_tiny_problem_stays_visible():
    data = problems.load("primary_2pi3_rho2")
    s = 1e-3
    f = data["hand"]["fingers"][0]
    data = {**data, "hand": {"fingers": [{**f, "scale": s}]},
            "object": {**data["object"], "center": [c * s for c in data["object"]["center"]],
                       "radius": data["object"]["radius"] * s},
            "options": {**data["options"], "tolerance": 1e-9}}
    problem = parse_problem(data)
    grasp = data["expected"]["grasp"]
    assert verify(problem, grasp).valid
    root = parse(render_problem(problem, [grasp]))
    check_object_circle(root, problem.object.radius)
    (obj,) = find(root, "object", "circle")
    assert float(obj.get("r")) > 20  # screen units
    big = parse(render_problem(expected("primary_2pi3_rho2")[0], [grasp]))
    assert float(obj.get("r")) == pytest.approx(float(find(big, "object", "circle")[0].get("r")), rel=1e-6)
    assert len(find(root, "contact")) == 4
    assert float(find(root, "scale-bar")[0].get("data-length")) == pytest.approx(1e-4)


def test_cylinder_renders_top_side_and_plane_views():
    problem, grasp = expected("cylinder_five_fingers")
    root = parse(render_problem(problem, [grasp]))
    (top,) = panels(root, "top")
    check_grasp_panel(top, problem, grasp)
    check_object_circle(root, problem.object.radius)
    assert len(panels(root, "side")) == 1
    planes = panels(root, "plane")
    zs = sorted({f.plane_z for f in problem.hand.fingers})
    assert [float(p.get("data-z")) for p in planes] == pytest.approx(zs)
    report = verify(problem, grasp)
    for p in planes:
        z = float(p.get("data-z"))
        names = {f.name for f in problem.hand.fingers if abs(f.plane_z - z) < 1e-9}
        assert {e.get("data-finger") for e in find(p, "plane-finger", "path")} == names
        assert len(find(p, "plane-contact")) == sum(1 for c in report.contacts if c.finger in names)
        (sec,) = find(p, "section", "circle")
        assert float(sec.get("r")) == pytest.approx(problem.object.radius * float(p.get("data-scale")), rel=1e-6)
    side = panels(root, "side")[0]
    assert len(find(side, "side-finger")) == 5 and find(side, "object-side", "rect")


def test_primary_picture():
    problem, _ = expected("primary_2pi3_rho2")
    f = problem.hand.fingers[0]
    pc = primary_circle(f)
    root = parse(render_primary(f))
    assert root.get("data-kind") == "primary"
    check_object_circle(root, pc.radius)
    (panel,) = panels(root, "primary")
    assert len(find(panel, "finger", "path")) == 1
    assert pc.min_phalanges == 3 and len(find(panel, "contact")) == 3  # minimal K: phalanges 1, J = 2, 3
    assert len(find(panel, "prolongation")) == 3
    bad = parse(render_primary(Finger(name="f", rho=3.5, omega=W3, phalanges=4)))  # Theorem 15: rho >= 3
    assert "no primary" in bad.find(f"{NS}title").text


@pytest.mark.parametrize("depth", [0, 1, 3])
def test_family_picture(depth):
    f = Finger(name="f", rho=2.0, omega=W3, phalanges=4)
    root = parse(render_family(f, depth))
    assert len(find(root, "primary", "circle")) == 1
    kids = find(root, "child", "circle")
    assert len(kids) == sum(4**n for n in range(1, depth + 1))
    assert not find(root, "invalid")  # Remark 20: all grasped for omega = 2 pi/3, rho = 2
    assert len(find(root, "parent", "path")) == 1
    scale = float(root.get("data-scale"))
    r0 = primary_circle(f).radius
    for c in kids:
        n = int(c.get("data-depth"))
        assert float(c.get("r")) == pytest.approx(r0 / 2**n * scale, rel=1e-6)
        assert len(c.get("data-prefix").split()) == n
    with pytest.raises(ValueError):
        render_family(Finger(name="f", rho=2.0, omega=W3, phalanges=4, lengths="fibonacci"), 1)


def test_reachable_picture_seed001_figure1():
    f = Finger(name="fib", rho=G + 1, omega=W3, phalanges=3, lengths="fibonacci", scale=G + 1)
    root = parse(render_reachable(f, 6))
    (pts,) = find(root, "points", "path")
    n = int(pts.get("data-points"))
    assert n == pts.get("d").count("M") and 1 < n <= 4**6
    assert int(pts.get("data-total")) == 4**6
    (hull,) = find(root, "hull", "polygon")
    assert int(hull.get("data-vertices")) == len(hull.get("points").split()) == 5
    assert len(find(root, "hull-vertex")) == 5
    assert len(asymptotic_hull(f).vertices) == 5


def test_reachable_downsamples():
    f = Finger(name="g", rho=1.4, omega=1.0, phalanges=3)
    root = parse(render_reachable(f, 9, max_points=5000))
    (pts,) = find(root, "points", "path")
    assert int(pts.get("data-points")) == 5000 == pts.get("d").count("M")
    assert int(pts.get("data-distinct")) > 5000
    assert find(root, "hull", "polygon")


def test_cli_render_writes_svg(tmp_path, capsys):
    out = tmp_path / "out.svg"
    assert main(["render", "cylinder_five_fingers", "-o", str(out)]) == 0
    root = parse(out.read_text())
    assert len(find(root, "finger", "path")) == 5
    # an explicit grasp file and a whole result file
    problem, grasp = expected("primary_2pi3_rho2")
    gfile = tmp_path / "g.json"
    gfile.write_text(json.dumps(grasp))
    assert main(["render", "primary_2pi3_rho2", str(gfile), "-o", str(out)]) == 0
    assert len(panels(parse(out.read_text()), "top")) == 1
    rfile = tmp_path / "r.json"
    rfile.write_text(json.dumps({"status": "optimal", "grasps": [grasp, grasp]}))
    assert main(["render", "primary_2pi3_rho2", str(rfile), "-o", str(out)]) == 0
    assert len(panels(parse(out.read_text()), "top")) == 2
    capsys.readouterr()
    assert main(["render", "no_grasp_far_circle"]) == 0
    assert parse(capsys.readouterr().out).get("data-grasps") == "0"


@pytest.mark.parametrize("args", [["no_such_problem"], ["primary_2pi3_rho2", "missing_grasp.json"],
                                  ["BADJSON"], ["primary_2pi3_rho2", "BADGRASP"]])
def test_cli_render_bad_input_exits_2(tmp_path, capsys, args):
    bad_json = tmp_path / "bad.json"
    bad_json.write_text("{nope")
    bad_grasp = tmp_path / "badgrasp.json"
    bad_grasp.write_text(json.dumps({"fingers": [{"name": "index", "u": [2], "v": [0], "alpha": [0]}]}))
    args = [str(bad_json) if a == "BADJSON" else str(bad_grasp) if a == "BADGRASP" else a for a in args]
    assert main(["render", *args, "-o", str(tmp_path / "o.svg")]) == 2
    assert "grasp-planner:" in capsys.readouterr().err
    assert not (tmp_path / "o.svg").exists()


def test_a_rest_frame_is_captioned_without_force_not_invalid():
    # the viewer's approach frames: controls with every alpha 0 (verify: only "trivial")
    p = parse_problem(problems.load("primary_2pi3_rho2"))
    rest = parse_grasp({"fingers": [{"name": f.name, "u": [0] * f.phalanges, "v": [0] * f.phalanges,
                                     "alpha": [0] * f.phalanges} for f in p.hand.fingers]})
    assert verify(p, rest).kinds() == {"trivial"}
    titles = [t.text for t in ET.fromstring(render_problem(p, [rest])).iter(f"{NS}text")]
    assert any(t and "no grasp force (largest alpha 0 < 1)" in t for t in titles)
    assert not any(t and "INVALID" in t for t in titles)


def test_a_centre_zero_up_to_rounding_is_printed_as_0():
    p = parse_problem(problems.load("hexagon_five_fingers"))
    assert 0 < abs(p.object.center_c) < 1e-15  # the centroid of its vertices, rounded
    sub = next(t.text for t in ET.fromstring(render_problem(p, [])).iter(f"{NS}text")
               if t.get("class") == "subtitle")
    assert "centre (0, 0)" in sub and "e-1" not in sub


def _sweep_rows(xs, eps):
    return [{"point": i, "status": "optimal", "method": "milp", "wall_time": 0.1, "margin": 0.0,
             "epsilon_l1": e, "extended_phalanges": 3, "grasp": None, "error": None, "object.radius": x}
            for i, (x, e) in enumerate(zip(xs, eps, strict=True))]


@pytest.mark.parametrize("eps", [[0.1, 0.4, 0.2, 0.9, 0.3, 0.5, 0.6], [0.25] * 7])
def test_the_sweep_colour_bar_is_the_cells_colour_scale(eps):
    from planner.draw.render_batch import sweep_svg

    root = parse(sweep_svg(_sweep_rows([0.0123456789 * (i + 1) for i in range(7)], eps)))
    cells = {float(c.get("data-point")): c.get("fill") for c in find(root, "cell", "rect")}
    stops = sorted(find(root, "bar-stop", "rect"), key=lambda r: float(r.get("data-value")))
    assert len(stops) == 11
    lo, hi = eps.index(min(eps)), eps.index(max(eps))
    assert stops[0].get("fill") == cells[lo] and stops[-1].get("fill") == cells[hi]
    if min(eps) == max(eps):  # one colour everywhere, as the cells are
        assert {s.get("fill") for s in stops} == set(cells.values())


def test_the_sweep_x_ticks_do_not_overlap():
    from planner.draw.render_batch import sweep_svg

    for n in (3, 7, 14, 40, 120):
        root = parse(sweep_svg(_sweep_rows([0.0123456789 * (i + 1) for i in range(n)], [0.5] * n)))
        ticks = find(root, "x-tick", "text")
        xs = [float(t.get("x")) for t in ticks]
        widest = max(len(t.text) for t in ticks) * 0.6 * 11  # sans-serif: about 0.6 em a glyph
        assert all(b - a >= widest for a, b in zip(xs, xs[1:], strict=False)), (n, xs)
        cells = find(root, "cell", "rect")
        grid = float(cells[-1].get("x")) + float(cells[-1].get("width")) - float(cells[0].get("x"))
        assert 1 <= len(ticks) <= grid / widest + 1


def test_a_line_contact_is_drawn_under_its_finger():
    p, g = expected("card_outline_pinch")
    root = parse(render_problem(p, [parse_grasp(g)]))
    panel = panels(root, "top")[0]
    order = list(panel.iter())
    lines = find(panel, "line-contact", "path")
    assert lines
    for line in lines:
        finger = next(f for f in find(panel, "finger", "path") if f.get("data-finger") == line.get("data-finger"))
        assert order.index(line) < order.index(finger)  # the finger on top: the band is its halo


def _frame_titles(svg: str) -> list[str]:
    return [next(e for e in p.iter() if "title" in classes(e)).text for p in panels(parse(svg), "top")]


def _state(approach_problem, grasp, stage: int, s: float):
    """The hand at ``s`` along stage ``stage`` (1-based) of the grasp's approach, as the viewer
    draws it: every control interpolated, every alpha 0 (motion.js)."""
    before = ({f["name"]: (f["u"], f["v"]) for f in grasp["approach"][stage - 2]["fingers"]} if stage > 1
              else {f["name"]: ([0] * len(f["u"]), [0] * len(f["v"])) for f in grasp["fingers"]})
    after = {f["name"]: (f["u"], f["v"]) for f in grasp["approach"][stage - 1]["fingers"]}
    lerp = lambda a, b: [x + s * (y - x) for x, y in zip(a, b, strict=True)]  # noqa: E731
    return {"fingers": [{"name": n, "u": lerp(before[n][0], after[n][0]), "v": lerp(before[n][1], after[n][1]),
                         "alpha": [0] * len(after[n][0])} for n in after]}


@pytest.mark.parametrize("name", ["primary_2pi3_rho2", "circle_push_sideways", "hexagon_five_fingers"])
def test_an_approach_frame_says_where_the_hand_is_and_the_grasp_keeps_its_verdict(name):
    """A state of the approach drawn as a ``frame`` is captioned by the rules every state keeps
    (planner.check.verify.MOTION_KINDS), not as a grasp: under a load the verifier rejects it
    (force_balance), its caption says it is clear; the last frame, the grasp, keeps its verdict."""
    from planner import plan

    data = problems.load(name)
    del data["expected"]
    grasp = plan(data, approach=True).to_dict()["grasps"][0]
    n = len(grasp["approach"])
    assert n >= 1
    moving = json.loads(json.dumps(data))
    for f in moving["hand"]["fingers"]:
        f["controls"] = "continuous"
    middle = _state(moving, grasp, n, 0.5)
    assert not verify(parse_problem(moving), middle).valid  # no force (with a load: out of balance too)
    assert _frame_titles(render_problem(moving, [middle], frame=(n, n))) == [f"stage {n} of {n}: clear"]
    rest = _state(moving, grasp, 1, 0.0)
    assert _frame_titles(render_problem(moving, [rest], frame=(0, n))) == ["rest: clear"]
    # without frame the same state is judged as a grasp
    assert "stage" not in _frame_titles(render_problem(moving, [middle]))[0]
    (final,) = _frame_titles(render_problem(data, [grasp]))
    assert final.startswith("grasp 1: valid, ") and final.endswith(" contacts")


def test_a_frame_that_enters_the_object_says_so():
    """The grasp's controls on a circle 1.5 times as large: the phalanges are inside it."""
    p, grasp = expected("primary_2pi3_rho2")
    data = p.model_dump(mode="json")
    data["object"]["radius"] *= 1.5
    state = {"fingers": [{**f, "alpha": [0] * len(f["u"])} for f in grasp["fingers"]]}
    assert "penetration" in verify(parse_problem(data), state).kinds()
    svg = render_problem(data, [state], frame=(2, 3))
    assert _frame_titles(svg) == ["stage 2 of 3: penetrates the object"]
    assert panels(parse(svg), "top")[0].get("data-stage") == "2"


@pytest.mark.parametrize("frame", [(3, 2), (0, 0), (-1, 2), (1, 65), (True, 2), (1.0, 2), (1,), "1/2"])
def test_a_bad_frame_is_refused(frame):
    p, grasp = expected("primary_2pi3_rho2")
    with pytest.raises(ValueError, match="frame"):
        render_problem(p, [grasp], frame=frame)
    with pytest.raises(ValueError, match="one grasp"):
        render_problem(p, [grasp, grasp], frame=(1, 2))
