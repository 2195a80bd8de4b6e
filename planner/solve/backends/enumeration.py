"""Exact, complete enumeration of grasps (docs/conventions.md, what a grasp is) by a pruned, vectorised search.

The configurations of each finger come from the breadth-first search of
:mod:`planner.solve.backends.finger_search` (its reductions are listed there); this module verifies
them (one finger) or combines them (several fingers; on a section other than a disc the master's
MILP, :mod:`planner.solve.backends.shape_master`). Its reductions, each exact for the verifier's
definition of a grasp (planner.check.verify; the arguments with their tolerance bands are
docs/proofs.md sections 3 and 5):

* **Several fingers.** Every finger's candidate configurations (valid alone, ending with a
  contact phalanx: any other configuration is dominated by dropping its trailing segments) are
  enumerated, grouped by contact-normal signature, reduced to the cone their normals span, and
  (for fingers with no coplanar partner) dominated cones are removed. Combinations are searched
  depth-first over fingers with a half-plane relaxation (forces; for a cylinder also the moment
  conditions ``sum (z_f - lambda) N_f = 0`` at every height split ``lambda``), and the joint
  equilibrium LP (contact.wrench_matrix) decides at the leaves. Coplanar fingers are checked
  not to cross (the rule of collision.fingers_cross).

Friction and loads (docs/conventions.md, friction). The equilibrium relaxations become
:class:`EquilibriumTest`: normals widened by the cone's half angle ``atan(mu)`` (so a gap may
shrink by ``2 atan(mu)``), the load's in-plane direction added as one more point, and the
residual slack of a load derived from a lower bound of the total force it requires; it only
cuts what no descendant can balance. The reductions that rely on frictionless normals (a
group balanced alone dominating every combination that contains it, cone dominance between
groups, the cylinder's height splits and its leaf LP) are not used then: the exact conic
problem (forces.solve_forces) decides at the leaves, and a rejection that
forces.forces_excluded cannot prove withdraws the proof of infeasibility.

Objectives ``max_margin`` and ``max_quality`` (the ``epsilon_l1`` of planner.check.quality) rank by a
score of the contact set that only grows with it: one finger, every candidate is scored (once
per normal signature) and verified best first, so the best verified one is optimal once the
search is complete; several fingers, the combination search bounds a branch by the score of
its chosen normals plus every normal the remaining fingers can produce. On a cylinder with
friction ``epsilon_l1`` is that of the 8-edge inscribed cone, a lower bound of the true one,
and it is that bound which is maximised.

Every returned candidate has its forces from forces.solve_forces on the verifier's contact
set (contact.contact_candidates) and has passed planner.check.verify.verify.

Distinct solutions (``max_solutions``) are distinct *canonical, non-dominated* patterns: the
symmetric variants that the reductions above remove are not listed separately.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...check.contact import (
    ContactCandidate,
    contact_candidates,
    contact_from_angle,
    grasp_margin,
    normal_wrench,
    wrench_key,
)
from ...check.forces import settle
from ...check.quality import epsilon_l1
from ...check.result import Candidate, candidate_with_forces
from ...geometry import (
    GAP_EPS,
    TWO_PI,
    EquilibriumTest,
    balanced,
    crossing_matrix,
    gap_eps,
    normal_signature,
    normal_spread,
    proof_limit,
    residual_limit,
    sector_of,
    signature_order,
    verifier_noise,
    widening,
)
from ...model.deadline import DeadlineReached
from ...model.methods import Objective, method_info
from ...model.schema import Finger, Problem
from ...model.status import Status, status_of
from .base import BackendOutcome, SolveOptions, at_ceiling
from .finger_search import DEFAULT_CHUNK, FingerModel, _Frontier, _Records, finger_configurations

DEFAULT_NODE_LIMIT = 200_000_000
#: verifier violations about forces only: a configuration rejected for these alone may still be a
#: grasp with other forces, so its rejection proves nothing
FORCE_VIOLATIONS = frozenset({"alpha_range", "friction_cone", "force_balance", "moment_balance", "trivial",
                              "line_ends", "tangential_force"})
#: objectives that rank grasps by a score of their contact set, which only grows with it
SCORED = (Objective.MAX_MARGIN, Objective.MAX_QUALITY)


def score(problem: Problem, objective: str, contacts: list[ContactCandidate]) -> float:
    """The score of a contact set for a scored objective: the margin or ``epsilon_l1``."""
    if objective == Objective.MAX_QUALITY:
        return epsilon_l1(problem, contacts)
    return grasp_margin(problem, contacts)




# ----------------------------------------------------------------------------------------------
# one finger
# ----------------------------------------------------------------------------------------------
# the backend


@dataclass
class _Found:
    """A verified grasp and its ranking key."""

    candidate: Candidate
    nphal: int
    margin: float
    order: int


@dataclass
class _Ctx:
    problem: Problem
    options: SolveOptions
    objective: str
    nsol: int
    node_limit: int
    chunk: int
    stats: dict[str, Any] = field(default_factory=dict)
    found: list[_Found] = field(default_factory=list)
    seen: set = field(default_factory=set)
    order: int = 0
    margin_cache: dict = field(default_factory=dict)
    pending: list = field(default_factory=list)
    layer: tuple | None = None  # min_phalanges: the candidates of the unfinished layer
    verifier: Any = None  # the request's memoising verifier (planner.check.verify.Verifier)
    member_contacts: dict = field(default_factory=dict)  # (finger index, config index) -> contacts

    def check(self) -> None:
        """The request's deadline (planner.model.deadline), and the node budget as a second limit."""
        if self.options.expired():
            self.stats["stopped_by"] = "time"
            raise DeadlineReached
        if self.stats.get("nodes", 0) > self.node_limit:
            self.stats["stopped_by"] = "nodes"
            raise DeadlineReached


