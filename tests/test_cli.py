"""The grasp-planner console script: output, exit codes, messages naming the field."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

import problems
from planner.cli import STOPPED_BY_WORDS, main, near_miss_line, nearest_radius_line


def run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture
def primary_file(tmp_path):
    p = tmp_path / "primary.json"
    p.write_text(json.dumps(problems.load("primary_2pi3_rho2")))
    return p


def test_solve_prints_a_verified_result(capsys, primary_file):
    code, out, _ = run(capsys, "solve", str(primary_file), "--method", "milp")
    assert code == 0
    res = json.loads(out)
    assert res["status"] == "optimal" and res["method"] == "milp"
    assert res["grasps"][0]["certificate"]["valid"] is True


def test_solve_accepts_a_bundled_name_and_overrides(capsys):
    code, out, _ = run(capsys, "solve", "no_grasp_far_circle", "--method", "milp", "--time-limit", "5")
    assert code == 0 and json.loads(out)["status"] == "infeasible"


def test_verify_exit_codes(capsys, tmp_path, primary_file):
    good = {"fingers": [{"name": "index", "u": [1, 1, 1, 1], "v": [1, 1, 1, 0], "alpha": [1, 1, 1, 0]}]}
    name = problems.load("primary_2pi3_rho2")["hand"]["fingers"][0]["name"]
    good["fingers"][0]["name"] = name
    g = tmp_path / "g.json"
    g.write_text(json.dumps(good))
    code, out, _ = run(capsys, "verify", str(primary_file), str(g))
    assert code == 0 and json.loads(out)["valid"] is True
    good["fingers"][0]["alpha"] = [1, 0.5, 1, 0]
    g.write_text(json.dumps(good))
    code, out, _ = run(capsys, "verify", str(primary_file), str(g))
    assert code == 1 and "force_balance" in {v["kind"] for v in json.loads(out)["violations"]}


@pytest.mark.parametrize(
    "content,needle",
    [
        ("{not json", "not valid JSON"),
        (json.dumps({"hand": {"fingers": [{"name": "f", "rho": 0.5, "omega": 1, "phalanges": 3}]},
                     "object": {"shape": "circle", "center": [0, 0], "radius": 1}}), "hand.fingers.0.rho"),
        (json.dumps({"hand": {"fingers": []}, "object": {"shape": "circle", "center": [0, 0], "radius": 1}}),
         "hand.fingers"),
        (json.dumps([1, 2]), "JSON object"),
    ],
)
def test_bad_problem_exits_2_naming_the_field(capsys, tmp_path, content, needle):
    p = tmp_path / "bad.json"
    p.write_text(content)
    code, out, err = run(capsys, "solve", str(p))
    assert code == 2 and out == "" and needle in err


def test_bad_grasp_exits_2(capsys, tmp_path, primary_file):
    g = tmp_path / "g.json"
    g.write_text(json.dumps({"fingers": [{"name": "index", "u": [2, 1, 1, 1], "v": [0, 0, 0, 0], "alpha": [0] * 4}]}))
    code, _, err = run(capsys, "verify", str(primary_file), str(g))
    assert code == 2 and "fingers.0.u.0" in err


def test_missing_file_exits_2(capsys):
    code, _, err = run(capsys, "solve", "/no/such/file.json")
    assert code == 2 and "no such file" in err


def test_primary_reports_theorem_15(capsys, tmp_path):
    f = tmp_path / "finger.json"
    f.write_text(json.dumps({"name": "f", "rho": 2.0, "omega": 2 * math.pi / 3, "phalanges": 3}))
    code, out, _ = run(capsys, "primary", str(f))
    rep = json.loads(out)
    assert code == 0 and rep["exists"] is True and rep["threshold_rho"] == pytest.approx(3.0)
    assert rep["J"] == 2 and rep["min_phalanges"] == 3
    assert rep["circle"]["radius"] == pytest.approx(math.sqrt(3) / 24)
    assert rep["grasp"]["fingers"][0]["alpha"] == pytest.approx([1, 1, 1])
    f.write_text(json.dumps({"name": "f", "rho": 3.001, "omega": 2 * math.pi / 3, "phalanges": 3}))
    code, out, _ = run(capsys, "primary", str(f))
    assert code == 0 and json.loads(out)["exists"] is False


def test_problems_lists_bundled_files(capsys):
    code, out, _ = run(capsys, "problems")
    names = {row["name"] for row in json.loads(out)}
    assert code == 0 and "primary_2pi3_rho2" in names and len(names) >= 8


def test_console_script_stdout_is_pure_json():
    # the solver banner must not reach stdout (it would corrupt the JSON)
    proc = subprocess.run([sys.executable, "-m", "planner.cli", "solve", "primary_2pi3_rho2", "--method", "milp"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["status"] == "optimal"


def test_the_stderr_summary_says_things_once(capsys):
    code, _out, err = run(capsys, "solve", "primary_2pi3_rho2")
    assert code == 0 and "1 grasp(s)" in err and "grasp(s): 1 grasp(s)" not in err


def _actions(parser, where="grasp-planner"):
    import argparse

    for action in parser._actions:
        yield where, action
        if isinstance(action, argparse._SubParsersAction):
            for pseudo in action._choices_actions:
                yield f"{where} {pseudo.dest}", pseudo
            for name, sub in action.choices.items():
                yield from _actions(sub, f"{where} {name}")


def test_every_verb_and_option_has_help():
    from planner.cli import build_parser

    missing = [f"{where}: {'/'.join(a.option_strings) or a.dest}" for where, a in _actions(build_parser())
               if not a.help or a.help == "==SUPPRESS=="]
    assert missing == []


def test_a_missing_table_is_named_as_missing(capsys):
    code, _, err = run(capsys, "render", "nosuch.parquet")
    assert code == 2 and "no such file 'nosuch.parquet'" in err and "not a sweep" not in err


def test_primary_refuses_a_problem_of_several_fingers_without_a_name(capsys):
    code, out, err = run(capsys, "primary", "card_outline_pinch")
    assert code == 2 and out == "" and "card_outline_pinch" in err and "thumb, index" in err and "--finger" in err
    code, out, _ = run(capsys, "primary", "card_outline_pinch", "--finger", "index")
    assert code == 0 and json.loads(out)["finger"] == "index"
    code, _, err = run(capsys, "primary", "card_outline_pinch", "--finger", "pinky")
    assert code == 2 and "'pinky'" in err
    code, out, _ = run(capsys, "primary", "primary_2pi3_rho2")  # one finger: that one
    assert code == 0 and json.loads(out)["exists"] is True


def test_a_misspelt_field_gets_a_suggestion(capsys, tmp_path):
    data = problems.load("card_outline_pinch")
    finger = data["hand"]["fingers"][0]
    finger["phalanx"] = finger.pop("phalanges")
    p = tmp_path / "p.json"
    p.write_text(json.dumps(data))
    code, _, err = run(capsys, "solve", str(p))
    assert code == 2 and "hand.fingers.0.phalanx: Extra inputs are not permitted (did you mean 'phalanges'?)" in err


@pytest.mark.parametrize("why", sorted(STOPPED_BY_WORDS))
def test_an_unproven_near_miss_says_why_in_words(why):
    """Every reason a free-pose search gives for stopping short of a proof reads as words, found
    or not (an ellipse's near miss never searches its angle: ``angle``)."""
    none = {"object": None, "proven": False, "stopped_by": why}
    assert near_miss_line(none) == f"none found: {STOPPED_BY_WORDS[why]} (not a proof)"
    assert nearest_radius_line({**none, "radius": None}).endswith(f"{STOPPED_BY_WORDS[why]} (not a proof)")
    found = {"object": {"center": [0.1, 0.2]}, "pose_distance": 0.01, "proven": False, "stopped_by": why}
    assert near_miss_line(found).endswith(f"(not proven nearest: {STOPPED_BY_WORDS[why]})")


def test_every_reason_has_its_words():
    from typing import get_args

    from planner.model.status import StoppedBy

    assert set(STOPPED_BY_WORDS) == set(get_args(StoppedBy))
