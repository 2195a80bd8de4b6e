"""Free pose (docs/contract.md, free pose): the planner decides where the object must be.

The answers are checked against independent constructions: one finger, load-free and
frictionless, the nearest graspable centre from the finger's catalog (planner.solve.catalog:
its circle rows of the radius and its family intervals); with friction, every pair of tangent
phalanges of every one of the 4^K patterns, each pose decided by the brute-force method."""

from __future__ import annotations

import copy
import itertools
import json
import math
import random

import numpy as np
import pytest
from pydantic import ValidationError

import problems
from planner import plan, verify
from planner.geometry.kinematics import junctions
from planner.model.schema import Finger, parse_problem
from planner.solve.catalog import catalog

TOL = 1e-6


def _finger(rng: random.Random, k: int) -> dict:
    return {"name": "f", "rho": rng.uniform(1.3, 3.0), "omega": rng.uniform(math.pi / 4, 3 * math.pi / 4),
            "phalanges": k}


def _finger_with_circles(rng: random.Random, k: int) -> tuple[dict, list[dict], list[dict]]:
    """A random finger whose catalog has circle rows (drawn again until it has), its rows and circles."""
    while True:
        finger = _finger(rng, k)
        rows = catalog(finger, k)
        circles = [r for r in rows if r["kind"] == "circle"]
        if circles:
            return finger, rows, circles


def _problem(finger: dict, center: complex, radius: float, half: float, **options) -> dict:
    return {"name": "free", "hand": {"fingers": [finger]},
            "object": {"shape": "circle", "center": [center.real, center.imag], "radius": radius,
                       "free": {"center": half}},
            "options": {"time_limit": 60, **options}}


def _in_box(c: complex, lo: complex, hi: complex) -> bool:
    return lo.real - TOL <= c.real <= hi.real + TOL and lo.imag - TOL <= c.imag <= hi.imag + TOL


def _nearest_on_segment_in_box(a: complex, b: complex, target: complex, lo: complex, hi: complex) -> float | None:
    """The distance from target to the part of segment ab inside the box (None: it misses it)."""
    d = b - a
    t0, t1 = 0.0, 1.0
    for p0, dp, low, high in ((a.real, d.real, lo.real - TOL, hi.real + TOL), (a.imag, d.imag, lo.imag - TOL,
                                                                                 hi.imag + TOL)):
        if abs(dp) < 1e-300:
            if not low <= p0 <= high:
                return None
            continue
        s0, s1 = sorted(((low - p0) / dp, (high - p0) / dp))
        t0, t1 = max(t0, s0), min(t1, s1)
    if t0 > t1:
        return None
    L2 = abs(d) ** 2
    t = 0.0 if L2 == 0 else ((target - a) * d.conjugate()).real / L2
    t = min(max(t, t0), t1)
    return abs(a + t * d - target)


def _catalog_nearest(rows: list[dict], radius: float, target: complex, half: float) -> float | None:
    return _catalog_nearest_in(rows, radius, radius, target, half)


def _catalog_nearest_in(rows: list[dict], r_lo: float, r_hi: float, target: complex, half: float) -> float | None:
    """The nearest centre in the box of the catalog's rows of a radius in ``[r_lo, r_hi]``."""
    lo, hi = target - complex(half, half), target + complex(half, half)
    best = None
    for r in rows:
        if not r_lo - TOL <= r["radius"] <= r_hi + TOL:
            continue
        c = complex(r["center_x"], r["center_y"])
        if r["kind"] == "circle":
            d = abs(c - target) if _in_box(c, lo, hi) else None
        else:
            d = _nearest_on_segment_in_box(c, complex(r["center_x2"], r["center_y2"]), target, lo, hi)
        if d is not None and (best is None or d < best):
            best = d
    return best


def _check_grasps(problem: dict, result) -> None:
    for g in result.grasps:
        gd = g.to_dict()
        assert gd["object"] is not None and gd["pose_distance"] >= 0
        assert verify(problem, gd).valid


def _assert_nearest(problem: dict, res, best: float | None, check=None) -> None:
    """The answer is the oracle's: ``infeasible`` when no pose of the region holds a grasp, else
    ``optimal`` at the nearest one's distance, its grasps checked (``check``, by default
    :func:`_check_grasps`)."""
    if best is None:
        assert res.status == "infeasible", res.message
    else:
        assert res.status == "optimal", res.message
        assert res.grasps[0].candidate.pose_distance == pytest.approx(best, abs=1e-6)
        (check or _check_grasps)(problem, res)


@pytest.mark.parametrize("seed", range(6))
def test_one_finger_nearest_centre_equals_the_catalogs(seed):
    """A circle row of a random finger's catalog, the given centre moved off it by 0.3 R, the
    region half-width R: the planner's nearest pose is the catalog's nearest graspable centre."""
    rng = random.Random(seed)
    finger, rows, circles = _finger_with_circles(rng, rng.randint(4, 6))
    row = rng.choice(circles)
    r = row["radius"]
    a = rng.uniform(0, 2 * math.pi)
    target = complex(row["center_x"], row["center_y"]) + 0.3 * r * complex(math.cos(a), math.sin(a))
    problem = _problem(finger, target, r, r)
    res = plan(problem)
    expected = _catalog_nearest(rows, r, target, r)
    assert expected is not None
    assert res.status == "optimal", res.message
    assert res.grasps[0].candidate.pose_distance == pytest.approx(expected, abs=10 * TOL)
    _check_grasps(problem, res)


