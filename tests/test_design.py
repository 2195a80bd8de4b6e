"""Hand design (docs/contract.md, hand design; issue 20): a design's coverage equals planning each
target alone, free placement equals the catalog, the Pareto flags equal a brute-force dominance
check, Optuna searches reproduce for a seed whatever the workers, bad design files are refused
before anything runs, and a real Dask cluster runs a design."""

from __future__ import annotations

import copy
import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import problems
from api.testing import DaskCluster
from planner.batch.design import (
    check,
    design_problem,
    evaluations_path,
    pareto_flags,
    parse_design,
)
from planner.batch.design_job import run_design
from planner.batch.runner import read_rows
from planner.check.verify import verify
from planner.cli import main
from planner.draw.render_batch import table_svg
from planner.model.schema import Finger
from planner.model.status import Status
from planner.solve.catalog import catalog
from planner.solve.plan import plan

PRIMARY = problems.load("primary_2pi3_rho2")
C0, R0 = PRIMARY["object"]["center"], PRIMARY["object"]["radius"]
OMEGA = 2 * math.pi / 3


def _soft_design(**extra):
    """Two rhos x two Ks of the primary problem's finger, soft contacts (tolerance 1e-3), five
    circles near and far from the primary circle."""
    base = copy.deepcopy(PRIMARY)
    base["options"] = {"tolerance": 1e-3, "time_limit": 20}
    targets = [{"shape": "circle", "center": [C0[0] + dx, C0[1]], "radius": R0 * s}
               for dx, s in ((0.0, 1.0), (0.0005, 1.0), (0.0, 1.004), (0.05, 1.0), (0.0, 3.0))]
    return {"problem": base, "targets": targets,
            "axes": [{"field": "hand.fingers.0.rho", "values": [2.0, 2.3]},
                     {"field": "hand.fingers.0.phalanges", "values": [3, 4]}], **extra}


def _free_design():
    finger = {"name": "f", "rho": 2.0, "omega": OMEGA, "phalanges": 5}
    return {"problem": {"hand": {"fingers": [finger]}, "object": {"shape": "circle", "center": [0, 1], "radius": 0.1},
                        "options": {"time_limit": 20}},
            "axes": [{"field": "hand.fingers.0.rho", "values": [1.5, 2.0]},
                     {"field": "hand.fingers.0.phalanges", "values": [4, 5]}],
            "targets": {"object": {"shape": "circle", "radius": 0.1, "place": "free", "radius_tolerance": 0.004},
                        "axes": [{"field": "radius", "linspace": [0.05, 0.3, 11]}]}}


@pytest.fixture(scope="module")
def soft(tmp_path_factory):
    out = tmp_path_factory.mktemp("design") / "soft.parquet"
    summary = run_design(_soft_design(), str(out), workers=2)
    return summary, read_rows(out), read_rows(evaluations_path(out))


