"""Friction, external loads and grasp quality (docs/conventions.md, friction; issue 9).

Hand-computed cases first (antipodal contacts under a tangential load, three frictionless
contacts at 120 degrees, no force closure, rigid motions), then the verifier's cone and load
rules, the problem files, the CLI, and the cross-check of the friction planners against each
other and against the brute force on random instances.
"""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from pydantic import ValidationError

import problems
from planner import plan
from planner.check.contact import ContactCandidate, contact_candidates
from planner.check.forces import load_margin, solve_forces
from planner.check.quality import quality
from planner.check.verify import verify
from planner.cli import main
from planner.instances import single_finger, two_fingers
from planner.model.schema import parse_problem

FRICTION_METHODS = ("enumeration", "master", "bruteforce")


def tangent_finger(name: str, angle: float, curl: str, k: int = 1) -> dict:
    """A finger whose first phalanx (length 1) is tangent to the unit circle at ``angle``, its
    middle on the tangent point; later phalanges (rho = 2) curl away."""
    p = complex(math.cos(angle), math.sin(angle))
    t = p * 1j
    base = p - 0.5 * t
    return {"name": name, "rho": 2.0, "omega": 2 * math.pi / 3, "phalanges": k, "lengths": "geometric",
            "scale": 2.0, "base": [base.real, base.imag, 0.0], "heading": math.atan2(t.imag, t.real), "curl": curl}


def pair(angle_a: float, angle_b: float, **options) -> dict:
    fingers = [tangent_finger("a", angle_a, "cw"), tangent_finger("b", angle_b, "ccw")]
    return {"name": "pair", "hand": {"fingers": fingers},
            "object": {"shape": "circle", "center": [0.0, 0.0], "radius": 1.0}, "options": options}


def contacts_at(problem, angles: list[float], mu: float = 0.0, z: float = 0.0) -> list[ContactCandidate]:
    """Contacts on the unit circle at the given normal angles (points C - r n)."""
    out = []
    for a in angles:
        n = np.array([math.cos(a), math.sin(a), 0.0])
        out.append(ContactCandidate("a", 1, -n + np.array([0.0, 0.0, z]), n, mu))
    return out


# -- the contract ---------------------------------------------------------------------------------


def test_defaults_are_the_papers_model():
    p = parse_problem(problems.load("primary_2pi3_rho2"))
    assert p.options.friction == 0.0 and p.options.load.is_zero and p.frictionless
    base = plan(p).to_dict()
    data = problems.load("primary_2pi3_rho2")
    data["options"] = {**data.get("options", {}), "friction": 0.0, "load": {"force": [0, 0, 0], "moment": [0, 0, 0]}}
    same = plan(data).to_dict()
    for key in ("wall_time", "stats"):
        base.pop(key), same.pop(key)
    assert same == base
    g = base["grasps"][0]
    assert all(c["tangential"] == [0.0, 0.0] for c in g["contacts"])
    assert g["quality"]["load_margin"] is None and g["quality"]["epsilon_l1"] > 0


@pytest.mark.parametrize(
    "patch, path",
    [
        ({"options": {"friction": -0.1}}, "options.friction"),
        ({"options": {"friction": float("nan")}}, "options.friction"),
        ({"fingers": {"friction": -1}}, "hand.fingers.0.friction"),
        ({"options": {"load": {"force": [0, 0, 1]}}}, "options.load.force.2"),
        ({"options": {"load": {"moment": [1, 0, 0]}}}, "options.load.moment.0"),
        ({"options": {"load": {"force": [0, 0]}}}, "options.load.force"),
        ({"options": {"method": "milp", "friction": 0.2}}, "options.method"),
        ({"options": {"method": "minlp", "load": {"force": [0.1, 0, 0]}}}, "options.method"),
        ({"options": {"method": "milp", "objective": "max_quality"}}, "options.method"),
    ],
)
def test_bad_friction_and_load_name_the_field(patch, path):
    data = problems.load("primary_2pi3_rho2")
    data.pop("expected")
    if "fingers" in patch:
        data["hand"]["fingers"][0].update(patch["fingers"])
    if "options" in patch:
        data["options"] = {**data.get("options", {}), **patch["options"]}
    with pytest.raises(ValidationError) as err:
        parse_problem(data)
    assert path in str(err.value)


