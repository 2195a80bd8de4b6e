"""Free angle of an ellipse (docs/contract.md, free pose; docs/proofs.md, free angle of an
ellipse): an ellipse's or elliptic cylinder's angle planned with its centre.

Frictionless and load-free the candidates are every determined pose (two antiparallel contacts:
a width angle in closed form; three contacts: the roots of ``G(theta)``, isolated with certified
bounds), so ``nearest`` is a proof; the answers are checked against a brute force written here
(a dense angle grid refined by ``scipy.optimize.brentq`` per triple of segments of every one of
the 4^K patterns, each pose decided by the brute-force method and its grasp verified)."""

from __future__ import annotations

import copy
import itertools
import math
import random
import time

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.optimize import brentq, minimize_scalar
from test_free_pose import _assert_nearest, _check_grasps, _finger

import problems
from planner import plan, verify
from planner.geometry.ellipse_turns import ellipse_triple_poses, isolate_roots, single_contact_turns, width_turns
from planner.geometry.kinematics import junctions
from planner.geometry.shapes import EllipseSection
from planner.model.pose import pose_distance
from planner.model.schema import Finger, parse_problem

TOL = 1e-6


def _bundled(turn: float, shift: complex, free: dict) -> dict:
    p = problems.load("ellipse_two_fingers")
    p["object"]["angle"] = p["object"].get("angle", 0.0) + turn
    c = p["object"]["center"]
    p["object"]["center"] = [c[0] + shift.real, c[1] + shift.imag]
    p["object"]["free"] = free
    p.setdefault("options", {})["time_limit"] = 30
    return p


def test_the_bundled_ellipse_turned_and_moved_is_found_back_at_its_angle():
    """Turned by 0.05 and moved by (0.01, -0.005), free angle 0.2 and centre 0.03: the two
    phalanges are the minor axis's width apart only at the bundled angle (a double root of the
    width equation, solved exactly), where the centre slides along them: found there, the
    centre's nearest point on that segment, ``optimal``, verified; it fails with ``pose`` once
    turned out of the range."""
    p = _bundled(0.05, complex(0.01, -0.005), {"center": 0.03, "angle": 0.2})
    t0 = time.monotonic()
    res = plan(p)
    elapsed = time.monotonic() - t0
    assert res.status == "optimal" and res.stats["proof"] and res.stats["stopped_by"] == "", res.message
    g = res.grasps[0].to_dict()
    assert g["object"]["angle"] == pytest.approx(0.0, abs=1e-12)
    assert g["object"]["center"] == pytest.approx([0.01, 0.0], abs=1e-9)
    size = parse_problem(p).object.size
    assert g["pose_distance"] == pytest.approx(math.hypot(0.005, size * 0.05), abs=1e-9)
    _check_grasps(p, res)
    out = copy.deepcopy(g)
    out["object"]["angle"] = p["object"]["angle"] + 0.25
    rep = verify(p, out)
    assert not rep.valid and rep.violations[0].kind == "pose"
    assert elapsed < 20.0
    # the elliptic cylinder turns the same way
    q = copy.deepcopy(p)
    q["object"] = {**{k: v for k, v in q["object"].items() if k != "z"}, "shape": "elliptic_cylinder",
                   "z_min": -0.5, "z_max": 0.5}
    res = plan(q)
    assert res.status == "optimal", res.message
    assert res.grasps[0].to_dict()["pose_distance"] == pytest.approx(math.hypot(0.005, size * 0.05), abs=1e-9)
    _check_grasps(q, res)
    # a range short of the bundled angle: none there, a proof either way
    narrow = _bundled(0.05, complex(0.01, -0.005), {"center": 0.03, "angle": 0.03})
    res = plan(narrow, near_miss=False)
    assert res.status in ("optimal", "infeasible") and res.stats["proof"], res.message
    _check_grasps(narrow, res)


def test_a_zero_box_turns_the_ellipse_about_its_given_centre():
    """The centre fixed (a zero box), one contact fixes the angle (closed form): found back at
    the bundled angle when the centre is where the bundled grasp has it."""
    p = _bundled(-0.07, 0j, {"angle": 0.2})
    res = plan(p)
    assert res.status == "optimal" and res.stats["proof"], res.message
    g = res.grasps[0].to_dict()
    assert g["object"]["angle"] == pytest.approx(0.0, abs=1e-12)
    assert g["pose_distance"] == pytest.approx(1.2 * 0.07, abs=1e-9)
    _check_grasps(p, res)


