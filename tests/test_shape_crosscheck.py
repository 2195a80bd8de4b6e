"""Cross-checks on convex objects (docs/contract.md, convex objects): at least 200 random polygon
and ellipse instances from planner.instances (the bench's generators), built flush with or
tangent to the fingers, with near misses, friction and loads in part.

* one finger: enumeration and bruteforce give the same status, every grasp verified;
* two or three fingers: the master (one MILP over every configuration) and the enumeration (its
  combination search) against an exhaustive oracle written here, independent of the planner's
  rules as tests/test_problems.py is: numpy, scipy's ``linprog``, the forward kinematics
  (``junctions``) and the parsed problem's plain data only (its fingers, the object's vertices,
  offset, angle, semi-axes, ``tol``, friction, load). It tries every combination of every
  finger's configurations (each finger's 4^K patterns), by the rules of docs/conventions.md
  (fingers, what a grasp is, friction, convex objects; planar objects only:
  shape_multi_finger makes polygons and ellipses, no prisms or elliptic cylinders):
  * contact: an extended phalanx with unit normal ``nu`` (either side) touches when the support
    ``h = min over O of nu . (x - x_{k-1})`` is within ``tol`` of 0 and the support set (a
    polygon's vertices within ``tol`` of the minimum, an ellipse's support point
    ``C - M nu / sqrt(nu^T M nu)``) projects within ``tol`` of the segment: a point contact at
    the projection, or, when the projection clipped to the segment is longer than a point (an
    edge flush with the phalanx), a line contact of two point contacts at its ends; the force
    is ``alpha nu + beta t`` (``t`` = ``nu`` turned by +90 degrees);
  * no penetration: the depth of every extended phalanx (the largest distance of its points to
    the outside; a polygon's exactly, an ellipse's by bounds refined where they straddle a
    band's edge) at most ``tol``; no self-intersection and no crossing of coplanar fingers
    (consecutive phalanges folding back, other segments closer than 1e-12 of the finger's
    length);
  * equilibrium, one LP: alphas >= 0 with each phalanx's (both ends' of a line contact) at most
    1, the cones ``|beta| <= mu alpha`` (planar: linear), ``sum F + force`` and ``sum M + mz``
    about the reference point (the area centroid, the ellipse's centre) in a box inside the
    verifier's bound (10 tol; with a load 1e-6 (1 + |force| + |moment|)), and without a load one
    phalanx at alpha = 1 (the largest alpha is 1).
  The answer is 'grasp' when some combination's forces make a grasp that the product's verifier
  (the arbiter) accepts; 'none' when every combination is excluded with margin: with the contact
  band, the depth bound and the residual bound widened by WIDEN (a box containing the 2-norm
  balls, the alphas summing to at least 1 instead of one at 1, a relaxation) either a phalanx
  still penetrates, the fingers certainly meet, or the LP is infeasible (cones that all miss a
  half plane by a margin are excluded first, a sound filter); 'unknown' otherwise (a case close
  to a band's edge either way);
* the oracle itself on the conventions' known answer: a square held by two frictionless fingers flush on
  opposite edges carries a load moment exactly up to 2 w (the planner agrees).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import linprog

from planner.check.verify import verify
from planner.geometry.kinematics import junctions
from planner.instances import shape_multi_finger, shape_single_finger, with_friction
from planner.model.schema import parse_problem
from planner.solve.plan import plan


def _single_cases() -> list[dict]:
    out = []
    for k in (3, 4, 5, 6):
        for seed in range(3):
            for i, data in enumerate(shape_single_finger(k, count=10, seed=seed)):
                if i % 3 == 1:
                    data = with_friction(data, 0.4, tag="-mu")
                elif i % 3 == 2 and i % 2:
                    data = with_friction(data, 0.3, (0.02, -0.01, 0.0, 0.0, 0.0, 0.001), tag="-load")
                out.append(data)
    return out


SINGLE = _single_cases()
MULTI = shape_multi_finger(count=80, seed=3, max_k=2)


def test_the_sets_are_large_and_mixed():
    assert len(SINGLE) + len(MULTI) >= 200
    shapes = {d["object"]["shape"] for d in SINGLE + MULTI}
    assert shapes == {"polygon", "ellipse"}
    assert any(d["options"].get("friction") for d in SINGLE + MULTI)
    assert any(d["options"].get("load") for d in SINGLE + MULTI)


@pytest.mark.parametrize("chunk", range(4))
def test_one_finger_enumeration_agrees_with_bruteforce(chunk):
    size = -(-len(SINGLE) // 4)
    part = SINGLE[chunk * size:(chunk + 1) * size]
    found = 0
    for data in part:
        res = {m: plan({**data, "options": {**data["options"], "method": m, "time_limit": 120}}, near_miss=False)
               for m in ("enumeration", "bruteforce")}
        for r in res.values():
            assert all(g.report.valid for g in r.grasps)
        assert res["enumeration"].status == res["bruteforce"].status, (data["name"], res["enumeration"].message,
                                                                     res["bruteforce"].message)
        found += bool(res["enumeration"].grasps)
    assert found >= 2  # some of them are grasps


# ---------------------------------------------------------------------------------------------
# The exhaustive oracle, written from docs/conventions.md with numpy, scipy's linprog
# and the forward kinematics only: every rule below is this module's own reading of the text.

WIDEN = 2.0  # a 'none' claim holds with the contact band, the depth bound and the residual bound this much wider
NOISE = 1e-9  # the verifier's float noise on alphas and cones (docs/conventions.md, what a grasp is)
MEET = 1e-12  # "meet": closer than this times the finger's length scale (conventions)
LP_OPTS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


def _cross(a: complex, b: complex) -> float:
    return a.real * b.imag - a.imag * b.real


def _dot(a: complex, b: complex) -> float:
    return a.real * b.real + a.imag * b.imag


class _Shape:
    """The object's section from its plain data (conventions): a placed polygon or an ellipse, with its
    reference point ``c`` (the area centroid, the ellipse's centre)."""

    def __init__(self, obj) -> None:
        assert obj.shape in ("polygon", "ellipse"), "the generators give planar polygons and ellipses"
        if obj.shape == "polygon":
            v = np.array([complex(x, y) for x, y in obj.vertices])
            w = np.roll(v, -1)
            cr = v.real * w.imag - v.imag * w.real
            c0 = complex(np.sum((v + w) * cr) / (3 * np.sum(cr)))  # the area centroid of the listed vertices
            turn = complex(np.cos(obj.angle), np.sin(obj.angle))
            self.v = c0 + (v - c0) * turn + complex(*obj.offset)
            self.c = c0 + complex(*obj.offset)
            e = np.roll(self.v, -1) - self.v
            self.n_out = -1j * e / np.abs(e)  # counter-clockwise: the outward normal is the edge turned by -90 degrees
            self.h_out = (self.n_out.conjugate() * self.v).real  # n_i . v_i
            self.polygon = True
        else:
            self.c = complex(*obj.center)
            self.ab = tuple(float(s) for s in obj.semi_axes)
            self.rot = complex(np.cos(obj.angle), np.sin(obj.angle))
            r = np.array([[self.rot.real, -self.rot.imag], [self.rot.imag, self.rot.real]])
            self.m = r @ np.diag(np.square(self.ab)) @ r.T  # the support of direction n is sqrt(n^T M n)
            self.polygon = False

    def support(self, nu: complex, a: complex, band: float) -> tuple[float, np.ndarray]:
        """``h = min over O of nu . (x - a)`` and the support set ``sigma`` (conventions: for a polygon
        every vertex within ``band`` of the minimum)."""
        if self.polygon:
            vals = (nu.conjugate() * (self.v - a)).real
            h = float(vals.min())
            return h, self.v[vals <= h + band]
        n = np.array([nu.real, nu.imag])
        mn = self.m @ n
        q = self.c - complex(*mn) / np.sqrt(n @ mn)
        return _dot(nu, q - a), np.array([q])

    def depth(self, a: complex, b: complex, marks: tuple[float, ...]) -> tuple[float, float]:
        """Bounds (low, high) on depth([a, b]), the largest distance from a point of the segment
        to the outside of the section (conventions), that no value of ``marks`` separates: exact for a
        polygon, refined for an ellipse where a mark lies between them."""
        if self.polygon:  # max over t in [0, 1] of min_i (h_i - n_i . x(t)): a concave piecewise-linear function
            c = self.h_out - (self.n_out.conjugate() * a).real
            e = (self.n_out.conjugate() * (b - a)).real
            de, dc = e[:, None] - e[None, :], c[:, None] - c[None, :]
            with np.errstate(divide="ignore", invalid="ignore"):
                t = dc / de
            t = np.concatenate([[0.0, 1.0], t[np.isfinite(t) & (t > 0) & (t < 1)]])
            d = max(0.0, float(np.max(np.min(c[None, :] - t[:, None] * e[None, :], axis=1))))
            return d, d
        # an ellipse: x(t) in its frame, the gauge g = |(x'/a, y'/b)| (g < 1 inside)
        lo_ab, hi_ab = min(self.ab), max(self.ab)
        p, q = (a - self.c) * self.rot.conjugate(), (b - a) * self.rot.conjugate()
        p2 = np.array([p.real / self.ab[0], p.imag / self.ab[1]])
        q2 = np.array([q.real / self.ab[0], q.imag / self.ab[1]])
        t = float(np.clip(-(p2 @ q2) / (q2 @ q2), 0.0, 1.0))
        g = float(np.linalg.norm(p2 + t * q2))
        if g >= 1.0:
            return 0.0, 0.0
        # x + (1 - g) E lies in E when x has gauge g, so depth >= (1 - g) b; and <= (1 - g) a along the ray
        low, high = (1 - g) * lo_ab, (1 - g) * hi_ab
        if any(low <= m < high for m in marks):  # near a band's edge: the depth itself decides
            low = high = self._ellipse_depth(a, b, p2, q2)
        return low, high

    def _ellipse_depth(self, a: complex, b: complex, p2: np.ndarray, q2: np.ndarray) -> float:
        # the chord inside, then the concave distance to the boundary maximised along it (golden sections)
        qa, qb, qc = q2 @ q2, 2 * (p2 @ q2), p2 @ p2 - 1
        disc = qb * qb - 4 * qa * qc
        if disc <= 0:
            return 0.0
        t0, t1 = max(0.0, (-qb - np.sqrt(disc)) / (2 * qa)), min(1.0, (-qb + np.sqrt(disc)) / (2 * qa))
        if t0 >= t1:
            return 0.0
        phi = np.linspace(0, 2 * np.pi, 721)

        def gap(x: complex) -> float:
            def dist(f):
                return np.abs(x - self.c - (self.ab[0] * np.cos(f) + 1j * self.ab[1] * np.sin(f)) * self.rot)
            i = int(np.argmin(dist(phi)))
            return _golden(dist, phi[max(i - 1, 0)], phi[min(i + 1, 720)], lower=True)

        return _golden(lambda t: np.array([gap(a + s * (b - a)) for s in np.atleast_1d(t)]), t0, t1, lower=False)


def _golden(f, x0: float, x1: float, lower: bool) -> float:
    """The minimum (lower) or maximum of a unimodal ``f`` on [x0, x1] by golden sections."""
    sign = 1.0 if lower else -1.0
    r = (np.sqrt(5) - 1) / 2
    for _ in range(60):
        m1, m2 = x1 - r * (x1 - x0), x0 + r * (x1 - x0)
        f1, f2 = sign * float(np.atleast_1d(f(m1))[0]), sign * float(np.atleast_1d(f(m2))[0])
        x0, x1 = (x0, m2) if f1 < f2 else (m1, x1)
    return float(np.atleast_1d(f(np.array([0.5 * (x0 + x1)])))[0])


def _touch(shape: _Shape, a: complex, b: complex, band: float):
    """The contact rule with tolerance ``band``: ``(nu, points)`` (the inward normal, one point
    contact at its projection or the two ends of a line contact, p1 nearer a, where the projection
    of sigma clipped to the segment is longer than a point) or None."""
    length = abs(b - a)
    d = (b - a) / length
    for nu in (1j * d, -1j * d):  # either side
        h, sigma = shape.support(nu, a, band)
        if abs(h) > band:
            continue
        s = (d.conjugate() * (sigma - a)).real
        if s.max() < -band or s.min() > length + band:
            continue
        if len(sigma) == 1:
            return nu, [a + float(s[0]) * d]
        lo, hi = float(np.clip(s.min(), 0, length)), float(np.clip(s.max(), 0, length))
        return nu, [a + lo * d, a + hi * d] if hi > lo else [a + lo * d]  # clipped to a point: a point contact
    return None


def _seg_dist(p0: complex, p1: complex, q0: complex, q1: complex) -> float:
    """Distance between two segments of the plane."""
    def pt(x, a, b):
        t = 0.0 if a == b else float(np.clip(_dot(x - a, b - a) / abs(b - a) ** 2, 0, 1))
        return abs(x - a - t * (b - a))
    o = [_cross(p1 - p0, q0 - p0), _cross(p1 - p0, q1 - p0), _cross(q1 - q0, p0 - q0), _cross(q1 - q0, p1 - q0)]
    if o[0] * o[1] < 0 and o[2] * o[3] < 0:
        return 0.0
    return min(pt(p0, q0, q1), pt(p1, q0, q1), pt(q0, p0, p1), pt(q1, p0, p1))


def _antiparallel(d1: complex, d2: complex) -> bool:
    return _dot(d1, d2) < 0 and abs(_cross(d1, d2)) <= MEET * abs(d1) * abs(d2)


def _self_meets(segs: list[tuple[int, complex, complex]], meet: float) -> tuple[bool, bool]:
    """The meet rule for one finger: (certainly, possibly) two extended phalanges meet (consecutive
    ones fold back over each other, or other ones come within the meet distance)."""
    sure = maybe = False
    for i, j in itertools.combinations(range(len(segs)), 2):
        (_, a0, a1), (_, b0, b1) = segs[i], segs[j]
        if j == i + 1:  # consecutive among the extended: they share a junction
            sure |= _antiparallel(a1 - a0, b1 - b0)
        else:
            dist = _seg_dist(a0, a1, b0, b1)
            sure, maybe = sure or dist < 0.5 * meet, maybe or dist < 2 * meet
    return sure, sure or maybe


def _cross_meets(fa, sa, fb, sb, meet: float) -> tuple[bool, bool]:
    """The meet rule for two coplanar fingers: (certainly, possibly) they meet; a shared base may be
    shared, but not by first phalanges leaving it in the same direction."""
    shared = abs(complex(*fa.base[:2]) - complex(*fb.base[:2])) <= meet
    sure = maybe = False
    for _, a0, a1 in sa:
        for _, b0, b1 in sb:
            if shared and abs(a0 - b0) <= meet:  # both leave the shared base
                d1, d2 = a1 - a0, b1 - b0
                sure |= _dot(d1, d2) > 0 and abs(_cross(d1, d2)) <= MEET * abs(d1) * abs(d2)
                continue
            dist = _seg_dist(a0, a1, b0, b1)
            sure, maybe = sure or dist < 0.5 * meet, maybe or dist < 2 * meet
    return sure, sure or maybe


class _Config:
    """One configuration of a finger: its extended segments, whether it is allowed alone at the
    band ``tol`` and its contacts ``(phalanx, nu, points)`` there (exact) and at the widened band."""

    def __init__(self, f, u, v, segs, exact_ok, exact, wide) -> None:
        self.f, self.u, self.v, self.segs = f, u, v, segs
        self.exact_ok, self.exact, self.wide = exact_ok, exact, wide


def _alone(shape: _Shape, f, tol: float) -> list[_Config]:
    """Every configuration of finger ``f`` that may be valid alone at the widened band (no depth
    beyond it, no certain self-intersection) and touches the object within it, one per distinct
    set of segments (a finger that does not touch is as good as retracted)."""
    k = f.phalanges
    full = junctions(f, (1,) * k, (0,) * k)
    meet = MEET * float(np.sum(np.abs(np.diff(full))))
    seen: set = set()
    cache: dict = {}
    out = []
    for bits in range(4 ** k):
        u = tuple((bits >> (2 * i + 1)) & 1 for i in range(k))
        v = tuple((bits >> (2 * i)) & 1 for i in range(k))
        if not any(u):
            continue
        x = junctions(f, u, v)
        segs = [(i, complex(x[i]), complex(x[i + 1])) for i in range(k) if u[i]]
        key = tuple(np.round([c for _, a, b in segs for z in (a, b) for c in (z.real, z.imag)], 12))
        if key in seen:
            continue
        seen.add(key)
        for _i, a, b in segs:
            if (a, b) not in cache:  # the depth's bounds, the contact at tol and at the widened band
                cache[a, b] = (shape.depth(a, b, (tol, WIDEN * tol)), _touch(shape, a, b, tol),
                               _touch(shape, a, b, WIDEN * tol))
        info = [cache[a, b] for _i, a, b in segs]
        sure, maybe = _self_meets(segs, meet)
        wide_ok = not sure and all(dep[0] <= WIDEN * tol for dep, _, _ in info)
        wide = [(i, *w) for (i, _, _), (_, _, w) in zip(segs, info, strict=True) if w is not None]
        if not wide_ok or not wide:
            continue
        exact_ok = not maybe and all(dep[1] <= tol for dep, _, _ in info)
        exact = [(i, *e) for (i, _, _), (_, e, _) in zip(segs, info, strict=True) if e is not None]
        out.append(_Config(f, u, v, segs, exact_ok, exact, wide))
    return out


def _lp(ends: list, c: complex, load: tuple, eps: float, fix: int | None, relaxed: bool):
    """The planar equilibrium LP (conventions) over point contacts ``ends`` = (phalanx id,
    nu, point, mu): variables alpha_j >= 0 and beta_j, cones |beta_j| <= mu_j alpha_j, each
    phalanx's alphas summing to at most 1, ``sum F + force`` and ``sum M + mz`` in [-eps, eps]
    (a box around the verifier's 2-norm balls); without a load the largest alpha is 1: phalanx
    ``fix`` at exactly 1, or (``relaxed``, a relaxation of that) the alphas summing to >= 1.
    Returns (alpha, beta) or None when infeasible."""
    n = len(ends)
    slack = NOISE if relaxed else 0.0
    wrench = np.zeros((3, 2 * n))
    for j, (_g, nu, p, _mu) in enumerate(ends):
        t = 1j * nu  # the tangent: the normal turned by +90 degrees
        for col, dirn in ((j, nu), (n + j, t)):
            wrench[:, col] = (dirn.real, dirn.imag, _cross(p - c, dirn))
    fx, fy, mz = load
    rows = [wrench, -wrench]
    rhs = [eps - np.array([fx, fy, mz]), eps + np.array([fx, fy, mz])]
    groups = sorted({g for g, *_ in ends})
    for j, (_g, _nu, _p, mu) in enumerate(ends):
        for sgn in (1, -1):
            r = np.zeros(2 * n)
            r[j], r[n + j] = -mu, sgn
            rows.append(r[None])
            rhs.append([slack])
    for g in groups:
        r = np.zeros(2 * n)
        r[[j for j, e in enumerate(ends) if e[0] == g]] = 1
        rows.append(r[None])
        rhs.append([1 + slack])
    a_eq = b_eq = None
    if not any(load):
        r = np.zeros(2 * n)
        if relaxed:
            r[:n] = -1
            rows.append(r[None])
            rhs.append([-(1 - slack)])
        else:
            r[[j for j, e in enumerate(ends) if e[0] == fix]] = 1
            a_eq, b_eq = r[None], [1.0]
    res = linprog(np.zeros(2 * n), A_ub=np.vstack(rows), b_ub=np.concatenate(rhs), A_eq=a_eq, b_eq=b_eq,
                  bounds=[(0, None)] * n + [(None, None)] * n, method="highs", options=LP_OPTS)
    if res.status != 0:
        return None
    return res.x[:n], res.x[n:]


def _grasp_spec(problem, config: dict, ends: list, alpha, beta) -> dict:
    """The grasp JSON (docs/contract.md, grasp) for these controls and end forces."""
    fingers = []
    for f in problem.hand.fingers:
        k = f.phalanges
        u, v = config.get(f.name, ((0,) * k, (0,) * k))
        al, tg, en = [0.0] * k, [[0.0, 0.0] for _ in range(k)], [None] * k
        for ph in range(k):
            js = [j for j, e in enumerate(ends) if e[0] == (f.name, ph)]
            if not js:
                continue
            parts = [(float(np.clip(alpha[j], 0, 1)), float(beta[j])) for j in js]
            parts = [(a, float(np.clip(b, -mu * a, mu * a))) for (a, b), mu in zip(parts, [ends[j][3] for j in js],
                                                                                  strict=True)]
            al[ph], tg[ph][0] = sum(a for a, _ in parts), sum(b for _, b in parts)
            if len(js) == 2:
                en[ph] = [[a, b, 0.0] for a, b in parts]
        fingers.append({"name": f.name, "u": list(u), "v": list(v), "alpha": al, "tangential": tg, "ends": en})
    return {"fingers": fingers}


def _oracle(data: dict) -> str:
    """'grasp' (a combination whose forces this module finds, confirmed by the verifier), 'none'
    (every combination excluded with the band widened by WIDEN) or 'unknown'."""
    problem = parse_problem(data)
    obj, tol = problem.object, problem.options.tolerance
    shape = _Shape(obj)
    fingers = [f for f in problem.hand.fingers if abs(f.base[2] - obj.z) <= tol]  # the object's plane
    options = [[None, *_alone(shape, f, tol)] for f in fingers]
    mus = {f.name: problem.options.friction if f.friction is None else f.friction for f in fingers}
    ld = problem.options.load
    load = (ld.force[0], ld.force[1], ld.moment[2])
    loaded = any(load)
    bound = 1e-6 * (1 + np.linalg.norm(ld.force) + np.linalg.norm(ld.moment)) if loaded else 10 * tol
    sizes = {f.name: float(np.sum(np.abs(np.diff(junctions(f, (1,) * f.phalanges, (0,) * f.phalanges)))))
             for f in fingers}
    crossing: dict = {}
    unknown = False
    for combo in itertools.product(*options):
        used = [c for c in combo if c is not None]
        if not used:
            continue
        sure = maybe = False
        for ca, cb in itertools.combinations(used, 2):
            key = (id(ca), id(cb))
            if key not in crossing:
                meet = MEET * max(sizes[ca.f.name], sizes[cb.f.name])
                crossing[key] = _cross_meets(ca.f, ca.segs, cb.f, cb.segs, meet)
            sure, maybe = sure or crossing[key][0], maybe or crossing[key][1]
        if sure:
            continue
        wide = [((c.f.name, i), nu, p, mus[c.f.name]) for c in used for i, nu, pts in c.wide for p in pts]
        if not loaded:  # cones all inside a half plane by a margin cannot balance (a sound filter)
            edges = np.sort(np.array([np.angle(nu) + s * np.arctan(mu) for _, nu, _, mu in wide
                                      for s in (-1, 1)]) % (2 * np.pi))
            arc = 2 * np.pi - np.max(np.diff(np.concatenate([edges, [edges[0] + 2 * np.pi]])))
            if arc < np.pi and np.cos(arc / 2) > 2 * WIDEN * bound:
                continue
        if _lp(wide, shape.c, load, WIDEN * bound, None, relaxed=True) is None:
            continue  # excluded with margin
        unknown = True
        if maybe or not all(c.exact_ok for c in used):
            continue
        ends = [((c.f.name, i), nu, p, mus[c.f.name]) for c in used for i, nu, pts in c.exact for p in pts]
        config = {c.f.name: (c.u, c.v) for c in used}
        for fix in ([None] if loaded else sorted({e[0] for e in ends})):
            got = _lp(ends, shape.c, load, 0.5 * bound, fix, relaxed=False) if ends else None
            if got is not None and verify(problem, _grasp_spec(problem, config, ends, *got)).valid:
                return "grasp"
    return "unknown" if unknown else "none"


@pytest.mark.parametrize("chunk", range(4))
def test_several_fingers_master_and_enumeration_agree_with_an_exhaustive_oracle(chunk):
    part = MULTI[chunk::4]
    decided = 0
    for data in part:
        truth = _oracle(data)
        for method in ("master", "enumeration"):
            res = plan({**data, "options": {**data["options"], "method": method, "time_limit": 120}}, near_miss=False)
            assert all(g.report.valid for g in res.grasps)
            if truth == "grasp":
                assert res.grasps, (data["name"], method, res.status, res.message)
            if res.status == "infeasible":
                assert truth != "grasp", (data["name"], method)
            if truth == "none":
                assert res.status == "infeasible", (data["name"], method, res.status, res.message)
        decided += truth != "unknown"
    assert decided >= len(part) // 2


@pytest.mark.parametrize("share", [0.9, 1.1])
def test_the_oracle_holds_a_square_as_the_conventions_say(share):
    """The conventions' known answer: two frictionless fingers flush on opposite edges of a square, each
    overlap of length 2 w, hold a load moment mz exactly when |mz| <= 2 w."""
    s, w = 0.5, 0.3
    fingers = [{"name": name, "rho": 2.0, "omega": math.pi / 2, "phalanges": 1, "lengths": [2 * w],
                "base": [x, y, 0.0], "heading": heading} for name, x, y, heading in
               (("low", -w, -s, 0.0), ("high", w, s, math.pi))]
    data = {"name": "square", "hand": {"fingers": fingers},
            "object": {"shape": "polygon", "vertices": [[-s, -s], [s, -s], [s, s], [-s, s]]},
            "options": {"load": {"force": [0, 0, 0], "moment": [0, 0, share * 2 * w]}}}
    assert _oracle(data) == ("grasp" if share < 1 else "none")
    assert (plan(data, near_miss=False).status == "infeasible") == (share > 1)
