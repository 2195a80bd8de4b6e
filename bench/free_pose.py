"""``python -m bench.free_pose``: the free pose (docs/contract.md, free pose) on seeded instances.

    python -m bench.free_pose              # every row (a few minutes on 2 cores)
    python -m bench.free_pose --count 3    # fewer instances per row
    python -m bench.free_pose --rows one,hull   # without the hands' rows
    python -m bench.free_pose --rows radius     # the free radius's row only
    python -m bench.free_pose --rows angle,near # the free angle's and the near miss's rows

Each instance is a graspable pose (one finger: a circle row of the catalog of the finger's first
phalanges, which its longer self grasps with the later ones retracted; hands: the grasp an exact
method finds at the generated pose), the given pose moved off it by 0.3 R in a random direction,
the region's half-width R, time limit 30 s, planned in a fresh process (nothing cached from the
run). Random fingers have rho in [1.3, 3] and omega in [pi/4, 3 pi/4]. The table prints, per
row, the instances, the share proven (optimal or infeasible), the statuses, the median and the
worst wall time of ``plan()`` in that process. The free radius's row: one finger, the given
radius off the catalog row's by up to 4 %, the range +-5 %, load-free and frictionless. The free
angle's rows: each bundled polygon, prism or ellipse moved off its pose by 0.3 R and turned by
up to 0.5 rad, the centre +-R, any angle. The near miss's row: the primary circle moved by 1e-3
(its time includes the near miss).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import random
import statistics
import subprocess
import sys
import time
from collections import Counter

import problems
from planner.instances import regular_polygon, soft_cylinder_hand, soft_ring_hand
from planner.model.schema import parse_problem
from planner.solve.catalog import catalog
from planner.solve.plan import plan

DRIVER = """
import json, sys, time
from planner import plan
data = json.load(sys.stdin)
t = time.perf_counter()
r = plan(data)
dt = time.perf_counter() - t
print(json.dumps({"status": str(r.status), "time": dt, "method": r.method, "stats": r.stats,
                  "distance": r.grasps[0].candidate.pose_distance if r.grasps else None,
                  "near_miss": r.near_miss}))
"""


def run_fresh(problem: dict) -> dict:
    out = subprocess.run([sys.executable, "-c", DRIVER], input=json.dumps(problem), capture_output=True, text=True,
                         timeout=600, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _moved(center: complex, r: float, rng: random.Random) -> complex:
    a = rng.uniform(0, 2 * math.pi)
    return center + 0.3 * r * complex(math.cos(a), math.sin(a))


def one_finger(k: int, rng: random.Random, friction: float, fixed: bool, free_radius: bool = False) -> dict | None:
    """``free_radius``: the given radius off the row's by up to 4 %, the range +-5 % of it."""
    finger = ({"name": "f", "rho": 2.0, "omega": 2 * math.pi / 3, "phalanges": k} if fixed else
              {"name": "f", "rho": rng.uniform(1.3, 3.0), "omega": rng.uniform(math.pi / 4, 3 * math.pi / 4),
               "phalanges": k})
    head = min(k, 7)
    rows = [r for r in catalog({**finger, "phalanges": head}, head) if r["kind"] == "circle"]
    if not rows:
        return None
    row = rng.choice(rows)
    r = row["radius"]
    c = _moved(complex(row["center_x"], row["center_y"]), r, rng)
    free: dict = {"center": r}
    if free_radius:
        r *= 1 + rng.uniform(-0.04, 0.04)
        free["radius"] = 0.05 * r
    return {"name": f"one-K{k}", "hand": {"fingers": [finger]},
            "object": {"shape": "circle", "center": [c.real, c.imag], "radius": r, "free": free},
            "options": {"time_limit": 30, "friction": friction}}


#: the hands' objects: a circle (a cylinder on several planes) or a regular polygon (a prism)
SIDES = {"circle": 0, "square": 4, "hexagon": 6, "triangle": 3}


def hand(n: int, k: int, seed: int, rng: random.Random, objective: str, shape: str) -> dict | None:
    """A soft hand of ``n`` fingers (on up to three planes) around ``shape`` (its size the
    circle's radius), graspable at its generated pose by an exact method; then moved off by
    0.3 R and freed by R (the angle stays: the free angle is not planned yet)."""
    base = (soft_cylinder_hand(k, seed=seed, n_fingers=n, planes=min(n, 3)) if n > 2
            else soft_ring_hand(n, k, seed=seed))
    base["options"] = {**base["options"], "friction": 0.5, "time_limit": 30, "near_miss": False}
    r = base["object"]["radius"]
    if SIDES[shape]:
        verts = regular_polygon(SIDES[shape], r * 1.05, 0j, rng.uniform(0, math.pi))
        base["object"] = ({"shape": "prism", "vertices": verts, "z_min": 0.0, "z_max": 0.6} if n > 2
                          else {"shape": "polygon", "vertices": verts})
    fixed = plan(base)
    if not fixed.grasps:
        return None
    key = "center" if not SIDES[shape] else "offset"
    c = _moved(complex(*base["object"].get(key, [0.0, 0.0])), r, rng)
    base["object"] = {**base["object"], key: [c.real, c.imag], "free": {"center": r}}
    base["options"]["objective"] = objective
    return base