def _null(f: Finger) -> tuple[tuple[int, ...], tuple[int, ...]]:
    return (0,) * f.phalanges, (0,) * f.phalanges


class EnumerationBackend:
    """Exhaustive pruned enumeration: exact, complete, proves infeasibility.

    Parameters
    ----------
    node_limit:
        maximum number of generated search nodes (child patterns) before stopping.
    chunk:
        nodes of a layer expanded per numpy batch.
    """

    name = "enumeration"
    proves_infeasibility = method_info("enumeration").proves_infeasibility
    exact = method_info("enumeration").exact

    def __init__(self, node_limit: int = DEFAULT_NODE_LIMIT, chunk: int = DEFAULT_CHUNK) -> None:
        self.node_limit = node_limit
        self.chunk = chunk
        self._gap_eps = GAP_EPS
        self._tol = 1e-6
        self._residual_limit = self._proof_limit = self._radius = 0.0  # set per problem by solve()
        self._plain = True
        self._eq = EquilibriumTest(GAP_EPS, None, True, 2)

    def available(self) -> tuple[bool, str]:
        return True, ""

    # -- public entry -----------------------------------------------------------------------

    def solve(self, problem: Problem, options: SolveOptions) -> BackendOutcome:
        t0 = time.monotonic()
        self._gap_eps = gap_eps(problem.tol)
        self._tol = problem.tol
        self._residual_limit = residual_limit(problem)
        self._proof_limit = proof_limit(problem)
        self._radius = problem.object.size
        self._plain = problem.frictionless and problem.object.round
        self._eq = EquilibriumTest.of(problem)
        objective = options.objective
        ctx = _Ctx(problem, options, objective, max(1, int(options.max_solutions)), self.node_limit, self.chunk)
        ctx.verifier = options.verifier_for(problem)
        st = ctx.stats
        for key in ("nodes", "dead_penetration", "dead_self_intersection", "dominated", "pruned_equilibrium",
                    "pruned_bound", "evaluated", "candidates", "lp_calls", "verified", "rejected"):
            st[key] = 0
        inter = [f for f in problem.hand.fingers if problem.interacting(f)]
        st["interacting_fingers"] = len(inter)
        st["patterns_total"] = int(sum(4 ** f.phalanges for f in inter)) if inter else 0
        complete = False
        try:
            if len(inter) == 1:
                complete = self._single(ctx, inter[0])
            elif len(inter) >= 2:
                complete = self._multi(ctx, inter)
            else:
                complete = True
        except DeadlineReached:
            complete = False
        if ctx.pending:
            self._flush_pending(ctx)
        if ctx.layer is not None and not complete:
            fm_open, recs_open = ctx.layer  # stopped inside a layer: its grasps are still grasps
            for recs in recs_open:
                if self._take(ctx, fm_open, recs, limit=ctx.nsol):
                    break
        found = self._ranked(ctx)
        st["patterns_visited"] = st["nodes"]
        st["visited_fraction"] = (st["nodes"] / st["patterns_total"]) if st["patterns_total"] else 0.0
        st["wall_time"] = time.monotonic() - t0
        cands = [f.candidate for f in found]
        proven = complete and not st.get("unproven_rejections")
        status = status_of(bool(found), proven, objective)
        if complete and not proven:
            msg = (f"search finished, but {st['unproven_rejections']} candidate(s) were rejected without a proof "
                   "(alphas at the edge of the tolerance): no proof claimed")
        elif status == Status.INFEASIBLE:
            msg = "exhaustive enumeration: no grasp exists"
        elif status == Status.TIMEOUT:
            msg = f"stopped by the {st.get('stopped_by', 'time')} limit before a grasp was found or excluded"
        elif status == Status.FEASIBLE:
            msg = f"stopped by the {st.get('stopped_by', 'time')} limit before optimality was proven"
        else:
            msg = f"{len(cands)} grasp(s)"
        return BackendOutcome(status=status, candidates=cands, solver="enumeration", message=msg, stats=st)

    # -- shared helpers ---------------------------------------------------------------------

    def _ranked(self, ctx: _Ctx) -> list[_Found]:
        if ctx.objective == Objective.MIN_PHALANGES:
            key = lambda f: (f.nphal, f.order)  # noqa: E731
        elif ctx.objective in SCORED:
            key = lambda f: (-f.margin, f.nphal, f.order)  # noqa: E731
        else:
            key = lambda f: f.order  # noqa: E731
        return sorted(ctx.found, key=key)[: ctx.nsol]

    def _accept(self, ctx: _Ctx, config: dict[str, tuple[tuple[int, ...], tuple[int, ...]]]) -> _Found | None:
        """LP alphas on the verifier's contact set, then the verifier itself."""
        problem = ctx.problem
        key = tuple(config[f.name] for f in problem.hand.fingers)
        if key in ctx.seen:
            return None
        ctx.seen.add(key)
        contacts = contact_candidates(problem, config)
        ctx.stats["lp_calls"] += 1
        forces, proven = settle(problem, contacts, check=ctx.check)
        if forces is None:
            ctx.stats["rejected"] += 1
            if not proven:
                ctx.stats["unproven_rejections"] = ctx.stats.get("unproven_rejections", 0) + 1
            return None
        cand = candidate_with_forces(problem, config, contacts, forces)
        report = ctx.verifier(cand)
        if not report.valid:
            ctx.stats["rejected"] += 1
            if report.kinds() <= FORCE_VIOLATIONS:  # the geometry holds, the forces found did not: no proof
                ctx.stats["unproven_rejections"] = ctx.stats.get("unproven_rejections", 0) + 1
            return None
        ctx.stats["verified"] += 1
        margin = 0.0
        if ctx.objective == Objective.MAX_MARGIN:
            margin = ctx.verifier.margin(cand)  # from the report's contacts, memoised for the facade
        elif ctx.objective == Objective.MAX_QUALITY:
            margin = ctx.verifier.quality(cand)["epsilon_l1"]
        found = _Found(cand, cand.extended(), margin, ctx.order)
        ctx.order += 1
        ctx.found.append(found)
        return found

    def _full_config(self, ctx: _Ctx, part: dict[str, tuple[tuple[int, ...], tuple[int, ...]]]):
        return {f.name: part.get(f.name, _null(f)) for f in ctx.problem.hand.fingers}

    # -- one interacting finger ---------------------------------------------------------------

    def _single(self, ctx: _Ctx, finger: Finger) -> bool:
        """BFS by extended phalanges with equilibrium pruning. Returns True when complete."""
        fm = FingerModel(finger, ctx.problem)
        st = ctx.stats
        frontier = fm.root()
        objective, nsol = ctx.objective, ctx.nsol
        layers = 0
        for depth in range(fm.k):
            if not len(frontier):
                break
            layers += 1
            parts: list[_Frontier] = []
            layer_recs: list[_Records] = []
            ctx.layer = (fm, layer_recs)
            max_depth = fm.k
            if objective == Objective.MIN_PHALANGES and len(ctx.found) >= nsol:
                break
            for lo in range(0, len(frontier), ctx.chunk):
                ctx.check()
                hi = min(lo + ctx.chunk, len(frontier))
                child, recs = fm.expand(frontier, lo, hi, True, max_depth, st)
                parts.append(child)
                if objective == Objective.FEASIBLE:
                    if self._take(ctx, fm, recs, limit=nsol):
                        st["layers"] = layers
                        return True
                elif objective == Objective.MIN_PHALANGES:
                    layer_recs.append(recs)
                else:
                    self._pend(ctx, fm, recs)
            if objective == Objective.MIN_PHALANGES:
                ctx.layer = None
                for recs in layer_recs:
                    if self._take(ctx, fm, recs, limit=nsol):
                        break
                if len(ctx.found) >= nsol:
                    st["pruned_bound"] += int(sum(len(p) for p in parts))
                    st["layers"] = layers
                    return True
            frontier = _Frontier.concat(parts, depth + 1)
            del parts
        st["layers"] = layers
        return True

    def _pend(self, ctx: _Ctx, fm: FingerModel, recs: _Records) -> None:
        """max_margin / max_quality: score every candidate pattern (once per wrench key)."""
        problem = ctx.problem
        name = fm.finger.name
        for i in range(recs.idx.shape[0]):
            if i % 32 == 0:
                ctx.check()
            u, v = fm.controls(recs.idx[i], recs.ms[i])
            config = self._full_config(ctx, {name: (u, v)})
            contacts = None
            if problem.has_friction or not problem.object.round:  # the points count: the contacts' key
                contacts = contact_candidates(problem, config)
                sig = wrench_key(problem, contacts)
            else:  # one finger, one plane: its normals decide the wrenches (no contact search on a hit)
                ang = recs.ang[i]
                sig = normal_signature(ang[~np.isnan(ang)])
            margin = ctx.margin_cache.get(sig)
            if margin is None:
                ctx.stats["lp_calls"] += 1
                margin = score(problem, ctx.objective, contacts or contact_candidates(problem, config))
                ctx.margin_cache[sig] = margin
            ctx.pending.append((-margin, int(recs.idx.shape[1]), len(ctx.pending), config))

    def _flush_pending(self, ctx: _Ctx) -> None:
        """Verify the scored patterns best first until max_solutions grasps are held."""
        ctx.pending.sort(key=lambda p: p[:3])
        for neg_margin, _nph, _order, config in ctx.pending:
            if len(ctx.found) >= ctx.nsol:
                break
            found = self._accept(ctx, config)
            if found is not None:
                found.margin = -neg_margin
        ctx.pending.clear()

    def _take(self, ctx: _Ctx, fm: FingerModel, recs: _Records, limit: int | None) -> bool:
        """Verify the candidate rows in order; True when ``limit`` grasps are held."""
        name = fm.finger.name
        for i in range(recs.idx.shape[0]):
            if limit is not None and len(ctx.found) >= limit:
                return True
            if ctx.objective in SCORED:
                ctx.check()
            u, v = fm.controls(recs.idx[i], recs.ms[i])
            self._accept(ctx, self._full_config(ctx, {name: (u, v)}))
        return limit is not None and len(ctx.found) >= limit

    # -- several interacting fingers ------------------------------------------------------------

    def _collect(self, ctx: _Ctx, fm: FingerModel) -> list[dict[str, Any]]:
        """Every valid configuration of one finger that ends with a contact phalanx."""
        return finger_configurations(fm, ctx.check, ctx.stats, ctx.chunk)

    def _multi(self, ctx: _Ctx, fingers: list[Finger]) -> bool:
        problem = ctx.problem
        st = ctx.stats
        objective, nsol = ctx.objective, ctx.nsol
        tol = problem.tol
        cyl = problem.object.extruded
        zc = problem.object.center_3d[2]
        models = [FingerModel(f, problem) for f in fingers]
        coplanar = [[i2 for i2, g in enumerate(fingers) if i2 != i and abs(g.plane_z - f.plane_z) <= tol]
                    for i, f in enumerate(fingers)]
        # the papers' model: the cone-dominance and self-balance reductions (frictionless normals
        # through the centre: a disc)
        plain = problem.frictionless and problem.object.round
        eq = EquilibriumTest.of(problem)
        self._eq = eq
        dominate = nsol == 1 and objective in (Objective.FEASIBLE, Objective.MIN_PHALANGES) and plain

        # per-finger configurations, grouped by contact signature
        opts: list[list[dict[str, Any]]] = []
        configs: list[list[dict[str, Any]]] = []
        per_finger_counts = []
        for i, fm in enumerate(models):
            cfgs = self._collect(ctx, fm)
            configs.append(cfgs)
            groups: dict[Any, dict[str, Any]] = {}
            for ci, c in enumerate(cfgs):
                sig = c["sig"]  # the candidate's normal signature (finger_configurations)
                key = (sig, c["nphal"]) if objective == Objective.MIN_PHALANGES else sig
                g = groups.get(key)
                if g is None:
                    lo, width, bal = sector_of(c["ang"])
                    # "self": its normals span no open half plane (then its cone is the plane);
                    # "alone": it may be a grasp by itself, by the half-plane test with the slack
                    # for the verifier's tolerance (EquilibriumTest; with friction and loads its
                    # relaxation), so that a finger balanced within 10 tol is tried alone
                    alone = bool(eq.holds(np.asarray(c["ang"]))[0]) and len(c["ang"]) >= eq.min_contacts
                    g = {"finger": i, "members": [], "nphal": c["nphal"], "lo": lo, "width": width,
                         "self": bal, "alone": alone,
                         "ang": np.asarray(c["ang"], dtype=float)[signature_order(c["ang"])]}
                    groups[key] = g
                g["members"].append(ci)
                g["nphal"] = min(g["nphal"], c["nphal"])
            glist = sorted(groups.values(), key=lambda g: (g["nphal"], g["members"][0]))
            for g in glist:
                g["members"].sort(key=lambda ci: (cfgs[ci]["nphal"], ci))
                g["spread"] = normal_spread(g["ang"], [cfgs[ci]["ang"] for ci in g["members"]])
                g["gen"] = np.array(g["ang"] if (g["self"] or objective in SCORED)
                                    else [g["lo"], g["lo"] + g["width"]])
            per_finger_counts.append((len(cfgs), len(glist)))
            # a finger alone in equilibrium is a grasp with every other finger retracted
            for g in (g for g in glist if g["alone"] and objective not in SCORED):
                if objective == Objective.FEASIBLE and len(ctx.found) >= nsol:
                    break
                if g["nphal"] >= self._bound(ctx):
                    break  # sorted by phalanges
                accepted = 0
                for ci in g["members"]:
                    ctx.check()
                    u, v = fm.controls(cfgs[ci]["idx"], cfgs[ci]["ms"])
                    if self._accept(ctx, self._full_config(ctx, {fm.finger.name: (u, v)})) is not None:
                        accepted += 1
                        g["held_alone"] = True
                    if accepted >= nsol or (objective == Objective.FEASIBLE and len(ctx.found) >= nsol):
                        break
            if objective == Objective.FEASIBLE and len(ctx.found) >= nsol:
                st["configs_per_finger"] = per_finger_counts
                return True
            if objective in SCORED:
                # most normals first (strong incumbents early); a group whose normals are a
                # sub-multiset of another's (with no fewer phalanges) has no larger margin
                keep = sorted(glist, key=lambda g: (-len(g["ang"]), g["nphal"], g["members"][0]))
                if nsol == 1 and not coplanar[i] and not _points_matter(problem):  # normals decide the score
                    keep = self._undominated_sets(keep)
            else:
                # a combination containing a self-balanced group is dominated by that finger alone
                # once one of its members is a grasp alone (for min_phalanges a group's members
                # share their phalanx count). "self" is the half-plane test with its slack, not
                # the verifier: a group none of whose members holds alone (its normals miss
                # balancing by more than 10 tol) stays an option (friction, a load: always)
                keep = [g for g in glist if not g.get("held_alone")] if plain else list(glist)
                if dominate and not coplanar[i] and keep:
                    keep = self._undominated(keep, objective == Objective.MIN_PHALANGES, ctx.check)
            opts.append(keep)
        st["configs_per_finger"] = per_finger_counts
        st["options_per_finger"] = [len(o) for o in opts]

        heights = [f.plane_z - zc for f in fingers] if cyl else [0.0] * len(fingers)
        hs = sorted({round(h, 12) for h in heights})
        lambdas = [-math.inf] + [0.5 * (hs[i] + hs[i + 1]) for i in range(len(hs) - 1)]
        # relaxation of each finger: the cone of every normal it can produce
        relax = []
        for o in opts:
            if not o:
                relax.append(None)
                continue
            allang = np.concatenate([g["gen"] for g in o])
            lo, width, bal = sector_of(allang)
            relax.append({"bal": bal, "gen": np.array([lo, lo + width])})

        nf = len(fingers)
        self._combo_dfs(ctx, models, configs, opts, relax, heights, lambdas, coplanar, cyl, nf)
        return True

    @staticmethod
    def _undominated(groups: list[dict[str, Any]], use_nphal: bool, check=None) -> list[dict[str, Any]]:
        """Drop groups whose cone lies in another's (with no more phalanges for min_phalanges)."""
        lo = np.array([g["lo"] for g in groups])
        w = np.array([g["width"] for g in groups])
        nph = np.array([g["nphal"] for g in groups])
        n = len(groups)
        keep = np.ones(n, dtype=bool)
        etol = 1e-12
        for s in range(0, n, 512):
            if check is not None:
                check()
            e = min(n, s + 512)
            # h (columns) contains g (rows)?
            off = np.mod(lo[s:e, None] - lo[None, :] + etol, TWO_PI) - etol
            contains = (off >= -etol) & (off + w[s:e, None] <= w[None, :] + etol)
            if use_nphal:
                contains &= nph[None, :] <= nph[s:e, None]
            same = (np.abs(off) <= etol) & (np.abs(w[s:e, None] - w[None, :]) <= etol)
            if use_nphal:
                same &= nph[None, :] == nph[s:e, None]
            idx = np.arange(n)[None, :]
            rowi = np.arange(s, e)[:, None]
            strict = contains & ~same
            earlier_same = same & (idx < rowi)
            keep[s:e] = ~np.any((strict | earlier_same) & (idx != rowi), axis=1)
        return [g for g, k in zip(groups, keep, strict=True) if k]

    @staticmethod
    def _undominated_sets(groups: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """Drop groups whose rounded normal multiset is contained in an earlier-kept group's
        (with no more phalanges): any completion's margin can only grow with the contacts."""
        from collections import Counter

        kept: list[tuple[Counter, int, dict[str, Any]]] = []
        for g in groups:  # sorted by decreasing size: a superset comes first
            cnt = Counter(normal_signature(g["ang"]))
            if any(g["nphal"] >= nph and not (cnt - big) for big, nph, _g in kept):
                continue
            kept.append((cnt, g["nphal"], g))
        return [g for _c, _n, g in kept]

    def _relax_ok(self, chosen: list[tuple[int, np.ndarray]], rest: list[int], relax, heights, lambdas) -> bool:
        """Necessary condition for a balanced completion (half-plane tests at every height split).

        At a split ``lambda`` the forces weighted by ``h_f - lambda`` sum to ``M' - lambda F`` (M'
        the moment turned by -90 degrees), whose norm the verifier lets reach ``10 tol (1 +
        |lambda|)``; weighted directions inside an arc narrower than ``pi - delta`` sum to at
        least ``g sin(delta / 2)`` (``g`` the smallest ``|h_f - lambda|``, one alpha at 1). So the
        split may cut only with the angular slack ``2 asin(10 tol (1 + |lambda|) / g)``, and not at
        all when that ratio reaches 1 (soft contacts on close planes).
        """
        if not self._plain:
            # friction / load: the in-plane force condition only (EquilibriumTest)
            parts = [gen for _i, gen in chosen]
            for i in rest:
                rx = relax[i]
                if rx is None:
                    continue
                if rx["bal"]:
                    return True
                parts.append(rx["gen"])
            if not parts:
                return False
            return bool(self._eq.holds(np.concatenate(parts))[0])
        for lam in lambdas:
            eps = self._gap_eps
            if math.isfinite(lam):
                g = min(abs(h - lam) for h in heights)
                ratio = self._residual_limit * (1.0 + abs(lam)) / max(g, 1e-300)
                if ratio >= 1.0:
                    continue
                eps = max(eps, 2.0 * math.asin(ratio) + GAP_EPS)
            parts = []
            free = False
            for i, gen in chosen:
                parts.append(gen if heights[i] > lam else gen + math.pi)
            for i in rest:
                rx = relax[i]
                if rx is None:
                    continue
                if rx["bal"]:
                    free = True
                    break
                parts.append(rx["gen"] if heights[i] > lam else rx["gen"] + math.pi)
            if free:
                continue
            if not parts:
                return False
            if not balanced(np.concatenate(parts)[None, :], eps=eps)[0]:
                return False
        return True

    def _exact_ok(self, gens: list[tuple[int, np.ndarray]], groups: list[tuple[int, dict[str, Any]]], heights,
                  cyl: bool) -> bool:
        """Necessary condition for the joint equilibrium of the chosen groups: the half-plane test
        on their cones (circle), or (cylinder) an LP over every normal of the chosen groups:
        ``alpha in [0, 1]``, ``sum alpha >= 1``, each force and moment component within the
        verifier's bound (geometry.proof_limit; a box around its 2-norm ball), widened by the
        groups' normal spread (geometry.widening) so that it holds for every member."""
        ang = np.concatenate([g for _i, g in gens])
        if not self._plain:
            return bool(self._eq.holds(ang)[0])  # friction / load: the exact problem decides at the leaf
        if not balanced(ang[None, :], eps=self._gap_eps)[0]:
            return False
        if not cyl:
            return True
        w = np.array([normal_wrench(a, heights[i], True) for i, g in groups for a in g["ang"].tolist()]).T
        spread = np.concatenate([g["spread"] for _i, g in groups])
        height = np.concatenate([np.full(len(g["ang"]), heights[i]) for i, g in groups])
        e = widening(0.0, height, 0.0, spread, 0.0, True)  # frictionless: (e_F, e_M) per contact
        e_rows = np.vstack([np.tile(e[:, 0], (2, 1)), np.tile(e[:, 1], (2, 1))])
        arm = self._radius + self._tol + max(abs(h) for h in height)
        lim = self._proof_limit + verifier_noise(w.shape[1], 0.0, arm)  # and the verifier's alpha slack
        a_ub = np.vstack([w - e_rows, -w - e_rows, -np.ones((1, w.shape[1]))])
        b_ub = np.concatenate([np.full(2 * w.shape[0], lim), [-1.0]])
        from scipy.optimize import linprog  # the multi-finger leaf LP only: not at import (start-up)

        res = linprog(c=np.zeros(w.shape[1]), A_ub=a_ub, b_ub=b_ub, bounds=[(0.0, 1.0)] * w.shape[1],
                      method="highs")
        return res.status == 0

    def _combo_dfs(self, ctx: _Ctx, models, configs, opts, relax, heights, lambdas, coplanar, cyl, nf) -> None:
        """Depth-first search over fingers: one group (or nothing) per finger.

        feasible / min_phalanges: combinations of >= 2 fingers (a finger balanced alone was
        handled before), pruned by the phalanx bound and the half-plane relaxation.
        max_margin: any non-empty combination, pruned by the margin of the relaxation (the chosen
        normals plus every normal the remaining fingers can produce: margins only grow with the
        contact set).
        """
        st = ctx.stats
        objective, nsol = ctx.objective, ctx.nsol
        margin_mode = objective in SCORED
        min_nonnull = 1 if margin_mode else 2
        chosen: list[tuple[int, dict[str, Any]]] = []
        counter = [0]
        for key in ("combo_leaves", "combo_balanced", "pruned_relaxation", "pruned_margin"):
            st.setdefault(key, 0)
        fingers = [m.finger for m in models]
        if margin_mode:
            rest_normals = []
            for o in opts:
                rest_normals.append(np.concatenate([g["ang"] for g in o]) if o else np.zeros(0))

        def done() -> bool:
            return objective == Objective.FEASIBLE and len(ctx.found) >= nsol

        def margin_threshold() -> float:
            if len(ctx.found) < nsol:
                return -math.inf
            return sorted((f.margin for f in ctx.found), reverse=True)[nsol - 1]

        # with friction a contact's quality depends on its arm, which its normal does not fix:
        # the bound by normals is no bound, and every combination is scored (docs/proofs.md)
        bounded = margin_mode and not _points_matter(ctx.problem)
        global_ub = math.inf
        if bounded:
            global_ub = self._margin_of(ctx, fingers, [(k, rest_normals[k]) for k in range(nf)])

        def margin_ok(i_next: int) -> bool:
            """Upper bound of the margin of any completion beats the incumbent?"""
            if not bounded:
                return True
            items = [(k, g["ang"]) for k, g in chosen] + [(k, rest_normals[k]) for k in range(i_next, nf)]
            ub = self._margin_of(ctx, fingers, items)
            if ub <= margin_threshold() + 1e-12:
                st["pruned_margin"] += 1
                return False
            return True

        def leaf() -> None:
            gens = [(i, g["gen"]) for i, g in chosen]
            st["combo_leaves"] += 1
            if not self._exact_ok(gens, chosen, heights, cyl):
                return
            st["combo_balanced"] += 1
            self._assign_members(ctx, models, configs, chosen, coplanar)

        def rec(i: int, nph: int, nonnull: int) -> None:
            if done() or self._at_ceiling(ctx):
                return
            if margin_mode and margin_threshold() >= global_ub - 1e-12:
                return  # the incumbent attains the margin of every normal at once: optimal
            counter[0] += 1
            ctx.check()
            if margin_mode and chosen and not margin_ok(i):
                return
            if i == nf:
                if nonnull >= min_nonnull:
                    leaf()
                return
            rest = list(range(i + 1, nf))
            for g in opts[i]:
                if done():
                    return
                need = max(0, min_nonnull - (nonnull + 1))  # at least this many more phalanges
                if nph + g["nphal"] + need >= self._bound(ctx):
                    st["pruned_bound"] += 1
                    break  # options are sorted by phalanges
                chosen.append((i, g))
                if self._relax_ok([(k, gg["gen"]) for k, gg in chosen], rest, relax, heights, lambdas):
                    rec(i + 1, nph + g["nphal"], nonnull + 1)
                else:
                    st["pruned_relaxation"] += 1
                chosen.pop()
            # finger i retracted
            if nonnull + len(rest) >= min_nonnull:
                if not chosen or self._relax_ok([(k, gg["gen"]) for k, gg in chosen], rest, relax, heights,
                                                lambdas):
                    rec(i + 1, nph, nonnull)
                else:
                    st["pruned_relaxation"] += 1

        rec(0, 0, 0)
        st["combo_nodes"] = counter[0]

    def _margin_of(self, ctx: _Ctx, fingers: list[Finger], items: list[tuple[int, np.ndarray]]) -> float:
        """grasp_margin of contacts with the given normal angles (points on the circle)."""
        key = tuple((i, normal_signature(a)) for i, a in items if len(a))
        hit = ctx.margin_cache.get(key)
        if hit is not None:
            return hit
        contacts = [contact_from_angle(ctx.problem, fingers[i], a) for i, angs in items
                    for a in np.asarray(angs).tolist()]
        ctx.stats["lp_calls"] += 1
        m = score(ctx.problem, ctx.objective, contacts)
        ctx.margin_cache[key] = m
        return m

    @staticmethod
    def _at_ceiling(ctx: _Ctx) -> bool:
        """A scored objective holding ``max_solutions`` grasps at the caller's known bound of
        every grasp's score (``SolveOptions.score_ceiling``): nothing better remains."""
        return ctx.objective in SCORED and at_ceiling(ctx.options, [f.margin for f in ctx.found])

    @staticmethod
    def _bound(ctx: _Ctx) -> float:
        """Phalanges a new grasp must beat (min_phalanges with enough grasps held), else inf."""
        if ctx.objective != Objective.MIN_PHALANGES or len(ctx.found) < ctx.nsol:
            return math.inf
        return sorted(f.nphal for f in ctx.found)[ctx.nsol - 1]

    def _assign_members(self, ctx: _Ctx, models, configs, chosen, coplanar) -> None:
        """Pick one configuration per chosen group so that coplanar fingers do not cross.

        Members of a group have the same contact normals (and, for min_phalanges, the same
        number of phalanges), so without friction any non-crossing assignment is as good as
        another and up to ``max_solutions`` of them are accepted per group combination; with
        friction and a scored objective every member is scored (its arms change its moments).
        """
        nsol = ctx.nsol
        fingers_idx = [i for i, _g in chosen]
        groups = [g for _i, g in chosen]
        pick: list[int] = []
        accepted = [0]
        cache: dict[tuple[int, int, int, int], bool] = {}

        def crosses(ia: int, ca: int, ib: int, cb: int) -> bool:
            key = (ia, ca, ib, cb)
            hit = cache.get(key)
            if hit is None:
                hit = _configs_cross(models[ia], configs[ia][ca], models[ib], configs[ib][cb])
                cache[key] = hit
            return hit

        def enough() -> bool:
            if ctx.objective == Objective.FEASIBLE:
                return len(ctx.found) >= nsol
            if self._at_ceiling(ctx):
                return True
            if ctx.objective in SCORED and _points_matter(ctx.problem):
                return False  # members' arms change their scores: every member is scored
            return accepted[0] >= nsol

        def rec(k: int) -> bool:
            if k == len(groups):
                part = {}
                for i, ci in zip(fingers_idx, pick, strict=True):
                    fm = models[i]
                    part[fm.finger.name] = fm.controls(configs[i][ci]["idx"], configs[i][ci]["ms"])
                if self._accept(ctx, self._full_config(ctx, part)) is not None:
                    accepted[0] += 1
                return enough()
            i = fingers_idx[k]
            partners = [(kk, fingers_idx[kk]) for kk in range(k) if fingers_idx[kk] in coplanar[i]]
            for ci in groups[k]["members"]:
                ctx.check()  # every try: a crossing test or a leaf's LP and verification follows
                if any(crosses(i, ci, ib, pick[kk]) for kk, ib in partners):
                    continue
                pick.append(ci)
                stop = rec(k + 1)
                pick.pop()
                if stop:
                    return True
            return False

        rec(0)


def _points_matter(problem: Problem) -> bool:
    """Whether a contact's wrench depends on its point, not on its normal alone: with friction (a
    tangential force's arm) or on a section other than a disc (a normal force's arm)."""
    return problem.has_friction or not problem.object.round


def _configs_cross(fa: FingerModel, ca: dict[str, Any], fb: FingerModel, cb: dict[str, Any]) -> bool:
    """Whether two coplanar configurations meet (the rule of collision.fingers_cross)."""
    hit = crossing_matrix(ca["sa"][None, :], ca["sb"][None, :], cb["sa"][None, :], cb["sb"][None, :], fa.base,
                          fb.base, max(fa.eps, fb.eps))
    return bool(hit[0, 0])
