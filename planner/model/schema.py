"""The problem schema (docs/conventions.md, docs/contract.md), validated once and immutable.

Every model forbids unknown fields and non-finite numbers, so a typo or a NaN is rejected
with the field's path and the rule it broke (see :func:`format_validation_error`).
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Annotated, Any, ClassVar, Literal

from pydantic import (
    AfterValidator,
    ConfigDict,
    Field,
    TypeAdapter,
    field_validator,
    model_validator,
)

from .messages import (  # noqa: F401 - re-exported: the schema's error format
    DISCRIMINATED,
    ECHO_LIMIT,
    JsonNumbers,
    KnownFields,
    Mistyped,
    error_text,
    format_validation_error,
    shown,
    validation_problems,
)
from .methods import AUTO, METHODS, OBJECTIVES, SOLVERS, method_info, method_names
from .pose import free_region_error

#: Hard limits, enforced by the schema and documented in the README.
MAX_PHALANGES = 40
MAX_FINGERS = 10
MAX_TIME_LIMIT_S = 300.0
#: stages of an approach schedule (a K = 40 finger's prefix schedule has 41)
MAX_STAGES = 64
#: options.approach_time_limit at most (seconds)
MAX_APPROACH_S = 60.0
#: its default: a safety cap above what the default work budget takes (the bundled problems: under 2 s on an idle core)
APPROACH_S = 10.0
MAX_SOLUTIONS = 50
MAX_NAME_LENGTH = 64
#: the near miss's work budget (options.near_miss_budget), its most, the work a decided pose
#: counts, and its time cap's most
NEAR_MISS_BUDGET = 200_000
MAX_NEAR_MISS_BUDGET = 50_000_000
POSE_WORK = 1_000
MAX_NEAR_MISS_S = 60.0
#: the approach search's work budget (options.approach_budget): states tested + pieces certified
APPROACH_BUDGET = 1_000_000
MAX_APPROACH_BUDGET = 1_000_000_000
MAX_FRICTION = 100.0
#: a length unit far outside this range underflows the geometry (5e-324 gave NaN radii)
MIN_SCALE = 1e-6
MAX_SCALE = 1e6
BRUTEFORCE_MAX_K = method_info("bruteforce").max_phalanges

Finite = Annotated[float, Field(allow_inf_nan=False)]
#: the largest coordinate, length or radius a problem may use: its squares and sums stay finite
#: (1e308 lengths made 500s: issue 18), far beyond any hand
MAX_COORDINATE = 1e9
#: the shortest explicit phalanx length (below it, lengths underflow against coordinates)
MIN_LENGTH = 1e-9
Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE, allow_inf_nan=False)]
Length = Annotated[float, Field(le=MAX_COORDINATE, allow_inf_nan=False)]
#: a force component of a grasp (alpha, beta, gamma) given to the verifier: bounded like a
#: coordinate, so that residuals and moments stay finite (alpha 1e155 made 500s)
Force = Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE, allow_inf_nan=False)]
#: names show up in SVG, logs and error messages: printable text only, each character one that
#: XML 1.0 allows (no control characters, no U+FFFE / U+FFFF, no lone surrogates)
def _printable(name: str) -> str:
    bad = next((c for c in name if ord(c) < 32 or 127 <= ord(c) < 160), None)
    if bad is not None:
        raise ValueError(f"must not contain control characters (found U+{ord(bad):04X})")
    bad = next((c for c in name if 0xD800 <= ord(c) <= 0xDFFF or ord(c) in (0xFFFE, 0xFFFF)), None)
    if bad is not None:
        raise ValueError(f"must not contain characters that XML does not allow (found U+{ord(bad):04X})")
    return name


Name = Annotated[str, Field(min_length=1, max_length=MAX_NAME_LENGTH), AfterValidator(_printable)]


class _Frozen(JsonNumbers):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class Finger(_Frozen):
    """One planar finger (docs/conventions.md, fingers)."""

    name: Name
    rho: Finite = Field(gt=1.0, description="scaling ratio between consecutive phalanges, > 1")
    omega: Finite = Field(gt=0.0, lt=math.pi, description="fixed rotation angle (rad), 0 < omega < pi")
    phalanges: int = Field(ge=1, le=MAX_PHALANGES, description="number K of phalanges, 1..40")
    lengths: Literal["geometric", "fibonacci"] | list[Length] = Field(
        default="geometric",
        description='"geometric" (scale*rho^-k), "fibonacci" (scale*F_k*rho^-k) or K positive lengths',
    )
    scale: Finite = Field(default=1.0, ge=MIN_SCALE, le=MAX_SCALE,
                          description="length unit multiplying the law, 1e-6..1e6")
    base: tuple[Coordinate, Coordinate, Coordinate] = Field(default=(0.0, 0.0, 0.0), description="first junction x_0")
    heading: Finite = Field(default=0.0, description="angle of the un-rotated finger direction (rad)")
    curl: Literal["cw", "ccw"] = Field(default="cw", description="cw: rotations by e^{-i omega}")
    controls: Literal["binary", "continuous"] = Field(
        default="binary", description='"binary": u_k, v_k in {0, 1} (the papers\' finger); "continuous": real u_k, '
                                      "v_k in [0, 1] (phalanx k of length u_k l_k, joint k turning by v_k omega)")
    friction: Finite | None = Field(
        default=None, ge=0.0, description="Coulomb coefficient of this finger's contacts (overrides options.friction)"
    )

    @field_validator("lengths")
    @classmethod
    def _positive_lengths(cls, value: Any) -> Any:
        if isinstance(value, list):
            for k, length in enumerate(value, start=1):
                if not length >= MIN_LENGTH:
                    raise ValueError(f"phalanx {k} length must be >= {MIN_LENGTH:g} (got {length})")
        return value

    @model_validator(mode="after")
    def _lengths_match_k(self) -> Finger:
        if isinstance(self.lengths, list) and len(self.lengths) != self.phalanges:
            raise ValueError(
                f"lengths: an explicit list needs exactly phalanges = {self.phalanges} entries "
                f"(got {len(self.lengths)})"
            )
        return self

    @property
    def sign(self) -> int:
        """s = +1 for cw, -1 for ccw (docs/conventions.md, fingers)."""
        return 1 if self.curl == "cw" else -1

    @property
    def plane_z(self) -> float:
        return self.base[2]

    @property
    def base_c(self) -> complex:
        return complex(self.base[0], self.base[1])


class Hand(_Frozen):
    fingers: list[Finger] = Field(min_length=1, max_length=MAX_FINGERS)

    @field_validator("fingers")
    @classmethod
    def _unique_names(cls, fingers: list[Finger]) -> list[Finger]:
        seen: set[str] = set()
        for finger in fingers:
            if finger.name in seen:
                raise ValueError(f"finger names must be unique: {finger.name!r} appears twice")
            seen.add(finger.name)
        return fingers

    def finger(self, name: str) -> Finger:
        for f in self.fingers:
            if f.name == name:
                return f
        raise KeyError(name)


HalfWidth = Annotated[float, Field(ge=0.0, le=MAX_COORDINATE, allow_inf_nan=False)]


class FreeRegion(_Frozen):
    """Where the planner may put the object (docs/contract.md, free pose): half-widths ``>= 0``
    around the given pose. ``center``: the reference point's box, one half-width for both axes
    or ``[wx, wy]``; ``angle``: radians either way (an ellipse with a != b, a polygon, their
    extrusions; ``>= pi``: any angle); ``radius``: the radius range (circle, cylinder)."""

    center: HalfWidth | tuple[HalfWidth, HalfWidth] = Field(
        default=0.0, description="half-width of the reference point's box: w or [wx, wy]")
    angle: HalfWidth = Field(default=0.0, description="half-width of the angle range, radians (>= pi: any angle)")
    radius: HalfWidth = Field(default=0.0, description="half-width of the radius range (circle, cylinder)")

    @property
    def half_widths(self) -> tuple[float, float]:
        """``(wx, wy)`` of the centre box."""
        c = self.center
        return (float(c), float(c)) if isinstance(c, int | float) else (float(c[0]), float(c[1]))

    @property
    def is_zero(self) -> bool:
        return self.half_widths == (0.0, 0.0) and self.angle == 0.0 and self.radius == 0.0

    @property
    def any_angle(self) -> bool:
        return self.angle >= math.pi


class _Shape(_Frozen):
    """What every object offers the rules (docs/contract.md, objects): its section in a finger's
    plane (planner.geometry: the contact rule, depth, bounds), the reference point ``C`` that
    moments are taken about, its size ``R = max |x - C|`` and whether it is extruded along z."""

    #: met by every finger whose plane lies in [z_min, z_max] (equilibrium in 3-D)
    extruded: ClassVar[bool] = False
    #: where the planner may move the object (docs/contract.md, free pose); None: the pose is fixed
    free: FreeRegion | None = Field(default=None, description=(
        "the region around this pose where the planner may place the object: half-widths of the "
        "reference point's box (center), of the angle (angle), of the radius range (radius)"))

    @model_validator(mode="after")
    def _free_fits(self) -> Any:
        """Keys first (a key the shape has no use for, given a half-width above 0, is named: a
        zero is what a dump of the region writes), then the box within the coordinate bound,
        then a region of zero half-widths is the fixed problem (dropped)."""
        free = self.free
        if free is None:
            return self
        why = free_region_error(self, MAX_COORDINATE)
        if why is not None:
            raise ValueError(why)
        if free.is_zero:
            object.__setattr__(self, "free", None)
        return self

    @property
    def round(self) -> bool:
        """A disc section: every frictionless normal passes through ``C`` (the papers' case, where
        contacts may be grouped by their normals)."""
        return True

    @property
    def center_3d(self) -> tuple[float, float, float]:
        c = self.center_c
        z = 0.5 * (self.z_min + self.z_max) if self.extruded else self.z
        return (c.real, c.imag, z)

    def meets_plane(self, z: float, tol: float) -> bool:
        if self.extruded:
            return self.z_min - tol <= z <= self.z_max + tol
        return abs(z - self.z) <= tol

    @cached_property
    def section(self) -> Any:
        """The section as the rules see it (planner.geometry): a Disc, an EllipseSection or a
        PolygonSection, built once per object."""
        return self._make_section()

    @property
    def size(self) -> float:
        """``R = max |x - C|`` over the section (a circle's radius)."""
        return float(self.section.size)

    @property
    def kind(self) -> str:
        """The section's kind: ``disc``, ``ellipse`` or ``polygon``."""
        return self.section.kind


def _ordered_heights(obj: Any) -> Any:
    if obj.z_min > obj.z_max:
        raise ValueError(f"z_min must be <= z_max (got z_min={obj.z_min}, z_max={obj.z_max})")
    return obj


class _DiscMixin:
    @property
    def center_c(self) -> complex:
        return complex(self.center[0], self.center[1])

    def _make_section(self) -> Any:
        from ..geometry.disc import Disc

        return Disc(self.center_c, float(self.radius))


class Circle(_DiscMixin, _Shape):
    """A disc in the plane z (docs/conventions.md, objects)."""

    shape: Literal["circle"]
    center: tuple[Coordinate, Coordinate]
    radius: Finite = Field(gt=0.0, le=MAX_COORDINATE)
    z: Coordinate = 0.0


class Cylinder(_DiscMixin, _Shape):
    """A solid right cylinder with axis parallel to z (docs/conventions.md, objects)."""

    shape: Literal["cylinder"]
    center: tuple[Coordinate, Coordinate]
    radius: Finite = Field(gt=0.0, le=MAX_COORDINATE)
    z_min: Coordinate
    z_max: Coordinate
    extruded: ClassVar[bool] = True

    @model_validator(mode="after")
    def _ordered(self) -> Cylinder:
        return _ordered_heights(self)


PositiveFinite = Annotated[float, Field(gt=0.0, le=MAX_COORDINATE, allow_inf_nan=False)]


class _EllipseMixin:
    @property
    def center_c(self) -> complex:
        return complex(self.center[0], self.center[1])

    @property
    def round(self) -> bool:
        """``a = b``: a disc, with the circle's rules and results bit for bit."""
        return self.semi_axes[0] == self.semi_axes[1]

    @property
    def radius(self) -> float:
        """A round ellipse's radius (only a disc has one)."""
        if not self.round:
            raise AttributeError("an ellipse with a != b has no radius")
        return float(self.semi_axes[0])

    def _make_section(self) -> Any:
        from ..geometry.disc import Disc
        from ..geometry.shapes import EllipseSection

        if self.round:
            return Disc(self.center_c, float(self.semi_axes[0]))
        return EllipseSection(self.center_c, self.semi_axes, self.angle)


class Ellipse(_EllipseMixin, _Shape):
    """An ellipse in the plane z: semi-axes ``(a, b)``, the ``a`` axis at ``angle`` (docs/contract.md,
    convex objects)."""

    shape: Literal["ellipse"]
    center: tuple[Coordinate, Coordinate]
    semi_axes: tuple[PositiveFinite, PositiveFinite]
    angle: Finite = 0.0
    z: Coordinate = 0.0


class EllipticCylinder(_EllipseMixin, _Shape):
    """An ellipse extruded along z over ``[z_min, z_max]``."""

    shape: Literal["elliptic_cylinder"]
    center: tuple[Coordinate, Coordinate]
    semi_axes: tuple[PositiveFinite, PositiveFinite]
    angle: Finite = 0.0
    z_min: Coordinate
    z_max: Coordinate
    extruded: ClassVar[bool] = True

    @model_validator(mode="after")
    def _ordered(self) -> EllipticCylinder:
        return _ordered_heights(self)


#: the most vertices a polygon may have
MAX_VERTICES = 64


def _strictly_convex_ccw(vertices: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The polygon rule (docs/contract.md, convex objects): distinct vertices, every turn strictly
    to the left, the boundary going once around (total turning 2 pi)."""
    n = len(vertices)
    pts = [complex(x, y) for x, y in vertices]
    scale = max(abs(p - q) for p in pts for q in pts)
    if scale <= 0:
        raise ValueError("the vertices are all the same point")
    for i in range(n):
        if abs(pts[i] - pts[i - 1]) <= 1e-12 * scale:
            raise ValueError(f"vertices {(i - 1) % n} and {i} repeat a point: a polygon needs distinct vertices")
    turning = 0.0
    for i in range(n):
        p, q, r = pts[i - 1], pts[i], pts[(i + 1) % n]
        e1, e2 = q - p, r - q
        cross = e1.real * e2.imag - e1.imag * e2.real
        if abs(cross) <= 1e-12 * abs(e1) * max(abs(e2), 1e-300):
            raise ValueError(f"vertices {(i - 1) % n}, {i}, {(i + 1) % n} are collinear: "
                             "the polygon must be strictly convex")
        if cross < 0:
            raise ValueError(f"the turn at vertex {i} is clockwise: list the vertices counter-clockwise "
                             "around a strictly convex polygon")
        turning += math.atan2(cross, e1.real * e2.real + e1.imag * e2.imag)
    if not abs(turning - 2 * math.pi) <= 1e-6:
        raise ValueError(f"the boundary turns by {turning / math.pi:.3f} pi, not 2 pi: the vertices must go "
                         "once around a convex polygon (no self-crossing)")
    return vertices


class _PolygonMixin:
    @property
    def placed_vertices(self) -> list[complex]:
        """The vertices as placed: turned by ``angle`` about the listed polygon's area centroid,
        then moved by ``offset``."""
        from ..geometry.shapes import polygon_centroid

        pts = [complex(x, y) for x, y in self.vertices]
        off = complex(self.offset[0], self.offset[1])
        if self.angle == 0.0:
            return [p + off for p in pts]
        c0 = polygon_centroid(pts)
        turn = complex(math.cos(self.angle), math.sin(self.angle))
        return [c0 + (p - c0) * turn + off for p in pts]

    @property
    def center_c(self) -> complex:
        """The area centroid of the placed polygon."""
        return complex(self.section.center)

    @property
    def round(self) -> bool:
        return False

    def _make_section(self) -> Any:
        from ..geometry.shapes import PolygonSection

        return PolygonSection(self.placed_vertices)


Vertices = Annotated[list[tuple[Coordinate, Coordinate]], Field(min_length=3, max_length=MAX_VERTICES)]


class Polygon(_PolygonMixin, _Shape):
    """A strictly convex polygon, vertices counter-clockwise, placed by turning them by ``angle``
    about their area centroid and moving them by ``offset`` (docs/contract.md, convex objects)."""

    shape: Literal["polygon"]
    vertices: Vertices
    offset: tuple[Coordinate, Coordinate] = (0.0, 0.0)
    angle: Finite = 0.0
    z: Coordinate = 0.0

    _convex = field_validator("vertices")(classmethod(lambda cls, v: _strictly_convex_ccw(v)))


class Prism(_PolygonMixin, _Shape):
    """A convex polygon extruded along z over ``[z_min, z_max]``."""

    shape: Literal["prism"]
    vertices: Vertices
    offset: tuple[Coordinate, Coordinate] = (0.0, 0.0)
    angle: Finite = 0.0
    z_min: Coordinate
    z_max: Coordinate
    extruded: ClassVar[bool] = True

    _convex = field_validator("vertices")(classmethod(lambda cls, v: _strictly_convex_ccw(v)))

    @model_validator(mode="after")
    def _ordered(self) -> Prism:
        return _ordered_heights(self)


#: every object shape (docs/contract.md, objects)
SHAPES: tuple[str, ...] = ("circle", "cylinder", "ellipse", "elliptic_cylinder", "polygon", "prism")
DISCRIMINATED["object"] = SHAPES

Object = Annotated[Circle | Cylinder | Ellipse | EllipticCylinder | Polygon | Prism, Field(discriminator="shape")]
_OBJECT_ADAPTER: TypeAdapter[Any] = TypeAdapter(Object)

#: "auto" and every registered method (planner.model.methods: the one list of methods)
Method = Literal[(AUTO, *method_names())]  # type: ignore[valid-type]
Objective = Literal[OBJECTIVES]  # type: ignore[valid-type]
Solver = Literal[SOLVERS]  # type: ignore[valid-type]

Vec3 = tuple[Coordinate, Coordinate, Coordinate]


class Load(_Frozen):
    """An external wrench on the object (docs/conventions.md, friction): force units of a full normal modulus,
    moments about the object's centre."""

    force: Vec3 = Field(default=(0.0, 0.0, 0.0), description="[fx, fy, fz]")
    moment: Vec3 = Field(default=(0.0, 0.0, 0.0), description="[mx, my, mz], about the object's centre")

    @property
    def vector(self) -> tuple[float, ...]:
        """(fx, fy, fz, mx, my, mz)."""
        return (*self.force, *self.moment)

    @property
    def is_zero(self) -> bool:
        return not any(self.vector)


class Options(_Frozen):
    method: Method = "auto"
    solver: Solver | None = Field(default=None, description="MILP solver (default highs)")
    objective: Objective = "feasible"
    time_limit: Finite = Field(default=30.0, gt=0.0, le=MAX_TIME_LIMIT_S, description="seconds, whole call")
    max_solutions: int = Field(default=1, ge=1, le=MAX_SOLUTIONS)
    tolerance: Finite = Field(default=1e-6, ge=1e-9, le=1e-2, description="absolute, problem length units")
    friction: Finite = Field(default=0.0, ge=0.0, le=MAX_FRICTION,
                             description="Coulomb coefficient mu of every contact (a finger's own overrides it)")
    load: Load = Field(default=Load(), description="external wrench the grasp must resist (docs/conventions.md)")
    approach: bool = Field(default=False, description="plan and certify a schedule from rest to every grasp")
    approach_time_limit: Finite = Field(default=APPROACH_S, gt=0.0, le=MAX_APPROACH_S,
                                        description="seconds for the approach schedules at most, apart from "
                                                    "time_limit (a safety cap)")
    approach_budget: int = Field(default=APPROACH_BUDGET, ge=1, le=MAX_APPROACH_BUDGET, description=(
        "work of one grasp's approach search: every state its test evaluates counts 1, every piece the certifier "
        "decides 1; the same problem gives the same schedule on every machine"))
    near_miss: bool = Field(default=True, description=(
        "an infeasible answer at a fixed pose carries the nearest graspable pose within the object's size "
        "(docs/contract.md, near miss); sweeps and designs turn it off unless their problem turns it on"))
    near_miss_budget: int = Field(default=NEAR_MISS_BUDGET, ge=1, le=MAX_NEAR_MISS_BUDGET, description=(
        "work of the near miss's search, in nodes: every configuration prefix enumerated counts 1, every pose "
        f"decided {POSE_WORK}; the same problem gives the same near miss on every machine"))
    near_miss_time_limit: Finite = Field(default=2.0, gt=0.0, le=MAX_NEAR_MISS_S, description=(
        "seconds of the near miss's search at most (a safety cap, apart from time_limit)"))

    @property
    def extra_seconds(self) -> float:
        """What a call may take beyond ``time_limit``: the approach's and the near miss's caps
        (the service's deadline for a request and a job's budget add them)."""
        return (self.approach_time_limit if self.approach else 0.0) + (self.near_miss_time_limit if self.near_miss
                                                                       else 0.0)


class Problem(_Frozen):
    """A hand, an object and options (docs/contract.md)."""

    name: Name = "problem"
    description: str | None = Field(default=None, max_length=4000)
    hand: Hand
    object: Object
    options: Options = Options()
    expected: dict[str, Any] | None = Field(default=None, description="known answer (problem files)")

    @model_validator(mode="after")
    def _thicker_than_tolerance(self) -> Problem:
        """Tangency is decided within the tolerance: the object must be thicker than its band."""
        obj, tol = self.object, self.options.tolerance
        if obj.shape in ("circle", "cylinder") and obj.radius <= tol:
            raise ValueError(f"object.radius must be larger than options.tolerance ({obj.radius} <= {tol}): "
                             "tangency is decided within the tolerance")
        if obj.shape in ("ellipse", "elliptic_cylinder") and min(obj.semi_axes) <= tol:
            raise ValueError(f"object.semi_axes: both must be larger than options.tolerance ({min(obj.semi_axes)} <= "
                             f"{tol}): tangency is decided within the tolerance")
        if obj.free is not None and obj.free.radius > 0 and obj.radius - obj.free.radius <= tol:
            raise ValueError(f"object.free.radius: the radius range reaches {obj.radius - obj.free.radius:g}, "
                             f"which must stay above options.tolerance ({tol})")
        if obj.shape in ("polygon", "prism") and obj.section.width <= 2 * tol:
            raise ValueError(f"object.vertices: the polygon's width {obj.section.width:.6g} must exceed twice "
                             f"options.tolerance ({2 * tol}): tangency is decided within the tolerance")
        return self

    @model_validator(mode="after")
    def _objective_default(self) -> Problem:
        """No objective given: ``nearest`` on a free pose, ``feasible`` on a fixed one; resolved
        here, so that an override of another option keeps it."""
        if "objective" not in self.options.model_fields_set and self.object.free is not None:
            opts = self.options.model_copy(update={"objective": "nearest"})
            opts.__pydantic_fields_set__.add("objective")
            object.__setattr__(self, "options", opts)
        return self

    @property
    def free(self) -> FreeRegion | None:
        """The object's free region (docs/contract.md, free pose), or None: a fixed pose."""
        return self.object.free

    def at(self, obj: Any) -> Problem:
        """This problem with the object placed as ``obj`` (a placed object, without ``free``)."""
        data = obj if isinstance(obj, dict) else obj.model_dump(mode="json")
        data = {k: v for k, v in data.items() if k != "free"}
        return self.model_copy(update={"object": _OBJECT_ADAPTER.validate_python(data)})

    @model_validator(mode="after")
    def _planar_load(self) -> Problem:
        """A planar object takes only fx, fy and mz (docs/conventions.md, friction)."""
        if not self.object.extruded:
            load = self.options.load
            for path, value in (("force.2", load.force[2]), ("moment.0", load.moment[0]),
                                ("moment.1", load.moment[1])):
                if value != 0.0:
                    raise ValueError(f"options.load.{path}: a {self.object.shape} is planar and takes only fx, fy "
                                     f"and mz (got {value}); use a cylinder, elliptic_cylinder or prism for a 3-D "
                                     "load")
        return self

    @model_validator(mode="after")
    def _method_fits(self) -> Problem:
        """The hands and options a method accepts are its registry entry's (e.g. bruteforce: one
        finger, K <= 14; milp: no friction; every method so far: binary fingers only)."""
        if self.options.method == AUTO:
            return self  # auto's refusal is at planning (auto_refusal): verify and draw take any problem
        why = self.unfit(method_info(self.options.method))
        if why is not None:
            others = [m.name for m in METHODS if m.name != self.options.method and self.unfit(m) is None]
            raise ValueError(f"options.method: {why}; use {', '.join([AUTO, *others])}")
        return self

    def unfit(self, info: Any) -> str | None:
        """Why a method (its registry entry) cannot plan this problem, or None."""
        inter = [f for f in self.hand.fingers if self.interacting(f)]
        return info.why_not(len(inter), max((f.phalanges for f in inter), default=0), self.options.objective,
                            self.has_friction, self.has_load, self.object.kind, self.object.shape, self.continuous,
                            self.object.free is not None, self.free_keys)

    @property
    def free_keys(self) -> tuple[str, ...]:
        """The keys of object.free with a half-width above 0 (``center``, ``angle``, ``radius``)."""
        free = self.object.free
        if free is None:
            return ()
        return tuple(k for k, on in (("center", free.half_widths != (0.0, 0.0)), ("angle", free.angle > 0),
                                     ("radius", free.radius > 0)) if on)

    def auto_refusal(self) -> str | None:
        """Why ``auto`` cannot plan this problem (a continuous finger that no method taking
        continuous fingers plans with these options), else None; ``plan()`` raises it as a
        ValueError, the service as a 422."""
        if self.object.free is not None and not any(self.unfit(m) is None for m in METHODS):
            why = "; ".join(dict.fromkeys(self.unfit(m) or "" for m in METHODS if m.free_sections))
            return f"options.method: no method plans this free pose (object.free): {why}"
        if self.continuous and not any(self.unfit(m) is None for m in METHODS):
            why = "; ".join(self.unfit(m) or "" for m in METHODS if "continuous" in m.controls)
            return (f"options.method: no method plans the continuous finger(s) "
                    f"({', '.join(repr(n) for n in self.continuous)}) with these options: {why}")
        return None

    @property
    def continuous(self) -> list[str]:
        """The names of the interacting fingers with continuous controls."""
        return [f.name for f in self.hand.fingers if f.controls == "continuous" and self.interacting(f)]

    @property
    def tol(self) -> float:
        return self.options.tolerance

    def interacting(self, finger: Finger) -> bool:
        """Whether a finger's plane meets the object (docs/conventions.md, objects)."""
        return self.object.meets_plane(finger.plane_z, self.tol)

    def friction_of(self, finger: Finger) -> float:
        """mu of a finger's contacts: its own ``friction``, else ``options.friction``."""
        return self.options.friction if finger.friction is None else finger.friction

    @property
    def has_friction(self) -> bool:
        """Some interacting finger has mu > 0 (docs/conventions.md, friction)."""
        return any(self.friction_of(f) > 0 for f in self.hand.fingers if self.interacting(f))

    @property
    def has_load(self) -> bool:
        return not self.options.load.is_zero

    @property
    def frictionless(self) -> bool:
        """The papers' model (no friction, no load): every section 3 rule holds unchanged."""
        return not (self.has_friction or self.has_load)


Bit = Literal[0, 1]
#: a control of a grasp: 0 or 1 on a binary finger, any real in [0, 1] on a continuous one
Control = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]


def controls_errors(finger: Finger, u: list[float], v: list[float]) -> list[tuple[str, str]]:
    """What is wrong with controls for ``finger``: ``(field, rule)`` pairs (``u.3``, ...). A
    binary finger takes 0 or 1 only (a continuous one any real in [0, 1], which the schema
    checks): the one rule the verifier (a ``structure`` violation) and the API's requests (a
    422) apply."""
    if finger.controls == "continuous":
        return []
    out = []
    for key, values in (("u", u), ("v", v)):
        for k, x in enumerate(values):
            if x not in (0, 1):
                out.append((f"{key}.{k}", f"finger {finger.name!r} is binary: {key} entries are 0 or 1 (got {x}); "
                                          'give the finger "controls": "continuous" for real controls'))
    return out


def grasp_controls_errors(problem: Problem, grasp: GraspSpec) -> list[tuple[str, str]]:
    """:func:`controls_errors` of every finger of a grasp that the problem's hand has, with the
    path from the grasp (``fingers.0.u.3``)."""
    by_name = {f.name: f for f in problem.hand.fingers}
    out = []
    for i, fc in enumerate(grasp.fingers):
        f = by_name.get(fc.name)
        if f is not None:
            out += [(f"fingers.{i}.{path}", rule) for path, rule in controls_errors(f, fc.u, fc.v)]
    for n, stage in enumerate(grasp.approach or ()):
        for i, fc in enumerate(stage.fingers):
            f = by_name.get(fc.name)
            if f is not None:
                out += [(f"approach.{n}.fingers.{i}.{path}", rule) for path, rule in controls_errors(f, fc.u, fc.v)]
    return out


class StageFinger(_Frozen):
    """One finger's controls at the end of an approach stage (docs/contract.md, approach)."""

    name: Name
    u: list[Control] = Field(max_length=MAX_PHALANGES)
    v: list[Control] = Field(max_length=MAX_PHALANGES)


class Stage(_Frozen):
    """An approach stage: every finger's controls at its end; the motion to it is the straight
    line in control space from the previous stage's end (rest before the first)."""

    fingers: list[StageFinger] = Field(min_length=1, max_length=MAX_FINGERS)


class FingerControls(_Frozen):
    """One finger of a grasp: controls (0 or 1 on a binary finger, reals in [0, 1] on a
    continuous one: :func:`controls_errors`) and force moduli."""

    name: Name
    u: list[Control] = Field(max_length=MAX_PHALANGES)
    v: list[Control] = Field(max_length=MAX_PHALANGES)
    alpha: list[Force] = Field(max_length=MAX_PHALANGES)
    tangential: list[tuple[Force, Force]] | None = Field(
        default=None, max_length=MAX_PHALANGES,
        description="per phalanx [beta, gamma]: tangential force components (docs/conventions.md); default zeros")
    ends: list[tuple[tuple[Force, Force, Force], tuple[Force, Force, Force]] | None] | None = Field(
        default=None, max_length=MAX_PHALANGES,
        description="per phalanx, a line contact's two end forces [[alpha1, beta1, gamma1], [alpha2, beta2, gamma2]] "
                    "(p1 nearer the phalanx's start), null elsewhere (docs/contract.md, convex objects)")
    junctions: list[Any] | None = Field(default=None, description="ignored: the verifier recomputes them")

    @model_validator(mode="after")
    def _tangential_length(self) -> FingerControls:
        if self.tangential is not None and len(self.tangential) != len(self.alpha):
            raise ValueError(f"tangential: needs one [beta, gamma] pair per phalanx, {len(self.alpha)} "
                             f"(got {len(self.tangential)})")
        if self.ends is not None and len(self.ends) != len(self.alpha):
            raise ValueError(f"ends: needs one entry (null or two end forces) per phalanx, {len(self.alpha)} "
                             f"(got {len(self.ends)})")
        return self


class GraspSpec(_Frozen):
    """A grasp as the verifier reads it: one entry of a result's ``grasps``."""

    model_config = ConfigDict(frozen=True, extra="ignore", allow_inf_nan=False)
    fingers: list[FingerControls] = Field(min_length=1, max_length=MAX_FINGERS)
    object: Object | None = Field(default=None, description=(
        "where the object is held (docs/contract.md, free pose): the problem's object placed, without free; "
        "null: at the problem's pose"))
    pose_distance: Finite | None = Field(default=None, ge=0.0, description=(
        "the distance of object from the problem's pose (docs/contract.md, free pose)"))
    approach: list[Stage] | None = Field(
        default=None, max_length=MAX_STAGES,
        description="a schedule from rest to this grasp (docs/contract.md, approach): the verifier certifies it")


def parse_problem(data: Problem | dict[str, Any]) -> Problem:
    if isinstance(data, Problem):
        return data
    return Problem.model_validate(data)


def parse_grasp(data: GraspSpec | dict[str, Any]) -> GraspSpec:
    if isinstance(data, GraspSpec):
        return data
    return GraspSpec.model_validate(data)
