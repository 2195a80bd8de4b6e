"""Free radius and the nearest radius (docs/contract.md, free pose, nearest radius).

The answers are checked against independent constructions: one finger, load-free and
frictionless, the catalog's rows (planner.solve.catalog: every graspable centre and radius of a
finger) of a radius in the range, the nearest centre in the box; with friction, every pair and
triple of tangent phalanges and every antiparallel pair of the 4^K patterns, each as its set of
(centre, radius) sampled and refined by bisection, its nearest point decided by the brute-force
method at that fixed pose."""

from __future__ import annotations

import copy
import itertools
import json
import math
import random

import numpy as np
import pytest
from pydantic import ValidationError
from test_free_pose import _assert_nearest, _catalog_nearest_in, _finger_with_circles

import problems
from planner import plan, verify
from planner.geometry.kinematics import junctions
from planner.model.schema import Finger, parse_problem
from planner.solve.catalog import catalog

TOL = 1e-6


def _problem(finger: dict, center: complex, radius: float, half: float, wr: float, **options) -> dict:
    return {"name": "free-radius", "hand": {"fingers": [finger]},
            "object": {"shape": "circle", "center": [center.real, center.imag], "radius": radius,
                       "free": {"center": half, "radius": wr}},
            "options": {"time_limit": 60, **options}}


def _check(problem: dict, res) -> None:
    for g in res.grasps:
        gd = g.to_dict()
        assert abs(gd["object"]["radius"] - problem["object"]["radius"]) <= problem["object"]["free"]["radius"] + TOL
        assert verify(problem, gd).valid


@pytest.mark.parametrize("seed", range(6))
def test_one_finger_nearest_over_a_radius_range_equals_the_catalogs(seed):
    """A circle row's radius off by up to 4 %, the range +-5 %, the centre moved off by 0.3 R:
    the nearest pose is the nearest catalog row of a radius in the range (load-free, frictionless)."""
    rng = random.Random(200 + seed)
    finger, rows, circles = _finger_with_circles(rng, rng.randint(4, 6))
    row = rng.choice(circles)
    r = row["radius"] * (1 + rng.uniform(-0.04, 0.04))
    a = rng.uniform(0, 2 * math.pi)
    target = complex(row["center_x"], row["center_y"]) + 0.3 * r * complex(math.cos(a), math.sin(a))
    problem = _problem(finger, target, r, r, 0.05 * r)
    res = plan(problem)
    expected = _catalog_nearest_in(rows, r - 0.05 * r, r + 0.05 * r, target, r)
    assert expected is not None
    assert res.status == "optimal", res.message
    assert res.grasps[0].candidate.pose_distance == pytest.approx(expected, abs=10 * TOL)
    _check(problem, res)


@pytest.mark.parametrize("k", [5, 6])
def test_one_finger_antiparallel_families_over_a_radius_range_equal_the_catalogs(k):
    """omega = pi / 2: the catalog's family rows (segments of centres between antiparallel
    phalanges), the radius off by up to 4 %: the nearest is the catalog's, rows and families alike."""
    finger = {"name": "f", "rho": 2.0, "omega": math.pi / 2, "phalanges": k}
    rows = catalog(finger, k)
    rng = random.Random(k)
    for row in rng.sample([r for r in rows if r["kind"] == "family"], 2):
        r = row["radius"] * (1 + rng.uniform(-0.04, 0.04))
        a = rng.uniform(0, 2 * math.pi)
        target = complex(row["center_x"], row["center_y"]) + 0.3 * r * complex(math.cos(a), math.sin(a))
        problem = _problem(finger, target, r, r, 0.05 * r)
        res = plan(problem)
        assert res.status == "optimal", res.message
        assert res.stats["families"].get("antiparallel")
        expected = _catalog_nearest_in(rows, 0.95 * r, 1.05 * r, target, r)
        assert res.grasps[0].candidate.pose_distance == pytest.approx(expected, abs=10 * TOL)
        _check(problem, res)


