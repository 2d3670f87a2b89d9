"""Tests of scoopjax.data.synthetic: sampled clouds, synthetic scenes and depth rendering."""

from __future__ import annotations

import jax
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scoopjax.data import convex, objects
from scoopjax.data import synthetic as scene

ATOL_SURFACE = 1e-6  # m; exact samples lie on a hull face up to float64 rounding of the plane offsets
RTOL_SIGMA = 0.1  # relative error of a standard deviation estimated from 4 000 samples (≈ 1/sqrt(2n) · 3)


def union_sdf(parts, p):
    """Signed distance-like value of points to the union of convex parts (exact 0 on the surface)."""
    vals = []
    for part in parts:
        A, b = convex.halfspaces(part)
        vals.append(np.max(p @ A.T - b, axis=1))
    return np.min(np.stack(vals), axis=0)


def posed(name, T):
    out = []
    for p in objects.load(name).parts:
        q = p.copy()
        q.apply_transform(T)
        out.append(q)
    return out


@pytest.fixture
def key():
    return jax.random.key(7)


@pytest.mark.parametrize("name", objects.names())
def test_full_surface_samples_lie_on_the_union_surface(key, name):
    p = scene.sample_cloud(key, name, 600)
    assert p.shape == (600, 3)
    assert np.max(np.abs(union_sdf(objects.load(name).parts, p))) < ATOL_SURFACE


@settings(max_examples=8, deadline=None)
@given(st.sampled_from(["banana", "metal_mug", "plastic_funnel", "spring_clamp"]),
       st.floats(-np.pi, np.pi), st.floats(-0.3, 0.3), st.integers(0, 2**31 - 1))
