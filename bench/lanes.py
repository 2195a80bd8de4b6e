"""``python -m bench.lanes``: a light request's latency under heavy load (issue 30, items 2 and 4).

    PYTHONPATH=. python -m bench.lanes                # about a minute on 2 cores
    PYTHONPATH=. python -m bench.lanes --heavy-time-limit 40 --idle 520

Starts the real service (:func:`api.testing.serve`, default settings) and prints one row per
scenario (what, load, time, result):

* ``POST /v1/plan`` of the bundled primary problem alone, then while two ``max_quality`` plans
  of a 10-finger K = 40 soft-contact ring (:func:`planner.instances.heavy_plan`) run, and
  the same with a continuous light plan (``fibonacci_primary`` with a continuous finger);
* a third heavy plan meanwhile (the heavy lane's queue: 503 + Retry-After once it is full);
* ``GET /health`` while ``--idle`` sockets are open that never send a byte (median and worst),
  and whether the server closed them.
"""

from __future__ import annotations

import argparse
import socket
import statistics
import threading
import time
from typing import Any

import httpx

import problems
from api.testing import serve
from planner.instances import heavy_plan

ROW = "| {:<52} | {:>15} | {:>10} | {:<28} |"


def _row(what: str, load: str, seconds: float, result: str) -> None:
    print(ROW.format(what, load, f"{seconds * 1e3:.1f} ms" if seconds < 1 else f"{seconds:.2f} s", result),
          flush=True)


def continuous_plan() -> dict[str, Any]:
    """A light continuous plan: the bundled Fibonacci primary problem with a continuous finger."""
    body = problems.load("fibonacci_primary")
    body["hand"]["fingers"][0]["controls"] = "continuous"
    body["options"] = {**body.get("options", {}), "method": "continuous", "time_limit": 30}
    body.pop("expected", None)
    return body


def _timed(client: httpx.Client, url: str, body: dict[str, Any]) -> tuple[float, str]:
    t0 = time.perf_counter()
    r = client.post(url, json=body, timeout=120)
    took = time.perf_counter() - t0
    return took, (f"HTTP {r.status_code} {r.json().get('status')}" if r.status_code == 200 else
                  f"HTTP {r.status_code} Retry-After {r.headers.get('retry-after')}")


def _busy(client: httpx.Client, url: str, n: int, within: float = 60.0) -> None:
    """Wait until ``n`` heavy plans compute (``/health``: the solver pool's busy workers)."""
    end = time.monotonic() + within
    while client.get(url + "/health").json()["busy"] < n and time.monotonic() < end:
        time.sleep(0.05)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.lanes", description=__doc__.split("\n")[0])
    p.add_argument("--heavy-time-limit", type=float, default=20.0, dest="heavy_time_limit")
    p.add_argument("--idle", type=int, default=520, help="idle sockets opened for the /health rows")
    args = p.parse_args(argv)
    primary, continuous = problems.load("primary_2pi3_rho2"), continuous_plan()
    print(ROW.format("what", "load", "time", "result"))
    print(ROW.format("-" * 52, "-" * 15, "-" * 10, "-" * 28).replace(" ", "-"))
    with serve() as server, httpx.Client() as client:
        plan = server.url + "/v1/plan"
        for name, body in (("primary", primary), ("continuous", continuous)):
            _timed(client, plan, body)  # warm
            took, result = _timed(client, plan, body)
            _row(f"POST /v1/plan, {name}, alone", "idle", took, result)
        heavy = heavy_plan(args.heavy_time_limit)
        threads = [threading.Thread(target=httpx.post, args=(plan,), kwargs={"json": heavy, "timeout": 300})
                   for _ in range(2)]
        for t in threads:
            t.start()
        _busy(client, server.url, 2)
        load = f"2 heavy ({args.heavy_time_limit:g} s)"
        for name, body in (("primary", primary), ("continuous", continuous)):
            took, result = _timed(client, plan, body)
            _row(f"POST /v1/plan, {name}, during heavy plans", load, took, result)
        took, result = _timed(client, plan, {**heavy, "options": {**heavy["options"], "time_limit": 1.0}})
        _row("POST /v1/plan, a third heavy plan (1 s limit, queued)", load, took, result)
        for t in threads:
            t.join()

        port = int(server.url.rsplit(":", 1)[1])
        idle = [socket.create_connection(("127.0.0.1", port)) for _ in range(args.idle)]
        opened = time.perf_counter()
        times, statuses = [], set()
        for _ in range(10):
            t0 = time.perf_counter()
            r = client.get(server.url + "/health", timeout=60)
            times.append(time.perf_counter() - t0)
            statuses.add(f"HTTP {r.status_code} {r.headers.get('content-type', '').split(';')[0]}")
        _row("GET /health with idle sockets open, median", f"{args.idle} idle", statistics.median(times),
             ", ".join(sorted(statuses)))
        _row("GET /health with idle sockets open, worst", f"{args.idle} idle", max(times), "")
        closed = 0
        for s in idle:
            s.settimeout(60)
            try:
                closed += s.recv(16) == b""
            except OSError:
                pass
            s.close()
        _row("idle sockets closed by the server", f"{args.idle} idle", time.perf_counter() - opened,
             f"{closed} closed")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
