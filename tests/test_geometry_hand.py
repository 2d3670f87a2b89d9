"""Geometry primitives against brute force, and the hand's forward kinematics against analytic cases."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from scoopjax.model import geometry
from scoopjax.model import hand as hand_lib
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
    """docs/model.md: θR = −90° bends the right finger toward +y, θL = +90° the left toward −y; θ = 0: −z."""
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


# --- The pre-closed posture (issue 26): analytic cases and the reference's kinematics ---------

import pytest  # noqa: E402

try:
    import reference as ref  # noqa: E402
except ImportError:  # run from the repository root
    from tests import reference as ref  # noqa: E402

ATOL_Q_PRECLOSE = 1e-4
"""rad: the grid + bisection's resolution is 0.3 µrad; float32 kinematics of 0.2 m lengths give
~1e-7 m, i.e. ~1e-6 rad at a 0.1 m lever; 1e-4 rad (≤ 20 µm at the tip) leaves margin."""
ATOL_CLEAR_M = 2e-6
"""m: the clearance at the returned flexion is ≥ 0 up to float32 rounding of 0.2 m lengths."""


def _ref_clearance(theta, q, alpha, n_h, c_h, dims):
    """(2,) NumPy: each finger's min over joints of n·p − c − r at uniform flexion q (2,)."""
    j_u = ref.fingers_u(np.asarray(theta, float), np.repeat(np.asarray(q, float)[:, None], dims.n_phalanges, 1), dims)
    j_h = j_u @ ref.rot_y(float(alpha)).T
    return (j_h @ np.asarray(n_h, float) - c_h).min(axis=1) - dims.finger_radius


def _ref_preclose(theta, alpha, reach, dims, n_grid=241, n_bisect=50):
    """(2,) NumPy, float64: the first flexion on a 0.25° grid whose clearance is ≥ 0, refined by
    bisection against the previous grid point (the limit where none clears)."""
    n_h, c_h = np.array([-1.0, 0.0, 0.0]), -reach
    grid = np.linspace(0.0, dims.flex_max, n_grid)
    out = []
    for f in range(2):
        clear = lambda q, f=f: _ref_clearance(theta, np.full(2, q), alpha, n_h, c_h, dims)[f]
        ok = np.nonzero([clear(q) >= 0.0 for q in grid])[0]
        if len(ok) == 0:
            out.append(dims.flex_max)
            continue
        if ok[0] == 0:
            out.append(0.0)
            continue
        lo, hi = grid[ok[0] - 1], grid[ok[0]]
        for _ in range(n_bisect):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if clear(mid) >= 0.0 else (mid, hi)
        out.append(hi)
    return np.array(out)


def test_preclose_matches_the_analytic_tip_at_zero_theta_and_alpha():
    """θ = α = 0, reach in (tip leads): L Σ_k cos(kq) + r = reach, solved by bisection in float64."""
    h = HandParams()
    L, r, n = h.phalanx_length, h.finger_radius, h.n_phalanges
    k = np.arange(1, n + 1)
    for reach in (0.186, 0.17, 0.15, 0.13):
        lo, hi = 0.0, math.radians(22.5)  # the tip is the farthest joint while cos(4q) > 0
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if L * np.cos(k * mid).sum() + r > reach else (lo, mid)
        q = np.asarray(hand_lib.preclose_flexion(np.zeros(2), 0.0, reach, h))
        np.testing.assert_allclose(q, [hi, hi], atol=ATOL_Q_PRECLOSE)
        tip = np.asarray(hand_lib.finger_chain_2d(jnp.full(4, q[0]), h))[-1, 0]  # the tip's x from the chain
        assert abs(tip + r - reach) < 1e-5


def test_preclose_is_zero_short_of_the_plane_and_the_limit_when_nothing_clears():
    h = HandParams()
    reach_tip = h.n_phalanges * h.phalanx_length + h.finger_radius  # 188 mm
    assert np.all(np.asarray(hand_lib.preclose_flexion(np.zeros(2), 0.0, reach_tip + 1e-3, h)) == 0.0)
    assert np.all(np.asarray(hand_lib.preclose_flexion(np.zeros(2), 0.0, reach_tip - 1e-3, h)) > 0.0)
    # 5 mm ahead of the hinge: no flexion keeps a finger whose base is 0 mm ahead and 8 mm thick short of it
    np.testing.assert_allclose(np.asarray(hand_lib.preclose_flexion(np.zeros(2), 0.0, 0.005, h)), h.flex_max, atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi), st.floats(-0.35, 0.35), st.floats(0.06, 0.2))
def test_preclose_is_the_smallest_flexion_that_clears_the_plane(tr, tl, alpha, reach):
    """Against the reference's kinematics (NumPy, float64), any θ, α, reach."""
    h, dims = HandParams(), ref.Dims()
    q = np.asarray(hand_lib.preclose_flexion(np.array([tr, tl]), alpha, reach, h), float)
    q_ref = _ref_preclose([tr, tl], alpha, reach, dims)
    n_h, c_h = np.array([-1.0, 0.0, 0.0]), -reach
    cl = _ref_clearance([tr, tl], q, alpha, n_h, c_h, dims)
    for f in range(2):
        if q_ref[f] >= dims.flex_max and _ref_clearance([tr, tl], np.full(2, dims.flex_max), alpha, n_h, c_h, dims)[f] < 0:
            assert q[f] == pytest.approx(dims.flex_max, abs=1e-6)  # nothing clears: the limit
            continue
        assert cl[f] >= -ATOL_CLEAR_M
        assert abs(q[f] - q_ref[f]) <= ATOL_Q_PRECLOSE


def test_constraint_reach_finds_the_plane_ahead_from_obstacle_rows():
    """A wall slide's table (P: free where x_P ≤ room) seen from H at yaw γ: ahead, at the hinge's distance."""
    from scoopjax.model import distances

    h = HandParams()
    room = 0.04
    obstacles = jnp.array([[-1.0, 0.0, 0.0, -room], [0.0, 0.0, 1.0, -10.0], [0.0, 0.0, 0.0, 0.0]])  # table, far floor, padding
    for d, gamma in ((0.0, 0.0), (0.03, 0.3), (0.06, -0.5)):
        x = jnp.array([0.0, 0.0, d, gamma, 0.0])
        n_h, c_h, on = distances.obstacles_in_hand(x, obstacles, h)
        ahead, reach = hand_lib.constraint_reach(n_h, c_h, on)
        assert bool(ahead)
        # along H's +x from the hinge: d_origin + d to the object centre, then room / cos γ to the plane
        assert float(reach) == pytest.approx(h.d_origin_x + d + room / math.cos(gamma), abs=1e-6)
    ahead, reach = hand_lib.constraint_reach(jnp.zeros((0, 3)), jnp.zeros(0))
    assert not bool(ahead) and math.isinf(float(reach))
