"""Convex objects beyond the circle (docs/contract.md, convex objects): the schema's rules, the
sections' geometry against an independent oracle (shapely), the contact rule, and the known
answers (a = b is the circle, the square's load moment, the triangle's alphas, rigid motions and
scaling)."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from pydantic import ValidationError
from shapely import affinity
from shapely.geometry import LineString, Point
from shapely.geometry import Polygon as ShapelyPolygon

from planner.check.verify import verify
from planner.geometry.shapes import EllipseSection, PolygonSection
from planner.instances import regular_polygon
from planner.model.schema import format_validation_error, parse_problem
from planner.solve.plan import plan

W = 2 * math.pi / 3
HAND = {"fingers": [{"name": "f", "rho": 2.0, "omega": W, "phalanges": 3}]}


def _error(obj: dict, **options) -> str:
    with pytest.raises(ValidationError) as info:
        parse_problem({"hand": HAND, "object": obj, **({"options": options} if options else {})})
    return format_validation_error(info.value)


# -- the schema ------------------------------------------------------------------------------


@pytest.mark.parametrize("vertices, words", [
    ([[0, 0], [0, 1], [1, 1], [1, 0]], "clockwise"),
    ([[0, 0], [1, 0], [1, 0], [0, 1]], "repeat"),
    ([[0, 0], [1, 0], [2, 0], [0, 1]], "collinear"),
    ([[0, 0], [1, 0]], "at least 3"),
    ([[math.cos(t), math.sin(t)] for t in np.linspace(0, 2 * math.pi, 66)[:-1]], "at most 64"),
    ([[math.cos(t), math.sin(t)] for t in np.linspace(0, 4 * math.pi, 11)[:-1]], "turns by 4.000 pi"),
])
def test_polygon_rules_name_the_vertices(vertices, words):
    msg = _error({"shape": "polygon", "vertices": vertices})
    assert msg.startswith("object.vertices"), msg
    assert words in msg


@pytest.mark.parametrize("axes", [[1.0, 0.0], [-1.0, 2.0], [0.0, 0.0]])
def test_ellipse_semi_axes_must_be_positive(axes):
    msg = _error({"shape": "ellipse", "center": [0, 0], "semi_axes": axes})
    assert msg.startswith("object.semi_axes"), msg


def test_objects_thinner_than_the_tolerance_are_refused():
    assert _error({"shape": "ellipse", "center": [0, 0], "semi_axes": [1.0, 1e-4]},
                  tolerance=1e-3).startswith("object.semi_axes")
    assert _error({"shape": "polygon", "vertices": [[0, 0], [1, 0], [0.5, 1e-4]]},
                  tolerance=1e-3).startswith("object.vertices")


def test_planar_shapes_refuse_3d_loads_and_prisms_take_them():
    msg = _error({"shape": "polygon", "vertices": [[0, 0], [1, 0], [0, 1]]}, load={"force": [0, 0, 1]})
    assert msg.startswith("options.load.force.2: a polygon is planar")
    parse_problem({"hand": HAND, "object": {"shape": "prism", "vertices": [[0, 0], [1, 0], [0, 1]],
                                            "z_min": -1, "z_max": 1}, "options": {"load": {"force": [0, 0, 1]}}})


def test_methods_that_plan_discs_only_say_so():
    msg = _error({"shape": "polygon", "vertices": [[0, 0], [1, 0], [0, 1]]}, method="milp")
    assert msg.startswith("options.method: milp plans circular sections only, not a polygon")
    assert "enumeration" in msg and "bruteforce" in msg  # the methods that would plan it


def test_placement_turns_about_the_area_centroid_and_moves():
    tri = [[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]]
    base = parse_problem({"hand": HAND, "object": {"shape": "polygon", "vertices": tri}}).object
    moved = parse_problem({"hand": HAND, "object": {"shape": "polygon", "vertices": tri, "angle": 1.0,
                                                     "offset": [2.0, -1.0]}}).object
    assert base.center_c == pytest.approx(1 + 1j)
    assert moved.center_c == pytest.approx(3 + 0j)
    assert moved.size == pytest.approx(base.size)
    assert base.size == pytest.approx(abs(complex(3, 0) - (1 + 1j)))


# -- the sections against shapely ------------------------------------------------------------


def _shapely_ellipse(center: complex, a: float, b: float, angle: float):
    disc = Point(0, 0).buffer(1.0, 2048)  # inscribed polygon: distances within ~1e-6 relative
    return affinity.translate(affinity.rotate(affinity.scale(disc, a, b, origin=(0, 0)), angle, use_radians=True,
                                              origin=(0, 0)), center.real, center.imag)


def _oracle_depth(shape, a: complex, b: complex, n: int = 2001) -> float:
    best = 0.0
    for t in np.linspace(0.0, 1.0, n):
        x = a + t * (b - a)
        p = Point(x.real, x.imag)
        if shape.contains(p):
            best = max(best, shape.exterior.distance(p))
    return best


def _random_polygon(rng) -> np.ndarray:
    pts = [complex(*rng.normal(size=2)) * float(rng.uniform(0.3, 1.5)) for _ in range(int(rng.integers(3, 12)))]
    hull = ShapelyPolygon([(p.real, p.imag) for p in pts]).convex_hull
    coords = list(hull.exterior.coords)[:-1]
    v = np.array([complex(x, y) for x, y in coords])
    return v if hull.exterior.is_ccw else v[::-1]


def test_polygon_depth_and_distance_match_shapely():
    rng = np.random.default_rng(3)
    for _ in range(25):
        v = _random_polygon(rng)
        sec = PolygonSection(v)
        poly = ShapelyPolygon([(z.real, z.imag) for z in v])
        a = rng.normal(size=12) + 1j * rng.normal(size=12)
        b = a + 1.5 * (rng.normal(size=12) + 1j * rng.normal(size=12))
        depth, clear = sec.depth(a, b), sec.clearance(a, b)
        for i in range(12):
            seg = LineString([(a[i].real, a[i].imag), (b[i].real, b[i].imag)])
            oracle = _oracle_depth(poly, a[i], b[i], 801)
            spacing = abs(b[i] - a[i]) / 800
            assert oracle - 1e-12 <= depth[i] <= oracle + spacing  # exact vs a sampled lower bound
            if seg.intersects(poly):
                assert clear[i] == pytest.approx(-depth[i])
            else:
                assert clear[i] == pytest.approx(seg.distance(poly), abs=1e-12)
        p = rng.normal(size=20) + 1j * rng.normal(size=20)
        lower = sec.distance_lower(p)
        exact = np.array([poly.distance(Point(z.real, z.imag)) for z in p])
        assert np.all(lower <= exact + 1e-12)


def test_ellipse_depth_and_distance_match_shapely():
    rng = np.random.default_rng(4)
    for _ in range(6):
        center = complex(*rng.normal(size=2))
        a_, b_ = float(rng.uniform(0.3, 2.0)), float(rng.uniform(0.3, 2.0))
        phi = float(rng.uniform(0, math.pi))
        sec = EllipseSection(center, (a_, b_), phi)
        ell = _shapely_ellipse(center, a_, b_, phi)
        sag = 2.0 * max(a_, b_) * (math.pi / 4096) ** 2  # the inscribed polygon's largest gap
        a = center + 1.5 * (rng.normal(size=15) + 1j * rng.normal(size=15))
        b = a + 2.0 * (rng.normal(size=15) + 1j * rng.normal(size=15))
        depth, clear = sec.depth(a, b), sec.clearance(a, b)
        for i in range(15):
            seg = LineString([(a[i].real, a[i].imag), (b[i].real, b[i].imag)])
            oracle = _oracle_depth(ell, a[i], b[i], 801)
            spacing = abs(b[i] - a[i]) / 800
            assert oracle - sag <= depth[i] <= oracle + spacing + sag
            if not seg.intersects(ell):
                assert clear[i] == pytest.approx(seg.distance(ell), abs=2 * sag)
        p = center + 2 * (rng.normal(size=30) + 1j * rng.normal(size=30))
        exact = np.array([ell.exterior.distance(Point(z.real, z.imag)) for z in p])
        assert np.max(np.abs(sec.point_distance(p) - exact)) <= 2 * sag
        outside = sec.gauge(p) > 1
        assert np.all(sec.distance_lower(p) <= np.where(outside, exact, 0.0) + 2 * sag)


def test_deep_ellipse_cuts_keep_full_precision_near_the_major_axis():
    """The deepest point of a chord across a long ellipse lies on its major axis, where the
    distance's root is near the end of its bracket (it was off by 6 % before the shifted root)."""
    sec = EllipseSection(0.3 + 0.2j, (2.0, 0.7), 0.4)
    a, b = -0.5707075503963086 + 0.08235660792191483j, 3.686793942920634 + 0.5311740703507157j
    t = np.linspace(0.0, 1.0, 200001)
    x = a + t * (b - a)
    dense = np.where(sec.gauge(x) < 1, sec.point_distance(x), 0.0).max()
    assert float(sec.depth(a, b)) == pytest.approx(dense, abs=1e-5)
    assert float(sec.depth(a, b)) <= 0.7


