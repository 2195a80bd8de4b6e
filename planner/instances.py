"""A fixed, seeded instance set for the benchmark: graspable and ungraspable cases mixed.

Per K (one finger, rho = 2, omega = 2 pi / 3, as in docs/milp.md): the primary circle, its
images under random prefix maps (Proposition 19), circles tangent to three phalanx lines of
random configurations, near misses (radius +-2 %), the primary circle scaled by 0.9, and
random circles. Two opposing fingers and the five-finger cylinder have their own builders.
"""

from __future__ import annotations

import math

import numpy as np

from planner.geometry import line_intersection, point_line_distance
from planner.geometry.kinematics import junctions
from planner.model.schema import MAX_COORDINATE, Finger

W = 2 * math.pi / 3
PRIMARY_C = complex(-0.25, -0.28867513459481287)
PRIMARY_R = 0.07216878364870324


def finger_dict(k: int, name: str = "f", rho: float = 2.0, omega: float = W, **kw) -> dict:
    return {"name": name, "rho": rho, "omega": omega, "phalanges": k, **kw}


def circle_problem(name: str, fingers: list[dict], center: complex, radius: float, time_limit: float = 30.0) -> dict:
    return {
        "name": name,
        "hand": {"fingers": fingers},
        "object": {"shape": "circle", "center": [center.real, center.imag], "radius": radius},
        "options": {"time_limit": time_limit},
    }


def _prepend(x: complex, u: int, v: int, rho: float = 2.0, omega: float = W) -> complex:
    return np.exp(-1j * v * omega) * (u + x) / rho


def _incircle(p: list[complex], d: list[complex]) -> tuple[complex, float] | None:
    """Circle tangent to three lines (point, direction): the incircle of their triangle."""
    a = line_intersection(p[0], d[0], p[1], d[1])
    b = line_intersection(p[1], d[1], p[2], d[2])
    c = line_intersection(p[2], d[2], p[0], d[0])
    if a is None or b is None or c is None:
        return None
    la, lb, lc = abs(b - c), abs(c - a), abs(a - b)
    s = la + lb + lc
    if s < 1e-9:
        return None
    center = (la * a + lb * b + lc * c) / s
    r = float(point_line_distance(center, p[0], p[0] + d[0]))
    if r < 1e-4:
        return None
    return center, r


