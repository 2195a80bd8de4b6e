"""The many-finger master: each of its paths forced on a real hand, every answer re-verified,
and the master cross-checked against the enumeration's combination search and the direct MILP."""

from __future__ import annotations

import math
import time

import pytest
from conftest import DEEP

import problems
from planner.check.verify import verify
from planner.geometry import fingers_cross
from planner.instances import random_soft_hand, soft_cylinder_hand, soft_ring_hand, two_fingers
from planner.model.schema import Problem
from planner.solve.backends import master as master_mod
from planner.solve.backends.base import SolveOptions
from planner.solve.plan import make_backend, plan


def solve(problem, solver="highs", **kw):
    return make_backend("master", solver).solve(problem, SolveOptions(**{"time_limit_s": 60.0, **kw}))


def assert_valid(problem, outcome):
    for cand in outcome.candidates:
        rep = verify(problem, cand.spec(problem))
        assert rep.valid, rep.violations


def test_grasp_found_on_the_papers_cylinder():
    problem = Problem.model_validate(problems.load("cylinder_five_fingers"))
    out = solve(problem)
    assert out.status == "optimal" and len(out.candidates) == 1
    assert_valid(problem, out)
    assert out.stats["master_solves"] >= 1 and out.stats["interacting_fingers"] == 5


def test_infeasible_is_proven_by_the_master_milp():
    problem = Problem.model_validate(soft_cylinder_hand(12, seed=1))
    out = solve(problem)
    assert out.status == "infeasible" and not out.candidates
    assert out.stats["master_solves"] == 1 and sum(out.stats["configs_per_finger"]) > 0


def crossing_hands():
    """Soft hands whose first master choice crosses (found among a fixed seeded list: which
    choice HiGHS makes first is the solver's business, so the test does not pin one seed)."""
    out = []
    for data in [soft_ring_hand(7, 12, seed=s) for s in range(6)] + [random_soft_hand(s) for s in (1, 14, 157, 185)]:
        problem = Problem.model_validate(data)
        res = solve(problem)
        if res.stats["crossing_rounds"]:
            out.append((problem, res))
    return out


def test_crossing_fingers_get_their_members_expanded_and_conflict_rows():
    """Coplanar soft fingers: where the first choice crosses, the groups involved are expanded
    into their member configurations (lazy candidates) with the conflicts as rows, and the
    answer has no crossing."""
    hands = crossing_hands()
    assert len(hands) >= 3
    for problem, out in hands:
        st = out.stats
        assert out.status in ("optimal", "infeasible")
        assert_valid(problem, out)
        assert st["expanded_groups"] >= 2 and st["conflict_rows"] >= 1
        assert st["expanded_members"] < sum(st["configs_per_finger"])  # only some groups were expanded
        if not out.candidates:
            continue
        cand = out.candidates[0]
        fingers = {f.name: f for f in problem.hand.fingers}
        used = [n for n, (u, _v, _a) in cand.fingers.items() if any(u)]
        for i, a in enumerate(used):
            for b in used[i + 1:]:
                ua, va, _ = cand.fingers[a]
                ub, vb, _ = cand.fingers[b]
                assert not fingers_cross(fingers[a], ua, va, fingers[b], ub, vb)


def test_infeasible_when_every_balanced_choice_crosses():
    problem = Problem.model_validate(random_soft_hand(161))
    out = solve(problem)
    assert out.status == "infeasible"
    assert out.stats["crossing_rounds"] >= 1 and out.stats["conflict_rows"] >= 1
    ref = make_backend("enumeration").solve(problem, SolveOptions(time_limit_s=30))
    assert ref.status == "infeasible"


def test_unbalanced_choices_are_cut_and_the_search_goes_on():
    problem = Problem.model_validate(soft_cylinder_hand(12, seed=3))
    out = solve(problem)
    assert out.status == "optimal"
    assert_valid(problem, out)
    assert out.stats["equilibrium_cuts"] >= 1 and out.stats["master_solves"] == out.stats["equilibrium_cuts"] + 1


@pytest.mark.exclusive  # a wall-clock bound: measured with the machine to itself, after the parallel run
def test_time_limit_hit_while_listing_candidates():
    problem = Problem.model_validate(soft_ring_hand(10, 16, seed=1))
    t0 = time.monotonic()
    out = solve(problem, time_limit_s=0.05)
    assert time.monotonic() - t0 < 0.05 + 1.0
    assert out.status == "timeout" and not out.candidates and out.stats["stopped_by"] == "time"