def test_one_finger_proof_over_a_region_with_no_graspable_centre():
    """A region of the catalog's radius that no circle row or family interval of that radius
    meets: infeasible, as the catalog says."""
    rng = random.Random(11)
    finger, rows, _circles = _finger_with_circles(rng, 5)
    r = rows[0]["radius"]
    far = complex(rows[0]["center_x"], rows[0]["center_y"]) + complex(3 * r, -2 * r)
    half = 0.5 * r
    assert _catalog_nearest(rows, r, far, half) is None
    res = plan(_problem(finger, far, r, half))
    assert res.status == "infeasible", res.message
    assert not res.grasps


def _pair_poses(finger: Finger, radius: float, lo: complex, hi: complex) -> set[tuple[float, float]]:
    """Every centre tangent at ``radius`` to two extended phalanges (not parallel) of one of the
    4^K patterns, each side, its feet on both segments, in the box (rounded to 1e-9)."""
    return set(_shape_pair_poses(finger, {"shape": "circle", "radius": radius}, lo, hi)[0])


@pytest.mark.parametrize("seed", range(3))
def test_friction_nearest_equals_every_tangent_pair_checked_one_by_one(seed):
    """With friction 0.7 and no load two contacts can hold a circle: the nearest graspable
    centre is the nearest of the centres tangent to two phalanges (every pattern, every side)
    at which the brute-force method finds a grasp."""
    rng = random.Random(100 + seed)
    fd, rows, _circles = _finger_with_circles(rng, 4)
    finger = Finger.model_validate(fd)
    row = rng.choice(rows)
    r = row["radius"]
    a = rng.uniform(0, 2 * math.pi)
    target = complex(row["center_x"], row["center_y"]) + 0.3 * r * complex(math.cos(a), math.sin(a))
    problem = _problem(fd, target, r, r, friction=0.7)
    res = plan(problem)
    lo, hi = target - complex(r, r), target + complex(r, r)
    best = None
    for cx, cy in sorted(_pair_poses(finger, r, lo, hi), key=lambda c: abs(complex(*c) - target)):
        fixed = copy.deepcopy(problem)
        del fixed["object"]["free"]
        fixed["object"]["center"] = [cx, cy]
        fixed["options"]["method"] = "bruteforce"
        if plan(fixed).grasps:
            best = abs(complex(cx, cy) - target)
            break
    _assert_nearest(problem, res, best)


def test_an_all_zero_region_is_the_fixed_problem():
    fixed = problems.load("primary_2pi3_rho2")
    free = copy.deepcopy(fixed)
    free["object"]["free"] = {"center": [0.0, 0.0], "radius": 0.0}
    p = parse_problem(free)
    assert p.free is None and p.options.objective == "feasible"
    assert p.model_dump() == parse_problem(fixed).model_dump()
    a, b = plan(fixed), plan(free)
    assert a.status == b.status and len(a.grasps) == len(b.grasps)


def test_translating_the_scene_moves_the_found_pose_with_it():
    base = problems.load("primary_2pi3_rho2")
    base["object"]["center"] = [base["object"]["center"][0] + 0.004, base["object"]["center"][1] - 0.003]
    base["object"]["free"] = {"center": 0.02}
    shift = complex(3.25, -1.5)
    moved = copy.deepcopy(base)
    for f in moved["hand"]["fingers"]:
        f["base"] = [f["base"][0] + shift.real, f["base"][1] + shift.imag, f["base"][2]]
    moved["object"]["center"] = [base["object"]["center"][0] + shift.real, base["object"]["center"][1] + shift.imag]
    a, b = plan(base), plan(moved)
    assert a.status == b.status == "optimal"
    ca = complex(*a.grasps[0].candidate.pose["center"])
    cb = complex(*b.grasps[0].candidate.pose["center"])
    assert abs(cb - (ca + shift)) <= 10 * TOL
    assert b.grasps[0].candidate.pose_distance == pytest.approx(a.grasps[0].candidate.pose_distance, abs=10 * TOL)


def test_the_primary_circle_moved_is_found_again():
    """The bundled primary circle moved by 1e-3, 1e-2 and 0.05 in a random direction, region
    half-width 0.1: the grasp is at the true centre, the distance the move's."""
    data = problems.load("primary_2pi3_rho2")
    true = complex(*data["object"]["center"])
    rng = random.Random(5)
    for eps in (1e-3, 1e-2, 0.05):
        a = rng.uniform(0, 2 * math.pi)
        p = copy.deepcopy(data)
        given = true + eps * complex(math.cos(a), math.sin(a))
        p["object"]["center"] = [given.real, given.imag]
        p["object"]["free"] = {"center": 0.1}
        res = plan(p)
        assert res.status == "optimal" and res.method == "enumeration"
        assert res.grasps[0].candidate.pose_distance == pytest.approx(eps, abs=10 * TOL)
        assert abs(complex(*res.grasps[0].candidate.pose["center"]) - true) <= 10 * TOL
        _check_grasps(p, res)
        assert json.loads(json.dumps(res.to_dict()))["grasps"][0]["object"]["shape"] == "circle"


