"""grasp-planner: plan, verify and draw grasps of discretely actuated robot hands.

Exit codes: 0 success (solve: whatever the status; verify: the grasp is valid),
1 verify: the grasp is invalid, 2 bad input (the message on stderr names the field).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from .model.methods import AUTO, OBJECTIVES, SOLVERS, method_names
from .model.schema import Finger, format_validation_error, parse_grasp, parse_problem


class BadInput(Exception):
    """Input the command cannot use: exit code 2."""


def _read_json(path: str, what: str) -> Any:
    p = Path(path)
    if not p.exists():
        try:
            import problems

            if path in problems.names():
                return problems.load(path)
        except ImportError:  # pragma: no cover
            pass
        try:
            import problems

            known = ", ".join(problems.names())
        except ImportError:  # pragma: no cover
            known = "?"
        raise BadInput(f"{what}: no such file {path!r} (nor a bundled problem: {known})")
    try:
        return json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise BadInput(f"{what}: {path} is not valid JSON ({exc})") from exc
    except OSError as exc:
        raise BadInput(f"{what}: cannot read {path} ({exc})") from exc


def _validated(fn, data: Any, what: str):
    try:
        return fn(data)
    except ValidationError as exc:
        lines = format_validation_error(exc)
        joiner = ": " if "\n" not in lines else ": invalid input\n"  # one error: one line
        raise BadInput(f"{what}{joiner}{lines}") from exc
    except (TypeError, ValueError) as exc:
        raise BadInput(f"{what}: {exc}") from exc


def _print(obj: Any) -> None:
    json.dump(obj, sys.stdout, indent=2)
    sys.stdout.write("\n")


class _Progress:
    """A line on stderr every few seconds while a long solve runs."""

    def __init__(self, label: str, first_after: float = 2.0, every: float = 5.0) -> None:
        self.label = label
        self.first_after = first_after
        self.every = every
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        t0 = time.monotonic()
        if self._stop.wait(self.first_after):
            return
        while True:
            sys.stderr.write(f"{self.label}: still solving, {time.monotonic() - t0:.0f} s elapsed\n")
            sys.stderr.flush()
            if self._stop.wait(self.every):
                return

    def __enter__(self) -> _Progress:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=1)


def _load_arg(text: str) -> dict[str, list[float]]:
    """``--load fx,fy,fz,mx,my,mz`` -> ``options.load``."""
    parts = [p.strip() for p in text.split(",")]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--load: six comma-separated numbers fx,fy,fz,mx,my,mz (got {text!r})") from None
    if len(vals) != 6 or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"--load: six finite numbers fx,fy,fz,mx,my,mz (got {len(vals)}: {text!r})")
    return {"force": vals[:3], "moment": vals[3:]}


def _half_widths(text: str) -> float | list[float]:
    """``--free-center``: one half-width, or ``WX,WY``."""
    try:
        vals = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--free-center: a half-width W or WX,WY (got {text!r})") from None
    if len(vals) not in (1, 2) or not all(math.isfinite(x) for x in vals):
        raise argparse.ArgumentTypeError(f"--free-center: a half-width W or WX,WY (got {text!r})")
    return vals[0] if len(vals) == 1 else vals


def cmd_solve(args: argparse.Namespace) -> int:
    from .solve.plan import plan

    data = _read_json(args.file, "problem")
    if not isinstance(data, dict):
        raise BadInput("problem: the file must hold a JSON object")
    opts = dict(data.get("options") or {})
    for key, val in (("method", args.method), ("solver", args.solver), ("objective", args.objective),
                     ("time_limit", args.time_limit), ("max_solutions", args.max_solutions),
                     ("friction", args.friction), ("load", args.load),
                     ("approach", True if args.approach else None)):
        if val is not None:
            opts[key] = val
    data = _with_free({**data, "options": opts}, args)
    problem = _validated(parse_problem, data, "problem")
    with _Progress(f"solve {problem.name}"):
        result = plan(problem)
    _print(result.to_dict())
    sys.stderr.write(f"{result}\n")
    if result.near_miss is not None:
        sys.stderr.write(f"near miss: {near_miss_line(result.near_miss)}\n")
    if result.nearest_radius is not None:
        sys.stderr.write(f"nearest radius: {nearest_radius_line(result.nearest_radius)}\n")
    return 0


#: why a search stopped short of a proof (planner.model.status.StoppedBy), in words
STOPPED_BY_WORDS: dict[str, str] = {"budget": "the work budget ran out", "time_limit": "the time cap ran out",
                    "angle": "the angle was searched at its candidates only",
                    "load": "a load leaves the search without a proof",
                    "family": "a segment of poses was not decided along its length"}


def _why(found: dict[str, Any]) -> str:
    return STOPPED_BY_WORDS.get(found["stopped_by"], found["stopped_by"])


def nearest_radius_line(near: dict[str, Any]) -> str:
    """A nearest radius in words (the CLI's stderr)."""
    if near["radius"] is None:
        if near["proven"]:
            return "no graspable radius within 5 % of the given one with the centre in the box (proven)"
        return f"none found: {_why(near)} (not a proof)"
    c = near["object"]["center"]
    return (f"graspable at radius {near['radius']:.9g}, centre ({c[0]:.6g}, {c[1]:.6g})"
            + (" (the nearest)" if near["proven"] else f" (not proven nearest: {_why(near)})"))


def near_miss_line(miss: dict[str, Any]) -> str:
    """A near miss in words (the CLI's stderr, the viewer's summary)."""
    if miss["object"] is None:
        if miss["proven"]:
            return "no graspable pose of this size within its size of the given one (proven)"
        return f"none found: {_why(miss)} (not a proof)"
    c = miss["object"].get("center") or miss["object"].get("offset")
    where = f"at ({c[0]:.6g}, {c[1]:.6g})" if c else ""
    return (f"graspable {where}, {miss['pose_distance']:.3g} from the given pose"
            + (" (the nearest)" if miss["proven"] else f" (not proven nearest: {_why(miss)})"))


def _with_free(data: Any, args: argparse.Namespace) -> Any:
    """The problem with the ``--free-*`` options' region (object.free); its objective is then
    nearest unless ``--objective`` (or the file) says otherwise."""
    free = {key: val for key, val in (("center", args.free_center), ("angle", args.free_angle),
                                      ("radius", args.free_radius)) if val is not None}
    if not free:
        return data
    obj = data.get("object") if isinstance(data, dict) else None
    if not isinstance(obj, dict):
        raise BadInput("problem: object must be a JSON object to free its pose")
    return {**data, "object": {**obj, "free": {**(obj.get("free") or {}), **free}}}


def _free_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--free-center", type=_half_widths, dest="free_center", metavar="W|WX,WY",
                   help="free the object's pose: its centre (a polygon's centroid) anywhere within +-W of the given "
                        "one (object.free.center); implies --objective nearest unless one is given")
    p.add_argument("--free-angle", type=float, dest="free_angle", metavar="RADIANS",
                   help="free the object's angle within +-RADIANS (ellipses, polygons; object.free.angle)")
    p.add_argument("--free-radius", type=float, dest="free_radius", metavar="W",
                   help="free a circle's or cylinder's radius within +-W (object.free.radius)")