def test_a_round_ellipse_has_no_angle_and_the_others_take_one():
    hand = {"fingers": [{"name": "f", "rho": 2, "omega": 2, "phalanges": 3}]}
    with pytest.raises(ValidationError) as err:
        parse_problem({"hand": hand, "object": {"shape": "ellipse", "center": [0, 0], "semi_axes": [1.0, 1.0],
                                                "free": {"angle": 0.3}}})
    assert "object.free.angle" in str(err.value)
    for method in ("enumeration", "auto"):
        ok = parse_problem({"hand": hand, "object": {"shape": "ellipse", "center": [0, 0], "semi_axes": [2.0, 1.0],
                                                     "free": {"angle": 0.3}}, "options": {"method": method}})
        assert ok.free_keys == ("angle",)


# -- the geometry against closed forms and constructions ---------------------------------------


def _support(A: float, B: float, angle, nu: complex):
    """The textbook support value ``sqrt(A^2 (nu . u)^2 + B^2 (nu . v)^2)`` (``angle``: a number
    or an array)."""
    u = np.exp(1j * np.asarray(angle, dtype=float))
    return np.sqrt(A * A * ((nu * np.conj(u)).real) ** 2 + B * B * ((nu * np.conj(1j * u)).real) ** 2)


@pytest.mark.parametrize("seed", range(10))
def test_width_and_single_contact_turns_are_where_the_support_function_says(seed):
    rng = random.Random(seed)
    A, B, phi = rng.uniform(0.3, 2.0), rng.uniform(0.3, 2.0), rng.uniform(-3, 3)
    n = complex(math.cos(rng.uniform(0, 6.3)), math.sin(rng.uniform(0, 6.3)))
    n /= abs(n)
    d = 2 * rng.uniform(min(A, B), max(A, B))
    got = width_turns(A, B, phi, np.array([n]), np.array([d]), 1e-9)
    assert len(got) == 2 and all(-math.pi / 2 < t <= math.pi / 2 for t in got)
    for t in got:
        assert 2 * _support(A, B, phi + t, n) == pytest.approx(d, abs=1e-12)
        # the verifier's section agrees: its least and largest n . x are d apart
        sec = EllipseSection(0j, (A, B), phi + t)
        lo = sec.support(np.array([n]), np.array([1j * n]), 1e-9)[0][0]
        hi = -sec.support(np.array([-n]), np.array([1j * n]), 1e-9)[0][0]
        assert hi - lo == pytest.approx(d, abs=1e-12)
    # a width beyond the range: none; the extreme: one turn, exact
    assert not len(width_turns(A, B, phi, np.array([n]), np.array([2 * max(A, B) + 1e-3]), 1e-9))
    one = width_turns(A, B, phi, np.array([n]), np.array([2 * min(A, B)]), 1e-9)
    assert len(one) == 1 and 2 * _support(A, B, phi + one[0], n) == pytest.approx(2 * min(A, B), abs=1e-14)
    # a line at distance s from the fixed centre: touched at the turns where s_theta = s
    c = complex(rng.uniform(-1, 1), rng.uniform(-1, 1))
    s = rng.uniform(min(A, B), max(A, B))
    t_dir = 1j * n
    p = c - s * n + rng.uniform(-1, 1) * t_dir  # the line n . (x - p) = 0, the centre s on its n side
    got = single_contact_turns(A, B, phi, c, np.array([p]), np.array([t_dir]), 1e-9)
    assert len(got) >= 2
    for t in got:
        side = [_support(A, B, phi + t, sg * n) - ((c - p) * (sg * n).conjugate()).real for sg in (1, -1)]
        assert min(abs(x) for x in side) <= 1e-12


