"""The problem schema (docs/conventions.md, docs/contract.md), validated once and immutable.

Every model forbids unknown fields and non-finite numbers, so a typo or a NaN is rejected
with the field's path and the rule it broke (see :func:`format_validation_error`).
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from .methods import AUTO, OBJECTIVES, SOLVERS, method_info, method_names

#: Hard limits, enforced by the schema and documented in the README.
MAX_PHALANGES = 40
MAX_FINGERS = 10
MAX_TIME_LIMIT_S = 300.0
MAX_SOLUTIONS = 50
MAX_NAME_LENGTH = 64
MAX_FRICTION = 100.0
#: a length unit far outside this range underflows the geometry (5e-324 gave NaN radii)
MIN_SCALE = 1e-6
MAX_SCALE = 1e6
BRUTEFORCE_MAX_K = method_info("bruteforce").max_phalanges

Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class Finger(_Frozen):
    """One planar finger (docs/conventions.md, fingers)."""

    name: str = Field(min_length=1, max_length=MAX_NAME_LENGTH)
    rho: Finite = Field(gt=1.0, description="scaling ratio between consecutive phalanges, > 1")
    omega: Finite = Field(gt=0.0, lt=math.pi, description="fixed rotation angle (rad), 0 < omega < pi")
    phalanges: int = Field(ge=1, le=MAX_PHALANGES, description="number K of phalanges, 1..40")
    lengths: Literal["geometric", "fibonacci"] | list[Finite] = Field(
        default="geometric",
        description='"geometric" (scale*rho^-k), "fibonacci" (scale*F_k*rho^-k) or K positive lengths',
    )
    scale: Finite = Field(default=1.0, ge=MIN_SCALE, le=MAX_SCALE,
                          description="length unit multiplying the law, 1e-6..1e6")
    base: tuple[Finite, Finite, Finite] = Field(default=(0.0, 0.0, 0.0), description="first junction x_0")
    heading: Finite = Field(default=0.0, description="angle of the un-rotated finger direction (rad)")
    curl: Literal["cw", "ccw"] = Field(default="cw", description="cw: rotations by e^{-i omega}")
    friction: Finite | None = Field(
        default=None, ge=0.0, description="Coulomb coefficient of this finger's contacts (overrides options.friction)"
    )

    @field_validator("lengths")
    @classmethod
    def _positive_lengths(cls, value: Any) -> Any:
        if isinstance(value, list):
            for k, length in enumerate(value, start=1):
                if not length > 0:
                    raise ValueError(f"phalanx {k} length must be > 0 (got {length})")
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


class Circle(_Frozen):
    """A disc in the plane z (docs/conventions.md, objects)."""

    shape: Literal["circle"]
    center: tuple[Finite, Finite]
    radius: Finite = Field(gt=0.0)
    z: Finite = 0.0

    @property
    def center_c(self) -> complex:
        return complex(self.center[0], self.center[1])

    @property
    def center_3d(self) -> tuple[float, float, float]:
        return (self.center[0], self.center[1], self.z)

    def meets_plane(self, z: float, tol: float) -> bool:
        return abs(z - self.z) <= tol


class Cylinder(_Frozen):
    """A solid right cylinder with axis parallel to z (docs/conventions.md, objects)."""

    shape: Literal["cylinder"]
    center: tuple[Finite, Finite]
    radius: Finite = Field(gt=0.0)
    z_min: Finite
    z_max: Finite

    @model_validator(mode="after")
    def _ordered(self) -> Cylinder:
        if self.z_min > self.z_max:
            raise ValueError(f"z_min must be <= z_max (got z_min={self.z_min}, z_max={self.z_max})")
        return self

    @property
    def center_c(self) -> complex:
        return complex(self.center[0], self.center[1])

    @property
    def center_3d(self) -> tuple[float, float, float]:
        return (self.center[0], self.center[1], 0.5 * (self.z_min + self.z_max))

    def meets_plane(self, z: float, tol: float) -> bool:
        return self.z_min - tol <= z <= self.z_max + tol


Object = Annotated[Circle | Cylinder, Field(discriminator="shape")]

#: "auto" and every registered method (planner.methods: the one list of methods)
Method = Literal[(AUTO, *method_names())]  # type: ignore[valid-type]
Objective = Literal[OBJECTIVES]  # type: ignore[valid-type]
Solver = Literal[SOLVERS]  # type: ignore[valid-type]

Vec3 = tuple[Finite, Finite, Finite]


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


class Problem(_Frozen):
    """A hand, an object and options (docs/contract.md)."""

    name: str = Field(default="problem", min_length=1, max_length=MAX_NAME_LENGTH)
    description: str | None = Field(default=None, max_length=4000)
    hand: Hand
    object: Object
    options: Options = Options()
    expected: dict[str, Any] | None = Field(default=None, description="known answer (problem files)")

    @model_validator(mode="after")
    def _radius_above_tolerance(self) -> Problem:
        if self.object.radius <= self.options.tolerance:
            raise ValueError(
                f"object.radius must be larger than options.tolerance ({self.object.radius} <= "
                f"{self.options.tolerance}): tangency is decided within the tolerance"
            )
        return self

    @model_validator(mode="after")
    def _planar_load(self) -> Problem:
        """A circle is planar: it takes only fx, fy and mz (docs/conventions.md, friction)."""
        if self.object.shape == "circle":
            load = self.options.load
            for path, value in (("force.2", load.force[2]), ("moment.0", load.moment[0]),
                                ("moment.1", load.moment[1])):
                if value != 0.0:
                    raise ValueError(f"options.load.{path}: a circle is planar and takes only fx, fy and mz "
                                     f"(got {value}); use a cylinder for a 3-D load")
        return self

    @model_validator(mode="after")
    def _method_fits(self) -> Problem:
        """The hands and options a method accepts are its registry entry's (e.g. bruteforce: one
        finger, K <= 14; milp: no friction)."""
        if self.options.method == AUTO:
            return self
        inter = [f for f in self.hand.fingers if self.interacting(f)]
        info = method_info(self.options.method)
        why = info.accepts(len(inter), max((f.phalanges for f in inter), default=0))
        if why is None:
            why = info.supports(self.options.objective, self.has_friction, self.has_load)
        if why is not None:
            raise ValueError(f"options.method: {why}; use auto, enumeration or master")
        return self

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


class FingerControls(_Frozen):
    """One finger of a grasp: binary controls and force moduli."""

    name: str = Field(min_length=1, max_length=MAX_NAME_LENGTH)
    u: list[Bit] = Field(max_length=MAX_PHALANGES)
    v: list[Bit] = Field(max_length=MAX_PHALANGES)
    alpha: list[Finite] = Field(max_length=MAX_PHALANGES)
    tangential: list[tuple[Finite, Finite]] | None = Field(
        default=None, max_length=MAX_PHALANGES,
        description="per phalanx [beta, gamma]: tangential force components (docs/conventions.md); default zeros")
    junctions: list[Any] | None = Field(default=None, description="ignored: the verifier recomputes them")

    @model_validator(mode="after")
    def _tangential_length(self) -> FingerControls:
        if self.tangential is not None and len(self.tangential) != len(self.alpha):
            raise ValueError(f"tangential: needs one [beta, gamma] pair per phalanx, {len(self.alpha)} "
                             f"(got {len(self.tangential)})")
        return self


class GraspSpec(_Frozen):
    """A grasp as the verifier reads it: one entry of a result's ``grasps``."""

    model_config = ConfigDict(frozen=True, extra="ignore", allow_inf_nan=False)
    fingers: list[FingerControls] = Field(min_length=1, max_length=MAX_FINGERS)