def test_coverage_equals_planning_each_target_alone(soft):
    summary, designs, evaluations = soft
    spec = parse_design(_soft_design())
    assert summary.rows == 4 and len(evaluations) == 4 * 5
    base = spec.base()
    for ev in evaluations:
        values = [2.0, 2.3][ev["design"] // 2], [3, 4][ev["design"] % 2]
        assert (ev["hand.fingers.0.rho"], ev["hand.fingers.0.phalanges"]) == values
        data = design_problem(base, list(spec.axes), list(values))
        data["object"] = spec.target_list()[ev["target"]]
        alone = plan(data)
        assert ev["status"] == str(alone.status)
        assert ev["covered"] == alone.status.has_answer
        assert ev["decided"] == (alone.status != Status.TIMEOUT)
        if ev["covered"]:  # the row's grasp is the planner's, and the verifier accepts it
            assert verify(data, ev["grasp"]).valid
    covered = {(ev["design"], ev["target"]) for ev in evaluations if ev["covered"]}
    assert (0, 0) in covered and (0, 4) not in covered  # the primary circle, and one 3x too big
    for row in designs:
        mine = [ev for ev in evaluations if ev["design"] == row["design"]]
        assert row["coverage"] == sum(ev["covered"] for ev in mine) / 5
        assert row["proven"] == sum(ev["decided"] for ev in mine) / 5
        assert row["actuators"] == 2 * row["hand.fingers.0.phalanges"] and row["fingers"] == 1
        eps = [ev["epsilon_l1"] for ev in mine if ev["covered"]]
        assert row["epsilon_min"] == (min(eps) if eps else None)
        assert row["self_intersecting"] == 0.0  # Theorem 13: rho >= 2 at omega = 2 pi / 3
    assert [r["pareto"] for r in designs] == pareto_flags(designs)


def test_a_min_epsilon_above_every_grasp_is_a_proof_of_no_cover(tmp_path):
    out = tmp_path / "eps.parquet"
    run_design(_soft_design(min_epsilon=10.0), str(out), workers=1)
    evaluations = read_rows(evaluations_path(out))
    spec = parse_design(_soft_design())
    for ev in evaluations:
        assert not ev["covered"]
        # max_quality planned: the proven best (optimal) is below 10, or nothing exists
        assert ev["decided"] == (ev["status"] in ("optimal", "infeasible"))
    assert all(r["coverage"] == 0 and r["epsilon_min"] is None for r in read_rows(out))
    assert spec.min_epsilon == 0


def test_free_placement_is_the_catalog(tmp_path):
    out = tmp_path / "free.jsonl"
    run_design(_free_design(), str(out), workers=2)
    designs, evaluations = read_rows(out), read_rows(evaluations_path(out))
    spec = parse_design(_free_design())
    base = spec.base()
    for d, values in enumerate([(1.5, 4), (1.5, 5), (2.0, 4), (2.0, 5)]):
        finger = Finger.model_validate(design_problem(base, list(spec.axes), list(values))["hand"]["fingers"][0])
        rows = catalog(finger, finger.phalanges)
        for ev in (e for e in evaluations if e["design"] == d):
            r = ev["object"]["radius"]
            near = [c for c in rows if abs(c["radius"] - r) <= 0.004]
            assert ev["covered"] == bool(near) and ev["decided"]
            if ev["covered"]:
                assert abs(ev["radius"] - r) <= 0.004
                problem = {**design_problem(base, list(spec.axes), list(values)),
                           "object": {"shape": "circle", "center": [ev["center_x"], ev["center_y"]],
                                      "radius": ev["radius"]}}
                assert verify(problem, ev["grasp"]).valid
            else:
                assert ev["status"] == "infeasible" and ev["method"] == "catalog"
    assert sum(r["coverage"] > 0 for r in designs) >= 2


def _dominates(a, b):
    def obj(r):
        e = r["epsilon_min"]
        return (r["coverage"], -r["actuators"], -math.inf if e is None else round(e, 9))
    oa, ob = obj(a), obj(b)
    return all(x >= y for x, y in zip(oa, ob, strict=True)) and oa != ob


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([0.0, 0.25, 0.5, 1.0]), st.sampled_from([6, 8, 10]),
                          st.one_of(st.none(), st.sampled_from([0.0, 0.1, 0.3, 0.3 + 1e-12])), st.booleans()),
                min_size=1, max_size=30))
def test_pareto_flags_equal_brute_force_dominance(cells):
    rows = [{"design": i, "coverage": c, "actuators": a, "epsilon_min": e, "error": "x" if bad else None}
            for i, (c, a, e, bad) in enumerate(cells)]
    good = [r for r in rows if r["error"] is None]
    expect = [r["error"] is None and not any(_dominates(o, r) for o in good) for r in rows]
    assert pareto_flags(rows) == expect


