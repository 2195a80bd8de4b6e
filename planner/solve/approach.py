"""The approach motion's search (docs/contract.md, approach; seed 001's "optimal control
strategies"): the fewest stages from rest to a grasp, each certified by planner.check.certificate.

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

from ..check.certificate import (
    Motion,
    State,
    _grasp_state,
    certify_schedule,
    moves_between,
    rest,
)
from ..check.result import first_of_each
from ..geometry import (
    MEET_RTOL,
    self_intersecting_batch,
)
from ..geometry.kinematics import junctions_batch
from ..model.schema import Problem

#: the piece budget of a stage of a candidate schedule (the prefix schedule is certified exactly)
SEARCH_PIECES = 8_000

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
    work: int = 0
    stopped_by: str | None = None  # "budget" or "time_limit" when the search was cut short

    def to_list(self, problem: Problem) -> list[dict[str, Any]]:
        return [{"fingers": [{"name": f.name, "u": list(st[f.name][0]), "v": list(st[f.name][1])}
                             for f in problem.hand.fingers]} for st in self.stages]

    def info(self) -> dict[str, Any]:
        return {"certified": self.certified, "stages": len(self.stages), "moves": self.moves,
                "minimal": self.minimal, "prefix_stages": self.prefix_stages, "fallback": self.fallback,
                "pieces": self.pieces, "schedules_tried": self.tried, "reason": self.reason, "work": self.work,
                "stopped_by": self.stopped_by}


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
    return first_of_each(out, _key)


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


def plan_approach(problem: Problem, controls: Mapping[str, tuple[Sequence[float], Sequence[float]]],
                  seconds: float, motion: Motion | None = None, budget: int | None = None) -> Schedule:
    """The schedule for a grasp's controls: the fewest stages found within ``budget`` units of
    work (:class:`Work`; default ``options.approach_budget``: the same schedule on every machine)
    and, a safety cap, ``seconds`` (the candidates, then the search over binary stage ends), else
    the prefix schedule (module docstring); proven minimal when no schedule with fewer stages
    exists (:func:`search`). ``stopped_by`` says which of the two cut the search short."""
    motion = motion or Motion(problem)
    goal = _grasp_state(problem, controls)
    deadline = time.monotonic() + seconds
    # the search stops a little early: what it finds must still be returned within the limit
    work = Work(problem.options.approach_budget if budget is None else budget, deadline - SEARCH_MARGIN * seconds)
    prefix = prefix_schedule(problem, goal)
    moves = moves_between(rest(problem), goal)
    tried = 0
    pieces = 0
    lower = 1
    found: list[State] | None = None
    for sched in candidates(problem, goal):
        if sched == prefix or work.out():
            break  # the prefix is certified below, without the time limit
        tried += 1
        verdict = work.certify(motion, sched, deadline)
        pieces += verdict.pieces
        if verdict.certified:
            found = sched
            break
        if len(sched) == 1 and verdict.refuted:
            lower = 2
    best = len(found or prefix)
    if best > lower and not work.out():
        res = search(motion, goal, best, lower, work)
        tried, pieces, lower = tried + res.tried, pieces + res.pieces, max(lower, res.lower)
        if res.stages is not None and len(res.stages) < best:
            found = res.stages
    if found is not None:
        return Schedule(found, True, len(found) <= lower, moves, len(prefix), False, "", pieces, tried,
                        work=work.done, stopped_by=work.stopped_by)
    verdict, _ = certify_schedule(motion, prefix, None)
    pieces += verdict.pieces
    tried += 1
    fallback = work.stopped_by is not None
    return Schedule(prefix if verdict.certified else [], verdict.certified, len(prefix) <= lower and verdict.certified,
                    moves, len(prefix), fallback, "" if verdict.certified else verdict.reason, pieces, tried,
                    work=work.done, stopped_by=work.stopped_by)


class Work:
    """The approach search's budget, counted in work done, not seconds (docs/contract.md,
    approach): every state the search's vectorised test evaluates (:class:`StageTest`) counts 1,
    every margin the certifier evaluates (a rule at an instant: ``Motion.evaluations``) 1. Taken
    at fixed points of the search, so the same problem stops at the same point on every machine;
    the time limit (``deadline``) is a safety cap. ``stopped_by``: ``"budget"``,
    ``"time_limit"`` or None (the search finished)."""

    def __init__(self, budget: int, deadline: float | None = None) -> None:
        self.budget, self.deadline = budget, deadline
        self.done = 0
        self.stopped_by: str | None = None

    def certify(self, motion: Motion, stages: list[State], deadline: float | None) -> Any:
        """A candidate schedule certified (:func:`certify_schedule`, :data:`SEARCH_PIECES` a stage),
        its margins spent."""
        before = motion.evaluations
        verdict, _ = certify_schedule(motion, stages, deadline, SEARCH_PIECES)
        self.done += motion.evaluations - before
        return verdict

    def out(self) -> bool:
        """Whether the search must stop (and why, in ``stopped_by``)."""
        if self.stopped_by is None and self.done >= self.budget:
            self.stopped_by = "budget"
        if self.stopped_by is None and self.deadline is not None and time.monotonic() > self.deadline:
            self.stopped_by = "time_limit"
        return self.stopped_by is not None

    def take(self, n: int) -> None:
        """Spend ``n`` before doing it: :class:`_Out` instead when that is beyond the budget, or
        the cap is reached."""
        if self.out():
            raise _Out
        if self.done + n > self.budget:
            self.stopped_by = "budget"
            raise _Out
        self.done += int(n)


@dataclass
class SearchResult:
    stages: list[State] | None  # a certified schedule with fewer stages than asked, or None
    lower: int  # every schedule has at least this many stages
    tried: int = 0
    pieces: int = 0


def search(motion: Motion, goal: State, best: int, lower: int, work: Work | None = None) -> SearchResult:
    """What the search over binary stage ends adds to a schedule of ``best`` stages (only for
    hands of binary fingers; the stages of a continuous finger may end anywhere): per finger,
    the fewest stages (up to :data:`SEARCH_STAGES`) of a monotone schedule (every control moves
    once) that samples do not refute, certified for that finger alone; the fingers' schedules
    run side by side (a finger done early holds its grasp) and certified together (the coplanar
    fingers' crossings). Then the lower bound: a hand's schedule is one of each finger, so the
    largest of the fingers' bounds (:func:`finger_lower_bound`) bounds it; it is computed as far
    as the schedule's stage count needs. Within ``work`` (:class:`Work`): what is done when it is
    used up stands."""
    problem = motion.problem
    work = work or Work(problem.options.approach_budget)
    deadline = work.deadline
    out = SearchResult(None, lower)
    if any(f.controls == "continuous" for f in problem.hand.fingers):
        return out
    shortest = min(float(DENSE_ORDER.min()), float(SEARCH_ORDER.min()))  # and 1 - the largest: the same
    if any(float(np.min(motion.lengths[f.name])) * shortest < motion.eps[f.name] for f in problem.hand.fingers):
        return out  # a sample's phalanges must all be segments for the batch rules (never, in practice)
    moving = [f for f in problem.hand.fingers if any(goal[f.name][0]) or any(goal[f.name][1])]
    tests = {f.name: StageTest(motion, f, work) for f in moving}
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
                    work.take(0)  # raises when the budget or the cap is out
                    out.tried += 1
                    verdict = work.certify(sub, [{f.name: st} for st in path], deadline)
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
                work.take(0)
                out.tried += 1
                verdict = work.certify(motion, stages, deadline)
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


def attach(problem: Problem, grasps: Sequence[Any], seconds: float) -> list[Any]:
    """The planned grasps with their approach schedules (``options.approach``): each its own
    ``options.approach_budget`` of work, one deadline of ``seconds`` (the safety cap) shared by
    all, each falling back to its prefix schedule when it is out."""
    from dataclasses import replace

    motions: dict[str | None, Motion] = {}
    end = time.monotonic() + seconds
    out = []
    for g in grasps:
        controls = {n: (u, v) for n, (u, v, _a) in g.candidate.fingers.items()}
        t0 = time.monotonic()
        key = g.candidate.pose_key()  # a free pose's grasp is approached where it holds the object
        if key not in motions:
            motions[key] = Motion(problem if key is None else problem.at(dict(g.candidate.pose)))
        motion = motions[key]
        sched = plan_approach(motion.problem, controls, max(0.0, end - t0), motion)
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
    """The approach's work budget or its time limit ran out inside the search."""


class StageTest:
    """The search's vectorised refutation of stages of one binary finger: a stage is refuted
    when it ends at an invalid state or one of its :data:`SEARCH_ORDER` states is (the
    verifier's rules, batch versions: planner.geometry). Exact; never a certificate."""

    def __init__(self, motion: Motion, f: Any, work: Work | None = None) -> None:
        self.motion, self.f = motion, f
        self.work = work if work is not None else Work(motion.problem.options.approach_budget)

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
        every state evaluated taken from the work budget first (:class:`Work`)."""
        UA, VA, UB, VB = np.broadcast_arrays(*(np.atleast_2d(np.asarray(t, dtype=float)) for t in (UA, VA, UB, VB)))
        out = np.zeros(UA.shape[0], dtype=bool)
        for start in range(0, out.size, BATCH):
            c = slice(start, start + BATCH)
            ua, va, ub, vb = UA[c], VA[c], UB[c], VB[c]
            self.work.take(ua.shape[0])
            bad = self.invalid(ub, vb)
            r = np.flatnonzero(~bad)
            bad[r] = self.instants(ua[r], va[r], ub[r], vb[r])
            for group in (samples[:1], samples[1:4], samples[4:16], samples[16:]):  # 1, 3, 12, the rest
                r = np.flatnonzero(~bad)
                if r.size == 0 or group.size == 0:
                    continue
                self.work.take(r.size * group.size)
                g = group[None, :, None]
                us = (ua[r][:, None, :] + g * (ub[r] - ua[r])[:, None, :]).reshape(-1, ua.shape[1])
                vs = (va[r][:, None, :] + g * (vb[r] - va[r])[:, None, :]).reshape(-1, ua.shape[1])
                bad[r] = self.invalid(us, vs).reshape(r.size, group.size).any(axis=1)
            out[c] = bad
        return out

    def _check(self) -> None:
        self.work.take(0)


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