def _user_path(loc: tuple) -> list:
    """The error's path as the user wrote it: without pydantic's union tags (``object.circle.radius``
    is the JSON key ``object.radius``; ``lengths.list[...]`` is ``lengths``)."""
    out: list = []
    for p in loc:
        if out and out[-1] == "object" and p in ("circle", "cylinder"):
            continue  # the discriminated union's tag
        if isinstance(p, str) and (p.startswith(("literal[", "list[", "function-", "tuple[")) or p in ("float", "int")):
            continue
        out.append(p)
    return out


_PATH_IN_MESSAGE = re.compile(r"^([A-Za-z_]\w*(?:\.\w+)*): (.*)$", re.S)


def format_validation_error(err: ValidationError) -> str:
    """One line per problem: ``field.path: rule``. A rule checked across fields (a model
    validator) names its field at the start of its message: that path is the line's field."""
    lines = []
    for e in err.errors():
        loc = ".".join(str(p) for p in _user_path(e["loc"])) or "(root)"
        msg = e["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        hit = _PATH_IN_MESSAGE.match(msg)
        if hit and loc in ("(root)", "body"):
            loc, msg = hit.group(1), hit.group(2)
        lines.append(f"{loc}: {msg}")
    return "\n".join(lines)


def parse_problem(data: Problem | dict[str, Any]) -> Problem:
    if isinstance(data, Problem):
        return data
    return Problem.model_validate(data)


def parse_grasp(data: GraspSpec | dict[str, Any]) -> GraspSpec:
    if isinstance(data, GraspSpec):
        return data
    return GraspSpec.model_validate(data)
