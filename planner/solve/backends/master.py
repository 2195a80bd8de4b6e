"""Many-finger master: candidate configurations by enumeration, one per finger chosen by a MILP.

Columns. For every interacting finger, the search of :func:`.finger_search.finger_configurations` lists its
*candidates*: every configuration that is valid alone (no penetration, no self-intersection)
and ends with a contact phalanx, with its contacts (normal angles; the points follow from the
normals and the plane). "This finger does not touch" is the implicit null choice. Candidates
are grouped by their *normal signature* (the multiset of contact normals, rounded to 1e-9): the
members of a group are interchangeable for equilibrium and differ only in their segments.

Master MILP (highspy directly, ``addCol`` / ``addRow`` between rounds; SCIP selectable):

* ``y_g in {0, 1}`` per group, ``sum_g y_g <= 1`` per finger;
* ``alpha_gc in [0, 1]``, ``alpha_gc <= y_g``, one per contact of the group;
* joint equilibrium within the verifier's tolerance: the force sum, and for a cylinder the
  (x, y) moment sum about the centre (a frictionless normal in the plane ``z = h`` through the
  axis has moment ``h (-n_y, n_x, 0)``), each lie in the regular octagon circumscribing the disc
  of radius ``10 tol`` (the verifier's 2-norm rule, docs/conventions.md, what a grasp is);
* non-triviality: some ``alpha = 1`` (a binary ``z`` per contact, ``alpha >= z``, ``sum z >= 1``):
  the verifier's "the largest alpha is 1", so near-balanced small forces are not mistaken for a
  grasp at soft tolerances;
* ``max_margin``: a margin ``eps`` and four more alpha blocks that balance the disturbances
  ``eps (+-1, +-1)`` exactly (planner.check.contact's L-inf margin, one LP corner per block);
* ``min_phalanges``: cost = the fewest extended phalanges among a group's members.

Friction and loads (docs/conventions.md, friction). Each contact column gets tangential columns ``beta`` (and
on a cylinder ``gamma``) in ``[-mu, mu]``; the planar wedge ``|beta| <= mu alpha`` is two exact
rows, the cylinder's cone ``|(beta, gamma)| <= mu alpha`` is relaxed to the circumscribed
octagon (8 rows), an outer pyramid, so the master stays a relaxation and ``infeasible`` a
proof; every proposal is then solved on the exact cone (forces.solve_forces, clarabel) and
verified. The balance rows are the object's wrench rows (a circle ``fx, fy, mz``; a cylinder
all six) plus the load, each within the verifier's bound (a box around its 2-norm balls); with
a load there is no full-modulus row. ``max_quality``: every group combination that has a
grasp is visited once without friction (its members share the wrenches, hence ``epsilon_l1``;
a group no-good follows each), every member with friction (its arms change its moments: a
member no-good), so when the master turns infeasible the best one seen is optimal; at the time
limit the best so far is ``feasible``. On a cylinder with friction it is the 8-edge lower
bound of ``epsilon_l1`` that is maximised.

Members. A group is *expanded* only where the master wants it: when the configurations it
would use cross a coplanar finger's (checked exactly on the incumbent), or to list distinct
solutions. Expanding adds ``x_c in {0, 1}`` per member with ``sum_c x_c = y_g`` (costs move to
the members) and, against every expanded group of every coplanar finger, the conflicts from
:func:`planner.geometry.crossing_matrix` (all member pairs at once, numpy) as the rows
``x_a + sum_{b crosses a} x_b <= 1``: since at most one member of the other group is chosen,
this row is exactly "a crosses none of the chosen", one row per member instead of one per pair
(written as ``x_a + y_h - sum_{b compatible} x_b <= 1`` when most pairs cross: fewer non-zeros).

Every proposal is checked in full: exact crossing of the chosen members, alphas from
:func:`planner.check.forces.solve_forces` on the verifier's contact set, then the verifier. A
proposal whose contacts do not balance is cut by a no-good on its groups only when that is
proven for every member at every arm (forces.forces_excluded on the groups' representatives,
widened), else by a no-good on its members; any other rejection by a no-good on its members.

Anytime (objective ``feasible``, one grasp asked for): the columns come a piece at a time
(:class:`.finger_search.CandidateStream`: per finger the search over phalanges ``1..J`` for growing
``J``, then the complete one, every finger by the same number of nodes per round, doubling);
after a round with a new normal signature a master on the columns so far is run, and a grasp it
proposes that the verifier accepts is the answer (10 fingers at K = 20-32 in about 0.2-0.7 s,
docs/benchmarks.md). Its infeasibility on part of the columns proves nothing: only the master on the
complete columns, built afresh, can say ``infeasible``.

Why ``infeasible`` is a proof (the full argument, with the tolerance bands, is docs/proofs.md
section 4): the columns are complete (dropping a grasp's segments after its last contact keeps
it valid); the master is a relaxation on them (contacts at the middle of the arm band,
balance rows widened over each group's normal spread and the band); cuts remove only what was
proven impossible (a group no-good only when forces are excluded for every member at every
arm, else a member no-good).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...check.contact import (
    contact_candidates,
    contact_from_angle,
    contact_widening,
    normal_wrench,
    representative_arm,
)
from ...check.forces import component_directions, forces_excluded, load_rows, solve_forces, wrench_of, wrench_rows
from ...check.result import Candidate, candidate_with_forces
from ...geometry import (
    crossing_matrix,
    normal_key_xy,
    normal_signature,
    normal_spread,
    pad_segments,
    proof_limit,
    segment_boxes,
    signature_order,
    verifier_noise,
)
from ...model.deadline import DeadlineReached
from ...model.methods import Objective, method_info
from ...model.schema import Finger, Problem
from ...model.status import Status, status_of
from .. import milp_model
from .base import BackendOutcome, BackendUnavailable, SolveOptions, at_ceiling
from .finger_search import CandidateStream, FingerModel

COUNTERS = ("master_solves", "expanded_groups", "expanded_members", "conflict_rows", "conflict_pairs",
            "conflict_pairs_checked", "no_good_cuts", "equilibrium_cuts", "unproven_cuts", "crossing_rounds",
            "proposals", "rejected")
#: verifier rejections that depend only on the configuration (not on the alphas): a member-level
#: no-good after one of these removes nothing that could be a grasp
GEOMETRIC = frozenset({"penetration", "self_intersection", "finger_crossing", "not_tangent", "foot_outside",
                       "retracted_force", "off_plane_force"})
_S = 1.0 / math.sqrt(2.0)
#: the octagon's directions (each row is two-sided); its inradius is the disc's radius
OCTAGON = ((1.0, 0.0), (0.0, 1.0), (_S, _S), (_S, -_S))
#: the master's relative MIP gap for max_margin: its optimum is proven within it
MARGIN_GAP = 1e-7
#: nodes per finger of the first round of the anytime search (``feasible``), doubled each round
ANYTIME_NODES = 20_000
#: the anytime search's phalanx levels (finger_search.CandidateStream): phalanges 1..J first
ANYTIME_LEVELS = (8, 12, 16, 20, 24, 28)
#: the four disturbance corners of the L-inf margin (planner.check.contact.grasp_margin)
CORNERS = ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0))


@dataclass
class _Group:
    finger: int  # index among the interacting fingers
    ang: np.ndarray  # contact normal angles
    members: list[int]  # indices into the finger's candidates, cheapest first
    nphal: int  # fewest extended phalanges among the members
    spread: np.ndarray | None = None  # per contact, max |n_member - n_rep| (geometry.normal_spread)
    y: int = -1
    x: list[int] | None = None  # member columns once expanded
    box: np.ndarray | None = None

    @property
    def expanded(self) -> bool:
        return self.x is not None


class _Master:
    """The MILP of one request and its rounds (see the module docstring)."""

    def __init__(self, problem: Problem, fingers: list[Finger], models: list[FingerModel],
                 configs: list[list[dict[str, Any]]], objective: str, solver: str, check, stats: dict) -> None:
        self.problem = problem
        self.fingers = fingers
        self.models = models
        self.configs = configs
        self.objective = objective
        self.check = check
        self.st = stats
        tol = problem.tol
        self.cyl = problem.object.extruded
        zc = problem.object.center_3d[2]
        self.heights = [f.plane_z - zc for f in fingers]
        self.coplanar = [[j for j, g in enumerate(fingers) if j != i and abs(g.plane_z - f.plane_z) <= tol]
                         for i, f in enumerate(fingers)]
        self.m = milp_model.make_model(solver, gap=MARGIN_GAP if objective == Objective.MAX_MARGIN else 0.0)
        self._segments: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.groups: list[list[_Group]] = [self._group(i) for i in range(len(fingers))]
        self._build()

    # -- columns ----------------------------------------------------------------------------

    def _group(self, i: int) -> list[_Group]:
        by_sig: dict[tuple, _Group] = {}
        for ci, c in enumerate(self.configs[i]):
            if ci % 2048 == 2047:
                self.check()
            sig = c["sig"]  # the candidate's normal signature (finger_search.finger_configurations)
            g = by_sig.get(sig)
            if g is None:
                ang = np.asarray(c["ang"], dtype=float)
                by_sig[sig] = g = _Group(i, ang[signature_order(ang)], [], c["nphal"])
            g.members.append(ci)
            g.nphal = min(g.nphal, c["nphal"])
        cfg = self.configs[i]
        out = sorted(by_sig.values(), key=lambda g: (g.nphal, min(g.members)))
        for n_group, g in enumerate(out):
            if n_group % 64 == 0:
                self.check()
            g.members.sort(key=lambda ci: (cfg[ci]["nphal"], ci))
            g.spread = normal_spread(g.ang, [cfg[ci]["ang"] for ci in g.members])
            sa, sb = self.padded(g)
            bx = segment_boxes(sa, sb)
            g.box = np.array([bx[:, 0].min(), bx[:, 1].max(), bx[:, 2].min(), bx[:, 3].max()])
        return out

    def representatives(self, groups: list[_Group]) -> tuple[list[Any], np.ndarray]:
        """The contacts of some groups as a relaxation knows them (each normal at the middle of the
        arm band) and their widening (contact.widening): a proof on these holds for every member
        of the groups and every arm the contact rule allows."""
        d, w = representative_arm(self.problem)
        reps = [contact_from_angle(self.problem, self.fingers[g.finger], float(a), arm=d)
                for g in groups for a in g.ang]
        spread = np.concatenate([g.spread for g in groups]) if groups else np.zeros(0)
        return reps, contact_widening(self.problem, reps, spread, w)

    def _wrench(self, i: int, a: float) -> list[float]:
        return normal_wrench(a, self.heights[i], self.cyl)

    def _build(self) -> None:
        m = self.m
        margin = self.objective == Objective.MAX_MARGIN
        plain = self.problem.frictionless
        dims = 4 if self.cyl else 2  # frictionless normal wrenches (normal_wrench), the margin's too
        bal_rows = dims if plain else len(wrench_rows(self.problem))
        rows: list[tuple[list[int], list[float]]] = [([], []) for _ in range(bal_rows)]
        # per balance block (forces, moments): the alpha columns and their widening per unit alpha
        wide: list[tuple[list[int], list[float]]] = [([], []), ([], [])]
        corner_rows = [[([], []) for _ in range(dims)] for _ in CORNERS]
        all_alpha: list[int] = []
        for glist in self.groups:
            ys = []
            for n_group, g in enumerate(glist):
                if n_group % 256 == 0:
                    self.check()
                cost = g.nphal if self.objective == Objective.MIN_PHALANGES else 0.0
                g.y = m.add_col(cost, 0.0, 1.0, integer=True)
                ys.append(g.y)
                reps, widen = self.representatives([g])
                for a, rep, (e_f, e_m) in zip(g.ang, reps, widen, strict=True):
                    w = self._wrench(g.finger, float(a))
                    col = m.add_col(0.0, 0.0, 1.0)
                    all_alpha.append(col)
                    m.add_row(-math.inf, 0.0, [col, g.y], [1.0, -1.0])
                    for k, e in enumerate((e_f, e_m)):
                        if e > 0.0:
                            wide[k][0].append(col)
                            wide[k][1].append(float(e))
                    if plain:
                        for r in range(dims):
                            rows[r][0].append(col)
                            rows[r][1].append(w[r])
                    else:
                        self._cone_columns(g.finger, rep, col, rows)
                    if margin:
                        for k in range(len(CORNERS)):
                            ck = m.add_col(0.0, 0.0, 1.0)
                            m.add_row(-math.inf, 0.0, [ck, g.y], [1.0, -1.0])
                            for r in range(dims):
                                corner_rows[k][r][0].append(ck)
                                corner_rows[k][r][1].append(w[r])
            if ys:
                m.add_row(-math.inf, 1.0, ys, [1.0] * len(ys))

        def balance_row(idx: list[int], val: list[float], block: int, lo: float, hi: float) -> None:
            """``lo <= row <= hi``, widened by the block's ``sum e alpha`` (two one-sided rows)."""
            wi, wv = wide[block]
            if not wi:
                m.add_row(lo, hi, idx, val)
                return
            m.add_row(-math.inf, hi, idx + wi, val + [-e for e in wv])
            m.add_row(lo, math.inf, idx + wi, val + wv)

        if plain:
            lim = self._limit()  # the verifier's 10 tol, and float noise
            for block, pair in enumerate(((0, 1), (2, 3)) if self.cyl else ((0, 1),)):
                (ix, vx), (iy, vy) = rows[pair[0]], rows[pair[1]]
                for dx, dy in OCTAGON:
                    balance_row(ix + iy, [dx * c for c in vx] + [dy * c for c in vy], block, -lim, lim)
        else:
            # every component of sum W x + load within the verifier's bound (a box around its balls)
            lim = self._limit()
            load = load_rows(self.problem)
            nforce = 2 if len(rows) == 3 else 3
            for r, (idx, val) in enumerate(rows):
                balance_row(idx, val, 0 if r < nforce else 1, -lim - load[r], lim - load[r])
        if not self.problem.has_load:
            # the largest alpha is 1: some contact is at full modulus (a binary per contact, one chosen)
            full = []
            for col in all_alpha:
                z = m.add_col(0.0, 0.0, 1.0, integer=True)
                m.add_row(0.0, math.inf, [col, z], [1.0, -1.0])
                full.append(z)
            m.add_row(1.0, math.inf, full, [1.0] * len(full))
        self.eps = -1
        if margin:
            self.eps = m.add_col(-1.0, 0.0, 1e3)
            for k, (wx, wy) in enumerate(CORNERS):
                for r in range(dims):
                    idx, val = corner_rows[k][r]
                    extra = {0: wx, 1: wy}.get(r)
                    if extra is not None:
                        idx, val = idx + [self.eps], val + [extra]
                    m.add_row(0.0, 0.0, idx, val)
        self.st["master_columns"] = m.ncols
        self.st["master_rows"] = m.nrows

    def _limit(self) -> float:
        """The balance rows' bound: the verifier's, with float noise (geometry.proof_limit) and
        its per-contact slack on alphas and cones for as many contacts as a selection can have
        (geometry.verifier_noise)."""
        problem = self.problem
        contacts = sum(max((len(g.ang) for g in glist), default=0) for glist in self.groups)
        mu = max((problem.friction_of(f) for f in self.fingers), default=0.0)
        arm = problem.object.radius + problem.tol + max((abs(h) for h in self.heights), default=0.0)
        return proof_limit(problem) + verifier_noise(contacts, mu, arm)

    def _cone_columns(self, i: int, c: Any, alpha_col: int, rows: list[tuple[list[int], list[float]]]) -> None:
        """Friction / load: the force components of contact ``c`` (a representative, see
        :meth:`representatives`) as columns of the balance rows, with its cone as linear rows: the
        wedge ``|beta| <= mu alpha`` exactly (circle), or the octagon circumscribing the disc
        ``|(beta, gamma)| <= mu alpha`` (cylinder: an outer pyramid, so that the master stays a
        relaxation; the exact cone is checked on proposals)."""
        m = self.m
        sel = wrench_rows(self.problem)
        dirs = component_directions(self.problem, c)
        cols = [alpha_col] + [m.add_col(0.0, -c.mu, c.mu) for _d in dirs[1:]]
        for col, d in zip(cols, dirs, strict=True):
            w = wrench_of(self.problem, c.point, d)[sel]
            for r in range(len(sel)):
                if w[r] != 0.0:
                    rows[r][0].append(col)
                    rows[r][1].append(float(w[r]))
        tang = cols[1:]
        if len(tang) == 1:
            for sgn in (1.0, -1.0):
                m.add_row(-math.inf, 0.0, [tang[0], alpha_col], [sgn, -c.mu])
        elif len(tang) == 2:
            for dx, dy in OCTAGON:
                for sgn in (1.0, -1.0):
                    m.add_row(-math.inf, 0.0, [tang[0], tang[1], alpha_col], [sgn * dx, sgn * dy, -c.mu])

    def padded(self, g: _Group) -> tuple[np.ndarray, np.ndarray]:
        """The group's members' segments, padded (planner.geometry.pad_segments), cached."""
        key = id(g)
        hit = self._segments.get(key)
        if hit is None:
            cfg = self.configs[g.finger]
            hit = pad_segments([cfg[ci]["sa"] for ci in g.members], [cfg[ci]["sb"] for ci in g.members], self.check)
            self._segments[key] = hit
        return hit

    def segments(self, i: int, ci: int) -> tuple[np.ndarray, np.ndarray]:
        c = self.configs[i][ci]
        return c["sa"], c["sb"]

    def expand(self, g: _Group) -> None:
        """Member columns for a group, and its crossing conflicts with expanded coplanar groups."""
        if g.expanded:
            return
        m = self.m
        cfg = self.configs[g.finger]
        g.x = []
        for n_col, ci in enumerate(g.members):
            if n_col % 1024 == 1023:
                self.check()
            cost = cfg[ci]["nphal"] if self.objective == Objective.MIN_PHALANGES else 0.0
            g.x.append(m.add_col(cost, 0.0, 1.0, integer=True))
        m.add_row(0.0, 0.0, g.x + [g.y], [1.0] * len(g.x) + [-1.0])
        if self.objective == Objective.MIN_PHALANGES:
            m.set_cost(g.y, 0.0)
        self.st["expanded_groups"] += 1
        self.st["expanded_members"] += len(g.x)
        fa = self.models[g.finger]
        sa_a, sb_a = self.padded(g)
        for j in self.coplanar[g.finger]:
            fb = self.models[j]
            eps = max(fa.eps, fb.eps)
            for h in self.groups[j]:
                if not h.expanded or not self._boxes_near(g, h, eps):
                    continue
                sa_b, sb_b = self.padded(h)
                conf = crossing_matrix(sa_a, sb_a, sa_b, sb_b, fa.base, fb.base, eps, check=self.check)
                self.st["conflict_pairs_checked"] += conf.size
                hx = np.asarray(h.x)
                for n_row, a in enumerate(np.nonzero(conf.any(axis=1))[0]):
                    if n_row % 256 == 255:
                        self.check()
                    bad = conf[a]
                    nbad = int(bad.sum())
                    if 2 * nbad <= bad.size:
                        # x_a + sum_{b crosses a} x_b <= 1
                        cols = [g.x[a], *hx[bad].tolist()]
                        m.add_row(-math.inf, 1.0, cols, [1.0] * len(cols))
                    else:
                        # the same row written with the complement (y_h = sum_b x_b):
                        # x_a + y_h - sum_{b compatible with a} x_b <= 1
                        good = hx[~bad].tolist()
                        m.add_row(-math.inf, 1.0, [g.x[a], h.y, *good], [1.0, 1.0] + [-1.0] * len(good))
                    self.st["conflict_rows"] += 1
                    self.st["conflict_pairs"] += nbad

    def _boxes_near(self, g: _Group, h: _Group, eps: float) -> bool:
        a, b = g.box, h.box
        if abs(self.models[g.finger].base - self.models[h.finger].base) < eps:
            return True
        return bool(a[0] <= b[1] + eps and b[0] <= a[1] + eps and a[2] <= b[3] + eps and b[2] <= a[3] + eps)

    # -- rounds -----------------------------------------------------------------------------

    def solve(self, time_limit: float) -> tuple[str, list[tuple[_Group, int]] | None]:
        """Solve; the chosen (group, member position) per finger (None without a solution)."""
        self.st["master_solves"] += 1
        t0 = time.monotonic()
        state, x = self.m.solve(time_limit)
        self.st["master_time"] += time.monotonic() - t0
        if x is None:
            return state, None
        chosen = []
        for glist in self.groups:
            for g in glist:
                if x[g.y] > 0.5:
                    pos = 0
                    if g.expanded:
                        pos = int(np.argmax([x[c] for c in g.x]))
                    chosen.append((g, pos))
                    break
        return state, chosen

    def crossings(self, chosen: list[tuple[_Group, int]]) -> list[tuple[int, int]]:
        """Pairs (indices into ``chosen``) of coplanar choices whose configurations meet."""
        bad = []
        for a in range(len(chosen)):
            ga, pa = chosen[a]
            for b in range(a + 1, len(chosen)):
                gb, pb = chosen[b]
                if gb.finger not in self.coplanar[ga.finger]:
                    continue
                fa, fb = self.models[ga.finger], self.models[gb.finger]
                sa, sb = self.segments(ga.finger, ga.members[pa])
                ta, tb = self.segments(gb.finger, gb.members[pb])
                hit = crossing_matrix(sa[None, :], sb[None, :], ta[None, :], tb[None, :], fa.base, fb.base,
                                      max(fa.eps, fb.eps))
                if hit[0, 0]:
                    bad.append((a, b))
        return bad

    def signature_matches(self, chosen: list[tuple[_Group, int]], contacts) -> bool:
        """Whether the verifier's contact set of a proposal is exactly its groups' normals (a
        contact on the tolerance boundary could flip under rounding: then a group cut is no proof)."""
        want = normal_signature(np.concatenate([g.ang for g, _p in chosen]))
        got = tuple(sorted(normal_key_xy(c.normal[0], c.normal[1]) for c in contacts))
        return want == got

    def forbid_pair(self, ga: _Group, pa: int, gb: _Group, pb: int) -> None:
        self.m.add_row(-math.inf, 1.0, [ga.x[pa], gb.x[pb]], [1.0, 1.0])
        self.st["conflict_rows"] += 1

    def no_good(self, chosen: list[tuple[_Group, int]], members: bool) -> None:
        """Exclude exactly this selection: its groups (``members=False``) or its members."""
        sel: list[int] = []
        for g, pos in chosen:
            sel.append(g.x[pos] if members and g.expanded else g.y)
        sel_set = set(sel)
        others = []
        for glist in self.groups:
            for g in glist:
                if members and g.expanded:
                    others.extend(c for c in g.x if c not in sel_set)
                elif g.y not in sel_set:
                    others.append(g.y)
        self.m.add_row(-math.inf, len(sel) - 1.0, sel + others, [1.0] * len(sel) + [-1.0] * len(others))
        self.st["no_good_cuts"] += 1


