"""``python -m bench.batch``: sweep throughput and catalog counts and times (issue 10).

    python -m bench.batch                       # everything (about 10-15 minutes on 2 cores)
    python -m bench.batch --points 2000 --catalog-max-k 8   # a quick look

Sweep: one-finger K = 12 problems (the primary circle of rho = 2, omega = 2pi/3 at K = 12, its
centre's x and its radius varied over a grid), planned by ``plan()`` in a loop in-process (a
subset: the per-point baseline), then as a batch job (planner.batch.runner) with 1 and 2 local
workers, and through a 2-worker cluster started here with the ``dask`` CLIs. Catalog: rho = 2
with omega = 2pi/3 and pi/2, and the Fibonacci finger, K = 3 up to a limit, 2 local workers.
"""

from __future__ import annotations

import argparse
import math
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from planner.batch.catalog import run_catalog
from planner.batch.runner import read_rows
from planner.batch.sweep import SweepSpec, run_point, run_sweep
from planner.instances import PRIMARY_C, PRIMARY_R, circle_problem, finger_dict
from planner.model.schema import Finger


def sweep_spec(points: int) -> dict:
    side = max(1, int(round(math.sqrt(points))))
    base = circle_problem("K12-primary", [finger_dict(12)], PRIMARY_C, PRIMARY_R)
    return {"problem": base, "options": {"time_limit": 10},
            "axes": [{"field": "object.radius", "linspace": [0.9 * PRIMARY_R, 1.1 * PRIMARY_R, side]},
                     {"field": "object.center.0", "linspace": [PRIMARY_C.real - 0.02, PRIMARY_C.real + 0.02, side]}]}


def _cluster(n: int):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    bin_dir = Path(sys.executable).parent
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    procs = [subprocess.Popen([str(bin_dir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    procs += [subprocess.Popen([str(bin_dir / "dask"), "worker", address, "--nthreads", "1", "--no-dashboard",
                                "--host", "127.0.0.1"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
              for _ in range(n)]
    from distributed import Client

    with Client(address, timeout="30s") as c:
        c.wait_for_workers(n, timeout=60)
    return address, procs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.batch", description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=10_000, help="sweep grid points")
    ap.add_argument("--loop-points", type=int, default=None, help="points of the in-process loop (default all)")
    ap.add_argument("--catalog-max-k", type=int, default=10, help="largest K of the omega = 2pi/3 catalog")
    ap.add_argument("--catalog-budget", type=float, default=600.0, help="seconds for each finger's catalog series")
    args = ap.parse_args(argv)
    print(f"# grasp-planner batch benchmark, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores")
    print()
    spec = SweepSpec.model_validate(sweep_spec(args.points))
    base = spec.base()
    n_loop = min(args.loop_points or spec.size, spec.size)
    run_point(spec, 0, base)  # warm up imports
    t0 = time.perf_counter()
    for i in range(n_loop):
        run_point(spec, i * spec.size // n_loop, base)
    per_point = (time.perf_counter() - t0) / n_loop
    print("| sweep run | points | wall s | points/s | vs plan() loop |")
    print("|---|---|---|---|---|")
    print(f"| plan() loop in-process ({n_loop} points) | {spec.size} (extrapolated) | {per_point * spec.size:.1f} | "
          f"{1 / per_point:.0f} | 1.00 |", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        results = {}
        for label, kw in (("batch, 1 local worker", {"workers": 1}), ("batch, 2 local workers", {"workers": 2})):
            out = os.path.join(tmp, f"{kw['workers']}.parquet")
            t0 = time.perf_counter()
            run_sweep(spec, out, progress=False, **kw)
            dt = time.perf_counter() - t0
            results[label] = dt
            print(f"| {label} | {spec.size} | {dt:.1f} | {spec.size / dt:.0f} | "
                  f"{per_point * spec.size / dt:.2f} |", flush=True)
        address, procs = _cluster(2)
        try:
            out = os.path.join(tmp, "cluster.parquet")
            t0 = time.perf_counter()
            run_sweep(spec, out, progress=False, scheduler=address)
            dt = time.perf_counter() - t0
            print(f"| batch, 2-worker Dask cluster (dask scheduler + dask worker) | {spec.size} | {dt:.1f} | "
                  f"{spec.size / dt:.0f} | {per_point * spec.size / dt:.2f} |", flush=True)
        finally:
            for p in procs:
                p.kill()
                p.wait()
        one, two = results["batch, 1 local worker"], results["batch, 2 local workers"]
        print()
        print(f"2 workers vs 1: {one / two:.2f}x; batch overhead per point with 1 worker: "
              f"{(one / spec.size - per_point) / per_point:+.0%} of plan() (includes the cluster's start)")
        print()
        print("| finger | K | circles | families | wall s (2 local workers) |")
        print("|---|---|---|---|---|")
        fingers = [("rho 2, omega 2pi/3", {"name": "f", "rho": 2.0, "omega": 2 * math.pi / 3, "phalanges": 3},
                    args.catalog_max_k),
                   ("rho 2, omega pi/2", {"name": "f", "rho": 2.0, "omega": math.pi / 2, "phalanges": 3},
                    args.catalog_max_k - 1),
                   ("fibonacci, rho 2, omega 2pi/3", {"name": "f", "rho": 2.0, "omega": 2 * math.pi / 3,
                                                      "phalanges": 3, "lengths": "fibonacci", "scale": 2.0},
                    args.catalog_max_k - 2)]
        for label, fd, kmax in fingers:
            spent = 0.0
            for k in range(3, kmax + 1):
                if spent > args.catalog_budget:
                    print(f"| {label} | {k} | | | not run (the series passed {args.catalog_budget:.0f} s) |")
                    break
                out = os.path.join(tmp, f"cat-{k}.parquet")
                t0 = time.perf_counter()
                run_catalog(Finger.model_validate(fd), k, out, workers=2, progress=False)
                dt = time.perf_counter() - t0
                spent += dt
                rows = read_rows(out)
                nc = sum(r["kind"] == "circle" for r in rows)
                print(f"| {label} | {k} | {nc} | {len(rows) - nc} | {dt:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
