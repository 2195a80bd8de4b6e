"""Hand design (docs/contract.md, hand design): many hands scored exactly on a set of target objects.

A design file::

    {"problem": {problem} | "bundled-name",
     "axes": [sweep axes over hand fields (planner.batch.sweep), or {"field", "range": [a, b]} with "search"],
     "targets": [object, ...] | {"object": {object}, "axes": [axes over the object's fields]},
     "options": {overrides of the problem's options}, "min_epsilon": 0,
     "search": {"method": "optuna", "trials": n, "seed": s}}

Each grid point of ``axes`` is a *design* (a hand: the base problem with the axes' values); each
design is planned against every target (:func:`evaluate`), exactly: a target is *covered* when
the planner returns a grasp (the verifier accepted it) whose ``epsilon_l1 >= min_epsilon``,
*decided* when it is covered or proven not to be (``infeasible``; with ``min_epsilon > 0`` the
best grasp proven below it). A target is an object at a fixed pose, or a circle placed freely
(``"place": "free"``, ``"radius_tolerance": d``): for one frictionless finger without a load at
the catalog's tolerance, covered when the finger's catalog (:mod:`planner.solve.catalog`, computed once
per design) has a circle within ``d`` of the radius whose planning at that pose gives a grasp;
the catalog being exact, no such circle is a proof.

Two tables (:func:`planner.batch.design_job.run_design`): ``evaluations``, one row per (design, target) with the sweep's
cells; ``designs``, one row per design with its ``coverage``, ``proven``, ``epsilon_min``,
``epsilon_mean``, ``actuators``, ``self_intersecting`` (the largest fraction over its fingers,
exact: :func:`planner.batch.atlas.self_intersecting`) and ``pareto`` (:func:`pareto_flags`). With
``search`` the designs are Optuna trials (:mod:`planner.batch.design_search`).

No web code here; :mod:`planner.batch.runner` runs the tasks, locally or on Dask.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from pathlib import Path
from typing import Any, Literal

from pydantic import ConfigDict, Field, ValidationError, ValidationInfo, model_validator

from ..model.messages import KnownFields
from ..model.schema import MAX_COORDINATE, Finger, Hand, Problem, format_validation_error
from ..model.status import Status
from .sweep import (
    EMPTY,
    FREE_EMPTY,
    MAX_AXES,
    Axis,
    FieldPathError,
    _cell,
    axis_option_values,
    base_problem,
    batch_point,
    check_ends,
    did_you_mean,
    point_at,
    result_cells,
    set_field,
    size_limit,
)

#: the most (design, target) evaluations a design file may ask for (README "Limits")
MAX_EVALUATIONS = 1_000_000
MAX_TARGETS = 10_000
MAX_TRIALS = 10_000
#: catalog circles planned for one free target (the nearest radii first): bounds its work
MAX_FREE_CANDIDATES = 16
#: self_intersecting is counted exactly up to this K (the atlas's limit), null above
SELF_INTERSECTION_MAX_K = 16
#: epsilon_min is compared for the Pareto flags at this many decimals (1e-9: the solvers' rounding)
EPSILON_DIGITS = 9


class RangeAxis(KnownFields):
    """A continuous axis, searched (``search``) rather than gridded."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    field: str = Field(min_length=1, max_length=200, description="dotted path, as a sweep axis's")
    range: tuple[int | float, int | float] = Field(
        description="[low, high], low < high, searched by the design's search (integers: an integer axis)")

    @model_validator(mode="after")
    def _finite(self) -> RangeAxis:
        lo, hi = self.range
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"axis {self.field!r}: range needs finite low < high (got {list(self.range)})")
        if any(p == "" for p in self.field.split(".")):
            raise ValueError(f"axis field {self.field!r}: empty path component")
        return self

    @property
    def count(self) -> int:
        return 1

    def points(self) -> list[int | float]:
        """Its two ends (what the submit-time check of the grid's ends validates)."""
        return [self.range[0], self.range[1]]


