"""The approach motion (docs/contract.md, "Approach"; docs/conventions.md, "The approach"): schedules from
rest to a grasp, certified along the whole motion (planner.solve.approach), planned with ``options.approach``
and checked by the verifier (``/v1/verify``)."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from fastapi.testclient import TestClient

import problems
from api.web.app import create_app
from planner.check.certificate import Motion, certify_schedule, rest
from planner.check.verify import verify
from planner.instances import single_finger
from planner.model.schema import parse_problem
from planner.solve.approach import StageTest, finger_lower_bound, plan_approach, prefix_schedule
from planner.solve.plan import plan


def sweep() -> dict:
    """Two opposed one-phalanx fingers whose joints turn them by omega = 1 onto the lines
    y = +-0.2 tangent to the circle of radius 0.2: turning while extending sweeps each phalanx
    through the circle, turning first (everything retracted) does not."""
    fingers = [{"name": "a", "rho": 2.0, "omega": 1.0, "phalanges": 1, "scale": 2.5, "base": [-1.0, 0.2, 0.0],
                "heading": -1.0, "curl": "ccw"},
               {"name": "b", "rho": 2.0, "omega": 1.0, "phalanges": 1, "scale": 2.5, "base": [1.0, -0.2, 0.0],
                "heading": math.pi - 1.0, "curl": "ccw"}]
    return {"name": "sweep", "hand": {"fingers": fingers},
            "object": {"shape": "circle", "center": [0.0, 0.0], "radius": 0.2}, "options": {"time_limit": 10}}


def _spec(grasp: dict, approach: list | None) -> dict:
    return {"fingers": [{k: f[k] for k in ("name", "u", "v", "alpha", "tangential", "ends")} for f in grasp["fingers"]],
            "approach": approach}


@pytest.mark.parametrize("name", problems.names())
def test_bundled_problems_get_certified_schedules(name):
    data = problems.load(name)
    res = plan(data, approach=True, approach_time_limit=30)  # no deadline in the way of the proofs
    for i, g in enumerate(res.grasps):
        info = g.approach_info
        assert info["certified"] and g.approach, info
        assert info["stages"] == len(g.approach) <= info["prefix_stages"]
        assert info["minimal"], (i, info)  # issue 21: minimality proven on the bundled problems
        d = g.to_dict()
        # every control changes exactly once: the fewest moves there are
        assert info["moves"] == sum(int(x != 0) for f in d["fingers"] for x in f["u"] + f["v"])
        rep = verify(data, _spec(d, g.approach))  # the verifier certifies the same schedule again
        assert rep.valid and rep.approach["certified"], rep.approach
        for stage in g.approach:  # binary fingers end every stage at a binary state
            assert all(x in (0, 1) for f in stage["fingers"] for x in f["u"] + f["v"])


def test_one_stage_penetrates_and_the_planner_finds_two_that_do_not():
    data = sweep()
    problem = parse_problem(data)
    goal = {"a": ((1,), (1,)), "b": ((1,), (1,))}
    once = Motion(problem).stage(rest(problem), goal)
    assert once.refuted and not once.certified and "penetrates" in once.reason
    res = plan(data, approach=True)
    assert res.grasps and res.grasps[0].candidate.fingers["a"][:2] == ((1,), (1,))
    info = res.grasps[0].approach_info
    assert info["certified"] and info["stages"] == 2 and info["minimal"]  # one stage is refuted
    first = res.grasps[0].approach[0]["fingers"]
    assert [f["u"] for f in first] == [[0], [0]] and [f["v"] for f in first] == [[1], [1]]  # turn first


def test_the_checker_rejects_a_motion_that_penetrates_only_between_samples():
    """One extended phalanx turning through a small disc that it crosses only for s in about
    (0.54, 0.56): every state at s = k / 10 is valid, the stage is refuted in between."""
    h, w = -0.5, 1.0
    target = complex(-1.0, 0.0) + 0.8 * np.exp(1j * (h + 0.55 * w))
    data = {"name": "between", "hand": {"fingers": [
        {"name": "f", "rho": 2.0, "omega": w, "phalanges": 1, "scale": 2.5, "base": [-1.0, 0.0, 0.0], "heading": h,
         "curl": "ccw"}]},
        "object": {"shape": "circle", "center": [target.real, target.imag], "radius": 0.01},
        "options": {"time_limit": 5}}
    problem = parse_problem(data)
    motion = Motion(problem)
    a, b = {"f": ((1,), (0,))}, {"f": ((1,), (1,))}
    assert all(motion.invalid(motion.state_at(a, b, k / 10)) is None for k in range(11))
    verdict = motion.stage(a, b)
    assert verdict.refuted and 0.53 < verdict.at < 0.57, verdict
    # the same motion through the verifier: a grasp's approach with that stage is rejected
    spec = {"fingers": [{"name": "f", "u": [1], "v": [1], "alpha": [0.0]}],
            "approach": [{"fingers": [{"name": "f", "u": [1], "v": [0]}]},
                         {"fingers": [{"name": "f", "u": [1], "v": [1]}]}]}
    rep = verify(data, spec)
    assert "approach" in rep.kinds() and rep.approach["refuted"] and rep.approach["stage"] == 2


def test_the_prefix_schedule_is_certified_exactly_on_the_k12_family():
    checked = 0
    for data in single_finger(12):
        try:
            res = plan(data, time_limit=20, near_miss=False)  # the grasps only
        except ValueError:
            continue  # a degenerate instance the schema refuses
        if not res.grasps:
            continue
        problem = parse_problem(data)
        goal = {n: (u, v) for n, (u, v, _a) in res.grasps[0].candidate.fingers.items()}
        prefix = prefix_schedule(problem, goal)
        verdict, _ = certify_schedule(Motion(problem), prefix)
        assert verdict.certified and verdict.pieces <= len(prefix)  # exact: one piece per stage
        sched = plan_approach(problem, goal, 2.0)
        assert sched.certified and len(sched.stages) <= len(prefix)
        checked += 1
    assert checked >= 3


def test_continuous_grasps_get_schedules_with_real_controls():
    data = copy.deepcopy(problems.load("primary_2pi5"))
    for f in data["hand"]["fingers"]:
        f["controls"] = "continuous"
    res = plan(data, objective="max_quality", approach=True, time_limit=10)
    g = res.grasps[0]
    assert g.approach_info["certified"]
    assert verify(data, _spec(g.to_dict(), g.approach)).valid


def test_verify_checks_schedules_over_http():
    data = problems.load("primary_2pi3_rho2")
    res = plan(data, approach=True)
    grasp = res.grasps[0].to_dict()
    with TestClient(create_app()) as client:
        good = client.post("/v1/verify", json={"problem": data, "grasps": [_spec(grasp, grasp["approach"])]})
        assert good.status_code == 200 and good.json()["reports"][0]["valid"]
        assert good.json()["reports"][0]["approach"]["certified"]
        # everything at once: the third phalanx cuts the circle (an exact state on the way)
        once = client.post("/v1/verify", json={"problem": data, "grasps": [_spec(grasp, grasp["approach"][-1:])]})
        report = once.json()["reports"][0]
        assert once.status_code == 200 and not report["valid"]
        assert report["approach"]["refuted"] and "penetrates" in report["approach"]["reason"]
        assert [v["kind"] for v in report["violations"]] == ["approach"]
        # a schedule that does not end at the grasp
        short = client.post("/v1/verify", json={"problem": data, "grasps": [_spec(grasp, grasp["approach"][:1])]})
        assert not short.json()["reports"][0]["valid"] and "last stage" in short.text
        # a binary finger's stage takes 0 or 1: a 422 naming the field
        half = copy.deepcopy(grasp["approach"])
        half[0]["fingers"][0]["u"][0] = 0.5
        bad = client.post("/v1/verify", json={"problem": data, "grasps": [_spec(grasp, half)]})
        assert bad.status_code == 422 and "grasps.0.approach.0.fingers.0.u.0" in bad.text
        # planned over HTTP with options.approach
        asked = client.post("/v1/plan", json={**data, "options": {**data["options"], "approach": True}})
        assert asked.status_code == 200
        assert asked.json()["grasps"][0]["approach_info"]["stages"] == len(grasp["approach"])
        limit = client.post("/v1/plan", json={**data, "options": {**data["options"], "approach_time_limit": 0}})
        assert limit.status_code == 422 and "options.approach_time_limit" in limit.text


# ----------------------------------------------------------------------------------------------
# what a review of the certifier found (each failed before the fix)

def _one_finger(finger: dict, center=(10.0, 10.0), radius=0.5) -> dict:
    return {"name": "review", "hand": {"fingers": [finger]},
            "object": {"shape": "circle", "center": list(center), "radius": radius}, "options": {"time_limit": 5}}


def test_a_short_phalanx_at_an_obtuse_turn_is_no_fold_back():
    """Consecutive segments fold back only at a turn of pi (an angle): the verifier rejected a
    growing phalanx while it was within eps / sin(turn) long, which the certifier let pass."""
    data = _one_finger({"name": "f", "rho": 2.0, "omega": 2.5, "phalanges": 2, "controls": "continuous"})
    motion = Motion(parse_problem(data))
    a, b = {"f": ((1, 0), (0, 1))}, {"f": ((1, 1), (0, 1))}
    assert motion.stage(a, b).certified
    for s in (1e-12, 3.9e-12, 1e-11, 1e-6):  # the phalanx 0.25 s long, 2.5 rad from the first
        assert motion.invalid(motion.state_at(a, b, s)) is None
    assert verify(data, {"fingers": [{"name": "f", "u": [1, 3.9e-12], "v": [0, 1], "alpha": [0, 0]}]}).kinds() <= {
        "trivial", "force_balance"}  # no self-intersection


def test_collinear_disjoint_segments_do_not_cross_by_rounding():
    from planner.geometry import segment_segment_distance, segments_intersect

    d = np.exp(1j * -1.303478856296806)  # a line at an angle whose coordinates round
    a0, a1, b0, b1 = 0.1 * d, 0.4 * d, 0.4123 * d, 0.9 * d
    assert not segments_intersect(a0, a1, b0, b1)
    assert segment_segment_distance(a0, a1, b0, b1) == pytest.approx(0.0123, rel=1e-9)


def test_a_stage_ending_at_an_invalid_state_is_refuted():
    """The end of a stage is a state of the motion too: a turn a hair short of pi there is a
    fold-back by the verifier's rule (the check of the turn's passage alone missed it)."""
    data = sweep()
    data["hand"]["fingers"].append({"name": "c", "rho": 2.0, "omega": 2.0, "phalanges": 3, "controls": "continuous",
                                    "base": [5.0, 5.0, 0.0]})
    problem = parse_problem(data)
    vv = (math.pi - 1e-13) / 4
    mid = {"a": ((1,), (1,)), "b": ((1,), (1,)), "c": ((1, 0, 1), (0, vv, vv))}
    goal = {"a": ((1,), (1,)), "b": ((1,), (1,)), "c": ((0, 0, 0), (0, 0, 0))}
    motion = Motion(problem)
    assert motion.invalid(mid) is not None
    verdict, at = certify_schedule(motion, [{"a": ((0,), (1,)), "b": ((0,), (1,)), "c": goal["c"]}, mid, goal])
    assert not verdict.certified and verdict.refuted and at == 1


def test_shared_base_first_segments_at_an_acute_angle_do_not_cross():
    fingers = [{"name": "a", "rho": 2.0, "omega": 1.0, "phalanges": 1, "scale": 2.0, "controls": "continuous"},
               {"name": "b", "rho": 2.0, "omega": 1.0, "phalanges": 1, "scale": 1.0, "heading": 0.5,
                "controls": "continuous"}]
    data = {"name": "base", "hand": {"fingers": fingers},
            "object": {"shape": "circle", "center": [10.0, 10.0], "radius": 0.5}, "options": {"time_limit": 5}}
    motion = Motion(parse_problem(data))
    a, b = {"a": ((0,), (0,)), "b": ((0,), (0,))}, {"a": ((1,), (0,)), "b": ((1,), (0,))}
    assert motion.stage(a, b).certified
    assert motion.invalid(motion.state_at(a, b, 1.2e-12)) is None  # leaving in two directions
    same = {"a": ((1,), (0,)), "b": ((1,), (0,))}
    data["hand"]["fingers"][1]["heading"] = 0.0
    assert Motion(parse_problem(data)).invalid(same) is not None  # one direction: they overlap


# ----------------------------------------------------------------------------------------------
# phalanges that become segments on a stage (the rules apply only where they are segments)

def _stage_of(data: dict, a: dict, b: dict):
    return Motion(parse_problem(data)).stage(a, b)


def test_two_phalanges_growing_behind_a_segment_are_certified():
    """Phalanges 2 and 3 grow out behind phalanx 1: while 2 is shorter than the meet distance it
    is no segment and 1 and 3 are consecutive (fold-back only); once it is one, 1 and 3 are at
    least its length apart (both turns below a right angle). The stage was left undecided at
    s = 3.6e-15, where the distance rule was applied to a pair it does not apply to."""
    data = problems.load("primary_2pi3_rho2")
    a = {"index": ((1, 0, 0, 0), (1, 0, 0, 0))}
    b = {"index": ((1, 1, 1, 0), (1, 1, 1, 0))}
    verdict = _stage_of(data, a, b)
    assert verdict.certified, verdict
    motion = Motion(parse_problem(data))
    eps = motion.eps["index"]
    lengths = motion.lengths["index"]
    for s in (0.5 * eps / lengths[1], eps / lengths[2], 2 * eps / lengths[2]):  # around the instants
        assert motion.invalid(motion.state_at(a, b, s)) is None


def test_a_phalanx_growing_between_two_segments_at_an_obtuse_turn_is_refuted():
    """Phalanx 2 grows out between 1 and 3 (consecutive until then), turned 3 pi / 4 from 1: while
    it is shorter than eps / sin(pi / 4) its end, where 3 starts, is closer than eps to 1 (a
    self-intersection by the verifier's rule on an interval of about 1e-12 in s)."""
    data = _one_finger({"name": "f", "rho": 2.0, "omega": 3 * math.pi / 4, "phalanges": 3})
    a, b = {"f": ((1, 0, 1), (0, 1, 0))}, {"f": ((1, 1, 1), (0, 1, 0))}
    motion = Motion(parse_problem(data))
    assert motion.invalid(a) is None and motion.invalid(b) is None
    verdict = motion.stage(a, b)
    assert verdict.refuted and verdict.at < 1e-10, verdict
    assert "phalanges 1 and 3" in motion.invalid(motion.state_at(a, b, verdict.at))
    # at a right angle or less, the same growth is certified (exactly: the two half-planes)
    data["hand"]["fingers"][0]["omega"] = math.pi / 2
    assert _stage_of(data, a, b).certified


def test_a_flush_phalanx_sliding_along_a_polygon_edge_is_certified_exactly():
    """card_outline_pinch in one stage: the thumb's third phalanx slides along the card's edge,
    flush (its clearance 0 on a whole range, which subdivision never decides): every phalanx
    before it points its way, so its positions cover one segment of its line, whose depth bounds
    theirs."""
    data = problems.load("card_outline_pinch")
    res = plan(data, approach=True)
    info = res.grasps[0].approach_info
    assert info["certified"] and info["stages"] == 1 and info["minimal"], info


# ----------------------------------------------------------------------------------------------
# the search over binary stage ends: exact refutations, lower bounds, shorter schedules

def _small_finger() -> dict:
    """A three-phalanx finger (64 binary states) next to a circle that many of them cut."""
    return {"name": "small", "hand": {"fingers": [{"name": "f", "rho": 1.6, "omega": 2 * math.pi / 3, "phalanges": 3}]},
            "object": {"shape": "circle", "center": [0.55, 0.35], "radius": 0.3}, "options": {"time_limit": 5}}


def _all_states(k: int) -> tuple[np.ndarray, np.ndarray]:
    bits = ((np.arange(4 ** k)[:, None] >> np.arange(2 * k - 1, -1, -1)[None, :]) & 1).astype(float)
    return bits[:, :k], bits[:, k:]


def test_every_stage_the_search_refutes_is_refuted_by_the_certifier():
    """The search's refutations (samples, and the instants no sample meets: a fold-back, a
    phalanx growing out between two segments at an obtuse turn) are exact: the certifier never
    certifies such a stage, and refutes each (a cross-check that found the certifier skipping a
    rule on the part of a stage where a growing middle phalanx is not yet proven apart)."""
    problem = parse_problem(_small_finger())
    motion = Motion(problem)
    test = StageTest(motion, problem.hand.fingers[0])
    U, V = _all_states(3)
    ia, ib = (t.ravel() for t in np.meshgrid(np.arange(64), np.arange(64), indexing="ij"))
    refuted = test.refuted(U[ia], V[ia], U[ib], V[ib])
    assert 300 < refuted.sum() < 4096 - 300
    valid = [motion.invalid({"f": (tuple(U[i]), tuple(V[i]))}) is None for i in range(64)]
    checked = 0
    for a, b in zip(ia[refuted], ib[refuted], strict=True):
        if not valid[a] or a == b:
            continue
        A = {"f": (tuple(int(x) for x in U[a]), tuple(int(x) for x in V[a]))}
        B = {"f": (tuple(int(x) for x in U[b]), tuple(int(x) for x in V[b]))}
        if motion.invalid(B) is None:
            verdict = motion.stage(A, B)
            assert verdict.refuted, (A, B, verdict)
            checked += 1
    assert checked > 100


def test_the_lower_bound_is_the_distance_in_the_graph_of_stages_not_refuted():
    """finger_lower_bound met in the middle equals the breadth-first distance (capped at 3)
    from rest in the graph of every stage between binary states that the search does not refute,
    for every goal of the three-phalanx finger: a bound over every schedule, undecided stages
    counted as possible."""
    problem = parse_problem(_small_finger())
    motion = Motion(problem)
    test = StageTest(motion, problem.hand.fingers[0])
    U, V = _all_states(3)
    ia, ib = (t.ravel() for t in np.meshgrid(np.arange(64), np.arange(64), indexing="ij"))
    edge = ~test.refuted(U[ia], V[ia], U[ib], V[ib]).reshape(64, 64)
    dist = np.full(64, 99)
    dist[0] = 0
    frontier = [0]
    for d in range(1, 4):
        frontier = [b for a in frontier for b in np.flatnonzero(edge[a]) if dist[b] > d]
        dist[frontier] = d
    bounds = {}
    for g in range(1, 64):
        if motion.invalid({"f": (tuple(U[g]), tuple(V[g]))}) is not None:
            continue
        lb = finger_lower_bound(test, (tuple(U[g]), tuple(V[g])), 3)
        bounds[lb] = bounds.get(lb, 0) + 1
        assert lb == min(3, dist[g]) or (U[g].sum() == 0 and lb == 0), (g, lb, dist[g])
    assert set(bounds) >= {1, 2}


@pytest.mark.parametrize("name", ["selfsimilar_depth2", "cylinder_five_fingers", "hexagon_five_fingers"])
def test_the_search_finds_shorter_schedules_and_proves_them_minimal(name):
    """Schedules the candidates left at 5-6 stages: the search over binary stage ends finds 2-3
    (each control moving once), certified, and proves no schedule has fewer stages."""
    data = problems.load(name)
    res = plan(data, approach=True, approach_time_limit=30)
    g = res.grasps[0]
    info = g.approach_info
    assert info["certified"] and info["minimal"] and info["stages"] <= 3, info
    rep = verify(data, _spec(g.to_dict(), g.approach))
    assert rep.valid and rep.approach["certified"], rep.approach


@pytest.mark.parametrize("finger, obj, a, b", [
    ({"name": "f", "rho": 1.7017383724282493, "omega": 1.0471965039990465, "phalanges": 5, "curl": "cw",
      "base": [-0.7495349585403144, 0.0, 0.0]},
     {"shape": "circle", "center": [-1.5287704274133964, 0.053702264474672745], "radius": 0.09988394122037317},
     {"f": ((1, 1, 0, 0, 1), (0, 1, 1, 0, 1))}, {"f": ((0, 0, 1, 1, 0), (0, 0, 1, 1, 0))}),
    ({"name": "f", "rho": 2.2645879808579616, "omega": 1.0471975511965976, "phalanges": 3, "curl": "cw",
      "base": [1.7117183273119787, -0.4383632209965933, 0.0]},
     {"shape": "circle", "center": [0.7264642952985151, -0.6071551276174716], "radius": 0.14026267064096054},
     {"f": ((1, 0, 1), (0, 0, 0))}, {"f": ((1, 1, 1), (1, 1, 0))}),
])
def test_the_verifier_agrees_with_a_certified_stage_at_the_meet_distance(finger, obj, a, b):
    """A phalanx of the meet distance between two segments keeps them exactly that far apart,
    which is no meeting: the verifier measures two phalanges of a finger relative to the
    junction between them (planner.geometry.chain.relative_pair), so the rounding of the
    junctions' coordinates (a review found distances off by 1e-4 of the meet distance there)
    no longer decides, and the states a review found rejected next to the stage's cuts pass."""
    data = {"name": "cut", "hand": {"fingers": [finger]}, "object": obj, "options": {"time_limit": 5}}
    motion = Motion(parse_problem(data))
    assert motion.stage(a, b).certified
    f = motion.fingers[0]
    ua, ub = np.asarray(a["f"][0], float), np.asarray(b["f"][0], float)
    for lo, _hi, _segs in motion._pieces(f, ua, ub)[1:]:
        for s in (lo * (1 - 1e-15), lo, lo * (1 + 1e-15), lo * (1 + 1e-9), lo * (1 + 1e-6), lo * 1.01):
            if 0 <= s <= 1:
                assert motion.invalid(motion.state_at(a, b, s)) is None, s


def test_what_the_second_review_found():
    """(1) a turn a hair past a right angle as a phalanx grows out between two segments: the
    two are closer than the meet distance while it is within 6e-5 of it (the subdivision took
    rounding-level margins for proof); (2) a turn of pi - 1e-6 after a phalanx of the meet
    distance is no fold-back (its direction is its own, not a difference of rounded junctions);
    (3) a crossing rule that applies at one instant (one phalanx stops being a segment where
    the other starts) is checked there; (4) the search refutes a constant turn as a fold-back
    only within the verifier's own band."""
    far = {"shape": "circle", "center": [10.0, 10.0], "radius": 0.5}

    def one(finger: dict) -> dict:
        return {"name": "r", "hand": {"fingers": [finger]}, "object": far, "options": {"time_limit": 5}}

    m = Motion(parse_problem(one({"name": "f", "rho": 1.656007248446469, "omega": math.pi / 2 + 0.011,
                                  "phalanges": 3, "heading": 1.3553112262635132, "curl": "ccw"})))
    a, b = {"f": ((1, 0, 1), (1, 0, 1))}, {"f": ((1, 1, 1), (1, 0, 1))}
    verdict = m.stage(a, b)
    assert not verdict.certified
    assert StageTest(m, m.fingers[0]).refuted(np.array([a["f"][0]]), np.array([a["f"][1]]),
                                                np.array([b["f"][0]]), np.array([b["f"][1]]))[0]
    m = Motion(parse_problem(one({"name": "f", "rho": 2.0, "omega": math.pi - 1e-6, "phalanges": 2,
                                  "base": [0.3, 0.7, 0.0]})))
    a, b = {"f": ((1, 0), (0, 1))}, {"f": ((1, 1), (0, 1))}
    assert m.stage(a, b).certified
    for s in (6.046309242345563e-12, 1e-11, 3e-11):
        assert m.invalid(m.state_at(a, b, s)) is None
    fingers = [{"name": "a", "rho": 2.0, "omega": 1.0, "phalanges": 1, "lengths": [1.0], "controls": "continuous"},
               {"name": "b", "rho": 2.0, "omega": 1.0, "phalanges": 1, "lengths": [1.0], "controls": "continuous",
                "base": [1.2e-12, 0.0, 0.0], "heading": math.pi}]
    m = Motion(parse_problem({"name": "r", "hand": {"fingers": fingers}, "object": far, "options": {"time_limit": 5}}))
    a = {"a": ((1.5e-12,), (0.0,)), "b": ((0.0,), (0.0,))}
    b = {"a": ((0.0,), (0.0,)), "b": ((3.0000000000035997e-12,), (0.0,))}
    assert not m.stage(a, b).certified
    m = Motion(parse_problem(one({"name": "f", "rho": 2.0, "omega": 3 * math.pi / 4 - 5e-13, "phalanges": 5})))
    test = StageTest(m, m.fingers[0])
    ua, ub = np.array([[1, 0, 0, 0, 0]], float), np.array([[1, 0, 0, 0, 1]], float)
    v = np.array([[0, 1, 1, 1, 1]], float)
    assert m.invalid(m.state_at({"f": (tuple(ua[0]), tuple(v[0]))}, {"f": (tuple(ub[0]), tuple(v[0]))}, 0.5)) is None
    assert not test.instants(ua, v, ub, v)[0]  # 3 pi - 2e-12: not a fold-back by the verifier's test


class _Clock:
    """A clock for the approach's modules that moves ``step`` seconds per reading: a machine on
    which the search's every step takes that long, whatever the real one's speed."""

    def __init__(self, step: float) -> None:
        self.step, self.now = step, 0.0

    def monotonic(self) -> float:
        self.now += self.step
        return self.now


def _hexagon_approach(monkeypatch, step: float, **options):
    import planner.check.certificate as certificate
    import planner.solve.approach as approach

    data = problems.load("hexagon_five_fingers")
    grasp = plan(data).grasps[0]
    problem = parse_problem({**data, "options": {**data["options"], "approach": True, **options}})
    controls = {n: (u, v) for n, (u, v, _a) in grasp.candidate.fingers.items()}
    clock = _Clock(step)
    with monkeypatch.context() as m:
        m.setattr(approach, "time", clock)
        m.setattr(certificate, "time", clock)
        return plan_approach(problem, controls, problem.options.approach_time_limit)


def test_the_schedule_is_counted_in_work_not_seconds(monkeypatch):
    """Issue 31: the search stopped on wall time (2 s), so a busy machine (the viewer's) got 6
    stages for the hexagon where the CLI got 2. Its budget is work now (states tested, margins
    certified): a machine on which every step of the search takes 10 ms (about 2.7 s in all) gets
    the schedule of an infinitely fast one, proven minimal, and the work done is the same."""
    fast = _hexagon_approach(monkeypatch, 0.0)
    slow = _hexagon_approach(monkeypatch, 0.01)
    assert fast.stopped_by is None and fast.minimal and len(fast.stages) == 2, fast.info()
    assert (slow.stages, slow.minimal, slow.work, slow.stopped_by) == (fast.stages, True, fast.work, None), slow.info()


def test_the_budget_and_the_time_cap_say_which_stopped_the_search(monkeypatch):
    budget = _hexagon_approach(monkeypatch, 0.0, approach_budget=2_000)
    again = _hexagon_approach(monkeypatch, 0.01, approach_budget=2_000)
    assert budget.stopped_by == "budget" and not budget.minimal and budget.certified, budget.info()
    assert (again.stages, again.work, again.stopped_by) == (budget.stages, budget.work, "budget")
    capped = _hexagon_approach(monkeypatch, 0.05, approach_time_limit=0.5)
    assert capped.stopped_by == "time_limit" and capped.certified and capped.info()["stopped_by"] == "time_limit"