def cmd_verify(args: argparse.Namespace) -> int:
    from .check.verify import verify

    problem = _validated(parse_problem, _with_free(_read_json(args.problem, "problem"), args), "problem")
    gdata = _read_json(args.grasp, "grasp")
    if isinstance(gdata, dict) and "fingers" not in gdata and isinstance(gdata.get("grasps"), list):
        if not gdata["grasps"]:
            raise BadInput("grasp: the result holds no grasp")
        gdata = gdata["grasps"][0]  # a whole result: check its first grasp
    grasp = _validated(parse_grasp, gdata, "grasp")
    report = verify(problem, grasp)
    _print(report.to_dict())
    return 0 if report.valid else 1


def cmd_primary(args: argparse.Namespace) -> int:
    from .theory import primary_report

    finger = _read_finger(args)
    _print(_validated(primary_report, finger, "finger"))
    return 0


def _read_finger(args: argparse.Namespace) -> Finger:
    """The finger of ``args.finger``: a finger file, or a problem file's finger named by
    ``--finger`` (or its only one): a hand of several fingers without ``--finger`` is refused,
    naming the file and its fingers (it was its first finger, silently)."""
    data = _read_json(args.finger, "finger")
    if isinstance(data, dict) and "hand" in data:
        problem = _validated(parse_problem, data, "problem")
        names = [f.name for f in problem.hand.fingers]
        if args.finger_name is None and len(names) > 1:
            raise BadInput(f"finger: {args.finger} is a problem whose hand has {len(names)} fingers "
                           f"({', '.join(names)}): name one with --finger, or give a file with one finger object")
        if args.finger_name is not None and args.finger_name not in names:
            raise BadInput(f"--finger: {args.finger} has no finger {args.finger_name!r} (its fingers: "
                           f"{', '.join(names)})")
        return next(f for f in problem.hand.fingers if args.finger_name in (None, f.name))
    if args.finger_name is not None:
        raise BadInput(f"--finger: {args.finger} is one finger, not a problem's hand to pick from")
    return _validated(Finger.model_validate, data, "finger")


