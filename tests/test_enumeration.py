"""The enumeration backend against brute force and independent references (docs/conventions.md, what a grasp is).

Instances are built so that about half are graspable: a random configuration and a circle tangent
to three of its phalanx lines (feet on the segments), near misses of those (radius +-2 %, -10 %),
and random circles. Everything is seeded (numpy default_rng), so the suite is reproducible.
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest

from planner.check.contact import contact_candidates, grasp_margin, solve_alphas
from planner.check.result import candidate_from
from planner.check.verify import verify
from planner.geometry import balanced, fingers_cross, foot_parameter, point_segment_distance, self_intersecting_batch
from planner.geometry.kinematics import all_controls, junctions, junctions_batch, orientation_period
from planner.model.schema import Finger, Problem
from planner.model.status import Status
from planner.solve.backends.base import BackendUnavailable, SolveOptions
from planner.solve.backends.bruteforce import BruteForceBackend
from planner.solve.backends.enumeration import EnumerationBackend

PRIMARY_CENTER = complex(-0.25, -0.28867513459481287)
PRIMARY_RADIUS = 0.07216878364870324
OMEGAS = [2 * math.pi / 3, math.pi / 2, 2 * math.pi / 5, 3 * math.pi / 4, math.pi / 3]

ENUM = EnumerationBackend()
BRUTE = BruteForceBackend()


def opts(objective: str = "feasible", n: int = 1, time_limit_s: float = 30.0) -> SolveOptions:
    return SolveOptions(objective=objective, max_solutions=n, time_limit_s=time_limit_s)


def circle_problem(fingers: list[dict], center: complex, radius: float, z: float = 0.0) -> Problem:
    return Problem.model_validate({"name": "t", "hand": {"fingers": fingers},
                                   "object": {"shape": "circle", "center": [center.real, center.imag],
                                              "radius": float(radius), "z": z}})


def config_of(cand) -> dict:
    return {name: (u, v) for name, (u, v, _a) in cand.fingers.items()}


def assert_all_valid(problem: Problem, outcome) -> None:
    for cand in outcome.candidates:
        rep = verify(problem, cand.spec(problem))
        assert rep.valid, str(rep)


# ------------------------------------------------------------------------------------------------
# instance generators


def tangent_circles(x: np.ndarray, ext: list[int], rng) -> list[tuple[complex, float]]:
    """Circles tangent to the lines of 3 extended phalanges with every foot on its segment."""
    out = []
    trips = list(itertools.combinations(ext, 3))
    rng.shuffle(trips)
    for tr in trips[:6]:
        rows = []
        for k in tr:
            a, b = x[k], x[k + 1]
            rows.append(((b - a) / abs(b - a) * 1j, a))
        for signs in itertools.product((1, -1), repeat=3):
            mat = np.array([[s * n.real, s * n.imag, -1.0] for s, (n, _a) in zip(signs, rows, strict=True)])
            rhs = np.array([s * (n.real * a.real + n.imag * a.imag) for s, (n, a) in zip(signs, rows, strict=True)])
            try:
                sol = np.linalg.solve(mat, rhs)
            except np.linalg.LinAlgError:
                continue
            c, r = complex(sol[0], sol[1]), float(sol[2])
            if r <= 1e-4:
                continue
            if all(-1e-9 <= foot_parameter(c, x[k], x[k + 1]) <= 1 + 1e-9 for k in tr):
                out.append((c, r))
    return out


def random_single(rng, kmin: int = 3, kmax: int = 6) -> Problem:
    k = int(rng.integers(kmin, kmax + 1))
    rho = float(rng.choice([2.0, 2.0, 2.5, 1.8, 3.0, 1.5]))
    omega = float(rng.choice(OMEGAS)) if rng.random() < 0.8 else float(rng.uniform(0.4, 2.8))
    fd = {"name": "f", "rho": rho, "omega": omega, "phalanges": k,
          "curl": "cw" if rng.random() < 0.7 else "ccw",
          "heading": float(rng.choice([0.0, rng.uniform(-3, 3)]))}
    if rng.random() < 0.2:
        fd.update(lengths="fibonacci", scale=rho)
    if rng.random() < 0.2:
        fd.update(base=[float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)), 0.0], scale=float(rng.uniform(0.5, 3)))
    finger = Finger.model_validate(fd)
    kind = rng.random()
    center, radius = None, None
    if kind < 0.8:
        for _ in range(20):
            u = (rng.random(k) < 0.75).astype(int)
            v = (rng.random(k) < 0.6).astype(int)
            x = junctions(finger, u, v)
            circles = tangent_circles(x, [i for i in range(k) if u[i]], rng)
            if circles:
                center, radius = circles[int(rng.integers(len(circles)))]
                if kind > 0.65:
                    radius *= float(rng.choice([0.98, 1.02, 0.9]))
                break
    if center is None:
        center = finger.base_c + finger.scale * complex(rng.uniform(-0.6, 1.0), rng.uniform(-0.8, 0.6))
        radius = finger.scale * float(rng.uniform(0.02, 0.4))
    return circle_problem([fd], center, radius)


def axis_circles(x: np.ndarray, ext: list[int]) -> list[tuple[complex, float]]:
    """Circles centred on the real axis tangent to the lines of 2 extended phalanges."""
    out = []
    for i, j in itertools.combinations(ext, 2):
        (n1, a1), (n2, a2) = [((x[k + 1] - x[k]) / abs(x[k + 1] - x[k]) * 1j, x[k]) for k in (i, j)]
        for s1, s2 in itertools.product((1, -1), repeat=2):
            den = s1 * n1.real - s2 * n2.real
            if abs(den) < 1e-12:
                continue
            dot1 = n1.real * a1.real + n1.imag * a1.imag
            dot2 = n2.real * a2.real + n2.imag * a2.imag
            t = (s1 * dot1 - s2 * dot2) / den
            r = s1 * (n1.real * t - dot1)
            c = complex(t, 0.0)
            if r > 1e-3 and all(-1e-9 <= foot_parameter(c, x[k], x[k + 1]) <= 1 + 1e-9 for k in (i, j)):
                out.append((c, float(r)))
    return out


def opposing_pair(rng, k: int) -> Problem:
    """A thumb (ccw) and an index (cw) sharing the base in z = 0; the circle sits on their mirror
    axis, tangent to two phalanges of a random index configuration (so also to the mirrored thumb)."""
    omega = float(rng.choice([2 * math.pi / 3, math.pi / 2, 2 * math.pi / 5]))
    fingers = [{"name": "thumb", "rho": 2.0, "omega": omega, "phalanges": k, "curl": "ccw"},
               {"name": "index", "rho": 2.0, "omega": omega, "phalanges": k, "curl": "cw"}]
    index = Finger.model_validate(fingers[1])
    for _ in range(100):
        u = (rng.random(k) < 0.7).astype(int)
        v = (rng.random(k) < 0.6).astype(int)
        circles = axis_circles(junctions(index, u, v), [i for i in range(k) if u[i]])
        if circles:
            c, r = circles[int(rng.integers(len(circles)))]
            if rng.random() < 0.25:
                r *= 1.02
            return circle_problem(fingers, c, r)
    return circle_problem(fingers, complex(0.5, 0.0), 0.1)


# ------------------------------------------------------------------------------------------------
# independent references (all patterns, then the LP and the verifier)


def finger_table(problem: Problem, finger: Finger):
    """Every pattern of one finger: validity alone (no penetration, no self-intersection) and
    its contact set, computed with the verifier's rule."""
    k = finger.phalanges
    uu, vv = all_controls(k)
    x = junctions_batch(finger, uu, vv)
    a, b = x[:, :-1], x[:, 1:]
    ext = uu.astype(bool)
    obj = problem.object
    dist = point_segment_distance(obj.center_c, a, b)
    pen = np.any(ext & (dist < obj.radius - problem.tol), axis=1)
    si = self_intersecting_batch(finger, uu, vv)
    valid = ~pen & ~si
    rows = []
    for i in np.nonzero(valid)[0]:
        cfg = {finger.name: (tuple(int(q) for q in uu[i]), tuple(int(q) for q in vv[i]))}
        cc = contact_candidates(problem, cfg)
        rows.append((cfg[finger.name], cc))
    return rows


