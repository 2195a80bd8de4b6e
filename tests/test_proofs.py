"""``infeasible`` stays a proof with friction and loads on soft contacts (docs/proofs.md).

Each hole a reviewer found gets a constructed hand that answered wrong before the fix, then a
random family of soft-contact, friction-and-load hands near their limits (loads a few per cent
inside or outside what the hand can hold, contact lines anywhere in the tolerance band) on
which the master, the enumeration and an exhaustive count over every configuration agree.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from conftest import DEEP

from planner import plan
from planner.check.contact import contact_candidates, contact_widening, representative_arm
from planner.check.forces import load_margin
from planner.geometry import arm_interval, normal_spread, penetrates
from planner.geometry.kinematics import junctions
from planner.model.schema import parse_problem
from planner.solve.backends.enumeration import EquilibriumTest

OMEGA = 2 * math.pi / 3
CIRCLE = {"shape": "circle", "center": [0.0, 0.0], "radius": 1.0, "z": 0.0}


def line_finger(name: str, angle: float, arm: float, length: float = 2.0) -> dict:
    """One phalanx on the line at distance ``arm`` from the centre with outward normal at
    ``angle`` (the contact normal points back at the centre), its middle on the foot."""
    n = complex(math.cos(angle), math.sin(angle))
    foot = arm * n
    t = n * 1j
    base = foot - 0.5 * length * t
    return {"name": name, "rho": 2.0, "omega": OMEGA, "phalanges": 1, "lengths": [length],
            "base": [base.real, base.imag, 0.0], "heading": math.atan2(t.imag, t.real), "curl": "cw"}


def step_finger(name: str, angle: float, arm: float, step: float, lift: float = 0.0) -> dict:
    """Three phalanges, omega = pi/2, ccw. Alone, phalanx 1 lies on the line at distance ``arm``
    (foot at its base); ``u = (0, 1, 1)`` puts phalanx 3 on the parallel line at ``arm + step``
    (foot at its start): two members of one normal group with different arms. Phalanx 3 is too
    short to touch when phalanx 1 is extended too. ``lift`` moves the base along the line."""
    rot = complex(math.cos(angle + math.pi), math.sin(angle + math.pi))  # local -x -> outward
    base = rot * complex(-arm, lift)
    return {"name": name, "rho": 2.0, "omega": math.pi / 2, "phalanges": 3, "lengths": [1.0, step, 0.5],
            "base": [base.real, base.imag, 0.0], "heading": angle + math.pi + math.pi / 2, "curl": "ccw"}


def problem(fingers: list[dict], tol: float, mu: float, force=(0.0, 0.0), mz: float = 0.0) -> dict:
    return {"name": "proof", "hand": {"fingers": fingers}, "object": CIRCLE,
            "options": {"tolerance": tol, "friction": mu, "time_limit": 30,
                        "load": {"force": [force[0], force[1], 0.0], "moment": [0.0, 0.0, mz]}}}


def answers(data: dict, methods=("master", "enumeration")) -> dict[str, str]:
    out = {}
    for m in methods:
        r = plan(data, method=m, near_miss=False)  # the fixed pose's proof is the question, not a near miss
        assert all(g.report.valid for g in r.grasps)
        out[m] = r.status
    return out


# -- the constructed holes --------------------------------------------------------------------


def test_the_master_allows_every_arm_in_the_tolerance_band():
    """Two lines at d = 1.008 from a unit circle (tol 0.01, mu 0.5) hold a twist up to
    mu (d_L + d_R) = 1.008; with contacts put at r the master's rows allowed only 1.0 and it
    answered ``infeasible`` at mz = 1.005 while a grasp exists."""
    fingers = [line_finger("L", math.pi, 1.008), line_finger("R", 0.0, 1.008)]
    assert answers(problem(fingers, 0.01, 0.5, mz=1.005)) == {"master": "optimal", "enumeration": "optimal"}
    # and past what the hand can hold it is a proof, for both
    assert answers(problem(fingers, 0.01, 0.5, mz=1.02)) == {"master": "infeasible", "enumeration": "infeasible"}


def test_a_group_is_cut_only_for_what_all_its_members_cannot_hold():
    """One group (normal +x) with members at arms 0.992 and 1.008: the first cannot hold the
    twist, the second can. A group no-good after the first member's exact rejection cut the
    second too (``infeasible``); the cut is now proven over the group's arm band or is a member's."""
    fingers = [step_finger("L", math.pi, 0.992, 0.016), line_finger("R", 0.0, 1.008)]
    data = problem(fingers, 0.01, 0.5, mz=1.004)
    res = plan(data, method="master")
    assert res.status == "optimal"
    assert res.grasps[0].candidate.fingers["L"][0] == (0, 1, 1)  # the member at the longer arm
    assert answers(data)["enumeration"] == "optimal"


def test_the_minimum_force_bound_uses_the_longest_arm():
    """A twist |mz| needs normal forces of at least (|mz| - e) / ((r + tol) mu): the prune's
    slack must come from that bound, not from r mu (which overstates the force and prunes more)."""
    data = problem([line_finger("L", math.pi, 1.0)], 0.01, 0.5, mz=1.0)
    p = parse_problem(data)
    test = EquilibriumTest.of(p)
    e_l = 1e-6 * (1.0 + 1.0)
    sound = (1.0 - e_l) / ((1.0 + 0.01) * 0.5)
    assert test.eps >= 2.0 * math.asin(e_l / sound) + 2.0 * math.atan(0.5)


def _self_group_hand(tilt: float = 2e-8, tol: float = 1e-9) -> dict:
    """Finger A touches at -x and +x, its second normal turned by 2 tilt: "balanced alone"
    within the half-plane test's slack (1e-7 rad) but not within the verifier's 10 tol; finger
    B, on top, pushes the 4e-8 residual away. The only grasps use both fingers."""
    om = math.pi / 2 + tilt
    x1 = complex(-1.0, 1.5)
    d2 = complex(math.cos(math.pi / 2 - om), math.sin(math.pi / 2 - om))
    d3 = complex(math.cos(math.pi / 2 - 2 * om), math.sin(math.pi / 2 - 2 * om))

    def dist(l2: float) -> float:  # signed distance of phalanx 3's line from the centre
        p = x1 + l2 * d2
        return d3.real * (-p).imag - d3.imag * (-p).real

    l2 = (-1.0 - dist(0.0)) / (dist(1.0) - dist(0.0))
    p2 = x1 + l2 * d2
    l3 = ((-p2) * d3.conjugate()).real + 1.0
    a = {"name": "A", "rho": 2.0, "omega": om, "phalanges": 3, "lengths": [2.0, l2, l3],
         "base": [-1.0, -0.5, 0.0], "heading": math.pi / 2, "curl": "cw"}
    b = {"name": "B", "rho": 2.0, "omega": 2.0, "phalanges": 1, "lengths": [1.0], "base": [-0.5, 1.0, 0.0],
         "heading": 0.0, "curl": "cw"}
    return {"name": "self-group", "hand": {"fingers": [a, b]}, "object": CIRCLE,
            "options": {"tolerance": tol, "time_limit": 20}}


def test_a_group_that_balances_only_within_the_prunes_slack_stays_an_option():
    """The enumeration dropped every "self" group from the combinations (dominated by the
    finger alone); when no member holds alone within the verifier's tolerance that is a
    completeness gap: it answered ``timeout`` where the master finds the two-finger grasp."""
    data = _self_group_hand()
    got = answers(data)
    assert got == {"master": "optimal", "enumeration": "optimal"}, got
    res = plan(data, method="enumeration")
    assert all(any(u) for u, _v, _a in res.grasps[0].candidate.fingers.values())


def _nearly_balanced_finger(delta: float, tol: float) -> dict:
    """Finger A touches a circle with phalanges 1 and 3, whose normals miss being antipodal by
    ``delta`` (omega = pi/2 + delta/2); finger B, far away, never touches. A alone is a grasp
    whenever the verifier's 10 tol absorbs the residual ``delta``."""
    from scipy.optimize import brentq

    om = math.pi / 2 + delta / 2
    lengths = [2.0, 1.0, 2.0]
    x2 = complex(2, 0) + lengths[1] * complex(math.cos(om), -math.sin(om))
    d3 = complex(math.cos(2 * om), -math.sin(2 * om))

    def gap(r: float) -> float:
        return abs(((complex(1.0, -r) - x2) * d3.conjugate()).imag) - r

    r = brentq(gap, 0.2, 0.9)
    a = {"name": "A", "rho": 2.0, "omega": om, "phalanges": 3, "lengths": lengths, "base": [0, 0, 0]}
    b = {"name": "B", "rho": 2.0, "omega": 1.0, "phalanges": 1, "lengths": [0.1], "base": [50, 50, 0]}
    return {"name": "nearly-balanced", "hand": {"fingers": [a, b]},
            "object": {"shape": "circle", "center": [1.0, -r], "radius": r},
            "options": {"tolerance": tol, "time_limit": 20}}


