"""The object's pose (docs/contract.md, free pose): its reference point, angle and radius, the
distance between two poses and whether a placed object lies in a problem's free region. The one
rule that the planner (planner.solve.free_pose) and the verifier (the ``pose`` check) apply."""

from __future__ import annotations

import math
from typing import Any

#: how far a grasp's pose_distance may be from the one recomputed from its object
DISTANCE_RTOL = 1e-9


def wrap(angle: float, period: float = 2.0 * math.pi) -> float:
    """``angle`` into ``(-period / 2, period / 2]``."""
    half = 0.5 * period
    x = math.fmod(angle + half, period)
    if x <= 0.0:
        x += period
    return x - half


def angle_period(obj: Any) -> float | None:
    """The period of the object's look under rotation (an ellipse: pi; a polygon: 2 pi), None
    when it has no angle (a circle, a cylinder, a round ellipse)."""
    if obj.shape in ("circle", "cylinder"):
        return None
    if obj.shape in ("ellipse", "elliptic_cylinder"):
        return None if obj.semi_axes[0] == obj.semi_axes[1] else math.pi
    return 2.0 * math.pi


def near_miss_regions(obj: Any) -> list[dict[str, float]]:
    """The regions a fixed pose's near miss searches, the first a method plans (docs/contract.md,
    near miss): the box of half-width the object's size about its reference point, at any angle
    where the shape has one (a polygon, a non-round ellipse, their extrusions); then the box alone
    (a fallback for a shape with an angle that no method plans: today none)."""
    box = {"center": float(obj.size)}
    return [{**box, "angle": math.pi}, box] if angle_period(obj) is not None else [box]


def reference_point(obj: Any) -> complex:
    """A circle's, cylinder's or ellipse's centre; a polygon's or prism's area centroid as placed."""
    return complex(obj.center_c)


def free_region_error(obj: Any, bound: float) -> str | None:
    """The first rule an object's free region breaks (docs/contract.md, free pose), or None: a
    key above 0 that the shape has no use for (an angle where it has none, a radius where it is
    no disc of its own radius), then the centre box within ``+-bound``. A zero is what a dump of
    the region writes, so it is never refused."""
    free = obj.free
    allowed = ["center", *(["angle"] if angle_period(obj) is not None else []),
               *(["radius"] if obj.shape in ("circle", "cylinder") else [])]
    for key in ("angle", "radius"):
        if getattr(free, key) != 0.0 and key not in allowed:
            if key == "angle" and obj.shape in ("ellipse", "elliptic_cylinder"):
                return ("object.free.angle: a round ellipse (a = b) looks the same at every angle: leave the "
                        "angle out")
            return f"object.free.{key}: a {obj.shape} has no {key} to free (it takes {', '.join(allowed)})"
    wx, wy = free.half_widths
    c = reference_point(obj)
    for axis, x, w in ((0, c.real, wx), (1, c.imag, wy)):
        if abs(x) + w > bound:
            return f"object.free.center: the box reaches {abs(x) + w:g} on axis {axis}, beyond +-{bound:g}"
    return None


def turn_of(given: Any, angle: float) -> float:
    """How far the angle ``angle`` is turned from the given object's: ``wrap(phi' - phi)`` over
    the shape's period (0 for a shape without an angle)."""
    period = angle_period(given)
    return 0.0 if period is None else wrap(float(angle) - float(given.angle), period)


def turn_allowed(given: Any, turn: float, tol: float) -> bool:
    """Whether a turn (:func:`turn_of`) lies in the given object's free angle range, judged with
    ``tol`` slack (``wa >= pi``: any angle; no region: only 0)."""
    free = given.free
    if free is None:
        return turn == 0.0
    return free.any_angle or abs(turn) <= free.angle + tol


def pose_distance(given: Any, found: Any) -> float:
    """``sqrt(|C' - C|^2 + (R wrap(phi' - phi))^2)``, R the given object's size; no angle term
    for a shape without one."""
    d = abs(reference_point(found) - reference_point(given))
    if angle_period(given) is None:
        return float(d)
    return float(math.hypot(d, given.size * turn_of(given, found.angle)))