# -- the contact rule --------------------------------------------------------------------------


def test_a_flush_phalanx_is_a_line_contact_clipped_to_the_segment():
    sq = PolygonSection(np.array([-1 - 1j, 1 - 1j, 1 + 1j, -1 + 1j]))
    (t,) = sq.contacts([-1.0 - 0.5j], [-1.0 + 3.0j], 1e-6)  # along the left edge, from y = -0.5 up
    assert t.contact and t.line
    assert t.points == (pytest.approx(-1 - 0.5j), pytest.approx(-1 + 1j))
    assert t.normal == pytest.approx(1.0)  # the force pushes the square to +x
    (v,) = sq.contacts([1.5 - 1.5j], [0.5 - 2.5j], 1e-6)  # a vertex touches a sloping phalanx
    assert not v.contact  # the line through (1.5, -1.5) and (0.5, -2.5) misses (1, -1) by 0.707
    (w,) = sq.contacts([2.0 + 0.0j], [0.0 - 2.0j], 1e-6)  # the line x - y = 2 touches the corner (1, -1)
    assert w.contact and not w.line and w.points[0] == pytest.approx(1 - 1j)
    (x,) = sq.contacts([-1.0 + 1.0000005j], [-1.0 + 3.0j], 1e-6)  # flush, beyond the edge by tol / 2
    assert x.contact and not x.line and x.points[0] == pytest.approx(-1 + 1j)
    (y,) = sq.contacts([-1.0 + 1.00001j], [-1.0 + 3.0j], 1e-6)
    assert not y.contact and y.miss[0] == "foot_outside"


