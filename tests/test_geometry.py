"""planner.geometry: the rules agree with each other wherever two of them decide the same thing."""

from __future__ import annotations

import math

import numpy as np

from planner.geometry import (
    arm_interval,
    contact_miss,
    depth,
    penetrates,
    penetration_interval,
    point_segment_distance,
    touch,
)


def test_the_penetration_interval_is_where_the_segment_penetrates():
    """The catalog's interval of centres along a line agrees with the no-penetration rule at
    sampled centres (away from its ends, where rounding decides)."""
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(300):
        a, b = complex(*rng.normal(size=2)), complex(*rng.normal(size=2))
        m0 = complex(*rng.normal(size=2))
        ang = rng.uniform(0, 2 * math.pi)
        d = complex(math.cos(ang), math.sin(ang))
        r, tol = float(rng.uniform(0.1, 1.5)), 1e-3
        iv = penetration_interval(m0, d, a, b, r, tol)
        for s in np.linspace(-4, 4, 81):
            c = m0 + s * d
            inside = iv is not None and iv[0] + 1e-9 < s < iv[1] - 1e-9
            outside = iv is None or s < iv[0] - 1e-9 or s > iv[1] + 1e-9
            hit = bool(penetrates(c, r, tol, a, b))
            if inside:
                assert hit
            elif outside:
                assert not hit
            checked += 1
    assert checked > 20000


def test_depth_penetration_and_the_contact_rule_share_one_distance():
    rng = np.random.default_rng(6)
    a = rng.normal(size=200) + 1j * rng.normal(size=200)
    b = a + rng.normal(size=200) + 1j * rng.normal(size=200)
    c, r, tol = 0.1 + 0.2j, 0.8, 1e-2
    dist = point_segment_distance(c, a, b)
    assert np.array_equal(depth(c, r, a, b), np.maximum(0.0, r - dist))
    assert np.array_equal(penetrates(c, r, tol, a, b), dist < r - tol)
    ok, _foot, dist2 = touch(c, r, tol, a, b)
    assert np.array_equal(dist, dist2)
    for i in np.flatnonzero(~ok & (np.abs(dist - r) <= tol)):
        kind, amount = contact_miss(c, r, tol, complex(a[i]), complex(b[i]))
        assert kind == "foot_outside" and amount > tol


def test_every_contacts_foot_lies_in_the_arm_band():
    """The arm band is what the contact rule allows: feet of accepted contacts never leave it."""
    rng = np.random.default_rng(7)
    r, tol = 1.0, 1e-2
    lo, hi = arm_interval(r, tol)
    n = 20000
    ang = rng.uniform(0, 2 * math.pi, n)
    arm = rng.uniform(r - 2 * tol, r + 2 * tol, n)
    normal = np.exp(1j * ang)
    foot = -arm * normal
    along = rng.uniform(-0.02, 0.02, n)  # the foot up to 2 tol past an end
    t = 1j * normal
    a = foot + along * t
    b = a + rng.uniform(0.0, 0.5, n) * t
    ok, feet, _dist = touch(0j, r, tol, a, b)
    assert ok.sum() > 1000
    d = np.abs(feet[ok])
    assert d.min() >= lo - 1e-12 and d.max() <= hi + 1e-12
    assert d.min() < r - tol  # the band's lower end is below r - tol: the foot can be past an end


