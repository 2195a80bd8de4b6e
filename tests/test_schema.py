"""Problem schema (docs/conventions.md, docs/contract.md): every rule is enforced and the error names the field."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from planner.geometry.kinematics import phalanx_lengths
from planner.model.schema import Finger, Problem, format_validation_error, parse_problem


def base_problem(**finger_kw):
    f = {"name": "f", "rho": 2.0, "omega": 2 * math.pi / 3, "phalanges": 3, **finger_kw}
    return {"name": "p", "hand": {"fingers": [f]}, "object": {"shape": "circle", "center": [0, 0], "radius": 0.1}}


def error_of(data) -> str:
    with pytest.raises(ValidationError) as exc:
        Problem.model_validate(data)
    return format_validation_error(exc.value)


@pytest.mark.parametrize(
    "kw,field,rule",
    [
        ({"rho": 1.0}, "hand.fingers.0.rho", "greater than 1"),
        ({"rho": 0.5}, "hand.fingers.0.rho", "greater than 1"),
        ({"omega": 0.0}, "hand.fingers.0.omega", "greater than 0"),
        ({"omega": math.pi}, "hand.fingers.0.omega", "less than 3.14159"),
        ({"phalanges": 0}, "hand.fingers.0.phalanges", "greater than or equal to 1"),
        ({"phalanges": 41}, "hand.fingers.0.phalanges", "less than or equal to 40"),
        ({"rho": float("nan")}, "hand.fingers.0.rho", "finite"),
        ({"heading": float("inf")}, "hand.fingers.0.heading", "finite"),
        ({"scale": 0.0}, "hand.fingers.0.scale", "greater than or equal to 0.000001"),
        ({"curl": "left"}, "hand.fingers.0.curl", "'cw' or 'ccw'"),
        ({"lengths": [1.0, 2.0]}, "hand.fingers.0", "exactly phalanges = 3"),
        ({"lengths": [1.0, -2.0, 1.0]}, "hand.fingers.0.lengths", "phalanx 2 length must be >= 1e-09"),
        ({"lengths": "cubic"}, "hand.fingers.0.lengths", "geometric"),
        ({"base": [0.0, 0.0]}, "hand.fingers.0.base", ""),
        ({"colour": "red"}, "hand.fingers.0.colour", "Extra inputs are not permitted"),
    ],
)
def test_finger_rules_name_the_field(kw, field, rule):
    msg = error_of(base_problem(**kw))
    assert field in msg and rule in msg, msg


def test_duplicate_finger_names_are_rejected():
    data = base_problem()
    data["hand"]["fingers"].append(dict(data["hand"]["fingers"][0]))
    assert "unique" in error_of(data) and "hand.fingers" in error_of(data)


@pytest.mark.parametrize(
    "obj,field,rule",
    [
        ({"shape": "circle", "center": [0, 0], "radius": 0.0}, "object.radius", "greater than 0"),
        ({"shape": "circle", "center": [0, 0], "radius": -1}, "object.radius", "greater than 0"),
        ({"shape": "cylinder", "center": [0, 0], "radius": 1, "z_min": 2, "z_max": 1}, "object",
         "z_min must be <= z_max"),
        ({"shape": "sphere", "center": [0, 0], "radius": 1}, "object", "circle"),
        ({"shape": "circle", "center": [0, float("nan")], "radius": 1}, "object.center", "finite"),
    ],
)
def test_object_rules_name_the_field(obj, field, rule):
    data = base_problem()
    data["object"] = obj
    msg = error_of(data)
    assert field in msg and rule in msg, msg


@pytest.mark.parametrize(
    "opts,field",
    [
        ({"time_limit": 0}, "options.time_limit"),
        ({"time_limit": 1e9}, "options.time_limit"),
        ({"method": "magic"}, "options.method"),
        ({"objective": "fastest"}, "options.objective"),
        ({"max_solutions": 0}, "options.max_solutions"),
        ({"tolerance": 1.0}, "options.tolerance"),
        ({"solver": "gurobi"}, "options.solver"),
    ],
)
def test_option_rules_name_the_field(opts, field):
    data = base_problem()
    data["options"] = opts
    assert field in error_of(data)


def test_too_many_fingers_is_rejected():
    data = base_problem()
    data["hand"]["fingers"] = [dict(data["hand"]["fingers"][0], name=f"f{i}") for i in range(11)]
    assert "hand.fingers" in error_of(data)


def test_defaults_and_derived_values():
    p = Problem.model_validate(base_problem())
    f = p.hand.fingers[0]
    assert f.lengths == "geometric" and f.scale == 1.0 and f.curl == "cw" and f.sign == 1
    assert p.options.method == "auto" and p.options.tolerance == 1e-6
    assert p.interacting(f)


def test_length_laws():
    f = Finger(name="f", rho=2.0, omega=1.0, phalanges=5, scale=3.0)
    assert phalanx_lengths(f) == pytest.approx([3 / 2, 3 / 4, 3 / 8, 3 / 16, 3 / 32])
    fib = Finger(name="f", rho=2.0, omega=1.0, phalanges=6, lengths="fibonacci")
    assert phalanx_lengths(fib) == pytest.approx([1 / 2, 1 / 4, 2 / 8, 3 / 16, 5 / 32, 8 / 64])
    ex = Finger(name="f", rho=2.0, omega=1.0, phalanges=2, lengths=[0.3, 0.7])
    assert phalanx_lengths(ex) == pytest.approx([0.3, 0.7])


def test_problem_is_immutable():
    p = Problem.model_validate(base_problem())
    with pytest.raises(ValidationError):
        p.name = "other"


def test_bruteforce_method_is_refused_where_it_cannot_run():
    data = base_problem(phalanges=15)
    data["options"] = {"method": "bruteforce"}
    msg = error_of(data)
    assert "options.method" in msg and "K <= 14" in msg
    two = base_problem()
    two["hand"]["fingers"].append(dict(two["hand"]["fingers"][0], name="g"))
    two["options"] = {"method": "bruteforce"}
    assert "at most 1 interacting finger" in error_of(two)
    ok = base_problem(phalanges=14)
    ok["options"] = {"method": "bruteforce"}
    Problem.model_validate(ok)


def test_error_paths_are_the_json_keys_the_user_wrote():
    """Not pydantic's union tags: ``object.radius``, not ``object.circle.radius`` (issue 11)."""
    data = {"hand": {"fingers": [{"name": "f", "rho": 2.0, "omega": 2.0, "phalanges": 3, "lengths": [1, -1, 1]}]},
            "object": {"shape": "circle", "center": [0, 0], "radius": -1}}
    with pytest.raises(ValidationError) as err:
        parse_problem(data)
    text = format_validation_error(err.value)
    assert "object.radius:" in text and "object.circle" not in text
    assert "hand.fingers.0.lengths" in text and "list[" not in text and "literal[" not in text


