"""``objective.evaluate_batch`` (slab and covered-cell shortcuts) against the plain vmap of
``evaluate_one``, which closes over every point and sums the whole raster."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import box_cloud, cylinder_cloud, sphere_cloud
from hypothesis import given, settings
from hypothesis import strategies as st

import scoopjax
from scoopjax.model import cloud as cl
from scoopjax.model import contact
from scoopjax.model import objective as ob
from scoopjax.model.config import ModelConfig

AREA_ATOL = 1e-6  # the area term is the same sum in another order (float32, values ≤ 1)
N = 256

SHAPES = {"box": box_cloud(N), "sphere": sphere_cloud(N), "cylinder": cylinder_cloud(N)}


def _problem(name: str, config: ModelConfig):
    oc = cl.prepare(jnp.asarray(SHAPES[name], jnp.float32), jnp.array([0.0, 0.0, 1.0]), n_points=N)
    return oc, ob.footprint(oc.points_plane, oc.mask, config)


def _population(seed: int, P: int = 24) -> jnp.ndarray:
    b = scoopjax.Bounds.default()
    u = np.random.default_rng(seed).uniform(size=(P, 5))
    return jnp.asarray(np.asarray(b.lower) + u * (np.asarray(b.upper) - np.asarray(b.lower)), jnp.float32)


@functools.partial(jax.jit, static_argnames=("config",))
def _fast(X, pts, mask, center, radius, fp, obstacles, *, config):
    return ob.evaluate_batch(X, pts, mask, center, radius, fp, scoopjax.HandParams(), config, "fo2", obstacles)


@functools.partial(jax.jit, static_argnames=("config",))
def _plain(X, pts, mask, center, radius, fp, obstacles, *, config):
    one = lambda x: ob.evaluate_one(x, pts, mask, center, radius, fp, scoopjax.HandParams(), config, "fo2", obstacles)
    return jax.vmap(one)(X)


NO_OBSTACLE = jnp.zeros((1, 4), jnp.float32)  # a zero row is ignored: one compile for all tests


def _both(oc, fp, X, config, obstacles=NO_OBSTACLE):
    args = (X, oc.points_plane, oc.mask, oc.center_plane, oc.radius, fp, obstacles)
    return _fast(*args, config=config), _plain(*args, config=config)


def _assert_same(fast, plain):
    np.testing.assert_array_equal(np.asarray(fast.closure.q), np.asarray(plain.closure.q))
    np.testing.assert_array_equal(np.asarray(fast.closure.contacts.point_index),
                                  np.asarray(plain.closure.contacts.point_index))
    np.testing.assert_array_equal(np.asarray(fast.closure.contacts.mask), np.asarray(plain.closure.contacts.mask))
    np.testing.assert_array_equal(np.asarray(fast.gii), np.asarray(plain.gii))
    np.testing.assert_array_equal(np.asarray(fast.feasible), np.asarray(plain.feasible))
    np.testing.assert_allclose(np.asarray(fast.area_ratio), np.asarray(plain.area_ratio), atol=AREA_ATOL)
    np.testing.assert_allclose(np.asarray(fast.fitness), np.asarray(plain.fitness), atol=AREA_ATOL)


# Tiers small enough that some batches need the larger tier or all N, so every branch is taken.
TIERS = {"default": ModelConfig(n_points=N, area_grid=64),
         "tight": ModelConfig(n_points=N, area_grid=64, slab_tiers=(8, 40), area_tiers=(0.02, 0.1))}


@pytest.mark.parametrize("tiers", sorted(TIERS))
@pytest.mark.parametrize("name", sorted(SHAPES))
def test_evaluate_batch_equals_the_plain_vmap(name, tiers):
    config = TIERS[tiers]
    oc, fp = _problem(name, config)
    for seed in range(3):
        _assert_same(*_both(oc, fp, _population(seed), config))


def test_evaluate_batch_takes_each_slab_branch():
    """The tight tiers are really exercised: batches whose largest slab falls in each bin."""
    config = TIERS["tight"]
    oc, _ = _problem("box", config)
    hand = scoopjax.HandParams()
    counts = jax.vmap(lambda x: contact.slab_count(x, oc.points_plane, oc.mask, hand))(_population(0, 300))
    counts = np.asarray(counts)
    assert (counts <= 8).any() and ((counts > 8) & (counts <= 40)).any() and (counts > 40).any()
    # One row per bin, repeated to a full batch: each batch takes its own branch and still matches.
    X = _population(0, 300)
    rows = [int(np.argmax(counts <= 8)), int(np.argmax((counts > 8) & (counts <= 40))), int(np.argmax(counts > 40))]
    oc, fp = _problem("box", config)
    for i in rows:
        _assert_same(*_both(oc, fp, jnp.repeat(X[i:i + 1], 24, axis=0), config))


def test_evaluate_batch_with_an_obstacle_plane():
    config = TIERS["tight"]
    oc, fp = _problem("sphere", config)
    wall = jnp.array([[1.0, 0.0, 0.0, -0.05]], jnp.float32)  # free where x ≥ −5 cm in P
    _assert_same(*_both(oc, fp, _population(7), config, wall))


def test_slab_count_bounds_the_points_that_touch():
    """Every contact point of the full closing lies in its finger's slab, so slab_count ≥ what
    a finger touches; closing over exactly slab_count points changes nothing."""
    config = ModelConfig(n_points=N)
    oc, _ = _problem("cylinder", config)
    hand = scoopjax.HandParams()
    X = _population(3, 40)
    close = lambda size: jax.jit(jax.vmap(
        lambda x: contact.close_hand(x, oc.points_plane, oc.mask, hand, config, slab_size=size)))(X)
    need = int(jnp.max(jax.vmap(lambda x: contact.slab_count(x, oc.points_plane, oc.mask, hand))(X)))
    full, cut = close(None), close(need)
    np.testing.assert_array_equal(np.asarray(full.q), np.asarray(cut.q))
    np.testing.assert_array_equal(np.asarray(full.contacts.point_index), np.asarray(cut.contacts.point_index))
    assert int(full.finger_touch.sum()) > 0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from([0.0, 1.0, 2.0, np.inf]), min_size=1, max_size=40))
def test_first_argmin_matches_numpy_with_ties(values):
    v = np.asarray(values, np.float32)
    assert int(contact._first_argmin(jnp.asarray(v))) == int(np.argmin(v))


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 3), st.integers(1, 200), st.integers(0, 2**31 - 1))
def test_prefix_count_matches_numpy_cumsum(rows, n, seed):
    keep = np.random.default_rng(seed).uniform(size=(rows, n)) < 0.4
    np.testing.assert_array_equal(np.asarray(contact._prefix_count(jnp.asarray(keep))), np.cumsum(keep, axis=-1))


def test_footprint_lists_its_covered_cells_first():
    config = ModelConfig(n_points=N, area_grid=64)
    _, fp = _problem("box", config)
    occ = np.asarray(fp.occupancy)
    k = int(fp.n_covered)
    assert k == int((occ > 0).sum())
    cells = np.asarray(fp.cells)
    assert (cells[:k, 2] > 0).all() and (cells[k:] == 0).all()
    np.testing.assert_allclose(cells[:, 2].sum(), occ.sum(), rtol=1e-6)
    # Each row's centre is the centre of a covered cell of the raster.
    i = np.rint((cells[:k, 0] - float(fp.origin[0])) / float(fp.cell) - 0.5).astype(int)
    j = np.rint((cells[:k, 1] - float(fp.origin[1])) / float(fp.cell) - 0.5).astype(int)
    np.testing.assert_array_equal(occ[i, j], cells[:k, 2])


@pytest.mark.parametrize("bad", [dict(slab_tiers=(64, 32)), dict(slab_tiers=(0,)), dict(area_tiers=(0.5, 0.25)),
                                 dict(area_tiers=(1.0,))])
def test_tiers_are_validated(bad):
    with pytest.raises(ValueError, match="tiers"):
        ModelConfig(**bad)
