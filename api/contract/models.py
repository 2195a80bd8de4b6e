"""Request and response models of the HTTP API (shared by :mod:`api.web.app` and :mod:`api.client`).

Problems, fingers and grasps are :mod:`planner.model.schema`'s own models, so the API accepts exactly
what the library and the problem files accept (docs/contract.md). The response models mirror the
``to_dict()`` of :class:`planner.check.result.PlanResult` and :class:`planner.check.verify.Report` and the
dictionaries of :mod:`planner.theory`.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from planner.model.schema import (
    MAX_COORDINATE,
    MAX_NAME_LENGTH,
    MAX_STAGES,
    Bit,
    Control,
    Coordinate,
    Finger,
    Finite,
    Force,
    GraspSpec,
    JsonNumbers,
    Problem,
    controls_errors,
    grasp_controls_errors,
)
from planner.model.status import StoppedBy

from .limits import DEFAULT_MAX_POINTS, MAX_FAMILY_DEPTH, MAX_GRASPS, MAX_POINTS, MAX_REACHABLE_DEPTH

# lists of fixed length rather than tuples: some OpenAPI tools mishandle prefixItems in responses
Point2 = Annotated[list[float], Field(min_length=2, max_length=2)]
Point3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Pair = Annotated[list[int], Field(min_length=2, max_length=2)]


class _Request(JsonNumbers):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class _Response(BaseModel):
    # "ignore": a newer server's extra fields do not break an older client
    model_config = ConfigDict(extra="ignore", populate_by_name=True)


def _controls_fit(model: Any, problem: Problem, grasps: list[GraspSpec]) -> Any:
    """A grasp's controls must be what its finger takes (planner.model.schema.controls_errors): 0 or 1
    on a binary finger; a 422 naming ``grasps.N.fingers.M.u.K``."""
    for n, g in enumerate(grasps):
        wrong = grasp_controls_errors(problem, g)
        if wrong:
            raise ValueError("; ".join(f"grasps.{n}.{path}: {rule}" for path, rule in wrong[:3]))
    return model


def _finger_k(info: ValidationInfo) -> int | None:
    finger = info.data.get("finger")
    return finger.phalanges if isinstance(finger, Finger) else None


# ---------------------------------------------------------------------------------------------
# requests
# ---------------------------------------------------------------------------------------------


class VerifyRequest(_Request):
    """``POST /v1/verify``: a problem and the grasps to judge (entries of a result's ``grasps``)."""

    problem: Problem
    grasps: list[GraspSpec] = Field(min_length=1, max_length=MAX_GRASPS)

    @model_validator(mode="after")
    def _controls(self) -> VerifyRequest:
        return _controls_fit(self, self.problem, self.grasps)


class RenderFrame(_Request):
    """A state of an approach (docs/contract.md, approach): the one grasp drawn is the hand at or
    in stage ``stage`` of a schedule of ``stages`` (0: rest), captioned by where it is."""

    stage: int = Field(ge=0, le=MAX_STAGES, description="the stage the state is at the end of or in; 0: rest")
    stages: int = Field(ge=1, le=MAX_STAGES, description="the schedule's number of stages")

    @model_validator(mode="after")
    def _stage_in_schedule(self) -> RenderFrame:
        if self.stage > self.stages:
            raise ValueError(f"stage: at most stages, {self.stages} (got {self.stage})")
        return self


class RenderRequest(_Request):
    """``POST /v1/render``: a problem and zero or more grasps to draw (entries of a result's
    ``grasps`` work as they are; the drawing recomputes junctions, contacts and forces)."""

    problem: Problem
    grasps: list[GraspSpec] = Field(default_factory=list, max_length=MAX_GRASPS,
                                    description="the grasps to draw, one panel each; none: the problem alone")
    frame: RenderFrame | None = Field(default=None, description=(
        "the one grasp is a state of an approach, not a grasp: its caption says whether it keeps clear of the "
        "object and of itself (planner.check.verify.MOTION_KINDS), not the verifier's verdict on a grasp"))

    @field_validator("frame")
    @classmethod
    def _one_state(cls, frame: RenderFrame | None, info: ValidationInfo) -> RenderFrame | None:
        grasps = info.data.get("grasps")
        if frame is not None and grasps is not None and len(grasps) != 1:
            raise ValueError(f"a frame draws one state of the hand: needs exactly one grasp (got {len(grasps)})")
        return frame

    @model_validator(mode="after")
    def _controls(self) -> RenderRequest:
        return _controls_fit(self, self.problem, self.grasps)


class KinematicsRequest(_Request):
    """``POST /v1/kinematics``: a finger and its controls (K entries each)."""

    finger: Finger
    u: list[Control] = Field(description="1 extends phalanx k, 0 retracts it (a continuous finger: any real in "
                                         "[0, 1], the fraction of its length)")
    v: list[Control] = Field(description="1 turns phalanx k by omega (a continuous finger: v_k omega)")

    @field_validator("u", "v")
    @classmethod
    def _k_entries(cls, value: list[float], info: ValidationInfo) -> list[float]:
        k = _finger_k(info)
        if k is not None and len(value) != k:
            raise ValueError(f"needs K = {k} entries, one per phalanx (got {len(value)})")
        return value

    @model_validator(mode="after")
    def _controls(self) -> KinematicsRequest:
        wrong = controls_errors(self.finger, self.u, self.v)
        if wrong:
            raise ValueError("; ".join(f"{path}: {rule}" for path, rule in wrong[:3]))
        return self


class FingerRequest(_Request):
    """``POST /v1/primary``: one finger."""

    finger: Finger


class FamilyBase(_Request):
    """A grasped circle of the finger and its grasp, the root of the self-similar family."""

    u: list[Bit]
    v: list[Bit]
    alpha: list[Force]
    center: tuple[Coordinate, Coordinate]
    radius: Finite = Field(gt=0.0, le=MAX_COORDINATE)


class FamilyRequest(_Request):
    """``POST /v1/family``: Proposition 19 / Remark 20 (geometric law only)."""

    finger: Finger
    depth: int = Field(ge=1, le=MAX_FAMILY_DEPTH, description="prepended control pairs, 1..4")
    base: FamilyBase | None = Field(
        default=None, description="the grasp to start from; default: the finger's primary grasp")
    tolerance: Finite = Field(default=1e-6, ge=1e-9, le=1e-2, description="verifier tolerance for the children")

    @field_validator("finger")
    @classmethod
    def _geometric(cls, finger: Finger) -> Finger:
        if finger.lengths != "geometric":
            raise ValueError('the self-similar family needs lengths = "geometric"')
        return finger

    @field_validator("base")
    @classmethod
    def _base_k(cls, base: FamilyBase | None, info: ValidationInfo) -> FamilyBase | None:
        k = _finger_k(info)
        if base is not None and k is not None:
            for key in ("u", "v", "alpha"):
                if len(getattr(base, key)) != k:
                    raise ValueError(f"{key} needs K = {k} entries (got {len(getattr(base, key))})")
        return base


class ReachableRequest(_Request):
    """``POST /v1/reachable``: the reachable endpoints R_K and the hull of R_infinity."""

    finger: Finger
    depth: int = Field(ge=0, le=MAX_REACHABLE_DEPTH, description="K: 4^K control patterns, 0..12")
    max_points: int = Field(default=DEFAULT_MAX_POINTS, ge=1, le=MAX_POINTS,
                            description="endpoints returned at most (an even subsample beyond)")
    hull: bool = Field(default=True, description="also compute the convex hull of R_infinity")

    @field_validator("depth")
    @classmethod
    def _explicit_k(cls, depth: int, info: ValidationInfo) -> int:
        finger = info.data.get("finger")
        if isinstance(finger, Finger) and isinstance(finger.lengths, list) and depth > finger.phalanges:
            raise ValueError(f"an explicit length list has K = {finger.phalanges} entries: depth must be <= "
                             f"{finger.phalanges}")
        return depth


# ---------------------------------------------------------------------------------------------
# responses
# ---------------------------------------------------------------------------------------------


class PoolLoad(_Response):
    workers: int = Field(description="worker processes")
    idle: int = Field(description="workers ready for a request now (a replaced worker is not, until it is up)")
    busy: int = Field(description="requests being computed")
    waiting: int = Field(description="requests waiting for a worker")


class Health(PoolLoad):
    """The solver pool's load (``/v1/plan``'s heavy lane), under ``light`` the light lane's
    (docs/lanes.md) and under ``analysis`` the analysis pool's (verify, render, kinematics, theory)."""

    status: Literal["ok"]
    light: PoolLoad
    analysis: PoolLoad
    jobs: Literal["local", "dask"] = Field(description="where jobs' tasks run: this server's job workers, or the "
                                                       "Dask cluster of GRASP_PLANNER_DASK_SCHEDULER")


class VersionInfo(_Response):
    name: str
    version: str
    api: str
    python: str


class ProblemSummary(_Response):
    name: str
    description: str | None
    expected_status: str | None


class ProblemList(_Response):
    problems: list[ProblemSummary]


class MethodSummary(_Response):
    name: str
    summary: str
    proves_infeasibility: bool = Field(description="its infeasible is a proof")
    exact: bool = Field(description="its grasps are exact (no approximated geometry)")
    solvers: list[str] = Field(description="MILP solvers it accepts (options.solver); empty if none")
    max_fingers: int | None = Field(description="most interacting fingers it plans (null: any)")
    max_phalanges: int | None = Field(description="largest K it accepts (null: up to the schema's limit)")
    free_sections: list[str] = Field(default_factory=list, description=(
        "the object sections (disc, ellipse, polygon) on which it plans a free pose (object.free); empty: fixed "
        "poses only"))


class ObjectiveSummary(_Response):
    name: str
    summary: str


class MethodList(_Response):
    auto: str = Field(description="how method auto routes")
    methods: list[MethodSummary]
    objectives: list[ObjectiveSummary] = Field(description="every objective (options.objective)")


class Fallback(_Response):
    from_: str = Field(alias="from", description="the method that failed")
    reason: str


class FingerConfiguration(_Response):
    name: str
    u: list[int | float] = Field(description="0/1 on a binary finger, reals in [0, 1] on a continuous one")
    v: list[int | float] = Field(description="0/1 on a binary finger, reals in [0, 1] on a continuous one")
    alpha: list[float]
    tangential: list[tuple[float, float]] = Field(description="per phalanx [beta, gamma] (docs/conventions.md)")
    ends: list[tuple[tuple[float, float, float], tuple[float, float, float]] | None] | None = Field(
        default=None, description="only with line contacts: per phalanx null or the two end forces "
                                  "[[alpha1, beta1, gamma1], [alpha2, beta2, gamma2]] (docs/contract.md)")
    junctions: list[Point3] = Field(description="recomputed by the verifier from u, v")


class ContactOut(_Response):
    finger: str
    phalanx: int = Field(description="1-based")
    point: Point3
    normal: Point3
    alpha: float
    tangential: tuple[float, float] = Field(description="[beta, gamma]: force along the tangent and the axis")
    mu: float = Field(description="the Coulomb coefficient of this contact")
    end: int = Field(default=0, description="1 or 2: an end of a line contact (p1 nearer the phalanx's start); "
                                            "0: a point contact")


class Quality(_Response):
    """docs/conventions.md, friction: Ferrari-Canny epsilons in the object's wrench subspace (planner.check.quality)."""

    epsilon_l1: float
    epsilon_linf: float | None = Field(description="null when the Minkowski sum is too large (see note)")
    volume: float
    load_margin: float | None = Field(description="null without a load; 1 = just holds it")
    dimension: int = Field(description="dimension of the wrench subspace")
    note: str | None = None


class ViolationOut(_Response):
    kind: str
    finger: str | None
    phalanx: int | None
    amount: float
    message: str


class Certificate(_Response):
    valid: bool
    force_residual: float
    moment_residual: float
    min_clearance: float | None
    max_alpha: float
    tolerance: float
    cone_residual: float = Field(description="largest |(beta, gamma)| - mu alpha (0: every force in its cone)")
    residual_limit: float = Field(description="the bound the residuals were held to (docs/conventions.md, friction)")
    violations: list[ViolationOut]


class StageOut(_Response):
    """An approach stage: every finger's controls at its end (docs/contract.md, approach)."""

    fingers: list[StartFingerReal]


class ApproachInfo(_Response):
    certified: bool = Field(description="every stage proven clear along its whole motion")
    stages: int
    moves: int = Field(description="controls of phalanges changed, summed over the stages")
    minimal: bool = Field(description="the stage count is proven minimal")
    prefix_stages: int = Field(description="the stages of the prefix schedule (rotations, then one phalanx per "
                                           "finger per stage)")
    fallback: bool = Field(description="the approach time limit ran out: the prefix schedule")
    pieces: int = Field(description="intervals the certification used")
    schedules_tried: int
    reason: str
    wall_time: float


class ApproachCheck(_Response):
    """POST /v1/verify: the certification of a grasp's ``approach``."""

    certified: bool
    stages: int
    moves: int | None = None
    pieces: int | None = None
    reason: str
    stage: int | None = Field(default=None, description="1-based: the first stage not certified")
    refuted: bool | None = Field(default=None, description="an exact invalid state was found on that stage")
    at: float | None = Field(default=None, description="where on the stage (s in [0, 1])")
    finger: str | None = None


class StartFingerReal(_Response):
    name: str
    u: list[int | float]
    v: list[int | float]


class StartFinger(_Response):
    name: str
    u: list[int]
    v: list[int]


class StartOut(_Response):
    """Method ``continuous``: the grasp it started from (docs/contract.md, continuous controls)."""

    source: Literal["binary", "near", "catalog"] = Field(
        description="binary: a binary grasp of the problem; near: a binary grasp within a looser tolerance; "
                    "catalog: the binary grasp of a catalog circle near the object")
    tolerance: float = Field(description="the tolerance the start is a grasp within")
    fingers: list[StartFinger]
    epsilon_l1: float | None = Field(description="the start's epsilon_l1 (null for a near start)")
    epsilon_l1_gain: float | None = Field(description="this grasp's epsilon_l1 minus the start's")


class PlannedGraspOut(_Response):
    fingers: list[FingerConfiguration]
    contacts: list[ContactOut]
    certificate: Certificate
    margin: float
    quality: Quality
    extended_phalanges: int
    start: StartOut | None = Field(default=None, description="method continuous: the grasp it started from")
    approach: list[StageOut] | None = Field(default=None, description="options.approach: the certified schedule "
                                                                      "from rest, stage by stage")
    approach_info: ApproachInfo | None = Field(default=None, description="options.approach: what the schedule is")
    object: dict[str, Any] | None = Field(default=None, description=(
        "object.free: where the object is held (the problem's object placed, without free); null at the given pose"))
    pose_distance: float = Field(default=0.0, description="object.free: the distance of object from the given pose")
    pose_interval: list[dict[str, Any]] | None = Field(default=None, description=(
        "object.free: the two end objects of a straight segment of poses of this contact set"))


class NearMiss(_Response):
    """An infeasible fixed-pose answer's nearest graspable pose (docs/contract.md, near miss)."""

    object: dict[str, Any] | None = Field(description="the object placed where the hand grasps it; null: none found")
    grasp: PlannedGraspOut | None = Field(description="the grasp there (its object and pose_distance included)")
    pose_distance: float | None
    proven: bool = Field(description="nothing nearer exists (with object null: no pose within the box grasps)")
    stopped_by: StoppedBy | None = Field(
        default=None, description="what stopped the search before it was proven (docs/contract.md, near miss)")
    region: dict[str, float] = Field(description=(
        "the object.free region it searched about the given pose: center (the object's size), angle (pi where "
        "the shape has an angle a method plans)"))
    method: str
    wall_time: float


class NearestRadius(_Response):
    """An infeasible circle's or cylinder's nearest graspable radius (docs/contract.md, nearest radius)."""

    radius: float | None = Field(description="the graspable radius nearest to the given one within 5 %; null: none")
    object: dict[str, Any] | None = Field(description="the object at that radius, placed where the hand grasps it")
    grasp: PlannedGraspOut | None = Field(description="the grasp there (its object and pose_distance included)")
    proven: bool = Field(description=(
        "no radius nearer to the given one is graspable (with radius null: none within 5 %)"))
    stopped_by: StoppedBy | None = Field(
        default=None, description="what stopped the search before it was proven (load: a load leaves it no proof)")
    method: str
    wall_time: float


class PlanResponse(_Response):
    """docs/contract.md's result, plus ``time_limit``: the limit the server applied."""

    status: Literal["optimal", "feasible", "infeasible", "timeout"]
    method: str = Field(description="the method that produced the result (GET /v1/methods lists them); "
                                    "the requested method when no backend ran")
    solver: str
    wall_time: float
    time_limit: float = Field(description="seconds: the request's time_limit capped by the server maximum")
    fallback: Fallback | None
    grasps: list[PlannedGraspOut]
    message: str
    stats: dict[str, Any]
    near_miss: NearMiss | None = Field(default=None, description=(
        "an infeasible answer at a fixed pose: the nearest graspable pose within the object's size "
        "(options.near_miss)"))
    nearest_radius: NearestRadius | None = Field(default=None, description=(
        "an infeasible circle or cylinder: the graspable radius nearest to the given one within 5 %, the centre in "
        "the region's box (the near miss's at a fixed pose; options.near_miss)"))


class Report(_Response):
    """The verifier's verdict on one grasp (docs/conventions.md, what a grasp is)."""

    valid: bool
    violations: list[ViolationOut]
    contacts: list[ContactOut]
    force_residual: float
    moment_residual: float
    min_clearance: float | None
    max_alpha: float
    tolerance: float
    cone_residual: float
    residual_limit: float
    junctions: dict[str, list[Point3]]
    approach: ApproachCheck | None = Field(default=None, description="the grasp's approach schedule, certified")


class VerifyResponse(_Response):
    reports: list[Report] = Field(description="one per grasp, in the request's order")


class KinematicsResponse(_Response):
    finger: str
    junctions: list[Point3] = Field(description="x_0 .. x_K")
    endpoint: Point3 = Field(description="x_K")
    self_intersections: list[Pair] = Field(description="1-based phalanx pairs that meet illegally")
    self_intersects: bool


class CircleOut(_Response):
    center: Point2
    radius: float
    z: float


class Controls(_Response):
    name: str = Field(max_length=MAX_NAME_LENGTH)
    u: list[int]
    v: list[int]
    alpha: list[float]


class GraspControls(_Response):
    """A grasp as the verifier reads it (POST it to /v1/verify with a problem holding the circle)."""

    fingers: list[Controls]


class PrimaryResponse(_Response):
    """Theorem 15 / Proposition 17 for one finger (:func:`planner.theory.primary_report`)."""

    finger: str
    lengths: str
    exists: bool
    threshold_rho: float
    J: int
    rhombus: bool
    min_phalanges: int | None
    circle: CircleOut | None = None
    contacts: list[int] | None = None
    alphas: list[float] | None = None
    self_intersects: bool | None = None
    grasp: GraspControls | None
    message: str


class FamilyBaseOut(_Response):
    source: Literal["primary", "request"]
    u: list[int]
    v: list[int]
    alpha: list[float]
    center: Point2
    radius: float


class FamilyCircle(_Response):
    prefix: list[Pair] = Field(description="prepended (u, v) pairs, first phalanx first")
    depth: int
    phalanges: int = Field(description="K of the child finger: base K + depth")
    circle: CircleOut
    grasp: GraspControls


class FamilyResponse(_Response):
    finger: str
    base: FamilyBaseOut
    depth: int
    count: int
    circles: list[FamilyCircle] = Field(description="the verified children, depth 1 first")


class HullOut(_Response):
    vertices: list[Point2] = Field(description="counter-clockwise")
    truncation: int
    error_bound: float
    edge_gap: float


class ReachableResponse(_Response):
    finger: str
    depth: int
    count: int = Field(description="4^depth control patterns")
    returned: int
    truncated: bool = Field(description="true when endpoints is an even subsample of the count")
    endpoints: list[Point2]
    hull: HullOut | None = Field(description="convex hull of the asymptotic reachable set R_infinity")
    hull_message: str
