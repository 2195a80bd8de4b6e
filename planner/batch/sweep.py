"""Sweeps (docs/contract.md, batch work): one base problem planned at every point of a grid over its fields.

A sweep file::

    {"problem": {problem} | "bundled-name",
     "axes": [{"field": "hand.fingers.0.rho", "values": [1.5, 2.0]},
              {"field": "object.center.0", "linspace": [start, stop, num]}, ...],
     "options": {overrides of the problem's options}}

The grid is the Cartesian product of the axes, the first axis outermost (:func:`grid`). A field
is a dotted path into the problem JSON: integers index lists, ``*`` stands for every element
(``hand.fingers.*.omega``); a field whose value is a list (``object.center``) takes list values.
Every point is one row (:func:`run_point`): one column per axis (named by its field path; list
values nested), ``status``, ``method``, ``wall_time``, ``margin``, ``epsilon_l1``,
``extended_phalanges``, ``grasp`` (the first grasp's controls and forces) and ``error`` (the validation
message when the point is not a valid problem: a row, never a crash). Rows carry their grid
index ``point`` and are returned in grid order; everything but ``wall_time`` is deterministic.

No web code here; :mod:`planner.batch.runner` runs the points in chunks, locally or on Dask.
"""

from __future__ import annotations

import copy
import itertools
import math
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, model_validator

from ..model.messages import KnownFields
from ..model.schema import format_validation_error, shown

#: the largest grid a sweep may have (README "Limits")
MAX_POINTS = 1_000_000
MAX_AXES = 8


class Axis(KnownFields):
    model_config = ConfigDict(extra="forbid", frozen=True)

    field: str = Field(min_length=1, max_length=200, description="dotted path: integers index lists, * every element")
    values: list[Any] | None = Field(default=None, min_length=1, description="the values, in order")
    linspace: tuple[float, float, int] | None = Field(default=None, description="[start, stop, num], num >= 1")

    @model_validator(mode="after")
    def _one_source(self) -> Axis:
        if (self.values is None) == (self.linspace is None):
            raise ValueError(f"axis {self.field!r}: give exactly one of values and linspace")
        if self.linspace is not None:
            start, stop, num = self.linspace
            if not (math.isfinite(start) and math.isfinite(stop)) or num < 1:
                raise ValueError(f"axis {self.field!r}: linspace needs finite start, stop and num >= 1")
        parts = self.field.split(".")
        if any(p == "" for p in parts):
            raise ValueError(f"axis field {self.field!r}: empty path component")
        return self

    @property
    def count(self) -> int:
        """How many points (without making them: a huge ``num`` is refused, not allocated)."""
        return len(self.values) if self.values is not None else int(self.linspace[2])  # type: ignore[index]

    def points(self) -> list[Any]:
        if self.values is not None:
            return list(self.values)
        start, stop, num = self.linspace  # type: ignore[misc]
        return [float(x) for x in np.linspace(start, stop, int(num))]


def size_limit(info: ValidationInfo, key: str, default: int, name: str) -> tuple[int, str]:
    """The size limit that applies to a spec being validated, and how to name it: a server's
    (validation context ``{key: (limit, "SETTING")}``, never above ``default``), else
    ``default`` itself: ``(limit, "this server's limit of N (SETTING)")``."""
    given = (info.context or {}).get(key)
    if given is not None and given[0] < default:
        return given[0], f"this server's limit of {given[0]} ({given[1]})"
    return default, f"the limit of {default} ({name})"


class SweepSpec(KnownFields):
    model_config = ConfigDict(extra="forbid", frozen=True)

    problem: dict[str, Any] | str = Field(description="a problem object or a bundled problem name")
    axes: list[Axis] = Field(min_length=1, max_length=MAX_AXES)
    options: dict[str, Any] = Field(default_factory=dict, description="overrides of the problem's options")

    @model_validator(mode="after")
    def _size(self, info: ValidationInfo) -> SweepSpec:
        n = self.size
        limit, name = size_limit(info, "max_points", MAX_POINTS, "planner.batch.sweep.MAX_POINTS")
        if n > limit:
            raise ValueError(f"axes: the grid has {n} points, more than {name}")
        return self

    @property
    def size(self) -> int:
        return math.prod(a.count for a in self.axes)

    def base(self) -> dict[str, Any]:
        """The base problem with the sweep's option overrides."""
        return base_problem(self.problem, self.options)