def _random_pattern(rng: np.random.Generator, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random controls ``(u, v)`` of K phalanges and the indices of the extended ones."""
    u = rng.integers(0, 2, k)
    v = rng.integers(0, 2, k)
    return u, v, np.flatnonzero(u)


def single_finger(k: int, per_kind: int = 2, seed: int = 0, rho: float = 2.0, omega: float = W) -> list[dict]:
    """One finger (geometric law, base 0, heading 0, cw) and circles of every kind above."""
    from planner.theory import primary_circle

    rng = np.random.default_rng(1000 * k + seed)
    out: list[dict] = []
    fd = finger_dict(k, rho=rho, omega=omega)
    f = Finger.model_validate(fd)
    pc = primary_circle(f)
    if pc.exists and pc.center is not None:
        pcc = complex(pc.center)
        out.append(circle_problem(f"K{k}-primary", [fd], pcc, pc.radius))
        out.append(circle_problem(f"K{k}-primary-x0.9", [fd], pcc, pc.radius * 0.9))
        for i in range(per_kind):
            depth = int(rng.integers(1, max(2, k - 2)))
            if k - depth >= (pc.min_phalanges or k + 1):
                c, r = pcc, pc.radius
                for _ in range(depth):
                    u, v = int(rng.integers(0, 2)), int(rng.integers(0, 2))
                    c, r = _prepend(c, u, v, rho, omega), r / rho
                out.append(circle_problem(f"K{k}-child{i}", [fd], c, r))
    tries = 0
    made = 0
    while made < per_kind and tries < 200:
        tries += 1
        u, v, ext = _random_pattern(rng, k)
        if len(ext) < 3:
            continue
        pick = np.sort(rng.choice(ext, 3, replace=False))
        x = junctions(f, u, v)
        lines = [(x[j], x[j + 1] - x[j]) for j in pick]
        circ = _incircle([p for p, _ in lines], [d for _, d in lines])
        if circ is None:
            continue
        c, r = circ
        if max(abs(c.real), abs(c.imag), r) > MAX_COORDINATE:  # nearly parallel lines: not a problem
            continue
        out.append(circle_problem(f"K{k}-tangent{made}", [fd], c, r))
        made += 1
        if made <= 1:
            out.append(circle_problem(f"K{k}-tangent{made - 1}+2%", [fd], c, r * 1.02))
            out.append(circle_problem(f"K{k}-tangent{made - 1}-2%", [fd], c, r * 0.98))
    for i in range(per_kind):
        c = complex(rng.uniform(-0.6, 1.1), rng.uniform(-0.9, 0.4))
        out.append(circle_problem(f"K{k}-random{i}", [fd], c, float(rng.uniform(0.02, 0.2))))
    return out


def two_fingers(k: int, count: int = 6, seed: int = 0, spread: float = math.pi / 3) -> list[dict]:
    """A thumb (ccw) and an index (cw) sharing their base in z = 0, leaving it at +-spread from
    the +y axis and curling towards it, so the thumb is the index's mirror image in the y axis.
    Circles centred on that axis and tangent to the lines of two phalanges of a random index
    configuration (and so to their mirror images), plus -2 % near misses: graspable and
    ungraspable cases mixed."""
    rng = np.random.default_rng(77 + k + seed)
    thumb = finger_dict(k, "thumb", curl="ccw", heading=math.pi / 2 - spread)
    index = finger_dict(k, "index", curl="cw", heading=math.pi / 2 + spread)
    f = Finger.model_validate(index)
    out: list[dict] = []
    tries = 0
    while len(out) < count and tries < 500:
        tries += 1
        u, v, ext = _random_pattern(rng, k)
        if len(ext) < 2:
            continue
        k1, k2 = np.sort(rng.choice(ext, 2, replace=False))
        x = junctions(f, u, v)
        # signed distance of c = i y to the line of phalanx j: cross(d, c - p) = a_j + b_j y
        ab = []
        for j in (k1, k2):
            p, d = x[j], (x[j + 1] - x[j]) / abs(x[j + 1] - x[j])
            ab.append(((np.conj(d) * (-p)).imag, (np.conj(d) * 1j).imag))
        (a1, b1), (a2, b2) = ab
        for sgn in (1.0, -1.0):
            den = b1 - sgn * b2
            if abs(den) < 1e-9:
                continue
            y = (sgn * a2 - a1) / den
            r = abs(a1 + b1 * y)
            if 1e-3 < r < 0.5 and y > 0:
                c = complex(0.0, y)
                i = len(out)
                out.append(circle_problem(f"two-K{k}-{i}", [thumb, index], c, r))
                if len(out) < count:
                    out.append(circle_problem(f"two-K{k}-{i}-2%", [thumb, index], c, r * 0.98))
                break
    return out[:count]


def five_finger_cylinder(k: int, delta: float = 0.25) -> list[dict]:
    """Seed 000 Section 6.3: omega = pi/2, rho = 2, five fingers on z = delta (h - 1), the
    cylinder with section f_3(O_omega), plus a slightly larger (ungraspable?) one."""
    from planner.theory import primary_circle

    fingers = [{"name": f"f{h}", "rho": 2.0, "omega": math.pi / 2, "phalanges": k, "base": [0.0, 0.0, delta * (h - 1)]}
               for h in range(1, 6)]
    pc = primary_circle(Finger.model_validate(dict(fingers[0], phalanges=max(k, 8))))
    c = complex(pc.center)
    c3 = (1 + c) / 2.0
    r3 = pc.radius / 2.0
    out = []
    for name, rr in (("cyl-f3", r3), ("cyl-f3+5%", r3 * 1.05)):
        out.append({
            "name": name, "hand": {"fingers": fingers},
            "object": {"shape": "cylinder", "center": [c3.real, c3.imag], "radius": rr, "z_min": 0.0,
                       "z_max": delta * 4},
            "options": {"time_limit": 30.0},
        })
    return out


RING_R = 0.8


def soft_ring_hand(n_fingers: int, k: int, seed: int = 0, tolerance: float | None = None,
                   time_limit: float = 20.0, ring: float = RING_R, radius: float = 0.35) -> dict:
    """A hand of ``n_fingers`` coplanar fingers on a ring around a circle, with soft contacts.

    The regime of compliant fingertips (``tolerance`` 1e-3 to 1e-2, drawn when not given):
    many configurations of every finger touch the object, and the fingers' reaches overlap, so
    the choice of one configuration per finger is decided by joint equilibrium and by crossing.
    Bases on a ring of radius ``ring`` around the circle of radius ``radius`` at the origin,
    headings tangential (the circle on the curling side), rho in [1.4, 1.7], omega in
    [pi/3, 2pi/3], a finger's total length about 1.2; seeded, so the set is fixed.
    """
    rng = np.random.default_rng(9000 + 97 * n_fingers + 13 * k + seed)
    tol = float(tolerance if tolerance is not None else 10 ** rng.uniform(-3, -2))
    fingers = []
    for i in range(n_fingers):
        theta = 2 * math.pi * i / n_fingers + rng.uniform(-0.25, 0.25) * 2 * math.pi / n_fingers
        rho = float(rng.uniform(1.4, 1.7))
        omega = float(rng.uniform(math.pi / 3, 2 * math.pi / 3))
        total = sum(rho ** -j for j in range(1, k + 1))
        base = ring * complex(math.cos(theta), math.sin(theta))
        heading = theta + 1.5 * math.pi + float(rng.uniform(-0.35, 0.1))  # circle on the cw side
        fingers.append({"name": f"f{i}", "rho": rho, "omega": omega, "phalanges": k,
                        "scale": 1.2 / total, "base": [base.real, base.imag, 0.0], "heading": heading})
    return {
        "name": f"ring{n_fingers}-K{k}-s{seed}",
        "hand": {"fingers": fingers},
        "object": {"shape": "circle", "center": [0.0, 0.0], "radius": radius},
        "options": {"time_limit": time_limit, "tolerance": tol},
    }


def soft_cylinder_hand(k: int, seed: int = 0, tolerance: float | None = None, time_limit: float = 20.0,
                       ring: float = RING_R, radius: float = 0.35, n_fingers: int = 5, planes: int = 3) -> dict:
    """``n_fingers`` fingers on ``planes`` parallel planes (z from 0 to 0.6, finger i on plane
    i mod planes) on a ring of radius ``ring`` around a cylinder (soft contacts): fingers on
    separate planes never cross, so joint equilibrium of forces and 3-D moments decides. The
    five-finger, three-plane hands are the benchmark's ``cyl5x3`` family."""
    offset = 0 if (n_fingers, planes) == (5, 3) else 1000 * n_fingers + 100 * planes
    rng = np.random.default_rng(7000 + offset + 13 * k + seed)
    tol = float(tolerance if tolerance is not None else 10 ** rng.uniform(-3, -2))
    heights = [0.6 * p / (planes - 1) for p in range(planes)] if planes > 1 else [0.0]
    fingers = []
    for i in range(n_fingers):
        jitter = rng.uniform(-0.3, 0.3)
        theta = 2 * math.pi * i / n_fingers + (jitter if n_fingers == 5 else jitter * 5 / n_fingers)
        rho = float(rng.uniform(1.4, 1.7))
        omega = float(rng.uniform(math.pi / 3, 2 * math.pi / 3))
        total = sum(rho ** -j for j in range(1, k + 1))
        base = ring * complex(math.cos(theta), math.sin(theta))
        heading = theta + 1.5 * math.pi + float(rng.uniform(-0.35, 0.1))
        fingers.append({"name": f"f{i}", "rho": rho, "omega": omega, "phalanges": k, "scale": 1.2 / total,
                        "base": [base.real, base.imag, heights[i % planes]], "heading": heading})
    return {
        "name": f"cyl{n_fingers}x{planes}-K{k}-s{seed}",
        "hand": {"fingers": fingers},
        "object": {"shape": "cylinder", "center": [0.0, 0.0], "radius": radius, "z_min": 0.0, "z_max": 0.6},
        "options": {"time_limit": time_limit, "tolerance": tol},
    }


def random_soft_hand(seed: int) -> dict:
    """One hand of a seeded random family for cross-checks: 2-4 coplanar fingers on a ring (or,
    every fourth seed, five fingers on three planes around a cylinder), K = 6..10, soft
    tolerance 2e-3..1e-2 (at 1e-6 random geometry almost never touches), bases 0.05..0.3 off
    the object: about 40 % of them are graspable."""
    rng = np.random.default_rng(50_000 + seed)
    n = int(rng.integers(2, 5))
    k = int(rng.integers(6, 11))
    tol = float(10 ** rng.uniform(-2.7, -2))
    radius = float(rng.uniform(0.2, 0.45))
    ring = radius + float(rng.uniform(0.05, 0.3))
    if seed % 4 == 3:
        return soft_cylinder_hand(k, seed, tolerance=tol, ring=ring, radius=radius, time_limit=30.0)
    return soft_ring_hand(n, k, seed, tolerance=tol, ring=ring, radius=radius, time_limit=30.0)


def with_friction(data: dict, mu: float, load: tuple[float, ...] | None = None, tag: str = "") -> dict:
    """A copy of a problem with Coulomb friction ``mu`` and optionally a load (fx, fy, fz, mx, my, mz)."""
    out = {**data, "name": f"{data['name']}{tag}", "options": dict(data.get("options") or {})}
    out["options"]["friction"] = mu
    if load is not None:
        out["options"]["load"] = {"force": list(load[:3]), "moment": list(load[3:])}
    return out


def friction_set(size: str, per_kind: int = 2) -> list[dict]:
    """The friction and load instances of the bench (docs/conventions.md, friction), ``fric-K12``, ``fric-two-K8``
    and ``fric-cyl-K6``: each base instance with mu = 0.3 and load-free, and again with a small
    planar push (one finger, two fingers) or, for the five-finger cylinder (mu = 0.5), its weight
    (0, 0, -1) along the axis."""
    if size.startswith("fric-two-K"):
        base = two_fingers(int(size[10:]), count=6 * per_kind)
        push: tuple[float, ...] = (0.0, -0.2, 0.0, 0.0, 0.0, 0.0)
        mu = 0.3
    elif size.startswith("fric-cyl-K"):
        base = five_finger_cylinder(int(size[10:]))
        push, mu = (0.0, 0.0, -1.0, 0.0, 0.0, 0.0), 0.5
    else:
        base = single_finger(int(size[6:]), per_kind=per_kind)
        push, mu = (0.05, 0.0, 0.0, 0.0, 0.0, 0.0), 0.3
    out = []
    for d in base:
        out.append(with_friction(d, mu, tag=f"-mu{mu:g}"))
        out.append(with_friction(d, mu, push, tag=f"-mu{mu:g}-load"))
    return out


# ----------------------------------------------------------------------------------------------
# convex objects beyond the circle (docs/contract.md, convex objects): the bench's and the
# cross-checks' generators, objects built flush with or tangent to a finger's phalanges


def regular_polygon(n: int, radius: float, center: complex = 0j, angle: float = 0.0) -> list[list[float]]:
    """The vertices of a regular n-gon (counter-clockwise) of circumradius ``radius``."""
    pts = [center + radius * complex(math.cos(angle + 2 * math.pi * i / n), math.sin(angle + 2 * math.pi * i / n))
           for i in range(n)]
    return [[p.real, p.imag] for p in pts]


def circumscribed_polygon(center: complex, r: float, normals: list[float]) -> list[list[float]]:
    """The polygon whose edges are tangent to the circle (center, r) with outward normal angles
    ``normals`` (every gap below pi), counter-clockwise."""
    th = sorted(float(t) % (2 * math.pi) for t in normals)
    out = []
    for i, t1 in enumerate(th):
        t2 = th[(i + 1) % len(th)] + (2 * math.pi if i + 1 == len(th) else 0.0)
        mid, half = 0.5 * (t1 + t2), 0.5 * (t2 - t1)
        p = center + r * complex(math.cos(mid), math.sin(mid)) / math.cos(half)
        out.append([p.real, p.imag])
    return out


def _tangent_lines(rng: np.random.Generator, f: Finger, k: int) -> tuple[tuple[int, ...], tuple[int, ...], complex,
                                                                         float, list[complex]] | None:
    """A random configuration of ``f`` and the incircle of three of its phalanges' lines, with
    the outward normals of the three tangent points."""
    u, v, ext = _random_pattern(rng, k)
    if len(ext) < 3:
        return None
    pick = np.sort(rng.choice(ext, 3, replace=False))
    x = junctions(f, u, v)
    lines = [(x[j], x[j + 1] - x[j]) for j in pick]
    circ = _incircle([p for p, _ in lines], [d for _, d in lines])
    if circ is None:
        return None
    c, r = circ
    feet = []
    for p, d in lines:
        t = ((c - p) * d.conjugate()).real / abs(d) ** 2
        feet.append(p + t * d)
    return tuple(int(b) for b in u), tuple(int(b) for b in v), c, r, feet


def shape_problem(name: str, fingers: list[dict], obj: dict, tolerance: float = 1e-6,
                  time_limit: float = 30.0) -> dict:
    return {"name": name, "hand": {"fingers": fingers}, "object": obj,
            "options": {"time_limit": time_limit, "tolerance": tolerance}}


def ellipse_in_lines(rng: np.random.Generator, c: complex, r: float, feet: list[complex],
                     stretch: tuple[float, float] = (0.6, 1.6)) -> dict | None:
    """An ellipse tangent to the three lines whose incircle is (c, r) with tangent points
    ``feet``: the incircle of an affine image of their triangle, mapped back (tangency is
    affine)."""
    s = float(rng.uniform(*stretch))
    psi = float(rng.uniform(0, math.pi))
    rot = complex(math.cos(psi), math.sin(psi))

    def fwd(z: complex) -> complex:  # stretch by s along psi
        w = z * rot.conjugate()
        return complex(w.real * s, w.imag) * rot

    # the three lines through the feet, perpendicular to the radius there
    lines = [(q, (q - c) * 1j) for q in feet]
    img = [(fwd(p), fwd(p + d) - fwd(p)) for p, d in lines]
    got = _incircle([p for p, _ in img], [d for _, d in img])
    if got is None:
        return None
    c2, r2 = got
    cw = c2 * rot.conjugate()
    center = complex(cw.real / s, cw.imag) * rot
    return {"shape": "ellipse", "center": [center.real, center.imag], "semi_axes": [r2 / s, r2], "angle": psi}


def shape_single_finger(k: int, count: int = 8, seed: int = 0) -> list[dict]:
    """One finger (geometric law, rho 2, omega 2 pi / 3) and polygons and ellipses tangent to
    the lines of three of its phalanges (flush edges: built to be graspable), their -2 %
    shrunk copies (near misses) and random ones."""
    rng = np.random.default_rng(4242 + 31 * k + seed)
    fd = finger_dict(k)
    f = Finger.model_validate(fd)
    out: list[dict] = []
    tries = 0
    while len(out) < count and tries < 50 * count:
        tries += 1
        got = _tangent_lines(rng, f, k)
        if got is None:
            continue
        _u, _v, c, r, feet = got
        normals = [math.atan2((q - c).imag, (q - c).real) for q in feet]
        extra = [float(t) for t in rng.uniform(0, 2 * math.pi, int(rng.integers(0, 4)))]
        kind = len(out) % 4
        if kind in (0, 1):
            obj = {"shape": "polygon", "vertices": circumscribed_polygon(c, r, normals + extra)}
            if kind == 1:  # a near miss: the same polygon shrunk by 2 % about the incircle's centre
                obj["vertices"] = [[c.real + 0.98 * (x - c.real), c.imag + 0.98 * (y - c.imag)]
                                   for x, y in obj["vertices"]]
        elif kind == 2:
            obj = ellipse_in_lines(rng, c, r, feet)
            if obj is None:
                continue
        else:
            center = complex(rng.uniform(-0.6, 1.1), rng.uniform(-0.9, 0.4))
            if rng.uniform() < 0.5:
                obj = {"shape": "polygon", "vertices": regular_polygon(int(rng.integers(3, 7)),
                                                                       float(rng.uniform(0.05, 0.3)), center,
                                                                       float(rng.uniform(0, 2 * math.pi)))}
            else:
                obj = {"shape": "ellipse", "center": [center.real, center.imag],
                       "semi_axes": [float(rng.uniform(0.05, 0.3)), float(rng.uniform(0.05, 0.3))],
                       "angle": float(rng.uniform(0, math.pi))}
        try:
            from planner.model.schema import parse_problem

            parse_problem(shape_problem("probe", [fd], obj))
        except ValueError:
            continue
        out.append(shape_problem(f"shape1-K{k}-{len(out)}-{obj['shape']}", [fd], obj))
    return out


def flush_fingers(vertices: list[list[float]], edges: list[int], rng: np.random.Generator, k: int,
                  z: float = 0.0) -> list[dict]:
    """Fingers whose first phalanx lies flush along the given edges of a convex polygon (from
    before the edge's start to around its end), curling towards the polygon; explicit lengths."""
    v = [complex(x, y) for x, y in vertices]
    out = []
    for n, i in enumerate(edges):
        a, b = v[i], v[(i + 1) % len(v)]
        d = (b - a) / abs(b - a)
        length = abs(b - a)
        start = a - d * length * float(rng.uniform(0.05, 0.3))
        first = length * float(rng.uniform(0.9, 1.4))
        lengths = [first] + [first * 0.5 ** j * float(rng.uniform(0.6, 1.0)) for j in range(1, k)]
        omega = float(rng.choice([math.pi / 3, math.pi / 2, 2 * math.pi / 3]))
        out.append({"name": f"f{n}", "rho": 2.0, "omega": omega, "phalanges": k, "lengths": lengths,
                    "base": [start.real, start.imag, z], "heading": math.atan2(d.imag, d.real), "curl": "ccw"})
    return out


def tangent_fingers(obj: dict, angles: list[float], rng: np.random.Generator, k: int) -> list[dict]:
    """Fingers whose first phalanx is tangent to an ellipse at the boundary points with these
    outward normal angles, running counter-clockwise past the tangent point."""
    from planner.model.schema import parse_problem

    sec = parse_problem({"hand": {"fingers": [finger_dict(1)]}, "object": obj}).object.section
    out = []
    for n, t in enumerate(angles):
        nrm = complex(math.cos(t), math.sin(t))
        p = sec.boundary_point(-nrm)  # the point with outward normal nrm
        d = nrm * 1j
        first = sec.size * float(rng.uniform(0.8, 1.4))
        start = p - d * first * float(rng.uniform(0.3, 0.7))
        lengths = [first] + [first * 0.5 ** j * float(rng.uniform(0.6, 1.0)) for j in range(1, k)]
        omega = float(rng.choice([math.pi / 3, math.pi / 2, 2 * math.pi / 3]))
        out.append({"name": f"f{n}", "rho": 2.0, "omega": omega, "phalanges": k, "lengths": lengths,
                    "base": [start.real, start.imag, 0.0], "heading": math.atan2(d.imag, d.real), "curl": "ccw"})
    return out


def _spanning_edges(normals: list[float], m: int, rng: np.random.Generator) -> list[int] | None:
    """``m`` edges whose outward normals positively span the plane (no open half plane holds them)."""
    from planner.geometry import balanced

    for _ in range(50):
        pick = sorted(rng.choice(len(normals), size=m, replace=False).tolist())
        if balanced(np.array([[normals[i] for i in pick]]), eps=0.0)[0]:
            return pick
    return None


def shape_multi_finger(count: int = 8, seed: int = 0, max_k: int = 3) -> list[dict]:
    """Two or three fingers flush with edges of a convex polygon whose normals span the plane
    (two on opposite edges of a regular 4- or 6-gon), or tangent to an ellipse (two at the ends
    of an axis, or three with friction): built to be graspable; a third of them with the object
    moved off a little (near misses), some with friction and a small load."""
    rng = np.random.default_rng(8080 + seed)
    out: list[dict] = []
    while len(out) < count:
        k = int(rng.integers(1, max_k + 1))
        mu = 0.0
        if len(out) % 2 == 0:
            m = int(rng.integers(2, 4))
            n = int(rng.choice([4, 6])) if m == 2 else int(rng.integers(3, 8))
            verts = regular_polygon(n, float(rng.uniform(0.3, 0.6)), 0j, float(rng.uniform(0, 2 * math.pi)))
            if m == 3:  # jitter the vertices a little (kept only if still strictly convex)
                jit = [[x * float(rng.uniform(0.92, 1.08)), y * float(rng.uniform(0.92, 1.08))] for x, y in verts]
                try:
                    from planner.model.schema import parse_problem

                    probe = {"hand": {"fingers": [finger_dict(1)]}, "object": {"shape": "polygon", "vertices": jit}}
                    parse_problem(probe)
                    verts = jit
                except ValueError:
                    pass
            obj = {"shape": "polygon", "vertices": verts}
            v = [complex(x, y) for x, y in verts]
            normals = [math.atan2(((v[(i + 1) % n] - v[i]) * -1j).imag, ((v[(i + 1) % n] - v[i]) * -1j).real)
                       for i in range(n)]
            edges = [0, n // 2] if m == 2 else _spanning_edges(normals, 3, rng)
            if edges is None:
                continue
            fingers = flush_fingers(verts, edges, rng, k)
        else:
            obj = {"shape": "ellipse", "center": [0.0, 0.0],
                   "semi_axes": [float(rng.uniform(0.35, 0.6)), float(rng.uniform(0.2, 0.33))],
                   "angle": float(rng.uniform(0, math.pi))}
            m = int(rng.integers(2, 4))
            if m == 2:  # the ends of the major axis (outward normals along it)
                angles = [obj["angle"], obj["angle"] + math.pi]
            else:
                base = float(rng.uniform(0, 2 * math.pi))
                angles = [base + 2 * math.pi * j / 3 + float(rng.uniform(-0.2, 0.2)) for j in range(3)]
                mu = 0.5
            fingers = tangent_fingers(obj, angles, rng, k)
        name = f"shapeN-{len(out)}-{obj['shape']}-{m}x{k}"
        if len(out) % 3 == 2:  # move the object off a little: near misses
            off = complex(*rng.uniform(-0.05, 0.05, 2))
            if obj["shape"] == "polygon":
                obj = {**obj, "offset": [off.real, off.imag]}
            else:
                obj = {**obj, "center": [obj["center"][0] + off.real, obj["center"][1] + off.imag]}
            name += "-moved"
        data = shape_problem(name, fingers, obj)
        if rng.uniform() < 0.25 and not mu:
            mu = float(rng.uniform(0.2, 0.6))
        if mu:
            load = None
            if rng.uniform() < 0.5:
                load = (float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.1, 0.1)), 0.0, 0.0, 0.0,
                        float(rng.uniform(-0.02, 0.02)))
            data = with_friction(data, mu, load, tag=f"-mu{mu:.2f}" + ("-load" if load else ""))
        out.append(data)
    return out