# -- nothing unbounded reaches the math (issue 18, item 2) -----------------------------------------


@pytest.mark.parametrize("path, value, field", [
    (("hand", "fingers", 0, "lengths"), [1e308, 1e308], "hand.fingers.0.lengths.0"),
    (("hand", "fingers", 0, "lengths"), [1.0, 1e-12], "hand.fingers.0.lengths"),
    (("hand", "fingers", 0, "base"), [1e300, 0.0, 0.0], "hand.fingers.0.base.0"),
    (("object", "center"), [0.0, -1e200], "object.center.1"),
    (("object", "radius"), 1e300, "object.radius"),
    (("hand", "fingers", 0, "name"), "a\x07b", "hand.fingers.0.name"),
    (("name",), "line\nbreak", "name"),
])
def test_huge_numbers_and_control_characters_are_422s_naming_the_field(path, value, field):
    from planner.model.schema import format_validation_error, parse_problem

    data = {"hand": {"fingers": [{"name": "f", "rho": 2.0, "omega": 2.0943951023931957, "phalanges": 2}]},
            "object": {"shape": "circle", "center": [0.0, 0.0], "radius": 1.0}}
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ValidationError) as info:
        parse_problem(data)
    assert any(line.startswith(field + ":") for line in format_validation_error(info.value).splitlines())


def test_a_misspelt_key_is_matched_only_to_a_field_left_out():
    base = {"hand": {"fingers": [{"name": "f", "rho": 2.0, "omega": 2.0, "phalanges": 3, "phalanx": 3,
                                  "headng": 0.0, "colour": "red"}]},
            "object": {"shape": "circle", "center": [0, 0], "radius": 1}}
    with pytest.raises(ValidationError) as exc:
        parse_problem(base)
    lines = format_validation_error(exc.value).splitlines()
    assert "hand.fingers.0.phalanx: Extra inputs are not permitted" in lines  # phalanges is given: no guess
    assert "hand.fingers.0.headng: Extra inputs are not permitted (did you mean 'heading'?)" in lines
    assert "hand.fingers.0.colour: Extra inputs are not permitted" in lines  # nothing close


def test_a_misspelt_sweep_key_gets_a_suggestion():
    from planner.batch.sweep import parse_sweep

    with pytest.raises(ValidationError) as exc:
        parse_sweep({"problem": "primary_2pi3_rho2", "axis": [{"field": "object.radius", "values": [1]}]})
    assert "axis: Extra inputs are not permitted (did you mean 'axes'?)" in format_validation_error(exc.value)
