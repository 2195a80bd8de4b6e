"""``python -m bench.design``: hand design runs against issue 20's targets, on 2 local workers.

    python -m bench.design              # the three runs (about 5 minutes on 2 cores)
    python -m bench.design --quick      # a tenth of each

* grid: one- and two-finger hands (the second finger opposite the first, facing it), 20 rho x
  K = 4..8, 200 designs x 50 circle targets at fixed poses around the one-finger primary circle, soft
  contacts (tolerance 1e-2): 10,000 exact plans.
* free: 10 one-finger hands (5 rho x 2 omega) at K = 7, 100 target radii placed freely (each
  finger's catalog computed once, shared by its 100 targets).
* optuna: the grid's space searched instead (rho a continuous range, K an integer range 4..8), 200
  trials x 50 targets, NSGA-II, seed 0.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time

from planner.batch.design import evaluations_path
from planner.batch.design_job import run_design
from planner.batch.runner import read_rows
from planner.instances import PRIMARY_C, PRIMARY_R

W = 2 * math.pi / 3


def _hands() -> list[list[dict]]:
    one = {"name": "a", "rho": 2.0, "omega": W, "phalanges": 6}
    # the second finger: the first turned by pi about the primary circle's centre (it faces it)
    c = PRIMARY_C
    two = {"name": "b", "rho": 2.0, "omega": W, "phalanges": 6, "base": [2 * c.real, 2 * c.imag, 0.0],
           "heading": math.pi}
    return [[one], [one, two]]


def _targets(n: int) -> list[dict]:
    side = max(1, round(math.sqrt(n)))
    out = []
    for i in range(n):
        a, b = divmod(i, side)
        out.append({"shape": "circle", "radius": PRIMARY_R * (0.9 + 0.2 * a / max(1, side)),
                    "center": [PRIMARY_C.real + 0.02 * (b / max(1, side - 1) - 0.5), PRIMARY_C.imag]})
    return out


def grid_spec(rhos: int, ks: int, targets: int) -> dict:
    return {"problem": {"hand": {"fingers": _hands()[0]}, "object": _targets(1)[0],
                        "options": {"tolerance": 1e-2, "time_limit": 10}},
            "axes": [{"field": "hand.fingers", "values": _hands()},
                     {"field": "hand.fingers.*.rho", "linspace": [1.8, 2.4, rhos]},
                     {"field": "hand.fingers.*.phalanges", "values": list(range(4, 4 + ks))}],
            "targets": _targets(targets)}


def free_spec(radii: int) -> dict:
    finger = {"name": "f", "rho": 2.0, "omega": W, "phalanges": 7}
    return {"problem": {"hand": {"fingers": [finger]}, "object": {"shape": "circle", "center": [0, 1], "radius": 0.1},
                        "options": {"time_limit": 10}},
            "axes": [{"field": "hand.fingers.0.rho", "linspace": [1.6, 2.4, 5]},
                     {"field": "hand.fingers.0.omega", "values": [W, math.pi / 2]}],
            "targets": {"object": {"shape": "circle", "radius": 0.1, "place": "free", "radius_tolerance": 1e-3},
                        "axes": [{"field": "radius", "linspace": [0.01, 0.5, radii]}]}}


def optuna_spec(trials: int, targets: int) -> dict:
    spec = grid_spec(1, 1, targets)
    spec["axes"] = [{"field": "hand.fingers", "values": _hands()},
                    {"field": "hand.fingers.*.rho", "range": [1.8, 2.4]},
                    {"field": "hand.fingers.*.phalanges", "range": [4, 8]}]
    spec["search"] = {"method": "optuna", "trials": trials, "seed": 0, "batch": 8}
    return spec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.design", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a tenth of each run")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    q = args.quick
    runs = [("grid: 1-2 fingers, 20 rho x K 4-8, fixed poses, tol 1e-2", grid_spec(2 if q else 20, 5, 50),
             "<= 120 s"),
            ("free: 10 fingers (rho x omega), K = 7, free radii", free_spec(10 if q else 100), "<= 120 s"),
            ("optuna: NSGA-II over the grid's space", optuna_spec(20 if q else 200, 50), "<= 180 s")]
    print(f"# grasp-planner design benchmark, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, "
          f"{args.workers} local workers")
    print()
    print("| run | designs | targets | evaluations | wall s | covered | undecided | on the front | target |")
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for label, spec, target in runs:
            out = os.path.join(tmp, "d.parquet")
            t0 = time.perf_counter()
            run_design(spec, out, workers=args.workers, progress=False)
            dt = time.perf_counter() - t0
            designs, evs = read_rows(out), read_rows(evaluations_path(out))
            print(f"| {label} | {len(designs)} | {len(evs) // max(1, len(designs))} | {len(evs)} | {dt:.1f} | "
                  f"{sum(e['covered'] for e in evs)} | {sum(not e['decided'] for e in evs)} | "
                  f"{sum(d['pareto'] for d in designs)} | {target} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