def _finger_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("finger", help="JSON file with one finger object (rho, omega, phalanges, ...; "
                                  "docs/conventions.md), or a problem file (its hand's finger: see --finger)")
    p.add_argument("--finger", dest="finger_name", metavar="NAME",
                   help="the finger of a problem file's hand to use (needed when it has several)")


def cmd_problems(args: argparse.Namespace) -> int:
    import problems

    rows = []
    for name in problems.names():
        d = problems.load(name)
        rows.append({"name": name, "description": d.get("description"),
                     "expected_status": (d.get("expected") or {}).get("status")})
    _print(rows)
    return 0


def _render_table(args: argparse.Namespace) -> int:
    from .batch.runner import read_rows
    from .draw.render_batch import table_svg

    try:
        rows = read_rows(args.file)
        svg = table_svg(rows, Path(args.file).name)
    except FileNotFoundError:
        raise BadInput(f"table: no such file {args.file!r}") from None
    except (OSError, ValueError, KeyError) as exc:
        raise BadInput(f"{args.file}: not a sweep, catalog or atlas table ({exc})") from exc
    return _emit_svg(args, svg)


def _emit_svg(args: argparse.Namespace, svg: str) -> int:
    if args.output is None or args.output == "-":
        sys.stdout.write(svg)
        return 0
    try:
        Path(args.output).write_text(svg, encoding="utf-8")
    except OSError as exc:
        raise BadInput(f"output: cannot write {args.output} ({exc})") from exc
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    from .draw.render import render_problem

    if Path(args.file).suffix.lower() in (".parquet", ".csv", ".jsonl", ".ndjson"):
        return _render_table(args)  # a sweep or catalog output (docs/contract.md, batch work)
    problem = _validated(parse_problem, _read_json(args.file, "problem"), "problem")
    title = None
    if args.grasp is None:
        expected = (problem.expected or {}).get("grasp")
        grasps = [_validated(parse_grasp, expected, "problem: expected.grasp")] if expected is not None else []
    else:
        gdata = _read_json(args.grasp, "grasp")
        if isinstance(gdata, dict) and "fingers" not in gdata and isinstance(gdata.get("grasps"), list):
            title = f"{problem.name}: {gdata.get('status', 'result')}, {len(gdata['grasps'])} grasp(s)"
            grasps = [_validated(parse_grasp, g, f"grasp {i + 1}") for i, g in enumerate(gdata["grasps"])]
        else:
            grasps = [_validated(parse_grasp, gdata, "grasp")]
    return _emit_svg(args, render_problem(problem, grasps, title=title))


def _batch_kw(args: argparse.Namespace) -> dict[str, Any]:
    if args.workers is not None and args.workers < 1:
        raise BadInput(f"--workers: at least 1 (got {args.workers})")
    return {"workers": args.workers, "scheduler": args.scheduler, "resume": args.resume}


def _run_batch(run, what: str) -> int:
    try:
        summary = run()
    except KeyboardInterrupt as exc:
        sys.stderr.write(f"grasp-planner: {exc or what + ' cancelled'}\n")
        return 130
    except (ValueError, OSError) as exc:  # a spec refused before anything runs, a bad output path
        raise BadInput(f"{what}: {exc}") from exc
    for line in summary.lines():
        sys.stderr.write(line + "\n")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from .batch.sweep import parse_sweep, run_sweep

    spec = _validated(parse_sweep, _read_json(args.file, "sweep"), "sweep")
    kw = _batch_kw(args)  # run_sweep checks the grid's ends before any cluster starts (exit 2)
    return _run_batch(lambda: run_sweep(spec, args.output, **kw), "sweep")


def cmd_catalog(args: argparse.Namespace) -> int:
    from .batch.catalog import run_catalog
    from .solve.catalog import MAX_PHALANGES, catalog_k

    finger = _read_finger(args)
    if args.phalanges is not None and not 1 <= args.phalanges <= MAX_PHALANGES:
        raise BadInput(f"--phalanges: the catalog takes 1 <= K <= {MAX_PHALANGES} (got {args.phalanges})")
    try:
        k = catalog_k(finger, args.phalanges)
    except ValueError as exc:
        raise BadInput(f"--{exc}") from None
    kw = _batch_kw(args)
    return _run_batch(lambda: run_catalog(finger, k, args.output, **kw), "catalog")


