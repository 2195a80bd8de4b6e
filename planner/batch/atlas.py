"""The self-intersection atlas (docs/contract.md, hand design; seed 001's open problem, "a
tuning of parameters in order to avoid self-intersecting configurations"): for a finger
template, a grid of ``(rho, omega)`` and K, the exact number of the ``4^K`` configurations
``(u, v)`` that self-intersect.

Counting (:func:`self_intersecting`): a depth-first search over the extended phalanges in
order. A configuration is its blocks: a run of retracted phalanges and the extended phalanx
that ends it, then a run of retracted phalanges after the last extended one. Within a block
of ``L`` phalanges only the number ``c`` of rotations changes the geometry (the junctions and
segments are the same), and ``C(L, c)`` configurations have ``c`` rotations there: the search
visits one node per class and counts it with that multiplicity. The rotations after the last
extended phalanx are invisible (``2^L`` configurations each, none self-intersecting once the
prefix is clear). A new segment that meets an earlier one (:func:`planner.geometry.new_segment_meets`,
the verifier's rule: fold-back for consecutive extended phalanges, any meeting otherwise)
makes every completion of the prefix self-intersect: it counts ``mult x 4^(K-e)`` and its
subtree is cut. The segment ends are computed as :func:`planner.geometry.kinematics.junctions` computes
them (the base plus the running sum of ``l_k d_k``, the same floating-point operations), so the
count is the verifier's :func:`~planner.geometry.self_intersections` over all ``4^K``
configurations, which tests/test_atlas.py checks by brute force for small K.

Exact integers: K <= :data:`MAX_PHALANGES` (``4^16`` fits a Parquet int64).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..geometry import meet_eps, new_segment_meets
from ..geometry.kinematics import direction_table, phalanx_lengths
from ..model.schema import Finger

#: the atlas's K limit (4^16 configurations; docs/contract.md, "The self-intersection atlas": exact for K <= 16)
MAX_PHALANGES = 16
#: rows (children) per vectorised call of the search
CHUNK = 1 << 16


def self_intersecting(finger: Finger, k: int, cancel: Any = None) -> tuple[int, int, int]:
    """(self-intersecting configurations, ``4^k``, classes visited) of ``finger`` with ``k``
    phalanges; ``cancel()`` True stops the search (:class:`planner.batch.sweep.Cancelled`).

    The search goes level by level (a level: the classes with ``d`` extended phalanges), every
    child of a level at once, in chunks of :data:`CHUNK` rows: one vectorised rule call per chunk."""
    if not 1 <= k <= MAX_PHALANGES:
        raise ValueError(f"phalanges: the atlas takes 1 <= K <= {MAX_PHALANGES} (got {k})")
    f = finger.model_copy(update={"phalanges": k})
    lengths = phalanx_lengths(f, k)
    dirs = direction_table(f, k)
    base = np.complex128(f.base_c)
    eps = meet_eps(f)
    # the children of a node whose last extended phalanx is j: (e, c, C(e - j, c))
    children = {}
    for j in range(k):
        pairs = [(e, c, math.comb(e - j, c)) for e in range(j + 1, k + 1) for c in range(e - j + 1)]
        children[j] = tuple(np.array(x, dtype=np.int64) for x in zip(*pairs, strict=True))
    completions = np.array([4 ** (k - e) for e in range(k + 1)], dtype=np.int64)  # 4^16 fits int64
    count = 0
    classes = 1  # the root
    # a level: last extended phalanx, orientation count, running sum of steps, segments, multiplicity
    level = (np.zeros(1, np.int64), np.zeros(1, np.int64), np.zeros(1, np.complex128),
             np.zeros((1, 0), np.complex128), np.zeros((1, 0), np.complex128), np.ones(1, np.int64))
    while level[0].size:
        nxt: list[tuple[np.ndarray, ...]] = []
        J, M, ACC, SA, SB, MULT = level
        for j in np.unique(J).tolist():
            if j == k:
                continue  # every phalanx decided: a leaf
            es, cs, ways = children[j]
            at = np.nonzero(J == j)[0]
            for lo in range(0, at.size, max(1, CHUNK // es.size)):
                if cancel is not None and cancel():
                    from .sweep import Cancelled

                    raise Cancelled("atlas search cancelled")
                node = np.repeat(at[lo:lo + max(1, CHUNK // es.size)], es.size)
                reps = node.size // es.size
                e, c, w = np.tile(es, reps), np.tile(cs, reps), np.tile(ways, reps) * MULT[node]
                acc = ACC[node]
                run = acc + lengths[e - 1] * dirs[M[node] + c]  # junctions' operations, in order
                start, end = base + acc, base + run
                if SA.shape[1]:
                    bad = new_segment_meets(SA[node], SB[node], start, end, eps)
                else:
                    bad = np.zeros(node.size, dtype=bool)
                count += int(np.sum(w[bad] * completions[e[bad]]))  # every completion self-intersects
                keep = ~bad
                nxt.append((e[keep], M[node][keep] + c[keep], run[keep],
                            np.concatenate([SA[node][keep], start[keep, None]], axis=1),
                            np.concatenate([SB[node][keep], end[keep, None]], axis=1), w[keep]))
        level = tuple(np.concatenate(parts) for parts in zip(*nxt, strict=True)) if nxt else (np.zeros(0),)
        classes += int(level[0].size)
    return count, 4 ** k, classes


def _at(finger: Finger, rho: float, omega: float) -> Finger:
    """The finger at one grid point, validated (rho > 1, 0 < omega < pi)."""
    return Finger.model_validate({**finger.model_dump(), "rho": rho, "omega": omega})


def atlas_task(finger_json: str, k: int, points: list[tuple[float, float]], cancel: Any = None) -> list[dict[str, Any]]:
    """One batch task: the rows of some ``(rho, omega)`` points of the grid."""
    finger = Finger.model_validate_json(finger_json)
    rows = []
    for rho, omega in points:
        f = _at(finger, rho, omega)
        bad, total, classes = self_intersecting(f, k, cancel=cancel)
        rows.append({"rho": rho, "omega": omega, "phalanges": k, "self_intersecting": bad, "configurations": total,
                     "fraction": bad / total, "classes": classes})
    return rows


def grid_axis(text: str, what: str) -> list[float]:
    """``A:B:N`` (N points from A to B) or one number."""
    parts = text.split(":")
    try:
        if len(parts) == 1:
            return [float(parts[0])]
        if len(parts) == 3:
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n >= 1 and math.isfinite(a) and math.isfinite(b):
                return [float(x) for x in np.linspace(a, b, n)]
    except ValueError:
        pass
    raise ValueError(f"{what}: give A:B:N (N >= 1 points from A to B) or one number (got {text!r})")


def tasks(finger: Finger, k: int, rhos: list[float], omegas: list[float]) -> list[Any]:
    """One task per rho (its row of omegas): the grid in rho-major order."""
    from .runner import Task

    for rho in rhos:
        for omega in omegas:
            try:
                _at(finger, rho, omega)
            except ValueError as exc:
                raise ValueError(f"grid point rho = {rho:g}, omega = {omega:g}: not a finger ({exc})") from None
    payload = finger.model_dump_json()
    return [Task(f"rho-{i}", atlas_task, (payload, k, [(rho, om) for om in omegas]), weight=len(omegas))
            for i, rho in enumerate(rhos)]


def run_atlas(finger: Finger, k: int, rhos: list[float], omegas: list[float], output: str, **kw: Any) -> Any:
    """The atlas as a batch job (:func:`planner.batch.runner.run_job` options: workers, scheduler, resume)."""
    from .runner import run_job

    spec = {"finger": finger.model_dump(mode="json"), "phalanges": k, "rho": rhos, "omega": omegas}
    return run_job("atlas", spec, tasks(finger, k, rhos, omegas), output,
                   merge=lambda parts: [r for p in parts for r in p], unit="points",
                   label=lambda r: "some self-intersect" if r["self_intersecting"] else "none self-intersect", **kw)
