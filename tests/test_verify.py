"""The exact verifier (docs/conventions.md, what a grasp is): it accepts the papers' primary grasp and rejects each
perturbation with the right violation kind."""

from __future__ import annotations

import math

import pytest

from planner.check.verify import verify

W = 2 * math.pi / 3
# seed 000 Theorem 15 / Proposition 17 at omega = 2pi/3, rho = 2, K = 3 (computed independently
# here: incentre of the triangle of the lines of phalanges 1, 2, 3 of u = v = (1, 1, 1))
PRIMARY_C = (-0.25, -0.28867513459481287)
PRIMARY_R = 0.07216878364870324


def problem(fingers, obj=None, tol=1e-6):
    return {
        "name": "t",
        "hand": {"fingers": fingers},
        "object": obj or {"shape": "circle", "center": list(PRIMARY_C), "radius": PRIMARY_R},
        "options": {"tolerance": tol},
    }


def finger(name="f", k=3, **kw):
    return {"name": name, "rho": 2.0, "omega": W, "phalanges": k, **kw}


def grasp(*fingers):
    return {"fingers": [{"name": n, "u": u, "v": v, "alpha": a} for (n, u, v, a) in fingers]}


PRIMARY = grasp(("f", [1, 1, 1], [1, 1, 1], [1.0, 1.0, 1.0]))


def test_primary_grasp_is_valid_with_three_contacts():
    rep = verify(problem([finger()]), PRIMARY)
    assert rep.valid, str(rep)
    assert [c.phalanx for c in rep.contacts] == [1, 2, 3]
    assert rep.force_residual < 1e-12
    assert rep.max_alpha == 1.0
    assert abs(rep.min_clearance) < 1e-12
    # normals point from the contact to the centre
    for c in rep.contacts:
        to_c = (PRIMARY_C[0] - c.point[0], PRIMARY_C[1] - c.point[1])
        assert math.isclose(to_c[0] * c.normal[0] + to_c[1] * c.normal[1], PRIMARY_R, rel_tol=1e-9)


def test_tangent_point_exactly_at_the_tip_is_a_contact():
    # phalanx 3 of the primary configuration touches the circle exactly at its end x_3
    rep = verify(problem([finger()]), PRIMARY)
    tip = rep.junctions["f"][3]
    c3 = [c for c in rep.contacts if c.phalanx == 3][0]
    assert math.dist(tip[:2], c3.point[:2]) < 1e-12


@pytest.mark.parametrize("alpha", [[1.0, 0.9, 1.0], [1.0, 1.0, 0.99], [0.5, 1.0, 1.0]])
def test_perturbed_alpha_breaks_force_balance(alpha):
    rep = verify(problem([finger()]), grasp(("f", [1, 1, 1], [1, 1, 1], alpha)))
    assert not rep.valid
    assert "force_balance" in rep.kinds()


@pytest.mark.parametrize("dx,dy", [(1e-3, 0), (0, 1e-3), (-1e-3, 0), (7e-4, -7e-4)])
def test_circle_moved_by_1e_3_loses_its_contacts(dx, dy):
    obj = {"shape": "circle", "center": [PRIMARY_C[0] + dx, PRIMARY_C[1] + dy], "radius": PRIMARY_R}
    rep = verify(problem([finger()], obj), PRIMARY)
    assert not rep.valid
    assert rep.kinds() & {"not_tangent", "penetration", "foot_outside"}


def test_bigger_circle_is_penetrated():
    obj = {"shape": "circle", "center": list(PRIMARY_C), "radius": PRIMARY_R * 1.01}
    rep = verify(problem([finger()], obj), PRIMARY)
    assert "penetration" in rep.kinds()
    pen = [v for v in rep.violations if v.kind == "penetration"]
    assert {v.phalanx for v in pen} == {1, 2, 3}
    assert all(v.amount == pytest.approx(PRIMARY_R * 0.01, rel=1e-6) for v in pen)


def test_penetrating_phalanx_is_reported_with_its_depth():
    # a straight finger through the middle of a circle
    obj = {"shape": "circle", "center": [0.25, 0.0], "radius": 0.1}
    rep = verify(problem([finger(k=1)], obj), grasp(("f", [1], [0], [0.0])))
    assert "penetration" in rep.kinds()
    (v,) = [v for v in rep.violations if v.kind == "penetration"]
    assert v.phalanx == 1 and v.amount == pytest.approx(0.1)