def cmd_design(args: argparse.Namespace) -> int:
    import problems

    from .batch.design import parse_design
    from .batch.design_job import run_design

    if not Path(args.file).exists():
        if args.file not in problems.design_names():
            what = " is a bundled problem, not a design;" if args.file in problems.names() else ":"
            raise BadInput(f"design: {args.file!r}{what} no such file, nor a bundled design (one of "
                           f"{', '.join(problems.design_names())})")
        data = problems.load_design(args.file)
    else:
        data = _read_json(args.file, "design")
    if isinstance(data, dict) and "hand" in data and "axes" not in data:
        raise BadInput("design: this is a problem file, not a design file (a design has \"problem\", \"axes\" "
                       "and \"targets\"; docs/contract.md, hand design)")
    spec = _validated(parse_design, data, "design")
    kw = _batch_kw(args)  # run_design checks the problem, the axes' ends and the targets first (exit 2)
    return _run_batch(lambda: run_design(spec, args.output, **kw), "design")


def cmd_atlas(args: argparse.Namespace) -> int:
    from .batch.atlas import MAX_PHALANGES, grid_axis, run_atlas, tasks

    finger = _read_finger(args)
    if not 1 <= args.phalanges <= MAX_PHALANGES:
        raise BadInput(f"--phalanges: the atlas takes 1 <= K <= {MAX_PHALANGES} (got {args.phalanges})")
    try:
        rhos = grid_axis(args.rho, "--rho") if args.rho else [finger.rho]
        omegas = grid_axis(args.omega, "--omega") if args.omega else [finger.omega]
        tasks(finger, args.phalanges, rhos, omegas)  # every grid point must be a finger
    except ValueError as exc:
        raise BadInput(str(exc)) from None
    kw = _batch_kw(args)
    return _run_batch(lambda: run_atlas(finger, args.phalanges, rhos, omegas, args.output, **kw), "atlas")


def _batch_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", required=True, metavar="OUT.parquet",
                   help="the table: .parquet, .csv or .jsonl; finished parts go to OUT.parquet.parts/ until the end")
    p.add_argument("--workers", type=int, metavar="N", help="local Dask worker processes (default: the cores)")
    p.add_argument("--scheduler", metavar="ADDR", help="an existing Dask scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--resume", action="store_true",
                   help="keep the finished parts of an interrupted run of the same job and do the rest")


