"""``python -m bench.http``: the cost of ``POST /v1/plan`` over ``plan()`` in-process (issue 11).

    PYTHONPATH=. python -m bench.http                                 # about a minute on 2 cores
    PYTHONPATH=. python -m bench.http --rounds 10 --concurrent-requests 200      # a quick look
    git worktree add /tmp/base <commit> && PYTHONPATH=. python -m bench.http --compare /tmp/base

Starts the real service (:func:`api.testing.serve`: a uvicorn subprocess with its worker pool on
a loopback port; ``--compare DIR`` starts a second one from another checkout), then per problem:
``plan()`` in this process and the same problem posted sequentially over one keep-alive
connection per server (the body encoded once, the answer read but not decoded), interleaved in
rounds of ``--block`` calls each, so that a machine whose speed drifts (a shared VM) slows every
row alike. The overhead is the HTTP median minus the in-process median. Last, ``--clients``
clients (threads, one keep-alive connection each) post the first problem at once: throughput,
latency, and 503s counted (the server's queue is set so that every client is admitted).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

import httpx

import problems
from api.testing import serve
from planner.solve.plan import plan

DEFAULT_PROBLEMS = ["primary_2pi3_rho2", "rhombus_pi2"]
HEADERS = {"content-type": "application/json"}
WARMUP = 20


def _ms(samples: list[float]) -> tuple[float, float]:
    """Median and 90th percentile, in ms."""
    ordered = sorted(samples)
    return 1e3 * statistics.median(ordered), 1e3 * ordered[min(len(ordered) - 1, int(0.9 * len(ordered)))]


def _codes(codes: Counter[int]) -> str:
    return ", ".join(f"{n} x {code}" for code, n in sorted(codes.items()))


def sequential(data: dict, clients: dict[str, httpx.Client], rounds: int, block: int
               ) -> tuple[list[float], str, dict[str, list[float]], dict[str, Counter[int]]]:
    """``plan()`` and each server in turn, ``block`` calls at a time, ``rounds`` times."""
    body = json.dumps(data).encode()
    for _ in range(WARMUP):
        status = plan(data).status
        for client in clients.values():
            client.post("/v1/plan", content=body, headers=HEADERS)
    local: list[float] = []
    remote: dict[str, list[float]] = {label: [] for label in clients}
    codes: dict[str, Counter[int]] = {label: Counter() for label in clients}
    for _ in range(rounds):
        for _ in range(block):
            t0 = time.perf_counter()
            status = plan(data).status
            local.append(time.perf_counter() - t0)
        for label, client in clients.items():
            for _ in range(block):
                t0 = time.perf_counter()
                response = client.post("/v1/plan", content=body, headers=HEADERS)
                remote[label].append(time.perf_counter() - t0)
                codes[label][response.status_code] += 1
    return local, str(getattr(status, "value", status)), remote, codes


def concurrent(url: str, body: bytes, clients: int, total: int) -> tuple[list[float], Counter[int], float]:
    per_client = max(1, total // clients)
    times: list[float] = []
    codes: Counter[int] = Counter()
    lock = threading.Lock()
    start = threading.Barrier(clients + 1)

    def one() -> None:
        mine: list[float] = []
        mine_codes: Counter[int] = Counter()
        with httpx.Client(base_url=url, timeout=60) as client:
            client.post("/v1/plan", content=body, headers=HEADERS)  # connect, warm
            start.wait()
            for _ in range(per_client):
                t0 = time.perf_counter()
                response = client.post("/v1/plan", content=body, headers=HEADERS)
                mine.append(time.perf_counter() - t0)
                mine_codes[response.status_code] += 1
        with lock:
            times.extend(mine)
            codes.update(mine_codes)

    threads = [threading.Thread(target=one) for _ in range(clients)]
    for t in threads:
        t.start()
    start.wait()
    t0 = time.perf_counter()
    for t in threads:
        t.join()
    return times, codes, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.http", description=__doc__.splitlines()[0])
    ap.add_argument("--problems", nargs="+", default=DEFAULT_PROBLEMS, help="bundled problem names")
    ap.add_argument("--rounds", type=int, default=30, help="interleaved rounds per problem")
    ap.add_argument("--block", type=int, default=10, help="calls per row and round")
    ap.add_argument("--clients", type=int, default=8, help="concurrent clients")
    ap.add_argument("--concurrent-requests", type=int, default=800, help="requests of the concurrent run, in all")
    ap.add_argument("--workers", type=int, default=2, help="GRASP_PLANNER_WORKERS of the server(s)")
    ap.add_argument("--compare", metavar="DIR", help="also run the service of this checkout (labelled 'base')")
    args = ap.parse_args(argv)
    print(f"# grasp-planner HTTP overhead benchmark, {time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores, "
          f"servers with {args.workers} workers; {args.rounds} rounds of {args.block} calls per row")
    print()
    print("| mode | problem | requests | median ms | p90 ms | result |")
    print("|---|---|---|---|---|---|")
    trees: dict[str, Path | None] = {"this": None}
    if args.compare:
        trees = {"base": Path(args.compare).resolve(), **trees}
    with contextlib.ExitStack() as stack:
        urls: dict[str, str] = {}
        clients: dict[str, httpx.Client] = {}
        for label, tree in trees.items():
            data_dir = stack.enter_context(tempfile.TemporaryDirectory(prefix="grasp-planner-bench-http-"))
            env = {"GRASP_PLANNER_WORKERS": str(args.workers), "GRASP_PLANNER_QUEUE": str(max(4, args.clients)),
                   "GRASP_PLANNER_DATA_DIR": data_dir}
            if tree is not None:
                env["PYTHONPATH"] = str(tree)
            server = stack.enter_context(serve(env, cwd=tree))
            urls[label] = server.url
            clients[label] = stack.enter_context(httpx.Client(base_url=server.url, timeout=60))
        named = len(trees) > 1
        for name in args.problems:
            local, status, remote, codes = sequential(problems.load(name), clients, args.rounds, args.block)
            lm, lp = _ms(local)
            print(f"| plan() in-process | {name} | {len(local)} | {lm:.2f} | {lp:.2f} | {status} |", flush=True)
            for label, samples in remote.items():
                hm, hp = _ms(samples)
                who = f" ({label})" if named else ""
                print(f"| POST /v1/plan sequential{who} | {name} | {len(samples)} | {hm:.2f} | {hp:.2f} | "
                      f"{_codes(codes[label])}; overhead {hm - lm:+.2f} ms |", flush=True)
        body = json.dumps(problems.load(args.problems[0])).encode()
        for label, url in urls.items():
            times, counts, wall = concurrent(url, body, args.clients, args.concurrent_requests)
            m, p = _ms(times)
            who = f" ({label})" if named else ""
            print(f"| POST /v1/plan, {args.clients} concurrent clients{who} | {args.problems[0]} | {len(times)} | "
                  f"{m:.2f} | {p:.2f} | {len(times) / wall:.0f} requests/s; {_codes(counts)} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