def test_one_finger_proof_over_a_region_and_radius_range_with_no_graspable_pose():
    rng = random.Random(7)
    finger, rows, _circles = _finger_with_circles(rng, 5)
    r = rows[0]["radius"]
    far = complex(rows[0]["center_x"], rows[0]["center_y"]) + complex(3 * r, -2 * r)
    assert _catalog_nearest_in(rows, 0.95 * r, 1.05 * r, far, 0.5 * r) is None
    res = plan(_problem(finger, far, r, 0.5 * r, 0.05 * r))
    assert res.status == "infeasible", res.message
    assert not res.grasps


def _segments(finger: Finger):
    K = finger.phalanges
    for bits in itertools.product((0, 1), repeat=2 * K):
        u, v = bits[:K], bits[K:]
        x = junctions(finger, u, v)
        yield [(complex(x[k]), complex(x[k + 1])) for k in range(K) if u[k]]


def _dist(c: complex, a: complex, b: complex) -> float:
    d = b - a
    t = min(max(((c - a) * d.conjugate()).real / abs(d) ** 2, 0.0), 1.0)
    return abs(a + t * d - c)


def _nearest_on(line, ok, s_lo: float, s_hi: float, target: complex) -> float | None:
    """The ``s`` in ``[s_lo, s_hi]`` where ``ok`` holds whose centre ``line(s)[0]`` is nearest
    to ``target``: the projection if it is ok, else the ends of the ok runs of 2001 samples
    refined by bisection."""
    (c0, _r0), (c1, _r1) = line(0.0), line(1.0)
    d = c1 - c0
    s_star = s_lo if abs(d) == 0 else min(max(((target - c0) * d.conjugate()).real / abs(d) ** 2, s_lo), s_hi)
    if ok(s_star):
        return s_star
    grid = np.linspace(s_lo, s_hi, 2001)
    flags = [ok(s) for s in grid]
    best = None
    for i in range(len(grid)):
        if not flags[i]:
            continue
        for j in (i - 1, i + 1):  # the ends of a run: bisect against the bad neighbour
            if 0 <= j < len(grid) and not flags[j]:
                good, bad = grid[i], grid[j]
                for _ in range(60):
                    mid = 0.5 * (good + bad)
                    good, bad = (mid, bad) if ok(mid) else (good, mid)
                if best is None or abs(line(good)[0] - target) < abs(line(best)[0] - target):
                    best = good
        if i in (0, len(grid) - 1) and (best is None or abs(line(grid[i])[0] - target) < abs(line(best)[0] - target)):
            best = grid[i]
    return best


