"""The approach's certificate (docs/contract.md, approach): whether a schedule of stages from
rest to a grasp is valid along the whole motion. The search for schedules is planner.solve.approach.

a schedule of stages from rest to a grasp, certified along the whole motion.

A **stage** moves a set of controls from their values at the previous stage's end (rest, all
``u = v = 0``, before the first) to its own, proportionally: the state at ``s in [0, 1]`` is
``c(s) = c_a + s (c_b - c_a)``, every control of every finger at once. Along the whole motion
(not at samples only) no phalanx penetrates the object (``depth <= tol``), no finger
self-intersects and no two coplanar fingers cross: the verifier's rules (planner.geometry) on
every intermediate state, with real controls (a phalanx shorter than the meet distance is no
segment).

**Certification of a stage** (:class:`Motion`). A junction's speed is bounded:
``|d x_k / ds| <= sum_{j <= k} l_j (|du_j| + max(u_j) omega |dm_j|)`` (the derivative of
``u_j l_j d_j``), so a segment moves (in Hausdorff distance) at most that bound ``L_k`` times
``ds``; the object's signed clearance (``section.clearance``: the distance outside, ``-depth``
inside) and the distance between two segments are 1-Lipschitz in it. Every rule becomes a margin
``g(s) >= 0`` with a Lipschitz constant: penetration ``clearance + tol``; two segments that must
stay apart ``distance - eps``. On an interval of width ``h`` whose midpoint has ``g > L h / 2``
the rule holds on the whole interval; otherwise the interval is bisected. Exact cases need no
subdivision: a segment whose start junction and direction do not move is a monotone family
(growing or shrinking along its line), so its clearance and its distance to another such segment
that grows or shrinks with it are smallest at the stage's end where they are longest; two
consecutive segments fold back, and two first segments from a shared base overlap, exactly when
the (linear in ``s``) turn between them passes an odd multiple of ``pi``, resp. a multiple of
``2 pi``; a phalanx growing between two segments keeps them its length apart while neither turn
exceeds a right angle; a phalanx whose earlier phalanges all point its way sweeps one segment of
its line. Rules apply only where their phalanges are segments (:meth:`Motion._pieces`). A
margin below zero at a state is checked against the verifier's own rules at that state: if they
reject it, the stage is **refuted** (an exact invalid state on it); a piece that
cannot be decided within the budget leaves the stage uncertified (never certified by default).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..geometry import (
    fingers_cross,
    meet_eps,
    phalanx_steps,
    relative_pair,
    segment_phalanges,
    self_intersections,
)
from ..geometry.kinematics import junctions_batch, phalanx_lengths
from ..geometry.plane import segment_distance_near, segment_segment_distance
from ..model.controls import control_value
from ..model.schema import Problem, controls_errors

#: intervals a stage's certification may use (beyond: uncertified)
MAX_PIECES = 60_000
#: turns this close to a multiple of pi count as it (radians; the verifier's test is 1e-12 relative)
TURN_SLACK = 1e-10
#: the narrowest interval bisected (beyond: uncertified)
MIN_WIDTH = 2.0**-46
#: intervals evaluated per vectorised round
ROUND = 4096
#: states looked at first on a stage, evenly spaced (a refutation there is exact as any other)
SAMPLES = 33

State = dict[str, tuple[tuple[float, ...], tuple[float, ...]]]


@dataclass(frozen=True)
class Verdict:
    """A stage's certification: ``certified`` (every rule proven on all of it), or ``refuted``
    at ``at`` (an exact invalid state), or neither (undecided within the budget)."""

    certified: bool
    refuted: bool = False
    at: float | None = None
    reason: str = ""
    pieces: int = 0


@dataclass
class _Item:
    """One rule of a stage as a margin ``g(s) >= 0``: kind, the segments, its Lipschitz constant."""

    kind: str  # "penetration" | "self" | "cross"
    a: tuple[str, int]
    b: tuple[str, int] | None
    lip: float
    label: str
    #: the closed parts of the stage where the rule applies (both are segments, and for two
    #: phalanges of one finger a segment lies between them)
    dom: list[tuple[float, float]] = field(default_factory=lambda: [(0.0, 1.0)])


def _intersect(p: list[tuple[float, float]], q: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The intersection of two sorted lists of closed intervals."""
    out = []
    for a0, a1 in p:
        for b0, b1 in q:
            lo, hi = max(a0, b0), min(a1, b1)
            if lo <= hi:
                out.append((lo, hi))
    return out


