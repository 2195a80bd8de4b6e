"""``python -m bench``: time every method on a fixed seeded instance set and print a table.

Rows: method x size, with the number of instances, status counts, median and worst wall time
(build + solve + verify, in-process, through the backend directly), and a check that every
method that finished agrees with the others on grasp / no grasp.

    python -m bench                       # everything (tens of minutes on 2 cores)
    python -m bench --quick               # small sizes only, a minute or two
    python -m bench --sizes 12 20 --methods milp-highs enumeration
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections import Counter, defaultdict

from planner.backends.base import SolveOptions
from planner.plan import make_backend, plan
from planner.schema import Problem
from planner.verify import verify

from .instances import five_finger_cylinder, single_finger, two_fingers

METHODS = {
    "auto": ("auto", None),
    "milp-highs": ("milp", "highs"),
    "milp-scip": ("milp", "scip"),
    "enumeration": ("enumeration", None),
    "bruteforce": ("bruteforce", None),
    "bonmin": ("minlp", None),
}
#: sizes past which a method is not run (its cost explodes); say so in the table
MAX_K = {"bruteforce": 12, "bonmin": 8, "milp-scip": 20}
SIZES = ["3", "4", "6", "8", "10", "12", "16", "20", "32", "two-K8", "cyl-K6"]


def instances(size: str, per_kind: int) -> list[dict]:
    if size.startswith("two-K"):
        return two_fingers(int(size[5:]), count=6 * per_kind)
    if size.startswith("cyl-K"):
        return five_finger_cylinder(int(size[5:]))
    return single_finger(int(size), per_kind=per_kind)


def size_k(size: str) -> int:
    return int(size.split("K")[-1]) if "K" in size else int(size)


def run_one(method: str, data: dict, time_limit: float) -> tuple[str, float, dict]:
    kind, solver = METHODS[method]
    problem = Problem.model_validate(data)
    t0 = time.perf_counter()
    if kind == "auto":  # the facade, fallback included
        res = plan(problem, time_limit=time_limit)
        return res.status, time.perf_counter() - t0, {"method": res.method}
    backend = make_backend(kind, solver)
    try:
        out = backend.solve(problem, SolveOptions(time_limit_s=time_limit))
        for cand in out.candidates:
            if not verify(problem, cand.spec(problem)).valid:
                return "INVALID", time.perf_counter() - t0, out.stats
        status = out.status
        stats = out.stats
    except Exception as exc:  # noqa: BLE001 - a failing method is a row, not a crash
        status, stats = f"error:{type(exc).__name__}", {"error": str(exc)}
    return status, time.perf_counter() - t0, stats


def primary_end_to_end(repeats: int = 30) -> tuple[float, float]:
    """The papers' primary circle (K = 3) through plan(): build, solve, verify."""
    from .instances import PRIMARY_C, PRIMARY_R, circle_problem, finger_dict

    data = circle_problem("primary-K3", [finger_dict(3)], PRIMARY_C, PRIMARY_R)
    plan(data, method="milp")  # warm up imports
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = plan(data, method="milp")
        times.append(time.perf_counter() - t0)
        assert res.status == "optimal" and res.grasps[0].report.valid
    return statistics.median(times), max(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="*", default=None, help=f"subset of {SIZES}")
    ap.add_argument("--methods", nargs="*", default=list(METHODS), choices=list(METHODS))
    ap.add_argument("--time-limit", type=float, default=30.0, help="seconds per instance and method")
    ap.add_argument("--per-kind", type=int, default=2, help="instances of each kind per size")
    ap.add_argument("--quick", action="store_true", help="sizes 3..8 and the two-finger case only")
    args = ap.parse_args(argv)
    sizes = args.sizes or (["3", "4", "6", "8", "two-K4"] if args.quick else SIZES)

    print(f"# grasp-planner benchmark, {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"{platform.python_implementation()} {platform.python_version()}, time limit {args.time_limit:g} s")
    print()
    print("| method | size | instances | optimal | feasible | infeasible | timeout | other | median s | worst s "
          "| note |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    disagreements = []
    for size in sizes:
        insts = instances(size, args.per_kind)
        verdicts: dict[str, dict[str, str]] = defaultdict(dict)
        for method in args.methods:
            k = size_k(size)
            if k > MAX_K.get(method, 99) or (method in ("bruteforce", "bonmin") and not size.isdigit()):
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
            grasp = {m: s != "infeasible" for m, s in decided.items() if METHODS[m][0] != "minlp" or s != "infeasible"}
            if len(set(grasp.values())) > 1:
                disagreements.append((name, decided))
    print()
    med, worst = primary_end_to_end()
    print(f"primary circle K = 3 end to end through plan() (build, solve, verify): median {med * 1000:.1f} ms, "
          f"worst {worst * 1000:.1f} ms")
    print(f"disagreements between methods on grasp / no grasp: {len(disagreements)}")
    for name, d in disagreements:
        print(f"  {name}: {d}")
    return 1 if disagreements else 0


if __name__ == "__main__":
    raise SystemExit(main())