def radius_change(given: Any, found: Any) -> float:
    """``|r' - r|`` of a circle's or cylinder's found radius (0 for the other shapes)."""
    if getattr(given, "shape", None) not in ("circle", "cylinder") or found is None:
        return 0.0
    r = found.get("radius") if isinstance(found, dict) else getattr(found, "radius", None)
    return 0.0 if r is None else abs(float(r) - float(given.radius))


def nearest_order(keys: list[tuple[float, float]], tol: float) -> list[int]:
    """The order of ``nearest`` answers by their (primary, secondary) keys: the pose distance
    and the radius change (a nearest radius: the other way round). Those whose primary is
    within ``tol`` of the least come first, the smaller secondary first (docs/contract.md, free
    pose: among distances equal within tol the smaller radius change first); then the others
    by primary, then secondary."""
    if not keys:
        return []
    least = min(k[0] for k in keys)
    return sorted(range(len(keys)), key=lambda i: (keys[i][0] > least + tol,
                                                   keys[i][1] if keys[i][0] <= least + tol else keys[i][0],
                                                   keys[i][0], keys[i][1]))


def fixed_fields(obj: Any) -> dict[str, Any]:
    """What a move leaves as it is: everything but the pose (centre or offset, angle, radius) and ``free``."""
    data = obj.model_dump(mode="json")
    for key in ("center", "offset", "angle", "radius", "free"):
        data.pop(key, None)
    return data


def region_violation(given: Any, found: Any, tol: float) -> str | None:
    """Why ``found`` is not ``given`` moved within ``given.free`` (judged with ``tol`` slack),
    or None. A fixed ``given`` (no ``free``) takes only itself."""
    if found.shape != given.shape:
        return f"the grasp's object is a {found.shape}, the problem's a {given.shape}"
    if found.free is not None:
        return "the grasp's object is a placed object: it has no free region"
    a, b = fixed_fields(given), fixed_fields(found)
    for key in sorted(set(a) | set(b)):
        if a.get(key) != b.get(key):
            return (f"the grasp's object changes {key} ({b.get(key)!r}; the problem's {a.get(key)!r}): "
                    "only the pose moves")
    free = given.free
    if free is None:
        if found.model_dump(mode="json", exclude={"free"}) != given.model_dump(mode="json", exclude={"free"}):
            return "the problem's pose is fixed: the grasp's object must be the problem's"
        return None
    wx, wy = free.half_widths
    d = reference_point(found) - reference_point(given)
    if abs(d.real) > wx + tol or abs(d.imag) > wy + tol:
        return (f"the object's reference point moved by ({d.real:.6g}, {d.imag:.6g}), outside the region's box "
                f"(+-{wx:g}, +-{wy:g})")
    if angle_period(given) is not None:
        turn = turn_of(given, found.angle)
        if not turn_allowed(given, turn, tol):
            return f"the object turned by {turn:.6g} rad, outside the region's +-{free.angle:g}"
    elif getattr(found, "angle", 0.0) != getattr(given, "angle", 0.0):
        return "the object has no angle to turn"
    if given.shape in ("circle", "cylinder"):
        if abs(float(found.radius) - float(given.radius)) > free.radius + tol:
            return (f"the object's radius {float(found.radius):.9g} is outside the region's "
                    f"{float(given.radius):g} +- {free.radius:g}")
    return None


def moved(given: Any, center: complex, angle: float | None = None, radius: float | None = None) -> dict[str, Any]:
    """``given`` placed with its reference point at ``center`` (and ``angle``, ``radius``), as
    JSON without ``free``: a polygon's offset moves its centroid there."""
    data = given.model_dump(mode="json")
    data.pop("free", None)
    if given.shape in ("polygon", "prism"):
        if angle is not None:
            data["angle"] = float(angle)
        probe = type(given).model_validate({**data, "offset": [0.0, 0.0]})
        off = center - complex(probe.center_c)
        data["offset"] = [off.real, off.imag]
    else:
        data["center"] = [center.real, center.imag]
        if angle is not None and "angle" in data:
            data["angle"] = float(angle)
    if radius is not None and "radius" in data:
        data["radius"] = float(radius)
    return data