def base_problem(problem: dict[str, Any] | str, options: dict[str, Any]) -> dict[str, Any]:
    """A spec's base problem (an object, or a bundled name: ``ValueError`` ``problem: ...`` when
    there is none) without its ``expected`` answer, with ``options`` over its own options."""
    if isinstance(problem, str):
        import problems

        try:
            data = problems.load(problem)
        except KeyError:
            raise ValueError(f"problem: no bundled problem named {shown(problem)} "
                             f"(one of {', '.join(problems.names())})") from None
    else:
        data = copy.deepcopy(problem)
    data.pop("expected", None)
    own = data.get("options") or {}
    if not isinstance(own, dict):
        raise ValueError(f"problem.options: an object of options (got {type(own).__name__})")
    data["options"] = {**own, **options}
    return data


def parse_sweep(data: SweepSpec | dict[str, Any]) -> SweepSpec:
    return data if isinstance(data, SweepSpec) else SweepSpec.model_validate(data)


def grid(spec: SweepSpec) -> list[tuple[Any, ...]]:
    """Every grid point (one value per axis), the first axis outermost."""
    return list(itertools.product(*(a.points() for a in spec.axes)))


def point_at(spec: SweepSpec, index: int, values: list[list[Any]] | None = None) -> tuple[Any, ...]:
    """The grid point of a given index (the first axis outermost), without building the grid
    (``values``: the axes' points, when the caller has them)."""
    values = values if values is not None else [a.points() for a in spec.axes]
    out = []
    for vals in reversed(values):
        index, i = divmod(index, len(vals))
        out.append(vals[i])
    return tuple(reversed(out))


class FieldPathError(ValueError):
    """A field path that does not exist in the problem."""


#: (parent path, key) of the optional objects of the schema an axis may set a field inside of
#: when the problem leaves them out: a sweep over object.free.center frees a fixed problem
OPTIONAL_OBJECTS = {("object", "free"), ("", "options")}


def set_field(data: Any, path: str, value: Any) -> None:
    """Set ``path`` (dotted; integers index lists, ``*`` every element) in ``data`` in place."""
    parts = path.split(".")

    def walk(node: Any, i: int, where: str) -> None:
        key = parts[i]
        last = i == len(parts) - 1
        if key == "*":
            if not isinstance(node, list):
                raise FieldPathError(f"{where or '(root)'}: '*' needs a list")
            targets = range(len(node))
        elif isinstance(node, list):
            try:
                k = int(key)
            except ValueError:
                raise FieldPathError(f"{where or '(root)'}: {shown(key)} is not a list index") from None
            if not -len(node) <= k < len(node):
                raise FieldPathError(f"{where or '(root)'}: index {k} is out of range (length {len(node)})")
            targets = [k]
        elif isinstance(node, dict):
            if not last and key not in node and (where, key) in OPTIONAL_OBJECTS:
                node[key] = {}  # an optional object of the schema (object.free) is made when an axis sets inside it
            if not last and key not in node:
                raise FieldPathError(f"{where + '.' if where else ''}{key}: no such field")
            targets = [key]  # type: ignore[assignment]
        else:
            raise FieldPathError(f"{where or '(root)'}: cannot go into a {type(node).__name__}")
        for t in targets:
            here = f"{where}.{t}" if where else str(t)
            if last:
                node[t] = copy.deepcopy(value)
            else:
                walk(node[t], i + 1, here)

    walk(data, 0, "")


class PointError(ValueError):
    """A grid no point of which can be a problem: the message is ``axes.N.field: rule`` (the axis
    that makes it so) or ``problem.<field>: rule``."""


#: validation errors that no axis value mends: a field the schema does not have, one it needs
STRUCTURAL = frozenset({"extra_forbidden", "missing"})


