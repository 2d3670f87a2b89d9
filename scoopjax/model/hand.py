"""The Soft ScoopGripper: ``HandParams`` (the one home of its dimensions) and forward kinematics.

Frames (``docs/model.md``):

* **H**, the hand frame: origin on the scoop hinge line at the scoop's top surface, +x forward
  (palm → scoop tip, the sliding direction), +z the scoop normal (toward the fingers), +y = z × x.
  The scoop is fixed in H and lies on the sliding plane z = 0.
* **U**, the upper-hand frame (palm and fingers): H rotated by the inclination α about H's y axis
  (the scoop hinge), so α > 0 tips the fingers toward the scoop. ``p_H = rot_y(α) @ p_U``.
* Each finger's straight axis is U's +x from its dovetail base; the dovetail angle θ rotates the
  finger about −x, so its flexion direction is (0, −sin θ, −cos θ) in U.

This module knows nothing of objects. Everything is in metres and radians.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from scoopjax.model import geometry
from scoopjax.types import Array, pytree_dataclass, static_field

RIGHT, LEFT = 0, 1
"""Finger indices along the leading axis of per-finger arrays."""


@pytree_dataclass
class HandParams:
    """Dimensions of the SSG (metres, radians); defaults are the project's assumptions (docs/model.md).

    Every length is a traced pytree leaf, so hand-design studies can ``vmap`` over them; the
    phalanx count and the flexion limit are static (they set array shapes and loop lengths).

    Example:
      >>> import jax
      >>> h = HandParams(finger_radius=0.01)
      >>> h.finger_radius, h.n_phalanges, len(jax.tree_util.tree_leaves(h))  # 13 traced lengths
      (0.01, 4, 13)
    """

    scoop_length: float = 0.160
    """Scoop plate length along H's +x from the hinge (m)."""
    scoop_half_width: float = 0.055
    """Half the scoop width along H's y (m)."""
    scoop_thickness: float = 0.0015
    """Scoop plate thickness (m); the plate's top surface is z = 0 of H. 1.5 mm: a thin sheet
    (the simulator only; the planning model's scoop has no thickness). With 3 mm the edge met
    objects high enough to push them in 85–96 % of the Exp. 1 slides (docs/simulation.md)."""
    scoop_wedge_length: float = 0.040
    """Length of the knife-edge bevel at the scoop tip (m): 1.5 mm over 40 mm is a 2.1° ramp, so
    the contact force on an object riding onto the edge leans ≈ 2° + atan(μ) from the normal
    instead of ≈ 25° with the first release's 3 mm over 20 mm (simulator only)."""
    palm_depth: float = 0.020
    """Palm box depth behind the hinge, along −x of U (m)."""
    palm_half_width: float = 0.060
    """Half the palm width along y (m)."""
    palm_height: float = 0.100
    """Palm height along +z of U (m)."""
    finger_base_y: float = 0.050
    """|y| of the dovetail joints in U (right finger at −y, left at +y) (m)."""
    finger_base_z: float = 0.085
    """Height of the dovetail joints above the scoop in U (m)."""
    phalanx_length: float = 0.045
    """Length of each phalanx (capsule segment) (m). 4 × 45 mm = 180 mm from dovetail to tip
    (188 mm reach with the 8 mm radius), longer than the 160 mm scoop. No published dimension
    exists; the paper's statements decide it: the SSG fingers are "rather long", on wall slides
    they "collapse over the table" (a straight finger reaches past the scoop tip, down to the
    perpendicular surface) and "a longer scoop (or shorter fingers) would avoid this problem", so
    the real fingers reach beyond the scoop tip (the hand identified from Table I also has
    fingers slightly longer than its scoop). The first release's 35 mm (140 mm fingers) stopped
    20 mm short of the scoop tip, which contradicts all three statements (issue 26)."""
    finger_radius: float = 0.008
    """Capsule radius of the phalanges (m)."""
    finger_yield_depth: float = 0.003
    """How deep (m) an object point may lie inside a finger's approach sweep before it blocks the
    approach: the soft-finger feasibility rule (docs/model.md). A point met by the finger's rounded
    leading surface at depth δ (radius r) sees a contact normal inclined by φ, sin φ = 1 − δ/r,
    from the approach direction; while φ exceeds the friction angle atan μ the contact cannot hold
    the finger back, so the compliant finger (elastic flexion joints with a back-stop) slides past
    and yields instead of pushing the object. That gives δ_y = r (1 − μ/√(1 + μ²)): 3.0 mm for
    r = 8 mm and μ = 0.8 (rubber-like finger pads on plastic, cardboard or fruit skin, the
    simulator's finger friction). Exact for the fingertip, which leads the approach; conservative
    for the sides of an inclined finger (they meet points at larger φ). 0 is the rigid rule."""
    d_offset: float = 0.0
    """Where the decision variable d is measured from (m): the object centre sits at
    x = scoop_center_x + d_offset + d in H. 0 is Fig. 2's reading (d from the scoop centre);
    −0.04 with d ∈ [0, 0.12] m is the same reading with d ∈ [−40, 80] mm (``Bounds`` keep d ≥ 0).
    The planning model only; the hand's geometry does not depend on it."""
    flex_max: float = static_field(math.radians(60.0))
    """Upper limit of every flexion joint (rad); the lower limit is 0. Static: it sets the number
    of closing sweeps."""
    n_phalanges: int = static_field(4)
    """Phalanges (and flexion joints) per finger."""

    @property
    def scoop_area(self) -> Array:
        """A_tot: area of the scoop rectangle (m²).

        Example:
          >>> round(HandParams().scoop_area, 6)  # 0.160 m x 0.110 m
          0.0176
        """
        return self.scoop_length * 2.0 * self.scoop_half_width

    @property
    def scoop_center_x(self) -> Array:
        """x of the scoop centre in H (m).

        Example:
          >>> HandParams().scoop_center_x  # half the 0.160 m scoop length
          0.08
        """
        return 0.5 * self.scoop_length

    @property
    def d_origin_x(self) -> Array:
        """x in H from which d is measured (m): ``scoop_center_x + d_offset``.

        Example:
          >>> round(HandParams(d_offset=-0.04).d_origin_x, 6)  # 40 mm behind the scoop centre
          0.04
        """
        return self.scoop_center_x + self.d_offset

    @classmethod
    def identified(cls) -> "HandParams":
        """The SSG design identified from the paper's published results (not the default).

        Fitted to the paper's Table I only (per-object fo1 / fo2 means and spreads of d over 5
        GA runs and the fo2 < fo1 orderings, 11 objects) by ``benchmarks/identify_hand.py``;
        Fig. 9's statistics were held out and are the validation. :data:`IDENTIFIED_FIT` holds
        the fit's settings, its d bounds, the numbers it reached and the validation's. A short
        scoop (≈ 83 mm) and fingers only a little longer than it; d measured from 16 mm behind
        the scoop centre. Plan with ``bounds=Bounds.default().narrowed(d=IDENTIFIED_FIT
        ["d_bounds_m"])``. The default ``HandParams()`` stays the project's assumption
        (``docs/model.md``) until the physics experiments are re-run with this one.

        Example:
          >>> h = HandParams.identified()
          >>> round(h.scoop_length, 4), round(h.n_phalanges * h.phalanx_length, 4), h == HandParams()
          (0.0825, 0.0884, False)
        """
        return cls(**IDENTIFIED_FIT["hand_m"])