@pytest.mark.parametrize("delta,tol", [(4e-4, 1e-4), (5e-6, 1e-6)])
def test_a_finger_balanced_within_the_tolerance_is_tried_alone(delta, tol):
    """(Found in review.) The combination search needs two fingers, so a finger that is a grasp
    alone must be tried alone; the test for "may be a grasp alone" used the fixed 1e-7 rad slack,
    not the verifier's tolerance, and the enumeration answered ``infeasible``."""
    data = _nearly_balanced_finger(delta, tol)
    grasp = {"fingers": [{"name": "A", "u": [1, 1, 1], "v": [0, 1, 1], "alpha": [1.0, 0.0, 1.0]},
                         {"name": "B", "u": [0], "v": [0], "alpha": [0.0]}]}
    from planner.check.verify import verify

    assert verify(data, grasp).valid
    assert answers(data) == {"master": "optimal", "enumeration": "optimal"}


def test_the_arm_band_and_the_widening_bound_what_members_can_do():
    lo, hi = arm_interval(1.0, 0.01)
    assert hi == 1.01 and lo == pytest.approx(math.sqrt(0.99**2 - 0.01**2))
    assert arm_interval(0.01, 0.02) == (0.0, 0.03)
    rep = np.array([math.pi, 0.0])  # in signature order: (-1, 0) before (1, 0)
    assert normal_spread(rep, [rep, np.array([math.pi + 1e-9, 1e-9])]) == pytest.approx([1e-9, 1e-9], rel=1e-6)
    p = parse_problem(problem([line_finger("L", math.pi, 1.0)], 0.01, 0.5))
    d, w = representative_arm(p)
    assert d - w == pytest.approx(lo) and d + w == pytest.approx(hi)
    # every arm in the band and every normal within the spread stays within the widening
    from planner.check.contact import contact_from_angle
    from planner.check.forces import wrench_of

    rng = np.random.default_rng(3)
    f = p.hand.fingers[0]
    for _ in range(200):
        ang, delta = rng.uniform(0, 2 * math.pi), 10 ** rng.uniform(-9, -3)
        rep_c = contact_from_angle(p, f, ang, arm=d)
        (e_f, e_m), = contact_widening(p, [rep_c], [delta], w)
        alt = contact_from_angle(p, f, ang + rng.choice([-1, 1]) * 2 * math.asin(delta / 2), arm=rng.uniform(lo, hi))
        a, b = 1.0, rng.uniform(-0.5, 0.5)
        w_rep = wrench_of(p, rep_c.point, a * rep_c.normal + b * rep_c.tangent)
        w_alt = wrench_of(p, alt.point, a * alt.normal + b * alt.tangent)
        assert np.linalg.norm(w_alt[:3] - w_rep[:3]) <= e_f * (1 + 1e-9) + 1e-15
        assert np.linalg.norm(w_alt[3:] - w_rep[3:]) <= e_m * (1 + 1e-9) + 1e-15