def test_samples_follow_the_pose(name, yaw, shift, seed):
    T = np.eye(4)
    T[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    T[:3, 3] = [shift, 0.2, -shift]
    p = scene.sample_cloud(jax.random.key(seed), name, 300, pose=T)
    assert np.max(np.abs(union_sdf(posed(name, T), p))) < ATOL_SURFACE


def test_samples_are_deterministic_in_the_key(key):
    a = scene.sample_cloud(key, "apple", 100)
    b = scene.sample_cloud(key, "apple", 100)
    c = scene.sample_cloud(jax.random.key(8), "apple", 100)
    assert np.array_equal(a, b) and not np.allclose(a, c)
    raw = scene.sample_cloud(jax.random.PRNGKey(3), "apple", 10)  # raw uint32 keys work too
    assert raw.shape == (10, 3)


def test_visible_samples_face_the_viewpoint(key):
    """On a convex can every visible point's outward normal faces the eye, and they lie on the surface."""
    eye = np.array([0.0, -0.6, 0.5])
    p = scene.sample_cloud(key, "chips_can", 1500, view=eye)
    o = objects.load("chips_can")
    assert np.max(np.abs(union_sdf(o.parts, p))) < ATOL_SURFACE
    A, b = convex.halfspaces(o.parts[0])
    face = np.argmax(p @ A.T - b, axis=1)
    normals = A[face]
    assert np.all(np.einsum("ij,ij->i", normals, eye - p) > 0)
    # and the hidden back of the side wall (facing +y, away from the eye) is never sampled
    side = p[:, 2] < 0.25 - 1e-6
    assert side.sum() > 100 and np.all(p[side, 1] < 0.01)


def test_visible_samples_of_a_plain_mesh(key):
    mesh = objects.load("gelatin_box").mesh
    p = scene.sample_cloud(key, mesh, 300, view=(0.0, 0.0, 1.0))
    assert np.allclose(p[:, 2], 0.028, atol=1e-9)  # from straight above only the top face shows


def test_depth_noise_follows_the_kinect_law(key):
    eye = np.array([0.0, -0.9, 0.5])
    noise = scene.DepthNoise(sigma_1m=0.002, outlier_fraction=0.05)
    exact = scene.sample_cloud(key, "pasta_pack", 4000, view=eye)
    noisy = scene.sample_cloud(key, "pasta_pack", 4000, view=eye, noise=noise)
    r0 = np.linalg.norm(exact - eye, axis=1)
    err = np.linalg.norm(noisy - eye, axis=1) - r0
    gross = np.abs(err) > 6 * noise.sigma(r0)
    assert np.mean(gross) == pytest.approx(0.05 * (1 - 6 * 0.0027 / 0.4), abs=0.012)
    z = err[~gross] / noise.sigma(r0[~gross])
    assert np.std(z) == pytest.approx(1.0, rel=RTOL_SIGMA)
    # noise is along the ray: the noisy point stays on the eye→point line
    u0 = (exact - eye) / r0[:, None]
    u1 = (noisy - eye) / np.linalg.norm(noisy - eye, axis=1, keepdims=True)
    assert np.allclose(u0, u1, atol=1e-9)


def test_bad_sample_arguments():
    with pytest.raises(ValueError, match="n must be"):
        scene.sample_cloud(jax.random.key(0), "apple", 0)
    with pytest.raises(ValueError, match="unknown rest pose"):
        scene.sample_cloud(jax.random.key(0), "apple", 5, pose="sideways")
    with pytest.raises(ValueError, match="inside the object"):
        scene.sample_cloud(jax.random.key(0), "apple", 50, view=(0.0, 0.0, 0.03))  # eye inside the apple


def test_kinect_camera_intrinsics():
    cam = scene.Camera.kinect((0.0, -0.6, 0.5), (0.0, 0.0, 0.0))
    assert (cam.width, cam.height) == (640, 480)
    assert 2 * np.degrees(np.arctan(320 / cam.fx)) == pytest.approx(70.6)
    uvz = cam.project(np.array([[0.0, 0.0, 0.0]]))
    assert np.allclose(uvz[0, :2], [cam.cx, cam.cy]) and uvz[0, 2] == pytest.approx(np.hypot(0.6, 0.5))


SCENES = {"table": scene.table_scene, "wall": scene.wall_scene, "object": scene.object_scene,
          "box": scene.box_scene}
EXPECTED_LABELS = {"table": {1, 4}, "wall": {1, 2, 4}, "object": {1, 3, 4}, "box": {1, 3, 4}}


@pytest.mark.parametrize("kind", SCENES)
def test_exact_render_puts_points_on_their_surfaces(key, kind):
    spec = SCENES[kind]("metal_mug")
    c = scene.render(key, spec, spec.camera(160, 120), noise=None)
    assert set(np.unique(c.labels).tolist()) - {0} == EXPECTED_LABELS[kind]
    assert np.all(np.isnan(c.depth[c.labels == 0])) and np.all(np.isfinite(c.depth[c.labels > 0]))
    pts, lab = c.points.reshape(-1, 3), c.labels.ravel()
    if kind in ("table", "wall", "object"):
        assert np.max(np.abs(pts[lab == scene.Label.TABLE, 2])) < ATOL_SURFACE
    if kind == "wall":
        assert np.max(np.abs(pts[lab == scene.Label.WALL, 1] - scene.WALL_Y)) < ATOL_SURFACE
    target = [b for b in spec.bodies if b.label == scene.Label.TARGET][0]
    assert np.max(np.abs(union_sdf(target.parts, pts[lab == scene.Label.TARGET]))) < ATOL_SURFACE
    # the target is never hidden: it is where the camera looks
    assert np.sum(lab == scene.Label.TARGET) > 100


def test_default_render_is_640x480_with_outliers(key):
    spec = scene.table_scene("apple")
    noise = scene.DepthNoise(0.002, 0.05)
    c = scene.render(key, spec, noise=noise)
    assert c.depth.shape == (480, 640) and c.points.shape == (480, 640, 3)
    valid = c.labels > 0
    assert np.mean(c.outlier[valid]) == pytest.approx(0.05, abs=0.005)
    assert not np.any(c.outlier[~valid])


def test_wall_gap_and_touching(key):
    touching = scene.wall_scene("gelatin_box")
    apart = scene.wall_scene("gelatin_box", gap=0.06)
    ymax = lambda s: max(p.bounds[1][1] for b in s.bodies if b.label == scene.Label.TARGET for p in b.parts)  # noqa: E731
    assert ymax(touching) == pytest.approx(scene.WALL_Y) and ymax(apart) == pytest.approx(scene.WALL_Y - 0.06)
    assert [p.touches for p in touching.planes] == [True, True]
    assert [p.touches for p in apart.planes] == [True, False]


def test_box_scene_target_inside_against_far_wall():
    spec = scene.box_scene("candy_tube")
    t = [b for b in spec.bodies if b.label == scene.Label.TARGET][0]
    lo = np.min([p.bounds[0] for p in t.parts], axis=0)
    hi = np.max([p.bounds[1] for p in t.parts], axis=0)
    assert lo[2] == pytest.approx(scene.OPEN_BOX_WALL)
    assert hi[1] == pytest.approx(scene.OPEN_BOX_INNER[1] / 2)
    assert np.all(np.abs(lo[:2]) <= np.array(scene.OPEN_BOX_INNER[:2]) / 2 + 1e-9)


def test_backproject_checks_shape():
    cam = scene.Camera.kinect((0, 0, 1.0), (0, 0, 0), 8, 6)
    with pytest.raises(ValueError, match="depth has shape"):
        scene.backproject(np.ones((5, 8)), cam)