SCOOP_PAYLOAD_KG = 0.5
"""The scoop's payload (kg), as the paper bounds it: its heaviest object, the 510 g pasta pack,
exceeded the payload in 6 of the 16 failed grasps, and its lighter objects lie within it. Objects
heavier than this are at or beyond what the SSG lifts on its scoop (host constant, not traced)."""


IDENTIFIED_FIT = {
    "hand_m": {"scoop_length": 0.0825, "scoop_half_width": 0.0436, "phalanx_length": 0.0221,
               "finger_base_y": 0.0456, "finger_base_z": 0.0800, "d_offset": -0.0159},
    "d_bounds_m": (0.0, 0.0797),
    "fit": "Table I of Turco et al.: per object (11) the mean and sample std of d over 5 GA runs with fo1 and "
           "with fo2, and the fo2 < fo1 orderings; GII in SynGrasp mm; d read as the palm-to-object gap",
    "validation": "Fig. 9 of Turco et al. (held out): θ within ±21°, d in [0, 5] mm, ρ(θR, h), ρ(θL, h) over the "
                  "110 Experiment 1 plans",
    "fit_result": {"table1_rms_mm": 12.85, "fo2_lower_mean": "10/11", "fo2_lower_std": "10/11",
                   "fo2_mean_d_mm": 1.7, "default_table1_rms_mm": 18.25},
    "validation_result": {"theta_within_21deg": "7/110", "d_in_0_5mm": 0.309, "rho_theta_r_h": -0.64,
                          "rho_theta_l_h": 0.51, "default": {"theta_within_21deg": "8/110", "d_in_0_5mm": 0.118,
                                                             "rho_theta_r_h": -0.52, "rho_theta_l_h": 0.59}},
    "source": "benchmarks/results/identify_hand.md",
}
"""What :meth:`HandParams.identified` was fitted to and validated on (SI values, rounded to 0.1 mm).

``fit_result`` and ``validation_result`` are the numbers ``benchmarks/identify_hand.py`` measured
(512 model points; the palm-to-object gap is measured along the scoop axis from the hinge line).
The held-out Fig. 9 statistics barely move from the default's (paper: 76/110, 56.4 %, −0.82,
0.79), so the evidence does not support switching the default (see the source).

Example:
  >>> sorted(IDENTIFIED_FIT)
  ['d_bounds_m', 'fit', 'fit_result', 'hand_m', 'source', 'validation', 'validation_result']
"""