def test_an_ellipse_contact_is_its_support_point():
    e = EllipseSection(0j, (2.0, 1.0), 0.0)
    (t,) = e.contacts([-3.0 + 1.0j], [3.0 + 1.0j], 1e-9)
    assert t.contact and not t.line and t.points[0] == pytest.approx(1j) and t.normal == pytest.approx(-1j)
    (s,) = e.contacts([-3.0 + 0.9j], [3.0 + 0.9j], 1e-9)
    assert s.penetrating and s.depth == pytest.approx(0.1)


# -- known answers -------------------------------------------------------------------------------


def _finger(name: str, base: complex, heading: float, lengths: list[float], curl: str = "cw") -> dict:
    return {"name": name, "rho": 2.0, "omega": W, "phalanges": len(lengths), "lengths": lengths,
            "base": [base.real, base.imag, 0.0], "heading": heading, "curl": curl}


def _square_hand(w: float = 1.0) -> dict:
    """A square of half-width w held by two opposing fingers flush on its left and right edges."""
    return {"hand": {"fingers": [_finger("L", complex(-w, -1.5 * w), math.pi / 2, [3.0 * w]),
                                 _finger("R", complex(w, 1.5 * w), -math.pi / 2, [3.0 * w])]},
            "object": {"shape": "polygon", "vertices": [[-w, -w], [w, -w], [w, w], [-w, w]]}}