def _reference(finger: Finger, target: complex, r: float, wr: float, half: float) -> list[tuple[float, complex, float]]:
    """Every pair line's, triple's and antiparallel pair's nearest admissible (centre, radius)
    of the 4^K patterns (box, range, feet, no penetration by the pattern's other segments),
    sorted by distance."""
    lo, hi = target - complex(half, half), target + complex(half, half)
    out = []
    for segs in _segments(finger):
        def admissible(c, rad, contacts, segs=segs):
            if not (lo.real - TOL <= c.real <= hi.real + TOL and lo.imag - TOL <= c.imag <= hi.imag + TOL):
                return False
            if not r - wr - TOL <= rad <= r + wr + TOL:
                return False
            for (a, b), side in contacts:
                t = (b - a) / abs(b - a)
                f = ((c - a) * t.conjugate()).real
                if not -TOL <= f <= abs(b - a) + TOL or abs(((c - a) * (1j * side * t).conjugate()).real - rad) > TOL:
                    return False
            mine = [s for s, _ in contacts]
            return all(_dist(c, a, b) >= rad - TOL for a, b in segs if (a, b) not in mine)

        for (sa, sb) in itertools.combinations(segs, 2):
            for side_a, side_b in itertools.product((1, -1), repeat=2):
                na = side_a * 1j * (sa[1] - sa[0]) / abs(sa[1] - sa[0])
                nb = side_b * 1j * (sb[1] - sb[0]) / abs(sb[1] - sb[0])
                cons = [(sa, side_a), (sb, side_b)]
                cross = na.real * nb.imag - na.imag * nb.real
                if abs(cross) > 1e-9:  # a line of (c, r): solve at r = 0 and r = 1
                    M = np.array([[na.real, na.imag], [nb.real, nb.imag]])

                    def line(s, M=M, na=na, nb=nb, sa=sa, sb=sb):
                        x = np.linalg.solve(M, [(sa[0] * na.conjugate()).real + s, (sb[0] * nb.conjugate()).real + s])
                        return complex(x[0], x[1]), s
                elif (na * nb.conjugate()).real < 0:  # antiparallel: r half the gap, along the midline
                    rad = 0.5 * ((sb[0] - sa[0]) * na.conjugate()).real
                    if rad <= 0:
                        continue
                    base = sa[0] + rad * na
                    t = (sa[1] - sa[0]) / abs(sa[1] - sa[0])

                    def line(s, base=base, t=t, rad=rad):
                        return base + s * t, rad
                else:
                    continue
                span = (r - wr, r + wr) if abs(cross) > 1e-9 else (-4 * half - 4 * r, 4 * half + 4 * r)
                s = _nearest_on(line, lambda s, line=line, cons=cons: admissible(*line(s), cons), *span, target)
                if s is not None:
                    c, rad = line(s)
                    out.append((abs(c - target), c, rad))
        for trio in itertools.combinations(segs, 3):
            for sides in itertools.product((1, -1), repeat=3):
                ns = [sd * 1j * (b - a) / abs(b - a) for (a, b), sd in zip(trio, sides, strict=True)]
                M = np.array([[n.real, n.imag, -1.0] for n in ns])
                if abs(np.linalg.det(M)) < 1e-9:
                    continue
                x = np.linalg.solve(M, [(a * n.conjugate()).real for (a, _b), n in zip(trio, ns, strict=True)])
                c, rad = complex(x[0], x[1]), float(x[2])
                if admissible(c, rad, list(zip(trio, sides, strict=True))):
                    out.append((abs(c - target), c, rad))
    return sorted(out, key=lambda x: x[0])


@pytest.mark.parametrize("seed", range(3))
def test_friction_nearest_equals_every_tangent_pair_and_triple_checked_one_by_one(seed):
    """Friction 0.7, no load, a radius range: the nearest graspable centre is the nearest of the
    pair lines', triples' and antiparallel pairs' nearest admissible points at which the
    brute-force method finds a grasp."""
    rng = random.Random(300 + seed)
    fd, rows, _circles = _finger_with_circles(rng, 3)
    finger = Finger.model_validate(fd)
    row = rng.choice(rows)
    r = row["radius"] * 1.02
    a = rng.uniform(0, 2 * math.pi)
    target = complex(row["center_x"], row["center_y"]) + 0.3 * r * complex(math.cos(a), math.sin(a))
    problem = _problem(fd, target, r, r, 0.05 * r, friction=0.7)
    res = plan(problem)
    best = None
    for dist, c, rad in _reference(finger, target, r, 0.05 * r, r):
        fixed = copy.deepcopy(problem)
        del fixed["object"]["free"]
        fixed["object"].update(center=[c.real, c.imag], radius=rad)
        fixed["options"]["method"] = "bruteforce"
        if plan(fixed).grasps:
            best = dist
            break
    _assert_nearest(problem, res, best, check=_check)


def test_an_all_zero_radius_is_the_fixed_radius_problem():
    base = problems.load("primary_2pi3_rho2")
    a, b = copy.deepcopy(base), copy.deepcopy(base)
    a["object"]["free"] = {"center": 0.01, "radius": 0.0}
    b["object"]["free"] = {"center": 0.01}
    assert parse_problem(a).model_dump() == parse_problem(b).model_dump()
    zero = copy.deepcopy(base)
    zero["object"]["free"] = {"radius": 0.0}
    assert parse_problem(zero).free is None