def finger_base_u(hand: HandParams) -> Array:
    """(2, 3) dovetail base positions of the right and left finger in U (m).

    Args:
      hand: the hand.

    Returns:
      (2, 3) rows [right, left] = (0, ∓finger_base_y, finger_base_z) in U (m).

    Example:
      >>> print(finger_base_u(HandParams()))
      [[ 0.    -0.05   0.085]
       [ 0.     0.05   0.085]]
    """
    y = jnp.asarray(hand.finger_base_y)
    z = jnp.asarray(hand.finger_base_z)
    zero = jnp.zeros_like(y)
    return jnp.stack([jnp.stack([zero, -y, z]), jnp.stack([zero, y, z])])


def finger_axes_u(theta: Array) -> tuple[Array, Array, Array]:
    """Axes of the two fingers' flexion planes in U.

    Args:
      theta: (2,) dovetail angles [θR, θL] (rad).

    Returns:
      ``(e_axis, e_flex, e_normal)``, each (2, 3): the straight-finger direction (U's +x), the
      flexion direction (0, −sin θ, −cos θ) and the flexion-plane normal e_axis × e_flex.

    Example:
      >>> import jax.numpy as jnp
      >>> e_axis, e_flex, e_normal = finger_axes_u(jnp.radians(jnp.array([0.0, 90.0])))
      >>> (jnp.round(e_flex, 6) + 0.0).tolist()  # θ = 0 flexes toward the scoop (−z of U)
      [[0.0, 0.0, -1.0], [0.0, -1.0, 0.0]]
    """
    theta = jnp.asarray(theta)
    s, c = jnp.sin(theta), jnp.cos(theta)
    zero, one = jnp.zeros_like(theta), jnp.ones_like(theta)
    e_axis = jnp.stack([one, zero, zero], axis=-1)
    e_flex = jnp.stack([zero, -s, -c], axis=-1)
    e_normal = jnp.cross(e_axis, e_flex)
    return e_axis, e_flex, e_normal


def finger_chain_2d(q: Array, hand: HandParams) -> Array:
    """Joint positions of one finger in its flexion plane.

    Args:
      q: (n_phalanges,) flexion angles (rad), proximal first.
      hand: the hand.

    Returns:
      (n_phalanges + 1, 2) positions (axis coordinate, flexion coordinate) of the base, every
      flexion joint and the fingertip, relative to the dovetail base (m).

    Example:
      >>> import jax.numpy as jnp
      >>> print(finger_chain_2d(jnp.zeros(4), HandParams()))  # straight: 4 phalanges of 45 mm
      [[0.    0.   ]
       [0.045 0.   ]
       [0.09  0.   ]
       [0.135 0.   ]
       [0.18  0.   ]]
    """
    # Prefix sums written out over the few phalanges (XLA:CPU runs a cumsum as a slow reduce-window).
    phi = [q[..., 0]]
    for j in range(1, q.shape[-1]):
        phi.append(phi[-1] + q[..., j])
    pos = [jnp.zeros(q.shape[:-1] + (2,), q.dtype)]
    for p in phi:
        pos.append(pos[-1] + hand.phalanx_length * jnp.stack([jnp.cos(p), jnp.sin(p)], axis=-1))
    return jnp.stack(pos, axis=-2)


