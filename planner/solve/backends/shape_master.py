"""The master on a section other than a disc: the per-finger enumeration of configurations and one
MILP over all of them (HiGHS through scipy; docs/proofs.md, convex objects)."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from ...check.contact import contact_candidates
from ...geometry import crossing_matrix
from ...model.methods import Objective
from ...model.schema import Finger
from .enumeration import (
    EnumerationBackend,
    _configs_cross,
    _Ctx,
)
from .finger_search import FingerModel

#: several fingers on a section other than a disc: after this many proposals of the MILP with the
#: relaxed normalisation (sum alpha >= 1) fail the exact check, the exact one is added
NORMALISE_AFTER = 2


class ShapeMaster(EnumerationBackend):
    """The master on a section other than a disc: the per-finger enumeration of configurations
    (the same complete columns) and one MILP over all of them (:meth:`_multi_milp`, HiGHS
    through scipy), instead of the disc's normal groups, which decide nothing there."""

    name = "master"

    def _multi(self, ctx: _Ctx, fingers: list[Finger]) -> bool:
        return self._multi_milp(ctx, fingers)

    def _multi_milp(self, ctx: _Ctx, fingers: list[Finger]) -> bool:
        """Several fingers on a section other than a disc: the master's method there
        (:class:`ShapeMaster`; docs/proofs.md, convex objects). The enumeration itself keeps its
        combination search (its groups by normals only relax; every member combination of a
        balanced group choice is decided exactly), so the two cross-check.

        Contacts with equal normals have different points, so grouping by normals decides
        nothing: every finger's configurations (valid alone, ending with a contact phalanx, the
        same complete set as on a disc) are the columns of one MILP (HiGHS). A binary per
        configuration, at most one per finger; the forces of its contacts bounded by it (each
        phalanx's modulus at most 1; the cones by their circumscribed boxes ``|beta|, |gamma| <=
        mu alpha``); every balance row within the exclusion limit (the box around the verifier's
        2-norm ball, float noise included); the moduli summing to at least 1 without a load. It is
        a relaxation of every combination, so infeasible is a proof. Each solution is checked for
        crossing (the first crossing of two fingers adds every crossing pair of their configurations
        as rows, lazily), decided exactly
        (forces.settle, the verifier) and cut off by a no-good on the whole selection, so
        supersets stay possible. min_phalanges minimises the extended phalanges (the first
        verified solution is optimal); the scored objectives score every verified solution.
        """
        from scipy.optimize import Bounds, LinearConstraint, milp
        from scipy.sparse import coo_matrix, csr_matrix, hstack, vstack

        from ...check.contact import exclusion_limit
        from ...check.forces import _columns, load_rows
        from ...geometry import pad_segments

        problem = ctx.problem
        st = ctx.stats
        models = [FingerModel(f, problem) for f in fingers]
        configs = [self._collect(ctx, fm) for fm in models]
        st["configs_per_finger"] = [len(c) for c in configs]
        coplanar = [[j for j, g in enumerate(fingers) if j != i and abs(g.plane_z - f.plane_z) <= problem.tol]
                    for i, f in enumerate(fingers)]
        ybin = [(i, ci) for i, cf in enumerate(configs) for ci in range(len(cf))]
        ny = len(ybin)
        if ny == 0:
            return True
        yidx = {key: n for n, key in enumerate(ybin)}
        col_blocks, nvar, contacts_all = [], ny, []
        for n, (i, ci) in enumerate(ybin):
            if n % 256 == 255:
                ctx.check()  # the deadline: thousands of columns take a while to build
            cts = self._member_contacts(ctx, models[i], configs[i][ci], (i, ci))
            cols = _columns(problem, cts)
            col_blocks.append((n, nvar, cols))
            nvar += cols.w.shape[1]
            contacts_all.extend(cts)
        nrow = col_blocks[0][2].w.shape[0]
        lim = exclusion_limit(problem, contacts_all)
        rhs = -load_rows(problem) if problem.has_load else np.zeros(nrow)
        ri, cj, val, lo_b, hi_b = [], [], [], [], []

        def add(coefs: dict[int, float], lo: float, hi: float) -> None:
            r = len(lo_b)
            for j, v in coefs.items():
                ri.append(r)
                cj.append(j)
                val.append(v)
            lo_b.append(lo)
            hi_b.append(hi)

        for i in range(len(fingers)):  # at most one configuration per finger
            add({yidx[(i, ci)]: 1.0 for ci in range(len(configs[i]))}, -np.inf, 1.0)
        balance: list[dict[int, float]] = [{} for _ in range(nrow)]
        alphas, lb = [], np.zeros(nvar)
        for n, off, cols in col_blocks:
            if n % 256 == 255:
                ctx.check()
            for g in cols.groups:  # a phalanx's modulus, bounded by its configuration's binary
                add({**{off + cols.alpha[c]: 1.0 for c in g}, n: -1.0}, -np.inf, 0.0)
            for ci, a in enumerate(cols.alpha):
                alphas.append(off + a)
                for b in cols.tang[ci]:
                    lb[off + b] = -1.0
                    add({off + b: 1.0, off + a: -cols.mu[ci]}, -np.inf, 0.0)
                    add({off + b: -1.0, off + a: -cols.mu[ci]}, -np.inf, 0.0)
            for r in range(nrow):
                for j in np.flatnonzero(cols.w[r]).tolist():
                    balance[r][off + j] = float(cols.w[r, j])
        for r in range(nrow):
            add(balance[r], rhs[r] - lim, rhs[r] + lim)
        blocks = col_blocks[0][2].blocks
        for blk in blocks:  # a block's 2-norm ball also lies inside |r_i +- r_j| <= sqrt(2) lim
            for r1, r2 in itertools.combinations(blk, 2):
                for sgn in (1.0, -1.0):
                    row = dict(balance[r1])
                    for j, v in balance[r2].items():
                        row[j] = row.get(j, 0.0) + sgn * v
                    c = rhs[r1] + sgn * rhs[r2]
                    add(row, c - math.sqrt(2.0) * lim, c + math.sqrt(2.0) * lim)
        if not problem.has_load:
            add(dict.fromkeys(alphas, 1.0), 1.0, np.inf)
        base = coo_matrix((val, (ri, cj)), shape=(len(lo_b), nvar)).tocsr()
        extra_rows: list[Any] = []  # crossing exclusions and no-goods: over the binaries only
        extra_lo: list[float] = []
        extra_hi: list[float] = []
        cost = np.zeros(nvar)
        if ctx.objective == Objective.MIN_PHALANGES:
            for n, (i, ci) in enumerate(ybin):
                cost[n] = configs[i][ci]["nphal"]
        integrality = np.zeros(nvar)
        integrality[:ny] = 1
        upper = np.ones(nvar)
        crossed: dict[tuple[int, int], bool] = {}  # finger pairs whose crossing rows are in
        rejected = 0
        exact_norm = problem.has_load  # with a load there is no normalisation to make exact

        def normalise_exactly() -> None:
            """Some phalanx at full modulus, as the verifier asks (``sum alpha >= 1`` is its
            relaxation): a binary per phalanx below its modulus, at least one of them set. A
            larger model, used once the cheap one has proposed a few combinations in vain."""
            nonlocal base, lb, upper, cost, integrality, nvar
            zr, zc, zv, zlo, zhi = [], [], [], [], []
            nz = 0
            for _n, off, cols in col_blocks:
                for g in cols.groups:
                    r = len(zlo)
                    for c in g:
                        zr.append(r)
                        zc.append(off + cols.alpha[c])
                        zv.append(1.0)
                    zr.append(r)
                    zc.append(nvar + nz)
                    zv.append(-1.0)
                    zlo.append(0.0)
                    zhi.append(np.inf)
                    nz += 1
            zr.extend([len(zlo)] * nz)
            zc.extend(range(nvar, nvar + nz))
            zv.extend([1.0] * nz)
            zlo.append(1.0)
            zhi.append(np.inf)
            width = nvar + nz
            base = vstack([hstack([base, csr_matrix((base.shape[0], nz))]),
                           coo_matrix((zv, (zr, zc)), shape=(len(zlo), width))]).tocsr()
            lo_b.extend(zlo)
            hi_b.extend(zhi)
            lb, upper = np.concatenate([lb, np.zeros(nz)]), np.concatenate([upper, np.ones(nz)])
            cost = np.concatenate([cost, np.zeros(nz)])
            integrality = np.concatenate([integrality, np.ones(nz)])
            nvar = width

        while True:
            ctx.check()
            if not exact_norm and rejected >= NORMALISE_AFTER:
                normalise_exactly()
                exact_norm = True
            rows_y = [hstack([r, csr_matrix((r.shape[0], nvar - r.shape[1]))]) if r.shape[1] < nvar else r
                      for r in extra_rows]
            a_all = vstack([base, *rows_y]) if rows_y else base
            cons = LinearConstraint(a_all, np.concatenate([lo_b, extra_lo]), np.concatenate([hi_b, extra_hi]))
            st["lp_calls"] += 1
            res = milp(cost, constraints=cons, integrality=integrality, bounds=Bounds(lb, upper),
                       options={"time_limit": max(0.05, ctx.options.remaining())})
            if res.status == 2:  # infeasible: no remaining combination balances
                return True
            if res.status != 0 or res.x is None:
                ctx.check()  # the deadline, else a solver failure: no proof
                st["unproven_rejections"] = st.get("unproven_rejections", 0) + 1
                return True
            pick = [n for n in range(ny) if res.x[n] > 0.5]
            cross = set()
            for n1 in pick:
                for n2 in pick:
                    (i1, c1), (i2, c2) = ybin[n1], ybin[n2]
                    if n1 < n2 and i2 in coplanar[i1] and (min(i1, i2), max(i1, i2)) not in crossed and \
                            _configs_cross(models[i1], configs[i1][c1], models[i2], configs[i2][c2]):
                        cross.add((min(i1, i2), max(i1, i2)))
            if cross:  # these fingers can cross: every crossing pair of their configurations, as rows, at once
                for i1, i2 in cross:
                    crossed[(i1, i2)] = True
                    sa1, sb1 = pad_segments([c["sa"] for c in configs[i1]], [c["sb"] for c in configs[i1]], ctx.check)
                    sa2, sb2 = pad_segments([c["sa"] for c in configs[i2]], [c["sb"] for c in configs[i2]], ctx.check)
                    hit = crossing_matrix(sa1, sb1, sa2, sb2, models[i1].base, models[i2].base,
                                          max(models[i1].eps, models[i2].eps), ctx.check)
                    m1, m2 = np.nonzero(hit)
                    if m1.size:
                        cols_ = np.concatenate([[yidx[(i1, int(a))] for a in m1], [yidx[(i2, int(b))] for b in m2]])
                        rows_ = np.concatenate([np.arange(m1.size), np.arange(m1.size)])
                        pairs = coo_matrix((np.ones(2 * m1.size), (rows_, cols_)), shape=(m1.size, ny))
                        extra_rows.append(pairs.tocsr())
                        extra_lo.extend([-np.inf] * m1.size)
                        extra_hi.extend([1.0] * m1.size)
                continue
            part = {}
            for n in pick:
                i, ci = ybin[n]
                part[models[i].finger.name] = models[i].controls(configs[i][ci]["idx"], configs[i][ci]["ms"])
            if self._accept(ctx, self._full_config(ctx, part)) is not None:
                if ctx.objective in (Objective.FEASIBLE, Objective.MIN_PHALANGES) and len(ctx.found) >= ctx.nsol:
                    return True
                if self._at_ceiling(ctx):
                    return True
            else:
                rejected += 1
            # no-good: sum over the picked of (1 - y) + sum over the others of y >= 1
            row = np.ones(ny)
            row[pick] = -1.0
            extra_rows.append(coo_matrix((row, (np.zeros(ny, dtype=int), np.arange(ny))), shape=(1, ny)).tocsr())
            extra_lo.append(1.0 - len(pick))
            extra_hi.append(np.inf)

    def _member_contacts(self, ctx: _Ctx, fm: FingerModel, cfg: dict[str, Any], key: tuple[int, int]) -> list:
        """The contacts of one member configuration, memoised."""
        cache = ctx.member_contacts
        got = cache.get(key)
        if got is None:
            u, v = fm.controls(cfg["idx"], cfg["ms"])
            got = contact_candidates(ctx.problem, {fm.finger.name: (u, v)})
            cache[key] = got
        return got
