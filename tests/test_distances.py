"""The shared signed-distance kernels (scoopjax.model.distances) and the plane frame's host twins.

References are independent: brute-force minima over dense samples of the segments, rectangles
and strips (NumPy, float64), and the JAX plane frame for its NumPy twins.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from scoopjax.model import distances, geometry
from scoopjax.model import hand as hand_lib
from scoopjax.model.hand import HandParams

SAMPLES = 4001
"""Points per segment in the brute-force references."""
TOL_M2 = 5e-7
"""Tolerance on squared distances (m²) for the sampled references. Where the nearest point lies
on a sampled edge, sampling at spacing h overestimates the squared distance by at most (h/2)²:
h ≤ 0.7 mm in these tests gives ≤ 1.3e-7 m²; the rest is float32 rounding of squared distances
up to ~0.1 m² (~1e-8 relative)."""


def _brute_point_segment_sq(p, a, b):
    t = np.linspace(0.0, 1.0, SAMPLES)[:, None]
    seg = a + t * (b - a)
    return np.min(np.sum((p[:, None, :] - seg[None]) ** 2, axis=-1), axis=1)


def test_seg_sqdist_2d_against_sampled_segments():
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-0.05, 0.05, 2), rng.uniform(-0.05, 0.05, 2)
    p = rng.uniform(-0.1, 0.1, (200, 2))
    got = np.asarray(distances.seg_sqdist_2d(jnp.asarray(a), jnp.asarray(b), jnp.asarray(p[:, 0]), jnp.asarray(p[:, 1])))
    np.testing.assert_allclose(got, _brute_point_segment_sq(p, a, b), atol=TOL_M2)


def test_link_link_sqdist_against_sampled_pairs():
    rng = np.random.default_rng(1)
    a, b = rng.uniform(-0.05, 0.05, (2, 3, 3)), rng.uniform(-0.05, 0.05, (2, 3, 3))
    got = np.asarray(distances.link_link_sqdist(jnp.asarray(a), jnp.asarray(b)))
    t = np.linspace(0.0, 1.0, 801)[:, None]
    for i in range(3):
        for j in range(3):
            s1 = a[0, i] + t * (b[0, i] - a[0, i])
            s2 = a[1, j] + t * (b[1, j] - a[1, j])
            ref = np.min(np.sum((s1[:, None] - s2[None]) ** 2, axis=-1))
            assert got[i, j] == pytest.approx(ref, abs=4 * TOL_M2)


def test_palm_face_sqdist_against_a_sampled_rectangle():
    hand = HandParams()
    rng = np.random.default_rng(2)
    p = rng.uniform([-0.01, -0.1, -0.05], [0.05, 0.1, 0.15], (100, 3))
    got = np.asarray(distances.palm_face_sqdist(tuple(jnp.asarray(p.T, jnp.float32)), hand))
    w, h = float(hand.palm_half_width), float(hand.palm_height)
    yy, zz = np.meshgrid(np.linspace(-w, w, 241), np.linspace(0.0, h, 201))
    face = np.stack([np.zeros(yy.size), yy.ravel(), zz.ravel()], axis=1)  # the front face x_U = 0
    ref = np.min(np.sum((p[:, None] - face[None]) ** 2, axis=-1), axis=1)
    np.testing.assert_allclose(got, ref, atol=TOL_M2)


def test_link_sweep_sqdist_is_the_distance_to_the_swept_half_strips():
    """Two links per finger, one leaving the x–z plane (a pre-closed finger flexed sideways)."""
    a = np.array([[[0.02, -0.05, 0.09], [0.1, -0.05, 0.01]], [[0.02, 0.05, 0.09], [0.06, 0.03, 0.09]]])
    b = np.array([[[0.1, -0.05, 0.01], [0.14, -0.02, 0.03]], [[0.06, 0.03, 0.09], [0.08, -0.01, 0.07]]])
    rng = np.random.default_rng(3)
    p = rng.uniform([-0.1, -0.1, -0.02], [0.2, 0.1, 0.15], (150, 3))
    got = np.asarray(distances.link_sweep_sqdist(tuple(jnp.asarray(p.T, jnp.float32)), jnp.asarray(a, jnp.float32),
                                                 jnp.asarray(b, jnp.float32)))
    # Each strip {a + t (b − a) − s x̂ : t ∈ [0, 1], s ≥ 0} sampled up to 0.3 m behind its segment.
    t, s = np.meshgrid(np.linspace(0, 1, 161), np.linspace(0, 0.3, 601))
    for f in range(2):
        strips = np.concatenate([a[f, j] + t.ravel()[:, None] * (b[f, j] - a[f, j]) - s.ravel()[:, None] * np.array([1.0, 0, 0])
                                 for j in range(2)])
        ref = np.array([np.min(np.sum((q - strips) ** 2, axis=1)) for q in p])
        np.testing.assert_allclose(got[f], ref, atol=TOL_M2)


def test_flexion_plane_coords_rebuild_the_points():
    """pa along the straight finger, pc along its flexion direction and √ph2 off the plane
    rebuild each point from the finger's base: base + pa e_axis + pc e_flex ± √ph2 e_normal."""
    hand = HandParams()
    theta = jnp.radians(jnp.array([-20.0, 35.0]))
    rng = np.random.default_rng(4)
    p = rng.uniform(-0.1, 0.2, (50, 3)).astype(np.float32)
    base = hand_lib.finger_base_u(hand)
    pa, pc, ph2 = map(np.asarray, distances.flexion_plane_coords(theta, tuple(jnp.asarray(p.T)), base))
    e_axis, e_flex, e_normal = map(np.asarray, hand_lib.finger_axes_u(theta))
    for f in range(2):
        off = (p - np.asarray(base[f])) @ e_normal[f]
        rebuilt = np.asarray(base[f]) + pa[f, :, None] * e_axis[f] + pc[f, :, None] * e_flex[f] + off[:, None] * e_normal[f]
        np.testing.assert_allclose(rebuilt, p, atol=1e-6)
        np.testing.assert_allclose(ph2[f], off**2, atol=1e-7)


@pytest.mark.parametrize("normal", [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.3, -0.2, 0.9]])
def test_plane_frame_np_is_the_model_plane_frame_on_the_host(normal):
    R_np = geometry.plane_frame_np(normal)
    assert R_np.dtype == np.float64
    np.testing.assert_allclose(R_np, np.asarray(geometry.plane_frame(jnp.asarray(normal))), atol=1e-6)
    F = geometry.plane_axes_np(R_np[:, 2])  # P's y and −x
    np.testing.assert_allclose(F, np.stack([R_np[:, 1], -R_np[:, 0]]), atol=1e-12)
