"""The approach motion (docs/contract.md, approach; seed 001's "optimal control strategies"):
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

**Schedules** (:func:`plan_approach`). The prefix schedule always exists: rotations first
while everything is retracted (nothing moves), then, stage by stage, the next extended phalanx of
every finger (its ``r``-th extended phalanx in stage ``r``): every intermediate chain is part of
the final one, so it is valid; the certifier proves it exactly. Shorter candidates, fewest stages
first: one stage (everything at once); then the extended phalanges of every finger cut into
consecutive blocks of ranks, the rotations with the first block or alone before it. Every stage
ends at a binary state for a binary finger (each control at 0 or its final value), and every
control changes exactly once, so the moves are the fewest possible (the grasp's non-zero
controls). When the first certified candidate is not proven minimal, the **search over binary
stage ends** (:func:`search`) looks, per finger, for monotone schedules of 1-3 stages that its
vectorised refutation (:class:`StageTest`: samples and exact instants) leaves, certifies them,
runs the fingers side by side, and bounds the stage count from below (:func:`finger_lower_bound`:
a hand's schedule is a schedule of each of its fingers). The stage count is proven minimal when
it reaches the bound.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .geometry import (
    MEET_RTOL,
    fingers_cross,
    meet_eps,
    phalanx_steps,
    relative_pair,
    segment_phalanges,
    self_intersecting_batch,
    self_intersections,
)
from .geometry.plane import segment_distance_near, segment_segment_distance
from .kinematics import junctions_batch, phalanx_lengths
from .result import control_value
from .schema import Problem, controls_errors

#: intervals a stage's certification may use (beyond: uncertified)
MAX_PIECES = 60_000
#: the piece budget of a stage of a candidate schedule (the prefix schedule is certified exactly)
SEARCH_PIECES = 8_000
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


# ----------------------------------------------------------------------------------------------
# schedules

@dataclass
class Schedule:
    stages: list[State]
    certified: bool
    minimal: bool
    moves: int
    prefix_stages: int
    fallback: bool
    reason: str = ""
    pieces: int = 0
    tried: int = 0
    refuted: list[int] = field(default_factory=list)  # stage counts proven impossible

    def to_list(self, problem: Problem) -> list[dict[str, Any]]:
        return [{"fingers": [{"name": f.name, "u": list(st[f.name][0]), "v": list(st[f.name][1])}
                             for f in problem.hand.fingers]} for st in self.stages]

    def info(self) -> dict[str, Any]:
        return {"certified": self.certified, "stages": len(self.stages), "moves": self.moves,
                "minimal": self.minimal, "prefix_stages": self.prefix_stages, "fallback": self.fallback,
                "pieces": self.pieces, "schedules_tried": self.tried, "reason": self.reason}


def _grasp_state(problem: Problem, controls: Mapping[str, tuple[Sequence[float], Sequence[float]]]) -> State:
    return {f.name: tuple(tuple(control_value(x) for x in part) for part in controls[f.name][:2])
            for f in problem.hand.fingers}


def moves_between(a: State, b: State) -> int:
    return sum(int(x != y) for n in a for pa, pb in zip(a[n], b[n], strict=True) for x, y in zip(pa, pb, strict=True))


def _ranks(problem: Problem, goal: State) -> dict[str, list[int]]:
    """Per finger, its extended phalanges (u > 0 at the grasp), in order."""
    return {f.name: [k for k, x in enumerate(goal[f.name][0]) if x > 0] for f in problem.hand.fingers}


def _state(problem: Problem, goal: State, upto: int, rotated: bool, turned: int | None = None) -> State:
    """The goal with, per finger, only its first ``upto`` extended phalanges out, rotations at
    the goal's (``rotated``) or at 0; ``turned``: only the joints up to the finger's
    ``turned``-th extended phalanx at the goal's (the later ones turn in a later stage)."""
    ranks = _ranks(problem, goal)
    out = {}
    for f in problem.hand.fingers:
        u, v = goal[f.name]
        keep = set(ranks[f.name][:upto])
        if not rotated:
            vv = (0,) * len(v)
        elif turned is None or turned >= len(ranks[f.name]):
            vv = tuple(v)
        else:
            last = ranks[f.name][turned - 1] if turned > 0 else -1
            vv = tuple(x if k <= last else 0 for k, x in enumerate(v))
        out[f.name] = (tuple(x if k in keep else 0 for k, x in enumerate(u)), vv)
    return out


