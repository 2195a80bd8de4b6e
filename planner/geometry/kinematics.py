"""Finger kinematics (docs/conventions.md, fingers; seed 000 eq. 11; seed 001 eq. 2).

In-plane geometry is complex: a junction is ``x + i y`` in the finger's plane ``z = base[2]``.

    d_k = exp(i (heading - s omega m_k)),  m_k = v_1 + ... + v_k,
    x_k = x_{k-1} + u_k l_k d_k.

Two independent implementations are kept: the closed complex formula (:func:`junctions`,
vectorised in :func:`junctions_batch`) and the Denavit-Hartenberg product of homogeneous
transforms (:func:`junctions_dh`, seed 001 Section 2). Tests check they agree.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..model.schema import Finger


def fibonacci(n: int) -> np.ndarray:
    """F_1..F_n with F_1 = F_2 = 1 (docs/conventions.md, fingers)."""
    out = np.ones(n, dtype=float)
    for k in range(2, n):
        out[k] = out[k - 1] + out[k - 2]
    return out


def phalanx_lengths(finger: Finger, count: int | None = None) -> np.ndarray:
    """Lengths l_1..l_K of the extended phalanges.

    ``count`` may exceed K for the two laws (used by the theory functions, e.g. the prepend map
    of Proposition 19 or the asymptotic sets); an explicit list cannot be extended.
    """
    n = finger.phalanges if count is None else count
    k = np.arange(1, n + 1, dtype=float)
    if finger.lengths == "geometric":
        return finger.scale * finger.rho ** (-k)
    if finger.lengths == "fibonacci":
        return finger.scale * fibonacci(n) * finger.rho ** (-k)
    if n > len(finger.lengths):
        raise ValueError("an explicit length list cannot be extended beyond its K entries")
    return np.asarray(finger.lengths[:n], dtype=float)


def orientation_counts(v: Sequence[float] | np.ndarray) -> np.ndarray:
    """m_k = v_1 + ... + v_k (the last axis is the phalanx index): integers for binary controls,
    reals for a continuous finger's (docs/conventions.md, continuous controls)."""
    a = np.asarray(v)
    if a.dtype.kind in "biu":
        return np.cumsum(a.astype(np.int64), axis=-1)
    return np.cumsum(a.astype(float), axis=-1)


def direction_table(finger: Finger, count: int | None = None) -> np.ndarray:
    """exp(i (heading - s omega m)) for m = 0..count: the unit direction of orientation m."""
    n = finger.phalanges if count is None else count
    m = np.arange(n + 1)
    return np.exp(1j * (finger.heading - finger.sign * finger.omega * m))


def phalanx_directions(finger: Finger, v: Sequence[int] | np.ndarray) -> np.ndarray:
    """d_k for each phalanx (also for retracted ones: their direction is still defined)."""
    m = orientation_counts(v)
    return np.exp(1j * (finger.heading - finger.sign * finger.omega * m))


def junctions(finger: Finger, u: Sequence[int], v: Sequence[int]) -> np.ndarray:
    """Complex junctions x_0..x_K (seed 000 eq. 11 with base, heading and curl)."""
    u_arr = np.asarray(u, dtype=float)
    lengths = phalanx_lengths(finger, len(u_arr))
    steps = u_arr * lengths * phalanx_directions(finger, v)
    out = np.empty(len(u_arr) + 1, dtype=complex)
    out[0] = finger.base_c
    out[1:] = finger.base_c + np.cumsum(steps)
    return out


def junctions_3d(finger: Finger, u: Sequence[int], v: Sequence[int]) -> np.ndarray:
    x = junctions(finger, u, v)
    return np.column_stack([x.real, x.imag, np.full(len(x), finger.plane_z)])


def junctions_batch(finger: Finger, U: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Junctions for N control patterns at once: U, V of shape (N, K) -> (N, K+1) complex."""
    U = np.asarray(U)
    lengths = phalanx_lengths(finger, U.shape[-1])
    steps = U * lengths * phalanx_directions(finger, V)
    out = np.empty(U.shape[:-1] + (U.shape[-1] + 1,), dtype=complex)
    out[..., 0] = finger.base_c
    out[..., 1:] = finger.base_c + np.cumsum(steps, axis=-1)
    return out


def _rot_z(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def _trans(x: float, y: float, z: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def junctions_dh(finger: Finger, u: Sequence[int], v: Sequence[int]) -> np.ndarray:
    """Junctions from a product of 4x4 homogeneous transforms (seed 001 Section 2).

    T_0 = A_I places the finger frame at the base, x-axis along the heading. Link k rotates its
    frame about z by ``-s omega v_k`` (the joint) and translates along the new x-axis by
    ``u_k l_k``: A_k = Rot_z(-s omega v_k) Trans_x(u_k l_k); x_k is the origin of T_k = A_I A_1..A_k.
    (Seed 001 prints A_k with a counter-clockwise rotation block but a clockwise translation; its
    eq. (2), which this reproduces, is the consistent statement.)
    """
    lengths = phalanx_lengths(finger, len(u))
    t = _trans(*finger.base) @ _rot_z(finger.heading)
    out = [t[:3, 3].copy()]
    for k in range(len(u)):
        t = t @ _rot_z(-finger.sign * finger.omega * v[k]) @ _trans(u[k] * lengths[k], 0.0, 0.0)
        out.append(t[:3, 3].copy())
    return np.array(out)


@lru_cache(maxsize=16)
def _all_controls_cached(k: int) -> tuple[np.ndarray, np.ndarray]:
    idx = np.arange(4**k, dtype=np.int64)
    digits = (idx[:, None] >> (2 * np.arange(k)[::-1])) & 3
    u = (digits >> 1).astype(np.int8)
    v = (digits & 1).astype(np.int8)
    u.setflags(write=False)
    v.setflags(write=False)
    return u, v


def all_controls(k: int) -> tuple[np.ndarray, np.ndarray]:
    """Every (u, v) in {0,1}^K x {0,1}^K as arrays of shape (4^K, K), read-only (K <= 12)."""
    if not 0 <= k <= 12:
        raise ValueError("all_controls enumerates 4^K patterns: K must be 0..12")
    return _all_controls_cached(k)


def orientation_period(omega: float, max_q: int = 64) -> int | None:
    """q when omega = 2 pi p / q for some q <= max_q (to 1e-12 relative), else None: directions
    then repeat every q rotations, so the orientation state can be taken mod q."""
    x = omega / (2 * math.pi)
    for q in range(1, max_q + 1):
        p = round(x * q)
        if p > 0 and abs(x * q - p) <= 1e-12 * q:
            return q
    return None


def canonical_controls(u: Sequence[int], v: Sequence[int]) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """The canonical pattern with the same junctions and segments (invisible rotations).

    Within a block of retracted phalanges and the extended phalanx that ends it, only the number
    of rotations matters: they are moved to the front; rotations after the last extended
    phalanx change nothing and are dropped. The MILP's symmetry breaking admits exactly these.
    """
    u = tuple(int(b) for b in u)
    v_out = [0] * len(u)
    start = 0
    for k, bit in enumerate(u):
        if bit:
            turns = sum(v[start : k + 1])
            for j in range(start, start + turns):
                v_out[j] = 1
            start = k + 1
    return u, tuple(v_out)
