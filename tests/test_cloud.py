"""Input validation, resampling, the object centre, the plane frame and normals."""

from __future__ import annotations

import re

import jax.numpy as jnp
import numpy as np
import pytest
from conftest import sphere_cloud

from scoopjax.model import cloud as cl

ATOL_F32 = 1e-5  # float32 metres
NORMAL_TOL_DEG = 10.0  # PCA normals from 16 neighbours on a 1024-point sphere


@pytest.mark.parametrize(
    "pts, normal, kwargs, message",
    [
        (np.full((64, 3), np.nan), [0, 0, 1], {}, "non-finite"),
        (sphere_cloud(10), [0, 0, 1], {}, "at least 32"),
        (sphere_cloud(), [0, 0, 0], {}, "zero"),
        (sphere_cloud(), [0, np.nan, 1], {}, "finite"),
        (sphere_cloud() * 1000, [0, 0, 1], {}, "millimetres"),
        (sphere_cloud() * 1e-3, [0, 0, 1], {}, "too small"),
        (sphere_cloud() - [0, 0, 0.2], [0, 0, 1], {"plane_offset": 0.0}, "below the sliding plane"),
        (sphere_cloud(), [0, 0, 1], {"reference_axis": [0, 0, 2]}, "parallel"),
        (np.zeros((64, 2)), [0, 0, 1], {}, "shape"),
    ],
)
def test_validate_names_the_problem(pts, normal, kwargs, message):
    with pytest.raises(ValueError, match=message):
        cl.validate(pts, normal, **kwargs)


def test_one_nan_point_is_reported_with_its_count():
    pts = sphere_cloud()
    pts[5] = np.nan
    with pytest.raises(ValueError, match="1 non-finite"):
        cl.validate(pts, [0, 0, 1])


@pytest.mark.parametrize("m, n", [(100, 64), (64, 100), (64, 64)])
def test_resample_keeps_real_points_and_masks_padding(m, n):
    idx, mask = cl.resample_indices(m, n)
    assert idx.shape == (n,) and mask.sum() == min(m, n)
    assert len(set(idx[mask].tolist())) == min(m, n)


def test_prepare_centre_plane_origin_and_heights():
    pts = sphere_cloud(512)
    oc = cl.prepare(jnp.asarray(pts, jnp.float32), jnp.array([0.0, 0.0, 1.0]), n_points=512)
    np.testing.assert_allclose(np.asarray(oc.origin_world), [*pts.mean(0)[:2], pts[:, 2].min()], atol=ATOL_F32)
    np.testing.assert_allclose(np.asarray(oc.center_plane)[:2], 0.0, atol=ATOL_F32)
    assert float(np.asarray(oc.points_plane)[:, 2].min()) == pytest.approx(0.0, abs=ATOL_F32)


def test_prepare_with_a_wall_normal_expresses_heights_along_the_normal():
    pts = sphere_cloud(512) + [0.3, 0.0, 0.0]
    n = np.array([-1.0, 0.0, 0.0])  # wall at x = 0.3 + r... object in front of it on the −x side
    oc = cl.prepare(jnp.asarray(pts, jnp.float32), jnp.asarray(n, jnp.float32), n_points=512)
    h = np.asarray(oc.points_plane)[:, 2]
    np.testing.assert_allclose(h, (pts @ n) - (pts @ n).min(), atol=ATOL_F32)


def test_padding_is_masked_and_parked_at_the_centre():
    pts = sphere_cloud(40)
    oc = cl.prepare(jnp.asarray(pts, jnp.float32), jnp.array([0.0, 0.0, 1.0]), n_points=64)
    m = np.asarray(oc.mask)
    assert m.sum() == 40
    np.testing.assert_allclose(np.asarray(oc.points_plane)[~m], np.asarray(oc.center_plane)[None].repeat(24, 0), atol=ATOL_F32)


def test_normals_on_a_sphere_point_outward():
    pts = sphere_cloud(1024)
    c = pts.mean(0)
    q = jnp.asarray(pts[:50], jnp.float32)
    nrm = np.asarray(cl.estimate_normals(jnp.asarray(pts, jnp.float32), jnp.ones(1024, bool), q))
    radial = (pts[:50] - c) / np.linalg.norm(pts[:50] - c, axis=1, keepdims=True)
    ang = np.degrees(np.arccos(np.clip(np.sum(nrm * radial, 1), -1, 1)))
    assert ang.max() < NORMAL_TOL_DEG


@pytest.mark.parametrize("bad, words", [
    ([1.0, 2.0, 3.0], "shape (3,)"),
    (np.zeros((2, 3)), "shape (2, 3)"),
    ([([0, 0, 1], [0, 0])], "two 3-vectors"),
    ([[0, 0, 0, 1.0]], "zero normal"),
    ([[0, 0, np.nan, 1.0]], "finite"),
])
def test_bad_obstacles_name_the_problem(bad, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        cl.validate_obstacles(bad)


def test_obstacle_pairs_and_rows_agree():
    """(normal, point) pairs become unit rows [n, n·p]; unnormalised rows are scaled alike."""
    pair = cl.validate_obstacles([([0.0, 0.0, 2.0], [0.0, 0.0, 0.25])])
    row = cl.validate_obstacles(np.array([[0.0, 0.0, 4.0, 1.0]]))
    np.testing.assert_allclose(pair, [[0.0, 0.0, 1.0, 0.25]], atol=ATOL_F32)
    np.testing.assert_allclose(row, [[0.0, 0.0, 1.0, 0.25]], atol=ATOL_F32)