def test_root_isolation_finds_simple_and_double_roots_and_flags_a_triple_one():
    """``isolate_roots`` on functions with known roots: ``sin(k x) - y`` (simple roots, found to
    1e-12), ``(cos x - cos x0)^2`` (a double root at ``+-x0``, where a frictionless three-contact
    grasp of an ellipse lies: its moment is ``G'``; found through the convex cells), ``(x -
    x0)^3`` (a triple root: unresolved, no proof) and 0 (flat: unresolved)."""
    k = np.array([1.0, 3.0, 7.0])
    y = np.array([0.3, -0.8, 0.05])

    def f(i, x):
        return np.sin(k[i] * x) - y[i], k[i] * np.cos(k[i] * x), -k[i] ** 2 * np.sin(k[i] * x)

    rs, rx, bs, _bx = isolate_roots(f, 3, -math.pi / 2, math.pi / 2, k, k * k, k ** 3, 1e-15)
    assert not len(bs)
    for i in range(3):
        expected = []
        for m in range(-5, 6):
            for base in (math.asin(y[i]), math.pi - math.asin(y[i])):
                x = (base + 2 * math.pi * m) / k[i]
                if -math.pi / 2 <= x <= math.pi / 2:
                    expected.append(x)
        got = np.sort(rx[rs == i])
        got = got[np.r_[True, np.diff(got) > 1e-9]]
        assert got == pytest.approx(sorted(expected), abs=1e-12)
    x0 = 0.4

    def g(i, x):
        d = np.cos(x) - math.cos(x0)
        return d * d, -2 * np.sin(x) * d, 2 * np.sin(x) ** 2 - 2 * np.cos(x) * d

    rs, rx, bs, bx = isolate_roots(g, 1, -math.pi / 2, math.pi / 2, 4.0, 8.0, 16.0, 1e-15)
    assert not len(bs)
    got = np.sort(rx)
    got = got[np.r_[True, np.diff(got) > 1e-6]]
    assert got == pytest.approx([-x0, x0], abs=1e-7)

    def cube(i, x):
        return (x - x0) ** 3, 3 * (x - x0) ** 2, 6 * (x - x0)

    rs, rx, bs, bx = isolate_roots(cube, 1, -1.0, 1.0, 12.0, 12.0, 6.0, 1e-15)
    assert len(bs) and np.all(np.abs(bx - x0) < 1e-6)

    def flat(i, x):
        return np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)

    rs, rx, bs, bx = isolate_roots(flat, 1, -1.0, 1.0, 1.0, 1.0, 1.0, 1e-15)
    assert len(bs) and not len(rs)


@pytest.mark.parametrize("seed", range(30))
def test_three_tangent_lines_give_the_pose_back(seed):
    """A random ellipse at a random pose, three lines tangent to it through segments about the
    tangency points: the pose is among ``ellipse_triple_poses``' answers, to 1e-10 (the input's
    own rounding, amplified by the lines' angles)."""
    rng = random.Random(seed)
    A, B, phi = rng.uniform(0.3, 2.0), rng.uniform(0.3, 2.0), rng.uniform(-3, 3)
    c0, th0 = complex(rng.uniform(-1, 1), rng.uniform(-1, 1)), rng.uniform(-1.5, 1.5)
    sec = EllipseSection(c0, (A, B), phi + th0)
    P, T, L = [], [], []
    for k in range(3):
        a = rng.uniform(-0.8, 0.8) + k * 2 * math.pi / 3
        nu = complex(math.cos(a), math.sin(a))
        x = sec.boundary_point(nu)
        t = 1j * nu * rng.choice((1, -1))
        length = rng.uniform(1.0, 3.0)
        P.append(x - rng.uniform(0.1, length - 0.1) * t)
        T.append(t)
        L.append(length)
    c, turn, _row, unresolved = ellipse_triple_poses(A, B, phi, np.array([P]), np.array([T]), np.array([L]), 1e-9)
    assert unresolved == 0
    err = min(abs(ci - c0) + abs(math.remainder(ti - th0, math.pi)) for ci, ti in zip(c, turn, strict=True))
    assert err < 1e-10


# -- the planner against a brute force ---------------------------------------------------------


def _segments(fd: dict) -> list[list[tuple[complex, complex]]]:
    """The extended segments of every one of the finger's 4^K patterns."""
    f = Finger.model_validate(fd)
    K = f.phalanges
    out = []
    for bits in itertools.product((0, 1), repeat=2 * K):
        u, v = bits[:K], bits[K:]
        x = junctions(f, u, v)
        out.append([(complex(x[k]), complex(x[k + 1])) for k in range(K) if u[k]])
    return out


def _configurations(fds: list[dict]) -> list[list[tuple[complex, complex]]]:
    per = [_segments(fd) for fd in fds]
    return [sum(combo, []) for combo in itertools.product(*per)]