# -- a random family near the limits ------------------------------------------------------------


def _configs(f: dict) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
    k = f["phalanges"]
    return [(u, v) for u in itertools.product((0, 1), repeat=k) for v in itertools.product((0, 1), repeat=k)]


def _capacity(data: dict) -> float:
    """The largest load scale any configuration of the hand holds (load_margin, the exact cones).

    Exhaustive and independent of the planners: every one of a finger's 4^K configurations is
    tried, those with a segment entering the object dropped, and the rest reduced to their
    distinct contact sets; every combination of the fingers' sets is then scored (the
    instances' fingers are small and apart: they never cross)."""
    p = parse_problem(data)
    obj = p.object
    per_finger = []
    for f in p.hand.fingers:
        sets = {}
        for u, v in _configs(f.model_dump()):
            x = junctions(f, u, v)
            if any(u[k] and penetrates(obj.center_c, obj.radius, p.tol, x[k], x[k + 1]) for k in range(len(u))):
                continue
            contacts = contact_candidates(p, {f.name: (u, v)})
            sets[tuple(sorted((c.phalanx, *np.round(c.point, 12).tolist()) for c in contacts))] = contacts
        per_finger.append(list(sets.values()))
    best = 0.0
    for combo in itertools.product(*per_finger):
        contacts = [c for part in combo for c in part]
        if contacts:
            best = max(best, load_margin(p, contacts) or 0.0)
    return best


