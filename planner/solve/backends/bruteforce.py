"""Brute force over all 4^K control patterns of one finger: the benchmark baseline.

Every pattern ``(u, v)`` is evaluated with numpy in chunks (seed 000 eq. 11, the same
operations as kinematics.junctions_batch): penetration of the object, contacts (the verifier's rule: distance
``r`` within ``tol``, foot of the perpendicular on the segment within ``tol``), the equilibrium
condition and self-intersection (collision.self_intersecting_batch, only for the patterns that
survived the cheaper tests). For a single finger the moment condition of a cylinder is the force
condition times the plane's height offset, so in every case a nonzero ``alpha >= 0`` with
``sum alpha n = 0`` exists iff the contact normals do not lie in an open half plane: the largest
angular gap between the sorted normal angles is ``<= pi`` (with a small angular slack; the LP
decides). Survivors get their alphas from contact.solve_alphas and are verified.

With friction or a load (docs/conventions.md, friction) it stays an independent oracle: no half-plane filter
at all, every pattern with enough contacts (2, or 1 with a load) goes to the exact conic
problem (forces.solve_forces), and a rejection that forces.forces_excluded cannot prove
withdraws the claim of infeasibility.

Only one finger may interact with the object, with K <= 14 (4^14 = 268 million patterns).
"""

from __future__ import annotations

import time

import numpy as np

from ...check.contact import contact_candidates, wrench_key
from ...check.forces import settle
from ...check.result import Candidate, candidate_with_forces
from ...geometry import (
    balanced,
    gap_eps,
    normal_angle,
    penetrates,
    point_segment_distance,
    self_intersecting_batch,
    touch,
)
from ...geometry.kinematics import direction_table, phalanx_lengths
from ...model.methods import Objective, method_info
from ...model.schema import BRUTEFORCE_MAX_K, Problem
from ...model.status import Status, status_of
from .base import BackendOutcome, BackendUnavailable, SolveOptions
from .enumeration import SCORED, score

MAX_K = BRUTEFORCE_MAX_K
DEFAULT_CHUNK = 1 << 15