def test_self_intersecting_configuration_of_theorem_13_is_rejected():
    # rho = 1.5: u = 1, v = (0, 1, 1, 0, ...) curls back onto the first phalanx (seed 000 Fig. 3;
    # the text's "v_j = 0 from j = 3" contradicts v_3 = 1: docs/conventions.md, typos)
    k = 12
    f = finger(k=k, rho=1.5)
    obj = {"shape": "circle", "center": [10.0, 10.0], "radius": 0.1}
    rep = verify(problem([f], obj), grasp(("f", [1] * k, [0, 1, 1] + [0] * (k - 3), [0.0] * k)))
    assert "self_intersection" in rep.kinds()


def test_folded_back_configuration_is_a_self_intersection():
    # omega = pi/2: phalanx 3 turns by 2 omega = pi relative to phalanx 1 and overlaps it
    f = {"name": "f", "rho": 2.0, "omega": math.pi / 2, "phalanges": 3}
    obj = {"shape": "circle", "center": [10.0, 10.0], "radius": 0.1}
    rep = verify(problem([f], obj), grasp(("f", [1, 0, 1], [0, 1, 1], [0.0] * 3)))
    assert "self_intersection" in rep.kinds()
    ok = verify(problem([f], obj), grasp(("f", [1, 0, 1], [0, 1, 0], [0.0] * 3)))
    assert "self_intersection" not in ok.kinds()


def test_contact_whose_foot_lies_beyond_the_segment_end_is_not_a_contact():
    # one straight phalanx [0, 0.5] on the x axis; the circle is tangent to its LINE at x = 0.7
    obj = {"shape": "circle", "center": [0.7, 0.2], "radius": 0.2}
    rep = verify(problem([finger("a", k=1)], obj), grasp(("a", [1], [0], [1.0])))
    assert rep.kinds() == {"foot_outside"}
    (v,) = [v for v in rep.violations if v.kind == "foot_outside"]
    assert v.phalanx == 1 and v.amount == pytest.approx(0.2)


def test_force_on_a_retracted_phalanx_is_rejected():
    rep = verify(problem([finger(k=4)]), grasp(("f", [1, 1, 1, 0], [1, 1, 1, 0], [1.0, 1.0, 1.0, 0.5])))
    assert rep.kinds() == {"retracted_force"}


def test_alpha_outside_unit_interval_is_rejected():
    rep = verify(problem([finger()]), grasp(("f", [1, 1, 1], [1, 1, 1], [1.2, 1.2, 1.2])))
    assert "alpha_range" in rep.kinds()


def test_all_zero_alphas_are_trivial():
    rep = verify(problem([finger()]), grasp(("f", [1, 1, 1], [1, 1, 1], [0.0, 0.0, 0.0])))
    assert rep.kinds() == {"trivial"}


def test_scaled_down_alphas_are_not_normalised():
    rep = verify(problem([finger()]), grasp(("f", [1, 1, 1], [1, 1, 1], [0.5, 0.5, 0.5])))
    assert rep.kinds() == {"trivial"}


def test_grasp_must_list_every_finger_once_with_k_controls():
    p = problem([finger("a"), finger("b", base=[5.0, 5.0, 0.0])])
    assert "structure" in verify(p, PRIMARY).kinds()  # "f" unknown, a and b missing
    short = grasp(("a", [1, 1], [1, 1], [1.0, 1.0]), ("b", [0, 0, 0], [0, 0, 0], [0.0] * 3))
    assert "structure" in verify(p, short).kinds()


def test_coplanar_fingers_that_cross_are_rejected():
    # two fingers from one base leaving in the same direction overlap: a crossing
    far = {"shape": "circle", "center": [10.0, 10.0], "radius": 0.1}
    p = problem([finger("a", k=1), finger("b", k=1)], far)
    rep = verify(p, grasp(("a", [1], [0], [0.0]), ("b", [1], [0], [0.0])))
    assert "finger_crossing" in rep.kinds()
    # a thumb (ccw) and an index (cw) sharing the base and leaving in different directions: fine
    p2 = problem([finger("a", k=1), finger("b", k=1, curl="ccw")], far)
    rep2 = verify(p2, grasp(("a", [1], [1], [0.0]), ("b", [1], [1], [0.0])))
    assert "finger_crossing" not in rep2.kinds()
    # fingers on different planes never cross
    p3 = problem([finger("a", k=1), finger("b", k=1, base=[0.0, 0.0, 1.0])], far)
    assert "finger_crossing" not in verify(p3, grasp(("a", [1], [0], [0.0]), ("b", [1], [0], [0.0]))).kinds()