@pytest.mark.parametrize("method", ["enumeration", "master", "auto"])
def test_square_balances_with_opposite_application_points(method):
    res = plan({**_square_hand(), "options": {"method": method}})
    assert res.status == "optimal"
    g = res.grasps[0]
    assert g.report.valid
    assert {c.end for c in g.report.contacts} == {1, 2}  # two line contacts, both ends reported
    resultant = {}  # each finger's force acts, in total, at the weighted mean of its ends
    for name in ("L", "R"):
        ends = [c for c in g.report.contacts if c.finger == name]
        total = sum(c.alpha for c in ends)
        assert total == pytest.approx(1.0, abs=1e-8)
        resultant[name] = sum(c.alpha * complex(*c.point[:2]) for c in ends) / total
    assert resultant["L"].imag == pytest.approx(resultant["R"].imag, abs=1e-7)  # opposite each other


@pytest.mark.parametrize("w", [1.0, 0.5])
def test_square_holds_a_load_moment_up_to_two_w(w):
    """Frictionless: the moment 2 w (alphas 1 at +-w, overlaps of length 2 w on one line) is the
    largest the two flush fingers carry; a little more is infeasible, a proof."""
    for mz, want in ((1.999 * w, "optimal"), (2.0 * w, "optimal"), (2.01 * w, "infeasible"), (-1.9 * w, "optimal")):
        res = plan({**_square_hand(w), "options": {"load": {"moment": [0, 0, mz]}}})
        assert res.status == want, (mz, res.message)
        if res.grasps:
            assert res.grasps[0].report.valid


def test_equilateral_triangle_with_three_flush_fingers_has_alphas_one():
    h = math.sqrt(3.0)
    verts = [complex(-1, 0), complex(1, 0), complex(0, h)]
    fingers = []
    for i in range(3):
        a, b = verts[i], verts[(i + 1) % 3]
        d = (b - a) / abs(b - a)
        # the middle 80 % of each edge: fingers overrunning a corner would cross the next one
        fingers.append(_finger(f"f{i}", a + 0.2 * d, math.atan2(d.imag, d.real), [1.6]))
    data = {"hand": {"fingers": fingers}, "object": {"shape": "polygon", "vertices": [[z.real, z.imag] for z in verts]}}
    res = plan(data)
    assert res.status == "optimal"
    g = res.grasps[0]
    assert g.report.valid
    totals = sorted(float(g.candidate.fingers[f"f{i}"][2][0]) for i in range(3))
    assert totals == pytest.approx([1.0, 1.0, 1.0], abs=1e-7)


def _circle_problem() -> dict:
    from planner.instances import single_finger

    return single_finger(5, per_kind=1)[0]


def test_an_ellipse_with_equal_axes_is_the_circle_bit_for_bit():
    data = _circle_problem()
    c, r = data["object"]["center"], data["object"]["radius"]
    as_ellipse = {**data, "object": {"shape": "ellipse", "center": c, "semi_axes": [r, r], "angle": 0.7}}
    for objective in ("feasible", "max_margin", "max_quality"):
        a = plan({**data, "options": {"objective": objective}}).to_dict()
        b = plan({**as_ellipse, "options": {"objective": objective}}).to_dict()
        for res in (a, b):
            res.pop("wall_time")
            res["stats"] = {}
        assert a == b


