"""The graspable-circle catalog (docs/contract.md, batch work; issue 10) against a brute force over all 4^K
configurations written here, the independent counts, and the papers' circles."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.check.verify import verify
from planner.geometry.kinematics import junctions
from planner.model.schema import Finger
from planner.solve.catalog import DEDUP_RTOL, _problem, accept, catalog, finger_size, merge
from planner.theory import primary_circle, self_similar_family

W = 2 * math.pi / 3
FINGER = Finger.model_validate({"name": "f", "rho": 2.0, "omega": W, "phalanges": 3})


def brute_circles(finger: Finger, k: int) -> list[dict]:
    """Test-only: every configuration, every triple of extended phalanges whose lines are not
    all parallel, every side choice: the circle (when the 3x3 system has one), verified."""
    f = finger.model_copy(update={"phalanges": k})
    rows = []
    for bits in itertools.product((0, 1), repeat=2 * k):
        u, v = bits[:k], bits[k:]
        ext = [i for i in range(k) if u[i]]
        if len(ext) < 3:
            continue
        x = junctions(f, u, v)
        us, vs = "".join(map(str, u)), "".join(map(str, v))
        for tri in itertools.combinations(ext, 3):
            p = [x[i] for i in tri]
            d = [(x[i + 1] - x[i]) / abs(x[i + 1] - x[i]) for i in tri]
            nrm = [dd * 1j for dd in d]
            for s in itertools.product((1, -1), repeat=3):
                m = np.array([[nn.real, nn.imag, -si] for nn, si in zip(nrm, s, strict=True)])
                if abs(np.linalg.det(m)) <= 1e-12:
                    continue
                rhs = np.array([(nn.conjugate() * pp).real for nn, pp in zip(nrm, p, strict=True)])
                cx, cy, r = np.linalg.solve(m, rhs)
                if r <= 1e-6:
                    continue
                got = accept(f, us, vs, complex(cx, cy), float(r))
                if got is not None:
                    rows.append({"kind": "circle", "center_x": cx, "center_y": cy, "radius": r, "center_x2": None,
                                 "center_y2": None, **got, "nphal": sum(u)})
    return [r for r in merge([rows], finger_size(finger, k)) if r["kind"] == "circle"]


@pytest.mark.parametrize("k, count", [(3, 2), (4, 13), (5, 60)])
def test_circle_counts_are_the_independent_ones(k, count):
    rows = catalog(FINGER, k)
    assert sum(r["kind"] == "circle" for r in rows) == count
    assert (sum(r["kind"] == "family" for r in rows) > 0) == (k >= 4)  # parallel phalanges from K = 4 on


@pytest.mark.parametrize("k", [3, 4, 5])
def test_catalog_equals_the_brute_force(k):
    mine = [r for r in catalog(FINGER, k) if r["kind"] == "circle"]
    brute = brute_circles(FINGER, k)
    assert len(mine) == len(brute)
    eps = DEDUP_RTOL * finger_size(FINGER, k)
    for a in mine:  # the same circles (to 1e-9 of the finger's length), kept with the same configuration
        match = [b for b in brute if abs(a["center_x"] - b["center_x"]) <= eps
                 and abs(a["center_y"] - b["center_y"]) <= eps and abs(a["radius"] - b["radius"]) <= eps]
        assert len(match) == 1, a
        assert (a["u"], a["v"], a["contacts"]) == (match[0]["u"], match[0]["v"], match[0]["contacts"])


def test_families_are_maximal_intervals_the_verifier_accepts():
    """K = 4 (u = 1111, v = 0111: phalanges 1 and 4 parallel): inside each family interval every
    sampled centre is a grasp, just outside its ends it is not."""
    f = FINGER.model_copy(update={"phalanges": 4})
    fams = [r for r in catalog(FINGER, 4) if r["kind"] == "family"]
    assert any(r["u"] == "1111" and r["v"] == "0111" for r in fams)
    for r in fams:
        a = complex(r["center_x"], r["center_y"])
        b = complex(r["center_x2"], r["center_y2"])
        step = (b - a) / abs(b - a)
        for t in np.linspace(0.02, 0.98, 7):
            assert accept(f, r["u"], r["v"], a + t * (b - a), r["radius"]) is not None
        for end, out in ((a, -1), (b, 1)):
            assert accept(f, r["u"], r["v"], end + out * 1e-4 * step, r["radius"]) is None


def test_catalog_holds_the_primary_circle_and_its_proposition_19_children():
    pc = primary_circle(FINGER.model_copy(update={"phalanges": 4}))
    k = pc.min_phalanges
    rows4 = [r for r in catalog(FINGER, k) if r["kind"] == "circle"]

    def has(rows, c, r):
        return any(abs(complex(x["center_x"], x["center_y"]) - c) < 1e-9 and abs(x["radius"] - r) < 1e-9
                   for x in rows)

    assert has(rows4, complex(pc.center), pc.radius)
    kids = self_similar_family(FINGER.model_copy(update={"phalanges": k}), pc.u, pc.v, pc.alpha,
                               complex(pc.center), pc.radius, depth=1)
    assert len(kids) == 4
    rows5 = [r for r in catalog(FINGER, k + 1) if r["kind"] == "circle"]
    for kid in kids:
        assert has(rows5, kid.center, kid.radius)


def test_every_catalog_row_passes_the_verifier():
    for k, finger in ((5, FINGER), (4, Finger.model_validate({"name": "g", "rho": 2.0, "omega": math.pi / 2,
                                                              "phalanges": 4}))):
        f = finger.model_copy(update={"phalanges": k})
        for r in catalog(finger, k):
            c = complex(r["center_x"], r["center_y"])
            if r["kind"] == "family":
                c = 0.5 * (c + complex(r["center_x2"], r["center_y2"]))
            assert accept(f, r["u"], r["v"], c, r["radius"]) is not None, r


def test_no_family_is_only_the_tolerance_band_of_a_circle():
    """docs/contract.md, "The graspable-circle catalog": an interval no longer than 2 tol around a circle
    row's centre is that circle. At omega = pi/2, K = 5, 42 of the 59 intervals the search finds are such
    bands; 17 families stay."""
    rows = catalog(Finger.model_validate({"name": "f", "rho": 2.0, "omega": math.pi / 2, "phalanges": 5}), 5)
    circles = [r for r in rows if r["kind"] == "circle"]
    families = [r for r in rows if r["kind"] == "family"]
    assert len(circles) == 44 and len(families) == 17
    for f in families:
        a, b = complex(f["center_x"], f["center_y"]), complex(f["center_x2"], f["center_y2"])
        band = abs(b - a) <= 2.1e-6 and any(abs(c["radius"] - f["radius"]) < 1e-9 and abs(
            complex(c["center_x"], c["center_y"]) - (a + b) / 2) < 1.1e-6 for c in circles)
        assert not band, f


FINGERS = st.fixed_dictionaries({
    "name": st.just("f"), "rho": st.floats(1.2, 2.5), "omega": st.floats(0.3, 3.0),
    "heading": st.floats(-math.pi, math.pi), "curl": st.sampled_from(["cw", "ccw"]),
    "lengths": st.sampled_from(["geometric", "fibonacci"]),
    "base": st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.just(0.0))})


@settings(max_examples=12, deadline=None)
@given(FINGERS)
def test_random_fingers_catalog_equals_the_brute_force(fd):
    """The batched search (vectorised rules, block LPs) against the brute force, whose every
    row went through the whole verifier (accept), on random fingers at K = 4."""
    finger = Finger.model_validate({**fd, "phalanges": 4})
    mine = [r for r in catalog(finger, 4) if r["kind"] == "circle"]
    brute = brute_circles(finger, 4)
    eps = DEDUP_RTOL * finger_size(finger, 4)
    assert len(mine) == len(brute)
    for a in mine:
        match = [b for b in brute if abs(a["center_x"] - b["center_x"]) <= eps
                 and abs(a["center_y"] - b["center_y"]) <= eps and abs(a["radius"] - b["radius"]) <= eps]
        assert len(match) == 1, a
        assert (a["u"], a["v"], a["contacts"]) == (match[0]["u"], match[0]["v"], match[0]["contacts"])


def test_batched_rows_are_the_whole_verifiers_rows():
    """Every row of a K = 6 catalog (a finger off the origin, turned, Fibonacci lengths): the
    whole verifier accepts it (self-intersection included, which the batches take from the
    search), with the same contacts, the LP's alphas valid for the verifier, the margin of the
    scalar margin LP."""
    fd = {"name": "h", "rho": 1.3, "omega": 0.7, "lengths": "fibonacci", "heading": 0.4, "base": [0.3, -0.2, 0.0],
          "phalanges": 6}
    finger = Finger.model_validate(fd)
    checked = 0
    for fing, k in ((finger, 6), (FINGER.model_copy(update={"phalanges": 6}), 6)):
        for r in catalog(fing, k):
            c = complex(r["center_x"], r["center_y"])
            if r["kind"] == "family":
                c = 0.5 * (c + complex(r["center_x2"], r["center_y2"]))
            problem = _problem(fing, c, r["radius"])
            grasp = {"fingers": [{"name": fing.name, "u": [int(x) for x in r["u"]], "v": [int(x) for x in r["v"]],
                                  "alpha": r["alpha"]}]}
            rep = verify(problem, grasp)
            assert rep.valid, (r, str(rep))
            assert sorted({ct.phalanx for ct in rep.contacts}) == r["contacts"]
            scalar = accept(fing, r["u"], r["v"], c, r["radius"])
            assert scalar is not None and scalar["contacts"] == r["contacts"]
            assert abs(scalar["margin"] - r["margin"]) <= 1e-7
            checked += 1
    assert checked > 300


def test_accepting_in_small_chunks_gives_the_same_rows(monkeypatch):
    """_accept_batch runs on chunks of candidates (memory); the chunk size changes nothing."""
    import planner.solve.catalog as cat

    whole = catalog(FINGER, 6)
    monkeypatch.setattr(cat, "ACCEPT_CHUNK", 7)
    small = catalog(FINGER, 6)
    assert len(small) == len(whole)
    for a, b in zip(small, whole, strict=True):  # the LP's alphas may differ in the last bits
        assert {k: v for k, v in a.items() if k != "alpha"} == {k: v for k, v in b.items() if k != "alpha"}
        assert a["alpha"] == pytest.approx(b["alpha"], abs=1e-9)
