"""``python -m bench.job_budgets``: the catalog's cost against its estimate (issue 30, item 7).

    python -m bench.job_budgets                 # K = 4..11 (about 2 minutes of CPU)
    python -m bench.job_budgets --max-k 9       # a quick look

Per K (rho 2, omega 2pi/3 unless --omega): the canonical configurations and tasks
(:func:`planner.batch.catalog.cost`), the estimated and the measured CPU seconds of every task
run one after the other in this process (``time.process_time``: other processes on the machine
do not count), and the largest task's resident memory, measured in a fresh process (its peak RSS
less that of the process before it, warm), against the estimate the job budget checks
(``GRASP_PLANNER_JOB_MEMORY_MB``). Fit TASK_S, CONFIGURATION_S and CONFIGURATION_BYTES of
planner/batch/catalog.py on this table.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time

from planner.batch import catalog
from planner.model.schema import Finger


def finger(k: int, omega: float) -> Finger:
    return Finger.model_validate({"name": "f", "rho": 2.0, "omega": omega, "phalanges": k})


def largest_task_peak(k: int, omega: float) -> None:
    """In a fresh process: the largest task's CPU seconds and peak RSS above the warm process (MB)."""
    f = finger(k, omega)
    tasks = catalog.tasks(f, k)
    tasks[-1].target(*tasks[-1].args)  # imports and caches
    big = max(tasks, key=lambda t: t.weight)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.process_time()
    big.target(*big.args)
    cpu = time.process_time() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"weight": big.weight, "cpu_s": cpu, "mb": (peak - before) / 1024}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--min-k", type=int, default=4)
    ap.add_argument("--max-k", type=int, default=11)
    ap.add_argument("--omega", type=float, default=2 * math.pi / 3)
    ap.add_argument("--peak", nargs=2, type=float, help=argparse.SUPPRESS)  # internal: K, omega
    args = ap.parse_args()
    if args.peak:
        largest_task_peak(int(args.peak[0]), args.peak[1])
        return
    print(f"catalog of rho 2, omega {args.omega:.4g}; one process, CPU seconds")
    print("| K | configurations | tasks | estimated s | measured s | measured / estimated "
          "| largest task: configurations | its MB | estimated MiB |")
    print("|---|---|---|---|---|---|---|---|---|")
    for k in range(args.min_k, args.max_k + 1):
        f = finger(k, args.omega)
        cost = catalog.cost(f, k)
        t0 = time.process_time()
        for t in catalog.tasks(f, k):
            t.target(*t.args)
        spent = time.process_time() - t0
        out = subprocess.run([sys.executable, "-m", "bench.job_budgets", "--peak", str(k), str(args.omega)],
                             check=True, capture_output=True, text=True).stdout
        peak = json.loads(out.strip().splitlines()[-1])
        print(f"| {k} | {cost.configurations:,} | {cost.tasks} | {cost.seconds:.2f} | {spent:.2f} | "
              f"{spent / cost.seconds:.2f} | {peak['weight']:,} | {peak['mb']:.0f} | {cost.task_bytes / 2**20:.0f} |",
              flush=True)


if __name__ == "__main__":
    main()
