"""Closing the hand: analytic cases, obstacles, symmetry, jit/vmap."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import box_cloud, sphere_cloud
from scoopjax.model import cloud as cl, contact, hand as hand_lib
from scoopjax.model.config import ModelConfig
from scoopjax.model.hand import HandParams

CFG = ModelConfig(n_points=256)
STEP = CFG.closing_step
ATOL_F32 = 1e-5  # float32, metres / radians


def _close(x, pts, hand=HandParams(), obstacles=None, cfg=CFG):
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
    x = [-math.pi / 2, math.pi / 2, 0.0, 0.0, 0.0]  # fingers flex inward, horizontally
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
