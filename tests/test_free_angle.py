"""Free angle (docs/contract.md, free pose): a polygon's or prism's angle planned with its centre.

The search solves the given angle and every angle an edge flush with a reachable phalanx fixes,
each exactly (planner.solve.free_angle); it does not subdivide the rest of the range, so it
claims no ``nearest`` and no ``infeasible`` over it (``feasible`` / ``timeout``, ``stopped_by:
"angle"``) but where no phalanx reaches the box. The answers are checked against independent
constructions from the shape's own numbers (tests/test_free_pose.py's helpers)."""

from __future__ import annotations

import copy
import itertools
import math
import random

import numpy as np
import pytest
from pydantic import ValidationError
from test_free_pose import _assert_nearest, _check_grasps, _finger, _graspable, _in_box, _regular, _shape_pair_poses

import problems
from planner import plan, verify
from planner.geometry.kinematics import junctions
from planner.model.pose import moved, pose_distance
from planner.model.schema import Finger, parse_problem

TOL = 1e-6


def _turned(name: str, turn: float, free: dict) -> dict:
    """A bundled polygon problem with its object turned by ``turn`` (about its centroid) and freed."""
    p = problems.load(name)
    p["object"]["angle"] = p["object"].get("angle", 0.0) + turn
    p["object"]["free"] = free
    p.setdefault("options", {})["time_limit"] = 30
    return p


@pytest.mark.parametrize(("name", "turn"), [("square_flush", 0.05), ("square_flush", -0.08),
                                            ("triangle_flush", 0.04), ("triangle_flush", -0.06)])
def test_a_turned_flush_polygon_is_found_back_at_its_angle(name, turn):
    """The bundled flush grasps turned by a few degrees, the free angle covering the turn: the
    grasp is found back at the bundled angle (an edge flush with each phalanx), verified, its
    pose distance ``R |turn|`` (the centre where it was); frictionless and load-free the
    candidates are every determined pose, so it is ``optimal`` (a proof of the nearest)."""
    base = problems.load(name)
    p = _turned(name, turn, {"center": 0.02, "angle": 0.2})
    res = plan(p)
    assert res.status == "optimal", res.message
    assert res.stats["stopped_by"] == "" and res.stats["proof"]
    g = res.grasps[0].to_dict()
    assert g["object"]["angle"] == pytest.approx(base["object"].get("angle", 0.0), abs=1e-9)
    size = parse_problem(p).object.size
    assert g["pose_distance"] == pytest.approx(size * abs(turn), abs=10 * TOL)
    _check_grasps(p, res)
    # the grasp's object turned out of the range fails with pose
    out = copy.deepcopy(g)
    out["object"]["angle"] = p["object"]["angle"] + 0.25
    rep = verify(p, out)
    assert not rep.valid and rep.violations[0].kind == "pose" and "turned" in rep.violations[0].message
    # a range that does not reach the bundled angle: not found there; decided either way
    narrow = _turned(name, turn, {"center": 0.02, "angle": 0.5 * abs(turn)})
    res = plan(narrow)
    assert res.status in ("optimal", "infeasible")
    assert all(abs(gr.to_dict()["object"]["angle"] - narrow["object"]["angle"]) <= 0.5 * abs(turn) + TOL
               for gr in res.grasps)
    _check_grasps(narrow, res)


def test_feasible_is_optimal_once_found_and_the_prism_turns_too():
    p = _turned("square_flush", 0.05, {"center": 0.02, "angle": 0.2})
    res = plan(p, objective="feasible")
    assert res.status == "optimal" and res.grasps
    _check_grasps(p, res)
    # the square extruded: a prism turns about its centroid as its section does
    q = _turned("square_flush", 0.05, {"center": 0.02, "angle": 0.2})
    q["object"] = {**q["object"], "shape": "prism", "z_min": -0.5, "z_max": 0.5}
    res = plan(q)
    assert res.status == "optimal", res.message
    g = res.grasps[0].to_dict()
    assert g["object"]["shape"] == "prism" and g["object"]["angle"] == pytest.approx(0.0, abs=1e-9)
    assert g["pose_distance"] == pytest.approx(math.sqrt(2) * 0.05, abs=10 * TOL)
    _check_grasps(q, res)


def test_an_all_zero_angle_is_the_fixed_problem_and_a_zero_box_keeps_the_centre():
    fixed = problems.load("triangle_flush")
    free = copy.deepcopy(fixed)
    free["object"]["free"] = {"center": 0.0, "angle": 0.0}
    assert parse_problem(free).free is None
    assert parse_problem(free).model_dump() == parse_problem(fixed).model_dump()
    a, b = plan(fixed), plan(free)
    assert a.status == b.status and len(a.grasps) == len(b.grasps)
    centre_only = _turned("triangle_flush", 0.0, {"center": 0.01})
    with_zero = _turned("triangle_flush", 0.0, {"center": 0.01, "angle": 0.0})
    assert parse_problem(centre_only).model_dump() == parse_problem(with_zero).model_dump()
    # the angle free, the centre fixed at the bundled one: the bundled angle is found back, and
    # proven nearest (one vertex contact fixes the angle: those angles are candidates too)
    turned = _turned("triangle_flush", 0.05, {"angle": 0.1})
    res = plan(turned)
    assert res.status == "optimal" and res.stats["proof"], res.message
    assert res.grasps[0].to_dict()["object"]["angle"] == pytest.approx(0.0, abs=1e-9)
    _check_grasps(turned, res)
    # a box of zero width on one axis only: no proof claimed
    half = _turned("triangle_flush", 0.05, {"center": [0.0, 0.01], "angle": 0.1})
    res = plan(half)
    assert not res.stats["proof"] and "zero width" in res.stats["not_enumerated"]
    assert res.status == "feasible" and res.grasps
    _check_grasps(half, res)