def candidates(problem: Problem, goal: State) -> list[list[State]]:
    """Schedules to try, fewest stages first (module docstring): everything at once; two stages
    (the first ``r`` extended phalanges of every finger, the joints up to the ``r``-th or the
    ``r - 1``-th of them turned, then the rest); the rotations with the first two extended phalanges of every finger,
    then one more per stage; the rotations with the first one, then one more per stage; the
    prefix schedule last."""
    depth = max((len(r) for r in _ranks(problem, goal).values()), default=0)
    out: list[list[State]] = [[goal]]
    # two stages: the first r extended phalanges of every finger out, the joints up to the
    # t-th of them turned (t = r or r - 1), the rest in the second stage
    for r in range(1, depth):
        for t in (r, r - 1):
            out.append([_state(problem, goal, r, True, t), goal])
    if depth >= 2:
        out.append([_state(problem, goal, r, True) for r in range(2, depth)] + [goal])
    out.append([_state(problem, goal, r, True) for r in range(1, depth)] + [goal])
    out.append(prefix_schedule(problem, goal))
    seen: set[tuple] = set()
    unique = []
    for sched in out:
        k = _key(sched)
        if k not in seen:
            seen.add(k)
            unique.append(sched)
    return unique


def _key(sched: list[State]) -> tuple:
    return tuple(tuple(sorted(s.items())) for s in sched)


def prefix_schedule(problem: Problem, goal: State) -> list[State]:
    """Rotations first (everything retracted), then each finger's next extended phalanx per stage."""
    depth = max((len(r) for r in _ranks(problem, goal).values()), default=0)
    rotated = any(any(x for x in goal[f.name][1]) for f in problem.hand.fingers)
    stages = [_state(problem, goal, 0, True)] if rotated else []
    stages += [_state(problem, goal, r, True) for r in range(1, depth + 1)]
    if not stages or stages[-1] != goal:
        stages.append(goal)
    return stages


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


def plan_approach(problem: Problem, controls: Mapping[str, tuple[Sequence[float], Sequence[float]]],
                  seconds: float, motion: Motion | None = None) -> Schedule:
    """The schedule for a grasp's controls: the fewest stages found within ``seconds`` (the
    candidates, then the search over binary stage ends), else the prefix schedule (module
    docstring); proven minimal when no schedule with fewer stages exists (:func:`search`)."""
    motion = motion or Motion(problem)
    goal = _grasp_state(problem, controls)
    deadline = time.monotonic() + seconds
    prefix = prefix_schedule(problem, goal)
    moves = moves_between(rest(problem), goal)
    tried = 0
    pieces = 0
    lower = 1
    found: list[State] | None = None
    for sched in candidates(problem, goal):
        if time.monotonic() > deadline:
            break
        if sched == prefix:
            break  # certified below, without the time limit
        tried += 1
        verdict, at = certify_schedule(motion, sched, deadline, SEARCH_PIECES)
        pieces += verdict.pieces
        if verdict.certified:
            found = sched
            break
        if len(sched) == 1 and verdict.refuted:
            lower = 2
    best = len(found or prefix)
    if best > lower and time.monotonic() < deadline:
        # the search stops a little early: what it finds must still be returned within the limit
        res = search(motion, goal, best, lower, deadline - SEARCH_MARGIN * seconds)
        tried, pieces, lower = tried + res.tried, pieces + res.pieces, max(lower, res.lower)
        if res.stages is not None and len(res.stages) < best:
            found = res.stages
    if found is not None:
        return Schedule(found, True, len(found) <= lower, moves, len(prefix), False, "", pieces, tried)
    verdict, _ = certify_schedule(motion, prefix, None)
    pieces += verdict.pieces
    tried += 1
    fallback = time.monotonic() > deadline
    return Schedule(prefix if verdict.certified else [], verdict.certified, len(prefix) <= lower and verdict.certified,
                    moves, len(prefix), fallback, "" if verdict.certified else verdict.reason, pieces, tried)


