"""``python -m bench.hardening``: what a heavy or slow client costs everyone else (issue 18).

    PYTHONPATH=. python -m bench.hardening            # about half a minute on 2 cores

Starts the real service (:func:`api.testing.serve`, defaults: 2 solver workers, 1 analysis
worker) and prints one row per scenario (what, size, time, result):

* verify and render of the largest body the schema allows (:func:`planner.instances.heavy_check`:
  10 fingers of K = 40, 5 and 50 grasps);
* ``/v1/plan`` of the primary problem while two such 50-grasp requests (a verify and a render)
  run: median and worst of ``--rounds`` rounds;
* the crossing check of two K = 40 fingers (:func:`planner.geometry.fingers_cross`, in process);
* ``--half-open`` connections that send half a request: ``/health`` latency meanwhile, and how
  long after the request timeout the server has closed them all.
"""

from __future__ import annotations

import argparse
import socket
import statistics
import threading
import time

import httpx
import numpy as np

import problems
from api.testing import serve
from planner.geometry import fingers_cross
from planner.instances import finger_dict, heavy_check
from planner.model.schema import Finger

ROW = "| {:<50} | {:>13} | {:>10} | {:<24} |"


def _row(what: str, size: str, seconds: float, result: str) -> None:
    print(ROW.format(what, size, f"{seconds * 1e3:.1f} ms" if seconds < 1 else f"{seconds:.2f} s", result))


def _crossing(pairs: int = 200) -> float:
    rng = np.random.default_rng(0)
    fa = Finger.model_validate({**finger_dict(40, name="a", rho=1.05), "base": [0, 0, 0]})
    fb = Finger.model_validate({**finger_dict(40, name="b", rho=1.05), "base": [0.5, 0, 0], "heading": 1.0})
    u, v = rng.integers(0, 2, (pairs, 40)), rng.integers(0, 2, (pairs, 40))
    t0 = time.perf_counter()
    for n in range(pairs):
        fingers_cross(fa, u[n], v[n], fb, u[-n], v[-n])
    return (time.perf_counter() - t0) / pairs


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.hardening", description=__doc__.split("\n")[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--half-open", type=int, default=300, dest="half_open")
    p.add_argument("--request-timeout", type=float, default=5.0, dest="request_timeout")
    args = p.parse_args(argv)
    primary = problems.load("primary_2pi3_rho2")
    print(ROW.format("what", "size", "time", "result"))
    print(ROW.format("-" * 50, "-" * 13, "-" * 10, "-" * 24).replace(" ", "-"))
    _row("crossing check, two coplanar fingers (in process)", "K = 40", _crossing(), "")
    with serve({"GRASP_PLANNER_REQUEST_TIMEOUT": str(args.request_timeout)}) as server, httpx.Client() as client:
        for grasps in (5, 50):
            body = heavy_check(grasps)
            for path in ("/v1/verify", "/v1/render"):
                t0 = time.perf_counter()
                r = client.post(server.url + path, json=body, timeout=120)
                _row(f"POST {path}", f"10 x K40 x {grasps}", time.perf_counter() - t0, f"HTTP {r.status_code}")
        body = heavy_check(50)
        latencies = []
        for _ in range(args.rounds):
            heavy = [threading.Thread(target=httpx.post, args=(server.url + path,),
                                      kwargs={"json": body, "timeout": 120}) for path in ("/v1/verify", "/v1/render")]
            for t in heavy:
                t.start()
            time.sleep(0.3)  # both admitted: one computing, one waiting in the analysis pool
            t0 = time.perf_counter()
            status = client.post(server.url + "/v1/plan", json=primary, timeout=60).json()["status"]
            latencies.append(time.perf_counter() - t0)
            for t in heavy:
                t.join()
        _row("POST /v1/plan during two heavy requests, median", f"{args.rounds} rounds",
             statistics.median(latencies), status)
        _row("POST /v1/plan during two heavy requests, worst", f"{args.rounds} rounds", max(latencies), status)
        port = int(server.url.rsplit(":", 1)[1])
        socks = []
        for _ in range(args.half_open):
            s = socket.create_connection(("127.0.0.1", port))
            s.sendall(b"GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\n")
            socks.append(s)
        opened = time.perf_counter()
        health = []
        for _ in range(20):
            t0 = time.perf_counter()
            client.get(server.url + "/health")
            health.append(time.perf_counter() - t0)
        _row("GET /health with half-sent requests open, median", f"{args.half_open} conns",
             statistics.median(health), "HTTP 200")
        closed = 0
        for s in socks:
            s.settimeout(args.request_timeout + 30)
            closed += s.recv(16) == b""
            s.close()
        _row("half-sent requests closed by the server", f"{args.half_open} conns", time.perf_counter() - opened,
             f"{closed} closed (limit {args.request_timeout:g} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