def _rotate_scene(p: dict, theta: float, shift: complex) -> dict:
    """The whole scene turned by ``theta`` about the origin, then moved by ``shift``."""
    q = copy.deepcopy(p)
    rot = complex(math.cos(theta), math.sin(theta))
    for f in q["hand"]["fingers"]:
        b = rot * complex(f["base"][0], f["base"][1]) + shift
        f["base"] = [b.real, b.imag, f["base"][2]]
        f["heading"] = f.get("heading", 0.0) + theta
    obj = parse_problem(p).object
    placed = moved(obj, rot * complex(obj.center_c) + shift, angle=float(obj.angle) + theta)
    q["object"] = {**placed, "free": p["object"]["free"]}
    return q


def test_turning_and_moving_the_scene_moves_the_found_pose_with_it():
    base = _turned("triangle_flush", 0.04, {"center": 0.02, "angle": 0.2})
    base["object"]["offset"] = [0.004, -0.003]
    theta, shift = 0.7, complex(0.37, -0.21)
    a, b = plan(base), plan(_rotate_scene(base, theta, shift))
    assert a.status == b.status == "optimal"
    ga, gb = a.grasps[0].to_dict(), b.grasps[0].to_dict()
    oa, ob = (parse_problem({**base, "object": g["object"]}).object for g in (ga, gb))
    rot = complex(math.cos(theta), math.sin(theta))
    assert abs(complex(ob.center_c) - (rot * complex(oa.center_c) + shift)) <= 10 * TOL
    assert math.remainder(ob.angle - oa.angle - theta, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert gb["pose_distance"] == pytest.approx(ga["pose_distance"], abs=10 * TOL)


def test_pose_distance_has_the_angle_term_once():
    p = parse_problem(_turned("square_flush", 0.0, {"center": 0.1, "angle": 1.0})).object
    for turn in (0.3, -2.9, 3.5):
        found = parse_problem({"hand": {"fingers": [{"name": "f", "rho": 2, "omega": 2, "phalanges": 1}]},
                               "object": moved(p, complex(p.center_c) + 0.01, angle=turn)}).object
        expected = math.hypot(0.01, p.size * math.remainder(turn, 2 * math.pi))
        assert pose_distance(p, found) == pytest.approx(expected, abs=1e-12)


def _flush_turns(finger: Finger, shape: dict, wa: float) -> list[float]:
    """Every turn within ``wa`` that lays an edge of ``shape`` flush with a phalanx of one of the
    4^K patterns, the shape on either side (the edges' outward normals turned into minus the
    phalanx's normal), from the shape's own vertices; and 0."""
    v = [complex(*x) for x in shape["vertices"]]
    outward = [-1j * (v[(i + 1) % len(v)] - v[i]) for i in range(len(v))]
    heads = set()
    K = finger.phalanges
    for bits in itertools.product((0, 1), repeat=2 * K):
        u, turns = bits[:K], bits[K:]
        x = junctions(finger, u, turns)
        for k in range(K):
            if u[k]:
                d = complex(x[k + 1]) - complex(x[k])
                heads.add(round(math.atan2(d.imag, d.real), 10))
    out = {0.0}
    for h in heads:
        t = complex(math.cos(h), math.sin(h))
        for nu in (1j * t, -1j * t):
            for n in outward:
                turn = math.remainder(math.atan2((-nu / n).imag, (-nu / n).real), 2 * math.pi)
                if abs(turn) <= wa:
                    out.add(round(turn, 9))
    return sorted(out)


def _turn_shape(shape: dict, turn: float) -> dict:
    rot = complex(math.cos(turn), math.sin(turn))
    return {**shape, "vertices": [[(rot * complex(*x)).real, (rot * complex(*x)).imag] for x in shape["vertices"]]}


@pytest.mark.parametrize("seed", range(3))
def test_one_finger_with_friction_equals_the_determined_poses_checked_one_by_one(seed):
    """One finger, friction 0.7, a regular polygon with a free angle and centre: the planner's
    nearest grasp equals the nearest of the poses built here -- at the given angle and every
    flush angle in range (every pattern, every edge, each side), every reference point at
    which the turned shape touches two phalanges, in the box, and every three-vertex pose
    (sampled and bisected) -- at which the brute-force method finds a grasp; the distance is
    ``hypot(|dC|, R turn)``. With friction that is not a proof (``feasible``)."""
    rng = random.Random(500 + seed)
    wa = 0.35
    while True:
        fd = _finger(rng, 3)
        finger = Finger.model_validate(fd)
        shape = _regular(rng.choice((3, 4)), rng.uniform(0.1, 0.2), rng.uniform(0, math.pi))
        size = max(math.hypot(*x) for x in shape["vertices"])
        turns = _flush_turns(finger, shape, wa)
        # a flush grasp to start from: a pair pose at a flush angle, graspable
        pool = [(t, complex(*c)) for t in turns if t != 0.0
                for c in _shape_pair_poses(finger, _turn_shape(shape, t), complex(-3, -3), complex(3, 3))[0]]
        rng.shuffle(pool)
        start = next(((t, c) for t, c in pool[:30] if _graspable(fd, _turn_shape(shape, t), c)), None)
        if start is not None:
            break
    t_s, c_s = start
    turn0 = rng.uniform(-0.5, 0.5) * wa
    a = rng.uniform(0, 2 * math.pi)
    target = c_s + 0.3 * size * complex(math.cos(a), math.sin(a))
    given_turn = t_s + turn0  # the given angle, so that the start's flush angle is turn0 away
    lo, hi = target - complex(size, size), target + complex(size, size)
    poses = [(math.hypot(abs(complex(x, y) - target), size * t), t, complex(x, y))
             for x, y, t in _oracle_triple_poses(finger, _turn_shape(shape, given_turn), wa, lo, hi)]
    for t in _flush_turns(finger, _turn_shape(shape, given_turn), wa):
        turned = _turn_shape(shape, given_turn + t)
        for c in _shape_pair_poses(finger, turned, lo, hi)[0]:
            poses.append((math.hypot(abs(complex(*c) - target), size * t), t, complex(*c)))
    poses.sort(key=lambda x: x[0])
    best, best_turn = next((d, t) for d, t, c in poses if _graspable(fd, _turn_shape(shape, given_turn + t), c))
    assert best_turn != 0.0  # these seeds' nearest is flush: the angle term is exercised
    problem = {"hand": {"fingers": [fd]},
               "object": {**_turn_shape(shape, given_turn), "offset": [target.real, target.imag],
                          "free": {"center": size, "angle": wa}},
               "options": {"time_limit": 60, "friction": 0.7}}
    res = plan(problem)
    assert res.status == "feasible", res.message
    assert res.grasps[0].candidate.pose_distance == pytest.approx(best, abs=1e-6)
    _check_grasps(problem, res)


def test_a_region_no_phalanx_reaches_is_infeasible_at_every_angle():
    """The turned triangle's region moved beyond every phalanx's reach (every configuration's
    segments, computed here, farther than the size from the box): a proof over the whole angle
    range; a region the phalanges reach but where nothing was found is no proof (timeout)."""
    p = _turned("triangle_flush", 0.05, {"center": 0.05, "angle": math.pi})
    p["object"]["offset"] = [6.0, 6.0]
    obj = parse_problem(p).object
    lo, hi = complex(obj.center_c) - complex(0.05, 0.05), complex(obj.center_c) + complex(0.05, 0.05)
    for fd in p["hand"]["fingers"]:
        f = Finger.model_validate(fd)
        for u in itertools.product((0, 1), repeat=f.phalanges):
            x = junctions(f, u, [0] * f.phalanges)
            for k in range(f.phalanges):
                for s in (i / 50 for i in range(51)):  # the segment's points (length 1.6) against the box
                    q = complex(x[k]) + s * (complex(x[k + 1]) - complex(x[k]))
                    assert not _in_box(q, lo - obj.size - 0.1, hi + obj.size + 0.1)
    res = plan(p, near_miss=False)
    assert res.status == "infeasible" and not res.grasps, res.message
    # with friction, where the phalanges reach: the angle between the candidates is not searched,
    # so nothing found is no proof
    q = _turned("triangle_flush", 0.9, {"center": 0.001, "angle": 0.05})
    q["options"]["friction"] = 0.3
    res = plan(q)
    assert res.status in ("timeout", "feasible") and res.stats["stopped_by"] == "angle", res.message
    _check_grasps(q, res)


def test_a_free_angle_of_a_round_ellipse_is_still_a_422_and_of_an_elliptic_one_is_planned():
    """A round ellipse (a = b) has no angle: a 422 naming ``object.free.angle``; an ellipse with
    a != b takes one (tests/test_free_angle_ellipse.py)."""
    hand = {"fingers": [{"name": "f", "rho": 2, "omega": 2, "phalanges": 3}]}
    with pytest.raises(ValidationError) as err:
        parse_problem({"hand": hand, "object": {"shape": "ellipse", "center": [0, 0], "semi_axes": [1.0, 1.0],
                                                "free": {"angle": 0.3}}, "options": {"method": "enumeration"}})
    assert "object.free.angle" in str(err.value)
    ok = parse_problem({"hand": hand, "object": {"shape": "ellipse", "center": [0, 0], "semi_axes": [2.0, 1.0],
                                                 "free": {"angle": 0.3}}, "options": {"method": "enumeration"}})
    assert ok.free_keys == ("angle",)
    ok = parse_problem({"hand": hand, "object": {"shape": "polygon", "vertices": [[0, 0], [1, 0], [0, 1]],
                                                 "free": {"angle": 0.3}}, "options": {"method": "enumeration"}})
    assert ok.free_keys == ("angle",)


@pytest.mark.parametrize("seed", range(20))
def test_three_vertex_poses_are_found_from_lines_through_a_posed_polygon(seed):
    """planner.geometry.turns against a construction: a random polygon at a random pose, three
    of its vertices each on a segment through it whose line supports the polygon there (a
    direction in the vertex's normal cone): the pose is among vertex_triple_poses' answers; the
    width of a turned square is found at the turns its closed form gives."""
    from planner.geometry.turns import vertex_triple_poses, width_turns

    rng = random.Random(seed)
    n = rng.choice((3, 4, 5, 6))
    shape = _regular(n, rng.uniform(0.5, 2.0), rng.uniform(0, math.pi))
    w = [complex(*x) for x in shape["vertices"]]
    c0, th0 = complex(rng.uniform(-1, 1), rng.uniform(-1, 1)), rng.uniform(-3, 3)
    x = [c0 + complex(math.cos(th0), math.sin(th0)) * v for v in w]
    P, T, L = [], [], []
    for j in rng.sample(range(n), 3):
        o1, o2 = (-1j * (x[j] - x[j - 1]), -1j * (x[(j + 1) % n] - x[j]))
        a1, a2 = math.atan2(o1.imag, o1.real), math.atan2(o2.imag, o2.real)
        a = rng.uniform(a1, a2 + (2 * math.pi if a2 < a1 else 0.0))
        t = 1j * complex(math.cos(a), math.sin(a)) * rng.choice((1, -1))
        length = rng.uniform(1.0, 3.0)
        P.append(x[j] - rng.uniform(0.1, length - 0.1) * t)
        T.append(t)
        L.append(length)
    c, turn, _row, degenerate = vertex_triple_poses(np.array(w), np.array([P]), np.array([T]), np.array([L]), 1e-9)
    assert degenerate == 0
    err = min(abs(ci - c0) + abs(math.remainder(ti - th0, 2 * math.pi)) for ci, ti in zip(c, turn, strict=True))
    assert err < 1e-8
    # a square of half-width 1: its width across x is 2 (|cos t| + |sin t|)
    d = rng.uniform(2.05, 2.8)
    got = width_turns(np.array([1 + 1j, -1 + 1j, -1 - 1j, 1 - 1j]), np.array([1 + 0j]), np.array([d]), 1e-9)
    base = math.acos(d / (2 * math.sqrt(2)))
    expected = sorted(math.remainder(k * math.pi / 2 + math.pi / 4 + s * base, 2 * math.pi)
                      for k in range(4) for s in (1, -1))
    assert got == pytest.approx(expected, abs=1e-9)
    # its lowest point touches the line y = -d / 2 (either side of it) at the same turns
    from planner.geometry.turns import single_contact_turns

    got = single_contact_turns(np.array([1 + 1j, -1 + 1j, -1 - 1j, 1 - 1j]), 0j, np.array([-5 - 0.5j * d]),
                               np.array([1 + 0j]), 1e-9)
    assert got == pytest.approx(expected, abs=1e-9)


def _bisect_roots(f, lo: float, hi: float, samples: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """The sign changes of ``f`` (rows: systems; columns: angles; ``f(rows, angles)``) on a grid
    over [lo, hi], each narrowed by 60 bisections: (the rows, the roots)."""
    g = np.linspace(lo, hi, samples)
    n_rows = f(None, None).shape[0]
    v = f(np.repeat(np.arange(n_rows), samples), np.tile(g, n_rows)).reshape(n_rows, samples)
    rows, k = np.nonzero(np.sign(v[:, :-1]) * np.sign(v[:, 1:]) <= 0)
    a, b, fa = g[k], g[k + 1], v[rows, k]
    for _ in range(60):
        m = 0.5 * (a + b)
        fm = f(rows, m)
        same = np.sign(fm) == np.sign(fa)
        a, fa, b = np.where(same, m, a), np.where(same, fm, fa), np.where(same, b, m)
    return rows, 0.5 * (a + b)


def _oracle_triple_poses(finger: Finger, shape: dict, wa: float, lo: complex, hi: complex) -> list[tuple]:
    """Every pose (turn within ``wa``, reference point in the box) at which three vertices of the
    shape lie on the lines of three extended phalanges of one of the 4^K patterns, each a support
    vertex of its line (the shape on that side) with its foot on the segment: the third line's
    residual, with the centre solved from the first two, sampled over the turns and bisected
    (systems whose equations coincide, or whose first two lines are parallel, are left out)."""
    v = np.array([complex(*x) for x in shape["vertices"]])
    J = np.array(list(itertools.product(range(len(v)), repeat=3)))
    K = finger.phalanges
    out = set()
    for bits in itertools.product((0, 1), repeat=2 * K):
        u, turns = bits[:K], bits[K:]
        x = junctions(finger, u, turns)
        segs = [(complex(x[k]), complex(x[k + 1])) for k in range(K) if u[k]]
        for trio in itertools.combinations(segs, 3):
            # the centre from the two least parallel lines
            trio = max((trio[k:] + trio[:k] for k in range(3)),
                       key=lambda tr: abs(((tr[0][1] - tr[0][0]).conjugate() * (tr[1][1] - tr[1][0])).imag)
                       / (abs(tr[0][1] - tr[0][0]) * abs(tr[1][1] - tr[1][0])))
            tt = [(q - p) / abs(q - p) for p, q in trio]
            for sides in itertools.product((1, -1), repeat=3):
                nus = [s * 1j * t for s, t in zip(sides, tt, strict=True)]
                det = (nus[0].conjugate() * nus[1]).imag
                if abs(det) < 1e-6:
                    continue
                h = [(p * nu.conjugate()).real for (p, _q), nu in zip(trio, nus, strict=True)]

                def centre(rows, th, nus=nus, h=h, det=det):
                    rot = np.exp(1j * th)
                    r0 = h[0] - ((rot * v[J[rows, 0]]) * nus[0].conjugate()).real
                    r1 = h[1] - ((rot * v[J[rows, 1]]) * nus[1].conjugate()).real
                    return -1j * (r0 * nus[1] - r1 * nus[0]) / det

                def third(rows, th, nus=nus, h=h, centre=centre):
                    if rows is None:
                        return np.zeros((len(J), 0))
                    c = centre(rows, th)
                    return ((c + np.exp(1j * th) * v[J[rows, 2]]) * nus[2].conjugate()).real - h[2]

                rows, roots = _bisect_roots(third, -wa, wa)
                c = centre(rows, roots)
                rot = np.exp(1j * roots)
                # a root, not a sign change across a pole; in the box
                ok = (np.abs(third(rows, roots)) <= 1e-9) & (c.real >= lo.real - TOL) & (c.real <= hi.real + TOL) \
                    & (c.imag >= lo.imag - TOL) & (c.imag <= hi.imag + TOL)
                for i, ((p, q), nu, t) in enumerate(zip(trio, nus, tt, strict=True)):
                    dots = ((c[:, None] + rot[:, None] * v[None, :]) * nu.conjugate()).real
                    f = ((c + rot * v[J[rows, i]] - p) * t.conjugate()).real
                    ok &= (dots[np.arange(len(rows)), J[rows, i]] <= dots.min(axis=1) + TOL) & (f >= -TOL) \
                        & (f <= abs(q - p) + TOL)
                for ci, th in zip(c[ok], roots[ok], strict=True):
                    out.add((round(ci.real, 9), round(ci.imag, 9), round(float(th), 9)))
    return sorted(out)


@pytest.mark.parametrize("seed", range(4))
def test_one_finger_frictionless_equals_every_determined_pose_checked_one_by_one(seed):
    """One finger, frictionless and load-free, a regular polygon with a free angle and centre:
    the planner's answer (a proof either way) equals the construction here -- the given angle
    and every flush angle with the turned shape's pair poses, and every three-vertex pose found
    by sampling and bisection -- each checked by the brute-force method: the nearest graspable
    one, or ``infeasible`` when none is (a single planar finger of three phalanges rarely holds
    a polygon without friction: these seeds are proofs of none). Instances with two parallel
    phalanges (a family) are drawn again."""
    rng = random.Random(700 + seed)
    wa = 0.3
    while True:
        fd = _finger(rng, 3)
        finger = Finger.model_validate(fd)
        shape = _regular(rng.choice((3, 4)), rng.uniform(0.15, 0.3), rng.uniform(0, math.pi))
        size = max(math.hypot(*x) for x in shape["vertices"])
        if _shape_pair_poses(finger, shape, complex(-3, -3), complex(3, 3))[1]:
            continue
        every = _oracle_triple_poses(finger, shape, math.pi, complex(-3, -3), complex(3, 3))
        if every:
            break
    cx, cy, th = rng.choice(every)
    given = th + rng.uniform(-0.5, 0.5) * wa
    target = complex(cx, cy) + 0.3 * size * complex(*(lambda a: (math.cos(a), math.sin(a)))(rng.uniform(0, 6.3)))
    base = _turn_shape(shape, given)
    lo, hi = target - complex(0.5 * size, 0.5 * size), target + complex(0.5 * size, 0.5 * size)
    triples = _oracle_triple_poses(finger, base, wa, lo, hi)
    poses = [(math.hypot(abs(complex(x, y) - target), size * t), t, complex(x, y)) for x, y, t in triples]
    for t in _flush_turns(finger, base, wa):
        poses += [(math.hypot(abs(complex(*c) - target), size * t), t, complex(*c))
                  for c in _shape_pair_poses(finger, _turn_shape(base, t), lo, hi)[0]]
    poses.sort(key=lambda p: p[0])
    assert poses  # the triple pose drawn lies in the region: the proof is not vacuous
    best = next((d for d, t, c in poses if _graspable(fd, _turn_shape(base, t), c, friction=0.0)), None)
    problem = {"hand": {"fingers": [fd]},
               "object": {**base, "offset": [target.real, target.imag],
                          "free": {"center": 0.5 * size, "angle": wa}},
               "options": {"time_limit": 60}}
    res = plan(problem, near_miss=False)
    assert res.stats["proof"] and res.stats["candidate_poses"] == len(triples), res.message
    _assert_nearest(problem, res, best)


def test_continuous_fingers_and_the_service_take_a_free_angle():
    """The routes that plan a free centre plan the free angle too: ``continuous`` at the binary
    twin's poses (local: ``feasible``), the service's plan and verify."""
    from fastapi.testclient import TestClient

    from api.core.config import Settings
    from api.web.app import create_app

    p = _turned("square_flush", 0.05, {"center": 0.02, "angle": 0.2})
    cont = copy.deepcopy(p)
    for f in cont["hand"]["fingers"]:
        f["controls"] = "continuous"
    res = plan(cont)
    assert res.method == "continuous" and res.status == "feasible", res.message
    assert res.grasps[0].to_dict()["object"]["angle"] == pytest.approx(0.0, abs=1e-9)
    _check_grasps(cont, res)
    with TestClient(create_app(Settings(workers=1, queue=4, max_time_limit=30))) as c:
        r = c.post("/v1/plan", json=p)
        assert r.status_code == 200, r.text
        body = r.json()
        g = body["grasps"][0]
        assert body["status"] == "optimal" and g["object"]["angle"] == pytest.approx(0.0, abs=1e-9)
        assert g["pose_distance"] == pytest.approx(math.sqrt(2) * 0.05, abs=10 * TOL)
        v = c.post("/v1/verify", json={"problem": p, "grasps": [g]})
        assert v.status_code == 200 and v.json()["reports"][0]["valid"]
        turned = {**g, "object": {**g["object"], "angle": 0.5}}
        v = c.post("/v1/verify", json={"problem": p, "grasps": [turned]})
        assert v.json()["reports"][0]["violations"][0]["kind"] == "pose"


def test_a_deadline_before_every_candidate_is_decided_is_no_proof():
    """One frictionless finger of K = 8 near a square with a free angle (about 12 s to prove):
    with a 1 s limit the answer stops near it and claims nothing (``timeout`` or ``feasible``,
    ``stopped_by: "time_limit"``), never ``infeasible``."""
    rng = random.Random(8)
    fd = _finger(rng, 8)
    p = {"hand": {"fingers": [fd]},
         "object": {**_regular(4, 0.3, 0.2), "offset": [0.6, 0.35], "free": {"center": 0.3, "angle": 0.3}},
         "options": {"time_limit": 1.0}}
    res = plan(p, near_miss=False)
    assert res.status in ("timeout", "feasible") and not res.stats["proof"], res.message
    assert res.stats["stopped_by"] == "time_limit" and res.wall_time < 3.0
    _check_grasps(p, res)


def test_a_sweep_over_the_free_angle_finds_the_flush_angle_once_the_range_reaches_it():
    from planner.batch.sweep import SweepSpec, run_point

    p = _turned("triangle_flush", 0.04, {"center": 0.02, "angle": 0.2})
    spec = SweepSpec.model_validate({"problem": p, "axes": [
        {"field": "object.free.angle", "values": [0.0, 0.02, 0.039, 0.2]}]})
    rows = [run_point(spec, i) for i in range(4)]
    # a range short of the flush angle by more than tol: proven empty; reaching it: found there
    assert [r["status"] for r in rows] == ["infeasible", "infeasible", "infeasible", "optimal"]
    assert rows[3]["found_object"]["angle"] == pytest.approx(0.0, abs=1e-9)
    assert rows[3]["pose_distance"] == pytest.approx(parse_problem(p).object.size * 0.04, abs=10 * TOL)


@pytest.mark.parametrize("objective", ["min_phalanges", "max_margin", "max_quality", "feasible"])
def test_every_objective_plans_a_free_angle(objective):
    """The best-of objectives over the region: every candidate decided (a pose's best proven
    there), so frictionless they are proven too; the one flush grasp is the answer."""
    p = _turned("triangle_flush", 0.04, {"center": 0.02, "angle": 0.2})
    res = plan(p, objective=objective)
    assert res.status == "optimal" and res.stats["proof"], res.message
    assert res.grasps[0].to_dict()["object"]["angle"] == pytest.approx(0.0, abs=1e-9)
    _check_grasps(p, res)


def test_the_vertex_prefilter_keeps_every_support_vertex_of_the_range():
    """planner.geometry.turns._cone_candidates against the support rule sampled: whenever a vertex
    is within tol of the least ``nu . x`` at some turn within the spread, it is a candidate (with
    a tolerance as large as a short edge too)."""
    from planner.geometry.turns import _cone_candidates

    rng = random.Random(3)
    for _ in range(40):
        w = np.array([complex(*x) for x in _regular(rng.choice((3, 4, 6)), rng.uniform(0.1, 1.0),
                                                   rng.uniform(0, 6.3))["vertices"]])
        spread, tol = rng.choice((0.0, 0.05, 0.4)), rng.choice((1e-6, 1e-2, 0.5))
        nu = np.exp(1j * np.array([rng.uniform(-math.pi, math.pi) for _ in range(50)]))
        cand = _cone_candidates(w, nu, spread, tol)
        for th in np.linspace(-spread, spread, 41):
            d = ((np.exp(1j * th) * w)[None, :] * np.conj(nu)[:, None]).real
            support = d <= d.min(axis=1, keepdims=True) + tol
            assert not (support & ~cand).any()


# -- what a review found (frictionless, load-free, a square between single-phalanx fingers) ------

_SQUARE = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]


def _bar(name: str, base: tuple[float, float], heading: float) -> dict:
    return {"name": name, "rho": 2.0, "omega": 2.0943951023931953, "phalanges": 1, "lengths": [3.0],
            "base": [base[0], base[1], 0.0], "heading": heading, "curl": "cw"}


def _square_between(fingers: list[dict], angle: float, free: dict) -> dict:
    return {"hand": {"fingers": fingers},
            "object": {"shape": "polygon", "vertices": _SQUARE, "offset": [0.0, 0.0], "angle": angle, "free": free},
            "options": {"time_limit": 30.0, "objective": "nearest"}}


#: x = -sqrt 2 and a line through (sqrt 2, 0) turned by 1e-6: the square pinched corner to corner
#: at angle pi/4 holds within the verifier's band (force residual 3.5e-6 < 1e-5) on a curve of
#: poses no three equations fix
_TILTED = [_bar("left", (-1.4142135623730951, -1.5), 1.5707963267948966),
           _bar("right", (1.4142120623730952, 1.49999999999925), -1.5707953267948966)]


def test_a_nearly_antiparallel_pair_is_no_proof_of_none():
    """It was ``infeasible`` with a proof; the fixed-angle search at pi/4 finds the grasp."""
    data = _square_between(_TILTED, 0.0, {"center": 0.1, "angle": 0.9})
    res = plan(data)
    assert res.status != "infeasible" and not res.stats.get("proof")
    assert "nearly antiparallel" in res.stats["not_enumerated"]
    pinned = _square_between(_TILTED, math.pi / 4, {"center": 0.1})
    held = plan(pinned)
    assert held.status == "optimal"
    grasp = held.to_dict()["grasps"][0]  # a grasp of the free problem, its distance from angle 0
    found = parse_problem({**data, "object": grasp["object"]}).object
    grasp["pose_distance"] = pose_distance(parse_problem(data).object, found)
    assert grasp["pose_distance"] > 1.0 and verify(data, grasp).valid


def test_a_nearly_antiparallel_pair_is_no_proof_of_the_nearest():
    """Two flush fingers at 0.85 beside the tilted pair: the answer was ``optimal`` at 0.7778
    while the pinch at pi/4 is 0.6865 away."""
    flush = [_bar("c", (1.7869037535954213, -0.23869431368718053), 2.4207963267948966),
             _bar("d", (-1.7869037535954213, 0.23869431368718053), -0.7207963267948966)]
    res = plan(_square_between(_TILTED + flush, 0.3, {"center": 0.1, "angle": 0.6}))
    assert res.status == "feasible" and not res.stats.get("proof")


def test_two_antiparallel_pairs_keep_their_own_widths():
    """A pair at normal 0.5 and gap 2 sqrt 2 (the square corner to corner) and a decoy pair at
    0.5 + 1e-6, gap 2 sqrt 2 - 1: one number made of angle and gap merged them and the grasp's
    width angle was lost (``infeasible``); now it is found, verified (no proof: the pairs are
    nearly antiparallel to each other)."""
    fingers = [_bar("d1", (-0.08315781760478635, -1.7546712555342423), 2.0707973267948967),
               _bar("d2", (0.08315781760478635, 1.7546712555342423), -1.0707953267948966),
               _bar("left", (-0.5219508532211867, -1.9943839416776488), 2.0707963267948966),
               _bar("right", (0.5219508532211867, 1.9943839416776488), -1.0707963267948966)]
    data = _square_between(fingers, 0.0, {"center": 0.1, "angle": 0.4})
    res = plan(data)
    assert res.status == "feasible"
    grasp = res.to_dict()["grasps"][0]
    assert grasp["pose_distance"] == pytest.approx(0.403614, abs=1e-5) and verify(data, grasp).valid
    alone = plan(_square_between(fingers[2:], 0.0, {"center": 0.1, "angle": 0.4}))
    assert alone.status == "optimal" and alone.stats["proof"]
    assert alone.to_dict()["grasps"][0]["pose_distance"] == pytest.approx(0.403614, abs=1e-5)


@pytest.mark.parametrize(("name", "turn"), [("square_flush", 0.05), ("triangle_flush", -0.04)])
def test_the_near_miss_searches_every_angle(name, turn):
    """A fixed pose turned off a flush grasp and moved by 1e-3 is infeasible; its near miss is
    over the box of half-width R and every angle (the contract's near miss), so it finds the
    bundled grasp back at its angle, proven nearest, and equals the free problem over that
    region planned directly."""
    base = problems.load(name)
    p = _turned(name, turn, {})
    del p["object"]["free"]
    p["object"]["offset"] = [base["object"].get("offset", [0, 0])[0] + 1e-3, base["object"].get("offset", [0, 0])[1]]
    # the near miss decided by its work budget alone: its time cap (a safety net) must not cut it on a busy machine
    p["options"] = {**p.get("options", {}), "near_miss_time_limit": 60}
    res = plan(p)
    assert res.status == "infeasible"
    miss = res.near_miss
    assert miss["proven"] and "stopped_by" not in miss, miss
    size = parse_problem(p).object.size
    assert miss["object"]["angle"] == pytest.approx(base["object"].get("angle", 0.0), abs=1e-9)
    assert miss["pose_distance"] <= math.hypot(1e-3, size * turn) + TOL
    free = copy.deepcopy(p)
    free["object"]["free"] = {"center": size, "angle": math.pi}
    direct = plan(free, near_miss=False)
    assert direct.status == "optimal"
    assert direct.grasps[0].to_dict()["pose_distance"] == pytest.approx(miss["pose_distance"], abs=TOL)
    rep = verify(free, miss["grasp"])
    assert rep.valid, rep.violations


def test_the_near_miss_of_an_ellipse_searches_its_angle_too():
    """An ellipse's angle is planned: its near miss searches the box and every angle, and finds
    the bundled grasp back at its angle, proven nearest."""
    p = problems.load("ellipse_two_fingers")
    p["object"]["angle"] = p["object"].get("angle", 0.0) + 0.05
    # the near miss decided by its work budget alone: its time cap (a safety net) must not cut it on a busy machine
    p["options"] = {**p.get("options", {}), "near_miss_time_limit": 60}
    res = plan(p)
    assert res.status == "infeasible"
    assert res.near_miss["proven"] is True and "stopped_by" not in res.near_miss, res.near_miss
    assert res.near_miss["region"]["angle"] == math.pi


def test_the_three_vertex_poses_of_a_many_vertex_polygon_stop_on_the_work_budget():
    """The bundled card (16 vertices, 4,096 vertex triples a line triple) with any angle: the
    three-vertex poses count their work, so a small budget stops them (no proof, the same on
    every machine) and the candidate angles are still decided in the time left."""
    p = problems.load("card_outline_pinch")
    p["object"]["free"] = {"center": 0.5, "angle": math.pi}
    p["options"] = {**p.get("options", {}), "time_limit": 30}
    res = plan(p, near_miss=False, work_budget=20_000)
    assert res.stats["stopped_by"] == "budget", res.stats
    assert "work budget" in res.stats["not_enumerated"]
    assert res.grasps and res.status == "feasible"
    _check_grasps(p, res)


def test_the_costly_candidates_are_searched_within_the_distance_of_the_grasps_found():
    """The bundled card (16 vertices) moved 0.3 R and turned 0.3 rad, any angle: the flush
    angles give a grasp first, and the widths and the three-vertex poses are then searched only
    within its pose distance (the box cut to it, the angle range to it over R), so the proof of
    the nearest is complete: ``optimal``, no farther than the bundled pose, verified."""
    p = problems.load("card_outline_pinch")
    size = parse_problem(p).object.size
    p["object"]["offset"] = [0.3 * size * 0.6, 0.3 * size * 0.8]
    p["object"]["angle"] = 0.3
    p["object"]["free"] = {"center": size, "angle": math.pi}
    p["options"] = {**p.get("options", {}), "time_limit": 60}
    res = plan(p, near_miss=False)
    assert res.status == "optimal" and res.stats["proof"], (res.message, res.stats)
    assert res.grasps[0].to_dict()["pose_distance"] <= math.hypot(0.3 * size, 0.3 * size) + TOL
    _check_grasps(p, res)


def test_the_service_answers_every_near_miss_and_draws_it_at_its_region():
    """Over HTTP: a polygon's near miss carries the region it searched (the box and every
    angle) and is drawn as a free pose of it (the verdict valid, not a ``pose`` fault at the
    given angle); an ellipse's too (its box and every angle, proven)."""
    from fastapi.testclient import TestClient

    from api.core.config import Settings
    from api.web.app import create_app
    from planner.draw.problem import render_problem

    square = _turned("square_flush", 0.05, {})
    del square["object"]["free"]
    square["object"]["offset"] = [1e-3, 0.0]
    ellipse = problems.load("ellipse_two_fingers")
    ellipse["object"]["angle"] = ellipse["object"].get("angle", 0.0) + 0.05
    # the near miss decided by its work budget alone: its time cap (a safety net) must not cut it on a busy machine
    for p in (square, ellipse):
        p["options"] = {**p.get("options", {}), "near_miss_time_limit": 60}
    with TestClient(create_app(Settings(workers=1, queue=4, max_time_limit=30))) as c:
        body = c.post("/v1/plan", json=square).json()
        miss = body["near_miss"]
        assert body["status"] == "infeasible" and miss["proven"], miss
        assert miss["region"] == {"center": pytest.approx(parse_problem(square).object.size), "angle": math.pi}
        svg = render_problem(square, body)
        assert "valid, " in svg and "INVALID" not in svg
        r = c.post("/v1/plan", json=ellipse)
        assert r.status_code == 200, r.text
        miss = r.json()["near_miss"]
        assert miss["proven"] and miss["region"]["angle"] == math.pi, miss
        svg = render_problem(ellipse, r.json())
        assert "valid, " in svg and "INVALID" not in svg