@dataclass
class SearchResult:
    stages: list[State] | None  # a certified schedule with fewer stages than asked, or None
    lower: int  # every schedule has at least this many stages
    tried: int = 0
    pieces: int = 0


def search(motion: Motion, goal: State, best: int, lower: int, deadline: float | None = None) -> SearchResult:
    """What the search over binary stage ends adds to a schedule of ``best`` stages (only for
    hands of binary fingers; the stages of a continuous finger may end anywhere): per finger,
    the fewest stages (up to :data:`SEARCH_STAGES`) of a monotone schedule (every control moves
    once) that samples do not refute, certified for that finger alone; the fingers' schedules
    run side by side (a finger done early holds its grasp) and certified together (the coplanar
    fingers' crossings). Then the lower bound: a hand's schedule is one of each finger, so the
    largest of the fingers' bounds (:func:`finger_lower_bound`) bounds it; it is computed as far
    as the schedule's stage count needs. Within ``deadline``: what is done when it runs out stands."""
    problem = motion.problem
    out = SearchResult(None, lower)
    if any(f.controls == "continuous" for f in problem.hand.fingers):
        return out
    shortest = min(float(DENSE_ORDER.min()), float(SEARCH_ORDER.min()))  # and 1 - the largest: the same
    if any(float(np.min(motion.lengths[f.name])) * shortest < motion.eps[f.name] for f in problem.hand.fingers):
        return out  # a sample's phalanges must all be segments for the batch rules (never, in practice)
    moving = [f for f in problem.hand.fingers if any(goal[f.name][0]) or any(goal[f.name][1])]
    tests = {f.name: StageTest(motion, f, deadline) for f in moving}
    try:
        paths: dict[str, list[State]] = {}
        for f in moving:
            sub = Motion(problem.model_copy(update={"hand": problem.hand.model_copy(update={"fingers": [f]})}))
            for n in range(1, min(best - 1, SEARCH_STAGES) + 1):
                sampled = monotone_paths(tests[f.name], goal[f.name], n)
                dense = []
                for start in range(0, len(sampled), 32):  # the denser samples, until enough pass
                    chunk = sampled[start:start + 32]
                    dense += [p for p, bad in zip(chunk, tests[f.name].paths_refuted(chunk), strict=True) if not bad]
                    if len(dense) >= CERTIFY_TRIES:
                        break
                for path in dense[:CERTIFY_TRIES]:
                    out.tried += 1
                    verdict, _ = certify_schedule(sub, [{f.name: st} for st in path], deadline, SEARCH_PIECES)
                    out.pieces += verdict.pieces
                    if verdict.certified:
                        paths[f.name] = [{f.name: st} for st in path]
                        break
                if f.name in paths:
                    break
            if f.name not in paths:
                break
        if len(paths) == len(moving) and moving:
            n = max(len(p) for p in paths.values())
            for late in (False, True):  # a finger done early holds its grasp (or starts late)
                stages = []
                for t in range(n):
                    st = dict(goal)
                    for name, p in paths.items():
                        i = t - (n - len(p)) if late else t
                        st[name] = rest(problem)[name] if i < 0 else p[min(i, len(p) - 1)][name]
                    stages.append(st)
                out.tried += 1
                verdict, _ = certify_schedule(motion, stages, deadline, SEARCH_PIECES)
                out.pieces += verdict.pieces
                if verdict.certified:
                    out.stages = stages
                    break
        want = best if out.stages is None else len(out.stages)  # proven minimal if the bound reaches it
        for f in sorted(moving, key=lambda f: -len(paths.get(f.name, [None] * best))):
            if out.lower >= want or want > 3:
                break
            out.lower = max(out.lower, finger_lower_bound(tests[f.name], goal[f.name], want))
    except _Out:
        pass
    return out


