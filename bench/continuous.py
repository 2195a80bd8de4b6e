"""``python -m bench.continuous``: the method ``continuous`` against issue 21's targets.

    python -m bench.continuous              # the whole run (about 6 minutes on 2 cores)
    python -m bench.continuous --quick      # K = 4 and 8 only, fewer between-circles

Tables:

* **family**: the bench's one-finger family (``planner.instances.single_finger``, K = 4..12,
  the instances the schema takes) with every finger continuous, per K and objective: instances,
  grasps found, median and worst wall time (``plan()``, end to end);
* **gain**: ``max_quality`` on the instances whose binary twin has a grasp: the share where
  the continuous grasp's epsilon_l1 is strictly above (by more than 1e-6) the binary grasp it
  started from, and the median gain;
* **binary cannot**: circles the binary finger provably cannot grasp (the exhaustive
  enumeration says ``infeasible``): the family's, and circles between the catalog's (the
  midpoint of the centres and the mean radius of two catalog circles of the finger that are
  near each other); the share the continuous finger grasps (``feasible``);
* **convex**: ``max_quality`` on the convex-object families (``shape_single_finger(6)`` and
  ``shape_multi_finger``: polygons and ellipses, some with friction and a load) with every
  finger continuous: grasps, strict gains over the binary start, median and worst time.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np

from planner.instances import (
    circle_problem,
    finger_dict,
    shape_multi_finger,
    shape_single_finger,
    single_finger,
)
from planner.model.controls import with_controls
from planner.model.schema import Problem
from planner.solve.catalog import catalog
from planner.solve.plan import plan

OBJECTIVES = ("feasible", "max_quality", "min_phalanges")
GAIN_EPS = 1e-6


def continuous(data: dict) -> dict:
    return with_controls(data, "continuous")


def family(ks: list[int]) -> list[dict]:
    out = []
    for k in ks:
        for d in single_finger(k):
            try:
                Problem.model_validate(d)
            except ValueError:
                continue  # a degenerate incircle far away: the schema refuses its coordinates
            out.append(d)
    return out


def between_circles(k: int, count: int, seed: int = 0) -> list[dict]:
    """Circles between the catalog's: two catalog circles of the finger with near centres and
    radii, the circle at the midpoint of their centres with their mean radius."""
    fd = finger_dict(k)
    rows = [r for r in catalog(fd, k) if r["kind"] == "circle"]
    c = np.array([complex(r["center_x"], r["center_y"]) for r in rows])
    rad = np.array([r["radius"] for r in rows])
    rng = np.random.default_rng(seed)
    out = []
    for i in rng.permutation(len(rows)):
        far = np.abs(c - c[i]) + np.abs(rad - rad[i])
        far[i] = np.inf
        j = int(np.argmin(far))
        mid, r = (c[i] + c[j]) / 2, (rad[i] + rad[j]) / 2
        out.append(circle_problem(f"K{k}-between{len(out)}", [fd], complex(mid), float(r)))
        if len(out) >= count:
            break
    return out


def run(data: dict, objective: str, time_limit: float):
    t0 = time.monotonic()
    res = plan(data, objective=objective, time_limit=time_limit)
    return res, time.monotonic() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--time-limit", type=float, default=10.0)
    args = ap.parse_args(argv)
    ks = [4, 8] if args.quick else [4, 6, 8, 10, 12]
    print(f"# bench.continuous on {platform.machine()}, python {platform.python_version()}, "
          f"time limit {args.time_limit} s")
    print()
    print("| K | objective | instances | grasps | median s | worst s |")
    print("|---|---|---|---|---|---|")
    gains: list[float] = []
    all_times = {o: [] for o in OBJECTIVES}
    cannot = {"family": [0, 0], "between": [0, 0]}
    for k in ks:
        insts = family([k])
        binary = {d["name"]: plan(d, method="enumeration", time_limit=args.time_limit) for d in insts}
        for objective in OBJECTIVES:
            times, found = [], 0
            for d in insts:
                res, dt = run(continuous(d), objective, args.time_limit)
                times.append(dt)
                found += bool(res.grasps)
                if objective == "max_quality" and res.grasps and binary[d["name"]].grasps:
                    start = res.grasps[0].to_dict()["start"]
                    if start["epsilon_l1_gain"] is not None:
                        gains.append(start["epsilon_l1_gain"])
                if objective == "feasible" and binary[d["name"]].status == "infeasible":
                    cannot["family"][0] += 1
                    cannot["family"][1] += bool(res.grasps)
            all_times[objective] += times
            print(f"| {k} | {objective} | {len(insts)} | {found} | {statistics.median(times):.2f} | "
                  f"{max(times):.2f} |", flush=True)
    print()
    print("| objective | instances | median s | worst s |")
    print("|---|---|---|---|")
    for objective, times in all_times.items():
        print(f"| {objective} (K = {ks[0]}..{ks[-1]}) | {len(times)} | {statistics.median(times):.2f} | "
              f"{max(times):.2f} |")
    print()
    strict = sum(g > GAIN_EPS for g in gains)
    print(f"max_quality gain over the binary start: strict on {strict} of {len(gains)} "
          f"({100 * strict / max(1, len(gains)):.0f} %), median gain {statistics.median(gains) if gains else 0:.4f}, "
          f"median over the strict gains {statistics.median([g for g in gains if g > GAIN_EPS] or [0]):.4f}")
    print()
    per_k = 6 if args.quick else 12
    for k in ([6] if args.quick else [6, 8]):
        for d in between_circles(k, per_k):
            if plan(d, method="enumeration", time_limit=args.time_limit).status != "infeasible":
                continue  # the binary finger grasps it (or no proof): not a circle it cannot grasp
            res, _dt = run(continuous(d), "feasible", args.time_limit)
            cannot["between"][0] += 1
            cannot["between"][1] += bool(res.grasps)
    print("| circles the binary finger provably cannot grasp | circles | the continuous finger grasps |")
    print("|---|---|---|")
    for label, (n, got) in cannot.items():
        what = "the family's" if label == "family" else "between two catalog circles (K = 6, 8)"
        print(f"| {what} | {n} | {got} ({100 * got / max(1, n):.0f} %) |")
    print()
    convex = shape_single_finger(6, count=4 if args.quick else 8) + shape_multi_finger(count=4 if args.quick else 8)
    times, found, strict_gains = [], 0, []
    for d in convex:
        res, dt = run(continuous(d), "max_quality", args.time_limit)
        times.append(dt)
        if res.grasps:
            found += 1
            gain = res.grasps[0].to_dict()["start"]["epsilon_l1_gain"] or 0.0
            if gain > GAIN_EPS:
                strict_gains.append(gain)
    print("| convex objects, max_quality | instances | grasps | strict gains | median strict gain | median s "
          "| worst s |")
    print("|---|---|---|---|---|---|---|")
    print(f"| polygons and ellipses | {len(convex)} | {found} | {len(strict_gains)} | "
          f"{statistics.median(strict_gains) if strict_gains else 0:.4f} | {statistics.median(times):.2f} | "
          f"{max(times):.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
