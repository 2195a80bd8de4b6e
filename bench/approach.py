"""``python -m bench.approach``: approach schedules (options.approach) against issue 21's targets.

    python -m bench.approach

For every bundled problem and the bench's K = 12 one-finger family (two seeds, four of each
kind; the instances with a grasp), the first grasp's schedule: its wall time
(``approach_info.wall_time``: planning and certifying the schedule, not the grasp), its stages
against the prefix schedule's, whether the stage count is proven minimal, and the
certification's pieces.
"""

from __future__ import annotations

import argparse
import platform
import statistics

import problems
from planner.instances import single_finger
from planner.model.schema import APPROACH_S
from planner.solve.plan import plan


def cases() -> list[tuple[str, dict]]:
    out = [(f"bundled/{n}", problems.load(n)) for n in problems.names()]
    for seed in (0, 1):
        for d in single_finger(12, per_kind=4, seed=seed):
            out.append((f"K12/{d['name']}-s{seed}", d))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--approach-time-limit", type=float, default=APPROACH_S)
    args = ap.parse_args(argv)
    print(f"# bench.approach on {platform.machine()}, python {platform.python_version()}, "
          f"approach_time_limit {args.approach_time_limit} s")
    print()
    print("| instance | stages | prefix stages | minimal | moves | pieces | work | stopped by | time ms |")
    print("|---|---|---|---|---|---|---|---|---|")
    groups: dict[str, list[dict]] = {"bundled": [], "K12": []}
    for label, data in cases():
        try:
            res = plan(data, approach=True, approach_time_limit=args.approach_time_limit, time_limit=30)
        except ValueError:
            continue  # a degenerate instance the schema refuses
        if not res.grasps:
            continue
        info = res.grasps[0].approach_info
        groups[label.split("/")[0]].append(info)
        print(f"| {label} | {info['stages']} | {info['prefix_stages']} | {'yes' if info['minimal'] else 'no'} | "
              f"{info['moves']} | {info['pieces']} | {info['work']} | {info['stopped_by'] or '-'} | "
              f"{1000 * info['wall_time']:.1f} |", flush=True)
    print()
    print("| set | grasps | certified | median ms | worst ms | stages (sum) | prefix stages (sum) | minimal |")
    print("|---|---|---|---|---|---|---|---|")
    for name, infos in groups.items():
        times = [1000 * i["wall_time"] for i in infos]
        print(f"| {name} | {len(infos)} | {sum(i['certified'] for i in infos)} | {statistics.median(times):.1f} | "
              f"{max(times):.1f} | {sum(i['stages'] for i in infos)} | {sum(i['prefix_stages'] for i in infos)} | "
              f"{sum(i['minimal'] for i in infos)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