def _oracle_poses(fds: list[dict], A: float, B: float, phi: float, lo_t: float, hi_t: float,
                  lo: complex, hi: complex) -> tuple[list[tuple[float, complex]], bool]:
    """Every pose (turn in ``[lo_t, hi_t]``, centre in the box) at which the ellipse touches the
    lines of three segments of one configuration (any sides), the support points' feet on the
    segments: the third equation's residual, the centre from the other two, on a grid of 3000
    turns, each sign change refined by brentq. And whether some configuration has two parallel
    segments (a width angle's family: the caller draws again)."""
    grid = np.linspace(lo_t, hi_t, 3000)
    triples = set()
    parallel = False

    def along(s1, s2) -> bool:  # parallel segments
        (a, b), (c, d) = s1, s2
        return abs(((b - a).conjugate() * (d - c)).imag) <= 1e-6 * abs(b - a) * abs(d - c)

    for segs in _configurations(fds):
        for s1, s2 in itertools.combinations(segs, 2):
            t = (s1[1] - s1[0]) / abs(s1[1] - s1[0])
            if along(s1, s2) and abs(((s2[0] - s1[0]) * t.conjugate()).imag) > 1e-9:
                parallel = True  # parallel lines apart (collinear ones are one line: one equation)
        for trio in itertools.combinations(segs, 3):
            if any(along(x, y) for x, y in itertools.combinations(trio, 2)):
                continue  # one line twice (one equation), or two facing: a width angle
            triples.add(tuple(sorted(trio, key=lambda s: (s[0].real, s[0].imag, s[1].real, s[1].imag))))
    out = []
    for trio in triples:
        ts = [(q - p) / abs(q - p) for p, q in trio]
        for sides in itertools.product((1, -1), repeat=3):
            nus = [s * 1j * t for s, t in zip(sides, ts, strict=True)]
            # the two least parallel lines fix the centre
            order = max(((0, 1, 2), (1, 2, 0), (2, 0, 1)), key=lambda o: abs((nus[o[0]].conjugate() * nus[o[1]]).imag))
            i1, i2, i3 = order
            det = (nus[i1].conjugate() * nus[i2]).imag
            if abs(det) < 1e-9:
                continue

            def centre(th, nus=nus, i1=i1, i2=i2, det=det, trio=trio):
                r1 = _support(A, B, phi + th, nus[i1]) + (trio[i1][0] * nus[i1].conjugate()).real
                r2 = _support(A, B, phi + th, nus[i2]) + (trio[i2][0] * nus[i2].conjugate()).real
                # u . c = r1, v . c = r2
                u, v = nus[i1], nus[i2]
                return (r1 * v.imag - r2 * u.imag) / det + 1j * (u.real * r2 - v.real * r1) / det

            def third(th, nus=nus, i3=i3, trio=trio, centre=centre):
                c = centre(th)
                return ((c - trio[i3][0]) * nus[i3].conjugate()).real - _support(A, B, phi + th, nus[i3])

            vals = third(grid)
            cands: list[float] = []
            # tangencies (a double root: where a frictionless three-contact grasp lies, the
            # moment being G'): local minima of |residual| without a sign change, minimised
            av = np.abs(vals)
            for k in np.flatnonzero((av[1:-1] <= av[:-2]) & (av[1:-1] <= av[2:])) + 1:
                if vals[k - 1] * vals[k + 1] <= 0:
                    continue
                m = minimize_scalar(lambda x, third=third: abs(float(third(x))), bounds=(grid[k - 1], grid[k + 1]),
                                    method="bounded", options={"xatol": 1e-14})
                if abs(float(third(m.x))) <= 1e-9:
                    cands.append(float(m.x))
            for k in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) <= 0):
                a, b = float(grid[k]), float(grid[k + 1])
                fa, fb = float(third(a)), float(third(b))  # scalar values (the grid's may round otherwise)
                cands.append(brentq(third, a, b, xtol=1e-15) if fa * fb < 0 else a if abs(fa) <= abs(fb) else b)
            for th in cands:
                if abs(third(th)) > 1e-9:
                    continue
                c = complex(centre(th))
                if not (lo.real - TOL <= c.real <= hi.real + TOL and lo.imag - TOL <= c.imag <= hi.imag + TOL):
                    continue
                sec = EllipseSection(c, (A, B), phi + th)
                feet = True
                for (p, q), nu in zip(trio, nus, strict=True):
                    x = sec.boundary_point(nu)
                    t = (q - p) / abs(q - p)
                    f = ((x - p) * t.conjugate()).real
                    feet &= -TOL <= f <= abs(q - p) + TOL
                if feet:
                    out.append((float(th), c))
    # one pose once
    uniq: list[tuple[float, complex]] = []
    for th, c in sorted(out, key=lambda x: (x[0], x[1].real)):
        if not any(abs(th - u) < 1e-9 and abs(c - v) < 1e-9 for u, v in uniq):
            uniq.append((th, c))
    return uniq, parallel


