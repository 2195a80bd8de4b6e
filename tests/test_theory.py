"""The papers' claims (docs/conventions.md) reproduced with planner.theory and judged by the verifier.

Where a paper misprints, the test says what is printed and checks what is true (docs/conventions.md, typos).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import theory as T
from planner.check.verify import verify
from planner.geometry import self_intersecting_batch, self_intersections
from planner.geometry.kinematics import all_controls, junctions, junctions_batch
from planner.model.schema import Finger

G = (1 + math.sqrt(5)) / 2  # golden ratio
W3 = 2 * math.pi / 3
W5 = 2 * math.pi / 5
SETTINGS = settings(derandomize=True, max_examples=60, deadline=None)


def finger(**kw) -> Finger:
    return Finger(**{"name": "f", "phalanges": 3, **kw})


def grasp_of(f: Finger, u, v, alpha) -> dict:
    return {"fingers": [{"name": f.name, "u": list(u), "v": list(v), "alpha": list(alpha)}]}


def verify_primary(f: Finger, k: int | None = None):
    """The primary grasp of ``f`` with K = k (default minimal), judged by the verifier."""
    pc = T.primary_circle(f)
    assert pc.exists, pc.message
    k = pc.min_phalanges if k is None else k
    fk = T.with_phalanges(f, k)
    u, v, a = pc.controls(k, f.omega)
    report = verify(T.circle_problem([fk], pc.center, pc.radius), grasp_of(fk, u, v, a))
    return pc, report


# --------------------------------------------------------------------------------------------
# eq. (20): J_omega
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("omega", "j"),
    [(W3, 2), (math.pi / 2, 2), (W5, 3), (math.pi / 3, 3), (math.pi / 4, 4), (3 * math.pi / 4, 2),
     (math.pi / 5, 5), (math.pi / 7, 7), (2.0, 2), (1.0, 4), (math.pi - 1e-6, 2), (1e-3, 3142)],
)
def test_j_omega_values(omega, j):
    assert T.j_omega(omega) == j  # Example 14: 2 pi/3 -> 2; pi/2, pi/3, pi/4: omega J == pi exactly


@SETTINGS
@given(st.floats(1e-3, math.pi - 1e-9))
def test_j_omega_definition(omega):
    j = T.j_omega(omega)
    assert omega * (j - 1) < math.pi
    assert math.pi <= omega * j * (1 + 1e-9)


def test_j_omega_rejects_bad_omega():
    for bad in (0.0, math.pi, -1.0, 4.0):
        with pytest.raises(ValueError):
            T.j_omega(bad)


# --------------------------------------------------------------------------------------------
# Theorem 15, Example 16
# --------------------------------------------------------------------------------------------


def test_example16_thresholds():
    assert T.threshold_rho(W3) == pytest.approx(3.0, abs=1e-12)
    assert T.threshold_rho(W5) == pytest.approx(2 * G + 3, abs=1e-12)
    assert T.threshold_rho(math.pi / 2) == pytest.approx(3.0, abs=1e-12)  # rhombus: 2 + 1


@pytest.mark.parametrize(("omega", "thr"), [(W3, 3.0), (W5, 2 * G + 3)])
def test_example16_existence_both_sides(omega, thr):
    for rho, expected in ((thr - 1e-3, True), (thr + 1e-3, False)):
        assert T.primary_exists(rho, omega) is expected
        pc = T.primary_circle(finger(rho=rho, omega=omega))
        assert pc.exists is expected
        if expected:
            pc, report = verify_primary(finger(rho=rho, omega=omega))
            assert report.valid, str(report)
    assert T.primary_exists(thr, omega) is False  # strict inequality


@pytest.mark.parametrize("omega", [0.3, 0.7, math.pi / 4, 1.1, W5, math.pi / 2, 1.9, W3, 2.5, 3 * math.pi / 4, 3.0])
def test_theorem15_matches_construction(omega):
    """The chain reaches the tangent point (sum_{j>J} l_j = l_J/(rho-1)) iff rho < eq. (21).

    Also checks the tangent length: the proof's final formula |x_J - C_J| = l_J tan(w/2) /
    (tan(w/2) + tan((J-1)w/2)) is right, though eqs. (27)-(28) as printed write the tangent
    lengths as r tan(interior angle / 2), where r cot(interior angle / 2) is true.
    """
    j = T.j_omega(omega)
    thr = T.threshold_rho(omega)
    for rho in np.linspace(1.05, min(thr + 2.0, 12.0), 9):
        pc = T.primary_circle(finger(rho=float(rho), omega=omega))
        t1, tj = pc.tangent_lengths
        lj = rho ** -j
        eps = 1e-14 / rho  # absolute: the construction runs in the finger's frame, where l_1 = 1/rho
        assert t1 + tj == pytest.approx(lj, abs=eps)
        printed_final = lj * math.tan(omega / 2) / (math.tan(omega / 2) + math.tan((j - 1) * omega / 2))
        assert tj == pytest.approx(printed_final, abs=eps)
        assert t1 == pytest.approx(pc.radius * math.tan((j - 1) * omega / 2), abs=eps)  # true: r cot(interior/2)
        assert tj == pytest.approx(pc.radius * math.tan(omega / 2), abs=eps)
        if abs((j - 1) * omega - math.pi / 2) > 1e-3 and lj > 1e-6:  # printed (27): r tan((pi - (J-1) w)/2)
            assert t1 != pytest.approx(pc.radius * math.tan((math.pi - (j - 1) * omega) / 2), rel=1e-3)
        assert (tj < lj / (rho - 1)) == (rho < thr) == pc.exists


# --------------------------------------------------------------------------------------------
# the primary grasp (Section 6.1, Proposition 17)
# --------------------------------------------------------------------------------------------


def test_primary_2pi3_rho2_numbers_and_verifier():
    pc, report = verify_primary(finger(rho=2.0, omega=W3))
    assert report.valid, str(report)
    assert (pc.J, pc.min_phalanges, pc.contacts) == (2, 3, (1, 2, 3))
    assert pc.alphas == (1.0, 1.0, 1.0)
    assert pc.center == pytest.approx(complex(-0.25, -1 / (2 * math.sqrt(3))), abs=1e-14)
    assert pc.radius == pytest.approx(math.sqrt(3) / 24, abs=1e-15)
    assert pc.tangent_lengths == pytest.approx((1 / 8, 1 / 8))  # tangent point exactly at the tip of phalanx 3
    assert pc.u == (1, 1, 1) and pc.v == (1, 1, 1)
    assert sorted(c.phalanx for c in report.contacts) == [1, 2, 3]
    assert not pc.self_intersects


def test_primary_2pi5_and_rhombus():
    pc, report = verify_primary(finger(rho=2.0, omega=W5))
    assert report.valid, str(report)
    assert (pc.J, pc.min_phalanges, pc.contacts) == (3, 4, (1, 3, 4))
    assert pc.alphas == pytest.approx((1.0, 1 / G, 1 / G))
    assert pc.u == (1, 0, 1, 1) and pc.v == (1, 1, 1, 1)
    pc, report = verify_primary(finger(rho=2.0, omega=math.pi / 2))
    assert report.valid, str(report)
    assert pc.rhombus and pc.alphas == (1.0, 0.0, 1.0)
    assert pc.radius == pytest.approx(1 / 8) and pc.center == pytest.approx(complex(-1 / 8, -3 / 8))
    pc, report = verify_primary(finger(rho=2.0, omega=math.pi / 3))  # rhombus with J = 3
    assert report.valid, str(report)
    assert pc.rhombus and pc.J == 3 and pc.alphas == (1.0, 0.0, 1.0)


@pytest.mark.parametrize("omega", [W3, W5, math.pi / 2, 1.3, 2.6])
@pytest.mark.parametrize(
    ("base", "heading", "curl", "scale"),
    [((0.0, 0.0, 0.0), 0.0, "cw", 1.0), ((1.5, -2.0, 0.7), 0.9, "ccw", 3.0),
     ((-0.3, 0.4, -1.0), -2.5, "cw", 0.25), ((10.0, 5.0, 2.0), math.pi, "ccw", 7.0)],
)
def test_primary_any_placement(omega, base, heading, curl, scale):
    """Same construction for any base, heading, curl and scale: a rigid motion (mirror for ccw)
    and scaling of the canonical circle, and still a valid grasp for the verifier."""
    rho = 2.0
    canon = T.primary_circle(finger(rho=rho, omega=omega))
    f = finger(rho=rho, omega=omega, base=base, heading=heading, curl=curl, scale=scale)
    pc, report = verify_primary(f)
    assert report.valid, str(report)
    _, spare = verify_primary(f, k=canon.min_phalanges + 1)  # plus a spare phalanx along the chain
    # the spare may run the chain into phalanx 1 (omega = 1.3, 2.6 at rho = 2): nothing else fails
    assert spare.valid or spare.kinds() == {"self_intersection"}, str(spare)
    c = canon.center if curl == "cw" else canon.center.conjugate()
    expect = complex(base[0], base[1]) + scale * np.exp(1j * heading) * c
    assert abs(pc.center - expect) < 1e-12 * scale
    assert pc.radius == pytest.approx(scale * canon.radius, rel=1e-12)
    assert (pc.min_phalanges, pc.contacts, pc.alphas) == (canon.min_phalanges, canon.contacts, canon.alphas)


def test_primary_explicit_lengths():
    """An explicit length list: the same construction, with the lengths given."""
    geo = finger(rho=2.0, omega=W3, phalanges=4)
    f = finger(rho=2.0, omega=W3, phalanges=4, lengths=[0.5, 0.25, 0.125, 0.0625])
    assert T.primary_circle(f).center == pytest.approx(T.primary_circle(geo).center)
    _, report = verify_primary(f)
    assert report.valid
    short = finger(rho=2.0, omega=W3, phalanges=3, lengths=[0.5, 0.25, 0.05])  # chain too short
    pc = T.primary_circle(short)
    assert not pc.exists and "never reaches" in pc.message


@pytest.mark.parametrize("omega", np.linspace(0.2, math.pi - 0.05, 23))
def test_prop17_alphas_equilibrium(omega):
    """Eq. (33) alphas lie in [0, 1] with maximum 1 and balance the three contact normals."""
    alphas = T.prop17_alphas(omega)
    assert all(0.0 <= a <= 1.0 for a in alphas) and max(alphas) == 1.0
    pc = T.primary_circle(finger(rho=1.3, omega=float(omega)))
    u, v, a = pc.controls(pc.min_phalanges, float(omega))
    fk = finger(rho=1.3, omega=float(omega), phalanges=pc.min_phalanges)
    report = verify(T.circle_problem([fk], pc.center, pc.radius), grasp_of(fk, u, v, a))
    assert {1, pc.J, pc.min_phalanges} <= {c.phalanx for c in report.contacts}
    assert report.force_residual < 1e-12
    assert report.kinds() <= {"self_intersection"}  # everything but (possibly) rule 4 holds


def test_prop17_special_values():
    assert T.prop17_alphas(W3) == (1.0, 1.0, 1.0)
    assert T.prop17_alphas(math.pi / 2) == (1.0, 0.0, 1.0)
    assert T.prop17_alphas(math.pi / 4) == (1.0, 0.0, 1.0)


def test_eq29_third_normal_sign():
    """Eq. (29) prints z_{J+1} = +e^{i(-(J+1) w + pi/2)} (the others with a minus): with that sign
    the eq. (33) alphas do not balance; with the sign of the complex equation after (32) they do."""
    for omega in (W3, W5, 1.3):
        j = T.j_omega(omega)
        a1, aj, ac = T.prop17_alphas(omega)
        z1 = -np.exp(1j * (-omega + math.pi / 2))
        zj = -np.exp(1j * (-j * omega + math.pi / 2))
        zc = np.exp(1j * (-(j + 1) * omega + math.pi / 2))
        assert abs(a1 * z1 + aj * zj + ac * zc) > 0.1  # as printed
        assert abs(a1 * z1 + aj * zj - ac * zc) < 1e-12  # consistent sign


def test_primary_self_intersection_reported():
    """The papers' results (docs/conventions.md): the primary configuration may self-intersect, e.g. omega = 3 pi/4,
    small rho."""
    f = finger(rho=1.2, omega=3 * math.pi / 4, phalanges=3)
    pc = T.primary_circle(f)
    assert pc.exists and pc.self_intersects and pc.self_intersections == ((1, 3),)
    rep = T.primary_report(f)
    assert rep["exists"] and rep["self_intersects"] and rep["grasp"] is None
    assert "self-intersects" in rep["message"]
    ok = T.primary_circle(finger(rho=2.0, omega=3 * math.pi / 4))
    assert ok.exists and not ok.self_intersects


def test_primary_report_contract():
    rep = T.primary_report(finger(rho=2.0, omega=W3, phalanges=4))
    json.dumps(rep)
    assert {"exists", "threshold_rho", "J", "min_phalanges", "circle", "grasp", "self_intersects"} <= set(rep)
    assert rep["exists"] and rep["J"] == 2 and rep["min_phalanges"] == 3 and rep["threshold_rho"] == pytest.approx(3)
    assert rep["circle"]["radius"] == pytest.approx(math.sqrt(3) / 24)
    assert rep["grasp"]["fingers"][0]["u"] == [1, 1, 1, 1] and rep["grasp"]["fingers"][0]["v"] == [1, 1, 1, 0]
    short = T.primary_report(finger(rho=2.9, omega=W3, phalanges=3))
    assert short["exists"] and short["min_phalanges"] == 5 and short["grasp"] is None
    assert "needs 5" in short["message"]
    none = T.primary_report(finger(rho=3.5, omega=W3))
    json.dumps(none)
    assert none["exists"] is False and none["grasp"] is None and "Theorem 15" in none["message"]
    fib = T.primary_report(finger(rho=G + 1, omega=W3, lengths="fibonacci", scale=G + 1))
    assert fib["exists"] and fib["grasp"] is not None


# --------------------------------------------------------------------------------------------
# Theorem 13
# --------------------------------------------------------------------------------------------


def test_theorem13_exhaustive_rho2():
    """omega = 2 pi/3, rho = 2: no configuration with K <= 8 self-intersects (4^K each)."""
    for k in range(1, 9):
        f = finger(rho=2.0, omega=W3, phalanges=k)
        U, V = all_controls(k)
        assert not self_intersecting_batch(f, U, V).any(), k


def test_theorem13_counterexample_rho15():
    """rho = 1.5: the proof's counterexample u = 1, v = (0, 1, 1, 0, ...) self-intersects for J >= 4.

    The text says "v_2 = v_3 = 1 and v_j = 0 for every j = 3, ..., J" (contradictory at j = 3);
    the reading v_3 = 0 never self-intersects: the counterexample needs v_3 = 1 (docs/conventions.md, typos).
    """
    for j in range(4, 15):
        f = finger(rho=1.5, omega=W3, phalanges=j)
        assert self_intersections(f, [1] * j, [0, 1, 1] + [0] * (j - 3)) == [(1, 4)]
        assert self_intersections(f, [1] * j, [0, 1, 0] + [0] * (j - 3)) == []
    f = finger(rho=1.5, omega=W3, phalanges=6)
    U, V = all_controls(6)
    assert self_intersecting_batch(f, U, V).sum() > 0


# --------------------------------------------------------------------------------------------
# Lemma 12 and seed 001 Section 4.1: hull of R_infinity
# --------------------------------------------------------------------------------------------


def same_polygon(got: np.ndarray, expected, tol: float) -> bool:
    expected = np.asarray(expected)
    return len(got) == len(expected) and all(np.min(np.abs(got - e)) < tol for e in expected)


def is_ccw(vertices: np.ndarray) -> bool:
    a, b = vertices, np.roll(vertices, -1)
    return float(np.sum((np.conj(a) * b).imag)) > 0


@pytest.mark.parametrize("rho", [1.2, 1.5, 2.0, 2.5, 3.0, 4.0])
def test_lemma12_hull(rho):
    e = np.exp(-1j * W3)
    expected = [1 / (rho - 1), e / (rho - 1), e / rho + e**2 / (rho * (rho - 1)), e**2 / (rho * (rho - 1))]
    hull = T.asymptotic_hull(finger(rho=rho, omega=W3))
    assert hull.error_bound < 1e-14 and hull.edge_gap < 1e-12
    assert same_polygon(hull.vertices, expected, 1e-10), hull.vertices
    assert is_ccw(hull.vertices)


@pytest.mark.parametrize("rho", [G + 0.05, 2.0, G + 1, 3.0, 4.0])
def test_seed001_five_vertex_hull(rho):
    """Seed 001 Section 4.1 (printed for omega = pi/3; true for omega = 2 pi/3, docs/conventions.md, typos), finger
    lengths='fibonacci', scale=rho. S_n = sum_{k>=n} f_k rho^-k, S_0 = rho^2/(rho^2 - rho - 1)."""
    w = np.exp(-1j * W3)
    s0 = rho**2 / (rho**2 - rho - 1)
    s1, s2 = s0 - 1, s0 - 1 - 1 / rho
    expected = [s0, w * s0, w + w**2 * s1, w**2 * s1, 1 + w**2 * s2]
    hull = T.asymptotic_hull(finger(rho=rho, omega=W3, lengths="fibonacci", scale=rho))
    assert same_polygon(hull.vertices, expected, 1e-9), hull.vertices
    printed = T.asymptotic_hull(finger(rho=rho, omega=math.pi / 3, lengths="fibonacci", scale=rho))
    assert not same_polygon(printed.vertices, expected, 1e-3)  # omega = pi/3 literally: another hull


@pytest.mark.parametrize(
    "f",
    [finger(rho=2.0, omega=2.0), finger(rho=1.7, omega=W5, curl="ccw", heading=1.0, base=(1, 2, 0), scale=2.0),
     finger(rho=2.2, omega=1.1, lengths="fibonacci", heading=-0.5), finger(rho=1.4, omega=math.pi / 2)],
)
def test_hull_contains_reachable_set(f):
    """Every endpoint of R_8 (4^8 of them) lies in the hull; its vertices are attained by R_K."""
    hull = T.asymptotic_hull(f)
    assert is_ccw(hull.vertices)
    pts = T.reachable_endpoints(f, 8)
    a, b = hull.vertices, np.roll(hull.vertices, -1)
    outward = (b - a) * -1j
    outward /= np.abs(outward)
    excess = (np.conj(outward)[None, :] * (pts[:, None] - a[None, :])).real
    assert excess.max() < hull.error_bound + 1e-12
    g = f.model_copy(update={"phalanges": hull.truncation})
    for vert, (u, v) in zip(hull.vertices, hull.controls, strict=True):
        assert abs(junctions(g, u, v)[-1] - vert) < 1e-12 * (1 + abs(vert))


def test_reachable_endpoints_order_and_values():
    f = finger(rho=1.8, omega=1.2, curl="ccw", heading=0.3, base=(0.5, -1, 2), lengths="fibonacci", scale=1.5)
    for k in range(0, 7):
        pts = T.reachable_endpoints(f, k)
        assert len(pts) == 4**k
        if k:
            U, V = all_controls(k)
            assert np.max(np.abs(pts - junctions_batch(f, U, V)[:, -1])) < 1e-12


# --------------------------------------------------------------------------------------------
# Proposition 19 / Remark 20 and the prepend map (eqs. 34-35)
# --------------------------------------------------------------------------------------------


def paper_f(d: int, rho: float, omega: float):
    """Seed 000 eq. (18)/(34) as printed."""
    rot = np.exp(-1j * (math.pi - omega))
    return {1: lambda x: x / rho, 2: lambda x: rot * x / rho,
            3: lambda x: (x + 1) / rho, 4: lambda x: rot * (x + 1) / rho}[d]


def test_eq35_composition_order():
    """Eq. (35) prints x_J = f_{d_J} o ... o f_{d_1}(0) with the maps of eq. (34) (angle pi - omega).
    The prepend map of docs/conventions.md, g_{(u,v)} composed as g_{d_1} o ... o g_{d_J}(0), reproduces
    the kinematics for every control of length <= 4; the printed order, and the printed angle, do not."""
    rho = 2.0
    f = finger(rho=rho, omega=W3)
    mismatch_order = mismatch_angle = mismatch_paper = 0
    for k in range(1, 5):
        U, V = all_controls(k)
        ends = junctions_batch(f, U, V)[:, -1]
        for u, v, end in zip(U, V, ends, strict=True):
            pairs = list(zip(u.tolist(), v.tolist(), strict=True))
            x = 0j
            for pu, pv in reversed(pairs):  # g_{d_1} o ... o g_{d_J}: the innermost is d_J
                x = T.prepend_map(f, pu, pv, x)
            assert abs(x - end) < 1e-14
            y = 0j
            for pu, pv in pairs:  # printed order
                y = T.prepend_map(f, pu, pv, y)
            mismatch_order += abs(y - end) > 1e-9
            z = 0j
            for pu, pv in pairs:
                z = paper_f(1 + 2 * pu + pv, rho, W3)(z)  # d(u, v) of Section 6.2, printed maps and order
            mismatch_paper += abs(z - end) > 1e-9
            w = 0j
            for pu, pv in reversed(pairs):  # right order, printed angle pi - omega
                w = paper_f(1 + 2 * pu + pv, rho, W3)(w)
            mismatch_angle += abs(w - end) > 1e-9
    assert mismatch_order > 0 and mismatch_paper > 0 and mismatch_angle > 0


@pytest.mark.parametrize("rho", [2.0, 2.5])
def test_prop19_self_similar_family(rho):
    """Remark 20 (2 <= rho < 3, omega = 2 pi/3): every child of the primary circle down to depth 2 is
    a grasp (4 + 16 children, all verified); radii scale by 1/rho per prepended pair."""
    f = finger(rho=rho, omega=W3)
    pc = T.primary_circle(f)
    f = f.model_copy(update={"phalanges": pc.min_phalanges})
    u, v, a = pc.controls(pc.min_phalanges, W3)
    kids = T.self_similar_family(f, u, v, a, pc.center, pc.radius, depth=2)
    assert len(kids) == 4 + 16
    for kid in kids:
        n = len(kid.prefix)
        assert kid.radius == pytest.approx(pc.radius / rho**n, rel=1e-12)
        assert kid.finger.phalanges == pc.min_phalanges + n
        assert kid.alpha[:n] == (0.0,) * n
        child_problem = T.circle_problem([kid.finger], kid.center, kid.radius)
        report = verify(child_problem, grasp_of(kid.finger, kid.u, kid.v, kid.alpha))
        assert report.valid
        # the child's contact phalanges are the parent's, shifted by the prefix
        assert {c.phalanx for c in report.contacts if c.alpha > 0} == {n + c for c in pc.contacts}


def test_self_similar_family_drops_invalid_children():
    """Children are kept only when the verifier accepts them. Outside Remark 20's range
    (omega = 1.3, rho = 1.1) an extended prefix runs into the grasp: only the 2 + 4 children with
    retracted prefixes survive, and the verifier rejects e.g. prefix (1, 0)."""
    f = finger(rho=1.1, omega=1.3)
    pc = T.primary_circle(f)
    f = f.model_copy(update={"phalanges": pc.min_phalanges})
    u, v, a = pc.controls(pc.min_phalanges, f.omega)
    kids = T.self_similar_family(f, u, v, a, pc.center, pc.radius, depth=2)
    assert len(kids) == 6 and all(pu == 0 for kid in kids for pu, _ in kid.prefix)
    child = f.model_copy(update={"phalanges": pc.min_phalanges + 1})
    c = T.prepend_map(f, 1, 0, pc.center)
    report = verify(T.circle_problem([child], c, pc.radius / f.rho), grasp_of(child, (1,) + u, (0,) + v, (0.0,) + a))
    assert not report.valid and report.kinds() <= {"penetration", "self_intersection"}
    with pytest.raises(ValueError):
        T.self_similar_family(finger(rho=2.0, omega=W3, lengths="fibonacci"), u, v, a, pc.center, pc.radius, 1)


def test_asymptotic_hull_needs_a_bounded_law():
    with pytest.raises(ValueError, match="rho > phi"):
        T.asymptotic_hull(finger(rho=1.5, omega=W3, lengths="fibonacci"))
    with pytest.raises(ValueError, match="length law"):
        T.asymptotic_hull(finger(rho=2.0, omega=W3, lengths=[1.0, 0.5, 0.25]))