def reference_best(problem: Problem, check_cross: bool) -> int | None:
    """Fewest extended phalanges of a valid grasp over every combination (None: no grasp).

    Per finger the patterns are reduced to one per contact set (the fewest phalanges, and all of
    them when fingers share a plane, since crossing depends on the segments)."""
    fingers = [f for f in problem.hand.fingers if problem.interacting(f)]
    tables = []
    for f in fingers:
        best: dict = {}
        for (u, v), cc in finger_table(problem, f):
            if not cc:
                continue
            key = tuple(sorted((c.phalanx, round(c.normal[0], 9), round(c.normal[1], 9)) for c in cc))
            if check_cross:
                key = (key, u, v)
            if key not in best or sum(u) < sum(best[key][0][0]):
                best[key] = ((u, v), cc)
        tables.append([None] + list(best.values()))
    best_n = None
    for combo in itertools.product(*tables):
        chosen = [(f, c) for f, c in zip(fingers, combo, strict=True) if c is not None]
        if not chosen:
            continue
        nph = sum(sum(c[0][0]) for _f, c in chosen)
        if best_n is not None and nph >= best_n:
            continue
        contacts = [cc for _f, c in chosen for cc in c[1]]
        if solve_alphas(problem, contacts) is None:
            continue
        if check_cross and any(
            abs(fa.plane_z - fb.plane_z) <= problem.tol and fingers_cross(fa, *ca[0], fb, *cb[0])
            for (fa, ca), (fb, cb) in itertools.combinations(chosen, 2)
        ):
            continue
        cfg = {f.name: ((0,) * f.phalanges, (0,) * f.phalanges) for f in problem.hand.fingers}
        for f, c in chosen:
            cfg[f.name] = c[0]
        alpha = solve_alphas(problem, contact_candidates(problem, cfg))
        alphas = {f.name: [0.0] * f.phalanges for f in problem.hand.fingers}
        for c, a in zip(contact_candidates(problem, cfg), alpha, strict=True):
            alphas[c.finger][c.phalanx - 1] = float(a)
        if verify(problem, candidate_from(problem, cfg, alphas).spec(problem)).valid:
            best_n = nph
    return best_n