def _side_fingers(z_left, z_right, names=("l", "r")):
    """Two single-phalanx fingers tangent to the unit-ish circle from left and right."""
    r = 0.2
    half = 0.25  # l_1 = 1/2 for rho = 2
    left = {"name": names[0], "rho": 2.0, "omega": W, "phalanges": 1, "base": [-r, -half, z_left],
            "heading": math.pi / 2}
    right = {"name": names[1], "rho": 2.0, "omega": W, "phalanges": 1, "base": [r, -half, z_right],
             "heading": math.pi / 2}
    return left, right


def test_cylinder_moments_are_three_dimensional():
    cyl = {"shape": "cylinder", "center": [0.0, 0.0], "radius": 0.2, "z_min": 0.0, "z_max": 1.0}
    # antipodal pair in one plane: forces and moments balance
    left, right = _side_fingers(0.0, 0.0)
    g = grasp(("l", [1], [0], [1.0]), ("r", [1], [0], [1.0]))
    assert verify(problem([left, right], cyl), g).valid
    # the same pair split over two planes: forces balance, moments do not
    left, right = _side_fingers(0.0, 1.0)
    rep = verify(problem([left, right], cyl), g)
    assert rep.kinds() == {"moment_balance"}
    assert rep.force_residual < 1e-12
    assert rep.moment_residual == pytest.approx(1.0)
    # two pairs on two planes: valid again
    l2, r2 = _side_fingers(1.0, 1.0, names=("l2", "r2"))
    g4 = grasp(("l", [1], [0], [1.0]), ("r", [1], [0], [1.0]), ("l2", [1], [0], [1.0]), ("r2", [1], [0], [1.0]))
    left, right = _side_fingers(0.0, 0.0)
    assert verify(problem([left, right, l2, r2], cyl), g4).valid


def test_circle_ignores_fingers_off_its_plane():
    circle = {"shape": "circle", "center": [0.0, 0.0], "radius": 0.2, "z": 0.0}
    left, right = _side_fingers(0.0, 1.0)
    rep = verify(problem([left, right], circle), grasp(("l", [1], [0], [1.0]), ("r", [1], [0], [1.0])))
    assert "off_plane_force" in rep.kinds()


def test_report_serialises_to_json():
    import json

    rep = verify(problem([finger()]), PRIMARY)
    d = json.loads(json.dumps(rep.to_dict()))
    assert d["valid"] is True and len(d["contacts"]) == 3
    assert d["junctions"]["f"][0] == [0.0, 0.0, 0.0]


def test_the_work_estimate_counts_what_the_verifier_compares():
    """planner.check.verify.work, in segment pairs: per grasp each finger's K (K - 1) / 2 pairs,
    K_a K_b for two coplanar fingers only, and CONTACT_PAIRS per phalanx in the object's plane
    (the old (phalanges of the hand)^2 counted fingers in other planes and no contact checks);
    the default bound admits the largest request the schema allows."""
    from planner.check.verify import CONTACT_PAIRS, DEFAULT_WORK, work
    from planner.instances import heavy_check
    from planner.model.schema import parse_problem

    heavy = parse_problem(heavy_check(1)["problem"])
    assert work(heavy, 50) == 50 * (10 * 780 + 45 * 1600 + 400 * CONTACT_PAIRS["ellipse"]) <= DEFAULT_WORK
    assert work(heavy, 0) == work(heavy, 1)
    prism = {"shape": "prism", "vertices": [[-1, -1], [1, -1], [0, 1]], "z_min": 0.0, "z_max": 1.0}
    two = parse_problem(problem([finger("a", 4, base=[2, 0, 0.5]), finger("b", 5, base=[-2, 0, 3.0])], prism))
    assert work(two, 3) == 3 * (6 + 10 + 4 * CONTACT_PAIRS["polygon"])  # b's plane misses the prism: no pairs with a