def test_an_optuna_search_reproduces_for_a_seed(tmp_path):
    spec = _free_design()
    spec["axes"] = [{"field": "hand.fingers.0.rho", "range": [1.4, 2.4]},
                    {"field": "hand.fingers.0.omega", "range": [1.0, 2.4]},
                    {"field": "hand.fingers.0.phalanges", "range": [4, 5]}]
    spec["targets"]["axes"][0]["linspace"] = [0.05, 0.3, 4]
    spec["search"] = {"method": "optuna", "trials": 10, "seed": 7, "batch": 4}
    a, b, c = tmp_path / "a.parquet", tmp_path / "b.parquet", tmp_path / "c.parquet"
    run_design(spec, str(a), workers=1)
    run_design(spec, str(b), workers=2)
    run_design({**spec, "search": {**spec["search"], "seed": 8}}, str(c), workers=1)  # another seed: another search
    ra, rb, rc = read_rows(a), read_rows(b), read_rows(c)
    assert len(ra) == 10 and ra == rb and ra != rc
    assert all(isinstance(r["hand.fingers.0.phalanges"], int) and 1.4 <= r["hand.fingers.0.rho"] <= 2.4 for r in ra)
    assert [r["pareto"] for r in ra] == pareto_flags(ra)
    strip = [{k: v for k, v in r.items() if k != "wall_time"} for r in read_rows(evaluations_path(a))]
    assert strip == [{k: v for k, v in r.items() if k != "wall_time"} for r in read_rows(evaluations_path(b))]


