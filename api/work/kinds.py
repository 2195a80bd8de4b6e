"""The job kinds: one :class:`JobKind` each in :data:`KINDS`, all that differs between a plan, a
sweep and a catalog job (its spec's validation, its tasks, its progress unit, its result type).
A new kind is one new entry; the request models' ``kind`` and ``unit`` fields come from here."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from pydantic import ConfigDict, Field, model_validator

from planner.batch import runner as batch
from planner.batch.sweep import PointError, SweepSpec, check_ends, longest_time_limit
from planner.model.schema import MAX_COORDINATE, Finger, KnownFields, Problem, error_text, shown

if TYPE_CHECKING:
    from ..core.config import Settings

Rows = list[dict[str, Any]]


class SpecError(ValueError):
    """A spec the server cannot run (a server limit, a field path that leads nowhere): 422. The
    message is ``spec.field.path: rule``."""


@dataclass(frozen=True)
class Work:
    """What a job's spec becomes: its tasks and how their rows merge (into a table, or into the
    plan result)."""

    tasks: list[batch.Task]
    merge: Callable[[list[Rows]], Any]

    @property
    def total(self) -> int:
        """What progress counts to (each task counts its weight)."""
        return sum(t.weight for t in self.tasks)


@dataclass(frozen=True)
class JobKind:
    """One kind of job."""

    name: str
    #: the spec checked by its model (ValidationError) and the server's limits (SpecError), as stored (JSON)
    validate: Callable[[dict[str, Any], Settings], dict[str, Any]]
    #: the tasks of a validated spec; the same spec always gives the same tasks, so that a resumed
    #: job recognises its saved parts
    work: Callable[[dict[str, Any]], Work]
    #: what progress counts
    unit: str
    #: the result: a table of rows (JSON lines, Parquet, an SVG map), or else one plan result (JSON)
    table: bool
    #: the OpenAPI example of ``POST /v1/jobs``: {"summary", "spec"}
    example: dict[str, Any]
    #: the title of the result's picture, from the spec (default: the kind and the job's id)
    title: Callable[[dict[str, Any]], str] | None = None
    #: more arguments of the picture (planner.draw.render_batch.table_svg), from the spec
    picture: Callable[[dict[str, Any]], dict[str, Any]] | None = None
    #: whether a task's weight counts plans (each up to MAX_TIME_LIMIT_S: the task's timeout grows with
    #: them, api.work.jobs) rather than a catalog's configurations
    plans: bool = True
    #: a result of several tables stored one after the other: for a spec and the stored row count,
    #: each table's name -> (first row, rows), the first the default; None: one table
    tables: Callable[[dict[str, Any], int], dict[str, tuple[int, int]]] | None = None

    def sections(self, spec: dict[str, Any] | None, rows: int) -> dict[str, tuple[int, int]]:
        """The result's tables: name -> (first row, rows); one table is ``{"rows": (0, rows)}``."""
        if self.tables is None or spec is None:
            return {"rows": (0, rows)}
        return self.tables(spec, rows)