def _held(problem: dict, turn: float, c: complex):
    """The brute-force method's grasp at the fixed pose (the given angle turned by ``turn``, the
    centre at ``c``), verified at the free problem, or None."""
    fixed = copy.deepcopy(problem)
    obj = fixed["object"]
    obj.pop("free")
    obj["angle"] = obj["angle"] + turn
    obj["center"] = [c.real, c.imag]
    # the brute force plans one finger; two: the enumeration (exact at a fixed pose)
    method = "bruteforce" if len(problem["hand"]["fingers"]) == 1 else "enumeration"
    fixed["options"] = {"method": method, "time_limit": 60, "near_miss": False, "objective": "feasible"}
    res = plan(fixed)
    if not res.grasps:
        return None
    g = res.grasps[0].to_dict()
    g["object"] = dict(obj)
    g["pose_distance"] = pose_distance(parse_problem(problem).object, parse_problem(fixed).object)
    assert verify(problem, g).valid
    return g


def _draw(rng: random.Random, fingers: int) -> tuple[list[dict], float, float, float, float, complex]:
    """Fingers, semi-axes and a pose (turn, centre) at which some configuration's three lines touch
    the ellipse with the feet on the segments (redrawn until there is one and no configuration has
    two parallel segments)."""
    while True:
        if fingers == 1:
            fds = [_finger(rng, 3)]
        else:
            fds = [{**_finger(rng, 2), "name": "a"},
                   {**_finger(rng, 2), "name": "b", "base": [rng.uniform(0.8, 1.6), rng.uniform(-0.2, 0.2), 0.0],
                    "heading": math.pi + rng.uniform(-0.3, 0.3)}]
        A, B = rng.uniform(0.15, 0.35), rng.uniform(0.15, 0.35)
        if abs(A - B) < 0.03:
            continue
        phi = rng.uniform(-1.5, 1.5)
        every, parallel = _oracle_poses(fds, A, B, phi, -math.pi / 2, math.pi / 2, complex(-4, -4), complex(4, 4))
        if every and not parallel:
            th, c = rng.choice(every)
            return fds, A, B, phi, th, c


@pytest.mark.parametrize(("fingers", "seed"), [(1, s) for s in range(6)] + [(2, s) for s in range(4)])
def test_frictionless_nearest_equals_a_brute_force_over_every_configuration(fingers, seed):
    """Random one- and two-finger hands, frictionless and load-free, an ellipse posed where three
    lines of a configuration touch it, then given turned and moved off that pose with a free angle
    and centre: the planner's answer (a proof either way) equals the brute force's -- every
    three-contact pose in the region (brentq on a dense grid, per triple of segments of every
    configuration), each decided by the brute-force method (two fingers: the enumeration, at
    that fixed pose) and its grasp verified: the nearest graspable one, or ``infeasible``."""
    rng = random.Random(900 + 10 * fingers + seed)
    fds, A, B, phi, th, c = _draw(rng, fingers)
    size = max(A, B)
    wa = 0.3
    turn_off = rng.uniform(-0.5, 0.5) * wa
    target = c + 0.3 * size * complex(math.cos(rng.uniform(0, 6.3)), math.sin(rng.uniform(0, 6.3)))
    given = phi + th + turn_off  # the pose drawn lies in the region
    problem = {"hand": {"fingers": fds},
               "object": {"shape": "ellipse", "center": [target.real, target.imag], "semi_axes": [A, B],
                          "angle": given, "free": {"center": 0.5 * size, "angle": wa}},
               "options": {"time_limit": 120}}
    half = complex(0.5 * size, 0.5 * size)
    poses, parallel = _oracle_poses(fds, A, B, given, -wa, wa, target - half, target + half)
    assert not parallel and poses
    ranked = sorted((math.hypot(abs(cc - target), size * t), t, cc) for t, cc in poses)
    best = next((d for d, t, cc in ranked if _held(problem, t, cc) is not None), None)
    res = plan(problem, near_miss=False)
    print(f"oracle: {len(poses)} pose(s), nearest graspable {best}; planner {res.status} {res.message}")
    assert res.stats["proof"], (res.message, res.stats)
    _assert_nearest(problem, res, best)
    if best is None:  # every pose of the region was a candidate (none cut by a distance found)
        assert res.stats["candidate_poses"] == len(poses), res.stats


