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