class CatalogSpec(KnownFields):
    """The spec of a catalog job."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    finger: Finger
    phalanges: int | None = Field(default=None, ge=1, description=(
        "K: the catalog of every circle a K-phalanx finger grasps; the finger's own phalanges when left out, and "
        "the same as it when given"))

    @model_validator(mode="after")
    def _one_k_and_circles_in_range(self) -> CatalogSpec:
        """One K (planner.solve.catalog.catalog_k); the catalog's circles lie within the finger's reach
        of its base: they must be problems (coordinates within +-1e9), or every task would fail."""
        from planner.solve import catalog

        self.phalanges = catalog.catalog_k(self.finger, self.phalanges)
        reach = catalog.finger_size(self.finger, self.phalanges)
        if max(map(abs, self.finger.base)) + 2 * reach > MAX_COORDINATE:
            raise ValueError(f"finger.base: the finger reaches {reach:g} from its base, so its circles would lie "
                             f"beyond +-{MAX_COORDINATE:g}: move the base nearer the origin")
        return self


def _within_budget(seconds: float, field: str, cost: str, remedy: str, settings: Settings) -> None:
    """The one budget rule of every job kind: its estimated solve time, ``seconds`` (``cost``
    says how it was estimated), within ``GRASP_PLANNER_MAX_JOB_SECONDS``, else a 422 on ``field``."""
    if seconds > settings.max_job_seconds:
        raise SpecError(f"{field}: {cost} {seconds:g} s of solving, more than this server's limit of "
                        f"{settings.max_job_seconds:g} s (GRASP_PLANNER_MAX_JOB_SECONDS): {remedy}")


def _plans_within_budget(points: int, time_limit: float, settings: Settings) -> None:
    """A job of ``points`` plans, each ``time_limit`` seconds at worst."""
    _within_budget(points * time_limit, "spec.options.time_limit", f"{points} plan(s) x {time_limit:g} s are up to",
                   "fewer points or a shorter time limit", settings)


def _catalog_seconds(finger: Finger, k: int, settings: Settings, field: str = "spec.phalanges") -> float:
    """A catalog's estimated CPU seconds (:func:`planner.batch.catalog.cost`), once its largest
    task's estimated memory is found within a job worker's cap (``GRASP_PLANNER_JOB_MEMORY_MB``),
    else a 422 on ``field``."""
    from planner.batch.catalog import cost

    c = cost(finger, k)
    mib = c.task_bytes / 2**20
    if mib > settings.job_memory_mb:
        raise SpecError(f"{field}: the catalog of K = {k} ({c.configurations:,} configurations in {c.tasks} tasks): "
                        f"its largest task needs an estimated {mib:,.0f} MiB, more than this server's "
                        f"{settings.job_memory_mb} MiB per job worker (GRASP_PLANNER_JOB_MEMORY_MB): a smaller K")
    return round(c.seconds, 1)


def _catalog_within_budget(finger: Finger, k: int, settings: Settings) -> None:
    seconds = _catalog_seconds(finger, k, settings)
    _within_budget(seconds, "spec.phalanges", f"the catalog of K = {k} is an estimated", "a smaller K", settings)


def _plan_spec(spec: dict[str, Any], settings: Settings) -> dict[str, Any]:
    problem = Problem.model_validate(spec)
    _plans_within_budget(1, problem.options.time_limit + problem.options.extra_seconds, settings)
    return problem.model_dump(mode="json")


def _plan_work(spec: dict[str, Any]) -> Work:
    from .tasks import plan_job_task  # the worker module (it imports the request models: not at the top)

    return Work([batch.Task("plan", plan_job_task, (spec,))], lambda parts: parts[0][0])


def _sweep_spec(spec: dict[str, Any], settings: Settings) -> dict[str, Any]:
    sweep = SweepSpec.model_validate(spec, context={
        "max_points": (settings.max_sweep_points, "GRASP_PLANNER_MAX_SWEEP_POINTS")})
    try:
        base = sweep.base()
    except ValueError as exc:
        raise SpecError(f"spec.{error_text(exc)}") from None
    try:
        ends = check_ends(base, sweep.axes)  # refuses only what no grid point survives: the others are rows
    except PointError as exc:
        raise SpecError(f"spec.{error_text(exc)}") from None
    _plans_within_budget(sweep.size, longest_time_limit(base, ends, sweep.axes), settings)
    return sweep.model_dump(mode="json")


def _sweep_work(spec: dict[str, Any]) -> Work:
    from planner.batch import sweep

    return Work(sweep.tasks(sweep.parse_sweep(spec)), sweep.merge)


def _catalog_spec(spec: dict[str, Any], settings: Settings) -> dict[str, Any]:
    cat = CatalogSpec.model_validate(spec)
    if (cat.phalanges or 0) > settings.max_catalog_k:
        raise SpecError(f"spec.phalanges: K = {cat.phalanges} is more than this server's limit of "
                        f"{settings.max_catalog_k} (GRASP_PLANNER_MAX_CATALOG_K)")
    _catalog_within_budget(cat.finger, int(cat.phalanges or 0), settings)
    return cat.model_dump(mode="json")


def _catalog_work(spec: dict[str, Any]) -> Work:
    from planner.batch.catalog import tasks
    from planner.solve.catalog import finger_size, merge

    finger = Finger.model_validate(spec["finger"])
    k = int(spec["phalanges"])
    size = finger_size(finger, k)
    return Work(tasks(finger, k), lambda parts: merge(parts, size))


def _design_spec(spec: dict[str, Any] | str, settings: Settings) -> dict[str, Any]:
    import problems
    from planner.batch.design import MAX_FREE_CANDIDATES, DesignSpec, check, is_free

    if isinstance(spec, str):  # a bundled design by name
        try:
            spec = problems.load_design(spec)
        except KeyError:
            raise SpecError(f"spec: no bundled design named {shown(spec)} (one of "
                            f"{', '.join(problems.design_names())})") from None
    design = DesignSpec.model_validate(spec, context={
        "max_evaluations": (settings.max_design_evaluations, "GRASP_PLANNER_MAX_DESIGN_EVALUATIONS")})
    if design.search is not None:
        raise SpecError("spec.search: the service runs a design's grid; a search (Optuna's rounds of trials, each "
                        "asked after the previous round is told) runs with the CLI, `grasp-planner design`")
    try:
        ends = check(design, settings.max_catalog_k)
    except ValueError as exc:
        raise SpecError(f"spec.{error_text(exc)}") from None
    limit = longest_time_limit(design.base(), ends, list(design.axes))
    # a free target with min_epsilon > 0 plans up to MAX_FREE_CANDIDATES catalog circles
    free = sum(1 for t in design.target_list() if is_free(t))
    plans = design.design_count * (design.target_count - free
                                   + free * (MAX_FREE_CANDIDATES if design.min_epsilon > 0 else 1))
    catalogs = _design_catalogs(design, settings) if free else 0.0
    if not catalogs:
        _plans_within_budget(plans, limit, settings)
    else:  # each design with free targets computes its finger's catalog first
        _within_budget(plans * limit + catalogs, "spec.options.time_limit",
                       f"{plans} plan(s) x {limit:g} s and the designs' catalogs ({catalogs:g} s estimated) "
                       "are up to", "fewer designs or targets, a shorter time limit or smaller fingers", settings)
    return design.model_dump(mode="json")


def _design_catalogs(design: Any, settings: Settings) -> float:
    """The estimated CPU seconds of the catalogs of a grid's designs (one per design with free
    targets, :func:`_catalog_seconds`; a design that cannot be built has none: its rows say why)."""
    from planner.batch.design import design_hand, design_problem, grid_designs

    base, axes = design.base(), list(design.axes)
    seconds: dict[str, float] = {}
    total = 0.0
    for _d, values in grid_designs(design):
        try:
            finger = design_hand(design_problem(base, axes, values)).fingers[0]
        except ValueError:
            continue
        key = finger.model_dump_json(exclude={"name"})
        if key not in seconds:
            seconds[key] = _catalog_seconds(finger, finger.phalanges, settings, "spec.axes")
        total += seconds[key]
    return round(total, 1)


def _design_work(spec: dict[str, Any]) -> Work:
    from planner.batch import design

    d = design.parse_design(spec)
    designs = design.grid_designs(d)

    def merge(parts: list[Rows]) -> Rows:
        evaluations, fractions = design.split(parts)
        return design.design_rows(d, designs, evaluations, fractions) + evaluations

    return Work(design.tasks(d, designs), merge)


def _design_tables(spec: dict[str, Any], rows: int) -> dict[str, tuple[int, int]]:
    from planner.batch.design import parse_design

    n = parse_design(spec).design_count
    return {"designs": (0, n), "evaluations": (n, rows - n)}


def _problem_name(problem: Any) -> str:
    return shown(problem if isinstance(problem, str) else str((problem or {}).get("name") or "problem"))


def _sweep_title(spec: dict[str, Any]) -> str:
    return f"sweep of {_problem_name(spec.get('problem'))}"


def _catalog_title(spec: dict[str, Any]) -> str:
    f = spec["finger"]
    return f"catalog of finger {shown(f['name'])} (rho {f['rho']:g}, omega {f['omega']:.4g})"


def _design_title(spec: dict[str, Any]) -> str:
    return f"design on {_problem_name(spec.get('problem'))}"


_OMEGA = 2.0943951023931953  # 2 pi / 3
_FINGER = {"name": "f", "rho": 2.0, "omega": _OMEGA}

KINDS: dict[str, JobKind] = {k.name: k for k in (
    JobKind("plan", _plan_spec, _plan_work, unit="solve", table=False, example={
        "summary": "a plan as a job", "spec": {
            "hand": {"fingers": [{**_FINGER, "phalanges": 3}]},
            "object": {"shape": "circle", "center": [-0.09622504486493764, 0.6666666666666666],
                       "radius": 0.19245008972987526}}}),
    JobKind("sweep", _sweep_spec, _sweep_work, unit="points", table=True, title=_sweep_title, example={
        "summary": "a 5 x 5 sweep of the primary circle's centre", "spec": {
            "problem": "primary_2pi3_rho2", "axes": [{"field": "object.center.0", "linspace": [-0.1, 0.1, 5]},
                                                     {"field": "object.center.1", "linspace": [0.5, 0.7, 5]}]}}),
    JobKind("catalog", _catalog_spec, _catalog_work, unit="configurations", table=True, title=_catalog_title,
            plans=False,
            picture=lambda spec: {"base": tuple(spec["finger"]["base"][:2])}, example={
        "summary": "every circle a K = 5 finger (rho 2, omega 2 pi / 3) grasps",
        "spec": {"finger": {**_FINGER, "phalanges": 5}, "phalanges": 5}}),
    JobKind("design", _design_spec, _design_work, unit="evaluations", table=True, tables=_design_tables,
            title=_design_title, example={
        "summary": "4 one-finger designs (rho x K) scored on 6 freely placed circle radii",
        "spec": {"problem": {"hand": {"fingers": [{**_FINGER, "phalanges": 5}]},
                             "object": {"shape": "circle", "center": [0.0, 1.0], "radius": 0.1}},
                 "axes": [{"field": "hand.fingers.0.rho", "values": [1.5, 2.0]},
                          {"field": "hand.fingers.0.phalanges", "values": [4, 5]}],
                 "targets": {"object": {"shape": "circle", "radius": 0.1, "place": "free",
                                        "radius_tolerance": 0.01},
                             "axes": [{"field": "radius", "linspace": [0.05, 0.3, 6]}]}}}),
)}
#: the kinds' names and their progress units (the request and response models' Literal types)
NAMES = tuple(KINDS)
#: (``tasks``: a catalog's unit before its tasks counted their configurations, still in stored records)
UNITS = tuple(dict.fromkeys([*(k.unit for k in KINDS.values()), "tasks"]))


def job_kind(name: str) -> JobKind:
    try:
        return KINDS[name]
    except KeyError:
        raise SpecError(f"kind: unknown job kind {shown(name)}; one of {', '.join(NAMES)}") from None
