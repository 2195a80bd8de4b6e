"""One geometry: every rule the verifier applies and every bound a proof uses.

* :mod:`.plane`: primitives on complex numbers (feet, distances, segment predicates).
* :mod:`.disc`: the object's section and one segment: the contact rule, penetration, depth,
  contact normals and tangents, the band of arms a contact can have; :class:`Disc` is the
  shape interface (a new section implements the same few functions).
* :mod:`.chain`: self-intersection of a finger and crossing of coplanar fingers (per
  configuration, per batch of patterns, incrementally in the searches, as a matrix).
* :mod:`.bounds`: the residual limits, normal signatures and their spread, the widening of a
  contact's wrench over a group and the arm band, the half-plane test and its relaxation with
  friction and loads.

The verifier, the enumeration, the master, the brute force, the direct MILP's cuts, the catalog
and the renderer call these; none re-derives a rule. The arguments are in docs/proofs.md.
"""

from .bounds import (
    ALPHA_EPS,
    GAP_EPS,
    TWO_PI,
    EquilibriumTest,
    balanced,
    gap_eps,
    normal_key,
    normal_key_xy,
    normal_signature,
    normal_spread,
    proof_limit,
    residual_limit,
    search_limit,
    sector_of,
    signature_order,
    verifier_noise,
    widening,
)
from .chain import (
    MEET_RTOL,
    MEET_SLACK,
    crossing,
    crossing_matrix,
    fingers_cross,
    folds_back,
    hand_crossings,
    junction_frames,
    meet_eps,
    meets,
    new_segment_meets,
    pad_segments,
    pair_rule,
    phalanx_steps,
    relative_pair,
    segment_boxes,
    segment_phalanges,
    self_intersecting_batch,
    self_intersections,
)
from .disc import (
    Disc,
    arm_interval,
    contact_miss,
    contact_normal,
    depth,
    normal_angle,
    penetrates,
    penetration_interval,
    penetration_intervals,
    tangent,
    touch,
)
from .plane import (
    foot_parameter,
    line_intersection,
    modulus,
    point_line_distance,
    point_segment_distance,
    segment_segment_distance,
    segments_intersect,
)

__all__ = [
    "ALPHA_EPS", "GAP_EPS", "MEET_RTOL", "MEET_SLACK", "TWO_PI", "Disc", "EquilibriumTest", "arm_interval", "balanced",
    "contact_miss", "contact_normal", "crossing", "crossing_matrix", "depth", "fingers_cross", "folds_back",
    "foot_parameter", "gap_eps", "line_intersection", "meet_eps", "meets", "modulus", "new_segment_meets",
    "normal_angle", "normal_key", "normal_key_xy", "normal_signature", "normal_spread", "pad_segments",
    "hand_crossings", "junction_frames", "pair_rule", "phalanx_steps", "relative_pair",
    "penetrates", "penetration_interval", "penetration_intervals", "point_line_distance", "point_segment_distance",
    "proof_limit",
    "residual_limit", "search_limit", "sector_of", "segment_boxes", "segment_segment_distance",
    "segment_phalanges", "segments_intersect", "self_intersecting_batch", "self_intersections", "signature_order",
    "tangent",
    "touch", "verifier_noise", "widening",
]