def finger_points_u(theta: Array, q: Array, hand: HandParams) -> Array:
    """Joint and tip positions of both fingers in U.

    Args:
      theta: (2,) dovetail angles [θR, θL] (rad).
      q: (2, n_phalanges) flexion angles (rad).
      hand: the hand.

    Returns:
      (2, n_phalanges + 1, 3) positions in U (m); link ``j`` of finger ``f`` is the segment
      ``[out[f, j], out[f, j + 1]]`` with radius ``hand.finger_radius``.

    Example:
      >>> import jax.numpy as jnp
      >>> p = finger_points_u(jnp.zeros(2), jnp.zeros((2, 4)), HandParams())
      >>> p.shape
      (2, 5, 3)
      >>> print(p[:, -1])  # straight fingertips, 180 mm ahead of the dovetails
      [[ 0.18  -0.05   0.085]
       [ 0.18   0.05   0.085]]
    """
    e_axis, e_flex, _ = finger_axes_u(theta)
    chain = jnp.stack([finger_chain_2d(q[0], hand), finger_chain_2d(q[1], hand)])
    base = finger_base_u(hand)
    return (
        base[:, None, :]
        + chain[..., 0:1] * e_axis[:, None, :]
        + chain[..., 1:2] * e_flex[:, None, :]
    )


def R_hand_upper(alpha: Array) -> Array:
    """(3, 3) rotation taking U coordinates to H coordinates: ``p_H = R @ p_U``.

    Args:
      alpha: () inclination α of the upper hand about H's y axis (rad).

    Returns:
      (3, 3) ``R_hand_upper`` = ``rot_y(α)``.

    Example:
      >>> import jax.numpy as jnp
      >>> (jnp.round(R_hand_upper(jnp.pi / 2) @ jnp.array([0.0, 0.0, 1.0]), 6) + 0.0).tolist()
      [1.0, 0.0, 0.0]
    """
    return geometry.rot_y(alpha)


def finger_points_h(theta: Array, q: Array, alpha: Array, hand: HandParams) -> Array:
    """(2, n_phalanges + 1, 3) finger joint and tip positions in H (m); see ``finger_points_u``.

    Args:
      theta: (2,) dovetail angles [θR, θL] (rad).
      q: (2, n_phalanges) flexion angles (rad).
      alpha: () inclination α of the upper hand (rad).
      hand: the hand.

    Returns:
      (2, n_phalanges + 1, 3) base, joint and tip positions of both fingers in H (m).

    Example:
      >>> import jax.numpy as jnp
      >>> import numpy as np
      >>> p = finger_points_h(jnp.zeros(2), jnp.zeros((2, 4)), jnp.pi / 2, HandParams())
      >>> p.shape
      (2, 5, 3)
      >>> print(np.round(np.asarray(p[:, -1], np.float64), 4) + 0.0)  # α = 90°: U's +x (the straight fingers) is H's −z
      [[ 0.085 -0.05  -0.18 ]
       [ 0.085  0.05  -0.18 ]]
    """
    return finger_points_u(theta, q, hand) @ R_hand_upper(alpha).T


def scoop_corners_h(hand: HandParams) -> Array:
    """(4, 3) corners of the scoop's top rectangle in H (m), counter-clockwise seen from +z.

    Args:
      hand: the hand.

    Returns:
      (4, 3) float32 corners: hinge right, tip right, tip left, hinge left (z = 0) (m).

    Example:
      >>> print(scoop_corners_h(HandParams()))
      [[ 0.    -0.055  0.   ]
       [ 0.16  -0.055  0.   ]
       [ 0.16   0.055  0.   ]
       [ 0.     0.055  0.   ]]
    """
    L, w = hand.scoop_length, hand.scoop_half_width
    return jnp.array([[0.0, -w, 0.0], [L, -w, 0.0], [L, w, 0.0], [0.0, w, 0.0]], dtype=jnp.float32)