def check_ends(base: dict[str, Any], axes: list[Axis], *, prefix: str = "axes", problem: str = "problem",
               validate: Any = None) -> list[Any]:
    """The grid's first and last points made and validated (``validate``, default a
    :class:`~planner.model.schema.Problem`): those that are problems are returned. Raises
    :class:`PointError` only for what no grid point can survive (docs/contract.md, sweeps): an axis
    whose path leads to no field at both ends (``axes.N.field``: an index out of range, a path into
    a number), a field the schema does not have at an axis's path at both ends (``axes.N.field``,
    with the nearest field's name), or a field missing or unknown where no axis reaches
    (``problem.<field>``). Any other invalid point, wherever it lies in the grid, is a row with its
    error (:func:`run_point`). ``prefix`` and ``problem`` name the spec's fields in the message."""
    from ..model.schema import Problem

    validate = validate or Problem.model_validate
    out, found = [], []  # found: per end, {(kind, axis index): message}
    for end in (0, -1):
        data, here, where = copy.deepcopy(base), {}, 0
        try:
            for i, axis in enumerate(axes):
                where = i
                set_field(data, axis.field, axis.points()[end])
            out.append(validate(data))
        except FieldPathError as exc:
            here[("field", where)] = str(exc)
        except ValidationError as exc:
            for kind, i, msg in reversed(_structural(axes, exc, end, problem)):
                here[(kind, i)] = msg
        found.append(here)
    for key, msg in found[0].items():
        if key[0] == "problem":
            raise PointError(msg)
        if key in found[1]:  # at both ends: at every point an axis's value leaves the path alone
            raise PointError(f"{prefix}.{key[1]}.field: {msg}")
    for key, msg in found[1].items():
        if key[0] == "problem":
            raise PointError(msg)
    why = _objective_refused(base, axes)
    if why is not None:
        raise PointError(why)
    return out


def _objective_refused(base: dict[str, Any], axes: list[Axis]) -> str | None:
    """A method that does not optimise the objective (the registry's list: neither depends on
    the hand, the object or other options), when no axis sets either: no grid point survives."""
    from ..model.methods import AUTO, method_info, method_names

    if any(str(a.field).split(".")[0] == "options" for a in axes):
        return None
    options = base.get("options")
    if not isinstance(options, dict):
        return None
    method, objective = options.get("method", AUTO), options.get("objective")
    if method == AUTO or method not in method_names() or not isinstance(objective, str):
        return None
    info = method_info(method)
    if objective in info.objectives:
        return None
    return f"problem.options.method: {info.supports(objective, False, False)}, at every point of the grid"


def _structural(axes: list[Axis], exc: ValidationError, end: int, problem: str) -> list[tuple]:
    """The errors of a point that no axis value mends: ``("field", N, message)`` for an unknown
    field at axis N's own path, ``("problem", None, message)`` for a field missing or unknown where
    no axis reaches (a field beside an axis's, or above it, may depend on its value)."""
    point = "first" if end == 0 else "last"
    out: list[tuple] = []
    for e, line in zip(exc.errors(), format_validation_error(exc).split("\n"), strict=False):
        if e["type"] not in STRUCTURAL:
            continue
        loc, _, msg = line.partition(": ")
        if e["type"] == "extra_forbidden":
            msg += did_you_mean(loc.rsplit(".", 1)[-1])
        own = [i for i, a in enumerate(axes) if _matches(a.field.split("."), loc.split("."))]
        if own and e["type"] == "extra_forbidden":
            out.append(("field", own[0], f"{axes[own[0]].field} at the grid's {point} point: {msg}"))
        elif not any(_reaches(a.field.split("."), loc.split(".")) for a in axes):
            out.append(("problem", None, f"{problem}.{loc}: {msg} (at every grid point)"))
    return out


def _matches(pattern: list[str], parts: list[str]) -> bool:
    return len(pattern) == len(parts) and all(p in ("*", q) for p, q in zip(pattern, parts, strict=True))


def _reaches(axis: list[str], loc: list[str]) -> bool:
    """Whether an axis's value may decide the validity at ``loc``: ``loc`` lies in the object the
    axis sets a field of (or in that field), or is above it."""
    parent = axis[:-1]
    return _matches(parent, loc[:len(parent)]) if len(loc) >= len(parent) else _matches(loc, axis[:len(loc)])


