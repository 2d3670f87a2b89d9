"""Closing the hand: analytic cases, obstacles, symmetry, jit/vmap."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import box_cloud, sphere_cloud

from scoopjax.model import cloud as cl
from scoopjax.model import contact
from scoopjax.model import hand as hand_lib
from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams

CFG = ModelConfig(n_points=256)
STEP = CFG.closing_step
ATOL_F32 = 1e-5  # float32, metres / radians


def _close(x, pts, hand=None, obstacles=None, cfg=CFG):
    hand = HandParams() if hand is None else hand
    oc = cl.prepare(jnp.asarray(pts, jnp.float32), jnp.array([0.0, 0.0, 1.0]), n_points=cfg.n_points,
                    plane_offset=jnp.float32(0.0))
    return contact.close_hand(jnp.asarray(x, jnp.float32), oc.points_plane, oc.mask, hand, cfg, obstacles), oc


def _tip_u(q, hand):
    """Analytic fingertip (θ = 0) relative to its base with every joint at q: Σ L (cos jq, −sin jq)."""
    j = np.arange(1, hand.n_phalanges + 1)
    return hand.phalanx_length * np.array([np.cos(j * q).sum(), -np.sin(j * q).sum()])


def test_nothing_in_reach_closes_every_joint_to_its_limit():
    pts = sphere_cloud(256, 0.01)  # tiny ball far under the straight fingers; no obstacle
    h = HandParams()
    x = [-math.pi, math.pi, 0.0, 0.0, 0.0]  # both fingers flex straight up, away from everything
    c, _ = _close(x, pts, h)
    np.testing.assert_allclose(np.asarray(c.q), h.flex_max, atol=ATOL_F32)
    assert not bool(np.asarray(c.finger_touch).any())


@pytest.mark.parametrize("k", [1, 2, 3])  # the 180 mm fingers' tip stays above the plane (z > r) up to k = 3
def test_a_point_on_the_fingertip_path_stops_the_finger_at_that_sweep(k):
    """A small cluster placed at the right fingertip's centre at sweep k freezes all its joints at kΔ."""
    h = HandParams()
    q = k * STEP
    a, c = _tip_u(q, h)
    # θ = 0, α = 0: U = H; right finger base at (0, −50, 85) mm; flexion toward −z.
    tip_h = np.array([a, -h.finger_base_y, h.finger_base_z + c])
    # Object: a ball of radius 1 mm at the tip plus a support cluster resting on the scoop.
    rng = np.random.default_rng(0)
    cluster = tip_h + rng.normal(size=(64, 3)) * 1e-3
    mirror = cluster * [1, -1, 1]  # the same point for the left finger keeps the centroid at y = 0
    base = np.c_[rng.uniform(0.08, 0.12, 128), rng.uniform(-0.01, 0.01, 128), np.zeros(128)]
    base[:, 1] -= base[:, 1].mean()
    obj_h = np.r_[cluster, mirror, base]
    # Put the object in the world so that the plan frame's hand pose is x (γ = 0, d chosen below).
    centre_xy = obj_h.mean(0)[:2]
    d = centre_xy[0] - h.scoop_center_x
    pts_w = obj_h - [centre_xy[0], centre_xy[1], 0.0]
    assert abs(centre_xy[1]) < 1e-3
    x = [0.0, 0.0, d, 0.0, 0.0]
    # Shift the whole object so its centroid has y = 0 in H (P's origin is the centroid).
    res, oc = _close(x, pts_w + [0, 0, 0], h)
    q_r = np.asarray(res.q)[0]
    touched = np.asarray(res.finger_touch)[0]
    assert touched[-1], "the fingertip link must touch"
    # Lateral offset of the cluster (centroid y shift) is < 1 mm·k; the finger must stop within one
    # sweep of k (the cluster straddles the analytic position by ~1 mm).
    assert np.all(np.abs(q_r - q) <= STEP + ATOL_F32), q_r
    assert np.allclose(q_r, q_r[0]), "a tip contact freezes every joint of the finger"


def test_sliding_plane_blocks_fingers_tilted_into_it():
    h = HandParams()
    pts = sphere_cloud(256, 0.01)
    x = [0.0, 0.0, 0.0, 0.0, math.radians(20)]  # fingers flex straight down toward the plane
    res, _ = _close(x, pts, h)
    assert np.asarray(res.blocked).any()
    q = np.asarray(res.q)
    assert (q < h.flex_max - ATOL_F32).any()
    pts_h = np.asarray(hand_lib.finger_points_h(jnp.asarray(x[:2]), res.q, x[4], h))
    # Every joint stops above the plane: the step that would cross was never taken (one-step rule).
    assert pts_h[..., 2].min() > -1e-6