def test_cylinder_takes_a_3d_load_and_the_grasp_checks_tangential_length():
    data = problems.load("cylinder_weight_friction")
    assert parse_problem(data).options.load.force == (0.0, 0.0, -1.0)
    grasp = copy.deepcopy(data["expected"]["grasp"])
    grasp["fingers"][0]["tangential"] = grasp["fingers"][0]["tangential"][:-1]
    with pytest.raises(ValidationError, match="tangential"):
        verify(parse_problem(data), grasp)


# -- hand-computed cases ----------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["auto", "enumeration", "master"])
def test_two_antipodal_contacts_hold_a_tangential_load_up_to_2mu(method):
    """Contacts at (1, 0) and (-1, 0), normals -+x: a load (0, L) is carried by the two
    tangential forces alone (the normals cancel each other, the moments force beta_1 = beta_2 along
    +y... each at most mu alpha <= mu), so it holds iff L <= 2 mu, and load_margin = 2 mu / L."""
    mu = 0.3
    held = plan(pair(0.0, math.pi, friction=mu, load={"force": [0.0, 0.5, 0.0]}), method=method)
    assert held.status == "optimal", held
    g = held.grasps[0].to_dict()
    assert g["certificate"]["valid"]
    assert g["quality"]["load_margin"] == pytest.approx(2 * mu / 0.5, rel=1e-6)
    total = sum(np.array(c["normal"]) * c["alpha"]
                + np.array([-c["normal"][1], c["normal"][0], 0.0]) * c["tangential"][0] for c in g["contacts"])
    assert total == pytest.approx([0.0, -0.5, 0.0], abs=1e-6)  # the contacts carry the load: friction does it
    dropped = plan(pair(0.0, math.pi, friction=mu, load={"force": [0.0, 0.7, 0.0]}), method=method)
    assert dropped.status == "infeasible", dropped
    p = parse_problem(pair(0.0, math.pi, friction=mu, load={"force": [0.0, 0.7, 0.0]}))
    assert load_margin(p, contacts_at(p, [math.pi, 0.0], mu)) == pytest.approx(2 * mu / 0.7, rel=1e-6)


def test_three_frictionless_contacts_at_120_degrees():
    """Unit normals n_k at 0, 120, 240 degrees, frictionless circle: the wrench space is (fx, fy).

    epsilon_l1: the hull of the three unit vectors is the equilateral triangle with circumradius 1;
    its inradius (the distance from the centre to each side) is cos(60 deg) = 1/2. Its area is
    3 sqrt(3) / 4. epsilon_linf: the Minkowski sum of the segments [0, n_k] is a hexagon (a zonotope,
    centred at sum n_k / 2 = 0, generators n_k / 2); its support in a unit direction u is
    sum_k |u . n_k| / 2, smallest at u perpendicular to one n_k: (sin 120 + sin 120) / 2 = sqrt(3) / 2.
    """
    p = parse_problem(pair(0.0, math.pi))
    q = quality(p, contacts_at(p, [0.0, 2 * math.pi / 3, 4 * math.pi / 3]))
    assert q["dimension"] == 2
    assert q["epsilon_l1"] == pytest.approx(0.5, abs=1e-12)
    assert q["epsilon_linf"] == pytest.approx(math.sqrt(3) / 2, abs=1e-12)
    assert q["volume"] == pytest.approx(3 * math.sqrt(3) / 4, abs=1e-12)
    assert q["load_margin"] is None


def test_epsilon_is_zero_without_force_closure_and_jumps_with_friction():
    p0 = parse_problem(pair(0.0, math.pi))
    q0 = quality(p0, contacts_at(p0, [0.0, math.pi]))
    assert q0["epsilon_l1"] == 0.0 and q0["epsilon_linf"] == 0.0 and q0["volume"] == 0.0
    assert quality(p0, [])["epsilon_l1"] == 0.0
    # with friction two antipodal contacts are in force closure in (fx, fy, mz / r)
    p1 = parse_problem(pair(0.0, math.pi, friction=0.5))
    q1 = quality(p1, contacts_at(p1, [0.0, math.pi], mu=0.5))
    assert q1["dimension"] == 3 and q1["epsilon_l1"] > 0.1 and q1["epsilon_linf"] >= q1["epsilon_l1"]