def check_schedule(problem: Problem, grasp: Any) -> dict[str, Any]:
    """The verifier's check of a grasp's ``approach`` (planner.schema.Stage list): every stage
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


def attach(problem: Problem, grasps: Sequence[Any], seconds: float) -> list[Any]:
    """The planned grasps with their approach schedules (``options.approach``): one deadline of
    ``seconds`` shared by all, each falling back to its prefix schedule when it is out."""
    from dataclasses import replace

    motion = Motion(problem)
    end = time.monotonic() + seconds
    out = []
    for g in grasps:
        controls = {n: (u, v) for n, (u, v, _a) in g.candidate.fingers.items()}
        t0 = time.monotonic()
        sched = plan_approach(problem, controls, max(0.0, end - t0), motion)
        info = sched.info()
        info["wall_time"] = time.monotonic() - t0
        out.append(replace(g, approach=sched.to_list(problem) if sched.certified else None, approach_info=info))
    return out




# ----------------------------------------------------------------------------------------------
# the search over binary intermediate states: shorter schedules and lower bounds on the stage count

#: a binary finger of at most this many phalanges is bounded over all its 4^K states; a longer
#: one from its first SEARCH_K (the later ones held retracted: a schedule of the finger with them
#: retracted is one of the shorter finger, under the same rules, so its stage count bounds)
SEARCH_K = 7
#: the states of a stage at which the search refutes it, in the order tried (interior, evenly
#: spaced, the middle first: every phalanx that moves is then a segment, so the rules are the
#: batch versions of the verifier's)
SEARCH_ORDER = np.array([8, 4, 12, 2, 6, 10, 14, 1, 3, 5, 7, 9, 11, 13, 15, 16]) / 17.0
#: the denser samples a schedule passes before the certifier tries it (every 1/64, in the order
#: of halvings)
DENSE_ORDER = np.array(sorted(np.arange(1, 64), key=lambda i: (-(i & -i), i))) / 64.0
#: stages per vectorised batch
BATCH = 1 << 12
#: the most stages of one finger the search looks for between rest and the grasp
SEARCH_STAGES = 3
#: controls of one finger beyond which the monotone search stops at two stages
MONOTONE_PAIRS = 12
#: a finger's sampled schedules the search certifies, at most, per stage count
CERTIFY_TRIES = 12
#: two-stage monotone schedules: middles looked at per batch, and enough found to stop
MONOTONE_CHUNK = 1024
MONOTONE_ENOUGH = 256
#: the share of the approach's time limit the search leaves for what follows it
SEARCH_MARGIN = 0.03


class _Out(Exception):
    """The approach's time limit ran out inside the search."""


