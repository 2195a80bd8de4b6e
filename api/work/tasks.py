"""The computations the API runs in its worker processes (:mod:`api.core.pool`).

Each task takes and returns plain JSON-ready data (validated again by the API's response models),
so nothing but dicts and lists crosses the process boundary; except :func:`plan_task`, the hot
path of ``POST /v1/plan``, which takes the validated problem model and returns the answer's JSON
bytes. The logic is the planner's: these functions only call :mod:`planner` and shape the answer.
A ``ValueError`` raised here is the caller's fault (422); anything else is a server error.

The pool preloads this module and the MILP backend (cvxpy) once in its fork server, so every
worker, also a replacement for a killed one, starts hot; the API process itself never imports cvxpy.
"""

from __future__ import annotations

import math
import os
import resource
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from pydantic import TypeAdapter

from planner.batch import runner as batch
from planner.check.verify import verify
from planner.draw.render import render_problem
from planner.geometry import self_intersections
from planner.geometry.kinematics import junctions_3d
from planner.model.schema import Finger, Problem, parse_problem
from planner.solve.plan import plan
from planner.theory import (
    asymptotic_hull,
    circle_problem,
    primary_report,
    reachable_endpoints,
    self_similar_family,
)

from ..contract.models import PlanResponse


def json_ready(obj: Any) -> Any:
    """numpy scalars and arrays, tuples and complex numbers to JSON types; NaN and inf to None."""
    kind = type(obj)  # exact built-in types first (most of a result): no isinstance chain
    if kind is float:
        return obj if math.isfinite(obj) else None
    if kind is str or kind is int or kind is bool or obj is None:
        return obj
    if kind is dict:
        return {str(k): json_ready(v) for k, v in obj.items()}
    if kind is list or kind is tuple:
        return [json_ready(v) for v in obj]
    return _json_ready_other(obj)


def _json_ready_other(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, (complex, np.complexfloating)):
        return json_ready([obj.real, obj.imag])
    return obj


def warmup() -> None:
    """One tiny solve (the primary grasp of seed 000 Section 6.1): the solver stack's lazy
    imports and caches are then loaded before the first request."""
    finger = {"name": "warmup", "rho": 2.0, "omega": 2 * math.pi / 3, "phalanges": 3}
    report = primary_report(Finger.model_validate(finger))
    circle = {"shape": "circle", "center": report["circle"]["center"], "radius": report["circle"]["radius"]}
    plan({"hand": {"fingers": [finger]}, "object": circle, "options": {"time_limit": 10}})


#: this job worker's memory cap in MiB (set by :func:`job_warmup`; None: none, e.g. on Dask)
_memory_cap_mb: int | None = None


def job_warmup(memory_mb: int) -> None:
    """The job workers' warm-up (:mod:`api.work.jobs`): :func:`warmup`, then a cap on this
    process's address space (``RLIMIT_AS``) of ``memory_mb`` MiB beyond what the warm worker
    maps, so that a task past it gets a MemoryError (:func:`job_call`) instead of taking the
    machine's memory. Where ``/proc`` is missing (not Linux) the worker runs uncapped."""
    global _memory_cap_mb
    warmup()
    np.ones((256, 256)) @ np.ones((256, 256))  # OpenBLAS maps its buffers at its first product (uncapped)
    try:
        with open("/proc/self/statm") as f:
            mapped = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except OSError:
        return
    _soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = mapped + memory_mb * 2**20
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    _memory_cap_mb = memory_mb


def job_call(target: Callable[..., list[dict[str, Any]]], args: tuple[Any, ...],
             flag_name: str | None) -> list[dict[str, Any]]:
    """What a job worker runs: the task (:func:`planner.batch.runner.call`); a MemoryError under
    the cap says which cap (the job fails with it; the worker, its memory freed, goes on)."""
    try:
        return batch.call(target, args, flag_name)
    except MemoryError as exc:
        if _memory_cap_mb is None:
            raise
        raise MemoryError(f"out of memory: the task needed more than this server's {_memory_cap_mb} MiB per job "
                          f"worker (GRASP_PLANNER_JOB_MEMORY_MB): {exc}") from None


#: below this many seconds left, a solve is not started
MIN_SOLVE_S = 0.01


def timeout_result(method: str, time_limit: float, wall_time: float, message: str) -> dict[str, Any]:
    """A docs/contract.md result with status "timeout" for a solve that could not run or finish."""
    return {"status": "timeout", "method": method, "solver": "", "wall_time": wall_time, "time_limit": time_limit,
            "fallback": None, "grasps": [], "message": message, "stats": {}}


def plan_task(problem: Problem | dict[str, Any], time_limit: float, deadline: float) -> tuple[str, str, bytes]:
    """:func:`planner.plan` until ``deadline`` (a ``time.monotonic()`` value: the clock is
    system-wide, so the time the request waited for this worker counts): the method that ran, the
    status and the answer's body, the result dict of docs/contract.md plus ``time_limit`` (the limit the server
    applied) encoded as :class:`api.contract.models.PlanResponse` JSON, byte for byte what FastAPI would
    send for that model, so the API passes it on untouched.

    ``problem`` is the API's validated :class:`Problem` itself (pickled): it is not validated
    again, and the time limit is set on a copy (``plan(problem, time_limit=...)`` would validate
    the whole problem once more). A dict is validated."""
    t0 = time.monotonic()
    problem = parse_problem(problem)
    remaining = deadline - t0
    if remaining < MIN_SOLVE_S:
        result = timeout_result(problem.options.method, time_limit, 0.0,
                                f"no time left of the limit of {time_limit:g} s (waited for a worker)")
    else:
        options = problem.options.model_copy(update={"time_limit": remaining})
        result = plan(problem.model_copy(update={"options": options})).to_dict()
        result["time_limit"] = time_limit
        result = json_ready(result)
    return result["method"], result["status"], plan_response_json(result)