def _moved(data: dict, shift: complex, turn: float) -> dict:
    """The whole problem rotated by ``turn`` about the origin, then shifted."""
    rot = complex(math.cos(turn), math.sin(turn))
    out = copy.deepcopy(data)
    for f in out["hand"]["fingers"]:
        b = complex(f["base"][0], f["base"][1]) * rot + shift
        f["base"] = [b.real, b.imag, f["base"][2]]
        f["heading"] = f.get("heading", 0.0) + turn
    c = complex(*out["object"]["center"]) * rot + shift
    out["object"]["center"] = [c.real, c.imag]
    load = out.get("options", {}).get("load")
    if load:
        fx = complex(load["force"][0], load["force"][1]) * rot
        mx = complex(load["moment"][0], load["moment"][1]) * rot
        load["force"] = [fx.real, fx.imag, load["force"][2]]
        load["moment"] = [mx.real, mx.imag, load["moment"][2]]
    return out


@pytest.mark.parametrize("name", ["pinch_friction", "cylinder_weight_friction", "circle_push_sideways"])
def test_quality_is_invariant_under_moving_and_rotating_the_problem(name):
    data = problems.load(name)
    grasp = data["expected"]["grasp"]
    cfg = {f["name"]: (f["u"], f["v"]) for f in grasp["fingers"]}
    p = parse_problem(data)
    q = quality(p, contact_candidates(p, cfg))
    for shift, turn in ((complex(3.0, -2.0), 0.0), (0j, 0.7), (complex(-1.5, 0.25), -2.1)):
        pm = parse_problem(_moved(data, shift, turn))
        qm = quality(pm, contact_candidates(pm, cfg))
        for key in ("epsilon_l1", "epsilon_linf", "volume", "load_margin"):
            if q[key] is None:
                assert qm[key] is None, key
            else:
                assert qm[key] == pytest.approx(q[key], rel=1e-7, abs=1e-9), key


# -- the verifier ------------------------------------------------------------------------------------


def test_verifier_checks_the_cone_the_tangential_forces_and_the_load():
    data = problems.load("pinch_friction")
    p = parse_problem(data)
    good = data["expected"]["grasp"]
    rep = verify(p, good)
    assert rep.valid, str(rep)
    assert all(abs(c.tangential[0]) <= c.mu * c.alpha + 1e-12 and c.tangential[0] != 0 for c in rep.contacts)
    assert rep.cone_residual == 0.0 and rep.residual_limit == pytest.approx(10 * p.tol)

    over = copy.deepcopy(good)  # beyond the cone: beta = 0.35 > mu alpha = 0.3
    for f in over["fingers"]:
        f["tangential"][0][0] = math.copysign(0.35, f["tangential"][0][0])
    rep = verify(p, over)
    assert "friction_cone" in rep.kinds() and rep.cone_residual == pytest.approx(0.05)

    stray = copy.deepcopy(good)  # a tangential force on a retracted phalanx, gamma on a circle
    stray["fingers"][0]["tangential"][2] = [0.1, 0.0]
    stray["fingers"][1]["tangential"][0][1] = 0.05
    kinds = [(v.kind, v.finger, v.phalanx) for v in verify(p, stray).violations]
    assert ("tangential_force", "right", 3) in kinds and ("tangential_force", "left", 1) in kinds

    assert "friction_cone" in verify(parse_problem({**data, "options": {"friction": 0.1}}), good).kinds()

    cyl = problems.load("cylinder_weight_friction")
    pc = parse_problem(cyl)
    assert verify(pc, cyl["expected"]["grasp"]).valid
    assert verify(pc, cyl["expected"]["grasp"]).residual_limit == pytest.approx(2e-6)
    half = copy.deepcopy(cyl["expected"]["grasp"])  # half the forces: the weight is not carried
    for f in half["fingers"]:
        f["alpha"] = [a / 2 for a in f["alpha"]]
        f["tangential"] = [[b / 2, g / 2] for b, g in f["tangential"]]
    assert "force_balance" in verify(pc, half).kinds()
    assert "trivial" not in verify(pc, half).kinds()  # with a load there is no normalisation


# -- the problem files --------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["auto", "enumeration", "master"])
def test_pinch_holds_only_with_friction(method):
    data = problems.load("pinch_friction")
    assert plan(data, friction=0.0, method=method).status == "infeasible"
    result = plan(data, method=method)
    assert result.status == "optimal"
    for c in result.grasps[0].report.contacts:
        assert 0 < abs(c.tangential[0]) <= 0.3 * c.alpha