def hull_row(rng: random.Random) -> tuple[str, list[dict], float]:
    """K = 10 (rho 2, omega 2 pi / 3), a radius from its catalog, the region the bounding box of
    the catalog's centres (the reachable hull's), against the catalog's own time."""
    finger = {"name": "f", "rho": 2.0, "omega": 2 * math.pi / 3, "phalanges": 10}
    t = time.perf_counter()
    rows = catalog(finger, 10)
    catalog_time = time.perf_counter() - t
    xs = [r["center_x"] for r in rows]
    ys = [r["center_y"] for r in rows]
    c = complex((min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2)
    half = [(max(xs) - min(xs)) / 2 + 0.5, (max(ys) - min(ys)) / 2 + 0.5]
    circles = [r for r in rows if r["kind"] == "circle"]
    out = []
    for _ in range(3):
        row = rng.choice(circles)
        out.append({"name": "hull-K10", "hand": {"fingers": [finger]},
                    "object": {"shape": "circle", "center": [c.real, c.imag], "radius": row["radius"],
                               "free": {"center": half}},
                    "options": {"time_limit": 30}})
    return "one finger K=10, catalog radius, region = hull's box", out, catalog_time


def table(label: str, results: list[dict]) -> str:
    if not results:
        return f"| {label} | 0 | - | - | - | - |"
    times = [r["time"] for r in results]
    st = Counter(r["status"] for r in results)
    proven = sum(st[s] for s in ("optimal", "infeasible")) / len(results)
    return (f"| {label} | {len(results)} | {proven:.0%} | {dict(st)} | {statistics.median(times):.3f} | "
            f"{max(times):.3f} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.free_pose")
    ap.add_argument("--count", type=int, default=10, help="instances per row (default 10)")
    ap.add_argument("--rows", default="one,hull,hands,radius,angle,near",
                    help="which rows: one, hull, hands, radius, angle, near (comma-separated)")
    args = ap.parse_args(argv)
    rows = set(args.rows.split(","))
    rng = random.Random(2026)
    print(f"# free pose, {platform.machine()} {platform.python_version()}, one fresh process per instance\n")
    print("| what | instances | proven | statuses | median s | worst s |")
    print("|---|---|---|---|---|---|")
    for fixed in (True, False) if "one" in rows else ():
        probs = []
        while len(probs) < args.count:
            p = one_finger(rng.randint(4, 12), rng, 0.7, fixed)
            if p is not None:
                probs.append(p)
        what = "rho 2, omega 2pi/3" if fixed else "random rho, omega"
        print(table(f"one finger K=4-12 ({what}), circle, friction 0.7, nearest", [run_fresh(p) for p in probs]),
              flush=True)
    if "hull" in rows:
        label, probs, catalog_time = hull_row(rng)
        res = [run_fresh(p) for p in probs]
        print(table(label, res) + f" catalog of the finger in this run: {catalog_time:.2f} s (one process)",
              flush=True)
    for objective in ("nearest", "max_quality") if "hands" in rows else ():
        probs = []
        seed = 0
        while len(probs) < args.count and seed < 10 * args.count:
            p = hand(rng.randint(2, 5), rng.randint(6, 10), seed, rng, objective, rng.choice(list(SIDES)))
            seed += 1
            if p is not None:
                probs.append(p)
        print(table(f"2-5 fingers K=6-10 (cylinder, square, hexagon, triangle; angle fixed), friction 0.5, "
                    f"{objective}", [run_fresh(p) for p in probs]), flush=True)
    if "radius" in rows:
        probs = []
        while len(probs) < args.count:
            p = one_finger(rng.randint(4, 10), rng, 0.0, False, free_radius=True)
            if p is not None:
                probs.append(p)
        print(table("one finger K=4-10 (random rho, omega), radius +-5 % (a free radius), load-free frictionless, "
                    "nearest", [run_fresh(p) for p in probs]), flush=True)
    if "angle" in rows:
        for name in ANGLE_PROBLEMS:
            print(table(f"{name}: moved 0.3 R and turned up to 0.5 rad, centre +-R, any angle, nearest",
                        [run_fresh(angle_instance(name, rng)) for _ in range(args.count)]), flush=True)
    if "near" in rows:
        res = [run_fresh(near_miss_instance()) for _ in range(args.count)]
        found = [r["near_miss"] for r in res]
        dist = sorted({round(m["pose_distance"], 9) for m in found if m and m["object"]})
        print(table(f"near miss: primary circle moved by 1e-3 (found at {dist}, proven "
                    f"{sum(bool(m and m['proven']) for m in found)}/{len(found)}; time includes the near miss)", res),
              flush=True)
    return 0


#: the bundled polygons and prisms of the free-angle row
ANGLE_PROBLEMS = ("square_flush", "triangle_flush", "hexagon_five_fingers", "prism_three_planes", "card_outline_pinch",
                  "ellipse_two_fingers")


def angle_instance(name: str, rng: random.Random) -> dict:
    """A bundled polygon, prism or ellipse problem (graspable at its pose) moved off it by 0.3 R
    in a random direction and turned by up to 0.5 rad, freed over the box of half-width R and
    every angle."""
    data = problems.load(name)
    obj = data["object"]
    size = parse_problem(data).object.size
    dx = _moved(0j, size, rng)
    key = "center" if obj["shape"] in ("ellipse", "elliptic_cylinder") else "offset"
    obj[key] = [obj.get(key, [0.0, 0.0])[0] + dx.real, obj.get(key, [0.0, 0.0])[1] + dx.imag]
    obj["angle"] = obj.get("angle", 0.0) + rng.uniform(-0.5, 0.5)
    obj["free"] = {"center": size, "angle": math.pi}
    data["options"] = {**data.get("options", {}), "time_limit": 30.0, "near_miss": False}
    return data


def near_miss_instance() -> dict:
    """The bundled primary circle moved by 1e-3: infeasible, its near miss the primary circle."""
    data = problems.load("primary_2pi3_rho2")
    c = data["object"]["center"]
    data["object"]["center"] = [c[0] + 1e-3, c[1]]
    return data


if __name__ == "__main__":
    raise SystemExit(main())