class Search(KnownFields):
    """Optuna's multi-objective search over the axes (docs/contract.md, hand design)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    method: Literal["optuna"]
    trials: int = Field(ge=1, le=MAX_TRIALS, description="designs evaluated")
    seed: int = Field(default=0, ge=0, le=2**32 - 1, description="the sampler's seed: the same trials for a seed")
    batch: int = Field(default=8, ge=1, le=256,
                       description="trials asked before the first of them is told (evaluated in parallel)")


class TargetGrid(KnownFields):
    model_config = ConfigDict(extra="forbid", frozen=True)

    object: dict[str, Any] = Field(description="an object (or a free circle), the grid's base")
    axes: list[Axis] = Field(min_length=1, max_length=MAX_AXES, description="axes over the object's own fields")


class FreeCircle(KnownFields):
    """A circle target whose position is free (the catalog's model)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    shape: Literal["circle"]
    radius: float = Field(gt=0.0, le=MAX_COORDINATE, allow_inf_nan=False)
    place: Literal["free"]
    radius_tolerance: float = Field(ge=0.0, le=MAX_COORDINATE, allow_inf_nan=False,
                                    description="covered by a catalog circle whose radius is within this")


class DesignSpec(KnownFields):
    model_config = ConfigDict(extra="forbid", frozen=True)

    description: str | None = Field(default=None, max_length=4000, description="what the design asks")
    problem: dict[str, Any] | str = Field(description="a problem object or a bundled problem name")
    axes: list[Axis | RangeAxis] = Field(min_length=1, max_length=MAX_AXES)
    targets: list[dict[str, Any]] | TargetGrid = Field(description="objects, or a grid of them")
    options: dict[str, Any] = Field(default_factory=dict, description="overrides of the problem's options")
    min_epsilon: float = Field(default=0.0, ge=0.0, le=1e9, allow_inf_nan=False,
                               description="covered needs epsilon_l1 >= this (> 0: plans max_quality)")
    search: Search | None = None

    @model_validator(mode="after")
    def _shape(self, info: ValidationInfo) -> DesignSpec:
        ranges = [i for i, a in enumerate(self.axes) if isinstance(a, RangeAxis)]
        if ranges and self.search is None:
            raise ValueError(f"axes.{ranges[0]}.range: a continuous axis needs a search "
                             '({"method": "optuna", "trials": n})')
        n = self.target_count
        if not 1 <= n <= MAX_TARGETS:
            raise ValueError(f"targets: {n} targets; a design takes 1 to {MAX_TARGETS}")
        limit, name = size_limit(info, "max_evaluations", MAX_EVALUATIONS, "planner.batch.design.MAX_EVALUATIONS")
        if self.design_count * n > limit:
            raise ValueError(f"axes: {self.design_count} designs x {n} targets are {self.design_count * n} "
                             f"evaluations, more than {name}")
        return self

    @property
    def design_count(self) -> int:
        return self.search.trials if self.search is not None else math.prod(a.count for a in self.axes)

    @property
    def target_count(self) -> int:
        if isinstance(self.targets, TargetGrid):
            return math.prod(a.count for a in self.targets.axes)
        return len(self.targets)

    def base(self) -> dict[str, Any]:
        return base_problem(self.problem, self.options)

    def target_list(self) -> list[dict[str, Any]]:
        """Every target object, in order (a grid: the first axis outermost)."""
        if not isinstance(self.targets, TargetGrid):
            return [copy.deepcopy(t) for t in self.targets]
        out = []
        values = [a.points() for a in self.targets.axes]
        for i in range(self.target_count):
            obj = copy.deepcopy(self.targets.object)
            for axis, v in zip(self.targets.axes, point_at(None, i, values), strict=True):  # type: ignore[arg-type]
                set_field(obj, axis.field, v)
            out.append(obj)
        return out

    def target_columns(self, index: int, values: list[list[Any]] | None = None) -> dict[str, Any]:
        """The target grid's axis values of target ``index`` (columns ``target.<field>``)."""
        if not isinstance(self.targets, TargetGrid):
            return {}
        values = values or [a.points() for a in self.targets.axes]
        return {f"target.{a.field}": _cell(v)
                for a, v in zip(self.targets.axes, point_at(None, index, values), strict=True)}  # type: ignore[arg-type]


def parse_design(data: DesignSpec | dict[str, Any]) -> DesignSpec:
    return data if isinstance(data, DesignSpec) else DesignSpec.model_validate(data)


def is_free(target: dict[str, Any]) -> bool:
    return isinstance(target, dict) and target.get("place") == "free"


def place_of(target: dict[str, Any]) -> str:
    """A target's ``place`` column: ``free`` (a circle placed freely: the catalog's model),
    ``region`` (any object with ``free``: planned over its region), or ``fixed``."""
    if is_free(target):
        return "free"
    return "region" if isinstance(target, dict) and target.get("free") is not None else "fixed"


def fixed_object(target: dict[str, Any]) -> dict[str, Any]:
    """A fixed-pose target as the problem's object (``"place": "fixed"`` is the default)."""
    return {k: v for k, v in target.items() if not (k == "place" and v == "fixed")}


def free_model_error(problem: Problem, max_k: int = 10**9) -> str | None:
    """Why a design cannot take free targets (docs/contract.md, "Hand design": the catalog's model), or None."""
    from ..solve.catalog import MAX_PHALANGES, TOL

    if len(problem.hand.fingers) != 1:
        return (f"hand.fingers: free placement takes a one-finger hand (the catalog's model; "
                f"got {len(problem.hand.fingers)})")
    finger = problem.hand.fingers[0]
    if finger.phalanges > min(MAX_PHALANGES, max_k):
        return (f"hand.fingers.0.phalanges: free placement computes the finger's catalog, K <= "
                f"{min(MAX_PHALANGES, max_k)} (got {finger.phalanges})")
    if problem.friction_of(finger) > 0:
        return "options.friction: free placement is frictionless (the catalog's model)"
    if problem.has_load:
        return "options.load: free placement takes no load (the catalog's model)"
    if problem.options.tolerance != TOL:
        return (f"options.tolerance: free placement is at the catalog's tolerance {TOL:g} "
                f"(got {problem.options.tolerance:g})")
    return None


def check(spec: DesignSpec, max_catalog_k: int = 10**9) -> list[Problem]:
    """What must hold before anything runs (``ValueError``, the message naming the field): the
    base problem exists, the first and the last target have the fields of an object or a free
    circle (named at their own path: ``targets.0.radius``, ``targets.axes.0.field``), the axes
    apply to the base problem with them (:func:`~planner.batch.sweep.check_ends`: what no grid
    point survives; the objective ``max_quality`` when ``min_epsilon > 0``), and free targets meet
    the catalog's model, every grid design's finger within ``max_catalog_k`` (a server's limit).
    A design or a target that is not valid, wherever it is in its grid, is an error row. Returns
    the ends that are problems."""
    from .sweep import PointError

    base = spec.base()
    ends = _check_targets(spec, base)
    firsts = []
    for t in ends:
        data = _objective(copy.deepcopy(base), spec.min_epsilon)
        data["object"] = _placeholder(t) if is_free(t) else fixed_object(t)
        try:
            firsts += check_ends(data, list(spec.axes), problem="problem")
        except PointError as exc:
            raise ValueError(str(exc)) from None
    if any(is_free(t) for t in ends) or any(is_free(t) for t in spec.target_list()):
        for p in firsts:
            why = free_model_error(p, max_catalog_k)
            if why is not None:
                raise ValueError(f"targets: {why}")
        if spec.search is None:  # every design computes its finger's catalog: each K within the limit
            from ..solve.catalog import MAX_PHALANGES

            limit = min(MAX_PHALANGES, max_catalog_k)
            for d, values in grid_designs(spec):
                try:
                    k = design_hand(design_problem(base, list(spec.axes), values)).fingers[0].phalanges
                except ValueError:
                    continue  # the design's rows say why
                if k > limit:
                    raise ValueError(f"targets: design {d} has a finger of K = {k}; free placement computes "
                                     f"its catalog, K <= {limit}")
    return firsts


def _check_targets(spec: DesignSpec, base: dict[str, Any]) -> list[dict[str, Any]]:
    """The first and the last target, each checked as an object of the base problem (or a free
    circle); an error is named where the user wrote the value."""
    grid = spec.targets if isinstance(spec.targets, TargetGrid) else None
    if grid is None:
        last = len(spec.targets) - 1
        picked = [(f"targets.{i}", copy.deepcopy(spec.targets[i])) for i in dict.fromkeys((0, last))]
    else:
        picked = []
        for end in (0, -1):
            obj = copy.deepcopy(grid.object)
            for i, axis in enumerate(grid.axes):
                try:
                    set_field(obj, axis.field, axis.points()[end])
                except FieldPathError as exc:
                    raise ValueError(f"targets.axes.{i}.field: {exc}") from None
            picked.append(("targets.object", obj))
    for where, obj in picked:
        if not isinstance(obj, dict):
            raise ValueError(f"{where}: a target is an object (a JSON object with its shape)")
        if is_free(obj):
            try:
                FreeCircle.model_validate(obj)
            except ValidationError as exc:
                for rest, msg in _structural(exc):
                    raise ValueError(_target_error(where, rest, msg + " (a free target is a circle with a radius and "
                                                   "a radius_tolerance)", grid)) from None
            continue
        try:
            Problem.model_validate({**base, "object": fixed_object(obj)})
        except ValidationError as exc:
            for loc, msg in _structural(exc):
                if loc == "object" or loc.startswith("object."):  # else not the target's: the axes' check names it
                    raise ValueError(_target_error(where, loc[len("object."):], msg, grid)) from None
    return [obj for _where, obj in picked]


def _structural(exc: ValidationError) -> list[tuple[str, str]]:
    """A target's errors that are no value's (a field the schema lacks, or one it needs), as
    ``(field, rule)``: the others (a radius <= 0) make their evaluations error rows."""
    from .sweep import STRUCTURAL

    return [tuple(line.partition(": ")[::2]) for e, line in  # type: ignore[misc]
            zip(exc.errors(), format_validation_error(exc).splitlines(), strict=False) if e["type"] in STRUCTURAL]


def _target_error(where: str, rest: str, msg: str, grid: TargetGrid | None) -> str:
    """An error at ``rest`` inside a target: named at the target grid's axis that set it, else
    at the target itself (``targets.0.radius``, ``targets.object.radius``)."""
    if msg.startswith("Extra inputs are not permitted"):
        msg = msg.replace("Extra inputs are not permitted", "Extra inputs are not permitted"
                          + did_you_mean(rest.rsplit(".", 1)[-1]), 1)
    for i, axis in enumerate(grid.axes if grid is not None else ()):
        if rest == axis.field or rest.startswith(axis.field + ".") or axis.field.startswith(rest + "."):
            return f"targets.axes.{i}.field: {axis.field}: {msg}"
    return f"{where}{'.' + rest if rest and rest != '(root)' else ''}: {msg}"


def _placeholder(target: dict[str, Any]) -> dict[str, Any]:
    """A free circle as a fixed one at the origin (to validate the problem around it)."""
    return {"shape": "circle", "center": [0.0, 0.0], "radius": target.get("radius", 1.0)}


# -- evaluation ---------------------------------------------------------------------------------

def design_problem(base: dict[str, Any], axes: list[Any], values: list[Any]) -> dict[str, Any]:
    """The base problem with one design's axis values (``FieldPathError`` for a path to nowhere)."""
    data = copy.deepcopy(base)
    for axis, v in zip(axes, values, strict=True):
        set_field(data, axis.field, v)
    return data


def design_hand(design: dict[str, Any]) -> Hand:
    """A design's hand, validated (``ValueError`` naming the field: ``hand.fingers.0.rho: ...``);
    the design's fingers and actuators, whatever its targets are."""
    if not isinstance(design.get("hand"), dict):
        raise ValueError("hand: the design's problem has no hand")
    try:
        return Hand.model_validate(design["hand"])
    except ValidationError as exc:
        raise ValueError("\n".join(f"hand.{line}" for line in format_validation_error(exc).splitlines())) from None


def _verdict(result: Any, min_epsilon: float) -> tuple[bool, bool, float | None]:
    """(covered, decided, epsilon) of a plan result (docs/contract.md, hand design)."""
    status = Status(result.status)
    eps = result.grasps[0].quality.get("epsilon_l1") if result.grasps else None
    if not status.has_answer:
        return False, status == Status.INFEASIBLE, None
    if min_epsilon <= 0:
        return True, True, eps
    if (eps or 0.0) >= min_epsilon:
        return True, True, eps
    return False, status == Status.OPTIMAL, eps  # the proven best is below min_epsilon


def _objective(data: dict[str, Any], min_epsilon: float) -> dict[str, Any]:
    if min_epsilon > 0:
        data["options"] = {**(data.get("options") or {}), "objective": "max_quality"}
    return data


def evaluate_fixed(design: dict[str, Any], target: dict[str, Any], min_epsilon: float,
                   cancel: Any = None) -> dict[str, Any]:
    """One (design, fixed-pose target): its cells."""
    from ..solve.plan import plan

    data = _objective({**copy.deepcopy(design), "object": fixed_object(target)}, min_epsilon)
    region = place_of(target) == "region"
    if region and "objective" not in (data.get("options") or {}):  # a region target's objective: feasible
        data["options"] = {**(data.get("options") or {}), "objective": "feasible"}
    result = plan(batch_point(data), cancel=cancel)
    covered, decided, _eps = _verdict(result, min_epsilon)
    cells = {**result_cells(result, region), "covered": covered, "decided": decided}
    if region and result.grasps:  # where the design holds it
        placed = result.grasps[0].candidate.pose
        if placed is not None:
            c = Problem.model_validate({**data, "object": dict(placed)}).object.center_c
            cells.update({"center_x": c.real, "center_y": c.imag, "radius": placed.get("radius")})
    return cells


def evaluate_free(design: dict[str, Any], target: dict[str, Any], min_epsilon: float, rows: list[dict[str, Any]],
                  cancel: Any = None) -> dict[str, Any]:
    """One (design, free circle): the catalog's circles within the radius tolerance, nearest
    first, planned at their poses until one covers (every one, with ``min_epsilon > 0``, keeping
    the best); no such circle is a proof (the catalog is exact)."""
    from ..solve.plan import plan

    circle = FreeCircle.model_validate(target)
    finger = Finger.model_validate(design["hand"]["fingers"][0])
    near = sorted((r for r in rows if abs(r["radius"] - circle.radius) <= circle.radius_tolerance),
                  key=lambda r: (abs(r["radius"] - circle.radius), r["kind"] != "circle"))
    if not near:
        return {**EMPTY, "status": str(Status.INFEASIBLE), "method": "catalog", "wall_time": 0.0, "error": None,
                "covered": False, "decided": True}
    best: tuple[Any, ...] | None = None  # (covered, epsilon, cells, row)
    decided = len(near) <= MAX_FREE_CANDIDATES  # beyond: the best is not proven (min_epsilon > 0)
    for r in near[:MAX_FREE_CANDIDATES]:
        center = (r["center_x"], r["center_y"]) if r["kind"] == "circle" else \
            ((r["center_x"] + r["center_x2"]) / 2, (r["center_y"] + r["center_y2"]) / 2)
        obj = {"shape": "circle", "center": list(center), "radius": r["radius"], "z": finger.base[2]}
        result = plan(batch_point(_objective({**copy.deepcopy(design), "object": obj}, min_epsilon)), cancel=cancel)
        covered, ok, eps = _verdict(result, min_epsilon)
        # a family's best pose is not proven by planning one of its poses
        decided = decided and ok and (covered or r["kind"] == "circle")
        key = (covered, eps if eps is not None else -math.inf)
        if best is None or key > best[:2]:
            best = (*key, result_cells(result), obj)
        if covered and min_epsilon <= 0:
            break
    covered, _eps, cells, obj = best  # type: ignore[misc]
    return {**cells, "covered": covered, "decided": covered or decided,
            "center_x": obj["center"][0], "center_y": obj["center"][1], "radius": obj["radius"]}


def free_catalog(finger: Finger, cancel: Any = None) -> list[dict[str, Any]]:
    """A free-placement design's catalog (the finger's K within the catalog's limit: the
    ``free_model_error`` rule), its search stopped by the job's cancellation flag."""
    from ..model.deadline import Deadline, DeadlineReached
    from ..solve.catalog import catalog_rows, finger_size, merge, task_starts
    from .sweep import Cancelled

    k = finger.phalanges
    stop = None if cancel is None else Deadline(math.inf, cancel)
    try:
        return merge([catalog_rows(finger, k, s, stop) for s in task_starts(finger, k)], finger_size(finger, k))
    except DeadlineReached:
        raise Cancelled("design task cancelled in a catalog") from None


def evaluate_task(spec_json: str, work: list[list[Any]], cancel: Any = None) -> list[dict[str, Any]]:
    """One batch task: ``work`` is ``[[design index, axis values, [target indices]], ...]``;
    returns their evaluation rows. A design with free targets computes its finger's catalog once."""
    from .sweep import Cancelled

    spec = DesignSpec.model_validate_json(spec_json)
    base = spec.base()
    targets = spec.target_list()
    regions = any(place_of(t) == "region" for t in targets)  # then the rows have the pose columns
    tvalues = [a.points() for a in spec.targets.axes] if isinstance(spec.targets, TargetGrid) else None
    out = []
    for d, values, tids in work:
        head = {"design": d, **{a.field: _cell(v) for a, v in zip(spec.axes, values, strict=True)}}
        error = None
        rows: list[dict[str, Any]] | None = None
        try:
            design = design_problem(base, list(spec.axes), values)
            design_hand(design)
        except ValueError as exc:  # FieldPathError too
            error = str(exc)
        for t in tids:
            if cancel is not None and cancel():
                raise Cancelled(f"cancelled at design {d}")
            target = targets[t]
            row = {**head, "target": t, **spec.target_columns(t, tvalues), "object": copy.deepcopy(target),
                   "place": place_of(target), **EMPTY,
                   "covered": False, "decided": False, "center_x": None, "center_y": None, "radius": None}
            if regions:
                row.update(FREE_EMPTY)
            if error is None and is_free(target):
                try:
                    FreeCircle.model_validate(target)
                    probe = Problem.model_validate({**design, "object": _placeholder(target)})
                    why = free_model_error(probe)
                except ValidationError as exc:
                    why = format_validation_error(exc)
                if why is not None:
                    row["error"] = why
                else:
                    if rows is None:
                        rows = free_catalog(probe.hand.fingers[0], cancel)
                    row.update(evaluate_free(design, target, spec.min_epsilon, rows, cancel))
            elif error is None:
                try:
                    row.update(evaluate_fixed(design, target, spec.min_epsilon, cancel))
                except ValidationError as exc:
                    row["error"] = format_validation_error(exc)
            else:
                row["error"] = error
            if cancel is not None and cancel():
                raise Cancelled(f"cancelled at design {d}")
            out.append(row)
    return out


# -- self-intersection --------------------------------------------------------------------------

def finger_shape(finger: Finger) -> dict[str, Any]:
    """What a finger's self-intersection count depends on: its form in its own frame (base at
    the origin, heading 0; the name does not matter)."""
    d = finger.model_dump(mode="json")
    d.update(name="f", base=[0.0, 0.0, 0.0], heading=0.0, friction=None)
    return d


def shape_key(shape: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(shape, sort_keys=True).encode()).hexdigest()[:16]


def self_intersection_task(shape_json: str, cancel: Any = None) -> list[dict[str, Any]]:
    """One batch task: the exact self-intersecting fraction of one finger form's ``4^K``."""
    from .atlas import self_intersecting

    finger = Finger.model_validate_json(shape_json)
    bad, total, _classes = self_intersecting(finger, finger.phalanges, cancel=cancel)
    return [{"shape": shape_key(json.loads(shape_json)), "self_intersecting": bad / total}]


# -- the designs table --------------------------------------------------------------------------

def pareto_flags(rows: list[dict[str, Any]]) -> list[bool]:
    """True for a design no other dominates: coverage ``>=``, actuators ``<=`` and epsilon_min
    ``>=`` (null below every number; compared at :data:`EPSILON_DIGITS` decimals, below which two
    grasps' qualities differ by the solvers' rounding), one strictly. A design with an error is
    never on the front."""
    def obj(r: dict[str, Any]) -> tuple[float, float, float]:
        eps = r["epsilon_min"]
        return (r["coverage"], -r["actuators"], -math.inf if eps is None else round(eps, EPSILON_DIGITS))

    ok = [r.get("error") is None and r.get("coverage") is not None for r in rows]
    objs = [obj(r) if good else None for r, good in zip(rows, ok, strict=True)]
    # sort by the objectives (best first): a dominator of a design comes before it
    order = sorted((i for i, good in enumerate(ok) if good), key=lambda i: objs[i], reverse=True)
    front: list[tuple[float, float, float]] = []
    flags = [False] * len(rows)
    for i in order:
        o = objs[i]
        if not any(all(a >= b for a, b in zip(f, o, strict=True)) and f != o for f in front):
            flags[i] = True
            front.append(o)  # type: ignore[arg-type]
        # a dominated design cannot dominate one that its dominator does not: the front suffices
    return flags


def design_rows(spec: DesignSpec, designs: list[tuple[int, list[Any]]], evaluations: list[dict[str, Any]],
                fractions: dict[str, float]) -> list[dict[str, Any]]:
    """The designs table from the evaluations (docs/contract.md, hand design), in design order."""
    base = spec.base()
    n_targets = spec.target_count
    by_design: dict[int, list[dict[str, Any]]] = {}
    for r in evaluations:
        by_design.setdefault(r["design"], []).append(r)
    out = []
    for d, values in designs:
        row: dict[str, Any] = {"design": d, **{a.field: _cell(v) for a, v in zip(spec.axes, values, strict=True)},
                               "fingers": None, "actuators": None, "coverage": None, "proven": None,
                               "epsilon_min": None, "epsilon_mean": None, "self_intersecting": None,
                               "pareto": False, "error": None}
        try:
            hand = design_hand(design_problem(base, list(spec.axes), values))
        except ValueError as exc:  # FieldPathError too
            row["error"] = str(exc)
            out.append(row)
            continue
        evs = by_design.get(d, [])
        fingers = hand.fingers
        row["fingers"] = len(fingers)
        row["actuators"] = 2 * sum(f.phalanges for f in fingers)
        covered = [r for r in evs if r["covered"]]
        row["coverage"] = len(covered) / n_targets
        row["proven"] = sum(1 for r in evs if r["decided"]) / n_targets
        eps = [r["epsilon_l1"] if r["epsilon_l1"] is not None else 0.0 for r in covered]
        if eps:
            row["epsilon_min"] = min(eps)
            row["epsilon_mean"] = sum(eps) / len(eps)
        fr = [fractions.get(shape_key(finger_shape(f))) for f in fingers]
        row["self_intersecting"] = max(fr) if fr and all(x is not None for x in fr) else None  # type: ignore[type-var]
        errors = [r["error"] for r in evs if r["error"]]
        if errors and len(errors) == len(evs):
            row["error"] = errors[0]
        out.append(row)
    for row, flag in zip(out, pareto_flags(out), strict=True):
        row["pareto"] = flag
    return out


def regime_note(spec: DesignSpec, evaluations: list[dict[str, Any]]) -> str | None:
    """The note when every fixed-pose target came back uncovered at exact contact (docs/contract.md, "Hand design")."""
    fixed = [r for r in evaluations if r["place"] == "fixed" and not r["error"]]
    if not fixed or any(r["covered"] for r in fixed):
        return None
    tols = [(spec.base().get("options") or {}).get("tolerance", 1e-6), *axis_option_values(spec.axes, "tolerance")]
    if not all(isinstance(t, (int, float)) and t <= 1e-6 for t in tols):
        return None
    return ("every fixed-pose target is uncovered at contact tolerance <= 1e-6: with exact tangency and binary "
            "controls the poses at which a hand grasps a given object are isolated points, so a fixed pose is "
            "almost never one of them. Score soft contacts (options.tolerance, e.g. 1e-3) or place circle targets "
            'freely ({"shape": "circle", "radius": r, "place": "free", "radius_tolerance": d}: the catalog\'s model)')


# -- the job ------------------------------------------------------------------------------------

def grid_designs(spec: DesignSpec) -> list[tuple[int, list[Any]]]:
    values = [a.points() for a in spec.axes]
    return [(i, list(point_at(None, i, values))) for i in range(spec.design_count)]  # type: ignore[arg-type]


def tasks(spec: DesignSpec, designs: list[tuple[int, list[Any]]], prefix: str = "") -> list[Any]:
    """The tasks of some designs: the fixed-pose (design, target) pairs in chunks (design-major,
    chunk_size of their count), one task per design for its free targets (its catalog computed
    once), and one self-intersection count per distinct finger form (K <= 16)."""
    from .runner import Task
    from .sweep import chunk_size

    text = spec.model_dump_json()
    targets = spec.target_list()
    free = [t for t, x in enumerate(targets) if is_free(x)]
    fixed = [t for t, x in enumerate(targets) if not is_free(x)]
    pairs = [(d, values, t) for d, values in designs for t in fixed]
    out = []
    step = chunk_size(len(pairs)) if pairs else 1
    for lo in range(0, len(pairs), step):
        work: list[list[Any]] = []
        for d, values, t in pairs[lo:lo + step]:
            if work and work[-1][0] == d:
                work[-1][2].append(t)
            else:
                work.append([d, values, [t]])
        out.append(Task(f"{prefix}e-{lo:08d}", evaluate_task, (text, work), min(step, len(pairs) - lo)))
    if free:
        out += [Task(f"{prefix}f-{d:08d}", evaluate_task, (text, [[d, values, free]]), len(free))
                for d, values in designs]
    base = spec.base()
    shapes: dict[str, str] = {}
    for _d, values in designs:
        try:
            hand = design_hand(design_problem(base, list(spec.axes), values))
        except ValueError:  # FieldPathError too
            continue  # the design's rows say why
        for finger in hand.fingers:
            if finger.phalanges <= SELF_INTERSECTION_MAX_K:
                shape = finger_shape(finger)
                shapes.setdefault(shape_key(shape), json.dumps(shape, sort_keys=True))
    out += [Task(f"s-{key}", self_intersection_task, (shape,), 0) for key, shape in sorted(shapes.items())]
    return out


def split(parts: list[list[dict[str, Any]]]) -> tuple[list[dict[str, Any]], dict[str, float]]:
    """Evaluation rows (by design, then target) and the self-intersection fractions of the parts."""
    evaluations = sorted((r for p in parts for r in p if "target" in r), key=lambda r: (r["design"], r["target"]))
    fractions = {r["shape"]: r["self_intersecting"] for p in parts for r in p if "shape" in r}
    return evaluations, fractions


def evaluations_path(output: str | Path) -> Path:
    """Where the evaluations table goes beside the designs table: ``OUT.evaluations.EXT``."""
    p = Path(output)
    return p.with_name(f"{p.stem}.evaluations{p.suffix}")


def run_grid(spec: DesignSpec, output: str, **kw: Any):
    """Score every design of a grid on every target and write the designs table to ``output``
    and the evaluations table beside it (:func:`evaluations_path`); planner.batch.runner.run_job
    options. The entry point is :func:`planner.batch.design_job.run_design`."""
    from .runner import run_job

    designs = grid_designs(spec)
    notes: list[str] = []

    def merge(parts: list[list[dict[str, Any]]]) -> list[dict[str, Any]]:
        evaluations, fractions = split(parts)
        notes.extend(write_evaluations(spec, output, evaluations))
        return design_rows(spec, designs, evaluations, fractions)

    summary = run_job("design", spec.model_dump(mode="json"), tasks(spec, designs), output, merge=merge,
                      unit="evaluations", label=design_label, **kw)
    summary.notes = notes
    return summary


def write_evaluations(spec: DesignSpec, output: str, evaluations: list[dict[str, Any]]) -> list[str]:
    """The evaluations table beside the designs table, in its format; the summary's notes (where
    it is, and the regime note when it applies)."""
    from .runner import _format, _write_rows

    path = evaluations_path(output)
    _write_rows(path, evaluations, _format(output))
    note = regime_note(spec, evaluations)
    return [f"evaluations: {path}", *([note] if note else [])]


def design_label(row: dict[str, Any]) -> str:
    if row.get("error"):
        return "error"
    return "on the Pareto front" if row["pareto"] else "dominated"