def test_obstacle_plane_blocks_like_the_sliding_plane():
    h = HandParams()
    pts = sphere_cloud(256, 0.01)
    free, _ = _close([-math.pi, math.pi, 0, 0, 0], pts, h)
    # A ceiling at z = 0.1 m (free side below): fingers flexing up (θ = ±180°) must stop.
    ceiling = jnp.array([[0.0, 0.0, -1.0, -0.1]], jnp.float32)
    up, _ = _close([-math.pi, math.pi, 0, 0, 0], pts, h, obstacles=ceiling)
    assert float(np.asarray(free.q).min()) == pytest.approx(h.flex_max, abs=ATOL_F32)
    assert float(np.asarray(up.q).max()) < h.flex_max
    pts_h = np.asarray(hand_lib.finger_points_h(jnp.asarray([-math.pi, math.pi]), up.q, 0.0, h))
    assert pts_h[..., 2].max() < 0.1 + 1e-6


def test_fingers_flexing_toward_each_other_stop_before_they_overlap():
    h = HandParams()
    pts = sphere_cloud(256, 0.01)
    x = [-math.pi / 2, math.pi / 2, 0.0, 0.0, 0.0]
    res, _ = _close(x, pts, h)
    q = np.asarray(res.q)
    assert (q < h.flex_max).any() and np.asarray(res.blocked).any()
    f = np.asarray(hand_lib.finger_points_h(jnp.asarray(x[:2]), res.q, 0.0, h))
    from scoopjax.model.geometry import segment_segment_sqdist

    dmin = min(
        math.sqrt(float(segment_segment_sqdist(jnp.asarray(f[0, i]), jnp.asarray(f[0, i + 1]),
                                               jnp.asarray(f[1, j]), jnp.asarray(f[1, j + 1]))))
        for i in range(4) for j in range(4)
    )
    assert dmin >= 2 * h.finger_radius - 1e-6


def test_mirror_symmetry_of_the_two_fingers():
    """Mirroring the object (y → −y) and swapping θR ↔ −θL swaps the fingers' results."""
    h = HandParams()
    pts = box_cloud(256, (0.05, 0.07, 0.06), seed=3)
    pts_m = pts * [1, -1, 1]
    x = np.array([-0.6, 0.9, 0.01, 0.0, 0.05])
    xm = np.array([-0.9, 0.6, 0.01, 0.0, 0.05])
    a, _ = _close(x, pts, h)
    b, _ = _close(xm, pts_m, h)
    np.testing.assert_allclose(np.asarray(a.q)[::-1], np.asarray(b.q), atol=ATOL_F32)
    np.testing.assert_array_equal(np.asarray(a.finger_touch)[::-1], np.asarray(b.finger_touch))


def test_close_hand_vmaps_and_matches_single_calls():
    pts = sphere_cloud(256)
    oc = cl.prepare(jnp.asarray(pts, jnp.float32), jnp.array([0.0, 0.0, 1.0]), n_points=256)
    h = HandParams()
    X = jnp.asarray(np.radians([[-30, 30, 0, 0, 0], [-60, 50, 0, 20, 5], [-10, 80, 0, -40, -5]]), jnp.float32)
    batched = jax.jit(jax.vmap(lambda x: contact.close_hand(x, oc.points_plane, oc.mask, h, CFG)))(X)
    for i in range(3):
        one = contact.close_hand(X[i], oc.points_plane, oc.mask, h, CFG)
        np.testing.assert_allclose(np.asarray(batched.q[i]), np.asarray(one.q), atol=ATOL_F32)
        np.testing.assert_array_equal(np.asarray(batched.contacts.mask[i]), np.asarray(one.contacts.mask))