# ------------------------------------------------------------------------------------------------
# unit pieces


def test_balanced_half_plane_rule() -> None:
    nan = math.nan
    rows = np.array([
        [0.0, 2 * math.pi / 3, 4 * math.pi / 3],  # three at 120 degrees: balanced
        [0.0, math.pi, nan],  # antipodal: balanced
        [0.0, 0.5, 1.0],  # in a half plane
        [0.2, nan, nan],  # a single normal
    ])
    assert balanced(rows).tolist() == [True, True, False, False]
    # a single normal plus an arc reaching past the opposite direction balances
    got = balanced(np.array([[0.0]]), np.array([math.pi]), np.array([0.1]))
    assert got.tolist() == [True]
    got = balanced(np.array([[0.0]]), np.array([math.pi / 2]), np.array([0.3]))
    assert got.tolist() == [False]


def test_orientation_period() -> None:
    assert orientation_period(2 * math.pi / 3) == 3
    assert orientation_period(math.pi / 2) == 4
    assert orientation_period(4 * math.pi / 5) == 5
    assert orientation_period(1.0) is None


def test_backend_flags() -> None:
    for backend, name in ((ENUM, "enumeration"), (BRUTE, "bruteforce")):
        assert backend.name == name
        assert backend.proves_infeasibility and backend.exact
        assert backend.available() == (True, "")


# ------------------------------------------------------------------------------------------------
# single finger


@pytest.mark.parametrize("objective", ["feasible", "min_phalanges", "max_margin"])
def test_primary_circle_is_grasped(objective: str) -> None:
    fd = {"name": "f", "rho": 2, "omega": 2 * math.pi / 3, "phalanges": 3}
    p = circle_problem([fd], PRIMARY_CENTER, PRIMARY_RADIUS)
    out = ENUM.solve(p, opts(objective))
    assert out.status == "optimal"
    (cand,) = out.candidates
    u, v, alpha = cand.fingers["f"]
    assert u == (1, 1, 1) and v == (1, 1, 1)
    assert np.allclose(alpha, (1, 1, 1))
    assert_all_valid(p, out)