@pytest.mark.parametrize(("change", "message"), [
    (lambda s: s["axes"].append({"field": "hand.fingers.0.nosuch.x", "values": [1]}), "axes.2.field"),
    (lambda s: s["axes"].__setitem__(0, {"field": "hand.fingers.0.rho", "range": [1.5, 2.0]}), "needs a search"),
    (lambda s: s["problem"]["options"].update(friction=0.5), "options.friction: free placement"),
    (lambda s: s["targets"]["object"].pop("radius_tolerance"), "radius_tolerance"),
    (lambda s: s["problem"]["hand"]["fingers"].append({**s["problem"]["hand"]["fingers"][0], "name": "g"}),
     "one-finger hand"),
])
def test_a_bad_design_file_is_refused_before_anything_runs(tmp_path, capsys, change, message):
    spec = _free_design()
    change(spec)
    path = tmp_path / "d.json"
    path.write_text(json.dumps(spec))
    assert main(["design", str(path), "-o", str(tmp_path / "out.parquet")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out.parquet").exists()


@pytest.mark.parametrize(("change", "message"), [
    (lambda s: s["axes"].__setitem__(0, {"field": "hand.fingers.0.rhoo", "values": [2.0]}),
     "axes.0.field: hand.fingers.0.rhoo at the grid's first point: Extra inputs are not permitted (did you mean "
     "'rho'?)"),
    (lambda s: s["targets"]["axes"][0].__setitem__("field", "radiuss"),
     "targets.axes.0.field: radiuss: Extra inputs are not permitted (did you mean 'radius'?)"),
    (lambda s: s.__setitem__("targets", [{"shape": "circle", "center": [0, 1], "radius": 0.1},
                                         {"shape": "circle", "center": [0, 1], "radiuss": 0.07}]),
     "targets.1.radius: Field required"),  # a field missing is refused; a radius < 0 is an error row
    (lambda s: s.__setitem__("targets", []), "design: targets: 0 targets; a design takes 1 to 10000"),
])
def test_a_bad_target_or_axis_is_named_where_the_user_wrote_it(tmp_path, capsys, change, message):
    spec = _free_design()
    change(spec)
    path = tmp_path / "d.json"
    path.write_text(json.dumps(spec))
    assert main(["design", str(path), "-o", str(tmp_path / "out.parquet")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_an_invalid_first_or_last_design_or_target_is_an_error_row(tmp_path):
    """A design that is not a hand (rho 0.5, the grid's first) and a target that is not an object
    (radius < 0, the last) are error rows, as inside the grid: the design runs (docs/contract.md, sweeps)."""
    spec = _soft_design()
    spec["axes"] = [{"field": "hand.fingers.0.rho", "values": [0.5, 2.0]}, {"field": "hand.fingers.0.phalanges",
                                                                           "values": [3]}]
    spec["targets"] = [spec["targets"][0], {**spec["targets"][0], "radius": -0.07}]
    assert len(check(parse_design(spec))) == 1  # of the four ends only (rho 2, target 0) is a problem: no refusal
    out = tmp_path / "d.parquet"
    run_design(spec, str(out), workers=1)
    designs, evaluations = read_rows(out), read_rows(evaluations_path(out))
    assert [d["error"] is not None for d in designs] == [True, False]
    assert "hand.fingers.0.rho" in designs[0]["error"] and designs[1]["coverage"] == 0.5
    assert [(e["design"], e["target"], e["error"] is not None, e["covered"]) for e in evaluations] == [
        (0, 0, True, False), (0, 1, True, False), (1, 0, False, True), (1, 1, True, False)]
    assert "object.radius" in evaluations[3]["error"]


def test_a_problem_or_a_wrong_name_given_as_a_design_says_so(tmp_path, capsys):
    assert main(["design", "primary_2pi3_rho2", "-o", str(tmp_path / "x.parquet")]) == 2
    assert "is a bundled problem, not a design" in capsys.readouterr().err
    assert main(["design", "one_finger_radiis", "-o", str(tmp_path / "x.parquet")]) == 2
    assert "one_finger_radii" in capsys.readouterr().err  # the bundled designs, listed
    path = tmp_path / "p.json"
    path.write_text(json.dumps(problems.load("primary_2pi3_rho2")))
    assert main(["design", str(path), "-o", str(tmp_path / "x.parquet")]) == 2
    assert "this is a problem file, not a design file" in capsys.readouterr().err


def test_the_picture_of_a_csv_designs_table_is_the_parquet_ones(soft, tmp_path):
    from planner.batch.runner import _write_rows

    _summary, designs, _ev = soft
    _write_rows(tmp_path / "d.csv", designs, "csv")
    svg = table_svg(read_rows(tmp_path / "d.csv"), "soft")  # every cell text: 'False' is not on the front
    assert svg.count('data-pareto="true"') == sum(bool(d["pareto"]) for d in designs)
    assert svg == table_svg(designs, "soft")


def test_the_regime_note_when_every_fixed_pose_is_uncovered(tmp_path):
    spec = _soft_design()
    spec["problem"]["options"]["tolerance"] = 1e-6
    spec["targets"] = spec["targets"][1:4]  # near the primary circle, never on it
    summary = run_design(spec, str(tmp_path / "hard.parquet"), workers=1)
    assert any("isolated points" in line and "place" in line for line in summary.lines())
    assert all(r["coverage"] == 0 for r in read_rows(tmp_path / "hard.parquet"))


def test_the_design_picture_draws_the_front(soft):
    _summary, designs, _ev = soft
    svg = table_svg(designs, "soft ring")
    front = [r for r in designs if r["pareto"]]
    assert svg.count('class="design-point"') == 4 and svg.count('data-pareto="true"') == len(front)
    assert 'class="pareto-front"' in svg and "actuators" in svg and "coverage" in svg and "epsilon_min" in svg
    assert svg.count('class="pareto-label"') == len(front)


def test_a_real_dask_cluster_runs_a_design(tmp_path):
    cluster = DaskCluster(2)
    try:
        path = tmp_path / "d.json"
        path.write_text(json.dumps(_free_design()))
        assert main(["design", str(path), "-o", str(tmp_path / "remote.parquet"), "--scheduler", cluster.address]) == 0
        assert main(["design", str(path), "-o", str(tmp_path / "local.parquet"), "--workers", "1"]) == 0
    finally:
        cluster.close()
    assert read_rows(tmp_path / "remote.parquet") == read_rows(tmp_path / "local.parquet")
    check(parse_design(_free_design()))


def test_a_search_that_repeats_a_design_reuses_its_evaluations(tmp_path):
    spec = _free_design()
    spec["axes"] = [{"field": "hand.fingers.0.rho", "values": [1.5, 2.0]},
                    {"field": "hand.fingers.0.phalanges", "range": [4, 5]}]  # 4 designs only
    spec["targets"]["axes"][0]["linspace"] = [0.05, 0.3, 3]
    spec["search"] = {"method": "optuna", "trials": 12, "seed": 1, "batch": 4}
    out = tmp_path / "s.parquet"
    summary = run_design(spec, str(out), workers=1)
    designs, evaluations = read_rows(out), read_rows(evaluations_path(out))
    assert len(designs) == 12 and len(evaluations) == 12 * 3
    key = {r["design"]: (r["hand.fingers.0.rho"], r["hand.fingers.0.phalanges"]) for r in designs}
    assert len(set(key.values())) <= 4  # so some trials repeat
    by_values: dict = {}
    for ev in evaluations:
        strip = {k: v for k, v in ev.items() if k != "design"}
        by_values.setdefault((key[ev["design"]], ev["target"]), []).append(strip)
    assert all(all(r == rows[0] for r in rows) for rows in by_values.values())
    # each distinct design's free targets were one task: repeats ran none (3 rounds of tasks)
    assert summary.tasks_run < 12 + len(set(key.values()))


def test_what_the_review_found_is_refused_or_a_row(tmp_path, capsys):
    # a middle free target without its tolerance: an error row, the run goes on
    spec = _free_design()
    spec["targets"] = [{"shape": "circle", "radius": 0.1, "place": "free", "radius_tolerance": 0.004},
                       {"shape": "circle", "radius": 0.2, "place": "free"},
                       {"shape": "circle", "radius": 0.15, "place": "free", "radius_tolerance": 0.004}]
    out = tmp_path / "mid.parquet"
    run_design(spec, str(out), workers=1)
    evaluations = read_rows(evaluations_path(out))
    assert all(("radius_tolerance" in (e["error"] or "")) == (e["target"] == 1) for e in evaluations)
    # a free design whose finger's catalog is beyond the limit, anywhere in the grid
    spec = _free_design()
    spec["axes"][1]["values"] = [4, 30, 5]
    with pytest.raises(ValueError, match="design 1 has a finger of K = 30; free placement computes its catalog"):
        check(parse_design(spec))
    with pytest.raises(ValueError, match="K <= 4"):
        check(parse_design(_free_design()), max_catalog_k=4)
    # min_epsilon > 0 plans max_quality: a method that cannot is refused before anything runs
    spec = _soft_design(min_epsilon=0.1)
    spec["problem"]["options"]["method"] = "milp"
    with pytest.raises(ValueError, match="options"):
        check(parse_design(spec))
    # options that are not an object
    spec = _soft_design()
    spec["problem"]["options"] = "fast"
    path = tmp_path / "o.json"
    path.write_text(json.dumps(spec))
    assert main(["design", str(path), "-o", str(tmp_path / "o.parquet")]) == 2
    assert "problem.options: an object of options" in capsys.readouterr().err


def test_a_finger_set_axis_is_labelled_by_its_fingers_names():
    from planner.draw.render_batch import _hashable, design_label

    sets = problems.load_design("gripper_ellipses_polygons")["axes"][0]["values"]  # top+bottom, 3 spacings
    long = {"hand.fingers": [_hashable(v) for v in sets]}
    labels = [design_label({"hand.fingers": v}, ["hand.fingers"], long) for v in sets]
    assert labels == ["fingers=top+bottom (1 of 3)", "fingers=top+bottom (2 of 3)", "fingers=top+bottom (3 of 3)"]
    one = [[{**sets[0][0], "name": "thumb"}], sets[1]]  # the names tell them apart: no place needed
    long = {"hand.fingers": [_hashable(v) for v in one]}
    assert [design_label({"hand.fingers": v}, ["hand.fingers"], long) for v in one] == [
        "fingers=thumb", "fingers=top+bottom"]