def _covers(items: Sequence[_Item], lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(items, intervals): the interval ``[lo, hi]`` lies in the item's domain."""
    out = np.zeros((len(items), lo.size), dtype=bool)
    for r, it in enumerate(items):
        for d0, d1 in it.dom:
            out[r] |= (lo >= d0) & (hi <= d1)
    return out


def _in_triangle(p: complex, a: complex, b: complex, c: complex) -> bool:
    """``p`` in the closed triangle ``abc`` (any orientation; degenerate ones contain their hull)."""
    def cross(o: complex, q: complex, r: complex) -> float:
        return (q - o).real * (r - o).imag - (q - o).imag * (r - o).real

    d1, d2, d3 = cross(a, b, p), cross(b, c, p), cross(c, a, p)
    neg = d1 < 0 or d2 < 0 or d3 < 0
    pos = d1 > 0 or d2 > 0 or d3 > 0
    return not (neg and pos)


def rest(problem: Problem) -> State:
    return {f.name: ((0,) * f.phalanges, (0,) * f.phalanges) for f in problem.hand.fingers}


def _odd_pi_between(t0: float, t1: float) -> float | None:
    """The smallest ``s`` in [0, 1] where the linear ``t0 + s (t1 - t0)`` is an odd multiple of pi
    (within :data:`TURN_SLACK`: the verifier's antiparallel test is relative, ``MEET_RTOL``)."""
    return _multiple_between(t0 - math.pi, t1 - math.pi, 2 * math.pi)


def _multiple_between(t0: float, t1: float, period: float) -> float | None:
    """The smallest ``s`` in [0, 1] where ``t0 + s (t1 - t0)`` is a multiple of ``period``,
    within :data:`TURN_SLACK`."""
    lo, hi = min(t0, t1) - TURN_SLACK, max(t0, t1) + TURN_SLACK
    n = math.ceil(lo / period)
    if n * period > hi:
        return None
    if t1 == t0:
        return 0.0
    targets = [n * period]
    if t1 < t0:  # moving down: the largest multiple below t0 first
        targets = [math.floor(hi / period + 1e-15) * period]
    return min(max((targets[0] - t0) / (t1 - t0), 0.0), 1.0)


class Motion:
    """The certifier of stages for one problem (module docstring)."""

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        self.fingers = list(problem.hand.fingers)
        self.by_name = {f.name: f for f in self.fingers}
        self.lengths = {f.name: phalanx_lengths(f) for f in self.fingers}
        self.eps = {f.name: meet_eps(f) for f in self.fingers}
        self.section = problem.object.section
        self.round = problem.object.kind == "disc"
        self.tol = problem.tol
        self.interacting = {f.name: problem.interacting(f) for f in self.fingers}
        self.coplanar = [(fa, fb) for i, fa in enumerate(self.fingers) for fb in self.fingers[i + 1:]
                         if abs(fa.plane_z - fb.plane_z) <= problem.tol]
        self._cache: dict[tuple, Verdict] = {}
        #: margins evaluated (items x instants): the work of its certifications, machine-independent
        self.evaluations = 0
        #: the fingers with real controls: intermediate states are real whatever the finger
        self.continuous = {f.name: f.model_copy(update={"controls": "continuous"}) for f in self.fingers}

    # -- one state, by the verifier's rules ----------------------------------------------------
    def state_at(self, a: State, b: State, s: float) -> State:
        out = {}
        for f in self.fingers:
            (ua, va), (ub, vb) = a[f.name], b[f.name]
            u = tuple(float(x + s * (y - x)) for x, y in zip(ua, ub, strict=True))
            v = tuple(float(x + s * (y - x)) for x, y in zip(va, vb, strict=True))
            out[f.name] = (u, v)
        return out

    def invalid(self, state: State) -> str | None:
        """What the verifier's rules reject in a state (real controls), or None."""
        cont = self.continuous
        for f in self.fingers:
            fc = cont[f.name]
            u, v = state[f.name]
            pairs = self_intersections(fc, u, v)
            if pairs:
                return f"{f.name} self-intersects (phalanges {pairs[0][0]} and {pairs[0][1]})"
            if self.interacting[f.name]:
                ks = segment_phalanges(fc, u)
                if ks:
                    x = junctions_batch(fc, np.array([u]), np.array([v]))[0]
                    dep = self.section.depth(np.array([x[k] for k in ks]), np.array([x[k + 1] for k in ks]))
                    worst = int(np.argmax(dep))
                    if dep[worst] > self.tol:
                        return f"{f.name} phalanx {ks[worst] + 1} penetrates the object by {float(dep[worst]):.3g}"
        for fa, fb in self.coplanar:
            hit = fingers_cross(cont[fa.name], *state[fa.name], cont[fb.name], *state[fb.name])
            if hit:
                return f"{fa.name} phalanx {hit[0][0]} meets {fb.name} phalanx {hit[0][1]}"
        return None

    # -- one stage -----------------------------------------------------------------------------
    def stage(self, a: State, b: State, max_pieces: int = MAX_PIECES, deadline: float | None = None) -> Verdict:
        key = (tuple(sorted(a.items())), tuple(sorted(b.items())))
        hit = self._cache.get(key)
        if hit is None:
            hit = self._stage(a, b, max_pieces, deadline)
            if hit.certified or hit.refuted:
                self._cache[key] = hit
        return hit

    def _pieces(self, f: Any, ua: np.ndarray, ub: np.ndarray) -> list[tuple[float, float, tuple[int, ...]]]:
        """The stage cut where a phalanx of finger ``f`` starts or stops being a segment (its
        length ``u(s) l`` crosses the meet distance; ``u`` is linear in ``s``): closed pieces
        ``(lo, hi, segments)``, the segments those of the piece's inside. A phalanx is a
        segment on a closed set (length at least the meet distance), so at a cut it is one of
        the piece on its side: a rule on a piece holds on its closed ends too."""
        lengths, eps = self.lengths[f.name], self.eps[f.name]
        du = ub - ua
        cuts = {0.0, 1.0}
        for k in range(f.phalanges):
            if du[k] != 0.0:
                t = (eps / lengths[k] - ua[k]) / du[k]
                if 0.0 < t < 1.0:
                    cuts.add(float(t))
        edges = sorted(cuts)
        out = []
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            mid = 0.5 * (lo + hi)
            u = ua + mid * du
            out.append((lo, hi, tuple(k for k in range(f.phalanges) if u[k] > 0 and u[k] * lengths[k] >= eps)))
        return out

    def _stage(self, a: State, b: State, max_pieces: int, deadline: float | None) -> Verdict:
        fin: dict[str, dict[str, Any]] = {}
        cuts = {0.0, 1.0}
        for f in self.fingers:
            ua, va = np.asarray(a[f.name][0], float), np.asarray(a[f.name][1], float)
            ub, vb = np.asarray(b[f.name][0], float), np.asarray(b[f.name][1], float)
            lengths = self.lengths[f.name]
            du, dm = ub - ua, np.cumsum(vb - va)
            umax = np.maximum(ua, ub)
            speed = np.concatenate([[0.0], np.cumsum(lengths * (np.abs(du) + umax * f.omega * np.abs(dm)))])
            pieces = self._pieces(f, ua, ub)
            cuts.update(p[0] for p in pieces)
            present = sorted({k for p in pieces for k in p[2]})
            static = {k: speed[k] == 0.0 and dm[k] == 0.0 for k in present}
            fin[f.name] = {"ua": ua, "va": va, "ub": ub, "vb": vb, "speed": speed, "present": present,
                           "static": static, "du": du, "dm": dm, "f": f, "pieces": pieces}
        items: list[_Item] = []
        exact: list[tuple[_Item, float]] = []  # (item, the s where its margin is smallest)

        def where(name: str, test) -> list[tuple[float, float]]:
            """The closed parts of the stage (merged pieces of finger ``name``) where ``test(segs)``."""
            out: list[tuple[float, float]] = []
            for lo, hi, segs in fin[name]["pieces"]:
                if test(segs):
                    if out and out[-1][1] == lo:
                        out[-1] = (out[-1][0], hi)
                    else:
                        out.append((lo, hi))
            return out

        for name, d in fin.items():
            f = d["f"]
            pres = d["present"]
            if self.interacting[name]:
                for k in pres:
                    dom = where(name, lambda segs, k=k: k in segs)
                    it = _Item("penetration", (name, k), None, float(d["speed"][k + 1]), f"{name} phalanx {k + 1}", dom)
                    if d["static"][k]:
                        exact.append((it, dom[-1][1] if d["du"][k] >= 0 else dom[0][0]))
                    elif not (not np.any(d["dm"][: k + 1]) and self._swept_clear(a, b, f, k)):
                        items.append(it)
            for ii, i in enumerate(pres):
                for j in pres[ii + 1:]:
                    label = f"{name} phalanges {i + 1} and {j + 1}"
                    # consecutive where no segment lies between them: fold-back only
                    for lo, hi in where(name, lambda segs, i=i, j=j: i in segs and j in segs
                                        and not any(i < m < j for m in segs)):
                        t0, t1 = (f.omega * float(np.sum(d[w][i + 1:j + 1])) for w in ("va", "vb"))
                        s = _odd_pi_between(t0 + lo * (t1 - t0), t0 + hi * (t1 - t0))
                        if s is not None:
                            s = lo + s * (hi - lo)
                            v = self._refute(a, b, s, f"{label} fold back (a turn of pi)")
                            if v is not None:
                                return v
                            return Verdict(False, reason=f"{label}: a turn of pi on the stage, not decided")
                    dom = where(name, lambda segs, i=i, j=j: i in segs and j in segs and any(i < m < j for m in segs))
                    if not dom:
                        continue
                    it = _Item("self", (name, i), (name, j), float(d["speed"][i + 1] + d["speed"][j + 1]), label, dom)
                    dom = self._apart_by_middle(d, i, j, dom)
                    if not dom:
                        continue
                    it.dom = dom
                    if d["static"][i] and d["static"][j] and d["du"][i] * d["du"][j] >= 0:
                        exact.append((it, dom[-1][1] if (d["du"][i] + d["du"][j]) >= 0 else dom[0][0]))
                    else:
                        items.append(it)
        for fa, fb in self.coplanar:
            da, db = fin[fa.name], fin[fb.name]
            shared = abs(fa.base_c - fb.base_c) < max(self.eps[fa.name], self.eps[fb.name])
            # first segments leave the base itself only when nothing before them ever extends
            first_a = da["present"][0] if da["present"] and not np.any(
                np.maximum(da["ua"], da["ub"])[: da["present"][0]]) else None
            first_b = db["present"][0] if db["present"] and not np.any(
                np.maximum(db["ua"], db["ub"])[: db["present"][0]]) else None
            for i in da["present"]:
                for j in db["present"]:
                    label = f"{fa.name} phalanx {i + 1} and {fb.name} phalanx {j + 1}"
                    if shared and i == first_a and j == first_b:
                        # both leave the shared base: they overlap when their directions agree
                        th = [fa.heading - fa.sign * fa.omega * float(np.sum(da[w][: i + 1]))
                              - fb.heading + fb.sign * fb.omega * float(np.sum(db[w][: j + 1])) for w in ("va", "vb")]
                        s = _multiple_between(th[0], th[1], 2 * math.pi)
                        if s is not None:
                            v = self._refute(a, b, s, f"{label} leave their shared base in one direction")
                            return v or Verdict(False, reason=f"{label}: overlapping at the shared base, not decided")
                        continue
                    dom = _intersect(where(fa.name, lambda segs, i=i: i in segs),
                                     where(fb.name, lambda segs, j=j: j in segs))
                    if not dom:
                        continue
                    it = _Item("cross", (fa.name, i), (fb.name, j),
                               float(da["speed"][i + 1] + db["speed"][j + 1]), label, dom)
                    if da["static"][i] and db["static"][j] and da["du"][i] * db["du"][j] >= 0:
                        exact.append((it, dom[-1][1] if (da["du"][i] + db["du"][j]) >= 0 else dom[0][0]))
                    else:
                        items.append(it)
        pieces = 0
        # a rule that applies at one instant only (a phalanx stops being a segment where another
        # starts): checked there, like the monotone families at their worst end
        exact += [(it, lo) for it in items for lo, hi in it.dom if lo == hi]
        items = [it for it in items if any(lo < hi for lo, hi in it.dom)]
        if exact:
            for s in sorted({s for _it, s in exact}):
                its = [it for it, t in exact if t == s]
                g = self._margins(a, b, np.array([s]), its)[:, 0]
                bad = np.flatnonzero(g < np.array([self._noise(it) for it in its]))
                if bad.size:
                    v = self._refute(a, b, s, its[int(bad[0])].label)
                    return v or Verdict(False, reason=f"{its[int(bad[0])].label}: at the rule's edge at s = {s}")
        if not items:
            return Verdict(True, pieces=1)
        # a coarse look first: most stages that break a rule do so at one of a few samples
        samples = np.linspace(0.0, 1.0, SAMPLES)
        g = np.where(_covers(items, samples, samples), self._margins(a, b, samples, items), np.inf)
        for it, col in np.argwhere(g < 0)[:4]:
            v = self._refute(a, b, float(samples[col]), items[int(it)].label)
            if v is not None:
                return v
        lips = np.array([it.lip for it in items])
        noise = np.array([self._noise(it) for it in items])  # what rounding may hide in a margin
        # intervals: (s0, s1), cut where any rule starts or stops applying, and the open items of each
        edges = np.array(sorted(cuts | {e for it in items for part in it.dom for e in part}))
        lo, hi = edges[:-1], edges[1:]
        open_ = _covers(items, lo, hi).T
        keep = open_.any(axis=1)
        lo, hi, open_ = lo[keep], hi[keep], open_[keep]
        while lo.size:
            if deadline is not None and time.monotonic() > deadline:
                return Verdict(False, reason="the approach time limit stopped the certification", pieces=pieces)
            take = slice(0, min(ROUND, lo.size))
            l0, h0, op = lo[take], hi[take], open_[take]
            lo, hi, open_ = lo[take.stop:], hi[take.stop:], open_[take.stop:]
            pieces += l0.size
            if pieces > max_pieces:
                return Verdict(False, reason=f"more than {max_pieces} pieces: not certified", pieces=pieces)
            mid = 0.5 * (l0 + h0)
            idx = np.flatnonzero(op.any(axis=0))
            g = np.full((len(items), mid.size), np.inf)
            g[idx] = self._margins(a, b, mid, [items[i] for i in idx])
            g = np.where(op.T, g, np.inf)
            neg = np.argwhere(g < 0)
            if neg.size:
                it, col = int(neg[0][0]), int(neg[0][1])
                v = self._refute(a, b, float(mid[col]), items[it].label)
                if v is not None:
                    return v
            need = op & (g.T <= (lips[None, :] * (h0 - l0)[:, None] * 0.5 + noise[None, :]))
            split = need.any(axis=1)
            if not split.any():
                continue
            if np.any((h0 - l0)[split] < MIN_WIDTH):
                col = int(np.flatnonzero(split & ((h0 - l0) < MIN_WIDTH))[0])
                it = int(np.flatnonzero(need[col])[0])
                return Verdict(False, reason=f"{items[it].label}: not decided near s = {mid[col]:.6g}", pieces=pieces)
            sl, sh, sm, so = l0[split], h0[split], mid[split], need[split]
            lo = np.concatenate([lo, sl, sm])
            hi = np.concatenate([hi, sm, sh])
            open_ = np.concatenate([open_, so, so])
        return Verdict(True, pieces=pieces)

    def _apart_by_middle(self, d: dict[str, Any], i: int, j: int,
                         dom: list[tuple[float, float]]) -> list[tuple[float, float]]:
        """The parts of ``dom`` where phalanges ``i < j`` of one finger are not proven apart
        exactly (all of it but for this case): the only phalanx between them that extends on the
        stage is one ``m`` (so ``i`` ends where ``m`` starts and ``j`` starts where ``m`` ends),
        a segment on ``dom``; where neither turn, from ``i`` to ``m`` nor from ``m`` to ``j``,
        exceeds a right angle, ``i`` lies in the half-plane behind ``m``'s start and ``j`` in the
        one beyond its end (normal ``m``'s direction), so they are at least ``|m| >= eps`` apart.
        That is the case of a phalanx growing out between two segments: at the instant it
        reaches the meet distance the two are exactly that far apart, which no subdivision
        decides; proven from each end of a part of ``dom`` as far as both turns stay within a
        right angle, the rest (where ``m`` is long) left to the subdivision."""
        between = [m for m in range(i + 1, j) if max(d["ua"][m], d["ub"][m]) > 0]
        if len(between) != 1:
            return dom
        m = between[0]
        f = d["f"]
        turns = [tuple(f.omega * float(np.sum(d[w][a0:a1])) for w in ("va", "vb"))
                 for a0, a1 in ((i + 1, m + 1), (m + 1, j + 1))]

        def band(s: float) -> list[tuple[float, float]]:
            """Per turn, the ``s`` range around ``s`` where its cosine stays >= 0 (or None)."""
            out = []
            for t0, t1 in turns:
                t = t0 + s * (t1 - t0)
                n = round(t / (2 * math.pi))
                lo_t, hi_t = 2 * math.pi * n - 0.5 * math.pi, 2 * math.pi * n + 0.5 * math.pi
                if not lo_t <= t <= hi_t:
                    return []
                if t1 == t0:
                    out.append((-math.inf, math.inf))
                else:
                    e0, e1 = sorted(((lo_t - t0) / (t1 - t0), (hi_t - t0) / (t1 - t0)))
                    out.append((e0, e1))
            return out

        rest_: list[tuple[float, float]] = []
        for lo, hi in dom:
            a, b = lo, hi
            at_lo, at_hi = band(lo), band(hi)
            if at_lo:
                a = min(hi, min(e1 for _e0, e1 in at_lo))  # proven on [lo, a]
            if at_hi:
                b = max(lo, max(e0 for e0, _e1 in at_hi))  # proven on [b, hi]
            if not at_lo and not at_hi:
                rest_.append((lo, hi))
            elif a < b:
                rest_.append((a, b))
        return rest_

    def _noise(self, it: _Item) -> float:
        """How much rounding may hide in an item's margin: 1e-14 of the scale of its coordinates
        (the object's and the finger's size; two phalanges of one finger are measured relative
        to a junction between them, a crossing absolutely). A margin proven only by less is not
        proven."""
        reach = float(np.sum(self.lengths[it.a[0]]))
        if it.kind == "self":
            return 1e-14 * reach
        return 1e-14 * (float(self.problem.object.size) + abs(self.by_name[it.a[0]].base_c) + reach)

    def _swept_clear(self, a: State, b: State, f: Any, k: int) -> bool:
        """Whether phalanx ``k`` stays clear of the object on the whole stage, exactly, when no
        direction up to it turns: its ends then move linearly in ``s``, so every position lies in
        the convex hull of its first and last segments. When every phalanx before it that
        extends on the stage points its way, the hull is a segment of its line and a position's
        depth (its deepest point's) is at most the hull's: any section. Else, for a disc, the
        inside distance is largest at the hull's point nearest the centre, on its boundary (an
        edge among the six pairs of the four ends) when the centre is outside it."""
        ends = junctions_batch(f, np.array([a[f.name][0], b[f.name][0]], dtype=float),
                               np.array([a[f.name][1], b[f.name][1]], dtype=float))
        pts = [ends[0, k], ends[0, k + 1], ends[1, k], ends[1, k + 1]]
        m = np.cumsum(np.asarray(a[f.name][1], dtype=float))  # the turns (constant on the stage)
        umax = np.maximum(np.asarray(a[f.name][0], dtype=float), np.asarray(b[f.name][0], dtype=float))
        turns = (m[k] - m[:k][umax[:k] > 0]) * f.omega / (2 * math.pi)
        if np.all(np.abs(turns - np.round(turns)) <= 1e-12):
            d = pts[1] - pts[0] if abs(pts[1] - pts[0]) > 0 else pts[3] - pts[2]
            if abs(d) == 0:
                return True  # no segment on the stage's ends: nothing sweeps
            t = [((p - pts[0]) * d.conjugate()).real for p in pts]
            lo, hi = pts[int(np.argmin(t))], pts[int(np.argmax(t))]
            return bool(self.section.depth(np.array([lo]), np.array([hi]))[0] <= self.tol)
        if not self.round:
            return False
        c = self.section.center
        for i, j, q in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)):
            if _in_triangle(c, pts[i], pts[j], pts[q]):
                return False
        pa = np.array([pts[i] for i in (0, 0, 0, 1, 1, 2)])
        pb = np.array([pts[j] for j in (1, 2, 3, 2, 3, 3)])
        return bool(np.min(self.section.clearance(pa, pb)) + self.tol >= 0.0)

    def _refute(self, a: State, b: State, s: float, label: str) -> Verdict | None:
        why = self.invalid(self.state_at(a, b, s))
        if why is None:
            return None
        return Verdict(False, True, s, f"at s = {s:.6g}: {why} ({label})")

    def _margins(self, a: State, b: State, s: np.ndarray, items: Sequence[_Item]) -> np.ndarray:
        """Margins of the items at the states ``s`` (rows: items)."""
        self.evaluations += len(items) * s.size
        x = {}
        for f in self.fingers:
            (ua, va), (ub, vb) = a[f.name], b[f.name]
            ua, va, ub, vb = (np.asarray(t, dtype=float) for t in (ua, va, ub, vb))
            U = ua[None, :] + s[:, None] * (ub - ua)[None, :]
            V = va[None, :] + s[:, None] * (vb - va)[None, :]
            x[f.name] = junctions_batch(f, U, V)
        out = np.empty((len(items), s.size))
        selfs = [r for r, it in enumerate(items) if it.kind == "self"]
        if selfs:  # two phalanges of one finger, relative to each other (the verifier's way)
            steps = {}
            for r in selfs:
                name, (i, j) = items[r].a[0], (items[r].a[1], items[r].b[1])
                if name not in steps:
                    (ua, va), (ub, vb) = a[name], b[name]
                    ua, va, ub, vb = (np.asarray(t, dtype=float) for t in (ua, va, ub, vb))
                    steps[name] = phalanx_steps(self.by_name[name], ua[None, :] + s[:, None] * (ub - ua)[None, :],
                                                va[None, :] + s[:, None] * (vb - va)[None, :])
                out[r] = segment_distance_near(*relative_pair(steps[name], i, j)) - self.eps[name]
        pen = [r for r, it in enumerate(items) if it.kind == "penetration"]
        if pen:
            pa = np.stack([x[items[r].a[0]][:, items[r].a[1]] for r in pen])
            pb = np.stack([x[items[r].a[0]][:, items[r].a[1] + 1] for r in pen])
            out[pen] = self.section.clearance(pa, pb) + self.tol
        pairs = [r for r, it in enumerate(items) if it.kind == "cross"]
        if pairs:
            a0 = np.stack([x[items[r].a[0]][:, items[r].a[1]] for r in pairs])
            a1 = np.stack([x[items[r].a[0]][:, items[r].a[1] + 1] for r in pairs])
            b0 = np.stack([x[items[r].b[0]][:, items[r].b[1]] for r in pairs])
            b1 = np.stack([x[items[r].b[0]][:, items[r].b[1] + 1] for r in pairs])
            eps = np.array([max(self.eps[items[r].a[0]], self.eps[items[r].b[0]]) for r in pairs])[:, None]
            out[pairs] = segment_segment_distance(a0, a1, b0, b1) - eps
        return out