def test_slab_compaction_gives_the_exact_result_when_nothing_overflows():
    pts = sphere_cloud(256)
    oc = cl.prepare(jnp.asarray(pts, jnp.float32), jnp.array([0.0, 0.0, 1.0]), n_points=256)
    h = HandParams()
    X = jnp.asarray(np.radians([[-30, 30, 0, 0, 0], [-60, 50, 0, 20, 5], [-90, 90, 0, 40, 0]]), jnp.float32)
    f = lambda cfg: jax.vmap(lambda x: contact.close_hand(x, oc.points_plane, oc.mask, h, cfg))(X)
    exact, compact = f(CFG), f(ModelConfig(n_points=256, finger_points=256))
    np.testing.assert_allclose(np.asarray(exact.q), np.asarray(compact.q), atol=ATOL_F32)
    np.testing.assert_array_equal(np.asarray(exact.contacts.point_index), np.asarray(compact.contacts.point_index))


def test_scoop_or_palm_through_an_obstacle_is_infeasible():
    """A wall across the scoop's path: infeasible while the scoop tip is past it, feasible before."""
    h = HandParams()
    pts = sphere_cloud(256, 0.02)  # a 40 mm ball; its centre sits over x = 80 mm + d in H
    x = [0.0, 0.0, 0.0, 0.0, 0.0]
    # Wall normal −x (free side x ≤ X) in P, where the scoop tip is at x = 160 − 80 = 80 mm.
    wall_past_tip = jnp.array([[-1.0, 0.0, 0.0, -0.1]], jnp.float32)  # free for x ≤ 0.10 m
    wall_on_scoop = jnp.array([[-1.0, 0.0, 0.0, -0.06]], jnp.float32)  # free for x ≤ 0.06 m
    behind_palm = jnp.array([[1.0, 0.0, 0.0, -0.09]], jnp.float32)  # free for x ≥ −0.09: palm at −0.1
    ok, _ = _close(x, pts, h, obstacles=wall_past_tip)
    cut, _ = _close(x, pts, h, obstacles=wall_on_scoop)
    palm, _ = _close(x, pts, h, obstacles=behind_palm)
    free, _ = _close(x, pts, h)
    assert bool(free.feasible) and bool(ok.feasible)
    assert not bool(cut.feasible) and not bool(palm.feasible)


# --- The soft-finger feasibility rule and the pre-closed fingers (issue 26) -------------------

from hypothesis import assume, given, settings  # noqa: E402
from hypothesis import strategies as st

try:
    import reference as ref  # noqa: E402
except ImportError:  # run from the repository root
    from tests import reference as ref  # noqa: E402

ATOL_DIST_M = 2e-5
"""m: float32 distances of 0.2 m coordinates (~1e-7) with margin; cases this close to the
yield threshold are skipped, not judged."""
_HAND = HandParams()
_DIMS = ref.Dims.from_hand(_HAND)
_CORE = _HAND.finger_radius - _HAND.finger_yield_depth


def _sweep_dist_ref(x, p_h):
    """(N,) NumPy: distance of each point to the nearer straight finger's approach half-strip."""
    T_hu = ref.T_hand_upper(float(x[4]))
    j = ref.fingers_u(np.asarray(x[:2], float), np.zeros((2, 4)), _DIMS)
    return np.min([ref.point_half_strip_dist(p_h, ref.apply(T_hu, j[f, 0]), ref.apply(T_hu, j[f, -1]),
                                             np.array([1.0, 0.0, 0.0])) for f in range(2)], axis=0)


def _in_palm_ref(x, p_h):
    lo, hi = ref.palm_box(_DIMS)
    p_u = ref.apply(ref.invert(ref.T_hand_upper(float(x[4]))), p_h)
    return np.all((p_u > lo) & (p_u < hi), axis=1)


def _feasible_one(x, p):
    return bool(contact.feasible(jnp.asarray(x, jnp.float32), jnp.asarray(p[None], jnp.float32), jnp.ones(1, bool), _HAND))


@settings(max_examples=60, deadline=None)
@given(st.floats(-math.pi, 0.0), st.floats(0.0, math.pi), st.floats(-0.35, 0.35), st.integers(0, 1),
       st.floats(0.0, 1.0), st.floats(0.0, 0.15), st.floats(0.0, 0.02),
       st.lists(st.floats(-1, 1), min_size=3, max_size=3))
