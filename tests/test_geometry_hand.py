"""Geometry primitives against brute force, and the hand's forward kinematics against analytic cases."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
from hypothesis import given, strategies as st

from scoopjax.model import geometry, hand as hand_lib
from scoopjax.model.hand import HandParams

ATOL_F32 = 1e-5  # float32 arithmetic on lengths of order 0.1 m
ATOL_BRUTE = 2e-4  # brute-force sampling of segments at 2001 points (of unit-scale length)

vec = st.lists(st.floats(-1, 1, allow_nan=False, width=32), min_size=3, max_size=3).map(np.array)


@given(vec, st.one_of(st.none(), vec))
def test_plane_frame_is_right_handed_with_z_along_normal(n, ref):
    if np.linalg.norm(n) < 1e-2:
        n = n + np.array([0.0, 0.0, 1.0])
    if ref is not None:
        nn = n / np.linalg.norm(n)
        if np.linalg.norm(ref - ref @ nn * nn) < 1e-2:
            ref = None
    R = np.asarray(geometry.plane_frame(jnp.asarray(n), None if ref is None else jnp.asarray(ref)))
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=ATOL_F32)
    assert abs(np.linalg.det(R) - 1.0) < ATOL_F32
    np.testing.assert_allclose(R[:, 2], n / np.linalg.norm(n), atol=ATOL_F32)
    if ref is not None:  # x is the projection of the reference axis
        nn = n / np.linalg.norm(n)
        proj = ref - ref @ nn * nn
        np.testing.assert_allclose(R[:, 0], proj / np.linalg.norm(proj), atol=1e-4)


def _brute_seg_seg(p1, q1, p2, q2, k=2001):
    """Squared distance of two segments, by search along the first one.

    f(t) = dist²(p1 + t (q1 − p1), segment 2) is convex in t (a squared distance to a convex
    set, composed with an affine map), so a grid locates its minimum's bracket and a ternary
    search on that bracket converges to the exact minimum (a grid alone is off by up to half a
    grid step when the segments cross).
    """
    ab = q2 - p2

    def f(t):
        a = p1 + np.atleast_1d(t)[:, None] * (q1 - p1)
        s = np.clip(((a - p2) @ ab) / max(ab @ ab, 1e-12), 0, 1)
        return np.sum((a - (p2 + s[:, None] * ab)) ** 2, axis=1)

    t = np.linspace(0, 1, k)
    i = int(np.argmin(f(t)))
    lo, hi = t[max(i - 1, 0)], t[min(i + 1, k - 1)]
    for _ in range(100):
        m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        if f(m1)[0] <= f(m2)[0]:
            hi = m2
        else:
            lo = m1
    return float(min(f(t).min(), f(0.5 * (lo + hi))[0]))


@given(vec, vec, vec, vec)
def test_segment_segment_distance_matches_brute_force(p1, q1, p2, q2):
    d2 = float(geometry.segment_segment_sqdist(*(jnp.asarray(v, jnp.float32) for v in (p1, q1, p2, q2))))
    ref = _brute_seg_seg(p1, q1, p2, q2)
    assert abs(math.sqrt(max(d2, 0)) - math.sqrt(ref)) < ATOL_BRUTE + 1e-3 * math.sqrt(ref)


def test_segment_segment_parallel_and_crossing():
    z = jnp.zeros(3)
    ex = jnp.array([1.0, 0, 0])
    # parallel, offset by 0.5 in y
    d2 = geometry.segment_segment_sqdist(z, ex, jnp.array([0.2, 0.5, 0]), jnp.array([0.8, 0.5, 0]))
    assert abs(float(d2) - 0.25) < ATOL_F32
    # crossing at right angles, 0.3 apart in z
    d2 = geometry.segment_segment_sqdist(z, ex, jnp.array([0.5, -1, 0.3]), jnp.array([0.5, 1, 0.3]))
    assert abs(float(d2) - 0.09) < ATOL_F32


def test_straight_fingers_point_forward_at_base_height():
    h = HandParams()
    pts = np.asarray(hand_lib.finger_points_h(jnp.zeros(2), jnp.zeros((2, 4)), 0.0, h))
    L = 4 * h.phalanx_length
    np.testing.assert_allclose(pts[0, -1], [L, -h.finger_base_y, h.finger_base_z], atol=ATOL_F32)
    np.testing.assert_allclose(pts[1, -1], [L, h.finger_base_y, h.finger_base_z], atol=ATOL_F32)


def test_flexion_direction_follows_the_dovetail_angle():
    """SSG.md: θR = −90° bends the right finger toward +y, θL = +90° the left toward −y; θ = 0: −z."""
    h = HandParams()
    q = jnp.full((2, 4), 0.3)
    for theta, finger, axis, sign in [((-np.pi / 2, np.pi / 2), 0, 1, +1), ((-np.pi / 2, np.pi / 2), 1, 1, -1),
                                      ((0.0, 0.0), 0, 2, -1), ((0.0, 0.0), 1, 2, -1)]:
        pts = np.asarray(hand_lib.finger_points_u(jnp.asarray(theta), q, h))
        base = pts[finger, 0]
        assert sign * (pts[finger, -1, axis] - base[axis]) > 0.05


def test_single_joint_rotation_is_a_circle():
    """With only the first joint flexed by φ (θ = 0) the tip is the base + 180 mm (cos φ, 0, −sin φ)."""
    h = HandParams()
    phi = 0.7
    q = jnp.zeros((2, 4)).at[:, 0].set(phi)
    pts = np.asarray(hand_lib.finger_points_u(jnp.zeros(2), q, h))
    L = 4 * h.phalanx_length
    np.testing.assert_allclose(pts[0, -1] - pts[0, 0], [L * math.cos(phi), 0, -L * math.sin(phi)], atol=ATOL_F32)


def test_pitch_tips_fingers_toward_the_scoop():
    h = HandParams()
    up = np.asarray(hand_lib.finger_points_h(jnp.zeros(2), jnp.zeros((2, 4)), 0.0, h))
    tilted = np.asarray(hand_lib.finger_points_h(jnp.zeros(2), jnp.zeros((2, 4)), 0.2, h))
    assert tilted[0, -1, 2] < up[0, -1, 2] - 0.02


def test_T_plane_hand_puts_the_object_centre_at_scoop_centre_plus_d():
    h = HandParams()
    x = jnp.array([0.0, 0.0, 0.025, 0.6, 0.1])
    T = np.asarray(hand_lib.T_plane_hand(x, h))
    # the object centre projection (P's origin) expressed in H
    origin_h = T[:3, :3].T @ (np.zeros(3) - T[:3, 3])
    np.testing.assert_allclose(origin_h, [h.scoop_center_x + 0.025, 0.0, 0.0], atol=ATOL_F32)
    np.testing.assert_allclose(T[:3, 0], [math.cos(0.6), math.sin(0.6), 0.0], atol=ATOL_F32)
