"""``python -m bench.verify``: how long the verifier takes, in process (issue 30).

    PYTHONPATH=. python -m bench.verify              # about ten seconds on 2 cores

One row per case (what, size, time, result): the best wall time of ``--repeat`` runs of
:func:`planner.check.verify.verify` on

* one all-extended grasp of :func:`planner.instances.heavy_check`'s hand (10 fingers of K = 40
  around an ellipse: every phalanx a segment, 7,800 self-intersection and 72,000 crossing pairs,
  deep cuts through the ellipse), and the same hand on a circle and a polygon;
* ``heavy_check(5)`` (five grasps of alternating controls, the probe of issue 18);
* every bundled problem's expected grasp (``problems/*.json``), each and all together;

with the best CPU time (on a loaded machine nearer an idle one's wall time) and the request's
estimated work (:func:`planner.check.verify.work`, segment pairs); for the large hands the CPU
time per estimated segment pair.
"""

from __future__ import annotations

import argparse
import platform
import time
from typing import Any

import problems
from planner.check.verify import verify, work
from planner.instances import heavy_check
from planner.model.schema import parse_problem

ROW = "| {:<44} | {:>22} | {:>10} | {:<42} |"


def _best(fn, repeat: int) -> tuple[float, float, Any]:
    """The best wall time of ``repeat`` runs, the best CPU time (what a busy machine's wall
    time is closer to when the process has a core) and the last result."""
    best, cpu, out = float("inf"), float("inf"), None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        best, cpu = min(best, time.perf_counter() - t0), min(cpu, time.process_time() - c0)
    return best, cpu, out


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.1f} ms" if seconds < 1 else f"{seconds:.2f} s"


def _row(what: str, size: str, seconds: float, result: str) -> None:
    print(ROW.format(what, size, _ms(seconds), result))


def _heavy(shape: dict | None = None) -> tuple[Any, list[dict], dict]:
    body = heavy_check(5)
    if shape is not None:
        body["problem"]["object"] = shape
    extended = {"fingers": [{"name": f"f{i}", "u": [1] * 40, "v": [0] * 40, "alpha": [0.5] * 40}
                            for i in range(10)]}
    return parse_problem(body["problem"]), body["grasps"], extended


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.verify", description=__doc__.split("\n")[0])
    p.add_argument("--repeat", type=int, default=5, help="runs per case; the best is shown")
    args = p.parse_args(argv)
    print(f"# bench.verify on {platform.machine()}, python {platform.python_version()}, best of {args.repeat}")
    print()
    print(ROW.format("what", "size", "time", "result"))
    print(ROW.format("-" * 44, "-" * 22, "-" * 10, "-" * 42).replace(" ", "-"))
    shapes = {"ellipse": None, "circle": {"shape": "circle", "center": [0, 0], "radius": 1.0},
              "polygon": {"shape": "polygon", "vertices": [[1.2, 0], [0, 0.8], [-1.2, 0], [0, -0.8]]}}
    for name, shape in shapes.items():
        problem, grasps, extended = _heavy(shape)
        verify(problem, extended)  # warm-up (imports, caches)
        est = work(problem, 1)
        t, cpu, rep = _best(lambda problem=problem, extended=extended: verify(problem, extended), args.repeat)
        _row(f"one all-extended grasp, {name}", "10 x K40", t,
             f"{len(rep.violations)} viol., cpu {_ms(cpu)}, {cpu / est * 1e9:.0f} ns/pair")
        if name == "ellipse":
            est = work(problem, len(grasps))
            t, cpu, reps = _best(lambda problem=problem, grasps=grasps: [verify(problem, g) for g in grasps],
                                 args.repeat)
            _row("heavy_check(5)", "10 x K40 x 5", t,
                 f"{sum(len(r.violations) for r in reps)} viol., cpu {_ms(cpu)}, {cpu / est * 1e9:.0f} ns/pair")
    total, total_cpu, valid, count = 0.0, 0.0, 0, 0
    for name in problems.names():
        data = problems.load(name)
        grasp = data.get("expected", {}).get("grasp")
        if not grasp:
            continue
        problem = parse_problem(data)
        size = " + ".join(str(f.phalanges) for f in problem.hand.fingers)
        t, cpu, rep = _best(lambda problem=problem, grasp=grasp: verify(problem, grasp), args.repeat)
        total, total_cpu, valid, count = total + t, total_cpu + cpu, valid + rep.valid, count + 1
        _row(f"bundled {name}", f"K = {size}"[:22], t, f"{'valid' if rep.valid else 'INVALID'}, cpu {_ms(cpu)}, "
             f"{work(problem, 1):,} pairs est.")
    _row("bundled problems, all expected grasps", f"{count} grasps", total,
         f"{valid} of {count} valid, cpu {_ms(total_cpu)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