def shape_ring_hand(n_fingers: int, k: int, shape: str, seed: int = 0, tolerance: float | None = None,
                    time_limit: float = 20.0) -> dict:
    """:func:`soft_ring_hand` around a hexagon or an ellipse instead of the circle (the same
    fingers; the object's size about the circle's radius)."""
    data = soft_ring_hand(n_fingers, k, seed, tolerance, time_limit)
    radius = data["object"]["radius"]
    rng = np.random.default_rng(600 + seed)
    if shape == "hexagon":
        turn = float(rng.uniform(0, math.pi / 3))
        obj = {"shape": "polygon", "vertices": regular_polygon(6, radius * 1.05, 0j, turn)}
    else:
        obj = {"shape": "ellipse", "center": [0.0, 0.0], "semi_axes": [radius * 1.15, radius * 0.85],
               "angle": float(rng.uniform(0, math.pi))}
    return {**data, "name": f"ring{n_fingers}-{shape}-K{k}-s{seed}", "object": obj}


def prism_hand(k: int, seed: int = 0, tolerance: float | None = None, time_limit: float = 20.0) -> dict:
    """:func:`soft_cylinder_hand` (five fingers on three planes) around a hexagonal prism."""
    data = soft_cylinder_hand(k, seed, tolerance, time_limit)
    radius = data["object"]["radius"]
    obj = {"shape": "prism", "vertices": regular_polygon(6, radius * 1.05, 0j, 0.2), "z_min": 0.0, "z_max": 0.6}
    return {**data, "name": f"prism5x3-K{k}-s{seed}", "object": obj}