def _free_primary(**free) -> dict:
    p = problems.load("primary_2pi3_rho2")
    p["object"]["center"] = [p["object"]["center"][0] + 0.01, p["object"]["center"][1]]
    p["object"]["free"] = free or {"center": 0.05}
    return p


def test_a_grasp_whose_object_left_the_region_fails_with_pose():
    p = _free_primary()
    g = plan(p).grasps[0].to_dict()
    assert verify(p, g).valid
    out = copy.deepcopy(g)
    out["object"]["center"] = [out["object"]["center"][0] + 0.2, out["object"]["center"][1]]
    rep = verify(p, out)
    assert not rep.valid and rep.violations[0].kind == "pose" and "outside the region" in rep.violations[0].message
    wrong = copy.deepcopy(g)
    wrong["pose_distance"] = g["pose_distance"] + 1e-3
    rep = verify(p, wrong)
    assert not rep.valid and [v.kind for v in rep.violations] == ["pose"]
    bigger = copy.deepcopy(g)
    bigger["object"]["radius"] = g["object"]["radius"] * 1.01
    assert "radius" in verify(p, bigger).violations[0].message
    # at a fixed pose a grasp's object must be the problem's
    fixed = problems.load("primary_2pi3_rho2")
    fg = plan(fixed).grasps[0].to_dict()
    elsewhere = copy.deepcopy(fg)
    elsewhere["object"] = {**fixed["object"], "center": [0.0, 0.0]}
    assert verify(fixed, elsewhere).violations[0].kind == "pose"
    same = copy.deepcopy(fg)
    same["object"] = fixed["object"]
    assert verify(fixed, same).valid


@pytest.mark.parametrize(("shape", "free", "field"), [
    ({"shape": "circle", "center": [0, 0], "radius": 1.0}, {"angle": 0.5}, "object.free.angle"),
    ({"shape": "ellipse", "center": [0, 0], "semi_axes": [1.0, 1.0]}, {"angle": 0.5}, "object.free.angle"),
    ({"shape": "ellipse", "center": [0, 0], "semi_axes": [2.0, 1.0]}, {"radius": 0.5}, "object.free.radius"),
    ({"shape": "polygon", "vertices": [[0, 0], [1, 0], [0, 1]]}, {"radius": 0.1}, "object.free.radius"),
    ({"shape": "circle", "center": [0, 0], "radius": 1.0}, {"radius": 1.0}, "object.free.radius"),
    ({"shape": "circle", "center": [9e8, 0], "radius": 1.0}, {"center": 2e8}, "object.free.center"),
    ({"shape": "circle", "center": [0, 0], "radius": 1.0}, {"center": -1}, "object.free.center"),
    ({"shape": "circle", "center": [0, 0], "radius": 1.0}, {"centre": 1}, "object.free.centre"),
])
def test_a_free_key_that_does_not_fit_the_shape_is_named(shape, free, field):
    data = {"hand": {"fingers": [{"name": "f", "rho": 2, "omega": 2, "phalanges": 3}]},
            "object": {**shape, "free": free}}
    with pytest.raises(ValidationError) as err:
        parse_problem(data)
    from planner.model.schema import format_validation_error

    assert format_validation_error(err.value).startswith(field), format_validation_error(err.value)


def test_nearest_is_the_default_objective_of_a_free_pose_and_stays_after_overrides():
    p = _free_primary()
    assert parse_problem(p).options.objective == "nearest"
    res = plan(p, time_limit=20, max_solutions=1)
    assert res.status == "optimal" and res.grasps[0].candidate.pose_distance == pytest.approx(0.01, abs=10 * TOL)
    assert parse_problem(problems.load("primary_2pi3_rho2")).options.objective == "feasible"
    explicit = _free_primary()
    explicit["options"] = {"objective": "feasible"}
    assert parse_problem(explicit).options.objective == "feasible"


def test_nearest_on_a_fixed_pose_is_feasible_with_distance_zero():
    p = problems.load("primary_2pi3_rho2")
    p["options"] = {"objective": "nearest"}
    res = plan(p)
    assert res.status == "optimal"
    d = res.grasps[0].to_dict()
    assert d["object"] is None and d["pose_distance"] == 0.0


def test_a_method_without_free_pose_is_a_422_on_the_method():
    p = _free_primary()
    p["options"] = {"method": "milp"}
    with pytest.raises(ValidationError) as err:
        parse_problem(p)
    assert "options.method" in str(err.value) and "fixed poses only" in str(err.value)