class StageTest:
    """The search's vectorised refutation of stages of one binary finger: a stage is refuted
    when it ends at an invalid state or one of its :data:`SEARCH_ORDER` states is (the
    verifier's rules, batch versions: planner.geometry). Exact; never a certificate."""

    def __init__(self, motion: Motion, f: Any, deadline: float | None = None) -> None:
        self.motion, self.f, self.deadline = motion, f, deadline

    def paths_refuted(self, paths: Sequence[Sequence[tuple[Sequence[int], Sequence[int]]]],
                      samples: np.ndarray = DENSE_ORDER) -> np.ndarray:
        """Per schedule of this finger (stage ends, from rest, all of one length): whether a
        stage of it is refuted at ``samples``."""
        K = self.f.phalanges
        if not paths:
            return np.zeros(0, dtype=bool)
        ends = np.array([[np.zeros((2, K))] + [np.array(st, dtype=float) for st in p] for p in paths])
        out = np.zeros(len(paths), dtype=bool)
        for t in range(ends.shape[1] - 1):
            r = np.flatnonzero(~out)
            a, b = ends[r, t], ends[r, t + 1]
            out[r] = self.refuted(a[:, 0], a[:, 1], b[:, 0], b[:, 1], samples)
        return out

    def instants(self, UA: np.ndarray, VA: np.ndarray, UB: np.ndarray, VB: np.ndarray) -> np.ndarray:
        """Stages refuted at an instant no sample meets (exact, rows of binary ends):

        * two consecutive segments fold back: the phalanges that extend on the stage are
          segments inside it, two with none between them are consecutive, and their turn (linear
          in ``s``) passes an odd multiple of pi there, where both are segments;
        * a phalanx grows out from nothing between two segments (nothing else between; they are
          out, or grow and are longer, so they are segments before it), turned from one of them
          by more than a right angle (cosine below -0.01): when it reaches the meet distance its
          far end is closer than that to the other segment (the turns have not moved yet)."""
        f, eps, lengths = self.f, self.motion.eps[self.f.name], self.motion.lengths[self.f.name]
        n, K = UA.shape
        out = np.zeros(n, dtype=bool)
        present = (UA > 0) | (UB > 0)
        ca, cb = np.cumsum(VA, axis=1) * f.omega, np.cumsum(VB, axis=1) * f.omega
        count = np.cumsum(present, axis=1)
        for i in range(K):
            for j in range(i + 1, K):
                rows = np.flatnonzero(present[:, i] & present[:, j] & (count[:, j - 1] == count[:, i]) & ~out)
                if rows.size == 0:
                    continue
                t0, t1 = ca[rows, j] - ca[rows, i], cb[rows, j] - cb[rows, i]
                lo, hi = np.minimum(t0, t1), np.maximum(t0, t1)
                x = (2 * np.ceil((lo - math.pi) / (2 * math.pi)) + 1) * math.pi  # the first odd multiple >= lo
                with np.errstate(divide="ignore", invalid="ignore"):
                    s = np.where(hi > lo, (x - t0) / (t1 - t0), 0.5)
                flat = (hi == lo) & (np.abs(np.sin(lo)) <= 0.5 * MEET_RTOL) & (np.cos(lo) < 0)  # the verifier's test
                inside = ((x > lo + 1e-9) & (x < hi - 1e-9)) | flat
                seg = ((UA[rows, i] + s * (UB[rows, i] - UA[rows, i])) * lengths[i] >= eps) & (
                    (UA[rows, j] + s * (UB[rows, j] - UA[rows, j])) * lengths[j] >= eps)
                out[rows[inside & seg]] = True
        # growing out between two segments, nothing else extending between them
        for j in range(1, K - 1):
            grow = (UA[:, j] == 0) & (UB[:, j] > 0) & ~out
            if not grow.any():
                continue
            # a segment when j reaches the meet distance: out already, or growing and longer
            seg = (UA > 0) | ((UB > 0) & (lengths[None, :] * UB > lengths[j] * UB[:, j:j + 1]))
            for i in range(j):
                before = grow & seg[:, i] & ~present[:, i + 1:j].any(axis=1)
                if not before.any():
                    continue
                for k in range(j + 1, K):
                    rows = np.flatnonzero(before & seg[:, k] & ~present[:, j + 1:k].any(axis=1))
                    if rows.size == 0:
                        continue
                    t1 = ca[rows, j] - ca[rows, i]
                    t2 = ca[rows, k] - ca[rows, j]
                    out[rows[(np.cos(t1) < -0.01) | (np.cos(t2) < -0.01)]] = True
        return out

    def invalid(self, U: np.ndarray, V: np.ndarray) -> np.ndarray:
        """The rules on rows of states whose nonzero lengths are all segments (binary states and
        the interior samples between them): penetration first (cheap), then self-intersection."""
        m, f = self.motion, self.f
        bad = np.zeros(U.shape[0], dtype=bool)
        if m.interacting[f.name]:
            x = junctions_batch(f, U, V)
            bad = np.any((m.section.depth(x[:, :-1], x[:, 1:]) > m.tol) & (U > 0), axis=1)
        rest_ = np.flatnonzero(~bad)
        if rest_.size:
            bad[rest_] = self_intersecting_batch(f, U[rest_], V[rest_])
        return bad

    def refuted(self, UA: np.ndarray, VA: np.ndarray, UB: np.ndarray, VB: np.ndarray,
                samples: np.ndarray = SEARCH_ORDER) -> np.ndarray:
        """Per row (``A`` and ``B`` broadcast to ``(N, K)``): whether the stage ``A -> B`` is
        refuted: its end, the instants (:meth:`instants`), then the samples in groups (the first,
        the next 3, 12, the rest) over the rows not refuted yet, in the order given; in chunks,
        the deadline checked between."""
        UA, VA, UB, VB = np.broadcast_arrays(*(np.atleast_2d(np.asarray(t, dtype=float)) for t in (UA, VA, UB, VB)))
        out = np.zeros(UA.shape[0], dtype=bool)
        for start in range(0, out.size, BATCH):
            self._check()
            c = slice(start, start + BATCH)
            ua, va, ub, vb = UA[c], VA[c], UB[c], VB[c]
            bad = self.invalid(ub, vb)
            r = np.flatnonzero(~bad)
            bad[r] = self.instants(ua[r], va[r], ub[r], vb[r])
            for group in (samples[:1], samples[1:4], samples[4:16], samples[16:]):  # 1, 3, 12, the rest
                r = np.flatnonzero(~bad)
                if r.size == 0 or group.size == 0:
                    continue
                self._check()
                g = group[None, :, None]
                us = (ua[r][:, None, :] + g * (ub[r] - ua[r])[:, None, :]).reshape(-1, ua.shape[1])
                vs = (va[r][:, None, :] + g * (vb[r] - va[r])[:, None, :]).reshape(-1, ua.shape[1])
                bad[r] = self.invalid(us, vs).reshape(r.size, group.size).any(axis=1)
            out[c] = bad
        return out

    def _check(self) -> None:
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise _Out