def _moved(data: dict, shift: complex, turn: float, scale: float = 1.0) -> dict:
    """The whole scene turned by ``turn`` about the origin, scaled by ``scale`` and moved by ``shift``."""
    rot = complex(math.cos(turn), math.sin(turn))

    def m(p: complex) -> complex:
        return p * rot * scale + shift

    out = copy.deepcopy(data)
    for f in out["hand"]["fingers"]:
        b = m(complex(f["base"][0], f["base"][1]))
        f["base"] = [b.real, b.imag, f["base"][2] * scale]
        f["heading"] = f.get("heading", 0.0) + turn
        f["lengths"] = [x * scale for x in f["lengths"]]
    obj = out["object"]
    if obj["shape"] == "polygon":
        obj["vertices"] = [[m(complex(x, y)).real, m(complex(x, y)).imag] for x, y in obj["vertices"]]
    else:
        c = m(complex(*obj["center"]))
        obj["center"] = [c.real, c.imag]
        obj["semi_axes"] = [x * scale for x in obj["semi_axes"]]
        obj["angle"] = obj.get("angle", 0.0) + turn
    opts = out.setdefault("options", {})
    opts["tolerance"] = opts.get("tolerance", 1e-6) * scale
    if "load" in opts:
        fx, fy, _fz = opts["load"].get("force", [0, 0, 0])
        f = complex(fx, fy) * rot
        opts["load"] = {"force": [f.real, f.imag, 0.0],
                        "moment": [0.0, 0.0, opts["load"].get("moment", [0, 0, 0])[2] * scale]}
    return out


@pytest.mark.parametrize("load", [None, {"moment": [0, 0, 1.5]}, {"force": [0.3, -0.2, 0.0]}])
def test_rigid_motions_and_scaling_leave_statuses_and_alphas(load):
    data = _square_hand()
    if load:
        data["options"] = {"load": load}
    base = plan(data)
    for shift, turn, scale in ((0.3 - 2.0j, 0.0, 1.0), (0j, 0.9, 1.0), (1 + 1j, -2.0, 1.0), (0j, 0.4, 3.0),
                               (0.5j, 0.0, 0.25)):
        other = plan(_moved(data, shift, turn, scale))
        assert other.status == base.status
        assert len(other.grasps) == len(base.grasps)
        for g, h in zip(base.grasps, other.grasps, strict=True):
            assert h.report.valid
            for name in ("L", "R"):
                assert h.candidate.fingers[name][2] == pytest.approx(g.candidate.fingers[name][2], abs=1e-9)


def test_the_verifier_checks_line_contact_ends():
    data = _square_hand()
    res = plan(data)
    grasp = res.grasps[0].to_dict()
    assert verify(data, grasp).valid
    no_ends = copy.deepcopy(grasp)
    for f in no_ends["fingers"]:
        f.pop("ends")
    assert "line_ends" in verify(data, no_ends).kinds()
    wrong = copy.deepcopy(grasp)
    f = next(f for f in wrong["fingers"] if f["ends"][0] is not None)
    f["ends"][0][0][0] += 0.25  # the ends no longer sum to the phalanx's alpha
    assert "line_ends" in verify(data, wrong).kinds()
    moved = copy.deepcopy(grasp)  # one finger's whole force at its far end: a couple the square does not balance
    f = moved["fingers"][0]
    (a1, b1, g1), (a2, b2, g2) = f["ends"][0]
    f["ends"][0] = [[0.0, 0.0, 0.0], [a1 + a2, b1 + b2, g1 + g2]] if a1 >= a2 else [[a1 + a2, b1 + b2, g1 + g2],
                                                                                   [0.0, 0.0, 0.0]]
    kinds = verify(data, moved).kinds()
    assert "moment_balance" in kinds


def test_verify_64_vertex_polygon_reports_every_rule():
    verts = regular_polygon(64, 1.0)
    data = {"hand": {"fingers": [_finger("f", complex(1.2, -2.0), math.pi / 2, [1.0, 1.0, 1.0, 1.0])]},
            "object": {"shape": "polygon", "vertices": verts}}
    grasp = {"fingers": [{"name": "f", "u": [1, 1, 1, 1], "v": [0, 1, 1, 0], "alpha": [0.0, 0.0, 0.0, 0.0]}]}
    rep = verify(data, grasp)
    assert rep.min_clearance is not None
    assert not rep.valid  # no force at full modulus