def test_a_radius_range_at_a_graspable_pose_keeps_the_given_radius():
    """Centre fixed, radius +-5 %: every candidate is at distance 0, so the smaller radius change
    wins: the bundled radius itself."""
    p = problems.load("primary_2pi3_rho2")
    r = p["object"]["radius"]
    p["object"]["free"] = {"radius": 0.05 * r}
    res = plan(p)
    assert res.status == "optimal", res.message
    g = res.grasps[0].to_dict()
    assert g["object"]["radius"] == pytest.approx(r, abs=TOL) and g["pose_distance"] <= TOL
    assert verify(p, g).valid


def test_nearest_radius_of_a_primary_circle_a_little_too_big_is_the_bundled_one():
    p = problems.load("primary_2pi3_rho2")
    r = p["object"]["radius"]
    p["object"]["radius"] = 1.01 * r
    # the nearest radius decided by its work budget alone: the time cap (a safety net) must not cut it on a busy machine
    p["options"] = {**p.get("options", {}), "near_miss_time_limit": 60}
    res = plan(p)
    assert res.status == "infeasible"
    near = res.nearest_radius
    assert near["proven"] and near["radius"] == pytest.approx(r, abs=TOL) and "stopped_by" not in near
    region = copy.deepcopy(p)
    region["object"]["free"] = {"center": 1.01 * r, "radius": 0.05 * 1.01 * r}
    assert verify(region, near["grasp"]).valid
    assert res.to_dict()["nearest_radius"]["radius"] == near["radius"]
    assert plan(p, near_miss=False).nearest_radius is None  # off with the near miss
    assert plan(problems.load("primary_2pi3_rho2")).nearest_radius is None  # not infeasible: none


def test_nearest_radius_of_a_far_circle_is_none_proven_and_the_budget_stops_it():
    far = plan(problems.load("no_grasp_far_circle"))
    assert far.status == "infeasible"
    assert far.nearest_radius == {**far.nearest_radius, "radius": None, "proven": True}
    p = problems.load("primary_2pi3_rho2")
    p["object"]["radius"] *= 1.01
    p["options"] = {"near_miss_budget": 10}
    near = plan(p).nearest_radius
    assert near["radius"] is None and not near["proven"] and near["stopped_by"] == "budget"


def test_a_free_angle_of_an_ellipse_is_planned_and_its_radius_refused():
    """An ellipse's angle is planned (tests/test_free_angle_ellipse.py); it has no radius to free."""
    p = {"name": "e", "hand": {"fingers": [{"name": "f", "rho": 2.0, "omega": 2.0, "phalanges": 4}]},
         "object": {"shape": "ellipse", "center": [0.2, 0.1], "semi_axes": [0.1, 0.05], "free": {"angle": 0.1}},
         "options": {"method": "enumeration"}}
    assert parse_problem(p).free_keys == ("angle",)
    p["object"]["free"] = {"radius": 0.01}
    with pytest.raises(ValidationError, match="object.free.radius"):
        parse_problem(p)


def test_the_nearest_radius_reaches_the_cli_and_the_api_model(tmp_path, capsys):
    from api.contract.models import NearestRadius
    from planner.cli import main

    p = problems.load("primary_2pi3_rho2")
    p["object"]["radius"] *= 1.01
    path = tmp_path / "p.json"
    path.write_text(json.dumps(p))
    assert main(["solve", str(path)]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["status"] == "infeasible"
    assert "nearest radius: graspable at radius 0.0721687836" in captured.err and "(the nearest)" in captured.err
    model = NearestRadius.model_validate(out["nearest_radius"])
    assert model.proven and model.radius == pytest.approx(out["nearest_radius"]["radius"])


def test_a_load_with_a_free_radius_finds_grasps_but_claims_no_proof():
    p = problems.load("cylinder_weight_friction")
    r = p["object"]["radius"]
    p["object"]["free"] = {"center": 0.02 * r, "radius": 0.03 * r}
    res = plan(p)
    assert res.status == "feasible" and res.grasps, res.message
    _check(p, res)