def palm_box_u(hand: HandParams) -> tuple[Array, Array]:
    """``(lo, hi)`` (3,) corners of the palm box in U (m); its front face is x = 0.

    Args:
      hand: the hand.

    Returns:
      ``(lo, hi)``: (3,) float32 lowest and highest corners of the axis-aligned palm box in U (m).

    Example:
      >>> lo, hi = palm_box_u(HandParams())
      >>> print(lo, hi)
      [-0.02 -0.06  0.  ] [0.   0.06 0.1 ]
    """
    lo = jnp.stack([-jnp.asarray(hand.palm_depth), -jnp.asarray(hand.palm_half_width), jnp.zeros(())])
    hi = jnp.stack([jnp.zeros(()), jnp.asarray(hand.palm_half_width), jnp.asarray(hand.palm_height)])
    return lo.astype(jnp.float32), hi.astype(jnp.float32)


def T_plane_hand(x: Array, hand: HandParams) -> Array:
    """Pose of H in the plane frame P at the pre-grasp configuration ``x``.

    Args:
      x: (5,) decision vector [θR, θL, d, γ, α] (rad, rad, m, rad, rad).
      hand: the hand.

    Returns:
      (4, 4) transform ``T_plane_hand`` (m). P's origin is the projection of the object centre
      onto the plane; H's x axis is P's x rotated by γ about P's z; the object centre projects to
      x = d_origin_x + d (= scoop_center_x + d by default) on H's x axis.

    Example:
      >>> import jax.numpy as jnp
      >>> T = T_plane_hand(jnp.array([0.0, 0.0, 0.01, 0.0, 0.0]), HandParams())
      >>> round(float(T[0, 3]), 6)  # H's origin 80 mm + 10 mm behind the object centre
      -0.09
    """
    d, gamma = x[2], x[3]
    R = geometry.rot_z(gamma)
    t = -(hand.d_origin_x + d) * R[:, 0]
    return geometry.make_transform(R, t)


# ----------------------------------------------------------------------------------------------
# Pre-closed fingers for slides with a constraint ahead of them (issue 26; docs/model.md)
# ----------------------------------------------------------------------------------------------

AHEAD_COS = math.sqrt(0.5)
"""A plane is *ahead* of the fingers when its free-side normal, in H, points back at the hand
within 45° of H's −x (``n · x̂_H < −AHEAD_COS``): a wall the slide heads into. Side walls (normal
across the slide, |n · x̂_H| ≤ sin 30° for the ±30° yaw range of constrained slides) and the
sliding plane itself (n = +z_H) are not."""

PRECLOSE_GRID_STEP = math.radians(1.0)
"""Grid step (rad) of the search for the smallest pre-closing flexion (refined by bisection)."""

PRECLOSE_BISECTIONS = 16
"""Bisection steps after the grid: the flexion is found to 1° / 2¹⁶ ≈ 0.3 µrad (< 0.1 µm at the tip)."""


def planes_ahead(normals_h: Array, active: Array | None = None) -> Array:
    """(K,) bool: which planes are ahead of the fingers (see :data:`AHEAD_COS`).

    Args:
      normals_h: (K, 3) unit free-side normals of planes in H (free where n·p ≥ c).
      active: optional (K,) bool, False for padding rows (default: rows with a non-zero normal).

    Returns:
      (K,) bool.

    Example:
      >>> import jax.numpy as jnp
      >>> n = jnp.array([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0, 0, 0]])  # ahead, side, floor, padding
      >>> planes_ahead(n).tolist()
      [True, False, False, False]
    """
    normals_h = jnp.asarray(normals_h)
    on = jnp.sum(normals_h * normals_h, axis=-1) > 0.5 if active is None else jnp.asarray(active)
    return on & (normals_h[..., 0] < -AHEAD_COS)