def test_time_limit_hit_between_master_rounds(monkeypatch):
    """A round that overruns the deadline (here: the first crossing check waits for it) stops
    the search at the next check, with what it has."""
    real = master_mod._Master.crossings

    def slow(self, chosen):
        while time.monotonic() < self_deadline[0]:
            time.sleep(0.01)
        return real(self, chosen)

    self_deadline = [0.0]
    problem = crossing_hands()[0][0]  # its first choice crosses
    monkeypatch.setattr(master_mod._Master, "crossings", slow)
    opts = SolveOptions(time_limit_s=1.0)
    self_deadline[0] = opts.stop.at
    out = make_backend("master").solve(problem, opts)
    # one master round, then the deadline seen at the next check: no second round
    assert out.status == "timeout" and out.stats["stopped_by"] == "time" and out.stats["master_solves"] == 1


def test_distinct_solutions_by_no_good_cuts():
    problem = Problem.model_validate(soft_ring_hand(5, 12, seed=0))
    out = solve(problem, max_solutions=4)
    pats = [c.pattern() for c in out.candidates]
    assert len(pats) == 4 and len(set(pats)) == 4
    assert_valid(problem, out)
    assert out.stats["no_good_cuts"] >= 3


def test_scip_is_selectable_and_agrees():
    for data in (problems.load("cylinder_five_fingers"), soft_ring_hand(5, 12, seed=0), soft_cylinder_hand(12, 1)):
        problem = Problem.model_validate(data)
        a, b = solve(problem, "highs"), solve(problem, "scip")
        assert a.status == b.status
        assert b.solver == "master/scip"
        assert_valid(problem, b)


@pytest.mark.parametrize("objective", ["min_phalanges", "max_margin"])
def test_objectives_agree_with_the_enumeration(objective):
    checked = 0
    for seed in range(30):
        problem = Problem.model_validate(random_soft_hand(seed))
        ref = make_backend("enumeration").solve(problem, SolveOptions(time_limit_s=3, objective=objective))
        if ref.status != "optimal":
            continue
        res = plan(problem, method="master", objective=objective)
        assert res.status == "optimal"
        best = res.grasps[0]
        if objective == "min_phalanges":
            assert best.phalanges == ref.candidates[0].extended()
        else:
            from planner.solve.plan import certify

            assert best.margin == pytest.approx(certify(problem, ref.candidates[0]).margin, abs=1e-6)
        checked += 1
    assert checked >= 5


CROSS = list(range(240))


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(8 if DEEP else 4))
def test_master_agrees_with_the_combination_search(chunk):
    """240 random soft-contact hands (2-4 coplanar fingers, or five on three planes around a
    cylinder; K 6-10; the first 120 unless GRASP_PLANNER_DEEP_TESTS=1), 30 per chunk: grasp /
    no grasp agree wherever the enumeration decides within 6 s, every grasp is valid, and the
    master always decides."""
    decided = 0
    for seed in CROSS[30 * chunk: 30 * (chunk + 1)]:
        problem = Problem.model_validate(random_soft_hand(seed))
        a = solve(problem, time_limit_s=30)
        # 6 s: the slowest the enumeration decides takes 5.2 s (idle machine); the rest of the
        # undecided ones take far longer than 10 s (8 of 240)
        b = make_backend("enumeration").solve(problem, SolveOptions(time_limit_s=6))
        assert_valid(problem, a)
        assert_valid(problem, b)
        assert a.status != "timeout", seed
        if b.status == "timeout":
            continue
        assert (a.status == "infeasible") == (b.status == "infeasible"), (seed, a.status, b.status)
        decided += 1
    assert decided >= 25


@pytest.mark.slow
def test_master_agrees_with_the_direct_milp_on_small_hands():
    """48 two-finger hands (opposing fingers sharing a base, K 3-6, circles tangent to two
    phalanges by construction and -2 % near misses; the 24 of seed 0 unless
    GRASP_PLANNER_DEEP_TESTS=1): the direct MILP agrees where it answers."""
    compared = graspable = 0
    seeds = (0, 1) if DEEP else (0,)
    for k in (3, 4, 5, 6):
        for seed in seeds:
            for data in two_fingers(k, count=6, seed=seed):
                problem = Problem.model_validate(data)
                a = solve(problem)
                b = make_backend("milp").solve(problem, SolveOptions(time_limit_s=10))
                assert_valid(problem, a)
                assert_valid(problem, b)
                if b.status == "timeout":
                    continue
                assert (a.status == "infeasible") == (b.status == "infeasible"), (data["name"], a.status, b.status)
                compared += 1
                graspable += a.status != "infeasible"
    assert compared >= 20 * len(seeds) and graspable >= 3 * len(seeds)


