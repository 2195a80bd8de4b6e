"""``python -m bench``: time every method on a fixed seeded instance set and print tables.

Rows: method x size, with the number of instances, status counts, median and worst wall time
(build + solve + verify, in-process, through the backend directly; ``auto`` through ``plan()``,
end to end), and a check that every method that finished agrees with the others on grasp / no
grasp. Then the time-limit table: every method given a short limit on instances it cannot finish
in it, and how long after the limit it returned. The methods are the registry's
(planner.solve.backends.registry), one row per solver.

    python -m bench                       # everything (about half an hour on 2 cores)
    python -m bench --quick               # small sizes only, a minute or two
    python -m bench --sizes 12 ring5-K12 --methods master-highs enumeration
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import time
from collections import Counter, defaultdict

from planner.check.verify import verify
from planner.instances import (
    five_finger_cylinder,
    friction_set,
    prism_hand,
    regular_polygon,
    shape_ring_hand,
    shape_single_finger,
    single_finger,
    soft_cylinder_hand,
    soft_ring_hand,
    two_fingers,
)
from planner.model.methods import METHODS as REGISTRY
from planner.model.methods import method_info
from planner.model.schema import Problem
from planner.solve.backends.base import SolveOptions
from planner.solve.plan import make_backend, plan

#: label -> (method, solver): "auto" and every registered method, one label per solver
METHODS = {"auto": ("auto", None)}
for _m in REGISTRY:
    for _s in _m.solvers or (None,):
        METHODS[f"{_m.name}-{_s}" if _s else _m.name] = (_m.name, _s)
#: sizes past which a method is not run (its cost explodes); say so in the table
MAX_K = {"bruteforce": 12, "minlp": 8, "milp-scip": 20}
#: soft-contact hands on which the direct MILP is run (it times out on the larger ones)
MILP_HANDS = {"ring3-K12", "ring5-K12", "cyl5x3-K12"}
HANDS = ["ring3-K12", "ring3-K16", "ring5-K12", "ring5-K16", "ring7-K12", "ring7-K16", "ring10-K12", "ring10-K16",
         "cyl5x3-K12"]
#: many-finger hands at large K (issue 19): auto and the master only (the others time out there)
SCALE = ["ring10-K20", "ring10-K24", "ring10-K32", "ring7-K24", "cyl8x4-K16"]
#: friction and load instances (docs/conventions.md, friction; planner.instances.friction_set)
FRICTION = ["fric-K12", "fric-two-K8", "fric-cyl-K6"]
#: convex objects (docs/contract.md, convex objects; planner.instances: shape_single_finger,
#: shape_ring_hand, prism_hand)
SHAPES = ["polygon-K12", "ellipse-K12", "ring5-hexagon-K12", "ring7-hexagon-K12", "ring5-ellipse-K12",
          "ring7-ellipse-K12", "prism5x3-K12"]
SIZES = ["3", "4", "6", "8", "10", "12", "16", "20", "32", "two-K8", "cyl-K6", *HANDS, *SCALE, *FRICTION, *SHAPES]
#: seeded hands per soft-contact size
HANDS_PER_SIZE = 6


def instances(size: str, per_kind: int) -> list[dict]:
    if size in ("polygon-K12", "ellipse-K12"):
        shape = size.split("-")[0]
        pool = shape_single_finger(12, count=24, seed=0) + shape_single_finger(12, count=24, seed=1)
        return [d for d in pool if d["object"]["shape"] == shape][:12]
    if size.startswith("ring") and size.count("-") == 2:
        n, shape, k = size[4:].split("-")
        return [shape_ring_hand(int(n), int(k[1:]), shape, seed) for seed in range(HANDS_PER_SIZE)]
    if size.startswith("prism5x3-K"):
        return [prism_hand(int(size[10:]), seed) for seed in range(HANDS_PER_SIZE)]
    if size in FRICTION:
        return friction_set(size, per_kind)
    if size.startswith("two-K"):
        return two_fingers(int(size[5:]), count=6 * per_kind)
    if size.startswith("cyl-K"):
        return five_finger_cylinder(int(size[5:]))
    if size.startswith("ring"):
        n, k = size[4:].split("-K")
        return [soft_ring_hand(int(n), int(k), seed) for seed in range(HANDS_PER_SIZE)]
    if size.startswith("cyl") and "x" in size:  # cyl<fingers>x<planes>-K<K>
        n, rest = size[3:].split("x")
        planes, k = rest.split("-K")
        return [soft_cylinder_hand(int(k), seed, n_fingers=int(n), planes=int(planes))
                for seed in range(HANDS_PER_SIZE)]
    return single_finger(int(size), per_kind=per_kind)


def size_k(size: str) -> int:
    return int(size.split("K")[-1]) if "K" in size else int(size)


def runs(method: str, size: str) -> bool:
    """Whether a method is run on a size: it must accept the hands (registry flags) and not be
    one whose cost explodes there."""
    kind, _solver = METHODS[method]
    if size_k(size) > MAX_K.get(method, 99):
        return False
    if kind == "auto":
        return True
    if size in FRICTION and method_info(kind).supports("feasible", True, True) is not None:
        return False  # it plans the papers' frictionless model only
    if size in SHAPES and method_info(kind).plans("polygon") is not None:
        return False  # it plans circular sections only
    many = not (size.isdigit() or size.startswith("fric-K") or size in ("polygon-K12", "ellipse-K12"))
    if many and method_info(kind).max_fingers == 1:
        return False
    if many and kind == "minlp":
        return False  # bonmin on several fingers: minutes per instance, and no proof
    if size in HANDS and kind == "milp" and size not in MILP_HANDS:
        return False
    if size in SCALE and kind not in ("auto", "master"):
        return False
    return True


def time_limit_rows(limit: float) -> list[tuple[str, int, float, float]]:
    """Every method with a short limit on instances it cannot finish in it: (method, instances,
    median overrun, worst overrun), overrun = return time - limit (in-process)."""
    hard_single = [d for d in single_finger(32, per_kind=2) if "tangent" in d["name"] or "random" in d["name"]][:3]
    hard_hands = [soft_ring_hand(10, 16, 1), soft_ring_hand(10, 16, 4), soft_ring_hand(7, 16, 0)]
    rows = []
    for method, (kind, _solver) in METHODS.items():
        insts = []
        for d in hard_single + hard_hands:
            p = Problem.model_validate(d)
            inter = [f for f in p.hand.fingers if p.interacting(f)]
            if kind != "auto" and method_info(kind).accepts(len(inter), max(f.phalanges for f in inter)):
                continue
            insts.append(d)
        if kind == "bruteforce":
            insts = [d for d in single_finger(14, per_kind=1) if "random" in d["name"]][:2]
        over = []
        for d in insts:
            _status, dt, _stats = run_one(method, d, limit)
            over.append(dt - limit)
        if over:
            rows.append((method, len(over), statistics.median(over), max(over)))
    return rows


def run_one(method: str, data: dict, time_limit: float) -> tuple[str, float, dict]:
    kind, solver = METHODS[method]
    problem = Problem.model_validate(data)
    t0 = time.perf_counter()
    if kind == "auto":  # the facade, fallback included
        res = plan(problem, time_limit=time_limit)
        return res.status, time.perf_counter() - t0, {"method": res.method}
    backend = make_backend(kind, solver)
    try:
        out = backend.solve(problem, SolveOptions(time_limit_s=time_limit, subplan=plan))
        for cand in out.candidates:
            if not verify(problem, cand.spec(problem)).valid:
                return "INVALID", time.perf_counter() - t0, out.stats
        status = out.status
        stats = out.stats
    except Exception as exc:  # noqa: BLE001 - a failing method is a row, not a crash
        status, stats = f"error:{type(exc).__name__}", {"error": str(exc)}
    return status, time.perf_counter() - t0, stats


def quality_rows(repeats: int = 5) -> list[tuple[str, int, int, float, float | None, float, float]]:
    """The quality measures (planner.check.quality) of the first grasp of a few problems, timed:
    (instance, contacts, dimension, epsilon_l1, epsilon_linf, median ms, worst ms)."""
    import problems
    from planner.check.contact import contact_candidates
    from planner.check.quality import quality

    picks = [problems.load(n) for n in ("primary_2pi3_rho2", "pinch_friction", "circle_push_sideways",
                                        "cylinder_five_fingers", "cylinder_weight_friction")]
    picks += friction_set("fric-two-K8")[:2] + friction_set("fric-K12")[:2]
    rows = []
    for data in picks:
        data = {k: v for k, v in data.items() if k != "expected"}
        problem = Problem.model_validate(data)
        res = plan(problem)
        if not res.grasps:
            continue
        cfg = {n: (u, v) for n, (u, v, _a) in res.grasps[0].candidate.fingers.items()}
        contacts = contact_candidates(problem, cfg)
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            q = quality(problem, contacts)
            times.append(time.perf_counter() - t0)
        rows.append((data["name"], len(contacts), q["dimension"], q["epsilon_l1"], q["epsilon_linf"],
                     1000 * statistics.median(times), 1000 * max(times)))
    return rows


def primary_end_to_end(repeats: int = 30) -> tuple[float, float]:
    """The papers' primary circle (K = 3) through plan() with method auto: build, solve, verify."""
    from planner.instances import PRIMARY_C, PRIMARY_R, circle_problem, finger_dict

    data = circle_problem("primary-K3", [finger_dict(3)], PRIMARY_C, PRIMARY_R)
    plan(data)  # warm up imports
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = plan(data)
        times.append(time.perf_counter() - t0)
        assert res.status == "optimal" and res.grasps[0].report.valid
    return statistics.median(times), max(times)