def finger_lower_bound(test: StageTest, goal: tuple[Sequence[float], Sequence[float]], need: int = 3) -> int:
    """The fewest stages (up to 3) any schedule of the finger needs, stage ends binary: 1 unless
    the one stage is refuted; 3 when no binary state is both reached from rest and left for the
    goal by unrefuted stages (met in the middle over all 4^k states of the first
    ``k = min(K, SEARCH_K)`` phalanges, the later held retracted), else 2. Undecided stages
    count as possible, so the bound is sound. ``need``: the bound wanted (2: the one stage only)."""
    f = test.f
    kk, K = min(f.phalanges, SEARCH_K), f.phalanges
    gu = np.array([list(goal[0][:kk]) + [0] * (K - kk)], dtype=float)
    gv = np.array([list(goal[1][:kk]) + [0] * (K - kk)], dtype=float)
    zero = np.zeros((1, K))
    if not any(goal[0]):
        return 0
    if not test.refuted(zero, zero, np.array([goal[0]], dtype=float), np.array([goal[1]], dtype=float))[0]:
        return 1
    if need <= 2:
        return 2
    bits = ((np.arange(4 ** kk)[:, None] >> np.arange(2 * kk - 1, -1, -1)[None, :]) & 1).astype(float)
    pad = np.zeros((4 ** kk, K - kk))
    U, V = np.hstack([bits[:, :kk], pad]), np.hstack([bits[:, kk:], pad])
    reach = ~test.refuted(zero, zero, U, V)
    leave = ~test.refuted(U[reach], V[reach], gu, gv)
    return 2 if leave.any() else 3