def test_cylinder_is_held_against_its_weight_only_with_friction():
    data = problems.load("cylinder_weight_friction")
    result = plan(data)
    assert result.status == "optimal"
    g = result.grasps[0]
    assert g.report.valid and g.quality["load_margin"] >= 1.0 - 1e-6
    assert sum(c.tangential[1] for c in g.report.contacts) == pytest.approx(1.0, abs=1e-5)  # gamma carries it
    assert plan(data, friction=0.0).status == "infeasible"


@pytest.mark.parametrize("name, grasp, margin", [
    ("cylinder_weight_friction", "grasp", "load_margin"),
    ("circle_push_sideways", "grasp", "load_margin"),
    ("circle_push_sideways", "load_free_grasp", "load_free_grasp_load_margin"),
])
def test_the_recorded_load_margins_are_what_the_code_computes(name, grasp, margin):
    """Each load margin a problem file records is the load_margin of its recorded grasp's contacts
    (the numbers the README and the papers' comparison quote)."""
    data = problems.load(name)
    p = parse_problem(data)
    cfg = {f["name"]: (f["u"], f["v"]) for f in data["expected"][grasp]["fingers"]}
    assert load_margin(p, contact_candidates(p, cfg)) == pytest.approx(data["expected"][margin], rel=1e-7)


def test_a_sideways_push_is_held_by_one_grasp_and_not_by_the_load_free_one():
    data = problems.load("circle_push_sideways")
    p = parse_problem(data)
    weak = data["expected"]["load_free_grasp"]
    assert verify(parse_problem({**data, "options": {}}), weak).valid
    assert "force_balance" in verify(p, weak).kinds()
    result = plan(data)
    assert result.status == "optimal" and result.grasps[0].quality["load_margin"] > 1.0
    assert verify(p, data["expected"]["grasp"]).valid