def test_agrees_with_bruteforce_on_random_single_fingers() -> None:
    rng = np.random.default_rng(20240601)
    graspable = 0
    count = 72
    for _ in range(count):
        p = random_single(rng)
        fe, fb = ENUM.solve(p, opts("feasible")), BRUTE.solve(p, opts("feasible"))
        me, mb = ENUM.solve(p, opts("min_phalanges")), BRUTE.solve(p, opts("min_phalanges"))
        for out in (fe, fb, me, mb):
            assert_all_valid(p, out)
            assert out.status in ("optimal", "infeasible")
            assert (out.status == "optimal") == bool(out.candidates)
        assert bool(fe.candidates) == bool(fb.candidates), p.model_dump_json()
        assert bool(me.candidates) == bool(fe.candidates)
        if fe.candidates:
            graspable += 1
            assert me.candidates[0].extended() == mb.candidates[0].extended(), p.model_dump_json()
            assert me.candidates[0].extended() <= fe.candidates[0].extended()
        assert fe.stats["nodes"] <= 4 ** p.hand.fingers[0].phalanges
    # the generator is meant to give a mix
    assert 0.25 * count <= graspable <= 0.75 * count, graspable


def test_max_margin_agrees_with_bruteforce() -> None:
    rng = np.random.default_rng(7)
    compared = 0
    for _ in range(25):
        p = random_single(rng, kmax=5)
        oe, ob = ENUM.solve(p, opts("max_margin")), BRUTE.solve(p, opts("max_margin"))
        assert bool(oe.candidates) == bool(ob.candidates)
        if oe.candidates:
            me = grasp_margin(p, contact_candidates(p, config_of(oe.candidates[0])))
            mb = grasp_margin(p, contact_candidates(p, config_of(ob.candidates[0])))
            assert me == pytest.approx(mb, abs=1e-9)
            compared += 1
    assert compared >= 8  # the margins of 10 of the 25 are compared


def test_max_solutions_distinct_ranked_and_valid() -> None:
    rng = np.random.default_rng(11)
    seen_multi = False
    for _ in range(30):
        p = random_single(rng, kmin=5, kmax=6)
        for objective in ("feasible", "min_phalanges", "max_margin"):
            out = ENUM.solve(p, opts(objective, n=4))
            assert len(out.candidates) <= 4
            pats = [c.pattern() for c in out.candidates]
            assert len(set(pats)) == len(pats)
            assert_all_valid(p, out)
            if objective == "min_phalanges":
                nph = [c.extended() for c in out.candidates]
                assert nph == sorted(nph)
            if objective == "max_margin":
                m = [grasp_margin(p, contact_candidates(p, config_of(c))) for c in out.candidates]
                assert all(m[i] >= m[i + 1] - 1e-9 for i in range(len(m) - 1))
            seen_multi |= len(out.candidates) > 1
    assert seen_multi


def test_exhaustive_search_visits_few_patterns_at_k12() -> None:
    fd = {"name": "f", "rho": 2, "omega": 2 * math.pi / 3, "phalanges": 12}
    for radius, expect in ((PRIMARY_RADIUS, "optimal"), (PRIMARY_RADIUS * 1.02, "infeasible")):
        p = circle_problem([fd], PRIMARY_CENTER, radius)
        out = ENUM.solve(p, opts("min_phalanges"))
        assert out.status == expect
        assert out.stats["nodes"] <= 0.01 * 4**12
        assert_all_valid(p, out)


# ------------------------------------------------------------------------------------------------
# several fingers


def test_two_opposing_fingers_match_reference() -> None:
    rng = np.random.default_rng(3)
    graspable = 0
    for _ in range(6):
        p = opposing_pair(rng, 3)
        ref = reference_best(p, check_cross=True)
        fe = ENUM.solve(p, opts("feasible"))
        me = ENUM.solve(p, opts("min_phalanges"))
        assert_all_valid(p, fe)
        assert_all_valid(p, me)
        assert bool(fe.candidates) == (ref is not None), p.model_dump_json()
        if ref is not None:
            graspable += 1
            assert me.status == "optimal"
            assert me.candidates[0].extended() == ref
        else:
            assert fe.status == me.status == "infeasible"
    assert graspable >= 2


