"""Method ``continuous`` (docs/contract.md, continuous controls): a local nonlinear program over
the real controls of the continuous fingers, solved by IPOPT through casadi.

Starts. The problem's binary twin (every finger binary, everything else the same) is planned
by the exact route for the same objective, up to :data:`BINARY_STARTS` grasps: a binary grasp
is a continuous grasp, so each one is an answer already and the program can only improve it.
When the binary finger grasps nothing at the problem's tolerance, the twin is planned again at
the looser tolerances of :data:`NEAR_TOLERANCES` (a "near grasp": tangency, penetration and
balance within that band; the circles next to the object that the binary finger does grasp).

The program, per start (which phalanges touch, and on which side, is the start's):

* variables: ``u_k, v_k in [0, 1]`` of every continuous interacting finger (binary fingers keep
  the start's controls), the forces of the start's contacts (``alpha in [0, 1]``, with friction
  ``beta`` and on a cylinder ``gamma``);
* junctions by docs/conventions.md (fingers) with ``m_k`` real: ``d_k = exp(i (heading - s omega
  m_k))``, ``x_k = x_{k-1} + u_k l_k d_k``;
* a contact phalanx: its line at distance ``r`` on the start's side (``cross(d_k, C - x_{k-1}) =
  sigma r``), the foot on the segment (``0 <= t <= u_k l_k``); its normal is then ``sigma
  perp(d_k)`` and its point ``C - r n``;
* every other phalanx of a continuous finger: clear of the disc by the one of three sufficient
  conditions that holds best at the start (its line at distance ``>= r`` on its side; or the
  centre behind its start and the start outside; or beyond its end and the end outside), so a
  phalanx that grows from nothing is covered too;
* on an ellipse or a polygon (:class:`.support.Support`): a contact phalanx's line supports the section
  (an ellipse's support point with its foot on the segment; a polygon's support vertices of the
  start on the line, the other vertices on the object's side, a flush phalanx's two contact
  points at the vertices or the segment's ends), and every other phalanx of a continuous finger
  behind the separating line that clears it most at the start (its own line, or a fixed
  supporting line of the section with both its ends beyond);
* the cones (``|beta| <= mu alpha``, ``beta^2 + gamma^2 <= mu^2 alpha^2``), the balance of forces
  and moments with the load (the rows that the contact model makes non-trivial), ``sum alpha >= 1``
  without a load;
* objective: ``feasible`` the distance to the start; ``min_phalanges`` the sum of the ``u_k``
  (then the phalanges left below :data:`RETRACT` are retracted and the program solved again
  with them at 0); ``max_quality`` the largest ``eps`` below ``w . g_i(w)(x)`` for a fixed set of
  unit wrench directions ``w``, ``g_i(w)`` the primitive wrench (planner.check.quality) that supports
  ``w`` at the current point: a lower bound of the support function, so of epsilon_l1's
  surrogate; re-selected for :data:`QUALITY_ROUNDS` rounds.

Every solution is read back as controls only: the contacts are the verifier's
(:func:`planner.check.contact.contact_candidates`), the forces the exact force solver's
(:func:`planner.check.forces.solve_forces`), and the grasp is verified; the program's own forces
and normals are never returned. Self-intersection and crossing are not in the program: the
verifier rejects a solution that has them. ``max_quality`` keeps the start when the program
does not raise its exact epsilon_l1. A local method proves nothing: no grasp is ``timeout``.
"""

from .backend import DIRECTIONS, DIRECTIONS_HIGH, QUALITY_ROUNDS, RETRACT, ContinuousBackend, directions
from .program import MAX_ITER, PROGRAM_S, SNAP
from .starts import BINARY_STARTS, CATALOG_K, CATALOG_STARTS, NEAR_TOLERANCES, START_SHARE, WIDEN, Start, binary_twin

__all__ = ["ContinuousBackend", "Start", "binary_twin", "directions", "BINARY_STARTS", "NEAR_TOLERANCES",
           "START_SHARE", "QUALITY_ROUNDS", "RETRACT", "SNAP", "WIDEN", "CATALOG_K", "CATALOG_STARTS", "MAX_ITER",
           "PROGRAM_S", "DIRECTIONS", "DIRECTIONS_HIGH"]