def _moved_off(data: dict, dx: float, dy: float, half: float) -> dict:
    """A bundled problem with its object moved by (dx, dy) (a polygon by its offset) and freed."""
    p = copy.deepcopy(data)
    obj = p["object"]
    key = "offset" if obj["shape"] in ("polygon", "prism") else "center"
    at = obj.get(key, [0.0, 0.0])
    obj[key] = [at[0] + dx, at[1] + dy]
    obj["free"] = {"center": half}
    p.setdefault("options", {})["time_limit"] = 60
    return p


@pytest.mark.parametrize("name", ["square_flush", "triangle_flush", "ellipse_two_fingers", "rhombus_pi2",
                                  "card_outline_pinch"])
def test_polygons_and_ellipses_moved_off_are_found_again(name):
    """The bundled convex objects (hard contacts) moved by (0.004, -0.003): the grasp at the
    bundled pose is a candidate, so the nearest graspable pose is at most 0.005 away; every
    grasp verifies at its object and fails with ``pose`` once the object leaves the region."""
    p = _moved_off(problems.load(name), 0.004, -0.003, 0.01)
    res = plan(p)
    assert res.status == "optimal", res.message
    g = res.grasps[0]
    assert g.candidate.pose_distance <= 0.005 + 10 * TOL
    _check_grasps(p, res)
    gd = g.to_dict()
    obj = gd["object"]
    key = "offset" if obj["shape"] in ("polygon", "prism") else "center"
    obj[key] = [obj[key][0] + 0.05, obj[key][1]]
    report = verify(p, gd)
    assert not report.valid and report.violations[0].kind == "pose"


def _shape_problem(finger: dict, shape: dict, at: complex, half: float, **options) -> dict:
    """One finger and ``shape`` (a polygon's vertices about its centroid, or an ellipse about the
    origin) with its reference point at ``at``, the region ``half`` wide (0: a fixed pose)."""
    obj = copy.deepcopy(shape)
    obj["offset" if obj["shape"] == "polygon" else "center"] = [at.real, at.imag]
    if half:
        obj["free"] = {"center": half}
    return {"name": "free-shape", "hand": {"fingers": [finger]}, "object": obj,
            "options": {"time_limit": 60, **options}}


def _regular(n: int, size: float, turn: float) -> dict:
    """A regular n-gon of circumradius ``size`` about the origin (its centroid), counter-clockwise."""
    return {"shape": "polygon", "vertices": [[size * math.cos(turn + 2 * math.pi * i / n),
                                              size * math.sin(turn + 2 * math.pi * i / n)] for i in range(n)]}


def _support_of(shape: dict):
    """``support(nu, t)`` of the shape about its reference point, from its own numbers: the least
    ``nu . x`` over the shape and the range of ``t . x`` over the points that reach it (a
    polygon's vertices within TOL of it; an ellipse's one point), and the shape's size."""
    if shape["shape"] == "circle":  # least nu . x at -r nu, its projection on the tangent line 0
        return (lambda nu, t: (-shape["radius"], 0.0, 0.0)), shape["radius"]
    if shape["shape"] == "polygon":
        v = [complex(x, y) for x, y in shape["vertices"]]

        def support(nu: complex, t: complex) -> tuple[float, float, float]:
            dots = [(w * nu.conjugate()).real for w in v]
            m = min(dots)
            proj = [(w * t.conjugate()).real for w, d in zip(v, dots, strict=True) if d <= m + TOL]
            return m, min(proj), max(proj)

        return support, max(abs(w) for w in v)
    a, b = shape["semi_axes"]
    e1 = complex(math.cos(shape["angle"]), math.sin(shape["angle"]))
    e2 = 1j * e1

    def support(nu: complex, t: complex) -> tuple[float, float, float]:
        p, q = (nu * e1.conjugate()).real, (nu * e2.conjugate()).real
        h = math.sqrt(a * a * p * p + b * b * q * q)
        x = -(a * a * p * e1 + b * b * q * e2) / h
        return -h, (x * t.conjugate()).real, (x * t.conjugate()).real

    return support, max(a, b)