def constraint_reach(normals_h: Array, offsets_h: Array, active: Array | None = None) -> tuple[Array, Array]:
    """Is there a constraint ahead of the fingers, and how far ahead of the hinge is it?

    Args:
      normals_h: (K, 3) unit free-side normals of obstacle planes in H (free where n·p ≥ c);
        from a :class:`~scoopjax.model.problem.Problem` at pose x:
        ``distances.obstacles_in_hand(x, problem.obstacles_plane, hand)``.
      offsets_h: (K,) their offsets c in H (m).
      active: optional (K,) bool, False for padding rows.

    Returns:
      ``(ahead, reach)``: () bool, some plane is ahead (:func:`planes_ahead`); () the smallest
      distance (m) along H's +x from the hinge line (H's origin) to a plane ahead (∞ if none).

    Example:
      >>> import jax.numpy as jnp
      >>> ahead, reach = constraint_reach(jnp.array([[-1.0, 0, 0], [0, 0, 1.0]]), jnp.array([-0.15, -10.0]))
      >>> bool(ahead), round(float(reach), 6)  # the wall x_H ≤ 150 mm; the far floor is not ahead
      (True, 0.15)
    """
    normals_h, offsets_h = jnp.asarray(normals_h), jnp.asarray(offsets_h)
    ahead = planes_ahead(normals_h, active)
    nx = jnp.where(ahead, normals_h[..., 0], -1.0)
    reach = jnp.where(ahead, offsets_h / nx, jnp.inf)  # the point (s, 0, 0) on n·p = c
    return jnp.any(ahead), jnp.min(reach, initial=jnp.inf)


def _clearance(theta: Array, q: Array, alpha: Array, normals_h: Array, offsets_h: Array, use: Array,
               hand: HandParams) -> Array:
    """(..., 2) each finger's smallest signed distance minus the radius to the planes ``use``
    (m), at uniform flexion ``q`` (..., 2) of all its joints; ∞ with no plane."""
    qq = jnp.broadcast_to(q[..., None], q.shape + (hand.n_phalanges,)).reshape((-1, 2, hand.n_phalanges))
    pts = jax.vmap(finger_points_h, in_axes=(None, 0, None, None))(theta, qq, alpha, hand)  # (G, 2, n+1, 3)
    s = geometry.dot(pts[..., None, :], normals_h) - offsets_h  # (G, 2, n+1, K)
    s = jnp.where(use, s, jnp.inf)
    s = jnp.min(s, axis=(-1, -2), initial=jnp.inf) - hand.finger_radius  # K may be 0
    return s.reshape(q.shape)


def preclose_flexion_planes(theta: Array, alpha: Array, normals_h: Array, offsets_h: Array, hand: HandParams,
                            active: Array | None = None, gap: float | Array = 0.0) -> Array:
    """The pre-closed posture: per finger, the smallest uniform flexion that keeps it short of the
    planes ahead of it.

    Slides into a second constraint (a wall slide heading for the table, a table slide toward a
    wall, the Exp. 3 box): the paper closes the fingers "before reaching the object with the scoop
    to avoid their collapse over the table", and then "the fingers slide on the table". So each
    finger is flexed, all its joints by the same angle (the one tendon pulls them together), just
    enough that every point of it, capsule radius included, stays on the free side of every plane
    ahead (:func:`planes_ahead`) with ``gap`` to spare: its tip then rests on the constraint. The
    angle is the smallest on a :data:`PRECLOSE_GRID_STEP` grid over [0, flex_max], refined by
    bisection. 0 where the straight finger already stops short; ``flex_max`` where no flexion
    clears the planes (the caller must reject that posture, as the planning model does). Planes
    not ahead (side walls, the sliding plane) are not considered here: whether the pre-closed
    finger then meets the scoop, a side wall or the other finger is the caller's test.

    Pure JAX on one pose (NumPy inputs work too, e.g. on the simulator's host side); ``vmap`` it.

    Args:
      theta: (2,) dovetail angles [θR, θL] (rad).
      alpha: () inclination α of the upper hand (rad).
      normals_h: (K, 3) unit free-side normals of the obstacle planes in H (free where n·p ≥ c).
      offsets_h: (K,) their offsets c in H (m).
      hand: the hand.
      active: optional (K,) bool, False for padding rows (default: rows with a non-zero normal).
      gap: () clearance (m) left between the finger's surface and the planes (default 0: touching).

    Returns:
      (2,) flexion (rad) of every joint of the right and the left finger, in [0, flex_max].

    Example:
      >>> import jax.numpy as jnp
      >>> table = (jnp.array([[-1.0, 0.0, 0.0]]), jnp.array([-0.15]))  # free where x_H ≤ 150 mm
      >>> q = preclose_flexion_planes(jnp.zeros(2), 0.0, *table, HandParams())
      >>> tip_x = float(finger_points_h(jnp.zeros(2), jnp.repeat(q[:, None], 4, 1), 0.0, HandParams())[0, -1, 0])
      >>> round(tip_x + HandParams().finger_radius, 5)  # the tip's capsule end rests on the plane
      0.15
    """
    normals_h = jnp.asarray(normals_h, jnp.float32).reshape(-1, 3)
    if active is None:
        active = jnp.sum(normals_h * normals_h, axis=-1) > 0.5
    return _preclose_jit(jnp.asarray(theta, jnp.float32), jnp.asarray(alpha, jnp.float32), normals_h,
                         jnp.asarray(offsets_h, jnp.float32).reshape(-1), jnp.asarray(active, bool),
                         jnp.asarray(gap, jnp.float32), hand)