class MonotonePaths(Sequence):
    """A finger's monotone schedules found by :func:`monotone_paths`, as rows of stage-end masks
    (bits: the goal's nonzero controls kept), turned into states only when read."""

    def __init__(self, on: list[tuple[str, int]], K: int, rows: np.ndarray, goal: tuple) -> None:
        self.on, self.K, self.rows, self.goal = on, K, rows, goal

    def __len__(self) -> int:
        return int(self.rows.shape[0])

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        return [self.state(int(m)) for m in self.rows[i]] + [self.goal]

    def states(self, masks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        U, V = np.zeros((masks.size, self.K)), np.zeros((masks.size, self.K))
        for bit, (kind, k) in enumerate(self.on):
            sel = ((masks >> bit) & 1).astype(bool)
            (U if kind == "u" else V)[sel, k] = 1.0
        return U, V

    def state(self, mask: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
        u, v = self.states(np.array([mask]))
        return _finger_state(u[0], v[0])


def monotone_paths(test: StageTest, goal: tuple[Sequence[float], Sequence[float]], stages: int) -> MonotonePaths:
    """Schedules of one finger with ``stages`` stages (up to 3) in which every control moves once
    (the fewest moves: every stage end keeps a subset of the goal's nonzero controls, growing)
    that no sample refutes; two stages: the middle's subset of about half the controls first.
    Three stages only for fingers of at most :data:`MONOTONE_PAIRS` nonzero controls."""
    f = test.f
    K = f.phalanges
    gu, gv = np.asarray(goal[0], dtype=float), np.asarray(goal[1], dtype=float)
    on = [("u", k) for k in range(K) if gu[k]] + [("v", k) for k in range(K) if gv[k]]
    c = len(on)
    end = _finger_state(gu, gv)
    none = MonotonePaths(on, K, np.zeros((0, max(0, stages - 1)), dtype=np.int64), end)
    if c == 0 or stages < 1 or stages > 3 or (stages == 3 and c > MONOTONE_PAIRS):
        return none
    zero = np.zeros((1, K))
    if stages == 1:
        ok = not test.refuted(zero, zero, gu[None], gv[None])[0]
        return MonotonePaths(on, K, np.zeros((1 if ok else 0, 0), dtype=np.int64), end)
    masks = np.arange(1, (1 << c) - 1)
    if stages == 2:  # the middle's subsets of about half the controls first, until enough pass
        sizes = np.array([bin(int(m)).count("1") for m in masks])
        masks = masks[np.argsort(np.abs(sizes - c / 2), kind="stable")]
        good = []
        for start in range(0, masks.size, MONOTONE_CHUNK):
            chunk = masks[start:start + MONOTONE_CHUNK]
            U, V = none.states(chunk)
            r = np.flatnonzero(~test.refuted(zero, zero, U, V))
            good.append(chunk[r[~test.refuted(U[r], V[r], gu[None], gv[None])]])
            if sum(g.size for g in good) >= MONOTONE_ENOUGH:
                break
        return MonotonePaths(on, K, np.concatenate(good)[:, None], end)
    U, V = none.states(masks)
    reach = ~test.refuted(zero, zero, U, V)
    last = masks[~test.refuted(U, V, gu[None], gv[None])]
    pa_, pb_ = [], []
    for a in masks[reach]:  # the pairs a inside b, a != b
        test._check()
        b = last[((int(a) & last) == a) & (last != a)]
        pa_.append(np.full(b.size, a))
        pb_.append(b)
    pa = np.concatenate(pa_) if pa_ else np.zeros(0, dtype=np.int64)
    pb = np.concatenate(pb_) if pb_ else np.zeros(0, dtype=np.int64)
    if pa.size == 0:
        return none
    ok = ~test.refuted(*none.states(pa), *none.states(pb))
    return MonotonePaths(on, K, np.stack([pa[ok], pb[ok]], axis=1), end)


def _finger_state(u: np.ndarray, v: np.ndarray) -> tuple[tuple[int, ...], tuple[int, ...]]:
    return tuple(int(x) for x in u), tuple(int(x) for x in v)