def _shape_pair_poses(finger: Finger, shape: dict, lo: complex, hi: complex) -> tuple[dict, bool]:
    """Every reference point at which the shape touches the lines of two extended, non-parallel
    phalanges of one of the 4^K patterns, each side, its support set's projection on both
    segments, in the box (rounded to 1e-9; the value: the cosine of the angle between the two
    contacts' normals, the least of the pairs that give it); and whether any two parallel
    phalanges of a pattern face each other at the shape's width across them (a family)."""
    K = finger.phalanges
    support, _size = _support_of(shape)
    out: dict = {}
    family = False
    for bits in itertools.product((0, 1), repeat=2 * K):
        u, turns = bits[:K], bits[K:]
        x = junctions(finger, u, turns)
        segs = [(complex(x[k]), complex(x[k + 1])) for k in range(K) if u[k]]
        for (pa, qa), (pb, qb) in itertools.combinations(segs, 2):
            ta, tb = (qa - pa) / abs(qa - pa), (qb - pb) / abs(qb - pb)
            if abs((ta * tb.conjugate()).imag) < 1e-9:
                n = 1j * ta
                width = -support(-n, ta)[0] - support(n, ta)[0]
                family |= abs(abs(((pb - pa) * n.conjugate()).real) - width) <= 2 * TOL
                continue
            for sa, sb in itertools.product((1, -1), repeat=2):
                ua, ub = sa * 1j * ta, sb * 1j * tb
                ma, alo, ahi = support(ua, ta)
                mb, blo, bhi = support(ub, tb)
                ra, rb = (pa * ua.conjugate()).real - ma, (pb * ub.conjugate()).real - mb
                det = ua.real * ub.imag - ua.imag * ub.real
                c = complex((ra * ub.imag - rb * ua.imag) / det, (ua.real * rb - ub.real * ra) / det)
                fa, fb = ((c - pa) * ta.conjugate()).real, ((c - pb) * tb.conjugate()).real
                if (fa + ahi >= -TOL and fa + alo <= abs(qa - pa) + TOL and fb + bhi >= -TOL
                        and fb + blo <= abs(qb - pb) + TOL and _in_box(c, lo, hi)):
                    key = (round(c.real, 9), round(c.imag, 9))
                    out[key] = min(out.get(key, 1.0), (ua * ub.conjugate()).real)
    return out, family


def _random_shape(rng: random.Random, kind: str) -> dict:
    if kind == "ellipse":
        a = rng.uniform(0.08, 0.2)
        return {"shape": "ellipse", "semi_axes": [a, a * rng.uniform(0.4, 0.8)], "angle": rng.uniform(0, math.pi)}
    return _regular(int(kind), rng.uniform(0.08, 0.2), rng.uniform(0, math.pi))


@pytest.mark.parametrize(("seed", "kind"), [(0, "3"), (1, "4"), (2, "5"), (3, "ellipse")])
def test_convex_nearest_equals_every_tangent_pair_checked_one_by_one(seed, kind):
    """One finger, friction 0.7, a regular polygon or an ellipse at a fixed angle: the nearest
    graspable reference point is the nearest of those at which the shape touches two phalanges
    (every pattern, every side, computed here from the shape's own numbers) where the
    brute-force method finds a grasp; instances whose patterns hold a family of poses (two
    parallel phalanges the width apart) are drawn again, so that the pairs are every candidate."""
    rng = random.Random(300 + seed)
    while True:
        fd = _finger(rng, 4)
        finger = Finger.model_validate(fd)
        shape = _random_shape(rng, kind)
        size = _support_of(shape)[1]
        poses, family = _shape_pair_poses(finger, shape, complex(-3, -3), complex(3, 3))
        if family:
            continue
        # a graspable pose to start from: two contacts facing each other within the friction
        # cones' reach (cos of the angle between the normals below -cos(2 atan 0.7)) hold alone
        order = sorted(c for c, cos in poses.items() if cos <= -math.cos(2 * math.atan(0.7)))
        rng.shuffle(order)
        seed_pose = next((complex(*c) for c in order[:40] if _graspable(fd, shape, complex(*c))), None)
        if seed_pose is not None:
            break
    a = rng.uniform(0, 2 * math.pi)
    target = seed_pose + 0.3 * size * complex(math.cos(a), math.sin(a))
    lo, hi = target - complex(size, size), target + complex(size, size)
    near = sorted((complex(*c) for c in poses if _in_box(complex(*c), lo, hi)), key=lambda c: abs(c - target))
    best = next(abs(c - target) for c in near if _graspable(fd, shape, c))
    problem = _shape_problem(fd, shape, target, size, friction=0.7)
    res = plan(problem)
    assert res.status == "optimal", res.message
    assert res.grasps[0].candidate.pose_distance == pytest.approx(best, abs=1e-6)
    _check_grasps(problem, res)
    # the same region moved beyond every pair pose: a proof that no pose there is graspable
    far = max(abs(complex(*c) - target) for c in poses) + 4 * size
    assert plan(_shape_problem(fd, shape, target + far, size, friction=0.7)).status == "infeasible"


def _graspable(fd: dict, shape: dict, at: complex, friction: float = 0.7) -> bool:
    """Whether the brute-force method finds a grasp of ``shape`` at ``at`` (a fixed pose)."""
    return bool(plan(_shape_problem(fd, shape, at, 0.0, friction=friction, method="bruteforce",
                                    near_miss=False)).grasps)


def test_a_polygon_scene_translated_moves_the_found_pose_with_it():
    base = _moved_off(problems.load("triangle_flush"), 0.004, -0.003, 0.01)
    shift = complex(0.37, -0.21)
    moved_p = copy.deepcopy(base)
    for f in moved_p["hand"]["fingers"]:
        f["base"] = [f["base"][0] + shift.real, f["base"][1] + shift.imag, f["base"][2]]
    off = moved_p["object"]["offset"]
    moved_p["object"]["offset"] = [off[0] + shift.real, off[1] + shift.imag]
    a, b = plan(base), plan(moved_p)
    assert a.status == b.status == "optimal"
    ca, cb = (complex(*r.grasps[0].candidate.pose["offset"]) for r in (a, b))
    assert abs(cb - ca - shift) <= 10 * TOL
    assert a.grasps[0].candidate.pose_distance == pytest.approx(b.grasps[0].candidate.pose_distance, abs=10 * TOL)