@pytest.mark.exclusive  # a wall-clock bound: measured with the machine to itself, after the parallel run
def test_a_seven_finger_soft_hand_given_two_seconds_answers_within_two_and_a_half():
    for seed in (0, 1):  # seed 0 is answered in about 1.2 s, seed 1 is cut off by the limit
        data = soft_ring_hand(7, 16, seed=seed)
        t0 = time.monotonic()
        res = plan(data, time_limit=2.0)
        elapsed = time.monotonic() - t0
        assert elapsed <= 2.5, (seed, elapsed, res.stats.get("stopped_by"))
        assert res.method == "master"
        assert res.status in ("optimal", "feasible", "infeasible", "timeout")
        assert all(verify(data, g.candidate.spec(Problem.model_validate(data))).valid for g in res.grasps)


def test_the_normal_wrench_is_the_wrench_of_the_contact_point():
    """The candidate searches write a contact's wrench from its normal and plane height
    (contact.normal_wrench); it must be the column wrench_matrix computes from the point."""
    import numpy as np

    from planner.check.contact import ContactCandidate, normal_wrench, wrench_matrix

    problem = Problem.model_validate(problems.load("cylinder_five_fingers"))
    obj = problem.object
    zc = obj.center_3d[2]
    for a, z in ((0.3, 0.0), (2.0, 0.5), (-1.1, 1.0), (3.0, 0.25)):
        n = complex(math.cos(a), math.sin(a))
        p = obj.center_c - obj.radius * n
        c = ContactCandidate("f", 1, np.array([p.real, p.imag, z]), np.array([n.real, n.imag, 0.0]))
        assert wrench_matrix(problem, [c])[:, 0] == pytest.approx(normal_wrench(a, z - zc, True), abs=1e-12)


def test_the_anytime_master_plans_many_fingers_at_large_k():
    """10 fingers at K = 24 (a soft ring): the feasible objective plans on the columns found so
    far (phalanges 1..J first) and returns a grasp the verifier accepts, long before the
    complete columns (tens of millions of nodes) could be listed."""
    problem = Problem.model_validate(soft_ring_hand(10, 24, seed=2))
    out = solve(problem)
    assert out.status == "optimal" and len(out.candidates) == 1
    assert_valid(problem, out)
    assert out.stats["anytime_rounds"] >= 1
    assert out.stats["nodes"] < 5_000_000


def test_the_candidate_stream_ends_with_the_complete_columns():
    """CandidateStream with levels, advanced in small steps, ends with exactly the list the
    complete search gives (the master's proof of infeasibility stands on it)."""
    from planner.solve.backends.finger_search import CandidateStream, FingerModel, finger_configurations

    for data in (soft_ring_hand(7, 14, seed=1), soft_cylinder_hand(12, seed=0)):
        problem = Problem.model_validate(data)
        for finger in problem.hand.fingers[:3]:
            fm = FingerModel(finger, problem)
            whole = finger_configurations(fm, lambda: None, {})
            stream = CandidateStream(fm, lambda: None, {}, levels=(4, 8, 12))
            while not stream.done:
                stream.advance(3000)
            got = stream.candidates()
            assert len(got) == len(whole)
            for a, b in zip(got, whole, strict=True):
                assert a["nphal"] == b["nphal"] and (a["idx"] == b["idx"]).all() and (a["ms"] == b["ms"]).all()
                assert (a["sa"] == b["sa"]).all() and (a["ang"] == b["ang"]).all()


def test_partial_columns_never_claim_infeasible(monkeypatch):
    """An infeasible hand: the anytime rounds' masters (on part of the columns) find nothing and
    say nothing; the answer comes from the master on the complete columns."""
    monkeypatch.setattr(master_mod, "ANYTIME_NODES", 200)  # many partial rounds
    problem = Problem.model_validate(soft_cylinder_hand(12, seed=1))
    out = solve(problem)
    assert out.status == "infeasible" and not out.candidates
    assert out.stats.get("anytime_rounds", 0) >= 1
    from planner.solve.backends.finger_search import FingerModel, finger_configurations

    fingers = [f for f in problem.hand.fingers if problem.interacting(f)]
    assert out.stats["configs_per_finger"] == [len(finger_configurations(FingerModel(f, problem), lambda: None, {}))
                                               for f in fingers]


def test_several_grasps_asked_for_come_from_the_complete_columns():
    """max_solutions > 1 (feasible): the anytime path, which stops at its first grasp, is not
    taken; the complete master lists as many as exist (found by a review: 12 of 50 before)."""
    problem = Problem.model_validate(soft_ring_hand(4, 16, seed=2, tolerance=3e-4))
    out = solve(problem, max_solutions=50)
    assert out.status == "optimal" and len(out.candidates) == 50
    assert "anytime_rounds" not in out.stats
    assert_valid(problem, out)
