"""Signed-distance kernels of the SSG model, shared by its exact and its smooth decision layer.

The model decides everything from distances: whether a point lies inside a finger link's
capsule, whether a link crosses the sliding plane, an obstacle plane, the palm or the other
finger, whether the approach sweeps through the object, which point is the palm contact. This
module computes those distances; the two decision layers turn them into decisions:

* **exact** (``scoopjax.model.contact``): a strict threshold (``distance < radius``), the
  closing rule as stated there;
* **smooth** (``scoopjax.model.surrogate``): a sigmoid of the same signed distance over a length
  temperature τ, for gradient-based refinement.

So a change to what is measured (a link's geometry, the palm samples, the flexion-plane
coordinates) is made once, here. Everything is pure JAX for one decision vector x (``vmap`` it),
in the frames of ``docs/model.md``: P (plane), H (hand, scoop on z_H = 0), U (upper hand, H pitched by
α about y), and each finger's flexion plane (coordinates along the straight finger from its
base, across it toward flexion, and the offset from the plane). Lengths in m.

**Bit-identical results.** The two layers were written separately and some of their
computations of the same quantity use different floating-point operations (a written-out dot
product against a matmul, ∞ against 1e3 as "no obstacle"). Merging those would change the
numbers by rounding (XLA:CPU contracts multiply-adds into FMAs, so even the grouping of
operations matters, and reverse mode sums a gradient's terms in the order of use), and the
redesign that introduced this module (issue 16) had to leave every result bit-identical. So the
smooth layer's traced program is exactly what it was (same StableHLO), and the exact layer's
differs only where it now runs the smooth layer's operations for the same values (the
flexion-plane coordinates: three independent elementwise operations reordered, and x_U − 0
where the base's x is 0 replaced by x_U itself). These computations stay in their layer, each
with a note saying why: the obstacle planes in H and the links' distances to them (``contact``:
:func:`obstacles_in_hand`, :func:`link_obstacle_clearance`, written out with ∞; ``surrogate``:
matmuls and 1e3), the rotation of the finger bases and joints into H (``contact``:
``geometry.rotate``; ``surrogate``: a matmul), the palm-box test of the feasibility rule
(``contact``: six strict comparisons; ``surrogate``: the box depth), the scoop-rectangle test of
the support contact (``contact``: comparisons; ``surrogate``: sigmoids of the edge distances)
and the distance between the fingers (``contact``: :func:`link_link_sqdist` on broadcast pairs;
``surrogate``: a nested ``vmap`` of the same ``geometry.segment_segment_sqdist``). The scoop and
palm corners against obstacle planes (:func:`hand_corner_obstacle_sd`) are in the exact rule
only; the surrogate has no soft version of them. Unifying any of these is a result change, for a
step of its own with a new fingerprint.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from scoopjax.model import geometry
from scoopjax.model import hand as hand_lib
from scoopjax.model.hand import HandParams
from scoopjax.types import Array

PALM_SAMPLES = (0.0, 0.25, 0.5, 0.75, 1.0)
"""Link parameters t at which a link is tested against the palm box (0: its proximal end)."""


def points_in_hand(x: Array, points_plane: Array, hand: HandParams) -> Array:
    """Object points from the plane frame P to the hand frame H at pose ``x``.

    Args:
      x: (5,) decision vector [θR, θL, d, γ, α] (rad, rad, m, rad, rad); only d and γ move H.
      points_plane: (N, 3) points in P (m).
      hand: the hand (scoop centre offset).

    Returns:
      (N, 3) the same points in H (m).

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> p_h = points_in_hand(jnp.zeros(5), jnp.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.02]]), HandParams())
      >>> [[round(float(v), 3) for v in p] for p in p_h]  # P's origin sits over the scoop centre
      [[0.08, 0.0, 0.0], [0.08, 0.0, 0.02]]
    """
    T = hand_lib.T_plane_hand(x, hand)
    return (points_plane - T[:3, 3]) @ T[:3, :3]


def hand_coords(x: Array, pts: tuple[Array, Array, Array], hand: HandParams):
    """Structure-of-arrays transform of P points to H and U: six (N,) coordinate arrays.

    Written out per coordinate because batched 3 × 3 matmuls are slow on XLA:CPU.

    Args:
      x: (5,) decision vector (rad, m); pts: (x, y, z) of the points in P, (N,) each (m);
      hand: the hand.

    Returns:
      ``((xh, yh, zh), (xu, yu, zu))``: the points in H and in U, (N,) each (m).

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> (xh, yh, zh), _ = hand_coords(jnp.zeros(5), (jnp.zeros(1), jnp.zeros(1), jnp.ones(1)), HandParams())
      >>> float(zh[0])
      1.0
    """
    px, py, pz = pts
    d, g, a = x[2], x[3], x[4]
    cg, sg = jnp.cos(g), jnp.sin(g)
    ox = px + (hand.d_origin_x + d) * cg
    oy = py + (hand.d_origin_x + d) * sg
    xh = cg * ox + sg * oy
    yh = -sg * ox + cg * oy
    zh = pz
    ca, sa = jnp.cos(a), jnp.sin(a)
    xu = ca * xh - sa * zh
    zu = sa * xh + ca * zh
    return (xh, yh, zh), (xu, yh, zu)


def flexion_plane_coords(theta: Array, p_u: tuple[Array, Array, Array], base: Array):
    """Points (U) in each finger's flexion-plane coordinates.

    Args:
      theta: (2,) dovetail angles [θR, θL] (rad).
      p_u: the points' U coordinates (x, y, z): (N,) arrays shared by both fingers, or (2, M)
        ones, row f for finger f (m).
      base: (2, 3) finger bases in U (``hand.finger_base_u``: x = 0, which the along-finger
        coordinate relies on) (m).

    Returns:
      ``(pa, pc, ph2)``, (2, N) or (2, M) each: the coordinate along the straight finger from its
      base (m), the coordinate across it toward flexion (m), and the squared offset from the
      flexion plane (m²). A link's capsule holds a point when the in-plane squared distance
      (:func:`seg_sqdist_2d`) plus ``ph2`` is below the radius squared.

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> base = hand_lib.finger_base_u(HandParams())  # a point 10 mm ahead of the right base
      >>> pa, pc, ph2 = flexion_plane_coords(jnp.zeros(2), tuple(base[0][:, None] + jnp.array([[0.01], [0], [0]])),
      ...                                    base)
      >>> [round(float(v), 6) + 0.0 for v in (pa[0, 0], pc[0, 0], ph2[0, 0])]  # + 0.0: no -0.0
      [0.01, 0.0, 0.0]
    """
    # These operations in this order are the smooth layer's, as it had them before the layers
    # shared this kernel: reverse-mode sums a gradient's terms in the order of use, so another
    # order changes the surrogate's gradients by rounding (measured). The exact layer had them
    # in another order, with pa = x_U − base_x; it has no gradient, and the values are the same.
    lift = (lambda v: v[None, :]) if p_u[0].ndim == 1 else (lambda v: v)  # (N,) → (1, N)
    st, ct = jnp.sin(theta), jnp.cos(theta)
    ry = lift(p_u[1]) - base[:, 1:2]  # (2, ·) either way
    rz = lift(p_u[2]) - base[:, 2:3]
    ph2 = (ct[:, None] * ry - st[:, None] * rz) ** 2
    pa = jnp.broadcast_to(lift(p_u[0]), ry.shape)  # the bases' x is 0
    pc = -st[:, None] * ry - ct[:, None] * rz
    return pa, pc, ph2


def seg_sqdist_2d(a: Array, b: Array, pa: Array, pc: Array) -> Array:
    """Squared 2D distances (..., M) from points (pa, pc) to segments a→b of shape (..., 2).

    The in-plane part of a point's distance to a finger link (segments in flexion-plane
    coordinates). Measured in the segment's own axes (along, across), so no per-point division
    is needed.

    Args:
      a, b: (..., 2) segment ends (m); pa, pc: (..., M) point coordinates (m), broadcastable.

    Returns:
      (..., M) squared distances (m²).

    Example:
      >>> import jax.numpy as jnp
      >>> seg_sqdist_2d(jnp.array([0.0, 0.0]), jnp.array([1.0, 0.0]), jnp.array([0.5, 2.0]),
      ...               jnp.array([1.0, 0.0])).tolist()  # points (0.5, 1) and (2, 0)
      [1.0, 1.0]
    """
    ab = b - a
    length = jnp.sqrt(ab[..., 0] ** 2 + ab[..., 1] ** 2)
    inv = 1.0 / jnp.maximum(length, 1e-12)
    ea, ec = (ab[..., 0] * inv)[..., None], (ab[..., 1] * inv)[..., None]
    wa, wc = pa - a[..., 0:1], pc - a[..., 1:2]
    along = wa * ea + wc * ec
    across = wa * ec - wc * ea
    beyond = along - jnp.clip(along, 0.0, length[..., None])
    return beyond * beyond + across * across


def link_sweep_sqdist(p_h: tuple[Array, Array, Array], a: Array, b: Array) -> Array:
    """Squared distance from points to the region a finger's links sweep on the approach.

    The hand slides along H's +x to the pose, so each link's axis segment [a, b] (in H) sweeps
    the half-strip ``{a + t (b − a) − s x̂_H : t ∈ [0, 1], s ≥ 0}``. For fixed t, with
    u = p − a − t (b − a), the best s ≥ 0 leaves d²(t) = u_y² + u_z² + max(u_x, 0)², convex and
    piecewise quadratic in t; its minimum over [0, 1] is at 0, 1, the break u_x = 0 or a
    stationary point of one of the two pieces, so the smallest of d² at those five candidates
    (clipped to [0, 1]) is exact. A straight finger's links are collinear and give the
    half-strip of the whole finger; a pre-closed finger's links each sweep their own.

    Args:
      p_h: the points' H coordinates (xh, yh, zh), (N,) each (m).
      a, b: (2, n, 3) each finger's link ends in H, proximal end first (m).

    Returns:
      (2, N) each finger's squared distance to the union of its links' half-strips (m²).

    Example:
      >>> import jax.numpy as jnp
      >>> a = jnp.array([[[0.0, 0.0, 0.1]], [[0.0, 0.0, 0.1]]])  # one vertical link per finger
      >>> b = jnp.array([[[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]]])
      >>> pts = (jnp.array([-1.0, 0.01]), jnp.array([0.0, 0.0]), jnp.array([0.05, 0.05]))
      >>> [round(float(v), 6) for v in link_sweep_sqdist(pts, a, b)[0]]  # behind: 0; 10 mm ahead
      [0.0, 0.0001]
    """
    px, py, pz = (c[None, None, :] for c in p_h)  # (1, 1, N)
    a, b = a[..., None, :], b[..., None, :]  # (2, n, 1, 3)
    dx, dy, dz = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1], b[..., 2] - a[..., 2]
    wx, wy, wz = px - a[..., 0], py - a[..., 1], pz - a[..., 2]
    safe = lambda v: jnp.where(jnp.abs(v) > 1e-12, v, 1.0)
    dd, dd_yz = dx * dx + dy * dy + dz * dz, dy * dy + dz * dz
    cands = (
        jnp.zeros_like(wx),
        jnp.ones_like(wx),
        jnp.where(jnp.abs(dx) > 1e-12, wx / safe(dx), 0.0),  # the break u_x = 0
        jnp.where(dd > 1e-12, (wx * dx + wy * dy + wz * dz) / safe(dd), 0.0),  # stationary |u|²
        jnp.where(dd_yz > 1e-12, (wy * dy + wz * dz) / safe(dd_yz), 0.0),  # stationary |u_yz|²
    )
    best = None
    for t in cands:
        t = jnp.clip(t, 0.0, 1.0)
        ux, uy, uz = wx - t * dx, wy - t * dy, wz - t * dz
        ux = jnp.maximum(ux, 0.0)
        d2 = ux * ux + uy * uy + uz * uz
        best = d2 if best is None else jnp.minimum(best, d2)
    out = best[:, 0]
    for j in range(1, best.shape[1]):  # the min over the few links, written out (no tiny reduce)
        out = jnp.minimum(out, best[:, j])
    return out


def finger_chains(q: Array, hand: HandParams) -> Array:
    """(2, n+1, 2) both fingers' joints in their flexion-plane coordinates (m).

    Args:
      q: (2, n) flexion angles (rad), rows right, left.
      hand: the hand.

    Returns:
      (2, n + 1, 2) base, joints and tip of each finger as (along, across) from its base (m).

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> finger_chains(jnp.zeros((2, 4)), HandParams())[:, -1].tolist()  # straight tips 180 mm out
      [[0.18..., 0.0], [0.18..., 0.0]]
    """
    return jax.vmap(hand_lib.finger_chain_2d, in_axes=(0, None))(q, hand)  # (2, n+1, 2)


def finger_joints_u(chain: Array, base: Array, e_axis: Array, e_flex: Array) -> Array:
    """(2, n+1, 3) the joints of :func:`finger_chains` in U (m).

    Args:
      chain: (2, n + 1, 2) flexion-plane coordinates (m).
      base: (2, 3) finger bases in U (``hand.finger_base_u``, m).
      e_axis, e_flex: (2, 3) flexion-plane axes in U (``hand.finger_axes_u``).

    Returns:
      (2, n + 1, 3) joint positions in U (m).

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> hand, theta = HandParams(), jnp.zeros(2)
      >>> e_axis, e_flex, _ = hand_lib.finger_axes_u(theta)
      >>> j = finger_joints_u(finger_chains(jnp.zeros((2, 4)), hand), hand_lib.finger_base_u(hand), e_axis, e_flex)
      >>> bool(jnp.allclose(j, hand_lib.finger_points_u(theta, jnp.zeros((2, 4)), hand)))
      True
    """
    return base[:, None, :] + chain[..., 0:1] * e_axis[:, None] + chain[..., 1:2] * e_flex[:, None]


def link_plane_clearance(j_h: Array) -> Array:
    """(2, n) each link's lowest end height above the sliding plane z_H = 0 (m).

    A link (a capsule of radius r) crosses the plane when this is below r.

    Args:
      j_h: (2, n + 1, 3) the fingers' joints in H (m).

    Returns:
      (2, n) the lower of each link's two end heights (m).

    Example:
      >>> import jax.numpy as jnp
      >>> j = jnp.zeros((2, 3, 3)).at[..., 2].set(jnp.array([0.03, 0.02, 0.005]))
      >>> link_plane_clearance(j)[0].tolist()
      [0.019999..., 0.004999...]
    """
    z = j_h[..., 2]
    return jnp.minimum(z[:, :-1], z[:, 1:])


def palm_samples(n: int) -> tuple[Array, Array]:
    """The link parameters tested against the palm box and which of them count.

    Args:
      n: static number of links per finger.

    Returns:
      ``(t, ok)``: (5,) float32 :data:`PALM_SAMPLES` and an (n, 5) bool mask; the first link is
      mounted on the palm, so only its samples at t ≥ ½ count.

    Example:
      >>> t, ok = palm_samples(4)
      >>> t.tolist(), ok[0].tolist(), bool(ok[1:].all())
      ([0.0, 0.25, 0.5, 0.75, 1.0], [False, False, True, True, True], True)
    """
    t_samples = jnp.array(PALM_SAMPLES, jnp.float32)
    return t_samples, jnp.ones((n, 5), bool).at[0].set(t_samples >= 0.5)


def link_palm_sqdist(a: Array, b: Array, t_samples: Array, lo: Array, hi: Array) -> Array:
    """(2, n, 5) squared distances from sample points along each link to the palm box (m²).

    Args:
      a, b: (2, n, 3) links' proximal and distal ends in U (m).
      t_samples: (5,) link parameters (:func:`palm_samples`).
      lo, hi: (3,) palm box corners in U (``hand.palm_box_u``, m).

    Returns:
      (2, n, 5) squared distances (m²), 0 inside the box.

    Example:
      >>> import jax.numpy as jnp
      >>> a, b = jnp.zeros((2, 1, 3)).at[..., 0].set(0.01), jnp.zeros((2, 1, 3)).at[..., 0].set(0.03)
      >>> d2 = link_palm_sqdist(a, b, palm_samples(1)[0], jnp.array([-0.02, -0.06, 0.0]), jnp.array([0.0, 0.06, 0.1]))
      >>> [round(float(v), 8) for v in d2[0, 0]]  # 10 to 30 mm in front of the palm's face
      [0.0001, 0.000225, 0.0004, 0.000625, 0.0009]
    """
    samp = a[:, :, None, :] + t_samples[None, None, :, None] * (b - a)[:, :, None, :]
    return geometry.point_box_sqdist(samp, lo, hi)


def link_link_sqdist(a: Array, b: Array) -> Array:
    """(n, n) squared distances between the right finger's links (rows) and the left's (columns).

    Every quantity is formed at the pair shape (n, n, 3), so XLA fuses the whole computation.

    Args:
      a, b: (2, n, 3) links' ends (any one frame, m), rows right, left.

    Returns:
      (n, n) squared axis-segment distances (m²); two links collide below (2 r)².

    Example:
      >>> import jax.numpy as jnp
      >>> a = jnp.array([[[0.0, -0.01, 0.0]], [[0.0, 0.01, 0.0]]])
      >>> [round(float(v), 6) for v in link_link_sqdist(a, a.at[..., 0].set(0.1)).ravel()]  # 20 mm apart
      [0.0004]
    """
    n = a.shape[1]
    pair = lambda v, f, ax: jnp.broadcast_to(jnp.expand_dims(v[f], ax), (n, n, 3))
    return geometry.segment_segment_sqdist(pair(a, 0, 1), pair(b, 0, 1), pair(a, 1, 0), pair(b, 1, 0))


def palm_face_sqdist(p_u: tuple[Array, Array, Array], hand: HandParams) -> Array:
    """(N,) squared distances from points to the palm's front-face rectangle (x_U = 0) (m²).

    Args:
      p_u: the points' U coordinates (xu, yu, zu), (N,) each (m).
      hand: the hand (palm size).

    Returns:
      (N,) squared distances (m²); the palm contact is the closest valid point within the
      contact margin.

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> d2 = palm_face_sqdist((jnp.array([0.01, 0.0]), jnp.zeros(2), jnp.array([0.05, -0.02])), HandParams())
      >>> [round(float(v), 6) for v in d2]  # 10 mm in front of the face; 20 mm below its edge
      [0.0001, 0.0004]
    """
    xu, yu, zu = p_u
    ey = jnp.maximum(jnp.abs(yu) - hand.palm_half_width, 0.0)
    ez = jnp.maximum(jnp.maximum(-zu, zu - hand.palm_height), 0.0)
    return xu**2 + ey**2 + ez**2


def obstacles_in_hand(x: Array, obstacles: Array, hand: HandParams) -> tuple[Array, Array, Array]:
    """Obstacle planes from P to H at pose ``x``, written out (the exact layer's formulation).

    Args:
      x: (5,) decision vector (rad, m); only d and γ move H.
      obstacles: (K, 4) planes in P, rows [n_x, n_y, n_z, c] with unit n pointing to the free
        side (free where n·p ≥ c); rows with n = 0 are padding.
      hand: the hand.

    Returns:
      ``(n_h, c_h, on)``: (K, 3) normals and (K,) offsets in H (m), and (K,) bool, the rows that
      are planes (not padding).

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> n_h, c_h, on = obstacles_in_hand(jnp.zeros(5), jnp.array([[1.0, 0, 0, 0.0], [0, 0, 0, 0]]), HandParams())
      >>> n_h[0].tolist(), round(float(c_h[0]), 6), on.tolist()  # H's origin is 80 mm behind P's
      ([1.0, 0.0, 0.0], 0.08, [True, False])
    """
    T_ph = hand_lib.T_plane_hand(x, hand)
    obs_n_h = geometry.rotate(T_ph[:3, :3].T, obstacles[:, :3])  # normals in H
    obs_c_h = obstacles[:, 3] - geometry.dot(obstacles[:, :3], T_ph[:3, 3])
    obs_on = geometry.dot(obstacles[:, :3], obstacles[:, :3]) > 0.5
    return obs_n_h, obs_c_h, obs_on


def link_obstacle_clearance(j_h: Array, obs_n_h: Array, obs_c_h: Array, obs_on: Array) -> Array:
    """(2, n) each link's lowest signed end distance over the obstacle planes (m; ∞ with none).

    The exact layer's formulation (written-out dot products, ∞ for padding rows); a link crosses
    an obstacle plane when this is below the radius.

    Args:
      j_h: (2, n + 1, 3) the fingers' joints in H (m).
      obs_n_h, obs_c_h, obs_on: the planes in H (:func:`obstacles_in_hand`).

    Returns:
      (2, n) the minimum over planes and over each link's two ends (m).

    Example:
      >>> import jax.numpy as jnp
      >>> j = jnp.zeros((2, 3, 3)).at[..., 0].set(jnp.array([0.0, 0.02, 0.05]))
      >>> wall = (jnp.array([[-1.0, 0.0, 0.0]]), jnp.array([-0.06]), jnp.array([True]))  # free where x ≤ 60 mm
      >>> [round(float(v), 6) for v in link_obstacle_clearance(j, *wall)[0]]
      [0.04, 0.01]
    """
    s = geometry.dot(j_h[..., None, :], obs_n_h) - obs_c_h  # (2, n+1, K)
    s = jnp.where(obs_on, s, jnp.inf)
    s = jnp.minimum(s[:, :-1], s[:, 1:])  # (2, n, K)
    s_min = jnp.full(s.shape[:-1], jnp.inf, s.dtype)
    for k in range(s.shape[-1]):  # the min over the few planes, written out (no tiny reduce)
        s_min = jnp.minimum(s_min, s[..., k])
    return s_min


def hand_corner_obstacle_sd(x: Array, hand: HandParams, obs_n_h: Array, obs_c_h: Array) -> Array:
    """(12, K) signed distances of the scoop's 4 and the palm box's 8 corners to obstacle planes.

    Args:
      x: (5,) decision vector (only α is used, rad).
      hand: the hand.
      obs_n_h, obs_c_h: (K, 3) normals and (K,) offsets of the planes in H (:func:`obstacles_in_hand`).

    Returns:
      (12, K) ``n·p − c`` (m): negative on a plane's blocked side.

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> s = hand_corner_obstacle_sd(jnp.zeros(5), HandParams(), jnp.array([[0.0, 0.0, 1.0]]), jnp.array([0.0]))
      >>> s.shape, float(s.min())  # the table z_H = 0: the scoop lies on it, nothing below
      ((12, 1), 0.0)
    """
    lo, hi = hand_lib.palm_box_u(hand)
    corners_u = jnp.stack(
        [jnp.stack([a, b, c]) for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])]
    )
    corners = jnp.concatenate(
        [hand_lib.scoop_corners_h(hand), geometry.rotate(hand_lib.R_hand_upper(x[4]), corners_u)]
    )
    return geometry.dot(corners[:, None, :], obs_n_h[None]) - obs_c_h  # (12, K)
