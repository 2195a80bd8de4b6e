"""OpenAPI examples for the operations' bodies: the bundled problems."""

from functools import cache
from typing import Any, cast

import problems


@cache
def examples() -> dict[str, dict[str, dict[str, Any]]]:
    names = problems.names()
    loaded = {name: problems.load(name) for name in names}

    def first_finger(name: str) -> dict[str, Any]:
        return cast(dict[str, Any], loaded[name]["hand"]["fingers"][0])

    plan = {n: {"summary": (d.get("description") or n)[:120], "value": d} for n, d in loaded.items()}
    verify = {
        n: {"summary": f"the expected grasp of {n}", "value": {"problem": d, "grasps": [d["expected"]["grasp"]]}}
        for n, d in loaded.items() if (d.get("expected") or {}).get("grasp")
    }
    grasped = next(iter(verify), names[0])
    grasp = loaded[grasped]["expected"]["grasp"]["fingers"][0]
    finger = first_finger(grasped)
    geometric = [n for n in names if first_finger(n).get("lengths", "geometric") == "geometric"]
    return {
        "plan": plan,
        "verify": verify,
        "render": {
            **{f"{n} (expected grasp)": {"summary": f"{n} with its expected grasp", "value": v["value"]}
               for n, v in verify.items()},
            **{f"{n} (no grasp)": {"summary": f"{n} alone: object, bases, fingers' reach",
                                   "value": {"problem": loaded[n], "grasps": []}} for n in names[:1]},
        },
        "kinematics": {grasped: {"summary": f"the expected grasp of {grasped}",
                                 "value": {"finger": finger, "u": grasp["u"], "v": grasp["v"]}}},
        "primary": {n: {"summary": f"first finger of {n}", "value": {"finger": first_finger(n)}} for n in names},
        "family": {n: {"summary": f"first finger of {n}, depth 2", "value": {"finger": first_finger(n), "depth": 2}}
                   for n in geometric[:3]},
        "reachable": {n: {"summary": f"first finger of {n}, K = 6",
                          "value": {"finger": first_finger(n), "depth": 6, "max_points": 256}}
                      for n in names[:3]},
    }
