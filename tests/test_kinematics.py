"""Kinematics properties (docs/conventions.md, fingers): three independent forms agree, and the model's quirks.

closed form (kinematics.junctions) == an independent step loop written here == the
Denavit-Hartenberg product (kinematics.junctions_dh); batch == single; the prepend map of docs/conventions.md
(the papers' results) == kinematics; invisible rotations; the length laws.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.geometry.kinematics import (
    all_controls,
    junctions,
    junctions_batch,
    junctions_dh,
    phalanx_lengths,
)
from planner.model.schema import Finger
from planner.theory import prepend_map

SETTINGS = settings(derandomize=True, max_examples=120, deadline=None)

finite = st.floats(min_value=-5.0, max_value=5.0, allow_nan=False, allow_infinity=False)


@st.composite
def fingers(draw, laws=("geometric", "fibonacci", "explicit"), k_max=10):
    k = draw(st.integers(1, k_max))
    law = draw(st.sampled_from(laws))
    rho = draw(st.floats(1.05, 4.0))
    if law == "explicit":
        lengths = draw(st.lists(st.floats(0.01, 2.0), min_size=k, max_size=k))
    else:
        lengths = law
    return Finger(
        name="f",
        rho=rho,
        omega=draw(st.floats(0.05, math.pi - 0.05)),
        phalanges=k,
        lengths=lengths,
        scale=draw(st.floats(0.1, 10.0)),
        base=(draw(finite), draw(finite), draw(finite)),
        heading=draw(st.floats(-7.0, 7.0)),
        curl=draw(st.sampled_from(["cw", "ccw"])),
    )


@st.composite
def finger_and_controls(draw, **kw):
    f = draw(fingers(**kw))
    bits = st.lists(st.integers(0, 1), min_size=f.phalanges, max_size=f.phalanges)
    return f, draw(bits), draw(bits)


def step_loop(f: Finger, u, v) -> list[complex]:
    """Independent recursion: keep a heading angle, turn it by -s*omega when v_k = 1, then step."""
    if f.lengths == "geometric":
        lengths = [f.scale * f.rho ** -(k + 1) for k in range(len(u))]
    elif f.lengths == "fibonacci":
        fib = [1, 1]
        while len(fib) < len(u):
            fib.append(fib[-1] + fib[-2])
        lengths = [f.scale * fib[k] * f.rho ** -(k + 1) for k in range(len(u))]
    else:
        lengths = list(f.lengths)
    s = 1 if f.curl == "cw" else -1
    angle = f.heading
    x, y = f.base[0], f.base[1]
    out = [complex(x, y)]
    for k in range(len(u)):
        if v[k]:
            angle -= s * f.omega
        if u[k]:
            x += lengths[k] * math.cos(angle)
            y += lengths[k] * math.sin(angle)
        out.append(complex(x, y))
    return out


def size(f: Finger) -> float:
    return float(np.sum(phalanx_lengths(f))) + abs(f.base_c) + 1.0


@SETTINGS
@given(finger_and_controls())
def test_closed_form_equals_step_loop_equals_dh(fuv):
    f, u, v = fuv
    closed = junctions(f, u, v)
    loop = np.array(step_loop(f, u, v))
    dh = junctions_dh(f, u, v)
    eps = 1e-12 * size(f)
    assert np.max(np.abs(closed - loop)) < eps
    assert np.max(np.abs(closed - (dh[:, 0] + 1j * dh[:, 1]))) < eps
    assert np.allclose(dh[:, 2], f.base[2])


@SETTINGS
@given(fingers(k_max=6))
def test_batch_equals_single(f):
    U, V = all_controls(f.phalanges)
    batch = junctions_batch(f, U, V)
    idx = np.linspace(0, len(U) - 1, 25).astype(int)
    for i in idx:
        assert np.max(np.abs(batch[i] - junctions(f, U[i], V[i]))) < 1e-12 * size(f)


@SETTINGS
@given(finger_and_controls(laws=("geometric",), k_max=8), st.integers(0, 1), st.integers(0, 1))
def test_prepend_map_matches_kinematics(fuv, pu, pv):
    """The papers' results (docs/conventions.md): prepending (u, v) maps every junction x_k to junction k+1 of the
    new finger."""
    f, u, v = fuv
    longer = f.model_copy(update={"phalanges": f.phalanges + 1})
    new = junctions(longer, [pu] + u, [pv] + v)
    mapped = prepend_map(f, pu, pv, junctions(f, u, v))
    assert np.max(np.abs(new[1:] - mapped)) < 1e-12 * size(longer)
    assert abs(new[0] - f.base_c) == 0.0


@SETTINGS
@given(finger_and_controls(), st.data())
def test_invisible_rotation(fuv, data):
    """A retracted phalanx with v = 1 never moves a junction but rotates every later phalanx by
    e^{-i s omega} (seed 000 Figures 1-2)."""
    f, u, v = fuv
    k = data.draw(st.integers(0, f.phalanges - 1))
    u = list(u)
    u[k] = 0
    v0, v1 = list(v), list(v)
    v0[k], v1[k] = 0, 1
    x0, x1 = junctions(f, u, v0), junctions(f, u, v1)
    eps = 1e-12 * size(f)
    # a retracted phalanx never moves a junction
    assert abs(x0[k + 1] - x0[k]) < eps and abs(x1[k + 1] - x1[k]) < eps
    # nothing before it changes
    assert np.max(np.abs(x0[: k + 2] - x1[: k + 2])) < eps
    # every later step is rotated by e^{-i s omega}
    rot = np.exp(-1j * f.sign * f.omega)
    steps0, steps1 = np.diff(x0)[k + 1 :], np.diff(x1)[k + 1 :]
    assert np.max(np.abs(steps1 - rot * steps0), initial=0.0) < eps


@SETTINGS
@given(fingers(laws=("fibonacci",), k_max=30))
def test_fibonacci_lengths(f):
    """l_k = scale F_k rho^-k, F_1 = F_2 = 1 (docs/conventions.md, fingers): the ratio to the geometric law is F_k."""
    k = f.phalanges
    fib = phalanx_lengths(f)
    geo = phalanx_lengths(f.model_copy(update={"lengths": "geometric"}))
    F = [1, 1]
    while len(F) < k:
        F.append(F[-1] + F[-2])
    assert np.allclose(fib / geo, F[:k], rtol=1e-12)
    assert np.allclose(geo, f.scale * f.rho ** -np.arange(1.0, k + 1), rtol=1e-12)


def test_seed001_finger_is_fibonacci_with_scale_rho():
    """Seed 001's lengths f_j / rho^j (f_0 = f_1 = 1, j = 0..) are lengths='fibonacci', scale=rho."""
    rho = 2.3
    f = Finger(name="f", rho=rho, omega=1.0, phalanges=8, lengths="fibonacci", scale=rho)
    f_seed = [1, 1, 2, 3, 5, 8, 13, 21]
    assert np.allclose(phalanx_lengths(f), [f_seed[j] / rho**j for j in range(8)], rtol=1e-12)


def test_canonical_controls_keep_the_geometry():
    import itertools
    import math

    from planner.geometry.kinematics import canonical_controls, junctions
    from planner.model.schema import Finger

    f = Finger(name="f", rho=2.0, omega=2 * math.pi / 3, phalanges=5)
    for bits in itertools.product((0, 1), repeat=10):
        u, v = bits[:5], bits[5:]
        cu, cv = canonical_controls(u, v)
        assert cu == tuple(u)
        assert np.allclose(junctions(f, u, v), junctions(f, cu, cv), atol=1e-15)
        # canonical patterns satisfy the MILP's symmetry breaking
        assert all(cv[k + 1] <= cv[k] + cu[k] for k in range(4))
        assert all(cv[k] <= sum(cu[k:]) for k in range(5))
        assert canonical_controls(cu, cv) == (cu, cv)
