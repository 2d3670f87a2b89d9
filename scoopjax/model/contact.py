"""Closing the SSG over an object cloud and collecting the grasp's contacts (pure JAX).

The quasi-static model of ``docs/model.md``, for ONE decision vector ``x``; ``vmap`` it over a
population. The rule, stated exactly (the NumPy reference in ``tests/reference.py`` implements the
same words independently). This module is the model's exact decision layer: the distances it
compares with the finger radius, the palm and the margins are computed by
``scoopjax.model.distances``, which the smooth layer (``scoopjax.model.surrogate``) shares.

**Frames.** Object points come in the plane frame P. For ``x = [θR, θL, d, γ, α]`` the hand frame
H sits at ``T_plane_hand(x)``; the upper hand U (palm, fingers) is H pitched by α about y.

**Pre-closed fingers.** When an extra obstacle plane lies ahead of the fingers (its free-side
normal within 45° of H's −x: a wall slide's table, a table slide's wall, a box wall) and within
their reach, each finger approaches pre-closed: all its joints at the smallest uniform flexion
that keeps it :data:`PRECLOSE_GAP` short of every such plane (``hand.preclose_flexion_planes``;
:func:`preclosed_q`), as the paper closes the fingers before the scoop reaches the object so that
they slide on the perpendicular surface. Otherwise the fingers approach straight (q₀ = 0).

**Feasibility.** ``x`` is infeasible when a valid point lies strictly inside the palm box (in U),
or lies deeper than the yield depth ``hand.finger_yield_depth`` inside the region a finger sweeps
while the hand slides along H's +x to the pose: within ``finger_radius − finger_yield_depth`` of
the union of the half-strips ``{a + t (b − a) − s x̂_H : t ∈ [0, 1], s ≥ 0}`` swept by the axis
segments [a, b] (in H) of its links at q₀ (the soft-finger rule: a compliant finger only brushing
a point slides past it and yields; see ``HandParams.finger_yield_depth``). The scoop is exempt
from that rule, but neither the scoop rectangle nor the palm box may cross an extra obstacle
plane: any of their corners strictly on the obstacle's blocked side makes ``x`` infeasible too.
And the starting posture q₀ must be free: a link of it blocked by the obstacle rule of step 2
below (sliding plane, obstacle planes, palm, other finger) makes ``x`` infeasible.

**Closing.** Flexion angles ``q`` (2 fingers × n joints) start at q₀. For ``K = ceil(flex_max /
step)`` sweeps:

1. ``q_try = min(q + step, flex_max)`` for every joint not frozen.
2. *Obstacles* at ``q_try``: link j of a finger is blocked when its capsule crosses the sliding
   plane (an end point lower than the radius above z_H = 0), crosses an extra obstacle plane (an
   end point's signed distance below the radius), reaches into the palm box (one of the points at
   t = 0, ¼, ½, ¾, 1 along the link within the radius of the box; the first link only checks
   t ≥ ½, as it is mounted on the palm), or comes within two radii of a link of the other finger
   (then both links are blocked). If the highest blocked link of a finger is j, that finger's
   joints 0…j keep their previous angles and freeze; its other joints take ``q_try``.
3. *Object* at the resulting ``q``: link j touches when a valid point lies strictly inside its
   capsule (distance to the axis segment < radius). The highest touching link j of a finger
   freezes joints 0…j. A link's first touch records its contact: the touching point closest to
   its axis. Later touches of the same link add nothing.

After K sweeps every joint is frozen or at its limit. **Contacts** (fixed size ``2n + 2`` with a
mask): the finger contacts (one slot per link); one support contact (normal +z_H) on the scoop;
one palm contact at the valid point closest to the palm's front face if within ``contact_margin``.

**Support contact.** With ``config.support_footprint`` (the default), the object's hidden side is
its visible silhouette extruded onto the sliding plane, as the physics check's cloud model builds
it (``scoopjax.sim.cloud_model.extrude_to_plane``): when the lowest valid point lies within
``config.hidden_contact_tol`` of the plane (the object rests on it), the support contact is the centroid
of the projections (x_H, y_H, 0) of the valid points whose projection lies on the scoop rectangle.
Without it, it is the centroid of the valid points within ``contact_margin`` above the scoop whose
projection lies on the rectangle (the visible points only: none where the face on the plane is
hidden, as on a wall).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from scoopjax.model import distances, geometry
from scoopjax.model import hand as hand_lib
from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams
from scoopjax.types import Array, pytree_dataclass

KIND_FINGER, KIND_SUPPORT, KIND_PALM = 0, 1, 2
"""Values of :attr:`Contacts.kind`."""


@pytree_dataclass
class Contacts:
    """The contacts of one closed grasp, in the hand frame H (fixed size C = 2·n_phalanges + 2).

    Slots are fixed: finger links (right proximal→distal, then left), the support contact on the
    scoop, the palm contact; ``mask`` says which exist. Normally made by :func:`close_hand`.

    Example:
      >>> import jax.numpy as jnp
      >>> c = Contacts(points_h=jnp.zeros((10, 3)), normals_h=jnp.zeros((10, 3)).at[:, 2].set(1.0),
      ...              mask=jnp.zeros(10, bool).at[8].set(True),
      ...              kind=jnp.array([KIND_FINGER] * 8 + [KIND_SUPPORT, KIND_PALM]),
      ...              point_index=jnp.full(10, -1))
      >>> int(c.mask.sum()), int(c.kind[c.mask][0]) == KIND_SUPPORT
      (1, True)
    """

    points_h: Array
    """(C, 3) contact positions in H (m): finger slots (right links, then left), support, palm."""
    normals_h: Array
    """(C, 3) contact normals in H pointing into the object (finger: from the link axis toward
    the point; support: +z_H; palm: +x_U)."""
    mask: Array
    """(C,) bool, True where the contact exists."""
    kind: Array
    """(C,) int: 0 finger, 1 support (scoop), 2 palm."""
    point_index: Array
    """(C,) index of the object point behind each contact (−1 for the support centroid)."""


@pytree_dataclass
class Closure:
    """The result of closing the hand at one decision vector (made by :func:`close_hand`).

    Example:
      >>> import jax, jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> from scoopjax.model.config import ModelConfig
      >>> pts = jnp.zeros((32, 3)).at[:, 2].set(jnp.linspace(0.0, 0.05, 32))
      >>> close = lambda x: close_hand(x, pts, jnp.ones(32, bool), HandParams(), ModelConfig())
      >>> c = jax.eval_shape(close, jnp.zeros(5))  # shapes only, nothing compiled
      >>> c.q.shape, c.finger_touch.shape, c.contacts.points_h.shape
      ((2, 4), (2, 4), (10, 3))
    """

    q: Array
    """(2, n) final flexion angles (rad): right finger, left finger."""
    feasible: Array
    """() bool: the open hand reaches the pose without passing through the object."""
    contacts: Contacts
    """Finger, support and palm contacts."""
    finger_touch: Array
    """(2, n) bool: which links touch the object."""
    blocked: Array
    """(2, n) bool: which links were stopped by the plane, an obstacle, the palm or the other finger."""


PRECLOSE_GAP = 1e-3
"""Clearance (m) the planning model leaves between a pre-closed finger and the plane ahead
(``hand.preclose_flexion_planes``' ``gap``): the fingertips rest on the constraint, 1 mm short of
it so that float32 rounding of the same pose in two formulations never reads as a crossing."""


def preclosed_q(x: Array, obs_n_h: Array, obs_c_h: Array, obs_on: Array, hand: HandParams) -> Array:
    """(2, n) the joint angles the closing starts from: each finger's pre-closed flexion.

    0 (straight fingers) unless an obstacle plane lies ahead of the fingers within their reach
    (``hand.preclose_flexion_planes``, with :data:`PRECLOSE_GAP`).

    Args:
      x: (5,) decision vector (rad, m).
      obs_n_h, obs_c_h, obs_on: obstacle planes in H (``distances.obstacles_in_hand``).
      hand: the hand.

    Returns:
      (2, n) uniform flexion per finger (rad).

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> wall = (jnp.array([[-1.0, 0.0, 0.0]]), jnp.array([-0.15]), jnp.array([True]))  # x_H ≤ 150 mm
      >>> q = preclosed_q(jnp.zeros(5), *wall, HandParams())
      >>> q.shape, bool(q[0, 0] > 0), bool(jnp.all(q == q[0, 0]))
      ((2, 4), True, True)
    """
    q0 = hand_lib.preclose_flexion_planes(x[0:2], x[4], obs_n_h, obs_c_h, hand, active=obs_on, gap=PRECLOSE_GAP)
    return jnp.broadcast_to(q0[:, None], (2, hand.n_phalanges)).astype(jnp.float32)


def _sweep_bad(p_h, q0, x, hand: HandParams) -> Array:
    """(N,) bool: points deeper than the yield depth in a (pre-closed) finger's approach sweep."""
    j_h = hand_lib.finger_points_h(x[0:2], q0, x[4], hand)  # (2, n+1, 3)
    d2 = distances.link_sweep_sqdist(p_h, j_h[:, :-1], j_h[:, 1:])  # (2, N)
    core = jnp.maximum(hand.finger_radius - hand.finger_yield_depth, 0.0)
    return (d2[0] < core * core) | (d2[1] < core * core)


def _feasible(x, p_h, p_u, mask, hand: HandParams, obs_n_h=None, obs_c_h=None, q0=None, posture_ok=None) -> Array:
    xu, yu, zu = p_u
    lo, hi = hand_lib.palm_box_u(hand)
    in_palm = (xu > lo[0]) & (xu < hi[0]) & (yu > lo[1]) & (yu < hi[1]) & (zu > lo[2]) & (zu < hi[2])
    if q0 is None:
        q0 = jnp.zeros((2, hand.n_phalanges), jnp.float32)
    bad = in_palm | _sweep_bad(p_h, q0, x, hand)
    ok = ~jnp.any(mask & bad)
    if obs_n_h is not None:
        ok = ok & ~_hand_crosses(x, hand, obs_n_h, obs_c_h)
    if posture_ok is not None:
        ok = ok & posture_ok
    return ok


def _hand_crosses(x, hand: HandParams, obs_n_h: Array, obs_c_h: Array) -> Array:
    """() bool: a scoop or palm corner lies strictly on the blocked side of an obstacle plane (in H).

    Rows with a zero normal (padding) are ignored.
    """
    s = distances.hand_corner_obstacle_sd(x, hand, obs_n_h, obs_c_h)  # (12, K)
    on = geometry.dot(obs_n_h, obs_n_h) > 0.5
    return jnp.any((s < 0.0) & on[None, :])


def feasible(x: Array, p_h: Array, mask: Array, hand: HandParams) -> Array:
    """() bool: no valid point in the palm, none deeper than the yield depth in the straight
    fingers' approach sweep.

    Obstacle planes, the pre-closed fingers and their posture are not checked here
    (:func:`close_hand` checks them).

    Args:
      x: (5,) decision vector [θR, θL, d, γ, α] (rad, rad, m, rad, rad).
      p_h: (N, 3) object points in H (m).
      mask: (N,) bool validity of the points.
      hand: the hand.

    Returns:
      () bool, True when the open hand can reach the pose.

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> on_scoop = jnp.array([[0.08, 0.0, 0.01]])  # above the scoop, in front of the palm
      >>> in_palm = jnp.array([[-0.01, 0.0, 0.02]])  # inside the palm box
      >>> ok = lambda p: bool(feasible(jnp.zeros(5), p, jnp.ones(1, bool), HandParams()))
      >>> ok(on_scoop), ok(in_palm)
      (True, False)
      >>> brushed = jnp.array([[0.10, -0.05 + 0.006, 0.085]])  # 6 mm off the right finger's axis: brushed
      >>> deep = jnp.array([[0.10, -0.05 + 0.004, 0.085]])  # 4 mm off: deeper than 3 mm, blocks
      >>> ok(brushed), ok(deep)
      (True, False)
    """
    R = hand_lib.R_hand_upper(x[4])
    p_u = p_h @ R
    return _feasible(x, tuple(p_h.T), tuple(p_u.T), mask, hand)


def _in_slab(pa: Array, pc: Array, ph2: Array, hand: HandParams) -> Array:
    """(2, N) bool: within a finger radius of the finger's flexion plane and of the disc its links
    can reach (radius n·L about the base). Only such points can touch one of its links."""
    r = hand.finger_radius
    reach = hand.n_phalanges * hand.phalanx_length + r
    return (ph2 < r * r) & (pa * pa + pc * pc < reach * reach)


def _prefix_count(keep: Array, block: int = 32) -> Array:
    """``cumsum(keep, axis=-1)`` (int32) as two small matmuls over blocks of ``block`` entries.

    XLA:CPU runs a cumsum as a reduce-window, about 4× slower here. The counts are small
    integers, exact in float32.
    """
    n = keep.shape[-1]
    nb = -(-n // block)
    k = jnp.pad(keep.astype(jnp.float32), [(0, 0)] * (keep.ndim - 1) + [(0, nb * block - n)])
    k = k.reshape(*keep.shape[:-1], nb, block)
    exact = jax.lax.Precision.HIGHEST  # no reduced-precision passes on accelerators
    inner = jnp.matmul(k, jnp.triu(jnp.ones((block, block), jnp.float32)), precision=exact)  # within blocks
    offset = jnp.matmul(inner[..., -1], jnp.triu(jnp.ones((nb, nb), jnp.float32), 1), precision=exact)
    total = (inner + offset[..., None]).reshape(*keep.shape[:-1], nb * block)[..., :n]
    return total.astype(jnp.int32)


def _compact(keep: Array, m: int) -> tuple[Array, Array]:
    """The indices of the first ``m`` True entries of each row of ``keep`` (2, N), in order.

    Returns:
      (sel, valid), both (2, m): the indices (0 in unused slots) and which slots hold one.
    """
    pos = _prefix_count(keep) - 1
    dest = jnp.where(keep, pos, m)  # slot m and beyond: dropped
    iota = jax.lax.broadcasted_iota(jnp.int32, keep.shape, 1)
    put = lambda d, i: jnp.zeros(m, jnp.int32).at[d].set(i, mode="drop", unique_indices=True)
    sel = jax.vmap(put)(dest, iota)
    return sel, jnp.arange(m)[None, :] < jnp.sum(keep, axis=1, keepdims=True)


def slab_count(x: Array, points_plane: Array, mask: Array, hand: HandParams) -> Array:
    """() int: the most valid points that could touch one finger at ``x`` (its slab).

    A point can touch a link only within a finger radius of the finger's flexion plane and of the
    disc its links sweep, so :func:`close_hand` with ``slab_size >= slab_count(x, ...)`` gives
    exactly the result over all N points.

    Args:
      x, mask, hand: as in :func:`feasible`.
      points_plane: (N, 3) object points in P (m), not in H.

    Returns:
      () int32, the larger of the two fingers' counts.

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> far = jnp.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # a metre away: out of reach
      >>> int(slab_count(jnp.zeros(5), far, jnp.ones(2, bool), HandParams()))
      0
    """
    _, p_u = distances.hand_coords(x, (points_plane[:, 0], points_plane[:, 1], points_plane[:, 2]), hand)
    coords = distances.flexion_plane_coords(x[0:2], p_u, hand_lib.finger_base_u(hand))
    slab = mask[None, :] & _in_slab(*coords, hand)
    return jnp.max(jnp.sum(slab, axis=1)).astype(jnp.int32)


def _first_argmin(v: Array) -> Array:
    """``jnp.argmin(v, axis=-1)`` as two plain reductions (XLA:CPU's variadic arg-reduce is slow).

    The first index of the minimum, as ``argmin`` gives; ``v`` holds no NaN (±∞ is fine).
    """
    iota = jax.lax.broadcasted_iota(jnp.int32, v.shape, v.ndim - 1)
    m = jnp.min(v, axis=-1, keepdims=True)
    return jnp.min(jnp.where(v == m, iota, v.shape[-1] - 1), axis=-1)


def _any_in_capsules(a: Array, b: Array, pa: Array, pc: Array, slack: Array) -> Array:
    """(2, n) bool: some point's in-plane squared distance to link a→b is below its ``slack``.

    Args:
      a, b: (2, n, 2) link end points in each finger's flexion-plane coordinates (m).
      pa, pc: (2, 1, M) point coordinates in the same planes (m).
      slack: (2, 1, M) r² minus the point's squared offset from the plane (m²; −∞: ignore).
    """
    t = distances.seg_sqdist_2d(a, b, pa, pc) < slack
    # Halve with elementwise ORs down to 20 candidates: XLA:CPU would otherwise store the whole
    # (2, n, M) pred array and reduce it with a slow reduce-window.
    while t.shape[-1] > 20:
        h = t.shape[-1] // 2
        folded = t[..., :h] | t[..., h : 2 * h]
        t = jnp.concatenate([folded, t[..., 2 * h :]], axis=-1) if t.shape[-1] % 2 else folded
    return jnp.any(t, axis=-1)


def close_hand(
    x: Array,
    points_plane: Array,
    mask: Array,
    hand: HandParams,
    config: ModelConfig,
    obstacles: Array | None = None,
    *,
    slab_size: int | None = None,
) -> Closure:
    """Close the SSG's fingers over the object at decision vector ``x`` (rule in the module doc).

    Args:
      x: (5,) decision vector [θR, θL, d, γ, α] (rad, rad, m, rad, rad).
      points_plane: (N, 3) object points in the plane frame P (m).
      mask: (N,) bool validity of the points.
      hand: the hand.
      config: static model configuration (closing step, margins).
      obstacles: optional (K, 4) extra obstacle planes in P, rows [n_x, n_y, n_z, c] with unit n
        pointing to the free side (free where n·p ≥ c); rows with n = 0 are ignored.
      slab_size: static; close over at most this many points per finger, the first of those that
        can touch it (exact when ``slab_count(x, ...) <= slab_size``, see :func:`slab_count`).
        Default ``config.finger_points`` (None: all N).

    Returns:
      The :class:`Closure` (final joint angles, feasibility, contacts in H).

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.hand import HandParams
      >>> from scoopjax.model.config import ModelConfig
      >>> pts = jnp.zeros((32, 3)).at[:, 2].set(jnp.linspace(0.0, 0.05, 32))
      >>> c = close_hand(jnp.zeros(5), pts, jnp.ones(32, bool), HandParams(), ModelConfig())
      >>> c.q.shape
      (2, 4)
    """
    n = hand.n_phalanges
    r = hand.finger_radius
    r2 = r * r
    step = config.closing_step
    qmax = hand.flex_max
    theta, alpha = x[0:2], x[4]
    pts = (points_plane[:, 0], points_plane[:, 1], points_plane[:, 2])
    p_h, p_u = distances.hand_coords(x, pts, hand)
    R_hu = hand_lib.R_hand_upper(alpha)
    base = hand_lib.finger_base_u(hand)
    e_axis, e_flex, _ = hand_lib.finger_axes_u(theta)
    # Every point in each finger's flexion-plane coordinates: (2, N) each.
    pa_all, pc_all, ph2_all = distances.flexion_plane_coords(theta, p_u, base)
    slab = mask[None, :] & _in_slab(pa_all, pc_all, ph2_all, hand)  # only these can touch a finger
    m = config.finger_points if slab_size is None else slab_size
    if m is not None and m < slab.shape[1]:
        sel, slab = _compact(slab, m)
        # Gather the selected points from the cloud, shared by the whole population (a gather
        # from per-row arrays costs ~15× more on XLA:CPU), and redo their coordinates: the same
        # float operations on the same values as for all N.
        picked = points_plane[sel]  # (2, m, 3)
        _, p_u_sel = distances.hand_coords(x, (picked[..., 0], picked[..., 1], picked[..., 2]), hand)
        pa, pc, ph2 = distances.flexion_plane_coords(theta, p_u_sel, base)
    else:
        sel = None
        pa, pc, ph2 = pa_all, pc_all, ph2_all
    # r² minus each point's squared offset from the flexion plane: a point is inside link j's
    # capsule when its in-plane squared distance to the link is below this; −∞ off the slab.
    slack = jnp.where(slab, r2 - ph2, -jnp.inf)[:, None, :]  # (2, 1, M)
    pa, pc = pa[:, None, :], pc[:, None, :]

    lo, hi = hand_lib.palm_box_u(hand)
    t_samples, palm_sample_ok = distances.palm_samples(n)
    if obstacles is None:
        obstacles = jnp.zeros((0, 4), jnp.float32)
    obs_n_h, obs_c_h, obs_on = distances.obstacles_in_hand(x, obstacles, hand)
    chains = lambda q: distances.finger_chains(q, hand)  # (2, n+1, 2)
    joints_u = lambda chain: distances.finger_joints_u(chain, base, e_axis, e_flex)  # (2, n+1, 3)

    def blocked_links(chain: Array) -> Array:
        """The exact decision layer of the obstacle rule: a distance below the radius blocks."""
        j_u = joints_u(chain)  # (2, n+1, 3)
        j_h = geometry.rotate(R_hu, j_u)
        low = distances.link_plane_clearance(j_h) < r  # sliding plane
        s_min = distances.link_obstacle_clearance(j_h, obs_n_h, obs_c_h, obs_on)
        a, b = j_u[:, :-1], j_u[:, 1:]  # (2, n, 3)
        near = (distances.link_palm_sqdist(a, b, t_samples, lo, hi) < r2) & palm_sample_ok  # (2, n, 5)
        palm = near[..., 0] | near[..., 1] | near[..., 2] | near[..., 3] | near[..., 4]  # no tiny reduce
        hit = distances.link_link_sqdist(a, b) < (2 * r) ** 2  # (n, n): right link i vs left link j
        right, left = hit[:, 0], hit[0, :]  # any over the other finger's links, written out
        for j in range(1, n):
            right, left = right | hit[:, j], left | hit[j, :]
        other = jnp.stack([right, left])
        return low | (s_min < r) | palm | other

    def upto(flags: Array) -> Array:
        """(2, n) bool: joints at or proximal to the highest flagged link of each finger."""
        acc = [flags[:, -1]]  # a reverse running "or", written out (see hand.finger_chain_2d)
        for j in range(flags.shape[1] - 2, -1, -1):
            acc.append(acc[-1] | flags[:, j])
        return jnp.stack(acc[::-1], axis=1)

    def sweep(carry, _):
        q, frozen, found, seg, blocked = carry
        active = ~frozen & (q < qmax)
        q_try = jnp.where(active, jnp.minimum(q + step, qmax), q)
        blk = blocked_links(chains(q_try))
        stop = upto(blk)
        q_new = jnp.where(stop, q, q_try)
        chain = chains(q_new)
        a, b = chain[:, :-1], chain[:, 1:]  # (2, n, 2)
        touch = _any_in_capsules(a, b, pa, pc, slack)  # (2, n)
        new = touch & ~found
        seg = jnp.where(new[..., None], jnp.concatenate([a, b], axis=-1), seg)
        frozen = frozen | stop | upto(touch)
        return (q_new, frozen, found | touch, seg, blocked | blk), None

    q0 = preclosed_q(x, obs_n_h, obs_c_h, obs_on, hand)
    posture_ok = ~jnp.any(blocked_links(chains(q0)))  # the pre-closed (or straight) fingers collide with nothing
    zb = jnp.zeros((2, n), bool)
    init = (q0, zb, zb, jnp.zeros((2, n, 4), jnp.float32), zb)
    (q, _, found, seg, blocked), _ = jax.lax.scan(sweep, init, None, length=config.n_sweeps(qmax))

    # Each link's contact: the point closest to its axis at the sweep where it first touched.
    # The touching point lies in the slab (ph2 < r²) and every point off it is farther, so the slab
    # suffices; compaction keeps the points' order, so ties resolve as they would over all N.
    d2_at = distances.seg_sqdist_2d(seg[..., 0:2], seg[..., 2:4], pa, pc) + ph2[:, None]
    d2_at = jnp.where(slab[:, None, :], d2_at, jnp.inf)  # (2, n, M)
    cidx = _first_argmin(d2_at)
    if sel is not None:
        cidx = jnp.take_along_axis(sel, cidx, axis=1)  # (2, n)

    def cloud_in_h(idx: Array) -> Array:
        """(K, 3) the cloud's points ``idx`` in H: gathered from the shared cloud (cheap on XLA:CPU,
        unlike a gather from per-row arrays), with the same float operations as ``p_h``."""
        q = points_plane[idx]
        return jnp.stack(distances.hand_coords(x, (q[:, 0], q[:, 1], q[:, 2]), hand)[0], axis=-1)

    cp = cloud_in_h(cidx.reshape(-1))  # (2n, 3)
    j_h = geometry.rotate(R_hu, joints_u(chains(q)))
    a_h, b_h = j_h[:, :-1].reshape(-1, 3), j_h[:, 1:].reshape(-1, 3)
    _, tpar = jax.vmap(geometry.point_segment_sqdist)(cp, a_h, b_h)
    fn = geometry.normalize(cp - (a_h + tpar[:, None] * (b_h - a_h)))

    # Support contact: centroid of the footprint on the scoop, or of the visible points resting on it.
    xh, yh, zh = p_h
    over_scoop = mask & (xh >= 0.0) & (xh <= hand.scoop_length) & (jnp.abs(yh) <= hand.scoop_half_width)
    if config.support_footprint:  # the shadows on the plane (z_H = 0); zh does not depend on x
        on_scoop = over_scoop & (jnp.min(jnp.where(mask, zh, jnp.inf)) <= config.hidden_contact_tol)
    else:
        on_scoop = over_scoop & (zh <= config.contact_margin)
    w = on_scoop.astype(jnp.float32)
    cnt = jnp.maximum(w.sum(), 1.0)
    sup_z = jnp.float32(0.0) if config.support_footprint else (zh * w).sum()
    sup = jnp.stack([(xh * w).sum(), (yh * w).sum(), sup_z]) / cnt
    has_sup = w.sum() > 0

    # Palm contact: the point closest to the palm's front-face rectangle (x_U = 0).
    d2_palm = jnp.where(mask, distances.palm_face_sqdist(p_u, hand), jnp.inf)
    ipalm = _first_argmin(d2_palm)
    has_palm = d2_palm[ipalm] <= config.contact_margin**2

    points_h = jnp.concatenate([cp, sup[None], cloud_in_h(ipalm[None])], axis=0)
    normals_h = jnp.concatenate(
        [fn, jnp.array([[0.0, 0.0, 1.0]], jnp.float32), R_hu[:, 0][None]], axis=0
    )
    cmask = jnp.concatenate([found.reshape(-1), has_sup[None], has_palm[None]])
    kind = jnp.array([KIND_FINGER] * (2 * n) + [KIND_SUPPORT, KIND_PALM], jnp.int32)
    pidx = jnp.concatenate([jnp.where(found, cidx, -1).reshape(-1), jnp.array([-1], jnp.int32), ipalm[None]])
    contacts = Contacts(points_h=points_h, normals_h=normals_h, mask=cmask, kind=kind, point_index=pidx)
    return Closure(
        q=q,
        feasible=_feasible(x, p_h, p_u, mask, hand, obs_n_h, obs_c_h, q0, posture_ok),
        contacts=contacts,
        finger_touch=found,
        blocked=blocked,
    )
