"""The backend of method ``continuous``: every start refined by its program for the objective
(``feasible``, ``min_phalanges`` with the retraction, ``max_quality`` by rounds over unit wrench
directions), each solution read back as controls and verified, the grasps ranked.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any

import numpy as np

from ....check.contact import contact_candidates
from ....check.forces import solve_forces
from ....check.quality import subspace
from ....check.result import Candidate, candidate_with_forces
from ....check.verify import Verifier
from ....model.methods import Objective, method_info
from ....model.schema import Problem
from ....model.status import Status, status_of
from ..base import BackendOutcome, BackendUnavailable, SolveOptions, casadi_plugin, require_support
from .program import NoProgram, Program
from .starts import BINARY_STARTS, START_SHARE, WIDEN, Start, binary_twin, start_batches

#: max_quality: rounds of re-selecting the primitive that supports each direction
QUALITY_ROUNDS = 2
#: min_phalanges: a phalanx whose u the program leaves below this is retracted
RETRACT = 1e-4
#: unit wrench directions per subspace dimension (max_quality)
DIRECTIONS = {2: 64, 3: 120}
DIRECTIONS_HIGH = 160


def directions(d: int) -> np.ndarray:
    """Unit vectors spread over the sphere of R^d (rows), deterministic."""
    if d == 1:
        return np.array([[1.0], [-1.0]])
    if d == 2:
        a = np.linspace(0.0, 2 * math.pi, DIRECTIONS[2], endpoint=False)
        return np.column_stack([np.cos(a), np.sin(a)])
    if d == 3:
        n = DIRECTIONS[3]
        i = np.arange(n) + 0.5
        z = 1 - 2 * i / n
        phi = math.pi * (1 + math.sqrt(5)) * i
        s = np.sqrt(1 - z * z)
        return np.column_stack([s * np.cos(phi), s * np.sin(phi), z])
    w = np.random.default_rng(d).normal(size=(DIRECTIONS_HIGH, d))
    return w / np.linalg.norm(w, axis=1, keepdims=True)


class ContinuousBackend:
    name = "continuous"
    proves_infeasibility = method_info("continuous").proves_infeasibility
    exact = method_info("continuous").exact
    #: plans ``object.free`` itself (:meth:`_solve_free`), not through the exact free-pose search
    solves_free = True

    def available(self) -> tuple[bool, str]:
        return casadi_plugin("ipopt")

    def solve(self, problem: Problem, options: SolveOptions) -> BackendOutcome:
        require_support(self.name, problem, options.objective)
        why = method_info(self.name).plans(problem.object.kind, problem.object.shape)
        if why is not None:
            raise BackendUnavailable(why)
        ok, reason = self.available()
        if not ok:
            raise BackendUnavailable(reason)
        if problem.free is not None:
            return self._solve_free(problem, options)
        t0 = time.monotonic()
        stats: dict[str, Any] = {"starts": 0, "binary_starts": 0, "near_tolerance": None, "programs": 0,
                                 "ipopt": {}, "improved": 0, "widened": 0}
        verifier = options.verifier_for(problem)
        found: dict[tuple, Candidate] = {}
        moving = bool(problem.continuous)
        seen: set[tuple] = set()
        after_found = 0
        for starts in start_batches(problem, options, stats):
            for start in starts:
                if options.expired():
                    break
                key = (tuple(sorted(start.controls.items())), start.contacts)
                if key in seen:
                    continue
                seen.add(key)
                stats["starts"] += 1
                for cand in self._refine(problem, start, options, stats, moving):
                    found.setdefault(_pattern(cand), cand)
                if moving and options.objective == Objective.MAX_QUALITY and start.candidate is not None:
                    for wide in start.widened(problem, WIDEN):
                        if options.expired():
                            break
                        stats["widened"] += 1
                        for cand in self._refine(problem, wide, options, stats, moving):
                            found.setdefault(_pattern(cand), cand)
            if found:
                # feasible: any grasp; the other objectives: one more batch of starts, then stop
                if options.objective == Objective.FEASIBLE or not moving or after_found >= 1:
                    break
                after_found += 1
        stats["solve_time"] = time.monotonic() - t0
        cands = _ranked(problem, verifier, list(found.values()), options.objective)[: options.max_solutions]
        if not cands:
            return BackendOutcome(Status.TIMEOUT, [], "ipopt",
                                  "no continuous grasp from the starts within the limit; that is not a proof", stats)
        return BackendOutcome(status_of(True, False, options.objective), cands, "ipopt", "", stats)

    def _solve_free(self, problem: Problem, options: SolveOptions) -> BackendOutcome:
        """A free pose, locally (docs/contract.md, free pose): the binary twin's free-pose answer
        (its poses, nearest first, by the exact search) and at each of those poses the fixed-pose
        continuous plan; never a proof, so ``nearest`` is ``feasible`` at best."""
        if options.subplan is None:
            raise BackendUnavailable("method continuous plans its binary twin through the facade: pass "
                                     "SolveOptions.subplan (planner.plan)")
        t0 = time.monotonic()
        twin = binary_twin(problem)
        twin["options"]["near_miss"] = False
        res = options.subplan(twin, cancel=options.stop.cancel, objective=Objective.NEAREST,
                              max_solutions=BINARY_STARTS, time_limit=max(0.02, options.remaining() * START_SHARE))
        sub_objective = Objective.FEASIBLE if options.objective == Objective.NEAREST else options.objective
        stats: dict[str, Any] = {"binary_status": str(res.status), "poses": 0}
        found: list[Candidate] = []
        seen: set[str] = set()
        for g in res.grasps:
            pose = g.candidate.pose
            key = repr(sorted((pose or {}).items()))
            if key in seen or options.expired():
                continue
            seen.add(key)
            sub = problem if pose is None else problem.at(pose)
            out = self.solve(sub, replace(options, objective=sub_objective, verifier=Verifier(sub)))
            stats["poses"] += 1
            found += [replace(c, pose=pose, pose_distance=g.candidate.pose_distance) for c in out.candidates]
            if found and sub_objective == Objective.FEASIBLE and len(found) >= options.max_solutions:
                break
        stats["solve_time"] = time.monotonic() - t0
        found = found[: options.max_solutions]
        if not found:
            return BackendOutcome(Status.TIMEOUT, [], "ipopt", "no continuous grasp at the binary twin's poses of "
                                  "the region; that is not a proof", stats)
        status = Status.OPTIMAL if options.objective == Objective.FEASIBLE else Status.FEASIBLE
        return BackendOutcome(status, found, "ipopt", "at the binary twin's poses; local, not a proof", stats)

    def _refine(self, problem: Problem, start: Start, options: SolveOptions, stats: dict[str, Any],
                moving: bool) -> list[Candidate]:
        """The grasps one start gives: the start itself when it is one, and the program's."""
        verifier = options.verifier_for(problem)
        out: list[Candidate] = []
        base = None
        if start.candidate is not None:
            base = replace(start.candidate, start=start.describe())
            if verifier(base).valid:
                out.append(base)
        if not moving or (base is not None and options.objective == Objective.FEASIBLE):
            return out
        try:
            prog = Program(problem, start)
        except NoProgram:
            return out
        ca = prog.ca
        n = prog.x.shape[0]
        x0 = list(prog.x0)
        objective = options.objective
        if objective == Objective.MAX_QUALITY:
            cand = self._max_quality(problem, prog, start, options, stats, base)
            if cand is not None:
                out.append(cand)
            return out
        if objective == Objective.MIN_PHALANGES:
            f = ca.sum1(ca.vertcat(*[prog.x[i] for i in prog.u_index])) if prog.u_index else ca.SX(0)
        else:
            f = ca.sumsqr(prog.x - ca.DM(x0))
        x, status = self._run(prog, f, [], x0, options, stats)
        if x is None:
            return out
        fixed = None
        if objective == Objective.MIN_PHALANGES:
            fixed = {i: 0.0 for i in prog.u_index if x[i] < RETRACT}
            if fixed:
                x2, _ = self._run(prog, ca.sumsqr(prog.x - ca.DM(list(x[:n]))), [], list(x[:n]), options, stats,
                                  fixed)
                if x2 is not None:
                    x = x2
        cand = self._grasp(problem, prog, start, x, verifier)
        if cand is not None:
            out.append(cand)
        return out

    def _max_quality(self, problem: Problem, prog: Program, start: Start, options: SolveOptions,
                     stats: dict[str, Any], base: Candidate | None) -> Candidate | None:
        ca = prog.ca
        verifier = options.verifier_for(problem)
        if not prog.primitives:
            return None
        basis = subspace(problem)
        dirs = directions(basis.shape[1])
        eps = ca.SX.sym("eps")
        prims = ca.horzcat(*prog.primitives)  # 6 x P
        proj = ca.mtimes(ca.DM(basis.T), prims)  # d x P
        x = np.array(prog.x0)
        best, best_q = base, (start.epsilon_l1 if base is not None else -1.0)
        if base is None:  # a near start: first a grasp at all (a cheap program), then its quality
            sol, _status = self._run(prog, ca.sumsqr(prog.x - ca.DM(prog.x0)), [], list(prog.x0), options, stats)
            first = None if sol is None else self._grasp(problem, prog, start, sol, verifier)
            if first is None:
                return None
            x, best, best_q = sol, first, float(verifier.quality(first)["epsilon_l1"])
        for _ in range(QUALITY_ROUNDS):
            if options.expired():
                break
            values = basis.T @ prog.primitive_values(x).T  # d x P
            support = np.argmax(dirs @ values, axis=1)
            chosen = proj[:, [int(i) for i in support]]  # d x J: the supporting primitive of each direction
            bound = ca.sum1(chosen * ca.DM(dirs.T)).T - eps  # J: w_j . g_{i(j)} - eps
            extra = [(bound, np.zeros(len(dirs)), np.full(len(dirs), math.inf))]
            sol, status = self._run(prog, -eps, extra, list(x), options, stats, var=[(eps, 0.0, -1.0, 1.0)])
            if sol is None:
                break
            x = sol[: prog.x.shape[0]]
            cand = self._grasp(problem, prog, start, x, verifier)
            if cand is None:
                break
            q = float(verifier.quality(cand)["epsilon_l1"])
            if q > best_q + 1e-9:
                best, best_q = cand, q
            else:
                break
        if best is not None and best is not base and start.candidate is not None:
            stats["improved"] += 1
        return best if best is not base else None

    def _run(self, prog: Program, f: Any, extra: list, x0: list[float], options: SolveOptions,
             stats: dict[str, Any], fixed: dict[int, float] | None = None, var=None) -> tuple[np.ndarray | None, str]:
        stats["programs"] += 1
        x, status = prog.solve(f, extra, x0, options.remaining(), fixed, var)
        stats["ipopt"][status] = stats["ipopt"].get(status, 0) + 1
        return x, status

    def _grasp(self, problem: Problem, prog: Program, start: Start, x: np.ndarray, verifier) -> Candidate | None:
        """The verified grasp of the controls at ``x`` (contacts and forces by the exact rules)."""
        controls = prog.controls(x, start)
        contacts = contact_candidates(problem, controls)
        forces = solve_forces(problem, contacts)
        if forces is None:
            return None
        cand = replace(candidate_with_forces(problem, controls, contacts, forces), start=start.describe())
        return cand if verifier(cand).valid else None


def _pattern(cand: Candidate) -> tuple:
    return tuple((n, tuple(round(x, 9) for x in u), tuple(round(x, 9) for x in v))
                 for n, (u, v, _a) in sorted(cand.fingers.items()))


def _ranked(problem: Problem, verifier, cands: list[Candidate], objective: str) -> list[Candidate]:
    if objective == Objective.MAX_QUALITY:
        return sorted(cands, key=lambda c: (-float(verifier.quality(c)["epsilon_l1"]), c.extended()))
    if objective == Objective.MIN_PHALANGES:
        return sorted(cands, key=lambda c: (c.extended(), -float(verifier.quality(c)["epsilon_l1"])))
    return cands