def _grasp_state(problem: Problem, controls: Mapping[str, tuple[Sequence[float], Sequence[float]]]) -> State:
    return {f.name: tuple(tuple(control_value(x) for x in part) for part in controls[f.name][:2])
            for f in problem.hand.fingers}


def moves_between(a: State, b: State) -> int:
    return sum(int(x != y) for n in a for pa, pb in zip(a[n], b[n], strict=True) for x, y in zip(pa, pb, strict=True))


def certify_schedule(motion: Motion, stages: Sequence[State], deadline: float | None = None,
                     max_pieces: int = MAX_PIECES) -> tuple[Verdict, int]:
    """Every stage certified from rest (the first verdict that is not, with its stage index)."""
    prev = rest(motion.problem)
    total = 0
    for i, st in enumerate(stages):
        why = motion.invalid(st)
        if why is not None:  # the stage's end itself, by the verifier's rules
            return Verdict(False, True, 1.0, f"stage {i + 1}: at its end: {why}", total), i
        v = motion.stage(prev, st, max_pieces, deadline)
        total += v.pieces
        if not v.certified:
            return Verdict(False, v.refuted, v.at, f"stage {i + 1}: {v.reason}", total), i
        prev = st
    return Verdict(True, pieces=total), len(stages)


def check_schedule(problem: Problem, grasp: Any) -> dict[str, Any]:
    """The verifier's check of a grasp's ``approach`` (planner.model.schema.Stage list): every stage
    lists every finger once with K controls, the last ends at the grasp's controls, and every
    stage is certified from rest (:func:`certify_schedule`, within ``options.approach_time_limit``)."""
    names = [f.name for f in problem.hand.fingers]
    ks = {f.name: f.phalanges for f in problem.hand.fingers}
    stages: list[State] = []
    count = len(grasp.approach)
    motion_fingers = {f.name: f for f in problem.hand.fingers}
    for n, stage in enumerate(grasp.approach):
        listed = [fc.name for fc in stage.fingers]
        if sorted(listed) != sorted(names):
            return {"certified": False, "stages": count, "stage": n + 1,
                    "reason": f"approach stage {n + 1} must list every finger of the hand once ({', '.join(names)}; "
                              f"got {', '.join(listed)})"}
        st = {}
        for fc in stage.fingers:
            if len(fc.u) != ks[fc.name] or len(fc.v) != ks[fc.name]:
                return {"certified": False, "stages": count, "stage": n + 1, "finger": fc.name,
                        "reason": f"approach stage {n + 1}: finger {fc.name!r} needs {ks[fc.name]} entries in u and v"}
            wrong = controls_errors(motion_fingers[fc.name], fc.u, fc.v)
            if wrong:
                return {"certified": False, "stages": count, "stage": n + 1, "finger": fc.name,
                        "reason": f"approach stage {n + 1}: {wrong[0][0]}: {wrong[0][1]}"}
            st[fc.name] = (tuple(control_value(x) for x in fc.u), tuple(control_value(x) for x in fc.v))
        stages.append(st)
    goal = _grasp_state(problem, {fc.name: (fc.u, fc.v) for fc in grasp.fingers})
    if not stages or stages[-1] != goal:
        return {"certified": False, "stages": count, "stage": count,
                "reason": "the approach's last stage must end at the grasp's controls"}
    motion = Motion(problem)
    verdict, at = certify_schedule(motion, stages, time.monotonic() + problem.options.approach_time_limit)
    moves = sum(moves_between(a, b) for a, b in zip([rest(problem), *stages[:-1]], stages, strict=True))
    out: dict[str, Any] = {"certified": verdict.certified, "stages": len(stages), "moves": moves,
                           "pieces": verdict.pieces, "reason": verdict.reason or ""}
    if not verdict.certified:
        out.update({"stage": at + 1, "refuted": verdict.refuted, "at": verdict.at,
                    "reason": f"approach {verdict.reason}" + ("" if verdict.refuted else " (not certified)")})
    return out