def cmd_serve(args: argparse.Namespace) -> int:
    """The service is the api package's (``python -m api.web.server``): this process becomes it
    (same pid, so signals reach the server), and planner imports nothing of api."""
    argv = [sys.executable, "-m", "api.web.server", "--host", args.host, "--port", str(args.port),
            "--workers", str(args.workers)]
    sys.stdout.flush()
    sys.stderr.flush()
    os.execv(sys.executable, argv)
    return 0  # not reached


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = argparse.ArgumentParser(prog="grasp-planner", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"grasp-planner {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="VERB",
                         help="what to do (`grasp-planner VERB -h` for its arguments)")

    s = sub.add_parser("solve", help="plan a grasp for a problem file (prints the result JSON)")
    s.add_argument("file", help='problem JSON file (docs/contract.md, "Problem"), or a bundled problem name')
    s.add_argument("--method", choices=[AUTO, *method_names()],
                   help="auto (default): the fastest exact method (one finger: enumeration; several: master)")
    s.add_argument("--solver", choices=list(SOLVERS), help=f"MILP solver (default {SOLVERS[0]})")
    s.add_argument("--objective", choices=list(OBJECTIVES),
                   help="feasible (the default at a fixed pose), fewest extended phalanges, largest force margin, "
                        "largest epsilon_l1 quality (docs/conventions.md, friction), or nearest (the default of a "
                        "free pose: the graspable pose nearest the given one)")
    _free_args(s)
    s.add_argument("--friction", type=float, metavar="MU",
                   help="Coulomb coefficient of every contact (options.friction; a finger's own overrides it)")
    s.add_argument("--load", type=_load_arg, metavar="FX,FY,FZ,MX,MY,MZ",
                   help="external wrench on the object (options.load): six numbers, moments about its centre")
    s.add_argument("--time-limit", type=float, dest="time_limit", metavar="SECONDS",
                   help="limit for the whole call (default 30, at most 300)")
    s.add_argument("--max-solutions", type=int, dest="max_solutions", metavar="N",
                   help="up to N distinct grasps, ranked by the objective (default 1, at most 50)")
    s.add_argument("--approach", action="store_true",
                   help="also plan and certify a schedule from rest to every grasp (options.approach)")
    s.set_defaults(func=cmd_solve)

    v = sub.add_parser("verify", help="check a grasp with the exact verifier (exit 0 valid, 1 not, 2 bad input)")
    v.add_argument("problem", help="problem JSON file, or a bundled problem name")
    v.add_argument("grasp", help='one entry of a result\'s "grasps": {"fingers": [{"name","u","v","alpha"}]}')
    _free_args(v)
    v.set_defaults(func=cmd_verify)

    pr = sub.add_parser("primary", help="the primary grasped circle of a finger (Theorem 15)")
    _finger_args(pr)
    pr.set_defaults(func=cmd_primary)

    ls = sub.add_parser("problems", help="list the bundled problem files")
    ls.set_defaults(func=cmd_problems)

    rd = sub.add_parser("render", help="draw a problem and its grasps as SVG")
    rd.add_argument("file", help="problem JSON file, a bundled problem name, or a sweep / catalog table "
                                 "(.parquet, .csv, .jsonl): a status map or the catalog's circles")
    rd.add_argument("grasp", nargs="?", default=None,
                    help="one grasp JSON, or a result JSON (all its grasps are drawn); "
                         "default: the problem's expected.grasp if any")
    rd.add_argument("-o", "--output", metavar="OUT.svg", help="output file (default: stdout)")
    rd.set_defaults(func=cmd_render)

    sw = sub.add_parser("sweep", help="plan a problem at every point of a grid (docs/contract.md, batch work) on Dask",
                        description="Plan a base problem at every grid point; one row per point. Local Dask "
                                    "workers by default, or --scheduler for an existing cluster.")
    sw.add_argument("file", help='sweep JSON: {"problem", "axes": [{"field", "values" | "linspace"}], "options"}')
    _batch_args(sw)
    sw.set_defaults(func=cmd_sweep)

    ca = sub.add_parser("catalog", help="every circle one finger grasps with K phalanges (docs/contract.md), on Dask")
    _finger_args(ca)
    ca.add_argument("--phalanges", "-K", type=int, metavar="K",
                    help="K (default: the finger's phalanges; when given, it must be the same)")
    _batch_args(ca)
    ca.set_defaults(func=cmd_catalog)

    de = sub.add_parser("design", help="score many hands on a set of target objects: exact coverage, quality, "
                                       "actuators and the Pareto front (docs/contract.md, hand design), on Dask",
                        description="Every design (a grid point of the axes over the hand, or an Optuna trial) "
                                    "planned against every target. Writes the designs table to OUT and the "
                                    "evaluations table beside it (OUT.evaluations.EXT, in OUT's format); "
                                    "`grasp-planner render OUT.parquet` draws the front.")
    import problems

    de.add_argument("file", help='design JSON: {"problem", "axes", "targets", "options", "min_epsilon", "search"}, '
                                 f"or a bundled design's name ({', '.join(problems.design_names())})")
    _batch_args(de)
    de.set_defaults(func=cmd_design)

    at = sub.add_parser("atlas", help="the exact fraction of a finger's 4^K configurations that self-intersect, "
                                      "over a (rho, omega) grid, on Dask",
                        description="The self-intersection atlas: for every (rho, omega) of the grid, how many of "
                                    "the finger's 4^K configurations self-intersect (exact counts; K <= 16). "
                                    "`grasp-planner render OUT.parquet` draws its heat map.")
    _finger_args(at)
    at.add_argument("--phalanges", "-K", type=int, required=True, metavar="K",
                    help="the fingers' number of phalanges K (4^K configurations each)")
    at.add_argument("--rho", metavar="A:B:N", help="N values of rho from A to B (default: the finger's)")
    at.add_argument("--omega", metavar="A:B:N", help="N values of omega (rad) from A to B (default: the finger's)")
    _batch_args(at)
    at.set_defaults(func=cmd_atlas)

    sv = sub.add_parser("serve", help="run the HTTP service and viewer (uvicorn)",
                        description="Run the HTTP service (API under /v1, docs at /docs, viewer at /). "
                                    "Environment: GRASP_PLANNER_TOKEN, GRASP_PLANNER_WORKERS, GRASP_PLANNER_QUEUE, "
                                    "GRASP_PLANNER_MAX_TIME_LIMIT, GRASP_PLANNER_MAX_BODY (see the README).")
    sv.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    sv.add_argument("--port", type=int, default=8000, help="TCP port (default 8000)")
    sv.add_argument("--workers", type=int, default=1,
                    help="uvicorn processes; each has its own pool of GRASP_PLANNER_WORKERS solver processes")
    sv.set_defaults(func=cmd_serve)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except BadInput as exc:
        sys.stderr.write(f"grasp-planner: {exc}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