# -- what is not proven ------------------------------------------------------------------------


def test_a_width_angles_undecided_family_is_named():
    """Frictionless, any angle: at a width angle the two antiparallel contacts make a couple, so
    a family's nearest free point holds no grasp and one farther along it may: no proof, and
    the answer says so (``stopped_by: "family"``, not the friction's ``"angle"``)."""
    p = problems.load("ellipse_two_fingers")
    p["object"].update({"center": [0.1436780107959107, 0.33008579068740623], "angle": 0.011908639041805502,
                        "free": {"center": 1.2, "angle": math.pi}})
    p["options"] = {**p.get("options", {}), "near_miss": False}
    res = plan(p)
    assert res.status == "feasible" and not res.stats["proof"], res.message
    assert res.stats["stopped_by"] == "family" and "segment of centres" in res.message, res.message
    _check_grasps(p, res)


def test_with_friction_the_angle_is_feasible_at_best():
    """With friction two contacts hold on a curve of poses: ``feasible`` at best, ``stopped_by:
    "angle"``, every grasp verified."""
    p = _bundled(0.05, complex(0.01, -0.005), {"center": 0.03, "angle": 0.2})
    p["options"]["friction"] = 0.5
    res = plan(p, near_miss=False)
    assert res.status in ("feasible", "timeout") and not res.stats["proof"], res.message
    assert res.stats["stopped_by"] == "angle"
    assert res.grasps
    _check_grasps(p, res)


def _big(**options) -> dict:
    """One frictionless finger of K = 8 near an ellipse, any angle (many line triples)."""
    rng = random.Random(8)
    fd = _finger(rng, 8)
    return {"hand": {"fingers": [fd]},
            "object": {"shape": "ellipse", "center": [0.6, 0.35], "semi_axes": [0.35, 0.2], "angle": 0.2,
                       "free": {"center": 0.3, "angle": math.pi}},
            "options": {"time_limit": 60.0, **options}}


def test_a_deadline_or_the_work_budget_stops_it_without_a_proof():
    p = _big(time_limit=1.0)
    res = plan(p, near_miss=False)
    assert res.status in ("timeout", "feasible") and not res.stats["proof"], res.message
    assert res.stats["stopped_by"] == "time_limit" and res.wall_time < 4.0
    _check_grasps(p, res)
    q = _big()
    res = plan(q, near_miss=False, work_budget=3_000)
    assert res.status in ("timeout", "feasible") and not res.stats["proof"], res.message
    assert res.stats["stopped_by"] == "budget"
    again = plan(q, near_miss=False, work_budget=3_000)
    assert again.stats["work"] == res.stats["work"] and again.status == res.status
    _check_grasps(q, res)


def test_the_near_miss_of_an_ellipse_searches_its_angle():
    """The bundled ellipse turned by 0.05 at a fixed pose is infeasible; its near miss now
    searches every angle too and finds the bundled grasp back, proven nearest."""
    p = problems.load("ellipse_two_fingers")
    p["object"]["angle"] = 0.05
    # the near miss decided by its work budget alone: its time cap (a safety net) must not cut it on a busy machine
    p["options"] = {**p.get("options", {}), "near_miss_time_limit": 60}
    res = plan(p)
    assert res.status == "infeasible"
    miss = res.near_miss
    assert miss["proven"] and "stopped_by" not in miss, miss
    assert miss["region"] == {"center": pytest.approx(1.2), "angle": math.pi}
    assert miss["object"]["angle"] == pytest.approx(0.0, abs=1e-12)
    assert miss["pose_distance"] == pytest.approx(1.2 * 0.05, abs=1e-9)