def did_you_mean(name: str) -> str:
    """``" (did you mean 'rho'?)"`` when ``name`` is close to a field of the problem schema."""
    import difflib

    from ..model import schema

    fields = sorted({f for m in vars(schema).values() if isinstance(m, type) and issubclass(m, BaseModel)
                     for f in getattr(m, "model_fields", {})})
    close = difflib.get_close_matches(name, fields, n=1, cutoff=0.75)
    return f" (did you mean {close[0]!r}?)" if close else ""


def axis_option_values(axes: list[Any], key: str) -> list[float]:
    """The values of option ``key`` the axes may set (``options.<key>`` itself: its values, or the
    ends of its linspace or range, where the extremes are; or ``options`` whole: a dict without
    the key has the default), without making a linspace's points."""
    from ..model.schema import Options

    out: list[float] = []
    default = Options.model_fields[key].default
    for axis in axes:
        if axis.field == f"options.{key}":
            ends = getattr(axis, "linspace", None) or getattr(axis, "range", None)
            values = list(ends[:2]) if ends is not None else axis.values or []
        elif axis.field == "options":
            values = [v.get(key, default) for v in getattr(axis, "values", None) or [] if isinstance(v, dict)]
        else:
            continue
        out += [float(v) for v in values if isinstance(v, (int, float)) and math.isfinite(v)]
    return out


def axis_time_limits(axes: list[Any]) -> list[float]:
    """The time limits the axes may set: a budget takes the longest for every point."""
    return axis_option_values(axes, "time_limit")


def longest_time_limit(base: dict[str, Any], ends: list[Any], axes: list[Any]) -> float:
    """The longest time limit a grid point plans with (a job's budget counts it for every point):
    the axes' own, the grid's ends' (those that are problems: :func:`check_ends`), and when neither
    end is one, the base problem's (its default when it has none that is valid; an invalid point
    is an error row and plans nothing)."""
    from ..model.schema import Options

    limits = [p.options.time_limit for p in ends] + axis_time_limits(axes)
    if not ends:
        try:
            limits.append(Options.model_validate({"time_limit": (base.get("options") or {}).get(
                "time_limit", Options.model_fields["time_limit"].default)}).time_limit)
        except ValidationError:
            limits.append(Options.model_fields["time_limit"].default)
    return max(limits)


def _cell(value: Any) -> Any:
    """A value as a row cell: lists and objects stay nested (planner.batch.runner writes them as JSON
    text where a format has no nesting)."""
    return copy.deepcopy(value) if isinstance(value, (list, dict)) else value


def result_cells(result: Any, free: bool = False) -> dict[str, Any]:
    """A plan result's cells of a row (docs/contract.md, batch work): ``status``, ``method``,
    ``wall_time``, and of its first grasp ``margin``, ``epsilon_l1``, ``extended_phalanges`` and
    ``grasp`` (its controls and forces, nested); ``free``: also ``pose_distance`` and
    ``found_object`` (the object where the grasp holds it; null without a grasp)."""
    cells: dict[str, Any] = {"status": str(result.status), "method": result.method, "wall_time": result.wall_time,
                             "margin": None, "epsilon_l1": None, "extended_phalanges": None, "grasp": None}
    if result.grasps:
        g = result.grasps[0]
        cells["margin"] = g.margin
        cells["epsilon_l1"] = g.quality.get("epsilon_l1")
        cells["extended_phalanges"] = g.phalanges
        gd = g.to_dict()
        cells["grasp"] = {"fingers": [{k: f[k] for k in ("name", "u", "v", "alpha", "tangential")}
                                      for f in gd["fingers"]]}
        if free:
            cells["pose_distance"] = gd["pose_distance"]
            cells["found_object"] = gd["object"]
    elif free:
        cells.update(FREE_EMPTY)
    return cells


EMPTY = {"status": None, "method": None, "wall_time": None, "margin": None, "epsilon_l1": None,
         "extended_phalanges": None, "grasp": None, "error": None}


