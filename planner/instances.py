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
from planner.kinematics import junctions
from planner.schema import Finger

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
                       ring: float = RING_R, radius: float = 0.35) -> dict:
    """Five fingers on three parallel planes around a cylinder (soft contacts): fingers on
    separate planes never cross, so joint equilibrium of forces and 3-D moments decides."""
    rng = np.random.default_rng(7000 + 13 * k + seed)
    tol = float(tolerance if tolerance is not None else 10 ** rng.uniform(-3, -2))
    planes = [0.0, 0.3, 0.6]
    fingers = []
    for i in range(5):
        theta = 2 * math.pi * i / 5 + rng.uniform(-0.3, 0.3)
        rho = float(rng.uniform(1.4, 1.7))
        omega = float(rng.uniform(math.pi / 3, 2 * math.pi / 3))
        total = sum(rho ** -j for j in range(1, k + 1))
        base = RING_R * complex(math.cos(theta), math.sin(theta))
        heading = theta + 1.5 * math.pi + float(rng.uniform(-0.35, 0.1))
        fingers.append({"name": f"f{i}", "rho": rho, "omega": omega, "phalanges": k, "scale": 1.2 / total,
                        "base": [base.real, base.imag, planes[i % 3]], "heading": heading})
    return {
        "name": f"cyl5x3-K{k}-s{seed}",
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
