"""A ring of the free centre's nearest-first search lists exactly what the whole region's lists
inside the ring's box: the within-finger pairs, the two fingers' pairs and the antiparallel
families of the segments whose contact lines meet the box (planner.solve.free_pose, the
segments filtered by planner.solve.free_chains._in_box), on generated hands and random rings."""

from __future__ import annotations

import math
import random
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial import cKDTree

import problems
from planner.instances import regular_polygon, soft_cylinder_hand, soft_ring_hand
from planner.model.schema import parse_problem
from planner.solve.free_chains import hand_chains, region_of
from planner.solve.free_pose import _Search


class _Never:
    def expired(self) -> bool:
        return False

    def remaining(self) -> float:
        return math.inf


def _hand(seed: int) -> dict:
    """A soft hand of 2 or 3 fingers around a disc, a cylinder or a polygon, freed by its radius."""
    rng = random.Random(seed)
    n, k = rng.choice((2, 3)), rng.randint(5, 7)
    base = soft_ring_hand(n, k, seed=seed) if n == 2 else soft_cylinder_hand(k, seed=seed, n_fingers=n, planes=2)
    r = base["object"]["radius"]
    if seed % 2:
        verts = regular_polygon(rng.choice((3, 4, 6)), r * 1.05, 0j, rng.uniform(0, math.pi))
        base["object"] = ({"shape": "prism", "vertices": verts, "z_min": 0.0, "z_max": 0.6} if n > 2
                          else {"shape": "polygon", "vertices": verts})
    base["object"]["free"] = {"center": r}
    base["options"] = {**base["options"], "friction": 0.5}
    return base


def _same(a: list[complex], b: list[complex], scale: float) -> bool:
    """Every point of each list within 1e-9 (relative) of one of the other's (each list is
    deduplicated on a grid of 1e-12 of its own coordinates' size, so the counts can differ by
    the points that fall apart on one grid and together on the other)."""
    if not a or not b:
        return not a and not b
    x, y = (np.column_stack([np.real(v), np.imag(v)]) for v in (np.array(a), np.array(b)))
    return bool(np.all(cKDTree(y).query(x)[0] <= 1e-9 * scale) and np.all(cKDTree(x).query(y)[0] <= 1e-9 * scale))


def _bundled(name: str) -> dict:
    data = problems.load(name)
    data["object"]["free"] = {"center": parse_problem(data).object.size}
    return data


@pytest.mark.parametrize("seed", [*range(6), "cylinder_five_fingers", "ellipse_two_fingers"])
def test_a_ring_lists_what_the_whole_region_lists_in_its_box(seed):
    problem = parse_problem(_bundled(seed) if isinstance(seed, str) else _hand(seed))
    region = region_of(problem)
    stop = _Never()
    chains, _work = hand_chains(problem, region, stop, None)
    target = problem.object.center_c
    rng = random.Random(f"rings {seed}")
    families = 0
    whole = _Search(problem, region, chains)
    pairs = whole.pair_poses(target, stop)
    scale = 1.0 + abs(target) + float(problem.object.size)
    assert pairs, "the hand has pair poses in its region"
    for _ in range(3):
        reach = rng.uniform(0.05, 0.6) * (region.hi.real - region.lo.real)
        ring = replace(region, lo=complex(max(region.lo.real, target.real - reach),
                                          max(region.lo.imag, target.imag - reach)),
                       hi=complex(min(region.hi.real, target.real + reach),
                                  min(region.hi.imag, target.imag + reach)))
        search = _Search(problem, region, chains)
        got = [p.center for p in search.pair_poses(target, stop, ring)]
        want = [p.center for p in pairs if ring.contains(np.array([p.center]))[0]]
        assert _same(got, want, scale), (len(got), len(want))
        lo = rng.uniform(0.0, 0.5) * reach
        got_f = [p.center for p in search.family_poses(target, False, stop, (lo, reach), ring)]
        want_f = [p.center for p in whole.family_poses(target, False, stop, (lo, reach))]
        assert _same(got_f, want_f, scale), (len(got_f), len(want_f))
        families += len(want_f)
    if seed == "cylinder_five_fingers":  # its antiparallel pairs: the families' part is not empty
        assert families