def test_two_opposing_fingers_k8() -> None:
    rng = np.random.default_rng(5)
    found = 0
    for _ in range(4):
        p = opposing_pair(rng, 8)
        t0 = time.monotonic()
        out = ENUM.solve(p, opts("min_phalanges"))
        assert time.monotonic() - t0 < 10
        assert out.status in ("optimal", "infeasible")
        assert_all_valid(p, out)
        found += bool(out.candidates)
        for cand in out.candidates:  # shared base, same plane: the verifier checked crossings
            assert set(cand.fingers) == {"thumb", "index"}
    assert found >= 1


def test_bruteforce_refuses_several_interacting_fingers() -> None:
    p = opposing_pair(np.random.default_rng(0), 3)
    with pytest.raises(BackendUnavailable, match="one interacting finger"):
        BRUTE.solve(p, opts())
    big = circle_problem([{"name": "f", "rho": 2, "omega": 2.0, "phalanges": 15}], complex(0.5, 0), 0.1)
    with pytest.raises(BackendUnavailable, match="K = 15"):
        BRUTE.solve(big, opts())


def cylinder_problem(fingers: list[dict], center: complex, radius: float, z_min: float, z_max: float) -> Problem:
    return Problem.model_validate({"name": "cyl", "hand": {"fingers": fingers},
                                   "object": {"shape": "cylinder", "center": [center.real, center.imag],
                                              "radius": radius, "z_min": z_min, "z_max": z_max}})


def test_cylinder_needs_three_planes() -> None:
    """Two fingers at z = -1, +1 press down on the cylinder, one at z = 0 presses up: forces and
    moments balance only together (alphas 1/2, 1, 1/2); no finger balances alone."""
    common = {"rho": 2.0, "omega": 2 * math.pi / 3, "phalanges": 3, "heading": 0.0}
    fingers = [
        {"name": "low", "base": [-0.25, 0.1, -1.0], **common},
        {"name": "mid", "base": [-0.25, -0.1, 0.0], **common, "curl": "ccw"},
        {"name": "high", "base": [-0.25, 0.1, 1.0], **common},
    ]
    p = cylinder_problem(fingers, complex(0.0, 0.0), 0.1, -1.0, 1.0)
    ref = reference_best(p, check_cross=False)
    assert ref is not None
    for objective in ("feasible", "min_phalanges", "max_margin"):
        out = ENUM.solve(p, opts(objective))
        assert out.status == "optimal", out.message
        assert_all_valid(p, out)
        if objective == "min_phalanges":
            assert out.candidates[0].extended() == ref
    # the same fingers without the middle one cannot balance the moments
    p2 = cylinder_problem([fingers[0], fingers[2]], complex(0.0, 0.0), 0.1, -1.0, 1.0)
    assert reference_best(p2, check_cross=False) is None
    assert ENUM.solve(p2, opts("min_phalanges")).status == "infeasible"


def test_five_fingers_on_parallel_planes_grasp_a_cylinder() -> None:
    """A circle one finger grasps, repeated on five parallel planes (docs/conventions.md, the papers' results, 6.3)."""
    rng = np.random.default_rng(17)
    fd = {"name": "f", "rho": 2.0, "omega": math.pi / 2, "phalanges": 6}
    finger = Finger.model_validate(fd)
    center = radius = None
    for _ in range(200):
        u = (rng.random(6) < 0.75).astype(int)
        v = (rng.random(6) < 0.6).astype(int)
        for c, r in tangent_circles(junctions(finger, u, v), [i for i in range(6) if u[i]], rng):
            if ENUM.solve(circle_problem([fd], c, r), opts()).candidates:
                center, radius = c, r
                break
        if center is not None:
            break
    assert center is not None
    fingers = [{**fd, "name": f"h{h}", "base": [0.0, 0.0, 0.1 * h]} for h in range(5)]
    single_best = ENUM.solve(circle_problem([fd], center, radius), opts("min_phalanges")).candidates[0].extended()
    p = cylinder_problem(fingers, center, radius, 0.0, 0.4)
    for objective in ("feasible", "min_phalanges", "max_margin"):
        out = ENUM.solve(p, opts(objective, time_limit_s=120.0))  # speed is the benchmark's business
        assert out.status == "optimal"
        assert_all_valid(p, out)
        if objective == "min_phalanges":
            assert out.candidates[0].extended() <= single_best
    worse = cylinder_problem(fingers, center, radius * 1.02, 0.0, 0.4)
    out = ENUM.solve(worse, opts("feasible"))
    assert out.status in ("optimal", "infeasible")
    assert_all_valid(worse, out)