def test_cli_friction_and_load_flags(capsys):
    assert main(["solve", "problems/pinch_friction.json", "--friction", "0"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "infeasible"
    assert main(["solve", "problems/pinch_friction.json", "--friction", "0.3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal"
    assert all(abs(c["tangential"][0]) <= c["mu"] * c["alpha"] for c in out["grasps"][0]["contacts"])
    argv = ["solve", "problems/pinch_friction.json", "--load", "0,-0.1,0,0,0,0", "--objective", "max_quality"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal" and out["grasps"][0]["quality"]["load_margin"] >= 1.0 - 1e-6
    with pytest.raises(SystemExit) as err:
        main(["solve", "problems/pinch_friction.json", "--load", "1,2"])
    assert err.value.code == 2
    assert main(["solve", "problems/pinch_friction.json", "--load", "0,0,1,0,0,0"]) == 2
    assert "options.load.force.2" in capsys.readouterr().err


# -- cross-checks -------------------------------------------------------------------------------------


def _variants(data: dict, rng: np.random.Generator) -> dict:
    out = copy.deepcopy(data)
    opts = out.setdefault("options", {})
    opts["friction"] = float(rng.choice([0.0, 0.15, 0.4, 1.0]))
    if rng.random() < 0.5:
        ang = rng.uniform(0, 2 * math.pi)
        mag = float(rng.choice([0.05, 0.3, 1.0]))
        opts["load"] = {"force": [mag * math.cos(ang), mag * math.sin(ang), 0.0],
                        "moment": [0.0, 0.0, float(rng.choice([0.0, 0.002]))]}
    elif opts["friction"] == 0.0:
        opts["friction"] = 0.4
    opts["time_limit"] = 60.0
    return out


def _one_finger_instances() -> list[dict]:
    rng = np.random.default_rng(9)
    out = []
    for k in (3, 4, 5):
        for seed in range(8):
            for inst in single_finger(k, per_kind=2, seed=seed):
                out.append(_variants(inst, rng))
    return out


ONE = _one_finger_instances()


def _found(result) -> bool:
    assert result.status in ("optimal", "infeasible"), result
    return result.status == "optimal"


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(4))
def test_friction_planners_agree_with_the_brute_force(chunk):
    """>= 200 random one-finger instances with friction and loads: the enumeration, the master
    and the brute force (no half-plane filter at all) agree on whether a grasp exists."""
    assert len(ONE) >= 200
    part = ONE[chunk::4]
    feasible = 0
    for data in part:
        answers = {m: _found(plan(data, method=m, near_miss=False)) for m in FRICTION_METHODS}
        assert len(set(answers.values())) == 1, (data["name"], data["options"], answers)
        feasible += answers["bruteforce"]
    assert 0 < feasible < len(part)  # both outcomes occur


def test_max_quality_is_the_best_over_every_grasp():
    checked = 0
    for data in ONE[:40]:  # 13 of them have a grasp
        data = copy.deepcopy(data)
        data["options"]["objective"] = "max_quality"
        best = {}
        for m in FRICTION_METHODS:
            r = plan(data, method=m, near_miss=False)
            if r.status == "optimal":
                best[m] = r.grasps[0].quality["epsilon_l1"]
        if best:
            assert len(best) == 3 and max(best.values()) - min(best.values()) <= 1e-9, (data["name"], best)
            checked += 1
    assert checked >= 10


def test_two_finger_friction_master_agrees_with_the_combination_search():
    rng = np.random.default_rng(21)
    seen = set()
    for k in (3, 4):
        for seed in range(6):
            for inst in two_fingers(k, count=4, seed=seed):
                data = _variants(inst, rng)
                a = _found(plan(data, method="enumeration", near_miss=False))
                b = _found(plan(data, method="master", near_miss=False))
                assert a == b, (data["name"], data["options"])
                seen.add(a)
    assert seen == {True, False}


def test_solve_forces_balances_a_load_exactly():
    """Contacts at (1, 0) and (-1, 0) under the load (0, 0.5): the moments ask beta_1 = -beta_2
    (t = i n is -y at the first, +y at the second), the y row 0.5 - 2 beta_1 = 0, so beta = +-0.25;
    the normals cancel (alpha_1 = alpha_2), and the smallest total normal force in the cones
    |beta| <= 0.3 alpha is alpha = 0.25 / 0.3 each."""
    p = parse_problem(pair(0.0, math.pi, friction=0.3, load={"force": [0.0, 0.5, 0.0]}))
    contacts = contacts_at(p, [math.pi, 0.0], 0.3)
    forces = solve_forces(p, contacts)
    assert forces is not None
    assert forces[:, 0] == pytest.approx([0.25 / 0.3, 0.25 / 0.3], abs=1e-7)
    assert forces[:, 1] == pytest.approx([0.25, -0.25], abs=1e-7)
    assert forces[:, 2] == pytest.approx([0.0, 0.0], abs=1e-12)
    # the balance, recomputed here: sum F + load = 0 and sum (p - C) x F = 0
    total, moment = np.array([0.0, 0.5, 0.0]), 0.0
    for c, (alpha, beta, _gamma) in zip(contacts, forces, strict=True):
        f = alpha * c.normal + beta * np.array([-c.normal[1], c.normal[0], 0.0])
        total += f
        moment += c.point[0] * f[1] - c.point[1] * f[0]
    assert total == pytest.approx([0.0, 0.0, 0.0], abs=1e-7) and moment == pytest.approx(0.0, abs=1e-7)


def test_the_contact_rule_is_one_rule_for_scalars_and_arrays():
    """planner.check.contact.touch: the verifier's one-segment path and the searches' array path give
    the same bits (distance, foot, verdict), also for segments exactly at the tolerance."""
    from planner.geometry import touch

    n = 1000
    rng = np.random.default_rng(5)
    a = rng.uniform(-1, 1, n) + 1j * rng.uniform(-1, 1, n)
    b = rng.uniform(-1, 1, n) + 1j * rng.uniform(-1, 1, n)
    c = rng.uniform(-1, 1, n) + 1j * rng.uniform(-1, 1, n)
    _, _, d = touch(c, np.zeros(n), 1e-6, a, b)
    # most radii exactly at the segment's distance or a tolerance from it (the edges), the rest random
    r = np.where(rng.random(n) < 0.8, d + 1e-6 * rng.choice([-1.0, 0.0, 1.0], n), rng.uniform(0.0, 1.0, n))
    ok, foot, dist = touch(c, r, 1e-6, a, b)
    assert 0.2 * n < ok.sum() < 0.8 * n  # both verdicts, many at the edge (measured: 258 contacts)
    for i in range(n):
        one = touch(complex(c[i]), float(r[i]), 1e-6, complex(a[i]), complex(b[i]))
        assert (one[0], one[1], one[2]) == (bool(ok[i]), complex(foot[i]), float(dist[i]))