def _instance(i: int) -> tuple[dict, bool]:
    """Hand ``i`` of the family (seeded by its index, so a chunk builds only its own): 2-3
    fingers (lines and step fingers at random angles, arms anywhere in the band), mu in {0.2,
    0.5, 1}, tol in {1e-3, 1e-2}, a load in a random (fx, fy, mz) direction (half of them
    mostly a twist) at (1 +- 0.2 to 3 %) of the hand's capacity; with the truth (the load is
    below the capacity)."""
    rng = np.random.default_rng([16, i])
    while True:
        tol = float(rng.choice([1e-3, 1e-2]))
        mu = float(rng.choice([0.2, 0.5, 1.0]))
        nf = int(rng.integers(2, 4))
        start = rng.uniform(0, 2 * math.pi)
        fingers = []
        for j in range(nf):
            ang = start + 2 * math.pi * j / nf + rng.uniform(-0.3, 0.3)
            arm = 1.0 + rng.uniform(-0.95, 0.95) * tol
            if rng.random() < 0.5:
                fingers.append(line_finger(f"f{j}", ang, arm, length=float(rng.uniform(0.6, 1.2))))
            else:
                step = float(rng.uniform(0.05, 1.9) * tol)
                fingers.append(step_finger(f"f{j}", ang, arm - step / 2, step, lift=float(rng.uniform(0, 0.4) * tol)))
        direction = rng.normal(size=3)
        if rng.random() < 0.5:  # mostly a twist: carried by tangential forces, whose arms matter
            direction[:2] *= 0.1
        direction /= np.linalg.norm(direction)
        cap = _capacity(problem(fingers, tol, mu, force=(direction[0], direction[1]), mz=float(direction[2])))
        if cap <= 1e-6:
            continue
        factor = 1.0 + float(rng.choice([-1, 1])) * float(rng.uniform(0.002, 0.03))
        s = cap * factor
        return (problem(fingers, tol, mu, force=(s * direction[0], s * direction[1]), mz=float(s * direction[2])),
                factor < 1.0)


FAMILY = 200
CHUNKS = 4


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(CHUNKS))
def test_master_and_enumeration_agree_near_the_limits(chunk):
    """200 soft hands with friction and a load within a few per cent of their capacity (every
    other one unless GRASP_PLANNER_DEEP_TESTS=1; hand 107, whose LP once cycled, is always in): both
    exact methods give the exhaustive truth, a grasp below the capacity, a proof above."""
    held = 0
    count = 0
    for i in range(chunk, FAMILY, CHUNKS if DEEP else 2 * CHUNKS):  # by default every other one (hand 107 in)
        data, truth = _instance(i)
        got = answers(data)
        want = "optimal" if truth else "infeasible"
        assert got == {"master": want, "enumeration": want}, (i, data, got, truth)
        held += truth
        count += 1
    assert count == FAMILY // (CHUNKS if DEEP else 2 * CHUNKS) and 0 < held < count