# ------------------------------------------------------------------------------------------------
# limits and determinism


def test_tiny_time_limit_is_a_timeout_not_a_proof() -> None:
    fd = {"name": "f", "rho": 1.5, "omega": 1.0, "phalanges": 14}
    p = circle_problem([fd], complex(0.8, -0.6), 0.2)
    out = ENUM.solve(p, SolveOptions(time_limit_s=1e-6))
    # stopped at its first check of the clock, before any node (the whole search: 371 nodes)
    assert out.status == "timeout" and not out.candidates
    assert out.stats["stopped_by"] == "time" and out.stats["nodes"] == 0
    out = BRUTE.solve(p, SolveOptions(time_limit_s=1e-6))
    assert out.status == "timeout" and not out.candidates
    assert out.stats["stopped_by"] == "time" and out.stats["patterns_checked"] == 0


def test_node_limit_stops_the_search() -> None:
    fd = {"name": "f", "rho": 1.4, "omega": 1.0, "phalanges": 12}
    p = circle_problem([fd], complex(0.99, -0.27), 0.062)
    out = EnumerationBackend(node_limit=10, chunk=1).solve(p, opts("max_margin"))
    assert out.status == "timeout"
    assert out.stats["stopped_by"] == "nodes"
    full = ENUM.solve(p, opts("max_margin"))
    assert full.status in ("optimal", "infeasible")


def test_found_before_the_limit_is_feasible_or_optimal() -> None:
    fd = {"name": "f", "rho": 2, "omega": 2 * math.pi / 3, "phalanges": 3}
    p = circle_problem([fd], PRIMARY_CENTER, PRIMARY_RADIUS)
    out = EnumerationBackend(node_limit=0, chunk=1).solve(p, opts("max_margin"))
    assert out.status == "timeout"
    out = EnumerationBackend(node_limit=12, chunk=1).solve(p, opts("max_margin"))
    assert out.status in ("feasible", "optimal", "timeout")
    assert (out.status == "timeout") == (not out.candidates)
    assert_all_valid(p, out)


def test_deterministic() -> None:
    rng = np.random.default_rng(99)
    problems = [random_single(rng, kmin=5, kmax=6) for _ in range(6)] + [opposing_pair(rng, 5)]
    for p in problems:
        for objective in ("feasible", "min_phalanges", "max_margin"):
            a = ENUM.solve(p, opts(objective, n=3))
            b = ENUM.solve(p, opts(objective, n=3))
            assert a.status == b.status
            assert [c.fingers for c in a.candidates] == [c.fingers for c in b.candidates]
            assert a.stats["nodes"] == b.stats["nodes"]


@pytest.mark.parametrize("moment", [3.4e-6, 1.1e-6, 1e-3])
def test_a_load_moment_on_a_frictionless_circle_is_proven_infeasible(moment: float) -> None:
    """Issue 31: two frictionless fingers around a circle with a load moment the normals cannot
    make (every normal passes through the centre). The enumeration answered ``timeout`` with no
    limit reached ("candidates rejected without a proof": the conic solver gives no certificate
    for a moment block of zero rows); the exact LP relaxation decides them: ``infeasible``, as
    the master proves."""
    from planner.solve.plan import plan

    side = {"rho": 2.0, "omega": 2 * math.pi / 3, "phalanges": 3, "scale": 2.0}
    data = {"name": "two fingers, a load moment",
            "hand": {"fingers": [{"name": "right", **side, "base": [0.874191755324926, -0.696985491184662, 0.0],
                                  "heading": 1.3613568165555772, "curl": "cw"},
                                 {"name": "left", **side, "base": [-1.082103446142685, 0.281162109549144, 0.0],
                                  "heading": -1.3613568165555774, "curl": "ccw"}]},
            "object": {"shape": "circle", "center": [0.0, 0.0], "radius": 1.0},
            "options": {"time_limit": 30, "near_miss": False,
                        "load": {"force": [0.0, 0.0, 0.0], "moment": [0.0, 0.0, moment]}}}
    for method in ("enumeration", "master"):
        res = plan({**data, "options": {**data["options"], "method": method}})
        assert res.status == Status.INFEASIBLE, (method, res.status, res.message)
        assert not res.stats.get("unproven_rejections"), res.stats