def heavy_plan(time_limit: float = 40.0, near_miss: bool = True) -> dict:
    """A heavy ``/v1/plan`` body (issue 30's probe): a ``max_quality`` plan of the 10-finger
    K = 40 soft-contact ring (:func:`soft_ring_hand`), which runs to its time limit here."""
    body = soft_ring_hand(10, 40, time_limit=time_limit)
    body["options"].update(objective="max_quality", near_miss=near_miss)
    return body


def heavy_check(grasps: int = 50) -> dict:
    """A ``/v1/verify`` (or render) body at the schema's limits: 10 fingers of K = 40 around an
    ellipse, ``grasps`` grasps of alternating controls: the most a verify or render request can
    ask (issue 18's probe; about 2 s of checks here for 50 grasps)."""
    fingers = [{**finger_dict(40, name=f"f{i}", rho=1.05), "heading": 2 * math.pi * i / 10 + math.pi,
                "base": [3 * math.cos(2 * math.pi * i / 10), 3 * math.sin(2 * math.pi * i / 10), 0.0]}
               for i in range(10)]
    problem = {"hand": {"fingers": fingers}, "object": {"shape": "ellipse", "center": [0, 0], "semi_axes": [1.2, 0.8]},
               "options": {"time_limit": 10}}
    out = []
    for g in range(grasps):
        u = [(g + k) % 2 for k in range(40)]
        out.append({"fingers": [{"name": f"f{i}", "u": u, "v": u[::-1], "alpha": [0.5] * 40} for i in range(10)]})
    return {"problem": problem, "grasps": out}
