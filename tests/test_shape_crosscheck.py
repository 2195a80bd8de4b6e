"""Cross-checks on convex objects (docs/contract.md, convex objects): at least 200 random polygon
and ellipse instances from planner.instances (the bench's generators), built flush with or
tangent to the fingers, with near misses, friction and loads in part.

* one finger: enumeration and bruteforce give the same status, every grasp verified;
* two or three fingers: the master (one MILP over every configuration) and the enumeration (its
  combination search) against an exhaustive oracle written here, which tries
  every combination of every finger's valid configurations (each finger's 4^K patterns, with
  the section's rules) with the exact forces and the verifier.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planner.check.contact import contact_candidates
from planner.check.forces import forces_excluded, solve_forces
from planner.check.result import candidate_with_forces
from planner.check.verify import verify
from planner.geometry import balanced, fingers_cross, self_intersections
from planner.geometry.kinematics import junctions
from planner.instances import shape_multi_finger, shape_single_finger, with_friction
from planner.model.schema import parse_problem
from planner.solve.plan import plan


def _single_cases() -> list[dict]:
    out = []
    for k in (3, 4, 5, 6):
        for seed in range(3):
            for i, data in enumerate(shape_single_finger(k, count=10, seed=seed)):
                if i % 3 == 1:
                    data = with_friction(data, 0.4, tag="-mu")
                elif i % 3 == 2 and i % 2:
                    data = with_friction(data, 0.3, (0.02, -0.01, 0.0, 0.0, 0.0, 0.001), tag="-load")
                out.append(data)
    return out


SINGLE = _single_cases()
MULTI = shape_multi_finger(count=80, seed=3, max_k=2)


def test_the_sets_are_large_and_mixed():
    assert len(SINGLE) + len(MULTI) >= 200
    shapes = {d["object"]["shape"] for d in SINGLE + MULTI}
    assert shapes == {"polygon", "ellipse"}
    assert any(d["options"].get("friction") for d in SINGLE + MULTI)
    assert any(d["options"].get("load") for d in SINGLE + MULTI)


@pytest.mark.parametrize("chunk", range(4))
def test_one_finger_enumeration_agrees_with_bruteforce(chunk):
    size = -(-len(SINGLE) // 4)
    part = SINGLE[chunk * size:(chunk + 1) * size]
    found = 0
    for data in part:
        res = {m: plan({**data, "options": {**data["options"], "method": m, "time_limit": 120}}, near_miss=False)
               for m in ("enumeration", "bruteforce")}
        for r in res.values():
            assert all(g.report.valid for g in r.grasps)
        assert res["enumeration"].status == res["bruteforce"].status, (data["name"], res["enumeration"].message,
                                                                     res["bruteforce"].message)
        found += bool(res["enumeration"].grasps)
    assert found >= 2  # some of them are grasps


def _alone(problem, f) -> list[tuple]:
    """Every configuration of finger ``f`` that is valid alone (no penetration, no
    self-intersection) and touches the object, one per distinct set of segments."""
    k = f.phalanges
    section = problem.object.section
    seen = {}
    for bits in range(4 ** k):
        u = tuple((bits >> (2 * i + 1)) & 1 for i in range(k))
        v = tuple((bits >> (2 * i)) & 1 for i in range(k))
        if not any(u):
            continue
        x = junctions(f, u, v)
        ks = [i for i in range(k) if u[i]]
        a, b = np.array([x[i] for i in ks]), np.array([x[i + 1] for i in ks])
        if np.any(section.penetrates(a, b, problem.tol)) or self_intersections(f, u, v):
            continue
        if not np.any(section.arrays(a, b, problem.tol)[0]):
            continue
        key = tuple(np.round(np.concatenate([a, b]), 12).tolist())
        seen.setdefault(key, (u, v))
    return list(seen.values())


def _oracle(data: dict) -> str:
    """'grasp', 'none' (every combination excluded by a proof) or 'unknown'."""
    problem = parse_problem(data)
    fingers = [f for f in problem.hand.fingers if problem.interacting(f)]
    options = [[None, *_alone(problem, f)] for f in fingers]
    unknown = False
    mu = max((problem.friction_of(f) for f in fingers), default=0.0)
    for combo in itertools.product(*options):
        if sum(c is not None for c in combo) == 0:
            continue
        config = {f.name: (c if c is not None else ((0,) * f.phalanges, (0,) * f.phalanges))
                  for f, c in zip(fingers, combo, strict=True)}
        for f in problem.hand.fingers:
            config.setdefault(f.name, ((0,) * f.phalanges, (0,) * f.phalanges))
        if any(fingers_cross(fa, *config[fa.name], fb, *config[fb.name])
               for fa, fb in itertools.combinations(fingers, 2)):
            continue
        contacts = contact_candidates(problem, config)
        if not contacts:
            continue
        ang = np.array([[np.arctan2(c.normal[1], c.normal[0]) for c in contacts]])
        if not problem.has_load and not balanced(ang, eps=2 * np.arctan(mu) + 1e-3)[0]:
            continue  # forces in cones that miss a half plane by this much cannot balance (a filter)
        forces = solve_forces(problem, contacts)
        if forces is not None:
            cand = candidate_with_forces(problem, config, contacts, forces)
            if verify(problem, cand.spec(problem)).valid:
                return "grasp"
        if not forces_excluded(problem, contacts):
            unknown = True
    return "unknown" if unknown else "none"


@pytest.mark.parametrize("chunk", range(4))
def test_several_fingers_master_and_enumeration_agree_with_an_exhaustive_oracle(chunk):
    part = MULTI[chunk::4]
    decided = 0
    for data in part:
        truth = _oracle(data)
        for method in ("master", "enumeration"):
            res = plan({**data, "options": {**data["options"], "method": method, "time_limit": 120}}, near_miss=False)
            assert all(g.report.valid for g in res.grasps)
            if truth == "grasp":
                assert res.grasps, (data["name"], method, res.status, res.message)
            if res.status == "infeasible":
                assert truth != "grasp", (data["name"], method)
            if truth == "none":
                assert res.status == "infeasible", (data["name"], method, res.status, res.message)
        decided += truth != "unknown"
    assert decided >= len(part) // 2