class MasterBackend:
    """Exact many-finger planner: per-finger enumeration of columns, a MILP master over them."""

    name = "master"
    proves_infeasibility = method_info("master").proves_infeasibility
    exact = method_info("master").exact

    def __init__(self, solver: str = "highs") -> None:
        self.solver = solver

    def available(self) -> tuple[bool, str]:
        mod = "highspy" if self.solver == "highs" else "pyscipopt"
        try:
            __import__(mod)
        except ImportError as exc:
            return False, f"{mod} is not installed: {exc}"
        return True, ""

    def solve(self, problem: Problem, options: SolveOptions) -> BackendOutcome:
        ok, why = self.available()
        if not ok:
            raise BackendUnavailable(why)
        if not problem.object.round:  # docs/proofs.md, convex objects: one MILP over the columns
            from .shape_master import ShapeMaster

            out = ShapeMaster().solve(problem, options)
            note = "" if self.solver == "highs" else " (convex objects: the MILP is solved by HiGHS)"
            return BackendOutcome(status=out.status, candidates=out.candidates, solver="master/highs",
                                  message=out.message.replace("exhaustive enumeration", "master MILP") + note,
                                  stats=out.stats)
        t0 = time.monotonic()
        stop = options.stop
        verifier = options.verifier_for(problem)
        objective = options.objective
        nsol = max(1, int(options.max_solutions))
        st: dict[str, Any] = dict.fromkeys(COUNTERS, 0)
        st["master_time"] = 0.0
        fingers = [f for f in problem.hand.fingers if problem.interacting(f)]
        st["interacting_fingers"] = len(fingers)
        found: list[tuple[Candidate, float]] = []
        complete = False
        try:
            models = [FingerModel(f, problem) for f in fingers]
            levels = ANYTIME_LEVELS if objective == Objective.FEASIBLE and nsol == 1 else ()
            streams = [CandidateStream(fm, stop.check, st, levels=levels) for fm in models]
            st["columns_time"] = 0.0
            if objective == Objective.FEASIBLE and nsol == 1:
                self._anytime(problem, fingers, models, streams, options, verifier, found, nsol, st)
                st.pop("stopped_by", None)  # a partial master's: the complete one decides below
            if not found:
                t_cols = time.monotonic()
                for s in streams:
                    s.advance(math.inf)
                st["columns_time"] += time.monotonic() - t_cols
                configs = [s.candidates() for s in streams]
                st["configs_per_finger"] = [len(c) for c in configs]
                st["unproven_cuts"] = 0  # only the complete master's cuts bear on its proof
                if sum(len(c) for c in configs) == 0:
                    complete = True  # nothing touches the object: no grasp
                else:
                    master = _Master(problem, fingers, models, configs, objective, self.solver, stop.check, st)
                    st["groups_per_finger"] = [len(g) for g in master.groups]
                    complete = self._rounds(problem, master, options, verifier, found, nsol, st)
            else:
                complete = True  # feasible: a verified grasp is the answer, no proof to withdraw
                st["unproven_cuts"] = 0
        except DeadlineReached:
            st["stopped_by"] = "time"
        st["wall_time"] = time.monotonic() - t0
        st["verifier_runs"] = verifier.runs
        if objective in (Objective.MAX_MARGIN, Objective.MAX_QUALITY):
            found.sort(key=lambda fm: -fm[1])  # stable: master order among equal scores
        cands = [c for c, _m in found[:nsol]]
        proven = complete and not st["unproven_cuts"]
        status = status_of(bool(cands), proven, objective)
        msg = {Status.OPTIMAL: f"{len(cands)} grasp(s)",
               Status.INFEASIBLE: "master MILP infeasible over complete candidate sets: no grasp exists",
               Status.FEASIBLE: "stopped by the time limit before optimality was proven",
               Status.TIMEOUT: "stopped by the time limit before a grasp was found or excluded"}[status]
        if complete and not proven:
            msg = (f"search finished, but {st['unproven_cuts']} proposal(s) were cut without a proof (alphas "
                   "at the edge of the tolerance): no proof claimed")
        return BackendOutcome(status=status, candidates=cands, solver=f"master/{self.solver}", message=msg, stats=st)

    def _anytime(self, problem: Problem, fingers: list[Finger], models: list[FingerModel],
                 streams: list[CandidateStream], options: SolveOptions, verifier, found: list, nsol: int,
                 st: dict) -> None:
        """``feasible`` with one grasp asked for (more are listed by the complete master, which
        sees every column): plan on the columns found so far. Every finger's search advances by the
        same number of nodes (doubling each round, depth first: deep candidates come early);
        after a round that found a new normal signature the master is built on the columns so far
        and run; a verified grasp there is a grasp of the problem (the verifier decides, not the
        columns), so it is the answer. The master's infeasibility on part of the columns proves
        nothing: the search goes on, and only the complete columns' master proves (the caller)."""
        stop = options.stop
        budget = ANYTIME_NODES
        known = 0
        while not all(s.done for s in streams):
            t_cols = time.monotonic()
            for s in streams:
                s.advance(budget)
            st["columns_time"] += time.monotonic() - t_cols
            budget *= 2
            signatures = sum(len(s.signatures) for s in streams)
            if all(s.done for s in streams) or signatures == known:
                continue  # the complete columns are the caller's; nothing new to plan on
            known = signatures
            configs = [s.candidates() for s in streams]
            st["anytime_rounds"] = st.get("anytime_rounds", 0) + 1
            master = _Master(problem, fingers, models, configs, Objective.FEASIBLE, self.solver, stop.check, st)
            st["configs_per_finger"] = [len(c) for c in configs]
            st["groups_per_finger"] = [len(g) for g in master.groups]
            self._rounds(problem, master, options, verifier, found, nsol, st)
            if found:
                return

    def _rounds(self, problem: Problem, master: _Master, options: SolveOptions, verifier, found: list,
                nsol: int, st: dict) -> bool:
        """Solve, check, cut or accept, until enough grasps, a proof, or the deadline.
        Returns whether the search is complete (a proof of optimality or of infeasibility)."""
        stop = options.stop
        objective = options.objective
        while True:
            stop.check()
            state, chosen = master.solve(stop.remaining())
            if state == Status.INFEASIBLE:
                return True
            if chosen is None:
                st["stopped_by"] = "time"
                return False
            at_optimum = state == Status.OPTIMAL
            bad = master.crossings(chosen)
            if bad:
                st["crossing_rounds"] += 1
                for a, b in bad:
                    (ga, pa), (gb, pb) = chosen[a], chosen[b]
                    if ga.expanded and gb.expanded:
                        master.forbid_pair(ga, pa, gb, pb)  # the conflict rows should have held it
                    for g in (ga, gb):
                        master.expand(g)
                continue
            st["proposals"] += 1
            part = {}
            for g, pos in chosen:
                fm = master.models[g.finger]
                c = master.configs[g.finger][g.members[pos]]
                part[fm.finger.name] = fm.controls(c["idx"], c["ms"])
            config = {f.name: part.get(f.name, ((0,) * f.phalanges, (0,) * f.phalanges))
                      for f in problem.hand.fingers}
            contacts = contact_candidates(problem, config)
            forces = solve_forces(problem, contacts, check=stop.check)
            if forces is None:
                st["equilibrium_cuts"] += 1
                st["rejected"] += 1
                reps, widen = master.representatives([g for g, _p in chosen])
                if master.signature_matches(chosen, contacts) and forces_excluded(problem, reps, stop.check, widen):
                    # proven for every member of these groups and every arm in the band
                    master.no_good(chosen, members=False)
                    continue
                if not forces_excluded(problem, contacts, stop.check):
                    st["unproven_cuts"] += 1  # this one selection only, and no proof claimed after it
                for g, _p in chosen:
                    master.expand(g)
                master.no_good(chosen, members=True)
                continue
            cand = candidate_with_forces(problem, config, contacts, forces)
            report = verifier(cand)
            if not report.valid:
                st["rejected"] += 1
                if report.kinds() - GEOMETRIC:
                    st["unproven_cuts"] += 1  # rejected for these alphas: others might pass
                for g, _p in chosen:
                    master.expand(g)
                master.no_good(chosen, members=True)
                continue
            if objective == Objective.MAX_QUALITY:
                # every group combination with a grasp is visited once: frictionless, its members
                # share the wrenches, hence the quality; with friction a member's arms change its
                # moments, so every member with a grasp is visited. Infeasibility after the last
                # one proves the best
                found.append((cand, verifier.quality(cand)["epsilon_l1"]))
                if at_ceiling(options, [q for _c, q in found]):
                    return True  # the caller's bound of every grasp's score is reached
                if problem.has_friction:
                    for g, _p in chosen:
                        master.expand(g)
                master.no_good(chosen, members=problem.has_friction)
                st["quality_rounds"] = st.get("quality_rounds", 0) + 1
                continue
            margin = verifier.margin(cand) if objective == Objective.MAX_MARGIN else 0.0
            found.append((cand, margin))
            if objective != Objective.FEASIBLE and not at_optimum:
                st["stopped_by"] = "time"
                return False  # the incumbent at the limit: feasible, not proven
            if len(found) >= nsol:
                return True
            for g, _p in chosen:
                master.expand(g)
            master.no_good(chosen, members=True)