def _preclose(theta, alpha, normals_h, offsets_h, active, gap, hand: HandParams) -> Array:
    """The search of :func:`preclose_flexion_planes` (compiled once per shape when called eagerly)."""
    use = planes_ahead(normals_h, active)
    qmax = float(hand.flex_max)
    n_grid = int(math.ceil(qmax / PRECLOSE_GRID_STEP - 1e-6)) + 1
    grid = jnp.linspace(0.0, qmax, n_grid, dtype=jnp.float32)
    ok = _clearance(theta, jnp.broadcast_to(grid[:, None], (n_grid, 2)), alpha, normals_h, offsets_h, use,
                    hand) >= gap  # (G, 2)
    first = jnp.argmax(ok, axis=0)  # (2,) first grid flexion that clears (0 if none does)
    hi = grid[first]
    lo = grid[jnp.maximum(first - 1, 0)]
    def bisect(_, bracket):  # lo fails, hi clears
        lo, hi = bracket
        mid = 0.5 * (lo + hi)
        m_ok = _clearance(theta, mid[None], alpha, normals_h, offsets_h, use, hand)[0] >= gap
        return jnp.where(m_ok, lo, mid), jnp.where(m_ok, mid, hi)

    lo, hi = jax.lax.fori_loop(0, PRECLOSE_BISECTIONS, bisect, (lo, hi))  # a loop: one body to compile
    q = jnp.where(first == 0, 0.0, hi)
    return jnp.where(jnp.any(ok, axis=0), q, qmax)


_preclose_jit = jax.jit(_preclose)


def preclose_flexion(theta: Array, alpha: Array, reach: Array, hand: HandParams, gap: float | Array = 0.0) -> Array:
    """Pre-closed flexion for a constraint plane ``reach`` ahead of the hinge, perpendicular to the
    sliding plane and to H's x axis (the plane x_H = reach; see :func:`preclose_flexion_planes`).

    Args:
      theta: (2,) dovetail angles [θR, θL] (rad).
      alpha: () inclination α of the upper hand (rad).
      reach: () distance (m) along H's +x from the scoop hinge to the constraint (the wall slide's
        table, the table slide's wall).
      hand: the hand.
      gap: () clearance (m) left between the fingers and the plane (default 0).

    Returns:
      (2,) uniform flexion of every joint of the right and left finger (rad), in [0, flex_max]:
      0 when the straight finger (tip reach n·L + r = 188 mm by default) is already short of it.

    Example:
      >>> import numpy as np
      >>> h = HandParams()
      >>> [round(float(v), 4) for v in preclose_flexion(np.zeros(2), 0.0, 0.20, h)]  # 200 mm: beyond the tips
      [0.0, 0.0]
      >>> q = float(preclose_flexion(np.zeros(2), 0.0, 0.15, h)[0])
      >>> x_tip = float(finger_chain_2d(jnp.full(4, q), h)[-1, 0])  # θ = α = 0: the tip leads
      >>> round(x_tip + h.finger_radius, 5)
      0.15
    """
    reach = jnp.asarray(reach, jnp.float32)
    return preclose_flexion_planes(theta, alpha, jnp.array([[-1.0, 0.0, 0.0]], jnp.float32), -reach[None], hand,
                                   gap=gap)
