"""A smooth surrogate of fo1/fo2: the model of ``contact``/``objective`` with its hard decisions
relaxed by a temperature, for gradient-based refinement (pure JAX, one x; ``vmap`` it).

Every hard decision of the exact model (``contact`` module docstring) becomes a sigmoid of a
signed distance over a length temperature τ (m), so that each one tends to its exact
counterpart as τ → 0. This is the model's smooth decision layer: the distances come from
``scoopjax.model.distances``, shared with the exact layer (``contact``); the few computations the
two layers still do each their own way (kept so that results stay bit-identical) are listed
there.

* **contact**: link j touches with weight ``t_j = σ((r − d_j)/τ)``, d_j the distance of the closest
  valid point to the link's axis segment; its contact point is the soft-argmin point (softmax of
  −d²/(2rτ)) at the sweep of first touch, weighted by the first-touch increment ``t_j (1 − found_j)``;
* **obstacles**: plane, extra planes, palm and the other finger give ``σ((r − s)/τ)`` (``2r`` between
  fingers), combined by a soft or;
* **freezing**: the closing is a ``lax.scan`` over the same sweeps in which each joint's advance is
  multiplied by a soft "not yet frozen" factor ``alive``; a soft ``upto`` (a reverse cumulative
  product of ``1 − flag``) freezes the joints proximal to a blocked or touching link;
* **feasibility**: ``Π_i (1 − σ(depth_i/τ))`` over the valid points (palm depth, and the depth
  of the point inside the (pre-closed) fingers' approach sweep beyond the yield depth),
  accumulated in log space, times the soft posture test of the pre-closed fingers (the obstacle
  rule at q₀; hard against the planes ahead, which the pre-closing clears by construction);
* **pre-closing**: the exact layer's q₀ (``contact.preclosed_q``), a piecewise-constant function
  of x whose gradient is taken as 0;
* **support / palm contacts**: sigmoid weights of the margin tests, soft centroid / soft-argmin;
* **area**: raster cells of the (exact, x-independent) footprint weighted by the product of
  sigmoids of their signed distances to the four scoop-rectangle edges;
* **GII**: σmin/σmax from an SVD with a custom JVP ``dσ_i = u_iᵀ dG v_i`` (defined at repeated and
  zero singular values), a guarded division, and a soft rank gate ``σ((GII − RANK_TOL)/τ_g)``
  standing for the exact ``σmin > RANK_TOL σmax`` test;
* **fitness**: ``F · gate · GII`` (fo1) or ``F · gate · (GII + A/A_tot)`` (fo2), with
  ``F = feasible · (1 − Π_j (1 − found_j))`` the soft "a finger touches and the pose is feasible".

Finger contact normals are not needed by hard-finger GII and are returned as zeros.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from scoopjax.model import contact, distances, geometry, objective, quality
from scoopjax.model import hand as hand_lib
from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams
from scoopjax.model.objective import Footprint, Objective, parse_objective
from scoopjax.types import Array, pytree_dataclass

_BIG_SQ = 1.0
"""Squared distance (m²) given to masked points: far beyond any capsule or margin."""
_SQRT_FLOOR = 1e-14
"""Floor (m²) under squared distances before sqrt, so gradients stay finite at 0."""


@pytree_dataclass
class Temperature:
    """Temperatures of the surrogate (traced: changing them never recompiles).

    Example:
      >>> import jax.numpy as jnp
      >>> t = Temperature(length=jnp.asarray(1e-3), gii=jnp.asarray(1e-4))
      >>> round(float(t.length), 6), round(float(t.gii), 6)
      (0.001, 0.0001)
    """

    length: Array
    """() length temperature τ (m) of every distance sigmoid; the exact model is τ → 0."""
    gii: Array
    """() temperature of the soft rank gate on GII (GII units, dimensionless)."""


def temperature(length: float | Array = 2e-3, gii: float | Array = 1e-3) -> Temperature:
    """A :class:`Temperature` from a length τ (m) and a rank-gate temperature (GII units).

    Args:
      length: () length temperature τ (m) of the distance sigmoids.
      gii: () temperature of the soft rank gate (GII units, dimensionless).

    Returns:
      The :class:`Temperature`, float32 leaves.

    Example:
      >>> t = temperature(length=5e-4)
      >>> t.length.dtype, round(float(t.length), 6), round(float(t.gii), 6)  # gii: the default
      (dtype('float32'), 0.0005, 0.001)
    """
    return Temperature(length=jnp.asarray(length, jnp.float32), gii=jnp.asarray(gii, jnp.float32))


@pytree_dataclass
class SoftEvaluation:
    """What :func:`surrogate_one` computes for one x (all smooth in x).

    Example:
      >>> import jax.numpy as jnp
      >>> z = jnp.zeros(())
      >>> ev = SoftEvaluation(fitness=z + 0.5, gii=z + 0.2, area_ratio=z + 0.3, feasible=z + 1.0,
      ...                     finger_touch=jnp.zeros((2, 4)), q=jnp.zeros((2, 4)))
      >>> float(ev.fitness), ev.q.shape
      (0.5, (2, 4))
    """

    fitness: Array
    """() soft fo1 or fo2."""
    gii: Array
    """() soft GII (gated by feasibility, any-finger and rank)."""
    area_ratio: Array
    """() soft A_scoop / A_tot."""
    feasible: Array
    """() soft feasibility in [0, 1]."""
    finger_touch: Array
    """(2, n) soft touch weights of the links in [0, 1]."""
    q: Array
    """(2, n) final soft flexion angles (rad)."""


def _sig(z: Array) -> Array:
    return jax.nn.sigmoid(z)


def _sqrt(d2: Array) -> Array:
    """Gradient-safe sqrt of a squared distance (floored at ``_SQRT_FLOOR``)."""
    return jnp.sqrt(jnp.maximum(d2, _SQRT_FLOOR))


def _soft_upto(flags: Array) -> Array:
    """(2, n) soft "joint i is at or proximal to a flagged link": 1 − Π_{j ≥ i} (1 − f_j)."""
    return 1.0 - jnp.cumprod((1.0 - flags)[:, ::-1], axis=1)[:, ::-1]


@jax.custom_jvp
def singular_values_safe(G: Array) -> Array:
    """(6,) singular values of a (6, m ≥ 6) matrix, descending, with a JVP defined everywhere.

    The tangent is ``dσ_i = u_iᵀ dG v_i`` (first-order perturbation of a singular value); it never
    divides by singular-value gaps, so it is finite at repeated and zero singular values.

    Args:
      G: (6, m) matrix, m ≥ 6 (a grasp matrix, any length unit).

    Returns:
      (6,) singular values in descending order (units of ``G``).

    Example:
      >>> import jax, jax.numpy as jnp
      >>> G = jnp.diag(jnp.arange(1.0, 7.0))
      >>> s, ds = jax.jvp(singular_values_safe, (G,), (jnp.eye(6),))  # dG = I raises every σ by 1
      >>> s.tolist(), ds.tolist()
      ([6.0, 5.0, 4.0, 3.0, 2.0, 1.0], [1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
      >>> bool(jnp.isfinite(jax.jacfwd(singular_values_safe)(jnp.eye(6))).all())  # all σ equal
      True
    """
    return quality.singular_values(G)


@singular_values_safe.defjvp
def _singular_values_safe_jvp(primals, tangents):
    (G,), (dG,) = primals, tangents
    U, s, Vt = quality.svd(G)  # plain-JAX Jacobi: no LAPACK call, safe on several CPU devices
    ds = jnp.einsum("ki,kl,il->i", U, dG, Vt)
    return s, ds


def gii_safe(G: Array) -> Array:
    """() σmin(G)/σmax(G) of a (6, m) grasp matrix, differentiable and NaN-free everywhere.

    Unlike ``quality.gii`` there is no hard rank test (the surrogate gates it softly); zero
    matrices give 0.

    Example:
      >>> import jax, jax.numpy as jnp
      >>> G = jnp.concatenate([jnp.eye(6), jnp.zeros((6, 3))], axis=1)  # all σ equal
      >>> float(gii_safe(G)), bool(jnp.all(jnp.isfinite(jax.grad(gii_safe)(G))))
      (1.0, True)
    """
    m = G.shape[-1]
    if m < 6:
        G = jnp.concatenate([G, jnp.zeros((6, 6 - m), G.dtype)], axis=1)
    s = singular_values_safe(G)
    smax, smin = s[0], jnp.maximum(s[-1], 0.0)
    ok = smax > 1e-12
    return jnp.where(ok, smin / jnp.where(ok, smax, 1.0), 0.0)


def soft_area_ratio(x: Array, fp: Footprint, hand: HandParams, tau: Array) -> Array:
    """() smooth A_scoop/A_tot: footprint cells weighted by soft ramps of their rectangle distances.

    Args:
      x: (5,) decision vector (rad, m).
      fp: the exact footprint raster in P (see ``objective.footprint``).
      hand: the hand (scoop size).
      tau: () length temperature (m); τ → 0 gives ``objective.area_ratio``.

    Returns:
      () soft fraction of the scoop area the footprint covers, in [0, 1].

    Example:
      >>> import jax.numpy as jnp
      >>> from scoopjax.model.objective import Footprint
      >>> fp = Footprint(occupancy=jnp.ones((40, 40)), origin=jnp.array([-0.02, -0.02]),
      ...                cell=jnp.asarray(1e-3), closing_radius=jnp.asarray(2e-3))  # a 40 mm square
      >>> ratio = lambda d: float(soft_area_ratio(jnp.array([0.0, 0.0, d, 0.0, 0.0]), fp,
      ...                                         HandParams(), jnp.asarray(1e-4)))
      >>> round(ratio(0.0), 4), round(ratio(0.08), 4)  # 1600 of 17600 mm²; then half past the tip
      (0.0909, 0.0455)
    """
    u, v, wc = objective.scoop_cell_coords(x, fp, hand)
    hw = hand.scoop_half_width
    # The exact term's per-edge ramp clip(½ + s / wc, 0, 1) is a difference of two ReLUs; with
    # softplus of temperature τ in their place it is smooth and tends to the ramp as τ → 0.
    sp = lambda z: tau * jax.nn.softplus(z / tau)
    ramp = lambda s_: (sp(s_ + 0.5 * wc) - sp(s_ - 0.5 * wc)) / wc
    w = ramp(u) * ramp(hand.scoop_length - u) * ramp(hw - v) * ramp(hw + v)
    return jnp.sum(w * fp.occupancy) * fp.cell**2 / hand.scoop_area


def _soft_feasible(x, p_h, p_u, mask, hand: HandParams, tau: Array, q0: Array | None = None) -> Array:
    """() soft version of ``contact``'s feasibility: Π over valid points of (1 − soft violation).

    The palm term uses the box depth (the exact layer tests the six faces with strict
    comparisons: the same decision, other operations, so they are not shared). The sweep term is
    the soft-finger rule: σ of the point's distance to the (pre-closed, ``q0``) fingers' swept
    links minus (radius − yield depth), as the exact layer. Unlike the exact rule, the scoop and
    palm corners are not tested against obstacle planes here (a known difference between the
    layers, left as it is so that results stay bit-identical); the pre-closed posture's own test
    is in :func:`soft_close`.
    """
    xu, yu, zu = p_u
    lo, hi = hand_lib.palm_box_u(hand)
    depth = jnp.minimum(
        jnp.minimum(jnp.minimum(xu - lo[0], hi[0] - xu), jnp.minimum(yu - lo[1], hi[1] - yu)),
        jnp.minimum(zu - lo[2], hi[2] - zu),
    )
    log_ok = jax.nn.log_sigmoid(-depth / tau)
    if q0 is None:
        q0 = jnp.zeros((2, hand.n_phalanges), jnp.float32)
    # A matmul for the joints in H, where the exact layer uses the same function (hand.finger_points_h).
    j_h = hand_lib.finger_points_h(x[0:2], q0, x[4], hand)
    core = jnp.maximum(hand.finger_radius - hand.finger_yield_depth, 0.0)
    d2 = distances.link_sweep_sqdist(p_h, j_h[:, :-1], j_h[:, 1:])  # (2, N)
    for f in range(2):
        log_ok = log_ok + jax.nn.log_sigmoid(-(core - _sqrt(d2[f])) / tau)
    return jnp.exp(jnp.sum(jnp.where(mask, log_ok, 0.0)))


def _softargmin_weights(d2: Array, scale: Array) -> Array:
    """Softmax of −d²/scale over the last axis (shifted by the min for stability)."""
    z = -(d2 - jnp.min(d2, axis=-1, keepdims=True)) / scale
    return jax.nn.softmax(z, axis=-1)


@pytree_dataclass
class SoftClosure:
    """The soft closing of one grasp (contacts in H, fixed size C = 2n + 2 with soft weights).

    Built by :func:`soft_close`.

    Example:
      >>> import jax.numpy as jnp
      >>> c = SoftClosure(q=jnp.zeros((2, 4)), feasible=jnp.ones(()), points_h=jnp.zeros((10, 3)),
      ...                 weights=jnp.zeros(10), finger_touch=jnp.zeros((2, 4)))
      >>> c.points_h.shape, float(c.feasible)
      ((10, 3), 1.0)
    """

    q: Array
    """(2, n) final flexion angles (rad)."""
    feasible: Array
    """() soft feasibility in [0, 1]."""
    points_h: Array
    """(C, 3) soft contact positions in H (m): finger slots, support, palm."""
    weights: Array
    """(C,) soft contact existence in [0, 1] (the exact mask as τ → 0)."""
    finger_touch: Array
    """(2, n) soft touch weights."""


def soft_close(
    x: Array,
    points_plane: Array,
    mask: Array,
    hand: HandParams,
    config: ModelConfig,
    tau: Array,
    obstacles: Array | None = None,
    n_near: int | None = None,
) -> SoftClosure:
    """Differentiable closing of the SSG (the rule of ``contact``, relaxed by τ; see module doc).

    Args:
      x: (5,) decision vector [θR, θL, d, γ, α] (rad, rad, m, rad, rad).
      points_plane: (N, 3) object points in the plane frame P (m).
      mask: (N,) bool validity.
      hand: the hand.
      config: static model configuration (closing step, margins); ``finger_points`` is ignored
        (every point is used).
      tau: () length temperature (m).
      obstacles: optional (K, 4) obstacle planes in P (see ``contact.close_hand``).
      n_near: static; if set, each finger only sees the ``n_near`` valid points nearest its
        flexion plane (a speed-up: points farther than a few τ beyond the radius add ~0).

    Returns:
      The :class:`SoftClosure`.

    Example:
      >>> import jax, jax.numpy as jnp, numpy as np
      >>> g = np.linspace(-0.02, 0.02, 4)  # a 40 mm cube of 64 points at P's origin
      >>> box = jnp.asarray(np.stack(np.meshgrid(g, g, g + 0.02), -1).reshape(-1, 3), jnp.float32)
      >>> cfg, x = ModelConfig(n_points=64), jnp.array([-0.5236, 0.5236, 0.04, 0.0, 0.0])  # θ ∓30°, d 40 mm
      >>> c = jax.jit(lambda x: soft_close(x, box, jnp.ones(64, bool), HandParams(), cfg, 2e-3))(x)
      >>> (c.weights > 0.5).tolist()  # links 3-4 of both fingers and the scoop touch, not the palm
      [False, False, True, True, False, False, True, True, True, False]
      >>> c.points_h.shape, bool(c.feasible > 0.99)
      ((10, 3), True)
    """
    n = hand.n_phalanges
    r = hand.finger_radius
    step = config.closing_step
    qmax = hand.flex_max
    theta, alpha = x[0:2], x[4]
    pts = (points_plane[:, 0], points_plane[:, 1], points_plane[:, 2])
    p_h, p_u = distances.hand_coords(x, pts, hand)
    P_h = jnp.stack(p_h, axis=-1)  # (N, 3)
    R_hu = hand_lib.R_hand_upper(alpha)
    base = hand_lib.finger_base_u(hand)
    e_axis, e_flex, _ = hand_lib.finger_axes_u(theta)
    pa, pc, ph2 = distances.flexion_plane_coords(theta, p_u, base)  # (2, N) each
    fmask = jnp.broadcast_to(mask[None, :], ph2.shape)
    P_f = jnp.broadcast_to(P_h[None], (2,) + P_h.shape)  # (2, N, 3)
    if n_near is not None and n_near < ph2.shape[1]:
        _, sel = jax.lax.top_k(-jnp.where(fmask, ph2, _BIG_SQ), n_near)
        take = lambda a_: jnp.take_along_axis(a_, sel, axis=1)
        pa, pc, ph2, fmask = take(pa), take(pc), take(ph2), take(fmask)
        P_f = jnp.take_along_axis(P_f, sel[..., None], axis=1)
    pa, pc, ph2 = pa[:, None, :], pc[:, None, :], ph2[:, None, :]

    lo, hi = hand_lib.palm_box_u(hand)
    t_samples, palm_sample_ok = distances.palm_samples(n)
    if obstacles is None:
        obstacles = jnp.zeros((0, 4), jnp.float32)
    # The obstacle planes in H and the links' distances to them by matmuls, 1e3 for "no plane"
    # (finite, so that gradients stay finite); the exact layer writes them out with ∞
    # (distances.obstacles_in_hand, link_obstacle_clearance). Not shared: the two round
    # differently (see the distances module doc).
    T_ph = hand_lib.T_plane_hand(x, hand)
    obs_n_h = obstacles[:, :3] @ T_ph[:3, :3]
    obs_c_h = obstacles[:, 3] - obstacles[:, :3] @ T_ph[:3, 3]
    obs_on = jnp.sum(obstacles[:, :3] ** 2, -1) > 0.5

    chains = lambda q: distances.finger_chains(q, hand)
    joints_u = lambda chain: distances.finger_joints_u(chain, base, e_axis, e_flex)

    def soft_blocked(chain: Array, planes_on: Array | None = None) -> Array:
        """The smooth decision layer of the obstacle rule: σ((radius − distance)/τ), soft or."""
        j_u = joints_u(chain)
        j_h = j_u @ R_hu.T  # a matmul (the exact layer: geometry.rotate; they round differently)
        b_low = _sig((r - distances.link_plane_clearance(j_h)) / tau)
        s = j_h @ obs_n_h.T - obs_c_h
        s = jnp.where(obs_on if planes_on is None else planes_on, s, 1e3)
        s_min = jnp.min(jnp.minimum(s[:, :-1], s[:, 1:]), axis=-1, initial=1e3)
        b_obs = _sig((r - s_min) / tau)
        a, b = j_u[:, :-1], j_u[:, 1:]
        d_box = _sqrt(distances.link_palm_sqdist(a, b, t_samples, lo, hi))
        b_palm = jnp.max(jnp.where(palm_sample_ok, _sig((r - d_box) / tau), 0.0), axis=-1)
        # The fingers' distance by a nested vmap (the exact layer: distances.link_link_sqdist on
        # broadcast pairs, the same values in another program; kept, see the distances module doc).
        seg_d2 = jax.vmap(
            lambda p1, q1: jax.vmap(lambda p2, q2: geometry.segment_segment_sqdist(p1, q1, p2, q2))(
                a[1], b[1]
            )
        )(a[0], b[0])
        hit = _sig((2 * r - _sqrt(seg_d2)) / tau)
        b_other = jnp.stack([jnp.max(hit, axis=1), jnp.max(hit, axis=0)])
        return 1.0 - (1.0 - b_low) * (1.0 - b_obs) * (1.0 - b_palm) * (1.0 - b_other)

    scale = 2.0 * r * tau

    def sweep(carry, _):
        q, alive, found, cp_acc = carry
        q_try = jnp.minimum(q + step * alive, qmax)
        stop = _soft_upto(soft_blocked(chains(q_try)))
        q_new = q + (1.0 - stop) * (q_try - q)
        chain = chains(q_new)
        a, b = chain[:, :-1], chain[:, 1:]
        d2 = distances.seg_sqdist_2d(a, b, pa, pc) + ph2  # (2, n, N)
        d2 = jnp.where(fmask[:, None, :], d2, _BIG_SQ)
        touch = _sig((r - _sqrt(jnp.min(d2, axis=-1))) / tau)
        w = _softargmin_weights(d2, scale)
        p_near = jnp.einsum("fjn,fnc->fjc", w, P_f)
        new = touch * (1.0 - found)
        cp_acc = cp_acc + new[..., None] * p_near
        found = found + new
        alive = alive * (1.0 - stop) * (1.0 - _soft_upto(touch))
        return (q_new, alive, found, cp_acc), None

    # The pre-closed start (the exact layer's: a hard function of x, constant for the gradient)
    # and its posture test: soft against the sliding plane, the planes not ahead, the palm and the
    # other finger; hard against the planes ahead, which the pre-closing clears by PRECLOSE_GAP by
    # construction (a soft test would read that 1 mm gap as half-blocked at τ = 2 mm).
    on_x = jnp.sum(obstacles[:, :3] ** 2, -1) > 0.5
    n_x, c_x, _ = distances.obstacles_in_hand(x, obstacles, hand)
    q0 = contact.preclosed_q(x, n_x, c_x, on_x, hand)
    ahead = hand_lib.planes_ahead(n_x, on_x)
    j0 = distances.finger_joints_u(chains(q0), base, e_axis, e_flex) @ R_hu.T
    cleared = jnp.all(jnp.where(ahead, (j0[..., None, :] * n_x).sum(-1) - c_x, jnp.inf) >= r)
    posture = cleared * jnp.prod(1.0 - soft_blocked(chains(q0), obs_on & ~ahead))
    z2 = jnp.zeros((2, n), jnp.float32)
    init = (q0, jnp.ones((2, n), jnp.float32), z2, jnp.zeros((2, n, 3), jnp.float32))
    (q, _, found, cp_acc), _ = jax.lax.scan(sweep, init, None, length=config.n_sweeps(qmax))
    cp = cp_acc / jnp.where(found > 1e-9, found, 1.0)[..., None]

    xh, yh, zh = p_h
    m = config.contact_margin
    over = mask * _sig(xh / tau) * _sig((hand.scoop_length - xh) / tau) * _sig((hand.scoop_half_width - jnp.abs(yh)) / tau)
    if config.support_footprint:  # the footprint's projections (the exact layer's rule)
        zmin = jnp.min(jnp.where(mask > 0, zh, jnp.inf))
        w_sup = over * _sig((config.hidden_contact_tol - zmin) / tau)
        P_sup = P_h * jnp.array([1.0, 1.0, 0.0], jnp.float32)
    else:
        w_sup = over * _sig((m - zh) / tau)
        P_sup = P_h
    S = w_sup.sum()
    sup = (P_sup * w_sup[:, None]).sum(0) / jnp.where(S > 1e-9, S, 1.0)
    has_sup = jnp.minimum(S, 1.0)

    d2_palm = jnp.where(mask, distances.palm_face_sqdist(p_u, hand), _BIG_SQ)
    w_palm = _softargmin_weights(d2_palm, scale)
    palm_pt = w_palm @ P_h
    has_palm = _sig((m - _sqrt(jnp.min(d2_palm))) / tau)

    points_h = jnp.concatenate([cp.reshape(-1, 3), sup[None], palm_pt[None]], axis=0)
    weights = jnp.concatenate([found.reshape(-1), has_sup[None], has_palm[None]])
    return SoftClosure(
        q=q,
        feasible=_soft_feasible(x, p_h, p_u, mask, hand, tau, q0) * posture,
        points_h=points_h,
        weights=weights,
        finger_touch=found,
    )


def surrogate_one(
    x: Array,
    points_plane: Array,
    mask: Array,
    center_plane: Array,
    radius: Array,
    fp: Footprint,
    hand: HandParams,
    config: ModelConfig,
    tau: Temperature,
    objective: Objective = "fo2",
    obstacles: Array | None = None,
    n_near: int | None = None,
) -> SoftEvaluation:
    """Smooth surrogate of ``objective.evaluate_one`` at temperature τ (→ the exact one as τ → 0).

    Args:
      x: (5,) decision vector [θR, θL, d, γ, α] (rad, rad, m, rad, rad).
      points_plane: (N, 3) object points in P (m); mask: (N,) validity.
      center_plane: (3,) object centre in P (m), the grasp-matrix reference point.
      radius: () object radius (m), the length unit when ``config.normalize_length``.
      fp: the object's exact footprint (``objective.footprint``).
      hand, config: hand and static configuration.
      tau: the :class:`Temperature`.
      objective: ``"fo1"`` or ``"fo2"`` (static).
      obstacles: optional (K, 4) obstacle planes in P.
      n_near: static; points per finger for the soft contacts (None: all; see :func:`soft_close`).

    Returns:
      :class:`SoftEvaluation`; ``jax.grad`` of its ``fitness`` is finite everywhere.

    Example:
      >>> import jax, jax.numpy as jnp, numpy as np
      >>> from scoopjax.model import cloud, objective
      >>> v = np.random.default_rng(0).normal(size=(256, 3)); v /= np.linalg.norm(v, axis=1, keepdims=True)
      >>> oc = cloud.prepare(0.0375 * v + [0, 0, 0.0375], jnp.array([0.0, 0, 1]), n_points=256)
      >>> cfg = ModelConfig(n_points=256); fp = objective.footprint(oc.points_plane, oc.mask, cfg)
      >>> f = lambda x: surrogate_one(x, oc.points_plane, oc.mask, oc.center_plane, oc.radius, fp,
      ...                             HandParams(), cfg, temperature()).fitness
      >>> g = jax.grad(f)(jnp.radians(jnp.array([-30.0, 30, 0, 0, 0])))
      >>> bool(jnp.all(jnp.isfinite(g)))
      True
    """
    objective, _ = parse_objective(objective)
    clo = soft_close(x, points_plane, mask, hand, config, tau.length, obstacles, n_near)
    center_h = distances.points_in_hand(x, center_plane[None], hand)[0]
    unit = radius if config.normalize_length else config.length_unit
    G = quality.grasp_matrix(
        clo.points_h, jnp.zeros_like(clo.points_h), center_h, mask=clo.weights, length_unit=unit
    )
    g_raw = gii_safe(G)
    any_finger = 1.0 - jnp.prod(1.0 - clo.finger_touch)
    gate = clo.feasible * any_finger * _sig((g_raw - quality.RANK_TOL) / tau.gii)
    g = gate * g_raw
    a = soft_area_ratio(x, fp, hand, tau.length)
    fit = g if objective == "fo1" else gate * (g_raw + a)
    return SoftEvaluation(
        fitness=fit, gii=g, area_ratio=a, feasible=clo.feasible, finger_touch=clo.finger_touch, q=clo.q
    )