def run_point(spec: SweepSpec, index: int, base: dict[str, Any] | None = None,
              axis_values: list[list[Any]] | None = None, cancel: Any = None) -> dict[str, Any]:
    """One grid point planned: its row (docs/contract.md, batch work). ``cancel()`` True stops its search as
    the time limit would, and then :class:`Cancelled` is raised (a cut-short row is no row)."""
    from ..solve.plan import plan

    values = point_at(spec, index, axis_values)
    row: dict[str, Any] = {"point": index}
    for axis, v in zip(spec.axes, values, strict=True):
        row[axis.field] = _cell(v)
    row.update(EMPTY)
    data = copy.deepcopy(base if base is not None else spec.base())
    free = touches_free(spec, data)
    if free:
        row.update(FREE_EMPTY)
    try:
        for axis, v in zip(spec.axes, values, strict=True):
            set_field(data, axis.field, v)
        result = plan(batch_point(data), cancel=cancel)
    except FieldPathError as exc:
        row["error"] = str(exc)
        return row
    except ValidationError as exc:
        row["error"] = format_validation_error(exc)
        return row
    if cancel is not None and cancel():
        raise Cancelled(f"cancelled at point {index}")
    row.update(result_cells(result, free))
    return row


def batch_point(data: dict[str, Any]) -> dict[str, Any]:
    """A problem (JSON) as a sweep's or a design's point plans it: without the near miss unless
    its options ask for it (docs/contract.md, near miss: on for a single plan, off in batch work)."""
    opts = data.get("options")
    if isinstance(opts, dict) and "near_miss" in opts:
        return data
    return {**data, "options": {**(opts if isinstance(opts, dict) else {}), "near_miss": False}}



#: the columns of a sweep that touches object.free (docs/contract.md, free pose), empty
FREE_EMPTY = {"pose_distance": None, "found_object": None}


def touches_free(spec: Any, base: dict[str, Any]) -> bool:
    """Whether a sweep's base problem or its axes touch ``object.free``: its rows then have
    the columns ``pose_distance`` and ``found_object``."""
    obj = base.get("object")
    return (isinstance(obj, dict) and obj.get("free") is not None) or any(
        a.field == "object" or a.field.startswith("object.free") for a in spec.axes)


def run_points(spec_json: str, start: int, stop: int, cancel: Any = None) -> list[dict[str, Any]]:
    """Rows of the points ``start .. stop - 1`` (a chunk; ``cancel()`` True stops it early, and
    then the chunk raises :class:`Cancelled` so that nothing partial is recorded)."""
    spec = SweepSpec.model_validate_json(spec_json)
    base = spec.base()
    axis_values = [a.points() for a in spec.axes]
    rows = []
    for i in range(start, stop):
        if cancel is not None and cancel():
            raise Cancelled(f"cancelled at point {i}")
        rows.append(run_point(spec, i, base, axis_values, cancel))
    return rows


class Cancelled(RuntimeError):
    """A task saw the job's cancellation flag."""


COLUMNS = ("point", "status", "method", "wall_time", "margin", "epsilon_l1", "extended_phalanges", "grasp", "error")


def chunk_size(n: int) -> int:
    """Points per task: about 64 tasks, 1..100 points each (fixed by the grid alone, so that a
    resumed job has the same tasks whatever the number of workers)."""
    return max(1, min(100, math.ceil(n / 64)))


def tasks(spec: SweepSpec) -> list[Any]:
    from .runner import Task

    n = spec.size
    step = chunk_size(n)
    text = spec.model_dump_json()
    return [Task(f"{lo:08d}", run_points, (text, lo, min(n, lo + step)), min(n, lo + step) - lo)
            for lo in range(0, n, step)]


def merge(parts: list[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    rows = [r for p in parts for r in p]
    rows.sort(key=lambda r: r["point"])
    return rows


def run_sweep(spec: SweepSpec | dict[str, Any], output: str, **kw: Any):
    """Plan every grid point of a sweep and write the table (planner.batch.runner.run_job options)."""
    from .runner import run_job

    spec = parse_sweep(spec)
    check_ends(spec.base(), spec.axes)  # a missing bundled problem or a path to nowhere fails here, before any cluster
    return run_job("sweep", spec.model_dump(mode="json"), tasks(spec), output, merge=merge, unit="point", **kw)