class BruteForceBackend:
    """Exhaustive evaluation of every pattern of the one interacting finger (K <= 14)."""

    name = "bruteforce"
    proves_infeasibility = method_info("bruteforce").proves_infeasibility
    exact = method_info("bruteforce").exact

    def __init__(self, chunk: int = DEFAULT_CHUNK) -> None:
        self.chunk = chunk

    def available(self) -> tuple[bool, str]:
        return True, ""

    def solve(self, problem: Problem, options: SolveOptions) -> BackendOutcome:
        t0 = time.monotonic()
        objective = options.objective
        nsol = max(1, int(options.max_solutions))
        inter = [f for f in problem.hand.fingers if problem.interacting(f)]
        if len(inter) > 1:
            raise BackendUnavailable(
                f"bruteforce handles one interacting finger; {len(inter)} fingers "
                f"({', '.join(f.name for f in inter)}) meet the object"
            )
        stats: dict = {"patterns_total": 0, "patterns_checked": 0, "survivors": 0, "lp_calls": 0,
                       "verified": 0, "rejected": 0}
        if not inter:
            stats["wall_time"] = time.monotonic() - t0
            return BackendOutcome(Status.INFEASIBLE, [], "bruteforce", "no finger meets the object", stats)
        finger = inter[0]
        k = finger.phalanges
        if k > MAX_K:
            raise BackendUnavailable(f"bruteforce enumerates 4^K patterns: K = {k} > {MAX_K} is too large")
        total = 4**k
        stats["patterns_total"] = total
        obj = problem.object
        section = obj.section
        center, r, tol = obj.center_c, float(obj.size), problem.tol
        shifts = 2 * np.arange(k, dtype=np.int64)[::-1]
        lengths = phalanx_lengths(finger)
        dirs = direction_table(finger, k)
        survivors: list[tuple[int, int, int, np.ndarray]] = []  # (nphal, index, u, v) order
        found: list[tuple[tuple, Candidate]] = []
        seen_margin: dict[tuple, float] = {}
        complete = True
        stopped = ""
        plain = problem.frictionless
        min_contacts = 1 if problem.has_load else 2

        def accept(u: np.ndarray, v: np.ndarray) -> Candidate | None:
            cfg = {f.name: ((0,) * f.phalanges, (0,) * f.phalanges) for f in problem.hand.fingers}
            cfg[finger.name] = (tuple(int(b) for b in u), tuple(int(b) for b in v))
            contacts = contact_candidates(problem, cfg)
            stats["lp_calls"] += 1
            forces, proven = settle(problem, contacts)
            if forces is None:
                stats["rejected"] += 1
                if not (plain and obj.round) and not proven:
                    stats["unproven_rejections"] = stats.get("unproven_rejections", 0) + 1
                return None
            cand = candidate_with_forces(problem, cfg, contacts, forces)
            if not options.verifier_for(problem)(cand).valid:
                stats["rejected"] += 1
                return None
            stats["verified"] += 1
            return cand

        done = False
        for start in range(0, total, self.chunk):
            if options.expired():
                complete = False
                stopped = "time"
                break
            idx = np.arange(start, min(total, start + self.chunk), dtype=np.int64)
            digits = (idx[:, None] >> shifts) & 3
            uu = (digits >> 1).astype(np.int8)
            vv = (digits & 1).astype(np.int8)
            stats["patterns_checked"] += len(idx)
            # kinematics.junctions_batch with the direction table (the same float operations)
            steps = uu * lengths * dirs[np.cumsum(vv, axis=1, dtype=np.int64)]
            x = np.empty((len(idx), k + 1), dtype=complex)
            x[:, 0] = finger.base_c
            x[:, 1:] = finger.base_c + np.cumsum(steps, axis=1)
            a, b = x[:, :-1], x[:, 1:]
            ext = uu.astype(bool)
            if obj.round:
                dist = point_segment_distance(center, a, b)  # the verifier's distance, bit for bit
                pen = np.any(ext & penetrates(center, r, tol, dist=dist), axis=1)
                touching, foot, _d = touch(center, r, tol, a, b, dist)
            else:  # the section's rules (planner.geometry.shapes), on every segment
                pen = np.any(ext & section.penetrates(a, b, tol), axis=1)
                touching, normal, _p1, _p2, _line = section.arrays(a, b, tol)
            contact = ext & touching
            ok = ~pen & (contact.sum(axis=1) >= min_contacts)
            sel = np.nonzero(ok)[0]
            if sel.size and plain:
                if obj.round:
                    ang = np.where(contact[sel], normal_angle(center, foot[sel]), np.nan)
                else:  # the force condition alone (the moments are the LP's)
                    ang = np.where(contact[sel], np.angle(normal[sel]), np.nan)
                bal = balanced(ang, eps=gap_eps(tol))
                sel = sel[bal]
            if sel.size:
                si = self_intersecting_batch(finger, uu[sel], vv[sel])
                sel = sel[~si]
            stats["survivors"] += int(sel.size)
            for n_s, s in enumerate(sel.tolist()):
                if not plain and n_s % 16 == 15 and options.expired():  # a conic problem per survivor
                    complete, stopped, done = False, "time", True
                    break
                u, v = uu[s], vv[s]
                if objective == Objective.FEASIBLE:
                    cand = accept(u, v)
                    if cand is not None:
                        found.append(((len(found),), cand))
                        if len(found) >= nsol:
                            done = True
                            break
                else:
                    survivors.append((int(u.sum()), int(idx[s]), u.copy(), v.copy()))
            if done:
                break

        ordered: list[tuple[tuple, np.ndarray, np.ndarray]] = []  # verified in this order
        if objective == Objective.MIN_PHALANGES:
            ordered = [((nph, i), u, v) for nph, i, u, v in survivors]
        elif objective in SCORED:
            for nph, i, u, v in survivors:
                if options.expired():
                    complete, stopped = False, "time"
                    break
                cfg = {f.name: ((0,) * f.phalanges, (0,) * f.phalanges) for f in problem.hand.fingers}
                cfg[finger.name] = (tuple(int(q) for q in u), tuple(int(q) for q in v))
                contacts = contact_candidates(problem, cfg)
                sig = wrench_key(problem, contacts)
                m = seen_margin.get(sig)
                if m is None:
                    stats["lp_calls"] += 1
                    m = score(problem, objective, contacts)
                    seen_margin[sig] = m
                ordered.append(((-m, nph, i), u, v))
        ordered.sort(key=lambda s: s[0])
        for key, u, v in ordered:
            if len(found) >= nsol:
                break
            if options.expired():
                complete, stopped = False, "time"
                break
            cand = accept(u, v)
            if cand is not None:
                found.append((key, cand))
        cands = [c for _k, c in found]
        if stats.get("unproven_rejections"):
            complete = False
        status = status_of(bool(cands), complete, objective)
        stats["wall_time"] = time.monotonic() - t0
        stats["stopped_by"] = stopped or None
        msg = {Status.INFEASIBLE: f"no grasp among all {total} patterns",
               Status.TIMEOUT: "time limit reached before every pattern was checked",
               Status.FEASIBLE: "time limit reached: the best of the patterns checked so far"}.get(
            status, f"{len(cands)} grasp(s)")
        return BackendOutcome(status=status, candidates=cands, solver="bruteforce", message=msg, stats=stats)