def _held_by_three_bars(rng: random.Random) -> tuple[list[dict], float, float, float, complex]:
    """Three single-phalanx fingers tangent to an ellipse (semi-axes, angle, centre) at three
    points whose normals meet in one point and positively span the plane: a frictionless grasp
    (forces balance, and the moments about that point vanish)."""
    while True:
        A, B = rng.uniform(0.2, 0.4), rng.uniform(0.2, 0.4)
        if abs(A - B) < 0.05:
            continue
        phi, c0 = rng.uniform(-1.5, 1.5), complex(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5))
        rot = complex(math.cos(phi), math.sin(phi))
        # a point inside the evolute: four normals pass through it
        o = 0.3 * abs(A * A - B * B) / max(A, B) * complex(math.cos(rng.uniform(0, 6.3)), math.sin(rng.uniform(0, 6.3)))

        def miss(t, o=o, A=A, B=B):  # the normal at the boundary point of parameter t misses o by this much
            x, n = complex(A * math.cos(t), B * math.sin(t)), complex(math.cos(t) / A, math.sin(t) / B)
            return ((o - x) * n.conjugate()).imag

        grid = np.linspace(0, 2 * math.pi, 2001)
        vals = [miss(t) for t in grid]
        feet = [brentq(miss, grid[k], grid[k + 1]) for k in range(2000) if vals[k] * vals[k + 1] < 0]
        for trio in itertools.combinations(feet, 3):
            pts = [c0 + rot * complex(A * math.cos(t), B * math.sin(t)) for t in trio]
            nus = [-rot * complex(math.cos(t) / A, math.sin(t) / B) for t in trio]  # inward: on the object's side
            nus = [n / abs(n) for n in nus]
            lam = [(nus[(i + 1) % 3].conjugate() * nus[(i + 2) % 3]).imag for i in range(3)]
            if not (all(x > 0.05 for x in lam) or all(x < -0.05 for x in lam)):
                continue
            fds = []
            for i, (x, nu) in enumerate(zip(pts, nus, strict=True)):
                t = 1j * nu
                # short enough not to reach the other tangent lines (the triangle's corners)
                reach = []
                for j in range(3):
                    if j != i:
                        tj = 1j * nus[j]
                        det = (t.conjugate() * tj).imag
                        s = ((pts[j] - x).conjugate() * tj).imag / -det if abs(det) > 1e-9 else math.inf
                        reach.append(abs(s))
                s1, s2 = rng.uniform(0.2, 0.45) * min(reach), rng.uniform(0.2, 0.45) * min(reach)
                start = x - s1 * t
                fds.append({"name": f"bar{i}", "rho": 2.0, "omega": rng.uniform(1.0, 2.5), "phalanges": 1,
                            "lengths": [s1 + s2], "base": [start.real, start.imag, 0.0],
                            "heading": math.atan2(t.imag, t.real), "curl": "cw"})
            return fds, A, B, phi, c0


@pytest.mark.parametrize("seed", range(6))
def test_three_bars_holding_an_ellipse_are_found_back_as_the_brute_force_says(seed):
    """Three fingers tangent to a posed ellipse where it balances frictionless; the ellipse given
    turned and moved off that pose with a free angle and centre: the planner's nearest (a proof)
    is the brute force's (every three-contact pose of every configuration, decided by the
    enumeration at that pose, its grasp verified), and no farther than the constructed pose."""
    rng = random.Random(1300 + seed)
    fds, A, B, phi, c0 = _held_by_three_bars(rng)
    size = max(A, B)
    wa = 0.3
    turn_off = rng.uniform(-0.5, 0.5) * wa
    target = c0 + 0.3 * size * complex(math.cos(rng.uniform(0, 6.3)), math.sin(rng.uniform(0, 6.3)))
    given = phi - turn_off
    problem = {"hand": {"fingers": fds},
               "object": {"shape": "ellipse", "center": [target.real, target.imag], "semi_axes": [A, B],
                          "angle": given, "free": {"center": 0.5 * size, "angle": wa}},
               "options": {"time_limit": 120}}
    assert _held(problem, turn_off, c0) is not None  # the construction is a grasp
    half = complex(0.5 * size, 0.5 * size)
    poses, parallel = _oracle_poses(fds, A, B, given, -wa, wa, target - half, target + half)
    assert not parallel and poses
    ranked = sorted((math.hypot(abs(cc - target), size * t), t, cc) for t, cc in poses)
    best = next((d for d, t, cc in ranked if _held(problem, t, cc) is not None), None)
    assert best is not None and best <= math.hypot(abs(c0 - target), size * turn_off) + TOL
    res = plan(problem, near_miss=False)
    print(f"oracle: {len(poses)} pose(s), nearest graspable {best}; planner {res.status} {res.message}")
    assert res.stats["proof"], (res.message, res.stats)
    _assert_nearest(problem, res, best)
