"""Scoop-area term against analytic footprints, fitness rules, invariances and degenerate clouds."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import box_cloud, cylinder_cloud, sphere_cloud
from hypothesis import given
from hypothesis import strategies as st

import scoopjax
from scoopjax.model import cloud as cl
from scoopjax.model import objective as ob
from scoopjax.model.config import ModelConfig

AREA_RTOL = 0.05  # docs/model.md: within 5 % of the analytic footprint on sphere, box, cylinder, capsule
FIT_ATOL = 1e-4  # float32 model under rigid motions (transforms round-off moves points by ~1e-8 m)


def _capsule_cloud(n=2048, r=0.02, L=0.1, seed=0):
    rng = np.random.default_rng(seed)
    side, caps = 2 * np.pi * r * L, 4 * np.pi * r * r
    k = rng.uniform(size=n) < side / (side + caps)
    phi = rng.uniform(0, 2 * np.pi, n)
    x = np.where(k, rng.uniform(-L / 2, L / 2, n), 0.0)
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    pts = np.where(k[:, None], np.stack([x, r * np.cos(phi), r * np.sin(phi)], 1),
                   v * r + np.where(v[:, :1] > 0, L / 2, -L / 2) * np.array([[1.0, 0, 0]]))
    return pts + [0, 0, r]


CASES = {
    "sphere": (sphere_cloud(2048, 0.0375), np.pi * 0.0375**2),
    "box": (box_cloud(2048, (0.06, 0.1, 0.04)), 0.06 * 0.1),
    "standing cylinder": (cylinder_cloud(2048, 0.03, 0.1), np.pi * 0.03**2),
    "lying capsule": (_capsule_cloud(), 0.1 * 0.04 + np.pi * 0.02**2),
}


@pytest.mark.parametrize("name", list(CASES))
def test_footprint_area_matches_analytic(name):
    pts, area = CASES[name]
    oc = cl.prepare(jnp.asarray(pts, jnp.float32), jnp.array([0.0, 0.0, 1.0]), n_points=2048)
    fp = ob.footprint(oc.points_plane, oc.mask, ModelConfig(n_points=2048))
    assert float(fp.area) == pytest.approx(area, rel=AREA_RTOL)


def _l_prism_cloud(n: int = 2048, side: float = 0.08, height: float = 0.01, seed: int = 0) -> np.ndarray:
    """Surface samples of an L-shaped prism: an 80 mm square minus its +x +y quarter, 10 mm tall."""
    rng = np.random.default_rng(seed)
    h = side / 2
    outline = np.array([[0, 0], [side, 0], [side, h], [h, h], [h, side], [0, side]]) - h
    edges = np.stack([outline, np.roll(outline, -1, axis=0)], axis=1)  # (6, 2, 2)
    lengths = np.linalg.norm(edges[:, 1] - edges[:, 0], axis=1)
    cap_area = 0.75 * side**2
    n_wall = int(round(n * lengths.sum() * height / (lengths.sum() * height + 2 * cap_area)))
    p = rng.uniform(0, side, size=(4 * n, 2))
    p = p[~((p[:, 0] > h) & (p[:, 1] > h))][: n - n_wall] - h
    caps = np.c_[p, height * rng.integers(0, 2, len(p))]
    e = rng.choice(len(edges), n_wall, p=lengths / lengths.sum())
    t = rng.uniform(0, 1, n_wall)[:, None]
    walls = np.c_[edges[e, 0] + t * (edges[e, 1] - edges[e, 0]), rng.uniform(0, height, n_wall)]
    return np.r_[caps, walls]


def test_footprint_keeps_concavity_unlike_a_convex_hull():
    """An L-shaped prism: its footprint is 3/4 of its bounding square, its hull 7/8."""
    pts = _l_prism_cloud()
    oc = cl.prepare(jnp.asarray(pts, jnp.float32), jnp.array([0.0, 0.0, 1.0]), n_points=2048)
    fp = ob.footprint(oc.points_plane, oc.mask, ModelConfig(n_points=2048))
    assert float(fp.area) == pytest.approx(0.75 * 0.08**2, rel=AREA_RTOL)


def test_area_ratio_moves_with_d_and_gamma(hand):
    """A 60 × 100 mm box footprint centred at x = 80 mm + d: fully on the scoop, then half off the tip."""
    pts, area = CASES["box"]
    oc = cl.prepare(jnp.asarray(pts, jnp.float32), jnp.array([0.0, 0.0, 1.0]), n_points=2048)
    fp = ob.footprint(oc.points_plane, oc.mask, ModelConfig(n_points=2048))
    A = 0.16 * 0.11
    # γ = 90°: the box's 100 mm side lies along the scoop; d = 0 → all 6000 mm² on the scoop.
    full = float(ob.area_ratio(jnp.array([0, 0, 0.0, np.pi / 2, 0]), fp, hand))
    assert full == pytest.approx(float(fp.area) / A, rel=1e-3)
    # d = 80 mm puts the centre on the tip edge: half the footprint is on the scoop.
    half = float(ob.area_ratio(jnp.array([0, 0, 0.08, np.pi / 2, 0]), fp, hand))
    assert half == pytest.approx(0.5 * float(fp.area) / A, rel=AREA_RTOL)
    # γ = 0: the 100 mm side across a 110 mm scoop still fits; area unchanged at d = 0.
    assert float(ob.area_ratio(jnp.zeros(5), fp, hand)) == pytest.approx(full, rel=AREA_RTOL)


def test_fitness_rules_infeasible_and_no_finger_give_zero():
    ball = sphere_cloud(512)
    # Object far beyond the fingers' reach: d = 80 mm on a tiny object with fingers opened sideways.
    far = scoopjax.evaluate(np.array([-np.pi, np.pi, 0.08, 0, 0]), ball * 0.3 + [0, 0, 0], [0, 0, 1])
    assert not bool(np.any(np.asarray(far.contact_mask)[:8]))
    assert float(far.fitness) == 0.0 and float(far.area_ratio) > 0.0
    # A tall cylinder reaching through the finger sweep: infeasible → 0 even though the area is large.
    # Radius 47 mm: 3 mm from the straight fingers' axes (y = ±50 mm), deeper than the 3 mm yield
    # depth (a 45 mm one is only brushed, 5 mm from the axes, and is feasible under the soft rule).
    tall = cylinder_cloud(512, 0.047, 0.2)
    r = scoopjax.evaluate(np.zeros(5), tall, [0, 0, 1])
    assert not bool(r.feasible) and float(r.fitness) == 0.0


def test_fo2_is_fo1_plus_area_where_a_finger_touches():
    ball = sphere_cloud(512)
    X = np.radians([[-30, 30, 0, 0, 0], [-40, 20, 10, 30, 5], [-10, 60, 20, -50, -5]]).astype(np.float32)
    X[:, 2] = [0.03, 0.04, 0.05]  # the 180 mm fingers reach past a ball at d ≤ 0.02 m (their tips meet the scoop)
    r1 = scoopjax.evaluate(X, ball, [0, 0, 1], objective="fo1")
    r2 = scoopjax.evaluate(X, ball, [0, 0, 1], objective="fo2")
    g = np.asarray(r1.fitness)
    assert (g > 0).all()
    np.testing.assert_allclose(np.asarray(r2.fitness), g + np.asarray(r2.area_ratio), atol=1e-6)


def _rot(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


X_TEST = np.radians([[-30, 30, 0, 0, 0], [-80, 70, 5, 40, 8], [-20, 100, 15, -120, -10]]).astype(np.float32)
X_TEST[:, 2] = [0.0, 0.005, 0.015]


@given(
    st.lists(st.floats(-1, 1, width=32), min_size=3, max_size=3),
    st.floats(0.1, 3.0),
    st.lists(st.floats(-0.5, 0.5, width=32), min_size=3, max_size=3),
)
def test_fitness_invariant_to_rigid_motion_of_cloud_and_normal(axis, angle, shift):
    if np.linalg.norm(axis) < 0.1:
        axis = [0.0, 0.0, 1.0]
    pts = box_cloud(512, (0.05, 0.07, 0.05))
    R = _rot(axis, angle)
    moved = pts @ R.T + np.asarray(shift)
    base = scoopjax.evaluate(X_TEST, pts, [0, 0, 1], reference_axis=[1, 0, 0])
    r = scoopjax.evaluate(X_TEST, moved, R @ [0, 0, 1], reference_axis=R @ [1, 0, 0])
    np.testing.assert_allclose(np.asarray(r.fitness), np.asarray(base.fitness), atol=FIT_ATOL)
    np.testing.assert_allclose(np.asarray(r.contact_mask), np.asarray(base.contact_mask))


def test_fitness_invariant_to_point_order_and_padding():
    pts = box_cloud(512, (0.05, 0.07, 0.05))
    cfg = ModelConfig(n_points=512)
    base = scoopjax.evaluate(X_TEST, pts, [0, 0, 1], config=cfg)
    perm = np.random.default_rng(1).permutation(512)
    r = scoopjax.evaluate(X_TEST, pts[perm], [0, 0, 1], config=cfg)
    np.testing.assert_allclose(np.asarray(r.fitness), np.asarray(base.fitness), atol=FIT_ATOL)
    padded = scoopjax.evaluate(X_TEST, pts, [0, 0, 1], config=ModelConfig(n_points=700))
    np.testing.assert_allclose(np.asarray(padded.gii), np.asarray(base.gii), atol=FIT_ATOL)
    np.testing.assert_allclose(np.asarray(padded.area_ratio), np.asarray(base.area_ratio), rtol=0.02)


@pytest.mark.parametrize(
    "name, pts",
    [
        ("flat disc", np.c_[np.random.default_rng(0).uniform(-0.03, 0.03, (256, 2)), np.zeros(256)]),
        ("single cluster", np.random.default_rng(0).normal(size=(64, 3)) * 1e-3 + [0, 0, 0.003]),
        ("out of reach", sphere_cloud(256, 0.01) + [0.0, 0.0, 0.0]),
    ],
)
def test_degenerate_clouds_give_finite_results(name, pts):
    rng = np.random.default_rng(0)
    lo = np.array([-np.pi, 0, 0, -np.pi, -0.35])
    hi = np.array([0, np.pi, 0.08, np.pi, 0.35])
    X = rng.uniform(lo, hi, size=(32, 5)).astype(np.float32)
    r = scoopjax.evaluate(X, pts, [0, 0, 1])
    for leaf in jax.tree_util.tree_leaves(r):
        assert np.isfinite(np.asarray(leaf, np.float64)).all(), name


def test_evaluate_rejects_unit_mixups():
    ball = sphere_cloud(64)
    with pytest.raises(ValueError, match="millimetres"):
        scoopjax.evaluate(np.array([0, 0, 20.0, 0, 0]), ball, [0, 0, 1])
    with pytest.raises(ValueError, match="degrees"):
        scoopjax.evaluate(np.array([-90.0, 90, 0, 0, 0]), ball, [0, 0, 1])
    with pytest.raises(ValueError, match="objective"):
        scoopjax.evaluate(np.zeros(5), ball, [0, 0, 1], objective="fo3")