# -- found in review ------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["enumeration", "auto"])
def test_a_prism_takes_axial_friction(method):
    """An axial load on a prism needs gamma, the friction along the axis: the contact model gave
    only a cylinder its e_z direction, and the enumeration claimed a proof of infeasibility."""
    data = _square_hand()
    data["object"] = {"shape": "prism", "vertices": [[-1, -1], [1, -1], [1, 1], [-1, 1]], "z_min": -0.5,
                      "z_max": 0.5}
    data["options"] = {"friction": 0.5, "load": {"force": [0, 0, -0.5]}, "method": method}
    hand_made = {"fingers": [{"name": n, "u": [1], "v": [0], "alpha": [1.0], "tangential": [[0.0, 0.25]],
                              "ends": [[[0.5, 0.0, 0.125], [0.5, 0.0, 0.125]]]} for n in ("L", "R")]}
    assert verify(data, hand_made).valid
    res = plan(data)
    assert res.status == "optimal" and res.grasps[0].report.valid


def test_an_elliptic_cylinder_with_equal_axes_is_the_cylinder():
    import problems

    base = problems.load("cylinder_weight_friction")
    o = base["object"]
    same = {**base, "object": {"shape": "elliptic_cylinder", "center": o["center"], "semi_axes": [o["radius"]] * 2,
                               "z_min": o["z_min"], "z_max": o["z_max"]}}
    assert plan(base).status == plan(same).status == "optimal"


def test_the_reach_prune_keeps_contacts_up_to_the_rules_slack():
    """A polygon contact may lie up to sqrt(5) tol from the phalanx (support vertices within tol of
    the line's support value, projections within tol of its ends): the reach prune used tol."""
    tol, length = 0.01, 0.02
    ax, ay = 1 + 0.9 * tol, 1 + 0.9 * tol + length  # a short phalanx ending just above the corner (1, 1)
    dx, dy = -(ay - 1), (ax - 1)
    yt = 1 + (2 / -dx) * dy
    data = {"hand": {"fingers": [_finger("left", complex(-1.0, -1.5), math.pi / 2, [yt + 2.0]),
                                 _finger("right", complex(ax, ay), -math.pi / 2, [length])]},
            "object": {"shape": "polygon", "vertices": [[-1, -1], [1, -1], [1, 1], [-1, yt]]},
            "options": {"tolerance": tol, "method": "enumeration"}}
    a2 = 2 / (1 + yt)
    left = {"name": "left", "u": [1], "v": [0], "alpha": [1.0], "ends": [[[1 - a2, 0, 0], [a2, 0, 0]]]}
    hand_made = {"fingers": [left, {"name": "right", "u": [1], "v": [0], "alpha": [1.0]}]}
    assert verify(data, hand_made).valid
    assert plan(data).status == "optimal"


def test_the_ellipse_distance_of_a_point_does_not_depend_on_its_batch():
    """EllipseSection.point_distance stops each point's bisection at its own bracket: a point's
    distance is the same bits alone or batched with others (the verifier now checks every
    finger's phalanges in one call; before, a batched point bisected on while others had not
    converged and 318 of these 2,000 distances changed in the last bits)."""
    e = EllipseSection(0.3 + 0.1j, (1.2, 0.8), 0.4)
    rng = np.random.default_rng(0)
    z = (rng.normal(size=2000) + 1j * rng.normal(size=2000)) * 0.8 + 0.3 + 0.1j
    z[:500] = 0.3 + 0.1j + (rng.normal(size=500) * 1e-6 + 1j * rng.normal(size=500) * 0.5)  # near the major axis
    alone = np.array([e.point_distance(np.array([w]))[0] for w in z])
    assert np.array_equal(e.point_distance(z), alone)