def test_soft_rule_a_point_blocks_exactly_when_deeper_than_the_yield_depth(tr, tl, alpha, f, t, s, rho, u):
    """Any point near a straight finger's sweep: infeasible iff its distance to the swept axis is
    below r − yield depth (outside the sweep never; brushed by less than the yield depth never;
    deeper always), against the NumPy reference's half-strip distance."""
    x = np.array([tr, tl, 0.0, 0.0, alpha])
    u = np.asarray(u, float)
    assume(np.linalg.norm(u) > 1e-3)
    T_hu = ref.T_hand_upper(alpha)
    j = ref.fingers_u(x[:2], np.zeros((2, 4)), _DIMS)
    a, b = ref.apply(T_hu, j[f, 0]), ref.apply(T_hu, j[f, -1])
    p = a + t * (b - a) - s * np.array([1.0, 0.0, 0.0]) + rho * u / np.linalg.norm(u)
    dist = _sweep_dist_ref(x, p[None])[0]
    assume(abs(dist - _CORE) > ATOL_DIST_M and not _in_palm_ref(x, p[None])[0])
    assert _feasible_one(x, p) == (dist > _CORE), (dist, _CORE)


@settings(max_examples=25, deadline=None)
@given(st.floats(-math.pi, 0.0), st.floats(0.0, math.pi), st.floats(-0.35, 0.35), st.floats(0.02, 0.17))
def test_soft_rule_is_monotone_in_depth(tr, tl, alpha, along):
    """Moving a point straight toward the right finger's axis, feasibility flips once, at r − yield depth."""
    x = np.array([tr, tl, 0.0, 0.0, alpha])
    T_hu = ref.T_hand_upper(alpha)
    j = ref.fingers_u(x[:2], np.zeros((2, 4)), _DIMS)
    a, b = ref.apply(T_hu, j[0, 0]), ref.apply(T_hu, j[0, -1])
    axis_pt = a + along / 0.18 * (b - a)
    offsets = np.linspace(0.0, 0.012, 49)
    pts = axis_pt + offsets[:, None] * np.array([0.0, 1.0, 0.0])  # toward +y, across the strip
    ok = [_feasible_one(x, p) for p in pts]
    dist = _sweep_dist_ref(x, pts)
    flips = int(np.sum(np.diff(np.asarray(ok, int)) != 0))
    assert flips <= 1 and all(o == (dd > _CORE) for o, dd in zip(ok, dist, strict=True) if abs(dd - _CORE) > ATOL_DIST_M)


def test_rigid_rule_is_the_zero_yield_depth():
    """finger_yield_depth = 0 gives back the rigid rule: a point 6 mm off the axis blocks."""
    p = np.array([0.10, -0.05 + 0.006, 0.085])
    assert _feasible_one(np.zeros(5), p)
    rigid = HandParams(finger_yield_depth=0.0)
    assert not bool(contact.feasible(jnp.zeros(5), jnp.asarray(p[None], jnp.float32), jnp.ones(1, bool), rigid))


def _wall_case(reach):
    """A plane x_H ≤ reach ahead (in P at x = 0, d = 0, γ = 0 the hand's H is P shifted by 80 mm)."""
    c_p = reach - _HAND.d_origin_x  # P coordinates: x_P = x_H − d_origin
    return jnp.array([[-1.0, 0.0, 0.0, -c_p]], jnp.float32)


def test_closing_starts_from_the_preclosed_posture_ahead_of_a_wall():
    """A wall 150 mm ahead of the hinge: the closing starts at hand.preclose_flexion's angles (and
    keeps them or flexes further), no link ends beyond the wall; with the wall 1 m away, straight."""
    pts = sphere_cloud(256, 0.02)  # a small ball on the scoop, well inside the fingers' reach
    for theta in ((0.0, 0.0), (-math.pi / 2, math.pi / 2), (-2.5, 0.7)):
        x = jnp.array([theta[0], theta[1], 0.0, 0.0, 0.0], jnp.float32)
        c, _ = _close(x, pts, _HAND, _wall_case(0.15))
        q0 = np.asarray(hand_lib.preclose_flexion(np.asarray(theta), 0.0, 0.15, _HAND, gap=contact.PRECLOSE_GAP))
        q = np.asarray(c.q)
        assert np.all(q >= q0[:, None] - ATOL_F32), (q, q0)
        tips = np.asarray(hand_lib.finger_points_h(x[0:2], c.q, 0.0, _HAND))
        assert tips[..., 0].max() + _HAND.finger_radius <= 0.15 + ATOL_F32
    far, _ = _close(jnp.zeros(5), pts, _HAND, _wall_case(1.0))
    near, _ = _close(jnp.zeros(5), pts, _HAND, None)
    np.testing.assert_array_equal(np.asarray(far.q), np.asarray(near.q))