def verify_polygon_64(repeats: int = 200) -> tuple[float, float]:
    """The verifier on a 64-vertex polygon: every rule of docs/conventions.md (quality apart)."""
    from planner.model.schema import parse_grasp

    data = {"hand": {"fingers": [{"name": "f", "rho": 2.0, "omega": 2 * math.pi / 3, "phalanges": 12,
                                  "base": [1.2, -1.5, 0.0], "heading": 1.6}]},
            "object": {"shape": "polygon", "vertices": regular_polygon(64, 1.0)}}
    problem = Problem.model_validate(data)
    grasp = parse_grasp({"fingers": [{"name": "f", "u": [1] * 12, "v": [0, 1] * 6, "alpha": [0.0] * 12}]})
    verify(problem, grasp)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        verify(problem, grasp)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), max(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="*", default=None, help=f"subset of {SIZES}")
    ap.add_argument("--methods", nargs="*", default=list(METHODS), choices=list(METHODS))
    ap.add_argument("--time-limit", type=float, default=30.0, help="seconds per instance and method")
    ap.add_argument("--per-kind", type=int, default=2, help="instances of each kind per size")
    ap.add_argument("--quick", action="store_true", help="sizes 3..8 and the two-finger case only")
    ap.add_argument("--limit-probe", type=float, default=1.0, help="the short limit of the time-limit table")
    ap.add_argument("--no-time-limit-rows", action="store_true", help="skip the time-limit table")
    ap.add_argument("--no-quality-rows", action="store_true", help="skip the quality timing table")
    args = ap.parse_args(argv)
    sizes = args.sizes or (["3", "4", "6", "8", "two-K4"] if args.quick else SIZES)

    print(f"# grasp-planner benchmark, {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"{platform.python_implementation()} {platform.python_version()}, time limit {args.time_limit:g} s")
    print()
    print("| method | size | instances | optimal | feasible | infeasible | timeout | other | median s | worst s "
          "| note |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    disagreements = []
    # warm up: imports and first-call costs (cvxpy, highspy, clarabel) are not the methods' time
    for method in args.methods:
        run_one(method, two_fingers(4, count=6)[2] if METHODS[method][0] != "bruteforce" else single_finger(3)[0], 5.0)
    for size in sizes:
        insts = instances(size, args.per_kind)
        verdicts: dict[str, dict[str, str]] = defaultdict(dict)
        for method in args.methods:
            if not runs(method, size):
                print(f"| {method} | {size} | - | | | | | | | | not run (too slow or not applicable) |")
                continue
            counts: Counter[str] = Counter()
            times = []
            notes = []
            visited = []
            for data in insts:
                status, dt, stats = run_one(method, data, args.time_limit)
                counts[status if status in ("optimal", "feasible", "infeasible", "timeout") else "other"] += 1
                if status not in ("optimal", "feasible", "infeasible", "timeout"):
                    notes.append(f"{data['name']}: {status}")
                times.append(dt)
                verdicts[data["name"]][method] = status
                if "visited_fraction" in stats:
                    visited.append(stats["visited_fraction"])
            note = "; ".join(notes[:2])
            if visited:
                note = (note + "; " if note else "") + f"max patterns visited {max(visited):.2%} of 4^K"
            print(f"| {method} | {size} | {len(insts)} | {counts['optimal']} | {counts['feasible']} | "
                  f"{counts['infeasible']} | {counts['timeout']} | {counts['other']} | "
                  f"{statistics.median(times):.3f} | {max(times):.3f} | {note} |", flush=True)
        for name, by_method in verdicts.items():
            decided = {m: s for m, s in by_method.items() if s in ("optimal", "feasible", "infeasible")}
            grasp = {m: s != "infeasible" for m, s in decided.items()
                     if METHODS[m][0] == "auto" or method_info(METHODS[m][0]).proves_infeasibility
                     or s != "infeasible"}
            if len(set(grasp.values())) > 1:
                disagreements.append((name, decided))
    print()
    med, worst = primary_end_to_end()
    print(f"primary circle K = 3 end to end through plan(), method auto (build, solve, verify): "
          f"median {med * 1000:.1f} ms, worst {worst * 1000:.1f} ms")
    print(f"disagreements between methods on grasp / no grasp: {len(disagreements)}")
    med, worst = verify_polygon_64()
    print(f"verify one grasp on a 64-vertex polygon (one finger, K = 12, every phalanx extended): "
          f"median {med * 1000:.2f} ms, worst {worst * 1000:.2f} ms")
    if not args.no_quality_rows:
        print()
        print("quality of the first grasp (planner.check.quality), per grasp, in-process:")
        print()
        print("| instance | contacts | dimension | epsilon_l1 | epsilon_linf | median ms | worst ms |")
        print("|---|---|---|---|---|---|---|")
        for name, nc, dim, e1, einf, med_ms, worst_ms in quality_rows():
            linf = "null (too large)" if einf is None else f"{einf:.4g}"
            print(f"| {name} | {nc} | {dim} | {e1:.4g} | {linf} | {med_ms:.2f} | {worst_ms:.2f} |", flush=True)
    if not args.no_time_limit_rows:
        print()
        print(f"time limit {args.limit_probe:g} s on hard instances (K = 32 single fingers, 7- and 10-finger "
              "K = 16 soft hands; bruteforce: K = 14), return time minus the limit, in-process:")
        print()
        print("| method | instances | median overrun s | worst overrun s |")
        print("|---|---|---|---|")
        for method, n, med, worst in time_limit_rows(args.limit_probe):
            if method in args.methods:
                print(f"| {method} | {n} | {med:.3f} | {worst:.3f} |", flush=True)
    for name, d in disagreements:
        print(f"  {name}: {d}")
    return 1 if disagreements else 0


if __name__ == "__main__":
    raise SystemExit(main())