#: the serialiser FastAPI uses for a ``response_model`` (a TypeAdapter's ``dump_json``)
_PLAN_RESPONSE = TypeAdapter(PlanResponse)


def plan_response_json(result: dict[str, Any]) -> bytes:
    """``result`` validated as :class:`api.contract.models.PlanResponse` and encoded as FastAPI encodes a
    response model (by alias: ``fallback.from``)."""
    return _PLAN_RESPONSE.dump_json(PlanResponse.model_validate(result), by_alias=True)


def verify_task(problem: dict[str, Any], grasps: list[dict[str, Any]]) -> list[dict[str, Any]]:
    parsed = parse_problem(problem)
    return [json_ready(verify(parsed, grasp).to_dict()) for grasp in grasps]


def render_task(problem: dict[str, Any], grasps: list[dict[str, Any]], frame: tuple[int, int] | None = None) -> str:
    """The SVG document of :func:`planner.draw.render.render_problem` (every grasp verified anew;
    ``frame``: the one grasp is a state of an approach)."""
    return render_problem(problem, grasps, frame=frame)


def kinematics_task(finger: dict[str, Any], u: Sequence[int], v: Sequence[int]) -> dict[str, Any]:
    f = Finger.model_validate(finger)
    x = junctions_3d(f, u, v)
    pairs = self_intersections(f, u, v)
    return json_ready({"finger": f.name, "junctions": x, "endpoint": x[-1], "self_intersections": pairs,
                       "self_intersects": bool(pairs)})


def primary_task(finger: dict[str, Any]) -> dict[str, Any]:
    return json_ready(primary_report(Finger.model_validate(finger)))


def family_task(finger: dict[str, Any], depth: int, base: dict[str, Any] | None, tolerance: float) -> dict[str, Any]:
    """Proposition 19 / Remark 20 from ``base`` (default: the finger's primary grasp)."""
    f = Finger.model_validate(finger)
    if base is None:
        report = primary_report(f)
        if report.get("grasp") is None:
            raise ValueError(f"finger: no primary grasp to start the family from ({report['message']}); "
                             "give base (u, v, alpha, center, radius)")
        (controls,) = report["grasp"]["fingers"]
        base = {"u": controls["u"], "v": controls["v"], "alpha": controls["alpha"],
                "center": report["circle"]["center"], "radius": report["circle"]["radius"]}
        source = "primary"
    else:
        source = "request"
        check = verify(circle_problem([f], complex(*base["center"]), base["radius"], tol=tolerance),
                       {"fingers": [{"name": f.name, "u": base["u"], "v": base["v"], "alpha": base["alpha"]}]})
        if not check.valid:
            raise ValueError("base: not a valid grasp of the circle: "
                             + "; ".join(x.message for x in check.violations))
    children = self_similar_family(f, base["u"], base["v"], base["alpha"], complex(*base["center"]),
                                   base["radius"], depth, tol=tolerance)
    circles = [
        {
            "prefix": c.prefix,
            "depth": len(c.prefix),
            "phalanges": c.finger.phalanges,
            "circle": {"center": c.center, "radius": c.radius, "z": f.plane_z},
            "grasp": {"fingers": [{"name": f.name, "u": c.u, "v": c.v, "alpha": c.alpha}]},
        }
        for c in children
    ]
    return json_ready({"finger": f.name, "base": {"source": source, **base}, "depth": depth,
                       "count": len(circles), "circles": circles})


def reachable_task(finger: dict[str, Any], depth: int, max_points: int, hull: bool) -> dict[str, Any]:
    """R_K (an even subsample beyond ``max_points``) and the hull of R_infinity."""
    f = Finger.model_validate(finger)
    points = reachable_endpoints(f, depth)
    count = len(points)
    if count > max_points:
        points = points[np.linspace(0, count - 1, max_points).round().astype(np.int64)]
    out: dict[str, Any] = {"finger": f.name, "depth": depth, "count": count, "returned": len(points),
                           "truncated": len(points) < count, "endpoints": points, "hull": None,
                           "hull_message": "not requested"}
    if hull:
        try:
            h = asymptotic_hull(f)
        except ValueError as exc:  # explicit lengths, fibonacci with rho <= phi: no bounded R_infinity
            out["hull_message"] = str(exc)
        else:
            out["hull"] = {"vertices": h.vertices, "truncation": h.truncation, "error_bound": h.error_bound,
                           "edge_gap": h.edge_gap}
            out["hull_message"] = ""
    return json_ready(out)


def plan_job_task(problem: dict[str, Any], cancel: Any = None) -> list[dict[str, Any]]:
    """A plan job (:mod:`api.work.jobs`): the result dict, as a one-row table; ``cancel()`` True stops
    the search as its time limit would."""
    result = json_ready(plan(problem, cancel=cancel).to_dict())
    result["time_limit"] = problem.get("options", {}).get("time_limit")
    return [result]