def test_preclosed_fingers_sweep_differently_and_an_impossible_posture_is_infeasible():
    """Fingers flexing away from the scoop (θ = ∓180°), pre-closed for a wall 175 mm ahead: a point
    on the straight right finger's axis near its tip (x_H = 170 mm) lies in the straight sweep
    (infeasible without the wall) but far from the pre-closed, upward-curled fingers' sweep
    (feasible with it). θ = 0 fingers pre-closed for a wall 150 mm ahead must flex by 14° and then
    reach below the scoop's surface: that posture is infeasible."""
    h = _HAND
    p = np.array([0.17, -0.05, 0.085])
    ball = np.concatenate([sphere_cloud(255, 0.02), p[None] - [h.d_origin_x, 0, 0]])  # P coordinates at d = 0
    x = jnp.array([-math.pi, math.pi, 0.0, 0.0, 0.0])
    straight, _ = _close(x, ball, h, None)
    pre, _ = _close(x, ball, h, _wall_case(0.175))
    assert not bool(straight.feasible) and bool(pre.feasible)
    q0 = np.asarray(hand_lib.preclose_flexion(np.zeros(2), 0.0, 0.15, h, gap=contact.PRECLOSE_GAP))
    tips_z = np.asarray(hand_lib.finger_points_h(jnp.zeros(2), jnp.repeat(jnp.asarray(q0)[:, None], 4, 1), 0.0, h))[:, -1, 2]
    assert np.all(tips_z < h.finger_radius)  # the pre-closed θ = 0 tips are below the scoop's surface
    into_scoop, _ = _close(jnp.zeros(5), sphere_cloud(256, 0.02), h, _wall_case(0.15))
    assert not bool(into_scoop.feasible)


def _support_slot(res) -> int:
    """The support contact's slot in a Closure's contacts."""
    (slot,) = np.flatnonzero(np.asarray(res.contacts.kind) == contact.KIND_SUPPORT)
    return int(slot)


@pytest.mark.parametrize("lift", [0.0, 0.005, 0.02])
def test_support_is_the_footprint_centroid_when_the_object_rests_on_the_plane(lift):
    """A view cloud whose face on the plane is hidden (the lowest visible point ``lift`` above it):
    the support contact is the analytic centroid of the points' shadows on the scoop, at z_H = 0;
    the visible-points rule has none once the gap exceeds contact_margin."""
    rng = np.random.default_rng(3)
    # The top and the +y side of a 60 × 40 × 50 mm box resting on z = 0, seen from above and the side.
    top = np.c_[rng.uniform(-0.03, 0.03, 300), rng.uniform(-0.02, 0.02, 300), np.full(300, 0.05)]
    side = np.c_[rng.uniform(-0.03, 0.03, 200), np.full(200, 0.02), rng.uniform(lift, 0.05, 200)]
    pts = np.r_[top, side]
    x = [0.0, 0.0, 0.0, 0.0, 0.0]  # the scoop's centre under the object's centroid
    res, oc = _close(x, pts)
    slot = _support_slot(res)
    p_h = np.asarray(res.contacts.points_h)[slot]
    assert bool(np.asarray(res.contacts.mask)[slot])
    # Reference: shadows of the valid points, in H (P's origin is the centroid's foot, γ = 0).
    P = np.asarray(oc.points_plane)[np.asarray(oc.mask)]
    xh = P[:, 0] + HandParams().d_origin_x
    on = (xh >= 0) & (xh <= HandParams().scoop_length) & (np.abs(P[:, 1]) <= HandParams().scoop_half_width)
    np.testing.assert_allclose(p_h, [xh[on].mean(), P[on, 1].mean(), 0.0], atol=ATOL_F32)
    old, _ = _close(x, pts, cfg=ModelConfig(n_points=256, support_footprint=False))
    assert bool(np.asarray(old.contacts.mask)[_support_slot(old)]) == (lift <= CFG.contact_margin)


def test_no_support_contact_when_the_object_does_not_rest_on_the_plane():
    """An object floating more than hidden_contact_tol above the sliding plane gets no footprint support."""
    pts = box_cloud(256, (0.06, 0.04, 0.05)) + [0.0, 0.0, CFG.hidden_contact_tol + 0.01]
    res, _ = _close([0.0, 0.0, 0.0, 0.0, 0.0], pts)
    assert not bool(np.asarray(res.contacts.mask)[_support_slot(res)])