def test_a_cylinder_held_by_fingers_on_two_planes_shares_one_pose():
    data = problems.load("cylinder_five_fingers")
    true = complex(*data["object"]["center"])
    data["object"]["center"] = [true.real + 0.003, true.imag - 0.002]
    data["object"]["free"] = {"center": 0.01}
    data["options"]["time_limit"] = 60
    res = plan(data)
    assert res.status in ("optimal", "feasible"), res.message
    _check_grasps(data, res)
    assert res.grasps[0].candidate.pose_distance <= math.hypot(0.003, 0.002) + 10 * TOL
    assert np.isfinite(res.grasps[0].candidate.pose_distance)


def test_cli_free_center_implies_nearest_and_verify_takes_the_same_region(tmp_path, capsys):
    from planner.cli import main

    p = _free_primary()
    del p["object"]["free"]
    path = tmp_path / "moved.json"
    path.write_text(json.dumps(p))
    assert main(["solve", str(path), "--free-center", "0.02,0.03", "--time-limit", "20"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["status"] == "optimal"
    assert result["grasps"][0]["pose_distance"] == pytest.approx(0.01, abs=10 * TOL)
    out = tmp_path / "result.json"
    out.write_text(json.dumps(result))
    assert main(["verify", str(path), str(out), "--free-center", "0.02,0.03"]) == 0
    capsys.readouterr()
    assert main(["verify", str(path), str(out)]) == 1  # at the fixed pose the grasp's object is elsewhere
    assert '"pose"' in capsys.readouterr().out
    # --objective wins over the region's default
    assert main(["solve", str(path), "--free-center", "0.02", "--objective", "min_phalanges"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "optimal"


def test_http_plan_and_verify_of_a_free_pose():
    from fastapi.testclient import TestClient

    from api.core.config import Settings
    from api.web.app import create_app

    p = _free_primary()
    with TestClient(create_app(Settings(workers=1, queue=4, max_time_limit=30))) as c:
        r = c.post("/v1/plan", json=p)
        assert r.status_code == 200, r.text
        body = r.json()
        g = body["grasps"][0]
        assert body["status"] == "optimal" and g["pose_distance"] == pytest.approx(0.01, abs=10 * TOL)
        assert g["object"]["shape"] == "circle" and "free" not in g["object"]
        v = c.post("/v1/verify", json={"problem": p, "grasps": [g]})
        assert v.status_code == 200 and v.json()["reports"][0]["valid"]
        gone = {**g, "object": {**g["object"], "center": [5.0, 5.0]}}
        v = c.post("/v1/verify", json={"problem": p, "grasps": [gone]})
        assert v.json()["reports"][0]["violations"][0]["kind"] == "pose"
        bad = copy.deepcopy(p)
        bad["object"]["free"] = {"angle": 0.2}
        r = c.post("/v1/plan", json=bad)
        assert r.status_code == 422 and r.json()["errors"][0]["field"] == "object.free.angle"
        methods = c.get("/v1/methods").json()["methods"]
        assert {m["name"]: m["free_sections"] for m in methods}["enumeration"] == ["disc", "ellipse", "polygon"]
        assert {m["name"]: m["free_sections"] for m in methods}["milp"] == []


def test_the_approach_is_certified_at_the_found_pose():
    p = _free_primary()
    p["options"] = {"approach": True, "approach_time_limit": 10}
    res = plan(p)
    g = res.grasps[0].to_dict()
    assert g["approach_info"]["certified"] and g["approach"]
    rep = verify(p, g)
    assert rep.valid and rep.approach["certified"]


def _moved_primary(eps: float = 1e-3) -> dict:
    p = problems.load("primary_2pi3_rho2")
    p["object"]["center"] = [p["object"]["center"][0] + eps, p["object"]["center"][1]]
    return p


def test_an_infeasible_fixed_pose_carries_its_near_miss():
    p = _moved_primary()
    res = plan(p)
    assert res.status == "infeasible"
    miss = res.near_miss
    assert miss["proven"] and miss["pose_distance"] == pytest.approx(1e-3, abs=10 * TOL)
    assert "stopped_by" not in miss
    region = copy.deepcopy(p)
    region["object"]["free"] = {"center": region["object"]["radius"]}
    assert verify(region, miss["grasp"]).valid
    assert plan(p, near_miss=False).near_miss is None
    assert plan(problems.load("primary_2pi3_rho2")).near_miss is None  # not infeasible: none


def test_the_near_miss_budget_is_counted_in_work():
    p = _moved_primary()
    p["options"] = {"near_miss_budget": 10}
    a, b = plan(p).near_miss, plan(p).near_miss
    assert a["object"] is None and not a["proven"] and a["stopped_by"] == "budget"
    assert {k: v for k, v in a.items() if k != "wall_time"} == {k: v for k, v in b.items() if k != "wall_time"}
    far = problems.load("no_grasp_far_circle")
    miss = plan(far).near_miss
    assert miss == {**miss, "object": None, "proven": True}


def test_a_sweep_over_the_free_region_has_the_pose_columns():
    from planner.batch.sweep import SweepSpec, run_point

    base = _moved_primary(0.01)
    spec = SweepSpec.model_validate({"problem": base, "axes": [
        {"field": "object.free.center", "values": [0.0, 0.005, 0.02]}]})
    rows = [run_point(spec, i) for i in range(3)]
    assert [r["status"] for r in rows] == ["infeasible", "infeasible", "optimal"]
    assert rows[0]["pose_distance"] is None and rows[0]["found_object"] is None
    assert rows[2]["pose_distance"] == pytest.approx(0.01, abs=10 * TOL)
    assert rows[2]["found_object"]["shape"] == "circle"
    plain = SweepSpec.model_validate({"problem": "primary_2pi3_rho2", "axes": [
        {"field": "options.time_limit", "values": [5]}]})
    assert "pose_distance" not in run_point(plain, 0)


def test_the_picture_shows_the_region_the_given_pose_dashed_and_the_found_pose():
    from planner.draw.render import render_problem

    p = _free_primary()
    res = plan(p)
    svg = render_problem(p, res)
    assert 'class="region"' in svg and 'class="given"' in svg and 'class="object"' in svg
    assert "pose distance 0.01" in svg and "INVALID" not in svg
    miss = plan(_moved_primary()).to_dict()
    drawn = render_problem(_moved_primary(), miss)
    assert "near miss" in drawn and 'class="given"' in drawn and "pose distance 0.001" in drawn
    assert "INVALID" not in drawn


def test_a_design_target_with_a_region_is_placed_there(tmp_path):
    """Any object with free as a design target: place "region", the pose columns filled."""
    from planner.batch.design import evaluations_path
    from planner.batch.design_job import run_design
    from planner.batch.runner import read_rows

    base = problems.load("primary_2pi3_rho2")
    c = base["object"]["center"]
    r = base["object"]["radius"]
    spec = {"problem": base, "axes": [{"field": "hand.fingers.0.phalanges", "values": [3, 4]}],
            "targets": [{"shape": "circle", "center": [c[0] + 0.01, c[1]], "radius": r, "free": {"center": 0.05}},
                        {"shape": "circle", "center": [c[0] + 0.01, c[1]], "radius": r}]}
    out = tmp_path / "d.jsonl"
    run_design(spec, str(out), workers=1)
    rows = read_rows(evaluations_path(out))
    region = [x for x in rows if x["place"] == "region"]
    fixed = [x for x in rows if x["place"] == "fixed"]
    assert len(region) == 2 and all(x["covered"] and x["status"] == "optimal" for x in region)
    assert all(x["pose_distance"] == pytest.approx(0.01, abs=10 * TOL) for x in region)
    assert all(abs(x["center_x"] - c[0]) <= 10 * TOL and x["radius"] == r for x in region)
    assert all(not x["covered"] and x["pose_distance"] is None for x in fixed)


def test_a_grasp_object_of_another_shape_or_too_thin_is_a_pose_violation_not_an_error():
    from planner.draw.render import render_problem

    p = _free_primary()
    g = plan(p).grasps[0].to_dict()
    for obj in ({"shape": "cylinder", "center": [0, 0], "radius": 5e-324, "z_min": 0, "z_max": 0},
                {**g["object"], "radius": 1e-12}):
        bad = {**g, "object": obj}
        rep = verify(p, bad)
        assert not rep.valid and rep.violations[0].kind == "pose"
        assert "INVALID (" in render_problem(p, [bad])


def test_a_load_held_by_one_contact_is_a_segment_of_centres():
    """A circle resting on one horizontal phalanx under a downward load: its graspable centres
    are the segment y = r above the phalanx (the single-contact family); the nearest is the
    given centre's projection on it."""
    finger = {"name": "f", "rho": 2.0, "omega": 1.0, "phalanges": 1, "base": [0.0, 0.0, 0.0], "heading": 0.0}
    r = 0.1
    p = {"hand": {"fingers": [finger]},
         "object": {"shape": "circle", "center": [0.3, r + 0.03], "radius": r, "free": {"center": 0.05}},
         "options": {"load": {"force": [0.0, -0.5, 0.0]}}}
    res = plan(p)
    assert res.status == "optimal", res.message
    assert res.stats["candidates"].get("single")
    assert res.grasps[0].candidate.pose_distance == pytest.approx(0.03, abs=10 * TOL)
    assert res.grasps[0].candidate.pose["center"] == pytest.approx([0.3, r], abs=10 * TOL)
    _check_grasps(p, res)
    far = copy.deepcopy(p)
    far["object"]["center"] = [0.9, r + 0.03]  # the phalanx ends at x = 0.5: nothing within 0.05
    assert plan(far).status == "infeasible"
    # the segment of poses: the box's edges, then with a wider box the phalanx's ends
    for half, (x0, x1) in ((0.05, (0.25, 0.35)), (0.4, (0.0, 0.5))):
        q = copy.deepcopy(p)
        q["object"]["free"] = {"center": half}
        gd = plan(q).grasps[0].to_dict()
        ends = gd["pose_interval"]
        assert ends is not None
        assert [e["center"][0] for e in ends] == pytest.approx([x0, x1], abs=10 * TOL)
        assert all(e["center"][1] == pytest.approx(r, abs=10 * TOL) for e in ends)
        for end in ends:  # the grasp holds at both ends
            at = {**gd, "object": end, "pose_distance": abs(complex(*end["center"]) - complex(0.3, r + 0.03))}
            assert verify(q, at).valid


@pytest.mark.parametrize("kind", ["3", "5", "ellipse", "circle"])
def test_penetration_spans_are_the_verifiers_depth_rule_along_a_line(kind):
    """planner.geometry.translate.penetration_spans against the section's depth sampled along
    the line: inside the interval (away from its ends by 1e-7) every sample penetrates, outside
    none does."""
    from planner.geometry.translate import penetration_spans
    from planner.model.schema import _OBJECT_ADAPTER

    rng = random.Random(7)
    shape = {"shape": "circle", "radius": 0.15} if kind == "circle" else _random_shape(rng, kind)
    shape["offset" if shape["shape"] == "polygon" else "center"] = [0.02, -0.01]
    section = _OBJECT_ADAPTER.validate_python(shape).section
    ref = complex(section.center)
    tol = 1e-3
    hits = 0
    for _ in range(6 if kind == "ellipse" else 16):  # the ellipse's depth is a search of its own: slow
        a = complex(rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4))
        b = a + 0.3 * complex(rng.uniform(-1, 1), rng.uniform(-1, 1))
        m0 = complex(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3))
        turn = rng.uniform(0, 2 * math.pi)
        d = complex(math.cos(turn), math.sin(turn))
        lo, hi = penetration_spans(section, ref, m0, d, [a], [b], tol, -0.6, 0.6)
        s = np.linspace(-0.6, 0.6, 2001)
        delta = m0 + s * d - ref
        pen = np.asarray(section.depth(a - delta, b - delta)) > tol
        inside = (s > lo[0] + 1e-7) & (s < hi[0] - 1e-7)
        outside = (s < lo[0] - 1e-7) | (s > hi[0] + 1e-7)
        assert pen[inside].all() and not pen[outside].any()
        hits += bool(pen.any())
    assert hits >= 2


def test_continuous_fingers_take_a_free_pose_locally():
    """``continuous`` plans a free pose at the binary twin's poses of the region: a verified
    grasp, ``feasible`` (local: never a proof), for nearest and for max_quality."""
    p = _free_primary(center=0.05)
    for f in p["hand"]["fingers"]:
        f["controls"] = "continuous"
    res = plan(p)
    assert res.method == "continuous" and res.status == "feasible", res.message
    assert res.grasps[0].candidate.pose_distance == pytest.approx(0.01, abs=10 * TOL)
    _check_grasps(p, res)
    p["options"] = {"method": "continuous", "objective": "max_quality", "time_limit": 20}
    res = plan(p)
    assert res.status == "feasible" and res.grasps
    _check_grasps(p, res)


@pytest.mark.parametrize(("name", "least_rings"), [("triangle_flush", 2), ("cylinder_five_fingers", 2),
                                                   ("prism_three_planes", 1)])
def test_rings_about_the_given_pose_find_what_the_whole_region_finds(name, least_rings, monkeypatch):
    """Several fingers' pair poses are solved in rings about the given pose, nearest first; the
    answer equals the one over the whole region at once (one ring). (The prism's nearest grasp
    is in the first ring: the test below.)"""
    import planner.solve.free_pose as fp

    p = _moved_off(problems.load(name), 0.004, -0.003, 0.02)
    rings = plan(p)
    monkeypatch.setattr(fp, "RING_SPLIT", 1)
    whole = plan(p)
    assert rings.status == whole.status == "optimal"
    assert rings.stats["rings"] >= least_rings and whole.stats["rings"] == 1
    assert rings.grasps[0].candidate.pose_distance == pytest.approx(whole.grasps[0].candidate.pose_distance,
                                                                      abs=10 * TOL)
    _check_grasps(p, rings)


def test_a_pose_within_tol_of_a_nearer_one_without_a_grasp_is_decided_too():
    """The prism moved off its grasp: a candidate pose within tol of a nearer one holds a grasp
    the nearer one does not (its contacts and depths differ by up to tol). It used to be merged
    into the nearer one and never decided: ``optimal`` at pose distance 0.00256 while the verifier
    accepts a grasp 0.00101 away. Now a pose within tol of another is decided unless that one
    holds a grasp."""
    p = _moved_off(problems.load("prism_three_planes"), 0.004, -0.003, 0.02)
    res = plan(p)
    assert res.status == "optimal"
    g = res.grasps[0].to_dict()
    assert g["pose_distance"] <= 0.00102
    assert verify(p, g).valid