def test_the_margin_in_closed_form_is_the_margin_lp():
    """planner.check.contact.planar_margins (the zonotope's edge normals) against the margin LP it
    replaces for frictionless circles (four corner blocks, HiGHS), on random contact sets,
    antipodal pairs and normals on a lattice of directions."""
    from planner.check.contact import planar_margins
    from planner.check.lp import linprog_highs

    rng = np.random.default_rng(3)
    for t in range(600):
        m = int(rng.integers(1, 7))
        ang = rng.uniform(0, 2 * math.pi, m)
        if t % 4 == 0 and m >= 2:
            ang[1] = ang[0] + math.pi
        if t % 9 == 0:
            ang = np.round(ang / (math.pi / 3)) * (math.pi / 3)
        nrm = np.exp(1j * ang)
        a = np.vstack([nrm.real, nrm.imag])
        a_eq = np.zeros((8, 1 + 4 * m))
        for i, (wx, wy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
            a_eq[2 * i:2 * i + 2, 1 + i * m:1 + (i + 1) * m] = a
            a_eq[2 * i, 0], a_eq[2 * i + 1, 0] = wx, wy
        cost = np.zeros(1 + 4 * m)
        cost[0] = -1.0
        res = linprog_highs(cost, a_eq=a_eq, b_eq=np.zeros(8), bounds=[(0.0, None)] + [(0.0, 1.0)] * (4 * m))
        lp = float(res.x[0]) if res.status == 0 and res.x[0] > 1e-12 else 0.0
        got = planar_margins(nrm[None, :], np.ones((1, m), dtype=bool))[0]
        assert abs(got - lp) <= 1e-9, (ang, got, lp)


def test_penetration_intervals_is_its_scalar_rule_element_wise():
    from planner.geometry import penetration_intervals

    rng = np.random.default_rng(8)
    m0 = rng.normal(size=200) + 1j * rng.normal(size=200)
    d = np.exp(1j * rng.uniform(0, 2 * math.pi, 200))
    a = rng.normal(size=200) + 1j * rng.normal(size=200)
    b = np.where(np.arange(200) % 7 == 0, a, rng.normal(size=200) + 1j * rng.normal(size=200))
    r = rng.uniform(0.05, 1.5, 200)
    lo, hi, cut = penetration_intervals(m0, d, a, b, r, 1e-3)
    for i in range(200):
        one = penetration_interval(complex(m0[i]), complex(d[i]), complex(a[i]), complex(b[i]), float(r[i]), 1e-3)
        assert (one is not None) == bool(cut[i])
        if one is not None:
            assert one == (lo[i], hi[i])


def test_segment_distance_near_is_the_segment_distance():
    """planner.geometry.plane.segment_distance_near (each point-to-segment distance from the
    nearer end) is the segment distance; and it keeps its precision for a point within rounding
    of a long segment's size from its end, where the foot's coordinates lose it."""
    from planner.geometry.plane import segment_distance_near, segment_segment_distance

    rng = np.random.default_rng(5)
    a, b, c, d = (rng.normal(size=500) + 1j * rng.normal(size=500) for _ in range(4))
    assert np.allclose(segment_distance_near(a, b, c, d), segment_segment_distance(a, b, c, d), rtol=1e-12, atol=1e-15)
    long = -0.44158143046451215 + 5.9e-12j  # a long segment ending at 0, a short one just past its end
    gap = 2.4896397783671277e-12 - 6.6e-23j
    near = segment_distance_near(long, 0j, gap, gap + 0.0861 - 2.3e-12j)
    assert abs(near - abs(gap)) <= 1e-15 * abs(gap)


def _self_intersections_pairwise(finger, u, v):
    """d7a7d7f's self-intersection check, one pair at a time (the reference the batched
    planner.geometry.chain.self_intersections must equal)."""
    from planner.geometry import folds_back, meet_eps, phalanx_steps, relative_pair, segment_phalanges
    from planner.geometry.chain import pair_meets

    steps = phalanx_steps(finger, np.array([u], dtype=float), np.array([v], dtype=float))[0]
    eps = meet_eps(finger)
    ext = segment_phalanges(finger, u)
    out = []
    for a, i in enumerate(ext):
        for b in range(a + 1, len(ext)):
            j = ext[b]
            p0, p1, q0, q1 = relative_pair(steps, i, j)
            hit = folds_back(p0, p1, q0, q1) if b == a + 1 else pair_meets(p0, p1, q0, q1, eps)
            if hit:
                out.append((i + 1, j + 1))
    return out


def _random_fingers(rng, count):
    """Random fingers and controls for the self-intersection cross-check: binary and continuous,
    turns of pi / m (fold-backs), and U-turns around a phalanx within 1e-9 of the meet distance
    (the rule's threshold, d7a7d7f) or just below it (no segment: the two become consecutive)."""
    from planner.geometry import meet_eps
    from planner.model.schema import Finger

    for n in range(count):
        k = int(rng.integers(3, 9))
        omega = math.pi / int(rng.integers(2, 6)) if n % 3 else float(rng.uniform(0.2, 3.0))
        omega = 2.0 if n % 2 == 0 else omega
        continuous = n % 2 == 0
        f = Finger.model_validate({"name": "f", "rho": float(rng.uniform(1.05, 2.5)), "omega": omega, "phalanges": k,
                                   "heading": float(rng.uniform(0, 2 * math.pi)), "curl": "cw" if n % 4 else "ccw",
                                   "base": [float(rng.normal()), float(rng.normal()), 0.0],
                                   **({"controls": "continuous"} if continuous else {})})
        if not continuous:
            yield f, rng.integers(0, 2, k).tolist(), rng.integers(0, 2, k).tolist()
            continue
        lengths = np.asarray(f.rho, float) ** -np.arange(1, k + 1) * f.scale
        u = np.where(rng.random(k) < 0.7, 1.0, rng.random(k))
        v = np.where(rng.random(k) < 0.5, rng.integers(0, 2, k), rng.random(k)).astype(float)
        if n % 4 == 0:  # a U-turn around a phalanx at the meet distance, its turns off a right angle
            i = int(rng.integers(0, k - 2))
            delta = float(rng.choice([0.0, 1e-12, float(rng.uniform(0, 1e-6))]))
            gamma = math.sqrt(2 * (delta + 1e-9)) * (1 + float(rng.choice([-1e-3, -1e-6, 0.0, 1e-6, 1e-3])))
            u, v = np.where(rng.random(k) < 0.2, u, 0.0), np.zeros(k)  # the pair alone, mostly
            u[i], u[i + 1], u[i + 2] = 1.0, meet_eps(f) * (1 + delta) / lengths[i + 1], 1.0
            v[i + 1], v[i + 2] = (math.pi / 2 + gamma) / omega, (math.pi / 2 - gamma) / omega
            if rng.random() < 0.2:
                u[i + 1] *= 0.999  # no segment: i and i + 2 consecutive, a turn of pi between them
        else:  # a turn within rounding of pi over a retracted phalanx (omega = 2)
            j = int(rng.integers(1, k - 1))
            u[j], u[j - 1], u[j + 1] = 0.0, 1.0, 1.0
            v[j] = v[j + 1] = (math.pi + float(rng.choice([0.0, 1e-13, -1e-13, 1e-6]))) / (2 * omega)
        yield f, u.tolist(), v.tolist()


def test_batched_self_intersections_equal_the_pairwise_rule():
    """planner.geometry.chain.self_intersections decides every pair of segments at once
    (junction_frames, pair_rule): the same pairs as d7a7d7f's pair-by-pair check on random
    fingers, fold-backs and U-turns at the meet distance included; and self_intersecting_batch
    (the searches' batch over patterns) agrees on the rows it takes (every nonzero u a segment)."""
    from planner.geometry import segment_phalanges, self_intersecting_batch, self_intersections

    rng = np.random.default_rng(30)
    hits = checked = 0
    for f, u, v in _random_fingers(rng, 1500):
        ref = _self_intersections_pairwise(f, u, v)
        assert self_intersections(f, u, v) == ref, (f, u, v)
        hits += bool(ref)
        if segment_phalanges(f, u) == np.flatnonzero(u).tolist():
            assert bool(self_intersecting_batch(f, np.array([u]), np.array([v]))[0]) == bool(ref), (f, u, v)
            checked += 1
    assert 300 < hits < 1200 and checked > 1200, (hits, checked)


def test_hand_crossings_equal_the_crossing_rule_pair_by_pair():
    """planner.geometry.chain.hand_crossings (the verifier's one call for every pair of coplanar
    fingers) finds the pairs of segments that crossing() finds one pair of fingers at a time,
    on random hands where fingers cross, touch and share a base (the base exception)."""
    from planner.geometry import crossing, hand_crossings, meet_eps, segment_phalanges
    from planner.geometry.kinematics import junctions
    from planner.model.schema import Finger

    rng = np.random.default_rng(31)
    found = shared = 0
    for n in range(60):
        fingers = [Finger.model_validate({"name": f"f{i}", "rho": float(rng.uniform(1.1, 2.0)), "phalanges": 6,
                                          "omega": math.pi / int(rng.integers(2, 5)),
                                          "heading": float(rng.uniform(0, 2 * math.pi)),
                                          "base": [0, 0, 0] if i < 2 and n % 2 else [*rng.normal(size=2) * 0.4, 0]})
                   for i in range(4)]
        chains = []
        for f in fingers:
            u, v = rng.integers(0, 2, 6).tolist(), rng.integers(0, 2, 6).tolist()
            chains.append((f, np.asarray(junctions(f, u, v)), segment_phalanges(f, u)))
        pairs = [(a, b) for a in range(4) for b in range(a + 1, 4)]
        got = hand_crossings(chains, pairs)
        for (a, b), hits in zip(pairs, got, strict=True):
            (fa, xa, sa), (fb, xb, sb) = chains[a], chains[b]
            eps = max(meet_eps(fa), meet_eps(fb))
            ref = [(i + 1, j + 1) for i in sa for j in sb
                   if crossing(xa[i], xa[i + 1], xb[j], xb[j + 1], fa.base_c, fb.base_c, eps)]
            assert hits == ref, (n, a, b)
            found += bool(ref)
            shared += abs(fa.base_c - fb.base_c) < eps and bool(sa) and bool(sb)
    assert found > 30 and shared > 20, (found, shared)
